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

/// One BVH case: (line, replacement) edits of the fixture, extra flags, the line the
/// message names, and its words.
type BvhCase<'a> = (&'a [(usize, &'a str)], &'a [&'a str], usize, &'a str);

/// BVH texts each refused with its message and line, through `reseq parse`.
#[test]
fn bvh_text_errors_name_file_line_and_problem() {
    let cases: &[BvhCase] = &[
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
        edited(&[
            (8, "\t\tOFFSET 0 0 0"),
            (12, "\t\t\tOFFSET 0 0 0"),
            (16, "\t\t\t\tOFFSET 0 0 0"),
        ]),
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

/// Artifacts crafted from a valid motion.art (another format version, a byte too many, a
/// header of another kind under a valid checksum, an envelope announcing a terabyte), each
/// given to a stage that reads a motion artifact: exit 2, the file and the words.
#[test]
fn crafted_artifacts_give_their_messages() {
    let dir = tempfile::tempdir().unwrap();
    let motion = dir.path().join("motion.art");
    assert_ok(&reseq(&["parse", &fixture("walk.bvh"), "-o", s(&motion)]));
    let bytes = std::fs::read(&motion).unwrap();
    let version = reseq_artifacts::FORMAT_VERSION;
    // magic (8) | version (4) | kind (1) | body length (8) | body | blake3 (32)
    let (prefix, digest) = (21, 32);
    let seal = |mut b: Vec<u8>| {
        b.truncate(b.len() - digest);
        let hash = *blake3::hash(&b).as_bytes();
        b.extend_from_slice(&hash);
        b
    };
    let mut older = bytes.clone();
    older[8..12].copy_from_slice(&(version - 1).to_le_bytes());
    let mut longer = bytes.clone();
    longer.push(b'\n');
    let mut mismatched = bytes.clone();
    assert_eq!(mismatched[prefix], 0, "the header's kind comes first: Motion, serde variant 0");
    mismatched[prefix] = 1; // Tangent
    let mismatched = seal(mismatched);
    let mut huge = bytes[..prefix].to_vec();
    huge[13..21].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let older_words = format!(
        "older.art: written in artifact format version {}, which this reseq no longer reads (it \
         reads version {version}); re-run the stage with this reseq",
        version - 1
    );
    let longer_words =
        format!("longer.art: longer than the {} bytes its envelope announces", bytes.len());
    let cases: &[(&str, Vec<u8>, &str)] = &[
        ("older.art", older, &older_words),
        ("longer.art", longer, &longer_words),
        (
            "mismatched.art",
            mismatched,
            "mismatched.art: the header inside says it holds a tangent artifact, but the \
             envelope says a motion artifact",
        ),
        (
            "huge.art",
            huge,
            "huge.art: the envelope announces 1099511627829 bytes, over the 17179869184-byte \
             limit for artifacts",
        ),
    ];
    let out = dir.path().join("t.art");
    for (name, crafted, words) in cases {
        let art = dir.path().join(name);
        std::fs::write(&art, crafted).unwrap();
        refused(&reseq(&["tangent", s(&art), "-o", s(&out)]), &out, &[words]);
        // inspect reads the header alone, through the same checks.
        let o = reseq(&["inspect", s(&art)]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(words), "{words}: {}", text(&o));
    }
}

// ---------- flags and the request ----------

/// `reseq run walk.bvh --start 200 --end 40 FLAGS -o DIR`.
fn run_with(dir: &Path, flags: &[&str]) -> (std::process::Output, std::path::PathBuf) {
    let out = dir.join("run");
    let walk = fixture("walk.bvh");
    let mut args = vec!["run", &walk, "--start", "200", "--end", "40"];
    args.extend(flags);
    args.extend(["-o", s(&out)]);
    (reseq(&args), out)
}

/// Each out-of-range setting names its flag and the rule; negative values given as a
/// separate word (`--c-ctn -1`) reach the same check as `--c-ctn=-1`.
#[test]
fn out_of_range_flags_name_the_flag_and_the_rule() {
    let cases: &[(&[&str], &str)] = &[
        (&["--frame-time", "-1"], "--frame-time must be a number of seconds from 0.000001 to 3600, not -1"),
        (&["--every", "0"], "--every must be at least 1, not 0"),
        (&["--velocity-weight", "-1"], "--velocity-weight must be a finite number >= 0, not -1"),
        (&["--c-ctn", "-1"], "--c-ctn must be a positive finite number, not -1"),
        (&["--c-atn=0"], "--c-atn must be a positive finite number, not 0"),
        (&["--tvwin", "0"], "--tvwin must be at least 1, not 0"),
        (&["--landmarks", "0"], "--landmarks must be at least 1, not 0"),
        (&["--jump-cost", "-1"], "--jump-cost must be a finite number >= 0, not -1"),
        (&["--threshold", "-1"], "--threshold must be a finite number >= 0, not -1"),
        (&["--penalty=inf"], "--penalty must be a finite number >= 0, not inf"),
        (&["--seconds", "-1"], "--seconds must be a finite number of seconds > 0, not -1"),
        (&["--blend-window", "-1"], "--blend-window must be a finite number >= 0, not -1"),
        (&["--frames", "0"], "--frames must be at least 1, not 0"),
        (&["--threads", "0"], "--threads must be at least 1"),
        (&["--landmarks", "100000"], "--landmarks 100000 is more than the 360 frames of the motion"),
        (&["--every", "1000"], "the motion has 1 frame(s) after the lead-in is dropped and --every is applied; re-sequencing needs at least 2 (try --lead-in keep, or a smaller --every)"),
        (&["--max-memory", "1000"], "but the memory budget is 1000 bytes: raise it with --max-memory (bytes, or 4G, 512M), or use fewer frames (--every N when parsing, or a shorter clip)"),
        (&["--max-file-bytes", "10"], "walk.bvh: 161027 bytes is over the 10-byte limit for an input file (raise the limit with --max-file-bytes)"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (flags, words) in cases {
        let (o, out) = run_with(dir.path(), flags);
        refused(&o, &out, &[words]);
    }
    // A threshold that admits no transition of the walk (0 is not tried: it hangs the
    // planner, see the report of issue 13's message tests).
    let (o, out) = run_with(dir.path(), &["--threshold", "0.01"]);
    refused(
        &o,
        &out,
        &["sequence stage: motion-graph playback found no usable cycle of transitions (window distance at most 0.05 source steps, with the dwell): raise --threshold, or use --playback forward"],
    );
    // A negative count is no flag clap knows; the message says what counts are.
    let (o, out) = run_with(dir.path(), &["--every", "-1"]);
    refused(&o, &out, &["unexpected `-1`: reseq's counts, sizes and frame numbers are 0 or more"]);
    // A frame number past the clip names the flag and the range.
    let walk = fixture("walk.bvh");
    let out = dir.path().join("run");
    let o = reseq(&["run", &walk, "--start", "2000", "--end", "40", "-o", s(&out)]);
    refused(
        &o,
        &out,
        &["--start 2000 is out of range: the motion has 360 frames (0..=359, counted after the lead-in)"],
    );
}

/// Requests the planner cannot meet or hold: a length no path has, a plan too large, a plan
/// over the memory budget, jump costs that overflow the path's cost (exit 2, nothing left).
#[test]
fn requests_the_planner_cannot_meet_say_what_to_change() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--frames", "3"],
            &["sequence stage: no path of 3 frames (within 2%) from frame 200 to frame 40 through the motion graph; try another length, or a larger --threshold"],
        ),
        (
            &["--frames", "100000000"],
            &["sequence stage: 100000000 frames over ", " decision frames is too large a plan; ask for fewer frames"],
        ),
        (
            // One thread: the stages' scratch (per thread) then fits in the budget on any
            // machine, and the planner's tables do not.
            &["--frames", "20000", "--max-memory", "60M", "--threads", "1"],
            &[
                "sequence stage: planning 20000 frames over ",
                " decision frames needs about ",
                " bytes left of the memory budget: raise --max-memory, or ask for fewer frames",
            ],
        ),
        (
            &["--playback", "forward", "--jump-cost", "1e308", "--via", "100"],
            &["sequence stage: the path cost is not finite: its transitions at a jump cost of 1e308 each add up past the largest floating-point number; give a smaller --jump-cost"],
        ),
    ];
    for (flags, words) in cases {
        let (o, out) = run_with(dir.path(), flags);
        refused(&o, &out, words);
    }
}

/// Each malformed `--joint-map` says what is wrong with it, after the flag and the form.
#[test]
fn a_malformed_joint_map_says_what_is_wrong() {
    let usage = "invalid value '{map}' for '--joint-map <JOINT_MAP>': a joint map is \
                 `hips=L,R knees=L,R shoulders=L,R elbows=L,R` (joint names, left then right)";
    let cases: &[(&str, &str)] = &[
        ("hips", "; `hips` has no `=`"),
        ("hips=a,b knees=a,b shoulders=a,b elbows=a,b feet=a,b", "; unknown role `feet`"),
        ("hips=a knees=a,b shoulders=a,b elbows=a,b", "; `hips=a` must name two joints, `L,R`"),
        ("hips=a,b hips=a,b shoulders=a,b elbows=a,b", "; `hips` is given twice"),
        ("hips=a,b shoulders=a,b elbows=a,b", "; `knees` is missing"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (map, words) in cases {
        let (o, out) = run_with(dir.path(), &["--metric", "lee", "--joint-map", map]);
        refused(&o, &out, &[&usage.replace("{map}", map), words]);
    }
}

/// The Lee metric on a skeleton that no naming profile knows asks for a joint map.
#[test]
fn lee_on_an_unknown_skeleton_asks_for_a_joint_map() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("x.bvh");
    std::fs::write(&clip, edited(&[])).unwrap();
    let out = dir.path().join("run");
    let o =
        reseq(&["run", s(&clip), "--start", "0", "--end", "2", "--metric", "lee", "-o", s(&out)]);
    refused(
        &o,
        &out,
        &[
            "the skeleton matches none of the joint naming profiles (",
            "and no joint map was given; give a map naming its hips, knees, shoulders and elbows. Its joints are: hips, knee, foot",
            ". Give it with --joint-map 'hips=L,R knees=L,R shoulders=L,R elbows=L,R', or use --metric l2",
        ],
    );
}

/// ASF/AMC order on the command line.
#[test]
fn asf_and_amc_must_come_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let (asf, amc) = (dir.path().join("s.asf"), dir.path().join("t.amc"));
    std::fs::write(&asf, ":bonedata\n").unwrap();
    std::fs::write(&amc, "1\n").unwrap();
    let out = dir.path().join("m.art");
    let o = reseq(&["parse", s(&amc), "-o", s(&out)]);
    refused(&o, &out, &["t.amc: an .amc motion needs its .asf skeleton before it on the command line (for example `16.asf 16_15.amc`)"]);
    let o = reseq(&["parse", s(&asf), "-o", s(&out)]);
    refused(&o, &out, &["s.asf: an .asf skeleton needs at least one .amc motion after it"]);
}

// ---------- standard input ----------

fn reseq_stdin(args: &[&str], stdin: std::process::Stdio) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_reseq"))
        .args(args)
        .stdin(stdin)
        .output()
        .unwrap()
}

#[test]
fn standard_input_errors_name_stdin() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.art");
    let o = reseq(&["parse", "-", "-", "-o", s(&out)]);
    refused(&o, &out, &["`-` (standard input) is given more than once; it can be read only once"]);
    let text = dir.path().join("t.txt");
    std::fs::write(&text, "hello\n").unwrap();
    let o = reseq_stdin(&["parse", "-", "-o", s(&out)], std::fs::File::open(&text).unwrap().into());
    refused(&o, &out, &["<stdin>: cannot tell its format (a BVH starts with HIERARCHY, an .asf has a :bonedata section, an .amc holds :FULLY-SPECIFIED or numbered frames); give --format bvh|asf-amc"]);
    let walk = std::fs::File::open(repo().join("fixtures/walk.bvh")).unwrap();
    let o = reseq_stdin(&["parse", "-", "--max-file-bytes", "10", "-o", s(&out)], walk.into());
    refused(&o, &out, &["<stdin>: more than 10 bytes came out of it, over the 10-byte limit for an input file (raise the limit with --max-file-bytes)"]);
    // Standard input that is a folder cannot be read (EISDIR): bad input, exit 2.
    let folder = std::fs::File::open(dir.path()).unwrap();
    let o = reseq_stdin(&["parse", "-", "-o", s(&out)], folder.into());
    refused(&o, &out, &["cannot read <stdin>: "]);
}

// ---------- outputs ----------

#[cfg(unix)]
#[test]
fn outputs_that_are_not_plain_files_are_refused() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let walk = fixture("walk.bvh");
    let parse_to = |out: &Path| reseq(&["parse", &walk, "-o", s(out)]);
    symlink("nowhere", d.join("dangling")).unwrap();
    let o = parse_to(&d.join("dangling"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("output "), "{}", text(&o));
    assert!(
        text(&o).contains("dangling is a dangling symbolic link (to nowhere, which does not exist); reseq does not write through links: remove the link, or give --follow-symlinks to create nowhere"),
        "{}",
        text(&o)
    );
    assert!(!d.join("nowhere").exists());
    std::fs::write(d.join("target.art"), "kept").unwrap();
    symlink("target.art", d.join("link.art")).unwrap();
    let o = parse_to(&d.join("link.art"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("link.art is a symbolic link (to target.art); reseq does not replace links or write through them: remove the link, or give --follow-symlinks to write to target.art"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(d.join("target.art")).unwrap(), "kept");
    // A loop of links is no dangling link; followed, the chain is too long.
    symlink("loop2", d.join("loop1")).unwrap();
    symlink("loop1", d.join("loop2")).unwrap();
    let o = parse_to(&d.join("loop1"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("loop1 is a symbolic link (to loop2) that cannot be followed: "),
        "{}",
        text(&o)
    );
    let o = reseq(&["--follow-symlinks", "parse", &walk, "-o", s(&d.join("loop1"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("loop1: more than 40 symbolic links in a chain"), "{}", text(&o));

    std::fs::create_dir(d.join("folder")).unwrap();
    let o = parse_to(&d.join("folder"));
    refused(&o, &d.join("folder/x"), &["output ", "folder is a folder; give a file name"]);
    std::fs::write(d.join("file.txt"), "kept").unwrap();
    let (o, _) = run_with(d, &[]);
    assert_ok(&o);
    let walk2 = fixture("walk.bvh");
    let o = reseq(&["run", &walk2, "--start", "200", "--end", "40", "-o", s(&d.join("file.txt"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("file.txt exists and is not a folder"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(d.join("file.txt")).unwrap(), "kept");
    // Under a file there is no folder to look in (ENOTDIR).
    let under = d.join("file.txt").join("m.art");
    let o = parse_to(&under);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("cannot look at the output "), "{}", text(&o));
    assert!(text(&o).contains("file.txt/m.art: "), "{}", text(&o));
}

/// A link whose target cannot be read: a zombie process's `/proc/PID/cwd` is a symbolic
/// link that `readlink` refuses (ENOENT), so following `-o` through it stops there.
#[cfg(target_os = "linux")]
#[test]
fn a_link_that_cannot_be_read_is_named() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let proc_dir = format!("/proc/{}", child.id());
    // Until it is waited for, the exited child stays a zombie.
    let zombie = || {
        std::fs::read_to_string(format!("{proc_dir}/stat"))
            .is_ok_and(|s| s.rsplit(')').next().is_some_and(|r| r.trim_start().starts_with('Z')))
    };
    for _ in 0..2000 {
        if zombie() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(zombie(), "{proc_dir} did not become a zombie");
    let out = dir.path().join("out.art");
    symlink(format!("{proc_dir}/cwd"), &out).unwrap();
    let o = reseq(&["--follow-symlinks", "parse", &fixture("walk.bvh"), "-o", s(&out)]);
    child.wait().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let words = format!("cannot read the link {proc_dir}/cwd: No such file or directory");
    assert!(text(&o).contains(&words), "{words}: {}", text(&o));
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
    assert!(std::fs::symlink_metadata(&out).unwrap().file_type().is_symlink(), "link kept");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing else written");
}

#[cfg(unix)]
#[test]
fn fifos_are_never_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mkfifo = |p: &Path| {
        let ok = std::process::Command::new("mkfifo").arg(p).status().unwrap().success();
        assert!(ok, "mkfifo {}", p.display());
    };
    mkfifo(&d.join("fifo.art"));
    let walk = fixture("walk.bvh");
    let o = reseq(&["parse", &walk, "-o", s(&d.join("fifo.art"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("fifo.art is a FIFO (named pipe); reseq writes only regular files and folders (it never replaces anything else): write to a file and copy it there"), "{}", text(&o));
    std::fs::create_dir(d.join("run")).unwrap();
    mkfifo(&d.join("run/motion.art"));
    let (o, _) = run_with(d, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("motion.art is a FIFO (named pipe); reseq replaces only regular files in an output folder: remove it first"), "{}", text(&o));
    assert_eq!(std::fs::read_dir(d.join("run")).unwrap().count(), 1, "only the FIFO stays");
}

// ---------- the stage commands ----------

/// A clip whose skeleton is its root alone (global dof excluded, nothing to linearise).
const ROOT_ONLY: &str = "HIERARCHY\nROOT hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition \
                         Yposition Zposition Zrotation Yrotation Xrotation\n\tEnd Site\n\t{\n\t\t\
                         OFFSET 0 1 0\n\t}\n}\nMOTION\nFrames: 3\nFrame Time: 0.1\n0 0 0 0 0 0\n1 \
                         0 0 0 0 0\n2 0 0 0 0 0\n";

/// A stage command's failure names the stage and the artifacts it read, then the stage's own
/// words.
#[test]
fn stage_command_errors_name_the_stage_and_its_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (o, run) = run_with(d, &[]);
    assert_ok(&o);
    let art = |name: &str| run.join(name).display().to_string();
    let out = d.join("out.art");

    let root = d.join("root.bvh");
    std::fs::write(&root, ROOT_ONLY).unwrap();
    let m = d.join("root.art");
    assert_ok(&reseq(&["parse", s(&root), "-o", s(&m)]));
    let o = reseq(&["tangent", s(&m), "-o", s(&out)]);
    refused(
        &o,
        &out,
        &["tangent stage on ", "root.art: the skeleton has only its root joint (hips); with global degrees of freedom excluded the frame vectors would be empty (include them, or use a skeleton with more joints)"],
    );
    // min-k runs the stages in one go: the stage is named without a file.
    let o = reseq(&["min-k", s(&root)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("error: tangent stage: the skeleton has only its root joint"),
        "{}",
        text(&o)
    );

    let clip = d.join("x.bvh");
    std::fs::write(&clip, edited(&[])).unwrap();
    let (xm, xt) = (d.join("x-motion.art"), d.join("x-tangent.art"));
    assert_ok(&reseq(&["parse", s(&clip), "-o", s(&xm)]));
    assert_ok(&reseq(&["tangent", s(&xm), "-o", s(&xt)]));
    let o = reseq(&["metric", s(&xm), s(&xt), "--metric", "lee", "-o", s(&out)]);
    refused(
        &o,
        &out,
        &["metric stage on ", "x-motion.art and ", "x-tangent.art: the skeleton matches none"],
    );
    let o = reseq(&["min-k", s(&clip), "--metric", "lee"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("error: metric stage: the skeleton matches none"), "{}", text(&o));

    let o = reseq(&["graph", &art("distances.art"), "--k", "1", "-o", s(&out)]);
    refused(&o, &out, &["graph stage on ", "distances.art: the neighbourhood graph with k = 1 has 132 connected components; the smallest k that connects it is 6: use --k 6, --connect to join the components by their closest frames, or --keep-largest to keep only the largest component"]);
    let o = reseq(&["geodesic", &art("graph.art"), "--landmarks", "100000", "-o", s(&out)]);
    refused(
        &o,
        &out,
        &[
            "geodesic stage on ",
            "graph.art: --landmarks 100000 is out of range: it must be from 1 to the 360 nodes",
        ],
    );
    let (g, e) = (art("graph.art"), art("embedding.art"));
    let o = reseq(&["sequence", &g, &e, "--start", "10", "--end", "1", "-o", s(&out)]);
    refused(&o, &out, &["sequence stage on ", "graph.art and ", "embedding.art: motion-graph playback compares poses: give the motion artifact with --motion motion.art (or choose --playback forward or --paper)"]);

    // A path and a motion of different runs.
    let hinge = fixture("hinge.bvh");
    let hm = d.join("hinge-motion.art");
    assert_ok(&reseq(&["parse", &hinge, "-o", s(&hm)]));
    let o = reseq(&["postprocess", s(&hm), &art("path.art"), "-o", s(&out)]);
    refused(&o, &out, &["postprocess stage on ", "hinge-motion.art and ", "path.art: "]);

    let o = reseq(&[
        "sequence",
        &g,
        &e,
        "--motion",
        s(&hm),
        "--start",
        "10",
        "--end",
        "1",
        "-o",
        s(&out),
    ]);
    refused(
        &o,
        &out,
        &[
            "sequence stage on ",
            "the motion has 240 frames but the graph indexes 360: they come from different runs",
        ],
    );

    // A neighbour table is no matrix.
    let npy = d.join("g.npy");
    let o = reseq(&["export", &art("graph.art"), "-o", s(&npy)]);
    refused(&o, &npy, &["graph.art: a graph artifact is a table of frame numbers and distances, not one matrix; export it with --format csv"]);
}

/// walk.bvh with `edit(frame, values)` applied to each motion line and the root OFFSET
/// replaced by `root_offset`.
fn walk_with(root_offset: &str, edit: impl Fn(usize, &mut Vec<String>)) -> String {
    let text = std::fs::read_to_string(repo().join("fixtures/walk.bvh")).unwrap();
    let mut out = Vec::new();
    let (mut in_motion, mut frame, mut offset_seen) = (false, 0, false);
    for line in text.lines() {
        if in_motion && !line.trim().is_empty() && !line.starts_with("Frame") {
            let mut values: Vec<String> = line.split_whitespace().map(str::to_string).collect();
            edit(frame, &mut values);
            out.push(values.join(" "));
            frame += 1;
            continue;
        }
        in_motion |= line == "MOTION";
        if !offset_seen && line.trim_start().starts_with("OFFSET") {
            offset_seen = true;
            out.push(format!("  OFFSET {root_offset}"));
            continue;
        }
        out.push(line.to_string());
    }
    assert_eq!(frame, 360);
    out.join("\n") + "\n"
}

/// Finite values too large for what is computed from them: the stage that overflows says
/// so (exit 2, as for any bad input, and no run folder or output left).
#[test]
fn values_too_large_are_refused_where_they_overflow() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The root translated by 1e308 from an OFFSET of 1e308: every joint is at infinity, so
    // neither the report's preview nor `render` has a finite position to frame.
    let far = d.join("far.bvh");
    std::fs::write(&far, walk_with("1e308 0 0", |_, v| v[0] = "1e308".into())).unwrap();
    let out = d.join("run");
    let o = reseq(&["run", s(&far), "--start", "200", "--end", "40", "--paper", "-o", s(&out)]);
    refused(
        &o,
        &out,
        &["cannot render report.html: nothing to draw: no finite joint positions to frame"],
    );
    let gif = d.join("far.gif");
    let o = reseq(&["render", s(&far), "-o", s(&gif)]);
    refused(&o, &gif, &["nothing to draw: no finite joint positions to frame"]);
    // A root that alternates between -1e308 and 1e308: its steps overflow when the root is
    // re-integrated along the new order.
    let swing = d.join("swing.bvh");
    let alternate = |f: usize, v: &mut Vec<String>| {
        v[0] = if f.is_multiple_of(2) { "-1e308" } else { "1e308" }.into();
    };
    std::fs::write(&swing, walk_with("0 0 0", alternate)).unwrap();
    let flags = ["--start", "200", "--end", "40", "--playback", "forward", "-o", s(&out)];
    let o = reseq(&[&["run", s(&swing)][..], &flags].concat());
    refused(
        &o,
        &out,
        &[
            "postprocess stage: output frame ",
            " has a non-finite channel value (source values too large)",
        ],
    );
}

// ---------- quality, render, plot ----------

#[test]
fn quality_errors_name_the_clip() {
    let dir = tempfile::tempdir().unwrap();
    let walk = fixture("walk.bvh");
    let o = reseq(&["quality", &walk, "--feet", "lFoot"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("--feet must be two joint names, `LEFT,RIGHT`, not `lFoot`"),
        "{}",
        text(&o)
    );
    for (flags, words) in [
        (&["--feet", "a,b"][..], "foot joint `a` is not in the skeleton (joints: hip, abdomen,"),
        (&["--feet", "lFoot,lFoot"], "the two feet must be different joints, got `lFoot` twice"),
        (&["--foot-height=-1"], "foot height must be a finite number >= 0, not -1"),
    ] {
        let mut args = vec!["quality", &walk];
        args.extend(flags);
        let o = reseq(&args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("cannot score "), "{}", text(&o));
        assert!(text(&o).contains(words), "{words}: {}", text(&o));
    }
    let clip = dir.path().join("x.bvh");
    std::fs::write(&clip, edited(&[])).unwrap();
    let o = reseq(&["quality", s(&clip)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("x.bvh: the skeleton matches none of the joint naming profiles (MotionBuilder/Mixamo, Daz, 3dsMax, CMU ASF) for the Lee weights; joints: hips, knee, foot"), "{}", text(&o));
    let json = dir.path().join("report.json");
    std::fs::write(&json, "{}\n").unwrap();
    let o = reseq(&["quality", s(&json)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("cannot read "), "{}", text(&o));
    assert!(text(&o).contains("report.json:1: expected `HIERARCHY`"), "{}", text(&o));
    let o = reseq_stdin(&["quality", "-"], std::fs::File::open(&json).unwrap().into());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("<stdin>: not a BVH (it does not start with HIERARCHY)"),
        "{}",
        text(&o)
    );
}

#[test]
fn render_and_plot_say_what_they_need() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (o, run) = run_with(d, &[]);
    assert_ok(&o);
    let gif = d.join("a.gif");
    let o = reseq(&["render", s(&run), "--up", "y", "-o", s(&gif)]);
    refused(
        &o,
        &gif,
        &["--up applies to a clip; ", "run is a run folder, whose motion.art records its up axis"],
    );
    let bvh = run.join("resequenced.bvh");
    let o = reseq(&["render", s(&bvh), "--compare", "-o", s(&gif)]);
    refused(
        &o,
        &gif,
        &["--compare needs a run folder (source and result); ", "resequenced.bvh is a clip"],
    );
    let o = reseq(&["render", s(&bvh)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("give -o FILE.gif and/or --sheet FILE.png for a clip"),
        "{}",
        text(&o)
    );

    let o = reseq(&["render", s(&bvh), "--fps", "0", "-o", s(&gif)]);
    refused(&o, &gif, &["invalid render setting: max fps 0 is outside (0, 50]"]);
    // A run whose path belongs to another run (hinge.bvh has 240 frames, walk.bvh 360).
    let hinge = fixture("hinge.bvh");
    let other = d.join("other");
    assert_ok(&reseq(&["run", &hinge, "--start", "100", "--end", "40", "-o", s(&other)]));
    let mixed = d.join("mixed");
    std::fs::create_dir(&mixed).unwrap();
    for f in std::fs::read_dir(&run).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, mixed.join(f.file_name().unwrap())).unwrap();
    }
    std::fs::copy(other.join("path.art"), mixed.join("path.art")).unwrap();
    let o = reseq(&["render", s(&mixed), "-o", s(&gif)]);
    refused(
        &o,
        &gif,
        &["the run folder is inconsistent: path.art indexes 240 frames but motion.art has 360"],
    );

    // A folder that holds no run: the missing file is named once.
    let empty = d.join("empty");
    std::fs::create_dir(&empty).unwrap();
    for cmd in [&["render", s(&empty), "-o", s(&gif)][..], &["plot", s(&empty)]] {
        let o = reseq(cmd);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        let all = text(&o);
        assert!(all.contains("reading "), "{all}");
        assert_eq!(all.matches("motion.art: cannot read").count(), 1, "{all}");
        assert!(!gif.exists());
    }
    // A run without its graph has nothing to plot.
    std::fs::remove_file(run.join("graph.art")).unwrap();
    let o = reseq(&["plot", s(&run), "-o", s(&d.join("plots"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("run has no graph.art or no embedding.art to plot"), "{}", text(&o));
    assert!(!d.join("plots").exists());
}
