//! Each user-facing error message read through the `reseq` binary (issue 13: "every
//! user-facing error message has a test that reads it"; tests/messages.rs checks that every
//! template in the sources is read somewhere). Each case asserts the exit status (2 for bad
//! input and usage, 1 for I/O and internal failures, as README's "Exit status" says), the
//! message's words with the file (and line) it blames, and that no output was left behind.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::path::Path;

/// A valid 3-joint clip (line k of the file is `BASE[k - 1]`): hierarchy on lines 1-20,
/// MOTION 21, Frames 22, Frame Time 23, motion lines 24-26.
const BASE: &[&str] = &[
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
];

/// `BASE` with each (1-based line, text) replaced; a text may hold several lines, and an
/// empty text removes the line.
fn edited(edits: &[(usize, &str)]) -> String {
    let mut lines: Vec<Option<String>> = BASE.iter().map(|l| Some((*l).to_string())).collect();
    for (line, text) in edits {
        lines[line - 1] = (!text.is_empty()).then(|| (*text).to_string());
    }
    lines.into_iter().flatten().collect::<Vec<_>>().join("\n") + "\n"
}

/// Exit 2, no panic, every word in `must` and no `out` left (see common::assert_bad_input).
fn refused(o: &std::process::Output, out: &Path, must: &[&str]) {
    assert_bad_input(o, out, must);
}

// ---------- BVH text ----------

/// BVH texts each refused with its message and line, through `reseq parse`.
#[test]
fn bvh_text_errors_name_file_line_and_problem() {
    let cases: &[(&[(usize, &str)], &[&str], usize, &str)] = &[
        (&[(20, "}\nROOT other")], &[], 21, "second ROOT: a BVH file holds one skeleton"),
        (&[(3, "x")], &[], 3, "expected `{` on a line of its own, found `x`"),
        (&[(4, "")], &[], 2, "joint `hips` has no OFFSET"),
        (&[(4, "\tOFFSET 0 0 0\n\tOFFSET 0 0 0")], &[], 5, "second OFFSET in joint `hips`"),
        (&[(9, "\t\tCHANNELS x Zrotation")], &[], 9, "`CHANNELS` needs a channel count, found `x`"),
        (
            &[(17, "\t\t\t}\n\t\t\tJOINT toe")],
            &[],
            18,
            "joint `foot` has both an End Site and child joints",
        ),
        (&[], &["--max-joints", "2"], 10, "more than 2 joints"),
        (&[], &["--max-depth", "1"], 6, "hierarchy nested more than 1 joints deep"),
        (&[], &["--max-channels", "5"], 5, "more than 5 channels"),
        (
            &[(5, "\tCHANNELS 0"), (9, "\t\tCHANNELS 0"), (13, "\t\t\tCHANNELS 0")],
            &[],
            20,
            "the skeleton has no channels, so there is no motion",
        ),
        (&[(22, "Frames 3")], &[], 22, "expected `Frames: <count>`, found `Frames 3`"),
        (&[(23, "Time: 0.1")], &[], 23, "expected `Frame Time: <seconds>`, found `Time: 0.1`"),
    ];
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("x.bvh");
    let out = dir.path().join("m.art");
    for (edits, flags, line, words) in cases {
        std::fs::write(&clip, edited(edits)).unwrap();
        let mut args = vec!["parse", s(&clip), "-o", s(&out)];
        args.extend(*flags);
        let at = format!("x.bvh:{line}: ");
        refused(&reseq(&args), &out, &[&at, words]);
    }
    // The limit messages say which flag raises them.
    std::fs::write(&clip, edited(&[])).unwrap();
    let o = reseq(&["parse", s(&clip), "--max-joints", "2", "-o", s(&out)]);
    refused(&o, &out, &["(raise the limit with --max-joints)"]);
}

/// Whole-clip problems name the file (no line).
#[test]
fn bvh_clip_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("x.bvh");
    let out = dir.path().join("m.art");
    std::fs::write(&clip, edited(&[])).unwrap();
    let o = reseq(&["parse", s(&clip), "--lead-in", "5", "-o", s(&out)]);
    refused(&o, &out, &["x.bvh: cannot drop 5 lead-in frames from a clip of 3"]);
    std::fs::write(
        &clip,
        edited(&[(8, "\t\tOFFSET 0 0 0"), (12, "\t\t\tOFFSET 0 0 0"), (16, "\t\t\t\tOFFSET 0 0 0")]),
    )
    .unwrap();
    let o = reseq(&["parse", s(&clip), "-o", s(&out)]);
    refused(
        &o,
        &out,
        &["x.bvh: rest-pose height 0 is not positive (the skeleton is flat along its up axis, y)"],
    );
}

/// Every malformed clip in fixtures/bad, through `reseq parse`: its file, line and words.
#[test]
fn bad_fixture_clips_give_their_messages() {
    let cases: &[(&str, &str)] = &[
        ("absurd_frames_count.bvh:22: ", "cannot fit: the rest of the file is 142 bytes and each frame of 12 channels needs at least 24"),
        ("binary_garbage.bvh:1: ", "not UTF-8 text (binary data or another encoding)"),
        ("blank.bvh: ", "file is empty"),
        ("blank_line_in_motion.bvh:25: ", "empty line inside the motion data"),
        ("brace_after_name.bvh:10: ", "joint name `foot {` has a space in it"),
        ("channels_count_mismatch.bvh:9: ", "`CHANNELS 6` is followed by 3 channel names"),
        ("comma_decimals.bvh:24: ", "`0,5` (number 1 on the line) uses a comma; BVH numbers use `.` as the decimal point and spaces between numbers"),
        ("cr_line_endings.bvh: ", "lines end in a bare carriage return (old Mac style); BVH lines end in LF or CRLF"),
        ("duplicate_channel.bvh:9: ", "channel Zrotation is listed twice for joint `knee`"),
        ("duplicate_joint_names.bvh:10: ", "joint name `knee` is already used on line 6"),
        ("empty.bvh: ", "file is empty"),
        ("end_without_site.bvh:14: ", "`End` must be followed by `Site` (`End Site`)"),
        ("extra_closing_brace.bvh:21: ", "expected `MOTION` after the hierarchy, found `}`"),
        ("extra_motion_line.bvh:27: ", "more motion lines than the 3 that `Frames:` announces"),
        ("inf_value.bvh:26: ", "`-inf` (number 12 on the line) is not finite"),
        ("leaf_without_end_site.bvh:14: ", "joint `foot` has no child joints and no End Site"),
        ("long_and_short_lines.bvh:24: ", "motion line has 13 numbers, expected 12"),
        ("missing_motion.bvh:20: ", "expected `MOTION` after the hierarchy, found the end of the file"),
        ("misspelled_keyword.bvh:8: ", "unknown keyword `OFSET` (expected OFFSET, CHANNELS, JOINT, End Site or })"),
        ("motion_inside_hierarchy.bvh:20: ", "`MOTION` inside the hierarchy: joint `hips` is not closed by `}`"),
        ("nameless_joint.bvh:10: ", "`JOINT` without a joint name"),
        ("non_ascii_name.bvh:10: ", "joint name `pié` is not ASCII"),
        ("non_numeric_value.bvh:24: ", "`abc` (number 3 on the line) is not a number"),
        ("negative_frame_time.bvh:23: ", "frame time `-0.0083333` is not a number of seconds from 0.000001 to 3600"),
        ("not_a_bvh.bvh:1: ", "expected `HIERARCHY` alone on the first line, found `{\"json\": true}`"),
        ("nul_byte.bvh:9: ", "binary data (a NUL byte) in the text"),
        ("short_offset.bvh:12: ", "OFFSET needs exactly 3 numbers, found 2"),
        ("truncated_hierarchy.bvh:12: ", "file ends inside the hierarchy (joint `foot` is not closed by `}`)"),
        ("truncated_motion.bvh:25: ", "file ends after 2 motion lines, `Frames:` says 3"),
        ("unknown_channel.bvh:9: ", "unknown channel `Wrotation` (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation, in any case)"),
        ("utf16.bvh: ", "file is UTF-16 text; BVH must be ASCII/UTF-8 (re-save it as UTF-8)"),
        ("zero_frames.bvh:22: ", "`Frames: 0`: the clip has no frames"),
    ];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.art");
    for (at, words) in cases {
        let name = at.split(':').next().unwrap();
        let clip = repo().join("fixtures/bad").join(name);
        refused(&reseq(&["parse", s(&clip), "-o", s(&out)]), &out, &[at, words]);
    }
}

/// Clips of two skeletons are not one frame set.
#[test]
fn clips_of_different_skeletons_do_not_concatenate() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.art");
    let o = reseq(&["parse", &fixture("walk.bvh"), &fixture("hinge.bvh"), "-o", s(&out)]);
    refused(&o, &out, &["cannot concatenate", "hinge.bvh with", "walk.bvh: joint `"]);
}

// ---------- artifacts ----------

/// Every broken artifact in fixtures/bad, given to a stage that reads a motion artifact.
#[test]
fn bad_fixture_artifacts_give_their_messages() {
    let cases: &[(&str, &str)] = &[
        ("artifact_empty.art", "not a reseq artifact (the file does not start with reseq's magic bytes)"),
        ("artifact_inconsistent_shapes.art", "inconsistent motion payload: channel matrix has 27 values, expected 36"),
        ("artifact_length_prefix_2_pow_60.art", "cannot decode the contents: a length inside the contents"),
        ("artifact_newer_version.art", "written in artifact format version 3, newer than the version 2 this reseq reads; re-run the stage with this reseq or upgrade it"),
        ("artifact_of_another_kind.art", "holds a tangent artifact, expected a motion artifact"),
        ("artifact_one_flipped_byte.art", "corrupted: the checksum does not match the contents"),
        ("artifact_truncated.art", "truncated: 348 bytes, the envelope announces 696"),
        ("artifact_unknown_kind.art", "unknown artifact kind code 200"),
    ];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.art");
    for (name, words) in cases {
        let art = repo().join("fixtures/bad").join(name);
        let at = format!("{name}: ");
        refused(&reseq(&["tangent", s(&art), "-o", s(&out)]), &out, &[&at, words]);
    }
}
