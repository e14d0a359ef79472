//! Forward playback and post-processing through the `reseq` binary, on the fixtures.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::path::Path;
use std::process::Output;

fn ok(args: &[&str]) -> Output {
    let o = reseq(args);
    assert!(o.status.success(), "reseq {args:?} failed: {}", text(&o));
    o
}

fn report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

fn path_of(r: &serde_json::Value) -> Vec<usize> {
    r["path"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect()
}

fn keep() -> reseq_mocap::ReadOptions {
    reseq_mocap::ReadOptions { lead_in: reseq_mocap::LeadIn::Keep, ..Default::default() }
}

/// The clip as `run` reads it (default options: lead-in auto).
fn parse_fixture(name: &str) -> reseq_artifacts::Motion {
    let bytes = std::fs::read(fixture(name)).unwrap();
    reseq_mocap::parse_bvh(&bytes, name, &reseq_mocap::ReadOptions::default()).unwrap()
}

/// METHOD section 4's default window, computed here independently of the binary.
fn default_tvwin(frame_time: f64) -> usize {
    ((0.15 / frame_time + 1e-9).floor() as usize).max(1)
}

/// Output steps from source frame i to j with i - tvwin <= j < i (METHOD section 9).
fn backward_steps(path: &[usize], tvwin: usize) -> usize {
    path.windows(2).filter(|w| w[1] < w[0] && w[1] + tvwin >= w[0]).count()
}

fn read_bvh(path: &Path) -> reseq_artifacts::Motion {
    let bytes = std::fs::read(path).unwrap();
    reseq_mocap::parse_bvh(&bytes, "out.bvh", &keep()).unwrap()
}

const FORWARD: [&str; 6] =
    ["--playback", "forward", "--root", "reintegrate", "--blend", "inertialize"];

#[test]
fn forward_reintegrated_inertialized_walk_never_plays_backwards() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let walk = fixture("walk.bvh");
    let mut args = vec!["run", walk.as_str(), "--start", "10", "--end", "200", "--frames", "240"];
    args.extend(FORWARD);
    args.extend(["-o", out.to_str().unwrap()]);
    ok(&args);

    let r = report(&out);
    let source = parse_fixture("walk.bvh");
    let tvwin = default_tvwin(source.frame_time);
    assert_eq!(r["forward_tvwin"].as_u64(), Some(tvwin as u64));
    assert_eq!(r["settings"]["playback"], "forward");
    assert_eq!(r["settings"]["root"], "reintegrate");
    assert_eq!(r["settings"]["blend"], "inertialize");
    assert_eq!(r["settings"]["blend_window"], 0.2);
    assert_eq!(r["settings"]["post_processed"], true);
    let path = path_of(&r);
    assert_eq!((path[0], *path.last().unwrap()), (10, 200));
    assert!(path.len() >= 240, "{} frames", path.len());
    assert_eq!(backward_steps(&path, tvwin), 0, "{path:?}");
    // Every step is playback or a jump of more than the window.
    assert!(path.windows(2).all(|w| w[1] == w[0] + 1 || w[1].abs_diff(w[0]) > tvwin));

    // The BVH reads back with the path's frame count and the output motion's rows.
    let bvh = read_bvh(&out.join("resequenced.bvh"));
    assert_eq!(bvh.frames, path.len());
    let (_, output, _) =
        reseq_artifacts::read::<reseq_artifacts::Motion>(&out.join("output.art")).unwrap();
    assert_eq!(output.frames, path.len());
    assert_eq!(output.source_frames, path);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    // Copied rows bit for bit; computed rows (jumps blended, root re-integrated) written to
    // f32 precision, so as f32 they are the same.
    let single = |v: &[f64]| v.iter().map(|&x| (x as f32).to_bits()).collect::<Vec<_>>();
    let computed = (0..path.len()).filter(|&t| output.value_text.is_computed(t)).count();
    assert!(computed > 0 && computed < path.len(), "{computed} of {} rows computed", path.len());
    for t in 0..path.len() {
        let (written, ours) = (bvh.channel_row(t), output.channel_row(t));
        if output.value_text.is_computed(t) {
            assert_eq!(single(written), single(ours), "computed row {t}");
        } else {
            assert_eq!(bits(written), bits(ours), "copied row {t}");
        }
    }
    // The first frame (before any jump) is the source frame, copied exactly.
    assert_eq!(bits(bvh.channel_row(0)), bits(source.channel_row(10)));
}

#[test]
fn the_stage_commands_give_the_same_bytes_as_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let walk = fixture("walk.bvh");
    let post = ["--root", "reintegrate", "--blend", "crossfade", "--blend-window", "0.1"];
    let mut args = vec!["run", walk.as_str(), "--start", "30", "--end", "150"];
    args.extend(["--playback", "forward", "--jump-cost", "0.05"]);
    args.extend(post);
    args.extend(["-o", out.to_str().unwrap()]);
    ok(&args);

    let staged = dir.path().join("output.art");
    let bvh = dir.path().join("out.bvh");
    let (m, p) = (out.join("motion.art"), out.join("path.art"));
    let mut args = vec!["postprocess", m.to_str().unwrap(), p.to_str().unwrap()];
    args.extend(post);
    args.extend(["-o", staged.to_str().unwrap()]);
    ok(&args);
    assert_eq!(std::fs::read(&staged).unwrap(), std::fs::read(out.join("output.art")).unwrap());
    ok(&["write-bvh", staged.to_str().unwrap(), "-o", bvh.to_str().unwrap()]);
    assert_eq!(std::fs::read(&bvh).unwrap(), std::fs::read(out.join("resequenced.bvh")).unwrap());

    // write-bvh with a path still writes the source rows of the path's frames.
    let plain = dir.path().join("plain.bvh");
    ok(&["write-bvh", m.to_str().unwrap(), p.to_str().unwrap(), "-o", plain.to_str().unwrap()]);
    let n = path_of(&report(&out)).len();
    assert_eq!(read_bvh(&plain).frames, n);
    assert_eq!(read_bvh(&bvh).frames, n);
}

#[test]
fn without_post_processing_run_writes_no_output_motion() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    ok(&[
        "run",
        &fixture("walk.bvh"),
        "--start",
        "10",
        "--end",
        "100",
        "--paper",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!out.join("output.art").exists());
    let r = report(&out);
    assert_eq!(r["settings"]["paper"], true);
    assert_eq!(r["settings"]["playback"], "paper");
    assert_eq!(r["settings"]["jump_cost"], 0.0);
    assert_eq!(r["settings"]["post_processed"], false);
    assert!(r["forward_tvwin"].is_null());
}

#[test]
fn a_forward_path_moves_between_clips_but_never_plays_across_their_boundary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (walk, run) = (fixture("walk.bvh"), fixture("run.bvh"));
    let boundary = parse_fixture("walk.bvh").frames; // first frame of the run clip
    let end = boundary + 100;
    let end_s = end.to_string();
    let mut args = vec![
        "run",
        walk.as_str(),
        run.as_str(),
        "--start",
        "10",
        "--end",
        end_s.as_str(),
        "--frames",
        "300",
    ];
    args.extend(FORWARD);
    args.extend(["-o", out.to_str().unwrap()]);
    ok(&args);

    let r = report(&out);
    assert_eq!(r["frames"].as_u64(), Some((boundary + parse_fixture("run.bvh").frames) as u64));
    let path = path_of(&r);
    assert_eq!((path[0], *path.last().unwrap()), (10, end));
    let crossings = path.windows(2).filter(|w| (w[0] < boundary) != (w[1] < boundary)).count();
    assert!(crossings >= 1);
    assert!(!path.windows(2).any(|w| w == [boundary - 1, boundary]), "played across the boundary");
    let tvwin = r["forward_tvwin"].as_u64().unwrap() as usize;
    assert_eq!(backward_steps(&path, tvwin), 0);
    assert_eq!(read_bvh(&out.join("resequenced.bvh")).frames, path.len());
}

#[test]
fn bad_post_settings_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let walk = fixture("walk.bvh");
    for (flag, says) in [
        ("--jump-cost=-1", "--jump-cost must be a finite number >= 0"),
        ("--blend-window=NaN", "--blend-window must be a finite number"),
        ("--blend-window=-0.5", "--blend-window must be a finite number"),
    ] {
        let out = dir.path().join("bad");
        let o = reseq(&[
            "run",
            walk.as_str(),
            "--start",
            "1",
            "--end",
            "5",
            flag,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(says), "{}", text(&o));
        assert!(!out.exists());
    }
    // A forward path to a clip's first frame does not exist: a clear error, not a panic.
    let out = dir.path().join("unreachable");
    let o = reseq(&[
        "run",
        walk.as_str(),
        "--start",
        "10",
        "--end",
        "0",
        "--playback",
        "forward",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no forward path from frame 10 to frame 0"), "{}", text(&o));
}

/// Significant digits of a plain decimal token (`-0.0012340` has 5).
fn significant_digits(tok: &str) -> usize {
    let digits: String = tok.chars().filter(char::is_ascii_digit).collect();
    let trimmed = digits.trim_start_matches('0').trim_end_matches('0');
    trimmed.len().max(1)
}

/// The default command on the walk fixture (no exponents, four decimals), its keywords and
/// channel names lowercased: read as the canonical file (the same output, byte for byte), and
/// the rows post-processing computed written with at most 9 significant digits (f32's
/// shortest round trip), never an exponent, each reading back as the computed value's f32.
#[test]
fn lowercase_input_same_output_and_computed_rows_to_f32() {
    let dir = tempfile::tempdir().unwrap();
    let canonical = std::fs::read_to_string(fixture("walk.bvh")).unwrap();
    let mut lower = String::new();
    for line in canonical.split_inclusive('\n') {
        let t = line.trim_start();
        let words = ["HIERARCHY", "ROOT", "JOINT", "OFFSET", "CHANNELS", "End", "MOTION", "Frame"];
        if words.iter().any(|w| t.starts_with(w)) {
            // Joint names stay as they are: only the first word, and channel names.
            let head = &line[..line.len() - t.len()];
            let (word, tail) = t.split_at(t.find([' ', '\n']).unwrap_or(t.len()));
            let tail = if word == "CHANNELS" || word == "End" || word == "Frame" {
                tail.to_ascii_lowercase()
            } else {
                tail.to_owned()
            };
            lower.push_str(&format!("{head}{}{tail}", word.to_ascii_lowercase()));
        } else {
            lower.push_str(&line.replacen("Frames:", "frames:", 1));
        }
    }
    assert!(lower.contains("channels 6 xposition") && lower.contains("end site"));
    assert!(lower.contains("frames: 360") && lower.contains("frame time:"));
    let lower_path = dir.path().join("walk_lower.bvh");
    std::fs::write(&lower_path, &lower).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for (input, out) in [(fixture("walk.bvh"), &a), (lower_path.to_str().unwrap().to_owned(), &b)] {
        ok(&[
            "run",
            &input,
            "--start",
            "10",
            "--end",
            "200",
            "--frames",
            "720",
            "-o",
            out.to_str().unwrap(),
        ]);
    }
    let bvh = std::fs::read_to_string(a.join("resequenced.bvh")).unwrap();
    assert_eq!(std::fs::read_to_string(b.join("resequenced.bvh")).unwrap(), bvh);

    let (_, output, _) =
        reseq_artifacts::read::<reseq_artifacts::Motion>(&a.join("output.art")).unwrap();
    assert!(!output.value_text.exponents);
    let rows: Vec<&str> = bvh.split("Frame Time: ").nth(1).unwrap().lines().skip(1).collect();
    assert_eq!(rows.len(), output.frames);
    let mut computed = 0;
    for (t, row) in rows.iter().enumerate() {
        let values: Vec<f64> = row.split(' ').map(|v| v.parse().unwrap()).collect();
        assert!(!row.contains('e'), "row {t}: {row}");
        if output.value_text.is_computed(t) {
            computed += 1;
            for (tok, (&v, &ours)) in row.split(' ').zip(values.iter().zip(output.channel_row(t))) {
                assert!(significant_digits(tok) <= 9, "row {t}: {tok}");
                assert_eq!((v as f32).to_bits(), (ours as f32).to_bits(), "row {t}: {tok}");
            }
        } else {
            assert_eq!(values.as_slice(), output.channel_row(t), "copied row {t}");
        }
    }
    assert!(computed > rows.len() / 10, "{computed} computed rows of {}", rows.len());
}
