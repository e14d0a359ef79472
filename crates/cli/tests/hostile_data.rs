//! Hostile data, round two (issue 14): memory under an address-space limit, payloads whose
//! sizes imply more work than the budget allows, 1- and 2-channel joints end to end,
//! non-finite Motion fields, and absurd values blamed on the file and line that hold them.
//! Everything through the `reseq` binary.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use reseq_artifacts::{self as artifacts, Graph, Header, Motion, Path as PathArt, Payload};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `reseq ARGS` under `ulimit -v KB` (address space), through `sh` so the limit applies
/// to the binary alone.
fn reseq_limited(kb: u64, args: &[&str]) -> Output {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let script =
        format!("ulimit -v {kb} && exec '{}' {}", env!("CARGO_BIN_EXE_reseq"), quoted.join(" "));
    Command::new("sh").args(["-c", &script]).output().unwrap()
}

/// Exit 0, or a clean refusal (exit 2 naming the memory budget); never a signal (the
/// allocator's abort is SIGABRT, exit 134 from a shell).
fn assert_ok_or_clean_refusal(o: &Output) {
    let all = text(o);
    assert!(o.status.code().is_some(), "killed by a signal: {:?}: {all}", o.status);
    match o.status.code() {
        Some(0) => {}
        Some(2) => assert!(all.contains("memory budget"), "{all}"),
        c => panic!("exit {c:?}: {all}"),
    }
    assert!(!all.contains("memory allocation of"), "{all}");
}

/// A run of `clip` (default settings) into `dir/name`.
fn run_into(dir: &Path, name: &str, clip: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let mut args = vec!["run", clip, "--start", "200", "--end", "40"];
    args.extend(extra);
    args.extend(["-o", s(&out)]);
    assert_ok(&reseq(&args));
    out
}

/// Writes `payload` as an artifact with a valid checksum and `header` (forged, as an
/// attacker can: the checksum protects against corruption, not against intent).
fn forge<P: Payload>(path: &Path, header: &Header, payload: &P) {
    let (bytes, _) = artifacts::encode(header, payload).unwrap();
    std::fs::write(path, bytes).unwrap();
}

fn keep() -> reseq_mocap::ReadOptions {
    reseq_mocap::ReadOptions { lead_in: reseq_mocap::LeadIn::Keep, ..Default::default() }
}

/// faer's matrix-product scratch used to reserve 2 x L3 per thread (960 MiB on the CI
/// machine) whatever the clip: a 240-frame clip aborted (exit 134) under a 1 GB
/// address-space limit. It now scales with the product; the limits below either run or are
/// refused before the work, never abort.
#[test]
fn small_clip_runs_under_an_address_space_limit() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("run.bvh");
    let out = dir.path().join("out");
    let args = ["run", clip.as_str(), "--start", "200", "--end", "40", "-o", s(&out)];
    let o = reseq_limited(1_000_000, &args);
    assert_ok(&o);
    assert!(out.join("resequenced.bvh").is_file());
    // Tighter limits: the budget follows what the limit leaves (run or refuse, cleanly).
    for kb in [600_000, 300_000, 200_000] {
        let out = dir.path().join(format!("out{kb}"));
        let args = ["run", clip.as_str(), "--start", "200", "--end", "40", "-o", s(&out)];
        let o = reseq_limited(kb, &args);
        assert_ok_or_clean_refusal(&o);
        if o.status.code() == Some(2) {
            assert!(!out.exists(), "{} left behind", out.display());
        }
    }
}

/// A forged path.art naming 10^7 frames (about 10 MB: bincode writes a small index in one
/// byte) asked write-bvh for 13 GB at once and grew postprocess to 5.5 GB: both now refuse
/// before the work, naming the file, the bytes needed and the budget.
#[test]
fn forged_huge_path_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_into(dir.path(), "run", &fixture("run.bvh"), &[]);
    let (header, path, _) = artifacts::read::<PathArt>(&run.join("path.art")).unwrap();
    let huge = PathArt { frames: vec![0; 10_000_000], ..path };
    let forged = dir.path().join("huge-path.art");
    forge(&forged, &header, &huge);
    let motion = s(&run.join("motion.art")).to_owned();
    let bvh = dir.path().join("huge.bvh");
    let o = reseq_limited(1_000_000, &["write-bvh", &motion, s(&forged), "-o", s(&bvh)]);
    assert_bad_input(&o, &bvh, &["huge-path.art", "10000000 frames", "memory budget"]);
    // With a budget given, the message names it.
    let o = reseq(&["write-bvh", &motion, s(&forged), "--max-memory", "500000000", "-o", s(&bvh)]);
    assert_bad_input(&o, &bvh, &["huge-path.art", "500000000 bytes", "--max-memory"]);
    let post = dir.path().join("post.art");
    let o = reseq_limited(1_000_000, &["postprocess", &motion, s(&forged), "-o", s(&post)]);
    assert_bad_input(&o, &post, &["huge-path.art", "10000000 frames", "memory budget"]);
    // The real path still writes within the same limit.
    let real = s(&run.join("path.art")).to_owned();
    assert_ok(&reseq_limited(1_000_000, &["write-bvh", &motion, &real, "-o", s(&bvh)]));
}

/// A forged Graph of 200,000 nodes (a chain: a few MB) would make the geodesic stage ask
/// for 320 GB: refused before the work, naming the file.
#[test]
fn forged_huge_graph_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_into(dir.path(), "run", &fixture("run.bvh"), &[]);
    let (header, g, _) = artifacts::read::<Graph>(&run.join("graph.art")).unwrap();
    let n = 200_000usize;
    let mut row_offsets = vec![0];
    let mut neighbours: Vec<u32> = Vec::new();
    for i in 0..n as u32 {
        neighbours.extend(i.checked_sub(1).into_iter().chain((i + 1 < n as u32).then_some(i + 1)));
        row_offsets.push(neighbours.len());
    }
    let huge = Graph {
        frames: (0..n).collect(),
        weights: vec![1.0; neighbours.len()],
        row_offsets,
        neighbours,
        total_frames: n,
        clip_starts: vec![0],
        ..g
    };
    huge.validate().unwrap();
    let forged = dir.path().join("huge-graph.art");
    forge(&forged, &header, &huge);
    let geo = dir.path().join("geo.art");
    let o = reseq_limited(1_000_000, &["geodesic", s(&forged), "-o", s(&geo)]);
    assert_bad_input(&o, &geo, &["huge-graph.art", "200000 nodes", "memory budget"]);
}

/// The motion-graph planner's exact-length tables grow with the request (decision frames x
/// frames asked for: 150,000 frames of a 300-frame walk need about 600 MB); they are in the
/// memory budget, checked before they are allocated, by `run` and by the sequence stage
/// command alike, and nothing is written.
#[test]
fn a_long_request_is_checked_against_the_budget_before_planning() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("walk.bvh");
    let out = dir.path().join("long");
    let long = ["--frames", "150000", "--max-memory", "200M"];
    let mut args = vec!["run", clip.as_str(), "-s", "10", "-e", "100"];
    args.extend(long);
    args.extend(["-o", s(&out)]);
    let o = reseq(&args);
    assert_bad_input(
        &o,
        &out,
        &["150000 frames", "decision frames", "memory budget", "--max-memory"],
    );
    // The stage command, on the artifacts of a short run.
    let run = run_into(dir.path(), "run", &clip, &[]);
    let art = |name: &str| s(&run.join(name)).to_owned();
    let (graph, embedding, motion) = (art("graph.art"), art("embedding.art"), art("motion.art"));
    let path = dir.path().join("path.art");
    let mut args =
        vec!["sequence", &graph, &embedding, "--motion", &motion, "-s", "10", "-e", "100"];
    args.extend(long);
    args.extend(["-o", s(&path)]);
    let o = reseq(&args);
    assert_bad_input(&o, &path, &["150000 frames", "memory budget", "--max-memory"]);
    // The features and candidates of the clip alone are over a 1 MB budget.
    let o = reseq(&[
        "sequence",
        &graph,
        &embedding,
        "--motion",
        &motion,
        "-s",
        "10",
        "-e",
        "100",
        "--max-memory",
        "1M",
        "-o",
        s(&path),
    ]);
    assert_bad_input(&o, &path, &["the sequence stage", "motion.art", "memory budget"]);
}

/// Channel layout (per joint) of a parsed BVH file.
fn layout(m: &Motion) -> Vec<(String, Vec<artifacts::Channel>)> {
    m.skeleton.joints.iter().map(|j| (j.name.clone(), j.channels.clone())).collect()
}

fn read_bvh(path: &Path) -> Motion {
    let bytes = std::fs::read(path).unwrap();
    reseq_mocap::parse_bvh(&bytes, &path.display().to_string(), &keep()).unwrap()
}

/// fixtures/hinge.bvh has knees with only `Xrotation` and forearms with `Zrotation
/// Xrotation` (legal BVH; write-bvh used to refuse them): the default run and the paper's
/// both write each joint's own channels, and the paper's copied rows are the source's.
#[test]
fn one_and_two_channel_joints_run_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("hinge.bvh");
    let source = read_bvh(Path::new(&clip));
    let knees = source.skeleton.joints.iter().filter(|j| j.channels.len() == 1).count();
    let elbows = source.skeleton.joints.iter().filter(|j| j.channels.len() == 2).count();
    assert_eq!((knees, elbows), (2, 2));
    for (name, extra) in [("default", &["--frames", "480"][..]), ("paper", &["--paper"][..])] {
        let out = run_into(dir.path(), name, &clip, extra);
        let written = read_bvh(&out.join("resequenced.bvh"));
        assert_eq!(layout(&written), layout(&source), "{name}");
        assert!(written.channels.iter().all(|v| v.is_finite()));
        if name == "paper" {
            // Copied rows, exactly: output frame t is source frame path[t] (lead-in kept in
            // the file, dropped in the path's numbering).
            let (_, path, _) = artifacts::read::<PathArt>(&out.join("path.art")).unwrap();
            let (_, motion, _) = artifacts::read::<Motion>(&out.join("motion.art")).unwrap();
            let c = source.skeleton.channel_count();
            for (t, &f) in path.frames.iter().enumerate() {
                let src = motion.source_frames[f];
                assert_eq!(
                    written.channels[t * c..(t + 1) * c],
                    source.channels[src * c..(src + 1) * c],
                    "output frame {t}"
                );
            }
        }
    }
}

/// A Motion with a NaN or infinite joint offset (or End Site) passed validation and
/// `render` drew half a body: every reader now refuses it, naming the file and the field.
#[test]
fn non_finite_motion_offsets_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_into(dir.path(), "run", &fixture("run.bvh"), &["--paper"]);
    let (header, motion, _) = artifacts::read::<Motion>(&run.join("motion.art")).unwrap();
    type Spoil = fn(&mut Motion);
    let cases: [(&str, Spoil, &str); 3] = [
        ("nan-offset", |m| m.skeleton.joints[3].offset[1] = f64::NAN, "offset NaN"),
        ("inf-offset", |m| m.skeleton.joints[14].offset[0] = f64::INFINITY, "offset inf"),
        (
            "inf-site",
            |m| m.skeleton.joints[4].end_site = Some([0.0, f64::NEG_INFINITY, 0.0]),
            "End Site offset -inf",
        ),
    ];
    for (name, spoil, field) in cases {
        let mut bad = motion.clone();
        spoil(&mut bad);
        // A run folder holding the forged motion.art beside the real path.art.
        let folder = dir.path().join(name);
        std::fs::create_dir(&folder).unwrap();
        std::fs::copy(run.join("path.art"), folder.join("path.art")).unwrap();
        let forged = folder.join("motion.art");
        forge(&forged, &header, &bad);
        let t = dir.path().join("t.art");
        let o = reseq(&["tangent", s(&forged), "-o", s(&t)]);
        assert_bad_input(&o, &t, &[&format!("{name}/motion.art"), field]);
        let gif = dir.path().join("p.gif");
        let o = reseq(&["render", s(&folder), "-o", s(&gif)]);
        assert_bad_input(&o, &gif, &[&format!("{name}/motion.art"), field]);
    }
}

/// `Frame Time: 1e300` got "bvh_anim disagrees with the validator" and no line: the
/// validator refuses frame times outside a microsecond to an hour, with the file and line.
#[test]
fn absurd_frame_times_are_refused_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let head = "HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition \
                Zposition\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 2\n";
    for t in ["1e300", "1e20", "3601", "1e-300", "0.0000001"] {
        let clip = dir.path().join("ft.bvh");
        std::fs::write(&clip, format!("{head}Frame Time: {t}\n0 0 0\n1 1 1\n")).unwrap();
        let out = dir.path().join("m.art");
        let o = reseq(&["parse", s(&clip), "-o", s(&out)]);
        assert_bad_input(&o, &out, &["ft.bvh:13", t, "frame time"]);
        assert!(!text(&o).contains("bvh_anim"), "{}", text(&o));
    }
    // The ends of the range are accepted.
    for t in ["3600", "0.000001"] {
        let clip = dir.path().join("ok.bvh");
        std::fs::write(&clip, format!("{head}Frame Time: {t}\n0 0 0\n1 1 1\n")).unwrap();
        assert_ok(&reseq(&["parse", s(&clip), "-o", s(&dir.path().join("ok.art"))]));
    }
}

const ASF: &str = "\
:version 1.10
:name test
:units
  mass 1.0
  length 0.45
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name hip
    direction 0 -1 0
    length LEN1
    axis 0 0 20 XYZ
    dof rx ry rz
  end
  begin
    id 2
    name knee
    direction 0 -1 0
    length LEN2
    axis 0 0 20 XYZ
    dof rx
  end
:hierarchy
  begin
    root hip
    hip knee
  end
";

const AMC: &str = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 0 0 0\nhip 10 20 30\nknee 40\n\
                   2\nroot 1.5 2 3 1 2 3\nhip 11 21 31\nknee 41\n";

/// Zero bone lengths leave the rest pose with no height: that is the .asf's fault, and the
/// message names it, the bone's line and name (it used to blame the .amc).
#[test]
fn zero_bone_lengths_are_blamed_on_the_asf() {
    let dir = tempfile::tempdir().unwrap();
    let amc = dir.path().join("t.amc");
    std::fs::write(&amc, AMC).unwrap();
    let asf = dir.path().join("t.asf");
    let out = dir.path().join("m.art");
    std::fs::write(&asf, ASF.replace("LEN1", "0").replace("LEN2", "0")).unwrap();
    let o = reseq(&["parse", s(&asf), s(&amc), "-o", s(&out)]);
    assert_bad_input(&o, &out, &["t.asf:15", "`hip`", "length 0"]);
    assert!(!text(&o).contains("t.amc"), "{}", text(&o));
    // One zero-length bone beside a real one is a legal (if odd) skeleton.
    std::fs::write(&asf, ASF.replace("LEN1", "0").replace("LEN2", "3")).unwrap();
    assert_ok(&reseq(&["parse", s(&asf), s(&amc), "-o", s(&out)]));
}
