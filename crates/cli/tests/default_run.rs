//! The default command on real clips: `reseq run CLIP --start A --end B [--frames N]` with no
//! other flag, on every clip in ../shared/mocap/cmu/bvh (walks, runs, a jog, dances, long takes,
//! three BVH flavours) and a two-clip library, three start/end pairs each (one with the end
//! before the start) and no length, 2x and 5x the clip; 20x too on a walk, a run, a dance, the
//! library and a 3dsMax clip. One test per motion-quality figure (METHOD section 9), each
//! against the source's own figure as report.json gives it, and one for report.json's verdict.
//! The runs are made once, two at a time, and shared by the tests.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use serde_json::Value;
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

struct Case {
    name: String,
    /// The requested length over the clip's, when one was requested.
    factor: Option<usize>,
    wanted: Option<usize>,
    report: Result<Value, String>,
}

/// The library case: two walks of one subject.
const LIBRARY: [&str; 2] = ["07_01.bvh", "07_02.bvh"];
/// The cases also asked for 20x their length.
const TWENTY_TIMES: [&str; 5] = ["16_15", "09_01", "05_20", "library", "131_01_max"];
/// Start and end as fractions of the frame count; the second ends before it starts.
const PAIRS: [(f64, f64); 3] = [(0.1, 0.8), (0.5, 0.1), (0.3, 0.6)];
const FACTORS: [Option<usize>; 3] = [None, Some(2), Some(5)];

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

/// One request: its name, files, start, end and factor.
type Request = (String, Vec<PathBuf>, usize, usize, Option<usize>, usize);

fn requests(mocap: &std::path::Path) -> Vec<Request> {
    let mut clips: Vec<(String, Vec<PathBuf>)> = std::fs::read_dir(mocap)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .map(|p| (p.file_stem().unwrap().to_string_lossy().into_owned(), vec![p]))
        .collect();
    clips.sort();
    assert!(clips.len() >= 30, "{} clips in {}", clips.len(), mocap.display());
    clips.push(("library".into(), LIBRARY.iter().map(|n| mocap.join(n)).collect()));
    let mut out = Vec::new();
    for (clip, files) in clips {
        let n = frames_after_lead_in(&files);
        let twenty = TWENTY_TIMES.contains(&clip.as_str()).then_some(Some(20));
        for &(a, b) in &PAIRS {
            let (start, end) = ((a * n as f64) as usize, (b * n as f64) as usize);
            for factor in FACTORS.into_iter().chain(twenty) {
                let name = format!("{clip} {start} -> {end} x{factor:?}");
                out.push((name, files.clone(), start, end, factor, n));
            }
        }
    }
    out
}

fn run_case(dir: &std::path::Path, k: usize, request: &Request) -> Case {
    let (name, files, start, end, factor, n) = request;
    let run = dir.join(format!("case-{k}"));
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
    // The run folders are large (every artifact); only the report is kept.
    let _ = std::fs::remove_dir_all(&run);
    Case { name: name.clone(), factor: *factor, wanted, report }
}

fn cases() -> Option<&'static [Case]> {
    static CASES: OnceLock<Option<Vec<Case>>> = OnceLock::new();
    CASES
        .get_or_init(|| {
            let mocap = shared_mocap()?.join("cmu/bvh");
            let dir = tempfile::tempdir().unwrap();
            let requests = requests(&mocap);
            // Two runs at a time: each is mostly one thread (parsing, the planner, writing).
            let next = Mutex::new(0usize);
            let done = Mutex::new(Vec::new());
            std::thread::scope(|scope| {
                for _ in 0..2 {
                    scope.spawn(|| loop {
                        let k = {
                            let mut next = next.lock().unwrap();
                            *next += 1;
                            *next - 1
                        };
                        let Some(request) = requests.get(k) else { break };
                        let case = run_case(dir.path(), k, request);
                        done.lock().unwrap().push((k, case));
                    });
                }
            });
            let mut done = done.into_inner().unwrap();
            done.sort_by_key(|(k, _)| *k);
            Some(done.into_iter().map(|(_, c)| c).collect())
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

/// Checks that the cases breaking a rule are exactly the known ones for `figure` (a verdict
/// line's name, see [`KNOWN_VERDICT`]), listing every case in the failure.
fn check(figure: &str, bad: Vec<String>) {
    check_against(figure, bad, KNOWN_VERDICT)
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
    check("copied segment mean (s)", bad);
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
    let (mut bad_mean, mut bad_max) = (Vec::new(), Vec::new());
    for (c, q, s) in all {
        let (mean, max) = (num(q, "discontinuity_mean"), num(q, "discontinuity_max"));
        let (smean, smax) = (played(q, "discontinuity_mean"), num(s, "discontinuity_max"));
        if mean > 1.3 * smean {
            bad_mean.push(format!("{}: mean {mean:.3} [{smean:.3}]", c.name));
        }
        if max > 1.5 * smax {
            bad_max.push(format!("{}: max {max:.3} [{smax:.3}]", c.name));
        }
    }
    check("discontinuity mean", bad_mean);
    check("discontinuity max", bad_max);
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
    check("foot skate (H/s)", bad);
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
    check("backward root fraction", bad);
}

/// Against the whole clip's figure instead of the played part's, the requests that play a
/// livelier part of their clip than its average break the per-frame rules (measured on the
/// five clips also asked for 20x): the dance's 545 -> 109 with no length plays its second half
/// (the source's own discontinuity mean there 5.94 against the clip's 3.63, the output's 6.07;
/// its foot skate 0.554 H/s against the clip's 0.424, the output's 0.554),
/// the 1.2 s run 09_01 doubled plays its strides with the feet low (1.139 against 1.008; the
/// output's 1.505, a known verdict failure), and the start-walk-stop clip 131_01_max plays its
/// walk, not its standing (0.345-0.369 against 0.265). Exactly these; a new one fails the test.
const KNOWN_WHOLE_CLIP: [(&str, &str); 6] = [
    ("discontinuity", "05_20 545 -> 109 xNone"),
    ("foot skate", "05_20 545 -> 109 xNone"),
    ("foot skate", "09_01 43 -> 86 xSome(2)"),
    ("foot skate", "131_01_max 99 -> 795 xNone"),
    ("foot skate", "131_01_max 298 -> 596 xNone"),
    ("foot skate", "131_01_max 298 -> 596 xSome(2)"),
];

#[test]
fn against_the_whole_clip_only_livelier_parts_break_the_per_frame_rules() {
    let Some(all) = figures() else { return };
    // The five clips this was measured on (those also asked for 20x).
    let all: Vec<_> = all
        .into_iter()
        .filter(|(c, ..)| TWENTY_TIMES.iter().any(|t| c.name.starts_with(&format!("{t} "))))
        .collect();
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
    check("heading drift (deg)", bad);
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

/// A request the clip's own playback meets (the end after the start, no length) is a section
/// of the clip copied verbatim: every per-frame figure equals its played baseline, computed by
/// the same code on the same frames.
#[test]
fn a_request_without_jumps_scores_exactly_as_its_played_baseline() {
    let Some(all) = figures() else { return };
    let mut bad = Vec::new();
    let mut sections = 0;
    for (c, q, _) in all {
        if q["jumps"].as_u64() != Some(0) {
            continue;
        }
        sections += 1;
        for key in
            ["discontinuity_mean", "foot_skate", "backward_root_fraction", "heading_drift_degrees"]
        {
            let (out, src) = (num(q, key), played(q, key));
            if (out - src).abs() > 1e-9 * (1.0 + src.abs()) {
                bad.push(format!("{}: {key} {out} against {src}", c.name));
            }
        }
    }
    assert!(sections >= 60, "only {sections} requests without a jump");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The verdict lines (figure, case) known to fail today, measured and left open, each with its
/// reason. A line that starts to pass fails the test too, so that this list only shrinks.
const KNOWN_VERDICT: &[(&str, &str)] = &[
    // The end 12-13 frames (0.1 s) after its clip's first frame, with a length: no path of
    // that length lands a quarter dwell before the end, nor before the end moved up to a
    // quarter dwell later (without a length the end moves, and those requests pass), so the
    // last copied segment is shorter; the path's notes say so.
    ("copied segment p10 (s)", "09_02 63 -> 12 xSome(2)"), // 0.092 against 1.058
    ("copied segment p10 (s)", "09_02 63 -> 12 xSome(5)"), // 0.008 against 1.058
    ("copied segment p10 (s)", "09_03 62 -> 12 xSome(2)"), // 0.092 against 1.042
    ("copied segment p10 (s)", "09_03 62 -> 12 xSome(5)"), // 0.008 against 1.042
    ("copied segment mean (s)", "09_07 67 -> 13 xSome(2)"), // 0.135 against 1.125
    ("copied segment p10 (s)", "09_07 67 -> 13 xSome(2)"), // 0.058 against 1.125
    // The runs 09_* are 1.0-1.35 s long (under two strides). Lengthened they hold few
    // transitions (at 2x the dwell is shortened on 09_03, 09_07 and 09_11), and each blend
    // slides the running foot, which foot lock does not hold: a running foot is never still
    // (only 10-15% of its frames within the contact height are below foot lock's 0.25 H/s;
    // the median is 0.6-0.9 H/s). With --blend none the skate is the source's (09_03 12 ->
    // 103 at 250 frames: 0.918 against 0.912) and the discontinuity 20x.
    ("foot skate (H/s)", "09_01 43 -> 86 xSome(2)"), // 1.505 against 1.139
    ("foot skate (H/s)", "09_02 63 -> 12 xNone"),    // 1.309 against 1.074
    ("foot skate (H/s)", "09_03 62 -> 12 xNone"),    // 1.200 against 0.781
    ("discontinuity mean", "09_11 16 -> 129 xSome(2)"), // 1.418 against 1.074
    ("tempo", "09_11 16 -> 129 xSome(2)"),           // 1.109 against 1.000
    ("copied segment mean (s)", "09_03 12 -> 100 xSome(2)"), // 0.236 against 1.042
    ("copied segment p10 (s)", "09_03 12 -> 100 xSome(2)"), // 0.042 against 1.042
    ("foot skate (H/s)", "09_03 12 -> 100 xSome(2)"), // 1.715 against 0.909
    ("foot skate (H/s)", "09_03 62 -> 12 xSome(2)"), // 1.383 against 0.911
    ("foot skate (H/s)", "09_03 62 -> 12 xSome(5)"), // 1.020 against 0.826
    ("foot skate (H/s)", "09_03 37 -> 75 xSome(2)"), // 1.264 against 0.976
    ("foot skate (H/s)", "09_03 37 -> 75 xSome(5)"), // 1.021 against 0.822
    ("foot skate (H/s)", "09_04 66 -> 13 xSome(2)"), // 1.115 against 0.858
    ("foot skate (H/s)", "09_04 39 -> 79 xSome(2)"), // 1.111 against 0.822
    ("foot skate (H/s)", "09_05 70 -> 14 xSome(2)"), // 1.462 against 1.071
    ("foot skate (H/s)", "09_05 42 -> 84 xSome(2)"), // 1.223 against 0.957
    ("tempo", "09_05 42 -> 84 xSome(2)"),            // 1.105 against 1.000
    ("foot skate (H/s)", "09_06 69 -> 13 xNone"),    // 1.308 against 0.989
    ("discontinuity mean", "09_06 69 -> 13 xSome(2)"), // 1.446 against 1.110
    ("foot skate (H/s)", "09_06 69 -> 13 xSome(2)"), // 1.436 against 1.125
    ("foot skate (H/s)", "09_06 41 -> 82 xSome(2)"), // 1.467 against 1.170
    ("foot skate (H/s)", "09_07 67 -> 13 xSome(2)"), // 1.323 against 0.980
    ("copied segment mean (s)", "09_07 40 -> 81 xSome(2)"), // 0.115 against 1.125
    ("copied segment p10 (s)", "09_07 40 -> 81 xSome(2)"), // 0.033 against 1.125
    ("foot skate (H/s)", "09_07 40 -> 81 xSome(2)"), // 1.367 against 1.009
    ("foot skate (H/s)", "09_08 12 -> 100 xSome(2)"), // 1.555 against 1.175
    ("foot skate (H/s)", "09_11 16 -> 129 xSome(2)"), // 1.461 against 0.925
    ("foot skate (H/s)", "09_11 16 -> 129 xSome(5)"), // 0.888 against 0.734
    // The walk 02_01 doubled: its blends add 1.30-1.34x the discontinuity of the frames it
    // plays, at the limit (1.3).
    ("discontinuity mean", "02_01 34 -> 272 xSome(2)"), // 1.300 against 0.968
    ("discontinuity mean", "02_01 102 -> 204 xSome(2)"), // 1.284 against 0.986
    // The dance 05_14 from 319 back to 63 with no length: the only path lands on frame 1
    // through a transition at the raised threshold (15 source steps), and its blend moves
    // the whole body (tempo 1.43).
    ("foot skate (H/s)", "05_14 319 -> 63 xNone"), // 0.801 against 0.296
    ("backward root fraction", "05_14 319 -> 63 xNone"), // 0.057 against 0.000
    ("tempo", "05_14 319 -> 63 xNone"),            // 1.430 against 1.000
    // The MotionBuilder export of the dance 05_20: even at 2.4x the threshold its playable
    // component holds 44% of the frames (the Daz export of the same take: 100% at 1.25x), so
    // a start outside it moves and a 5x output cannot cover the clip.
    ("discontinuity mean", "05_20_mb 547 -> 109 xNone"), // 0.316 against 0.216
    ("tempo", "05_20_mb 547 -> 109 xNone"),              // 1.123 against 1.000
    ("coverage", "05_20_mb 547 -> 109 xSome(5)"),        // 0.448 against 1.000
    ("coverage", "05_20_mb 328 -> 657 xSome(5)"),        // 0.593 against 1.000
    // End before start with no length, one transition and a last segment of 0.3-0.4 s:
    // 07_05's blend plays 1.12x the source's pose change, 07_07's adds 1.3x discontinuity.
    ("tempo", "07_05 256 -> 51 xNone"), // 1.117 against 1.000
    ("discontinuity mean", "07_07 188 -> 37 xNone"), // 1.520 against 1.163
];

/// report.json's verdict, the first table a user reads, passes on every request but the known.
#[test]
fn the_verdict_passes() {
    let Some(cases) = cases() else { return };
    let mut failing = Vec::new();
    for c in cases {
        let Ok(r) = &c.report else { continue };
        for check in r["verdict"].as_array().unwrap() {
            if check["pass"] == Value::Bool(false) {
                let figure = check["figure"].as_str().unwrap().to_owned();
                failing.push((
                    figure,
                    c.name.clone(),
                    check["value"].clone(),
                    check["source"].clone(),
                ));
            }
        }
    }
    let known = |f: &str, n: &str| KNOWN_VERDICT.iter().any(|k| k.0 == f && k.1 == n);
    let unexpected: Vec<String> = failing
        .iter()
        .filter(|(f, n, ..)| !known(f, n))
        .map(|(f, n, v, s)| format!("(\"{f}\", \"{n}\"), // {v} against {s}"))
        .collect();
    let fixed: Vec<_> = KNOWN_VERDICT
        .iter()
        .filter(|k| !failing.iter().any(|(f, n, ..)| f == k.0 && n == k.1))
        .collect();
    assert!(
        unexpected.is_empty() && fixed.is_empty(),
        "verdict lines failing:\n{}\nnow passing, remove from KNOWN_VERDICT: {fixed:?}",
        unexpected.join("\n")
    );
}
