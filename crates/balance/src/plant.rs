//! The plant of a closed-loop experiment: the true dynamics of the robot, a kinematic tree or a
//! mechanism with kinematic loops, behind one small interface ([`Plant`]) that the experiment
//! runner ([`crate::experiment`]) calls at every integrator stage, at the end of every step and
//! at every recorded sample.
//!
//! **Tree** (RBDA table 7.1 and 5.1): `qdd = ABA(q, qd, tau)`; the support reaction is the
//! force across the support joint, one RNEA pass at those accelerations, or the forward
//! dynamics' own ([`Plant::accelerations_and_reaction`], `planar_multibody::aba_with_base_force`).
//!
//! **Loops** (RBDA chapter 8): the spanning tree with the loop-closure forces,
//!
//! ```text
//! H qdd + C = tau + K^T lambda,     K qdd = k,
//! ```
//!
//! projected onto the independent coordinates `y` (the support joint and the independent
//! actuated joints; `qd = G yd`, `qdd = G ydd + g`):
//! `(G^T H G) ydd = G^T (tau - C - H g)` ([`planar_multibody::loops::forward_dynamics`]), and
//! `lambda` from the dependent rows. RK4 keeps the state on the constraint manifold only to
//! its truncation error, so after every step the state is projected back (constraint
//! stabilisation by projection, as [`planar_multibody::loops::LoopSimulator`] does): Newton on
//! the dependent coordinates with the independent ones held, then `qd <- G qd_y`. The residual
//! `max |phi(q)|` then stays at the Newton tolerance (1e-13 m) over any run length.
//!
//! The support reaction of a looped mechanism is the RNEA force across the support joint with
//! the loop-closure forces applied to both bodies of each loop joint (`+f` on B, `-f` on A, at
//! the joint). With those forces the RNEA of the tree reproduces the applied torques at every
//! joint (dependent ones included), so every joint force of the tree is the true one. For the
//! support joint the closure forces cancel in the sum over its subtree (the support is in no
//! loop), so its reaction equals the total momentum balance `m c_ddot = f_support + m g`; the
//! tests check both.
//!
//! 1. [`Plant::new`]: a tree, or the loop buffers with the user's independent coordinates;
//! 2. [`Plant::assemble`]: the initial state onto the constraints (positions by Newton from the
//!    guess, holding the independent joints; velocities by `qd <- G qd_y`);
//! 3. per stage [`Plant::accelerations`]; per step [`Plant::correct`]; per sample
//!    [`Plant::reaction`].
//!
//! Cost per stage: O(n) for a tree (ABA); for loops O(m d) for K, O(n d) for H and
//! O(n^2 (n - m)) for `G^T H G`. Per step for loops one assembly (typically one or two Newton
//! iterations of O(m d + m^3)). Nothing is allocated after [`Plant::new`].

use planar_multibody::loops::{
    AssemblyOptions, Independent, LoopData, assemble, assemble_velocities, forward_dynamics,
};
use planar_multibody::{
    Data, Error, ExternalForces, Force, LimitEvent, LimitStops, Model, Real, aba, aba_with_base_force,
    error::Result, rnea,
};

/// Newton settings of the per-step projection (tight: the residual stays at round-off).
const STEP_ASSEMBLY: AssemblyOptions = AssemblyOptions { tol: 1e-13, max_iterations: 20 };

/// The dynamics of the simulated robot.
#[derive(Debug)]
#[non_exhaustive]
pub enum Plant {
    /// A kinematic tree: the articulated-body algorithm.
    Tree {
        /// ABA's buffers.
        data: Box<Data>,
    },
    /// A mechanism with loop joints or couplings: projected constrained dynamics.
    Loops {
        /// The loop buffers (independent coordinates: the support joint and the independent
        /// actuated joints). After [`Plant::accelerations`] they hold `G`, `lambda` and the
        /// loop joints' forces at that stage; after [`Plant::correct`] the residual.
        ld: Box<LoopData>,
        /// The closure forces as external forces per body (world axes, about the world
        /// origin), for the reaction's RNEA.
        f_ext: Vec<Force>,
        /// The largest residual `max |phi|` after a projection so far.
        max_residual: Real,
    },
}

impl Plant {
    /// The plant of `model`. `independent` lists the q indices of the independent actuated
    /// joints (used only when the model has loop joints or couplings); the support joint (q
    /// index 0) is added as the first independent coordinate.
    pub fn new(model: &Model, independent: &[usize]) -> Result<Self> {
        if model.constraint_rows() == 0 {
            return Ok(Plant::Tree { data: Box::new(Data::new(model)) });
        }
        let mut y = Vec::with_capacity(independent.len() + 1);
        y.push(0);
        y.extend_from_slice(independent);
        let ld = LoopData::with_independent(model, Independent::Joints(y))?;
        Ok(Plant::Loops { ld: Box::new(ld), f_ext: vec![Force::ZERO; model.nv()], max_residual: 0.0 })
    }

    /// Whether the plant has kinematic loops.
    pub fn has_loops(&self) -> bool {
        matches!(self, Plant::Loops { .. })
    }

    /// Puts an initial state onto the constraints (nothing for a tree): Newton on the dependent
    /// positions from the guess in `q` (which selects the assembly branch), holding the
    /// independent ones, then the dependent rates from the independent ones. Returns the number
    /// of Newton iterations.
    pub fn assemble(&mut self, model: &Model, q: &mut [Real], qd: &mut [Real]) -> Result<usize> {
        match self {
            Plant::Tree { .. } => Ok(0),
            Plant::Loops { ld, max_residual, .. } => {
                let it = assemble(model, ld, q, &AssemblyOptions::default())?;
                assemble_velocities(model, ld, q, qd)?;
                *max_residual = max_residual.max(ld.residual.amax());
                Ok(it)
            }
        }
    }

    /// The joint accelerations at `(q, qd)` under the joint torques `tau` (one per tree joint;
    /// zero at the dependent joints of a looped mechanism, which are passive).
    pub fn accelerations(&mut self, model: &Model, q: &[Real], qd: &[Real], tau: &[Real]) -> Result<&[Real]> {
        match self {
            Plant::Tree { data } => Ok(aba(model, data, q, qd, tau, ExternalForces::None)?.as_slice()),
            Plant::Loops { ld, .. } => Ok(forward_dynamics(model, ld, q, qd, tau, &[])?.as_slice()),
        }
    }

    /// [`Plant::accelerations`] with, for a tree, the support reaction at that state (the force
    /// across the support joint, world axes about the world origin) from the forward dynamics
    /// itself; `None` for a looped mechanism, whose reaction is [`Plant::reaction`]'s.
    pub fn accelerations_and_reaction(
        &mut self,
        model: &Model,
        q: &[Real],
        qd: &[Real],
        tau: &[Real],
    ) -> Result<(&[Real], Option<Force>)> {
        match self {
            Plant::Tree { data } => {
                let (qdd, f) = aba_with_base_force(model, data, q, qd, tau, ExternalForces::None)?;
                Ok((qdd.as_slice(), Some(f)))
            }
            Plant::Loops { ld, .. } => Ok((forward_dynamics(model, ld, q, qd, tau, &[])?.as_slice(), None)),
        }
    }

    /// A tree's forward-dynamics buffers (their poses are those of the last
    /// [`Plant::accelerations`]); `None` for a looped mechanism.
    pub fn tree_data(&self) -> Option<&Data> {
        match self {
            Plant::Tree { data } => Some(data),
            Plant::Loops { .. } => None,
        }
    }

    /// The end-of-step correction (nothing for a tree): `q` back onto `phi(q) = 0` holding the
    /// independent joints, `qd` onto `K qd = 0` holding the independent rates.
    pub fn correct(&mut self, model: &Model, q: &mut [Real], qd: &mut [Real]) -> Result<()> {
        let Plant::Loops { ld, max_residual, .. } = self else { return Ok(()) };
        match assemble(model, ld, q, &STEP_ASSEMBLY) {
            // at the round-off floor Newton may stall just above the tight tolerance; that
            // state is as good as it gets
            Err(Error::LoopNotClosed { residual, .. }) if residual < 1e3 * STEP_ASSEMBLY.tol => {}
            r => {
                r?;
            }
        }
        assemble_velocities(model, ld, q, qd)?;
        *max_residual = max_residual.max(ld.residual.amax());
        Ok(())
    }

    /// The joints' limit stops at the end of a step (after [`Plant::correct`]): the same
    /// inelastic stops and speed caps as the multibody simulators, on this plant's own buffers
    /// ([`LimitStops::apply`] for a tree, [`LimitStops::apply_looped`] for loops). Returns the
    /// limits that acted.
    pub fn stop_at_limits<'s>(
        &mut self,
        model: &Model,
        stops: &'s mut LimitStops,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
    ) -> Result<&'s [LimitEvent]> {
        match self {
            Plant::Tree { data } => stops.apply(model, data, t, q, qd),
            Plant::Loops { ld, max_residual, .. } => {
                let events = stops.apply_looped(model, ld, t, q, qd)?;
                *max_residual = max_residual.max(ld.residual.amax());
                Ok(events)
            }
        }
    }

    /// The force across the support joint (from the base to the robot), in world axes about the
    /// world origin, at `(q, qd)` with the accelerations `qdd`. Uses `data` for the RNEA (its
    /// poses are those of `q` afterwards). For a looped mechanism the closure forces are those
    /// of the last [`Plant::accelerations`] call, which must have been at the same state and
    /// torques.
    pub fn reaction(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &[Real],
        qd: &[Real],
        qdd: &[Real],
    ) -> Result<Force> {
        let f_ext = match self {
            Plant::Tree { .. } => ExternalForces::None,
            Plant::Loops { ld, f_ext, .. } => {
                closure_forces(model, ld, f_ext);
                ExternalForces::World(f_ext)
            }
        };
        rnea(model, data, q, qd, qdd, f_ext)?;
        Ok(data.x_world()[1].inv_apply_force(&data.f()[1]))
    }

    /// The residual `max |phi(q)|` after the last projection (0 for a tree).
    pub fn residual(&self) -> Real {
        match self {
            Plant::Tree { .. } => 0.0,
            Plant::Loops { ld, .. } => ld.residual.amax(),
        }
    }

    /// The largest residual after a projection over the run so far (0 for a tree).
    pub fn max_residual(&self) -> Real {
        match self {
            Plant::Tree { .. } => 0.0,
            Plant::Loops { max_residual, .. } => *max_residual,
        }
    }

    /// The loop buffers (None for a tree).
    pub fn loop_data(&self) -> Option<&LoopData> {
        match self {
            Plant::Tree { .. } => None,
            Plant::Loops { ld, .. } => Some(ld),
        }
    }
}

/// The loop joints' closure forces of the last dynamics call as external forces per body
/// (index `body - 1`), world axes about the world origin: `+f` on B, `-f` on A, both at the
/// joint's origin on B. A fixed-base side (body 0) receives nothing.
fn closure_forces(model: &Model, ld: &LoopData, f_ext: &mut [Force]) {
    f_ext.iter_mut().for_each(|f| *f = Force::ZERO);
    for (l, lj) in model.loop_joints().iter().enumerate() {
        let f = ld.loop_forces[l];
        let p = ld.frame_b_world[l].r;
        let about_origin = Force::new(f.n + p[0] * f.fy - p[1] * f.fx, f.fx, f.fy);
        if lj.body_b > 0 {
            f_ext[lj.body_b - 1] += about_origin;
        }
        if lj.body_a > 0 {
            f_ext[lj.body_a - 1] -= about_origin;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::four_bar_knee;
    use planar_multibody::center_of_mass;

    /// A consistent moving state of the four-bar knee and some torques.
    fn state(model: &Model, plant: &mut Plant) -> (Vec<Real>, Vec<Real>, Vec<Real>) {
        let mut q = vec![0.08, 0.3, 0.0, 0.0, -0.2];
        let mut qd = vec![0.4, -1.1, 0.0, 0.0, 0.7];
        plant.assemble(model, &mut q, &mut qd).unwrap();
        let tau = vec![0.0, 12.0, 0.0, 0.0, -25.0];
        (q, qd, tau)
    }

    #[test]
    fn loop_plant_stays_on_the_constraints_and_rnea_reproduces_the_torques() {
        let model = four_bar_knee().unwrap();
        let mut plant = Plant::new(&model, &[1, 4]).unwrap();
        assert!(plant.has_loops());
        let (q, qd, tau) = state(&model, &mut plant);
        assert!(plant.residual() < 1e-12, "assembled: {:e}", plant.residual());
        let qdd = plant.accelerations(&model, &q, &qd, &tau).unwrap().to_vec();
        // with the closure forces as external forces, the tree's inverse dynamics gives back the
        // applied torques at every joint (zero at the passive dependent ones)
        let mut data = Data::new(&model);
        plant.reaction(&model, &mut data, &q, &qd, &qdd).unwrap();
        let Plant::Loops { f_ext, .. } = &plant else { unreachable!() };
        let back = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::World(f_ext)).unwrap();
        for k in 0..5 {
            assert!((back[k] - tau[k]).abs() < 1e-9, "joint {k}: {} vs {}", back[k], tau[k]);
        }
    }

    #[test]
    fn loop_reaction_is_the_momentum_balance() {
        let model = four_bar_knee().unwrap();
        let mut plant = Plant::new(&model, &[1, 4]).unwrap();
        let (q, qd, tau) = state(&model, &mut plant);
        let qdd = plant.accelerations(&model, &q, &qd, &tau).unwrap().to_vec();
        let mut data = Data::new(&model);
        let f = plant.reaction(&model, &mut data, &q, &qd, &qdd).unwrap();
        // c_ddot by central differences along q(t) = q + t qd + t^2/2 qdd, whose second
        // derivative at t = 0 is the exact c_ddot; Richardson's extrapolation of the steps h and
        // h/2 removes the O(h^2) error
        let c_at = |t: Real| {
            let qt: Vec<Real> = (0..5).map(|k| q[k] + t * qd[k] + 0.5 * t * t * qdd[k]).collect();
            center_of_mass(&model, &mut Data::new(&model), &qt).unwrap()
        };
        let second = |h: Real, k: usize| (c_at(h)[k] - 2.0 * c_at(0.0)[k] + c_at(-h)[k]) / (h * h);
        let h = 1e-3;
        let m: Real = model.inertias().iter().map(|i| i.m).sum();
        let g = model.gravity();
        for k in 0..2 {
            let c_ddot = (4.0 * second(0.5 * h, k) - second(h, k)) / 3.0;
            let force = [f.fx, f.fy][k];
            assert!(
                (m * c_ddot - (force + m * g[k])).abs() < 1e-6,
                "axis {k}: m c_ddot {} vs f + m g {}",
                m * c_ddot,
                force + m * g[k]
            );
        }
        // the motion is vigorous: the reaction differs from the static weight
        assert!((f.fy + m * g[1]).abs() > 1.0, "dynamic part {}", f.fy + m * g[1]);
        // the closure forces cancel across the support joint (the support is in no loop)
        let f_tree = Plant::Tree { data: Box::new(Data::new(&model)) }
            .reaction(&model, &mut data, &q, &qd, &qdd)
            .unwrap();
        assert!((f_tree.fx - f.fx).abs() < 1e-9 && (f_tree.fy - f.fy).abs() < 1e-9);
    }

    #[test]
    fn correction_restores_the_constraints() {
        let model = four_bar_knee().unwrap();
        let mut plant = Plant::new(&model, &[1, 4]).unwrap();
        let (mut q, mut qd, _) = state(&model, &mut plant);
        let held = (q[0], q[1], q[4], qd[0], qd[1], qd[4]);
        q[2] += 1e-3;
        qd[3] -= 1e-2;
        plant.correct(&model, &mut q, &mut qd).unwrap();
        assert!(plant.residual() < 1e-12, "{:e}", plant.residual());
        assert_eq!(held, (q[0], q[1], q[4], qd[0], qd[1], qd[4]), "independent coordinates held");
        let ld = plant.loop_data().unwrap();
        let kqd = &ld.k_mat * nalgebra::DVector::from_column_slice(&qd);
        assert!(kqd.amax() < 1e-12, "K qd = {kqd}");
    }

    #[test]
    fn tree_plant_is_aba() {
        let model = planar_multibody::models::triple_pendulum();
        let mut plant = Plant::new(&model, &[]).unwrap();
        assert!(!plant.has_loops());
        let (q, qd, tau) = (vec![0.1, -0.2, 0.3], vec![0.5, 0.1, -0.4], vec![0.0, 1.0, -2.0]);
        let qdd = plant.accelerations(&model, &q, &qd, &tau).unwrap().to_vec();
        let mut data = Data::new(&model);
        let back = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::None).unwrap();
        for k in 0..3 {
            assert!((back[k] - tau[k]).abs() < 1e-10);
        }
        let (qdd2, f) = plant.accelerations_and_reaction(&model, &q, &qd, &tau).unwrap();
        assert_eq!(qdd2, &qdd[..]);
        let r = data.x_world()[1].inv_apply_force(&data.f()[1]);
        let f = f.unwrap();
        assert!((f.n - r.n).abs() + (f.fx - r.fx).abs() + (f.fy - r.fy).abs() < 1e-12);
        let (mut q2, mut qd2) = (q.clone(), qd.clone());
        plant.correct(&model, &mut q2, &mut qd2).unwrap();
        assert_eq!((q2, qd2), (q, qd));
        assert_eq!(plant.max_residual(), 0.0);
    }
}
