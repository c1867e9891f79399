//! The LAPACK routines against faer-independent checks: reconstructions,
//! orthogonality, residuals, invariants and a Jacobi eigenvalue reference,
//! on random inputs with padded leading dimensions and NaN in everything a
//! routine must not read.

// Index loops read more clearly than iterator chains in matrix code.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

mod common;

use std::ffi::c_int;
use std::ptr;

use common::*;
use lapack_faer::{dgesdd_, dgesv_, dgesvd_, dpotrf_, dpotrs_, dsyevr_};
use proptest::prelude::*;

// ---------------------------------------------------------------------
// Thin wrappers with the argument patterns clarabel uses.
// ---------------------------------------------------------------------

fn potrf(uplo: u8, a: &mut Dense) -> c_int {
    let mut info = 0;
    unsafe {
        dpotrf_(
            &ch(uplo),
            &(a.rows as c_int),
            a.mut_ptr(),
            &a.ld(),
            &mut info,
        )
    };
    info
}

fn potrs(uplo: u8, a: &Dense, b: &mut Dense) -> c_int {
    let mut info = 0;
    unsafe {
        dpotrs_(
            &ch(uplo),
            &(a.rows as c_int),
            &(b.cols as c_int),
            a.ptr(),
            &a.ld(),
            b.mut_ptr(),
            &b.ld(),
            &mut info,
        )
    };
    info
}

struct Eig {
    info: c_int,
    m: usize,
    w: Vec<f64>,
    isuppz: Vec<c_int>,
}

/// `dsyevr` with clarabel's two-call pattern: a workspace query with
/// one-element `work`/`iwork`, then the real call with the returned sizes.
fn syevr(
    jobz: u8,
    range: u8,
    uplo: u8,
    a: &mut Dense,
    vl: f64,
    vu: f64,
    il: c_int,
    iu: c_int,
    z: &mut Dense,
) -> Eig {
    let n = a.rows as c_int;
    let mut m = -1;
    let mut w = vec![f64::NAN; a.rows];
    let mut isuppz = vec![-7; 2 * a.rows.max(1)];
    let mut work = vec![1.0];
    let mut iwork = vec![1];
    let mut info = 0;
    let (mut lwork, mut liwork) = (-1, -1);
    for pass in 0..2 {
        unsafe {
            dsyevr_(
                &ch(jobz),
                &ch(range),
                &ch(uplo),
                &n,
                a.mut_ptr(),
                &a.ld(),
                &vl,
                &vu,
                &il,
                &iu,
                &-1.0,
                &mut m,
                w.as_mut_ptr(),
                z.mut_ptr(),
                &z.ld(),
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &lwork,
                iwork.as_mut_ptr(),
                &liwork,
                &mut info,
            );
        }
        if info != 0 {
            break;
        }
        if pass == 0 {
            lwork = work[0] as c_int;
            liwork = iwork[0];
            assert_eq!(lwork, (26 * n).max(1), "lwork query");
            assert_eq!(liwork, (10 * n).max(1), "liwork query");
            work.resize(lwork as usize, 0.0);
            iwork.resize(liwork as usize, 0);
        }
    }
    Eig {
        info,
        m: m.max(0) as usize,
        w,
        isuppz,
    }
}

/// `dgesdd`/`dgesvd` with clarabel's two-call pattern (query, then call).
fn svd(driver: Driver, a: &mut Dense, u: &mut Dense, vt: &mut Dense) -> (c_int, Vec<f64>) {
    let (m, n) = (a.rows as c_int, a.cols as c_int);
    let mut s = vec![f64::NAN; a.rows.min(a.cols)];
    let mut work = vec![1.0];
    let mut iwork = vec![0; 8 * a.rows.min(a.cols)];
    let mut lwork = -1;
    let mut info = 0;
    for pass in 0..2 {
        unsafe {
            match driver {
                Driver::Sdd(jobz) => dgesdd_(
                    &ch(jobz),
                    &m,
                    &n,
                    a.mut_ptr(),
                    &a.ld(),
                    s.as_mut_ptr(),
                    u.mut_ptr(),
                    &u.ld(),
                    vt.mut_ptr(),
                    &vt.ld(),
                    work.as_mut_ptr(),
                    &lwork,
                    iwork.as_mut_ptr(),
                    &mut info,
                ),
                Driver::Svd(ju, jv) => dgesvd_(
                    &ch(ju),
                    &ch(jv),
                    &m,
                    &n,
                    a.mut_ptr(),
                    &a.ld(),
                    s.as_mut_ptr(),
                    u.mut_ptr(),
                    &u.ld(),
                    vt.mut_ptr(),
                    &vt.ld(),
                    work.as_mut_ptr(),
                    &lwork,
                    &mut info,
                ),
            }
        }
        if info != 0 {
            break;
        }
        if pass == 0 {
            lwork = work[0] as c_int;
            assert!(lwork >= 1);
            work.resize(lwork as usize, 0.0);
        }
    }
    (info, s)
}

#[derive(Clone, Copy, Debug)]
enum Driver {
    Sdd(u8),
    Svd(u8, u8),
}

fn gesv(a: &mut Dense, b: &mut Dense) -> (c_int, Vec<c_int>) {
    let mut ipiv = vec![0; a.rows];
    let mut info = 0;
    unsafe {
        dgesv_(
            &(a.rows as c_int),
            &(b.cols as c_int),
            a.mut_ptr(),
            &a.ld(),
            ipiv.as_mut_ptr(),
            b.mut_ptr(),
            &b.ld(),
            &mut info,
        )
    };
    (info, ipiv)
}

// ---------------------------------------------------------------------
// Reference computations.
// ---------------------------------------------------------------------

/// Textbook Cholesky: the 0-based index of the first pivot `<= 0` (or
/// `None`), and the smallest |pivot| seen up to there.
fn reference_cholesky_failure(s: &Rows) -> (Option<usize>, f64) {
    let n = s.len();
    let mut l = vec![vec![0.0; n]; n];
    let mut smallest = f64::INFINITY;
    for j in 0..n {
        let d = s[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        smallest = smallest.min(d.abs());
        if d <= 0.0 {
            return (Some(j), smallest);
        }
        l[j][j] = d.sqrt();
        for i in j + 1..n {
            l[i][j] = (s[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
        }
    }
    (None, smallest)
}

/// The `uplo` triangle of `a` as a full triangular matrix (zeros elsewhere).
fn triangle(a: &Dense, uplo: u8) -> Rows {
    let n = a.rows;
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if (uplo == b'U' && i <= j) || (uplo == b'L' && i >= j) {
                        a.get(i, j)
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

fn other_triangle_is_nan(a: &Dense, uplo: u8) -> bool {
    let n = a.rows;
    (0..n).all(|i| {
        (0..n).all(|j| {
            let inside = if uplo == b'U' { i <= j } else { i >= j };
            inside || a.get(i, j).is_nan()
        })
    })
}

fn columns(a: &Dense, cols: usize) -> Rows {
    (0..a.rows)
        .map(|i| (0..cols).map(|j| a.get(i, j)).collect())
        .collect()
}

fn rows_of(a: &Dense, rows: usize) -> Rows {
    (0..rows)
        .map(|i| (0..a.cols).map(|j| a.get(i, j)).collect())
        .collect()
}

fn gram(q: &Rows) -> Rows {
    let qt = transpose(q);
    let (m, k) = (q.len(), q.first().map_or(0, Vec::len));
    matmul(&qt, q, k, m, k)
}

fn scale_tol(a: &Rows) -> f64 {
    let n = a.len().max(a.first().map_or(0, Vec::len)) as f64;
    1e-13 * n * (1.0 + max_abs(a))
}

// ---------------------------------------------------------------------
// dpotrf / dpotrs
// ---------------------------------------------------------------------

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn potrf_factor_reconstructs(
        (ul, s, pad) in (uplo(), 0..=12usize).prop_flat_map(|(ul, n)| (Just(ul), spd(n), 0..=3usize))
    ) {
        let u = upper(ul);
        let mut a = store_triangle(&s, u, pad);
        prop_assert_eq!(potrf(ul, &mut a), 0);
        prop_assert!(other_triangle_is_nan(&a, u), "potrf wrote outside its triangle");
        prop_assert!(a.padding_intact());
        let f = triangle(&a, u);
        let n = s.len();
        for i in 0..n {
            prop_assert!(f[i][i] > 0.0);
        }
        // A = L Lᵀ or A = Uᵀ U.
        let rebuilt = if u == b'L' {
            matmul(&f, &transpose(&f), n, n, n)
        } else {
            matmul(&transpose(&f), &f, n, n, n)
        };
        prop_assert!(max_abs_diff(&rebuilt, &s) <= scale_tol(&s));
    }

    #[test]
    fn potrf_reports_first_non_positive_leading_minor(
        (ul, s, shift, pad) in (uplo(), 1..=12usize)
            .prop_flat_map(|(ul, n)| (Just(ul), symmetric(n), -1.0..4.0f64, 0..=3usize))
    ) {
        let u = upper(ul);
        let n = s.len();
        let s: Rows = (0..n).map(|i| (0..n).map(|j| s[i][j] + if i == j { shift } else { 0.0 }).collect()).collect();
        let (fail, smallest) = reference_cholesky_failure(&s);
        // Skip the rare cases where rounding could decide.
        prop_assume!(smallest > 1e-8);
        let mut a = store_triangle(&s, u, pad);
        let info = potrf(ul, &mut a);
        prop_assert_eq!(info, fail.map_or(0, |k| k as c_int + 1));
        prop_assert!(other_triangle_is_nan(&a, u));
        prop_assert!(a.padding_intact());
    }

    #[test]
    fn potrs_solves(
        (ul, s, pad, b) in (uplo(), 1..=12usize, 0..=4usize)
            .prop_flat_map(|(ul, n, nrhs)| (Just(ul), spd(n), 0..=3usize, dense(n, nrhs)))
    ) {
        let u = upper(ul);
        let n = s.len();
        let mut a = store_triangle(&s, u, pad);
        prop_assert_eq!(potrf(ul, &mut a), 0);
        let mut x = b.clone();
        prop_assert_eq!(potrs(ul, &a, &mut x), 0);
        prop_assert!(x.padding_intact());
        let ax = matmul(&s, &x.to_rows(), n, n, b.cols);
        prop_assert!(max_abs_diff(&ax, &b.to_rows()) <= 1e-12 * (1.0 + max_abs(&s)) * n as f64);
    }
}

#[test]
fn potrf_at_a_size_past_faers_blocking_reports_the_right_minor() {
    // diag(1..n) plus a small symmetric coupling, with pivot 100 made
    // negative: info must be 101 (1-based), also past faer's block size.
    let n = 150;
    let s: Rows = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        if i == 100 { -5.0 } else { 1.0 + i as f64 }
                    } else {
                        0.01 / (1.0 + (i as f64 - j as f64).abs())
                    }
                })
                .collect()
        })
        .collect();
    for ul in [b'U', b'L'] {
        let mut a = store_triangle(&s, ul, 2);
        assert_eq!(potrf(ul, &mut a), 101);
        assert!(other_triangle_is_nan(&a, ul));
    }
    // Without the defect the factor reconstructs.
    let mut s2 = s.clone();
    s2[100][100] = 101.0;
    let mut a = store_triangle(&s2, b'L', 1);
    assert_eq!(potrf(b'L', &mut a), 0);
    let l = triangle(&a, b'L');
    let rebuilt = matmul(&l, &transpose(&l), n, n, n);
    assert!(max_abs_diff(&rebuilt, &s2) <= 1e-11);
}

#[test]
fn potrf_nan_is_not_positive_definite() {
    let s = vec![
        vec![4.0, 1.0, 0.0],
        vec![1.0, f64::NAN, 0.0],
        vec![0.0, 0.0, 2.0],
    ];
    let mut a = store_triangle(&s, b'L', 0);
    assert_eq!(potrf(b'L', &mut a), 2);
}

/// clarabel's CholeskyEngine: 'L' factor of the copied upper triangle, then
/// potrs with 'L' (its 4x4 unit test data).
#[test]
fn cholesky_clarabel_pattern() {
    let s = [
        [10.0, 2.0, 3.0, 1.0],
        [2.0, 8.0, 0.0, 3.0],
        [3.0, 0.0, 6.0, 2.0],
        [1.0, 3.0, 2.0, 9.0],
    ];
    let mut l = Dense::from_fn(4, 4, 0, |i, j| if i >= j { s[i][j] } else { 0.0 });
    assert_eq!(potrf(b'L', &mut l), 0);
    let mut b = Dense::from_values(4, 2, 0, &[27.0, 30.0, 29.0, 49.0, 31.0, 34.0, 16.0, 31.0]);
    assert_eq!(potrs(b'L', &l, &mut b), 0);
    let x = [1.0, 2.0, 3.0, 4.0, 2.0, 3.0, 1.0, 2.0];
    for (got, want) in b.data.iter().zip(x) {
        assert!((got - want).abs() <= 1e-12);
    }
}

// ---------------------------------------------------------------------
// dsyevr
// ---------------------------------------------------------------------

/// Checks an eigendecomposition of the symmetric `s`: ascending values
/// agreeing with the Jacobi reference and the trace / Frobenius
/// invariants, and (if `z` holds vectors) `S V = V diag(w)`, `VᵀV = I`.
fn check_eig(s: &Rows, e: &Eig, z: Option<&Dense>) {
    let n = s.len();
    let tol = scale_tol(s) * 10.0;
    assert_eq!(e.info, 0);
    assert_eq!(e.m, n);
    let w = &e.w[..n];
    assert!(w.windows(2).all(|p| p[0] <= p[1]), "not ascending: {w:?}");
    let reference = jacobi_eigenvalues(s);
    for (a, b) in w.iter().zip(&reference) {
        assert!((a - b).abs() <= tol, "eigenvalue {a} vs Jacobi {b}");
    }
    let trace: f64 = (0..n).map(|i| s[i][i]).sum();
    let frob: f64 = s.iter().flatten().map(|x| x * x).sum();
    assert!((w.iter().sum::<f64>() - trace).abs() <= tol);
    assert!((w.iter().map(|x| x * x).sum::<f64>() - frob).abs() <= tol * (1.0 + frob));
    if let Some(z) = z {
        assert!(z.padding_intact());
        let v = columns(z, n);
        let sv = matmul(s, &v, n, n, n);
        let vw: Rows = v
            .iter()
            .map(|r| r.iter().zip(w).map(|(x, l)| x * l).collect())
            .collect();
        assert!(max_abs_diff(&sv, &vw) <= tol, "residual S V - V diag(w)");
        assert!(
            max_abs_diff(&gram(&v), &identity(n)) <= 1e-13 * n as f64 * 10.0,
            "VᵀV != I"
        );
        for (col, supp) in e.isuppz[..2 * n].chunks(2).enumerate() {
            let (first, last) = (supp[0] as usize, supp[1] as usize);
            assert!(1 <= first && first <= last && last <= n);
            assert!((0..n).all(|i| (first - 1..last).contains(&i) || v[i][col] == 0.0));
        }
    }
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn syevr_all_eigenpairs(
        (jobz, ul, s, pad, zpad) in (prop_oneof![Just(b'N'), Just(b'V'), Just(b'v')], uplo(), 1..=12usize)
            .prop_flat_map(|(j, ul, n)| (Just(j), Just(ul), symmetric(n), 0..=3usize, 0..=3usize))
    ) {
        let n = s.len();
        let wantz = upper(jobz) == b'V';
        let mut a = store_triangle(&s, upper(ul), pad);
        let mut z = if wantz { Dense::filled(n, n, zpad, f64::NAN) } else { Dense::filled(1, 1, 0, f64::NAN) };
        let e = syevr(jobz, b'A', ul, &mut a, 0.0, 0.0, 0, 0, &mut z);
        check_eig(&s, &e, wantz.then_some(&z));
        if !wantz {
            prop_assert!(z.data[0].is_nan(), "Z referenced although jobz = 'N'");
        }
    }

    #[test]
    fn syevr_index_and_value_ranges_select_from_the_full_spectrum(
        (s, ul, i1, i2, t1, t2) in (1..=10usize).prop_flat_map(|n| {
            (symmetric(n), uplo(), 1..=n, 1..=n, -4.0..4.0f64, -4.0..4.0f64)
        })
    ) {
        let n = s.len();
        let mut a = store_triangle(&s, upper(ul), 1);
        let mut z = Dense::filled(n, n, 1, f64::NAN);
        let all = syevr(b'V', b'A', ul, &mut a, 0.0, 0.0, 0, 0, &mut z);
        prop_assert_eq!(all.info, 0);

        let (il, iu) = (i1.min(i2), i1.max(i2));
        let mut zi = Dense::filled(n, n, 2, f64::NAN);
        let e = syevr(b'V', b'I', ul, &mut a, 0.0, 0.0, il as c_int, iu as c_int, &mut zi);
        prop_assert_eq!(e.info, 0);
        prop_assert_eq!(e.m, iu - il + 1);
        prop_assert_eq!(&e.w[..e.m], &all.w[il - 1..iu]);
        let v = columns(&zi, e.m);
        let sv = matmul(&s, &v, n, n, e.m);
        for (k, &l) in e.w[..e.m].iter().enumerate() {
            for i in 0..n {
                prop_assert!((sv[i][k] - l * v[i][k]).abs() <= 1e-12 * n as f64 * 10.0);
            }
        }
        prop_assert!(zi.padding_intact());

        let (vl, vu) = (t1.min(t2), t1.max(t2) + 1e-3);
        let mut zv = Dense::filled(n, n, 0, f64::NAN);
        let e = syevr(b'N', b'V', ul, &mut a, vl, vu, 0, 0, &mut zv);
        prop_assert_eq!(e.info, 0);
        let want: Vec<f64> = all.w.iter().copied().filter(|&x| vl < x && x <= vu).collect();
        prop_assert_eq!(&e.w[..e.m], &want[..]);
    }
}

#[test]
fn syevr_known_spectrum_with_repeated_eigenvalues() {
    let q = householder(&[1.0, -2.0, 0.5, 3.0, 1.0, -1.0]);
    let lambda = [2.0, -1.0, 2.0, 5.0, -1.0, 0.0];
    let s = with_spectrum(&q, &lambda);
    for ul in [b'U', b'L'] {
        let mut a = store_triangle(&s, ul, 1);
        let mut z = Dense::filled(6, 6, 2, f64::NAN);
        let e = syevr(b'V', b'A', ul, &mut a, 0.0, 0.0, 0, 0, &mut z);
        check_eig(&s, &e, Some(&z));
        for (got, want) in e.w.iter().zip([-1.0, -1.0, 0.0, 2.0, 2.0, 5.0]) {
            assert!((got - want).abs() <= 1e-13);
        }
    }
}

/// clarabel's EigEngine unit test matrix (eigenvalues -1, -1, 8, 9).
#[test]
fn syevr_clarabel_pattern() {
    let s = vec![
        vec![3.0, 2.0, 4.0, 0.0],
        vec![2.0, 0.0, 2.0, 0.0],
        vec![4.0, 2.0, 3.0, 0.0],
        vec![0.0, 0.0, 0.0, 9.0],
    ];
    // clarabel passes the full matrix with uplo = 'U', lda = ldz = n.
    let mut a = Dense::from_fn(4, 4, 0, |i, j| s[i][j]);
    let mut fake = Dense::filled(1, 1, 0, 0.0);
    let e = syevr(b'N', b'A', b'U', &mut a, 0.0, 0.0, 0, 0, &mut fake);
    for (got, want) in e.w.iter().zip([-1.0, -1.0, 8.0, 9.0]) {
        assert!((got - want).abs() <= 1e-12);
    }
    let mut z = Dense::filled(4, 4, 0, 0.0);
    let e = syevr(b'V', b'A', b'U', &mut a, 0.0, 0.0, 0, 0, &mut z);
    check_eig(&s, &e, Some(&z));
}

#[test]
fn syevr_at_a_size_past_faers_divide_and_conquer_threshold() {
    let n = 150;
    let s: Rows = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let (a, b) = (i.min(j) as f64, i.max(j) as f64);
                    ((a * 0.37 + b * 1.3).sin() + if i == j { a * 0.01 } else { 0.0 }) / 3.0
                })
                .collect()
        })
        .collect();
    let mut a = store_triangle(&s, b'L', 3);
    let mut z = Dense::filled(n, n, 1, f64::NAN);
    let e = syevr(b'V', b'A', b'L', &mut a, 0.0, 0.0, 0, 0, &mut z);
    check_eig(&s, &e, Some(&z));
}

#[test]
fn syevr_non_finite_input_gives_nan_eigenvalues() {
    let s = vec![vec![1.0, f64::NAN], vec![f64::NAN, 2.0]];
    let mut a = store_triangle(&s, b'U', 0);
    let mut z = Dense::filled(2, 2, 0, 0.0);
    let e = syevr(b'V', b'A', b'U', &mut a, 0.0, 0.0, 0, 0, &mut z);
    assert_eq!(e.info, 0);
    assert_eq!(e.m, 2);
    assert!(e.w.iter().all(|x| x.is_nan()));
    assert!(z.data.iter().all(|x| x.is_nan()));
}

// ---------------------------------------------------------------------
// dgesdd / dgesvd
// ---------------------------------------------------------------------

/// What a driver left where: the available columns of U and rows of Vᵀ.
fn svd_factors(driver: Driver, a: &Dense, u: &Dense, vt: &Dense) -> (Option<Rows>, Option<Rows>) {
    let (m, n) = (a.rows, a.cols);
    let k = m.min(n);
    match driver {
        Driver::Sdd(j) => match upper(j) {
            b'N' => (None, None),
            b'S' => (Some(columns(u, k)), Some(rows_of(vt, k))),
            b'A' => (Some(columns(u, m)), Some(rows_of(vt, n))),
            _ if m >= n => (Some(columns(a, k)), Some(rows_of(vt, n))),
            _ => (Some(columns(u, m)), Some(rows_of(a, k))),
        },
        Driver::Svd(ju, jv) => {
            let uu = match upper(ju) {
                b'A' => Some(columns(u, m)),
                b'S' => Some(columns(u, k)),
                b'O' => Some(columns(a, k)),
                _ => None,
            };
            let vv = match upper(jv) {
                b'A' => Some(rows_of(vt, n)),
                b'S' => Some(rows_of(vt, k)),
                b'O' => Some(rows_of(a, k)),
                _ => None,
            };
            (uu, vv)
        }
    }
}

fn u_shape(driver: Driver, m: usize, n: usize) -> (usize, usize) {
    let k = m.min(n);
    match driver {
        Driver::Sdd(b'S') => (m, k),
        Driver::Sdd(b'A') => (m, m),
        Driver::Sdd(b'O') if m < n => (m, m),
        Driver::Svd(b'A', _) => (m, m),
        Driver::Svd(b'S', _) => (m, k),
        _ => (1, 1),
    }
}

fn vt_shape(driver: Driver, m: usize, n: usize) -> (usize, usize) {
    let k = m.min(n);
    match driver {
        Driver::Sdd(b'S') => (k, n),
        Driver::Sdd(b'A') => (n, n),
        Driver::Sdd(b'O') if m >= n => (n, n),
        Driver::Svd(_, b'A') => (n, n),
        Driver::Svd(_, b'S') => (k, n),
        _ => (1, 1),
    }
}

/// Runs a driver on `a0` and checks everything it returned.
fn check_svd(driver: Driver, a0: &Dense, upad: usize, vpad: usize) {
    let (m, n) = (a0.rows, a0.cols);
    let k = m.min(n);
    let (ur, uc) = u_shape(driver, m, n);
    let (vr, vc) = vt_shape(driver, m, n);
    let mut a = a0.clone();
    let mut u = Dense::filled(ur, uc, upad, f64::NAN);
    let mut vt = Dense::filled(vr, vc, vpad, f64::NAN);
    let (info, s) = svd(driver, &mut a, &mut u, &mut vt);
    assert_eq!(info, 0, "{driver:?}");
    assert!(a.padding_intact() && u.padding_intact() && vt.padding_intact());

    let ar = a0.to_rows();
    let tol = scale_tol(&ar) * 10.0;
    // Singular values: nonnegative, nonincreasing, squares = eigenvalues of
    // the smaller Gram matrix (Jacobi reference).
    assert!(s.iter().all(|&x| x >= 0.0), "{s:?}");
    assert!(s.windows(2).all(|p| p[0] >= p[1]), "{s:?}");
    let g = if m >= n {
        gram(&ar)
    } else {
        gram(&transpose(&ar))
    };
    let mut reference = jacobi_eigenvalues(&g);
    reference.reverse();
    for (x, r) in s.iter().zip(&reference) {
        assert!(
            (x * x - r.max(0.0)).abs() <= tol * (1.0 + max_abs(&g)),
            "σ² {} vs {r}",
            x * x
        );
    }

    let (uu, vv) = svd_factors(driver, &a, &u, &vt);
    if let Some(uu) = &uu {
        let c = uu[0].len();
        assert!(max_abs_diff(&gram(uu), &identity(c)) <= tol, "UᵀU != I");
        // ‖Aᵀ u_i‖ = σ_i
        let atu = matmul(&transpose(&ar), uu, n, m, c);
        for (i, &si) in s.iter().enumerate() {
            let norm = (0..n).map(|r| atu[r][i] * atu[r][i]).sum::<f64>().sqrt();
            assert!((norm - si).abs() <= tol);
        }
    }
    if let Some(vv) = &vv {
        let r = vv.len();
        assert!(
            max_abs_diff(&gram(&transpose(vv)), &identity(r)) <= tol,
            "VᵀV != I"
        );
        let av = matmul(&ar, &transpose(vv), m, n, r);
        for (i, &si) in s.iter().enumerate() {
            let norm = (0..m)
                .map(|row| av[row][i] * av[row][i])
                .sum::<f64>()
                .sqrt();
            assert!((norm - si).abs() <= tol);
        }
    }
    if let (Some(uu), Some(vv)) = (&uu, &vv) {
        // A = U[:, :k] Σ Vᵀ[:k, :]
        let us: Rows = uu
            .iter()
            .map(|row| (0..k).map(|j| row[j] * s[j]).collect())
            .collect();
        let rebuilt = matmul(&us, &vv[..k].to_vec(), m, k, n);
        assert!(max_abs_diff(&rebuilt, &ar) <= tol, "U Σ Vᵀ != A");
    }
}

fn sdd_job() -> impl Strategy<Value = Driver> {
    prop_oneof![Just(b'N'), Just(b'S'), Just(b'A'), Just(b'O')].prop_map(Driver::Sdd)
}

fn svd_jobs() -> impl Strategy<Value = Driver> {
    let j = || prop_oneof![Just(b'N'), Just(b'S'), Just(b'A'), Just(b'O')];
    (j(), j())
        .prop_filter("jobu and jobvt cannot both be 'O'", |(u, v)| {
            !(*u == b'O' && *v == b'O')
        })
        .prop_map(|(u, v)| Driver::Svd(u, v))
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn gesdd_decomposes(
        (driver, a, upad, vpad) in (sdd_job(), 1..=10usize, 1..=10usize)
            .prop_flat_map(|(d, m, n)| (Just(d), dense(m, n), 0..=2usize, 0..=2usize))
    ) {
        check_svd(driver, &a, upad, vpad);
    }

    #[test]
    fn gesvd_decomposes(
        (driver, a, upad, vpad) in (svd_jobs(), 1..=10usize, 1..=10usize)
            .prop_flat_map(|(d, m, n)| (Just(d), dense(m, n), 0..=2usize, 0..=2usize))
    ) {
        check_svd(driver, &a, upad, vpad);
    }
}

#[test]
fn svd_rank_deficient_and_exact_cases() {
    // Rank 1: a single nonzero singular value.
    let a = Dense::from_fn(5, 3, 1, |i, j| (i as f64 + 1.0) * (j as f64 - 1.5));
    for d in [
        Driver::Sdd(b'S'),
        Driver::Sdd(b'A'),
        Driver::Svd(b'S', b'S'),
    ] {
        check_svd(d, &a, 0, 1);
    }
    // Diagonal with known singular values, including a zero and a sign.
    let a = Dense::from_fn(4, 6, 0, |i, j| {
        if i == j {
            [3.0, -5.0, 0.0, 1.0][i]
        } else {
            0.0
        }
    });
    let mut u = Dense::filled(4, 4, 0, 0.0);
    let mut vt = Dense::filled(4, 6, 0, 0.0);
    let (info, s) = svd(Driver::Sdd(b'S'), &mut a.clone(), &mut u, &mut vt);
    assert_eq!(info, 0);
    for (got, want) in s.iter().zip([5.0, 3.0, 1.0, 0.0]) {
        assert!((got - want).abs() <= 1e-14);
    }
    check_svd(Driver::Svd(b'A', b'O'), &a, 0, 0);
}

/// clarabel's SVDEngine: gesdd 'S' on a square matrix, ldvt = min(m, n).
#[test]
fn svd_clarabel_pattern() {
    let a = Dense::from_fn(5, 5, 0, |i, j| ((i * 5 + j) as f64).sin());
    check_svd(Driver::Sdd(b'S'), &a, 0, 0);
    check_svd(Driver::Svd(b'S', b'S'), &a, 0, 0);
}

#[test]
fn svd_at_sizes_past_faers_thresholds() {
    let a = Dense::from_fn(150, 135, 1, |i, j| {
        ((i as f64) * 0.31 - (j as f64) * 0.17).cos() + if i == j { 0.5 } else { 0.0 }
    });
    check_svd(Driver::Sdd(b'S'), &a, 1, 0);
    let wide = Dense::from_fn(20, 90, 0, |i, j| ((i * 3 + j * 7) % 11) as f64 - 5.0);
    check_svd(Driver::Sdd(b'A'), &wide, 0, 0);
    check_svd(Driver::Svd(b'O', b'S'), &wide, 0, 0);
}

#[test]
fn svd_non_finite_input() {
    let a = Dense::from_values(2, 2, 0, &[1.0, f64::INFINITY, 0.0, 1.0]);
    let mut u = Dense::filled(2, 2, 0, 0.0);
    let mut vt = Dense::filled(2, 2, 0, 0.0);
    let (info, _) = svd(Driver::Sdd(b'S'), &mut a.clone(), &mut u, &mut vt);
    assert_eq!(info, -4);
    let (info, s) = svd(Driver::Svd(b'S', b'S'), &mut a.clone(), &mut u, &mut vt);
    assert_eq!(info, 0);
    assert!(s.iter().all(|x| x.is_nan()));
    assert!(u.data.iter().chain(&vt.data).all(|x| x.is_nan()));
}

// ---------------------------------------------------------------------
// dgesv
// ---------------------------------------------------------------------

/// Applies LAPACK's interchanges to the rows of `a`: `P A`.
fn permute(a: &Rows, ipiv: &[c_int]) -> Rows {
    let mut p = a.clone();
    for (i, &q) in ipiv.iter().enumerate() {
        p.swap(i, q as usize - 1);
    }
    p
}

/// Splits LAPACK's packed LU into unit lower L and upper U.
fn unpack_lu(f: &Dense) -> (Rows, Rows) {
    let n = f.rows;
    let l = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        1.0
                    } else if i > j {
                        f.get(i, j)
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let u = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| if i <= j { f.get(i, j) } else { 0.0 })
                .collect()
        })
        .collect();
    (l, u)
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// `P A = L U` from the returned factors, with valid pivots and |L| <= 1.
fn check_lu(a0: &Rows, f: &Dense, ipiv: &[c_int]) {
    let n = a0.len();
    for (i, &p) in ipiv.iter().enumerate() {
        assert!(
            (i as c_int + 1..=n as c_int).contains(&p),
            "ipiv[{i}] = {p}"
        );
    }
    let (l, u) = unpack_lu(f);
    assert!(
        l.iter().flatten().all(|x| x.abs() <= 1.0),
        "partial pivoting bounds L"
    );
    let lu = matmul(&l, &u, n, n, n);
    assert!(
        max_abs_diff(&permute(a0, ipiv), &lu) <= scale_tol(a0) * 10.0,
        "P A != L U"
    );
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn gesv_factors_and_solves(
        (a0, b0) in (1..=12usize, 0..=3usize).prop_flat_map(|(n, nrhs)| (dense(n, n), dense(n, nrhs)))
    ) {
        let n = a0.rows;
        let mut a = a0.clone();
        let mut x = b0.clone();
        let (info, ipiv) = gesv(&mut a, &mut x);
        prop_assume!(info == 0); // singular with probability 0
        prop_assert!(a.padding_intact() && x.padding_intact());
        let ar = a0.to_rows();
        check_lu(&ar, &a, &ipiv);
        let ax = matmul(&ar, &x.to_rows(), n, n, x.cols);
        let bound = 1e-12 * n as f64 * (max_abs(&ar) * max_abs(&x.to_rows()) * n as f64 + max_abs(&b0.to_rows()));
        prop_assert!(max_abs_diff(&ax, &b0.to_rows()) <= bound);
    }

    #[test]
    fn gesv_reports_exactly_zero_pivot(
        (a0, p, b0) in (2..=12usize).prop_flat_map(|n| (dense(n, n), 0..n, dense(n, 2)))
    ) {
        // A zero column p makes U(p,p) exactly zero (earlier pivots are
        // nonzero with probability 1).
        let n = a0.rows;
        let mut a0 = a0;
        for i in 0..n {
            a0.set(i, p, 0.0);
        }
        let mut a = a0.clone();
        let mut b = b0.clone();
        let (info, ipiv) = gesv(&mut a, &mut b);
        prop_assert_eq!(info, p as c_int + 1);
        prop_assert_eq!(a.get(p, p), 0.0);
        prop_assert!(a.data.iter().enumerate().all(|(q, x)| x.is_finite() || q % a.ld >= n), "factors not finite");
        prop_assert!(same_bits(&b.data, &b0.data), "B was modified");
        check_lu(&a0.to_rows(), &a, &ipiv);
    }
}

#[test]
fn gesv_exact_small_cases() {
    // clarabel's LU unit test.
    let mut a = Dense::from_fn(3, 3, 0, |i, j| {
        [[3.0, 2.0, 4.0], [2.0, 0.0, 2.0], [4.0, 2.0, 3.0]][i][j]
    });
    let mut b = Dense::from_fn(3, 2, 0, |i, j| {
        [[-5.0, 13.0], [-2.0, 4.0], [-2.0, 9.0]][i][j]
    });
    let (info, _) = gesv(&mut a, &mut b);
    assert_eq!(info, 0);
    for (got, want) in b.data.iter().zip([1.0, 0.0, -2.0, -1.0, 2.0, 3.0]) {
        assert!((got - want).abs() <= 1e-14);
    }
    // Singular by exact cancellation: [[1,2],[2,4]] pivots on 2, leaves 0.
    let mut a = Dense::from_fn(2, 2, 1, |i, j| [[1.0, 2.0], [2.0, 4.0]][i][j]);
    let mut b = Dense::from_values(2, 1, 0, &[1.0, 1.0]);
    let (info, ipiv) = gesv(&mut a, &mut b);
    assert_eq!(info, 2);
    assert_eq!(ipiv, [2, 2]);
    assert_eq!(b.data, [1.0, 1.0]);
    assert_eq!(
        (a.get(0, 0), a.get(1, 0), a.get(0, 1), a.get(1, 1)),
        (2.0, 0.5, 4.0, 0.0)
    );
}

#[test]
fn gesv_at_sizes_past_faers_recursion_threshold() {
    let n = 60;
    let f = |i: usize, j: usize| {
        ((i * 17 + j * 29) % 23) as f64 / 7.0 - 1.5 + if i == j { 0.1 } else { 0.0 }
    };
    let a0 = Dense::from_fn(n, n, 2, f);
    let b0 = Dense::from_fn(n, 3, 1, |i, j| (i + j) as f64);
    let (mut a, mut x) = (a0.clone(), b0.clone());
    let (info, ipiv) = gesv(&mut a, &mut x);
    assert_eq!(info, 0);
    check_lu(&a0.to_rows(), &a, &ipiv);
    let ax = matmul(&a0.to_rows(), &x.to_rows(), n, n, 3);
    assert!(max_abs_diff(&ax, &b0.to_rows()) <= 1e-9);

    // The same with column 40 zeroed: info 41, factors still P A = L U.
    let mut s0 = a0.clone();
    for i in 0..n {
        s0.set(i, 40, 0.0);
    }
    let (mut a, mut x) = (s0.clone(), b0.clone());
    let (info, ipiv) = gesv(&mut a, &mut x);
    assert_eq!(info, 41);
    assert!(same_bits(&x.data, &b0.data), "B was modified");
    check_lu(&s0.to_rows(), &a, &ipiv);
}

// ---------------------------------------------------------------------
// Arguments, workspace queries, quick returns.
// ---------------------------------------------------------------------

#[test]
fn workspace_queries_return_lapack_minimums() {
    let mut work = [0.0];
    let mut iwork = [0];
    let mut info = 7;
    let mut m = 0;
    let dummy = &mut [0.0f64; 4];
    let mut isuppz = [0; 2];
    // dsyevr: a query in either workspace answers both.
    for (lw, liw) in [(-1, -1), (-1, 1000), (1000, -1)] {
        unsafe {
            dsyevr_(
                &ch(b'V'),
                &ch(b'A'),
                &ch(b'U'),
                &5,
                dummy.as_mut_ptr(),
                &5,
                &0.0,
                &0.0,
                &0,
                &0,
                &0.0,
                &mut m,
                dummy.as_mut_ptr(),
                dummy.as_mut_ptr(),
                &5,
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &lw,
                iwork.as_mut_ptr(),
                &liw,
                &mut info,
            );
        }
        assert_eq!((info, work[0], iwork[0]), (0, 130.0, 50));
    }
    // Too small workspaces are rejected like LAPACK.
    let mut w = vec![0.0; 130];
    let mut iw = vec![0; 50];
    unsafe {
        dsyevr_(
            &ch(b'N'),
            &ch(b'A'),
            &ch(b'U'),
            &5,
            w.as_mut_ptr(),
            &5,
            &0.0,
            &0.0,
            &0,
            &0,
            &0.0,
            &mut m,
            w.as_mut_ptr(),
            w.as_mut_ptr(),
            &1,
            isuppz.as_mut_ptr(),
            w.as_mut_ptr(),
            &129,
            iw.as_mut_ptr(),
            &50,
            &mut info,
        );
    }
    assert_eq!(info, -18);
    unsafe {
        dsyevr_(
            &ch(b'N'),
            &ch(b'A'),
            &ch(b'U'),
            &5,
            w.as_mut_ptr(),
            &5,
            &0.0,
            &0.0,
            &0,
            &0,
            &0.0,
            &mut m,
            w.as_mut_ptr(),
            w.as_mut_ptr(),
            &1,
            isuppz.as_mut_ptr(),
            w.as_mut_ptr(),
            &130,
            iw.as_mut_ptr(),
            &49,
            &mut info,
        );
    }
    assert_eq!(info, -20);

    // dgesdd / dgesvd: LAPACK's documented minimums.
    let (mm, nn) = (7, 4); // mn = 4, mx = 7
    let expected_sdd = [
        (b'N', 12 + 28),
        (b'O', 12 + 96),
        (b'S', 64 + 28),
        (b'A', 64 + 24 + 7),
    ];
    for (job, want) in expected_sdd {
        unsafe {
            dgesdd_(
                &ch(job),
                &mm,
                &nn,
                dummy.as_mut_ptr(),
                &7,
                dummy.as_mut_ptr(),
                dummy.as_mut_ptr(),
                &7,
                dummy.as_mut_ptr(),
                &7,
                work.as_mut_ptr(),
                &-1,
                iwork.as_mut_ptr(),
                &mut info,
            );
        }
        assert_eq!((info, work[0]), (0, want as f64), "gesdd {}", job as char);
    }
    unsafe {
        dgesvd_(
            &ch(b'S'),
            &ch(b'S'),
            &mm,
            &nn,
            dummy.as_mut_ptr(),
            &7,
            dummy.as_mut_ptr(),
            dummy.as_mut_ptr(),
            &7,
            dummy.as_mut_ptr(),
            &4,
            work.as_mut_ptr(),
            &-1,
            &mut info,
        );
    }
    assert_eq!((info, work[0]), (0, 20.0));
    // lwork = 0 is never legal.
    unsafe {
        dgesdd_(
            &ch(b'N'),
            &mm,
            &nn,
            dummy.as_mut_ptr(),
            &7,
            dummy.as_mut_ptr(),
            dummy.as_mut_ptr(),
            &1,
            dummy.as_mut_ptr(),
            &1,
            work.as_mut_ptr(),
            &0,
            iwork.as_mut_ptr(),
            &mut info,
        );
    }
    assert_eq!(info, -12);
}

#[test]
fn illegal_arguments_give_negative_info() {
    let mut a = [1.0f64; 64];
    let ap = a.as_mut_ptr();
    let mut work = [0.0; 256];
    let wp = work.as_mut_ptr();
    let mut iwork = [0; 64];
    let iwp = iwork.as_mut_ptr();
    let mut ipiv = [0; 8];
    let mut m = 0;
    let mut info = 0;
    unsafe {
        let mut potrf = |u: u8, n: c_int, lda: c_int| {
            dpotrf_(&ch(u), &n, ap, &lda, &mut info);
            info
        };
        assert_eq!(potrf(b'X', 2, 2), -1);
        assert_eq!(potrf(b'U', -1, 2), -2);
        assert_eq!(potrf(b'L', 3, 2), -4);

        let mut potrs = |u: u8, n: c_int, nrhs: c_int, lda: c_int, ldb: c_int| {
            dpotrs_(&ch(u), &n, &nrhs, ap, &lda, ap, &ldb, &mut info);
            info
        };
        assert_eq!(potrs(b'x', 2, 1, 2, 2), -1);
        assert_eq!(potrs(b'U', -2, 1, 2, 2), -2);
        assert_eq!(potrs(b'U', 2, -1, 2, 2), -3);
        assert_eq!(potrs(b'U', 2, 1, 1, 2), -5);
        assert_eq!(potrs(b'U', 2, 1, 2, 1), -7);

        let mut syevr = |jobz: u8,
                         range: u8,
                         uplo: u8,
                         n: c_int,
                         lda: c_int,
                         vl: f64,
                         vu: f64,
                         il: c_int,
                         iu: c_int,
                         ldz: c_int| {
            dsyevr_(
                &ch(jobz),
                &ch(range),
                &ch(uplo),
                &n,
                ap,
                &lda,
                &vl,
                &vu,
                &il,
                &iu,
                &0.0,
                &mut m,
                wp,
                ap,
                &ldz,
                iwp,
                wp,
                &256,
                iwp,
                &64,
                &mut info,
            );
            info
        };
        assert_eq!(syevr(b'X', b'A', b'U', 2, 2, 0.0, 0.0, 0, 0, 2), -1);
        assert_eq!(syevr(b'N', b'X', b'U', 2, 2, 0.0, 0.0, 0, 0, 2), -2);
        assert_eq!(syevr(b'N', b'A', b'X', 2, 2, 0.0, 0.0, 0, 0, 2), -3);
        assert_eq!(syevr(b'N', b'A', b'U', -1, 2, 0.0, 0.0, 0, 0, 2), -4);
        assert_eq!(syevr(b'N', b'A', b'U', 3, 2, 0.0, 0.0, 0, 0, 3), -6);
        assert_eq!(syevr(b'N', b'V', b'U', 2, 2, 1.0, 1.0, 0, 0, 2), -8);
        assert_eq!(syevr(b'N', b'I', b'U', 2, 2, 0.0, 0.0, 0, 1, 2), -9);
        assert_eq!(syevr(b'N', b'I', b'U', 2, 2, 0.0, 0.0, 2, 1, 2), -10);
        assert_eq!(syevr(b'N', b'I', b'U', 2, 2, 0.0, 0.0, 1, 3, 2), -10);
        assert_eq!(syevr(b'V', b'A', b'U', 3, 3, 0.0, 0.0, 0, 0, 2), -15);
        assert_eq!(syevr(b'N', b'A', b'U', 3, 3, 0.0, 0.0, 0, 0, 0), -15);

        let mut gesdd = |jobz: u8, mm: c_int, n: c_int, lda: c_int, ldu: c_int, ldvt: c_int| {
            dgesdd_(
                &ch(jobz),
                &mm,
                &n,
                ap,
                &lda,
                wp,
                ap,
                &ldu,
                ap,
                &ldvt,
                wp,
                &256,
                iwp,
                &mut info,
            );
            info
        };
        assert_eq!(gesdd(b'X', 2, 2, 2, 2, 2), -1);
        assert_eq!(gesdd(b'S', -1, 2, 2, 2, 2), -2);
        assert_eq!(gesdd(b'S', 2, -1, 2, 2, 2), -3);
        assert_eq!(gesdd(b'S', 3, 2, 2, 3, 2), -5);
        assert_eq!(gesdd(b'S', 3, 2, 3, 2, 2), -8);
        assert_eq!(gesdd(b'A', 2, 3, 2, 2, 2), -10);
        assert_eq!(gesdd(b'O', 3, 2, 3, 1, 1), -10);

        let mut gesvd =
            |ju: u8, jv: u8, mm: c_int, n: c_int, lda: c_int, ldu: c_int, ldvt: c_int| {
                dgesvd_(
                    &ch(ju),
                    &ch(jv),
                    &mm,
                    &n,
                    ap,
                    &lda,
                    wp,
                    ap,
                    &ldu,
                    ap,
                    &ldvt,
                    wp,
                    &256,
                    &mut info,
                );
                info
            };
        assert_eq!(gesvd(b'X', b'N', 2, 2, 2, 2, 2), -1);
        assert_eq!(gesvd(b'N', b'X', 2, 2, 2, 2, 2), -2);
        assert_eq!(gesvd(b'O', b'O', 2, 2, 2, 2, 2), -2);
        assert_eq!(gesvd(b'N', b'N', -1, 2, 2, 2, 2), -3);
        assert_eq!(gesvd(b'N', b'N', 2, -1, 2, 2, 2), -4);
        assert_eq!(gesvd(b'N', b'N', 3, 2, 2, 2, 2), -6);
        assert_eq!(gesvd(b'A', b'N', 3, 2, 3, 2, 2), -9);
        assert_eq!(gesvd(b'N', b'A', 2, 3, 2, 2, 2), -11);

        let mut gesv = |n: c_int, nrhs: c_int, lda: c_int, ldb: c_int| {
            dgesv_(&n, &nrhs, ap, &lda, ipiv.as_mut_ptr(), wp, &ldb, &mut info);
            info
        };
        assert_eq!(gesv(-1, 1, 1, 1), -1);
        assert_eq!(gesv(2, -1, 2, 2), -2);
        assert_eq!(gesv(3, 1, 2, 3), -4);
        assert_eq!(gesv(3, 1, 3, 2), -7);
    }
    // Nothing was computed: A is still all ones.
    assert!(a.iter().all(|&x| x == 1.0));
}

#[test]
fn empty_problems_return_at_once() {
    let zm = ptr::null_mut::<f64>();
    let zi = ptr::null_mut::<c_int>();
    let mut work = [0.0];
    let mut iwork = [0];
    let mut info = 7;
    let mut m = 7;
    unsafe {
        dpotrf_(&ch(b'U'), &0, zm, &1, &mut info);
        assert_eq!(info, 0);
        info = 7;
        dpotrs_(&ch(b'L'), &0, &3, zm, &1, zm, &1, &mut info);
        assert_eq!(info, 0);
        info = 7;
        dsyevr_(
            &ch(b'V'),
            &ch(b'A'),
            &ch(b'L'),
            &0,
            zm,
            &1,
            &0.0,
            &0.0,
            &0,
            &0,
            &0.0,
            &mut m,
            zm,
            zm,
            &1,
            zi,
            work.as_mut_ptr(),
            &1,
            iwork.as_mut_ptr(),
            &1,
            &mut info,
        );
        assert_eq!((info, m), (0, 0));
        info = 7;
        dgesdd_(
            &ch(b'A'),
            &0,
            &3,
            zm,
            &1,
            zm,
            zm,
            &1,
            zm,
            &3,
            work.as_mut_ptr(),
            &1,
            zi,
            &mut info,
        );
        assert_eq!(info, 0);
        info = 7;
        dgesvd_(
            &ch(b'A'),
            &ch(b'A'),
            &4,
            &0,
            zm,
            &4,
            zm,
            zm,
            &4,
            zm,
            &1,
            work.as_mut_ptr(),
            &1,
            &mut info,
        );
        assert_eq!(info, 0);
        info = 7;
        dgesv_(&0, &2, zm, &1, zi, zm, &1, &mut info);
        assert_eq!(info, 0);
    }
    // nrhs = 0 still factors.
    let mut a = Dense::from_fn(2, 2, 0, |i, j| [[0.0, 1.0], [2.0, 3.0]][i][j]);
    let mut b = Dense::filled(2, 0, 0, 0.0);
    let (info, ipiv) = gesv(&mut a, &mut b);
    assert_eq!((info, ipiv), (0, vec![2, 2]));
    assert_eq!(a.data, [2.0, 0.0, 3.0, 1.0]);
}

// ---------------------------------------------------------------------
// Single precision: present for linking, abort when called.
// ---------------------------------------------------------------------

/// Run in a child process by `single_precision_aborts_with_a_message`.
#[test]
#[ignore = "aborts the process on purpose; run by single_precision_aborts_with_a_message"]
fn single_precision_child() {
    let (a, mut c) = ([1.0f32; 4], [0.0f32; 4]);
    unsafe {
        lapack_faer::sgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &2,
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &2,
        );
    }
}

#[test]
fn single_precision_aborts_with_a_message() {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "single_precision_child",
            "--nocapture",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "lapack-faer: single precision sgemm_ is not implemented; safeswitch uses f64 only"
        ),
        "stderr: {stderr}"
    );
}
