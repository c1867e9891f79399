//! One test per way a biped step can fail ([`Fell`]), each from a start state, a force or a
//! grossly changed step that produces exactly that fall, asserting the variant (and where it
//! has one, the value it carries).
//!
//! The impact-time falls (`NegativeImpulse`, `NoLiftoff`, `NoProgress`, a stall at the start)
//! are built from the model alone: the impact is linear in the pre-impact velocity, so the
//! test measures the vertical impulse, the old stance foot's vertical velocity and the
//! post-impact phase rate on the nine unit velocities and solves for a velocity with the signs
//! it wants. The swing-phase falls use gross perturbations (4× the walking speed, a 400 N
//! pull, a swing knee straightened by 0.5 rad, a step whose end posture comes 0.2 rad of
//! stance-leg rotation early) so that they do not depend on the details of the gaits.

use nalgebra::{DMatrix, DVector};
use safeswitch::biped::dynamics::{Frame, IMPACT_ARMED, PHASE_MAX};
use safeswitch::biped::stride::{GaitSteps, PreImpact, StepOptions, step};
use safeswitch::biped::{Biped, ConstantForce, Fell, Gait, GaitFile, stride};

fn setup() -> (Biped, Gait) {
    let b = Biped::builtin();
    let (_, g) = GaitFile::builtin().gaits(&b).expect("built-in gaits");
    let gait = g.into_iter().find(|x| x.name == "G1").expect("G1");
    (b, gait)
}

/// G1 of the previous, open-loop gait library (a fixture: `tests/data/open-loop-gaits.toml`).
/// The overshoot construction (end posture reached early) needs a step whose constraints can
/// be extrapolated past s = 1; the event-controlled library's late bumps make the closed loop
/// singular there (the integrator stops with a too-small step before s = 1.3), which is a
/// `Dynamics` failure, not an overshoot.
fn setup_open_loop() -> (Biped, Gait) {
    let b = Biped::builtin();
    let file = GaitFile::parse(include_str!("data/open-loop-gaits.toml")).expect("fixture");
    let (_, g) = file.gaits(&b).expect("fixture gaits");
    let gait = g.into_iter().find(|x| x.name == "G1").expect("G1");
    (b, gait)
}

fn origin() -> Frame {
    Frame {
        mirrored: false,
        foot: nalgebra::Vector3::zeros(),
        t0: 0.0,
    }
}

/// The gait's pre-impact state at its fixed point.
fn nominal(gait: &Gait) -> PreImpact {
    gait.steps.pre_impact(gait.fixed_point, 0.0)
}

/// One step of the gait's first constraints from `pre`, no force.
fn one_step(b: &Biped, steps: &GaitSteps, pre: &PreImpact) -> Result<f64, Fell> {
    step(
        b,
        &steps.steps[0],
        pre,
        &origin(),
        &ConstantForce::default(),
        &StepOptions::default(),
    )
    .map(|s| s.report.duration)
}

/// (vertical impulse, old stance foot's vertical velocity, post-impact θ̇) after the impact
/// of `(q, qd)`.
fn impact_signs(b: &Biped, q: &[f64; 9], qd: &[f64; 9]) -> [f64; 3] {
    let imp = b.impact(q, qd).expect("impact");
    [imp.impulse.z, imp.liftoff.z, imp.qd[1]]
}

/// The smallest pre-impact velocity (posture `q`) whose impact gives the first `want.len()`
/// of (vertical impulse, liftoff velocity, θ̇⁺) exactly `want` — the impact is linear in q̇⁻.
fn velocity_for(b: &Biped, q: &[f64; 9], want: &[f64]) -> [f64; 9] {
    let k = want.len();
    let mut a = DMatrix::<f64>::zeros(k, 9);
    for j in 0..9 {
        let mut e = [0.0; 9];
        e[j] = 1.0;
        let s = impact_signs(b, q, &e);
        for i in 0..k {
            a[(i, j)] = s[i];
        }
    }
    let y = DVector::from_column_slice(want);
    let w = (&a * a.transpose()).lu().solve(&y).expect("independent");
    let qd = a.transpose() * w;
    let qd: [f64; 9] = std::array::from_fn(|j| qd[j]);
    // linearity: the impact of that velocity has exactly the requested values
    let got = impact_signs(b, q, &qd);
    for i in 0..k {
        assert!(
            (got[i] - want[i]).abs() < 1e-9 * (1.0 + want[i].abs()),
            "impact not linear? wanted {want:?}, got {got:?}"
        );
    }
    qd
}

#[test]
fn a_touchdown_at_rest_or_moving_up_is_a_negative_impulse() {
    let (b, gait) = setup();
    let pre = nominal(&gait);
    // at rest: no impulse at all, which is not a proper (positive) impact
    let rest = PreImpact {
        q: pre.q,
        qd: [0.0; 9],
    };
    assert_eq!(
        one_step(&b, &gait.steps, &rest),
        Err(Fell::NegativeImpulse { impulse: 0.0 })
    );
    // the walking motion reversed: the swing foot moves up, the "impulse" pulls it down
    let reversed = PreImpact {
        q: pre.q,
        qd: pre.qd.map(|v| -v),
    };
    let forward = impact_signs(&b, &pre.q, &pre.qd)[0];
    assert!(forward > 0.0);
    match one_step(&b, &gait.steps, &reversed) {
        Err(Fell::NegativeImpulse { impulse }) => {
            assert!(
                (impulse + forward).abs() < 1e-9 * forward,
                "{impulse} vs −{forward}"
            )
        }
        other => panic!("expected NegativeImpulse, got {other:?}"),
    }
}

#[test]
fn an_impact_that_pushes_the_old_stance_foot_down_is_no_liftoff() {
    let (b, gait) = setup();
    let q = nominal(&gait).q;
    let qd = velocity_for(&b, &q, &[1.0, -0.05]);
    match one_step(&b, &gait.steps, &PreImpact { q, qd }) {
        Err(Fell::NoLiftoff { vz }) => assert!((vz + 0.05).abs() < 1e-9, "vz = {vz}"),
        other => panic!("expected NoLiftoff, got {other:?}"),
    }
}

#[test]
fn an_impact_that_reverses_the_phase_is_no_progress() {
    let (b, gait) = setup();
    let q = nominal(&gait).q;
    let qd = velocity_for(&b, &q, &[1.0, 0.05, -0.5]);
    match one_step(&b, &gait.steps, &PreImpact { q, qd }) {
        Err(Fell::NoProgress { theta_dot }) => {
            assert!((theta_dot + 0.5).abs() < 1e-9, "θ̇⁺ = {theta_dot}")
        }
        other => panic!("expected NoProgress, got {other:?}"),
    }
}

#[test]
fn a_phase_rate_below_the_stall_limit_after_impact_stalls_at_once() {
    let (b, gait) = setup();
    let q = nominal(&gait).q;
    // θ̇⁺ = 0.01 rad/s: positive (the phase advances) but below THETA_DOT_MIN
    let qd = velocity_for(&b, &q, &[1.0, 0.05, 0.01]);
    match one_step(&b, &gait.steps, &PreImpact { q, qd }) {
        Err(Fell::PhaseStall { s }) => assert!(s.abs() < 1e-9, "stalled at s = {s}"),
        other => panic!("expected PhaseStall at s = 0, got {other:?}"),
    }
}

#[test]
fn a_strong_backward_pull_stalls_the_phase_mid_step() {
    let (b, gait) = setup();
    let r = stride(
        &b,
        &gait.steps,
        gait.fixed_point,
        &ConstantForce([-400.0, 0.0]),
        &StepOptions::default(),
    );
    match r {
        Err(Fell::PhaseStall { s }) => assert!(s > 0.0 && s < 1.0, "s = {s}"),
        other => panic!("expected PhaseStall, got {other:?}"),
    }
}

#[test]
fn four_times_the_walking_speed_lifts_off_the_stance_foot() {
    let (b, gait) = setup();
    let z = [gait.fixed_point[0], 4.0 * gait.fixed_point[1]];
    let r = stride(
        &b,
        &gait.steps,
        z,
        &ConstantForce::default(),
        &StepOptions::default(),
    );
    match r {
        Err(Fell::NegativeNormalForce { s }) => assert!(s > 0.0 && s < 1.0, "s = {s}"),
        other => panic!("expected NegativeNormalForce, got {other:?}"),
    }
}

#[test]
fn a_swing_knee_straightened_mid_step_scuffs() {
    let (b, gait) = setup();
    let mut steps = gait.steps.clone();
    // the swing knee (q9, the last actuated joint) 0.5 rad straighter over the middle of the
    // step; the end points (the common postures) are unchanged
    for a in &mut steps.steps[0].alpha[6][1..6] {
        *a -= 0.5;
    }
    match one_step(&b, &steps, &nominal(&gait)) {
        Err(Fell::Scuff { s }) => assert!(s > 0.0 && s < IMPACT_ARMED, "s = {s}"),
        other => panic!("expected Scuff, got {other:?}"),
    }
    // the unchanged step from the same state is a proper touchdown
    assert!(one_step(&b, &gait.steps, &nominal(&gait)).is_ok());
}

#[test]
fn a_step_that_ends_its_posture_early_overshoots() {
    let (b, gait) = setup_open_loop();
    let mut steps = gait.steps.clone();
    // the end posture (both feet level) is reached 0.2 rad of stance-leg rotation early, so
    // at the end of the phase the swing foot is still in the air and never comes down
    steps.steps[0].theta_minus -= 0.2;
    match one_step(&b, &steps, &nominal(&gait)) {
        Err(Fell::Overshoot { s }) => assert!((s - PHASE_MAX).abs() < 1e-6, "s = {s}"),
        other => panic!("expected Overshoot, got {other:?}"),
    }
}

#[test]
fn a_knee_at_ground_level_is_knee_below_ground() {
    let (mut b, gait) = setup();
    // declare the stance "knee" at the stance tibia's origin, the ankle on the ground (height
    // 0): the start of the swing already has a knee at (not above) the ground
    b.stance_femur = b.stance_tibia;
    match one_step(&b, &gait.steps, &nominal(&gait)) {
        Err(Fell::KneeBelowGround { s }) => assert!(s.abs() < 1e-9, "s = {s}"),
        other => panic!("expected KneeBelowGround, got {other:?}"),
    }
}

#[test]
fn a_step_longer_than_the_time_limit_times_out() {
    let (b, gait) = setup();
    let opts = StepOptions {
        t_max: 0.05,
        ..StepOptions::default()
    };
    let r = step(
        &b,
        &gait.steps.steps[0],
        &nominal(&gait),
        &origin(),
        &ConstantForce::default(),
        &opts,
    );
    match r {
        Err(Fell::Timeout { t }) => assert_eq!(t, 0.05),
        other => panic!(
            "expected Timeout, got {:?}",
            other.map(|s| s.report.duration)
        ),
    }
}

#[test]
fn a_state_that_is_not_finite_is_refused_as_dynamics() {
    let (b, gait) = setup();
    for z in [[f64::NAN, 1.0], [0.0, f64::INFINITY]] {
        let r = stride(
            &b,
            &gait.steps,
            z,
            &ConstantForce::default(),
            &StepOptions::default(),
        );
        assert!(
            matches!(r, Err(Fell::Dynamics(ref m)) if m.contains("not finite")),
            "{:?}",
            r.map(|s| s.z)
        );
    }
}
