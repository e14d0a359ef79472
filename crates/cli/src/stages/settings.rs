//! Settings from arguments: each stage's typed settings built from its flags, checked before
//! anything is read (the crates check their own ranges again).

use super::*;

pub(crate) fn read_options(o: &MotionOpts) -> Result<reseq_mocap::ReadOptions> {
    let lead_in = o.lead_in;
    if let Some(t) = o.frame_time {
        if !(t.is_finite() && t > 0.0) {
            bail!("--frame-time must be a positive number of seconds, not {t}");
        }
    }
    if o.every == 0 {
        bail!("--every must be at least 1");
    }
    let l = &o.limits;
    Ok(reseq_mocap::ReadOptions {
        lead_in,
        frame_time: o.frame_time,
        every: o.every,
        limits: reseq_mocap::Limits {
            max_file_bytes: l.max_file_bytes,
            max_joints: l.max_joints,
            max_depth: l.max_depth,
            max_channels: l.max_channels,
        },
        up: o.up.map(crate::args::UpArg::axis),
    })
}

/// A BVH error, with the flag that raises the limit when a limit was hit: the mocap crate
/// knows its limits but not the command line that sets them.
pub(crate) fn mocap_error(e: reseq_mocap::MocapError) -> anyhow::Error {
    use reseq_mocap::MocapError as M;
    let flag = match &e {
        M::FileTooLarge { .. } => Some("--max-file-bytes"),
        M::TooManyJoints { .. } => Some("--max-joints"),
        M::TooDeep { .. } => Some("--max-depth"),
        M::TooManyChannels { .. } => Some("--max-channels"),
        _ => None,
    };
    match flag {
        Some(flag) => anyhow!("{e} (raise the limit with {flag})"),
        None => e.into(),
    }
}

pub(crate) fn tangent_settings(o: &TangentOpts) -> reseq_tangent::TangentSettings {
    reseq_tangent::TangentSettings {
        global: match o.global {
            GlobalArg::Include => artifacts::GlobalDof::Include,
            GlobalArg::Exclude => artifacts::GlobalDof::Exclude,
        },
    }
}

pub(crate) fn metric_settings(o: &MetricOpts) -> Result<reseq_metric::MetricSettings> {
    if !(o.velocity_weight.is_finite() && o.velocity_weight >= 0.0) {
        bail!("--velocity-weight must be a non-negative number, not {}", o.velocity_weight);
    }
    Ok(reseq_metric::MetricSettings {
        metric: match o.metric {
            MetricArg::L2 => artifacts::Metric::L2,
            MetricArg::Lee => artifacts::Metric::Lee,
        },
        velocity_weight: o.velocity_weight,
        joint_map: o.joint_map.as_deref().map(parse_joint_map).transpose()?,
    })
}

/// Above this many frames `--neighbours auto` keeps lists: the n x n matrix would be over
/// 200 MB (and its stages quadratic in time).
pub(crate) const AUTO_ALL_FRAMES: usize = 5000;

pub(crate) fn keep_choice(o: &MetricOpts, default: Keep) -> Result<Keep> {
    Ok(o.neighbours.unwrap_or(default))
}

/// `Auto` resolved for a motion of `frames` frames: lists long enough for the graph at a
/// fixed k (ST-Isomap skips each chosen neighbour's window of 2 tvwin + 1 frames), at least
/// 64; with `k` auto, the minimum is searched among them.
pub(crate) fn resolve_keep(
    keep: Keep,
    frames: usize,
    frame_time: f64,
    g: Option<&GraphOpts>,
) -> Result<Keep> {
    if keep != Keep::Auto {
        return Ok(keep);
    }
    if frames <= AUTO_ALL_FRAMES {
        return Ok(Keep::All);
    }
    let Some(g) = g else { return Ok(Keep::Nearest(64)) };
    let s = graph_settings(g)?;
    let k = match s.k {
        reseq_graph::KChoice::Fixed(k) => k,
        reseq_graph::KChoice::Auto => 8,
    };
    let want = match s.method {
        artifacts::Method::Isomap => k,
        artifacts::Method::StIsomap => {
            let window = 2 * reseq_graph::resolved_tvwin(&s, frame_time) + 1;
            (k + 1).saturating_mul(window)
        }
    };
    Ok(Keep::Nearest(want.max(64)))
}

/// `hips=L,R knees=L,R shoulders=L,R elbows=L,R`, the form `JointMap` displays as (and records
/// in the artifact header).
pub(crate) fn parse_joint_map(text: &str) -> Result<reseq_metric::JointMap> {
    let usage = "--joint-map must be `hips=L,R knees=L,R shoulders=L,R elbows=L,R` (joint names, \
                 left then right)";
    let mut found: [Option<[String; 2]>; 4] = Default::default();
    let roles = ["hips", "knees", "shoulders", "elbows"];
    for part in text.split_whitespace() {
        let (role, names) =
            part.split_once('=').ok_or_else(|| anyhow!("{usage}; `{part}` has no `=`"))?;
        let at = roles
            .iter()
            .position(|r| *r == role)
            .ok_or_else(|| anyhow!("{usage}; unknown role `{role}`"))?;
        let (l, r) = names
            .split_once(',')
            .filter(|(l, r)| !l.is_empty() && !r.is_empty() && !r.contains(','))
            .ok_or_else(|| anyhow!("{usage}; `{part}` must name two joints, `L,R`"))?;
        if found[at].replace([l.to_owned(), r.to_owned()]).is_some() {
            bail!("{usage}; `{role}` is given twice");
        }
    }
    let [hips, knees, shoulders, elbows] = found;
    let missing = |i: usize| anyhow!("{usage}; `{}` is missing", roles[i]);
    Ok(reseq_metric::JointMap {
        hips: hips.ok_or_else(|| missing(0))?,
        knees: knees.ok_or_else(|| missing(1))?,
        shoulders: shoulders.ok_or_else(|| missing(2))?,
        elbows: elbows.ok_or_else(|| missing(3))?,
    })
}

pub(crate) fn graph_settings(o: &GraphOpts) -> Result<reseq_graph::GraphSettings> {
    let k = o.k;
    for (name, v) in [("--c-atn", o.c_atn), ("--c-ctn", Some(o.c_ctn))] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                bail!("{name} must be a positive number, not {v}");
            }
        }
    }
    if o.tvwin == Some(0) {
        bail!("--tvwin must be at least 1 frame");
    }
    Ok(reseq_graph::GraphSettings {
        method: match o.method {
            MethodArg::Isomap => artifacts::Method::Isomap,
            MethodArg::StIsomap => artifacts::Method::StIsomap,
        },
        variant: match o.st_variant {
            VariantArg::Jenkins => artifacts::StVariant::Jenkins,
            VariantArg::Reweight => artifacts::StVariant::Reweight,
        },
        k,
        c_atn: o.c_atn,
        c_ctn: o.c_ctn,
        tvwin: o.tvwin,
        keep_largest: o.keep_largest,
        connect: o.connect,
    })
}

pub(crate) fn mds_settings(o: &MdsOpts) -> Result<reseq_mds::MdsSettings> {
    Ok(reseq_mds::MdsSettings { dims: o.dims })
}

pub(crate) fn geodesic_settings(o: &LandmarkOpts) -> Result<reseq_geodesic::GeodesicSettings> {
    if o.landmarks == Some(0) {
        bail!("--landmarks must be at least 1 (leave it out for all-pairs geodesics)");
    }
    Ok(reseq_geodesic::GeodesicSettings { landmarks: o.landmarks })
}

/// The sequence stage's settings. `frame_time` turns `--seconds` into frames; before the
/// motion is read (None) only the values are checked.
pub(crate) fn sequence_settings(
    o: &SequenceOpts,
    mode: ModeOpts,
    frame_time: Option<f64>,
) -> Result<reseq_sequence::SequenceSettings> {
    if !(o.jump_cost.is_finite() && o.jump_cost >= 0.0) {
        bail!("--jump-cost must be a finite number >= 0, not {}", o.jump_cost);
    }
    for (flag, v) in [("--threshold", o.threshold), ("--penalty", o.penalty), ("--dwell", o.dwell)]
    {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} must be a finite number >= 0, not {v}");
        }
    }
    if let Some(sec) = o.seconds {
        if !(sec.is_finite() && sec > 0.0) {
            bail!("--seconds must be a finite number of seconds > 0, not {sec}");
        }
    }
    let min_frames = match (o.frames, o.seconds, frame_time) {
        (Some(f), _, _) => Some(f),
        (None, Some(sec), Some(dt)) => Some(((sec / dt).round() as usize).max(1)),
        _ => None,
    };
    let playback = o.playback.unwrap_or(if mode.paper {
        PlaybackArg::Paper
    } else {
        PlaybackArg::MotionGraph
    });
    Ok(reseq_sequence::SequenceSettings {
        start: o.start,
        end: o.end,
        min_frames,
        via: o.via.clone(),
        playback: match playback {
            PlaybackArg::Paper => reseq_sequence::Playback::Paper,
            PlaybackArg::Forward => reseq_sequence::Playback::Forward,
            PlaybackArg::MotionGraph => reseq_sequence::Playback::MotionGraph,
        },
        jump_cost: o.jump_cost,
        threshold: o.threshold,
        penalty: o.penalty,
        dwell: o.dwell,
        seed: o.seed,
    })
}

/// The post-processing settings: re-integrated root and inertialized jumps unless --paper.
pub(crate) fn post_settings(
    o: &PostOpts,
    mode: ModeOpts,
    playback: reseq_sequence::Playback,
) -> Result<reseq_postprocess::PostSettings> {
    if !(o.blend_window.is_finite() && o.blend_window >= 0.0) {
        bail!("--blend-window must be a finite number of seconds >= 0, not {}", o.blend_window);
    }
    let root = o.root.unwrap_or(if mode.paper { RootArg::Source } else { RootArg::Reintegrate });
    let blend = o.blend.unwrap_or(if mode.paper { BlendArg::None } else { BlendArg::Inertialize });
    Ok(reseq_postprocess::PostSettings {
        root: match root {
            RootArg::Source => reseq_postprocess::RootMode::Source,
            RootArg::Reintegrate => reseq_postprocess::RootMode::Reintegrate,
        },
        blend: match blend {
            BlendArg::None => reseq_postprocess::Blend::None,
            BlendArg::Inertialize => reseq_postprocess::Blend::Inertialize,
            BlendArg::Crossfade => reseq_postprocess::Blend::Crossfade,
        },
        blend_window: o.blend_window,
        match_heading: o.heading == HeadingArg::MatchSource,
        // Measured on 16_15 (st-isomap, 23 -> 373, 525 frames, paper + reintegrate +
        // inertialize): discontinuity mean 2.32 without locking, 5.10 with it.
        foot_lock: o.foot_lock.unwrap_or(if playback == reseq_sequence::Playback::Paper {
            Switch::Off
        } else {
            Switch::On
        }) == Switch::On,
    })
}

/// Checks frame numbers against the motion before the expensive stages run.
pub(crate) fn check_frames(o: &SequenceOpts, n: usize) -> Result<()> {
    // The graph stage refuses one frame too (it has no neighbours); saying so here, before
    // the other stages run, can also say why there is only one.
    if n < 2 {
        bail!(
            "the motion has {n} frame(s) after the lead-in is dropped and --every is applied; \
             re-sequencing needs at least 2 (try --lead-in keep, or a smaller --every)"
        );
    }
    let named = [("--start", o.start), ("--end", o.end)]
        .into_iter()
        .chain(o.via.iter().map(|&v| ("--via", v)));
    for (flag, f) in named {
        if f >= n {
            bail!(
                "{flag} {f} is out of range: the motion has {n} frames (0..={}, counted after \
                 the lead-in)",
                n.saturating_sub(1)
            );
        }
    }
    if o.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    Ok(())
}

// ---------- the memory budget ----------
