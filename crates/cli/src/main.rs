//! `reseq`: re-sequence motion capture through a learned manifold.
//!
//! This binary only parses arguments and wires the stage crates together; every computation
//! lives in a stage crate, and every stage boundary is an artifact file.

mod args;
mod export;
mod inspect;
mod quality_cmd;
mod render_cmd;
mod report;
mod stages;

use anyhow::Result;
use clap::Parser;
use std::process::ExitCode;

/// An error in writing an output (disk full, permission): exit status 1, not 2.
#[derive(Debug)]
pub struct OutputError(pub String);

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for OutputError {}

fn main() -> ExitCode {
    let cli = match args::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout with status 0, usage errors with status 2.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let internal = e.chain().any(|c| c.downcast_ref::<OutputError>().is_some());
            ExitCode::from(if internal { 1 } else { 2 })
        }
    }
}

fn run(cli: args::Cli) -> Result<()> {
    if let Some(threads) = cli.threads {
        stages::set_threads(threads)?;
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
        args::Command::Inspect(a) => inspect::inspect(&a.artifact),
        args::Command::Export(a) => export::export(&a),
        args::Command::Quality(a) => quality_cmd::run(&a),
        args::Command::Render(a) => render_cmd::render(&a),
        args::Command::Plot(a) => render_cmd::plot(&a),
    }
}
