//! Our dynamics against independent reference values from Pinocchio 4.1 (C++ through its
//! Python bindings, PyPI `pin`).
//!
//! `tests/data/reference/pinocchio.json` was written by `benches/compare/reference.py` for three
//! kinds of mechanism:
//!
//! - `models`: the triple pendulum, the 6-link revolute-z chain and the sagittal biped, built in
//!   Pinocchio exactly as `planar_multibody::models` does (every joint axis along z, the
//!   mechanism in the x-y plane, gravity (0, -9.81, 0)), at q = 0 and at three random states;
//! - `trees`: six random planar trees of 3 to 10 bodies (branching, a forest on the world,
//!   revolute joints about +z and -z, prismatic joints along in-plane axes, two with a planar
//!   floating base, random placements and inertias), whose descriptions the file holds and
//!   which we rebuild here with `ModelBuilder`, at three random states each;
//! - `urdfs`: the planar URDFs of `tests/data` (the triple pendulums, fixed inertials, gripper,
//!   mesh shapes, biped) and the published double pendulum, Solo and Bolt (fixed and floating),
//!   read by Pinocchio's URDF parser in 3-D and by our loader, at two random states each.
//!
//! Each case stores Pinocchio's H (symmetrised CRBA), C (nonLinearEffects), tau = RNEA(q, qd,
//! qdd), qdd = ABA(q, qd, tau_in), the centre of mass in the plane, the derivatives
//! (computeRNEADerivatives at (q, qd, qdd), computeABADerivatives at (q, qd, tau_in)) and Minv.
//! Vectors and matrices are in Pinocchio's joint order (depth first), which each model lists by
//! name; the test maps it to our q order by name. The JSON is committed, so this test needs Rust
//! alone; to regenerate it see `benches/compare/README.md`.

use planar::multibody::urdf::{self, LoadOptions};
use planar::multibody::{
    AbaDerivatives, Data, ExternalForces, Inertia, JointSpec, Model, ModelBuilder, RneaDerivatives, aba,
    aba_derivatives, bias_forces, center_of_mass, crba, forward_dynamics_crba, models, rnea,
    rnea_derivatives,
};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};

#[derive(Deserialize)]
struct Reference {
    pinocchio_version: String,
    trees: HashMap<String, Tree>,
    urdfs: HashMap<String, UrdfRobot>,
    cases: Vec<Case>,
}

/// A random tree: bodies in our order, each on a joint to an earlier entry (0: the world).
#[derive(Deserialize)]
struct Tree {
    bodies: Vec<TreeBody>,
    /// Joint names in Pinocchio's q order.
    joints: Vec<String>,
}

#[derive(Deserialize)]
struct TreeBody {
    name: String,
    parent: usize,
    /// `revolute`, `revolute_cw`, `prismatic` or `floating`.
    joint: String,
    #[serde(default)]
    axis: Option<[f64; 2]>,
    /// x, y, theta of the joint frame in the parent body's frame.
    placement: [f64; 3],
    mass: f64,
    com: [f64; 2],
    i_com: f64,
}

#[derive(Deserialize)]
struct UrdfRobot {
    /// Relative to the repository root.
    path: String,
    options: UrdfOptions,
    plane_x: [f64; 3],
    plane_y: [f64; 3],
    /// Joint names in Pinocchio's q order.
    joints: Vec<String>,
}

#[derive(Deserialize)]
struct UrdfOptions {
    lock_nonplanar: bool,
    floating_base: bool,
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
/// The derivatives to 1e-11 of each matrix's scale (the ABA's are two solves deep).
const TOL_DERIVATIVES: f64 = 1e-11;

fn load() -> Reference {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/reference/pinocchio.json");
    let text = std::fs::read_to_string(path).expect("reference JSON is committed");
    serde_json::from_str(&text).expect("reference JSON parses")
}

/// A mechanism of the reference file as our model, with `perm[k]`, our q index of Pinocchio's
/// degree of freedom k.
struct Mechanism {
    model: Model,
    perm: Vec<usize>,
}

impl Mechanism {
    /// A vector of the reference file in our q order.
    fn ours(&self, reference: &[f64]) -> Vec<f64> {
        assert_eq!(reference.len(), self.perm.len(), "vector length");
        let mut out = vec![0.0; reference.len()];
        for (k, &i) in self.perm.iter().enumerate() {
            out[i] = reference[k];
        }
        out
    }

    /// Our vector in Pinocchio's order.
    fn vec(&self, ours: &[f64]) -> Vec<f64> {
        self.perm.iter().map(|&i| ours[i]).collect()
    }

    /// Our matrix, row-major in Pinocchio's order (as the reference file stores matrices).
    fn mat(&self, ours: &nalgebra::DMatrix<f64>) -> Vec<f64> {
        self.perm.iter().flat_map(|&r| self.perm.iter().map(move |&c| ours[(r, c)])).collect()
    }
}

/// `perm` from joint names in Pinocchio's order; every joint of `model` exactly once.
fn by_name(model: Model, names: &[String], what: &str) -> Mechanism {
    assert_eq!(names.len(), model.nv(), "{what}: {} names for {} joints", names.len(), model.nv());
    let perm: Vec<usize> = names
        .iter()
        .map(|n| model.joint_index(n).unwrap_or_else(|e| panic!("{what}: joint `{n}`: {e}")))
        .collect();
    let mut seen = perm.clone();
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen.len(), perm.len(), "{what}: a joint named twice");
    Mechanism { model, perm }
}

/// The tree of a description, with our `ModelBuilder`.
fn build_tree(name: &str, tree: &Tree) -> Model {
    let mut b = ModelBuilder::new();
    let mut link = vec!["world".to_string()];
    for body in &tree.bodies {
        let parent = &link[body.parent];
        let inertia = Inertia::new(body.mass, body.com, body.i_com);
        let [x, y, theta] = body.placement;
        let spec = match body.joint.as_str() {
            "floating" => {
                assert_eq!(body.placement, [0.0; 3], "{name}: a floating base sits on its parent's frame");
                b.add_floating_base(&body.name, parent, inertia).unwrap();
                link.push(body.name.clone());
                continue;
            }
            "revolute" => JointSpec::revolute(&body.name),
            "revolute_cw" => JointSpec::revolute_cw(&body.name),
            "prismatic" => {
                JointSpec::prismatic(&body.name, body.axis.expect("a prismatic joint has an axis"))
            }
            other => panic!("{name}: unknown joint kind `{other}`"),
        };
        b.add_body(&body.name, parent, spec.at_pose(x, y, theta), inertia).unwrap();
        link.push(body.name.clone());
    }
    b.build().unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn urdf_path(robot: &UrdfRobot) -> String {
    format!("{}/{}", env!("CARGO_MANIFEST_DIR"), robot.path)
}

fn load_urdf(name: &str, robot: &UrdfRobot) -> (Model, urdf::Report) {
    let options = LoadOptions {
        lock_nonplanar: robot.options.lock_nonplanar,
        floating_base: robot.options.floating_base,
        ..LoadOptions::default()
    };
    urdf::load(&urdf_path(robot), &options).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn mechanism(r: &Reference, name: &str) -> Mechanism {
    let identity = |model: Model| {
        let perm = (0..model.nv()).collect();
        Mechanism { model, perm }
    };
    match name {
        "triple_pendulum" => identity(models::triple_pendulum()),
        "revolute_chain_6" => identity(models::revolute_chain(6)),
        "sagittal_biped" => identity(models::sagittal_biped()),
        _ => {
            if let Some(tree) = r.trees.get(name) {
                by_name(build_tree(name, tree), &tree.joints, name)
            } else if let Some(robot) = r.urdfs.get(name) {
                by_name(load_urdf(name, robot).0, &robot.joints, name)
            } else {
                panic!("unknown mechanism `{name}` in the reference file")
            }
        }
    }
}

/// The group a mechanism belongs to, for the report of the worst differences.
fn group(r: &Reference, name: &str) -> &'static str {
    if r.trees.contains_key(name) {
        "trees"
    } else if r.urdfs.contains_key(name) {
        "urdfs"
    } else {
        "models"
    }
}

/// Largest `|ours - reference|` relative to `max(1, largest |reference|)`.
fn rel_err(ours: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(ours.len(), reference.len(), "sizes differ");
    let scale = reference.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    ours.iter().zip(reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale
}

/// The worst relative difference per quantity and group, printed when the test ends.
#[derive(Default)]
struct Worst(BTreeMap<(&'static str, &'static str), f64>);

impl Worst {
    /// Checks `ours` against `reference` (both in Pinocchio's order) within `tol`.
    #[allow(clippy::too_many_arguments)]
    fn check(
        &mut self,
        r: &Reference,
        what: &'static str,
        case: &Case,
        k: usize,
        ours: &[f64],
        reference: &[f64],
        tol: f64,
    ) {
        let e = rel_err(ours, reference);
        let w = self.0.entry((what, group(r, &case.mechanism))).or_insert(0.0);
        *w = w.max(e);
        assert!(
            e <= tol,
            "{what} of {} (case {k}) differs from Pinocchio by {e:.2e} (relative)\n ours {ours:?}\n pinocchio {reference:?}",
            case.mechanism
        );
    }

    fn print(&self) {
        for ((what, group), e) in &self.0 {
            eprintln!("{what} against Pinocchio ({group}): worst relative difference {e:.1e}");
        }
    }
}

/// Every case with its mechanism (built once per mechanism) and its state in our order.
fn for_each_case(mut f: impl FnMut(&Reference, usize, &Case, &Mechanism, &mut Data, [Vec<f64>; 4])) {
    let r = load();
    let mut built: HashMap<String, Mechanism> = HashMap::new();
    for (k, c) in r.cases.iter().enumerate() {
        let m = built.entry(c.mechanism.clone()).or_insert_with(|| mechanism(&r, &c.mechanism));
        let mut d = Data::new(&m.model);
        let state = [m.ours(&c.q), m.ours(&c.qd), m.ours(&c.qdd), m.ours(&c.tau_in)];
        f(&r, k, c, m, &mut d, state);
    }
}

#[test]
fn reference_file_covers_models_trees_and_urdfs() {
    let r = load();
    assert!(r.pinocchio_version.starts_with('4'), "made with Pinocchio {}", r.pinocchio_version);
    let count = |m: &str| r.cases.iter().filter(|c| c.mechanism == m).count();
    for m in ["triple_pendulum", "revolute_chain_6", "sagittal_biped"] {
        assert!(count(m) >= 3, "{m}: {} cases", count(m));
    }
    assert!(r.trees.len() >= 6, "{} trees", r.trees.len());
    for (name, tree) in &r.trees {
        assert!(count(name) >= 3, "{name}: {} cases", count(name));
        assert!((3..=10).contains(&tree.bodies.len()), "{name}: {} bodies", tree.bodies.len());
    }
    // what the trees exercise, together
    let bodies = || r.trees.values().flat_map(|t| &t.bodies);
    for kind in ["revolute", "revolute_cw", "prismatic", "floating"] {
        assert!(bodies().any(|b| b.joint == kind), "no tree has a `{kind}` joint");
    }
    assert!(bodies().any(|b| b.placement[2] != 0.0), "no rotated placement");
    assert!(
        r.trees.values().any(|t| t.bodies.iter().enumerate().any(|(k, b)| b.parent != k)),
        "no branching"
    );
    assert!(
        r.trees.values().any(|t| {
            let ours: Vec<&str> = t.bodies.iter().map(|b| b.name.as_str()).collect();
            let pinocchio: Vec<&str> = t.joints.iter().map(String::as_str).collect();
            ours != pinocchio
        }),
        "no tree whose numbering differs from Pinocchio's depth-first order"
    );
    assert!(r.urdfs.len() >= 8, "{} URDFs", r.urdfs.len());
    for (name, robot) in &r.urdfs {
        assert!(count(name) >= 2, "{name}: {} cases", count(name));
        // the plane the reference projected the centre of mass onto is the one our loader took
        let (_, report) = load_urdf(name, robot);
        assert_eq!(report.plane.x_axis, robot.plane_x, "{name}: planar x");
        assert_eq!(report.plane.y_axis, robot.plane_y, "{name}: planar y");
    }
    for c in &r.cases {
        // the states are as wide as the model
        let nv = mechanism(&r, &c.mechanism).model.nv();
        assert!(
            [&c.q, &c.qd, &c.qdd, &c.tau_in, &c.c, &c.rnea_tau, &c.aba_qdd].iter().all(|v| v.len() == nv)
        );
        assert_eq!(c.h.len(), nv);
    }
}

#[test]
fn mass_matrix_matches_pinocchio() {
    let mut worst = Worst::default();
    for_each_case(|r, k, c, m, d, [q, ..]| {
        let h = crba(&m.model, d, &q).unwrap();
        worst.check(r, "H", c, k, &m.mat(h), &c.h.concat(), TOL);
    });
    worst.print();
}

#[test]
fn bias_forces_match_pinocchio_nonlinear_effects() {
    let mut worst = Worst::default();
    for_each_case(|r, k, c, m, d, [q, qd, ..]| {
        let ours = bias_forces(&m.model, d, &q, &qd, ExternalForces::None).unwrap();
        worst.check(r, "C", c, k, &m.vec(ours.as_slice()), &c.c, TOL);
    });
    worst.print();
}

#[test]
fn rnea_matches_pinocchio() {
    let mut worst = Worst::default();
    for_each_case(|r, k, c, m, d, [q, qd, qdd, _]| {
        let ours = rnea(&m.model, d, &q, &qd, &qdd, ExternalForces::None).unwrap();
        worst.check(r, "RNEA tau", c, k, &m.vec(ours.as_slice()), &c.rnea_tau, TOL);
    });
    worst.print();
}

#[test]
fn aba_and_crba_forward_dynamics_match_pinocchio() {
    let mut worst = Worst::default();
    for_each_case(|r, k, c, m, d, [q, qd, _, tau_in]| {
        let ours = aba(&m.model, d, &q, &qd, &tau_in, ExternalForces::None).unwrap();
        worst.check(r, "ABA qdd", c, k, &m.vec(ours.as_slice()), &c.aba_qdd, TOL);
        let ours = forward_dynamics_crba(&m.model, d, &q, &qd, &tau_in, ExternalForces::None).unwrap();
        worst.check(r, "CRBA + LTDL qdd", c, k, &m.vec(ours.as_slice()), &c.aba_qdd, TOL);
    });
    worst.print();
}

#[test]
fn centre_of_mass_matches_pinocchio() {
    let mut worst = Worst::default();
    for_each_case(|r, k, c, m, d, [q, ..]| {
        let ours = center_of_mass(&m.model, d, &q).unwrap();
        worst.check(r, "centre of mass", c, k, &ours, &c.com, TOL);
    });
    worst.print();
}

/// The derivatives and Minv to 1e-11 of each matrix's scale (the ABA's are two solves deep).
#[test]
fn derivatives_match_pinocchio() {
    let mut worst = Worst::default();
    for_each_case(|r, k, c, m, d, [q, qd, qdd, tau_in]| {
        let model = &m.model;
        let mut inv = RneaDerivatives::new(model);
        rnea_derivatives(model, d, &mut inv, &q, &qd, &qdd, ExternalForces::None).unwrap();
        let mut fwd = AbaDerivatives::new(model);
        aba_derivatives(model, d, &mut fwd, &q, &qd, &tau_in, ExternalForces::None).unwrap();
        for (what, ours, reference) in [
            ("d tau / d q", inv.dtau_dq().clone(), &c.drnea_dq),
            ("d tau / d qd", inv.dtau_dqd().clone(), &c.drnea_dqd),
            ("d qdd / d q", fwd.dqdd_dq().clone_owned(), &c.daba_dq),
            ("d qdd / d qd", fwd.dqdd_dqd().clone_owned(), &c.daba_dqd),
            ("d qdd / d tau (Minv)", fwd.dqdd_dtau().clone_owned(), &c.daba_dtau),
        ] {
            worst.check(r, what, c, k, &m.mat(&ours), &reference.concat(), TOL_DERIVATIVES);
        }
    });
    worst.print();
}
