//! The BLAS routines against naive triple loops, on random shapes with
//! padded leading dimensions, all flag variants, strided vectors and the
//! `alpha = 0` / `beta = 0` special cases.

// Index loops read more clearly than iterator chains in matrix code.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

mod common;

use std::ffi::c_int;
use std::ptr;

use common::*;
use lapack_faer::{dgemm_, dgemv_, dsymv_, dsyr2k_, dsyrk_};
use proptest::prelude::*;

const TOL: f64 = 1e-12;

fn dims() -> std::ops::RangeInclusive<usize> {
    0..=7
}

fn inc() -> impl Strategy<Value = c_int> {
    prop_oneof![Just(1), Just(2), Just(3), Just(-1), Just(-2), Just(-3)]
}

/// Storage position of logical element `i` of a BLAS vector.
fn at(i: usize, len: usize, inc: c_int) -> usize {
    let step = inc.unsigned_abs() as usize;
    if inc > 0 {
        i * step
    } else {
        (len - 1 - i) * step
    }
}

/// A strided vector: the logical elements, stored with NaN in the gaps.
#[derive(Clone, Debug)]
struct Strided {
    len: usize,
    inc: c_int,
    data: Vec<f64>,
}

impl Strided {
    fn new(values: &[f64], inc: c_int) -> Self {
        let len = values.len();
        let size = if len == 0 {
            0
        } else {
            1 + (len - 1) * inc.unsigned_abs() as usize
        };
        let mut data = vec![f64::NAN; size];
        for (i, &v) in values.iter().enumerate() {
            data[at(i, len, inc)] = v;
        }
        Strided { len, inc, data }
    }

    fn logical(&self) -> Vec<f64> {
        (0..self.len)
            .map(|i| self.data[at(i, self.len, self.inc)])
            .collect()
    }

    /// The gaps between the elements are still NaN.
    fn gaps_intact(&self) -> bool {
        let used: Vec<usize> = (0..self.len).map(|i| at(i, self.len, self.inc)).collect();
        (0..self.data.len()).all(|p| used.contains(&p) || self.data[p].is_nan())
    }
}

fn strided(len: usize) -> impl Strategy<Value = Strided> {
    (proptest::collection::vec(entry(), len), inc()).prop_map(|(v, inc)| Strided::new(&v, inc))
}

fn op(a: &Dense, t: u8) -> Rows {
    if is_trans(t) {
        a.transpose()
    } else {
        a.to_rows()
    }
}

fn assert_close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= TOL * (1.0 + want.abs()),
        "{what}: got {got}, want {want}"
    );
}

#[derive(Debug, Clone)]
struct GemmCase {
    ta: u8,
    tb: u8,
    m: usize,
    n: usize,
    k: usize,
    alpha: f64,
    beta: f64,
    a: Dense,
    b: Dense,
    c: Dense,
}

fn gemm_case() -> impl Strategy<Value = GemmCase> {
    (trans(), trans(), dims(), dims(), dims(), scalar(), scalar()).prop_flat_map(
        |(ta, tb, m, n, k, alpha, beta)| {
            let (ra, ca) = if is_trans(ta) { (k, m) } else { (m, k) };
            let (rb, cb) = if is_trans(tb) { (n, k) } else { (k, n) };
            (dense(ra, ca), dense(rb, cb), dense(m, n)).prop_map(move |(a, b, c)| GemmCase {
                ta,
                tb,
                m,
                n,
                k,
                alpha,
                beta,
                a,
                b,
                c,
            })
        },
    )
}

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn gemm_matches_naive(case in gemm_case()) {
        let GemmCase { ta, tb, m, n, k, alpha, beta, mut a, mut b, mut c } = case;
        if alpha == 0.0 {
            // A and B must not be read.
            a.data.fill(f64::NAN);
            b.data.fill(f64::NAN);
        }
        if beta == 0.0 {
            // C must not be read.
            c = Dense::filled(m, n, c.ld - m.max(1), f64::NAN);
        }
        let c0 = c.to_rows();
        let prod = if alpha == 0.0 { vec![vec![0.0; n]; m] } else { matmul(&op(&a, ta), &op(&b, tb), m, k, n) };
        let (mi, ni, ki) = (m as c_int, n as c_int, k as c_int);
        unsafe {
            dgemm_(&ch(ta), &ch(tb), &mi, &ni, &ki, &alpha, a.ptr(), &a.ld(), b.ptr(), &b.ld(),
                &beta, c.mut_ptr(), &c.ld());
        }
        for i in 0..m {
            for j in 0..n {
                let old = if beta == 0.0 { 0.0 } else { beta * c0[i][j] };
                assert_close(c.get(i, j), alpha * prod[i][j] + old, &format!("C[{i}][{j}]"));
            }
        }
        prop_assert!(c.padding_intact());
    }

    #[test]
    fn gemv_matches_naive(
        (t, m, n, alpha, beta, a, x, mut y) in (trans(), dims(), dims(), scalar(), scalar())
            .prop_flat_map(|(t, m, n, alpha, beta)| {
                let (lx, ly) = if is_trans(t) { (m, n) } else { (n, m) };
                (Just(t), Just(m), Just(n), Just(alpha), Just(beta), dense(m, n), strided(lx), strided(ly))
            })
    ) {
        if beta == 0.0 {
            y = Strided::new(&vec![f64::NAN; y.len], y.inc);
        }
        let y0 = y.logical();
        let xs = x.logical();
        let opa = op(&a, t);
        let (mi, ni) = (m as c_int, n as c_int);
        unsafe {
            dgemv_(&ch(t), &mi, &ni, &alpha, a.ptr(), &a.ld(), x.data.as_ptr(), &x.inc, &beta,
                y.data.as_mut_ptr(), &y.inc);
        }
        let got = y.logical();
        // With m == 0 or n == 0 BLAS returns at once, leaving y untouched.
        let quick = m == 0 || n == 0;
        for (i, &g) in got.iter().enumerate() {
            let want = if quick {
                y0[i]
            } else {
                let ax: f64 = (0..xs.len()).map(|l| opa[i][l] * xs[l]).sum();
                alpha * ax + if beta == 0.0 { 0.0 } else { beta * y0[i] }
            };
            if quick {
                prop_assert!(g.to_bits() == want.to_bits());
            } else {
                assert_close(g, want, &format!("y[{i}]"));
            }
        }
        prop_assert!(y.gaps_intact());
    }

    #[test]
    fn symv_matches_naive(
        (ul, alpha, beta, s, pad, x, mut y) in (uplo(), dims(), scalar(), scalar())
            .prop_flat_map(|(ul, n, alpha, beta)| {
                (Just(ul), Just(alpha), Just(beta), symmetric(n), 0..=3usize, strided(n), strided(n))
            })
    ) {
        let n = s.len();
        let a = store_triangle(&s, upper(ul), pad);
        if beta == 0.0 {
            y = Strided::new(&vec![f64::NAN; n], y.inc);
        }
        let y0 = y.logical();
        let xs = x.logical();
        let ni = n as c_int;
        unsafe {
            dsymv_(&ch(ul), &ni, &alpha, a.ptr(), &a.ld(), x.data.as_ptr(), &x.inc, &beta,
                y.data.as_mut_ptr(), &y.inc);
        }
        let got = y.logical();
        for i in 0..n {
            let ax: f64 = (0..n).map(|l| s[i][l] * xs[l]).sum();
            let want = alpha * ax + if beta == 0.0 { 0.0 } else { beta * y0[i] };
            assert_close(got[i], want, &format!("y[{i}]"));
        }
        prop_assert!(y.gaps_intact());
    }

    #[test]
    fn syrk_matches_naive(
        (ul, t, n, k, alpha, beta, a, c0, pad) in (uplo(), trans(), dims(), dims(), scalar(), scalar())
            .prop_flat_map(|(ul, t, n, k, alpha, beta)| {
                let (ra, ca) = if is_trans(t) { (k, n) } else { (n, k) };
                (Just(ul), Just(t), Just(n), Just(k), Just(alpha), Just(beta), dense(ra, ca),
                    symmetric(n), 0..=3usize)
            })
    ) {
        let u = upper(ul);
        let c0 = if beta == 0.0 { vec![vec![f64::NAN; n]; n] } else { c0 };
        let mut c = store_triangle(&c0, u, pad);
        let opa = op(&a, t);
        let prod = matmul(&opa, &transpose(&opa), n, k, n);
        let (ni, ki) = (n as c_int, k as c_int);
        unsafe {
            dsyrk_(&ch(ul), &ch(t), &ni, &ki, &alpha, a.ptr(), &a.ld(), &beta, c.mut_ptr(), &c.ld());
        }
        check_triangle(&c, u, |i, j| {
            alpha * prod[i][j] + if beta == 0.0 { 0.0 } else { beta * c0[i][j] }
        });
    }

    #[test]
    fn syr2k_matches_naive(
        (ul, t, n, k, alpha, beta, a, b, c0, pad) in (uplo(), trans(), dims(), dims(), scalar(), scalar())
            .prop_flat_map(|(ul, t, n, k, alpha, beta)| {
                let (r, c) = if is_trans(t) { (k, n) } else { (n, k) };
                (Just(ul), Just(t), Just(n), Just(k), Just(alpha), Just(beta), dense(r, c),
                    dense(r, c), symmetric(n), 0..=3usize)
            })
    ) {
        let u = upper(ul);
        let c0 = if beta == 0.0 { vec![vec![f64::NAN; n]; n] } else { c0 };
        let mut c = store_triangle(&c0, u, pad);
        let (opa, opb) = (op(&a, t), op(&b, t));
        let ab = matmul(&opa, &transpose(&opb), n, k, n);
        let ba = matmul(&opb, &transpose(&opa), n, k, n);
        let (ni, ki) = (n as c_int, k as c_int);
        unsafe {
            dsyr2k_(&ch(ul), &ch(t), &ni, &ki, &alpha, a.ptr(), &a.ld(), b.ptr(), &b.ld(), &beta,
                c.mut_ptr(), &c.ld());
        }
        check_triangle(&c, u, |i, j| {
            alpha * (ab[i][j] + ba[i][j]) + if beta == 0.0 { 0.0 } else { beta * c0[i][j] }
        });
    }
}

/// The `uplo` triangle of `c` matches `want`; the other triangle and the
/// padding are untouched (still NaN).
fn check_triangle(c: &Dense, uplo: u8, want: impl Fn(usize, usize) -> f64) {
    let n = c.rows;
    for j in 0..n {
        for i in 0..n {
            let in_triangle = if uplo == b'U' { i <= j } else { i >= j };
            if in_triangle {
                assert_close(c.get(i, j), want(i, j), &format!("C[{i}][{j}]"));
            } else {
                assert!(
                    c.get(i, j).is_nan(),
                    "C[{i}][{j}] outside the triangle was written"
                );
            }
        }
    }
    assert!(c.padding_intact());
}

/// The cases clarabel itself uses, with its exact argument patterns
/// (`lda = rows`, unit increments).
#[test]
fn clarabel_patterns() {
    // gemm: C (2x4) = A (2x3) * B (3x4) + C, clarabel's own unit test data.
    let a = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
    let b = [
        1.0, 5.0, 9.0, 2.0, 6.0, 10.0, 3.0, 7.0, 11.0, 4.0, 8.0, 12.0,
    ];
    let mut c = [2.0, 7.0, 6.0, 2.0, 0.0, 7.0, 4.0, 2.0];
    unsafe {
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &2,
            &4,
            &3,
            &1.0,
            a.as_ptr(),
            &2,
            b.as_ptr(),
            &3,
            &1.0,
            c.as_mut_ptr(),
            &2,
        );
    }
    assert_eq!(c, [40.0, 90.0, 50.0, 100.0, 50.0, 120.0, 60.0, 130.0]);

    // syrk 'U','N' with beta = 0 and 'U','T' with beta = 1 (clarabel's test).
    let a = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0]; // [[1,2,3],[4,5,6]]
    let mut aat = [0.0; 4];
    unsafe {
        dsyrk_(
            &ch(b'U'),
            &ch(b'N'),
            &2,
            &3,
            &1.0,
            a.as_ptr(),
            &2,
            &0.0,
            aat.as_mut_ptr(),
            &2,
        );
    }
    assert_eq!(aat, [14.0, 0.0, 32.0, 77.0]);
    let mut ata = [1.0; 9];
    unsafe {
        dsyrk_(
            &ch(b'U'),
            &ch(b'T'),
            &3,
            &2,
            &2.0,
            a.as_ptr(),
            &2,
            &1.0,
            ata.as_mut_ptr(),
            &3,
        );
    }
    assert_eq!(ata, [35.0, 1.0, 1.0, 45.0, 59.0, 1.0, 55.0, 73.0, 91.0]);

    // symv with the upper and the lower triangle.
    let up = [1.0, 0.0, 0.0, 2.0, 3.0, 0.0, 4.0, 5.0, 6.0];
    let lo = [1.0, 2.0, 4.0, 0.0, 3.0, 5.0, 0.0, 0.0, 6.0];
    for (ul, a) in [(b'U', up), (b'L', lo)] {
        let x = [1.0, -2.0, 3.0];
        let mut y = [-4.0, -1.0, 3.0];
        unsafe {
            dsymv_(
                &ch(ul),
                &3,
                &2.0,
                a.as_ptr(),
                &3,
                x.as_ptr(),
                &1,
                &3.0,
                y.as_mut_ptr(),
                &1,
            );
        }
        assert_eq!(y, [6.0, 19.0, 33.0]);
    }

    // gemv 'N' and 'T'.
    let a = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0]; // [[1,2,3],[4,5,6]]
    let x = [1.0, 2.0, 3.0];
    let mut y = [1.0, 1.0];
    unsafe {
        dgemv_(
            &ch(b'N'),
            &2,
            &3,
            &1.0,
            a.as_ptr(),
            &2,
            x.as_ptr(),
            &1,
            &-1.0,
            y.as_mut_ptr(),
            &1,
        );
    }
    assert_eq!(y, [13.0, 31.0]);
    let x = [1.0, -1.0];
    let mut y = [f64::NAN; 3];
    unsafe {
        dgemv_(
            &ch(b'T'),
            &2,
            &3,
            &2.0,
            a.as_ptr(),
            &2,
            x.as_ptr(),
            &1,
            &0.0,
            y.as_mut_ptr(),
            &1,
        );
    }
    assert_eq!(y, [-6.0, -6.0, -6.0]);
}

/// Empty problems return at once and never touch the (null) pointers.
#[test]
fn quick_returns_with_null_pointers() {
    let z = ptr::null::<f64>();
    let zm = ptr::null_mut::<f64>();
    unsafe {
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &0,
            &3,
            &2,
            &1.0,
            z,
            &1,
            z,
            &2,
            &0.0,
            zm,
            &1,
        );
        dgemm_(
            &ch(b'T'),
            &ch(b'N'),
            &3,
            &0,
            &2,
            &1.0,
            z,
            &2,
            z,
            &2,
            &0.0,
            zm,
            &3,
        );
        dgemv_(&ch(b'N'), &0, &0, &1.0, z, &1, z, &1, &0.0, zm, &1);
        dsymv_(&ch(b'U'), &0, &1.0, z, &1, z, &1, &0.0, zm, &1);
        dsyrk_(&ch(b'L'), &ch(b'N'), &0, &3, &1.0, z, &1, &0.0, zm, &1);
        dsyr2k_(
            &ch(b'L'),
            &ch(b'T'),
            &0,
            &3,
            &1.0,
            z,
            &3,
            z,
            &3,
            &0.0,
            zm,
            &1,
        );
    }
    // k = 0: C := beta*C without reading A or B.
    let mut c = [1.0, 2.0, 3.0, 4.0];
    unsafe {
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &2,
            &2,
            &0,
            &1.0,
            z,
            &2,
            z,
            &1,
            &0.5,
            c.as_mut_ptr(),
            &2,
        );
    }
    assert_eq!(c, [0.5, 1.0, 1.5, 2.0]);
}

/// Illegal arguments are reported and leave the output untouched.
#[test]
fn illegal_arguments_leave_output_untouched() {
    let a = [1.0; 16];
    let x = [1.0; 4];
    let mut c = [7.0; 16];
    unsafe {
        // transa
        dgemm_(
            &ch(b'X'),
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
        // lda < m
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &4,
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &3,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &4,
        );
        // negative k
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &2,
            &2,
            &-1,
            &1.0,
            a.as_ptr(),
            &2,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &2,
        );
        // incx = 0
        dgemv_(
            &ch(b'N'),
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            x.as_ptr(),
            &0,
            &0.0,
            c.as_mut_ptr(),
            &1,
        );
        // uplo
        dsymv_(
            &ch(b'X'),
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            x.as_ptr(),
            &1,
            &0.0,
            c.as_mut_ptr(),
            &1,
        );
        // ldc < n
        dsyrk_(
            &ch(b'U'),
            &ch(b'N'),
            &3,
            &2,
            &1.0,
            a.as_ptr(),
            &3,
            &0.0,
            c.as_mut_ptr(),
            &2,
        );
        // trans
        dsyr2k_(
            &ch(b'U'),
            &ch(b'X'),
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
        // ldb < k for trans = 'T'
        dsyr2k_(
            &ch(b'L'),
            &ch(b'T'),
            &2,
            &3,
            &1.0,
            a.as_ptr(),
            &3,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &2,
        );
    }
    assert_eq!(c, [7.0; 16]);
}

/// Larger than faer's blocking thresholds, compared with the naive loops.
#[test]
fn gemm_and_syrk_at_larger_sizes() {
    let (m, n, k) = (70, 45, 90);
    let f = |i: usize, j: usize| ((i * 7 + j * 13) % 17) as f64 / 8.0 - 1.0;
    let a = Dense::from_fn(k, m, 2, f); // used transposed
    let b = Dense::from_fn(k, n, 1, |i, j| f(j, i));
    let mut c = Dense::filled(m, n, 3, f64::NAN);
    unsafe {
        dgemm_(
            &ch(b'T'),
            &ch(b'N'),
            &(m as c_int),
            &(n as c_int),
            &(k as c_int),
            &1.25,
            a.ptr(),
            &a.ld(),
            b.ptr(),
            &b.ld(),
            &0.0,
            c.mut_ptr(),
            &c.ld(),
        );
    }
    let want = matmul(&a.transpose(), &b.to_rows(), m, k, n);
    for i in 0..m {
        for j in 0..n {
            assert!((c.get(i, j) - 1.25 * want[i][j]).abs() <= 1e-11);
        }
    }
    assert!(c.padding_intact());

    let mut s = store_triangle(&vec![vec![f64::NAN; m]; m], b'L', 1);
    unsafe {
        dsyrk_(
            &ch(b'L'),
            &ch(b'T'),
            &(m as c_int),
            &(k as c_int),
            &1.0,
            a.ptr(),
            &a.ld(),
            &0.0,
            s.mut_ptr(),
            &s.ld(),
        );
    }
    let ata = matmul(&a.transpose(), &a.to_rows(), m, k, m);
    check_triangle(&s, b'L', |i, j| ata[i][j]);
}
