//! The body reader's rules (`certificates/README.md`, "Body"), each at its boundary: rational
//! strings in lowest terms only, integer fields within their limits, names of 1–200 bytes,
//! and the messages errors print. Every case is the demo certificate with one field changed,
//! re-signed under a test key.

mod common;

use common::{reference_body, verify_body};
use num_bigint::BigInt;
use num_rational::BigRational;
use safeswitch_kernel::verify::VerifyError;
use safeswitch_kernel::{KernelError, PsdError, check_pd, check_psd};
use serde_json::Value;

fn demo() -> Value {
    reference_body("demo-three-gaits")
}

fn with(pointer: &str, v: Value) -> Value {
    let mut b = demo();
    *b.pointer_mut(pointer).expect(pointer) = v;
    b
}

/// The body is refused at `path`.
#[track_caller]
fn body_refused(b: &Value, path: &str) {
    match verify_body(b) {
        Err(VerifyError::Body(e)) => assert_eq!(e.path, path, "{e}"),
        Err(e) => panic!("expected a body error at {path}, got {e}"),
        Ok(_) => panic!("expected a body error at {path}, accepted"),
    }
}

/// The body reads (it may then fail an obligation, but not in the reader).
#[track_caller]
fn body_read(b: &Value) {
    if let Err(VerifyError::Body(e)) = verify_body(b) {
        panic!("the reader refused: {e}");
    }
}

#[test]
fn rationals_must_be_in_lowest_terms() {
    let at = "/primitives/0/fixed_point/0";
    let path = "primitives[0].fixed_point[0]";
    for bad in [
        "", "-", "+1", "01", "-01", "00", "-0", "0/1", "0/7", "2/4", "-6/9", "3/1", "1/0", "1/",
        "/2", "1/01", "1.5", "1e3", " 1", "1 ", "1/-2", "--1", "١",
    ] {
        let b = with(at, Value::String(bad.into()));
        body_refused(&b, path);
    }
    // the well-formed ones read
    for good in ["0", "7", "-7", "3/100", "-3/100", "10/3"] {
        body_read(&with(at, Value::String(good.into())));
    }
    // not a string at all
    body_refused(&with(at, Value::from(1)), path);
}

#[test]
fn a_rational_string_at_its_length_limit() {
    // the limit is (4096 / 3 + 2) · 2 = 2734 characters: a 2734-digit numerator reads (and
    // then exceeds the bit limit, in the reader), 2735 characters are refused for their length
    let at = "/primitives/0/fixed_point/0";
    let digits = |k: usize| "1".repeat(k);
    for (k, needle) in [(2734, "bits"), (2735, "characters")] {
        match verify_body(&with(at, Value::String(digits(k)))) {
            Err(VerifyError::Body(e)) => {
                assert_eq!(e.path, "primitives[0].fixed_point[0]");
                assert!(e.why.contains(needle), "{k}: {}", e.why);
            }
            other => panic!("{k} digits: {other:?}"),
        }
    }
    // a 1233-digit number has 4096 bits at most: accepted by the reader
    body_read(&with(at, Value::String(digits(1233))));
}

#[test]
fn integer_fields_within_their_limits() {
    body_read(&with("/n0", Value::from(1000)));
    body_refused(&with("/n0", Value::from(1001)), "n0");
    body_refused(&with("/n0", Value::from(-1)), "n0");
    // a pair index may name primitive np (the switching check refuses it), not np + 1
    body_read(&with("/omega/pairs/0/p", Value::from(3)));
    body_refused(
        &with("/omega/pairs/0/p", Value::from(4)),
        "omega.pairs[0].p",
    );
}

#[test]
fn names_have_one_to_two_hundred_bytes() {
    let at = "/primitives/1/name";
    body_refused(
        &with(at, Value::String(String::new())),
        "primitives[1].name",
    );
    body_read(&with(at, Value::String("é".repeat(100))));
    body_refused(
        &with(at, Value::String(format!("{}x", "é".repeat(100)))),
        "primitives[1].name",
    );
    body_refused(
        &with(at, Value::String("a\u{1b}b".into())),
        "primitives[1].name",
    );
}

#[test]
fn a_primitive_decay_outside_zero_one_is_a_range_error() {
    for v in ["0", "1", "-1/2"] {
        match verify_body(&with("/primitives/0/decay", Value::String(v.into()))) {
            Err(VerifyError::Obligation(KernelError::Range { context, .. })) => {
                assert_eq!(context, "primitive G0-right / decay λ")
            }
            other => panic!("λ_p = {v}: {other:?}"),
        }
    }
}

#[test]
fn errors_print_what_failed() {
    match verify_body(&with("/n0", Value::from(1001))) {
        Err(e @ VerifyError::Body(_)) => {
            let s = e.to_string();
            assert!(
                s.contains("certificate field n0") && s.contains("1001"),
                "{s}"
            );
        }
        other => panic!("{other:?}"),
    }
    match verify_body(&with("/kappa", Value::String("0".into()))) {
        Err(e @ VerifyError::Obligation(_)) => {
            let s = e.to_string();
            assert!(s.contains("κ") && s.contains("not positive"), "{s}");
        }
        other => panic!("{other:?}"),
    }
    let p = PsdError::ZeroPivotNonzeroColumn { pivot: 1, row: 2 };
    assert!(p.to_string().contains("index 1") && p.to_string().contains("row 2"));
    let p = PsdError::NegativePivot { pivot: 3 };
    assert_eq!(p.to_string(), "negative pivot at index 3");
    // serde's own message names what the envelope parser expects
    match safeswitch_kernel::open_envelope(b"{\"payloadType\":1.5}", &[0; 32]) {
        Err(e) => assert!(e.to_string().contains("any JSON value"), "{e}"),
        Ok(_) => panic!("a float was accepted"),
    }
}

#[test]
fn raw_rationals_with_negative_denominators_keep_their_sign() {
    // −1 written as 1/(−1): the scaling must keep the sign
    let m = vec![vec![BigRational::new_raw(
        BigInt::from(1),
        BigInt::from(-1),
    )]];
    assert_eq!(check_psd(&m), Err(PsdError::NegativePivot { pivot: 0 }));
}

#[test]
fn elimination_size_limits_at_their_boundaries() {
    let one = BigInt::from(1);
    // a common denominator of exactly 4096 bits is accepted, 4097 bits refused
    let m = |k: u32| vec![vec![BigRational::new(one.clone(), &one << k)]];
    assert_eq!(check_psd(&m(4095)), Ok(()));
    assert!(matches!(
        check_psd(&m(4096)),
        Err(PsdError::TooLarge { .. })
    ));
    // order × widest entry: 16384 bits accepted, 16385 refused
    let m = |k: u32| vec![vec![BigRational::from_integer(&one << k)]];
    assert_eq!(check_psd(&m(16383)), Ok(()));
    assert!(matches!(
        check_psd(&m(16384)),
        Err(PsdError::TooLarge { .. })
    ));
}

/// Bareiss divisions keep the entries at the size of minors; without them the entries of a
/// 96 × 96 tridiagonal matrix would double in size at every step.
#[test]
fn exact_division_keeps_elimination_small() {
    let n: usize = 96;
    let m: Vec<Vec<BigRational>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    BigRational::from_integer(BigInt::from(match i.abs_diff(j) {
                        0 => 2,
                        1 => -1,
                        _ => 0,
                    }))
                })
                .collect()
        })
        .collect();
    let t = std::time::Instant::now();
    assert_eq!(check_pd(&m), Ok(()));
    assert!(t.elapsed().as_secs() < 20, "took {:?}", t.elapsed());
}

#[test]
fn canonical_json_refuses_nesting_past_its_depth() {
    use safeswitch_kernel::envelope::{CanonError, MAX_CANONICAL_DEPTH};
    let nest = |d: usize| (0..d).fold(Value::Null, |v, _| Value::Array(vec![v]));
    assert!(safeswitch_kernel::canonical_json(&nest(MAX_CANONICAL_DEPTH)).is_ok());
    assert!(matches!(
        safeswitch_kernel::canonical_json(&nest(MAX_CANONICAL_DEPTH + 1)),
        Err(CanonError::TooDeep { .. })
    ));
    // the same for objects ({"k": {"k": …}}), and for objects and arrays alternating
    let objects = |d: usize| {
        (0..d).fold(Value::Null, |v, _| {
            Value::Object(serde_json::Map::from_iter([("k".to_string(), v)]))
        })
    };
    assert!(safeswitch_kernel::canonical_json(&objects(MAX_CANONICAL_DEPTH)).is_ok());
    assert!(matches!(
        safeswitch_kernel::canonical_json(&objects(MAX_CANONICAL_DEPTH + 1)),
        Err(CanonError::TooDeep { .. })
    ));
    let mixed = |d: usize| {
        (0..d).fold(Value::Null, |v, k| {
            if k % 2 == 0 {
                Value::Array(vec![v])
            } else {
                Value::Object(serde_json::Map::from_iter([("k".to_string(), v)]))
            }
        })
    };
    assert!(safeswitch_kernel::canonical_json(&mixed(MAX_CANONICAL_DEPTH)).is_ok());
    assert!(matches!(
        safeswitch_kernel::canonical_json(&mixed(MAX_CANONICAL_DEPTH + 1)),
        Err(CanonError::TooDeep { .. })
    ));
}

#[test]
fn every_forbidden_character_is_printed_escaped() {
    use safeswitch_kernel::body::{escape_forbidden, is_forbidden_char};
    // 65 control characters (C0, DEL, C1), U+2028/U+2029, U+202A–U+202E, U+2066–U+2069
    let forbidden: Vec<char> = (0..=0x10FFFFu32)
        .filter_map(char::from_u32)
        .filter(|&c| is_forbidden_char(c))
        .collect();
    assert_eq!(forbidden.len(), 65 + 2 + 5 + 4);
    for &c in &forbidden {
        let shown = escape_forbidden(&format!("a{c}b"));
        assert!(
            shown.starts_with("a\\") && shown.ends_with('b'),
            "{:x}: {shown:?}",
            c as u32
        );
        assert!(
            !shown.chars().any(is_forbidden_char),
            "{:x} is printed raw: {shown:?}",
            c as u32
        );
        // With this std every one of them has a multi-character escape_debug, so the
        // escape_unicode fallback of escape_forbidden is not reached (the `> 1` → `>= 1`
        // mutant is equivalent here; kernel/MUTANTS.md). Were that to change, the two
        // assertions above still require the character to be escaped.
        assert!(c.escape_debug().len() > 1, "{:x}", c as u32);
    }
    assert_eq!(escape_forbidden("plain ÄΩ text"), "plain ÄΩ text");
}
