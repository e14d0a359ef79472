//! The verdict: each figure of a re-sequence against a fixed limit or against its source's
//! own figure. The limits are here, once; every caller (the CLI's report.json, report.html)
//! shows these checks rather than re-deciding them.

use crate::Quality;
use serde::Serialize;

/// Largest number of backward steps (the local motion played in reverse).
pub const MAX_BACKWARD_STEPS: f64 = 0.0;
/// Largest number of root teleports.
pub const MAX_ROOT_TELEPORTS: f64 = 0.0;
/// Shortest mean copied segment, seconds.
pub const MIN_SEGMENT_MEAN_SECONDS: f64 = 0.25;
/// Shortest 10th-percentile copied segment, seconds (a cut every 12 frames at 120 Hz).
pub const MIN_SEGMENT_P10_SECONDS: f64 = 0.1;
/// A duration limit allows this relative shortfall: BVH files write the frame time rounded
/// (0.00833333 for 120 Hz), which makes 12 frames 0.09999996 s.
const FRAME_TIME_ROUNDING: f64 = 1e-6;
/// Largest mean discontinuity, times the source's.
pub const MAX_DISCONTINUITY_MEAN_RATIO: f64 = 1.3;
/// Largest maximum discontinuity, times the source's.
pub const MAX_DISCONTINUITY_MAX_RATIO: f64 = 1.5;
/// Largest foot skate, times the source's.
pub const MAX_FOOT_SKATE_RATIO: f64 = 1.2;
/// Largest heading drift, degrees above the source's.
pub const MAX_EXTRA_HEADING_DRIFT_DEGREES: f64 = 10.0;
/// Largest backward root fraction above the source's.
pub const MAX_EXTRA_BACKWARD_ROOT_FRACTION: f64 = 0.05;
/// Tempo range (1 = the source's speed).
pub const TEMPO_RANGE: std::ops::RangeInclusive<f64> = 0.9..=1.1;
/// Smallest coverage ...
pub const MIN_COVERAGE: f64 = 0.6;
/// ... checked only for outputs at least this many times as long as the source (a shorter
/// output cannot be expected to play most of its source): 5x, less the 2% by which a
/// requested length may be met.
pub const COVERAGE_MIN_LENGTH_RATIO: f64 = 4.9;

/// One line of the verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// The figure's name, with its unit.
    pub figure: &'static str,
    /// The output's value (None: unknown).
    pub value: Option<f64>,
    /// The source's own value, the baseline (None: unknown).
    pub source: Option<f64>,
    /// The rule, as text (`<= 1.3 x source`).
    pub limit: String,
    /// Whether the output keeps to the rule (None: a value is missing or the rule does not
    /// apply).
    pub pass: Option<bool>,
}

fn count(v: Option<usize>) -> Option<f64> {
    v.map(|v| v as f64)
}

fn check(
    figure: &'static str,
    value: Option<f64>,
    source: Option<f64>,
    limit: String,
    rule: impl FnOnce(f64, Option<f64>) -> Option<bool>,
) -> Check {
    let pass = value.and_then(|v| rule(v, source));
    Check { figure, value, source, limit, pass }
}

/// The checks of a re-sequence `output` against its `source` (both scored by
/// [`crate::quality`], the source with source frames `0..n`), `output_over_source_length` the
/// ratio of their frame counts. In a fixed order; `pass` is None when a value is missing or
/// the rule does not apply.
///
/// The per-frame means (discontinuity mean, foot skate, backward root fraction) are held
/// against the source at the frames the output plays ([`Quality::played_source`]) when the
/// output knows them, so that they judge what the re-sequencing added rather than which part
/// of the clip was chosen; the limit's text says which baseline was used. The largest
/// discontinuity stays against the whole clip's largest step: the biggest step the source
/// itself ever takes. Heading drift is held against the source at the played frames only for
/// an output no longer than its source: a section turns as that section does, a lengthened
/// output as the whole clip.
pub fn verdict(output: &Quality, source: &Quality, output_over_source_length: f64) -> Vec<Check> {
    let played = output.played_source.as_ref();
    let baseline = if played.is_some() { "source at the played frames" } else { "source" };
    let disc_mean = played.map_or(source.discontinuity_mean, |p| p.discontinuity_mean);
    let skate = played.map_or(source.foot_skate, |p| p.foot_skate);
    let backward = played.map_or(source.backward_root_fraction, |p| p.backward_root_fraction);
    // A re-sequence no longer than its source plays a section of it and should turn as that
    // section does; a longer one holds the clip's own drift (a lengthened straight walk stays
    // straight, however often its slightly curved strides are repeated).
    let section = played.filter(|_| output_over_source_length <= 1.0);
    let (heading, heading_baseline) = match section {
        Some(p) => (p.heading_drift_degrees, "source at the played frames"),
        None => (source.heading_drift_degrees, "source"),
    };
    let at_most = |limit: f64| move |v: f64, _: Option<f64>| Some(v <= limit);
    let at_least_seconds =
        |limit: f64| move |v: f64, _: Option<f64>| Some(v >= limit * (1.0 - FRAME_TIME_ROUNDING));
    let times = |ratio: f64| move |v: f64, s: Option<f64>| s.map(|s| v <= ratio * s);
    let plus = |extra: f64| move |v: f64, s: Option<f64>| s.map(|s| v <= s + extra);
    let coverage_applies = output_over_source_length >= COVERAGE_MIN_LENGTH_RATIO;
    vec![
        check(
            "backward steps",
            count(output.backward_steps),
            count(source.backward_steps),
            format!("<= {MAX_BACKWARD_STEPS}"),
            at_most(MAX_BACKWARD_STEPS),
        ),
        check(
            "root teleports",
            Some(output.root_teleports as f64),
            Some(source.root_teleports as f64),
            format!("<= {MAX_ROOT_TELEPORTS}"),
            at_most(MAX_ROOT_TELEPORTS),
        ),
        check(
            "copied segment mean (s)",
            output.segment_mean_seconds,
            source.segment_mean_seconds,
            format!(">= {MIN_SEGMENT_MEAN_SECONDS}"),
            at_least_seconds(MIN_SEGMENT_MEAN_SECONDS),
        ),
        check(
            "copied segment p10 (s)",
            output.segment_p10_seconds,
            source.segment_p10_seconds,
            format!(">= {MIN_SEGMENT_P10_SECONDS}"),
            at_least_seconds(MIN_SEGMENT_P10_SECONDS),
        ),
        check(
            "discontinuity mean",
            Some(output.discontinuity_mean),
            Some(disc_mean),
            format!("<= {MAX_DISCONTINUITY_MEAN_RATIO} x {baseline}"),
            times(MAX_DISCONTINUITY_MEAN_RATIO),
        ),
        check(
            "discontinuity max",
            Some(output.discontinuity_max),
            Some(source.discontinuity_max),
            format!("<= {MAX_DISCONTINUITY_MAX_RATIO} x source"),
            times(MAX_DISCONTINUITY_MAX_RATIO),
        ),
        check(
            "foot skate (H/s)",
            output.foot_skate,
            skate,
            format!("<= {MAX_FOOT_SKATE_RATIO} x {baseline}"),
            times(MAX_FOOT_SKATE_RATIO),
        ),
        check(
            "heading drift (deg)",
            Some(output.heading_drift_degrees),
            Some(heading),
            format!("<= {heading_baseline} + {MAX_EXTRA_HEADING_DRIFT_DEGREES}"),
            plus(MAX_EXTRA_HEADING_DRIFT_DEGREES),
        ),
        check(
            "backward root fraction",
            Some(output.backward_root_fraction),
            Some(backward),
            format!("<= {baseline} + {MAX_EXTRA_BACKWARD_ROOT_FRACTION}"),
            plus(MAX_EXTRA_BACKWARD_ROOT_FRACTION),
        ),
        check(
            "tempo",
            Some(output.tempo),
            Some(source.tempo),
            format!("{} ..= {}", TEMPO_RANGE.start(), TEMPO_RANGE.end()),
            |v, _| Some(TEMPO_RANGE.contains(&v)),
        ),
        check(
            "coverage",
            Some(output.coverage),
            Some(source.coverage),
            if coverage_applies {
                format!(">= {MIN_COVERAGE}")
            } else {
                format!("n/a below {COVERAGE_MIN_LENGTH_RATIO}x")
            },
            |v, _| coverage_applies.then_some(v >= MIN_COVERAGE),
        ),
    ]
}
