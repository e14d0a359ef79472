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
    /// The output folder, resolved (links, `.`, `..`): one folder has one name, one lock.
    pub(crate) target: PathBuf,
    /// True when the staging folder is inside the target (another file system than its
    /// parent's, as a mount point is): it can then never be renamed onto the target.
    inside: bool,
    /// Kept on the way out: it holds a previous run's files that could not be moved back.
    kept: bool,
    pub(crate) _lock: crate::cleanup::RunLock,
}

/// The name, inside the staging folder, of the folder the previous run's files are moved
/// to during a commit (and from which they are restored when the commit fails).
const PREVIOUS: &str = ".previous";

/// `target` resolved: the folder itself when it exists, else its resolved parent (created)
/// and its name.
fn resolved(target: &Path) -> Result<PathBuf> {
    let out = |p: &Path, e: std::io::Error| OutputError(format!("cannot use {}: {e}", p.display()));
    if std::fs::symlink_metadata(target).is_ok() {
        return Ok(std::fs::canonicalize(target).map_err(|e| out(target, e))?);
    }
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .map_err(|e| OutputError(format!("cannot create {}: {e}", parent.display())))?;
    let parent = std::fs::canonicalize(&parent).map_err(|e| out(&parent, e))?;
    match target.file_name() {
        Some(name) => Ok(parent.join(name)),
        None => Ok(parent),
    }
}

#[cfg(unix)]
fn device(p: &Path) -> Option<u64> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(p).ok().map(|m| m.dev())
}

#[cfg(not(unix))]
fn device(_: &Path) -> Option<u64> {
    None
}

impl Staging {
    pub(crate) fn new(target: &Path) -> Result<Staging> {
        // A folder or nothing; a link only with --follow-symlinks (then its target).
        let target = &resolved(&crate::safe_io::output_dir(target)?)?;
        let Some(parent) = target.parent().map(Path::to_path_buf) else {
            bail!("{} cannot be a run folder (it has no parent to stage beside)", target.display());
        };
        let lock = crate::cleanup::RunLock::take(&parent, target)?;
        // With the lock held no live run writes here: what a dead one left can go.
        crate::cleanup::sweep_stale(&parent);
        crate::cleanup::sweep_stale(target);
        // Beside the folder when both are on one file system (so a new folder is one
        // rename); inside it when it is a mount point, where renames from its parent fail.
        let inside = target.is_dir() && device(target) != device(&parent);
        let dir = crate::cleanup::staging_dir(if inside { target } else { &parent })?;
        Ok(Staging { dir, target: target.to_path_buf(), inside, kept: false, _lock: lock })
    }
}

/// The staging folder goes before the lock. Removing it opens the folder: at the limit of
/// open files (`ulimit -n`, EMFILE) that fails, so the lock's descriptor is given back first
/// and the removal tried again (no run writes into another's staging folder, and a live
/// run's folder is never swept, so the lock need not outlive it).
impl Drop for Staging {
    fn drop(&mut self) {
        let dir = self.dir.path();
        if self.kept || !dir.exists() {
            self.dir.disable_cleanup(true);
            return;
        }
        if std::fs::remove_dir_all(dir).is_err() {
            self._lock.release();
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

impl Staging {
    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Installs the staged run in the target folder as one transaction: afterwards the
    /// folder holds the whole new run, or (the commit failed, with a message naming the
    /// file) the whole previous one, as it was.
    ///
    /// A new or empty target is replaced by the staging folder in one atomic rename. Into a
    /// folder that holds files (perhaps the user's own, which stay) every file of a previous
    /// run (the names a run writes, including those the new run does not write: a stale
    /// output.art or distances.art) is first moved aside into the staging folder, report.json
    /// first; then the new files are moved in, report.json last. A failure on the way moves
    /// what was moved back. report.json is the mark of a folder whose files all come from one
    /// complete run: a run killed half-way leaves a folder without it.
    pub(crate) fn commit(self) -> Result<()> {
        // A signal waits for the commit to finish rather than interrupting it.
        crate::cleanup::writing(|| self.commit_with(&|from, to| std::fs::rename(from, to)))
    }

    /// [`Staging::commit`] with the rename it uses given (the tests make one fail).
    pub(crate) fn commit_with(
        mut self,
        rename: &dyn Fn(&Path, &Path) -> std::io::Result<()>,
    ) -> Result<()> {
        crate::cleanup::staging_done(self.dir.path());
        let out = |e: std::io::Error| OutputError(format!("{}: {e}", self.target.display()));
        let empty = match std::fs::read_dir(&self.target) {
            Ok(mut entries) => entries.next().is_none(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
            Err(e) => return Err(out(e).into()),
        };
        if empty && !self.inside {
            // The staging folder was made private (0700); give it a folder's usual mode.
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(self.dir.path(), std::fs::Permissions::from_mode(0o755))
                    .map_err(out)?;
            }
            // rename(2) replaces an empty folder; if the target appeared meanwhile (or the
            // platform refuses), fall through to moving the files one by one.
            if rename(self.dir.path(), &self.target).is_ok() {
                // The staging folder is gone (now the target): nothing to remove.
                self.kept = true;
                return Ok(());
            }
        }
        std::fs::create_dir_all(&self.target).map_err(out)?;
        let report = std::ffi::OsStr::new("report.json");
        let mut names: Vec<std::ffi::OsString> = std::fs::read_dir(self.dir.path())
            .map_err(out)?
            .map(|e| e.map(|e| e.file_name()))
            .collect::<std::io::Result<_>>()
            .map_err(out)?;
        // Sorted for a fixed order, report.json last.
        names.sort_by_key(|n| (n.as_os_str() == report, n.clone()));
        // The previous run: every name a run owns that is in the folder. Only regular files
        // are moved: a link, FIFO or folder of such a name is the user's and stops the
        // commit before anything moves.
        let mut previous: Vec<std::ffi::OsString> = crate::alias::run_files()
            .into_iter()
            .map(std::ffi::OsString::from)
            .chain(names.iter().cloned())
            .filter(|n| std::fs::symlink_metadata(self.target.join(n)).is_ok())
            .collect();
        previous.sort_by_key(|n| (n.as_os_str() != report, n.clone()));
        previous.dedup();
        for name in &previous {
            crate::safe_io::replaceable(&self.target.join(name))?;
        }
        let aside = self.dir.path().join(PREVIOUS);
        std::fs::create_dir(&aside).map_err(out)?;
        let named =
            |path: &Path, e: std::io::Error| OutputError(format!("{}: {e}", path.display()));
        // Moves `done` back (new files out, previous files in); says what could not be.
        let undo = |installed: &[&std::ffi::OsString], moved: &[&std::ffi::OsString]| -> String {
            let mut lost = Vec::new();
            for n in installed.iter().rev() {
                if rename(&self.target.join(n), &self.dir.path().join(n)).is_err() {
                    lost.push(self.target.join(n).display().to_string());
                }
            }
            for n in moved.iter().rev() {
                if rename(&aside.join(n), &self.target.join(n)).is_err() {
                    lost.push(aside.join(n).display().to_string());
                }
            }
            lost.join(", ")
        };
        let mut moved: Vec<&std::ffi::OsString> = Vec::new();
        for name in &previous {
            let from = self.target.join(name);
            if let Err(e) = rename(&from, &aside.join(name)) {
                let lost = undo(&[], &moved);
                return Err(self.failed(named(&from, e), &lost));
            }
            moved.push(name);
        }
        let mut installed: Vec<&std::ffi::OsString> = Vec::new();
        for name in &names {
            let to = self.target.join(name);
            if let Err(e) = rename(&self.dir.path().join(name), &to) {
                let lost = undo(&installed, &moved);
                return Err(self.failed(named(&to, e), &lost));
            }
            installed.push(name);
        }
        // The previous run's files go with the staging folder.
        Ok(())
    }

    /// The error of a failed commit: the previous run is whole again, or (`lost` names what
    /// could not be moved back) where its files are; then the staging folder is kept.
    fn failed(mut self, e: OutputError, lost: &str) -> anyhow::Error {
        if lost.is_empty() {
            return anyhow::Error::new(e).context(format!(
                "{}: the new run was not installed; the previous run there is as it was",
                self.target.display()
            ));
        }
        self.kept = true;
        let kept = self.dir.path().to_path_buf();
        anyhow::Error::new(e).context(format!(
            "{}: the new run was not installed, and {lost} could not be moved back: the \
             previous run's files are in {}",
            self.target.display(),
            kept.join(PREVIOUS).display()
        ))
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
    say!("ran {} -> {}", P::KIND, out.display());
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
        say!("reused {} <- {}", P::KIND, out.display());
        return Ok(());
    }
    finish(out, make)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn files(dir: &Path) -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap())
            .filter(|e| e.file_type().unwrap().is_file())
            .map(|e| {
                let text = std::fs::read_to_string(e.path()).unwrap();
                (e.file_name().to_string_lossy().into_owned(), text)
            })
            .collect();
        v.sort();
        v
    }

    /// A previous run (with an output.art the new run does not write, and the user's own
    /// file) and a staged new run.
    fn previous_and_staged(root: &Path) -> (PathBuf, Staging) {
        let target = root.join("out");
        std::fs::create_dir(&target).unwrap();
        for name in ["motion.art", "path.art", "output.art", "report.json", "notes.txt"] {
            std::fs::write(target.join(name), format!("old {name}")).unwrap();
        }
        let staging = Staging::new(&target).unwrap();
        for name in ["motion.art", "path.art", "report.json"] {
            std::fs::write(staging.path(name), format!("new {name}")).unwrap();
        }
        (staging.target.clone(), staging)
    }

    #[test]
    fn a_commit_installs_the_whole_new_run_and_drops_the_stale_files() {
        let root = tempfile::tempdir().unwrap();
        let (target, staging) = previous_and_staged(root.path());
        staging.commit().unwrap();
        let expected: Vec<(String, String)> = [
            ("motion.art", "new motion.art"),
            ("notes.txt", "old notes.txt"),
            ("path.art", "new path.art"),
            ("report.json", "new report.json"),
        ]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        assert_eq!(files(&target), expected);
        let left: Vec<_> =
            std::fs::read_dir(root.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, vec![std::ffi::OsString::from("out")]);
    }

    /// A rename that fails at any one step (moving a previous file aside, or a new one in)
    /// leaves the previous run as it was, and names the file.
    #[test]
    fn a_commit_that_fails_at_any_step_leaves_the_previous_run_whole() {
        for (step, name) in [
            (0, "report.json"),
            (2, "output.art"),
            (4, "motion.art"),
            (5, "path.art"),
            (6, "report.json"),
        ] {
            let root = tempfile::tempdir().unwrap();
            let (target, staging) = previous_and_staged(root.path());
            let before = files(&target);
            let calls = std::cell::Cell::new(0);
            let rename = |from: &Path, to: &Path| {
                let n = calls.get();
                calls.set(n + 1);
                if n == step {
                    return Err(std::io::Error::from_raw_os_error(1));
                }
                std::fs::rename(from, to)
            };
            let e = staging.commit_with(&rename).unwrap_err();
            let message = format!("{e:#}");
            assert!(message.contains(name), "step {step}: {message}");
            assert!(message.contains("the previous run there is as it was"), "{message}");
            assert_eq!(files(&target), before, "step {step}");
            let left: Vec<_> =
                std::fs::read_dir(root.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
            assert_eq!(left, vec![std::ffi::OsString::from("out")], "step {step}");
        }
    }

    /// When even moving back fails (every rename from the failing one on), the message says
    /// where the previous run's files are, and that folder is kept.
    #[test]
    fn a_commit_that_cannot_move_back_says_where_the_previous_run_is() {
        let root = tempfile::tempdir().unwrap();
        let (target, staging) = previous_and_staged(root.path());
        let calls = std::cell::Cell::new(0);
        let rename = |from: &Path, to: &Path| {
            calls.set(calls.get() + 1);
            if calls.get() > 2 {
                return Err(std::io::Error::from_raw_os_error(5));
            }
            std::fs::rename(from, to)
        };
        let e = format!("{:#}", staging.commit_with(&rename).unwrap_err());
        assert!(e.contains("could not be moved back: the previous run's files are in"), "{e}");
        let kept = e.split("files are in ").nth(1).unwrap().split(": ").next().unwrap();
        let kept = Path::new(kept);
        // report.json and motion.art were moved aside before the failure, and are there.
        assert_eq!(std::fs::read_to_string(kept.join("report.json")).unwrap(), "old report.json");
        assert_eq!(std::fs::read_to_string(kept.join("motion.art")).unwrap(), "old motion.art");
        assert!(!target.join("report.json").exists());
    }
}
