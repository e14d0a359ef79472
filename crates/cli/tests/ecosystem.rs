//! The `reseq` binary among other tools: CSV with headers that Python reads, every artifact
//! exportable, JSON from `min-k` and `inspect`, versions in report.json, shell completions,
//! the man page, sizes with units, short flags and aliases, and `-` for standard input.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Command;

/// A small run of run.bvh (frames 0 -> 200) into `dir/NAME`, with extra flags.
fn small_run(dir: &Path, name: &str, clip: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let mut args = vec!["run", clip, "--start", "0", "--end", "200", "-o", s(&out)];
    args.extend_from_slice(extra);
    assert_ok(&reseq(&args));
    out
}

fn export_csv(art: &Path, csv: &Path) -> String {
    assert_ok(&reseq(&["export", s(art), "--format", "csv", "-o", s(csv)]));
    std::fs::read_to_string(csv).unwrap()
}

/// The `Joint.Channel` names of a BVH's hierarchy, read from its text: each ROOT/JOINT line
/// names a joint, and the CHANNELS line after it lists that joint's channels.
fn bvh_channel_names(bvh: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut joint = String::new();
    for line in bvh.lines().map(str::trim) {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.first() {
            Some(&("ROOT" | "JOINT")) => joint = words[1].to_owned(),
            Some(&"CHANNELS") => {
                names.extend(words[2..].iter().map(|c| format!("{joint}.{c}")));
            }
            Some(&"MOTION") => break,
            _ => {}
        }
    }
    names
}

fn first_line(t: &str) -> &str {
    t.lines().next().unwrap()
}

#[test]
fn motion_csv_header_names_every_joint_channel_in_file_order() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("run.bvh");
    let art = dir.path().join("motion.art");
    assert_ok(&reseq(&["parse", &clip, "-o", s(&art)]));
    let csv = export_csv(&art, &dir.path().join("motion.csv"));
    let names = bvh_channel_names(&std::fs::read_to_string(&clip).unwrap());
    assert!(names.len() > 6, "{names:?}");
    assert_eq!(names[..3], ["hip.Xposition", "hip.Yposition", "hip.Zposition"]);
    assert_eq!(first_line(&csv), format!("frame,{}", names.join(",")));
    // One row per frame after the header, each with the frame and every channel.
    let frames = csv.lines().count() - 1;
    let inspect = reseq(&["inspect", s(&art), "--json"]);
    assert_ok(&inspect);
    let j: serde_json::Value = serde_json::from_slice(&inspect.stdout).unwrap();
    let shape = j["shape"].as_str().unwrap();
    assert!(shape.starts_with(&format!("{frames} frames x {} channels", names.len())), "{shape}");
    for (i, row) in csv.lines().skip(1).enumerate() {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), names.len() + 1);
        assert_eq!(cells[0], i.to_string());
    }
}

#[test]
fn every_artifact_exports_with_its_header_and_python_reads_them() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("run.bvh");
    let run = small_run(dir.path(), "run", &clip, &[]);
    let n = csv_rows(&export_csv(&run.join("motion.art"), &dir.path().join("m.csv")));

    let tangent = export_csv(&run.join("tangent.art"), &dir.path().join("t.csv"));
    assert!(first_line(&tangent).starts_with("frame,f0,f1,f2,"), "{}", first_line(&tangent));
    let distances = export_csv(&run.join("distances.art"), &dir.path().join("d.csv"));
    let frames: Vec<String> = (0..n).map(|i| i.to_string()).collect();
    assert_eq!(first_line(&distances), format!("frame,{}", frames.join(",")));
    let geodesics = export_csv(&run.join("geodesics.art"), &dir.path().join("g.csv"));
    assert_eq!(first_line(&geodesics), first_line(&distances));
    let embedding = export_csv(&run.join("embedding.art"), &dir.path().join("e.csv"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("report.json")).unwrap()).unwrap();
    let dims = report["dims"].as_u64().unwrap() as usize;
    let xs: Vec<String> = (1..=dims).map(|i| format!("x{i}")).collect();
    assert_eq!(first_line(&embedding), format!("frame,{}", xs.join(",")));

    // The path: index, frame, exactly report.json's path.
    let path = export_csv(&run.join("path.art"), &dir.path().join("p.csv"));
    let expected: Vec<String> = report["path"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, f)| format!("{i},{f}"))
        .collect();
    assert_eq!(path, format!("index,frame\n{}\n", expected.join("\n")));

    // The graph: each undirected edge once, lower frame first, k edges at least per frame.
    let graph = export_csv(&run.join("graph.art"), &dir.path().join("gr.csv"));
    assert_eq!(first_line(&graph), "from_frame,to_frame,weight");
    let mut seen = std::collections::BTreeSet::new();
    for row in graph.lines().skip(1) {
        let c: Vec<&str> = row.split(',').collect();
        let (a, b): (usize, usize) = (c[0].parse().unwrap(), c[1].parse().unwrap());
        assert!(a < b && b < n, "{row}");
        assert!(c[2].parse::<f64>().unwrap() >= 0.0);
        assert!(seen.insert((a, b)), "edge {a}-{b} twice");
    }
    let k = report["k"].as_u64().unwrap() as usize;
    assert!(seen.len() >= n * k / 2, "{} edges for {n} frames, k = {k}", seen.len());
    // A table has no .npy form: refused, nothing written.
    let npy = dir.path().join("gr.npy");
    let o = reseq(&["export", s(&run.join("graph.art")), "--format", "npy", "-o", s(&npy)]);
    assert_bad_input(&o, &npy, &["--format csv"]);
    // Without --format, the extension decides.
    assert_ok(&reseq(&["export", s(&run.join("path.art")), "-o", s(&dir.path().join("q.csv"))]));
    assert_eq!(std::fs::read_to_string(dir.path().join("q.csv")).unwrap(), path);

    // Neighbour lists: frame, rank, neighbour, distance; K rows per frame, nearest first.
    let m = dir.path().join("m.art");
    let t = dir.path().join("t.art");
    let nb = dir.path().join("nb.art");
    assert_ok(&reseq(&["parse", &clip, "-o", s(&m)]));
    assert_ok(&reseq(&["tangent", s(&m), "-o", s(&t)]));
    assert_ok(&reseq(&["metric", s(&m), s(&t), "--neighbours", "5", "-o", s(&nb)]));
    let lists = export_csv(&nb, &dir.path().join("nb.csv"));
    assert_eq!(first_line(&lists), "frame,rank,neighbour,distance");
    let rows: Vec<Vec<f64>> =
        lists.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), n * 5);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!((r[0], r[1]), ((i / 5) as f64, (i % 5 + 1) as f64));
        assert_ne!(r[2], r[0], "a frame is not its own neighbour");
        if i % 5 > 0 {
            assert!(r[3] >= rows[i - 1][3], "row {i}: not nearest first");
        }
    }

    // Python's csv module reads each file with its header: as many rows as frames.
    let Some(python) = python3() else { return };
    for (file, rows, column) in [
        ("m.csv", n, "hip.Xposition"),
        ("t.csv", n, "f0"),
        ("d.csv", n, "0"),
        ("e.csv", n, "x1"),
        ("nb.csv", n * 5, "distance"),
        ("p.csv", expected.len(), "frame"),
    ] {
        let script = "import csv, sys\n\
            rows = list(csv.DictReader(open(sys.argv[1], newline='')))\n\
            col = sys.argv[2]\n\
            assert all(r[col] is not None and float(r[col]) == float(r[col]) for r in rows)\n\
            print(len(rows), len(rows[0]))";
        let o = Command::new(&python)
            .args(["-c", script, s(&dir.path().join(file)), column])
            .output()
            .unwrap();
        assert_ok(&o);
        let cols =
            first_line(&std::fs::read_to_string(dir.path().join(file)).unwrap()).split(',').count();
        assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), format!("{rows} {cols}"), "{file}");
    }
}

/// Data rows of a CSV (past its header).
fn csv_rows(csv: &str) -> usize {
    csv.lines().count() - 1
}

/// python3 when it runs here; else a message and None (the reading-back check is skipped).
fn python3() -> Option<PathBuf> {
    match Command::new("python3").arg("-c").arg("import csv").output() {
        Ok(o) if o.status.success() => Some(PathBuf::from("python3")),
        _ => {
            eprintln!("SKIP: python3 not found: the CSV files were not read back by Python");
            None
        }
    }
}

#[test]
fn report_json_carries_the_tool_and_schema_versions() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path(), "run", &fixture("run.bvh"), &["--paper"]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["tool_version"].as_str(), Some(env!("CARGO_PKG_VERSION")));
    assert_eq!(report["schema_version"].as_u64(), Some(2));
}

#[test]
fn min_k_and_inspect_print_json() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("walk.bvh");
    let plain = reseq(&["min-k", &clip]);
    assert_ok(&plain);
    let json = reseq(&["min-k", &clip, "--json"]);
    assert_ok(&json);
    let j: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let k: u64 = String::from_utf8_lossy(&plain.stdout).trim().parse().unwrap();
    assert_eq!(j["k"].as_u64(), Some(k));
    assert_eq!(j["connectivity"].as_str(), Some("union"));
    let art = dir.path().join("motion.art");
    assert_ok(&reseq(&["parse", &clip, "-o", s(&art)]));
    let frames = j["frames"].as_u64().unwrap();

    let text_out = reseq(&["inspect", s(&art)]);
    assert_ok(&text_out);
    let o = reseq(&["inspect", s(&art), "--json"]);
    assert_ok(&o);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "digest",
            "file",
            "format_version",
            "inputs",
            "kind",
            "producer",
            "producer_version",
            "settings",
            "shape"
        ]
    );
    assert_eq!(j["kind"].as_str(), Some("motion"));
    let digest = j["digest"].as_str().unwrap();
    assert!(text(&text_out).contains(&format!("digest:   {digest}")), "{}", text(&text_out));
    assert_eq!(j["settings"]["source.0"].as_str(), Some(clip.as_str()));
    assert!(j["shape"].as_str().unwrap().starts_with(&format!("{frames} frames x ")));
}

#[test]
fn completions_name_the_subcommands_and_man_is_roff() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = reseq(&["completions", shell]);
        assert_ok(&o);
        let script = String::from_utf8(o.stdout).unwrap();
        for sub in ["run", "parse", "min-k", "export", "quality", "completions", "man"] {
            assert!(script.contains(sub), "{shell}: no `{sub}`");
        }
        if shell != "powershell" && shell != "elvish" {
            assert!(script.contains("max-memory"), "{shell}: no flags");
        }
    }
    let bash = String::from_utf8(reseq(&["completions", "bash"]).stdout).unwrap();
    assert!(bash.contains("complete -F _reseq"), "not a bash completion");
    let fish = String::from_utf8(reseq(&["completions", "fish"]).stdout).unwrap();
    assert!(fish.contains("complete -c reseq"), "not a fish completion");
    let zsh = String::from_utf8(reseq(&["completions", "zsh"]).stdout).unwrap();
    assert!(zsh.starts_with("#compdef reseq"), "not a zsh completion");
    let o = reseq(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));

    let o = reseq(&["man"]);
    assert_ok(&o);
    let page = String::from_utf8(o.stdout).unwrap();
    assert!(page.contains(".TH reseq 1"), "{}", &page[..page.len().min(200)]);
    assert!(page.contains("min\\-k"), "subcommands listed");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("reseq.1");
    assert_ok(&reseq(&["man", "-o", s(&file)]));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), page);
}

#[test]
fn sizes_take_units_and_bad_sizes_are_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("run.bvh");
    let art = dir.path().join("m.art");
    // run.bvh is 108,719 bytes: 64K refuses it with the limit in bytes, 512K reads it.
    let o = reseq(&["parse", &clip, "--max-file-bytes", "64K", "-o", s(&art)]);
    assert_bad_input(&o, &art, &["65536-byte limit", "run.bvh"]);
    assert_ok(&reseq(&["parse", &clip, "--max-file-bytes", "512K", "-o", s(&art)]));
    assert_ok(&reseq(&["parse", &clip, "--max-file-bytes", "108719", "-o", s(&art)]));
    let o = reseq(&["parse", &clip, "--max-file-bytes", "108718", "-o", s(&art)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // The memory budget: 1K is too small for the metric stage's matrices, 1G is enough.
    let out = dir.path().join("run");
    let o = reseq(&["min-k", &clip, "--max-memory", "1K"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("budget is 1024 bytes"), "{}", text(&o));
    assert_ok(&reseq(&["min-k", &clip, "--max-memory", "1G"]));
    for bad in ["4X", "1.5G", "-1"] {
        let o = reseq(&["run", &clip, "-s", "0", "-e", "9", "--max-memory", bad, "-o", s(&out)]);
        assert_bad_input(&o, &out, &[]);
    }
    let o = reseq(&["run", &clip, "-s", "0", "-e", "9", "--max-memory", "4X", "-o", s(&out)]);
    assert!(text(&o).contains("not a size") && text(&o).contains("--max-memory"), "{}", text(&o));
    let o = reseq(&["parse", &clip, "--max-file-bytes", "4GB", "-o", s(&art)]);
    assert!(text(&o).contains("write 4G"), "{}", text(&o));
}

#[test]
fn short_flags_and_the_neighbors_spelling_mean_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("run.bvh");
    let long = small_run(dir.path(), "long", &clip, &["--k", "9", "--paper"]);
    let short = dir.path().join("short");
    assert_ok(&reseq(&[
        "run",
        &clip,
        "-s",
        "0",
        "-e",
        "200",
        "-k",
        "9",
        "--paper",
        "-o",
        s(&short),
    ]));
    for f in ["resequenced.bvh", "path.art", "graph.art"] {
        assert_eq!(std::fs::read(long.join(f)).unwrap(), std::fs::read(short.join(f)).unwrap());
    }
    let (m, t) = (dir.path().join("m.art"), dir.path().join("t.art"));
    assert_ok(&reseq(&["parse", &clip, "-o", s(&m)]));
    assert_ok(&reseq(&["tangent", s(&m), "-o", s(&t)]));
    let (a, b) = (dir.path().join("a.art"), dir.path().join("b.art"));
    assert_ok(&reseq(&["metric", s(&m), s(&t), "--neighbours", "7", "-o", s(&a)]));
    assert_ok(&reseq(&["metric", s(&m), s(&t), "--neighbors", "7", "-o", s(&b)]));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(text(&reseq(&["metric", "--help"])).contains("neighbors"));
}

#[test]
fn a_clip_on_standard_input_gives_the_files_output_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("run.bvh");
    let bytes = std::fs::read(&clip).unwrap();

    // run: the same resequenced.bvh and path.
    let file_run = small_run(dir.path(), "file", &clip, &[]);
    let pipe_run = dir.path().join("pipe");
    let o = reseq_with_stdin(&["run", "-", "-s", "0", "-e", "200", "-o", s(&pipe_run)], &bytes);
    assert_ok(&o);
    let bvh = |run: &Path| std::fs::read(run.join("resequenced.bvh")).unwrap();
    assert!(bvh(&file_run) == bvh(&pipe_run), "resequenced.bvh differs");
    // The artifacts' headers name their source (so their digests differ); their contents not.
    let path_of =
        |run: &Path, name: &str| export_csv(&run.join("path.art"), &dir.path().join(name));
    assert_eq!(path_of(&file_run, "p1.csv"), path_of(&pipe_run, "p2.csv"));
    let report = std::fs::read_to_string(pipe_run.join("report.json")).unwrap();
    assert!(report.contains("<stdin>"), "the source is named <stdin>");

    // parse: the same motion (its channels, exported), with --format or sniffed.
    let (a, b) = (dir.path().join("a.art"), dir.path().join("b.art"));
    assert_ok(&reseq(&["parse", &clip, "-o", s(&a)]));
    assert_ok(&reseq_with_stdin(&["parse", "-", "-o", s(&b)], &bytes));
    let csv_a = export_csv(&a, &dir.path().join("a.csv"));
    assert_eq!(csv_a, export_csv(&b, &dir.path().join("b.csv")));
    let c = dir.path().join("c.art");
    assert_ok(&reseq_with_stdin(&["parse", "-", "--format", "bvh", "-o", s(&c)], &bytes));
    assert_eq!(csv_a, export_csv(&c, &dir.path().join("c.csv")));

    // quality: the same figures.
    let file_q = reseq(&["quality", &clip, "--json"]);
    assert_ok(&file_q);
    let pipe_q = reseq_with_stdin(&["quality", "-", "--json"], &bytes);
    assert_ok(&pipe_q);
    assert_eq!(file_q.stdout, pipe_q.stdout);
}

#[test]
fn standard_input_is_bounded_and_its_format_must_be_known() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(fixture("run.bvh")).unwrap();
    let out = dir.path().join("m.art");
    let o = reseq_with_stdin(&["parse", "-", "--max-file-bytes", "64K", "-o", s(&out)], &bytes);
    assert_bad_input(&o, &out, &["<stdin>", "65536-byte limit", "--max-file-bytes"]);
    let o = reseq_with_stdin(&["parse", "-", "-o", s(&out)], b"Frames: 3\nFrame Time: 0.1\n");
    assert_bad_input(&o, &out, &["<stdin>", "--format bvh|asf-amc"]);
    // Told it is a BVH, the parser's own message names <stdin> and the line.
    let o =
        reseq_with_stdin(&["parse", "-", "--format", "bvh", "-o", s(&out)], b"HIERARCHY\nROOT\n");
    assert_bad_input(&o, &out, &["<stdin>"]);
    let o = reseq_with_stdin(&["parse", "-", "-", "-o", s(&out)], &bytes);
    assert_bad_input(&o, &out, &["more than once"]);
    let o = reseq_with_stdin(&["quality", "-"], b":bonedata\n");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("not a BVH"), "{}", text(&o));
}
