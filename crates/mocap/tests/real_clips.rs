//! Every real clip in ../shared/mocap/cmu/bvh: frame and channel counts from the README's
//! table, the lead-in counts METHOD section 1 states, and exact round trips through the writer.

#![allow(clippy::unwrap_used)]

use reseq_artifacts::Channel;
use reseq_mocap::{concat, parse_bvh, read_bvh_file, write_bvh, LeadIn, MocapError, ReadOptions};
use std::path::PathBuf;

fn shared() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/mocap"));
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("RESEQ_REQUIRE_SHARED").is_some() {
        panic!("../shared/mocap not found at {} and RESEQ_REQUIRE_SHARED is set", dir.display());
    }
    eprintln!("SKIP: ../shared/mocap not found (set RESEQ_REQUIRE_SHARED=1 to make this an error)");
    None
}

/// From ../shared/mocap/README.md: file, `Frames:`, joints.
const TABLE: [(&str, usize, usize); 32] = [
    ("02_01.bvh", 344, 43),
    ("05_01.bvh", 599, 43),
    ("05_14.bvh", 643, 43),
    ("05_20.bvh", 1096, 43),
    ("07_01.bvh", 317, 43),
    ("07_02.bvh", 330, 43),
    ("07_03.bvh", 416, 43),
    ("07_04.bvh", 450, 43),
    ("07_05.bvh", 518, 43),
    ("07_06.bvh", 418, 43),
    ("07_07.bvh", 380, 43),
    ("07_08.bvh", 363, 43),
    ("07_09.bvh", 307, 43),
    ("07_10.bvh", 302, 43),
    ("07_11.bvh", 316, 43),
    ("09_01.bvh", 149, 43),
    ("09_02.bvh", 131, 43),
    ("09_03.bvh", 129, 43),
    ("09_04.bvh", 138, 43),
    ("09_05.bvh", 144, 43),
    ("09_06.bvh", 142, 43),
    ("09_07.bvh", 139, 43),
    ("09_08.bvh", 129, 43),
    ("09_11.bvh", 166, 43),
    ("14_08.bvh", 2626, 43),
    ("16_15.bvh", 472, 43),
    ("16_36.bvh", 190, 43),
    ("60_01.bvh", 2243, 43),
    ("05_20_mb.bvh", 1096, 31),
    ("94_01_max.bvh", 3602, 31),
    ("131_01_max.bvh", 994, 31),
    ("16_15_imusim.bvh", 471, 29),
];

/// The lead-in METHOD section 1 states for a file.
fn expected_lead_in(name: &str) -> &'static [usize] {
    if name == "60_01.bvh" {
        &[8]
    } else if name.ends_with("_mb.bvh") {
        &[1]
    } else if name.ends_with("_max.bvh") || name.ends_with("_imusim.bvh") {
        &[0]
    } else {
        &[4, 5]
    }
}

/// The numbers on the first motion line, read straight off the text (independent of the
/// parser): the frame after `Frame Time:`, plus the text of line `frame` of the motion.
fn motion_line(text: &str, frame: usize) -> Vec<f64> {
    let mut lines = text.lines().skip_while(|l| !l.trim_start().starts_with("Frame Time:"));
    lines.next();
    lines.nth(frame).unwrap().split_whitespace().map(|t| t.parse::<f64>().unwrap()).collect()
}

#[test]
fn every_clip_parses_with_the_documented_counts_and_lead_in() {
    let Some(dir) = shared() else { return };
    let bvh = dir.join("cmu/bvh");
    let mut seen = 0;
    for (name, frames, joints) in TABLE {
        let path = bvh.join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let m =
            read_bvh_file(&path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let dropped = m.lead_in_dropped[0];
        assert!(expected_lead_in(name).contains(&dropped), "{name}: lead-in {dropped}");
        assert_eq!(m.frames, frames - dropped, "{name}");
        assert_eq!(m.joint_count(), joints, "{name}");
        // Root 6 channels, every other joint 3.
        assert_eq!(m.skeleton.channel_count(), 6 + 3 * (joints - 1), "{name}");
        let first = motion_line(&text, dropped);
        assert_eq!(first.len(), m.skeleton.channel_count(), "{name}");
        assert_eq!(m.channel_row(0), &first[..], "{name}: first kept frame");
        let last = motion_line(&text, frames - 1);
        assert_eq!(m.channel_row(m.frames - 1), &last[..], "{name}: last frame");
        assert_eq!(m.source_frames[0], dropped);
        assert_eq!(m.sources, vec![name.to_owned()]);
        assert_eq!(m.clip_starts, vec![0]);
        let expected_time = if name.ends_with("_mb.bvh") || name.ends_with("_max.bvh") {
            0.0083333
        } else {
            0.00833333
        };
        assert_eq!(m.frame_time, expected_time, "{name}");
        assert!(m.height > 0.0);
        // Root position channels are the first three values.
        assert_eq!(m.root_positions[0], [first[0], first[1], first[2]], "{name}");
        for q in &m.rotations {
            assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-9);
        }
        let k = m.joint_count();
        for f in 1..m.frames {
            for j in 0..k {
                let (a, b) = (m.rotation(f - 1, j), m.rotation(f, j));
                let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
                assert!(dot >= 0.0, "{name}: sign flip at frame {f} joint {j}");
            }
        }
        seen += 1;
    }
    assert_eq!(seen, 32);
}

#[test]
fn keep_and_drop_and_orders() {
    let Some(dir) = shared() else { return };
    let bvh = dir.join("cmu/bvh");
    let keep = ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() };
    let drop3 = ReadOptions { lead_in: LeadIn::Drop(3), ..ReadOptions::default() };
    for name in ["16_15.bvh", "05_20_mb.bvh", "131_01_max.bvh"] {
        let frames = TABLE.iter().find(|t| t.0 == name).unwrap().1;
        let m = read_bvh_file(&bvh.join(name), &keep).unwrap();
        assert_eq!((m.frames, m.lead_in_dropped.clone()), (frames, vec![0]), "{name}");
        let m = read_bvh_file(&bvh.join(name), &drop3).unwrap();
        assert_eq!((m.frames, m.lead_in_dropped.clone()), (frames - 3, vec![3]), "{name}");
        assert_eq!(m.source_frames[0], 3);
    }
    // 94_01_max mixes rotation orders between joints, and each joint keeps its own.
    let m = read_bvh_file(&bvh.join("94_01_max.bvh"), &ReadOptions::default()).unwrap();
    use Channel::{Xrotation as X, Yrotation as Y, Zrotation as Z};
    let orders: Vec<_> = m.skeleton.joints.iter().filter_map(reseq_mocap::rotation_order).collect();
    assert!(orders.contains(&[Z, Y, X]) && orders.contains(&[Z, X, Y]));
    // A joint's quaternion is its own channels in its own order.
    let offsets = m.skeleton.channel_offsets();
    for (j, joint) in m.skeleton.joints.iter().enumerate() {
        let order = reseq_mocap::rotation_order(joint).unwrap();
        let at = offsets[j] + joint.channels.len() - 3;
        let row = m.channel_row(10);
        let q = reseq_mocap::euler_to_quat(order, [row[at], row[at + 1], row[at + 2]]);
        let r = m.rotation(10, j);
        let dot: f64 = q.iter().zip(&r).map(|(a, b)| a * b).sum();
        assert!(dot.abs() > 1.0 - 1e-12, "joint {}", joint.name);
    }
    // every 4 and a frame time override.
    let opts = ReadOptions { every: 4, frame_time: Some(1.0 / 60.0), ..ReadOptions::default() };
    let m = read_bvh_file(&bvh.join("60_01.bvh"), &opts).unwrap();
    assert_eq!(m.lead_in_dropped, vec![8]);
    assert_eq!(m.frames, (2243usize - 8).div_ceil(4));
    assert_eq!(m.source_frames[1], 12);
    assert!((m.frame_time - 4.0 / 60.0).abs() < 1e-15);
}

#[test]
fn concat_of_subject_07_walks() {
    let Some(dir) = shared() else { return };
    let bvh = dir.join("cmu/bvh");
    let read = |n: &str| read_bvh_file(&bvh.join(n), &ReadOptions::default()).unwrap();
    let (a, b) = (read("07_01.bvh"), read("07_02.bvh"));
    let c = concat(vec![a.clone(), b.clone()]).unwrap();
    assert_eq!(c.frames, a.frames + b.frames);
    assert_eq!(c.clip_starts, vec![0, a.frames]);
    assert_eq!(c.channel_row(a.frames), b.channel_row(0));
    assert_eq!(c.lead_in_dropped, vec![a.lead_in_dropped[0], b.lead_in_dropped[0]]);
    // A different skeleton is refused.
    let other = read("05_20_mb.bvh");
    assert!(matches!(concat(vec![a, other]), Err(MocapError::ConcatMismatch { .. })));
}

/// What section 10 asks of written text; a number has an exponent only when the source's
/// text used them (`exponents`) and that form is shorter than the plain one.
fn check_written(name: &str, text: &str, frames: usize, exponents: bool) {
    assert!(text.starts_with("HIERARCHY\n"), "{name}");
    assert!(text.ends_with('\n') && !text.ends_with("\n\n"), "{name}");
    assert!(!text.contains('\r'), "{name}");
    assert_eq!(text.matches("ROOT ").count(), 1, "{name}");
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        assert!(!l.ends_with(' ') && !l.ends_with('\t'), "{name}:{}: trailing space", i + 1);
        // No keyword or channel name has digits before `e`.
        for tok in l.split_whitespace() {
            if tok.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '.') {
                let v = tok.parse::<f64>().unwrap();
                assert!(v.is_finite());
                if tok.contains(['e', 'E']) {
                    assert!(exponents, "{name}:{}: `{tok}` from a source without exponents", i + 1);
                    assert!(tok.len() < format!("{v}").len(), "{name}:{}: `{tok}`", i + 1);
                }
            }
        }
    }
    let at = lines.iter().position(|l| *l == "MOTION").unwrap();
    assert_eq!(lines[at + 1], format!("Frames: {frames}"));
    assert!(lines[at + 2].starts_with("Frame Time: "));
    assert_eq!(lines.len() - (at + 3), frames, "{name}: Frames equals the motion lines");
}

#[test]
fn round_trip_is_exact_on_every_clip() {
    let Some(dir) = shared() else { return };
    let bvh = dir.join("cmu/bvh");
    let keep = ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() };
    for (name, frames, _) in TABLE {
        let m = read_bvh_file(&bvh.join(name), &keep).unwrap();
        let all: Vec<usize> = (0..m.frames).collect();
        let text = write_bvh(&m, &all).unwrap();
        check_written(name, &text, frames, m.value_text.exponents);
        let back = parse_bvh(text.as_bytes(), name, &keep).unwrap();
        assert_eq!(back.skeleton, m.skeleton, "{name}");
        assert_eq!(back.frame_time, m.frame_time, "{name}");
        assert_eq!(back.frames, m.frames);
        let same = back.channels.iter().zip(&m.channels).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{name}: channel values changed in the round trip");
        // The written file also reproduces the lead-in detection.
        let auto = parse_bvh(text.as_bytes(), name, &ReadOptions::default()).unwrap();
        assert!(expected_lead_in(name).contains(&auto.lead_in_dropped[0]));
    }
    // Chosen frames, out of order with repeats, copy their source rows.
    let m = read_bvh_file(&bvh.join("09_01.bvh"), &ReadOptions::default()).unwrap();
    let pick = [5, 4, 4, 100, 0, m.frames - 1];
    let text = write_bvh(&m, &pick).unwrap();
    check_written("09_01 subset", &text, pick.len(), m.value_text.exponents);
    let back = parse_bvh(
        text.as_bytes(),
        "subset",
        &ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() },
    )
    .unwrap();
    for (i, &f) in pick.iter().enumerate() {
        assert_eq!(back.channel_row(i), m.channel_row(f));
    }
    assert!(write_bvh(&m, &[m.frames]).is_err());
    assert!(write_bvh(&m, &[]).is_err());
}
