//! `reseq`: re-sequence motion capture through a learned manifold.
//!
//! The command line only parses arguments and wires the stage crates together; every
//! computation lives in a stage crate, and every stage boundary is an artifact file. A library
//! as well as the binary so that `cargo xtask pipeline` routes `reseq run`'s flags from these
//! very definitions ([`args::Cli`]) instead of a copied list.

/// A line to standard output that a closed pipe or a full device cannot make panic (see
/// `term`); `say!` is `println!`, `say_raw!` is `print!`.
macro_rules! say {
    ($($t:tt)*) => { $crate::term::say(format_args!($($t)*), true) };
}
macro_rules! say_raw {
    ($($t:tt)*) => { $crate::term::say(format_args!($($t)*), false) };
}
/// A line to standard error, control bytes escaped.
macro_rules! warn {
    ($($t:tt)*) => { $crate::term::warn(format_args!($($t)*)) };
}

mod alias;
pub mod args;
mod cleanup;
mod consistency;
pub mod edges;
mod export;
mod inspect;
mod quality_cmd;
mod render_cmd;
mod report;
mod safe_io;
mod size;
mod stages;
mod term;

/// The chain in memory, as `reseq run` wires it, for the xtask and the cross-crate tests.
pub use stages::{chain, Loaded, PoseDistances, RunSettings, Source};
mod stdin;

use anyhow::Result;
use clap::Parser;
use std::process::ExitCode;

/// An error in writing an output (disk full, permission): exit status 1, not 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct OutputError(pub String);

/// The whole command: parse, run, print the error, return the exit status.
pub fn main() -> ExitCode {
    let cli = match args::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            if let Some(message) = negative_value(&e) {
                warn!("error: {message}");
                return ExitCode::from(2);
            }
            // clap prints help/version to stdout with status 0, usage errors with status 2.
            // Help into a full device is a failure (exit 1); into a closed pipe, a quiet end.
            if let Err(written) = e.print() {
                if !e.use_stderr() && written.kind() != std::io::ErrorKind::BrokenPipe {
                    warn!("error: cannot write the help to standard output: {written}");
                    return ExitCode::from(1);
                }
            }
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    cleanup::install();
    match run(cli) {
        Ok(()) => match term::stdout_outcome() {
            None => ExitCode::SUCCESS,
            Some(message) => {
                warn!("error: {message}");
                ExitCode::from(1)
            }
        },
        Err(e) => {
            warn!("error: {e:#}");
            ExitCode::from(exit_status(&e))
        }
    }
}

/// The exit status of a failure (README, "Exit status"): 1 for what the input does not
/// explain — an output that could not be written ([`OutputError`]), a disk that fails a read
/// or a write (EIO, ENOSPC, EFBIG, EDQUOT, EROFS), a process limit (EMFILE, ENFILE, threads
/// or address space that cannot be had), an eigensolver that did not converge, a
/// preview that could not be drawn or encoded, or that does not decode once written — and 2
/// for bad usage or bad input (everything else: every stage error names the input or
/// setting that caused it).
fn exit_status(e: &anyhow::Error) -> u8 {
    use reseq_mds::MdsError;
    use reseq_render::RenderError;
    // EIO, ENFILE, EMFILE, EFBIG, ENOSPC, EROFS, EDQUOT: the disk's or the process's
    // limits, not the input's fault.
    const DISK_FAULTS: [i32; 7] = [5, 23, 24, 27, 28, 30, 122];
    let internal = e.chain().any(|c| {
        c.downcast_ref::<OutputError>().is_some()
            || c.downcast_ref::<stages::ResourceError>().is_some()
            || c.downcast_ref::<std::io::Error>()
                .and_then(std::io::Error::raw_os_error)
                .is_some_and(|code| DISK_FAULTS.contains(&code))
            || matches!(
                c.downcast_ref::<MdsError>(),
                Some(MdsError::Eigen { .. } | MdsError::NotConverged { .. })
            )
            || matches!(
                c.downcast_ref::<RenderError>(),
                Some(
                    RenderError::Write { .. }
                        | RenderError::Draw(_)
                        | RenderError::Encode { .. }
                        | RenderError::Decode { .. }
                )
            )
    });
    if internal {
        1
    } else {
        2
    }
}

/// clap reads a negative number after a flag as an unknown flag and suggests `-- -1`,
/// which does not work for a flag's value: say what the values are instead.
fn negative_value(e: &clap::Error) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    if e.kind() != ErrorKind::UnknownArgument {
        return None;
    }
    let Some(ContextValue::String(arg)) = e.get(ContextKind::InvalidArg) else { return None };
    arg.parse::<f64>().ok().filter(|v| *v < 0.0)?;
    Some(format!(
        "unexpected `{arg}`: reseq's counts, sizes and frame numbers are 0 or more (see \
         `reseq --help`)"
    ))
}

/// The outputs a command names, each with whether it is a folder: checked before any input
/// is read, so that a refused output costs nothing and leaves nothing.
fn outputs(c: &args::Command) -> Vec<(&std::path::Path, bool)> {
    use args::Command as C;
    match c {
        C::Run(a) => vec![(&a.out, true)],
        C::Demo(a) => vec![(&a.out, true)],
        C::Parse(a) => vec![(&a.out, false)],
        C::Tangent(a) => vec![(&a.out, false)],
        C::Metric(a) => vec![(&a.out, false)],
        C::Graph(a) => vec![(&a.out, false)],
        C::Geodesic(a) => vec![(&a.out, false)],
        C::Mds(a) => vec![(&a.out, false)],
        C::Sequence(a) => vec![(&a.out, false)],
        C::Postprocess(a) => vec![(&a.out, false)],
        C::WriteBvh(a) => vec![(&a.out, false)],
        C::Export(a) => vec![(&a.out, false)],
        C::Render(a) => a.out.iter().chain(&a.sheet).map(|p| (p, false)).collect(),
        C::Plot(a) => a.out.iter().map(|p| (p, true)).collect(),
        C::Man(a) => a.out.iter().map(|p| (p, false)).collect(),
        C::MinK(_) | C::Inspect(_) | C::Quality(_) | C::Completions(_) => vec![],
    }
    .into_iter()
    .map(|(p, folder)| (p.as_ref(), folder))
    .collect()
}

fn run(cli: args::Cli) -> Result<()> {
    // Outputs against inputs first: a refused alias costs nothing.
    alias::check(&cli.command)?;
    // Before any parallel stage: rayon's own pool would panic where threads cannot start.
    if !matches!(cli.command, args::Command::Completions(_) | args::Command::Man(_)) {
        stages::set_threads(cli.threads)?;
    }
    safe_io::set_follow_symlinks(cli.follow_symlinks);
    for (path, folder) in outputs(&cli.command) {
        if folder {
            safe_io::output_dir(path)?;
        } else {
            let target = safe_io::output_file(path)?;
            // Temporaries a killed reseq left beside this output go now.
            if let Some(dir) = target.parent() {
                cleanup::sweep_stale(if dir.as_os_str().is_empty() { ".".as_ref() } else { dir });
            }
        }
    }
    match cli.command {
        args::Command::Run(a) => stages::run_all(&a),
        args::Command::Demo(a) => stages::demo(&a),
        args::Command::Parse(a) => stages::cmd_parse(&a),
        args::Command::Tangent(a) => stages::cmd_tangent(&a),
        args::Command::Metric(a) => stages::cmd_metric(&a),
        args::Command::Graph(a) => stages::cmd_graph(&a),
        args::Command::Geodesic(a) => stages::cmd_geodesic(&a),
        args::Command::Mds(a) => stages::cmd_mds(&a),
        args::Command::Sequence(a) => stages::cmd_sequence(&a),
        args::Command::Postprocess(a) => stages::cmd_postprocess(&a),
        args::Command::WriteBvh(a) => stages::cmd_write_bvh(&a),
        args::Command::MinK(a) => stages::cmd_min_k(&a),
        args::Command::Inspect(a) => inspect::inspect(&a.artifact, a.json),
        args::Command::Export(a) => export::export(&a),
        args::Command::Quality(a) => quality_cmd::run(&a),
        args::Command::Render(a) => render_cmd::render(&a),
        args::Command::Plot(a) => render_cmd::plot(&a),
        args::Command::Completions(a) => {
            use clap::CommandFactory;
            // Into memory first: clap_complete panics on a failed write, stdout may be closed.
            let mut script = Vec::new();
            clap_complete::generate(a.shell, &mut args::Cli::command(), "reseq", &mut script);
            print_bytes(&script, "the completion script")
        }
        args::Command::Man(a) => man(a.out.as_deref()),
    }
}

/// Writes generated text to stdout; a full stdout is an I/O error (exit 1), a closed pipe
/// a quiet end (see `term`).
fn print_bytes(bytes: &[u8], what: &str) -> Result<()> {
    term::write_stdout(bytes);
    if let Some(message) = term::stdout_outcome() {
        return Err(OutputError(format!("{message} (writing {what})")).into());
    }
    Ok(())
}

/// `reseq man`: the manual page of the whole command line, in roff.
fn man(out: Option<&std::path::Path>) -> Result<()> {
    use anyhow::Context;
    use clap::CommandFactory;
    let mut page = Vec::new();
    clap_mangen::Man::new(args::Cli::command())
        .render(&mut page)
        .context("cannot render the manual page")?;
    match out {
        Some(path) => {
            safe_io::write_file(path, &page)?;
            say!("wrote {}", path.display());
        }
        None => print_bytes(&page, "the manual page")?,
    }
    Ok(())
}

#[cfg(test)]
mod exit_status_tests {
    use super::exit_status;
    use anyhow::{anyhow, Context};

    /// One failure of each class, as the stages raise them (wrapped in the context the CLI
    /// adds on the way out, which must not hide the class).
    #[test]
    fn each_class_of_failure_has_its_status() {
        let not_converged = reseq_mds::MdsError::NotConverged {
            n: 3000,
            pairs: 4,
            iterations: 300,
            residual: 1e-3,
            tolerance: 1e-9,
        };
        let e = Err::<(), _>(not_converged).context("mds stage on geodesics.art").unwrap_err();
        assert_eq!(exit_status(&e), 1, "{e:#}");
        let full = std::io::Error::from_raw_os_error(28);
        let e = Err::<(), _>(full).context("cannot write out.bvh").unwrap_err();
        assert_eq!(exit_status(&e), 1, "{e:#}");
        let e = anyhow::Error::new(super::OutputError("cannot write to stdout".into()));
        assert_eq!(exit_status(&e), 1);
        // The process's limits: too many open files, threads that cannot start.
        for code in [23, 24] {
            let limit = std::io::Error::from_raw_os_error(code);
            let e = Err::<(), _>(limit).context("cannot read walk.bvh").unwrap_err();
            assert_eq!(exit_status(&e), 1, "{e:#}");
        }
        let threads = crate::stages::ResourceError("cannot start 2 worker threads".into());
        assert_eq!(exit_status(&anyhow::Error::new(threads)), 1);
        let draw = reseq_render::RenderError::Draw("the font failed".into());
        assert_eq!(exit_status(&anyhow::Error::new(draw)), 1);
        let written = reseq_render::gif_info(b"GIF89a").unwrap_err();
        assert_eq!(exit_status(&anyhow::Error::new(written)), 1);
        // Bad input and bad settings.
        let missing = std::io::Error::from(std::io::ErrorKind::NotFound);
        assert_eq!(exit_status(&Err::<(), _>(missing).context("clip.bvh").unwrap_err()), 2);
        let bad = reseq_mds::MdsError::DimsOutOfRange(0);
        assert_eq!(exit_status(&anyhow::Error::new(bad)), 2);
        let e = reseq_graph::GraphError::Disconnected { components: 3, k: 4, min_k: 9 };
        assert_eq!(exit_status(&anyhow::Error::new(e)), 2);
        assert_eq!(exit_status(&anyhow!("--start 900 is past the last frame")), 2);
    }
}
