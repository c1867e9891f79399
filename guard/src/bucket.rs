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
//!
//! Overflow: every constructor ensures `capacity + refill ≤ u64::MAX`, and the tokens never
//! exceed the capacity, so `tokens + refill` never overflows; it is computed with `checked_add`
//! all the same, and an overflow would refuse the step rather than wrap.

use crate::GuardError;

/// The token bucket of ADT(N0, a/b), in units of `1/a` token: four integers.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TokenBucket {
    capacity: u64,
    refill: u64,
    charge: u64,
    tokens: u64,
}

impl TokenBucket {
    /// All zeros (zero charge): not consistent, see [`TokenBucket::is_consistent`].
    pub(crate) const ZERO: TokenBucket = TokenBucket {
        capacity: 0,
        refill: 0,
        charge: 0,
        tokens: 0,
    };

    /// `n0` switches of chatter, average dwell time `na_num/na_den` steps, bucket full. A zero
    /// `na_num` is read as 1 (a stricter bound); a zero `na_den` allows `n0` switches in all.
    /// Cannot overflow: `n0·a + b ≤ (2³² − 1)² + 2³² − 1 < 2⁶⁴`. Use [`TokenBucket::try_new`]
    /// for values from outside.
    pub const fn new(n0: u32, na_num: u32, na_den: u32) -> Self {
        let a = if na_num == 0 { 1 } else { na_num as u64 };
        let capacity = n0 as u64 * a;
        TokenBucket {
            capacity,
            refill: na_den as u64,
            charge: a,
            tokens: capacity,
        }
    }

    /// The bucket of ADT(`n0`, `na_num/na_den`), full; refuses a zero `na_num` or `na_den`
    /// ([`GuardError::BadDwell`]) and numbers with `n0·na_num + na_den > u64::MAX`
    /// ([`GuardError::Overflow`]).
    pub const fn try_new(n0: u64, na_num: u64, na_den: u64) -> Result<Self, GuardError> {
        if na_num == 0 || na_den == 0 {
            return Err(GuardError::BadDwell);
        }
        let Some(capacity) = n0.checked_mul(na_num) else {
            return Err(GuardError::Overflow);
        };
        if capacity.checked_add(na_den).is_none() {
            return Err(GuardError::Overflow);
        }
        Ok(TokenBucket {
            capacity,
            refill: na_den,
            charge: na_num,
            tokens: capacity,
        })
    }

    /// The tokens after one more step (`switch`: σ changes at it), or `None` if the step would
    /// break ADT (or, impossible for a bucket from a constructor, overflow).
    fn after(&self, switch: bool) -> Option<u64> {
        let filled = self.tokens.checked_add(self.refill)?;
        let charged = if switch {
            filled.checked_sub(self.charge)?
        } else {
            filled
        };
        Some(charged.min(self.capacity))
    }

    /// Whether a switch at the next step keeps the bucket non-negative.
    pub fn can_switch(&self) -> bool {
        self.after(true).is_some()
    }

    /// Advances one step; `switch` says whether σ changes at this step. Returns `false` (and
    /// leaves the bucket unchanged) if that would violate ADT. A step without a switch always
    /// succeeds.
    pub fn step(&mut self, switch: bool) -> bool {
        match self.after(switch) {
            Some(tokens) => {
                self.tokens = tokens;
                true
            }
            None => false,
        }
    }

    /// The tokens now, in units of `1/a` (`a` = the numerator of Na).
    pub const fn tokens(&self) -> u64 {
        self.tokens
    }

    /// `N0·a`, the full bucket.
    pub const fn capacity(&self) -> u64 {
        self.capacity
    }

    /// `b`, the refill per step.
    pub const fn refill(&self) -> u64 {
        self.refill
    }

    /// `a`, the charge per switch.
    pub const fn charge(&self) -> u64 {
        self.charge
    }

    /// Whether the four integers could have come from a constructor and steps: a positive
    /// charge, tokens within the capacity, `capacity + refill` representable. For state that
    /// crossed the C ABI (see [`crate::ffi`]).
    pub const fn is_consistent(&self) -> bool {
        self.charge != 0
            && self.tokens <= self.capacity
            && self.capacity.checked_add(self.refill).is_some()
    }
}
