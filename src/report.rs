//! Outputs of a balance experiment, for any robot (built in code, loaded from URDF, or built in):
//! the trace as CSV ([`write_csv`], [`save_csv`]), the summary as JSON ([`summary_json`]), the
//! PNG plots of the paper's figure 5 ([`save_plots`], [`PLOT_NAMES`]), an animated GIF of the
//! robot ([`save_gif`]), and the table of our numbers beside the paper's section 5
//! ([`paper_table`]). `examples/plots_for_a_robot.rs` draws them for a robot built in code.
//!
//! ```no_run
//! use planar::balance::experiment::{ExperimentSpec, run};
//! use planar::multibody::models;
//! let spec = ExperimentSpec::paper_section5();
//! let record = run(spec.clone())?;
//! let dir = std::path::Path::new("results/my_run");
//! std::fs::create_dir_all(dir)?;
//! planar::report::save_plots(&record.trace, &spec.model, dir)?;
//! planar::report::save_gif(&record.trace, &spec.model, &dir.join("robot.gif"), 20.0)?;
//! # let _ = models::triple_pendulum();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The plots use plotters' bitmap backend with a font embedded in the binary
//! (`assets/fonts/DejaVuSansMono.ttf`, Bitstream Vera licence beside it), so they need no
//! system fonts. The GIF is rasterised here (lines and discs on an indexed 6-colour canvas)
//! and encoded with the `gif` crate: stick figure (links between joints, frames and loop
//! joints), centre of mass (red, with its vertical projection) and the support reaction (green
//! arrow; the robot's weight is drawn as 40% of the view's height).
//!
//! Any finite trace renders in bounded time: a plot's range is computed without overflow and
//! its series are clipped to it; the GIF's segments are clipped to the canvas before they are
//! rasterised, its discs are at most the canvas's size, and a long run becomes a time-lapse of
//! at most [`MAX_GIF_FRAMES`] frames. The JSON summary holds no `null`: a quantity that does not
//! exist (no fall, no effort limit) is left out.

use crate::balance::experiment::{Summary, Trace};
use crate::multibody::{Data, LimitKind, Model, Real, forward_kinematics};
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::Once;

/// Why an output could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A file could not be written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        message: String,
    },
    /// A plot could not be drawn.
    #[error("plot {path}: {message}")]
    Plot {
        /// The file.
        path: String,
        /// The plotting library's message.
        message: String,
    },
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |e| ReportError::Io { path: path.display().to_string(), message: e.to_string() }
}

/// Writes the CSV header row.
pub fn write_csv_header<W: Write>(names: &[String], mut w: W) -> std::io::Result<()> {
    writeln!(w, "{}", names.join(","))
}

/// Writes one CSV row (values in the shortest form that reads back exactly).
pub fn write_csv_row<W: Write>(row: &[Real], mut w: W) -> std::io::Result<()> {
    for (j, x) in row.iter().enumerate() {
        if j > 0 {
            w.write_all(b",")?;
        }
        write!(w, "{x}")?;
    }
    w.write_all(b"\n")
}

/// Writes the trace as CSV with a header row.
pub fn write_csv<W: Write>(trace: &Trace, mut w: W) -> std::io::Result<()> {
    write_csv_header(&trace.names, &mut w)?;
    let mut row = vec![0.0; trace.columns.len()];
    for k in 0..trace.len() {
        for (x, c) in row.iter_mut().zip(&trace.columns) {
            *x = c[k];
        }
        write_csv_row(&row, &mut w)?;
    }
    Ok(())
}

/// Writes `trace.csv` at `path`.
pub fn save_csv(trace: &Trace, path: &Path) -> Result<(), ReportError> {
    let f = std::fs::File::create(path).map_err(io_err(path))?;
    let mut w = std::io::BufWriter::new(f);
    write_csv(trace, &mut w).map_err(io_err(path))?;
    w.flush().map_err(io_err(path))
}

/// The summary as JSON: `scenario`, `interrupted`, `tc_min`, `tc_max`, `fallen` and, after a
/// fall, `fall_time`, `fall_reason`, `fall_gv_y2`; `actuated_joints` and per actuated joint (in
/// that order) `peak_torque_joint`, `peak_requested_torque`, `saturated_fraction`,
/// `torque_margin`; `effort_limit` (joint name -> limit, for the limited joints only),
/// `peak_torque`, `peak_friction`, `friction_margin` (with a friction coefficient),
/// `min_reaction_y`, `gv_min_abs`, `final_cx`, `duration`, `loop_residual`, `segments`
/// (`t_start`, `t_end`, `y1_min`, `y1_max`, `y1_start`, `max_tracking_error`,
/// `max_tracking_error_without_feedforward` with the comparison run, `gv_min_abs`) and
/// `warnings`, `outcome` ([`outcome`]), `limit_contacts` (how many contacts of the joints with
/// their limits) and `limit_events` (the first [`MAX_LIMIT_CONTACTS`](crate::balance::experiment::MAX_LIMIT_CONTACTS)
/// of them: `joint`, `t`, `limit`, `value`). No value is `null`: what does not exist is left
/// out.
pub fn summary_json(s: &Summary, name: &str) -> serde_json::Value {
    use serde_json::{Value, json};
    let mut v = json!({
        "scenario": name,
        "interrupted": s.interrupted,
        "tc_min": s.tc_min,
        "tc_max": s.tc_max,
        "fallen": s.fallen,
        "actuated_joints": s.actuated_joints,
        "peak_torque": s.peak_torque,
        "peak_torque_joint": s.peak_torque_joint,
        "peak_requested_torque": s.peak_requested_torque,
        "saturated_fraction": s.saturated_fraction,
        "effort_limit": s
            .actuated_joints
            .iter()
            .zip(&s.effort_limit)
            .filter(|(_, e)| e.is_finite())
            .map(|(j, e)| (j.clone(), json!(e)))
            .collect::<serde_json::Map<String, Value>>(),
        "torque_margin": s.torque_margin,
        "peak_friction": s.peak_friction,
        "min_reaction_y": s.min_reaction_y,
        "gv_min_abs": s.gv_min_abs,
        "final_cx": s.final_cx,
        "duration": s.duration,
        "loop_residual": s.loop_residual,
        "segments": s.segments.iter().map(|g| {
            let mut seg = json!({
                "t_start": g.t_start,
                "t_end": g.t_end,
                "y1_min": g.y1_min,
                "y1_max": g.y1_max,
                "y1_start": g.y1_start,
                "max_tracking_error": g.max_tracking_error,
                "gv_min_abs": g.gv_min_abs,
            });
            if let Some(e) = g.max_tracking_error_without_feedforward {
                seg["max_tracking_error_without_feedforward"] = json!(e);
            }
            seg
        }).collect::<Vec<_>>(),
        "warnings": s.warnings.iter().map(|w| json!({"t": w.t, "message": w.message})).collect::<Vec<_>>(),
    });
    if let Some(f) = &s.fall {
        v["fall_time"] = json!(f.t);
        v["fall_reason"] = json!(f.kind.to_string());
        if f.gv_y2.is_finite() {
            v["fall_gv_y2"] = json!(f.gv_y2);
        }
    }
    if let Some(f) = &s.comparison_fall {
        v["comparison_fall_time"] = json!(f.t);
    }
    if let Some(m) = s.friction_margin {
        v["friction_margin"] = json!(m);
    }
    v["outcome"] = json!(outcome(s));
    v["limit_contacts"] = json!(s.limit_contacts);
    v["limit_events"] = json!(
        s.limit_events
            .iter()
            .map(|c| json!({"joint": c.joint, "t": c.t, "limit": limit_name(c.kind), "value": c.value}))
            .collect::<Vec<_>>()
    );
    v
}

/// `lower`, `upper` or `velocity`.
pub fn limit_name(kind: LimitKind) -> &'static str {
    match kind {
        LimitKind::Lower => "lower",
        LimitKind::Upper => "upper",
        LimitKind::Velocity => "velocity",
    }
}

/// The run's outcome in one word: `fell`, `interrupted`, `balanced_at_limits` (no fall, but a
/// joint touched one of its limits) or `balanced`.
pub fn outcome(s: &Summary) -> &'static str {
    if s.fallen {
        "fell"
    } else if s.interrupted {
        "interrupted"
    } else if s.limit_contacts > 0 {
        "balanced_at_limits"
    } else {
        "balanced"
    }
}

/// The summary's JSON text (pretty, with a final newline).
pub fn summary_text(s: &Summary, name: &str) -> String {
    serde_json::to_string_pretty(&summary_json(s, name)).expect("a JSON value serialises") + "\n"
}

/// Writes `summary.json`.
pub fn save_summary(s: &Summary, name: &str, path: &Path) -> Result<(), ReportError> {
    std::fs::write(path, summary_text(s, name)).map_err(io_err(path))
}

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSansMono.ttf");
static FONT_ONCE: Once = Once::new();

pub(crate) fn register_font() {
    FONT_ONCE.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            // the embedded font is valid; a failure would only lose the text
            let _ = plotters::style::register_font("sans-serif", style, FONT);
        }
    });
}

/// One panel: a title, a y label and named series over t.
struct Panel<'a> {
    title: &'a str,
    y_label: &'a str,
    series: Vec<(String, &'a [Real], RGBColor)>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(100, 100, 100),
];

/// A tick label of at most about 9 characters: plain for moderate magnitudes, else in
/// scientific notation (so that the labels of a long run or of huge values do not overlap).
/// `half_span` is half the axis's width: a value within its round-off (the tick at zero that
/// the axis's steps reach as `-1.1e-16`, say) is labelled 0.
pub(crate) fn tick(v: Real, half_span: Real) -> String {
    let a = v.abs();
    if a <= 1e-12 * half_span.abs() {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0');
        s.trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// A plot range around `[lo, hi]` (finite, `lo <= hi`) with `pad` of its width on each side,
/// computed in halves so that it never overflows, and never narrower than the round-off of its
/// centre (a constant series gets a range of its own).
fn padded_range(lo: Real, hi: Real, pad: Real) -> (Real, Real) {
    let lim = Real::MAX / 4.0;
    let (lo, hi) = (lo.clamp(-lim, lim), hi.clamp(-lim, lim));
    let mid = 0.5 * lo + 0.5 * hi;
    let half = (0.5 * hi - 0.5 * lo) * (1.0 + 2.0 * pad);
    let half = half.max(1e-9).max(1e-6 * mid.abs()).min(lim);
    (mid - half, mid + half)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    t: &[Real],
    p: &Panel,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let t0 = t.first().copied().filter(|x| x.is_finite()).unwrap_or(0.0);
    let t1 = t.last().copied().filter(|x| x.is_finite()).unwrap_or(1.0);
    let (t0, t1) = padded_range(t0, t1, 0.0);
    let (mut lo, mut hi) = (Real::INFINITY, Real::NEG_INFINITY);
    for (_, y, _) in &p.series {
        for &v in y.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let (lo, hi) = padded_range(lo, hi, 0.06);
    let mut chart = ChartBuilder::on(area)
        .caption(p.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(56)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(p.y_label)
        .x_labels(8)
        .x_label_formatter(&|v| tick(*v, 0.5 * t1 - 0.5 * t0))
        .y_label_formatter(&|v| tick(*v, 0.5 * hi - 0.5 * lo))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(|e| e.to_string())?;
    let stride = (t.len() / 2000).max(1);
    for (name, y, color) in &p.series {
        let color = *color;
        chart
            .draw_series(LineSeries::new(
                t.iter()
                    .zip(y.iter())
                    .step_by(stride)
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .map(|(a, b)| (*a, b.clamp(lo, hi))),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

fn panels<'a>(trace: &'a Trace, model: &'a Model) -> Vec<(&'static str, Panel<'a>)> {
    let col = |n: &str| trace.column(n).unwrap_or(&[]);
    let pick = |names: &[&str]| -> Vec<(String, &'a [Real], RGBColor)> {
        names
            .iter()
            .filter_map(|n| trace.column(n).map(|c| (n.to_string(), c)))
            .enumerate()
            .map(|(k, (n, c))| (n, c, COLORS[k % COLORS.len()]))
            .collect()
    };
    let joints: Vec<&str> = model.joint_names_in_order().iter().map(|s| s.as_str()).collect();
    let mut gv: Vec<String> = vec!["Gv_y2".into()];
    gv.extend(joints[1..].iter().map(|j| format!("Gv_{j}")));
    let gv_refs: Vec<&str> = gv.iter().map(|s| s.as_str()).collect();
    let has_y3 = model.nv() > 2;
    let mut a = vec!["y2c", "y2", "y2o"];
    if has_y3 {
        a.extend(["y3c", "y3"]);
    }
    let _ = col;
    vec![
        (
            "commands",
            Panel {
                title: "(a) commands and response (generalized coordinates)",
                y_label: "rad",
                series: pick(&a),
            },
        ),
        ("joint_angles", Panel { title: "(b) joint angles", y_label: "rad", series: pick(&joints) }),
        ("time_constant", Panel { title: "(c) Tc", y_label: "s", series: pick(&["Tc"]) }),
        ("y1", Panel { title: "(d) Y1", y_label: "1/(kg m^2)", series: pick(&["Y1"]) }),
        ("velocity_gains", Panel { title: "(e) velocity gains", y_label: "m/rad", series: pick(&gv_refs) }),
    ]
}

/// The plot files, the panels of the paper's figure 5 in its order, one each (800 x 320):
/// (a) `commands.png` (the commands and the responses in y coordinates), (b)
/// `joint_angles.png`, (c) `time_constant.png` (Tc), (d) `y1.png`, (e) `velocity_gains.png`;
/// then `panels.png` with all five stacked (800 x 1400).
pub const PLOT_NAMES: [&str; 6] =
    ["commands.png", "joint_angles.png", "time_constant.png", "y1.png", "velocity_gains.png", "panels.png"];

/// The plot files of earlier versions (the figure's letters), which a run removes from its
/// output directory as stale.
pub const FORMER_PLOT_NAMES: [&str; 6] =
    ["fig5a.png", "fig5b.png", "fig5c.png", "fig5d.png", "fig5e.png", "figure5.png"];

/// Writes the plot `name` (one of [`PLOT_NAMES`]) of `trace` at `path`.
pub fn save_plot(trace: &Trace, model: &Model, name: &str, path: &Path) -> Result<(), ReportError> {
    register_font();
    let t = trace.column("t").unwrap_or(&[]);
    let ps = panels(trace, model);
    let perr = |e: String| ReportError::Plot { path: path.display().to_string(), message: e };
    if name == "panels.png" {
        let root = BitMapBackend::new(path, (800, 1400)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
        for (area, (_, p)) in root.split_evenly((5, 1)).iter().zip(&ps) {
            draw_panel(area, t, p).map_err(perr)?;
        }
        return root.present().map_err(|e| perr(e.to_string()));
    }
    let (_, p) = ps
        .iter()
        .find(|(file, _)| name.strip_suffix(".png") == Some(*file))
        .ok_or_else(|| perr(format!("no plot named `{name}` (plots: {})", PLOT_NAMES.join(", "))))?;
    let root = BitMapBackend::new(path, (800, 320)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
    draw_panel(&root, t, p).map_err(perr)?;
    root.present().map_err(|e| perr(e.to_string()))
}

/// Writes every plot of [`PLOT_NAMES`] into `dir`; returns the paths written.
pub fn save_plots(trace: &Trace, model: &Model, dir: &Path) -> Result<Vec<std::path::PathBuf>, ReportError> {
    let mut written = Vec::new();
    for name in PLOT_NAMES {
        let path = dir.join(name);
        save_plot(trace, model, name, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// The most frames a GIF has: a longer run becomes a time-lapse.
pub const MAX_GIF_FRAMES: usize = 1000;

/// An indexed canvas for the GIF.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn set(&mut self, x: i64, y: i64, c: u8) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            self.px[y as usize * self.w + x as usize] = c;
        }
    }

    /// A filled disc; one that lies off the canvas is skipped, and the radius is at most the
    /// canvas's size.
    fn disc(&mut self, x: f64, y: f64, r: f64, c: u8) {
        let size = (self.w + self.h) as f64;
        let r = r.min(size);
        if !(x.is_finite() && y.is_finite() && r >= 0.0)
            || x < -r
            || y < -r
            || x > self.w as f64 + r
            || y > self.h as f64 + r
        {
            return;
        }
        let ri = r.ceil() as i64;
        let (xc, yc) = (x.round() as i64, y.round() as i64);
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                if (dx * dx + dy * dy) as f64 <= r * r {
                    self.set(xc + dx, yc + dy, c);
                }
            }
        }
    }

    /// A thick segment, clipped to the canvas (with a margin of its width) first, so that its
    /// cost is bounded by the canvas's size whatever its end points.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: u8) {
        let m = width;
        let Some((a, b)) = clip_segment(a, b, (-m, -m), (self.w as f64 + m, self.h as f64 + m)) else {
            return;
        };
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (len.ceil() as usize).max(1);
        for k in 0..=steps {
            let s = k as f64 / steps as f64;
            self.disc(a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1), width / 2.0, c);
        }
    }
}

/// The part of the segment `a`-`b` inside the rectangle `lo`-`hi` (Liang and Barsky's
/// parametric clipping); `None` when none of it is, or when an end point is not finite.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    lo: (f64, f64),
    hi: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    if !(dx.is_finite() && dy.is_finite()) {
        // end points so far apart that their difference overflows: clip the halves
        let mid = (0.5 * a.0 + 0.5 * b.0, 0.5 * a.1 + 0.5 * b.1);
        let first = clip_segment(a, mid, lo, hi);
        let second = clip_segment(mid, b, lo, hi);
        return match (first, second) {
            (Some((p, _)), Some((_, q))) => Some((p, q)),
            (f, s) => f.or(s),
        };
    }
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [(-dx, a.0 - lo.0), (dx, hi.0 - a.0), (-dy, a.1 - lo.1), (dy, hi.1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some(((a.0 + t0 * dx, a.1 + t0 * dy), (a.0 + t1 * dx, a.1 + t1 * dy)))
}

/// Writes an animated GIF of the robot (stick figure, centre of mass, support reaction) from the
/// joint angles and support reaction of `trace`, one frame per `1 / fps` s of simulated time
/// played at `fps` frames per second, or a time-lapse of [`MAX_GIF_FRAMES`] frames for a longer
/// run.
pub fn save_gif(trace: &Trace, model: &Model, path: &Path, fps: Real) -> Result<(), ReportError> {
    let perr = |message: String| ReportError::Plot { path: path.display().to_string(), message };
    if !(fps.is_finite() && fps > 0.0 && fps <= 100.0) {
        return Err(perr(format!("frame rate {fps} must be in (0, 100] frames per second")));
    }
    let t = trace.column("t").unwrap_or(&[]);
    let (Some(&t_first), Some(&t_last)) = (t.first(), t.last()) else {
        return Ok(());
    };
    let joints = model.joint_names_in_order();
    let qcols: Vec<&[Real]> = joints.iter().map(|j| trace.column(j).unwrap_or(&[])).collect();
    let rx = trace.column("reaction_x").unwrap_or(&[]);
    let ry = trace.column("reaction_y").unwrap_or(&[]);
    let mut data = Data::new(model);
    let mut q = vec![0.0; model.nv()];
    // the points of one frame: (body origins, frame points, point masses, com)
    let points = |data: &Data| -> Vec<[Real; 2]> {
        let mut p: Vec<[Real; 2]> = (1..model.nb()).map(|i| data.x_world()[i].r).collect();
        for f in model.frames() {
            p.push(data.x_world()[f.body].inv_apply_point(f.frame_x_body.r));
        }
        for lj in model.loop_joints() {
            p.push(data.x_world()[lj.body_a].inv_apply_point(lj.frame_a.r));
        }
        for i in 1..model.nb() {
            if model.inertias()[i].m > 0.0 {
                p.push(data.x_world()[i].inv_apply_point(model.inertias()[i].com()));
            }
        }
        p
    };
    // frame times (a time-lapse beyond MAX_GIF_FRAMES) and the view box
    let span_t = t_last - t_first;
    let dt_frame = (1.0 / fps).max(span_t / (MAX_GIF_FRAMES - 1) as Real);
    let mut frames_k = Vec::new();
    let mut next = t_first;
    for (k, &tk) in t.iter().enumerate() {
        if tk + 1e-9 >= next && frames_k.len() < MAX_GIF_FRAMES {
            frames_k.push(k);
            next = t_first + frames_k.len() as Real * dt_frame;
        }
    }
    let (mut x0, mut x1, mut y0, mut y1): (Real, Real, Real, Real) = (-0.1, 0.1, -0.05, 0.1);
    for &k in &frames_k {
        for (j, c) in qcols.iter().enumerate() {
            q[j] = c[k];
        }
        if forward_kinematics(model, &mut data, &q).is_err() {
            continue;
        }
        for p in points(&data).into_iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
    }
    // the view in halves, so that a view of any finite size has a finite centre and scale
    let (cx, cy) = (0.5 * x0 + 0.5 * x1, 0.5 * y0 + 0.5 * y1);
    let (half_w, half_h) = (0.5 * x1 - 0.5 * x0, 0.5 * y1 - 0.5 * y0);
    // the support reaction's scale (m per N): the weight as 40% of the view's height
    let weight = model.inertias().iter().map(|i| i.m).sum::<Real>() * model.gravity()[1].abs();
    let arrow = if weight > 0.0 && weight.is_finite() { 0.8 * half_h / weight } else { 0.0 };
    let (w, h) = (360usize, 300usize);
    let span = (half_w / (0.5 * w as Real)).max(half_h / (0.5 * h as Real)) * 1.15;
    let to_px = |p: [Real; 2]| ((p[0] - cx) / span + w as Real / 2.0, h as Real / 2.0 - (p[1] - cy) / span);
    let palette: [u8; 18] =
        [255, 255, 255, 20, 20, 20, 31, 119, 180, 214, 39, 40, 44, 160, 44, 170, 170, 170];
    let f = std::fs::File::create(path).map_err(io_err(path))?;
    let gerr =
        |e: gif::EncodingError| ReportError::Io { path: path.display().to_string(), message: e.to_string() };
    let mut enc =
        gif::Encoder::new(std::io::BufWriter::new(f), w as u16, h as u16, &palette).map_err(gerr)?;
    enc.set_repeat(gif::Repeat::Infinite).map_err(gerr)?;
    let mut canvas = Canvas { w, h, px: vec![0; w * h] };
    for &k in &frames_k {
        canvas.px.iter_mut().for_each(|p| *p = 0);
        for (j, c) in qcols.iter().enumerate() {
            q[j] = c[k];
        }
        if forward_kinematics(model, &mut data, &q).is_err() {
            continue;
        }
        let support = data.x_world()[1].r;
        // ground
        let g = to_px(support);
        canvas.line((0.0, g.1 + 1.0), (w as Real, g.1 + 1.0), 2.0, 5);
        // links
        for i in 2..model.nb() {
            let pa = model.parents()[i];
            canvas.line(to_px(data.x_world()[pa].r), to_px(data.x_world()[i].r), 4.0, 2);
        }
        for fr in model.frames() {
            let end = data.x_world()[fr.body].inv_apply_point(fr.frame_x_body.r);
            canvas.line(to_px(data.x_world()[fr.body].r), to_px(end), 4.0, 2);
        }
        // loop joints: each side from its body's origin to the joint, which closes the loop
        for lj in model.loop_joints() {
            for (body, frame) in [(lj.body_a, &lj.frame_a), (lj.body_b, &lj.frame_b)] {
                let end = data.x_world()[body].inv_apply_point(frame.r);
                canvas.line(to_px(data.x_world()[body].r), to_px(end), 4.0, 2);
            }
        }
        // a last link without a frame (nothing else draws it): origin to centre of mass
        for i in 1..model.nb() {
            let inertia = &model.inertias()[i];
            let leaf = model.children()[i].is_empty() && !model.frames().iter().any(|f| f.body == i);
            if leaf && inertia.m > 0.0 {
                let c = data.x_world()[i].inv_apply_point(inertia.com());
                canvas.line(to_px(data.x_world()[i].r), to_px(c), 4.0, 2);
            }
        }
        for i in 1..model.nb() {
            canvas.disc(to_px(data.x_world()[i].r).0, to_px(data.x_world()[i].r).1, 4.0, 1);
            let inertia = &model.inertias()[i];
            if inertia.m > 0.0 {
                let p = to_px(data.x_world()[i].inv_apply_point(inertia.com()));
                canvas.disc(p.0, p.1, 2.0 + 6.0 * inertia.m.sqrt(), 1);
            }
        }
        // centre of mass and its projection
        let mut com = [0.0, 0.0];
        let mut m = 0.0;
        for i in 1..model.nb() {
            let inertia = &model.inertias()[i];
            let p = data.x_world()[i].inv_apply_point(inertia.com());
            com[0] += inertia.m * p[0];
            com[1] += inertia.m * p[1];
            m += inertia.m;
        }
        if m > 0.0 {
            com = [com[0] / m, com[1] / m];
            let c = to_px(com);
            canvas.line(c, (c.0, g.1), 1.0, 3);
            canvas.disc(c.0, c.1, 5.0, 3);
        }
        // support reaction
        if k < rx.len() {
            let tip = [support[0] + arrow * rx[k], support[1] + arrow * ry[k]];
            let (a, b) = (to_px(support), to_px(tip));
            canvas.line(a, b, 3.0, 4);
            canvas.disc(b.0, b.1, 3.5, 4);
        }
        let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, canvas.px.clone(), None);
        frame.delay = (100.0 / fps).round() as u16;
        enc.write_frame(&frame).map_err(gerr)?;
    }
    Ok(())
}

/// The paper's section-5 figures beside ours: `(label, paper value, ours)`.
pub fn paper_rows(s: &Summary) -> Vec<(&'static str, Real, Real)> {
    let first = s.segments.first();
    let last = s.segments.get(1);
    let nan = Real::NAN;
    vec![
        ("Tc min (s)", 0.21, s.tc_min),
        ("Tc max (s)", 0.233, s.tc_max),
        ("Y1 min, 0-13.5 s", 26.0, first.map_or(nan, |g| g.y1_min)),
        ("Y1 max, 0-13.5 s", 33.0, first.map_or(nan, |g| g.y1_max)),
        ("Y1 at the switch (13.5 s)", 282.0, last.map_or(nan, |g| g.y1_start)),
        ("Y1 peak after the switch", 311.0, last.map_or(nan, |g| g.y1_max)),
        ("Y1 low after the switch", 88.0, last.map_or(nan, |g| g.y1_min)),
    ]
}

/// The printed table: the paper's numbers beside ours for each run given
/// (`(column title, summary)`), with the relative deviation.
pub fn paper_table(runs: &[(&str, &Summary)]) -> String {
    let mut out = String::new();
    out.push_str(&format!("{:<28} {:>8}", "section 5", "paper"));
    for (title, _) in runs {
        out.push_str(&format!(" {:>24}", title));
    }
    out.push('\n');
    let rows: Vec<Vec<(&str, Real, Real)>> = runs.iter().map(|(_, s)| paper_rows(s)).collect();
    for i in 0..rows.first().map_or(0, |r| r.len()) {
        let (label, paper, _) = rows[0][i];
        out.push_str(&format!("{label:<28} {paper:>8.3}"));
        for r in &rows {
            let ours = r[i].2;
            let dev = 100.0 * (ours - paper) / paper;
            out.push_str(&format!(" {:>14.4} ({:>+6.1}%)", ours, dev));
        }
        out.push('\n');
    }
    for (title, s) in runs {
        out.push_str(&format!(
            "{title}: fallen {}, peak torque {:.3} N m, peak friction {:.3}, min vertical reaction {:.3} N\n",
            s.fallen, s.peak_torque, s.peak_friction, s.min_reaction_y
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_clipped_to_the_rectangle() {
        let (lo, hi) = ((0.0, 0.0), (10.0, 10.0));
        // inside: unchanged
        assert_eq!(clip_segment((1.0, 2.0), (3.0, 4.0), lo, hi), Some(((1.0, 2.0), (3.0, 4.0))));
        // across: cut at the edges, on the same line
        let ((ax, ay), (bx, by)) = clip_segment((-10.0, 5.0), (20.0, 5.0), lo, hi).unwrap();
        assert_eq!((ax, ay, bx, by), (0.0, 5.0, 10.0, 5.0));
        // a diagonal from far outside to the centre enters at the corner
        let ((ax, ay), _) = clip_segment((-1e30, -1e30), (5.0, 5.0), lo, hi).unwrap();
        assert!(ax.abs() < 1e-12 && ay.abs() < 1e-12, "{ax} {ay}");
        // outside, parallel to an edge or beside the rectangle: nothing
        assert_eq!(clip_segment((-5.0, -1.0), (20.0, -1.0), lo, hi), None);
        assert_eq!(clip_segment((11.0, 0.0), (20.0, 10.0), lo, hi), None);
        // end points whose difference overflows, and non-finite ones
        let ((ax, _), (bx, _)) = clip_segment((-Real::MAX, 5.0), (Real::MAX, 5.0), lo, hi).unwrap();
        assert_eq!((ax, bx), (0.0, 10.0));
        assert_eq!(clip_segment((Real::NAN, 0.0), (1.0, 1.0), lo, hi), None);
        assert_eq!(clip_segment((0.0, 0.0), (Real::INFINITY, 1.0), lo, hi), None);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(0.0, 1.0), "0");
        assert_eq!(tick(2.5, 1.0), "2.5");
        assert_eq!(tick(-0.125, 1.0), "-0.125");
        assert_eq!(tick(10000.0, 1.0), "10000");
        assert_eq!(tick(100000.0, 1.0), "1.00e5");
        assert_eq!(tick(1e20, 1.0), "1.00e20");
        assert_eq!(tick(-2e-7, 1.0), "-2.00e-7");
        // round-off of the axis's steps at zero, and small values on a small axis
        assert_eq!(tick(-1.11e-16, 0.5), "0");
        assert_eq!(tick(0.0, 0.0), "0");
        assert_eq!(tick(-2e-7, 1e-6), "-2.00e-7");
    }

    #[test]
    fn plot_ranges_never_overflow_nor_vanish() {
        assert_eq!(padded_range(0.0, 10.0, 0.0), (0.0, 10.0));
        let (a, b) = padded_range(0.0, 10.0, 0.05);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        for (lo, hi) in
            [(-Real::MAX, Real::MAX), (1e300, 1e300), (-1e-300, 1e-300), (5.0, 5.0), (-1e20, 1e20)]
        {
            let (a, b) = padded_range(lo, hi, 0.06);
            assert!(a.is_finite() && b.is_finite() && a < b, "{lo} {hi}: {a} {b}");
            assert!(a <= lo.max(-Real::MAX / 4.0) && b >= hi.min(Real::MAX / 4.0), "{lo} {hi}: {a} {b}");
        }
    }

    /// A trace of the double pendulum with the given joint angles and reactions.
    fn trace(model: &Model, rows: &[[Real; 4]]) -> Trace {
        let joints = model.joint_names_in_order();
        let mut names = vec!["t".to_string()];
        names.extend(joints.iter().cloned());
        names.extend(["reaction_x".to_string(), "reaction_y".to_string(), "Y1".to_string()]);
        let mut columns = vec![Vec::new(); names.len()];
        for (k, r) in rows.iter().enumerate() {
            columns[0].push(k as Real * 0.05);
            columns[1].push(r[0]);
            columns[2].push(r[1]);
            columns[3].push(r[2]);
            columns[4].push(r[3]);
            columns[5].push(r[3]);
        }
        Trace { names, columns }
    }

    #[test]
    fn any_finite_trace_renders() {
        let model = crate::multibody::models::double_pendulum();
        let dir = std::env::temp_dir().join(format!("planar-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // reactions of 1e300 N (an arrow 1e300 m long), angles near the sine kernel's range,
        // values at the extremes of f64 in the plotted columns
        let rows = [
            [0.1, -0.2, -3e20, 1e300],
            [1e9, -1e9, Real::MAX, -Real::MAX],
            [0.0, 0.0, 1e-300, -1e-300],
            [0.3, 0.1, 0.0, 5.0],
        ];
        let t = trace(&model, &rows);
        save_gif(&t, &model, &dir.join("a.gif"), 20.0).unwrap();
        let mut dec =
            gif::DecodeOptions::new().read_info(std::fs::File::open(dir.join("a.gif")).unwrap()).unwrap();
        let mut frames = 0;
        while dec.read_next_frame().unwrap().is_some() {
            frames += 1;
        }
        assert_eq!(frames, 4);
        for name in PLOT_NAMES {
            save_plot(&t, &model, name, &dir.join(name)).unwrap();
            assert!(std::fs::metadata(dir.join(name)).unwrap().len() > 1000);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_long_run_becomes_a_time_lapse() {
        let model = crate::multibody::models::double_pendulum();
        let dir = std::env::temp_dir().join(format!("planar-lapse-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // 3000 rows 0.05 s apart: 150 s at 20 frames per second would be 3000 frames
        let rows: Vec<[Real; 4]> = (0..3000).map(|k| [0.001 * k as Real, 0.0, 0.0, 10.0]).collect();
        save_gif(&trace(&model, &rows), &model, &dir.join("b.gif"), 20.0).unwrap();
        let mut dec =
            gif::DecodeOptions::new().read_info(std::fs::File::open(dir.join("b.gif")).unwrap()).unwrap();
        let mut frames = 0;
        while dec.read_next_frame().unwrap().is_some() {
            frames += 1;
        }
        assert_eq!(frames, MAX_GIF_FRAMES);
        assert!(save_gif(&trace(&model, &rows), &model, &dir.join("c.gif"), 0.0).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
