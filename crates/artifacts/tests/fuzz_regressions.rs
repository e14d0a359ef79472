//! Inputs the `artifact_decoder` fuzz target found (`fixtures/bad/fuzz_*.art`): each must be
//! an error for every payload type and for `read_header`, never a panic, abort or huge
//! allocation. `cargo xtask fuzz` finds them; crates/cli/tests/cli.rs also runs each file
//! through `reseq tangent` and checks for exit status 2.

#![allow(clippy::unwrap_used)]

use reseq_artifacts::{
    decode, read_header, Distances, Embedding, Geodesics, Graph, Motion, Path, Tangent,
};

#[test]
fn every_fuzz_found_artifact_is_an_error() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/bad"));
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with("fuzz_") && name.ends_with(".art")
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no fixtures/bad/fuzz_*.art files");
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        let name = f.display();
        assert!(read_header(&bytes).is_err(), "{name}: read_header accepted it");
        assert!(decode::<Motion>(&bytes).is_err(), "{name}: accepted as a motion");
        assert!(decode::<Tangent>(&bytes).is_err(), "{name}");
        assert!(decode::<Distances>(&bytes).is_err(), "{name}");
        assert!(decode::<Graph>(&bytes).is_err(), "{name}");
        assert!(decode::<Geodesics>(&bytes).is_err(), "{name}");
        assert!(decode::<Embedding>(&bytes).is_err(), "{name}");
        assert!(decode::<Path>(&bytes).is_err(), "{name}");
    }
}
