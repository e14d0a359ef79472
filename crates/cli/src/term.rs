//! What reseq prints: standard output that a closed pipe or a full device cannot turn into a
//! panic, and text a terminal can show whatever bytes a file put in a name.
//!
//! - Every line of standard output goes through [`say`] (the `say!` macro). A write that
//!   fails does not stop the command (its outputs are files, written or not on their own);
//!   the first failure is remembered and decides the exit: a closed pipe (EPIPE, `| head`)
//!   is a quiet success, as `head` expects of the writer it stopped reading; any other error
//!   (ENOSPC on `> /dev/full`) is exit 1 with a sentence on standard error.
//! - Text from files (joint names, a forged artifact's settings) may hold control bytes: an
//!   escape sequence would clear the screen or retitle the window. [`printable`] shows
//!   them as `\x1b`, `\u{202e}`; every line printed and every error message goes through it.

use std::fmt::Write as _;
use std::io::Write;
use std::sync::Mutex;

/// The first failed write to standard output, if any.
static STDOUT_FAILED: Mutex<Option<std::io::ErrorKind>> = Mutex::new(None);
static STDOUT_ERROR: Mutex<Option<String>> = Mutex::new(None);

/// Writes one line (or, with `newline` false, the text as it is) to standard output, through
/// [`printable`]. A failure is remembered for [`stdout_outcome`], never a panic.
pub fn say(args: std::fmt::Arguments<'_>, newline: bool) {
    let mut text = printable(&args.to_string());
    if newline {
        text.push('\n');
    }
    write_stdout(text.as_bytes());
}

/// Writes bytes to standard output as they are (a manual page, a completion script), with
/// the same handling of failures as [`say`].
pub fn write_stdout(bytes: &[u8]) {
    if STDOUT_FAILED.lock().unwrap_or_else(|e| e.into_inner()).is_some() {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(bytes).and_then(|()| out.flush()) {
        remember_stdout_error(&e);
    }
}

/// Remembers a failed write to standard output (the first one only).
pub fn remember_stdout_error(e: &std::io::Error) {
    let mut failed = STDOUT_FAILED.lock().unwrap_or_else(|e| e.into_inner());
    if failed.is_none() {
        *failed = Some(e.kind());
        *STDOUT_ERROR.lock().unwrap_or_else(|e| e.into_inner()) = Some(e.to_string());
    }
}

/// What the failures of standard output make of a command that otherwise succeeded: `None`
/// when nothing failed or the reader closed the pipe (a quiet success), else the sentence of
/// an exit-1 failure.
pub fn stdout_outcome() -> Option<String> {
    let failed = *STDOUT_FAILED.lock().unwrap_or_else(|e| e.into_inner());
    match failed {
        None | Some(std::io::ErrorKind::BrokenPipe) => None,
        Some(_) => {
            let e = STDOUT_ERROR.lock().unwrap_or_else(|e| e.into_inner()).clone();
            Some(format!("cannot write to standard output: {}", e.unwrap_or_default()))
        }
    }
}

/// Writes a line to standard error through [`printable`]; a failure there has nowhere to be
/// told and is ignored.
pub fn warn(args: std::fmt::Arguments<'_>) {
    let text = printable(&args.to_string()) + "\n";
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// `text` with every character a terminal would act on rather than show escaped: C0 and C1
/// controls but newline and tab, DEL, and the bidirectional overrides and isolates (which
/// reorder what follows them). Plain text is returned unchanged.
pub fn printable(text: &str) -> String {
    let hostile = |c: char| {
        (c.is_control() && c != '\n' && c != '\t')
            || ('\u{202a}'..='\u{202e}').contains(&c)
            || ('\u{2066}'..='\u{2069}').contains(&c)
    };
    if !text.chars().any(hostile) {
        return text.to_owned();
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if !hostile(c) {
            out.push(c);
        } else if (c as u32) < 0x100 {
            let _ = write!(out, "\\x{:02x}", c as u32);
        } else {
            let _ = write!(out, "\\u{{{:x}}}", c as u32);
        }
    }
    out
}

/// A number as a person reads it: up to 6 significant digits, in scientific notation when
/// it is very large or very small (`1e-300`, not 300 zeros; `1e308`, not 309 digits).
pub fn number(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return v.to_string();
    }
    let a = v.abs();
    if (1e-4..1e9).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        // Up to 6 significant digits: the shortest form that reads back as v, when shorter.
        let shortest = v.to_string();
        return if shortest.len() <= s.len() { shortest } else { s.to_owned() };
    }
    let s = format!("{v:.5e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
            format!("{m}e{e}")
        }
        None => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_bytes_are_shown_not_obeyed() {
        assert_eq!(printable("Hips"), "Hips");
        assert_eq!(printable("a\u{1b}[2Jb"), "a\\x1b[2Jb");
        assert_eq!(printable("\u{1b}]0;owned\u{7}"), "\\x1b]0;owned\\x07");
        assert_eq!(printable("x\u{9b}y\u{7f}"), "x\\x9by\\x7f");
        assert_eq!(printable("abc\u{202e}def"), "abc\\u{202e}def");
        assert_eq!(printable("line\n\tnext"), "line\n\tnext");
        assert_eq!(printable("caf\u{e9} \u{b7}"), "caf\u{e9} \u{b7}");
    }

    #[test]
    fn numbers_read_at_their_limits() {
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(number(1e308), "1e308");
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(0.5), "0.5");
        assert_eq!(number(1.0), "1");
        assert_eq!(number(-2.25), "-2.25");
        assert_eq!(number(0.1 + 0.2), "0.3");
        assert_eq!(number(123456.0), "123456");
        assert_eq!(number(1.5e-7), "1.5e-7");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(f64::INFINITY), "inf");
    }
}
