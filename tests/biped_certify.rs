//! The built-in biped library: sampled, fitted, shifted to exact rational fixed points,
//! certified; the fits stand for the true maps as well as their evidence says; the cache
//! reproduces the samples.

#[allow(dead_code)]
mod common;

use num_rational::BigRational;
use safeswitch::biped::library::{BipedLibrary, BipedLibrarySettings, build};
use safeswitch::biped::{Biped, GaitFile, StepOptions};
use safeswitch::fit::Cache;
use safeswitch::rational::to_f64;
use std::sync::OnceLock;

fn cache_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("safeswitch-biped-cache-{}", std::process::id()))
}

/// `certify()` of the built library, once for every test that needs it (a second,
/// independent certification of the same library: the claims must equal the kept ones).
fn recertified() -> &'static safeswitch::certify::Certified {
    static C: OnceLock<safeswitch::certify::Certified> = OnceLock::new();
    C.get_or_init(|| {
        built()
            .2
            .certify()
            .expect("the built library certifies again")
    })
}

fn built() -> &'static (Biped, GaitFile, BipedLibrary) {
    static LIB: OnceLock<(Biped, GaitFile, BipedLibrary)> = OnceLock::new();
    LIB.get_or_init(|| {
        let biped = Biped::builtin();
        let file = GaitFile::builtin();
        let (_, gaits) = file.gaits(&biped).unwrap();
        let cache = Cache::new(cache_dir());
        let lib = build(
            &biped,
            &file,
            &gaits,
            &BipedLibrarySettings::default(),
            Some(&cache),
        )
        .expect("the built-in library builds");
        (biped, file, lib)
    })
}

#[test]
fn fixed_points_are_exact_fixed_points_of_the_fitted_maps() {
    let (_, _, lib) = built();
    assert_eq!(lib.library.primitives.len(), 3);
    for p in &lib.library.primitives {
        for (i, m) in p.map.iter().enumerate() {
            let v: BigRational = m.eval(&p.fixed_point);
            assert_eq!(v, p.fixed_point[i], "{}: ρ̂(z*) ≠ z* exactly", p.name);
        }
        assert!(
            p.within_box.is_some() || p.within_ellipse.is_some(),
            "{}: a fitted map's basin must be confined to its sampled region",
            p.name
        );
    }
    for e in &lib.evidence {
        assert!(e.fit.residual_bound >= e.fit.heldout_max_residual);
        assert!(e.fit.fell == 0);
        assert!(e.force_sensitivity > 0.0 && e.force_sensitivity.is_finite());
        // the rational fixed point is the Newton one to 1e-12
        let p = lib
            .library
            .primitives
            .iter()
            .find(|p| p.name == e.name)
            .unwrap();
        for i in 0..2 {
            assert!((to_f64(&p.fixed_point[i]) - e.fixed_point_float[i]).abs() < 2e-12);
        }
    }
}

#[test]
fn the_fits_stay_within_their_residual_bound_at_fresh_points() {
    let (biped, file, lib) = built();
    let (_, gaits) = file.gaits(biped).unwrap();
    let opts = StepOptions::default();
    for (p, e) in lib.library.primitives.iter().zip(&lib.evidence) {
        let gait = gaits.iter().find(|g| g.name == p.name).unwrap();
        let w = e.region.half_width;
        let c = e.region.center;
        // points off the sampling grid (irrational fractions of the region's bounding box,
        // those inside the region)
        let mut worst = 0.0f64;
        let mut inside = 0;
        for k in 0..40 {
            let a = (k as f64 * 0.618_033_988_7).fract() * 2.0 - 1.0;
            let b = (k as f64 * 0.414_213_562_3 + 0.1).fract() * 2.0 - 1.0;
            let z = [c[0] + 0.95 * a * w[0], c[1] + 0.95 * b * w[1]];
            if !e.region.contains(z) {
                continue;
            }
            inside += 1;
            let truth = safeswitch::biped::gait::rho(biped, &gait.steps, z, &opts).unwrap();
            let zq: Vec<BigRational> = z
                .iter()
                .map(|&x| safeswitch::rational::exact_from_f64(x).unwrap())
                .collect();
            let fit: Vec<f64> = p.map.iter().map(|m| to_f64(&m.eval(&zq))).collect();
            worst = worst.max((fit[0] - truth[0]).hypot(fit[1] - truth[1]));
        }
        assert!(inside >= 12, "{}: only {inside} test points inside", p.name);
        assert!(
            worst <= e.fit.residual_bound,
            "{}: residual {worst:.3e} above the evidence bound {:.3e}",
            p.name,
            e.fit.residual_bound
        );
    }
}

#[test]
fn the_library_certifies_and_the_cache_reproduces_it() {
    let (biped, file, lib) = built();
    let c = recertified();
    // every switching signal: N̄0 = 0, N̄a = 1 (ADT with N̄a ≤ 1 admits them all)
    assert_eq!(
        (c.claims.n0, c.claims.na_num, c.claims.na_den),
        (0, 1, 1),
        "the every-stride target"
    );
    assert!(c.claims.force.is_some(), "the force class is stated");
    let body = lib.body(c);
    assert!(
        body["evidence"]["note"]
            .as_str()
            .unwrap()
            .starts_with("EMPIRICAL")
    );
    // A second build: the stride samples hit the cache; the force-experiment entries are
    // truncated first, so they must be ignored and recomputed, not trusted (one build checks
    // both; corrupt sample entries are refused at the cache level in tests/fit.rs).
    let (_, gaits) = file.gaits(biped).unwrap();
    let cache = Cache::new(cache_dir());
    let mut truncated = 0;
    for entry in std::fs::read_dir(cache_dir()).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read(&path).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&text).unwrap();
        // a force-experiment entry: its points are experiment indices [k, 0]
        let first = &v["samples"][0]["z"];
        if first[0].as_f64() == Some(0.0) && first[1].as_f64() == Some(0.0) {
            std::fs::write(&path, &text[..text.len() / 2]).unwrap();
            truncated += 1;
        }
    }
    assert!(truncated >= 3, "{truncated} force-experiment cache entries");
    let again = build(
        biped,
        file,
        &gaits,
        &BipedLibrarySettings::default(),
        Some(&cache),
    )
    .unwrap();
    assert!(again.evidence.iter().all(|e| e.samples_from_cache));
    assert_eq!(again.library, lib.library);
    assert_eq!(
        serde_json::to_value(&again.force).unwrap(),
        serde_json::to_value(&lib.force).unwrap(),
        "truncated force-experiment entries changed the force gains"
    );
    assert_eq!(
        again.certified.as_ref().unwrap().claims,
        lib.certified.as_ref().unwrap().claims
    );
}

#[test]
fn a_box_with_falls_is_refused() {
    let (biped, file, _) = built();
    let (_, gaits) = file.gaits(biped).unwrap();
    let settings = BipedLibrarySettings {
        half_width: [0.3, 0.9],
        per_axis: 5,
        ..BipedLibrarySettings::default()
    };
    let r = build(biped, file, &gaits[..1], &settings, None);
    let msg = r
        .err()
        .expect("a box reaching down to standstill must be refused");
    assert!(msg.contains("fell"), "{msg}");
}

/// The checked-in biped certificate verifies with the current kernel, and certifying the
/// built-in library again (from a cold cache) reproduces its body byte for byte.
#[test]
fn the_reference_biped_certificate_verifies_and_is_reproduced() {
    use base64::Engine;
    use safeswitch_kernel::envelope::{canonical_json, parse_public_key};
    use safeswitch_kernel::{Limits, verify::verify_envelope};
    let env = std::fs::read("certificates/biped3d.json").unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string("certificates/biped3d.pub").unwrap()).unwrap();
    let v =
        verify_envelope(&env, &key, &Limits::default()).expect("reference certificate verifies");
    assert_eq!(v.claims.names, ["G0", "G1", "G2"]);
    assert!(v.info.model["kind"].as_str().unwrap().contains("biped"));
    let (_, _, lib) = built();
    let c = recertified();
    let body = lib.body(c);
    let fresh = canonical_json(&body).unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&env).unwrap();
    let payload = base64::engine::general_purpose::STANDARD
        .decode(doc["payload"].as_str().unwrap())
        .unwrap();
    common::assert_reproduced(
        "the built-in biped library",
        &payload,
        &fresh,
        &v.claims,
        &c.claims,
    );
}

/// The region growth: the log starts with the accepted box, every accepted step leaves the
/// fit residual a larger share of δ unused than the one before, the last step says why it
/// stopped (or the steps ran out), the kept certification is the one `certify_library` gives,
/// and every basin lies inside its sampled region.
#[test]
fn the_region_growth_is_logged_monotone_and_confines_the_basins() {
    let (_, _, lib) = built();
    let g = &lib.growth;
    assert!(g[0].outcome.starts_with("accepted"), "{:?}", g[0]);
    let accepted: Vec<_> = g
        .iter()
        .filter(|s| s.outcome.starts_with("accepted"))
        .collect();
    for w in accepted.windows(2) {
        let left = |s: &safeswitch::biped::library::GrowthStep| {
            s.delta.unwrap() * (1.0 - s.residual_share.unwrap())
        };
        assert!(
            left(w[1]) > left(w[0]),
            "an accepted step lost margin: {w:?}"
        );
    }
    let last = g.last().unwrap();
    assert!(
        last.outcome.starts_with("stopped") || g.len() == lib.settings.growth_steps + 1,
        "{last:?}"
    );
    let kept = lib.certified.as_ref().expect("the build certifies");
    let again = recertified();
    assert_eq!(
        kept.claims, again.claims,
        "the kept certification is not reproducible"
    );
    for (b, e) in kept.basins.iter().zip(&lib.evidence) {
        let p = &b.certificate.lyapunov;
        let c = to_f64(&b.certificate.level);
        let pm = nalgebra::Matrix2::new(
            to_f64(&p[0][0]),
            to_f64(&p[0][1]),
            to_f64(&p[1][0]),
            to_f64(&p[1][1]),
        );
        // the extreme points of {xᵀPx ≤ c} in 64 directions stay inside the region
        let inv = pm.try_inverse().unwrap();
        for k in 0..64 {
            let t = std::f64::consts::TAU * k as f64 / 64.0;
            let d = nalgebra::Vector2::new(t.cos(), t.sin());
            // the point of the ellipse farthest along d: x = √c P⁻¹d / √(dᵀP⁻¹d)
            let x = inv * d * (c / (d.transpose() * inv * d)[(0, 0)]).sqrt();
            let z = [
                e.region.center[0] + x[0] * (1.0 - 1e-9),
                e.region.center[1] + x[1] * (1.0 - 1e-9),
            ];
            assert!(
                e.region.contains(z),
                "{}: basin leaves the region at {z:?}",
                e.name
            );
        }
    }
}

/// `simulate` recognises the built-in model in a certificate made with any `--lyapunov` mode
/// (it does not change the stride maps), and nothing else.
#[test]
fn the_builtin_model_is_recognised_under_every_lyapunov_mode_only() {
    use safeswitch::biped::library::{is_builtin_model, model_hash};
    let file = GaitFile::builtin();
    for m in ["common", "each", "equation", "auto"] {
        let s = BipedLibrarySettings {
            lyapunov: m.into(),
            ..BipedLibrarySettings::default()
        };
        assert!(is_builtin_model(&file, &model_hash(&file, &s)), "{m}");
    }
    let other = BipedLibrarySettings {
        per_axis: 11,
        ..BipedLibrarySettings::default()
    };
    assert!(!is_builtin_model(&file, &model_hash(&file, &other)));
    assert!(!is_builtin_model(&file, ""));
}

#[test]
fn certifying_the_biped_through_the_sampler_gives_the_built_in_claims() {
    // The built-in biped behind the sampler protocol (examples/biped_sampler.rs), certified by
    // the CLI from its own samples (the model hash names the sampler: no sample is shared).
    // Its basin searches start from the entries of this binary's cold build: an entry is found
    // only when the fitted map and fixed point are bit for bit the built-in ones, and the kernel
    // checks every loaded certificate again — so a hit is itself evidence that the sampled path
    // fits the same maps; any difference misses, searches afresh, and shows in the claims.
    let _ = built();
    let exe = common::biped_sampler_example();
    let dir = std::env::temp_dir().join(format!("safeswitch-biped-sampler-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("cache")).unwrap();
    let mut copied = 0;
    for entry in std::fs::read_dir(cache_dir()).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read(&path).unwrap_or_default();
        if String::from_utf8_lossy(&text).contains("\"safeswitch-basin-cache-1\"") {
            std::fs::write(dir.join("cache").join(path.file_name().unwrap()), &text).unwrap();
            copied += 1;
        }
    }
    assert!(copied > 0, "the build stored no basin searches");
    let out = dir.join("cert.json");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_safeswitch"))
        .args(["certify", "--sampler"])
        .arg(format!("'{}'", exe.display()))
        .args(["--library", "examples/biped-sampler.toml", "--out"])
        .arg(&out)
        .env("SAFESWITCH_CACHE", dir.join("cache"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let fresh = common::verify_out(&out);
    let basin_entries = std::fs::read_dir(dir.join("cache"))
        .unwrap()
        .filter(|e| {
            let text = std::fs::read(e.as_ref().unwrap().path()).unwrap_or_default();
            String::from_utf8_lossy(&text).contains("\"safeswitch-basin-cache-1\"")
        })
        .count();
    if common::same_simd_path() {
        // every basin search of every growth step was found: the sampled path fitted the
        // built-in maps bit for bit (a miss would have stored a new entry)
        assert_eq!(
            basin_entries, copied,
            "basin searches that missed the cache"
        );
    }
    let reference = common::verify_out(std::path::Path::new("certificates/biped3d.json"));
    if common::same_simd_path() {
        // the same samples, fits, SoS and bounds: the same exact numbers
        assert_eq!(fresh.names, reference.names);
        assert_eq!(fresh.levels, reference.levels, "basin levels");
        assert_eq!(
            (
                &fresh.decay,
                &fresh.kappa,
                &fresh.omega,
                &fresh.mu,
                &fresh.r_star,
                &fresh.epsilon,
                &fresh.delta
            ),
            (
                &reference.decay,
                &reference.kappa,
                &reference.omega,
                &reference.mu,
                &reference.r_star,
                &reference.epsilon,
                &reference.delta
            ),
            "λ, κ, ω, μ, r*, ε, δ"
        );
        assert_eq!(
            (fresh.n0, fresh.na_num, fresh.na_den),
            (reference.n0, reference.na_num, reference.na_den)
        );
    } else {
        common::claims_agree(&reference, &fresh).unwrap();
    }
    // the force class needs force profiles, which the protocol does not carry
    assert!(fresh.force.is_none() && reference.force.is_some());
    // the input probe (±5 N along x and y at z*) against the built-in force sensitivity S_p
    // (per N·s over 8 directions at 5 N): |Δρ|/|w| ≤ S_p·T, and not much below it
    let ours = common::payload(&out);
    let theirs = common::payload(std::path::Path::new("certificates/biped3d.json"));
    let num = |v: &serde_json::Value| v.as_str().unwrap().parse::<f64>().unwrap();
    for k in 0..3 {
        let e = &ours["evidence"]["primitives"][k];
        let g = &theirs["evidence"]["gaits"][k];
        assert_eq!(e["input_probes_fell"].as_u64(), Some(0), "{e}");
        let mine = num(&e["input_sensitivity"]);
        let builtin = num(&g["force_sensitivity"]) * num(&g["stride_time"]);
        assert!(
            mine <= builtin * 1.0001 && mine >= 0.5 * builtin,
            "{}: probe {mine:.4e} against the built-in S·T = {builtin:.4e}",
            g["name"]
        );
    }
}
