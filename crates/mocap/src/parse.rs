//! The validating BVH parser: our own pass over the text, strict enough that bvh_anim (which
//! panics, aborts or silently misaligns on malformed input) only ever sees text it handles.
//!
//! It yields the skeleton and the channel values as f64, parsed from the decimal text (so a
//! writer can reproduce every value exactly; bvh_anim's values are f32).
//!
//! Keywords and channel names are read regardless of case (`hierarchy`, `xrotation`,
//! `End site`, `frames:`), as Blender's importer reads them (it lowercases every keyword it
//! tests and does not look at `OFFSET` and `CHANNELS` at all); the layout stays as strict as
//! before (one keyword per line, `End Site` two words, `Frame Time:` three). bvhio 1.5 is
//! stricter (exact case; an unknown channel name such as `xrotation` is skipped and the motion
//! values after it misaligned), so nothing here is more lenient than the more lenient of the
//! two. Joint names stay case sensitive: they are names, not keywords.

use crate::{Limits, MocapError};
use reseq_artifacts::{Channel, Joint, Skeleton};
use std::collections::BTreeMap;

/// What our own pass read from a BVH text.
#[derive(Debug)]
pub(crate) struct Parsed {
    pub skeleton: Skeleton,
    pub frame_time: f64,
    pub frames: usize,
    /// `frames x skeleton.channel_count()`, row major.
    pub values: Vec<f64>,
    /// Some number (OFFSET, frame time or motion value) was written with an exponent.
    pub exponents: bool,
    /// Keywords and channel names not written in their canonical case: byte offset in the
    /// text and the canonical spelling (of the same length), for bvh_anim, which knows only
    /// the canonical case.
    #[cfg_attr(not(feature = "bvh-anim-cross-check"), allow(dead_code))]
    pub case_fixes: Vec<(usize, &'static str)>,
}

/// Why a token is not an acceptable number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NumError {
    Invalid,
    NonFinite,
    Comma,
}

/// Parses one BVH number: `[+-]digits[.digits][e[+-]digits]` (digits on at least one side of
/// the point). Rust's `f64` parsing is correctly rounded, so the value is the nearest double
/// to the decimal text, and Display writes it back to a text that parses to the same double.
pub(crate) fn parse_number(tok: &str) -> Result<f64, NumError> {
    let b = tok.as_bytes();
    let mut i = 0;
    if matches!(b.first(), Some(b'+' | b'-')) {
        i = 1;
    }
    let mut digits = 0;
    while b.get(i).is_some_and(u8::is_ascii_digit) {
        i += 1;
        digits += 1;
    }
    if b.get(i) == Some(&b'.') {
        i += 1;
        while b.get(i).is_some_and(u8::is_ascii_digit) {
            i += 1;
            digits += 1;
        }
    }
    let mut ok = digits > 0;
    if ok && matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let start = i;
        while b.get(i).is_some_and(u8::is_ascii_digit) {
            i += 1;
        }
        ok = i > start;
    }
    if !ok || i != b.len() {
        return Err(classify_bad_number(tok));
    }
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        // Overflow such as `1e400` parses to infinity.
        Ok(_) => Err(NumError::NonFinite),
        Err(_) => Err(NumError::Invalid),
    }
}

fn classify_bad_number(tok: &str) -> NumError {
    let lower = tok.to_ascii_lowercase();
    let unsigned = lower.trim_start_matches(['+', '-']);
    if matches!(unsigned, "nan" | "inf" | "infinity")
        || ["#inf", "#ind", "#qnan", "#snan"].iter().any(|m| lower.contains(m))
    {
        return NumError::NonFinite;
    }
    if tok.contains(',') && tok.bytes().all(|c| c.is_ascii_digit() || b"+-.,eE".contains(&c)) {
        return NumError::Comma;
    }
    NumError::Invalid
}

/// The channel a name stands for, in any case (Blender lowercases channel names).
fn channel_from_name(name: &str) -> Option<Channel> {
    [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Xrotation,
        Channel::Yrotation,
        Channel::Zrotation,
    ]
    .into_iter()
    .find(|c| c.name().eq_ignore_ascii_case(name))
}

/// Whether a token the number grammar accepted has an exponent (its only possible letters).
fn has_exponent(tok: &str) -> bool {
    tok.bytes().any(|c| c == b'e' || c == b'E')
}

/// The keywords of the hierarchy, in their canonical case.
const HIERARCHY_KEYWORDS: [&str; 6] = ["OFFSET", "CHANNELS", "JOINT", "End", "ROOT", "MOTION"];

/// Lines of the text with their 1-based numbers, `\r\n` or `\n` endings, and the byte
/// offset of the next unread line (to bound the `Frames:` count by what is left).
struct Lines<'a> {
    text: &'a str,
    pos: usize,
    number: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        Lines { text, pos: 0, number: 0 }
    }

    fn next_line(&mut self) -> Option<(usize, &'a str)> {
        let rest = self.text.get(self.pos..)?;
        if rest.is_empty() {
            return None;
        }
        let (line, advance) = match rest.find('\n') {
            Some(i) => (&rest[..i], i + 1),
            None => (rest, rest.len()),
        };
        self.pos += advance;
        self.number += 1;
        Some((self.number, line.strip_suffix('\r').unwrap_or(line)))
    }

    fn next_nonblank(&mut self) -> Option<(usize, &'a str)> {
        loop {
            let (n, line) = self.next_line()?;
            if !line.trim().is_empty() {
                return Some((n, line));
            }
        }
    }

    fn bytes_left(&self) -> usize {
        self.text.len().saturating_sub(self.pos)
    }
}

/// Checks the encoding and returns the text (a UTF-8 byte-order mark is skipped).
pub(crate) fn decode_text<'a>(bytes: &'a [u8], file: &str) -> Result<&'a str, MocapError> {
    let file = file.to_owned();
    if bytes.is_empty() {
        return Err(MocapError::Empty { file });
    }
    if bytes.starts_with(&[0xFF, 0xFE]) || bytes.starts_with(&[0xFE, 0xFF]) {
        return Err(MocapError::Utf16 { file });
    }
    // UTF-16 without a byte-order mark: ASCII text with a NUL in every other byte.
    let head = &bytes[..bytes.len().min(64)];
    if head.len() >= 4 {
        let zeros_even = head.iter().step_by(2).filter(|&&c| c == 0).count();
        let zeros_odd = head.iter().skip(1).step_by(2).filter(|&&c| c == 0).count();
        let half = head.len() / 2;
        if zeros_even * 4 >= half * 3 || zeros_odd * 4 >= half * 3 {
            return Err(MocapError::Utf16 { file });
        }
    }
    let body = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(bytes);
    let line_of = |at: usize| body[..at].iter().filter(|&&c| c == b'\n').count() + 1;
    let text = std::str::from_utf8(body)
        .map_err(|e| MocapError::NotUtf8 { file: file.clone(), line: line_of(e.valid_up_to()) })?;
    if let Some(at) = body.iter().position(|&c| c == 0) {
        return Err(MocapError::BinaryData { file, line: line_of(at) });
    }
    if text.trim().is_empty() {
        return Err(MocapError::Empty { file });
    }
    if !text.contains('\n') && text.contains('\r') {
        return Err(MocapError::CrLineEndings { file });
    }
    Ok(text)
}

/// A joint whose `{ ... }` block is open.
struct Open {
    joint: usize,
    line: usize,
    offset_seen: bool,
    channels_seen: bool,
    children: bool,
    end_site: bool,
}

const BODY_KEYWORDS: &str = "OFFSET, CHANNELS, JOINT, End Site or }";

struct Parser<'a> {
    file: &'a str,
    limits: &'a Limits,
    lines: Lines<'a>,
    joints: Vec<Joint>,
    names: BTreeMap<String, usize>,
    channels: usize,
    exponents: bool,
    case_fixes: Vec<(usize, &'static str)>,
}

/// Validates and parses the whole text.
pub(crate) fn parse_text(text: &str, file: &str, limits: &Limits) -> Result<Parsed, MocapError> {
    let mut p = Parser {
        file,
        limits,
        lines: Lines::new(text),
        joints: Vec::new(),
        names: BTreeMap::new(),
        channels: 0,
        exponents: false,
        case_fixes: Vec::new(),
    };
    p.hierarchy()?;
    p.motion()
}

impl Parser<'_> {
    fn f(&self) -> String {
        self.file.to_owned()
    }

    fn last_line(&self) -> usize {
        self.lines.number.max(1)
    }

    fn hierarchy(&mut self) -> Result<(), MocapError> {
        let (n, line) = self.lines.next_nonblank().ok_or(MocapError::Empty { file: self.f() })?;
        if self.keyword(line.trim(), &["HIERARCHY"]).is_none() {
            return Err(MocapError::ExpectedHierarchy {
                file: self.f(),
                line: n,
                found: clip(line),
            });
        }
        let Some((n, line)) = self.lines.next_nonblank() else {
            return Err(MocapError::TruncatedHierarchy {
                file: self.f(),
                line: self.last_line(),
                joint: "(no ROOT)".into(),
            });
        };
        let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
        let first = tokens.first().copied().unwrap_or("");
        match self.keyword(first, &["ROOT"]) {
            Some(_) => {}
            None => {
                let t = first;
                return Err(MocapError::UnknownKeyword {
                    file: self.f(),
                    line: n,
                    found: t.to_owned(),
                    expected: "ROOT",
                });
            }
        }
        let name = self.name(&tokens, n, "ROOT")?;
        self.push_joint(name, None, n)?;
        self.expect_open(0)?;
        let mut stack = vec![Open::new(0, n)];
        while let Some(top) = stack.last_mut() {
            let joint_name = self.joints[top.joint].name.clone();
            let file = self.file;
            let Some((n, line)) = self.lines.next_nonblank() else {
                return Err(MocapError::TruncatedHierarchy {
                    file: self.f(),
                    line: self.last_line(),
                    joint: joint_name.clone(),
                });
            };
            let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
            let first = tokens.first().copied().unwrap_or("");
            let keyword = self.keyword(first, &HIERARCHY_KEYWORDS).unwrap_or(first);
            let misplaced = |what| MocapError::Misplaced {
                file: file.to_owned(),
                line: n,
                what,
                joint: joint_name.clone(),
            };
            match keyword {
                "OFFSET" => {
                    if top.children || top.end_site {
                        return Err(misplaced("OFFSET after the child joints"));
                    }
                    if top.offset_seen {
                        return Err(misplaced("second OFFSET"));
                    }
                    top.offset_seen = true;
                    let j = top.joint;
                    self.joints[j].offset = self.offset(&tokens, n)?;
                }
                "CHANNELS" => {
                    if top.children || top.end_site {
                        return Err(misplaced("CHANNELS after the child joints"));
                    }
                    if top.channels_seen {
                        return Err(misplaced("second CHANNELS"));
                    }
                    top.channels_seen = true;
                    let j = top.joint;
                    let channels = self.channel_list(&tokens, n, j)?;
                    self.joints[j].channels = channels;
                }
                "JOINT" => {
                    if top.end_site {
                        return Err(MocapError::EndSiteWithChildren {
                            file: self.f(),
                            line: n,
                            joint: joint_name.clone(),
                        });
                    }
                    top.children = true;
                    let parent = top.joint;
                    if stack.len() >= self.limits.max_depth {
                        return Err(MocapError::TooDeep {
                            file: self.f(),
                            line: n,
                            limit: self.limits.max_depth,
                        });
                    }
                    let name = self.name(&tokens, n, "JOINT")?;
                    let j = self.push_joint(name, Some(parent), n)?;
                    self.expect_open(j)?;
                    stack.push(Open::new(j, n));
                }
                "End" => {
                    if tokens.len() != 2 || self.keyword(tokens[1], &["Site"]).is_none() {
                        return Err(MocapError::EndWithoutSite { file: self.f(), line: n });
                    }
                    if top.children {
                        return Err(MocapError::EndSiteWithChildren {
                            file: self.f(),
                            line: n,
                            joint: joint_name.clone(),
                        });
                    }
                    if top.end_site {
                        return Err(misplaced("second End Site"));
                    }
                    top.end_site = true;
                    let j = top.joint;
                    let site = self.end_site(j)?;
                    self.joints[j].end_site = Some(site);
                }
                "}" if tokens.len() == 1 => {
                    if !top.offset_seen {
                        return Err(MocapError::MissingOffset {
                            file: self.f(),
                            line: top.line,
                            joint: joint_name.clone(),
                        });
                    }
                    if !top.children && !top.end_site {
                        return Err(MocapError::LeafWithoutEndSite {
                            file: self.f(),
                            line: n,
                            joint: joint_name.clone(),
                        });
                    }
                    stack.pop();
                }
                "{" => return Err(misplaced("`{` without a JOINT or End Site before it")),
                "ROOT" => return Err(MocapError::SecondRoot { file: self.f(), line: n }),
                "MOTION" => {
                    return Err(MocapError::UnclosedJoint {
                        file: self.f(),
                        line: n,
                        joint: joint_name.clone(),
                    })
                }
                other => {
                    return Err(MocapError::UnknownKeyword {
                        file: self.f(),
                        line: n,
                        found: clip(other),
                        expected: BODY_KEYWORDS,
                    });
                }
            }
        }
        if self.channels == 0 {
            return Err(MocapError::NoChannels { file: self.f(), line: self.last_line() });
        }
        Ok(())
    }

    /// The canonical spelling of `tok` when it is one of `keywords` in any case; a token
    /// in another case is noted in `case_fixes`.
    fn keyword(&mut self, tok: &str, keywords: &[&'static str]) -> Option<&'static str> {
        let canonical = *keywords.iter().find(|k| k.eq_ignore_ascii_case(tok))?;
        self.note_case(tok, canonical);
        Some(canonical)
    }

    /// Notes where `tok` (a slice of the text) differs in case from `canonical`.
    fn note_case(&mut self, tok: &str, canonical: &'static str) {
        if tok != canonical {
            let at = tok.as_ptr() as usize - self.lines.text.as_ptr() as usize;
            self.case_fixes.push((at, canonical));
        }
    }

    fn name(
        &self,
        tokens: &[&str],
        line: usize,
        keyword: &'static str,
    ) -> Result<String, MocapError> {
        let name = match tokens.get(1) {
            None | Some(&"{") | Some(&"}") => {
                return Err(MocapError::MissingName { file: self.f(), line, keyword })
            }
            Some(name) => *name,
        };
        let bad = |reason| MocapError::BadName {
            file: self.f(),
            line,
            name: clip(&tokens[1..].join(" ")),
            reason,
        };
        if tokens.len() > 2 {
            return Err(bad("has a space in it (names are one word; `{` goes on its own line)"));
        }
        if !name.is_ascii() {
            return Err(bad("is not ASCII"));
        }
        if name.bytes().any(|c| c.is_ascii_control()) {
            return Err(bad("has a control character in it"));
        }
        if let Some(&first_line) = self.names.get(name) {
            return Err(MocapError::DuplicateJoint {
                file: self.f(),
                line,
                name: name.to_owned(),
                first_line,
            });
        }
        Ok(name.to_owned())
    }

    fn push_joint(
        &mut self,
        name: String,
        parent: Option<usize>,
        line: usize,
    ) -> Result<usize, MocapError> {
        if self.joints.len() >= self.limits.max_joints {
            return Err(MocapError::TooManyJoints {
                file: self.f(),
                line,
                limit: self.limits.max_joints,
            });
        }
        self.names.insert(name.clone(), line);
        self.joints.push(Joint {
            name,
            parent,
            offset: [0.0; 3],
            channels: Vec::new(),
            end_site: None,
        });
        Ok(self.joints.len() - 1)
    }

    fn expect_open(&mut self, joint: usize) -> Result<(), MocapError> {
        match self.lines.next_nonblank() {
            None => Err(MocapError::TruncatedHierarchy {
                file: self.f(),
                line: self.last_line(),
                joint: self.joints[joint].name.clone(),
            }),
            Some((_, line)) if line.trim() == "{" => Ok(()),
            Some((n, line)) => {
                Err(MocapError::ExpectedOpenBrace { file: self.f(), line: n, found: clip(line) })
            }
        }
    }

    fn offset(&mut self, tokens: &[&str], line: usize) -> Result<[f64; 3], MocapError> {
        if tokens.len() != 4 {
            return Err(MocapError::OffsetCount { file: self.f(), line, found: tokens.len() - 1 });
        }
        let mut out = [0.0; 3];
        for (k, tok) in tokens[1..].iter().enumerate() {
            out[k] = self.number(tok, line, k + 1)?;
        }
        Ok(out)
    }

    fn number(&mut self, tok: &str, line: usize, index: usize) -> Result<f64, MocapError> {
        let v = number_error(parse_number(tok), self.file, line, index, tok)?;
        self.exponents |= has_exponent(tok);
        Ok(v)
    }

    fn channel_list(
        &mut self,
        tokens: &[&str],
        line: usize,
        joint: usize,
    ) -> Result<Vec<Channel>, MocapError> {
        let count_tok = tokens.get(1).copied().unwrap_or("");
        let declared = if !count_tok.is_empty() && count_tok.bytes().all(|c| c.is_ascii_digit()) {
            count_tok.parse::<usize>().unwrap_or(usize::MAX)
        } else {
            return Err(MocapError::BadChannelCount {
                file: self.f(),
                line,
                found: clip(count_tok),
            });
        };
        let names = &tokens[2..];
        if names.len() != declared {
            return Err(MocapError::ChannelCountMismatch {
                file: self.f(),
                line,
                declared,
                found: names.len(),
            });
        }
        let mut channels = Vec::with_capacity(names.len());
        for name in names {
            let c = channel_from_name(name).ok_or_else(|| MocapError::UnknownChannel {
                file: self.f(),
                line,
                name: clip(name),
            })?;
            self.note_case(name, c.name());
            if channels.contains(&c) {
                return Err(MocapError::DuplicateChannel {
                    file: self.f(),
                    line,
                    joint: self.joints[joint].name.clone(),
                    channel: c.name(),
                });
            }
            channels.push(c);
        }
        self.channels += channels.len();
        if self.channels > self.limits.max_channels {
            return Err(MocapError::TooManyChannels {
                file: self.f(),
                line,
                limit: self.limits.max_channels,
            });
        }
        Ok(channels)
    }

    /// After `End Site`: `{`, `OFFSET x y z`, `}`.
    fn end_site(&mut self, joint: usize) -> Result<[f64; 3], MocapError> {
        self.expect_open(joint)?;
        let truncated = |p: &Self| MocapError::TruncatedHierarchy {
            file: p.f(),
            line: p.last_line(),
            joint: format!("End Site of {}", p.joints[joint].name),
        };
        let (n, line) = self.lines.next_nonblank().ok_or_else(|| truncated(self))?;
        let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
        let first = tokens.first().copied().unwrap_or("");
        let offset = match self.keyword(first, &["OFFSET"]).unwrap_or(first) {
            "OFFSET" => self.offset(&tokens, n)?,
            "}" => {
                return Err(MocapError::MissingOffset {
                    file: self.f(),
                    line: n,
                    joint: format!("End Site of {}", self.joints[joint].name),
                })
            }
            other => {
                return Err(MocapError::UnknownKeyword {
                    file: self.f(),
                    line: n,
                    found: clip(other),
                    expected: "OFFSET (an End Site holds only an OFFSET)",
                });
            }
        };
        let (n, line) = self.lines.next_nonblank().ok_or_else(|| truncated(self))?;
        if line.trim() != "}" {
            let first = line.split_ascii_whitespace().next().unwrap_or("");
            return Err(MocapError::UnknownKeyword {
                file: self.f(),
                line: n,
                found: clip(first),
                expected: "} (an End Site holds only an OFFSET)",
            });
        }
        Ok(offset)
    }

    fn motion(mut self) -> Result<Parsed, MocapError> {
        let Some((n, line)) = self.lines.next_nonblank() else {
            return Err(MocapError::MissingMotion {
                file: self.f(),
                line: self.last_line(),
                found: "the end of the file".into(),
            });
        };
        let trimmed = line.trim();
        if self.keyword(trimmed, &["MOTION"]).is_none() {
            let first = trimmed.split_ascii_whitespace().next().unwrap_or("");
            if first.eq_ignore_ascii_case("ROOT") {
                return Err(MocapError::SecondRoot { file: self.f(), line: n });
            }
            let found = if first == "}" {
                "`}` (one `}` too many)".to_owned()
            } else {
                format!("`{}`", clip(trimmed))
            };
            return Err(MocapError::MissingMotion { file: self.f(), line: n, found });
        }

        // Frames: n
        let Some((frames_line, line)) = self.lines.next_nonblank() else {
            return Err(MocapError::BadFramesLine {
                file: self.f(),
                line: self.last_line(),
                found: "the end of the file".into(),
            });
        };
        let file = self.f();
        let bad_frames = || MocapError::BadFramesLine {
            file: file.clone(),
            line: frames_line,
            found: clip(line.trim()),
        };
        let trimmed = line.trim();
        let word = trimmed.get(..6).unwrap_or("");
        if self.keyword(word, &["Frames"]).is_none() {
            return Err(bad_frames());
        }
        let rest = &trimmed[6..];
        let count = rest.trim_start().strip_prefix(':').ok_or_else(bad_frames)?.trim();
        if count.is_empty() || !count.bytes().all(|c| c.is_ascii_digit()) {
            return Err(bad_frames());
        }
        // Saturating: a count too big for u128 is certainly too big for the file.
        let frames_wide = count
            .bytes()
            .fold(0u128, |acc, d| acc.saturating_mul(10).saturating_add(u128::from(d - b'0')));
        if frames_wide == 0 {
            return Err(MocapError::NoFrames { file: self.f(), line: frames_line });
        }

        // Frame Time: t
        let Some((time_line, line)) = self.lines.next_nonblank() else {
            return Err(MocapError::BadFrameTimeLine {
                file: self.f(),
                line: self.last_line(),
                found: "the end of the file".into(),
            });
        };
        let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
        if tokens.len() != 3
            || self.keyword(tokens[0], &["Frame"]).is_none()
            || self.keyword(tokens[1], &["Time:"]).is_none()
        {
            return Err(MocapError::BadFrameTimeLine {
                file: self.f(),
                line: time_line,
                found: format!("`{}", odd_spaces(&clip(line.trim()))),
            });
        }
        self.exponents |= has_exponent(tokens[2]);
        let frame_time = match parse_number(tokens[2]) {
            Ok(t) if crate::FRAME_TIME_RANGE.contains(&t) => t,
            _ => {
                return Err(MocapError::BadFrameTime {
                    file: self.f(),
                    line: time_line,
                    value: clip(tokens[2]),
                })
            }
        };

        // Every frame of c numbers takes at least 2c - 1 bytes (c digits and c - 1 spaces),
        // plus a line break between frames: check before allocating anything.
        let channels = self.channels;
        let per_frame = channels.saturating_mul(2);
        let bytes_left = self.lines.bytes_left();
        let needed = frames_wide.saturating_mul(per_frame as u128).saturating_sub(1);
        if needed > bytes_left as u128 {
            return Err(MocapError::FramesTooLarge {
                file: self.f(),
                line: frames_line,
                frames: count.to_owned(),
                channels,
                per_frame,
                bytes_left,
            });
        }
        // Fits in usize: frames * channels <= bytes_left.
        let frames = frames_wide as usize;
        let mut values = Vec::with_capacity(frames * channels);

        let mut rows = 0usize;
        let mut blank: Option<usize> = None;
        while let Some((n, line)) = self.lines.next_line() {
            let count = line.split_ascii_whitespace().count();
            if count == 0 {
                blank.get_or_insert(n);
                continue;
            }
            if let Some(b) = blank {
                return Err(MocapError::EmptyMotionLine { file: self.f(), line: b });
            }
            if rows == frames {
                return Err(MocapError::ExtraMotionLines {
                    file: self.f(),
                    line: n,
                    expected: frames,
                });
            }
            if count != channels {
                return Err(MocapError::WrongNumberCount {
                    file: self.f(),
                    line: n,
                    found: count,
                    expected: channels,
                });
            }
            for (k, tok) in line.split_ascii_whitespace().enumerate() {
                values.push(number_error(parse_number(tok), self.file, n, k + 1, tok)?);
                // Once one exponent is seen the file uses them: no need to look further.
                self.exponents = self.exponents || has_exponent(tok);
            }
            rows += 1;
        }
        if rows < frames {
            return Err(MocapError::TruncatedMotion {
                file: self.f(),
                line: self.last_line(),
                found: rows,
                expected: frames,
            });
        }
        Ok(Parsed {
            skeleton: Skeleton { joints: self.joints },
            frame_time,
            frames,
            values,
            exponents: self.exponents,
            case_fixes: self.case_fixes,
        })
    }
}

impl Open {
    fn new(joint: usize, line: usize) -> Open {
        Open {
            joint,
            line,
            offset_seen: false,
            channels_seen: false,
            children: false,
            end_site: false,
        }
    }
}

fn number_error(
    r: Result<f64, NumError>,
    file: &str,
    line: usize,
    index: usize,
    tok: &str,
) -> Result<f64, MocapError> {
    // The names are copied only on the way to an error: a clip has millions of numbers.
    r.map_err(|e| match e {
        NumError::Invalid => {
            MocapError::InvalidNumber { file: file.to_owned(), line, index, token: clip(tok) }
        }
        NumError::NonFinite => {
            MocapError::NonFinite { file: file.to_owned(), line, index, token: clip(tok) }
        }
        NumError::Comma => {
            MocapError::CommaDecimal { file: file.to_owned(), line, index, token: clip(tok) }
        }
    })
}

/// Shortens text quoted in an error message (a binary line can be megabytes long).
fn clip(s: &str) -> String {
    const MAX: usize = 60;
    if s.len() <= MAX {
        return s.to_owned();
    }
    let mut end = MAX;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}...", &s[..end])
}

/// `text` with every space that is not an ASCII one (a no-break space pasted from a web page
/// looks like the expected form) shown as `<U+00A0>`, and a sentence saying so.
fn odd_spaces(text: &str) -> String {
    let odd = |c: char| {
        c.is_whitespace() && !c.is_ascii_whitespace() || c == '\u{feff}' || c == '\u{200b}'
    };
    let Some(first) = text.chars().find(|&c| odd(c)) else { return format!("{text}`") };
    let shown: String = text
        .chars()
        .map(|c| if odd(c) { format!("<U+{:04X}>", c as u32) } else { c.to_string() })
        .collect();
    let name = match first {
        '\u{a0}' => "a no-break space".to_owned(),
        '\u{202f}' => "a narrow no-break space".to_owned(),
        '\u{feff}' | '\u{200b}' => "a zero-width space".to_owned(),
        c => format!("a non-ASCII space (U+{:04X})", c as u32),
    };
    format!("{shown}` ({name} where a plain space belongs)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers() {
        assert_eq!(parse_number("1.5"), Ok(1.5));
        assert_eq!(parse_number(".0083333"), Ok(0.0083333));
        assert_eq!(parse_number("-0.0").map(f64::to_bits), Ok((-0.0f64).to_bits()));
        assert_eq!(parse_number("5.63061e-18"), Ok(5.63061e-18));
        assert_eq!(parse_number("+2."), Ok(2.0));
        assert_eq!(parse_number("1,5"), Err(NumError::Comma));
        assert_eq!(parse_number("nan"), Err(NumError::NonFinite));
        assert_eq!(parse_number("-inf"), Err(NumError::NonFinite));
        assert_eq!(parse_number("1.#INF"), Err(NumError::NonFinite));
        assert_eq!(parse_number("1e400"), Err(NumError::NonFinite));
        assert_eq!(parse_number("abc"), Err(NumError::Invalid));
        assert_eq!(parse_number("."), Err(NumError::Invalid));
        assert_eq!(parse_number("1e"), Err(NumError::Invalid));
        assert_eq!(parse_number("0x10"), Err(NumError::Invalid));
        assert_eq!(parse_number(""), Err(NumError::Invalid));
    }
}
