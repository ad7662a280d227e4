//! The URDF triple pendulum (x-z plane, axes along -y and along +y) against the one composed in
//! code (`models::triple_pendulum`): same H, C, G and forward dynamics to 1e-12.
//!
//! With axes along -y the URDF joints turn counter-clockwise in the planar frame (normal -y for
//! the x-z plane), exactly as the code model. With axes along +y they turn clockwise: the URDF
//! pendulum at q is the mirror image of the code pendulum at q, which has the same H, C and
//! qdd (the pendulum and gravity are symmetric about the vertical), and a mirrored centre of
//! mass, which the last test checks so that a sign error cannot pass.
//!
//! Both files are also compared with Pinocchio's values for the same pendulum
//! (`tests/data/reference/pinocchio.json`), an independent implementation, and a variant whose
//! joint frames are rolled and yawed (rotations that are not about the plane normal, with the
//! axes written in the rotated frames) gives the same model.

use planar::multibody::urdf::{self, JointRole, LoadOptions};
use planar::multibody::{
    Data, ExternalForces, Model, aba, bias_forces, center_of_mass, crba, gravity_torques, models, rnea,
};

fn path(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn load(name: &str) -> (Model, urdf::Report) {
    urdf::load(&path(name), &LoadOptions::default()).expect("fixture loads")
}

const STATES: [([f64; 3], [f64; 3]); 4] = [
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([0.3, -0.7, 1.1], [0.5, -1.2, 2.0]),
    ([-2.0, 2.5, -0.4], [-3.0, 0.1, 0.7]),
    ([3.0, 1.0, -2.9], [1.0, 1.0, -1.0]),
];

fn compare(urdf_model: &Model) {
    let reference = models::triple_pendulum();
    assert_eq!(urdf_model.nv(), 3);
    assert_eq!(urdf_model.joint_names_in_order(), reference.joint_names_in_order());
    let mut du = Data::new(urdf_model);
    let mut dr = Data::new(&reference);
    for (q, qd) in STATES {
        let hu = crba(urdf_model, &mut du, &q).unwrap().clone();
        let hr = crba(&reference, &mut dr, &q).unwrap().clone();
        assert!((&hu - &hr).abs().max() < 1e-12, "H differs at {q:?}: {hu} vs {hr}");
        let cu = bias_forces(urdf_model, &mut du, &q, &qd, ExternalForces::None).unwrap().clone();
        let cr = bias_forces(&reference, &mut dr, &q, &qd, ExternalForces::None).unwrap().clone();
        assert!((&cu - &cr).abs().max() < 1e-12, "C differs at {q:?}");
        let gu = gravity_torques(urdf_model, &mut du, &q).unwrap().clone();
        let gr = gravity_torques(&reference, &mut dr, &q).unwrap().clone();
        assert!((&gu - &gr).abs().max() < 1e-12, "G differs at {q:?}");
        let tau = [0.4, -0.3, 0.2];
        let au = aba(urdf_model, &mut du, &q, &qd, &tau, ExternalForces::None).unwrap().clone();
        let ar = aba(&reference, &mut dr, &q, &qd, &tau, ExternalForces::None).unwrap().clone();
        assert!((&au - &ar).abs().max() < 1e-12, "qdd differs at {q:?}");
        // and the URDF model's own inverse dynamics closes the loop
        let back = rnea(urdf_model, &mut du, &q, &qd, au.as_slice(), ExternalForces::None).unwrap();
        assert!(back.iter().zip(tau).all(|(a, b)| (a - b).abs() < 1e-10));
    }
}

#[test]
fn axes_along_minus_y_equal_code_model() {
    let (m, report) = load("triple_pendulum_neg_y.urdf");
    assert_eq!(report.plane.name, "xz");
    assert!(report.plane.detected);
    assert_eq!(m.gravity(), [0.0, -9.81]);
    compare(&m);
    // q is q: the URDF's q1 is model index 0
    let q1 = report.joints.iter().find(|j| j.name == "q1").unwrap();
    assert_eq!(q1.role, JointRole::Moving { index: 0 });
    assert!(m.frame_id("tip").is_ok());
}

#[test]
fn axes_along_plus_y_equal_code_model() {
    let (m, _) = load("triple_pendulum_pos_y.urdf");
    compare(&m);
}

#[test]
fn axis_sign_mirrors_the_centre_of_mass() {
    let (neg, _) = load("triple_pendulum_neg_y.urdf");
    let (pos, _) = load("triple_pendulum_pos_y.urdf");
    let reference = models::triple_pendulum();
    let q = [0.4, 0.3, -0.2];
    let cr = center_of_mass(&reference, &mut Data::new(&reference), &q).unwrap();
    let cn = center_of_mass(&neg, &mut Data::new(&neg), &q).unwrap();
    let cp = center_of_mass(&pos, &mut Data::new(&pos), &q).unwrap();
    // closed form: link k's mass at the end of the chain of angles q1 + ... + qk (CCW from up)
    let (l, mass) = ([0.2, 0.25, 0.35], [0.7, 0.5, 0.3]);
    let (mut x, mut y, mut a, mut sx, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..3 {
        a += q[k];
        x -= l[k] * f64::sin(a);
        y += l[k] * f64::cos(a);
        sx += mass[k] * x;
        sy += mass[k] * y;
    }
    let (ex, ey) = (sx / 1.5, sy / 1.5);
    assert!((cr[0] - ex).abs() < 1e-12 && (cr[1] - ey).abs() < 1e-12);
    assert!((cn[0] - ex).abs() < 1e-12 && (cn[1] - ey).abs() < 1e-12);
    assert!((cp[0] + ex).abs() < 1e-12 && (cp[1] - ey).abs() < 1e-12, "axis +y turns clockwise");
}

#[test]
fn same_pendulum_from_a_string() {
    let text = std::fs::read_to_string(path("triple_pendulum_neg_y.urdf")).unwrap();
    let (m, report) = urdf::load(&text, &LoadOptions::default()).unwrap();
    assert_eq!(report.file, "<string>");
    compare(&m);
}

/// Largest `|a - b|` relative to `max(1, largest |b|)`.
fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / scale
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn both_axis_signs_match_pinocchio() {
    let text =
        std::fs::read_to_string(path("reference/pinocchio.json")).expect("the reference JSON is committed");
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases: Vec<&serde_json::Value> =
        r["cases"].as_array().unwrap().iter().filter(|c| c["mechanism"] == "triple_pendulum").collect();
    assert!(cases.len() >= 3, "{} cases", cases.len());
    for (file, mirror) in [("triple_pendulum_neg_y.urdf", 1.0), ("triple_pendulum_pos_y.urdf", -1.0)] {
        let (m, _) = load(file);
        let mut d = Data::new(&m);
        let mut worst: f64 = 0.0;
        for c in &cases {
            let (q, qd, qdd, tau_in) =
                (floats(&c["q"]), floats(&c["qd"]), floats(&c["qdd"]), floats(&c["tau_in"]));
            let h = crba(&m, &mut d, &q).unwrap().clone();
            let ours: Vec<f64> =
                (0..3).flat_map(|i| (0..3).map(move |j| (i, j))).map(|(i, j)| h[(i, j)]).collect();
            let reference: Vec<f64> = c["H"].as_array().unwrap().iter().flat_map(floats).collect();
            worst = worst.max(rel_err(&ours, &reference));
            let cc = bias_forces(&m, &mut d, &q, &qd, ExternalForces::None).unwrap().clone();
            worst = worst.max(rel_err(cc.as_slice(), &floats(&c["C"])));
            let t = rnea(&m, &mut d, &q, &qd, &qdd, ExternalForces::None).unwrap().clone();
            worst = worst.max(rel_err(t.as_slice(), &floats(&c["rnea_tau"])));
            let a = aba(&m, &mut d, &q, &qd, &tau_in, ExternalForces::None).unwrap().clone();
            worst = worst.max(rel_err(a.as_slice(), &floats(&c["aba_qdd"])));
            // the +y pendulum is the mirror image: its centre of mass has the opposite x
            let com = center_of_mass(&m, &mut d, &q).unwrap();
            worst = worst.max(rel_err(&[mirror * com[0], com[1]], &floats(&c["com"])));
        }
        assert!(worst < 1e-12, "{file}: relative difference from Pinocchio {worst:e}");
    }
}

#[test]
fn rolled_and_yawed_joint_frames_give_the_same_pendulum() {
    // joint 1 rolled by +90 degrees about x (its z axis is world -y, its y axis world z),
    // joint 2 rolled back, joint 3 yawed by 180 degrees (its y axis is world -y, its x axis
    // world -x): every world axis is -y, every centre of mass where the plain file has it
    let zero = r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#;
    let text = format!(
        r#"<robot name="rolled"><link name="world"/>
        <link name="link1"><inertial><origin xyz="0 0.2 0"/><mass value="0.7"/>{zero}</inertial></link>
        <joint name="q1" type="continuous"><parent link="world"/><child link="link1"/>
          <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
        <link name="link2"><inertial><origin xyz="0 0 0.25"/><mass value="0.5"/>{zero}</inertial></link>
        <joint name="q2" type="continuous"><parent link="link1"/><child link="link2"/>
          <origin xyz="0 0.2 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 -1 0"/></joint>
        <link name="link3"><inertial><origin xyz="0 0 0.35"/><mass value="0.3"/>{zero}</inertial></link>
        <joint name="q3" type="continuous"><parent link="link2"/><child link="link3"/>
          <origin xyz="0 0 0.25" rpy="0 0 3.141592653589793"/><axis xyz="0 1 0"/></joint>
        <link name="tip"/>
        <joint name="tip_joint" type="fixed"><parent link="link3"/><child link="tip"/><origin xyz="0 0 0.35"/></joint>
        </robot>"#
    );
    let (m, report) = urdf::load(&text, &LoadOptions::default()).unwrap();
    assert_eq!(report.plane.name, "xz");
    assert!(m.joint_types()[1..].iter().all(|t| *t == planar::multibody::JointType::Revolute));
    // link 3's planar frame is turned by 180 degrees (its x axis is world -x)
    let l3 = report.links.iter().find(|l| l.name == "link3").unwrap();
    assert!((l3.pose_world[2].abs() - std::f64::consts::PI).abs() < 1e-12, "{:?}", l3.pose_world);
    compare(&m);
    // the tip frame is at the end of the chain: (0, 0.8) at q = 0
    let mut d = Data::new(&m);
    planar::multibody::forward_kinematics(&m, &mut d, &[0.0; 3]).unwrap();
    let tip = &m.frames()[m.frame_id("tip").unwrap()];
    let p = planar::multibody::body_point_world(&d, tip.body, tip.frame_x_body.r);
    assert!(p[0].abs() < 1e-12 && (p[1] - 0.8).abs() < 1e-12, "{p:?}");
}
