//! Our dynamics against independent reference values from Pinocchio 4.1 (C++ through its
//! Python bindings, PyPI `pin`).
//!
//! `tests/data/reference/pinocchio.json` was written by `benches/compare/reference.py`, which
//! builds the triple pendulum, the 6-link revolute-z chain and the sagittal biped in Pinocchio
//! exactly as `planar_multibody::models` does (every joint axis along z, the mechanism in the
//! x-y plane, gravity (0, -9.81, 0)) and stores, at q = 0 and at three random states, Pinocchio's
//! H (symmetrised CRBA), C (nonLinearEffects), tau = RNEA(q, qd, qdd), qdd = ABA(q, qd, tau_in),
//! the centre of mass, and the derivatives (computeRNEADerivatives at (q, qd, qdd),
//! computeABADerivatives at (q, qd, tau_in)). The JSON is committed, so this test needs Rust alone; to regenerate
//! it see `benches/compare/README.md`.

use planar::multibody::{
    AbaDerivatives, Data, ExternalForces, Model, RneaDerivatives, aba, aba_derivatives, bias_forces,
    center_of_mass, crba, forward_dynamics_crba, models, rnea, rnea_derivatives,
};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    pinocchio_version: String,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    mechanism: String,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    tau_in: Vec<f64>,
    #[serde(rename = "H")]
    h: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    c: Vec<f64>,
    rnea_tau: Vec<f64>,
    aba_qdd: Vec<f64>,
    com: Vec<f64>,
    drnea_dq: Vec<Vec<f64>>,
    drnea_dqd: Vec<Vec<f64>>,
    daba_dq: Vec<Vec<f64>>,
    daba_dqd: Vec<Vec<f64>>,
    daba_dtau: Vec<Vec<f64>>,
}

/// Relative tolerance: both libraries round differently, nothing more.
const TOL: f64 = 1e-12;

fn load() -> Reference {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/reference/pinocchio.json");
    let text = std::fs::read_to_string(path).expect("reference JSON is committed");
    serde_json::from_str(&text).expect("reference JSON parses")
}

fn model(name: &str) -> Model {
    match name {
        "triple_pendulum" => models::triple_pendulum(),
        "revolute_chain_6" => models::revolute_chain(6),
        "sagittal_biped" => models::sagittal_biped(),
        other => panic!("unknown mechanism `{other}` in the reference file"),
    }
}

/// Largest `|ours - reference|` relative to `max(1, largest |reference|)`.
fn rel_err(ours: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(ours.len(), reference.len(), "sizes differ");
    let scale = reference.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    ours.iter().zip(reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale
}

fn assert_close(what: &str, case: &Case, k: usize, ours: &[f64], reference: &[f64]) {
    let e = rel_err(ours, reference);
    assert!(
        e <= TOL,
        "{what} of {} (case {k}) differs from Pinocchio by {e:.2e} (relative)\n ours {ours:?}\n pinocchio {reference:?}",
        case.mechanism
    );
}

#[test]
fn reference_file_covers_the_three_mechanisms() {
    let r = load();
    assert!(r.pinocchio_version.starts_with('4'), "made with Pinocchio {}", r.pinocchio_version);
    for m in ["triple_pendulum", "revolute_chain_6", "sagittal_biped"] {
        let n = r.cases.iter().filter(|c| c.mechanism == m).count();
        assert!(n >= 3, "{m}: {n} cases");
    }
    for c in &r.cases {
        // the states are as wide as the model
        let nv = model(&c.mechanism).nv();
        assert!(
            [&c.q, &c.qd, &c.qdd, &c.tau_in, &c.c, &c.rnea_tau, &c.aba_qdd].iter().all(|v| v.len() == nv)
        );
        assert_eq!(c.h.len(), nv);
    }
}

#[test]
fn mass_matrix_matches_pinocchio() {
    for (k, c) in load().cases.iter().enumerate() {
        let m = model(&c.mechanism);
        let mut d = Data::new(&m);
        let h = crba(&m, &mut d, &c.q).unwrap();
        let n = m.nv();
        // row by row (nalgebra is column-major; H is symmetric, so compare rows explicitly)
        let ours: Vec<f64> =
            (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| h[(i, j)]).collect();
        let reference: Vec<f64> = c.h.iter().flatten().copied().collect();
        assert_close("H", c, k, &ours, &reference);
    }
}

#[test]
fn bias_forces_match_pinocchio_nonlinear_effects() {
    for (k, c) in load().cases.iter().enumerate() {
        let m = model(&c.mechanism);
        let mut d = Data::new(&m);
        let ours = bias_forces(&m, &mut d, &c.q, &c.qd, ExternalForces::None).unwrap();
        assert_close("C", c, k, ours.as_slice(), &c.c);
    }
}

#[test]
fn rnea_matches_pinocchio() {
    for (k, c) in load().cases.iter().enumerate() {
        let m = model(&c.mechanism);
        let mut d = Data::new(&m);
        let ours = rnea(&m, &mut d, &c.q, &c.qd, &c.qdd, ExternalForces::None).unwrap();
        assert_close("RNEA tau", c, k, ours.as_slice(), &c.rnea_tau);
    }
}

#[test]
fn aba_and_crba_forward_dynamics_match_pinocchio() {
    for (k, c) in load().cases.iter().enumerate() {
        let m = model(&c.mechanism);
        let mut d = Data::new(&m);
        let ours = aba(&m, &mut d, &c.q, &c.qd, &c.tau_in, ExternalForces::None).unwrap();
        assert_close("ABA qdd", c, k, ours.as_slice(), &c.aba_qdd);
        let ours = forward_dynamics_crba(&m, &mut d, &c.q, &c.qd, &c.tau_in, ExternalForces::None).unwrap();
        assert_close("CRBA + LTDL qdd", c, k, ours.as_slice(), &c.aba_qdd);
    }
}

#[test]
fn centre_of_mass_matches_pinocchio() {
    for (k, c) in load().cases.iter().enumerate() {
        let m = model(&c.mechanism);
        let mut d = Data::new(&m);
        let ours = center_of_mass(&m, &mut d, &c.q).unwrap();
        assert_close("centre of mass", c, k, &ours, &c.com);
    }
}

/// Row-major entries of `m`, as the reference file stores them.
fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows()).flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)])).collect()
}

/// The derivatives to 1e-11 of each matrix's scale (the ABA's are two solves deep).
#[test]
fn derivatives_match_pinocchio() {
    let mut worst: f64 = 0.0;
    for (k, c) in load().cases.iter().enumerate() {
        let m = model(&c.mechanism);
        let mut d = Data::new(&m);
        let mut inv = RneaDerivatives::new(&m);
        rnea_derivatives(&m, &mut d, &mut inv, &c.q, &c.qd, &c.qdd, ExternalForces::None).unwrap();
        let mut fwd = AbaDerivatives::new(&m);
        aba_derivatives(&m, &mut d, &mut fwd, &c.q, &c.qd, &c.tau_in, ExternalForces::None).unwrap();
        for (what, ours, reference) in [
            ("d tau / d q", inv.dtau_dq(), &c.drnea_dq),
            ("d tau / d qd", inv.dtau_dqd(), &c.drnea_dqd),
            ("d qdd / d q", fwd.dqdd_dq(), &c.daba_dq),
            ("d qdd / d qd", fwd.dqdd_dqd(), &c.daba_dqd),
            ("d qdd / d tau", fwd.dqdd_dtau(), &c.daba_dtau),
        ] {
            let reference: Vec<f64> = reference.concat();
            let e = rel_err(&rows(ours), &reference);
            worst = worst.max(e);
            assert!(e <= 1e-11, "{what} of {} (case {k}) differs from Pinocchio by {e:.2e}", c.mechanism);
        }
    }
    eprintln!("derivatives against Pinocchio: worst relative difference {worst:.1e}");
}
