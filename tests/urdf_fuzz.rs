//! Fuzzing of the URDF loader through `planar inspect`'s own entry points: mutated fixture
//! text is loaded with the command line's options ([`inspect::load`]) and, when it loads,
//! described as `inspect` prints it ([`inspect::describe`], [`inspect::text`]). Every case must
//! give a model with finite numbers and a description without `null`, or a typed error; never
//! a panic or a hang (proptest turns a panic into a failing case and shrinks it).
//!
//! `PLANAR_FUZZ_CASES` sets the number of cases of each property (`scripts/fuzz.sh` runs
//! 100,000).

use planar::cli::inspect::{self, ModelArgs};
use planar_testkit::fuzz;
use proptest::prelude::*;

const FIXTURES: [&str; 8] = [
    include_str!("data/triple_pendulum_neg_y.urdf"),
    include_str!("data/gripper.urdf"),
    include_str!("data/four_bar.urdf"),
    include_str!("data/biped.urdf"),
    include_str!("data/fixed_inertials.urdf"),
    include_str!("data/malformed/two_parents.urdf"),
    include_str!("data/slider_crank.urdf"),
    include_str!("data/mesh_shapes.urdf"),
];

/// Fragments that matter to an XML / URDF parser.
const TOKENS: [&str; 32] = [
    "<",
    ">",
    "/>",
    "</",
    "\"",
    "=",
    " ",
    "&",
    "&amp;",
    "<!--",
    "-->",
    "<![CDATA[",
    "nan",
    "inf",
    "-1",
    "1e308",
    "0 0 0",
    "0",
    "<link name=\"x\"/>",
    "<joint name=\"j\" type=\"revolute\">",
    "</joint>",
    "type=\"floating\"",
    "type=\"planar\"",
    "<mimic joint=\"q1\"/>",
    "<axis xyz=\"0 0 0\"/>",
    "<loop_joint name=\"l\" type=\"fixed\"><parent link=\"world\"/><child link=\"link1\"/></loop_joint>",
    "<inertia ixx=\"1\" ixy=\"5\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/>",
    "<mass value=\"-0\"/>",
    "\u{0}",
    "é",
    "${x}",
    "<xacro:if/>",
];

/// Loads `text` as `planar inspect` does and checks what it would print.
fn exercise(text: &str, args: &ModelArgs) -> Result<(), TestCaseError> {
    // a string that does not start with '<' would be read as a path: keep it XML
    let text = if text.trim_start().starts_with('<') { text.to_string() } else { format!("<{text}") };
    if let Ok((model, report)) = inspect::load(&text, args) {
        prop_assert!(model.total_mass().is_finite());
        prop_assert!(report.links.iter().all(|l| l.mass.is_finite() && l.i_com.is_finite()));
        let json = inspect::describe(&model, &report).to_string();
        prop_assert!(!json.contains("null"), "{}", json);
        let _ = inspect::text(&model, &report);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(10_000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_urdf_never_panics(
        which in 0..FIXTURES.len(),
        mutations in proptest::collection::vec(fuzz::mutation(TOKENS.len()), 1..5),
        lock_nonplanar in any::<bool>(),
        floating in any::<bool>(),
        repair_inertia in any::<bool>(),
        lock_massless in any::<bool>(),
    ) {
        let text = fuzz::mutated(&FIXTURES, which, &mutations, &TOKENS);
        let args = ModelArgs { lock_nonplanar, floating, repair_inertia, lock_massless, ..ModelArgs::default() };
        exercise(&text, &args)?;
    }
}

/// Attribute values a URDF may carry, well-formed XML but often meaningless.
const VALUES: [&str; 16] = [
    "-1",
    "0",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e-308",
    "0 0 0",
    "1 2",
    "1 2 3 4",
    "abc",
    "",
    "0 0 1",
    "1 0 0",
    "3.14159 0 0",
    "world",
];

fn mutate_values(text: &str, edits: &[(usize, usize, bool)]) -> String {
    let mut s = text.to_string();
    for &(nth, value, drop_line) in edits {
        if drop_line {
            let lines: Vec<&str> = s.lines().collect();
            let k = nth % lines.len();
            s = lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, l)| *l)
                .collect::<Vec<_>>()
                .join("\n");
            continue;
        }
        let starts: Vec<usize> = s.match_indices("=\"").map(|(i, _)| i + 2).collect();
        if starts.is_empty() {
            continue;
        }
        let a = starts[nth % starts.len()];
        let Some(len) = s[a..].find('"') else { continue };
        s = format!("{}{}{}", &s[..a], VALUES[value], &s[a + len..]);
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(5_000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_values_never_panic(
        which in 0..FIXTURES.len(),
        edits in proptest::collection::vec((any::<usize>(), 0..VALUES.len(), proptest::bool::weighted(0.2)), 1..4),
        lock_nonplanar in any::<bool>(),
        density in proptest::option::of(0.0f64..100.0),
    ) {
        let text = mutate_values(FIXTURES[which], &edits);
        let args = ModelArgs { lock_nonplanar, density, ..ModelArgs::default() };
        exercise(&text, &args)?;
    }
}
