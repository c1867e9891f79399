//! certify → verify on the demo library: the certificate verifies, is deterministic, and
//! every kind of false claim — re-signed with a valid key — is rejected with the failed
//! obligation named.

use ed25519_dalek::SigningKey;
use safeswitch::cert::envelope::seal;
use safeswitch::certify::{Certified, certify_library};
use safeswitch::library::Library;
use safeswitch_kernel::verify::{VerifyError, verify_envelope};
use safeswitch_kernel::{KernelError, Limits};
use serde_json::Value;
use std::sync::OnceLock;

fn demo() -> &'static (Library, Certified, Value) {
    static DEMO: OnceLock<(Library, Certified, Value)> = OnceLock::new();
    DEMO.get_or_init(|| {
        let lib = safeswitch::library::load(std::path::Path::new("models/demo-three-gaits.toml"))
            .unwrap();
        let c = certify_library(&lib).expect("demo certifies");
        let body = safeswitch::cert::body::body(&lib, &c);
        (lib, c, body)
    })
}

fn key() -> SigningKey {
    SigningKey::from_bytes(&[7u8; 32])
}

fn public() -> [u8; 32] {
    key().verifying_key().to_bytes()
}

fn check(body: &Value) -> Result<safeswitch_kernel::verify::Verified, VerifyError> {
    let env = seal(body, &key()).unwrap();
    verify_envelope(&env, &public(), &Limits::default())
}

#[test]
fn demo_certificate_verifies_with_the_papers_structure() {
    let (_, c, body) = demo();
    let v = check(body).expect("verifies");
    assert_eq!(v.claims, c.claims);
    // The demo mimics the paper: N̄0 ≥ 2 and N̄a < 1 (switching every stride is safe).
    assert!(v.claims.n0 >= 2, "N̄0 = {}", v.claims.n0);
    assert!(
        v.claims.na_num < v.claims.na_den,
        "N̄a = {}/{}",
        v.claims.na_num,
        v.claims.na_den
    );
    assert!(v.claims.delta > num_rational::BigRational::from_integer(0.into()));
}

#[test]
fn same_inputs_and_key_give_identical_bytes() {
    let (lib, _, body) = demo();
    let again = certify_library(lib).unwrap();
    let body2 = safeswitch::cert::body::body(lib, &again);
    assert_eq!(seal(body, &key()).unwrap(), seal(&body2, &key()).unwrap());
}

#[test]
fn wrong_key_is_rejected() {
    let (_, _, body) = demo();
    let env = seal(body, &key()).unwrap();
    let other = SigningKey::from_bytes(&[8u8; 32])
        .verifying_key()
        .to_bytes();
    assert!(matches!(
        verify_envelope(&env, &other, &Limits::default()),
        Err(VerifyError::Envelope(_))
    ));
}

#[test]
fn a_thousand_byte_flips_are_all_rejected() {
    let (_, _, body) = demo();
    let env = seal(body, &key()).unwrap();
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut rejected = 0;
    let n = 1200;
    for _ in 0..n {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let pos = (state >> 33) as usize % env.len();
        let mask = ((state >> 13) as u8) | 1;
        let mut bad = env.clone();
        bad[pos] ^= mask;
        if verify_envelope(&bad, &public(), &Limits::default()).is_err() {
            rejected += 1;
        } else {
            panic!("flipping byte {pos} with mask {mask:#04x} was accepted");
        }
    }
    assert_eq!(rejected, n);
}

/// Re-signs `body` after `edit` and expects an obligation failure whose message contains
/// `needle`.
fn false_claim(edit: impl FnOnce(&mut Value), needle: &str) -> KernelError {
    let (_, _, body) = demo();
    let mut b = body.clone();
    edit(&mut b);
    match check(&b) {
        Err(VerifyError::Obligation(e)) => {
            assert!(
                e.to_string().contains(needle),
                "failure {e} does not name {needle:?}"
            );
            e
        }
        other => panic!("expected an obligation failure naming {needle:?}, got {other:?}"),
    }
}

fn scale(v: &mut Value, num: i64, den: i64) {
    let q: num_rational::BigRational =
        safeswitch::rational::parse_rational(v.as_str().unwrap()).unwrap();
    *v = Value::String((q * num_rational::BigRational::new(num.into(), den.into())).to_string());
}

#[test]
fn raised_basin_level_fails_the_sos_identity() {
    let e = false_claim(
        |b| scale(&mut b["primitives"][1]["level"], 101, 100),
        "primitive G1-straight",
    );
    assert!(matches!(e, KernelError::IdentityMismatch { .. }), "{e:?}");
}

#[test]
fn lowered_pair_bound_fails_the_s_lemma() {
    // Find a pair with p ≠ q and lower its t by 0.1 %.
    let e = false_claim(
        |b| {
            let pairs = b["omega"]["pairs"].as_array_mut().unwrap();
            let k = pairs.iter().position(|x| x["p"] != x["q"]).unwrap();
            scale(&mut pairs[k]["t"], 999, 1000);
        },
        "ω pair",
    );
    assert!(matches!(e, KernelError::Matrix { .. }), "{e:?}");
}

#[test]
fn lowered_omega_is_below_a_pair_bound() {
    false_claim(
        |b| scale(&mut b["omega"]["value"], 999, 1000),
        "is below this pair's bound",
    );
}

#[test]
fn lowered_mu_is_rejected() {
    false_claim(|b| scale(&mut b["mu"], 999, 1000), "is below ω/κ");
}

#[test]
fn lowered_average_dwell_time_is_rejected() {
    let (_, c, _) = demo();
    // Just below the real bound ln μ / ln(ε/λ).
    let below = ((c.floats.na_real * 1000.0).floor() as u64).saturating_sub(1);
    false_claim(
        |b| {
            b["na"]["num"] = Value::from(below);
            b["na"]["den"] = Value::from(1000);
        },
        "N̄a",
    );
}

#[test]
fn raised_chatter_bound_fails_nesting() {
    false_claim(
        |b| {
            let n0 = b["n0"].as_u64().unwrap();
            b["n0"] = Value::from(n0 + 1);
        },
        "N̄0",
    );
}

#[test]
fn raised_delta_is_rejected() {
    false_claim(|b| scale(&mut b["disturbance"]["delta"], 2, 1), "δ = ");
}

#[test]
fn raised_kappa_past_a_basin_is_rejected() {
    false_claim(
        |b| {
            let c0 = b["primitives"][0]["level"].clone();
            b["kappa"] = c0;
            scale(&mut b["kappa"], 2, 1);
        },
        "κ",
    );
}

#[test]
fn lowered_sqrt_and_lambda_max_bounds_are_rejected() {
    false_claim(
        |b| scale(&mut b["disturbance"]["sqrt_bound"][0], 99, 100),
        "disturbance bounds",
    );
    false_claim(
        |b| scale(&mut b["disturbance"]["lambda_max"][2], 99, 100),
        "L·I − P",
    );
}

#[test]
fn raised_nesting_level_is_rejected() {
    false_claim(
        |b| scale(&mut b["nesting"]["r_star"], 11, 10),
        "nesting pair",
    );
}

/// The Lyapunov modes on the demo: `equation` is the level-only search of the Lyapunov
/// equation's P (the previous behaviour, δ ≈ 2.03·10⁻⁴, N̄a = 3/4); `each` searches every
/// shape and the shapes no longer nest; `common` uses one P for all three and beats `equation`;
/// `auto` (the default) picks the best, here `common`.
#[test]
fn lyapunov_modes_on_the_demo() {
    use safeswitch::library::LyapunovMode;
    use safeswitch::rational::to_f64;
    let (lib, auto, _) = demo();
    assert_eq!(lib.settings.lyapunov, LyapunovMode::Auto);
    let with = |m| {
        let mut l = lib.clone();
        l.settings.lyapunov = m;
        certify_library(&l)
    };
    let eq = with(LyapunovMode::Equation).expect("equation certifies");
    assert_eq!((eq.claims.na_num, eq.claims.na_den), (3, 4));
    let d_eq = to_f64(&eq.claims.delta);
    // (2.0345e-4 before s_p used min(r*, c_p) instead of c_p)
    assert!((d_eq - 2.7892e-4).abs() < 1e-7, "δ(equation) = {d_eq}");
    match with(LyapunovMode::Each) {
        Err(e) => assert!(e.to_string().contains("no κ"), "{e}"),
        Ok(c) => panic!("each-shape basins nested after all: {:?}", c.claims),
    }
    let common = with(LyapunovMode::Common).expect("common certifies");
    let p0 = &common.basins[0].certificate.lyapunov;
    assert!(
        common.basins.iter().all(|b| &b.certificate.lyapunov == p0),
        "common mode with different P"
    );
    assert!(common.claims.delta > eq.claims.delta);
    assert_eq!(auto.claims, common.claims, "auto should pick common here");
    // a mode the library file does not know is refused by name
    let bad = std::fs::read_to_string("models/demo-three-gaits.toml")
        .unwrap()
        .replacen("[settings]", "[settings]\nlyapunov = \"diagonal\"", 1);
    let err = safeswitch::library::parse(bad.as_bytes(), "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("diagonal"), "{err}");
}

/// Library errors name the file, and a map's error names its primitive and component.
#[test]
fn library_errors_name_the_file_and_the_primitive() {
    use safeswitch::library::parse;
    let e = parse(b"name = \"x\"\n", "empty.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("empty.toml: ") && e.contains("no [[primitive]]"),
        "{e}"
    );
    let typo = b"name = \"x\"\n[[primitive]]\nname = \"A\"\nfixed_point = [\"0\"]\nmap = [\"1/2*x0 +* x0\"]\n";
    let e = parse(typo, "typo.toml").unwrap_err().to_string();
    assert!(
        e.starts_with("typo.toml: primitive A: map component 0: "),
        "{e}"
    );
    // a TOML syntax error names the file once
    let e = parse(b"name = ", "bad.toml").unwrap_err().to_string();
    assert_eq!(e.matches("bad.toml").count(), 1, "{e}");
}
