//! `reseq render`, `reseq plot` and report.html, from the command line down to decoded bytes.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ok(args: &[&str]) -> Output {
    let o = reseq(args);
    assert!(
        o.status.success(),
        "reseq {args:?} failed: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// A run of walk.bvh from frame 0 to 200, and the frame count report.json gives.
fn walk_run(tmp: &Path) -> (PathBuf, usize) {
    let dir = tmp.join("run");
    ok(&["run", &fixture("walk.bvh"), "--start", "0", "--end", "200", "-o", s(&dir)]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    (dir, report["frames"].as_u64().unwrap() as usize)
}

#[test]
fn clip_preview_is_a_deterministic_gif_and_the_sheet_a_png() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a.gif"), tmp.path().join("b.gif"));
    let sheet = tmp.path().join("sheet.png");
    ok(&["render", &fixture("walk.bvh"), "-o", s(&a), "--sheet", s(&sheet)]);
    ok(&["render", &fixture("walk.bvh"), "-o", s(&b)]);
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(bytes, std::fs::read(&b).unwrap(), "same clip, same GIF bytes");
    let info = reseq_render::gif_info(&bytes).unwrap();
    assert_eq!((info.width, info.height), (480, 360));
    // walk.bvh: 360 frames at 1/60 s (none dropped as lead-in, as `reseq run` reports below);
    // 6 s at 25 fps = 150 GIF frames of 4/100 s.
    assert_eq!(info.delays.len(), 150);
    assert!(info.delays.iter().all(|&d| d == 4), "{:?}", info.delays);
    // Contact sheet: 12 frames, 4 columns of 240 px, 3 rows of 240 px under a 34 px title.
    let (w, h) = reseq_render::png_size(&std::fs::read(&sheet).unwrap()).unwrap();
    assert_eq!((w, h), (960, 34 + 3 * 240));

    // --max-frames caps the frame count and keeps the whole clip (6 s in 40 frames of 0.15 s).
    let c = tmp.path().join("c.gif");
    ok(&["render", &fixture("walk.bvh"), "-o", s(&c), "--max-frames", "40"]);
    let info = reseq_render::gif_info(&std::fs::read(&c).unwrap()).unwrap();
    assert_eq!(info.delays, vec![15; 40]);
}

#[test]
fn bad_render_requests_are_user_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x.gif");
    for args in [
        vec!["render", "no-such-clip.bvh", "-o", s(&out)],
        vec!["render", &fixture("walk.bvh"), "--compare", "-o", s(&out)],
        vec!["render", &fixture("walk.bvh")],
        vec!["render", &fixture("walk.bvh"), "-o", s(&out), "--fps", "0"],
        vec!["plot", s(tmp.path())],
    ] {
        let o = reseq(&args);
        let text = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {text}");
        assert!(text.starts_with("error: ") && !text.contains("panicked"), "{args:?}: {text}");
    }
    assert!(!out.exists());
}

#[test]
fn run_folder_renders_compares_plots_and_reports() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, frames) = walk_run(tmp.path());
    assert_eq!(frames, 360);

    // Default output: <run>/preview.gif, the result only.
    ok(&["render", s(&dir)]);
    let info = reseq_render::gif_info(&std::fs::read(dir.join("preview.gif")).unwrap()).unwrap();
    assert_eq!((info.width, info.height), (480, 360));
    assert!(!info.delays.is_empty());

    // --compare: source and result side by side; the source (6 s) sets the length.
    let cmp = tmp.path().join("cmp.gif");
    let sheet = tmp.path().join("cmp.png");
    ok(&["render", s(&dir), "--compare", "-o", s(&cmp), "--sheet", s(&sheet)]);
    let info = reseq_render::gif_info(&std::fs::read(&cmp).unwrap()).unwrap();
    assert_eq!((info.width, info.height), (960, 360));
    assert_eq!(info.delays.len(), 150);
    let (w, h) = reseq_render::png_size(&std::fs::read(&sheet).unwrap()).unwrap();
    assert_eq!((w, h), (960, 2 * (34 + 3 * 240)), "two stacked sheets");

    let plots = tmp.path().join("plots");
    ok(&["plot", s(&dir), "-o", s(&plots)]);
    let (w, h) =
        reseq_render::png_size(&std::fs::read(plots.join("embedding.png")).unwrap()).unwrap();
    assert!(w >= 1000 && h >= 700, "{w}x{h}");
    reseq_render::png_size(&std::fs::read(plots.join("residual_variance.png")).unwrap()).unwrap();
    for name in ["embedding.svg", "residual_variance.svg"] {
        let svg = std::fs::read_to_string(plots.join(name)).unwrap();
        assert!(svg.contains("<svg"), "{name}");
        assert!(svg.contains("embedding"), "{name} has its labels");
    }
    let rv = std::fs::read_to_string(plots.join("residual_variance.svg")).unwrap();
    assert!(rv.contains("residual variance R(d)") && rv.contains("elbow"));

    // report.html: self-contained, every section, deterministic.
    let html = reseq_render::report_html(&dir).unwrap();
    assert_eq!(html, reseq_render::report_html(&dir).unwrap());
    for section in ["Summary", "Settings", "Preview", "Figures", "Numbers", "Motion quality"] {
        assert!(html.contains(section), "report.html lacks {section}");
    }
    // Wall times stay in report.json so that the page is deterministic.
    assert!(!html.contains("stage_seconds"), "report.html shows wall times");
    let clips = format!("<tr><th>clips</th><td>{}</td></tr>", fixture("walk.bvh"));
    assert!(html.contains(&clips), "the settings table lists the clip");
    assert!(html.contains("<tr><th>frames</th><td>360</td></tr>"), "summary numbers");
    assert!(!html.contains("http://") && !html.contains("https://"), "no network references");
    assert!(!html.contains("<script"), "no scripts");
    let imgs: Vec<&str> = html.split("<img ").skip(1).collect();
    assert_eq!(imgs.len(), 3, "preview, embedding and residual variance");
    for img in &imgs {
        let src = img.split("src=\"").nth(1).unwrap();
        assert!(src.starts_with("data:image/"), "img source is not a data: URI");
    }
    // `reseq run` drew its report.html from the payloads it had in memory: the same bytes as
    // the report of the folder it wrote.
    let from_run = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(from_run == html, "reseq run's report.html differs from the folder's report");
    let written = reseq_render::write_report_html(&dir).unwrap();
    assert_eq!(std::fs::read_to_string(&written).unwrap(), html);

    browser_check(&written, tmp.path());
}

/// The cells of each row of the first `<table class="CLASS">` of a DOM as Chromium parsed
/// it (it inserts `<tbody>`; cells keep their text, entities as Chromium serialises them).
fn table_rows(dom: &str, class: &str) -> Vec<Vec<String>> {
    let start = dom.find(&format!("<table class=\"{class}\">")).expect("the table is in the DOM");
    let table = &dom[start..start + dom[start..].find("</table>").unwrap()];
    table
        .split("<tr>")
        .skip(1)
        .map(|row| {
            row.split("<t")
                .skip(1)
                .filter(|c| c.starts_with('h') || c.starts_with('d'))
                .map(|c| {
                    let body = &c[c.find('>').unwrap() + 1..];
                    body[..body.find("</t").unwrap_or(body.len())].to_owned()
                })
                .collect()
        })
        .collect()
}

/// The quality table as the browser builds it: output and source side by side in one row
/// per figure, every row as wide as the header, with units; the verdict table's every check
/// marked pass, fail or n/a.
fn side_by_side_in_the_dom(dom: &str) {
    let rows = table_rows(dom, "quality");
    assert_eq!(
        rows[0],
        ["figure", "unit", "result", "source (whole clip)", "source at the played frames"]
    );
    for row in &rows {
        assert_eq!(row.len(), rows[0].len(), "a ragged row: {row:?}");
    }
    let skate = rows.iter().find(|r| r[0] == "foot skate").expect("a foot skate row");
    assert_eq!(skate[1], "body heights / s");
    for cell in &skate[2..5] {
        assert!(cell.parse::<f64>().is_ok_and(f64::is_finite), "foot skate: {skate:?}");
    }
    let verdict = dom.find("<table class=\"verdict\">").unwrap();
    let rows = table_rows(&dom[verdict..], "verdict");
    assert_eq!(rows[0], ["figure", "result", "source", "limit", "check"]);
    assert!(rows.len() > 5, "{rows:?}");
    for row in &rows[1..] {
        assert!(["pass", "fail", "n/a"].contains(&row[4].as_str()), "{row:?}");
    }
    let checks = dom[verdict..].split("<tr>").skip(2).take(rows.len() - 1);
    for row in checks {
        let marked = ["pass", "fail", "na"].iter().any(|c| row.contains(&format!("class=\"{c}\"")));
        assert!(marked, "{row}");
    }
}

/// Opens report.html in headless Chromium: the DOM has the report's images and headings, and
/// the console shows no error.
fn browser_check(report: &Path, tmp: &Path) {
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .map(PathBuf::from)
        .find(|p| p.is_file());
    let Some(chromium) = chromium else {
        if std::env::var_os("RESEQ_REQUIRE_CHROMIUM").is_some() {
            panic!("chromium is not installed and RESEQ_REQUIRE_CHROMIUM is set");
        }
        eprintln!("SKIP: chromium not installed");
        return;
    };
    let profile = tmp.join("chromium-profile");
    let url = format!("file://{}", report.display());
    let base = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--enable-logging=stderr",
        "--v=0",
    ];
    let profile_arg = format!("--user-data-dir={}", profile.display());
    let o = Command::new(&chromium)
        .args(base)
        .arg(&profile_arg)
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&o.stdout);
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "chromium failed: {log}");
    assert!(dom.contains("<h1>reseq run: ") && dom.contains("walk.bvh</h1>"), "DOM: {dom:.500}");
    assert!(dom.contains("<h2 id=\"figures\">Figures</h2>"), "DOM: {dom:.500}");
    assert_eq!(dom.matches("<img ").count(), 3);
    side_by_side_in_the_dom(&dom);
    // The page has no script, so any console line at all (Chromium logs page errors as
    // `INFO:CONSOLE` / `ERROR:CONSOLE` with --enable-logging) is a defect.
    for bad in ["Uncaught", ":CONSOLE", "Failed to load resource"] {
        assert!(!log.contains(bad), "console error ({bad}): {log}");
    }
    // A screenshot: a real picture, not a blank page.
    let shot = tmp.join("report-shot.png");
    let o = Command::new(&chromium)
        .args(base)
        .arg(&profile_arg)
        .arg("--window-size=1200,2400")
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .unwrap();
    assert!(o.status.success(), "chromium screenshot failed");
    let png = std::fs::read(&shot).unwrap();
    let (w, h) = reseq_render::png_size(&png).unwrap();
    assert_eq!((w, h), (1200, 2400));
    // A blank 1200x2400 page compresses to a few kB; tables, plots and the preview do not.
    assert!(png.len() > 60_000, "the screenshot looks blank ({} bytes)", png.len());
}
