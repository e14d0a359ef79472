//! `reseq quality`: the motion-quality figures (METHOD section 9) of any BVH file.
//!
//! The file is scored as it is: by default no lead-in is dropped, the clip is its own
//! discontinuity reference, and with no source frame numbers jumps and backward steps are
//! unknown (null).

use anyhow::{bail, Context, Result};
use clap::Args;
use reseq_quality::{Quality, QualitySettings};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct QualityArgs {
    /// The BVH file to score; `-` reads it from standard input.
    pub clip: PathBuf,
    /// Lead-in handling: `keep` (default) scores every frame as written, `auto` drops the
    /// cgspeed reference pose and ease-in, a number drops exactly that many frames.
    #[arg(long, default_value = "keep")]
    pub lead_in: reseq_mocap::LeadIn,
    /// Override the file's frame time in seconds (speeds are per second).
    #[arg(long)]
    pub frame_time: Option<f64>,
    /// Contact threshold for foot skate, in file units above the clip's lowest foot height
    /// (default: 0.05 of the rest-pose height).
    #[arg(long)]
    pub foot_height: Option<f64>,
    /// The two foot joints, `LEFT,RIGHT` (default: lFoot/rFoot, LeftFoot/RightFoot,
    /// LeftAnkle/RightAnkle or lfoot/rfoot, whichever pair the skeleton has).
    #[arg(long)]
    pub feet: Option<String>,
    /// The clip's vertical axis [default: detected from the rest pose].
    #[arg(long, value_enum)]
    pub up: Option<reseq_artifacts::Up>,
    /// Print the figures as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The weighted joints, for a skeleton no built-in naming profile fits (as `reseq run
    /// --joint-map`): `hips=L,R knees=L,R shoulders=L,R elbows=L,R`, left then right.
    #[arg(long)]
    pub joint_map: Option<reseq_metric::JointMap>,
}

/// The motion with the joints of `map` renamed to the names of a built-in naming profile
/// none of whose names the skeleton uses otherwise, so that the quality figures find their
/// weighted joints; the profile's own name is then reported as `--joint-map`.
fn mapped(
    mut motion: reseq_artifacts::Motion,
    map: &reseq_metric::JointMap,
    name: &str,
) -> Result<reseq_artifacts::Motion> {
    use reseq_artifacts::profiles::PROFILES;
    let given: [&str; 8] = [
        &map.hips[0],
        &map.hips[1],
        &map.knees[0],
        &map.knees[1],
        &map.shoulders[0],
        &map.shoulders[1],
        &map.elbows[0],
        &map.elbows[1],
    ];
    let mut index = [0usize; 8];
    for (slot, joint) in index.iter_mut().zip(given) {
        *slot = motion.skeleton.joint_index(joint).ok_or_else(|| {
            let joints: Vec<&str> =
                motion.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
            anyhow::anyhow!(
                "--joint-map names `{joint}`, which is not a joint of {name} (its joints: {})",
                joints.join(", ")
            )
        })?;
    }
    let free = PROFILES.iter().find(|p| {
        motion
            .skeleton
            .joints
            .iter()
            .enumerate()
            .all(|(i, j)| index.contains(&i) || !p.weighted.contains(&j.name.as_str()))
    });
    let Some(profile) = free else {
        bail!("--joint-map: {name} already uses names of every built-in naming profile for other joints");
    };
    for (i, target) in index.iter().zip(profile.weighted) {
        motion.skeleton.joints[*i].name = target.to_owned();
    }
    Ok(motion)
}

fn feet(s: &str) -> Result<[String; 2]> {
    match s.split(',').map(str::trim).collect::<Vec<_>>()[..] {
        [l, r] if !l.is_empty() && !r.is_empty() => Ok([l.to_owned(), r.to_owned()]),
        _ => bail!("--feet must be two joint names, `LEFT,RIGHT`, not `{s}`"),
    }
}

pub fn run(a: &QualityArgs) -> Result<()> {
    // Settings first, so a bad flag fails before the file is read.
    let opts = reseq_mocap::ReadOptions {
        lead_in: a.lead_in,
        frame_time: a.frame_time,
        up: a.up,
        ..reseq_mocap::ReadOptions::default()
    };
    opts.check().map_err(crate::stages::flagged)?;
    let settings = QualitySettings {
        tvwin: None,
        foot_height: a.foot_height,
        feet: a.feet.as_deref().map(feet).transpose()?,
    };
    let (motion, name) = if crate::stdin::is_stdin(&a.clip) {
        // The same bounded read as a file, and only a BVH is scored.
        let bytes = crate::stdin::read(opts.limits.max_file_bytes, None)?;
        if bytes.iter().all(u8::is_ascii_whitespace) {
            bail!("{} is empty: nothing came on standard input", crate::stdin::NAME);
        }
        if crate::stdin::sniff(&bytes) != Some(crate::stdin::Kind::Bvh) {
            bail!("{}: not a BVH (it does not start with HIERARCHY)", crate::stdin::NAME);
        }
        let motion = reseq_mocap::parse_bvh(&bytes, crate::stdin::NAME, &opts)
            .with_context(|| format!("cannot read {}", crate::stdin::NAME))?;
        (motion, crate::stdin::NAME.to_owned())
    } else {
        let motion = reseq_mocap::read_bvh_file(&a.clip, &opts)
            .with_context(|| format!("cannot read {}", a.clip.display()))?;
        (motion, a.clip.display().to_string())
    };
    let motion = match &a.joint_map {
        Some(map) => mapped(motion, map, &name)?,
        None => motion,
    };
    let mut q = reseq_quality::quality(&motion, None, &motion, &settings).map_err(|e| match e {
        e @ reseq_quality::QualityError::NoProfile { .. } => anyhow::anyhow!(
            "cannot score {name}: {e}; name its weighted joints with --joint-map \
             'hips=L,R knees=L,R shoulders=L,R elbows=L,R'"
        ),
        e => anyhow::Error::new(e).context(format!("cannot score {name}")),
    })?;
    if a.joint_map.is_some() {
        q.profile = "--joint-map".to_owned();
    }
    if a.json {
        say!("{}", serde_json::to_string_pretty(&q)?);
    } else {
        say_raw!("{}", table(&name, &q));
    }
    Ok(())
}

fn table(name: &str, q: &Quality) -> String {
    let count = |v: Option<usize>| {
        v.map_or_else(|| "n/a (source frames unknown)".into(), |v| v.to_string())
    };
    let seconds = |v: Option<f64>| {
        v.map_or_else(|| "n/a (source frames unknown)".into(), |v| format!("{v:.4}"))
    };
    let unit = |v: Option<f64>| if v.is_some() { "s" } else { "" };
    let rows: Vec<(&str, String, &str)> = vec![
        ("frames", q.frames.to_string(), ""),
        ("jumps", count(q.jumps), ""),
        ("backward steps", count(q.backward_steps), ""),
        ("discontinuity mean", format!("{:.4}", q.discontinuity_mean), "x median step"),
        ("discontinuity max", format!("{:.4}", q.discontinuity_max), "x median step"),
        ("root sliding", format!("{:.6}", q.root_sliding), "H/s"),
        (
            "foot skate",
            q.foot_skate.map_or_else(
                || format!("n/a ({})", q.foot_skate_note.as_deref().unwrap_or("unknown")),
                |v| format!("{v:.6}"),
            ),
            if q.foot_skate.is_some() { "H/s" } else { "" },
        ),
        ("copied segment mean", seconds(q.segment_mean_seconds), unit(q.segment_mean_seconds)),
        ("copied segment p10", seconds(q.segment_p10_seconds), unit(q.segment_p10_seconds)),
        ("coverage", format!("{:.4}", q.coverage), "of the reference's 0.25 s windows"),
        ("heading drift", format!("{:.2}", q.heading_drift_degrees), "degrees"),
        ("backward root", format!("{:.4}", q.backward_root_fraction), "of frames"),
        ("tempo", format!("{:.4}", q.tempo), "x reference"),
        ("root teleports", q.root_teleports.to_string(), ""),
    ];
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let mut out = format!("{name}\n");
    for (label, value, unit) in rows {
        let line = format!("  {label:<width$}  {value} {unit}");
        out.push_str(line.trim_end());
        out.push('\n');
    }
    let feet = q.feet.as_ref().map_or_else(|| "none".to_owned(), |f| f.join(", "));
    out.push_str(&format!(
        "  (Lee weights: {} profile; feet: {feet}; contact within {:.4} units; coverage within \
         {} rad)\n",
        q.profile, q.foot_height, q.coverage_threshold
    ));
    out
}
