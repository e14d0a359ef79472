//! Wiring: settings from arguments, one function per stage, and the commands built on them.
//! This file holds the stage functions shared by `run` and the stage commands; `settings`,
//! `budget`, `staging`, `pipeline` and `commands` hold the rest.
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

mod budget;
pub mod chain;
mod commands;
mod pipeline;
mod settings;
mod staging;

use budget::*;
use pipeline::*;
use settings::*;
use staging::*;

pub use budget::{set_threads, ResourceError};
pub use commands::*;
pub use pipeline::{demo, run_all};
pub(crate) use settings::check_sequence_flags;
pub use settings::{flagged, RunSettings};

/// A payload with the header it was written with and its digest.
pub struct Loaded<P> {
    pub header: Header,
    pub payload: P,
    pub digest: Digest,
}

impl<P: Payload> Loaded<P> {
    pub(crate) fn read(path: &Path) -> Result<Loaded<P>> {
        let (header, payload, digest) = artifacts::read::<P>(path)?;
        Ok(Loaded { header, payload, digest })
    }

    /// Computes the digest of the payload's artifact bytes, streamed through the hasher (an
    /// n x n matrix is not encoded into a second copy in memory).
    pub fn new(header: Header, payload: P) -> Result<Loaded<P>> {
        let digest = artifacts::digest(&header, &payload)
            .map_err(|e| OutputError(format!("cannot encode {}: {e}", P::KIND)))?;
        Ok(Loaded { header, payload, digest })
    }

    /// What [`crate::consistency`] compares: the file, its header and digest.
    pub(crate) fn seen(&self, path: &Path) -> crate::consistency::Seen {
        crate::consistency::Seen::new(path, &self.header, self.digest)
    }

    pub(crate) fn write(&self, path: &Path) -> Result<()> {
        crate::safe_io::write_artifact(path, &self.header, &self.payload)
    }

    /// [`Loaded::new`] while `next` works on the payload: the digest streams the encoding
    /// through one thread, so the next stage has the other cores meanwhile.
    pub(crate) fn beside<T: Send>(
        header: Header,
        payload: P,
        next: impl FnOnce(&P) -> Result<T> + Send,
    ) -> Result<(Loaded<P>, T)>
    where
        P: Sync,
    {
        let (digest, made) =
            rayon::join(|| artifacts::digest(&header, &payload), || next(&payload));
        let digest = digest.map_err(|e| OutputError(format!("cannot encode {}: {e}", P::KIND)))?;
        Ok((Loaded { header, payload, digest }, made?))
    }

    /// Writes into a run's staging folder (synced as a whole before it is published).
    pub(crate) fn write_staged(&self, path: &Path) -> Result<()> {
        crate::safe_io::write_staged_artifact(path, &self.header, &self.payload)
    }
}

/// Where the BVH text of a clip comes from.
pub enum Source {
    Files(Vec<PathBuf>),
    Embedded { name: &'static str, bytes: &'static [u8] },
}

/// `format`: what a clip given as `-` is (`--format`; None: told from its content).
pub(crate) fn stage_parse(
    source: &Source,
    read: &reseq_mocap::ReadOptions,
    format: Option<InputFormat>,
) -> Result<Loaded<Motion>> {
    let (header, motion) = parse_source(source, read, format)?;
    Loaded::new(header, motion)
}

/// [`stage_parse`] before its digest (which `run` takes beside the tangent stage).
pub(crate) fn parse_source(
    source: &Source,
    read: &reseq_mocap::ReadOptions,
    format: Option<InputFormat>,
) -> Result<(Header, Motion)> {
    let read = *read;
    let mut header = reseq_mocap::header(&read);
    let motion = match source {
        Source::Files(paths) => {
            // Read every file in command-line order (headers, digests, the .asf pairing),
            // then parse them in parallel; the first error in command-line order is the one
            // reported, whether it came from reading or from parsing, as if one after another.
            let mut jobs: Vec<Result<ParseJob>> = Vec::with_capacity(paths.len());
            // An `.amc` takes its skeleton from the nearest `.asf` before it on the command
            // line, so `05.asf 05_01.amc 05_14.amc` is a two-clip library.
            let mut skeleton: Option<(String, std::sync::Arc<Vec<u8>>)> = None;
            crate::stdin::check_once(paths)?;
            for (i, p) in paths.iter().enumerate() {
                use crate::stdin::Kind;
                // `-` is standard input, read through the same bounded reader; its kind comes
                // from --format or its content, a file's from its extension.
                let read_one = || -> Result<(Vec<u8>, Kind, String)> {
                    if crate::stdin::is_stdin(p) {
                        let bytes = crate::stdin::read(
                            read.limits.max_file_bytes,
                            Some("--max-file-bytes"),
                        )?;
                        let kind = crate::stdin::kind(&bytes, format, skeleton.is_some())?;
                        Ok((bytes, kind, crate::stdin::NAME.to_owned()))
                    } else {
                        let kind = match extension(p).as_str() {
                            "asf" => Kind::Asf,
                            "amc" => Kind::Amc,
                            _ => Kind::Bvh,
                        };
                        let bytes = crate::safe_io::read_input(p, read.limits.max_file_bytes)?;
                        Ok((bytes, kind, p.display().to_string()))
                    }
                };
                let (bytes, kind, name) = match read_one() {
                    Ok(read) => read,
                    Err(e) => {
                        jobs.push(Err(e));
                        break;
                    }
                };
                header = header
                    .setting(&format!("source.{i}"), &name)
                    .setting(&format!("source.{i}.blake3"), blake3_hex(&bytes));
                match kind {
                    Kind::Asf => skeleton = Some((name, std::sync::Arc::new(bytes))),
                    Kind::Amc => {
                        let Some((asf, asf_bytes)) = &skeleton else {
                            jobs.push(Err(anyhow!(
                                "{name}: an .amc motion needs its .asf skeleton before it on the \
                                 command line (for example `16.asf 16_15.amc`)"
                            )));
                            break;
                        };
                        let asf = (asf.clone(), asf_bytes.clone());
                        jobs.push(Ok(ParseJob { bytes, name, asf: Some(asf) }));
                    }
                    Kind::Bvh => jobs.push(Ok(ParseJob { bytes, name, asf: None })),
                }
            }
            let parsed: Vec<Result<Motion>> = {
                use rayon::prelude::*;
                jobs.into_par_iter().map(|job| job.and_then(|j| j.parse(&read))).collect()
            };
            let motions = parsed.into_iter().collect::<Result<Vec<Motion>>>()?;
            if let (Some((asf, _)), true) = (&skeleton, motions.is_empty()) {
                bail!("{asf}: an .asf skeleton needs at least one .amc motion after it");
            }
            let mut motions = motions;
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
    Ok((header, motion))
}

/// One clip to parse: its bytes and name, and for an `.amc` its `.asf` (name, bytes).
struct ParseJob {
    bytes: Vec<u8>,
    name: String,
    asf: Option<(String, std::sync::Arc<Vec<u8>>)>,
}

impl ParseJob {
    fn parse(self, read: &reseq_mocap::ReadOptions) -> Result<Motion> {
        let parsed = match &self.asf {
            Some((asf, asf_bytes)) => {
                reseq_mocap::parse_asf_amc(asf_bytes, asf, &self.bytes, &self.name, read)
            }
            None => reseq_mocap::parse_bvh(&self.bytes, &self.name, read),
        };
        parsed.map_err(mocap_error)
    }
}

/// The lower-case extension of a path ("" when it has none).
pub(crate) fn extension(p: &Path) -> String {
    p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

pub(crate) fn blake3_hex(bytes: &[u8]) -> String {
    Digest(*blake3::hash(bytes).as_bytes()).to_string()
}

pub(crate) fn stage_tangent(
    motion: &Loaded<Motion>,
    s: &reseq_tangent::TangentSettings,
) -> Result<Loaded<Tangent>> {
    Loaded::new(tangent_header(s, motion.digest), reseq_tangent::linearise(&motion.payload, s)?)
}

/// The tangent artifact's header: its settings and the motion it was made from.
pub(crate) fn tangent_header(s: &reseq_tangent::TangentSettings, motion: Digest) -> Header {
    reseq_tangent::header(s).input(artifacts::ArtifactKind::Motion, motion)
}

/// What the metric stage made: the whole matrix or the nearest-neighbour lists.
pub enum PoseDistances {
    All(Loaded<artifacts::Distances>),
    Nearest(Loaded<artifacts::Neighbours>),
}

impl PoseDistances {
    pub(crate) fn kind(&self) -> artifacts::ArtifactKind {
        match self {
            PoseDistances::All(_) => artifacts::ArtifactKind::Distances,
            PoseDistances::Nearest(_) => artifacts::ArtifactKind::Neighbours,
        }
    }

    pub(crate) fn digest(&self) -> Digest {
        match self {
            PoseDistances::All(d) => d.digest,
            PoseDistances::Nearest(d) => d.digest,
        }
    }

    /// The file `run` writes it to.
    pub(crate) fn file_name(&self) -> &'static str {
        match self {
            PoseDistances::All(_) => "distances.art",
            PoseDistances::Nearest(_) => crate::report::NEIGHBOURS_FILE,
        }
    }

    pub(crate) fn write(&self, path: &Path) -> Result<()> {
        match self {
            PoseDistances::All(d) => d.write(path),
            PoseDistances::Nearest(d) => d.write(path),
        }
    }

    pub(crate) fn write_staged(&self, path: &Path) -> Result<()> {
        match self {
            PoseDistances::All(d) => d.write_staged(path),
            PoseDistances::Nearest(d) => d.write_staged(path),
        }
    }

    pub(crate) fn kept(&self) -> Option<usize> {
        match self {
            PoseDistances::All(_) => None,
            PoseDistances::Nearest(d) => Some(d.payload.k),
        }
    }
}

/// The header the metric stage writes for `keep` (`All` or `Nearest`).
pub(crate) fn metric_header(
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
pub(crate) fn stage_metric(
    motion: &Loaded<Motion>,
    tangent: &Loaded<Tangent>,
    s: &reseq_metric::MetricSettings,
    keep: Keep,
) -> Result<PoseDistances> {
    let header = metric_header(s, keep, motion, tangent);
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
                reseq_metric::nearest(&motion.payload, &tangent.payload, s, k).map_err(explain)?;
            PoseDistances::Nearest(Loaded::new(header, nb)?)
        }
        _ => {
            let d =
                reseq_metric::distances(&motion.payload, &tangent.payload, s).map_err(explain)?;
            PoseDistances::All(Loaded::new(header, d)?)
        }
    })
}

pub(crate) fn stage_graph(
    d: &PoseDistances,
    s: &reseq_graph::GraphSettings,
) -> Result<Loaded<Graph>> {
    let header = reseq_graph::header(s).input(d.kind(), d.digest());
    let graph = match d {
        PoseDistances::All(d) => reseq_graph::build(&d.payload, s)?,
        PoseDistances::Nearest(nb) => reseq_graph::build_from_neighbours(&nb.payload, s)?,
    };
    Loaded::new(header, graph)
}

pub(crate) fn stage_geodesic(
    g: &Loaded<Graph>,
    s: &reseq_geodesic::GeodesicSettings,
) -> Result<Loaded<Geodesics>> {
    Loaded::new(geodesic_header(s, g.digest), reseq_geodesic::geodesics(&g.payload, s)?)
}

/// The geodesics artifact's header: its settings and the graph it was made from.
pub(crate) fn geodesic_header(s: &reseq_geodesic::GeodesicSettings, graph: Digest) -> Header {
    reseq_geodesic::header(s).input(artifacts::ArtifactKind::Graph, graph)
}

pub(crate) fn stage_mds(
    geo: &Loaded<Geodesics>,
    s: &reseq_mds::MdsSettings,
) -> Result<Loaded<Embedding>> {
    Loaded::new(mds_header(s, geo.digest), reseq_mds::embed(&geo.payload, s)?)
}

/// The embedding's header: its settings and the geodesics it was made from.
pub(crate) fn mds_header(s: &reseq_mds::MdsSettings, geodesics: Digest) -> Header {
    reseq_mds::header(s).input(artifacts::ArtifactKind::Geodesics, geodesics)
}

/// MDS of the f32 geodesics `run` keeps in memory; the embedding's header names the graph
/// as its input (there is no geodesics artifact) and records the storage.
pub(crate) fn stage_mds_f32(
    geo: reseq_geodesic::CompactGeodesics,
    g: &Loaded<Graph>,
    s: &reseq_mds::MdsSettings,
) -> Result<Loaded<Embedding>> {
    let header = reseq_mds::header(s)
        .setting("geodesics", "all pairs, f32, in memory")
        .input(artifacts::ArtifactKind::Graph, g.digest);
    Loaded::new(header, reseq_mds::embed_f32(geo.frames, geo.values, s)?)
}

/// `table_bytes`: the budget left for the motion-graph planner's exact-length tables.
pub(crate) fn stage_sequence(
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
            )
            .map_err(|e| with_vias(e, s, &g.payload.frames))?
        }
        (reseq_sequence::Playback::MotionGraph, None) => {
            bail!(
                "motion-graph playback compares poses: give the motion artifact with --motion \
                 motion.art (or choose --playback forward or --paper)"
            )
        }
        _ => reseq_sequence::resequence(&g.payload, &e.payload, s)
            .map_err(|e| with_vias(e, s, &g.payload.frames))?,
    };
    Loaded::new(header, path)
}

/// A planner error, with the request's via frames when they may be why it failed (a short
/// length cannot pass a far via frame; the planner's own sentence names start and end only).
fn with_vias(
    e: reseq_sequence::SequenceError,
    s: &reseq_sequence::SequenceSettings,
    kept: &[usize],
) -> anyhow::Error {
    use reseq_sequence::SequenceError as E;
    let vias = s.via.iter().map(ToString::to_string).collect::<Vec<_>>().join(",");
    match &e {
        E::LengthUnreachable { .. } | E::TooLong { .. } | E::ForwardTooLong { .. }
            if !s.via.is_empty() =>
        {
            anyhow!(
                "{e} (the path must also pass --via {vias}: a request of {} frames may be too \
                 short to reach {}; ask for more --frames, or fewer via frames)",
                s.min_frames.map_or_else(|| "this many".to_owned(), |f| f.to_string()),
                if s.via.len() == 1 { "it" } else { "them" }
            )
        }
        // Which frames the graph kept, as ranges: where a start, end or via frame may be.
        E::NotKept { .. } => {
            anyhow!("{e} (the kept frames: {}; choose frames there)", ranges(kept))
        }
        _ => e.into(),
    }
}

/// Sorted frame numbers as ranges, `0-99, 200-359` (the first 8 ranges, then how many more).
fn ranges(frames: &[usize]) -> String {
    let mut sorted = frames.to_vec();
    sorted.sort_unstable();
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i;
        while j + 1 < sorted.len() && sorted[j + 1] == sorted[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            sorted[i].to_string()
        } else {
            format!("{}-{}", sorted[i], sorted[j])
        });
        i = j + 1;
    }
    let more = parts.len().saturating_sub(8);
    parts.truncate(8);
    if more > 0 {
        parts.push(format!("and {more} more ranges"));
    }
    parts.join(", ")
}

pub(crate) fn stage_postprocess(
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
pub(crate) fn bvh_text_all(motion: &Motion) -> Result<String> {
    let frames: Vec<usize> = (0..motion.frames).collect();
    Ok(reseq_mocap::write_bvh(motion, &frames)?)
}

pub(crate) fn bvh_text(motion: &Motion, path: &PathArt) -> Result<String> {
    if path.total_frames != motion.frames {
        bail!(
            "the path indexes {} motion frames but the motion has {}: they come from different runs",
            path.total_frames,
            motion.frames
        );
    }
    Ok(reseq_mocap::write_bvh(motion, &path.frames)?)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod landmark_tests {
    use super::*;
    use reseq_graph::{GraphSettings, KChoice};

    #[test]
    fn auto_keeps_the_matrix_up_to_5000_frames_then_what_the_graph_needs() {
        let dt = 1.0 / 120.0;
        let iso = GraphSettings::default();
        assert_eq!(resolve_keep(Keep::Auto, 5000, dt, Some(&iso)), Keep::All);
        assert_eq!(resolve_keep(Keep::Auto, 5001, dt, Some(&iso)), Keep::Nearest(64));
        let iso = GraphSettings { k: KChoice::Fixed(100), ..GraphSettings::default() };
        assert_eq!(resolve_keep(Keep::Auto, 9000, dt, Some(&iso)), Keep::Nearest(100));
        // ST-Isomap at 120 Hz: tvwin = 18, so k + 1 windows of 37 frames.
        let st = GraphSettings {
            method: artifacts::Method::StIsomap,
            k: KChoice::Fixed(10),
            ..GraphSettings::default()
        };
        assert_eq!(resolve_keep(Keep::Auto, 9000, dt, Some(&st)), Keep::Nearest(407));
        // Without graph settings (`reseq metric`), and explicit choices untouched.
        assert_eq!(resolve_keep(Keep::Auto, 9000, dt, None), Keep::Nearest(64));
        assert_eq!(resolve_keep(Keep::All, 9000, dt, Some(&st)), Keep::All);
        assert_eq!(resolve_keep(Keep::Nearest(5), 10, dt, None), Keep::Nearest(5));
    }

    #[test]
    fn a_refused_setting_names_its_flag() {
        let e = geodesic_settings(&LandmarkOpts { landmarks: Some(0), ..Default::default() })
            .unwrap_err();
        assert_eq!(e.to_string(), "--landmarks must be at least 1, not 0");
        let s =
            geodesic_settings(&LandmarkOpts { landmarks: Some(7), ..Default::default() }).unwrap();
        assert_eq!(s.landmarks, Some(7));
        // A key whose flag has another name: the argument's id is the key.
        let e = flagged(reseq_artifacts::InvalidSetting::new("min_frames", "at least 1", 0));
        assert_eq!(e.to_string(), "--frames must be at least 1, not 0");
        let e =
            flagged(reseq_artifacts::InvalidSetting::new("c_ctn", "a positive finite number", -1));
        assert_eq!(e.to_string(), "--c-ctn must be a positive finite number, not -1");
        // A key no flag sets keeps the crate's wording.
        let e = flagged(reseq_artifacts::InvalidSetting::new("nothing", "at least 1", 0));
        assert_eq!(e.to_string(), "nothing must be at least 1, not 0");
    }

    #[test]
    fn landmark_memory_checks() {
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
