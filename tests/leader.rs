//! The leader experiment (paper Section IV-D): a leader pulls the pelvis through an impedance,
//! the supervisor switches among G0/G1/G2 by the sign of the stride's force direction Φ_k.

use safeswitch::biped::dynamics::GRAVITY;
use safeswitch::biped::gait::Gait;
use safeswitch::biped::leader::*;
use safeswitch::biped::stride::stride;
use safeswitch::biped::{Biped, ConstantForce, Fell, GaitFile, StepOptions};
use safeswitch::sim::adt::admissible_by_definition;
use std::sync::OnceLock;

struct Setup {
    biped: Biped,
    gaits: Vec<Gait>,
    /// G1's speed at its fixed point: displacement / duration of one stride.
    speed: f64,
}

fn setup() -> &'static Setup {
    static S: OnceLock<Setup> = OnceLock::new();
    S.get_or_init(|| {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).expect("built-in gaits");
        let g1 = &gaits[1];
        let o = stride(
            &biped,
            &g1.steps,
            g1.fixed_point,
            &ConstantForce::default(),
            &StepOptions::default(),
        )
        .expect("G1 walks at its fixed point");
        let speed = o.displacement.norm() / o.duration;
        Setup {
            biped,
            gaits,
            speed,
        }
    })
}

const STRIDES: usize = 24;

fn straight(policy: Policy) -> Scenario {
    let s = setup();
    let mut sc = Scenario::new(
        LeaderPath::Straight {
            speed: s.speed,
            heading: 0.0,
        },
        &s.gaits,
        STRIDES,
    );
    sc.policy = policy;
    // the gains `simulate --leader` uses: the gaits' basins are small, a gentle pull keeps z
    // inside them
    sc.gains = Gains { k: 0.3, n: 0.3 };
    sc
}

/// G1 alone (may fall once it has drifted far enough) and the paper's switching policy.
type Partial = (LeaderRun, Option<(usize, Fell)>);

fn straight_runs() -> &'static (Partial, LeaderRun) {
    static R: OnceLock<(Partial, LeaderRun)> = OnceLock::new();
    R.get_or_init(|| {
        let s = setup();
        let single = run_partial(&s.biped, &s.gaits, &straight(Policy::Single(1)));
        let switching = run(&s.biped, &s.gaits, &straight(Policy::PAPER))
            .expect("the switching biped completes the straight walk");
        (single, switching)
    })
}

fn rounded(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| (x * 100.0).round() / 100.0).collect()
}

#[test]
fn straight_leader_single_primitive_drifts_switching_follows() {
    let s = setup();
    let ((single, fell), switching) = straight_runs();
    eprintln!(
        "leader speed {:.4} m/s; G1 alone: {} strides (fell: {:?}), lateral errors {:?}, final {:+.3} m",
        s.speed,
        single.strides.len(),
        fell,
        rounded(&single.lateral_errors),
        single.final_lateral_error
    );
    eprintln!(
        "switching: signal {:?}, {} switches, lateral errors {:?}, final {:+.3} m, max |e| {:.3} m, \
         max distance {:.3} m",
        switching.signal(),
        switching.switch_count(),
        rounded(&switching.lateral_errors),
        switching.final_lateral_error,
        switching.max_lateral_error,
        switching.max_distance
    );
    // G1 alone: the lateral error grows stride after stride and ends far from the line.
    let e = &single.lateral_errors;
    assert!(e.len() >= 8, "G1 alone fell after {} strides", e.len());
    let sign = e.last().unwrap().signum();
    assert!(
        e.windows(2).all(|w| sign * w[1] > sign * w[0]),
        "G1's drift is not monotone: {e:?}"
    );
    // The event-controlled G1 walks along the leader's line (the leader starts along G1's
    // direction of travel): it drifts, monotonically, but slowly — 0.11 m in 24 strides.
    assert!(
        single.final_lateral_error.abs() > 0.05,
        "G1 alone does not drift ({:+.3} m)",
        single.final_lateral_error
    );
    // Switching: every stride completed, and the biped stays within 0.4 m of the line. The
    // bang-bang rule turns ±8.9° per stride and reacts one stride late, so it weaves about the
    // line (measured: ±0.24 m).
    assert_eq!(switching.strides.len(), STRIDES);
    assert!(switching.switch_count() >= 2);
    assert!(
        switching.max_lateral_error < 0.4,
        "switching strays {:.3} m from the line",
        switching.max_lateral_error
    );
    assert!(switching.max_distance < 0.5);
    // (on the straight path the event-controlled G1 barely drifts, so switching does not
    // beat it there: the curve is where the turning gaits are needed, see below)
}

#[test]
fn the_force_stays_small_compared_with_body_weight() {
    let s = setup();
    let ((single, _), switching) = straight_runs();
    let weight = s.biped.mass * GRAVITY;
    eprintln!(
        "body weight {weight:.1} N; peak |F|: G1 alone {:.2} N, switching {:.2} N",
        single.peak_force, switching.peak_force
    );
    for r in [single, switching] {
        assert!(r.peak_force > 0.0);
        assert!(
            r.peak_force < 0.25 * weight,
            "peak force {:.1} N ≥ a quarter of the body weight",
            r.peak_force
        );
        // the recorded force is the impedance law at the recorded pelvis
        let p = r.path.iter().map(|p| p.force[0].hypot(p.force[1]));
        assert!((p.fold(0.0, f64::max) - r.peak_force).abs() < 1e-9);
    }
}

#[test]
fn curved_leader_is_followed_with_the_right_turn() {
    let s = setup();
    // R = 8 m: about three times the turning radius of G0/G2 alone (stride length / turn per
    // stride ≈ 0.7 m / 0.34 rad ≈ 2 m), so the leader's curvature is within reach with slack.
    for turn_left in [true, false] {
        let mut sc = Scenario::new(
            LeaderPath::Curve {
                speed: s.speed,
                radius: 8.0,
                turn_left,
            },
            &s.gaits,
            20,
        );
        sc.policy = Policy::PAPER;
        let r = run(&s.biped, &s.gaits, &sc).expect("the switching biped follows the curve");
        let leader_turn = s.speed * r.path.last().unwrap().t / 8.0;
        eprintln!(
            "curve R = 8 m, left = {turn_left}: signal {:?}, heading change {:+.2} rad (leader \
             {:.2} rad), max distance {:.3} m, final lateral error {:+.3} m, peak {:.2} N",
            r.signal(),
            r.heading_change(),
            leader_turn,
            r.max_distance,
            r.final_lateral_error,
            r.peak_force
        );
        let sign = if turn_left { 1.0 } else { -1.0 };
        assert!(
            sign * r.heading_change() > 0.5 * leader_turn,
            "heading change {:+.2} rad for a leader turning {} by {leader_turn:.2} rad",
            r.heading_change(),
            if turn_left { "left" } else { "right" }
        );
        // mostly the turning primitive of the right side
        let (toward, away) = if turn_left { (2, 0) } else { (0, 2) };
        let count = |g| r.signal().iter().filter(|&&x| x == g).count();
        assert!(count(toward) > count(away), "{:?}", r.signal());
        assert!(r.max_distance < 2.0, "max distance {:.3} m", r.max_distance);
        assert!(r.max_lateral_error < 2.0);
    }
}

#[test]
fn phi_sign_convention_left_pull_picks_g2() {
    // pure frame arithmetic: facing +Y, a pull towards −X is to the robot's left
    assert!(phi([-1.0, 0.0], std::f64::consts::FRAC_PI_2) > 0.0);
    assert!(phi([0.0, 1.0], std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!(phi([0.0, -1.0], 0.0) < 0.0);
    assert_eq!(Policy::PAPER.next(0.3), 2);
    assert_eq!(Policy::PAPER.next(-0.3), 0);
    assert_eq!(Policy::PAPER.next(0.0), 1);
    assert_eq!(Policy::Paper { dead_band: 0.5 }.next(0.3), 1);
    assert_eq!(Policy::Single(1).next(2.0), 1);
    // in the simulation: a leader 0.3 m to the robot's left (resp. right)
    let s = setup();
    for (side, expect) in [(0.3, 2), (-0.3, 0)] {
        let mut sc = straight(Policy::PAPER);
        sc.strides = 2;
        sc.leader_offset = [0.0, side];
        let r = run(&s.biped, &s.gaits, &sc).expect("two strides");
        let st = &r.strides[0];
        eprintln!(
            "leader {side:+} m left: impulse (robot frame) {:?} N·s, Φ0 = {:+.3} rad, σ = {:?}",
            st.impulse_robot,
            st.phi,
            r.signal()
        );
        assert_eq!(st.phi > 0.0, side > 0.0, "Φ0 = {}", st.phi);
        assert_eq!(r.signal(), vec![1, expect]);
    }
}

fn synthetic(signal: &[usize], z: [f64; 2]) -> LeaderRun {
    let s = setup();
    let mut r = run(
        &s.biped,
        &s.gaits,
        &Scenario {
            strides: 0,
            ..straight(Policy::PAPER)
        },
    )
    .unwrap();
    r.strides = signal
        .iter()
        .enumerate()
        .map(|(k, &g)| StrideRecord {
            gait: g,
            z,
            t: k as f64,
            heading: 0.0,
            heading_end: 0.0,
            impulse_world: [0.0; 2],
            impulse_robot: [0.0; 2],
            phi: 0.0,
            duration: 1.0,
            peak_force: 0.0,
        })
        .collect();
    r.z_final = z;
    r
}

#[test]
fn check_run_admissibility_and_basin_ratio() {
    let s = setup();
    let fp1 = s.gaits[1].fixed_point;
    let round = Ellipse {
        center: fp1,
        p: [[1.0, 0.0], [0.0, 1.0]],
        level: 1.0,
    };
    // hand-made signals, against ADT's definition
    let cases: [(&[usize], u32, u32, u32, bool); 4] = [
        (&[1, 1, 2, 2, 0, 0], 1, 2, 1, true),
        (&[1, 2, 0, 1, 2, 0], 1, 2, 1, false),
        (&[1, 2, 0, 1, 2, 0], 1, 1, 1, true),
        (&[1, 1, 1, 2, 1, 1, 1, 1], 0, 3, 1, false),
    ];
    for (sig, n0, a, b, expect) in cases {
        let c = check_run(&synthetic(sig, fp1), &[round], n0, a, b);
        let sw: Vec<bool> = sig.windows(2).map(|w| w[0] != w[1]).collect();
        assert_eq!(c.admissible, expect, "{sig:?} ADT({n0}, {a}/{b})");
        assert_eq!(c.admissible, admissible_by_definition(&sw, n0, a, b));
        assert_eq!(c.switches, sw.iter().filter(|&&x| x).count());
        assert_eq!(c.worst_ratio, 0.0);
    }
    // a real run from G1's fixed point with tiny forces: inside generous basins about every
    // fixed point, outside a tiny one
    let mut sc = straight(Policy::Single(1));
    sc.strides = 4;
    sc.gains = Gains { k: 0.05, n: 0.05 };
    let r = run(&s.biped, &s.gaits, &sc).unwrap();
    assert_eq!(r, run(&s.biped, &s.gaits, &sc).unwrap(), "deterministic");
    let spread = s
        .gaits
        .iter()
        .flat_map(|a| s.gaits.iter().map(move |b| (a, b)))
        .map(|(a, b)| {
            (a.fixed_point[0] - b.fixed_point[0]).hypot(a.fixed_point[1] - b.fixed_point[1])
        })
        .fold(0.0, f64::max);
    let radius = 1.5 * spread + 0.05;
    let basins: Vec<Ellipse> = s
        .gaits
        .iter()
        .map(|g| Ellipse {
            center: g.fixed_point,
            p: [[1.0, 0.0], [0.0, 1.0]],
            level: radius * radius,
        })
        .collect();
    let c = check_run(&r, &basins, 2, 99, 100);
    let drift = r
        .states()
        .iter()
        .map(|z| (z[0] - fp1[0]).hypot(z[1] - fp1[1]))
        .fold(0.0, f64::max);
    eprintln!(
        "tiny forces: peak {:.3} N, max |z − z1*| {drift:.2e}, check {c:?}",
        r.peak_force
    );
    assert!(c.admissible && c.switches == 0);
    assert!(c.worst_ratio <= 1.0 && c.inside(), "{c:?}");
    let tiny = Ellipse {
        center: fp1,
        p: [[1.0, 0.0], [0.0, 1.0]],
        level: (0.1 * drift).powi(2),
    };
    let c = check_run(&r, &[basins[1], tiny], 2, 99, 100);
    assert!(c.worst_ratio > 1.0 && !c.inside(), "{c:?}");
    assert_eq!(c.worst_basin, 1);
}

#[test]
fn svg_figures_are_well_formed() {
    let ((single, _), switching) = straight_runs();
    let svg = path_svg(
        &[("G1 only", single), ("switching <paper>", switching)],
        "Leader walking straight",
    );
    assert!(svg.starts_with("<svg"));
    assert!(svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("<polyline").count(), 2);
    assert!(svg.contains("G1 only"));
    assert!(svg.contains("switching &lt;paper&gt;"));
    assert!(
        svg.contains("stroke-dasharray"),
        "the leader's path is dashed"
    );
    assert!(svg.matches("<rect").count() > switching.feet.len());
    let sig = signal_svg(switching, "σ_k");
    assert!(sig.starts_with("<svg") && sig.trim_end().ends_with("</svg>"));
    assert_eq!(sig.matches("<polyline").count(), 1);
    let dir = std::env::temp_dir().join("safeswitch-leader");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(dir.join("straight.svg"), &svg);
        let _ = std::fs::write(dir.join("signal.svg"), &sig);
    }
}

/// With the certificate's dwell time as a gate, the supervisor's signal is admissible by
/// construction; the paper's rule without the gate switches more often than ADT(1, 8) allows.
#[test]
fn the_dwell_gate_keeps_the_signal_admissible() {
    let s = setup();
    let free = run_partial(&s.biped, &s.gaits, &straight(Policy::PAPER)).0;
    let mut gated = straight(Policy::PAPER);
    gated.dwell = Some((1, 8, 1));
    let (g, fell) = run_partial(&s.biped, &s.gaits, &gated);
    assert!(fell.is_none(), "the gated run fell: {fell:?}");
    assert_eq!(g.strides.len(), STRIDES);
    assert!(signal_admissible(&g.signal(), 1, 8, 1), "{:?}", g.signal());
    assert!(g.switch_count() >= 1, "the gate never let a switch through");
    let f = free.signal();
    assert!(
        !signal_admissible(&f, 1, 8, 1),
        "the ungated paper rule ({} switches in {} strides) happens to satisfy ADT(1, 8)",
        free.switch_count(),
        f.len()
    );
}

/// The reference certificate's force bound F̄ (N), read through the kernel.
fn certified_force_bound() -> f64 {
    use safeswitch_kernel::envelope::parse_public_key;
    let env = std::fs::read("certificates/biped3d.json").unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string("certificates/biped3d.pub").unwrap()).unwrap();
    let v = safeswitch_kernel::verify::verify_envelope(
        &env,
        &key,
        &safeswitch_kernel::Limits::default(),
    )
    .unwrap();
    safeswitch::rational::to_f64(&v.claims.force.expect("a force class").bound)
}

#[test]
fn the_supervisor_runs_at_the_default_gains_are_certified_by_the_force_class() {
    let fbar = certified_force_bound();
    let (_, switching) = straight_runs();
    let verdict = force_verdict(switching, Some(fbar));
    assert!(verdict.certified(), "straight: {verdict:?} (F̄ = {fbar} N)");
    let s = setup();
    let mut sc = Scenario::new(
        LeaderPath::Curve {
            speed: s.speed,
            radius: 8.0,
            turn_left: true,
        },
        &s.gaits,
        20,
    );
    sc.policy = Policy::PAPER;
    sc.gains = Gains { k: 0.3, n: 0.3 };
    let curve = run(&s.biped, &s.gaits, &sc).expect("the curve is followed");
    let verdict = force_verdict(&curve, Some(fbar));
    assert!(verdict.certified(), "curve: {verdict:?} (F̄ = {fbar} N)");
    // the verdict can fail: a bound below the run's peak is "observed", naming the stride
    let low = 0.5 * curve.peak_force;
    match force_verdict(&curve, Some(low)) {
        ForceVerdict::Observed {
            first_stride: Some(k),
            ..
        } => assert!(curve.strides[k].peak_force > low),
        other => panic!("expected observed, got {other:?}"),
    }
    assert!(!force_verdict(&curve, None).certified());
}
