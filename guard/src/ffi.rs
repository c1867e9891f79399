//! The C ABI: a [`Guard`] in storage the caller provides (`safeswitch_guard` in
//! `include/safeswitch_guard.h`, the same `repr(C)` layout), no allocation.
//!
//! Return values: `SAFESWITCH_GUARD_GRANTED` (1) / `SAFESWITCH_GUARD_REFUSED` (0) for the
//! questions, `SAFESWITCH_GUARD_OK` (0) for `init`, a primitive index (≥ 0) for `stride` and
//! `current`, and a negative [`GuardError`] code on error. An error changes nothing, except in
//! `init`, which then leaves the storage in a state every other call rejects
//! (`SAFESWITCH_GUARD_ERR_STATE`).
//!
//! # Safety (all functions)
//!
//! A pointer argument must be null (refused with `SAFESWITCH_GUARD_ERR_POINTER`, as is a
//! misaligned one) or point to a `safeswitch_guard` that no other thread accesses during the
//! call. For `init` the storage may be uninitialised; for every other function it must have
//! been written by `init` (whatever it returned) or be zero-filled — other contents are detected
//! as far as they are inconsistent (`SAFESWITCH_GUARD_ERR_STATE`), never trusted blindly. The
//! functions do not panic, so nothing unwinds into C.

use crate::{Guard, GuardError};

/// `init` succeeded.
pub const SAFESWITCH_GUARD_OK: i32 = 0;
/// The request is granted (the stride is counted).
pub const SAFESWITCH_GUARD_GRANTED: i32 = 1;
/// The request is refused (nothing changed).
pub const SAFESWITCH_GUARD_REFUSED: i32 = 0;

fn index(p: u32) -> i32 {
    i32::try_from(p).unwrap_or(GuardError::BadState.code())
}

fn answer(r: Result<bool, GuardError>) -> i32 {
    match r {
        Ok(true) => SAFESWITCH_GUARD_GRANTED,
        Ok(false) => SAFESWITCH_GUARD_REFUSED,
        Err(e) => e.code(),
    }
}

/// The guard behind `g`, if the pointer is usable and the state consistent.
///
/// # Safety
/// As for the module: `g` null or pointing to an initialised (or zeroed) guard, not aliased.
unsafe fn guard_ref<'a>(g: *const Guard) -> Result<&'a Guard, GuardError> {
    if !g.is_aligned() {
        return Err(GuardError::BadPointer);
    }
    // SAFETY: aligned (checked), null handled by `as_ref`; the caller guarantees the rest.
    let guard = unsafe { g.as_ref() }.ok_or(GuardError::BadPointer)?;
    if guard.is_consistent() {
        Ok(guard)
    } else {
        Err(GuardError::BadState)
    }
}

/// The mutable guard behind `g`, if the pointer is usable and the state consistent.
///
/// # Safety
/// As for [`guard_ref`], and no other reference to `*g` exists during the call.
unsafe fn guard_mut<'a>(g: *mut Guard) -> Result<&'a mut Guard, GuardError> {
    if !g.is_aligned() {
        return Err(GuardError::BadPointer);
    }
    // SAFETY: aligned (checked), null handled by `as_mut`; the caller guarantees the rest.
    let guard = unsafe { g.as_mut() }.ok_or(GuardError::BadPointer)?;
    if guard.is_consistent() {
        Ok(guard)
    } else {
        Err(GuardError::BadState)
    }
}

/// Builds a guard for ADT(`n0`, `na_num/na_den`) over `n_primitives` primitives running
/// `initial` into `*g`. Returns `SAFESWITCH_GUARD_OK` or a negative error code (then `*g` is
/// marked invalid).
///
/// # Safety
/// `g` is null or points to writable, aligned storage for a `safeswitch_guard`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn safeswitch_guard_init(
    g: *mut Guard,
    n0: u64,
    na_num: u64,
    na_den: u64,
    n_primitives: u32,
    initial: u32,
) -> i32 {
    if g.is_null() || !g.is_aligned() {
        return GuardError::BadPointer.code();
    }
    let (value, code) = match Guard::new(n0, na_num, na_den, n_primitives, initial) {
        Ok(guard) => (guard, SAFESWITCH_GUARD_OK),
        Err(e) => (Guard::INVALID, e.code()),
    };
    // SAFETY: non-null and aligned (checked); the caller guarantees it is writable storage.
    // `write` does not read the (possibly uninitialised) old contents.
    unsafe { g.write(value) };
    code
}

/// One stride on primitive `p` if ADT allows it: `SAFESWITCH_GUARD_GRANTED` (the stride is
/// counted, the guard now runs `p`; requesting the current primitive is always granted),
/// `SAFESWITCH_GUARD_REFUSED` (nothing changed: stay on the current primitive and request it),
/// or a negative error code (nothing changed).
///
/// # Safety
/// See the module documentation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn safeswitch_guard_request(g: *mut Guard, p: u32) -> i32 {
    // SAFETY: forwarded from the caller.
    answer(unsafe { guard_mut(g) }.and_then(|guard| guard.request(p)))
}

/// One stride in one call: runs `p` if ADT allows it, else stays on the current primitive.
/// Returns the primitive to run this stride (≥ 0) or a negative error code (nothing changed).
///
/// # Safety
/// See the module documentation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn safeswitch_guard_stride(g: *mut Guard, p: u32) -> i32 {
    // SAFETY: forwarded from the caller.
    match unsafe { guard_mut(g) }.and_then(|guard| guard.stride(p)) {
        Ok(q) => index(q),
        Err(e) => e.code(),
    }
}

/// Whether a request of `p` would be granted now (1 / 0), without changing anything, or a
/// negative error code.
///
/// # Safety
/// See the module documentation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn safeswitch_guard_may_run(g: *const Guard, p: u32) -> i32 {
    // SAFETY: forwarded from the caller.
    answer(unsafe { guard_ref(g) }.and_then(|guard| guard.may_run(p)))
}

/// The primitive running now (≥ 0), or a negative error code.
///
/// # Safety
/// See the module documentation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn safeswitch_guard_current(g: *const Guard) -> i32 {
    // SAFETY: forwarded from the caller.
    match unsafe { guard_ref(g) } {
        Ok(guard) => index(guard.current()),
        Err(e) => e.code(),
    }
}

/// `sizeof(safeswitch_guard)` as this library sees it, to check the header against.
#[unsafe(no_mangle)]
pub extern "C" fn safeswitch_guard_size() -> usize {
    core::mem::size_of::<Guard>()
}

/// `_Alignof(safeswitch_guard)` as this library sees it, to check the header against.
#[unsafe(no_mangle)]
pub extern "C" fn safeswitch_guard_align() -> usize {
    core::mem::align_of::<Guard>()
}
