//! The guard against ADT by its definition (an independent window check written here: the guard
//! crate cannot depend on the root crate, whose `sim::adt::admissible_by_definition` is checked
//! against the guard in `tests/simulate.rs` there), plus hand-computed sequences, construction
//! limits and the error codes.

use proptest::prelude::*;
use safeswitch_guard::{Guard, GuardError, MAX_PRIMITIVES, TokenBucket};

/// ADT(n0, a/b) of a signal σ(0), σ(1), … by the definition: a switch at step m when
/// σ(m) ≠ σ(m−1), and for every window i < k, `a·N(i, k) ≤ a·n0 + (k − i)·b` (in u128).
fn admissible_by_definition(signal: &[u32], n0: u64, a: u64, b: u64) -> bool {
    let (n0, a, b) = (u128::from(n0), u128::from(a), u128::from(b));
    let steps = signal.len().saturating_sub(1);
    (0..steps).all(|i| {
        let mut count = 0u128;
        (i + 1..=steps).all(|k| {
            count += u128::from(signal[k] != signal[k - 1]);
            a * count <= a * n0 + (k - i) as u128 * b
        })
    })
}

/// Requests `requests` in turn; returns the signal of granted strides (σ(0) = `initial`) and,
/// for each request, the answer.
fn run(guard: &mut Guard, requests: &[u32]) -> (Vec<u32>, Vec<Result<bool, GuardError>>) {
    let mut signal = vec![guard.current()];
    let mut answers = Vec::new();
    for &p in requests {
        let before = *guard;
        let answer = guard.request(p);
        match answer {
            Ok(true) => signal.push(p),
            _ => assert_eq!(*guard, before, "a refused request changed the guard"),
        }
        assert_eq!(guard.current(), *signal.last().unwrap());
        answers.push(answer);
    }
    (signal, answers)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Every granted sequence is ADT-admissible; every refusal is necessary (granting it would
    /// break ADT), leaves the guard unchanged, and `may_run` predicted it; out-of-range requests
    /// are refused with `OutOfRange`.
    #[test]
    fn granted_sequences_are_admissible_and_refusals_necessary(
        n0 in 0u64..4, a in 1u64..7, b in 1u64..7, np in 1u32..5, initial in 0u32..5,
        requests in prop::collection::vec(0u32..6, 0..60),
    ) {
        let initial = initial % np;
        let mut guard = Guard::new(n0, a, b, np, initial).unwrap();
        let mut signal = vec![initial];
        let mut refusals = 0;
        for &p in &requests {
            let before = guard;
            let predicted = guard.may_run(p);
            let answer = guard.request(p);
            prop_assert_eq!(predicted, answer);
            match answer {
                Ok(true) => signal.push(p),
                Ok(false) => {
                    refusals += 1;
                    prop_assert_eq!(guard, before);
                    prop_assert_ne!(p, guard.current());
                    let mut more = signal.clone();
                    more.push(p);
                    prop_assert!(!admissible_by_definition(&more, n0, a, b));
                }
                Err(e) => {
                    prop_assert_eq!(e, GuardError::OutOfRange);
                    prop_assert!(p >= np);
                    prop_assert_eq!(guard, before);
                }
            }
            prop_assert_eq!(guard.current(), *signal.last().unwrap());
        }
        prop_assert!(admissible_by_definition(&signal, n0, a, b), "{:?}", signal);
        prop_assert_eq!(signal.len() + refusals, 1 + requests.iter().filter(|&&p| p < np).count());
    }

    /// A signal requested stride by stride is granted in full iff it is ADT-admissible; if not,
    /// the first refusal is at the first stride whose prefix breaks ADT.
    #[test]
    fn admissible_request_sequences_are_granted_in_full(
        n0 in 0u64..4, a in 1u64..7, b in 1u64..7, np in 2u32..5,
        rate in 0u32..60, steps in prop::collection::vec((0u32..100, 0u32..3), 0..60),
    ) {
        // A switch with probability rate/100, to another primitive.
        let mut signal = vec![0u32];
        for &(x, by) in &steps {
            let last = *signal.last().unwrap();
            signal.push(if x < rate { (last + 1 + by % (np - 1)) % np } else { last });
        }
        let mut guard = Guard::new(n0, a, b, np, 0).unwrap();
        let first_refusal = signal[1..].iter().position(|&p| guard.request(p) != Ok(true));
        let first_bad = (2..=signal.len()).find(|&k| !admissible_by_definition(&signal[..k], n0, a, b));
        prop_assert_eq!(first_refusal.map(|i| i + 2), first_bad);
        prop_assert_eq!(first_refusal.is_none(), admissible_by_definition(&signal, n0, a, b));
    }

    /// `stride` is `request` and, when refused, a step on the current primitive: the bucket of
    /// `simulate` (`if !bucket.step(want) { bucket.step(false) }`), and its signal is ADT.
    #[test]
    fn stride_is_the_simulate_rule(
        n0 in 0u32..4, a in 1u32..7, b in 1u32..7, np in 1u32..5,
        wanted in prop::collection::vec(0u32..5, 0..60),
    ) {
        let mut guard = Guard::new(n0.into(), a.into(), b.into(), np, 0).unwrap();
        let mut bucket = TokenBucket::new(n0, a, b);
        let mut sigma = 0u32;
        let mut signal = vec![0u32];
        for &p in &wanted {
            if p >= np {
                let before = guard;
                prop_assert_eq!(guard.stride(p), Err(GuardError::OutOfRange));
                prop_assert_eq!(guard, before);
                continue;
            }
            let want = p != sigma;
            if !bucket.step(want) {
                prop_assert!(bucket.step(false));
            } else if want {
                sigma = p;
            }
            prop_assert_eq!(guard.stride(p), Ok(sigma));
            prop_assert_eq!(guard.bucket(), &bucket);
            signal.push(sigma);
        }
        prop_assert!(admissible_by_definition(&signal, n0.into(), a.into(), b.into()));
    }

    /// The root crate's constructor (u32, `na_num` 0 read as 1) and the checked one agree.
    #[test]
    fn both_constructors_agree(n0 in any::<u32>(), a in any::<u32>(), b in 1u32..) {
        let checked = TokenBucket::try_new(n0.into(), a.max(1).into(), b.into()).unwrap();
        prop_assert_eq!(TokenBucket::new(n0, a, b), checked);
        prop_assert_eq!(checked.capacity(), u64::from(n0) * u64::from(a.max(1)));
        prop_assert_eq!(checked.tokens(), checked.capacity());
        prop_assert_eq!(checked.refill(), u64::from(b));
        prop_assert_eq!(checked.charge(), u64::from(a.max(1)));
    }
}

#[test]
fn the_oracle_can_say_no() {
    // ADT(1, 3/1): two switches in two strides break it (2 > 1 + 2/3), two in three do not.
    assert!(!admissible_by_definition(&[0, 1, 0], 1, 3, 1));
    assert!(admissible_by_definition(&[0, 1, 1, 0], 1, 3, 1));
    assert!(admissible_by_definition(&[0, 1, 0], 1, 2, 1), "2 ≤ 1 + 2/2");
    assert!(admissible_by_definition(&[0, 1], 1, 3, 1));
    assert!(!admissible_by_definition(&[0, 1], 0, 2, 1));
    assert!(!admissible_by_definition(&[2, 2, 2, 0, 1, 1, 1], 1, 3, 1));
}

/// ADT(1, 3/1) over three primitives from 0, by hand (as in `tests/c/guard_test.c`).
#[test]
fn known_sequence() {
    let mut g = Guard::new(1, 3, 1, 3, 0).unwrap();
    assert_eq!(
        (g.current(), g.primitives(), g.bucket().tokens()),
        (0, 3, 3)
    );
    assert_eq!(g.request(0), Ok(true), "staying is granted");
    assert_eq!(g.bucket().tokens(), 3, "the full bucket stays capped");
    assert_eq!(g.request(1), Ok(true));
    assert_eq!(g.bucket().tokens(), 1);
    assert_eq!(g.may_run(2), Ok(false));
    assert_eq!(g.request(2), Ok(false));
    assert_eq!(g.request(0), Ok(false));
    assert_eq!(g.may_run(1), Ok(true));
    assert_eq!(g.request(1), Ok(true));
    assert_eq!(g.bucket().tokens(), 2);
    assert_eq!(g.request(0), Ok(true));
    assert_eq!(g.bucket().tokens(), 0);
    assert_eq!(g.stride(2), Ok(0));
    assert_eq!(g.stride(2), Ok(0));
    assert_eq!(g.stride(2), Ok(2));
    assert_eq!(g.bucket().tokens(), 0);
    assert_eq!(
        g.may_run(2),
        Ok(true),
        "the current primitive, with an empty bucket"
    );
    assert_eq!(g.request(2), Ok(true));
    assert_eq!(g.bucket().tokens(), 1);
}

/// ADT(2, 5/2), switching whenever allowed: the pattern by hand (as in the C test).
#[test]
fn greedy_pattern() {
    let mut g = Guard::new(2, 5, 2, 2, 1).unwrap();
    let pattern: String = (0..20)
        .map(|_| {
            let want = 1 - g.current();
            if g.stride(want) == Ok(want) { '1' } else { '0' }
        })
        .collect();
    assert_eq!(pattern, "11101001010010100101");
}

/// The first stride may switch iff `N0·a + b ≥ a`; with N̄0 = 0 only if Na ≤ 1.
#[test]
fn first_stride() {
    assert_eq!(Guard::new(1, 1000, 1, 2, 0).unwrap().request(1), Ok(true));
    assert_eq!(Guard::new(0, 1, 1, 2, 0).unwrap().request(1), Ok(true));
    assert_eq!(Guard::new(0, 2, 2, 2, 0).unwrap().request(1), Ok(true));
    let mut g = Guard::new(0, 3, 2, 2, 0).unwrap();
    let (signal, _) = run(&mut g, &[1; 50]);
    assert_eq!(signal, [0], "ADT(0, 3/2) allows no switch at all");
}

#[test]
fn construction_limits() {
    assert_eq!(
        Guard::new(1, 1, 1, 0, 0),
        Err(GuardError::BadPrimitiveCount)
    );
    assert_eq!(
        Guard::new(1, 1, 1, MAX_PRIMITIVES + 1, 0),
        Err(GuardError::BadPrimitiveCount)
    );
    let big = Guard::new(1, 1, 1, MAX_PRIMITIVES, MAX_PRIMITIVES - 1).unwrap();
    assert_eq!(
        (big.primitives(), big.current()),
        (MAX_PRIMITIVES, MAX_PRIMITIVES - 1)
    );
    assert_eq!(MAX_PRIMITIVES, 2_147_483_647);
    for initial in [3, 4, u32::MAX] {
        assert_eq!(Guard::new(1, 1, 1, 3, initial), Err(GuardError::OutOfRange));
    }
    assert_eq!(Guard::new(1, 1, 1, 3, 2).map(|g| g.current()), Ok(2));
    assert_eq!(Guard::new(1, 0, 1, 3, 0), Err(GuardError::BadDwell));
    assert_eq!(Guard::new(1, 1, 0, 3, 0), Err(GuardError::BadDwell));
    assert_eq!(Guard::new(u64::MAX, 2, 1, 3, 0), Err(GuardError::Overflow));
    assert_eq!(
        Guard::new(1 << 32, 1 << 32, 1, 3, 0),
        Err(GuardError::Overflow)
    );
    assert_eq!(
        Guard::new(u64::MAX - 1, 1, 2, 3, 0),
        Err(GuardError::Overflow)
    );
    // The largest that fit: N0·a + b = u64::MAX; the extreme state steps without overflow.
    let mut g = Guard::new(u64::MAX - 1, 1, 1, 3, 2).unwrap();
    assert_eq!(g.bucket().capacity(), u64::MAX - 1);
    assert_eq!(g.request(2), Ok(true));
    assert_eq!(g.bucket().tokens(), u64::MAX - 1);
    assert_eq!(g.request(0), Ok(true));
    assert_eq!(g.bucket().tokens(), u64::MAX - 1);
    let mut g = Guard::new(1, u64::MAX - 1, 1, 2, 0).unwrap();
    assert_eq!(g.request(1), Ok(true));
    assert_eq!(g.bucket().tokens(), 1);
    assert_eq!(g.request(0), Ok(false));
    assert_eq!(
        TokenBucket::try_new(1, u64::MAX, 1),
        Err(GuardError::Overflow)
    );
    assert!(TokenBucket::try_new(1, u64::MAX - 1, 1).is_ok());
    assert!(TokenBucket::try_new(0, u64::MAX, u64::MAX).is_ok());
}

#[test]
fn out_of_range_requests_change_nothing() {
    let mut g = Guard::new(2, 3, 2, 3, 1).unwrap();
    g.request(2).unwrap();
    let before = g;
    for p in [3, 4, u32::MAX] {
        assert_eq!(g.request(p), Err(GuardError::OutOfRange));
        assert_eq!(g.stride(p), Err(GuardError::OutOfRange));
        assert_eq!(g.may_run(p), Err(GuardError::OutOfRange));
    }
    assert_eq!(g, before);
}

#[test]
fn the_root_constructor_reads_zero_as_strict() {
    let b = TokenBucket::new(3, 0, 2);
    assert_eq!((b.capacity(), b.refill(), b.charge()), (3, 2, 1));
    let mut b = TokenBucket::new(2, 4, 0);
    assert_eq!(b.refill(), 0);
    assert!(b.step(true) && b.step(true), "N0 = 2 switches of chatter");
    assert!(!b.can_switch() && !b.step(true) && b.step(false) && !b.can_switch());
    assert!(b.is_consistent());
}

#[test]
fn error_codes_and_messages() {
    let all = [
        (GuardError::BadPointer, -1),
        (GuardError::BadPrimitiveCount, -2),
        (GuardError::OutOfRange, -3),
        (GuardError::BadDwell, -4),
        (GuardError::Overflow, -5),
        (GuardError::BadState, -6),
    ];
    let mut messages = std::collections::BTreeSet::new();
    for (e, code) in all {
        assert_eq!(e.code(), code);
        let m = e.to_string();
        assert!(m.len() > 15, "{m}");
        messages.insert(m);
    }
    assert_eq!(messages.len(), all.len(), "distinct messages");
    assert!(GuardError::Overflow.to_string().contains("64 bits"));
}
