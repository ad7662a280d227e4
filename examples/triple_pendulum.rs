//! The paper's triple pendulum (section 5): link lengths 0.2, 0.25, 0.35 m, point masses 0.7,
//! 0.5, 0.3 kg at the link ends, upright at q = 0. Prints its mass properties and the inertia
//! matrix upright, and lets it fall passively from a small tilt for one second.
//!
//! Run: `cargo run --release --example triple_pendulum`

use planar::prelude::*;

fn main() -> Result<(), planar::multibody::Error> {
    let model = models::triple_pendulum();
    let mut data = Data::new(&model);
    let q0 = [0.0; 3];
    let com = center_of_mass(&model, &mut data, &q0)?;
    let h = crba(&model, &mut data, &q0)?.clone();
    println!(
        "joints {:?}, mass {:.3} kg, centre of mass {:?}",
        model.joint_names_in_order(),
        data.mass(),
        com
    );
    println!("H(0) =\n{h:.6}");
    // rotational inertia about the support and the toppling time constant of eq. 16
    let i_support = h[(0, 0)];
    let tc = (i_support / (data.mass() * 9.81 * com[1])).sqrt();
    println!("I about the support {i_support:.6} kg m^2; Tc = sqrt(I / (m g c_y)) = {tc:.4} s");

    let q = [0.05, 0.0, 0.0];
    let trace = simulate(&model, &q, &[0.0; 3], 1000, SimOptions::default())?;
    for k in (0..trace.len()).step_by(200) {
        println!("t = {:.1} s, q = {:?}", trace.t[k], trace.q_at(k));
    }
    Ok(())
}
