//! End to end: clarabel, built with `sdp` and no BLAS/LAPACK provider, links
//! against this crate's symbols and solves semidefinite programs with known
//! optima.
#![allow(non_snake_case)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

// Links the Fortran-ABI symbols clarabel calls.
use lapack_faer as _;

/// Position of `X[i][j]`, `i <= j`, in clarabel's svec (upper triangle,
/// column by column).
fn svec_index(i: usize, j: usize) -> usize {
    j * (j + 1) / 2 + i
}

/// `C = Q Λ Qᵀ` with the Householder reflector `Q = I - 2 v vᵀ / vᵀv`.
fn spectral(lambda: &[f64], v: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let n = lambda.len();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let q: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| f64::from(u8::from(i == j)) - 2.0 * v[i] * v[j] / vv)
                .collect()
        })
        .collect();
    let c = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).map(|k| q[i][k] * lambda[k] * q[j][k]).sum())
                .collect()
        })
        .collect();
    (q, c)
}

/// minimise trace(C X) subject to trace(X) = 1, X ⪰ 0; the optimum is
/// λ_min(C), attained at X = q qᵀ for the matching unit eigenvector q.
/// Returns (status, optimal value, X).
fn min_eigenvalue_sdp(c: &[Vec<f64>]) -> (SolverStatus, f64, Vec<Vec<f64>>) {
    let n = c.len();
    let nvec = n * (n + 1) / 2;
    let sqrt2 = 2f64.sqrt();

    let mut q = vec![0.0; nvec];
    for j in 0..n {
        for i in 0..=j {
            q[svec_index(i, j)] = if i == j { c[i][i] } else { sqrt2 * c[i][j] };
        }
    }
    // Row 0: trace(X) = 1 (zero cone).  Rows 1..: -x + s = 0, s in the PSD
    // cone, i.e. x = svec(X) with X ⪰ 0.
    let (mut rows, mut cols, mut vals) = (vec![], vec![], vec![]);
    for j in 0..n {
        rows.push(0);
        cols.push(svec_index(j, j));
        vals.push(1.0);
    }
    for k in 0..nvec {
        rows.push(1 + k);
        cols.push(k);
        vals.push(-1.0);
    }
    let A = CscMatrix::new_from_triplets(1 + nvec, nvec, rows, cols, vals);
    let P = CscMatrix::<f64>::zeros((nvec, nvec));
    let mut b = vec![0.0; 1 + nvec];
    b[0] = 1.0;
    let cones = [
        SupportedConeT::ZeroConeT(1),
        SupportedConeT::PSDTriangleConeT(n),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&P, &q, &A, &b, &cones, settings).unwrap();
    solver.solve();

    let x = &solver.solution.x;
    let X = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let (lo, hi) = (i.min(j), i.max(j));
                    let v = x[svec_index(lo, hi)];
                    if i == j { v } else { v / sqrt2 }
                })
                .collect()
        })
        .collect();
    (solver.solution.status, solver.info.cost_primal, X)
}

fn check(lambda: &[f64], v: &[f64]) {
    let (qm, c) = spectral(lambda, v);
    let n = lambda.len();
    let (kmin, &lmin) = lambda
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    let (status, cost, X) = min_eigenvalue_sdp(&c);
    assert_eq!(status, SolverStatus::Solved);
    assert!(
        (cost - lmin).abs() <= 1e-6,
        "optimum {cost}, expected {lmin}"
    );
    // The minimiser is unique (simple smallest eigenvalue): X = q qᵀ.
    for i in 0..n {
        for j in 0..n {
            let want = qm[i][kmin] * qm[j][kmin];
            assert!(
                (X[i][j] - want).abs() <= 1e-5,
                "X[{i}][{j}] = {}, expected {want}",
                X[i][j]
            );
        }
    }
}

#[test]
fn smallest_eigenvalue_of_5x5() {
    check(&[3.0, -1.5, 2.0, 0.5, 4.0], &[1.0, 2.0, -1.0, 0.5, 3.0]);
}

#[test]
fn smallest_eigenvalue_of_8x8_with_repeated_eigenvalues() {
    check(
        &[2.0, 2.0, 7.0, -0.25, 3.0, 3.0, 1.0, 5.0],
        &[0.3, -1.0, 2.0, 0.7, 1.5, -0.2, 0.9, 1.1],
    );
}
