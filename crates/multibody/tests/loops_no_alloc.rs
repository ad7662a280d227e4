//! A counting global allocator proves that the loop algorithms allocate nothing after
//! `LoopData::new` (and the first partition), the looped simulator's limit stops included.

mod common;

use planar_multibody::loops::mechanisms::{
    FourBar, five_bar, four_bar, four_bar_closed_form, four_bar_ladder, four_bar_ladder_configuration,
};
use planar_multibody::loops::{
    Actuation, AssemblyOptions, LoopData, LoopDerivatives, LoopSimOptions, LoopSimulator, assemble,
    assemble_velocities, constraint_residual, evaluate_constraints, forward_dynamics,
    forward_dynamics_derivatives, forward_dynamics_kkt, inverse_dynamics, projection,
};
use planar_multibody::loops::{project_positions, project_velocities};
use planar_testkit::allocations as count;

#[global_allocator]
static GLOBAL: planar_testkit::Counting = planar_testkit::Counting;

#[test]
fn loop_algorithms_do_not_allocate() {
    let (seen, v) = count(|| vec![1.0f64; 16]);
    assert!(seen >= 1 && v.len() == 16);
    let p = FourBar::default();
    let cases = vec![
        (four_bar_ladder(4, &p).unwrap(), four_bar_ladder_configuration(4, &p, 0.6, true).unwrap()),
        (five_bar(0.4, 0.3, 0.4).unwrap(), vec![1.9, -1.2, 1.2, 1.2]),
    ];
    for (model, q0) in cases {
        let n = model.nv();
        let mut ld = LoopData::new(&model);
        let mut q = q0.clone();
        assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
        let mut qd: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
        assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
        let tau = vec![0.1; n];
        let mut act = Actuation::new(&model, &[model.joint_names_in_order()[0].as_str()], &[]).unwrap();
        let ydd = vec![0.3; ld.dof()];
        let mut sim = LoopSimulator::new(&model, LoopSimOptions::default());
        let mut derivs = LoopDerivatives::new(&model);
        let mut control = |_: f64, _: &[f64], _: &[f64], tau: &mut [f64], _: &mut [f64]| tau[0] = 0.2;
        // warm up: the first calls choose the partition
        forward_dynamics(&model, &mut ld, &q, &qd, &tau, &[]).unwrap();
        let (mut qs, mut qds) = (q.clone(), qd.clone());
        sim.step(&model, 0.0, &mut qs, &mut qds, &mut control).unwrap();
        let mut q_pert = q.clone();
        q_pert[n - 1] += 1e-3;
        let mut q_p2 = q.clone();
        q_p2[0] += 1e-3;
        let (allocs, ()) = count(|| {
            constraint_residual(&model, &mut ld, &q).unwrap();
            evaluate_constraints(&model, &mut ld, &q, &qd).unwrap();
            projection(&model, &mut ld, &q, &qd).unwrap();
            forward_dynamics(&model, &mut ld, &q, &qd, &tau, &[]).unwrap();
            forward_dynamics_kkt(&model, &mut ld, &q, &qd, &tau, &[]).unwrap();
            inverse_dynamics(&model, &mut ld, &mut act, &q, &qd, &ydd).unwrap();
            assemble(&model, &mut ld, &mut q_pert, &AssemblyOptions::default()).unwrap();
            assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
            project_positions(&model, &mut ld, &mut q_p2, &AssemblyOptions::default()).unwrap();
            project_velocities(&model, &mut ld, &q, &mut qd).unwrap();
            forward_dynamics_derivatives(&model, &mut ld, &mut derivs, &q, &qd, &tau).unwrap();
            for k in 0..10 {
                sim.step(&model, k as f64 * 1e-3, &mut qs, &mut qds, &mut control).unwrap();
            }
        });
        assert_eq!(allocs, 0, "{} allocations for a model with {n} joints", allocs);
    }
}

/// The four-bar turning against a stop on its rocker (and a velocity limit on its crank), with
/// the crank motor pushing it back there: impacts, resting contacts and position corrections
/// of the looped simulator allocate nothing, nor does `LimitStops::apply_looped` on its own.
#[test]
fn looped_limits_do_not_allocate_with_contacts() {
    use planar_multibody::{LimitStops, loops::Independent};
    let p = FourBar::default();
    let mut model = four_bar(&p).unwrap();
    let q0 = four_bar_closed_form(&p, 2.0, true).unwrap().to_vec();
    let rocker = model.joint_index("rocker").unwrap();
    model = common::with_limits(&model, rocker + 1, |l| l.upper = q0[rocker] + 0.1);
    model = common::with_limits(&model, 1, |l| l.velocity = 4.0);
    let mut ld = LoopData::with_independent(&model, Independent::Joints(vec![0])).unwrap();
    let mut qd0 = vec![3.0, 0.0, 0.0];
    assemble_velocities(&model, &mut ld, &q0, &mut qd0).unwrap();
    let mut sim = LoopSimulator::new(&model, LoopSimOptions::default());
    let mut control = |_: f64, _: &[f64], _: &[f64], tau: &mut [f64], _: &mut [f64]| tau[0] = 20.0;
    let (mut q, mut qd) = (q0.clone(), qd0.clone());
    // warm up: the first step chooses the partition
    sim.step(&model, 0.0, &mut q, &mut qd, &mut control).unwrap();
    let mut stops = LimitStops::new(&model);
    let (mut q1, mut qd1) = (q0.clone(), qd0.clone());
    q1[rocker] += 0.2;
    let mut warm = LoopData::new(&model);
    stops.apply_looped(&model, &mut warm, 0.0, &mut q0.clone(), &mut qd0.clone()).unwrap();
    let mut events = 0;
    let (allocs, ()) = count(|| {
        for k in 1..800 {
            sim.step(&model, k as f64 * 1e-3, &mut q, &mut qd, &mut control).unwrap();
            events += sim.events().len();
        }
        events += stops.apply_looped(&model, &mut ld, 0.0, &mut q1, &mut qd1).unwrap().len();
    });
    assert!(events > 100, "{events} events");
    assert_eq!(allocs, 0, "{allocs} allocations");
}
