//! Deterministic synthetic clips on a CMU-like (cgspeed Daz) skeleton.
//!
//! Each clip is smoothly varying joint angles written as BVH text by this module alone, so
//! the bytes depend only on this code: `cargo xtask fixtures` regenerates them exactly and a
//! test checks that the committed files match.

use std::f64::consts::TAU;
use std::fmt::Write as _;

/// A joint of the synthetic skeleton: name, parent index, offset, end site.
struct Bone {
    name: &'static str,
    parent: Option<usize>,
    offset: [f64; 3],
    end: Option<[f64; 3]>,
}

const fn bone(name: &'static str, parent: usize, offset: [f64; 3]) -> Bone {
    Bone { name, parent: Some(parent), offset, end: None }
}

fn skeleton() -> Vec<Bone> {
    let mut b = vec![
        Bone { name: "hip", parent: None, offset: [0.0, 0.0, 0.0], end: None },
        bone("abdomen", 0, [0.0, 8.0, 0.0]),
        bone("chest", 1, [0.0, 14.0, 0.0]),
        bone("neck", 2, [0.0, 22.0, 0.0]),
        bone("head", 3, [0.0, 8.0, 1.0]),
        bone("lCollar", 2, [4.0, 18.0, 0.0]),
        bone("lShldr", 5, [12.0, 0.0, 0.0]),
        bone("lForeArm", 6, [28.0, 0.0, 0.0]),
        bone("lHand", 7, [25.0, 0.0, 0.0]),
        bone("rCollar", 2, [-4.0, 18.0, 0.0]),
        bone("rShldr", 9, [-12.0, 0.0, 0.0]),
        bone("rForeArm", 10, [-28.0, 0.0, 0.0]),
        bone("rHand", 11, [-25.0, 0.0, 0.0]),
        bone("lThigh", 0, [9.0, -4.0, 0.0]),
        bone("lShin", 13, [0.0, -42.0, 0.0]),
        bone("lFoot", 14, [0.0, -40.0, 0.0]),
        bone("rThigh", 0, [-9.0, -4.0, 0.0]),
        bone("rShin", 16, [0.0, -42.0, 0.0]),
        bone("rFoot", 17, [0.0, -40.0, 0.0]),
    ];
    for (name, end) in [
        ("head", [0.0, 12.0, 0.0]),
        ("lHand", [10.0, 0.0, 0.0]),
        ("rHand", [-10.0, 0.0, 0.0]),
        ("lFoot", [0.0, -4.0, 14.0]),
        ("rFoot", [0.0, -4.0, 14.0]),
    ] {
        if let Some(j) = b.iter_mut().find(|j| j.name == name) {
            j.end = Some(end);
        }
    }
    b
}

/// SplitMix64: a tiny, fixed pseudo-random sequence so the dance is the same everywhere.
struct SplitMix(u64);

impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One frame: root position (3) then per joint (Z, X, Y) rotation in degrees; the root's
/// rotation channels are written Z, Y, X as in the cgspeed files.
struct Frame {
    root: [f64; 3],
    rot: Vec<[f64; 3]>,
}

fn joint(name: &str) -> usize {
    skeleton().iter().position(|b| b.name == name).unwrap_or(0)
}

/// A cyclic gait: `period` seconds per stride, `speed` cm/s forward, `amp` scales the swing.
fn gait(frames: usize, dt: f64, period: f64, speed: f64, amp: f64, knee: f64) -> Vec<Frame> {
    let m = skeleton().len();
    (0..frames)
        .map(|i| {
            let t = i as f64 * dt;
            let phi = TAU * t / period;
            // A slow drift of amplitude keeps cycles similar but never identical.
            let a = amp * (1.0 + 0.06 * (0.37 * TAU * t).sin());
            let mut rot = vec![[0.0; 3]; m];
            rot[0] = [1.5 * phi.sin(), 3.0 * (phi + 0.3).sin(), 2.0 + 1.0 * (2.0 * phi).cos()];
            rot[joint("abdomen")] = [0.0, 3.0 + 1.5 * (2.0 * phi).sin(), -2.0 * phi.sin()];
            rot[joint("chest")] = [0.0, 2.0, 3.0 * phi.sin()];
            rot[joint("neck")] = [0.0, -2.0 - (2.0 * phi).sin(), 0.0];
            rot[joint("lShldr")] = [-70.0, 22.0 * a * phi.sin(), 0.0];
            rot[joint("rShldr")] = [70.0, -22.0 * a * phi.sin(), 0.0];
            rot[joint("lForeArm")] = [0.0, 0.0, -(18.0 + 12.0 * a * (phi + 0.4).sin().max(0.0))];
            rot[joint("rForeArm")] = [0.0, 0.0, 18.0 + 12.0 * a * (-phi + 0.4).sin().max(0.0)];
            let l = phi;
            let r = phi + TAU / 2.0;
            rot[joint("lThigh")] = [0.0, -25.0 * a * l.sin(), 0.0];
            rot[joint("rThigh")] = [0.0, -25.0 * a * r.sin(), 0.0];
            rot[joint("lShin")] = [0.0, knee * a * (0.5 - 0.5 * (l + 1.1).cos()), 0.0];
            rot[joint("rShin")] = [0.0, knee * a * (0.5 - 0.5 * (r + 1.1).cos()), 0.0];
            rot[joint("lFoot")] = [0.0, -8.0 * (l + 0.6).sin(), 0.0];
            rot[joint("rFoot")] = [0.0, -8.0 * (r + 0.6).sin(), 0.0];
            let root = [1.5 * phi.sin(), 88.0 + 2.0 * (2.0 * phi).cos(), speed * t];
            Frame { root, rot }
        })
        .collect()
}

/// Free-form motion: every channel a sum of incommensurate sinusoids with seeded amplitudes,
/// the root wandering on a curve and turning.
fn dance(frames: usize, dt: f64) -> Vec<Frame> {
    let m = skeleton().len();
    let mut rng = SplitMix(0x5eed_da9c);
    let mut terms = Vec::with_capacity(m * 3);
    for j in 0..m {
        for _ in 0..3 {
            let amp = if j == 0 { 10.0 } else { 40.0 } * rng.next_f64();
            let f1 = 0.2 + 0.9 * rng.next_f64();
            let f2 = 0.5 + 1.7 * rng.next_f64();
            let p1 = TAU * rng.next_f64();
            let p2 = TAU * rng.next_f64();
            terms.push((amp, f1, f2, p1, p2));
        }
    }
    (0..frames)
        .map(|i| {
            let t = i as f64 * dt;
            let mut rot = vec![[0.0; 3]; m];
            for (j, r) in rot.iter_mut().enumerate() {
                for (c, v) in r.iter_mut().enumerate() {
                    let (amp, f1, f2, p1, p2) = terms[j * 3 + c];
                    *v = amp * (0.7 * (TAU * f1 * t + p1).sin() + 0.3 * (TAU * f2 * t + p2).sin());
                }
            }
            // The root turns steadily while it wanders.
            rot[0][1] += 40.0 * t;
            let root = [
                60.0 * (0.3 * TAU * t).sin(),
                86.0 + 6.0 * (1.1 * TAU * t).sin(),
                40.0 * (0.2 * TAU * t).sin(),
            ];
            Frame { root, rot }
        })
        .collect()
}

/// Fixed-notation number with four decimals and no negative zero.
fn num(v: f64) -> String {
    let s = format!("{v:.4}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        "0.0000".to_string()
    } else {
        s
    }
}

/// How many rotation channels a joint writes: all three, or fewer on the hinges of
/// `hinge.bvh` (BVH allows any subset; issue 14): the shins only `Xrotation` (knee flexion),
/// the forearms `Zrotation Xrotation`.
#[derive(Clone, Copy, PartialEq)]
enum Layout {
    Full,
    Hinges,
}

/// The rotation channels of joint `name` in `layout`: Z, X, Y in file order, each kept or not.
fn kept(layout: Layout, name: &str) -> [bool; 3] {
    match (layout, name) {
        (Layout::Hinges, "lShin" | "rShin") => [false, true, false],
        (Layout::Hinges, "lForeArm" | "rForeArm") => [true, true, false],
        _ => [true; 3],
    }
}

fn bvh(frames: &[Frame], dt: f64) -> String {
    bvh_with(frames, dt, Layout::Full)
}

fn bvh_with(frames: &[Frame], dt: f64, layout: Layout) -> String {
    let bones = skeleton();
    let mut out = String::from("HIERARCHY\n");
    // Children in file order, written depth first.
    fn write_joint(out: &mut String, bones: &[Bone], j: usize, depth: usize, layout: Layout) {
        let ind = "  ".repeat(depth);
        let b = &bones[j];
        let kw = if b.parent.is_none() { "ROOT" } else { "JOINT" };
        let _ = writeln!(out, "{ind}{kw} {}", b.name);
        let _ = writeln!(out, "{ind}{{");
        let o = b.offset;
        let _ = writeln!(out, "{ind}  OFFSET {} {} {}", num(o[0]), num(o[1]), num(o[2]));
        if b.parent.is_none() {
            let _ = writeln!(
                out,
                "{ind}  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
            );
        } else {
            let names = ["Zrotation", "Xrotation", "Yrotation"];
            let keep = kept(layout, b.name);
            let chans: Vec<&str> = (0..3).filter(|&k| keep[k]).map(|k| names[k]).collect();
            let _ = writeln!(out, "{ind}  CHANNELS {} {}", chans.len(), chans.join(" "));
        }
        for c in (0..bones.len()).filter(|&c| bones[c].parent == Some(j)) {
            write_joint(out, bones, c, depth + 1, layout);
        }
        if let Some(e) = b.end {
            let _ = writeln!(out, "{ind}  End Site");
            let _ = writeln!(out, "{ind}  {{");
            let _ = writeln!(out, "{ind}    OFFSET {} {} {}", num(e[0]), num(e[1]), num(e[2]));
            let _ = writeln!(out, "{ind}  }}");
        }
        let _ = writeln!(out, "{ind}}}");
    }
    write_joint(&mut out, &bones, 0, 0, layout);
    // Seven decimals, as the cgspeed files write 1/120 s.
    let _ = writeln!(out, "MOTION\nFrames: {}\nFrame Time: {dt:.7}", frames.len());
    let order = file_order(&bones);
    for f in frames {
        let mut cells = vec![num(f.root[0]), num(f.root[1]), num(f.root[2])];
        for &j in &order {
            let [z, x, y] = f.rot[j];
            if j == 0 {
                // Root channels are Zrotation Yrotation Xrotation.
                cells.extend([num(z), num(y), num(x)]);
            } else {
                let keep = kept(layout, bones[j].name);
                let values = [z, x, y];
                cells.extend((0..3).filter(|&k| keep[k]).map(|k| num(values[k])));
            }
        }
        out.push_str(&cells.join(" "));
        out.push('\n');
    }
    out
}

/// Joint indices in the order the hierarchy is written (depth first), which is the order
/// of their channels on a motion line.
fn file_order(bones: &[Bone]) -> Vec<usize> {
    fn visit(bones: &[Bone], j: usize, out: &mut Vec<usize>) {
        out.push(j);
        for c in (0..bones.len()).filter(|&c| bones[c].parent == Some(j)) {
            visit(bones, c, out);
        }
    }
    let mut out = Vec::new();
    visit(bones, 0, &mut out);
    out
}

/// The committed fixtures: file name and contents.
pub fn all() -> Vec<(&'static str, String)> {
    let dt = 1.0 / 60.0;
    vec![
        ("walk.bvh", bvh(&gait(360, dt, 1.1, 130.0, 1.0, 55.0), dt)),
        ("run.bvh", bvh(&gait(240, dt, 0.7, 320.0, 1.6, 95.0), dt)),
        ("dance.bvh", bvh(&dance(400, dt), dt)),
        ("hinge.bvh", bvh_with(&gait(240, dt, 1.1, 130.0, 1.0, 55.0), dt, Layout::Hinges)),
    ]
}
