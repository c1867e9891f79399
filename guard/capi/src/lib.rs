//! The C library of `safeswitch-guard`: `libsafeswitch_guard_c.a` and `libsafeswitch_guard_c.so`
//! with the `safeswitch_guard_*` functions declared in `guard/include/safeswitch_guard.h`.
//!
//! The functions are defined (and documented) in `safeswitch_guard::ffi`; this package only
//! makes them a final artifact. It links std, whose panic handler a static or shared library
//! needs (the guard's functions never panic); `safeswitch-guard` itself stays `no_std`.
#![deny(missing_docs)]

pub use safeswitch_guard::ffi::*;
