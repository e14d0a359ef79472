//! Criterion benches of the rotation maths on a real clip (CMU 16_15, the walk of the quality
//! figures): forward kinematics of every frame (`kinematics::motion_pose`, on the hot path of
//! `reseq quality` and the motion-graph planner), and the Euler angles of every rotation in
//! each joint's channel order (`euler::quat_to_euler`, what the BVH writer does per frame).
//!
//! Run: `cargo bench -p reseq-mocap --bench rotations -- --warm-up-time 1 --measurement-time 5`
//! Without `../shared/mocap` it prints `SKIP:` and times nothing.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use reseq_artifacts::{euler, kinematics};
use reseq_mocap::{read_bvh_file, ReadOptions};
use std::path::PathBuf;

fn rotations(c: &mut Criterion) {
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/mocap/cmu/bvh/16_15.bvh"
    ));
    if !path.exists() {
        eprintln!("SKIP: {} not found", path.display());
        return;
    }
    let motion = match read_bvh_file(&path, &ReadOptions::default()) {
        Ok(m) => m,
        Err(e) => panic!("{}: {e}", path.display()),
    };
    c.bench_function("fk/16_15/all_frames", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for f in 0..motion.frames {
                let p = kinematics::motion_pose(black_box(&motion), f);
                sum += p.joints.iter().map(|j| j[1]).sum::<f64>();
            }
            sum
        })
    });
    let orders: Vec<_> = motion.skeleton.joints.iter().map(euler::rotation_order).collect();
    let m = motion.joint_count();
    c.bench_function("euler/16_15/all_rotations", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for (i, q) in motion.rotations.iter().enumerate() {
                if let Some(order) = orders[i % m] {
                    sum += euler::quat_to_euler(black_box(*q), order, None)[0];
                }
            }
            sum
        })
    });
}

criterion_group!(benches, rotations);
criterion_main!(benches);
