//! The floor under each frame, shared by the quality figures' contact rule and foot locking.
//!
//! The floor under a frame is the lowest foot height (both feet) within
//! [`FLOOR_HALF_WINDOW_SECONDS`] of it in its clip. A local floor, because the floor of a
//! capture is not level: the lowest foot of each 2 s window moves by up to 0.045 H along the
//! CMU clips in ../shared (60_01 0.045, 07_05 0.041, 16_15 0.009), nearly the 0.05 H contact
//! band, so that against the whole clip's lowest foot a stretch whose floor lies higher has its
//! feet in contact only at the deepest instants of each stance (60_01: 0.29 of the foot-steps in
//! contact against 0.69 on the local floor).

/// The floor under a frame is the lowest foot within this many seconds of it: a 2 s window
/// holds a whole stance of each foot even in a slow walk.
pub const FLOOR_HALF_WINDOW_SECONDS: f64 = 1.0;

/// Half the floor's window in frames at `frame_time` (at least 1).
pub fn half_window(frame_time: f64) -> usize {
    ((FLOOR_HALF_WINDOW_SECONDS / frame_time).round() as usize).max(1)
}

/// Per frame `t`, the lowest of `lowest[f]` (a frame's lowest foot height) over the frames `f`
/// of `t`'s range (`ranges`: `[start, end)` clips covering every frame) within `half` frames of
/// `t`: a sliding minimum, O(frames).
pub fn local_floors(lowest: &[f64], ranges: &[(usize, usize)], half: usize) -> Vec<f64> {
    let mut floors = vec![f64::INFINITY; lowest.len()];
    for &(s, e) in ranges {
        // `window` holds frames whose heights increase from its front, the front the lowest.
        let mut window = std::collections::VecDeque::new();
        let mut next = s;
        for (t, floor) in floors.iter_mut().enumerate().take(e).skip(s) {
            while next < e && next <= t + half {
                while window.back().is_some_and(|&b: &usize| lowest[b] >= lowest[next]) {
                    window.pop_back();
                }
                window.push_back(next);
                next += 1;
            }
            while window.front().is_some_and(|&f| f + half < t) {
                window.pop_front();
            }
            if let Some(&f) = window.front() {
                *floor = lowest[f];
            }
        }
    }
    floors
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sliding_minimum_is_the_lowest_within_the_window_and_the_clip() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let lowest: Vec<f64> = (0..97)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state % 1000) as f64 / 10.0
            })
            .collect();
        let ranges = [(0, 40), (40, 97)];
        for half in [1, 3, 10, 200] {
            let floors = local_floors(&lowest, &ranges, half);
            for &(s, e) in &ranges {
                for (t, &floor) in floors.iter().enumerate().take(e).skip(s) {
                    let window = t.saturating_sub(half).max(s)..(t + half + 1).min(e);
                    let expect = lowest[window].iter().copied().fold(f64::INFINITY, f64::min);
                    assert_eq!(floor, expect, "half {half}, frame {t}");
                }
            }
        }
        assert_eq!(half_window(1.0 / 120.0), 120);
        assert_eq!(half_window(5.0), 1);
    }
}
