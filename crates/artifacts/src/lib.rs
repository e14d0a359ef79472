//! The artifacts that cross reseq's stage boundaries, and the envelope around each.
//!
//! Every stage reads artifacts defined here and writes one; no stage crate knows another.
//! An artifact file is
//!
//! ```text
//! magic (8) | format version u32 LE | kind u8 | body length u64 LE | body | blake3 (32)
//! ```
//!
//! where `body` is bincode 2 (standard config, through serde) of `(Header, payload)` and the
//! trailing blake3 hash covers every byte before it. That hash is the artifact's digest,
//! recorded by the stages that read it (see [`InputRef`]).

pub mod clips;
mod envelope;
pub mod euler;
pub mod floor;
pub mod input;
pub mod kinematics;
pub mod memory;
mod payloads;
pub mod profiles;
pub mod quat;
pub mod settings;
pub mod tvwin;
mod up;

pub use envelope::{
    decode, digest, encode, kind_of, read, read_any_header, read_bytes, read_header, sync_staged,
    write, write_atomic_bytes, write_staged, write_staged_bytes, ArtifactError, Digest, Header,
    InputRef, Problem, FORMAT_VERSION, MAGIC, MAX_ARTIFACT_BYTES, TEMP_PREFIX,
};
pub use payloads::{
    Channel, Distances, Embedding, Geodesics, Graph, Joint, Motion, Neighbours, Path, Skeleton,
    Tangent, ValueText,
};
pub use settings::{Connectivity, GlobalDof, InvalidSetting, Method, Metric, StVariant};
pub use up::Up;

use serde::{de::DeserializeOwned, Serialize};

/// Which artifact a file holds. The discriminant is written into the envelope.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum ArtifactKind {
    Motion = 1,
    Tangent = 2,
    Distances = 3,
    Graph = 4,
    Geodesics = 5,
    Embedding = 6,
    Path = 7,
    Neighbours = 8,
}

impl ArtifactKind {
    pub const ALL: [ArtifactKind; 8] = [
        ArtifactKind::Motion,
        ArtifactKind::Tangent,
        ArtifactKind::Distances,
        ArtifactKind::Graph,
        ArtifactKind::Geodesics,
        ArtifactKind::Embedding,
        ArtifactKind::Path,
        ArtifactKind::Neighbours,
    ];

    pub fn from_u8(value: u8) -> Option<ArtifactKind> {
        ArtifactKind::ALL.into_iter().find(|k| *k as u8 == value)
    }

    pub fn name(self) -> &'static str {
        match self {
            ArtifactKind::Motion => "motion",
            ArtifactKind::Tangent => "tangent",
            ArtifactKind::Distances => "distances",
            ArtifactKind::Graph => "graph",
            ArtifactKind::Geodesics => "geodesics",
            ArtifactKind::Embedding => "embedding",
            ArtifactKind::Path => "path",
            ArtifactKind::Neighbours => "neighbours",
        }
    }
}

impl std::fmt::Display for ArtifactKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A type that can be the payload of an artifact file.
///
/// `validate` is run on every decoded payload, because artifact files are untrusted input: a
/// payload that exists in memory has consistent shapes (no stage indexes out of bounds on a
/// crafted file).
pub trait Payload: Serialize + DeserializeOwned {
    const KIND: ArtifactKind;
    /// Checks the internal consistency of the payload; the message says what is wrong.
    fn validate(&self) -> Result<(), String>;
}
