//! `dpotrf_` (Cholesky factorisation) and `dpotrs_` (solve with it).

use std::ffi::{c_char, c_int};

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{
    LltError, LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::reborrow::ReborrowMut;
use faer::{Mat, Par};

use crate::util::{Uplo, dim, flag, lapack_entry, mat_mut, mat_ref, parse_uplo};

/// Cholesky factorisation of a symmetric positive definite matrix:
/// `A = Uᵀ*U` (`uplo = 'U'`) or `A = L*Lᵀ` (`uplo = 'L'`).
///
/// Only the `uplo` triangle of `A` is read, and only it is overwritten (with
/// the factor).  `info = k > 0` if the leading minor of order `k` is not
/// positive definite (a pivot `<= 0` or NaN); the triangle then holds a
/// partial factorisation.
///
/// # Safety
/// As LAPACK `DPOTRF`: `A` is `n x n` with leading dimension `lda`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dpotrf_(
    uplo: *const c_char,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    info: *mut c_int,
) {
    unsafe {
        lapack_entry("DPOTRF", info, || {
            let Some(ul) = parse_uplo(flag(uplo)) else {
                return -1;
            };
            let (n, lda) = (*n, *lda);
            if n < 0 {
                return -2;
            }
            if lda < n.max(1) {
                return -4;
            }
            if n == 0 {
                return 0;
            }
            let nn = dim(n);
            let mut av = mat_mut(a, nn, nn, lda);
            // Work on the lower triangle of A (uplo = 'L') or of Aᵀ (uplo =
            // 'U', since Uᵀ is the lower factor of A).  Copying it into a
            // private matrix guarantees the other triangle is never touched.
            let mut src = match ul {
                Uplo::Lower => av.rb_mut(),
                Uplo::Upper => av.rb_mut().transpose_mut(),
            };
            let mut l = Mat::<f64>::zeros(nn, nn);
            for j in 0..nn {
                for i in j..nn {
                    l[(i, j)] = src[(i, j)];
                }
            }
            let mut buf = MemBuffer::new(cholesky_in_place_scratch::<f64>(
                nn,
                Par::Seq,
                Default::default(),
            ));
            let result = cholesky_in_place(
                l.as_mut(),
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            );
            for j in 0..nn {
                for i in j..nn {
                    src[(i, j)] = l[(i, j)];
                }
            }
            match result {
                Ok(_) => 0,
                Err(LltError::NonPositivePivot { index }) => index as c_int + 1,
            }
        })
    }
}

/// Solves `A*X = B` with the factor computed by [`dpotrf_`] (only its
/// `uplo` triangle is read); `B` (`n x nrhs`) is overwritten with `X`.
///
/// # Safety
/// As LAPACK `DPOTRS`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dpotrs_(
    uplo: *const c_char,
    n: *const c_int,
    nrhs: *const c_int,
    a: *const f64,
    lda: *const c_int,
    b: *mut f64,
    ldb: *const c_int,
    info: *mut c_int,
) {
    unsafe {
        lapack_entry("DPOTRS", info, || {
            let Some(ul) = parse_uplo(flag(uplo)) else {
                return -1;
            };
            let (n, nrhs, lda, ldb) = (*n, *nrhs, *lda, *ldb);
            if n < 0 {
                return -2;
            }
            if nrhs < 0 {
                return -3;
            }
            if lda < n.max(1) {
                return -5;
            }
            if ldb < n.max(1) {
                return -7;
            }
            if n == 0 || nrhs == 0 {
                return 0;
            }
            let nn = dim(n);
            let av = mat_ref(a, nn, nn, lda);
            let mut bv = mat_mut(b, nn, dim(nrhs), ldb);
            // Lower factor L of A = L*Lᵀ, as a view.
            let l = match ul {
                Uplo::Lower => av,
                Uplo::Upper => av.transpose(),
            };
            solve_lower_triangular_in_place(l, bv.rb_mut(), Par::Seq);
            solve_upper_triangular_in_place(l.transpose(), bv, Par::Seq);
            0
        })
    }
}
