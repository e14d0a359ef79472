//! Issue 25, hostile input and faults round three: no input is ever an output, one run per
//! folder whatever its spelling, settings at their edges, resource faults as failures (not
//! panics), and messages a terminal can show. Each case on `fixtures/walk.bvh` and small
//! requests (`RUN` = `reseq run walk.bvh --start 0 --end 100`), each asserting the exit
//! class, the message and what is left on disk.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_reseq")
}

/// A folder with a copy of walk.bvh in it.
fn with_walk() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let walk = dir.path().join("walk.bvh");
    std::fs::copy(fixture("walk.bvh"), &walk).unwrap();
    (dir, walk)
}

fn walk_bytes() -> Vec<u8> {
    std::fs::read(fixture("walk.bvh")).unwrap()
}

/// `reseq run CLIP --start 0 --end 100 EXTRA -o OUT`, ended if it hangs.
fn run_walk(clip: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", s(clip)];
    // `--start` and `--end` in `extra` replace the defaults.
    for (flag, value) in [("--start", "0"), ("--end", "100")] {
        if !extra.contains(&flag) {
            args.extend([flag, value]);
        }
    }
    args.extend_from_slice(extra);
    args.extend_from_slice(&["-o", s(out)]);
    bounded(Command::new(bin()).args(&args), &args.join(" "))
}

/// Runs `cmd` with its output captured, killing it (and failing) if it has not ended
/// within [`HANG`].
fn bounded(cmd: &mut Command, what: &str) -> Output {
    let child = cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
    finish(child.spawn().unwrap(), what)
}

/// Exit 2, no panic, each of `mention` in the message.
fn refused(o: &Output, mention: &[&str]) {
    status(o, 2, mention);
}

fn status(o: &Output, code: i32, mention: &[&str]) {
    let all = text(o);
    assert_eq!(o.status.code(), Some(code), "expected exit {code}: {all}");
    assert!(!all.contains("panicked"), "panic: {all}");
    for m in mention {
        assert!(all.contains(m), "the message should mention `{m}`: {all}");
    }
}

/// The entries reseq made (staging folders, temporaries, locks) in `dir`.
fn reseq_entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".reseq"))
        .collect()
}

/// Every file of a folder with its bytes, sorted by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    files.sort();
    files
}

fn names(dir: &Path) -> Vec<String> {
    snapshot(dir).into_iter().map(|(n, _)| n).collect()
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.trim_ascii() == b"0")
}

// ---------- 1. no input is ever an output ----------

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let (dir, walk) = with_walk();
    let d = dir.path();
    // parse and render onto the clip, directly and through a hard link.
    let o = reseq(&["parse", s(&walk), "-o", s(&walk)]);
    refused(
        &o,
        &[
            "walk.bvh is the input",
            "reseq would replace the file it reads (the input would be lost); choose another output",
        ],
    );
    let o = reseq(&["render", s(&walk), "-o", s(&walk)]);
    refused(&o, &["-o", "is the input"]);
    let link = d.join("linked.bvh");
    std::fs::hard_link(&walk, &link).unwrap();
    let o = reseq(&["parse", s(&walk), "-o", s(&link)]);
    refused(&o, &["linked.bvh", "is the input", "walk.bvh"]);
    // A relative spelling of the same file.
    let o = Command::new(bin())
        .current_dir(d)
        .args(["parse", "walk.bvh", "-o", "./walk.bvh"])
        .output()
        .unwrap();
    refused(&o, &["is the input"]);
    assert_eq!(std::fs::read(&walk).unwrap(), walk_bytes(), "the clip was changed");

    // export onto the artifact it reads.
    let art = d.join("d.art");
    assert_ok(&reseq(&["parse", s(&walk), "-o", s(&art)]));
    let before = std::fs::read(&art).unwrap();
    let o = reseq(&["export", s(&art), "--format", "csv", "-o", s(&art)]);
    refused(&o, &["d.art is the input"]);
    assert_eq!(std::fs::read(&art).unwrap(), before, "the artifact was changed");

    // A run into the folder its clip is in, under a name the run writes.
    let out = d.join("out");
    std::fs::create_dir(&out).unwrap();
    let inside = out.join("resequenced.bvh");
    std::fs::copy(&walk, &inside).unwrap();
    let o = run_walk(&inside, &out, &[]);
    refused(&o, &["the output folder", "its resequenced.bvh", "is the input"]);
    assert_eq!(names(&out), vec!["resequenced.bvh"]);
    assert_eq!(std::fs::read(&inside).unwrap(), walk_bytes());
    assert!(reseq_entries(d).is_empty(), "{:?}", reseq_entries(d));
    // A clip in the output folder under its own name is no output: that run works.
    let mine = out.join("mine.bvh");
    std::fs::rename(&inside, &mine).unwrap();
    assert_ok(&run_walk(&mine, &out, &[]));
    assert_eq!(std::fs::read(&mine).unwrap(), walk_bytes());
}

#[test]
fn two_outputs_of_one_file_are_refused() {
    let (dir, walk) = with_walk();
    let same = dir.path().join("same.gif");
    let o = reseq(&["render", s(&walk), "-o", s(&same), "--sheet", s(&same)]);
    refused(
        &o,
        &[
            "-o",
            "--sheet",
            "same.gif",
            "are the same file: the second would replace the first; give two different names",
        ],
    );
    assert!(!same.exists());
}

// ---------- 2. a run folder is one transaction ----------

#[test]
fn a_rerun_removes_the_files_the_new_run_does_not_write() {
    let (dir, walk) = with_walk();
    let out = dir.path().join("out");
    assert_ok(&run_walk(&walk, &out, &[]));
    assert!(out.join("output.art").is_file() && out.join("distances.art").is_file());
    // --paper writes no output.art: the old one would be shown as the result.
    assert_ok(&run_walk(&walk, &out, &["--paper"]));
    assert!(!out.join("output.art").exists(), "stale output.art: {:?}", names(&out));
    // Neighbour lists instead of the matrix: the old distances.art goes.
    assert_ok(&run_walk(&walk, &out, &["--neighbours", "20"]));
    let files = names(&out);
    assert!(files.contains(&"neighbours.art".to_owned()), "{files:?}");
    assert!(!files.contains(&"distances.art".to_owned()), "stale distances.art: {files:?}");
    // The user's own file in the folder stays.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    assert_ok(&run_walk(&walk, &out, &[]));
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    assert!(reseq_entries(dir.path()).is_empty() && reseq_entries(&out).is_empty());
}

#[test]
fn a_failed_commit_leaves_the_previous_run_whole_and_names_the_file() {
    let (dir, walk) = with_walk();
    let out = dir.path().join("out");
    assert_ok(&run_walk(&walk, &out, &[]));
    let before = snapshot(&out);
    let immutable = out.join("path.art");
    let set = Command::new("chattr").arg("+i").arg(&immutable).stderr(Stdio::null()).status();
    if !set.is_ok_and(|s| s.success()) {
        eprintln!("SKIPPED: chattr +i is not allowed here (needs CAP_LINUX_IMMUTABLE)");
        return;
    }
    let o = run_walk(&walk, &out, &["--end", "50"]);
    let _ = Command::new("chattr").arg("-i").arg(&immutable).status();
    status(
        &o,
        1,
        &["path.art", "the new run was not installed; the previous run there is as it was"],
    );
    assert_eq!(snapshot(&out), before, "the previous run was changed");
    assert!(reseq_entries(dir.path()).is_empty(), "{:?}", reseq_entries(dir.path()));
}

#[test]
fn one_folder_has_one_lock_whatever_its_spelling() {
    let (dir, walk) = with_walk();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // Hold the lock of `out` as a run would (flock on the lock file beside it)...
    let lock = dir.path().join(".reseq-lock-out");
    let Ok(mut holder) =
        Command::new("flock").arg(&lock).args(["sleep", "30"]).stderr(Stdio::null()).spawn()
    else {
        eprintln!("SKIPPED: no flock(1) here");
        return;
    };
    let t0 = Instant::now();
    while !lock.exists() && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    // ... then a run spelled `-o .` from inside it, and `-o out/../out`, both meet it.
    let dot = Command::new(bin())
        .current_dir(&out)
        .args(["run", s(&walk), "--start", "0", "--end", "100", "-o", "."])
        .output()
        .unwrap();
    let dotdot = out.join("..").join("out");
    let round = run_walk(&walk, &dotdot, &[]);
    // And `-o "$PWD"`: the absolute path, from inside the folder.
    let pwd = Command::new(bin())
        .current_dir(&out)
        .args(["run", s(&walk), "--start", "0", "--end", "100", "-o", s(&out)])
        .output()
        .unwrap();
    let _ = holder.kill();
    let _ = holder.wait();
    for o in [&dot, &round, &pwd] {
        status(o, 1, &["another reseq run is writing", ".reseq-lock-out"]);
    }
    assert!(names(&out).is_empty());
    // Unlocked, `-o .` works and writes the folder itself.
    let _ = std::fs::remove_file(&lock);
    let o = Command::new(bin())
        .current_dir(&out)
        .args(["run", s(&walk), "--start", "0", "--end", "100", "-o", "."])
        .output()
        .unwrap();
    assert_ok(&o);
    assert!(out.join("report.json").is_file());
    assert!(reseq_entries(dir.path()).is_empty() && reseq_entries(&out).is_empty());
}

#[test]
fn a_fifo_or_a_link_at_the_lock_path_is_refused_not_opened() {
    let (dir, walk) = with_walk();
    let out = dir.path().join("out");
    let lock = dir.path().join(".reseq-lock-out");
    assert!(Command::new("mkfifo").arg(&lock).status().unwrap().success());
    // It would block for ever in open(2) without O_NONBLOCK.
    let o = run_walk(&walk, &out, &[]);
    refused(&o, &[".reseq-lock-out is a FIFO", "reseq does not open it: remove it and run again"]);
    assert!(!out.exists());
    std::fs::remove_file(&lock).unwrap();
    let elsewhere = dir.path().join("elsewhere");
    std::os::unix::fs::symlink(&elsewhere, &lock).unwrap();
    let o = run_walk(&walk, &out, &[]);
    refused(&o, &[".reseq-lock-out is a symbolic link"]);
    assert!(!elsewhere.exists(), "the dangling link was followed");
    assert!(!out.exists());
}

#[test]
fn a_mount_point_as_the_run_folder_works() {
    let (dir, walk) = with_walk();
    let mnt = dir.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let probe = Command::new("unshare").args(["-rm", "true"]).stderr(Stdio::null()).status();
    if !probe.is_ok_and(|s| s.success()) {
        eprintln!("SKIPPED: `unshare -rm` is not allowed here, so no tmpfs can be mounted");
        return;
    }
    // Twice (a new folder, then a rerun over it), listing it inside the namespace.
    let cmd = format!("'{}' run '{}' --start 0 --end 100 -o '{}'", bin(), s(&walk), s(&mnt));
    let script = format!(
        "mount -t tmpfs tmpfs '{m}' && {cmd} && {cmd}; echo \"exit=$?\"; ls -A '{m}'",
        m = s(&mnt)
    );
    let o = bounded(Command::new("unshare").args(["-rm", "sh", "-c", &script]), "mount");
    let all = text(&o);
    assert!(all.contains("exit=0"), "{all}");
    assert!(!all.contains("Invalid cross-device link"), "{all}");
    let listed = String::from_utf8_lossy(&o.stdout);
    assert!(listed.lines().any(|l| l == "report.json"), "{all}");
    assert!(!listed.lines().any(|l| l.starts_with(".reseq")), "staging left: {all}");
}

#[test]
fn artifacts_of_another_run_are_refused_by_render_and_plot() {
    let (dir, walk) = with_walk();
    let d = dir.path();
    let (a, b) = (d.join("a"), d.join("b"));
    assert_ok(&run_walk(&walk, &a, &[]));
    assert_ok(&run_walk(&walk, &b, &["--start", "10", "--end", "200", "--k", "8"]));
    for (file, command) in
        [("output.art", "render"), ("embedding.art", "plot"), ("graph.art", "plot")]
    {
        let mixed = d.join(format!("mixed-{file}"));
        std::fs::create_dir(&mixed).unwrap();
        for (name, bytes) in snapshot(&a) {
            std::fs::write(mixed.join(name), bytes).unwrap();
        }
        std::fs::copy(b.join(file), mixed.join(file)).unwrap();
        let before = names(&mixed);
        let o = match command {
            "render" => reseq(&["render", s(&mixed), "-o", s(&d.join("x.gif"))]),
            _ => reseq(&["plot", s(&mixed)]),
        };
        refused(
            &o,
            &[
                "come from different runs",
                file,
                "path.art",
                "give the files of one run (or run again)",
            ],
        );
        assert_eq!(names(&mixed), before, "{command} wrote something");
        assert!(!d.join("x.gif").exists());
    }
    // The stage commands too: a path of run b with the motion of a parse of another clip.
    let other = d.join("other.art");
    let (_, copy) = {
        let text = String::from_utf8(walk_bytes()).unwrap().replace("0.0166667", "0.02");
        let p = d.join("other.bvh");
        std::fs::write(&p, text).unwrap();
        ((), p)
    };
    assert_ok(&reseq(&["parse", s(&copy), "-o", s(&other)]));
    let o = reseq(&["write-bvh", s(&other), s(&b.join("path.art")), "-o", s(&d.join("w.bvh"))]);
    refused(&o, &["come from different runs", "other.art"]);
    // One run's own files are accepted.
    assert_ok(&reseq(&["render", s(&a), "-o", s(&d.join("ok.gif"))]));
}

// ---------- 3. settings at their edges ----------

#[test]
fn settings_at_their_edges_are_refused_readably_or_work() {
    let (dir, walk) = with_walk();
    let out = dir.path().join("out");
    // Refused up front, the flag named, the number as typed.
    for (flags, mention) in [
        (
            &["--penalty", "1e308"][..],
            &["--penalty 1e308 is too large: a path adds one per transition, and the sums would \
               overflow or drown the path's own costs; give at most 1e12"][..],
        ),
        (
            &["--seconds", "1e300"],
            &["--seconds 1e300 is more than reseq plans: give at most 1e7 s (about 116 days)"],
        ),
        (
            &["--threshold", "1e-300"],
            &["--threshold 1e-300 is too small to tell from 0 (window distances are in units of \
               the clip's median step): give 0 for exact repeats only, or at least 1e-6"],
        ),
        (
            &["--threshold", "1e300"],
            &["--threshold 1e300 is past any window distance (units of the clip's median step): \
               give at most 1e6"],
        ),
        (
            &["--dwell", "1e9"],
            &["--dwell 1e9 s is longer than any clip reseq reads: give at most 3600"],
        ),
        (
            &["--frames", "2000000000"],
            &["--frames 2000000000 is more than reseq plans (at most 1000000000"],
        ),
        (
            &["--frame-time", "0.000001", "--seconds", "1e7"],
            &["--seconds 10000000 is 1e13 frames at the clip's 1e-6 s per frame: more than reseq \
               plans (at most 1000000000)"],
        ),
    ] {
        let o = run_walk(&walk, &out, flags);
        refused(&o, mention);
        let all = text(&o);
        assert!(!all.contains("18446744073709551615"), "{all}");
        assert!(all.len() < 400, "an unreadable message: {all}");
        assert!(!out.exists());
    }
    // The planner does not spin at threshold 0 (bounded by HANG), and says what to do.
    let o = run_walk(&walk, &out, &["--threshold", "0", "--frames", "1000"]);
    refused(&o, &["--threshold"]);
    assert!(!text(&o).contains("0.000"), "{}", text(&o));
    // A length too short for a via frame names it.
    let o = run_walk(&walk, &out, &["--frames", "10", "--via", "300"]);
    refused(&o, &["--via 300", "ask for more --frames, or fewer via frames"]);
    assert!(!out.exists());
}

#[test]
fn the_root_cannot_be_a_run_folder() {
    let (_dir, walk) = with_walk();
    let o = run_walk(&walk, Path::new("/"), &[]);
    refused(&o, &["/ cannot be a run folder (it has no parent to stage beside)"]);
}

#[test]
fn dwell_zero_means_no_dwell_and_works() {
    let (dir, walk) = with_walk();
    let (zero, small) = (dir.path().join("zero"), dir.path().join("small"));
    assert_ok(&run_walk(&walk, &zero, &["--dwell", "0", "--frames", "1000"]));
    assert_ok(&run_walk(&walk, &small, &["--dwell", "0.01", "--frames", "1000"]));
    let bvh = |d: &Path| std::fs::read(d.join("resequenced.bvh")).unwrap();
    assert_eq!(bvh(&zero), bvh(&small));
}

// ---------- 4. resource faults ----------

/// `reseq ARGS` under `ulimit LIMIT` (through bash), from `dir`.
fn limited(dir: &Path, limit: &str, args: &[&str]) -> Output {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let script = format!("ulimit {limit} && exec '{}' {}", bin(), quoted.join(" "));
    bounded(Command::new("bash").current_dir(dir).args(["-c", &script]), &script)
}

#[test]
fn a_small_address_space_is_a_failure_with_the_real_limit() {
    let (dir, _) = with_walk();
    let run = ["run", "walk.bvh", "--start", "0", "--end", "100", "-o", "out"];
    // Too small for the worker threads' stacks: exit 1 naming ulimit -v (was a panic).
    let o = limited(dir.path(), "-v 20000", &run);
    status(&o, 1, &["cannot start", "worker thread", "ulimit -v"]);
    // One thread starts; then the budget, all that the limit leaves, refuses the run.
    let mut args = vec!["--threads", "1"];
    args.extend(run);
    let o = limited(dir.path(), "-v 20000", &args);
    refused(&o, &["memory budget", "ulimit -v 20000"]);
    // Room for the threads, not for the run, even with --max-memory 1G: the budget is
    // capped by the limit, so the budget check refuses (exit 2, as every budget refusal)
    // before the allocator would abort, and names the limit that decides, not the flag.
    let mut args = run.to_vec();
    args.extend(["--max-memory", "1G"]);
    let o = limited(dir.path(), "-v 40000", &args);
    refused(
        &o,
        &[
            "memory budget",
            "ulimit -v 40000",
            "leaves: raise that limit with `ulimit -v`, or use fewer frames (--every N when \
             parsing, or a shorter clip)",
        ],
    );
    assert!(!text(&o).contains("raise it with --max-memory"), "{}", text(&o));
    assert!(reseq_entries(dir.path()).is_empty(), "left: {:?}", reseq_entries(dir.path()));
    assert!(!dir.path().join("out").exists());
}

#[test]
fn a_process_limit_is_a_failure_not_a_panic() {
    let (dir, walk) = with_walk();
    let d = dir.path();
    // Root is exempt from RLIMIT_NPROC: run as nobody then.
    let script = format!(
        "ulimit -u 1 && exec '{}' run '{}' --start 0 --end 100 -o '{}'",
        bin(),
        s(&walk),
        s(&d.join("out"))
    );
    let mut cmd = if is_root() {
        let ok = Command::new("setpriv").arg("--version").output().is_ok();
        if !ok {
            eprintln!("SKIPPED: as root RLIMIT_NPROC does not apply, and there is no setpriv");
            return;
        }
        std::fs::set_permissions(d, std::os::unix::fs::PermissionsExt::from_mode(0o777)).unwrap();
        let mut c = Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups", "bash", "-c", &script]);
        c
    } else {
        let mut c = Command::new("bash");
        c.args(["-c", &script]);
        c
    };
    let o = bounded(&mut cmd, "ulimit -u 1");
    status(&o, 1, &["cannot start", "ulimit -u"]);
    assert!(reseq_entries(d).is_empty());
}

#[test]
fn too_few_file_descriptors_are_a_failure_and_leave_nothing() {
    let (dir, _) = with_walk();
    for n in ["4", "6", "7"] {
        let args = ["run", "walk.bvh", "--start", "0", "--end", "100", "-o", "out"];
        let o = limited(dir.path(), &format!("-n {n}"), &args);
        status(&o, 1, &["Too many open files"]);
        assert!(
            reseq_entries(dir.path()).is_empty(),
            "-n {n} left {:?}",
            reseq_entries(dir.path())
        );
        assert!(!dir.path().join("out").exists());
    }
}

#[test]
fn rayon_num_threads_is_capped_like_threads() {
    let (dir, walk) = with_walk();
    let o = Command::new(bin())
        .env("RAYON_NUM_THREADS", "300")
        .args(["parse", s(&walk), "-o", s(&dir.path().join("m.art"))])
        .output()
        .unwrap();
    assert_ok(&o);
    assert!(text(&o).contains("RAYON_NUM_THREADS 300 capped at"), "{}", text(&o));
    let o = Command::new(bin())
        .env("RAYON_NUM_THREADS", "many")
        .args(["parse", s(&walk), "-o", s(&dir.path().join("m.art"))])
        .output()
        .unwrap();
    refused(
        &o,
        &[
            "RAYON_NUM_THREADS=many",
            "is not a thread count: give a whole number of at least 1, or unset it",
        ],
    );
}

/// `reseq ARGS` with its standard output closed by the reader before it writes.
fn into_closed_pipe(args: &[&str]) -> Output {
    let mut child = Command::new(bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    finish(child, &args.join(" "))
}

fn into_dev_full(args: &[&str]) -> Output {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let child = Command::new(bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(full)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    finish(child, &args.join(" "))
}

#[test]
fn a_closed_pipe_is_a_quiet_end_and_a_full_device_a_failure() {
    let (dir, walk) = with_walk();
    let out = dir.path().join("out");
    assert_ok(&run_walk(&walk, &out, &[]));
    let motion = out.join("motion.art");
    for args in [
        &["quality", "--json", s(&walk)][..],
        &["min-k", "--json", s(&walk)],
        &["inspect", "--json", s(&motion)],
        &["--help"],
    ] {
        let o = into_closed_pipe(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o));
        assert!(o.stderr.is_empty(), "{args:?} said: {}", text(&o));
    }
    // A run whose stdout is closed still writes its folder.
    let again = dir.path().join("again");
    let o = into_closed_pipe(&["run", s(&walk), "--start", "0", "--end", "100", "-o", s(&again)]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(again.join("report.json").is_file());
    for args in [
        &["inspect", "--json", s(&motion)][..],
        &["inspect", s(&motion)],
        &["quality", s(&walk)],
        &["--help"],
        &["completions", "bash"],
    ] {
        let o = into_dev_full(args);
        status(&o, 1, &["No space left on device"]);
    }
}

// ---------- 5. messages a terminal can show ----------

/// walk.bvh with its first joint renamed.
fn renamed(dir: &Path, name: &str) -> PathBuf {
    let text =
        String::from_utf8(walk_bytes()).unwrap().replacen("ROOT hip", &format!("ROOT {name}"), 1);
    let p = dir.join("renamed.bvh");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn control_bytes_in_names_and_forged_text_are_escaped() {
    let (dir, _) = with_walk();
    let clip = renamed(dir.path(), "h\u{1b}]0;owned\u{7}\u{1b}[2Jip");
    let o = reseq(&["quality", s(&clip)]);
    let all = text(&o);
    assert!(!all.contains('\u{1b}') && !all.contains('\u{7}'), "raw control bytes: {all:?}");
    assert!(all.contains("\\x1b]0;owned\\x07"), "{all}");
    // A forged artifact's settings, shown by inspect.
    let art = dir.path().join("m.art");
    assert_ok(&reseq(&["parse", &fixture("walk.bvh"), "-o", s(&art)]));
    let (header, motion, _) = reseq_artifacts::read::<reseq_artifacts::Motion>(&art).unwrap();
    let forged = header.setting("source.0", "\u{1b}[31mred\u{202e}txt");
    let (bytes, _) = reseq_artifacts::encode(&forged, &motion).unwrap();
    std::fs::write(&art, bytes).unwrap();
    let o = reseq(&["inspect", s(&art)]);
    assert_ok(&o);
    let all = text(&o);
    assert!(!all.contains('\u{1b}') && !all.contains('\u{202e}'), "{all:?}");
    assert!(all.contains("\\x1b[31mred\\u{202e}txt"), "{all}");
}

#[test]
fn standard_input_that_is_empty_garbage_or_unreadable_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.art");
    let o = reseq_with_stdin(&["parse", "-", "-o", s(&out)], b"");
    refused(
        &o,
        &[
            "<stdin> is empty",
            "nothing came on standard input (pipe a clip into it, or give a file name instead \
             of `-`)",
        ],
    );
    let o = reseq_with_stdin(&["parse", "-", "-o", s(&out)], b" \n\n");
    refused(&o, &["<stdin> is empty"]);
    // Fixed pseudo-random bytes (digits among them): not an .amc.
    let mut x: u32 = 12345;
    let garbage: Vec<u8> = (0..3000)
        .map(|_| {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (x >> 16) as u8
        })
        .collect();
    let o = reseq_with_stdin(&["parse", "-", "-o", s(&out)], &garbage);
    refused(
        &o,
        &["<stdin> is not a clip: its first bytes are binary (a BVH, .asf or .amc is text); \
           give a clip, or --format bvh|asf-amc"],
    );
    assert!(!text(&o).contains(".asf skeleton"), "taken for an .amc: {}", text(&o));
    let o = reseq_with_stdin(&["parse", "-", "-o", s(&out)], b"12 ab\nxyz 4\n");
    refused(&o, &["cannot tell its format"]);
    assert!(!out.exists());
    let o = reseq_with_stdin(&["quality", "-"], b"");
    refused(&o, &["<stdin> is empty: nothing came on standard input"]);
    assert!(!text(&o).contains("--max-file-bytes"));
    let o = reseq_with_stdin(&["render", "-", "-o", s(&dir.path().join("x.gif"))], &walk_bytes());
    refused(
        &o,
        &["render reads a clip or a run folder by its name, not from standard input (`-`): \
           save the clip to a file and give its name"],
    );
    assert!(!text(&o).contains("No such file"), "{}", text(&o));
}

#[test]
fn a_no_break_space_in_the_frame_time_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = String::from_utf8(walk_bytes()).unwrap().replace("Frame Time:", "Frame\u{a0}Time:");
    let clip = dir.path().join("nbsp.bvh");
    std::fs::write(&clip, text).unwrap();
    let o = reseq(&["parse", s(&clip), "-o", s(&dir.path().join("m.art"))]);
    refused(&o, &["nbsp.bvh:119", "Frame<U+00A0>Time", "a no-break space"]);
}

#[test]
fn quality_takes_a_joint_map() {
    let (dir, walk) = with_walk();
    // walk.bvh's weighted joints, renamed so that no naming profile knows them.
    let text = std::fs::read_to_string(&walk).unwrap();
    let profile = reseq_artifacts::profiles::PROFILES
        .iter()
        .find(|p| p.weighted.iter().all(|j| text.contains(&format!("JOINT {j}"))))
        .expect("walk.bvh fits a built-in profile");
    let mut odd = text.clone();
    let mut map = Vec::new();
    for (i, j) in profile.weighted.iter().enumerate() {
        let new = format!("bone{i}");
        odd = odd.replace(&format!("JOINT {j}\n"), &format!("JOINT {new}\n"));
        map.push(new);
    }
    let clip = dir.path().join("odd.bvh");
    std::fs::write(&clip, odd).unwrap();
    let o = reseq(&["quality", s(&clip)]);
    refused(
        &o,
        &[
            "matches none of the joint naming profiles",
            "name its weighted joints with --joint-map 'hips=L,R knees=L,R shoulders=L,R \
             elbows=L,R'",
        ],
    );
    let joint_map = format!(
        "hips={},{} knees={},{} shoulders={},{} elbows={},{}",
        map[0], map[1], map[2], map[3], map[4], map[5], map[6], map[7]
    );
    let o = reseq(&["quality", "--json", "--joint-map", &joint_map, s(&clip)]);
    assert_ok(&o);
    let mapped: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let plain: serde_json::Value =
        serde_json::from_slice(&reseq(&["quality", "--json", s(&walk)]).stdout).unwrap();
    assert_eq!(mapped["profile"], "--joint-map");
    for key in ["discontinuity_mean", "root_sliding", "coverage", "tempo"] {
        assert_eq!(mapped[key], plain[key], "{key}");
    }
    let o =
        reseq(&["quality", "--joint-map", "hips=a,b knees=c,d shoulders=e,f elbows=g,h", s(&clip)]);
    refused(&o, &["--joint-map names `a`", "which is not a joint of"]);
    // Joints that are not mapped use a name of every profile: none can be borrowed.
    let crowded = text
        .replace("JOINT lShldr\n", "JOINT LeftUpLeg\n")
        .replace("JOINT rShldr\n", "JOINT LeftHip\n")
        .replace("JOINT lForeArm\n", "JOINT lfemur\n");
    let clip = dir.path().join("crowded.bvh");
    std::fs::write(&clip, crowded).unwrap();
    let map = "hips=abdomen,chest knees=neck,head shoulders=lCollar,rCollar elbows=lHand,rHand";
    let o = reseq(&["quality", "--joint-map", map, s(&clip)]);
    refused(
        &o,
        &["crowded.bvh", "already uses names of every built-in naming profile for other joints"],
    );
}

#[test]
fn a_library_clip_at_another_scale_is_named() {
    let (dir, walk) = with_walk();
    let text = std::fs::read_to_string(&walk).unwrap();
    // Every OFFSET ten times longer.
    let scaled: String = text
        .lines()
        .map(|l| match l.trim_start().strip_prefix("OFFSET ") {
            Some(rest) => {
                let pad = &l[..l.len() - l.trim_start().len()];
                let v: Vec<String> = rest
                    .split_whitespace()
                    .map(|x| format!("{}", x.parse::<f64>().unwrap() * 10.0))
                    .collect();
                format!("{pad}OFFSET {}\n", v.join(" "))
            }
            None => format!("{l}\n"),
        })
        .collect();
    let big = dir.path().join("big.bvh");
    std::fs::write(&big, scaled).unwrap();
    let out = dir.path().join("lib.art");
    let o = reseq(&["parse", s(&walk), s(&big), "-o", s(&out)]);
    refused(&o, &["big.bvh", "walk.bvh", "10.000x"]);
    assert!(!out.exists());
    // The same clip twice is one library.
    assert_ok(&reseq(&["parse", s(&walk), s(&walk), "-o", s(&out)]));
}

// ---------- 6. the command line's edges (the `cli_args` fuzz target's invariants) ----------

/// The fuzz target's generator and checks over a fixed sweep of byte strings, in-process: no
/// panic, every refusal a readable sentence, and every list whose output is one of its inputs
/// refused (checked here independently by device and inode for `parse CLIP -o PATH`).
#[test]
fn argument_edges_never_panic_and_aliases_are_always_refused() {
    use reseq_cli::edges::{argv_from_bytes, check_command_line, check_invariants, make_sandbox};
    use std::os::unix::fs::MetadataExt;
    let dir = tempfile::tempdir().unwrap();
    make_sandbox(dir.path(), &walk_bytes()).unwrap();
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let mut refusals = 0;
    for round in 0..3000 {
        let len = 2 + round % 23;
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 24) as u8
            })
            .collect();
        let argv = argv_from_bytes(&bytes, dir.path());
        let outcome = check_command_line(&argv);
        check_invariants(&argv, &outcome).unwrap();
        refusals += usize::from(outcome.is_err());
    }
    assert!(refusals > 100, "the sweep refuses almost nothing ({refusals}): it tests nothing");
    // Every spelling of the clip as parse's output is refused.
    let id = |p: &Path| std::fs::metadata(p).map(|m| (m.dev(), m.ino())).ok();
    let walk = dir.path().join("walk.bvh");
    for p in reseq_cli::edges::sandbox_paths(dir.path()) {
        let argv: Vec<String> =
            ["parse", s(&walk), "-o", s(&p)].iter().map(|a| a.to_string()).collect();
        let outcome = check_command_line(&argv);
        if id(&p).is_some() && id(&p) == id(&walk) {
            let Err(e) = outcome else { panic!("{argv:?} was accepted") };
            assert!(e.0.contains("is the input"), "{}", e.0);
        }
    }
}
