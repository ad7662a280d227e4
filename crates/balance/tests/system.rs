//! The balance system's construction: the fictitious prismatic joint 0 of
//! eq. 7 is added internally and the user's model is left as it was; a robot described from its
//! floating base, re-rooted at its stance foot, is the paper's mechanism on one point, and its
//! plant quantities are the physical ones of the original description.

mod common;
use common::{Rng, close, random_g, random_robot, random_state};
use planar_balance::{BalanceSystem, Mapping, TimeConstant, Workspace, plant_gains};
use planar_multibody::reroot::{JointOrigin, RerootOptions, reroot};
use planar_multibody::{
    Data, Inertia, JointSpec, JointType, Model, ModelBuilder, Real, body_point_velocity, body_point_world,
    center_of_mass, crba, forward_kinematics_vel, momentum, system_inertia_world,
};

/// The augmented model is the user's model under a massless carriage on a prismatic x joint:
/// its inertia matrix without row and column 0 is the user's H (the support's row and column
/// negated for a clockwise support, whose variable the augmented model counts counter-clockwise),
/// and its row 0 is the horizontal momentum of a unit rate of each joint.
#[test]
fn joint_zero_is_added_and_the_users_model_is_untouched() {
    let mut rng = Rng(0x5eed_0001);
    for case in 0..30 {
        let n = 2 + rng.below(6);
        let mut model = random_robot(&mut rng, n, true);
        let sign = if case % 3 == 2 {
            // a clockwise support (a URDF axis pointing into the page)
            let mut b = ModelBuilder::from_model(&model);
            b.set_joint_type(&model.joint_names()[1], JointType::RevoluteCw).unwrap();
            model = b.build().unwrap();
            -1.0
        } else {
            1.0
        };
        let before = format!("{model:?}");
        let sys = BalanceSystem::new(&model, "s", Mapping::new(random_g(&mut rng, n - 1)).unwrap()).unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, qd) = random_state(&mut rng, n);
        plant_gains(&sys, &mut ws, &q, &qd).unwrap();
        // the user's model is unchanged, and it is what `model()` returns
        assert_eq!(format!("{model:?}"), before);
        assert_eq!(format!("{:?}", sys.model()), before);
        let aug = sys.augmented_model();
        assert_eq!(aug.nb(), model.nb() + 1);
        assert_eq!(aug.parents()[1], 0);
        assert_eq!(aug.joint_types()[1], JointType::Prismatic { axis: [1.0, 0.0] });
        assert_eq!(aug.inertias()[1], Inertia::ZERO);
        assert_eq!(aug.parents()[2], 1);
        assert_eq!(aug.joint_types()[2], JointType::Revolute);
        for b in 3..aug.nb() {
            assert_eq!(aug.parents()[b], model.parents()[b - 1] + 1);
            assert_eq!(aug.joint_types()[b], model.joint_types()[b - 1]);
        }
        // the same H below joint 0
        let mut qa = vec![0.0];
        qa.extend_from_slice(&q);
        qa[1] *= sign;
        let h_aug = crba(aug, &mut Data::new(aug), &qa).unwrap().clone();
        let h = crba(&model, &mut Data::new(&model), &q).unwrap().clone();
        let s = |i: usize| if i == 0 { sign } else { 1.0 };
        for i in 0..n {
            for j in 0..n {
                let want = s(i) * s(j) * h[(i, j)];
                assert!(
                    close(h_aug[(i + 1, j + 1)], want, 1e-12),
                    "H[{i},{j}] {} vs {want}",
                    h_aug[(i + 1, j + 1)]
                );
            }
        }
        // row 0: the horizontal momentum of a unit rate of joint j (joint 0 itself: the mass)
        let mut data = Data::new(&model);
        assert!(close(h_aug[(0, 0)], ws.gains().mass, 1e-14));
        for j in 0..n {
            let mut unit = vec![0.0; n];
            unit[j] = 1.0;
            let px = momentum(&model, &mut data, &q, &unit).unwrap().fx;
            assert!(close(h_aug[(0, j + 1)], s(j) * px, 1e-12), "H0{} {} vs {px}", j + 1, h_aug[(0, j + 1)]);
        }
        // the plant quantities do not depend on the support's sense: L, c and Tc are physical
        let l = momentum(&model, &mut data, &q, &qd).unwrap().moment_about(model.x_tree()[1].r);
        assert!(close(ws.gains().l, l, 1e-12), "L {} vs {l}", ws.gains().l);
    }
}

/// A branched robot on a planar floating base with a welded foot, as a URDF describes it.
fn floating_robot(rng: &mut Rng, n: usize) -> Model {
    let mut b = ModelBuilder::new();
    b.add_floating_base("torso", "world", Inertia::new(3.0, [0.0, 0.15], 0.08)).unwrap();
    let mut names = vec!["torso".to_string()];
    for k in 0..n {
        let parent = names[rng.below(names.len())].clone();
        let name = format!("l{k}");
        let spec = JointSpec::revolute(&format!("j{k}")).at_pose(
            rng.uniform(-0.1, 0.1),
            rng.uniform(-0.35, -0.1),
            rng.uniform(-0.5, 0.5),
        );
        let inertia =
            Inertia::new(rng.uniform(0.3, 1.5), [rng.uniform(-0.05, 0.05), rng.uniform(-0.2, -0.05)], 0.01);
        b.add_body(&name, &parent, spec, inertia).unwrap();
        names.push(name);
    }
    let last = names.last().unwrap().clone();
    b.add_body(
        "foot",
        &last,
        JointSpec::fixed("ankle_weld").at_pose(0.0, -0.3, 0.2),
        Inertia::new(0.4, [0.03, 0.0], 0.002),
    )
    .unwrap();
    b.build().unwrap()
}

/// Re-rooted at the foot, the robot's plant quantities (mass, centre of mass, L about the contact,
/// the rotational inertia about it, Tc) equal those of the original floating-base description at
/// the same physical state.
#[test]
fn rerooted_robot_has_the_physical_plant_quantities() {
    let mut rng = Rng(0x5eed_0002);
    let mut upright = 0;
    for case in 0..30 {
        let old = floating_robot(&mut rng, 2 + case % 5);
        let contact = [rng.uniform(-0.05, 0.05), rng.uniform(-0.03, 0.0)];
        let opts = RerootOptions { support_joint: "pin".into(), support_point: [0.2, 0.0] };
        let rr = reroot(&old, "foot", contact, &opts).unwrap();
        let new = &rr.model;
        let n = new.nv();
        let sys = BalanceSystem::with_identity(new, "pin").unwrap();
        let mut ws = Workspace::new(&sys);
        let q: Vec<Real> = (0..n).map(|_| rng.uniform(-0.6, 0.6)).collect();
        let qd: Vec<Real> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap().clone();
        // the old state: the torso's pose and motion from the new model, the joints by sign
        let mut dn = Data::new(new);
        forward_kinematics_vel(new, &mut dn, &q, &qd).unwrap();
        let torso = new.body_id("torso").unwrap();
        let origin = rr.new_x_old[torso].apply_point([0.0, 0.0]);
        let pos = body_point_world(&dn, torso, origin);
        let (vel, w) = body_point_velocity(&dn, torso, origin);
        let xw = rr.new_x_old[torso].inverse().compose(&dn.x_world()[torso]);
        let mut q_old = vec![0.0; old.nv()];
        let mut qd_old = vec![0.0; old.nv()];
        q_old[..3].copy_from_slice(&[pos[0], pos[1], xw.angle()]);
        qd_old[..3].copy_from_slice(&[vel[0], vel[1], w]);
        for (k, j) in rr.joints.iter().enumerate() {
            if let JointOrigin::Joint { old: o, sign } = *j {
                q_old[o] = sign * q[k];
                qd_old[o] = sign * qd[k];
            }
        }
        let p = opts.support_point;
        let mut d_old = Data::new(&old);
        // the old robot's contact point is at rest at the support
        let foot = old.frame_id("foot").unwrap();
        let (fb, f_x_b) = (old.frames()[foot].body, old.frames()[foot].frame_x_body);
        forward_kinematics_vel(&old, &mut d_old, &q_old, &qd_old).unwrap();
        let c_body = f_x_b.inv_apply_point(contact);
        let cw = body_point_world(&d_old, fb, c_body);
        let (cv, _) = body_point_velocity(&d_old, fb, c_body);
        assert!((cw[0] - p[0]).abs() < 1e-12 && (cw[1] - p[1]).abs() < 1e-12, "contact at {cw:?}");
        assert!(cv[0].abs() < 1e-12 && cv[1].abs() < 1e-12, "contact moves at {cv:?}");
        // mass, centre of mass, L about the contact, I about it (eq. 17), Tc (eq. 16)
        let total = system_inertia_world(&old, &mut d_old, &q_old).unwrap();
        let c = center_of_mass(&old, &mut d_old, &q_old).unwrap();
        let i_p =
            total.i_o - 2.0 * (p[0] * total.h[0] + p[1] * total.h[1]) + total.m * (p[0] * p[0] + p[1] * p[1]);
        assert!(close(pg.mass, total.m, 1e-13));
        assert!(close(pg.com[0], c[0] - p[0], 1e-12) && close(pg.com[1], c[1] - p[1], 1e-12));
        assert!(close(pg.h11, i_p, 1e-12) && close(pg.h01, -total.m * (c[1] - p[1]), 1e-12));
        let l = momentum(&old, &mut d_old, &q_old, &qd_old).unwrap().moment_about(p);
        assert!(close(pg.l, l, 1e-12), "L {} vs {l}", pg.l);
        if let TimeConstant::Real(tc) = pg.tc {
            upright += 1;
            assert!(close(tc * tc, i_p / (total.m * 9.81 * (c[1] - p[1])), 1e-11));
        }
    }
    assert!(upright > 0, "no case stood above its foot");
}
