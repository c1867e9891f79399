//! The run-time guard of a safeswitch certificate: a robot's gait supervisor asks it, each
//! stride, "may I switch to primitive `p` now?", and it answers exactly as the token bucket of
//! ADT(N̄0, N̄a) — the one that `safeswitch simulate` uses (this crate is that implementation) —
//! so that the switching signal it lets through satisfies the certified average-dwell-time
//! constraint.
//!
//! `no_std`, no allocation, no floating point: the state is six integers ([`Guard`]), the
//! decision `tokens + b − a ≥ 0` in `u64`, with checked arithmetic and constructors that refuse
//! numbers which could overflow. Primitives are indices `0..n`; their names stay with the
//! caller (the root crate's `safeswitch::guard::from_certificate` builds a guard from a verified
//! certificate and maps names to indices).
//!
//! A C ABI ([`ffi`], header `include/safeswitch_guard.h`) lets a C or C++ controller hold a
//! guard in its own storage; the static and shared libraries are built by the
//! `safeswitch-guard-capi` package (`guard/capi`).
#![no_std]
#![deny(unsafe_code, missing_docs, clippy::float_arithmetic)]

mod bucket;
#[allow(unsafe_code)]
pub mod ffi;
mod guard;

pub use bucket::TokenBucket;
pub use guard::{Guard, GuardError, MAX_PRIMITIVES};
