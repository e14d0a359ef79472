//! The one bounded reader every input file goes through (clips, ASF/AMC, artifacts).
//!
//! The limit is enforced by counting the bytes that come out of the stream, never by trusting
//! the file's metadata: a FIFO, a character device such as /dev/zero, or a symlink to one
//! reports a size of 0 and then delivers any number of bytes. At most `limit + 1` bytes are
//! ever read (the extra byte proves the input is over the limit), so an endless stream is
//! refused as quickly as a large file.

use std::io::Read;
use std::path::Path;

/// Why a bounded read failed.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// More than `limit` bytes: `size` is the file's size when it is a regular file, `None`
    /// for a stream (FIFO, device), which was read only up to `limit + 1` bytes.
    #[error("{}", too_large(*size, *limit))]
    TooLarge { size: Option<u64>, limit: u64 },
}

fn too_large(size: Option<u64>, limit: u64) -> String {
    match size {
        Some(size) => format!("{size} bytes is over the {limit}-byte limit"),
        None => format!("more than {limit} bytes came out of it, over the {limit}-byte limit"),
    }
}

/// An open input file that refuses to deliver more than `limit` bytes in all.
pub struct BoundedFile {
    inner: std::io::Take<std::fs::File>,
    limit: u64,
    /// The size of a regular file (exact); `None` for a stream or device.
    regular_size: Option<u64>,
}

impl BoundedFile {
    /// Opens `path` (following symlinks, as any reader does). A regular file already larger
    /// than the limit is refused here, without reading it; anything else is counted as read.
    pub fn open(path: &Path, limit: u64) -> Result<BoundedFile, InputError> {
        let file = std::fs::File::open(path)?;
        let meta = file.metadata()?;
        if meta.is_dir() {
            return Err(InputError::Io(std::io::Error::other("it is a folder, not a file")));
        }
        let regular_size = meta.is_file().then_some(meta.len());
        if let Some(size) = regular_size.filter(|&s| s > limit) {
            return Err(InputError::TooLarge { size: Some(size), limit });
        }
        Ok(BoundedFile { inner: file.take(limit.saturating_add(1)), limit, regular_size })
    }

    /// Appends to `buf` until it holds `upto` bytes or the input ends; an input that goes on
    /// past the limit is an error.
    pub fn read_into(&mut self, buf: &mut Vec<u8>, upto: u64) -> Result<(), InputError> {
        let want = upto.saturating_sub(buf.len() as u64);
        if want > 0 {
            if let Some(size) = self.regular_size {
                // A capacity hint only, never more than the limit allows.
                let hint = size.min(self.limit).min(upto).saturating_sub(buf.len() as u64);
                buf.reserve(usize::try_from(hint).unwrap_or(0));
            }
            (&mut self.inner).take(want).read_to_end(buf)?;
        }
        if buf.len() as u64 > self.limit {
            // A stream, or a regular file that grew after it was opened: its size is unknown.
            return Err(InputError::TooLarge { size: None, limit: self.limit });
        }
        Ok(())
    }
}

/// Reads a whole input file, refusing it as soon as more than `limit` bytes have come out.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    let mut file = BoundedFile::open(path, limit)?;
    let mut bytes = Vec::new();
    file.read_into(&mut bytes, u64::MAX)?;
    Ok(bytes)
}

/// Reads a whole stream (standard input, a pipe) under the same rule: at most `limit + 1`
/// bytes are taken from it, and more than `limit` is [`InputError::TooLarge`].
pub fn read_limited_stream(stream: impl Read, limit: u64) -> Result<Vec<u8>, InputError> {
    let mut bytes = Vec::new();
    stream.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(InputError::TooLarge { size: None, limit });
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_file_at_the_limit_is_read_and_one_byte_over_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x");
        std::fs::write(&p, b"0123456789").unwrap();
        assert_eq!(read_limited(&p, 10).unwrap(), b"0123456789");
        match read_limited(&p, 9) {
            Err(InputError::TooLarge { size: Some(10), limit: 9 }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn an_endless_device_is_refused_at_the_limit() {
        // /dev/zero reports size 0 and never ends: only limit + 1 bytes are read.
        match read_limited(Path::new("/dev/zero"), 1000) {
            Err(e @ InputError::TooLarge { size: None, limit: 1000 }) => {
                assert!(e.to_string().contains("1000-byte limit"), "{e}");
            }
            other => panic!("{other:?}"),
        }
        let mut f = BoundedFile::open(Path::new("/dev/zero"), 1000).unwrap();
        let mut buf = Vec::new();
        f.read_into(&mut buf, 21).unwrap();
        assert_eq!(buf.len(), 21);
        assert!(f.read_into(&mut buf, u64::MAX).is_err());
        assert_eq!(buf.len(), 1001, "exactly one byte past the limit is read");
    }

    #[test]
    fn a_stream_at_the_limit_is_read_and_one_byte_over_is_refused() {
        assert_eq!(read_limited_stream(&b"0123456789"[..], 10).unwrap(), b"0123456789");
        match read_limited_stream(std::io::repeat(7), 9) {
            Err(InputError::TooLarge { size: None, limit: 9 }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_folder_is_not_an_input() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_limited(dir.path(), 10).unwrap_err();
        assert!(e.to_string().contains("folder"), "{e}");
    }
}
