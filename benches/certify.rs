//! certify of the demo library (target < 2 s) and verify of its certificate (target < 50 ms);
//! verify of the checked-in biped certificate (target ≤ 100 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use ed25519_dalek::SigningKey;
use std::hint::black_box;

fn certify_and_verify(c: &mut Criterion) {
    let lib =
        safeswitch::library::load(std::path::Path::new("models/demo-three-gaits.toml")).unwrap();
    let key = SigningKey::from_bytes(&[5u8; 32]);
    let mut group = c.benchmark_group("demo_library");
    group.sample_size(10);
    group.bench_function("certify", |b| {
        b.iter(|| {
            let cert = safeswitch::certify::certify_library(black_box(&lib)).unwrap();
            let body = safeswitch::cert::body::body(&lib, &cert);
            safeswitch::cert::envelope::seal(&body, &key).unwrap()
        })
    });
    group.finish();
    let cert = safeswitch::certify::certify_library(&lib).unwrap();
    let env =
        safeswitch::cert::envelope::seal(&safeswitch::cert::body::body(&lib, &cert), &key).unwrap();
    let public = key.verifying_key().to_bytes();
    c.bench_function("verify", |b| {
        b.iter(|| {
            safeswitch_kernel::verify::verify_envelope(
                black_box(&env),
                &public,
                &Default::default(),
            )
            .unwrap()
        })
    });
}

fn verify_biped(c: &mut Criterion) {
    let env = std::fs::read("certificates/biped3d.json").unwrap();
    let public = safeswitch_kernel::envelope::parse_public_key(
        &std::fs::read_to_string("certificates/biped3d.pub").unwrap(),
    )
    .unwrap();
    c.bench_function("verify_biped3d", |b| {
        b.iter(|| {
            safeswitch_kernel::verify::verify_envelope(
                black_box(&env),
                &public,
                &Default::default(),
            )
            .unwrap()
        })
    });
}

criterion_group!(benches, certify_and_verify, verify_biped);
criterion_main!(benches);
