//! Hostile I/O through the `reseq` binary: inputs that never end, outputs that are not
//! files, two writers of one folder, signals, a file-size limit, and the messages for each.
//!
//! Nothing here asserts a wall time: a process that should stop quickly is waited for with a
//! generous bound (a hang fails the test instead of hanging CI), and a signal is sent only
//! once the state it must interrupt (the staging folder) is seen on disk.
#![allow(clippy::unwrap_used)]
#![cfg(unix)]

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_reseq"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn run_bounded(args: &[&str]) -> Output {
    finish(spawn(args), &args.join(" "))
}

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo {}", path.display());
}

/// Opens the FIFO for writing in a thread and writes `head` and then zeros until the reader
/// goes away (a broken pipe), as an endless producer would.
fn endless_writer(fifo: PathBuf, head: Vec<u8>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        use std::io::Write;
        let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(&fifo) else { return };
        if f.write_all(&head).is_err() {
            return;
        }
        let zeros = vec![0u8; 1 << 16];
        while f.write_all(&zeros).is_ok() {}
    })
}

/// Waits for the writer thread; if the command never opened the FIFO, a non-blocking open
/// for reading (O_NONBLOCK) pairs with the writer so that it fails and ends.
fn release(fifo: &Path, writer: std::thread::JoinHandle<()>) {
    use std::os::unix::fs::OpenOptionsExt;
    if !writer.is_finished() {
        std::thread::sleep(Duration::from_millis(100));
        let _ = std::fs::OpenOptions::new().read(true).custom_flags(0o4000).open(fifo);
    }
    writer.join().unwrap();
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

fn no_runs_of_spaces(o: &Output) {
    let all = text(o);
    assert!(!all.contains("    "), "a message has a run of spaces: {all}");
}

// ---------- 1. bounded reads ----------

#[test]
fn reads_stop_at_the_limit_on_devices_fifos_and_links() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.art");
    // /dev/zero reports size 0 and never ends.
    let o = run_bounded(&["parse", "/dev/zero", "--max-file-bytes", "1000", "-o", s(&out)]);
    assert_bad_input(&o, &out, &["/dev/zero", "1000-byte limit", "--max-file-bytes"]);
    no_runs_of_spaces(&o);
    // A link to it, as a clip and as an ASF skeleton.
    for name in ["zero.bvh", "zero.asf"] {
        let link = dir.path().join(name);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let mut args = vec!["parse", s(&link)];
        if name.ends_with(".asf") {
            args.push(s(&link)); // any .amc after it; the .asf is read first
        }
        args.extend(["--max-file-bytes", "1000", "-o", s(&out)]);
        let o = run_bounded(&args);
        assert_bad_input(&o, &out, &[name, "1000-byte limit"]);
    }
    // A FIFO with an endless writer.
    let fifo = dir.path().join("clip.bvh");
    mkfifo(&fifo);
    let writer = endless_writer(fifo.clone(), b"HIERARCHY\n".to_vec());
    let o = run_bounded(&["parse", s(&fifo), "--max-file-bytes", "1000", "-o", s(&out)]);
    release(&fifo, writer);
    assert_bad_input(&o, &out, &["clip.bvh", "1000-byte limit"]);
}

#[test]
fn artifacts_from_streams_are_refused_from_their_first_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.art");
    // Not an artifact: refused after the magic, whatever follows.
    let zero = dir.path().join("motion.art");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let o = run_bounded(&["tangent", s(&zero), "-o", s(&out)]);
    assert_bad_input(&o, &out, &["motion.art", "not a reseq artifact"]);
    let o = run_bounded(&["inspect", s(&zero)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // A valid prefix announcing a body over the 16 GiB artifact limit, then zeros forever.
    let fifo = dir.path().join("big.art");
    mkfifo(&fifo);
    let mut head = reseq_artifacts::MAGIC.to_vec();
    head.extend_from_slice(&reseq_artifacts::FORMAT_VERSION.to_le_bytes());
    head.push(reseq_artifacts::ArtifactKind::Motion as u8);
    head.extend_from_slice(&(1u64 << 40).to_le_bytes());
    let writer = endless_writer(fifo.clone(), head);
    let o = run_bounded(&["tangent", s(&fifo), "-o", s(&out)]);
    release(&fifo, writer);
    let limit = reseq_artifacts::MAX_ARTIFACT_BYTES.to_string();
    assert_bad_input(&o, &out, &["big.art", "announces", &limit]);
}

// ---------- 2. outputs that are not regular files ----------

#[test]
fn outputs_that_are_devices_fifos_or_links_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("walk.bvh");
    // A device: refused before it is opened (so this is safe even as root).
    let o = run_bounded(&["parse", &clip, "-o", "/dev/null"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("/dev/null") && text(&o).contains("character device"),
        "{}",
        text(&o)
    );
    {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    }
    let o = run_bounded(&["write-bvh", "x.art", "-o", "/dev/stdout"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("/dev/stdout") && text(&o).contains("symbolic link"), "{}", text(&o));
    // A FIFO, as a stage output and as a render sheet.
    let fifo = dir.path().join("out.art");
    mkfifo(&fifo);
    let o = run_bounded(&["parse", &clip, "-o", s(&fifo)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("out.art") && text(&o).contains("FIFO"), "{}", text(&o));
    let gif = dir.path().join("p.gif");
    let o = run_bounded(&["render", &clip, "-o", s(&gif), "--sheet", s(&fifo)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!gif.exists(), "render wrote the preview before refusing the sheet");
    {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    }
    // A dangling link gets a sentence naming it and its target, and is left as it was.
    let dangling = dir.path().join("dangling.art");
    std::os::unix::fs::symlink("nowhere.art", &dangling).unwrap();
    let o = run_bounded(&["parse", &clip, "-o", s(&dangling)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let all = text(&o);
    assert!(all.contains("dangling.art") && all.contains("dangling symbolic link"), "{all}");
    assert!(all.contains("nowhere.art") && !all.contains("File exists"), "{all}");
    assert!(!dir.path().join("nowhere.art").exists());
    // A link to a file: refused, both kept; with --follow-symlinks the target is written and
    // the link stays a link.
    let target = dir.path().join("target.art");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.path().join("link.art");
    std::os::unix::fs::symlink("target.art", &link).unwrap();
    let o = run_bounded(&["parse", &clip, "-o", s(&link)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--follow-symlinks"), "{}", text(&o));
    assert_eq!(std::fs::read(&target).unwrap(), b"old");
    let o = run_bounded(&["--follow-symlinks", "parse", &clip, "-o", s(&link)]);
    assert_ok(&o);
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read(&target).unwrap().starts_with(&reseq_artifacts::MAGIC));
    // Through a link, a device is still a device.
    let to_null = dir.path().join("null.art");
    std::os::unix::fs::symlink("/dev/null", &to_null).unwrap();
    let o = run_bounded(&["--follow-symlinks", "parse", &clip, "-o", s(&to_null)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("character device"), "{}", text(&o));
    assert!(reseq_entries(dir.path()).is_empty(), "{:?}", reseq_entries(dir.path()));
}

#[test]
fn a_run_folder_that_is_a_link_or_holds_a_link_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let clip = fixture("walk.bvh");
    let run = |extra: &[&str], out: &Path| {
        let mut a: Vec<&str> = extra.to_vec();
        a.extend(["run", &clip, "--start", "0", "--end", "100", "--k", "7", "-o", s(out)]);
        run_bounded(&a)
    };
    let real = dir.path().join("real");
    std::fs::create_dir(&real).unwrap();
    let link = dir.path().join("link");
    std::os::unix::fs::symlink("real", &link).unwrap();
    let o = run(&[], &link);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("symbolic link"), "{}", text(&o));
    assert_eq!(std::fs::read_dir(&real).unwrap().count(), 0);
    let o = run(&["--follow-symlinks"], &link);
    assert_ok(&o);
    assert!(real.join("report.json").is_file());
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    // A link in place of one of the run's files is the user's: the commit stops before
    // anything moves, and the link's target is untouched.
    let victim = dir.path().join("victim");
    std::fs::write(&victim, b"keep me").unwrap();
    std::fs::remove_file(real.join("graph.art")).unwrap();
    std::os::unix::fs::symlink(&victim, real.join("graph.art")).unwrap();
    let o = run(&[], &real);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("graph.art"), "{}", text(&o));
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep me");
    assert!(std::fs::symlink_metadata(real.join("graph.art")).unwrap().file_type().is_symlink());
    assert!(reseq_entries(dir.path()).is_empty(), "{:?}", reseq_entries(dir.path()));
}

// ---------- 3. one writer per run folder ----------

fn graph_k(dir: &Path) -> usize {
    reseq_artifacts::read::<reseq_artifacts::Graph>(&dir.join("graph.art")).unwrap().1.k
}

fn report_k(dir: &Path) -> usize {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    json["k"].as_u64().unwrap() as usize
}

/// Two runs into one existing folder at once, 20 times (the unlocked version mixed them in 2
/// of 200 trials: report.json of one run beside graph.art of the other). The walk fixture
/// needs k >= 6 to connect, hence 6 against 7.
#[test]
fn concurrent_runs_into_one_folder_never_mix() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let clip = fixture("walk.bvh");
    let args = |k: &'static str| {
        vec!["run", clip.as_str(), "--start", "0", "--end", "100", "--k", k, "-o", s(&out)]
    };
    assert_ok(&run_bounded(&args("6")));
    let (mut refused, mut both) = (0, 0);
    for trial in 0..20 {
        let (a, b) = (spawn(&args("6")), spawn(&args("7")));
        let (a, b) = (finish(a, "run --k 6"), finish(b, "run --k 7"));
        let ok: Vec<usize> = [(6, &a), (7, &b)]
            .iter()
            .filter(|(_, o)| o.status.success())
            .map(|(k, _)| *k)
            .collect();
        assert!(!ok.is_empty(), "trial {trial}: neither run succeeded: {} {}", text(&a), text(&b));
        for o in [&a, &b] {
            if !o.status.success() {
                assert_eq!(o.status.code(), Some(1), "trial {trial}: {}", text(o));
                assert!(text(o).contains("another reseq run is writing"), "{}", text(o));
                refused += 1;
            }
        }
        both += usize::from(ok.len() == 2);
        let (rk, gk) = (report_k(&out), graph_k(&out));
        assert_eq!(rk, gk, "trial {trial}: report.json says k = {rk}, graph.art holds {gk}");
        assert!(ok.contains(&rk), "trial {trial}: k = {rk} from a run that did not succeed");
        assert!(reseq_entries(dir.path()).is_empty(), "{:?}", reseq_entries(dir.path()));
    }
    eprintln!("20 trials: {refused} runs refused by the lock, {both} trials where both finished");
}

// ---------- 4. signals and leftovers ----------

/// A run long enough (the 24-clip library, seconds) that a signal lands in the middle.
fn long_run(out: &Path) -> Option<Vec<String>> {
    let bvh = shared_mocap()?.join("cmu/bvh");
    let mut clips: Vec<String> = std::fs::read_dir(&bvh)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            n.starts_with('0') && n.ends_with(".bvh") && !n.contains("_mb")
        })
        .map(|p| p.display().to_string())
        .collect();
    clips.sort();
    let mut args = vec!["run".to_owned()];
    args.extend(clips);
    args.extend(
        ["--start", "0", "--end", "3000", "--keep-largest", "--landmarks", "500", "-o", s(out)]
            .map(String::from),
    );
    Some(args)
}

/// Starts the long run and returns once its staging folder exists in `parent`.
fn started(args: &[String], parent: &Path) -> Child {
    let child = spawn(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let t0 = Instant::now();
    while !reseq_entries(parent).iter().any(|n| n.starts_with(".reseq-run-")) {
        assert!(t0.elapsed() < HANG, "no staging folder appeared");
        std::thread::sleep(Duration::from_millis(2));
    }
    child
}

#[test]
fn sigint_and_sigterm_remove_the_staging_folder() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let Some(args) = long_run(&out) else { return };
        let child = started(&args, dir.path());
        let pid = child.id().to_string();
        assert!(Command::new("kill")
            .args([&format!("-{signal}"), &pid])
            .status()
            .unwrap()
            .success());
        let o = finish(child, "the interrupted run");
        assert_eq!(o.status.code(), Some(code), "SIG{signal}: {}", text(&o));
        assert!(text(&o).contains(&format!("interrupted by SIG{signal}")), "{}", text(&o));
        assert!(
            reseq_entries(dir.path()).is_empty(),
            "SIG{signal} left {:?}",
            reseq_entries(dir.path())
        );
        assert!(!out.exists(), "an interrupted run made its output folder");
    }
}

#[test]
fn what_a_killed_run_leaves_is_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let Some(args) = long_run(&out) else { return };
    let mut child = started(&args, dir.path());
    child.kill().unwrap(); // SIGKILL: no handler runs
    child.wait().unwrap();
    let left = reseq_entries(dir.path());
    assert!(left.iter().any(|n| n.starts_with(".reseq-run-")), "{left:?}");
    // A temporary of a dead process (a stage command killed while writing) inside the
    // folder, and one of a live process (this test), which must stay.
    std::fs::create_dir(&out).unwrap();
    let dead = Command::new("true").spawn().unwrap();
    let dead_pid = dead.id();
    let mut dead = dead;
    dead.wait().unwrap();
    let stale = out.join(format!(".reseq-{dead_pid}-abc123.tmp"));
    std::fs::write(&stale, b"partial").unwrap();
    let live = out.join(format!(".reseq-{}-abc123.tmp", std::process::id()));
    std::fs::write(&live, b"in progress").unwrap();
    let clip = fixture("walk.bvh");
    let o = run_bounded(&["run", &clip, "--start", "0", "--end", "100", "--k", "7", "-o", s(&out)]);
    assert_ok(&o);
    assert!(reseq_entries(dir.path()).is_empty(), "left: {:?}", reseq_entries(dir.path()));
    assert!(!stale.exists(), "a dead process's temporary was kept");
    assert!(live.exists(), "a live process's temporary was removed");
}

#[test]
fn a_file_size_limit_is_an_io_error_with_a_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.art");
    let cmd = format!(
        "ulimit -f 100; exec '{}' parse '{}' -o '{}'",
        env!("CARGO_BIN_EXE_reseq"),
        fixture("walk.bvh"),
        s(&out)
    );
    let o = finish(
        Command::new("sh")
            .args(["-c", &cmd])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
        "parse under ulimit -f",
    );
    let all = text(&o);
    assert_eq!(o.status.code(), Some(1), "killed by SIGXFSZ instead of exit 1? {all}");
    assert!(all.contains("m.art: cannot write: File too large"), "{all}");
    assert!(!all.contains("Io {"), "{all}");
    assert!(!out.exists());
    assert!(reseq_entries(dir.path()).is_empty(), "{:?}", reseq_entries(dir.path()));
}

/// Runs `script` in a new user and mount namespace with a tmpfs of `size` mounted at `mnt`
/// (a full disk without root or a real device); `None` when this system allows no
/// namespaces (then the test says so instead of passing silently on a weaker check).
fn on_a_small_disk(mnt: &Path, size: &str, script: &str) -> Option<Output> {
    let probe = Command::new("unshare").args(["-rm", "true"]).stderr(Stdio::null()).status();
    if !probe.is_ok_and(|s| s.success()) {
        eprintln!("SKIPPED: `unshare -rm` is not allowed here, so no tmpfs can be mounted");
        return None;
    }
    let full = format!("mount -t tmpfs -o size={size} tmpfs '{}' && {script}", s(mnt));
    let child = Command::new("unshare")
        .args(["-rm", "sh", "-c", &full])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    Some(finish(child, "reseq on a full disk"))
}

/// A disk that fills up is an I/O error (exit 1) in a sentence naming the output, at every
/// point of a run (the first artifact, a middle one) and for a single-file output; what was
/// staged is removed, so the folder holds nothing of the run afterwards.
#[test]
fn a_full_disk_is_an_io_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("disk");
    std::fs::create_dir(&mnt).unwrap();
    let bin = env!("CARGO_BIN_EXE_reseq");
    let walk = fixture("walk.bvh");
    // 64 KiB does not hold motion.art; 400 KiB holds the first artifacts, not geodesics.art.
    for (size, cmd, output) in [
        ("64k", format!("'{bin}' run '{walk}' -s 10 -e 100 -o '{}/out'", s(&mnt)), "out"),
        ("400k", format!("'{bin}' run '{walk}' -s 10 -e 100 -o '{}/out'", s(&mnt)), "out"),
        ("16k", format!("'{bin}' parse '{walk}' -o '{}/m.art'", s(&mnt)), "m.art"),
    ] {
        // The exit code and the listing are taken inside the namespace, before the tmpfs
        // goes away with it.
        let script = format!("{cmd}; echo \"exit=$?\"; ls -A '{}' | sed 's/^/left: /'", s(&mnt));
        let Some(o) = on_a_small_disk(&mnt, size, &script) else { return };
        let all = text(&o);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("exit=1"), "{size} {cmd}: {all}");
        assert!(all.contains("No space left on device"), "{all}");
        assert!(all.contains(&format!("{}/{output}", s(&mnt))), "the output is not named: {all}");
        assert!(!all.contains("Io {"), "{all}");
        let left: Vec<&str> = stdout.lines().filter(|l| l.starts_with("left: ")).collect();
        assert!(left.is_empty(), "{size} {cmd}: left on the disk: {left:?}");
    }
}

// ---------- 5-7. render, threads, messages ----------

#[test]
fn render_writes_nothing_until_every_setting_is_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (gif, png) = (dir.path().join("p.gif"), dir.path().join("s.png"));
    let clip = fixture("walk.bvh");
    let o =
        run_bounded(&["render", &clip, "--sheet", s(&png), "--sheet-frames", "0", "-o", s(&gif)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!text(&o).contains("wrote"), "{}", text(&o));
    assert!(!gif.exists() && !png.exists());
}

#[test]
fn a_huge_thread_count_is_capped_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let clip = fixture("walk.bvh");
    let o = run_bounded(&[
        "--threads",
        "100000",
        "run",
        &clip,
        "--start",
        "0",
        "--end",
        "100",
        "--k",
        "7",
        "-o",
        s(&out),
    ]);
    assert_ok(&o);
    assert!(text(&o).contains("--threads 100000 capped at"), "{}", text(&o));
    assert!(out.join("report.json").is_file());
}

#[test]
fn negative_numbers_and_misplaced_files_get_sentences() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let clip = fixture("walk.bvh");
    let o = run_bounded(&["run", &clip, "--start", "-1", "--end", "5", "-o", s(&out)]);
    assert_bad_input(&o, &out, &["--start", "frame numbers are 0 or more"]);
    assert!(!text(&o).contains("-- -1"), "{}", text(&o));
    let o =
        run_bounded(&["run", &clip, "--start", "0", "--end", "5", "--every", "-2", "-o", s(&out)]);
    assert_bad_input(&o, &out, &["-2", "0 or more"]);
    assert!(!text(&o).contains("-- -2"), "{}", text(&o));
    no_runs_of_spaces(&o);
    // An .amc without its .asf: the message that had lost its line continuation.
    let amc = dir.path().join("x.amc");
    std::fs::write(&amc, b":FULLY-SPECIFIED\n").unwrap();
    let art = dir.path().join("m.art");
    let o = run_bounded(&["parse", s(&amc), "-o", s(&art)]);
    assert_bad_input(&o, &art, &["x.amc", "before it on the command line"]);
    no_runs_of_spaces(&o);
    // The size-limit message on a regular file (the other lost continuation).
    let o = run_bounded(&["parse", &clip, "--max-file-bytes", "100", "-o", s(&art)]);
    assert_bad_input(&o, &art, &["walk.bvh", "100-byte limit", "--max-file-bytes"]);
    no_runs_of_spaces(&o);
}
