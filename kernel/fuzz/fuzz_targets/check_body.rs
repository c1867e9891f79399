//! The body reader and every obligation check on arbitrary JSON must return, never panic.
//! Seed the corpus with the payload of `certificates/demo-three-gaits.json` (base64-decoded),
//! so that mutations explore near a genuine certificate.

#![no_main]

use libfuzzer_sys::fuzz_target;
use safeswitch_kernel::{Limits, body::read_body, check_switching};

fuzz_target!(|data: &[u8]| {
    if let Ok(value) = serde_json::from_slice::<serde_json::Value>(data) {
        let limits = Limits::default();
        if let Ok((cert, _)) = read_body(&value, &limits) {
            let _ = check_switching(&cert, &limits);
        }
    }
});
