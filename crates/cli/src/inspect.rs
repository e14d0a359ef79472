//! `reseq inspect`: what an artifact is, how it was made, and its shape.

use anyhow::Result;
use reseq_artifacts::{self as artifacts, ArtifactKind};
use std::path::Path;

pub fn inspect(path: &Path, json: bool) -> Result<()> {
    let bytes = artifacts::read_bytes(path)?;
    let name = path.display().to_string();
    let wrap = |p| artifacts::ArtifactError { path: name.clone(), problem: p };
    let (header, digest) = artifacts::read_header(&bytes).map_err(wrap)?;
    let shape = match header.kind {
        ArtifactKind::Motion => {
            let (_, m, _) = artifacts::decode::<artifacts::Motion>(&bytes).map_err(wrap)?;
            format!(
                "{} frames x {} channels, {} joints, frame time {} s, clips {:?}, lead-in dropped \
                 {:?}, {} up ({})",
                m.frames,
                m.skeleton.channel_count(),
                m.joint_count(),
                m.frame_time,
                m.clip_starts,
                m.lead_in_dropped,
                m.up,
                if m.up_given { "given" } else { "detected" }
            )
        }
        ArtifactKind::Tangent => {
            let (_, t, _) = artifacts::decode::<artifacts::Tangent>(&bytes).map_err(wrap)?;
            format!("{} frames x {} dims, global {}", t.frames, t.dim, t.global)
        }
        ArtifactKind::Distances => {
            let (_, d, _) = artifacts::decode::<artifacts::Distances>(&bytes).map_err(wrap)?;
            format!("{0} x {0} {1} distances, global {2}", d.frames, d.metric, d.global)
        }
        ArtifactKind::Neighbours => {
            let (_, d, _) = artifacts::decode::<artifacts::Neighbours>(&bytes).map_err(wrap)?;
            format!(
                "{} frames x {} nearest {} distances, global {}",
                d.frames, d.k, d.metric, d.global
            )
        }
        ArtifactKind::Graph => {
            let (_, g, _) = artifacts::decode::<artifacts::Graph>(&bytes).map_err(wrap)?;
            format!(
                "{} nodes of {} frames, {} undirected edges, {}{}, k = {} (minimum {}), {} components",
                g.nodes(),
                g.total_frames,
                g.neighbours.len() / 2,
                g.method,
                g.variant.map(|v| format!(" ({v})")).unwrap_or_default(),
                g.k,
                g.min_k,
                g.components
            )
        }
        ArtifactKind::Geodesics => {
            let (_, g, _) = artifacts::decode::<artifacts::Geodesics>(&bytes).map_err(wrap)?;
            match &g.sources {
                None => format!("{0} x {0} geodesic distances", g.nodes()),
                Some(s) => {
                    format!("{} landmarks x {} nodes geodesic distances", s.len(), g.nodes())
                }
            }
        }
        ArtifactKind::Embedding => {
            let (_, e, _) = artifacts::decode::<artifacts::Embedding>(&bytes).map_err(wrap)?;
            format!(
                "{} nodes x {} dims, elbow {}, eigenvalues {:?}",
                e.nodes(),
                e.dims,
                e.elbow,
                e.eigenvalues
            )
        }
        ArtifactKind::Path => {
            let (_, p, _) = artifacts::decode::<artifacts::Path>(&bytes).map_err(wrap)?;
            format!("{} frames, {} jumps, cost {}", p.frames.len(), p.jumps, p.cost)
        }
    };
    if json {
        // Stable keys (scripts read them), each object sorted by key as the settings are.
        let settings: serde_json::Map<String, serde_json::Value> =
            header.settings.iter().map(|(k, v)| (k.clone(), v.clone().into())).collect();
        let inputs: Vec<serde_json::Value> = header
            .inputs
            .iter()
            .map(|i| serde_json::json!({ "kind": i.kind.to_string(), "digest": i.digest.to_string() }))
            .collect();
        let out = serde_json::json!({
            "file": name,
            "kind": header.kind.to_string(),
            "format_version": artifacts::FORMAT_VERSION,
            "producer": header.producer,
            "producer_version": header.producer_version,
            "digest": digest.to_string(),
            "shape": shape,
            "settings": settings,
            "inputs": inputs,
        });
        say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    say!("file:     {name}");
    say!("kind:     {}", header.kind);
    say!("format:   version {}", artifacts::FORMAT_VERSION);
    say!("producer: {} {}", header.producer, header.producer_version);
    say!("digest:   {digest}");
    say!("shape:    {shape}");
    say!("settings:");
    for (k, v) in &header.settings {
        say!("  {k} = {v}");
    }
    say!("inputs:");
    for i in &header.inputs {
        say!("  {} {}", i.kind, i.digest);
    }
    Ok(())
}
