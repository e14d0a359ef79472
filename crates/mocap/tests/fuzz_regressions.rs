//! Inputs found by fuzzing the reader (`cargo xtask fuzz`, target `bvh_reader`), kept as
//! regression tests. Crashing inputs go to `fixtures/bad/fuzz_*.bvh`, which
//! crates/cli/tests/cli.rs runs through `reseq run` (exit status 2).

#![allow(clippy::unwrap_used)]

use reseq_mocap::{parse_bvh, write_bvh, LeadIn, ReadOptions};

fn clip(knee: &str) -> String {
    format!(
        "HIERARCHY\nROOT hips\n{{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Yrotation Xrotation\n\tJOINT {knee}\n\t{{\n\t\tOFFSET 0 -4 0\n\t\tCHANNELS 3 \
         Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{{\n\t\t\tOFFSET 0 -1 2\n\t\t}}\n\t}}\n\
         }}\nMOTION\nFrames: 2\nFrame Time: 0.01\n0 1 2 3 4 5 6 7 8\n0 1 2 3 4 5 6 7 9\n"
    )
}

/// A joint name starting with `:` (found in the fuzz corpus): bvh_anim drops the empty field
/// before the colon and reads `knee`; the cross-check compared against the empty part before
/// the colon and refused a file both parsers read alike.
#[test]
fn a_joint_name_with_a_leading_colon_is_read() {
    let keep = ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() };
    for name in [":knee", "::knee", "a:knee", "knee:"] {
        let m = parse_bvh(clip(name).as_bytes(), "colon.bvh", &keep)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(m.skeleton.joints[1].name, name);
        // And it survives the writer (what the fuzz target checks on every accepted clip).
        let text = write_bvh(&m, &[0, 1]).unwrap();
        let back = parse_bvh(text.as_bytes(), "colon.bvh", &keep).unwrap();
        assert_eq!(back.skeleton, m.skeleton);
        assert_eq!(back.channels, m.channels);
    }
}
