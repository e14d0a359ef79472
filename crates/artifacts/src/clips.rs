//! Clip boundaries of a frame set of several clips (`clip_starts`: the first frame of each
//! clip, 0 first, as `Motion`, `Graph` and the metric payloads carry them). One definition for
//! every crate that must not play or difference across a concatenation.

/// `[start, end)` of each clip of a frame set of `total` frames (a missing leading 0 is
/// taken as given).
pub fn ranges(clip_starts: &[usize], total: usize) -> Vec<(usize, usize)> {
    let first = (clip_starts.first() != Some(&0)).then_some(0);
    let starts: Vec<usize> = first.into_iter().chain(clip_starts.iter().copied()).collect();
    let ends = starts.iter().skip(1).copied().chain(std::iter::once(total));
    starts.iter().copied().zip(ends).collect()
}

/// `[start, end)` of the clip holding frame `f`.
pub fn bounds(clip_starts: &[usize], total: usize, f: usize) -> (usize, usize) {
    let k = clip_starts.partition_point(|&s| s <= f);
    let start = if k == 0 { 0 } else { clip_starts[k - 1] };
    (start, clip_starts.get(k).copied().unwrap_or(total))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_bounds_of_three_clips() {
        assert_eq!(ranges(&[0, 4, 9], 12), vec![(0, 4), (4, 9), (9, 12)]);
        assert_eq!(ranges(&[4], 6), vec![(0, 4), (4, 6)]);
        assert_eq!(ranges(&[0], 3), vec![(0, 3)]);
        assert_eq!(bounds(&[0, 4, 9], 12, 0), (0, 4));
        assert_eq!(bounds(&[0, 4, 9], 12, 4), (4, 9));
        assert_eq!(bounds(&[0, 4, 9], 12, 8), (4, 9));
        assert_eq!(bounds(&[0, 4, 9], 12, 11), (9, 12));
    }
}
