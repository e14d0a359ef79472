//! One settings model: report.json's `settings` and every artifact header of a run record the
//! same settings under the same keys (the stage crates' settings types, serialized once), and
//! a refused setting is said with its flag.

mod common;
use common::*;

/// A header's text for a report.json value, as `Header::settings_of` writes it.
fn header_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => "default".to_owned(),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(items) => {
            items.iter().map(header_text).collect::<Vec<_>>().join(",")
        }
        other => other.to_string(),
    }
}

/// Header entries that are not settings: the inputs, and facts about the algorithm.
const NOT_SETTINGS: [&str; 3] = ["algorithm", "symmetrise", "geodesics"];

#[test]
fn report_settings_and_every_header_agree_key_for_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = reseq(&[
        "run",
        &fixture("walk.bvh"),
        "--method",
        "st-isomap",
        "--c-ctn",
        "5",
        "--tvwin",
        "3",
        "--start",
        "20",
        "--end",
        "300",
        "--frames",
        "500",
        "--via",
        "100,200",
        "--blend",
        "crossfade",
        "-o",
        s(&out),
    ]);
    assert_ok(&o);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["schema_version"], 2);
    let settings = report["settings"].as_object().unwrap();
    let mut compared = 0;
    for art in [
        "motion.art",
        "tangent.art",
        "distances.art",
        "graph.art",
        "geodesics.art",
        "embedding.art",
        "path.art",
        "output.art",
    ] {
        let inspect = reseq(&["inspect", s(&out.join(art)), "--json"]);
        assert_ok(&inspect);
        let j: serde_json::Value = serde_json::from_slice(&inspect.stdout).unwrap();
        let header = j["settings"].as_object().unwrap();
        assert!(!header.is_empty(), "{art} records no settings");
        for (key, value) in header {
            if key.starts_with("source.") || NOT_SETTINGS.contains(&key.as_str()) {
                continue;
            }
            let Some(in_report) = settings.get(key) else {
                panic!("{art} records `{key}`, which report.json's settings lack");
            };
            assert_eq!(value.as_str(), Some(header_text(in_report).as_str()), "{art}: `{key}`");
            compared += 1;
        }
    }
    // Spot checks: the values given, one key style, and the values used.
    assert_eq!(settings["c_ctn"], 5.0);
    assert_eq!(settings["tvwin"], 3);
    assert_eq!(settings["st_variant"], "jenkins");
    assert_eq!(settings["c_atn"], 1.0, "the value used, as the graph header records it");
    assert_eq!(settings["via"], serde_json::json!([100, 200]));
    assert_eq!(settings["blend"], "crossfade");
    assert_eq!(settings["neighbours"], "all");
    assert!(settings.keys().all(|k| !k.contains('-')), "one key style: {:?}", settings.keys());
    assert!(compared >= 35, "only {compared} header settings compared");
}

#[test]
fn a_setting_a_stage_refuses_is_said_with_its_flag() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let walk = fixture("walk.bvh");
    let cases: [(&[&str], &str); 9] = [
        (&["--c-ctn", "-1"], "--c-ctn must be a positive finite number, not -1"),
        (&["--c-atn", "0"], "--c-atn must be a positive finite number, not 0"),
        (&["--tvwin", "0"], "--tvwin must be at least 1, not 0"),
        (&["--velocity-weight", "-2"], "--velocity-weight must be a finite number >= 0, not -2"),
        (&["--every", "0"], "--every must be at least 1, not 0"),
        (
            &["--frame-time", "0"],
            "--frame-time must be a number of seconds from 0.000001 to 3600, not 0",
        ),
        (&["--landmarks", "0"], "--landmarks must be at least 1, not 0"),
        (&["--frames", "0"], "--frames must be at least 1, not 0"),
        (&["--blend-window", "-0.5"], "--blend-window must be a finite number >= 0, not -0.5"),
    ];
    for (flags, message) in cases {
        let mut args = vec!["run", walk.as_str(), "--start", "1", "--end", "2", "-o", s(&out)];
        args.extend_from_slice(flags);
        assert_bad_input(&reseq(&args), &out, &[message]);
    }
    for (flag, rule) in [("--threshold", "nan"), ("--penalty", "-1"), ("--dwell", "-3")] {
        let args = ["run", walk.as_str(), "--start", "1", "--end", "2", flag, rule, "-o", s(&out)];
        let message =
            format!("{flag} must be a finite number >= 0, not {}", rule.replace("nan", "NaN"));
        assert_bad_input(&reseq(&args), &out, &[&message]);
    }
}
