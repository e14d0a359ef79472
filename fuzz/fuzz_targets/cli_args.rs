//! The command line's argument edges: an argument list made from the input
//! (`reseq_cli::edges::argv_from_bytes`: subcommands, flags, numbers at their limits such as
//! `1e-300`, `1e309`, `18446744073709551616` and `NaN`, and paths of a sandbox that alias one
//! another through a link, a hard link, `./` and `out/..`), checked as far as reseq goes
//! before reading any input (`check_command_line`: clap, outputs against inputs, every
//! setting). It must never panic; a refusal must be a readable sentence; and a list whose
//! output is one of its inputs must be refused (`check_invariants`).

#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

/// The sandbox, made once per process in the temporary folder.
fn sandbox() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("reseq-fuzz-cli-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a sandbox folder");
        let clip = include_bytes!("../../fixtures/walk.bvh");
        reseq_cli::edges::make_sandbox(&dir, clip).expect("the sandbox files");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = sandbox();
    let argv = reseq_cli::edges::argv_from_bytes(data, dir);
    let outcome = reseq_cli::edges::check_command_line(&argv);
    if let Err(broken) = reseq_cli::edges::check_invariants(&argv, &outcome) {
        panic!("{broken}");
    }
});
