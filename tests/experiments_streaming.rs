//! A run's summary does not depend on how much of its trace is kept: the rows handed out one by
//! one are the full trace's rows, a decimated store keeps an evenly spaced subset of them with
//! the last one, and an interrupted run summarises exactly the rows it recorded.

use planar::balance::experiment::{Experiment, ExperimentSpec, Record, TraceStore};

/// Section 5, cut to 15 s (across the G switch at 13.5 s), with the comparison run.
fn spec() -> ExperimentSpec {
    let mut s = ExperimentSpec::paper_section5();
    s.duration = 15.0;
    s
}

/// Runs with `store`, collecting the rows handed out by `last_row`.
fn run(store: TraceStore) -> (Record, Vec<Vec<f64>>) {
    let mut e = Experiment::with_store(spec(), store).unwrap();
    let mut rows = Vec::new();
    loop {
        let more = e.step();
        if let Some(r) = e.last_row() {
            rows.push(r.to_vec());
        }
        if !more {
            break;
        }
    }
    e.record_final();
    if let Some(r) = e.last_row() {
        rows.push(r.to_vec());
    }
    (e.finish(), rows)
}

#[test]
fn the_summary_is_the_same_whatever_is_kept() {
    let (full, streamed) = run(TraceStore::Full);
    let (dec, _) = run(TraceStore::Decimated { max_rows: 100 });
    let (none, _) = run(TraceStore::None);
    assert_eq!(full.summary, dec.summary);
    assert_eq!(full.summary, none.summary);
    assert_eq!(full.summary.rows, 15001);
    assert_eq!(full.summary.segments.len(), 2, "both sides of the switch");
    assert!(none.trace.is_empty());
    // the rows handed out are the stored trace's rows, in order
    assert_eq!(streamed.len(), full.trace.len());
    for (k, row) in streamed.iter().enumerate() {
        for (c, x) in row.iter().enumerate() {
            assert_eq!(*x, full.trace.columns[c][k], "row {k}, column {}", full.trace.names[c]);
        }
    }
}

#[test]
fn a_decimated_trace_is_an_evenly_spaced_subset_with_the_last_row() {
    let (full, _) = run(TraceStore::Full);
    let (dec, _) = run(TraceStore::Decimated { max_rows: 100 });
    let t = dec.trace.column("t").unwrap();
    let t_full = full.trace.column("t").unwrap();
    assert!(t.len() <= 101 && t.len() > 50, "{} rows", t.len());
    assert_eq!(t.last(), t_full.last(), "the final sample is kept");
    // 15001 rows thinned to at most 100: every 256th row (15001 / 256 = 58.6, the next
    // doubling would leave 30)
    let stride = 256;
    for (k, &tk) in t.iter().enumerate().take(t.len() - 1) {
        assert_eq!(tk, t_full[k * stride], "row {k}");
    }
    // each kept row is the full trace's row
    for (c, name) in dec.trace.names.iter().enumerate() {
        for k in 0..t.len() - 1 {
            assert_eq!(dec.trace.columns[c][k], full.trace.columns[c][k * stride], "{name}");
        }
    }
    assert!(Experiment::with_store(spec(), TraceStore::Decimated { max_rows: 1 }).is_err());
}

#[test]
fn an_interrupted_run_summarises_what_it_recorded() {
    let mut e = Experiment::with_store(spec(), TraceStore::Full).unwrap();
    for _ in 0..2000 {
        assert!(e.step());
    }
    e.interrupt();
    assert!(!e.step(), "no step after an interrupt");
    let r = e.finish();
    assert!(r.summary.interrupted);
    // 2000 rows of the steps and the final sample at t = 2 s
    assert_eq!(r.trace.len(), 2001);
    assert_eq!(r.summary.rows, 2001);
    assert_eq!(r.summary.duration, 2.0);
    assert_eq!(*r.trace.column("t").unwrap().last().unwrap(), 2.0);
    assert!(r.summary.comparison_fall.is_none());
}
