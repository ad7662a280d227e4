//! The scaling plot of the Pinocchio comparison: time against N on log-log axes for each
//! algorithm, ours and Pinocchio's, with the least-squares slopes of `log t` on `log N`.
//!
//! ```text
//! cargo bench --bench compare_plot -- results/compare/compare.csv out.png [results/compare/phases.txt]
//! ```
//!
//! Reads the CSV that `benches/compare/run.sh` writes (columns `algo,mech,dofs,ours_ns,
//! pinocchio_ns,...,ours_fast_ns,pinocchio_fast_ns`), uses the chain rows (`chainN`) and each
//! library's fastest round (`*_fast_ns`, the cells of the fast-state table; the medians `*_ns`
//! for a CSV without them). Without arguments (as under a plain
//! `cargo bench`) it prints its usage and exits successfully. With the `phases` output of the
//! `compare` bench it adds our rows 0 and 1 of H (what the balance model needs) against the
//! full CRBA. Text uses the repository's embedded DejaVu Sans Mono; should drawing text fail,
//! the plot is drawn again without text instead of failing.

use plotters::prelude::*;
use std::error::Error;

/// One algorithm's chain timings: `(N, ours ns, Pinocchio ns)`.
struct Series {
    algo: String,
    points: Vec<(f64, f64, f64)>,
}

impl Series {
    fn ours(&self) -> Vec<(f64, f64)> {
        self.points.iter().map(|p| (p.0, p.1)).collect()
    }
    fn pinocchio(&self) -> Vec<(f64, f64)> {
        self.points.iter().map(|p| (p.0, p.2)).collect()
    }
}

const PANELS: [(&str, &str); 6] = [
    ("fk", "forward kinematics"),
    ("crba", "CRBA"),
    ("rnea", "RNEA"),
    ("aba", "ABA"),
    ("fd_chol", "H + Cholesky FD"),
    ("com", "centre of mass"),
];

fn read_csv(path: &str) -> Result<Vec<Series>, Box<dyn Error>> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty CSV")?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).ok_or(format!("no column `{name}`"));
    // each library's fastest round (the fast-state table) where the CSV has it, else the
    // medians over rounds
    let (co, cp) = match (col("ours_fast_ns"), col("pinocchio_fast_ns")) {
        (Ok(o), Ok(p)) => (o, p),
        _ => (col("ours_ns")?, col("pinocchio_ns")?),
    };
    let (ca, cm, cd) = (col("algo")?, col("mech")?, col("dofs")?);
    let mut series: Vec<Series> = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < header.len() || !f[cm].starts_with("chain") {
            continue;
        }
        let p = (f[cd].parse()?, f[co].parse()?, f[cp].parse()?);
        match series.iter_mut().find(|s| s.algo == f[ca]) {
            Some(s) => s.points.push(p),
            None => series.push(Series { algo: f[ca].to_string(), points: vec![p] }),
        }
    }
    Ok(series)
}

/// Slope over all N and over N >= 12 (the asymptotic order shows there).
fn slopes(xy: &[(f64, f64)]) -> (f64, f64) {
    let tail: Vec<(f64, f64)> = xy.iter().copied().filter(|p| p.0 >= 12.0).collect();
    (slope(xy), if tail.len() >= 2 { slope(&tail) } else { f64::NAN })
}

/// Least-squares slope of `ln y` against `ln x`.
fn slope(xy: &[(f64, f64)]) -> f64 {
    let n = xy.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = xy.iter().map(|&(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// A named, coloured polyline `(x, y)`.
type Line<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

const OURS: RGBColor = RGBColor(200, 40, 40);
const PINOCCHIO: RGBColor = RGBColor(40, 80, 200);
const LIBM: RGBColor = RGBColor(120, 120, 120);

/// A log-log panel of `lines` (name, colour, points) with the slopes in the legend.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    lines: &[Line],
    text: bool,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let all = lines.iter().flat_map(|l| l.2.iter().map(|p| p.1));
    let (lo, hi) = all.fold((f64::MAX, 0.0f64), |(lo, hi), y| (lo.min(y), hi.max(y)));
    let mut b = ChartBuilder::on(area);
    b.margin(8);
    if text {
        b.caption(title, ("sans-serif", 16)).x_label_area_size(30).y_label_area_size(56);
    }
    let mut chart = b.build_cartesian_2d(
        (2.5f64..60.0).log_scale().with_key_points(vec![3.0, 6.0, 12.0, 24.0, 48.0]),
        (lo * 0.6..hi * 1.8).log_scale(),
    )?;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(8).y_labels(8);
    if text {
        mesh.x_desc("N")
            .y_desc("ns per call")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"));
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw()?;
    for (name, color, pts) in lines {
        let color = *color;
        let (all, tail) = slopes(pts);
        let line = chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?;
        if text {
            line.label(format!("{name}: slope {all:.2} (N>=12: {tail:.2})"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        }
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
    }
    Ok(())
}

/// `(phase, N, median ns)`.
type Phase = (String, f64, f64);

/// The phases of the chains from the `PHASE,ours,...` lines of `phases`.
fn read_phases(path: &str) -> Result<Vec<Phase>, Box<dyn Error>> {
    let mut out = Vec::new();
    for line in std::fs::read_to_string(path)?.lines() {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() == 6 && f[0] == "PHASE" && f[3].starts_with("chain") {
            out.push((f[2].to_string(), f[3]["chain".len()..].parse()?, f[4].parse()?));
        }
    }
    Ok(out)
}

fn draw(series: &[Series], phases: &[Phase], out: &str, text: bool) -> Result<(), Box<dyn Error>> {
    let root = BitMapBackend::new(out, (1600, 1100)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = if text {
        root.titled(
            "time per call against the number of links N (revolute-z chains), log-log; ours red, Pinocchio blue",
            ("sans-serif", 22),
        )?
    } else {
        root
    };
    let panels = root.split_evenly((3, 3));
    let find = |algo: &str| series.iter().find(|s| s.algo == algo);
    for (area, (algo, title)) in panels.iter().zip(PANELS) {
        let Some(s) = find(algo) else { continue };
        panel(area, title, &[("ours", OURS, s.ours()), ("Pinocchio", PINOCCHIO, s.pinocchio())], text)?;
    }
    // the floor: n sine-cosine pairs alone
    if let (Some(trig), Some(libm)) = (find("sincos"), find("sincos_libm")) {
        panel(
            &panels[6],
            "floor: n sin_cos alone",
            &[
                ("ours (spatial::trig)", OURS, trig.ours()),
                ("ours with f64::sin_cos", LIBM, libm.ours()),
                ("Pinocchio (libm sincos)", PINOCCHIO, trig.pinocchio()),
            ],
            text,
        )?;
    }
    // the ratio ours / Pinocchio of every algorithm
    let ratios: Vec<Line> = PANELS
        .iter()
        .enumerate()
        .filter_map(|(k, (algo, title))| {
            let s = find(algo)?;
            let color = Palette99::pick(k).to_rgba();
            let color = RGBColor(color.0, color.1, color.2);
            Some((*title, color, s.points.iter().map(|p| (p.0, p.1 / p.2)).collect()))
        })
        .collect();
    ratio_panel(&panels[7], &ratios, text)?;
    // what the balance model needs of H (rows 0 and 1, O(n)) against the full CRBA, ours
    let phase = |name: &str| -> Vec<(f64, f64)> {
        phases.iter().filter(|p| p.0 == name).map(|p| (p.1, p.2)).collect()
    };
    let (rows, full, gains) = (phase("crba_rows01"), phase("crba"), phase("balance_update"));
    if rows.len() >= 2 && full.len() >= 2 {
        let mut lines = vec![("full CRBA", LIBM, full), ("crba_rows(0, 1)", OURS, rows)];
        if gains.len() >= 2 {
            lines.push(("balance plant gains", RGBColor(30, 150, 60), gains));
        }
        panel(&panels[8], "ours: balance plant gains, rows 0, 1 of H, full CRBA", &lines, text)?;
    }
    root.present()?;
    Ok(())
}

/// Ours / Pinocchio against N (log N, linear ratio) with the target 1/4 dashed.
fn ratio_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lines: &[Line],
    text: bool,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let hi = lines.iter().flat_map(|l| l.2.iter().map(|p| p.1)).fold(1.0f64, f64::max);
    let mut b = ChartBuilder::on(area);
    b.margin(8);
    if text {
        b.caption("time ours / time Pinocchio (target 0.25 dashed)", ("sans-serif", 16))
            .x_label_area_size(30)
            .y_label_area_size(56);
    }
    let mut chart = b.build_cartesian_2d(
        (2.5f64..60.0).log_scale().with_key_points(vec![3.0, 6.0, 12.0, 24.0, 48.0]),
        0.0..hi * 1.05,
    )?;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(8).y_labels(8);
    if text {
        mesh.x_desc("N").x_label_formatter(&|v| format!("{v:.0}")).y_label_formatter(&|v| format!("{v:.2}"));
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw()?;
    chart.draw_series(DashedLineSeries::new(vec![(2.5, 0.25), (60.0, 0.25)], 6, 4, BLACK.stroke_width(1)))?;
    chart.draw_series(DashedLineSeries::new(vec![(2.5, 1.0), (60.0, 1.0)], 2, 4, BLACK.stroke_width(1)))?;
    for (name, color, pts) in lines {
        let color = *color;
        let line = chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?;
        if text {
            line.label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        }
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    Ok(())
}

/// The repository's embedded font (as the CLI's plots use), so that text needs no system font.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSansMono.ttf");

fn main() -> Result<(), Box<dyn Error>> {
    for style in [FontStyle::Normal, FontStyle::Bold] {
        // the embedded font is valid; a failure would only lose the text (handled below)
        let _ = plotters::style::register_font("sans-serif", style, FONT);
    }
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let (csv, out, phases) = match args.as_slice() {
        [csv, out] => (csv, out, Vec::new()),
        [csv, out, phases] => (csv, out, read_phases(phases)?),
        _ => {
            println!(
                "usage: cargo bench --bench compare_plot -- COMPARE_CSV OUT_PNG [PHASES] (nothing to do)"
            );
            return Ok(());
        }
    };
    let series = read_csv(csv)?;
    for s in &series {
        let ((o, ot), (p, pt)) = (slopes(&s.ours()), slopes(&s.pinocchio()));
        println!("slope {:12}: ours {o:.2} (N >= 12: {ot:.2}), Pinocchio {p:.2} (N >= 12: {pt:.2})", s.algo);
    }
    if let Err(e) = draw(&series, &phases, out, true) {
        eprintln!("drawing with text failed ({e}); drawing without text");
        draw(&series, &phases, out, false)?;
    }
    println!("wrote {out}");
    Ok(())
}
