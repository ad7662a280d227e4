//! `planar atlas`: a balance-ability atlas from a spec file, whole or one shard of it, and the
//! merge of shards.
//!
//! ```text
//! planar atlas SPEC.toml [--out DIR] [--shard K/N] [--threads T]
//! planar atlas merge DIR... --out DIR
//! ```
//!
//! The spec is read and checked, and the output directory checked, before anything is created;
//! a shard writes its rows and a summary that a merge reads back (see `docs/atlas.md`).

use indicatif::{ProgressBar, ProgressStyle};
use planar::atlas::spec::AtlasSpec;
use planar::output::check_dir;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Arguments of `planar atlas`.
#[derive(clap::Args, Debug, Default)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    /// Merge shards instead of running a spec.
    #[command(subcommand)]
    pub merge: Option<Merge>,
    /// The atlas spec (TOML).
    pub spec: Option<PathBuf>,
    /// Output directory (default: the spec's output.dir, else results/<spec name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Compute shard K of N (1-based): a contiguous part of the samples.
    #[arg(long)]
    pub shard: Option<String>,
    /// Number of threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `planar atlas merge`.
#[derive(clap::Subcommand, Debug)]
pub enum Merge {
    /// Merge the output directories of the shards of one spec into one atlas.
    Merge {
        /// The shards' output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory of the merged atlas.
        #[arg(long, required = true)]
        out: PathBuf,
    },
}

/// The most memory a run's rows may take (bytes); a larger atlas runs in shards.
pub const MAX_ROWS_BYTES: f64 = 4e9;

/// `K/N` with `1 <= K <= N`.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard: expected K/N with 1 <= K <= N, got `{s}`");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Runs the subcommand.
pub fn run(args: Args) -> super::CliResult {
    if let Some(Merge::Merge { dirs, out }) = &args.merge {
        let dirs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
        let written = match planar::atlas::merge(&dirs, out)? {
            planar::atlas::MergeResult::Atlas(spec, written) => {
                crate::say!("merged {} shards of `{}`: {} samples", dirs.len(), spec.name, spec.atlas.len());
                written
            }
            planar::atlas::MergeResult::Sweep(written) => {
                crate::say!("merged {} shards of a sweep", dirs.len());
                written
            }
        };
        for p in written {
            crate::say!("wrote {}", p.display());
        }
        return Ok(());
    }
    let Some(path) = &args.spec else {
        return Err("give an atlas spec file, or `merge DIR... --out DIR`".into());
    };
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if std::fs::read_to_string(path).is_ok_and(|t| planar::atlas::sweep::is_sweep(&t)) {
        return run_sweep(path, &args, shard.unwrap_or((1, 1)));
    }
    let spec = AtlasSpec::from_file(path).map_err(|e| e.to_string())?;
    let dir = out_dir(args.out.as_ref(), spec.dir.as_ref(), &spec.name);
    check_dir(&dir).map_err(|e| e.to_string())?;
    let (k, n) = shard.unwrap_or((1, 1));
    let range = spec.atlas.shard(k, n).map_err(|e| e.to_string())?;
    let bytes = range.len() as f64 * spec.atlas.layout().width() as f64 * 8.0;
    if bytes > MAX_ROWS_BYTES {
        return Err(format!(
            "{} samples hold {:.1} GB of rows; at most {:.0} GB a run: split it with --shard K/N",
            range.len(),
            bytes / 1e9,
            MAX_ROWS_BYTES / 1e9
        ));
    }
    let spec_dir = spec_dir(path);
    let bar = progress_bar(spec.progress && !args.quiet, range.len(), format!("atlas {k}/{n}"));
    let tick = |c: usize| {
        if let Some(b) = &bar {
            b.inc(c as u64);
        }
    };
    let start = std::time::Instant::now();
    let rows = planar::atlas::run_rows(&spec.atlas, range.clone(), args.threads, &tick)?;
    let secs = start.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let written = planar::atlas::write_outputs(&spec, &spec_dir, &range, &rows, &dir)?;
    crate::say!(
        "atlas `{}`: samples {}..{} of {} ({:.3e} samples/s)",
        spec.name,
        range.start,
        range.end,
        spec.atlas.len(),
        range.len() as f64 / secs.max(1e-9)
    );
    for p in written {
        crate::say!("wrote {}", p.display());
    }
    Ok(())
}

fn run_sweep(path: &Path, args: &Args, (k, n): (usize, usize)) -> super::CliResult {
    let spec = planar::atlas::sweep::SweepSpec::from_file(path).map_err(|e| e.to_string())?;
    let range = planar::balance::atlas::shard_range(spec.runs.len(), k, n).map_err(|e| e.to_string())?;
    let dir = out_dir(args.out.as_ref(), spec.dir.as_ref(), &spec.name);
    check_dir(&dir).map_err(|e| e.to_string())?;
    let bar = progress_bar(!args.quiet, range.len(), "sweep".to_string());
    let tick = |c: usize| {
        if let Some(b) = &bar {
            b.inc(c as u64);
        }
    };
    let rows = planar::atlas::sweep::run_range(&spec, range.clone(), args.threads, &tick)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let written = planar::atlas::write_sweep(&spec, &spec_dir(path), &range, &rows, &dir)?;
    let fell = rows.iter().filter(|r| r[spec.keys.len()] != 0.0).count();
    crate::say!("sweep `{}`: {} runs, {fell} fell", spec.name, rows.len());
    for p in written {
        crate::say!("wrote {}", p.display());
    }
    Ok(())
}

/// The spec's directory, absolute, so that a merge elsewhere finds its relative paths.
fn spec_dir(path: &Path) -> PathBuf {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf())
}

/// The output directory: `--out`, else the spec's `output.dir`, else `results/NAME`.
fn out_dir(out: Option<&PathBuf>, spec_dir: Option<&PathBuf>, name: &str) -> PathBuf {
    match (out, spec_dir) {
        (Some(d), _) | (None, Some(d)) => d.clone(),
        (None, None) => {
            PathBuf::from("results").join(name.replace(|c: char| !c.is_ascii_alphanumeric(), "_"))
        }
    }
}

/// A progress bar of `len` steps on a terminal's stderr when `show`, labelled `message`.
fn progress_bar(show: bool, len: usize, message: String) -> Option<ProgressBar> {
    (show && std::io::stderr().is_terminal()).then(|| {
        let b = ProgressBar::new(len as u64);
        b.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({per_sec}, {eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b.set_message(message);
        b
    })
}
