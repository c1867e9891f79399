//! Issue 15 on the biped itself: validated enclosures of the restricted Poincaré map ρ_p
//! (impact, relabelling, event controller, correction, zero dynamics to the touchdown, twice;
//! `src/interval/biped.rs`) over small boxes of z — the degree-6 whole-stride Taylor models the
//! validated certificate rests on, committed in `tests/data/stride-cache` (each ~15 min to
//! integrate, which the README's runs measure; here they are loaded).
//!
//! * An enclosure contains the float model's strides from 100 points of its box (a 10 × 10
//!   grid, corners included), well inside.
//! * Negative control: the certificate's map for the gait has the stated proven residual on
//!   the box; the same map with one coefficient changed by 1e-4/|z*₀| (so that its value at z*
//!   moves by 1e-4) gets a proven residual *lower* bound above the correct map's upper bound.
//!
//! `mod validated_certificate`: the validated certificate (`certify --validated-region`) verified,
//! its `validated` section re-derived from committed enclosures, and tampered sections refused.

#[allow(dead_code)]
mod common;

use num_rational::BigRational;
use safeswitch::biped::{Biped, ConstantForce, GaitFile, StepOptions, stride};
use safeswitch::interval::Interval;
use safeswitch::interval::biped::RationalMap;
use std::path::Path;

/// Must-show 3 on the enclosures the validated certificate rests on: one of G0's committed
/// degree-6 whole-stride enclosures (a box of half-width 6·10⁻³, shrunk from the region
/// z*₀ ± 1.2·10⁻² by the cover's 2 × 2 tiling) contains the float strides from a 10 × 10 grid
/// of it (corners included), well inside, with the float step durations inside the enclosed
/// ones; and on that box a map with one coefficient moved by 10⁻⁴/|z*₀| gets a proven residual
/// above the certified map's bound. (The older affine-Lohner stride of sessions 9–11,
/// `ValidatedGait::stride`, ~50 s per box, is measured by `examples/validated_stride.rs`; the
/// certificate does not use it.)
#[test]
fn a_committed_enclosure_contains_the_float_strides_and_flags_a_wrong_fit() {
    use safeswitch::biped::validated::{cached_enclosure, read_settings, validated_gait};
    use safeswitch::fit::Cache;
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
    let g = &gaits[0];
    let payload = common::payload(Path::new("certificates/biped3d-validated.json"));
    let section = &payload["validated"];
    let s = read_settings(&section["settings"]).unwrap();
    assert_eq!(section["gaits"][0]["name"], g.name.as_str());
    let zb = |k: usize, i: usize| -> f64 {
        section["gaits"][0]["boxes"][0]["z"][k][i]
            .as_str()
            .unwrap()
            .parse()
            .unwrap()
    };
    let z = [
        Interval::new(zb(0, 0), zb(0, 1)),
        Interval::new(zb(1, 0), zb(1, 1)),
    ];
    assert!((z[0].rad() - 6e-3).abs() < 1e-9 && (z[1].rad() - 6e-3).abs() < 1e-9);
    let vg = validated_gait(&biped, g, &s).unwrap();
    let m = cached_enclosure(&vg, &s, z, &Cache::new("tests/data/stride-cache".into()))
        .expect("the committed enclosure of G0's first box");
    assert_eq!(m.z, z);
    let hull = m.hull();
    // measured: hull widths ~2.5e-3 (the image of a box 1.2e-2 wide under a contraction)
    assert!(
        hull[0].width() < 1e-2 && hull[1].width() < 1e-2,
        "hull {hull:?}"
    );
    let mut worst = 0.0f64;
    let n = 10;
    let mut corners = 0;
    for i in 0..n {
        for j in 0..n {
            let t = |k: usize, u: usize| {
                if u == n - 1 {
                    z[k].hi()
                } else {
                    z[k].lo() + (z[k].hi() - z[k].lo()) * u as f64 / (n - 1) as f64
                }
            };
            let zz = [t(0, i), t(1, j)];
            assert!(z[0].contains(zz[0]) && z[1].contains(zz[1]));
            if (i == 0 || i == n - 1) && (j == 0 || j == n - 1) {
                corners += 1;
            }
            let f = stride(
                &biped,
                &g.steps,
                zz,
                &ConstantForce::default(),
                &StepOptions::default(),
            )
            .unwrap();
            let e = m.at(zz);
            for c in 0..2 {
                assert!(
                    e[c].contains(f.z[c]) && hull[c].contains(f.z[c]),
                    "float stride from {zz:?}: component {c} = {} outside {:?}",
                    f.z[c],
                    e[c]
                );
                worst = worst.max((f.z[c] - e[c].mid()).abs() / e[c].rad());
            }
            for (k, d) in m.durations.iter().enumerate() {
                // the float event time's own error is ~1e-10 s
                assert!(
                    d.inflate(1e-8).contains(f.steps[k].duration),
                    "step {k} duration {} outside {d:?}",
                    f.steps[k].duration
                );
            }
        }
    }
    assert_eq!(corners, 4);
    // the float strides are well inside, not at the edge by luck
    assert!(worst < 0.5, "worst |float − centre| / radius = {worst}");

    // the certificate's map of G0 on this box, and one coefficient wrong: the linear z0 term
    let map = RationalMap::from_json(&payload["primitives"][0]["map"]).unwrap();
    let right = map.residual_models(&m).unwrap();
    let stated: f64 = section["gaits"][0]["boxes"][0]["bound"]
        .as_str()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(
        right.upper, stated,
        "the recomputed box bound is the stated one"
    );
    let mut wrong = map.clone();
    let delta = BigRational::from_float(1e-4 / g.fixed_point[0].abs()).unwrap();
    let term = wrong.terms[0]
        .iter_mut()
        .find(|(_, e)| *e == [1, 0])
        .expect("a linear term");
    term.0 += delta;
    let bad = wrong.residual_models(&m).unwrap();
    assert!(
        bad.lower > right.upper && bad.lower > 5e-5,
        "wrong coefficient: proven residual ≥ {} vs correct ≤ {}",
        bad.lower,
        right.upper
    );
}

/// What the two certificate modules share: opening a committed certificate, the committed
/// stride cache, a silent progress sink, rationals, and "recheck refuses this edit".
mod signed {
    use safeswitch::biped::validated::{Source, recheck};
    use safeswitch::fit::Cache;
    use serde_json::Value;

    pub const CACHE: &str = "tests/data/stride-cache";

    pub struct Quiet;
    impl safeswitch::jobs::Progress for Quiet {
        fn line(&self, _: &str) {}
    }

    /// The payload of the committed certificate `cert`, opened with its public key `key`.
    pub fn open(cert: &str, key: &str) -> Value {
        let bytes = std::fs::read(cert).unwrap();
        let key = safeswitch::cert::envelope::read_public_key(std::path::Path::new(key)).unwrap();
        safeswitch_kernel::envelope::open_envelope(&bytes, &key).unwrap()
    }

    pub fn cache() -> Cache {
        Cache::new(CACHE.into())
    }

    pub fn q(s: &Value) -> num_rational::BigRational {
        safeswitch::rational::parse_rational(s.as_str().unwrap()).unwrap()
    }

    /// `recheck` (cache only) on `body` changed by `edit` must fail with a message containing
    /// `why`.
    pub fn refused(mut body: Value, edit: impl Fn(&mut Value), why: &str) {
        edit(&mut body);
        let c = cache();
        let e = recheck(&body, Source::CacheOnly(&c), &|_| {}).unwrap_err();
        assert!(e.contains(why), "expected {why:?} in: {e}");
    }
}

/// The validated certificate (`certificates/biped3d-validated.json`, `certify --gaits G0,G1
/// --validated-region 1.2e-2`): the kernel accepts it with the validated residual spent in its
/// force budget, and `verify --recheck-residual` re-derives the `validated` section — here from
/// the committed enclosures (`tests/data/stride-cache`, cache only: the integration itself is
/// ~20 min per box, which the README's run measures) — and refuses every tampered section.
mod validated_certificate {
    use safeswitch::biped::validated::{LABEL, Source, recheck};
    use safeswitch::jobs::{self, verify::VerifyOptions};
    use serde_json::{Value, json};
    use std::process::Command;
    use std::sync::Mutex;

    use super::signed::{CACHE, Quiet, cache, q};

    const CERT: &str = "certificates/biped3d-validated.json";
    const PUB: &str = "certificates/biped3d-validated.pub";

    fn body() -> Value {
        super::signed::open(CERT, PUB)
    }

    #[test]
    fn the_kernel_accepts_the_validated_certificate_and_the_statement_says_where_e_comes_from() {
        let r = jobs::verify::verify(
            &VerifyOptions {
                cert: CERT.into(),
                pubkey: Some(PUB.into()),
                ..Default::default()
            },
            &Quiet,
        )
        .unwrap();
        assert_eq!(r.claims.names, ["G0", "G1"]);
        let b = body();
        let v = &b["validated"];
        assert_eq!(v["label"], LABEL);
        // the force budget spends the validated bound, with no separate shift (the bound is
        // against the certified maps themselves), and the kernel checked e + h + β(F̄) ≤ δ
        let f = r.claims.force.as_ref().expect("a force class");
        assert!(q(&json!(f.residual)) >= q(&v["bound"]));
        assert_eq!(f.shift, "0");
        assert!(f.bound_newtons > 0.0);
        assert!(
            r.statement.contains("e from validated numerics"),
            "{}",
            r.statement
        );
        assert_eq!(r.validated_bound.as_deref(), v["bound"].as_str());
        assert!(r.to_string().contains("verify --recheck-residual"));
        // the bound is far below the empirical e_p of the built-in certificate's fits, and every
        // box bound is at most it
        let e = safeswitch::rational::to_f64(&q(&v["bound"]));
        assert!(e > 0.0 && e < 2e-4, "e^valid {e}");
        for g in v["gaits"].as_array().unwrap() {
            assert_eq!(g["boxes"].as_array().unwrap().len(), 4);
        }
    }

    #[test]
    fn the_section_rechecks_from_the_committed_enclosures() {
        let c = cache();
        let lines = Mutex::new(Vec::<String>::new());
        let log = |l: &str| lines.lock().unwrap().push(l.to_string());
        let r = recheck(&body(), Source::CacheOnly(&c), &log).unwrap();
        assert_eq!(r.gaits.len(), 2);
        let b = body();
        for (g, s) in r
            .gaits
            .iter()
            .zip(b["validated"]["gaits"].as_array().unwrap())
        {
            assert_eq!(g.boxes, 4);
            assert_eq!(g.from_cache, 4);
            // the residual is recomputed from the enclosures exactly as certify computed it
            let stated: f64 = s["bound"].as_str().unwrap().parse().unwrap();
            assert_eq!(g.recomputed, stated, "{}", g.name);
            assert_eq!(g.stated, stated);
        }
        assert_eq!(lines.into_inner().unwrap().len(), 8, "one line per box");
    }

    /// `recheck` on the body changed by `edit` must fail with a message containing `why`.
    fn refused(edit: impl Fn(&mut Value), why: &str) {
        super::signed::refused(body(), edit, why)
    }

    #[test]
    fn a_tampered_section_is_refused_naming_what_is_wrong() {
        // a box dropped: the rest no longer tile the region
        refused(
            |b| {
                b["validated"]["gaits"][0]["boxes"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            },
            "do not tile",
        );
        // the region claimed larger than the boxes cover
        refused(
            |b| {
                let hi = &mut b["validated"]["gaits"][1]["region"][0][1];
                let x: f64 = hi.as_str().unwrap().parse().unwrap();
                *hi = json!(format!("{}", x + 1e-3));
            },
            "do not tile",
        );
        // a basin level larger than fits inside the validated region
        refused(
            |b| b["primitives"][0]["level"] = json!("1/1000"),
            "is not inside the validated region",
        );
        // the section's bound lowered below the boxes' bounds
        refused(
            |b| b["validated"]["bound"] = json!("1/1000000000"),
            "exceeds the section's bound",
        );
        // every stated bound lowered consistently: the recomputation catches the lie
        refused(
            |b| {
                let v = &mut b["validated"];
                v["bound"] = json!("1/100000000");
                for g in v["gaits"].as_array_mut().unwrap() {
                    for x in g["boxes"].as_array_mut().unwrap() {
                        x["bound"] = json!("1e-9");
                    }
                }
            },
            "the recomputed bound",
        );
        // the force budget spending less than the bound
        refused(
            |b| b["disturbance"]["force"]["residual"] = json!("1/1000000000"),
            "spends e",
        );
        // enclosures of other true maps
        refused(
            |b| b["validated"]["model_sha256"] = json!("00"),
            "not the built-in biped's",
        );
        refused(|b| b["validated"]["label"] = json!("proved"), "label");
        // the settings changed: the enclosures are of other boxes' integration (not in the cache)
        refused(
            |b| b["validated"]["settings"]["centre_tol"] = json!("1e-10"),
            "no enclosure of the box",
        );
        // no section at all
        refused(
            |b| {
                b.as_object_mut().unwrap().remove("validated");
            },
            "no validated section",
        );
    }

    #[test]
    fn a_wrong_fit_is_flagged_by_the_recomputed_residual() {
        // the negative control of issue 15 at the certificate's level: move the constant term of
        // G0's first component by 10⁻⁴ (the stated bounds unchanged): the residual recomputed from
        // the true map's enclosures exceeds the section's bound
        refused(
            |b| {
                let terms = b["primitives"][0]["map"][0].as_array_mut().unwrap();
                let t = terms
                    .iter_mut()
                    .find(|t| t["e"] == json!([0, 0]))
                    .expect("a constant term");
                let c = q(&t["c"]) + num_rational::BigRational::new(1.into(), 10_000.into());
                t["c"] = json!(c.to_string());
            },
            "the recomputed bound",
        );
    }

    #[test]
    fn the_cli_rechecks_and_fails_without_the_enclosures() {
        let bin = env!("CARGO_BIN_EXE_safeswitch");
        let recheck = |cache: &std::path::Path| {
            Command::new(bin)
                .args([
                    "verify",
                    "--cert",
                    CERT,
                    "--pubkey",
                    PUB,
                    "--recheck-residual",
                ])
                .arg("--stride-cache")
                .arg(cache)
                .arg("--cache-only")
                .output()
                .unwrap()
        };
        let o = recheck(std::path::Path::new(CACHE));
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{out}\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(out.contains("RECHECKED the validated residual"), "{out}");
        assert!(out.contains("G0: 4 boxes tile the region"), "{out}");
        let empty = std::env::temp_dir().join(format!("safeswitch-empty-{}", std::process::id()));
        std::fs::create_dir_all(&empty).unwrap();
        let o = recheck(&empty);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(
            err.contains("RECHECK FAILED") && err.contains("no enclosure of the box"),
            "{err}"
        );
        // a certificate without the section: --recheck-residual says so and fails
        let o = Command::new(bin)
            .args([
                "verify",
                "--cert",
                "certificates/biped3d.json",
                "--pubkey",
                "certificates/biped3d.pub",
                "--recheck-residual",
            ])
            .output()
            .unwrap();
        assert!(!o.status.success());
        assert!(String::from_utf8_lossy(&o.stderr).contains("no validated section"));
        std::fs::remove_dir_all(&empty).ok();
    }

    #[test]
    fn bad_gait_names_and_widths_are_refused_before_any_sampling() {
        let bin = env!("CARGO_BIN_EXE_safeswitch");
        let out = std::env::temp_dir().join(format!("safeswitch-bad-{}.json", std::process::id()));
        for (args, why) in [
            (vec!["--gaits", "G0,G9"], "no built-in gait \"G9\""),
            (vec!["--gaits", "G1,G1"], "\"G1\" named twice"),
            (vec!["--validated-region", "0"], "a half-width in (0, 0.05]"),
            (
                vec!["--validated-region", "-1e-2"],
                "a half-width in (0, 0.05]",
            ),
            (
                vec!["--validated-region", "NaN"],
                "a half-width in (0, 0.05]",
            ),
            (
                vec!["--validated-region", "0.2"],
                "a half-width in (0, 0.05]",
            ),
            (
                vec!["--validated-region", "1.2e-2", "--validated-force", "-1e-4"],
                "a force bound in (0, 10] N",
            ),
            (
                vec!["--validated-region", "1.2e-2", "--validated-force", "NaN"],
                "a force bound in (0, 10] N",
            ),
            (vec!["--validated-force", "1e-4"], "--validated-region"),
        ] {
            let o = Command::new(bin)
                .arg("certify")
                .args(&args)
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(!o.status.success(), "{args:?}");
            assert!(err.contains(why), "{args:?}: {err}");
            assert!(!out.exists(), "nothing written for {args:?}");
        }
    }
}

/// The fully validated certificate (`certificates/biped3d-validated-force.json`, `certify
/// --gaits G0,G1 --validated-region 1.2e-2 --validated-force 1e-4`): the two gaits on the same
/// regions and boxes as above (the same samples, fits and force-free enclosures), each box also
/// enclosed under every horizontal pelvis force history |F(t)| ≤ F̄ (the differential
/// inclusion), and the force budget's e + g1·F̄ the validated forced bound — no sampled link.
/// Rechecked from the committed enclosures (cache only); tampered force parts refused; the
/// forced enclosures hold the float strides under constant forces of F̄.
mod validated_force_certificate {
    use safeswitch::biped::validated::{
        Source, cached_enclosure, read_settings, recheck, validated_gait,
    };
    use safeswitch::biped::{Biped, ConstantForce, GaitFile, StepOptions, stride};
    use safeswitch::interval::Interval;
    use safeswitch::jobs::{self, verify::VerifyOptions};
    use serde_json::{Value, json};

    use super::signed::{Quiet, cache, q};

    const CERT: &str = "certificates/biped3d-validated-force.json";
    const PUB: &str = "certificates/biped3d-validated-force.pub";

    fn body() -> Value {
        super::signed::open(CERT, PUB)
    }

    #[test]
    fn the_kernel_accepts_it_and_the_budget_spends_the_validated_forced_bound() {
        let r = jobs::verify::verify(
            &VerifyOptions {
                cert: CERT.into(),
                pubkey: Some(PUB.into()),
                ..Default::default()
            },
            &Quiet,
        )
        .unwrap();
        assert_eq!(r.claims.names, ["G0", "G1"]);
        let b = body();
        let v = &b["validated"];
        let f = &b["disturbance"]["force"];
        // e = the force-free bound, h = g2 = 0, F̄ ≤ the enclosures' force bound, and
        // e + g1·F̄ ≥ the forced bound (the kernel checked e + g1·F̄ ≤ δ)
        assert_eq!(q(&f["residual"]), q(&v["bound"]));
        assert_eq!(f["shift"], "0");
        assert_eq!(f["gain2"], "0");
        let fbar = q(&f["bound"]);
        let enclosed: f64 = v["force"]["force_bound"].as_str().unwrap().parse().unwrap();
        assert!(fbar <= num_rational::BigRational::from_float(enclosed).unwrap());
        assert!(fbar > num_rational::BigRational::from_integer(0.into()));
        assert!(q(&f["residual"]) + q(&f["gain"]) * &fbar >= q(&v["force"]["bound"]));
        assert!(
            q(&v["force"]["bound"]) > q(&v["bound"]),
            "a force widens the enclosures"
        );
        assert!(
            r.statement.contains("every force history at once"),
            "{}",
            r.statement
        );
        assert!(
            b["evidence"]["force_class"]["chain"]
                .as_str()
                .unwrap()
                .contains("the measured gains under `force` are not used")
        );
    }

    #[test]
    fn both_parts_recheck_from_the_committed_enclosures() {
        let c = cache();
        let r = recheck(&body(), Source::CacheOnly(&c), &|_| {}).unwrap();
        let b = body();
        let fr = r.force.as_ref().expect("the forced part rechecked");
        for (part, stated) in [
            (&r.gaits, &b["validated"]["gaits"]),
            (&fr.gaits, &b["validated"]["force"]["gaits"]),
        ] {
            assert_eq!(part.len(), 2);
            for (g, s) in part.iter().zip(stated.as_array().unwrap()) {
                assert_eq!((g.boxes, g.from_cache), (4, 4));
                let stated: f64 = s["bound"].as_str().unwrap().parse().unwrap();
                assert_eq!(g.recomputed, stated, "{}", g.name);
            }
        }
    }

    fn refused(edit: impl Fn(&mut Value), why: &str) {
        super::signed::refused(body(), edit, why)
    }

    #[test]
    fn a_tampered_force_part_is_refused() {
        // the budget claims a larger force than the enclosures hold for
        refused(
            |b| b["disturbance"]["force"]["bound"] = json!("1/1000"),
            "more than the",
        );
        // the budget's gain lowered: e + g1·F̄ below the forced bound
        refused(
            |b| b["disturbance"]["force"]["gain"] = json!("1/1000000"),
            "less than the validated forced bound",
        );
        // the forced bound lowered below its boxes'
        refused(
            |b| b["validated"]["force"]["bound"] = json!("1/1000000000"),
            "exceeds the section's bound",
        );
        // a forced box dropped
        refused(
            |b| {
                b["validated"]["force"]["gaits"][0]["boxes"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            },
            "do not tile",
        );
        // the enclosures claimed for a larger force: there are none for it
        refused(
            |b| b["validated"]["force"]["force_bound"] = json!("2e-4"),
            "no enclosure of the box",
        );
        // every forced bound lowered consistently: the recomputation catches it
        refused(
            |b| {
                let v = &mut b["validated"]["force"];
                v["bound"] = json!("1/100000000");
                for g in v["gaits"].as_array_mut().unwrap() {
                    for x in g["boxes"].as_array_mut().unwrap() {
                        x["bound"] = json!("1e-9");
                    }
                }
                b["disturbance"]["force"]["gain"] = json!("1");
            },
            "the recomputed bound",
        );
    }

    /// A forced enclosure holds the float strides from a 5 × 5 grid of its box under constant
    /// pelvis forces of magnitude F̄ in 8 directions (and none), and is wider than the
    /// force-free enclosure of the same box.
    #[test]
    fn a_forced_enclosure_holds_the_float_strides_under_the_force() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let g = &gaits[0];
        let b = body();
        let v = &b["validated"];
        let s = read_settings(&v["settings"]).unwrap();
        let f: f64 = v["force"]["force_bound"].as_str().unwrap().parse().unwrap();
        let sf = safeswitch::biped::validated::ValidatedSettings {
            force_bound: f,
            ..s.clone()
        };
        let zb = |k: usize, i: usize| -> f64 {
            v["force"]["gaits"][0]["boxes"][2]["z"][k][i]
                .as_str()
                .unwrap()
                .parse()
                .unwrap()
        };
        let z = [
            Interval::new(zb(0, 0), zb(0, 1)),
            Interval::new(zb(1, 0), zb(1, 1)),
        ];
        let cache = cache();
        let forced = cached_enclosure(&validated_gait(&biped, g, &sf).unwrap(), &sf, z, &cache)
            .expect("the committed forced enclosure");
        let free = cached_enclosure(&validated_gait(&biped, g, &s).unwrap(), &s, z, &cache)
            .expect("the committed force-free enclosure");
        let n = 5;
        let at = |k: usize, i: usize| z[k].lo() + (i as f64 / (n - 1) as f64) * z[k].width();
        for i in 0..n {
            for j in 0..n {
                let p = [at(0, i), at(1, j)];
                let e = forced.at(p);
                let e0 = free.at(p);
                for k in 0..=8 {
                    let a = std::f64::consts::FRAC_PI_4 * k as f64;
                    let m = if k == 8 { 0.0 } else { f };
                    let x = stride(
                        &biped,
                        &g.steps,
                        p,
                        &ConstantForce([m * a.cos(), m * a.sin()]),
                        &StepOptions::default(),
                    )
                    .unwrap()
                    .z;
                    for c in 0..2 {
                        assert!(
                            e[c].contains(x[c]),
                            "{p:?}, force {k}: component {c} = {} outside {:?}",
                            x[c],
                            e[c]
                        );
                    }
                }
                for c in 0..2 {
                    assert!(e[c].width() > e0[c].width(), "{p:?} component {c}");
                }
            }
        }
    }
}
