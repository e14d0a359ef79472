//! A library as `reseq run` reads it, against scikit-learn: the clips given as separate files
//! (lead-in detected per clip), every frame a node (the k = 10 graph connected, or joined with
//! `--connect` when it is not), the default playback. What issue 12's "Done when" is judged on.
//!
//! scikit-learn's end-to-end time is its process's clock from before numpy is imported to the
//! end of `fit_transform` (bench/sklearn_isomap.py `seconds_to_fit_end`), and its memory the
//! peak RSS at that point: the comparisons that follow in the same process are not counted.
//! The geodesics compared with scikit-learn's are those of `reseq geodesic` (f64) on the run's
//! own graph.art, untimed: above 5000 nodes `run` keeps f32 geodesics in memory only (their
//! agreement with the f64 stage is a test in tests/real_clips.rs).

use super::{export, node_features, reseq_run, timed, Measured, Reseq, K};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Frames `reseq run` starts and ends at: both inside the first clip (every clip is longer
/// than 100 frames after its lead-in), both nodes since every frame is one.
const ENDS: (usize, usize) = (10, 100);

#[derive(Serialize)]
pub struct LibraryResult {
    pub name: String,
    pub clips: usize,
    pub frames: usize,
    /// reseq's minimum k for one component (`reseq min-k`).
    pub min_k: usize,
    /// `--connect` when k = 10 leaves the graph disconnected, else none.
    pub join: Option<&'static str>,
    pub full: Reseq,
    pub landmark: Reseq,
    pub sklearn_process: Measured,
    /// sklearn_isomap.py's JSON.
    pub sklearn: serde_json::Value,
}

impl LibraryResult {
    fn sk(&self, key: &str) -> Option<f64> {
        self.sklearn[key].as_f64()
    }

    /// scikit-learn's end-to-end seconds (to the end of its fit).
    pub fn sklearn_seconds(&self) -> Option<f64> {
        self.sk("seconds_to_fit_end")
    }

    /// The largest |R(d) - R_ref(d)| over d = 1..10: reseq's curve (report.json) against
    /// classical MDS on scikit-learn's geodesics by ARPACK.
    pub fn curve_difference(&self) -> Option<f64> {
        let reference = self.sklearn["reference_curve"].as_array()?;
        let ours = &self.full.residual_variance;
        if reference.len() != ours.len() {
            return None;
        }
        ours.iter()
            .zip(reference)
            .map(|(a, b)| b.as_f64().map(|b| (a - b).abs()))
            .try_fold(0.0f64, |m, d| d.map(|d| m.max(d)))
    }

    pub fn geodesic_difference(&self) -> Option<f64> {
        self.sk("geodesic_max_relative_difference")
    }

    /// R(4) of the full and the landmark embedding, against scikit-learn's geodesics.
    pub fn r4(&self) -> (Option<f64>, Option<f64>) {
        (self.sk("residual_variance_reseq_full"), self.sk("residual_variance_reseq_landmark"))
    }
}

fn min_k(bin: &Path, clips: &[String]) -> Result<(usize, usize)> {
    let out = Command::new(bin)
        .arg("min-k")
        .args(clips)
        .args(["--global", "exclude", "--metric", "l2", "--method", "isomap", "--json"])
        .output()
        .context("running reseq min-k")?;
    if !out.status.success() {
        bail!("reseq min-k failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let json: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    match (json["k"].as_u64(), json["frames"].as_u64()) {
        (Some(k), Some(frames)) => Ok((k as usize, frames as usize)),
        _ => bail!("reseq min-k printed {json}"),
    }
}

/// Runs reseq (full and landmark) and scikit-learn on the library `clips`.
pub fn run(
    bin: &Path,
    python: &Path,
    script: &Path,
    work: &Path,
    name: &str,
    clips: &[PathBuf],
    landmarks: usize,
) -> Result<LibraryResult> {
    let files: Vec<String> = clips.iter().map(|c| c.display().to_string()).collect();
    let (min_k, frames) = min_k(bin, &files)?;
    // --connect needs the whole distance matrix (the shortest pair between two components).
    let (join, neighbours) =
        if min_k <= K { (None, K.to_string()) } else { (Some("--connect"), "all".into()) };
    println!("library {name}: {} clips, {frames} frames, min k {min_k}", clips.len());
    let full_dir = work.join(format!("library_{name}_full"));
    let lm_dir = work.join(format!("library_{name}_landmark"));
    let full = reseq_run(bin, &files, join, &full_dir, None, &neighbours, work, ENDS)?;
    let landmark = reseq_run(bin, &files, join, &lm_dir, Some(landmarks), &neighbours, work, ENDS)?;
    let features = work.join(format!("library_{name}_features.npy"));
    let nodes = node_features(&full_dir, &features)?;
    if nodes != frames {
        bail!("library {name}: {nodes} of {frames} frames are nodes; every frame should be");
    }
    let geodesics_art = work.join(format!("library_{name}_geodesics.art"));
    let status = Command::new(bin)
        .arg("geodesic")
        .arg(full_dir.join("graph.art"))
        .arg("-o")
        .arg(&geodesics_art)
        .output()
        .context("running reseq geodesic")?;
    if !status.status.success() {
        bail!("reseq geodesic failed: {}", String::from_utf8_lossy(&status.stderr));
    }
    let geodesics = work.join(format!("library_{name}_geodesics.npy"));
    export(bin, &geodesics_art, &geodesics)?;
    let _ = std::fs::remove_file(&geodesics_art);
    let mut py = vec![script.display().to_string(), features.display().to_string()];
    let json = work.join(format!("library_{name}_sklearn.json"));
    py.push(json.display().to_string());
    py.extend(["--geodesics".into(), geodesics.display().to_string(), "--curve".into()]);
    for (which, dir) in [("full", &full_dir), ("landmark", &lm_dir)] {
        let emb = work.join(format!("library_{name}_{which}.npy"));
        export(bin, &dir.join("embedding.art"), &emb)?;
        py.extend(["--embedding".into(), format!("reseq_{which}={}", emb.display())]);
    }
    let sklearn_process = timed(python, &py, work, &format!("library_{name}_sklearn"))?;
    let sklearn = serde_json::from_str(&std::fs::read_to_string(&json)?)?;
    let _ = std::fs::remove_file(&geodesics);
    Ok(LibraryResult {
        name: name.to_owned(),
        clips: clips.len(),
        frames,
        min_k,
        join,
        full,
        landmark,
        sklearn_process,
        sklearn,
    })
}

/// The libraries' section of results.md.
pub fn render(rs: &[LibraryResult], landmarks: usize) -> String {
    use std::fmt::Write as _;
    let gib = super::gib;
    let f = super::f;
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "## Whole libraries as `reseq run` reads them\n\n\
         The clips given as separate files (lead-in detected per clip), every frame a node; \
         `reseq run --global exclude --metric l2 --method isomap --k {K} --dims 4 --start {} \
         --end {}` end to end (default playback and post-processing, report.html included), \
         and with `--landmarks {landmarks}`. scikit-learn: its process to the end of \
         `fit_transform` on the run's tangent features. Ratios: scikit-learn's time over \
         reseq's (higher is faster), reseq's peak RSS over scikit-learn's. Geodesics: the \
         largest relative difference of `reseq geodesic`'s (f64, on the run's graph.art) from \
         scikit-learn's dist_matrix_. R curve: the largest |R(d) - R_ref(d)|, d = 1..10, of \
         report.json's curve against classical MDS on scikit-learn's geodesics (ARPACK). R(4): \
         the 4-dim embeddings against scikit-learn's geodesics.\n",
        ENDS.0, ENDS.1
    );
    let _ = writeln!(
        w,
        "| library (nodes) | join | reseq full s | GiB | landmark s | GiB | sklearn s (fit) | GiB \
         | sklearn/full time | full/sklearn memory | sklearn/landmark time | geodesics max rel. \
         diff | R curve max diff | R(4) full | R(4) landmark |"
    );
    let _ =
        writeln!(w, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rs {
        let sk = r.sklearn_seconds();
        let sk_mem = r.sklearn["fit_peak_rss_bytes"].as_u64();
        let ratio = |x: &Reseq| sk.map(|s| s / x.process.seconds);
        let mem = match (r.full.process.peak_rss_bytes, sk_mem) {
            (Some(a), Some(b)) => Some(a as f64 / b as f64),
            _ => None,
        };
        let (r4_full, r4_lm) = r.r4();
        let _ = writeln!(
            w,
            "| {} ({}) | {} | {:.2} | {} | {:.2} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.name,
            r.frames,
            r.join.map_or_else(|| format!("connected (min k {})", r.min_k), String::from),
            r.full.process.seconds,
            gib(r.full.process.peak_rss_bytes),
            r.landmark.process.seconds,
            gib(r.landmark.process.peak_rss_bytes),
            f(sk, 2),
            f(r.sk("fit_seconds"), 2),
            gib(sk_mem),
            f(ratio(&r.full), 2),
            f(mem, 2),
            f(ratio(&r.landmark), 2),
            r.geodesic_difference().map_or("–".into(), |v| format!("{v:.1e}")),
            r.curve_difference().map_or("–".into(), |v| format!("{v:.1e}")),
            f(r4_full, 4),
            f(r4_lm, 4),
        );
    }
    let _ = writeln!(w, "\nStage times of these runs (seconds, from report.json):\n");
    let _ = writeln!(w, "| library | run | stages |");
    let _ = writeln!(w, "|---|---|---|");
    for r in rs {
        for (which, x) in [("full", &r.full), ("landmark", &r.landmark)] {
            let stages: Vec<String> =
                x.stage_seconds.iter().map(|(s, t)| format!("{s} {t:.2}")).collect();
            let _ = writeln!(w, "| {} | {which} | {} |", r.name, stages.join(", "));
        }
    }
    s
}
