//! `planar atlas`: balance-ability atlases from spec files, written as a CSV of every sample,
//! a summary JSON and heat maps, in one run or in shards that a merge joins.
//!
//! 1. [`spec`] reads and checks the spec (nothing is created before it is valid);
//! 2. [`run_rows`] evaluates the samples of a shard on rayon's threads (sample `i` is a pure
//!    function of the spec and `i`, so the rows do not depend on the shard or thread count);
//! 3. [`write_outputs`] writes `atlas.csv`, `summary.json` and, for a whole atlas, the
//!    per-design statistics and the PNGs;
//! 4. [`merge`] reads the shards' directories, checks that they come from one spec and cover
//!    every sample once, and writes what a one-shot run writes.
//!
//! Every number in the CSV is printed in Rust's shortest round-trip form, so a merge parses the
//! shards' rows back to the same bits.

pub mod plot;
pub mod spec;
pub mod sweep;

use crate::balance::atlas::{Atlas, Layout, Status, design_stats, pareto_front};
use crate::multibody::Real;
use crate::output::OutputDir;
use serde_json::{Value, json};
use spec::AtlasSpec;
use std::io::Write;
use std::ops::Range;
use std::path::Path;

/// The files an atlas run owns in its output directory.
pub const OUTPUT_NAMES: [&str; 6] =
    ["atlas.csv", "summary.json", "tc.png", "gv_y2.png", "bad_poses.png", "pareto.png"];

/// The 64-bit FNV-1a hash of a text (the shards of one spec carry the same).
pub fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Evaluates the samples `range` of `atlas` with `threads` threads (0: rayon's default);
/// `progress` is told how many samples each chunk finished.
pub fn run_rows(
    atlas: &Atlas,
    range: Range<usize>,
    threads: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Real>, String> {
    let w = atlas.layout().width();
    let mut rows = vec![0.0; range.len() * w];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
    pool.install(|| atlas.evaluate_range(range, &mut rows, progress));
    Ok(rows)
}

/// Writes the CSV of `rows` (of `atlas`, in index order): the status and the best joint by
/// name, every other value as a number.
pub fn write_csv<W: Write>(atlas: &Atlas, rows: &[Real], mut w: W) -> std::io::Result<()> {
    use rayon::prelude::*;
    let lay = atlas.layout();
    let names = atlas.column_names();
    writeln!(w, "{}", names.join(","))?;
    let joints = atlas.designs()[0].system.model().joint_names_in_order();
    // formatting the numbers costs more than computing them: blocks of rows are formatted on
    // rayon's threads and written in order
    const BLOCK: usize = 4096;
    let format = |block: &[Real]| {
        use std::fmt::Write as _;
        let mut text = String::with_capacity(block.len() * 20);
        for r in block.chunks(lay.width()) {
            for (c, v) in r.iter().enumerate() {
                if c > 0 {
                    text.push(',');
                }
                if c == Layout::STATUS {
                    text.push_str(Status::from_code(*v).unwrap_or(Status::Failed).name());
                } else if c == lay.best_joint() {
                    text.push_str(&joints[1 + *v as usize]);
                } else {
                    let _ = write!(text, "{v}");
                }
            }
            text.push('\n');
        }
        text
    };
    for group in rows.chunks(64 * BLOCK * lay.width()) {
        let texts: Vec<String> = group.par_chunks(BLOCK * lay.width()).map(format).collect();
        for t in texts {
            w.write_all(t.as_bytes())?;
        }
    }
    Ok(())
}

/// Parses the rows of an `atlas.csv` of `atlas` (the inverse of [`write_csv`]).
pub fn read_csv(atlas: &Atlas, text: &str, file: &str) -> Result<Vec<Real>, String> {
    let lay = atlas.layout();
    let names = atlas.column_names();
    let joints = atlas.designs()[0].system.model().joint_names_in_order();
    let mut lines = text.lines();
    if lines.next() != Some(names.join(",").as_str()) {
        return Err(format!("{file}: line 1: the header is not this spec's columns"));
    }
    let mut rows = Vec::new();
    for (k, l) in lines.enumerate() {
        let bad = |what: &str| format!("{file}: line {}: {what}", k + 2);
        let fields: Vec<&str> = l.split(',').collect();
        if fields.len() != lay.width() {
            return Err(bad(&format!("expected {} values, got {}", lay.width(), fields.len())));
        }
        for (c, f) in fields.iter().enumerate() {
            let v = if c == Layout::STATUS {
                Status::from_name(f).ok_or_else(|| bad(&format!("unknown status `{f}`")))?.code()
            } else if c == lay.best_joint() {
                let j = joints[1..]
                    .iter()
                    .position(|j| j == f)
                    .ok_or_else(|| bad(&format!("unknown joint `{f}`")))?;
                j as Real
            } else {
                let v: Real = f.parse().map_err(|_| bad(&format!("`{f}` is not a number")))?;
                if !v.is_finite() {
                    return Err(bad(&format!("`{f}` is not finite")));
                }
                v
            };
            rows.push(v);
        }
    }
    Ok(rows)
}

/// The summary of a run of `spec` over the samples `range` (the whole atlas: with the
/// per-design statistics and the Pareto set).
pub fn summary(spec: &AtlasSpec, spec_dir: &Path, range: &Range<usize>, rows: &[Real]) -> Value {
    let atlas = &spec.atlas;
    let lay = atlas.layout();
    let whole = range.start == 0 && range.end == atlas.len();
    let model = atlas.designs()[0].system.model();
    let joints = model.joint_names_in_order();
    let mut counts = [0usize; 4];
    for r in rows.chunks(lay.width()) {
        let s = Status::from_code(r[Layout::STATUS]).unwrap_or(Status::Failed);
        counts[Status::ALL.iter().position(|x| *x == s).unwrap_or(3)] += 1;
    }
    let status: serde_json::Map<String, Value> =
        Status::ALL.iter().zip(counts).map(|(s, c)| (s.name().to_string(), json!(c))).collect();
    let mut v = json!({
        "name": spec.name,
        "spec_hash": format!("{:016x}", fnv1a(&spec.text)),
        "spec_text": spec.text,
        "spec_dir": spec_dir.display().to_string(),
        "samples": atlas.len(),
        "poses": atlas.poses(),
        "range": [range.start, range.end],
        "joints": joints,
        "support": atlas.designs()[0].system.support_joint(),
        "sampled": atlas.sampling().axes().iter().map(|a| a.joint.clone()).collect::<Vec<_>>(),
        "bad_gv": atlas.bad_gv(),
        "status": status,
        "designs": atlas.designs().iter().map(|d| d.name.clone()).collect::<Vec<_>>(),
    });
    if whole {
        let stats = design_stats(lay, rows, atlas.designs().len(), atlas.poses());
        let per: Vec<Value> = stats
            .iter()
            .map(|s| {
                let d = &atlas.designs()[s.design];
                let best: serde_json::Map<String, Value> = joints[1..]
                    .iter()
                    .zip(&s.best_joint_counts)
                    .map(|(j, c)| (j.clone(), json!(c)))
                    .collect();
                json!({
                    "name": d.name,
                    "mass": d.mass(),
                    "tc": {"min": s.tc.min, "median": s.tc.median, "max": s.tc.max},
                    "gv_y2_abs": {"min": s.gv_y2.min, "median": s.gv_y2.median, "max": s.gv_y2.max},
                    "bad_y2_fraction": s.bad_y2_fraction,
                    "ground_fraction": s.ground_fraction,
                    "bad_fraction": s.bad_fraction,
                    "best_joint": best,
                })
            })
            .collect();
        let front: Vec<String> = pareto_front(&pareto_objectives(atlas, &stats))
            .into_iter()
            .map(|i| atlas.designs()[i].name.clone())
            .collect();
        v["design_stats"] = json!(per);
        v["pareto"] =
            json!({"objectives": ["max median |Gv(y2)|", "max median Tc", "min mass"], "designs": front});
    }
    v
}

/// Writes a run's outputs into `dir` (created and locked here): the CSV and the summary, and
/// for a whole atlas the heat maps when the spec asks for them. Returns the files written.
pub fn write_outputs(
    spec: &AtlasSpec,
    spec_dir: &Path,
    range: &Range<usize>,
    rows: &[Real],
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>, String> {
    let out = OutputDir::open(dir, &OUTPUT_NAMES).map_err(|e| e.to_string())?;
    let mut written = Vec::new();
    let mut f = out.file("atlas.csv").map_err(|e| e.to_string())?;
    write_csv(&spec.atlas, rows, f.writer()).map_err(|e| format!("{}: {e}", f.target().display()))?;
    written.push(f.commit().map_err(|e| e.to_string())?);
    let s = summary(spec, spec_dir, range, rows);
    let mut f = out.file("summary.json").map_err(|e| e.to_string())?;
    let text = serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?;
    writeln!(f.writer(), "{text}").map_err(|e| format!("{}: {e}", f.target().display()))?;
    written.push(f.commit().map_err(|e| e.to_string())?);
    let whole = range.start == 0 && range.end == spec.atlas.len();
    if whole && spec.plots {
        for (name, quantity) in plot::MAPS {
            let p = out
                .write_with(name, |path| plot::heat_map(&spec.atlas, rows, quantity, path))
                .map_err(|e| e.to_string())?;
            written.push(p);
        }
        let atlas = &spec.atlas;
        let stats = design_stats(atlas.layout(), rows, atlas.designs().len(), atlas.poses());
        let names: Vec<String> = atlas.designs().iter().map(|d| d.name.clone()).collect();
        let points: Vec<(Real, Real)> = stats.iter().map(|s| (s.gv_y2.median, s.tc.median)).collect();
        let front = pareto_front(&pareto_objectives(atlas, &stats));
        let p = out
            .write_with("pareto.png", |path| plot::pareto_view(&names, &points, &front, path))
            .map_err(|e| e.to_string())?;
        written.push(p);
    }
    Ok(written)
}

/// The objectives of the Pareto set, larger is better: median |Gv(y2)|, median Tc (slower
/// toppling), minus the mass.
fn pareto_objectives(atlas: &Atlas, stats: &[crate::balance::atlas::DesignStats]) -> Vec<Vec<Real>> {
    stats.iter().map(|s| vec![s.gv_y2.median, s.tc.median, -atlas.designs()[s.design].mass()]).collect()
}

/// One shard's directory, read back.
struct Shard {
    dir: String,
    range: Range<usize>,
    rows: Vec<Real>,
}

/// Merges the shard directories `dirs` of one spec (an atlas or a sweep) into `out`: the same
/// files as a one-shot run of the spec. Fails (creating nothing) when the shards come from different specs, overlap
/// or leave samples out.
pub fn merge(dirs: &[&Path], out: &Path) -> Result<MergeResult, String> {
    if dirs.is_empty() {
        return Err("name the shard directories to merge".into());
    }
    crate::output::check_dir(out).map_err(|e| e.to_string())?;
    let first = dirs[0].join("summary.json");
    let kind = std::fs::read_to_string(&first)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .and_then(|v| v["kind"].as_str().map(String::from));
    if kind.as_deref() == Some("sweep") {
        return merge_sweep(dirs, out).map(MergeResult::Sweep);
    }
    let mut spec: Option<(AtlasSpec, String, String)> = None;
    let mut shards = Vec::new();
    for d in dirs {
        let read = |name: &str| {
            let p = d.join(name);
            std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))
        };
        let range = shard_header(d, &mut spec, |text, file, dir| {
            let sp = AtlasSpec::parse(text, file, dir).map_err(|e| e.to_string())?;
            let hashed = fnv1a(&sp.text);
            Ok((sp, hashed))
        })?;
        let atlas = &spec.as_ref().expect("set").0.atlas;
        let csv_path = d.join("atlas.csv").display().to_string();
        let rows = read_csv(atlas, &read("atlas.csv")?, &csv_path)?;
        let w = atlas.layout().width();
        if range.end < range.start || range.end > atlas.len() || rows.len() != range.len() * w {
            return Err(format!("{csv_path}: {} rows for the range {range:?}", rows.len() / w));
        }
        for (j, r) in rows.chunks(w).enumerate() {
            if r[Layout::INDEX] != (range.start + j) as Real {
                return Err(format!(
                    "{csv_path}: line {}: sample {} where {} belongs",
                    j + 2,
                    r[0],
                    range.start + j
                ));
            }
        }
        shards.push(Shard { dir: d.display().to_string(), range, rows });
    }
    let (spec, _, spec_dir) = spec.expect("at least one shard");
    shards.sort_by_key(|s| s.range.start);
    let mut next = 0;
    for s in &shards {
        if s.range.start != next {
            return Err(if s.range.start < next {
                format!("{}: samples {:?} overlap another shard's", s.dir, s.range)
            } else {
                format!("samples {next}..{} are in no shard", s.range.start)
            });
        }
        next = s.range.end;
    }
    if next != spec.atlas.len() {
        return Err(format!("samples {next}..{} are in no shard", spec.atlas.len()));
    }
    let rows: Vec<Real> = shards.into_iter().flat_map(|s| s.rows).collect();
    let written = write_outputs(&spec, Path::new(&spec_dir), &(0..spec.atlas.len()), &rows, out)?;
    Ok(MergeResult::Atlas(Box::new(spec), written))
}

/// What a merge wrote.
#[derive(Debug)]
pub enum MergeResult {
    /// An atlas of poses: its spec and files.
    Atlas(Box<AtlasSpec>, Vec<std::path::PathBuf>),
    /// A sweep's files.
    Sweep(Vec<std::path::PathBuf>),
}

/// The files a sweep owns in its output directory.
pub const SWEEP_OUTPUT_NAMES: [&str; 3] = ["sweep.csv", "summary.json", "fall_map.png"];

/// Writes a sweep's outputs for the runs `range` into `dir`: `sweep.csv` and `summary.json`,
/// and for the whole sweep `fall_map.png`.
pub fn write_sweep(
    spec: &sweep::SweepSpec,
    spec_dir: &Path,
    range: &Range<usize>,
    rows: &[Vec<Real>],
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>, String> {
    let out = OutputDir::open(dir, &SWEEP_OUTPUT_NAMES).map_err(|e| e.to_string())?;
    let mut written = Vec::new();
    let mut f = out.file("sweep.csv").map_err(|e| e.to_string())?;
    let mut text = sweep_header(spec) + "\n";
    for (i, r) in range.clone().zip(rows) {
        text.push_str(&i.to_string());
        for v in r {
            text.push_str(&format!(",{v}"));
        }
        text.push('\n');
    }
    f.writer().write_all(text.as_bytes()).map_err(|e| format!("{}: {e}", f.target().display()))?;
    written.push(f.commit().map_err(|e| e.to_string())?);
    let nk = spec.keys.len();
    let fell = rows.iter().filter(|r| r[nk] != 0.0).count();
    let first_fall = range
        .clone()
        .zip(rows)
        .filter(|(_, r)| r[nk] != 0.0)
        .map(|(i, r)| json!({"run": i, "fall_time": r[nk + 1]}))
        .next();
    let mut s = json!({
        "kind": "sweep",
        "name": spec.name,
        "spec_hash": format!("{:016x}", fnv1a(&spec.text)),
        "spec_text": spec.text,
        "spec_dir": spec_dir.display().to_string(),
        "keys": spec.keys,
        "values": spec.values,
        "runs": spec.runs.len(),
        "range": [range.start, range.end],
        "fell": fell,
        "balanced": rows.len() - fell,
    });
    if let Some(f) = first_fall {
        s["first_fall"] = f;
    }
    let mut f = out.file("summary.json").map_err(|e| e.to_string())?;
    let t = serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?;
    writeln!(f.writer(), "{t}").map_err(|e| format!("{}: {e}", f.target().display()))?;
    written.push(f.commit().map_err(|e| e.to_string())?);
    if range.start == 0 && range.end == spec.runs.len() {
        let sampling = spec.sampling();
        let p = out
            .write_with("fall_map.png", |path| plot::fall_map(&sampling, rows, path))
            .map_err(|e| e.to_string())?;
        written.push(p);
    }
    Ok(written)
}

fn sweep_header(spec: &sweep::SweepSpec) -> String {
    let mut names: Vec<String> = vec!["run".into()];
    names.extend(spec.keys.iter().cloned());
    names.extend(sweep::ROW_NAMES.iter().map(|s| s.to_string()));
    names.join(",")
}

/// A shard's `summary.json` in directory `d`: its sample range, with the spec it was run from,
/// parsed by `parse` from the first shard read (and checked against its hash) into `spec` as
/// (spec, hash, spec directory); a later shard must carry the same hash.
fn shard_header<S>(
    d: &Path,
    spec: &mut Option<(S, String, String)>,
    parse: impl Fn(&str, &str, &Path) -> Result<(S, u64), String>,
) -> Result<Range<usize>, String> {
    let p = d.join("summary.json");
    let summary_path = p.display().to_string();
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{summary_path}: {e}"))?;
    let s: Value = serde_json::from_str(&text).map_err(|e| format!("{summary_path}: {e}"))?;
    let field = |k: &str| s.get(k).ok_or_else(|| format!("{summary_path}: no `{k}`"));
    let text =
        field("spec_text")?.as_str().ok_or_else(|| format!("{summary_path}: `spec_text` is not text"))?;
    let spec_dir = field("spec_dir")?.as_str().unwrap_or("").to_string();
    let hash = field("spec_hash")?.as_str().unwrap_or("").to_string();
    let range = field("range")?
        .as_array()
        .and_then(|a| Some(a.first()?.as_u64()? as usize..a.get(1)?.as_u64()? as usize))
        .ok_or_else(|| format!("{summary_path}: `range` is not [start, end]"))?;
    match spec {
        None => {
            let (sp, hashed) = parse(text, &summary_path, Path::new(&spec_dir))?;
            if format!("{hashed:016x}") != hash {
                return Err(format!("{summary_path}: `spec_hash` is not the hash of `spec_text`"));
            }
            *spec = Some((sp, hash, spec_dir));
        }
        Some((_, h, _)) if *h != hash => {
            return Err(format!("{}: a shard of another spec (hash {hash}, expected {h})", d.display()));
        }
        Some(_) => {}
    }
    Ok(range)
}

/// Merges the shard directories of one sweep (see [`merge`]): the same files as a one-shot run.
fn merge_sweep(dirs: &[&Path], out: &Path) -> Result<Vec<std::path::PathBuf>, String> {
    let mut spec: Option<(sweep::SweepSpec, String, String)> = None;
    let mut shards: Vec<(String, Range<usize>, Vec<Vec<Real>>)> = Vec::new();
    for d in dirs {
        let read = |name: &str| {
            let p = d.join(name);
            std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))
        };
        let range = shard_header(d, &mut spec, |text, file, dir| {
            let sw = sweep::SweepSpec::parse(text, file, dir).map_err(|e| e.to_string())?;
            let hashed = fnv1a(&sw.text);
            Ok((sw, hashed))
        })?;
        let sw = &spec.as_ref().expect("set").0;
        let csv = d.join("sweep.csv").display().to_string();
        let body = read("sweep.csv")?;
        let mut lines = body.lines();
        if lines.next() != Some(sweep_header(sw).as_str()) {
            return Err(format!("{csv}: line 1: the header is not this sweep's columns"));
        }
        let mut rows = Vec::new();
        for (k, l) in lines.enumerate() {
            let v: Vec<Real> = l
                .split(',')
                .map(|f| f.parse::<Real>().ok().filter(|x| x.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| format!("{csv}: line {}: not finite numbers", k + 2))?;
            if v.len() != 1 + sw.keys.len() + sweep::ROW_NAMES.len() || v[0] != (range.start + k) as Real {
                return Err(format!("{csv}: line {}: not run {} of this sweep", k + 2, range.start + k));
            }
            rows.push(v[1..].to_vec());
        }
        if range.end > sw.runs.len() || rows.len() != range.len() {
            return Err(format!("{csv}: {} rows for the range {range:?}", rows.len()));
        }
        shards.push((d.display().to_string(), range, rows));
    }
    let (sw, _, spec_dir) = spec.expect("at least one shard");
    shards.sort_by_key(|s| s.1.start);
    let mut next = 0;
    for (dir, r, _) in &shards {
        if r.start != next {
            return Err(if r.start < next {
                format!("{dir}: runs {r:?} overlap another shard's")
            } else {
                format!("runs {next}..{} are in no shard", r.start)
            });
        }
        next = r.end;
    }
    if next != sw.runs.len() {
        return Err(format!("runs {next}..{} are in no shard", sw.runs.len()));
    }
    let rows: Vec<Vec<Real>> = shards.into_iter().flat_map(|s| s.2).collect();
    write_sweep(&sw, Path::new(&spec_dir), &(0..sw.runs.len()), &rows, out)
}
