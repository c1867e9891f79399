//! The guard: the current primitive and the token bucket of the certified ADT(N̄0, N̄a).

use crate::TokenBucket;

/// Why the guard refused to be built or to answer. The discriminants are the C error codes.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GuardError {
    /// A null or misaligned pointer (C ABI only).
    BadPointer = -1,
    /// No primitives, or more than `i32::MAX` (the C ABI returns indices as `int`).
    BadPrimitiveCount = -2,
    /// A primitive index (initial or requested) not below the number of primitives.
    OutOfRange = -3,
    /// N̄a = `na_num/na_den` with a zero numerator or denominator.
    BadDwell = -4,
    /// `N̄0·na_num + na_den` does not fit in 64 bits.
    Overflow = -5,
    /// The guard's integers are not a state the guard can reach: storage never initialised,
    /// zeroed, or overwritten (C ABI only).
    BadState = -6,
}

impl GuardError {
    /// The C error code (negative).
    pub const fn code(self) -> i32 {
        self as i32
    }
}

/// The most primitives a guard takes (indices are returned as a C `int`).
pub const MAX_PRIMITIVES: u32 = i32::MAX as u32;

/// Answers, each stride, "may the supervisor run primitive `p` now?" exactly as the ADT token
/// bucket, and never grants a switch that would break ADT(N̄0, N̄a). Six integers, `repr(C)`:
/// the C header declares the same struct so that C code can hold it without allocation.
///
/// Strides: the initial primitive is σ(0), chosen freely (no switch is charged for it). Each
/// *granted* request is one stride: the first decides σ(1), the next σ(2), and so on. A refused
/// request changes nothing; the supervisor then stays on [`Guard::current`], which it tells the
/// guard by requesting the current primitive (always granted), or it uses [`Guard::stride`],
/// which does both in one call. A stride the guard is not told about only makes it stricter
/// (inserting steps without a switch into an ADT signal keeps it ADT).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Guard {
    bucket: TokenBucket,
    primitives: u32,
    current: u32,
}

impl Guard {
    /// All zeros: no primitives, no charge; written by a failed C `init` so that every later
    /// call is refused.
    pub(crate) const INVALID: Guard = Guard {
        bucket: TokenBucket::ZERO,
        primitives: 0,
        current: 0,
    };

    /// A guard for ADT(`n0`, `na_num/na_den`) over `primitives` primitives (indices
    /// `0..primitives`), running `initial`, bucket full.
    pub const fn new(
        n0: u64,
        na_num: u64,
        na_den: u64,
        primitives: u32,
        initial: u32,
    ) -> Result<Guard, GuardError> {
        if primitives == 0 || primitives > MAX_PRIMITIVES {
            return Err(GuardError::BadPrimitiveCount);
        }
        if initial >= primitives {
            return Err(GuardError::OutOfRange);
        }
        match TokenBucket::try_new(n0, na_num, na_den) {
            Ok(bucket) => Ok(Guard {
                bucket,
                primitives,
                current: initial,
            }),
            Err(e) => Err(e),
        }
    }

    /// Whether [`Guard::request`] of `p` would be granted now, without changing anything.
    pub fn may_run(&self, p: u32) -> Result<bool, GuardError> {
        if p >= self.primitives {
            return Err(GuardError::OutOfRange);
        }
        Ok(p == self.current || self.bucket.can_switch())
    }

    /// One stride on `p`, if ADT allows it: `Ok(true)` — granted, the stride is counted and the
    /// guard now runs `p` (requesting the current primitive is no switch and always granted);
    /// `Ok(false)` — refused, nothing changed; `Err` — `p` out of range, nothing changed.
    pub fn request(&mut self, p: u32) -> Result<bool, GuardError> {
        if p >= self.primitives {
            return Err(GuardError::OutOfRange);
        }
        let granted = self.bucket.step(p != self.current);
        if granted {
            self.current = p;
        }
        Ok(granted)
    }

    /// One stride, in one call: runs `p` if ADT allows it, else stays on the current primitive
    /// (what `simulate` does). Returns the primitive to run this stride.
    pub fn stride(&mut self, p: u32) -> Result<u32, GuardError> {
        if !self.request(p)? {
            self.bucket.step(false);
        }
        Ok(self.current)
    }

    /// The primitive running now.
    pub const fn current(&self) -> u32 {
        self.current
    }

    /// The number of primitives.
    pub const fn primitives(&self) -> u32 {
        self.primitives
    }

    /// The token bucket (its integers, for logging).
    pub const fn bucket(&self) -> &TokenBucket {
        &self.bucket
    }

    /// Whether the six integers are a state a guard can reach (see
    /// [`TokenBucket::is_consistent`]); checked by every C entry point.
    pub const fn is_consistent(&self) -> bool {
        self.current < self.primitives
            && self.primitives <= MAX_PRIMITIVES
            && self.bucket.is_consistent()
    }
}

impl core::fmt::Display for GuardError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            GuardError::BadPointer => "null or misaligned guard pointer",
            GuardError::BadPrimitiveCount => "the number of primitives must be in 1..=2147483647",
            GuardError::OutOfRange => "primitive index out of range",
            GuardError::BadDwell => "the average dwell time N̄a = num/den needs num > 0 and den > 0",
            GuardError::Overflow => "N̄0·num + den does not fit in 64 bits",
            GuardError::BadState => {
                "the guard state is not one a guard can reach (not initialised?)"
            }
        })
    }
}

impl core::error::Error for GuardError {}
