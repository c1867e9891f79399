//! The kernel never panics and refuses hostile input with a typed error: random bytes, random
//! mutations of a real body, unknown schema, numbers with millions of digits, matrices of the
//! wrong size, oversized exponents.

use ed25519_dalek::SigningKey;
use proptest::prelude::*;
use safeswitch::cert::envelope::seal;
use safeswitch_kernel::Limits;
use safeswitch_kernel::verify::{VerifyError, verify_envelope};
use serde_json::Value;
use std::sync::OnceLock;

fn body() -> &'static Value {
    static BODY: OnceLock<Value> = OnceLock::new();
    BODY.get_or_init(|| {
        let lib = safeswitch::library::load(std::path::Path::new("models/demo-three-gaits.toml"))
            .unwrap();
        let c = safeswitch::certify::certify_library(&lib).unwrap();
        safeswitch::cert::body::body(&lib, &c)
    })
}

fn key() -> SigningKey {
    SigningKey::from_bytes(&[3u8; 32])
}

fn run(b: &Value) -> Result<(), VerifyError> {
    let env = seal(b, &key()).expect("no floats");
    verify_envelope(&env, &key().verifying_key().to_bytes(), &Limits::default()).map(|_| ())
}

fn body_error(b: &Value, needle: &str) {
    match run(b) {
        Err(VerifyError::Body(e)) => {
            assert!(e.to_string().contains(needle), "{e} lacks {needle:?}")
        }
        other => panic!("expected a body error naming {needle:?}, got {other:?}"),
    }
}

#[test]
fn unknown_schema_version() {
    let mut b = body().clone();
    b["schema"] = Value::from("safeswitch.certificate.v9");
    body_error(&b, "unknown schema");
}

#[test]
fn numbers_with_millions_of_digits() {
    let mut b = body().clone();
    b["kappa"] = Value::from("7".repeat(2_000_000));
    body_error(&b, "kappa");
    let mut b = body().clone();
    b["primitives"][0]["remainder"]["gram"][0][0] =
        Value::from(format!("1/{}", "3".repeat(1_000_000)));
    body_error(&b, "primitives[0].remainder.gram[0][0]");
}

#[test]
fn non_canonical_rationals_are_refused() {
    for bad in [
        "2/4", "+1", "01", "-0", "1/1", "0/3", "1.5", "1e3", "", "1/0",
    ] {
        let mut b = body().clone();
        b["epsilon"] = Value::from(bad);
        body_error(&b, "epsilon");
    }
}

#[test]
fn matrices_of_the_wrong_size() {
    let mut b = body().clone();
    let row = b["primitives"][0]["lyapunov"][0].clone();
    b["primitives"][0]["lyapunov"]
        .as_array_mut()
        .unwrap()
        .push(row);
    assert!(matches!(run(&b), Err(VerifyError::Obligation(_))));
    let mut b = body().clone();
    b["primitives"][1]["multiplier"]["gram"][0]
        .as_array_mut()
        .unwrap()
        .pop();
    assert!(matches!(run(&b), Err(VerifyError::Obligation(_))));
    let mut b = body().clone();
    b["primitives"][1]["map"][0][0]["e"]
        .as_array_mut()
        .unwrap()
        .push(Value::from(1));
    body_error(&b, "primitives[1].map[0][0].e");
}

#[test]
fn oversized_integers_and_exponents() {
    let mut b = body().clone();
    b["n0"] = Value::from(1_000_000_000u64);
    body_error(&b, "n0");
    let mut b = body().clone();
    b["na"]["num"] = Value::from(100_000u64);
    b["na"]["den"] = Value::from(99_999u64);
    assert!(run(&b).is_err());
    let mut b = body().clone();
    b["primitives"][0]["map"][0][0]["e"][0] = Value::from(1u64 << 40);
    body_error(&b, "primitives[0].map[0][0].e[0]");
}

#[test]
fn unknown_fields_and_missing_fields() {
    let mut b = body().clone();
    b["omega"]["extra"] = Value::from("1");
    body_error(&b, "unknown field");
    let mut b = body().clone();
    b.as_object_mut().unwrap().remove("mu");
    body_error(&b, "missing field");
}

/// Replaces the value at a random path of the body with a random JSON value.
fn mutate(v: &mut Value, path: &[usize], replacement: Value) {
    let Some((&k, rest)) = path.split_first() else {
        *v = replacement;
        return;
    };
    match v {
        Value::Object(m) if !m.is_empty() => {
            let key = m.keys().nth(k % m.len()).unwrap().clone();
            mutate(m.get_mut(&key).unwrap(), rest, replacement);
        }
        Value::Array(a) if !a.is_empty() => {
            let len = a.len();
            mutate(&mut a[k % len], rest, replacement);
        }
        _ => *v = replacement,
    }
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        "[-0-9/]{0,12}".prop_map(Value::from),
        ".{0,8}".prop_map(Value::from),
    ];
    leaf.prop_recursive(3, 16, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,6}", inner, 0..4)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let k = key().verifying_key().to_bytes();
        prop_assert!(verify_envelope(&bytes, &k, &Limits::default()).is_err());
    }

    /// Any mutation of a genuine body is read and checked without panicking; if it is still
    /// accepted, the mutation was in the informational parts.
    #[test]
    fn mutated_bodies_never_panic(path in prop::collection::vec(0usize..64, 1..7), replacement in json_value()) {
        let mut b = body().clone();
        mutate(&mut b, &path, replacement);
        if run(&b).is_ok() {
            let informational = ["settings", "model", "evidence", "validated", "tool"];
            let top: Vec<&String> = b.as_object().map(|m| m.keys().collect()).unwrap_or_default();
            // a primitive's `name` labels it for the reader; the mathematics does not use it
            let unnamed = |v: &Value| {
                let mut v = v.clone();
                if let Some(ps) = v.get_mut("primitives").and_then(Value::as_array_mut) {
                    for p in ps.iter_mut().filter_map(Value::as_object_mut) {
                        p.remove("name");
                    }
                }
                v
            };
            let (bu, ou) = (unnamed(&b), unnamed(body()));
            let changed: Vec<&String> = top.into_iter().filter(|k| bu[k.as_str()] != ou[k.as_str()]).collect();
            prop_assert!(changed.iter().all(|k| informational.contains(&k.as_str())), "accepted a change to {changed:?}");
        }
    }
}
