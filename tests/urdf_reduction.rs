//! The reduction rules: inertia projection, fixed-joint merging, floating bases, locking, planes,
//! mimic couplings, loop joints, and real published robots.

use planar::multibody::loops::{AssemblyOptions, LoopData, assemble, evaluate_constraints};
use planar::multibody::urdf::{self, JointRole, LoadOptions, PlaneChoice};
use planar::multibody::{
    Data, Error, ExternalForces, JointType, Model, aba, bias_forces, center_of_mass, crba, gravity_torques,
    rnea,
};

fn path(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn load_with(name: &str, o: LoadOptions) -> (Model, urdf::Report) {
    urdf::load(&path(name), &o).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Max difference of H, C and G of two models with the same q layout at a few states.
fn dynamics_difference(a: &Model, b: &Model) -> f64 {
    assert_eq!(a.nv(), b.nv());
    let n = a.nv();
    let (mut da, mut db) = (Data::new(a), Data::new(b));
    let mut worst: f64 = 0.0;
    for k in 0..4 {
        let q: Vec<f64> = (0..n).map(|i| (0.7 * (i + 1) as f64 + k as f64).sin()).collect();
        let qd: Vec<f64> = (0..n).map(|i| (1.3 * (i + 2) as f64 - k as f64).cos()).collect();
        let ha = crba(a, &mut da, &q).unwrap().clone();
        let hb = crba(b, &mut db, &q).unwrap().clone();
        worst = worst.max((&ha - &hb).abs().max());
        let ca = bias_forces(a, &mut da, &q, &qd, ExternalForces::None).unwrap().clone();
        let cb = bias_forces(b, &mut db, &q, &qd, ExternalForces::None).unwrap().clone();
        worst = worst.max((&ca - &cb).abs().max());
        let ga = gravity_torques(a, &mut da, &q).unwrap().clone();
        let gb = gravity_torques(b, &mut db, &q).unwrap().clone();
        worst = worst.max((&ga - &gb).abs().max());
    }
    worst
}

fn one_link(inertial: &str) -> String {
    format!(
        r#"<robot name="one"><link name="base"/>
        <link name="l"><inertial>{inertial}</inertial></link>
        <joint name="j" type="continuous"><parent link="base"/><child link="l"/><axis xyz="0 1 0"/></joint>
        <link name="m"><inertial><origin xyz="0.3 0 -0.1"/><mass value="0.4"/>
          <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
        <joint name="k" type="continuous"><parent link="l"/><child link="m"/><origin xyz="0.5 0 0"/><axis xyz="0 1 0"/></joint>
        </robot>"#
    )
}

#[test]
fn rotated_inertial_equals_the_unrotated_equivalent() {
    // yaw by 90 degrees maps the local x axis onto world y: the world iyy is the local ixx
    let rotated = one_link(
        r#"<origin xyz="0.2 0 0.1" rpy="0 0 1.5707963267948966"/><mass value="1.5"/>
           <inertia ixx="0.07" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.05"/>"#,
    );
    let plain = one_link(
        r#"<origin xyz="0.2 0 0.1"/><mass value="1.5"/>
           <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.07" iyz="0" izz="0.05"/>"#,
    );
    let (a, _) = urdf::load(&rotated, &LoadOptions::default()).unwrap();
    let (b, _) = urdf::load(&plain, &LoadOptions::default()).unwrap();
    assert!(dynamics_difference(&a, &b) < 1e-12);
    // roll by phi about x: world iyy = c^2 iyy - 2 s c iyz + s^2 izz (closed form)
    let phi: f64 = 0.7;
    let (s, c) = phi.sin_cos();
    let (iyy, iyz, izz) = (0.04, 0.01, 0.06);
    let world_iyy = c * c * iyy - 2.0 * s * c * iyz + s * s * izz;
    let rolled = one_link(&format!(
        r#"<origin xyz="0.2 0 0.1" rpy="{phi} 0 0"/><mass value="1.5"/>
           <inertia ixx="0.05" ixy="0" ixz="0" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>"#
    ));
    let equivalent = one_link(&format!(
        r#"<origin xyz="0.2 0 0.1"/><mass value="1.5"/>
           <inertia ixx="0.05" ixy="0" ixz="0" iyy="{world_iyy}" iyz="0" izz="0.05"/>"#
    ));
    let (a, _) = urdf::load(&rolled, &LoadOptions::default()).unwrap();
    let (b, _) = urdf::load(&equivalent, &LoadOptions::default()).unwrap();
    assert!(dynamics_difference(&a, &b) < 1e-12);
}

#[test]
fn off_plane_offsets_and_products_do_not_change_the_planar_dynamics() {
    let offset = one_link(
        r#"<origin xyz="0.2 0.35 0.1"/><mass value="1.5"/>
           <inertia ixx="0.05" ixy="0.004" ixz="0.003" iyy="0.07" iyz="-0.002" izz="0.05"/>"#,
    );
    let plain = one_link(
        r#"<origin xyz="0.2 0 0.1"/><mass value="1.5"/>
           <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.07" iyz="0" izz="0.05"/>"#,
    );
    let (a, _) = urdf::load(&offset, &LoadOptions::default()).unwrap();
    let (b, _) = urdf::load(&plain, &LoadOptions::default()).unwrap();
    assert!(dynamics_difference(&a, &b) < 1e-12);
}

#[test]
fn fixed_joints_merge_mass_com_and_inertia() {
    let (m, report) = load_with("fixed_inertials.urdf", LoadOptions::default());
    assert_eq!(m.nv(), 2);
    // by hand, in the x-z plane (planar x = URDF x, planar y = URDF z, normal -y)
    // arm: mass 2 at (0.3, 0.02), iyy 0.05
    // sensor: mounted at (0.4, 0.05) pitched by -0.3 about y; its centre (0.02, 0.01) in its
    // own x-z axes; a pitch about y only turns the inertia about the normal, iyy 0.002 kept
    let th: f64 = -0.3;
    let (s, c) = th.sin_cos();
    let sensor = [0.4 + c * 0.02 + s * 0.01, 0.05 - s * 0.02 + c * 0.01];
    let (m1, m2) = (2.0, 0.5);
    let arm = [0.3, 0.02];
    let mass = m1 + m2;
    let com = [(m1 * arm[0] + m2 * sensor[0]) / mass, (m1 * arm[1] + m2 * sensor[1]) / mass];
    let d2 = |p: [f64; 2]| (p[0] - com[0]).powi(2) + (p[1] - com[1]).powi(2);
    let i_com = 0.05 + m1 * d2(arm) + 0.002 + m2 * d2(sensor);
    let body = m.body_id("arm").unwrap();
    let ine = m.inertias()[body];
    assert!((ine.m - mass).abs() < 1e-14);
    assert!((ine.com()[0] - com[0]).abs() < 1e-14 && (ine.com()[1] - com[1]).abs() < 1e-14);
    assert!((ine.i_com() - i_com).abs() < 1e-14, "{} vs {i_com}", ine.i_com());
    // the welded links stay as frames and as links of the report
    assert!(m.frame_id("sensor").is_ok() && m.frame_id("tool").is_ok());
    let sensor_link = report.links.iter().find(|l| l.name == "sensor").unwrap();
    assert_eq!(sensor_link.body, body);
    // forearm + tool: tool mounted at (0.4, 0) pitched by 0.2, its centre at (0.05, 0) -> in the
    // forearm's axes (0.4 + 0.05 cos 0.2, -0.05 sin 0.2)
    let tool = [0.4 + 0.05 * 0.2f64.cos(), -0.05 * 0.2f64.sin()];
    let fore = m.inertias()[m.body_id("forearm").unwrap()];
    let fm = 1.3;
    let fc = [(1.0 * 0.2 + 0.3 * tool[0]) / fm, (0.3 * tool[1]) / fm];
    assert!((fore.m - fm).abs() < 1e-14);
    assert!((fore.com()[0] - fc[0]).abs() < 1e-14 && (fore.com()[1] - fc[1]).abs() < 1e-14);
    // whole-robot centre of mass at q = 0 (URDF x-z positions, elbow 0.6 along x)
    let q = [0.0, 0.0];
    let c0 = center_of_mass(&m, &mut Data::new(&m), &q).unwrap();
    let total = mass + fm;
    let ex = (mass * com[0] + fm * (0.6 + fc[0])) / total;
    let ey = (mass * com[1] + fm * fc[1]) / total;
    assert!((c0[0] - ex).abs() < 1e-14 && (c0[1] - ey).abs() < 1e-14);
}

#[test]
fn branched_biped_with_floating_base_and_locked_rolls() {
    let err = urdf::load(&path("biped.urdf"), &LoadOptions::default()).unwrap_err();
    assert!(matches!(&err, Error::NotPlanar { joint, .. } if joint == "left_hip_roll"), "{err}");
    let (m, report) = load_with("biped.urdf", LoadOptions { lock_nonplanar: true, ..LoadOptions::default() });
    // 3 (floating) + 2 x (hip pitch, knee, ankle) + shoulder
    assert_eq!(m.nv(), 10);
    assert!((m.total_mass() - 24.1).abs() < 1e-12);
    assert_eq!(m.joint_names_in_order()[..3], ["base_x", "base_y", "base_theta"]);
    let roll = report.joints.iter().find(|j| j.name == "right_hip_roll").unwrap();
    assert_eq!(roll.role, JointRole::Locked { value: 0.0, nonplanar: true });
    // axis signs: pitch about +y turns clockwise, the ankles about -y counter-clockwise
    assert_eq!(m.joint_types()[m.joint_body("left_knee").unwrap()], JointType::RevoluteCw);
    assert_eq!(m.joint_types()[m.joint_body("left_ankle").unwrap()], JointType::Revolute);
    // branches: both hips hang on the torso
    let torso = m.body_id("torso").unwrap();
    assert_eq!(m.parents()[m.joint_body("left_hip_pitch").unwrap()], torso);
    assert_eq!(m.parents()[m.joint_body("right_hip_pitch").unwrap()], torso);
    // the floating base starts at the file's origin (0, 1.0): the torso's COM at q = 0
    let q = vec![0.0; m.nv()];
    let mut d = Data::new(&m);
    let c = center_of_mass(&m, &mut d, &q).unwrap();
    let expected_y =
        (10.0 * 1.25 + 2.0 * 0.5 * 1.0 + 2.0 * 3.0 * 0.8 + 2.0 * 2.0 * 0.4 + 2.0 * 0.8 * 0.17 + 1.5 * 1.35)
            / 24.1;
    let expected_x = 2.0 * 0.8 * 0.05 / 24.1;
    assert!((c[1] - expected_y).abs() < 1e-12 && (c[0] - expected_x).abs() < 1e-12, "{c:?}");
    // every link shape came through: box, cylinder side, capsule, sphere
    let kinds: Vec<&str> = report.geometry.shapes.iter().map(|s| s.kind.name()).collect();
    assert!(
        kinds.contains(&"rectangle") && kinds.contains(&"capsule") && kinds.contains(&"disc"),
        "{kinds:?}"
    );
}

#[test]
fn locking_a_roll_off_zero_tilts_the_pitch_axes_below_it() {
    let o = LoadOptions {
        locks: vec![("left_hip_roll".into(), 0.2)],
        lock_nonplanar: false,
        ..Default::default()
    };
    match urdf::load(&path("biped.urdf"), &o) {
        Err(Error::NotPlanar { joint, .. }) => {
            assert!(joint == "right_hip_roll" || joint == "left_hip_pitch", "{joint}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn forced_planes() {
    // the pendulum swings in x-z: forcing x-y makes every axis non-planar
    let o = LoadOptions { plane: PlaneChoice::Xy, ..Default::default() };
    assert!(matches!(urdf::load(&path("triple_pendulum_neg_y.urdf"), &o), Err(Error::NotPlanar { .. })));
    // a normal of +y is the x-z plane seen from behind: x flips, the joints turn clockwise
    let o = LoadOptions { plane: PlaneChoice::Normal([0.0, 1.0, 0.0]), ..Default::default() };
    let (m, r) = load_with("triple_pendulum_neg_y.urdf", o);
    assert_eq!(r.plane.x_axis, [-1.0, 0.0, 0.0]);
    assert!(m.joint_types()[1..].iter().all(|t| *t == JointType::RevoluteCw));
    assert!(dynamics_difference(&m, &planar::multibody::models::triple_pendulum()) < 1e-12);
    assert!("0,1,0".parse::<PlaneChoice>().is_ok());
    assert!("0,0,0".parse::<PlaneChoice>().is_err());
    assert!("side".parse::<PlaneChoice>().is_err());
}

#[test]
fn gripper_mimic_becomes_a_coupling() {
    let (m, report) = load_with("gripper.urdf", LoadOptions::default());
    assert_eq!(m.nv(), 3);
    assert_eq!(report.mimics.len(), 1);
    assert_eq!(m.couplings().len(), 1);
    let c = &m.couplings()[0];
    assert_eq!(c.joint, m.joint_index("right_finger_joint").unwrap());
    assert_eq!(c.source, m.joint_index("left_finger_joint").unwrap());
    assert_eq!((c.multiplier, c.offset), (1.0, 0.0));
    // prismatic axes: left along -x, right along +x
    assert_eq!(
        m.joint_types()[m.joint_body("left_finger_joint").unwrap()],
        JointType::Prismatic { axis: [-1.0, 0.0] }
    );
    // with q_right = q_left the fingers open symmetrically: the coupling residual is zero
    let mut ld = LoopData::new(&m);
    let r = evaluate_constraints(&m, &mut ld, &[0.1, 0.02, 0.02], &[0.0; 3]).unwrap();
    assert!(r.abs() < 1e-15);
    let r = evaluate_constraints(&m, &mut ld, &[0.1, 0.02, 0.03], &[0.0; 3]).unwrap();
    assert!((r - 0.01).abs() < 1e-15, "{r}");
}

#[test]
fn loop_joint_element_closes_the_four_bar() {
    let (m, report) = load_with("four_bar.urdf", LoadOptions::default());
    assert_eq!(m.nv(), 3);
    assert_eq!(m.loop_joints().len(), 1);
    assert_eq!(report.loop_joints[0].raw.name, "close");
    assert_eq!(m.constraint_rows(), 2);
    // assemble at crank angle theta2 and compare the coupler end with the rocker end
    let mut ld = LoopData::new(&m);
    let mut q = vec![0.6, 0.9, 1.6];
    assemble(&m, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
    let r = evaluate_constraints(&m, &mut ld, &q, &[0.0; 3]).unwrap();
    assert!(r < 1e-10);
    // closed form: coupler end = crank end + 1.0 (cos, sin)(q1 + q2) = rocker end (1 + 0.8 (cos, sin) q3)
    let a = q[0];
    let b = q[0] + q[1];
    let p = [0.3 * a.cos() + b.cos(), 0.3 * a.sin() + b.sin()];
    let r2 = [1.0 + 0.8 * q[2].cos(), 0.8 * q[2].sin()];
    assert!((p[0] - r2[0]).abs() < 1e-10 && (p[1] - r2[1]).abs() < 1e-10, "{p:?} vs {r2:?}");
}

/// Sum of every `<mass value>` in a file (an independent count of the robot's mass).
fn file_mass(name: &str) -> f64 {
    let text = std::fs::read_to_string(path(name)).unwrap();
    text.match_indices("<mass value=\"")
        .map(|(i, pat)| {
            let rest = &text[i + pat.len()..];
            rest[..rest.find('"').unwrap()].parse::<f64>().unwrap()
        })
        .sum()
}

fn check_identities(m: &Model) {
    let n = m.nv();
    let mut d = Data::new(m);
    let q: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 1.7).sin()).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.5 * ((i as f64) * 0.9).cos()).collect();
    let tau: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.2).collect();
    let h = crba(m, &mut d, &q).unwrap().clone();
    assert!((&h - h.transpose()).abs().max() < 1e-12);
    assert!(h.clone().cholesky().is_some(), "H must be positive definite");
    let qdd = aba(m, &mut d, &q, &qd, &tau, ExternalForces::None).unwrap().clone();
    let back = rnea(m, &mut d, &q, &qd, qdd.as_slice(), ExternalForces::None).unwrap();
    assert!(back.iter().zip(&tau).all(|(a, b)| (a - b).abs() < 1e-9));
}

#[test]
fn real_robot_bolt_biped_sagittal() {
    let o = LoadOptions { lock_nonplanar: true, floating_base: true, ..Default::default() };
    let (m, report) = load_with("robots/bolt/bolt.urdf", o);
    assert_eq!(report.plane.name, "xz");
    assert_eq!(m.nv(), 7, "floating base + 2 x (HFE, KFE)");
    assert!((m.total_mass() - file_mass("robots/bolt/bolt.urdf")).abs() < 1e-12);
    assert!(
        report.joints.iter().filter(|j| matches!(j.role, JointRole::Locked { nonplanar: true, .. })).count()
            == 2
    );
    // the meshes are not shipped with the test data: warnings, not errors
    assert!(report.warnings.iter().any(|w| w.contains("not found")));
    check_identities(&m);
}

#[test]
fn real_robot_solo_quadruped_sagittal() {
    let o = LoadOptions { floating_base: true, ..Default::default() };
    let (m, report) = load_with("robots/solo/solo.urdf", o);
    assert_eq!(report.plane.name, "xz");
    assert_eq!(m.nv(), 11, "floating base + 4 x (HFE, KFE)");
    assert!((m.total_mass() - file_mass("robots/solo/solo.urdf")).abs() < 1e-12);
    check_identities(&m);
    // welded to the world by default: 8 joints
    let (m, _) = load_with("robots/solo/solo.urdf", LoadOptions::default());
    assert_eq!(m.nv(), 8);
}

#[test]
fn real_robot_double_pendulum_with_stl_meshes() {
    let (m, report) = load_with("robots/double_pendulum/double_pendulum.urdf", LoadOptions::default());
    assert_eq!(report.plane.name, "yz");
    assert_eq!(m.nv(), 2);
    // the two shipped STL meshes become convex hulls; the base's mesh is missing (a warning)
    let hulls = report.geometry.shapes.iter().filter(|s| s.kind.name() == "convex hull").count();
    assert_eq!(hulls, 2);
    assert!(report.warnings.iter().any(|w| w.contains("base_link.stl")));
    check_identities(&m);
}

#[test]
fn limits_damping_and_friction_are_kept() {
    let (m, _) = load_with("biped.urdf", LoadOptions { lock_nonplanar: true, ..Default::default() });
    let k = m.joint_body("left_knee").unwrap();
    let l = m.limits()[k];
    assert_eq!((l.lower, l.upper, l.effort, l.velocity), (-2.0, 2.0, 50.0, 10.0));
    assert_eq!((m.damping()[k], m.friction()[k]), (0.1, 0.05));
    // a continuous joint has no position limits
    let s = m.joint_body("shoulder").unwrap();
    assert!(m.limits()[s].lower.is_infinite() && m.limits()[s].upper.is_infinite());
}

fn multi_dof(kind: &str, axis: &str, parent_is_root: bool) -> String {
    let (p, extra) = if parent_is_root {
        ("base", String::new())
    } else {
        (
            "mid",
            r#"<link name="mid"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
               <joint name="hinge" type="continuous"><parent link="base"/><child link="mid"/><axis xyz="0 1 0"/></joint>"#
                .to_string(),
        )
    };
    format!(
        r#"<robot name="m"><link name="base"/>{extra}
        <link name="body"><inertial><origin xyz="0.1 0 0.2"/><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.1"/></inertial></link>
        <joint name="free" type="{kind}"><parent link="{p}"/><child link="body"/><origin xyz="0 0 0.5"/><axis xyz="{axis}"/></joint></robot>"#
    )
}

#[test]
fn planar_floating_and_spherical_joints() {
    // a planar joint in x-z: three joints x, y, theta
    let (m, report) = urdf::load(&multi_dof("planar", "0 1 0", true), &LoadOptions::default()).unwrap();
    assert_eq!(m.joint_names_in_order(), ["free_x", "free_y", "free_theta"]);
    assert_eq!(report.joints[0].role, JointRole::Planar { indices: [0, 1, 2] });
    // the base starts at (0, 0.5): COM at (0.1, 0.7); x and y translate it
    let mut d = Data::new(&m);
    let c = center_of_mass(&m, &mut d, &[0.3, -0.2, 0.0]).unwrap();
    assert!((c[0] - 0.4).abs() < 1e-14 && (c[1] - 0.5).abs() < 1e-14, "{c:?}");
    // a planar joint normal to x is not in the x-z plane
    let e = urdf::load(&multi_dof("planar", "1 0 0", false), &LoadOptions::default()).unwrap_err();
    assert!(matches!(e, Error::NotPlanar { ref joint, .. } if joint == "free"), "{e}");
    // a floating joint on a massless root: the planar floating base
    let (m, _) = urdf::load(&multi_dof("floating", "1 0 0", true), &LoadOptions::default()).unwrap();
    assert_eq!(m.nv(), 3);
    // a floating or spherical joint below the root: an error unless locked
    for kind in ["floating", "spherical"] {
        let text = multi_dof(kind, "1 0 0", false);
        let e = urdf::load(&text, &LoadOptions::default()).unwrap_err();
        assert!(matches!(e, Error::NotPlanar { ref joint, .. } if joint == "free"), "{e}");
        let (m, _) = urdf::load(&text, &LoadOptions { lock_nonplanar: true, ..Default::default() }).unwrap();
        assert_eq!(m.nv(), 1);
        assert!((m.total_mass() - 3.0).abs() < 1e-15);
        let o = LoadOptions { locks: vec![("free".into(), 0.5)], ..Default::default() };
        assert!(matches!(urdf::load(&text, &o), Err(Error::UrdfJoint { .. })));
    }
}

#[test]
fn prismatic_loop_joint_guides_the_slider() {
    let (m, report) = load_with("slider_crank.urdf", LoadOptions::default());
    assert_eq!(m.nv(), 3);
    assert_eq!(report.loop_joints[0].axis, [1.0, 0.0]);
    assert_eq!(m.constraint_rows(), 2);
    let (r, l) = (0.1, 0.3);
    for theta in [0.3, 1.2, 2.5, -2.0] {
        // hold the crank (independent), guess the rest near the closed form's branch
        let mut ld =
            LoopData::with_independent(&m, planar::multibody::loops::Independent::Joints(vec![0])).unwrap();
        let phi = -(r * f64::sin(theta) / l).asin();
        let mut q = vec![theta, phi - theta + 0.05, -phi - 0.05];
        assemble(&m, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
        assert!((q[0] - theta).abs() < 1e-15);
        // closed form: the slider at x = r cos(theta) + sqrt(l^2 - r^2 sin^2(theta)), y = 0, angle 0
        let x = r * theta.cos() + (l * l - (r * theta.sin()).powi(2)).sqrt();
        let mut d = Data::new(&m);
        planar::multibody::forward_kinematics(&m, &mut d, &q).unwrap();
        let s = m.body_id("slider").unwrap();
        let p = planar::multibody::body_point_world(&d, s, [0.0, 0.0]);
        assert!((p[0] - x).abs() < 1e-10 && p[1].abs() < 1e-10, "{p:?} vs {x}");
        assert!(d.x_world()[s].angle().abs() < 1e-10);
    }
}

/// The triple pendulum fixture (axes along -y) with its first joint frame yawed by `yaw` about
/// the world z axis: the whole pendulum swings in the vertical plane with normal
/// `(sin yaw, -cos yaw, 0)`.
fn yawed_pendulum(yaw: f64) -> String {
    let text = std::fs::read_to_string(path("triple_pendulum_neg_y.urdf")).unwrap();
    let first = r#"<origin xyz="0 0 0.0"/>"#;
    assert_eq!(text.matches(first).count(), 1);
    text.replace(first, &format!(r#"<origin xyz="0 0 0" rpy="0 0 {yaw}"/>"#))
}

/// The triple pendulum turned into the horizontal x-y plane: axes along +z, links along +y.
fn horizontal_pendulum() -> String {
    let mut text = std::fs::read_to_string(path("triple_pendulum_neg_y.urdf")).unwrap();
    text = text.replace(r#"<axis xyz="0 -1 0"/>"#, r#"<axis xyz="0 0 1"/>"#);
    for v in ["0.0", "0.1", "0.125", "0.175", "0.2", "0.25", "0.35"] {
        text = text.replace(&format!(r#"xyz="0 0 {v}""#), &format!(r#"xyz="0 {v} 0""#));
    }
    text
}

#[test]
fn detected_and_forced_planes_give_the_same_model() {
    let plane = |p: PlaneChoice| LoadOptions { plane: p, ..LoadOptions::default() };
    // x-z (normal -y): detected, and forced
    let (a, ra) = load_with("triple_pendulum_neg_y.urdf", LoadOptions::default());
    let (b, rb) = load_with("triple_pendulum_neg_y.urdf", plane(PlaneChoice::Xz));
    assert!(ra.plane.detected && !rb.plane.detected);
    assert_eq!((ra.plane.name.as_str(), rb.plane.normal), ("xz", [0.0, -1.0, 0.0]));
    assert_eq!(dynamics_difference(&a, &b), 0.0);
    // y-z (normal +x): the published double pendulum swings about x
    let dp = "robots/double_pendulum/double_pendulum.urdf";
    let (a, ra) = load_with(dp, LoadOptions::default());
    let (b, rb) = load_with(dp, plane(PlaneChoice::Yz));
    assert_eq!((ra.plane.name.as_str(), ra.plane.detected), ("yz", true));
    assert_eq!((rb.plane.x_axis, rb.plane.y_axis), ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]));
    assert_eq!(dynamics_difference(&a, &b), 0.0);
    match urdf::load(&path(dp), &plane(PlaneChoice::Xz)) {
        Err(Error::NotPlanar { reason, .. }) => assert!(reason.contains("xz plane"), "{reason}"),
        other => panic!("{other:?}"),
    }
    // x-y (normal +z): the z axes point to a plane that does not contain gravity, which
    // detection never picks (it would drop gravity): an error that asks for the plane; forced,
    // gravity is normal to it (none in the plane, with a warning), so C is the code pendulum's
    // C without its gravity torques; with zero gravity detection finds it
    let text = horizontal_pendulum();
    match urdf::load(&text, &LoadOptions::default()) {
        Err(Error::UrdfTree { reason, .. }) => assert!(reason.contains("--plane"), "{reason}"),
        other => panic!("{other:?}"),
    }
    let (a, ra) = urdf::load(&text, &plane(PlaneChoice::Xy)).unwrap();
    let weightless = LoadOptions { gravity: [0.0; 3], ..LoadOptions::default() };
    let (b, rb) = urdf::load(&text, &weightless).unwrap();
    assert_eq!((ra.plane.name.as_str(), ra.plane.normal, ra.plane.detected), ("xy", [0.0, 0.0, 1.0], false));
    assert_eq!((rb.plane.name.as_str(), rb.plane.detected), ("xy", true));
    assert_eq!(a.gravity(), [0.0, 0.0]);
    assert!(ra.warnings.iter().any(|w| w.contains("no gravity")), "{:?}", ra.warnings);
    assert_eq!(dynamics_difference(&a, &b), 0.0);
    let code = planar::multibody::models::triple_pendulum();
    let (mut da, mut dc) = (Data::new(&a), Data::new(&code));
    let (q, qd) = ([0.4, -1.1, 2.0], [0.3, 0.8, -1.5]);
    let ha = crba(&a, &mut da, &q).unwrap().clone();
    assert!((ha - crba(&code, &mut dc, &q).unwrap()).abs().max() < 1e-12);
    let ca = bias_forces(&a, &mut da, &q, &qd, ExternalForces::None).unwrap().clone();
    let cc = bias_forces(&code, &mut dc, &q, &qd, ExternalForces::None).unwrap().clone();
    let gc = gravity_torques(&code, &mut dc, &q).unwrap().clone();
    assert!((ca - (cc - gc)).abs().max() < 1e-12);
    // an oblique vertical plane, detected from the axes or forced as a normal vector: the same
    // dynamics as the code pendulum, planar x along the yawed world x, planar y up
    let yaw: f64 = 0.6;
    let (s, c) = yaw.sin_cos();
    let text = yawed_pendulum(yaw);
    let (a, ra) = urdf::load(&text, &LoadOptions::default()).unwrap();
    let (b, rb) = urdf::load(&text, &plane(PlaneChoice::Normal([s, -c, 0.0]))).unwrap();
    for r in [&ra, &rb] {
        assert_eq!(r.plane.name, "normal");
        let close = |u: [f64; 3], v: [f64; 3]| u.iter().zip(v).all(|(x, y)| (x - y).abs() < 1e-14);
        assert!(close(r.plane.normal, [s, -c, 0.0]), "{:?}", r.plane);
        assert!(
            close(r.plane.x_axis, [c, s, 0.0]) && close(r.plane.y_axis, [0.0, 0.0, 1.0]),
            "{:?}",
            r.plane
        );
    }
    assert!(ra.plane.detected && !rb.plane.detected);
    assert!(dynamics_difference(&a, &code) < 1e-12);
    assert!(dynamics_difference(&b, &code) < 1e-12);
    // forcing the x-z plane on it names the first joint and says why
    match urdf::load(&text, &plane(PlaneChoice::Xz)) {
        Err(Error::NotPlanar { joint, reason }) => {
            assert_eq!(joint, "q1");
            assert!(reason.contains("not parallel to the normal"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn lock_nonplanar_keeps_the_given_lock_values() {
    let file = "malformed/nonplanar.urdf";
    // at 0: link2's centre of mass 0.3 above the roll joint (z = 0.5)
    let (m, r) = load_with(file, LoadOptions { lock_nonplanar: true, ..LoadOptions::default() });
    let role = |r: &urdf::Report| r.joints.iter().find(|j| j.name == "roll").unwrap().role.clone();
    assert_eq!(role(&r), JointRole::Locked { value: 0.0, nonplanar: true });
    let c = center_of_mass(&m, &mut Data::new(&m), &[0.0]).unwrap();
    assert!(c[0].abs() < 1e-15 && (c[1] - (0.5 + 0.8) / 2.0).abs() < 1e-15, "{c:?}");
    // locked at 0.3 by name, with lock_nonplanar on: the roll turns link2 about x, so its
    // centre of mass is at height 0.5 + 0.3 cos 0.3 (its y offset leaves the plane)
    let o = LoadOptions { lock_nonplanar: true, locks: vec![("roll".into(), 0.3)], ..LoadOptions::default() };
    let (m, r) = load_with(file, o);
    assert_eq!(role(&r), JointRole::Locked { value: 0.3, nonplanar: false });
    assert_eq!(m.nv(), 1);
    let z2 = 0.5 + 0.3 * 0.3f64.cos();
    let c = center_of_mass(&m, &mut Data::new(&m), &[0.0]).unwrap();
    assert!(c[0].abs() < 1e-15 && (c[1] - (0.5 + z2) / 2.0).abs() < 1e-15, "{c:?}");
    // H about the pitch joint: both links' isotropic 0.01 plus m d^2 of each centre of mass
    let h = crba(&m, &mut Data::new(&m), &[0.7]).unwrap()[(0, 0)];
    assert!((h - (0.01 + 0.25 + 0.01 + z2 * z2)).abs() < 1e-14, "{h}");
}
