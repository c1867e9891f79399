//! The engineer's checks on the biped (BIPED.md) and the must-show properties of its gaits.

use nalgebra::{DMatrix, DVector, Vector3};
use safeswitch::biped::gait::{GaitFile, eigenvalues, fixed_point, rho, spectral_radius};
use safeswitch::biped::stride::{GaitSteps, Mode, StepOptions};
use safeswitch::biped::{Biped, ConstantForce, Fell, stride};
use safeswitch::ode::{self, System};
use safeswitch::rbd::{self, Workspace};

fn gaits() -> (Biped, Vec<safeswitch::biped::Gait>) {
    let b = Biped::builtin();
    let (_, g) = GaitFile::builtin().gaits(&b).expect("built-in gaits");
    (b, g)
}

fn gait<'a>(g: &'a [safeswitch::biped::Gait], name: &str) -> &'a safeswitch::biped::Gait {
    g.iter().find(|x| x.name == name).expect("gait present")
}

/// The unactuated chain pinned at the stance foot: D q̈ + C q̇ + G = 0.
struct Passive {
    model: rbd::Model,
    ws: Workspace<f64>,
    d: DMatrix<f64>,
    h: DVector<f64>,
}

impl System<18> for Passive {
    type Error = String;
    fn rhs(&mut self, _t: f64, y: &[f64; 18], dy: &mut [f64; 18]) -> Result<(), String> {
        let q = DVector::from_column_slice(&y[..9]);
        let qd = DVector::from_column_slice(&y[9..]);
        rbd::mass_matrix(&self.model, &q, &mut self.ws, &mut self.d);
        rbd::bias(&self.model, &q, &qd, &mut self.ws, &mut self.h);
        let qdd = self
            .d
            .clone()
            .cholesky()
            .ok_or("D not positive definite")?
            .solve(&(-&self.h));
        for i in 0..9 {
            dy[i] = y[9 + i];
            dy[9 + i] = qdd[i];
        }
        Ok(())
    }
}

#[test]
fn energy_is_constant_in_the_unactuated_swing_phase() {
    let model = rbd::biped3d();
    let mut sys = Passive {
        ws: Workspace::new(&model),
        d: DMatrix::zeros(9, 9),
        h: DVector::zeros(9),
        model: model.clone(),
    };
    let q0 = [0.1, 0.05, 0.02, 0.3, -0.2, 0.05, -0.04, 0.25, 0.4];
    let qd0 = [0.3, 0.8, -0.2, 0.5, -0.4, 0.1, 0.2, -0.6, 0.7];
    let energy = |y: &[f64; 18]| {
        let mut ws = Workspace::<f64>::new(&model);
        let q = DVector::from_column_slice(&y[..9]);
        let qd = DVector::from_column_slice(&y[9..]);
        rbd::kinetic_energy(&model, &q, &qd, &mut ws) + rbd::potential_energy(&model, &q, &mut ws)
    };
    let mut y0 = [0.0; 18];
    y0[..9].copy_from_slice(&q0);
    y0[9..].copy_from_slice(&qd0);
    let e0 = energy(&y0);
    let opts = ode::Options {
        rtol: 1e-12,
        atol: 1e-13,
        ..ode::Options::default()
    };
    let mut worst = 0.0f64;
    let mut kinetic_scale = 0.0f64;
    let (out, _) = ode::solve(&mut sys, 0.0, y0, 1.0, &opts, |s| {
        let e = energy(s.y1());
        worst = worst.max((e - e0).abs());
        kinetic_scale = kinetic_scale.max(e.abs());
    })
    .expect("integrates");
    assert!(matches!(out, ode::Outcome::Reached { .. }));
    // relative to the energy scale of the motion (the chain falls ~1 m over one second)
    let rel = worst / kinetic_scale.max(e0.abs());
    assert!(rel < 1e-8, "relative energy drift {rel:.2e}");
}

#[test]
fn impact_conserves_angular_momentum_about_the_new_contact_point() {
    let (b, g) = gaits();
    let g1 = gait(&g, "G1");
    let pre = g1.steps.pre_impact(g1.fixed_point, 0.3);
    let imp = b.impact(&pre.q, &pre.qd).expect("impact");
    let model = &b.model;
    let mut ws = Workspace::<f64>::new(model);
    let q = DVector::from_column_slice(&pre.q);
    let contact = imp.foot;
    let before = rbd::angular_momentum_about(
        model,
        &q,
        &DVector::from_column_slice(&pre.qd),
        &contact,
        &mut ws,
    );
    // after: joint motion plus the translation of the whole tree with the old stance foot
    let rel = rbd::angular_momentum_about(
        model,
        &q,
        &DVector::from_column_slice(&imp.qd_plus),
        &contact,
        &mut ws,
    );
    let com = rbd::com(model, &q, &mut ws);
    let after = rel + b.mass * (com - contact).cross(&imp.liftoff);
    let err = (after - before).norm();
    assert!(
        err < 1e-10 * before.norm().max(1.0),
        "angular momentum changed by {err:.2e} (before {before:?})"
    );
    // and the new stance foot is at rest after the impact
    let mut jf = nalgebra::Matrix3xX::zeros(9);
    rbd::point_jacobian(model, &q, b.swing_tibia, &b.foot, &mut ws, &mut jf);
    let v = imp.liftoff + jf * DVector::from_column_slice(&imp.qd_plus);
    assert!(v.norm() < 1e-11, "new stance foot moves at {v:?}");
    assert!(imp.impulse.z > 0.0 && imp.liftoff.z > 0.0);
    // linear momentum changes by the impulse: m Δv_com = F
    let jc = {
        let mut j = nalgebra::Matrix3xX::zeros(9);
        rbd::com_jacobian(model, &q, &mut ws, &mut j);
        j
    };
    let v_before = &jc * DVector::from_column_slice(&pre.qd);
    let v_after = imp.liftoff + &jc * DVector::from_column_slice(&imp.qd_plus);
    let dp = b.mass * (v_after - v_before) - imp.impulse;
    assert!(dp.norm() < 1e-10, "linear momentum balance off by {dp:?}");
}

#[test]
fn relabel_is_an_involution_and_a_rigid_mirror() {
    let b = Biped::builtin();
    let q = [0.4, 0.12, 0.08, 0.25, -0.3, 0.1, -0.05, 0.2, 0.5];
    let qd = [0.2, 1.1, -0.3, 0.4, 0.2, -0.1, 0.3, -0.5, 0.9];
    let (n, nd) = b.relabel_state(&q, &qd);
    let (back, backd) = b.relabel_state(&n, &nd);
    for i in 0..9 {
        assert!((back[i] - q[i]).abs() < 1e-12, "q{}", i + 1);
        assert!((backd[i] - qd[i]).abs() < 1e-10, "qd{}", i + 1);
    }
    // the relabelled velocity is the velocity of the same physical motion: the old swing
    // tibia's angular velocity equals (mirrored) the new stance tibia's
    let model = &b.model;
    let mut ws = Workspace::<f64>::new(model);
    let omega = |q: &[f64; 9], qd: &[f64; 9], body: usize, ws: &mut Workspace<f64>| {
        // finite difference of the rotation along the motion
        let h = 1e-6;
        let qp: [f64; 9] = std::array::from_fn(|i| q[i] + h * qd[i]);
        let qm: [f64; 9] = std::array::from_fn(|i| q[i] - h * qd[i]);
        rbd::forward_kinematics(model, &DVector::from_column_slice(&qp), ws);
        let rp = rbd::body_rotation(ws, body);
        rbd::forward_kinematics(model, &DVector::from_column_slice(&qm), ws);
        let rm = rbd::body_rotation(ws, body);
        rbd::forward_kinematics(model, &DVector::from_column_slice(q), ws);
        let r = rbd::body_rotation(ws, body);
        let w = (rp - rm) / (2.0 * h) * r.transpose();
        Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)])
    };
    let w_old = omega(&q, &qd, b.swing_tibia, &mut ws);
    let w_new = omega(&n, &nd, b.stance_tibia, &mut ws);
    // angular velocity is an axial vector: under the mirror S it maps to −S ω
    let mirrored = Vector3::new(-w_old.x, w_old.y, -w_old.z);
    assert!(
        (mirrored - w_new).norm() < 1e-7,
        "{mirrored:?} vs {w_new:?}"
    );
}

#[test]
fn every_gait_has_an_exponentially_stable_fixed_point() {
    let (b, g) = gaits();
    assert_eq!(g.len(), 3);
    let opts = StepOptions::default();
    for gait in &g {
        let z = rho(&b, &gait.steps, gait.fixed_point, &opts).expect("stride");
        let res = (z[0] - gait.fixed_point[0]).hypot(z[1] - gait.fixed_point[1]);
        // z* was found by the design at rtol 1e-11; the default integration (rtol 1e-10) moves
        // the stride's end by ~1e-10
        assert!(res < 5e-10, "{}: ‖ρ(z*) − z*‖ = {res:.2e}", gait.name);
        let j = safeswitch::biped::gait::jacobian(&b, &gait.steps, gait.fixed_point, 1e-6, &opts)
            .expect("jacobian");
        let r = spectral_radius(&j);
        for (re, im) in eigenvalues(&j) {
            assert!(re.hypot(im) < 1.0, "{}: eigenvalue {re}+{im}i", gait.name);
        }
        let limit = GaitFile::builtin().limits.max_spectral_radius;
        assert!(
            r <= limit,
            "{}: closed-loop spectral radius {r} above {limit}",
            gait.name
        );
        // Newton from a perturbed point lands on the same fixed point
        let fp = fixed_point(
            &b,
            &gait.steps,
            [gait.fixed_point[0] + 0.01, gait.fixed_point[1] - 0.02],
            1e-10,
            &opts,
        )
        .expect("newton");
        assert!((fp.z[0] - gait.fixed_point[0]).abs() < 1e-8);
        assert!((fp.z[1] - gait.fixed_point[1]).abs() < 1e-8);
    }
}

#[test]
fn a_hundred_strides_from_a_perturbed_start_converge_back() {
    let (b, g) = gaits();
    let opts = StepOptions::default();
    for gait in &g {
        let zs = gait.fixed_point;
        let mut z = [zs[0] + 0.08, zs[1] - 0.06];
        let d0 = (z[0] - zs[0]).hypot(z[1] - zs[1]);
        for k in 0..100 {
            z = rho(&b, &gait.steps, z, &opts)
                .unwrap_or_else(|e| panic!("{} fell at stride {k}: {e}", gait.name));
        }
        let d = (z[0] - zs[0]).hypot(z[1] - zs[1]);
        assert!(
            d < 1e-8 * d0.max(1.0),
            "{}: distance {d:.2e} after 100 strides",
            gait.name
        );
    }
}

#[test]
fn turning_gaits_turn_the_stated_way_and_respect_the_ground() {
    let (b, g) = gaits();
    let opts = StepOptions {
        detail: true,
        ..StepOptions::default()
    };
    let mut headings = vec![];
    for gait in &g {
        let s = stride(
            &b,
            &gait.steps,
            gait.fixed_point,
            &ConstantForce::default(),
            &opts,
        )
        .expect("stride");
        for (i, st) in s.steps.iter().enumerate() {
            assert!(
                st.min_normal_force > 0.0,
                "{} step {i}: normal force {}",
                gait.name,
                st.min_normal_force
            );
            assert!(
                st.max_friction_ratio < 0.6,
                "{} step {i}: friction ratio {}",
                gait.name,
                st.max_friction_ratio
            );
            assert!(
                st.min_mid_clearance > 0.0,
                "{} step {i}: swing foot at {} m mid-step",
                gait.name,
                st.min_mid_clearance
            );
            assert!(st.impulse.z > 0.0 && st.liftoff.z > 0.0);
        }
        headings.push((gait.name.clone(), s.heading_change));
    }
    let h = |n: &str| headings.iter().find(|x| x.0 == n).expect("gait").1;
    // the library's turning gaits: the largest turn of the design's table that keeps every
    // limit, ±2°, clockwise and counter-clockwise; G0 is G2's mirror image (same |heading|)
    let table = &GaitFile::builtin().turn_table;
    let turn = table
        .iter()
        .filter(|r| r.feasible)
        .map(|r| r.target_deg)
        .fold(0.0f64, f64::max);
    assert!(
        turn >= 10.0,
        "the largest feasible turn in the table is {turn}°"
    );
    assert!(
        (h("G0").to_degrees() + h("G2").to_degrees()).abs() < 1e-6,
        "G0 {:.6}° is not the mirror of G2 {:.6}°",
        h("G0").to_degrees(),
        h("G2").to_degrees()
    );
    assert!(
        (h("G0").to_degrees() + turn).abs() <= 2.0,
        "G0 (clockwise) turns {:.2}°",
        h("G0").to_degrees()
    );
    assert!(
        (h("G2").to_degrees() - turn).abs() <= 2.0,
        "G2 (counter-clockwise) turns {:.2}°",
        h("G2").to_degrees()
    );
    assert!(
        h("G1").abs() < 1e-6,
        "G1 (straight) turns {:.2e} rad",
        h("G1")
    );
}

#[test]
fn zero_dynamics_and_full_order_strides_agree_and_the_outputs_stay_zero() {
    let (b, g) = gaits();
    let gait = gait(&g, "G2");
    let z0 = [gait.fixed_point[0] + 0.03, gait.fixed_point[1] + 0.05];
    let zd = stride(
        &b,
        &gait.steps,
        z0,
        &ConstantForce([8.0, -5.0]),
        &StepOptions::default(),
    )
    .expect("zd stride");
    let full_opts = StepOptions {
        mode: Mode::FullOrder,
        detail: true,
        ..StepOptions::default()
    };
    let full = stride(&b, &gait.steps, z0, &ConstantForce([8.0, -5.0]), &full_opts)
        .expect("full-order stride");
    let dz = (zd.z[0] - full.z[0]).hypot(zd.z[1] - full.z[1]);
    assert!(
        dz < 1e-6,
        "zero dynamics {:?} vs full order {:?}",
        zd.z,
        full.z
    );
    assert!((zd.duration - full.duration).abs() < 1e-6);
    for st in &full.steps {
        assert!(st.max_y_error < 1e-8, "|y| reached {:.2e}", st.max_y_error);
    }
}

#[test]
fn the_force_moves_the_map() {
    let (b, g) = gaits();
    let gait = gait(&g, "G1");
    let opts = StepOptions::default();
    let free = stride(
        &b,
        &gait.steps,
        gait.fixed_point,
        &ConstantForce::default(),
        &opts,
    )
    .unwrap();
    let push = stride(
        &b,
        &gait.steps,
        gait.fixed_point,
        &ConstantForce([15.0, 0.0]),
        &opts,
    )
    .unwrap();
    let side = stride(
        &b,
        &gait.steps,
        gait.fixed_point,
        &ConstantForce([0.0, 15.0]),
        &opts,
    )
    .unwrap();
    // pushing forward speeds the stance leg's rotation up; a lateral push changes the yaw rate
    assert!(push.z[1] > free.z[1] + 1e-3, "{:?} vs {:?}", push.z, free.z);
    assert!((side.z[0] - free.z[0]).abs() > 1e-4);
    assert!(push.duration < free.duration);
}

#[test]
fn falls_are_typed_outcomes() {
    let (b, g) = gaits();
    let gait = gait(&g, "G1");
    let opts = StepOptions::default();
    // too slow: the stance leg does not vault over
    let r = stride(
        &b,
        &gait.steps,
        [gait.fixed_point[0], 0.3],
        &ConstantForce::default(),
        &opts,
    );
    assert!(
        matches!(
            r,
            Err(Fell::PhaseStall { .. }) | Err(Fell::NoProgress { .. })
        ),
        "{r:?}"
    );
    // a strong backward pull stalls it too
    let r = stride(
        &b,
        &gait.steps,
        gait.fixed_point,
        &ConstantForce([-400.0, 0.0]),
        &opts,
    );
    assert!(r.is_err(), "{r:?}");
    // NaN is refused, not integrated
    let r = stride(
        &b,
        &gait.steps,
        [f64::NAN, 1.0],
        &ConstantForce::default(),
        &opts,
    );
    assert!(matches!(r, Err(Fell::Dynamics(_))), "{r:?}");
}

#[test]
fn the_map_is_yaw_equivariant_and_deterministic() {
    let (b, g) = gaits();
    let gait = gait(&g, "G0");
    let opts = StepOptions::default();
    let z = [gait.fixed_point[0] - 0.02, gait.fixed_point[1] + 0.04];
    let a = stride(&b, &gait.steps, z, &ConstantForce::default(), &opts).unwrap();
    let again = stride(&b, &gait.steps, z, &ConstantForce::default(), &opts).unwrap();
    assert_eq!(a.z, again.z, "same input, same bits");
    let pre = gait.steps.pre_impact(z, 1.1);
    let frame = safeswitch::biped::dynamics::Frame {
        mirrored: false,
        foot: Vector3::new(0.3, -2.0, 0.0),
        t0: 5.0,
    };
    let rotated = safeswitch::biped::stride::stride_from(
        &b,
        &gait.steps,
        &pre,
        &frame,
        &ConstantForce::default(),
        &opts,
    )
    .unwrap();
    let dz = (rotated.z[0] - a.z[0]).hypot(rotated.z[1] - a.z[1]);
    // q1 enters only the integrator's error norm (step-size control): agreement at the
    // integrator's global accuracy
    assert!(
        dz < 1e-8,
        "yaw and position changed ρ by {dz:.2e}: {:?} vs {:?}",
        rotated.z,
        a.z
    );
    assert!((rotated.heading_change - a.heading_change).abs() < 1e-8);
    let _: &GaitSteps = &gait.steps;
}

/// The design's turn table says what binds beyond the largest feasible turn: every larger
/// target breaks a limit (or its heading misses the target), and the reason is recorded.
#[test]
fn the_turn_table_names_what_binds() {
    let table = &GaitFile::builtin().turn_table;
    assert!(table.len() >= 3, "{} rows", table.len());
    let best = table
        .iter()
        .filter(|r| r.feasible)
        .map(|r| r.target_deg)
        .fold(0.0f64, f64::max);
    for r in table {
        assert_eq!(r.feasible, r.binding.is_empty(), "{r:?}");
        if r.target_deg > best {
            assert!(!r.feasible && !r.binding.is_empty(), "{r:?}");
        }
    }
}

/// Every physical limit (BIPED.md, "Physical limits"), recomputed here from the recorded
/// points of the stride (every accepted integration step and the midpoints between them), not
/// from the report's aggregates, which are checked against the same points.
#[test]
fn every_gait_keeps_every_physical_limit_on_the_whole_stride() {
    let (b, g) = gaits();
    let file = GaitFile::builtin();
    let limits = file.limits;
    assert_eq!(
        limits.foot_half_width, 0.05,
        "the foot half-width b of BIPED.md"
    );
    // the URDF's effort limits, read from the URDF text itself
    let urdf = safeswitch::biped::model::BUILTIN_URDF;
    let mut efforts = vec![];
    for name in &safeswitch::biped::model::JOINTS[2..] {
        let at = urdf
            .find(&format!("<joint name=\"{name}\""))
            .expect("joint in URDF");
        let rest = &urdf[at..];
        let lim = rest.find("effort=\"").expect("effort") + 8;
        let end = rest[lim..].find('"').expect("quote");
        efforts.push(rest[lim..lim + end].parse::<f64>().expect("number"));
    }
    assert_eq!(efforts.len(), 7);
    let weight = b.mass * safeswitch::biped::dynamics::GRAVITY;
    let opts = StepOptions {
        detail: true,
        record: true,
        ..StepOptions::default()
    };
    for gait in &g {
        let s = stride(
            &b,
            &gait.steps,
            gait.fixed_point,
            &ConstantForce::default(),
            &opts,
        )
        .expect("stride");
        for (i, st) in s.steps.iter().enumerate() {
            let who = format!("{} step {i}", gait.name);
            assert!(st.samples.len() > 100, "{who}: {} points", st.samples.len());
            let mut peak = [0.0f64; 7];
            let (mut roll, mut fric, mut fmin, mut clear) =
                (0.0f64, 0.0f64, f64::INFINITY, f64::INFINITY);
            for p in &st.samples {
                for (pk, u) in peak.iter_mut().zip(&p.u) {
                    *pk = pk.max(u.abs());
                }
                assert!(
                    p.grf.z > 0.0,
                    "{who}: normal force {} at s = {}",
                    p.grf.z,
                    p.s
                );
                roll = roll.max(p.u[0].abs() / (limits.foot_half_width * p.grf.z));
                fric = fric.max(p.grf.x.hypot(p.grf.y) / p.grf.z);
                fmin = fmin.min(p.grf.z);
                if (0.2..=0.8).contains(&p.s) {
                    clear = clear.min(p.foot_height);
                }
            }
            for j in 0..7 {
                assert!(
                    peak[j] <= efforts[j],
                    "{who}: |τ| of q{} reaches {:.1} N·m, above the URDF's {}",
                    j + 3,
                    peak[j],
                    efforts[j]
                );
                assert!((peak[j] - st.peak_torque[j]).abs() <= 1e-9 * (1.0 + peak[j]));
            }
            assert!(
                roll <= 1.0,
                "{who}: |τ_q3| = {roll:.3} · b·F_N: the centre of pressure leaves the foot"
            );
            assert!((roll * limits.foot_half_width - st.max_roll_cop).abs() < 1e-9);
            assert!(
                fmin >= limits.min_normal_force_share * weight,
                "{who}: normal force {fmin:.1} N below 20 % of the weight {weight:.1} N"
            );
            assert!(
                fric <= limits.max_friction_ratio,
                "{who}: friction ratio {fric:.3}"
            );
            assert!(
                clear >= limits.min_mid_clearance,
                "{who}: swing foot {clear:.4} m above the ground in the middle 60 % of the step"
            );
            assert!((clear - st.min_mid_clearance).abs() < 1e-12);
        }
    }
}

/// The event controller's benefit, measured on the true closed-loop map: its spectral radius
/// is within the limit and below the open loop's, and a start 0.05 rad/s off z* converges to
/// 1e-6 within the strides that radius predicts (plus a slack of 3 strides for the transient
/// and the nonlinear terms).
#[test]
fn the_event_controller_contracts_as_placed() {
    let (b, g) = gaits();
    let limits = GaitFile::builtin().limits;
    let opts = StepOptions::default();
    for gait in &g {
        assert!(
            gait.steps.control.is_some(),
            "{} has no event controller",
            gait.name
        );
        let zs = gait.fixed_point;
        let closed = safeswitch::biped::gait::jacobian(&b, &gait.steps, zs, 1e-6, &opts)
            .expect("closed-loop jacobian");
        let open = safeswitch::biped::gait::jacobian(&b, &gait.open_loop(), zs, 1e-6, &opts)
            .expect("open-loop jacobian");
        let (rc, ro) = (spectral_radius(&closed), spectral_radius(&open));
        assert!(
            rc <= limits.max_spectral_radius && rc < ro,
            "{}: closed loop {rc:.4}, open loop {ro:.4}",
            gait.name
        );
        let predicted = ((1e-6f64 / 0.05).ln() / rc.ln()).ceil() as usize;
        let mut z = [zs[0] + 0.05 * 0.6, zs[1] - 0.05 * 0.8];
        let mut reached = None;
        for k in 1..=20 {
            z = rho(&b, &gait.steps, z, &opts)
                .unwrap_or_else(|e| panic!("{} fell at stride {k}: {e}", gait.name));
            if reached.is_none() && (z[0] - zs[0]).hypot(z[1] - zs[1]) <= 1e-6 {
                reached = Some(k);
            }
        }
        let k = reached.unwrap_or_else(|| panic!("{}: not within 1e-6 in 20 strides", gait.name));
        assert!(
            k <= predicted + 3,
            "{}: 1e-6 reached after {k} strides, the radius {rc:.3} predicts {predicted}",
            gait.name
        );
        // the open loop, from the same start, is still far away after the same strides
        let mut zo = [zs[0] + 0.05 * 0.6, zs[1] - 0.05 * 0.8];
        for _ in 0..k {
            zo = rho(&b, &gait.open_loop(), zo, &opts).expect("open-loop stride");
        }
        assert!((zo[0] - zs[0]).hypot(zo[1] - zs[1]) > 1e-5, "{}", gait.name);
    }
}

/// The straight gait walks at the leader's speed, the turns at a similar one.
#[test]
fn the_gaits_walk_at_the_leaders_speed() {
    let (b, g) = gaits();
    let limits = GaitFile::builtin().limits;
    let opts = StepOptions {
        detail: true,
        ..StepOptions::default()
    };
    for gait in &g {
        let s = safeswitch::biped::report::summarise(&b, gait, &limits, &opts).expect("summary");
        let tol = if gait.name == "G1" { 0.03 } else { 0.1 };
        assert!(
            (s.speed - 0.65).abs() <= tol,
            "{}: {:.3} m/s",
            gait.name,
            s.speed
        );
        assert!(
            s.violations(&limits).is_empty(),
            "{}: {:?}",
            gait.name,
            s.violations(&limits)
        );
    }
}
