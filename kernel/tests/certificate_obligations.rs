//! Each obligation of `check_switching` (and of the basin check behind it) refused on its own:
//! the demo reference certificate with one claim moved just past what its proof allows,
//! re-signed under a test key so that only the obligation can refuse it, and the refusal must
//! name that obligation. Boundary cases (a claim exactly at its limit) are accepted or refused
//! as the strict or non-strict inequality of `proofs/` says.

mod common;

use common::{rational, reference_body, text, verify_body};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use safeswitch_kernel::KernelError;
use safeswitch_kernel::verify::VerifyError;
use serde_json::Value;

type Q = BigRational;

fn demo() -> Value {
    reference_body("demo-three-gaits")
}

fn ratio(n: i64, d: i64) -> Q {
    Q::new(BigInt::from(n), BigInt::from(d))
}

/// The kind and context of an obligation failure.
fn failure(body: &Value) -> (&'static str, String) {
    match verify_body(body) {
        Ok(_) => ("accepted", String::new()),
        Err(VerifyError::Obligation(e)) => match e {
            KernelError::Limit { context, .. } => ("limit", context),
            KernelError::Shape { context, .. } => ("shape", context),
            KernelError::Matrix { context, .. } => ("matrix", context),
            KernelError::Range { context, .. } => ("range", context),
            KernelError::IdentityMismatch { context, .. } => ("identity", context),
            KernelError::NotFixedPoint { context, .. } => ("fixed point", context),
        },
        Err(e) => ("not an obligation", e.to_string()),
    }
}

#[track_caller]
fn refused(body: &Value, kind: &str, context: &str) {
    let (k, c) = failure(body);
    assert!(
        k == kind && c.starts_with(context),
        "expected a {kind} failure in {context:?}, got {k} in {c:?}"
    );
}

#[track_caller]
fn accepted(body: &Value) {
    if let Err(e) = verify_body(body) {
        panic!("refused: {e}");
    }
}

fn set(body: &Value, pointer: &str, v: Value) -> Value {
    let mut b = body.clone();
    *b.pointer_mut(pointer).expect(pointer) = v;
    b
}

fn get(body: &Value, pointer: &str) -> Q {
    rational(body.pointer(pointer).expect(pointer))
}

#[test]
fn the_demo_certificate_is_accepted_re_signed() {
    accepted(&demo());
}

#[test]
fn the_common_decay() {
    let b = demo();
    let lambda = get(&b, "/decay");
    refused(&set(&b, "/decay", text(&Q::one())), "range", "decay λ");
    refused(&set(&b, "/decay", text(&Q::zero())), "range", "decay λ");
    // below a primitive's own λ_p
    let below = &lambda - ratio(1, 1000);
    refused(&set(&b, "/decay", text(&below)), "range", "decay λ");
}

#[test]
fn kappa_omega_and_mu() {
    let b = demo();
    refused(&set(&b, "/kappa", text(&Q::zero())), "range", "κ");
    // κ above the smallest basin level
    let levels: Vec<Q> = (0..3)
        .map(|i| get(&b, &format!("/primitives/{i}/level")))
        .collect();
    let min_c = levels.iter().min().unwrap().clone();
    refused(
        &set(&b, "/kappa", text(&(&min_c + ratio(1, 1_000_000)))),
        "range",
        "κ",
    );
    // κ = min c_p itself passes the κ obligation (κ ≤ min c_p), and is then refused by an ω
    // pair's S-lemma matrix at the raised level (no valid certificate has κ = c_p: nesting
    // needs c_p > r* ≥ ω ≥ κ)
    let (k, c) = failure(&set(&b, "/kappa", text(&min_c)));
    assert!(k == "matrix" && c.starts_with("ω pair"), "{k} in {c:?}");
    // ω below the largest pair bound t (ω equal to it is allowed)
    let ts: Vec<Q> = b["omega"]["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| rational(&p["t"]))
        .collect();
    let t_max = ts.iter().max().unwrap().clone();
    let omega = get(&b, "/omega/value");
    assert!(omega >= t_max);
    refused(
        &set(
            &b,
            "/omega/value",
            text(&(&t_max - ratio(1, 1_000_000_000))),
        ),
        "range",
        "ω pair",
    );
    // μ just below ω/κ
    let kappa = get(&b, "/kappa");
    let mu_min = &omega / &kappa;
    refused(
        &set(&b, "/mu", text(&(&mu_min - ratio(1, 1_000_000_000)))),
        "range",
        "μ",
    );
    // a pair's τ negative
    refused(
        &set(&b, "/omega/pairs/1/tau", text(&ratio(-1, 2))),
        "range",
        "ω pair",
    );
    // a pair's t lowered: its S-lemma matrix is no longer PSD
    let t1 = get(&b, "/omega/pairs/1/t");
    refused(
        &set(&b, "/omega/pairs/1/t", text(&(&t1 / ratio(2, 1)))),
        "matrix",
        "ω pair",
    );
}

#[test]
fn the_pair_sets() {
    let b = demo();
    // a pair twice (the last replaced by the first)
    let mut dup = b.clone();
    let first = dup["omega"]["pairs"][0].clone();
    let n = dup["omega"]["pairs"].as_array().unwrap().len();
    dup["omega"]["pairs"][n - 1] = first;
    refused(&dup, "shape", "ω pairs");
    // a pair missing
    let mut missing = b.clone();
    missing["nesting"]["pairs"].as_array_mut().unwrap().pop();
    refused(&missing, "shape", "nesting pairs");
    // a pair naming primitive 3 of 3
    refused(
        &set(&b, "/omega/pairs/0/q", Value::from(3)),
        "shape",
        "ω pairs",
    );
    refused(
        &set(&b, "/omega/pairs/0/p", Value::from(3)),
        "shape",
        "ω pairs",
    );
}

#[test]
fn nesting() {
    let b = demo();
    refused(&set(&b, "/nesting/r_star", text(&Q::zero())), "range", "r*");
    // a nesting bound raised to the basin level c_q itself (t < c_q is required)
    let pairs = b["nesting"]["pairs"].as_array().unwrap();
    let (i, p) = pairs
        .iter()
        .enumerate()
        .find(|(_, p)| p["p"] != p["q"])
        .unwrap();
    let q = p["q"].as_u64().unwrap();
    let c_q = get(&b, &format!("/primitives/{q}/level"));
    refused(
        &set(&b, &format!("/nesting/pairs/{i}/t"), text(&c_q)),
        "range",
        "nesting pair",
    );
}

#[test]
fn epsilon_and_the_average_dwell_time() {
    let b = demo();
    let lambda = get(&b, "/decay");
    refused(&set(&b, "/epsilon", text(&lambda)), "range", "ε");
    refused(&set(&b, "/epsilon", text(&Q::one())), "range", "ε");
    refused(&set(&b, "/na/num", Value::from(0)), "range", "N̄a");
    refused(&set(&b, "/na/den", Value::from(0)), "range", "N̄a");
    // N̄a = num/den lowered by one step of the numerator: (ε/λ)^(num−1) < μ^den
    let num = b["na"]["num"].as_u64().unwrap();
    refused(&set(&b, "/na/num", Value::from(num - 1)), "range", "N̄a");
    // not in lowest terms but equal: accepted
    let den = b["na"]["den"].as_u64().unwrap();
    let mut scaled = set(&b, "/na/num", Value::from(2 * num));
    scaled["na"]["den"] = Value::from(2 * den);
    accepted(&scaled);
}

#[test]
fn the_chatter_bound_and_the_disturbance_bounds() {
    let b = demo();
    // N̄0 = 0 is a valid chatter bound (proofs/dwell-time.md: nothing needs N̄0 ≥ 1); one more
    // than the demo's N̄0 = 2 breaks μ^N̄0·(ω + …) ≤ r*
    accepted(&set(&b, "/n0", Value::from(0)));
    let n0 = b["n0"].as_u64().unwrap();
    refused(&set(&b, "/n0", Value::from(n0 + 1)), "range", "N̄0");
    refused(
        &set(&b, "/disturbance/delta", text(&ratio(-1, 1000))),
        "range",
        "δ",
    );
    // L_p below λ_max(P_p): L·I − P is not PSD
    let l0 = get(&b, "/disturbance/lambda_max/0");
    refused(
        &set(&b, "/disturbance/lambda_max/0", text(&(&l0 / ratio(2, 1)))),
        "matrix",
        "L·I − P",
    );
    // s_p negative, and s_p² just below λ·c_p·L_p
    refused(
        &set(&b, "/disturbance/sqrt_bound/0", text(&ratio(-1, 2))),
        "range",
        "disturbance bounds",
    );
    let s0 = get(&b, "/disturbance/sqrt_bound/0");
    refused(
        &set(
            &b,
            "/disturbance/sqrt_bound/0",
            text(&(&s0 * ratio(999, 1000))),
        ),
        "range",
        "disturbance bounds",
    );
    // one bound too few
    let mut short = b.clone();
    short["disturbance"]["sqrt_bound"]
        .as_array_mut()
        .unwrap()
        .pop();
    refused(&short, "shape", "disturbance");
    // with δ = 0 the obligation is μ^N̄0·ω ≤ r*: N̄0 far too large fails it
    let mut big = set(&b, "/disturbance/delta", text(&Q::zero()));
    big["n0"] = Value::from(60);
    refused(&big, "range", "N̄0 and δ");
}

#[test]
fn each_basin_is_checked() {
    let b = demo();
    // the level raised: the identity no longer holds
    let c = get(&b, "/primitives/1/level");
    refused(
        &set(&b, "/primitives/1/level", text(&(&c * ratio(11, 10)))),
        "identity",
        "primitive G1-straight",
    );
    // a primitive's λ_p lowered: the identity breaks
    let lp = get(&b, "/primitives/2/decay");
    refused(
        &set(&b, "/primitives/2/decay", text(&(&lp * ratio(9, 10)))),
        "identity",
        "primitive G2-left",
    );
    // one Gram entry of the remainder changed by one unit of its denominator (symmetrically)
    let x = get(&b, "/primitives/0/remainder/gram/0/1");
    let y = &x + Q::new(BigInt::one(), x.denom().clone());
    let mut g = set(&b, "/primitives/0/remainder/gram/0/1", text(&y));
    g["primitives"][0]["remainder"]["gram"][1][0] = text(&y);
    refused(&g, "identity", "primitive G0-right");
    // a map coefficient changed: the fixed point or the identity breaks
    let c0 = get(&b, "/primitives/0/map/0/0/c");
    let changed = set(
        &b,
        "/primitives/0/map/0/0/c",
        text(&(&c0 + ratio(1, 1_000_000))),
    );
    let (k, ctx) = failure(&changed);
    assert!(
        (k == "fixed point" || k == "identity") && ctx.starts_with("primitive G0-right"),
        "{k} in {ctx}"
    );
    // different dimensions
    let mut dim = b.clone();
    dim["primitives"][1]["fixed_point"]
        .as_array_mut()
        .unwrap()
        .pop();
    assert_ne!(failure(&dim).0, "accepted");
}

#[test]
fn the_power_size_limits() {
    // check_power_size refuses x^k when bits(x)·k > 16·max_bits (65,536 by default) before
    // computing it. μ = 2^127 + 1 (128 bits) with N̄a = 111/1 ((ε/λ)^111 = (20/9)^111 ≥ μ) passes
    // steps 5–7; then N̄0 = 512 is exactly at the size limit (128·512 = 65,536: computed, and
    // refused by the obligation itself), N̄0 = 513 just past it (refused as too large to
    // compute).
    let b = demo();
    let mu = (BigInt::one() << 127u32) + BigInt::one();
    let mut big_mu = set(&b, "/mu", Value::String(mu.to_string()));
    big_mu["na"]["num"] = Value::from(111);
    big_mu["na"]["den"] = Value::from(1);
    refused(&set(&big_mu, "/n0", Value::from(512)), "range", "N̄0 and δ");
    refused(&set(&big_mu, "/n0", Value::from(513)), "limit", "N̄0");
    refused(&set(&big_mu, "/n0", Value::from(1000)), "limit", "N̄0");
    accepted(&set(&big_mu, "/n0", Value::from(0)));
    // N̄a = a/b: μ (20 bits) to the power b = 3276 is within the limit (65,520 bits) and the
    // certificate with N̄a = 2300/3276 ≥ ln μ / ln(ε/λ) = 0.6987 is accepted; b = 3277 (65,540)
    // is refused before computing μ^b, and so is a = 13108 for ε/λ = 20/9 (5 bits: 65,540)
    assert_eq!(get(&b, "/mu").numer().bits(), 20);
    let mut na = set(&b, "/na/num", Value::from(2300));
    na["na"]["den"] = Value::from(3276);
    accepted(&na);
    na["na"]["num"] = Value::from(2301);
    na["na"]["den"] = Value::from(3277);
    refused(&na, "limit", "N̄a");
    let mut na = set(&b, "/na/num", Value::from(13107));
    na["na"]["den"] = Value::from(1);
    accepted(&na);
    na["na"]["num"] = Value::from(13108);
    refused(&na, "limit", "N̄a");
}

/// `x^k` (the test's own, not the kernel's `pow`).
fn power(x: &Q, k: u64) -> Q {
    (0..k).fold(Q::one(), |acc, _| acc * x)
}

/// `μ^N̄0·(ω + (ε/λ)·ᾱ(δ)/(1 − ε))` of a body, `ᾱ(δ) = max_p 2·s_p·δ + L_p·δ²`, as in
/// `proofs/dwell-time.md`.
fn reach(b: &Value) -> Q {
    let delta = get(b, "/disturbance/delta");
    let two = ratio(2, 1);
    let alpha = (0..b["disturbance"]["sqrt_bound"].as_array().unwrap().len())
        .map(|k| {
            let s = get(b, &format!("/disturbance/sqrt_bound/{k}"));
            let l = get(b, &format!("/disturbance/lambda_max/{k}"));
            &two * s * &delta + l * &delta * &delta
        })
        .max()
        .unwrap();
    let (eps, lambda) = (get(b, "/epsilon"), get(b, "/decay"));
    let inflation = (&eps / &lambda) * alpha / (Q::one() - &eps);
    power(&get(b, "/mu"), b["n0"].as_u64().unwrap()) * (get(b, "/omega/value") + inflation)
}

#[test]
fn claims_exactly_at_their_bounds_are_accepted() {
    // Each non-strict obligation of proofs/ with equality, re-signed: accepted; the strict
    // comparison in its place (a `<` for `≤`) would refuse it.
    let b = demo();
    // μ = ω/κ exactly (μκ ≥ ω)
    let mu_min = get(&b, "/omega/value") / get(&b, "/kappa");
    accepted(&set(&b, "/mu", text(&mu_min)));
    // (ε/λ)^a = μ^b exactly: μ = ε/λ = 20/9 with N̄a = 1/1 (and N̄0 = 0, since μ² = 4.9 would
    // break μ^N̄0·(ω + …) ≤ r*)
    let ratio_el = get(&b, "/epsilon") / get(&b, "/decay");
    assert_eq!(ratio_el, ratio(20, 9));
    let mut na = set(&b, "/mu", text(&ratio_el));
    na["na"]["num"] = Value::from(1);
    na["na"]["den"] = Value::from(1);
    na["n0"] = Value::from(0);
    accepted(&na);
    // and μ one part in 10⁹ above it is refused by N̄a
    let mut na_over = set(
        &na,
        "/mu",
        text(&(&ratio_el * ratio(1_000_000_001, 1_000_000_000))),
    );
    na_over["n0"] = Value::from(0);
    refused(&na_over, "range", "N̄a");
    // r* = μ^N̄0·(ω + (ε/λ)·ᾱ(δ)/(1 − ε)) exactly (a smaller r* only weakens the nesting
    // and s_p obligations); one part in 10¹² less is refused
    let r = reach(&b);
    assert!(r < get(&b, "/nesting/r_star"));
    accepted(&set(&b, "/nesting/r_star", text(&r)));
    refused(
        &set(
            &b,
            "/nesting/r_star",
            text(&(&r * ratio(999_999_999_999, 1_000_000_000_000))),
        ),
        "range",
        "N̄0 and δ",
    );
    // s_0² = λ·min(r*, c_0)·L_0 exactly: L_0 raised to s_0²/(λ·r*) (r* < c_0 here, so the
    // minimum is r*; a larger L_0 keeps L·I − P ⪰ 0), δ halved to keep the N̄0 obligation
    let (lambda, r_star) = (get(&b, "/decay"), get(&b, "/nesting/r_star"));
    let c0 = get(&b, "/primitives/0/level");
    assert!(r_star < c0);
    let s0 = get(&b, "/disturbance/sqrt_bound/0");
    let l0 = get(&b, "/disturbance/lambda_max/0");
    let l_at = &s0 * &s0 / (&lambda * &r_star);
    assert!(l_at > l0);
    let mut s_eq = set(&b, "/disturbance/lambda_max/0", text(&l_at));
    let delta = get(&b, "/disturbance/delta");
    s_eq["disturbance"]["delta"] = text(&(&delta / ratio(2, 1)));
    accepted(&s_eq);
    // (a kernel taking max(r*, c_0) instead would refuse s_eq: s_0² < λ·c_0·L_0 there); s_0
    // just short, L_0 one part in 10⁹ above, is refused
    let mut s_low = s_eq.clone();
    s_low["disturbance"]["lambda_max"][0] = text(&(&l_at * ratio(1_000_000_001, 1_000_000_000)));
    refused(&s_low, "range", "disturbance bounds of primitive");
}

#[test]
fn the_force_budget_exactly_at_delta_is_accepted() {
    // biped3d: e + h + g1·F̄ + g2·F̄² ≤ δ; δ lowered to the budget itself (a smaller δ only
    // eases the N̄0 obligation) is accepted, one part in 10¹² less is refused
    let b = reference_body("biped3d");
    let f = |k: &str| get(&b, &format!("/disturbance/force/{k}"));
    let bound = f("bound");
    let spent = f("residual") + f("shift") + f("gain") * &bound + f("gain2") * &bound * &bound;
    assert!(spent < get(&b, "/disturbance/delta"));
    let at = set(&b, "/disturbance/delta", text(&spent));
    let claims = match verify_body(&at) {
        Ok(v) => v.claims,
        Err(e) => panic!("refused: {e}"),
    };
    assert_eq!(claims.delta, spent);
    refused(
        &set(
            &b,
            "/disturbance/delta",
            text(&(&spent * ratio(999_999_999_999, 1_000_000_000_000))),
        ),
        "range",
        "force budget",
    );
    // the biped's g2 is 0; with g2 = 10⁻⁶ (its term now counts; δ − budget leaves about 3·10⁻⁶)
    // the same at the new budget
    let g2 = ratio(1, 1_000_000);
    let spent2 = &spent + &g2 * &bound * &bound;
    let mut with_g2 = set(&b, "/disturbance/force/gain2", text(&g2));
    with_g2["disturbance"]["delta"] = text(&spent2);
    accepted(&with_g2);
    with_g2["disturbance"]["delta"] = text(&(&spent2 * ratio(999_999_999_999, 1_000_000_000_000)));
    refused(&with_g2, "range", "force budget");
    // and each term is needed: δ at the budget without one of them is refused
    for (k, term) in [
        ("residual", f("residual")),
        ("shift", f("shift")),
        ("gain", f("gain") * &bound),
    ] {
        let short = &spent - &term;
        let low = set(&b, "/disturbance/delta", text(&short));
        refused(&low, "range", "force budget");
        assert!(term > Q::zero(), "{k}");
    }
}

#[test]
fn the_verified_statement_names_the_class_delta_and_force() {
    let statement = |b: &Value| match verify_body(b) {
        Ok(v) => v.claims.statement(),
        Err(e) => panic!("refused: {e}"),
    };
    let b = demo();
    let delta = get(&b, "/disturbance/delta");
    let s = statement(&b);
    assert!(
        s.contains("a switch at every stride included (ADT(N̄0, N̄a) with N̄0 = 2, N̄a = 7/10 ≤ 1"),
        "{s}"
    );
    assert!(s.contains(&format!("|d| ≤ δ = {delta}")), "{s}");
    assert!(!s.contains("force"), "{s}");
    // N̄a = 10/10 (= 1, not in lowest terms: read as given) admits every signal
    let mut one = set(&b, "/na/num", Value::from(10));
    one["na"]["den"] = Value::from(10);
    let s = statement(&one);
    assert!(s.contains("a switch at every stride included"), "{s}");
    assert!(s.contains("N̄0 = 2, N̄a = 10/10 ≤ 1"), "{s}");
    // N̄a = 11/10 > 1: the dwell-time class
    let mut above = set(&b, "/na/num", Value::from(11));
    above["na"]["den"] = Value::from(10);
    let s = statement(&above);
    assert!(
        s.contains("with chatter bound N0 ≤ 2 and average dwell time Na ≥ 11/10 strides"),
        "{s}"
    );
    // δ = 0: no disturbance sentence
    let s = statement(&set(&b, "/disturbance/delta", text(&Q::zero())));
    assert!(!s.contains("disturbances"), "{s}");
    assert!(
        s.contains("keeps the state inside ∩_p int B_p forever.\n"),
        "{s}"
    );
    // the biped's force sentence: F̄, its decimal value, and β(F̄) as the body states them
    let biped = reference_body("biped3d");
    let (bound, gain, gain2) = (
        get(&biped, "/disturbance/force/bound"),
        get(&biped, "/disturbance/force/gain"),
        get(&biped, "/disturbance/force/gain2"),
    );
    let approx = bound.numer().to_string().parse::<f64>().unwrap()
        / bound.denom().to_string().parse::<f64>().unwrap();
    let s = statement(&biped);
    assert!(
        s.contains(&format!("|F(t)| ≤ F̄ = {bound} N ≈ {approx:.3} N")),
        "{s}"
    );
    assert!(s.contains(&format!("β(F̄) = {gain}·F̄ + {gain2}·F̄²")), "{s}");
}

#[test]
fn the_number_of_primitives_and_names() {
    use safeswitch_kernel::{Limits, check_switching};
    let cert = verify_body(&demo()).expect("demo").certificate;
    assert_eq!(cert.primitives.len(), 3);
    let shape_of = |r: Result<_, KernelError>| match r {
        Err(KernelError::Shape { context, .. }) => context,
        other => panic!("expected a shape error, got {other:?}"),
    };
    let l = Limits::default();
    // no primitive (and no name)
    let mut none = cert.clone();
    none.primitives.clear();
    none.names.clear();
    assert_eq!(shape_of(check_switching(&none, &l)), "primitives");
    // a name more, a name fewer than primitives
    let mut extra = cert.clone();
    extra.names.push("G3".into());
    assert_eq!(shape_of(check_switching(&extra, &l)), "primitives");
    let mut fewer = cert.clone();
    fewer.names.pop();
    assert_eq!(shape_of(check_switching(&fewer, &l)), "primitives");
    // at most max_matrix primitives: 3 of at most 2 refused; 3 of at most 3 pass that check
    // (and are then refused by the first Gram matrix, of 5 rows, as a limit)
    let small = |m: usize| Limits {
        max_matrix: m,
        ..Limits::default()
    };
    assert_eq!(shape_of(check_switching(&cert, &small(2))), "primitives");
    assert!(
        matches!(
            check_switching(&cert, &small(3)),
            Err(KernelError::Limit { .. })
        ),
        "{:?}",
        check_switching(&cert, &small(3))
    );
    assert!(check_switching(&cert, &l).is_ok());
}

/// A small certificate built here, not by the producer: one primitive in three dimensions,
/// ρ(z) = z/2 about z* = 0, V = zᵀPz with P = 4I − J (J all ones; eigenvalues 1, 4, 4; its
/// off-diagonal entries matter: flipping their signs gives eigenvalues 5, 2, 2), λ_p = λ = 1/2,
/// so λV − V∘ρ = V/4 = zᵀ(P/4)z with no multiplier. κ = ω = 1/2, μ = 1, r* = 3/4, ε = 3/4,
/// N̄a = 1, N̄0 = 0; L = 4 = λ_max(P) exactly, s = 5/4 (s² = 25/16 ≥ λ·r*·L = 3/2), δ = 1/100.
fn three_dimensional(l: Q) -> safeswitch_kernel::SwitchingCertificate {
    use safeswitch_kernel::{
        BasinCertificate, Disturbance, Gram, PairBound, Poly, SwitchingCertificate,
    };
    let n = 3;
    let p: Vec<Vec<Q>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| if i == j { ratio(3, 1) } else { ratio(-1, 1) })
                .collect()
        })
        .collect();
    let unit = |i: usize| -> Vec<u32> { (0..n).map(|j| u32::from(i == j)).collect() };
    let basin = BasinCertificate {
        map: (0..n)
            .map(|i| Poly::from_terms(n, [(unit(i), ratio(1, 2))]))
            .collect(),
        fixed_point: vec![Q::zero(); n],
        lyapunov: p.clone(),
        decay: ratio(1, 2),
        level: Q::one(),
        multiplier: Gram {
            basis: vec![],
            matrix: vec![],
        },
        remainder: Gram {
            basis: (0..n).map(unit).collect(),
            matrix: p
                .iter()
                .map(|row| row.iter().map(|x| x / ratio(4, 1)).collect())
                .collect(),
        },
    };
    let pair = |t: Q| PairBound {
        p: 0,
        q: 0,
        t,
        tau: Q::one(),
    };
    SwitchingCertificate {
        names: vec!["A".into()],
        primitives: vec![basin],
        decay: ratio(1, 2),
        kappa: ratio(1, 2),
        omega: ratio(1, 2),
        omega_pairs: vec![pair(ratio(1, 2))],
        mu: Q::one(),
        r_star: ratio(3, 4),
        nesting_pairs: vec![pair(ratio(3, 4))],
        n0: 0,
        epsilon: ratio(3, 4),
        na_num: 1,
        na_den: 1,
        disturbance: Disturbance {
            delta: ratio(1, 100),
            lambda_max: vec![l],
            sqrt_bound: vec![ratio(5, 4)],
            force: None,
        },
    }
}

#[test]
fn a_three_dimensional_certificate_at_its_eigenvalue_bound() {
    use safeswitch_kernel::{Limits, check_switching};
    let l = Limits::default();
    // L = λ_max(P) = 4: L·I − P ⪰ 0 holds with equality (singular); L just below is refused
    let claims = check_switching(&three_dimensional(ratio(4, 1)), &l).expect("accepted");
    assert_eq!(claims.delta, ratio(1, 100));
    match check_switching(
        &three_dimensional(ratio(4, 1) - ratio(1, 1_000_000_000)),
        &l,
    ) {
        Err(KernelError::Matrix { context, .. }) => {
            assert_eq!(context, "L·I − P of primitive A")
        }
        other => panic!("expected L·I − P to fail, got {other:?}"),
    }
    // the basin identity is exact: P/4 replaced by P/5 in Q leaves V/20 unexplained
    let mut wrong = three_dimensional(ratio(4, 1));
    for row in &mut wrong.primitives[0].remainder.matrix {
        for x in row {
            *x = &*x * ratio(4, 5);
        }
    }
    assert!(matches!(
        check_switching(&wrong, &l),
        Err(KernelError::IdentityMismatch { .. })
    ));
}
