//! `reseq quality` through the binary: the figures of a file, known sliding of a hand-made
//! clip, and bad input.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::fmt::Write as _;

fn json(args: &[&str]) -> serde_json::Value {
    let o = reseq(args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

const LABELS: [&str; 7] = [
    "frames",
    "jumps",
    "backward steps",
    "discontinuity mean",
    "discontinuity max",
    "root sliding",
    "foot skate",
];

#[test]
fn the_walk_fixture_prints_every_figure() {
    let walk = repo().join("fixtures/walk.bvh").display().to_string();
    let o = reseq(&["quality", &walk]);
    let out = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    for label in LABELS {
        assert!(out.lines().any(|l| l.trim_start().starts_with(label)), "no `{label}`: {out}");
    }
    let q = json(&["quality", &walk, "--json"]);
    assert_eq!(q["frames"], 360, "{q}");
    // Alone, a file has no source frame numbers.
    assert!(q["jumps"].is_null() && q["backward_steps"].is_null(), "{q}");
    for key in ["discontinuity_mean", "discontinuity_max", "root_sliding", "foot_skate"] {
        assert!(q[key].as_f64().unwrap().is_finite(), "{key}: {q}");
    }
    // Scored against itself, the largest step is at least the median one.
    assert!(q["discontinuity_max"].as_f64().unwrap() >= 1.0, "{q}");
    assert_eq!(q["feet"], serde_json::json!(["lFoot", "rFoot"]));
}

/// A Daz-named skeleton whose rest pose spans Y from -90 (foot End Sites) to +50 (shoulders):
/// H = 140. Root channels `Xposition Yposition Zposition Zrotation Yrotation Xrotation`.
const HIERARCHY: &str = "HIERARCHY
ROOT hip
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT lThigh
  {
    OFFSET 10 -5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT lShin
    {
      OFFSET 0 -40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT lFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 10
        }
      }
    }
  }
  JOINT rThigh
  {
    OFFSET -10 -5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT rShin
    {
      OFFSET 0 -40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT rFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 10
        }
      }
    }
  }
  JOINT lShldr
  {
    OFFSET 15 50 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT lForeArm
    {
      OFFSET 25 0 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 25 0 0
      }
    }
  }
  JOINT rShldr
  {
    OFFSET -15 50 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT rForeArm
    {
      OFFSET -25 0 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET -25 0 0
      }
    }
  }
}
";

/// A clip turned 30 degrees about Y (facing (sin 30, 0, cos 30)) that glides at `speed`
/// units per second along its facing (negative: backwards), arms swinging, at 100 Hz.
fn gliding_clip(speed: f64) -> String {
    let (frames, dt, yaw) = (50, 0.01, 30.0f64);
    let facing = [yaw.to_radians().sin(), yaw.to_radians().cos()];
    let mut s = format!("{HIERARCHY}MOTION\nFrames: {frames}\nFrame Time: {dt}\n");
    for t in 0..frames {
        let d = speed * dt * t as f64;
        write!(s, "{:.10} 90 {:.10} 0 {yaw} 0", d * facing[0], d * facing[1]).unwrap();
        // lThigh lShin lFoot rThigh rShin rFoot: still; shoulders swing about Z.
        s.push_str(&" 0".repeat(18));
        writeln!(s, " {} 0 0 0 0 0 {} 0 0 0 0 0", t as f64 * 0.5, -(t as f64) * 0.5).unwrap();
    }
    s
}

#[test]
fn a_clip_sliding_backwards_reports_its_speed() {
    let dir = tempfile::tempdir().unwrap();
    let back = dir.path().join("back.bvh");
    std::fs::write(&back, gliding_clip(-70.0)).unwrap();
    let back = back.display().to_string();
    let q = json(&["quality", &back, "--json"]);
    // 70 units/s against the facing, H = 140: 0.5 body heights per second. Both feet glide on
    // the floor at the same speed.
    let sliding = q["root_sliding"].as_f64().unwrap();
    assert!((sliding - 0.5).abs() < 1e-6, "{q}");
    assert!((q["foot_skate"].as_f64().unwrap() - 0.5).abs() < 1e-6, "{q}");
    assert_eq!(q["frames"], 50);
    let table = text(&reseq(&["quality", &back]));
    assert!(table.contains("0.500000 H/s"), "{table}");

    let fwd = dir.path().join("forward.bvh");
    std::fs::write(&fwd, gliding_clip(70.0)).unwrap();
    let q = json(&["quality", fwd.to_str().unwrap(), "--json"]);
    assert_eq!(q["root_sliding"].as_f64().unwrap(), 0.0, "{q}");
    assert!((q["foot_skate"].as_f64().unwrap() - 0.5).abs() < 1e-6, "{q}");
}

#[test]
fn flags_change_the_contact_threshold_and_the_feet() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("clip.bvh");
    std::fs::write(&clip, gliding_clip(-70.0)).unwrap();
    let clip = clip.display().to_string();
    let q = json(&["quality", &clip, "--json", "--foot-height", "1.5", "--feet", "lShin,rShin"]);
    assert_eq!(q["feet"], serde_json::json!(["lShin", "rShin"]));
    assert_eq!(q["foot_height"].as_f64(), Some(1.5));
    for bad in [&["--feet", "lShin"][..], &["--feet", "lShin,nope"], &["--lead-in", "soon"]] {
        let mut args = vec!["quality", &clip];
        args.extend_from_slice(bad);
        let o = reseq(&args);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", text(&o));
        assert!(!text(&o).contains("panicked"));
    }
}

#[test]
fn a_malformed_bvh_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT hip\n{\n  OFFSET 0 0\n").unwrap();
    let o = reseq(&["quality", bad.to_str().unwrap()]);
    let out = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}");
    assert!(out.contains("bad.bvh") && !out.contains("panicked"), "{out}");
    let o = reseq(&["quality", dir.path().join("missing.bvh").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn the_cmu_walk_walks_forwards() {
    let Some(mocap) = shared_mocap() else { return };
    let walk = mocap.join("cmu/bvh/16_15.bvh").display().to_string();
    let all = json(&["quality", &walk, "--json"]);
    let trimmed = json(&["quality", &walk, "--json", "--lead-in", "auto"]);
    assert_eq!(all["frames"], 472);
    assert!(trimmed["frames"].as_u64().unwrap() < 472);
    // The walk travels along its facing: almost no backward root speed. (It would be about
    // 0.8 H/s, the walking speed, if the facing axis pointed backwards.)
    assert!(trimmed["root_sliding"].as_f64().unwrap() < 0.01, "{trimmed}");
    // The kept reference pose and ease-in are the clip's worst discontinuity.
    assert!(
        all["discontinuity_max"].as_f64().unwrap()
            > 5.0 * trimmed["discontinuity_max"].as_f64().unwrap(),
        "{all} {trimmed}"
    );
}
