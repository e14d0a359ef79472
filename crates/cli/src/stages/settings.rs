//! Settings from arguments: `reseq run`'s [`RunSettings`], built once from the flags (each
//! stage's part by its `*Opts::settings` in args.rs), checked by the stage crates' own `check`
//! before anything is read, and resolved against the motion once it is read.

use super::*;
use serde::Serialize;

/// A setting a stage crate refused, said with the flag that sets it: the crates name a
/// setting by its key, which is the field name of its flag's argument (`c_ctn` is `--c-ctn`,
/// `min_frames` is `--frames`), so the flag is found in the command line's own definition.
pub fn flagged(e: reseq_artifacts::InvalidSetting) -> anyhow::Error {
    let command = <crate::args::Cli as clap::CommandFactory>::command();
    let long = std::iter::once(&command)
        .chain(command.get_subcommands())
        .flat_map(|c| c.get_arguments())
        .find(|arg| arg.get_id() == e.key)
        .and_then(|arg| arg.get_long());
    // A number as a person reads it (`1e-300`, not 300 zeros).
    let value = e.value.parse::<f64>().map_or_else(|_| e.value.clone(), crate::term::number);
    match long {
        Some(long) => anyhow!("--{long} must be {}, not {value}", e.rule),
        None => anyhow!("{} must be {}, not {value}", e.key, e.rule),
    }
}

/// A BVH error, with the flag that raises the limit when a limit was hit: the mocap crate
/// knows its limits but not the command line that sets them.
pub(crate) fn mocap_error(e: reseq_mocap::MocapError) -> anyhow::Error {
    use reseq_mocap::MocapError as M;
    let flag = match &e {
        M::FileTooLarge { .. } => Some("--max-file-bytes"),
        M::TooManyJoints { .. } => Some("--max-joints"),
        M::TooDeep { .. } => Some("--max-depth"),
        M::TooManyChannels { .. } => Some("--max-channels"),
        M::Setting(invalid) => return flagged(invalid.clone()),
        _ => None,
    };
    match flag {
        Some(flag) => anyhow!("{e} (raise the limit with {flag})"),
        None => e.into(),
    }
}

/// The motion stage's settings, checked.
pub(crate) fn read_settings(o: &MotionOpts) -> Result<reseq_mocap::ReadOptions> {
    let s = o.settings();
    s.check().map_err(flagged)?;
    Ok(s)
}

pub(crate) fn metric_settings(o: &MetricOpts) -> Result<reseq_metric::MetricSettings> {
    let s = o.settings();
    s.check().map_err(flagged)?;
    Ok(s)
}

pub(crate) fn graph_settings(o: &GraphOpts) -> Result<reseq_graph::GraphSettings> {
    let s = o.settings();
    s.check().map_err(flagged)?;
    Ok(s)
}

pub(crate) fn geodesic_settings(o: &LandmarkOpts) -> Result<reseq_geodesic::GeodesicSettings> {
    let s = o.settings();
    s.check().map_err(flagged)?;
    Ok(s)
}

/// The sequence stage's settings, checked; `--seconds` turns into frames at `frame_time`
/// once the motion is read (None: only the values are checked).
pub(crate) fn sequence_settings(
    o: &SequenceOpts,
    mode: ModeOpts,
    frame_time: Option<f64>,
) -> Result<reseq_sequence::SequenceSettings> {
    let mut s = o.settings(mode);
    if let Some(seconds) = o.seconds {
        check_seconds(seconds)?;
        if let Some(dt) = frame_time {
            s.min_frames = Some(frames_of(seconds, dt)?);
        }
    }
    s.check().map_err(flagged)?;
    check_edges(&s)?;
    Ok(s)
}

/// The most frames a request may ask for (`--frames`, or `--seconds` at the clip's frame
/// time): a billion frames is over 96 days at 120 Hz, and the plan's tables grow with it.
pub(crate) const MAX_REQUEST_FRAMES: usize = 1_000_000_000;

/// The largest `--penalty`: a path adds one per transition, and past this
/// the sums lose the path costs' own digits (at 1e308 they overflow to infinity).
const MAX_COST: f64 = 1e12;

/// The smallest `--threshold` above 0: window distances are in units of the clip's median
/// window step, and below this no two different windows are closer than rounding.
const MIN_THRESHOLD: f64 = 1e-6;

/// Settings the stage crates accept as numbers but that cannot work: refused before any
/// input is read, with the flag and the number as a person reads them.
fn check_edges(s: &reseq_sequence::SequenceSettings) -> Result<()> {
    use crate::term::number;
    if s.threshold > 0.0 && s.threshold < MIN_THRESHOLD {
        bail!(
            "--threshold {} is too small to tell from 0 (window distances are in units of the \
             clip's median step): give 0 for exact repeats only, or at least {}",
            number(s.threshold),
            number(MIN_THRESHOLD)
        );
    }
    if s.threshold > 1e6 {
        bail!(
            "--threshold {} is past any window distance (units of the clip's median step): give \
             at most 1e6",
            number(s.threshold)
        );
    }
    // (`--jump-cost` has the planner's own sentence when its sums overflow.)
    if s.penalty > MAX_COST {
        bail!(
            "--penalty {} is too large: a path adds one per transition, and the sums would \
             overflow or drown the path's own costs; give at most {}",
            number(s.penalty),
            number(MAX_COST)
        );
    }
    if s.dwell > 3600.0 {
        bail!(
            "--dwell {} s is longer than any clip reseq reads: give at most 3600",
            number(s.dwell)
        );
    }
    if let Some(frames) = s.min_frames {
        if frames > MAX_REQUEST_FRAMES {
            bail!(
                "--frames {frames} is more than reseq plans (at most {MAX_REQUEST_FRAMES}, \
                 over 96 days at 120 Hz)"
            );
        }
    }
    Ok(())
}

/// The sequence flags' own checks, before any artifact is read (for `reseq_cli::edges`).
pub(crate) fn check_sequence_flags(o: &SequenceOpts, mode: ModeOpts) -> Result<()> {
    sequence_settings(o, mode, None).map(|_| ())
}

fn check_seconds(seconds: f64) -> Result<()> {
    use crate::term::number;
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds must be a finite number of seconds > 0, not {}", number(seconds));
    }
    // The shortest frame time a clip may have is 1e-6 s: more seconds than this are more
    // frames than any request may have at every frame time.
    if seconds > 1e7 {
        bail!(
            "--seconds {} is more than reseq plans: give at most 1e7 s (about 116 days)",
            number(seconds)
        );
    }
    Ok(())
}

/// `--seconds` in frames at the clip's frame time (at least 1), refused past
/// [`MAX_REQUEST_FRAMES`].
fn frames_of(seconds: f64, frame_time: f64) -> Result<usize> {
    use crate::term::number;
    let frames = (seconds / frame_time).round();
    if frames.is_nan() || frames > MAX_REQUEST_FRAMES as f64 {
        bail!(
            "--seconds {} is {} frames at the clip's {} s per frame: more than reseq plans (at \
             most {MAX_REQUEST_FRAMES})",
            number(seconds),
            number(frames),
            number(frame_time)
        );
    }
    Ok((frames as usize).max(1))
}

pub(crate) fn post_settings(
    o: &PostOpts,
    mode: ModeOpts,
    playback: reseq_sequence::Playback,
) -> Result<reseq_postprocess::PostSettings> {
    let s = o.settings(mode, playback);
    s.check().map_err(flagged)?;
    Ok(s)
}

/// Every setting of `reseq run`: the stage crates' own settings types, so that report.json's
/// `settings` (this, serialized) has the keys and values of the artifact headers. Built once
/// from the flags ([`RunSettings::new`]) and resolved once against the motion.
#[derive(Debug, Clone, Serialize)]
pub struct RunSettings {
    /// The clips as the motion records them.
    pub clips: Vec<String>,
    #[serde(flatten)]
    pub read: reseq_mocap::ReadOptions,
    /// What a clip given as `-` is (`--format`; None: told from its content).
    #[serde(skip)]
    pub format: Option<InputFormat>,
    #[serde(flatten)]
    pub tangent: reseq_tangent::TangentSettings,
    #[serde(flatten)]
    pub metric: reseq_metric::MetricSettings,
    /// What the metric stage keeps: `all`, or the number of nearest frames (`auto` until the
    /// frame count is known).
    pub neighbours: Keep,
    #[serde(flatten)]
    pub graph: reseq_graph::GraphSettings,
    #[serde(flatten)]
    pub geodesic: reseq_geodesic::GeodesicSettings,
    #[serde(flatten)]
    pub mds: reseq_mds::MdsSettings,
    #[serde(flatten)]
    pub sequence: reseq_sequence::SequenceSettings,
    /// `--seconds` as given (the frames it makes are `min_frames`).
    pub seconds: Option<f64>,
    #[serde(flatten)]
    pub post: reseq_postprocess::PostSettings,
    /// `--paper`: the paper's method unless flags said otherwise.
    pub paper: bool,
    pub keep_artifacts: bool,
    /// `--max-memory` as given (None: the default budget).
    pub max_memory: Option<u64>,
}

impl RunSettings {
    /// Every stage's settings, built once from the flags and checked before anything is read.
    pub(crate) fn new(a: &RunArgs) -> Result<RunSettings> {
        let sequence = sequence_settings(&a.sequence, a.mode, None)?;
        let post = post_settings(&a.post, a.mode, sequence.playback)?;
        let mut graph = graph_settings(&a.graph)?;
        // Recorded as used (the graph header records the same), not as `default`.
        graph.c_atn = Some(graph.effective_c_atn());
        Ok(RunSettings {
            clips: a.clips.iter().map(|c| c.display().to_string()).collect(),
            read: read_settings(&a.motion)?,
            format: a.motion.format,
            tangent: a.tangent.settings(),
            metric: metric_settings(&a.metric)?,
            neighbours: a.metric.neighbours.unwrap_or(Keep::Auto),
            graph,
            geodesic: geodesic_settings(&a.landmarks)?,
            mds: a.mds.settings(),
            sequence,
            seconds: a.sequence.seconds,
            post,
            paper: a.mode.paper,
            keep_artifacts: a.keep_artifacts,
            max_memory: a.memory.max_memory,
        })
    }

    /// What depends on the motion, once it is read: the frame numbers checked against it, the
    /// length in frames (`--seconds` at its frame time) and which neighbours the metric keeps.
    pub(crate) fn resolve(&mut self, motion: &Motion) -> Result<()> {
        check_frames(&self.sequence, motion.frames)?;
        self.clips = motion.sources.clone();
        if let Some(seconds) = self.seconds {
            self.sequence.min_frames = Some(frames_of(seconds, motion.frame_time)?);
        }
        // The node count after --keep-largest is not known yet; the frame count bounds it.
        self.neighbours =
            resolve_keep(self.neighbours, motion.frames, motion.frame_time, Some(&self.graph));
        Ok(())
    }
}

/// Above this many frames `--neighbours auto` keeps lists: the n x n matrix would be over
/// 200 MB (and its stages quadratic in time).
pub(crate) const AUTO_ALL_FRAMES: usize = 5000;

/// `Auto` resolved for a motion of `frames` frames: the whole matrix up to
/// [`AUTO_ALL_FRAMES`], else as many nearest frames as the graph settings need
/// ([`reseq_graph::GraphSettings::neighbours_needed`]; the graph stage's defaults without
/// them).
pub(crate) fn resolve_keep(
    keep: Keep,
    frames: usize,
    frame_time: f64,
    graph: Option<&reseq_graph::GraphSettings>,
) -> Keep {
    if keep != Keep::Auto {
        return keep;
    }
    if frames <= AUTO_ALL_FRAMES {
        return Keep::All;
    }
    let needed = match graph {
        Some(g) => g.neighbours_needed(frame_time),
        None => reseq_graph::GraphSettings::default().neighbours_needed(frame_time),
    };
    Keep::Nearest(needed)
}

/// Checks frame numbers against the motion before the expensive stages run.
pub(crate) fn check_frames(o: &reseq_sequence::SequenceSettings, n: usize) -> Result<()> {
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
    Ok(())
}
