//! Command-line arguments. Every flag documents its default here, so `--help` is the manual.
//!
//! A stage's flags are one `*Opts` group, and its `settings()` turns them into the stage
//! crate's settings type, field for field: the crates own the defaults (read here through their
//! `Default`s and constants), the value types (`KChoice`, `Dims`, `LeadIn`, the setting enums,
//! parsed by clap) and the range checks (`check()`, whose errors `stages::settings::flagged`
//! names by flag). `--paper`, a preset of several stages' flags, is resolved here too.

use clap::{Args, Parser, Subcommand, ValueEnum};
use reseq_artifacts::{Connectivity, GlobalDof, Method, Metric, StVariant, Up};
use reseq_postprocess::{Blend, RootMode};
use reseq_sequence::Playback;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "reseq",
    version,
    about = "Re-sequence motion capture along an Isomap / ST-Isomap manifold",
    long_about = "Re-sequence motion capture along an Isomap / ST-Isomap manifold \
        (Seward & Bodenheimer).\n\nFrame numbers are 0-based and count from the first frame \
        kept after the lead-in (the cgspeed reference pose and ease-in) is dropped; report.json \
        records how many frames were dropped.\n\nExit status: 0 on success, 2 on bad usage or \
        bad input, 1 on any other failure. A failed command leaves no partial output file."
)]
pub struct Cli {
    /// Worker threads for the parallel stages (default: one per core; more than 4 per core
    /// is capped at 4 per core, with a note).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// Write through an output (-o, --sheet) that is a symbolic link, to the file or folder
    /// it points at (kept a link). Without it such an output is refused; a device, FIFO or
    /// socket is always refused.
    #[arg(long, global = true)]
    pub follow_symlinks: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run every stage on a clip: one artifact per stage, resequenced.bvh, report.json and
    /// report.html.
    Run(RunArgs),
    /// Run the whole pipeline on the built-in synthetic walk and say where the outputs are.
    Demo(DemoArgs),
    /// Stage 1: parse BVH clip(s), or an ASF skeleton and its AMC motion(s), into a motion
    /// artifact.
    Parse(ParseArgs),
    /// Stage 2: Lee-Shin linearisation of a motion artifact.
    Tangent(TangentArgs),
    /// Stage 3: the pairwise distance matrix, or each frame's nearest (--neighbours K).
    Metric(MetricArgs),
    /// Stage 4: the neighbourhood graph.
    Graph(GraphArgs),
    /// Stage 5: all-pairs geodesic distances.
    Geodesic(GeodesicArgs),
    /// Stage 6: classical MDS embedding.
    Mds(MdsArgs),
    /// Stage 7: the re-sequenced path.
    Sequence(SequenceArgs),
    /// Post-process a path: root re-integration and transition blending (a motion artifact).
    Postprocess(PostprocessArgs),
    /// Write the BVH for a motion artifact and a path artifact, or for a post-processed
    /// motion artifact alone (all its frames).
    WriteBvh(WriteBvhArgs),
    /// Print the minimum k that gives one connected neighbourhood graph.
    MinK(MinKArgs),
    /// Print an artifact's kind, version, settings, digests and shape.
    Inspect(InspectArgs),
    /// Write the matrix an artifact holds as .npy or .csv.
    Export(ExportArgs),
    /// Print the motion-quality figures (METHOD section 9) of any BVH file.
    Quality(crate::quality_cmd::QualityArgs),
    /// Render a stick-figure preview (GIF) or contact sheet (PNG) of a clip or a run.
    Render(crate::render_cmd::RenderArgs),
    /// Plot a run's embedding with its graph and path, and its residual variance.
    Plot(crate::render_cmd::PlotArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) to stdout.
    Completions(CompletionsArgs),
    /// Write the manual page (roff) to stdout, or to a file with -o.
    Man(ManArgs),
}

#[derive(Args, Debug)]
pub struct CompletionsArgs {
    /// The shell: bash (`source <(reseq completions bash)`), zsh, fish, elvish or powershell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Args, Debug)]
pub struct ManArgs {
    /// Output file (default: stdout), for example `reseq.1`.
    #[arg(short, long)]
    pub out: Option<PathBuf>,
}

/// What a clip read from standard input (`-`) is.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputFormat {
    Bvh,
    /// CMU's pair: `-` is the .asf skeleton, or the .amc motion when an .asf comes before it.
    AsfAmc,
}

#[derive(Args, Debug, Clone)]
pub struct MotionOpts {
    /// Lead-in handling: `auto` detects and drops the cgspeed reference pose and ease-in,
    /// `keep` keeps every frame, a number drops exactly that many frames.
    #[arg(long, default_value_t = reseq_mocap::ReadOptions::default().lead_in)]
    pub lead_in: reseq_mocap::LeadIn,
    /// Override the file's frame time in seconds (60_01 is labelled 120 Hz but is 60 Hz).
    // allow_negative_numbers here and on every real-valued flag: `--frame-time -1` then
    // reaches the range check, whose message names the flag and its rule; clap would read
    // `-1` as an unknown flag.
    #[arg(long, allow_negative_numbers = true)]
    pub frame_time: Option<f64>,
    /// Keep every N-th frame after the lead-in (30 Hz from 120 Hz is 4).
    #[arg(long, default_value_t = reseq_mocap::ReadOptions::default().every)]
    pub every: usize,
    /// The format of a clip given as `-` (standard input); default: told from its content
    /// (`HIERARCHY` starts a BVH, `:bonedata` marks an .asf, else an .amc after an .asf).
    #[arg(long, value_enum)]
    pub format: Option<InputFormat>,
    /// The clip's vertical axis [default: detected from the rest pose, from the feet to the
    /// head; Y when undecidable].
    #[arg(long, value_enum)]
    pub up: Option<Up>,
    #[command(flatten)]
    pub limits: LimitOpts,
}

impl MotionOpts {
    pub fn settings(&self) -> reseq_mocap::ReadOptions {
        let l = &self.limits;
        reseq_mocap::ReadOptions {
            lead_in: self.lead_in,
            frame_time: self.frame_time,
            every: self.every,
            limits: reseq_mocap::Limits {
                max_file_bytes: l.max_file_bytes,
                max_joints: l.max_joints,
                max_depth: l.max_depth,
                max_channels: l.max_channels,
            },
            up: self.up,
        }
    }
}

/// Size limits on a BVH file, checked before anything large is allocated.
#[derive(Args, Debug, Clone)]
pub struct LimitOpts {
    /// Largest BVH file read: bytes, or with a unit K, M, G (powers of 1024), e.g. 512M.
    #[arg(long, default_value_t = reseq_mocap::Limits::DEFAULT.max_file_bytes,
          value_parser = crate::size::bytes)]
    pub max_file_bytes: u64,
    /// Most joints a skeleton may have.
    #[arg(long, default_value_t = reseq_mocap::Limits::DEFAULT.max_joints)]
    pub max_joints: usize,
    /// Deepest joint nesting a hierarchy may have.
    #[arg(long, default_value_t = reseq_mocap::Limits::DEFAULT.max_depth)]
    pub max_depth: usize,
    /// Most channels a skeleton may have (in all).
    #[arg(long, default_value_t = reseq_mocap::Limits::DEFAULT.max_channels)]
    pub max_channels: usize,
}

/// The memory budget of the stages whose memory grows with their input.
#[derive(Args, Debug, Clone, Default)]
pub struct MemoryOpts {
    /// Memory budget (bytes, or 4G, 512M, 64K: powers of 1024) for what a stage allocates
    /// (the n x n matrices of the metric, geodesic and mds stages with their matrix
    /// products' scratch, the motion-graph planner's features and tables, the frames a path
    /// names for postprocess and write-bvh), checked
    /// before the work starts (default: half of the physical memory, from /proc/meminfo, or
    /// 8 GiB where that cannot be read, and at most 7/8 of what an address-space limit such
    /// as `ulimit -v` leaves).
    #[arg(long, value_parser = crate::size::bytes)]
    pub max_memory: Option<u64>,
}

#[derive(Args, Debug, Clone)]
pub struct TangentOpts {
    /// Include or exclude the root's orientation and translation (global degrees of freedom).
    #[arg(long, value_enum, default_value_t = reseq_tangent::TangentSettings::default().global)]
    pub global: GlobalDof,
}

impl TangentOpts {
    pub fn settings(&self) -> reseq_tangent::TangentSettings {
        reseq_tangent::TangentSettings { global: self.global }
    }
}

#[derive(Args, Debug, Clone)]
pub struct MetricOpts {
    /// Pose distance: `l2` on the linearised frame vectors, or the Lee metric.
    #[arg(long, value_enum, default_value_t = reseq_metric::MetricSettings::default().metric)]
    pub metric: Metric,
    /// Weight of the velocity term of the Lee metric.
    #[arg(long, allow_negative_numbers = true, default_value_t = reseq_metric::DEFAULT_VELOCITY_WEIGHT)]
    pub velocity_weight: f64,
    /// The Lee metric's weighted joints, for a skeleton no built-in naming profile fits:
    /// `hips=L,R knees=L,R shoulders=L,R elbows=L,R` (joint names, left then right).
    #[arg(long)]
    pub joint_map: Option<reseq_metric::JointMap>,
    /// Keep only each frame's K nearest frames (neighbours.art, n x K numbers) instead of
    /// the whole n x n matrix (distances.art), for long clips and libraries; the graph stage
    /// then needs k <= K (ST-Isomap: enough non-trivial neighbours among the K). `all`: the
    /// whole matrix (the default of `reseq metric`). `auto` (the default of `reseq run`): the
    /// whole matrix up to 5000 frames, above that the nearest 64, or more when --k or
    /// ST-Isomap's window need them. `--neighbors` is the same flag.
    #[arg(long, visible_alias = "neighbors")]
    pub neighbours: Option<Keep>,
}

impl MetricOpts {
    pub fn settings(&self) -> reseq_metric::MetricSettings {
        reseq_metric::MetricSettings {
            metric: self.metric,
            velocity_weight: self.velocity_weight,
            joint_map: self.joint_map.clone(),
        }
    }
}

/// What the metric stage keeps (`--neighbours`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// The whole n x n matrix.
    All,
    /// The K nearest of each frame.
    Nearest(usize),
    /// The whole matrix up to a frame count, else enough nearest for the graph settings
    /// (`resolve_keep` in stages/settings.rs).
    Auto,
}

/// Recorded as report.json spells it: `all`, `auto` or the number kept.
impl serde::Serialize for Keep {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Keep::All => s.serialize_str("all"),
            Keep::Auto => s.serialize_str("auto"),
            Keep::Nearest(k) => s.serialize_u64(*k as u64),
        }
    }
}

impl std::str::FromStr for Keep {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "all" => Ok(Keep::All),
            "auto" => Ok(Keep::Auto),
            n => match n.parse::<usize>() {
                Ok(k) if k >= 1 => Ok(Keep::Nearest(k)),
                _ => Err(format!(
                    "`{n}` is not `all`, `auto` or a number of neighbours of at least 1"
                )),
            },
        }
    }
}

#[derive(Args, Debug, Clone)]
pub struct GraphOpts {
    /// Neighbourhood graph: plain Isomap or ST-Isomap.
    #[arg(long, value_enum, default_value_t = reseq_graph::GraphSettings::default().method)]
    pub method: Method,
    /// ST-Isomap variant: `jenkins` (time chain + non-trivial neighbours) or `reweight`
    /// (the paper's adjusted distance matrix).
    #[arg(long, value_enum, default_value_t = reseq_graph::GraphSettings::default().variant)]
    pub st_variant: StVariant,
    /// Neighbours per frame, or `auto` for the minimum k that connects the graph (for the
    /// jenkins variant: Isomap's minimum k with the same metric).
    #[arg(short, long, default_value_t = reseq_graph::GraphSettings::default().k)]
    pub k: reseq_graph::KChoice,
    /// ST-Isomap divisor for adjacent temporal neighbours (default 1 for jenkins, 10 for
    /// reweight).
    #[arg(long, allow_negative_numbers = true)]
    pub c_atn: Option<f64>,
    /// ST-Isomap divisor for non-trivial neighbours.
    #[arg(long, allow_negative_numbers = true, default_value_t = reseq_graph::DEFAULT_C_CTN)]
    pub c_ctn: f64,
    /// ST-Isomap temporal window in frames (default floor(0.15 s / frame time), at least 1).
    #[arg(long)]
    pub tvwin: Option<usize>,
    /// Keep only the largest connected component instead of failing on a disconnected graph.
    #[arg(long)]
    pub keep_largest: bool,
    /// Join the components of a disconnected graph instead, as scikit-learn's Isomap does:
    /// every pair of components by an edge between their closest frames (the pose distance).
    /// Needs the whole distance matrix (--neighbours all above 5000 frames).
    #[arg(long, conflicts_with = "keep_largest")]
    pub connect: bool,
}

impl GraphOpts {
    pub fn settings(&self) -> reseq_graph::GraphSettings {
        reseq_graph::GraphSettings {
            method: self.method,
            variant: self.st_variant,
            k: self.k,
            c_atn: self.c_atn,
            c_ctn: self.c_ctn,
            tvwin: self.tvwin,
            keep_largest: self.keep_largest,
            connect: self.connect,
        }
    }
}

/// Landmark Isomap (METHOD section 6): geodesics from a few landmarks instead of all pairs.
#[derive(Args, Debug, Clone, Default)]
pub struct LandmarkOpts {
    /// Compute geodesics only from L landmarks (see --landmark-choice) and embed every frame
    /// by Landmark MDS; the geodesic and mds stages then need memory for L x n distances
    /// rather than n x n (the distance matrix is still n x n). The residual variance is
    /// computed on the L x L landmark block. Default: all pairs.
    #[arg(long)]
    pub landmarks: Option<usize>,
    /// How the landmarks are chosen: `even`, every (n/L)-th node in frame order (its
    /// embedding tracks full Isomap's most closely); `max-min`, de Silva & Tenenbaum's
    /// farthest-point choice (the node farthest from node 0, then repeatedly the node
    /// farthest from those chosen, ties the lowest node).
    #[arg(long, value_enum, default_value_t = reseq_geodesic::LandmarkChoice::default())]
    pub landmark_choice: reseq_geodesic::LandmarkChoice,
}

impl LandmarkOpts {
    pub fn settings(&self) -> reseq_geodesic::GeodesicSettings {
        reseq_geodesic::GeodesicSettings {
            landmarks: self.landmarks,
            landmark_choice: self.landmark_choice,
        }
    }
}

#[derive(Args, Debug, Clone)]
pub struct MdsOpts {
    /// Embedding dimensions 1..=10, or `auto` for the elbow of the residual variance.
    #[arg(long, default_value_t = reseq_mds::MdsSettings::default().dims)]
    pub dims: reseq_mds::Dims,
}

impl MdsOpts {
    pub fn settings(&self) -> reseq_mds::MdsSettings {
        reseq_mds::MdsSettings { dims: self.dims }
    }
}

/// A frame number: a whole number, 0 or more. Negative numbers reach this parser (rather
/// than clap's "unexpected argument" with its `-- -1` tip, which does not work for a value).
fn frame_number(text: &str) -> Result<usize, String> {
    text.trim().parse::<usize>().map_err(|_| match text.trim().parse::<f64>() {
        Ok(v) if v < 0.0 => "frame numbers are 0 or more".to_owned(),
        _ => "a frame number is a whole number, 0 or more".to_owned(),
    })
}

#[derive(Args, Debug, Clone)]
pub struct SequenceOpts {
    /// Start frame (0-based, after the lead-in).
    #[arg(short, long, allow_negative_numbers = true, value_parser = frame_number)]
    pub start: usize,
    /// End frame (0-based, after the lead-in); it may come before the start.
    #[arg(short, long, allow_negative_numbers = true, value_parser = frame_number)]
    pub end: usize,
    /// Output length in frames. Motion-graph playback meets it within 2%; paper and forward
    /// playback take it as a minimum (keyframes are added as waypoints to reach it).
    #[arg(id = "min_frames", long = "frames", conflicts_with = "seconds")]
    pub frames: Option<usize>,
    /// Output length in seconds (the frames it makes at the clip's frame time, rounded).
    #[arg(long, allow_negative_numbers = true)]
    pub seconds: Option<f64>,
    /// Frames the path must pass through, in order (comma separated).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_parser = frame_number)]
    pub via: Vec<usize>,
    /// `motion-graph` (the default): forward playback through transitions worth taking
    /// (window-distance local minima below --threshold, at least --dwell apart), planned to
    /// the requested length. `forward`: normal playback and transitions to the frame after
    /// any non-trivial graph neighbour, shortest in the embedding. `paper` (the default with
    /// --paper): shortest path over the graph's edges in either direction, as in the paper.
    #[arg(long, value_enum)]
    pub playback: Option<Playback>,
    /// Forward playback: extra cost of each transition, in embedding units, on top of its
    /// embedding distance (0: the shortest forward path; larger: fewer jumps).
    #[arg(long, allow_negative_numbers = true, default_value_t = reseq_sequence::SequenceSettings::default().jump_cost)]
    pub jump_cost: f64,
    /// Motion-graph playback: the largest window distance of a transition, in units of the
    /// clip's own median step between consecutive windows.
    #[arg(long, allow_negative_numbers = true, default_value_t = reseq_sequence::motion_graph::DEFAULT_THRESHOLD)]
    pub threshold: f64,
    /// Motion-graph playback: the fixed cost of a transition on top of its distance (in the
    /// same units); larger gives fewer, longer copied segments.
    #[arg(long, allow_negative_numbers = true, default_value_t = reseq_sequence::motion_graph::DEFAULT_PENALTY)]
    pub penalty: f64,
    /// Motion-graph playback: the least playback between two transitions, in seconds.
    #[arg(long, allow_negative_numbers = true, default_value_t = reseq_sequence::motion_graph::DEFAULT_DWELL_SECONDS)]
    pub dwell: f64,
    /// Motion-graph playback: 0 gives the cheapest path; another seed a variation of the same
    /// request (deterministic per seed).
    #[arg(long, default_value_t = reseq_sequence::SequenceSettings::default().seed)]
    pub seed: u64,
}

impl SequenceOpts {
    /// The sequence stage's settings; `--seconds` is resolved by the caller, which knows the
    /// frame time (`stages::settings::resolve_length`).
    pub fn settings(&self, mode: ModeOpts) -> reseq_sequence::SequenceSettings {
        let playback =
            self.playback.unwrap_or(if mode.paper { Playback::Paper } else { Playback::default() });
        reseq_sequence::SequenceSettings {
            start: self.start,
            end: self.end,
            min_frames: self.frames,
            via: self.via.clone(),
            playback,
            jump_cost: self.jump_cost,
            threshold: self.threshold,
            penalty: self.penalty,
            dwell: self.dwell,
            seed: self.seed,
        }
    }
}

/// Post-processing of the re-sequenced clip (beyond the paper). By default the root is
/// re-integrated and every jump inertialized; with --paper nothing is post-processed.
#[derive(Args, Debug, Clone)]
pub struct PostOpts {
    /// Root translation and heading: `reintegrate` (the default: the floor-plane translation
    /// and heading rebuilt by integrating each chosen frame's displacement along the new
    /// sequence, each transition aligned in the floor plane) or `source` (copied from each
    /// frame, the paper; the default with --paper).
    #[arg(long, value_enum)]
    pub root: Option<RootMode>,
    /// Smoothing at every jump: `inertialize` (the default: Bollo, the offset to the new frame
    /// decays to zero over the window), `crossfade` (Kovar: slerp from the old clip's
    /// continuation to the new clip over the window) or `none` (the default with --paper).
    #[arg(long, value_enum)]
    pub blend: Option<Blend>,
    /// Length of a blend in seconds.
    #[arg(long, allow_negative_numbers = true, default_value_t = reseq_postprocess::DEFAULT_BLEND_WINDOW)]
    pub blend_window: f64,
    /// With --root reintegrate: `match-source` (the default) brings the output's net turn to
    /// the source's with a slow constant yaw rate (at most 8 degrees/s), so that a lengthened
    /// straight walk stays straight; `free` keeps whatever turn the copied runs add up to.
    #[arg(long, value_enum, default_value_t = reseq_postprocess::PostSettings::default().heading)]
    pub heading: reseq_postprocess::Heading,
    /// With any post-process on: `on` holds a foot where the source has it planted (two-bone
    /// IK on the leg, released over 0.1 s); `off` leaves the legs as blended. Default: on,
    /// except with `--playback paper`, whose paths play the local motion backwards (holding
    /// the source's contacts there twists the leg).
    #[arg(long, value_enum)]
    pub foot_lock: Option<Switch>,
}

#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Switch {
    On,
    Off,
}

impl PostOpts {
    /// The post-process settings: re-integrated root and inertialized jumps unless --paper;
    /// feet locked unless the path is of the paper's playback.
    pub fn settings(&self, mode: ModeOpts, playback: Playback) -> reseq_postprocess::PostSettings {
        let paper_playback = playback == Playback::Paper;
        reseq_postprocess::PostSettings {
            root: self.root.unwrap_or(if mode.paper {
                RootMode::Source
            } else {
                RootMode::Reintegrate
            }),
            blend: self.blend.unwrap_or(if mode.paper { Blend::None } else { Blend::Inertialize }),
            blend_window: self.blend_window,
            heading: self.heading,
            foot_lock: self.foot_lock.map_or_else(
                || reseq_postprocess::default_foot_lock(paper_playback),
                |s| s == Switch::On,
            ),
        }
    }
}

/// The paper's own method, one flag away.
#[derive(Args, Debug, Clone, Copy, Default)]
pub struct ModeOpts {
    /// The paper's method as published: `--playback paper --root source --blend none` unless
    /// those flags are given (the paper's tables and figures use it).
    #[arg(long)]
    pub paper: bool,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The clip(s): BVH files, or `subject.asf trial.amc ...` (each .amc uses the .asf before
    /// it); several clips of one skeleton form one frame set. `-` reads one from standard
    /// input (see --format).
    #[arg(required = true)]
    pub clips: Vec<PathBuf>,
    #[command(flatten)]
    pub motion: MotionOpts,
    #[command(flatten)]
    pub tangent: TangentOpts,
    #[command(flatten)]
    pub metric: MetricOpts,
    #[command(flatten)]
    pub graph: GraphOpts,
    #[command(flatten)]
    pub landmarks: LandmarkOpts,
    #[command(flatten)]
    pub mds: MdsOpts,
    #[command(flatten)]
    pub sequence: SequenceOpts,
    /// With any post-process on, `run` also writes the post-processed motion as output.art
    /// and resequenced.bvh from it.
    #[command(flatten)]
    pub post: PostOpts,
    #[command(flatten)]
    pub mode: ModeOpts,
    /// Output folder (created if missing). The files are written to a staging folder next to
    /// it and moved in when all are complete; report.json is moved last, so a folder that
    /// holds report.json holds one complete run.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Also write the n x n artifacts of a graph above 5000 nodes (geodesics.art, and
    /// distances.art with --neighbours all), computing them in f64 as the stage commands do.
    /// Without it such a run keeps its all-pairs geodesics in memory only, in f32 (within
    /// 2^-24 relative of the f64 values), and embeds them without forming B.
    #[arg(long)]
    pub keep_artifacts: bool,
    #[command(flatten)]
    pub memory: MemoryOpts,
}

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(short, long, default_value = "reseq-demo")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ParseArgs {
    /// BVH files, or `subject.asf trial.amc ...`; `-` reads one from standard input.
    #[arg(required = true)]
    pub clips: Vec<PathBuf>,
    #[command(flatten)]
    pub motion: MotionOpts,
    /// Output motion artifact.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Skip the stage when the output already holds an artifact made from the same inputs
    /// with the same settings.
    #[arg(long)]
    pub reuse: bool,
}

#[derive(Args, Debug)]
pub struct TangentArgs {
    pub motion: PathBuf,
    #[command(flatten)]
    pub tangent: TangentOpts,
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long)]
    pub reuse: bool,
}

#[derive(Args, Debug)]
pub struct MetricArgs {
    pub motion: PathBuf,
    pub tangent: PathBuf,
    #[command(flatten)]
    pub metric: MetricOpts,
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long)]
    pub reuse: bool,
    #[command(flatten)]
    pub memory: MemoryOpts,
}

#[derive(Args, Debug)]
pub struct GraphArgs {
    /// The metric stage's output: distances.art (the matrix) or neighbours.art (the lists).
    pub distances: PathBuf,
    #[command(flatten)]
    pub graph: GraphOpts,
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long)]
    pub reuse: bool,
}

#[derive(Args, Debug)]
pub struct GeodesicArgs {
    pub graph: PathBuf,
    #[command(flatten)]
    pub landmarks: LandmarkOpts,
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long)]
    pub reuse: bool,
    #[command(flatten)]
    pub memory: MemoryOpts,
}

#[derive(Args, Debug)]
pub struct MdsArgs {
    pub geodesics: PathBuf,
    #[command(flatten)]
    pub mds: MdsOpts,
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long)]
    pub reuse: bool,
    #[command(flatten)]
    pub memory: MemoryOpts,
}

#[derive(Args, Debug)]
pub struct SequenceArgs {
    pub graph: PathBuf,
    pub embedding: PathBuf,
    /// The motion artifact (motion.art): motion-graph playback compares its poses.
    #[arg(long)]
    pub motion: Option<PathBuf>,
    #[command(flatten)]
    pub sequence: SequenceOpts,
    #[command(flatten)]
    pub mode: ModeOpts,
    #[command(flatten)]
    pub memory: MemoryOpts,
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long)]
    pub reuse: bool,
}

#[derive(Args, Debug)]
pub struct PostprocessArgs {
    /// The source motion artifact (motion.art).
    pub motion: PathBuf,
    /// The path artifact (path.art).
    pub path: PathBuf,
    #[command(flatten)]
    pub post: PostOpts,
    #[command(flatten)]
    pub mode: ModeOpts,
    #[command(flatten)]
    pub memory: MemoryOpts,
    /// Output motion artifact (write its BVH with `reseq write-bvh output.art -o out.bvh`).
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long)]
    pub reuse: bool,
}

#[derive(Args, Debug)]
pub struct WriteBvhArgs {
    /// A motion artifact.
    pub motion: PathBuf,
    /// A path artifact: its frames of the motion are written. Without it every frame of the
    /// motion is written in order (for a post-processed output.art).
    pub path: Option<PathBuf>,
    #[command(flatten)]
    pub memory: MemoryOpts,
    #[arg(short, long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct MinKArgs {
    #[arg(required = true)]
    pub clips: Vec<PathBuf>,
    #[command(flatten)]
    pub motion: MotionOpts,
    #[command(flatten)]
    pub tangent: TangentOpts,
    #[command(flatten)]
    pub metric: MetricOpts,
    #[command(flatten)]
    pub graph: GraphOpts,
    /// Connectivity judged on the union graph or as strong connectivity of the directed one.
    #[arg(long, value_enum, default_value_t = Connectivity::Union)]
    pub connectivity: Connectivity,
    #[command(flatten)]
    pub memory: MemoryOpts,
    /// Print `{"k": K, "connectivity": ..., "frames": N}` as JSON instead of the number alone.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct InspectArgs {
    pub artifact: PathBuf,
    /// Print the same facts as one JSON object (keys: file, kind, format_version, producer,
    /// producer_version, digest, shape, settings, inputs).
    #[arg(long)]
    pub json: bool,
}

#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    Npy,
    Csv,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    pub artifact: PathBuf,
    /// `npy` (matrices only) or `csv` (with a header row); default: -o's extension, else
    /// npy for a matrix and csv for neighbours, graph and path.
    #[arg(long, value_enum)]
    pub format: Option<ExportFormat>,
    #[arg(short, long)]
    pub out: PathBuf,
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_command_line_is_consistent() {
        // clap's own checks (no two flags share a short or long name, aliases included),
        // which it otherwise runs only in debug builds.
        <super::Cli as clap::CommandFactory>::command().debug_assert();
    }
}
