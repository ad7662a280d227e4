//! `planar dynamics` on files with `<loop_joint>` elements: the binary's
//! `qdd` and `constraint_forces` against the library's KKT solution (the binary uses the
//! projection), the projected equation of motion with the printed H and C, the consistency
//! checks of q and qd, and the keys of the text output.

mod common;
use common::{data, run, vec};
use planar::multibody::loops::{LoopData, forward_dynamics_kkt, projection};
use planar::multibody::urdf::{self, LoadOptions};
use serde_json::Value;

fn csv(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.17e}")).collect::<Vec<_>>().join(",")
}

/// Runs `planar dynamics FILE --q .. --qd .. --tau .. --assemble --json` from a rough guess,
/// then checks the output against the library at the assembled state.
fn check_file(name: &str, q_guess: &str, qd_guess: &str, tau: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let file = data(name);
    let tau_s = csv(tau);
    let (code, out, err) =
        run(&["dynamics", &file, "--q", q_guess, "--qd", qd_guess, "--tau", &tau_s, "--assemble", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning") && err.contains("--assemble"), "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["assembled"], true);
    let (q, qd, qdd) = (vec(&v["q"]), vec(&v["qd"]), vec(&v["qdd"]));
    let n = q.len();
    let (m, _) = urdf::load(&file, &LoadOptions::default()).unwrap();
    let mut ld = LoopData::new(&m);
    // the library's KKT solution at the printed state
    let kkt = forward_dynamics_kkt(&m, &mut ld, &q, &qd, tau, &[]).unwrap().clone();
    let scale = 1.0 + kkt.amax();
    for i in 0..n {
        assert!((qdd[i] - kkt[i]).abs() < 1e-9 * scale, "{name}: qdd {qdd:?} vs KKT {kkt}");
    }
    assert!(v["constraint_residual"].as_f64().unwrap() < 1e-12);
    assert!(v["velocity_residual"].as_f64().unwrap() < 1e-12);
    assert!(v["acceleration_residual"].as_f64().unwrap() < 1e-9);
    // one force per loop joint, equal to the KKT multipliers' forces
    let forces = v["constraint_forces"].as_array().unwrap();
    assert_eq!(forces.len(), m.loop_joints().len());
    for (l, f) in forces.iter().enumerate() {
        assert_eq!(f["loop_joint"], m.loop_joints()[l].name.as_str());
        let lib = ld.loop_forces[l];
        let fs = [f["n"].as_f64().unwrap(), f["fx"].as_f64().unwrap(), f["fy"].as_f64().unwrap()];
        let lf = [lib.n, lib.fx, lib.fy];
        for k in 0..3 {
            assert!((fs[k] - lf[k]).abs() < 1e-9 * (1.0 + lf[k].abs()), "{name}: {f} vs {lib:?}");
        }
    }
    // the printed H and C: the residual force H qdd + C - tau does no work along any
    // admissible motion (G^T (H qdd + C - tau) = 0)
    let h = v["H"].as_array().unwrap();
    let c = vec(&v["C"]);
    let (g_mat, _) = projection(&m, &mut ld, &q, &qd).unwrap();
    let resid: Vec<f64> = (0..n)
        .map(|i| {
            let row = vec(&h[i]);
            (0..n).map(|j| row[j] * qdd[j]).sum::<f64>() + c[i] - tau[i]
        })
        .collect();
    let big = resid.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(big > 1e-6, "{name}: the loop carries force");
    for col in 0..g_mat.ncols() {
        let w: f64 = (0..n).map(|i| g_mat[(i, col)] * resid[i]).sum();
        assert!(w.abs() < 1e-9 * (1.0 + big), "{name}: G^T (H qdd + C - tau) = {w}");
    }
    (q, qd)
}

#[test]
fn four_bar_revolute_loop_joint_matches_the_library() {
    check_file("four_bar.urdf", "0.6,0.9,1.6", "1,0,0", &[1.0, -0.2, 0.3]);
}

#[test]
fn slider_crank_prismatic_loop_joint_matches_the_library() {
    let (q, qd) = check_file("slider_crank.urdf", "0.8,-1.0,0.2", "2,0,0", &[0.05, 0.0, 0.01]);
    let file = data("slider_crank.urdf");
    // the assembled state, given back, is accepted as it is
    let (code, out, err) = run(&["dynamics", &file, "--q", &csv(&q), "--qd", &csv(&qd), "--tau", "0,0,0"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "{err}");
    // the text output carries the two loop keys
    assert!(out.contains("constraint_residual: ") && out.contains("constraint_forces: "), "{out}");
    assert!(out.contains("\"loop_joint\":\"guide\""), "{out}");
    // consistent q with inconsistent qd: refused, naming the check and the loop joint
    let (code, _, err) = run(&["dynamics", &file, "--q", &csv(&q), "--qd", "1,0,0", "--tau", "0,0,0"]);
    assert_eq!(code, 2);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("velocity") && err.contains("`guide`") && err.contains("--assemble"), "{err}");
    // with --assemble only qd moves; q stays as given
    let (code, out, err) =
        run(&["dynamics", &file, "--q", &csv(&q), "--qd", "1,0,0", "--tau", "0,0,0", "--assemble", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning"), "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let (q2, qd2) = (vec(&v["q"]), vec(&v["qd"]));
    assert!(q2.iter().zip(&q).all(|(a, b)| a == b), "{q2:?} vs {q:?}");
    // the smallest change of qd: qd2 - (1, 0, 0) is orthogonal to the admissible motions
    let (m, _) = urdf::load(&file, &LoadOptions::default()).unwrap();
    let mut ld = LoopData::new(&m);
    let (g_mat, _) = projection(&m, &mut ld, &q2, &qd2).unwrap();
    let dqd = [qd2[0] - 1.0, qd2[1], qd2[2]];
    for col in 0..g_mat.ncols() {
        let w: f64 = (0..3).map(|i| g_mat[(i, col)] * dqd[i]).sum();
        assert!(w.abs() < 1e-12, "{w}");
    }
    let kqd = &ld.k_mat * nalgebra::DVector::from_column_slice(&qd2);
    assert!(kqd.amax() < 1e-12);
}
