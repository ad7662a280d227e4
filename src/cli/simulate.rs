//! `planar simulate [SCENARIO.toml] [--out DIR]`: runs a balance experiment and writes
//! `trace.csv`, `summary.json`, the PNG plots of figure 5 (a)-(e) and `robot.gif`. Without a
//! scenario it runs the paper's section 5 into `results/section5/` and prints the table of our
//! numbers beside the paper's, for both readings of dY1/dt in eq. 32.
//!
//! 1. read and check the scenario, set up the experiment (which checks the robot, the support
//!    and every setting), estimate the size of the trace and check the output directory:
//!    nothing is created before all of this has passed;
//! 2. take the output directory ([`planar::output::OutputDir`]: its lock, planar's old outputs
//!    removed);
//! 3. run, streaming every recorded row to `trace.csv` (memory stays bounded: the plots and the
//!    GIF are drawn from at most [`PLOT_ROWS`] evenly spaced rows); Ctrl-C stops the run, which
//!    then writes what it has, with `"interrupted": true` in the summary, and exits with 130;
//! 4. write the summary, the plots and the GIF, each under a temporary name renamed into place;
//! 5. print the summary (and the paper's table).

use super::{Failure, RunResult, out};
use indicatif::{ProgressBar, ProgressStyle};
use planar::balance::Y1Dot;
use planar::balance::experiment::{Experiment, ExperimentSpec, Record, TraceStore};
use planar::output::{OutputDir, check_dir};
use planar::report;
use planar::scenario::Scenario;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The files of earlier versions' runs that a run removes as stale (it never writes them).
const FORMER_NAMES: [&str; 6] = report::FORMER_PLOT_NAMES;

/// Every file a run writes into its output directory, then the former names: these, and only
/// these, are removed from it before a new run writes.
pub const OUTPUT_NAMES: [&str; 15] = [
    "trace.csv",
    "summary.json",
    report::PLOT_NAMES[0],
    report::PLOT_NAMES[1],
    report::PLOT_NAMES[2],
    report::PLOT_NAMES[3],
    report::PLOT_NAMES[4],
    report::PLOT_NAMES[5],
    "robot.gif",
    FORMER_NAMES[0],
    FORMER_NAMES[1],
    FORMER_NAMES[2],
    FORMER_NAMES[3],
    FORMER_NAMES[4],
    FORMER_NAMES[5],
];

/// The most rows the plots and the GIF are drawn from (runs with more are thinned evenly).
pub const PLOT_ROWS: usize = 20_000;

/// The largest CSV value, in bytes with its separator (`-2.2250738585072014e-308,`): the
/// estimate of a trace's size is an upper bound.
const BYTES_PER_VALUE: f64 = 25.0;

/// Set by the first Ctrl-C.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Arguments of `planar simulate`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Scenario file (TOML); the built-in paper section 5 when absent.
    pub scenario: Option<PathBuf>,
    /// Output directory (default: the scenario's `output.dir`, else `results/<file stem>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The largest `trace.csv` to write, in MB (default: the scenario's `output.max_trace_mb`,
    /// else 1000); a run whose trace could be larger is refused before it starts.
    #[arg(long, value_name = "MB", allow_negative_numbers = true)]
    pub max_trace_mb: Option<f64>,
}

/// Ctrl-C: the first one asks the run to stop and write what it has, a second one exits at once.
fn install_interrupt_handler() {
    // a handler is set once per process; a second call (a library user running twice) keeps it
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
}

/// The size `trace.csv` can reach, in bytes (an upper bound: every value at its longest).
fn trace_bytes_bound(e: &Experiment, spec: &ExperimentSpec) -> f64 {
    let rows = (e.steps() / spec.record_every.max(1) + 2) as f64;
    let cols = e.names().len() as f64;
    rows * cols * BYTES_PER_VALUE
}

/// Runs one experiment to its end, or to Ctrl-C, with a progress bar once it has taken more
/// than a second, streaming every recorded row into `csv`.
fn run_streaming(mut e: Experiment, label: &str, csv: &mut dyn Write) -> Result<Record, Failure> {
    let io = |err: std::io::Error| Failure::from(format!("trace.csv: {err}"));
    report::write_csv_header(e.names(), &mut *csv).map_err(io)?;
    let start = Instant::now();
    let total = e.steps() as u64;
    let mut bar: Option<ProgressBar> = None;
    let mut k = 0u64;
    loop {
        // the step that ends the run records a row too
        let more = e.step();
        if let Some(row) = e.last_row() {
            report::write_csv_row(row, &mut *csv).map_err(io)?;
        }
        if !more {
            break;
        }
        k += 1;
        if k.is_multiple_of(256) {
            if INTERRUPTED.load(Ordering::SeqCst) {
                e.interrupt();
            }
            match &bar {
                Some(b) => b.set_position(e.steps_done() as u64),
                None if start.elapsed() > Duration::from_secs(1) => {
                    let b = ProgressBar::new(total);
                    b.set_style(
                        ProgressStyle::with_template("{msg} [{bar:40}] {percent}% ({eta})")
                            .unwrap_or_else(|_| ProgressStyle::default_bar()),
                    );
                    b.set_message(label.to_string());
                    b.set_position(e.steps_done() as u64);
                    bar = Some(b);
                }
                None => {}
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    e.record_final();
    if let Some(row) = e.last_row() {
        report::write_csv_row(row, &mut *csv).map_err(io)?;
    }
    Ok(e.finish())
}

/// The other reading of dY1/dt, for the paper's table.
fn other_reading(spec: &ExperimentSpec) -> (ExperimentSpec, &'static str, &'static str) {
    let mut other = spec.clone();
    other.compare_without_feedforward = false;
    let (this_name, other_name) = match other.settings.y1_dot {
        Y1Dot::Neglect => ("dY1/dt neglected", "dY1/dt exact"),
        _ => ("dY1/dt exact", "dY1/dt neglected"),
    };
    other.settings.y1_dot = match other.settings.y1_dot {
        Y1Dot::Neglect => Y1Dot::Exact,
        _ => Y1Dot::Neglect,
    };
    (other, this_name, other_name)
}

/// A run that passed every check: what [`execute`] needs.
pub struct Prepared {
    /// The scenario.
    pub scenario: Scenario,
    /// The output directory (not created yet).
    pub dir: PathBuf,
    /// The experiment, set up.
    pub experiment: Experiment,
    /// The paper table's run with the other reading of dY1/dt, set up.
    pub other: Option<Experiment>,
}

/// Reads the scenario the arguments name (the built-in section 5 without one).
pub fn read_scenario(args: &Args) -> Result<Scenario, Failure> {
    match &args.scenario {
        Some(p) => Ok(Scenario::from_file(p).map_err(|e| e.to_string())?),
        None => Ok(Scenario::paper_section5()),
    }
}

/// Step 1: every check (the experiment's setup, the trace's size, the output directory);
/// nothing is created.
pub fn prepare(scenario: Scenario, args: &Args) -> Result<Prepared, Failure> {
    let dir = args.out.clone().or_else(|| scenario.outputs.dir.clone()).unwrap_or_else(|| {
        let stem = args.scenario.as_ref().and_then(|p| p.file_stem()).map_or("run".into(), |s| s.to_owned());
        PathBuf::from("results").join(stem)
    });
    let spec = &scenario.spec;
    let pictures = scenario.outputs.plots || scenario.outputs.gif;
    let store = if pictures { TraceStore::Decimated { max_rows: PLOT_ROWS } } else { TraceStore::None };
    let e = Experiment::with_store(spec.clone(), store).map_err(|e| format!("{}: {e}", scenario.name))?;
    let other = if scenario.outputs.paper_table {
        let (other, _, _) = other_reading(spec);
        Some(Experiment::with_store(other, TraceStore::None).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let cap_mb = args.max_trace_mb.unwrap_or(scenario.outputs.max_trace_mb);
    if !(cap_mb.is_finite() && cap_mb > 0.0) {
        return Err(format!("--max-trace-mb: must be a positive number of MB, got {cap_mb}").into());
    }
    let bound = trace_bytes_bound(&e, spec);
    if bound > cap_mb * 1e6 {
        let every = spec.record_every.max(1) as f64 * (bound / (cap_mb * 1e6)).ceil();
        return Err(format!(
            "{}: trace.csv could take up to {:.1} GB ({} steps, {} columns, every {} step(s) recorded), more than the cap of {cap_mb} MB; record fewer rows (simulation.record_every = {every}) or raise the cap (--max-trace-mb, output.max_trace_mb)",
            scenario.name,
            bound / 1e9,
            e.steps(),
            e.names().len(),
            spec.record_every.max(1),
        )
        .into());
    }
    check_dir(&dir).map_err(|e| e.to_string())?;
    Ok(Prepared { scenario, dir, experiment: e, other })
}

/// Runs the subcommand.
pub fn run(args: Args) -> RunResult {
    let scenario = read_scenario(&args)?;
    execute(prepare(scenario, &args)?)
}

/// Steps 2-5: takes the directory, runs, writes and prints.
pub fn execute(p: Prepared) -> RunResult {
    let Prepared { scenario, dir, experiment: e, other } = p;
    let spec = &scenario.spec;

    // 2. the directory, owned by this run until it ends
    let outdir = OutputDir::open(&dir, &OUTPUT_NAMES).map_err(|e| e.to_string())?;
    install_interrupt_handler();

    // 3. the run, its rows streamed to disk
    let t0 = Instant::now();
    let mut csv = outdir.file("trace.csv").map_err(|e| e.to_string())?;
    let record = run_streaming(e, &scenario.name, csv.writer())?;
    let elapsed = t0.elapsed();
    csv.commit().map_err(|e| e.to_string())?;
    let s = &record.summary;

    // 4. the other outputs, each whole or not at all
    let put = |name: &str, result: Result<PathBuf, planar::output::WriteError<report::ReportError>>| {
        result.map(|_| ()).map_err(|e| match e {
            planar::output::WriteError::Write(e) => Failure::from(e.to_string()),
            planar::output::WriteError::Output(e) => Failure::from(format!("{name}: {e}")),
        })
    };
    put(
        "summary.json",
        outdir.write_with("summary.json", |p| {
            std::fs::write(p, report::summary_text(s, &scenario.name)).map_err(|e| report::ReportError::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })
        }),
    )?;
    if scenario.outputs.plots {
        for name in report::PLOT_NAMES {
            put(name, outdir.write_with(name, |p| report::save_plot(&record.trace, &spec.model, name, p)))?;
        }
    }
    if scenario.outputs.gif {
        put(
            "robot.gif",
            outdir.write_with("robot.gif", |p| report::save_gif(&record.trace, &spec.model, p, 20.0)),
        )?;
    }

    // 5. the report on stdout
    out(&format!(
        "{}: {:.2} s simulated in {:.3} s ({} samples), outputs in {}\n",
        scenario.name,
        s.duration,
        elapsed.as_secs_f64(),
        s.rows,
        outdir.path().display()
    ));
    match &s.fall {
        Some(f) => {
            out(&format!("FELL at t = {:.3} s: {} (Gv(y2) = {:.3e} m/rad there)\n", f.t, f.kind, f.gv_y2))
        }
        None if s.interrupted => out("interrupted: no fall up to there\n"),
        None if s.limit_contacts > 0 => out("no fall, but the joints touched their limits (below)\n"),
        None => out("balanced throughout (no fall)\n"),
    }
    if s.limit_contacts > 0 {
        let list: Vec<String> = s
            .limit_events
            .iter()
            .take(5)
            .map(|c| format!("{} {} {:.4} at t = {:.3} s", c.joint, report::limit_name(c.kind), c.value, c.t))
            .collect();
        let more = s.limit_contacts.saturating_sub(list.len());
        out(&format!(
            "{} joint-limit contact{}{}{}\n",
            s.limit_contacts,
            if s.limit_contacts == 1 { "" } else { "s" },
            if list.is_empty() { String::new() } else { format!(": {}", list.join("; ")) },
            if more > 0 { format!("; {more} more in summary.json") } else { String::new() }
        ));
    }
    for w in &s.warnings {
        out(&format!("warning at t = {:.3} s: {}\n", w.t, w.message));
    }
    out(&format!(
        "Tc {:.4}-{:.4} s; peak torque {:.3} N m (torque margins {}); peak friction {:.3}; final c_x {:.3e} m\n",
        s.tc_min,
        s.tc_max,
        s.peak_torque,
        s.torque_margin.iter().map(|m| format!("{m:.3}")).collect::<Vec<_>>().join(", "),
        s.peak_friction,
        s.final_cx
    ));
    if spec.model.constraint_rows() > 0 {
        out(&format!("loop closure: largest residual {:.1e} after the step projections\n", s.loop_residual));
    }
    for g in &s.segments {
        out(&format!(
            "  {:>6.2}-{:<6.2} s: Y1 {:.2}..{:.2} (start {:.2}), max |y2 - y2c| {:.4}{}\n",
            g.t_start,
            g.t_end,
            g.y1_min,
            g.y1_max,
            g.y1_start,
            g.max_tracking_error,
            g.max_tracking_error_without_feedforward
                .map_or(String::new(), |e| format!(" (without feed-forward {e:.4})"))
        ));
    }
    if s.interrupted {
        return Err(Failure {
            message: format!(
                "interrupted at t = {:.3} s: {} holds the trace and summary up to there",
                s.duration,
                outdir.path().display()
            ),
            code: 130,
        });
    }
    if let Some(mut other) = other {
        let (_, this_name, other_name) = other_reading(spec);
        let mut k = 0u64;
        while other.step() {
            k += 1;
            if k.is_multiple_of(256) && INTERRUPTED.load(Ordering::SeqCst) {
                other.interrupt();
            }
        }
        let other = other.finish();
        if other.summary.interrupted {
            return Err(Failure {
                message: "interrupted during the paper table's second run".into(),
                code: 130,
            });
        }
        out(&format!("\n{}", report::paper_table(&[(this_name, s), (other_name, &other.summary)])));
    }
    Ok(())
}
