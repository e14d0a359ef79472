//! The up-axis detection (`detect_up`): Y on every clip we have, Z on the same skeletons
//! turned Z up, by names and by the geometric fallback.
#![allow(clippy::unwrap_used)]

use reseq_artifacts::quat;
use reseq_artifacts::{Skeleton, Up};
use reseq_mocap::{detect_up, read_asf_amc_files, read_bvh_file, ReadOptions};
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn shared() -> Option<PathBuf> {
    let dir = repo().join("../shared/mocap/cmu");
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var_os("RESEQ_REQUIRE_SHARED").is_none(),
        "{} is missing and RESEQ_REQUIRE_SHARED is set",
        dir.display()
    );
    eprintln!("SKIP: ../shared/mocap not found");
    None
}

/// The skeleton turned Z up: every offset and End Site by Rx(+90 deg).
fn z_up(s: &Skeleton) -> Skeleton {
    let c = quat::from_axis_angle([1.0, 0.0, 0.0], std::f64::consts::FRAC_PI_2);
    let mut s = s.clone();
    for j in &mut s.joints {
        j.offset = quat::rotate(c, j.offset);
        j.end_site = j.end_site.map(|e| quat::rotate(c, e));
    }
    s
}

/// The same skeleton with names no rule knows (the geometric fallback decides).
fn anonymous(s: &Skeleton) -> Skeleton {
    let mut s = s.clone();
    for (i, j) in s.joints.iter_mut().enumerate() {
        j.name = format!("j{i}");
    }
    s
}

fn fixtures() -> Vec<PathBuf> {
    ["walk.bvh", "run.bvh", "dance.bvh"].iter().map(|f| repo().join("fixtures").join(f)).collect()
}

#[test]
fn fixtures_are_y_up_and_turned_z_up_by_names_and_by_extents() {
    for path in fixtures() {
        let m = read_bvh_file(&path, &ReadOptions::default()).unwrap();
        assert_eq!(m.up, Up::Y, "{}", path.display());
        assert!(!m.up_given);
        assert_eq!(detect_up(&m.skeleton), Up::Y);
        assert_eq!(detect_up(&z_up(&m.skeleton)), Up::Z, "{}", path.display());
        assert_eq!(detect_up(&anonymous(&m.skeleton)), Up::Y, "{}", path.display());
        assert_eq!(detect_up(&anonymous(&z_up(&m.skeleton))), Up::Z, "{}", path.display());
    }
}

#[test]
fn a_given_axis_wins_and_sets_the_height_along_it() {
    let path = &fixtures()[0];
    let y = read_bvh_file(path, &ReadOptions::default()).unwrap();
    let z =
        read_bvh_file(path, &ReadOptions { up: Some(Up::Z), ..ReadOptions::default() }).unwrap();
    assert_eq!((z.up, z.up_given), (Up::Z, true));
    // The walk stands along Y and is shallow along Z: read as Z up, its rest height is its
    // depth, far below its height along Y.
    assert!(z.height < 0.5 * y.height, "{} against {}", z.height, y.height);
    // Raw rows are the file's whatever the axis.
    assert_eq!(z.channels, y.channels);
}

#[test]
fn every_shared_clip_is_y_up() {
    let Some(dir) = shared() else { return };
    let mut bvh: Vec<PathBuf> = std::fs::read_dir(dir.join("bvh"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    bvh.sort();
    assert_eq!(bvh.len(), 32, "the shared library has 32 BVH files");
    let mut seen = 0;
    for path in &bvh {
        let m = read_bvh_file(path, &ReadOptions::default()).unwrap();
        assert_eq!(m.up, Up::Y, "{}", path.display());
        assert_eq!(detect_up(&anonymous(&m.skeleton)), Up::Y, "{} by extents", path.display());
        assert_eq!(detect_up(&z_up(&m.skeleton)), Up::Z, "{} turned Z up", path.display());
        seen += 1;
    }
    let amc = dir.join("asf-amc");
    for (asf, trial) in [("16", "16_15"), ("05", "05_01"), ("05", "05_20"), ("60", "60_01")] {
        let m = read_asf_amc_files(
            &amc.join(format!("{asf}.asf")),
            &amc.join(format!("{trial}.amc")),
            &ReadOptions::default(),
        )
        .unwrap();
        assert_eq!(m.up, Up::Y, "{trial}.amc");
        assert_eq!(detect_up(&z_up(&m.skeleton)), Up::Z, "{trial}.amc turned Z up");
        seen += 1;
    }
    assert_eq!(seen, 36);
}
