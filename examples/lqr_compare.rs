//! The paper's controller against the LQR baseline on the section-5 schedule and on Bolt: the
//! tracking errors of y2 and y3 (RMS and max), the peak torque and friction, the behaviour at
//! the G switch and where y2's velocity gain is smallest, the fall (if any), and the cost of one
//! control step. Writes `comparison.md` (the table of docs/balance.md) and `y2_tracking.png`
//! (y2 of both controllers over the section-5 run) into the directory given (default
//! `results/lqr_compare`).
//!
//! Run: `cargo run --release --example lqr_compare -- [DIR]`

use planar::balance::experiment::{ControlLaw, Experiment, Record};
use planar::balance::lqr::LqrLaw;
use planar::balance::{Controller, Reference};
use planar::multibody::Real;
use planar::scenario::Scenario;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One run's numbers.
struct Row {
    name: String,
    /// Gains computed while running (LQR with gain scheduling), and the time of one (ns).
    relinearizations: Option<(usize, Real)>,
    record: Record,
    step_ns: Real,
    /// For the LQR: the time of the law alone ([`planar::balance::lqr::LqrLaw::torques`]).
    law_ns: Option<Real>,
}

/// The time before which both section-5 runs are up (the LQR falls just after it), so that
/// their errors are taken over the same window.
const COMMON_WINDOW: Real = 12.0;

/// RMS and max of `a - b` over the recorded rows with `t < t_end`.
fn error_stats(t: &[Real], a: &[Real], b: &[Real], t_end: Real) -> (Real, Real) {
    let (mut s, mut m, mut n) = (0.0, 0.0 as Real, 0usize);
    for k in 0..t.len().min(a.len()).min(b.len()) {
        if t[k] < t_end {
            let e = a[k] - b[k];
            s += e * e;
            m = m.max(e.abs());
            n += 1;
        }
    }
    ((s / n.max(1) as Real).sqrt(), m)
}

/// The largest `|y2 - y2c|` over `t0 <= t < t1` (None if the run has no rows there).
fn window_max(r: &Record, t0: Real, t1: Real) -> Option<Real> {
    let (t, y2, y2c) = (r.trace.column("t")?, r.trace.column("y2")?, r.trace.column("y2c")?);
    let mut m: Option<Real> = None;
    for k in 0..t.len() {
        if t[k] >= t0 && t[k] < t1 {
            m = Some(m.unwrap_or(0.0).max((y2[k] - y2c[k]).abs()));
        }
    }
    m
}

/// The median time of one controller step at the run's start state, with the reference of
/// t = 1 s (many repetitions of a short loop, so that a noisy neighbour shows as spread only).
fn time_step(controller: &Controller, spec: &planar::balance::experiment::ExperimentSpec) -> Real {
    let mut c = controller.clone();
    let mut reference = Reference::zero(spec.y3c.len() + 1);
    reference.set_commands(&spec.y2c, &spec.y3c, 1.0).expect("one command per y3");
    let (q, qd) = (spec.q0.clone(), spec.qd0.clone());
    let reps = 2000;
    let mut samples: Vec<Real> = (0..25)
        .map(|_| {
            let start = Instant::now();
            for k in 0..reps {
                let t = 1.0 + 1e-9 * k as Real;
                std::hint::black_box(c.step(t, std::hint::black_box(&q), &qd, &reference).expect("step"));
            }
            start.elapsed().as_secs_f64() * 1e9 / reps as Real
        })
        .collect();
    samples.sort_by(|a, b| a.total_cmp(b));
    samples[samples.len() / 2]
}

/// The median time of the LQR law alone (reference state, gravity torques, `K x`).
fn time_law(controller: &Controller, spec: &planar::balance::experiment::ExperimentSpec) -> Option<Real> {
    let mut law = controller.lqr()?.clone();
    let sys = controller.system();
    let mut reference = Reference::zero(spec.y3c.len() + 1);
    reference.set_commands(&spec.y2c, &spec.y3c, 1.0).expect("one command per y3");
    let y_pos: Vec<Real> =
        std::iter::once(reference.y2[0]).chain(reference.y3.iter().map(|r| r[0])).collect();
    let y_vel: Vec<Real> =
        std::iter::once(reference.y2[1]).chain(reference.y3.iter().map(|r| r[1])).collect();
    let (q, qd) = (spec.q0.clone(), spec.qd0.clone());
    let mut tau = vec![0.0; q.len()];
    let reps = 2000;
    let mut samples: Vec<Real> = (0..25)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..reps {
                law.torques(sys, sys.mapping(), std::hint::black_box(&q), &qd, &y_pos, &y_vel, &mut tau)
                    .expect("law");
                std::hint::black_box(&tau);
            }
            start.elapsed().as_secs_f64() * 1e9 / reps as Real
        })
        .collect();
    samples.sort_by(|a, b| a.total_cmp(b));
    Some(samples[samples.len() / 2])
}

/// The median time of one gain (linearisation and Riccati solve, [`LqrLaw::new`]) at the start.
fn time_gain(spec: &planar::balance::experiment::ExperimentSpec, controller: &Controller) -> Real {
    let ControlLaw::Lqr(w) = &spec.law else { return 0.0 };
    let mut samples: Vec<Real> = (0..15)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..20 {
                std::hint::black_box(LqrLaw::new(controller.system(), w, &spec.q0).expect("gain"));
            }
            start.elapsed().as_secs_f64() * 1e9 / 20.0
        })
        .collect();
    samples.sort_by(|a, b| a.total_cmp(b));
    samples[samples.len() / 2]
}

/// Runs a scenario file; `relinearize`: for an LQR scenario, the gain-scheduling distance to use
/// instead of the file's (`Some(None)`: the start's gain throughout).
fn run_scenario(file: &Path, relinearize: Option<Option<Real>>) -> Result<Row, Box<dyn std::error::Error>> {
    let mut s = Scenario::from_file(file)?;
    s.spec.compare_without_feedforward = false;
    s.spec.record_every = 1;
    if let (ControlLaw::Lqr(w), Some(d)) = (&mut s.spec.law, relinearize) {
        w.relinearize = d;
    }
    let name = match &s.spec.law {
        ControlLaw::Lqr(w) => match w.relinearize {
            Some(d) => format!("{}, gain scheduled every {d} rad", s.name),
            None => format!("{}, start's gain", s.name),
        },
        _ => s.name.clone(),
    };
    let mut e = Experiment::new(s.spec.clone())?;
    let step_ns = time_step(e.controller(), &s.spec);
    let law_ns = time_law(e.controller(), &s.spec);
    e.run();
    let gain_ns = time_gain(&s.spec, e.controller());
    let relinearizations = e.controller().lqr().map(|l| (l.relinearizations(), gain_ns));
    let record = e.finish();
    Ok(Row { name, relinearizations, record, step_ns, law_ns })
}

fn table(rows: &[Row]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| run | outcome | y2 error RMS / max, whole run | y2 error RMS / max, t < {COMMON_WINDOW} s | y3 error RMS / max, t < {COMMON_WINDOW} s | peak torque (N m) | peak friction | max y2 error 13.5-15 s (after the G switch) | min abs(Gv(y2)) (m/rad) at t | one control step (us; LQR law alone) | gains computed while running (us per gain) |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let tr = &r.record.trace;
        let s = &r.record.summary;
        let c = |n: &str| tr.column(n).unwrap();
        let (y2_rms, y2_max) = error_stats(c("t"), c("y2"), c("y2c"), Real::INFINITY);
        let (y2w_rms, y2w_max) = error_stats(c("t"), c("y2"), c("y2c"), COMMON_WINDOW);
        // every y3 coordinate's error, pooled
        let (mut y3_ss, mut y3_max, mut y3_n) = (0.0, 0.0 as Real, 0usize);
        for k in 0..r.record.trace.names.iter().filter(|n| n.starts_with("y3c")).count() {
            let sfx = if k == 0 { String::new() } else { format!("_{}", k + 1) };
            let (rms, max) =
                error_stats(c("t"), c(&format!("y3{sfx}")), c(&format!("y3c{sfx}")), COMMON_WINDOW);
            y3_ss += rms * rms;
            y3_max = y3_max.max(max);
            y3_n += 1;
        }
        let y3_rms = (y3_ss / y3_n.max(1) as Real).sqrt();
        let outcome = match &s.fall {
            Some(f) => format!("falls at {:.3} s ({})", f.t, f.kind),
            None => "balanced throughout".to_string(),
        };
        let switch = if r.record.switch_times.is_empty() {
            if s.fallen { "(fell before)".to_string() } else { "no switch".to_string() }
        } else {
            window_max(&r.record, 13.5, 15.0).map_or("(fallen before)".into(), |m| format!("{m:.4}"))
        };
        let (time, gv) = (tr.column("t").unwrap(), tr.column("Gv_y2").unwrap());
        let k = (0..gv.len()).min_by(|&a, &b| gv[a].abs().total_cmp(&gv[b].abs())).unwrap_or(0);
        let _ = writeln!(
            t,
            "| {} | {} | {:.4} / {:.4} | {:.4} / {:.4} | {:.4} / {:.4} | {:.3} | {:.3} | {} | {:.2e} at {:.2} s | {:.2}{} | {} |",
            r.name,
            outcome,
            y2_rms,
            y2_max,
            y2w_rms,
            y2w_max,
            y3_rms,
            y3_max,
            s.peak_torque,
            s.peak_friction,
            switch,
            gv[k].abs(),
            time[k],
            r.step_ns * 1e-3,
            r.law_ns.map_or(String::new(), |ns| format!(" ({:.2})", ns * 1e-3)),
            r.relinearizations.map_or("-".to_string(), |(k, ns)| format!("{k} ({:.0})", ns * 1e-3))
        );
    }
    t
}

/// y2's command and y2 under both controllers over the section-5 run.
fn plot(
    featherstone: &Record,
    lqr_fixed: &Record,
    lqr: &Record,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let _ = plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        include_bytes!("../assets/fonts/DejaVuSansMono.ttf"),
    );
    let root = BitMapBackend::new(path, (720, 300)).into_drawing_area();
    root.fill(&WHITE)?;
    let col = |r: &Record, n: &str| r.trace.column(n).unwrap().to_vec();
    let t_end = col(featherstone, "t").last().copied().unwrap_or(18.0);
    let mut chart = ChartBuilder::on(&root)
        .caption("y2 on the section-5 schedule", ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..t_end, -1.3..1.8)?;
    chart.configure_mesh().x_desc("t (s)").y_desc("y2 (rad)").max_light_lines(1).draw()?;
    let series = [
        ("y2c (command)", featherstone, "y2c", RGBColor(0, 0, 0)),
        ("y2, paper's controller", featherstone, "y2", RGBColor(31, 119, 180)),
        ("y2, LQR, start's gain", lqr_fixed, "y2", RGBColor(255, 127, 14)),
        ("y2, LQR, gain scheduled", lqr, "y2", RGBColor(214, 39, 40)),
    ];
    for (name, r, c, color) in series {
        let (t, y) = (col(r, "t"), col(r, c));
        let stride = (t.len() / 1500).max(1);
        chart
            .draw_series(LineSeries::new(
                t.iter().zip(&y).step_by(stride).map(|(a, b)| (*a, b.clamp(-1.3, 1.8))),
                color.stroke_width(2),
            ))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    // where the start's gain falls
    if let Some(f) = &lqr_fixed.summary.fall {
        chart.draw_series(std::iter::once(Cross::new(
            (f.t, 1.6),
            6,
            RGBColor(255, 127, 14).stroke_width(2),
        )))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).map_or_else(|| PathBuf::from("results/lqr_compare"), PathBuf::from);
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut rows = Vec::new();
    for (f, relinearize) in [
        ("section5.toml", None),
        ("section5_lqr.toml", Some(None)),
        ("section5_lqr.toml", None),
        ("bolt_point_foot.toml", None),
        ("bolt_point_foot_lqr.toml", None),
        ("bolt_point_foot_lqr.toml", Some(Some(0.1))),
    ] {
        rows.push(run_scenario(&scenarios.join(f), relinearize)?);
    }
    let t = table(&rows);
    print!("{t}");
    std::fs::create_dir_all(&dir)?;
    // written beside and renamed into place, so that a reader never sees half a file
    let tmp = dir.join(".comparison.md.tmp");
    std::fs::write(&tmp, &t)?;
    std::fs::rename(&tmp, dir.join("comparison.md"))?;
    let tmp = dir.join(".y2_tracking.tmp.png");
    plot(&rows[0].record, &rows[1].record, &rows[2].record, &tmp)?;
    std::fs::rename(&tmp, dir.join("y2_tracking.png"))?;
    println!("wrote {}", dir.display());
    Ok(())
}
