//! The `reseq` binary as a user meets it: success paths, bad input, exit codes, no partial
//! output.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::path::Path;
use std::process::{Command, Output};

const RUN_FILES: [&str; 10] = [
    "motion.art",
    "tangent.art",
    "distances.art",
    "graph.art",
    "geodesics.art",
    "embedding.art",
    "path.art",
    "resequenced.bvh",
    "report.json",
    "report.html",
];

#[test]
fn demo_runs_on_the_embedded_clip() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = reseq(&["demo", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    for f in RUN_FILES {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(text(&o).contains("resequenced.bvh"));
}

#[test]
fn run_writes_every_artifact_and_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = reseq(&[
        "run",
        &fixture("walk.bvh"),
        "--start",
        "5",
        "--end",
        "300",
        "--method",
        "st-isomap",
        "--metric",
        "lee",
        "--frames",
        "320",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let path: Vec<u64> =
        report["path"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(path.first(), Some(&5));
    assert_eq!(path.last(), Some(&300));
    // The default (motion-graph playback) meets --frames within 2%.
    assert!(path.len().abs_diff(320) <= 6, "{} frames", path.len());
    assert_eq!(report["path_length"].as_u64(), Some(path.len() as u64));
    assert!(report["k"].as_u64().unwrap() >= report["min_k"].as_u64().unwrap());
    assert_eq!(report["residual_variance"].as_array().unwrap().len(), 10);
    assert!(report["stage_seconds"].as_array().unwrap().len() >= 7);

    // Every artifact can be inspected and the matrices exported.
    for f in &RUN_FILES[..7] {
        let o = reseq(&["inspect", out.join(f).to_str().unwrap()]);
        assert!(o.status.success(), "{f}: {}", text(&o));
        assert!(text(&o).contains("digest:"));
    }
    let npy = dir.path().join("emb.npy");
    let o = reseq(&[
        "export",
        out.join("embedding.art").to_str().unwrap(),
        "-o",
        npy.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read(&npy).unwrap().starts_with(b"\x93NUMPY"));
}

#[test]
fn stage_commands_reproduce_run_byte_for_byte_and_reuse() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let clip = fixture("run.bvh");
    let o = reseq(&[
        "run",
        &clip,
        "--start",
        "0",
        "--end",
        "200",
        "--metric",
        "lee",
        "-o",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s = |n: &str| dir.path().join(n).display().to_string();
    let steps: Vec<Vec<String>> = vec![
        vec!["parse".into(), clip.clone(), "-o".into(), s("motion.art")],
        vec!["tangent".into(), s("motion.art"), "-o".into(), s("tangent.art")],
        vec![
            "metric".into(),
            s("motion.art"),
            s("tangent.art"),
            "--metric".into(),
            "lee".into(),
            "-o".into(),
            s("distances.art"),
        ],
        vec!["graph".into(), s("distances.art"), "-o".into(), s("graph.art")],
        vec!["geodesic".into(), s("graph.art"), "-o".into(), s("geodesics.art")],
        vec!["mds".into(), s("geodesics.art"), "-o".into(), s("embedding.art")],
        vec![
            "sequence".into(),
            s("graph.art"),
            s("embedding.art"),
            "--start".into(),
            "0".into(),
            "--end".into(),
            "200".into(),
            "--motion".into(),
            s("motion.art"),
            "-o".into(),
            s("path.art"),
        ],
        // The default post-processing: re-integrated root, inertialized jumps.
        vec!["postprocess".into(), s("motion.art"), s("path.art"), "-o".into(), s("output.art")],
        vec!["write-bvh".into(), s("output.art"), "-o".into(), s("resequenced.bvh")],
    ];
    for step in &steps {
        let args: Vec<&str> = step.iter().map(String::as_str).collect();
        let o = reseq(&args);
        assert!(o.status.success(), "{step:?}: {}", text(&o));
    }
    for f in RUN_FILES[..8].iter().chain(&["output.art"]) {
        assert_eq!(
            std::fs::read(run.join(f)).unwrap(),
            std::fs::read(dir.path().join(f)).unwrap(),
            "{f} differs"
        );
    }
    // With --reuse an unchanged stage is skipped; a changed setting re-runs it.
    let o = reseq(&["tangent", &s("motion.art"), "-o", &s("tangent.art"), "--reuse"]);
    assert!(text(&o).starts_with("reused"), "{}", text(&o));
    let o = reseq(&[
        "tangent",
        &s("motion.art"),
        "--global",
        "include",
        "-o",
        &s("tangent.art"),
        "--reuse",
    ]);
    assert!(text(&o).starts_with("ran"), "{}", text(&o));
}

#[test]
fn every_malformed_bvh_is_a_clear_error() {
    let bad = repo().join("fixtures/bad");
    let mut files: Vec<_> = std::fs::read_dir(&bad).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(files.len() >= 20, "only {} bad fixtures", files.len());
    for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "bvh")) {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let o = reseq(&[
            "run",
            f.to_str().unwrap(),
            "--start",
            "0",
            "--end",
            "1",
            "-o",
            out.to_str().unwrap(),
        ]);
        let name = f.file_name().unwrap().to_str().unwrap();
        assert_bad_input(&o, &out, &[name]);
    }
}

#[test]
fn every_malformed_artifact_is_a_clear_error() {
    let bad = repo().join("fixtures/bad");
    let mut files: Vec<_> = std::fs::read_dir(&bad).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|f| f.extension().is_some_and(|e| e == "art"));
    files.sort();
    assert!(files.len() >= 8, "only {} bad artifacts", files.len());
    for f in &files {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("tangent.art");
        let o = reseq(&["tangent", f.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let name = f.file_name().unwrap().to_str().unwrap();
        assert_bad_input(&o, &out, &[name]);
    }
}

#[test]
fn bad_artifacts_and_settings_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let o = reseq(&[
        "run",
        &fixture("walk.bvh"),
        "--start",
        "0",
        "--end",
        "100",
        "-o",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("x.art");
    let graph = run.join("graph.art");

    // The wrong kind.
    let o = reseq(&["tangent", graph.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_bad_input(&o, &out, &["graph.art", "expected a motion"]);
    // One flipped byte.
    let corrupt = dir.path().join("corrupt.art");
    let mut bytes = std::fs::read(&graph).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&corrupt, &bytes).unwrap();
    let o = reseq(&["geodesic", corrupt.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_bad_input(&o, &out, &["corrupt.art", "corrupted"]);
    // Truncated.
    std::fs::write(&corrupt, &bytes[..mid]).unwrap();
    let o = reseq(&["geodesic", corrupt.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_bad_input(&o, &out, &["corrupt.art", "truncated"]);
    // Start or end out of range.
    let out_dir = dir.path().join("o2");
    let o = reseq(&[
        "run",
        &fixture("walk.bvh"),
        "--start",
        "0",
        "--end",
        "100000",
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    assert_bad_input(&o, &out_dir, &["--end 100000", "out of range"]);
    // Impossible parameters.
    let o = reseq(&[
        "run",
        &fixture("walk.bvh"),
        "--start",
        "0",
        "--end",
        "10",
        "--dims",
        "11",
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    assert_bad_input(&o, &out_dir, &["--dims"]);
    let o = reseq(&[
        "run",
        &fixture("walk.bvh"),
        "--start",
        "0",
        "--end",
        "10",
        "--k",
        "0",
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    assert_bad_input(&o, &out_dir, &["--k"]);
    // A disconnected graph names its components and the k that would connect it.
    let o = reseq(&[
        "run",
        &fixture("dance.bvh"),
        "--start",
        "0",
        "--end",
        "10",
        "--k",
        "1",
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    assert_bad_input(&o, &out_dir, &["components"]);
    // A missing input file.
    let o = reseq(&[
        "run",
        "no-such-clip.bvh",
        "--start",
        "0",
        "--end",
        "1",
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    assert_bad_input(&o, &out_dir, &["no-such-clip.bvh"]);
    // Usage errors are status 2 as well.
    assert_eq!(reseq(&["run"]).status.code(), Some(2));
}

/// The command of the "done when", read back by an independent reader (bvhio, in
/// the venv `.ci/run` creates; `RESEQ_PYTHON` points at its python).
/// Settings with a few words or a number (`--k`, `--dims`, `--lead-in`, `--neighbours`) are
/// parsed once, by clap, into the owning crate's type: a bad value is a usage error (exit 2)
/// that names the flag and says what it takes, on every command that has the flag, before
/// anything is read or written.
#[test]
fn worded_settings_are_typed_values_with_their_messages() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let walk = fixture("walk.bvh");
    for (flag, value, says) in [
        ("--k", "x", "`x` is not `auto` or a whole number of neighbours >= 1"),
        ("--k", "0", "`0` is not `auto` or a whole number of neighbours >= 1"),
        ("--dims", "11", "`11` is not `auto` or a number of dimensions from 1 to 10"),
        ("--lead-in", "maybe", "`maybe` is not `auto`, `keep` or a number of frames"),
        ("--neighbours", "0", "`0` is not `all`, `auto` or a number of neighbours of at least 1"),
    ] {
        let o = reseq(&["run", &walk, "-s", "1", "-e", "2", flag, value, "-o", s(&out)]);
        let all = text(&o);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {all}");
        assert!(all.contains(&format!("invalid value '{value}' for '{flag} ")), "{all}");
        assert!(all.contains(says), "{flag} {value}: {all}");
        assert!(!out.exists());
    }
    let o = reseq(&["quality", &walk, "--lead-in", "maybe"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("`maybe` is not `auto`, `keep` or a number of frames"));
    // The words and numbers each type takes.
    for ok in [["--k", "auto"], ["--k", "7"], ["--dims", "10"], ["--lead-in", "keep"]] {
        let o = reseq(&["run", &walk, "-s", "1", "-e", "30", ok[0], ok[1], "-o", s(&out)]);
        assert!(o.status.success(), "{ok:?}: {}", text(&o));
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn walk_16_15_st_isomap_lee_read_by_an_independent_reader() {
    let Some(mocap) = shared_mocap() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let clip = mocap.join("cmu/bvh/16_15.bvh");
    let o = reseq(&[
        "run",
        clip.to_str().unwrap(),
        "--start",
        "0",
        "--end",
        "400",
        "--method",
        "st-isomap",
        "--metric",
        "lee",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let frames = report["path_length"].as_u64().unwrap();
    assert_eq!(report["lead_in_dropped"][0].as_u64(), Some(5), "16_15 drops its lead-in");
    let Some(python) = std::env::var_os("RESEQ_PYTHON") else {
        if std::env::var_os("RESEQ_REQUIRE_SHARED").is_some() {
            panic!("RESEQ_PYTHON is not set: .ci/run sets it to a venv with bvhio");
        }
        eprintln!("SKIP: RESEQ_PYTHON not set, independent reader check skipped");
        return;
    };
    let script = repo().join("tests/read_bvh.py");
    let o = Command::new(python).arg(script).arg(out.join("resequenced.bvh")).output().unwrap();
    assert!(o.status.success(), "bvhio failed: {}", text(&o));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains(&format!("frames={frames} ")), "bvhio saw: {said}");
    assert!(said.contains("joints=43 "), "bvhio saw: {said}");
}

fn run_to(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", "--start", "5", "--end", "300"];
    let clip = fixture("walk.bvh");
    args.push(&clip);
    args.extend_from_slice(extra);
    let out = out.to_str().unwrap();
    args.extend(["-o", out]);
    reseq(&args)
}

/// Neighbour lists instead of the matrix: neighbours.art replaces distances.art, and with the
/// Lee metric (whose list entries are the matrix's bits) the re-sequenced clip is the same
/// byte for byte, for Isomap and ST-Isomap.
#[test]
fn run_with_neighbour_lists_gives_the_dense_result() {
    let dir = tempfile::tempdir().unwrap();
    for method in [&["--method", "isomap"][..], &["--method", "st-isomap", "--tvwin", "2"]] {
        let dense = dir.path().join("dense");
        let lists = dir.path().join("lists");
        let common = [method, &["--metric", "lee", "--k", "6"]].concat();
        let o = run_to(&dense, &[&common[..], &["--neighbours", "all"]].concat());
        assert!(o.status.success(), "{}", text(&o));
        let o = run_to(&lists, &[&common[..], &["--neighbours", "200"]].concat());
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("neighbours.art"), "{}", text(&o));
        assert!(lists.join("neighbours.art").is_file());
        assert!(!lists.join("distances.art").exists());
        assert!(dense.join("distances.art").is_file());
        assert_eq!(
            std::fs::read(dense.join("resequenced.bvh")).unwrap(),
            std::fs::read(lists.join("resequenced.bvh")).unwrap(),
            "{method:?}"
        );
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(lists.join("report.json")).unwrap())
                .unwrap();
        assert_eq!(report["settings"]["neighbours"].as_u64(), Some(200));
        let o = reseq(&["inspect", lists.join("neighbours.art").to_str().unwrap()]);
        assert!(text(&o).contains("x 200 nearest lee distances"), "{}", text(&o));
        std::fs::remove_dir_all(&dense).unwrap();
        std::fs::remove_dir_all(&lists).unwrap();
    }
}

/// The stage commands: metric keeps K, graph reads either kind, and asks for more when k
/// needs more than was kept.
#[test]
fn graph_from_short_lists_says_how_many_to_keep() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let o = run_to(&run, &["--metric", "l2", "--k", "6"]);
    assert!(o.status.success(), "{}", text(&o));
    let a = |n: &str| run.join(n).display().to_string();
    let nb = dir.path().join("nb.art").display().to_string();
    let o = reseq(&["metric", &a("motion.art"), &a("tangent.art"), "--neighbours", "7", "-o", &nb]);
    assert!(o.status.success(), "{}", text(&o));
    let g = dir.path().join("g.art");
    let o = reseq(&["graph", &nb, "--k", "8", "-o", g.to_str().unwrap()]);
    assert_bad_input(&o, &g, &["k = 8", "the 7", "--neighbours 8"]);
    let o = reseq(&["graph", &nb, "--k", "6", "-o", g.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // The same graph as the run's, but for the input it records.
    let edges = |p: &str| {
        let o = reseq(&["inspect", p]);
        text(&o).lines().find(|l| l.starts_with("shape:")).unwrap().to_owned()
    };
    assert_eq!(edges(g.to_str().unwrap()), edges(&a("graph.art")));
    for bad in ["0", "many", "1.5"] {
        let x = dir.path().join("x.art");
        let o = reseq(&[
            "metric",
            &a("motion.art"),
            &a("tangent.art"),
            "--neighbours",
            bad,
            "-o",
            x.to_str().unwrap(),
        ]);
        assert_bad_input(&o, &x, &["--neighbours"]);
    }
}

/// Above 5000 nodes `run` writes no n x n artifact unless --keep-artifacts, and its f32
/// route embeds like the f64 one (R(1..10) within 1e-4); --connect joins the three clips'
/// components (it needs the matrix, which is then not written either).
#[test]
fn run_above_5000_nodes_writes_n_by_n_artifacts_only_when_asked() {
    let Some(dir) = shared_mocap() else { return };
    let clips: Vec<String> = ["14_08", "60_01", "05_20"]
        .iter()
        .map(|c| dir.join(format!("cmu/bvh/{c}.bvh")).display().to_string())
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| {
        let out = tmp.path().join(name);
        let mut args = vec!["run", "--start", "0", "--end", "3000", "--paper", "--k", "10"];
        args.extend(clips.iter().map(String::as_str));
        args.extend(["--neighbours", "all", "--connect", "--dims", "4", "-o", s(&out)]);
        args.extend_from_slice(extra);
        let o = reseq(&args);
        assert_ok(&o);
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        (out, text(&o), report)
    };
    let (compact, said, report) = run("compact", &[]);
    assert!(report["kept_frames"].as_u64().unwrap() > 5000, "{report}");
    for f in ["geodesics.art", "distances.art"] {
        assert!(!compact.join(f).exists(), "{f}");
        assert!(!said.contains(f), "{said}");
    }
    assert!(compact.join("embedding.art").is_file());
    let (kept, said, full) = run("kept", &["--keep-artifacts"]);
    for f in ["geodesics.art", "distances.art"] {
        assert!(kept.join(f).is_file(), "{f}");
        assert!(said.contains(f), "{said}");
    }
    let r = |v: &serde_json::Value| -> Vec<f64> {
        serde_json::from_value(v["residual_variance"].clone()).unwrap()
    };
    let (a, b) = (r(&report), r(&full));
    assert_eq!(a.len(), 10);
    for (d, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!((x - y).abs() <= 1e-4, "R({}): {x} vs {y}", d + 1);
    }
}

/// The clips of a library are read in command-line order and parsed in parallel: the error
/// reported is the first in command-line order, whether it comes from parsing or reading.
#[test]
fn a_library_reports_its_first_bad_clip_in_command_line_order() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (walk, bad) = (fixture("walk.bvh"), fixture("bad/inf_value.bvh"));
    let missing = dir.path().join("missing.bvh").display().to_string();
    let run = |clips: &[&str]| {
        let mut args = vec!["run"];
        args.extend_from_slice(clips);
        args.extend(["--start", "0", "--end", "10", "-o", s(&out)]);
        reseq(&args)
    };
    // A clip that does not parse before one that cannot be read: the parse error.
    let o = run(&[&walk, &bad, &missing]);
    assert_bad_input(&o, &out, &["inf_value.bvh"]);
    assert!(!text(&o).contains("missing.bvh"), "{}", text(&o));
    // One that cannot be read before one that does not parse: the read error.
    let o = run(&[&walk, &missing, &bad]);
    assert!(text(&o).contains("missing.bvh"), "{}", text(&o));
    assert!(!text(&o).contains("inf_value.bvh"), "{}", text(&o));
    assert!(!out.exists());
    // Several good clips in parallel make one library, in order.
    let o = run(&[&walk, &walk, &walk]);
    assert_ok(&o);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["lead_in_dropped"].as_array().map(Vec::len), Some(3), "{report}");
}
