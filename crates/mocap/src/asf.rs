//! ASF (Acclaim skeleton file) parsing: the skeleton half of CMU's native format.
//!
//! Sections: `:version`, `:name`, `:units` (`mass`, `length`, `angle deg|rad`),
//! `:documentation` (free text), `:root` (`order`, `axis`, `position`, `orientation`),
//! `:bonedata` (`begin` ... `end` per bone: `id`, `name`, `direction`, `length`,
//! `axis ax ay az ORDER`, `dof`, `limits`, and the ignored `bodymass`/`cofmass`),
//! `:hierarchy` (`begin`, lines `parent child child ...`, `end`) and the ignored `:skin`.
//! Lines starting with `#` are comments. Every problem names the file and line.
//!
//! Conventions (see `asf_amc.rs` for how they become BVH joints):
//! - an axis triple `a b c ORDER` gives value k about axis `ORDER[k]`, applied in the listed
//!   order about fixed axes: `axis 10 20 30 XYZ` is `C = Rz(30) Ry(20) Rx(10)`;
//! - a bone's `dof` list is the order of its values in the AMC and the order in which the
//!   rotations are applied, the same way (`dof rx ry rz` is `M = Rz Ry Rx`);
//! - only rotation dofs are accepted on bones; translation (`tx ty tz`) and stretch (`l`)
//!   dofs, which no CMU file uses, are refused with [`MocapError::UnsupportedDof`] rather than
//!   silently ignored. The root's `order` takes any of `TX TY TZ RX RY RZ`.
//! - `limits` are checked for form (one `(min max)` pair per dof, `inf` allowed) but not
//!   applied: CMU's own motions step outside them.

use crate::parse::{parse_number, NumError};
use crate::{Limits, MocapError};
use reseq_artifacts::euler::joint_rotation;
use reseq_artifacts::quat::Quat;
use reseq_artifacts::{Channel, Up};
use std::collections::BTreeMap;

/// One degree of freedom: a rotation or translation about/along axis 0..3, or a stretch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Dof {
    Rot(usize),
    Trans(usize),
    Length,
}

impl Dof {
    fn parse(tok: &str) -> Option<Dof> {
        Some(match tok.to_ascii_lowercase().as_str() {
            "rx" => Dof::Rot(0),
            "ry" => Dof::Rot(1),
            "rz" => Dof::Rot(2),
            "tx" => Dof::Trans(0),
            "ty" => Dof::Trans(1),
            "tz" => Dof::Trans(2),
            "l" => Dof::Length,
            _ => return None,
        })
    }
}

pub(crate) const ROT_CHANNELS: [Channel; 3] =
    [Channel::Xrotation, Channel::Yrotation, Channel::Zrotation];

/// The rotation of angles `degrees[k]` about `axes[k]`, applied in listed order about fixed
/// axes: `R(axes[n-1]) ... R(axes[0])`.
pub(crate) fn fixed_axes_rotation(axes: &[usize], degrees: &[f64]) -> Quat {
    let channels: Vec<Channel> = axes.iter().rev().map(|&a| ROT_CHANNELS[a]).collect();
    let values: Vec<f64> = degrees.iter().rev().copied().collect();
    joint_rotation(&channels, &values)
}

/// One bone; bone 0 is the root (no direction, no length).
#[derive(Debug, Clone)]
pub(crate) struct Bone {
    pub name: String,
    /// Line of the bone's `name` (of `:root` for the root).
    pub line: usize,
    /// Direction times length, in ASF length units.
    pub vector: [f64; 3],
    /// The bone's axis rotation C.
    pub axis: Quat,
    /// Degrees of freedom in AMC value order.
    pub dofs: Vec<Dof>,
    pub parent: Option<usize>,
    pub children: Vec<usize>,
}

/// A parsed ASF file.
#[derive(Debug, Clone)]
pub(crate) struct Asf {
    /// Bone 0 is the root.
    pub bones: Vec<Bone>,
    /// Bone index by name.
    pub names: BTreeMap<String, usize>,
    /// Bones in depth-first order from the root (children in `:hierarchy` order).
    pub preorder: Vec<usize>,
    /// `:units length`: ASF lengths are inches times this (CMU: 0.45).
    pub length_unit: f64,
    /// `:units angle rad`.
    pub radians: bool,
    /// `:root position`, ASF length units.
    pub position: [f64; 3],
    /// Name of the file, for messages of the AMC reader.
    pub file: String,
}

impl Asf {
    pub fn bone_index(&self, name: &str) -> Option<usize> {
        self.names.get(name).copied()
    }

    /// An error naming this file when its rest pose has no height (every bone end at one Y,
    /// and at one Z: either may be up), which no motion can fix: the first zero-length bone
    /// and its line, or the file when the bones are merely all horizontal. Checked before the
    /// AMC is read, so the message blames the ASF, not the AMC; the height along the up axis
    /// is checked again once the motion is built.
    pub fn check_rest_height(&self) -> Result<(), MocapError> {
        let mut ends = vec![[0.0f64; 3]; self.bones.len()];
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &b in &self.preorder {
            let bone = &self.bones[b];
            let base = bone.parent.map_or(self.position, |p| ends[p]);
            ends[b] = [0, 1, 2].map(|k| base[k] + bone.vector[k]);
            for k in [1, 2] {
                lo[k] = lo[k].min(ends[b][k]);
                hi[k] = hi[k].max(ends[b][k]);
            }
        }
        let height = hi[1] - lo[1];
        let positive = |h: f64| h.is_finite() && h > 0.0;
        if positive(height) || positive(hi[2] - lo[2]) {
            return Ok(());
        }
        let zero =
            self.preorder.iter().skip(1).map(|&b| &self.bones[b]).find(|b| b.vector == [0.0; 3]);
        Err(match zero {
            Some(b) => syntax(
                &self.file,
                b.line,
                format!(
                    "bone `{}` has length 0, and with it the rest pose has no height (every \
                     bone ends at one height): give the bones their lengths",
                    b.name
                ),
            ),
            None => MocapError::ZeroHeight { file: self.file.clone(), height, up: Up::Y },
        })
    }
}

/// Lines of a text with 1-based numbers, skipping blank lines and `#` comments, trimmed.
pub(crate) struct Cursor<'a> {
    text: &'a str,
    pos: usize,
    number: usize,
    peeked: Option<(usize, &'a str)>,
}

impl<'a> Cursor<'a> {
    pub fn new(text: &'a str) -> Self {
        Cursor { text, pos: 0, number: 0, peeked: None }
    }

    fn raw_line(&mut self) -> Option<(usize, &'a str)> {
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
        Some((self.number, line))
    }

    pub fn peek(&mut self) -> Option<(usize, &'a str)> {
        if self.peeked.is_none() {
            self.peeked = loop {
                let (n, line) = self.raw_line()?;
                let t = line.trim();
                if !t.is_empty() && !t.starts_with('#') {
                    break Some((n, t));
                }
            };
        }
        self.peeked
    }

    pub fn next(&mut self) -> Option<(usize, &'a str)> {
        let p = self.peek();
        self.peeked = None;
        p
    }

    /// The number of the last line read (for "file ends here" messages).
    pub fn last_line(&self) -> usize {
        self.number.max(1)
    }
}

/// Shortens text quoted in an error message.
pub(crate) fn clip(s: &str) -> String {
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

/// One number; `index` (1-based) counts tokens on the line for the message.
pub(crate) fn number(file: &str, line: usize, index: usize, tok: &str) -> Result<f64, MocapError> {
    parse_number(tok).map_err(|e| {
        let (file, token) = (file.to_owned(), clip(tok));
        match e {
            NumError::Invalid => MocapError::InvalidNumber { file, line, index, token },
            NumError::NonFinite => MocapError::NonFinite { file, line, index, token },
            NumError::Comma => MocapError::CommaDecimal { file, line, index, token },
        }
    })
}

fn syntax(file: &str, line: usize, message: String) -> MocapError {
    MocapError::AcclaimSyntax { file: file.to_owned(), line, message }
}

const SECTIONS: &str =
    ":version, :name, :units, :documentation, :root, :bonedata, :hierarchy or :skin";
const SECTION_NAMES: [&str; 8] =
    [":version", ":name", ":units", ":documentation", ":root", ":bonedata", ":hierarchy", ":skin"];

/// A bone as read, before the hierarchy links it.
struct RawBone {
    name: String,
    line: usize,
    direction: [f64; 3],
    length: f64,
    axis: ([f64; 3], [usize; 3]),
    dofs: Vec<Dof>,
}

struct Parser<'a> {
    file: &'a str,
    cur: Cursor<'a>,
    limits: &'a Limits,
}

impl<'a> Parser<'a> {
    fn f(&self) -> String {
        self.file.to_owned()
    }

    /// Exactly `n` numbers from `toks`, the tokens after a line's keyword.
    fn numbers(
        &self,
        toks: &[&str],
        n: usize,
        line: usize,
        what: &str,
    ) -> Result<Vec<f64>, MocapError> {
        if toks.len() != n {
            return Err(MocapError::AcclaimValueCount {
                file: self.f(),
                line,
                what: what.to_owned(),
                expected: n,
                found: toks.len(),
            });
        }
        toks.iter().enumerate().map(|(i, t)| number(self.file, line, i + 2, t)).collect()
    }

    fn triple(&self, toks: &[&str], line: usize, what: &str) -> Result<[f64; 3], MocapError> {
        let v = self.numbers(toks, 3, line, what)?;
        Ok([v[0], v[1], v[2]])
    }

    fn order(&self, tok: Option<&str>, line: usize) -> Result<[usize; 3], MocapError> {
        let tok = tok.unwrap_or("");
        let axes: Vec<usize> = tok
            .bytes()
            .filter_map(|c| match c.to_ascii_uppercase() {
                b'X' => Some(0),
                b'Y' => Some(1),
                b'Z' => Some(2),
                _ => None,
            })
            .collect();
        match axes.as_slice() {
            &[a, b, c] if tok.len() == 3 && a != b && b != c && a != c => Ok([a, b, c]),
            _ => Err(MocapError::AcclaimKeyword {
                file: self.f(),
                line,
                context: "rotation order",
                found: clip(tok),
                expected: "a permutation of XYZ, such as XYZ",
            }),
        }
    }

    /// A dof list; `root` allows translations (upper or lower case either way).
    fn dofs(
        &self,
        toks: &[&str],
        line: usize,
        bone: &str,
        root: bool,
    ) -> Result<Vec<Dof>, MocapError> {
        let mut out: Vec<Dof> = Vec::with_capacity(toks.len().min(7));
        for &t in toks {
            let d = Dof::parse(t).ok_or_else(|| MocapError::AcclaimKeyword {
                file: self.f(),
                line,
                context: "dof",
                found: clip(t),
                expected: "rx, ry, rz (tx, ty, tz on the root)",
            })?;
            if out.contains(&d) {
                return Err(syntax(self.file, line, format!("dof `{t}` is listed twice")));
            }
            let why = match d {
                Dof::Rot(_) => None,
                Dof::Trans(_) if root => None,
                Dof::Trans(_) => Some("bones other than the root take rotation dofs only"),
                Dof::Length => Some("stretching bones (`l`) is not supported"),
            };
            if let Some(why) = why {
                return Err(MocapError::UnsupportedDof {
                    file: self.f(),
                    line,
                    bone: bone.to_owned(),
                    dof: t.to_owned(),
                    why,
                });
            }
            out.push(d);
        }
        Ok(out)
    }

    fn is_section(line: &str) -> bool {
        line.starts_with(':')
    }

    fn units(&mut self, length: &mut f64, radians: &mut bool) -> Result<(), MocapError> {
        while let Some((n, line)) = self.cur.peek() {
            if Self::is_section(line) {
                break;
            }
            self.cur.next();
            let toks: Vec<&str> = line.split_whitespace().collect();
            match toks[0] {
                "mass" | "length" => {
                    let v = self.numbers(&toks[1..], 1, n, toks[0])?[0];
                    if v <= 0.0 {
                        return Err(syntax(
                            self.file,
                            n,
                            format!("unit `{}` must be a positive number, found {v}", toks[0]),
                        ));
                    }
                    if toks[0] == "length" {
                        *length = v;
                    }
                }
                "angle" => match toks.get(1..) {
                    Some(["deg"]) => *radians = false,
                    Some(["rad"]) => *radians = true,
                    _ => {
                        return Err(MocapError::AcclaimKeyword {
                            file: self.f(),
                            line: n,
                            context: "angle unit",
                            found: clip(&toks[1..].join(" ")),
                            expected: "`deg` or `rad`",
                        })
                    }
                },
                other => {
                    return Err(MocapError::AcclaimKeyword {
                        file: self.f(),
                        line: n,
                        context: "unit",
                        found: clip(other),
                        expected: "mass, length or angle",
                    })
                }
            }
        }
        Ok(())
    }

    fn root(&mut self, section_line: usize) -> Result<RawBone, MocapError> {
        let mut order = None;
        let mut axis = None;
        let mut position = [0.0; 3];
        let mut orientation = [0.0; 3];
        while let Some((n, line)) = self.cur.peek() {
            if Self::is_section(line) {
                break;
            }
            self.cur.next();
            let toks: Vec<&str> = line.split_whitespace().collect();
            match toks[0] {
                "order" => order = Some(self.dofs(&toks[1..], n, "root", true)?),
                "axis" => {
                    if toks.len() != 2 {
                        return Err(syntax(self.file, n, "`axis` takes one rotation order".into()));
                    }
                    axis = Some(self.order(toks.get(1).copied(), n)?);
                }
                "position" => position = self.triple(&toks[1..], n, "`position`")?,
                "orientation" => orientation = self.triple(&toks[1..], n, "`orientation`")?,
                other => {
                    return Err(MocapError::AcclaimKeyword {
                        file: self.f(),
                        line: n,
                        context: ":root keyword",
                        found: clip(other),
                        expected: "order, axis, position or orientation",
                    })
                }
            }
        }
        let order = order
            .ok_or_else(|| syntax(self.file, section_line, "`:root` has no `order` line".into()))?;
        Ok(RawBone {
            name: "root".into(),
            line: section_line,
            direction: position,
            length: 0.0,
            axis: (orientation, axis.unwrap_or([0, 1, 2])),
            dofs: order,
        })
    }

    /// One `begin` ... `end` block (the `begin` line already read).
    fn bone(&mut self, begin: usize) -> Result<RawBone, MocapError> {
        let mut name: Option<(String, usize)> = None;
        let mut direction = None;
        let mut length = None;
        let mut axis = None;
        let mut dofs: Option<(Vec<Dof>, usize)> = None;
        let mut limits: Option<(usize, usize)> = None; // (numbers found, line)
        loop {
            let Some((n, line)) = self.cur.peek() else {
                return Err(syntax(
                    self.file,
                    self.cur.last_line(),
                    format!("file ends inside the bone block opened on line {begin} (no `end`)"),
                ));
            };
            if Self::is_section(line) {
                return Err(syntax(
                    self.file,
                    n,
                    format!(
                        "`{}` inside the bone block opened on line {begin} (no `end`)",
                        clip(line)
                    ),
                ));
            }
            self.cur.next();
            let toks: Vec<&str> = line.split_whitespace().collect();
            let bone_name = name.as_ref().map_or("?", |(s, _)| s.as_str()).to_owned();
            match toks[0] {
                "end" => break,
                "begin" => {
                    return Err(syntax(
                        self.file,
                        n,
                        format!("`begin` inside the bone block opened on line {begin} (no `end`)"),
                    ))
                }
                "id" => {
                    self.numbers(&toks[1..], 1, n, "`id`")?;
                }
                "bodymass" | "cofmass" => {
                    self.numbers(&toks[1..], 1, n, toks[0])?;
                }
                "name" => {
                    let nm = match toks.as_slice() {
                        [_, nm] => *nm,
                        _ => {
                            return Err(syntax(self.file, n, "`name` takes one word".into()));
                        }
                    };
                    if !nm.bytes().all(|c| c.is_ascii_graphic()) || nm.starts_with(['(', ':', '#'])
                    {
                        return Err(syntax(
                            self.file,
                            n,
                            format!("bone name `{}` is not one word of printable ASCII", clip(nm)),
                        ));
                    }
                    name = Some((nm.to_owned(), n));
                }
                "direction" => direction = Some(self.triple(&toks[1..], n, "`direction`")?),
                "length" => {
                    let v = self.numbers(&toks[1..], 1, n, "`length`")?[0];
                    if v < 0.0 {
                        return Err(syntax(self.file, n, format!("bone length {v} is negative")));
                    }
                    length = Some(v);
                }
                "axis" => {
                    if toks.len() != 5 {
                        return Err(MocapError::AcclaimValueCount {
                            file: self.f(),
                            line: n,
                            what: "`axis` (three angles and an order such as XYZ)".into(),
                            expected: 4,
                            found: toks.len() - 1,
                        });
                    }
                    let v = self.triple(&toks[1..4], n, "`axis`")?;
                    axis = Some((v, self.order(toks.get(4).copied(), n)?));
                }
                "dof" => dofs = Some((self.dofs(&toks[1..], n, &bone_name, false)?, n)),
                "limits" => {
                    let mut count = self.limit_numbers(&line["limits".len()..], n)?;
                    // Continuation lines start with `(`.
                    while let Some((m, more)) = self.cur.peek() {
                        if !more.starts_with('(') {
                            break;
                        }
                        self.cur.next();
                        count += self.limit_numbers(more, m)?;
                    }
                    limits = Some((count, n));
                }
                other => {
                    return Err(MocapError::AcclaimKeyword {
                        file: self.f(),
                        line: n,
                        context: "bone keyword",
                        found: clip(other),
                        expected: "id, name, direction, length, axis, dof, limits or end",
                    })
                }
            }
        }
        let Some((name, line)) = name else {
            return Err(syntax(self.file, begin, "bone block without a `name`".into()));
        };
        let missing =
            |what: &str| syntax(self.file, line, format!("bone `{name}` has no `{what}` line"));
        let direction = direction.ok_or_else(|| missing("direction"))?;
        let length = length.ok_or_else(|| missing("length"))?;
        let (dofs, dof_line) = dofs.unwrap_or((Vec::new(), line));
        if let Some((found, limit_line)) = limits {
            if found != 2 * dofs.len() {
                return Err(MocapError::AcclaimValueCount {
                    file: self.f(),
                    line: limit_line,
                    what: format!(
                        "`limits` of bone `{name}` (a pair per dof, {} dofs on line {dof_line})",
                        dofs.len()
                    ),
                    expected: 2 * dofs.len(),
                    found,
                });
            }
        }
        Ok(RawBone {
            name,
            line,
            direction,
            length,
            axis: axis.unwrap_or(([0.0; 3], [0, 1, 2])),
            dofs,
        })
    }

    /// The numbers of a `limits` text such as `(-160.0 20.0)`; `inf` and `-inf` allowed.
    fn limit_numbers(&self, text: &str, line: usize) -> Result<usize, MocapError> {
        let cleaned: String =
            text.chars().map(|c| if c == '(' || c == ')' { ' ' } else { c }).collect();
        let mut count = 0;
        for (i, t) in cleaned.split_whitespace().enumerate() {
            if !matches!(t.to_ascii_lowercase().as_str(), "inf" | "-inf" | "+inf") {
                number(self.file, line, i + 1, t)?;
            }
            count += 1;
        }
        Ok(count)
    }

    fn bonedata(
        &mut self,
        bones: &mut Vec<RawBone>,
        lines: &mut BTreeMap<String, usize>,
    ) -> Result<(), MocapError> {
        while let Some((n, line)) = self.cur.peek() {
            if Self::is_section(line) {
                break;
            }
            self.cur.next();
            if line != "begin" {
                return Err(syntax(
                    self.file,
                    n,
                    format!(
                        "expected `begin` (a bone block) in `:bonedata`, found `{}`",
                        clip(line)
                    ),
                ));
            }
            // The root is a joint too.
            if bones.len() + 1 >= self.limits.max_joints {
                return Err(MocapError::TooManyJoints {
                    file: self.f(),
                    line: n,
                    limit: self.limits.max_joints,
                });
            }
            let bone = self.bone(n)?;
            if let Some(&first_line) = lines.get(&bone.name) {
                return Err(MocapError::DuplicateBone {
                    file: self.f(),
                    line: bone.line,
                    name: bone.name,
                    first_line,
                });
            }
            lines.insert(bone.name.clone(), bone.line);
            bones.push(bone);
        }
        Ok(())
    }

    /// `(parent, child, line)` links of `:hierarchy`.
    fn hierarchy(
        &mut self,
        section_line: usize,
    ) -> Result<Vec<(String, String, usize)>, MocapError> {
        match self.cur.next() {
            Some((_, "begin")) => {}
            Some((n, other)) => {
                return Err(syntax(
                    self.file,
                    n,
                    format!("expected `begin` after `:hierarchy`, found `{}`", clip(other)),
                ))
            }
            None => {
                return Err(syntax(self.file, section_line, "`:hierarchy` has no `begin`".into()))
            }
        }
        let mut links = Vec::new();
        loop {
            let Some((n, line)) = self.cur.next() else {
                return Err(syntax(
                    self.file,
                    self.cur.last_line(),
                    format!("file ends inside `:hierarchy` (line {section_line}): no `end`"),
                ));
            };
            if line == "end" {
                break;
            }
            if Self::is_section(line) {
                return Err(syntax(
                    self.file,
                    n,
                    format!("`{}` inside `:hierarchy` (line {section_line}): no `end`", clip(line)),
                ));
            }
            let toks: Vec<&str> = line.split_whitespace().collect();
            if toks.len() < 2 {
                return Err(syntax(
                    self.file,
                    n,
                    format!("hierarchy line `{}` names no children", clip(line)),
                ));
            }
            if links.len() + toks.len() > self.limits.max_joints.saturating_mul(2) {
                return Err(MocapError::TooManyJoints {
                    file: self.f(),
                    line: n,
                    limit: self.limits.max_joints,
                });
            }
            for child in &toks[1..] {
                links.push((toks[0].to_owned(), (*child).to_owned(), n));
            }
        }
        Ok(links)
    }
}

/// Parses ASF text (already decoded).
pub(crate) fn parse_asf(text: &str, file: &str, limits: &Limits) -> Result<Asf, MocapError> {
    let mut p = Parser { file, cur: Cursor::new(text), limits };
    let mut length_unit = 1.0;
    let mut radians = false;
    let mut root: Option<RawBone> = None;
    let mut bones: Vec<RawBone> = Vec::new();
    let mut bone_lines: BTreeMap<String, usize> = BTreeMap::new();
    let mut links: Option<Vec<(String, String, usize)>> = None;
    let mut seen: Vec<(&'static str, usize)> = Vec::new();
    while let Some((n, line)) = p.cur.next() {
        let (kw, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let section: &'static str = match kw {
            ":version" => ":version",
            ":name" => ":name",
            ":units" => ":units",
            ":documentation" => ":documentation",
            ":root" => ":root",
            ":bonedata" => ":bonedata",
            ":hierarchy" => ":hierarchy",
            ":skin" => ":skin",
            k if k.starts_with(':') => {
                return Err(MocapError::AcclaimKeyword {
                    file: file.to_owned(),
                    line: n,
                    context: "ASF section",
                    found: clip(k),
                    expected: SECTIONS,
                })
            }
            _ => {
                return Err(syntax(
                    file,
                    n,
                    format!("expected an ASF section such as `:bonedata`, found `{}`", clip(line)),
                ))
            }
        };
        if let Some((_, first)) = seen.iter().find(|(s, _)| *s == section) {
            return Err(syntax(
                file,
                n,
                format!("section `{section}` again (first on line {first})"),
            ));
        }
        seen.push((section, n));
        match section {
            ":version" | ":name" | ":skin" => {
                if rest.trim().is_empty() {
                    return Err(syntax(file, n, format!("`{section}` without a value")));
                }
            }
            ":units" => p.units(&mut length_unit, &mut radians)?,
            ":documentation" => {
                // Free text up to the next known section keyword.
                while let Some((_, l)) = p.cur.peek() {
                    let k = l.split_whitespace().next().unwrap_or("");
                    if SECTION_NAMES.contains(&k) {
                        break;
                    }
                    p.cur.next();
                }
            }
            ":root" => root = Some(p.root(n)?),
            ":bonedata" => p.bonedata(&mut bones, &mut bone_lines)?,
            _ => {
                if !seen.iter().any(|(s, _)| *s == ":bonedata") {
                    return Err(syntax(file, n, "`:hierarchy` before `:bonedata`".into()));
                }
                links = Some(p.hierarchy(n)?);
            }
        }
    }
    let missing = |section| MocapError::AcclaimMissingSection { file: file.to_owned(), section };
    let root = root.ok_or_else(|| missing(":root"))?;
    if !seen.iter().any(|(s, _)| *s == ":bonedata") {
        return Err(missing(":bonedata"));
    }
    let links = links.ok_or_else(|| missing(":hierarchy"))?;
    if let Some(b) = bones.iter().find(|b| b.name == "root") {
        return Err(MocapError::DuplicateBone {
            file: file.to_owned(),
            line: b.line,
            name: b.name.clone(),
            first_line: root.line,
        });
    }
    link(file, root, bones, &links, length_unit, radians, limits)
}

fn axis_rotation(values: [f64; 3], order: [usize; 3], radians: bool) -> Quat {
    let deg = values.map(|v| if radians { v.to_degrees() } else { v });
    fixed_axes_rotation(&order, &deg)
}

fn link(
    file: &str,
    root: RawBone,
    raw: Vec<RawBone>,
    links: &[(String, String, usize)],
    length_unit: f64,
    radians: bool,
    limits: &Limits,
) -> Result<Asf, MocapError> {
    let position = root.direction;
    let mut bones: Vec<Bone> = std::iter::once(root)
        .chain(raw)
        .enumerate()
        .map(|(i, b)| Bone {
            vector: if i == 0 { [0.0; 3] } else { b.direction.map(|d| d * b.length) },
            axis: axis_rotation(b.axis.0, b.axis.1, radians),
            name: b.name,
            line: b.line,
            dofs: b.dofs,
            parent: None,
            children: Vec::new(),
        })
        .collect();
    if bones.iter().any(|b| b.vector.iter().any(|v| !v.is_finite())) {
        // Finite direction times finite length can still overflow.
        let b = bones.iter().find(|b| b.vector.iter().any(|v| !v.is_finite()));
        let (line, name) = b.map_or((1, String::new()), |b| (b.line, b.name.clone()));
        return Err(syntax(file, line, format!("bone `{name}`: direction times length overflows")));
    }
    let names: BTreeMap<String, usize> =
        bones.iter().enumerate().map(|(i, b)| (b.name.clone(), i)).collect();
    let index = |name: &str| names.get(name).copied();
    let mut parent_line: Vec<usize> = vec![0; bones.len()];
    for (parent, child, line) in links {
        let unknown = |name: &str| MocapError::UnknownBone {
            file: file.to_owned(),
            line: *line,
            name: clip(name),
            asf: "`:bonedata`".into(),
        };
        let p = index(parent).ok_or_else(|| unknown(parent))?;
        let c = index(child).ok_or_else(|| unknown(child))?;
        if c == 0 || c == p {
            return Err(MocapError::HierarchyCycle {
                file: file.to_owned(),
                line: *line,
                name: child.clone(),
            });
        }
        if let Some(old) = bones[c].parent {
            return Err(MocapError::SecondParent {
                file: file.to_owned(),
                line: *line,
                name: child.clone(),
                parent: bones[old].name.clone(),
                first_line: parent_line[c],
            });
        }
        bones[c].parent = Some(p);
        parent_line[c] = *line;
        bones[p].children.push(c);
    }
    // Depth-first order from the root, children in hierarchy order.
    let mut preorder = Vec::with_capacity(bones.len());
    let mut reached = vec![false; bones.len()];
    let mut stack: Vec<(usize, usize)> = vec![(0, 1)];
    while let Some((b, depth)) = stack.pop() {
        if depth > limits.max_depth {
            return Err(MocapError::TooDeep {
                file: file.to_owned(),
                line: parent_line[b],
                limit: limits.max_depth,
            });
        }
        reached[b] = true;
        preorder.push(b);
        for &c in bones[b].children.iter().rev() {
            stack.push((c, depth + 1));
        }
    }
    if let Some(lost) = reached.iter().position(|r| !r) {
        // Walk up from an unreached bone: either to a bone without a parent, or round a cycle.
        let mut at = lost;
        let mut steps = 0;
        while let Some(p) = bones[at].parent {
            at = p;
            steps += 1;
            if steps > bones.len() {
                // `at` is on the cycle: report its first bone in file order.
                let mut first = at;
                let mut walk = bones[at].parent;
                while let Some(w) = walk.filter(|&w| w != at) {
                    first = first.min(w);
                    walk = bones[w].parent;
                }
                return Err(MocapError::HierarchyCycle {
                    file: file.to_owned(),
                    line: parent_line[first],
                    name: bones[first].name.clone(),
                });
            }
        }
        return Err(MocapError::BoneWithoutParent {
            file: file.to_owned(),
            line: bones[at].line,
            name: bones[at].name.clone(),
        });
    }
    let channels = 3 * bones.len() + 3;
    if channels > limits.max_channels {
        return Err(MocapError::TooManyChannels {
            file: file.to_owned(),
            line: bones.last().map_or(1, |b| b.line),
            limit: limits.max_channels,
        });
    }
    if bones.len() > limits.max_joints {
        return Err(MocapError::TooManyJoints {
            file: file.to_owned(),
            line: bones.last().map_or(1, |b| b.line),
            limit: limits.max_joints,
        });
    }
    Ok(Asf { bones, names, preorder, length_unit, radians, position, file: file.to_owned() })
}
