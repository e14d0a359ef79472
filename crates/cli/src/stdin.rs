//! A clip given as `-`: read from standard input through the bounded reader, its format
//! given by `--format` or told from its first keywords.

use crate::args::InputFormat;
use anyhow::{anyhow, bail, Result};
use std::path::Path;

/// How a clip from standard input is named in messages, settings and `Motion::sources`.
pub const NAME: &str = "<stdin>";

/// What a clip's text is, as its file extension would say.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Bvh,
    Asf,
    Amc,
}

/// True for the path `-`.
pub fn is_stdin(p: &Path) -> bool {
    p.as_os_str() == "-"
}

/// Refuses a command line that names `-` more than once: standard input is read once.
pub fn check_once(paths: &[std::path::PathBuf]) -> Result<()> {
    if paths.iter().filter(|p| is_stdin(p)).count() > 1 {
        bail!("`-` (standard input) is given more than once; it can be read only once");
    }
    Ok(())
}

/// All of standard input, refused as soon as more than `limit` bytes have come out of it.
/// `flag`: the flag of the command that raises the limit (None: the command has none).
pub fn read(limit: u64, flag: Option<&str>) -> Result<Vec<u8>> {
    read_from(std::io::stdin().lock(), limit, flag)
}

/// [`read`] from any stream (the tests give it a slice).
fn read_from(stream: impl std::io::Read, limit: u64, flag: Option<&str>) -> Result<Vec<u8>> {
    use reseq_artifacts::input::{read_limited_stream, InputError};
    read_limited_stream(stream, limit).map_err(|e| match e {
        InputError::Io(e) => anyhow!("cannot read {NAME}: {e}"),
        e @ InputError::TooLarge { .. } => match flag {
            Some(flag) => anyhow!("{NAME}: {e} for an input file (raise the limit with {flag})"),
            None => anyhow!("{NAME}: {e} for an input file (this command has no flag to raise it)"),
        },
    })
}

/// The kind of a clip from standard input: from `--format` (for asf-amc, the .amc when an
/// .asf came before it on the command line), else from its content.
pub fn kind(bytes: &[u8], format: Option<InputFormat>, after_asf: bool) -> Result<Kind> {
    match format {
        Some(InputFormat::Bvh) => Ok(Kind::Bvh),
        Some(InputFormat::AsfAmc) => Ok(if after_asf { Kind::Amc } else { Kind::Asf }),
        None if bytes.iter().all(u8::is_ascii_whitespace) => bail!(
            "{NAME} is empty{}: nothing came on standard input (pipe a clip into it, or give \
             a file name instead of `-`)",
            if bytes.is_empty() { "" } else { " (only white space)" }
        ),
        None if !looks_like_text(bytes) => bail!(
            "{NAME} is not a clip: its first bytes are binary (a BVH, .asf or .amc is text); \
             give a clip, or --format bvh|asf-amc"
        ),
        None => sniff(bytes).ok_or_else(|| {
            anyhow!(
                "{NAME}: cannot tell its format (a BVH starts with HIERARCHY, an .asf has a \
                 :bonedata section, an .amc holds :FULLY-SPECIFIED or numbered frames); give \
                 --format bvh|asf-amc"
            )
        }),
    }
}

/// True when the first 4 KiB are text: no NUL, and no more than 1 in 100 other control
/// bytes or invalid UTF-8 (a clip is text; random or binary bytes are not).
fn looks_like_text(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    if head.contains(&0) {
        return false;
    }
    let text = String::from_utf8_lossy(head);
    let odd = text
        .chars()
        .filter(|&c| c == '\u{fffd}' || (c.is_control() && !c.is_ascii_whitespace()))
        .count();
    odd * 100 <= text.chars().count()
}

/// Tells a clip's kind from its first keywords: `HIERARCHY` first is a BVH; a `:bonedata`
/// (or `:root`) section is an .asf; `:fully-specified`, `:degrees` or a frame number first
/// is an .amc. `None` when nothing says.
pub fn sniff(bytes: &[u8]) -> Option<Kind> {
    let text = String::from_utf8_lossy(bytes.get(..64 * 1024).unwrap_or(bytes));
    let text = text.trim_start_matches('\u{feff}');
    let mut lines =
        text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')).peekable();
    let first = lines.peek()?;
    if first.split_whitespace().next()?.eq_ignore_ascii_case("HIERARCHY") {
        return Some(Kind::Bvh);
    }
    // An .amc frame starts with a line that is just its number.
    if first.parse::<u64>().is_ok() {
        return Some(Kind::Amc);
    }
    for l in lines {
        let word = l.split_whitespace().next().unwrap_or("").to_ascii_lowercase();
        match word.as_str() {
            ":bonedata" | ":root" | ":hierarchy" => return Some(Kind::Asf),
            ":fully-specified" | ":degrees" | ":radians" => return Some(Kind::Amc),
            _ if l.parse::<u64>().is_ok() => return Some(Kind::Amc),
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_formats_are_told_apart() {
        assert_eq!(sniff(b"\xef\xbb\xbf\n  HIERARCHY\nROOT Hips\n"), Some(Kind::Bvh));
        assert_eq!(sniff(b"hierarchy\n"), Some(Kind::Bvh));
        assert_eq!(
            sniff(b"# AST/ASF file\n:version 1.10\n:name VICON\n:units\n  mass 1.0\n:root\n"),
            Some(Kind::Asf)
        );
        assert_eq!(
            sniff(b"#!OML:ASF\n:FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0\n"),
            Some(Kind::Amc)
        );
        assert_eq!(sniff(b"1\nroot 0 0 0 0 0 0\n"), Some(Kind::Amc));
        assert_eq!(sniff(b"Frames: 3\n"), None);
        assert_eq!(sniff(b""), None);
        // Random bytes that happen to hold digits are no .amc.
        assert_eq!(sniff(b"7\xf3\x91zq\n42x\n"), None);
        assert_eq!(sniff(b"#!OML:ASF\n12\nroot 0 0 0\n"), Some(Kind::Amc));
    }

    #[test]
    fn the_limit_is_advised_only_where_a_flag_raises_it() {
        let e = read_from(&b"HIERARCHY 12345"[..], 4, Some("--max-file-bytes")).unwrap_err();
        assert!(e.to_string().contains("raise the limit with --max-file-bytes"), "{e}");
        // `reseq quality -` has no such flag: it is not advised.
        let e = read_from(&b"HIERARCHY 12345"[..], 4, None).unwrap_err().to_string();
        assert!(!e.contains("--max-file-bytes"), "{e}");
        assert!(e.contains("for an input file (this command has no flag to raise it)"), "{e}");
        assert_eq!(read_from(&b"abc"[..], 4, None).unwrap(), b"abc");
    }

    #[test]
    fn the_format_flag_wins_and_asf_amc_follows_the_position() {
        assert_eq!(kind(b"junk", Some(InputFormat::Bvh), false).unwrap(), Kind::Bvh);
        assert_eq!(kind(b"junk", Some(InputFormat::AsfAmc), false).unwrap(), Kind::Asf);
        assert_eq!(kind(b"junk", Some(InputFormat::AsfAmc), true).unwrap(), Kind::Amc);
        let e = kind(b"junk", None, false).unwrap_err().to_string();
        assert!(e.contains("<stdin>") && e.contains("--format"), "{e}");
        let e = kind(b"", None, false).unwrap_err().to_string();
        assert!(e.contains("<stdin> is empty"), "{e}");
        let e = kind(b" \n\t", None, false).unwrap_err().to_string();
        assert!(e.contains("<stdin> is empty (only white space)"), "{e}");
        let e = kind(b"1\x00\x9f\xffroot", None, false).unwrap_err().to_string();
        assert!(e.contains("binary"), "{e}");
    }
}
