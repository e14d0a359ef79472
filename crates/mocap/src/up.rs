//! Which file axis is up, detected from the rest pose (offsets summed, every rotation zero).
//!
//! BVH does not say. By names: the direction from the feet (a naming profile's ankles, else
//! joints named `*foot*` or `*ankle*`) to the head (a joint named `*head*`): up is Z when
//! that direction's largest component is +Z, else Y. Without those names, the extents of the
//! rest pose: Z when its Z extent is over twice its Y extent (a standing figure is far taller
//! than it is deep), else Y. A figure lying down, upside down or undecidable is called Y up,
//! BVH's convention; `--up` overrides.

use reseq_artifacts::{profiles, Skeleton, Up};

/// Rest-pose positions of every joint (file axes).
pub(crate) fn rest_positions(skeleton: &Skeleton) -> Vec<[f64; 3]> {
    let mut pos: Vec<[f64; 3]> = Vec::with_capacity(skeleton.joints.len());
    for joint in &skeleton.joints {
        let base = joint.parent.and_then(|p| pos.get(p).copied()).unwrap_or([0.0; 3]);
        pos.push([base[0] + joint.offset[0], base[1] + joint.offset[1], base[2] + joint.offset[2]]);
    }
    pos
}

fn named(skeleton: &Skeleton, part: &str) -> Vec<usize> {
    let part = part.to_ascii_lowercase();
    (0..skeleton.joints.len())
        .filter(|&j| skeleton.joints[j].name.to_ascii_lowercase().contains(&part))
        .collect()
}

/// The up axis of a skeleton's rest pose (module docs).
pub fn detect_up(skeleton: &Skeleton) -> Up {
    let pos = rest_positions(skeleton);
    let feet: Vec<usize> = match profiles::find(skeleton) {
        Some((p, _)) => p.feet.iter().filter_map(|n| skeleton.joint_index(n)).collect(),
        None => {
            let f = named(skeleton, "foot");
            if f.is_empty() {
                named(skeleton, "ankle")
            } else {
                f
            }
        }
    };
    // The first `*head*` joint: `Head` before `HeadEnd`-like leaves, and never `forehead`
    // before the head itself in the skeletons seen (file order is root to leaves).
    let head = named(skeleton, "head").first().copied();
    if let (Some(h), false) = (head, feet.is_empty()) {
        let mut d = pos[h];
        for &f in &feet {
            for (a, v) in d.iter_mut().zip(pos[f]) {
                *a -= v / feet.len() as f64;
            }
        }
        let largest = (0..3).max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs())).unwrap_or(1);
        return if largest == 2 && d[2] > 0.0 { Up::Z } else { Up::Y };
    }
    let extent = |axis: usize| {
        let (lo, hi) = pos
            .iter()
            .chain(
                // End Sites count: a chain of one joint and its End Site has a height.
                &skeleton
                    .joints
                    .iter()
                    .zip(&pos)
                    .filter_map(|(j, p)| {
                        j.end_site.map(|e| [p[0] + e[0], p[1] + e[1], p[2] + e[2]])
                    })
                    .collect::<Vec<_>>(),
            )
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[axis]), hi.max(p[axis]))
            });
        hi - lo
    };
    if extent(2) > 2.0 * extent(1) {
        Up::Z
    } else {
        Up::Y
    }
}
