//! The paper's Table 2, one test per row, and its Table 1, on the CMU stand-ins
//! (paper/README.md says which clips stand in for which motion and why).
//!
//! Each row test computes the row's minimum k at 120 Hz and at 30 Hz and checks
//! (a) that it equals the value recorded in paper/expected.toml for our data, a regression
//!     guard: a stage change that moves a number must update that file deliberately, and
//! (b) the relations the paper's table shows: ST-Isomap needs no more neighbours than Isomap
//!     with the same metric, and Isomap with Lee needs no more than Isomap with L2.
//!
//! Both relations hold on our data at both rates (non-strictly; where the paper's table is
//! strict and ours ties is recorded in paper/README.md). Distance matrices are computed once
//! per (motion, metric, rate) and shared by the rows through a `OnceLock` cache.
#![allow(clippy::unwrap_used)]

use reseq_artifacts::{Connectivity, GlobalDof, Method, Metric, StVariant};
use reseq_tests::shared_mocap;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;

// ---------- the stand-ins (the same as xtask/src/paper/compute.rs) ----------

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Motion {
    HipHop,
    Walk,
    Run,
}

impl Motion {
    fn files(self) -> &'static [&'static str] {
        match self {
            Motion::HipHop => &["05_20.bvh"],
            Motion::Walk => &["16_15.bvh"],
            // Subject 09's runs as one frame set: one run is only two to three strides.
            Motion::Run => &[
                "09_01.bvh",
                "09_02.bvh",
                "09_03.bvh",
                "09_04.bvh",
                "09_05.bvh",
                "09_06.bvh",
                "09_07.bvh",
                "09_08.bvh",
                "09_11.bvh",
            ],
        }
    }

    /// Global degrees of freedom as the paper's Table 2 sets them.
    fn global(self) -> GlobalDof {
        match self {
            Motion::HipHop => GlobalDof::Include,
            Motion::Walk | Motion::Run => GlobalDof::Exclude,
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// `every` = 1 is the clips' 120 Hz, 4 is 30 Hz.
const RATES: [usize; 2] = [1, 4];

/// Minimum k (union connectivity) of Isomap and of ST-Isomap `reweight` on one distance
/// matrix.
#[derive(Clone, Copy, Debug)]
struct Measured {
    isomap: usize,
    st_isomap: usize,
}

impl Measured {
    fn of(&self, method: Method) -> usize {
        match method {
            Method::Isomap => self.isomap,
            Method::StIsomap => self.st_isomap,
        }
    }
}

/// One cache slot per (motion, metric, rate): the distances are computed once and the
/// minimum k of both methods taken from them, whichever row test asks first.
static CACHE: [OnceLock<Measured>; 12] = [const { OnceLock::new() }; 12];

fn measure(dir: &Path, motion: Motion, metric: Metric, every: usize) -> Measured {
    let slot = motion.index() * 4
        + usize::from(metric == Metric::Lee) * 2
        + RATES.iter().position(|&r| r == every).unwrap();
    *CACHE[slot].get_or_init(|| {
        let opts = reseq_mocap::ReadOptions { every, ..Default::default() };
        let mut clips: Vec<_> = motion
            .files()
            .iter()
            .map(|f| reseq_mocap::read_bvh_file(&dir.join("cmu/bvh").join(f), &opts).unwrap())
            .collect();
        let m = if clips.len() == 1 {
            clips.pop().unwrap()
        } else {
            reseq_mocap::concat(clips).unwrap()
        };
        let ts = reseq_tangent::TangentSettings { global: motion.global() };
        let t = reseq_tangent::linearise(&m, &ts).unwrap();
        let d =
            reseq_metric::distances(&m, &t, &reseq_metric::MetricSettings::new(metric)).unwrap();
        let min_k = |method, variant| {
            let s = reseq_graph::GraphSettings { method, variant, ..Default::default() };
            reseq_graph::min_k(&d, &s, Connectivity::Union).unwrap()
        };
        Measured {
            isomap: min_k(Method::Isomap, StVariant::Jenkins),
            st_isomap: min_k(Method::StIsomap, StVariant::Reweight),
        }
    })
}

// ---------- paper/expected.toml ----------

#[derive(Deserialize, Debug)]
struct Expected {
    rows: BTreeMap<String, ExpectedRow>,
}

#[derive(Deserialize, Debug, Clone, Copy)]
struct ExpectedRow {
    paper: usize,
    ours_120hz: usize,
    ours_30hz: usize,
}

fn expected(row: &str) -> ExpectedRow {
    static FILE: OnceLock<Expected> = OnceLock::new();
    let file = FILE.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../paper/expected.toml");
        let text = std::fs::read_to_string(path).unwrap();
        toml::from_str(&text).unwrap()
    });
    *file.rows.get(row).unwrap_or_else(|| panic!("paper/expected.toml has no row `{row}`"))
}

fn row_name(motion: Motion, method: Method, metric: Metric) -> String {
    let m = match motion {
        Motion::HipHop => "hiphop_included",
        Motion::Walk => "walk_excluded",
        Motion::Run => "run_excluded",
    };
    let method = match method {
        Method::Isomap => "isomap",
        Method::StIsomap => "st_isomap",
    };
    let metric = match metric {
        Metric::L2 => "l2",
        Metric::Lee => "lee",
    };
    format!("{m}_{method}_{metric}")
}

/// (a) the row's value at both rates equals expected.toml; (b) the paper's relations that
/// involve this row hold on our data at both rates.
fn check_row(motion: Motion, method: Method, metric: Metric) {
    let Some(dir) = shared_mocap() else { return };
    let name = row_name(motion, method, metric);
    let want = expected(&name);
    assert!(want.paper >= 1, "{name}: the paper's value must be a k");
    for (every, recorded) in [(1, want.ours_120hz), (4, want.ours_30hz)] {
        let hz = 120 / every;
        let k = |me, mt| measure(&dir, motion, mt, every).of(me);
        let ours = k(method, metric);
        assert_eq!(
            ours, recorded,
            "{name} at {hz} Hz: minimum k is {ours}, paper/expected.toml records {recorded} \
             (rerun `cargo xtask paper` and update the file if the change is deliberate)"
        );
        // The paper's relations that this row takes part in.
        match method {
            Method::StIsomap => {
                let iso = k(Method::Isomap, metric);
                assert!(ours <= iso, "{name} at {hz} Hz: ST-Isomap needs {ours} > Isomap {iso}");
            }
            Method::Isomap => {
                let st = k(Method::StIsomap, metric);
                assert!(st <= ours, "{name} at {hz} Hz: ST-Isomap needs {st} > Isomap {ours}");
                let (l2, lee) = (k(Method::Isomap, Metric::L2), k(Method::Isomap, Metric::Lee));
                assert!(lee <= l2, "{name} at {hz} Hz: Isomap with Lee needs {lee} > L2 {l2}");
            }
        }
    }
}

#[test]
fn hiphop_included_isomap_l2() {
    check_row(Motion::HipHop, Method::Isomap, Metric::L2);
}

#[test]
fn hiphop_included_st_isomap_l2() {
    check_row(Motion::HipHop, Method::StIsomap, Metric::L2);
}

#[test]
fn hiphop_included_isomap_lee() {
    check_row(Motion::HipHop, Method::Isomap, Metric::Lee);
}

#[test]
fn hiphop_included_st_isomap_lee() {
    check_row(Motion::HipHop, Method::StIsomap, Metric::Lee);
}

#[test]
fn walk_excluded_isomap_l2() {
    check_row(Motion::Walk, Method::Isomap, Metric::L2);
}

#[test]
fn walk_excluded_st_isomap_l2() {
    check_row(Motion::Walk, Method::StIsomap, Metric::L2);
}

#[test]
fn walk_excluded_isomap_lee() {
    check_row(Motion::Walk, Method::Isomap, Metric::Lee);
}

#[test]
fn walk_excluded_st_isomap_lee() {
    check_row(Motion::Walk, Method::StIsomap, Metric::Lee);
}

#[test]
fn run_excluded_isomap_l2() {
    check_row(Motion::Run, Method::Isomap, Metric::L2);
}

#[test]
fn run_excluded_st_isomap_l2() {
    check_row(Motion::Run, Method::StIsomap, Metric::L2);
}

#[test]
fn run_excluded_isomap_lee() {
    check_row(Motion::Run, Method::Isomap, Metric::Lee);
}

#[test]
fn run_excluded_st_isomap_lee() {
    check_row(Motion::Run, Method::StIsomap, Metric::Lee);
}

/// The paper's Table 1 through every naming profile: the four weighted joint pairs get
/// 1.0 / 0.0901 / 0.7884 / 0.0247 and every other joint (root included) gets 0.
#[test]
fn table1_weights_through_each_naming_profile() {
    let Some(dir) = shared_mocap() else { return };
    // (file, profile, [hips, knees, shoulders, elbows] as left, right): METHOD section 3.
    let cases: [(&str, &str, [[&str; 2]; 4]); 4] = [
        (
            "16_15.bvh",
            "Daz",
            [
                ["lThigh", "rThigh"],
                ["lShin", "rShin"],
                ["lShldr", "rShldr"],
                ["lForeArm", "rForeArm"],
            ],
        ),
        (
            "05_20_mb.bvh",
            "MotionBuilder/Mixamo",
            [
                ["LeftUpLeg", "RightUpLeg"],
                ["LeftLeg", "RightLeg"],
                ["LeftArm", "RightArm"],
                ["LeftForeArm", "RightForeArm"],
            ],
        ),
        (
            "131_01_max.bvh",
            "3dsMax",
            [
                ["LeftHip", "RightHip"],
                ["LeftKnee", "RightKnee"],
                ["LeftShoulder", "RightShoulder"],
                ["LeftElbow", "RightElbow"],
            ],
        ),
        (
            "16_15_imusim.bvh",
            "CMU ASF",
            [
                ["lfemur", "rfemur"],
                ["ltibia", "rtibia"],
                ["lhumerus", "rhumerus"],
                ["lradius", "rradius"],
            ],
        ),
    ];
    let table1 = [1.0, 0.0901, 0.7884, 0.0247];
    for (file, profile, roles) in cases {
        let m = reseq_mocap::read_bvh_file(
            &dir.join("cmu/bvh").join(file),
            &reseq_mocap::ReadOptions::default(),
        )
        .unwrap();
        let w = reseq_metric::joint_weights(&m.skeleton, None).unwrap();
        assert_eq!(w.profile, profile, "{file}");
        assert_eq!(w.weights.len(), m.skeleton.joints.len(), "{file}");
        let mut weighted = 0;
        for (j, joint) in m.skeleton.joints.iter().enumerate() {
            let role = roles.iter().position(|pair| pair.contains(&joint.name.as_str()));
            let want = role.map_or(0.0, |r| table1[r]);
            assert_eq!(w.weights[j], want, "{file}: joint {j} `{}`", joint.name);
            weighted += usize::from(role.is_some());
        }
        assert_eq!(weighted, 8, "{file}: all eight Table 1 joints exist in the skeleton");
    }
}
