//! `cargo xtask`: reseq's build system, in Rust.
//!
//! - `cargo xtask pipeline <clip> [reseq run flags] [-o DIR]` drives the stages one by one
//!   through their artifact files with the `reseq` binary, skipping every stage whose inputs
//!   and settings are unchanged.
//! - `cargo xtask fixtures [--check]` regenerates the synthetic clips in `fixtures/`.

mod bad_artifacts;
mod bench;
mod fixtures;
mod fuzz;
mod paper;
mod quality;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Parser)]
#[command(name = "cargo xtask")]
struct Cli {
    #[command(subcommand)]
    command: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Run the pipeline stage by stage through artifacts, reusing unchanged stages.
    Pipeline {
        /// The BVH clip.
        clip: PathBuf,
        /// Output folder for the artifacts and the BVH.
        #[arg(short, long, default_value = "out/pipeline")]
        out: PathBuf,
        /// Flags of `reseq run` (for example --method st-isomap --metric lee --start 0 --end 400).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        flags: Vec<String>,
    },
    /// Regenerate the synthetic fixtures byte for byte (or, with --check, verify them).
    Fixtures {
        #[arg(long)]
        check: bool,
    },
    /// Reproduce the paper's Table 1, Table 2 and Figures 2-3 into paper/out/.
    Paper,
    /// Score every method x metric x global x playback x post-processing combination on
    /// real clips and write quality/out/table.md.
    Quality,
    /// Time reseq's Isomap (full and landmark) against scikit-learn's; writes bench/out/.
    Bench {
        /// Subset sizes in frames (the whole library is always added).
        #[arg(long, value_delimiter = ',', default_value = "1000,2000,5000,10000")]
        sizes: Vec<usize>,
        /// Landmarks of the landmark runs.
        #[arg(long, default_value_t = 500)]
        landmarks: usize,
        /// Largest size scikit-learn runs on.
        #[arg(long, default_value_t = 10000)]
        sklearn_max: usize,
        /// Frames of the synthetic library (the real one repeated with small noise), run
        /// through the landmark path; 0 skips it.
        #[arg(long, default_value_t = 200_000)]
        synthetic: usize,
        /// Noise of each synthetic copy: a constant offset uniform in +-N on every channel
        /// (degrees for rotations, length units for positions).
        #[arg(long, default_value_t = 0.5)]
        noise: f64,
        /// Run only the synthetic library.
        #[arg(long)]
        synthetic_only: bool,
        /// The library: clip names in ../shared/mocap/cmu/bvh (without .bvh), in order;
        /// default every Daz-release clip. `issue12` names the 17 clips of issue 12.
        #[arg(long, value_delimiter = ',')]
        clips: Vec<String>,
    },
    /// Run every fuzz target for the given number of seconds each.
    Fuzz {
        #[arg(long, default_value_t = 60)]
        seconds: u64,
    },
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Task::Pipeline { clip, out, flags } => pipeline(&clip, &out, &flags),
        Task::Fixtures { check } => write_fixtures(check),
        Task::Paper => paper::run(&root()),
        Task::Quality => quality::run(&root()),
        Task::Fuzz { seconds } => fuzz::run(&root(), seconds),
        Task::Bench { sizes, landmarks, sklearn_max, synthetic, noise, synthetic_only, clips } => {
            let opts = bench::BenchOpts {
                clips,
                sizes,
                landmarks,
                sklearn_max,
                synthetic,
                noise,
                synthetic_only,
            };
            bench::run(&root(), &opts)
        }
    }
}

fn root() -> PathBuf {
    // xtask lives one level below the workspace root.
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

fn write_fixtures(check: bool) -> Result<()> {
    let dir = root().join("fixtures");
    std::fs::create_dir_all(&dir)?;
    std::fs::create_dir_all(dir.join("bad"))?;
    let mut stale = Vec::new();
    for (name, bytes) in generated()? {
        let path = dir.join(&name);
        if check {
            if std::fs::read(&path).ok().as_deref() != Some(&bytes[..]) {
                stale.push(name);
            }
        } else {
            std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))?;
            println!("wrote {}", path.display());
        }
    }
    if !stale.is_empty() {
        bail!("fixtures differ from the generator: {stale:?}; run `cargo xtask fixtures`");
    }
    Ok(())
}

/// Every generated fixture: its path under `fixtures/` and its bytes.
fn generated() -> Result<Vec<(String, Vec<u8>)>> {
    let mut all: Vec<(String, Vec<u8>)> =
        fixtures::all().into_iter().map(|(n, t)| (n.to_string(), t.into_bytes())).collect();
    for (name, bytes) in bad_artifacts::all()? {
        all.push((format!("bad/{name}"), bytes));
    }
    Ok(all)
}

/// Which stage takes which `reseq run` flag (flags given as `--name value` or `--name`).
const STAGE_FLAGS: [(&str, &[&str]); 8] = [
    ("parse", &["--lead-in", "--frame-time", "--every"]),
    ("tangent", &["--global"]),
    ("metric", &["--metric", "--velocity-weight", "--joint-map", "--neighbours"]),
    (
        "graph",
        &["--method", "--st-variant", "--k", "--c-atn", "--c-ctn", "--tvwin", "--keep-largest"],
    ),
    ("geodesic", &["--landmarks"]),
    ("mds", &["--dims"]),
    (
        "sequence",
        &[
            "--start",
            "--end",
            "--frames",
            "--seconds",
            "--via",
            "--playback",
            "--jump-cost",
            "--threshold",
            "--penalty",
            "--dwell",
            "--seed",
        ],
    ),
    ("postprocess", &["--root", "--blend", "--blend-window", "--heading", "--foot-lock"]),
];
const SWITCHES: [&str; 2] = ["--keep-largest", "--paper"];
/// Flags that several stages read: each of them gets a copy.
const SHARED_FLAGS: [(&str, &[&str]); 1] = [("--paper", &["sequence", "postprocess"])];

/// Splits `reseq run` flags into the flags of each stage.
fn route_flags(flags: &[String]) -> Result<Vec<(&'static str, Vec<String>)>> {
    let mut routed: Vec<(&str, Vec<String>)> =
        STAGE_FLAGS.iter().map(|(s, _)| (*s, Vec::new())).collect();
    let mut i = 0;
    while i < flags.len() {
        let (name, inline) = match flags[i].split_once('=') {
            Some((n, v)) => (n.to_string(), Some(v.to_string())),
            None => (flags[i].clone(), None),
        };
        if let Some((_, stages)) = SHARED_FLAGS.iter().find(|(f, _)| *f == name) {
            for (stage, bucket) in routed.iter_mut() {
                if stages.contains(stage) {
                    bucket.push(name.clone());
                }
            }
            i += 1;
            continue;
        }
        let Some(stage) = STAGE_FLAGS.iter().position(|(_, f)| f.contains(&name.as_str())) else {
            bail!(
                "unknown flag `{}` for the pipeline (flags of `reseq run` are accepted)",
                flags[i]
            );
        };
        let bucket = &mut routed[stage].1;
        bucket.push(name.clone());
        if let Some(v) = inline {
            bucket.push(v);
        } else if !SWITCHES.contains(&name.as_str()) {
            let v = flags.get(i + 1).with_context(|| format!("`{name}` needs a value"))?;
            bucket.push(v.clone());
            i += 1;
        }
        i += 1;
    }
    Ok(routed)
}

fn reseq_binary() -> Result<PathBuf> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "--release", "--quiet", "-p", "reseq-cli"])
        .current_dir(root())
        .status()
        .context("running cargo build")?;
    if !status.success() {
        bail!("building reseq failed");
    }
    let target =
        std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or(root().join("target"));
    Ok(target.join("release").join("reseq"))
}

fn pipeline(clip: &Path, out: &Path, flags: &[String]) -> Result<()> {
    let routed = route_flags(flags)?;
    let bin = reseq_binary()?;
    std::fs::create_dir_all(out)?;
    let art = |name: &str| out.join(format!("{name}.art")).display().to_string();
    let clip = clip.display().to_string();
    // The metric stage's file is named after what it holds when the flags say (a number
    // of neighbours); with `auto` the stage decides, and the graph stage reads either kind.
    let metric_flags = &routed.iter().find(|(s, _)| *s == "metric").map(|(_, f)| f.clone());
    let lists = metric_flags.as_ref().is_some_and(|f| {
        f.windows(2).any(|w| w[0] == "--neighbours" && w[1].parse::<usize>().is_ok())
    });
    let distances = if lists { "neighbours" } else { "distances" };
    let inputs: [(&str, Vec<String>, &str); 8] = [
        ("parse", vec![clip], "motion"),
        ("tangent", vec![art("motion")], "tangent"),
        ("metric", vec![art("motion"), art("tangent")], distances),
        ("graph", vec![art(distances)], "graph"),
        ("geodesic", vec![art("graph")], "geodesics"),
        ("mds", vec![art("geodesics")], "embedding"),
        (
            "sequence",
            vec![art("graph"), art("embedding"), "--motion".into(), art("motion")],
            "path",
        ),
        // Always run: with --paper it post-processes nothing and copies the path's rows.
        ("postprocess", vec![art("motion"), art("path")], "output"),
    ];
    let mut summary = Vec::new();
    for (stage, ins, output) in inputs {
        let own =
            routed.iter().find(|(s, _)| *s == stage).map(|(_, f)| f.clone()).unwrap_or_default();
        summary.push(run_stage(&bin, stage, &ins, &own, &art(output))?);
    }
    let bvh = out.join("resequenced.bvh").display().to_string();
    let status = Command::new(&bin).args(["write-bvh", &art("output"), "-o", &bvh]).status()?;
    if !status.success() {
        bail!("reseq write-bvh failed");
    }
    println!("\nstage      result");
    for (stage, result) in summary {
        println!("{stage:<10} {result}");
    }
    println!("BVH: {bvh}");
    Ok(())
}

/// Runs one stage with `--reuse`; returns whether it ran or was reused.
fn run_stage(
    bin: &Path,
    stage: &str,
    inputs: &[String],
    flags: &[String],
    out: &str,
) -> Result<(String, String)> {
    let output = Command::new(bin)
        .arg(stage)
        .args(inputs)
        .args(flags)
        .args(["-o", out, "--reuse"])
        .output()
        .with_context(|| format!("running reseq {stage}"))?;
    if !output.status.success() {
        bail!("reseq {stage} failed:\n{}", String::from_utf8_lossy(&output.stderr));
    }
    let said = String::from_utf8_lossy(&output.stdout);
    let result = if said.starts_with("reused") { "reused" } else { "ran" };
    Ok((stage.to_string(), result.to_string()))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn committed_fixtures_match_the_generator() {
        for (name, bytes) in generated().unwrap() {
            let on_disk = std::fs::read(root().join("fixtures").join(&name))
                .unwrap_or_else(|e| panic!("fixtures/{name}: {e}; run `cargo xtask fixtures`"));
            assert!(on_disk == bytes, "fixtures/{name} is stale; run `cargo xtask fixtures`");
        }
    }

    #[test]
    fn flags_are_routed_to_their_stage() {
        let flags: Vec<String> =
            ["--metric", "lee", "--k=7", "--keep-largest", "--start", "3"].map(String::from).into();
        let routed = route_flags(&flags).unwrap();
        let get = |s: &str| routed.iter().find(|(n, _)| *n == s).unwrap().1.clone();
        assert_eq!(get("metric"), ["--metric", "lee"]);
        assert_eq!(get("graph"), ["--k", "7", "--keep-largest"]);
        assert_eq!(get("sequence"), ["--start", "3"]);
        assert!(route_flags(&["--bogus".to_string()]).is_err());
        let flags: Vec<String> =
            ["--neighbours", "20", "--landmarks", "50", "--playback", "forward"]
                .map(String::from)
                .into();
        let routed = route_flags(&flags).unwrap();
        let get = |s: &str| routed.iter().find(|(n, _)| *n == s).unwrap().1.clone();
        assert_eq!(get("metric"), ["--neighbours", "20"]);
        assert_eq!(get("geodesic"), ["--landmarks", "50"]);
        assert_eq!(get("sequence"), ["--playback", "forward"]);
        // --paper goes to both stages it changes; post-processing flags to postprocess.
        let flags: Vec<String> =
            ["--paper", "--seed", "4", "--blend", "none"].map(String::from).into();
        let routed = route_flags(&flags).unwrap();
        let get = |s: &str| routed.iter().find(|(n, _)| *n == s).unwrap().1.clone();
        assert_eq!(get("sequence"), ["--paper", "--seed", "4"]);
        assert_eq!(get("postprocess"), ["--paper", "--blend", "none"]);
    }
}
