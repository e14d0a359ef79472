//! The whole stage chain, in-process through the stage crates' APIs, on a forged artifact
//! set derived from the input: tangent -> metric -> graph -> geodesic -> mds -> sequence ->
//! postprocess -> write-bvh. Every stage must return Ok or an error with a message, never
//! panic, abort or allocate past libFuzzer's limits.
//!
//! The input is read as: 8 setting bytes, then a small clip (frames, a skeleton of up to
//! four joints whose rotation channels may be 1, 2 or 3, channel values from the bytes),
//! written as BVH and parsed as `reseq parse` would. Each artifact is handed on through
//! `encode` and `decode` (as through files); one of them, chosen by a setting byte, is
//! replaced by the rest of the input sealed as that kind with a valid checksum (a forged
//! artifact), when that decodes and validates. Before each stage whose memory grows with
//! its input the crate's own `peak_bytes` is checked against a 256 MiB budget, as the CLI
//! checks `--max-memory`.

#![no_main]

use libfuzzer_sys::fuzz_target;
use reseq_artifacts::{
    decode, encode, ArtifactKind, Embedding, Geodesics, Graph, Header, Metric, Motion, Path,
    Payload, Tangent, FORMAT_VERSION, MAGIC,
};
use std::fmt::Write as _;

const BUDGET: u128 = 256 << 20;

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

/// The payload as the next stage reads it from a file: encoded, then decoded; or, at the
/// forged stage, the forged body when it decodes and validates.
fn hand_on<P: Payload>(p: P, forged: Option<&[u8]>) -> Option<P> {
    if let Some(body) = forged {
        if let Ok((_, f, _)) = decode::<P>(&seal(P::KIND, body)) {
            return Some(f);
        }
    }
    let header = Header::new(P::KIND, "fuzz", "0");
    let (bytes, _) = encode(&header, &p).expect("a stage's output encodes");
    match decode::<P>(&bytes) {
        Ok((_, back, _)) => Some(back),
        Err(e) => panic!("a stage's {} output does not decode: {e}", P::KIND),
    }
}

/// A stage error: its message must say something.
fn refused(e: impl std::fmt::Display) -> Option<()> {
    assert!(!e.to_string().trim().is_empty(), "an error without a message");
    None
}

const ROT: [&str; 3] = ["Zrotation", "Xrotation", "Yrotation"];

/// A small BVH clip from the bytes: a root with position and three rotations, then up to
/// three joints in a chain, each with the rotation channels the mask byte keeps.
fn clip(settings: &[u8], values: &[u8]) -> String {
    let frames = 2 + usize::from(settings[0] % 40);
    let joints = 1 + usize::from(settings[1] % 4);
    let mut out = String::from("HIERARCHY\nROOT root\n{\n OFFSET 0 0 0\n");
    out.push_str(" CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    let mut channels = 6;
    for j in 1..joints {
        let mask = (settings[2] >> (2 * j)) % 8;
        let kept: Vec<&str> = (0..3).filter(|k| mask & (1 << k) != 0).map(|k| ROT[k]).collect();
        let _ = writeln!(out, "JOINT j{j}\n{{\n OFFSET 0 {} 0", -(j as i32) * 10);
        let _ = writeln!(out, " CHANNELS {} {}", kept.len(), kept.join(" "));
        channels += kept.len();
    }
    out.push_str("End Site\n{\n OFFSET 0 -5 2\n}\n");
    for _ in 1..joints {
        out.push_str("}\n");
    }
    out.push_str("}\n");
    let _ = writeln!(out, "MOTION\nFrames: {frames}\nFrame Time: 0.0166667");
    for f in 0..frames {
        let row: Vec<String> = (0..channels)
            .map(|c| {
                let b = values.get((f * channels + c) % values.len().max(1)).copied().unwrap_or(0);
                // A walk forward plus the byte's wobble; degrees for rotations.
                let v = f64::from(b as i8) * 0.7 + if c == 2 { f as f64 * 3.0 } else { 0.0 };
                format!("{v}")
            })
            .collect();
        out.push_str(&row.join(" "));
        out.push('\n');
    }
    out
}

fn chain(data: &[u8]) -> Option<()> {
    if data.len() < 8 {
        return None;
    }
    let (settings, rest) = data.split_at(8);
    let (values, forged) = rest.split_at(rest.len() / 2);
    let forge_at = settings[3] % 8;
    let forged_for = |stage: u8| (forge_at == stage).then_some(forged);

    let opts =
        reseq_mocap::ReadOptions { lead_in: reseq_mocap::LeadIn::Keep, ..Default::default() };
    let text = clip(settings, values);
    let motion = match reseq_mocap::parse_bvh(text.as_bytes(), "fuzz.bvh", &opts) {
        Ok(m) => m,
        Err(e) => return refused(e),
    };
    let motion = hand_on(motion, forged_for(0))?;

    let global = if settings[4] & 1 == 0 {
        reseq_artifacts::GlobalDof::Exclude
    } else {
        reseq_artifacts::GlobalDof::Include
    };
    let tangent =
        match reseq_tangent::linearise(&motion, &reseq_tangent::TangentSettings { global }) {
            Ok(t) => t,
            Err(e) => return refused(e),
        };
    let tangent: Tangent = hand_on(tangent, forged_for(1))?;

    let n = motion.frames;
    let metric = if settings[4] & 2 == 0 { Metric::L2 } else { Metric::Lee };
    let ms = reseq_metric::MetricSettings::new(metric);
    let nearest = settings[4] & 4 != 0;
    let k = 1 + usize::from(settings[5] % 8);
    if reseq_metric::peak_bytes(n, tangent.dim, nearest.then_some(k + 2), 1) > BUDGET {
        return None;
    }
    let gs = reseq_graph::GraphSettings {
        k: if settings[5] & 0x80 == 0 {
            reseq_graph::KChoice::Fixed(k)
        } else {
            reseq_graph::KChoice::Auto
        },
        keep_largest: settings[4] & 8 != 0,
        method: if settings[4] & 16 == 0 {
            reseq_artifacts::Method::Isomap
        } else {
            reseq_artifacts::Method::StIsomap
        },
        ..Default::default()
    };
    let graph = if nearest {
        let nb = match reseq_metric::nearest(&motion, &tangent, &ms, k + 2) {
            Ok(nb) => nb,
            Err(e) => return refused(e),
        };
        let nb = hand_on(nb, forged_for(2))?;
        reseq_graph::build_from_neighbours(&nb, &gs)
    } else {
        let d = match reseq_metric::distances(&motion, &tangent, &ms) {
            Ok(d) => d,
            Err(e) => return refused(e),
        };
        let d = hand_on(d, forged_for(2))?;
        reseq_graph::build(&d, &gs)
    };
    let graph: Graph = match graph {
        Ok(g) => hand_on(g, forged_for(3))?,
        Err(e) => return refused(e),
    };

    let nodes = graph.nodes();
    let landmarks = (settings[6] & 1 != 0).then(|| 1 + usize::from(settings[6] >> 1) % 16);
    if reseq_geodesic::peak_bytes(nodes, landmarks, 1) > BUDGET {
        return None;
    }
    let geo = match reseq_geodesic::geodesics(
        &graph,
        &reseq_geodesic::GeodesicSettings { landmarks, ..Default::default() },
    ) {
        Ok(g) => g,
        Err(e) => return refused(e),
    };
    let geo: Geodesics = hand_on(geo, forged_for(4))?;

    let sources = geo.sources.as_ref().map(Vec::len);
    if reseq_mds::peak_bytes(geo.nodes(), sources, 1) > BUDGET {
        return None;
    }
    let dims = match settings[7] % 4 {
        0 => reseq_mds::Dims::Auto,
        d => reseq_mds::Dims::Fixed(usize::from(d)),
    };
    let emb = match reseq_mds::embed(&geo, &reseq_mds::MdsSettings { dims }) {
        Ok(e) => e,
        Err(e) => return refused(e),
    };
    let emb: Embedding = hand_on(emb, forged_for(5))?;

    let total = graph.total_frames;
    let playback = match settings[7] >> 6 {
        0 => reseq_sequence::Playback::Paper,
        1 => reseq_sequence::Playback::Forward,
        _ => reseq_sequence::Playback::MotionGraph,
    };
    let ss = reseq_sequence::SequenceSettings {
        start: usize::from(settings[0]) % total.max(1),
        end: usize::from(settings[1]) % total.max(1),
        min_frames: (settings[7] & 4 != 0).then(|| (usize::from(settings[6]) * 2).min(4 * total)),
        playback,
        ..Default::default()
    };
    let path = match playback {
        reseq_sequence::Playback::MotionGraph => {
            let need = reseq_sequence::motion_graph::peak_bytes(&motion, &graph, 1);
            if need > BUDGET {
                return None;
            }
            reseq_sequence::motion_graph::plan_within(&graph, &emb, &motion, &ss, BUDGET - need)
        }
        _ => reseq_sequence::resequence(&graph, &emb, &ss),
    };
    let path: Path = match path {
        Ok(p) => hand_on(p, forged_for(6))?,
        Err(e) => return refused(e),
    };

    if reseq_postprocess::peak_bytes(&motion, path.frames.len()) > BUDGET
        || 2 * reseq_mocap::bvh_bytes(&motion, &path.frames) > BUDGET
    {
        return None;
    }
    let post = reseq_postprocess::PostSettings {
        root: reseq_postprocess::RootMode::Reintegrate,
        blend: reseq_postprocess::Blend::Inertialize,
        foot_lock: settings[7] & 8 != 0,
        heading: if settings[7] & 16 != 0 {
            reseq_postprocess::Heading::MatchSource
        } else {
            reseq_postprocess::Heading::Free
        },
        ..Default::default()
    };
    match reseq_postprocess::postprocess(&motion, &path, &post) {
        Ok(out) => {
            let out: Motion = hand_on(out, forged_for(7))?;
            let all: Vec<usize> = (0..out.frames).collect();
            if 2 * reseq_mocap::bvh_bytes(&out, &all) <= BUDGET {
                if let Err(e) = reseq_mocap::write_bvh(&out, &all) {
                    refused(e);
                }
            }
        }
        Err(e) => {
            refused(e);
        }
    }
    match reseq_mocap::write_bvh(&motion, &path.frames) {
        // Copied rows read back exactly, with each joint's own channels.
        Ok(text) => {
            let back = reseq_mocap::parse_bvh(text.as_bytes(), "out.bvh", &opts)
                .expect("a written path reads back");
            assert_eq!(back.skeleton.channel_count(), motion.skeleton.channel_count());
        }
        Err(e) => return refused(e),
    }
    Some(())
}

fuzz_target!(|data: &[u8]| {
    let _ = chain(data);
});
