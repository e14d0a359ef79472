//! The default command on real clips: `reseq run CLIP --start A --end B [--frames N]` with no
//! other flag, on a walk, a run, a dance, a two-clip library and a 3dsMax clip, three start/end
//! pairs each (one with the end before the start) and no length, 2x, 5x and 20x the clip. One
//! test per motion-quality figure (METHOD section 9), each against the source's own figure as
//! report.json gives it. The runs are made once and shared by the tests.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use serde_json::Value;
use std::path::PathBuf;
use std::sync::OnceLock;

struct Case {
    name: String,
    /// The requested length over the clip's, when one was requested.
    factor: Option<usize>,
    wanted: Option<usize>,
    report: Result<Value, String>,
}

const CLIPS: [(&str, &[&str]); 5] = [
    ("walk", &["16_15.bvh"]),
    ("run", &["09_01.bvh"]),
    ("dance", &["05_20.bvh"]),
    ("library", &["07_01.bvh", "07_02.bvh"]),
    ("3dsmax", &["131_01_max.bvh"]),
];
/// Start and end as fractions of the frame count; the second ends before it starts.
const PAIRS: [(f64, f64); 3] = [(0.1, 0.8), (0.5, 0.1), (0.3, 0.6)];
const FACTORS: [Option<usize>; 4] = [None, Some(2), Some(5), Some(20)];

fn frames_after_lead_in(files: &[PathBuf]) -> usize {
    files
        .iter()
        .map(|f| {
            let bytes = std::fs::read(f).unwrap();
            let name = f.display().to_string();
            reseq_mocap::parse_bvh(&bytes, &name, &Default::default()).unwrap().frames
        })
        .sum()
}

fn cases() -> Option<&'static [Case]> {
    static CASES: OnceLock<Option<Vec<Case>>> = OnceLock::new();
    CASES
        .get_or_init(|| {
            let mocap = shared_mocap()?.join("cmu/bvh");
            let dir = tempfile::tempdir().unwrap();
            let mut out = Vec::new();
            for (clip, names) in CLIPS {
                let files: Vec<PathBuf> = names.iter().map(|n| mocap.join(n)).collect();
                let n = frames_after_lead_in(&files);
                for (p, &(a, b)) in PAIRS.iter().enumerate() {
                    let (start, end) = ((a * n as f64) as usize, (b * n as f64) as usize);
                    for factor in FACTORS {
                        let run = dir.path().join(format!("{clip}-{p}-{factor:?}"));
                        let mut args: Vec<String> = vec!["run".into()];
                        args.extend(files.iter().map(|f| f.display().to_string()));
                        args.extend(["--start".into(), start.to_string()]);
                        args.extend(["--end".into(), end.to_string()]);
                        let wanted = factor.map(|k| k * n);
                        if let Some(w) = wanted {
                            args.extend(["--frames".into(), w.to_string()]);
                        }
                        args.extend(["-o".into(), run.display().to_string()]);
                        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
                        let o = reseq(&argv);
                        let report = if o.status.success() {
                            let text = std::fs::read_to_string(run.join("report.json")).unwrap();
                            Ok(serde_json::from_str(&text).unwrap())
                        } else {
                            Err(text(&o))
                        };
                        let name = format!("{clip} {start} -> {end} x{factor:?}");
                        out.push(Case { name, factor, wanted, report });
                    }
                }
            }
            Some(out)
        })
        .as_deref()
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Every case's (output figures, source figures), or None without the shared clips.
fn figures() -> Option<Vec<(&'static Case, &'static Value, &'static Value)>> {
    Some(
        cases()?
            .iter()
            .filter_map(|c| {
                c.report.as_ref().ok().map(|r| (c, &r["quality"], &r["source_quality"]))
            })
            .collect(),
    )
}

/// The cases known to break a rule today, by figure, measured and left open. A case that
/// starts to pass fails the test too, so that this list only shrinks.
const KNOWN: [(&str, &str); 0] = [];
/// Checks that the cases breaking a rule are exactly the known ones for `figure`, listing
/// every case in the failure.
fn check(figure: &str, bad: Vec<String>) {
    check_against(figure, bad, &KNOWN)
}

fn check_against(figure: &str, bad: Vec<String>, known_cases: &[(&str, &str)]) {
    let names: Vec<&str> = bad.iter().map(|b| b.split(':').next().unwrap_or("")).collect();
    let known: Vec<&str> = known_cases.iter().filter(|k| k.0 == figure).map(|k| k.1).collect();
    let unexpected: Vec<&String> =
        bad.iter().zip(&names).filter(|(_, n)| !known.contains(n)).map(|(b, _)| b).collect();
    let fixed: Vec<&&str> = known.iter().filter(|k| !names.contains(k)).collect();
    assert!(unexpected.is_empty(), "{figure}: cases breaking the rule:\n{}", bad.join("\n"));
    assert!(fixed.is_empty(), "{figure}: now passing, remove from KNOWN: {fixed:?}");
}

#[test]
fn every_request_succeeds_and_meets_its_length() {
    let Some(cases) = cases() else { return };
    let mut bad = Vec::new();
    for c in cases {
        match &c.report {
            Err(e) => bad.push(format!("{}: {e}", c.name)),
            Ok(r) => {
                let len = r["path_length"].as_u64().unwrap() as usize;
                if let Some(w) = c.wanted {
                    if len.abs_diff(w) as f64 > 0.02 * w as f64 {
                        bad.push(format!("{}: {len} frames for {w}", c.name));
                    }
                }
            }
        }
    }
    check("length", bad);
}

#[test]
fn no_backward_steps() {
    let Some(all) = figures() else { return };
    let bad = all
        .iter()
        .filter(|(_, q, _)| q["backward_steps"].as_u64() != Some(0))
        .map(|(c, q, _)| format!("{}: {}", c.name, q["backward_steps"]))
        .collect();
    check("backward steps", bad);
}

#[test]
fn no_root_teleports() {
    let Some(all) = figures() else { return };
    let bad = all
        .iter()
        .filter(|(_, q, _)| q["root_teleports"].as_u64() != Some(0))
        .map(|(c, q, _)| format!("{}: {}", c.name, q["root_teleports"]))
        .collect();
    check("root teleports", bad);
}

#[test]
fn copied_segments_last_a_quarter_second_on_average() {
    let Some(all) = figures() else { return };
    let bad = all
        .iter()
        .filter(|(_, q, _)| num(q, "segment_mean_seconds") < 0.25)
        .map(|(c, q, _)| format!("{}: {:.3} s", c.name, num(q, "segment_mean_seconds")))
        .collect();
    check("segments", bad);
}

/// The source's own figure `key` where the output plays it (report.json's
/// `quality.played_source`, see reseq_quality::PlayedSource), the baseline of the per-frame
/// means.
fn played(q: &Value, key: &str) -> f64 {
    num(&q["played_source"], key)
}

#[test]
fn discontinuity_stays_near_the_source() {
    let Some(all) = figures() else { return };
    let mut bad = Vec::new();
    for (c, q, s) in all {
        let (mean, max) = (num(q, "discontinuity_mean"), num(q, "discontinuity_max"));
        let (smean, smax) = (played(q, "discontinuity_mean"), num(s, "discontinuity_max"));
        if mean > 1.3 * smean || max > 1.5 * smax {
            bad.push(format!("{}: mean {mean:.3} [{smean:.3}] max {max:.3} [{smax:.3}]", c.name));
        }
    }
    check("discontinuity", bad);
}

#[test]
fn foot_skate_at_most_1_2_times_the_source() {
    let Some(all) = figures() else { return };
    let mut bad = Vec::new();
    for (c, q, _) in all {
        let (out, src) = (num(q, "foot_skate"), played(q, "foot_skate"));
        if out > 1.2 * src {
            bad.push(format!("{}: {out:.4} [{src:.4}] H/s", c.name));
        }
    }
    check("foot skate", bad);
}

#[test]
fn root_moves_backward_no_more_than_in_the_source() {
    let Some(all) = figures() else { return };
    let mut bad = Vec::new();
    for (c, q, _) in all {
        let (out, src) = (num(q, "backward_root_fraction"), played(q, "backward_root_fraction"));
        if out > src + 0.05 {
            bad.push(format!("{}: {out:.3} [{src:.3}]", c.name));
        }
    }
    check("backward root", bad);
}

/// Against the whole clip's figure instead of the played part's, the requests that play a
/// livelier part of their clip than its average break the per-frame rules: measured, the
/// dance's 545 -> 109 with no length plays its second half (the source's own discontinuity mean
/// there is 5.92 against the clip's 3.63; the output's 6.05), and the 1.2 s run 09_01 doubled
/// plays its strides with the feet low (source skate there 1.130 H/s against the clip's
/// 1.008; the output's 1.257). Exactly these; a new one fails the test.
const KNOWN_WHOLE_CLIP: [(&str, &str); 3] = [
    ("discontinuity", "dance 545 -> 109 xNone"),
    ("foot skate", "dance 545 -> 109 xNone"),
    ("foot skate", "run 43 -> 86 xSome(2)"),
];

#[test]
fn against_the_whole_clip_only_livelier_parts_break_the_per_frame_rules() {
    let Some(all) = figures() else { return };
    for (figure, key, ratio) in
        [("discontinuity", "discontinuity_mean", 1.3), ("foot skate", "foot_skate", 1.2)]
    {
        let bad = all
            .iter()
            .filter(|(_, q, s)| num(q, key) > ratio * num(s, key))
            .map(|(c, q, s)| {
                format!(
                    "{}: {:.3} [{:.3}, played {:.3}]",
                    c.name,
                    num(q, key),
                    num(s, key),
                    played(q, key)
                )
            })
            .collect();
        check_against(figure, bad, &KNOWN_WHOLE_CLIP);
    }
}

/// A lengthened output keeps the clip's own drift (+10 degrees): a straight walk stays
/// straight. An output no longer than its source plays a section of it and is held to the
/// drift of the frames it plays (a verbatim copy of a turning stretch turns as it does).
#[test]
fn heading_drift_within_the_source_plus_10_degrees() {
    let Some(all) = figures() else { return };
    let mut bad = Vec::new();
    for (c, q, s) in all {
        let section = num(q, "frames") <= num(s, "frames");
        let out = num(q, "heading_drift_degrees");
        let src = if section {
            played(q, "heading_drift_degrees")
        } else {
            num(s, "heading_drift_degrees")
        };
        if out > src + 10.0 {
            bad.push(format!("{}: {out:.1} [{src:.1}] degrees", c.name));
        }
    }
    check("heading drift", bad);
}

#[test]
fn tempo_is_the_sources() {
    let Some(all) = figures() else { return };
    let bad = all
        .iter()
        .filter(|(_, q, _)| !(0.9..=1.1).contains(&num(q, "tempo")))
        .map(|(c, q, _)| format!("{}: {:.3}", c.name, num(q, "tempo")))
        .collect();
    check("tempo", bad);
}

#[test]
fn coverage_at_least_0_6_from_5x() {
    let Some(all) = figures() else { return };
    let bad = all
        .iter()
        .filter(|(c, q, _)| c.factor.is_some_and(|k| k >= 5) && num(q, "coverage") < 0.6)
        .map(|(c, q, _)| format!("{}: {:.3}", c.name, num(q, "coverage")))
        .collect();
    check("coverage", bad);
}
