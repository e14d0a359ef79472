//! What reseq leaves beside its outputs, and how it never leaves it for long.
//!
//! - A run folder has one writer at a time: `reseq run` holds an advisory lock (flock, via
//!   fs4) on `.reseq-lock-<name>` beside the folder for its whole duration; a second run
//!   into the same folder is refused with a sentence saying so.
//! - On SIGINT or SIGTERM the staging folder (`.reseq-run-<pid>-*`) and the lock file are
//!   removed before the process exits with 128 + the signal number. The handler first waits
//!   for the file being written (every write holds [`writing`]'s gate), so no temporary file
//!   is created after the handler looked.
//! - Entries a dead process left (SIGKILL, power loss) carry its pid in their names; the
//!   next run into that folder removes those whose process is gone ([`sweep_stale`]).
//! - SIGXFSZ is caught, so a file-size limit (`ulimit -f`) makes a write fail with EFBIG,
//!   reported as an I/O error (exit 1), instead of killing the process.

use crate::OutputError;
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, RwLock};

/// Held shared by every write of an output (a file, a staging folder, a commit); the signal
/// handler takes it exclusively, so it never races a write half-way.
static GATE: RwLock<()> = RwLock::new(());
/// Paths to remove when a signal ends the process: staging folders and lock files.
static ON_SIGNAL: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Runs `f` (a write of an output) so that a signal handler waits for it to finish.
pub fn writing<T>(f: impl FnOnce() -> T) -> T {
    let _shared = GATE.read().unwrap_or_else(|e| e.into_inner());
    f()
}

fn remember(p: &Path) {
    ON_SIGNAL.lock().unwrap_or_else(|e| e.into_inner()).push(p.to_path_buf());
}

fn forget(p: &Path) {
    ON_SIGNAL.lock().unwrap_or_else(|e| e.into_inner()).retain(|q| q != p);
}

/// Installs the SIGINT/SIGTERM cleanup thread and catches SIGXFSZ. Failing to install is
/// not fatal: reseq then behaves as without the handler.
pub fn install() {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGXFSZ};
    // A caught SIGXFSZ makes the write that crossed the limit return EFBIG.
    let _ = signal_hook::flag::register(
        SIGXFSZ,
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    );
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    // A process that may not start a thread (`ulimit -u`) runs without the handler.
    let _ = std::thread::Builder::new().name("reseq-signals".into()).spawn(move || {
        if let Some(signal) = signals.forever().next() {
            // Wait for the write in progress, and let no other start.
            let _exclusive = GATE.write().unwrap_or_else(|e| e.into_inner());
            let paths = std::mem::take(&mut *ON_SIGNAL.lock().unwrap_or_else(|e| e.into_inner()));
            for p in paths.iter().rev() {
                let _ =
                    if p.is_dir() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) };
            }
            let name = if signal == SIGINT { "SIGINT" } else { "SIGTERM" };
            warn!("error: interrupted by {name}; nothing was left half-written");
            std::process::exit(128 + signal);
        }
    });
}

/// The staging folder of a run: created, and removed on a signal, under the gate.
pub fn staging_dir(parent: &Path) -> Result<tempfile::TempDir> {
    writing(|| {
        let prefix = format!("{RUN_PREFIX}{}-", std::process::id());
        let dir = tempfile::Builder::new().prefix(&prefix).tempdir_in(parent).map_err(|e| {
            OutputError(format!("cannot create a folder in {}: {e}", parent.display()))
        })?;
        remember(dir.path());
        Ok(dir)
    })
}

/// The staging folder is gone (committed or dropped): nothing to remove on a signal.
pub fn staging_done(dir: &Path) {
    forget(dir);
}

const RUN_PREFIX: &str = ".reseq-run-";
const LOCK_PREFIX: &str = ".reseq-lock-";

/// The exclusive right to write one output folder, held until dropped.
pub struct RunLock {
    file: Option<std::fs::File>,
    path: PathBuf,
}

impl RunLock {
    /// Takes the lock of `target` (a folder that need not exist yet, given by its resolved
    /// path, so that `-o .` and `-o "$PWD"` take one lock) in `parent`, or fails with a
    /// sentence when another process holds it. The lock file is opened without following a
    /// link and without blocking, and must be a regular file: a FIFO, a link or anything
    /// else at its path is refused, never opened through.
    pub fn take(parent: &Path, target: &Path) -> Result<RunLock> {
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let path = parent.join(format!("{LOCK_PREFIX}{name}"));
        let fail = |e: std::io::Error| OutputError(format!("cannot lock {}: {e}", path.display()));
        let foreign = |what: &str| {
            anyhow::anyhow!(
                "{} is {what}, not reseq's lock file for {}; reseq does not open it: remove it \
                 and run again",
                path.display(),
                target.display()
            )
        };
        // The lock file is removed on release, so a holder may unlink the file we opened
        // just after we opened it: then our lock is on a dead file, and we open again.
        for _ in 0..100 {
            if let Ok(m) = std::fs::symlink_metadata(&path) {
                if !m.file_type().is_file() {
                    return Err(foreign(crate::safe_io::kind_of(&m.file_type())));
                }
            }
            let file = writing(|| {
                let mut options = std::fs::OpenOptions::new();
                options.create(true).truncate(false).write(true);
                #[cfg(unix)]
                {
                    use std::os::unix::fs::OpenOptionsExt;
                    options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_CLOEXEC);
                }
                options.open(&path)
            });
            let file = match file {
                Ok(f) => f,
                // A link put there since the look above (O_NOFOLLOW), or a FIFO without a
                // reader (O_NONBLOCK).
                #[cfg(unix)]
                Err(e) if matches!(e.raw_os_error(), Some(libc::ELOOP | libc::ENXIO)) => {
                    let kind = std::fs::symlink_metadata(&path)
                        .map_or("not a regular file", |m| crate::safe_io::kind_of(&m.file_type()));
                    return Err(foreign(kind));
                }
                Err(e) => return Err(fail(e).into()),
            };
            let kind = file.metadata().map_err(fail)?.file_type();
            if !kind.is_file() {
                return Err(foreign(crate::safe_io::kind_of(&kind)));
            }
            remember(&path);
            if !fs4::fs_std::FileExt::try_lock_exclusive(&file).map_err(fail)? {
                forget(&path);
                return Err(OutputError(format!(
                    "another reseq run is writing {} (it holds {}); wait for it to finish, or \
                     choose another output folder",
                    target.display(),
                    path.display()
                ))
                .into());
            }
            if same_file(&file, &path) {
                return Ok(RunLock { file: Some(file), path });
            }
            forget(&path);
        }
        Err(OutputError(format!("cannot lock {}: it keeps being replaced", path.display())).into())
    }
}

impl RunLock {
    /// Releases the lock now (unlinked while held, then closed), freeing its descriptor.
    pub fn release(&mut self) {
        if let Some(file) = self.file.take() {
            forget(&self.path);
            let _ = std::fs::remove_file(&self.path);
            let _ = fs4::fs_std::FileExt::unlock(&file);
        }
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        self.release();
    }
}

#[cfg(unix)]
fn same_file(file: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::File, path: &Path) -> bool {
    path.exists()
}

/// The pid in a name reseq gave a staging folder or temporary file, and whether it is a
/// folder: `.reseq-run-<pid>-*` or `.reseq-<pid>-*.tmp`.
fn owner_pid(name: &str) -> Option<(u32, bool)> {
    let (rest, folder) = match name.strip_prefix(RUN_PREFIX) {
        Some(rest) => (rest, true),
        None if name.ends_with(".tmp") => (name.strip_prefix(reseq_artifacts::TEMP_PREFIX)?, false),
        None => return None,
    };
    let (pid, _) = rest.split_once('-')?;
    Some((pid.parse().ok()?, folder))
}

/// True when the process `pid` is known to be gone. Where that cannot be known (no /proc),
/// nothing is ever called dead, so nothing is removed.
fn is_dead(pid: u32) -> bool {
    Path::new("/proc/self").exists() && !Path::new("/proc").join(pid.to_string()).exists()
}

/// Removes from `dir` the staging folders and temporary files that a dead reseq process
/// left; returns how many. Live processes' entries, and anything not named by reseq, stay.
pub fn sweep_stale(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some((pid, folder)) = name.to_str().and_then(owner_pid) else { continue };
        if pid == std::process::id() || !is_dead(pid) {
            continue;
        }
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        let gone = match (folder, is_dir) {
            (true, true) => std::fs::remove_dir_all(e.path()).is_ok(),
            (false, false) => std::fs::remove_file(e.path()).is_ok(),
            _ => false,
        };
        removed += usize::from(gone);
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_reseq_names_carry_an_owner() {
        assert_eq!(owner_pid(".reseq-run-123-abC9"), Some((123, true)));
        assert_eq!(owner_pid(".reseq-77-x1y2.tmp"), Some((77, false)));
        assert_eq!(owner_pid(".reseq-lock-out"), None);
        assert_eq!(owner_pid(".reseq-77-x1y2"), None);
        assert_eq!(owner_pid(".reseq-run-abc-1"), None);
        assert_eq!(owner_pid("motion.art"), None);
    }
}
