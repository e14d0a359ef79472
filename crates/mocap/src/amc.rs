//! AMC (Acclaim motion capture) parsing: the motion half of CMU's native format.
//!
//! Header lines (`#` comments, `:FULLY-SPECIFIED`, `:DEGREES` or `:RADIANS`), then frames:
//! a line holding only the frame number, then one line `bone v1 v2 ...` per bone with dofs,
//! its values in the order of the bone's `dof` list (the root's: its `order`). Frame numbers
//! count up by one from the first. Every frame must give every bone that has dofs exactly
//! once (what `:FULLY-SPECIFIED` promises; the reader asks it of every file). A bone without
//! dofs may appear with no values. Without `:DEGREES`/`:RADIANS` the ASF's angle unit holds.

use crate::asf::{clip, number, Asf, Cursor};
use crate::MocapError;

/// The AMC values: `frames x dof_count` in bone order, each bone's values in dof order.
pub(crate) struct Amc {
    pub frames: usize,
    /// Index of each bone's first value in a frame row.
    pub starts: Vec<usize>,
    pub width: usize,
    pub values: Vec<f64>,
    pub radians: bool,
}

fn is_frame_number(line: &str) -> bool {
    !line.is_empty() && line.bytes().all(|c| c.is_ascii_digit())
}

pub(crate) fn parse_amc(text: &str, file: &str, asf: &Asf) -> Result<Amc, MocapError> {
    let f = || file.to_owned();
    let mut cur = Cursor::new(text);
    let mut radians = asf.radians;
    // Header.
    loop {
        let Some((n, line)) = cur.peek() else {
            return Err(MocapError::NoAmcFrames { file: f() });
        };
        if is_frame_number(line) {
            break;
        }
        cur.next();
        if line.eq_ignore_ascii_case(":FULLY-SPECIFIED") {
            continue;
        }
        if line.eq_ignore_ascii_case(":DEGREES") {
            radians = false;
        } else if line.eq_ignore_ascii_case(":RADIANS") {
            radians = true;
        } else if line.starts_with(':') {
            return Err(MocapError::AcclaimKeyword {
                file: f(),
                line: n,
                context: "AMC keyword",
                found: clip(line),
                expected: ":FULLY-SPECIFIED, :DEGREES or :RADIANS",
            });
        } else {
            return Err(MocapError::AcclaimSyntax {
                file: f(),
                line: n,
                message: format!("expected a frame number, found `{}`", clip(line)),
            });
        }
    }
    let mut starts = Vec::with_capacity(asf.bones.len());
    let mut width = 0;
    for b in &asf.bones {
        starts.push(width);
        width += b.dofs.len();
    }
    let m = asf.bones.len();
    let mut values: Vec<f64> = Vec::new();
    let mut row = vec![0.0; width];
    // Per bone, the line that gave it in the current frame (0: not yet).
    let mut given = vec![0usize; m];
    let mut frames = 0usize;
    let mut frame: Option<(u64, usize)> = None; // (number, line)
    let finish = |frame: Option<(u64, usize)>,
                  given: &[usize],
                  row: &[f64],
                  values: &mut Vec<f64>|
     -> Result<(), MocapError> {
        let Some((number, line)) = frame else {
            return Ok(());
        };
        if let Some(b) = (0..m).find(|&b| given[b] == 0 && !asf.bones[b].dofs.is_empty()) {
            return Err(MocapError::MissingBoneInFrame {
                file: f(),
                line,
                frame: number,
                bone: asf.bones[b].name.clone(),
            });
        }
        values.extend_from_slice(row);
        Ok(())
    };
    while let Some((n, line)) = cur.next() {
        if is_frame_number(line) {
            finish(frame, &given, &row, &mut values)?;
            let expected = frame.map(|(k, _)| k.checked_add(1));
            let number = line.parse::<u64>().ok();
            match (number, expected) {
                (Some(k), None) => frame = Some((k, n)),
                (Some(k), Some(Some(e))) if k == e => frame = Some((k, n)),
                _ => {
                    return Err(MocapError::FrameOutOfSequence {
                        file: f(),
                        line: n,
                        found: clip(line),
                        expected: match expected.flatten() {
                            Some(e) => e.to_string(),
                            None => "a frame number that fits in 64 bits".into(),
                        },
                    })
                }
            }
            frames += 1;
            given.iter_mut().for_each(|g| *g = 0);
            continue;
        }
        // The header loop stops only at a frame number, so a frame is always open here.
        let Some((frame_number, _)) = frame else {
            return Err(MocapError::AcclaimSyntax {
                file: f(),
                line: n,
                message: "bone line before the first frame number".into(),
            });
        };
        let mut toks = line.split_whitespace();
        let name = toks.next().unwrap_or("");
        let Some(b) = asf.bone_index(name) else {
            return Err(MocapError::UnknownBone {
                file: f(),
                line: n,
                name: clip(name),
                asf: asf.file.clone(),
            });
        };
        if given[b] != 0 {
            return Err(MocapError::DuplicateBoneInFrame {
                file: f(),
                line: n,
                frame: frame_number,
                bone: name.to_owned(),
                first_line: given[b],
            });
        }
        given[b] = n;
        let dofs = &asf.bones[b].dofs;
        let slots = &mut row[starts[b]..starts[b] + dofs.len()];
        let mut count = 0;
        for (i, tok) in toks.enumerate() {
            let v = number(file, n, i + 2, tok)?;
            if let Some(slot) = slots.get_mut(i) {
                *slot = v;
            }
            count += 1;
        }
        if count != dofs.len() {
            let names: Vec<&str> = dofs.iter().map(|d| dof_name(*d, b == 0)).collect();
            return Err(MocapError::AcclaimValueCount {
                file: f(),
                line: n,
                what: format!("bone `{name}` (dof {})", names.join(" ")),
                expected: dofs.len(),
                found: count,
            });
        }
    }
    finish(frame, &given, &row, &mut values)?;
    if frames == 0 {
        return Err(MocapError::NoAmcFrames { file: f() });
    }
    Ok(Amc { frames, starts, width, values, radians })
}

fn dof_name(d: crate::asf::Dof, root: bool) -> &'static str {
    use crate::asf::Dof;
    match (d, root) {
        (Dof::Rot(0), false) => "rx",
        (Dof::Rot(1), false) => "ry",
        (Dof::Rot(_), false) => "rz",
        (Dof::Rot(0), true) => "RX",
        (Dof::Rot(1), true) => "RY",
        (Dof::Rot(_), true) => "RZ",
        (Dof::Trans(0), _) => "TX",
        (Dof::Trans(1), _) => "TY",
        (Dof::Trans(_), _) => "TZ",
        (Dof::Length, _) => "l",
    }
}
