//! The chain in memory, wired once: every stage of `reseq run` in order on the stage functions
//! of this module's parent, the memory budget checked before each large stage. `run` writes
//! what [`run`] returns; `xtask` and the cross-crate tests call [`run`] (or [`tail`], from an
//! embedding on) with settings parsed from `reseq run`'s own flags ([`settings_from_flags`]),
//! so they compute exactly what the binary computes.

use super::*;

/// Every artifact of a run, in memory, and the settings resolved against the motion.
pub struct Chain {
    pub settings: RunSettings,
    pub motion: Loaded<Motion>,
    pub tangent: Loaded<Tangent>,
    pub distances: PoseDistances,
    pub graph: Loaded<Graph>,
    /// None on the compact route (above 5000 nodes without `--keep-artifacts`), whose f32
    /// geodesics are dropped once embedded.
    pub geodesics: Option<Loaded<Geodesics>>,
    pub embedding: Loaded<Embedding>,
    pub tail: Tail,
    /// Each stage's wall time, in order.
    pub times: Vec<StageTime>,
}

/// The chain from an embedding on: the path, the post-processed motion (None when no
/// post-process is on) and the BVH text of the result.
pub struct Tail {
    pub path: Loaded<PathArt>,
    pub output: Option<Loaded<Motion>>,
    pub bvh: String,
}

/// `reseq run`'s settings from its flags (the clip and `-o` included, as on the command
/// line: `["clip.bvh", "--paper", "--start", "10", "--end", "90", "-o", "out"]`), with clap's
/// defaults and checks: the way the xtask and the tests get the binary's settings.
pub fn settings_from_flags(flags: &[&str]) -> Result<(RunSettings, RunArgs)> {
    let argv = ["reseq", "run"].into_iter().chain(flags.iter().copied());
    let cli = <Cli as clap::Parser>::try_parse_from(argv).map_err(|e| anyhow!("{e}"))?;
    match cli.command {
        Command::Run(args) => Ok((RunSettings::new(&args)?, args)),
        _ => unreachable!("the argument list names `run`"),
    }
}

/// The whole chain on `source`: parse, then every stage, each after the budget check for
/// what it allocates.
pub fn run(source: &Source, mut settings: RunSettings) -> Result<Chain> {
    let mut times = Vec::new();
    let memory = MemoryOpts { max_memory: settings.max_memory };
    let (motion_header, motion) =
        timed(&mut times, "parse", || parse_source(source, &settings.read, settings.format))?;
    settings.resolve(&motion)?;
    let s = &settings;
    let (frames, keep) = (motion.frames, s.neighbours);
    // The motion's digest is taken beside the tangent stage (the tangent's header names it).
    let (motion, tangent) = timed(&mut times, "tangent", || {
        let (motion, linear) = Loaded::beside(motion_header, motion, |m| {
            Ok(reseq_tangent::linearise(m, &s.tangent)?)
        })?;
        let tangent = Loaded::new(tangent_header(&s.tangent, motion.digest), linear)?;
        Ok((motion, tangent))
    })?;
    check_run_memory(frames, tangent.payload.dim, keep, s.geodesic.landmarks, &memory)?;
    let distances =
        timed(&mut times, "metric", || stage_metric(&motion, &tangent, &s.metric, keep))?;
    let graph = timed(&mut times, "graph", || stage_graph(&distances, &s.graph))?;
    // Above COMPACT_NODES the n x n artifacts are not written unless asked for: all-pairs
    // geodesics stay in memory in f32 and the embedding never forms B.
    let compact = s.geodesic.landmarks.is_none()
        && !s.keep_artifacts
        && graph.payload.nodes() > COMPACT_NODES;
    let (geodesics, embedding) = if compact {
        let geo =
            timed(&mut times, "geodesic", || Ok(reseq_geodesic::all_pairs_f32(&graph.payload)?))?;
        let embedding = timed(&mut times, "mds", || stage_mds_f32(geo, &graph, &s.mds))?;
        (None, embedding)
    } else {
        let geodesics = timed(&mut times, "geodesic", || {
            Ok(reseq_geodesic::geodesics(&graph.payload, &s.geodesic)?)
        })?;
        // Their digest is taken beside the embedding (whose header names it).
        let (geodesics, embedding) = timed(&mut times, "mds", || {
            let header = geodesic_header(&s.geodesic, graph.digest);
            let (geodesics, embedded) =
                Loaded::beside(header, geodesics, |g| Ok(reseq_mds::embed(g, &s.mds)?))?;
            let embedding = Loaded::new(mds_header(&s.mds, geodesics.digest), embedded)?;
            Ok((geodesics, embedding))
        })?;
        (Some(geodesics), embedding)
    };
    // What the run keeps in memory through the sequence stage: the pose distances and the
    // geodesics (written at the end).
    let held = match &distances {
        PoseDistances::All(d) => 8 * d.payload.values.len() as u128,
        PoseDistances::Nearest(_) => 0,
    } + geodesics.as_ref().map_or(0, |g| 8 * g.payload.values.len() as u128);
    let tail = tail(&motion, &graph, &embedding, &s.sequence, &s.post, held, &memory, &mut times)?;
    // What the metric stage kept, for the report (`auto` was resolved before it ran).
    settings.neighbours = distances.kept().map_or(Keep::All, Keep::Nearest);
    Ok(Chain { settings, motion, tangent, distances, graph, geodesics, embedding, tail, times })
}

/// The chain from an embedding on: sequence, post-process (unless `post` is off) and the BVH
/// text. `held`: bytes the caller keeps allocated meanwhile (counted against `memory`).
#[allow(clippy::too_many_arguments)]
pub fn tail(
    motion: &Loaded<Motion>,
    graph: &Loaded<Graph>,
    embedding: &Loaded<Embedding>,
    seq: &reseq_sequence::SequenceSettings,
    post: &reseq_postprocess::PostSettings,
    held: u128,
    memory: &MemoryOpts,
    times: &mut Vec<StageTime>,
) -> Result<Tail> {
    let table_bytes = match seq.playback {
        reseq_sequence::Playback::MotionGraph => {
            check_sequence_memory(&motion.payload, &graph.payload, held, "the motion", memory)?
        }
        _ => u128::MAX,
    };
    let path = timed(times, "sequence", || {
        stage_sequence(graph, embedding, Some(motion), seq, table_bytes)
    })?;
    let output = if post.is_off() {
        None
    } else {
        let frames = path.payload.frames.len();
        check_postprocess_memory(&motion.payload, frames, "path.art", memory)?;
        Some(timed(times, "postprocess", || stage_postprocess(motion, &path, post))?)
    };
    let bvh = timed(times, "write-bvh", || match &output {
        Some(out) => bvh_text_all(&out.payload),
        None => bvh_text(&motion.payload, &path.payload),
    })?;
    Ok(Tail { path, output, bvh })
}

/// The motion-quality figures of written BVH text (re-read, so they score exactly what is in
/// the file, post-processed rows included) against its source, along `path`.
pub fn score(bvh: &str, source: &Motion, path: &PathArt) -> Result<reseq_quality::Quality, String> {
    // Read with the source's up axis: a forced `--up` holds for the output too.
    let keep = reseq_mocap::ReadOptions {
        lead_in: reseq_mocap::LeadIn::Keep,
        up: Some(source.up),
        ..Default::default()
    };
    let written = reseq_mocap::parse_bvh(bvh.as_bytes(), "resequenced.bvh", &keep)
        .map_err(|e| e.to_string())?;
    let settings = reseq_quality::QualitySettings::default();
    reseq_quality::quality(&written, Some(&path.frames), source, &settings)
        .map_err(|e| e.to_string())
}

/// The same figures of the source itself, scored with source frames `0..n` (its copied
/// segments are then its clips, its jumps and backward steps 0): the baseline an output is
/// compared with.
pub fn baseline(source: &Motion) -> Result<reseq_quality::Quality, String> {
    let every_frame: Vec<usize> = (0..source.frames).collect();
    let settings = reseq_quality::QualitySettings::default();
    reseq_quality::quality(source, Some(&every_frame), source, &settings).map_err(|e| e.to_string())
}
