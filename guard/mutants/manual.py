#!/usr/bin/env python3
"""Hand-made mutants of the code cargo-mutants does not mutate (functions named `new`, and
`unsafe fn`s: the C entry points). Each mutant is applied alone to the source, the guard crate's
tests run (`cargo test --release -p safeswitch-guard`), the source is restored. Run from the
workspace root; prints one line per mutant and the counts."""
import pathlib, subprocess, sys

BODY = "{\n    // SAFETY: forwarded from the caller.\n"
MUTANTS = [
    # Guard::new
    ("guard/src/guard.rs", "if primitives == 0 || primitives > MAX_PRIMITIVES", "if primitives != 0 || primitives > MAX_PRIMITIVES"),
    ("guard/src/guard.rs", "if primitives == 0 || primitives > MAX_PRIMITIVES", "if primitives == 0 && primitives > MAX_PRIMITIVES"),
    ("guard/src/guard.rs", "if primitives == 0 || primitives > MAX_PRIMITIVES", "if primitives == 0 || primitives >= MAX_PRIMITIVES"),
    ("guard/src/guard.rs", "if primitives == 0 || primitives > MAX_PRIMITIVES", "if primitives == 0 || primitives == MAX_PRIMITIVES"),
    ("guard/src/guard.rs", "if primitives == 0 || primitives > MAX_PRIMITIVES", "if primitives == 0 || primitives < MAX_PRIMITIVES"),
    ("guard/src/guard.rs", "if initial >= primitives {", "if initial < primitives {"),
    ("guard/src/guard.rs", "if initial >= primitives {", "if initial > primitives {"),
    ("guard/src/guard.rs", "if initial >= primitives {", "if initial == primitives {"),
    ("guard/src/guard.rs", "                current: initial,\n            }),", "                current: 0,\n            }),"),
    # TokenBucket::new
    ("guard/src/bucket.rs", "let a = if na_num == 0 { 1 }", "let a = if na_num != 0 { 1 }"),
    ("guard/src/bucket.rs", "let capacity = n0 as u64 * a;", "let capacity = n0 as u64 + a;"),
    ("guard/src/bucket.rs", "let capacity = n0 as u64 * a;", "let capacity = n0 as u64 / a;"),
    ("guard/src/bucket.rs", "            refill: na_den as u64,\n            charge: a,\n            tokens: capacity,", "            refill: na_den as u64,\n            charge: a,\n            tokens: 0,"),
    # TokenBucket::try_new: the overflow checks (let-else, not mutated by cargo-mutants)
    ("guard/src/bucket.rs", "if capacity.checked_add(na_den).is_none() {", "if false {"),
    ("guard/src/bucket.rs", "let Some(capacity) = n0.checked_mul(na_num) else {", "let Some(capacity) = Some(n0.wrapping_mul(na_num)) else {"),
    # TokenBucket::after: the checked subtraction and the cap
    ("guard/src/bucket.rs", "filled.checked_sub(self.charge)?", "filled.saturating_sub(self.charge)"),
    ("guard/src/bucket.rs", "Some(charged.min(self.capacity))", "Some(charged)"),
    # ffi: pointer checks, state checks, each entry point's body
    ("guard/src/ffi.rs", "if g.is_null() || !g.is_aligned() {", "if g.is_null() && !g.is_aligned() {"),
    ("guard/src/ffi.rs", "if g.is_null() || !g.is_aligned() {", "if g.is_null() || g.is_aligned() {"),
    ("guard/src/ffi.rs", "if g.is_null() || !g.is_aligned() {", "if g.is_null() {"),
    ("guard/src/ffi.rs", "unsafe fn guard_ref<'a>(g: *const Guard) -> Result<&'a Guard, GuardError> {\n    if !g.is_aligned() {", "unsafe fn guard_ref<'a>(g: *const Guard) -> Result<&'a Guard, GuardError> {\n    if false {"),
    ("guard/src/ffi.rs", "unsafe fn guard_mut<'a>(g: *mut Guard) -> Result<&'a mut Guard, GuardError> {\n    if !g.is_aligned() {", "unsafe fn guard_mut<'a>(g: *mut Guard) -> Result<&'a mut Guard, GuardError> {\n    if false {"),
    ("guard/src/ffi.rs", "let guard = unsafe { g.as_ref() }.ok_or(GuardError::BadPointer)?;\n    if guard.is_consistent() {", "let guard = unsafe { g.as_ref() }.ok_or(GuardError::BadPointer)?;\n    if true {"),
    ("guard/src/ffi.rs", "let guard = unsafe { g.as_mut() }.ok_or(GuardError::BadPointer)?;\n    if guard.is_consistent() {", "let guard = unsafe { g.as_mut() }.ok_or(GuardError::BadPointer)?;\n    if true {"),
    ("guard/src/ffi.rs", "Err(e) => (Guard::INVALID, e.code()),", "Err(e) => return e.code(),"),
    ("guard/src/ffi.rs", "    unsafe { g.write(value) };\n    code", "    let _ = value;\n    code"),
    ("guard/src/ffi.rs", "    unsafe { g.write(value) };\n    code", "    unsafe { g.write(value) };\n    SAFESWITCH_GUARD_OK"),
    ("guard/src/ffi.rs", "pub unsafe extern \"C\" fn safeswitch_guard_request(g: *mut Guard, p: u32) -> i32 " + BODY, "pub unsafe extern \"C\" fn safeswitch_guard_request(g: *mut Guard, p: u32) -> i32 {\n    return SAFESWITCH_GUARD_GRANTED;\n"),
    ("guard/src/ffi.rs", "pub unsafe extern \"C\" fn safeswitch_guard_request(g: *mut Guard, p: u32) -> i32 " + BODY, "pub unsafe extern \"C\" fn safeswitch_guard_request(g: *mut Guard, p: u32) -> i32 {\n    return SAFESWITCH_GUARD_REFUSED;\n"),
    ("guard/src/ffi.rs", "pub unsafe extern \"C\" fn safeswitch_guard_stride(g: *mut Guard, p: u32) -> i32 " + BODY, "pub unsafe extern \"C\" fn safeswitch_guard_stride(g: *mut Guard, p: u32) -> i32 {\n    return p as i32;\n"),
    ("guard/src/ffi.rs", "pub unsafe extern \"C\" fn safeswitch_guard_stride(g: *mut Guard, p: u32) -> i32 " + BODY, "pub unsafe extern \"C\" fn safeswitch_guard_stride(g: *mut Guard, p: u32) -> i32 {\n    return 0;\n"),
    ("guard/src/ffi.rs", "pub unsafe extern \"C\" fn safeswitch_guard_may_run(g: *const Guard, p: u32) -> i32 " + BODY, "pub unsafe extern \"C\" fn safeswitch_guard_may_run(g: *const Guard, p: u32) -> i32 {\n    return 1;\n"),
    ("guard/src/ffi.rs", "pub unsafe extern \"C\" fn safeswitch_guard_may_run(g: *const Guard, p: u32) -> i32 " + BODY, "pub unsafe extern \"C\" fn safeswitch_guard_may_run(g: *const Guard, p: u32) -> i32 {\n    return 0;\n"),
    ("guard/src/ffi.rs", "pub unsafe extern \"C\" fn safeswitch_guard_current(g: *const Guard) -> i32 " + BODY, "pub unsafe extern \"C\" fn safeswitch_guard_current(g: *const Guard) -> i32 {\n    return 0;\n"),
    ("guard/src/ffi.rs", "Ok(q) => index(q),", "Ok(_) => 0,"),
    ("guard/src/ffi.rs", "Ok(guard) => index(guard.current()),", "Ok(_) => 0,"),
]

def main():
    existing = set(pathlib.Path("guard/tests").glob("*.proptest-regressions"))
    caught = missed = 0
    for i, (path, old, new) in enumerate(MUTANTS, 1):
        f = pathlib.Path(path)
        src = f.read_text()
        assert src.count(old) == 1, f"mutant {i}: {old!r} occurs {src.count(old)} times in {path}"
        try:
            f.write_text(src.replace(old, new))
            r = subprocess.run(["cargo", "test", "--release", "-p", "safeswitch-guard", "--quiet"],
                               capture_output=True, text=True)
        finally:
            f.write_text(src)
            # proptest records the failures a mutant causes; they are not regressions
            for seeds in set(pathlib.Path("guard/tests").glob("*.proptest-regressions")) - existing:
                seeds.unlink()
        ok = r.returncode != 0
        caught += ok
        missed += not ok
        what = new.strip().splitlines()[-1].strip()
        print(f"{'caught' if ok else 'MISSED'}  {i:2}  {path}: {what}", flush=True)
    print(f"{len(MUTANTS)} hand-made mutants: {caught} caught, {missed} missed")
    sys.exit(1 if missed else 0)

main()
