//! Writing BVH that every reader accepts (METHOD section 10).
//!
//! Numbers, one routine for the whole file ([`number`]):
//! - a copied value (every OFFSET, the frame time, each row of a source; in a post-processed
//!   Motion the rows `ValueText::computed_rows` does not mark) is printed with the shortest
//!   decimal that parses back to the same f64 (Rust's `Display`), so it reads back bit for bit;
//! - a computed value (a row post-processing made) is printed with the shortest decimal that
//!   parses back to the same f32 (Rust's f32 `Display`, at most 9 significant digits instead
//!   of 17), unless its exact f64 text is no longer. It is checked: the text parsed as f64 and
//!   rounded to f32 (what an f32 reader such as three.js's BVHLoader gets) is the value's f32,
//!   else the exact text is written. The source's own precision (CMU's `%g`, six significant
//!   digits) is not used: the f32 form is already the shortest text with the same f32, so a
//!   source-precision text is shorter only where it would change that f32 (it would round
//!   what post-processing computed to a grid the source never applied to these values);
//! - exponents only where a source used them (`ValueText::exponents`, recorded at parse
//!   time): then each value is written in the shorter of its plain and exponent forms (plain
//!   on a tie, `5.63061e-18` rather than `0.00000000000000000563061`); a source without
//!   exponents never gets one, for a reader that read it may know no other notation.

use crate::MocapError;
use reseq_artifacts::{Motion, Skeleton};
use std::collections::BTreeSet;
use std::fmt::Write as _;

fn bad(msg: String) -> MocapError {
    MocapError::Write(msg)
}

/// Shortest round-trip text of `x` in its own precision: plain, or the shorter of plain and
/// exponent forms when `exponents` (Display and LowerExp both print the shortest digits).
fn shortest<T: std::fmt::Display + std::fmt::LowerExp>(out: &mut String, x: T, exponents: bool) {
    // Writing to a String never fails.
    let start = out.len();
    let _ = write!(out, "{x}");
    if exponents {
        let mid = out.len();
        let _ = write!(out, "{x:e}");
        if out.len() - mid < mid - start {
            out.replace_range(start..mid, "");
        } else {
            out.truncate(mid);
        }
    }
}

/// The one number routine of the file (callers check finiteness first): `computed` values to
/// f32 precision, others exactly; see the module documentation.
fn number(out: &mut String, x: f64, computed: bool, exponents: bool) {
    let start = out.len();
    shortest(out, x, exponents);
    let single = x as f32;
    if !computed || !single.is_finite() {
        return;
    }
    let mid = out.len();
    shortest(out, single, exponents);
    let shorter = out.len() - mid < mid - start;
    if shorter && out[mid..].parse::<f64>().is_ok_and(|back| back as f32 == single) {
        out.replace_range(start..mid, "");
    } else {
        out.truncate(mid);
    }
}

/// An exact value (OFFSETs, the frame time).
fn num(out: &mut String, x: f64, exponents: bool) {
    number(out, x, false, exponents);
}

/// One motion line without its line break.
fn row_text(out: &mut String, row: &[f64], computed: bool, exponents: bool) {
    for (k, &v) in row.iter().enumerate() {
        if k > 0 {
            out.push(' ');
        }
        number(out, v, computed, exponents);
    }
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

fn close_joint(out: &mut String, skeleton: &Skeleton, joint: usize, depth: usize, e: bool) {
    if let Some(site) = skeleton.joints[joint].end_site {
        indent(out, depth + 1);
        out.push_str("End Site\n");
        indent(out, depth + 1);
        out.push_str("{\n");
        indent(out, depth + 2);
        out.push_str("OFFSET");
        for v in site {
            out.push(' ');
            num(out, v, e);
        }
        out.push('\n');
        indent(out, depth + 1);
        out.push_str("}\n");
    }
    indent(out, depth);
    out.push_str("}\n");
}

fn write_hierarchy(out: &mut String, skeleton: &Skeleton, exponents: bool) {
    out.push_str("HIERARCHY\n");
    let mut stack: Vec<usize> = Vec::new();
    for (i, j) in skeleton.joints.iter().enumerate() {
        while let Some(&top) = stack.last() {
            if Some(top) == j.parent {
                break;
            }
            stack.pop();
            close_joint(out, skeleton, top, stack.len(), exponents);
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
            num(out, v, exponents);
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
        close_joint(out, skeleton, top, stack.len(), exponents);
    }
}

/// The file: `rows` are (values, computed); `exponents` allows exponent notation.
fn write_all<'r>(
    skeleton: &Skeleton,
    frame_time: f64,
    exponents: bool,
    rows: impl ExactSizeIterator<Item = (&'r [f64], bool)> + Clone,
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
    for (r, (row, _)) in rows.clone().enumerate() {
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
    write_hierarchy(&mut out, skeleton, exponents);
    let _ = writeln!(out, "MOTION\nFrames: {n}");
    out.push_str("Frame Time: ");
    num(&mut out, frame_time, exponents);
    out.push('\n');
    for (row, computed) in rows {
        row_text(&mut out, row, computed, exponents);
        out.push('\n');
    }
    Ok(out)
}

/// BVH text of `motion`'s source hierarchy and the listed frames (motion frame numbers, any
/// order, repeats allowed) at the motion's frame time: each copied row exactly, each row
/// `motion.value_text` marks computed to f32 precision (see the module documentation).
pub fn write_bvh(motion: &Motion, frames: &[usize]) -> Result<String, MocapError> {
    let c = motion.skeleton.channel_count();
    if motion.channels.len() != motion.frames.saturating_mul(c) {
        return Err(bad("the motion's channel matrix does not match its frame count".into()));
    }
    if let Some(&f) = frames.iter().find(|&&f| f >= motion.frames) {
        return Err(bad(format!("frame {f} is past the motion's {} frames", motion.frames)));
    }
    let text = &motion.value_text;
    let rows = frames.iter().map(|&f| (&motion.channels[f * c..(f + 1) * c], text.is_computed(f)));
    write_all(&motion.skeleton, motion.frame_time, text.exponents, rows)
}

/// The exact length in bytes of the BVH text [`write_bvh`] writes for `motion` and `frames`
/// (frames past the motion count nothing: `write_bvh` refuses them), without building it:
/// each source row is formatted once. Building the text holds up to twice this while it
/// grows, which is what a memory budget should allow for.
pub fn bvh_bytes(motion: &Motion, frames: &[usize]) -> u128 {
    let c = motion.skeleton.channel_count();
    let exponents = motion.value_text.exponents;
    let mut head = String::new();
    write_hierarchy(&mut head, &motion.skeleton, exponents);
    let _ = writeln!(head, "MOTION\nFrames: {}", frames.len());
    head.push_str("Frame Time: ");
    num(&mut head, motion.frame_time, exponents);
    head.push('\n');
    let mut row_len: Vec<Option<u64>> = vec![None; motion.frames];
    let mut scratch = String::new();
    let mut total = head.len() as u128;
    for &f in frames {
        let Some(slot) = row_len.get_mut(f) else { continue };
        let len = *slot.get_or_insert_with(|| {
            scratch.clear();
            let row = motion.channels.get(f * c..(f + 1) * c).unwrap_or_default();
            row_text(&mut scratch, row, motion.value_text.is_computed(f), exponents);
            // The line and its line break.
            (scratch.len() + 1) as u64
        });
        total += u128::from(len);
    }
    total
}

/// BVH text of `skeleton` with the given channel rows (e.g. Euler angles from
/// [`crate::quat_to_euler`]), one row per frame in the skeleton's channel layout, every value
/// written exactly and without exponents (there is no source text whose notation to follow;
/// values meant for f32 precision go through a Motion and [`write_bvh`]).
pub fn write_bvh_rows(
    skeleton: &Skeleton,
    frame_time: f64,
    rows: &[Vec<f64>],
) -> Result<String, MocapError> {
    write_all(skeleton, frame_time, false, rows.iter().map(|r| (r.as_slice(), false)))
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

    fn text(x: f64, computed: bool, exponents: bool) -> String {
        let mut s = String::new();
        number(&mut s, x, computed, exponents);
        s
    }

    #[test]
    fn numbers_known_answers() {
        // Computed: the shortest text of the f32, exponents only when the source had them.
        assert_eq!(text(6.420180000000002, true, false), "6.42018");
        assert_eq!(text(6.420180000000002, true, true), "6.42018");
        assert_eq!(text(1.96793e-14, true, true), "1.96793e-14");
        assert_eq!(text(1.96793e-14, true, false), "0.0000000000000196793");
        assert_eq!(text(0.30000000000000004, true, false), "0.3");
        assert_eq!(text(-0.19876482068178747, true, false), "-0.19876482");
        assert_eq!(text(67.1521066674373, true, false), "67.15211");
        // The exact text when it is no longer than the f32 one (a value the source had).
        assert_eq!(text(85.3204, true, false), "85.3204");
        assert_eq!(text(1.5, true, true), "1.5");
        assert_eq!(text(-0.0, true, true), "-0");
        // Past the f32 range: the exact text.
        assert_eq!(text(1e39, true, true), "1e39");
        assert_eq!(text(-1e39, true, false), format!("-1{}", "0".repeat(39)));
        // Copied: exact, in the shorter form when exponents are allowed (plain on a tie).
        assert_eq!(text(6.420180000000002, false, false), "6.420180000000002");
        assert_eq!(text(5.63061e-18, false, true), "5.63061e-18");
        assert_eq!(text(5.63061e-18, false, false), "0.00000000000000000563061");
        assert_eq!(text(123456789.125, false, true), "123456789.125");
        assert_eq!(text(1e20, false, true), "1e20");
        assert_eq!(text(100.0, false, true), "100");
        assert_eq!(text(0.0, false, true), "0");
        assert_eq!(text(1e-7, false, true), "1e-7");
    }

    mod number_property {
        use super::text;
        use proptest::prelude::*;

        proptest! {
            #![proptest_config(ProptestConfig { cases: 4096, failure_persistence: None, ..ProptestConfig::default() })]
            #[test]
            fn computed_values_read_back_as_their_f32(bits in any::<u64>(), exponents in any::<bool>()) {
                let x = f64::from_bits(bits);
                prop_assume!(x.is_finite());
                let exact = text(x, false, exponents);
                let short = text(x, true, exponents);
                prop_assert!(short.len() <= exact.len(), "{} longer than {}", short, exact);
                prop_assert!(exponents || !short.contains('e'), "{}", short);
                prop_assert!(exponents || !exact.contains('e'), "{}", exact);
                let back: f64 = short.parse().unwrap();
                if (x as f32).is_finite() {
                    prop_assert_eq!((back as f32).to_bits(), (x as f32).to_bits(), "{} from {}", short, x);
                } else {
                    prop_assert_eq!(back.to_bits(), x.to_bits());
                }
                // Copied values come back bit for bit, in either notation.
                prop_assert_eq!(exact.parse::<f64>().unwrap().to_bits(), x.to_bits());
            }
        }
    }

    /// A parsed clip whose source used exponents, with rows 1 and 3 marked computed and
    /// given values of 17 significant digits.
    fn computed_motion() -> Motion {
        let mut rows = vec![vec![0.25; 15], vec![-1e-7; 15], vec![123456.5; 15], vec![2.5; 15]];
        rows[0][7] = 5.63061e-18;
        let text = write_bvh_rows(&skeleton(), 0.0083333, &rows).unwrap();
        // write_bvh_rows writes no exponent; give the source one.
        let text = text.replace("0.00000000000000000563061", "5.63061e-18");
        let keep = crate::ReadOptions { lead_in: crate::LeadIn::Keep, ..Default::default() };
        let mut m = crate::parse_bvh(text.as_bytes(), "x.bvh", &keep).unwrap();
        assert!(m.value_text.exponents);
        let c = m.skeleton.channel_count();
        for f in [1, 3] {
            for (k, v) in m.channels[f * c..(f + 1) * c].iter_mut().enumerate() {
                *v = 6.420180000000002 * (k as f64 - 7.0) + 1.96793e-14;
            }
        }
        m.value_text.computed_rows = vec![false, true, false, true];
        m
    }

    #[test]
    fn copied_rows_exact_computed_rows_to_f32() {
        let m = computed_motion();
        let frames = [3, 0, 1, 1, 2, 0];
        let written = write_bvh(&m, &frames).unwrap();
        assert_eq!(bvh_bytes(&m, &frames), written.len() as u128);
        assert!(written.contains(" 5.63061e-18 "), "{written}");
        assert!(written.contains(" 6.42018 "), "{written}");
        assert!(!written.contains("6.420180000000002"), "{written}");
        let keep = crate::ReadOptions { lead_in: crate::LeadIn::Keep, ..Default::default() };
        let back = crate::parse_bvh(written.as_bytes(), "w.bvh", &keep).unwrap();
        for (t, &f) in frames.iter().enumerate() {
            let (ours, theirs) = (back.channel_row(t), m.channel_row(f));
            if m.value_text.is_computed(f) {
                for (a, b) in ours.iter().zip(theirs) {
                    assert_eq!((*a as f32).to_bits(), (*b as f32).to_bits(), "frame {f}");
                }
                assert_ne!(ours, theirs, "frame {f}: written to f32 precision");
            } else {
                let bits = |r: &[f64]| r.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(ours), bits(theirs), "frame {f}: a copy, bit for bit");
            }
        }
        // The same motion from a source without exponents gets none.
        let mut plain = m.clone();
        plain.value_text.exponents = false;
        let written = write_bvh(&plain, &frames).unwrap();
        let motion = written.split("Frame Time: ").nth(1).unwrap();
        assert!(!motion.contains('e'), "{motion}");
        assert!(motion.contains(" 0.0000000000000196793 "), "{motion}");
        assert_eq!(bvh_bytes(&plain, &frames), written.len() as u128);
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
