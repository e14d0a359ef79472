//! `cargo xtask quality`: the motion-quality table over every combination of settings.
//!
//! On a walk, a run, two dances and a walk + run library (../shared/mocap), every method x
//! metric x global x playback x post-processing combination runs on three fixed start/end
//! pairs; each written BVH is re-read and scored against its source exactly as `reseq run`
//! scores it. Writes quality/out/table.md (one row per combination with the means, the
//! source baselines, and the comparisons behind the paper's Section 4 claims) and
//! quality/out/summary.json (every run). The CLI's default (motion-graph playback with
//! post-processing, Isomap, L2, global out) and paper mode with the same settings also run at
//! five times each clip's length, and lead the table. Nothing written depends on timing or
//! thread count.

mod aggregate;
mod compute;

use aggregate::{aggregate, mean_of, percent_change, Aggregate};
use anyhow::{bail, Result};
use compute::{
    default_combination, global_name, method_name, metric_name, post_name, Baseline, Kind, Prep,
    Record, CLIPS, GLOBALS, LONG_FACTOR, METHODS, METRICS, PAIRS, PLAYBACKS, POSTS, VERSUS,
};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One row of the table: a combination on one clip.
#[derive(Serialize)]
struct Row {
    clip: &'static str,
    method: &'static str,
    metric: &'static str,
    global: &'static str,
    playback: &'static str,
    post: &'static str,
    #[serde(flatten)]
    figures: Aggregate,
}

impl Row {
    fn is(&self, c: &Sel) -> bool {
        c.clip.is_none_or(|v| v == self.clip)
            && c.method.is_none_or(|v| v == self.method)
            && c.metric.is_none_or(|v| v == self.metric)
            && c.global.is_none_or(|v| v == self.global)
            && c.playback.is_none_or(|v| v == self.playback)
            && c.post.is_none_or(|v| v == self.post)
    }
}

/// A selection of rows (None: any value).
#[derive(Clone, Copy, Default)]
struct Sel {
    clip: Option<&'static str>,
    method: Option<&'static str>,
    metric: Option<&'static str>,
    global: Option<&'static str>,
    playback: Option<&'static str>,
    post: Option<&'static str>,
}

/// The mean over the selected rows of one figure.
fn mean_over(rows: &[Row], s: &Sel, f: fn(&Aggregate) -> Option<f64>) -> Option<f64> {
    mean_of(rows.iter().filter(|r| r.is(s)).map(|r| f(&r.figures)))
}

#[derive(Serialize)]
struct Summary {
    note: &'static str,
    settings: SettingsNote,
    clips: Vec<ClipNote>,
    baselines: Vec<Baseline>,
    preparations: Vec<Prep>,
    rows: Vec<Row>,
    /// The default and paper mode at `long_factor` times each clip's length.
    long_rows: Vec<Row>,
    claims: Vec<Claim>,
    runs: Vec<Record>,
    long_runs: Vec<Record>,
}

#[derive(Serialize)]
struct SettingsNote {
    k: &'static str,
    dims: &'static str,
    st_variant: &'static str,
    pairs_as_fractions: Vec<(f64, f64)>,
    min_frames: &'static str,
    long_min_frames: String,
    jump_cost: f64,
    post: String,
    blend_window_seconds: f64,
    quality: &'static str,
}

#[derive(Serialize)]
struct ClipNote {
    key: &'static str,
    files: Vec<&'static str>,
    kind: Kind,
    frames: usize,
    lead_in_dropped: Vec<usize>,
    pairs: Vec<(usize, usize, usize)>,
}

/// One claim of the paper's Section 4 on one clip, with our numbers and the verdict.
#[derive(Serialize, Clone)]
struct Claim {
    claim: &'static str,
    clip: &'static str,
    /// What is compared, e.g. "st-isomap vs isomap".
    comparison: String,
    /// The figures of the two sides: (name, left, right).
    figures: Vec<(&'static str, Option<f64>, Option<f64>)>,
    verdict: &'static str,
}

pub fn run(root: &Path) -> Result<()> {
    let t0 = std::time::Instant::now();
    let bvh_dir = root.join("../shared/mocap/cmu/bvh");
    if !bvh_dir.is_dir() {
        bail!("{} not found: the clips live in ../shared/mocap", bvh_dir.display());
    }
    let out = root.join("quality/out");
    std::fs::create_dir_all(&out)?;

    let clips = compute::load(&bvh_dir)?;
    let baselines: Vec<Baseline> = clips.iter().map(compute::baseline).collect();
    let (preps, records, long_runs) = compute::all_runs(&clips);

    let mut rows = Vec::new();
    for c in &CLIPS {
        for method in METHODS.map(method_name) {
            for metric in METRICS.map(metric_name) {
                for global in GLOBALS.map(global_name) {
                    for playback in PLAYBACKS {
                        for &post in compute::posts_of(playback) {
                            let (playback, post) = (playback.name(), post_name(post));
                            let sel = Sel {
                                clip: Some(c.key),
                                method: Some(method),
                                metric: Some(metric),
                                global: Some(global),
                                playback: Some(playback),
                                post: Some(post),
                            };
                            rows.push(row_of(&records, &sel));
                        }
                    }
                }
            }
        }
    }
    let long_rows: Vec<Row> = CLIPS
        .iter()
        .flat_map(|c| {
            VERSUS.map(|(playback, post)| row_of(&long_runs, &versus(c.key, playback, post)))
        })
        .collect();
    let claims = claims(&rows, &records);

    let table = render(&clips, &baselines, &preps, &rows, &long_rows, &claims, &records);
    std::fs::write(out.join("table.md"), table)?;
    let summary = Summary {
        note: "Generated by `cargo xtask quality`; see quality/README.md.",
        settings: SettingsNote {
            k: "auto (minimum k; jenkins ST-Isomap takes Isomap's)",
            dims: "auto (elbow of the residual variance)",
            st_variant: "jenkins",
            pairs_as_fractions: PAIRS.to_vec(),
            min_frames: "ceil(1.5 x |end - start|)",
            long_min_frames: format!(
                "{LONG_FACTOR} x the clip's frames, for {} with {} {} global {}",
                VERSUS.map(|(p, post)| format!("{} + {}", p.name(), post_name(post))).join(" and "),
                method_name(default_combination().0),
                metric_name(default_combination().1),
                global_name(default_combination().2)
            ),
            jump_cost: 0.0,
            post: format!(
                "{} = {:?}, with foot_lock: false for paper playback (as `reseq run --paper`)",
                post_name(true),
                compute::post_settings()
            ),
            blend_window_seconds: compute::post_settings().blend_window,
            quality: "reseq_quality defaults, on the written BVH re-read (LeadIn::Keep), \
                      against the source clip",
        },
        clips: clips
            .iter()
            .map(|c| ClipNote {
                key: c.spec.key,
                files: c.spec.files.to_vec(),
                kind: c.spec.kind,
                frames: c.motion.frames,
                lead_in_dropped: c.motion.lead_in_dropped.clone(),
                pairs: PAIRS.iter().map(|&p| compute::pair_frames(c.motion.frames, p)).collect(),
            })
            .collect(),
        baselines,
        preparations: preps,
        rows,
        long_rows,
        claims,
        runs: records,
        long_runs,
    };
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary)? + "\n")?;
    let all_rows = || summary.rows.iter().chain(&summary.long_rows);
    let failed: usize = all_rows().map(|r| r.figures.failed).sum();
    let total: usize = all_rows().map(|r| r.figures.ok + r.figures.failed).sum();
    println!("wrote {}", out.join("table.md").display());
    println!("wrote {}", out.join("summary.json").display());
    println!("{total} runs, {failed} failed; done in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}

/// The row of the runs selected by `sel` (every field given), aggregated in record order.
fn row_of(records: &[Record], sel: &Sel) -> Row {
    let runs: Vec<std::result::Result<aggregate::Figures, &str>> = records
        .iter()
        .filter(|r| {
            sel.clip.is_none_or(|v| v == r.clip)
                && sel.method.is_none_or(|v| v == r.method)
                && sel.metric.is_none_or(|v| v == r.metric)
                && sel.global.is_none_or(|v| v == r.global)
                && sel.playback.is_none_or(|v| v == r.playback)
                && sel.post.is_none_or(|v| v == r.post)
        })
        .map(|r| r.outcome().cloned())
        .collect();
    let pick = |v: Option<&'static str>| v.unwrap_or("any");
    Row {
        clip: pick(sel.clip),
        method: pick(sel.method),
        metric: pick(sel.metric),
        global: pick(sel.global),
        playback: pick(sel.playback),
        post: pick(sel.post),
        figures: aggregate(&runs),
    }
}

/// The default's method, metric and global DOF on `clip` with this playback and post.
fn versus(clip: &'static str, playback: reseq_sequence::Playback, post: bool) -> Sel {
    Sel {
        clip: Some(clip),
        method: Some(method_name(default_combination().0)),
        metric: Some(metric_name(default_combination().1)),
        global: Some(global_name(default_combination().2)),
        playback: Some(playback.name()),
        post: Some(post_name(post)),
    }
}

// ---------- the claims ----------

const CLAIM_DONE: &str = "forward + reintegrate + inertialize beats paper mode on the walk";
const CLAIM_ST: &str = "ST-Isomap is smoother than Isomap";
const CLAIM_GLOBAL: &str = "global DOF hurt cyclic motion and help free-form motion";
const CLAIM_METRIC: &str = "L2 is better for the hip-hop and the walk, Lee for the run";

fn figs(
    rows: &[Row],
    a: &Sel,
    b: &Sel,
    names: &[&'static str],
) -> Vec<(&'static str, Option<f64>, Option<f64>)> {
    names
        .iter()
        .map(|&n| (n, mean_over(rows, a, getter(n)), mean_over(rows, b, getter(n))))
        .collect()
}

fn getter(name: &str) -> fn(&Aggregate) -> Option<f64> {
    match name {
        "backward steps" => |a| a.backward_steps,
        "jumps" => |a| a.jumps,
        "discontinuity mean" => |a| a.discontinuity_mean,
        "discontinuity max" => |a| a.discontinuity_max,
        "root sliding" => |a| a.root_sliding,
        "foot skate" => |a| a.foot_skate,
        "segment mean" => |a| a.segment_mean_seconds,
        "segment p10" => |a| a.segment_p10_seconds,
        "coverage" => |a| a.coverage,
        "heading drift" => |a| a.heading_drift_degrees,
        "backward root" => |a| a.backward_root_fraction,
        "tempo" => |a| a.tempo,
        "root teleports" => |a| a.root_teleports,
        _ => |_| None,
    }
}

/// `right` is lower than `left` on figure `name`.
fn lower(f: &[(&str, Option<f64>, Option<f64>)], name: &str) -> Option<bool> {
    let (_, l, r) = f.iter().find(|x| x.0 == name)?;
    Some((*r)? < (*l)?)
}

fn claims(rows: &[Row], records: &[Record]) -> Vec<Claim> {
    let mut out = Vec::new();
    let smooth = ["discontinuity mean", "discontinuity max", "jumps", "root sliding"];

    // The test: on the walk, per (method, metric, global) and over all of them, on
    // the start/end pairs where both sides produced a clip (forward playback cannot always
    // reach the end or the requested length; comparing unequal sets of pairs would compare
    // the pairs, not the modes).
    let combos: Vec<(&str, &str, &str)> = METHODS
        .map(method_name)
        .into_iter()
        .flat_map(|a| {
            METRICS
                .map(metric_name)
                .into_iter()
                .flat_map(move |b| GLOBALS.map(global_name).into_iter().map(move |c| (a, b, c)))
        })
        .collect();
    let mut all_pairs = Vec::new();
    for &(method, metric, global) in &combos {
        let pairs = matched(records, "walk", method, metric, global);
        out.push(done_claim(format!("{method} {metric} global {global}"), &pairs));
        all_pairs.extend(pairs);
    }
    out.push(done_claim("all 8 combinations".into(), &all_pairs));

    // The paper's claims in its own setting (paper playback, no post-processing), and again
    // with reintegrate + inertialize, which takes the root teleports out of the figures.
    for c in &CLIPS {
        for post in POSTS.map(post_name) {
            let p = Sel {
                clip: Some(c.key),
                playback: Some("paper"),
                post: Some(post),
                ..Default::default()
            };
            let setting = if post == "none" { "paper+none" } else { "paper+post" };

            // ST-Isomap vs Isomap, over metric x global.
            let iso = Sel { method: Some("isomap"), ..p };
            let st = Sel { method: Some("st-isomap"), ..p };
            let f = figs(rows, &iso, &st, &smooth);
            let same = identical_paths(records, c.key);
            out.push(Claim {
                claim: CLAIM_ST,
                clip: c.key,
                comparison: format!(
                    "isomap vs st-isomap ({setting}, mean over metric x global; identical \
                     paths in {} of {} runs)",
                    same.0, same.1
                ),
                verdict: verdict_lower(&f, "discontinuity mean", "discontinuity max"),
                figures: f,
            });

            // Global DOF: the paper says "in" is worse on cyclic, better on free-form. The
            // side the paper calls worse is on the left, so "lower on the right" supports it.
            let gin = Sel { global: Some("in"), ..p };
            let gout = Sel { global: Some("out"), ..p };
            let (left, right, sides) = match c.kind {
                Kind::Cyclic => (gin, gout, "global in vs out"),
                Kind::FreeForm => (gout, gin, "global out vs in"),
            };
            let f = figs(rows, &left, &right, &smooth);
            out.push(Claim {
                claim: CLAIM_GLOBAL,
                clip: c.key,
                comparison: format!("{sides} ({setting}, mean over method x metric)"),
                verdict: verdict_lower(&f, "discontinuity mean", "root sliding"),
                figures: f,
            });

            // L2 vs Lee: the paper prefers L2 on hip-hop and walk, Lee on the run. Our second
            // dance and the library are not in the paper; they are read the hip-hop way and
            // the walk way.
            let l2 = Sel { metric: Some("l2"), ..p };
            let lee = Sel { metric: Some("lee"), ..p };
            let (left, right, sides) =
                if c.key == "run" { (l2, lee, "l2 vs lee") } else { (lee, l2, "lee vs l2") };
            let f = figs(rows, &left, &right, &smooth);
            out.push(Claim {
                claim: CLAIM_METRIC,
                clip: c.key,
                comparison: format!("{sides} ({setting}, mean over method x global)"),
                verdict: verdict_lower(&f, "discontinuity mean", "discontinuity max"),
                figures: f,
            });
        }
    }
    // One block per claim: a stable sort keeps the clip order inside each.
    let rank = |c: &Claim| {
        [CLAIM_DONE, CLAIM_ST, CLAIM_GLOBAL, CLAIM_METRIC].iter().position(|x| *x == c.claim)
    };
    out.sort_by_key(rank);
    out
}

/// The (paper + none, forward + post) figures of every pair where both runs succeeded.
fn matched(
    records: &[Record],
    clip: &str,
    method: &str,
    metric: &str,
    global: &str,
) -> Vec<(aggregate::Figures, aggregate::Figures)> {
    let find = |playback: &str, post: &str, pair: usize| {
        records.iter().find(|r| {
            r.clip == clip
                && r.method == method
                && r.metric == metric
                && r.global == global
                && r.playback == playback
                && r.post == post
                && r.pair == pair
        })
    };
    (0..PAIRS.len())
        .filter_map(|pair| {
            let a = find("paper", "none", pair)?.figures.clone()?;
            let b = find("forward", post_name(true), pair)?.figures.clone()?;
            Some((a, b))
        })
        .collect()
}

fn done_claim(comparison: String, pairs: &[(aggregate::Figures, aggregate::Figures)]) -> Claim {
    let left: Vec<std::result::Result<aggregate::Figures, ()>> =
        pairs.iter().map(|p| Ok(p.0.clone())).collect();
    let right: Vec<std::result::Result<aggregate::Figures, ()>> =
        pairs.iter().map(|p| Ok(p.1.clone())).collect();
    let (l, r) = (aggregate(&left), aggregate(&right));
    let f: Vec<(&'static str, Option<f64>, Option<f64>)> =
        ["backward steps", "discontinuity mean", "discontinuity max", "root sliding"]
            .iter()
            .map(|&n| (n, getter(n)(&l), getter(n)(&r)))
            .collect();
    let verdict = if pairs.is_empty() {
        "no forward run succeeds"
    } else if f[0].2 == Some(0.0)
        && lower(&f, "root sliding") == Some(true)
        && lower(&f, "discontinuity mean") == Some(true)
    {
        "holds"
    } else {
        "fails"
    };
    Claim {
        claim: CLAIM_DONE,
        clip: "walk",
        comparison: format!(
            "{comparison}: paper+none vs forward+post on the {} pair(s) where both succeed",
            pairs.len()
        ),
        figures: f,
        verdict,
    }
}

/// "supports" when the right side is lower on both figures, "contradicts" when higher on
/// both, "mixed" otherwise.
fn verdict_lower(f: &[(&str, Option<f64>, Option<f64>)], a: &str, b: &str) -> &'static str {
    match (lower(f, a), lower(f, b)) {
        (Some(true), Some(true)) => "supports",
        (Some(false), Some(false)) => "contradicts",
        (None, _) | (_, None) => "no data",
        _ => "mixed",
    }
}

/// In how many (metric, global, pair) runs of the paper setting Isomap and ST-Isomap chose
/// the same path, of how many where both succeeded.
fn identical_paths(records: &[Record], clip: &str) -> (usize, usize) {
    let paper = |r: &&Record| r.clip == clip && r.playback == "paper" && r.post == "none";
    let iso: Vec<&Record> = records.iter().filter(paper).filter(|r| r.method == "isomap").collect();
    let mut same = 0;
    let mut both = 0;
    for a in iso {
        let b = records.iter().filter(paper).find(|r| {
            r.method == "st-isomap"
                && r.metric == a.metric
                && r.global == a.global
                && r.pair == a.pair
        });
        if let (Some(da), Some(db)) = (&a.path_digest, b.and_then(|b| b.path_digest.as_ref())) {
            both += 1;
            same += usize::from(da == db);
        }
    }
    (same, both)
}

// ---------- rendering ----------

fn num(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "–".into(), |v| format!("{v:.decimals$}"))
}

fn render(
    clips: &[compute::LoadedClip],
    baselines: &[Baseline],
    preps: &[Prep],
    rows: &[Row],
    long_rows: &[Row],
    claims: &[Claim],
    records: &[Record],
) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "# Motion quality of every combination\n");
    let _ = writeln!(
        w,
        "Generated by `cargo xtask quality` (see quality/README.md for what each figure means \
         and what the numbers show). Each row is the mean over {} start/end pairs of the \
         figures of the written BVH, re-read and scored against its source clip as \
         `reseq run` scores it. k auto, dims auto, ST-Isomap `jenkins`, requested length \
         ceil(1.5 x |end - start|) frames, jump cost 0, blend window {} s; \
         `reintegrate+inertialize` is `reseq run`'s post-processing, with foot locking on \
         forward and motion-graph paths and off on paper paths, as in the CLI. Discontinuity is \
         in units of the source's median frame-to-frame Lee distance; root sliding and foot \
         skate in body heights per second; `seg. mean` the mean copied segment in seconds; \
         `coverage` the fraction of the source's 0.25 s windows the output plays; `heading \
         drift` the change of facing from the first to the last 0.5 s, degrees; `tempo` the \
         output's pose change per frame over the source's (1: the source's speed); \
         `teleports` root steps of more than twice the source's largest. `disc. max` is the \
         mean over runs of each run's largest step (`worst`: the largest of any run). \
         `checks`: the checks of `reseq_quality::verdict` (as in report.json) that pass, \
         summed over the runs, of those decided. \"–\": no successful run (or no figure).\n",
        PAIRS.len(),
        compute::post_settings().blend_window
    );
    let _ = writeln!(w, "## Clips\n");
    let _ = writeln!(w, "| clip | files | kind | frames | start -> end (requested frames) |");
    let _ = writeln!(w, "|---|---|---|---:|---|");
    for c in clips {
        let pairs: Vec<String> = PAIRS
            .iter()
            .map(|&p| {
                let (a, b, m) = compute::pair_frames(c.motion.frames, p);
                format!("{a} -> {b} ({m})")
            })
            .collect();
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} |",
            c.spec.key,
            c.spec.files.join(" + "),
            match c.spec.kind {
                Kind::Cyclic => "cyclic",
                Kind::FreeForm => "free-form",
            },
            c.motion.frames,
            pairs.join(", ")
        );
    }
    render_versus(w, clips, baselines, rows, long_rows);

    let _ = writeln!(w, "\n## Settings chosen\n");
    let _ = writeln!(w, "k and dims chosen by `auto` (forward tvwin in frames):\n");
    let _ = writeln!(w, "| clip | method | metric | global | k | min k | dims | fwd tvwin |");
    let _ = writeln!(w, "|---|---|---|---|---:|---:|---:|---:|");
    for p in preps {
        let n = |v: Option<usize>| v.map_or_else(|| "–".into(), |v| v.to_string());
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} |{}",
            p.clip,
            p.method,
            p.metric,
            p.global,
            n(p.k),
            n(p.min_k),
            n(p.dims),
            n(p.forward_tvwin),
            p.error.as_ref().map(|e| format!(" error: {e}")).unwrap_or_default()
        );
    }

    render_claims(w, claims);
    render_modes(w, rows);

    let _ = writeln!(w, "\n## Every combination\n");
    for c in &CLIPS {
        let _ = writeln!(w, "### {}\n", c.label);
        let _ = writeln!(
            w,
            "| clip | method | metric | global | playback | post | ok/failed | frames | jumps \
             | backward | disc. mean | disc. max | worst | root sliding | foot skate | {NEWER} \
             | checks |"
        );
        let _ = writeln!(
            w,
            "|---|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|{}---:|",
            "---:|".repeat(NEWER_COLUMNS)
        );
        if let Some(b) = baselines.iter().find(|b| b.clip == c.key) {
            let _ = writeln!(
                w,
                "| {} | **source** | | | | | | {} | 0 | 0 | {:.3} | {:.3} | {:.3} | {:.4} | {} | {} \
                 | – |",
                c.key,
                b.frames,
                b.discontinuity_mean,
                b.discontinuity_max,
                b.discontinuity_max,
                b.root_sliding,
                num(b.foot_skate, 4),
                newer_source_cells(b)
            );
        }
        for r in rows.iter().filter(|r| r.clip == c.key) {
            let a = &r.figures;
            let _ = writeln!(
                w,
                "| {} | {} | {} | {} | {} | {} | {}/{} | {} | {} | {} | {} | {} | {} | {} | {} \
                 | {} | {} |",
                r.clip,
                r.method,
                r.metric,
                r.global,
                r.playback,
                r.post,
                a.ok,
                a.failed,
                num(a.frames, 0),
                num(a.jumps, 1),
                num(a.backward_steps, 1),
                num(a.discontinuity_mean, 3),
                num(a.discontinuity_max, 3),
                num(a.discontinuity_worst, 3),
                num(a.root_sliding, 4),
                num(a.foot_skate, 4),
                newer_cells(a),
                checks(a)
            );
        }
        let _ = writeln!(w);
    }

    let failures: Vec<&Record> = records.iter().filter(|r| r.figures.is_none()).collect();
    let _ = writeln!(w, "## Failed runs ({})\n", failures.len());
    if failures.is_empty() {
        let _ = writeln!(w, "None.");
    } else {
        let _ = writeln!(w, "| clip | method | metric | global | playback | post | pair | error |");
        let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
        for r in failures {
            let _ = writeln!(
                w,
                "| {} | {} | {} | {} | {} | {} | {} -> {} ({}) | {} |",
                r.clip,
                r.method,
                r.metric,
                r.global,
                r.playback,
                r.post,
                r.start,
                r.end,
                r.min_frames,
                r.error.as_deref().unwrap_or("").replace('|', "/")
            );
        }
    }
    s
}

/// The newer figures' columns, shared by the tables (the default-vs-paper table has more).
const NEWER: &str = "seg. mean (s) | coverage | heading drift (deg) | tempo | teleports";
const NEWER_COLUMNS: usize = 5;

fn newer_cells(a: &Aggregate) -> String {
    format!(
        "{} | {} | {} | {} | {}",
        num(a.segment_mean_seconds, 3),
        num(a.coverage, 3),
        num(a.heading_drift_degrees, 1),
        num(a.tempo, 3),
        num(a.root_teleports, 1)
    )
}

fn newer_source_cells(b: &Baseline) -> String {
    format!(
        "{} | {:.3} | {:.1} | {:.3} | {}",
        num(b.segment_mean_seconds, 3),
        b.coverage,
        b.heading_drift_degrees,
        b.tempo,
        b.root_teleports
    )
}

/// The verdict's checks that pass, summed over the runs, of those decided.
fn checks(a: &Aggregate) -> String {
    if a.ok == 0 {
        return "–".into();
    }
    format!("{}/{}", a.checks_passed, a.checks_decided)
}

/// The section that leads the table: per clip, the source, the default command and paper mode
/// (Isomap, L2, global out), at five times the clip's length and at the pairs' length.
fn render_versus(
    w: &mut String,
    clips: &[compute::LoadedClip],
    baselines: &[Baseline],
    rows: &[Row],
    long_rows: &[Row],
) {
    let _ = writeln!(w, "\n## The default command against the paper's method\n");
    let _ = writeln!(
        w,
        "`reseq run CLIP --start A --end B --frames N` without options plays the {} manifold \
         ({} metric, global {}) by motion-graph playback with post-processing (root \
         re-integration, inertialized jumps, heading matching, foot locking); `--paper` plays \
         the same manifold by the paper's shortest paths, without post-processing. Each row is \
         the mean over the {} start/end pairs of the clip list, asked for {}x the clip's frame \
         count (`{}x clip`: what the default is for) or for the pairs' own length (`1.5x \
         distance`, as in the rest of the table). `checks`: the verdict's checks that pass, \
         summed over the runs, of those decided (coverage is decided only for outputs at least \
         {}x as long as the source: 5x, less the 2% by which a requested length may be met); \
         `failing`: each failing check with the number of runs it fails in. Segments in \
         seconds; `back. root`: fraction of frames whose root moves against the facing.\n",
        method_name(default_combination().0),
        metric_name(default_combination().1),
        global_name(default_combination().2),
        PAIRS.len(),
        LONG_FACTOR,
        LONG_FACTOR,
        reseq_quality::COVERAGE_MIN_LENGTH_RATIO
    );
    let _ = writeln!(
        w,
        "| clip | run | length | ok/failed | frames | jumps | backward | disc. mean | disc. max \
         | root sliding | foot skate | seg. mean | seg. p10 | coverage | heading drift (deg) \
         | back. root | tempo | teleports | checks | failing |"
    );
    let _ = writeln!(
        w,
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
    );
    for c in clips {
        let key = c.spec.key;
        if let Some(b) = baselines.iter().find(|b| b.clip == key) {
            let _ = writeln!(
                w,
                "| {key} | source | {} frames | | {} | 0 | 0 | {:.3} | {:.3} | {:.4} | {} | {} | {} \
                 | {:.3} | {:.1} | {:.3} | {:.3} | {} | – | |",
                b.frames,
                b.frames,
                b.discontinuity_mean,
                b.discontinuity_max,
                b.root_sliding,
                num(b.foot_skate, 4),
                num(b.segment_mean_seconds, 3),
                num(b.segment_p10_seconds, 3),
                b.coverage,
                b.heading_drift_degrees,
                b.backward_root_fraction,
                b.tempo,
                b.root_teleports
            );
        }
        let long = format!("{LONG_FACTOR}x clip");
        for (length, set) in [(long.as_str(), long_rows), ("1.5x distance", rows)] {
            for (playback, post) in VERSUS {
                let sel = versus(key, playback, post);
                let Some(r) = set.iter().find(|r| r.is(&sel)) else { continue };
                let a = &r.figures;
                let run = if post {
                    format!("default ({} + {})", r.playback, r.post)
                } else {
                    format!("--paper ({} + {})", r.playback, r.post)
                };
                let failing: Vec<String> =
                    a.checks_failed.iter().map(|(n, k)| format!("{n} {k}")).collect();
                let _ = writeln!(
                    w,
                    "| {key} | {run} | {length} | {}/{} | {} | {} | {} | {} | {} | {} | {} | {} \
                     | {} | {} | {} | {} | {} | {} | {} | {} |",
                    a.ok,
                    a.failed,
                    num(a.frames, 0),
                    num(a.jumps, 1),
                    num(a.backward_steps, 1),
                    num(a.discontinuity_mean, 3),
                    num(a.discontinuity_max, 3),
                    num(a.root_sliding, 4),
                    num(a.foot_skate, 4),
                    num(a.segment_mean_seconds, 3),
                    num(a.segment_p10_seconds, 3),
                    num(a.coverage, 3),
                    num(a.heading_drift_degrees, 1),
                    num(a.backward_root_fraction, 3),
                    num(a.tempo, 3),
                    num(a.root_teleports, 1),
                    checks(a),
                    failing.join(", ")
                );
            }
        }
    }
}

fn render_claims(w: &mut String, claims: &[Claim]) {
    let _ = writeln!(w, "\n## The claims, in numbers\n");
    let _ = writeln!(
        w,
        "Each line compares two sides (left vs right) by the mean of the rows on each side. \
         For the paper's claims the side the paper calls better is on the right, so \
         `supports` means the right side is lower on both figures named in the verdict rule \
         (ST and metric: discontinuity mean and max; global: discontinuity mean and root \
         sliding), `contradicts` that it is higher on both. The first block is the issue's \
         test on the walk: `holds` when forward + post has zero backward steps and lower \
         root sliding and mean discontinuity than paper mode without post-processing, compared \
         on the start/end pairs where both runs succeed. The paper's claims are read twice: \
         in the paper's setting (paper playback, no post-processing) and with reintegrate + \
         inertialize, which removes the root teleports that dominate the first reading."
    );
    let mut last = "";
    for c in claims {
        if c.claim != last {
            let _ = writeln!(w, "\n### {}\n", c.claim);
            let names: Vec<String> =
                c.figures.iter().map(|f| format!("{} (left -> right)", f.0)).collect();
            let _ = writeln!(w, "| clip | comparison | {} | verdict |", names.join(" | "));
            let _ = writeln!(w, "|---|---|{}---|", "---|".repeat(c.figures.len()));
            last = c.claim;
        }
        let cells: Vec<String> = c
            .figures
            .iter()
            .map(|(name, l, r)| {
                let d = match name {
                    &"root sliding" | &"foot skate" => 4,
                    &"jumps" | &"backward steps" => 1,
                    _ => 3,
                };
                let pct = match (l, r) {
                    (Some(l), Some(r)) => {
                        percent_change(*l, *r).map(|p| format!(" ({p:+.0}%)")).unwrap_or_default()
                    }
                    _ => String::new(),
                };
                format!("{} -> {}{pct}", num(*l, d), num(*r, d))
            })
            .collect();
        let _ = writeln!(
            w,
            "| {} | {} | {} | **{}** |",
            c.clip,
            c.comparison,
            cells.join(" | "),
            c.verdict
        );
    }
}

/// Per clip, the playback x post-processing modes, each the mean over method x metric x
/// global.
fn render_modes(w: &mut String, rows: &[Row]) {
    let _ =
        writeln!(w, "\n### Playback and post-processing (mean over method x metric x global)\n");
    let _ = writeln!(
        w,
        "| clip | playback | post | ok/failed | jumps | backward | disc. mean | disc. max | root \
         sliding | foot skate | {NEWER} | checks |"
    );
    let _ = writeln!(
        w,
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|{}---:|",
        "---:|".repeat(NEWER_COLUMNS)
    );
    for c in &CLIPS {
        for playback in PLAYBACKS {
            for &post in compute::posts_of(playback) {
                let (playback, post) = (playback.name(), post_name(post));
                let sel = Sel {
                    clip: Some(c.key),
                    playback: Some(playback),
                    post: Some(post),
                    ..Default::default()
                };
                let chosen: Vec<&Row> = rows.iter().filter(|r| r.is(&sel)).collect();
                let ok: usize = chosen.iter().map(|r| r.figures.ok).sum();
                let failed: usize = chosen.iter().map(|r| r.figures.failed).sum();
                let m = |n: &str| mean_over(rows, &sel, getter(n));
                let passed: usize = chosen.iter().map(|r| r.figures.checks_passed).sum();
                let decided: usize = chosen.iter().map(|r| r.figures.checks_decided).sum();
                let _ = writeln!(
                    w,
                    "| {} | {playback} | {post} | {ok}/{failed} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {passed}/{decided} |",
                    c.key,
                    num(m("jumps"), 1),
                    num(m("backward steps"), 1),
                    num(m("discontinuity mean"), 3),
                    num(m("discontinuity max"), 3),
                    num(m("root sliding"), 4),
                    num(m("foot skate"), 4),
                    num(m("segment mean"), 3),
                    num(m("coverage"), 3),
                    num(m("heading drift"), 1),
                    num(m("tempo"), 3),
                    num(m("root teleports"), 1)
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aggregate::Figures;

    fn f(back: usize, disc: f64, slide: f64) -> Figures {
        Figures {
            frames: 10,
            jumps: back,
            backward_steps: back,
            discontinuity_mean: disc,
            discontinuity_max: 2.0 * disc,
            root_sliding: slide,
            foot_skate: None,
            segment_mean_seconds: None,
            segment_p10_seconds: None,
            coverage: 0.0,
            heading_drift_degrees: 0.0,
            backward_root_fraction: 0.0,
            tempo: 1.0,
            root_teleports: 0,
            checks_passed: 0,
            checks_decided: 0,
            checks_failed: vec![],
        }
    }

    #[test]
    fn the_walk_test_needs_zero_backward_steps_and_lower_sliding_and_discontinuity() {
        let good = [(f(5, 3.0, 0.2), f(0, 1.0, 0.0)), (f(1, 2.0, 0.1), f(0, 1.5, 0.0))];
        let c = done_claim("x".into(), &good);
        assert_eq!(c.verdict, "holds");
        assert_eq!(c.figures[0], ("backward steps", Some(3.0), Some(0.0)));
        assert_eq!(c.figures[1], ("discontinuity mean", Some(2.5), Some(1.25)));
        // One backward step left on the forward side fails it.
        let back = [(f(5, 3.0, 0.2), f(1, 1.0, 0.0))];
        assert_eq!(done_claim("x".into(), &back).verdict, "fails");
        // Higher discontinuity fails it.
        let rough = [(f(5, 1.0, 0.2), f(0, 3.0, 0.0))];
        assert_eq!(done_claim("x".into(), &rough).verdict, "fails");
        assert_eq!(done_claim("x".into(), &[]).verdict, "no forward run succeeds");
    }

    #[test]
    fn verdicts_read_the_right_side_as_the_claimed_better_one() {
        let v = |l: f64, r: f64, l2: f64, r2: f64| {
            verdict_lower(&[("a", Some(l), Some(r)), ("b", Some(l2), Some(r2))], "a", "b")
        };
        assert_eq!(v(2.0, 1.0, 2.0, 1.0), "supports");
        assert_eq!(v(1.0, 2.0, 1.0, 2.0), "contradicts");
        assert_eq!(v(2.0, 1.0, 1.0, 2.0), "mixed");
        assert_eq!(verdict_lower(&[("a", None, Some(1.0))], "a", "a"), "no data");
    }
}
