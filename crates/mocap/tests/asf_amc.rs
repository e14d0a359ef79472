//! CMU's ASF/AMC reader: known answers on a small skeleton, the real CMU pairs, the
//! cross-check against IMUSim's BVH of the same take, and malformed files.

#![allow(clippy::unwrap_used)]

use reseq_artifacts::kinematics::motion_pose;
use reseq_artifacts::quat;
use reseq_artifacts::Motion;
use reseq_mocap::{
    parse_asf_amc, parse_bvh, read_asf_amc_files, read_bvh_file, write_bvh, LeadIn, Limits,
    MocapError, ReadOptions,
};
use std::path::PathBuf;

fn shared() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/mocap"));
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("RESEQ_REQUIRE_SHARED").is_some() {
        panic!("{} not found and RESEQ_REQUIRE_SHARED is set", dir.display());
    }
    eprintln!("SKIP: ../shared/mocap not found (set RESEQ_REQUIRE_SHARED=1 to make this an error)");
    None
}

fn keep() -> ReadOptions {
    ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

// ----- a small skeleton with known answers ------------------------------------------------

/// A valid ASF, one line per entry (line k of the file is `base_asf()[k - 1]`).
fn base_asf() -> Vec<String> {
    [
        "# test skeleton",
        ":version 1.10",
        ":name test",
        ":units",
        "  mass 1.0",
        "  length 0.45",
        "  angle deg",
        ":documentation",
        "  a three-bone test skeleton",
        ":root",
        "  order TX TY TZ RX RY RZ",
        "  axis XYZ",
        "  position 0 0 0",
        "  orientation 0 0 0",
        ":bonedata",
        "  begin",
        "    id 1",
        "    name hip",
        "    direction 0 -1 0",
        "    length 2",
        "    axis 0 0 20 XYZ",
        "    dof rx ry rz",
        "    limits (-160.0 20.0)",
        "           (-70.0 70.0)",
        "           (-60.0 70.0)",
        "  end",
        "  begin",
        "    id 2",
        "    name knee",
        "    direction 0 -1 0",
        "    length 3",
        "    axis 0 0 20 XYZ",
        "    dof rx",
        "    limits (-10.0 170.0)",
        "  end",
        "  begin",
        "    id 3",
        "    name spine",
        "    direction 0 1 0",
        "    length 4",
        "    axis 0 0 0 XYZ",
        "  end",
        ":hierarchy",
        "  begin",
        "    root hip spine",
        "    hip knee",
        "  end",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect()
}

/// A valid AMC of three frames for `base_asf()` (frame k's number on line 4 * k).
fn base_amc() -> Vec<String> {
    [
        "#!OML:ASF test.asf",
        ":FULLY-SPECIFIED",
        ":DEGREES",
        "1",
        "root 1 2 3 0 0 0",
        "hip 10 20 30",
        "knee 40",
        "2",
        "root 1.5 2 3 1 2 3",
        "hip 11 21 31",
        "knee 41",
        "3",
        "root 2 2 3 2 4 6",
        "hip 12 22 32",
        "knee 42",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect()
}

fn join(lines: &[String]) -> Vec<u8> {
    let mut s = lines.join("\n");
    s.push('\n');
    s.into_bytes()
}

fn with_line(lines: Vec<String>, line: usize, text: &str) -> Vec<u8> {
    let mut l = lines;
    l[line - 1] = text.to_owned();
    join(&l)
}

fn cut_from(lines: Vec<String>, from: usize) -> Vec<u8> {
    let mut l = lines;
    l.truncate(from - 1);
    join(&l)
}

fn parse_text(asf: &str, amc: &str, opts: &ReadOptions) -> Result<Motion, MocapError> {
    parse_asf_amc(asf.as_bytes(), "t.asf", amc.as_bytes(), "t.amc", opts)
}

/// Inches per ASF unit with `length 0.45`, times centimetres per inch.
const CM: f64 = 2.54 / 0.45;

#[test]
fn small_skeleton_layout() {
    let m =
        parse_asf_amc(&join(&base_asf()), "t.asf", &join(&base_amc()), "t.amc", &keep()).unwrap();
    let names: Vec<&str> = m.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["root", "hip", "knee", "spine"]);
    let parents: Vec<Option<usize>> = m.skeleton.joints.iter().map(|j| j.parent).collect();
    assert_eq!(parents, [None, Some(0), Some(1), Some(0)]);
    // A bone starts at its parent's end: knee's offset is hip's direction * length.
    assert_eq!(m.skeleton.joints[1].offset, [0.0; 3]);
    assert_eq!(m.skeleton.joints[2].offset, [0.0, -2.0 * CM, 0.0]);
    assert_eq!(m.skeleton.joints[3].offset, [0.0; 3]);
    assert_eq!(m.skeleton.joints[2].end_site, Some([0.0, -3.0 * CM, 0.0]));
    assert_eq!(m.skeleton.joints[3].end_site, Some([0.0, 4.0 * CM, 0.0]));
    assert_eq!(m.skeleton.joints[1].end_site, None);
    // Height: spine end at +4, knee end at -5 ASF units.
    assert!((m.height - 9.0 * CM).abs() < 1e-12);
    assert_eq!(m.frames, 3);
    assert_eq!(m.lead_in_dropped, vec![0]);
    assert_eq!(m.sources, vec!["t.amc".to_owned()]);
    assert!((m.frame_time - 1.0 / 120.0).abs() < 1e-18);
    assert_eq!(m.root_positions[1], [1.5 * CM, 2.0 * CM, 3.0 * CM]);
    // The root's RX RY RZ become Zrotation Yrotation Xrotation, values reversed.
    let row = m.channel_row(2);
    for (got, want) in row[3..6].iter().zip([6.0, 4.0, 2.0]) {
        assert!((got - want).abs() < 1e-9, "{row:?}");
    }
    // Spine has no dofs: three zero channels.
    assert_eq!(&row[12..15], &[0.0, 0.0, 0.0]);
}

/// Known answer for `L = C M C^-1`: a bone whose axis frame is turned 90 degrees about Z
/// (its local x is world y) and that rotates 90 degrees about its local x: in the world
/// that is a quarter turn about +Y, which takes the child's +X offset to -Z.
#[test]
fn axis_frame_conjugation_known_answer() {
    let asf = |angle: &str| {
        format!(
            ":version 1.10\n:name t\n:units\n  length 1\n  angle {angle}\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    name a\n    direction 1 0 0\n    length 1\n    axis 0 0 {}  XYZ\n    dof rx\n  end\n  begin\n    name b\n    direction 1 0 0\n    length 1\n    axis 0 0 0 XYZ\n  end\n  begin\n    name up\n    direction 0 1 0\n    length 1\n    axis 0 0 0 XYZ\n  end\n:hierarchy\n  begin\n    root a up\n    a b\n  end\n",
            if angle == "deg" { "90".to_owned() } else { std::f64::consts::FRAC_PI_2.to_string() }
        )
    };
    let close = |a: [f64; 3], b: [f64; 3]| dist(a, b) < 1e-12;
    for (unit, amc) in [
        ("deg", ":DEGREES\n1\nroot 0 0 0 0 0 0\na 90\n".to_owned()),
        ("rad", format!(":RADIANS\n1\nroot 0 0 0 0 0 0\na {}\n", std::f64::consts::FRAC_PI_2)),
        // No unit line in the AMC: the ASF's angle unit holds.
        ("rad", format!("1\nroot 0 0 0 0 0 0\na {}\n", std::f64::consts::FRAC_PI_2)),
    ] {
        let m = parse_text(&asf(unit), &amc, &keep()).unwrap();
        let p = motion_pose(&m, 0);
        let cm = 2.54;
        assert!(close(p.joints[1], [0.0; 3]));
        assert!(close(p.joints[2], [0.0, 0.0, -cm]), "{unit}: {:?}", p.joints[2]);
        assert!(close(p.end_sites[2].unwrap(), [0.0, 0.0, -2.0 * cm]), "{:?}", p.end_sites[2]);
        let y90 = quat::from_axis_angle([0.0, 1.0, 0.0], std::f64::consts::FRAC_PI_2);
        assert!(quat::dot(m.rotation(0, 1), y90).abs() > 1.0 - 1e-12);
    }
    // Without the conjugation (L = M = Rx(90)) the child would stay at (2.54, 0, 0).
}

/// The dof list is the order of the values and of the rotations: `dof rz rx` with values
/// `90 90` is Rx(90) * Rz(90) (rz first, about fixed axes).
#[test]
fn dof_order_is_application_order() {
    let asf = ":version 1.10\n:name t\n:units\n  length 1\n:root\n  order RZ RX TX TY TZ RY\n  axis XYZ\n:bonedata\n  begin\n    name a\n    direction 0 1 0\n    length 1\n    axis 0 0 0 XYZ\n    dof rz rx\n  end\n:hierarchy\n  begin\n    root a\n  end\n";
    let m = parse_text(asf, "1\nroot 0 0 5 6 7 0\na 90 90\n", &keep()).unwrap();
    // Root translation comes from wherever TX TY TZ sit in `order`.
    assert_eq!(m.root_positions[0], [5.0 * 2.54, 6.0 * 2.54, 7.0 * 2.54]);
    // y -> (Rz 90) -x -> (Rx 90) -x.
    let p = motion_pose(&m, 0);
    let tip = p.end_sites[1].unwrap();
    let want = [5.0 * 2.54 - 2.54, 6.0 * 2.54, 7.0 * 2.54];
    assert!(dist(tip, want) < 1e-9, "{tip:?}");
}

#[test]
fn options_apply_as_for_bvh() {
    let (asf, amc) = (join(&base_asf()), join(&base_amc()));
    let opts = ReadOptions { lead_in: LeadIn::Drop(1), every: 2, ..ReadOptions::default() };
    let m = parse_asf_amc(&asf, "t.asf", &amc, "t.amc", &opts).unwrap();
    assert_eq!(m.source_frames, vec![1]);
    assert!((m.frame_time - 2.0 / 120.0).abs() < 1e-18);
    let opts = ReadOptions { frame_time: Some(1.0 / 60.0), ..keep() };
    let m = parse_asf_amc(&asf, "t.asf", &amc, "t.amc", &opts).unwrap();
    assert_eq!(m.frame_time, 1.0 / 60.0);
    let opts = ReadOptions { lead_in: LeadIn::Drop(3), ..ReadOptions::default() };
    assert!(matches!(
        parse_asf_amc(&asf, "t.asf", &amc, "t.amc", &opts),
        Err(MocapError::LeadInTooLong { .. })
    ));
    let opts = ReadOptions { every: 0, ..ReadOptions::default() };
    assert!(matches!(
        parse_asf_amc(&asf, "t.asf", &amc, "t.amc", &opts),
        Err(MocapError::Setting(_))
    ));
    let tight = |limits| ReadOptions { limits, ..ReadOptions::default() };
    let err = parse_asf_amc(
        &asf,
        "t.asf",
        &amc,
        "t.amc",
        &tight(Limits { max_joints: 2, ..Limits::default() }),
    )
    .unwrap_err();
    assert!(matches!(err, MocapError::TooManyJoints { line: 27, .. }), "{err:?}");
    let err = parse_asf_amc(
        &asf,
        "t.asf",
        &amc,
        "t.amc",
        &tight(Limits { max_depth: 2, ..Limits::default() }),
    )
    .unwrap_err();
    assert!(matches!(err, MocapError::TooDeep { line: 46, .. }), "{err:?}");
    let err = parse_asf_amc(
        &asf,
        "t.asf",
        &amc,
        "t.amc",
        &tight(Limits { max_file_bytes: 100, ..Limits::default() }),
    )
    .unwrap_err();
    assert!(matches!(err, MocapError::FileTooLarge { .. }), "{err:?}");
    // CRLF line endings (as in CMU's 16.asf) read the same.
    let crlf = |b: &[u8]| String::from_utf8(b.to_vec()).unwrap().replace('\n', "\r\n");
    let a = parse_text(&crlf(&asf), &crlf(&amc), &keep()).unwrap();
    let b = parse_asf_amc(&asf, "t.asf", &amc, "t.amc", &keep()).unwrap();
    assert_eq!(a, b);
}

/// A root that never rotates and bones that do: the BVH writer takes the motion and the BVH
/// reader gives back the same channels and (to rounding) the same rotations.
#[test]
fn written_bvh_reads_back() {
    let m =
        parse_asf_amc(&join(&base_asf()), "t.asf", &join(&base_amc()), "t.amc", &keep()).unwrap();
    let text = write_bvh(&m, &[0, 1, 2]).unwrap();
    let back = parse_bvh(text.as_bytes(), "t.bvh", &keep()).unwrap();
    assert_eq!(back.channels, m.channels);
    assert_eq!(back.skeleton, m.skeleton);
    for (a, b) in back.rotations.iter().zip(&m.rotations) {
        assert!(quat::dot(*a, *b) > 1.0 - 1e-12);
    }
}

// ----- the CMU pairs ----------------------------------------------------------------------

/// (ASF, AMC, frames in the README table).
const PAIRS: [(&str, &str, usize); 6] = [
    ("05.asf", "05_01.amc", 598),
    ("05.asf", "05_14.amc", 642),
    ("05.asf", "05_15.amc", 540),
    ("05.asf", "05_20.amc", 1095),
    ("16.asf", "16_15.amc", 471),
    ("60.asf", "60_01.amc", 2242),
];

#[test]
fn every_cmu_pair_reads_and_writes_back() {
    let Some(dir) = shared() else { return };
    let dir = dir.join("cmu/asf-amc");
    for (asf, amc, frames) in PAIRS {
        let m = read_asf_amc_files(&dir.join(asf), &dir.join(amc), &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{amc}: {e}"));
        // No reference pose in an AMC: the automatic lead-in rule drops nothing.
        assert_eq!(m.lead_in_dropped, vec![0], "{amc}");
        assert_eq!(m.frames, frames, "{amc}");
        // 30 bones plus the root (README), CMU names.
        assert_eq!(m.joint_count(), 31, "{amc}");
        for name in ["root", "lhipjoint", "lfemur", "ltibia", "lowerback", "head", "rthumb"] {
            assert!(m.skeleton.joint_index(name).is_some(), "{amc}: no {name}");
        }
        // A human of CMU proportions, in centimetres: 150-200 cm from head to toe.
        assert!(m.height > 150.0 && m.height < 200.0, "{amc}: height {}", m.height);
        let all: Vec<usize> = (0..m.frames).collect();
        let text = write_bvh(&m, &all).unwrap();
        let back = parse_bvh(text.as_bytes(), "w.bvh", &keep()).unwrap();
        assert_eq!(back.frames, frames, "{amc}");
        assert_eq!(back.channels, m.channels, "{amc}: channel values changed");
        let worst = back
            .rotations
            .iter()
            .zip(&m.rotations)
            .map(|(a, b)| 1.0 - quat::dot(*a, *b))
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{amc}: rotations moved by {worst}");
    }
}

/// Cross-check against `cmu/bvh/16_15_imusim.bvh`, the BVH of the same take that ships with
/// IMUSim next to `16.asf` and `16_15.amc` (471 frames each). IMUSim's own `tests/io/README`
/// says that BVH was converted from the ASF/AMC by MotionBuilder 7.5, and MotionBuilder kept
/// only every 4th frame as a key and filled the frames between with its own curves; IMUSim's
/// test (`asf_amc_test.py`) accordingly allows 5 degrees RMS between the two.
///
/// Compared: world positions (`kinematics::motion_pose`, centimetres, absolute) of all 29
/// joints of the BVH (every ASF bone but the dof-less `lhipjoint` and `rhipjoint`, which the
/// BVH folds into its femurs' offsets), matched by name, and the End Sites of the 7 leaves
/// (head, lfingers, lthumb, rfingers, rthumb, ltoes, rtoes); frame k of the AMC against data
/// line k of the BVH. One convention fix: the BVH's root channels are absolute positions and
/// its root OFFSET repeats frame 0's position, while our kinematics adds OFFSET and channels,
/// so the BVH root OFFSET is subtracted from its positions.
///
/// - Key frames (0, 4, 8, ..., 468 and the last, 470; 119 frames): every point within
///   0.01 cm (measured: under 0.001 cm). The BVH prints 6 significant digits: root positions
///   such as `-151.953` are off by up to 5e-4 cm, offsets such as `11.9887` by 5e-5 cm per
///   bone, angles by about 5e-6 degrees (1e-5 cm over a metre of chain), so the file cannot
///   agree better than about 1e-3 cm; ten times that is the bound. Any wrong convention (no
///   `C M C^-1`, reversed dof order, the wrong unit, dropped hip joints) moves points by
///   centimetres.
/// - The 352 frames between keys are MotionBuilder's interpolation, not the AMC samples:
///   they are checked to differ (by over 0.05 cm somewhere in most of them), and from frame
///   8 on to stay within 2.5 cm (measured 2.0 cm): a regression bound, not a known answer. In
///   frames 1-3 the difference reaches 42 cm: the AMC's left arm is all zeros in its first
///   two frames and jumps by about 80 degrees into place at its third, which MotionBuilder's
///   curve from key 0 to key 4 smooths over.
/// - The README's "jump between frames 6 and 7, 70 times the median": measured in the BVH's
///   rotation channels it is there (rfoot's Z and Y angles wrap from -177 to +178 degrees, a
///   355-degree step of the same rotation), but it is not a pose jump: the BVH's largest
///   world-position step 6 -> 7 is 4.3 cm against a median step of 2.2 cm (the left arm,
///   still on MotionBuilder's curve out of the dropout; ours is 1.7 cm there). The real
///   glitches of the take are in the AMC itself: the left arm (`lhumerus`, `lradius`, ...)
///   is all zeros in its frames 0-1 (0-based) and moves 89 cm in one frame into frame 2, and
///   `lhand`/`lthumb` are zeros up to frame 6 and then jump by 55 degrees (so our channels
///   do step at 6 -> 7, at `lthumb`, a short bone: the pose hardly moves).
#[test]
fn cross_check_against_imusim_bvh() {
    let Some(dir) = shared() else { return };
    let amc = read_asf_amc_files(
        &dir.join("cmu/asf-amc/16.asf"),
        &dir.join("cmu/asf-amc/16_15.amc"),
        &ReadOptions::default(),
    )
    .unwrap();
    let bvh =
        read_bvh_file(&dir.join("cmu/bvh/16_15_imusim.bvh"), &ReadOptions::default()).unwrap();
    assert_eq!((amc.frames, bvh.frames), (471, 471));
    assert_eq!(bvh.joint_count(), 29);
    let root_offset = bvh.skeleton.joints[0].offset;
    let pairs: Vec<(usize, usize)> = bvh
        .skeleton
        .joints
        .iter()
        .enumerate()
        .map(|(k, j)| (k, amc.skeleton.joint_index(&j.name).unwrap()))
        .collect();
    // Per frame, the largest distance over the compared points, and their number.
    let frame_error = |f: usize| -> (f64, usize) {
        let (a, b) = (motion_pose(&amc, f), motion_pose(&bvh, f));
        let mut worst = 0.0f64;
        let mut n = 0;
        for &(k, j) in &pairs {
            let mut points = vec![(a.joints[j], b.joints[k])];
            if let (Some(x), Some(y)) = (a.end_sites[j], b.end_sites[k]) {
                points.push((x, y));
            }
            for (x, y) in points {
                let y = [y[0] - root_offset[0], y[1] - root_offset[1], y[2] - root_offset[2]];
                worst = worst.max(dist(x, y));
                n += 1;
            }
        }
        (worst, n)
    };
    let errors: Vec<(f64, usize)> = (0..471).map(frame_error).collect();
    assert!(errors.iter().all(|&(_, n)| n == 29 + 7));
    let is_key = |f: usize| f.is_multiple_of(4) || f == 470;
    let keys: Vec<usize> = (0..471).filter(|&f| is_key(f)).collect();
    assert_eq!(keys.len(), 119);
    let (key_worst, key_at) =
        keys.iter().map(|&f| (errors[f].0, f)).fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
    eprintln!("key frames: max position difference {key_worst:.6} cm (frame {key_at})");
    assert!(key_worst < 0.01, "key frame {key_at}: {key_worst} cm");
    let between: Vec<usize> = (0..471).filter(|&f| !is_key(f)).collect();
    let differing = between.iter().filter(|&&f| errors[f].0 > 0.05).count();
    let late_worst = between.iter().filter(|&&f| f >= 8).map(|&f| errors[f].0).fold(0.0, f64::max);
    let early_worst = (1..4).map(|f| errors[f].0).fold(0.0, f64::max);
    eprintln!(
        "between keys: {differing} of {} frames differ by over 0.05 cm; max {late_worst:.3} cm \
         from frame 8 on, {early_worst:.1} cm in frames 1-3",
        between.len()
    );
    assert!(differing * 2 > between.len(), "only {differing} in-between frames differ");
    assert!(late_worst < 2.5, "{late_worst} cm between keys");
    assert!(early_worst > 20.0, "the AMC's left-arm dropout in frames 1-2 is gone?");

    // The README's frame 6 -> 7 jump.
    let rotation_jumps = |m: &Motion| -> (f64, f64) {
        let rot: Vec<usize> = {
            let mut at = 0;
            let mut v = Vec::new();
            for (j, joint) in m.skeleton.joints.iter().enumerate() {
                for c in &joint.channels {
                    if j != 0 || c.is_rotation() {
                        v.push(at);
                    }
                    at += 1;
                }
            }
            v
        };
        let jumps: Vec<f64> = (0..m.frames - 1)
            .map(|i| {
                let (a, b) = (m.channel_row(i), m.channel_row(i + 1));
                rot.iter().map(|&k| (b[k] - a[k]).powi(2)).sum::<f64>().sqrt()
            })
            .collect();
        let mut sorted = jumps.clone();
        sorted.sort_by(f64::total_cmp);
        (jumps[6], sorted[sorted.len() / 2])
    };
    let (j6, med) = rotation_jumps(&bvh);
    eprintln!("BVH rotation channels: j(6) = {j6:.1} = {:.0} x median", j6 / med);
    assert!(j6 > 50.0 * med);
    let position_steps = |m: &Motion| -> Vec<f64> {
        (0..m.frames - 1)
            .map(|f| {
                let (p, q) = (motion_pose(m, f), motion_pose(m, f + 1));
                p.joints.iter().zip(&q.joints).map(|(x, y)| dist(*x, *y)).fold(0.0, f64::max)
            })
            .collect()
    };
    let steps = position_steps(&bvh);
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median_step = sorted[sorted.len() / 2];
    eprintln!("BVH world step 6 -> 7: {:.3} cm, median {median_step:.3} cm", steps[6]);
    // A pose jump of the README's size would be tens of median steps.
    assert!(steps[6] < 3.0 * median_step, "a real jump in the BVH between frames 6 and 7");
    let ours = position_steps(&amc);
    assert!(ours[6] < 1.5 * median_step, "our step 6 -> 7: {} cm", ours[6]);
    // The AMC's own glitch: the left arm drops in between its frames 1 and 2 (0-based).
    eprintln!("AMC world step 1 -> 2: {:.1} cm", ours[1]);
    assert!(ours[1] > 20.0 * median_step);
    // Which channel makes the 6 -> 7 channel jump: the BVH's rfoot wrapping round 180
    // degrees; ours, the AMC's left hand and thumb coming in from zeros (another dropout).
    let top_channel = |m: &Motion, f: usize| -> (String, f64) {
        let offsets = m.skeleton.channel_offsets();
        let (a, b) = (m.channel_row(f), m.channel_row(f + 1));
        let (k, d) = a
            .iter()
            .zip(b)
            .map(|(x, y)| (y - x).abs())
            .enumerate()
            .fold((0, 0.0), |best, (k, d)| if d > best.1 { (k, d) } else { best });
        let j = offsets.iter().rposition(|&o| o <= k).unwrap();
        (m.skeleton.joints[j].name.clone(), d)
    };
    let (joint, d) = top_channel(&bvh, 6);
    assert!(joint == "rfoot" && d > 350.0, "BVH 6 -> 7: {joint} {d}");
    let (joint, d) = top_channel(&amc, 6);
    eprintln!("our largest channel step 6 -> 7: {joint} {d:.1} degrees");
    assert!(joint == "lthumb" && d > 50.0, "ours 6 -> 7: {joint} {d}");
}
// ----- malformed files --------------------------------------------------------------------

fn bad_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/bad"))
}

type Check = fn(&MocapError) -> bool;

/// (file name, contents, the 1-based line the error must name or 0 for none, the variant).
/// `asf_*.asf` files are read with `base_amc()`, `amc_*.amc` files with `base_asf()`.
fn cases() -> Vec<(&'static str, Vec<u8>, usize, Check)> {
    let mut garbage = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A, 0x00];
    let mut x: u32 = 54321;
    for _ in 0..200 {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
        garbage.push((x >> 16) as u8);
    }
    let mut cycle = base_asf();
    cycle[44] = "    root spine".into();
    cycle.insert(46, "    knee hip".into());
    let mut unterminated = base_asf();
    unterminated.remove(34); // knee's `end`
    let mut missing_bone = base_amc();
    missing_bone.remove(10); // frame 2's knee
    vec![
        ("asf_missing_hierarchy.asf", cut_from(base_asf(), 43), 0, |e| {
            matches!(e, MocapError::AcclaimMissingSection { section: ":hierarchy", .. })
        }),
        (
            "asf_bone_without_parent.asf",
            with_line(base_asf(), 45, "    root hip"),
            38,
            |e| matches!(e, MocapError::BoneWithoutParent { name, .. } if name == "spine"),
        ),
        (
            "asf_hierarchy_cycle.asf",
            join(&cycle),
            47,
            |e| matches!(e, MocapError::HierarchyCycle { name, .. } if name == "hip"),
        ),
        (
            "asf_unknown_bone_in_hierarchy.asf",
            with_line(base_asf(), 46, "    hip kne"),
            46,
            |e| matches!(e, MocapError::UnknownBone { name, .. } if name == "kne"),
        ),
        (
            "asf_second_parent.asf",
            with_line(base_asf(), 46, "    hip knee spine"),
            46,
            |e| matches!(e, MocapError::SecondParent { name, first_line: 45, .. } if name == "spine"),
        ),
        ("asf_non_numeric_length.asf", with_line(base_asf(), 20, "    length two"), 20, |e| {
            matches!(e, MocapError::InvalidNumber { index: 2, .. })
        }),
        ("asf_nan_direction.asf", with_line(base_asf(), 19, "    direction 0 nan 0"), 19, |e| {
            matches!(e, MocapError::NonFinite { index: 3, .. })
        }),
        ("asf_short_direction.asf", with_line(base_asf(), 19, "    direction 0 -1"), 19, |e| {
            matches!(e, MocapError::AcclaimValueCount { expected: 3, found: 2, .. })
        }),
        ("asf_duplicate_bone.asf", with_line(base_asf(), 29, "    name hip"), 29, |e| {
            matches!(e, MocapError::DuplicateBone { first_line: 18, .. })
        }),
        (
            "asf_translation_dof.asf",
            with_line(base_asf(), 33, "    dof rx tx"),
            33,
            |e| matches!(e, MocapError::UnsupportedDof { dof, .. } if dof == "tx"),
        ),
        (
            "asf_limits_count.asf",
            with_line(base_asf(), 34, "    limits (-10.0 170.0) (0 1)"),
            34,
            |e| matches!(e, MocapError::AcclaimValueCount { expected: 2, found: 4, .. }),
        ),
        ("asf_bad_axis_order.asf", with_line(base_asf(), 21, "    axis 0 0 20 XYY"), 21, |e| {
            matches!(e, MocapError::AcclaimKeyword { context: "rotation order", .. })
        }),
        ("asf_unterminated_bone.asf", join(&unterminated), 35, |e| {
            matches!(e, MocapError::AcclaimSyntax { .. })
        }),
        ("asf_unknown_section.asf", with_line(base_asf(), 43, ":hierarchie"), 43, |e| {
            matches!(e, MocapError::AcclaimKeyword { context: "ASF section", .. })
        }),
        ("asf_empty.asf", Vec::new(), 0, |e| matches!(e, MocapError::Empty { .. })),
        ("asf_binary_garbage.asf", garbage.clone(), 1, |e| matches!(e, MocapError::NotUtf8 { .. })),
        (
            "amc_unknown_bone.amc",
            with_line(base_amc(), 7, "kne 40"),
            7,
            |e| matches!(e, MocapError::UnknownBone { name, .. } if name == "kne"),
        ),
        ("amc_wrong_value_count.amc", with_line(base_amc(), 6, "hip 10 20"), 6, |e| {
            matches!(e, MocapError::AcclaimValueCount { expected: 3, found: 2, .. })
        }),
        ("amc_non_numeric.amc", with_line(base_amc(), 10, "hip 11 x21 31"), 10, |e| {
            matches!(e, MocapError::InvalidNumber { index: 3, .. })
        }),
        ("amc_nan.amc", with_line(base_amc(), 14, "hip 12 NaN 32"), 14, |e| {
            matches!(e, MocapError::NonFinite { index: 3, .. })
        }),
        (
            "amc_frame_out_of_sequence.amc",
            with_line(base_amc(), 12, "4"),
            12,
            |e| matches!(e, MocapError::FrameOutOfSequence { expected, .. } if expected == "3"),
        ),
        (
            "amc_missing_bone.amc",
            join(&missing_bone),
            8,
            |e| matches!(e, MocapError::MissingBoneInFrame { frame: 2, bone, .. } if bone == "knee"),
        ),
        ("amc_duplicate_bone.amc", with_line(base_amc(), 11, "hip 41 1 2"), 11, |e| {
            matches!(e, MocapError::DuplicateBoneInFrame { first_line: 10, .. })
        }),
        (
            "amc_truncated.amc",
            cut_from(base_amc(), 14),
            12,
            |e| matches!(e, MocapError::MissingBoneInFrame { frame: 3, bone, .. } if bone == "hip"),
        ),
        ("amc_no_frames.amc", cut_from(base_amc(), 4), 0, |e| {
            matches!(e, MocapError::NoAmcFrames { .. })
        }),
        ("amc_unknown_keyword.amc", with_line(base_amc(), 3, ":DEGREE"), 3, |e| {
            matches!(e, MocapError::AcclaimKeyword { context: "AMC keyword", .. })
        }),
        ("amc_empty.amc", Vec::new(), 0, |e| matches!(e, MocapError::Empty { .. })),
        ("amc_binary_garbage.amc", garbage, 1, |e| matches!(e, MocapError::NotUtf8 { .. })),
    ]
}

#[test]
fn fixtures_match_the_cases() {
    let dir = bad_dir();
    let write = std::env::var_os("RESEQ_WRITE_FIXTURES").is_some();
    for (name, bytes, _, _) in cases() {
        let path = dir.join(name);
        if write {
            std::fs::write(&path, &bytes).unwrap();
        }
        let on_disk = std::fs::read(&path).unwrap_or_else(|e| {
            panic!("{}: {e} (RESEQ_WRITE_FIXTURES=1 writes it)", path.display())
        });
        assert!(on_disk == bytes, "{name} differs from what cases() builds");
    }
}

#[test]
fn each_bad_file_gives_its_error_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let (asf, amc) = (tmp.path().join("base.asf"), tmp.path().join("base.amc"));
    std::fs::write(&asf, join(&base_asf())).unwrap();
    std::fs::write(&amc, join(&base_amc())).unwrap();
    read_asf_amc_files(&asf, &amc, &ReadOptions::default()).unwrap();
    for (name, _, line, check) in cases() {
        let path = bad_dir().join(name);
        let result = if name.ends_with(".asf") {
            read_asf_amc_files(&path, &amc, &ReadOptions::default())
        } else {
            read_asf_amc_files(&asf, &path, &ReadOptions::default())
        };
        let err = match result {
            Ok(_) => panic!("{name}: accepted"),
            Err(e) => e,
        };
        assert!(check(&err), "{name}: wrong error {err:?}");
        assert!(!err.is_io(), "{name}: {err}");
        let msg = err.to_string();
        eprintln!("{msg}");
        let prefix = if line == 0 { format!("{name}: ") } else { format!("{name}:{line}: ") };
        assert!(msg.starts_with(&prefix), "{name}: `{msg}` should start with `{prefix}`");
    }
}

#[test]
fn the_example_message() {
    let err = parse_asf_amc(
        &join(&base_asf()),
        "16.asf",
        &with_line(base_amc(), 6, "hip 10 20"),
        "16_15.amc",
        &ReadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(err.to_string(), "16_15.amc:6: bone `hip` (dof rx ry rz) needs 3 numbers, found 2");
}

/// Each malformed ASF/AMC file says what is wrong in words (the test above checks the variant
/// and the file:line prefix; this one reads the text a user sees).
#[test]
fn each_bad_file_says_what_is_wrong() {
    let words: &[(&str, &str)] = &[
        ("asf_missing_hierarchy.asf", "no `:hierarchy` section"),
        ("asf_bone_without_parent.asf", "bone `spine` has no parent in `:hierarchy`"),
        (
            "asf_hierarchy_cycle.asf",
            "bone `hip` is its own ancestor: `:hierarchy` has a cycle that does not reach `root`",
        ),
        ("asf_unknown_bone_in_hierarchy.asf", "unknown bone `kne` (not defined in `:bonedata`)"),
        (
            "asf_second_parent.asf",
            "bone `spine` is already a child of `root` (line 45); a bone has one parent",
        ),
        ("asf_non_numeric_length.asf", "`two` (number 2 on the line) is not a number"),
        ("asf_nan_direction.asf", "`nan` (number 3 on the line) is not finite"),
        ("asf_short_direction.asf", "`direction` needs 3 numbers, found 2"),
        ("asf_duplicate_bone.asf", "bone `hip` is already defined on line 18"),
        (
            "asf_translation_dof.asf",
            "dof `tx` of bone `knee` is not supported (bones other than the root take rotation \
             dofs only)",
        ),
        (
            "asf_limits_count.asf",
            "`limits` of bone `knee` (a pair per dof, 1 dofs on line 33) needs 2 numbers, found 4",
        ),
        ("asf_bad_axis_order.asf", "unknown rotation order `XYY` (expected a permutation of XYZ"),
        ("asf_unterminated_bone.asf", "`begin` inside the bone block opened on line 27 (no `end`)"),
        ("asf_unknown_section.asf", "unknown ASF section `:hierarchie` (expected :version,"),
        ("asf_empty.asf", "file is empty"),
        ("asf_binary_garbage.asf", "not UTF-8 text (binary data or another encoding)"),
        ("amc_unknown_bone.amc", "unknown bone `kne` (not defined in base.asf)"),
        ("amc_wrong_value_count.amc", "bone `hip` (dof rx ry rz) needs 3 numbers, found 2"),
        ("amc_non_numeric.amc", "`x21` (number 3 on the line) is not a number"),
        ("amc_nan.amc", "`NaN` (number 3 on the line) is not finite"),
        ("amc_frame_out_of_sequence.amc", "frame number `4` out of sequence, expected 3"),
        ("amc_missing_bone.amc", "frame 2 has no line for bone `knee`"),
        ("amc_duplicate_bone.amc", "bone `hip` appears twice in frame 2 (first on line 10)"),
        ("amc_truncated.amc", "frame 3 has no line for bone `hip`"),
        (
            "amc_no_frames.amc",
            "no frames (an AMC file lists a frame number, then one line per bone)",
        ),
        (
            "amc_unknown_keyword.amc",
            "unknown AMC keyword `:DEGREE` (expected :FULLY-SPECIFIED, :DEGREES or :RADIANS)",
        ),
        ("amc_empty.amc", "file is empty"),
        ("amc_binary_garbage.amc", "not UTF-8 text (binary data or another encoding)"),
    ];
    let tmp = tempfile::tempdir().unwrap();
    let (asf, amc) = (tmp.path().join("base.asf"), tmp.path().join("base.amc"));
    std::fs::write(&asf, join(&base_asf())).unwrap();
    std::fs::write(&amc, join(&base_amc())).unwrap();
    let all = cases();
    assert_eq!(words.len(), all.len(), "a case without its words");
    for (name, _, _, _) in all {
        let expected = words.iter().find(|(n, _)| *n == name).map(|(_, w)| *w);
        let expected = expected.unwrap_or_else(|| panic!("{name}: no words to expect"));
        let path = bad_dir().join(name);
        let result = if name.ends_with(".asf") {
            read_asf_amc_files(&path, &amc, &ReadOptions::default())
        } else {
            read_asf_amc_files(&asf, &path, &ReadOptions::default())
        };
        let msg = result.unwrap_err().to_string();
        assert!(msg.contains(expected), "{name}: `{msg}` should say `{expected}`");
    }
}
