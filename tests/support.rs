//! Helpers for the cross-crate tests: finding the shared clips, chaining the stages through
//! encoded artifacts, and checking written BVH against METHOD section 10.
#![allow(clippy::unwrap_used)]

use reseq_artifacts::{self as artifacts, Payload};
use std::path::PathBuf;

/// `../shared/mocap` from the repository root, or `None` (with a message) when it is missing.
/// With `RESEQ_REQUIRE_SHARED` set (CI sets it) a missing folder is a failure.
pub fn shared_mocap() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/mocap"));
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("RESEQ_REQUIRE_SHARED").is_some() {
        panic!("{} is missing and RESEQ_REQUIRE_SHARED is set", dir.display());
    }
    eprintln!("SKIP: ../shared/mocap not found (set RESEQ_REQUIRE_SHARED=1 to make this an error)");
    None
}

/// Encodes and decodes a payload as an artifact, as a stage boundary does.
pub fn through_artifact<P: Payload + PartialEq + std::fmt::Debug>(
    header: artifacts::Header,
    p: P,
) -> P {
    let (bytes, _) = artifacts::encode(&header, &p).unwrap();
    let (_, back, _) = artifacts::decode::<P>(&bytes).unwrap();
    assert_eq!(back, p, "{} artifact does not round-trip", P::KIND);
    back
}

/// Settings of one end-to-end run (the paper's method: these are the reproduction's
/// end-to-end checks), given to `reseq run`'s chain as its flags.
#[derive(Clone, Copy, Debug)]
pub struct RunSettings {
    pub method: artifacts::Method,
    pub metric: artifacts::Metric,
    pub global: artifacts::GlobalDof,
    pub start: usize,
    pub end: usize,
    pub min_frames: Option<usize>,
}

pub struct RunOutput {
    pub motion: artifacts::Motion,
    pub graph: artifacts::Graph,
    pub embedding: artifacts::Embedding,
    pub path: artifacts::Path,
    pub bvh: String,
}

/// Runs `reseq run`'s own chain in memory ([`reseq_cli::chain::run`]) on `clips` with `s`
/// as flags; the graph, embedding and path also pass through their artifact encoding.
pub fn run_stages(clips: &[PathBuf], s: RunSettings) -> RunOutput {
    let (start, end) = (s.start.to_string(), s.end.to_string());
    let (method, metric, global) =
        (s.method.to_string(), s.metric.to_string(), s.global.to_string());
    let frames = s.min_frames.map(|f| f.to_string());
    let mut flags: Vec<&str> = clips.iter().map(|c| c.to_str().unwrap()).collect();
    flags.extend(["--paper", "--method", &method, "--metric", &metric, "--global", &global]);
    flags.extend(["--start", &start, "--end", &end, "-o", "unused"]);
    if let Some(frames) = &frames {
        flags.extend(["--frames", frames]);
    }
    let (settings, _) = reseq_cli::chain::settings_from_flags(&flags).unwrap();
    let chain = reseq_cli::chain::run(&reseq_cli::Source::Files(clips.to_vec()), settings).unwrap();
    RunOutput {
        graph: through_artifact(chain.graph.header.clone(), chain.graph.payload.clone()),
        embedding: through_artifact(
            chain.embedding.header.clone(),
            chain.embedding.payload.clone(),
        ),
        path: through_artifact(chain.tail.path.header.clone(), chain.tail.path.payload.clone()),
        motion: chain.motion.payload,
        bvh: chain.tail.bvh,
    }
}

/// Checks the rules of METHOD section 10 that can be seen in the text; a motion value has an
/// exponent only when the source's text used them (`exponents`) and that form is shorter.
pub fn assert_section_10(text: &str, expected_frames: usize, exponents: bool) {
    assert!(text.starts_with("HIERARCHY\n"), "first line must be HIERARCHY alone");
    assert!(text.ends_with('\n') && !text.contains('\r'), "\\n endings and a final newline");
    assert_eq!(text.matches("ROOT ").count(), 1, "exactly one ROOT");
    let mut names = std::collections::BTreeSet::new();
    let mut in_motion = false;
    let mut frames_header = None;
    let mut motion_lines = 0;
    for (no, line) in text.lines().enumerate() {
        assert!(!line.ends_with(' ') && !line.ends_with('\t'), "line {}: trailing space", no + 1);
        let t = line.trim();
        if in_motion {
            if let Some(n) = t.strip_prefix("Frames:") {
                frames_header = Some(n.trim().parse::<usize>().unwrap());
            } else if t.starts_with("Frame Time:") {
            } else {
                motion_lines += 1;
                for v in t.split(' ') {
                    assert!(!v.contains("NaN") && !v.contains("inf"), "line {}: {v}", no + 1);
                    let x = v.parse::<f64>().unwrap();
                    assert!(x.is_finite());
                    if v.contains(['e', 'E']) {
                        assert!(exponents, "line {}: {v} from a source without exponents", no + 1);
                        assert!(v.len() < format!("{x}").len(), "line {}: {v}", no + 1);
                    }
                }
            }
            continue;
        }
        if t == "MOTION" {
            in_motion = true;
            continue;
        }
        let word = t.split_whitespace().next().unwrap_or("");
        match word {
            "ROOT" | "JOINT" => {
                let name = t.split_whitespace().nth(1).expect("joint name");
                assert!(name.is_ascii(), "line {}: non-ASCII name", no + 1);
                assert!(names.insert(name.to_string()), "line {}: duplicate joint {name}", no + 1);
            }
            "CHANNELS" => {
                let parts: Vec<&str> = t.split_whitespace().collect();
                let n: usize = parts[1].parse().unwrap();
                assert_eq!(parts.len() - 2, n, "line {}: CHANNELS count", no + 1);
            }
            "End" => assert_eq!(t, "End Site", "line {}", no + 1),
            "OFFSET" => assert_eq!(t.split_whitespace().count(), 4, "line {}", no + 1),
            "{" | "}" => assert_eq!(t.len(), 1, "line {}: brace not alone", no + 1),
            "HIERARCHY" => {}
            other => panic!("line {}: unexpected `{other}`", no + 1),
        }
    }
    assert_eq!(frames_header, Some(motion_lines), "Frames: must equal the motion lines");
    assert_eq!(motion_lines, expected_frames);
}
