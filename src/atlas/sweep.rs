//! Experiment sweeps: a closed-loop scenario run over a grid of values of its keys, one summary
//! row per run and a fall / no-fall map.
//!
//! ```toml
//! name = "gain against command"
//! [scenario]
//! file = "gv_near_zero.toml"           # relative to this file
//! [[sweep.axis]]
//! key = "controller.p"                 # any numeric key of the scenario
//! values = [5.0, 7.0, 9.0]
//! [[sweep.axis]]
//! key = "commands.y3[0].segment[0].to" # tables of arrays by index
//! lo = 1.0
//! hi = 3.0
//! count = 5
//! ```
//!
//! 1. every point's scenario is the base file's TOML with the point's values set at their keys
//!    (a missing table or key is created; `name[0]` of a missing list makes a list of one), read
//!    by the scenario parser, so a value it refuses is an error naming the sweep axis, the
//!    scenario's key and the point, before any run starts;
//! 2. the runs go over rayon's threads without a trace in memory and without the comparison
//!    run; run `i` is the grid point `i` (the first axis fastest), whatever the thread count, so
//!    a sweep shards and merges as an atlas does;
//! 3. `sweep.csv`: the axis values, `fell`, `fall_time` (the duration when it did not fall),
//!    `max_tracking_error`, `peak_torque`, `peak_friction`, `gv_min_abs`; `summary.json`;
//!    `fall_map.png`.

use crate::balance::atlas::{Axis, Sampling};
use crate::balance::experiment::{Experiment, ExperimentSpec, TraceStore};
use crate::multibody::Real;
use crate::scenario::{Ctx, MAX_SCENARIO_BYTES, Scenario, ScenarioError, parse_error, read_capped};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct Raw {
    name: Option<String>,
    scenario: RawScenario,
    sweep: RawSweep,
    #[serde(default)]
    output: RawOutput,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    file: PathBuf,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    axis: Vec<RawAxis>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    key: String,
    values: Option<Vec<Real>>,
    lo: Option<Real>,
    hi: Option<Real>,
    count: Option<usize>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    dir: Option<PathBuf>,
}

/// The most runs of a sweep.
pub const MAX_RUNS: usize = 1 << 20;

/// A parsed, checked sweep: the experiments of every point, ready to run.
#[derive(Clone, Debug)]
pub struct SweepSpec {
    /// Its name.
    pub name: String,
    /// The swept keys.
    pub keys: Vec<String>,
    /// The values of each axis.
    pub values: Vec<Vec<Real>>,
    /// The experiment of each point (grid order, the first axis fastest).
    pub runs: Vec<ExperimentSpec>,
    /// Output directory.
    pub dir: Option<PathBuf>,
    /// The spec's text, which the shards of one sweep share (their summaries carry its hash).
    pub text: String,
}

/// Whether a spec text is a sweep (it has a `[scenario]` table).
pub fn is_sweep(text: &str) -> bool {
    text.parse::<toml::Table>().is_ok_and(|t| t.contains_key("scenario"))
}

impl SweepSpec {
    /// Reads a sweep spec file; the scenario file is relative to its directory.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let (text, file, base) = super::spec::read_spec(path)?;
        Self::parse(&text, &file, &base)
    }

    /// Parses a sweep spec; `file` names it in errors, `dir` is where relative paths start.
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Self, ScenarioError> {
        let raw: Raw = toml::from_str(text).map_err(|e| parse_error(text, file, &e))?;
        let cx = Ctx { text, file, base: dir };
        let path = dir.join(&raw.scenario.file);
        let base_text =
            read_capped(&path, MAX_SCENARIO_BYTES).map_err(|e| cx.invalid("scenario.file", e.to_string()))?;
        let base: toml::Table = base_text.parse().map_err(|e: toml::de::Error| {
            cx.invalid("scenario.file", parse_error(&base_text, &path.display().to_string(), &e).to_string())
        })?;
        if raw.sweep.axis.is_empty() {
            return Err(cx.invalid("sweep.axis", "name at least one key to sweep"));
        }
        let mut keys = Vec::new();
        let mut values = Vec::new();
        let mut total: usize = 1;
        for (k, a) in raw.sweep.axis.iter().enumerate() {
            let key = format!("sweep.axis[{k}]");
            let v = match (&a.values, a.lo, a.hi, a.count) {
                (Some(v), None, None, None) if !v.is_empty() => v.clone(),
                (None, Some(lo), Some(hi), Some(count)) if count >= 1 => {
                    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                        return Err(
                            cx.invalid(&format!("{key}.hi"), "the bounds must be finite with lo <= hi")
                        );
                    }
                    let ax = Axis { joint: a.key.clone(), index: 0, lo, hi, count };
                    (0..count).map(|j| crate::balance::atlas::sampling::grid_value(&ax, j)).collect()
                }
                _ => return Err(cx.invalid(&key, "give values = [...], or lo, hi and a positive count")),
            };
            if v.iter().any(|x| !x.is_finite()) {
                return Err(cx.invalid(&format!("{key}.values"), "values must be finite"));
            }
            if keys.contains(&a.key) {
                return Err(cx.invalid(&format!("{key}.key"), format!("`{}` is swept twice", a.key)));
            }
            total = total.saturating_mul(v.len());
            keys.push(a.key.clone());
            values.push(v);
        }
        if total > MAX_RUNS {
            return Err(cx.invalid("sweep.axis", format!("{total} runs; at most {MAX_RUNS}")));
        }
        let scenario_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut runs = Vec::with_capacity(total);
        let mut point = vec![0.0; keys.len()];
        for i in 0..total {
            grid_point(&values, i, &mut point);
            let mut t = base.clone();
            for (k, (key, v)) in keys.iter().zip(&point).enumerate() {
                set_key(&mut t, key, *v).map_err(|reason| {
                    cx.invalid(&format!("sweep.axis[{k}].key"), format!("`{key}`: {reason}"))
                })?;
            }
            let text = toml::to_string(&t).map_err(|e| cx.invalid("scenario.file", e.to_string()))?;
            let at =
                keys.iter().zip(&point).map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ");
            let sc = Scenario::from_str_in(&text, &raw.scenario.file.display().to_string(), &scenario_dir)
                .map_err(|e| {
                    // the scenario's key at this point, on the line of the axis whose key it is
                    let (inner, reason) = match &e {
                        ScenarioError::Invalid { key, reason, .. } => {
                            (key.clone(), format!("key `{key}`: {reason}"))
                        }
                        other => (String::new(), other.to_string()),
                    };
                    let k = keys
                        .iter()
                        .position(|k| inner.starts_with(k.split('[').next().unwrap_or(k)))
                        .unwrap_or(0);
                    let field = if raw.sweep.axis[k].values.is_some() { "values" } else { "lo" };
                    cx.invalid(
                        &format!("sweep.axis[{k}].{field}"),
                        format!("{}: {reason}", raw.scenario.file.display()).replacen(
                            ": ",
                            &format!(" at {at}: "),
                            1,
                        ),
                    )
                })?;
            let mut spec = sc.spec;
            spec.compare_without_feedforward = false;
            runs.push(spec);
        }
        Ok(SweepSpec {
            name: raw.name.unwrap_or_else(|| "sweep".into()),
            keys,
            values,
            runs,
            dir: raw.output.dir,
            text: text.to_string(),
        })
    }

    /// The sampling of the sweep's grid (for the map).
    pub fn sampling(&self) -> Sampling {
        let axes = self
            .values
            .iter()
            .zip(&self.keys)
            .map(|(v, k)| Axis {
                joint: k.clone(),
                index: 0,
                lo: v.iter().copied().fold(Real::INFINITY, Real::min),
                hi: v.iter().copied().fold(Real::NEG_INFINITY, Real::max),
                count: v.len(),
            })
            .collect();
        Sampling::Grid { axes }
    }
}

/// The values of grid point `i`, the first axis fastest.
fn grid_point(values: &[Vec<Real>], i: usize, out: &mut [Real]) {
    let mut rest = i;
    for (v, o) in values.iter().zip(out.iter_mut()) {
        *o = v[rest % v.len()];
        rest /= v.len();
    }
}

/// Sets `key` (`a.b[0].c`) in a TOML table to `v`, creating missing tables and keys.
fn set_key(t: &mut toml::Table, key: &str, v: Real) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur: &mut toml::Table = t;
    for (n, part) in parts.iter().enumerate() {
        let last = n + 1 == parts.len();
        let (name, index) = match part.find('[') {
            Some(b) if part.ends_with(']') => {
                let i: usize =
                    part[b + 1..part.len() - 1].parse().map_err(|_| format!("bad index in `{part}`"))?;
                (&part[..b], Some(i))
            }
            Some(_) => return Err(format!("bad index in `{part}`")),
            None => (*part, None),
        };
        if name.is_empty() {
            return Err("empty key".into());
        }
        let entry = cur.entry(name.to_string());
        let slot: &mut toml::Value = match index {
            None if last => {
                *entry.or_insert(toml::Value::Float(v)) = toml::Value::Float(v);
                return Ok(());
            }
            None => entry.or_insert_with(|| toml::Value::Table(toml::Table::new())),
            Some(i) => {
                let arr = entry.or_insert_with(|| toml::Value::Array(Vec::new()));
                let Some(a) = arr.as_array_mut() else { return Err(format!("`{name}` is not a list")) };
                if i == a.len() && i == 0 {
                    a.push(if last { toml::Value::Float(v) } else { toml::Value::Table(toml::Table::new()) });
                }
                let len = a.len();
                let item = a.get_mut(i).ok_or_else(|| format!("`{name}` has {len} entries, no [{i}]"))?;
                if last {
                    *item = toml::Value::Float(v);
                    return Ok(());
                }
                item
            }
        };
        cur = slot.as_table_mut().ok_or_else(|| format!("`{name}` is not a table"))?;
    }
    Ok(())
}

/// One run's summary row: the axis values, then [`ROW_NAMES`].
pub const ROW_NAMES: [&str; 6] =
    ["fell", "fall_time", "max_tracking_error", "peak_torque", "peak_friction", "gv_min_abs"];

/// Runs point `i` of the sweep: its row of [`ROW_NAMES`] values (every value finite).
pub fn run_point(spec: &SweepSpec, i: usize) -> Result<[Real; 6], String> {
    let mut e = Experiment::with_store(spec.runs[i].clone(), TraceStore::None).map_err(|e| e.to_string())?;
    e.run();
    let s = e.finish().summary;
    let track = s.segments.iter().map(|g| g.max_tracking_error).fold(0.0, Real::max);
    let row = [
        if s.fallen { 1.0 } else { 0.0 },
        s.fall.as_ref().map_or(s.duration, |f| f.t),
        track,
        s.peak_torque,
        s.peak_friction,
        s.gv_min_abs,
    ];
    Ok(row.map(|x| if x.is_finite() { x } else { 0.0 }))
}

/// Runs the points `range` on rayon's threads (`threads`, 0 for all cores): rows of the axis
/// values and [`ROW_NAMES`].
pub fn run_range(
    spec: &SweepSpec,
    range: std::ops::Range<usize>,
    threads: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Vec<Real>>, String> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
    pool.install(|| {
        range
            .into_par_iter()
            .map(|i| {
                let mut p = vec![0.0; spec.keys.len()];
                grid_point(&spec.values, i, &mut p);
                let r = run_point(spec, i)?;
                progress(1);
                p.extend_from_slice(&r);
                Ok(p)
            })
            .collect()
    })
}

/// Runs every point (see [`run_range`]).
pub fn run_all(
    spec: &SweepSpec,
    threads: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Vec<Real>>, String> {
    run_range(spec, 0..spec.runs.len(), threads, progress)
}
