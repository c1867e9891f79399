//! Benchmarks of the Taylor-model arithmetic (proofs/validated-numerics.md §12): one product
//! of two degree-5 bivariate models in ball arithmetic (`*`) and in plain interval arithmetic
//! (`Tm::mul_intervals`), and the Taylor tape of a small field run on models to order 8.

use criterion::{Criterion, criterion_group, criterion_main};
use safeswitch::interval::tape::{Rec, record};
use safeswitch::interval::tm::Tm;
use safeswitch::interval::{Interval, IntervalError};
use std::hint::black_box;

/// A model with every coefficient non-zero and a few ulps wide, as they are inside the tape.
fn dense(seed: f64) -> Tm<5> {
    let x = Tm::<5>::var(Interval::centered(0.3 + seed, 0.01), 0);
    let y = Tm::<5>::var(Interval::centered(-0.2, 0.01), 1);
    use safeswitch::interval::rbd::{IReal, IScalar};
    (x * y + x.sin()).tanh() + y.cos()
}

fn tm(c: &mut Criterion) {
    let (a, b) = (dense(0.0), dense(0.1));
    c.bench_function("tm5_product_ball", |bch| {
        bch.iter(|| black_box(black_box(a) * black_box(b)))
    });
    c.bench_function("tm5_product_intervals", |bch| {
        bch.iter(|| black_box(black_box(a).mul_intervals(black_box(b))))
    });
    // a pendulum with a tanh-saturated damping and a constant input
    let field = |x: &[Rec]| -> Result<Vec<Rec>, IntervalError> {
        use safeswitch::interval::rbd::{IReal, IScalar};
        let g = x[0].sin() * Rec::cst(9.81);
        let d = (x[1] * x[2]).tanh();
        Ok(vec![x[1], Rec::cst(0.0) - g - d, Rec::cst(0.0)])
    };
    let tape = record(3, &[false, false, true], field).expect("tape");
    let q = Tm::<5>::var(Interval::centered(0.4, 0.05), 0);
    let v = Tm::<5>::var(Interval::centered(-0.3, 0.05), 1);
    let k = Tm::<5>::constant(Interval::point(0.7));
    c.bench_function("tm5_tape_pendulum_order8", |bch| {
        bch.iter(|| {
            black_box(
                tape.solution_coefficients_of(black_box(&[q, v, k]), 8)
                    .expect("coefficients"),
            )
        })
    });
}

criterion_group!(benches, tm);
criterion_main!(benches);
