//! 10,000 runs × 200 strides of the demo library's polynomial maps (target < 2 s on 2 cores),
//! with random admissible signals and the three disturbance kinds at F = 1.

use criterion::{Criterion, criterion_group, criterion_main};
use safeswitch::sim::{BatchSettings, System, batch};
use safeswitch_kernel::{Limits, envelope::parse_public_key, verify::verify_envelope};

fn simulate(c: &mut Criterion) {
    let env = std::fs::read("certificates/demo-three-gaits.json").unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string("certificates/demo-three-gaits.pub").unwrap())
            .unwrap();
    let v = verify_envelope(&env, &key, &Limits::default()).unwrap();
    let sys = System::new(&v.certificate, &v.claims);
    let settings = BatchSettings {
        runs: 10_000,
        strides: 200,
        seed: 1,
        disturbance_factor: 1.0,
        ignore_dwell: false,
        disturbance: None,
        force_profiles: false,
    };
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    group.bench_function("demo_10000x200", |b| {
        b.iter(|| batch(&sys, &settings, None))
    });
    group.finish();
}

criterion_group!(benches, simulate);
criterion_main!(benches);
