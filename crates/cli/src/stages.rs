//! Wiring: settings from arguments, one function per stage, and the commands built on them.
//!
//! A stage function takes the loaded input artifact(s) and returns the output header and
//! payload; the commands decide whether the artifact is written to a file or handed on in
//! memory (`run`). Either way the bytes of every artifact are the same.

use crate::args::*;
use crate::report::{Report, StageTime};
use crate::OutputError;
use anyhow::{anyhow, bail, Context, Result};
use reseq_artifacts::{
    self as artifacts, Digest, Embedding, Geodesics, Graph, Header, Motion, Path as PathArt,
    Payload, Tangent,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The synthetic walk that `reseq demo` runs on, so that it works on a fresh machine.
const DEMO_CLIP: &[u8] = include_bytes!("../../../fixtures/walk.bvh");
const DEMO_NAME: &str = "walk.bvh (built-in synthetic fixture)";
/// The demo's request: the default command lengthening the walk (360 frames) three times,
/// ending before it starts.
const DEMO_START: usize = 200;
const DEMO_END: usize = 40;
const DEMO_FRAMES: usize = 1080;

/// A payload with the header it was written with and its digest.
pub struct Loaded<P> {
    pub header: Header,
    pub payload: P,
    pub digest: Digest,
}

impl<P: Payload> Loaded<P> {
    fn read(path: &Path) -> Result<Loaded<P>> {
        let (header, payload, digest) = artifacts::read::<P>(path)?;
        Ok(Loaded { header, payload, digest })
    }

    /// Computes the digest of the payload's artifact bytes, streamed through the hasher (an
    /// n x n matrix is not encoded into a second copy in memory).
    fn new(header: Header, payload: P) -> Result<Loaded<P>> {
        let digest = artifacts::digest(&header, &payload)
            .map_err(|e| OutputError(format!("cannot encode {}: {e}", P::KIND)))?;
        Ok(Loaded { header, payload, digest })
    }

    fn write(&self, path: &Path) -> Result<()> {
        crate::safe_io::write_artifact(path, &self.header, &self.payload)
    }
}

pub fn set_threads(threads: usize) -> Result<()> {
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    let cap = crate::safe_io::thread_cap();
    let threads = if threads > cap {
        eprintln!("note: --threads {threads} capped at {cap} (4 per core)");
        cap
    } else {
        threads
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .map_err(|e| anyhow!("cannot set up {threads} worker threads: {e}"))
}

// ---------- settings from arguments (validated before any work) ----------

fn read_options(o: &MotionOpts) -> Result<reseq_mocap::ReadOptions> {
    let lead_in = o.lead_in;
    if let Some(t) = o.frame_time {
        if !(t.is_finite() && t > 0.0) {
            bail!("--frame-time must be a positive number of seconds, not {t}");
        }
    }
    if o.every == 0 {
        bail!("--every must be at least 1");
    }
    let l = &o.limits;
    Ok(reseq_mocap::ReadOptions {
        lead_in,
        frame_time: o.frame_time,
        every: o.every,
        limits: reseq_mocap::Limits {
            max_file_bytes: l.max_file_bytes,
            max_joints: l.max_joints,
            max_depth: l.max_depth,
            max_channels: l.max_channels,
        },
        up: o.up.map(crate::args::UpArg::axis),
    })
}

/// A BVH error, with the flag that raises the limit when a limit was hit: the mocap crate
/// knows its limits but not the command line that sets them.
fn mocap_error(e: reseq_mocap::MocapError) -> anyhow::Error {
    use reseq_mocap::MocapError as M;
    let flag = match &e {
        M::FileTooLarge { .. } => Some("--max-file-bytes"),
        M::TooManyJoints { .. } => Some("--max-joints"),
        M::TooDeep { .. } => Some("--max-depth"),
        M::TooManyChannels { .. } => Some("--max-channels"),
        _ => None,
    };
    match flag {
        Some(flag) => anyhow!("{e} (raise the limit with {flag})"),
        None => e.into(),
    }
}

fn tangent_settings(o: &TangentOpts) -> reseq_tangent::TangentSettings {
    reseq_tangent::TangentSettings {
        global: match o.global {
            GlobalArg::Include => artifacts::GlobalDof::Include,
            GlobalArg::Exclude => artifacts::GlobalDof::Exclude,
        },
    }
}

fn metric_settings(o: &MetricOpts) -> Result<reseq_metric::MetricSettings> {
    if !(o.velocity_weight.is_finite() && o.velocity_weight >= 0.0) {
        bail!("--velocity-weight must be a non-negative number, not {}", o.velocity_weight);
    }
    Ok(reseq_metric::MetricSettings {
        metric: match o.metric {
            MetricArg::L2 => artifacts::Metric::L2,
            MetricArg::Lee => artifacts::Metric::Lee,
        },
        velocity_weight: o.velocity_weight,
        joint_map: o.joint_map.as_deref().map(parse_joint_map).transpose()?,
    })
}

/// Above this many frames `--neighbours auto` keeps lists: the n x n matrix would be over
/// 200 MB (and its stages quadratic in time).
const AUTO_ALL_FRAMES: usize = 5000;

fn keep_choice(o: &MetricOpts, default: Keep) -> Result<Keep> {
    Ok(o.neighbours.unwrap_or(default))
}

/// `Auto` resolved for a motion of `frames` frames: lists long enough for the graph at a
/// fixed k (ST-Isomap skips each chosen neighbour's window of 2 tvwin + 1 frames), at least
/// 64; with `k` auto, the minimum is searched among them.
fn resolve_keep(keep: Keep, frames: usize, frame_time: f64, g: Option<&GraphOpts>) -> Result<Keep> {
    if keep != Keep::Auto {
        return Ok(keep);
    }
    if frames <= AUTO_ALL_FRAMES {
        return Ok(Keep::All);
    }
    let Some(g) = g else { return Ok(Keep::Nearest(64)) };
    let s = graph_settings(g)?;
    let k = match s.k {
        reseq_graph::KChoice::Fixed(k) => k,
        reseq_graph::KChoice::Auto => 8,
    };
    let want = match s.method {
        artifacts::Method::Isomap => k,
        artifacts::Method::StIsomap => {
            let window = 2 * reseq_graph::resolved_tvwin(&s, frame_time) + 1;
            (k + 1).saturating_mul(window)
        }
    };
    Ok(Keep::Nearest(want.max(64)))
}

/// `hips=L,R knees=L,R shoulders=L,R elbows=L,R`, the form `JointMap` displays as (and records
/// in the artifact header).
fn parse_joint_map(text: &str) -> Result<reseq_metric::JointMap> {
    let usage = "--joint-map must be `hips=L,R knees=L,R shoulders=L,R elbows=L,R` (joint names, \
                 left then right)";
    let mut found: [Option<[String; 2]>; 4] = Default::default();
    let roles = ["hips", "knees", "shoulders", "elbows"];
    for part in text.split_whitespace() {
        let (role, names) =
            part.split_once('=').ok_or_else(|| anyhow!("{usage}; `{part}` has no `=`"))?;
        let at = roles
            .iter()
            .position(|r| *r == role)
            .ok_or_else(|| anyhow!("{usage}; unknown role `{role}`"))?;
        let (l, r) = names
            .split_once(',')
            .filter(|(l, r)| !l.is_empty() && !r.is_empty() && !r.contains(','))
            .ok_or_else(|| anyhow!("{usage}; `{part}` must name two joints, `L,R`"))?;
        if found[at].replace([l.to_owned(), r.to_owned()]).is_some() {
            bail!("{usage}; `{role}` is given twice");
        }
    }
    let [hips, knees, shoulders, elbows] = found;
    let missing = |i: usize| anyhow!("{usage}; `{}` is missing", roles[i]);
    Ok(reseq_metric::JointMap {
        hips: hips.ok_or_else(|| missing(0))?,
        knees: knees.ok_or_else(|| missing(1))?,
        shoulders: shoulders.ok_or_else(|| missing(2))?,
        elbows: elbows.ok_or_else(|| missing(3))?,
    })
}

fn graph_settings(o: &GraphOpts) -> Result<reseq_graph::GraphSettings> {
    let k = o.k;
    for (name, v) in [("--c-atn", o.c_atn), ("--c-ctn", Some(o.c_ctn))] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                bail!("{name} must be a positive number, not {v}");
            }
        }
    }
    if o.tvwin == Some(0) {
        bail!("--tvwin must be at least 1 frame");
    }
    Ok(reseq_graph::GraphSettings {
        method: match o.method {
            MethodArg::Isomap => artifacts::Method::Isomap,
            MethodArg::StIsomap => artifacts::Method::StIsomap,
        },
        variant: match o.st_variant {
            VariantArg::Jenkins => artifacts::StVariant::Jenkins,
            VariantArg::Reweight => artifacts::StVariant::Reweight,
        },
        k,
        c_atn: o.c_atn,
        c_ctn: o.c_ctn,
        tvwin: o.tvwin,
        keep_largest: o.keep_largest,
        connect: o.connect,
    })
}

fn mds_settings(o: &MdsOpts) -> Result<reseq_mds::MdsSettings> {
    Ok(reseq_mds::MdsSettings { dims: o.dims })
}

fn geodesic_settings(o: &LandmarkOpts) -> Result<reseq_geodesic::GeodesicSettings> {
    if o.landmarks == Some(0) {
        bail!("--landmarks must be at least 1 (leave it out for all-pairs geodesics)");
    }
    Ok(reseq_geodesic::GeodesicSettings { landmarks: o.landmarks })
}

/// The sequence stage's settings. `frame_time` turns `--seconds` into frames; before the
/// motion is read (None) only the values are checked.
fn sequence_settings(
    o: &SequenceOpts,
    mode: ModeOpts,
    frame_time: Option<f64>,
) -> Result<reseq_sequence::SequenceSettings> {
    if !(o.jump_cost.is_finite() && o.jump_cost >= 0.0) {
        bail!("--jump-cost must be a finite number >= 0, not {}", o.jump_cost);
    }
    for (flag, v) in [("--threshold", o.threshold), ("--penalty", o.penalty), ("--dwell", o.dwell)]
    {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} must be a finite number >= 0, not {v}");
        }
    }
    if let Some(sec) = o.seconds {
        if !(sec.is_finite() && sec > 0.0) {
            bail!("--seconds must be a finite number of seconds > 0, not {sec}");
        }
    }
    let min_frames = match (o.frames, o.seconds, frame_time) {
        (Some(f), _, _) => Some(f),
        (None, Some(sec), Some(dt)) => Some(((sec / dt).round() as usize).max(1)),
        _ => None,
    };
    let playback = o.playback.unwrap_or(if mode.paper {
        PlaybackArg::Paper
    } else {
        PlaybackArg::MotionGraph
    });
    Ok(reseq_sequence::SequenceSettings {
        start: o.start,
        end: o.end,
        min_frames,
        via: o.via.clone(),
        playback: match playback {
            PlaybackArg::Paper => reseq_sequence::Playback::Paper,
            PlaybackArg::Forward => reseq_sequence::Playback::Forward,
            PlaybackArg::MotionGraph => reseq_sequence::Playback::MotionGraph,
        },
        jump_cost: o.jump_cost,
        threshold: o.threshold,
        penalty: o.penalty,
        dwell: o.dwell,
        seed: o.seed,
    })
}

/// The post-processing settings: re-integrated root and inertialized jumps unless --paper.
fn post_settings(
    o: &PostOpts,
    mode: ModeOpts,
    playback: reseq_sequence::Playback,
) -> Result<reseq_postprocess::PostSettings> {
    if !(o.blend_window.is_finite() && o.blend_window >= 0.0) {
        bail!("--blend-window must be a finite number of seconds >= 0, not {}", o.blend_window);
    }
    let root = o.root.unwrap_or(if mode.paper { RootArg::Source } else { RootArg::Reintegrate });
    let blend = o.blend.unwrap_or(if mode.paper { BlendArg::None } else { BlendArg::Inertialize });
    Ok(reseq_postprocess::PostSettings {
        root: match root {
            RootArg::Source => reseq_postprocess::RootMode::Source,
            RootArg::Reintegrate => reseq_postprocess::RootMode::Reintegrate,
        },
        blend: match blend {
            BlendArg::None => reseq_postprocess::Blend::None,
            BlendArg::Inertialize => reseq_postprocess::Blend::Inertialize,
            BlendArg::Crossfade => reseq_postprocess::Blend::Crossfade,
        },
        blend_window: o.blend_window,
        match_heading: o.heading == HeadingArg::MatchSource,
        // Measured on 16_15 (st-isomap, 23 -> 373, 525 frames, paper + reintegrate +
        // inertialize): discontinuity mean 2.32 without locking, 5.10 with it.
        foot_lock: o.foot_lock.unwrap_or(if playback == reseq_sequence::Playback::Paper {
            Switch::Off
        } else {
            Switch::On
        }) == Switch::On,
    })
}

/// Checks frame numbers against the motion before the expensive stages run.
fn check_frames(o: &SequenceOpts, n: usize) -> Result<()> {
    // The graph stage refuses one frame too (it has no neighbours); saying so here, before
    // the other stages run, can also say why there is only one.
    if n < 2 {
        bail!(
            "the motion has {n} frame(s) after the lead-in is dropped and --every is applied; \
             re-sequencing needs at least 2 (try --lead-in keep, or a smaller --every)"
        );
    }
    let named = [("--start", o.start), ("--end", o.end)]
        .into_iter()
        .chain(o.via.iter().map(|&v| ("--via", v)));
    for (flag, f) in named {
        if f >= n {
            bail!(
                "{flag} {f} is out of range: the motion has {n} frames (0..={}, counted after \
                 the lead-in)",
                n.saturating_sub(1)
            );
        }
    }
    if o.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    Ok(())
}

// ---------- the memory budget ----------

/// Worker threads the parallel stages run on: each may hold a matrix product's scratch.
fn threads() -> usize {
    rayon::current_num_threads()
}

/// Half of the physical memory (MemTotal of /proc/meminfo, or 8 GiB where that cannot be
/// read), and under an address-space limit (`ulimit -v`) no more than 7/8 of what the
/// limit leaves: the process's own mappings (code, thread stacks, allocator arenas) count
/// against that limit too, so a budget of all of it would still abort in the allocator.
fn default_memory_budget() -> u64 {
    let half_ram = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find_map(|l| l.strip_prefix("MemTotal:"))?;
            line.trim().strip_suffix("kB")?.trim().parse::<u64>().ok()
        })
        .map_or(8 << 30, |kb| kb.saturating_mul(1024) / 2);
    half_ram.min(address_space_left().map_or(u64::MAX, |left| left / 8 * 7))
}

/// Bytes of address space left under the soft `RLIMIT_AS` (from /proc/self/limits), minus
/// what is mapped already (VmSize of /proc/self/status); None without a limit.
fn address_space_left() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    let soft: u64 = line.split_whitespace().nth(3)?.parse().ok()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmSize:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    Some(soft.saturating_sub(kb.saturating_mul(1024)))
}

/// Fails before a stage allocates `need` bytes that would not fit the budget, rather than
/// letting the allocator abort the process (or the machine swap). `subject` says what the
/// stage works on ("1000 frames", "path.art's 10000000 frames"), `what` which buffers the
/// bytes are.
fn check_bytes(stage: &str, subject: &str, need: u128, what: &str, o: &MemoryOpts) -> Result<()> {
    let budget = memory_budget(o);
    if need > u128::from(budget) {
        bail!(
            "{stage} on {subject} needs about {need} bytes ({what}) but the memory budget is \
             {budget} bytes: raise it with --max-memory (bytes, or 4G, 512M), or use fewer frames (--every N \
             when parsing, or a shorter clip)"
        );
    }
    Ok(())
}

/// `--max-memory`, or the default budget.
fn memory_budget(o: &MemoryOpts) -> u64 {
    o.max_memory.unwrap_or_else(default_memory_budget)
}

/// The motion-graph planner on `motion` and `graph`, beside `held` bytes the caller keeps
/// (a run's distances and geodesics); returns what is left of the budget for the planner's
/// exact-length tables, which it checks itself once it knows its decision frames.
fn check_sequence_memory(
    motion: &Motion,
    graph: &Graph,
    held: u128,
    source: &str,
    o: &MemoryOpts,
) -> Result<u128> {
    let need = reseq_sequence::motion_graph::peak_bytes(motion, graph, threads()) + held;
    let n = motion.frames;
    let what = if held > 0 {
        format!("the features, candidates and transitions of {n} frames, beside {held} bytes of the run's matrices")
    } else {
        format!("the features, candidates and transitions of {n} frames")
    };
    check_bytes("the sequence stage", &format!("{source}'s {n} frames"), need, &what, o)?;
    Ok(u128::from(memory_budget(o)) - need)
}

/// The metric stage: the matrix (or the lists), and the products' scratch on every thread.
fn check_metric_memory(n: usize, dim: usize, keep: Keep, o: &MemoryOpts) -> Result<()> {
    let k = match keep {
        Keep::Nearest(k) => Some(k),
        _ => None,
    };
    let need = reseq_metric::peak_bytes(n, dim, k, threads());
    let what = match k {
        Some(k) => format!("the {k} nearest of {n} frames, with the products' scratch"),
        None => format!("a {n} x {n} matrix, with the products' scratch"),
    };
    check_bytes("the metric stage", &format!("{n} frames"), need, &what, o)
}

/// The geodesic stage on `n` nodes (`landmarks` rows, or all pairs).
/// `source` names the graph artifact that implies the node count.
fn check_geodesic_memory(
    n: usize,
    landmarks: Option<usize>,
    source: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let need = reseq_geodesic::peak_bytes(n, landmarks, threads());
    let rows = landmarks.map_or(n, |l| l.min(n));
    let what = format!("a {rows} x {n} matrix and the searches' heaps");
    check_bytes("the geodesic stage", &format!("{source}'s {n} nodes"), need, &what, o)
}

/// The mds stage on `n` nodes (`landmarks` rows, or the whole matrix).
/// `source` names the geodesics artifact that implies the node count.
fn check_mds_memory(
    n: usize,
    landmarks: Option<usize>,
    source: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let need = reseq_mds::peak_bytes(n, landmarks, threads());
    let rows = landmarks.map_or(n, |l| l.min(n));
    let what = format!("the {rows} x {n} geodesics, B, the eigenvectors and their scratch");
    check_bytes("the mds stage", &format!("{source}'s {n} nodes"), need, &what, o)
}

/// Postprocess on a path of `frames` frames (`path` names the artifact that implies them).
fn check_postprocess_memory(
    motion: &Motion,
    frames: usize,
    path: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let need = reseq_postprocess::peak_bytes(motion, frames);
    let what = format!("the output clip of {frames} frames and its computed poses");
    check_bytes("the postprocess stage", &format!("{path}'s {frames} frames"), need, &what, o)
}

/// The BVH text of `frames` of `motion` (`source` names the artifact that implies them):
/// twice its exact length, as the text grows by doubling.
fn check_bvh_memory(motion: &Motion, frames: &[usize], source: &str, o: &MemoryOpts) -> Result<()> {
    let text = reseq_mocap::bvh_bytes(motion, frames);
    let what = format!("BVH text of {text} bytes, held up to twice while it grows");
    let subject = format!("{source}'s {} frames", frames.len());
    check_bytes("write-bvh", &subject, 2 * text, &what, o)
}

// ---------- the stages ----------

/// Where the BVH text of a clip comes from.
pub enum Source {
    Files(Vec<PathBuf>),
    Embedded { name: &'static str, bytes: &'static [u8] },
}

fn stage_parse(source: &Source, opts: &MotionOpts) -> Result<Loaded<Motion>> {
    let read = read_options(opts)?;
    let mut header = reseq_mocap::header(&read);
    let motion = match source {
        Source::Files(paths) => {
            let mut motions = Vec::with_capacity(paths.len());
            // An `.amc` takes its skeleton from the nearest `.asf` before it on the command
            // line, so `05.asf 05_01.amc 05_14.amc` is a two-clip library.
            let mut skeleton: Option<(String, Vec<u8>)> = None;
            crate::stdin::check_once(paths)?;
            for (i, p) in paths.iter().enumerate() {
                use crate::stdin::Kind;
                // `-` is standard input, read through the same bounded reader; its kind comes
                // from --format or its content, a file's from its extension.
                let (bytes, kind, name) = if crate::stdin::is_stdin(p) {
                    let bytes = crate::stdin::read(read.limits.max_file_bytes)?;
                    let kind = crate::stdin::kind(&bytes, opts.format, skeleton.is_some())?;
                    (bytes, kind, crate::stdin::NAME.to_owned())
                } else {
                    let kind = match extension(p).as_str() {
                        "asf" => Kind::Asf,
                        "amc" => Kind::Amc,
                        _ => Kind::Bvh,
                    };
                    let bytes = crate::safe_io::read_input(p, read.limits.max_file_bytes)?;
                    (bytes, kind, p.display().to_string())
                };
                header = header
                    .setting(&format!("source.{i}"), &name)
                    .setting(&format!("source.{i}.blake3"), blake3_hex(&bytes));
                match kind {
                    Kind::Asf => skeleton = Some((name, bytes)),
                    Kind::Amc => {
                        let Some((asf, asf_bytes)) = &skeleton else {
                            bail!(
                                "{name}: an .amc motion needs its .asf skeleton before it on the \
                                 command line (for example `16.asf 16_15.amc`)"
                            );
                        };
                        motions.push(
                            reseq_mocap::parse_asf_amc(asf_bytes, asf, &bytes, &name, &read)
                                .map_err(mocap_error)?,
                        );
                    }
                    Kind::Bvh => motions
                        .push(reseq_mocap::parse_bvh(&bytes, &name, &read).map_err(mocap_error)?),
                }
            }
            if let (Some((asf, _)), true) = (&skeleton, motions.is_empty()) {
                bail!("{asf}: an .asf skeleton needs at least one .amc motion after it");
            }
            if motions.len() == 1 {
                motions.pop().ok_or_else(|| anyhow!("no clip given"))?
            } else {
                reseq_mocap::concat(motions)?
            }
        }
        Source::Embedded { name, bytes } => {
            header = header.setting("source.0", name).setting("source.0.blake3", blake3_hex(bytes));
            reseq_mocap::parse_bvh(bytes, name, &read).map_err(mocap_error)?
        }
    };
    Loaded::new(header, motion)
}

/// The lower-case extension of a path ("" when it has none).
fn extension(p: &Path) -> String {
    p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

fn blake3_hex(bytes: &[u8]) -> String {
    Digest(*blake3::hash(bytes).as_bytes()).to_string()
}

fn stage_tangent(motion: &Loaded<Motion>, o: &TangentOpts) -> Result<Loaded<Tangent>> {
    let s = tangent_settings(o);
    let header = reseq_tangent::header(&s).input(artifacts::ArtifactKind::Motion, motion.digest);
    Loaded::new(header, reseq_tangent::linearise(&motion.payload, &s)?)
}

/// What the metric stage made: the whole matrix or the nearest-neighbour lists.
pub enum PoseDistances {
    All(Loaded<artifacts::Distances>),
    Nearest(Loaded<artifacts::Neighbours>),
}

impl PoseDistances {
    fn kind(&self) -> artifacts::ArtifactKind {
        match self {
            PoseDistances::All(_) => artifacts::ArtifactKind::Distances,
            PoseDistances::Nearest(_) => artifacts::ArtifactKind::Neighbours,
        }
    }

    fn digest(&self) -> Digest {
        match self {
            PoseDistances::All(d) => d.digest,
            PoseDistances::Nearest(d) => d.digest,
        }
    }

    /// The file `run` writes it to.
    fn file_name(&self) -> &'static str {
        match self {
            PoseDistances::All(_) => "distances.art",
            PoseDistances::Nearest(_) => crate::report::NEIGHBOURS_FILE,
        }
    }

    fn write(&self, path: &Path) -> Result<()> {
        match self {
            PoseDistances::All(d) => d.write(path),
            PoseDistances::Nearest(d) => d.write(path),
        }
    }

    fn kept(&self) -> Option<usize> {
        match self {
            PoseDistances::All(_) => None,
            PoseDistances::Nearest(d) => Some(d.payload.k),
        }
    }
}

/// The header the metric stage writes for `keep` (`All` or `Nearest`).
fn metric_header(
    s: &reseq_metric::MetricSettings,
    keep: Keep,
    motion: &Loaded<Motion>,
    tangent: &Loaded<Tangent>,
) -> Header {
    let h = match keep {
        Keep::Nearest(k) => reseq_metric::nearest_header(s, k),
        _ => reseq_metric::header(s),
    };
    h.input(artifacts::ArtifactKind::Motion, motion.digest)
        .input(artifacts::ArtifactKind::Tangent, tangent.digest)
}

/// The metric stage; `keep` is `All` or `Nearest` (resolve `Auto` first).
fn stage_metric(
    motion: &Loaded<Motion>,
    tangent: &Loaded<Tangent>,
    o: &MetricOpts,
    keep: Keep,
) -> Result<PoseDistances> {
    let s = metric_settings(o)?;
    let header = metric_header(&s, keep, motion, tangent);
    // The metric crate asks for a joint map; say how to give one here.
    let explain = |e: reseq_metric::MetricError| match e {
        reseq_metric::MetricError::NoProfile { .. } => anyhow!(
            "{e}. Give it with --joint-map 'hips=L,R knees=L,R shoulders=L,R elbows=L,R', or use \
             --metric l2"
        ),
        e => e.into(),
    };
    Ok(match keep {
        Keep::Nearest(k) => {
            let nb =
                reseq_metric::nearest(&motion.payload, &tangent.payload, &s, k).map_err(explain)?;
            PoseDistances::Nearest(Loaded::new(header, nb)?)
        }
        _ => {
            let d =
                reseq_metric::distances(&motion.payload, &tangent.payload, &s).map_err(explain)?;
            PoseDistances::All(Loaded::new(header, d)?)
        }
    })
}

fn stage_graph(d: &PoseDistances, o: &GraphOpts) -> Result<Loaded<Graph>> {
    let s = graph_settings(o)?;
    let header = reseq_graph::header(&s).input(d.kind(), d.digest());
    let graph = match d {
        PoseDistances::All(d) => reseq_graph::build(&d.payload, &s)?,
        PoseDistances::Nearest(nb) => reseq_graph::build_from_neighbours(&nb.payload, &s)?,
    };
    Loaded::new(header, graph)
}

fn stage_geodesic(g: &Loaded<Graph>, o: &LandmarkOpts) -> Result<Loaded<Geodesics>> {
    let s = geodesic_settings(o)?;
    let header = reseq_geodesic::header(&s).input(artifacts::ArtifactKind::Graph, g.digest);
    Loaded::new(header, reseq_geodesic::geodesics(&g.payload, &s)?)
}

fn stage_mds(geo: &Loaded<Geodesics>, o: &MdsOpts) -> Result<Loaded<Embedding>> {
    let s = mds_settings(o)?;
    let header = reseq_mds::header(&s).input(artifacts::ArtifactKind::Geodesics, geo.digest);
    Loaded::new(header, reseq_mds::embed(&geo.payload, &s)?)
}

/// MDS of the f32 geodesics `run` keeps in memory; the embedding's header names the graph
/// as its input (there is no geodesics artifact) and records the storage.
fn stage_mds_f32(
    geo: reseq_geodesic::CompactGeodesics,
    g: &Loaded<Graph>,
    o: &MdsOpts,
) -> Result<Loaded<Embedding>> {
    let s = mds_settings(o)?;
    let header = reseq_mds::header(&s)
        .setting("geodesics", "all pairs, f32, in memory")
        .input(artifacts::ArtifactKind::Graph, g.digest);
    Loaded::new(header, reseq_mds::embed_f32(geo.frames, geo.values, &s)?)
}

/// `table_bytes`: the budget left for the motion-graph planner's exact-length tables.
fn stage_sequence(
    g: &Loaded<Graph>,
    e: &Loaded<Embedding>,
    motion: Option<&Loaded<Motion>>,
    s: &reseq_sequence::SequenceSettings,
    table_bytes: u128,
) -> Result<Loaded<PathArt>> {
    let mut header = reseq_sequence::header(s)
        .input(artifacts::ArtifactKind::Graph, g.digest)
        .input(artifacts::ArtifactKind::Embedding, e.digest);
    let path = match (s.playback, motion) {
        (reseq_sequence::Playback::MotionGraph, Some(m)) => {
            header = header.input(artifacts::ArtifactKind::Motion, m.digest);
            reseq_sequence::motion_graph::plan_within(
                &g.payload,
                &e.payload,
                &m.payload,
                s,
                table_bytes,
            )?
        }
        (reseq_sequence::Playback::MotionGraph, None) => {
            bail!(
                "motion-graph playback compares poses: give the motion artifact with --motion \
                 motion.art (or choose --playback forward or --paper)"
            )
        }
        _ => reseq_sequence::resequence(&g.payload, &e.payload, s)?,
    };
    Loaded::new(header, path)
}

fn stage_postprocess(
    motion: &Loaded<Motion>,
    path: &Loaded<PathArt>,
    s: &reseq_postprocess::PostSettings,
) -> Result<Loaded<Motion>> {
    let header = reseq_postprocess::header(s)
        .input(artifacts::ArtifactKind::Motion, motion.digest)
        .input(artifacts::ArtifactKind::Path, path.digest);
    Loaded::new(header, reseq_postprocess::postprocess(&motion.payload, &path.payload, s)?)
}

/// BVH text of every frame of a motion, in order (a post-processed output clip).
fn bvh_text_all(motion: &Motion) -> Result<String> {
    let frames: Vec<usize> = (0..motion.frames).collect();
    Ok(reseq_mocap::write_bvh(motion, &frames)?)
}

fn bvh_text(motion: &Motion, path: &PathArt) -> Result<String> {
    if path.total_frames != motion.frames {
        bail!(
            "the path indexes {} motion frames but the motion has {}: they come from different runs",
            path.total_frames,
            motion.frames
        );
    }
    Ok(reseq_mocap::write_bvh(motion, &path.frames)?)
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::safe_io::write_file(path, text.as_bytes())
}

// ---------- `run` and `demo` ----------

/// A folder that becomes the output folder only when every file in it is complete.
///
/// It holds the run lock of the target (fields drop in order: the staging folder is removed
/// before the lock is released).
struct Staging {
    dir: tempfile::TempDir,
    target: PathBuf,
    _lock: crate::cleanup::RunLock,
}

impl Staging {
    fn new(target: &Path) -> Result<Staging> {
        // A folder or nothing; a link only with --follow-symlinks (then its target).
        let target = &crate::safe_io::output_dir(target)?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .map_err(|e| OutputError(format!("cannot create {}: {e}", parent.display())))?;
        let lock = crate::cleanup::RunLock::take(&parent, target)?;
        // With the lock held no live run writes here: what a dead one left can go.
        crate::cleanup::sweep_stale(&parent);
        crate::cleanup::sweep_stale(target);
        let dir = crate::cleanup::staging_dir(&parent)?;
        Ok(Staging { dir, target: target.to_path_buf(), _lock: lock })
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Moves the staged files into the target folder so that a run killed at any instant
    /// leaves either the previous complete outputs or the new complete outputs, or (in a
    /// folder that already held files) a folder without report.json.
    ///
    /// A new or empty target is replaced by the staging folder in one atomic rename. Into a
    /// folder that holds files (perhaps the user's own, which must not be lost) every file
    /// is renamed on its own, report.json removed first and moved in last: report.json is
    /// the mark of a folder whose files all come from one complete run.
    fn commit(self) -> Result<()> {
        // A signal waits for the commit to finish rather than interrupting it.
        crate::cleanup::writing(|| self.commit_now())
    }

    fn commit_now(self) -> Result<()> {
        crate::cleanup::staging_done(self.dir.path());
        let out = |e: std::io::Error| OutputError(format!("{}: {e}", self.target.display()));
        let empty = match std::fs::read_dir(&self.target) {
            Ok(mut entries) => entries.next().is_none(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
            Err(e) => return Err(out(e).into()),
        };
        if empty {
            // The staging folder was made private (0700); give it a folder's usual mode.
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(self.dir.path(), std::fs::Permissions::from_mode(0o755))
                    .map_err(out)?;
            }
            // rename(2) replaces an empty folder; if the target appeared meanwhile (or the
            // platform refuses), fall through to moving the files one by one.
            if std::fs::rename(self.dir.path(), &self.target).is_ok() {
                // The staging folder is gone; `TempDir`'s drop must not look for it.
                let _ = self.dir.keep();
                return Ok(());
            }
        }
        std::fs::create_dir_all(&self.target).map_err(out)?;
        let report = std::ffi::OsStr::new("report.json");
        // Only regular files are replaced: a link, FIFO or folder of the same name is the
        // user's and stops the commit before anything moves.
        for entry in std::fs::read_dir(self.dir.path()).map_err(out)? {
            crate::safe_io::replaceable(&self.target.join(entry.map_err(out)?.file_name()))?;
        }
        match std::fs::remove_file(self.target.join(report)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(out(e).into()),
            _ => {}
        }
        let mut names: Vec<_> = std::fs::read_dir(self.dir.path())
            .map_err(out)?
            .map(|e| e.map(|e| e.file_name()))
            .collect::<std::io::Result<_>>()
            .map_err(out)?;
        // Sorted for a fixed order, report.json last.
        names.sort_by_key(|n| (n.as_os_str() == report, n.clone()));
        for name in names {
            std::fs::rename(self.dir.path().join(&name), self.target.join(&name)).map_err(out)?;
        }
        Ok(())
    }
}

pub fn run_all(a: &RunArgs) -> Result<()> {
    let report = run_pipeline(&Source::Files(a.clips.clone()), a)?;
    print_summary(&report, &a.out);
    Ok(())
}

pub fn demo(a: &DemoArgs) -> Result<()> {
    // `reseq run`'s own defaults (clap's definitions are the one place they are written),
    // with the demo's request; the clip is the embedded one, so the placeholder is not read.
    let flags = [
        "reseq".to_owned(),
        "run".to_owned(),
        DEMO_NAME.to_owned(),
        "--method".to_owned(),
        "st-isomap".to_owned(),
        "--metric".to_owned(),
        "lee".to_owned(),
        "--start".to_owned(),
        DEMO_START.to_string(),
        "--end".to_owned(),
        DEMO_END.to_string(),
        "--frames".to_owned(),
        DEMO_FRAMES.to_string(),
        "--out".to_owned(),
        a.out.display().to_string(),
    ];
    let cli = <Cli as clap::Parser>::try_parse_from(flags)
        .map_err(|e| anyhow!("the demo's own settings do not parse: {e}"))?;
    let Command::Run(run) = cli.command else {
        bail!("the demo's settings did not make a run");
    };
    let report = run_pipeline(&Source::Embedded { name: DEMO_NAME, bytes: DEMO_CLIP }, &run)?;
    print_summary(&report, &a.out);
    println!(
        "Open {} in Blender (File > Import > Motion Capture (.bvh)) to watch it.",
        a.out.join("resequenced.bvh").display()
    );
    Ok(())
}

fn print_summary(r: &Report, out: &Path) {
    println!(
        "{} frames ({} dropped as lead-in), k = {} (minimum {}), {} dims (elbow {}), path of {} \
         frames with {} jumps, cost {:.4}",
        r.frames,
        r.lead_in_dropped.iter().sum::<usize>(),
        r.k,
        r.min_k,
        r.dims,
        r.elbow,
        r.path.len(),
        r.jumps,
        r.path_cost
    );
    match (&r.quality, &r.source_quality) {
        (Some(q), Some(src)) => println!(
            "quality (source in brackets): backward steps {}, discontinuity mean {:.3} max {:.3} \
             [{:.3} {:.3}], root sliding {:.4} [{:.4}] body heights/s",
            q.backward_steps.unwrap_or(0),
            q.discontinuity_mean,
            q.discontinuity_max,
            src.discontinuity_mean,
            src.discontinuity_max,
            q.root_sliding,
            src.root_sliding
        ),
        _ => {
            if let Some(note) = &r.quality_note {
                println!("quality figures not computed: {note}");
            }
        }
    }
    if let Some(checks) = &r.verdict {
        let applies: Vec<_> = checks.iter().filter_map(|c| c.pass.map(|p| (c.figure, p))).collect();
        let failed: Vec<&str> = applies.iter().filter(|c| !c.1).map(|c| c.0).collect();
        let passed = applies.len() - failed.len();
        match failed.is_empty() {
            true => println!("verdict: {passed} of {} checks pass", applies.len()),
            false => println!(
                "verdict: {passed} of {} checks pass; failing: {}",
                applies.len(),
                failed.join(", ")
            ),
        }
    }
    for note in &r.path_notes {
        println!("note: {note}");
    }
    let mut files: Vec<&str> = crate::report::OUTPUT_FILES.to_vec();
    if r.settings.neighbours.is_some() {
        for f in &mut files {
            if *f == "distances.art" {
                *f = crate::report::NEIGHBOURS_FILE;
            }
        }
    }
    if r.settings.post_processed {
        let at = files.iter().position(|f| *f == "resequenced.bvh").unwrap_or(files.len());
        files.insert(at, crate::report::POSTPROCESS_FILE);
    }
    // Above 5000 nodes the n x n artifacts are written only with --keep-artifacts.
    files.retain(|f| out.join(f).is_file());
    println!("Wrote {}: {}", out.display(), files.join(", "));
    // All-pairs geodesics and full MDS grow as n^2 to n^3: past a few thousand nodes say
    // what the landmark method would save.
    if r.settings.landmarks.is_none() && r.kept_frames > LANDMARK_HINT_NODES {
        let seconds: f64 = r
            .stage_seconds
            .iter()
            .filter(|s| s.stage == "geodesic" || s.stage == "mds")
            .map(|s| s.seconds)
            .sum();
        println!(
            "note: all-pairs geodesics and full MDS on {} nodes took {seconds:.1} s; landmark \
             Isomap (--landmarks 500) needs memory and time linear in the nodes",
            r.kept_frames
        );
    }
}

/// Above this many nodes `run` (without --keep-artifacts) writes no n x n artifact: the n x n
/// f64 files would be over 200 MB, and nobody reads them but the stage commands.
const COMPACT_NODES: usize = 5000;

/// Above this many nodes a run without landmarks prints what `--landmarks` would save.
const LANDMARK_HINT_NODES: usize = 5000;

fn timed<T>(
    times: &mut Vec<StageTime>,
    stage: &'static str,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let t0 = Instant::now();
    let value = with_spinner(stage, f).with_context(|| format!("{stage} stage"));
    times.push(StageTime { stage, seconds: t0.elapsed().as_secs_f64() });
    value
}

/// Runs `f` under a spinner with the stage's name and elapsed time, on stderr; indicatif
/// draws nothing when stderr is not a terminal, so scripts, tests and CI logs see no
/// progress output.
fn with_spinner<T>(stage: &str, f: impl FnOnce() -> T) -> T {
    let spinner = indicatif::ProgressBar::new_spinner().with_message(format!("{stage}..."));
    if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed}") {
        spinner.set_style(style);
    }
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let value = f();
    spinner.finish_and_clear();
    value
}

/// The memory `run` needs, checked before the first dense stage: the metric stage's peak
/// (its distances stay until the end, and the products' scratch stays with each thread),
/// then the larger of the geodesic and the mds stages' peaks (MDS's counts the geodesics).
/// The node count after --keep-largest is not known yet; the frame count bounds it.
fn check_run_memory(frames: usize, dim: usize, keep: Keep, a: &RunArgs) -> Result<()> {
    let t = threads();
    let (k, distance_what) = match keep {
        Keep::Nearest(k) => {
            let k = k.min(frames.saturating_sub(1));
            (Some(k), format!("the {k} nearest of {frames} frames"))
        }
        _ => (None, format!("a {frames} x {frames} distance matrix")),
    };
    let landmarks = match a.landmarks.landmarks {
        Some(l) if l > frames => {
            bail!("--landmarks {l} is more than the {frames} frames of the motion")
        }
        l => l,
    };
    let later = reseq_geodesic::peak_bytes(frames, landmarks, t)
        .max(reseq_mds::peak_bytes(frames, landmarks, t));
    let need = reseq_metric::peak_bytes(frames, dim, k, t) + later;
    let what = match landmarks {
        Some(l) => format!(
            "{distance_what}, and about 3 of {l} x {frames} for landmark geodesics and MDS, with \
             the products' scratch"
        ),
        None => format!(
            "{distance_what}, and 3 of {frames} x {frames} for the geodesics and MDS, with the \
             products' scratch"
        ),
    };
    check_bytes("`reseq run`", &format!("{frames} frames"), need, &what, &a.memory).map_err(|e| {
        let mut hint = String::new();
        if keep == Keep::All {
            hint.push_str(" Keep only each frame's nearest frames with --neighbours K.");
        }
        if a.landmarks.landmarks.is_none() {
            hint.push_str(" Landmark Isomap (--landmarks L) needs L x n, not n x n.");
        }
        anyhow!("{e}.{hint}")
    })
}

fn run_pipeline(source: &Source, a: &RunArgs) -> Result<Report> {
    // Validate every setting before reading anything.
    read_options(&a.motion)?;
    metric_settings(&a.metric)?;
    graph_settings(&a.graph)?;
    geodesic_settings(&a.landmarks)?;
    mds_settings(&a.mds)?;
    let early = sequence_settings(&a.sequence, a.mode, None)?;
    let post = post_settings(&a.post, a.mode, early.playback)?;
    let staging = Staging::new(&a.out)?;
    let mut times = Vec::new();

    let keep = keep_choice(&a.metric, Keep::Auto)?;
    let motion = timed(&mut times, "parse", || stage_parse(source, &a.motion))?;
    check_frames(&a.sequence, motion.payload.frames)?;
    let seq = sequence_settings(&a.sequence, a.mode, Some(motion.payload.frame_time))?;
    // The node count after --keep-largest is not known yet; the frame count bounds it.
    let frames = motion.payload.frames;
    let keep = resolve_keep(keep, frames, motion.payload.frame_time, Some(&a.graph))?;
    let tangent = timed(&mut times, "tangent", || stage_tangent(&motion, &a.tangent))?;
    check_run_memory(frames, tangent.payload.dim, keep, a)?;
    let distances =
        timed(&mut times, "metric", || stage_metric(&motion, &tangent, &a.metric, keep))?;
    let graph = timed(&mut times, "graph", || stage_graph(&distances, &a.graph))?;
    // Above COMPACT_NODES the n x n artifacts are not written unless asked for: all-pairs
    // geodesics stay in memory in f32 and the embedding never forms B.
    let compact = a.landmarks.landmarks.is_none()
        && !a.keep_artifacts
        && graph.payload.nodes() > COMPACT_NODES;
    let (geodesics, embedding) = if compact {
        let geo =
            timed(&mut times, "geodesic", || Ok(reseq_geodesic::all_pairs_f32(&graph.payload)?))?;
        let embedding = timed(&mut times, "mds", || stage_mds_f32(geo, &graph, &a.mds))?;
        (None, embedding)
    } else {
        let geodesics = timed(&mut times, "geodesic", || stage_geodesic(&graph, &a.landmarks))?;
        let embedding = timed(&mut times, "mds", || stage_mds(&geodesics, &a.mds))?;
        (Some(geodesics), embedding)
    };
    // What the run keeps in memory through the sequence stage: the pose distances and the
    // geodesics (written at the end).
    let held = match &distances {
        PoseDistances::All(d) => 8 * d.payload.values.len() as u128,
        PoseDistances::Nearest(_) => 0,
    } + geodesics.as_ref().map_or(0, |g| 8 * g.payload.values.len() as u128);
    let table_bytes = match seq.playback {
        reseq_sequence::Playback::MotionGraph => {
            check_sequence_memory(&motion.payload, &graph.payload, held, "the motion", &a.memory)?
        }
        _ => u128::MAX,
    };
    let path = timed(&mut times, "sequence", || {
        stage_sequence(&graph, &embedding, Some(&motion), &seq, table_bytes)
    })?;
    let path_frames = path.payload.frames.len();
    if !post.is_off() {
        check_postprocess_memory(&motion.payload, path_frames, "path.art", &a.memory)?;
    }
    let output = if post.is_off() {
        None
    } else {
        Some(timed(&mut times, "postprocess", || stage_postprocess(&motion, &path, &post))?)
    };
    let bvh = timed(&mut times, "write-bvh", || match &output {
        Some(out) => bvh_text_all(&out.payload),
        None => bvh_text(&motion.payload, &path.payload),
    })?;

    let t0 = Instant::now();
    // A failed write names the folder the user asked for, not only the staged file; the
    // staging folder is removed on the way out, so nothing of the run is left.
    let staged = || -> Result<()> {
        motion.write(&staging.path("motion.art"))?;
        tangent.write(&staging.path("tangent.art"))?;
        if !(compact && matches!(distances, PoseDistances::All(_))) {
            distances.write(&staging.path(distances.file_name()))?;
        }
        graph.write(&staging.path("graph.art"))?;
        if let Some(geodesics) = &geodesics {
            geodesics.write(&staging.path("geodesics.art"))?;
        }
        embedding.write(&staging.path("embedding.art"))?;
        path.write(&staging.path("path.art"))?;
        if let Some(out) = &output {
            out.write(&staging.path(crate::report::POSTPROCESS_FILE))?;
        }
        write_text(&staging.path("resequenced.bvh"), &bvh)?;
        Ok(())
    };
    let not_written = || format!("{}: the run was not written", a.out.display());
    staged().with_context(not_written)?;
    times.push(StageTime { stage: "write-artifacts", seconds: t0.elapsed().as_secs_f64() });

    let forward_tvwin = (seq.playback != reseq_sequence::Playback::Paper)
        .then(|| reseq_sequence::forward_tvwin(&graph.payload));
    let mut report = Report::new(
        a,
        &seq,
        &post,
        &motion.payload,
        &graph.payload,
        &embedding.payload,
        &path.payload,
        forward_tvwin,
        times,
    );
    report.settings.neighbours = distances.kept();
    match score_output(&bvh, &motion.payload, &path.payload) {
        Ok((output, source)) => {
            let ratio = output.frames as f64 / source.frames as f64;
            report.verdict = Some(reseq_quality::verdict(&output, &source, ratio));
            report.quality = Some(output);
            report.source_quality = Some(source);
        }
        // The figures describe the result; a skeleton they cannot score is no reason to fail.
        Err(note) => report.quality_note = Some(note),
    }
    let json = serde_json::to_string_pretty(&report).context("cannot render report.json")?;
    write_text(&staging.path("report.json"), &(json + "\n")).with_context(not_written)?;
    // report.html reads the staged artifacts and report.json, so it comes last.
    let html =
        reseq_render::report_html(staging.dir.path()).context("cannot render report.html")?;
    write_text(&staging.path(reseq_render::REPORT_FILE), &html).with_context(not_written)?;
    staging.commit()?;
    Ok(report)
}

/// Quality figures of the written BVH (re-read, so they score exactly what is in the file,
/// post-processed rows included) and of the source as a baseline, scored with source frames
/// `0..n` (its copied segments are then its clips, its jumps and backward steps 0).
fn score_output(
    bvh: &str,
    source: &Motion,
    path: &PathArt,
) -> std::result::Result<(reseq_quality::Quality, reseq_quality::Quality), String> {
    // Read with the source's up axis: a forced `--up` holds for the output too.
    let keep = reseq_mocap::ReadOptions {
        lead_in: reseq_mocap::LeadIn::Keep,
        up: Some(source.up),
        ..Default::default()
    };
    let written = reseq_mocap::parse_bvh(bvh.as_bytes(), "resequenced.bvh", &keep)
        .map_err(|e| e.to_string())?;
    let settings = reseq_quality::QualitySettings::default();
    let output = reseq_quality::quality(&written, Some(&path.frames), source, &settings)
        .map_err(|e| e.to_string())?;
    let every_frame: Vec<usize> = (0..source.frames).collect();
    let baseline = reseq_quality::quality(source, Some(&every_frame), source, &settings)
        .map_err(|e| e.to_string())?;
    Ok((output, baseline))
}

// ---------- one subcommand per stage ----------

/// True when `out` already holds an artifact with exactly this header (same producer, same
/// settings, same input digests), so the stage can be skipped.
fn reusable(out: &Path, header: &Header) -> bool {
    matches!(artifacts::read_any_header(out), Ok((h, _)) if &h == header)
}

fn finish<P: Payload>(out: &Path, make: impl FnOnce() -> Result<Loaded<P>>) -> Result<()> {
    let loaded = with_spinner(P::KIND.name(), make)?;
    with_spinner("writing", || loaded.write(out))?;
    println!("ran {} -> {}", P::KIND, out.display());
    Ok(())
}

/// Runs a stage unless `--reuse` is given and `out` holds the artifact it would write.
fn stage_cmd<P: Payload>(
    out: &Path,
    reuse: bool,
    expected_header: Header,
    make: impl FnOnce() -> Result<Loaded<P>>,
) -> Result<()> {
    if reuse && reusable(out, &expected_header) {
        println!("reused {} <- {}", P::KIND, out.display());
        return Ok(());
    }
    finish(out, make)
}

pub fn cmd_parse(a: &ParseArgs) -> Result<()> {
    // The header depends on the source bytes, so parsing is cheap enough to always redo
    // the hashing; the reuse check compares the whole header.
    let motion = stage_parse(&Source::Files(a.clips.clone()), &a.motion)?;
    if a.reuse && reusable(&a.out, &motion.header) {
        println!("reused {} <- {}", Motion::KIND, a.out.display());
        return Ok(());
    }
    finish(&a.out, || Ok(motion))
}

pub fn cmd_tangent(a: &TangentArgs) -> Result<()> {
    let motion = Loaded::<Motion>::read(&a.motion)?;
    let expected = reseq_tangent::header(&tangent_settings(&a.tangent))
        .input(artifacts::ArtifactKind::Motion, motion.digest);
    stage_cmd(&a.out, a.reuse, expected, || {
        stage_tangent(&motion, &a.tangent)
            .with_context(|| format!("tangent stage on {}", a.motion.display()))
    })
}

pub fn cmd_metric(a: &MetricArgs) -> Result<()> {
    let s = metric_settings(&a.metric)?;
    let keep = keep_choice(&a.metric, Keep::All)?;
    let motion = Loaded::<Motion>::read(&a.motion)?;
    let tangent = Loaded::<Tangent>::read(&a.tangent)?;
    let frames = motion.payload.frames;
    // Auto here knows no graph settings: Isomap's rule (at least 64 nearest).
    let keep = resolve_keep(keep, frames, motion.payload.frame_time, None)?;
    let expected = metric_header(&s, keep, &motion, &tangent);
    if a.reuse && reusable(&a.out, &expected) {
        println!("reused {} <- {}", expected.kind, a.out.display());
        return Ok(());
    }
    check_metric_memory(frames, tangent.payload.dim, keep, &a.memory)?;
    let made = with_spinner("metric", || stage_metric(&motion, &tangent, &a.metric, keep))
        .with_context(|| {
            format!("metric stage on {} and {}", a.motion.display(), a.tangent.display())
        })?;
    with_spinner("writing", || made.write(&a.out))?;
    println!("ran {} -> {}", made.kind(), a.out.display());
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
        stage_graph(&d, &a.graph)
            .with_context(|| format!("graph stage on {}", a.distances.display()))
    })
}

pub fn cmd_geodesic(a: &GeodesicArgs) -> Result<()> {
    let s = geodesic_settings(&a.landmarks)?;
    let g = Loaded::<Graph>::read(&a.graph)?;
    let expected = reseq_geodesic::header(&s).input(artifacts::ArtifactKind::Graph, g.digest);
    stage_cmd(&a.out, a.reuse, expected, || {
        let n = g.payload.nodes();
        check_geodesic_memory(n, s.landmarks, &a.graph.display().to_string(), &a.memory)?;
        stage_geodesic(&g, &a.landmarks)
            .with_context(|| format!("geodesic stage on {}", a.graph.display()))
    })
}

pub fn cmd_mds(a: &MdsArgs) -> Result<()> {
    let s = mds_settings(&a.mds)?;
    let geo = Loaded::<Geodesics>::read(&a.geodesics)?;
    let expected = reseq_mds::header(&s).input(artifacts::ArtifactKind::Geodesics, geo.digest);
    stage_cmd(&a.out, a.reuse, expected, || {
        let n = geo.payload.nodes();
        let landmarks = geo.payload.sources.as_ref().map(Vec::len);
        check_mds_memory(n, landmarks, &a.geodesics.display().to_string(), &a.memory)?;
        stage_mds(&geo, &a.mds).with_context(|| format!("mds stage on {}", a.geodesics.display()))
    })
}

pub fn cmd_sequence(a: &SequenceArgs) -> Result<()> {
    let g = Loaded::<Graph>::read(&a.graph)?;
    let e = Loaded::<Embedding>::read(&a.embedding)?;
    let motion = a.motion.as_deref().map(Loaded::<Motion>::read).transpose()?;
    check_frames(&a.sequence, g.payload.total_frames)?;
    let s = sequence_settings(&a.sequence, a.mode, Some(g.payload.frame_time))?;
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
    println!("wrote {} ({frames} frames)", a.out.display());
    Ok(())
}

pub fn cmd_min_k(a: &MinKArgs) -> Result<()> {
    let s = graph_settings(&a.graph)?;
    let motion = stage_parse(&Source::Files(a.clips.clone()), &a.motion)?;
    let tangent = stage_tangent(&motion, &a.tangent).context("tangent stage")?;
    check_metric_memory(motion.payload.frames, tangent.payload.dim, Keep::All, &a.memory)?;
    // The search probes every k up to n - 1: it needs the whole matrix.
    let d =
        reseq_metric::distances(&motion.payload, &tangent.payload, &metric_settings(&a.metric)?)
            .context("metric stage")?;
    let connectivity = match a.connectivity {
        ConnectivityArg::Union => artifacts::Connectivity::Union,
        ConnectivityArg::Strong => artifacts::Connectivity::Strong,
    };
    let k = reseq_graph::min_k(&d, &s, connectivity).context("graph stage")?;
    if a.json {
        let name = crate::report::graph_name(&a.connectivity);
        let json = serde_json::json!({ "k": k, "connectivity": name, "frames": d.frames });
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!("{k}");
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod landmark_tests {
    use super::*;

    fn graph_opts(method: MethodArg, k: &str, tvwin: Option<usize>) -> GraphOpts {
        GraphOpts {
            method,
            st_variant: VariantArg::Jenkins,
            k: k.parse().unwrap(),
            c_atn: None,
            c_ctn: 10.0,
            tvwin,
            keep_largest: false,
            connect: false,
        }
    }

    #[test]
    fn auto_keeps_the_matrix_up_to_5000_frames_then_enough_neighbours() {
        let dt = 1.0 / 120.0;
        let iso = graph_opts(MethodArg::Isomap, "auto", None);
        assert_eq!(resolve_keep(Keep::Auto, 5000, dt, Some(&iso)).unwrap(), Keep::All);
        assert_eq!(resolve_keep(Keep::Auto, 5001, dt, Some(&iso)).unwrap(), Keep::Nearest(64));
        let iso = graph_opts(MethodArg::Isomap, "100", None);
        assert_eq!(resolve_keep(Keep::Auto, 9000, dt, Some(&iso)).unwrap(), Keep::Nearest(100));
        // ST-Isomap at 120 Hz: tvwin = 18, so k + 1 windows of 37 frames.
        let st = graph_opts(MethodArg::StIsomap, "10", None);
        assert_eq!(resolve_keep(Keep::Auto, 9000, dt, Some(&st)).unwrap(), Keep::Nearest(407));
        let st = graph_opts(MethodArg::StIsomap, "2", Some(3));
        assert_eq!(resolve_keep(Keep::Auto, 9000, dt, Some(&st)).unwrap(), Keep::Nearest(64));
        // Without graph settings (`reseq metric`), and explicit choices untouched.
        assert_eq!(resolve_keep(Keep::Auto, 9000, dt, None).unwrap(), Keep::Nearest(64));
        assert_eq!(resolve_keep(Keep::All, 9000, dt, Some(&st)).unwrap(), Keep::All);
        assert_eq!(resolve_keep(Keep::Nearest(5), 10, dt, None).unwrap(), Keep::Nearest(5));
    }

    #[test]
    fn landmark_settings_and_memory_checks() {
        assert!(geodesic_settings(&LandmarkOpts { landmarks: Some(0) }).is_err());
        let s = geodesic_settings(&LandmarkOpts { landmarks: Some(7) }).unwrap();
        assert_eq!(s.landmarks, Some(7));
        // 100k nodes: all pairs needs over 8e10 bytes, 500 landmarks over 500 x 1e5 x 8 = 4e8
        // (the scratch beside them is a few MB).
        let budget = MemoryOpts { max_memory: Some(1_000_000_000) };
        assert!(check_geodesic_memory(100_000, None, "g", &budget).is_err());
        check_geodesic_memory(100_000, Some(500), "g", &budget).unwrap();
        let tight = MemoryOpts { max_memory: Some(400_000_000) };
        assert!(check_geodesic_memory(100_000, Some(500), "g", &tight).is_err());
        check_mds_memory(100_000, Some(500), "g", &budget).unwrap();
        assert!(check_mds_memory(100_000, Some(500), "g", &tight).is_err());
        assert!(check_mds_memory(100_000, None, "g", &budget).is_err());
    }
}
