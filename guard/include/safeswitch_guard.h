/*
 * safeswitch_guard.h: the run-time guard of a safeswitch certificate, for C and C++.
 *
 * Each stride, a gait supervisor asks the guard whether it may run primitive p (an index
 * 0..n-1; the names stay on the caller's side). The guard answers exactly as the token bucket of
 * the certified average-dwell-time constraint ADT(N0, Na = na_num/na_den) that `safeswitch
 * simulate` uses, and never grants a switch that would break it. Integers only, no allocation:
 * the guard lives in a `safeswitch_guard` the caller provides.
 *
 * Link: libsafeswitch_guard_c.a or libsafeswitch_guard_c.so, built by
 *   cargo build --release -p safeswitch-guard-capi
 * into target/release/. With the static library also link -lpthread -ldl -lm (it contains
 * Rust's std, used only for its panic handler; the guard's functions never panic).
 *
 * Strides: `initial` is the primitive of stride 0 (no switch is charged for it). Every GRANTED
 * request is one stride. A REFUSED request changes nothing: stay on the current primitive and
 * request it (always granted) -- or call safeswitch_guard_stride, which does both.
 *
 * Thread safety: none; one guard per supervisor thread, or a lock around the calls.
 * Every function refuses a null or misaligned pointer (SAFESWITCH_GUARD_ERR_POINTER) and a
 * state no guard can reach, e.g. zero-filled or never-initialised storage
 * (SAFESWITCH_GUARD_ERR_STATE); an error changes nothing, except a failed init, which leaves
 * the storage in a state every other call refuses.
 */
#ifndef SAFESWITCH_GUARD_H
#define SAFESWITCH_GUARD_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The guard's state: read it for logging, never write it. Same layout as the Rust
 * `safeswitch_guard::Guard` (checked by safeswitch_guard_size / safeswitch_guard_align). */
typedef struct safeswitch_guard {
    uint64_t capacity;     /* N0 * na_num: the full bucket, in units of 1/na_num token */
    uint64_t refill;       /* na_den, added each stride */
    uint64_t charge;       /* na_num, taken by each switch */
    uint64_t tokens;       /* now; a switch is granted iff tokens + refill >= charge */
    uint32_t n_primitives;
    uint32_t current;      /* the primitive running now */
} safeswitch_guard;

#define SAFESWITCH_GUARD_OK 0
#define SAFESWITCH_GUARD_GRANTED 1
#define SAFESWITCH_GUARD_REFUSED 0

#define SAFESWITCH_GUARD_ERR_POINTER (-1)   /* null or misaligned pointer */
#define SAFESWITCH_GUARD_ERR_PRIMITIVES (-2) /* n_primitives is 0 or above INT32_MAX */
#define SAFESWITCH_GUARD_ERR_RANGE (-3)     /* primitive index >= n_primitives */
#define SAFESWITCH_GUARD_ERR_DWELL (-4)     /* na_num == 0 or na_den == 0 */
#define SAFESWITCH_GUARD_ERR_OVERFLOW (-5)  /* n0 * na_num + na_den exceeds UINT64_MAX */
#define SAFESWITCH_GUARD_ERR_STATE (-6)     /* not a state a guard can reach */

/* Builds a guard for ADT(n0, na_num/na_den) over n_primitives primitives, running `initial`,
 * into *g (uninitialised storage is fine). Returns SAFESWITCH_GUARD_OK or an error code. Take
 * n0, na_num, na_den from a verified certificate (`safeswitch verify` prints them). */
int safeswitch_guard_init(safeswitch_guard *g, uint64_t n0, uint64_t na_num, uint64_t na_den,
                          uint32_t n_primitives, uint32_t initial);

/* One stride on primitive p, if ADT allows it: GRANTED (the stride is counted, the guard now
 * runs p; requesting the current primitive is always granted), REFUSED (nothing changed), or an
 * error code (nothing changed). */
int safeswitch_guard_request(safeswitch_guard *g, uint32_t p);

/* One stride in one call: p if ADT allows it, else the current primitive. Returns the
 * primitive to run this stride (>= 0) or an error code (nothing changed). */
int safeswitch_guard_stride(safeswitch_guard *g, uint32_t p);

/* Whether safeswitch_guard_request(g, p) would be granted now (1 / 0), changing nothing; or an
 * error code. */
int safeswitch_guard_may_run(const safeswitch_guard *g, uint32_t p);

/* The primitive running now (>= 0), or an error code. */
int safeswitch_guard_current(const safeswitch_guard *g);

/* sizeof and _Alignof of safeswitch_guard as the library sees them (to check this header). */
size_t safeswitch_guard_size(void);
size_t safeswitch_guard_align(void);

#ifdef __cplusplus
}
#endif

#endif /* SAFESWITCH_GUARD_H */
