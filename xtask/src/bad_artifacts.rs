//! Malformed artifact files for the bad-input corpus (`fixtures/bad/*.art`).
//!
//! Each is made from a tiny valid motion artifact by one precise damage, so a test can run
//! every file through `reseq tangent` (which expects a motion) and check the error.

use reseq_artifacts::{self as artifacts, ArtifactKind, Channel, Header, Joint, Motion, Skeleton};

fn tiny_motion() -> Motion {
    let joints = vec![
        Joint {
            name: "hip".into(),
            parent: None,
            offset: [0.0, 0.0, 0.0],
            channels: vec![
                Channel::Xposition,
                Channel::Yposition,
                Channel::Zposition,
                Channel::Zrotation,
                Channel::Yrotation,
                Channel::Xrotation,
            ],
            end_site: None,
        },
        Joint {
            name: "lThigh".into(),
            parent: Some(0),
            offset: [0.0, -40.0, 0.0],
            channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
            end_site: Some([0.0, -40.0, 0.0]),
        },
    ];
    let frames = 3;
    Motion {
        sources: vec!["tiny.bvh".into()],
        skeleton: Skeleton { joints },
        frame_time: 1.0 / 120.0,
        frames,
        channels: vec![0.0; frames * 9],
        value_text: Default::default(),
        rotations: vec![[1.0, 0.0, 0.0, 0.0]; frames * 2],
        root_positions: vec![[0.0; 3]; frames],
        height: 80.0,
        clip_starts: vec![0],
        source_frames: (0..frames).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    }
}

fn header(kind: ArtifactKind) -> Header {
    Header::new(kind, "xtask-fixtures", "0")
}

/// Recomputes the trailing checksum, for damage that should get past it.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    let end = bytes.len() - 32;
    let digest = *blake3::hash(&bytes[..end]).as_bytes();
    bytes[end..].copy_from_slice(&digest);
    bytes
}

pub fn all() -> anyhow::Result<Vec<(&'static str, Vec<u8>)>> {
    let motion = tiny_motion();
    let (good, _) = artifacts::encode(&header(ArtifactKind::Motion), &motion)?;
    let mut out = Vec::new();

    out.push(("artifact_truncated.art", good[..good.len() / 2].to_vec()));
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x01;
    out.push(("artifact_one_flipped_byte.art", flipped));
    let mut newer = good.clone();
    newer[8..12].copy_from_slice(&(artifacts::FORMAT_VERSION + 1).to_le_bytes());
    out.push(("artifact_newer_version.art", reseal(newer)));

    let tangent = artifacts::Tangent {
        frames: 1,
        dim: 3,
        values: vec![0.0; 3],
        global: artifacts::GlobalDof::Exclude,
    };
    let (other, _) = artifacts::encode(&header(ArtifactKind::Tangent), &tangent)?;
    out.push(("artifact_of_another_kind.art", other));

    // The header's first field (the kind: serde variant index 0 for Motion, one byte) is
    // followed by the producer string's length prefix: claim 2^60 bytes (bincode varint
    // 0xfd announces a u64).
    let mut huge = good[..21].to_vec();
    let body = [vec![0u8, 0xfd], (1u64 << 60).to_le_bytes().to_vec()].concat();
    huge[13..21].copy_from_slice(&(body.len() as u64).to_le_bytes());
    huge.extend_from_slice(&body);
    huge.extend_from_slice(&[0u8; 32]);
    out.push(("artifact_length_prefix_2_pow_60.art", reseal(huge)));

    let mut bad_shape = motion.clone();
    bad_shape.frames = 4;
    // Encoding does not validate: the damage is a payload whose shapes disagree.
    let (inconsistent, _) = artifacts::encode(&header(ArtifactKind::Motion), &bad_shape)?;
    out.push(("artifact_inconsistent_shapes.art", inconsistent));

    let mut unknown = good.clone();
    unknown[12] = 200;
    out.push(("artifact_unknown_kind.art", reseal(unknown)));
    out.push(("artifact_not_an_artifact.art", b"HIERARCHY\nROOT hip\n".to_vec()));
    out.push(("artifact_empty.art", Vec::new()));
    Ok(out)
}
