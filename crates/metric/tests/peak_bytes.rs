//! `peak_bytes` against the memory `nearest` really touches: the peak resident set (Linux's
//! VmHWM, reset through /proc/self/clear_refs) beyond the resident set before the call, each
//! case in a fresh process (this test run again), since memory the allocator keeps after a
//! free would hide the next case's. The workspace forbids `unsafe`, so no counting
//! allocator; memory never touched is not counted, memory kept after a free is, so the test
//! errs towards failing.
#![cfg(target_os = "linux")]
#![allow(clippy::unwrap_used)]

use reseq_artifacts::{GlobalDof, Joint, Metric, Motion, Skeleton, Tangent, Up};
use reseq_metric::{nearest, peak_bytes, MetricSettings};

/// `VmRSS` or `VmHWM` of this process, in bytes.
fn status(field: &str) -> u128 {
    let text = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = text.lines().find(|l| l.starts_with(field)).unwrap();
    let kib: u128 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kib * 1024
}

/// `n` still frames of a three-joint skeleton with the tangent `values` (6 a frame).
fn library(values: Vec<f64>) -> (Motion, Tangent) {
    let n = values.len() / 6;
    let joints = (0..3)
        .map(|k| Joint {
            name: format!("j{k}"),
            parent: if k == 0 { None } else { Some(0) },
            offset: [0.0, 1.0, 0.0],
            channels: Vec::new(),
            end_site: None,
        })
        .collect();
    let mo = Motion {
        sources: vec!["test".into()],
        skeleton: Skeleton { joints },
        frame_time: 1.0 / 120.0,
        frames: n,
        channels: Vec::new(),
        value_text: Default::default(),
        rotations: vec![[1.0, 0.0, 0.0, 0.0]; 3 * n],
        root_positions: vec![[0.0; 3]; n],
        height: 1.0,
        clip_starts: vec![0],
        source_frames: (0..n).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: Up::Y,
        up_given: false,
    };
    reseq_artifacts::Payload::validate(&mo).unwrap();
    (mo, Tangent { frames: n, dim: 6, values, global: GlobalDof::Exclude })
}

/// Deterministic pseudo-random numbers in [-1, 1) (splitmix64).
fn noise(seed: u64, count: usize) -> Vec<f64> {
    let mut s = seed;
    (0..count)
        .map(|_| {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}

/// The bytes resident at the peak of `nearest` beyond those resident before it.
fn measured(mo: &Motion, t: &Tangent, k: usize, pool: &rayon::ThreadPool) -> u128 {
    pool.install(|| {
        // 5 resets the peak to the current resident set.
        std::fs::write("/proc/self/clear_refs", "5").unwrap();
        let before = status("VmRSS:");
        let nb = nearest(mo, t, &MetricSettings::new(Metric::L2), k).unwrap();
        let peak = status("VmHWM:");
        drop(nb);
        peak.saturating_sub(before)
    })
}

/// Which case a child process measures: `walk K` or `duplicates K`.
const CASE: &str = "RESEQ_PEAK_BYTES_CASE";

#[test]
fn nearest_stays_within_peak_bytes() {
    if let Ok(case) = std::env::var(CASE) {
        return measure(&case);
    }
    for case in ["walk 10", "walk 64", "duplicates 10", "duplicates 64"] {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "nearest_stays_within_peak_bytes", "--nocapture"])
            .env(CASE, case)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        eprint!("{err}");
        assert!(out.status.success(), "{case}: {err}");
    }
}

/// Checks one case against the budget, in this process.
fn measure(case: &str) {
    let (name, k) = case.split_once(' ').unwrap();
    let k: usize = k.parse().unwrap();
    let threads = 2;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    // A random walk (a frame's nearest are its neighbours in time), and a library where two
    // frames in three are one of 37 poses: hundreds of exact duplicates a row, all inside
    // the screen's slack, which a row must not hold all of.
    let n = 20_000;
    let values: Vec<f64> = if name == "walk" {
        let mut walk = [0.0f64; 6];
        noise(1, 6 * n)
            .chunks(6)
            .flat_map(|s| {
                for (w, x) in walk.iter_mut().zip(s) {
                    *w += 0.05 * x;
                }
                walk
            })
            .collect()
    } else {
        let poses = noise(2, 37 * 6);
        let free = noise(3, 6 * n);
        (0..n)
            .flat_map(|f| {
                let p = (f * 7919) % 37;
                if f % 3 == 0 { &free[6 * f..6 * f + 6] } else { &poses[6 * p..6 * p + 6] }.to_vec()
            })
            .collect()
    };
    let (mo, t) = library(values);
    let got = measured(&mo, &t, k, &pool);
    let budget = peak_bytes(n, 6, Some(k), threads);
    eprintln!("{name}, k {k}: {got} bytes of {budget}");
    assert!(got <= budget, "{name}, k {k}: {got} bytes, budget {budget}");
}
