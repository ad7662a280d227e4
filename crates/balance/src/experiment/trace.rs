//! The record of a run: the trace's row layout ([`Trace`], one column per quantity), how much of
//! it a run keeps in memory ([`TraceStore`]), and the summary's numbers ([`Summary`]),
//! accumulated row by row as the rows are recorded, so that they never need the whole trace.
//!
//! Per recorded row:
//!
//! 1. the runner writes the row (the layout of [`Trace`]'s columns);
//! 2. the statistics take it in: the extremes of Tc, the torques, the friction, the vertical
//!    reaction and `|Gv|`, and per interval between G switches the extremes of Y1 and of the
//!    tracking errors;
//! 3. the store keeps it: every row ([`TraceStore::Full`]), every `stride`-th with the stride
//!    doubling whenever the bound is reached ([`TraceStore::Decimated`], which keeps the last
//!    row too), or none.
//!
//! Cost: O(columns) per row, and O(rows kept) when a decimated store halves. After
//! the run is set up nothing is allocated (the stored columns are reserved up front).

use crate::error::{Error, Result};
use crate::experiment::falls::Fall;
use planar_multibody::{LimitKind, Model, Real};

/// How much of the recorded trace a run keeps in memory (the summary always sees every row).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TraceStore {
    /// Every recorded row: memory grows with the run (rows x columns x 8 bytes), reserved up
    /// front.
    #[default]
    Full,
    /// At most `max_rows` rows (at least 2), evenly spaced over the run: when the store is full,
    /// every other row is dropped and the spacing doubles. The last row of the run is always
    /// kept. For plots and animations of runs of any length.
    Decimated {
        /// The largest number of rows kept.
        max_rows: usize,
    },
    /// No rows: the caller takes each one from [`crate::experiment::Experiment::last_row`] as it
    /// is recorded.
    None,
}

/// A warning raised during the run (first occurrence of each kind).
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// Time of the first occurrence (s).
    pub t: Real,
    /// The message.
    pub message: String,
}

/// The start of a contact of a joint with one of its limits (a joint that rests on a stop
/// for many steps makes one contact).
#[derive(Clone, Debug, PartialEq)]
pub struct LimitContact {
    /// The joint.
    pub joint: String,
    /// When the contact began (the end of the step that reached the limit, s).
    pub t: Real,
    /// Which limit.
    pub kind: LimitKind,
    /// The limit's value there: the position limit (rad or m), or the speed limit with the sign
    /// of the motion.
    pub value: Real,
}

/// The most limit contacts a summary lists one by one (all are counted).
pub const MAX_LIMIT_CONTACTS: usize = 1000;

/// The recorded columns of a run. Column names: `t`, `y2c`, `y2`, `y2o` (with the comparison),
/// `y3c`, `y3` (the first y3; further ones `y3c_2`, `y3_2`, ...; zero when there is no y3),
/// one column per joint angle named after the joint, `Tc`, `Y1`, `Y1dot`, `Gv_y2`,
/// `Gv_<joint>` and `tau_<joint>` per actuated joint, `reaction_x`, `reaction_y`, `friction`
/// (needed coefficient), `c_x` (centre of mass relative to the support), `L`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Column names.
    pub names: Vec<String>,
    /// Column data, one vector per name.
    pub columns: Vec<Vec<Real>>,
}

impl Trace {
    /// The column of that name.
    pub fn column(&self, name: &str) -> Option<&[Real]> {
        self.names.iter().position(|n| n == name).map(|k| self.columns[k].as_slice())
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |c| c.len())
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Statistics of one interval between G switches.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentSummary {
    /// Start (s).
    pub t_start: Real,
    /// End (s).
    pub t_end: Real,
    /// Smallest Y1.
    pub y1_min: Real,
    /// Largest Y1.
    pub y1_max: Real,
    /// Y1 at the interval's first sample.
    pub y1_start: Real,
    /// Largest `|y2 - y2c|`.
    pub max_tracking_error: Real,
    /// Largest `|y2o - y2c|` (the run without feed-forward), when it was run.
    pub max_tracking_error_without_feedforward: Option<Real>,
    /// Smallest `|Gv_y2|`.
    pub gv_min_abs: Real,
}

/// The numbers of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The actuated joints, in the order of the per-joint vectors below.
    pub actuated_joints: Vec<String>,
    /// Smallest real Tc (s).
    pub tc_min: Real,
    /// Largest real Tc (s).
    pub tc_max: Real,
    /// Whether the robot fell.
    pub fallen: bool,
    /// The fall, if any.
    pub fall: Option<Fall>,
    /// The fall of the comparison run without feed-forward, if any.
    pub comparison_fall: Option<Fall>,
    /// Largest torque magnitude over the actuated joints (N m).
    pub peak_torque: Real,
    /// Largest applied torque magnitude per actuated joint (after the effort limits).
    pub peak_torque_joint: Vec<Real>,
    /// Largest torque magnitude the controller asked for per actuated joint (before the limits).
    pub peak_requested_torque: Vec<Real>,
    /// Fraction of the recorded samples at which each actuated joint was saturated.
    pub saturated_fraction: Vec<Real>,
    /// Effort limit per actuated joint (infinite when none).
    pub effort_limit: Vec<Real>,
    /// `1 - peak / limit` per actuated joint (1 with no limit).
    pub torque_margin: Vec<Real>,
    /// Largest needed friction coefficient `|f_x| / f_y`.
    pub peak_friction: Real,
    /// Smallest vertical support reaction (N).
    pub min_reaction_y: Real,
    /// Friction margin `mu - peak_friction` when a coefficient was given.
    pub friction_margin: Option<Real>,
    /// Smallest `|Gv_y2|` over the run.
    pub gv_min_abs: Real,
    /// `c_x` at the last sample (m).
    pub final_cx: Real,
    /// Statistics per interval between G switches.
    pub segments: Vec<SegmentSummary>,
    /// Warnings (first occurrence of each kind).
    pub warnings: Vec<Warning>,
    /// Simulated duration (s).
    pub duration: Real,
    /// Largest loop-closure residual `max |phi(q)|` after the plant's projections (0 for a
    /// tree).
    pub loop_residual: Real,
    /// The first [`MAX_LIMIT_CONTACTS`] contacts of the joints with their limits, in time order.
    pub limit_events: Vec<LimitContact>,
    /// How many contacts with the limits there were in all.
    pub limit_contacts: usize,
    /// Number of recorded rows (samples) of the run, whether or not the trace kept them.
    pub rows: usize,
    /// Whether the run was stopped early by [`crate::experiment::Experiment::interrupt`] (the
    /// numbers cover the
    /// part that ran).
    pub interrupted: bool,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Record {
    /// The trace.
    pub trace: Trace,
    /// Its numbers.
    pub summary: Summary,
    /// Times of the G switches applied.
    pub switch_times: Vec<Real>,
}

/// Indices of the fixed trace columns.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cols {
    pub(crate) t: usize,
    pub(crate) y2c: usize,
    pub(crate) y2: usize,
    pub(crate) y2o: Option<usize>,
    pub(crate) y3c: usize,
    pub(crate) y3: usize,
    pub(crate) q: usize,
    pub(crate) tc: usize,
    pub(crate) y1: usize,
    pub(crate) y1dot: usize,
    pub(crate) gv_y2: usize,
    pub(crate) gv: usize,
    pub(crate) tau: usize,
    pub(crate) rx: usize,
    pub(crate) ry: usize,
    pub(crate) friction: usize,
    pub(crate) cx: usize,
    pub(crate) l: usize,
}

/// The summary's numbers, accumulated row by row (so a run of any length needs none of its
/// trace for them).
#[derive(Clone, Debug)]
pub(crate) struct Stats {
    pub(crate) rows: usize,
    tc_min: Real,
    tc_max: Real,
    peak_tau: Vec<Real>,
    peak_friction: Real,
    min_reaction_y: Real,
    gv_min_abs: Real,
    last_t: Real,
    final_cx: Real,
    /// Per interval between G switches: the number of switches applied before it, and its
    /// numbers (`t_end` is filled in at the end).
    segments: Vec<(usize, SegmentSummary)>,
}

impl Stats {
    pub(crate) fn new(na: usize, switches: usize) -> Self {
        Stats {
            rows: 0,
            tc_min: Real::INFINITY,
            tc_max: 0.0,
            peak_tau: vec![0.0; na],
            peak_friction: 0.0,
            min_reaction_y: Real::INFINITY,
            gv_min_abs: Real::INFINITY,
            last_t: 0.0,
            final_cx: 0.0,
            segments: Vec::with_capacity(switches + 1),
        }
    }

    /// Takes in one recorded row; `switched` is the number of G switches applied so far.
    pub(crate) fn add(&mut self, row: &[Real], c: &Cols, na: usize, switched: usize) {
        self.rows += 1;
        let t = row[c.t];
        let tc = row[c.tc];
        if tc > 0.0 {
            self.tc_min = self.tc_min.min(tc);
            self.tc_max = self.tc_max.max(tc);
        }
        for k in 0..na {
            self.peak_tau[k] = self.peak_tau[k].max(row[c.tau + k].abs());
        }
        self.peak_friction = self.peak_friction.max(row[c.friction]);
        self.min_reaction_y = self.min_reaction_y.min(row[c.ry]);
        let gv = row[c.gv_y2].abs();
        self.gv_min_abs = self.gv_min_abs.min(gv);
        self.last_t = t;
        self.final_cx = row[c.cx];
        let (y1, err) = (row[c.y1], (row[c.y2] - row[c.y2c]).abs());
        let err_o = c.y2o.map(|k| (row[k] - row[c.y2c]).abs());
        match self.segments.last_mut() {
            Some((s, g)) if *s == switched => {
                g.y1_min = g.y1_min.min(y1);
                g.y1_max = g.y1_max.max(y1);
                g.max_tracking_error = g.max_tracking_error.max(err);
                if let (Some(m), Some(e)) = (&mut g.max_tracking_error_without_feedforward, err_o) {
                    *m = m.max(e);
                }
                g.gv_min_abs = g.gv_min_abs.min(gv);
            }
            _ => self.segments.push((
                switched,
                SegmentSummary {
                    t_start: t,
                    t_end: t,
                    y1_min: y1,
                    y1_max: y1,
                    y1_start: y1,
                    max_tracking_error: err,
                    max_tracking_error_without_feedforward: err_o,
                    gv_min_abs: gv,
                },
            )),
        }
    }

    /// The summary of the rows taken in, with the run's other numbers.
    pub(crate) fn summary(&self, switch_times: &[Real], limits: &[Real], friction: Option<Real>) -> Summary {
        let finite_or_zero = |x: Real| if x.is_finite() { x } else { 0.0 };
        let segments = self
            .segments
            .iter()
            .map(|(s, g)| {
                // an interval ends at the next switch, or with the run
                let end = switch_times.get(*s).copied().filter(|e| *e <= self.last_t).unwrap_or(self.last_t);
                SegmentSummary { t_end: end, ..g.clone() }
            })
            .collect();
        let peak_torque = self.peak_tau.iter().fold(0.0, |a: Real, x| a.max(*x));
        Summary {
            actuated_joints: Vec::new(),
            tc_min: finite_or_zero(self.tc_min),
            tc_max: self.tc_max,
            fallen: false,
            fall: None,
            comparison_fall: None,
            peak_torque,
            peak_torque_joint: self.peak_tau.clone(),
            peak_requested_torque: Vec::new(),
            saturated_fraction: Vec::new(),
            effort_limit: limits.to_vec(),
            torque_margin: self
                .peak_tau
                .iter()
                .zip(limits)
                .map(|(p, l)| if l.is_finite() { 1.0 - p / l } else { 1.0 })
                .collect(),
            peak_friction: self.peak_friction,
            min_reaction_y: finite_or_zero(self.min_reaction_y),
            friction_margin: friction.map(|mu| mu - self.peak_friction),
            gv_min_abs: finite_or_zero(self.gv_min_abs),
            final_cx: self.final_cx,
            segments,
            warnings: Vec::new(),
            duration: self.last_t,
            loop_residual: 0.0,
            limit_events: Vec::new(),
            limit_contacts: 0,
            rows: self.rows,
            interrupted: false,
        }
    }
}

/// The recording side of a run: the row layout, the row being recorded, the stored rows and the
/// summary's accumulated numbers.
#[derive(Clone, Debug)]
pub(crate) struct Recorder {
    pub(crate) trace: Trace,
    store: TraceStore,
    /// Of the recorded rows, every `stride`-th is stored ([`TraceStore::Decimated`]).
    stride: usize,
    /// The row being recorded.
    pub(crate) row: Vec<Real>,
    pub(crate) cols: Cols,
    pub(crate) stats: Stats,
}

impl Recorder {
    /// The layout for `model` with the actuated joints `act` (and the `y2o` column with the
    /// comparison), and the store's columns reserved for a run of `steps` steps recorded every
    /// `every` steps, with `switches` G switches.
    pub(crate) fn new(
        model: &Model,
        act: &[usize],
        comparison: bool,
        steps: usize,
        every: usize,
        store: TraceStore,
        switches: usize,
    ) -> Result<Self> {
        let na = act.len();
        let rows = match store {
            TraceStore::Full => steps / every + 2,
            TraceStore::Decimated { max_rows } => {
                if max_rows < 2 {
                    return Err(Error::ExperimentSetting {
                        what: "trace store",
                        reason: format!("keep at least 2 rows, not {max_rows}"),
                    });
                }
                max_rows + 1
            }
            TraceStore::None => 0,
        };
        let mut names: Vec<String> = Vec::new();
        fn add(names: &mut Vec<String>, s: &str) -> usize {
            names.push(s.to_string());
            names.len() - 1
        }
        let t = add(&mut names, "t");
        let y2c = add(&mut names, "y2c");
        let y2 = add(&mut names, "y2");
        let y2o = comparison.then(|| add(&mut names, "y2o"));
        let y3c = add(&mut names, "y3c");
        let y3 = add(&mut names, "y3");
        for k in 2..na {
            names.push(format!("y3c_{k}"));
            names.push(format!("y3_{k}"));
        }
        let joints = model.joint_names_in_order();
        let q = names.len();
        for j in joints {
            names.push(j.clone());
        }
        let tc = add(&mut names, "Tc");
        let y1 = add(&mut names, "Y1");
        let y1dot = add(&mut names, "Y1dot");
        let gv_y2 = add(&mut names, "Gv_y2");
        let gv = names.len();
        for &i in act {
            names.push(format!("Gv_{}", joints[i]));
        }
        let tau = names.len();
        for &i in act {
            names.push(format!("tau_{}", joints[i]));
        }
        let rx = add(&mut names, "reaction_x");
        let ry = add(&mut names, "reaction_y");
        let friction = add(&mut names, "friction");
        let cx = add(&mut names, "c_x");
        let l = add(&mut names, "L");
        let cols =
            Cols { t, y2c, y2, y2o, y3c, y3, q, tc, y1, y1dot, gv_y2, gv, tau, rx, ry, friction, cx, l };
        let mut columns: Vec<Vec<Real>> = Vec::with_capacity(names.len());
        for _ in &names {
            let mut c = Vec::new();
            // a whole run's rows may not fit in memory: say so instead of aborting
            c.try_reserve_exact(rows).map_err(|_| Error::ExperimentSetting {
                what: "trace",
                reason: format!(
                    "keeping all {rows} rows of {} columns in memory needs {:.1} GB; record fewer rows (record_every) or keep a decimated trace",
                    names.len(),
                    (rows * names.len() * 8) as Real / 1e9
                ),
            })?;
            columns.push(c);
        }
        let row = vec![0.0; names.len()];
        Ok(Recorder {
            trace: Trace { names, columns },
            store,
            stride: 1,
            row,
            cols,
            stats: Stats::new(na, switches),
        })
    }

    /// Takes the row just recorded into the summary and the stored trace (steps 2 and 3 of the
    /// module's listing); `switched` is the number of G switches applied so far. `last`: the
    /// run's final row, which a decimated store keeps whatever the spacing.
    pub(crate) fn commit(&mut self, last: bool, na: usize, switched: usize) {
        self.stats.add(&self.row, &self.cols, na, switched);
        let seen = self.stats.rows - 1;
        let columns = &mut self.trace.columns;
        let push = |columns: &mut Vec<Vec<Real>>, row: &[Real]| {
            for (col, x) in columns.iter_mut().zip(row) {
                col.push(*x);
            }
        };
        match self.store {
            TraceStore::None => {}
            TraceStore::Full => push(columns, &self.row),
            TraceStore::Decimated { max_rows } => {
                if !(last || seen.is_multiple_of(self.stride)) {
                    return;
                }
                if columns[0].len() >= max_rows {
                    // keep the rows at even positions: the spacing doubles
                    for col in columns.iter_mut() {
                        let mut k = 0;
                        col.retain(|_| {
                            k += 1;
                            (k - 1) % 2 == 0
                        });
                    }
                    self.stride *= 2;
                    if !(last || seen.is_multiple_of(self.stride)) {
                        return;
                    }
                }
                push(columns, &self.row);
            }
        }
    }
}

/// The column of a trace restricted to `t in [t0, t1]`.
pub fn window<'a>(trace: &'a Trace, name: &str, t0: Real, t1: Real) -> impl Iterator<Item = Real> + 'a {
    let t = trace.column("t").unwrap_or(&[]);
    let c = trace.column(name).unwrap_or(&[]);
    t.iter().zip(c).filter(move |(t, _)| **t >= t0 && **t <= t1).map(|(_, x)| *x)
}
