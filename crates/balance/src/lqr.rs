//! A linear-quadratic regulator as a balance baseline beside the paper's controller:
//! linearisation of the plant about a balanced pose, the gain from the Riccati equation, and the
//! tracking law.
//!
//! **Plant.** The simulated robot is the user's model (the passive support joint first, then the
//! actuated joints; the paper's fictitious joint 0 is no degree of freedom of it), so the state
//! is `x = (q, qd)` (2n) and the input the actuated torques `u = tau_a` (n_a):
//!
//! ```text
//! d/dt [dq]   [ 0        I        ] [dq ]   [ 0                  ]
//!      [dqd] = [ dqdd/dq  dqdd/dqd ] [dqd] + [ dqdd/dtau S_a^T    ] du,
//! ```
//!
//! with the forward dynamics' derivatives of [`planar_multibody::aba_derivatives`] at
//! `(q*, 0, tau*)` and `S_a^T` the columns of the actuated joints ([`linearize`]).
//!
//! **Gain.** `K = R^-1 B^T P` from the stabilising solution of the CARE ([`crate::riccati`]),
//! with diagonal weights ([`LqrWeights`]): per joint on the positions and the velocities, per
//! actuated joint on the torques. It is computed once, at the balanced start pose (the start's
//! actuated joints, the support angle that puts the centre of mass over the support, at rest,
//! under the gravity torques); [`LqrLaw::new`].
//!
//! **Tracking** ([`LqrLaw::torques`]). The commands `y2c, y3c` give the reference joints
//! `q_a,ref = G y_c`, `qd_a,ref = G yd_c` (in the coordinates of the G of the moment, so a G
//! switch changes the reference map only); the support's reference is the angle that balances
//! that pose, `q_0,ref = q_0 + s atan2(d_x, d_y)` (`d`: centre of mass minus support point at
//! `q`, `s` the support joint's sense), with the rate that keeps the centre of
//! mass over the support, `qd_0,ref = s c_x dot / |d|` (`c_x dot` at `qd_0 = 0`). The torques
//! are the gravity torques of the reference pose plus the feedback:
//!
//! ```text
//! tau_a = g_a(q_ref) - K (x - x_ref).
//! ```
//!
//! Cost per step: one centre-of-mass pass, one momentum pass and one RNEA (O(n)) for the
//! reference, O(n n_a) for `K x`; nothing is allocated after [`LqrLaw::new`].

use crate::error::{Error, Result};
use crate::mapping::Mapping;
use crate::riccati::care;
use crate::system::BalanceSystem;
use nalgebra::DMatrix;
use planar_multibody::{
    AbaDerivatives, Data, ExternalForces, Model, Real, aba_derivatives, center_of_mass,
    center_of_mass_velocity, rnea,
};

/// The diagonal LQR weights. Each vector has one entry (the same weight for every joint) or one
/// per joint (`q_position`, `q_velocity`: n, support first) or per actuated joint (`r`: n_a).
#[derive(Clone, Debug, PartialEq)]
pub struct LqrWeights {
    /// Weights on the joint position errors (rad^-2; default `[100]`).
    pub q_position: Vec<Real>,
    /// Weights on the joint velocity errors (default `[1]`).
    pub q_velocity: Vec<Real>,
    /// Weights on the actuated torques (default `[1]`).
    pub r: Vec<Real>,
    /// Re-linearise (and solve the Riccati equation again) at the balanced pose of the measured
    /// actuated joints whenever one of them has moved more than this (rad or m) from the pose of
    /// the current gain (gain scheduling); None (the default) keeps the gain of the start.
    pub relinearize: Option<Real>,
}

impl Default for LqrWeights {
    fn default() -> Self {
        LqrWeights { q_position: vec![100.0], q_velocity: vec![1.0], r: vec![1.0], relinearize: None }
    }
}

impl LqrWeights {
    /// The diagonal matrices `Q` (2n x 2n) and `R` (n_a x n_a); errors on a wrong length or a
    /// weight that is negative (`Q`), not positive (`R`) or not finite.
    pub fn matrices(&self, n: usize, na: usize) -> Result<(DMatrix<Real>, DMatrix<Real>)> {
        let expand = |what: &'static str, w: &[Real], len: usize, strict: bool| -> Result<Vec<Real>> {
            if !(w.len() == 1 || w.len() == len) {
                return Err(Error::ExperimentSetting {
                    what,
                    reason: format!("expected 1 or {len} weights, got {}", w.len()),
                });
            }
            if let Some(x) = w.iter().find(|x| !(x.is_finite() && (**x > 0.0 || (!strict && **x == 0.0)))) {
                let need = if strict { "positive" } else { "non-negative" };
                return Err(Error::ExperimentSetting {
                    what,
                    reason: format!("weights must be {need} and finite, got {x}"),
                });
            }
            Ok(if w.len() == 1 { vec![w[0]; len] } else { w.to_vec() })
        };
        let qp = expand("lqr.q_position", &self.q_position, n, false)?;
        let qv = expand("lqr.q_velocity", &self.q_velocity, n, false)?;
        let r = expand("lqr.r", &self.r, na, true)?;
        if let Some(d) = self.relinearize
            && !(d.is_finite() && d > 0.0)
        {
            return Err(Error::ExperimentSetting {
                what: "lqr.relinearize",
                reason: format!("must be a positive distance, got {d}"),
            });
        }
        let mut q = DMatrix::zeros(2 * n, 2 * n);
        for k in 0..n {
            q[(k, k)] = qp[k];
            q[(n + k, n + k)] = qv[k];
        }
        Ok((q, DMatrix::from_diagonal(&nalgebra::DVector::from_vec(r))))
    }
}

/// The state-space matrices `A` (2n x 2n) and `B` (2n x n_a) of the plant `model` at `(q, qd)`
/// under the joint torques `tau`, the input being the torques of the joints `actuated` (q
/// indices). Allocates (it runs once per linearisation).
pub fn linearize(
    model: &Model,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    actuated: &[usize],
) -> Result<(DMatrix<Real>, DMatrix<Real>)> {
    let n = model.nv();
    if let Some(&k) = actuated.iter().find(|&&k| k >= n) {
        return Err(planar_multibody::Error::SizeMismatch {
            what: "actuated joint index",
            expected: n,
            got: k,
        }
        .into());
    }
    let mut data = Data::new(model);
    let mut der = AbaDerivatives::new(model);
    aba_derivatives(model, &mut data, &mut der, q, qd, tau, ExternalForces::None)?;
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    let mut b = DMatrix::zeros(2 * n, actuated.len());
    a.view_mut((0, n), (n, n)).fill_with_identity();
    a.view_mut((n, 0), (n, n)).copy_from(&der.dqdd_dq());
    a.view_mut((n, n), (n, n)).copy_from(&der.dqdd_dqd());
    for (c, &k) in actuated.iter().enumerate() {
        b.view_mut((n, c), (n, 1)).copy_from(&der.dqdd_dtau().column(k));
    }
    Ok((a, b))
}

/// The LQR tracking law of a balance system (module documentation): the gain, and the buffers of
/// a step.
#[derive(Clone, Debug)]
pub struct LqrLaw {
    /// The gain `K` (n_a x 2n).
    k: DMatrix<Real>,
    /// The balanced pose the gain was computed at.
    q_eq: Vec<Real>,
    /// The largest real part of the closed loop's eigenvalues at that pose.
    max_closed_loop_real: Real,
    /// The weights as matrices, and the re-linearisation distance.
    q_w: DMatrix<Real>,
    r_w: DMatrix<Real>,
    relinearize: Option<Real>,
    /// How many times the gain was computed again while running.
    relinearizations: usize,
    data: Data,
    q_ref: Vec<Real>,
    qd_ref: Vec<Real>,
    zeros: Vec<Real>,
    qa: Vec<Real>,
    err: Vec<Real>,
}

impl LqrLaw {
    /// The gain of `system`'s robot at the balanced pose of `q_start` (its actuated joints, the
    /// support angle that balances them, at rest). A mechanism with kinematic loops is not
    /// supported (its state is not the tree's `(q, qd)`).
    pub fn new(system: &BalanceSystem, weights: &LqrWeights, q_start: &[Real]) -> Result<Self> {
        let model = system.model();
        let n = model.nv();
        if system.has_loops() {
            return Err(Error::ExperimentSetting {
                what: "controller.kind",
                reason: "the LQR controller supports kinematic trees only (this mechanism has loop joints)"
                    .into(),
            });
        }
        planar_multibody::check::vector("q_start", q_start, n)?;
        let act = system.actuated_indices();
        let (q_w, r_w) = weights.matrices(n, act.len())?;
        let mut data = Data::new(model);
        let mut q_eq = q_start.to_vec();
        q_eq[0] = balanced_support_angle(system, &mut data, &q_eq)?;
        let (k, max_closed_loop_real) = gain_at(system, &mut data, &q_eq, &q_w, &r_w)?;
        let na = act.len();
        Ok(LqrLaw {
            k,
            q_eq,
            max_closed_loop_real,
            q_w,
            r_w,
            relinearize: weights.relinearize,
            relinearizations: 0,
            data,
            q_ref: vec![0.0; n],
            qd_ref: vec![0.0; n],
            zeros: vec![0.0; n],
            qa: vec![0.0; na],
            err: vec![0.0; 2 * n],
        })
    }

    /// The gain `K` (n_a x 2n; columns: the joint positions, then the velocities).
    pub fn gain(&self) -> &DMatrix<Real> {
        &self.k
    }

    /// The balanced pose the gain was computed at.
    pub fn pose(&self) -> &[Real] {
        &self.q_eq
    }

    /// The largest real part among the closed loop's eigenvalues at that pose (negative).
    pub fn max_closed_loop_real(&self) -> Real {
        self.max_closed_loop_real
    }

    /// How many times the gain was computed again while running (see
    /// [`LqrWeights::relinearize`]).
    pub fn relinearizations(&self) -> usize {
        self.relinearizations
    }

    /// The reference state of the last [`LqrLaw::torques`].
    pub fn reference(&self) -> (&[Real], &[Real]) {
        (&self.q_ref, &self.qd_ref)
    }

    /// The actuated torques at `(q, qd)` for the commands `y_pos`, `y_vel` (`[y2, y3...]` in the
    /// coordinates of `mapping`), written into `tau` at the actuated joints (`tau[0] = 0`).
    /// Allocates nothing, except when it re-linearises ([`LqrWeights::relinearize`]; a rare
    /// event). Sizes are the caller's (the controller checks them).
    pub fn torques(
        &mut self,
        system: &BalanceSystem,
        mapping: &Mapping,
        q: &[Real],
        qd: &[Real],
        y_pos: &[Real],
        y_vel: &[Real],
        tau: &mut [Real],
    ) -> Result<()> {
        let model = system.model();
        let n = model.nv();
        // the reference joints: q_a = G y, qd_a = G yd (a tree: the actuated joints are 1..n)
        mapping.qa_from_y(y_pos, &mut self.qa);
        self.q_ref[1..].copy_from_slice(&self.qa);
        mapping.qa_from_y(y_vel, &mut self.qa);
        self.qd_ref[1..].copy_from_slice(&self.qa);
        self.q_ref[0] = balanced_support_angle(system, &mut self.data, &self.q_ref)?;
        // the support rate that keeps c_x still: d c_x / d q_0 = -s |d| at the balanced pose
        self.qd_ref[0] = 0.0;
        let (c, c_vel) = center_of_mass_velocity(model, &mut self.data, &self.q_ref, &self.qd_ref)?;
        let p = self.data.x_world()[1].inv_apply_point([0.0, 0.0]);
        let height = (c[1] - p[1]).hypot(c[0] - p[0]);
        self.qd_ref[0] = system.support_sign() * c_vel[0] / height;
        // gain scheduling on the measured actuated joints (the reference may jump with a step)
        if let Some(d) = self.relinearize
            && q[1..].iter().zip(&self.q_eq[1..]).any(|(a, b)| (a - b).abs() > d)
        {
            self.q_eq.copy_from_slice(q);
            self.q_eq[0] = balanced_support_angle(system, &mut self.data, q)?;
            let (k, max_re) = gain_at(system, &mut self.data, &self.q_eq, &self.q_w, &self.r_w)?;
            self.k = k;
            self.max_closed_loop_real = max_re;
            self.relinearizations += 1;
        }
        // feed-forward: the gravity torques of the reference pose
        let g_ref = rnea(model, &mut self.data, &self.q_ref, &self.zeros, &self.zeros, ExternalForces::None)?;
        for k in 0..n {
            self.err[k] = q[k] - self.q_ref[k];
            self.err[n + k] = qd[k] - self.qd_ref[k];
        }
        tau[0] = 0.0;
        for i in 0..self.k.nrows() {
            let mut s = 0.0;
            for j in 0..2 * n {
                s += self.k[(i, j)] * self.err[j];
            }
            tau[i + 1] = g_ref[i + 1] - s;
        }
        Ok(())
    }
}

/// The LQR gain at the balanced pose `q_eq` (at rest under its gravity torques), and the largest
/// real part of the closed loop's eigenvalues there. Allocates.
fn gain_at(
    system: &BalanceSystem,
    data: &mut Data,
    q_eq: &[Real],
    q_w: &DMatrix<Real>,
    r_w: &DMatrix<Real>,
) -> Result<(DMatrix<Real>, Real)> {
    let model = system.model();
    let zeros = vec![0.0; model.nv()];
    let tau_eq = rnea(model, data, q_eq, &zeros, &zeros, ExternalForces::None)?.as_slice().to_vec();
    let (a, b) = linearize(model, q_eq, &zeros, &tau_eq, &system.actuated_indices())?;
    let sol = care(&a, &b, q_w, r_w)?;
    Ok((sol.k, sol.max_closed_loop_real))
}

/// The support angle that puts the centre of mass straight above the support point, the other
/// joints as in `q`: the support joint turns the whole robot about the support point, so the
/// angle is `q_0 + s atan2(d_x, d_y)` with `d` the centre of mass relative to the support at `q`.
/// Errors when the centre of mass is at the support point.
fn balanced_support_angle(system: &BalanceSystem, data: &mut Data, q: &[Real]) -> Result<Real> {
    let model = system.model();
    let c = center_of_mass(model, data, q)?;
    let p = data.x_world()[1].inv_apply_point([0.0, 0.0]);
    let (dx, dy) = (c[0] - p[0], c[1] - p[1]);
    if !(dx.hypot(dy) > 1e-12) {
        return Err(Error::ExperimentSetting {
            what: "balanced pose",
            reason: "the centre of mass is at the support point".into(),
        });
    }
    // turning d counter-clockwise by atan2(d_x, d_y) makes it upright
    Ok(q[0] + system.support_sign() * dx.atan2(dy))
}

#[cfg(test)]
mod tests {
    use super::*;
    use planar_multibody::{aba, models};

    /// Central differences of the forward dynamics, step `h` (error O(h^2)).
    fn finite_differences(
        model: &Model,
        q: &[Real],
        qd: &[Real],
        tau: &[Real],
        actuated: &[usize],
        h: Real,
    ) -> (DMatrix<Real>, DMatrix<Real>) {
        let n = model.nv();
        let mut data = Data::new(model);
        let mut f = |q: &[Real], qd: &[Real], tau: &[Real]| -> Vec<Real> {
            aba(model, &mut data, q, qd, tau, ExternalForces::None).unwrap().as_slice().to_vec()
        };
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        let mut b = DMatrix::zeros(2 * n, actuated.len());
        a.view_mut((0, n), (n, n)).fill_with_identity();
        for j in 0..2 * n {
            let (mut xp, mut xm) = ([q, qd].concat(), [q, qd].concat());
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (f(&xp[..n], &xp[n..], tau), f(&xm[..n], &xm[n..], tau));
            for i in 0..n {
                a[(n + i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        for (c, &k) in actuated.iter().enumerate() {
            let (mut tp, mut tm) = (tau.to_vec(), tau.to_vec());
            tp[k] += h;
            tm[k] -= h;
            let (fp, fm) = (f(q, qd, &tp), f(q, qd, &tm));
            for i in 0..n {
                b[(n + i, c)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        (a, b)
    }

    #[test]
    fn linearization_matches_central_differences() {
        let model = models::triple_pendulum();
        // a moving state away from any equilibrium, under arbitrary torques
        let (q, qd, tau) = ([0.3, -0.7, 1.1], [0.5, -1.2, 0.8], [0.0, 0.9, -0.4]);
        let (a, b) = linearize(&model, &q, &qd, &tau, &[1, 2]).unwrap();
        let (a_fd, b_fd) = finite_differences(&model, &q, &qd, &tau, &[1, 2], 1e-5);
        let scale = a.amax().max(1.0);
        assert!((&a - &a_fd).amax() < 1e-7 * scale, "A\n{a}\nvs\n{a_fd}");
        assert!((&b - &b_fd).amax() < 1e-7 * b.amax(), "B\n{b}\nvs\n{b_fd}");
        // the velocity block is exactly the identity, the input enters the accelerations only
        assert_eq!(a.view((0, 3), (3, 3)).clone_owned(), DMatrix::identity(3, 3));
        assert!(b.view((0, 0), (3, 2)).iter().all(|&x| x == 0.0));
    }

    #[test]
    fn gain_stabilises_the_upright_triple_pendulum() {
        let model = models::triple_pendulum();
        let support = model.joint_names_in_order()[0].clone();
        let sys = BalanceSystem::with_identity(&model, &support).unwrap();
        let q_start = [0.0, 0.4, -0.3];
        let law = LqrLaw::new(&sys, &LqrWeights::default(), &q_start).unwrap();
        let q_eq = law.pose();
        // balanced: the gravity torque at the passive support vanishes, the rest is held
        let mut data = Data::new(&model);
        let g = rnea(&model, &mut data, q_eq, &[0.0; 3], &[0.0; 3], ExternalForces::None).unwrap();
        assert!(g[0].abs() < 1e-12, "support gravity torque {}", g[0]);
        assert_eq!(&q_eq[1..], &q_start[1..]);
        // the upright robot is unstable without control, stable with the gain
        let tau: Vec<Real> = g.as_slice().to_vec();
        let (a, b) = linearize(&model, q_eq, &[0.0; 3], &tau, &[1, 2]).unwrap();
        let open = a.complex_eigenvalues().iter().map(|z| z.re).fold(Real::NEG_INFINITY, Real::max);
        assert!(open > 1.0, "open loop {open}");
        let closed = (&a - &b * law.gain()).complex_eigenvalues();
        assert!(closed.iter().all(|z| z.re < 0.0), "{closed}");
        assert!(law.max_closed_loop_real() < 0.0);
    }

    #[test]
    fn reference_is_balanced_and_follows_the_commands() {
        let model = models::triple_pendulum();
        let support = model.joint_names_in_order()[0].clone();
        let sys = BalanceSystem::with_identity(&model, &support).unwrap();
        let mut law = LqrLaw::new(&sys, &LqrWeights::default(), &[0.0; 3]).unwrap();
        let (y, yd) = ([0.5, -0.2], [0.7, 0.3]);
        let mut tau = [0.0; 3];
        law.torques(&sys, sys.mapping(), &[0.0; 3], &[0.0; 3], &y, &yd, &mut tau).unwrap();
        let (q_ref, qd_ref) = law.reference();
        assert_eq!(&q_ref[1..], &y);
        assert_eq!(&qd_ref[1..], &yd);
        let mut data = Data::new(&model);
        let c = center_of_mass(&model, &mut data, q_ref).unwrap();
        assert!(c[0].abs() < 1e-12 && c[1] > 0.0, "centre of mass over the support: {c:?}");
        // c_x dot = 0 at the reference rates (the support pin is at the origin)
        let (_, v) = center_of_mass_velocity(&model, &mut data, q_ref, qd_ref).unwrap();
        assert!(v[0].abs() < 1e-12, "c_x dot {}", v[0]);
        // at the reference state the torques are the reference's gravity torques
        let (q_ref, qd_ref) = (q_ref.to_vec(), qd_ref.to_vec());
        law.torques(&sys, sys.mapping(), &q_ref, &qd_ref, &y, &yd, &mut tau).unwrap();
        let g = rnea(&model, &mut data, &q_ref, &[0.0; 3], &[0.0; 3], ExternalForces::None).unwrap();
        for k in 1..3 {
            assert!((tau[k] - g[k]).abs() < 1e-12, "joint {k}: {} vs {}", tau[k], g[k]);
        }
        assert_eq!(tau[0], 0.0);
    }

    #[test]
    fn a_change_of_g_only_re_maps_the_reference() {
        // the same commanded joints in the coordinates of two mappings give the same torques
        let model = models::triple_pendulum();
        let support = model.joint_names_in_order()[0].clone();
        let sys = BalanceSystem::with_identity(&model, &support).unwrap();
        let mut law = LqrLaw::new(&sys, &LqrWeights::default(), &[0.0; 3]).unwrap();
        let other = Mapping::new(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 1.0])).unwrap();
        let (q, qd) = ([0.02, 0.3, -0.1], [0.1, -0.2, 0.4]);
        let (y, yd) = ([0.4, -0.3], [0.2, 0.5]);
        // y' = G'^-1 y for G = I
        let (mut y2, mut yd2) = ([0.0; 2], [0.0; 2]);
        other.y_from_qa(&y, &mut y2);
        other.y_from_qa(&yd, &mut yd2);
        let (mut tau_a, mut tau_b) = ([0.0; 3], [0.0; 3]);
        law.torques(&sys, sys.mapping(), &q, &qd, &y, &yd, &mut tau_a).unwrap();
        law.torques(&sys, &other, &q, &qd, &y2, &yd2, &mut tau_b).unwrap();
        for k in 0..3 {
            assert!((tau_a[k] - tau_b[k]).abs() < 1e-12, "joint {k}: {} vs {}", tau_a[k], tau_b[k]);
        }
    }

    #[test]
    fn weights_of_the_wrong_length_or_sign_are_errors() {
        let w = LqrWeights { relinearize: Some(0.0), ..Default::default() };
        assert!(matches!(
            w.matrices(3, 2).unwrap_err(),
            Error::ExperimentSetting { what: "lqr.relinearize", .. }
        ));
        let w = LqrWeights { q_position: vec![1.0, 2.0], ..Default::default() };
        let e = w.matrices(3, 2).unwrap_err();
        assert!(matches!(e, Error::ExperimentSetting { what: "lqr.q_position", .. }), "{e}");
        let w = LqrWeights { r: vec![0.0], ..Default::default() };
        assert!(matches!(w.matrices(3, 2).unwrap_err(), Error::ExperimentSetting { what: "lqr.r", .. }));
        let w = LqrWeights { q_velocity: vec![Real::NAN], ..Default::default() };
        assert!(matches!(
            w.matrices(3, 2).unwrap_err(),
            Error::ExperimentSetting { what: "lqr.q_velocity", .. }
        ));
        let (q, r) =
            LqrWeights { q_position: vec![1.0, 2.0, 3.0], ..Default::default() }.matrices(3, 2).unwrap();
        assert_eq!(q.diagonal().as_slice(), &[1.0, 2.0, 3.0, 1.0, 1.0, 1.0]);
        assert_eq!(r, DMatrix::identity(2, 2));
    }
}
