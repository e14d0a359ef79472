//! Every user-facing error message has a test that reads it (issue 13).
//!
//! The message templates are read from the library and binary sources (`crates/*/src`, outside
//! test code): `#[error("...")]`, `bail!("...")`, `anyhow!("...")`, `.context("...")` and
//! `.with_context(|| format!("..."))`. A template counts as read when its longest literal run
//! (the text between `{...}` placeholders, whitespace-normalised) appears inside a string
//! literal of some test source: `crates/*/tests/**`, `tests/*.rs`, and the `#[cfg(test)]` code
//! of `crates/*/src` (inline modules and the files they load). This file is not a test source
//! for the purpose, so the allow-list below cannot read its own entries.
//!
//! The extractor is a small Rust lexer (comments, normal, raw and byte strings with escapes and
//! `\` line continuations, char literals versus lifetimes), so a message inside a comment or a
//! test module is not mistaken for a shipped one; it is unit-tested below on known inputs.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// A template must have a literal run at least this long (after whitespace normalisation) to
/// be matched by its longest run alone; a shorter message is matched by its whole literal text
/// (every run, in order, in one test string), which is then the only distinctive thing it has.
const DISTINCTIVE: usize = 10;

/// Messages no user input can reach: internal invariants. Each entry is (the template's
/// needles as the failure list prints them, joined by " | " when there are several, and why
/// no input reaches it). Keep this short.
const UNREACHABLE: &[(&str, &str)] = &[
    (
        "the BVH parser bvh_anim panicked on text the validator accepted",
        "built only with the non-default feature reseq-mocap/bvh-anim-cross-check, and then only \
         if reseq's own validator and bvh_anim disagree: an internal invariant, not an input",
    ),
    (
        "the BVH parser bvh_anim rejected text the validator accepted",
        "as above: the cross-check feature, and a disagreement of the two parsers",
    ),
    (
        "the BVH parser bvh_anim disagrees with the validator",
        "as above: the cross-check feature, and a disagreement of the two parsers",
    ),
    ("cannot render the manual page", "clap_mangen writing into a Vec<u8>, which cannot fail"),
    (
        "the demo's own settings do not parse",
        "the demo's flags are constants of the binary (the demo test runs them)",
    ),
    ("cannot render report.json", "serde_json of a plain derived struct, which cannot fail"),
    (
        "cannot encode",
        "bincode's serde encoder fails only on I/O (the \"cannot write\" message) or on sequences \
         of unknown length, which reseq's derived payloads never hold; the streaming writer's two \
         checks and the CLI's digest (into io::sink, of headers made by each payload's own \
         stage) are invariants",
    ),
    (
        "the eigendecomposition of the",
        "faer's symmetric eigensolver on a finite matrix (check_geodesics bounds every entry): \
         its QR iteration has 32 n^2 sweeps where finite input needs about 2 n, and the \
         eigenvalues of a finite symmetric matrix are finite",
    ),
    ("no clip given", "clap requires one clip, and an .asf alone is refused before this line"),
    (
        "lists two rotation channels about one axis, so its computed rotation cannot be written \
         as Euler angles",
        "postprocess validates the source first, which refuses a channel listed twice, and \
         joint_angles has angles for distinct rotation axes (non-finite ones are the \
         non-finite-channel message)",
    ),
    (
        "drawing failed",
        "plotters draws into a String and a buffer of the figure's size with the shipped font \
         registered: no backend or font error (extreme values draw: extreme_values_still_draw)",
    ),
    (
        "encoding | failed",
        "the GIF (fixed palette, frames cut inside the screen) and PNG (a valid pixmap) \
         encoders write into a Vec; bytes that do not decode are RenderError::Decode",
    ),
    (
        "frames is more than a neighbour list can number (4294967295",
        "needs over 4294967295 frames, which no clip within the file-size and memory limits has",
    ),
];

/// Messages that an input may reach but that no test reads yet: the work left (issue 13).
/// Shrink-only: the test fails when one of them becomes read, so that it leaves this list.
const NOT_YET_READ: &[&str] = &[];

// ---------- the lexer ----------

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    /// A string literal's decoded text.
    Str(String),
    Punct(char),
    /// Numbers, chars, lifetimes: nothing the extractor looks at.
    Other,
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    line: usize,
}

fn is_ident_start(c: char) -> bool {
    c == '_' || c.is_alphabetic()
}

fn is_ident_char(c: char) -> bool {
    c == '_' || c.is_alphanumeric()
}

/// Decodes the escapes of a (non-raw) string literal body, `\` + newline included.
fn unescape(body: &[char]) -> String {
    let mut out = String::new();
    let mut i = 0;
    while i < body.len() {
        let c = body[i];
        if c != '\\' || i + 1 == body.len() {
            out.push(c);
            i += 1;
            continue;
        }
        let e = body[i + 1];
        i += 2;
        match e {
            'n' => out.push('\n'),
            't' => out.push('\t'),
            'r' => out.push('\r'),
            '0' => out.push('\0'),
            '\\' | '"' | '\'' => out.push(e),
            'x' => {
                let hex: String = body[i..(i + 2).min(body.len())].iter().collect();
                if let Ok(v) = u8::from_str_radix(&hex, 16) {
                    out.push(char::from(v));
                }
                i += 2;
            }
            'u' => {
                // \u{XXXX}
                let close = body[i..].iter().position(|&c| c == '}').map_or(body.len(), |p| i + p);
                let hex: String = body[(i + 1).min(close)..close].iter().collect();
                if let Some(ch) = u32::from_str_radix(&hex, 16).ok().and_then(char::from_u32) {
                    out.push(ch);
                }
                i = close + 1;
            }
            '\n' | '\r' => {
                // A line continuation: the newline and the next line's leading whitespace go.
                while i < body.len() && body[i].is_whitespace() {
                    i += 1;
                }
            }
            other => {
                out.push('\\');
                out.push(other);
            }
        }
    }
    out
}

/// The tokens of a Rust source text. Comments are dropped; an unterminated literal or comment
/// ends the text (the compiler would have refused the file anyway).
fn lex(src: &str) -> Vec<Token> {
    let s: Vec<char> = src.chars().collect();
    let mut toks = Vec::new();
    let mut i = 0;
    let mut line = 1;
    let count_lines =
        |from: usize, to: usize, s: &[char]| s[from..to].iter().filter(|&&c| c == '\n').count();
    while i < s.len() {
        let c = s[i];
        if c == '\n' {
            line += 1;
            i += 1;
            continue;
        }
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        // Comments.
        if c == '/' && s.get(i + 1) == Some(&'/') {
            while i < s.len() && s[i] != '\n' {
                i += 1;
            }
            continue;
        }
        if c == '/' && s.get(i + 1) == Some(&'*') {
            let start = i;
            let mut depth = 0usize;
            while i < s.len() {
                if s[i] == '/' && s.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if s[i] == '*' && s.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            line += count_lines(start, i.min(s.len()), &s);
            continue;
        }
        // Raw strings: r"..", r#".."#, br".." (and raw identifiers r#name).
        let raw_at = if c == 'r' {
            Some(i + 1)
        } else if c == 'b' && s.get(i + 1) == Some(&'r') {
            Some(i + 2)
        } else {
            None
        };
        if let Some(mut j) = raw_at {
            let mut hashes = 0;
            while s.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if s.get(j) == Some(&'"') {
                let body_start = j + 1;
                let mut k = body_start;
                let end = loop {
                    if k >= s.len() {
                        break s.len();
                    }
                    if s[k] == '"' && (1..=hashes).all(|h| s.get(k + h) == Some(&'#')) {
                        break k;
                    }
                    k += 1;
                };
                let text: String = s[body_start..end].iter().collect();
                toks.push(Token { tok: Tok::Str(text), line });
                line += count_lines(i, end, &s);
                i = (end + 1 + hashes).min(s.len());
                continue;
            }
        }
        // Normal and byte strings.
        if c == '"' || (c == 'b' && s.get(i + 1) == Some(&'"')) {
            let body_start = if c == '"' { i + 1 } else { i + 2 };
            let mut k = body_start;
            while k < s.len() && s[k] != '"' {
                k += if s[k] == '\\' { 2 } else { 1 };
            }
            let end = k.min(s.len());
            toks.push(Token { tok: Tok::Str(unescape(&s[body_start..end])), line });
            line += count_lines(i, end, &s);
            i = end + 1;
            continue;
        }
        // Char literals ('a', '\n', '\'', b'x') versus lifetimes ('a).
        if c == '\'' || (c == 'b' && s.get(i + 1) == Some(&'\'')) {
            let q = if c == '\'' { i } else { i + 1 };
            if s.get(q + 1) == Some(&'\\') {
                let mut k = q + 3;
                while k < s.len() && s[k] != '\'' {
                    k += 1;
                }
                i = k + 1;
            } else if s.get(q + 2) == Some(&'\'') {
                i = q + 3;
            } else {
                // A lifetime or label: skip the quote and the name.
                i = q + 1;
                while i < s.len() && is_ident_char(s[i]) {
                    i += 1;
                }
            }
            toks.push(Token { tok: Tok::Other, line });
            continue;
        }
        if is_ident_start(c) {
            let start = i;
            while i < s.len() && is_ident_char(s[i]) {
                i += 1;
            }
            toks.push(Token { tok: Tok::Ident(s[start..i].iter().collect()), line });
            continue;
        }
        if c.is_ascii_digit() {
            while i < s.len()
                && (is_ident_char(s[i])
                    || (s[i] == '.' && s.get(i + 1).is_some_and(char::is_ascii_digit)))
            {
                i += 1;
            }
            toks.push(Token { tok: Tok::Other, line });
            continue;
        }
        toks.push(Token { tok: Tok::Punct(c), line });
        i += 1;
    }
    toks
}

// ---------- shipped code versus test code ----------

/// A source file split into its shipped tokens and the string literals of its test code, with
/// the files its `#[cfg(test)] mod x;` declarations load (test files too).
struct Split {
    shipped: Vec<Token>,
    test_strings: Vec<String>,
    test_files: Vec<PathBuf>,
}

fn is_punct(t: Option<&Token>, c: char) -> bool {
    matches!(t, Some(Token { tok: Tok::Punct(p), .. }) if *p == c)
}

fn is_ident(t: Option<&Token>, name: &str) -> bool {
    matches!(t, Some(Token { tok: Tok::Ident(n), .. }) if n == name)
}

/// The index just past the bracketed group opening at `open` (`[`, `(` or `{`).
fn close_of(toks: &[Token], open: usize) -> usize {
    let mut depth = 0i64;
    for (k, t) in toks.iter().enumerate().skip(open) {
        match t.tok {
            Tok::Punct('[' | '(' | '{') => depth += 1,
            Tok::Punct(']' | ')' | '}') => {
                depth -= 1;
                if depth == 0 {
                    return k + 1;
                }
            }
            _ => {}
        }
    }
    toks.len()
}

/// Whether the attribute starting at `#` (index `i`) is `#[cfg(test)]`.
fn is_cfg_test(toks: &[Token], i: usize) -> bool {
    is_punct(toks.get(i), '#')
        && is_punct(toks.get(i + 1), '[')
        && is_ident(toks.get(i + 2), "cfg")
        && is_punct(toks.get(i + 3), '(')
        && is_ident(toks.get(i + 4), "test")
        && is_punct(toks.get(i + 5), ')')
        && is_punct(toks.get(i + 6), ']')
}

/// Splits `file`'s tokens: a `#[cfg(test)]` item (to its `;` or its closing `}`) is test code.
fn split(file: &Path, src: &str) -> Split {
    let toks = lex(src);
    let dir = file.parent().unwrap_or(Path::new("."));
    let mut out = Split { shipped: Vec::new(), test_strings: Vec::new(), test_files: Vec::new() };
    let mut i = 0;
    while i < toks.len() {
        if !is_cfg_test(&toks, i) {
            out.shipped.push(toks[i].clone());
            i += 1;
            continue;
        }
        // The item after the attribute: further attributes, then tokens to `;` or a `{}` group.
        let mut k = i + 7;
        let mut path_attr = None;
        while is_punct(toks.get(k), '#') && is_punct(toks.get(k + 1), '[') {
            let end = close_of(&toks, k + 1);
            if is_ident(toks.get(k + 2), "path") && is_punct(toks.get(k + 3), '=') {
                if let Some(Token { tok: Tok::Str(p), .. }) = toks.get(k + 4) {
                    path_attr = Some(p.clone());
                }
            }
            k = end;
        }
        let item_start = k;
        let mut end = toks.len();
        while k < toks.len() {
            match toks[k].tok {
                Tok::Punct(';') => {
                    end = k + 1;
                    break;
                }
                Tok::Punct('{') => {
                    end = close_of(&toks, k);
                    break;
                }
                Tok::Punct('(' | '[') => k = close_of(&toks, k),
                _ => k += 1,
            }
        }
        // `mod name;` loads name.rs (or name/mod.rs, or the #[path]) as test code.
        if is_ident(toks.get(item_start), "mod") && is_punct(toks.get(end - 1), ';') {
            if let Some(Token { tok: Tok::Ident(name), .. }) = toks.get(item_start + 1) {
                let p = match &path_attr {
                    Some(p) => dir.join(p),
                    None if dir.join(format!("{name}.rs")).exists() => {
                        dir.join(format!("{name}.rs"))
                    }
                    None => dir.join(name).join("mod.rs"),
                };
                out.test_files.push(p);
            }
        }
        for t in &toks[i..end] {
            if let Tok::Str(s) = &t.tok {
                out.test_strings.push(s.clone());
            }
        }
        i = end;
    }
    out
}

// ---------- templates ----------

#[derive(Debug, Clone, PartialEq)]
struct Template {
    file: String,
    line: usize,
    text: String,
}

/// The message templates among shipped tokens: `#[error("..")]`, `bail!("..")`,
/// `anyhow!("..")`, `.context("..")`, `.context(format!(".."))`, `.with_context(|| "..")` and
/// `.with_context(|| format!(".."))`.
fn templates(file: &str, toks: &[Token]) -> Vec<Template> {
    let mut out = Vec::new();
    let str_at = |k: usize| match toks.get(k) {
        Some(Token { tok: Tok::Str(s), line }) => Some((s.clone(), *line)),
        _ => None,
    };
    // `format!(` at k gives the string at k + 3.
    let through_format = |k: usize| {
        if is_ident(toks.get(k), "format")
            && is_punct(toks.get(k + 1), '!')
            && is_punct(toks.get(k + 2), '(')
        {
            str_at(k + 3)
        } else {
            str_at(k)
        }
    };
    for i in 0..toks.len() {
        let found = if is_punct(toks.get(i), '#')
            && is_punct(toks.get(i + 1), '[')
            && is_ident(toks.get(i + 2), "error")
            && is_punct(toks.get(i + 3), '(')
        {
            str_at(i + 4)
        } else if (is_ident(toks.get(i), "bail") || is_ident(toks.get(i), "anyhow"))
            && is_punct(toks.get(i + 1), '!')
            && is_punct(toks.get(i + 2), '(')
        {
            str_at(i + 3)
        } else if is_punct(toks.get(i), '.')
            && is_ident(toks.get(i + 1), "context")
            && is_punct(toks.get(i + 2), '(')
        {
            through_format(i + 3)
        } else if is_punct(toks.get(i), '.')
            && is_ident(toks.get(i + 1), "with_context")
            && is_punct(toks.get(i + 2), '(')
        {
            // `|| body`, optionally braced: `|| { format!(..) }`.
            let mut k = i + 3;
            if is_punct(toks.get(k), '|') && is_punct(toks.get(k + 1), '|') {
                k += 2;
                if is_punct(toks.get(k), '{') {
                    k += 1;
                }
                through_format(k)
            } else {
                None
            }
        } else {
            None
        };
        if let Some((text, line)) = found {
            out.push(Template { file: file.to_string(), line, text });
        }
    }
    out
}

fn normalise(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A template's literal runs around its `{...}` placeholders (`{{` and `}}` are literal
/// braces), each whitespace-normalised and without the separators that join it to a
/// placeholder (`{file}:{line}: text`, `{a}, {b}`, `` `{name}` ``, `({what})`), empty ones
/// dropped.
fn literal_runs(template: &str) -> Vec<String> {
    let mut runs = Vec::new();
    let mut cur = String::new();
    let mut chars = template.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '{' if chars.peek() == Some(&'{') => {
                chars.next();
                cur.push('{');
            }
            '}' if chars.peek() == Some(&'}') => {
                chars.next();
                cur.push('}');
            }
            '{' => {
                for d in chars.by_ref() {
                    if d == '}' {
                        break;
                    }
                }
                runs.push(std::mem::take(&mut cur));
            }
            _ => cur.push(c),
        }
    }
    runs.push(cur);
    let separator =
        |c: char| c.is_whitespace() || matches!(c, ':' | ',' | ';' | '.' | '`' | '(' | ')');
    runs.into_iter()
        .map(|r| normalise(r.trim_matches(separator)))
        .filter(|r| !r.is_empty())
        .collect()
}

/// What a test must contain to read the template: its longest literal run when that is
/// distinctive, else all its runs. None when the template has no words of its own (`{0}`,
/// `{file}: {error}`): such a wrapper shows only the message it wraps.
fn needles(template: &str) -> Option<Vec<String>> {
    let runs = literal_runs(template);
    if !runs.iter().any(|r| r.chars().any(char::is_alphabetic)) {
        return None;
    }
    let longest = runs.iter().max_by_key(|r| r.chars().count())?;
    if longest.chars().count() >= DISTINCTIVE {
        Some(vec![longest.clone()])
    } else {
        Some(runs)
    }
}

/// Whether one of the (normalised) test strings holds every needle, in order.
fn read_by(needles: &[String], test_strings: &[String]) -> bool {
    test_strings.iter().any(|t| {
        let mut from = 0;
        needles.iter().all(|n| match t[from..].find(n.as_str()) {
            Some(p) => {
                from += p + n.len();
                true
            }
            None => false,
        })
    })
}

// ---------- the workspace ----------

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<_> = entries.filter_map(Result::ok).map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

struct Workspace {
    templates: Vec<Template>,
    test_strings: Vec<String>,
}

fn workspace() -> Workspace {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().unwrap();
    let mut crate_dirs: Vec<PathBuf> =
        std::fs::read_dir(root.join("crates")).unwrap().map(|e| e.unwrap().path()).collect();
    crate_dirs.sort();
    let mut src_files = Vec::new();
    let mut test_files = Vec::new();
    for c in &crate_dirs {
        rust_files(&c.join("src"), &mut src_files);
        rust_files(&c.join("tests"), &mut test_files);
    }
    let this_file = root.join("tests").join("messages.rs");
    let mut top = Vec::new();
    rust_files(&root.join("tests"), &mut top);
    test_files.extend(top.into_iter().filter(|p| *p != this_file));

    let mut splits = Vec::new();
    for f in &src_files {
        let text = std::fs::read_to_string(f).unwrap();
        splits.push((f.clone(), split(f, &text)));
    }
    // Files loaded by `#[cfg(test)] mod x;` are test code whole.
    let loaded: BTreeSet<PathBuf> = splits
        .iter()
        .flat_map(|(_, s)| s.test_files.iter().filter_map(|p| p.canonicalize().ok()))
        .collect();
    let mut found = Vec::new();
    let mut test_strings = Vec::new();
    for (f, s) in splits {
        if loaded.contains(&f) {
            test_files.push(f);
            continue;
        }
        let rel = f.strip_prefix(&root).unwrap().display().to_string();
        found.extend(templates(&rel, &s.shipped));
        test_strings.extend(s.test_strings);
    }
    for f in &test_files {
        let text = std::fs::read_to_string(f).unwrap();
        test_strings.extend(lex(&text).into_iter().filter_map(|t| match t.tok {
            Tok::Str(s) => Some(s),
            _ => None,
        }));
    }
    let test_strings = test_strings.iter().map(|s| normalise(s)).collect();
    Workspace { templates: found, test_strings }
}

// ---------- the meta-test ----------

#[test]
fn every_user_facing_message_is_read_by_a_test() {
    let ws = workspace();
    // Not vacuous: the extractor finds the workspace's messages, a known one among them.
    assert!(ws.templates.len() >= 150, "only {} message templates found", ws.templates.len());
    assert!(
        ws.templates.iter().any(|t| t.file.ends_with("crates/mocap/src/error.rs")
            && t.text == "{file}:{line}: second ROOT: a BVH file holds one skeleton"),
        "the known SecondRoot message was not extracted"
    );
    let allowed: BTreeSet<&str> = UNREACHABLE.iter().map(|(m, _)| *m).collect();
    let todo: BTreeSet<String> = NOT_YET_READ.iter().map(|m| normalise(m)).collect();
    let (mut used, mut todo_used) = (BTreeSet::new(), BTreeSet::new());
    let (mut unread, mut now_read) = (Vec::new(), Vec::new());
    let (mut wrappers, mut read) = (0, 0);
    for t in &ws.templates {
        let Some(needles) = needles(&t.text) else {
            wrappers += 1;
            continue;
        };
        let is_read = read_by(&needles, &ws.test_strings);
        // The lists name a message by its needles, joined by " | " when it has several.
        let one = Some(needles.join(" | "));
        if let Some(n) = one.as_ref().filter(|n| allowed.contains(n.as_str())) {
            used.insert(n.clone());
        } else if let Some(n) = one.as_ref().filter(|n| todo.contains(*n)) {
            todo_used.insert(n.clone());
            if is_read {
                now_read.push(n.clone());
            }
        } else if is_read {
            read += 1;
        } else {
            // What a test must hold is said too, so that the missing test is easy to write.
            unread.push(format!(
                "{}:{}: {}    [a test must hold: {needles:?}]",
                t.file, t.line, t.text
            ));
        }
    }
    eprintln!(
        "{} templates: {read} read by a test, {wrappers} without words of their own, {} \
         unreachable (allow-listed), {} not yet read (NOT_YET_READ), {} unread",
        ws.templates.len(),
        used.len(),
        todo_used.len(),
        unread.len()
    );
    let stale: Vec<_> = allowed.iter().filter(|m| !used.contains(**m)).collect();
    assert!(stale.is_empty(), "allow-list entries that match no message: {stale:?}");
    let stale: Vec<_> = todo.iter().filter(|m| !todo_used.contains(*m)).collect();
    assert!(stale.is_empty(), "NOT_YET_READ entries that match no message: {stale:?}");
    assert!(now_read.is_empty(), "read by a test now: remove from NOT_YET_READ: {now_read:?}");
    assert!(unread.is_empty(), "{} messages no test reads:\n{}", unread.len(), unread.join("\n"));
}

// ---------- the extractor on known inputs ----------

fn texts(src: &str) -> Vec<(usize, String)> {
    let s = split(Path::new("x.rs"), src);
    templates("x.rs", &s.shipped).into_iter().map(|t| (t.line, t.text)).collect()
}

#[test]
fn extractor_finds_each_form_with_its_line() {
    let src = r####"
#[derive(thiserror::Error)]
enum E {
    #[error("{file}:{line}: first message")]
    A,
    #[error(
        "{file}: a message continued \
         over two lines"
    )]
    B,
    #[error(r#"raw "quoted" message"#)]
    C,
}
fn f() -> anyhow::Result<()> {
    // bail!("in a comment, not a message");
    /* anyhow!("in a /* nested */ block comment") */
    let c = '"'; let l: &'static str = "not a template";
    x.context("plain context")?;
    x.with_context(|| format!("formatted {} context", 1))?;
    x.with_context(|| { format!("braced {c}") })?;
    x.map_err(|e| anyhow!("escaped \"quote\" and {{brace}}"))?;
    bail!("last one")
}
"####;
    assert_eq!(
        texts(src),
        vec![
            (4, "{file}:{line}: first message".to_string()),
            (7, "{file}: a message continued over two lines".to_string()),
            (11, r#"raw "quoted" message"#.to_string()),
            (18, "plain context".to_string()),
            (19, "formatted {} context".to_string()),
            (20, "braced {c}".to_string()),
            (21, "escaped \"quote\" and {{brace}}".to_string()),
            (22, "last one".to_string()),
        ]
    );
}

#[test]
fn extractor_treats_cfg_test_items_as_test_code() {
    let src = r#"
fn shipped() { bail!("shipped message") }
#[cfg(test)]
mod tests {
    fn t() { assert!(e.contains("read by the test")); bail!("inside the test module"); let b = '}'; }
}
#[cfg(test)]
#[path = "other_tests.rs"]
mod more;
fn after() { bail!("after the test module") }
"#;
    let s = split(Path::new("/a/b/lib.rs"), src);
    let found: Vec<String> = templates("lib.rs", &s.shipped).into_iter().map(|t| t.text).collect();
    assert_eq!(found, ["shipped message", "after the test module"]);
    assert_eq!(s.test_strings, ["read by the test", "inside the test module", "other_tests.rs"]);
    assert_eq!(s.test_files, [PathBuf::from("/a/b/other_tests.rs")]);
}

#[test]
fn templates_split_into_literal_runs_and_needles() {
    assert_eq!(
        literal_runs("{file}:{line}: joint `{joint}` has no   OFFSET"),
        ["joint", "has no OFFSET"]
    );
    assert_eq!(literal_runs("expected `{{` alone, found {found}"), ["expected `{` alone, found"]);
    assert_eq!(needles("{file}:{line}: joint `{joint}` has no OFFSET").unwrap(), ["has no OFFSET"]);
    // Short messages need all their text; wrappers have none.
    assert_eq!(needles("{what} in joint `{joint}`").unwrap(), ["in joint"]);
    assert_eq!(needles("{n} frames, {m} left").unwrap(), ["frames", "left"]);
    assert_eq!(needles("{0}"), None);
    assert_eq!(needles("{file}: {error}"), None);
}

#[test]
fn a_message_is_read_only_by_a_string_holding_its_needles() {
    let tests = vec![
        normalise("stderr was: x.bvh:3: joint `a` has no\n OFFSET"),
        "left, 3 frames".to_string(),
    ];
    assert!(read_by(&needles("{file}:{line}: joint `{j}` has no OFFSET").unwrap(), &tests));
    assert!(!read_by(&needles("{file}:{line}: joint `{j}` has no CHANNELS").unwrap(), &tests));
    // The runs of a short message must all be in one string, in order.
    assert!(!read_by(&needles("{n} frames, {m} left").unwrap(), &tests));
    assert!(read_by(&needles("{n} frames, {m} left").unwrap(), &["2 frames, 1 left".to_string()]));
}
