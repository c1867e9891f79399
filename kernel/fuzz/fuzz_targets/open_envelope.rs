//! `open_envelope` on arbitrary bytes must return, never panic, overflow the stack or hang.
//! The trusted key is fixed (RFC 8032 test key 1), so inputs can only be refused — unless the
//! fuzzer forges a signature. Seed the corpus with envelopes sealed by that key's seed
//! (9d61b19d…7f60) to let it explore past the signature check into the payload checks.

#![no_main]

use libfuzzer_sys::fuzz_target;
use safeswitch_kernel::envelope::open_envelope;

const TRUSTED: [u8; 32] = [
    0xd7, 0x5a, 0x98, 0x01, 0x82, 0xb1, 0x0a, 0xb7, 0xd5, 0x4b, 0xfe, 0xd3, 0xc9, 0x64, 0x07, 0x3a,
    0x0e, 0xe1, 0x72, 0xf3, 0xda, 0xa6, 0x23, 0x25, 0xaf, 0x02, 0x1a, 0x68, 0xf7, 0x07, 0x51, 0x1a,
];

fuzz_target!(|data: &[u8]| {
    let _ = open_envelope(data, &TRUSTED);
});
