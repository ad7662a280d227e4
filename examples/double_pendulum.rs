//! A double pendulum composed in code: prints H and C at a state, then simulates a passive
//! swing with RK4 and prints the joint angles and the energy every 0.25 s.
//!
//! Run: `cargo run --release --example double_pendulum`

use planar::prelude::*;

fn main() -> Result<(), planar::multibody::Error> {
    // two 1 m links hanging from the origin along -y at q = 0, uniform rods of 1 kg
    let mut b = ModelBuilder::new();
    b.add_body(
        "upper",
        "world",
        JointSpec::revolute("shoulder"),
        Inertia::rod(1.0, [0.0, 0.0], [0.0, -1.0]),
    )?;
    b.add_body(
        "lower",
        "upper",
        JointSpec::revolute("elbow").at(0.0, -1.0),
        Inertia::rod(1.0, [0.0, 0.0], [0.0, -1.0]),
    )?;
    b.add_frame("hand", "lower", Transform::translation([0.0, -1.0]))?;
    let model = b.build()?;
    let mut data = Data::new(&model);

    let q = [0.6, -0.3];
    let qd = [0.0, 0.8];
    let h = crba(&model, &mut data, &q)?.clone();
    let c = bias_forces(&model, &mut data, &q, &qd, ExternalForces::None)?.clone();
    println!("q = {q:?}, qd = {qd:?}");
    println!("H = [[{:.6}, {:.6}], [{:.6}, {:.6}]]", h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]);
    println!("C = [{:.6}, {:.6}]", c[0], c[1]);

    let opts = SimOptions { dt: 1e-3, ..Default::default() };
    let trace = simulate(&model, &q, &qd, 3000, opts)?;
    let e0 = total_energy(&model, &mut data, &q, &qd)?;
    println!("{:>6} {:>10} {:>10} {:>14}", "t", "shoulder", "elbow", "energy - E0");
    for k in (0..trace.len()).step_by(250) {
        let e = total_energy(&model, &mut data, trace.q_at(k), trace.qd_at(k))?;
        println!("{:6.2} {:10.5} {:10.5} {:14.3e}", trace.t[k], trace.q_at(k)[0], trace.q_at(k)[1], e - e0);
    }
    Ok(())
}
