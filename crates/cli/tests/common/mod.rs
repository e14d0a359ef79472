//! Helpers shared by the `reseq` binary's integration tests (each test file is its own
//! crate and uses a different subset, hence the `dead_code` allowance).
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub fn reseq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_reseq")).args(args).output().unwrap()
}

/// Long enough for any command of these tests on a loaded machine: only a hang reaches it.
pub const HANG: Duration = Duration::from_secs(300);

/// Waits for `child`, killing it and failing the test if it has not ended within [`HANG`].
pub fn finish(mut child: Child, what: &str) -> Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > HANG {
            let _ = child.kill();
            panic!("{what}: still running after {HANG:?}: it hangs");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// `reseq ARGS` with `input` on its standard input, ended if it hangs.
pub fn reseq_with_stdin(args: &[&str], input: &[u8]) -> Output {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_reseq"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // A refused input may close the pipe early: a broken pipe here is the test's subject.
    let _ = stdin.write_all(input);
    drop(stdin);
    finish(child, &args.join(" "))
}

pub fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

pub fn fixture(name: &str) -> String {
    repo().join("fixtures").join(name).display().to_string()
}

pub fn shared_mocap() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/mocap"));
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("RESEQ_REQUIRE_SHARED").is_some() {
        panic!("{} is missing and RESEQ_REQUIRE_SHARED is set", dir.display());
    }
    eprintln!("SKIP: ../shared/mocap not found (set RESEQ_REQUIRE_SHARED=1 to make this an error)");
    None
}

pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

pub fn assert_ok(o: &Output) {
    assert!(o.status.success(), "expected success: {}", text(o));
}

/// A failure a user caused: status 2, a message, no panic, and no output left behind.
pub fn assert_bad_input(o: &Output, out: &Path, must_mention: &[&str]) {
    let all = text(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, got {:?}: {all}", o.status.code());
    assert!(!all.contains("panicked"), "panic: {all}");
    for m in must_mention {
        assert!(all.contains(m), "message should mention `{m}`: {all}");
    }
    assert!(!out.exists(), "{} was left behind", out.display());
    if let Some(parent) = out.parent() {
        let leftovers: Vec<_> = std::fs::read_dir(parent)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".reseq"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }
}
