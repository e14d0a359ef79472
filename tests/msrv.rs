//! The workspace's `rust-version` is true for the locked dependency tree: no package in
//! Cargo.lock declares a newer `rust-version` than the workspace does, every member inherits
//! the workspace's value, and the README promises the same toolchain.
//!
//! Reads `cargo metadata --format-version 1 --locked`: every locked package, for every target
//! platform, with the `rust-version` its own manifest declares. Not `--offline`: other
//! platforms' packages are not in a fresh package cache (a build never downloads them), so
//! cargo may fetch them here, from the locked tree. (A package that
//! declares none cannot be checked this way; the README's Dependencies section says so.)
#![allow(clippy::unwrap_used)]

use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// A `rust-version` as (major, minor, patch); "1.85" and "1.85.0" are the same version.
fn parse_version(text: &str) -> Result<(u64, u64, u64), String> {
    let mut parts = text.split('.').map(|p| p.parse::<u64>());
    let mut next = |required: bool| match parts.next() {
        Some(Ok(n)) => Ok(n),
        None if !required => Ok(0),
        _ => Err(format!("`{text}` is not a rust-version (MAJOR.MINOR[.PATCH])")),
    };
    let v = (next(true)?, next(true)?, next(false)?);
    if parts.next().is_some() {
        return Err(format!("`{text}` has more than three parts"));
    }
    Ok(v)
}

/// The workspace's `rust-version` (the members' common value) and every locked non-member
/// package that declares a newer one, as "name version (rust-version X)".
fn check(metadata: &Value) -> Result<(String, Vec<String>), String> {
    let members: Vec<&str> = metadata["workspace_members"]
        .as_array()
        .ok_or("cargo metadata has no workspace_members")?
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let packages = metadata["packages"].as_array().ok_or("cargo metadata has no packages")?;
    let mut workspace: Option<&str> = None;
    for p in packages.iter().filter(|p| members.contains(&p["id"].as_str().unwrap_or(""))) {
        let name = p["name"].as_str().unwrap_or("?");
        let Some(rv) = p["rust_version"].as_str() else {
            return Err(format!(
                "member {name} declares no rust-version (use rust-version.workspace = true)"
            ));
        };
        match workspace {
            None => workspace = Some(rv),
            Some(w) if parse_version(w)? != parse_version(rv)? => {
                return Err(format!("member {name} has rust-version {rv}, another member {w}"));
            }
            Some(_) => {}
        }
    }
    let workspace = workspace.ok_or("no workspace members in cargo metadata")?;
    let limit = parse_version(workspace)?;
    let mut too_new = Vec::new();
    for p in packages.iter().filter(|p| !members.contains(&p["id"].as_str().unwrap_or(""))) {
        if let Some(rv) = p["rust_version"].as_str() {
            if parse_version(rv)? > limit {
                too_new.push(format!(
                    "{} {} (rust-version {rv})",
                    p["name"].as_str().unwrap_or("?"),
                    p["version"].as_str().unwrap_or("?")
                ));
            }
        }
    }
    Ok((workspace.to_string(), too_new))
}

#[test]
fn locked_tree_fits_the_workspace_rust_version() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let out = Command::new(&cargo)
        .args(["metadata", "--format-version", "1", "--locked", "--manifest-path"])
        .arg(root.join("Cargo.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "cargo metadata --locked failed (it reads every locked package, other platforms' too, \
         and downloads those the package cache lacks): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let metadata: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (workspace, too_new) = check(&metadata).unwrap();
    assert!(
        too_new.is_empty(),
        "locked packages need a newer Rust than the workspace's rust-version {workspace}: {}",
        too_new.join(", ")
    );
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let promise = format!("Rust toolchain ({workspace} or newer)");
    assert!(readme.contains(&promise), "README.md does not say `{promise}`");
}

#[test]
fn versions_compare_as_numbers() {
    assert_eq!(parse_version("1.85").unwrap(), parse_version("1.85.0").unwrap());
    assert!(parse_version("1.100").unwrap() > parse_version("1.88.0").unwrap());
    assert!(parse_version("1.88").unwrap() > parse_version("1.85.1").unwrap());
    assert!(parse_version("1").is_err());
    assert!(parse_version("1.85.0.1").is_err());
    assert!(parse_version("1.x").is_err());
}

#[test]
fn check_flags_newer_packages_and_disagreeing_members() {
    let metadata = serde_json::json!({
        "workspace_members": ["a", "b"],
        "packages": [
            {"id": "a", "name": "a", "version": "0.1.0", "rust_version": "1.85"},
            {"id": "b", "name": "b", "version": "0.1.0", "rust_version": "1.85.0"},
            {"id": "old", "name": "old", "version": "1.0.0", "rust_version": "1.60"},
            {"id": "same", "name": "same", "version": "2.0.0", "rust_version": "1.85.0"},
            {"id": "none", "name": "none", "version": "0.3.0", "rust_version": null},
            {"id": "new", "name": "pest", "version": "2.9.7", "rust_version": "1.88"}
        ]
    });
    let (workspace, too_new) = check(&metadata).unwrap();
    assert_eq!(workspace, "1.85");
    assert_eq!(too_new, vec!["pest 2.9.7 (rust-version 1.88)".to_string()]);

    let mut disagree = metadata.clone();
    disagree["packages"][1]["rust_version"] = "1.88".into();
    assert!(check(&disagree).unwrap_err().contains("member b has rust-version 1.88"));

    let mut missing = metadata;
    missing["packages"][0]["rust_version"] = Value::Null;
    assert!(check(&missing).unwrap_err().contains("member a declares no rust-version"));
}
