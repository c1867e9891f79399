//! Test helpers: column-major matrices with padded leading dimensions,
//! proptest strategies, and plain reference computations that do not use
//! faer.
#![allow(dead_code)]

use std::ffi::{c_char, c_int};

use proptest::prelude::*;

/// A column-major `rows x cols` matrix stored with leading dimension
/// `ld >= max(1, rows)`.  Entries outside the matrix ("padding", rows
/// `rows..ld`) hold NaN, so a routine that reads them produces NaN, and a
/// routine that writes them is caught by [`Dense::padding_intact`].
#[derive(Clone, Debug)]
pub struct Dense {
    pub rows: usize,
    pub cols: usize,
    pub ld: usize,
    pub data: Vec<f64>,
}

impl Dense {
    pub fn from_fn(rows: usize, cols: usize, pad: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let ld = rows.max(1) + pad;
        let mut data = vec![f64::NAN; ld * cols];
        for j in 0..cols {
            for i in 0..rows {
                data[i + j * ld] = f(i, j);
            }
        }
        Dense {
            rows,
            cols,
            ld,
            data,
        }
    }

    pub fn from_values(rows: usize, cols: usize, pad: usize, values: &[f64]) -> Self {
        assert_eq!(values.len(), rows * cols);
        Self::from_fn(rows, cols, pad, |i, j| values[i + j * rows])
    }

    pub fn filled(rows: usize, cols: usize, pad: usize, x: f64) -> Self {
        Self::from_fn(rows, cols, pad, |_, _| x)
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        assert!(i < self.rows && j < self.cols);
        self.data[i + j * self.ld]
    }

    pub fn set(&mut self, i: usize, j: usize, x: f64) {
        assert!(i < self.rows && j < self.cols);
        self.data[i + j * self.ld] = x;
    }

    pub fn ld(&self) -> c_int {
        self.ld as c_int
    }

    pub fn ptr(&self) -> *const f64 {
        self.data.as_ptr()
    }

    pub fn mut_ptr(&mut self) -> *mut f64 {
        self.data.as_mut_ptr()
    }

    /// All padding entries are still NaN.
    pub fn padding_intact(&self) -> bool {
        (0..self.cols).all(|j| (self.rows..self.ld).all(|i| self.data[i + j * self.ld].is_nan()))
    }

    /// Plain `rows x cols` copy as nested vectors (`v[i][j]`).
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        (0..self.rows)
            .map(|i| (0..self.cols).map(|j| self.get(i, j)).collect())
            .collect()
    }

    pub fn transpose(&self) -> Vec<Vec<f64>> {
        transpose(&self.to_rows())
    }
}

pub type Rows = Vec<Vec<f64>>;

pub fn transpose(a: &Rows) -> Rows {
    let (m, n) = (a.len(), a.first().map_or(0, Vec::len));
    (0..n).map(|j| (0..m).map(|i| a[i][j]).collect()).collect()
}

/// Naive triple-loop product of an `m x k` and a `k x n` matrix; `k` is
/// passed explicitly so that empty inner dimensions work.
pub fn matmul(a: &Rows, b: &Rows, m: usize, k: usize, n: usize) -> Rows {
    let mut c = vec![vec![0.0; n]; m];
    for (i, ci) in c.iter_mut().enumerate() {
        for (j, cij) in ci.iter_mut().enumerate() {
            let mut s = 0.0;
            for l in 0..k {
                s += a[i][l] * b[l][j];
            }
            *cij = s;
        }
    }
    c
}

pub fn identity(n: usize) -> Rows {
    (0..n)
        .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
        .collect()
}

pub fn max_abs(a: &Rows) -> f64 {
    a.iter().flatten().fold(0.0, |m, x| m.max(x.abs()))
}

pub fn max_abs_diff(a: &Rows, b: &Rows) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f64::max)
}

/// Full symmetric matrix from the `uplo` triangle of `a`.
pub fn symmetric_from(a: &Dense, uplo: u8) -> Rows {
    let n = a.rows;
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let (r, c) = if (uplo == b'U') == (i <= j) {
                        (i, j)
                    } else {
                        (j, i)
                    };
                    a.get(r, c)
                })
                .collect()
        })
        .collect()
}

/// Stores a symmetric matrix in the `uplo` triangle of a padded matrix,
/// with NaN in the other (strict) triangle.
pub fn store_triangle(s: &Rows, uplo: u8, pad: usize) -> Dense {
    let n = s.len();
    Dense::from_fn(n, n, pad, |i, j| {
        let in_triangle = if uplo == b'U' { i <= j } else { i >= j };
        if in_triangle { s[i][j] } else { f64::NAN }
    })
}

/// Eigenvalues of a symmetric matrix by the cyclic Jacobi method (an
/// algorithm faer does not use), ascending.
pub fn jacobi_eigenvalues(s: &Rows) -> Vec<f64> {
    let n = s.len();
    let mut a = s.clone();
    let scale = max_abs(&a).max(f64::MIN_POSITIVE);
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
            }
        }
    }
    let mut w: Vec<f64> = (0..n).map(|i| a[i][i]).collect();
    w.sort_by(f64::total_cmp);
    w
}

/// Orthogonal Householder reflector `I - 2 v vᵀ / vᵀv`.
pub fn householder(v: &[f64]) -> Rows {
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let n = v.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| f64::from(u8::from(i == j)) - 2.0 * v[i] * v[j] / vv)
                .collect()
        })
        .collect()
}

/// `Q diag(lambda) Qᵀ`.
pub fn with_spectrum(q: &Rows, lambda: &[f64]) -> Rows {
    let n = lambda.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).map(|k| q[i][k] * lambda[k] * q[j][k]).sum())
                .collect()
        })
        .collect()
}

pub fn ch(c: u8) -> c_char {
    c as c_char
}

/// Values for random matrix entries.
pub fn entry() -> impl Strategy<Value = f64> {
    -2.0..2.0f64
}

/// A padded `rows x cols` matrix with random entries.
pub fn dense(rows: usize, cols: usize) -> impl Strategy<Value = Dense> {
    (0..=3usize, proptest::collection::vec(entry(), rows * cols))
        .prop_map(move |(pad, v)| Dense::from_values(rows, cols, pad, &v))
}

/// A random symmetric `n x n` matrix (as rows).
pub fn symmetric(n: usize) -> impl Strategy<Value = Rows> {
    proptest::collection::vec(entry(), n * n).prop_map(move |v| {
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let (r, c) = (i.min(j), i.max(j));
                        v[r * n + c]
                    })
                    .collect()
            })
            .collect()
    })
}

/// A random well-conditioned symmetric positive definite `n x n` matrix:
/// `BᵀB + n I`.
pub fn spd(n: usize) -> impl Strategy<Value = Rows> {
    proptest::collection::vec(entry(), n * n).prop_map(move |v| {
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let s: f64 = (0..n).map(|k| v[k * n + i] * v[k * n + j]).sum();
                        s + if i == j { n as f64 } else { 0.0 }
                    })
                    .collect()
            })
            .collect()
    })
}

pub fn uplo() -> impl Strategy<Value = u8> {
    prop_oneof![Just(b'U'), Just(b'L'), Just(b'u'), Just(b'l')]
}

pub fn trans() -> impl Strategy<Value = u8> {
    prop_oneof![Just(b'N'), Just(b'T'), Just(b'C'), Just(b'n'), Just(b't')]
}

pub fn is_trans(t: u8) -> bool {
    !t.eq_ignore_ascii_case(&b'N')
}

pub fn upper(u: u8) -> u8 {
    u.to_ascii_uppercase()
}

/// `alpha`/`beta` values including the special cases 0 and 1.
pub fn scalar() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(1.0), -1.5..1.5f64]
}

pub fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}
