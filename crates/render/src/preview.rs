//! Stick-figure previews: an animated GIF and a contact sheet PNG.
//!
//! The camera is fixed for the whole preview: it frames the bounding box of every world
//! position over every frame of every panel, so the figure's travel is visible and panels
//! side by side share one scale. The view is orthographic, from the front-right (the world
//! turned 30 degrees about Y) and slightly above (15 degrees), Y up.

use crate::{text, RenderError};
use reseq_artifacts::kinematics::{self, Pose};
use reseq_artifacts::Motion;
use std::borrow::Cow;
use std::fmt::Write as _;
use std::sync::OnceLock;
use tiny_skia::{Color, LineCap, Paint, PathBuilder, Pixmap, PixmapPaint, Stroke, Transform};

/// One panel of a preview: a motion played through `frames`.
#[derive(Debug, Clone)]
pub struct Sequence<'a> {
    /// Shown at the top of the panel.
    pub title: String,
    pub motion: &'a Motion,
    /// Motion frame numbers in playback order (the poses drawn).
    pub frames: Vec<usize>,
    /// Per entry of `frames`: the source frame it stands for, named in the labels ("src N",
    /// "jump a → b"). Differs from `frames` when `motion` is not the source (a
    /// post-processed output); `None` when it is not known, and then no label names one.
    pub source_frames: Option<Vec<usize>>,
    /// Per entry of `frames`: true when the step into it is a jump (drawn highlighted).
    pub jumps: Vec<bool>,
}

impl<'a> Sequence<'a> {
    /// Every frame of `motion` in order, no jumps.
    pub fn clip(title: impl Into<String>, motion: &'a Motion) -> Sequence<'a> {
        Sequence {
            title: title.into(),
            motion,
            frames: (0..motion.frames).collect(),
            source_frames: Some((0..motion.frames).collect()),
            jumps: vec![false; motion.frames],
        }
    }

    /// `motion` played along a re-sequenced path; a step that is not `f -> f + 1` is a jump.
    pub fn path(title: impl Into<String>, motion: &'a Motion, frames: &[usize]) -> Sequence<'a> {
        Sequence {
            title: title.into(),
            motion,
            frames: frames.to_vec(),
            source_frames: Some(frames.to_vec()),
            jumps: jumps_of(frames),
        }
    }

    /// The source frame shown at entry `i` of `frames`, when known.
    fn source_frame(&self, i: usize) -> Option<usize> {
        self.source_frames.as_ref().and_then(|s| s.get(i)).copied()
    }

    /// The counter of entry `i`: "frame i/len · src N" (`total` false: "frame i · src N");
    /// without the "src" part when the source frame is not known.
    pub(crate) fn counter(&self, i: usize, total: bool) -> String {
        let mut c =
            if total { format!("frame {i}/{}", self.frames.len()) } else { format!("frame {i}") };
        if let Some(src) = self.source_frame(i) {
            let _ = write!(c, " \u{b7} src {src}");
        }
        c
    }

    /// The label of the jump into entry `i`: "jump a → b" in source frames, or just "jump"
    /// when they are not known.
    pub(crate) fn jump_label(&self, i: usize) -> String {
        match (i.checked_sub(1).and_then(|p| self.source_frame(p)), self.source_frame(i)) {
            (Some(a), Some(b)) => format!("jump {a} \u{2192} {b}"),
            _ => "jump".into(),
        }
    }

    fn check(&self) -> Result<(), RenderError> {
        if self.frames.is_empty() {
            return Err(RenderError::Empty(format!("panel `{}` has no frames", self.title)));
        }
        if self.motion.joint_count() == 0 {
            return Err(RenderError::Empty(format!("panel `{}` has no joints", self.title)));
        }
        if self.jumps.len() != self.frames.len() {
            return Err(RenderError::Inconsistent(format!(
                "panel `{}` has {} jump flags for {} frames",
                self.title,
                self.jumps.len(),
                self.frames.len()
            )));
        }
        if let Some(n) =
            self.source_frames.as_ref().map(Vec::len).filter(|&n| n != self.frames.len())
        {
            return Err(RenderError::Inconsistent(format!(
                "panel `{}` has {n} source frame labels for {} frames",
                self.title,
                self.frames.len()
            )));
        }
        if let Some(f) = self.frames.iter().find(|&&f| f >= self.motion.frames) {
            return Err(RenderError::Inconsistent(format!(
                "panel `{}` shows frame {f} of a motion with {} frames",
                self.title, self.motion.frames
            )));
        }
        Ok(())
    }
}

/// Per step of `frames`, whether it is a jump (the first frame never is).
pub(crate) fn jumps_of(frames: &[usize]) -> Vec<bool> {
    let mut out = vec![false; frames.len()];
    for (i, w) in frames.windows(2).enumerate() {
        if let Some(slot) = out.get_mut(i + 1) {
            *slot = w[1] != w[0].wrapping_add(1);
        }
    }
    out
}

/// Size and pacing of the animated preview.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreviewOptions {
    /// Size of one panel in pixels (panels are placed side by side).
    pub panel_width: u32,
    pub panel_height: u32,
    /// Frames are skipped to play at no more than this rate (GIF delays are 1/100 s).
    pub max_fps: f64,
    /// At most this many GIF frames: longer motions are sampled more sparsely.
    pub max_frames: usize,
}

impl Default for PreviewOptions {
    fn default() -> Self {
        PreviewOptions { panel_width: 480, panel_height: 360, max_fps: 25.0, max_frames: 300 }
    }
}

/// Layout of the contact sheet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SheetOptions {
    pub cell_width: u32,
    pub cell_height: u32,
    /// Evenly spaced frames per panel (the first and the last included).
    pub count: usize,
    pub columns: usize,
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions { cell_width: 240, cell_height: 240, count: 12, columns: 4 }
    }
}

fn check_size(what: &str, w: u32, h: u32) -> Result<(), RenderError> {
    if !(64..=2048).contains(&w) || !(64..=2048).contains(&h) {
        return Err(RenderError::Setting(format!(
            "{what} {w}x{h} is outside 64..=2048 pixels per side"
        )));
    }
    Ok(())
}

const YAW_DEG: f64 = 30.0;
const PITCH_DEG: f64 = 15.0;
const HEADER: f64 = 44.0;
const MARGIN: f64 = 8.0;

/// World point -> view plane (u right, v up), orthographic.
fn view(p: [f64; 3]) -> (f64, f64) {
    let (sy, cy) = YAW_DEG.to_radians().sin_cos();
    let (sp, cp) = PITCH_DEG.to_radians().sin_cos();
    let x = cy * p[0] + sy * p[2];
    let z = -sy * p[0] + cy * p[2];
    (x, p[1] * cp - z * sp)
}

/// The fixed camera and the floor grid of one panel size.
struct Scene {
    scale: f64,
    ox: f64,
    oy: f64,
    /// A panel before any pose is drawn: white, with the floor grid. The same for every
    /// picture, so drawn once and copied (a copy is the same pixels as drawing it again).
    background: Pixmap,
    /// Bone width in pixels.
    bone: f32,
}

impl Scene {
    fn px(&self, p: [f64; 3]) -> (f32, f32) {
        let (u, v) = view(p);
        ((self.ox + u * self.scale) as f32, (self.oy - v * self.scale) as f32)
    }
}

/// World bounds over all frames of all panels: min and max per axis.
fn bounds(panels: &[Sequence]) -> Result<([f64; 3], [f64; 3]), RenderError> {
    use rayon::prelude::*;
    let empty = || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let widen = |(mut lo, mut hi): ([f64; 3], [f64; 3]), p: [f64; 3]| {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
        (lo, hi)
    };
    // Every frame's pose (a whole library's, for the source panel) in parallel: minima and
    // maxima of finite numbers do not depend on the order they are taken in.
    let (lo, hi) = panels
        .par_iter()
        .flat_map(|s| s.frames.par_iter().map(move |&f| (s.motion, f)))
        .map(|(motion, f)| {
            points(&kinematics::motion_pose(motion, f))
                .filter(|p| p.iter().all(|v| v.is_finite()))
                .fold(empty(), widen)
        })
        .reduce(empty, |a, (lo, hi)| widen(widen(a, lo), hi));
    if lo.iter().chain(&hi).any(|v| !v.is_finite()) {
        return Err(RenderError::Empty("no finite joint positions to frame".into()));
    }
    Ok((lo, hi))
}

fn points(pose: &Pose) -> impl Iterator<Item = [f64; 3]> + '_ {
    pose.joints.iter().copied().chain(pose.end_sites.iter().flatten().copied())
}

/// 1, 2 or 5 times a power of ten, near `x`.
fn nice(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn scene(lo: [f64; 3], hi: [f64; 3], w: u32, h: u32) -> Result<Scene, RenderError> {
    let floor = lo[1];
    let height = (hi[1] - lo[1]).max(1e-9);
    let pad = 0.15 * height;
    let step = nice((hi[0] - lo[0]).max(hi[2] - lo[2]).max(height) / 8.0);
    let gx0 = ((lo[0] - pad) / step).floor() * step;
    let gx1 = ((hi[0] + pad) / step).ceil() * step;
    let gz0 = ((lo[2] - pad) / step).floor() * step;
    let gz1 = ((hi[2] + pad) / step).ceil() * step;
    let mut grid = Vec::new();
    let lines = |a: f64, b: f64| (((b - a) / step).round() as usize).min(200);
    for i in 0..=lines(gx0, gx1) {
        let x = gx0 + i as f64 * step;
        grid.push(([x, floor, gz0], [x, floor, gz1]));
    }
    for i in 0..=lines(gz0, gz1) {
        let z = gz0 + i as f64 * step;
        grid.push(([gx0, floor, z], [gx1, floor, z]));
    }
    // Everything that must be in view: the grid corners and the top of the bounding box.
    let mut corners =
        vec![[gx0, floor, gz0], [gx0, floor, gz1], [gx1, floor, gz0], [gx1, floor, gz1]];
    for x in [lo[0], hi[0]] {
        for z in [lo[2], hi[2]] {
            corners.push([x, hi[1], z]);
        }
    }
    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for c in corners {
        let (u, v) = view(c);
        u0 = u0.min(u);
        u1 = u1.max(u);
        v0 = v0.min(v);
        v1 = v1.max(v);
    }
    let aw = f64::from(w) - 2.0 * MARGIN;
    let ah = f64::from(h) - HEADER - MARGIN;
    let scale = (aw / (u1 - u0).max(1e-9)).min(ah / (v1 - v0).max(1e-9));
    let ox = MARGIN + (aw - (u1 - u0) * scale) / 2.0 - u0 * scale;
    let oy = HEADER + (ah - (v1 - v0) * scale) / 2.0 + v1 * scale;
    let bone = (height * scale * 0.015).clamp(1.5, 4.0) as f32;
    let mut background = Pixmap::new(w, h)
        .ok_or_else(|| RenderError::Setting(format!("cannot make a {w}x{h} picture")))?;
    background.fill(Color::from_rgba8(WHITE[0], WHITE[1], WHITE[2], 255));
    let mut scene = Scene { scale, ox, oy, background, bone };
    for (a, b) in grid {
        let (a, b) = (scene.px(a), scene.px(b));
        line(&mut scene.background, a, b, GRID, 1.0);
    }
    Ok(scene)
}

const WHITE: [u8; 3] = [255, 255, 255];
const GRID: [u8; 3] = [204, 204, 204];
const INK: [u8; 3] = [51, 51, 51];
const SOFT_INK: [u8; 3] = [102, 102, 102];
const LEFT: [u8; 3] = [0, 102, 204];
const RIGHT: [u8; 3] = [0, 153, 102];
const JUMP: [u8; 3] = [255, 102, 0];

fn paint(rgb: [u8; 3]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
    p.anti_alias = true;
    p
}

fn line(pm: &mut Pixmap, a: (f32, f32), b: (f32, f32), rgb: [u8; 3], width: f32) {
    let mut pb = PathBuilder::new();
    pb.move_to(a.0, a.1);
    pb.line_to(b.0, b.1);
    if let Some(path) = pb.finish() {
        let stroke = Stroke { width, line_cap: LineCap::Round, ..Stroke::default() };
        pm.stroke_path(&path, &paint(rgb), &stroke, Transform::identity(), None);
    }
}

fn disc(pm: &mut Pixmap, c: (f32, f32), r: f32, rgb: [u8; 3]) {
    if let Some(path) = PathBuilder::from_circle(c.0, c.1, r.max(0.5)) {
        pm.fill_path(&path, &paint(rgb), tiny_skia::FillRule::Winding, Transform::identity(), None);
    }
}

/// Which side of the body a joint is on, from its name (BVH `LeftArm`/`lShldr`, ASF
/// `lhumerus`); names like `lowerback` are centre joints.
fn side(name: &str) -> [u8; 3] {
    let n = name.to_ascii_lowercase();
    if n.starts_with("left") || (n.starts_with('l') && !n.starts_with("low")) {
        LEFT
    } else if n.starts_with("right") || (n.starts_with('r') && !n.starts_with("root")) {
        RIGHT
    } else {
        INK
    }
}

/// What a panel shows in one picture.
struct Shot<'s> {
    title: &'s str,
    counter: String,
    jump: Option<String>,
}

fn draw_panel(motion: &Motion, frame: usize, scene: &Scene, shot: &Shot) -> Pixmap {
    let mut pm = scene.background.clone();
    let (w, h) = (pm.width(), pm.height());
    let pose = kinematics::motion_pose(motion, frame);
    let joints = &motion.skeleton.joints;
    let highlight = shot.jump.is_some();
    for (j, joint) in joints.iter().enumerate() {
        let Some(&here) = pose.joints.get(j) else { continue };
        let colour = if highlight { JUMP } else { side(&joint.name) };
        let width = if highlight { scene.bone * 1.4 } else { scene.bone };
        if let Some(&there) = joint.parent.and_then(|p| pose.joints.get(p)) {
            line(&mut pm, scene.px(there), scene.px(here), colour, width);
        }
        if let Some(Some(end)) = pose.end_sites.get(j) {
            line(&mut pm, scene.px(here), scene.px(*end), colour, width);
            if joint.name.to_ascii_lowercase().contains("head") {
                disc(&mut pm, scene.px(*end), width * 2.2, colour);
            }
        }
    }
    text::draw(&mut pm, shot.title, 8.0, 4.0, 17.0, INK);
    let cw = text::width(&shot.counter, 13.0);
    text::draw(&mut pm, &shot.counter, f64::from(w) as f32 - cw - 8.0, 7.0, 13.0, SOFT_INK);
    if let Some(j) = &shot.jump {
        text::draw(&mut pm, j, 8.0, 24.0, 15.0, JUMP);
    }
    // A thin frame around the panel separates panels side by side.
    let (fw, fh) = (w as f32 - 0.5, h as f32 - 0.5);
    for (a, b) in [
        ((0.5, 0.5), (fw, 0.5)),
        ((fw, 0.5), (fw, fh)),
        ((fw, fh), (0.5, fh)),
        ((0.5, fh), (0.5, 0.5)),
    ] {
        line(&mut pm, a, b, GRID, 1.0);
    }
    pm
}

/// How many rendered frames a jump stays highlighted.
const HOLD: usize = 6;

/// GIF frames drawn and coded in parallel at a time (a batch of 640x240 pictures is 5 MB,
/// its panels at most 20 MB).
const PREVIEW_BATCH: usize = 32;

/// The animated GIF of `panels` side by side, looping forever.
///
/// Panels play on one clock (each at its own frame time); a shorter one holds its last pose.
pub fn preview_gif(panels: &[Sequence], opts: &PreviewOptions) -> Result<Vec<u8>, RenderError> {
    preview_gif_in_batches(panels, opts, PREVIEW_BATCH)
}

/// [`preview_gif`], drawing and coding `batch` frames at a time.
fn preview_gif_in_batches(
    panels: &[Sequence],
    opts: &PreviewOptions,
    batch: usize,
) -> Result<Vec<u8>, RenderError> {
    check_size("panel size", opts.panel_width, opts.panel_height)?;
    if !(opts.max_fps.is_finite() && opts.max_fps > 0.0 && opts.max_fps <= 50.0) {
        return Err(RenderError::Setting(format!(
            "max fps {} is outside (0, 50] (GIF delays are whole 1/100 s)",
            opts.max_fps
        )));
    }
    if opts.max_frames == 0 {
        return Err(RenderError::Setting("max frames must be at least 1".into()));
    }
    if panels.is_empty() {
        return Err(RenderError::Empty("no panels to render".into()));
    }
    for s in panels {
        s.check()?;
        if !(s.motion.frame_time.is_finite() && s.motion.frame_time > 0.0) {
            return Err(RenderError::Inconsistent(format!(
                "panel `{}` has frame time {}",
                s.title, s.motion.frame_time
            )));
        }
    }
    let (pw, ph) = (opts.panel_width, opts.panel_height);
    let total_w = pw.saturating_mul(panels.len() as u32);
    let (gw, gh) = match (u16::try_from(total_w), u16::try_from(ph)) {
        (Ok(w), Ok(h)) => (w, h),
        _ => return Err(RenderError::Setting(format!("a {total_w}x{ph} GIF is too large"))),
    };
    let (lo, hi) = bounds(panels)?;
    let scene = scene(lo, hi, pw, ph)?;

    // One clock: the longest panel's duration, sampled every `dt` seconds (the frame time
    // or 1 / max_fps, longer when the frame cap needs it).
    let duration =
        panels.iter().map(|s| s.frames.len() as f64 * s.motion.frame_time).fold(0.0, f64::max);
    let finest = panels.iter().map(|s| s.motion.frame_time).fold(f64::INFINITY, f64::min);
    let mut dt = finest.max(1.0 / opts.max_fps);
    if duration / dt > opts.max_frames as f64 {
        dt = duration / opts.max_frames as f64;
    }
    // Enough frames for every panel to reach its last pose (no trailing repeats).
    let count = panels
        .iter()
        .map(|s| {
            let last = (s.frames.len() - 1) as f64 * s.motion.frame_time;
            (last / dt + 1e-9).floor() as usize + 1
        })
        .max()
        .unwrap_or(1)
        .clamp(1, opts.max_frames);

    // What every GIF frame shows (each panel's entry and labels) and its delay, in order:
    // the jump highlight carries from frame to frame, so this is one cheap pass.
    let mut last = vec![None::<usize>; panels.len()];
    let mut hold = vec![(0usize, String::new()); panels.len()];
    let mut plan: Vec<(Vec<(usize, Shot)>, u16)> = Vec::with_capacity(count);
    for r in 0..count {
        let t = r as f64 * dt;
        let mut shots = Vec::with_capacity(panels.len());
        for (p, s) in panels.iter().enumerate() {
            let len = s.frames.len();
            let i = ((t / s.motion.frame_time + 1e-9).floor() as usize).min(len - 1);
            // Jumps that landed since the last drawn frame (skipped frames included).
            let from = last[p].map_or(0, |l| l + 1);
            if let Some(j) = (from..=i).rev().find(|&k| s.jumps.get(k) == Some(&true)) {
                hold[p] = (HOLD, s.jump_label(j));
            }
            last[p] = Some(i);
            let jump = if hold[p].0 > 0 {
                hold[p].0 -= 1;
                Some(hold[p].1.clone())
            } else {
                None
            };
            shots.push((i, Shot { title: &s.title, counter: s.counter(i, true), jump }));
        }
        // Delays from rounded absolute times, so rounding never drifts.
        let cs = |k: usize| (k as f64 * dt * 100.0).round() as i64;
        let delay = (cs(r + 1) - cs(r)).clamp(2, i64::from(u16::MAX)) as u16;
        plan.push((shots, delay));
    }

    let palette = palette();
    let blank = || {
        Pixmap::new(total_w, ph)
            .ok_or_else(|| RenderError::Setting("cannot make the GIF picture".into()))
    };
    // The backdrop: every panel's background side by side, and its indices.
    let mut backdrop = blank()?;
    let (row, panel_row) = (4 * total_w as usize, 4 * pw as usize);
    for (to, from) in backdrop
        .data_mut()
        .chunks_exact_mut(row)
        .zip(scene.background.data().chunks_exact(panel_row))
    {
        for panel in to.chunks_exact_mut(panel_row) {
            panel.copy_from_slice(from);
        }
    }
    let backdrop_index = palette.index(&backdrop);
    // One GIF frame's palette indices: its panels (drawn) side by side.
    let picture = |drawn: &[&Pixmap]| -> Result<Vec<u8>, RenderError> {
        let mut frame = blank()?;
        // Every panel is opaque (a white background drawn over), so placing it is copying
        // its rows: the pixels source-over blending would give, without the blending.
        for (p, panel) in drawn.iter().enumerate() {
            let rows =
                frame.data_mut().chunks_exact_mut(row).zip(panel.data().chunks_exact(panel_row));
            for (to, from) in rows {
                to[p * panel_row..(p + 1) * panel_row].copy_from_slice(from);
            }
        }
        Ok(palette.index_over(&frame, backdrop.data(), &backdrop_index))
    };
    // Drawing and LZW coding are most of the time and every frame's are independent: they
    // run in parallel, `batch` frames at a time (so that only a batch of pictures is
    // held), and the frames are written in order, so the bytes are the same for any number
    // of threads (a pre-coded frame is written exactly as `write_frame` codes it).
    let mut out = Vec::new();
    {
        use rayon::prelude::*;
        let mut enc =
            gif::Encoder::new(&mut out, gw, gh, &palette.rgb).map_err(|e| encode_err("GIF", e))?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(|e| encode_err("GIF", e))?;
        let mut previous: Option<Vec<u8>> = None;
        for batch in plan.chunks(batch.max(1)) {
            // Each different panel of the batch drawn once (a pure function of its pose and
            // labels): a panel holding its last pose, or a still stretch, is the same picture
            // frame after frame.
            let mut unique: Vec<(usize, &(usize, Shot))> = Vec::new();
            let mut seen: std::collections::HashMap<(usize, usize, &str, Option<&str>), usize> =
                std::collections::HashMap::new();
            let which: Vec<Vec<usize>> = batch
                .iter()
                .map(|(shots, _)| {
                    shots
                        .iter()
                        .enumerate()
                        .map(|(p, shot)| {
                            let (i, Shot { counter, jump, .. }) = shot;
                            let key = (p, *i, counter.as_str(), jump.as_deref());
                            *seen.entry(key).or_insert_with(|| {
                                unique.push((p, shot));
                                unique.len() - 1
                            })
                        })
                        .collect()
                })
                .collect();
            let drawn: Vec<Pixmap> = unique
                .par_iter()
                .map(|&(p, (i, shot))| {
                    let s = &panels[p];
                    draw_panel(s.motion, s.frames[*i], &scene, shot)
                })
                .collect();
            let indices: Vec<Vec<u8>> = which
                .par_iter()
                .map(|w| picture(&w.iter().map(|&u| &drawn[u]).collect::<Vec<_>>()))
                .collect::<Result<_, _>>()?;
            let coded: Vec<gif::Frame<'static>> = (0..batch.len())
                .into_par_iter()
                .map(|k| {
                    let before =
                        if k == 0 { previous.as_deref() } else { Some(&indices[k - 1][..]) };
                    let mut f = delta_frame(before, &indices[k], gw, gh, batch[k].1);
                    f.make_lzw_pre_encoded();
                    f
                })
                .collect();
            for f in &coded {
                enc.write_lzw_pre_encoded_frame(f).map_err(|e| encode_err("GIF", e))?;
            }
            previous = indices.into_iter().last();
        }
    }
    Ok(out)
}

/// A PNG grid of `opts.count` evenly spaced frames of each panel; panels are stacked.
pub fn contact_sheet_png(panels: &[Sequence], opts: &SheetOptions) -> Result<Vec<u8>, RenderError> {
    check_size("cell size", opts.cell_width, opts.cell_height)?;
    if opts.count == 0 || opts.columns == 0 || opts.count > 100 || opts.columns > 20 {
        return Err(RenderError::Setting(format!(
            "a sheet of {} frames in {} columns (need 1..=100 frames, 1..=20 columns)",
            opts.count, opts.columns
        )));
    }
    if panels.is_empty() {
        return Err(RenderError::Empty("no panels to render".into()));
    }
    for s in panels {
        s.check()?;
    }
    let (lo, hi) = bounds(panels)?;
    let (cw, ch) = (opts.cell_width, opts.cell_height);
    let scene = scene(lo, hi, cw, ch)?;
    let title_h = 34u32;
    let columns = opts.columns.min(opts.count) as u32;
    let rows = opts.count.div_ceil(opts.columns) as u32;
    let block_h = title_h + rows * ch;
    let (w, h) = (columns * cw, block_h * panels.len() as u32);
    let mut sheet = Pixmap::new(w, h)
        .ok_or_else(|| RenderError::Setting(format!("cannot make a {w}x{h} sheet")))?;
    sheet.fill(Color::WHITE);
    for (p, s) in panels.iter().enumerate() {
        let top = p as u32 * block_h;
        let len = s.frames.len();
        let heading = format!("{} \u{2014} {len} frames", s.title);
        text::draw(&mut sheet, &heading, 8.0, top as f32 + 7.0, 18.0, INK);
        let shown = opts.count.min(len);
        for c in 0..shown {
            let i = if shown == 1 { 0 } else { c * (len - 1) / (shown - 1) };
            let shot = Shot {
                title: "",
                counter: s.counter(i, false),
                jump: s.jumps[i].then(|| s.jump_label(i)),
            };
            let cell = draw_panel(s.motion, s.frames[i], &scene, &shot);
            let (col, row) = ((c % opts.columns) as u32, (c / opts.columns) as u32);
            sheet.draw_pixmap(
                (col * cw) as i32,
                (top + title_h + row * ch) as i32,
                cell.as_ref(),
                &PixmapPaint::default(),
                Transform::identity(),
                None,
            );
        }
    }
    sheet.encode_png().map_err(|e| encode_err("PNG", e))
}

fn encode_err(what: &'static str, e: impl std::fmt::Display) -> RenderError {
    RenderError::Encode { what, message: e.to_string() }
}

/// Palette index that delta frames use for "unchanged".
const TRANSPARENT: u8 = 255;

/// A GIF frame holding only the rectangle that changed since `previous`, unchanged pixels
/// in it transparent (the previous frame is kept underneath). The first frame is whole.
fn delta_frame(
    previous: Option<&[u8]>,
    now: &[u8],
    w: u16,
    h: u16,
    delay: u16,
) -> gif::Frame<'static> {
    let frame = |left, top, width, height, transparent, buffer| gif::Frame {
        left,
        top,
        width,
        height,
        delay,
        transparent,
        dispose: gif::DisposalMethod::Keep,
        buffer: Cow::Owned(buffer),
        ..gif::Frame::default()
    };
    let Some(prev) = previous.filter(|p| p.len() == now.len()) else {
        return frame(0, 0, w, h, None, now.to_vec());
    };
    let wu = usize::from(w);
    // The changed rectangle, row by row: an unchanged row is one slice comparison, and in a
    // changed one the first and last changed pixels bound it.
    let (mut x0, mut x1, mut y0, mut y1) = (wu, 0, usize::MAX, 0);
    for (y, (p, q)) in prev.chunks_exact(wu).zip(now.chunks_exact(wu)).enumerate() {
        if p == q {
            continue;
        }
        let first = p.iter().zip(q).position(|(a, b)| a != b).unwrap_or(0);
        let last = p.iter().zip(q).rposition(|(a, b)| a != b).unwrap_or(0);
        (x0, x1) = (x0.min(first), x1.max(last));
        (y0, y1) = (y0.min(y), y);
    }
    if y0 == usize::MAX {
        // Nothing changed: one transparent pixel keeps the frame (and its delay).
        (x0, x1, y0, y1) = (0, 0, 0, 0);
    }
    let mut buffer = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
    for y in y0..=y1 {
        let row = y * wu + x0..y * wu + x1 + 1;
        let changed = prev[row.clone()].iter().zip(&now[row]);
        buffer.extend(changed.map(|(&a, &b)| if a == b { TRANSPARENT } else { b }));
    }
    let (dw, dh) = ((x1 - x0 + 1) as u16, (y1 - y0 + 1) as u16);
    frame(x0 as u16, y0 as u16, dw, dh, Some(TRANSPARENT), buffer)
}

/// The fixed GIF palette: a 6x6x6 colour cube plus 39 greys and the transparent slot, and a lookup from 5-bit RGB
/// to the nearest entry. Fixed, so the same picture always gives the same bytes.
struct Palette {
    rgb: Vec<u8>,
    lut: Vec<u8>,
}

fn palette() -> &'static Palette {
    static P: OnceLock<Palette> = OnceLock::new();
    P.get_or_init(|| {
        let mut rgb = Vec::with_capacity(768);
        for r in 0..6u8 {
            for g in 0..6u8 {
                for b in 0..6u8 {
                    rgb.extend([r * 51, g * 51, b * 51]);
                }
            }
        }
        for k in 0..39u32 {
            let v = ((k + 1) * 255 / 40) as u8;
            rgb.extend([v, v, v]);
        }
        // The last entry is the transparent index of the delta frames, never a colour.
        rgb.extend([0, 0, 0]);
        let entries: Vec<[i32; 3]> =
            rgb.chunks(3).map(|c| [i32::from(c[0]), i32::from(c[1]), i32::from(c[2])]).collect();
        let lut = (0..32 * 32 * 32).map(|key| nearest_entry(&entries, lut_colour(key))).collect();
        Palette { rgb, lut }
    })
}

/// The colour a lookup key stands for (5 bits per channel, stretched to 0..=255).
fn lut_colour(key: usize) -> [i32; 3] {
    [(key >> 10) & 31, (key >> 5) & 31, key & 31].map(|v| (v * 255 / 31) as i32)
}

/// The palette entry nearest to `q` (squared distance; ties to the lower index), the
/// transparent slot excluded. The cube's part is per channel: its squared distance is a sum
/// of one term per channel, so the nearest level of each (the lower one on a tie) gives the
/// nearest entry of the cube, and the lowest index among equals. Then the greys, which come
/// after the cube, replace it only when strictly nearer. (This is the search over every
/// entry, 36 times fewer terms: a test compares the two on every key.)
fn nearest_entry(entries: &[[i32; 3]], q: [i32; 3]) -> u8 {
    let level = |v: i32| {
        let mut best = (i32::MAX, 0usize);
        for l in 0..6 {
            let d = (51 * l as i32 - v).pow(2);
            if d < best.0 {
                best = (d, l);
            }
        }
        best
    };
    let [(dr, r), (dg, g), (db, b)] = q.map(level);
    let mut best = (dr + dg + db, 36 * r + 6 * g + b);
    for (n, e) in entries.iter().enumerate().take(usize::from(TRANSPARENT)).skip(216) {
        let d = (0..3).map(|a| (e[a] - q[a]).pow(2)).sum::<i32>();
        if d < best.0 {
            best = (d, n);
        }
    }
    best.1 as u8
}

impl Palette {
    fn index(&self, pm: &Pixmap) -> Vec<u8> {
        pm.data().chunks_exact(4).map(|px| self.lookup(px)).collect()
    }

    fn lookup(&self, px: &[u8]) -> u8 {
        let key = (usize::from(px[0] >> 3) << 10)
            | (usize::from(px[1] >> 3) << 5)
            | usize::from(px[2] >> 3);
        self.lut.get(key).copied().unwrap_or(0)
    }

    /// [`Palette::index`] of `pm`, given a picture `under` of the same size and its indices:
    /// most of a preview's picture is its backdrop, so a run of 16 pixels the same as the
    /// backdrop's takes the backdrop's indices (the index is a function of the pixel alone).
    fn index_over(&self, pm: &Pixmap, under: &[u8], under_index: &[u8]) -> Vec<u8> {
        const RUN: usize = 16;
        let data = pm.data();
        let mut out = Vec::with_capacity(data.len() / 4);
        let runs = data.chunks(4 * RUN).zip(under.chunks(4 * RUN)).zip(under_index.chunks(RUN));
        for ((pixels, backdrop), indices) in runs {
            if pixels == backdrop {
                out.extend_from_slice(indices);
            } else {
                out.extend(pixels.chunks_exact(4).map(|px| self.lookup(px)));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::testutil::walker;

    /// Decodes every frame and paints it over the last (dispose Keep), as a viewer does.
    fn composite(bytes: &[u8]) -> Vec<Vec<u8>> {
        let mut o = gif::DecodeOptions::new();
        o.set_color_output(gif::ColorOutput::Indexed);
        let mut d = o.read_info(bytes).unwrap();
        let (w, h) = (usize::from(d.width()), usize::from(d.height()));
        let mut canvas = vec![0u8; w * h];
        let mut out = Vec::new();
        while let Some(f) = d.read_next_frame().unwrap() {
            for y in 0..usize::from(f.height) {
                for x in 0..usize::from(f.width) {
                    let v = f.buffer[y * usize::from(f.width) + x];
                    if Some(v) != f.transparent {
                        canvas[(y + usize::from(f.top)) * w + x + usize::from(f.left)] = v;
                    }
                }
            }
            out.push(canvas.clone());
        }
        out
    }

    #[test]
    fn gif_frames_pacing_and_bytes() {
        let m = walker(90);
        let opts = PreviewOptions { panel_width: 160, panel_height: 120, ..Default::default() };
        let a = preview_gif(&[Sequence::clip("walker", &m)], &opts).unwrap();
        let b = preview_gif(&[Sequence::clip("walker", &m)], &opts).unwrap();
        assert_eq!(a, b, "same input, same bytes");
        let info = crate::gif_info(&a).unwrap();
        assert_eq!((info.width, info.height), (160, 120));
        // 90 frames at 30 fps = 3 s; at most 25 fps means one GIF frame per 0.04 s: 75.
        assert_eq!(info.delays.len(), 75);
        assert_eq!(info.delays.iter().map(|&d| u32::from(d)).sum::<u32>(), 300);
        assert!(info.delays.iter().all(|&d| d == 4));
        // Capped: the whole motion in 10 frames of 0.3 s.
        let capped = PreviewOptions { max_frames: 10, ..opts };
        let info =
            crate::gif_info(&preview_gif(&[Sequence::clip("w", &m)], &capped).unwrap()).unwrap();
        assert_eq!(info.delays, vec![30; 10]);
    }

    #[test]
    fn the_preview_is_the_same_bytes_in_any_batches_on_any_threads() {
        let m = walker(90);
        let opts = PreviewOptions { panel_width: 160, panel_height: 120, ..Default::default() };
        let seq = Sequence::path("p", &m, &(0..60).chain(20..50).collect::<Vec<_>>());
        let panels = [Sequence::clip("walker", &m), seq];
        let on = |threads: usize, batch: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| preview_gif_in_batches(&panels, &opts, batch).unwrap())
        };
        // One frame at a time on one thread is drawing and coding one frame after another.
        let serial = on(1, 1);
        assert_eq!(crate::gif_info(&serial).unwrap().delays.len(), 75);
        for (threads, batch) in [(1, PREVIEW_BATCH), (3, PREVIEW_BATCH), (2, 7), (3, 1000)] {
            assert!(on(threads, batch) == serial, "{threads} threads, batches of {batch}");
        }
        assert!(preview_gif(&panels, &opts).unwrap() == serial);
        // Every composited frame is the frame drawn, across the batches' boundaries too.
        let frames = composite(&serial);
        assert_eq!(frames.len(), 75);
        let (lo, hi) = bounds(&panels).unwrap();
        let sc = scene(lo, hi, 160, 120).unwrap();
        let shot =
            Shot { title: "walker", counter: "frame 40/90 \u{b7} src 40".into(), jump: None };
        let left = palette().index(&draw_panel(&m, 40, &sc, &shot));
        // GIF frame 32 (the first of the second batch) is at 1.28 s: source frame 38.
        let shot =
            Shot { title: "walker", counter: "frame 38/90 \u{b7} src 38".into(), jump: None };
        let left_32 = palette().index(&draw_panel(&m, 38, &sc, &shot));
        let left_of =
            |f: &[u8]| -> Vec<u8> { f.chunks(320).flat_map(|row| row[..160].to_vec()).collect() };
        assert!(left_of(&frames[32]) == left_32, "the first frame of a batch");
        assert!(frames.iter().any(|f| left_of(f) == left), "source frame 40 is shown");
    }

    #[test]
    fn a_pre_coded_frame_is_written_as_write_frame_codes_it() {
        let (w, h) = (40u16, 30u16);
        let now: Vec<u8> =
            (0..usize::from(w) * usize::from(h)).map(|i| (i * 7 % 200) as u8).collect();
        let before: Vec<u8> = now.iter().map(|&v| if v % 3 == 0 { v } else { 9 }).collect();
        let write = |pre: bool| {
            let mut out = Vec::new();
            let mut enc = gif::Encoder::new(&mut out, w, h, &palette().rgb).unwrap();
            for (prev, cur) in [(None, &before), (Some(&before[..]), &now)] {
                let mut f = delta_frame(prev, cur, w, h, 4);
                if pre {
                    f.make_lzw_pre_encoded();
                    enc.write_lzw_pre_encoded_frame(&f).unwrap();
                } else {
                    enc.write_frame(&f).unwrap();
                }
            }
            drop(enc);
            out
        };
        assert!(write(true) == write(false));
    }

    #[test]
    fn delta_frames_composite_to_the_full_pictures() {
        let m = walker(40);
        let opts = PreviewOptions { panel_width: 120, panel_height: 100, ..Default::default() };
        let seq = Sequence::path("p", &m, &[0, 1, 2, 30, 31, 32, 5, 6, 7, 8, 9, 10]);
        let bytes = preview_gif(std::slice::from_ref(&seq), &opts).unwrap();
        let frames = composite(&bytes);
        // 12 frames at 30 fps = 0.4 s: ten GIF frames, the picture changes every frame.
        assert_eq!(frames.len(), 10);
        assert!(frames.windows(2).all(|w| w[0] != w[1]));
        // Each composited frame is exactly the picture drawn for it.
        let (lo, hi) = bounds(std::slice::from_ref(&seq)).unwrap();
        let sc = scene(lo, hi, 120, 100).unwrap();
        let shot = Shot { title: "p", counter: "frame 0/12 \u{b7} src 0".into(), jump: None };
        let first = draw_panel(&m, 0, &sc, &shot);
        assert_eq!(frames[0], palette().index(&first));
    }

    #[test]
    fn jumps_are_drawn_in_the_jump_colour() {
        let m = walker(40);
        let opts = SheetOptions { cell_width: 100, cell_height: 100, count: 2, columns: 2 };
        let count = |frames: &[usize]| {
            let png = contact_sheet_png(&[Sequence::path("p", &m, frames)], &opts).unwrap();
            let pm = Pixmap::decode_png(&png).unwrap();
            pm.data().chunks(4).filter(|p| p[..3] == JUMP).count()
        };
        // The sheet shows the first and the last frame; only a jump into the last is orange.
        assert_eq!(count(&[0, 1, 2]), 0);
        assert!(count(&[0, 1, 20]) > 50);
    }

    #[test]
    fn sheet_cells_are_labelled_with_the_source_frames() {
        // Poses from motion frames 0..4, labelled as source frames 10, 11, 12, 30: the last
        // cell is drawn with the counter and jump label of the source frames.
        let m = walker(40);
        let seq = Sequence {
            title: "r".into(),
            motion: &m,
            frames: vec![0, 1, 2, 3],
            source_frames: Some(vec![10, 11, 12, 30]),
            jumps: vec![false, false, false, true],
        };
        assert_eq!(seq.counter(3, false), "frame 3 \u{b7} src 30");
        assert_eq!(seq.jump_label(3), "jump 12 \u{2192} 30");
        let opts = SheetOptions { cell_width: 100, cell_height: 100, count: 2, columns: 2 };
        let panels = std::slice::from_ref(&seq);
        let sheet = Pixmap::decode_png(&contact_sheet_png(panels, &opts).unwrap()).unwrap();
        let (lo, hi) = bounds(panels).unwrap();
        let sc = scene(lo, hi, 100, 100).unwrap();
        let cell = |counter: &str, jump: &str| {
            let shot = Shot { title: "", counter: counter.into(), jump: Some(jump.into()) };
            draw_panel(&m, 3, &sc, &shot)
        };
        // The second cell of the sheet, at x 100..200 under the 34 px title.
        let drawn: Vec<u8> = (34..134)
            .flat_map(|y| {
                let row = (y * 200 + 100) * 4;
                sheet.data()[row..row + 400].to_vec()
            })
            .collect();
        assert_eq!(drawn, cell("frame 3 \u{b7} src 30", "jump 12 \u{2192} 30").data());
        assert_ne!(drawn, cell("frame 3 \u{b7} src 3", "jump 2 \u{2192} 3").data());

        // Unknown source frames: no "src" part; a label count that does not match is an error.
        let unknown = Sequence { source_frames: None, ..seq.clone() };
        assert_eq!(unknown.counter(3, true), "frame 3/4");
        assert_eq!(unknown.jump_label(3), "jump");
        contact_sheet_png(&[unknown], &opts).unwrap();
        let short = Sequence { source_frames: Some(vec![1, 2]), ..seq };
        assert!(matches!(contact_sheet_png(&[short], &opts), Err(RenderError::Inconsistent(_))));
    }

    #[test]
    fn bad_settings_are_errors() {
        let m = walker(5);
        let seq = [Sequence::clip("w", &m)];
        let o = PreviewOptions::default();
        assert!(preview_gif(&seq, &PreviewOptions { max_fps: 0.0, ..o }).is_err());
        assert!(preview_gif(&seq, &PreviewOptions { max_frames: 0, ..o }).is_err());
        assert!(preview_gif(&seq, &PreviewOptions { panel_width: 10, ..o }).is_err());
        assert!(preview_gif(&[], &o).is_err());
        let past = [Sequence::path("w", &m, &[0, 9])];
        assert!(matches!(preview_gif(&past, &o), Err(RenderError::Inconsistent(_))));
    }

    /// The words of what cannot be drawn (issue 13: every message read by a test).
    #[test]
    fn nothing_to_draw_says_what_is_missing() {
        let m = walker(5);
        let (o, so) = (PreviewOptions::default(), SheetOptions::default());
        let gif = |p: &[Sequence]| preview_gif(p, &o).unwrap_err().to_string();
        let sheet = |p: &[Sequence]| contact_sheet_png(p, &so).unwrap_err().to_string();
        assert_eq!(gif(&[]), "nothing to draw: no panels to render");
        assert_eq!(sheet(&[]), "nothing to draw: no panels to render");
        let empty = [Sequence::path("w", &m, &[])];
        assert_eq!(gif(&empty), "nothing to draw: panel `w` has no frames");
        // Every joint at infinity: an OFFSET of 1e308 plus a root translation of 1e308.
        let mut far = m.clone();
        far.skeleton.joints[0].offset = [1e308, 0.0, 0.0];
        for p in &mut far.root_positions {
            p[0] = 1e308;
        }
        let far = [Sequence::clip("far", &far)];
        assert_eq!(gif(&far), "nothing to draw: no finite joint positions to frame");
        assert_eq!(sheet(&far), "nothing to draw: no finite joint positions to frame");
    }

    /// Bytes that are not the format say so (the CLI reads back what it wrote with these).
    #[test]
    fn bytes_that_do_not_decode_say_so() {
        let e = crate::gif_info(b"GIF89a").unwrap_err().to_string();
        assert!(e.starts_with("the GIF does not decode: "), "{e}");
        let e = crate::png_size(b"\x89PNG").unwrap_err().to_string();
        assert!(e.starts_with("the PNG does not decode: "), "{e}");
        let good = preview_gif(&[Sequence::clip("w", &walker(5))], &PreviewOptions::default());
        assert!(crate::gif_info(&good.unwrap()).is_ok());
    }

    #[test]
    fn jumps_are_non_consecutive_steps() {
        assert_eq!(jumps_of(&[3, 4, 5, 9, 10, 2]), vec![false, false, false, true, false, true]);
        assert_eq!(jumps_of(&[7]), vec![false]);
    }

    #[test]
    fn nice_numbers() {
        assert_eq!(nice(0.9), 1.0);
        assert_eq!(nice(23.0), 20.0);
        assert_eq!(nice(4.0), 5.0);
        assert_eq!(nice(80.0), 100.0);
    }

    #[test]
    fn the_lookup_is_the_nearest_entry_of_the_whole_palette() {
        let p = palette();
        let entries: Vec<[i32; 3]> =
            p.rgb.chunks(3).map(|c| [i32::from(c[0]), i32::from(c[1]), i32::from(c[2])]).collect();
        for key in 0..32 * 32 * 32 {
            let q = lut_colour(key);
            let mut best = (i32::MAX, 0usize);
            for (n, e) in entries.iter().enumerate().take(usize::from(TRANSPARENT)) {
                let d = (0..3).map(|a| (e[a] - q[a]).pow(2)).sum::<i32>();
                if d < best.0 {
                    best = (d, n);
                }
            }
            assert_eq!(usize::from(p.lut[key]), best.1, "key {key}");
        }
    }

    #[test]
    fn palette_maps_its_own_colours_to_themselves() {
        let p = palette();
        assert_eq!(p.rgb.len(), 768);
        for c in [WHITE, GRID, INK, LEFT, RIGHT, JUMP] {
            let mut pm = Pixmap::new(1, 1).unwrap();
            pm.fill(Color::from_rgba8(c[0], c[1], c[2], 255));
            let i = usize::from(p.index(&pm)[0]);
            assert_eq!(&p.rgb[i * 3..i * 3 + 3], &c, "colour {c:?}");
        }
    }

    #[test]
    fn side_from_joint_names() {
        for n in ["LeftArm", "lShldr", "lhumerus", "LHipJoint"] {
            assert_eq!(side(n), LEFT, "{n}");
        }
        for n in ["RightUpLeg", "rForeArm", "rfemur"] {
            assert_eq!(side(n), RIGHT, "{n}");
        }
        for n in ["lowerback", "root", "hip", "Hips", "head", "Spine"] {
            assert_eq!(side(n), INK, "{n}");
        }
    }

    #[test]
    fn view_turns_about_y_and_looks_down() {
        // Y up stays up (scaled by the pitch); +X moves right.
        let (u, v) = view([0.0, 1.0, 0.0]);
        assert!(u.abs() < 1e-12 && (v - PITCH_DEG.to_radians().cos()).abs() < 1e-12);
        assert!(view([1.0, 0.0, 0.0]).0 > 0.0);
        // A point nearer the viewer (+Z) is lower on screen: we look from above.
        assert!(view([0.0, 0.0, 1.0]).1 < 0.0);
    }
}
