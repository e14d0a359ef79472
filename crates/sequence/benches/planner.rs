//! Criterion bench of the motion-graph planner (`motion_graph::plan`) against its transition
//! search as it was before issue 12 (`plan_baseline`, kept behind the `bench-baseline`
//! feature), in the same run, on the same motion.
//!
//! The motion: with `RESEQ_PLANNER_RUN=DIR`, the motion, graph and embedding of a finished
//! `reseq run` folder (`motion.art`, `graph.art`, `embedding.art`) and the request in
//! `RESEQ_PLANNER_REQUEST=START,END[,FRAMES]` (default `100,5000`); without it, a synthetic
//! 10,000-frame clip of 120 Hz capture (19 joints swinging at three incommensurate periods, so
//! that poses nearly repeat without repeating exactly) over its time chain, from frame 100 to
//! frame 5000.
//!
//! Before criterion's two timings, `planner/alternating` runs baseline and new one after the
//! other three times (`RESEQ_PLANNER_ROUNDS`) and prints each round's ratio, so that load
//! from other processes falls on both alike; every round also checks that both plan the same
//! path.
//!
//! Run: `cargo bench -p reseq-sequence --features bench-baseline --bench planner`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use reseq_artifacts::euler::joint_rotation;
use reseq_artifacts::{Channel, Embedding, Graph, Joint, Method, Motion, Skeleton};
use reseq_sequence::motion_graph::{plan, plan_baseline};
use reseq_sequence::{Playback, SequenceSettings};
use std::time::Instant;

const SYNTHETIC_FRAMES: usize = 10_000;
const JOINTS: usize = 19;

/// A chain of `JOINTS` joints below a root, every joint rotating about X and Z.
fn skeleton() -> Skeleton {
    use Channel::{Xposition, Xrotation, Yposition, Yrotation, Zposition, Zrotation};
    let mut joints = vec![Joint {
        name: "hips".into(),
        parent: None,
        offset: [0.0; 3],
        channels: vec![Xposition, Yposition, Zposition, Yrotation, Xrotation, Zrotation],
        end_site: None,
    }];
    for k in 1..JOINTS {
        joints.push(Joint {
            name: format!("j{k}"),
            // Three limbs of six joints each off the root.
            parent: Some(if k % 6 == 1 { 0 } else { k - 1 }),
            offset: [0.0, -3.0, 0.5 * (k % 3) as f64],
            channels: vec![Zrotation, Xrotation, Yrotation],
            end_site: (k % 6 == 0).then_some([0.0, -2.0, 0.0]),
        });
    }
    Skeleton { joints }
}

fn synthetic() -> (Graph, Embedding, Motion) {
    let n = SYNTHETIC_FRAMES;
    let skeleton = skeleton();
    let dt = 1.0 / 120.0;
    let channels = 6 + 3 * (JOINTS - 1);
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|f| {
            let t = f as f64 * dt;
            let mut row = vec![0.0, 90.0, 60.0 * t, 10.0 * (0.05 * t).sin(), 0.0, 0.0];
            for k in 1..JOINTS {
                let phase = k as f64 * 0.7;
                let swing = 35.0 * (std::f64::consts::TAU * t / 1.1 + phase).sin()
                    + 10.0 * (std::f64::consts::TAU * t / 2.9 + phase).sin()
                    + 5.0 * (std::f64::consts::TAU * t / 7.3).sin();
                row.extend([0.3 * swing, swing, 0.0]);
            }
            row
        })
        .collect();
    let offsets = skeleton.channel_offsets();
    let mut rotations = Vec::new();
    for row in &rows {
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let at = offsets[j];
            rotations.push(joint_rotation(&joint.channels, &row[at..at + joint.channels.len()]));
        }
    }
    debug_assert!(rows.iter().all(|r| r.len() == channels));
    let motion = Motion {
        sources: vec!["synthetic".into()],
        skeleton,
        frame_time: dt,
        frames: n,
        channels: rows.iter().flatten().copied().collect(),
        value_text: Default::default(),
        rotations,
        root_positions: rows.iter().map(|r| [r[0], r[1], r[2]]).collect(),
        height: 50.0,
        clip_starts: vec![0],
        source_frames: (0..n).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    };
    // The time chain, and the 1-D embedding x = frame: candidates come from the pose scan.
    let mut row_offsets = vec![0];
    let (mut neighbours, mut weights) = (Vec::new(), Vec::new());
    for a in 0..n {
        for b in [a.wrapping_sub(1), a + 1] {
            if b < n {
                neighbours.push(b as u32);
                weights.push(1.0);
            }
        }
        row_offsets.push(neighbours.len());
    }
    let graph = Graph {
        frames: (0..n).collect(),
        row_offsets,
        neighbours,
        weights,
        method: Method::Isomap,
        variant: None,
        k: 1,
        min_k: 1,
        components: 1,
        total_frames: n,
        tvwin: 0,
        frame_time: dt,
        clip_starts: vec![0],
    };
    let embedding = Embedding {
        frames: (0..n).collect(),
        dims: 1,
        coords: (0..n).map(|a| a as f64).collect(),
        eigenvalues: vec![1.0],
        residual_variance: vec![0.0],
        elbow: 1,
    };
    (graph, embedding, motion)
}

/// The motion to plan on, a description of it, and the request.
fn input() -> (Graph, Embedding, Motion, String, SequenceSettings) {
    let request = std::env::var("RESEQ_PLANNER_REQUEST").unwrap_or_else(|_| "100,5000".into());
    let numbers: Vec<usize> = request
        .split(',')
        .map(|x| x.trim().parse().expect("RESEQ_PLANNER_REQUEST is START,END[,FRAMES]"))
        .collect();
    assert!(
        numbers.len() == 2 || numbers.len() == 3,
        "RESEQ_PLANNER_REQUEST is START,END[,FRAMES]"
    );
    let s = SequenceSettings {
        start: numbers[0],
        end: numbers[1],
        min_frames: numbers.get(2).copied(),
        playback: Playback::MotionGraph,
        ..Default::default()
    };
    let (g, e, m, what) = match std::env::var_os("RESEQ_PLANNER_RUN") {
        Some(dir) => {
            let dir = std::path::PathBuf::from(dir);
            let read = |name: &str| dir.join(name);
            let (_, m, _) = reseq_artifacts::read::<Motion>(&read("motion.art")).expect("motion");
            let (_, g, _) = reseq_artifacts::read::<Graph>(&read("graph.art")).expect("graph");
            let (_, e, _) =
                reseq_artifacts::read::<Embedding>(&read("embedding.art")).expect("embedding");
            let what = format!("{} ({} frames)", dir.display(), m.frames);
            (g, e, m, what)
        }
        None => {
            let (g, e, m) = synthetic();
            (g, e, m, format!("synthetic ({SYNTHETIC_FRAMES} frames)"))
        }
    };
    (g, e, m, what, s)
}

fn bench(c: &mut Criterion) {
    let (g, e, m, what, s) = input();
    eprintln!("planner bench on {what}, request {s:?}");
    let rounds: usize =
        std::env::var("RESEQ_PLANNER_ROUNDS").ok().and_then(|r| r.parse().ok()).unwrap_or(3);
    let mut ratios = Vec::new();
    for round in 0..rounds {
        let t0 = Instant::now();
        let old = plan_baseline(&g, &e, &m, &s).expect("baseline plan");
        let t1 = Instant::now();
        let new = plan(&g, &e, &m, &s).expect("plan");
        let t2 = Instant::now();
        assert_eq!(old, new, "the baseline and the new planner disagree");
        let (a, b) = ((t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64());
        ratios.push(a / b);
        eprintln!(
            "planner/alternating round {round}: baseline {a:.3} s, new {b:.3} s, ratio {:.2}x \
             ({} frames planned)",
            a / b,
            new.frames.len()
        );
    }
    ratios.sort_by(f64::total_cmp);
    if let Some(median) = ratios.get(rounds / 2) {
        eprintln!("planner/alternating median ratio {median:.2}x over {rounds} rounds");
    }
    let mut group = c.benchmark_group("planner");
    group.sample_size(10);
    group.bench_function("baseline", |b| b.iter(|| plan_baseline(&g, &e, &m, black_box(&s))));
    group.bench_function("new", |b| b.iter(|| plan(&g, &e, &m, black_box(&s))));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
