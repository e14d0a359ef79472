//! `cargo xtask bench`: reseq's Isomap against scikit-learn's, side by side (not in CI).
//!
//! Builds its inputs from the Daz-release CMU library in ../shared/mocap/cmu/bvh (every clip
//! without a `_mb`, `_max` or `_imusim` suffix, concatenated, lead-in dropped) and subsets of
//! its first 1k, 2k, 5k and 10k frames, each written as one BVH. Then, each in its own
//! process, timed with /usr/bin/time (wall clock and peak RSS):
//! (a) `reseq run` full Isomap (global excluded, L2, k = 10, dims 4), stage times from its
//! report.json; (b) the same with `--landmarks`; (c) scikit-learn's
//! `Isomap(n_neighbors=10, n_components=4, path_method='D', eigen_solver='arpack')` on reseq's
//! own features (`reseq export tangent.art`), in a venv under target/bench-venv that this task
//! creates with pip. Writes bench/out/results.md and bench/out/results.json.

mod library;

use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

pub struct BenchOpts {
    pub sizes: Vec<usize>,
    pub landmarks: usize,
    /// Largest size scikit-learn runs on (its Dijkstra from every node is single threaded).
    pub sklearn_max: usize,
    /// Frames of the synthetic library (the real one repeated with small noise); 0 skips it.
    pub synthetic: usize,
    /// Noise of the synthetic copies (degrees, or length units for positions).
    pub noise: f64,
    /// Only the synthetic library (skip the sizes and scikit-learn).
    pub synthetic_only: bool,
    /// Clip names of the library (empty: every Daz-release clip; `issue12`: [`ISSUE_12`]).
    pub clips: Vec<String>,
    /// Only the whole libraries (skip the subsets and the synthetic library).
    pub libraries_only: bool,
}

/// The 17-clip, 11,717-frame library of issue 12 (connected at k = 10).
const ISSUE_12: [&str; 17] = [
    "07_01", "07_02", "07_03", "07_04", "07_05", "07_06", "07_07", "07_08", "07_09", "07_10",
    "07_11", "14_08", "05_01", "05_14", "05_20", "16_15", "60_01",
];

/// Neighbours the metric stage keeps in the benchmark runs: exactly the graph's k.
const K: usize = 10;

/// Wall clock and peak resident memory of one child process.
#[derive(Serialize, Clone, Copy, Default)]
struct Measured {
    seconds: f64,
    peak_rss_bytes: Option<u64>,
}

#[derive(Serialize, Default)]
struct Reseq {
    process: Measured,
    /// Sum of the tangent, metric, graph, geodesic and mds stage times of report.json.
    compute_seconds: f64,
    stage_seconds: Vec<(String, f64)>,
    residual_variance: Vec<f64>,
    elbow: usize,
    /// Frames in the largest component (the nodes; --keep-largest).
    kept_frames: usize,
}

#[derive(Serialize)]
struct SizeResult {
    frames: usize,
    full: Option<Reseq>,
    /// The baseline: full Isomap from the whole n x n distance matrix (`--neighbours all`).
    dense: Option<Reseq>,
    landmark: Option<Reseq>,
    sklearn_process: Option<Measured>,
    /// sklearn_isomap.py's JSON (fit time, fit peak RSS, residual variances, differences).
    sklearn: Option<serde_json::Value>,
    /// Residual variances of reseq's embeddings against all n^2 geodesics, when sklearn did
    /// not run (scored against reseq's own full geodesics).
    own_scores: Option<serde_json::Value>,
    notes: Vec<String>,
}

fn clip_names(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut clips: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            p.extension().is_some_and(|e| e == "bvh")
                && !["_mb", "_max", "_imusim"].iter().any(|s| stem.ends_with(s))
        })
        .collect();
    clips.sort();
    Ok(clips)
}

fn memory_total() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            let l = t.lines().find_map(|l| l.strip_prefix("MemTotal:"))?;
            l.trim().strip_suffix("kB")?.trim().parse::<u64>().ok()
        })
        .map_or(8 << 30, |kb| kb * 1024)
}

/// Runs `cmd` under /usr/bin/time (or, without it, times the wall clock only).
fn timed(program: &Path, args: &[String], dir: &Path, log: &str) -> Result<Measured> {
    let time = Path::new("/usr/bin/time");
    let stats = dir.join(format!("{log}.time"));
    let t0 = Instant::now();
    let output = if time.exists() {
        Command::new(time)
            .arg("-f")
            .arg("%e %M")
            .arg("-o")
            .arg(&stats)
            .arg(program)
            .args(args)
            .output()
    } else {
        Command::new(program).args(args).output()
    }
    .with_context(|| format!("running {}", program.display()))?;
    let wall = t0.elapsed().as_secs_f64();
    std::fs::write(
        dir.join(format!("{log}.log")),
        [&output.stdout[..], &output.stderr[..]].concat(),
    )?;
    if !output.status.success() {
        bail!(
            "{} {} failed:\n{}",
            program.display(),
            args.join(" "),
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let peak = std::fs::read_to_string(&stats).ok().and_then(|t| {
        let last = t.lines().last()?.to_owned();
        let kb: u64 = last.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb * 1024)
    });
    Ok(Measured { seconds: wall, peak_rss_bytes: peak })
}

fn venv(root: &Path) -> Result<PathBuf> {
    let dir = root.join("target/bench-venv");
    let python = dir.join("bin/python");
    if !python.exists() {
        println!("creating {} (pip install scikit-learn numpy scipy)", dir.display());
        let ok = Command::new("python3").arg("-m").arg("venv").arg(&dir).status()?.success();
        if !ok {
            bail!("python3 -m venv {} failed", dir.display());
        }
    }
    let check = Command::new(&python).args(["-c", "import sklearn, scipy, numpy"]).status()?;
    if !check.success() {
        let ok = Command::new(&python)
            .args(["-m", "pip", "install", "--quiet", "scikit-learn", "numpy", "scipy"])
            .status()?
            .success();
        if !ok {
            bail!("pip install scikit-learn numpy scipy failed in {}", dir.display());
        }
    }
    Ok(python)
}

/// `reseq run` on `inputs` (clips and how to read them) with the benchmark's settings and
/// `join` (how a disconnected graph is handled: `--keep-largest`, `--connect` or nothing).
#[allow(clippy::too_many_arguments)]
fn reseq_run(
    bin: &Path,
    inputs: &[String],
    join: Option<&str>,
    out: &Path,
    landmarks: Option<usize>,
    neighbours: &str,
    log: &Path,
    ends: (usize, usize),
) -> Result<Reseq> {
    let mut args: Vec<String> = [
        "run", "--global", "exclude", "--metric", "l2", "--method", "isomap", "--k", "10",
        "--dims", "4",
    ]
    .map(String::from)
    .into();
    args.extend(join.map(String::from));
    args.extend(["--start".into(), ends.0.to_string(), "--end".into(), ends.1.to_string()]);
    args.extend(["--neighbours".into(), neighbours.into()]);
    args.extend(inputs.iter().cloned());
    args.extend(["-o".into(), out.display().to_string()]);
    if let Some(l) = landmarks {
        args.extend(["--landmarks".into(), l.to_string()]);
    }
    let name = out.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let process = timed(bin, &args, log, &name)?;
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json"))?)?;
    let stage_seconds: Vec<(String, f64)> = report["stage_seconds"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|s| {
                    (
                        s["stage"].as_str().unwrap_or("").to_owned(),
                        s["seconds"].as_f64().unwrap_or(0.0),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let compute = ["tangent", "metric", "graph", "geodesic", "mds"];
    let compute_seconds =
        stage_seconds.iter().filter(|(s, _)| compute.contains(&s.as_str())).map(|s| s.1).sum();
    let residual_variance = report["residual_variance"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
        .unwrap_or_default();
    let elbow = report["elbow"].as_u64().unwrap_or(0) as usize;
    let kept_frames = report["kept_frames"].as_u64().unwrap_or(0) as usize;
    Ok(Reseq { process, compute_seconds, stage_seconds, residual_variance, elbow, kept_frames })
}

/// The tangent rows of the graph's nodes (the kept component) as .npy, for sklearn: every
/// node's k nearest neighbours lie in its own component, so sklearn's kNN graph over these
/// rows is reseq's graph.
fn node_features(run: &Path, npy: &Path) -> Result<usize> {
    let (_, graph, _) = reseq_artifacts::read::<reseq_artifacts::Graph>(&run.join("graph.art"))?;
    let (_, t, _) = reseq_artifacts::read::<reseq_artifacts::Tangent>(&run.join("tangent.art"))?;
    let mut dict = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}",
        graph.frames.len(),
        t.dim
    );
    let unpadded = 6 + 2 + 2 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((dict.len() as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    for &f in &graph.frames {
        for v in t.row(f) {
            out.extend(v.to_le_bytes());
        }
    }
    std::fs::write(npy, out)?;
    Ok(graph.frames.len())
}

/// Two frames of the largest component of the k = 10 graph over the frames of `bvh` (the
/// same stage code and settings as the `reseq run` that follows), for its --start/--end.
fn kept_ends(bvh: &str) -> Result<(usize, usize)> {
    use reseq_artifacts::{GlobalDof, Method, Metric};
    let keep =
        reseq_mocap::ReadOptions { lead_in: reseq_mocap::LeadIn::Keep, ..Default::default() };
    let m = reseq_mocap::parse_bvh(bvh.as_bytes(), "subset", &keep)?;
    let frames = m.frames;
    let t = reseq_tangent::linearise(
        &m,
        &reseq_tangent::TangentSettings { global: GlobalDof::Exclude },
    )?;
    let d = reseq_metric::nearest(&m, &t, &reseq_metric::MetricSettings::new(Metric::L2), K)?;
    let s = reseq_graph::GraphSettings {
        method: Method::Isomap,
        k: reseq_graph::KChoice::Fixed(K),
        keep_largest: true,
        ..Default::default()
    };
    let g = reseq_graph::build_from_neighbours(&d, &s)?;
    match g.frames[..] {
        [a, b, ..] => Ok((a, b)),
        _ => bail!("the largest component of {frames} frames has fewer than 2 frames"),
    }
}

fn export(bin: &Path, art: &Path, npy: &Path) -> Result<()> {
    let out = Command::new(bin)
        .arg("export")
        .arg(art)
        .arg("-o")
        .arg(npy)
        .output()
        .context("running reseq export")?;
    if !out.status.success() {
        bail!("reseq export {} failed: {}", art.display(), String::from_utf8_lossy(&out.stderr));
    }
    Ok(())
}

/// ST-Isomap's window on the synthetic library (frames; the default at 120 fps is 18).
const SYNTHETIC_TVWIN: usize = 2;

/// One stage process of the synthetic run.
#[derive(Serialize)]
struct StageRun {
    stage: &'static str,
    process: Measured,
}

#[derive(Serialize)]
struct Synthetic {
    frames: usize,
    copies: usize,
    /// BVH files the library is given as (one per clip of each copy).
    files: usize,
    /// Nearest frames the metric stage keeps per frame (what ST-Isomap's graph needs).
    neighbours: usize,
    noise: f64,
    landmarks: usize,
    stages: Vec<StageRun>,
    seconds: f64,
    peak_rss_bytes: Option<u64>,
    nodes: usize,
    path_frames: usize,
    /// Seconds to write the BVH the run starts from (not part of the run).
    setup_seconds: f64,
}

/// `frames` frames of the library repeated, each repetition with its own small noise, run
/// through the landmark path one stage process at a time (parse, tangent, metric keeping
/// the K nearest, graph, landmark geodesics, landmark MDS, sequence, write-bvh).
fn synthetic(
    bin: &Path,
    library: &reseq_artifacts::Motion,
    frames: usize,
    noise: f64,
    landmarks: usize,
    work: &Path,
) -> Result<Synthetic> {
    let t0 = Instant::now();
    let total = library.frames;
    let copies = frames.div_ceil(total);
    // splitmix64, seeded per run: the same file every time.
    let mut state = 0x5eed_u64;
    let mut uniform = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    // One offset per copy and channel, held over the whole copy: white noise per frame would
    // be integrated by the tangent stage (its vectors are running sums of relative
    // rotations) into a random walk that carries each copy far from the others.
    let channels = library.skeleton.channel_count();
    let offsets: Vec<Vec<f64>> = (0..copies)
        .map(|c| (0..channels).map(|_| if c == 0 { 0.0 } else { noise * uniform() }).collect())
        .collect();
    let dir = work.join(format!("synthetic_{frames}"));
    std::fs::create_dir_all(&dir)?;
    // Each clip of each copy its own BVH, as a library is given to reseq: the tangent stage
    // restarts its running sums at a clip start, and clips carried on one after another (one
    // BVH per copy) sit far from each other in feature space, because the sums do not return
    // to 0 over a clip; k = 10 then left 20,580 of the 200,000 frames in the largest
    // component.
    let mut files = Vec::new();
    let clips = reseq_artifacts::clips::ranges(&library.clip_starts, total);
    for (copy, offset) in offsets.iter().enumerate() {
        for (clip, &(a, b)) in clips.iter().enumerate() {
            let (a, b) = (copy * total + a, frames.min(copy * total + b));
            if a >= b {
                break;
            }
            let rows: Vec<Vec<f64>> = (a..b)
                .map(|f| {
                    let row = library.channel_row(f % total);
                    row.iter().zip(offset).map(|(v, o)| v + o).collect()
                })
                .collect();
            let text = reseq_mocap::write_bvh_rows(&library.skeleton, library.frame_time, &rows)?;
            let bvh = dir.join(format!("copy_{copy:02}_clip_{clip:02}.bvh"));
            std::fs::write(&bvh, text)?;
            files.push(bvh.display().to_string());
        }
    }
    let setup_seconds = t0.elapsed().as_secs_f64();

    let at = |f: &str| dir.join(f).display().to_string();
    let k = K.to_string();
    let l = landmarks.to_string();
    let mut stages = Vec::new();
    let mut run = |stage: &'static str, args: Vec<String>| -> Result<()> {
        let process = timed(bin, &args, &dir, stage)?;
        println!(
            "  synthetic {stage}: {:.1} s, {} GiB",
            process.seconds,
            gib(process.peak_rss_bytes)
        );
        stages.push(StageRun { stage, process });
        Ok(())
    };
    let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let mut parse = vec!["parse".to_owned()];
    parse.extend(files.iter().cloned());
    parse.extend(v(&["--lead-in", "keep", "-o", &at("motion.art")]));
    run("parse", parse)?;
    run(
        "tangent",
        v(&["tangent", &at("motion.art"), "--global", "exclude", "-o", &at("tangent.art")]),
    )?;
    // ST-Isomap's time chain joins each clip's frames in order: with 15 near-copies of every
    // frame, each frame's 10 nearest are its own copies, and plain Isomap's kNN graph falls
    // apart into those cliques (3,645 of 200,000 frames in the largest component). A short
    // window keeps the neighbour lists small: (k + 1)(2 tvwin + 1) per frame.
    let graph_settings = reseq_graph::GraphSettings {
        method: reseq_artifacts::Method::StIsomap,
        k: reseq_graph::KChoice::Fixed(K),
        tvwin: Some(SYNTHETIC_TVWIN),
        ..Default::default()
    };
    let neighbours = graph_settings.neighbours_needed(library.frame_time).to_string();
    let tvwin = SYNTHETIC_TVWIN.to_string();
    run(
        "metric",
        v(&[
            "metric",
            &at("motion.art"),
            &at("tangent.art"),
            "--metric",
            "l2",
            "--neighbours",
            &neighbours,
            "-o",
            &at("neighbours.art"),
        ]),
    )?;
    run(
        "graph",
        v(&[
            "graph",
            &at("neighbours.art"),
            "--method",
            "st-isomap",
            "--k",
            &k,
            "--tvwin",
            &tvwin,
            "--keep-largest",
            "-o",
            &at("graph.art"),
        ]),
    )?;
    run(
        "geodesic",
        v(&["geodesic", &at("graph.art"), "--landmarks", &l, "-o", &at("geodesics.art")]),
    )?;
    run("mds", v(&["mds", &at("geodesics.art"), "--dims", "4", "-o", &at("embedding.art")]))?;
    let (_, graph, _) = reseq_artifacts::read::<reseq_artifacts::Graph>(&dir.join("graph.art"))?;
    let nodes = graph.frames.len();
    let (start, end) = match graph.frames[..] {
        [a, .., b] => (a, b),
        _ => bail!("the synthetic library's largest component has fewer than 2 frames"),
    };
    let (start, end) = (start.to_string(), end.to_string());
    run(
        "sequence",
        v(&[
            "sequence",
            &at("graph.art"),
            &at("embedding.art"),
            // Forward playback: the motion-graph planner's pose scan over all 200k frames of
            // the motion is quadratic in them and not what this library measures.
            "--playback",
            "forward",
            "--start",
            &start,
            "--end",
            &end,
            "-o",
            &at("path.art"),
        ]),
    )?;
    run("write-bvh", v(&["write-bvh", &at("motion.art"), &at("path.art"), "-o", &at("out.bvh")]))?;
    let (_, path, _) = reseq_artifacts::read::<reseq_artifacts::Path>(&dir.join("path.art"))?;
    let seconds = stages.iter().map(|s| s.process.seconds).sum();
    let peak_rss_bytes = stages.iter().filter_map(|s| s.process.peak_rss_bytes).max();
    let file_count = files.len();
    for f in &files {
        let _ = std::fs::remove_file(f);
    }
    let _ = std::fs::remove_file(dir.join("geodesics.art"));
    Ok(Synthetic {
        frames,
        copies,
        files: file_count,
        neighbours: neighbours.parse()?,
        noise,
        landmarks,
        stages,
        seconds,
        peak_rss_bytes,
        nodes,
        path_frames: path.frames.len(),
        setup_seconds,
    })
}

pub fn run(root: &Path, opts: &BenchOpts) -> Result<()> {
    let t_all = Instant::now();
    let bvh_dir = root.join("../shared/mocap/cmu/bvh");
    if !bvh_dir.is_dir() {
        bail!("{} not found: the clips live in ../shared/mocap", bvh_dir.display());
    }
    let bin = super::reseq_binary()?;
    let script = root.join("bench/sklearn_isomap.py");
    let work = root.join("target/bench");
    let out_dir = root.join("bench/out");
    std::fs::create_dir_all(&work)?;
    std::fs::create_dir_all(&out_dir)?;

    // The library, and one BVH per size (the first N frames, rows copied exactly).
    let clips = match &opts.clips[..] {
        [] => clip_names(&bvh_dir)?,
        [one] if one == "issue12" => {
            ISSUE_12.iter().map(|c| bvh_dir.join(format!("{c}.bvh"))).collect()
        }
        names => names.iter().map(|c| bvh_dir.join(format!("{c}.bvh"))).collect(),
    };
    let read = reseq_mocap::ReadOptions::default();
    let mut motions = Vec::new();
    for c in &clips {
        let bytes = std::fs::read(c)?;
        let name = c.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        motions.push(reseq_mocap::parse_bvh(&bytes, &name, &read)?);
    }
    let library = reseq_mocap::concat(motions)?;
    let total = library.frames;
    println!("library: {} clips, {total} frames after lead-in", clips.len());
    let mut sizes: Vec<usize> = opts.sizes.iter().copied().filter(|&s| s < total).collect();
    sizes.push(total);
    sizes.sort_unstable();
    sizes.dedup();

    let budget = memory_total() / 2;
    let mut results = Vec::new();
    if opts.synthetic_only {
        sizes.clear();
    }
    if opts.libraries_only {
        sizes.clear();
    }
    let python = if sizes.is_empty() && opts.synthetic_only { PathBuf::new() } else { venv(root)? };
    // The whole libraries first: issue 12's and every Daz-release clip, each as reseq reads
    // a library (clips as separate files).
    let mut libraries = Vec::new();
    if !opts.synthetic_only {
        let issue12: Vec<PathBuf> =
            ISSUE_12.iter().map(|c| bvh_dir.join(format!("{c}.bvh"))).collect();
        for (name, files) in [("issue12", issue12), ("daz", clip_names(&bvh_dir)?)] {
            libraries.push(library::run(
                &bin,
                &python,
                &script,
                &work,
                name,
                &files,
                opts.landmarks,
            )?);
        }
    }
    for &n in &sizes {
        let t0 = Instant::now();
        let mut notes = Vec::new();
        let bvh = work.join(format!("lib_{n}.bvh"));
        let frames: Vec<usize> = (0..n).collect();
        let text = reseq_mocap::write_bvh(&library, &frames)?;
        std::fs::write(&bvh, &text)?;
        let dense = (n as u64) * (n as u64) * 8;
        let full_dir = work.join(format!("full_{n}"));
        let lm_dir = work.join(format!("landmark_{n}"));
        let l = opts.landmarks.min(n);
        // reseq run holds about 4 n x n matrices at its peak (its --max-memory check).
        // A subset BVH re-read with --lead-in keep numbers its frames 0..n like the library.
        let ends = kept_ends(&text)?;
        let nb = K.to_string();
        let inputs = [bvh.display().to_string(), "--lead-in".into(), "keep".into()];
        let largest = Some("--keep-largest");
        // Full Isomap holds about 3 node x node matrices (geodesics, their encoding, B).
        let full = if 3 * dense <= budget {
            Some(reseq_run(&bin, &inputs, largest, &full_dir, None, &nb, &work, ends)?)
        } else {
            notes.push(format!("reseq full skipped: 3 x {n}^2 x 8 bytes is over {budget}"));
            None
        };
        let landmark = Some(reseq_run(&bin, &inputs, largest, &lm_dir, Some(l), &nb, &work, ends)?);
        let dense_dir = work.join(format!("dense_{n}"));
        let dense_run = if 5 * dense <= budget {
            let r = reseq_run(&bin, &inputs, largest, &dense_dir, None, "all", &work, ends)?;
            let _ = std::fs::remove_dir_all(&dense_dir);
            Some(r)
        } else {
            notes.push(format!("dense baseline skipped: 5 x {n}^2 x 8 bytes is over {budget}"));
            None
        };
        let features = work.join(format!("features_{n}.npy"));
        let source = if full.is_some() { &full_dir } else { &lm_dir };
        let nodes = node_features(source, &features)?;
        if nodes < n {
            notes.push(format!(
                "k = 10 leaves the graph disconnected: both tools run on the largest component, \
                 {nodes} of {n} frames (reseq --keep-largest; sklearn on those frames' features)"
            ));
        }
        let mut py: Vec<String> =
            vec![script.display().to_string(), features.display().to_string()];
        let json = work.join(format!("sklearn_{n}.json"));
        py.push(json.display().to_string());
        // Above 5000 nodes `reseq run` keeps its geodesics in memory (f32) and writes none;
        // their agreement with the f64 route is a test (tests/real_clips.rs).
        if full.is_some() && !full_dir.join("geodesics.art").is_file() {
            notes.push(
                "reseq full ran the f32 in-memory route (no geodesics.art): geodesic \
                 agreement with scikit-learn not measured"
                    .into(),
            );
            let emb = work.join(format!("embedding_full_{n}.npy"));
            export(&bin, &full_dir.join("embedding.art"), &emb)?;
            py.extend(["--embedding".into(), format!("reseq_full={}", emb.display())]);
        } else if full.is_some() {
            let geo = work.join(format!("geodesics_{n}.npy"));
            export(&bin, &full_dir.join("geodesics.art"), &geo)?;
            let emb = work.join(format!("embedding_full_{n}.npy"));
            export(&bin, &full_dir.join("embedding.art"), &emb)?;
            py.extend(["--geodesics".into(), geo.display().to_string()]);
            py.extend(["--embedding".into(), format!("reseq_full={}", emb.display())]);
        }
        if landmark.is_some() {
            let emb = work.join(format!("embedding_landmark_{n}.npy"));
            export(&bin, &lm_dir.join("embedding.art"), &emb)?;
            py.extend(["--embedding".into(), format!("reseq_landmark={}", emb.display())]);
        }
        // sklearn keeps dist_matrix_ and the centred kernel (and a copy) at its peak.
        let sk_fits = 4 * dense <= budget;
        let (mut sklearn_process, mut sklearn, mut own_scores) = (None, None, None);
        if n <= opts.sklearn_max && sk_fits {
            sklearn_process = Some(timed(&python, &py, &work, &format!("sklearn_{n}"))?);
            sklearn = Some(serde_json::from_str(&std::fs::read_to_string(&json)?)?);
        } else {
            notes.push(if sk_fits {
                format!("sklearn skipped: {n} frames is over --sklearn-max {}", opts.sklearn_max)
            } else {
                format!("sklearn skipped: about 4 x {n}^2 x 8 bytes is over {budget}")
            });
            if full.is_some() {
                py.push("--no-fit".into());
                let _ = timed(&python, &py, &work, &format!("score_{n}"))?;
                own_scores = Some(serde_json::from_str(&std::fs::read_to_string(&json)?)?);
            }
        }
        // The dense files are large; keep only what the table needs.
        for f in [full_dir.join("geodesics.art"), lm_dir.join("geodesics.art")] {
            let _ = std::fs::remove_file(f);
        }
        let _ = std::fs::remove_file(work.join(format!("geodesics_{n}.npy")));
        println!("{n} frames done in {:.1} s", t0.elapsed().as_secs_f64());
        results.push(SizeResult {
            frames: n,
            full,
            dense: dense_run,
            landmark,
            sklearn_process,
            sklearn,
            own_scores,
            notes,
        });
    }
    if opts.libraries_only {
        // Beside the whole run's results, which it leaves as they are.
        std::fs::write(out_dir.join("libraries.md"), library::render(&libraries, opts.landmarks))?;
        let json = serde_json::to_string_pretty(&libraries)? + "\n";
        std::fs::write(out_dir.join("libraries.json"), json)?;
        println!("wrote {}", out_dir.join("libraries.md").display());
    } else if !opts.synthetic_only {
        let mut md = render(&results, opts, clips.len(), total, t_all.elapsed().as_secs_f64());
        md.push('\n');
        md.push_str(&library::render(&libraries, opts.landmarks));
        std::fs::write(out_dir.join("results.md"), md)?;
        let json = serde_json::to_string_pretty(&serde_json::json!({
            "libraries": libraries,
            "subsets": results,
        }))? + "\n";
        std::fs::write(out_dir.join("results.json"), json)?;
        println!("wrote {}", out_dir.join("results.md").display());
    }
    if opts.synthetic > 0 && !opts.libraries_only {
        println!("synthetic library: {} frames", opts.synthetic);
        let t0 = Instant::now();
        let sy = synthetic(&bin, &library, opts.synthetic, opts.noise, opts.landmarks, &work)?;
        let md = render_synthetic(&sy, t0.elapsed().as_secs_f64());
        std::fs::write(out_dir.join("synthetic.md"), md)?;
        let json = serde_json::to_string_pretty(&sy)? + "\n";
        std::fs::write(out_dir.join("synthetic.json"), json)?;
        println!("wrote {}", out_dir.join("synthetic.md").display());
    }
    Ok(())
}

fn render_synthetic(sy: &Synthetic, secs: f64) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "# Synthetic library: {} frames through the landmark path\n\n\
         Generated by `cargo xtask bench` (this part: {secs:.0} s; see bench/README.md). \
         The library repeated {} times (copy 0 exact, each other copy with its own constant \
         offset, uniform in +-{} degrees / length units, on every channel), one BVH (one clip) \
         per clip of each copy ({} files); each stage its own process \
         (`reseq parse`, `tangent`, `metric --neighbours {}`, `graph --method st-isomap --k {K} \
         --tvwin {SYNTHETIC_TVWIN} --keep-largest`, \
         `geodesic --landmarks {}`, `mds --dims 4`, `sequence --playback forward`, `write-bvh`), artifacts written \
         to disk between them. Largest component: {} nodes; path: {} frames. Writing the input \
         BVH took {:.1} s (not counted).\n",
        sy.frames,
        sy.copies,
        sy.noise,
        sy.files,
        sy.neighbours,
        sy.landmarks,
        sy.nodes,
        sy.path_frames,
        sy.setup_seconds
    );
    let _ = writeln!(w, "| stage | wall s | peak GiB |");
    let _ = writeln!(w, "|---|---:|---:|");
    for st in &sy.stages {
        let _ = writeln!(
            w,
            "| {} | {:.2} | {} |",
            st.stage,
            st.process.seconds,
            gib(st.process.peak_rss_bytes)
        );
    }
    let _ = writeln!(
        w,
        "| **total** | **{:.1}** | **{}** (largest stage) |",
        sy.seconds,
        gib(sy.peak_rss_bytes)
    );
    s
}

fn gib(b: Option<u64>) -> String {
    b.map_or("–".into(), |b| format!("{:.2}", b as f64 / (1u64 << 30) as f64))
}

fn f(v: Option<f64>, d: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.d$}"))
}

fn render(rs: &[SizeResult], o: &BenchOpts, clips: usize, total: usize, secs: f64) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "# reseq vs scikit-learn Isomap\n");
    let _ = writeln!(
        w,
        "Generated by `cargo xtask bench` in {secs:.0} s (see bench/README.md). Library: {clips} \
         CMU clips ({}), {total} frames after lead-in; subsets are its first N frames. \
         Features: reseq's tangent vectors (global excluded), L2, k = 10, 4 dims; landmarks: \
         {} (evenly spaced, `--landmark-choice even`). reseq full and landmark keep each frame's {K} nearest (`--neighbours \
         {K}`); the dense baseline is full Isomap from the whole n x n matrix (`--neighbours \
         all`, what reseq did before). Times are wall clock of the whole process (`reseq run` writes every \
         artifact, its report and report.html; python imports and loads its input); \
         `compute` is reseq's tangent + metric + graph + geodesic + mds stage times and \
         sklearn's `fit_transform`. Memory: peak RSS of the process (/usr/bin/time), for \
         sklearn at the end of its fit. {} cores.\n",
        if o.clips.is_empty() { "every Daz-release clip".to_owned() } else { o.clips.join(", ") },
        o.landmarks,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let _ = writeln!(
        w,
        "| frames (nodes) | reseq full s (compute) | GiB | landmark s (compute) | GiB | sklearn s (fit) | GiB | \
         full/sklearn time (compute/fit) | full/sklearn memory | dense baseline s (compute) | GiB | \
         full/dense time (compute) | R(4) reseq full | R(4) landmark | \
         R(4) sklearn | geodesics max rel. diff |"
    );
    let _ = writeln!(
        w,
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in rs {
        let sk = r.sklearn.as_ref();
        let skf = |k: &str| sk.and_then(|j| j[k].as_f64());
        let scores = sk.or(r.own_scores.as_ref());
        let score = |k: &str| scores.and_then(|j| j[k].as_f64());
        let fit = skf("fit_seconds");
        let sk_mem = sk.and_then(|j| j["fit_peak_rss_bytes"].as_u64());
        let run = |x: &Option<Reseq>| {
            x.as_ref().map_or(("–".into(), "–".into()), |x| {
                (
                    format!("{:.2} ({:.2})", x.process.seconds, x.compute_seconds),
                    gib(x.process.peak_rss_bytes),
                )
            })
        };
        let (ft, fm) = run(&r.full);
        let (lt, lm) = run(&r.landmark);
        let (dt, dm) = run(&r.dense);
        let ratio_d = match (&r.full, &r.dense) {
            (Some(a), Some(b)) => format!(
                "{:.3} ({:.3})",
                a.process.seconds / b.process.seconds,
                a.compute_seconds / b.compute_seconds
            ),
            _ => "–".into(),
        };
        let ratio_t = match (&r.full, &r.sklearn_process, fit) {
            (Some(a), Some(b), Some(fit)) => {
                format!("{:.3} ({:.3})", a.process.seconds / b.seconds, a.compute_seconds / fit)
            }
            _ => "–".into(),
        };
        let ratio_m = match (r.full.as_ref().and_then(|a| a.process.peak_rss_bytes), sk_mem) {
            (Some(a), Some(b)) => format!("{:.2}", a as f64 / b as f64),
            _ => "–".into(),
        };
        let _ = writeln!(
            w,
            "| {} ({}) | {ft} | {fm} | {lt} | {lm} | {} | {} | {ratio_t} | {ratio_m} | {dt} | {dm} | {ratio_d} | {} | {} | {} | {} |",
            r.frames,
            r.full.as_ref().or(r.landmark.as_ref()).map_or(0, |x| x.kept_frames),
            match (&r.sklearn_process, fit) {
                (Some(p), Some(fit)) => format!("{:.2} ({:.2})", p.seconds, fit),
                _ => "skipped".into(),
            },
            gib(sk_mem),
            f(score("residual_variance_reseq_full"), 4),
            f(score("residual_variance_reseq_landmark"), 4),
            f(skf("residual_variance"), 4),
            skf("geodesic_max_relative_difference").map_or("–".into(), |v| format!("{v:.1e}")),
        );
    }
    let _ = writeln!(w, "\nStage times of the reseq runs (seconds, from report.json):\n");
    for r in rs {
        for (name, x) in [("full", &r.full), ("landmark", &r.landmark), ("dense", &r.dense)] {
            if let Some(x) = x {
                let stages: Vec<String> =
                    x.stage_seconds.iter().map(|(s, t)| format!("{s} {t:.2}")).collect();
                let _ = writeln!(
                    w,
                    "- {} frames ({} nodes), {name}: {}",
                    r.frames,
                    x.kept_frames,
                    stages.join(", ")
                );
            }
        }
    }
    let _ = writeln!(
        w,
        "\nR(4) columns: 1 - rho^2 of each 4-dim embedding's distances against all n^2 \
         geodesics (sklearn's dist_matrix_ where sklearn ran, else reseq's own full geodesics), \
         diagonal included.\n"
    );
    let _ = writeln!(w, "## reseq's own residual-variance curves (report.json)\n");
    let _ = writeln!(
        w,
        "Full: over all n^2 geodesics. Landmark: over the L x L landmark block (what the mds \
         stage reports with --landmarks).\n"
    );
    let _ = writeln!(w, "| frames | full elbow | full R(1..6) | landmark elbow | landmark R(1..6) | |R_full - R_landmark| at the full elbow |");
    let _ = writeln!(w, "|---:|---:|---|---:|---|---:|");
    for r in rs {
        let curve = |x: &Option<Reseq>| {
            x.as_ref().map_or("–".into(), |x| {
                x.residual_variance
                    .iter()
                    .take(6)
                    .map(|v| format!("{v:.4}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
        };
        let at = match (&r.full, &r.landmark) {
            (Some(a), Some(b)) if a.elbow >= 1 => {
                match (a.residual_variance.get(a.elbow - 1), b.residual_variance.get(a.elbow - 1)) {
                    (Some(x), Some(y)) => format!("{:.4}", (x - y).abs()),
                    _ => "–".into(),
                }
            }
            _ => "–".into(),
        };
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {at} |",
            r.frames,
            r.full.as_ref().map_or("–".into(), |x| x.elbow.to_string()),
            curve(&r.full),
            r.landmark.as_ref().map_or("–".into(), |x| x.elbow.to_string()),
            curve(&r.landmark),
        );
    }
    let _ = writeln!(w, "\n## reseq stage times (s)\n");
    let _ = writeln!(w, "| frames | run | parse | tangent | metric | graph | geodesic | mds | sequence | write-artifacts |");
    let _ = writeln!(w, "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rs {
        for (name, x) in [("full", &r.full), ("landmark", &r.landmark)] {
            if let Some(x) = x {
                let get = |s: &str| {
                    x.stage_seconds
                        .iter()
                        .find(|(n, _)| n == s)
                        .map_or("–".into(), |v| format!("{:.3}", v.1))
                };
                let _ = writeln!(
                    w,
                    "| {} | {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    r.frames,
                    get("parse"),
                    get("tangent"),
                    get("metric"),
                    get("graph"),
                    get("geodesic"),
                    get("mds"),
                    get("sequence"),
                    get("write-artifacts")
                );
            }
        }
    }
    let notes: Vec<String> = rs
        .iter()
        .flat_map(|r| r.notes.iter().map(move |n| format!("- {} frames: {n}", r.frames)))
        .collect();
    if !notes.is_empty() {
        let _ = writeln!(w, "\n## Notes and skipped runs\n\n{}", notes.join("\n"));
    }
    if let Some(j) = rs.iter().find_map(|r| r.sklearn.as_ref()) {
        let _ = writeln!(w, "\nsklearn environment: {} {}", j["versions"], j["blas_threads"]);
    }
    s
}
