//! Rigid-body dynamics (`safeswitch::rbd`): URDF loading and refusals, and the dynamics
//! checked against independent oracles (Lagrangian by automatic differentiation, dual-number
//! derivatives of kinematics, hand-computed configurations).

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, RealField, Vector3};
use num_dual::{Dual64, HyperDual64};
use proptest::prelude::*;
use safeswitch::rbd::{self, Model, ModelError, Workspace};

const BIPED_JOINTS: [&str; 9] = [
    "stance_ankle_yaw",
    "stance_ankle_pitch",
    "stance_ankle_roll",
    "stance_knee",
    "stance_hip_pitch",
    "stance_hip_roll",
    "swing_hip_roll",
    "swing_hip_pitch",
    "swing_knee",
];

fn biped() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/biped3d.urdf");
    Model::from_urdf_file(&path).expect("biped loads")
}

// ---------------------------------------------------------------------------------------
// Random models: a tiny deterministic generator, driven by a proptest seed.

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        // xorshift64*, mapped to [0, 1)
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sym(&mut self, a: f64) -> f64 {
        a * (2.0 * self.next() - 1.0)
    }
    fn vec(&mut self, a: f64) -> String {
        format!("{} {} {}", self.sym(a), self.sym(a), self.sym(a))
    }
}

/// URDF of a random tree with `n` revolute joints (a serial chain when `chain`): random
/// origins with rpy, random (non-unit) axes, random inertial origins with rpy, random
/// positive-definite inertias; plus one fixed joint carrying extra mass.
fn random_urdf(seed: u64, n: usize, chain: bool) -> String {
    let mut r = Rng(seed | 1);
    let mut s = String::from("<robot name=\"random\">\n<link name=\"l0\"/>\n");
    for k in 1..=n + 1 {
        // diagonal principal moments satisfying the triangle inequality, rotated by rpy
        let (a, b) = (0.05 + r.next(), 0.05 + r.next());
        let c = (a - b).abs() + 0.05 + r.next() * (a + b - (a - b).abs() - 0.05).max(0.0);
        s += &format!(
            "<link name=\"l{k}\"><inertial><origin xyz=\"{}\" rpy=\"{}\"/><mass value=\"{}\"/>\
             <inertia ixx=\"{a}\" ixy=\"0\" ixz=\"0\" iyy=\"{b}\" iyz=\"0\" izz=\"{c}\"/>\
             </inertial></link>\n",
            r.vec(0.3),
            r.vec(3.0),
            0.2 + 3.0 * r.next()
        );
    }
    for k in 1..=n {
        let parent = if chain || k == 1 {
            k - 1
        } else {
            (r.next() * k as f64) as usize
        };
        let axis = loop {
            let v = [r.sym(1.0), r.sym(1.0), r.sym(1.0)];
            if v.iter().map(|x| x * x).sum::<f64>() > 0.1 {
                break format!("{} {} {}", v[0], v[1], v[2]);
            }
        };
        s += &format!(
            "<joint name=\"j{k}\" type=\"revolute\"><origin xyz=\"{}\" rpy=\"{}\"/>\
             <parent link=\"l{parent}\"/><child link=\"l{k}\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/></joint>\n",
            r.vec(0.5),
            r.vec(3.0)
        );
    }
    // a fixed joint welding the last link to the last-but-one body
    s += &format!(
        "<joint name=\"weld\" type=\"fixed\"><origin xyz=\"{}\" rpy=\"{}\"/>\
         <parent link=\"l{n}\"/><child link=\"l{}\"/></joint>\n",
        r.vec(0.3),
        r.vec(3.0),
        n + 1
    );
    s += "</robot>\n";
    s
}

fn random_vec(r: &mut Rng, n: usize, a: f64) -> DVector<f64> {
    DVector::from_fn(n, |_, _| r.sym(a))
}

fn dual_vec(x: &DVector<f64>, dx: &DVector<f64>) -> DVector<Dual64> {
    DVector::from_fn(x.len(), |i, _| Dual64::new(x[i], dx[i]))
}

fn lift(x: &DVector<f64>) -> DVector<Dual64> {
    x.map(Dual64::from)
}

fn rel_close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * scale.max(1.0)
}

fn models_for(seed: u64) -> Vec<Model> {
    vec![
        biped(),
        Model::from_urdf_str(&random_urdf(seed, 7, true)).unwrap(),
        Model::from_urdf_str(&random_urdf(seed.wrapping_add(17), 8, false)).unwrap(),
    ]
}

// ---------------------------------------------------------------------------------------
// Loading

#[test]
fn biped_loads_with_nine_dof_in_order() {
    let m = biped();
    assert_eq!(m.dof(), 9);
    assert_eq!(m.joint_names(), &BIPED_JOINTS.map(String::from));
    for (i, n) in BIPED_JOINTS.iter().enumerate() {
        assert_eq!(m.joint_index(n), Some(i));
    }
    assert!((m.total_mass() - 32.0).abs() < 1e-12);
    assert_eq!(m.gravity(), Vector3::new(0.0, 0.0, -9.81));
    assert_eq!(m.body_index("torso"), Some(5));
    assert_eq!(m.body_index("swing_tibia"), Some(8));
    assert_eq!(m.body_index("ground"), None);
    assert_eq!(m.parent(0), None);
    for i in 1..9 {
        assert_eq!(m.parent(i), Some(i - 1));
    }
    // The embedded copy is the same file.
    assert_eq!(rbd::biped3d().dof(), 9);
}

#[test]
fn biped_stands_straight_at_zero() {
    let m = biped();
    let mut ws = Workspace::<f64>::new(&m);
    let q = DVector::zeros(9);
    let torso = m.body_index("torso").unwrap();
    let tib = m.body_index("swing_tibia").unwrap();
    let hip = rbd::point_position(&m, &q, torso, &Vector3::zeros(), &mut ws);
    assert!((hip - Vector3::new(0.0, 0.0, 0.8)).norm() < 1e-14);
    let foot = rbd::point_position(&m, &q, tib, &Vector3::new(0.0, 0.0, -0.4), &mut ws);
    assert!(
        (foot - Vector3::new(0.0, -0.2, 0.0)).norm() < 1e-14,
        "{foot}"
    );
    let pelvis = rbd::point_position(&m, &q, torso, &Vector3::new(0.0, -0.1, 0.0), &mut ws);
    assert!((pelvis - Vector3::new(0.0, -0.1, 0.8)).norm() < 1e-14);
    // CoM by hand: Σ m z = 3.2·0.272 + 6.8·0.637 + 12·1.0 + 6.8·0.637 + 3.2·0.272.
    let com = rbd::com(&m, &q, &mut ws);
    let z = (2.0 * 3.2 * 0.272 + 2.0 * 6.8 * 0.637 + 12.0) / 32.0;
    assert!((com - Vector3::new(0.0, -0.1, z)).norm() < 1e-14, "{com}");
}

#[test]
fn biped_joint_signs() {
    // q4 > 0 is stance-knee flexion: with the tibia vertical the hip moves back (−x) and down.
    let m = biped();
    let mut ws = Workspace::<f64>::new(&m);
    let th = 0.3_f64;
    let mut q = DVector::zeros(9);
    q[3] = th;
    let hip = rbd::point_position(&m, &q, 5, &Vector3::zeros(), &mut ws);
    let want = Vector3::new(-0.4 * th.sin(), 0.0, 0.4 + 0.4 * th.cos());
    assert!((hip - want).norm() < 1e-14, "{hip}");
    // q1 (yaw about z) turns the swing foot's lateral offset: the swing hip at −0.2 y
    // rotates towards +x for a positive yaw.
    let mut q = DVector::zeros(9);
    q[0] = 0.5;
    let foot = rbd::point_position(&m, &q, 8, &Vector3::new(0.0, 0.0, -0.4), &mut ws);
    let want = Vector3::new(0.2 * 0.5_f64.sin(), -0.2 * 0.5_f64.cos(), 0.0);
    assert!((foot - want).norm() < 1e-14, "{foot}");
    // Swing hip pitch (axis +y) by +θ: Rot(y, θ) maps the leg (0, 0, −0.8) to
    // (−0.8 sin θ, 0, −0.8 cos θ), i.e. the swing foot moves backwards.
    let mut q = DVector::zeros(9);
    q[7] = th;
    let foot = rbd::point_position(&m, &q, 8, &Vector3::new(0.0, 0.0, -0.4), &mut ws);
    let want = Vector3::new(-0.8 * th.sin(), -0.2, 0.8 - 0.8 * th.cos());
    assert!((foot - want).norm() < 1e-14, "{foot}");
}

#[test]
fn joint_and_inertial_rpy_are_honoured() {
    // Joint origin rpy (r, p, y): R = Rz(y) Ry(p) Rx(r). Check a body point against it.
    let (r, p, y): (f64, f64, f64) = (0.3, -0.7, 1.1);
    let urdf = format!(
        r#"<robot name="t"><link name="a"/>
        <link name="b"><inertial><origin xyz="0 0 0" rpy="0 0 1.5707963267948966"/>
          <mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/></inertial></link>
        <joint name="j" type="revolute"><origin xyz="0.1 0.2 0.3" rpy="{r} {p} {y}"/>
          <parent link="a"/><child link="b"/><axis xyz="1 0 0"/></joint></robot>"#
    );
    let m = Model::from_urdf_str(&urdf).unwrap();
    let mut ws = Workspace::<f64>::new(&m);
    let q = DVector::zeros(1);
    let x = rbd::point_position(&m, &q, 0, &Vector3::new(1.0, 2.0, 3.0), &mut ws);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, r.cos(), -r.sin(), 0.0, r.sin(), r.cos());
    let ry = Matrix3::new(p.cos(), 0.0, p.sin(), 0.0, 1.0, 0.0, -p.sin(), 0.0, p.cos());
    let rz = Matrix3::new(y.cos(), -y.sin(), 0.0, y.sin(), y.cos(), 0.0, 0.0, 0.0, 1.0);
    let want = Vector3::new(0.1, 0.2, 0.3) + rz * ry * rx * Vector3::new(1.0, 2.0, 3.0);
    assert!((x - want).norm() < 1e-14);
    // Inertial yaw of 90° puts the principal "ixx = 1" axis along body y, so the moment of
    // inertia about the joint axis (body x) is the principal iyy = 2.
    let mut d = DMatrix::zeros(1, 1);
    rbd::mass_matrix(&m, &q, &mut ws, &mut d);
    assert!((d[(0, 0)] - 2.0).abs() < 1e-14, "{d}");
}

#[test]
fn fixed_joints_are_merged_and_axes_normalised() {
    // Body b (mass 1 at its origin) with a fixed child c (mass 2 at 0.5 along x of c,
    // c at 0.5 along x of b): rotating about z of b gives D = 1·0 + 2·1² + inertias.
    let urdf = r#"<robot name="t"><link name="a"/>
      <link name="b"><inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.1"/></inertial></link>
      <link name="c"><inertial><origin xyz="0.5 0 0"/><mass value="2"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.2"/></inertial></link>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 7"/></joint>
      <joint name="w" type="fixed"><origin xyz="0.5 0 0"/><parent link="b"/><child link="c"/></joint>
      </robot>"#;
    let m = Model::from_urdf_str(urdf).unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.total_mass(), 3.0);
    assert_eq!(m.body_index("c"), None);
    assert!((m.body(0).axis - Vector3::z()).norm() < 1e-15);
    assert_eq!(m.body(0).limits, (f64::NEG_INFINITY, f64::INFINITY));
    let mut ws = Workspace::<f64>::new(&m);
    let mut d = DMatrix::zeros(1, 1);
    rbd::mass_matrix(&m, &DVector::zeros(1), &mut ws, &mut d);
    assert!((d[(0, 0)] - (0.1 + 0.2 + 2.0)).abs() < 1e-14, "{d}");
}

const LINK_A: &str = r#"<link name="base"/>"#;
fn inertial_link(name: &str) -> String {
    format!(
        r#"<link name="{name}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#
    )
}
fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}
fn robot(parts: &[String]) -> String {
    format!("<robot name=\"r\">{}</robot>", parts.concat())
}
fn err_of(urdf: &str) -> ModelError {
    Model::from_urdf_str(urdf).expect_err("must be refused")
}
fn assert_names(e: &ModelError, name: &str) {
    let s = e.to_string();
    assert!(
        s.contains(&format!("`{name}`")) || s.contains(&format!("\"{name}\"")),
        "{s}"
    );
}

#[test]
fn refuses_prismatic() {
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        joint("slide", "prismatic", "base", "b", ""),
    ]);
    let e = err_of(&u);
    assert!(matches!(&e, ModelError::UnsupportedJoint { joint, .. } if joint == "slide"));
    assert_names(&e, "slide");
}

#[test]
fn refuses_floating() {
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        joint("free", "floating", "base", "b", ""),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::UnsupportedJoint { joint, kind } if joint == "free" && kind == "floating")
    );
    assert_names(&e, "free");
}

#[test]
fn refuses_planar() {
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        joint("flat", "planar", "base", "b", ""),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::UnsupportedJoint { joint, kind } if joint == "flat" && kind == "planar")
    );
}

#[test]
fn refuses_mimic() {
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        inertial_link("c"),
        joint("j1", "revolute", "base", "b", ""),
        joint(
            "copy",
            "revolute",
            "b",
            "c",
            r#"<mimic joint="j1" multiplier="2"/>"#,
        ),
    ]);
    let e = err_of(&u);
    assert!(matches!(&e, ModelError::Mimic { joint } if joint == "copy"));
    assert_names(&e, "copy");
}

#[test]
fn refuses_missing_inertial() {
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        r#"<link name="ghost"><!-- <inertial> in a comment does not count --><visual><geometry><box size="1 1 1"/></geometry></visual></link>"#.into(),
        joint("j1", "revolute", "base", "b", ""),
        joint("j2", "revolute", "b", "ghost", ""),
    ]);
    let e = err_of(&u);
    assert!(matches!(&e, ModelError::MissingInertial { link } if link == "ghost"));
    assert_names(&e, "ghost");
    // self-closing link too
    let u = robot(&[
        LINK_A.into(),
        r#"<link name="bare"/>"#.into(),
        joint("j", "revolute", "base", "bare", ""),
    ]);
    assert!(matches!(err_of(&u), ModelError::MissingInertial { link } if link == "bare"));
}

#[test]
fn refuses_zero_axis() {
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        joint("nowhere", "revolute", "base", "b", r#"<axis xyz="0 0 0"/>"#),
    ]);
    let e = err_of(&u);
    assert!(matches!(&e, ModelError::ZeroAxis { joint } if joint == "nowhere"));
    assert_names(&e, "nowhere");
}

#[test]
fn refuses_several_roots() {
    let u = robot(&[
        LINK_A.into(),
        r#"<link name="other"/>"#.into(),
        inertial_link("b"),
        joint("j", "revolute", "base", "b", ""),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::SeveralRoots { roots } if roots.contains(&"other".to_string()) && roots.contains(&"base".to_string()))
    );
    assert_names(&e, "other");
}

#[test]
fn refuses_cycle() {
    // base → b is a tree, but c ⇄ d form a loop not reachable from the root.
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        inertial_link("c"),
        inertial_link("d"),
        joint("j", "revolute", "base", "b", ""),
        joint("cd", "revolute", "c", "d", ""),
        joint("dc", "revolute", "d", "c", ""),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::Cycle { link } if link == "c" || link == "d"),
        "{e}"
    );
    // A closed loop through the tree: d has two parent joints.
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        inertial_link("c"),
        inertial_link("d"),
        joint("jb", "revolute", "base", "b", ""),
        joint("jc", "revolute", "base", "c", ""),
        joint("bd", "revolute", "b", "d", ""),
        joint("cd", "revolute", "c", "d", ""),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::SeveralParents { link, .. } if link == "d"),
        "{e}"
    );
    assert_names(&e, "d");
}

#[test]
fn refuses_unknown_link() {
    let u = robot(&[LINK_A.into(), joint("j", "revolute", "base", "nothere", "")]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::UnknownLink { joint, link } if joint == "j" && link == "nothere")
    );
}

#[test]
fn refuses_non_finite_numbers() {
    let u = robot(&[
        LINK_A.into(),
        inertial_link("b"),
        r#"<joint name="wild" type="revolute"><origin xyz="0 NaN 0"/><parent link="base"/><child link="b"/></joint>"#.into(),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::NonFinite { what } if what.contains("wild")),
        "{e}"
    );
    assert_names(&e, "wild");
    let u = robot(&[
        LINK_A.into(),
        r#"<link name="heavy"><inertial><mass value="inf"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#.into(),
        joint("j", "revolute", "base", "heavy", ""),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::NonFinite { what } if what.contains("heavy")),
        "{e}"
    );
}

#[test]
fn refuses_negative_mass() {
    let u = robot(&[
        LINK_A.into(),
        r#"<link name="anti"><inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#.into(),
        joint("j", "revolute", "base", "anti", ""),
    ]);
    let e = err_of(&u);
    assert!(matches!(&e, ModelError::NegativeMass { link, .. } if link == "anti"));
    assert_names(&e, "anti");
}

#[test]
fn refuses_indefinite_inertia() {
    // Diagonal positive but ixy large: eigenvalues 1 ± 2.
    let u = robot(&[
        LINK_A.into(),
        r#"<link name="odd"><inertial><mass value="1"/><inertia ixx="1" ixy="2" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#.into(),
        joint("j", "revolute", "base", "odd", ""),
    ]);
    let e = err_of(&u);
    assert!(
        matches!(&e, ModelError::InertiaNotPsd { link, eigenvalue } if link == "odd" && (*eigenvalue + 1.0).abs() < 1e-12)
    );
    assert_names(&e, "odd");
}

// ---------------------------------------------------------------------------------------
// Independent oracle: Lagrangian from forward kinematics only.

/// Kinetic energy from body poses alone: `ω_i = Σ_j z_j q̇_j`, `v_ci = Σ_j z_j × (c_i − p_j) q̇_j`
/// over ancestors-or-self `j`, `K = Σ ½ m |v_c|² + ½ ωᵀ R I_c Rᵀ ω`. Shares nothing with RNEA
/// or CRBA except forward kinematics, which is checked by hand above.
fn lagrangian_parts<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    ws: &mut Workspace<T>,
) -> (T, T) {
    rbd::forward_kinematics(m, q, ws);
    let cv = |x: f64| -> T { nalgebra::convert(x) };
    let cv3 = |v: &Vector3<f64>| Vector3::new(cv(v.x), cv(v.y), cv(v.z));
    let n = m.dof();
    let (mut k, mut v) = (T::zero(), T::zero());
    for i in 0..n {
        let b = m.body(i);
        let r = rbd::body_rotation(ws, i);
        let c = rbd::body_origin(ws, i) + r * cv3(&b.com);
        let mut w = Vector3::zeros();
        let mut vc = Vector3::zeros();
        for j in 0..n {
            if m.is_ancestor_or_self(j, i) {
                let z = rbd::body_rotation(ws, j) * cv3(&m.body(j).axis);
                w += z * qd[j];
                vc += z.cross(&(c - rbd::body_origin(ws, j))) * qd[j];
            }
        }
        let ic = r * b.inertia_com.map(cv) * r.transpose();
        k += (vc.dot(&vc) * cv(b.mass) + w.dot(&(ic * w))) * cv(0.5);
        v -= cv3(&m.gravity()).dot(&c) * cv(b.mass);
    }
    (k, v)
}

/// `τ_i = d/dt ∂K/∂q̇_i − ∂K/∂q_i + ∂V/∂q_i`. The time derivative is the mixed second
/// derivative of `K(q + t q̇, q̇ + s e_i + t q̈)` in `(s, t)`, taken with hyper-dual numbers.
fn euler_lagrange(
    m: &Model,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
) -> DVector<f64> {
    let n = m.dof();
    let mut wh = Workspace::<HyperDual64>::new(m);
    let mut wd = Workspace::<Dual64>::new(m);
    DVector::from_fn(n, |i, _| {
        let qh = DVector::from_fn(n, |j, _| HyperDual64::new(q[j], 0.0, qd[j], 0.0));
        let qdh = DVector::from_fn(n, |j, _| {
            HyperDual64::new(qd[j], if i == j { 1.0 } else { 0.0 }, qdd[j], 0.0)
        });
        let ddt = lagrangian_parts(m, &qh, &qdh, &mut wh).0.eps1eps2;
        let e = DVector::from_fn(n, |j, _| if i == j { 1.0 } else { 0.0 });
        let (k, v) = lagrangian_parts(m, &dual_vec(q, &e), &lift(qd), &mut wd);
        ddt - k.eps + v.eps
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// D(q) is symmetric positive definite (biped, random serial chain, random tree).
    #[test]
    fn mass_matrix_is_spd(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0x9e37);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let mut ws = Workspace::<f64>::new(&m);
            let mut d = DMatrix::zeros(n, n);
            rbd::mass_matrix(&m, &q, &mut ws, &mut d);
            prop_assert!((&d - d.transpose()).amax() < 1e-12 * d.amax());
            let eig = d.clone().symmetric_eigen().eigenvalues;
            // positive, well above the rounding of D's entries (~1e-15·max): random trees can
            // be ill-conditioned (a light link about a near-principal axis: 3e-11 seen), which is
            // not a fault of D
            prop_assert!(eig.min() > 1e-12 * eig.max(), "{eig}");
            prop_assert!(d.clone().cholesky().is_some());
        }
    }

    /// RNEA(q, 0, e_i) − G(q) = D(q) e_i.
    #[test]
    fn rnea_columns_are_crba(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0x51);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let mut ws = Workspace::<f64>::new(&m);
            let mut d = DMatrix::zeros(n, n);
            rbd::mass_matrix(&m, &q, &mut ws, &mut d);
            let mut g = DVector::zeros(n);
            rbd::gravity_torques(&m, &q, &mut ws, &mut g);
            let mut g2 = DVector::zeros(n);
            rbd::rnea(&m, &q, &DVector::zeros(n), &DVector::zeros(n), &mut ws, &mut g2);
            prop_assert!((&g - &g2).amax() < 1e-12 * g.amax().max(1.0));
            let mut tau = DVector::zeros(n);
            for i in 0..n {
                let mut e = DVector::zeros(n);
                e[i] = 1.0;
                rbd::rnea(&m, &q, &DVector::zeros(n), &e, &mut ws, &mut tau);
                let col = &tau - &g;
                prop_assert!((col - d.column(i)).amax() < 1e-12 * d.amax(), "column {i}");
            }
        }
    }

    /// The Euler–Lagrange equations of L = K − V (hyper-dual automatic differentiation of an
    /// energy computed from poses only) agree with RNEA.
    #[test]
    fn rnea_matches_euler_lagrange(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0x77);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let qd = random_vec(&mut r, n, 3.0);
            let qdd = random_vec(&mut r, n, 5.0);
            let mut ws = Workspace::<f64>::new(&m);
            let mut tau = DVector::zeros(n);
            rbd::rnea(&m, &q, &qd, &qdd, &mut ws, &mut tau);
            let el = euler_lagrange(&m, &q, &qd, &qdd);
            let scale = tau.amax().max(el.amax());
            prop_assert!((&tau - &el).amax() <= 1e-9 * scale.max(1.0), "rnea {tau} vs EL {el}");
        }
    }

    /// C q̇ = bias − G, and Ḋ − 2C is skew-symmetric (Ḋ by dual numbers along q̇).
    #[test]
    fn coriolis_is_christoffel_consistent(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0x33);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let qd = random_vec(&mut r, n, 3.0);
            let mut ws = Workspace::<f64>::new(&m);
            let mut c = DMatrix::zeros(n, n);
            rbd::coriolis_matrix(&m, &q, &qd, &mut ws, &mut c);
            let (mut b, mut g) = (DVector::zeros(n), DVector::zeros(n));
            rbd::bias(&m, &q, &qd, &mut ws, &mut b);
            rbd::gravity_torques(&m, &q, &mut ws, &mut g);
            let cq = &c * &qd;
            prop_assert!((&cq - (&b - &g)).amax() < 1e-10 * cq.amax().max(1.0));
            let mut wd = Workspace::<Dual64>::new(&m);
            let mut dd = DMatrix::from_element(n, n, Dual64::from(0.0));
            rbd::mass_matrix(&m, &dual_vec(&q, &qd), &mut wd, &mut dd);
            let ddot = dd.map(|x| x.eps);
            let s = &ddot - &c * 2.0;
            prop_assert!((&s + s.transpose()).amax() < 1e-10 * s.amax().max(1.0), "{s}");
            // and C is not trivially symmetric-part-free: the test can fail for wrong C
            prop_assert!(c.amax() > 0.0);
        }
    }

    /// Point Jacobian, J̇q̇ and velocity against dual-number derivatives of point_position;
    /// the CoM functions against dual derivatives of com(); K = ½ q̇ᵀ D q̇.
    #[test]
    fn kinematics_match_dual_derivatives(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0x1234);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let qd = random_vec(&mut r, n, 3.0);
            let body = (r.next() * n as f64) as usize;
            let p = Vector3::new(r.sym(0.5), r.sym(0.5), r.sym(0.5));
            let mut ws = Workspace::<f64>::new(&m);
            let mut wd = Workspace::<Dual64>::new(&m);
            let mut j = Matrix3xX::zeros(n);
            rbd::point_jacobian(&m, &q, body, &p, &mut ws, &mut j);
            for k in 0..n {
                let mut e = DVector::zeros(n);
                e[k] = 1.0;
                let x = rbd::point_position(&m, &dual_vec(&q, &e), body, &p, &mut wd);
                let col = x.map(|v| v.eps);
                prop_assert!((col - j.column(k)).amax() < 1e-12);
            }
            let v = rbd::point_velocity(&m, &q, &qd, body, &p, &mut ws);
            prop_assert!((v - &j * &qd).amax() < 1e-12 * v.amax().max(1.0));
            // J̇ q̇ = d/dt (J(q) q̇) along q(t) = q + t q̇ with q̇ held fixed.
            let mut jd = Matrix3xX::from_element(n, Dual64::from(0.0));
            rbd::point_jacobian(&m, &dual_vec(&q, &qd), body, &p, &mut wd, &mut jd);
            let want = (jd * lift(&qd)).map(|x| x.eps);
            let got = rbd::point_jdot_qd(&m, &q, &qd, body, &p, &mut ws);
            prop_assert!((got - want).amax() < 1e-11 * want.amax().max(1.0), "{got} {want}");

            // CoM
            let mut jc = Matrix3xX::zeros(n);
            rbd::com_jacobian(&m, &q, &mut ws, &mut jc);
            for k in 0..n {
                let mut e = DVector::zeros(n);
                e[k] = 1.0;
                let x = rbd::com(&m, &dual_vec(&q, &e), &mut wd);
                prop_assert!((x.map(|v| v.eps) - jc.column(k)).amax() < 1e-12);
            }
            let vc = rbd::com_velocity(&m, &q, &qd, &mut ws);
            prop_assert!((vc - &jc * &qd).amax() < 1e-12);
            let mut jcd = Matrix3xX::from_element(n, Dual64::from(0.0));
            rbd::com_jacobian(&m, &dual_vec(&q, &qd), &mut wd, &mut jcd);
            let want = (jcd * lift(&qd)).map(|x| x.eps);
            let got = rbd::com_jdot_qd(&m, &q, &qd, &mut ws);
            prop_assert!((got - want).amax() < 1e-11 * want.amax().max(1.0));

            // Kinetic energy
            let mut d = DMatrix::zeros(n, n);
            rbd::mass_matrix(&m, &q, &mut ws, &mut d);
            let k = rbd::kinetic_energy(&m, &q, &qd, &mut ws);
            let kq = 0.5 * qd.dot(&(&d * &qd));
            prop_assert!(rel_close(k, kq, k.abs(), 1e-12), "{k} {kq}");
        }
    }

    /// mass_matrix over Dual64 gives the directional derivative of D, matching central
    /// differences of the f64 version.
    #[test]
    fn dual_mass_matrix_is_the_derivative(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0xabc);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let dir = random_vec(&mut r, n, 1.0);
            let mut wd = Workspace::<Dual64>::new(&m);
            let mut dd = DMatrix::from_element(n, n, Dual64::from(0.0));
            rbd::mass_matrix(&m, &dual_vec(&q, &dir), &mut wd, &mut dd);
            let mut ws = Workspace::<f64>::new(&m);
            let (mut dp, mut dm, mut d0) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            let h = 1e-5;
            rbd::mass_matrix(&m, &(&q + &dir * h), &mut ws, &mut dp);
            rbd::mass_matrix(&m, &(&q - &dir * h), &mut ws, &mut dm);
            rbd::mass_matrix(&m, &q, &mut ws, &mut d0);
            let fd = (dp - dm) / (2.0 * h);
            let ad = dd.map(|x| x.eps);
            prop_assert!((dd.map(|x| x.re) - d0).amax() == 0.0);
            prop_assert!((&fd - &ad).amax() < 1e-7 * ad.amax().max(1.0), "{fd} {ad}");
        }
    }

    /// Total angular momentum about a world point equals Σ_i [R I_c Rᵀ ω_i + m_i (c_i − P) ×
    /// v_ci], with ω_i from the rotation rate (dual numbers) and v_ci from point_velocity.
    #[test]
    fn angular_momentum_is_sum_over_bodies(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0x4444);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let qd = random_vec(&mut r, n, 3.0);
            let point = Vector3::new(r.sym(1.0), r.sym(1.0), r.sym(1.0));
            let mut ws = Workspace::<f64>::new(&m);
            let mut wd = Workspace::<Dual64>::new(&m);
            let l = rbd::angular_momentum_about(&m, &q, &qd, &point, &mut ws);
            let mut want = Vector3::zeros();
            rbd::forward_kinematics(&m, &dual_vec(&q, &qd), &mut wd);
            for i in 0..n {
                let b = m.body(i);
                let rd = rbd::body_rotation(&wd, i);
                let rot = rd.map(|x| x.re);
                let rdot = rd.map(|x| x.eps);
                let w = rdot * rot.transpose(); // [ω]×
                let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                let c = rbd::point_position(&m, &q, i, &b.com, &mut ws);
                let vc = rbd::point_velocity(&m, &q, &qd, i, &b.com, &mut ws);
                want += rot * b.inertia_com * rot.transpose() * omega + (c - point).cross(&vc) * b.mass;
            }
            prop_assert!((l - want).amax() < 1e-11 * want.amax().max(1.0), "{l} {want}");
        }
    }

    /// G(q) = ∂V/∂q (gravity_torques is the holding torque; the generalised gravity force is
    /// −∂V/∂q).
    #[test]
    fn gravity_torques_are_potential_gradient(seed in any::<u64>()) {
        for m in models_for(seed) {
            let mut r = Rng(seed ^ 0x999);
            let n = m.dof();
            let q = random_vec(&mut r, n, 3.0);
            let mut ws = Workspace::<f64>::new(&m);
            let mut wd = Workspace::<Dual64>::new(&m);
            let mut g = DVector::zeros(n);
            rbd::gravity_torques(&m, &q, &mut ws, &mut g);
            for k in 0..n {
                let mut e = DVector::zeros(n);
                e[k] = 1.0;
                let v = rbd::potential_energy(&m, &dual_vec(&q, &e), &mut wd);
                prop_assert!(rel_close(v.eps, g[k], g.amax(), 1e-12), "{k}: {} vs {}", v.eps, g[k]);
            }
        }
    }
}

#[test]
fn mass_matrix_and_bias_agree_with_separate_calls() {
    let m = biped();
    let mut r = Rng(42);
    let q = random_vec(&mut r, 9, 1.0);
    let qd = random_vec(&mut r, 9, 1.0);
    let mut ws = Workspace::<f64>::new(&m);
    let (mut d1, mut d2) = (DMatrix::zeros(9, 9), DMatrix::zeros(9, 9));
    let (mut b1, mut b2) = (DVector::zeros(9), DVector::zeros(9));
    rbd::mass_matrix_and_bias(&m, &q, &qd, &mut ws, &mut d1, &mut b1);
    rbd::mass_matrix(&m, &q, &mut ws, &mut d2);
    rbd::bias(&m, &q, &qd, &mut ws, &mut b2);
    assert_eq!(d1, d2);
    assert_eq!(b1, b2);
}

#[test]
fn biped_gravity_load_standing_straight() {
    // Standing straight, every CoM lies in the plane x = 0 through the stance foot, so pitch
    // and yaw joints carry no gravity load; the roll joints hold the lateral offset.
    let m = biped();
    let mut ws = Workspace::<f64>::new(&m);
    let mut g = DVector::zeros(9);
    rbd::gravity_torques(&m, &DVector::zeros(9), &mut ws, &mut g);
    // pitch joints (ankle pitch, knees, hip pitches) and yaw carry no load
    for k in [0, 1, 3, 4, 7, 8] {
        assert!(g[k].abs() < 1e-12, "joint {k}: {}", g[k]);
    }
    // ankle roll (axis +x) holds the mass hanging at y = −0.1 (whole robot CoM):
    // torque about +x needed = −(r × F)_x with r = (0, −0.1, ·), F = (0, 0, −9.81·32)
    // → gravity moment about x = r_y F_z = 0.1·9.81·32 ⇒ holding torque −31.392.
    assert!((g[2] + 0.1 * 9.81 * 32.0).abs() < 1e-10, "{}", g[2]);
}
