//! The messages of the library API that the `reseq` binary never shows, because its own
//! reader or checks come first (it reads files through a bounded reader of its own, checks
//! `--every` and `--frame-time` as flags, always has a clip to concatenate and writes only
//! validated motions): read here, through the functions that give them.
#![allow(clippy::unwrap_used)]

use reseq_mocap::{concat, parse_bvh, read_bvh_file, write_bvh, Limits, ReadOptions};

const CLIP: &str = "HIERARCHY\nROOT hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Zrotation Yrotation \
                    Xrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\nMOTION\nFrames: 2\n\
                    Frame Time: 0.1\n0 0 0\n1 2 3\n";

#[test]
fn a_text_over_the_size_limit_names_the_limit() {
    let opts = ReadOptions {
        limits: Limits { max_file_bytes: 10, ..Limits::default() },
        ..ReadOptions::default()
    };
    let err = parse_bvh(CLIP.as_bytes(), "x.bvh", &opts).unwrap_err();
    let want = format!(
        "x.bvh: file is over the 10-byte limit for input files (at least {} bytes)",
        CLIP.len()
    );
    assert_eq!(err.to_string(), want);
}

#[test]
fn a_missing_file_cannot_be_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.bvh");
    let err = read_bvh_file(&path, &ReadOptions::default()).unwrap_err();
    assert!(err.is_io(), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("absent.bvh: cannot read: "), "{msg}");
}

#[test]
fn impossible_read_settings_are_refused_before_reading() {
    let every = ReadOptions { every: 0, ..ReadOptions::default() };
    let err = parse_bvh(CLIP.as_bytes(), "x.bvh", &every).unwrap_err();
    assert_eq!(err.to_string(), "invalid setting: every must be at least 1, not 0");
    let time = ReadOptions { frame_time: Some(-1.0), ..ReadOptions::default() };
    let err = parse_bvh(CLIP.as_bytes(), "x.bvh", &time).unwrap_err();
    assert_eq!(
        err.to_string(),
        "invalid setting: frame_time must be a number of seconds from 0.000001 to 3600, not -1"
    );
}

#[test]
fn nothing_to_concatenate() {
    assert_eq!(concat(Vec::new()).unwrap_err().to_string(), "nothing to concatenate");
}

#[test]
fn an_inconsistent_motion_cannot_be_written() {
    let mut m = parse_bvh(CLIP.as_bytes(), "x.bvh", &ReadOptions::default()).unwrap();
    // Without its joints the skeleton has no channels, so 2 frames of 3 values do not fit.
    m.skeleton.joints.clear();
    let err = write_bvh(&m, &[0, 1]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "cannot write BVH: the motion's channel matrix does not match its frame count"
    );
}
