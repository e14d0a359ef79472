//! Reading inputs and choosing outputs without trusting what the paths point at.
//!
//! Inputs go through the one bounded reader (`reseq_artifacts::input`), which counts bytes
//! from the stream. Outputs are only ever regular files (replaced atomically) or folders:
//! a device, FIFO or socket is refused, and so is a symbolic link unless `--follow-symlinks`
//! is given, in which case the link's final target is written and the link kept.

use anyhow::{anyhow, bail, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// `--follow-symlinks`, set once from the command line before any command runs.
static FOLLOW_SYMLINKS: AtomicBool = AtomicBool::new(false);

pub fn set_follow_symlinks(follow: bool) {
    FOLLOW_SYMLINKS.store(follow, Ordering::Relaxed);
}

/// Reads a clip (.bvh, .asf, .amc) of at most `limit` bytes, counted as it is read.
pub fn read_input(p: &Path, limit: u64) -> Result<Vec<u8>> {
    use reseq_artifacts::input::{read_limited, InputError};
    read_limited(p, limit).map_err(|e| match e {
        // The error kept as the source: its code decides the exit (EMFILE, EIO: 1).
        InputError::Io(e) => anyhow::Error::new(e).context(format!("cannot read {}", p.display())),
        e @ InputError::TooLarge { .. } => anyhow!(
            "{}: {e} for an input file (raise the limit with --max-file-bytes)",
            p.display()
        ),
    })
}

/// What a path that is neither a regular file nor a folder is, in words.
pub(crate) fn kind_of(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_symlink() {
        return "a symbolic link";
    }
    "not a regular file"
}

/// Where a symbolic link finally points (following up to 40 links, relative ones from the
/// link's folder); the last path need not exist.
pub(crate) fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut at = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => {
                let next = std::fs::read_link(&at)
                    .map_err(|e| anyhow!("cannot read the link {}: {e}", at.display()))?;
                at = match at.parent() {
                    Some(dir) if next.is_relative() => dir.join(next),
                    _ => next,
                };
            }
            _ => return Ok(at),
        }
    }
    bail!("{}: more than 40 symbolic links in a chain", path.display())
}

/// The path to write when the user names `path` as an output: `path` itself, or with
/// `--follow-symlinks` the target of the link it is. `folder` says a folder is wanted
/// (`run -o DIR`, `plot -o DIR`) rather than a file.
fn checked(path: &Path, folder: bool) -> Result<PathBuf> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(path.to_path_buf()),
        Err(e) => bail!("cannot look at the output {}: {e}", path.display()),
    };
    let mut target = path.to_path_buf();
    let mut meta = Some(meta);
    if meta.as_ref().is_some_and(|m| m.file_type().is_symlink()) {
        let link = std::fs::read_link(path).map(|l| l.display().to_string()).unwrap_or_default();
        if !FOLLOW_SYMLINKS.load(Ordering::Relaxed) {
            match std::fs::metadata(path) {
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
                    "output {} is a dangling symbolic link (to {link}, which does not exist); \
                     reseq does not write through links: remove the link, or give \
                     --follow-symlinks to create {link}",
                    path.display()
                ),
                // A loop of links (ELOOP) or a target that cannot be looked at: not dangling.
                Err(e) => bail!(
                    "output {} is a symbolic link (to {link}) that cannot be followed: {e}; \
                     reseq does not write through links: remove the link",
                    path.display()
                ),
                Ok(_) => {}
            }
            bail!(
                "output {} is a symbolic link (to {link}); reseq does not replace links or \
                 write through them: remove the link, or give --follow-symlinks to write to \
                 {link}",
                path.display()
            );
        }
        target = resolve_links(path)?;
        meta = std::fs::symlink_metadata(&target).ok();
    }
    let Some(meta) = meta else { return Ok(target) };
    let t = meta.file_type();
    if (folder && t.is_dir()) || (!folder && t.is_file()) {
        return Ok(target);
    }
    let shown = if target == path {
        path.display().to_string()
    } else {
        format!("{} (through the link {})", target.display(), path.display())
    };
    match (folder, t.is_dir(), t.is_file()) {
        (true, _, true) => bail!("output {shown} exists and is not a folder"),
        (false, true, _) => bail!("output {shown} is a folder; give a file name"),
        _ => bail!(
            "output {shown} is {}; reseq writes only regular files and folders (it never \
             replaces anything else): write to a file and copy it there",
            kind_of(&t)
        ),
    }
}

/// An output file: absent or a regular file (replaced atomically), never a device, FIFO,
/// socket or link (without `--follow-symlinks`). Returns the path to write.
pub fn output_file(path: &Path) -> Result<PathBuf> {
    checked(path, false)
}

/// An output folder: absent or a folder. Returns the path to write into.
pub fn output_dir(path: &Path) -> Result<PathBuf> {
    checked(path, true)
}

/// A file to be replaced inside an output folder (a run's outputs): absent or a regular
/// file; links are never followed there, since the folder's own files are reseq's.
pub fn replaceable(path: &Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => bail!(
            "{} is {}; reseq replaces only regular files in an output folder: remove it first",
            path.display(),
            if m.is_dir() { "a folder" } else { kind_of(&m.file_type()) }
        ),
        _ => Ok(()),
    }
}

/// The largest `--threads` accepted: 4 per core (more only adds stacks and contention; a
/// request of 100,000 once spent minutes creating threads).
pub fn thread_cap() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get()).saturating_mul(4)
}

/// Writes `bytes` to the output file `path` atomically, after [`output_file`]'s checks.
/// A write failure (disk full, `ulimit -f`) is an [`OutputError`] naming the file: exit 1.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let target = output_file(path)?;
    crate::cleanup::writing(|| reseq_artifacts::write_atomic_bytes(&target, bytes))
        .map_err(|e| crate::OutputError(e.to_string()))?;
    Ok(())
}

/// Writes an artifact to the output file `path` atomically (streamed), like [`write_file`].
pub fn write_artifact<P: reseq_artifacts::Payload>(
    path: &Path,
    header: &reseq_artifacts::Header,
    payload: &P,
) -> Result<()> {
    let target = output_file(path)?;
    crate::cleanup::writing(|| reseq_artifacts::write(&target, header, payload))
        .map_err(|e| crate::OutputError(e.to_string()))?;
    Ok(())
}

/// Writes an artifact into a run's staging folder (see `reseq_artifacts::write_staged`):
/// the folder is reseq's own and new, so no checks and no temporary file; it is synced as a
/// whole before it is published.
pub fn write_staged_artifact<P: reseq_artifacts::Payload>(
    path: &Path,
    header: &reseq_artifacts::Header,
    payload: &P,
) -> Result<()> {
    crate::cleanup::writing(|| reseq_artifacts::write_staged(path, header, payload))
        .map_err(|e| crate::OutputError(e.to_string()))?;
    Ok(())
}

/// [`write_staged_artifact`] for bytes.
pub fn write_staged_file(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::cleanup::writing(|| reseq_artifacts::write_staged_bytes(path, bytes))
        .map_err(|e| crate::OutputError(e.to_string()))?;
    Ok(())
}
