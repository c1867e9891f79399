//! Shared plumbing for the FFI entry points: flag parsing, raw-pointer views,
//! argument-error reporting and panic containment.

use std::ffi::{c_char, c_int};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr::NonNull;

use faer::reborrow::ReborrowMut;
use faer::{ColMut, ColRef, MatMut, MatRef};

/// `info` value written by a LAPACK entry point if its implementation
/// panicked (which would be a bug in this crate or in faer).  It is negative
/// like an argument error but does not name any argument.
pub const INTERNAL_ERROR_INFO: c_int = -9999;

/// Which triangle of a symmetric matrix is referenced.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Uplo {
    Upper,
    Lower,
}

/// Whether an operand is used as is or transposed.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Trans {
    No,
    Yes,
}

/// Reads a Fortran CHARACTER*1 flag, upper-cased (LAPACK's `LSAME` is
/// case-insensitive).
///
/// # Safety
/// `c` must point to a readable `c_char`.
pub(crate) unsafe fn flag(c: *const c_char) -> u8 {
    // SAFETY: guaranteed by the caller.
    (unsafe { *c } as u8).to_ascii_uppercase()
}

pub(crate) fn parse_uplo(c: u8) -> Option<Uplo> {
    match c {
        b'U' => Some(Uplo::Upper),
        b'L' => Some(Uplo::Lower),
        _ => None,
    }
}

/// `'N'` or `'T'`; `'C'` (conjugate transpose) is `'T'` for real data.
pub(crate) fn parse_trans(c: u8) -> Option<Trans> {
    match c {
        b'N' => Some(Trans::No),
        b'T' | b'C' => Some(Trans::Yes),
        _ => None,
    }
}

/// Converts a dimension that has already been checked to be non-negative.
pub(crate) fn dim(x: c_int) -> usize {
    usize::try_from(x).unwrap_or(0)
}

fn non_null_or_dangling<T>(ptr: *mut T, empty: bool) -> *mut T {
    if empty || ptr.is_null() {
        NonNull::<T>::dangling().as_ptr()
    } else {
        ptr
    }
}

/// Column-major `rows x cols` view with leading dimension `ld`.
///
/// # Safety
/// Unless the view is empty, `ptr` must be valid for reads of the elements
/// `ptr[i + j*ld]`, `i < rows`, `j < cols`, for the lifetime `'a`.
pub(crate) unsafe fn mat_ref<'a>(
    ptr: *const f64,
    rows: usize,
    cols: usize,
    ld: c_int,
) -> MatRef<'a, f64> {
    let p = non_null_or_dangling(ptr.cast_mut(), rows == 0 || cols == 0);
    // SAFETY: guaranteed by the caller; empty views are never dereferenced.
    unsafe { MatRef::from_raw_parts(p, rows, cols, 1, ld as isize) }
}

/// Mutable column-major `rows x cols` view with leading dimension `ld`.
///
/// # Safety
/// As [`mat_ref`], plus writes, and no other live reference may alias it.
pub(crate) unsafe fn mat_mut<'a>(
    ptr: *mut f64,
    rows: usize,
    cols: usize,
    ld: c_int,
) -> MatMut<'a, f64> {
    let p = non_null_or_dangling(ptr, rows == 0 || cols == 0);
    // SAFETY: guaranteed by the caller; empty views are never dereferenced.
    unsafe { MatMut::from_raw_parts_mut(p, rows, cols, 1, ld as isize) }
}

/// BLAS strided vector of logical length `len` with increment `inc != 0`.
/// For `inc < 0` the logical element `i` is `ptr[(len-1-i)*|inc|]`, as the
/// reference BLAS defines it.
///
/// # Safety
/// Unless `len == 0`, `ptr` must be valid for reads of
/// `ptr[0 ..= (len-1)*|inc|]` for the lifetime `'a`.
pub(crate) unsafe fn vec_ref<'a>(ptr: *const f64, len: usize, inc: c_int) -> ColRef<'a, f64> {
    let p = start_of_vector(ptr.cast_mut(), len, inc);
    // SAFETY: guaranteed by the caller; empty views are never dereferenced.
    unsafe { ColRef::from_raw_parts(p, len, inc as isize) }
}

/// Mutable version of [`vec_ref`].
///
/// # Safety
/// As [`vec_ref`], plus writes, and no other live reference may alias it.
pub(crate) unsafe fn vec_mut<'a>(ptr: *mut f64, len: usize, inc: c_int) -> ColMut<'a, f64> {
    let p = start_of_vector(ptr, len, inc);
    // SAFETY: guaranteed by the caller; empty views are never dereferenced.
    unsafe { ColMut::from_raw_parts_mut(p, len, inc as isize) }
}

fn start_of_vector(ptr: *mut f64, len: usize, inc: c_int) -> *mut f64 {
    let p = non_null_or_dangling(ptr, len == 0);
    if len == 0 || inc >= 0 {
        p
    } else {
        // Logical element 0 sits at the far end of the storage.
        p.wrapping_offset((len as isize - 1) * -(inc as isize))
    }
}

/// `C := beta * C` on the whole of `c` or on one triangle (diagonal
/// included).  `beta == 0` overwrites without reading, so NaN in `C` does
/// not propagate, as BLAS specifies.
pub(crate) fn scale(mut c: MatMut<'_, f64>, beta: f64, part: Option<Uplo>) {
    if beta == 1.0 {
        return;
    }
    let (m, n) = (c.nrows(), c.ncols());
    for j in 0..n {
        let rows = match part {
            None => 0..m,
            Some(Uplo::Upper) => 0..(j + 1).min(m),
            Some(Uplo::Lower) => j.min(m)..m,
        };
        for i in rows {
            let x = &mut c[(i, j)];
            *x = if beta == 0.0 { 0.0 } else { beta * *x };
        }
    }
}

/// Same for a strided vector.
pub(crate) fn scale_vec(mut y: ColMut<'_, f64>, beta: f64) {
    if beta == 1.0 {
        return;
    }
    for x in y.rb_mut().iter_mut() {
        *x = if beta == 0.0 { 0.0 } else { beta * *x };
    }
}

/// Reports an illegal argument the way LAPACK's `XERBLA` does (but returns
/// instead of stopping the program).
pub(crate) fn xerbla(name: &str, arg: c_int) {
    eprintln!(" ** On entry to {name} parameter number {arg} had an illegal value (lapack-faer)");
}

/// Runs the body of a LAPACK routine, stores its `info`, reports argument
/// errors, and keeps any panic from unwinding into foreign code.
///
/// # Safety
/// `info` must be valid for a write.
pub(crate) unsafe fn lapack_entry(name: &str, info: *mut c_int, body: impl FnOnce() -> c_int) {
    let code = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(code) => {
            if code < 0 {
                xerbla(name, -code);
            }
            code
        }
        Err(_) => {
            eprintln!(
                "lapack-faer: internal error (panic) in {name}; returning info = {INTERNAL_ERROR_INFO}"
            );
            INTERNAL_ERROR_INFO
        }
    };
    // SAFETY: guaranteed by the caller.
    unsafe { *info = code };
}

/// Runs the body of a BLAS routine: `Err(i)` reports illegal argument `i`
/// and leaves the outputs untouched.  BLAS has no error channel, so a panic
/// (a bug) aborts the process with a message rather than unwinding into
/// foreign code.
pub(crate) fn blas_entry(name: &str, body: impl FnOnce() -> Result<(), c_int>) {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => {}
        Ok(Err(arg)) => xerbla(name, arg),
        Err(_) => {
            eprintln!("lapack-faer: internal error (panic) in {name}; aborting");
            std::process::abort();
        }
    }
}

/// `true` if every entry of the given triangle (or the whole matrix) is
/// finite.
pub(crate) fn all_finite(a: MatRef<'_, f64>, part: Option<Uplo>) -> bool {
    let (m, n) = (a.nrows(), a.ncols());
    (0..n).all(|j| {
        let rows = match part {
            None => 0..m,
            Some(Uplo::Upper) => 0..(j + 1).min(m),
            Some(Uplo::Lower) => j.min(m)..m,
        };
        rows.into_iter().all(|i| a[(i, j)].is_finite())
    })
}
