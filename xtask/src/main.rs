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
        /// Only the whole libraries (issue 12's 17 clips and every Daz-release clip, as
        /// `reseq run` reads a library): no subsets, no synthetic library; written to
        /// bench/out/libraries.md, results.md is left as it is.
        #[arg(long)]
        libraries_only: bool,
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

/// A mistake in the task's arguments (exit status 2, like clap's own usage errors).
#[derive(Debug)]
struct UsageError(String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Errors print as one sentence chain (`error: ...`), never with a backtrace: 2 for usage,
/// 1 for a failed task.
fn main() -> std::process::ExitCode {
    match task(Cli::parse().command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let usage = e.chain().any(|c| c.downcast_ref::<UsageError>().is_some());
            std::process::ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}

fn task(command: Task) -> Result<()> {
    match command {
        Task::Pipeline { clip, out, flags } => pipeline(&clip, &out, &flags),
        Task::Fixtures { check } => write_fixtures(check),
        Task::Paper => paper::run(&root()),
        Task::Quality => quality::run(&root()),
        Task::Fuzz { seconds } => fuzz::run(&root(), seconds),
        Task::Bench {
            sizes,
            landmarks,
            sklearn_max,
            synthetic,
            noise,
            synthetic_only,
            clips,
            libraries_only,
        } => {
            let opts = bench::BenchOpts {
                clips,
                sizes,
                landmarks,
                sklearn_max,
                synthetic,
                noise,
                synthetic_only,
                libraries_only,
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

/// The stage commands the pipeline runs, in order (write-bvh follows).
const STAGES: [&str; 8] =
    ["parse", "tangent", "metric", "graph", "geodesic", "mds", "sequence", "postprocess"];

/// `reseq run` flags that change nothing a stage command computes: the pipeline writes every
/// artifact anyway.
const RUN_ONLY: [&str; 1] = ["keep_artifacts"];

/// Splits `reseq run` flags into the flags of each stage command, read from reseq's own clap
/// definitions (`reseq_cli::args::Cli`), so a flag added to `run` and to its stage needs no
/// change here: a flag goes to every stage command that defines an argument of the same id
/// (`--paper` to sequence and postprocess, `--max-memory` to every stage that budgets),
/// a global flag (`--threads`) to all of them. The flags are first checked by clap exactly as
/// `reseq run` checks them (`clip` and `out` stand in for the positional clip and `-o`).
fn route_flags(
    clip: &str,
    out: &str,
    flags: &[String],
) -> Result<Vec<(&'static str, Vec<String>)>> {
    use clap::CommandFactory;
    let as_run = ["reseq", "run", clip, "-o", out].into_iter().map(String::from);
    if let Err(e) = reseq_cli::args::Cli::try_parse_from(as_run.chain(flags.iter().cloned())) {
        // clap's message is its first paragraph (`error: unexpected argument ...`, or a
        // list of missing flags on the lines after); the usage block after the blank line
        // describes `reseq run`, not this task. One line of it.
        let text = e.to_string();
        let said: Vec<&str> =
            text.lines().take_while(|l| !l.trim().is_empty()).map(str::trim).collect();
        let said = said.join(" ");
        bail!(
            "{} (the pipeline takes the flags of `reseq run`)",
            said.trim_start_matches("error: ")
        );
    }
    let cli = reseq_cli::args::Cli::command();
    let sub = |name: &str| {
        cli.find_subcommand(name).with_context(|| format!("reseq has no `{name}` command"))
    };
    let run = sub("run")?;
    let stages = STAGES.iter().map(|&s| Ok((s, sub(s)?))).collect::<Result<Vec<_>>>()?;
    let mut routed: Vec<(&str, Vec<String>)> = STAGES.iter().map(|&s| (s, Vec::new())).collect();
    let mut i = 0;
    while i < flags.len() {
        let token = &flags[i];
        let (name, inline) = match token.split_once('=') {
            Some((n, v)) if n.starts_with("--") => (n, Some(v.to_string())),
            _ => (token.as_str(), None),
        };
        let matches = |a: &&clap::Arg| match name.strip_prefix("--") {
            Some(long) => a.get_long_and_visible_aliases().is_some_and(|l| l.contains(&long)),
            None => {
                name.len() == 2
                    && name.strip_prefix('-').and_then(|c| c.chars().next()) == a.get_short()
            }
        };
        let arg = run
            .get_arguments()
            .chain(cli.get_arguments())
            .find(matches)
            .with_context(|| format!("`{token}` is not a flag of `reseq run`"))?;
        let mut values = Vec::new();
        if let Some(v) = inline {
            values.push(v);
        } else if arg.get_action().takes_values() {
            i += 1;
            values.push(flags.get(i).with_context(|| format!("`{name}` needs a value"))?.clone());
        }
        let id = arg.get_id();
        let mut taken = false;
        for ((_, stage), (_, bucket)) in stages.iter().zip(routed.iter_mut()) {
            let own = stage.get_arguments().chain(cli.get_arguments()).find(|a| a.get_id() == id);
            if let Some(own) = own {
                let long = own.get_long().context("a routed flag has a long name")?;
                bucket.push(format!("--{long}"));
                bucket.extend(values.iter().cloned());
                taken = true;
            }
        }
        if !taken && !RUN_ONLY.contains(&id.as_str()) {
            bail!("`{token}` of `reseq run` has no stage command that takes it");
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
    let routed = route_flags(&clip.display().to_string(), &out.display().to_string(), flags)
        .map_err(|e| UsageError(format!("{e:#}")))?;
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
        let route = |flags: &[&str]| {
            let flags: Vec<String> = flags.iter().map(|f| f.to_string()).collect();
            route_flags("clip.bvh", "out", &flags)
        };
        let routed =
            route(&["--start", "3", "--end", "9", "--metric", "lee", "--k=7", "--keep-largest"])
                .unwrap();
        let get = |s: &str| routed.iter().find(|(n, _)| *n == s).unwrap().1.clone();
        assert_eq!(get("metric"), ["--metric", "lee"]);
        assert_eq!(get("graph"), ["--k", "7", "--keep-largest"]);
        assert_eq!(get("sequence"), ["--start", "3", "--end", "9"]);
        let e = route(&["--start", "3", "--end", "9", "--bogus"]).unwrap_err().to_string();
        assert_eq!(
            e,
            "unexpected argument '--bogus' found (the pipeline takes the flags of `reseq run`)"
        );
        let e = route(&["--start", "3"]).unwrap_err().to_string();
        assert!(e.contains("required arguments were not provided: --end <END>"), "{e}");
        assert!(!e.contains('\n'), "one line: {e}");
        // Aliases and short names as `reseq run` reads them; values checked by clap.
        let routed =
            route(&["-s", "1", "-e", "2", "--neighbors", "20", "--landmarks", "50"]).unwrap();
        let get = |s: &str| routed.iter().find(|(n, _)| *n == s).unwrap().1.clone();
        assert_eq!(get("metric"), ["--neighbours", "20"]);
        assert_eq!(get("geodesic"), ["--landmarks", "50"]);
        assert!(route(&["-s", "1", "-e", "2", "--frames", "many"]).is_err());
        // A flag several stages read goes to each of them: --paper to sequence and
        // postprocess, --max-memory to every stage that budgets memory, --threads (global)
        // to every stage.
        let routed = route(&[
            "-s",
            "1",
            "-e",
            "2",
            "--paper",
            "--blend",
            "none",
            "--max-memory",
            "1G",
            "--threads",
            "1",
        ])
        .unwrap();
        let get = |s: &str| routed.iter().find(|(n, _)| *n == s).unwrap().1.clone();
        assert_eq!(
            get("sequence"),
            ["--start", "1", "--end", "2", "--paper", "--max-memory", "1G", "--threads", "1"]
        );
        assert_eq!(
            get("postprocess"),
            ["--paper", "--blend", "none", "--max-memory", "1G", "--threads", "1"]
        );
        assert_eq!(get("tangent"), ["--threads", "1"]);
        // Every flag of `reseq run` is taken by a stage command (or is one the pipeline
        // honours by construction): adding a run flag without its stage fails here.
        use clap::CommandFactory;
        let cli = reseq_cli::args::Cli::command();
        let run = cli.find_subcommand("run").unwrap();
        for arg in run.get_arguments().filter(|a| !a.is_positional()) {
            let id = arg.get_id().as_str();
            if ["out", "start", "end"].contains(&id) || RUN_ONLY.contains(&id) {
                continue;
            }
            let long = format!("--{}", arg.get_long().unwrap());
            let value = arg.get_possible_values().first().map(|v| v.get_name().to_string());
            let mut flags = vec!["-s", "1", "-e", "2", long.as_str()];
            let value = value.unwrap_or_else(|| "1".into());
            if arg.get_action().takes_values() {
                flags.push(&value);
            }
            match route(&flags) {
                Ok(r) => {
                    assert!(r.iter().any(|(_, f)| f.contains(&long)), "{long} is routed nowhere")
                }
                // A value clap refuses ("1" for a flag with a unit, say) is still a known flag.
                Err(e) => assert!(!e.to_string().contains("no stage command"), "{long}: {e}"),
            }
        }
    }

    /// `cargo xtask pipeline` writes what `reseq run` writes, byte for byte, artifact by
    /// artifact and the BVH (report.json holds wall times and report.html is run's alone).
    #[test]
    fn the_pipeline_equals_reseq_run() {
        let bin = reseq_binary().unwrap();
        let clip = root().join("fixtures/walk.bvh");
        for flags in [
            vec!["--start", "0", "--end", "300"],
            vec![
                "--start",
                "250",
                "--end",
                "20",
                "--frames",
                "700",
                "--root",
                "reintegrate",
                "--neighbors",
                "30",
                "--k=8",
                "--seed",
                "3",
                "--max-memory",
                "2G",
            ],
            vec![
                "--start",
                "0",
                "--end",
                "300",
                "--paper",
                "--method",
                "st-isomap",
                "--metric",
                "lee",
            ],
        ] {
            let tmp = tempfile::tempdir().unwrap();
            let (via_run, via_pipeline) = (tmp.path().join("run"), tmp.path().join("pipeline"));
            let flags: Vec<String> = flags.iter().map(|f| f.to_string()).collect();
            let status = Command::new(&bin)
                .arg("run")
                .arg(&clip)
                .args(&flags)
                .arg("-o")
                .arg(&via_run)
                .stdout(std::process::Stdio::null())
                .status()
                .unwrap();
            assert!(status.success(), "{flags:?}");
            pipeline(&clip, &via_pipeline, &flags).unwrap();
            let mut compared = 0;
            for entry in std::fs::read_dir(&via_run).unwrap() {
                let name = entry.unwrap().file_name().to_string_lossy().into_owned();
                if name.starts_with("report.") {
                    continue;
                }
                let a = std::fs::read(via_run.join(&name)).unwrap();
                let b = std::fs::read(via_pipeline.join(&name))
                    .unwrap_or_else(|e| panic!("{flags:?}: the pipeline has no {name}: {e}"));
                assert!(a == b, "{flags:?}: {name} differs");
                compared += 1;
            }
            assert!(compared >= 8, "{flags:?}: {compared} files");
        }
    }
}
