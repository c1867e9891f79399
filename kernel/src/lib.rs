//! # safeswitch-kernel — the trusted checker
//!
//! Everything safeswitch certifies is decided here, and only here, in exact rational
//! arithmetic. The producer (the `safeswitch` crate) searches with floating point — SDP
//! solvers, eigenvalue routines, least squares — and hands this crate *hints*: rational Gram
//! matrices, multipliers, levels. The kernel never searches; it recomputes the polynomials the
//! claim is about and checks identities coefficient by coefficient and semidefiniteness by
//! exact elimination. A bug in the producer can make a certificate fail to check; only a bug
//! here could make a false one pass, so this crate is small, has no floating point anywhere,
//! forbids `unsafe`, and depends only on `num-*` (exact arithmetic), `serde_json` (reading the
//! body), and `ed25519-dalek`, `sha2`, `base64` (the signed envelope).
//!
//! Each checking function names the file under `proofs/` that justifies it.

#![forbid(unsafe_code)]

pub mod body;
pub mod envelope;
pub mod limits;
pub mod poly;
pub mod psd;
pub mod read;
pub mod sos;
pub mod switching;
pub mod verify;

pub use envelope::{
    CanonError, EnvelopeError, MAX_ENVELOPE_BYTES, PAYLOAD_TYPE, canonical_json, open_envelope,
};
pub use limits::Limits;
pub use poly::{Exponents, Poly};
pub use psd::{PsdError, check_pd, check_psd, check_symmetric};
pub use read::{MAX_KEY_FILE_BYTES, read_file_bounded};
pub use sos::{
    BasinCertificate, Gram, KernelError, check_basin, check_equal, check_gram, check_lower_bound,
    check_map_limits, check_sos,
};
pub use switching::{
    Disturbance, ForceBudget, PairBound, SwitchingCertificate, VerifiedClaims, check_switching,
};
