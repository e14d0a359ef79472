//! What the shipped binary links, read from `cargo tree --locked`: bvh_anim (and the
//! lexical crates with soundness advisories it pulls) only with the non-default feature
//! `reseq-mocap/bvh-anim-cross-check`, and none of faer's unused defaults (npyz -> pest).
//!
//! Not `--offline`: the cross-check feature's packages are not in a fresh package cache (the
//! default build never downloads them), so cargo may fetch them here, from the locked tree.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

/// The names of the packages in reseq-cli's normal-dependency tree.
fn cli_tree(features: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let mut cmd = Command::new(cargo);
    cmd.args(["tree", "--locked", "-p", "reseq-cli", "-e", "normal,build"])
        .args(["--prefix", "none", "--format", "{p}", "--manifest-path"])
        .arg(root.join("Cargo.toml"));
    for f in features {
        cmd.args(["--features", f]);
    }
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

#[test]
fn the_default_binary_does_not_link_bvh_anim_or_faers_unused_defaults() {
    let tree = cli_tree(&[]);
    assert!(tree.iter().any(|p| p == "reseq-mocap"), "reseq-mocap missing from {tree:?}");
    for absent in ["bvh_anim", "lexical", "lexical-core", "npyz", "pest", "rand"] {
        assert!(!tree.iter().any(|p| p == absent), "{absent} is in reseq-cli's tree");
    }
}

#[test]
fn the_cross_check_feature_brings_bvh_anim_back() {
    let tree = cli_tree(&["reseq-mocap/bvh-anim-cross-check"]);
    for present in ["bvh_anim", "lexical", "lexical-core"] {
        assert!(tree.iter().any(|p| p == present), "{present} missing with the feature");
    }
}
