/* The guard through its C ABI: compiled and run by guard/capi/tests/c_abi.rs.
 * Exit status 0 iff every check passed; each failure is printed with its line. */
#include "safeswitch_guard.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>

static int failures = 0;
static int checks = 0;

#define CHECK_EQ(got, want)                                                                  \
    do {                                                                                     \
        long long got_ = (long long)(got), want_ = (long long)(want);                        \
        checks++;                                                                            \
        if (got_ != want_) {                                                                 \
            fprintf(stderr, "guard_test.c:%d: %s = %lld, expected %lld\n", __LINE__, #got,   \
                    got_, want_);                                                            \
            failures++;                                                                      \
        }                                                                                    \
    } while (0)

/* ADT(n0, a/b) by its definition over every window of the switch indicators s[0..len):
 * b-scaled, a * N(i, k) <= a * n0 + (k - i) * b. */
static int admissible_by_definition(const int *s, int len, uint64_t n0, uint64_t a, uint64_t b) {
    for (int i = 0; i < len; i++) {
        uint64_t count = 0;
        for (int k = i; k < len; k++) {
            count += (uint64_t)s[k];
            if (a * count > a * n0 + (uint64_t)(k - i + 1) * b) return 0;
        }
    }
    return 1;
}

static void layout(void) {
    CHECK_EQ(safeswitch_guard_size(), sizeof(safeswitch_guard));
    CHECK_EQ(safeswitch_guard_align(), _Alignof(safeswitch_guard));
}

/* ADT(1, 3/1), three primitives, starting on 0: a hand-computed sequence (stride numbers
 * counted from the first switch). */
static void known_sequence(void) {
    safeswitch_guard g;
    CHECK_EQ(safeswitch_guard_init(&g, 1, 3, 1, 3, 0), SAFESWITCH_GUARD_OK);
    CHECK_EQ(safeswitch_guard_current(&g), 0);
    CHECK_EQ(g.tokens, 3);
    /* stride 0 -> 1 without a switch: granted, the bucket stays full (capped at N0 * a) */
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_GRANTED);
    CHECK_EQ(g.tokens, 3);
    CHECK_EQ(g.capacity, 3);
    /* next stride: the bucket is full, a switch is granted (tokens 3 + 1 - 3 = 1) */
    CHECK_EQ(safeswitch_guard_may_run(&g, 1), 1);
    CHECK_EQ(safeswitch_guard_request(&g, 1), SAFESWITCH_GUARD_GRANTED);
    CHECK_EQ(safeswitch_guard_current(&g), 1);
    CHECK_EQ(g.tokens, 1);
    /* stride 2: 1 + 1 < 3, refused, and nothing changes */
    safeswitch_guard before = g;
    CHECK_EQ(safeswitch_guard_may_run(&g, 2), 0);
    CHECK_EQ(safeswitch_guard_request(&g, 2), SAFESWITCH_GUARD_REFUSED);
    CHECK_EQ(memcmp(&before, &g, sizeof g), 0);
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_REFUSED);
    CHECK_EQ(safeswitch_guard_current(&g), 1);
    /* staying is always granted and counts the stride */
    CHECK_EQ(safeswitch_guard_may_run(&g, 1), 1);
    CHECK_EQ(safeswitch_guard_request(&g, 1), SAFESWITCH_GUARD_GRANTED);
    CHECK_EQ(g.tokens, 2);
    /* stride 3: 2 + 1 >= 3, granted back to 0 */
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_GRANTED);
    CHECK_EQ(g.tokens, 0);
    /* strides 4, 5: stride() refuses 2 and stays on 0; stride 6: granted */
    CHECK_EQ(safeswitch_guard_stride(&g, 2), 0);
    CHECK_EQ(safeswitch_guard_stride(&g, 2), 0);
    CHECK_EQ(safeswitch_guard_stride(&g, 2), 2);
    CHECK_EQ(safeswitch_guard_current(&g), 2);
    CHECK_EQ(g.tokens, 0);
    /* staying when no switch is possible is still granted */
    CHECK_EQ(safeswitch_guard_request(&g, 2), SAFESWITCH_GUARD_GRANTED);
}

/* ADT(2, 5/2): switch whenever allowed for 20 strides; the pattern is the hand-computed one and
 * the signal is ADT by the definition, while one more switch at the first refusal is not. */
static void greedy(void) {
    const char *expected = "11101001010010100101";
    safeswitch_guard g;
    int s[20];
    CHECK_EQ(safeswitch_guard_init(&g, 2, 5, 2, 2, 1), SAFESWITCH_GUARD_OK);
    for (int k = 0; k < 20; k++) {
        int cur = safeswitch_guard_current(&g);
        int want = 1 - cur;
        int ran = safeswitch_guard_stride(&g, (uint32_t)want);
        s[k] = ran == want;
        CHECK_EQ(s[k], expected[k] - '0');
        CHECK_EQ(safeswitch_guard_current(&g), ran);
    }
    CHECK_EQ(admissible_by_definition(s, 20, 2, 5, 2), 1);
    s[3] = 1; /* the first refusal */
    CHECK_EQ(admissible_by_definition(s, 20, 2, 5, 2), 0);
}

static void errors(void) {
    safeswitch_guard g;
    /* construction */
    CHECK_EQ(safeswitch_guard_init(NULL, 1, 1, 1, 2, 0), SAFESWITCH_GUARD_ERR_POINTER);
    CHECK_EQ(safeswitch_guard_init(&g, 1, 1, 1, 0, 0), SAFESWITCH_GUARD_ERR_PRIMITIVES);
    CHECK_EQ(safeswitch_guard_init(&g, 1, 1, 1, 0x80000000u, 0), SAFESWITCH_GUARD_ERR_PRIMITIVES);
    CHECK_EQ(safeswitch_guard_init(&g, 1, 1, 1, 3, 3), SAFESWITCH_GUARD_ERR_RANGE);
    CHECK_EQ(safeswitch_guard_init(&g, 1, 0, 1, 3, 0), SAFESWITCH_GUARD_ERR_DWELL);
    CHECK_EQ(safeswitch_guard_init(&g, 1, 1, 0, 3, 0), SAFESWITCH_GUARD_ERR_DWELL);
    CHECK_EQ(safeswitch_guard_init(&g, UINT64_MAX, 2, 1, 3, 0), SAFESWITCH_GUARD_ERR_OVERFLOW);
    CHECK_EQ(safeswitch_guard_init(&g, UINT64_MAX - 1, 1, 2, 3, 0), SAFESWITCH_GUARD_ERR_OVERFLOW);
    /* after a failed init every call refuses */
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_ERR_STATE);
    CHECK_EQ(safeswitch_guard_stride(&g, 0), SAFESWITCH_GUARD_ERR_STATE);
    CHECK_EQ(safeswitch_guard_may_run(&g, 0), SAFESWITCH_GUARD_ERR_STATE);
    CHECK_EQ(safeswitch_guard_current(&g), SAFESWITCH_GUARD_ERR_STATE);
    /* the largest numbers that fit: n0 * a + b == UINT64_MAX */
    CHECK_EQ(safeswitch_guard_init(&g, UINT64_MAX - 1, 1, 1, 3, 2), SAFESWITCH_GUARD_OK);
    CHECK_EQ(safeswitch_guard_current(&g), 2);
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_GRANTED);
    /* null pointers */
    CHECK_EQ(safeswitch_guard_request(NULL, 0), SAFESWITCH_GUARD_ERR_POINTER);
    CHECK_EQ(safeswitch_guard_stride(NULL, 0), SAFESWITCH_GUARD_ERR_POINTER);
    CHECK_EQ(safeswitch_guard_may_run(NULL, 0), SAFESWITCH_GUARD_ERR_POINTER);
    CHECK_EQ(safeswitch_guard_current(NULL), SAFESWITCH_GUARD_ERR_POINTER);
    /* an out-of-range primitive is refused and changes nothing */
    CHECK_EQ(safeswitch_guard_init(&g, 1, 2, 1, 3, 1), SAFESWITCH_GUARD_OK);
    safeswitch_guard before = g;
    CHECK_EQ(safeswitch_guard_request(&g, 3), SAFESWITCH_GUARD_ERR_RANGE);
    CHECK_EQ(safeswitch_guard_request(&g, (uint32_t)-1), SAFESWITCH_GUARD_ERR_RANGE);
    CHECK_EQ(safeswitch_guard_stride(&g, 3), SAFESWITCH_GUARD_ERR_RANGE);
    CHECK_EQ(safeswitch_guard_may_run(&g, 3), SAFESWITCH_GUARD_ERR_RANGE);
    CHECK_EQ(memcmp(&before, &g, sizeof g), 0);
    /* zero-filled storage and corrupted states are refused */
    memset(&g, 0, sizeof g);
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_ERR_STATE);
    CHECK_EQ(safeswitch_guard_current(&g), SAFESWITCH_GUARD_ERR_STATE);
    g = before;
    g.tokens = g.capacity + 1;
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_ERR_STATE);
    g = before;
    g.charge = 0;
    CHECK_EQ(safeswitch_guard_request(&g, 0), SAFESWITCH_GUARD_ERR_STATE);
    g = before;
    g.current = 3;
    CHECK_EQ(safeswitch_guard_current(&g), SAFESWITCH_GUARD_ERR_STATE);
    g = before;
    CHECK_EQ(safeswitch_guard_current(&g), 1);
}

int main(void) {
    layout();
    known_sequence();
    greedy();
    errors();
    if (failures != 0) {
        fprintf(stderr, "guard_test: %d of %d checks failed\n", failures, checks);
        return 1;
    }
    printf("guard_test: all %d checks passed\n", checks);
    return 0;
}
