//! The simulator: ADT by the token bucket against its definition, the signal generator, and
//! the certificate's claim on random admissible signals (proptest, with shrinking), plus the
//! negative controls that show the simulator can see failure.

use proptest::prelude::*;
use safeswitch::sim::adt::{TokenBucket, admissible, admissible_by_definition, switches};
use safeswitch::sim::rng::Rng;
use safeswitch::sim::{BatchSettings, Disturbance, Switching, System, batch, generate_signal, run};
use safeswitch_kernel::{Limits, envelope::parse_public_key, verify::verify_envelope};
use std::sync::OnceLock;

fn system(name: &str) -> System {
    let env = std::fs::read(format!("certificates/{name}.json")).unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string(format!("certificates/{name}.pub")).unwrap())
            .unwrap();
    let v =
        verify_envelope(&env, &key, &Limits::default()).expect("reference certificate verifies");
    System::new(&v.certificate, &v.claims)
}

fn demo() -> &'static System {
    static S: OnceLock<System> = OnceLock::new();
    S.get_or_init(|| system("demo-three-gaits"))
}

/// Raw switching intents repaired into an ADT-admissible signal by the token bucket: shrinking
/// the intents shrinks the signal.
fn admissible_signal(np: usize, n0: u32, a: u32, b: u32, intents: &[(bool, usize)]) -> Vec<usize> {
    let mut bucket = TokenBucket::new(n0, a, b);
    let mut sigma = 0usize;
    let mut out = vec![sigma];
    for &(want, target) in intents {
        let q = (sigma + 1 + target % (np - 1)) % np;
        let switch = want && bucket.can_switch();
        assert!(bucket.step(switch));
        if switch {
            sigma = q;
        }
        out.push(sigma);
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn bucket_agrees_with_the_definition(
        s in prop::collection::vec(any::<bool>(), 0..40),
        n0 in 1u32..4, a in 1u32..6, b in 1u32..6,
    ) {
        prop_assert_eq!(admissible(&s, n0, a, b), admissible_by_definition(&s, n0, a, b));
    }

    #[test]
    fn admissibility_is_monotone(
        s in prop::collection::vec(any::<bool>(), 0..40),
        keep in prop::collection::vec(any::<bool>(), 40),
        n0 in 1u32..4, a in 1u32..6, b in 1u32..6,
    ) {
        prop_assume!(admissible(&s, n0, a, b));
        let fewer: Vec<bool> = s.iter().zip(&keep).map(|(x, k)| *x && *k).collect();
        prop_assert!(admissible(&fewer, n0, a, b));
    }

    #[test]
    fn generator_emits_only_admissible_signals(
        seed in any::<u64>(), n0 in 1u32..4, a in 1u32..8, b in 1u32..8,
        rate in 0.0f64..=1.0, greedy in any::<bool>(), len in 1usize..120,
    ) {
        let mut rng = Rng::new(seed);
        let switching = if greedy { Switching::Greedy } else { Switching::Random { rate } };
        let sig = generate_signal(&mut rng, 3, len, TokenBucket::new(n0, a, b), switching);
        prop_assert_eq!(sig.len(), len + 1);
        prop_assert!(admissible_by_definition(&switches(&sig), n0, a, b));
        if greedy {
            // Greedy signals switch whenever the bucket allows: one more switch anywhere breaks ADT
            // (checked at the first non-switching step, if any).
            let s = switches(&sig);
            if let Some(m) = s.iter().position(|x| !x) {
                let mut more = s.clone();
                more[m] = true;
                prop_assert!(!admissible(&more, n0, a, b));
            }
        }
    }

    /// The certificate's claim on the demo library: from ∩_p M_p(ω), along any admissible
    /// signal, under disturbances |d| ≤ δ, the state stays in ∩_p int B_p and V_σ(k)(z_k) below
    /// the certified bound.
    #[test]
    fn demo_trajectories_stay_inside(
        intents in prop::collection::vec((any::<bool>(), 0usize..2), 1..150),
        base in 0usize..3, angle in 0.0f64..std::f64::consts::TAU, frac in prop_oneof![Just(1.0f64), 0.0f64..=1.0],
        kind in 0usize..4, seed in any::<u64>(),
    ) {
        let sys = demo();
        let sig = admissible_signal(3, sys.n0, sys.na_num, sys.na_den, &intents);
        prop_assert!(admissible_by_definition(&switches(&sig), sys.n0, sys.na_num, sys.na_den));
        let z0 = sys.ray_point(base, &[angle.cos(), angle.sin()], frac).unwrap();
        let d = [Disturbance::None, Disturbance::Random, Disturbance::Constant, Disturbance::Adversarial][kind];
        let mut rng = Rng::new(seed);
        let r = run(sys, &z0, &sig, d, sys.delta, &mut rng, None);
        prop_assert!(!r.escaped && r.max_basin_ratio < 1.0, "escaped: {:?}", r);
        prop_assert!(r.max_w <= sys.bound * (1.0 + 1e-12), "V reached {} above the bound {}", r.max_w, sys.bound);
    }
}

#[test]
fn ten_thousand_runs_on_the_demo_have_no_escape() {
    let sys = demo();
    let s = BatchSettings {
        runs: 10_000,
        strides: 200,
        seed: 7,
        disturbance_factor: 1.0,
        ignore_dwell: false,
        disturbance: None,
        force_profiles: false,
    };
    let r = batch(sys, &s, None);
    assert_eq!(r.runs, 10_000);
    assert_eq!(r.escapes, 0, "{r:?}");
    assert_eq!(r.inadmissible_runs, 0);
    assert!(r.max_basin_ratio < 1.0 && r.max_w <= sys.bound);
    // The extreme signals were exercised: greedy runs switch at every stride here (N̄a < 1).
    assert_eq!(r.max_switches_in_a_run, 200);
}

#[test]
fn batches_are_deterministic() {
    let sys = demo();
    let s = BatchSettings {
        runs: 300,
        strides: 50,
        seed: 11,
        disturbance_factor: 1.0,
        ignore_dwell: false,
        disturbance: None,
        force_profiles: false,
    };
    assert_eq!(batch(sys, &s, None), batch(sys, &s, None));
}

#[test]
fn negative_control_fast_switching_escapes() {
    let sys = system("negative-fast-switching");
    assert!(
        sys.na_num > sys.na_den,
        "the control library must need dwell time"
    );
    let fast = BatchSettings {
        runs: 200,
        strides: 200,
        seed: 3,
        disturbance_factor: 0.0,
        ignore_dwell: true,
        disturbance: None,
        force_profiles: false,
    };
    let r = batch(&sys, &fast, None);
    assert!(
        r.escapes > 0,
        "switching every stride on an unstable alternation showed no escape: {r:?}"
    );
    assert_eq!(r.inadmissible_runs, r.runs);
    // The same library with admissible signals: no escape.
    let slow = BatchSettings {
        ignore_dwell: false,
        ..fast
    };
    assert_eq!(batch(&sys, &slow, None).escapes, 0);
}

#[test]
fn negative_control_large_adversarial_disturbance_escapes() {
    let sys = demo();
    let s = BatchSettings {
        runs: 200,
        strides: 100,
        seed: 5,
        disturbance_factor: 5000.0,
        ignore_dwell: false,
        disturbance: Some(Disturbance::Adversarial),
        force_profiles: false,
    };
    let r = batch(sys, &s, None);
    assert!(
        r.escapes > 0,
        "a disturbance 5000·δ pushing adversarially showed no escape: {r:?}"
    );
}

#[test]
fn initial_states_lie_in_the_start_set_and_reach_its_boundary() {
    let sys = demo();
    let mut rng = Rng::new(1);
    let mut on_boundary = 0;
    for _ in 0..2000 {
        let z = sys.initial_state(&mut rng, 0.3);
        let worst = sys.prims.iter().map(|p| p.v(&z)).fold(0.0, f64::max);
        assert!(worst <= sys.omega * (1.0 + 1e-12));
        if worst >= sys.omega * (1.0 - 1e-9) {
            on_boundary += 1;
        }
    }
    assert!(on_boundary > 400, "only {on_boundary} boundary points");
}
