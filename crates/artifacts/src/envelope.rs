//! The envelope: framing, checksum, bincode encoding with a size limit, atomic writes.

use crate::{ArtifactKind, Payload};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::io::Write;
use std::path::Path as FsPath;

/// The first eight bytes of every artifact file.
pub const MAGIC: [u8; 8] = *b"RESEQ\x00AR";
/// The envelope and payload layout this build reads and writes.
pub const FORMAT_VERSION: u32 = 2;
/// Largest artifact file this build will read or decode (16 GiB).
pub const MAX_ARTIFACT_BYTES: u64 = 16 << 30;

/// How the names of reseq's temporary files begin: `.reseq-<pid>-<random>.tmp`.
pub const TEMP_PREFIX: &str = ".reseq-";

const PREFIX_LEN: usize = 8 + 4 + 1 + 8;
const DIGEST_LEN: usize = 32;

/// The blake3 hash of an artifact file (all bytes before the trailing hash).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Digest(pub [u8; 32]);

impl fmt::Display for Digest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

/// An input artifact a stage read, by kind and digest.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputRef {
    pub kind: ArtifactKind,
    /// Hex blake3 digest of the input artifact file.
    pub digest: String,
}

/// What every artifact records about how it was made.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    pub kind: ArtifactKind,
    /// The crate that produced the artifact, and its version.
    pub producer: String,
    pub producer_version: String,
    /// The settings the stage ran with, as `name -> value` (sorted, so bytes are stable).
    pub settings: BTreeMap<String, String>,
    /// Digests of the artifacts the stage read.
    pub inputs: Vec<InputRef>,
}

impl Header {
    pub fn new(kind: ArtifactKind, producer: &str, producer_version: &str) -> Header {
        Header {
            kind,
            producer: producer.to_owned(),
            producer_version: producer_version.to_owned(),
            settings: BTreeMap::new(),
            inputs: Vec::new(),
        }
    }

    pub fn setting(mut self, name: &str, value: impl fmt::Display) -> Header {
        self.settings.insert(name.to_owned(), value.to_string());
        self
    }

    /// Records every field of a stage's settings under its serde name, so that a field added
    /// to the settings is recorded without touching the header code: text as it is, numbers
    /// and booleans as their JSON text, a list comma separated, an unset optional value (the
    /// stage's default applies) as `default`.
    ///
    /// # Panics
    /// If `settings` does not serialize as a struct with plain fields: a programming error in
    /// the stage's settings type, which every stage's header test exercises.
    pub fn settings_of<S: Serialize>(mut self, settings: &S) -> Header {
        match serde_json::to_value(settings) {
            Ok(serde_json::Value::Object(fields)) => {
                for (key, value) in fields {
                    self.settings.insert(key, setting_text(&value));
                }
                self
            }
            other => panic!("stage settings must serialize as a struct, not {other:?}"),
        }
    }

    pub fn input(mut self, kind: ArtifactKind, digest: Digest) -> Header {
        self.inputs.push(InputRef { kind, digest: digest.to_string() });
        self
    }
}

/// One setting's text in a header (see [`Header::settings_of`]).
fn setting_text(value: &serde_json::Value) -> String {
    use serde_json::Value as V;
    match value {
        V::Null => "default".to_owned(),
        V::String(text) => text.clone(),
        V::Array(items) => items.iter().map(setting_text).collect::<Vec<_>>().join(","),
        other => other.to_string(),
    }
}

/// What went wrong with an artifact file.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// An input that could not be read, or is over the size limit (counted as it is read).
    #[error("{}", input_message(.0))]
    Input(crate::input::InputError),
    #[error("the envelope announces {expected} bytes, over the {limit}-byte limit for artifacts")]
    Announces { expected: u64, limit: u64 },
    #[error("longer than the {expected} bytes its envelope announces")]
    TrailingBytes { expected: u64 },
    /// Writing the file failed (disk full, a file-size limit, permissions).
    #[error("cannot write: {0}")]
    Write(std::io::Error),
    #[error("not a reseq artifact (the file does not start with reseq's magic bytes)")]
    NotAnArtifact,
    #[error("written in artifact format version {found}, newer than the version {supported} this reseq reads; re-run the stage with this reseq or upgrade it")]
    NewerVersion { found: u32, supported: u32 },
    #[error("written in artifact format version {found}, which this reseq no longer reads (it reads version {supported}); re-run the stage with this reseq")]
    OlderVersion { found: u32, supported: u32 },
    #[error("unknown artifact kind code {0}")]
    UnknownKind(u8),
    #[error("holds a {found} artifact, expected a {expected} artifact")]
    WrongKind { found: ArtifactKind, expected: ArtifactKind },
    #[error("truncated: {found} bytes, the envelope announces {expected}")]
    Truncated { found: u64, expected: u64 },
    #[error("corrupted: the checksum does not match the contents")]
    Corrupted,
    #[error("cannot decode the contents: {0}")]
    Decode(String),
    #[error("the header inside says it holds a {header} artifact, but the envelope says a {envelope} artifact")]
    KindMismatch { header: ArtifactKind, envelope: ArtifactKind },
    #[error("inconsistent {kind} payload: {message}")]
    Invalid { kind: ArtifactKind, message: String },
    #[error("cannot encode: {0}")]
    Encode(String),
}

fn input_message(e: &crate::input::InputError) -> String {
    match e {
        crate::input::InputError::TooLarge { .. } => format!("{e} for artifacts"),
        e => e.to_string(),
    }
}

/// An artifact error with the file it concerns.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct ArtifactError {
    pub path: String,
    pub problem: Problem,
}

fn err(path: &str, problem: Problem) -> ArtifactError {
    ArtifactError { path: path.to_owned(), problem }
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<{ MAX_ARTIFACT_BYTES as usize }>()
}

/// Decodes `body` with a bincode limit scaled to the body's length.
///
/// bincode allocates a string's announced length before reading it, refusing only lengths
/// over the configured limit; so with the fixed 16 GiB limit a 90-byte file could make it
/// allocate gigabytes (found by the `artifact_decoder` fuzz target), which aborts the process
/// where memory is short. Through serde, bincode counts every decoded value against the limit
/// and never gives it back: a string its length, a number its size in memory, at most 8 bytes
/// for each byte of body (a one-byte varint decoded as a u64) in reseq's types. A limit of 8
/// times the body length therefore never refuses a valid body, and bounds any allocation by
/// 32 times the body (the limit is a const generic, hence a ladder of powers of 4).
fn decode_body<T: DeserializeOwned>(body: &[u8]) -> Result<(T, usize), Problem> {
    fn with<T: DeserializeOwned, const LIMIT: usize>(
        body: &[u8],
    ) -> Result<(T, usize), bincode::error::DecodeError> {
        bincode::serde::decode_from_slice(body, bincode::config::standard().with_limit::<LIMIT>())
    }
    let need = (body.len() as u64).saturating_mul(8);
    let decoded = match need {
        n if n <= 1 << 12 => with::<T, { 1 << 12 }>(body),
        n if n <= 1 << 14 => with::<T, { 1 << 14 }>(body),
        n if n <= 1 << 16 => with::<T, { 1 << 16 }>(body),
        n if n <= 1 << 18 => with::<T, { 1 << 18 }>(body),
        n if n <= 1 << 20 => with::<T, { 1 << 20 }>(body),
        n if n <= 1 << 22 => with::<T, { 1 << 22 }>(body),
        n if n <= 1 << 24 => with::<T, { 1 << 24 }>(body),
        n if n <= 1 << 26 => with::<T, { 1 << 26 }>(body),
        n if n <= 1 << 28 => with::<T, { 1 << 28 }>(body),
        n if n <= 1 << 30 => with::<T, { 1 << 30 }>(body),
        n if n <= 1 << 32 => with::<T, { 1 << 32 }>(body),
        _ => with::<T, { MAX_ARTIFACT_BYTES as usize }>(body),
    };
    decoded.map_err(|e| match e {
        bincode::error::DecodeError::LimitExceeded => Problem::Decode(format!(
            "a length inside the contents announces more data than the {}-byte body can hold \
             (LimitExceeded)",
            body.len()
        )),
        e => Problem::Decode(e.to_string()),
    })
}

/// Encodes a payload into artifact bytes; returns the bytes and their digest.
pub fn encode<P: Payload>(header: &Header, payload: &P) -> Result<(Vec<u8>, Digest), Problem> {
    if header.kind != P::KIND {
        return Err(Problem::KindMismatch { header: header.kind, envelope: P::KIND });
    }
    let body = bincode::serde::encode_to_vec((header, payload), config())
        .map_err(|e| Problem::Encode(e.to_string()))?;
    let mut bytes = Vec::with_capacity(PREFIX_LEN + body.len() + DIGEST_LEN);
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.push(P::KIND as u8);
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&body);
    let digest = Digest(*blake3::hash(&bytes).as_bytes());
    bytes.extend_from_slice(&digest.0);
    Ok((bytes, digest))
}

/// The kind of artifact `bytes` hold, from the prefix alone (magic, version, kind, length):
/// to choose the payload type before [`decode`], which checks everything else once.
pub fn kind_of(bytes: &[u8]) -> Result<ArtifactKind, Problem> {
    check_prefix(bytes).map(|(kind, _)| kind)
}

/// Reads only the kind of artifact held in `bytes`, checking magic and version.
fn check_prefix(bytes: &[u8]) -> Result<(ArtifactKind, usize), Problem> {
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        return Err(Problem::NotAnArtifact);
    }
    if bytes.len() < PREFIX_LEN {
        return Err(Problem::Truncated { found: bytes.len() as u64, expected: PREFIX_LEN as u64 });
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version > FORMAT_VERSION {
        return Err(Problem::NewerVersion { found: version, supported: FORMAT_VERSION });
    }
    if version < FORMAT_VERSION {
        return Err(Problem::OlderVersion { found: version, supported: FORMAT_VERSION });
    }
    let kind = ArtifactKind::from_u8(bytes[12]).ok_or(Problem::UnknownKind(bytes[12]))?;
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[13..21]);
    let body_len = u64::from_le_bytes(len);
    let expected = (PREFIX_LEN as u64).saturating_add(body_len).saturating_add(DIGEST_LEN as u64);
    if bytes.len() as u64 > expected {
        return Err(Problem::TrailingBytes { expected });
    }
    if bytes.len() as u64 != expected {
        return Err(Problem::Truncated { found: bytes.len() as u64, expected });
    }
    Ok((kind, body_len as usize))
}

/// Decodes artifact bytes of any kind far enough to return the header and digest.
pub fn read_header(bytes: &[u8]) -> Result<(Header, Digest), Problem> {
    let (kind, _) = check_prefix(bytes)?;
    let digest = verify_checksum(bytes)?;
    let body = &bytes[PREFIX_LEN..bytes.len() - DIGEST_LEN];
    let (header, _): (Header, usize) = decode_body(body)?;
    if header.kind != kind {
        return Err(Problem::KindMismatch { header: header.kind, envelope: kind });
    }
    Ok((header, digest))
}

fn verify_checksum(bytes: &[u8]) -> Result<Digest, Problem> {
    let split = bytes.len() - DIGEST_LEN;
    let digest = *blake3::hash(&bytes[..split]).as_bytes();
    if digest[..] != bytes[split..] {
        return Err(Problem::Corrupted);
    }
    Ok(Digest(digest))
}

/// Decodes artifact bytes that must hold a `P`.
pub fn decode<P: Payload>(bytes: &[u8]) -> Result<(Header, P, Digest), Problem> {
    let (kind, _) = check_prefix(bytes)?;
    if kind != P::KIND {
        return Err(Problem::WrongKind { found: kind, expected: P::KIND });
    }
    let digest = verify_checksum(bytes)?;
    let body = &bytes[PREFIX_LEN..bytes.len() - DIGEST_LEN];
    let ((header, payload), used): ((Header, P), usize) = decode_body(body)?;
    if used != body.len() {
        return Err(Problem::Decode(format!(
            "{} unexpected bytes after the payload",
            body.len() - used
        )));
    }
    if header.kind != kind {
        return Err(Problem::KindMismatch { header: header.kind, envelope: kind });
    }
    payload.validate().map_err(|message| Problem::Invalid { kind, message })?;
    Ok((header, payload, digest))
}

/// Reads a whole artifact file through the bounded reader (at most `MAX_ARTIFACT_BYTES`,
/// counted from the stream): the prefix first, so that a file that is not an artifact, or
/// announces more than the limit, is refused from its first 21 bytes (a FIFO or /dev/zero
/// is not read on), then at most one byte more than the envelope announces.
pub fn read_bytes(path: &FsPath) -> Result<Vec<u8>, ArtifactError> {
    let name = path.display().to_string();
    let input = |e| err(&name, Problem::Input(e));
    let mut file = crate::input::BoundedFile::open(path, MAX_ARTIFACT_BYTES).map_err(input)?;
    let mut bytes = Vec::new();
    file.read_into(&mut bytes, PREFIX_LEN as u64).map_err(input)?;
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        return Err(err(&name, Problem::NotAnArtifact));
    }
    if bytes.len() < PREFIX_LEN {
        return Ok(bytes); // `check_prefix` reports the truncation
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[13..21]);
    let expected = (PREFIX_LEN as u64)
        .saturating_add(u64::from_le_bytes(len))
        .saturating_add(DIGEST_LEN as u64);
    if expected > MAX_ARTIFACT_BYTES {
        return Err(err(&name, Problem::Announces { expected, limit: MAX_ARTIFACT_BYTES }));
    }
    file.read_into(&mut bytes, expected.saturating_add(1)).map_err(input)?;
    Ok(bytes)
}

/// Reads an artifact file that must hold a `P`.
pub fn read<P: Payload>(path: &FsPath) -> Result<(Header, P, Digest), ArtifactError> {
    let bytes = read_bytes(path)?;
    decode(&bytes).map_err(|p| err(&path.display().to_string(), p))
}

/// Reads the header of an artifact file of any kind (for `inspect` and cache checks).
pub fn read_any_header(path: &FsPath) -> Result<(Header, Digest), ArtifactError> {
    let bytes = read_bytes(path)?;
    read_header(&bytes).map_err(|p| err(&path.display().to_string(), p))
}

/// Counts the bytes written through it, and hashes them unless it is the trailing digest.
struct Hashing<W> {
    inner: W,
    hasher: blake3::Hasher,
    len: u64,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.len += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes the artifact bytes of `(header, payload)` to `out` without holding them in memory:
/// one encoding pass to learn the body's length (the prefix needs it; into bincode's
/// `SizeWriter`, which only adds up lengths), one through the hasher into `out`. The bytes
/// and digest are those of [`encode`].
fn stream<P: Payload, W: Write>(
    header: &Header,
    payload: &P,
    out: W,
) -> Result<(Digest, W), Problem> {
    if header.kind != P::KIND {
        return Err(Problem::KindMismatch { header: header.kind, envelope: P::KIND });
    }
    // An I/O error inside bincode (disk full, a file-size limit) is a write error, reported
    // as the operating system's sentence, not as bincode's debug form.
    let encode_err = |e: bincode::error::EncodeError| match e {
        bincode::error::EncodeError::Io { inner, .. } => Problem::Write(inner),
        e => Problem::Encode(e.to_string()),
    };
    // The body's length first (it precedes the body), counted without writing it.
    let body_len = {
        let mut size = bincode::enc::write::SizeWriter::default();
        bincode::serde::encode_into_writer((header, payload), &mut size, config())
            .map_err(encode_err)?;
        size.bytes_written as u64
    };
    let mut hashing = Hashing { inner: out, hasher: blake3::Hasher::new(), len: 0 };
    {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, &mut hashing);
        w.write_all(&MAGIC).map_err(Problem::Write)?;
        w.write_all(&FORMAT_VERSION.to_le_bytes()).map_err(Problem::Write)?;
        w.write_all(&[P::KIND as u8]).map_err(Problem::Write)?;
        w.write_all(&body_len.to_le_bytes()).map_err(Problem::Write)?;
        bincode::serde::encode_into_std_write((header, payload), &mut w, config())
            .map_err(encode_err)?;
        w.flush().map_err(Problem::Write)?;
    }
    if hashing.len != PREFIX_LEN as u64 + body_len {
        return Err(Problem::Encode("the payload encoded to a different length twice".into()));
    }
    let digest = Digest(*hashing.hasher.finalize().as_bytes());
    let mut out = hashing.inner;
    out.write_all(&digest.0).map_err(Problem::Write)?;
    Ok((digest, out))
}

/// The digest [`encode`] would give, computed without holding the encoded bytes (for an
/// artifact kept in memory, whose bytes may be as large as the payload).
pub fn digest<P: Payload>(header: &Header, payload: &P) -> Result<Digest, Problem> {
    stream(header, payload, std::io::sink()).map(|(d, _)| d)
}

/// Writes an artifact atomically, streaming it (the encoded bytes are never all in memory);
/// returns its digest.
pub fn write<P: Payload>(
    path: &FsPath,
    header: &Header,
    payload: &P,
) -> Result<Digest, ArtifactError> {
    let name = path.display().to_string();
    let mut digest = None;
    write_atomic_with(path, |file| {
        let (d, _) = stream(header, payload, file)?;
        digest = Some(d);
        Ok(())
    })?;
    digest.ok_or_else(|| err(&name, Problem::Encode("nothing was written".into())))
}

/// Writes an artifact into a folder that nobody reads until it is published whole (a run's
/// staging folder): straight into `path`, which must not exist yet, streamed, and not synced.
/// The writer of the folder calls [`sync_staged`] on it before publishing it; until then a
/// crash may leave the file short, which is harmless only because the folder is not yet
/// anyone's output. Returns the digest.
pub fn write_staged<P: Payload>(
    path: &FsPath,
    header: &Header,
    payload: &P,
) -> Result<Digest, ArtifactError> {
    let name = path.display().to_string();
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| err(&name, Problem::Write(e)))?;
    let (digest, mut w) = stream(header, payload, std::io::BufWriter::with_capacity(1 << 20, file))
        .map_err(|p| err(&name, p))?;
    w.flush().map_err(|e| err(&name, Problem::Write(e)))?;
    Ok(digest)
}

/// [`write_staged`] for bytes.
pub fn write_staged_bytes(path: &FsPath, bytes: &[u8]) -> Result<(), ArtifactError> {
    let name = path.display().to_string();
    let write = || -> std::io::Result<()> {
        let mut file = std::fs::OpenOptions::new().write(true).create_new(true).open(path)?;
        file.write_all(bytes)
    };
    write().map_err(|e| err(&name, Problem::Write(e)))
}

/// Makes the files `names` of the staging folder `dir` (written by [`write_staged`]) and the
/// folder's own entries durable: every file fsynced, then the folder. What a publishing
/// rename needs first, so that a crash after it never shows a short file.
pub fn sync_staged(dir: &FsPath, names: &[&str]) -> Result<(), ArtifactError> {
    for name in names {
        let path = dir.join(name);
        let shown = path.display().to_string();
        // Opened for writing: some systems refuse to sync a file opened read-only.
        let sync = || std::fs::OpenOptions::new().write(true).open(&path)?.sync_all();
        sync().map_err(|e| err(&shown, Problem::Write(e)))?;
    }
    // As in `write_atomic_with`: a folder that cannot be opened is not fatal on every OS.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Writes `bytes` to `path` so that `path` holds either its previous contents or all of
/// `bytes`, never a part: a temporary file in the same folder, fsync, rename, fsync folder.
pub fn write_atomic_bytes(path: &FsPath, bytes: &[u8]) -> Result<(), ArtifactError> {
    write_atomic_with(path, |file| file.write_all(bytes).map_err(Problem::Write))
}

/// [`write_atomic_bytes`] for contents that `fill` writes into the temporary file.
fn write_atomic_with(
    path: &FsPath,
    fill: impl FnOnce(&mut std::fs::File) -> Result<(), Problem>,
) -> Result<(), ArtifactError> {
    let name = path.display().to_string();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let io = |e: std::io::Error| err(&name, Problem::Write(e));
    let mut builder = tempfile::Builder::new();
    // The pid in the name lets a later run tell a dead process's leftover from a live one's.
    let prefix = format!("{TEMP_PREFIX}{}-", std::process::id());
    builder.prefix(&prefix).suffix(".tmp");
    // tempfile creates private (0600) files; an output file gets the usual 0644.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let mut tmp = builder.tempfile_in(&dir).map_err(io)?;
    fill(tmp.as_file_mut()).map_err(|p| err(&name, p))?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    // Make the rename itself durable; failure to open a directory is not fatal on every OS.
    if let Ok(d) = std::fs::File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GlobalDof, Tangent};

    fn sample() -> (Header, Tangent) {
        let header = Header::new(ArtifactKind::Tangent, "test", "0").setting("global", "exclude");
        let t = Tangent {
            frames: 2,
            dim: 3,
            values: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            global: GlobalDof::Exclude,
        };
        (header, t)
    }

    #[test]
    fn round_trip_and_stable_digest() {
        let (h, t) = sample();
        let (bytes, d1) = encode(&h, &t).unwrap();
        let (bytes2, d2) = encode(&h, &t).unwrap();
        assert_eq!(bytes, bytes2);
        assert_eq!(d1, d2);
        let (h2, t2, d3) = decode::<Tangent>(&bytes).unwrap();
        assert_eq!((h2, t2, d3), (h, t, d1));
    }

    /// The streamed file and digest are exactly the in-memory encoding's, also for a payload
    /// larger than the 64 KiB write buffers.
    #[test]
    fn streaming_writes_the_encoded_bytes() {
        let (h, mut t) = sample();
        for frames in [2, 40_000] {
            t.frames = frames;
            t.values = (0..frames * 3).map(|v| v as f64 * 0.25).collect();
            let (bytes, d) = encode(&h, &t).unwrap();
            assert_eq!(digest(&h, &t).unwrap(), d);
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("t.art");
            assert_eq!(write(&path, &h, &t).unwrap(), d);
            assert_eq!(std::fs::read(&path).unwrap(), bytes);
        }
        let wrong = Header::new(ArtifactKind::Motion, "test", "0");
        assert!(matches!(digest(&wrong, &t), Err(Problem::KindMismatch { .. })));
    }

    /// A staged write is the same bytes and digest as the atomic one; it never replaces a
    /// file (a staging folder is new: a name already there is a bug, not a file to
    /// overwrite); and the sync names a file that is not there.
    #[test]
    fn staged_writes_are_the_atomic_bytes_and_never_replace() {
        let (h, mut t) = sample();
        t.frames = 40_000;
        t.values = (0..t.frames * 3).map(|v| v as f64 * 0.5).collect();
        let dir = tempfile::tempdir().unwrap();
        let (atomic, staged) = (dir.path().join("a.art"), dir.path().join("s.art"));
        let d = write(&atomic, &h, &t).unwrap();
        assert_eq!(write_staged(&staged, &h, &t).unwrap(), d);
        assert_eq!(std::fs::read(&staged).unwrap(), std::fs::read(&atomic).unwrap());
        let again = write_staged(&staged, &h, &t).unwrap_err().to_string();
        assert!(again.contains("s.art") && again.contains("cannot write"), "{again}");
        write_staged_bytes(&dir.path().join("b.txt"), b"text\n").unwrap();
        assert_eq!(std::fs::read(dir.path().join("b.txt")).unwrap(), b"text\n");
        assert!(write_staged_bytes(&dir.path().join("b.txt"), b"other").is_err());
        assert_eq!(std::fs::read(dir.path().join("b.txt")).unwrap(), b"text\n");
        sync_staged(dir.path(), &["s.art", "b.txt"]).unwrap();
        let missing = sync_staged(dir.path(), &["s.art", "gone.art"]).unwrap_err().to_string();
        assert!(missing.contains("gone.art"), "{missing}");
    }

    /// A full disk reads as the operating system's sentence, not bincode's debug form
    /// (`Io { inner: Os { code: 28, .. } }`), whether the error comes out of bincode's own
    /// writes (a payload larger than the buffer) or out of the final flush (a small one).
    #[test]
    fn a_full_disk_is_a_sentence() {
        struct Full;
        impl Write for Full {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::from_raw_os_error(28))
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let (h, mut t) = sample();
        for frames in [2, 40_000] {
            t.frames = frames;
            t.values = vec![0.5; frames * 3];
            let e = stream(&h, &t, Full).err().unwrap();
            let m = e.to_string();
            assert!(matches!(e, Problem::Write(_)), "{e:?}");
            assert!(m.starts_with("cannot write: No space left on device"), "{m}");
        }
    }

    /// Reading an artifact through a link to an endless device stops at its prefix.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_device_is_not_read_on_past_the_prefix() {
        let e = read_bytes(FsPath::new("/dev/zero")).unwrap_err();
        assert!(matches!(e.problem, Problem::NotAnArtifact), "{e}");
        assert_eq!(
            e.to_string(),
            "/dev/zero: not a reseq artifact (the file does not start with reseq's magic bytes)"
        );
    }

    #[test]
    fn wrong_kind_truncated_corrupted_newer() {
        let (h, t) = sample();
        let (bytes, _) = encode(&h, &t).unwrap();
        assert!(matches!(decode::<crate::Motion>(&bytes), Err(Problem::WrongKind { .. })));
        assert!(matches!(
            decode::<Tangent>(&bytes[..bytes.len() - 1]),
            Err(Problem::Truncated { .. })
        ));
        let mut flipped = bytes.clone();
        flipped[PREFIX_LEN + 3] ^= 0x10;
        assert!(matches!(decode::<Tangent>(&flipped), Err(Problem::Corrupted)));
        let mut newer = bytes.clone();
        newer[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        let found = FORMAT_VERSION + 1;
        assert!(
            matches!(decode::<Tangent>(&newer), Err(Problem::NewerVersion { found: f, .. }) if f == found)
        );
        assert!(matches!(decode::<Tangent>(b"hello"), Err(Problem::NotAnArtifact)));
    }

    #[test]
    fn huge_length_prefix_is_an_error_not_an_abort() {
        // A body whose first Vec length claims 2^60 elements, with a valid checksum.
        let mut body = Vec::new();
        body.push(1u8); // the header's kind: serde variant index 1, Tangent
        body.push(0xfd); // bincode varint marker: a u64 follows (the producer's length)
        body.extend_from_slice(&(1u64 << 60).to_le_bytes());
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&MAGIC);
        bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        bytes.push(ArtifactKind::Tangent as u8);
        bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&body);
        let digest = *blake3::hash(&bytes).as_bytes();
        bytes.extend_from_slice(&digest);
        assert!(matches!(decode::<Tangent>(&bytes), Err(Problem::Decode(_))));
    }

    /// An envelope of `kind` around `body`, with a valid checksum.
    fn sealed(kind: ArtifactKind, body: &[u8]) -> Vec<u8> {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&MAGIC);
        bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        bytes.push(kind as u8);
        bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
        bytes.extend_from_slice(body);
        let digest = *blake3::hash(&bytes).as_bytes();
        bytes.extend_from_slice(&digest);
        bytes
    }

    #[test]
    fn a_forged_string_length_is_refused_before_allocating() {
        // Found by the artifact_decoder fuzz target: a settings key of 1.6 GB in a 90-byte
        // body was allocated in full (under the old 16 GiB limit) before the read failed.
        // Now the limit follows the body's length, so bincode refuses the length itself.
        for claim in [1u64 << 20, 1_687_657_100, (16u64 << 30) - 1] {
            let mut body = vec![1u8, 4]; // kind Tangent, producer of 4 bytes
            body.extend_from_slice(b"fuzz");
            body.extend_from_slice(&[1, b'0', 1]); // version "0", one setting
            body.push(0xfd); // the key's length, a u64
            body.extend_from_slice(&claim.to_le_bytes());
            body.extend_from_slice(b"abc");
            let bytes = sealed(ArtifactKind::Tangent, &body);
            for result in [decode::<Tangent>(&bytes).map(|_| ()), read_header(&bytes).map(|_| ())] {
                match result {
                    Err(Problem::Decode(m)) => assert!(m.contains("LimitExceeded"), "{claim}: {m}"),
                    other => panic!("{claim}: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn the_scaled_limit_accepts_valid_bodies_of_every_size() {
        // Path frames of value 0 are one body byte each but claim 8 bytes of the limit: the
        // densest claims reseq's types make. Sizes cross several rungs of the ladder.
        let header = Header::new(ArtifactKind::Path, "test", "0");
        for len in (0..5000).step_by(37).chain([511, 512, 513, 2047, 2048, 2049, 70_000]) {
            let path = crate::Path {
                frames: vec![0; len.max(1)],
                waypoints: vec![0; len],
                cost: 0.0,
                jumps: 0,
                total_frames: 1,
                notes: vec![],
            };
            let (bytes, _) = encode(&header, &path).unwrap();
            let (_, back, _) = decode::<crate::Path>(&bytes).unwrap();
            assert_eq!(back, path);
            read_header(&bytes).unwrap();
        }
    }

    #[test]
    fn invalid_payload_is_rejected() {
        let (h, mut t) = sample();
        t.frames = 3;
        let (bytes, _) = encode(&h, &t).unwrap();
        assert!(matches!(decode::<Tangent>(&bytes), Err(Problem::Invalid { .. })));
    }

    /// The words of each refusal of the envelope, on bytes crafted from a valid artifact
    /// (issue 13: every message read by a test), through the file reader where a file is
    /// what reaches it.
    #[test]
    fn each_envelope_refusal_reads_as_it_should() {
        let (h, t) = sample();
        let (bytes, _) = encode(&h, &t).unwrap();
        let msg = |b: &[u8]| decode::<Tangent>(b).unwrap_err().to_string();
        let mut older = bytes.clone();
        older[8..12].copy_from_slice(&(FORMAT_VERSION - 1).to_le_bytes());
        assert_eq!(
            msg(&older),
            format!(
                "written in artifact format version {}, which this reseq no longer reads (it \
                 reads version {FORMAT_VERSION}); re-run the stage with this reseq",
                FORMAT_VERSION - 1
            )
        );
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(
            msg(&longer),
            format!("longer than the {} bytes its envelope announces", bytes.len())
        );
        // A body whose header names another kind than the envelope, under a valid checksum.
        let mut body = bytes[PREFIX_LEN..bytes.len() - DIGEST_LEN].to_vec();
        assert_eq!(body[0], 1, "the header's kind comes first: Tangent, serde variant 1");
        body[0] = 0; // Motion
        let mismatched = sealed(ArtifactKind::Tangent, &body);
        let words = "the header inside says it holds a motion artifact, but the envelope says a \
                     tangent artifact";
        assert_eq!(msg(&mismatched), words);
        assert_eq!(read_header(&mismatched).unwrap_err().to_string(), words);
        // Encoding a payload under a header of another kind is refused the same way.
        let wrong = Header::new(ArtifactKind::Motion, "test", "0");
        assert_eq!(encode(&wrong, &t).unwrap_err().to_string(), words);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.art");
        assert_eq!(
            write(&path, &wrong, &t).unwrap_err().to_string(),
            format!("{}: {words}", path.display())
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");

        // An envelope announcing more than the limit is refused from its prefix.
        let mut huge = bytes[..PREFIX_LEN].to_vec();
        huge[13..21].copy_from_slice(&(1u64 << 40).to_le_bytes());
        std::fs::write(&path, &huge).unwrap();
        let expected = (1u64 << 40) + (PREFIX_LEN + DIGEST_LEN) as u64;
        assert_eq!(
            read_bytes(&path).unwrap_err().to_string(),
            format!(
                "{}: the envelope announces {expected} bytes, over the 17179869184-byte limit \
                 for artifacts",
                path.display()
            )
        );
        // Trailing bytes are read (one past the announced length) and refused.
        std::fs::write(&path, &longer).unwrap();
        let e = read::<Tangent>(&path).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "{}: longer than the {} bytes its envelope announces",
                path.display(),
                bytes.len()
            )
        );
    }

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.art");
        let (h, t) = sample();
        write(&p, &h, &t).unwrap();
        let (_, back, _) = read::<Tangent>(&p).unwrap();
        assert_eq!(back, t);
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o644, "outputs must be readable by other users");
        }
    }
}
