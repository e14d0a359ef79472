//! ST-Isomap's temporal window (METHOD section 4), written once: the graph stage uses it for
//! the trivial neighbours, the sequence stage for forward playback on an Isomap graph, and the
//! quality figures for backward steps, which may not depend on each other.

/// The default window's length in seconds.
pub const TVWIN_SECONDS: f64 = 0.15;

/// `floor(TVWIN_SECONDS / frame_time)` frames, at least 1. The 1e-9 allowance keeps exact
/// ratios exact: `dt = 1/20` gives 3, not 2 (0.15 / 0.05 is 2.9999999999999996 in floating
/// point). A frame time that is not a positive finite number gives 1; a huge window saturates
/// (it only means every neighbour is trivial).
pub fn default_tvwin(frame_time: f64) -> usize {
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return 1;
    }
    ((TVWIN_SECONDS / frame_time + 1e-9).floor() as usize).max(1)
}

#[cfg(test)]
mod tests {
    use super::default_tvwin;

    #[test]
    fn known_answers() {
        assert_eq!(default_tvwin(1.0 / 120.0), 18);
        assert_eq!(default_tvwin(1.0 / 30.0), 4);
        assert_eq!(default_tvwin(1.0 / 20.0), 3);
        assert_eq!(default_tvwin(1.0), 1);
        assert_eq!(default_tvwin(0.0), 1);
        assert_eq!(default_tvwin(f64::NAN), 1);
        assert_eq!(default_tvwin(1e-300), usize::MAX);
    }
}
