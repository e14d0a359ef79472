//! The memory budget (`--max-memory` or the default) and the threads: every stage's own
//! `peak_bytes` checked against it before the stage runs.

use super::*;

/// A limit of the process or the machine (threads that cannot start, address space that
/// cannot be had): exit 1, not a bad input.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ResourceError(pub String);

/// Builds the worker pool every parallel stage runs on, once, before any of them: with
/// `--threads`, else `RAYON_NUM_THREADS`, else one per core; either request capped at 4 per
/// core. A pool that cannot start (`ulimit -u`, `ulimit -v` too small for the threads'
/// stacks) is a [`ResourceError`] naming the limit, not rayon's panic at first use.
pub fn set_threads(threads: Option<usize>) -> Result<()> {
    let from_env = std::env::var("RAYON_NUM_THREADS").ok();
    let (requested, flag) = match (threads, from_env.as_deref().map(str::trim)) {
        (Some(0), _) => bail!("--threads must be at least 1"),
        (Some(t), _) => (t, "--threads"),
        (None, Some(v)) => match v.parse::<usize>() {
            Ok(t) if t > 0 => (t, "RAYON_NUM_THREADS"),
            Ok(_) => (0, ""),
            Err(_) => bail!(
                "RAYON_NUM_THREADS={v} is not a thread count: give a whole number of at least \
                 1, or unset it"
            ),
        },
        (None, None) => (0, ""),
    };
    let cap = crate::safe_io::thread_cap();
    let threads = if requested == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else if requested > cap {
        warn!("note: {flag} {requested} capped at {cap} (4 per core)");
        cap
    } else {
        requested
    };
    rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().map_err(|e| {
        ResourceError(format!(
            "cannot start {threads} worker thread{}: {e}{}",
            if threads == 1 { "" } else { "s" },
            limits_hint()
        ))
        .into()
    })
}

/// The process limits that stop threads from starting, as a clause for a message: the
/// processes per user (`ulimit -u`) and the address space (`ulimit -v`) when they are set.
pub(crate) fn limits_hint() -> String {
    let Ok(limits) = std::fs::read_to_string("/proc/self/limits") else { return String::new() };
    let soft = |name: &str| -> Option<String> {
        let line = limits.lines().find(|l| l.starts_with(name))?;
        let value = line[name.len()..].split_whitespace().next()?;
        (value != "unlimited").then(|| value.to_owned())
    };
    let mut parts = Vec::new();
    if let Some(v) = soft("Max processes") {
        parts.push(format!("processes per user limited to {v} (ulimit -u)"));
    }
    if let Some(v) = soft("Max address space") {
        let kib = v.parse::<u64>().map_or(v.clone(), |b| (b / 1024).to_string());
        parts.push(format!("address space limited to {kib} KiB (ulimit -v)"));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!(" ({}); raise the limit, or give fewer --threads", parts.join(", "))
    }
}

// ---------- settings from arguments (validated before any work) ----------

/// Worker threads the parallel stages run on: each may hold a matrix product's scratch.
pub(crate) fn threads() -> usize {
    rayon::current_num_threads()
}

/// Half of the physical memory (MemTotal of /proc/meminfo, or 8 GiB where that cannot be
/// read), and under an address-space limit (`ulimit -v`) no more than 7/8 of what the
/// limit leaves: the process's own mappings (code, thread stacks, allocator arenas) count
/// against that limit too, so a budget of all of it would still abort in the allocator.
pub(crate) fn default_memory_budget() -> u64 {
    let half_ram = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find_map(|l| l.strip_prefix("MemTotal:"))?;
            line.trim().strip_suffix("kB")?.trim().parse::<u64>().ok()
        })
        .map_or(8 << 30, |kb| kb.saturating_mul(1024) / 2);
    half_ram.min(address_space_left().map_or(u64::MAX, |left| left / 8 * 7))
}

/// Bytes of address space left under the soft `RLIMIT_AS` (from /proc/self/limits), minus
/// what is mapped already (VmSize of /proc/self/status); None without a limit.
pub(crate) fn address_space_left() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    let soft: u64 = line.split_whitespace().nth(3)?.parse().ok()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmSize:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    Some(soft.saturating_sub(kb.saturating_mul(1024)))
}

/// Fails before a stage allocates `need` bytes that would not fit the budget, rather than
/// letting the allocator abort the process (or the machine swap). `subject` says what the
/// stage works on ("1000 frames", "path.art's 10000000 frames"), `what` which buffers the
/// bytes are.
pub(crate) fn check_bytes(
    stage: &str,
    subject: &str,
    need: u128,
    what: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let budget = memory_budget(o);
    if need > u128::from(budget) {
        // When the address-space limit is what bounds the budget, --max-memory cannot help.
        if address_space_left().is_some_and(|left| left / 8 * 7 <= budget) {
            bail!(
                "{stage} on {subject} needs about {need} bytes ({what}) but the memory budget is \
                 {budget} bytes, all that the address-space limit (ulimit -v{}) leaves: raise \
                 that limit with `ulimit -v`, or use fewer frames (--every N when parsing, or a \
                 shorter clip)",
                limit_kib().map(|k| format!(" {k}")).unwrap_or_default()
            );
        }
        bail!(
            "{stage} on {subject} needs about {need} bytes ({what}) but the memory budget is \
             {budget} bytes: raise it with --max-memory (bytes, or 4G, 512M), or use fewer frames (--every N \
             when parsing, or a shorter clip)"
        );
    }
    Ok(())
}

/// The soft address-space limit in KiB, as `ulimit -v` shows it; None without one.
fn limit_kib() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    line.split_whitespace().nth(3)?.parse::<u64>().ok().map(|b| b / 1024)
}

/// `--max-memory`, or the default budget; never more than 7/8 of what an address-space
/// limit (`ulimit -v`) leaves, since past it the allocator aborts the process (leaving its
/// staging folder and lock) instead of failing a check.
pub(crate) fn memory_budget(o: &MemoryOpts) -> u64 {
    match o.max_memory {
        Some(m) => m.min(address_space_left().map_or(u64::MAX, |left| left / 8 * 7)),
        None => default_memory_budget(),
    }
}

/// The motion-graph planner on `motion` and `graph`, beside `held` bytes the caller keeps
/// (a run's distances and geodesics); returns what is left of the budget for the planner's
/// exact-length tables, which it checks itself once it knows its decision frames.
pub(crate) fn check_sequence_memory(
    motion: &Motion,
    graph: &Graph,
    held: u128,
    source: &str,
    o: &MemoryOpts,
) -> Result<u128> {
    let need = reseq_sequence::motion_graph::peak_bytes(motion, graph, threads()) + held;
    let n = motion.frames;
    let what = if held > 0 {
        format!("the features, candidates and transitions of {n} frames, beside {held} bytes of the run's matrices")
    } else {
        format!("the features, candidates and transitions of {n} frames")
    };
    check_bytes("the sequence stage", &format!("{source}'s {n} frames"), need, &what, o)?;
    Ok(u128::from(memory_budget(o)) - need)
}

/// The metric stage: the matrix (or the lists), and the products' scratch on every thread.
pub(crate) fn check_metric_memory(n: usize, dim: usize, keep: Keep, o: &MemoryOpts) -> Result<()> {
    let k = match keep {
        Keep::Nearest(k) => Some(k),
        _ => None,
    };
    let need = reseq_metric::peak_bytes(n, dim, k, threads());
    let what = match k {
        Some(k) => format!("the {k} nearest of {n} frames, with the products' scratch"),
        None => format!("a {n} x {n} matrix, with the products' scratch"),
    };
    check_bytes("the metric stage", &format!("{n} frames"), need, &what, o)
}

/// The geodesic stage on `n` nodes (`landmarks` rows, or all pairs).
/// `source` names the graph artifact that implies the node count.
pub(crate) fn check_geodesic_memory(
    n: usize,
    landmarks: Option<usize>,
    source: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let need = reseq_geodesic::peak_bytes(n, landmarks, threads());
    let rows = landmarks.map_or(n, |l| l.min(n));
    let what = format!("a {rows} x {n} matrix and the searches' heaps");
    check_bytes("the geodesic stage", &format!("{source}'s {n} nodes"), need, &what, o)
}

/// The mds stage on `n` nodes (`landmarks` rows, or the whole matrix).
/// `source` names the geodesics artifact that implies the node count.
pub(crate) fn check_mds_memory(
    n: usize,
    landmarks: Option<usize>,
    source: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let need = reseq_mds::peak_bytes(n, landmarks, threads());
    let rows = landmarks.map_or(n, |l| l.min(n));
    let what = format!("the {rows} x {n} geodesics, B, the eigenvectors and their scratch");
    check_bytes("the mds stage", &format!("{source}'s {n} nodes"), need, &what, o)
}

/// Postprocess on a path of `frames` frames (`path` names the artifact that implies them).
pub(crate) fn check_postprocess_memory(
    motion: &Motion,
    frames: usize,
    path: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let need = reseq_postprocess::peak_bytes(motion, frames);
    let what = format!("the output clip of {frames} frames and its computed poses");
    check_bytes("the postprocess stage", &format!("{path}'s {frames} frames"), need, &what, o)
}

/// The BVH text of `frames` of `motion` (`source` names the artifact that implies them):
/// twice its exact length, as the text grows by doubling.
pub(crate) fn check_bvh_memory(
    motion: &Motion,
    frames: &[usize],
    source: &str,
    o: &MemoryOpts,
) -> Result<()> {
    let text = reseq_mocap::bvh_bytes(motion, frames);
    let what = format!("BVH text of {text} bytes, held up to twice while it grows");
    let subject = format!("{source}'s {} frames", frames.len());
    check_bytes("write-bvh", &subject, 2 * text, &what, o)
}

// ---------- the stages ----------

/// The memory `run` needs, checked before the first dense stage: the metric stage's peak
/// (its distances stay until the end, and the products' scratch stays with each thread),
/// then the larger of the geodesic and the mds stages' peaks (MDS's counts the geodesics).
/// The node count after --keep-largest is not known yet; the frame count bounds it.
pub(crate) fn check_run_memory(
    frames: usize,
    dim: usize,
    keep: Keep,
    landmarks: Option<usize>,
    memory: &MemoryOpts,
) -> Result<()> {
    let t = threads();
    let (k, distance_what) = match keep {
        Keep::Nearest(k) => {
            let k = k.min(frames.saturating_sub(1));
            (Some(k), format!("the {k} nearest of {frames} frames"))
        }
        _ => (None, format!("a {frames} x {frames} distance matrix")),
    };
    let landmarks = match landmarks {
        Some(l) if l > frames => {
            bail!("--landmarks {l} is more than the {frames} frames of the motion")
        }
        l => l,
    };
    let later = reseq_geodesic::peak_bytes(frames, landmarks, t)
        .max(reseq_mds::peak_bytes(frames, landmarks, t));
    let need = reseq_metric::peak_bytes(frames, dim, k, t) + later;
    let what = match landmarks {
        Some(l) => format!(
            "{distance_what}, and about 3 of {l} x {frames} for landmark geodesics and MDS, with \
             the products' scratch"
        ),
        None => format!(
            "{distance_what}, and 3 of {frames} x {frames} for the geodesics and MDS, with the \
             products' scratch"
        ),
    };
    check_bytes("`reseq run`", &format!("{frames} frames"), need, &what, memory).map_err(|e| {
        let mut hint = String::new();
        if keep == Keep::All {
            hint.push_str(" Keep only each frame's nearest frames with --neighbours K.");
        }
        if landmarks.is_none() {
            hint.push_str(" Landmark Isomap (--landmarks L) needs L x n, not n x n.");
        }
        anyhow!("{e}.{hint}")
    })
}
