//! The `reseq` binary: everything is in the library (`reseq_cli`), so that the xtask can
//! read the same flag definitions.

fn main() -> std::process::ExitCode {
    reseq_cli::main()
}
