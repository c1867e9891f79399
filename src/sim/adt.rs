//! Average dwell time in discrete time, exactly.
//!
//! A switch happens at step `m ≥ 1` when `σ(m) ≠ σ(m−1)`; `N(i, k)` counts the switches at
//! steps `i+1, …, k`. σ satisfies ADT(N0, Na) when `N(i, k) ≤ N0 + (k − i)/Na` for all `i < k`.
//! With `E_k = max_{i ≤ k} (N(i, k) − (k − i)/Na)` one has `E_0 = 0` and
//! `E_k = max(0, E_{k−1} + s_k − 1/Na)`, so ADT holds iff `E_k ≤ N0` for every `k`. In tokens
//! `T_k = N0 − E_k`: a bucket of capacity `N0`, starting full, refilled by `1/Na` and charged 1
//! per switch in the same step, then capped at `N0`, must never be negative
//! (`proofs/dwell-time.md`). For `Na = a/b` everything is scaled by `a`, so the bucket is
//! integer arithmetic: capacity `N0·a`, refill `b`, charge `a`. The bucket itself lives in
//! `safeswitch-guard` (`no_std`, shared with the run-time guard); the signal-level helpers here.

/// The token bucket of ADT(N0, a/b), in units of `1/a` token: the run-time guard's
/// implementation (crate `safeswitch-guard`), so that `simulate` and a robot's supervisor
/// decide every switch by the same code.
pub use safeswitch_guard::TokenBucket;

/// Switch indicators `s_m` (`m = 1 … len−1`) of a signal.
pub fn switches(signal: &[usize]) -> Vec<bool> {
    signal.windows(2).map(|w| w[0] != w[1]).collect()
}

/// ADT by the token bucket, on switch indicators (`s[0]` is the switch at step 1).
pub fn admissible(s: &[bool], n0: u32, na_num: u32, na_den: u32) -> bool {
    let mut bucket = TokenBucket::new(n0, na_num, na_den);
    s.iter().all(|&x| bucket.step(x))
}

/// ADT by its definition, over every window: `a·N(i,k) ≤ a·N0 + (k − i)·b`. Quadratic; for
/// tests.
pub fn admissible_by_definition(s: &[bool], n0: u32, na_num: u32, na_den: u32) -> bool {
    let (a, b) = (u64::from(na_num.max(1)), u64::from(na_den));
    for i in 0..s.len() {
        let mut count = 0u64;
        for (len, &x) in s[i..].iter().enumerate() {
            count += u64::from(x);
            let steps = len as u64 + 1;
            if a * count > a * u64::from(n0) + steps * b {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bucket_is_the_guards() {
        let b: safeswitch_guard::TokenBucket = TokenBucket::new(1, 3, 1);
        assert_eq!(b, safeswitch_guard::TokenBucket::try_new(1, 3, 1).unwrap());
    }

    #[test]
    fn bucket_and_definition_on_a_known_signal() {
        // ADT(1, 3/1): switches at steps 1 and 3 are fine, a third at step 5 is not
        // (3 > 1 + 5/3), at step 6 it is (3 ≤ 1 + 6/3).
        let ok = switches(&[0, 1, 1, 0, 0, 0, 2]);
        let bad = switches(&[0, 1, 1, 0, 0, 2]);
        assert_eq!(ok, [true, false, true, false, false, true]);
        assert!(admissible(&ok, 1, 3, 1) && admissible_by_definition(&ok, 1, 3, 1));
        assert!(!admissible(&bad, 1, 3, 1) && !admissible_by_definition(&bad, 1, 3, 1));
    }

    /// ADT(N0, a/b) straight from its definition, by other means than `admissible_by_definition`:
    /// prefix counts, and `N(i, k) ≤ N0 + (k − i)·b/a` compared as `a·N(i, k) − a·N0 ≤ (k − i)·b`
    /// in signed integers, over every pair of step indices `0 ≤ i < k ≤ len`.
    fn reference(s: &[bool], n0: i64, a: i64, b: i64) -> bool {
        let mut prefix = vec![0i64];
        for &x in s {
            prefix.push(prefix.last().unwrap() + i64::from(x));
        }
        (0..=s.len())
            .all(|k| (0..k).all(|i| a * (prefix[k] - prefix[i]) - a * n0 <= (k - i) as i64 * b))
    }

    #[test]
    fn bucket_and_definition_agree_with_the_reference_on_every_short_signal() {
        // every switch pattern of up to 10 steps, N0 = 0…3, Na = a/b with a, b = 1…4: 2046
        // patterns × 64 classes, each decided by the definition, the bucket and the reference
        let (mut yes, mut no) = (0, 0);
        for len in 1..=10usize {
            for bits in 0u32..(1 << len) {
                let s: Vec<bool> = (0..len).map(|j| bits >> j & 1 == 1).collect();
                for n0 in 0..4u32 {
                    for a in 1..5u32 {
                        for b in 1..5u32 {
                            let want = reference(&s, n0.into(), a.into(), b.into());
                            assert_eq!(
                                admissible_by_definition(&s, n0, a, b),
                                want,
                                "{s:?} {n0} {a}/{b}"
                            );
                            assert_eq!(admissible(&s, n0, a, b), want, "{s:?} {n0} {a}/{b}");
                            if want { yes += 1 } else { no += 1 }
                        }
                    }
                }
            }
        }
        // both verdicts are common (the classes are neither all-admitting nor all-refusing)
        assert!(yes > 20_000 && no > 20_000, "{yes} admissible, {no} not");
    }

    #[test]
    fn switches_marks_each_change_of_primitive() {
        assert_eq!(switches(&[]), Vec::<bool>::new());
        assert_eq!(switches(&[2]), Vec::<bool>::new());
        assert_eq!(
            switches(&[0, 0, 1, 2, 2, 0]),
            [false, true, true, false, true]
        );
    }
}
