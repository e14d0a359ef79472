//! The BVH reader on arbitrary bytes: `parse_bvh` with the default settings must return Ok or
//! an error, never panic, abort or hang. A clip it accepts and `write_bvh` writes must parse
//! back to the same skeleton, frame time and channel values, bit for bit (METHOD section 10).
//!
//! bvh_anim runs inside reseq-mocap's panic guard, and a panic there is caught and reported
//! as `MocapError::BackendPanic`, which is the reader working as designed. libfuzzer-sys
//! installs a panic hook that aborts on every panic, caught or not, so this target replaces
//! it with one that only records the panic; a panic that is not caught inside `parse_bvh`
//! reaches the `catch_unwind` below, which prints it and aborts (libFuzzer's crash).

#![no_main]

use libfuzzer_sys::fuzz_target;
use reseq_mocap::{parse_bvh, write_bvh, LeadIn, MocapError, ReadOptions};
use std::backtrace::Backtrace;
use std::cell::RefCell;
use std::sync::{Once, OnceLock};

thread_local! {
    /// The last panic's message and location, and its backtrace (resolved only if printed).
    static LAST_PANIC: RefCell<Option<(String, Backtrace)>> = const { RefCell::new(None) };
}

fn install_hook() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            let text = (info.to_string(), Backtrace::force_capture());
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(text));
        }));
    });
}

/// With `RESEQ_FUZZ_STRICT_BACKEND=1`, a clip the validator accepts but bvh_anim rejects,
/// panics on or reads differently counts as a crash. Off by default: refusing such a clip is
/// the designed behaviour (exit status 2), but each one is a file reseq could have read.
fn strict_backend() -> bool {
    static STRICT: OnceLock<bool> = OnceLock::new();
    *STRICT.get_or_init(|| std::env::var_os("RESEQ_FUZZ_STRICT_BACKEND").is_some_and(|v| v == "1"))
}

fn check(data: &[u8]) {
    let motion = match parse_bvh(data, "fuzz.bvh", &ReadOptions::default()) {
        Ok(m) => m,
        Err(
            e @ (MocapError::BackendPanic { .. }
            | MocapError::BackendError { .. }
            | MocapError::BackendMismatch { .. }),
        ) => {
            // Caught by the guard: forget the recorded panic.
            LAST_PANIC.with(|p| p.borrow_mut().take());
            if strict_backend() {
                panic!("the validator accepted what bvh_anim reads differently: {e}");
            }
            return;
        }
        Err(e) => {
            // Every error must render (Display must not panic either).
            let _ = e.to_string();
            return;
        }
    };
    let frames: Vec<usize> = (0..motion.frames).collect();
    // The writer may refuse what the reader accepts (e.g. a joint with two rotation
    // channels, METHOD section 10); what it writes must read back unchanged.
    let Ok(text) = write_bvh(&motion, &frames) else { return };
    let keep = ReadOptions { lead_in: LeadIn::Keep, ..ReadOptions::default() };
    let back = match parse_bvh(text.as_bytes(), "written.bvh", &keep) {
        Ok(m) => m,
        Err(e) => panic!("the written clip does not parse back: {e}\n--- written ---\n{text}"),
    };
    assert_eq!(back.skeleton, motion.skeleton, "skeleton changed through write_bvh");
    assert_eq!(back.frames, motion.frames, "frame count changed through write_bvh");
    assert_eq!(
        back.frame_time.to_bits(),
        motion.frame_time.to_bits(),
        "frame time changed through write_bvh"
    );
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    assert_eq!(bits(&back.channels), bits(&motion.channels), "channel values changed");
    assert_eq!(back.height.to_bits(), motion.height.to_bits(), "rest height changed");
    // Same rows in, same rotations out (the sign continuity starts at the first kept frame).
    let rot = |m: &reseq_artifacts::Motion| bits(&m.rotations.concat());
    assert_eq!(rot(&back), rot(&motion), "rotations changed through write_bvh");
    // Writing again gives the same text.
    match write_bvh(&back, &frames) {
        Ok(again) => assert_eq!(again, text, "a second write differs from the first"),
        Err(e) => panic!("the written clip cannot be written again: {e}"),
    }
}

fuzz_target!(|data: &[u8]| {
    install_hook();
    if std::panic::catch_unwind(|| check(data)).is_err() {
        match LAST_PANIC.with(|p| p.borrow_mut().take()) {
            Some((message, backtrace)) => eprintln!("panic in bvh_reader: {message}\n{backtrace}"),
            None => eprintln!("panic in bvh_reader (no message recorded)"),
        }
        std::process::abort();
    }
});
