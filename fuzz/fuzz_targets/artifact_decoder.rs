//! The artifact decoder on arbitrary bytes: `decode::<P>` for every payload type and
//! `read_header` must return Ok or an error, never panic, abort or make a huge allocation
//! (run with -malloc_limit_mb and -rss_limit_mb, see xtask/src/fuzz.rs).
//!
//! Random bytes almost never carry a matching blake3 checksum, so the input is decoded two
//! ways: as a whole artifact file (the framing checks), and as the body of an envelope this
//! target seals around it for each kind (the bincode decoder and `Payload::validate`). A
//! payload that decodes must encode again, and decoding that gives the same bytes once more.

#![no_main]

use libfuzzer_sys::fuzz_target;
use reseq_artifacts::{
    decode, encode, read_header, ArtifactKind, Distances, Embedding, Geodesics, Graph, Motion,
    Neighbours, Path, Payload, Tangent, FORMAT_VERSION, MAGIC,
};

/// Decodes `bytes` as a `P`; on success checks the encode/decode round trip.
fn one<P: Payload>(bytes: &[u8]) {
    let Ok((header, payload, _)) = decode::<P>(bytes) else { return };
    let (again, _) = match encode(&header, &payload) {
        Ok(x) => x,
        Err(e) => panic!("a decoded {} payload does not encode: {e}", P::KIND),
    };
    let (h2, p2, _) = match decode::<P>(&again) {
        Ok(x) => x,
        Err(e) => panic!("a re-encoded {} payload does not decode: {e}", P::KIND),
    };
    // Compared as bytes, since payloads may hold NaN (which is not equal to itself).
    let (third, _) = match encode(&h2, &p2) {
        Ok(x) => x,
        Err(e) => panic!("a twice-decoded {} payload does not encode: {e}", P::KIND),
    };
    assert!(third == again, "{} payload changed through decode and encode", P::KIND);
}

fn all_kinds(bytes: &[u8]) {
    let _ = read_header(bytes);
    one::<Motion>(bytes);
    one::<Tangent>(bytes);
    one::<Distances>(bytes);
    one::<Graph>(bytes);
    one::<Geodesics>(bytes);
    one::<Embedding>(bytes);
    one::<Path>(bytes);
    one::<Neighbours>(bytes);
}

/// An artifact file of `kind` with `body` and a valid checksum.
fn seal(kind: ArtifactKind, body: &[u8]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(21 + body.len() + 32);
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.push(kind as u8);
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(body);
    let digest = *blake3::hash(&bytes).as_bytes();
    bytes.extend_from_slice(&digest);
    bytes
}

fuzz_target!(|data: &[u8]| {
    // As a file.
    all_kinds(data);
    // As a body. A seed that is a whole artifact file is also tried by its body, so the
    // seed corpus (whole files) reaches the payload decoder from the start.
    let body = match data.strip_prefix(&MAGIC[..]) {
        Some(rest) if rest.len() >= 13 + 32 => &rest[13..rest.len() - 32],
        _ => data,
    };
    for kind in ArtifactKind::ALL {
        all_kinds(&seal(kind, body));
    }
});
