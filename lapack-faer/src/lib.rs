//! The BLAS/LAPACK symbols that clarabel's semidefinite cone calls,
//! implemented in pure Rust on [faer].
//!
//! # Why this crate exists
//!
//! clarabel 0.11 needs dense BLAS/LAPACK for its PSD cone (`sdp` feature).
//! It reaches them through the `blas`/`lapack` crates, i.e. through the
//! Fortran-ABI symbols `dsyevr_`, `dgemm_`, ... .  safeswitch enables
//! clarabel's `blas-src`/`lapack-src` features *without* selecting a
//! provider (no OpenBLAS, MKL, netlib or Accelerate, so no C/Fortran
//! toolchain or system library is needed), which leaves those symbols
//! undefined.  This crate defines them with `#[unsafe(no_mangle)]` so the
//! linker resolves clarabel's calls here.  A crate that links clarabel must
//! make sure this one is linked too, e.g. with `use lapack_faer as _;`.
//!
//! # What is supported
//!
//! Double precision, with the exact signatures of `lapack-sys` 0.14 /
//! `blas-sys` 0.7 (every argument by pointer, `c_char` flags, `c_int`
//! integers), column-major storage with leading dimensions that may exceed
//! the row count, and case-insensitive flags:
//!
//! | routine | supported |
//! |---------|-----------|
//! | [`dgemm_`] | `trans` `N`/`T`/`C` for both operands |
//! | [`dgemv_`] | `trans` `N`/`T`/`C`; positive and negative increments |
//! | [`dsymv_`] | `uplo` `U`/`L`; positive and negative increments |
//! | [`dsyrk_`], [`dsyr2k_`] | `uplo` `U`/`L`, `trans` `N`/`T`/`C` |
//! | [`dpotrf_`], [`dpotrs_`] | `uplo` `U`/`L` |
//! | [`dsyevr_`] | `jobz` `N`/`V`, `range` `A`/`V`/`I`, `uplo` `U`/`L` |
//! | [`dgesdd_`] | `jobz` `N`/`S`/`A`/`O` |
//! | [`dgesvd_`] | `jobu`, `jobvt` each `N`/`S`/`A`/`O` (not both `O`) |
//! | [`dgesv_`] | any `nrhs`; LAPACK's `L`/`U` factors and `ipiv` |
//!
//! BLAS semantics follow the reference implementation (`alpha = 0`: inputs
//! not read; `beta = 0`: output not read, so NaN there does not propagate;
//! symmetric routines touch only the `uplo` triangle).  LAPACK routines
//! return `info = -i` for an illegal argument `i`, `info > 0` for numerical
//! failure as LAPACK defines it (not positive definite, exactly singular,
//! no convergence), answer workspace queries (`lwork = -1`) in `work[0]`
//! (and `iwork[0]`), and quick-return for empty matrices.  An illegal
//! argument is reported on stderr like `XERBLA`, but the program is not
//! stopped.  Each routine's documentation lists its details and deviations
//! (e.g. the workspace arrays are never used, `abstol` is ignored, how
//! non-finite input is treated).
//!
//! The routines allocate: they copy into faer matrices where faer's
//! in-place algorithms cannot work on the caller's storage directly.  They
//! never unwind into foreign code: a panic (a bug) in a LAPACK routine is
//! turned into `info =` [`INTERNAL_ERROR_INFO`], one in a BLAS routine
//! aborts with a message.
//!
//! # What is not supported
//!
//! * Single precision: `ssyevr_`, `spotrf_`, `spotrs_`, `sgesdd_`,
//!   `sgesvd_`, `sgesv_`, `sgemm_`, `sgemv_`, `ssymv_`, `ssyrk_`,
//!   `ssyr2k_` exist only because clarabel's `f32` trait impls reference
//!   them; calling one prints a message and aborts.
//! * Any other BLAS/LAPACK routine, complex arithmetic, and bit-for-bit
//!   agreement with a reference LAPACK (results agree to rounding; singular
//!   vector signs and eigenvector bases of repeated eigenvalues may differ,
//!   as they may between LAPACK implementations).
//!
//! [faer]: https://docs.rs/faer

#![allow(clippy::too_many_arguments)]

mod blas;
mod cholesky;
mod eig;
mod lu;
mod single;
mod svd;
mod util;

pub use blas::{dgemm_, dgemv_, dsymv_, dsyr2k_, dsyrk_};
pub use cholesky::{dpotrf_, dpotrs_};
pub use eig::dsyevr_;
pub use lu::dgesv_;
pub use single::{
    sgemm_, sgemv_, sgesdd_, sgesv_, sgesvd_, spotrf_, spotrs_, ssyevr_, ssymv_, ssyr2k_, ssyrk_,
};
pub use svd::{dgesdd_, dgesvd_};
pub use util::INTERNAL_ERROR_INFO;
