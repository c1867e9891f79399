//! `safeswitch::guard`: the run-time guard built from a verified certificate (and only from
//! one), with the certificate's names, deciding exactly as `sim::adt`'s token bucket.

use proptest::prelude::*;
use safeswitch::guard::{CertifiedGuardError, Guard, from_certificate, from_verified};
use safeswitch::sim::adt::{TokenBucket, admissible_by_definition, switches};
use safeswitch_kernel::verify::verify_envelope;
use safeswitch_kernel::{Limits, envelope::parse_public_key};

fn demo() -> (Vec<u8>, [u8; 32]) {
    let env = std::fs::read("certificates/demo-three-gaits.json").unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string("certificates/demo-three-gaits.pub").unwrap())
            .unwrap();
    (env, key)
}

#[test]
fn a_verified_certificate_gives_its_guard() {
    let (env, key) = demo();
    let v = verify_envelope(&env, &key, &Limits::default()).unwrap();
    let c = &v.claims;
    assert!(c.names.len() >= 2);
    let initial = c.names[1].as_str();
    let g = from_certificate(&env, &key, initial).expect("guard from the demo certificate");
    assert_eq!(g.names(), c.names.as_slice());
    assert_eq!(g.current_name(), initial);
    assert_eq!(g.guard().current(), 1);
    assert_eq!(g.guard().primitives() as usize, c.names.len());
    let bucket = g.guard().bucket();
    assert_eq!(*bucket, TokenBucket::new(c.n0, c.na_num, c.na_den));
    assert_eq!(bucket.capacity(), u64::from(c.n0) * u64::from(c.na_num));
    assert_eq!(bucket.charge(), u64::from(c.na_num));
    assert_eq!(bucket.refill(), u64::from(c.na_den));
    assert_eq!(from_verified(&v, initial).unwrap(), g);
    assert_eq!(g.index(&c.names[0]), Ok(0));
}

#[test]
fn no_guard_unless_the_certificate_verifies() {
    let (env, key) = demo();
    let name = "G1";
    let mut other = key;
    other[0] ^= 1;
    assert!(matches!(
        from_certificate(&env, &other, name),
        Err(CertifiedGuardError::NotVerified(_))
    ));
    // One byte of the signed payload changed.
    let text = String::from_utf8(env.clone()).unwrap();
    let at = text.find("\"payload\"").unwrap() + 40;
    let mut bad = env.clone();
    bad[at] = if bad[at] == b'A' { b'B' } else { b'A' };
    let e = from_certificate(&bad, &key, name).unwrap_err();
    assert!(matches!(e, CertifiedGuardError::NotVerified(_)), "{e}");
    assert!(
        e.to_string().starts_with("the certificate did not verify"),
        "{e}"
    );
    assert!(matches!(
        from_certificate(b"not a certificate", &key, name),
        Err(CertifiedGuardError::NotVerified(_))
    ));
}

#[test]
fn names_are_checked() {
    let (env, key) = demo();
    let e = from_certificate(&env, &key, "no-such-gait").unwrap_err();
    let CertifiedGuardError::UnknownPrimitive { name, known } = &e else {
        panic!("{e}")
    };
    assert_eq!(name, "no-such-gait");
    let first = verify_envelope(&env, &key, &Limits::default())
        .unwrap()
        .claims
        .names[0]
        .clone();
    assert!(known.contains(&first), "{known}");
    let mut g = from_certificate(&env, &key, &first).unwrap();
    let before = g.clone();
    assert!(matches!(
        g.request("nope"),
        Err(CertifiedGuardError::UnknownPrimitive { .. })
    ));
    assert!(matches!(
        g.stride("nope"),
        Err(CertifiedGuardError::UnknownPrimitive { .. })
    ));
    assert_eq!(g, before);
}

/// The named guard, switching whenever allowed among the demo's primitives, runs exactly the
/// signal of the token bucket and it is ADT by the definition.
#[test]
fn named_strides_follow_the_bucket() {
    let (env, key) = demo();
    let v = verify_envelope(&env, &key, &Limits::default()).unwrap();
    let (names, c) = (&v.claims.names, &v.claims);
    let mut g = from_certificate(&env, &key, &names[0]).unwrap();
    let mut bucket = TokenBucket::new(c.n0, c.na_num, c.na_den);
    let mut signal = vec![0usize];
    let (mut switched, mut refused) = (0, 0);
    for k in 0..200 {
        let current = *signal.last().unwrap();
        let want = (current + 1 + k % (names.len() - 1)) % names.len();
        let granted = bucket.step(true);
        if !granted {
            assert!(bucket.step(false));
        }
        let ran = g.stride(&names[want]).unwrap().to_string();
        let expect = if granted { want } else { current };
        assert_eq!(ran, names[expect]);
        assert_eq!(g.guard().bucket(), &bucket);
        (switched, refused) = (switched + granted as usize, refused + !granted as usize);
        signal.push(expect);
    }
    assert!(admissible_by_definition(
        &switches(&signal),
        c.n0,
        c.na_num,
        c.na_den
    ));
    assert!(switched > 0);
    // Stay-then-switch by `request`: staying is always granted.
    let current = g.current_name().to_string();
    assert_eq!(g.request(&current), Ok(true));
    eprintln!("demo: {switched} switches, {refused} refusals in 200 strides");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The guard's granted strides, on random requests, are ADT by the root crate's window
    /// check, and each refusal is necessary.
    #[test]
    fn guard_grants_are_admissible_by_definition(
        n0 in 0u32..4, a in 1u32..7, b in 1u32..7,
        requests in prop::collection::vec(0u32..3, 0..50),
    ) {
        let mut g = Guard::new(n0.into(), a.into(), b.into(), 3, 0).unwrap();
        let mut signal = vec![0usize];
        for &p in &requests {
            let before = g;
            if g.request(p).unwrap() {
                signal.push(p as usize);
            } else {
                prop_assert_eq!(g, before);
                let mut more = signal.clone();
                more.push(p as usize);
                prop_assert!(!admissible_by_definition(&switches(&more), n0, a, b));
            }
        }
        prop_assert!(admissible_by_definition(&switches(&signal), n0, a, b));
    }
}
