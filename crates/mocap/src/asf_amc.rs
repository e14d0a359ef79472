//! CMU's native ASF/AMC pair read into the same [`Motion`] as a BVH file.
//!
//! The conversion (checked against IMUSim's BVH of the same take in `tests/asf_amc.rs`):
//! - one joint per ASF bone plus `root`, named as in the ASF, in depth-first order from the
//!   root (children in `:hierarchy` order);
//! - a bone starts where its parent ends: the joint's offset is the PARENT bone's
//!   `direction * length` (zero for the root's children, the root having no length), in the
//!   world-aligned rest frame; a leaf's End Site is its own `direction * length`;
//! - lengths are converted to centimetres by `2.54 / length-unit` (CMU's convention: an ASF
//!   length divided by `:units length`, 0.45 in every CMU file, is inches), which gives the
//!   offsets of IMUSim's BVH;
//! - the joint's local rotation is `L = C M C^-1` with `C` the bone's `axis` rotation and `M`
//!   the AMC dof rotation (both applied in listed order about fixed axes, see `asf.rs`): the
//!   rotation `M` happens in the bone's own axis frame `C`, and conjugating by `C` expresses
//!   it in the world-aligned frame that BVH offsets live in (as CMU's player, Barbic's
//!   `amc2bvh` lineage and IMUSim all do). A bone without rotation dofs gets the identity;
//! - the root's translation is the AMC `TX TY TZ` (absolute, as in CMU's player), an axis
//!   missing from `order` taking the ASF `position`; the root's offset is zero; the root's
//!   rotation is `C M C^-1` with `C` from `orientation` in `axis` order (identity in every
//!   CMU file, so this case is untested against a reference);
//! - channels: the root gets `Xposition Yposition Zposition` and three rotations, every other
//!   joint three rotations (also the dof-less ones, which stay at 0). A bone with all three
//!   rotation dofs uses them in reverse (`dof rx ry rz` -> `Zrotation Yrotation Xrotation`,
//!   which is the same product, so with `axis 0 0 0` the values are the AMC's); the others use
//!   `Zrotation Yrotation Xrotation`. The values are the Euler angles of `L` from
//!   [`quat_to_euler`], continuous from frame to frame;
//! - the frame time is 1/120 s unless `ReadOptions::frame_time` overrides it (AMC has no
//!   rate; CMU subjects 60 and 61 are 60 Hz). Lead-in, `every` and the height `H` are as for
//!   BVH (AMC files carry no reference pose, so `LeadIn::Auto` drops nothing on them).

use crate::asf::{self, Asf, Dof, ROT_CHANNELS};
use crate::{amc, parse, MocapError, ReadOptions};
use reseq_artifacts::euler::quat_to_euler;
use reseq_artifacts::quat::{self, Quat};
use reseq_artifacts::{Channel, Joint, Motion, Skeleton};
use std::path::Path;

/// CMU's ASF/AMC files carry no frame rate; their capture rate is 120 Hz.
const DEFAULT_FRAME_TIME: f64 = 1.0 / 120.0;

/// Reads an ASF skeleton and an AMC motion of it. Each file's size is checked against
/// `opts.limits` before it is read; the files' names (without folders) name them in messages,
/// and the AMC's name is the Motion's source.
pub fn read_asf_amc_files(
    asf: &Path,
    amc: &Path,
    opts: &ReadOptions,
) -> Result<Motion, MocapError> {
    opts.check()?;
    let (asf_name, asf_bytes) = read_limited(asf, opts.limits.max_file_bytes)?;
    let (amc_name, amc_bytes) = read_limited(amc, opts.limits.max_file_bytes)?;
    parse_asf_amc(&asf_bytes, &asf_name, &amc_bytes, &amc_name, opts)
}

fn read_limited(path: &Path, limit: u64) -> Result<(String, Vec<u8>), MocapError> {
    let shown = path.display().to_string();
    let name = path.file_name().map_or_else(|| shown.clone(), |n| n.to_string_lossy().into_owned());
    let bytes = crate::read_input(path, limit, &name)?;
    Ok((name, bytes))
}

/// Parses ASF and AMC bytes; the names name the texts in messages (`16.asf:123: ...`) and the
/// AMC's name is the Motion's source.
pub fn parse_asf_amc(
    asf_text: &[u8],
    asf_name: &str,
    amc_text: &[u8],
    amc_name: &str,
    opts: &ReadOptions,
) -> Result<Motion, MocapError> {
    opts.check()?;
    let limit = opts.limits.max_file_bytes;
    for (bytes, name) in [(asf_text, asf_name), (amc_text, amc_name)] {
        if bytes.len() as u64 > limit {
            return Err(MocapError::FileTooLarge {
                file: name.to_owned(),
                size: bytes.len() as u64,
                limit,
            });
        }
    }
    let asf = asf::parse_asf(parse::decode_text(asf_text, asf_name)?, asf_name, &opts.limits)?;
    asf.check_rest_height()?;
    let amc = amc::parse_amc(parse::decode_text(amc_text, amc_name)?, amc_name, &asf)?;
    crate::build_motion(convert(&asf, &amc), amc_name, opts)
}

/// The BVH rotation channel order of a bone (see the module comment).
fn rotation_channels(dofs: &[Dof]) -> [Channel; 3] {
    let rot: Vec<usize> = dofs
        .iter()
        .filter_map(|d| match d {
            Dof::Rot(a) => Some(*a),
            _ => None,
        })
        .collect();
    match rot.as_slice() {
        &[a, b, c] => [ROT_CHANNELS[c], ROT_CHANNELS[b], ROT_CHANNELS[a]],
        _ => [Channel::Zrotation, Channel::Yrotation, Channel::Xrotation],
    }
}

fn convert(asf: &Asf, amc: &amc::Amc) -> parse::Parsed {
    let scale = 2.54 / asf.length_unit;
    let cm = |v: [f64; 3]| v.map(|x| x * scale);
    let mut joint_of = vec![0usize; asf.bones.len()];
    for (j, &b) in asf.preorder.iter().enumerate() {
        joint_of[b] = j;
    }
    let orders: Vec<[Channel; 3]> =
        asf.preorder.iter().map(|&b| rotation_channels(&asf.bones[b].dofs)).collect();
    let joints: Vec<Joint> = asf
        .preorder
        .iter()
        .zip(&orders)
        .map(|(&b, order)| {
            let bone = &asf.bones[b];
            let mut channels = Vec::with_capacity(6);
            if b == 0 {
                channels.extend([Channel::Xposition, Channel::Yposition, Channel::Zposition]);
            }
            channels.extend_from_slice(order);
            Joint {
                name: bone.name.clone(),
                parent: bone.parent.map(|p| joint_of[p]),
                offset: bone.parent.map_or([0.0; 3], |p| cm(asf.bones[p].vector)),
                channels,
                end_site: bone.children.is_empty().then(|| cm(bone.vector)),
            }
        })
        .collect();
    let skeleton = Skeleton { joints };
    let c = skeleton.channel_count();
    let mut values = Vec::with_capacity(amc.frames.saturating_mul(c));
    let mut previous: Vec<Option<[f64; 3]>> = vec![None; asf.preorder.len()];
    for f in 0..amc.frames {
        let row = &amc.values[f * amc.width..(f + 1) * amc.width];
        for (j, &b) in asf.preorder.iter().enumerate() {
            let bone = &asf.bones[b];
            let v = &row[amc.starts[b]..amc.starts[b] + bone.dofs.len()];
            let (mut axes, mut degrees) = (Vec::with_capacity(3), Vec::with_capacity(3));
            let mut translation = asf.position;
            for (d, &x) in bone.dofs.iter().zip(v) {
                match *d {
                    Dof::Rot(a) => {
                        axes.push(a);
                        degrees.push(if amc.radians { x.to_degrees() } else { x });
                    }
                    Dof::Trans(a) => translation[a] = x,
                    // Refused by the ASF reader.
                    Dof::Length => {}
                }
            }
            let local = local_rotation(bone.axis, &axes, &degrees);
            if b == 0 {
                values.extend_from_slice(&cm(translation));
            }
            let e = if axes.is_empty() {
                [0.0; 3]
            } else {
                quat_to_euler(local, orders[j], previous[j])
            };
            previous[j] = Some(e);
            values.extend_from_slice(&e);
        }
    }
    // The converted rows are the source of every later copy, written exactly (as their f64
    // text, without exponents: CMU's .amc files use none).
    parse::Parsed {
        skeleton,
        frame_time: DEFAULT_FRAME_TIME,
        frames: amc.frames,
        values,
        exponents: false,
        case_fixes: Vec::new(),
    }
}

/// `L = C M C^-1`, with `M` the dof rotation (listed order, fixed axes).
fn local_rotation(c: Quat, axes: &[usize], degrees: &[f64]) -> Quat {
    let m = asf::fixed_axes_rotation(axes, degrees);
    if c == quat::IDENTITY {
        m
    } else {
        quat::mul(c, quat::mul(m, quat::conj(c)))
    }
}
