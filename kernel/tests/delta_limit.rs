//! The disturbance margin δ at its limit, on the reference certificates. The largest δ the
//! certificate's other numbers allow is recomputed here from the obligation of
//! `proofs/dwell-time.md` (condition 4), independently of the kernel:
//!
//! ```text
//! μ^N̄0 · ( ω + (ε/λ)·ᾱ(δ)/(1 − ε) ) ≤ r*,     ᾱ(δ) = max_p (2·s_p·δ + L_p·δ²),
//! ```
//!
//! by exact bisection on dyadic rationals. Then, with every change re-signed (so that only
//! the mathematics can refuse it): the certified δ lies below that limit (and close to it),
//! a δ just below the limit is accepted, and δ·(1 + 10⁻⁹) — and even the limit plus a relative
//! 10⁻¹⁵ — is refused by the obligation on N̄0 and δ.

mod common;

use common::{REFERENCES, rational, reference, reference_body, text, verify_body};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use safeswitch_kernel::verify::{VerifyError, verify_envelope};
use safeswitch_kernel::{KernelError, Limits};
use serde_json::Value;

type Q = BigRational;

fn ratio(n: i64, d: i64) -> Q {
    Q::new(BigInt::from(n), BigInt::from(d))
}

/// The numbers of the δ obligation, read from a body.
struct Margin {
    lambda: Q,
    epsilon: Q,
    mu: Q,
    omega: Q,
    r_star: Q,
    n0: u64,
    /// (L_p, s_p) for every primitive.
    bounds: Vec<(Q, Q)>,
}

impl Margin {
    fn of(body: &Value) -> Margin {
        let d = &body["disturbance"];
        let l = d["lambda_max"].as_array().expect("lambda_max");
        let s = d["sqrt_bound"].as_array().expect("sqrt_bound");
        assert_eq!(l.len(), s.len());
        Margin {
            lambda: rational(&body["decay"]),
            epsilon: rational(&body["epsilon"]),
            mu: rational(&body["mu"]),
            omega: rational(&body["omega"]["value"]),
            r_star: rational(&body["nesting"]["r_star"]),
            n0: body["n0"].as_u64().expect("n0"),
            bounds: l
                .iter()
                .zip(s)
                .map(|(l, s)| (rational(l), rational(s)))
                .collect(),
        }
    }

    /// Whether δ satisfies the obligation (computed term by term, as written in the proof).
    fn holds(&self, delta: &Q) -> bool {
        let two = Q::from_integer(2.into());
        let alpha = self
            .bounds
            .iter()
            .map(|(l, s)| &two * s * delta + l * delta * delta)
            .max()
            .expect("at least one primitive");
        let mut mu_n0 = Q::one();
        for _ in 0..self.n0 {
            mu_n0 *= &self.mu;
        }
        let inflation = (&self.epsilon / &self.lambda) * alpha / (Q::one() - &self.epsilon);
        mu_n0 * (&self.omega + inflation) <= self.r_star
    }

    /// `(lo, hi)`: dyadic rationals with `lo` satisfying the obligation, `hi` not, and
    /// `hi − lo ≤ 10⁻¹⁶ · lo`.
    fn limit(&self) -> (Q, Q) {
        assert!(self.holds(&Q::zero()), "even δ = 0 fails");
        let mut hi = Q::one();
        while self.holds(&hi) {
            hi *= Q::from_integer(2.into());
        }
        let mut lo = Q::zero();
        let half = ratio(1, 2);
        while &hi - &lo > &lo * ratio(1, 10_000_000_000_000_000) || lo.is_zero() {
            let mid = (&lo + &hi) * &half;
            if self.holds(&mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (lo, hi)
    }
}

fn with_delta(body: &Value, delta: &Q) -> Value {
    let mut b = body.clone();
    b["disturbance"]["delta"] = text(delta);
    b
}

fn refused_by_the_delta_obligation(
    name: &str,
    what: &str,
    r: Result<impl std::fmt::Debug, VerifyError>,
) {
    match r {
        Err(VerifyError::Obligation(KernelError::Range { context, what: w })) => {
            assert_eq!(context, "N̄0 and δ", "{name}: {what}: {w}");
            assert!(w.contains("exceeds r*"), "{name}: {what}: {w}");
        }
        other => panic!("{name}: {what} should fail the N̄0-and-δ obligation, got {other:?}"),
    }
}

#[test]
fn the_certified_delta_is_at_its_limit_and_just_past_it_is_refused() {
    for name in REFERENCES {
        let (bytes, key) = reference(name);
        let verified = verify_envelope(&bytes, &key, &Limits::default())
            .unwrap_or_else(|e| panic!("{name}: the reference fails: {e}"));
        let body = reference_body(name);
        let margin = Margin::of(&body);
        let certified = rational(&body["disturbance"]["delta"]);
        assert_eq!(verified.claims.delta, certified);
        assert!(
            certified > Q::zero(),
            "{name}: no disturbance margin certified"
        );

        let (lo, hi) = margin.limit();
        // the producer's δ obeys the obligation and gives away at most a relative 10⁻⁷
        assert!(
            margin.holds(&certified),
            "{name}: certified δ fails the recomputed obligation"
        );
        assert!(
            certified <= lo,
            "{name}: certified δ above the recomputed limit"
        );
        assert!(
            certified >= &lo * (Q::one() - ratio(1, 10_000_000)),
            "{name}: certified δ = {certified} is far below its limit {lo}"
        );

        // re-signed unchanged, and at the limit: accepted
        let claims = verify_body(&body)
            .unwrap_or_else(|e| panic!("{name}: re-signed unchanged: {e}"))
            .claims;
        assert_eq!(claims.delta, certified);
        let at_limit = verify_body(&with_delta(&body, &lo))
            .unwrap_or_else(|e| panic!("{name}: δ = {lo} (just below the limit) refused: {e}"));
        assert_eq!(at_limit.claims.delta, lo);

        // past the limit by a relative 10⁻⁹, and by less than 10⁻¹⁵: refused
        let above = &lo * (Q::one() + ratio(1, 1_000_000_000));
        assert!(!margin.holds(&above));
        refused_by_the_delta_obligation(
            name,
            "δ·(1 + 1e-9)",
            verify_body(&with_delta(&body, &above)),
        );
        refused_by_the_delta_obligation(
            name,
            "the limit + 1e-15",
            verify_body(&with_delta(&body, &hi)),
        );
    }
}

/// The same boundary when N̄0 is one lower: the limit moves up (μ > 1) and the kernel follows
/// it.
#[test]
fn the_limit_follows_the_chatter_bound() {
    for name in REFERENCES {
        let mut body = reference_body(name);
        let n0 = body["n0"].as_u64().expect("n0");
        if n0 < 2 {
            continue;
        }
        body["n0"] = Value::from(n0 - 1);
        let margin = Margin::of(&body);
        let (lo, hi) = margin.limit();
        let old = Margin::of(&reference_body(name)).limit().0;
        assert!(lo > old, "{name}: a lower N̄0 should allow a larger δ");
        verify_body(&with_delta(&body, &lo))
            .unwrap_or_else(|e| panic!("{name}: N̄0 − 1 at its limit refused: {e}"));
        refused_by_the_delta_obligation(
            name,
            "N̄0 − 1, past the limit",
            verify_body(&with_delta(&body, &hi)),
        );
    }
}
