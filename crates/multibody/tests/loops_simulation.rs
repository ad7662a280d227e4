//! Simulating looped mechanisms: energy conservation of a passive four-bar over 10 s, the
//! loop-closure residual over 10^5 steps, and what happens without projection.

mod common;

use planar_multibody::loops::mechanisms::{FourBar, five_bar, four_bar, four_bar_closed_form, slider_crank};
use planar_multibody::loops::{
    AssemblyOptions, LoopData, LoopSimOptions, LoopSimulator, assemble, assemble_velocities,
};
use planar_multibody::*;

fn energy(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) -> f64 {
    total_energy(model, data, q, qd).unwrap()
}

fn passive(_: f64, _: &[f64], _: &[f64], _: &mut [f64], _: &mut [f64]) {}

#[test]
fn passive_four_bar_conserves_energy_over_10_s() {
    let p = FourBar::default();
    let model = four_bar(&p).unwrap();
    let mut q = four_bar_closed_form(&p, 0.5, true).unwrap().to_vec();
    let mut qd = vec![3.0, 0.0, 0.0];
    let mut ld = LoopData::new(&model);
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    let mut data = Data::new(&model);
    let e0 = energy(&model, &mut data, &q, &qd);
    let mut sim = LoopSimulator::new(&model, LoopSimOptions::default());
    let mut worst_e: f64 = 0.0;
    let mut worst_r: f64 = 0.0;
    let dt = sim.options.dt;
    let mut travelled = 0.0;
    for k in 0..10_000 {
        let before = q[0];
        sim.step(&model, k as f64 * dt, &mut q, &mut qd, &mut passive).unwrap();
        travelled += (q[0] - before).abs();
        worst_r = worst_r.max(sim.residual());
        worst_e = worst_e.max((energy(&model, &mut data, &q, &qd) - e0).abs() / e0.abs());
    }
    eprintln!("four-bar 10 s: max |E - E0| / |E0| = {worst_e:e}, max residual = {worst_r:e}, E0 = {e0}");
    assert!(travelled > 5.0, "the crank moved {travelled} rad");
    assert!(worst_e < 1e-7, "energy drift {worst_e:e}");
    assert!(worst_r < 1e-9);
}

#[test]
fn five_bar_residual_stays_below_1e_9_over_1e5_steps() {
    let model = five_bar(0.4, 0.3, 0.4).unwrap();
    let mut ld = LoopData::new(&model);
    let mut q = vec![1.9, -1.2, 1.2, 1.2];
    assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
    let mut qd = vec![2.0, 0.0, -1.0, 0.0];
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    let mut data = Data::new(&model);
    let e0 = energy(&model, &mut data, &q, &qd);
    // motors as light PD springs to a home pose plus damping, so that the robot stays away
    // from its singular configurations while swinging
    let mut control = |_: f64, q: &[f64], qd: &[f64], tau: &mut [f64], _: &mut [f64]| {
        tau[0] = -2.0 * (q[0] - 1.9) - 0.01 * qd[0];
        tau[2] = -2.0 * (q[2] - 1.2) - 0.01 * qd[2];
    };
    let mut sim = LoopSimulator::new(&model, LoopSimOptions::default());
    let mut worst: f64 = 0.0;
    for k in 0..100_000 {
        sim.step(&model, k as f64 * 1e-3, &mut q, &mut qd, &mut control).unwrap();
        worst = worst.max(sim.residual());
    }
    let e1 = energy(&model, &mut data, &q, &qd);
    eprintln!("five-bar 1e5 steps: max residual = {worst:e}; energy {e0} -> {e1}");
    assert!(worst < 1e-9, "{worst:e}");
}

#[test]
fn without_projection_baumgarte_bounds_the_drift() {
    let model = slider_crank(0.3, 1.0, 0.1).unwrap();
    let mut ld = LoopData::new(&model);
    let mut q = vec![0.6, -0.8, 1.2];
    assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
    let mut qd = vec![6.0, 0.0, 0.0];
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    let run = |opts: LoopSimOptions| {
        let (mut q, mut qd) = (q.clone(), qd.clone());
        let mut sim = LoopSimulator::new(&model, opts);
        let mut worst: f64 = 0.0;
        for k in 0..5_000 {
            sim.step(&model, k as f64 * opts.dt, &mut q, &mut qd, &mut passive).unwrap();
            worst = worst.max(sim.residual());
        }
        worst
    };
    let dt = 5e-3;
    let plain = run(LoopSimOptions { dt, baumgarte: None, project: false, ..Default::default() });
    let stab = run(LoopSimOptions { dt, project: false, ..Default::default() });
    let projected = run(LoopSimOptions { dt, ..Default::default() });
    eprintln!("slider-crank drift: plain {plain:e}, Baumgarte {stab:e}, projected {projected:e}");
    assert!(stab < plain, "Baumgarte {stab:e} vs plain {plain:e}");
    assert!(projected < 1e-12);
}

#[test]
fn simulate_looped_records_a_consistent_trace_and_saturates() {
    use planar_multibody::loops::simulate_looped;
    let p = FourBar::default();
    // the four-bar with the crank's torque limited to 0.5 N m
    let mut model = four_bar(&p).unwrap();
    let crank = model.joint_body("crank").unwrap();
    model = common::with_limits(&model, crank, |l| l.effort = 0.5);
    let q0 = four_bar_closed_form(&p, 0.5, true).unwrap();
    let control = |_: f64, _: &[f64], _: &[f64], tau: &mut [f64], _: &mut [f64]| tau[0] = 100.0;
    let opts = LoopSimOptions { record_every: 10, ..Default::default() };
    let trace = simulate_looped(&model, &q0, &[0.0; 3], 200, opts, control).unwrap();
    assert_eq!(trace.len(), 21);
    let mut ld = LoopData::new(&model);
    for k in 0..trace.len() - 1 {
        assert!(planar_multibody::loops::constraint_residual(&model, &mut ld, trace.q_at(k)).unwrap() < 1e-9);
        assert_eq!(trace.tau_at(k)[0], 0.5, "saturated at the effort limit");
    }
    // an inconsistent start is refused
    let bad = [q0[0], q0[1] + 0.1, q0[2]];
    assert!(matches!(
        simulate_looped(&model, &bad, &[0.0; 3], 10, opts, control),
        Err(Error::ConstraintViolated { what: "position", .. })
    ));
}

#[test]
fn ladder_of_four_bars_conserves_energy() {
    use planar_multibody::loops::mechanisms::{four_bar_ladder, four_bar_ladder_configuration};
    let p = FourBar::default();
    let model = four_bar_ladder(4, &p).unwrap();
    let mut ld = LoopData::new(&model);
    let mut q = four_bar_ladder_configuration(4, &p, 0.6, true).unwrap();
    assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
    let mut qd: Vec<f64> = (0..12).map(|i| if i % 3 == 0 { 1.0 } else { 0.0 }).collect();
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    let mut data = Data::new(&model);
    let e0 = energy(&model, &mut data, &q, &qd);
    let mut sim = LoopSimulator::new(&model, LoopSimOptions::default());
    let mut worst: f64 = 0.0;
    for k in 0..1000 {
        sim.step(&model, k as f64 * 1e-3, &mut q, &mut qd, &mut passive).unwrap();
        worst = worst.max(sim.residual());
    }
    let e1 = energy(&model, &mut data, &q, &qd);
    eprintln!("ladder of 4, 1 s: residual {worst:e}, energy {e0} -> {e1}");
    assert!(worst < 1e-9);
    assert!(((e1 - e0) / e0.abs()).abs() < 1e-7);
}
