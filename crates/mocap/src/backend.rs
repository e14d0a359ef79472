//! bvh_anim 0.4 behind a guard, cross-checked against our own parse.
//!
//! The validator has already accepted the text, so bvh_anim should neither panic nor fail; if
//! it does, or reads something different from what we read, the file is refused rather than
//! trusted to either parser.

use crate::parse::Parsed;
use crate::MocapError;
use bvh_anim::ChannelType;
use reseq_artifacts::Channel;

fn same_channel(ours: Channel, theirs: ChannelType) -> bool {
    matches!(
        (ours, theirs),
        (Channel::Xposition, ChannelType::PositionX)
            | (Channel::Yposition, ChannelType::PositionY)
            | (Channel::Zposition, ChannelType::PositionZ)
            | (Channel::Xrotation, ChannelType::RotationX)
            | (Channel::Yrotation, ChannelType::RotationY)
            | (Channel::Zrotation, ChannelType::RotationZ)
    )
}

/// True when bvh_anim's f32 is our f64 rounded to f32 (allowing one f32 ulp, since decimal ->
/// f64 -> f32 may round differently from decimal -> f32).
fn agrees(ours: f64, theirs: f32) -> bool {
    let rounded = ours as f32;
    if rounded == theirs {
        return true;
    }
    let ulp = f64::from(f32::EPSILON) * ours.abs().max(f64::from(f32::MIN_POSITIVE));
    (f64::from(theirs) - ours).abs() <= ulp
}

fn agrees3(ours: [f64; 3], theirs: [f32; 3]) -> bool {
    ours.iter().zip(theirs).all(|(&a, b)| agrees(a, b))
}

/// Parses `text` with bvh_anim and checks it read what `ours` read.
pub(crate) fn cross_check(text: &str, file: &str, ours: &Parsed) -> Result<(), MocapError> {
    let mismatch = |what: String| MocapError::BackendMismatch { file: file.to_owned(), what };
    // bvh_anim knows keywords and channel names in their canonical case only: give it the
    // text with those we read in another case respelled (same lengths, same lines).
    let mut bytes = text.as_bytes().to_vec();
    for &(at, canonical) in &ours.case_fixes {
        if let Some(slot) = bytes.get_mut(at..at + canonical.len()) {
            slot.copy_from_slice(canonical.as_bytes());
        }
    }
    let bvh = match std::panic::catch_unwind(|| bvh_anim::from_bytes(&bytes)) {
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into());
            return Err(MocapError::BackendPanic { file: file.to_owned(), message });
        }
        Ok(Err(e)) => {
            return Err(MocapError::BackendError { file: file.to_owned(), message: e.to_string() })
        }
        Ok(Ok(bvh)) => bvh,
    };

    let joints = &ours.skeleton.joints;
    let theirs: Vec<_> = bvh.joints().collect();
    if theirs.len() != joints.len() {
        return Err(mismatch(format!("{} joints, bvh_anim found {}", joints.len(), theirs.len())));
    }
    let channel_count = ours.skeleton.channel_count();
    if bvh.num_channels() != channel_count || bvh.num_frames() != ours.frames {
        return Err(mismatch(format!(
            "{} channels x {} frames, bvh_anim found {} x {}",
            channel_count,
            ours.frames,
            bvh.num_channels(),
            bvh.num_frames()
        )));
    }
    let mut at = 0;
    for (i, (ours_j, theirs_j)) in joints.iter().zip(&theirs).enumerate() {
        let t = theirs_j.data();
        // bvh_anim splits header lines at `:` as well as whitespace and drops empty fields,
        // so it keeps only the first non-empty part of a name (`mixamorig:Hips` ->
        // `mixamorig`, `:knee` -> `knee`, the latter found by fuzzing). Our name is the whole
        // token; compare what bvh_anim can represent.
        let comparable = ours_j.name.split(':').find(|s| !s.is_empty()).unwrap_or("");
        if t.name().as_bytes() != comparable.as_bytes() {
            return Err(mismatch(format!(
                "joint {i} is `{}`, bvh_anim read `{}`",
                ours_j.name,
                String::from_utf8_lossy(t.name().as_bytes())
            )));
        }
        if t.parent_index() != ours_j.parent {
            return Err(mismatch(format!(
                "joint `{}` has parent {:?}, bvh_anim read {:?}",
                ours_j.name,
                ours_j.parent,
                t.parent_index()
            )));
        }
        let tc = t.channels();
        let layout_ok = tc.len() == ours_j.channels.len()
            && tc.iter().zip(&ours_j.channels).enumerate().all(|(k, (c, &o))| {
                same_channel(o, c.channel_type()) && c.motion_index() == at + k
            });
        if !layout_ok {
            return Err(mismatch(format!("joint `{}` has different channels", ours_j.name)));
        }
        at += tc.len();
        // bvh_anim's root type has no End Site: it writes an End Site directly under ROOT
        // over the root's OFFSET, so a lone root with an End Site cannot be compared.
        let root_with_site = i == 0 && ours_j.end_site.is_some();
        if !root_with_site {
            let o = t.offset();
            if !agrees3(ours_j.offset, [o.x, o.y, o.z]) {
                return Err(mismatch(format!("joint `{}` has a different OFFSET", ours_j.name)));
            }
            let site_ok = match (ours_j.end_site, t.end_site()) {
                (None, None) => true,
                (Some(a), Some(b)) => agrees3(a, [b.x, b.y, b.z]),
                _ => false,
            };
            if !site_ok {
                return Err(mismatch(format!("joint `{}` has a different End Site", ours_j.name)));
            }
        }
    }
    let expected_time = ours.frame_time;
    let their_time = bvh.frame_time().as_secs_f64();
    // bvh_anim truncates the frame time to whole nanoseconds.
    if (their_time - expected_time).abs() > 2e-9 {
        return Err(mismatch(format!("frame time {expected_time}, bvh_anim read {their_time}")));
    }
    let mut frames = 0;
    for (f, frame) in bvh.frames().enumerate() {
        let row = ours.values.get(f * channel_count..(f + 1) * channel_count).unwrap_or(&[]);
        let values = frame.as_slice();
        if values.len() != row.len() {
            return Err(mismatch(format!("frame {f} has a different number of values")));
        }
        if let Some(k) = row.iter().zip(values).position(|(&a, &b)| !agrees(a, b)) {
            return Err(mismatch(format!(
                "frame {f} channel {k}: {} here, {} in bvh_anim (misaligned motion data?)",
                row[k], values[k]
            )));
        }
        frames += 1;
    }
    if frames != ours.frames {
        return Err(mismatch(format!("{} frames, bvh_anim iterated {frames}", ours.frames)));
    }
    Ok(())
}
