//! Fuzzing of scenario files through `planar simulate`'s own entry points: mutated scenario text
//! is read ([`Scenario::from_str_in`]), checked ([`simulate::prepare`], which creates nothing)
//! and, when it passes, run for a few steps with its rows and summary written as the CLI writes
//! them. Every case must end in a typed error or in finite rows and a summary without `null`,
//! never in a panic, a hang or a file.
//!
//! Two mutators: edits of the raw text (mostly syntax errors, which must be reported with their
//! line), and new values for the keys of valid files (mostly values that parse and must be
//! checked). `PLANAR_FUZZ_CASES` sets the number of cases of each (`scripts/fuzz.sh` runs
//! 100,000).

use planar::cli::simulate::{self, Args};
use planar::report;
use planar::scenario::Scenario;
use planar_testkit::fuzz::{self, Mutation};
use proptest::prelude::*;
use std::path::Path;

const FIXTURES: [&str; 7] = [
    include_str!("../scenarios/section5.toml"),
    include_str!("../scenarios/double_pendulum_step_ramp.toml"),
    include_str!("../scenarios/chain6_smooth.toml"),
    include_str!("../scenarios/four_bar_knee.toml"),
    include_str!("../scenarios/gv_near_zero.toml"),
    include_str!("../scenarios/urdf_triple_pendulum.toml"),
    include_str!("../scenarios/bolt_point_foot.toml"),
];

/// Fragments that matter to TOML and to the scenario's keys.
const TOKENS: [&str; 36] = [
    "[",
    "]",
    "=",
    "\"",
    "'''",
    "#",
    "\n",
    ",",
    ".",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1",
    "0",
    "1e20",
    "-1e-300",
    "true",
    "\n[[commands.y2.segment]]\nkind = \"sine\"\nstart = 0.0\nend = 1e9\namplitude = 1e20\nperiod = 1e-9\n",
    "\n[[commands.y2.segment]]\nkind = \"polynomial\"\nstart = 0.0\nend = 1.0\ncoefficients = []\n",
    "\n[[commands.y3]]\ninitial = 1e300\n",
    "\n[mapping]\ng = [[0.0]]\n",
    "\n[[mapping.switch]]\nt = 0.0\ng = [[1e-300, 0.0], [0.0, 1e300]]\n",
    "\n[simulation]\nduration = 1e12\n",
    "\n[simulation]\ndt = 1e-12\n",
    "\nrecord_every = 0\n",
    "\ncontrol_rate = 7.0\n",
    "\n[controller]\np = 1e300\n",
    "\n[controller]\npoles = [[0.0, 0.0], [1.0, 1.0], [-1.0, 0.0], [-2.0, 0.0]]\n",
    "\n[output]\nmax_trace_mb = 1e-300\n",
    "\nsupport = \"q3\"\n",
    "\nq0 = { q1 = 1e300 }\n",
    "\nbalanced_start = true\n",
    "\n[robot.chain]\nlengths = [1e-300, 1e300]\nmasses = [0.0, 1.0]\n",
    "\u{0}",
    "é",
];

/// How many steps a passing scenario runs for.
const STEPS: usize = 30;

/// One fuzz case: text through the CLI's checks and, when they pass, a few steps.
fn exercise(text: &str, out: &Path) -> Result<(), TestCaseError> {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios"));
    let Ok(scenario) = Scenario::from_str_in(text, "fuzz.toml", dir) else { return Ok(()) };
    let args = Args { out: Some(out.to_path_buf()), ..Args::default() };
    let Ok(p) = simulate::prepare(scenario, &args) else { return Ok(()) };
    prop_assert!(!out.exists(), "prepare creates nothing");
    let mut e = p.experiment;
    let mut csv = Vec::new();
    report::write_csv_header(e.names(), &mut csv).unwrap();
    let cols = e.names().len();
    for _ in 0..STEPS {
        let more = e.step();
        if let Some(row) = e.last_row() {
            prop_assert_eq!(row.len(), cols);
            prop_assert!(row.iter().all(|x| x.is_finite()), "a non-finite value in a row");
            report::write_csv_row(row, &mut csv).unwrap();
        }
        if !more {
            break;
        }
    }
    e.interrupt();
    let record = e.finish();
    let summary = report::summary_text(&record.summary, "fuzz");
    prop_assert!(!summary.contains("null"), "{}", summary);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(2000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_give_errors_or_finite_runs(
        which in 0..FIXTURES.len(),
        mutations in proptest::collection::vec(fuzz::mutation(TOKENS.len()), 1..5),
    ) {
        let text = fuzz::mutated(&FIXTURES, which, &mutations, &TOKENS);
        let out = std::env::temp_dir().join(format!("planar-scenario-fuzz-{}", std::process::id()));
        exercise(&text, &out)?;
    }
}

/// Values a scenario key may be given: valid TOML, often meaningless.
const VALUES: [&str; 20] = [
    "-1",
    "0",
    "0.0",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e-308",
    "1e20",
    "1e-12",
    "\"\"",
    "\"q2\"",
    "[]",
    "[0.0]",
    "[[0.0, 1.0], [1.0, 0.0]]",
    "true",
    "{}",
    "1e9",
    "7",
    "\"xz\"",
];

/// `text` with the values of some `key = value` lines replaced, or some lines dropped.
fn mutate_values(text: &str, edits: &[(usize, usize, bool)]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for &(nth, value, drop_line) in edits {
        let assignments: Vec<usize> = (0..lines.len())
            .filter(|&k| !lines[k].trim_start().starts_with('#') && lines[k].contains(" = "))
            .collect();
        if assignments.is_empty() {
            break;
        }
        let k = assignments[nth % assignments.len()];
        if drop_line {
            lines.remove(k);
        } else {
            let key = lines[k].split(" = ").next().unwrap_or_default().to_string();
            lines[k] = format!("{key} = {}", VALUES[value]);
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(2000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn scenarios_with_mutated_values_give_errors_or_finite_runs(
        which in 0..FIXTURES.len(),
        edits in proptest::collection::vec((any::<usize>(), 0..VALUES.len(), proptest::bool::weighted(0.2)), 1..4),
    ) {
        let text = mutate_values(FIXTURES[which], &edits);
        let out = std::env::temp_dir().join(format!("planar-scenario-values-{}", std::process::id()));
        exercise(&text, &out)?;
    }
}

/// The mutations of the known reproducers stay errors or finite runs.
#[test]
fn known_hard_scenarios() {
    let out = std::env::temp_dir().join(format!("planar-scenario-known-{}", std::process::id()));
    let base = "[robot]\nmodel = \"double-pendulum\"\n";
    for tail in [
        "[commands.y2]\ninitial = 1e20\n",
        "[simulation]\nduration = 1e5\n",
        "[simulation]\nduration = 1e5\nrecord_every = 1000\n",
        "[mapping]\ng = [[1e-7]]\n",
        "[controller]\np = 1e300\n",
    ] {
        let text = format!("{base}{tail}");
        let r = exercise(&text, &out);
        assert!(r.is_ok(), "{tail}: {r:?}");
    }
    // the mutation engine itself: a deletion at a multi-byte character stays on a boundary
    let m = Mutation::Delete { at: 1, len: 2 };
    assert_eq!(fuzz::apply("éa", &m, &TOKENS), "a");
}
