//! Single-precision entry points.
//!
//! clarabel implements its BLAS/LAPACK traits for `f32` as well as `f64`, so
//! a binary linking clarabel with the `sdp` feature references the `s*`
//! symbols even if it only ever solves in `f64`.  They are provided so that
//! such binaries link; calling one prints a message and aborts.

use std::ffi::{c_char, c_int};

macro_rules! unsupported {
    ($(fn $name:ident($($arg:ident: $ty:ty),* $(,)?);)*) => {$(
        /// Not implemented (safeswitch uses `f64` only): prints a message
        /// to stderr and aborts the process.
        ///
        /// # Safety
        /// Always safe to call; it never returns.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name($($arg: $ty),*) {
            $(let _ = $arg;)*
            eprintln!(
                "lapack-faer: single precision {} is not implemented; safeswitch uses f64 only",
                stringify!($name)
            );
            std::process::abort();
        }
    )*};
}

unsupported! {
    fn ssyevr_(
        jobz: *const c_char, range: *const c_char, uplo: *const c_char, n: *const c_int,
        a: *mut f32, lda: *const c_int, vl: *const f32, vu: *const f32, il: *const c_int,
        iu: *const c_int, abstol: *const f32, m: *mut c_int, w: *mut f32, z: *mut f32,
        ldz: *const c_int, isuppz: *mut c_int, work: *mut f32, lwork: *const c_int,
        iwork: *mut c_int, liwork: *const c_int, info: *mut c_int,
    );
    fn spotrf_(
        uplo: *const c_char, n: *const c_int, a: *mut f32, lda: *const c_int, info: *mut c_int,
    );
    fn spotrs_(
        uplo: *const c_char, n: *const c_int, nrhs: *const c_int, a: *const f32,
        lda: *const c_int, b: *mut f32, ldb: *const c_int, info: *mut c_int,
    );
    fn sgesdd_(
        jobz: *const c_char, m: *const c_int, n: *const c_int, a: *mut f32, lda: *const c_int,
        s: *mut f32, u: *mut f32, ldu: *const c_int, vt: *mut f32, ldvt: *const c_int,
        work: *mut f32, lwork: *const c_int, iwork: *mut c_int, info: *mut c_int,
    );
    fn sgesvd_(
        jobu: *const c_char, jobvt: *const c_char, m: *const c_int, n: *const c_int,
        a: *mut f32, lda: *const c_int, s: *mut f32, u: *mut f32, ldu: *const c_int,
        vt: *mut f32, ldvt: *const c_int, work: *mut f32, lwork: *const c_int, info: *mut c_int,
    );
    fn sgesv_(
        n: *const c_int, nrhs: *const c_int, a: *mut f32, lda: *const c_int, ipiv: *mut c_int,
        b: *mut f32, ldb: *const c_int, info: *mut c_int,
    );
    fn sgemm_(
        transa: *const c_char, transb: *const c_char, m: *const c_int, n: *const c_int,
        k: *const c_int, alpha: *const f32, a: *const f32, lda: *const c_int, b: *const f32,
        ldb: *const c_int, beta: *const f32, c: *mut f32, ldc: *const c_int,
    );
    fn sgemv_(
        trans: *const c_char, m: *const c_int, n: *const c_int, alpha: *const f32,
        a: *const f32, lda: *const c_int, x: *const f32, incx: *const c_int, beta: *const f32,
        y: *mut f32, incy: *const c_int,
    );
    fn ssymv_(
        uplo: *const c_char, n: *const c_int, alpha: *const f32, a: *const f32,
        lda: *const c_int, x: *const f32, incx: *const c_int, beta: *const f32, y: *mut f32,
        incy: *const c_int,
    );
    fn ssyrk_(
        uplo: *const c_char, trans: *const c_char, n: *const c_int, k: *const c_int,
        alpha: *const f32, a: *const f32, lda: *const c_int, beta: *const f32, c: *mut f32,
        ldc: *const c_int,
    );
    fn ssyr2k_(
        uplo: *const c_char, trans: *const c_char, n: *const c_int, k: *const c_int,
        alpha: *const f32, a: *const f32, lda: *const c_int, b: *const f32, ldb: *const c_int,
        beta: *const f32, c: *mut f32, ldc: *const c_int,
    );
}
