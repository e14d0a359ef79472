//! Hostile and degenerate input through the `reseq` binary: nothing crashes, nothing is lost,
//! nothing is silently wrong.
//!
//! Every degenerate but legal input either gives a defined result (documented at its test) or
//! a clear error: exit status 2, a message saying what and where, no panic, and no output
//! folder or temporary file left behind. Runs are deterministic across repeats and thread
//! counts; a run killed while writing leaves the previous output or the new one, never a
//! part; limits and the memory budget are checked before allocation and name their flag.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

// ---------- BVH texts built in the test ----------

/// A skeleton: the root (with or without position channels) and chains of joints under it,
/// each joint with three rotation channels and each chain ending in an End Site.
struct Skel<'a> {
    root: &'a str,
    root_position: bool,
    chains: &'a [&'a [&'a str]],
}

impl Skel<'_> {
    fn channels(&self) -> usize {
        let root = if self.root_position { 6 } else { 3 };
        root + 3 * self.chains.iter().map(|c| c.len()).sum::<usize>()
    }

    /// The BVH text with `frames` rows of `value(frame, channel)`.
    fn bvh(&self, frames: usize, value: impl Fn(usize, usize) -> f64) -> String {
        let mut t = format!("HIERARCHY\nROOT {}\n{{\n  OFFSET 0 0 0\n", self.root);
        t += if self.root_position {
            "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
        } else {
            "  CHANNELS 3 Zrotation Yrotation Xrotation\n"
        };
        for (c, chain) in self.chains.iter().enumerate() {
            for (d, name) in chain.iter().enumerate() {
                let pad = "  ".repeat(d + 1);
                // Chains spread in x and hang down in y, so the rest pose has a height.
                t += &format!(
                    "{pad}JOINT {name}\n{pad}{{\n{pad}  OFFSET {} -4 0\n{pad}  CHANNELS 3 \
                     Zrotation Xrotation Yrotation\n",
                    c as f64 - 1.0
                );
            }
            let pad = "  ".repeat(chain.len() + 1);
            t += &format!("{pad}End Site\n{pad}{{\n{pad}  OFFSET 0 -1 0\n{pad}}}\n");
            for d in (0..chain.len()).rev() {
                t += &format!("{}}}\n", "  ".repeat(d + 1));
            }
        }
        t += &format!("}}\nMOTION\nFrames: {frames}\nFrame Time: 0.0333333\n");
        for i in 0..frames {
            let row: Vec<String> =
                (0..self.channels()).map(|c| format!("{}", value(i, c))).collect();
            t += &row.join(" ");
            t += "\n";
        }
        t
    }
}

/// Root `hip` with six channels, one chain `a -> b`: no Lee naming profile matches.
const PLAIN: Skel = Skel { root: "hip", root_position: true, chains: &[&["a", "b"]] };

/// The Daz naming profile's eight weighted joints, so the Lee metric applies.
const DAZ_CHAINS: &[&[&str]] =
    &[&["lThigh", "lShin"], &["rThigh", "rShin"], &["lShldr", "lForeArm"], &["rShldr", "rForeArm"]];

/// A smooth, non-repeating motion of every rotation channel (and a drifting root).
fn moving(i: usize, c: usize) -> f64 {
    let t = i as f64;
    match c {
        0 => 0.1 * t,
        1..=2 => 0.0,
        _ => 20.0 * (0.3 * t + c as f64).sin() + 2.0 * t,
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn report(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

fn path_of(report: &serde_json::Value) -> Vec<u64> {
    report["path"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect()
}

/// `reseq run` on `clip` from `start` to `end` with extra flags, into `dir/out`.
fn run(dir: &Path, clip: &Path, start: usize, end: usize, extra: &[&str]) -> (Output, PathBuf) {
    let out = dir.join("out");
    let (start, end) = (start.to_string(), end.to_string());
    let mut args = vec!["run", s(clip), "--start", &start, "--end", &end, "-o", s(&out)];
    args.extend_from_slice(extra);
    (reseq(&args), out)
}

/// The distance matrix of a run, through `reseq export --format csv`.
fn distances(dir: &Path, out: &Path) -> Vec<Vec<f64>> {
    let csv = dir.join("d.csv");
    assert_ok(&reseq(&["export", s(&out.join("distances.art")), "--format", "csv", "-o", s(&csv)]));
    // Past the header row, each row's first cell is its frame: the distances follow it.
    std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// The `Frames:` count of a BVH file.
fn bvh_frames(path: &Path) -> usize {
    let t = std::fs::read_to_string(path).unwrap();
    let line = t.lines().find(|l| l.starts_with("Frames:")).unwrap();
    line["Frames:".len()..].trim().parse().unwrap()
}

// ---------- 1. degenerate but legal input ----------

/// Duplicate frames: each pose twice in a row. Defined: the duplicate pairs are at distance
/// exactly 0, and every method runs through to a path from start to end.
#[test]
fn duplicate_frames_give_zero_distances_and_a_path() {
    let dir = tempfile::tempdir().unwrap();
    let clip = write(dir.path(), "dup.bvh", &PLAIN.bvh(40, |i, c| moving(i / 2, c)));
    for extra in [
        &["--lead-in", "keep"][..],
        &["--lead-in", "keep", "--method", "st-isomap"],
        &["--lead-in", "keep", "--method", "st-isomap", "--st-variant", "reweight"],
    ] {
        let (o, out) = run(dir.path(), &clip, 0, 39, extra);
        assert_ok(&o);
        let path = path_of(&report(&out));
        assert_eq!((path.first(), path.last()), (Some(&0), Some(&39)), "{extra:?}");
        let d = distances(dir.path(), &out);
        for i in (0..40).step_by(2) {
            assert_eq!(d[i][i + 1], 0.0, "frames {i} and {} are the same pose", i + 1);
            if i + 2 < 40 {
                assert!(d[i][i + 2] > 0.0);
            }
        }
        std::fs::remove_dir_all(&out).unwrap();
    }
}

/// A clip of one frame is an error: re-sequencing needs at least 2 frames (a neighbourhood
/// graph of one frame has no edges), and the message says how many frames are left and why.
/// The stage command refuses it too, naming its input.
#[test]
fn one_frame_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let clip = write(dir.path(), "one.bvh", &PLAIN.bvh(1, moving));
    let (o, out) = run(dir.path(), &clip, 0, 0, &[]);
    assert_bad_input(&o, &out, &["1 frame", "at least 2"]);
    // Two frames, the first dropped as lead-in: one frame left, the same error.
    let two = write(dir.path(), "two.bvh", &PLAIN.bvh(2, moving));
    let (o, out) = run(dir.path(), &two, 0, 0, &["--lead-in", "1"]);
    assert_bad_input(&o, &out, &["1 frame", "at least 2", "--lead-in"]);

    let p = |n: &str| dir.path().join(n);
    assert_ok(&reseq(&["parse", s(&clip), "-o", s(&p("m.art"))]));
    assert_ok(&reseq(&["tangent", s(&p("m.art")), "-o", s(&p("t.art"))]));
    assert_ok(&reseq(&["metric", s(&p("m.art")), s(&p("t.art")), "-o", s(&p("d.art"))]));
    let o = reseq(&["graph", s(&p("d.art")), "-o", s(&p("g.art"))]);
    assert_bad_input(&o, &p("g.art"), &["d.art", "at least 2 frames"]);
}

/// Two frames: the path 0 -> 1 is both frames; start = end gives the one frame; asking for
/// more frames than the nodes can give is an error that says so.
#[test]
fn two_and_three_frames() {
    let dir = tempfile::tempdir().unwrap();
    let two = write(dir.path(), "two.bvh", &PLAIN.bvh(2, moving));
    for method in ["isomap", "st-isomap"] {
        let (o, out) = run(dir.path(), &two, 0, 1, &["--method", method]);
        assert_ok(&o);
        assert_eq!(path_of(&report(&out)), vec![0, 1], "{method}");
        assert_eq!(bvh_frames(&out.join("resequenced.bvh")), 2);
        std::fs::remove_dir_all(&out).unwrap();
    }
    let (o, out) = run(dir.path(), &two, 1, 1, &[]);
    assert_ok(&o);
    assert_eq!(path_of(&report(&out)), vec![1]);
    std::fs::remove_dir_all(&out).unwrap();
    let (o, out) = run(dir.path(), &two, 0, 1, &["--paper", "--frames", "5"]);
    assert_bad_input(&o, &out, &["cannot reach 5 frames", "2 nodes"]);
    // Two frames hold no transition: the default cannot lengthen them either, and says so.
    let (o, out) = run(dir.path(), &two, 0, 1, &["--frames", "5"]);
    assert_bad_input(&o, &out, &["no usable cycle of transitions", "--threshold"]);

    // Three frames of steadily growing steps: the path from 0 to 2 is playback, 0, 1, 2.
    let three = write(dir.path(), "three.bvh", &PLAIN.bvh(3, |i, c| moving(i, c) * i as f64));
    let (o, out) = run(dir.path(), &three, 0, 2, &["--lead-in", "keep", "--dims", "3"]);
    assert_ok(&o);
    let r = report(&out);
    assert_eq!(path_of(&r), vec![0, 1, 2]);
    assert_eq!(r["dims"].as_u64(), Some(3));
    // R(d) is defined for d = 1..=min(10, n).
    assert_eq!(r["residual_variance"].as_array().unwrap().len(), 3);
}

/// A motionless clip (every frame the same pose): every distance is 0, the embedding is the
/// origin (all eigenvalues 0), and the path is defined: it costs 0, and with the lowest-index
/// tie-breaks from 0 to 19 it is the direct step [0, 19] (the poses are identical, so the
/// output is as still as the input).
#[test]
fn motionless_clip_has_a_defined_zero_cost_path() {
    let dir = tempfile::tempdir().unwrap();
    let clip = write(dir.path(), "still.bvh", &PLAIN.bvh(20, |_, _| 0.0));
    let (o, out) = run(dir.path(), &clip, 0, 19, &["--paper"]);
    assert_ok(&o);
    let r = report(&out);
    assert!(distances(dir.path(), &out).iter().flatten().all(|&d| d == 0.0));
    assert!(r["eigenvalues"].as_array().unwrap().iter().all(|v| v.as_f64() == Some(0.0)));
    assert_eq!(path_of(&r), vec![0, 19]);
    assert_eq!(r["path_cost"].as_f64(), Some(0.0));
    std::fs::remove_dir_all(&out).unwrap();

    // The default (motion-graph playback) plays the clip forward from 0 to 19.
    let (o, out) = run(dir.path(), &clip, 0, 19, &[]);
    assert_ok(&o);
    assert_eq!(path_of(&report(&out)), (0..20).collect::<Vec<u64>>());
    std::fs::remove_dir_all(&out).unwrap();

    // --frames lengthens it anyway (waypoints are inserted until the path is long enough).
    let (o, out) = run(dir.path(), &clip, 0, 19, &["--paper", "--frames", "10"]);
    assert_ok(&o);
    let path = path_of(&report(&out));
    assert!(path.len() >= 10 && path[0] == 0 && path[path.len() - 1] == 19, "{path:?}");
    std::fs::remove_dir_all(&out).unwrap();

    // The Lee metric on a still skeleton it knows: zero distances as well.
    let daz = Skel { root: "hip", root_position: true, chains: DAZ_CHAINS };
    let clip = write(dir.path(), "still_daz.bvh", &daz.bvh(12, |_, _| 0.0));
    let (o, out) = run(dir.path(), &clip, 2, 7, &["--metric", "lee", "--method", "st-isomap"]);
    assert_ok(&o);
    assert!(distances(dir.path(), &out).iter().flatten().all(|&d| d == 0.0));
    let path = path_of(&report(&out));
    assert_eq!((path[0], path[path.len() - 1]), (2, 7));
}

/// k >= n is an error naming k and the frame count; k = n - 1 (the complete graph) works.
#[test]
fn k_at_least_n_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let clip = write(dir.path(), "c.bvh", &PLAIN.bvh(30, moving));
    for k in ["30", "1000"] {
        let (o, out) = run(dir.path(), &clip, 0, 29, &["--lead-in", "keep", "--k", k]);
        assert_bad_input(&o, &out, &[&format!("k = {k}"), "number of frames (30)", "graph"]);
    }
    let (o, out) = run(dir.path(), &clip, 0, 29, &["--lead-in", "keep", "--k", "29"]);
    assert_ok(&o);
    assert_eq!(report(&out)["k"].as_u64(), Some(29));
}

/// start = end: the path is that one frame, and the BVH holds one frame.
#[test]
fn start_equal_to_end_is_one_frame() {
    let dir = tempfile::tempdir().unwrap();
    let clip = write(dir.path(), "c.bvh", &PLAIN.bvh(30, moving));
    for method in ["isomap", "st-isomap"] {
        let (o, out) = run(dir.path(), &clip, 5, 5, &["--lead-in", "keep", "--method", method]);
        assert_ok(&o);
        let r = report(&out);
        assert_eq!(path_of(&r), vec![5]);
        assert_eq!((r["jumps"].as_u64(), r["path_cost"].as_f64()), (Some(0), Some(0.0)));
        assert_eq!(bvh_frames(&out.join("resequenced.bvh")), 1);
        std::fs::remove_dir_all(&out).unwrap();
    }
}

/// Two clusters of poses far apart, each a chain of growing steps (so with k = 1 every frame's
/// nearest neighbour is its predecessor and each cluster is one component): frames 0..12 and
/// 12..20. Without --keep-largest a disconnected graph is an error giving the k that connects
/// it; with it, a frame in the dropped cluster is an error that says so and names the kept
/// frames, and a path inside the kept cluster works.
#[test]
fn frames_in_different_components() {
    let dir = tempfile::tempdir().unwrap();
    let angle = |i: usize| {
        let (base, j) = if i < 12 { (0.0, i) } else { (90.0, i - 12) };
        base + (0..j).map(|s| 0.5 + 0.1 * s as f64).sum::<f64>()
    };
    let clip =
        write(dir.path(), "two.bvh", &PLAIN.bvh(20, |i, c| if c == 6 { angle(i) } else { 0.0 }));
    let keep = ["--lead-in", "keep", "--k", "1"];
    let (o, out) = run(dir.path(), &clip, 0, 15, &keep);
    assert_bad_input(&o, &out, &["2 connected components", "--k", "--keep-largest"]);

    let kl = ["--lead-in", "keep", "--k", "1", "--keep-largest"];
    let (o, out) = run(dir.path(), &clip, 0, 15, &kl);
    assert_bad_input(&o, &out, &["end frame 15", "not in the kept component", "12 of 20"]);
    let (o, out) = run(dir.path(), &clip, 15, 3, &kl);
    assert_bad_input(
        &o,
        &out,
        &[
            "start frame 15",
            "not in the kept component",
            "the kept frames: 0-11; choose frames there",
        ],
    );

    let (o, out) = run(dir.path(), &clip, 0, 11, &kl);
    assert_ok(&o);
    let r = report(&out);
    assert_eq!((r["components"].as_u64(), r["kept_frames"].as_u64()), (Some(2), Some(12)));
    assert_eq!(path_of(&r), (0..12).collect::<Vec<u64>>());
}

/// The Lee metric on a skeleton no naming profile fits: an error that lists the joints and
/// says how to give a joint map; with --joint-map the same clip runs.
#[test]
fn lee_without_weighted_joints() {
    let dir = tempfile::tempdir().unwrap();
    let clip = write(dir.path(), "plain.bvh", &PLAIN.bvh(30, moving));
    let (o, out) = run(dir.path(), &clip, 0, 29, &["--metric", "lee"]);
    assert_bad_input(&o, &out, &["naming profiles", "hip, a, b", "--joint-map", "metric"]);

    let odd = Skel {
        root: "pelvis",
        root_position: true,
        chains: &[&["h1", "k1"], &["h2", "k2"], &["s1", "e1"], &["s2", "e2"]],
    };
    let clip = write(dir.path(), "odd.bvh", &odd.bvh(30, moving));
    let map = "hips=h1,h2 knees=k1,k2 shoulders=s1,s2 elbows=e1,e2";
    let (o, out) = run(dir.path(), &clip, 0, 29, &["--metric", "lee", "--joint-map", map]);
    assert_ok(&o);
    // The same motion under Daz names and the built-in profile gives the same distances.
    let daz = Skel { root: "pelvis", root_position: true, chains: DAZ_CHAINS };
    let named = write(dir.path(), "daz.bvh", &daz.bvh(30, moving));
    let mapped = distances(dir.path(), &out);
    std::fs::remove_dir_all(&out).unwrap();
    let (o, out) = run(dir.path(), &named, 0, 29, &["--metric", "lee"]);
    assert_ok(&o);
    assert_eq!(mapped, distances(dir.path(), &out));
    std::fs::remove_dir_all(&out).unwrap();

    for bad in ["hips=h1,h2", "hips=h1 knees=k1,k2", "feet=a,b", "hips=h1,h1 knees=k1,k2"] {
        let (o, out) = run(dir.path(), &clip, 0, 29, &["--metric", "lee", "--joint-map", bad]);
        assert_bad_input(&o, &out, &["--joint-map"]);
    }
    let dup = "hips=h1,h1 knees=k1,k2 shoulders=s1,s2 elbows=e1,e2";
    let (o, out) = run(dir.path(), &clip, 0, 29, &["--metric", "lee", "--joint-map", dup]);
    assert_bad_input(&o, &out, &["`h1` twice"]);
}

/// A root with only rotation channels: its position is 0 in every frame. Defined: the run
/// works with L2 and Lee, with global degrees of freedom included or excluded; the root is
/// also held still here, so including them adds nothing (the same distances); and the BVH
/// written keeps the three-channel root.
#[test]
fn root_without_position_channels() {
    let dir = tempfile::tempdir().unwrap();
    let skel = Skel { root: "hip", root_position: false, chains: DAZ_CHAINS };
    let clip = write(
        dir.path(),
        "norootpos.bvh",
        &skel.bvh(30, |i, c| if c < 3 { 0.0 } else { moving(i, c) }),
    );
    let mut runs = Vec::new();
    for global in ["include", "exclude"] {
        for metric in ["l2", "lee"] {
            let (o, out) = run(dir.path(), &clip, 0, 29, &["--global", global, "--metric", metric]);
            assert_ok(&o);
            let bvh = std::fs::read_to_string(out.join("resequenced.bvh")).unwrap();
            let root = bvh.lines().nth(4).unwrap().trim();
            assert_eq!(root, "CHANNELS 3 Zrotation Yrotation Xrotation", "{bvh:.200}");
            runs.push((global, metric, distances(dir.path(), &out)));
            std::fs::remove_dir_all(&out).unwrap();
        }
    }
    // A still root adds nothing: include and exclude give the same distances.
    assert_eq!(runs[0].2, runs[2].2, "l2");
    assert_eq!(runs[1].2, runs[3].2, "lee");
}

// ---------- 2. determinism ----------

/// Every file of a run directory, report.json with its timings removed.
fn run_files(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let mut bytes = std::fs::read(e.path()).unwrap();
            if name == "report.json" {
                let mut r: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                r.as_object_mut().unwrap().remove("stage_seconds").unwrap();
                bytes = serde_json::to_vec(&r).unwrap();
            }
            (name, bytes)
        })
        .collect();
    files.sort();
    files
}

fn assert_deterministic(clip: &str, extra: &[&str], runs: &[&[&str]]) {
    let dir = tempfile::tempdir().unwrap();
    let mut first: Option<Vec<(String, Vec<u8>)>> = None;
    for (i, threads) in runs.iter().enumerate() {
        let out = dir.path().join(format!("run{i}"));
        let mut args: Vec<&str> = threads.to_vec();
        args.extend_from_slice(&["run", clip, "-o", s(&out)]);
        args.extend_from_slice(extra);
        assert_ok(&reseq(&args));
        let files = run_files(&out);
        let expected = if args.contains(&"--paper") { 10 } else { 11 };
        assert_eq!(files.len(), expected, "{:?}", files.iter().map(|f| &f.0).collect::<Vec<_>>());
        match &first {
            None => first = Some(files),
            Some(want) => {
                for ((name, a), (_, b)) in want.iter().zip(&files) {
                    assert!(a == b, "{clip}: {name} differs between run 0 and run {i} {threads:?}");
                }
            }
        }
    }
}

#[test]
fn runs_are_identical_across_repeats_and_thread_counts() {
    let st_lee = ["--start", "0", "--end", "300", "--method", "st-isomap", "--metric", "lee"];
    let runs: &[&[&str]] = &[&[], &[], &["--threads", "1"], &["--threads", "2"]];
    assert_deterministic(&fixture("dance.bvh"), &st_lee, runs);
    let reweight = [
        "--start",
        "10",
        "--end",
        "200",
        "--method",
        "st-isomap",
        "--st-variant",
        "reweight",
        "--frames",
        "250",
        "--global",
        "include",
    ];
    assert_deterministic(
        &fixture("dance.bvh"),
        &reweight,
        &[&["--threads", "1"], &["--threads", "2"]],
    );

    let Some(mocap) = shared_mocap() else { return };
    let clip = mocap.join("cmu/bvh/16_15.bvh");
    let real = ["--start", "0", "--end", "400", "--method", "st-isomap", "--metric", "lee"];
    assert_deterministic(s(&clip), &real, &[&["--threads", "1"], &["--threads", "2"]]);
}

// ---------- 3. atomic outputs ----------

/// A long synthetic clip: the motion of walk.bvh played `times` times over.
fn long_clip(dir: &Path, times: usize) -> (PathBuf, usize) {
    let walk = std::fs::read_to_string(fixture("walk.bvh")).unwrap();
    let (head, motion) = walk.split_once("MOTION\n").unwrap();
    let mut lines = motion.lines();
    let frames: usize = lines.next().unwrap()["Frames:".len()..].trim().parse().unwrap();
    let frame_time = lines.next().unwrap();
    let rows: Vec<&str> = lines.filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(rows.len(), frames);
    let mut t = format!("{head}MOTION\nFrames: {}\n{frame_time}\n", frames * times);
    for _ in 0..times {
        for r in &rows {
            t += r;
            t += "\n";
        }
    }
    (write(dir, "long.bvh", &t), frames * times)
}

/// Files in `dir` that are not in `expected`: they must all be hidden temporary files
/// (`.reseq-*`), which no reader takes for an output.
fn assert_only_hidden_strays(dir: &Path, expected: &[&str]) -> usize {
    let mut strays = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if expected.contains(&name.as_str()) {
            continue;
        }
        assert!(name.starts_with(".reseq-"), "unexpected file {name} in {}", dir.display());
        strays += 1;
    }
    strays
}

/// `reseq metric` killed (SIGKILL) at several moments while it computes and writes a
/// distances.art of tens of MB: the destination then holds the previous complete file or the
/// new complete file, never a part; stray temporaries are hidden `.reseq-*` files; and a
/// re-run completes with the same bytes as an undisturbed run.
#[test]
fn killed_metric_leaves_the_old_file_or_the_new_one() {
    let dir = tempfile::tempdir().unwrap();
    let (clip, n) = long_clip(dir.path(), 7);
    let p = |name: &str| dir.path().join(name);
    assert_ok(&reseq(&["parse", s(&clip), "--lead-in", "keep", "-o", s(&p("m.art"))]));
    assert_ok(&reseq(&["tangent", s(&p("m.art")), "-o", s(&p("t.art"))]));
    // The complete new output, and a different complete file standing for the previous one.
    let metric = |out: &Path, extra: &[&str]| -> Vec<String> {
        let mut args = vec!["metric".into(), p("m.art"), p("t.art"), "-o".into(), out.into()];
        args.extend(extra.iter().map(PathBuf::from));
        args.iter().map(|a| s(a).to_owned()).collect()
    };
    let reseq = |args: Vec<String>| reseq(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let t0 = std::time::Instant::now();
    assert_ok(&reseq(metric(&p("new.art"), &["--metric", "lee"])));
    let full_time = t0.elapsed();
    assert_ok(&reseq(metric(&p("old.art"), &[])));
    let new = std::fs::read(p("new.art")).unwrap();
    let old = std::fs::read(p("old.art")).unwrap();
    assert!(new.len() as u64 > 8 * (n * n) as u64 && new.len() > 20 << 20, "{} bytes", new.len());
    assert_ne!(new, old);

    let out_dir = p("dest");
    std::fs::create_dir(&out_dir).unwrap();
    let dest = out_dir.join("distances.art");
    let (mut saw_old, mut saw_new, mut strays) = (0, 0, 0);
    let steps = 12;
    for step in 0..=steps {
        std::fs::write(&dest, &old).unwrap();
        let delay = full_time.mul_f64(step as f64 / steps as f64);
        let mut child = Command::new(env!("CARGO_BIN_EXE_reseq"))
            .args(metric(&dest, &["--metric", "lee"]))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(delay);
        child.kill().unwrap(); // SIGKILL on unix; Ok even if it already exited
        child.wait().unwrap();
        let now = std::fs::read(&dest).unwrap();
        if now == old {
            saw_old += 1;
        } else {
            assert!(now == new, "after a kill at {delay:?} the file is neither old nor new");
            saw_new += 1;
        }
        strays += assert_only_hidden_strays(&out_dir, &["distances.art"]);
    }
    eprintln!("kills: {saw_old} left the old file, {saw_new} the new one; {strays} strays seen");
    assert!(saw_old > 0, "no kill landed before the rename: the test tested nothing");
    // Strays from the kills do not stop a re-run, which completes with the new bytes.
    assert_ok(&reseq(metric(&dest, &["--metric", "lee"])));
    assert_eq!(std::fs::read(&dest).unwrap(), new);
    // And the artifact reads back.
    assert_ok(&reseq(vec!["inspect".into(), s(&dest).into()]));
}

/// `reseq run` killed at several moments: a new output folder either does not exist or holds
/// every file of a complete run; an existing one keeps all of its previous files until the
/// new ones are all complete, and holds report.json only when every file is from one run.
#[test]
fn killed_run_leaves_no_partial_folder() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("dance.bvh");
    let out = dir.path().join("out");
    let args = |out: &Path| -> Vec<String> {
        ["run", &clip, "--start", "0", "--end", "300", "--metric", "lee", "-o", s(out)]
            .iter()
            .map(|a| a.to_string())
            .collect()
    };
    let t0 = std::time::Instant::now();
    assert_ok(&reseq(&args(&out).iter().map(String::as_str).collect::<Vec<_>>()));
    let full_time = t0.elapsed();
    let complete = run_files(&out);
    // The ten files of every run, and output.art: the default post-processes.
    assert_eq!(complete.len(), 11);
    std::fs::remove_dir_all(&out).unwrap();

    let kill_at = |delay: Duration| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_reseq"))
            .args(args(&out))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(delay);
        child.kill().unwrap();
        child.wait().unwrap();
    };
    let steps = 10;
    let (mut absent, mut whole) = (0, 0);
    for step in 0..=steps {
        kill_at(full_time.mul_f64(step as f64 / steps as f64));
        if out.exists() {
            assert_eq!(run_files(&out), complete, "a killed run left a partial folder");
            whole += 1;
            std::fs::remove_dir_all(&out).unwrap();
        } else {
            absent += 1;
        }
        // Only the hidden staging folders of killed runs may be left next to it.
        assert_only_hidden_strays(dir.path(), &[]);
    }
    eprintln!("kills of a new folder: {absent} left nothing, {whole} a complete run");
    assert!(absent > 0);

    // Into a folder that already holds a run of other settings (and a file of the user's).
    let other = ["run", &clip, "--start", "5", "--end", "100", "-o", s(&out)];
    assert_ok(&reseq(&other));
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let previous = run_files(&out);
    for step in 0..=steps {
        kill_at(full_time.mul_f64(step as f64 / steps as f64));
        let now = run_files(&out);
        assert!(now.iter().any(|f| f.0 == "notes.txt"), "the user's file was lost");
        // Every file is whole: the previous run's or the new run's.
        for f in &now {
            assert!(previous.contains(f) || complete.contains(f), "{} is partial", f.0);
        }
        if now.iter().any(|f| f.0 == "report.json") {
            // The new run's files and the user's.
            let whole = complete.len() + 1;
            assert!(now == previous || now.len() == whole, "report.json beside a mix of runs");
            let from_new: Vec<_> = now.iter().filter(|f| complete.contains(f)).collect();
            assert!(
                now == previous || from_new.len() == complete.len(),
                "report.json is present but not every file is from the new run"
            );
        }
        // Restore the previous run for the next kill.
        std::fs::remove_dir_all(&out).unwrap();
        assert_ok(&reseq(&other));
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
    }
    // A re-run completes.
    assert_ok(&reseq(&args(&out).iter().map(String::as_str).collect::<Vec<_>>()));
    let mut want = complete.clone();
    want.push(("notes.txt".into(), b"mine".to_vec()));
    want.sort();
    assert_eq!(run_files(&out), want);
}

// ---------- 4. limits and the memory budget ----------

/// Each BVH limit, set below what a small clip needs, is an error naming the file and the
/// flag that raises it; at exactly what the clip needs, it runs.
#[test]
fn bvh_limits_name_the_flag_that_raises_them() {
    let dir = tempfile::tempdir().unwrap();
    let text = PLAIN.bvh(30, moving);
    let clip = write(dir.path(), "c.bvh", &text);
    let size = text.len().to_string();
    let smaller = (text.len() - 1).to_string();
    // The clip: 3 joints, nested 3 deep (hip > a > b), 12 channels.
    for (flag, enough, too_small) in [
        ("--max-file-bytes", size.as_str(), smaller.as_str()),
        ("--max-joints", "3", "2"),
        ("--max-depth", "3", "2"),
        ("--max-channels", "12", "11"),
    ] {
        let (o, out) = run(dir.path(), &clip, 0, 29, &[flag, too_small]);
        assert_bad_input(&o, &out, &["c.bvh", flag, too_small]);
        let o = reseq(&["parse", s(&clip), flag, too_small, "-o", s(&dir.path().join("m.art"))]);
        assert_bad_input(&o, &dir.path().join("m.art"), &["c.bvh", flag]);
        let (o, out) = run(dir.path(), &clip, 0, 29, &[flag, enough]);
        assert_ok(&o);
        std::fs::remove_dir_all(&out).unwrap();
    }
}

/// The bytes a budget error says are needed (`needs about N bytes`).
fn needed_bytes(o: &Output) -> u64 {
    let t = text(o);
    let at = t.find("needs about ").unwrap_or_else(|| panic!("no estimate in: {t}"));
    t[at + 12..].split(' ').next().unwrap().parse().unwrap()
}

/// The memory budget: each dense stage needs at least `n * n * 8 * buffers` bytes (1 matrix
/// for metric and geodesic, 3 for mds, 4 for `run`, which keeps the distances and geodesics),
/// plus the matrix products' scratch (issue 14); a budget one byte below the estimate is an
/// error giving the bytes needed, the budget and the flags that avoid it; exactly the
/// estimate runs.
#[test]
fn memory_budget_is_checked_before_the_dense_stages() {
    let dir = tempfile::tempdir().unwrap();
    let n = 30u64;
    let clip = write(dir.path(), "c.bvh", &PLAIN.bvh(n as usize, moving));
    let need = |buffers: u64| n * n * 8 * buffers;
    let (o, _) = run(dir.path(), &clip, 0, 29, &["--lead-in", "keep", "--max-memory", "1"]);
    let estimate = needed_bytes(&o);
    assert!(estimate >= need(4), "{estimate}");
    let (o, out) = run(
        dir.path(),
        &clip,
        0,
        29,
        &["--lead-in", "keep", "--max-memory", &(estimate - 1).to_string()],
    );
    let (needed, budget) = (estimate.to_string(), (estimate - 1).to_string());
    assert_bad_input(&o, &out, &[&needed, &budget, "--max-memory", "--every", "30 frames"]);
    let (o, out) = run(dir.path(), &clip, 0, 29, &["--lead-in", "keep", "--max-memory", &needed]);
    assert_ok(&o);

    // The stage commands, on the run's own artifacts.
    let a = |name: &str| s(&out.join(name)).to_owned();
    let x = dir.path().join("x.art");
    let cases: [(Vec<String>, u64, &str); 3] = [
        (vec!["metric".into(), a("motion.art"), a("tangent.art")], 1, "metric"),
        (vec!["geodesic".into(), a("graph.art")], 1, "geodesic"),
        (vec!["mds".into(), a("geodesics.art")], 3, "mds"),
    ];
    for (cmd, buffers, stage) in cases {
        let mut args: Vec<String> = cmd.clone();
        args.extend(["-o".into(), s(&x).into(), "--max-memory".into()]);
        let with = |budget: u64| {
            let mut v = args.clone();
            v.push(budget.to_string());
            reseq(&v.iter().map(String::as_str).collect::<Vec<_>>())
        };
        let estimate = needed_bytes(&with(1));
        assert!(estimate >= need(buffers), "{stage}: {estimate}");
        let o = with(estimate - 1);
        assert_bad_input(&o, &x, &[stage, &estimate.to_string(), "--max-memory", "--every"]);
        assert_ok(&with(estimate));
        std::fs::remove_file(&x).unwrap();
    }
    // min-k runs the metric stage too.
    let o = reseq(&["min-k", s(&clip), "--max-memory", "100"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--max-memory"), "{}", text(&o));
}

/// Extreme but accepted settings: each stage that cannot cope says so itself, naming what to
/// change, instead of writing an artifact the next stage rejects (a divisor so small that a
/// graph weight overflows) or failing deep in a library (distances whose squares overflow in
/// MDS, which gave a bare "NoConvergence").
#[test]
fn overflowing_settings_fail_at_the_stage_that_overflows() {
    let dir = tempfile::tempdir().unwrap();
    let clip = write(dir.path(), "c.bvh", &PLAIN.bvh(30, moving));
    for flag in ["--c-atn", "--c-ctn"] {
        let (o, out) = run(dir.path(), &clip, 0, 29, &["--method", "st-isomap", flag, "1e-320"]);
        assert_bad_input(&o, &out, &["graph stage", "not finite", flag]);
    }
    let walk = PathBuf::from(fixture("walk.bvh"));
    let (o, out) =
        run(dir.path(), &walk, 0, 100, &["--metric", "lee", "--velocity-weight", "1e160"]);
    assert_bad_input(&o, &out, &["mds stage", "too large"]);
}
