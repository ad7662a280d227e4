//! `planar balance` end to end: JSON keys and values against the paper's closed forms.

use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_planar")).arg("balance").args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn triple_pendulum_upright_json() {
    let (ok, out, err) = run(&["--model", "triple-pendulum", "--q", "0,0,0", "--qd", "0,0,0", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "joints",
        "actuated",
        "G",
        "mass",
        "com",
        "L",
        "Ldot",
        "Lddot",
        "H01",
        "H11",
        "D",
        "E",
        "Y1",
        "Y2",
        "Y3",
        "Tc",
        "Gv",
        "Gv_joints",
        "Y1dot",
        "gains",
        "Lddd",
        "tau",
        "qdd",
        "ground_reaction",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    // Tc^2 = I / (m g c_y) with I = 0.32125 kg m^2, m c_y = 0.605 kg m
    let tc = v["Tc"].as_f64().unwrap();
    assert!((tc - (0.32125f64 / (0.605 * 9.81)).sqrt()).abs() < 1e-12);
    assert!((v["H01"].as_f64().unwrap() + 0.605).abs() < 1e-12);
    // eq. 30 with p = 7
    let g = &v["gains"];
    assert!(
        (g["kdd"].as_f64().unwrap() + 28.0).abs() < 1e-12
            && (g["kL"].as_f64().unwrap() + 1372.0).abs() < 1e-9
    );
    let y1 = v["Y1"].as_f64().unwrap();
    assert!((g["kq"].as_f64().unwrap() + 2401.0 / y1).abs() < 1e-9);
    // balanced and held: no torque, the ground carries the weight
    assert!(v["tau"].as_array().unwrap().iter().all(|t| t.as_f64().unwrap().abs() < 1e-12));
    assert!((v["ground_reaction"]["fy"].as_f64().unwrap() - 1.5 * 9.81).abs() < 1e-9);
    assert_eq!(v["actuated"], serde_json::json!(["q2", "q3"]));
}

#[test]
fn mapping_commands_and_options() {
    let (ok, out, err) = run(&[
        "--model",
        "triple-pendulum",
        "--q",
        "0.05,-0.1,0.2",
        "--qd",
        "0,0.1,0",
        "--G",
        "1,0;-1,1",
        "--p",
        "6",
        "--y2c",
        "0.1,0.2,0,0",
        "--y3c",
        "0.1,0,0",
        "--feedforward",
        "ramp",
        "--y1dot",
        "neglect",
        "--y3-poles",
        "10,12",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // Gv(y2) = Gv(q2) - Gv(q3) for G's first column (1, -1)
    let gvj = v["Gv_joints"].as_array().unwrap();
    let diff = gvj[0].as_f64().unwrap() - gvj[1].as_f64().unwrap();
    assert!((v["Gv"].as_f64().unwrap() - diff).abs() < 1e-12);
    // eq. 31: Lc = y2c dot / Y1
    let y1 = v["Y1"].as_f64().unwrap();
    assert!((v["Lc"][0].as_f64().unwrap() - 0.2 / y1).abs() < 1e-12);
    assert_eq!(v["gains"]["kdd"].as_f64().unwrap(), -24.0);
}

#[test]
fn bad_input_is_a_clear_error() {
    let (ok, _, err) = run(&["--model", "double-pendulum", "--q", "0", "--qd", "0,0"]);
    assert!(!ok && err.contains("--q: expected 2 values") && err.contains("q1, q2"), "{err}");
    // a single negative number is an option's value, and a negative P is refused by name
    let (ok, _, err) = run(&["--model", "double-pendulum", "--q", "0,0", "--qd", "0,0", "--p", "-3"]);
    assert!(
        !ok && err.contains("--p") && err.contains("-3") && !err.contains("unexpected argument"),
        "{err}"
    );
    // a state beyond double precision names the quantity instead of printing null
    let (ok, out, err) = run(&["--model", "double-pendulum", "--q", "0,0", "--qd", "1e200,0", "--json"]);
    assert!(!ok && out.is_empty() && err.contains("finite value in qdd"), "{err}");
    // a G of any scale is as regular as its shape: 1e-7 I balances like I
    let (ok, out, err) = run(&[
        "--model",
        "triple-pendulum",
        "--q",
        "0.05,0,0",
        "--qd",
        "0,0,0",
        "--G",
        "1e-7,0;0,1e-7",
        "--json",
    ]);
    assert!(ok, "{err}");
    let scaled: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (_, out, _) = run(&["--model", "triple-pendulum", "--q", "0.05,0,0", "--qd", "0,0,0", "--json"]);
    let unit: serde_json::Value = serde_json::from_str(&out).unwrap();
    // the torques do not depend on G's scale (to round-off)
    for k in 0..2 {
        let (a, b) = (scaled["tau"][k].as_f64().unwrap(), unit["tau"][k].as_f64().unwrap());
        assert!((a - b).abs() < 1e-12 * b.abs(), "tau[{k}]: {a} vs {b}");
    }
    assert!(!out.contains("null"));
    let (ok, _, err) = run(&["--model", "double-pendulum", "--q", "0,0", "--qd", "0,0", "--G", "0"]);
    assert!(!ok && err.contains("singular"), "{err}");
    let (ok, _, err) = run(&["--model", "double-pendulum", "--q", "-1.5707963267948966,0", "--qd", "0,0"]);
    assert!(!ok && err.contains("D ="), "{err}");
    let (ok, _, err) = run(&["no-such-robot.urdf", "--support", "q1", "--q", "0", "--qd", "0"]);
    assert!(!ok && err.contains("no-such-robot.urdf"), "{err}");
}

#[test]
fn stance_rerooting_from_the_command_line() {
    // the triple pendulum stood on its tip: at support angle pi link 3 points up from the tip
    let (ok, out, err) = run(&[
        "--model",
        "triple-pendulum",
        "--stance",
        "link3",
        "--contact",
        "0,0.35",
        "--q",
        "3.141592653589793,0,0",
        "--qd",
        "0,0,0",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["joints"], serde_json::json!(["support", "q3", "q2"]));
    // heights above the tip: 0.5 kg at 0.35 m, 0.7 kg at 0.6 m, 0.3 kg at the tip itself
    let i = 0.5 * 0.35f64.powi(2) + 0.7 * 0.6f64.powi(2);
    let mcy = 0.5 * 0.35 + 0.7 * 0.6;
    assert!((v["H11"].as_f64().unwrap() - i).abs() < 1e-12);
    assert!((v["Tc"].as_f64().unwrap() - (i / (mcy * 9.81)).sqrt()).abs() < 1e-12);
}

#[test]
fn urdf_robot_from_the_command_line() {
    // the paper's triple pendulum as a URDF (x-z plane, axes along -y: counter-clockwise)
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/triple_pendulum_neg_y.urdf");
    let (ok, out, err) = run(&[path, "--support", "q1", "--q", "0,0,0", "--qd", "0,0,0", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let tc = v["Tc"].as_f64().unwrap();
    assert!((tc - (0.32125f64 / (0.605 * 9.81)).sqrt()).abs() < 1e-9, "Tc = {tc}");
    // the same robot stood on the tip of link3 (a welded `tip` link) by re-rooting
    let (ok, out, err) = run(&[
        path,
        "--stance",
        "link3",
        "--contact",
        "0,0.35",
        "--q",
        "3.141592653589793,0,0",
        "--qd",
        "0,0,0",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!((v["H11"].as_f64().unwrap() - (0.5 * 0.35f64.powi(2) + 0.7 * 0.6f64.powi(2))).abs() < 1e-9);
}

#[test]
fn double_pendulum_worked_example() {
    // docs/balance.md: point masses 0.7 kg at 0.2 m and 0.8 kg at 0.45 m, upright, by hand
    let (ok, out, err) = run(&["--model", "double-pendulum", "--q", "0,0", "--qd", "0,0", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let f = |k: &str| v[k].as_f64().unwrap();
    let (h01, h11, h02, h12): (f64, f64, f64, f64) = (-0.5, 0.19, -0.2, 0.09);
    let d = h12 * h01 - h11 * h02;
    assert!((d + 0.007).abs() < 1e-15);
    for (key, want) in [("H01", h01), ("H11", h11), ("H02", h02), ("H12", h12), ("D", d)] {
        assert!((f(key) - want).abs() < 1e-14, "{key} = {} vs {want}", f(key));
    }
    let (y1, y2) = (h01 / d, h11 / (9.81 * d));
    assert!((f("Y1") - y1).abs() < 1e-10 && (f("Y2") - y2).abs() < 1e-12);
    assert!((f("Tc") - (0.19f64 / (0.5 * 9.81)).sqrt()).abs() < 1e-14);
    assert!((f("Gv") - 0.007 / (1.5 * 0.19)).abs() < 1e-14);
    let p: f64 = 7.0;
    let g = &v["gains"];
    let kd = -6.0 * p * p + p.powi(4) * y2 / y1;
    assert!(
        (g["kd"].as_f64().unwrap() - kd).abs() < 1e-9
            && (g["kq"].as_f64().unwrap() + p.powi(4) / y1).abs() < 1e-10
    );
    // tipped by 0.05 rad with y2c = 0: tau_0 = -L ddd / g, and the ground reaction's needed friction
    let (ok, out, err) =
        run(&["--model", "double-pendulum", "--q", "0.05,0", "--qd", "0,0", "--y2c", "0,0,0,0", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let lddd = v["Lddd"].as_f64().unwrap();
    let gr = &v["ground_reaction"];
    let (fx, fy) = (gr["fx"].as_f64().unwrap(), gr["fy"].as_f64().unwrap());
    assert!((v["tau0"].as_f64().unwrap() + lddd / 9.81).abs() < 1e-12 && (fx + lddd / 9.81).abs() < 1e-9);
    assert!((gr["friction_needed"].as_f64().unwrap() - fx.abs() / fy).abs() < 1e-14);
    // started at rest with L = 0, L dot = -m g c_x and L ddot = 0: eq. 26 is kd L dot + kq (q2 - 0)
    let g = &v["gains"];
    let ldot = v["Ldot"].as_f64().unwrap();
    assert!((ldot - 1.5 * 9.81 * (0.7 * 0.2 + 0.8 * 0.45) / 1.5 * 0.05f64.sin()).abs() < 1e-12);
    assert!((lddd - g["kd"].as_f64().unwrap() * ldot).abs() < 1e-9);
}

#[test]
fn urdf_robot_that_needs_reducing() {
    // the branched biped has hip-roll joints out of its sagittal plane: refused without
    // --lock-nonplanar (naming the joint), loaded with it, then stood on its right foot
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/biped.urdf");
    let stance = ["--stance", "right_foot", "--contact", "0.05,-0.06"];
    let (ok, _, err) = run(&[&[path][..], &stance, &["--q", "0", "--qd", "0"]].concat());
    assert!(!ok && err.contains("left_hip_roll") && err.contains("not planar"), "{err}");
    // the library's answer: the same reduction, re-rooting and plant gains
    let opts = planar::multibody::urdf::LoadOptions { lock_nonplanar: true, ..Default::default() };
    let (model, _) = planar::multibody::urdf::load(path, &opts).unwrap();
    let r =
        planar::multibody::reroot::reroot(&model, "right_foot", [0.05, -0.06], &Default::default()).unwrap();
    let n = r.model.nv();
    let zeros = vec!["0"; n].join(",");
    let (ok, out, err) =
        run(&[&[path, "--lock-nonplanar"][..], &stance, &["--q", &zeros, "--qd", &zeros, "--json"]].concat());
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let support = r.model.joint_names()[1].clone();
    let na = n - 1;
    let sys = planar::balance::BalanceSystem::new(
        &r.model,
        &support,
        planar::balance::Mapping::identity(na).unwrap(),
    )
    .unwrap();
    let mut ws = planar::balance::Workspace::new(&sys);
    let g = planar::balance::plant_gains(&sys, &mut ws, &vec![0.0; n], &vec![0.0; n]).unwrap().clone();
    assert_eq!(v["joints"].as_array().unwrap().len(), n);
    assert!((v["mass"].as_f64().unwrap() - 24.1).abs() < 1e-12);
    assert!((v["mass"].as_f64().unwrap() - g.mass).abs() < 1e-12);
    assert!((v["Y1"].as_f64().unwrap() - g.y1).abs() < 1e-9 * g.y1.abs());
    assert!((v["H11"].as_f64().unwrap() - g.h11).abs() < 1e-12 * g.h11);
}
