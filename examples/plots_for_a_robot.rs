//! A robot built in code balancing on a pin while it follows commands, with every output of a
//! balance experiment: the trace (CSV), the summary (JSON), the plots of the paper's figure 5
//! (PNG) and an animation of the robot (GIF), written to `results/plots_for_a_robot/`.
//!
//! The robot is a chain of four uniform rods standing on the support joint `q1` (passive), the
//! heaviest at the bottom. With the defaults of `ExperimentSpec::new`, G is the identity:
//! `y2 = q2` is the joint that balances, and `y3 = (q3, q4)` follow their own commands.
//!
//! Run: `cargo run --release --example plots_for_a_robot`

use planar::balance::experiment::{ExperimentSpec, run};
use planar::output::OutputDir;
use planar::prelude::*;
use planar::report;
use std::io::Write;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // four rods along +y at q = 0: lengths (m) and masses (kg), joints q1..q4
    let links = [(0.4, 3.0), (0.35, 2.0), (0.3, 1.5), (0.25, 0.5)];
    let mut b = ModelBuilder::new();
    let (mut parent, mut at) = ("world".to_string(), 0.0);
    for (k, &(length, mass)) in links.iter().enumerate() {
        let body = format!("link{}", k + 1);
        let joint = JointSpec::revolute(&format!("q{}", k + 1)).at(0.0, at);
        b.add_body(&body, &parent, joint, Inertia::rod(mass, [0.0, 0.0], [0.0, length]))?;
        (parent, at) = (body, length);
    }
    let model = b.build()?;

    // 8 s: y2 steps to 0.3 rad and ramps to -0.2 rad; q3 swings once; q4 holds 0 (the default)
    let mut spec = ExperimentSpec::new(model, "q1");
    spec.duration = 8.0;
    spec.y2c = Command::new(
        0.0,
        vec![
            Segment::new(0.5, 2.5, Shape::Step { value: 0.3 }),
            Segment::new(2.5, 4.5, Shape::Ramp { from: 0.3, to: -0.2 }),
        ],
    )?;
    let swing = Shape::Sine { offset: 0.0, amplitude: 0.4, period: 2.0, phase: 0.0 };
    spec.y3c[0] = Command::new(0.0, vec![Segment::new(5.0, 7.0, swing)])?;
    let record = run(spec.clone())?;

    // the directory is this run's while it writes; each file appears whole or not at all
    let dir = OutputDir::open(Path::new("results/plots_for_a_robot"), &[])?;
    let mut csv = dir.file("trace.csv")?;
    report::write_csv(&record.trace, csv.writer())?;
    let mut written = vec![csv.commit()?];
    let mut json = dir.file("summary.json")?;
    json.writer().write_all(report::summary_text(&record.summary, "plots_for_a_robot").as_bytes())?;
    written.push(json.commit()?);
    for name in report::PLOT_NAMES {
        written.push(dir.write_with(name, |p| report::save_plot(&record.trace, &spec.model, name, p))?);
    }
    written.push(dir.write_with("robot.gif", |p| report::save_gif(&record.trace, &spec.model, p, 20.0))?);

    let s = &record.summary;
    println!("{}: {:.1} s simulated, {} rows recorded", report::outcome(s), s.duration, s.rows);
    println!("time constant Tc between {:.3} s and {:.3} s", s.tc_min, s.tc_max);
    println!("wrote into {}:", dir.path().display());
    for path in &written {
        let name = path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default();
        println!("  {name}");
    }
    Ok(())
}
