//! One biped-size level SDP (issue 10's target ≤ 0.5 s on 2 cores): the basin program of the
//! checked-in biped certificate's G1 (a fitted stride map, degree 5 in the current certificate; Gram blocks S and Q of the
//! size its degree gives) at its certified level, solved once.

use criterion::{Criterion, criterion_group, criterion_main};
use safeswitch::basin::LevelProgram;
use safeswitch::poly::{Monomial, Polynomial};
use std::hint::black_box;

fn biped_level_sdp(c: &mut Criterion) {
    let env = std::fs::read("certificates/biped3d.json").unwrap();
    let public = safeswitch_kernel::envelope::parse_public_key(
        &std::fs::read_to_string("certificates/biped3d.pub").unwrap(),
    )
    .unwrap();
    let verified =
        safeswitch_kernel::verify::verify_envelope(&env, &public, &Default::default()).unwrap();
    let k = verified
        .certificate
        .names
        .iter()
        .position(|n| n == "G1")
        .unwrap();
    let b = &verified.certificate.primitives[k];
    let n = b.fixed_point.len();
    let map: Vec<Polynomial<_>> = b
        .map
        .iter()
        .map(|p| {
            Polynomial::from_terms(
                n,
                p.terms()
                    .map(|(e, c)| (Monomial::new(e.to_vec()), c.clone())),
            )
        })
        .collect();
    let program = LevelProgram::new(
        &map,
        &b.fixed_point,
        b.lyapunov.clone(),
        b.decay.clone(),
        None,
    )
    .unwrap();
    let level = safeswitch::rational::to_f64(&b.level);
    let (s, q) = program.gram_sizes();
    let mut group = c.benchmark_group("sdp");
    group.sample_size(10);
    group.bench_function(format!("biped_level_S{s}_Q{q}"), |bench| {
        bench.iter(|| program.solve_level(black_box(level)).unwrap())
    });
    group.finish();
}

criterion_group!(benches, biped_level_sdp);
criterion_main!(benches);
