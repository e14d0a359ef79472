//! Malformed BVH: every file in fixtures/bad gives its own error, with the right line, and
//! never a panic or an abort.
//!
//! The fixtures are built by `cases()` from one small valid clip; `fixtures_match_the_cases`
//! checks the committed files are what `cases()` builds (run it with
//! `RESEQ_WRITE_FIXTURES=1` to rewrite them).

#![allow(clippy::unwrap_used)]

use reseq_mocap::{parse_bvh, read_bvh_file, LeadIn, Limits, MocapError, ReadOptions};
use std::path::PathBuf;

fn bad_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/bad"))
}

/// A valid 3-joint clip, one line per entry (line k of the file is `base()[k - 1]`):
/// hierarchy on lines 1-20, MOTION 21, Frames 22, Frame Time 23, motion lines 24-26.
fn base() -> Vec<String> {
    [
        "HIERARCHY",
        "ROOT hips",
        "{",
        "\tOFFSET 0 0 0",
        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
        "\tJOINT knee",
        "\t{",
        "\t\tOFFSET 0 -4 0",
        "\t\tCHANNELS 3 Zrotation Xrotation Yrotation",
        "\t\tJOINT foot",
        "\t\t{",
        "\t\t\tOFFSET 0 -5 1",
        "\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation",
        "\t\t\tEnd Site",
        "\t\t\t{",
        "\t\t\t\tOFFSET 0 -1 2",
        "\t\t\t}",
        "\t\t}",
        "\t}",
        "}",
        "MOTION",
        "Frames: 3",
        "Frame Time: 0.0083333",
        "0.5 80.25 -3 0 0 0 10.125 -2.5 0.75 4 5 6",
        "0.6 80.5 -2.9 0.1 0.2 0.3 10.25 -2.25 0.5 4.5 5.5 6.5",
        "0.7 80.75 -2.8 0.2 0.4 0.6 10.5 -2 0.25 5 6 7",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect()
}

fn join(lines: &[String]) -> Vec<u8> {
    let mut s = lines.join("\n");
    s.push('\n');
    s.into_bytes()
}

/// `base()` with line `line` (1-based) replaced.
fn with_line(line: usize, text: &str) -> Vec<u8> {
    let mut l = base();
    l[line - 1] = text.to_owned();
    join(&l)
}

/// `base()` with lines from `from` (1-based) on cut off.
fn cut_from(from: usize) -> Vec<u8> {
    let mut l = base();
    l.truncate(from - 1);
    join(&l)
}

type Check = fn(&MocapError) -> bool;

/// (file name, contents, the 1-based line the error must name or 0 for none, the variant).
fn cases() -> Vec<(&'static str, Vec<u8>, usize, Check)> {
    let utf16: Vec<u8> = {
        let mut v = vec![0xFF, 0xFE];
        for u in String::from_utf8(join(&base())).unwrap().encode_utf16() {
            v.extend_from_slice(&u.to_le_bytes());
        }
        v
    };
    let utf16_no_bom: Vec<u8> = utf16[2..].to_vec();
    // Deterministic bytes that are not text (a PNG-like signature, then noise).
    let mut garbage = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A, 0x00];
    let mut x: u32 = 12345;
    for _ in 0..200 {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
        garbage.push((x >> 16) as u8);
    }
    let mut nul = base();
    nul[8] = "\t\tCHANNELS 3 Zrotation\0 Xrotation Yrotation".into();
    let mut extra_brace = base();
    extra_brace.insert(20, "}".into());
    let mut long_and_short = base();
    long_and_short[23] = "0.5 80.25 -3 0 0 0 10.125 -2.5 0.75 4 5 6 0.6".into();
    long_and_short[24] = "80.5 -2.9 0.1 0.2 0.3 10.25 -2.25 0.5 4.5 5.5 6.5".into();
    let mut blank_inside = base();
    blank_inside.insert(24, String::new());
    let mut extra_line = base();
    extra_line.push("0.7 80.75 -2.8 0.2 0.4 0.6 10.5 -2 0.25 5 6 7".into());
    let mut leaf = base();
    leaf.drain(13..17); // End Site block of foot
    let mut motion_early = base();
    motion_early.remove(19); // the root's closing brace
    vec![
        (
            "truncated_hierarchy.bvh",
            cut_from(13),
            12,
            |e| matches!(e, MocapError::TruncatedHierarchy { joint, .. } if joint == "foot"),
        ),
        ("truncated_motion.bvh", cut_from(26), 25, |e| {
            matches!(e, MocapError::TruncatedMotion { found: 2, expected: 3, .. })
        }),
        (
            "short_motion_line.bvh",
            with_line(25, "0.6 80.5 -2.9 0.1 0.2 0.3 10.25 -2.25 0.5 4.5 5.5"),
            25,
            |e| matches!(e, MocapError::WrongNumberCount { found: 11, expected: 12, .. }),
        ),
        ("long_and_short_lines.bvh", join(&long_and_short), 24, |e| {
            matches!(e, MocapError::WrongNumberCount { found: 13, expected: 12, .. })
        }),
        (
            "nan_value.bvh",
            with_line(25, "0.6 80.5 -2.9 0.1 NaN 0.3 10.25 -2.25 0.5 4.5 5.5 6.5"),
            25,
            |e| matches!(e, MocapError::NonFinite { index: 5, .. }),
        ),
        (
            "inf_value.bvh",
            with_line(26, "0.7 80.75 -2.8 0.2 0.4 0.6 10.5 -2 0.25 5 6 -inf"),
            26,
            |e| matches!(e, MocapError::NonFinite { index: 12, .. }),
        ),
        ("absurd_frames_count.bvh", with_line(22, "Frames: 1000000000000"), 22, |e| {
            matches!(e, MocapError::FramesTooLarge { .. })
        }),
        ("frames_u64_max.bvh", with_line(22, "Frames: 18446744073709551615"), 22, |e| {
            matches!(e, MocapError::FramesTooLarge { .. })
        }),
        (
            "unknown_channel.bvh",
            with_line(9, "\t\tCHANNELS 3 Zrotation Xrotation Wrotation"),
            9,
            |e| matches!(e, MocapError::UnknownChannel { name, .. } if name == "Wrotation"),
        ),
        ("empty.bvh", Vec::new(), 0, |e| matches!(e, MocapError::Empty { .. })),
        ("blank.bvh", b"\n  \r\n\t\n".to_vec(), 0, |e| matches!(e, MocapError::Empty { .. })),
        ("not_a_bvh.bvh", b"{\"json\": true}\n".to_vec(), 1, |e| {
            matches!(e, MocapError::ExpectedHierarchy { .. })
        }),
        ("nameless_root.bvh", with_line(2, "ROOT"), 2, |e| {
            matches!(e, MocapError::MissingName { keyword: "ROOT", .. })
        }),
        ("nameless_joint.bvh", with_line(10, "\t\tJOINT"), 10, |e| {
            matches!(e, MocapError::MissingName { keyword: "JOINT", .. })
        }),
        ("name_with_space.bvh", with_line(10, "\t\tJOINT left foot"), 10, |e| {
            matches!(e, MocapError::BadName { .. })
        }),
        ("brace_after_name.bvh", with_line(10, "\t\tJOINT foot {"), 10, |e| {
            matches!(e, MocapError::BadName { .. })
        }),
        ("non_ascii_name.bvh", with_line(10, "\t\tJOINT pi\u{e9}"), 10, |e| {
            matches!(e, MocapError::BadName { .. })
        }),
        ("end_without_site.bvh", with_line(14, "\t\t\tEnd"), 14, |e| {
            matches!(e, MocapError::EndWithoutSite { .. })
        }),
        (
            "leaf_without_end_site.bvh",
            join(&leaf),
            14,
            |e| matches!(e, MocapError::LeafWithoutEndSite { joint, .. } if joint == "foot"),
        ),
        ("duplicate_joint_names.bvh", with_line(10, "\t\tJOINT knee"), 10, |e| {
            matches!(e, MocapError::DuplicateJoint { first_line: 6, .. })
        }),
        (
            "channels_count_mismatch.bvh",
            with_line(9, "\t\tCHANNELS 6 Zrotation Xrotation Yrotation"),
            9,
            |e| matches!(e, MocapError::ChannelCountMismatch { declared: 6, found: 3, .. }),
        ),
        (
            "duplicate_channel.bvh",
            with_line(9, "\t\tCHANNELS 3 Zrotation Xrotation Zrotation"),
            9,
            |e| matches!(e, MocapError::DuplicateChannel { channel: "Zrotation", .. }),
        ),
        (
            "non_numeric_value.bvh",
            with_line(24, "0.5 80.25 abc 0 0 0 10.125 -2.5 0.75 4 5 6"),
            24,
            |e| matches!(e, MocapError::InvalidNumber { index: 3, .. }),
        ),
        ("non_numeric_offset.bvh", with_line(12, "\t\t\tOFFSET 0 -5 x1"), 12, |e| {
            matches!(e, MocapError::InvalidNumber { index: 3, .. })
        }),
        ("short_offset.bvh", with_line(12, "\t\t\tOFFSET 0 -5"), 12, |e| {
            matches!(e, MocapError::OffsetCount { found: 2, .. })
        }),
        ("zero_frame_time.bvh", with_line(23, "Frame Time: 0"), 23, |e| {
            matches!(e, MocapError::BadFrameTime { .. })
        }),
        ("negative_frame_time.bvh", with_line(23, "Frame Time: -0.0083333"), 23, |e| {
            matches!(e, MocapError::BadFrameTime { .. })
        }),
        (
            "comma_decimals.bvh",
            with_line(24, "0,5 80,25 -3 0 0 0 10,125 -2,5 0,75 4 5 6"),
            24,
            |e| matches!(e, MocapError::CommaDecimal { index: 1, .. }),
        ),
        ("binary_garbage.bvh", garbage, 1, |e| matches!(e, MocapError::NotUtf8 { .. })),
        ("nul_byte.bvh", join(&nul), 9, |e| matches!(e, MocapError::BinaryData { .. })),
        (
            "cr_line_endings.bvh",
            join(&base()).iter().map(|&c| if c == b'\n' { b'\r' } else { c }).collect(),
            0,
            |e| matches!(e, MocapError::CrLineEndings { .. }),
        ),
        ("utf16.bvh", utf16, 0, |e| matches!(e, MocapError::Utf16 { .. })),
        ("utf16_no_bom.bvh", utf16_no_bom, 0, |e| matches!(e, MocapError::Utf16 { .. })),
        (
            "misspelled_keyword.bvh",
            with_line(8, "\t\tOFSET 0 -4 0"),
            8,
            |e| matches!(e, MocapError::UnknownKeyword { found, .. } if found == "OFSET"),
        ),
        ("missing_motion.bvh", cut_from(21), 20, |e| matches!(e, MocapError::MissingMotion { .. })),
        ("extra_closing_brace.bvh", join(&extra_brace), 21, |e| {
            matches!(e, MocapError::MissingMotion { .. })
        }),
        (
            "motion_inside_hierarchy.bvh",
            join(&motion_early),
            20,
            |e| matches!(e, MocapError::UnclosedJoint { joint, .. } if joint == "hips"),
        ),
        ("zero_frames.bvh", with_line(22, "Frames: 0"), 22, |e| {
            matches!(e, MocapError::NoFrames { .. })
        }),
        ("blank_line_in_motion.bvh", join(&blank_inside), 25, |e| {
            matches!(e, MocapError::EmptyMotionLine { .. })
        }),
        ("extra_motion_line.bvh", join(&extra_line), 27, |e| {
            matches!(e, MocapError::ExtraMotionLines { expected: 3, .. })
        }),
    ]
}

/// Keywords and channel names respelled by `respell`, token by token (joint names, numbers
/// and spacing untouched).
fn respelled(text: &str, respell: fn(&str) -> String) -> String {
    const WORDS: [&str; 17] = [
        "HIERARCHY",
        "ROOT",
        "JOINT",
        "OFFSET",
        "CHANNELS",
        "End",
        "Site",
        "MOTION",
        "Frames:",
        "Frame",
        "Time:",
        "Xposition",
        "Yposition",
        "Zposition",
        "Xrotation",
        "Yrotation",
        "Zrotation",
    ];
    let mut out = String::with_capacity(text.len());
    let mut token = String::new();
    let flush = |token: &mut String, out: &mut String| {
        if WORDS.contains(&token.as_str()) {
            out.push_str(&respell(token));
        } else {
            out.push_str(token);
        }
        token.clear();
    };
    for c in text.chars() {
        if c.is_ascii_whitespace() {
            flush(&mut token, &mut out);
            out.push(c);
        } else {
            token.push(c);
        }
    }
    flush(&mut token, &mut out);
    out
}

fn lower(s: &str) -> String {
    s.to_ascii_lowercase()
}

fn upper(s: &str) -> String {
    s.to_ascii_uppercase()
}

/// `XrOtAtIoN`: neither case alone.
fn mixed(s: &str) -> String {
    s.chars()
        .enumerate()
        .map(|(i, c)| if i % 2 == 1 { c.to_ascii_uppercase() } else { c.to_ascii_lowercase() })
        .collect()
}

/// Blender reads keywords and channel names in any case (bvhio 1.5 only in the canonical
/// one): so do we, to the same Motion. These four lines were fixtures/bad files refused for
/// their case alone (lowercase_channel, lowercase_hierarchy, end_site_lowercase,
/// lowercase_frames).
#[test]
fn keywords_and_channels_in_any_case_read_as_the_canonical_file() {
    let keep = ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() };
    let canonical = parse_bvh(&join(&base()), "x.bvh", &keep).unwrap();
    for (line, text) in [
        (9, "\t\tCHANNELS 3 zrotation xrotation yrotation"),
        (1, "hierarchy"),
        (14, "\t\t\tEnd site"),
        (22, "frames: 3"),
        (23, "FRAME time: 0.0083333"),
        (5, "\tchannels 6 XPOSITION yposition Zposition zROTATION Yrotation xrotation"),
        (6, "\tjoint knee"),
        (8, "\t\toffset 0 -4 0"),
        (16, "\t\t\t\tOffset 0 -1 2"),
        (21, "motion"),
        (2, "Root hips"),
    ] {
        let m = parse_bvh(&with_line(line, text), "x.bvh", &keep)
            .unwrap_or_else(|e| panic!("line {line} `{text}`: {e}"));
        assert_eq!(m, canonical, "line {line} `{text}`");
    }
    // Whole files: the small clip and a fixture clip, every keyword respelled.
    let walk = std::fs::read_to_string(bad_dir().join("../walk.bvh")).unwrap();
    let base = String::from_utf8(join(&base())).unwrap();
    for text in [base.as_str(), walk.as_str()] {
        let canonical = parse_bvh(text.as_bytes(), "x.bvh", &ReadOptions::default()).unwrap();
        for respell in [lower, upper, mixed] {
            let variant = respelled(text, respell);
            assert_ne!(variant, text);
            let m = parse_bvh(variant.as_bytes(), "x.bvh", &ReadOptions::default()).unwrap();
            assert_eq!(m, canonical, "{}", &variant[..200]);
            // And what we write from it is canonical again.
            let all: Vec<usize> = (0..m.frames).collect();
            let written = reseq_mocap::write_bvh(&m, &all).unwrap();
            assert_eq!(written, reseq_mocap::write_bvh(&canonical, &all).unwrap());
        }
    }
    // Joint names keep their case: `Knee` is another joint than `knee`.
    let renamed = with_line(6, "\tJOINT Knee");
    assert_eq!(parse_bvh(&renamed, "x.bvh", &keep).unwrap().skeleton.joints[1].name, "Knee");
    // Not more lenient than Blender: `End Site` is still two words, a keyword still whole.
    let err = parse_bvh(&with_line(14, "\t\t\tendsite"), "x.bvh", &keep).unwrap_err();
    assert_eq!(
        err.to_string(),
        "x.bvh:14: unknown keyword `endsite` (expected OFFSET, CHANNELS, JOINT, End Site or })"
    );
    let err =
        parse_bvh(&with_line(9, "\t\tCHANNELS 3 Z_rotation Xrotation Yrotation"), "x.bvh", &keep)
            .unwrap_err();
    assert!(matches!(err, MocapError::UnknownChannel { line: 9, .. }), "{err:?}");
}

/// Each bad file refused for another reason than case is refused with the very same message
/// when its keywords and channel names are written in another case.
#[test]
fn bad_files_in_another_case_give_the_same_message() {
    let mut checked = 0;
    for (name, bytes, _, _) in cases() {
        let Ok(text) = std::str::from_utf8(&bytes) else { continue };
        let expected = parse_bvh(&bytes, name, &ReadOptions::default()).unwrap_err().to_string();
        for respell in [lower, upper, mixed] {
            let variant = respelled(text, respell);
            if variant == text {
                continue;
            }
            let err = match parse_bvh(variant.as_bytes(), name, &ReadOptions::default()) {
                Ok(_) => panic!("{name}: accepted in another case"),
                Err(e) => e.to_string(),
            };
            assert_eq!(err, expected, "{name}");
            checked += 1;
        }
    }
    // 34 of the files are UTF-8 text with keywords in them.
    assert!(checked >= 3 * 34, "only {checked} variants checked");
}

#[test]
fn fixtures_match_the_cases() {
    let dir = bad_dir();
    let write = std::env::var_os("RESEQ_WRITE_FIXTURES").is_some();
    if write {
        std::fs::create_dir_all(&dir).unwrap();
    }
    for (name, bytes, _, _) in cases() {
        let path = dir.join(name);
        if write {
            std::fs::write(&path, &bytes).unwrap();
        }
        let on_disk = std::fs::read(&path).unwrap_or_else(|e| {
            panic!("{}: {e} (RESEQ_WRITE_FIXTURES=1 writes it)", path.display())
        });
        assert!(on_disk == bytes, "{name} differs from what cases() builds");
    }
}

#[test]
fn the_base_clip_is_valid() {
    let m = parse_bvh(&join(&base()), "base.bvh", &ReadOptions::default()).unwrap();
    assert_eq!((m.frames, m.joint_count(), m.skeleton.channel_count()), (3, 3, 12));
    assert_eq!(m.channel_row(1)[6], 10.25);
    // No number has an exponent; one in an OFFSET, the frame time or a motion line is noted.
    assert!(!m.value_text.exponents);
    assert!(m.value_text.computed_rows.is_empty());
    for (line, text) in [
        (8, "\t\tOFFSET 0 -4E0 0"),
        (23, "Frame Time: 8.3333e-3"),
        (26, "0.7 80.75 -2.8 0.2 0.4 0.6 10.5 -2 0.25 5 6 7e+0"),
    ] {
        let m = parse_bvh(&with_line(line, text), "e.bvh", &ReadOptions::default()).unwrap();
        assert!(m.value_text.exponents, "line {line}");
    }
}

#[test]
fn each_bad_file_gives_its_error_and_line() {
    for (name, _, line, check) in cases() {
        let path = bad_dir().join(name);
        let err = match read_bvh_file(&path, &ReadOptions::default()) {
            Ok(_) => panic!("{name}: accepted"),
            Err(e) => e,
        };
        assert!(check(&err), "{name}: wrong error {err:?}");
        assert!(!err.is_io(), "{name}: {err}");
        let msg = err.to_string();
        eprintln!("{msg}");
        let prefix = if line == 0 { format!("{name}: ") } else { format!("{name}:{line}: ") };
        assert!(msg.starts_with(&prefix), "{name}: `{msg}` should start with `{prefix}`");
    }
}

#[test]
fn the_example_message() {
    let err =
        parse_bvh(&with_line(25, "1 2 3 4 5 6 7 8 9 10 11"), "16_15.bvh", &ReadOptions::default())
            .unwrap_err();
    assert_eq!(err.to_string(), "16_15.bvh:25: motion line has 11 numbers, expected 12");
}

#[test]
fn a_utf8_bom_is_skipped() {
    let mut bytes = vec![0xEF, 0xBB, 0xBF];
    bytes.extend(join(&base()));
    let with = parse_bvh(&bytes, "bom.bvh", &ReadOptions::default()).unwrap();
    let without = parse_bvh(&join(&base()), "bom.bvh", &ReadOptions::default()).unwrap();
    assert_eq!(with, without);
}

#[test]
fn crlf_and_spacing_are_accepted() {
    let text = String::from_utf8(join(&base())).unwrap();
    let crlf = text.replace('\n', " \r\n").replace("Frames: ", "Frames:\t");
    let a = parse_bvh(crlf.as_bytes(), "x.bvh", &ReadOptions::default()).unwrap();
    let b = parse_bvh(text.as_bytes(), "x.bvh", &ReadOptions::default()).unwrap();
    assert_eq!(a, b);
}

/// 10^5 nested joints, generated rather than committed (about 3 MB).
fn deep_text(levels: usize) -> String {
    let mut s = String::from(
        "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n",
    );
    for k in 1..levels {
        s.push_str(&format!(
            "JOINT j{k}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ));
    }
    s.push_str("End Site\n{\nOFFSET 0 1 0\n}\n");
    for _ in 0..levels {
        s.push_str("}\n");
    }
    s.push_str("MOTION\nFrames: 1\nFrame Time: 0.01\n");
    s.push_str(&vec!["0"; 3 * levels].join(" "));
    s.push('\n');
    s
}

#[test]
fn deep_nesting_is_refused_by_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("deep_nesting.bvh");
    std::fs::write(&path, deep_text(100_000)).unwrap();
    // Joint k's JOINT line is line 6 + 4 (k - 1); joint 256 would be 257 deep.
    let err = read_bvh_file(&path, &ReadOptions::default()).unwrap_err();
    assert!(matches!(err, MocapError::TooDeep { limit: 256, .. }), "{err:?}");
    assert!(err.to_string().starts_with("deep_nesting.bvh:1026: "), "{err}");
    // With the depth limit raised, the joint limit stops it (joint 10000 is joint k = 10000).
    let opts = ReadOptions {
        limits: Limits { max_depth: 1_000_000, ..Limits::default() },
        ..ReadOptions::default()
    };
    let err = read_bvh_file(&path, &opts).unwrap_err();
    assert!(matches!(err, MocapError::TooManyJoints { limit: 10_000, .. }), "{err:?}");
    assert!(err.to_string().starts_with(&format!("deep_nesting.bvh:{}: ", 6 + 4 * 9_999)), "{err}");
    // A deep but allowed chain reads fine (and bvh_anim agrees on it).
    let m = parse_bvh(deep_text(200).as_bytes(), "deep200.bvh", &ReadOptions::default()).unwrap();
    assert_eq!(m.joint_count(), 200);
    assert_eq!(m.skeleton.joints[199].parent, Some(198));
    assert_eq!(m.height, 200.0);
}

#[test]
fn other_limits() {
    let text = join(&base());
    let tight = |limits: Limits| ReadOptions { limits, ..ReadOptions::default() };
    let err = parse_bvh(&text, "x.bvh", &tight(Limits { max_channels: 11, ..Limits::default() }))
        .unwrap_err();
    assert!(matches!(err, MocapError::TooManyChannels { line: 13, .. }), "{err:?}");
    let err = parse_bvh(&text, "x.bvh", &tight(Limits { max_joints: 2, ..Limits::default() }))
        .unwrap_err();
    assert!(matches!(err, MocapError::TooManyJoints { line: 10, .. }), "{err:?}");
    let small = tight(Limits { max_file_bytes: 100, ..Limits::default() });
    assert!(matches!(parse_bvh(&text, "x.bvh", &small), Err(MocapError::FileTooLarge { .. })));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.bvh");
    std::fs::write(&path, &text).unwrap();
    assert!(matches!(read_bvh_file(&path, &small), Err(MocapError::FileTooLarge { .. })));
    let missing = read_bvh_file(&dir.path().join("nope.bvh"), &ReadOptions::default());
    assert!(missing.as_ref().is_err_and(MocapError::is_io), "{missing:?}");
}

#[test]
fn drop_and_keep_on_the_small_clip() {
    let text = join(&base());
    let keep = ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() };
    assert_eq!(parse_bvh(&text, "x", &keep).unwrap().frames, 3);
    let drop = ReadOptions { lead_in: LeadIn::Drop(3), ..ReadOptions::default() };
    assert!(matches!(parse_bvh(&text, "x", &drop), Err(MocapError::LeadInTooLong { .. })));
}

mod round_trip_property {
    use super::*;
    use proptest::prelude::*;
    use reseq_mocap::{write_bvh, write_bvh_rows};

    /// Finite values over many magnitudes, including -0, subnormal-sized and long decimals.
    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            -1e6f64..1e6,
            (-1.0f64..1.0, -300i32..30).prop_map(|(m, e)| m * 10f64.powi(e)),
            Just(-0.0),
            Just(0.0),
            Just(f64::MIN_POSITIVE),
            Just(5e-324),
            Just(-1e30),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]
        #[test]
        fn written_values_parse_back_bit_for_bit(rows in proptest::collection::vec(proptest::collection::vec(value(), 12), 1..6)) {
            let skeleton = parse_bvh(&join(&base()), "base.bvh", &ReadOptions::default()).unwrap().skeleton;
            let text = write_bvh_rows(&skeleton, 0.0083333, &rows).unwrap();
            let motion = text.split("Frame Time: ").nth(1).unwrap();
            prop_assert!(!motion.contains(['e', 'E']), "exponent in {}", motion);
            prop_assert!(!text.contains(" \n"));
            let keep = ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() };
            let m = parse_bvh(text.as_bytes(), "w.bvh", &keep).unwrap();
            let flat: Vec<u64> = rows.iter().flatten().map(|v| v.to_bits()).collect();
            let back: Vec<u64> = m.channels.iter().map(|v| v.to_bits()).collect();
            prop_assert_eq!(back, flat);
            // And once more through write_bvh: identical text.
            let all: Vec<usize> = (0..m.frames).collect();
            prop_assert_eq!(write_bvh(&m, &all).unwrap(), text);
        }
    }
}
