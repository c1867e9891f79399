//! `dsyevr_`: eigenvalues and optionally eigenvectors of a symmetric matrix.

use std::ffi::{c_char, c_int};

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::reborrow::ReborrowMut;
use faer::{Mat, Par};

use crate::util::{Uplo, all_finite, dim, flag, lapack_entry, mat_mut, mat_ref, parse_uplo};

/// Symmetric eigenproblem, LAPACK `DSYEVR` interface.
///
/// * `jobz = 'N'` (values only) or `'V'` (values and orthonormal vectors);
/// * `range = 'A'` (all), `'V'` (those in the half-open interval
///   `(vl, vu]`) or `'I'` (the `il`-th through `iu`-th, 1-based);
/// * only the `uplo` triangle of `A` is read; `A` itself is left unchanged
///   (LAPACK allows it to be destroyed);
/// * `m` receives the number of eigenvalues found, `w[0..m]` the
///   eigenvalues in ascending order, and (`jobz = 'V'`) the first `m`
///   columns of `Z` the matching eigenvectors;
/// * `isuppz[2i]`, `isuppz[2i+1]` receive the 1-based first and last
///   non-zero row of eigenvector `i`;
/// * `abstol` is ignored (faer chooses its own tolerance, always at least as
///   accurate as LAPACK's default);
/// * the workspace query (`lwork = -1` or `liwork = -1`) returns LAPACK's
///   minimum sizes `max(1, 26n)` and `max(1, 10n)` in `work[0]` / `iwork[0]`,
///   and smaller `lwork`/`liwork` are rejected (`info = -18` / `-20`) as in
///   LAPACK; the workspaces are otherwise not used;
/// * `info > 0` if faer's eigensolver fails to converge.  A non-finite entry
///   in the referenced triangle yields NaN eigenvalues (and vectors) with
///   `info = 0`.
///
/// # Safety
/// As LAPACK `DSYEVR`: `A` is `n x n` with leading dimension `lda`, `w` has
/// room for `n` values, `Z` (if `jobz = 'V'`) for `ldz x max(1, m)` values,
/// `isuppz` for `2*max(1, m)`, `work` for `max(1, lwork)`, `iwork` for
/// `max(1, liwork)`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyevr_(
    jobz: *const c_char,
    range: *const c_char,
    uplo: *const c_char,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    vl: *const f64,
    vu: *const f64,
    il: *const c_int,
    iu: *const c_int,
    abstol: *const f64,
    m: *mut c_int,
    w: *mut f64,
    z: *mut f64,
    ldz: *const c_int,
    isuppz: *mut c_int,
    work: *mut f64,
    lwork: *const c_int,
    iwork: *mut c_int,
    liwork: *const c_int,
    info: *mut c_int,
) {
    let _ = abstol;
    unsafe {
        lapack_entry("DSYEVR", info, || {
            let wantz = match flag(jobz) {
                b'V' => true,
                b'N' => false,
                _ => return -1,
            };
            let rng = flag(range);
            if !matches!(rng, b'A' | b'V' | b'I') {
                return -2;
            }
            let Some(ul) = parse_uplo(flag(uplo)) else {
                return -3;
            };
            let (n, lda, ldz, lwork, liwork) = (*n, *lda, *ldz, *lwork, *liwork);
            if n < 0 {
                return -4;
            }
            if lda < n.max(1) {
                return -6;
            }
            if rng == b'V' && n > 0 && *vu <= *vl {
                return -8;
            }
            if rng == b'I' {
                let (il, iu) = (*il, *iu);
                if il < 1 || il > n.max(1) {
                    return -9;
                }
                if iu < n.min(il) || iu > n {
                    return -10;
                }
            }
            if ldz < 1 || (wantz && ldz < n) {
                return -15;
            }
            let lwmin = (26 * n).max(1);
            let liwmin = (10 * n).max(1);
            *work = lwmin as f64;
            *iwork = liwmin;
            let query = lwork == -1 || liwork == -1;
            if lwork < lwmin && !query {
                return -18;
            }
            if liwork < liwmin && !query {
                return -20;
            }
            if query {
                return 0;
            }
            *m = 0;
            if n == 0 {
                return 0;
            }

            let nn = dim(n);
            let av = mat_ref(a, nn, nn, lda);
            // faer reads the lower triangle.
            let lower = match ul {
                Uplo::Lower => av,
                Uplo::Upper => av.transpose(),
            };
            let mut values = Diag::<f64>::zeros(nn);
            let mut vectors = wantz.then(|| Mat::<f64>::zeros(nn, nn));
            if all_finite(lower, Some(Uplo::Lower)) {
                let compute = if wantz {
                    ComputeEigenvectors::Yes
                } else {
                    ComputeEigenvectors::No
                };
                let mut buf = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
                    nn,
                    compute,
                    Par::Seq,
                    Default::default(),
                ));
                let ok = self_adjoint_evd(
                    lower,
                    values.as_mut(),
                    vectors.as_mut().map(|v| v.as_mut()),
                    Par::Seq,
                    MemStack::new(&mut buf),
                    Default::default(),
                );
                if ok.is_err() {
                    return 1;
                }
            } else {
                values.column_vector_mut().fill(f64::NAN);
                if let Some(v) = vectors.as_mut() {
                    v.fill(f64::NAN);
                }
            }
            let values = values.column_vector();

            // faer returns the eigenvalues in nondecreasing order, so the
            // selection is a contiguous index range.
            let selected = match rng {
                b'A' => 0..nn,
                b'I' => dim(*il - 1)..dim(*iu),
                _ => {
                    let (lo, hi) = (*vl, *vu);
                    let first = (0..nn).find(|&i| values[i] > lo).unwrap_or(nn);
                    let last = (first..nn).find(|&i| values[i] > hi).unwrap_or(nn);
                    first..last
                }
            };
            let count = selected.len();
            for (k, src) in selected.clone().enumerate() {
                *w.add(k) = values[src];
            }
            if let Some(v) = vectors.as_ref() {
                let mut zv = mat_mut(z, nn, count, ldz);
                for (col, src) in selected.enumerate() {
                    let vc = v.col(src);
                    zv.rb_mut().col_mut(col).copy_from(vc);
                    let first = (0..nn).find(|&i| vc[i] != 0.0).unwrap_or(0);
                    let last = (0..nn).rfind(|&i| vc[i] != 0.0).unwrap_or(nn - 1);
                    *isuppz.add(2 * col) = first as c_int + 1;
                    *isuppz.add(2 * col + 1) = last as c_int + 1;
                }
            }
            *m = count as c_int;
            0
        })
    }
}
