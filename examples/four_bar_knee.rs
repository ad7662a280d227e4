//! A leg with a crossed four-bar knee balances on a pin at its ankle while following commands
//! (the paper's section 4: "it may contain kinematic loops").
//!
//! The loop projection `qd = G_loop zd` (independent coordinates: ankle, knee, hip) composes
//! with the balance mapping G: y2 is the actuated coordinate with the larger velocity gain, y3 the
//! other. The commands: y3 ramps by 0.3 rad over 2 s, then y2 steps by 0.05 rad at 3 s.
//! Simulated for 6 s (RK4, 1 kHz, Baumgarte stabilisation and projection).
//!
//! Run: `cargo run --release --example four_bar_knee`.

use planar::balance::robots::four_bar_knee;
use planar::balance::{
    BalanceSystem, Controller, Mapping, Poles, Reference, Settings, Workspace, plant_gains,
};
use planar::multibody::loops::{Independent, LoopData, LoopSimOptions, LoopSimulator};
use planar::multibody::{Data, center_of_mass};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = four_bar_knee()?;
    let mut q = vec![0.0; model.nv()];
    let mut qd = vec![0.0; model.nv()];
    // which coordinate balances best: the larger |Gv|
    let probe = BalanceSystem::with_loops(&model, "ankle", Mapping::identity(2)?, &["knee", "hip"])?;
    let mut ws = Workspace::new(&probe);
    let gv = plant_gains(&probe, &mut ws, &q, &qd)?.gv_joints.clone();
    let k = if gv[0].abs() >= gv[1].abs() { 0 } else { 1 };
    let names = ["knee", "hip"];
    println!("velocity gains: knee {:.4} m, hip {:.4} m -> y2 = {}", gv[0], gv[1], names[k]);
    let sys = BalanceSystem::with_loops(&model, "ankle", Mapping::single_joint(2, k)?, &names)?;
    let tc = ws.gains().tc.real().ok_or("the leg is not upright")?;
    println!("Tc = {tc:.4} s, Y1 = {:.3}, suggested p {:.2}..{:.2} rad/s", ws.gains().y1, 1.2 / tc, 1.5 / tc);
    // p in the middle of the paper's suggested range
    let p = 1.35 / tc;
    let mut ctrl = Controller::new(sys, Settings { poles: Poles::Repeated(p), ..Default::default() })?;
    let mut r = Reference::zero(2);
    let command = |t: f64, r: &mut Reference| {
        let (y3, y3d) = if t < 2.0 { (0.15 * t, 0.15) } else { (0.3, 0.0) };
        r.y3[0] = [y3, y3d, 0.0];
        r.y2 = [if t >= 3.0 { 0.05 } else { 0.0 }, 0.0, 0.0, 0.0];
    };
    let ld = LoopData::with_independent(&model, Independent::named(&model, &["ankle", "knee", "hip"])?)?;
    let opts = LoopSimOptions::default();
    let mut sim = LoopSimulator::with_data(&model, ld, opts);
    let steps = 6000;
    let mut failure = None;
    let (mut max_residual, mut max_tau, mut min_fy) = (0.0f64, 0.0f64, f64::INFINITY);
    for s in 0..steps {
        let t = s as f64 * opts.dt;
        let mut control = |t: f64, q: &[f64], qd: &[f64], tau: &mut [f64], _: &mut [f64]| {
            command(t, &mut r);
            if let Err(e) = ctrl.control(t, q, qd, &r, tau) {
                failure.get_or_insert(format!("t = {t:.3}: {e}"));
                tau.fill(0.0);
            }
        };
        sim.step(&model, t, &mut q, &mut qd, &mut control)?;
        if let Some(f) = failure {
            return Err(f.into());
        }
        max_residual = max_residual.max(sim.ld.residual.amax());
        let out = ctrl.output();
        max_tau = max_tau.max(out.tau.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        min_fy = min_fy.min(out.ground.fy);
        if s % 1000 == 0 {
            let y = &ctrl.plant_gains().y;
            println!("t = {t:.1} s: y2 = {:+.4}, y3 = {:+.4}, Lddd = {:+.3}", y[0], y[1], out.l_ddd);
        }
    }
    if let Some(f) = failure {
        return Err(f.into());
    }
    let mut y = vec![0.0; 2];
    ctrl.system().y_from_q(&q, &mut y)?;
    let c = center_of_mass(&model, &mut Data::new(&model), &q)?;
    println!(
        "after 6 s: y2 = {:.5} (command 0.05), y3 = {:.5} (command 0.3), c_x = {:.2e} m",
        y[0], y[1], c[0]
    );
    println!(
        "largest loop residual {max_residual:.1e} m, largest torque {max_tau:.2} N m, smallest vertical reaction {min_fy:.1} N"
    );
    Ok(())
}
