//! `dgesv_`: solve `A*X = B` by LU factorisation with partial pivoting.

use std::ffi::c_int;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::linalg::triangular_solve::{
    solve_unit_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{MatMut, Par};

use crate::util::{dim, lapack_entry, mat_mut};

/// Converts a row permutation (`perm[i]` = original row that ends up in row
/// `i` of `P*A`) into LAPACK's pivot sequence: for `i = 0, 1, ...` swap rows
/// `i` and `ipiv[i] - 1` (which is `>= i`).  Such a sequence is unique, so
/// this reproduces the interchanges the factorisation performed.
fn interchanges(perm: &[usize], ipiv: &mut [c_int]) {
    let n = perm.len();
    let mut at: Vec<usize> = (0..n).collect(); // at[r]: original row now in position r
    let mut pos: Vec<usize> = (0..n).collect(); // pos[o]: position of original row o
    for i in 0..n {
        let j = pos[perm[i]];
        ipiv[i] = j as c_int + 1;
        let (ri, rj) = (at[i], at[j]);
        at.swap(i, j);
        pos[ri] = j;
        pos[rj] = i;
    }
}

/// Plain right-looking LU with partial pivoting that, like LAPACK's
/// `DGETRF`, skips the elimination step for a zero pivot column instead of
/// dividing by zero.  Returns LAPACK's `info` (1-based index of the first
/// exactly zero `U(i,i)`, or 0).  Only used when faer's factorisation hit a
/// zero (or NaN) pivot, where faer fills the factors with NaN.
fn lu_unblocked(mut a: MatMut<'_, f64>, ipiv: &mut [c_int]) -> c_int {
    let n = a.nrows();
    let mut info = 0;
    for j in 0..n {
        // First index of the largest |a(i,j)|, i >= j (IDAMAX semantics).
        let mut p = j;
        for i in j + 1..n {
            if a[(i, j)].abs() > a[(p, j)].abs() {
                p = i;
            }
        }
        ipiv[j] = p as c_int + 1;
        if a[(p, j)] != 0.0 {
            if p != j {
                for c in 0..n {
                    let t = a[(j, c)];
                    a[(j, c)] = a[(p, c)];
                    a[(p, c)] = t;
                }
            }
            let pivot = a[(j, j)];
            for i in j + 1..n {
                a[(i, j)] /= pivot;
            }
        } else if info == 0 {
            info = j as c_int + 1;
        }
        for c in j + 1..n {
            let ajc = a[(j, c)];
            for i in j + 1..n {
                let lij = a[(i, j)];
                a[(i, c)] -= lij * ajc;
            }
        }
    }
    info
}

/// Solves `A*X = B` for a general `n x n` matrix `A`, LAPACK `DGESV`
/// interface.
///
/// On exit `A` holds the factors `L` (unit lower, diagonal not stored) and
/// `U` of `P*A = L*U`, and `ipiv` the 1-based row interchanges (row `i` was
/// swapped with row `ipiv[i]`, in order `i = 1..n`), exactly as in LAPACK.
/// The factorisation is faer's partial-pivoting LU; its permutation is
/// converted to the interchange sequence.  `info = i > 0` if `U(i,i)` is
/// exactly zero: the factorisation is still completed (by a plain
/// LAPACK-style elimination, since faer's would contain NaN) and `B` is
/// left unchanged.
///
/// # Safety
/// As LAPACK `DGESV`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesv_(
    n: *const c_int,
    nrhs: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    ipiv: *mut c_int,
    b: *mut f64,
    ldb: *const c_int,
    info: *mut c_int,
) {
    unsafe {
        lapack_entry("DGESV", info, || {
            let (n, nrhs, lda, ldb) = (*n, *nrhs, *lda, *ldb);
            if n < 0 {
                return -1;
            }
            if nrhs < 0 {
                return -2;
            }
            if lda < n.max(1) {
                return -4;
            }
            if ldb < n.max(1) {
                return -7;
            }
            if n == 0 {
                return 0;
            }
            let nn = dim(n);
            let mut av = mat_mut(a, nn, nn, lda);
            let piv = std::slice::from_raw_parts_mut(ipiv, nn);
            let original = av.rb().to_owned();

            let mut perm = vec![0usize; nn];
            let mut perm_inv = vec![0usize; nn];
            let mut buf = MemBuffer::new(lu_in_place_scratch::<usize, f64>(
                nn,
                nn,
                Par::Seq,
                Default::default(),
            ));
            lu_in_place(
                av.rb_mut(),
                &mut perm,
                &mut perm_inv,
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            );
            let regular = (0..nn).all(|i| {
                let d = av[(i, i)];
                d != 0.0 && !d.is_nan()
            });
            if regular {
                interchanges(&perm, piv);
            } else {
                av.copy_from(&original);
                let singular = lu_unblocked(av.rb_mut(), piv);
                if singular != 0 {
                    return singular;
                }
            }

            if nrhs == 0 {
                return 0;
            }
            let mut bv = mat_mut(b, nn, dim(nrhs), ldb);
            for (i, &p) in piv.iter().enumerate() {
                let p = dim(p - 1);
                if p != i {
                    for c in 0..bv.ncols() {
                        let t = bv[(i, c)];
                        bv[(i, c)] = bv[(p, c)];
                        bv[(p, c)] = t;
                    }
                }
            }
            solve_unit_lower_triangular_in_place(av.rb(), bv.rb_mut(), Par::Seq);
            solve_upper_triangular_in_place(av.rb(), bv, Par::Seq);
            0
        })
    }
}
