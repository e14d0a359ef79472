//! One command per stage (`reseq parse`, `tangent`, ...): read the input artifacts, check the
//! budget, run the stage function, write the artifact.

use super::*;

/// Refuses artifacts of different runs read together (see `consistency`).
fn one_run(seen: &[crate::consistency::Seen]) -> Result<()> {
    crate::consistency::check(seen)
}

pub fn cmd_parse(a: &ParseArgs) -> Result<()> {
    // The header depends on the source bytes, so parsing is cheap enough to always redo
    // the hashing; the reuse check compares the whole header.
    let read = read_settings(&a.motion)?;
    let motion = stage_parse(&Source::Files(a.clips.clone()), &read, a.motion.format)?;
    if a.reuse && reusable(&a.out, &motion.header) {
        say!("reused {} <- {}", Motion::KIND, a.out.display());
        return Ok(());
    }
    finish(&a.out, || Ok(motion))
}

pub fn cmd_tangent(a: &TangentArgs) -> Result<()> {
    let s = a.tangent.settings();
    let motion = Loaded::<Motion>::read(&a.motion)?;
    let expected = reseq_tangent::header(&s).input(artifacts::ArtifactKind::Motion, motion.digest);
    stage_cmd(&a.out, a.reuse, expected, || {
        stage_tangent(&motion, &s)
            .with_context(|| format!("tangent stage on {}", a.motion.display()))
    })
}

pub fn cmd_metric(a: &MetricArgs) -> Result<()> {
    let s = metric_settings(&a.metric)?;
    let keep = a.metric.neighbours.unwrap_or(Keep::All);
    let motion = Loaded::<Motion>::read(&a.motion)?;
    let tangent = Loaded::<Tangent>::read(&a.tangent)?;
    one_run(&[motion.seen(&a.motion), tangent.seen(&a.tangent)]).with_context(|| {
        format!("metric stage on {} and {}", a.motion.display(), a.tangent.display())
    })?;
    let frames = motion.payload.frames;
    // Auto here knows no graph settings: the graph stage's defaults.
    let keep = resolve_keep(keep, frames, motion.payload.frame_time, None);
    let expected = metric_header(&s, keep, &motion, &tangent);
    if a.reuse && reusable(&a.out, &expected) {
        say!("reused {} <- {}", expected.kind, a.out.display());
        return Ok(());
    }
    check_metric_memory(frames, tangent.payload.dim, keep, &a.memory)?;
    let made = with_spinner("metric", || stage_metric(&motion, &tangent, &s, keep)).with_context(
        || format!("metric stage on {} and {}", a.motion.display(), a.tangent.display()),
    )?;
    with_spinner("writing", || made.write(&a.out))?;
    say!("ran {} -> {}", made.kind(), a.out.display());
    Ok(())
}

pub fn cmd_graph(a: &GraphArgs) -> Result<()> {
    let s = graph_settings(&a.graph)?;
    // Either kind of the metric stage's output: the file says which.
    let bytes = artifacts::read_bytes(&a.distances)?;
    let name = a.distances.display().to_string();
    let wrap = |problem| artifacts::ArtifactError { path: name.clone(), problem };
    // The prefix names the kind; `decode` then checks the checksum and the payload once.
    let d = match artifacts::kind_of(&bytes).map_err(wrap)? {
        artifacts::ArtifactKind::Neighbours => {
            let (header, payload, digest) = artifacts::decode(&bytes).map_err(wrap)?;
            PoseDistances::Nearest(Loaded { header, payload, digest })
        }
        _ => {
            let (header, payload, digest) = artifacts::decode(&bytes).map_err(wrap)?;
            PoseDistances::All(Loaded { header, payload, digest })
        }
    };
    drop(bytes);
    let expected = reseq_graph::header(&s).input(d.kind(), d.digest());
    stage_cmd(&a.out, a.reuse, expected, || {
        stage_graph(&d, &s).with_context(|| format!("graph stage on {}", a.distances.display()))
    })
}

pub fn cmd_geodesic(a: &GeodesicArgs) -> Result<()> {
    let s = geodesic_settings(&a.landmarks)?;
    let g = Loaded::<Graph>::read(&a.graph)?;
    let expected = reseq_geodesic::header(&s).input(artifacts::ArtifactKind::Graph, g.digest);
    stage_cmd(&a.out, a.reuse, expected, || {
        let n = g.payload.nodes();
        check_geodesic_memory(n, s.landmarks, &a.graph.display().to_string(), &a.memory)?;
        stage_geodesic(&g, &s).with_context(|| format!("geodesic stage on {}", a.graph.display()))
    })
}

pub fn cmd_mds(a: &MdsArgs) -> Result<()> {
    let s = a.mds.settings();
    let geo = Loaded::<Geodesics>::read(&a.geodesics)?;
    let expected = reseq_mds::header(&s).input(artifacts::ArtifactKind::Geodesics, geo.digest);
    stage_cmd(&a.out, a.reuse, expected, || {
        let n = geo.payload.nodes();
        let landmarks = geo.payload.sources.as_ref().map(Vec::len);
        check_mds_memory(n, landmarks, &a.geodesics.display().to_string(), &a.memory)?;
        stage_mds(&geo, &s).with_context(|| format!("mds stage on {}", a.geodesics.display()))
    })
}

pub fn cmd_sequence(a: &SequenceArgs) -> Result<()> {
    let g = Loaded::<Graph>::read(&a.graph)?;
    let e = Loaded::<Embedding>::read(&a.embedding)?;
    let motion = a.motion.as_deref().map(Loaded::<Motion>::read).transpose()?;
    let mut seen = vec![g.seen(&a.graph), e.seen(&a.embedding)];
    if let (Some(m), Some(p)) = (&motion, &a.motion) {
        seen.push(m.seen(p));
    }
    one_run(&seen).with_context(|| {
        format!("sequence stage on {} and {}", a.graph.display(), a.embedding.display())
    })?;
    let s = sequence_settings(&a.sequence, a.mode, Some(g.payload.frame_time))?;
    check_frames(&s, g.payload.total_frames)?;
    let mut expected = reseq_sequence::header(&s)
        .input(artifacts::ArtifactKind::Graph, g.digest)
        .input(artifacts::ArtifactKind::Embedding, e.digest);
    if let (reseq_sequence::Playback::MotionGraph, Some(m)) = (s.playback, &motion) {
        expected = expected.input(artifacts::ArtifactKind::Motion, m.digest);
    }
    stage_cmd(&a.out, a.reuse, expected, || {
        let table_bytes = match (s.playback, &motion) {
            (reseq_sequence::Playback::MotionGraph, Some(m)) => {
                let source = a.motion.as_deref().unwrap_or(&a.graph).display().to_string();
                check_sequence_memory(&m.payload, &g.payload, 0, &source, &a.memory)?
            }
            _ => u128::MAX,
        };
        stage_sequence(&g, &e, motion.as_ref(), &s, table_bytes).with_context(|| {
            format!("sequence stage on {} and {}", a.graph.display(), a.embedding.display())
        })
    })
}

pub fn cmd_postprocess(a: &PostprocessArgs) -> Result<()> {
    // Settings first; the playback (which decides the foot-lock default) is the path's own.
    post_settings(&a.post, a.mode, reseq_sequence::Playback::MotionGraph)?;
    let motion = Loaded::<Motion>::read(&a.motion)?;
    let path = Loaded::<PathArt>::read(&a.path)?;
    one_run(&[motion.seen(&a.motion), path.seen(&a.path)]).with_context(|| {
        format!("postprocess stage on {} and {}", a.motion.display(), a.path.display())
    })?;
    let playback = match path.header.settings.get("playback").map(String::as_str) {
        Some("paper") => reseq_sequence::Playback::Paper,
        Some("forward") => reseq_sequence::Playback::Forward,
        _ => reseq_sequence::Playback::MotionGraph,
    };
    let s = post_settings(&a.post, a.mode, playback)?;
    let frames = path.payload.frames.len();
    check_postprocess_memory(&motion.payload, frames, &a.path.display().to_string(), &a.memory)?;
    let expected = reseq_postprocess::header(&s)
        .input(artifacts::ArtifactKind::Motion, motion.digest)
        .input(artifacts::ArtifactKind::Path, path.digest);
    stage_cmd(&a.out, a.reuse, expected, || {
        stage_postprocess(&motion, &path, &s).with_context(|| {
            format!("postprocess stage on {} and {}", a.motion.display(), a.path.display())
        })
    })
}

pub fn cmd_write_bvh(a: &WriteBvhArgs) -> Result<()> {
    let motion = Loaded::<Motion>::read(&a.motion)?;
    let (text, frames) = match &a.path {
        Some(p) => {
            let path = Loaded::<PathArt>::read(p)?;
            one_run(&[motion.seen(&a.motion), path.seen(p)])?;
            let name = p.display().to_string();
            check_bvh_memory(&motion.payload, &path.payload.frames, &name, &a.memory)?;
            (bvh_text(&motion.payload, &path.payload)?, path.payload.frames.len())
        }
        None => {
            let all: Vec<usize> = (0..motion.payload.frames).collect();
            let name = a.motion.display().to_string();
            check_bvh_memory(&motion.payload, &all, &name, &a.memory)?;
            (bvh_text_all(&motion.payload)?, motion.payload.frames)
        }
    };
    write_text(&a.out, &text)?;
    say!("wrote {} ({frames} frames)", a.out.display());
    Ok(())
}

pub fn cmd_min_k(a: &MinKArgs) -> Result<()> {
    let s = graph_settings(&a.graph)?;
    let metric_s = metric_settings(&a.metric)?;
    let read = read_settings(&a.motion)?;
    let motion = stage_parse(&Source::Files(a.clips.clone()), &read, a.motion.format)?;
    let tangent = stage_tangent(&motion, &a.tangent.settings()).context("tangent stage")?;
    check_metric_memory(motion.payload.frames, tangent.payload.dim, Keep::All, &a.memory)?;
    // The search probes every k up to n - 1: it needs the whole matrix.
    let d = reseq_metric::distances(&motion.payload, &tangent.payload, &metric_s)
        .context("metric stage")?;
    let k = reseq_graph::min_k(&d, &s, a.connectivity).context("graph stage")?;
    if a.json {
        let name = a.connectivity.to_string();
        let json = serde_json::json!({ "k": k, "connectivity": name, "frames": d.frames });
        say!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        say!("{k}");
    }
    Ok(())
}
