//! report.html: one self-contained page per run (inline CSS, images as data: URIs, no
//! scripts, no network), with the settings, the figures, the preview and report.json's numbers.

use crate::plots::{embedding_plot, residual_variance_plot};
use crate::preview::{preview_gif, PreviewOptions};
use crate::run::{RunDir, RunParts};
use crate::RenderError;
use base64::Engine;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The report's file name inside a run folder.
pub const REPORT_FILE: &str = "report.html";

/// The preview embedded in the report: small, so `reseq run` stays quick and the page light.
const REPORT_PREVIEW: PreviewOptions =
    PreviewOptions { panel_width: 320, panel_height: 240, max_fps: 20.0, max_frames: 160 };

/// report.json's list of checks, shown first as the verdict table.
const VERDICT: &str = "verdict";

/// True for report.json's verdict when it is a list (its own section) or null (none): it is
/// then left out of the summary and the numbers. Anything else there is shown as it is.
fn is_verdict(key: &str, v: &Value) -> bool {
    key == VERDICT && (v.is_array() || v.is_null())
}

/// report.json's figures of the result and of its source, shown side by side.
const QUALITY: &str = "quality";
const SOURCE_QUALITY: &str = "source_quality";
/// Inside `quality`: the source's own figures at the frames the result plays.
const PLAYED_SOURCE: &str = "played_source";

/// The quality figures in reading order, with a label and a unit (METHOD section 9); keys
/// not listed here follow in report.json's order, under their own names.
const FIGURES: [(&str, &str, &str); 20] = [
    ("frames", "frames", "frames"),
    ("jumps", "jumps", "steps"),
    ("backward_steps", "backward steps", "steps"),
    ("segment_mean_seconds", "copied segment, mean", "s"),
    ("segment_p10_seconds", "copied segment, 10th percentile", "s"),
    ("discontinuity_mean", "discontinuity, mean", "x the source's median step"),
    ("discontinuity_max", "discontinuity, max", "x the source's median step"),
    ("root_sliding", "root sliding", "body heights / s"),
    ("foot_skate", "foot skate", "body heights / s"),
    ("root_teleports", "root teleports", "steps"),
    ("heading_drift_degrees", "heading drift", "degrees"),
    ("backward_root_fraction", "backward root", "fraction of frames"),
    ("tempo", "tempo", "x the source's pose change per frame"),
    ("coverage", "coverage of the source", "fraction of 0.25 s windows"),
    ("coverage_threshold", "coverage threshold", "rad (mean joint rotation)"),
    ("tvwin", "backward-step window", "frames"),
    ("foot_height", "contact height", "file units above the lowest foot"),
    ("feet", "feet", ""),
    ("profile", "naming profile", ""),
    ("reference_median", "source's median step", "Lee distance"),
];

/// One table of the result's figures beside the source's (whole clip) and, where report.json
/// has them, the source's at the frames the result plays (the verdict's baseline for the
/// per-frame means).
fn quality_table(quality: Option<&Value>, source: Option<&Value>) -> String {
    let played = quality.and_then(|q| q.get(PLAYED_SOURCE)).filter(|p| p.is_object());
    let mut keys: Vec<(String, String, String)> =
        FIGURES.iter().map(|&(k, l, u)| (k.into(), l.into(), u.into())).collect();
    for v in [quality, source].into_iter().flatten() {
        if let Value::Object(map) = v {
            for k in map.keys() {
                if k != PLAYED_SOURCE && !keys.iter().any(|(known, ..)| known == k) {
                    keys.push((k.clone(), k.clone(), String::new()));
                }
            }
        }
    }
    let mut t = String::from(
        "<table class=\"quality\"><tr><th>figure</th><th>unit</th><th>result</th>\
         <th>source (whole clip)</th>",
    );
    if played.is_some() {
        t.push_str("<th>source at the played frames</th>");
    }
    t.push_str("</tr>");
    let cell = |v: Option<&Value>, k: &str| v.and_then(|v| v.get(k)).map(value_html);
    for (k, label, unit) in keys {
        let (q, s) = (cell(quality, &k), cell(source, &k));
        if q.is_none() && s.is_none() {
            continue;
        }
        let dash = || value_html(&Value::Null);
        let _ = write!(
            t,
            "<tr><th>{}</th><td>{}</td><td>{}</td><td>{}</td>",
            esc(&label),
            esc(&unit),
            q.unwrap_or_else(dash),
            s.unwrap_or_else(dash)
        );
        if played.is_some() {
            let _ = write!(t, "<td>{}</td>", cell(played, &k).unwrap_or_default());
        }
        t.push_str("</tr>");
    }
    t.push_str("</table>\n");
    t
}

/// Long number lists (the path) are cut to this many entries in tables.
const LIST_LIMIT: usize = 60;

fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))
}

fn scalar(v: &Value) -> Option<String> {
    match v {
        Value::Null => Some("\u{2014}".into()),
        Value::Bool(b) => Some(b.to_string()),
        Value::Number(n) => Some(match n.as_f64() {
            Some(f) if n.is_f64() => format_float(f),
            _ => n.to_string(),
        }),
        Value::String(s) => Some(s.clone()),
        _ => None,
    }
}

fn format_float(f: f64) -> String {
    if f == 0.0 || (1e-4..1e6).contains(&f.abs()) {
        let s = format!("{f:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_owned()
    } else {
        format!("{f:.4e}")
    }
}

/// Any JSON value as HTML: scalars as text, lists of scalars joined (long ones cut, the full
/// list in a <details>), lists of objects as a table, objects as a key/value table.
fn value_html(v: &Value) -> String {
    if let Some(s) = scalar(v) {
        return esc(&s);
    }
    match v {
        Value::Array(items) if items.is_empty() => "(none)".into(),
        Value::Array(items) if items.iter().all(|i| scalar(i).is_some()) => {
            let all: Vec<String> = items.iter().filter_map(scalar).collect();
            if all.len() <= LIST_LIMIT {
                esc(&all.join(", "))
            } else {
                format!(
                    "<details><summary>{} \u{2026} ({} values)</summary><p class=\"list\">{}</p>\
                     </details>",
                    esc(&all[..LIST_LIMIT].join(", ")),
                    all.len(),
                    esc(&all.join(", "))
                )
            }
        }
        Value::Array(items) if items.iter().all(Value::is_object) => records_table(items),
        Value::Array(items) => items.iter().map(value_html).collect::<Vec<_>>().join("<br>"),
        Value::Object(map) => {
            let rows: Vec<(String, &Value)> = map.iter().map(|(k, v)| (k.clone(), v)).collect();
            kv_table(&rows)
        }
        _ => String::new(),
    }
}

fn kv_table(rows: &[(String, &Value)]) -> String {
    let mut t = String::from("<table class=\"kv\">");
    for (k, v) in rows {
        let _ = write!(t, "<tr><th>{}</th><td>{}</td></tr>", esc(k), value_html(v));
    }
    t.push_str("</table>");
    t
}

/// A list of objects as one table, columns in first-seen key order (serde_json sorts keys).
fn records_table(items: &[Value]) -> String {
    let mut cols: Vec<&str> = Vec::new();
    for i in items {
        if let Value::Object(m) = i {
            for k in m.keys() {
                if !cols.contains(&k.as_str()) {
                    cols.push(k);
                }
            }
        }
    }
    let mut t = String::from("<table><tr>");
    for c in &cols {
        let _ = write!(t, "<th>{}</th>", esc(c));
    }
    t.push_str("</tr>");
    for i in items {
        t.push_str("<tr>");
        for c in &cols {
            let cell = i.get(*c).map(value_html).unwrap_or_default();
            let _ = write!(t, "<td>{cell}</td>");
        }
        t.push_str("</tr>");
    }
    t.push_str("</table>");
    t
}

const CSS: &str =
    "body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:2em auto;max-width:1100px;\
padding:0 1em;color:#222;line-height:1.4}h1{font-size:1.6em;margin-bottom:.2em}\
h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}\
table{border-collapse:collapse;margin:.5em 0}th,td{border:1px solid #ddd;padding:.25em .6em;\
text-align:left;vertical-align:top}th{background:#f4f4f4;font-weight:600}\
table.kv th{width:14em}td{font-variant-numeric:tabular-nums}.list{max-width:60em;\
word-wrap:break-word}figure{margin:1em 0}img{max-width:100%;height:auto;border:1px solid #eee}\
figcaption{color:#555;font-size:.9em}.note{color:#777}nav a{margin-right:1em}\
table.verdict td.pass{background:#e3f4e6;color:#1a7f37;font-weight:600}\
table.verdict td.fail{background:#fbe3e3;color:#c0262d;font-weight:600}\
table.verdict td.na{color:#777}p.verdict{font-weight:600}";

/// The verdict of report.json (a list of checks, each `{figure, value, source, limit,
/// pass}`) as a summary line and a table; pass in green, fail in red, no answer as n/a.
fn verdict_html(checks: &[Value]) -> String {
    let pass = |c: &Value| c.get("pass").and_then(Value::as_bool);
    let passed = checks.iter().filter(|c| pass(c) == Some(true)).count();
    let failed = checks.iter().filter(|c| pass(c) == Some(false)).count();
    let unknown = checks.len() - passed - failed;
    let mut h = format!("<p class=\"verdict\">{passed} of {} checks pass", checks.len());
    let mut rest = Vec::new();
    if failed > 0 {
        rest.push(format!("{failed} fail"));
    }
    if unknown > 0 {
        rest.push(format!("{unknown} n/a"));
    }
    if !rest.is_empty() {
        let _ = write!(h, " ({})", rest.join(", "));
    }
    h.push_str(".</p>\n");
    if checks.is_empty() {
        return h;
    }
    h.push_str(
        "<table class=\"verdict\"><tr><th>figure</th><th>result</th><th>source</th>\
         <th>limit</th><th>check</th></tr>",
    );
    let cell = |c: &Value, key: &str| match c.get(key) {
        Some(v) => value_html(v),
        None => value_html(&Value::Null),
    };
    for c in checks {
        let (class, word) = match pass(c) {
            Some(true) => ("pass", "pass"),
            Some(false) => ("fail", "fail"),
            None => ("na", "n/a"),
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{class}\">{word}</td></tr>",
            cell(c, "figure"),
            cell(c, "value"),
            cell(c, "source"),
            cell(c, "limit"),
        );
    }
    h.push_str("</table>\n");
    h
}

/// The report of the run folder `run_dir` (motion.art and path.art required; graph.art,
/// embedding.art, output.art and report.json are used when present).
///
/// Costs one small preview GIF (at most 160 frames of 320x240 per panel) and two plots.
pub fn report_html(run_dir: &Path) -> Result<String, RenderError> {
    report_html_of(&RunDir::load(run_dir)?.parts())
}

/// The report of a run's payloads and report.json text (what [`report_html`] reads from a
/// folder): the same bytes as [`report_html`] of a folder holding them.
pub fn report_html_of(run: &RunParts) -> Result<String, RenderError> {
    if run.path.total_frames != run.motion.frames {
        return Err(RenderError::Inconsistent(format!(
            "path.art indexes {} frames but motion.art has {}",
            run.path.total_frames, run.motion.frames
        )));
    }
    let report: Option<Value> = match run.report_json {
        Some(text) => Some(
            serde_json::from_str(text)
                .map_err(|e| RenderError::Inconsistent(format!("report.json is not JSON: {e}")))?,
        ),
        None => None,
    };
    let sources = run.motion.sources.join(", ");
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    let _ = writeln!(h, "<title>reseq run: {}</title>", esc(&sources));
    let _ = writeln!(h, "<style>{CSS}</style>\n</head>\n<body>");
    let _ = writeln!(h, "<h1>reseq run: {}</h1>", esc(&sources));
    let _ = writeln!(
        h,
        "<p>{} source frames at {} s per frame; a re-sequenced path of {} frames with {} jumps.</p>",
        run.motion.frames,
        format_float(run.motion.frame_time),
        run.path.frames.len(),
        run.path.jumps
    );
    if let Some(note) = run.motion.up_note() {
        let _ = writeln!(h, "<p class=\"note\">Up axis: {}.</p>", esc(&note));
    }
    let obj = report.as_ref().and_then(Value::as_object);
    // The verdict (a list of checks) opens the page; older runs have none (absent or null).
    let verdict = obj.and_then(|m| m.get(VERDICT)).and_then(Value::as_array);
    h.push_str("<nav>");
    if verdict.is_some() {
        h.push_str("<a href=\"#verdict\">Verdict</a>");
    }
    h.push_str(
        "<a href=\"#summary\">Summary</a><a href=\"#settings\">Settings</a>\
         <a href=\"#preview\">Preview</a><a href=\"#figures\">Figures</a>\
         <a href=\"#numbers\">Numbers</a><a href=\"#quality\">Motion quality</a></nav>\n",
    );
    if let Some(checks) = verdict {
        h.push_str("<h2 id=\"verdict\">Verdict</h2>\n");
        h.push_str(&verdict_html(checks));
    }

    // Summary: the top-level scalars of report.json, or what the artifacts say.
    h.push_str("<h2 id=\"summary\">Summary</h2>\n");
    match obj {
        Some(map) => {
            let rows: Vec<(String, &Value)> = map
                .iter()
                .filter(|(k, v)| !is_verdict(k, v) && scalar(v).is_some())
                .map(|(k, v)| (k.clone(), v))
                .collect();
            h.push_str(&kv_table(&rows));
        }
        None => {
            h.push_str("<p class=\"note\">report.json not found; numbers from the artifacts.</p>");
            let facts = serde_json::json!({
                "frames": run.motion.frames,
                "frame_time": run.motion.frame_time,
                "path_length": run.path.frames.len(),
                "path_cost": run.path.cost,
                "jumps": run.path.jumps,
            });
            h.push_str(&value_html(&facts));
        }
    }
    h.push('\n');

    h.push_str("<h2 id=\"settings\">Settings</h2>\n");
    match obj.and_then(|m| m.get("settings")) {
        Some(s) => h.push_str(&value_html(s)),
        None => h.push_str("<p class=\"note\">No settings recorded (report.json missing).</p>"),
    }
    h.push('\n');

    h.push_str("<h2 id=\"preview\">Preview</h2>\n");
    // The preview and the two plots do not depend on each other: drawn side by side (the
    // embedding plot of a large library, every graph edge a line, costs as much as the GIF).
    // Errors are taken in the page's order, the preview's first.
    let (gif, plots) = rayon::join(
        || preview_gif(&[run.source(), run.result()], &REPORT_PREVIEW),
        || {
            run.graph.zip(run.embedding).map(|(g, e)| {
                let emb = embedding_plot(g, e, run.path)?;
                Ok::<_, RenderError>((emb, residual_variance_plot(e)?))
            })
        },
    );
    let gif = gif?;
    let _ = writeln!(
        h,
        "<figure><img alt=\"stick-figure preview: source and result side by side\" src=\"{}\">\
         <figcaption>Left: the source motion. Right: the result; frames after a jump are drawn \
         in orange. Fixed camera; at most {} frames at {} fps.</figcaption></figure>",
        data_uri("image/gif", &gif),
        REPORT_PREVIEW.max_frames,
        REPORT_PREVIEW.max_fps
    );

    h.push_str("<h2 id=\"figures\">Figures</h2>\n");
    match (plots.transpose()?, run.embedding) {
        (Some((emb, rv)), Some(e)) => {
            let _ = writeln!(
                h,
                "<figure><img alt=\"the embedding with the neighbourhood graph and the path\" \
                 src=\"{}\"><figcaption>The embedding: graph edges in blue, frames as dots, the \
                 re-sequenced path in orange from the green start to the red end.</figcaption>\
                 </figure>",
                data_uri("image/png", &emb.png)
            );
            let _ = writeln!(
                h,
                "<figure><img alt=\"residual variance against dimension\" src=\"{}\">\
                 <figcaption>Residual variance R(d); the elbow (d = {}) is circled.\
                 </figcaption></figure>",
                data_uri("image/png", &rv.png),
                e.elbow
            );
        }
        _ => h.push_str("<p class=\"note\">graph.art or embedding.art missing: no plots.</p>\n"),
    }

    h.push_str("<h2 id=\"numbers\">Numbers</h2>\n");
    if let Some(e) = run.embedding {
        h.push_str(
            "<h3>Eigenvalues and residual variance</h3>\n<table><tr><th>d</th>\
                    <th>eigenvalue</th><th>R(d)</th></tr>",
        );
        let rows = e.eigenvalues.len().max(e.residual_variance.len());
        for d in 0..rows {
            let cell = |v: Option<&f64>| v.map_or_else(String::new, |&x| format_float(x));
            let mark = if d + 1 == e.elbow { " (elbow)" } else { "" };
            let _ = write!(
                h,
                "<tr><td>{}{mark}</td><td>{}</td><td>{}</td></tr>",
                d + 1,
                cell(e.eigenvalues.get(d)),
                cell(e.residual_variance.get(d))
            );
        }
        h.push_str("</table>\n");
    }
    if let Some(map) = obj {
        let (quality, source) = (map.get(QUALITY), map.get(SOURCE_QUALITY));
        if quality.is_some() || source.is_some() {
            h.push_str("<h3 id=\"quality\">Motion quality</h3>\n");
            h.push_str(&quality_table(quality, source));
        }
        for (k, v) in map {
            // Wall times stay in report.json: without them this page is the same bytes for
            // the same input and settings, like every other output.
            if k == "settings"
                || k == "stage_seconds"
                || k == QUALITY
                || k == SOURCE_QUALITY
                || is_verdict(k, v)
                || scalar(v).is_some()
            {
                continue;
            }
            let _ = writeln!(h, "<h3>{}</h3>\n{}", esc(k), value_html(v));
        }
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

/// Writes report.html into `run_dir` (atomically) and returns its path.
pub fn write_report_html(run_dir: &Path) -> Result<PathBuf, RenderError> {
    let html = report_html(run_dir)?;
    let out = run_dir.join(REPORT_FILE);
    reseq_artifacts::write_atomic_bytes(&out, html.as_bytes())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::testutil::write_run;

    /// A report.json as `reseq run` writes it, with the newer quality figures, and `verdict`
    /// set to `verdict` (left out when None).
    fn report_json(verdict: Option<Value>) -> String {
        let figures = |scale: f64| {
            serde_json::json!({
                "discontinuity_max": 1.21 * scale,
                "segment_mean_seconds": 0.8 * scale,
                "segment_p10_seconds": 0.25 * scale,
                "coverage": 0.625 * scale,
                "coverage_threshold": 0.5,
                "heading_drift_degrees": 3.5 * scale,
                "backward_root_fraction": 0.0,
                "tempo": 1.02 * scale,
                "root_teleports": 0,
            })
        };
        let mut report = serde_json::json!({
            "frames": 40,
            "path_length": 8,
            "jumps": 2,
            "settings": {"clips": ["walker.bvh"], "k": 8},
            "quality": figures(1.0),
            "source_quality": figures(2.0),
            "stage_seconds": [{"stage": "parse", "seconds": 0.01}],
        });
        if let (Some(v), Some(map)) = (verdict, report.as_object_mut()) {
            map.insert(VERDICT.into(), v);
        }
        serde_json::to_string_pretty(&report).unwrap()
    }

    fn report_of(report: &str) -> String {
        let tmp = tempfile::tempdir().unwrap();
        write_run(tmp.path(), 40, &[0, 1, 2, 30, 31, 32, 5, 6], Some(8), Some(report));
        let html = report_html(tmp.path()).unwrap();
        assert_eq!(html, report_html(tmp.path()).unwrap(), "same run, same bytes");
        assert!(!html.contains("<script") && !html.contains("http://"), "self-contained");
        html
    }

    #[test]
    fn report_opens_with_the_verdict_table() {
        let verdict = serde_json::json!([
            {"figure": "discontinuity max", "value": 1.21, "source": 1.0,
             "limit": "<= 1.5 x source", "pass": true},
            {"figure": "root teleports", "value": 3, "source": 0, "limit": "0", "pass": false},
            {"figure": "coverage", "value": null, "source": null, "limit": ">= 0.5",
             "pass": null},
            {"figure": "tempo", "value": 1.02, "source": 1.0, "limit": "0.9 .. 1.1 x source",
             "pass": true},
        ]);
        let html = report_of(&report_json(Some(verdict)));
        // The first section after the title, linked first from the navigation.
        let first_h2 = html.find("<h2 ").unwrap();
        assert_eq!(first_h2, html.find("<h2 id=\"verdict\">Verdict</h2>").unwrap());
        assert!(first_h2 > html.find("<h1>").unwrap());
        assert!(html.contains("<nav><a href=\"#verdict\">Verdict</a><a href=\"#summary\">"));
        let section = &html[first_h2..html.find("<h2 id=\"summary\">").unwrap()];
        assert!(
            section.contains("<p class=\"verdict\">2 of 4 checks pass (1 fail, 1 n/a).</p>"),
            "{section}"
        );
        assert!(section.contains(
            "<table class=\"verdict\"><tr><th>figure</th><th>result</th><th>source</th>\
             <th>limit</th><th>check</th></tr>"
        ));
        for row in [
            "<tr><td>discontinuity max</td><td>1.21</td><td>1</td><td>&lt;= 1.5 x source</td>\
             <td class=\"pass\">pass</td></tr>",
            "<tr><td>root teleports</td><td>3</td><td>0</td><td>0</td>\
             <td class=\"fail\">fail</td></tr>",
            "<tr><td>coverage</td><td>\u{2014}</td><td>\u{2014}</td><td>&gt;= 0.5</td>\
             <td class=\"na\">n/a</td></tr>",
            "<tr><td>tempo</td><td>1.02</td><td>1</td><td>0.9 .. 1.1 x source</td>\
             <td class=\"pass\">pass</td></tr>",
        ] {
            assert!(section.contains(row), "missing {row} in {section}");
        }
        assert_eq!(section.matches("<tr>").count(), 5, "a header and four checks");
        // Green and red come from the inline style sheet.
        assert!(html.contains("table.verdict td.pass{background:#e3f4e6;color:#1a7f37"));
        assert!(html.contains("table.verdict td.fail{background:#fbe3e3;color:#c0262d"));
        // Shown once: not again among the numbers.
        assert_eq!(html.matches("discontinuity max").count(), 1);
        assert!(!html.contains("<h3>verdict</h3>"));
    }

    #[test]
    fn report_without_verdict_has_no_verdict_section() {
        let html = report_of(&report_json(None));
        assert!(!html.contains("Verdict") && !html.contains("checks pass"));
        assert!(!html.contains("class=\"verdict\"") && !html.contains("#verdict"));
        assert!(html.contains("<nav><a href=\"#summary\">Summary</a>"));
        assert_eq!(html.find("<h2 ").unwrap(), html.find("<h2 id=\"summary\">").unwrap());
        // A null verdict (no checks were made) is the same page.
        assert_eq!(report_of(&report_json(Some(Value::Null))), html);
    }

    #[test]
    fn report_lists_every_quality_figure_beside_the_sources() {
        let html = report_of(&report_json(None));
        assert!(!html.contains("<h3>quality</h3>") && !html.contains("<h3>source_quality</h3>"));
        let at = html.find("<h3 id=\"quality\">Motion quality</h3>").unwrap();
        let table = &html[at..at + html[at..].find("</table>").unwrap()];
        assert!(table.contains(
            "<tr><th>figure</th><th>unit</th><th>result</th><th>source (whole clip)</th></tr>"
        ));
        for (label, unit, result, source) in [
            ("discontinuity, max", "x the source&#39;s median step", "1.21", "2.42"),
            ("copied segment, mean", "s", "0.8", "1.6"),
            ("copied segment, 10th percentile", "s", "0.25", "0.5"),
            ("coverage of the source", "fraction of 0.25 s windows", "0.625", "1.25"),
            ("coverage threshold", "rad (mean joint rotation)", "0.5", "0.5"),
            ("heading drift", "degrees", "3.5", "7"),
            ("backward root", "fraction of frames", "0", "0"),
            ("tempo", "x the source&#39;s pose change per frame", "1.02", "2.04"),
            ("root teleports", "steps", "0", "0"),
        ] {
            let row = format!(
                "<tr><th>{label}</th><td>{unit}</td><td>{result}</td><td>{source}</td></tr>"
            );
            assert!(table.contains(&row), "missing {row} in {table}");
        }
    }

    #[test]
    fn the_played_baseline_is_a_third_column() {
        let mut report: Value = serde_json::from_str(&report_json(None)).unwrap();
        report["quality"]["discontinuity_mean"] = 1.1.into();
        report["source_quality"]["discontinuity_mean"] = 1.0.into();
        report["quality"]["played_source"] =
            serde_json::json!({"discontinuity_mean": 1.05, "backward_root_fraction": 0.0});
        let html = report_of(&report.to_string());
        let at = html.find("<table class=\"quality\">").unwrap();
        let table = &html[at..at + html[at..].find("</table>").unwrap()];
        assert!(table.contains("<th>source at the played frames</th></tr>"), "{table}");
        assert!(table.contains(
            "<tr><th>discontinuity, mean</th><td>x the source&#39;s median step</td>\
             <td>1.1</td><td>1</td><td>1.05</td></tr>"
        ));
        // A figure without a played value leaves that cell empty; played_source is no row.
        assert!(table.contains("<td>1.02</td><td>2.04</td><td></td></tr>"), "{table}");
        assert!(!table.contains("played_source"));
    }

    #[test]
    fn empty_verdict_says_so_without_a_table() {
        assert_eq!(verdict_html(&[]), "<p class=\"verdict\">0 of 0 checks pass.</p>\n");
        let one = [serde_json::json!({"figure": "tempo", "value": 1.0, "pass": true})];
        let h = verdict_html(&one);
        assert!(h.starts_with("<p class=\"verdict\">1 of 1 checks pass.</p>"), "{h}");
        // A check without a source or limit shows dashes there.
        assert!(h.contains("<td>tempo</td><td>1</td><td>\u{2014}</td><td>\u{2014}</td>"), "{h}");
    }

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }

    #[test]
    fn long_lists_are_cut_with_the_full_list_folded() {
        let v = Value::Array((0..100).map(Value::from).collect());
        let html = value_html(&v);
        assert!(html.starts_with("<details><summary>0, 1,"), "{html}");
        assert!(html.contains("(100 values)"));
        assert!(html.contains(", 99</p>"));
        assert_eq!(value_html(&serde_json::json!([1, 2])), "1, 2");
    }

    #[test]
    fn records_become_one_table() {
        let v = serde_json::json!([{"stage": "parse", "seconds": 0.5}, {"stage": "mds"}]);
        let html = value_html(&v);
        // serde_json's map is sorted by key: columns come out alphabetically.
        assert!(html.contains("<tr><th>seconds</th><th>stage</th></tr>"), "{html}");
        assert!(html.contains("<tr><td>0.5</td><td>parse</td></tr>"), "{html}");
        assert!(html.contains("<tr><td></td><td>mds</td></tr>"), "{html}");
    }

    #[test]
    fn floats_are_short() {
        assert_eq!(format_float(0.5), "0.5");
        assert_eq!(format_float(0.0166667), "0.016667");
        assert_eq!(format_float(1.5e-7), "1.5000e-7");
        assert_eq!(format_float(0.0), "0");
    }
}
