//! Post-processing of a re-sequenced clip (METHOD section 8, beyond the paper).
//!
//! Input: the source [`Motion`] and a [`Path`] (source frames in output order). Output: a new
//! `Motion` for the output clip, whose channel rows are what a BVH writer copies.
//!
//! - **Root re-integration** ([`RootMode::Reintegrate`]): the root's floor-plane (X, Z)
//!   translation and heading (yaw about world Y; BVH is Y up) are rebuilt by integrating each
//!   chosen source frame's root displacement `r[f+1] - r[f]` (the backward difference at a
//!   clip's last frame), expressed in that frame's heading frame, along the output; the
//!   heading by integrating the source yaw change likewise. Height, pitch and roll come from
//!   the source frame. The output starts at the first output frame's source pose.
//!
//!   Heading: the root rotation `R` is split by a swing-twist decomposition about world Y,
//!   `R = Yaw(psi) * Rest`, with the twist `Yaw(psi)` the normalised `(w, 0, y, 0)` part of
//!   `R` (so `psi = 2 atan2(y, w)`) and `Rest = Yaw(psi)^-1 R` the pitch and roll. Re-
//!   integration only ever pre-multiplies a yaw, `R' = Yaw(theta) * R`, which keeps `Rest`.
//!
//!   Integration is exact along a run of consecutive source frames: there the integrated
//!   displacements telescope, so the run is the source run under one rigid floor-plane motion
//!   (turn `theta` about Y, then a shift), which is how it is computed. The first run keeps
//!   `theta = 0` and no shift, so its rows are copied from the source unchanged; each jump
//!   starts a new run placed where the integrated step from the frame before the jump leads.
//!
//! - **Transition blending** at every jump (consecutive output frames that are not
//!   consecutive in one source clip), over `blend_window` seconds:
//!   - [`Blend::Inertialize`] (Bollo, GDC 2016/2018): at the jump the offset from the new
//!     target frame to the pose the output was heading to (the continuation: the frame after
//!     the one before the jump, extrapolated at a clip's end) is taken per joint as a rotation
//!     vector (twice the half-angle log of `C * X^-1`) and for the root position, with its
//!     velocity (offset at the jump minus the offset between the frame before the jump and
//!     the frame before the target, that one taken as the rotation vector nearest the
//!     jump's: near a half turn the two shortest arcs can point opposite ways). It decays to zero with a quintic polynomial, value and
//!     velocity matched at the jump, zero acceleration at both ends, and value, velocity and
//!     acceleration zero at the end of the window (a quintic, not a spring, because it
//!     reaches zero exactly: after the window the output IS the target).
//!   - [`Blend::Crossfade`] (Kovar, Gleicher & Pighin): per joint a slerp, and for the root
//!     position a lerp, from the continuation of the clip before the jump to the clip after
//!     it, with weight `3u^2 - 2u^3` of the new clip at `u = elapsed / window`; the first
//!     blended frame is the old clip's next frame, and from the end of the window on the
//!     output is the new clip.
//!
//!   Both blend the output of re-integration. A jump inside an active blend starts a new one
//!   from the output as shown: the continuation is the previous run carrying the offset that
//!   the last output frame had from it.
//!
//! - **Foot locking** ([`footlock`], Kovar, Schreiner & Gleicher): on the output frames whose
//!   source frame has a foot planted (low and still), the foot's floor-plane position is held
//!   where it was at the start of the contact by a two-bone IK on its leg (hip and knee turned,
//!   the foot's world orientation kept), and the correction is let go over 0.1 s after it.
//!   It runs last, on the output of the steps above, whenever one of them is on and the path
//!   has a jump: a path without one is its source's own playback, which no transition made
//!   slide, and stays a copy of it.
//!
//! A frame that no post-process changes (in the first run and outside every blend window)
//! has its channel row copied bit for bit from the source, so the identity re-sequence comes
//! out unchanged. Computed rows hold Euler angles in each joint's own channel order,
//! continuous with the previous output frame; non-root position channels are copied.

use reseq_artifacts::euler::{joint_angles, joint_rotation};
use reseq_artifacts::quat::{self, Quat};
use reseq_artifacts::{ArtifactKind, Header, InvalidSetting, Motion, Path, Payload};

/// What happens to the root's floor-plane translation and heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum RootMode {
    /// As in the source frames (the paper).
    #[default]
    Source,
    /// Rebuilt by integrating the source frames' displacements along the output.
    Reintegrate,
}

impl RootMode {
    pub fn name(self) -> &'static str {
        match self {
            RootMode::Source => "source",
            RootMode::Reintegrate => "reintegrate",
        }
    }
}

/// With re-integration, what happens to the output's net turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Heading {
    /// Spread the difference between the output's net turn and the source's over the output
    /// as a constant yaw rate (at most `MAX_HEADING_RATE`), so that a lengthened straight walk
    /// stays straight ([`straighten`]).
    #[default]
    MatchSource,
    /// Keep whatever turn the copied runs add up to.
    Free,
}

/// How a jump is smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Blend {
    /// No smoothing (the paper).
    #[default]
    None,
    /// Bollo's inertialization: the offset to the new frame decays to zero over the window.
    Inertialize,
    /// Kovar's crossfade: slerp from the old clip's continuation to the new clip.
    Crossfade,
}

impl Blend {
    pub fn name(self) -> &'static str {
        match self {
            Blend::None => "none",
            Blend::Inertialize => "inertialize",
            Blend::Crossfade => "crossfade",
        }
    }
}

/// The length of a blend when none is given, seconds.
pub const DEFAULT_BLEND_WINDOW: f64 = 0.2;

/// Whether feet are locked when not said: yes, except on a path of the paper's playback, which
/// plays the local motion backwards, where holding the source's contacts twists the leg.
/// Measured on 16_15 (st-isomap, 23 -> 373, 525 frames, paper + reintegrate + inertialize):
/// discontinuity mean 2.32 without locking, 5.10 with it.
pub fn default_foot_lock(paper_playback: bool) -> bool {
    !paper_playback
}

/// Settings of the post-process stage (the header records every field, [`header`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PostSettings {
    pub root: RootMode,
    pub blend: Blend,
    /// Length of a blend in seconds (finite, >= 0; 0 turns blending off).
    pub blend_window: f64,
    /// With re-integration: whether the output's net turn is brought to the source's.
    pub heading: Heading,
    /// Footskate cleanup: hold a foot planted on the output frames whose source frame has it
    /// in contact (two-bone IK on the leg, let go smoothly; [`footlock`]). Applies only when
    /// some post-process is on.
    pub foot_lock: bool,
}

impl Default for PostSettings {
    fn default() -> Self {
        PostSettings {
            root: RootMode::Source,
            blend: Blend::None,
            blend_window: DEFAULT_BLEND_WINDOW,
            heading: Heading::default(),
            foot_lock: true,
        }
    }
}

/// The fastest heading correction [`straighten`] applies, radians per second (8 degrees/s: a
/// walk bending that slowly takes 11 s to turn a right angle, and a planted foot half a body
/// width from the root's axis slides about 0.01 H/s, a few percent of a walk's own skate).
pub const MAX_HEADING_RATE: f64 = 8.0 * std::f64::consts::PI / 180.0;
/// The net turn is measured between the mean headings of the first and the last this many
/// seconds (the quality figure's window).
pub const HEADING_WINDOW: f64 = 0.5;

impl PostSettings {
    /// True when no post-process is on (the output would be the source rows unchanged).
    pub fn is_off(&self) -> bool {
        self.root == RootMode::Source && self.blend == Blend::None
    }

    /// Checks the settings themselves ([`postprocess`] calls it first).
    pub fn check(&self) -> Result<(), InvalidSetting> {
        reseq_artifacts::settings::non_negative("blend_window", self.blend_window)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PostError {
    #[error("invalid setting: {0}")]
    Setting(#[from] InvalidSetting),
    #[error("the source motion is inconsistent: {0}")]
    BadMotion(String),
    #[error("the path has no frames")]
    EmptyPath,
    #[error(
        "the path indexes {path} motion frames but the motion has {motion}: they come from \
         different runs"
    )]
    PathMismatch { path: usize, motion: usize },
    #[error("path frame {frame} is past the motion's {frames} frames")]
    FrameOutOfRange { frame: usize, frames: usize },
    #[error(
        "joint `{joint}` lists two rotation channels about one axis, so its computed rotation \
         cannot be written as Euler angles"
    )]
    RotationOrder { joint: String },
    #[error("output frame {frame} has a non-finite channel value (source values too large)")]
    NotFinite { frame: usize },
}

/// The artifact header of a post-processed motion, with every setting.
pub fn header(settings: &PostSettings) -> Header {
    Header::new(ArtifactKind::Motion, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(settings)
}

/// One pose: per joint its local rotation, and the root translation.
#[derive(Debug, Clone, PartialEq)]
struct Pose {
    rot: Vec<Quat>,
    pos: [f64; 3],
}

const Y_AXIS: [f64; 3] = [0.0, 1.0, 0.0];

fn yaw_quat(theta: f64) -> Quat {
    quat::from_axis_angle(Y_AXIS, theta)
}

/// An angle moved into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let r = a - tau * (a / tau).round();
    if r <= -std::f64::consts::PI {
        r + tau
    } else {
        r
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `a^k` for a unit quaternion, along the shortest arc.
fn qpow(a: Quat, k: f64) -> Quat {
    quat::exp(scale(quat::log(quat::fold(a)), k))
}

/// Rotation vector (radians, axis times angle) of the shortest arc of `q`.
fn rotvec(q: Quat) -> [f64; 3] {
    scale(quat::log(quat::fold(q)), 2.0)
}

/// The rotation vector of `q` nearest `near`. A turn by `a` about the unit axis `u` has the
/// rotation vectors `(a + 2 pi k) u` for every integer `k`; `rotvec` gives `|a| <= pi`, and
/// for `|near| <= pi` the nearest is one of `k = -1, 0, 1` (ties to the shortest arc).
fn rotvec_near(q: Quat, near: [f64; 3]) -> [f64; 3] {
    let r = rotvec(q);
    let a = quat::norm3(r);
    if a < 1e-12 {
        // No turn: its other rotation vectors have norm 2 pi, never nearer to `|near| <= pi`.
        return r;
    }
    let turn = scale(r, std::f64::consts::TAU / a);
    let dist = |v: [f64; 3]| quat::norm3(sub(v, near));
    let mut best = r;
    for v in [sub(r, turn), add(r, turn)] {
        if dist(v) < dist(best) {
            best = v;
        }
    }
    best
}

fn from_rotvec(v: [f64; 3]) -> Quat {
    quat::exp(scale(v, 0.5))
}

fn slerp(a: Quat, b: Quat, w: f64) -> Quat {
    quat::mul(a, qpow(quat::relative(a, b), w))
}

/// A rigid floor-plane motion of the root: turn by `theta` about Y, then place the source
/// point `src_anchor` at `out_anchor` (X and Z; the height is kept).
#[derive(Debug, Clone, Copy)]
struct Placement {
    theta: f64,
    src_anchor: [f64; 3],
    out_anchor: [f64; 3],
    identity: bool,
}

impl Placement {
    const IDENTITY: Placement =
        Placement { theta: 0.0, src_anchor: [0.0; 3], out_anchor: [0.0; 3], identity: true };

    fn turn(&self, v: [f64; 3]) -> [f64; 3] {
        if self.identity {
            v
        } else {
            quat::rotate(yaw_quat(self.theta), v)
        }
    }

    fn position(&self, p: [f64; 3]) -> [f64; 3] {
        if self.identity {
            return p;
        }
        let v = self.turn(sub(p, self.src_anchor));
        [self.out_anchor[0] + v[0], p[1], self.out_anchor[2] + v[2]]
    }

    fn apply(&self, mut pose: Pose) -> Pose {
        if self.identity {
            return pose;
        }
        if let Some(root) = pose.rot.first_mut() {
            *root = quat::mul(yaw_quat(self.theta), *root);
        }
        pose.pos = self.position(pose.pos);
        pose
    }
}

/// Read access to the source frames, clip aware.
struct Source<'a> {
    m: &'a Motion,
    joints: usize,
}

impl Source<'_> {
    fn clip_start(&self, f: usize) -> usize {
        reseq_artifacts::clips::bounds(&self.m.clip_starts, self.m.frames, f).0
    }

    /// One past the last frame of `f`'s clip.
    fn clip_end(&self, f: usize) -> usize {
        reseq_artifacts::clips::bounds(&self.m.clip_starts, self.m.frames, f).1
    }

    fn is_playback(&self, a: usize, b: usize) -> bool {
        b == a + 1 && b < self.clip_end(a)
    }

    fn pose(&self, f: usize) -> Pose {
        let j = self.joints;
        Pose { rot: self.m.rotations[f * j..(f + 1) * j].to_vec(), pos: self.m.root_positions[f] }
    }

    /// The pose `k` frames after `f` in its clip, extrapolated at constant velocity (from the
    /// clip's last two frames) past the clip's end.
    fn ahead(&self, f: usize, k: usize) -> Pose {
        let end = self.clip_end(f);
        if f + k < end {
            return self.pose(f + k);
        }
        let last = end - 1;
        let steps = (f + k - last) as f64;
        self.extrapolate(last, last.checked_sub(1).filter(|&p| p >= self.clip_start(f)), steps)
    }

    /// The pose one frame before `f` in its clip, extrapolated backwards at a clip's start.
    fn behind(&self, f: usize) -> Pose {
        if f > self.clip_start(f) {
            return self.pose(f - 1);
        }
        let next = Some(f + 1).filter(|&n| n < self.clip_end(f));
        self.extrapolate(f, next, 1.0)
    }

    /// `steps` frames on from `at`, continuing the motion from `from` to `at` (held when there
    /// is no `from`: a one-frame clip).
    fn extrapolate(&self, at: usize, from: Option<usize>, steps: f64) -> Pose {
        let here = self.pose(at);
        let Some(from) = from else { return here };
        let before = self.pose(from);
        let rot = here
            .rot
            .iter()
            .zip(&before.rot)
            .map(|(&q, &p)| quat::mul(q, qpow(quat::relative(p, q), steps)))
            .collect();
        Pose { rot, pos: add(here.pos, scale(sub(here.pos, before.pos), steps)) }
    }

    /// Root displacement of frame `f` in the floor plane: forward difference, backward at a
    /// clip's last frame, zero in a one-frame clip.
    fn displacement(&self, f: usize) -> [f64; 3] {
        let r = &self.m.root_positions;
        let d = if f + 1 < self.clip_end(f) {
            sub(r[f + 1], r[f])
        } else if f > self.clip_start(f) {
            sub(r[f], r[f - 1])
        } else {
            [0.0; 3]
        };
        [d[0], 0.0, d[2]]
    }

    fn yaw(&self, f: usize) -> f64 {
        quat::yaw(self.m.rotation(f, 0))
    }

    /// The yaw change of frame `f`, differenced like [`Source::displacement`].
    fn yaw_delta(&self, f: usize) -> f64 {
        if f + 1 < self.clip_end(f) {
            wrap(self.yaw(f + 1) - self.yaw(f))
        } else if f > self.clip_start(f) {
            wrap(self.yaw(f) - self.yaw(f - 1))
        } else {
            0.0
        }
    }
}

/// A blend in progress.
enum Active {
    /// Offsets (rotation vectors per joint, then the root position) and their velocities per
    /// frame, decaying from output frame `start`.
    Inertial { start: usize, x0: Vec<[f64; 3]>, v0: Vec<[f64; 3]> },
    /// A cross-fade from the run before the jump (last source frame `from`, placed by
    /// `placement`, carrying `carry`) to the output, from output frame `start`.
    Fade { start: usize, from: usize, placement: Placement, carry: Option<Carry> },
}

/// The offset of a shown pose from the raw pose under it: per joint `shown * raw^-1`, and the
/// root position difference.
#[derive(Clone)]
struct Carry {
    rot: Vec<Quat>,
    pos: [f64; 3],
}

impl Carry {
    fn between(shown: &Pose, raw: &Pose) -> Carry {
        let rot = shown.rot.iter().zip(&raw.rot).map(|(&s, &r)| quat::mul(s, quat::conj(r)));
        Carry { rot: rot.collect(), pos: sub(shown.pos, raw.pos) }
    }

    fn apply(&self, mut p: Pose) -> Pose {
        for (q, &c) in p.rot.iter_mut().zip(&self.rot) {
            *q = quat::mul(c, *q);
        }
        p.pos = add(p.pos, self.pos);
        p
    }
}

/// Quintic decay of an offset with value `x0` and velocity `v0` (per frame) over `window`
/// frames: `x0 H0(u) + v0 window H1(u)`, `u = t / window`, with `H0 = 1 - 10u^3 + 15u^4 -
/// 6u^5` and `H1 = u - 6u^3 + 8u^4 - 3u^5` (value and velocity matched at 0, acceleration 0
/// at 0; value, velocity and acceleration 0 at 1).
fn decay(x0: f64, v0: f64, t: f64, window: f64) -> f64 {
    let u = t / window;
    let (u3, u4, u5) = (u * u * u, u * u * u * u, u * u * u * u * u);
    x0 * (1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5)
        + v0 * window * (u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5)
}

/// An upper bound of the bytes [`postprocess`] allocates for a path of `path_frames` frames
/// through `source`, for the CLI's `--max-memory` check before the stage starts (a forged
/// path can name 10^7 frames in 10 MB). Per output frame: the output's channel row and
/// rotations, the computed pose (a rotation per joint) and the foot locker's copy of it,
/// a working row, and the per-frame flags, placements and contacts (256 bytes).
pub fn peak_bytes(source: &Motion, path_frames: usize) -> u128 {
    let c = source.skeleton.channel_count() as u128;
    let m = source.joint_count() as u128;
    path_frames as u128 * (2 * c * 8 + 3 * m * 32 + 256)
}

/// The post-processed output clip of `path` through `source` (see the crate docs).
pub fn postprocess(
    source: &Motion,
    path: &Path,
    settings: &PostSettings,
) -> Result<Motion, PostError> {
    settings.check()?;
    source.validate().map_err(PostError::BadMotion)?;
    if path.frames.is_empty() {
        return Err(PostError::EmptyPath);
    }
    if path.total_frames != source.frames {
        return Err(PostError::PathMismatch { path: path.total_frames, motion: source.frames });
    }
    if let Some(&frame) = path.frames.iter().find(|&&f| f >= source.frames) {
        return Err(PostError::FrameOutOfRange { frame, frames: source.frames });
    }
    let frames = &path.frames;
    let n = frames.len();
    // Every edit below takes Y as up: a Z-up clip is edited in its Y-up view, and `build`
    // turns the computed poses back into the file's axes (copied rows are the file's own).
    let file = source;
    let view = file.y_up();
    let source: &Motion = &view;
    let src = Source { m: source, joints: source.joint_count() };

    // Placement of each output frame's run (identity throughout without re-integration).
    let jump: Vec<bool> =
        (0..n).map(|t| t > 0 && !src.is_playback(frames[t - 1], frames[t])).collect();
    let mut placement = vec![Placement::IDENTITY; n];
    for t in 1..n {
        placement[t] = if !jump[t] || settings.root == RootMode::Source {
            placement[t - 1]
        } else {
            let prev = placement[t - 1];
            let (fp, f0) = (frames[t - 1], frames[t]);
            let out_prev = prev.position(source.root_positions[fp]);
            let out_anchor = add(out_prev, prev.turn(src.displacement(fp)));
            let theta = wrap(prev.theta + src.yaw(fp) + src.yaw_delta(fp) - src.yaw(f0));
            Placement { theta, src_anchor: source.root_positions[f0], out_anchor, identity: false }
        };
    }
    let raw = |t: usize| placement[t].apply(src.pose(frames[t]));

    // Blending, frame by frame; `shown[t]` is None for a frame copied from the source.
    let window_frames = settings.blend_window / source.frame_time;
    let blending = settings.blend != Blend::None && window_frames > 0.0;
    let mut shown: Vec<Option<Pose>> = Vec::with_capacity(n);
    let mut last_pose: Option<Pose> = None; // the output pose of frame t - 1
    let mut active: Option<Active> = None;
    for t in 0..n {
        let target = raw(t);
        if blending && jump[t] {
            let prev_raw = raw(t - 1);
            let prev_shown = last_pose.clone().unwrap_or_else(|| prev_raw.clone());
            let carry = shown[t - 1].is_some().then(|| Carry::between(&prev_shown, &prev_raw));
            let cont = |k: usize| {
                let p = placement[t - 1].apply(src.ahead(frames[t - 1], k));
                match &carry {
                    Some(c) => c.apply(p),
                    None => p,
                }
            };
            active = Some(match settings.blend {
                Blend::Crossfade => Active::Fade {
                    start: t,
                    from: frames[t - 1],
                    placement: placement[t - 1],
                    carry,
                },
                _ => {
                    let heading_to = cont(1);
                    let before_target = placement[t].apply(src.behind(frames[t]));
                    // Per joint the offset `a * b^-1` as a rotation vector, then the root
                    // position's. At the jump the offset takes the shortest arc; the offset a
                    // frame earlier only serves to difference the velocity, so it is taken on
                    // the branch nearest the jump's. (Folding both separately puts two offsets
                    // near a half turn on opposite sides, a velocity of nearly a full turn a
                    // frame: the joint then spins through the window.)
                    let between = |a: Quat, b: Quat| quat::mul(a, quat::conj(b));
                    let mut x0: Vec<[f64; 3]> = (heading_to.rot.iter().zip(&target.rot))
                        .map(|(&a, &b)| rotvec(between(a, b)))
                        .collect();
                    let mut x_prev: Vec<[f64; 3]> =
                        (prev_shown.rot.iter().zip(&before_target.rot).zip(&x0))
                            .map(|((&a, &b), &near)| rotvec_near(between(a, b), near))
                            .collect();
                    x0.push(sub(heading_to.pos, target.pos));
                    x_prev.push(sub(prev_shown.pos, before_target.pos));
                    let v0 = x0.iter().zip(&x_prev).map(|(&a, &b)| sub(a, b)).collect();
                    Active::Inertial { start: t, x0, v0 }
                }
            });
        }
        let elapsed = |start: usize| (t - start) as f64;
        let mut expired = false;
        let out = match &active {
            Some(Active::Inertial { start, x0, v0 }) if elapsed(*start) < window_frames => {
                let e = elapsed(*start);
                let o = |k: usize| -> [f64; 3] {
                    [0, 1, 2].map(|c| decay(x0[k][c], v0[k][c], e, window_frames))
                };
                let joints = target.rot.len();
                let rot =
                    (0..joints).map(|j| quat::mul(from_rotvec(o(j)), target.rot[j])).collect();
                Some(Pose { rot, pos: add(target.pos, o(joints)) })
            }
            Some(Active::Fade { start, from, placement: pl, carry })
                if elapsed(*start) < window_frames =>
            {
                let e = elapsed(*start);
                let u = e / window_frames;
                let w = u * u * (3.0 - 2.0 * u);
                let mut old = pl.apply(src.ahead(*from, 1 + (t - start)));
                if let Some(c) = carry {
                    old = c.apply(old);
                }
                let rot = old.rot.iter().zip(&target.rot).map(|(&a, &b)| slerp(a, b, w)).collect();
                let pos = add(old.pos, scale(sub(target.pos, old.pos), w));
                Some(Pose { rot, pos })
            }
            _ => {
                expired = true;
                (!placement[t].identity).then_some(target.clone())
            }
        };
        if expired {
            active = None;
        }
        last_pose = Some(out.clone().unwrap_or(target));
        shown.push(out);
    }

    if settings.root == RootMode::Reintegrate && settings.heading == Heading::MatchSource {
        straighten(source, frames, &mut shown, raw);
    }
    // A path without a jump is its source's own playback: no transition made a foot slide,
    // so holding feet would only edit the capture (on 16_15 from 46 to 373 it raised the
    // discontinuity mean from 1.17 to 1.29) and the output would no longer be the section.
    if settings.foot_lock && !settings.is_off() && jump.iter().any(|&j| j) {
        footlock::lock(source, frames, &mut shown, raw);
    }
    build(file, frames, &shown)
}

/// The mean heading (circular mean of the root's yaw) of frames `range` of `yaw`.
fn mean_heading(yaw: impl Iterator<Item = f64>) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for a in yaw {
        c += a.cos();
        s += a.sin();
    }
    s.atan2(c)
}

/// The signed net turn of a sequence of root yaws: mean heading of the last `w` frames minus
/// that of the first `w`.
fn net_turn(yaw: &[f64], w: usize) -> f64 {
    let w = w.clamp(1, yaw.len().max(1));
    let first = mean_heading(yaw[..w].iter().copied());
    let last = mean_heading(yaw[yaw.len() - w..].iter().copied());
    wrap(last - first)
}

/// Heading correction (METHOD section 8, alignment): the output's net turn (mean heading of
/// its last `HEADING_WINDOW` seconds minus its first) is brought to the source's (the mean of
/// its clips' net turns; for an output no longer than its source, the turn of the frames it
/// plays) by a constant extra yaw rate, at most `MAX_HEADING_RATE`. Frame `t`
/// turns by `rate * t` about the vertical, and its floor-plane root step is turned with it
/// (`p'_t = p'_(t-1) + Yaw(rate t) (p_t - p_(t-1))`), so that the path bends without any
/// step getting longer: the feet move as they did, the walk goes straight.
fn straighten(
    source: &Motion,
    frames: &[usize],
    shown: &mut [Option<Pose>],
    raw: impl Fn(usize) -> Pose,
) {
    let n = frames.len();
    let w = ((HEADING_WINDOW / source.frame_time).round() as usize).max(1);
    if n < 2 * w + 1 {
        return;
    }
    let poses: Vec<Pose> = (0..n).map(|t| shown[t].clone().unwrap_or_else(|| raw(t))).collect();
    let out_yaw: Vec<f64> = poses.iter().map(|p| quat::yaw(p.rot[0])).collect();
    let src = Source { m: source, joints: source.joint_count() };
    let mut turns = Vec::new();
    let mut start = 0;
    while start < source.frames {
        let end = src.clip_end(start);
        let yaw: Vec<f64> = (start..end).map(|f| src.yaw(f)).collect();
        if yaw.len() > 2 * w {
            turns.push(net_turn(&yaw, w));
        }
        start = end;
    }
    let target = if n <= source.frames {
        // An output no longer than its source plays a section of it: its target is the turn
        // of the played material (the source's yaw change over each copied step, none over a
        // jump), so a verbatim copy of a turning stretch is left as it is.
        let mut track = vec![src.yaw(frames[0])];
        for t in 1..n {
            let (a, b) = (frames[t - 1], frames[t]);
            let turn = if src.is_playback(a, b) { wrap(src.yaw(b) - src.yaw(a)) } else { 0.0 };
            track.push(track[t - 1] + turn);
        }
        net_turn(&track, w)
    } else if turns.is_empty() {
        0.0
    } else {
        turns.iter().sum::<f64>() / turns.len() as f64
    };
    let per_frame_limit = MAX_HEADING_RATE * source.frame_time;
    let rate = (wrap(target - net_turn(&out_yaw, w)) / (n - w) as f64)
        .clamp(-per_frame_limit, per_frame_limit);
    if rate == 0.0 {
        return;
    }
    let mut pos = poses[0].pos;
    // Frame 0 has no turn: it keeps its row (copied, when it was).
    for t in 1..n {
        let turn = yaw_quat(rate * t as f64);
        let step = quat::rotate(turn, sub(poses[t].pos, poses[t - 1].pos));
        pos = [pos[0] + step[0], poses[t].pos[1], pos[2] + step[2]];
        let mut rot = poses[t].rot.clone();
        rot[0] = quat::mul(turn, rot[0]);
        shown[t] = Some(Pose { rot, pos });
    }
}

/// The output Motion: copied rows where `shown` is None, computed rows elsewhere. `source`
/// is the motion in its file's axes, `shown` in Y-up axes.
fn build(source: &Motion, frames: &[usize], shown: &[Option<Pose>]) -> Result<Motion, PostError> {
    let skeleton = &source.skeleton;
    let c = skeleton.channel_count();
    let m = source.joint_count();
    let offsets = skeleton.channel_offsets();
    let n = frames.len();
    let mut channels: Vec<f64> = Vec::with_capacity(n * c);
    let mut rotations: Vec<Quat> = Vec::with_capacity(n * m);
    let mut root_positions = Vec::with_capacity(n);
    // A row is a copy only when nothing here touched it and it was a copy in the source.
    let computed_rows: Vec<bool> = frames
        .iter()
        .zip(shown)
        .map(|(&f, pose)| pose.is_some() || source.value_text.is_computed(f))
        .collect();
    let up = source.up;
    for (t, (&f, pose)) in frames.iter().zip(shown).enumerate() {
        let mut row = source.channel_row(f).to_vec();
        // The pose was computed in Y-up axes; the row is written in the file's.
        let pose = pose.as_ref().map(|p| Pose {
            rot: p.rot.iter().map(|&q| up.rotation_from_y_up(q)).collect(),
            pos: up.from_y_up(p.pos),
        });
        if let Some(pose) = &pose {
            for (j, joint) in skeleton.joints.iter().enumerate() {
                let at = offsets[j];
                let chans = &joint.channels;
                if j == 0 {
                    for (k, ch) in chans.iter().enumerate() {
                        if !ch.is_rotation() {
                            row[at + k] = pose.pos[ch.axis()];
                        }
                    }
                }
                if !chans.iter().any(|ch| ch.is_rotation()) {
                    continue;
                }
                // The joint's own rotation channels, one to three (a hinge keeps its one).
                let slots: Vec<usize> =
                    (0..chans.len()).filter(|&k| chans[k].is_rotation()).collect();
                let order: Vec<_> = slots.iter().map(|&k| chans[k]).collect();
                let previous: Option<Vec<f64>> = (t > 0).then(|| {
                    let prev = &channels[(t - 1) * c..t * c];
                    slots.iter().map(|&k| prev[at + k]).collect()
                });
                let Some(e) = joint_angles(pose.rot[j], &order, previous.as_deref()) else {
                    return Err(PostError::RotationOrder { joint: joint.name.clone() });
                };
                for (i, &k) in slots.iter().enumerate() {
                    row[at + k] = e[i];
                }
            }
            if row.iter().any(|v| !v.is_finite()) {
                return Err(PostError::NotFinite { frame: t });
            }
        }
        // Rotations as the parser would compute them from the row, sign continuous.
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let at = offsets[j];
            let mut q = if pose.is_some() {
                joint_rotation(&joint.channels, &row[at..at + joint.channels.len()])
            } else {
                source.rotation(f, j)
            };
            if t > 0 && quat::dot(rotations[(t - 1) * m + j], q) < 0.0 {
                q = quat::neg(q);
            }
            rotations.push(q);
        }
        let root_pos = if pose.is_some() {
            let mut p = [0.0; 3];
            for (ch, &v) in skeleton.joints[0].channels.iter().zip(&row) {
                if !ch.is_rotation() {
                    p[ch.axis()] = v;
                }
            }
            p
        } else {
            source.root_positions[f]
        };
        root_positions.push(root_pos);
        channels.extend_from_slice(&row);
    }
    Ok(Motion {
        sources: source.sources.clone(),
        skeleton: skeleton.clone(),
        frame_time: source.frame_time,
        frames: n,
        channels,
        value_text: reseq_artifacts::ValueText {
            exponents: source.value_text.exponents,
            computed_rows,
        },
        rotations,
        root_positions,
        height: source.height,
        clip_starts: vec![0],
        source_frames: frames.to_vec(),
        lead_in_dropped: vec![0],
        every: 1,
        up: source.up,
        up_given: source.up_given,
    })
}

pub mod footlock;

#[cfg(test)]
mod tests;
