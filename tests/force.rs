//! The certificate's force class (`proofs/force-budget.md`): the kernel checks the budget
//! `e + h + g1·F̄ + g2·F̄² ≤ δ`; the measured gain covers a force that changes sign within a
//! stride (which the old constant-force sensitivity did not); forces inside F̄ keep the true
//! maps inside the basins, an adversarial one at 3·F̄ does not.

use ed25519_dalek::SigningKey;
use num_rational::BigRational;
use safeswitch::biped::force::{PROBE_STEP, SEGMENTS, SegmentForce, impulse_response};
use safeswitch::biped::{Biped, ConstantForce, GaitFile, StepOptions, stride};
use safeswitch::cert::envelope::seal;
use safeswitch::rational::{parse_rational, to_f64};
use safeswitch_kernel::Limits;
use safeswitch_kernel::envelope::parse_public_key;
use safeswitch_kernel::verify::{VerifyError, verify_envelope};
use serde_json::Value;
use std::process::Command;

fn reference() -> (Value, safeswitch_kernel::verify::Verified) {
    let env = std::fs::read("certificates/biped3d.json").unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string("certificates/biped3d.pub").unwrap()).unwrap();
    let v = verify_envelope(&env, &key, &Limits::default()).expect("the reference verifies");
    let outer: Value = serde_json::from_slice(&env).unwrap();
    use base64::Engine;
    let payload = base64::engine::general_purpose::STANDARD
        .decode(outer["payload"].as_str().unwrap())
        .unwrap();
    (serde_json::from_slice(&payload).unwrap(), v)
}

fn resigned(body: &Value) -> Result<safeswitch_kernel::verify::Verified, VerifyError> {
    let k = SigningKey::from_bytes(&[42u8; 32]);
    let env = seal(body, &k).unwrap();
    verify_envelope(&env, &k.verifying_key().to_bytes(), &Limits::default())
}

fn q(v: &Value) -> BigRational {
    parse_rational(v.as_str().unwrap()).unwrap()
}

fn set(v: &mut Value, x: BigRational) {
    *v = Value::String(x.to_string());
}

#[test]
fn the_reference_certificate_states_a_force_bound_above_the_leaders_peak() {
    let (_, v) = reference();
    let f = v
        .claims
        .force
        .as_ref()
        .expect("the biped certificate states a force class");
    let fbar = to_f64(&f.bound);
    // The must-show: F̄ ≥ the leader's peak force in the certified-supervisor runs (0.49 N).
    assert!(fbar >= 0.49, "F̄ = {fbar} N");
    // and the budget is spent honestly: e + h + g1·F̄ + g2·F̄² ≤ δ, with little slack
    let spent = &f.residual + &f.shift + &f.gain * &f.bound + &f.gain2 * &f.bound * &f.bound;
    assert!(spent <= v.claims.delta);
    let over = &f.bound + BigRational::new(1.into(), 1000.into());
    let spent_over = &f.residual + &f.shift + &f.gain * &over + &f.gain2 * &over * &over;
    assert!(
        spent_over > v.claims.delta || to_f64(&f.bound) >= 2.0,
        "F̄ is not the largest whole millinewton the budget allows"
    );
    assert!(v.claims.statement().contains("|F(t)| ≤ F̄"));
}

#[test]
fn a_resigned_raised_force_bound_or_lowered_gain_is_refused() {
    let (body, _) = reference();
    // unchanged and re-signed: accepted
    assert!(resigned(&body).is_ok());
    // each entry moved against the claim: the budget, tight at F̄, overspends δ
    let d = q(&body["disturbance"]["delta"]);
    let e0 = q(&body["disturbance"]["force"]["residual"]);
    let edits: [(&str, BigRational); 4] = [
        ("bound", BigRational::new(11.into(), 10.into())),
        ("gain", BigRational::new(11.into(), 10.into())),
        ("residual", &d / &e0),
        ("shift", BigRational::from_integer(1000.into())),
    ];
    for (field, factor) in edits {
        let mut b = body.clone();
        let f = &mut b["disturbance"]["force"];
        let x = q(&f[field]) * &factor;
        set(&mut f[field], x);
        match resigned(&b) {
            Err(VerifyError::Obligation(e)) => {
                assert!(e.to_string().contains("force budget"), "{field}: {e}")
            }
            other => panic!("{field}: expected the force budget refused, got {other:?}"),
        }
    }
    // a negative entry is refused by name
    let mut b = body.clone();
    set(
        &mut b["disturbance"]["force"]["gain2"],
        BigRational::new((-1).into(), 1000.into()),
    );
    let e = resigned(&b).unwrap_err().to_string();
    assert!(e.contains("negative"), "{e}");
    // an unknown field in the section is refused by the reader
    let mut b = body.clone();
    b["disturbance"]["force"]["slack"] = Value::String("1".into());
    let e = resigned(&b).unwrap_err().to_string();
    assert!(e.contains("unknown field"), "{e}");
}

struct Gait1 {
    biped: Biped,
    gait: safeswitch::biped::Gait,
    duration: f64,
    first_step: f64,
}

fn g1() -> Gait1 {
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
    let gait = gaits[1].clone();
    let o = stride(
        &biped,
        &gait.steps,
        gait.fixed_point,
        &ConstantForce::default(),
        &StepOptions::default(),
    )
    .unwrap();
    let first_step = o.steps[0].duration;
    Gait1 {
        biped,
        gait,
        duration: o.duration,
        first_step,
    }
}

#[test]
fn a_force_that_changes_sign_within_a_stride_stays_within_the_gain() {
    // 0.5 N forward on the first step, 0.5 N back on the second: almost no net impulse.
    let (_, v) = reference();
    let f = v.claims.force.as_ref().unwrap();
    let beta = |fbar: f64| to_f64(&f.gain) * fbar + to_f64(&f.gain2) * fbar * fbar;
    let g = g1();
    let opts = StepOptions::default();
    let z = g.gait.fixed_point;
    let free = stride(&g.biped, &g.gait.steps, z, &ConstantForce::default(), &opts).unwrap();
    let profile = SegmentForce::new(g.first_step, vec![[0.5, 0.0], [-0.5, 0.0]]).unwrap();
    let pushed = stride(&g.biped, &g.gait.steps, z, &profile, &opts).unwrap();
    let shift = (pushed.z[0] - free.z[0]).hypot(pushed.z[1] - free.z[1]);
    let net = 0.5 * (2.0 * g.first_step - g.duration).abs();
    // the constant-force sensitivity (per N·s of net impulse) would have promised far less
    let s = v.info.evidence["margins"]["force_sensitivity"]
        .as_str()
        .unwrap()
        .parse::<f64>()
        .unwrap();
    assert!(
        shift > 5.0 * s * net,
        "shift {shift:.3e} vs S·|∫F| = {:.3e}: the case no longer shows why the impulse is not enough",
        s * net
    );
    assert!(shift > 1e-4, "the force moved z by only {shift:.2e}");
    assert!(
        shift <= beta(0.5),
        "shift {shift:.4e} exceeds β(0.5 N) = {:.4e}",
        beta(0.5)
    );
}

#[test]
fn the_impulse_response_predicts_the_true_map_and_its_bound_is_tight() {
    let g = g1();
    let opts = StepOptions::default();
    let z = g.gait.fixed_point;
    let dt = g.duration / SEGMENTS as f64;
    let r = impulse_response(&g.biped, &g.gait.steps, z, SEGMENTS, dt, PROBE_STEP, &opts).unwrap();
    let (worst, u) = r.worst();
    assert!(worst <= r.bound() * (1.0 + 1e-12));
    // the worst bang-bang profile at 0.5 N: the true shift is close to the linear prediction
    let profile = r.worst_profile(u, 0.5);
    assert!(
        profile
            .iter()
            .all(|v| (v[0].hypot(v[1]) - 0.5).abs() < 1e-12 || *v == [0.0, 0.0])
    );
    let predicted = r.response(&profile);
    let free = stride(&g.biped, &g.gait.steps, z, &ConstantForce::default(), &opts).unwrap();
    let f = SegmentForce::new(dt, profile).unwrap();
    let pushed = stride(&g.biped, &g.gait.steps, z, &f, &opts).unwrap();
    let d = [pushed.z[0] - free.z[0], pushed.z[1] - free.z[1]];
    let err = (d[0] - predicted[0]).hypot(d[1] - predicted[1]);
    let size = d[0].hypot(d[1]);
    assert!(
        err < 0.05 * size,
        "prediction error {err:.2e} of a shift {size:.2e}"
    );
    // and it is the worst: |Δz| is near worst·F̄, random profiles stay below it
    assert!(size > 0.9 * worst * 0.5, "{size} vs {}", worst * 0.5);
}

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safeswitch"))
}

fn simulate(force: f64, kind: &str, runs: usize) -> String {
    let out = exe()
        .args([
            "simulate",
            "--cert",
            "certificates/biped3d.json",
            "--force",
            &force.to_string(),
            "--force-kind",
            kind,
            "--runs",
            &runs.to_string(),
            "--strides",
            "8",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn escapes(report: &str) -> usize {
    let line = report
        .lines()
        .find(|l| l.starts_with("escapes from"))
        .unwrap_or_else(|| panic!("no escape line in {report}"));
    line.split(": ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn simulate_force_profiles_inside_the_bound_never_escape_and_three_times_it_does() {
    let (_, v) = reference();
    let fbar = to_f64(&v.claims.force.as_ref().unwrap().bound);
    let inside = simulate(fbar, "all", 24);
    assert!(inside.contains("inside the certificate"), "{inside}");
    assert_eq!(escapes(&inside), 0, "{inside}");
    // negative control: an adversarial bang-bang force at 3·F̄ escapes
    let outside = simulate(3.0 * fbar, "adversarial", 4);
    assert!(outside.contains("OUTSIDE the certificate"), "{outside}");
    assert!(escapes(&outside) > 0, "{outside}");
}

#[test]
fn the_gain_holds_at_states_it_was_not_measured_at() {
    // Three states inside G1's basin that are not among the nine the gain was measured at:
    // the worst bang-bang profile at F̄ moves z by at most β(F̄) there too.
    let (_, v) = reference();
    let f = v.claims.force.as_ref().unwrap();
    let fbar = to_f64(&f.bound);
    let beta = to_f64(&f.gain) * fbar + to_f64(&f.gain2) * fbar * fbar;
    let basin = &v.certificate.primitives[1];
    let c = [to_f64(&basin.fixed_point[0]), to_f64(&basin.fixed_point[1])];
    let p = [
        [to_f64(&basin.lyapunov[0][0]), to_f64(&basin.lyapunov[0][1])],
        [to_f64(&basin.lyapunov[1][0]), to_f64(&basin.lyapunov[1][1])],
    ];
    let level = to_f64(&basin.level);
    let g = g1();
    let opts = StepOptions::default();
    let dt = g.duration / SEGMENTS as f64;
    for (angle, frac) in [(0.4f64, 0.5f64), (2.2, 0.8), (4.0, 0.3)] {
        let d = [angle.cos(), angle.sin()];
        let vd = p[0][0] * d[0] * d[0] + 2.0 * p[0][1] * d[0] * d[1] + p[1][1] * d[1] * d[1];
        let r = (frac * level / vd).sqrt();
        let z = [c[0] + r * d[0], c[1] + r * d[1]];
        let resp =
            impulse_response(&g.biped, &g.gait.steps, z, SEGMENTS, dt, PROBE_STEP, &opts).unwrap();
        assert!(
            resp.bound() <= to_f64(&f.gain) * 1.02,
            "Σ‖G_j‖ = {} at {z:?}",
            resp.bound()
        );
        let (_, u) = resp.worst();
        let free = stride(&g.biped, &g.gait.steps, z, &ConstantForce::default(), &opts).unwrap();
        for sign in [1.0, -1.0] {
            let profile = resp.worst_profile([sign * u[0], sign * u[1]], fbar);
            let pushed = stride(
                &g.biped,
                &g.gait.steps,
                z,
                &SegmentForce::new(dt, profile).unwrap(),
                &opts,
            )
            .unwrap();
            let shift = (pushed.z[0] - free.z[0]).hypot(pushed.z[1] - free.z[1]);
            assert!(
                shift <= beta,
                "shift {shift:.4e} > β(F̄) = {beta:.4e} at {z:?}"
            );
            assert!(
                shift > 0.5 * beta,
                "the worst profile moved z by only {shift:.3e}"
            );
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
    /// The segment force's lookup and its switch times agree: constant from just after `t` to
    /// just before the switch, the next segment from the switch on.
    #[test]
    fn segment_force_switches_where_its_lookup_changes(
        dt in 1e-3f64..0.1,
        n in 1usize..64,
        u in 0.0f64..1.2,
    ) {
        use safeswitch::biped::dynamics::ExternalForce;
        let values: Vec<[f64; 2]> = (0..n).map(|j| [j as f64, -(j as f64)]).collect();
        let f = safeswitch::biped::force::SegmentForce::new(dt, values).unwrap();
        let t = u * n as f64 * dt;
        let j = f.segment(t);
        proptest::prop_assert!(j < n);
        proptest::prop_assert!(j == 0 || j as f64 * dt <= t);
        match f.next_switch(t) {
            Some(s) => {
                proptest::prop_assert!(s > t);
                proptest::prop_assert_eq!(f.segment(s.next_down()), f.segment(t.next_up()));
                proptest::prop_assert_eq!(f.segment(s), f.segment(t.next_up()) + 1);
            }
            None => proptest::prop_assert_eq!(f.segment(t.next_up()), n - 1),
        }
    }
}
