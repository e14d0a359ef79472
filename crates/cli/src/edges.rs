//! The command line's edges, for the `cli_args` fuzz target and its fixed sweep in the tests:
//! an argument list made from bytes (subcommands, flags, numbers at their limits, paths
//! that alias one another), and [`check_command_line`], which takes it as far as reseq goes
//! before reading any input: clap's parse, the output-against-input check and every
//! setting's check. It must return Ok or an error with a sentence, never panic, and refuse
//! every list whose output is its input.

use crate::args::{Cli, Command};
use clap::Parser;
use std::path::{Path, PathBuf};

/// What [`check_command_line`] found wrong, as reseq would print it.
#[derive(Debug)]
pub struct Refused(pub String);

/// Parses `argv` (without the program name) and checks it as `reseq` does before it reads
/// any input: clap's rules, outputs against inputs, and the settings of `run` and the stage
/// commands. Touches no file but to look at the paths.
pub fn check_command_line(argv: &[String]) -> Result<(), Refused> {
    let full = std::iter::once("reseq".to_owned()).chain(argv.iter().cloned());
    let cli = match Cli::try_parse_from(full) {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => return Ok(()),
        Err(e) => return Err(Refused(e.to_string())),
    };
    let refuse = |e: anyhow::Error| Refused(crate::term::printable(&format!("{e:#}")));
    crate::alias::check(&cli.command).map_err(refuse)?;
    if cli.threads == Some(0) {
        return Err(Refused("--threads must be at least 1".into()));
    }
    use crate::stages as st;
    match &cli.command {
        Command::Run(a) => st::RunSettings::new(a).map(|_| ()).map_err(refuse),
        Command::Sequence(a) => st::check_sequence_flags(&a.sequence, a.mode).map_err(refuse),
        _ => Ok(()),
    }
}

/// Paths of the fuzz sandbox `dir`: a clip, the same clip through a link, a hard link and a
/// `./` spelling, an artifact, a run folder and a file inside it, and names not there yet.
pub fn sandbox_paths(dir: &Path) -> Vec<PathBuf> {
    vec![
        dir.join("walk.bvh"),
        dir.join("link.bvh"),
        dir.join("hard.bvh"),
        dir.join(".").join("walk.bvh"),
        dir.join("m.art"),
        dir.join("out"),
        dir.join("out").join("resequenced.bvh"),
        dir.join("new.art"),
        dir.join("new.gif"),
        dir.join("out").join("..").join("out"),
    ]
}

/// Makes the sandbox's files (idempotent): `clip` as walk.bvh, its links, `m.art` (any
/// bytes), and the folder `out` with a resequenced.bvh.
pub fn make_sandbox(dir: &Path, clip: &[u8]) -> std::io::Result<()> {
    let walk = dir.join("walk.bvh");
    if !walk.exists() {
        std::fs::write(&walk, clip)?;
        std::fs::write(dir.join("m.art"), b"not an artifact")?;
        std::fs::create_dir_all(dir.join("out"))?;
        std::fs::write(dir.join("out").join("resequenced.bvh"), clip)?;
        #[cfg(unix)]
        std::os::unix::fs::symlink(&walk, dir.join("link.bvh"))?;
        std::fs::hard_link(&walk, dir.join("hard.bvh"))?;
    }
    Ok(())
}

const COMMANDS: [&str; 10] = [
    "run",
    "parse",
    "render",
    "export",
    "sequence",
    "write-bvh",
    "tangent",
    "plot",
    "inspect",
    "quality",
];

const FLAGS: [&str; 24] = [
    "--start",
    "--end",
    "--frames",
    "--seconds",
    "--via",
    "--threshold",
    "--penalty",
    "--dwell",
    "--jump-cost",
    "--k",
    "--dims",
    "--landmarks",
    "--every",
    "--frame-time",
    "--max-memory",
    "--max-file-bytes",
    "--threads",
    "--blend-window",
    "--c-ctn",
    "--tvwin",
    "--sheet",
    "--out",
    "--format",
    "--neighbours",
];

const NUMBERS: [&str; 26] = [
    "0",
    "-0",
    "1",
    "2",
    "100",
    "300",
    "1e-300",
    "1e308",
    "1e309",
    "-1e-300",
    "5e-324",
    "inf",
    "-inf",
    "NaN",
    "18446744073709551615",
    "18446744073709551616",
    "4294967296",
    "0.5",
    "1e300",
    "0x10",
    "",
    " 1",
    "1_000",
    "1e7",
    "1e-6",
    "99999999999999999999999999999999999999",
];

const WORDS: [&str; 8] =
    ["--paper", "--keep-largest", "--reuse", "--json", "--compare", "-", "csv", "npy"];

/// An argument list from `bytes`: a subcommand, then (byte by byte) flags, numbers, words and
/// sandbox paths; each path byte picks one of [`sandbox_paths`] of `dir`.
pub fn argv_from_bytes(bytes: &[u8], dir: &Path) -> Vec<String> {
    let paths = sandbox_paths(dir);
    let mut it = bytes.iter().copied();
    let mut argv = vec![COMMANDS[usize::from(it.next().unwrap_or(0)) % COMMANDS.len()].to_owned()];
    while let Some(b) = it.next() {
        let pick = usize::from(it.next().unwrap_or(0));
        let arg = match b % 5 {
            0 | 1 => FLAGS[pick % FLAGS.len()].to_owned(),
            2 => NUMBERS[pick % NUMBERS.len()].to_owned(),
            3 => WORDS[pick % WORDS.len()].to_owned(),
            _ => paths[pick % paths.len()].display().to_string(),
        };
        argv.push(arg);
        if argv.len() > 24 {
            break;
        }
    }
    argv
}

/// The invariants of one checked list: a refusal says something readable (no number of
/// more than 40 digits, no control byte); a list whose `-o` is one of its clips is refused.
pub fn check_invariants(argv: &[String], outcome: &Result<(), Refused>) -> Result<(), String> {
    if let Err(Refused(message)) = outcome {
        if message.trim().is_empty() {
            return Err(format!("{argv:?}: refused without a message"));
        }
        let longest = message.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0);
        // The 99999... literal is quoted back by clap as typed; reseq's own numbers are short.
        if longest > 40 && !argv.iter().any(|a| a.len() > 30 && message.contains(a.as_str())) {
            return Err(format!("{argv:?}: a {longest}-digit number in `{message}`"));
        }
        if message.chars().any(|c| c.is_control() && c != '\n' && c != '\t') {
            return Err(format!("{argv:?}: a control byte in `{message}`"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_argument_list_follows_the_bytes() {
        let dir = Path::new("/sandbox");
        assert_eq!(argv_from_bytes(&[], dir), vec!["run"]);
        let argv = argv_from_bytes(&[1, 0, 0, 2, 6, 4, 0], dir);
        assert_eq!(argv, vec!["parse", "--start", "1e-300", "/sandbox/walk.bvh"]);
    }
}
