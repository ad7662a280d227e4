//! `planar inspect`: runs the binary and parses its JSON.

mod common;
use common::{data, json, run};
use serde_json::Value;

#[test]
fn triple_pendulum_json() {
    let v = json(&["inspect", &data("triple_pendulum_neg_y.urdf"), "--json"]);
    assert_eq!(v["dof"], 3);
    assert!((v["total_mass"].as_f64().unwrap() - 1.5).abs() < 1e-15);
    assert_eq!(v["plane"]["name"], "xz");
    assert_eq!(v["plane"]["normal"], serde_json::json!([0.0, -1.0, 0.0]));
    let names: Vec<&str> =
        v["joints"].as_array().unwrap().iter().map(|j| j["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["q1", "q2", "q3"]);
    // continuous joints: no position limits (the keys are left out; the JSON has no null)
    assert!(v["joints"][0].get("lower").is_none() && v["joints"][0].get("effort").is_none());
    assert!(!v.to_string().contains("null"));
    let b = &v["bodies"][2];
    assert_eq!(b["name"], "link3");
    assert!((b["mass"].as_f64().unwrap() - 0.3).abs() < 1e-15);
    assert!((b["com"][1].as_f64().unwrap() - 0.35).abs() < 1e-15);
    assert!(v["frames"].as_array().unwrap().iter().any(|f| f == "tip"));
}

#[test]
fn bolt_locked_sagittal() {
    let file = data("robots/bolt/bolt.urdf");
    let a = json(&["inspect", &file, "--lock-nonplanar", "--floating", "--json"]);
    assert_eq!(a["dof"], 7);
    assert_eq!(a["floating_base"], true);
    assert!(!a["warnings"].as_array().unwrap().is_empty());
    // naming the non-planar joints gives the same reduction
    let b = json(&["inspect", &file, "--lock", "FL_HAA=0", "--lock", "FR_HAA=0", "--floating", "--json"]);
    assert_eq!(a["joints"], b["joints"]);
    assert_eq!(a["total_mass"], b["total_mass"]);
    // the text form names the plane, the degrees of freedom and the locked joints
    let (code, text, _) = run(&["inspect", &file, "--lock-nonplanar"]);
    assert_eq!(code, 0);
    assert!(
        text.contains("plane xz") && text.contains("4 degrees of freedom") && text.contains("FL_HAA = 0")
    );
}

#[test]
fn errors_exit_2_with_one_line_naming_file_and_element() {
    for (name, needle) in [
        ("malformed/two_parents.urdf", "link `link2`"),
        ("malformed/zero_axis.urdf", "joint `j1`"),
        ("malformed/nonplanar.urdf", "joint `roll`"),
        ("malformed/robot.urdf.xacro", "xacro"),
    ] {
        let file = data(name);
        let (code, out, err) = run(&["inspect", &file, "--json"]);
        assert_eq!(code, 2, "{name}");
        assert!(out.is_empty());
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(&file) && err.contains(needle), "{err}");
    }
    let (code, _, err) = run(&["inspect", &data("biped.urdf"), "--plane", "sideways"]);
    assert_eq!(code, 2);
    assert!(err.contains("sideways"), "{err}");
    let (code, _, err) = run(&["inspect", &data("biped.urdf"), "--lock", "knee"]);
    assert_eq!(code, 2);
    assert!(err.contains("NAME=VALUE"), "{err}");
}

/// `--plane` takes a name or a normal vector, also one with a leading minus sign; flipping the
/// normal turns every joint's sense.
#[test]
fn forced_planes_by_name_and_by_normal() {
    let file = data("robots/double_pendulum/double_pendulum.urdf");
    let types = |v: &Value| -> Vec<String> {
        v["joints"].as_array().unwrap().iter().map(|j| j["type"].as_str().unwrap().to_string()).collect()
    };
    let auto = json(&["inspect", &file, "--json"]);
    assert_eq!(
        (auto["plane"]["name"].as_str(), auto["plane"]["detected"].as_bool()),
        (Some("yz"), Some(true))
    );
    let yz = json(&["inspect", &file, "--plane", "yz", "--json"]);
    assert_eq!(yz["plane"]["detected"], false);
    assert_eq!(types(&yz), types(&auto));
    let flipped = json(&["inspect", &file, "--plane", "-1,0,0", "--json"]);
    assert_eq!(flipped["plane"]["name"], "normal");
    assert_eq!(flipped["plane"]["normal"], serde_json::json!([-1.0, 0.0, 0.0]));
    assert_eq!(flipped["dof"], 2);
    for (a, b) in types(&auto).iter().zip(types(&flipped)) {
        assert_ne!(*a, b, "the sense of every joint flips with the normal");
    }
    // the x-z plane does not contain this robot: status 2, naming a joint
    let (code, _, err) = run(&["inspect", &file, "--plane", "xz"]);
    assert_eq!(code, 2);
    assert!(err.contains(&file) && err.contains("is not planar"), "{err}");
}

/// `--stance LINK --contact X,Y` shows the model re-rooted on the stance link, in the joint
/// order of `reroot` (the support first, the path to the old root reversed).
#[test]
fn stance_shows_the_rerooted_joint_order() {
    use planar::multibody::reroot::reroot;
    use planar::multibody::urdf::{self, LoadOptions};
    let file = data("biped.urdf");
    let v = json(&[
        "inspect",
        &file,
        "--lock-nonplanar",
        "--stance",
        "right_foot",
        "--contact",
        "0.05,-0.06",
        "--json",
    ]);
    let (m, _) = urdf::load(&file, &LoadOptions { lock_nonplanar: true, ..LoadOptions::default() }).unwrap();
    let rr = reroot(&m, "right_foot", [0.05, -0.06], &Default::default()).unwrap();
    let names: Vec<&str> =
        v["stance"]["joints"].as_array().unwrap().iter().map(|j| j["name"].as_str().unwrap()).collect();
    assert_eq!(names, rr.model.joint_names_in_order());
    assert_eq!(names[0], "support");
    assert_eq!(v["stance"]["dof"], rr.model.nv());
    assert_eq!(
        v["stance"]["dof"].as_u64().unwrap() as usize,
        m.nv() - 3 + 1,
        "the floating base becomes the support"
    );
    assert_eq!(v["stance"]["joints"][1]["origin"], "reversed (q' = -q)");
    assert_eq!(v["dof"], m.nv(), "the URDF model itself is described as before");
    let (code, text, _) =
        run(&["inspect", &file, "--lock-nonplanar", "--stance", "right_foot", "--contact", "0.05,-0.06"]);
    assert_eq!(code, 0);
    assert!(text.contains("re-rooted on `right_foot`") && text.contains("support at the contact"), "{text}");
    // a stance needs a contact point, a contact two finite numbers, and the link must exist
    for args in [
        vec!["--stance", "right_foot"],
        vec!["--stance", "right_foot", "--contact", "0.1"],
        vec!["--stance", "nowhere", "--contact", "0,0"],
    ] {
        let mut a = vec!["inspect", file.as_str(), "--lock-nonplanar"];
        a.extend(args.iter());
        let (code, _, err) = run(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
    }
}

/// The loader's options from the command line: a NaN density, a zero cap and a cap that the
/// file exceeds are errors naming the option; `--repair-inertia` and `--lock-massless` reach the
/// loader.
#[test]
fn loader_options_from_the_command_line() {
    let file = data("triple_pendulum_neg_y.urdf");
    let (code, _, err) = run(&["inspect", &file, "--density", "nan"]);
    assert_eq!(code, 2);
    assert!(err.contains("density") && err.contains(&file), "{err}");
    let (code, _, err) = run(&["inspect", &file, "--max-depth", "0"]);
    assert!(code == 2 && err.contains("max_depth"), "{err}");
    let (code, _, err) = run(&["inspect", &file, "--max-file-size", "1K"]);
    assert!(code == 2 && err.contains("--max-file-size") && err.contains("over the limit of 1024"), "{err}");
    let (code, _, err) = run(&["inspect", &file, "--max-file-size", "1X"]);
    assert!(code == 2 && err.contains("unknown unit"), "{err}");
    let v = json(&[
        "inspect",
        &file,
        "--max-file-size",
        "64M",
        "--max-mesh-size",
        "1M",
        "--max-depth",
        "10",
        "--repair-inertia",
        "--lock-massless",
        "--json",
    ]);
    assert_eq!(v["dof"], 3);
}

/// A single negative number is an option's value, which the loader then refuses by name.
#[test]
fn negative_numbers_are_values() {
    let file = data("triple_pendulum_neg_y.urdf");
    for (flag, value, says) in [("--density", "-1", "density"), ("--max-depth", "-3", "--max-depth")] {
        let (code, _, err) = run(&["inspect", &file, flag, value]);
        assert_eq!(code, 2, "{flag} {value}");
        assert!(err.contains(says) && !err.contains("unexpected argument"), "{flag} {value}: {err}");
    }
}
