//! Level 2 and 3 BLAS (double precision): `dgemm_`, `dgemv_`, `dsymv_`,
//! `dsyrk_`, `dsyr2k_`.
//!
//! All follow the reference BLAS: scalars by pointer, column-major storage
//! with leading dimensions, `alpha == 0` means `A`/`B`/`x` are not read,
//! `beta == 0` means `C`/`y` is overwritten without being read, and the
//! symmetric routines read and write only the `uplo` triangle.  An illegal
//! argument is reported on stderr (like `XERBLA`) and the call returns
//! without touching any output.

use std::ffi::{c_char, c_int};

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::reborrow::ReborrowMut;
use faer::{Accum, MatRef, Par};

use crate::util::{
    Trans, Uplo, blas_entry, dim, flag, mat_mut, mat_ref, parse_trans, parse_uplo, scale,
    scale_vec, vec_mut, vec_ref,
};

fn op(a: MatRef<'_, f64>, t: Trans) -> MatRef<'_, f64> {
    match t {
        Trans::No => a,
        Trans::Yes => a.transpose(),
    }
}

fn tri_structure(uplo: Uplo) -> BlockStructure {
    match uplo {
        Uplo::Upper => BlockStructure::TriangularUpper,
        Uplo::Lower => BlockStructure::TriangularLower,
    }
}

/// `C := alpha*op(A)*op(B) + beta*C`, `op(X)` = `X` or `Xᵀ`; `C` is `m x n`.
///
/// # Safety
/// All pointers must be valid as the reference BLAS `DGEMM` requires:
/// `A` holds `op(A)` (`m x k`) with leading dimension `lda`, `B` holds
/// `op(B)` (`k x n`) with `ldb`, `C` is `m x n` with `ldc` and does not
/// overlap `A` or `B`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgemm_(
    transa: *const c_char,
    transb: *const c_char,
    m: *const c_int,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    b: *const f64,
    ldb: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    blas_entry("DGEMM", || unsafe {
        let ta = parse_trans(flag(transa)).ok_or(1)?;
        let tb = parse_trans(flag(transb)).ok_or(2)?;
        let (m, n, k, lda, ldb, ldc) = (*m, *n, *k, *lda, *ldb, *ldc);
        if m < 0 {
            return Err(3);
        }
        if n < 0 {
            return Err(4);
        }
        if k < 0 {
            return Err(5);
        }
        let (ra, ca) = if ta == Trans::No { (m, k) } else { (k, m) };
        let (rb, cb) = if tb == Trans::No { (k, n) } else { (n, k) };
        if lda < ra.max(1) {
            return Err(8);
        }
        if ldb < rb.max(1) {
            return Err(10);
        }
        if ldc < m.max(1) {
            return Err(13);
        }
        let (alpha, beta) = (*alpha, *beta);
        if m == 0 || n == 0 || ((alpha == 0.0 || k == 0) && beta == 1.0) {
            return Ok(());
        }
        let mut cv = mat_mut(c, dim(m), dim(n), ldc);
        scale(cv.rb_mut(), beta, None);
        if alpha == 0.0 || k == 0 {
            return Ok(());
        }
        let av = op(mat_ref(a, dim(ra), dim(ca), lda), ta);
        let bv = op(mat_ref(b, dim(rb), dim(cb), ldb), tb);
        matmul(cv, Accum::Add, av, bv, alpha, Par::Seq);
        Ok(())
    })
}

/// `y := alpha*op(A)*x + beta*y`, `A` is `m x n`.
///
/// Increments may be negative (BLAS convention: the vector is traversed
/// backwards); zero is illegal.
///
/// # Safety
/// As the reference BLAS `DGEMV`: `A` is `m x n` with leading dimension
/// `lda`, `x` and `y` hold `len` elements spaced `|inc|` apart, `y` does not
/// overlap `A` or `x`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgemv_(
    trans: *const c_char,
    m: *const c_int,
    n: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    x: *const f64,
    incx: *const c_int,
    beta: *const f64,
    y: *mut f64,
    incy: *const c_int,
) {
    blas_entry("DGEMV", || unsafe {
        let t = parse_trans(flag(trans)).ok_or(1)?;
        let (m, n, lda, incx, incy) = (*m, *n, *lda, *incx, *incy);
        if m < 0 {
            return Err(2);
        }
        if n < 0 {
            return Err(3);
        }
        if lda < m.max(1) {
            return Err(6);
        }
        if incx == 0 {
            return Err(8);
        }
        if incy == 0 {
            return Err(11);
        }
        let (alpha, beta) = (*alpha, *beta);
        if m == 0 || n == 0 || (alpha == 0.0 && beta == 1.0) {
            return Ok(());
        }
        let (lenx, leny) = if t == Trans::No { (n, m) } else { (m, n) };
        let mut yv = vec_mut(y, dim(leny), incy);
        scale_vec(yv.rb_mut(), beta);
        if alpha == 0.0 {
            return Ok(());
        }
        let av = op(mat_ref(a, dim(m), dim(n), lda), t);
        let xv = vec_ref(x, dim(lenx), incx);
        matmul(
            yv.as_mat_mut(),
            Accum::Add,
            av,
            xv.as_mat(),
            alpha,
            Par::Seq,
        );
        Ok(())
    })
}

/// `y := alpha*A*x + beta*y`, `A` symmetric `n x n`, only the `uplo`
/// triangle of `A` is read.
///
/// # Safety
/// As the reference BLAS `DSYMV` (see [`dgemv_`] for the vector layout).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsymv_(
    uplo: *const c_char,
    n: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    x: *const f64,
    incx: *const c_int,
    beta: *const f64,
    y: *mut f64,
    incy: *const c_int,
) {
    blas_entry("DSYMV", || unsafe {
        let ul = parse_uplo(flag(uplo)).ok_or(1)?;
        let (n, lda, incx, incy) = (*n, *lda, *incx, *incy);
        if n < 0 {
            return Err(2);
        }
        if lda < n.max(1) {
            return Err(5);
        }
        if incx == 0 {
            return Err(7);
        }
        if incy == 0 {
            return Err(10);
        }
        let (alpha, beta) = (*alpha, *beta);
        if n == 0 || (alpha == 0.0 && beta == 1.0) {
            return Ok(());
        }
        let nn = dim(n);
        let mut yv = vec_mut(y, nn, incy);
        scale_vec(yv.rb_mut(), beta);
        if alpha == 0.0 {
            return Ok(());
        }
        let av = mat_ref(a, nn, nn, lda);
        let xv = vec_ref(x, nn, incx).as_mat();
        // A = T + Sᵀ, T the stored triangle with its diagonal, S the stored
        // triangle without it.
        let (t, s) = match ul {
            Uplo::Lower => (
                BlockStructure::TriangularLower,
                BlockStructure::StrictTriangularUpper,
            ),
            Uplo::Upper => (
                BlockStructure::TriangularUpper,
                BlockStructure::StrictTriangularLower,
            ),
        };
        let mut ym = yv.as_mat_mut();
        triangular::matmul(
            ym.rb_mut(),
            BlockStructure::Rectangular,
            Accum::Add,
            av,
            t,
            xv,
            BlockStructure::Rectangular,
            alpha,
            Par::Seq,
        );
        triangular::matmul(
            ym,
            BlockStructure::Rectangular,
            Accum::Add,
            av.transpose(),
            s,
            xv,
            BlockStructure::Rectangular,
            alpha,
            Par::Seq,
        );
        Ok(())
    })
}

/// `C := alpha*A*Aᵀ + beta*C` (`trans = 'N'`, `A` is `n x k`) or
/// `C := alpha*Aᵀ*A + beta*C` (`trans = 'T'`/`'C'`, `A` is `k x n`); only the
/// `uplo` triangle of `C` is read and written.
///
/// # Safety
/// As the reference BLAS `DSYRK`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyrk_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    blas_entry("DSYRK", || unsafe {
        let ul = parse_uplo(flag(uplo)).ok_or(1)?;
        let t = parse_trans(flag(trans)).ok_or(2)?;
        let (n, k, lda, ldc) = (*n, *k, *lda, *ldc);
        if n < 0 {
            return Err(3);
        }
        if k < 0 {
            return Err(4);
        }
        let (ra, ca) = if t == Trans::No { (n, k) } else { (k, n) };
        if lda < ra.max(1) {
            return Err(7);
        }
        if ldc < n.max(1) {
            return Err(10);
        }
        let (alpha, beta) = (*alpha, *beta);
        if n == 0 || ((alpha == 0.0 || k == 0) && beta == 1.0) {
            return Ok(());
        }
        let mut cv = mat_mut(c, dim(n), dim(n), ldc);
        scale(cv.rb_mut(), beta, Some(ul));
        if alpha == 0.0 || k == 0 {
            return Ok(());
        }
        // op(A) is n x k.
        let av = op(mat_ref(a, dim(ra), dim(ca), lda), t);
        triangular::matmul(
            cv,
            tri_structure(ul),
            Accum::Add,
            av,
            BlockStructure::Rectangular,
            av.transpose(),
            BlockStructure::Rectangular,
            alpha,
            Par::Seq,
        );
        Ok(())
    })
}

/// `C := alpha*(A*Bᵀ + B*Aᵀ) + beta*C` (`trans = 'N'`, `A`, `B` are `n x k`)
/// or `C := alpha*(Aᵀ*B + Bᵀ*A) + beta*C` (`trans = 'T'`/`'C'`, `A`, `B` are
/// `k x n`); only the `uplo` triangle of `C` is read and written.
///
/// # Safety
/// As the reference BLAS `DSYR2K`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyr2k_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    b: *const f64,
    ldb: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    blas_entry("DSYR2K", || unsafe {
        let ul = parse_uplo(flag(uplo)).ok_or(1)?;
        let t = parse_trans(flag(trans)).ok_or(2)?;
        let (n, k, lda, ldb, ldc) = (*n, *k, *lda, *ldb, *ldc);
        if n < 0 {
            return Err(3);
        }
        if k < 0 {
            return Err(4);
        }
        let (r, cl) = if t == Trans::No { (n, k) } else { (k, n) };
        if lda < r.max(1) {
            return Err(7);
        }
        if ldb < r.max(1) {
            return Err(9);
        }
        if ldc < n.max(1) {
            return Err(12);
        }
        let (alpha, beta) = (*alpha, *beta);
        if n == 0 || ((alpha == 0.0 || k == 0) && beta == 1.0) {
            return Ok(());
        }
        let mut cv = mat_mut(c, dim(n), dim(n), ldc);
        scale(cv.rb_mut(), beta, Some(ul));
        if alpha == 0.0 || k == 0 {
            return Ok(());
        }
        // op(A), op(B) are n x k.
        let av = op(mat_ref(a, dim(r), dim(cl), lda), t);
        let bv = op(mat_ref(b, dim(r), dim(cl), ldb), t);
        for (l, r) in [(av, bv), (bv, av)] {
            triangular::matmul(
                cv.rb_mut(),
                tri_structure(ul),
                Accum::Add,
                l,
                BlockStructure::Rectangular,
                r.transpose(),
                BlockStructure::Rectangular,
                alpha,
                Par::Seq,
            );
        }
        Ok(())
    })
}
