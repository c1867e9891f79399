//! Benchmarks of the rigid-body dynamics of the canonical 3-D biped (9 DOF): mass matrix plus
//! bias forces (what an integrator step needs), RNEA alone, and a point Jacobian.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector, Matrix3xX, Vector3};
use safeswitch::rbd::{self, Workspace};
use std::hint::black_box;

fn state() -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let q = DVector::from_vec(vec![0.05, -0.1, 0.03, 0.4, 0.2, -0.05, 0.04, -0.3, 0.6]);
    let qd = DVector::from_vec(vec![0.1, 0.8, -0.2, -1.5, 1.0, 0.3, -0.2, 2.0, -1.2]);
    let qdd = DVector::from_vec(vec![0.5, -1.0, 0.2, 3.0, -2.0, 0.1, 0.4, -5.0, 2.5]);
    (q, qd, qdd)
}

fn dynamics(c: &mut Criterion) {
    let m = rbd::biped3d();
    let n = m.dof();
    let (q, qd, qdd) = state();
    let mut ws = Workspace::<f64>::new(&m);
    let mut d = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    c.bench_function("biped_mass_matrix_plus_bias", |bch| {
        bch.iter(|| {
            rbd::mass_matrix(&m, black_box(&q), &mut ws, &mut d);
            rbd::bias(&m, black_box(&q), black_box(&qd), &mut ws, &mut b);
            black_box((&d, &b));
        })
    });
    c.bench_function("biped_mass_matrix_and_bias_fused", |bch| {
        bch.iter(|| {
            rbd::mass_matrix_and_bias(&m, black_box(&q), black_box(&qd), &mut ws, &mut d, &mut b);
            black_box((&d, &b));
        })
    });
    let mut tau = DVector::zeros(n);
    c.bench_function("biped_rnea", |bch| {
        bch.iter(|| {
            rbd::rnea(
                &m,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
                &mut ws,
                &mut tau,
            );
            black_box(&tau);
        })
    });
    let mut j = Matrix3xX::zeros(n);
    let foot = Vector3::new(0.0, 0.0, -0.4);
    let tibia = m.body_index("swing_tibia").unwrap();
    c.bench_function("biped_swing_foot_jacobian", |bch| {
        bch.iter(|| {
            rbd::point_jacobian(&m, black_box(&q), tibia, &foot, &mut ws, &mut j);
            black_box(&j);
        })
    });
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
