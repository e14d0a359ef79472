//! `reseq run` and `reseq demo`: the whole chain in memory, the report and the summary.

use super::*;

/// The synthetic walk that `reseq demo` runs on, so that it works on a fresh machine.
pub(crate) const DEMO_CLIP: &[u8] = include_bytes!("../../../../fixtures/walk.bvh");

pub(crate) const DEMO_NAME: &str = "walk.bvh (built-in synthetic fixture)";

/// The demo's request: the default command lengthening the walk (360 frames) three times,
/// ending before it starts.
pub(crate) const DEMO_START: usize = 200;

pub(crate) const DEMO_END: usize = 40;

pub(crate) const DEMO_FRAMES: usize = 1080;

pub fn run_all(a: &RunArgs) -> Result<()> {
    let report = run_pipeline(&Source::Files(a.clips.clone()), a)?;
    print_summary(&report, &a.out);
    Ok(())
}

pub fn demo(a: &DemoArgs) -> Result<()> {
    // `reseq run`'s own defaults (clap's definitions are the one place they are written),
    // with the demo's request; the clip is the embedded one, so the placeholder is not read.
    let (start, end, frames) =
        (DEMO_START.to_string(), DEMO_END.to_string(), DEMO_FRAMES.to_string());
    let out = a.out.display().to_string();
    let flags = [
        DEMO_NAME,
        "--method",
        "st-isomap",
        "--metric",
        "lee",
        "--start",
        &start,
        "--end",
        &end,
        "--frames",
        &frames,
        "--out",
        &out,
    ];
    let (_, run) = super::chain::settings_from_flags(&flags)
        .map_err(|e| anyhow!("the demo's own settings do not parse: {e}"))?;
    let report = run_pipeline(&Source::Embedded { name: DEMO_NAME, bytes: DEMO_CLIP }, &run)?;
    print_summary(&report, &a.out);
    say!(
        "Open {} in Blender (File > Import > Motion Capture (.bvh)) to watch it.",
        a.out.join("resequenced.bvh").display()
    );
    Ok(())
}

pub(crate) fn print_summary(r: &Report, out: &Path) {
    say!(
        "{} frames ({} dropped as lead-in), k = {} (minimum {}), {} dims (elbow {}), path of {} \
         frames with {} jumps, cost {:.4}",
        r.frames,
        r.lead_in_dropped.iter().sum::<usize>(),
        r.k,
        r.min_k,
        r.dims,
        r.elbow,
        r.path.len(),
        r.jumps,
        r.path_cost
    );
    match (&r.quality, &r.source_quality) {
        (Some(q), Some(src)) => say!(
            "quality (source in brackets): backward steps {}, discontinuity mean {:.3} max {:.3} \
             [{:.3} {:.3}], root sliding {:.4} [{:.4}] body heights/s",
            q.backward_steps.unwrap_or(0),
            q.discontinuity_mean,
            q.discontinuity_max,
            src.discontinuity_mean,
            src.discontinuity_max,
            q.root_sliding,
            src.root_sliding
        ),
        _ => {
            if let Some(note) = &r.quality_note {
                say!("quality figures not computed: {note}");
            }
        }
    }
    if let Some(checks) = &r.verdict {
        let applies: Vec<_> = checks.iter().filter_map(|c| c.pass.map(|p| (c.figure, p))).collect();
        let failed: Vec<&str> = applies.iter().filter(|c| !c.1).map(|c| c.0).collect();
        let passed = applies.len() - failed.len();
        match failed.is_empty() {
            true => say!("verdict: {passed} of {} checks pass", applies.len()),
            false => say!(
                "verdict: {passed} of {} checks pass; failing: {}",
                applies.len(),
                failed.join(", ")
            ),
        }
    }
    for note in &r.path_notes {
        say!("note: {note}");
    }
    let mut files: Vec<&str> = crate::report::OUTPUT_FILES.to_vec();
    if r.settings.run.neighbours != Keep::All {
        for f in &mut files {
            if *f == "distances.art" {
                *f = crate::report::NEIGHBOURS_FILE;
            }
        }
    }
    if r.settings.post_processed {
        let at = files.iter().position(|f| *f == "resequenced.bvh").unwrap_or(files.len());
        files.insert(at, crate::report::POSTPROCESS_FILE);
    }
    // Above 5000 nodes the n x n artifacts are written only with --keep-artifacts.
    files.retain(|f| out.join(f).is_file());
    say!("Wrote {}: {}", out.display(), files.join(", "));
    // All-pairs geodesics and full MDS grow as n^2 to n^3: past a few thousand nodes say
    // what the landmark method would save.
    if r.settings.run.geodesic.landmarks.is_none() && r.kept_frames > LANDMARK_HINT_NODES {
        let seconds: f64 = r
            .stage_seconds
            .iter()
            .filter(|s| s.stage == "geodesic" || s.stage == "mds")
            .map(|s| s.seconds)
            .sum();
        say!(
            "note: all-pairs geodesics and full MDS on {} nodes took {seconds:.1} s; landmark \
             Isomap (--landmarks 500) needs memory and time linear in the nodes",
            r.kept_frames
        );
    }
}

/// Above this many nodes `run` (without --keep-artifacts) writes no n x n artifact: the n x n
/// f64 files would be over 200 MB, and nobody reads them but the stage commands.
pub(crate) const COMPACT_NODES: usize = 5000;

/// Above this many nodes a run without landmarks prints what `--landmarks` would save.
pub(crate) const LANDMARK_HINT_NODES: usize = 5000;

pub(crate) fn timed<T>(
    times: &mut Vec<StageTime>,
    stage: &'static str,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let t0 = Instant::now();
    let value = with_spinner(stage, f).with_context(|| format!("{stage} stage"));
    times.push(StageTime { stage, seconds: t0.elapsed().as_secs_f64() });
    value
}

/// Runs `f` under a spinner with the stage's name and elapsed time, on stderr; indicatif
/// draws nothing when stderr is not a terminal, so scripts, tests and CI logs see no
/// progress output.
pub(crate) fn with_spinner<T>(stage: &str, f: impl FnOnce() -> T) -> T {
    use std::io::IsTerminal;
    // Its ticker is a thread of its own: not started where nothing would be drawn, so that a
    // process that may start no thread (`ulimit -u`, `ulimit -v`) does not panic for it.
    if !std::io::stderr().is_terminal() {
        return f();
    }
    let spinner = indicatif::ProgressBar::new_spinner().with_message(format!("{stage}..."));
    if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed}") {
        spinner.set_style(style);
    }
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let value = f();
    spinner.finish_and_clear();
    value
}

pub(crate) fn run_pipeline(source: &Source, a: &RunArgs) -> Result<Report> {
    let settings = RunSettings::new(a)?;
    let staging = Staging::new(&a.out)?;
    let chain::Chain {
        settings,
        motion,
        tangent,
        distances,
        graph,
        geodesics,
        embedding,
        tail: chain::Tail { path, output, bvh },
        mut times,
    } = chain::run(source, settings)?;

    let t0 = Instant::now();
    // The artifacts are independent files: written side by side, unsynced, into the staging
    // folder, which nobody reads before the commit. A failed write names the folder the user
    // asked for, not only the staged file (the first failure in this list's order); the
    // staging folder is removed on the way out, so nothing of the run is left.
    type Write<'a> = Box<dyn Fn(&Path) -> Result<()> + Send + Sync + 'a>;
    let mut writes: Vec<(&str, Write)> = vec![
        ("motion.art", Box::new(|p| motion.write_staged(p))),
        ("tangent.art", Box::new(|p| tangent.write_staged(p))),
    ];
    // The compact route writes no n x n file (its geodesics are gone already).
    if geodesics.is_some() || !matches!(distances, PoseDistances::All(_)) {
        writes.push((distances.file_name(), Box::new(|p| distances.write_staged(p))));
    }
    writes.push(("graph.art", Box::new(|p| graph.write_staged(p))));
    if let Some(geodesics) = &geodesics {
        writes.push(("geodesics.art", Box::new(|p| geodesics.write_staged(p))));
    }
    writes.push(("embedding.art", Box::new(|p| embedding.write_staged(p))));
    writes.push(("path.art", Box::new(|p| path.write_staged(p))));
    if let Some(out) = &output {
        writes.push((crate::report::POSTPROCESS_FILE, Box::new(|p| out.write_staged(p))));
    }
    writes.push((
        "resequenced.bvh",
        Box::new(|p| crate::safe_io::write_staged_file(p, bvh.as_bytes())),
    ));
    let not_written = || format!("{}: the run was not written", a.out.display());
    use rayon::prelude::*;
    let written: Vec<Result<()>> =
        writes.par_iter().map(|(name, write)| write(&staging.path(name))).collect();
    written.into_iter().collect::<Result<()>>().with_context(not_written)?;
    times.push(StageTime { stage: "write-artifacts", seconds: t0.elapsed().as_secs_f64() });
    let artifacts: Vec<&str> = writes.iter().map(|w| w.0).collect();

    // The artifacts reach the disk (fsync) while the figures and the page are made: the
    // wait is for the device, not the processor. Both are done before the commit.
    let report = std::thread::scope(|scope| -> Result<Report> {
        // A thread that cannot start (`ulimit -u`) is a failure to report, not a panic.
        let syncing = std::thread::Builder::new()
            .spawn_scoped(scope, || reseq_artifacts::sync_staged(staging.dir.path(), &artifacts))
            .map_err(|e| {
                ResourceError(format!(
                    "cannot start a thread to sync the run's files: {e}{}",
                    limits_hint()
                ))
            })?;
        let made = (|| -> Result<Report> {
            let forward_tvwin = (settings.sequence.playback != reseq_sequence::Playback::Paper)
                .then(|| reseq_sequence::forward_tvwin(&graph.payload));
            let mut report = Report::new(
                settings,
                &motion.payload,
                &graph.payload,
                &embedding.payload,
                &path.payload,
                forward_tvwin,
                times,
            );
            // The output's figures and the source's are independent: scored side by side.
            let (output_quality, source_quality) = rayon::join(
                || chain::score(&bvh, &motion.payload, &path.payload),
                || chain::baseline(&motion.payload),
            );
            let scored = output_quality.and_then(|output| Ok((output, source_quality?)));
            match scored {
                Ok((output, source)) => {
                    let ratio = output.frames as f64 / source.frames as f64;
                    report.verdict = Some(reseq_quality::verdict(&output, &source, ratio));
                    report.quality = Some(output);
                    report.source_quality = Some(source);
                }
                // The figures describe the result; a skeleton they cannot score is no reason
                // to fail.
                Err(note) => report.quality_note = Some(note),
            }
            let json =
                serde_json::to_string_pretty(&report).context("cannot render report.json")? + "\n";
            crate::safe_io::write_staged_file(&staging.path("report.json"), json.as_bytes())
                .with_context(not_written)?;
            // report.html shows the artifacts and report.json just written: drawn from the
            // payloads in memory, the same bytes as `reseq_render::report_html` of the
            // folder, without reading back, hashing and checking every artifact (28 MB of
            // motion.art on an 11,717-frame library).
            let parts = reseq_render::RunParts {
                motion: &motion.payload,
                output: output.as_ref().map(|o| &o.payload),
                path: &path.payload,
                graph: Some(&graph.payload),
                embedding: Some(&embedding.payload),
                report_json: Some(&json),
            };
            let html = reseq_render::report_html_of(&parts).context("cannot render report.html")?;
            crate::safe_io::write_staged_file(
                &staging.path(reseq_render::REPORT_FILE),
                html.as_bytes(),
            )
            .with_context(not_written)?;
            Ok(report)
        })();
        // A panic there is a bug, not an input's fault: it goes on as the panic it was.
        let synced = syncing.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        synced.map_err(|e| crate::OutputError(e.to_string())).with_context(not_written)?;
        made
    })?;
    let pages = ["report.json", reseq_render::REPORT_FILE];
    reseq_artifacts::sync_staged(staging.dir.path(), &pages)
        .map_err(|e| crate::OutputError(e.to_string()))
        .with_context(not_written)?;
    staging.commit()?;
    Ok(report)
}

// ---------- one subcommand per stage ----------
