//! `planar dynamics`: runs the binary, parses its JSON and checks it against the library.

mod common;
use common::{data, json, run, vec};
use planar::multibody::loops::{LoopData, evaluate_constraints};
use planar::multibody::urdf::{self, LoadOptions};
use planar::multibody::{Data, ExternalForces, aba, crba, models, rnea};
use serde_json::Value;

#[test]
fn pendulum_forward_and_inverse_dynamics() {
    let file = data("triple_pendulum_neg_y.urdf");
    let (q, qd, tau) = ([0.3, -0.5, 0.8], [0.2, 1.0, -0.4], [0.5, -0.1, 0.05]);
    let v = json(&[
        "dynamics",
        &file,
        "--q",
        "0.3,-0.5,0.8",
        "--qd",
        "0.2,1,-0.4",
        "--tau",
        "0.5,-0.1,0.05",
        "--json",
    ]);
    let m = models::triple_pendulum();
    let mut d = Data::new(&m);
    let h = crba(&m, &mut d, &q).unwrap().clone();
    let rows = v["H"].as_array().unwrap();
    for r in 0..3 {
        let row = vec(&rows[r]);
        for c in 0..3 {
            assert!((row[c] - h[(r, c)]).abs() < 1e-12);
        }
    }
    let qdd = aba(&m, &mut d, &q, &qd, &tau, ExternalForces::None).unwrap().clone();
    assert!(vec(&v["qdd"]).iter().zip(qdd.iter()).all(|(a, b)| (a - b).abs() < 1e-12));
    assert_eq!(v["joints"], serde_json::json!(["q1", "q2", "q3"]));
    assert!((v["mass"].as_f64().unwrap() - 1.5).abs() < 1e-15);
    // kinetic energy = qd^T H qd / 2
    let ke: f64 = 0.5 * (0..3).map(|i| (0..3).map(|j| qd[i] * h[(i, j)] * qd[j]).sum::<f64>()).sum::<f64>();
    assert!((v["kinetic_energy"].as_f64().unwrap() - ke).abs() < 1e-12);
    // H qdd + C = tau
    let c = vec(&v["C"]);
    for i in 0..3 {
        let hq: f64 = (0..3).map(|j| h[(i, j)] * qdd[j]).sum();
        assert!((hq + c[i] - tau[i]).abs() < 1e-10);
    }
    // inverse dynamics through --qdd
    let v =
        json(&["dynamics", &file, "--q", "0.3,-0.5,0.8", "--qd", "0.2,1,-0.4", "--qdd", "1,2,3", "--json"]);
    let t = rnea(&m, &mut d, &q, &qd, &[1.0, 2.0, 3.0], ExternalForces::None).unwrap();
    assert!(vec(&v["tau"]).iter().zip(t.iter()).all(|(a, b)| (a - b).abs() < 1e-12));
    // upright at rest: potential energy m g h of the point masses, COM on the y axis
    let v = json(&["dynamics", &file, "--q", "0,0,0", "--json"]);
    let pe = 9.81 * (0.7 * 0.2 + 0.5 * 0.45 + 0.3 * 0.8);
    assert!((v["potential_energy"].as_f64().unwrap() - pe).abs() < 1e-12);
    assert!(vec(&v["com"])[0].abs() < 1e-15);
    assert!(vec(&v["gravity_torques"]).iter().all(|g| g.abs() < 1e-12));
}

#[test]
fn wrong_lengths_name_the_expected_length() {
    let file = data("triple_pendulum_neg_y.urdf");
    let (code, _, err) = run(&["dynamics", &file, "--q", "1,2"]);
    assert_eq!(code, 2);
    assert_eq!(err.trim_end().lines().count(), 1);
    assert!(err.contains(&file) && err.contains("--q") && err.contains("expected 3"), "{err}");
    let (code, _, err) = run(&["dynamics", &file, "--q", "1,2,3", "--tau", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("--tau") && err.contains("expected 3"), "{err}");
    let (code, _, err) = run(&["dynamics", &file, "--q", "1,2,nan"]);
    assert_eq!(code, 2);
    assert!(err.contains("q3"), "{err}");
}

#[test]
fn four_bar_loop_joint_from_the_file() {
    let file = data("four_bar.urdf");
    // an open configuration is refused, naming the loop joint
    let (code, _, err) = run(&["dynamics", &file, "--q", "0.6,0.9,1.6", "--tau", "1,0,0"]);
    assert_eq!(code, 2);
    assert!(err.contains("`close`") && err.contains("--assemble"), "{err}");
    // --assemble projects it, warns, and the accelerations satisfy K qdd = k
    let (code, out, err) = run(&[
        "dynamics",
        &file,
        "--q",
        "0.6,0.9,1.6",
        "--qd",
        "1,0,0",
        "--tau",
        "1,0,0",
        "--assemble",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning") && err.contains("--assemble"), "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!(v["constraint_residual"].as_f64().unwrap() < 1e-9);
    let forces = v["constraint_forces"].as_array().unwrap();
    assert_eq!(forces.len(), 1);
    assert_eq!(forces[0]["loop_joint"], "close");
    let (q, qd, qdd) = (vec(&v["q"]), vec(&v["qd"]), vec(&v["qdd"]));
    let (m, _) = urdf::load(&file, &LoadOptions::default()).unwrap();
    let mut ld = LoopData::new(&m);
    let r = evaluate_constraints(&m, &mut ld, &q, &qd).unwrap();
    assert!(r < 1e-9);
    let kqd = &ld.k_mat * nalgebra::DVector::from_column_slice(&qd);
    assert!(kqd.amax() < 1e-9);
    let kq = &ld.k_mat * nalgebra::DVector::from_column_slice(&qdd) - &ld.k_vec;
    assert!(kq.amax() < 1e-9);
    // the closed state, given back, is accepted without --assemble
    let qs = q.iter().map(|x| format!("{x:.17}")).collect::<Vec<_>>().join(",");
    let qds = qd.iter().map(|x| format!("{x:.17}")).collect::<Vec<_>>().join(",");
    let (code, _, err) = run(&["dynamics", &file, "--q", &qs, "--qd", &qds, "--tau", "1,0,0", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty());
}

#[test]
fn gripper_mimic_through_the_cli() {
    let file = data("gripper.urdf");
    let v = json(&["dynamics", &file, "--q", "0.2,0.01,0.01", "--tau", "0,0.5,0", "--json"]);
    let qdd = vec(&v["qdd"]);
    // the coupling q_right = q_left holds in the accelerations too
    assert!((qdd[1] - qdd[2]).abs() < 1e-10, "{qdd:?}");
    assert_eq!(v["coupling_forces"].as_array().unwrap().len(), 1);
    assert!(v["constraint_forces"].as_array().unwrap().is_empty());
}

/// The keys of `planar dynamics --json` for a tree, exactly as docs/urdf.md lists them: `tau` only
/// with `--qdd` (inverse dynamics, which also echoes `qdd`), `qdd` only with `--tau` (forward
/// dynamics, which also echoes `tau`).
#[test]
fn json_keys_are_exactly_the_documented_ones() {
    let file = data("triple_pendulum_pos_y.urdf");
    let keys = |args: &[&str]| -> Vec<String> {
        let mut all = vec!["dynamics", &file, "--q", "0.1,0.2,0.3", "--json"];
        all.extend_from_slice(args);
        let v = json(&all);
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    let base = [
        "C",
        "H",
        "com",
        "gravity_torques",
        "joints",
        "kinetic_energy",
        "mass",
        "potential_energy",
        "q",
        "qd",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        let mut k: Vec<String> = base.iter().chain(extra).map(|s| s.to_string()).collect();
        k.sort();
        k
    };
    assert_eq!(keys(&[]), with(&[]));
    assert_eq!(keys(&["--qdd", "1,0,0"]), with(&["qdd", "tau"]));
    assert_eq!(keys(&["--tau", "1,0,0"]), with(&["qdd", "tau"]));
    assert_eq!(keys(&["--qdd", "1,0,0", "--derivatives"]), with(&["qdd", "tau", "drnea_dq", "drnea_dqd"]));
    assert_eq!(
        keys(&["--tau", "1,0,0", "--derivatives"]),
        with(&["qdd", "tau", "daba_dq", "daba_dqd", "daba_dtau"])
    );
    // shapes: H n x n rows, com [x, y], every vector n long, qd zeros by default
    let v = json(&["dynamics", &file, "--q", "0.1,0.2,0.3", "--json"]);
    assert_eq!(v["H"].as_array().unwrap().len(), 3);
    assert!(v["H"].as_array().unwrap().iter().all(|r| r.as_array().unwrap().len() == 3));
    assert_eq!(vec(&v["com"]).len(), 2);
    assert_eq!(vec(&v["qd"]), [0.0; 3]);
    assert_eq!(vec(&v["q"]), [0.1, 0.2, 0.3]);
    // --qdd and --tau together are refused (exit status 2)
    let (code, _, _) = run(&["dynamics", &file, "--q", "0,0,0", "--qdd", "0,0,0", "--tau", "0,0,0"]);
    assert_eq!(code, 2);
}

/// A model error through `planar dynamics`: status 2, one line naming the file, the joint and
/// the problem; the same for a lock of a joint that does not exist.
#[test]
fn model_errors_exit_2_naming_file_and_joint() {
    let file = data("malformed/nonplanar.urdf");
    let (code, out, err) = run(&["dynamics", &file, "--q", "0"]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(&file) && err.contains("joint `roll`") && err.contains("not planar"), "{err}");
    // locked, it loads: one joint
    let v = json(&["dynamics", &file, "--q", "0.2", "--lock-nonplanar", "--json"]);
    assert_eq!(v["joints"], serde_json::json!(["j1"]));
    let (code, _, err) = run(&["dynamics", &file, "--q", "0", "--lock", "elbow=0.1"]);
    assert_eq!(code, 2);
    assert!(err.contains(&file) && err.contains("`elbow`") && err.contains("no such joint"), "{err}");
}

/// A state too large for double precision: the quantity that overflowed is named, exit 2, and
/// nothing (no `null`) is printed.
#[test]
fn non_finite_results_are_errors() {
    let file = data("triple_pendulum_neg_y.urdf");
    let (code, out, err) = run(&["dynamics", &file, "--q", "0,0,0", "--qd", "1e155,0,0", "--json"]);
    assert_eq!(code, 2, "{err}");
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("C (bias forces)") && err.contains("joint `q1`") && err.contains(&file), "{err}");
    let (code, _, err) = run(&["dynamics", &file, "--q", "0,0,0", "--tau", "1e308,-1e308,1e308", "--json"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not finite"), "{err}");
    // a finite state prints no null
    let (code, out, _) =
        run(&["dynamics", &file, "--q", "0.1,0,0", "--qd", "1,2,3", "--tau", "1,0,0", "--json"]);
    assert_eq!(code, 0);
    assert!(!out.contains("null"), "{out}");
}

/// `--derivatives`: the inverse and forward dynamics' derivatives against central differences
/// of the library's RNEA and ABA (step 1e-6) on the triple pendulum's URDF; without `--qdd` or
/// `--tau` it is a clear error (exit 2).
#[test]
fn derivatives_against_central_differences() {
    let file = data("triple_pendulum_neg_y.urdf");
    let (q, qd, u) = ([0.3, -0.5, 0.8], [0.2, 1.0, -0.4], [0.5, -0.1, 0.05]);
    let m = models::triple_pendulum();
    let mut d = Data::new(&m);
    let args = ["dynamics", &file, "--q", "0.3,-0.5,0.8", "--qd", "0.2,1,-0.4"];
    let inv = json(&[&args[..], &["--qdd", "0.5,-0.1,0.05", "--derivatives", "--json"]].concat());
    let fwd = json(&[&args[..], &["--tau", "0.5,-0.1,0.05", "--derivatives", "--json"]].concat());
    // central differences carry the rounding of the outputs (about 1e-13 of |qdd| ~ 100 over h)
    // and a truncation of order h^2: at h = 1e-5 both are near 1e-8, so the tolerance is
    // relative to the column's scale
    let h = 1e-5;
    // (key, output, variable): the output at a perturbed input
    for (key, doc) in
        [("drnea_dq", &inv), ("drnea_dqd", &inv), ("daba_dq", &fwd), ("daba_dqd", &fwd), ("daba_dtau", &fwd)]
    {
        let rows = doc[key].as_array().unwrap_or_else(|| panic!("{key} missing"));
        for j in 0..3 {
            let mut at = |sign: f64| {
                let (mut q, mut qd, mut u) = (q, qd, u);
                let x = match key {
                    "drnea_dq" | "daba_dq" => &mut q,
                    "drnea_dqd" | "daba_dqd" => &mut qd,
                    _ => &mut u,
                };
                x[j] += sign * h;
                if key.starts_with("drnea") {
                    rnea(&m, &mut d, &q, &qd, &u, ExternalForces::None).unwrap().clone()
                } else {
                    aba(&m, &mut d, &q, &qd, &u, ExternalForces::None).unwrap().clone()
                }
            };
            let want = (at(1.0) - at(-1.0)) / (2.0 * h);
            let scale = want.amax();
            for i in 0..3 {
                let got = vec(&rows[i])[j];
                assert!(
                    (got - want[i]).abs() <= 1e-7 * (1.0 + scale),
                    "{key}[{i}][{j}]: {got} against {}",
                    want[i]
                );
            }
        }
    }
    let (code, _out, err) = run(&[&args[..], &["--derivatives"]].concat());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--derivatives: give --qdd"), "{err}");
}
