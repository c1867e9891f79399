//! Average dwell time in discrete time, exactly.
//!
//! A switch happens at step `m ≥ 1` when `σ(m) ≠ σ(m−1)`; `N(i, k)` counts the switches at
//! steps `i+1, …, k`. σ satisfies ADT(N0, Na) when `N(i, k) ≤ N0 + (k − i)/Na` for all `i < k`.
//! With `E_k = max_{i ≤ k} (N(i, k) − (k − i)/Na)` one has `E_0 = 0` and
//! `E_k = max(0, E_{k−1} + s_k − 1/Na)`, so ADT holds iff `E_k ≤ N0` for every `k`. In tokens
//! `T_k = N0 − E_k`: a bucket of capacity `N0`, starting full, refilled by `1/Na` and charged 1
//! per switch in the same step, then capped at `N0`, must never be negative
//! (`proofs/dwell-time.md`). For `Na = a/b` everything is scaled by `a`, so the bucket is
//! integer arithmetic: capacity `N0·a`, refill `b`, charge `a`.

/// The token bucket of ADT(N0, a/b), in units of `1/a` token.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TokenBucket {
    capacity: u64,
    refill: u64,
    charge: u64,
    tokens: u64,
}

impl TokenBucket {
    /// `n0` switches of chatter, average dwell time `na_num/na_den` steps.
    pub fn new(n0: u32, na_num: u32, na_den: u32) -> Self {
        let a = u64::from(na_num.max(1));
        let capacity = u64::from(n0) * a;
        TokenBucket {
            capacity,
            refill: u64::from(na_den),
            charge: a,
            tokens: capacity,
        }
    }

    /// Whether a switch at the next step keeps the bucket non-negative.
    pub fn can_switch(&self) -> bool {
        self.tokens + self.refill >= self.charge
    }

    /// Advances one step; `switch` says whether σ changes at this step. Returns `false` (and
    /// leaves the bucket unchanged) if that would violate ADT.
    pub fn step(&mut self, switch: bool) -> bool {
        let filled = self.tokens + self.refill;
        let after = if switch {
            match filled.checked_sub(self.charge) {
                Some(t) => t,
                None => return false,
            }
        } else {
            filled
        };
        self.tokens = after.min(self.capacity);
        true
    }
}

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
