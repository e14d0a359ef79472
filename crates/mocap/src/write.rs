//! Writing BVH that every reader accepts (METHOD section 10).
//!
//! One number routine for the whole file: Rust's `Display` for f64, which prints the shortest
//! decimal that parses back to the same double and never uses an exponent. So a row copied
//! from the source comes back bit for bit when the written file is parsed again.

use crate::MocapError;
use reseq_artifacts::{Motion, Skeleton};
use std::collections::BTreeSet;
use std::fmt::Write as _;

fn bad(msg: String) -> MocapError {
    MocapError::Write(msg)
}

/// The one number format of the file (callers check finiteness first).
fn num(out: &mut String, x: f64) {
    // Display never fails on a String and never writes an exponent, NaN excepted.
    let _ = write!(out, "{x}");
}

/// Checks everything section 10 asks of a hierarchy; returns, per joint, whether it has
/// children.
fn check_skeleton(skeleton: &Skeleton) -> Result<Vec<bool>, MocapError> {
    let joints = &skeleton.joints;
    if joints.is_empty() {
        return Err(bad("the skeleton has no joints".into()));
    }
    let mut has_children = vec![false; joints.len()];
    let mut names = BTreeSet::new();
    // Channel rows follow the order of the joints, and the file lists joints depth first;
    // so the joint order must already be a depth-first order: each joint's parent is the
    // previous joint or one of its ancestors.
    let mut stack: Vec<usize> = Vec::new();
    for (i, j) in joints.iter().enumerate() {
        match (i, j.parent) {
            (0, None) => {}
            (0, Some(_)) => return Err(bad(format!("root joint `{}` has a parent", j.name))),
            (_, None) => return Err(bad(format!("joint `{}` is a second root", j.name))),
            (_, Some(p)) => {
                while stack.last().is_some_and(|&t| t != p) {
                    stack.pop();
                }
                if stack.is_empty() {
                    return Err(bad(format!(
                        "joint `{}` is not listed in depth-first order after its parent",
                        j.name
                    )));
                }
                has_children[p] = true;
            }
        }
        stack.push(i);
        let name_ok = !j.name.is_empty()
            && j.name.bytes().all(|c| c.is_ascii_graphic())
            && j.name != "{"
            && j.name != "}";
        if !name_ok {
            return Err(bad(format!(
                "joint name `{}` is not one word of printable ASCII",
                j.name.escape_default()
            )));
        }
        if !names.insert(j.name.as_str()) {
            return Err(bad(format!("joint name `{}` is used twice", j.name)));
        }
        for (k, c) in j.channels.iter().enumerate() {
            if j.channels[..k].contains(c) {
                return Err(bad(format!("joint `{}` lists {} twice", j.name, c.name())));
            }
        }
        if j.offset.iter().chain(j.end_site.iter().flatten()).any(|v| !v.is_finite()) {
            return Err(bad(format!("joint `{}` has a non-finite offset", j.name)));
        }
    }
    for (j, &children) in joints.iter().zip(&has_children) {
        match (children, j.end_site.is_some()) {
            (false, false) => {
                return Err(bad(format!("leaf joint `{}` has no End Site", j.name)));
            }
            (true, true) => {
                return Err(bad(format!("joint `{}` has both children and an End Site", j.name)));
            }
            _ => {}
        }
    }
    if skeleton.channel_count() == 0 {
        return Err(bad("the skeleton has no channels".into()));
    }
    Ok(has_children)
}

fn indent(out: &mut String, depth: usize) {
    for _ in 0..depth {
        out.push('\t');
    }
}

fn close_joint(out: &mut String, skeleton: &Skeleton, joint: usize, depth: usize) {
    if let Some(site) = skeleton.joints[joint].end_site {
        indent(out, depth + 1);
        out.push_str("End Site\n");
        indent(out, depth + 1);
        out.push_str("{\n");
        indent(out, depth + 2);
        out.push_str("OFFSET");
        for v in site {
            out.push(' ');
            num(out, v);
        }
        out.push('\n');
        indent(out, depth + 1);
        out.push_str("}\n");
    }
    indent(out, depth);
    out.push_str("}\n");
}

fn write_hierarchy(out: &mut String, skeleton: &Skeleton) {
    out.push_str("HIERARCHY\n");
    let mut stack: Vec<usize> = Vec::new();
    for (i, j) in skeleton.joints.iter().enumerate() {
        while let Some(&top) = stack.last() {
            if Some(top) == j.parent {
                break;
            }
            stack.pop();
            close_joint(out, skeleton, top, stack.len());
        }
        let depth = stack.len();
        indent(out, depth);
        out.push_str(if i == 0 { "ROOT " } else { "JOINT " });
        out.push_str(&j.name);
        out.push('\n');
        indent(out, depth);
        out.push_str("{\n");
        indent(out, depth + 1);
        out.push_str("OFFSET");
        for v in j.offset {
            out.push(' ');
            num(out, v);
        }
        out.push('\n');
        indent(out, depth + 1);
        let _ = write!(out, "CHANNELS {}", j.channels.len());
        for c in &j.channels {
            out.push(' ');
            out.push_str(c.name());
        }
        out.push('\n');
        stack.push(i);
    }
    while let Some(top) = stack.pop() {
        close_joint(out, skeleton, top, stack.len());
    }
}

fn write_all<'r>(
    skeleton: &Skeleton,
    frame_time: f64,
    rows: impl ExactSizeIterator<Item = &'r [f64]> + Clone,
) -> Result<String, MocapError> {
    check_skeleton(skeleton)?;
    // What the reader accepts, so that every written file reads back.
    if !crate::FRAME_TIME_RANGE.contains(&frame_time) {
        return Err(bad(format!(
            "frame time {frame_time} is not a number of seconds from 0.000001 to 3600"
        )));
    }
    let n = rows.len();
    if n == 0 {
        return Err(bad("no frames to write".into()));
    }
    let c = skeleton.channel_count();
    for (r, row) in rows.clone().enumerate() {
        if row.len() != c {
            return Err(bad(format!(
                "row {r} has {} values, the skeleton has {c} channels",
                row.len()
            )));
        }
        if let Some(k) = row.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("row {r} channel {k} is {}, not a finite number", row[k])));
        }
    }
    // A first guess, capped: the text then grows by doubling, so at most about twice its
    // final size is held at once (what `bvh_bytes` users budget for); an uncapped guess asked
    // for 13 GB at once for a forged 10^7-frame path.
    let mut out =
        String::with_capacity((4096 + n.saturating_mul(c).saturating_mul(10)).min(1 << 26));
    write_hierarchy(&mut out, skeleton);
    let _ = writeln!(out, "MOTION\nFrames: {n}");
    out.push_str("Frame Time: ");
    num(&mut out, frame_time);
    out.push('\n');
    for row in rows {
        for (k, &v) in row.iter().enumerate() {
            if k > 0 {
                out.push(' ');
            }
            num(&mut out, v);
        }
        out.push('\n');
    }
    Ok(out)
}

/// BVH text of `motion`'s source hierarchy and the listed frames (motion frame numbers, any
/// order, repeats allowed), each frame's channel row copied exactly, at the motion's frame
/// time.
pub fn write_bvh(motion: &Motion, frames: &[usize]) -> Result<String, MocapError> {
    let c = motion.skeleton.channel_count();
    if motion.channels.len() != motion.frames.saturating_mul(c) {
        return Err(bad("the motion's channel matrix does not match its frame count".into()));
    }
    if let Some(&f) = frames.iter().find(|&&f| f >= motion.frames) {
        return Err(bad(format!("frame {f} is past the motion's {} frames", motion.frames)));
    }
    let rows = frames.iter().map(|&f| &motion.channels[f * c..(f + 1) * c]);
    write_all(&motion.skeleton, motion.frame_time, rows)
}

/// The exact length in bytes of the BVH text [`write_bvh`] writes for `motion` and `frames`
/// (frames past the motion count nothing: `write_bvh` refuses them), without building it:
/// each source row is formatted once. Building the text holds up to twice this while it
/// grows, which is what a memory budget should allow for.
pub fn bvh_bytes(motion: &Motion, frames: &[usize]) -> u128 {
    let c = motion.skeleton.channel_count();
    let mut head = String::new();
    write_hierarchy(&mut head, &motion.skeleton);
    let _ = writeln!(head, "MOTION\nFrames: {}", frames.len());
    head.push_str("Frame Time: ");
    num(&mut head, motion.frame_time);
    head.push('\n');
    let mut row_len: Vec<Option<u64>> = vec![None; motion.frames];
    let mut scratch = String::new();
    let mut total = head.len() as u128;
    for &f in frames {
        let Some(slot) = row_len.get_mut(f) else { continue };
        let len = *slot.get_or_insert_with(|| {
            scratch.clear();
            for &v in motion.channels.get(f * c..(f + 1) * c).unwrap_or_default() {
                num(&mut scratch, v);
            }
            // Values, a space between each two, the line break.
            (scratch.len() + c.saturating_sub(1) + 1) as u64
        });
        total += u128::from(len);
    }
    total
}

/// BVH text of `skeleton` with computed channel rows (e.g. Euler angles from
/// [`crate::quat_to_euler`]), one row per frame in the skeleton's channel layout.
pub fn write_bvh_rows(
    skeleton: &Skeleton,
    frame_time: f64,
    rows: &[Vec<f64>],
) -> Result<String, MocapError> {
    write_all(skeleton, frame_time, rows.iter().map(Vec::as_slice))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use reseq_artifacts::{Channel, Joint};

    fn joint(name: &str, parent: Option<usize>, channels: Vec<Channel>, site: bool) -> Joint {
        Joint {
            name: name.into(),
            parent,
            offset: [0.0, 1.5, -0.0],
            channels,
            end_site: site.then_some([0.0, 1e-7, 2.0]),
        }
    }

    fn rot() -> Vec<Channel> {
        vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation]
    }

    fn skeleton() -> Skeleton {
        let mut root = rot();
        root.splice(0..0, [Channel::Xposition, Channel::Yposition, Channel::Zposition]);
        Skeleton {
            joints: vec![
                joint("hips", None, root, false),
                joint("left", Some(0), rot(), false),
                joint("leftfoot", Some(1), rot(), true),
                joint("right", Some(0), rot(), true),
            ],
        }
    }

    #[test]
    fn layout_of_the_text() {
        let rows = vec![
            vec![0.0; 15],
            vec![
                -0.0,
                1e-20,
                123456789.125,
                0.1,
                -5.5,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                7.0,
            ],
        ];
        let text = write_bvh_rows(&skeleton(), 0.0083333, &rows).unwrap();
        let expected_head = "HIERARCHY\nROOT hips\n{\n\tOFFSET 0 1.5 -0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT left\n\t{\n\t\tOFFSET 0 1.5 -0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT leftfoot\n\t\t{\n\t\t\tOFFSET 0 1.5 -0\n\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 0.0000001 2\n\t\t\t}\n\t\t}\n\t}\n\tJOINT right\n\t{\n\t\tOFFSET 0 1.5 -0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 0.0000001 2\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0083333\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n-0 0.00000000000000000001 123456789.125 0.1 -5.5 0 0 0 0 0 0 0 0 0 7\n";
        assert_eq!(text, expected_head);
    }

    #[test]
    fn bvh_bytes_is_the_written_length() {
        let rows = vec![vec![0.25; 15], vec![-1e-7; 15], vec![123456.5; 15]];
        let text = write_bvh_rows(&skeleton(), 0.0083333, &rows).unwrap();
        let keep = crate::ReadOptions { lead_in: crate::LeadIn::Keep, ..Default::default() };
        let m = crate::parse_bvh(text.as_bytes(), "x.bvh", &keep).unwrap();
        for frames in [vec![0, 1, 2], vec![2, 2, 0, 1, 1, 2, 0], vec![1]] {
            let written = write_bvh(&m, &frames).unwrap();
            assert_eq!(bvh_bytes(&m, &frames), written.len() as u128, "{frames:?}");
        }
    }

    #[test]
    fn refuses_what_readers_would_choke_on() {
        let rows = vec![vec![0.0; 15]];
        let mut s = skeleton();
        s.joints[3].name = "left".into();
        assert!(write_bvh_rows(&s, 0.01, &rows).is_err(), "duplicate name");
        let mut s = skeleton();
        s.joints[3].name = "right foot".into();
        assert!(write_bvh_rows(&s, 0.01, &rows).is_err(), "space in name");
        let mut s = skeleton();
        s.joints[3].name = "pi\u{e9}".into();
        assert!(write_bvh_rows(&s, 0.01, &rows).is_err(), "non-ASCII name");
        let mut s = skeleton();
        s.joints[2].end_site = None;
        assert!(write_bvh_rows(&s, 0.01, &rows).is_err(), "leaf without End Site");
        let mut s = skeleton();
        s.joints[1].channels = vec![Channel::Zrotation, Channel::Zrotation];
        assert!(write_bvh_rows(&s, 0.01, &[vec![0.0; 14]]).is_err(), "a repeated channel");
        // One or two rotation channels are legal BVH (issue 14: a knee with only Xrotation):
        // written as they are, and read back the same.
        let mut s = skeleton();
        s.joints[1].channels = vec![Channel::Zrotation, Channel::Xrotation];
        s.joints[2].channels = vec![Channel::Xrotation];
        let row: Vec<f64> = (0..12).map(|v| v as f64 * 1.5).collect();
        let text = write_bvh_rows(&s, 0.01, std::slice::from_ref(&row)).unwrap();
        assert!(text.contains("CHANNELS 2 Zrotation Xrotation\n"), "{text}");
        assert!(text.contains("CHANNELS 1 Xrotation\n"), "{text}");
        let keep = crate::ReadOptions { lead_in: crate::LeadIn::Keep, ..Default::default() };
        let back = crate::parse_bvh(text.as_bytes(), "hinge.bvh", &keep).unwrap();
        assert_eq!(back.channels, row);
        let layout: Vec<_> = back.skeleton.joints.iter().map(|j| j.channels.clone()).collect();
        assert_eq!(layout, s.joints.iter().map(|j| j.channels.clone()).collect::<Vec<_>>());
        let mut s = skeleton();
        s.joints[2].parent = Some(0);
        s.joints[3].parent = Some(1);
        assert!(write_bvh_rows(&s, 0.01, &rows).is_err(), "not depth first");
        let s = skeleton();
        assert!(write_bvh_rows(&s, 0.0, &rows).is_err(), "zero frame time");
        assert!(write_bvh_rows(&s, 0.01, &[]).is_err(), "no frames");
        assert!(write_bvh_rows(&s, 0.01, &[vec![0.0; 14]]).is_err(), "short row");
        let mut r = vec![0.0; 15];
        r[4] = f64::NAN;
        assert!(write_bvh_rows(&s, 0.01, &[r.clone()]).is_err(), "NaN");
        r[4] = f64::INFINITY;
        assert!(write_bvh_rows(&s, 0.01, &[r]).is_err(), "inf");
        assert!(write_bvh_rows(&s, 0.01, &rows).is_ok());
    }
}
