//! Benchmarks of the biped's restricted Poincaré map: one stride (two steps, two impacts) on
//! the zero dynamics (4 states) and on the full-order closed loop (18 states), at G1's fixed
//! point, with the production tolerances (rtol 1e-11).

use criterion::{Criterion, criterion_group, criterion_main};
use safeswitch::biped::gait::GaitFile;
use safeswitch::biped::{Biped, ConstantForce, Mode, StepOptions, stride};
use std::hint::black_box;

fn strides(c: &mut Criterion) {
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped).expect("built-in gaits");
    let g = gaits.iter().find(|g| g.name == "G1").expect("G1");
    let zd = StepOptions::default();
    let full = StepOptions {
        mode: Mode::FullOrder,
        ..StepOptions::default()
    };
    let none = ConstantForce::default();
    c.bench_function("stride_zero_dynamics", |b| {
        b.iter(|| stride(&biped, &g.steps, black_box(g.fixed_point), &none, &zd).unwrap())
    });
    c.bench_function("stride_full_order", |b| {
        b.iter(|| stride(&biped, &g.steps, black_box(g.fixed_point), &none, &full).unwrap())
    });
}

criterion_group!(benches, strides);
criterion_main!(benches);
