//! BVH reading and writing: BVH text to a Motion artifact and chosen frames back to BVH.
//! CMU's native ASF/AMC pairs are read into the same Motion ([`read_asf_amc_files`]).
//!
//! Reading (METHOD section 1) goes through our own validating parser first, which refuses
//! every malformed input with the file and line, then (with the non-default feature
//! `bvh-anim-cross-check`) through bvh_anim 0.4 inside a panic guard, cross-checked with ours. Channel values are kept as the f64
//! nearest to the decimal text, so that writing (METHOD section 10) reproduces them exactly.

mod amc;
mod asf;
mod asf_amc;
#[cfg(feature = "bvh-anim-cross-check")]
mod backend;
mod error;
mod parse;
mod up;
mod write;

pub use asf_amc::{parse_asf_amc, read_asf_amc_files};
pub use error::MocapError;
pub use reseq_artifacts::euler::{euler_to_quat, quat_to_euler, rotation_order};
pub use up::detect_up;
pub use write::{bvh_bytes, write_bvh, write_bvh_rows};

use reseq_artifacts::quat::{self, Quat};
use reseq_artifacts::{
    ArtifactKind, Channel, Header, InvalidSetting, Motion, Skeleton, Up, ValueText,
};
use std::path::Path;

/// How the reference-pose lead-in at the start of a clip is handled (METHOD section 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeadIn {
    /// Detect it with the rule of METHOD section 1 and drop it.
    Auto,
    /// Keep every frame.
    Keep,
    /// Drop exactly this many frames.
    Drop(usize),
}

/// `--lead-in` text that is not `auto`, `keep` or a number of frames.
#[derive(Debug, thiserror::Error)]
#[error("`{0}` is not `auto`, `keep` or a number of frames")]
pub struct ParseLeadInError(String);

impl std::str::FromStr for LeadIn {
    type Err = ParseLeadInError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "auto" => Ok(LeadIn::Auto),
            "keep" => Ok(LeadIn::Keep),
            n => n.parse().map(LeadIn::Drop).map_err(|_| ParseLeadInError(n.to_owned())),
        }
    }
}

impl std::fmt::Display for LeadIn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LeadIn::Auto => f.write_str("auto"),
            LeadIn::Keep => f.write_str("keep"),
            LeadIn::Drop(n) => write!(f, "drop:{n}"),
        }
    }
}

impl serde::Serialize for LeadIn {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Size limits checked before anything large is allocated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Limits {
    pub max_file_bytes: u64,
    pub max_joints: usize,
    pub max_depth: usize,
    pub max_channels: usize,
}

impl Limits {
    /// The limits when none is given: far above any motion capture, low enough that a hostile
    /// file cannot make the reader allocate without bound.
    pub const DEFAULT: Limits = Limits {
        max_file_bytes: 1 << 30,
        max_joints: 10_000,
        max_depth: 256,
        max_channels: 100_000,
    };
}

impl Default for Limits {
    fn default() -> Self {
        Limits::DEFAULT
    }
}

/// Settings of the motion stage (the header records every field, [`header`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReadOptions {
    pub lead_in: LeadIn,
    /// Replaces the file's frame time (seconds), e.g. for 60_01, labelled 120 Hz but 60 Hz.
    pub frame_time: Option<f64>,
    /// Keep every N-th frame after the lead-in (N >= 1).
    pub every: usize,
    #[serde(flatten)]
    pub limits: Limits,
    /// The file's vertical axis; `None` detects it from the rest pose ([`detect_up`]).
    pub up: Option<Up>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            lead_in: LeadIn::Auto,
            frame_time: None,
            every: 1,
            limits: Limits::default(),
            up: None,
        }
    }
}

/// The frame times accepted, in seconds (a file's or `--frame-time`): a microsecond to an
/// hour. Outside it a clip is no motion capture, and bvh_anim, which stores the frame time
/// as a `Duration`, reads 1e300 as 18446744073.7 (issue 14).
pub const FRAME_TIME_RANGE: std::ops::RangeInclusive<f64> = 1e-6..=3600.0;

impl ReadOptions {
    /// Checks the settings themselves, before any file is read (every reader calls it).
    pub fn check(&self) -> Result<(), InvalidSetting> {
        reseq_artifacts::settings::at_least_one("every", self.every)?;
        if let Some(t) = self.frame_time {
            if !FRAME_TIME_RANGE.contains(&t) {
                return Err(InvalidSetting::new(
                    "frame_time",
                    "a number of seconds from 0.000001 to 3600",
                    t,
                ));
            }
        }
        Ok(())
    }
}

/// The artifact header of a Motion read with `settings` (the CLI adds input digests).
pub fn header(settings: &ReadOptions) -> Header {
    Header::new(ArtifactKind::Motion, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(settings)
}

/// Reads an input file through the bounded reader (the limit counted from the stream, so a
/// FIFO or device is refused as soon as it delivers more than `limit` bytes).
pub(crate) fn read_input(path: &Path, limit: u64, name: &str) -> Result<Vec<u8>, MocapError> {
    use reseq_artifacts::input::{read_limited, InputError};
    read_limited(path, limit).map_err(|e| match e {
        InputError::Io(error) => MocapError::Io { path: path.display().to_string(), error },
        InputError::TooLarge { size, limit } => MocapError::FileTooLarge {
            file: name.to_owned(),
            size: size.unwrap_or(limit.saturating_add(1)),
            limit,
        },
    })
}

/// Reads a BVH file. The file size is checked against `opts.limits` as it is read; the
/// file's name (without folders) names it in messages and in `Motion::sources`.
pub fn read_bvh_file(path: &Path, opts: &ReadOptions) -> Result<Motion, MocapError> {
    opts.check()?;
    let shown = path.display().to_string();
    let name = path.file_name().map_or_else(|| shown.clone(), |n| n.to_string_lossy().into_owned());
    let bytes = read_input(path, opts.limits.max_file_bytes, &name)?;
    parse_bvh(&bytes, &name, opts)
}

/// Parses BVH bytes; `source_name` names the text in messages and in `Motion::sources`.
pub fn parse_bvh(
    bytes: &[u8],
    source_name: &str,
    opts: &ReadOptions,
) -> Result<Motion, MocapError> {
    opts.check()?;
    if bytes.len() as u64 > opts.limits.max_file_bytes {
        return Err(MocapError::FileTooLarge {
            file: source_name.to_owned(),
            size: bytes.len() as u64,
            limit: opts.limits.max_file_bytes,
        });
    }
    let text = parse::decode_text(bytes, source_name)?;
    let parsed = parse::parse_text(text, source_name, &opts.limits)?;
    #[cfg(feature = "bvh-anim-cross-check")]
    backend::cross_check(text, source_name, &parsed)?;
    build_motion(parsed, source_name, opts)
}

/// Lead-in length by the rule of METHOD section 1.
fn detect_lead_in(skeleton: &Skeleton, values: &[f64], frames: usize) -> usize {
    if frames < 3 {
        return 0;
    }
    let c = skeleton.channel_count();
    // Every channel but the root's position channels.
    let used: Vec<usize> = skeleton
        .joints
        .iter()
        .enumerate()
        .flat_map(|(j, joint)| joint.channels.iter().map(move |ch| (j, *ch)))
        .enumerate()
        .filter(|(_, (j, ch))| *j != 0 || ch.is_rotation())
        .map(|(k, _)| k)
        .collect();
    let row = |i: usize| &values[i * c..(i + 1) * c];
    let jumps: Vec<f64> = (0..frames - 1)
        .map(|i| {
            let (a, b) = (row(i), row(i + 1));
            used.iter().map(|&k| (b[k] - a[k]).powi(2)).sum::<f64>().sqrt()
        })
        .collect();
    let mut sorted = jumps.clone();
    sorted.sort_by(f64::total_cmp);
    let m = sorted.len();
    let med = if m % 2 == 1 { sorted[m / 2] } else { 0.5 * (sorted[m / 2 - 1] + sorted[m / 2]) };
    // All values are finite (the parser refuses NaN and inf), so plain comparisons do.
    if med <= 0.0 {
        return 0;
    }
    let root = &skeleton.joints[0];
    let root_still = root.channels.iter().zip(row(0)).all(|(ch, &v)| !ch.is_rotation() || v == 0.0);
    if !root_still || jumps[0] <= 5.0 * med {
        return 0;
    }
    // Frame 0 goes; then each frame i while j(i) > 3 med. j is defined up to frames - 2, so
    // the last frame always stays.
    let mut dropped = 1;
    while dropped < jumps.len() && jumps[dropped] > 3.0 * med {
        dropped += 1;
    }
    dropped
}

/// Rest-pose height: the extent along the up axis of every joint and End Site with all
/// rotations zero.
fn rest_height(skeleton: &Skeleton, up: Up) -> f64 {
    let a = up.index();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (joint, p) in skeleton.joints.iter().zip(up::rest_positions(skeleton)) {
        lo = lo.min(p[a]);
        hi = hi.max(p[a]);
        if let Some(site) = joint.end_site {
            let y = p[a] + site[a];
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    hi - lo
}

fn build_motion(
    parsed: parse::Parsed,
    file: &str,
    opts: &ReadOptions,
) -> Result<Motion, MocapError> {
    let parse::Parsed { skeleton, frame_time: file_time, frames: total, values, exponents, .. } =
        parsed;
    let up = opts.up.unwrap_or_else(|| detect_up(&skeleton));
    let height = rest_height(&skeleton, up);
    if !(height.is_finite() && height > 0.0) {
        return Err(MocapError::ZeroHeight { file: file.to_owned(), height, up });
    }
    let dropped = match opts.lead_in {
        LeadIn::Auto => detect_lead_in(&skeleton, &values, total),
        LeadIn::Keep => 0,
        LeadIn::Drop(n) if n < total => n,
        LeadIn::Drop(n) => {
            return Err(MocapError::LeadInTooLong { file: file.to_owned(), drop: n, frames: total })
        }
    };
    let every = opts.every;
    let source_frames: Vec<usize> = (dropped..total).step_by(every).collect();
    let c = skeleton.channel_count();
    let m = skeleton.joints.len();
    let offsets = skeleton.channel_offsets();
    let mut channels = Vec::with_capacity(source_frames.len() * c);
    let mut rotations: Vec<Quat> = Vec::with_capacity(source_frames.len() * m);
    let mut root_positions = Vec::with_capacity(source_frames.len());
    let root = &skeleton.joints[0];
    for (kept, &f) in source_frames.iter().enumerate() {
        let row = &values[f * c..(f + 1) * c];
        channels.extend_from_slice(row);
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let at = offsets[j];
            let mut q = reseq_artifacts::euler::joint_rotation(
                &joint.channels,
                &row[at..at + joint.channels.len()],
            );
            if kept > 0 && quat::dot(rotations[(kept - 1) * m + j], q) < 0.0 {
                q = quat::neg(q);
            }
            rotations.push(q);
        }
        let mut p = [0.0; 3];
        for (ch, &v) in root.channels.iter().zip(row) {
            if !ch.is_rotation() {
                p[ch.axis()] = v;
            }
        }
        root_positions.push(p);
    }
    let frame_time = opts.frame_time.unwrap_or(file_time) * every as f64;
    Ok(Motion {
        sources: vec![file.to_owned()],
        skeleton,
        frame_time,
        frames: source_frames.len(),
        channels,
        value_text: ValueText { exponents, computed_rows: Vec::new() },
        rotations,
        root_positions,
        height,
        clip_starts: vec![0],
        source_frames,
        lead_in_dropped: vec![dropped],
        every,
        up,
        up_given: opts.up.is_some(),
    })
}

fn layout(skeleton: &Skeleton) -> Vec<(&str, Option<usize>, &[Channel], bool)> {
    skeleton
        .joints
        .iter()
        .map(|j| (j.name.as_str(), j.parent, j.channels.as_slice(), j.end_site.is_some()))
        .collect()
}

/// Several clips of one skeleton as one frame set, `clip_starts` marking where each begins.
///
/// The clips must have the same joint names, parents, channel layouts and End Sites, the
/// same `every` and the same frame time (to 1e-9 relative); offsets may differ slightly
/// (the same actor captured twice) and the first clip's skeleton and height are kept.
/// Clips whose summed bone lengths differ by this factor or more are not one library.
const OFFSET_RATIO: f64 = 2.0;

/// The summed lengths of a skeleton's offsets (End Sites included).
fn bone_length(s: &reseq_artifacts::Skeleton) -> f64 {
    let norm = |o: &[f64; 3]| (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
    s.joints.iter().map(|j| norm(&j.offset) + j.end_site.as_ref().map_or(0.0, norm)).sum()
}

/// A number in at most 4 significant digits, for messages.
fn short_number(v: f64) -> String {
    let s = format!("{v:.4}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

pub fn concat(motions: Vec<Motion>) -> Result<Motion, MocapError> {
    let mut iter = motions.into_iter();
    let mut out = iter.next().ok_or(MocapError::ConcatEmpty)?;
    let first_name = out.sources.join("+");
    let first_layout: Vec<_> = layout(&out.skeleton)
        .into_iter()
        .map(|(n, p, c, e)| (n.to_owned(), p, c.to_vec(), e))
        .collect();
    for next in iter {
        let mismatch = |what: String| MocapError::ConcatMismatch {
            first: first_name.clone(),
            other: next.sources.join("+"),
            what,
        };
        let other = layout(&next.skeleton);
        if other.len() != first_layout.len() {
            return Err(mismatch(format!("{} joints against {}", other.len(), first_layout.len())));
        }
        for (a, b) in first_layout.iter().zip(&other) {
            if a.0 != b.0 {
                return Err(mismatch(format!("joint `{}` against `{}`", b.0, a.0)));
            }
            if a.1 != b.1 || a.2 != b.2 || a.3 != b.3 {
                return Err(mismatch(format!(
                    "joint `{}` has a different parent, channel layout or End Site",
                    a.0
                )));
            }
        }
        // The same joints at another scale (centimetres against metres or inches, or another
        // subject's skeleton mistaken for this one): transitions between them would be
        // jumps of the whole body. Factor 2 in the summed bone lengths is no one subject.
        let (a, b) = (bone_length(&out.skeleton), bone_length(&next.skeleton));
        if a > 0.0 && b > 0.0 && (b / a >= OFFSET_RATIO || a / b >= OFFSET_RATIO) {
            return Err(mismatch(format!(
                "its joint offsets are {:.3}x those of the first clip (bones {} against {} \
                 units long in all): another unit or another skeleton; scale one clip to the \
                 other's units, or run them separately",
                b / a,
                crate::short_number(b),
                crate::short_number(a)
            )));
        }
        if next.up != out.up {
            return Err(mismatch(format!(
                "up axis {} against {} (give --up to read both alike)",
                next.up, out.up
            )));
        }
        if next.every != out.every {
            return Err(mismatch(format!("every {} against {}", next.every, out.every)));
        }
        let (a, b) = (out.frame_time, next.frame_time);
        if (a - b).abs() > 1e-9 * a.abs().max(b.abs()) {
            return Err(mismatch(format!("frame time {b} s against {a} s")));
        }
        let base = out.frames;
        out.value_text.exponents |= next.value_text.exponents;
        let computed = &mut out.value_text.computed_rows;
        if !computed.is_empty() || !next.value_text.computed_rows.is_empty() {
            computed.resize(base, false);
            computed.extend((0..next.frames).map(|f| next.value_text.is_computed(f)));
        }
        out.clip_starts.extend(next.clip_starts.iter().map(|s| s + base));
        out.frames += next.frames;
        out.channels.extend_from_slice(&next.channels);
        out.rotations.extend_from_slice(&next.rotations);
        out.root_positions.extend_from_slice(&next.root_positions);
        out.source_frames.extend_from_slice(&next.source_frames);
        out.lead_in_dropped.extend_from_slice(&next.lead_in_dropped);
        out.sources.extend(next.sources);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A 3-joint skeleton, root with 6 channels and two chained joints with 3.
    fn clip(rows: &[&str]) -> String {
        let mut s = String::from(
            "HIERARCHY\nROOT hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n  JOINT knee\n  {\n    OFFSET 0 -4 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT foot\n    {\n      OFFSET 0 -5 1\n      CHANNELS 3 Xrotation Yrotation Zrotation\n      End Site\n      {\n        OFFSET 0 -1 2\n      }\n    }\n  }\n}\nMOTION\n",
        );
        s.push_str(&format!("Frames: {}\nFrame Time: 0.01\n", rows.len()));
        for r in rows {
            s.push_str(r);
            s.push('\n');
        }
        s
    }

    fn rows_with(jumps: &[f64], root_rot0: f64) -> Vec<String> {
        // Frame i has knee Z angle = cumulative sum of jumps; j(i) = jumps[i].
        let mut a = 0.0;
        let mut out = vec![format!("1 2 3 {root_rot0} 0 0 {a} 0 0 0 0 0")];
        for &j in jumps {
            a += j;
            out.push(format!("1 2 3 0 0 0 {a} 0 0 0 0 0"));
        }
        out
    }

    fn parse(text: &str, opts: &ReadOptions) -> Motion {
        parse_bvh(text.as_bytes(), "t.bvh", opts).unwrap()
    }

    #[test]
    fn lead_in_rule() {
        // Median jump 1: frame 0 (j = 10 > 5) goes, frames 1, 2 (j = 4 > 3) go, frame 3
        // (j = 3, not > 3) stays.
        let rows = rows_with(&[10.0, 4.0, 4.0, 3.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], 0.0);
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let m = parse(&clip(&refs), &ReadOptions::default());
        assert_eq!(m.lead_in_dropped, vec![3]);
        assert_eq!(m.frames, 12 - 3);
        assert_eq!(m.source_frames[0], 3);
        // Root rotated in frame 0: not a reference pose, nothing dropped.
        let rows = rows_with(&[10.0, 4.0, 4.0, 3.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], 0.5);
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        assert_eq!(parse(&clip(&refs), &ReadOptions::default()).lead_in_dropped, vec![0]);
        // j(0) = 5 med exactly: not > 5 med.
        let rows = rows_with(&[5.0, 1.0, 1.0, 1.0, 1.0], 0.0);
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        assert_eq!(parse(&clip(&refs), &ReadOptions::default()).lead_in_dropped, vec![0]);
        // Median 0 (a still clip with one jump): nothing dropped.
        let rows = rows_with(&[10.0, 0.0, 0.0, 0.0], 0.0);
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        assert_eq!(parse(&clip(&refs), &ReadOptions::default()).lead_in_dropped, vec![0]);
        // Two frames: too short to judge.
        let rows = rows_with(&[50.0], 0.0);
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        assert_eq!(parse(&clip(&refs), &ReadOptions::default()).lead_in_dropped, vec![0]);
        // The run of big steps ends the lead-in at the first ordinary step.
        let rows = rows_with(&[100.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0], 0.0);
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let m = parse(&clip(&refs), &ReadOptions::default());
        assert_eq!(m.lead_in_dropped, vec![2]);
    }

    #[test]
    fn lead_in_ignores_root_position() {
        // A root that moves 100 units per frame but no rotations change: med = 0.
        let rows: Vec<String> =
            (0..6).map(|i| format!("{} 0 0 0 0 0 0 0 0 0 0 0", 100 * i)).collect();
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        assert_eq!(parse(&clip(&refs), &ReadOptions::default()).lead_in_dropped, vec![0]);
    }

    #[test]
    fn every_frame_time_and_drop() {
        let rows: Vec<String> = (0..10).map(|i| format!("0 0 0 0 0 0 {i} 0 0 0 0 0")).collect();
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let text = clip(&refs);
        let opts = ReadOptions { lead_in: LeadIn::Drop(3), every: 3, ..ReadOptions::default() };
        let m = parse(&text, &opts);
        assert_eq!(m.source_frames, vec![3, 6, 9]);
        assert_eq!(m.frames, 3);
        assert_eq!(m.channel_row(1)[6], 6.0);
        assert!((m.frame_time - 0.03).abs() < 1e-15);
        assert_eq!(m.every, 3);
        let opts = ReadOptions { frame_time: Some(0.5), every: 2, ..ReadOptions::default() };
        assert_eq!(parse(&text, &opts).frame_time, 1.0);
        let opts = ReadOptions { lead_in: LeadIn::Drop(10), ..ReadOptions::default() };
        assert!(matches!(
            parse_bvh(text.as_bytes(), "t", &opts),
            Err(MocapError::LeadInTooLong { drop: 10, frames: 10, .. })
        ));
        for bad in [
            ReadOptions { every: 0, ..ReadOptions::default() },
            ReadOptions { frame_time: Some(0.0), ..ReadOptions::default() },
            ReadOptions { frame_time: Some(f64::NAN), ..ReadOptions::default() },
        ] {
            assert!(matches!(parse_bvh(text.as_bytes(), "t", &bad), Err(MocapError::Setting(_))));
        }
    }

    #[test]
    fn height_root_positions_and_rotations() {
        let text = clip(&[
            "1 2 3 0 0 0 0 0 0 0 0 0",
            "4 5 6 90 0 0 0 0 0 0 0 0",
            "4 5 6 -170 0 0 0 0 0 0 0 0",
        ]);
        let m = parse(&text, &ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() });
        // Y: hips 0, knee -4, foot -9, End Site -10.
        assert_eq!(m.height, 10.0);
        assert_eq!(m.root_positions, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [4.0, 5.0, 6.0]]);
        assert_eq!(m.rotation(0, 0), quat::IDENTITY);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = m.rotation(1, 0);
        assert!((q[0] - h).abs() < 1e-12 && (q[3] - h).abs() < 1e-12);
        // -170 about Z is (cos -85, 0, 0, sin -85); the continuous sign is its negation.
        let q = m.rotation(2, 0);
        assert!(quat::dot(m.rotation(1, 0), q) >= 0.0);
        let r = (-85f64).to_radians();
        assert!((q[0] + r.cos()).abs() < 1e-12 && (q[3] + r.sin()).abs() < 1e-12, "{q:?}");
        assert_eq!(m.rotation(2, 1), quat::IDENTITY);
    }

    #[test]
    fn concat_clips() {
        let a = parse(
            &clip(&["0 0 0 0 0 0 0 0 0 0 0 0", "1 0 0 0 0 0 0 0 0 0 0 0"]),
            &ReadOptions::default(),
        );
        let mut b = parse(&clip(&["2 0 0 0 0 0 0 0 0 0 0 0"; 3]), &ReadOptions::default());
        b.sources = vec!["b.bvh".into()];
        b.skeleton.joints[1].offset[1] = -4.001;
        let c = concat(vec![a.clone(), b.clone()]).unwrap();
        assert_eq!(c.frames, 5);
        assert_eq!(c.clip_starts, vec![0, 2]);
        assert_eq!(c.source_frames, vec![0, 1, 0, 1, 2]);
        assert_eq!(c.lead_in_dropped, vec![0, 0]);
        assert_eq!(c.sources, vec!["t.bvh".to_owned(), "b.bvh".to_owned()]);
        assert_eq!(c.skeleton, a.skeleton);
        assert_eq!(c.channel_row(2)[0], 2.0);
        assert_eq!(c.rotations.len(), 5 * 3);
        let nested = concat(vec![c.clone(), a.clone()]).unwrap();
        assert_eq!(nested.clip_starts, vec![0, 2, 5]);
        let mut slow = b.clone();
        slow.frame_time = 0.02;
        assert!(matches!(concat(vec![a.clone(), slow]), Err(MocapError::ConcatMismatch { .. })));
        let mut renamed = b.clone();
        renamed.skeleton.joints[2].name = "toe".into();
        assert!(matches!(concat(vec![a.clone(), renamed]), Err(MocapError::ConcatMismatch { .. })));
        let mut rechanneled = b;
        rechanneled.skeleton.joints[2].channels.reverse();
        assert!(matches!(concat(vec![a, rechanneled]), Err(MocapError::ConcatMismatch { .. })));
        assert!(matches!(concat(vec![]), Err(MocapError::ConcatEmpty)));
    }

    #[test]
    fn header_records_every_setting() {
        let h = header(&ReadOptions {
            lead_in: LeadIn::Drop(2),
            frame_time: Some(0.01),
            ..ReadOptions::default()
        });
        assert_eq!(h.settings["lead_in"], "drop:2");
        assert_eq!(h.settings["frame_time"], "0.01");
        assert_eq!(h.settings["every"], "1");
        assert_eq!(h.settings["max_joints"], "10000");
        assert_eq!(h.settings["up"], "default");
        assert_eq!(h.settings.len(), 8);
        let given = header(&ReadOptions { up: Some(Up::Z), ..ReadOptions::default() });
        assert_eq!(given.settings["up"], "z");
        assert_eq!(h.kind, ArtifactKind::Motion);
    }
}
