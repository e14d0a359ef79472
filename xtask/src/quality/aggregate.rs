//! The per-combination means of the quality figures, and the comparisons of the claims.
//!
//! Kept apart from the pipeline so that the arithmetic can be tested on made-up runs.

use serde::Serialize;

/// The figures of one run that the table reports (a subset of `reseq_quality::Quality`, and
/// the outcome of `reseq_quality::verdict` against the source).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figures {
    pub frames: usize,
    pub jumps: usize,
    pub backward_steps: usize,
    pub discontinuity_mean: f64,
    pub discontinuity_max: f64,
    pub root_sliding: f64,
    /// None when the quality crate could not score foot skate on this run.
    pub foot_skate: Option<f64>,
    /// Mean copied segment, seconds (None: source frames unknown).
    pub segment_mean_seconds: Option<f64>,
    /// 10th percentile copied segment, seconds.
    pub segment_p10_seconds: Option<f64>,
    pub coverage: f64,
    pub heading_drift_degrees: f64,
    pub backward_root_fraction: f64,
    pub tempo: f64,
    pub root_teleports: usize,
    /// The verdict's checks that pass, and those decided (pass or fail; a check whose rule
    /// does not apply, or whose value is missing, is neither).
    pub checks_passed: usize,
    pub checks_decided: usize,
    /// The figures of the checks that fail, in the verdict's order.
    pub checks_failed: Vec<&'static str>,
}

/// The means over the successful runs of one combination. Every mean is None when no run
/// succeeded; the optional figures (foot skate, segments) are means over the runs that have
/// them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Aggregate {
    pub ok: usize,
    pub failed: usize,
    pub frames: Option<f64>,
    pub jumps: Option<f64>,
    pub backward_steps: Option<f64>,
    /// Mean over runs of each run's mean discontinuity.
    pub discontinuity_mean: Option<f64>,
    /// Mean over runs of each run's largest discontinuity.
    pub discontinuity_max: Option<f64>,
    /// The largest discontinuity of any run.
    pub discontinuity_worst: Option<f64>,
    pub root_sliding: Option<f64>,
    pub foot_skate: Option<f64>,
    /// How many runs have a foot-skate figure.
    pub foot_skate_runs: usize,
    pub segment_mean_seconds: Option<f64>,
    pub segment_p10_seconds: Option<f64>,
    pub coverage: Option<f64>,
    pub heading_drift_degrees: Option<f64>,
    pub backward_root_fraction: Option<f64>,
    pub tempo: Option<f64>,
    pub root_teleports: Option<f64>,
    /// The verdict's checks over the successful runs: passed, of decided.
    pub checks_passed: usize,
    pub checks_decided: usize,
    /// Each failing check's figure with the number of runs it fails in, in the verdict's
    /// order (first appearance).
    pub checks_failed: Vec<(&'static str, usize)>,
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, count) = values.fold((0.0, 0usize), |(s, c), v| (s + v, c + 1));
    (count > 0).then(|| sum / count as f64)
}

/// Aggregates runs in the order given (a fixed order, so the sums are bit-reproducible).
pub fn aggregate<E>(runs: &[Result<Figures, E>]) -> Aggregate {
    let ok: Vec<&Figures> = runs.iter().filter_map(|r| r.as_ref().ok()).collect();
    let m = |f: fn(&Figures) -> f64| mean(ok.iter().map(|r| f(r)));
    let some = |f: fn(&Figures) -> Option<f64>| mean(ok.iter().filter_map(|r| f(r)));
    let skate: Vec<f64> = ok.iter().filter_map(|r| r.foot_skate).collect();
    let mut checks_failed: Vec<(&'static str, usize)> = Vec::new();
    for name in ok.iter().flat_map(|r| r.checks_failed.iter()) {
        match checks_failed.iter_mut().find(|(n, _)| n == name) {
            Some((_, count)) => *count += 1,
            None => checks_failed.push((name, 1)),
        }
    }
    Aggregate {
        ok: ok.len(),
        failed: runs.len() - ok.len(),
        frames: m(|r| r.frames as f64),
        jumps: m(|r| r.jumps as f64),
        backward_steps: m(|r| r.backward_steps as f64),
        discontinuity_mean: m(|r| r.discontinuity_mean),
        discontinuity_max: m(|r| r.discontinuity_max),
        discontinuity_worst: ok.iter().map(|r| r.discontinuity_max).reduce(f64::max),
        root_sliding: m(|r| r.root_sliding),
        foot_skate: mean(skate.iter().copied()),
        foot_skate_runs: skate.len(),
        segment_mean_seconds: some(|r| r.segment_mean_seconds),
        segment_p10_seconds: some(|r| r.segment_p10_seconds),
        coverage: m(|r| r.coverage),
        heading_drift_degrees: m(|r| r.heading_drift_degrees),
        backward_root_fraction: m(|r| r.backward_root_fraction),
        tempo: m(|r| r.tempo),
        root_teleports: m(|r| r.root_teleports as f64),
        checks_passed: ok.iter().map(|r| r.checks_passed).sum(),
        checks_decided: ok.iter().map(|r| r.checks_decided).sum(),
        checks_failed,
    }
}

/// The mean of the present values (a comparison over several combinations, some of which
/// may have had no successful run); None when none is present.
pub fn mean_of(values: impl IntoIterator<Item = Option<f64>>) -> Option<f64> {
    mean(values.into_iter().flatten())
}

/// The relative change from `from` to `to` in percent (negative: `to` is lower).
pub fn percent_change(from: f64, to: f64) -> Option<f64> {
    (from != 0.0 && from.is_finite() && to.is_finite()).then(|| 100.0 * (to - from) / from)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn run(jumps: usize, back: usize, dm: f64, dx: f64, slide: f64, skate: Option<f64>) -> Figures {
        Figures {
            frames: 100 + jumps,
            jumps,
            backward_steps: back,
            discontinuity_mean: dm,
            discontinuity_max: dx,
            root_sliding: slide,
            foot_skate: skate,
            segment_mean_seconds: (jumps > 0).then(|| 1.0 / jumps as f64),
            segment_p10_seconds: None,
            coverage: 0.5,
            heading_drift_degrees: dm,
            backward_root_fraction: 0.0,
            tempo: 1.0,
            root_teleports: back,
            checks_passed: 10 - back,
            checks_decided: 10,
            checks_failed: ["backward steps", "root teleports"][..back.min(2)].to_vec(),
        }
    }

    #[test]
    fn means_skip_failures_and_missing_foot_skate() {
        let runs: Vec<Result<Figures, String>> = vec![
            Ok(run(2, 1, 1.0, 4.0, 0.1, Some(0.5))),
            Err("no forward path".into()),
            Ok(run(4, 0, 2.0, 10.0, 0.3, None)),
            Ok(run(6, 2, 3.0, 7.0, 0.2, Some(1.5))),
        ];
        let a = aggregate(&runs);
        assert_eq!((a.ok, a.failed), (3, 1));
        assert_eq!(a.frames, Some(104.0));
        assert_eq!(a.jumps, Some(4.0));
        assert_eq!(a.backward_steps, Some(1.0));
        assert_eq!(a.discontinuity_mean, Some(2.0));
        assert_eq!(a.discontinuity_max, Some(7.0));
        assert_eq!(a.discontinuity_worst, Some(10.0));
        assert!((a.root_sliding.unwrap() - 0.2).abs() < 1e-15);
        // Foot skate over the two runs that have it, not divided by three.
        assert_eq!(a.foot_skate, Some(1.0));
        assert_eq!(a.foot_skate_runs, 2);
        // Segments over the runs that have them; the verdict's checks summed, the failing
        // ones counted per figure in first-appearance order.
        assert_eq!(a.segment_mean_seconds, Some((0.5 + 0.25 + 1.0 / 6.0) / 3.0));
        assert_eq!(a.segment_p10_seconds, None);
        assert_eq!(a.root_teleports, Some(1.0));
        assert_eq!((a.checks_passed, a.checks_decided), (27, 30));
        assert_eq!(a.checks_failed, vec![("backward steps", 2), ("root teleports", 1)]);
    }

    #[test]
    fn all_failed_gives_no_means() {
        let runs: Vec<Result<Figures, String>> = vec![Err("a".into()), Err("b".into())];
        let a = aggregate(&runs);
        assert_eq!((a.ok, a.failed), (0, 2));
        assert_eq!(a.jumps, None);
        assert_eq!(a.discontinuity_worst, None);
        assert_eq!(a.foot_skate, None);
        assert_eq!(a.foot_skate_runs, 0);
        assert_eq!(a.tempo, None);
        assert_eq!((a.checks_passed, a.checks_decided), (0, 0));
        assert!(a.checks_failed.is_empty());
    }

    #[test]
    fn mean_of_ignores_absent_values() {
        assert_eq!(mean_of([Some(1.0), None, Some(3.0)]), Some(2.0));
        assert_eq!(mean_of([None, None]), None);
        assert_eq!(percent_change(2.0, 1.0), Some(-50.0));
        assert_eq!(percent_change(0.0, 1.0), None);
    }
}
