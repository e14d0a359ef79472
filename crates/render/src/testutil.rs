//! Synthetic motions and run folders for the unit tests.
#![allow(clippy::unwrap_used)]

use reseq_artifacts::{self as artifacts, quat, ArtifactKind, Channel, Header, Joint, Motion};
use reseq_artifacts::{Path as ReseqPath, Skeleton};
use std::path::Path;

/// A hip with two legs that swing while the hip walks along +X.
pub(crate) fn walker(frames: usize) -> Motion {
    let leg = |name: &str, x: f64| Joint {
        name: name.into(),
        parent: Some(0),
        offset: [x, 0.0, 0.0],
        channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
        end_site: Some([0.0, -1.0, 0.0]),
    };
    let hip = Joint {
        name: "hip".into(),
        parent: None,
        offset: [0.0, 0.0, 0.0],
        channels: vec![Channel::Xposition, Channel::Yposition, Channel::Zposition],
        end_site: Some([0.0, 0.6, 0.0]),
    };
    let skeleton = Skeleton { joints: vec![hip, leg("lLeg", 0.2), leg("rLeg", -0.2)] };
    let mut rotations = Vec::new();
    let mut root_positions = Vec::new();
    for f in 0..frames {
        let swing = 0.5 * (f as f64 * 0.3).sin();
        rotations.push(quat::IDENTITY);
        rotations.push(quat::from_axis_angle([1.0, 0.0, 0.0], swing));
        rotations.push(quat::from_axis_angle([1.0, 0.0, 0.0], -swing));
        root_positions.push([0.05 * f as f64, 1.0, 0.0]);
    }
    Motion {
        sources: vec!["walker".into()],
        skeleton,
        frame_time: 1.0 / 30.0,
        frames,
        channels: vec![0.0; frames * 9],
        value_text: Default::default(),
        rotations,
        root_positions,
        height: 1.6,
        clip_starts: vec![0],
        source_frames: (0..frames).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    }
}

/// Writes a run folder into `dir`: motion.art (a walker of `source` frames), path.art along
/// `path`, output.art (a walker of `output` frames) when given, and report.json when given.
pub(crate) fn write_run(
    dir: &Path,
    source: usize,
    path: &[usize],
    output: Option<usize>,
    report: Option<&str>,
) {
    let header = |kind| Header::new(kind, "reseq-render-tests", "0");
    artifacts::write(&dir.join("motion.art"), &header(ArtifactKind::Motion), &walker(source))
        .unwrap();
    let jumps = crate::preview::jumps_of(path).iter().filter(|&&j| j).count();
    let p = ReseqPath {
        frames: path.to_vec(),
        waypoints: vec![path[0], path[path.len() - 1]],
        cost: 1.0,
        jumps,
        total_frames: source,
        notes: Vec::new(),
    };
    artifacts::write(&dir.join("path.art"), &header(ArtifactKind::Path), &p).unwrap();
    if let Some(n) = output {
        artifacts::write(&dir.join("output.art"), &header(ArtifactKind::Motion), &walker(n))
            .unwrap();
    }
    if let Some(text) = report {
        std::fs::write(dir.join("report.json"), text).unwrap();
    }
}
