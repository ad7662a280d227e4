//! Fuzzing of atlas spec files: mutated spec text is read ([`AtlasSpec::parse`]) and, when it
//! passes, its first samples are evaluated and written as the CSV. Every case must end in a typed
//! error or in finite rows whose CSV reads back to the same bits, never in a panic or a NaN.

use planar::atlas::spec::AtlasSpec;
use planar_testkit::fuzz;
use proptest::prelude::*;
use std::path::Path;

const FIXTURES: [&str; 2] = [
    include_str!("../scenarios/triple_pendulum_atlas.toml"),
    "[robot]\nchain = { lengths = [0.3, 0.2, 0.1], masses = [1.0, 1.0, 1.0] }\nq0 = [0.0, 0.1, 0.2]\n[sample]\nkind = \"halton\"\ncount = 300\nseed = 3\n[[sample.axis]]\njoint = \"q3\"\nlo = -3.0\nhi = 3.0\n[[design]]\nlength_scale = 2.0\ninertia_scale = [2.0]\n",
];

/// Fragments that matter to TOML and to the spec's keys.
const TOKENS: [&str; 24] = [
    "[",
    "]",
    "=",
    "\"",
    "#",
    "\n",
    ",",
    ".",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "-1",
    "0",
    "1e20",
    "\n[[design]]\nmass_scale = [1e-300]\n",
    "\n[[design]]\nlength_scale = 1e300\n",
    "\n[[design]]\ng = [[0.0, 0.0], [0.0, 1.0]]\n",
    "\n[[sample.axis]]\njoint = \"q2\"\nlo = -1e308\nhi = 1e308\ncount = 2\n",
    "\n[flags]\nbad_gv = -1\n",
    "\n[mapping]\ng = [[1e-300, 0.0], [0.0, 1e300]]\n",
    "\nseed = 18446744073709551615\n",
    "\ncount = 1048576\n",
];

fn exercise(text: &str) -> Result<(), TestCaseError> {
    let Ok(spec) = AtlasSpec::parse(text, "fuzz.toml", Path::new("")) else { return Ok(()) };
    let atlas = &spec.atlas;
    let n = atlas.len().min(500);
    let rows = planar::atlas::run_rows(atlas, 0..n, 1, &|_| {}).map_err(TestCaseError::fail)?;
    prop_assert!(rows.iter().all(|x| x.is_finite()));
    let mut csv = Vec::new();
    planar::atlas::write_csv(atlas, &rows, &mut csv).unwrap();
    let back = planar::atlas::read_csv(atlas, std::str::from_utf8(&csv).unwrap(), "fuzz.csv")
        .map_err(TestCaseError::fail)?;
    prop_assert!(back.iter().zip(&rows).all(|(a, b)| a.to_bits() == b.to_bits()));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(300), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_atlas_specs_give_errors_or_finite_rows(
        which in 0..FIXTURES.len(),
        mutations in proptest::collection::vec(fuzz::mutation(TOKENS.len()), 1..5),
    ) {
        let text = fuzz::mutated(&FIXTURES, which, &mutations, &TOKENS);
        exercise(&text)?;
    }
}

#[test]
fn the_fixtures_themselves_are_valid() {
    for f in FIXTURES {
        let spec = AtlasSpec::parse(f, "fixture.toml", Path::new("")).unwrap();
        assert!(spec.atlas.len() >= 300);
        exercise(f).unwrap();
    }
}
