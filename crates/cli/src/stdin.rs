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
pub fn read(limit: u64) -> Result<Vec<u8>> {
    use reseq_artifacts::input::{read_limited_stream, InputError};
    read_limited_stream(std::io::stdin().lock(), limit).map_err(|e| match e {
        InputError::Io(e) => anyhow!("cannot read {NAME}: {e}"),
        e @ InputError::TooLarge { .. } => {
            anyhow!("{NAME}: {e} for an input file (raise the limit with --max-file-bytes)")
        }
    })
}

/// The kind of a clip from standard input: from `--format` (for asf-amc, the .amc when an
/// .asf came before it on the command line), else from its content.
pub fn kind(bytes: &[u8], format: Option<InputFormat>, after_asf: bool) -> Result<Kind> {
    match format {
        Some(InputFormat::Bvh) => Ok(Kind::Bvh),
        Some(InputFormat::AsfAmc) => Ok(if after_asf { Kind::Amc } else { Kind::Asf }),
        None => sniff(bytes).ok_or_else(|| {
            anyhow!(
                "{NAME}: cannot tell its format (a BVH starts with HIERARCHY, an .asf has a \
                 :bonedata section, an .amc holds :FULLY-SPECIFIED or numbered frames); give \
                 --format bvh|asf-amc"
            )
        }),
    }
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
    if first.chars().next().is_some_and(|c| c.is_ascii_digit()) {
        return Some(Kind::Amc);
    }
    for l in lines {
        let word = l.split_whitespace().next().unwrap_or("").to_ascii_lowercase();
        match word.as_str() {
            ":bonedata" | ":root" | ":hierarchy" => return Some(Kind::Asf),
            ":fully-specified" | ":degrees" | ":radians" => return Some(Kind::Amc),
            _ if word.starts_with(|c: char| c.is_ascii_digit()) => return Some(Kind::Amc),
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
    }

    #[test]
    fn the_format_flag_wins_and_asf_amc_follows_the_position() {
        assert_eq!(kind(b"junk", Some(InputFormat::Bvh), false).unwrap(), Kind::Bvh);
        assert_eq!(kind(b"junk", Some(InputFormat::AsfAmc), false).unwrap(), Kind::Asf);
        assert_eq!(kind(b"junk", Some(InputFormat::AsfAmc), true).unwrap(), Kind::Amc);
        let e = kind(b"junk", None, false).unwrap_err().to_string();
        assert!(e.contains("<stdin>") && e.contains("--format"), "{e}");
    }
}
