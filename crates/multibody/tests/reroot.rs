//! Re-rooting keeps the physics: a robot on a floating base, re-rooted at a stance link, has at
//! every state the same world poses, kinetic and potential energy, and inverse dynamics (the old
//! root taking a pure force through the contact point) as the re-rooted model.

use planar_multibody::reroot::{JointOrigin, RerootOptions, reroot};
use planar_multibody::*;

use planar_testkit::SplitMix64 as Rng;

/// A random branched robot on a planar floating base, with rotated joint frames, offset centres
/// of mass, a welded foot link, prismatic and revolute joints.
fn robot(rng: &mut Rng, n: usize) -> Model {
    let mut b = ModelBuilder::new();
    b.add_floating_base("torso", "world", Inertia::new(2.0, [0.02, 0.1], 0.05)).unwrap();
    let mut names = vec!["torso".to_string()];
    for k in 0..n {
        let parent = names[(rng.uniform(0.0, names.len() as Real) as usize).min(names.len() - 1)].clone();
        let name = format!("l{k}");
        let spec = if k % 4 == 3 {
            JointSpec::prismatic(&format!("j{k}"), [rng.uniform(-1.0, 1.0), 1.0])
        } else {
            JointSpec::revolute(&format!("j{k}"))
        };
        let spec = spec
            .at_pose(rng.uniform(-0.2, 0.2), rng.uniform(-0.4, 0.0), rng.uniform(-1.0, 1.0))
            .position_limits(-1.0, 2.0);
        let inertia =
            Inertia::new(rng.uniform(0.3, 1.5), [rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.0)], 0.01);
        b.add_body(&name, &parent, spec, inertia).unwrap();
        names.push(name);
    }
    let last = names.last().unwrap().clone();
    b.add_body(
        "foot",
        &last,
        JointSpec::fixed("ankle_weld").at_pose(0.05, -0.3, 0.4),
        Inertia::new(0.4, [0.05, 0.0], 0.002),
    )
    .unwrap();
    b.build().unwrap()
}

fn classical_acc(data: &Data, body: usize, p: [Real; 2]) -> [Real; 2] {
    let (a, v) = (data.a()[body], data.v()[body]);
    let vp = [v.vx - v.w * p[1], v.vy + v.w * p[0]];
    let ap = [a.vx - a.w * p[1] - v.w * vp[1], a.vy + a.w * p[0] + v.w * vp[0]];
    data.x_world()[body].inv_rotate(ap)
}

#[test]
fn same_physics_after_rerooting() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for case in 0..30 {
        let old = robot(&mut rng, 3 + case % 5);
        let contact = [rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05)];
        let opts = RerootOptions { support_joint: "pin".into(), support_point: [0.3, -0.1] };
        let rr = reroot(&old, "foot", contact, &opts).unwrap();
        let new = &rr.model;
        assert_eq!(rr.dropped, vec!["torso_x", "torso_y", "torso_theta"]);
        assert_eq!(new.nv(), old.nv() - 2);
        assert_eq!(rr.joints[0], JointOrigin::Support);
        let n = new.nv();
        let q: Vec<Real> = (0..n).map(|_| rng.uniform(-0.8, 0.8)).collect();
        let qd: Vec<Real> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let tau_new: Vec<Real> = (0..n).map(|k| if k == 0 { 0.0 } else { rng.uniform(-2.0, 2.0) }).collect();
        let mut dn = Data::new(new);
        let qdd = aba(new, &mut dn, &q, &qd, &tau_new, ExternalForces::None).unwrap().clone();
        forward_kinematics_acc(new, &mut dn, &q, &qd, qdd.as_slice()).unwrap();
        // the old state: the torso's pose and motion from the new model, the joints by sign
        let torso_new = new.body_id("torso").unwrap();
        let origin = rr.new_x_old[torso_new].apply_point([0.0, 0.0]);
        let pos = body_point_world(&dn, torso_new, origin);
        let (vel, w) = body_point_velocity(&dn, torso_new, origin);
        let acc = classical_acc(&dn, torso_new, origin);
        let xw = rr.new_x_old[torso_new].inverse().compose(&dn.x_world()[torso_new]);
        let mut q_old = vec![0.0; old.nv()];
        let mut qd_old = vec![0.0; old.nv()];
        let mut qdd_old = vec![0.0; old.nv()];
        q_old[..3].copy_from_slice(&[pos[0], pos[1], xw.angle()]);
        qd_old[..3].copy_from_slice(&[vel[0], vel[1], w]);
        qdd_old[..3].copy_from_slice(&[acc[0], acc[1], dn.a()[torso_new].w]);
        for (k, j) in rr.joints.iter().enumerate() {
            if let JointOrigin::Joint { old: o, sign } = *j {
                q_old[o] = sign * q[k];
                qd_old[o] = sign * qd[k];
                qdd_old[o] = sign * qdd[k];
            }
        }
        // world poses of every body agree (old frame = new frame composed with new_x_old)
        let mut d_old = Data::new(&old);
        forward_kinematics(&old, &mut d_old, &q_old).unwrap();
        for i in 1..new.nb() {
            let ob = rr.old_body[i];
            let x_old_from_new = rr.new_x_old[i].inverse().compose(&dn.x_world()[i]);
            let xo = d_old.x_world()[ob];
            assert!((x_old_from_new.c - xo.c).abs() < 1e-12 && (x_old_from_new.s - xo.s).abs() < 1e-12);
            assert!(
                (x_old_from_new.r[0] - xo.r[0]).abs() < 1e-12
                    && (x_old_from_new.r[1] - xo.r[1]).abs() < 1e-12
            );
        }
        // the contact point is where the support joint is
        let foot = new.frame_id("foot").unwrap();
        let contact_new = new.frames()[foot].frame_x_body.inv_apply_point(contact);
        let cw = body_point_world(&dn, new.frames()[foot].body, contact_new);
        assert!((cw[0] - 0.3).abs() < 1e-12 && (cw[1] + 0.1).abs() < 1e-12, "contact at {cw:?}");
        // energies
        let ke_new = kinetic_energy(new, &mut dn, &q, &qd).unwrap();
        let ke_old = kinetic_energy(&old, &mut d_old, &q_old, &qd_old).unwrap();
        assert!((ke_new - ke_old).abs() < 1e-11 * (1.0 + ke_old), "KE {ke_new} vs {ke_old}");
        let pe_new = potential_energy(new, &mut dn, &q).unwrap();
        let pe_old = potential_energy(&old, &mut d_old, &q_old).unwrap();
        assert!((pe_new - pe_old).abs() < 1e-11 * (1.0 + pe_old.abs()));
        // inverse dynamics of the old model along the same motion, with the ground's force on the
        // foot (the force across the new support joint) as an external force: the robot joints
        // need the same torques (by sign) and the free floating base none
        rnea(new, &mut dn, &q, &qd, qdd.as_slice(), ExternalForces::None).unwrap();
        let ground = dn.x_world()[1].inv_apply_force(&dn.f()[1]);
        assert!(ground.moment_about(opts.support_point).abs() < 1e-9, "a passive pin carries no moment");
        let mut f_ext = vec![Force::ZERO; old.nv()];
        f_ext[rr.old_body[1] - 1] = ground;
        let tau_old =
            rnea(&old, &mut d_old, &q_old, &qd_old, &qdd_old, ExternalForces::World(&f_ext)).unwrap().clone();
        for (k, j) in rr.joints.iter().enumerate() {
            if let JointOrigin::Joint { old: o, sign } = *j {
                assert!(
                    (tau_old[o] - sign * tau_new[k]).abs() < 1e-9,
                    "joint {o}: {} vs {}",
                    tau_old[o],
                    sign * tau_new[k]
                );
            }
        }
        for k in 0..3 {
            assert!(tau_old[k].abs() < 1e-9, "floating base force {k}: {}", tau_old[k]);
        }
        // limits of reversed joints are mirrored
        for (k, j) in rr.joints.iter().enumerate() {
            if let JointOrigin::Joint { sign, .. } = *j {
                let l = new.limits()[k + 1];
                assert_eq!((l.lower, l.upper), if sign > 0.0 { (-1.0, 2.0) } else { (-2.0, 1.0) });
            }
        }
    }
}

#[test]
fn rerooting_twice_gives_back_the_pendulum() {
    // the triple pendulum stood on its tip, then on link1's old origin again: the same H and C
    let tp = models::triple_pendulum();
    let r1 = reroot(&tp, "link3", [0.0, 0.35], &RerootOptions::default()).unwrap();
    assert_eq!(r1.dropped, vec!["q1"]);
    let names: Vec<&str> = r1.model.joint_names_in_order().iter().map(|s| s.as_str()).collect();
    assert_eq!(names, ["support", "q3", "q2"]);
    let l1 = r1.model.body_id("link1").unwrap();
    let origin = r1.new_x_old[l1].apply_point([0.0, 0.0]);
    let r2 = reroot(
        &r1.model,
        "link1",
        origin,
        &RerootOptions { support_joint: "q1".into(), ..Default::default() },
    )
    .unwrap();
    let m2 = &r2.model;
    let names: Vec<&str> = m2.joint_names_in_order().iter().map(|s| s.as_str()).collect();
    assert_eq!(names, ["q1", "q2", "q3"]);
    let (mut d1, mut d2) = (Data::new(&tp), Data::new(m2));
    for (q, qd) in [([0.1, -0.4, 0.7], [0.3, 0.2, -1.0]), ([1.0, 0.5, -0.2], [-0.5, 1.0, 0.4])] {
        let h1 = crba(&tp, &mut d1, &q).unwrap().clone();
        let h2 = crba(m2, &mut d2, &q).unwrap().clone();
        assert!((h1 - h2).norm() < 1e-12);
        let c1 = bias_forces(&tp, &mut d1, &q, &qd, ExternalForces::None).unwrap().clone();
        let c2 = bias_forces(m2, &mut d2, &q, &qd, ExternalForces::None).unwrap().clone();
        assert!((c1 - c2).norm() < 1e-12);
    }
}

#[test]
fn reroot_errors() {
    let tp = models::triple_pendulum();
    assert!(matches!(
        reroot(&tp, "nope", [0.0, 0.0], &RerootOptions::default()),
        Err(Error::UnknownName { .. })
    ));
    assert!(matches!(
        reroot(&tp, "world", [0.0, 0.0], &RerootOptions::default()),
        Err(Error::InvalidJoint { .. })
    ));
    assert!(matches!(
        reroot(&tp, "link2", [Real::NAN, 0.0], &RerootOptions::default()),
        Err(Error::NonFinite { .. })
    ));
    let opts = RerootOptions { support_joint: "q2".into(), ..Default::default() };
    assert!(matches!(reroot(&tp, "link2", [0.0, 0.0], &opts), Err(Error::DuplicateName { .. })));
}
