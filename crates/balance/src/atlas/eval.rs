//! One atlas sample: a design and a pose, balanced about the support, and its plant gains.
//!
//! Source: the paper's eqs. 2, 11, 12, 16-23, 39-40 through [`crate::gains::plant_gains`]; the
//! balanced pose is the one of [`crate::experiment::balance_support_angle`]. For sample `i`
//! (design `i / poses`, pose `i mod poses`):
//!
//! 1. `q = q0` with the sampled joints set to pose `i mod poses`;
//! 2. the centre of mass relative to the support point, `d` (forward kinematics, O(n)); the
//!    support joint turns the whole robot about the support point, so turning it by
//!    `delta = atan2(d_x, d_y)` puts `c_x` on the support with `c_y = |d| > 0` (no solution when
//!    `|d|` vanishes);
//! 3. the plant gains at `(q, 0)`: Tc, Y1, Y2, Y3, D, E, Gv of y2 and of every joint; the
//!    velocity gain of y3 column `k` is eq. 23 with that column as y2, `-E_k / (m H11)`;
//! 4. flags: `|Gv(y2)|` below the threshold (a bad y2), a link below the support's height (the
//!    link shapes' lowest points, [`planar_multibody::geometry::nearest_to_ground`]).
//!
//! Every value of a row is finite: a sample without a balanced pose, or whose D vanishes, has a
//! status and zeros where there is no value. Cost: O(n + n_a^2) per sample, nothing allocated
//! after [`AtlasWorkspace::new`].

use super::sampling::{MAX_SAMPLES, Sampling};
use crate::error::{Error, Result};
use crate::gains::{TimeConstant, Workspace, plant_gains};
use crate::system::BalanceSystem;
use planar_multibody::geometry::{Ground, RobotGeometry, nearest_to_ground, skeleton};
use planar_multibody::{Data, Real, center_of_mass};
use std::ops::Range;

/// Why a sample has no (complete) value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Balanced, every quantity computed.
    Ok,
    /// The centre of mass is at the support point: no support angle puts it above the support.
    NoBalance,
    /// D (so Gv of y2) is zero: Y1, Y2, Y3 do not exist (left at 0).
    NoVelocityGain,
    /// The plant model could not be evaluated (a non-finite state, say).
    Failed,
}

impl Status {
    /// All statuses, in the order of their codes.
    pub const ALL: [Status; 4] = [Status::Ok, Status::NoBalance, Status::NoVelocityGain, Status::Failed];

    /// The code stored in a row.
    pub fn code(self) -> Real {
        match self {
            Status::Ok => 0.0,
            Status::NoBalance => 1.0,
            Status::NoVelocityGain => 2.0,
            Status::Failed => 3.0,
        }
    }

    /// The status of a row's code.
    pub fn from_code(c: Real) -> Option<Status> {
        Status::ALL.into_iter().find(|s| s.code() == c)
    }

    /// Its name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::NoBalance => "no_balance",
            Status::NoVelocityGain => "no_velocity_gain",
            Status::Failed => "failed",
        }
    }

    /// The status of a name.
    pub fn from_name(s: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|x| x.name() == s)
    }
}

/// One design: a balance system (the robot, its support, G) and its link shapes for the ground
/// check.
#[derive(Clone, Debug)]
pub struct Design {
    /// Its name in outputs.
    pub name: String,
    /// The robot.
    pub system: BalanceSystem,
    /// Link shapes on the augmented model's bodies.
    geometry: RobotGeometry,
    /// Augmented bodies left out of the ground check.
    skip: Vec<usize>,
}

impl Design {
    /// A design whose ground check uses the skeleton of the model (its joints, frames and
    /// centres of mass, [`skeleton`]).
    pub fn new(name: &str, system: BalanceSystem) -> Self {
        let geometry = skeleton(system.augmented_model(), 0.0);
        // the fictitious carriage at the world origin is not part of the robot
        Design { name: name.to_string(), system, geometry, skip: vec![1] }
    }

    /// A design with link shapes on the user model's bodies (a URDF's); the support link, whose
    /// contact with the ground is the support, is left out of the ground check.
    pub fn with_geometry(name: &str, system: BalanceSystem, geometry: &RobotGeometry) -> Self {
        let mut g = geometry.clone();
        g.shapes.retain(|s| s.body > 0);
        for s in &mut g.shapes {
            s.body += 1;
        }
        Design { name: name.to_string(), system, geometry: g, skip: vec![1, 2] }
    }

    /// The robot's total mass.
    pub fn mass(&self) -> Real {
        self.system.model().inertias().iter().map(|i| i.m).sum()
    }
}

/// Where each quantity sits in a row (n joints, n_a actuated, y3 of length n_a - 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Number of joints.
    pub n: usize,
    /// Number of actuated coordinates.
    pub na: usize,
}

impl Layout {
    /// Sample index.
    pub const INDEX: usize = 0;
    /// Design index.
    pub const DESIGN: usize = 1;
    /// Pose index.
    pub const POSE: usize = 2;
    /// Status code ([`Status::code`]).
    pub const STATUS: usize = 3;
    /// First joint position (support first).
    pub const Q: usize = 4;

    /// The change of the support angle that balanced the pose.
    pub fn shift(&self) -> usize {
        Self::Q + self.n
    }
    /// Total mass.
    pub fn mass(&self) -> usize {
        self.shift() + 1
    }
    /// `c_x` (relative to the support).
    pub fn cx(&self) -> usize {
        self.shift() + 2
    }
    /// `c_y`.
    pub fn cy(&self) -> usize {
        self.shift() + 3
    }
    /// Tc (s).
    pub fn tc(&self) -> usize {
        self.shift() + 4
    }
    /// Y1.
    pub fn y1(&self) -> usize {
        self.shift() + 5
    }
    /// Y2.
    pub fn y2(&self) -> usize {
        self.shift() + 6
    }
    /// D.
    pub fn d(&self) -> usize {
        self.shift() + 7
    }
    /// First entry of Y3.
    pub fn y3(&self) -> usize {
        self.shift() + 8
    }
    /// First entry of E.
    pub fn e(&self) -> usize {
        self.y3() + self.na - 1
    }
    /// Gv of y2, then of each y3 column.
    pub fn gv(&self) -> usize {
        self.e() + self.na - 1
    }
    /// Gv of each actuated joint.
    pub fn gv_joints(&self) -> usize {
        self.gv() + self.na
    }
    /// The actuated joint with the largest |Gv| (its position among the actuated joints).
    pub fn best_joint(&self) -> usize {
        self.gv_joints() + self.na
    }
    /// 1 when |Gv(y2)| is below the threshold.
    pub fn bad_y2(&self) -> usize {
        self.best_joint() + 1
    }
    /// 1 when a link is below the support's height.
    pub fn ground(&self) -> usize {
        self.best_joint() + 2
    }
    /// Number of values in a row.
    pub fn width(&self) -> usize {
        self.best_joint() + 3
    }

    /// The column names: `joints` are the model's joints (support first), `actuated` the
    /// actuated ones.
    pub fn names(&self, joints: &[String], actuated: &[String]) -> Vec<String> {
        let mut v: Vec<String> = ["index", "design", "pose", "status"].map(String::from).to_vec();
        v.extend(joints.iter().map(|j| format!("q_{j}")));
        v.extend(["support_shift", "mass", "c_x", "c_y", "Tc", "Y1", "Y2", "D"].map(String::from));
        let y3 = self.na - 1;
        v.extend((1..=y3).map(|k| format!("Y3_{k}")));
        v.extend((1..=y3).map(|k| format!("E_{k}")));
        v.push("Gv_y2".into());
        v.extend((1..=y3).map(|k| format!("Gv_y3_{k}")));
        v.extend(actuated.iter().map(|j| format!("Gv_{j}")));
        v.extend(["best_joint", "bad_y2", "ground_touch"].map(String::from));
        debug_assert_eq!(v.len(), self.width());
        v
    }
}

/// Designs crossed with poses: the whole atlas. Immutable and `Sync`: threads share it, each
/// with its own [`AtlasWorkspace`].
#[derive(Clone, Debug)]
pub struct Atlas {
    designs: Vec<Design>,
    sampling: Sampling,
    q0: Vec<Real>,
    bad_gv: Real,
    layout: Layout,
}

/// Below this height under the support a link touches the ground (m).
pub const GROUND_TOLERANCE: Real = 1e-9;

impl Atlas {
    /// The atlas of `designs` (at least one; all of the same joints and actuated coordinates)
    /// at the poses of `sampling` from `q0` (the joints that are not sampled keep their
    /// values); `bad_gv` is the |Gv(y2)| (m/rad) below which a pose is a bad y2. The sampled
    /// joints must not be the support.
    pub fn new(designs: Vec<Design>, sampling: Sampling, q0: Vec<Real>, bad_gv: Real) -> Result<Self> {
        let bad = |reason: String| Err(Error::ExperimentSetting { what: "atlas", reason });
        let Some(first) = designs.first() else { return bad("no designs".into()) };
        let (n, na) = (first.system.nv(), first.system.n_actuated());
        if first.system.has_loops() {
            return bad("mechanisms with kinematic loops are not mapped yet".into());
        }
        for d in &designs {
            if d.system.nv() != n || d.system.n_actuated() != na || d.system.has_loops() {
                return bad(format!("design `{}` has other joints than the first", d.name));
            }
        }
        sampling.check()?;
        if q0.len() != n || q0.iter().any(|x| !x.is_finite()) {
            return bad(format!("q0 needs {n} finite values"));
        }
        if !(bad_gv.is_finite() && bad_gv >= 0.0) {
            return bad(format!("the bad-y2 threshold must be finite and non-negative, got {bad_gv}"));
        }
        for a in sampling.axes() {
            if a.index == 0 || a.index >= n {
                return bad(format!(
                    "axis `{}`: sample an actuated joint (the support angle is solved)",
                    a.joint
                ));
            }
        }
        if (sampling.len() as u64).saturating_mul(designs.len() as u64) > MAX_SAMPLES {
            return bad(format!("more than {MAX_SAMPLES} samples"));
        }
        Ok(Atlas { designs, sampling, q0, bad_gv, layout: Layout { n, na } })
    }

    /// The designs.
    pub fn designs(&self) -> &[Design] {
        &self.designs
    }

    /// The sampling.
    pub fn sampling(&self) -> &Sampling {
        &self.sampling
    }

    /// The row layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The |Gv(y2)| threshold of a bad y2 (m/rad).
    pub fn bad_gv(&self) -> Real {
        self.bad_gv
    }

    /// Number of poses per design.
    pub fn poses(&self) -> usize {
        self.sampling.len()
    }

    /// Number of samples, designs times poses.
    pub fn len(&self) -> usize {
        self.designs.len() * self.poses()
    }

    /// Whether the atlas has no sample (never: [`Atlas::new`] refuses it).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column names of a row.
    pub fn column_names(&self) -> Vec<String> {
        let model = self.designs[0].system.model();
        let joints = model.joint_names_in_order();
        let actuated: Vec<String> = joints[1..].to_vec();
        self.layout.names(joints, &actuated)
    }

    /// Evaluates sample `i` into `row` ([`Layout::width`] values).
    pub fn evaluate(&self, ws: &mut AtlasWorkspace, i: usize, row: &mut [Real]) {
        let lay = self.layout;
        debug_assert_eq!(row.len(), lay.width());
        let poses = self.poses();
        let (di, k) = (i / poses, i % poses);
        let design = &self.designs[di];
        row.fill(0.0);
        row[Layout::INDEX] = i as Real;
        row[Layout::DESIGN] = di as Real;
        row[Layout::POSE] = k as Real;
        let q = &mut ws.q;
        q.copy_from_slice(&self.q0);
        self.sampling.point(k, &mut ws.point);
        for (a, &v) in self.sampling.axes().iter().zip(&ws.point) {
            q[a.index] = v;
        }
        let status = self.balance_and_gains(design, ws, row);
        row[Layout::STATUS] = status.code();
        row[Layout::Q..Layout::Q + lay.n].copy_from_slice(&ws.q);
        // a state beyond what the model can be evaluated at keeps its indices and nothing else
        if row.iter().any(|x| !x.is_finite()) {
            row[Layout::STATUS..].fill(0.0);
            row[Layout::STATUS] = Status::Failed.code();
        }
    }

    fn balance_and_gains(&self, design: &Design, ws: &mut AtlasWorkspace, row: &mut [Real]) -> Status {
        let lay = self.layout;
        let sys = &design.system;
        let user = sys.model();
        let Ok(c) = center_of_mass(user, &mut ws.user, &ws.q) else { return Status::Failed };
        let p = ws.user.x_world()[1].inv_apply_point([0.0, 0.0]);
        let (dx, dy) = (c[0] - p[0], c[1] - p[1]);
        let r = dx.hypot(dy);
        if !(r > 1e-12 * (1.0 + p[0].abs() + p[1].abs())) {
            return if r.is_finite() { Status::NoBalance } else { Status::Failed };
        }
        let delta = dx.atan2(dy);
        ws.q[0] += sys.support_sign() * delta;
        row[lay.shift()] = delta;
        let di = row[Layout::DESIGN] as usize;
        let gws = &mut ws.gains[di];
        let (status, g) = match plant_gains(sys, gws, &ws.q, &ws.qd) {
            Ok(_) => (Status::Ok, gws.gains()),
            Err(Error::NoVelocityGain { .. }) => (Status::NoVelocityGain, gws.gains()),
            Err(_) => return Status::Failed,
        };
        let na = lay.na;
        row[lay.mass()] = g.mass;
        row[lay.cx()] = g.com[0];
        row[lay.cy()] = g.com[1];
        row[lay.tc()] = match g.tc {
            TimeConstant::Real(t) => t,
            // c_y = |d| > 0 after balancing; an unbounded Tc has no value
            _ => 0.0,
        };
        row[lay.d()] = g.d;
        let mh = g.mass * g.h11;
        row[lay.gv()] = g.gv;
        for k in 0..na - 1 {
            row[lay.e() + k] = g.e[k];
            row[lay.gv() + 1 + k] = -g.e[k] / mh;
        }
        let mut best = 0;
        for a in 0..na {
            row[lay.gv_joints() + a] = g.gv_joints[a];
            if g.gv_joints[a].abs() > g.gv_joints[best].abs() {
                best = a;
            }
        }
        row[lay.best_joint()] = best as Real;
        if status == Status::Ok {
            row[lay.y1()] = g.y1;
            row[lay.y2()] = g.y2;
            row[lay.y3()..lay.y3() + na - 1].copy_from_slice(&g.y3);
        }
        row[lay.bad_y2()] = if g.gv.abs() < self.bad_gv { 1.0 } else { 0.0 };
        let ground = Ground { height: g.support[1] };
        let low = nearest_to_ground(&design.geometry, gws.augmented_data(), &ground, &design.skip);
        row[lay.ground()] = if low.is_some_and(|(_, h)| h < -GROUND_TOLERANCE) { 1.0 } else { 0.0 };
        status
    }

    /// Evaluates the samples `range` into `out` (`range.len()` rows of [`Layout::width`]) on
    /// rayon's threads, one workspace per thread; `progress` is told how many rows each chunk
    /// finished. The values do not depend on the number of threads.
    pub fn evaluate_range(&self, range: Range<usize>, out: &mut [Real], progress: &(dyn Fn(usize) + Sync)) {
        use rayon::prelude::*;
        let w = self.layout.width();
        assert_eq!(out.len(), range.len() * w, "one row per sample");
        const CHUNK: usize = 1024;
        out.par_chunks_mut(CHUNK * w).enumerate().for_each_init(
            || AtlasWorkspace::new(self),
            |ws, (c, rows)| {
                let start = range.start + c * CHUNK;
                for (j, row) in rows.chunks_mut(w).enumerate() {
                    self.evaluate(ws, start + j, row);
                }
                progress(rows.len() / w);
            },
        );
    }

    /// The samples of shard `k` of `n` (1-based `k`): contiguous ranges that cover every
    /// sample once.
    pub fn shard(&self, k: usize, n: usize) -> Result<Range<usize>> {
        shard_range(self.len(), k, n)
    }
}

/// Samples `[floor(len (k-1) / n), floor(len k / n))` of `len`: shard `k` of `n` (1-based).
pub fn shard_range(len: usize, k: usize, n: usize) -> Result<Range<usize>> {
    if n == 0 || k == 0 || k > n {
        return Err(Error::ExperimentSetting {
            what: "shard",
            reason: format!("shard {k}/{n}: need 1 <= K <= N"),
        });
    }
    let at = |j: usize| ((len as u128 * j as u128) / n as u128) as usize;
    Ok(at(k - 1)..at(k))
}

/// The buffers of one thread's evaluations of an atlas.
#[derive(Clone, Debug)]
pub struct AtlasWorkspace {
    gains: Vec<Workspace>,
    user: Data,
    q: Vec<Real>,
    qd: Vec<Real>,
    point: Vec<Real>,
}

impl AtlasWorkspace {
    /// The buffers for `atlas`.
    pub fn new(atlas: &Atlas) -> Self {
        let first = &atlas.designs[0].system;
        AtlasWorkspace {
            gains: atlas.designs.iter().map(|d| Workspace::new(&d.system)).collect(),
            user: Data::new(first.model()),
            q: vec![0.0; first.nv()],
            qd: vec![0.0; first.nv()],
            point: vec![0.0; atlas.sampling.axes().len()],
        }
    }
}
