//! A counting global allocator proves that every algorithm allocates nothing after `Data::new`:
//! kinematics (poses, velocities, accelerations, frames, point Jacobians), centre of mass,
//! momentum, energies, RNEA (with and without external forces in both conventions), bias and
//! gravity forces, the derivatives of the RNEA and the ABA, CRBA and selected rows, ABA, CRBA + LTDL factor + solve, and the simulator's
//! step with both integrators and both solvers, with the joint limits enforced both without
//! and with contacts (and the limit stops on their own).

mod common;

use planar_multibody::*;
use planar_testkit::allocations as count;

#[global_allocator]
static GLOBAL: planar_testkit::Counting = planar_testkit::Counting;

#[test]
fn algorithms_do_not_allocate() {
    // the counter sees allocations at all
    let (seen, v) = count(|| vec![1.0f64; 16]);
    assert!(seen >= 1 && v.len() == 16);
    for model in [models::sagittal_biped(), models::revolute_chain(12), models::triple_pendulum()] {
        let n = model.nv();
        let q: Vec<f64> = (0..n).map(|k| 0.1 * k as f64).collect();
        let qd: Vec<f64> = (0..n).map(|k| 0.05 * k as f64 - 0.2).collect();
        let tau: Vec<f64> = (0..n).map(|k| 0.3 - 0.01 * k as f64).collect();
        let fext = vec![Force::new(0.1, 0.2, -0.3); n];
        let mut data = Data::new(&model);
        let mut rows = nalgebra::DMatrix::zeros(2, n);
        let mut jac = nalgebra::DMatrix::zeros(3, n);
        let mut sim = Simulator::new(&model, SimOptions::default());
        let mut sim_euler_crba = Simulator::new(
            &model,
            SimOptions {
                integrator: Integrator::SemiImplicitEuler,
                solver: Solver::Crba,
                ..SimOptions::default()
            },
        );
        let mut sim_rk4_crba =
            Simulator::new(&model, SimOptions { solver: Solver::Crba, ..SimOptions::default() });
        let mut h_copy = nalgebra::DMatrix::zeros(n, n);
        let mut derivs = RneaDerivatives::new(&model);
        let mut aba_derivs = AbaDerivatives::new(&model);
        let mut b = vec![0.0; n];
        let mut qs = q.clone();
        let mut qds = qd.clone();
        let frame = model.frames().len().checked_sub(1);
        let (allocs, ()) = count(|| {
            forward_kinematics(&model, &mut data, &q).unwrap();
            forward_kinematics_vel(&model, &mut data, &q, &qd).unwrap();
            forward_kinematics_acc(&model, &mut data, &q, &qd, &tau).unwrap();
            body_point_jacobian(&model, &data, n, [0.1, 0.2], &mut jac);
            let _ = body_point_velocity(&data, n, [0.1, 0.2]);
            let _ = body_point_world(&data, n, [0.1, 0.2]);
            if let Some(f) = frame {
                let _ = frame_pose(&model, &data, f);
                let _ = frame_velocity(&model, &data, f);
                let _ = frame_jacobian(&model, &mut data, f);
            }
            center_of_mass(&model, &mut data, &q).unwrap();
            center_of_mass_velocity(&model, &mut data, &q, &qd).unwrap();
            let h = momentum(&model, &mut data, &q, &qd).unwrap();
            let _ = angular_momentum_about(&h, [1.0, 0.0]);
            kinetic_energy(&model, &mut data, &q, &qd).unwrap();
            potential_energy(&model, &mut data, &q).unwrap();
            total_energy(&model, &mut data, &q, &qd).unwrap();
            system_inertia_world(&model, &mut data, &q).unwrap();
            rnea(&model, &mut data, &q, &qd, &tau, ExternalForces::World(&fext)).unwrap();
            rnea(&model, &mut data, &q, &qd, &tau, ExternalForces::Body(&fext)).unwrap();
            bias_forces(&model, &mut data, &q, &qd, ExternalForces::None).unwrap();
            bias_forces(&model, &mut data, &q, &qd, ExternalForces::World(&fext)).unwrap();
            rnea(&model, &mut data, &q, &qd, &tau, ExternalForces::None).unwrap();
            gravity_torques(&model, &mut data, &q).unwrap();
            rnea_derivatives(&model, &mut data, &mut derivs, &q, &qd, &tau, ExternalForces::World(&fext))
                .unwrap();
            rnea_derivatives(&model, &mut data, &mut derivs, &q, &qd, &tau, ExternalForces::None).unwrap();
            aba_derivatives(&model, &mut data, &mut aba_derivs, &q, &qd, &tau, ExternalForces::World(&fext))
                .unwrap();
            crba(&model, &mut data, &q).unwrap();
            crba_rows(&model, &mut data, &q, &[0, 1], &mut rows).unwrap();
            let poses = forward_kinematics(&model, &mut data, &q).unwrap();
            crba_rows_at_poses(&model, &mut data, poses, &[0, 1], &mut rows).unwrap();
            rnea_at_poses(&model, &mut data, poses, &qd, &tau, ExternalForces::None).unwrap();
            aba(&model, &mut data, &q, &qd, &tau, ExternalForces::World(&fext)).unwrap();
            aba(&model, &mut data, &q, &qd, &tau, ExternalForces::Body(&fext)).unwrap();
            aba(&model, &mut data, &q, &qd, &tau, ExternalForces::None).unwrap();
            forward_dynamics_crba(&model, &mut data, &q, &qd, &tau, ExternalForces::None).unwrap();
            forward_dynamics_crba(&model, &mut data, &q, &qd, &tau, ExternalForces::Body(&fext)).unwrap();
            crba(&model, &mut data, &q).unwrap();
            h_copy.copy_from(data.h());
            ltdl_factor(&model, &mut h_copy).unwrap();
            b.copy_from_slice(&tau);
            ltdl_solve(&model, &h_copy, &mut b).unwrap();
            let mut ctrl = |_t: f64, _q: &[f64], qd: &[f64], u: &mut [f64]| {
                for k in 0..u.len() {
                    u[k] = -0.1 * qd[k];
                }
            };
            for k in 0..10 {
                let t = k as f64 * 1e-3;
                sim.step(&model, t, &mut qs, &mut qds, &mut ctrl, ExternalForces::World(&fext)).unwrap();
                sim.step(&model, t, &mut qs, &mut qds, &mut ctrl, ExternalForces::None).unwrap();
                sim_euler_crba
                    .step(&model, t, &mut qs, &mut qds, &mut ctrl, ExternalForces::World(&fext))
                    .unwrap();
                sim_rk4_crba.step(&model, t, &mut qs, &mut qds, &mut ctrl, ExternalForces::None).unwrap();
            }
        });
        assert_eq!(allocs, 0, "{} bodies: {allocs} allocations", model.nb());
    }
}

/// A chain and a branched tree with stops and velocity limits, driven into them: every step
/// with a contact (impacts, resting contacts, velocity caps, several joints at once) allocates
/// nothing, nor does `LimitStops::apply` on its own.
#[test]
fn limits_do_not_allocate_with_contacts() {
    for mut model in [models::triple_pendulum(), models::sagittal_biped()] {
        let n = model.nv();
        let first = if model.nv() > 3 { 3 } else { 0 }; // not the floating base
        for b in first + 1..=n {
            model = common::with_limits(&model, b, |l| l.lower = -0.3);
            model = common::with_limits(&model, b, |l| l.upper = 0.3);
            model = common::with_limits(&model, b, |l| l.velocity = 2.0);
        }
        let mut ctrl = |t: f64, q: &[f64], qd: &[f64], u: &mut [f64]| {
            for k in first..u.len() {
                let r = if k % 2 == 0 { 1.0 } else { -1.0 } * (3.0 * t).sin();
                u[k] = 30.0 * (r - q[k]) - 0.5 * qd[k];
            }
        };
        let mut sims: Vec<Simulator> =
            [(Integrator::Rk4, Solver::Aba), (Integrator::SemiImplicitEuler, Solver::Crba)]
                .into_iter()
                .map(|(integrator, solver)| {
                    Simulator::new(&model, SimOptions { integrator, solver, ..SimOptions::default() })
                })
                .collect();
        let mut states: Vec<(Vec<f64>, Vec<f64>)> =
            sims.iter().map(|_| (vec![0.0; n], vec![0.0; n])).collect();
        let mut data = Data::new(&model);
        let mut stops = LimitStops::new(&model);
        let (mut q1, mut qd1) = (vec![0.0; n], vec![0.0; n]);
        let mut events = 0;
        let mut multiple = 0;
        let (allocs, ()) = count(|| {
            for k in 0..600 {
                let t = k as f64 * 1e-3;
                for (sim, (q, qd)) in sims.iter_mut().zip(states.iter_mut()) {
                    sim.step(&model, t, q, qd, &mut ctrl, ExternalForces::None).unwrap();
                    events += sim.events().len();
                    multiple += (sim.events().len() > 1) as usize;
                }
            }
            // the stops on their own, every joint at a stop and moving outward
            for j in first..n {
                q1[j] = if j % 2 == 0 { 0.3 } else { -0.3 };
                qd1[j] = if j % 2 == 0 { 1.0 } else { -1.0 };
            }
            events += stops.apply(&model, &mut data, 0.0, &mut q1, &mut qd1).unwrap().len();
        });
        assert!(
            events > 100 && multiple > 10,
            "{} bodies: {events} events, {multiple} steps with several",
            model.nb()
        );
        assert_eq!(allocs, 0, "{} bodies: {allocs} allocations", model.nb());
    }
}
