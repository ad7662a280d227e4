//! The `<loop_joint>` element of the URDF loader on cases the fixtures do
//! not cover: a prismatic guide on a tilted line given by a rotated `<origin>` (and the same
//! rotation in `<child_origin>`), a `fixed` loop joint (a weld) to a rotated base frame, a
//! revolute axis along -n, and the named errors of a malformed element. Positions are checked
//! against closed forms after assembly, so the frames, the axis and the plane reduction are
//! all exercised.

use planar_multibody::loops::mechanisms::{FourBar, four_bar_closed_form, slider_crank_closed_form, wrap};
use planar_multibody::loops::{
    AssemblyOptions, Independent, LoopData, assemble, forward_dynamics, forward_dynamics_kkt,
};
use planar_multibody::urdf::{self, LoadOptions};
use planar_multibody::*;

fn link(name: &str, com_x: f64, mass: f64) -> String {
    format!(
        "<link name=\"{name}\"><inertial><origin xyz=\"{com_x} 0 0\"/><mass value=\"{mass}\"/>\
         <inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"{i}\" iyz=\"0\" izz=\"{i}\"/></inertial></link>",
        i = 0.01 * mass
    )
}

fn pin(name: &str, parent: &str, child: &str, x: f64) -> String {
    format!(
        "<joint name=\"{name}\" type=\"continuous\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\
         <origin xyz=\"{x} 0 0\"/><axis xyz=\"0 -1 0\"/></joint>"
    )
}

/// A robot of `links` pinned in series from the world, each `(link, joint, com_x, mass, x)`:
/// the link's inertial and its joint at `x` along the previous link; `loop_joint` closes it.
fn serial_robot(name: &str, links: &[(&str, &str, f64, f64, f64)], loop_joint: &str) -> String {
    let mut parent = "world";
    let mut body = String::new();
    for &(link_name, joint, com_x, mass, x) in links {
        body += &link(link_name, com_x, mass);
        body += &pin(joint, parent, link_name, x);
        parent = link_name;
    }
    format!("<robot name=\"{name}\"><link name=\"world\"/>{body}{loop_joint}</robot>")
}

/// A slider-crank in the x-z plane (crank 0.1, rod 0.3; tree world - crank - rod - slider)
/// with `loop_joint` closing it.
fn slider_crank(loop_joint: &str) -> String {
    let links = [
        ("crank", "crank_joint", 0.05, 0.2, 0.0),
        ("rod", "rod_joint", 0.15, 0.3, 0.1),
        ("slider", "pin", 0.0, 0.5, 0.3),
    ];
    serial_robot("tilted", &links, loop_joint)
}

#[test]
fn prismatic_loop_joint_on_a_rotated_origin_guides_the_slider_on_a_tilted_line() {
    // rpy = (0, -0.5, 0) turns x = (1, 0, 0) into (cos 0.5, 0, sin 0.5): in the x-z plane
    // (planar x = world x, planar y = world z) the guide runs at +0.5 rad through (0, 0.05)
    let alpha: f64 = 0.5;
    let text = slider_crank(
        "<loop_joint name=\"guide\" type=\"prismatic\"><parent link=\"world\"/><child link=\"slider\"/>\
         <origin xyz=\"0 0 0.05\" rpy=\"0 -0.5 0\"/><child_origin xyz=\"0 0 0\" rpy=\"0 -0.5 0\"/>\
         <axis xyz=\"1 0 0\"/></loop_joint>",
    );
    let (m, report) = urdf::load(&text, &LoadOptions::default()).unwrap();
    assert_eq!(report.plane.name, "xz");
    assert_eq!((m.nv(), m.constraint_rows()), (3, 2));
    assert!(matches!(m.loop_joints()[0].kind, LoopJointType::Prismatic { .. }));
    let (r, l, p0) = (0.1, 0.3, [0.0, 0.05]);
    let u = [alpha.cos(), alpha.sin()];
    let mut ld = LoopData::with_independent(&m, Independent::Joints(vec![0])).unwrap();
    let slider = m.body_id("slider").unwrap();
    let mut d = Data::new(&m);
    for theta in [0.3, 1.4, 2.8, -1.0] {
        // closed form: the slider at p0 + s u, at distance l from the crank tip
        let (s, rod_abs) = slider_crank_closed_form(r, l, p0, u, theta).unwrap();
        let tip = [p0[0] + s * u[0], p0[1] + s * u[1]];
        // a guess near that branch; the crank is held
        let mut q = vec![theta, wrap(rod_abs - theta) + 0.05, -rod_abs - 0.05];
        assemble(&m, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
        assert_eq!(q[0], theta);
        forward_kinematics(&m, &mut d, &q).unwrap();
        let p = body_point_world(&d, slider, [0.0, 0.0]);
        assert!((p[0] - tip[0]).abs() < 1e-10 && (p[1] - tip[1]).abs() < 1e-10, "{p:?} vs {tip:?}");
        // both frames carry the same rotation: the slider keeps the base's orientation
        assert!(wrap(d.x_world()[slider].angle()).abs() < 1e-10);
        // and the loop is usable by the dynamics
        let qd = [0.0; 3];
        let a = forward_dynamics(&m, &mut ld, &q, &qd, &[0.0; 3], &[]).unwrap().clone();
        let b = forward_dynamics_kkt(&m, &mut ld, &q, &qd, &[0.0; 3], &[]).unwrap();
        assert!((&a - b).amax() < 1e-9 * (1.0 + a.amax()));
    }
}

/// Crank 0.3, coupler 1.0 and rocker 0.8 as one chain from the base (the rocker hangs from the
/// coupler's tip pointing to the ground pivot).
const FOUR_BAR_CHAIN: [(&str, &str, f64, f64, f64); 3] = [
    ("crank", "crank_joint", 0.15, 0.3, 0.0),
    ("coupler", "coupler_joint", 0.5, 1.0, 0.3),
    ("rocker", "rocker_joint", 0.4, 0.8, 1.0),
];

/// [`FOUR_BAR_CHAIN`] plus a stub pinned at the rocker's far end.
fn chain_with_stub(loop_joint: &str) -> String {
    let mut links = FOUR_BAR_CHAIN.to_vec();
    links.push(("stub", "stub_joint", 0.05, 0.1, 0.8));
    serial_robot("welded", &links, loop_joint)
}

#[test]
fn fixed_loop_joint_welds_to_a_rotated_base_frame() {
    // the stub welded to the base at (1, 0) with rpy (0, -0.3, 0): planar angle +0.3, so the
    // chain is the four-bar of tests/data/four_bar.urdf (ground 1.0) with the stub held at 0.3
    let text = chain_with_stub(
        "<loop_joint name=\"bolt\" type=\"fixed\"><parent link=\"world\"/><child link=\"stub\"/>\
         <origin xyz=\"1.0 0 0\" rpy=\"0 -0.3 0\"/><child_origin xyz=\"0 0 0\"/></loop_joint>",
    );
    let (m, report) = urdf::load(&text, &LoadOptions::default()).unwrap();
    assert_eq!(report.loop_joints[0].raw.name, "bolt");
    assert_eq!(m.loop_joints()[0].kind, LoopJointType::Weld);
    assert_eq!((m.nv(), m.constraint_rows()), (4, 3));
    let p = FourBar { a: 0.3, b: 1.0, c: 0.8, d: 1.0, density: 1.0 };
    let mut ld = LoopData::with_independent(&m, Independent::Joints(vec![0])).unwrap();
    let stub = m.body_id("stub").unwrap();
    let mut d = Data::new(&m);
    for theta in [0.4, 1.9, -2.2] {
        for open in [true, false] {
            let exact = four_bar_closed_form(&p, theta, open).unwrap();
            // chain coordinates: the rocker points from the coupler's tip to the pivot
            let t3 = exact[0] + exact[1];
            let rocker = wrap(exact[2] + std::f64::consts::PI - t3);
            let stub_rel = wrap(0.3 - (exact[2] + std::f64::consts::PI));
            let mut q = vec![theta, exact[1] + 0.1, rocker - 0.1, stub_rel + 0.1];
            assemble(&m, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
            assert!(wrap(q[1] - exact[1]).abs() < 1e-10, "theta {theta} open {open}: {q:?} vs {exact:?}");
            assert!(wrap(q[2] - rocker).abs() < 1e-10);
            forward_kinematics(&m, &mut d, &q).unwrap();
            let o = body_point_world(&d, stub, [0.0, 0.0]);
            assert!((o[0] - 1.0).abs() < 1e-10 && o[1].abs() < 1e-10, "{o:?}");
            assert!(wrap(d.x_world()[stub].angle() - 0.3).abs() < 1e-10);
        }
    }
}

#[test]
fn revolute_loop_joint_axis_may_point_along_minus_n() {
    // the four-bar of tests/data/four_bar.urdf closed at the base with the axis along +y
    // (the plane normal is -y): the same two rows, the same closure
    let chain = |axis: &str| {
        let pivot = format!(
            "<loop_joint name=\"pivot\" type=\"revolute\"><parent link=\"world\"/><child link=\"rocker\"/>\
             <origin xyz=\"1.0 0 0\"/><child_origin xyz=\"0.8 0 0\"/><axis xyz=\"{axis}\"/></loop_joint>"
        );
        serial_robot("fb", &FOUR_BAR_CHAIN, &pivot)
    };
    let p = FourBar { a: 0.3, b: 1.0, c: 0.8, d: 1.0, density: 1.0 };
    let exact = four_bar_closed_form(&p, 0.7, true).unwrap();
    let q = [exact[0], exact[1], wrap(exact[2] + std::f64::consts::PI - exact[0] - exact[1])];
    for axis in ["0 -1 0", "0 1 0"] {
        let (m, _) = urdf::load(&chain(axis), &LoadOptions::default()).unwrap();
        assert_eq!(m.loop_joints()[0].kind, LoopJointType::Revolute);
        assert_eq!(m.loop_joints()[0].body_a, 0);
        let mut ld = LoopData::new(&m);
        let r = planar_multibody::loops::constraint_residual(&m, &mut ld, &q).unwrap();
        assert!(r < 1e-12, "axis {axis}: residual {r:e}");
    }
}

#[test]
fn malformed_loop_joints_are_named_errors() {
    let lj = |body: &str| slider_crank(&format!("<loop_joint name=\"guide\" {body}</loop_joint>"));
    let cases = [
        // (element, what the message must say)
        (lj("type=\"prismatic\"><parent link=\"world\"/><axis xyz=\"1 0 0\"/>"), "child"),
        (lj("type=\"prismatic\"><parent link=\"world\"/><child link=\"nope\"/>"), "nope"),
        (lj("type=\"prismatic\"><parent link=\"slider\"/><child link=\"slider\"/>"), "two different links"),
        (lj("type=\"ball\"><parent link=\"world\"/><child link=\"slider\"/>"), "ball"),
        (lj("><parent link=\"world\"/><child link=\"slider\"/>"), "type"),
        (
            lj("type=\"prismatic\"><parent link=\"world\"/><child link=\"slider\"/><axis xyz=\"0 0 0\"/>"),
            "zero-length axis",
        ),
        (
            lj(
                "type=\"prismatic\"><parent link=\"world\"/><child link=\"slider\"/><origin xyz=\"0 nan 0\"/>",
            ),
            "non-finite",
        ),
    ];
    for (text, needle) in &cases {
        match urdf::load(text, &LoadOptions::default()) {
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains("guide") && msg.contains(needle), "{msg} (expected `{needle}`)");
            }
            Ok(_) => panic!("accepted: {text}"),
        }
    }
    // an axis out of the plane is not planar, for either kind
    for (kind, axis) in [("prismatic", "0 1 0"), ("revolute", "1 0 0")] {
        let text = lj(&format!(
            "type=\"{kind}\"><parent link=\"world\"/><child link=\"slider\"/><axis xyz=\"{axis}\"/>"
        ));
        match urdf::load(&text, &LoadOptions::default()) {
            Err(Error::NotPlanar { joint, .. }) => assert_eq!(joint, "guide"),
            other => panic!("{kind} axis {axis}: {other:?}"),
        }
    }
    // a loop joint without a name names the line
    let text = slider_crank(
        "<loop_joint type=\"fixed\"><parent link=\"world\"/><child link=\"slider\"/></loop_joint>",
    );
    let msg = urdf::load(&text, &LoadOptions::default()).unwrap_err().to_string();
    assert!(msg.contains("without a name") && msg.contains("line"), "{msg}");
}

#[test]
fn a_loop_joint_from_a_file_is_passive_and_can_get_a_motor_on_the_builder() {
    let text = slider_crank(
        "<loop_joint name=\"guide\" type=\"prismatic\"><parent link=\"world\"/><child link=\"slider\"/>\
         <axis xyz=\"1 0 0\"/></loop_joint>",
    );
    let (m, _, mut b) = urdf::load_builder(&text, &LoadOptions::default()).unwrap();
    assert!(!m.loop_joints()[0].actuated);
    b.set_loop_joint_actuated("guide", true, 50.0).unwrap();
    let driven = b.build().unwrap();
    assert!(driven.loop_joints()[0].actuated && driven.loop_joints()[0].effort == 50.0);
    // a push along the guide (+x) on the slider at rest, crank held free: the slider
    // accelerates along +x and the passive model refuses the effort
    let mut ld = LoopData::with_independent(&driven, Independent::Joints(vec![0])).unwrap();
    let mut q = vec![0.4, -0.6, 0.2];
    assemble(&driven, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
    let qd = [0.0; 3];
    let rest = forward_dynamics(&driven, &mut ld, &q, &qd, &[0.0; 3], &[0.0]).unwrap().clone();
    let pushed = forward_dynamics(&driven, &mut ld, &q, &qd, &[0.0; 3], &[1.0]).unwrap().clone();
    // the slider's x velocity is act_rows . qd; its acceleration grows with the push
    let along = |a: &nalgebra::DVector<f64>| (0..3).map(|j| ld.act_rows[(0, j)] * a[j]).sum::<f64>();
    assert!(along(&pushed) > along(&rest));
    let mut ld_p = LoopData::new(&m);
    assert!(matches!(
        forward_dynamics(&m, &mut ld_p, &q, &qd, &[0.0; 3], &[1.0]),
        Err(Error::InvalidJoint { ref joint, .. }) if joint == "guide"
    ));
}
