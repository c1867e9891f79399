//! The C ABI from Rust, on storage laid out as the header declares it (`Raw` mirrors
//! `struct safeswitch_guard`), so that corrupted and zeroed states can be written as C would.

use safeswitch_guard::ffi::*;
use safeswitch_guard::{Guard, MAX_PRIMITIVES};
use std::mem::MaybeUninit;

/// `struct safeswitch_guard` of `include/safeswitch_guard.h`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Raw {
    capacity: u64,
    refill: u64,
    charge: u64,
    tokens: u64,
    n_primitives: u32,
    current: u32,
}

const POINTER: i32 = -1;
const PRIMITIVES: i32 = -2;
const RANGE: i32 = -3;
const DWELL: i32 = -4;
const OVERFLOW: i32 = -5;
const STATE: i32 = -6;

fn ptr(r: &mut Raw) -> *mut Guard {
    (r as *mut Raw).cast()
}

fn init(n0: u64, a: u64, b: u64, n: u32, initial: u32) -> (i32, Raw) {
    let mut raw = MaybeUninit::<Raw>::uninit();
    // SAFETY: writable, aligned storage of the header's layout.
    let code = unsafe { safeswitch_guard_init(raw.as_mut_ptr().cast(), n0, a, b, n, initial) };
    // SAFETY: `init` writes the whole struct whatever it returns.
    (code, unsafe { raw.assume_init() })
}

/// Every call on `raw` (request, stride, may_run, current), and whether `raw` was left as is.
fn all_calls(raw: &mut Raw, p: u32) -> ([i32; 4], bool) {
    let before = *raw;
    // SAFETY: `raw` is a live, aligned, unaliased `Raw`, the header's layout.
    let codes = unsafe {
        [
            safeswitch_guard_request(ptr(raw), p),
            safeswitch_guard_stride(ptr(raw), p),
            safeswitch_guard_may_run(ptr(raw), p),
            safeswitch_guard_current(ptr(raw)),
        ]
    };
    (codes, *raw == before)
}

#[test]
fn layout_matches_the_header() {
    assert_eq!(safeswitch_guard_size(), std::mem::size_of::<Raw>());
    assert_eq!(safeswitch_guard_align(), std::mem::align_of::<Raw>());
    assert_eq!((safeswitch_guard_size(), safeswitch_guard_align()), (40, 8));
    let (code, raw) = init(2, 5, 3, 4, 1);
    assert_eq!(code, SAFESWITCH_GUARD_OK);
    let expect = Raw {
        capacity: 10,
        refill: 3,
        charge: 5,
        tokens: 10,
        n_primitives: 4,
        current: 1,
    };
    assert_eq!(raw, expect);
    assert_eq!(
        (
            SAFESWITCH_GUARD_GRANTED,
            SAFESWITCH_GUARD_REFUSED,
            SAFESWITCH_GUARD_OK
        ),
        (1, 0, 0)
    );
}

/// The hand-computed sequence of the C test, ADT(1, 3/1).
#[test]
fn known_sequence() {
    let (code, mut g) = init(1, 3, 1, 3, 0);
    assert_eq!(code, 0);
    let g = ptr(&mut g);
    // SAFETY: `g` points to a live, initialised guard used only here.
    unsafe {
        assert_eq!(safeswitch_guard_request(g, 0), 1);
        assert_eq!(safeswitch_guard_may_run(g, 1), 1);
        assert_eq!(safeswitch_guard_request(g, 1), 1);
        assert_eq!(safeswitch_guard_current(g), 1);
        assert_eq!(safeswitch_guard_may_run(g, 2), 0);
        assert_eq!(safeswitch_guard_request(g, 2), 0);
        assert_eq!(safeswitch_guard_current(g), 1);
        assert_eq!(safeswitch_guard_request(g, 1), 1);
        assert_eq!(safeswitch_guard_request(g, 0), 1);
        assert_eq!(safeswitch_guard_stride(g, 2), 0);
        assert_eq!(safeswitch_guard_stride(g, 2), 0);
        assert_eq!(safeswitch_guard_stride(g, 2), 2);
        assert_eq!(safeswitch_guard_current(g), 2);
        assert_eq!((*g).bucket().tokens(), 0);
    }
}

#[test]
fn construction_errors_leave_an_invalid_state() {
    for (args, code) in [
        ((1, 1, 1, 0, 0), PRIMITIVES),
        ((1, 1, 1, MAX_PRIMITIVES + 1, 0), PRIMITIVES),
        ((1, 1, 1, 3, 3), RANGE),
        ((1, 1, 1, 3, 4), RANGE),
        ((1, 0, 1, 3, 0), DWELL),
        ((1, 1, 0, 3, 0), DWELL),
        ((u64::MAX, 2, 1, 3, 0), OVERFLOW),
        ((u64::MAX - 1, 1, 2, 3, 0), OVERFLOW),
    ] {
        let (n0, a, b, n, initial) = args;
        // A failed init over a working guard: the storage is zeroed, so it refuses everything.
        let (_, mut raw) = init(2, 3, 1, 3, 1);
        // SAFETY: `raw` is live, aligned, unaliased storage of the header's layout.
        let got = unsafe { safeswitch_guard_init(ptr(&mut raw), n0, a, b, n, initial) };
        assert_eq!(got, code, "{args:?}");
        assert_eq!(raw, Raw::default(), "a failed init zeroes the storage");
        assert_eq!(all_calls(&mut raw, 0), ([STATE; 4], true));
    }
    let (code, mut raw) = init(u64::MAX - 1, 1, 1, MAX_PRIMITIVES, MAX_PRIMITIVES - 1);
    assert_eq!(code, 0, "the largest numbers that fit");
    let (codes, _) = all_calls(&mut raw, 0);
    assert_eq!(codes, [1, 0, 1, 0]);
    // SAFETY: a null pointer is refused before any access.
    assert_eq!(
        unsafe { safeswitch_guard_init(std::ptr::null_mut(), 1, 1, 1, 2, 0) },
        POINTER
    );
}

#[test]
fn bad_pointers_are_refused() {
    // SAFETY: null pointers are refused before any access.
    unsafe {
        assert_eq!(safeswitch_guard_request(std::ptr::null_mut(), 0), POINTER);
        assert_eq!(safeswitch_guard_stride(std::ptr::null_mut(), 0), POINTER);
        assert_eq!(safeswitch_guard_may_run(std::ptr::null(), 0), POINTER);
        assert_eq!(safeswitch_guard_current(std::ptr::null()), POINTER);
    }
    // A misaligned pointer into a valid buffer: refused before any access, buffer untouched.
    let mut buffer = [0xa5u8; 64];
    let misaligned = buffer
        .as_mut_ptr()
        .wrapping_add(1 + (8 - buffer.as_ptr() as usize % 8) % 8);
    let g: *mut Guard = misaligned.cast();
    // SAFETY: misaligned pointers are refused before any access.
    unsafe {
        assert_eq!(safeswitch_guard_init(g, 1, 1, 1, 2, 0), POINTER);
        assert_eq!(safeswitch_guard_request(g, 0), POINTER);
        assert_eq!(safeswitch_guard_stride(g, 0), POINTER);
        assert_eq!(safeswitch_guard_may_run(g, 0), POINTER);
        assert_eq!(safeswitch_guard_current(g), POINTER);
    }
    assert_eq!(buffer, [0xa5; 64]);
}

#[test]
fn out_of_range_changes_nothing() {
    let (_, mut raw) = init(1, 2, 1, 3, 1);
    for p in [3, 4, u32::MAX] {
        let (codes, unchanged) = all_calls(&mut raw, p);
        assert_eq!(codes, [RANGE, RANGE, RANGE, 1]);
        assert!(unchanged);
    }
}

/// States no guard reaches are refused by every call (and left as they are); the boundary
/// states next to them are accepted.
#[test]
fn inconsistent_states_are_refused() {
    let (_, good) = init(2, 3, 1, 3, 1);
    let bad: [fn(&mut Raw); 6] = [
        |r| *r = Raw::default(),
        |r| r.tokens = r.capacity + 1,
        |r| r.charge = 0,
        |r| r.current = r.n_primitives,
        |r| r.n_primitives = MAX_PRIMITIVES + 1,
        |r| {
            r.capacity = u64::MAX;
            r.tokens = 0;
        },
    ];
    for (i, corrupt) in bad.iter().enumerate() {
        let mut raw = good;
        corrupt(&mut raw);
        assert_eq!(all_calls(&mut raw, 0), ([STATE; 4], true), "corruption {i}");
    }
    let fine: [fn(&mut Raw); 4] = [
        |r| r.tokens = r.capacity,
        |r| r.current = r.n_primitives - 1,
        |r| {
            r.n_primitives = MAX_PRIMITIVES;
            r.current = MAX_PRIMITIVES - 1;
        },
        |r| {
            r.capacity = u64::MAX - 1;
            r.tokens = 0;
        },
    ];
    for (i, edit) in fine.iter().enumerate() {
        let mut raw = good;
        edit(&mut raw);
        let (codes, _) = all_calls(&mut raw, 0);
        assert!(
            codes.iter().all(|&c| c >= 0),
            "boundary state {i}: {codes:?}"
        );
    }
}

#[test]
fn current_and_stride_return_indices() {
    let (_, mut raw) = init(5, 1, 1, 7, 6);
    // SAFETY: live, aligned, unaliased, initialised.
    unsafe {
        assert_eq!(safeswitch_guard_current(ptr(&mut raw)), 6);
        assert_eq!(safeswitch_guard_stride(ptr(&mut raw), 4), 4);
        assert_eq!(safeswitch_guard_current(ptr(&mut raw)), 4);
    }
    assert_eq!(raw.current, 4);
}
