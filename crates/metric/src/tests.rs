#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;
use reseq_artifacts::{Joint, Skeleton};

const DAZ: [&str; 10] = [
    "hip", "lThigh", "rThigh", "lShin", "rShin", "lShldr", "rShldr", "lForeArm", "rForeArm", "neck",
];

fn skeleton(names: &[&str]) -> Skeleton {
    let joints = names
        .iter()
        .enumerate()
        .map(|(k, name)| Joint {
            name: (*name).to_owned(),
            parent: if k == 0 { None } else { Some(0) },
            offset: [0.0, 1.0, 0.0],
            channels: Vec::new(),
            end_site: None,
        })
        .collect();
    Skeleton { joints }
}

/// A Motion from per-frame per-joint quaternions (`rots[frame][joint]`) and root positions.
fn motion(
    names: &[&str],
    rots: &[Vec<[f64; 4]>],
    pos: &[[f64; 3]],
    height: f64,
    clips: &[usize],
) -> Motion {
    let n = rots.len();
    let mo = Motion {
        sources: vec!["test".into()],
        skeleton: skeleton(names),
        frame_time: 1.0 / 120.0,
        frames: n,
        channels: Vec::new(),
        value_text: Default::default(),
        rotations: rots.iter().flatten().copied().collect(),
        root_positions: pos.to_vec(),
        height,
        clip_starts: clips.to_vec(),
        source_frames: (0..n).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    };
    mo.validate().unwrap();
    mo
}

/// A zero Tangent of the right shape: the Lee metric only checks its shape.
fn blank_tangent(mo: &Motion, global: GlobalDof) -> Tangent {
    let extra = if global == GlobalDof::Include { 6 } else { 0 };
    let dim = 3 * (mo.joint_count() - 1) + extra;
    Tangent { frames: mo.frames, dim, values: vec![0.0; mo.frames * dim], global }
}

fn still(n: usize, m: usize) -> (Vec<Vec<[f64; 4]>>, Vec<[f64; 3]>) {
    (vec![vec![quat::IDENTITY; m]; n], vec![[0.0; 3]; n])
}

fn lee_settings(nu_w: f64) -> MetricSettings {
    MetricSettings { metric: Metric::Lee, velocity_weight: nu_w, joint_map: None }
}

const X: [f64; 3] = [1.0, 0.0, 0.0];

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() < 1e-12, "{what}: {a} vs {b}");
}

fn assert_well_formed(d: &Distances) {
    let n = d.frames;
    assert_eq!(d.values.len(), n * n);
    for i in 0..n {
        assert_eq!(d.get(i, i).to_bits(), 0, "diagonal {i} is not exactly +0");
        for j in 0..n {
            let v = d.get(i, j);
            assert!(v.is_finite() && v >= 0.0, "D[{i},{j}] = {v}");
            assert_eq!(v.to_bits(), d.get(j, i).to_bits(), "D[{i},{j}] != D[{j},{i}]");
        }
    }
    d.validate().unwrap();
}

// ---------- L2 ----------

/// A motion of `m` still joints with `n` frames, and a Tangent holding `values`.
fn l2_case(n: usize, values: Vec<f64>, global: GlobalDof) -> (Motion, Tangent) {
    let extra = if global == GlobalDof::Include { 6 } else { 0 };
    let dim = values.len() / n;
    let m = (dim - extra) / 3 + 1;
    let names: Vec<String> = (0..m).map(|k| format!("j{k}")).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let (rots, pos) = still(n, m);
    let mo = motion(&names, &rots, &pos, 1.0, &[0]);
    (mo, Tangent { frames: n, dim, values, global })
}

#[test]
fn l2_hand_computed() {
    // Two frames 3-4-5 apart in a 3-vector tangent (two joints, global excluded).
    let (mo, t) = l2_case(2, vec![1.0, 2.0, 3.0, 4.0, 6.0, 3.0], GlobalDof::Exclude);
    let d = distances(&mo, &t, &MetricSettings::new(Metric::L2)).unwrap();
    assert_eq!(d.values.len(), 4);
    close(d.get(0, 1), 5.0, "3-4-5");
    assert_well_formed(&d);
    assert_eq!(d.metric, Metric::L2);
    assert_eq!(d.global, GlobalDof::Exclude);

    // Three frames: a 3-4-5 right triangle plus the third side, 6-8-10 scaled.
    let v = vec![0.0, 0.0, 0.0, 6.0, 0.0, 0.0, 6.0, 8.0, 0.0];
    let (mo, t) = l2_case(3, v, GlobalDof::Exclude);
    let d = distances(&mo, &t, &MetricSettings::new(Metric::L2)).unwrap();
    close(d.get(0, 1), 6.0, "0-1");
    close(d.get(1, 2), 8.0, "1-2");
    close(d.get(0, 2), 10.0, "0-2");
    assert_well_formed(&d);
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

fn naive_l2(t: &Tangent, i: usize, j: usize) -> f64 {
    t.row(i).iter().zip(t.row(j)).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt()
}

#[test]
fn l2_gram_form_agrees_with_the_naive_loop() {
    // 70 frames (several row blocks and column tiles), 132 values: 43 joints + global. An
    // offset of 50 imitates nu's drift away from 0.
    let n = 70;
    let dim = 3 * 42 + 6;
    let values: Vec<f64> = noise(7, n * dim).iter().map(|v| 50.0 + v).collect();
    let (mo, t) = l2_case(n, values, GlobalDof::Include);
    let d = distances(&mo, &t, &MetricSettings::new(Metric::L2)).unwrap();
    assert_well_formed(&d);
    for i in 0..n {
        for j in 0..n {
            let want = naive_l2(&t, i, j);
            let got = d.get(i, j);
            assert!((got - want).abs() <= 1e-9 * want, "D[{i},{j}] = {got}, naive {want}");
        }
    }
}

#[test]
fn l2_identical_frames_are_exactly_zero() {
    let mut values = noise(3, 4 * 6);
    let copy: Vec<f64> = values[..6].to_vec();
    values[18..24].copy_from_slice(&copy);
    let (mo, t) = l2_case(4, values, GlobalDof::Exclude);
    let d = distances(&mo, &t, &MetricSettings::new(Metric::L2)).unwrap();
    assert_eq!(d.get(0, 3), 0.0);
    assert!(d.get(0, 1) > 0.0);
    assert_well_formed(&d);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let n = 90;
    let dim = 3 * 9;
    let (mo, t) = l2_case(n, noise(11, n * dim), GlobalDof::Exclude);
    let run = |threads: usize, s: &MetricSettings, mo: &Motion, t: &Tangent| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| distances(mo, t, s)).unwrap()
    };
    let l2 = MetricSettings::new(Metric::L2);
    let one = run(1, &l2, &mo, &t);
    assert_eq!(one, run(2, &l2, &mo, &t));
    assert_eq!(one, run(3, &l2, &mo, &t));

    let rots: Vec<Vec<[f64; 4]>> = (0..n)
        .map(|i| {
            noise(100 + i as u64, 40)
                .chunks(4)
                .map(|c| quat::normalize([c[0] + 1.5, c[1], c[2], c[3]]))
                .collect()
        })
        .collect();
    let pos: Vec<[f64; 3]> = noise(5, 3 * n).chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    let lmo = motion(&DAZ, &rots, &pos, 1.7, &[0, 40]);
    let lt = blank_tangent(&lmo, GlobalDof::Include);
    let lee = lee_settings(1.0);
    let one = run(1, &lee, &lmo, &lt);
    assert_eq!(one, run(2, &lee, &lmo, &lt));
    assert_eq!(one, run(3, &lee, &lmo, &lt));
}

// ---------- Lee ----------

#[test]
fn lee_pose_term_with_table_1_weights() {
    let t = 0.8;
    let (mut rots, pos) = still(2, DAZ.len());
    rots[1][1] = quat::from_axis_angle(X, t); // lThigh, weight 1.0
    rots[1][9] = quat::from_axis_angle(X, 1.0); // neck, weight 0: must not count
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let tan = blank_tangent(&mo, GlobalDof::Exclude);
    let d = distances(&mo, &tan, &lee_settings(1.0)).unwrap();
    // Two frames share one velocity (forward at 0, backward at 1): only the pose term.
    close(d.get(0, 1), 1.0 * (t / 2.0) * (t / 2.0), "hip only");
    assert_well_formed(&d);
    assert_eq!(d.metric, Metric::Lee);

    // Add a knee (lShin) rotation of t2 about another axis.
    let t2 = 0.5;
    rots[1][3] = quat::from_axis_angle([0.0, 0.6, 0.8], t2);
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let d = distances(&mo, &tan, &lee_settings(1.0)).unwrap();
    close(d.get(0, 1), (t / 2.0).powi(2) + 0.0901 * (t2 / 2.0).powi(2), "hip + knee");

    // Shoulder and elbow.
    rots[1][6] = quat::from_axis_angle(X, 0.3); // rShldr
    rots[1][7] = quat::from_axis_angle(X, 0.9); // lForeArm
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let d = distances(&mo, &tan, &lee_settings(1.0)).unwrap();
    let want = (t / 2.0).powi(2)
        + 0.0901 * (t2 / 2.0).powi(2)
        + 0.7884 * 0.15f64.powi(2)
        + 0.0247 * 0.45f64.powi(2);
    close(d.get(0, 1), want, "all four roles");
}

#[test]
fn lee_root_translation_only_with_global_dof() {
    let (mut rots, mut pos) = still(2, DAZ.len());
    rots[1][0] = quat::from_axis_angle(X, 1.0); // the root: weight 0 either way
    pos[1] = [3.0, 0.0, 4.0];
    let mo = motion(&DAZ, &rots, &pos, 2.0, &[0]);
    let ex = distances(&mo, &blank_tangent(&mo, GlobalDof::Exclude), &lee_settings(1.0)).unwrap();
    assert_eq!(ex.get(0, 1), 0.0);
    assert_eq!(ex.global, GlobalDof::Exclude);
    let inc = distances(&mo, &blank_tangent(&mo, GlobalDof::Include), &lee_settings(1.0)).unwrap();
    close(inc.get(0, 1), 2.5 * 2.5, "|dr / H|^2");
    assert_eq!(inc.global, GlobalDof::Include);
}

#[test]
fn lee_velocity_term_on_three_frames() {
    let (a, b) = (0.6, 0.2);
    let (mut rots, mut pos) = still(3, DAZ.len());
    rots[1][1] = quat::from_axis_angle(X, a);
    rots[2][1] = quat::from_axis_angle(X, a + b);
    pos[1] = [2.0, 0.0, 0.0];
    pos[2] = [2.0, 0.0, 6.0];
    let h = 2.0;
    let mo = motion(&DAZ, &rots, &pos, h, &[0]);
    let nu_w = 2.0;
    // Angular velocities (half angles): w0 = a/2, w1 = b/2, w2 = b/2 (backward).
    let d = distances(&mo, &blank_tangent(&mo, GlobalDof::Exclude), &lee_settings(nu_w)).unwrap();
    let dv = ((a - b) / 2.0).powi(2);
    close(d.get(0, 1), (a / 2.0).powi(2) + nu_w * dv, "0-1");
    close(d.get(0, 2), ((a + b) / 2.0).powi(2) + nu_w * dv, "0-2");
    close(d.get(1, 2), (b / 2.0).powi(2), "1-2");
    assert_well_formed(&d);

    // With global dof: r = pos / 2 = (0,0,0), (1,0,0), (1,0,3); rv = (1,0,0), (0,0,3), (0,0,3).
    let d = distances(&mo, &blank_tangent(&mo, GlobalDof::Include), &lee_settings(nu_w)).unwrap();
    close(d.get(0, 1), (a / 2.0).powi(2) + 1.0 + nu_w * (dv + 10.0), "0-1 global");
    close(d.get(0, 2), ((a + b) / 2.0).powi(2) + 10.0 + nu_w * (dv + 10.0), "0-2 global");
    close(d.get(1, 2), (b / 2.0).powi(2) + 9.0, "1-2 global");

    // nu_w = 0 leaves the pose term.
    let d = distances(&mo, &blank_tangent(&mo, GlobalDof::Exclude), &lee_settings(0.0)).unwrap();
    close(d.get(0, 1), (a / 2.0).powi(2), "nu_w = 0");
}

#[test]
fn lee_velocities_stay_inside_each_clip() {
    // Frames 0-1 are one clip, 2-3 another; a big jump between frames 1 and 2 must not enter
    // any velocity.
    let (mut rots, pos) = still(4, DAZ.len());
    rots[1][1] = quat::from_axis_angle(X, 0.2);
    rots[2][1] = quat::from_axis_angle(X, 2.0);
    rots[3][1] = quat::from_axis_angle(X, 2.2);
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0, 2]);
    let d = distances(&mo, &blank_tangent(&mo, GlobalDof::Exclude), &lee_settings(1.0)).unwrap();
    // Every frame's velocity is 0.1 (half of 0.2): only pose terms remain.
    close(d.get(1, 2), 0.9f64.powi(2), "1-2");
    close(d.get(0, 3), 1.1f64.powi(2), "0-3");
    assert_eq!(d.clip_starts, vec![0, 2]);
}

#[test]
fn lee_is_invariant_to_quaternion_sign() {
    let n = 6;
    let rots: Vec<Vec<[f64; 4]>> = (0..n)
        .map(|i| {
            (0..DAZ.len())
                .map(|k| quat::from_axis_angle([0.0, 0.6, 0.8], 0.7 * (i * (k + 1)) as f64))
                .collect()
        })
        .collect();
    let pos: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, 0.0, 0.5]).collect();
    let mut flipped = rots.clone();
    for q in flipped[4..].iter_mut().flatten() {
        *q = quat::neg(*q);
    }
    let a = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let b = motion(&DAZ, &flipped, &pos, 1.0, &[0]);
    for g in [GlobalDof::Exclude, GlobalDof::Include] {
        let da = distances(&a, &blank_tangent(&a, g), &lee_settings(1.0)).unwrap();
        let db = distances(&b, &blank_tangent(&b, g), &lee_settings(1.0)).unwrap();
        for (x, y) in da.values.iter().zip(&db.values) {
            assert!((x - y).abs() < 1e-12, "{x} vs {y}");
        }
        assert!(da.get(0, 4) > 0.1, "the frames must differ");
    }
}

// ---------- joint weights ----------

fn weight_of(w: &JointWeights, s: &Skeleton, name: &str) -> f64 {
    w.weights[s.joint_index(name).unwrap()]
}

#[test]
fn each_naming_profile_is_found() {
    let cases: [(&str, [&str; 8]); 4] = [
        (
            "MotionBuilder/Mixamo",
            [
                "LeftUpLeg",
                "RightUpLeg",
                "LeftLeg",
                "RightLeg",
                "LeftArm",
                "RightArm",
                "LeftForeArm",
                "RightForeArm",
            ],
        ),
        ("Daz", ["lThigh", "rThigh", "lShin", "rShin", "lShldr", "rShldr", "lForeArm", "rForeArm"]),
        (
            "3dsMax",
            [
                "LeftHip",
                "RightHip",
                "LeftKnee",
                "RightKnee",
                "LeftShoulder",
                "RightShoulder",
                "LeftElbow",
                "RightElbow",
            ],
        ),
        (
            "CMU ASF",
            ["lfemur", "rfemur", "ltibia", "rtibia", "lhumerus", "rhumerus", "lradius", "rradius"],
        ),
    ];
    let want = [1.0, 1.0, 0.0901, 0.0901, 0.7884, 0.7884, 0.0247, 0.0247];
    for (profile, names) in cases {
        // Root first, the eight in a shuffled order, one unweighted joint.
        let mut all = vec!["root"];
        all.extend([5, 2, 7, 0, 3, 6, 1, 4].map(|i| names[i]));
        all.push("head");
        let s = skeleton(&all);
        let w = joint_weights(&s, None).unwrap();
        assert_eq!(w.profile, profile);
        for (name, wk) in names.iter().zip(want) {
            assert_eq!(weight_of(&w, &s, name), wk, "{profile}: {name}");
        }
        assert_eq!(weight_of(&w, &s, "root"), 0.0);
        assert_eq!(weight_of(&w, &s, "head"), 0.0);
        let total: f64 = w.weights.iter().sum();
        close(total, 2.0 * (1.0 + 0.0901 + 0.7884 + 0.0247), profile);
    }
}

#[test]
fn left_shoulder_means_the_shoulder_only_under_3dsmax() {
    // MotionBuilder: LeftShoulder is the clavicle, LeftArm the upper arm.
    let mb = skeleton(&[
        "Hips",
        "LeftUpLeg",
        "LeftLeg",
        "RightUpLeg",
        "RightLeg",
        "LeftShoulder",
        "LeftArm",
        "LeftForeArm",
        "RightShoulder",
        "RightArm",
        "RightForeArm",
    ]);
    let w = joint_weights(&mb, None).unwrap();
    assert_eq!(w.profile, "MotionBuilder/Mixamo");
    assert_eq!(weight_of(&w, &mb, "LeftArm"), 0.7884);
    assert_eq!(weight_of(&w, &mb, "RightArm"), 0.7884);
    assert_eq!(weight_of(&w, &mb, "LeftShoulder"), 0.0);
    assert_eq!(weight_of(&w, &mb, "RightShoulder"), 0.0);

    let max = skeleton(&[
        "Hips",
        "LeftHip",
        "LeftKnee",
        "RightHip",
        "RightKnee",
        "LeftShoulder",
        "LeftElbow",
        "RightShoulder",
        "RightElbow",
    ]);
    let w = joint_weights(&max, None).unwrap();
    assert_eq!(w.profile, "3dsMax");
    assert_eq!(weight_of(&w, &max, "LeftShoulder"), 0.7884);
    assert_eq!(weight_of(&w, &max, "RightElbow"), 0.0247);
}

#[test]
fn unknown_skeleton_is_an_error_listing_its_joints() {
    // Seven of the eight Daz names: not enough.
    let s =
        skeleton(&["hip", "lThigh", "rThigh", "lShin", "rShin", "lShldr", "rShldr", "lForeArm"]);
    let e = joint_weights(&s, None).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, MetricError::NoProfile { .. }), "{msg}");
    assert!(msg.contains("hip, lThigh, rThigh, lShin, rShin, lShldr, rShldr, lForeArm"), "{msg}");
    assert!(msg.contains("Daz") && msg.contains("CMU ASF"), "{msg}");

    // The Lee metric fails the same way; L2 does not need the names.
    let names = ["a", "b", "c"];
    let (rots, pos) = still(2, 3);
    let mo = motion(&names, &rots, &pos, 1.0, &[0]);
    let t = blank_tangent(&mo, GlobalDof::Exclude);
    let e = distances(&mo, &t, &lee_settings(1.0)).unwrap_err();
    assert!(e.to_string().contains("a, b, c"), "{e}");
    assert!(distances(&mo, &t, &MetricSettings::new(Metric::L2)).is_ok());
}

fn map(names: [&str; 8]) -> JointMap {
    let s = |a: usize| [names[a].to_owned(), names[a + 1].to_owned()];
    JointMap { hips: s(0), knees: s(2), shoulders: s(4), elbows: s(6) }
}

#[test]
fn a_user_map_overrides_the_profiles() {
    let s = skeleton(&DAZ);
    // Swap the roles of thighs and forearms, and name the root as a hip.
    let m = map(["hip", "lForeArm", "lShin", "rShin", "lShldr", "rShldr", "lThigh", "rThigh"]);
    let w = joint_weights(&s, Some(&m)).unwrap();
    assert_eq!(w.profile, "user map");
    assert_eq!(weight_of(&w, &s, "hip"), 1.0, "a map may weight the root");
    assert_eq!(weight_of(&w, &s, "lForeArm"), 1.0);
    assert_eq!(weight_of(&w, &s, "lThigh"), 0.0247);
    assert_eq!(weight_of(&w, &s, "rThigh"), 0.0247);
    assert_eq!(weight_of(&w, &s, "rForeArm"), 0.0);
    assert_eq!(weight_of(&w, &s, "neck"), 0.0);

    let missing = map(["hip", "nope", "lShin", "rShin", "lShldr", "rShldr", "lThigh", "rThigh"]);
    let e = joint_weights(&s, Some(&missing)).unwrap_err();
    assert!(matches!(e, MetricError::MapJointMissing { role: "hip", .. }), "{e}");
    assert!(e.to_string().contains("`nope`") && e.to_string().contains("neck"), "{e}");

    let twice = map(["hip", "hip", "lShin", "rShin", "lShldr", "rShldr", "lThigh", "rThigh"]);
    assert!(matches!(joint_weights(&s, Some(&twice)), Err(MetricError::MapDuplicate { .. })));

    // And the map reaches the metric: lThigh now has the elbow weight.
    let (mut rots, pos) = still(2, DAZ.len());
    rots[1][1] = quat::from_axis_angle(X, 0.8);
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let settings = MetricSettings { joint_map: Some(m), ..lee_settings(1.0) };
    let d = distances(&mo, &blank_tangent(&mo, GlobalDof::Exclude), &settings).unwrap();
    close(d.get(0, 1), 0.0247 * 0.16, "mapped weight");
}

#[test]
fn a_profile_never_weights_the_root() {
    // A skeleton whose root happens to carry a profile name.
    let names = ["lThigh", "rThigh", "lShin", "rShin", "lShldr", "rShldr", "lForeArm", "rForeArm"];
    let s = skeleton(&names);
    let w = joint_weights(&s, None).unwrap();
    assert_eq!(w.profile, "Daz");
    assert_eq!(w.weights[0], 0.0);
    assert_eq!(w.weights[1], 1.0);
}

// ---------- checks and header ----------

#[test]
fn preconditions_are_errors() {
    let (rots, pos) = still(3, DAZ.len());
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let t = blank_tangent(&mo, GlobalDof::Exclude);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let e = distances(&mo, &t, &lee_settings(bad)).unwrap_err();
        assert!(matches!(e, MetricError::Setting(_)), "{e}");
    }
    let mut short = t.clone();
    short.frames = 2;
    short.values.truncate(2 * short.dim);
    let e = distances(&mo, &short, &lee_settings(1.0)).unwrap_err();
    assert!(matches!(e, MetricError::FrameMismatch { tangent: 2, motion: 3 }), "{e}");

    // A tangent whose global setting does not fit its width.
    let mut wrong = t.clone();
    wrong.global = GlobalDof::Include;
    let e = distances(&mo, &wrong, &MetricSettings::new(Metric::L2)).unwrap_err();
    assert!(matches!(e, MetricError::DimMismatch { .. }), "{e}");

    let mut nan = t.clone();
    nan.values[5] = f64::NAN;
    let e = distances(&mo, &nan, &MetricSettings::new(Metric::L2)).unwrap_err();
    assert!(matches!(e, MetricError::NonFiniteTangent { frame: 0 }), "{e}");

    let mut big = t.clone();
    big.values[0] = 1e300;
    let e = distances(&mo, &big, &MetricSettings::new(Metric::L2)).unwrap_err();
    assert!(matches!(e, MetricError::NonFiniteDistance { .. }), "{e}");

    // A valid motion, then a stored rotation made non-unit (as a crafted artifact could).
    let mut bad = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let m = bad.joint_count();
    bad.rotations[m + 4] = [0.5, 0.0, 0.0, 0.0];
    let e = distances(&bad, &t, &lee_settings(1.0)).unwrap_err();
    assert!(matches!(&e, MetricError::InvalidMotion(m) if m.contains("frame 1, joint 4")), "{e}");

    let empty = motion(&DAZ, &[], &[], 1.0, &[]);
    let e = distances(&empty, &blank_tangent(&empty, GlobalDof::Exclude), &lee_settings(1.0));
    assert!(matches!(e, Err(MetricError::NoFrames)));

    let mut broken = mo.clone();
    broken.root_positions.pop();
    let e = distances(&broken, &t, &lee_settings(1.0)).unwrap_err();
    assert!(matches!(e, MetricError::InvalidMotion(_)), "{e}");
}

#[test]
fn one_frame_gives_a_zero_matrix() {
    let (rots, pos) = still(1, DAZ.len());
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    for s in [MetricSettings::new(Metric::L2), lee_settings(1.0)] {
        let d = distances(&mo, &blank_tangent(&mo, GlobalDof::Include), &s).unwrap();
        assert_eq!(d.values, vec![0.0]);
        assert_eq!(d.frame_time, mo.frame_time);
    }
}

#[test]
fn header_records_every_setting() {
    let h = header(&lee_settings(0.5));
    assert_eq!(h.kind, ArtifactKind::Distances);
    assert_eq!(h.producer, "reseq-metric");
    assert_eq!(h.settings["metric"], "lee");
    assert_eq!(h.settings["velocity_weight"], "0.5");
    assert_eq!(h.settings["joint_map"], "default");
    assert_eq!(h.settings.len(), 3);
    let m = map(["a", "b", "c", "d", "e", "f", "g", "h"]);
    let h = header(&MetricSettings { joint_map: Some(m), ..MetricSettings::new(Metric::L2) });
    assert_eq!(h.settings["metric"], "l2");
    assert_eq!(h.settings["velocity_weight"], "1.0");
    assert_eq!(h.settings["joint_map"], "hips=a,b knees=c,d shoulders=e,f elbows=g,h");
}

// ---------- properties ----------

fn arb_motion() -> impl Strategy<Value = (Motion, Vec<f64>)> {
    (1usize..8, 0usize..3).prop_flat_map(|(n, split)| {
        let m = DAZ.len();
        (
            proptest::collection::vec(
                (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
                n * m,
            ),
            proptest::collection::vec(-50.0f64..50.0, 3 * n),
            proptest::collection::vec(-3.0f64..3.0, n * (3 * (m - 1) + 6)),
            Just(n),
            Just(split),
        )
            .prop_map(move |(q, p, tv, n, split)| {
                let rots: Vec<Vec<[f64; 4]>> = q
                    .chunks(m)
                    .map(|fr| {
                        fr.iter()
                            .map(|&(w, x, y, z)| {
                                // Keep away from the zero quaternion before normalising.
                                let w = if w >= 0.0 { w + 0.1 } else { w - 0.1 };
                                quat::normalize([w, x, y, z])
                            })
                            .collect()
                    })
                    .collect();
                let pos: Vec<[f64; 3]> = p.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
                let clips = if split > 0 && split < n { vec![0, split] } else { vec![0] };
                (motion(&DAZ, &rots, &pos, 1.7, &clips), tv)
            })
    })
}

proptest! {
    #[test]
    fn matrices_are_symmetric_with_zero_diagonal((mo, tv) in arb_motion(), nu_w in 0.0f64..3.0) {
        for global in [GlobalDof::Exclude, GlobalDof::Include] {
            let mut t = blank_tangent(&mo, global);
            let len = t.values.len();
            t.values.copy_from_slice(&tv[..len]);
            for metric in [Metric::L2, Metric::Lee] {
                let s = MetricSettings { metric, velocity_weight: nu_w, joint_map: None };
                let d = distances(&mo, &t, &s).unwrap();
                assert_well_formed(&d);
                prop_assert_eq!(d.global, global);
                if metric == Metric::L2 {
                    for i in 0..d.frames {
                        for j in 0..d.frames {
                            let want = naive_l2(&t, i, j);
                            prop_assert!((d.get(i, j) - want).abs() <= 1e-9 * want.max(1.0));
                        }
                    }
                }
            }
        }
    }
}

// ---------- nearest neighbours without the dense matrix ----------

/// Row `i` of the exact order: the other frames by `(distance, index)`, first `k`.
fn brute_rows(n: usize, k: usize, dist: impl Fn(usize, usize) -> f64) -> Vec<Vec<(f64, u32)>> {
    (0..n)
        .map(|i| {
            let mut row: Vec<(f64, u32)> =
                (0..n).filter(|&j| j != i).map(|j| (dist(i, j), j as u32)).collect();
            row.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            row.truncate(k);
            row
        })
        .collect()
}

fn rows_of(nb: &Neighbours) -> Vec<Vec<(f64, u32)>> {
    (0..nb.frames)
        .map(|i| nb.row_distances(i).iter().copied().zip(nb.row(i).iter().copied()).collect())
        .collect()
}

/// Same neighbours in the same order, distances within `tol` relative.
fn assert_same_rows(got: &[Vec<(f64, u32)>], want: &[Vec<(f64, u32)>], tol: f64) {
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let gi: Vec<u32> = g.iter().map(|e| e.1).collect();
        let wi: Vec<u32> = w.iter().map(|e| e.1).collect();
        assert_eq!(gi, wi, "row {i}");
        for (a, b) in g.iter().zip(w) {
            assert!((a.0 - b.0).abs() <= tol * b.0.max(1e-300), "row {i}: {} vs {}", a.0, b.0);
        }
    }
}

#[test]
fn l2_nearest_is_the_exact_order_of_the_naive_distances() {
    // 150 frames: three row blocks; offset 50 imitates nu's drift.
    let n = 150;
    let dim = 3 * 9;
    let values: Vec<f64> = noise(11, n * dim).iter().map(|v| 50.0 + v).collect();
    let (mo, t) = l2_case(n, values, GlobalDof::Exclude);
    for k in [1, 4, 10, n - 1] {
        let nb = nearest(&mo, &t, &MetricSettings::new(Metric::L2), k).unwrap();
        nb.validate().unwrap();
        assert_eq!(nb.k, k);
        assert_same_rows(&rows_of(&nb), &brute_rows(n, k, |i, j| naive_l2(&t, i, j)), 1e-12);
    }
}

#[test]
fn l2_nearest_ranks_exactly_where_the_gram_screen_cannot() {
    // Two clusters 2e4 apart whose members differ by about 1e-6: the Gram form's rounding
    // (about 1e-7 in squared distance) is far larger than the gaps it would have to rank.
    let n = 80;
    let dim = 6;
    let jitter = noise(5, n * dim);
    let values: Vec<f64> = (0..n * dim)
        .map(|x| {
            let side = if (x / dim) % 2 == 0 { 1e4 } else { -1e4 };
            side + 1e-6 * jitter[x]
        })
        .collect();
    let (mo, t) = l2_case(n, values, GlobalDof::Exclude);
    let nb = nearest(&mo, &t, &MetricSettings::new(Metric::L2), 5).unwrap();
    // The order must be that of the direct distances of the centred rows (what `nearest`
    // computes); centring moves the values by at most an ulp of 1e4, so compare the order
    // against the centred naive distances.
    let c = Centred::new(&t.values, n, dim);
    let want = brute_rows(n, 5, |i, j| c.exact(i, j));
    assert_same_rows(&rows_of(&nb), &want, 0.0);
    for (i, row) in rows_of(&nb).iter().enumerate() {
        for &(d, j) in row {
            assert_eq!(j as usize % 2, i % 2, "row {i}: neighbour {j} is in the other cluster");
            assert!(d < 1e-4, "row {i}: {d}");
        }
    }
}

#[test]
fn l2_nearest_breaks_ties_by_lower_index_and_spans_column_tiles() {
    // 2100 frames (two column tiles) on a line with every position taken twice: frame f sits
    // at f / 2, so each frame's nearest is its twin at distance 0, then two at 0.5... ties
    // everywhere, each broken by the lower index.
    let n = 2100;
    let values: Vec<f64> = (0..n).flat_map(|f| [(f / 2) as f64, 0.0, 0.0]).collect();
    let (mo, t) = l2_case(n, values, GlobalDof::Exclude);
    let nb = nearest(&mo, &t, &MetricSettings::new(Metric::L2), 3).unwrap();
    let want = brute_rows(n, 3, |i, j| naive_l2(&t, i, j));
    assert_same_rows(&rows_of(&nb), &want, 0.0);
    // Frame 10 (position 5): twin 11, then positions 4 and 6: frames 8 and 9 before 12 and 13.
    assert_eq!(nb.row(10), &[11, 8, 9]);
    assert_eq!(nb.row_distances(10), &[0.0, 1.0, 1.0]);
}

#[test]
fn lee_nearest_matches_the_dense_matrix_bit_for_bit() {
    let n = 60;
    let m = DAZ.len();
    let angles = noise(21, n * m);
    let rots: Vec<Vec<[f64; 4]>> = (0..n)
        .map(|f| {
            (0..m).map(|j| quat::exp([angles[f * m + j], 0.3 * angles[f * m + j], 0.0])).collect()
        })
        .collect();
    let pos: Vec<[f64; 3]> = (0..n).map(|f| [f as f64, 0.0, 0.5 * f as f64]).collect();
    let mo = motion(&DAZ, &rots, &pos, 170.0, &[0, 25]);
    let t = blank_tangent(&mo, GlobalDof::Include);
    let s = lee_settings(0.7);
    let d = distances(&mo, &t, &s).unwrap();
    let nb = nearest(&mo, &t, &s, 7).unwrap();
    nb.validate().unwrap();
    assert_same_rows(&rows_of(&nb), &brute_rows(n, 7, |i, j| d.get(i, j)), 0.0);
    // Successor distances: D(i, i + 1) inside a clip, 0 at each clip's last frame.
    for i in 0..n {
        let want = if i == 24 || i == n - 1 { 0.0 } else { d.get(i, i + 1) };
        assert_eq!(nb.successor[i].to_bits(), want.to_bits(), "successor {i}");
    }
}

#[test]
fn nearest_caps_k_and_handles_tiny_inputs() {
    let (mo, t) = l2_case(4, noise(2, 12), GlobalDof::Exclude);
    let nb = nearest(&mo, &t, &MetricSettings::new(Metric::L2), 10).unwrap();
    assert_eq!(nb.k, 3, "k is capped at frames - 1");
    nb.validate().unwrap();
    let (mo, t) = l2_case(1, noise(2, 3), GlobalDof::Exclude);
    let nb = nearest(&mo, &t, &MetricSettings::new(Metric::L2), 2).unwrap();
    assert_eq!((nb.k, nb.indices.len(), nb.successor.as_slice()), (0, 0, &[0.0][..]));
    nb.validate().unwrap();
    assert!(matches!(
        nearest(&mo, &t, &MetricSettings::new(Metric::L2), 0),
        Err(MetricError::ZeroNeighbours)
    ));
}

#[test]
fn nearest_does_not_depend_on_the_thread_count() {
    let n = 200;
    let dim = 3 * 9;
    let (mo, t) = l2_case(n, noise(9, n * dim), GlobalDof::Exclude);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| nearest(&mo, &t, &MetricSettings::new(Metric::L2), 6).unwrap())
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.indices, b.indices);
    let bits = |nb: &Neighbours| nb.distances.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
}

/// A library of `n` frames in 6 dimensions on a coarse grid, with ties and duplicates
/// everywhere: two frames in three are one of 37 poses (about 40 copies each), the others
/// random grid points, so many rows' nearest are exact duplicates at distance 0 (ranked by
/// index) and many distances tie.
fn grid_library(n: usize, seed: u64) -> (Motion, Tangent) {
    let dim = 6;
    let poses = noise(seed, 37 * dim);
    let free = noise(seed + 1, n * dim);
    let values: Vec<f64> = (0..n)
        .flat_map(|f| {
            let v: Vec<f64> = if f % 3 == 0 {
                free[f * dim..(f + 1) * dim].to_vec()
            } else {
                let p = (f * 7919) % 37;
                poses[p * dim..(p + 1) * dim].to_vec()
            };
            v.into_iter().map(|x| (4.0 * x).round() + 100.0)
        })
        .collect();
    l2_case(n, values, GlobalDof::Exclude)
}

#[test]
fn l2_nearest_offers_each_pair_to_both_rows_across_waves_and_tiles() {
    // 2300 frames: 36 row blocks (the last of 60 rows), five waves, two column tiles; each
    // pair's product is made by one block and offered to both of its rows. k = 50 is more
    // than a pose's copies, so rows also rank the ties beyond them; k = 30 fills a row with
    // duplicates inside the slack, which TopK settles exactly as it goes.
    let n = 2300;
    let (mo, t) = grid_library(n, 31);
    let c = Centred::new(&t.values, n, t.dim);
    let run = |threads: usize, k: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| nearest(&mo, &t, &MetricSettings::new(Metric::L2), k).unwrap())
    };
    for k in [1, 30, 50] {
        let want = brute_rows(n, k, |i, j| c.exact(i, j));
        let one = run(1, k);
        assert_same_rows(&rows_of(&one), &want, 0.0);
        let two = run(2, k);
        assert_eq!(one, two, "k {k}: 1 and 2 threads");
    }
}

#[test]
fn top_k_does_not_depend_on_the_order_of_offers_and_stays_within_its_cap() {
    // 3000 keys whose exact values (distances from 3, 0.5 apart: ties) are offered squared with an
    // error up to half the slack, as the L2 screen offers them; most lie inside the slack of
    // the 20th, so the keys are settled exactly many times. Any order gives the exact order.
    let (k, slack) = (20, 0.9);
    let exact: Vec<f64> =
        noise(3, 3000).iter().map(|x| 3.0 + ((x + 1.0) * 8.0).round() / 2.0).collect();
    let err = noise(4, 3000);
    let offered: Vec<f64> = exact.iter().zip(&err).map(|(e, x)| e * e + 0.5 * slack * x).collect();
    let mut want: Vec<(f64, u32)> = exact.iter().copied().zip(0..).collect();
    want.sort_by(key_cmp);
    want.truncate(k);
    let orders: [Vec<usize>; 3] = [
        (0..3000).collect(),
        (0..3000).rev().collect(),
        (0..3000).map(|x| (x * 1231) % 3000).collect(),
    ];
    for order in &orders {
        let mut top = TopK::new(k, slack, |d| d * d);
        for &j in order {
            top.offer(offered[j], j as u32, |j, _| exact[j as usize]);
            assert!(top.keys.capacity() <= TopK::cap(k), "a row holds {}", top.keys.capacity());
        }
        assert_eq!(top.finish(|j, _| exact[j as usize]), want);
    }
}

/// The words of each error a user can meet (issue 13: every message read by a test).
#[test]
fn each_error_reads_as_it_should() {
    let (rots, pos) = still(3, DAZ.len());
    let mo = motion(&DAZ, &rots, &pos, 1.0, &[0]);
    let t = blank_tangent(&mo, GlobalDof::Exclude);
    let l2 = MetricSettings::new(Metric::L2);
    let msg =
        |m: &Motion, t: &Tangent, s: &MetricSettings| distances(m, t, s).unwrap_err().to_string();
    assert_eq!(
        msg(&mo, &t, &lee_settings(-1.0)),
        "invalid setting: velocity_weight must be a finite number >= 0, not -1"
    );
    let empty = motion(&DAZ, &[], &[], 1.0, &[]);
    assert_eq!(
        msg(&empty, &blank_tangent(&empty, GlobalDof::Exclude), &l2),
        "the motion has no frames; there is nothing to compare"
    );
    let mut broken = mo.clone();
    broken.root_positions.pop();
    assert!(msg(&broken, &t, &l2).starts_with("inconsistent motion: "));
    let mut torn = t.clone();
    torn.values.pop();
    assert!(msg(&mo, &torn, &l2).starts_with("inconsistent tangent: "));
    let mut short = t.clone();
    short.frames = 2;
    short.values.truncate(2 * short.dim);
    assert_eq!(
        msg(&mo, &short, &l2),
        "the tangent has 2 frames but the motion has 3: they do not belong together"
    );
    let mut wrong = t.clone();
    wrong.global = GlobalDof::Include;
    let e = msg(&mo, &wrong, &l2);
    assert!(e.starts_with(&format!("the tangent's frame vectors have {} values, but the motion's {} joints with global dof include give ", t.dim, DAZ.len())), "{e}");
    assert!(e.ends_with(": they do not belong together"), "{e}");
    let mut nan = t.clone();
    nan.values[5] = f64::NAN;
    assert_eq!(msg(&mo, &nan, &l2), "tangent frame 0 holds a value that is not finite");
    let mut big = t.clone();
    big.values[0] = 1e300;
    let e = msg(&mo, &big, &l2);
    assert!(e.starts_with("distance between frames 0 and "), "{e}");
    assert!(e.ends_with(" is not finite (the input values are too large)"), "{e}");
    let e = nearest(&mo, &t, &l2, 0).unwrap_err().to_string();
    assert_eq!(e, "the number of nearest neighbours per frame must be at least 1");

    let s = skeleton(&["a", "b", "c"]);
    let e = joint_weights(&s, None).unwrap_err().to_string();
    assert!(e.starts_with("the skeleton matches none of the joint naming profiles ("), "{e}");
    assert!(e.ends_with(") and no joint map was given; give a map naming its hips, knees, shoulders and elbows. Its joints are: a, b, c"), "{e}");
    let s = skeleton(&DAZ);
    let missing = map(["hip", "nope", "lShin", "rShin", "lShldr", "rShldr", "lThigh", "rThigh"]);
    let e = joint_weights(&s, Some(&missing)).unwrap_err().to_string();
    assert!(e.starts_with("the joint map names hip joint `nope`, which the skeleton does not have; its joints are: "), "{e}");
    let twice = map(["hip", "hip", "lShin", "rShin", "lShldr", "rShldr", "lThigh", "rThigh"]);
    let e = joint_weights(&s, Some(&twice)).unwrap_err().to_string();
    assert_eq!(e, "the joint map names joint `hip` twice");
}

/// A joint map reads back from the text it displays as; each malformed text says what is
/// wrong with it after the form (the CLI's `--joint-map` shows this message through clap).
#[test]
fn joint_maps_parse_from_their_text_and_say_what_is_wrong() {
    let m = map(["hip", "abdomen", "lShin", "rShin", "lShldr", "rShldr", "lThigh", "rThigh"]);
    let text = m.to_string();
    assert_eq!(text.parse::<JointMap>().unwrap(), m, "{text}");
    let form = "a joint map is `hips=L,R knees=L,R shoulders=L,R elbows=L,R` (joint names, left \
                then right); ";
    for (bad, why) in [
        ("hips", "`hips` has no `=`"),
        ("hips=a,b knees=a,b shoulders=a,b elbows=a,b feet=a,b", "unknown role `feet`"),
        (
            "hips=a,b,c knees=a,b shoulders=a,b elbows=a,b",
            "`hips=a,b,c` must name two joints, `L,R`",
        ),
        ("hips=a,b hips=a,b shoulders=a,b elbows=a,b", "`hips` is given twice"),
        ("", "`hips` is missing"),
        ("hips=a,b knees=a,b shoulders=a,b", "`elbows` is missing"),
    ] {
        let e = bad.parse::<JointMap>().unwrap_err().to_string();
        assert_eq!(e, format!("{form}{why}"), "{bad:?}");
    }
}

// ---------- peak_bytes ----------
//
// `peak_bytes` against the memory `nearest` really touches: the peak resident set (Linux's
// VmHWM, reset through /proc/self/clear_refs) beyond the resident set before the call, each
// case in a fresh process (this test binary run again on this test alone), since memory the
// allocator keeps after a free would hide the next case's. The workspace forbids `unsafe`,
// so no counting allocator; memory never touched is not counted, memory kept after a free
// is, so the test errs towards failing.

/// `VmRSS` or `VmHWM` of this process, in bytes.
#[cfg(target_os = "linux")]
fn status(field: &str) -> u128 {
    let text = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = text.lines().find(|l| l.starts_with(field)).unwrap();
    let kib: u128 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kib * 1024
}

/// The bytes resident at the peak of `nearest` beyond those resident before it.
#[cfg(target_os = "linux")]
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
#[cfg(target_os = "linux")]
const CASE: &str = "RESEQ_PEAK_BYTES_CASE";

#[cfg(target_os = "linux")]
#[test]
fn nearest_stays_within_peak_bytes() {
    if let Ok(case) = std::env::var(CASE) {
        return measure(&case);
    }
    for case in ["walk 10", "walk 64", "duplicates 10", "duplicates 64"] {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "tests::nearest_stays_within_peak_bytes", "--nocapture"])
            .env(CASE, case)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        eprint!("{err}");
        assert!(out.status.success(), "{case}: {err}");
    }
}

/// Checks one case against the budget, in this process.
#[cfg(target_os = "linux")]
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
    let (mo, t) = l2_case(n, values, GlobalDof::Exclude);
    let got = measured(&mo, &t, k, &pool);
    let budget = peak_bytes(n, 6, Some(k), threads);
    eprintln!("{name}, k {k}: {got} bytes of {budget}");
    assert!(got <= budget, "{name}, k {k}: {got} bytes, budget {budget}");
}
