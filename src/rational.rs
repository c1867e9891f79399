//! Float ↔ rational helpers.
//!
//! Everything here is exact in its own bookkeeping: floats are first turned
//! into the rationals they denote (every finite `f64` is a dyadic rational),
//! and all comparisons / interval arithmetic happen on [`BigRational`]s.

use num_bigint::{BigInt, BigUint, Sign};
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// Largest decimal exponent magnitude accepted by [`parse_rational`]
/// (guards against `"1e999999999"` allocating gigabytes).
pub const MAX_DECIMAL_EXPONENT: i64 = 100_000;

/// Error from [`parse_rational`]; names the offending text and the reason.
#[derive(thiserror::Error, Debug, Clone, PartialEq, Eq)]
#[error("invalid rational {text:?}: {reason}")]
pub struct ParseRationalError {
    /// The full text that was given to the parser.
    pub text: String,
    /// Short human-readable reason.
    pub reason: &'static str,
}

/// Exact value of a finite f64 (None for NaN/inf).
pub fn exact_from_f64(x: f64) -> Option<BigRational> {
    if !x.is_finite() {
        return None;
    }
    let bits = x.to_bits();
    let negative = (bits >> 63) != 0;
    let exp_field = ((bits >> 52) & 0x7ff) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    let (mut mant, mut exp) = if exp_field == 0 {
        (frac, -1074i64)
    } else {
        (frac | (1u64 << 52), exp_field - 1075)
    };
    if mant == 0 {
        return Some(BigRational::zero());
    }
    if exp < 0 {
        // Strip common factors of two so the fraction is already reduced.
        let tz = i64::from(mant.trailing_zeros()).min(-exp);
        mant >>= tz;
        exp += tz;
    }
    let mut numer = BigInt::from(mant);
    if negative {
        numer = -numer;
    }
    if exp >= 0 {
        Some(BigRational::from_integer(numer << (exp as usize)))
    } else {
        let denom = BigInt::one() << ((-exp) as usize);
        // numer is odd here (or exp was raised to 0), so this is canonical.
        Some(BigRational::new_raw(numer, denom))
    }
}

/// Round the rational `q` to the nearest integer, ties away from zero.
fn round_half_away(q: &BigRational) -> BigInt {
    // q = a / b with b > 0.  |q| rounded = floor((2|a| + b) / (2b)).
    let a = q.numer();
    let b = q.denom();
    let two_b: BigInt = b << 1usize;
    let mag = ((a.abs() << 1usize) + b).div_floor(&two_b);
    if a.is_negative() { -mag } else { mag }
}

/// Nearest multiple of 1/den (ties away from zero); None if not finite. den > 0.
///
/// # Panics
/// If `den <= 0` (programmer error).
pub fn round_to_denominator(x: f64, den: &BigInt) -> Option<BigRational> {
    assert!(
        den.is_positive(),
        "round_to_denominator: denominator must be > 0"
    );
    let q = exact_from_f64(x)?;
    let scaled = q * BigRational::from_integer(den.clone());
    Some(BigRational::new(round_half_away(&scaled), den.clone()))
}

/// Simplest rational (smallest denominator, then smallest |numerator|) in the
/// closed interval `[lo, hi]`, `0 < lo <= hi`.
fn simplest_in_positive(lo: BigRational, hi: BigRational) -> BigRational {
    // Continued-fraction expansion shared by both endpoints.  Iterative so
    // that pathological (tiny-width) intervals cannot overflow the stack.
    let mut terms: Vec<BigInt> = Vec::new();
    let mut lo = lo;
    let mut hi = hi;
    let last: BigInt = loop {
        let c = lo.ceil();
        if c <= hi {
            // smallest integer in [lo, hi]; positive because lo > 0.
            break c.to_integer();
        }
        // lo and hi lie strictly inside (f, f+1).
        let f = lo.floor();
        terms.push(f.to_integer());
        let new_lo = (&hi - &f).recip();
        let new_hi = (&lo - &f).recip();
        lo = new_lo;
        hi = new_hi;
    };
    // Fold back: value = t0 + 1/(t1 + 1/(... + 1/last)).
    let mut num = last;
    let mut den = BigInt::one();
    for t in terms.iter().rev() {
        // t + den/num  = (t*num + den) / num
        let new_num = t * &num + &den;
        den = num;
        num = new_num;
    }
    BigRational::new(num, den)
}

/// The simplest rational in the closed interval `[lo, hi]` (requires `lo <= hi`).
///
/// "Simplest" = smallest denominator; among those, smallest absolute value
/// (this is the Stern–Brocot / continued-fraction answer and it is unique).
pub fn simplest_in_interval(lo: &BigRational, hi: &BigRational) -> BigRational {
    assert!(lo <= hi, "simplest_in_interval: empty interval");
    if !lo.is_positive() && !hi.is_negative() {
        return BigRational::zero();
    }
    if hi.is_negative() {
        return -simplest_in_positive(-hi.clone(), -lo.clone());
    }
    simplest_in_positive(lo.clone(), hi.clone())
}

/// The simplest rational (smallest denominator, via Stern–Brocot / continued
/// fractions on the exact value) within |q - x| <= tol; None if not finite or
/// tol < 0. The interval `[x - tol, x + tol]` is computed exactly.
pub fn simplest_within(x: f64, tol: f64) -> Option<BigRational> {
    if tol.is_nan() || tol < 0.0 {
        return None;
    }
    let xq = exact_from_f64(x)?;
    let tq = exact_from_f64(tol)?;
    let lo = &xq - &tq;
    let hi = &xq + &tq;
    Some(simplest_in_interval(&lo, &hi))
}

/// Multiply `f` by `2^k` with a single rounding at the end (as long as the
/// intermediate steps stay in the normal range, which they do for the
/// magnitudes used by [`to_f64`]).
fn mul_pow2(mut f: f64, mut k: i64) -> f64 {
    const STEP: i64 = 1000;
    let pow2 = |e: i64| f64::from_bits(((e + 1023) as u64) << 52);
    while k > STEP {
        f *= pow2(STEP);
        k -= STEP;
        if f.is_infinite() {
            return f;
        }
    }
    while k < -STEP {
        f *= pow2(-STEP);
        k += STEP;
        if f == 0.0 {
            return f;
        }
    }
    f * pow2(k)
}

/// Correctly rounded (in the normal range) conversion that works for huge
/// numerators/denominators: shifts by bit lengths instead of converting the
/// parts separately. Relative error ≤ 2^-53 in the normal range; values
/// beyond the f64 range give ±inf / ±0.
pub fn to_f64(q: &BigRational) -> f64 {
    let (sign, n) = q.numer().clone().into_parts();
    if sign == Sign::NoSign || n.is_zero() {
        return 0.0;
    }
    let d: BigUint = q.denom().magnitude().clone();
    let bn = n.bits() as i64;
    let bd = d.bits() as i64;
    // Choose s so that Q = floor(n * 2^s / d) lies in [2^64, 2^66).
    let s = 65 - (bn - bd);
    let (num, den) = if s >= 0 {
        (n << (s as usize), d)
    } else {
        (n, d << ((-s) as usize))
    };
    let (quot, rem) = num.div_rem(&den);
    let mut qv: u128 = quot
        .to_u128()
        .expect("to_f64: scaled quotient must fit in 66 bits");
    if !rem.is_zero() {
        // sticky bit: far below the rounding position (Q has >= 65 bits).
        qv |= 1;
    }
    let f = mul_pow2(qv as f64, -s);
    if sign == Sign::Minus { -f } else { f }
}

fn is_digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

fn digits_to_bigint(s: &str) -> BigInt {
    if s.is_empty() {
        return BigInt::zero();
    }
    BigInt::parse_bytes(s.as_bytes(), 10).expect("validated decimal digits")
}

/// Parse "p/q", "p", or a decimal like "-1.25e-3" exactly.
///
/// Grammar (surrounding whitespace is ignored):
/// * `[+-]digits/digits` — denominator must be non-zero and unsigned;
/// * `[+-]digits[.digits][(e|E)[+-]digits]`, where either side of the point
///   may be empty but not both (`.5`, `5.` are accepted);
///   the exponent magnitude is limited to [`MAX_DECIMAL_EXPONENT`].
pub fn parse_rational(s: &str) -> Result<BigRational, ParseRationalError> {
    let err = |reason: &'static str| ParseRationalError {
        text: s.to_string(),
        reason,
    };
    let t = s.trim();
    if t.is_empty() {
        return Err(err("empty input"));
    }
    let (negative, body) = match t.as_bytes()[0] {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    let value = if let Some((p, q)) = body.split_once('/') {
        if !is_digits(p) {
            return Err(err("numerator is not an unsigned integer"));
        }
        if !is_digits(q) {
            return Err(err("denominator is not an unsigned integer"));
        }
        let den = digits_to_bigint(q);
        if den.is_zero() {
            return Err(err("zero denominator"));
        }
        BigRational::new(digits_to_bigint(p), den)
    } else {
        let (mantissa, exponent) = match body.find(['e', 'E']) {
            Some(i) => (&body[..i], Some(&body[i + 1..])),
            None => (body, None),
        };
        let (int_part, frac_part) = match mantissa.split_once('.') {
            Some((a, b)) => (a, b),
            None => (mantissa, ""),
        };
        if int_part.is_empty() && frac_part.is_empty() {
            return Err(err("no digits"));
        }
        if !(int_part.is_empty() || is_digits(int_part))
            || !(frac_part.is_empty() || is_digits(frac_part))
        {
            return Err(err("not a number"));
        }
        let mut exp10: i64 = match exponent {
            None => 0,
            Some(e) => {
                let (eneg, edigits) = match e.as_bytes().first() {
                    Some(b'-') => (true, &e[1..]),
                    Some(b'+') => (false, &e[1..]),
                    _ => (false, e),
                };
                if !is_digits(edigits) {
                    return Err(err("malformed exponent"));
                }
                let trimmed = edigits.trim_start_matches('0');
                if trimmed.len() > 12 {
                    return Err(err("exponent out of range"));
                }
                let v: i64 = if trimmed.is_empty() {
                    0
                } else {
                    trimmed.parse().map_err(|_| err("malformed exponent"))?
                };
                if v > MAX_DECIMAL_EXPONENT {
                    return Err(err("exponent out of range"));
                }
                if eneg { -v } else { v }
            }
        };
        let mut digits = String::with_capacity(int_part.len() + frac_part.len());
        digits.push_str(int_part);
        digits.push_str(frac_part);
        exp10 -= frac_part.len() as i64;
        let m = digits_to_bigint(&digits);
        if m.is_zero() {
            BigRational::zero()
        } else if exp10 >= 0 {
            let p = num_traits::pow(BigInt::from(10u32), exp10 as usize);
            BigRational::from_integer(m * p)
        } else {
            let p = num_traits::pow(BigInt::from(10u32), (-exp10) as usize);
            BigRational::new(m, p)
        }
    };
    Ok(if negative { -value } else { value })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(n: i64, d: i64) -> BigRational {
        BigRational::new(n.into(), d.into())
    }

    #[test]
    fn exact_roundtrip_small_cases() {
        assert_eq!(exact_from_f64(0.5), Some(r(1, 2)));
        assert_eq!(exact_from_f64(-3.0), Some(r(-3, 1)));
        assert_eq!(exact_from_f64(-0.0), Some(r(0, 1)));
        assert_eq!(exact_from_f64(f64::NAN), None);
        assert_eq!(exact_from_f64(f64::INFINITY), None);
        let tiny = f64::from_bits(1);
        let q = exact_from_f64(tiny).unwrap();
        assert_eq!(q.numer(), &BigInt::one());
        assert_eq!(q.denom(), &(BigInt::one() << 1074usize));
        assert_eq!(to_f64(&q), tiny);
    }

    #[test]
    fn round_ties_away() {
        let four = BigInt::from(4);
        assert_eq!(round_to_denominator(0.125, &four), Some(r(1, 4)));
        assert_eq!(round_to_denominator(-0.125, &four), Some(r(-1, 4)));
        assert_eq!(round_to_denominator(0.1, &four), Some(r(0, 1)));
        assert_eq!(round_to_denominator(f64::NAN, &four), None);
    }

    #[test]
    fn mul_pow2_extremes() {
        assert_eq!(mul_pow2(1.0, 1023), f64::from_bits(2046u64 << 52));
        assert_eq!(mul_pow2(3.0, -2000), 0.0);
        assert_eq!(mul_pow2(f64::from_bits(1), 1074), 1.0);
        assert_eq!(mul_pow2(1.0, -1074), f64::from_bits(1));
        assert_eq!(mul_pow2(1.0, 5000), f64::INFINITY);
        assert_eq!(mul_pow2(1.0, -5000), 0.0);
    }
}
