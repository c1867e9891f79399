//! clarabel's packing of symmetric matrices (`PSDTriangleConeT`): the upper triangle, column by
//! column, with off-diagonal entries scaled by √2 so that the packing is an isometry
//! (`⟨X, Y⟩_F = svec(X)·svec(Y)`).

/// Number of entries of `svec` for an `n × n` matrix.
pub fn svec_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Position of entry `(i, j)` (either order) in `svec`.
pub fn svec_index(i: usize, j: usize) -> usize {
    let (r, c) = if i <= j { (i, j) } else { (j, i) };
    c * (c + 1) / 2 + r
}

/// The factor that multiplies `X[i][j]` in `svec`: 1 on the diagonal, √2 off it.
pub fn svec_scale(i: usize, j: usize) -> f64 {
    if i == j {
        1.0
    } else {
        std::f64::consts::SQRT_2
    }
}

/// Packs the upper triangle of a symmetric matrix (the lower triangle is not read).
pub fn pack(m: &[Vec<f64>]) -> Vec<f64> {
    let n = m.len();
    let mut v = vec![0.0; svec_len(n)];
    for c in 0..n {
        for r in 0..=c {
            v[svec_index(r, c)] = m[r][c] * svec_scale(r, c);
        }
    }
    v
}

/// Unpacks into a full symmetric matrix. `v.len()` must be a triangular number.
pub fn unpack(v: &[f64]) -> Vec<Vec<f64>> {
    let n = ((((8 * v.len() + 1) as f64).sqrt() as usize) - 1) / 2;
    assert_eq!(
        svec_len(n),
        v.len(),
        "svec length {} is not triangular",
        v.len()
    );
    let mut m = vec![vec![0.0; n]; n];
    for c in 0..n {
        for r in 0..=c {
            let x = v[svec_index(r, c)] / svec_scale(r, c);
            m[r][c] = x;
            m[c][r] = x;
        }
    }
    m
}
