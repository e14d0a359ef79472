//! The ASF/AMC reader on arbitrary bytes. The input is split at its first NUL byte: the part
//! before is the ASF skeleton, the part after the AMC motion (seeds are a real `.asf`, a NUL and
//! the first frames of its `.amc`). `parse_asf_amc` must return Ok or an error, never panic,
//! abort or hang; a motion it accepts must be written as BVH that the BVH reader reads back
//! with the same frame count and channel values (METHOD section 10).

#![no_main]

use libfuzzer_sys::fuzz_target;
use reseq_mocap::{parse_asf_amc, parse_bvh, write_bvh, LeadIn, ReadOptions};

fuzz_target!(|data: &[u8]| {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let asf = &data[..split];
    let amc = data.get(split + 1..).unwrap_or(&[]);
    let Ok(motion) = parse_asf_amc(asf, "fuzz.asf", amc, "fuzz.amc", &ReadOptions::default())
    else {
        return;
    };
    let frames: Vec<usize> = (0..motion.frames).collect();
    let text = write_bvh(&motion, &frames).expect("an accepted ASF/AMC motion must write as BVH");
    let keep = ReadOptions { lead_in: LeadIn::Keep, ..Default::default() };
    let back = parse_bvh(text.as_bytes(), "written.bvh", &keep)
        .expect("the BVH written from an ASF/AMC motion must read back");
    assert_eq!(back.frames, motion.frames);
    assert!(
        back.channels.iter().zip(&motion.channels).all(|(a, b)| a.to_bits() == b.to_bits()),
        "channel values changed through write -> parse"
    );
});
