//! Output directories that a run owns: nothing is created before the inputs are validated, a
//! lock keeps a second run out while one writes, planar's outputs of an earlier run are removed
//! before new ones are written, and every file appears whole or not at all.
//!
//! 1. [`check_dir`]: the path is an existing directory, or one that can be created (its nearest
//!    existing ancestor is a directory); nothing is created.
//! 2. [`OutputDir::open`]: creates the directory, takes the lock (`.planar.lock`, an advisory
//!    file lock that the operating system releases when the process ends, however it ends), and
//!    removes the files the run owns (the names it is given) and leftover temporary files, and
//!    nothing else.
//! 3. [`OutputDir::file`] / [`OutputDir::write_with`]: each file is written under a temporary
//!    name in the same directory (created exclusively, so an existing file or symlink there is
//!    never followed) and renamed into place when complete, which replaces a symlink at the
//!    final name instead of writing through it.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The lock file's name.
pub const LOCK_NAME: &str = ".planar.lock";

/// The prefix of temporary files (a run's unfinished outputs).
const TMP_PREFIX: &str = ".planar-tmp.";

/// Why an output directory or file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The path cannot be an output directory (a file is in the way, say).
    #[error("output directory {path}: {reason}")]
    NotADirectory {
        /// The directory.
        path: String,
        /// Why.
        reason: String,
    },
    /// Another run holds the directory's lock.
    #[error(
        "output directory {path} is in use by another planar run{holder}; wait for it to finish or choose another directory"
    )]
    Locked {
        /// The directory.
        path: String,
        /// " (process N)" when the lock file names the process, else empty.
        holder: String,
    },
    /// A file system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
}

fn io_at(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io { path: path.display().to_string(), source }
}

/// Checks, without creating anything, that `path` is a directory or can be created as one.
pub fn check_dir(path: &Path) -> Result<(), OutputError> {
    let bad = |reason: String| OutputError::NotADirectory { path: path.display().to_string(), reason };
    let mut p = Some(path);
    while let Some(d) = p {
        match std::fs::metadata(d) {
            Ok(m) if m.is_dir() => {
                return if m.permissions().readonly() {
                    Err(bad(format!("{} is read-only", d.display())))
                } else {
                    Ok(())
                };
            }
            Ok(_) => return Err(bad(format!("{} exists and is not a directory", d.display()))),
            Err(e)
                if matches!(e.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory) =>
            {
                p = d.parent().filter(|q| !q.as_os_str().is_empty());
            }
            Err(e) => return Err(bad(format!("{}: {e}", d.display()))),
        }
    }
    // a relative path whose every component is new: it goes into the working directory
    Ok(())
}

/// An output directory owned by this run (see the module documentation).
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    owned: &'static [&'static str],
    _lock: File,
}

impl OutputDir {
    /// Creates `path` if needed, takes its lock and removes the files of `owned` (the outputs
    /// of an earlier run of the same kind) and unfinished temporary files.
    pub fn open(path: &Path, owned: &'static [&'static str]) -> Result<Self, OutputError> {
        check_dir(path)?;
        std::fs::create_dir_all(path).map_err(io_at(path))?;
        let lock_path = path.join(LOCK_NAME);
        let mut lock = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(io_at(&lock_path))?;
        if let Err(e) = lock.try_lock() {
            return Err(match e {
                std::fs::TryLockError::WouldBlock => {
                    let holder = std::fs::read_to_string(&lock_path)
                        .ok()
                        .and_then(|s| s.trim().parse::<u32>().ok())
                        .map_or(String::new(), |pid| format!(" (process {pid})"));
                    OutputError::Locked { path: path.display().to_string(), holder }
                }
                std::fs::TryLockError::Error(source) => {
                    OutputError::Io { path: lock_path.display().to_string(), source }
                }
            });
        }
        lock.set_len(0).map_err(io_at(&lock_path))?;
        writeln!(lock, "{}", std::process::id()).map_err(io_at(&lock_path))?;
        let dir = OutputDir { path: path.to_path_buf(), owned, _lock: lock };
        dir.remove_stale()?;
        Ok(dir)
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path of an output file in the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Removes the owned files (files or symlinks, never what a symlink points to) and
    /// temporary files left by an interrupted writer.
    fn remove_stale(&self) -> Result<(), OutputError> {
        let entries = std::fs::read_dir(&self.path).map_err(io_at(&self.path))?;
        for entry in entries {
            let entry = entry.map_err(io_at(&self.path))?;
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if !(self.owned.contains(&name.as_ref()) || name.starts_with(TMP_PREFIX)) {
                continue;
            }
            let p = entry.path();
            let kind = entry.file_type().map_err(io_at(&p))?;
            if kind.is_dir() {
                return Err(OutputError::NotADirectory {
                    path: self.path.display().to_string(),
                    reason: format!("{} is a directory where planar writes a file", p.display()),
                });
            }
            std::fs::remove_file(&p).map_err(io_at(&p))?;
        }
        Ok(())
    }

    /// A temporary path in the directory for the output `name` (it keeps `name`'s extension,
    /// which some encoders go by).
    fn temporary(&self, name: &str) -> PathBuf {
        self.path.join(format!("{TMP_PREFIX}{}.{name}", std::process::id()))
    }

    /// A buffered writer for the output `name`; it appears under its name at
    /// [`AtomicFile::commit`], and not at all when dropped before.
    pub fn file(&self, name: &str) -> Result<AtomicFile, OutputError> {
        let tmp = self.temporary(name);
        let f = OpenOptions::new().write(true).create_new(true).open(&tmp).map_err(io_at(&tmp))?;
        Ok(AtomicFile { w: Some(BufWriter::new(f)), tmp, target: self.join(name) })
    }

    /// Writes the output `name` through `write`, which is given a fresh temporary path to
    /// create (for encoders that open their file themselves), then renames it into place.
    pub fn write_with<E>(
        &self,
        name: &str,
        write: impl FnOnce(&Path) -> Result<(), E>,
    ) -> Result<PathBuf, WriteError<E>> {
        let tmp = self.temporary(name);
        let target = self.join(name);
        // a leftover at the temporary name (this process's, from an earlier file) goes first
        match std::fs::remove_file(&tmp) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(WriteError::Output(io_at(&tmp)(e)));
            }
            _ => {}
        }
        if let Err(e) = write(&tmp) {
            let _ = std::fs::remove_file(&tmp);
            return Err(WriteError::Write(e));
        }
        std::fs::rename(&tmp, &target).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            WriteError::Output(io_at(&target)(e))
        })?;
        Ok(target)
    }
}

/// The failure of [`OutputDir::write_with`]: the writer's own error, or the file system's.
#[derive(Debug)]
pub enum WriteError<E> {
    /// The writer failed.
    Write(E),
    /// The file could not be put in place.
    Output(OutputError),
}

// transparent: the message and the source are the wrapped error's
impl<E: std::fmt::Display> std::fmt::Display for WriteError<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WriteError::Write(e) => e.fmt(f),
            WriteError::Output(e) => e.fmt(f),
        }
    }
}

impl<E: std::error::Error + 'static> std::error::Error for WriteError<E> {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            WriteError::Write(e) => e.source(),
            WriteError::Output(e) => e.source(),
        }
    }
}

/// A file being written under a temporary name (see [`OutputDir::file`]).
#[derive(Debug)]
pub struct AtomicFile {
    w: Option<BufWriter<File>>,
    tmp: PathBuf,
    target: PathBuf,
}

impl AtomicFile {
    /// The final path.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.w.as_mut().expect("an uncommitted file has its writer")
    }

    /// Flushes the file and renames it into place.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let w = self.w.take().expect("an uncommitted file has its writer");
        let f = w
            .into_inner()
            .map_err(|e| OutputError::Io { path: self.tmp.display().to_string(), source: e.into_error() })?;
        drop(f);
        std::fs::rename(&self.tmp, &self.target).map_err(io_at(&self.target))?;
        Ok(self.target.clone())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.w.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
