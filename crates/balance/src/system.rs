//! The balance system: a user's model standing on one passive revolute support joint, with the
//! fictitious prismatic joint 0 of eq. 7 added, and the user's mapping G (eq. 43).
//!
//! Source: the paper's sections 2 (eq. 7) and 4 (eq. 34). The augmented model is built once:
//!
//! 1. check that the support joint is revolute, hangs on the fixed base and is an ancestor of
//!    every body (so it is body 1), that there is at least one actuated joint and that gravity
//!    is along -y, and that the robot has a mass;
//! 2. body 1 of the augmented model is a massless carriage on a prismatic joint along x at the
//!    world origin (joint 0, never moving: `q0 = qd0 = qdd0 = 0`); the user's bodies follow,
//!    shifted by one, so `q_aug = [0, q]`;
//! 3. the user's model is kept unchanged beside it;
//! 4. for a mechanism with kinematic loops ([`BalanceSystem::with_loops`], section 4), the
//!    independent actuated joints `z_a` replace the actuated joints: at each state the loop
//!    projection gives `qd[1..] = P zd_a` (`P` is `G_loop` without the support's row and column,
//!    the support being an independent coordinate in no loop), and G maps `[yd2; yd3]` to
//!    `zd_a`, so `qd[1..] = M yd` with `M = P G` (`M = G` for a tree).
//!
//! A `BalanceSystem` is the immutable description of the robot (`Send + Sync`, shareable between
//! threads like a [`Model`]); the buffers of an evaluation at a state live beside it in a
//! [`crate::gains::Workspace`], and the plant gains are a function of both and the state,
//! [`crate::gains::plant_gains`], as the multibody algorithms take `(&Model, &mut Data)`.
//!
//! Cost: O(n) to build; the per-state work is in [`crate::gains`] and [`crate::controller`].

use crate::error::{Error, Result};
use crate::mapping::Mapping;
use nalgebra::DMatrix;
use planar_multibody::loops::{Independent, LoopData};
use planar_multibody::{JointSpec, JointType, Model, ModelBuilder, Real};

/// Name of the fictitious prismatic joint 0 (and its massless body) in the augmented model.
pub const JOINT0: &str = "balance_x0";

/// Thresholds of the diagnostics, relative to the radius of gyration about the support,
/// `l = sqrt(I / m)`; [`Tolerances::default`] gives the value named in each field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// `|Gv| < gv_error * l` is an error ([`Error::NoVelocityGain`]; default `1e-9`).
    pub gv_error: Real,
    /// `|Gv| < gv_warn * l` is a warning (the robot can hardly balance with this y2; default
    /// `1e-2`).
    pub gv_warn: Real,
    /// `|c_y| < cy_error * l` makes Y1 zero: `Tc` is unbounded and the gains fail
    /// ([`Error::ZeroY1`]; default `1e-9`).
    pub cy_error: Real,
    /// `|c_y| < cy_warn * l` is a warning (Y1 is small, the gains are large; default `1e-2`).
    pub cy_warn: Real,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { gv_error: 1e-9, gv_warn: 1e-2, cy_error: 1e-9, cy_warn: 1e-2 }
    }
}

/// A robot balancing on one point: the user's model, its support joint, the augmented model of
/// eq. 7 and the mapping G. Evaluations at a state write into a [`crate::gains::Workspace`].
#[derive(Clone, Debug)]
pub struct BalanceSystem {
    user: Model,
    aug: Model,
    support: String,
    /// +1 for a counter-clockwise support joint, -1 for a clockwise one (`q_aug[1] = sign q[0]`).
    support_sign: Real,
    mapping: Mapping,
    /// `|g|`.
    g: Real,
    tol: Tolerances,
    /// The loop projection's structure of a looped mechanism.
    loops: Option<Box<LoopPart>>,
}

/// The kinematic-loop part of a balance system (section 4: "it may contain kinematic loops").
#[derive(Clone, Debug)]
pub(crate) struct LoopPart {
    /// The loop buffers with the independent coordinates (the support, then `z_a`), which each
    /// workspace copies.
    pub(crate) ld: LoopData,
    /// q indices of the independent actuated coordinates (model order).
    pub(crate) za_idx: Vec<usize>,
}

impl BalanceSystem {
    /// Wraps `model` standing on the revolute joint `support` with the mapping `mapping`
    /// (n_a x n_a, n_a = the number of joints besides the support).
    pub fn new(model: &Model, support: &str, mapping: Mapping) -> Result<Self> {
        let sb = model.joint_body(support)?;
        let s = model.joint_types()[sb].s();
        if s.vx != 0.0 || s.vy != 0.0 || s.w.abs() != 1.0 {
            return Err(Error::SupportNotRevolute { joint: support.to_string() });
        }
        if model.parents()[sb] != 0 {
            return Err(Error::SupportNotOnBase {
                joint: support.to_string(),
                parent: model.body_names()[model.parents()[sb]].clone(),
            });
        }
        if let Some(b) = (1..model.nb()).find(|&b| !model.is_ancestor(sb, b)) {
            return Err(Error::SupportNotAncestor {
                joint: support.to_string(),
                body: model.body_names()[b].clone(),
            });
        }
        // an ancestor of every body with parent[i] < i is body 1
        debug_assert_eq!(sb, 1);
        let n = model.nv();
        if model.constraint_rows() > 0 {
            return Err(Error::HasLoops { rows: model.constraint_rows() });
        }
        if n < 2 {
            return Err(Error::NoActuatedJoints { joint: support.to_string() });
        }
        let [gx, gy] = model.gravity();
        if gy.is_nan() || gy >= 0.0 || gx.is_nan() || gx.abs() > 1e-12 * gy.abs() {
            return Err(Error::GravityNotVertical { gravity: model.gravity() });
        }
        Self::build(model, support, mapping, n - 1)
    }

    fn build(model: &Model, support: &str, mapping: Mapping, na: usize) -> Result<Self> {
        let n = model.nv();
        let [_, gy] = model.gravity();
        if mapping.n() != na {
            return Err(Error::MappingSize { expected: na, rows: mapping.n(), cols: mapping.n() });
        }
        debug_assert!(n >= 2);
        let support_sign = model.joint_types()[1].s().w;
        let aug = augment(model, support)?;
        Ok(BalanceSystem {
            user: model.clone(),
            aug,
            support: support.to_string(),
            support_sign,
            mapping,
            g: -gy,
            tol: Tolerances::default(),
            loops: None,
        })
    }

    /// A mechanism with kinematic loops (section 4; the loop joints and couplings of `model`):
    /// `independent` names the independent actuated joints (as many as the mechanism's degrees
    /// of freedom minus one; the support joint is added as the first independent coordinate),
    /// and `mapping` is G over them (model order). The support joint must not be in a loop. At
    /// each state the loop projection `qd = G_loop zd`, `qdd = G_loop zdd + g_loop`
    /// ([`planar_multibody::loops::projection()`]) composes with G.
    pub fn with_loops(model: &Model, support: &str, mapping: Mapping, independent: &[&str]) -> Result<Self> {
        if model.constraint_rows() == 0 {
            let mut sys = Self::new(model, support, mapping)?;
            sys.loops = None;
            return Ok(sys);
        }
        // the checks of `new`, on the tree
        let tree = model.spanning_tree();
        let na = independent.len();
        Self::new(&tree, support, Mapping::identity(model.nv() - 1)?)?;
        for lj in model.loop_joints() {
            if lj.body_a == 0 || lj.body_b == 0 {
                return Err(Error::SupportInLoop { joint: support.to_string(), constraint: lj.name.clone() });
            }
        }
        for c in model.couplings() {
            if c.joint == 0 || c.source == 0 {
                let name = format!("coupling of `{}`", model.joint_names()[c.joint + 1]);
                return Err(Error::SupportInLoop { joint: support.to_string(), constraint: name });
            }
        }
        let mut names = vec![support];
        names.extend_from_slice(independent);
        let bad = |reason: String| Error::BadIndependent {
            names: independent.iter().map(|s| s.to_string()).collect(),
            reason,
        };
        let mut za_idx = Vec::with_capacity(na);
        for name in independent {
            let k = model.joint_index(name)?;
            if k == 0 {
                return Err(bad(format!(
                    "the support joint `{support}` is the first independent coordinate by itself"
                )));
            }
            if za_idx.contains(&k) {
                return Err(bad(format!("joint `{name}` is named twice")));
            }
            za_idx.push(k);
        }
        za_idx.sort_unstable();
        // every constraint row removes at most one degree of freedom
        let rows = model.constraint_rows();
        let dof_min = model.nv().saturating_sub(rows);
        if na + 1 < dof_min {
            return Err(bad(format!(
                "the mechanism has at least {dof_min} degrees of freedom ({} joints, {rows} constraint rows): \
                 name {} independent actuated joints besides the support, got {na}",
                model.nv(),
                dof_min - 1
            )));
        }
        let ld = LoopData::with_independent(model, Independent::named(model, &names)?)?;
        let mut sys = Self::build(model, support, mapping, na)?;
        sys.loops = Some(Box::new(LoopPart { ld, za_idx }));
        Ok(sys)
    }

    /// Whether the mechanism has kinematic loops (built by [`BalanceSystem::with_loops`]).
    pub fn has_loops(&self) -> bool {
        self.loops.is_some()
    }

    /// The q indices of the actuated coordinates that G maps (all non-support joints for a tree;
    /// the independent actuated joints of a looped mechanism).
    pub fn actuated_indices(&self) -> Vec<usize> {
        match &self.loops {
            None => (1..self.user.nv()).collect(),
            Some(lp) => lp.za_idx.clone(),
        }
    }

    /// With the default mapping: y2 is the first actuated joint, y3 the others
    /// ([`Mapping::identity`]).
    pub fn with_identity(model: &Model, support: &str) -> Result<Self> {
        let n_a = model.nv().saturating_sub(1).max(1);
        Self::new(model, support, Mapping::identity(n_a)?)
    }

    /// The user's model (unchanged).
    pub fn model(&self) -> &Model {
        &self.user
    }

    /// The augmented model: the fictitious prismatic joint 0 along x, then the user's model.
    pub fn augmented_model(&self) -> &Model {
        &self.aug
    }

    /// Name of the support joint.
    pub fn support_joint(&self) -> &str {
        &self.support
    }

    /// Number of degrees of freedom of the user's model (support joint included).
    pub fn nv(&self) -> usize {
        self.user.nv()
    }

    /// Number of actuated coordinates n_a (every joint but the support for a tree; the
    /// independent actuated joints of a looped mechanism).
    pub fn n_actuated(&self) -> usize {
        self.mapping.n()
    }

    /// The magnitude of gravity `g > 0`.
    pub fn gravity(&self) -> Real {
        self.g
    }

    /// The mapping G.
    pub fn mapping(&self) -> &Mapping {
        &self.mapping
    }

    /// Replaces G (same size), e.g. to redefine y2 while running (the paper does it at 13.5 s).
    /// The plant gains must be evaluated again afterwards; on error the previous G is kept.
    pub fn set_mapping(&mut self, g: &DMatrix<Real>) -> Result<()> {
        self.mapping.set(g)?;
        Ok(())
    }

    /// The thresholds of the diagnostics.
    pub fn tolerances(&self) -> &Tolerances {
        &self.tol
    }

    /// Sets the thresholds of the diagnostics.
    pub fn set_tolerances(&mut self, tol: Tolerances) {
        self.tol = tol;
    }

    /// `+1` for a counter-clockwise support joint, `-1` for a clockwise one: the augmented
    /// model's support variable is `sign q[0]`.
    pub fn support_sign(&self) -> Real {
        self.support_sign
    }

    /// The loop projection's structure (None for a tree).
    pub(crate) fn loop_part(&self) -> Option<&LoopPart> {
        self.loops.as_deref()
    }

    /// `y = G^-1 q_a` for a full user state vector `q` (writes n_a values into `y`); for a
    /// looped mechanism `q_a` are the independent actuated joints.
    pub fn y_from_q(&self, q: &[Real], y: &mut [Real]) -> Result<()> {
        planar_multibody::check::vector("q", q, self.nv())?;
        if y.len() != self.n_actuated() {
            return Err(planar_multibody::Error::SizeMismatch {
                what: "y",
                expected: self.n_actuated(),
                got: y.len(),
            }
            .into());
        }
        let qa: Vec<Real> = self.actuated_indices().iter().map(|&i| q[i]).collect();
        self.mapping.y_from_qa(&qa, y);
        Ok(())
    }
}

/// The augmented model of eq. 7: a massless carriage on a prismatic x joint at the world origin
/// under the user's whole robot ([`ModelBuilder::insert_base_joint`]); the support joint becomes
/// a counter-clockwise revolute joint (the paper's `s_1 = [1, 0, 0]` of eq. 17), its variable
/// scaled by `support_sign`.
fn augment(m: &Model, support: &str) -> Result<Model> {
    let mut b = ModelBuilder::from_model(m);
    b.insert_base_joint(JOINT0, JointSpec::prismatic(JOINT0, [1.0, 0.0]))?;
    b.set_joint_type(support, JointType::Revolute)?;
    Ok(b.build()?)
}
