//! Heat maps of an atlas: one panel per design over the first two sampled joints (the other
//! sampled joints at their first grid value; every Halton sample, projected), or over the one
//! sampled joint and the designs; a colour bar with the quantity's unit.
//!
//! Samples without a value (no balanced pose, no velocity gain for Tc) are drawn grey. Cost:
//! O(samples drawn).

use crate::balance::atlas::{Atlas, Layout, Sampling, Status};
use crate::multibody::Real;
use crate::report::{register_font, tick};
use plotters::prelude::*;
use std::path::Path;

/// What a map shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Tc (s).
    Tc,
    /// Gv of y2 (m/rad).
    GvY2,
    /// The bad-pose mask: fine, bad y2, link on the ground, both, no value.
    BadPoses,
}

/// The maps a whole atlas writes, by file name.
pub const MAPS: [(&str, Quantity); 3] =
    [("tc.png", Quantity::Tc), ("gv_y2.png", Quantity::GvY2), ("bad_poses.png", Quantity::BadPoses)];

/// The most designs drawn side by side (the first ones; the CSV has them all).
pub const MAX_PANELS: usize = 8;

const GREY: RGBColor = RGBColor(190, 190, 190);

/// The mask's classes, their colours and names.
const CLASSES: [(RGBColor, &str); 4] = [
    (RGBColor(230, 230, 230), "fine"),
    (RGBColor(214, 39, 40), "bad y2"),
    (RGBColor(31, 119, 180), "link on ground"),
    (RGBColor(110, 40, 140), "both"),
];

/// A viridis-like colour map on [0, 1].
fn colour(t: Real) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] =
        [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as Real;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as Real;
    let mix = |a: u8, b: u8| (a as Real + (b as Real - a as Real) * f).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The value of a row to colour (None: no value).
fn value(lay: Layout, r: &[Real], q: Quantity) -> Option<Real> {
    let s = Status::from_code(r[Layout::STATUS]).unwrap_or(Status::Failed);
    let has = matches!(s, Status::Ok | Status::NoVelocityGain);
    match q {
        Quantity::Tc => (has && r[lay.tc()] > 0.0).then_some(r[lay.tc()]),
        Quantity::GvY2 => has.then_some(r[lay.gv()]),
        Quantity::BadPoses => has.then(|| r[lay.bad_y2()] + 2.0 * r[lay.ground()]),
    }
}

/// One cell: its panel, its centre and its half sizes in the panel's coordinates.
struct Cell {
    panel: usize,
    x: Real,
    y: Real,
    v: Option<Real>,
}

/// Draws the map of `quantity` for the rows of the whole `atlas` into a PNG at `path`.
pub fn heat_map(atlas: &Atlas, rows: &[Real], quantity: Quantity, path: &Path) -> Result<(), String> {
    register_font();
    let lay = atlas.layout();
    let w = lay.width();
    let axes = atlas.sampling().axes();
    let designs = atlas.designs();
    let poses = atlas.poses();
    let grid = matches!(atlas.sampling(), Sampling::Grid { .. });
    let two = axes.len() >= 2;
    // the poses drawn: a grid's first two axes (the others at their first value), or all
    let drawn = if grid && two { axes[0].count * axes[1].count } else { poses };
    let mut cells = Vec::with_capacity(drawn * designs.len());
    let mut point = vec![0.0; axes.len()];
    for d in 0..designs.len() {
        for k in 0..drawn {
            let r = &rows[(d * poses + k) * w..(d * poses + k + 1) * w];
            atlas.sampling().point(k, &mut point);
            let (panel, x, y) = if two { (d, point[0], point[1]) } else { (0, point[0], d as Real) };
            cells.push(Cell { panel, x, y, v: value(lay, r, quantity) });
        }
    }
    let panels = if two { designs.len().min(MAX_PANELS) } else { 1 };
    cells.retain(|c| c.panel < panels);
    // the colour scale spans the 1st to 99th percentile, so that a few poses near c_y = 0
    // (where Tc grows without bound) do not wash out the rest; the ends take the outliers
    let mut sorted: Vec<Real> = cells.iter().filter_map(|c| c.v).collect();
    sorted.sort_by(Real::total_cmp);
    let (mut lo, mut hi) = match sorted.len() {
        0 => (0.0, 1.0),
        k => (sorted[k / 100], sorted[k - 1 - k / 100]),
    };
    if quantity == Quantity::BadPoses {
        (lo, hi) = (0.0, 3.0);
    }
    if hi <= lo {
        hi = lo + 1e-9_f64.max(1e-9 * lo.abs());
    }
    let (xa, xb) = (axes[0].lo, axes[0].hi);
    let (ya, yb) = if two { (axes[1].lo, axes[1].hi) } else { (0.0, (designs.len() - 1) as Real) };
    // half a cell: a grid's spacing; Halton points are drawn as small squares
    let half = |a: Real, b: Real, n: usize| {
        let n = if grid { n.max(1) } else { (poses as Real).sqrt().ceil() as usize };
        if b > a && n > 1 { 0.5 * (b - a) / (n - 1) as Real } else { 0.5 }
    };
    let hx = half(xa, xb, axes[0].count);
    let hy = if two { half(ya, yb, axes[1].count) } else { 0.5 };
    let (title, unit) = match quantity {
        Quantity::Tc => ("Tc", "s"),
        Quantity::GvY2 => ("Gv(y2)", "m/rad"),
        Quantity::BadPoses => ("bad poses", ""),
    };
    let pw = 420u32;
    let width = pw * panels as u32 + 150;
    let root = BitMapBackend::new(path, (width, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (maps, bar) = root.split_horizontally(width - 150);
    let areas = maps.split_evenly((1, panels));
    let y_desc = if two { format!("{} (rad)", axes[1].joint) } else { "design".to_string() };
    for (p, area) in areas.iter().enumerate() {
        let caption =
            if two { format!("{title}: {}", designs[p].name) } else { format!("{title} by design") };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(52)
            .build_cartesian_2d((xa - hx)..(xb + hx), (ya - hy)..(yb + hy))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(format!("{} (rad)", axes[0].joint))
            .y_desc(y_desc.as_str())
            .x_label_formatter(&|v| tick(*v, 0.5 * (xb - xa)))
            .y_label_formatter(&|v| tick(*v, 0.5 * (yb - ya)))
            .draw()
            .map_err(|e| e.to_string())?;
        let (sx, sy) = if grid { (hx, hy) } else { (0.5 * hx, 0.5 * hy) };
        chart
            .draw_series(cells.iter().filter(|c| c.panel == p).map(|c| {
                let fill = match (c.v, quantity) {
                    (None, _) => GREY,
                    (Some(v), Quantity::BadPoses) => CLASSES[(v as usize).min(3)].0,
                    (Some(v), _) => colour((v - lo) / (hi - lo)),
                };
                Rectangle::new([(c.x - sx, c.y - sy), (c.x + sx, c.y + sy)], fill.filled())
            }))
            .map_err(|e| e.to_string())?;
    }
    // the colour bar (or the mask's legend) with the unit
    let bar = bar.margin(30, 30, 10, 10);
    if quantity == Quantity::BadPoses {
        let mut entries: Vec<(RGBColor, &str)> = CLASSES.to_vec();
        entries.push((GREY, "no value"));
        for (k, (c, name)) in entries.iter().enumerate() {
            let y = 20 + 28 * k as i32;
            bar.draw(&Rectangle::new([(0, y), (18, y + 18)], c.filled())).map_err(|e| e.to_string())?;
            bar.draw(&Text::new(*name, (24, y + 2), ("sans-serif", 13))).map_err(|e| e.to_string())?;
        }
    } else {
        let mut chart = ChartBuilder::on(&bar)
            .caption(format!("{title} ({unit}), 1-99 %"), ("sans-serif", 13))
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_label_style(("sans-serif", 12))
            .y_label_formatter(&|v| tick(*v, 0.5 * (hi - lo)))
            .draw()
            .map_err(|e| e.to_string())?;
        let steps = 100;
        chart
            .draw_series((0..steps).map(|k| {
                let a = lo + (hi - lo) * k as Real / steps as Real;
                let b = lo + (hi - lo) * (k + 1) as Real / steps as Real;
                Rectangle::new([(0.0, a), (1.0, b)], colour((k as Real + 0.5) / steps as Real).filled())
            }))
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// The fall / no-fall map of a sweep over its first two axes (one axis: a strip), the other
/// axes at their first value; `rows` are the sweep's rows (axis values, then `fell`, ...).
pub fn fall_map(sampling: &Sampling, rows: &[Vec<Real>], path: &Path) -> Result<(), String> {
    register_font();
    let axes = sampling.axes();
    let two = axes.len() >= 2;
    let drawn = if two { axes[0].count * axes[1].count } else { axes[0].count };
    let nk = axes.len();
    let (xa, xb) = (axes[0].lo, axes[0].hi);
    let (ya, yb) = if two { (axes[1].lo, axes[1].hi) } else { (0.0, 0.0) };
    let half =
        |a: Real, b: Real, n: usize| if b > a && n > 1 { 0.5 * (b - a) / (n - 1) as Real } else { 0.5 };
    let hx = half(xa, xb, axes[0].count);
    let hy = if two { half(ya, yb, axes[1].count) } else { 0.5 };
    let root = BitMapBackend::new(path, (640, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (map, legend) = root.split_horizontally(500);
    let mut chart = ChartBuilder::on(&map)
        .caption("fall / no fall", ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(52)
        .build_cartesian_2d((xa - hx)..(xb + hx), (ya - hy)..(yb + hy))
        .map_err(|e| e.to_string())?;
    let y_desc = if two { axes[1].joint.as_str() } else { "" };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(axes[0].joint.as_str())
        .y_desc(y_desc)
        .x_label_formatter(&|v| tick(*v, 0.5 * (xb - xa)))
        .y_label_formatter(&|v| tick(*v, 0.5 * (yb - ya).max(1.0)))
        .draw()
        .map_err(|e| e.to_string())?;
    const FELL: RGBColor = RGBColor(214, 39, 40);
    const KEPT: RGBColor = RGBColor(44, 160, 44);
    chart
        .draw_series(rows.iter().take(drawn).map(|r| {
            let (x, y) = (r[0], if two { r[1] } else { 0.0 });
            let fill = if r[nk] != 0.0 { FELL } else { KEPT };
            Rectangle::new([(x - hx, y - hy), (x + hx, y + hy)], fill.filled())
        }))
        .map_err(|e| e.to_string())?;
    let legend = legend.margin(40, 10, 10, 10);
    for (k, (c, name)) in [(FELL, "fell"), (KEPT, "balanced")].iter().enumerate() {
        let y = 20 + 28 * k as i32;
        legend.draw(&Rectangle::new([(0, y), (18, y + 18)], c.filled())).map_err(|e| e.to_string())?;
        legend.draw(&Text::new(*name, (24, y + 2), ("sans-serif", 13))).map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// The designs' Pareto view: median |Gv(y2)| against median Tc, one labelled point per design,
/// the Pareto set (`front`, design indices) in red.
pub fn pareto_view(
    names: &[String],
    points: &[(Real, Real)],
    front: &[usize],
    path: &Path,
) -> Result<(), String> {
    register_font();
    let (mut xa, mut xb, mut ya, mut yb) =
        (Real::INFINITY, Real::NEG_INFINITY, Real::INFINITY, Real::NEG_INFINITY);
    for &(x, y) in points {
        xa = xa.min(x);
        xb = xb.max(x);
        ya = ya.min(y);
        yb = yb.max(y);
    }
    if !(xa.is_finite() && ya.is_finite()) {
        (xa, xb, ya, yb) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: Real, b: Real| {
        let h = (0.15 * (b - a)).max(1e-6 * a.abs().max(1e-3));
        (a - h, b + h)
    };
    let ((xa, xb), (ya, yb)) = (pad(xa, xb), pad(ya, yb));
    let root = BitMapBackend::new(path, (640, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption("designs: median |Gv(y2)| and median Tc (Pareto set in red)", ("sans-serif", 15))
        .margin(12)
        .x_label_area_size(34)
        .y_label_area_size(56)
        .build_cartesian_2d(xa..xb, ya..yb)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("median |Gv(y2)| (m/rad)")
        .y_desc("median Tc (s)")
        .x_label_formatter(&|v| tick(*v, 0.5 * (xb - xa)))
        .y_label_formatter(&|v| tick(*v, 0.5 * (yb - ya)))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, (&(x, y), name)) in points.iter().zip(names).enumerate() {
        let c = if front.contains(&k) { RGBColor(214, 39, 40) } else { RGBColor(100, 100, 100) };
        chart.draw_series(std::iter::once(Circle::new((x, y), 5, c.filled()))).map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(Text::new(name.clone(), (x, y), ("sans-serif", 13))))
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
