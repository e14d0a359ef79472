//! Z-up clips (`--up y|z`, detected by default), through the binary: a Z-up clip made here by
//! a rigid change of axes of a Y-up one (Rx(+90 deg) on the rest offsets, the root
//! translation and every joint's rotation, re-decomposed to the same channel orders, as
//! Blender's exporter writes a Z-up scene) must give the Y-up clip's figures, path and
//! output (converted back), and `--up y` must override the detection.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use reseq_artifacts::euler::joint_angles;
use reseq_artifacts::quat::{self, Quat};
use reseq_artifacts::{kinematics, Motion, Up};
use serde_json::Value;
use std::path::{Path, PathBuf};

const QUARTER: f64 = std::f64::consts::FRAC_PI_2;

fn rx(angle: f64) -> Quat {
    quat::from_axis_angle([1.0, 0.0, 0.0], angle)
}

fn keep_y() -> reseq_mocap::ReadOptions {
    reseq_mocap::ReadOptions {
        lead_in: reseq_mocap::LeadIn::Keep,
        up: Some(Up::Y),
        ..Default::default()
    }
}

fn read(path: &Path, opts: &reseq_mocap::ReadOptions) -> Motion {
    reseq_mocap::read_bvh_file(path, opts).unwrap()
}

/// The clip at `src` turned Z up (module docs), written to `dst`. Angles are re-decomposed
/// continuously from frame to frame and written at full precision (copied rows are exact).
fn write_z_up(src: &Path, dst: &Path) {
    let y = read(src, &keep_y());
    let c = rx(QUARTER);
    let mut z = y.clone();
    for j in &mut z.skeleton.joints {
        j.offset = quat::rotate(c, j.offset);
        j.end_site = j.end_site.map(|e| quat::rotate(c, e));
    }
    let offsets = y.skeleton.channel_offsets();
    let width = y.skeleton.channel_count();
    for f in 0..y.frames {
        let mut row = y.channel_row(f).to_vec();
        for (ji, joint) in y.skeleton.joints.iter().enumerate() {
            let at = offsets[ji];
            let chans = &joint.channels;
            if ji == 0 {
                let t = quat::rotate(c, y.root_positions[f]);
                for (k, ch) in chans.iter().enumerate() {
                    if !ch.is_rotation() {
                        row[at + k] = t[ch.axis()];
                    }
                }
            }
            let slots: Vec<usize> = (0..chans.len()).filter(|&k| chans[k].is_rotation()).collect();
            if slots.is_empty() {
                continue;
            }
            let order: Vec<_> = slots.iter().map(|&k| chans[k]).collect();
            let q = quat::mul(quat::mul(c, y.rotation(f, ji)), quat::conj(c));
            let previous: Option<Vec<f64>> = (f > 0)
                .then(|| slots.iter().map(|&k| z.channels[(f - 1) * width + at + k]).collect());
            let e = joint_angles(q, &order, previous.as_deref()).unwrap();
            for (i, &k) in slots.iter().enumerate() {
                row[at + k] = e[i];
            }
        }
        z.channels[f * width..(f + 1) * width].copy_from_slice(&row);
    }
    let text = reseq_mocap::write_bvh(&z, &(0..z.frames).collect::<Vec<_>>()).unwrap();
    std::fs::write(dst, text).unwrap();
}

fn json(o: &std::process::Output) -> Value {
    assert_ok(o);
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Every number in `a` equals the one at the same place in `b` to 1e-6 relative (1e-9
/// absolute near zero); other values are equal. Returns how many numbers were compared.
fn same_figures(a: &Value, b: &Value, at: &str) -> usize {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-6 * x.abs().max(y.abs()) + 1e-9,
                "{at}: {x} (Y up) against {y} (Z up)"
            );
            1
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}");
            x.iter().map(|(k, v)| same_figures(v, &y[k], &format!("{at}.{k}"))).sum()
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            x.iter()
                .zip(y)
                .enumerate()
                .map(|(i, (v, w))| same_figures(v, w, &format!("{at}[{i}]")))
                .sum()
        }
        _ => {
            assert_eq!(a, b, "{at}");
            0
        }
    }
}

/// The largest relative difference between two figure sets' numbers.
fn largest_difference(a: &Value, b: &Value) -> f64 {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            (x - y).abs() / (x.abs().max(y.abs()) + 1e-9)
        }
        (Value::Object(x), Value::Object(y)) => x
            .iter()
            .filter_map(|(k, v)| y.get(k).map(|w| largest_difference(v, w)))
            .fold(0.0, f64::max),
        _ => 0.0,
    }
}

struct Pair {
    _dir: tempfile::TempDir,
    y: PathBuf,
    z: PathBuf,
}

fn pair(src: &Path) -> Pair {
    let dir = tempfile::tempdir().unwrap();
    let z = dir.path().join("z_up.bvh");
    write_z_up(src, &z);
    Pair { y: src.to_path_buf(), z, _dir: dir }
}

fn inspect_motion(clip: &Path, extra: &[&str], dir: &Path) -> String {
    let art = dir.join("m.art");
    let mut args = vec!["parse", s(clip)];
    args.extend(extra);
    args.extend(["-o", s(&art)]);
    assert_ok(&reseq(&args));
    let o = reseq(&["inspect", s(&art)]);
    assert_ok(&o);
    text(&o)
}

/// Detection, and the source figures of `reseq quality`, on a clip and its Z-up twin.
fn check_detection_and_figures(p: &Pair) {
    let work = tempfile::tempdir().unwrap();
    assert!(inspect_motion(&p.y, &[], work.path()).contains("y up (detected)"));
    assert!(inspect_motion(&p.z, &[], work.path()).contains("z up (detected)"));
    assert!(inspect_motion(&p.z, &["--up", "y"], work.path()).contains("y up (given)"));

    let yq = json(&reseq(&["quality", s(&p.y), "--json"]));
    let zq = json(&reseq(&["quality", s(&p.z), "--json"]));
    let compared = same_figures(&yq, &zq, "quality");
    assert!(compared >= 10, "only {compared} numbers compared: {yq}");
    assert!(yq["root_sliding"].as_f64().is_some() && yq["foot_skate"].as_f64().is_some(), "{yq}");
    // Forced Y up, the Z-up file's figures are wrong (its height is its depth, its floor a
    // wall): they must differ, or the axis was not used.
    let forced = json(&reseq(&["quality", s(&p.z), "--up", "y", "--json"]));
    let d = largest_difference(&yq, &forced);
    assert!(d > 0.01, "--up y changed no figure by more than {d}");
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// World positions of every joint and End Site of each frame, in Y-up axes: a Z-up file's
/// turned back by Rx(-90 deg), independently of reseq's own conversion.
fn positions_y_up(m: &Motion, z_up: bool) -> Vec<[f64; 3]> {
    let back = rx(-QUARTER);
    let mut out = Vec::new();
    for f in 0..m.frames {
        let k = m.joint_count();
        let p =
            kinematics::pose(&m.skeleton, &m.rotations[f * k..(f + 1) * k], m.root_positions[f]);
        for v in p.joints.into_iter().chain(p.end_sites.into_iter().flatten()) {
            out.push(if z_up { quat::rotate(back, v) } else { v });
        }
    }
    out
}

/// `reseq run` on a clip and its Z-up twin: the same path, the same figures, and the same
/// output once the Z-up one is turned back.
fn check_run(p: &Pair, request: &[&str]) {
    let work = tempfile::tempdir().unwrap();
    let (yd, zd) = (work.path().join("y"), work.path().join("z"));
    for (clip, out) in [(&p.y, &yd), (&p.z, &zd)] {
        let mut args = vec!["run", s(clip)];
        args.extend(request);
        args.extend(["-o", s(out)]);
        assert_ok(&reseq(&args));
    }
    let (yr, zr) = (report(&yd), report(&zd));
    assert_eq!(yr["path"], zr["path"], "the Z-up clip took another path");
    assert_eq!((yr["up"].as_str(), zr["up"].as_str()), (Some("y"), Some("z")));
    assert_eq!(zr["up_given"], Value::Bool(false));
    assert!(yr["up_note"].is_null(), "{}", yr["up_note"]);
    assert!(zr["up_note"].as_str().unwrap().contains("Z up (detected"), "{}", zr["up_note"]);
    let html = std::fs::read_to_string(zd.join("report.html")).unwrap();
    assert!(html.contains("the clip is Z up (detected from the rest pose)"), "no note in html");
    for key in ["quality", "source_quality"] {
        assert!(yr[key].is_object(), "{key} missing: {}", yr["quality_note"]);
        same_figures(&yr[key], &zr[key], key);
    }
    same_figures(&yr["verdict"], &zr["verdict"], "verdict");

    let ybvh = read(&yd.join("resequenced.bvh"), &keep_y());
    let zbvh = reseq_mocap::read_bvh_file(
        &zd.join("resequenced.bvh"),
        &reseq_mocap::ReadOptions { lead_in: reseq_mocap::LeadIn::Keep, ..Default::default() },
    )
    .unwrap();
    assert_eq!(zbvh.up, Up::Z, "the output of a Z-up clip is a Z-up file");
    assert_eq!(ybvh.frames, zbvh.frames);
    let (a, b) = (positions_y_up(&ybvh, false), positions_y_up(&zbvh, true));
    let scale = ybvh.height;
    let worst = a
        .iter()
        .zip(&b)
        .map(|(u, v)| quat::norm3([u[0] - v[0], u[1] - v[1], u[2] - v[2]]))
        .fold(0.0, f64::max);
    assert!(worst <= 1e-6 * scale, "outputs differ by {worst} (H = {scale})");
}

#[test]
fn a_z_up_walk_is_detected_and_scored_as_the_y_up_walk() {
    check_detection_and_figures(&pair(Path::new(&fixture("walk.bvh"))));
}

#[test]
fn a_z_up_walk_runs_as_the_y_up_walk() {
    let p = pair(Path::new(&fixture("walk.bvh")));
    check_run(&p, &["--start", "200", "--end", "40", "--frames", "900"]);
}

#[test]
fn the_z_up_walk_read_as_y_up_runs_differently() {
    let p = pair(Path::new(&fixture("walk.bvh")));
    let work = tempfile::tempdir().unwrap();
    let (yd, zd) = (work.path().join("y"), work.path().join("forced"));
    // The paper's method: read Y up, the Z-up walk has no motion-graph transitions worth
    // taking (its headings are about the wrong axis), and the paper path needs none.
    let request = ["--paper", "--start", "200", "--end", "40"];
    for (clip, out, extra) in [(&p.y, &yd, None), (&p.z, &zd, Some(["--up", "y"]))] {
        let mut args = vec!["run", s(clip)];
        args.extend(request);
        args.extend(extra.iter().flatten());
        args.extend(["-o", s(out)]);
        assert_ok(&reseq(&args));
    }
    let (yr, zr) = (report(&yd), report(&zd));
    assert_eq!((zr["up"].as_str(), &zr["up_given"]), (Some("y"), &Value::Bool(true)));
    assert!(zr["up_note"].as_str().unwrap().contains("given with --up y"), "{}", zr["up_note"]);
    let d = largest_difference(&yr["source_quality"], &zr["source_quality"]);
    assert!(d > 0.01, "--up y changed no source figure by more than {d}");
}

#[test]
fn a_bad_up_axis_is_a_usage_error() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("m.art");
    let walk = fixture("walk.bvh");
    let o = reseq(&["parse", &walk, "--up", "x", "-o", s(&out)]);
    assert_bad_input(&o, &out, &["--up", "x"]);
}

#[test]
fn cmu_16_15_turned_z_up_is_detected_scored_and_run_as_itself() {
    let Some(dir) = shared_mocap() else { return };
    let p = pair(&dir.join("cmu/bvh/16_15.bvh"));
    check_detection_and_figures(&p);
    check_run(&p, &["--start", "230", "--end", "46", "--frames", "934"]);
}
