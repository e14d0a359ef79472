//! Outputs: atomic single files, the run folder's staging folder and its lock, and `--reuse`.

use super::*;

pub(crate) fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::safe_io::write_file(path, text.as_bytes())
}

// ---------- `run` and `demo` ----------

/// A folder that becomes the output folder only when every file in it is complete.
///
/// It holds the run lock of the target (fields drop in order: the staging folder is removed
/// before the lock is released).
pub(crate) struct Staging {
    pub(crate) dir: tempfile::TempDir,
    pub(crate) target: PathBuf,
    pub(crate) _lock: crate::cleanup::RunLock,
}

impl Staging {
    pub(crate) fn new(target: &Path) -> Result<Staging> {
        // A folder or nothing; a link only with --follow-symlinks (then its target).
        let target = &crate::safe_io::output_dir(target)?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .map_err(|e| OutputError(format!("cannot create {}: {e}", parent.display())))?;
        let lock = crate::cleanup::RunLock::take(&parent, target)?;
        // With the lock held no live run writes here: what a dead one left can go.
        crate::cleanup::sweep_stale(&parent);
        crate::cleanup::sweep_stale(target);
        let dir = crate::cleanup::staging_dir(&parent)?;
        Ok(Staging { dir, target: target.to_path_buf(), _lock: lock })
    }

    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Moves the staged files into the target folder so that a run killed at any instant
    /// leaves either the previous complete outputs or the new complete outputs, or (in a
    /// folder that already held files) a folder without report.json.
    ///
    /// A new or empty target is replaced by the staging folder in one atomic rename. Into a
    /// folder that holds files (perhaps the user's own, which must not be lost) every file
    /// is renamed on its own, report.json removed first and moved in last: report.json is
    /// the mark of a folder whose files all come from one complete run.
    pub(crate) fn commit(self) -> Result<()> {
        // A signal waits for the commit to finish rather than interrupting it.
        crate::cleanup::writing(|| self.commit_now())
    }

    pub(crate) fn commit_now(self) -> Result<()> {
        crate::cleanup::staging_done(self.dir.path());
        let out = |e: std::io::Error| OutputError(format!("{}: {e}", self.target.display()));
        let empty = match std::fs::read_dir(&self.target) {
            Ok(mut entries) => entries.next().is_none(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
            Err(e) => return Err(out(e).into()),
        };
        if empty {
            // The staging folder was made private (0700); give it a folder's usual mode.
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(self.dir.path(), std::fs::Permissions::from_mode(0o755))
                    .map_err(out)?;
            }
            // rename(2) replaces an empty folder; if the target appeared meanwhile (or the
            // platform refuses), fall through to moving the files one by one.
            if std::fs::rename(self.dir.path(), &self.target).is_ok() {
                // The staging folder is gone; `TempDir`'s drop must not look for it.
                let _ = self.dir.keep();
                return Ok(());
            }
        }
        std::fs::create_dir_all(&self.target).map_err(out)?;
        let report = std::ffi::OsStr::new("report.json");
        // Only regular files are replaced: a link, FIFO or folder of the same name is the
        // user's and stops the commit before anything moves.
        for entry in std::fs::read_dir(self.dir.path()).map_err(out)? {
            crate::safe_io::replaceable(&self.target.join(entry.map_err(out)?.file_name()))?;
        }
        match std::fs::remove_file(self.target.join(report)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(out(e).into()),
            _ => {}
        }
        let mut names: Vec<_> = std::fs::read_dir(self.dir.path())
            .map_err(out)?
            .map(|e| e.map(|e| e.file_name()))
            .collect::<std::io::Result<_>>()
            .map_err(out)?;
        // Sorted for a fixed order, report.json last.
        names.sort_by_key(|n| (n.as_os_str() == report, n.clone()));
        for name in names {
            std::fs::rename(self.dir.path().join(&name), self.target.join(&name)).map_err(out)?;
        }
        Ok(())
    }
}

/// True when `out` already holds an artifact with exactly this header (same producer, same
/// settings, same input digests), so the stage can be skipped.
pub(crate) fn reusable(out: &Path, header: &Header) -> bool {
    matches!(artifacts::read_any_header(out), Ok((h, _)) if &h == header)
}

pub(crate) fn finish<P: Payload>(
    out: &Path,
    make: impl FnOnce() -> Result<Loaded<P>>,
) -> Result<()> {
    let loaded = with_spinner(P::KIND.name(), make)?;
    with_spinner("writing", || loaded.write(out))?;
    println!("ran {} -> {}", P::KIND, out.display());
    Ok(())
}

/// Runs a stage unless `--reuse` is given and `out` holds the artifact it would write.
pub(crate) fn stage_cmd<P: Payload>(
    out: &Path,
    reuse: bool,
    expected_header: Header,
    make: impl FnOnce() -> Result<Loaded<P>>,
) -> Result<()> {
    if reuse && reusable(out, &expected_header) {
        println!("reused {} <- {}", P::KIND, out.display());
        return Ok(());
    }
    finish(out, make)
}
