//! Every bad input to the builder gets its typed error.

use planar_multibody::*;

fn base() -> ModelBuilder {
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::revolute("ja"), Inertia::new(1.0, [0.0, 0.5], 0.01)).unwrap();
    b
}

#[test]
fn unknown_parent() {
    let mut b = base();
    let e =
        b.add_body("x", "nope", JointSpec::revolute("jx"), Inertia::point_mass(1.0, [1.0, 0.0])).unwrap_err();
    assert_eq!(e, Error::UnknownParent { body: "x".into(), parent: "nope".into() });
}

#[test]
fn duplicate_names() {
    let mut b = base();
    let e = b
        .add_body("a", "world", JointSpec::revolute("jb"), Inertia::point_mass(1.0, [1.0, 0.0]))
        .unwrap_err();
    assert_eq!(e, Error::DuplicateName { kind: "body", name: "a".into() });
    let e = b
        .add_body("b", "world", JointSpec::revolute("ja"), Inertia::point_mass(1.0, [1.0, 0.0]))
        .unwrap_err();
    assert_eq!(e, Error::DuplicateName { kind: "joint", name: "ja".into() });
    b.add_frame("tip", "a", Transform::IDENTITY).unwrap();
    let e = b.add_frame("tip", "a", Transform::IDENTITY).unwrap_err();
    assert_eq!(e, Error::DuplicateName { kind: "frame", name: "tip".into() });
    // a welded link is a frame of its own name, so it cannot take an existing frame's name
    let e =
        b.add_body("tip", "a", JointSpec::fixed("weld"), Inertia::point_mass(1.0, [1.0, 0.0])).unwrap_err();
    assert_eq!(e, Error::DuplicateName { kind: "frame", name: "tip".into() });
    b.add_body("w", "a", JointSpec::fixed("weld"), Inertia::point_mass(1.0, [1.0, 0.0])).unwrap();
    let e = b.add_frame("w", "a", Transform::IDENTITY).unwrap_err();
    assert_eq!(e, Error::DuplicateName { kind: "frame", name: "w".into() });
}

#[test]
fn negative_or_non_finite_mass_and_inertia() {
    let mut b = base();
    let e =
        b.add_body("x", "a", JointSpec::revolute("jx"), Inertia::point_mass(-1.0, [1.0, 0.0])).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidInertia { body, reason } if body == "x" && reason.contains("negative mass")),
        "{e}"
    );
    let e = b.add_body("x", "a", JointSpec::revolute("jx"), Inertia::new(1.0, [0.0, 0.0], -0.5)).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidInertia { body, reason } if body == "x" && reason.contains("rotational")),
        "{e}"
    );
    let e =
        b.add_body("x", "a", JointSpec::revolute("jx"), Inertia::new(f64::NAN, [0.0, 0.0], 0.1)).unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "inertia", .. }), "{e}");
    let e = b
        .add_body("x", "a", JointSpec::revolute("jx"), Inertia::new(1.0, [f64::INFINITY, 0.0], 0.1))
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "inertia", .. }), "{e}");
}

#[test]
fn zero_mass_subtree() {
    let mut b = base();
    b.add_body("x", "a", JointSpec::prismatic("jx", [1.0, 0.0]), Inertia::ZERO).unwrap();
    let e = b.build().unwrap_err();
    assert_eq!(e, Error::ZeroMassSubtree { joint: "jx".into(), what: "mass" });
    // a point mass on a revolute axis has no rotational inertia about it
    let mut b = ModelBuilder::new();
    b.add_body("p", "world", JointSpec::revolute("jp"), Inertia::point_mass(1.0, [0.0, 0.0])).unwrap();
    assert_eq!(
        b.build().unwrap_err(),
        Error::ZeroMassSubtree { joint: "jp".into(), what: "rotational inertia" }
    );
    // a massless intermediate body is fine when its subtree has mass (floating base)
    let mut b = ModelBuilder::new();
    b.add_floating_base("torso", "world", Inertia::new(2.0, [0.0, 0.0], 0.1)).unwrap();
    assert_eq!(b.build().unwrap().nv(), 3);
}

#[test]
fn nan_or_inf_in_joints_and_gravity() {
    let mut b = base();
    let e = b
        .add_body("x", "a", JointSpec::revolute("jx").at(f64::NAN, 0.0), Inertia::point_mass(1.0, [1.0, 0.0]))
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "joint origin", .. }), "{e}");
    let e = b
        .add_body("x", "a", JointSpec::prismatic("jx", [0.0, 0.0]), Inertia::point_mass(1.0, [1.0, 0.0]))
        .unwrap_err();
    assert!(matches!(&e, Error::InvalidJoint { joint, .. } if joint == "jx"), "{e}");
    let e = b
        .add_body(
            "x",
            "a",
            JointSpec::revolute("jx").damping(f64::INFINITY),
            Inertia::point_mass(1.0, [1.0, 0.0]),
        )
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "damping" | "armature" | "friction", .. }), "{e}");
    let e = b
        .add_body(
            "x",
            "a",
            JointSpec::revolute("jx").position_limits(1.0, -1.0),
            Inertia::point_mass(1.0, [1.0, 0.0]),
        )
        .unwrap_err();
    assert!(matches!(&e, Error::InvalidJoint { reason, .. } if reason.contains("lower limit")), "{e}");
    let e = b
        .add_body(
            "x",
            "a",
            JointSpec::revolute("jx").effort_limit(-2.0),
            Inertia::point_mass(1.0, [1.0, 0.0]),
        )
        .unwrap_err();
    assert!(matches!(e, Error::InvalidJoint { .. }), "{e}");
    let e = b.add_frame("f", "a", Transform::translation([f64::NAN, 0.0])).unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "frame placement", .. }), "{e}");
    b.gravity([0.0, f64::NAN]);
    assert!(matches!(b.build().unwrap_err(), Error::NonFinite { what: "gravity", .. }));
}

#[test]
fn welded_links_merge_mass_and_keep_a_frame() {
    let mut b = base();
    b.add_body(
        "w",
        "a",
        JointSpec::fixed("weld").at_pose(0.0, 1.0, 0.5),
        Inertia::new(2.0, [0.1, 0.0], 0.02),
    )
    .unwrap();
    let m = b.build().unwrap();
    assert_eq!(m.nv(), 1);
    assert!((m.total_mass() - 3.0).abs() < 1e-15);
    let f = m.frame_id("w").unwrap();
    assert_eq!(m.frames()[f].body, 1);
    // the merged centre of mass: (1 * (0, 0.5) + 2 * ((0, 1) + R(0.5) (0.1, 0))) / 3
    let c = m.inertias()[1].com();
    let (s, co) = 0.5f64.sin_cos();
    let expect = [(2.0 * 0.1 * co) / 3.0, (0.5 + 2.0 * (1.0 + 0.1 * s)) / 3.0];
    assert!((c[0] - expect[0]).abs() < 1e-15 && (c[1] - expect[1]).abs() < 1e-15, "{c:?} {expect:?}");
    let unknown = m.joint_index("nope").unwrap_err();
    assert_eq!(unknown, Error::UnknownName { kind: "joint", name: "nope".into() });
}

fn point() -> Inertia {
    Inertia::point_mass(1.0, [1.0, 0.0])
}

/// A NaN or an infinity in a prismatic axis is non-finite (and names the joint); a zero axis
/// is invalid; any other direction is normalised.
#[test]
fn prismatic_axis_non_finite_or_zero() {
    for axis in [[f64::NAN, 1.0], [0.0, f64::INFINITY], [f64::NEG_INFINITY, 0.0]] {
        let mut b = base();
        let e = b.add_body("x", "a", JointSpec::prismatic("jx", axis), point()).unwrap_err();
        assert_eq!(e, Error::NonFinite { what: "joint axis", at: Location::Joint("jx".into()) }, "{axis:?}");
    }
    let mut b = base();
    b.add_body("x", "a", JointSpec::prismatic("jx", [3.0, -4.0]), point()).unwrap();
    let m = b.build().unwrap();
    assert_eq!(m.joint_types()[2], JointType::Prismatic { axis: [0.6, -0.8] });
}

/// NaN in any limit is non-finite; infinite limits mean "none" except where they leave no
/// position at all; negative effort or velocity limits are invalid.
#[test]
fn joint_limits_nan_or_impossible() {
    let nan = f64::NAN;
    for spec in [
        JointSpec::revolute("jx").position_limits(nan, 1.0),
        JointSpec::revolute("jx").position_limits(-1.0, nan),
        JointSpec::revolute("jx").velocity_limit(nan),
        JointSpec::revolute("jx").effort_limit(nan),
    ] {
        let mut b = base();
        let e = b.add_body("x", "a", spec.clone(), point()).unwrap_err();
        assert_eq!(
            e,
            Error::NonFinite { what: "joint limits", at: Location::Joint("jx".into()) },
            "{spec:?}"
        );
    }
    for (spec, why) in [
        (JointSpec::revolute("jx").position_limits(f64::INFINITY, f64::INFINITY), "no position"),
        (JointSpec::revolute("jx").position_limits(f64::NEG_INFINITY, f64::NEG_INFINITY), "no position"),
        (JointSpec::revolute("jx").velocity_limit(-1.0), "negative"),
        (JointSpec::revolute("jx").effort_limit(-0.1), "negative"),
    ] {
        let mut b = base();
        let e = b.add_body("x", "a", spec, point()).unwrap_err();
        assert!(
            matches!(&e, Error::InvalidJoint { joint, reason } if joint == "jx" && reason.contains(why)),
            "{e}"
        );
    }
    // infinite bounds and limits are "absent", and are kept as given
    let mut b = base();
    let spec =
        JointSpec::revolute("jx").position_limits(f64::NEG_INFINITY, 2.0).velocity_limit(f64::INFINITY);
    b.add_body("x", "a", spec.effort_limit(3.0), point()).unwrap();
    let m = b.build().unwrap();
    assert_eq!(
        m.limits()[2],
        JointLimits { lower: f64::NEG_INFINITY, upper: 2.0, velocity: f64::INFINITY, effort: 3.0 }
    );
}

/// Damping, armature and friction: NaN or infinite is non-finite, negative is invalid, and
/// the error says which parameter of which joint.
#[test]
fn joint_parameters_nan_inf_or_negative() {
    type Set = fn(JointSpec, f64) -> JointSpec;
    let setters: [(&str, Set); 3] = [
        ("damping", JointSpec::damping),
        ("armature", JointSpec::armature),
        ("friction", JointSpec::friction),
    ];
    for (what, set) in setters {
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut b = base();
            let e = b.add_body("x", "a", set(JointSpec::revolute("jx"), v), point()).unwrap_err();
            assert_eq!(e, Error::NonFinite { what, at: Location::Joint("jx".into()) }, "{what} = {v}");
        }
        let mut b = base();
        let e = b.add_body("x", "a", set(JointSpec::revolute("jx"), -0.5), point()).unwrap_err();
        assert!(
            matches!(&e, Error::InvalidJoint { joint, reason } if joint == "jx" && reason.contains(what)),
            "{e}"
        );
    }
}

/// A joint origin with a NaN angle or an infinite offset, or a hand-made rotation off the
/// unit circle, is rejected with the joint's name.
#[test]
fn joint_origin_non_finite_or_not_rigid() {
    for spec in [
        JointSpec::revolute("jx").at_pose(0.0, 0.0, f64::NAN),
        JointSpec::revolute("jx").at(0.0, f64::INFINITY),
        JointSpec::fixed("jx").at(f64::NAN, 0.0),
    ] {
        let mut b = base();
        let e = b.add_body("x", "a", spec, point()).unwrap_err();
        assert_eq!(e, Error::NonFinite { what: "joint origin", at: Location::Joint("jx".into()) });
    }
    let mut spec = JointSpec::revolute("jx");
    spec.origin = Transform { c: 2.0, s: 0.0, r: [0.0, 0.0] };
    let mut b = base();
    let e = b.add_body("x", "a", spec, point()).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidJoint { joint, reason } if joint == "jx" && reason.contains("rigid")),
        "{e}"
    );
}

/// Frames: NaN or infinite placement, a rotation off the unit circle, an unknown link, a
/// duplicate name.
#[test]
fn frame_errors() {
    let mut b = base();
    for x in [Transform::new(f64::NAN, [0.0, 0.0]), Transform::translation([0.0, f64::NEG_INFINITY])] {
        let e = b.add_frame("f", "a", x).unwrap_err();
        assert_eq!(e, Error::NonFinite { what: "frame placement", at: Location::Frame("f".into()) });
    }
    let e = b.add_frame("f", "a", Transform { c: 0.0, s: 0.0, r: [0.1, 0.0] }).unwrap_err();
    assert!(matches!(&e, Error::InvalidFrame { frame, .. } if frame == "f"), "{e}");
    let e = b.add_frame("f", "nope", Transform::IDENTITY).unwrap_err();
    assert_eq!(e, Error::UnknownName { kind: "link", name: "nope".into() });
    // frames on the base and on a welded link are fine
    b.add_body("w", "a", JointSpec::fixed("weld").at(0.0, 1.0), Inertia::ZERO).unwrap();
    b.add_frame("on_base", "world", Transform::translation([1.0, 0.0])).unwrap();
    b.add_frame("on_weld", "w", Transform::new(0.3, [0.0, 0.2])).unwrap();
    let m = b.build().unwrap();
    let f = &m.frames()[m.frame_id("on_weld").unwrap()];
    assert_eq!(f.body, 1);
    assert!((f.frame_x_body.r[1] - 1.2).abs() < 1e-15 && (f.frame_x_body.angle() - 0.3).abs() < 1e-15);
}

/// Every non-finite entry of an inertia, on moving and on welded bodies and on a floating
/// base, is non-finite and names the body; impossible mass properties are invalid.
#[test]
fn inertia_non_finite_anywhere() {
    let bad = [
        Inertia { m: f64::NAN, h: [0.0, 0.0], i_o: 0.1 },
        Inertia { m: 1.0, h: [f64::INFINITY, 0.0], i_o: 0.1 },
        Inertia { m: 1.0, h: [0.0, f64::NAN], i_o: 0.1 },
        Inertia { m: 1.0, h: [0.0, 0.0], i_o: f64::INFINITY },
    ];
    for i in bad {
        for spec in
            [JointSpec::revolute("jx"), JointSpec::fixed("jx"), JointSpec::prismatic("jx", [1.0, 0.0])]
        {
            let mut b = base();
            let e = b.add_body("x", "a", spec, i).unwrap_err();
            assert_eq!(e, Error::NonFinite { what: "inertia", at: Location::Body("x".into()) }, "{i:?}");
        }
        let mut b = ModelBuilder::new();
        let e = b.add_floating_base("torso", "world", i).unwrap_err();
        assert_eq!(e, Error::NonFinite { what: "inertia", at: Location::Body("torso".into()) });
    }
    // negative mass on a welded link; a first moment without mass; i_o below m |c|^2
    for (i, why) in [
        (Inertia::point_mass(-0.5, [0.0, 0.0]), "negative mass"),
        (Inertia { m: 0.0, h: [0.1, 0.0], i_o: 0.0 }, "first moment"),
        (Inertia { m: 1.0, h: [1.0, 0.0], i_o: 0.5 }, "rotational"),
    ] {
        let mut b = base();
        let e = b.add_body("x", "a", JointSpec::fixed("jx"), i).unwrap_err();
        assert!(
            matches!(&e, Error::InvalidInertia { body, reason } if body == "x" && reason.contains(why)),
            "{e}"
        );
    }
}

/// Gravity with an infinity or a NaN in either component.
#[test]
fn gravity_non_finite() {
    for g in [[f64::INFINITY, 0.0], [0.0, f64::NEG_INFINITY], [f64::NAN, -9.81]] {
        let mut b = base();
        b.gravity(g);
        assert_eq!(b.build().unwrap_err(), Error::NonFinite { what: "gravity", at: Location::Model });
    }
}

/// A massless moving subtree deep in the tree (a chain of massless bodies) is reported at the
/// joint nearest the root whose whole subtree is massless, and passes once mass hangs at its
/// end; a massless branch beside a massive one is named; a revolute joint whose subtree is a
/// point mass on its axis passes with an armature.
#[test]
fn zero_mass_subtree_deep_and_armature() {
    let mut b = base();
    b.add_body("m1", "a", JointSpec::revolute("j1").at(0.0, 1.0), Inertia::ZERO).unwrap();
    b.add_body("m2", "m1", JointSpec::prismatic("j2", [0.0, 1.0]), Inertia::ZERO).unwrap();
    b.add_body("m3", "m2", JointSpec::revolute("j3"), Inertia::ZERO).unwrap();
    assert_eq!(b.build().unwrap_err(), Error::ZeroMassSubtree { joint: "j1".into(), what: "mass" });
    // with a rigid body at the end of the massless chain, everything has mass (a point mass
    // there would be degenerate: three joints for its two degrees of freedom)
    b.add_body("m4", "m3", JointSpec::fixed("w4").at(0.5, 0.0), Inertia::new(1.0, [0.0, 0.0], 0.01)).unwrap();
    assert_eq!(b.build().unwrap().nv(), 4);
    // a point mass on a revolute axis, with and without armature
    let mut b = ModelBuilder::new();
    b.add_body("p", "world", JointSpec::revolute("jp").armature(0.01), Inertia::point_mass(1.0, [0.0, 0.0]))
        .unwrap();
    assert_eq!(b.build().unwrap().nv(), 1);
    // a massless branch beside a massive one: the massless branch's joint is named
    let mut b = base();
    b.add_body("leaf", "world", JointSpec::revolute("empty").at(1.0, 0.0), Inertia::ZERO).unwrap();
    assert_eq!(b.build().unwrap_err(), Error::ZeroMassSubtree { joint: "empty".into(), what: "mass" });
}

/// The error messages name what went wrong and where.
#[test]
fn messages_name_what_and_where() {
    let mut b = base();
    let e = b.add_body("x", "nope", JointSpec::revolute("jx"), point()).unwrap_err();
    assert_eq!(e.to_string(), "body `x`: unknown parent `nope`");
    let e = b.add_body("x", "a", JointSpec::revolute("jx").damping(f64::NAN), point()).unwrap_err();
    assert_eq!(e.to_string(), "non-finite value in damping at joint `jx`");
    b.add_body("z", "a", JointSpec::revolute("jz"), Inertia::ZERO).unwrap();
    let e = b.build().unwrap_err();
    assert!(e.to_string().starts_with("joint `jz`: the subtree it moves has zero mass"), "{e}");
}

/// A model with no moving body (only the base, perhaps with welded links) builds, and every
/// algorithm returns empty or zero results instead of panicking or dividing by zero.
#[test]
fn model_without_moving_bodies() {
    let mut b = ModelBuilder::new();
    b.add_body("table", "world", JointSpec::fixed("bolt").at(1.0, 0.0), Inertia::new(3.0, [0.0, 0.5], 0.1))
        .unwrap();
    b.add_frame("corner", "table", Transform::translation([0.2, 0.0])).unwrap();
    let model = b.build().unwrap();
    assert_eq!(model.nv(), 0);
    let mut data = Data::new(&model);
    let none: [f64; 0] = [];
    assert_eq!(crba(&model, &mut data, &none).unwrap().len(), 0);
    assert_eq!(rnea(&model, &mut data, &none, &none, &none, ExternalForces::None).unwrap().len(), 0);
    assert_eq!(aba(&model, &mut data, &none, &none, &none, ExternalForces::None).unwrap().len(), 0);
    assert_eq!(
        forward_dynamics_crba(&model, &mut data, &none, &none, &none, ExternalForces::None).unwrap().len(),
        0
    );
    assert_eq!(center_of_mass(&model, &mut data, &none).unwrap(), [0.0, 0.0]);
    assert_eq!(center_of_mass_velocity(&model, &mut data, &none, &none).unwrap(), ([0.0, 0.0], [0.0, 0.0]));
    assert_eq!(total_energy(&model, &mut data, &none, &none).unwrap(), 0.0);
    forward_kinematics(&model, &mut data, &none).unwrap();
    let (p, _) = frame_pose(&model, &data, model.frame_id("corner").unwrap());
    assert!((p[0] - 1.2).abs() < 1e-15 && p[1].abs() < 1e-15);
    let tr = simulate(&model, &none, &none, 3, SimOptions::default()).unwrap();
    assert_eq!(tr.len(), 4);
}

/// A joint whose motion its descendants' joints already provide for the mass it carries
/// makes H singular at every configuration; the builder names it (forward dynamics would
/// otherwise return qdd of order 1e16 for the oblique sliders below, silently).
#[test]
fn degenerate_joint_combinations() {
    let body = Inertia::new(1.3, [0.1, 0.2], 0.03);
    let degenerate = |b: &mut ModelBuilder, joints: &[&str]| {
        let e = b.build().unwrap_err();
        assert!(
            matches!(&e, Error::InvalidJoint { joint, reason } if joints.contains(&joint.as_str()) && reason.contains("singular")),
            "{e}"
        );
    };
    // two prismatic joints along one oblique axis in a row
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::prismatic("j1", [0.6, 0.8]), Inertia::ZERO).unwrap();
    b.add_body("b", "a", JointSpec::prismatic("j2", [0.6, 0.8]), body).unwrap();
    degenerate(&mut b, &["j1"]);
    // two revolute joints on one point with nothing between them
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::revolute("j1").at(0.3, 0.1), Inertia::ZERO).unwrap();
    b.add_body("b", "a", JointSpec::revolute("j2"), body).unwrap();
    degenerate(&mut b, &["j1"]);
    // a point mass (no rotational inertia) on a 3-DoF floating base, off the theta axis
    let mut b = ModelBuilder::new();
    b.add_floating_base("ball", "world", Inertia::point_mass(2.0, [0.1, 0.0])).unwrap();
    degenerate(&mut b, &["ball_x", "ball_y"]);
    // the same shapes with inertia between the joints, or a rotational inertia, are fine
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::revolute("j1").at(0.3, 0.1), Inertia::new(0.1, [0.0, 0.0], 0.001))
        .unwrap();
    b.add_body("b", "a", JointSpec::revolute("j2"), body).unwrap();
    b.build().unwrap();
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::prismatic("j1", [0.6, 0.8]), Inertia::ZERO).unwrap();
    b.add_body("b", "a", JointSpec::prismatic("j2", [0.8, -0.6]), body).unwrap();
    b.build().unwrap();
    let mut b = ModelBuilder::new();
    b.add_floating_base("ball", "world", Inertia::new(2.0, [0.1, 0.0], 1e-4)).unwrap();
    b.build().unwrap();
    // revolute, prismatic, revolute with both revolute axes on one point at q = 0 only:
    // singular there, regular elsewhere, so it builds
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::revolute("j1"), Inertia::ZERO).unwrap();
    b.add_body("s", "a", JointSpec::prismatic("j2", [1.0, 0.0]), Inertia::ZERO).unwrap();
    b.add_body("c", "s", JointSpec::revolute("j3"), Inertia::new(1.0, [0.5, 0.0], 0.01)).unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    assert!(
        forward_dynamics_crba(&model, &mut data, &[0.0; 3], &[0.0; 3], &[0.0; 3], ExternalForces::None)
            .is_err()
    );
    assert!(
        forward_dynamics_crba(
            &model,
            &mut data,
            &[0.0, 0.4, 0.0],
            &[0.0; 3],
            &[0.0; 3],
            ExternalForces::None
        )
        .is_ok()
    );
}

/// A serial chain of `n` revolute links of length `l`, each a uniform rod of mass `mass(k)`
/// (with `point` set, a point mass at the link's end instead).
fn chain(n: usize, l: f64, mass: impl Fn(usize) -> f64, point: bool) -> ModelBuilder {
    let mut b = ModelBuilder::new();
    for k in 0..n {
        let parent = if k == 0 { "world".to_string() } else { format!("l{}", k - 1) };
        let y = if k == 0 { 0.0 } else { -l };
        let m = mass(k);
        let inertia =
            if point { Inertia::point_mass(m, [0.0, -l]) } else { Inertia::rod(m, [0.0, 0.0], [0.0, -l]) };
        b.add_body(&format!("l{k}"), &parent, JointSpec::revolute(&format!("j{k}")).at(0.0, y), inertia)
            .unwrap();
    }
    b
}

/// Long regular chains build: 3,000 identical 1 kg, 1 m links (rods and point masses), 10,000
/// rods, 2,000 links of 1e-6 kg and 1 mm, and a chain whose masses alternate between 1e4 kg
/// and 1e-4 kg (mass ratios of 1e8). The singularity test compares each articulated pivot with
/// its own local scale, so neither the length nor the units of a chain matter.
#[test]
fn long_tiny_and_lopsided_chains_build() {
    for point in [false, true] {
        let m = chain(3000, 1.0, |_| 1.0, point).build().unwrap();
        assert_eq!(m.nv(), 3000);
    }
    let m = chain(10_000, 1.0, |_| 1.0, false).build().unwrap();
    assert_eq!(m.nv(), 10_000);
    assert!((m.total_mass() - 10_000.0).abs() < 1e-9);
    let m = chain(2000, 1e-3, |_| 1e-6, false).build().unwrap();
    assert!((m.total_mass() - 2000.0 * 1e-6).abs() < 1e-15);
    let m = chain(1000, 0.5, |k| if k % 2 == 0 { 1e4 } else { 1e-4 }, false).build().unwrap();
    assert_eq!(m.nv(), 1000);
    // and the model is usable: ABA at a generic state gives finite accelerations that RNEA maps
    // back to the torques
    let m = chain(200, 0.5, |k| if k % 2 == 0 { 1e4 } else { 1e-4 }, false).build().unwrap();
    let mut d = Data::new(&m);
    let q: Vec<f64> = (0..200).map(|k| 0.3 * (k as f64).sin()).collect();
    let zero = vec![0.0; 200];
    let qdd = aba(&m, &mut d, &q, &zero, &zero, ExternalForces::None).unwrap().clone();
    assert!(qdd.iter().all(|x| x.is_finite()));
    let tau = rnea(&m, &mut d, &q, &zero, qdd.as_slice(), ExternalForces::None).unwrap();
    let g = gravity_torques(&m, &mut Data::new(&m), &q).unwrap().clone();
    assert!(tau.iter().zip(g.iter()).all(|(t, g)| t.abs() <= 1e-6 * (1.0 + g.abs())), "tau = 0 is recovered");
}

/// Every joint whose subtree has no mass is named in one error (the nearest the root of each
/// massless branch), with the revolute joints whose subtree has no rotational inertia.
#[test]
fn every_massless_subtree_in_one_error() {
    let mut b = base();
    b.add_body("e1", "a", JointSpec::revolute("empty1").at(1.0, 0.0), Inertia::ZERO).unwrap();
    b.add_body("e2", "e1", JointSpec::prismatic("inside", [1.0, 0.0]), Inertia::ZERO).unwrap();
    b.add_body("e3", "world", JointSpec::prismatic("empty2", [0.0, 1.0]), Inertia::ZERO).unwrap();
    b.add_body("p", "a", JointSpec::revolute("on_axis").at(0.0, 0.5), Inertia::point_mass(1.0, [0.0, 0.0]))
        .unwrap();
    let e = b.build().unwrap_err();
    assert_eq!(
        e,
        Error::ZeroMassSubtrees {
            mass: vec!["empty1".into(), "empty2".into()],
            rotational: vec!["on_axis".into()]
        }
    );
    let text = e.to_string();
    assert!(
        text.contains("`empty1`, `empty2`") && text.contains("`on_axis`") && text.contains("singular"),
        "{text}"
    );
}
