//! `cargo xtask fuzz --seconds N`: run each fuzz target in `fuzz/` for N seconds, one after
//! the other, and fail if any of them crashed.
//!
//! The fuzzer is cargo-fuzz (libFuzzer, coverage guided) with AddressSanitizer, on the stable
//! toolchain. cargo-fuzz passes nightly-only rustc flags (`-Zsanitizer=address`); stable
//! rustc accepts them with `RUSTC_BOOTSTRAP=1`, and stable's rust-std ships the ASan runtime,
//! so no nightly toolchain is needed. What this task runs, per target, from the repo root:
//!
//! ```text
//! RUSTC_BOOTSTRAP=1 cargo fuzz run --fuzz-dir fuzz -a TARGET fuzz/corpus/TARGET -- \
//!     -max_total_time=N -max_len=16384 -timeout=10 -rss_limit_mb=2048 \
//!     -malloc_limit_mb=512 -print_final_stats=1
//! ```
//!
//! `-a` builds with debug assertions and overflow checks. A crash leaves its input in
//! `fuzz/artifacts/TARGET/`; replay it with `RUSTC_BOOTSTRAP=1 cargo fuzz run --fuzz-dir fuzz
//! -a TARGET FILE`, then fix the bug and commit the input under `fixtures/bad/fuzz_*`, where
//! the bad-input tests run it. cargo-fuzz itself: `cargo install cargo-fuzz --locked`.
//!
//! The seed corpus is written into `fuzz/corpus/TARGET/` (gitignored) before every run: for
//! `bvh_reader` the files of `fixtures/bad/*.bvh` and the clips `fixtures/*.bvh` cut to a
//! few frames; for `cli_args` the byte strings of the cases of issue 25 (see `args_seeds`:
//! an output that is the input, numbers at their limits); for `asf_amc_reader` CMU's 16.asf with the first frames of 16_15.amc and every
//! malformed ASF/AMC of `fixtures/bad` with a valid partner; for `artifact_decoder`
//! `fixtures/bad/*.art` and one small valid artifact of
//! every kind; for `stage_chain` a few fixed setting and value bytes (see `chain_seeds`). What libFuzzer adds to the corpus stays for the next run.
//!
//! `RESEQ_FUZZ_STRICT_BACKEND=1` in the environment makes `bvh_reader` also count a clip the
//! validator accepts but bvh_anim reads differently as a crash (see fuzz/README.md).

use anyhow::{bail, Context, Result};
use reseq_artifacts::{
    self as artifacts, Channel, Distances, Embedding, Geodesics, GlobalDof, Graph, Header, Joint,
    Method, Metric, Motion, Neighbours, Path as FramePath, Skeleton, Tangent,
};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const TARGETS: [&str; 5] =
    ["bvh_reader", "artifact_decoder", "asf_amc_reader", "stage_chain", "cli_args"];

/// libFuzzer flags besides the run time: inputs up to 16 KiB; an input that runs 10 s is a
/// hang, an allocation over 512 MiB from inputs that small is a hostile-size bug.
const LIBFUZZER_FLAGS: [&str; 5] = [
    "-max_len=16384",
    "-timeout=10",
    "-rss_limit_mb=2048",
    "-malloc_limit_mb=512",
    "-print_final_stats=1",
];

struct Outcome {
    target: &'static str,
    executions: Option<u64>,
    /// Inputs libFuzzer saved as crash, timeout, out-of-memory or leak.
    crashes: Vec<String>,
    log: PathBuf,
}

pub fn run(root: &Path, seconds: u64) -> Result<()> {
    if seconds == 0 {
        bail!("--seconds must be at least 1");
    }
    let fuzz_dir = root.join("fuzz");
    let installed = Command::new("cargo")
        .args(["fuzz", "--version"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !installed {
        bail!("cargo-fuzz is not installed: run `cargo install cargo-fuzz --locked` first");
    }
    write_seeds(root, &fuzz_dir)?;

    println!("building the fuzz targets (cargo fuzz build, AddressSanitizer, debug assertions)");
    let status = cargo_fuzz(root)
        .args(["build", "--fuzz-dir"])
        .arg(&fuzz_dir)
        .arg("-a")
        .status()
        .context("running cargo fuzz build")?;
    if !status.success() {
        bail!("cargo fuzz build failed ({status})");
    }

    let logs = fuzz_dir.join("logs");
    std::fs::create_dir_all(&logs)?;
    let mut outcomes = Vec::new();
    for target in TARGETS {
        println!("fuzzing {target} for {seconds} s");
        outcomes.push(run_target(root, &fuzz_dir, &logs, target, seconds)?);
    }

    println!("\n{:<18} {:>8} {:>12} {:>8}", "target", "seconds", "executions", "crashes");
    for o in &outcomes {
        let execs = o.executions.map_or_else(|| "?".to_owned(), |e| e.to_string());
        println!("{:<18} {seconds:>8} {execs:>12} {:>8}", o.target, o.crashes.len());
    }
    let crashed: Vec<String> = outcomes
        .iter()
        .filter(|o| !o.crashes.is_empty())
        .map(|o| format!("{}: {} (log {})", o.target, o.crashes.join(", "), o.log.display()))
        .collect();
    if !crashed.is_empty() {
        bail!(
            "the fuzzer found crashes:\n  {}\nreplay one with `RUSTC_BOOTSTRAP=1 cargo fuzz run \
             --fuzz-dir fuzz -a TARGET FILE`; once fixed, add the input to fixtures/bad/ as \
             fuzz_<what-is-wrong>.bvh or .art",
            crashed.join("\n  ")
        );
    }
    Ok(())
}

/// `cargo` with the environment cargo-fuzz needs on a stable toolchain.
fn cargo_fuzz(root: &Path) -> Command {
    let mut cmd = Command::new("cargo");
    cmd.arg("fuzz").current_dir(root).env("RUSTC_BOOTSTRAP", "1");
    cmd
}

fn run_target(
    root: &Path,
    fuzz_dir: &Path,
    logs: &Path,
    target: &'static str,
    seconds: u64,
) -> Result<Outcome> {
    let log = logs.join(format!("{target}.log"));
    let out = File::create(&log).with_context(|| format!("creating {}", log.display()))?;
    let err = out.try_clone()?;
    let status = cargo_fuzz(root)
        .args(["run", "--fuzz-dir"])
        .arg(fuzz_dir)
        .args(["-a", target])
        .arg(fuzz_dir.join("corpus").join(target))
        .arg("--")
        .arg(format!("-max_total_time={seconds}"))
        .args(LIBFUZZER_FLAGS)
        .stdout(out)
        .stderr(err)
        .status()
        .context("running cargo fuzz run")?;
    let text =
        std::fs::read_to_string(&log).with_context(|| format!("reading {}", log.display()))?;
    let outcome = Outcome {
        target,
        executions: executions(&text),
        crashes: crash_files(&text, &fuzz_dir.join("artifacts").join(target)),
        log,
    };
    if !status.success() && outcome.crashes.is_empty() {
        let tail: Vec<&str> = text.lines().rev().take(20).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        bail!(
            "cargo fuzz run {target} failed ({status}) without saving a crash; end of {}:\n{}",
            outcome.log.display(),
            tail.join("\n")
        );
    }
    Ok(outcome)
}

/// The executions count from libFuzzer's final statistics (`-print_final_stats=1`), or
/// failing that from its `Done N runs` line.
fn executions(log: &str) -> Option<u64> {
    let stat = log.lines().rev().find_map(|l| {
        l.strip_prefix("stat::number_of_executed_units:").and_then(|v| v.trim().parse().ok())
    });
    stat.or_else(|| {
        log.lines().rev().find_map(|l| {
            l.strip_prefix("Done ").and_then(|r| r.split_whitespace().next()?.parse().ok())
        })
    })
}

/// Inputs libFuzzer wrote as failures (`Test unit written to PATH`), slow units excepted.
fn crash_files(log: &str, artifact_dir: &Path) -> Vec<String> {
    let mut files: Vec<String> = log
        .lines()
        .filter_map(|l| l.split_once("Test unit written to ").map(|(_, p)| p.trim()))
        .filter(|p| {
            !Path::new(p).file_name().is_some_and(|n| n.to_string_lossy().starts_with("slow-unit-"))
        })
        .map(|p| {
            // libFuzzer prints the path relative to cargo-fuzz's working directory.
            let path = Path::new(p);
            match path.file_name() {
                Some(n) if !path.exists() => artifact_dir.join(n).display().to_string(),
                _ => p.to_owned(),
            }
        })
        .collect();
    files.dedup();
    files
}

/// Writes the seed corpus of every target (same names each time, so re-runs overwrite).
fn write_seeds(root: &Path, fuzz_dir: &Path) -> Result<()> {
    let corpus = fuzz_dir.join("corpus");
    let bvh_dir = corpus.join("bvh_reader");
    let art_dir = corpus.join("artifact_decoder");
    let amc_dir = corpus.join("asf_amc_reader");
    let chain_dir = corpus.join("stage_chain");
    std::fs::create_dir_all(&chain_dir)?;
    let args_dir = corpus.join("cli_args");
    std::fs::create_dir_all(&args_dir)?;
    std::fs::create_dir_all(&bvh_dir)?;
    std::fs::create_dir_all(&art_dir)?;
    std::fs::create_dir_all(&amc_dir)?;
    let write = |dir: &Path, name: String, bytes: &[u8]| -> Result<()> {
        let path = dir.join(format!("seed-{name}"));
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))
    };

    for (name, bytes) in chain_seeds() {
        write(&chain_dir, name, &bytes)?;
    }
    for (name, bytes) in args_seeds() {
        write(&args_dir, name.to_owned(), &bytes)?;
    }

    let fixtures = root.join("fixtures");
    for path in sorted_files(&fixtures, "bvh")? {
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        write(&bvh_dir, file_name(&path), cut_to_frames(&text, 4).as_bytes())?;
    }
    // One real CMU clip, when the shared clips are there (their skeleton differs).
    let cmu = root.join("../shared/mocap/cmu/bvh");
    if let Some(path) = sorted_files(&cmu, "bvh").unwrap_or_default().first() {
        let text = String::from_utf8_lossy(&std::fs::read(path)?).into_owned();
        write(&bvh_dir, file_name(path), cut_to_frames(&text, 4).as_bytes())?;
    }
    let bad = fixtures.join("bad");
    for path in sorted_files(&bad, "bvh")? {
        write(&bvh_dir, file_name(&path), &std::fs::read(&path)?)?;
    }
    for path in sorted_files(&bad, "art")? {
        write(&art_dir, file_name(&path), &std::fs::read(&path)?)?;
    }
    for (name, bytes) in valid_artifacts()? {
        write(&art_dir, format!("valid_{name}.art"), &bytes)?;
    }
    // ASF, NUL, AMC: the real subject-16 skeleton with its first frames, and every malformed
    // ASF or AMC of fixtures/bad paired with a valid partner.
    let asf_amc = root.join("../shared/mocap/cmu/asf-amc");
    if let (Ok(asf), Ok(amc)) =
        (std::fs::read(asf_amc.join("16.asf")), std::fs::read(asf_amc.join("16_15.amc")))
    {
        let short_amc = first_amc_frames(&amc, 3);
        write(&amc_dir, "16_16_15.asfamc".into(), &[&asf[..], &[0], &short_amc[..]].concat())?;
        for path in sorted_files(&bad, "asf")? {
            let bad_asf = std::fs::read(&path)?;
            write(&amc_dir, file_name(&path), &[&bad_asf[..], &[0], &short_amc[..]].concat())?;
        }
        for path in sorted_files(&bad, "amc")? {
            let bad_amc = std::fs::read(&path)?;
            write(&amc_dir, file_name(&path), &[&asf[..], &[0], &bad_amc[..]].concat())?;
        }
    }
    Ok(())
}

/// Seeds of `stage_chain`: 8 setting bytes (frames, joints, channel masks, which artifact
/// is forged, metric and graph flags, k, landmarks, dims and playback; see the target),
/// then value bytes from a fixed sequence. One seed per playback, with 1-, 2- and
/// 3-channel joints, L2 and Lee, matrix and neighbour lists, landmarks or not.
fn chain_seeds() -> Vec<(String, Vec<u8>)> {
    let settings: [[u8; 8]; 4] = [
        [30, 3, 0b1111_1100, 7, 0, 4, 0, 0b0000_0000],
        [38, 3, 0b0110_0100, 7, 2, 3, 5, 0b0100_0010],
        [25, 2, 0b0000_1000, 7, 4, 0x85, 0, 0b1001_1001],
        [39, 3, 0b1110_1000, 7, 16, 6, 9, 0b1100_0100],
    ];
    settings
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let values = (0..400u32).map(|v| ((v * 37 + i as u32 * 11) % 61) as u8);
            (format!("chain-{i}"), s.iter().copied().chain(values).collect())
        })
        .collect()
}

/// Seeds of `cli_args` (`reseq_cli::edges::argv_from_bytes`: a command byte, then pairs of a
/// kind byte, 0-1 flag, 2 number, 3 word, 4 sandbox path, and a pick byte): issue 25's cases.
fn args_seeds() -> Vec<(&'static str, Vec<u8>)> {
    vec![
        // parse walk.bvh -o walk.bvh (through the link, the hard link, ./walk.bvh).
        ("parse-onto-input", vec![1, 4, 0, 0, 21, 4, 0]),
        ("parse-onto-link", vec![1, 4, 0, 0, 21, 4, 1]),
        ("parse-onto-hard-link", vec![1, 4, 0, 0, 21, 4, 2]),
        // run out/resequenced.bvh -o out/../out.
        ("run-into-own-folder", vec![0, 4, 6, 0, 21, 4, 9, 0, 0, 2, 0, 0, 1, 2, 4]),
        // render walk.bvh -o new.gif --sheet new.gif.
        ("render-twice", vec![2, 4, 0, 0, 21, 4, 8, 0, 20, 4, 8]),
        // run walk.bvh --start 0 --end 100 with --threshold 1e-300, --penalty 1e308,
        // --seconds 1e300, --frames 18446744073709551616.
        ("threshold-tiny", vec![0, 4, 0, 0, 0, 2, 0, 0, 1, 2, 4, 0, 5, 2, 6, 0, 21, 4, 7]),
        ("penalty-huge", vec![0, 4, 0, 0, 0, 2, 0, 0, 1, 2, 4, 0, 6, 2, 7, 0, 21, 4, 7]),
        ("seconds-huge", vec![0, 4, 0, 0, 0, 2, 0, 0, 1, 2, 4, 0, 3, 2, 18, 0, 21, 4, 7]),
        ("frames-past-u64", vec![0, 4, 0, 0, 0, 2, 0, 0, 1, 2, 4, 0, 2, 2, 15, 0, 21, 4, 7]),
    ]
}

/// The header of an AMC file and its first `keep` frames (frame records start with a line
/// that is just the frame number).
fn first_amc_frames(amc: &[u8], keep: usize) -> Vec<u8> {
    let text = String::from_utf8_lossy(amc);
    let mut out = String::new();
    let mut seen = 0;
    for line in text.lines() {
        if line.trim().parse::<u64>().is_ok() {
            seen += 1;
            if seen > keep {
                break;
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    out.into_bytes()
}

fn file_name(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

fn sorted_files(dir: &Path, ext: &str) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    Ok(files)
}

/// A clip cut to its first `keep` frames (fixture clips are too long to fuzz quickly).
fn cut_to_frames(text: &str, keep: usize) -> String {
    let Some(at) = text.find("\nMOTION") else { return text.to_owned() };
    let (hierarchy, motion) = text.split_at(at + 1);
    let mut lines = motion.lines();
    let mut out = hierarchy.to_owned();
    for _ in 0..3 {
        // MOTION, Frames:, Frame Time:
        if let Some(l) = lines.next() {
            if l.starts_with("Frames:") {
                out.push_str(&format!("Frames: {keep}\n"));
            } else {
                out.push_str(l);
                out.push('\n');
            }
        }
    }
    for l in lines.take(keep) {
        out.push_str(l);
        out.push('\n');
    }
    out
}

/// One small valid artifact of every kind, for the decoder's seeds.
fn valid_artifacts() -> Result<Vec<(&'static str, Vec<u8>)>> {
    fn enc<P: artifacts::Payload>(p: &P) -> Result<(&'static str, Vec<u8>)> {
        let header = Header::new(P::KIND, "xtask-fuzz", "0").setting("seed", 1);
        let (bytes, _) = artifacts::encode(&header, p)?;
        Ok((P::KIND.name(), bytes))
    }
    let frames = 2;
    let motion = Motion {
        sources: vec!["seed.bvh".into()],
        skeleton: Skeleton {
            joints: vec![
                Joint {
                    name: "hip".into(),
                    parent: None,
                    offset: [0.0; 3],
                    channels: vec![
                        Channel::Xposition,
                        Channel::Yposition,
                        Channel::Zposition,
                        Channel::Zrotation,
                        Channel::Xrotation,
                        Channel::Yrotation,
                    ],
                    end_site: None,
                },
                Joint {
                    name: "knee".into(),
                    parent: Some(0),
                    offset: [0.0, -4.0, 0.0],
                    channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
                    end_site: Some([0.0, -5.0, 1.0]),
                },
            ],
        },
        frame_time: 0.01,
        frames,
        channels: (0..frames * 9).map(|i| i as f64 * 0.5).collect(),
        value_text: Default::default(),
        rotations: vec![[1.0, 0.0, 0.0, 0.0]; frames * 2],
        root_positions: vec![[0.0, 1.0, 2.0], [4.5, 5.0, 5.5]],
        height: 9.0,
        clip_starts: vec![0],
        source_frames: vec![0, 1],
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    };
    let d = vec![0.0, 1.5, 1.5, 0.0];
    Ok(vec![
        enc(&motion)?,
        enc(&Tangent {
            frames: 2,
            dim: 3,
            values: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
            global: GlobalDof::Exclude,
        })?,
        enc(&Distances {
            frames: 2,
            values: d.clone(),
            metric: Metric::Lee,
            global: GlobalDof::Include,
            frame_time: 0.01,
            clip_starts: vec![0],
        })?,
        enc(&Graph {
            frames: vec![0, 1],
            row_offsets: vec![0, 1, 2],
            neighbours: vec![1, 0],
            weights: vec![1.5, 1.5],
            method: Method::StIsomap,
            variant: Some(artifacts::StVariant::Jenkins),
            k: 1,
            min_k: 1,
            components: 1,
            total_frames: 2,
            tvwin: 1,
            frame_time: 0.01,
            clip_starts: vec![0],
        })?,
        enc(&Geodesics { frames: vec![0, 1], values: d, sources: None })?,
        enc(&Embedding {
            frames: vec![0, 1],
            dims: 1,
            coords: vec![-0.75, 0.75],
            eigenvalues: vec![1.125],
            residual_variance: vec![0.0],
            elbow: 1,
        })?,
        enc(&FramePath {
            frames: vec![0, 1, 0],
            waypoints: vec![0, 0],
            cost: 3.0,
            jumps: 1,
            total_frames: 2,
            notes: vec![],
        })?,
        enc(&Neighbours {
            frames: 2,
            k: 1,
            indices: vec![1, 0],
            distances: vec![1.5, 1.5],
            successor: vec![1.5, 0.0],
            metric: Metric::L2,
            global: GlobalDof::Exclude,
            frame_time: 0.01,
            clip_starts: vec![0],
        })?,
    ])
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use reseq_artifacts::ArtifactKind;

    #[test]
    fn parses_libfuzzer_output() {
        let log = "#2\tINITED cov: 10\nDone 16199 runs in 21 second(s)\n\
                   stat::number_of_executed_units: 16199\nstat::average_exec_per_sec:     771\n";
        assert_eq!(executions(log), Some(16199));
        assert_eq!(executions("Done 42 runs in 1 second(s)\n"), Some(42));
        assert_eq!(executions("error: could not compile\n"), None);
        let dir = Path::new("/nonexistent/artifacts/t");
        let log = "==1== ERROR: libFuzzer: deadly signal\nartifact_prefix='x/'; Test unit \
                   written to fuzz/artifacts/t/crash-abc\nartifact_prefix='x/'; Test unit \
                   written to fuzz/artifacts/t/slow-unit-def\n";
        assert_eq!(crash_files(log, dir), vec!["/nonexistent/artifacts/t/crash-abc".to_owned()]);
    }

    #[test]
    fn cli_args_seeds_are_the_issue_cases() {
        use reseq_cli::edges::{argv_from_bytes, check_command_line, make_sandbox};
        let dir = tempfile::tempdir().unwrap();
        let clip =
            std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/walk.bvh"))
                .unwrap();
        make_sandbox(dir.path(), &clip).unwrap();
        let d = dir.path().display().to_string();
        for (name, bytes) in args_seeds() {
            let argv = argv_from_bytes(&bytes, dir.path());
            let shown = argv.join(" ").replace(&d, "D");
            let expected = match name {
                "parse-onto-input" => "parse D/walk.bvh --out D/walk.bvh",
                "parse-onto-link" => "parse D/walk.bvh --out D/link.bvh",
                "parse-onto-hard-link" => "parse D/walk.bvh --out D/hard.bvh",
                "run-into-own-folder" => {
                    "run D/out/resequenced.bvh --out D/out/../out --start 0 --end 100"
                }
                "render-twice" => "render D/walk.bvh --out D/new.gif --sheet D/new.gif",
                "threshold-tiny" => {
                    "run D/walk.bvh --start 0 --end 100 --threshold 1e-300 --out D/new.art"
                }
                "penalty-huge" => "run D/walk.bvh --start 0 --end 100 --penalty 1e308 --out D/new.art",
                "seconds-huge" => "run D/walk.bvh --start 0 --end 100 --seconds 1e300 --out D/new.art",
                "frames-past-u64" => {
                    "run D/walk.bvh --start 0 --end 100 --frames 18446744073709551616 --out D/new.art"
                }
                other => panic!("no expectation for seed {other}"),
            };
            assert_eq!(shown, expected, "seed {name}");
            // Every one of them is refused before any work.
            assert!(check_command_line(&argv).is_err(), "seed {name} is accepted");
        }
    }

    #[test]
    fn seeds_are_valid_and_cut() {
        // One of each kind, in ArtifactKind::ALL order, each passing `validate`.
        let all = valid_artifacts().unwrap();
        let kinds: Vec<&str> = all.iter().map(|(n, _)| *n).collect();
        let expected: Vec<&str> = ArtifactKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(kinds, expected);
        let b = |i: usize| &all[i].1[..];
        artifacts::decode::<Motion>(b(0)).unwrap();
        artifacts::decode::<Tangent>(b(1)).unwrap();
        artifacts::decode::<Distances>(b(2)).unwrap();
        artifacts::decode::<Graph>(b(3)).unwrap();
        artifacts::decode::<Geodesics>(b(4)).unwrap();
        artifacts::decode::<Embedding>(b(5)).unwrap();
        artifacts::decode::<FramePath>(b(6)).unwrap();
        artifacts::decode::<Neighbours>(b(7)).unwrap();
        let text = "HIERARCHY\nROOT a\n{\n}\nMOTION\nFrames: 3\nFrame Time: 0.1\n1\n2\n3\n";
        assert_eq!(
            cut_to_frames(text, 2),
            "HIERARCHY\nROOT a\n{\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1\n2\n"
        );
    }
}
