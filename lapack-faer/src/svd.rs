//! `dgesdd_` and `dgesvd_`: singular value decomposition `A = U*Σ*Vᵀ`.
//!
//! Both entry points compute the decomposition with faer's SVD; they differ
//! only in their LAPACK interfaces (job flags, error codes).

use std::ffi::{c_char, c_int};

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::svd::{ComputeSvdVectors, svd, svd_scratch};
use faer::reborrow::ReborrowMut;
use faer::{Mat, MatMut, MatRef, Par};

use crate::util::{all_finite, dim, flag, lapack_entry, mat_mut, mat_ref};

/// Singular values (nonincreasing, nonnegative) and the requested singular
/// vectors: `u` is `m x m` or `m x min(m,n)`, `v` (not transposed) is
/// `n x n` or `n x min(m,n)`.
struct Decomposition {
    s: Vec<f64>,
    u: Option<Mat<f64>>,
    v: Option<Mat<f64>>,
}

fn columns(rows: usize, mn: usize, job: ComputeSvdVectors) -> Option<Mat<f64>> {
    match job {
        ComputeSvdVectors::No => None,
        ComputeSvdVectors::Thin => Some(Mat::zeros(rows, mn)),
        ComputeSvdVectors::Full => Some(Mat::zeros(rows, rows)),
    }
}

fn decompose(
    a: MatRef<'_, f64>,
    ju: ComputeSvdVectors,
    jv: ComputeSvdVectors,
) -> Result<Decomposition, ()> {
    let (m, n) = (a.nrows(), a.ncols());
    let mn = m.min(n);
    let mut s = Diag::<f64>::zeros(mn);
    let mut u = columns(m, mn, ju);
    let mut v = columns(n, mn, jv);
    let mut buf = MemBuffer::new(svd_scratch::<f64>(
        m,
        n,
        ju,
        jv,
        Par::Seq,
        Default::default(),
    ));
    svd(
        a,
        s.as_mut(),
        u.as_mut().map(|u| u.as_mut()),
        v.as_mut().map(|v| v.as_mut()),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| ())?;
    let s = s.column_vector().iter().copied().collect();
    Ok(Decomposition { s, u, v })
}

/// The result for a non-finite input: everything requested is NaN.
fn nan_decomposition(
    m: usize,
    n: usize,
    ju: ComputeSvdVectors,
    jv: ComputeSvdVectors,
) -> Decomposition {
    let mn = m.min(n);
    let nan = |x: Option<Mat<f64>>| x.map(|x| Mat::from_fn(x.nrows(), x.ncols(), |_, _| f64::NAN));
    Decomposition {
        s: vec![f64::NAN; mn],
        u: nan(columns(m, mn, ju)),
        v: nan(columns(n, mn, jv)),
    }
}

/// Copies the first `dst.ncols()` columns of `u` into `dst`.
fn put_u(mut dst: MatMut<'_, f64>, u: &Mat<f64>) {
    let k = dst.ncols();
    dst.rb_mut().copy_from(u.as_ref().subcols(0, k));
}

/// Writes the first `dst.nrows()` rows of `Vᵀ` into `dst`.
fn put_vt(mut dst: MatMut<'_, f64>, v: &Mat<f64>) {
    let k = dst.nrows();
    dst.rb_mut().copy_from(v.as_ref().subcols(0, k).transpose());
}

/// Writes the singular values.
///
/// # Safety
/// `s` must have room for `d.s.len()` values.
unsafe fn put_s(s: *mut f64, d: &Decomposition) {
    // SAFETY: guaranteed by the caller.
    unsafe { std::slice::from_raw_parts_mut(s, d.s.len()) }.copy_from_slice(&d.s);
}

fn clamp_work(x: i64) -> f64 {
    x.clamp(1, i64::from(c_int::MAX)) as f64
}

/// SVD, LAPACK `DGESDD` interface (divide and conquer in LAPACK; here faer's
/// SVD).
///
/// * `jobz = 'A'`: all `m` columns of `U` and `n` rows of `Vᵀ`;
///   `'S'`: the first `min(m,n)` of each; `'O'`: the first `min(m,n)`
///   columns of `U` (if `m >= n`) or rows of `Vᵀ` (if `m < n`) overwrite
///   `A`, the other factor goes to `vt` (`n x n`) or `u` (`m x m`);
///   `'N'`: singular values only.
/// * Singular values are nonnegative and in nonincreasing order.
/// * Workspace query (`lwork = -1`): `work[0]` receives LAPACK's documented
///   minimum for `jobz`.  The workspace is not used, so any `lwork >= 1` is
///   accepted (never stricter than LAPACK); `iwork` is not touched.
/// * `info = -4` if `A` contains NaN (LAPACK 3.7+ behaviour; here also for
///   ±Inf), `info = 1` if faer's SVD fails to converge.  Otherwise `A` is
///   left unchanged unless `jobz = 'O'`.
///
/// # Safety
/// As LAPACK `DGESDD`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesdd_(
    jobz: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    iwork: *mut c_int,
    info: *mut c_int,
) {
    let _ = iwork;
    unsafe {
        lapack_entry("DGESDD", info, || {
            let job = flag(jobz);
            if !matches!(job, b'N' | b'O' | b'S' | b'A') {
                return -1;
            }
            let (m, n, lda, ldu, ldvt, lwork) = (*m, *n, *lda, *ldu, *ldvt, *lwork);
            if m < 0 {
                return -2;
            }
            if n < 0 {
                return -3;
            }
            if lda < m.max(1) {
                return -5;
            }
            let mn = m.min(n);
            let mx = m.max(n);
            if ldu < 1 || (matches!(job, b'S' | b'A') || (job == b'O' && m < n)) && ldu < m {
                return -8;
            }
            if ldvt < 1
                || (job == b'A' && ldvt < n)
                || (job == b'S' && ldvt < mn)
                || (job == b'O' && m >= n && ldvt < n)
            {
                return -10;
            }
            let (mn64, mx64) = (i64::from(mn), i64::from(mx));
            let minwrk = if mn == 0 {
                1
            } else {
                match job {
                    b'N' => 3 * mn64 + mx64.max(7 * mn64),
                    b'O' => 3 * mn64 + mx64.max(5 * mn64 * mn64 + 4 * mn64),
                    b'S' => 4 * mn64 * mn64 + 7 * mn64,
                    _ => 4 * mn64 * mn64 + 6 * mn64 + mx64,
                }
            };
            *work = clamp_work(minwrk);
            if lwork == -1 {
                return 0;
            }
            if lwork < 1 {
                return -12;
            }
            if mn == 0 {
                return 0;
            }
            let (mu, nu) = (dim(m), dim(n));
            let av = mat_ref(a, mu, nu, lda);
            if !all_finite(av, None) {
                return -4;
            }
            use ComputeSvdVectors::{Full, No, Thin};
            let (ju, jv) = match job {
                b'N' => (No, No),
                b'S' | b'O' => (Thin, Thin),
                _ => (Full, Full),
            };
            let Ok(d) = decompose(av, ju, jv) else {
                return 1;
            };
            put_s(s, &d);
            let k = mu.min(nu);
            match (job, &d.u, &d.v) {
                (b'N', _, _) => {}
                (b'O', Some(uu), Some(vv)) if mu >= nu => {
                    put_vt(mat_mut(vt, nu, nu, ldvt), vv);
                    put_u(mat_mut(a, mu, k, lda), uu);
                }
                (b'O', Some(uu), Some(vv)) => {
                    put_u(mat_mut(u, mu, mu, ldu), uu);
                    put_vt(mat_mut(a, k, nu, lda), vv);
                }
                (b'S', Some(uu), Some(vv)) => {
                    put_u(mat_mut(u, mu, k, ldu), uu);
                    put_vt(mat_mut(vt, k, nu, ldvt), vv);
                }
                (_, Some(uu), Some(vv)) => {
                    put_u(mat_mut(u, mu, mu, ldu), uu);
                    put_vt(mat_mut(vt, nu, nu, ldvt), vv);
                }
                _ => unreachable!("singular vectors were requested"),
            }
            0
        })
    }
}

/// SVD, LAPACK `DGESVD` interface (QR iteration in LAPACK; here faer's SVD).
///
/// * `jobu = 'A'`: all `m` columns of `U` in `u`; `'S'`: the first
///   `min(m,n)`; `'O'`: the first `min(m,n)` overwrite `A`; `'N'`: none.
///   `jobvt` likewise for the rows of `Vᵀ` (in `vt`, or `A` for `'O'`).
///   `jobu` and `jobvt` may not both be `'O'`.
/// * Singular values are nonnegative and in nonincreasing order.
/// * Workspace query (`lwork = -1`): `work[0]` receives LAPACK's documented
///   minimum `max(1, 3*min(m,n) + max(m,n), 5*min(m,n))`.  The workspace is
///   not used, so any `lwork >= 1` is accepted.
/// * `info = 1` if faer's SVD fails to converge.  A non-finite entry in `A`
///   yields NaN singular values and vectors with `info = 0`.
///
/// # Safety
/// As LAPACK `DGESVD`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesvd_(
    jobu: *const c_char,
    jobvt: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    info: *mut c_int,
) {
    unsafe {
        lapack_entry("DGESVD", info, || {
            let (ju, jv) = (flag(jobu), flag(jobvt));
            if !matches!(ju, b'A' | b'S' | b'O' | b'N') {
                return -1;
            }
            if !matches!(jv, b'A' | b'S' | b'O' | b'N') || (ju == b'O' && jv == b'O') {
                return -2;
            }
            let (m, n, lda, ldu, ldvt, lwork) = (*m, *n, *lda, *ldu, *ldvt, *lwork);
            if m < 0 {
                return -3;
            }
            if n < 0 {
                return -4;
            }
            if lda < m.max(1) {
                return -6;
            }
            let mn = m.min(n);
            let mx = m.max(n);
            if ldu < 1 || (matches!(ju, b'A' | b'S') && ldu < m) {
                return -9;
            }
            if ldvt < 1 || (jv == b'A' && ldvt < n) || (jv == b'S' && ldvt < mn) {
                return -11;
            }
            let (mn64, mx64) = (i64::from(mn), i64::from(mx));
            let minwrk = if mn == 0 {
                1
            } else {
                (3 * mn64 + mx64).max(5 * mn64)
            };
            *work = clamp_work(minwrk);
            if lwork == -1 {
                return 0;
            }
            if lwork < 1 {
                return -13;
            }
            if mn == 0 {
                return 0;
            }
            let (mu, nu) = (dim(m), dim(n));
            let k = mu.min(nu);
            let mode = |j: u8| match j {
                b'A' => ComputeSvdVectors::Full,
                b'S' | b'O' => ComputeSvdVectors::Thin,
                _ => ComputeSvdVectors::No,
            };
            let av = mat_ref(a, mu, nu, lda);
            let d = if all_finite(av, None) {
                match decompose(av, mode(ju), mode(jv)) {
                    Ok(d) => d,
                    Err(()) => return 1,
                }
            } else {
                nan_decomposition(mu, nu, mode(ju), mode(jv))
            };
            put_s(s, &d);
            if let Some(uu) = &d.u {
                match ju {
                    b'A' => put_u(mat_mut(u, mu, mu, ldu), uu),
                    b'S' => put_u(mat_mut(u, mu, k, ldu), uu),
                    _ => put_u(mat_mut(a, mu, k, lda), uu),
                }
            }
            if let Some(vv) = &d.v {
                match jv {
                    b'A' => put_vt(mat_mut(vt, nu, nu, ldvt), vv),
                    b'S' => put_vt(mat_mut(vt, k, nu, ldvt), vv),
                    _ => put_vt(mat_mut(a, k, nu, lda), vv),
                }
            }
            0
        })
    }
}
