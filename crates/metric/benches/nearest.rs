//! Criterion benches of the metric stage's hot kernels: the nearest-neighbour lists
//! (`nearest`, GEMM screen + exact re-ranking) against the dense matrix (`distances`) on the
//! same L2 features, and the Lee lists.
//!
//! The features are a seeded random walk in 90 dimensions (a 31-joint skeleton, global
//! excluded), so that, as in motion capture, a frame's nearest are its neighbours in time.
//!
//! Run: `cargo bench -p reseq-metric --bench nearest -- --warm-up-time 1 --measurement-time 5`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use reseq_artifacts::{quat, GlobalDof, Joint, Metric, Motion, Skeleton, Tangent};
use reseq_metric::{distances, nearest, MetricSettings};

const JOINTS: usize = 31;

/// splitmix64 in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// A motion of `n` frames whose rotations wander smoothly (the Lee metric reads them) and a
/// tangent whose rows are a random walk (L2 reads those). The Daz names give Table 1's joints.
fn case(n: usize) -> (Motion, Tangent) {
    let names =
        ["hip", "lThigh", "rThigh", "lShin", "rShin", "lShldr", "rShldr", "lForeArm", "rForeArm"];
    let joints: Vec<Joint> = (0..JOINTS)
        .map(|k| Joint {
            name: names.get(k).map_or_else(|| format!("j{k}"), |s| (*s).to_owned()),
            parent: if k == 0 { None } else { Some(0) },
            offset: [0.0, 1.0, 0.0],
            channels: Vec::new(),
            end_site: None,
        })
        .collect();
    let mut r = Rng(7);
    let mut angle = vec![[0.0f64; 3]; JOINTS];
    let mut rotations = Vec::with_capacity(n * JOINTS);
    for _ in 0..n {
        for a in angle.iter_mut() {
            for v in a.iter_mut() {
                *v += 0.01 * r.next();
            }
            rotations.push(quat::exp(*a));
        }
    }
    let dim = 3 * (JOINTS - 1);
    let mut walk = vec![0.0f64; dim];
    let mut values = Vec::with_capacity(n * dim);
    for _ in 0..n {
        for v in walk.iter_mut() {
            *v += 0.02 * r.next();
        }
        values.extend_from_slice(&walk);
    }
    let motion = Motion {
        sources: vec!["bench".into()],
        skeleton: Skeleton { joints },
        frame_time: 1.0 / 120.0,
        frames: n,
        channels: Vec::new(),
        value_text: Default::default(),
        rotations,
        root_positions: vec![[0.0; 3]; n],
        height: 170.0,
        clip_starts: vec![0],
        source_frames: (0..n).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    };
    (motion, Tangent { frames: n, dim, values, global: GlobalDof::Exclude })
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("metric");
    group.sample_size(10);
    let l2 = MetricSettings::new(Metric::L2);
    let lee = MetricSettings::new(Metric::Lee);
    for n in [2000, 8000] {
        let (m, t) = case(n);
        group.bench_with_input(BenchmarkId::new("l2_nearest10", n), &n, |b, _| {
            b.iter(|| nearest(black_box(&m), black_box(&t), &l2, 10).map(|x| x.k))
        });
        group.bench_with_input(BenchmarkId::new("l2_dense", n), &n, |b, _| {
            b.iter(|| distances(black_box(&m), black_box(&t), &l2).map(|x| x.frames))
        });
    }
    let (m, t) = case(2000);
    group.bench_function("lee_nearest10/2000", |b| {
        b.iter(|| nearest(black_box(&m), black_box(&t), &lee, 10).map(|x| x.k))
    });
    group.finish();
}

criterion_group!(metric, benches);
criterion_main!(metric);
