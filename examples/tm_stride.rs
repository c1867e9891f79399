//! The whole stride of a built-in gait over a box on degree-K Taylor-model sets
//! (proofs/validated-numerics.md §11), checked against the float model's strides:
//! `cargo run --release --example tm_stride -- <gait 0|1|2> <radius> [K 5|6] [h_max] [tol] [taylor_jacobian 0|1] [centred_orders] [grid n]`
//! prints the run time, the steps, the touchdown ranges, the widest pointwise enclosure of
//! ρ_p and the hull, whether the enclosure contains the float strides from an n × n grid
//! of the box (corners included; default n = 10), and the proven residual of the reference
//! certificate's map for the gait over the box (`RationalMap::residual_models`) against the
//! certificate's empirical e_p, and of the same map with its linear z₀ coefficient moved so
//! that its value at z* moves by 10⁻⁴ (a wrong fit the bound must flag).
//!
//! With a 9th argument `w > 0` it instead covers the region z* ± w with boxes of radius ≤ r
//! (`biped::validated::cover_gait`, the cover `certify --validated-region` runs, K = 6 only: split down to
//! r/8 where the bound exceeds the target, the 10th argument, default the certificate's
//! empirical e_p) and prints each box's proven residual and the cover's bound `e_p^valid`:
//! `… <gait> <r> <K> <h_max> <tol> <taylor_jacobian> <centred> 0 <w> [target]`.
//! Each box's enclosure is cached (`$SAFESWITCH_CACHE`, else `.safeswitch-cache/`), so an
//! interrupted or extended cover resumes: `interval::biped::stride_cache`.
use num_rational::BigRational;
use safeswitch::biped::validated::{ValidatedSettings, cover_gait};
use safeswitch::biped::{Biped, ConstantForce, GaitFile, StepOptions, stride};
use safeswitch::interval::biped::{ModelStride, RationalMap, ValidatedGait};
use safeswitch::interval::tm::Tm;
use safeswitch::interval::{FlowOptions, Interval};
use std::time::Instant;

fn report<const K: usize>(
    vg: &ValidatedGait,
    z: [Interval; 2],
    opts: &FlowOptions,
    n: usize,
    check: &dyn Fn([f64; 2], [f64; 2]) -> [f64; 2],
    map: Option<&(RationalMap, f64)>,
) {
    let t = Instant::now();
    let mut trace = |at: &str, x: &[Tm<K>]| {
        let rem = x[1].rem.width().max(x[2].rem.width());
        let range = x[1].bound().width().max(x[2].bound().width());
        println!(
            "  {at} ({:.1} s): (q̇1, q̇2) remainders ≤ {rem:.3e}, ranges ≤ {range:.3e}",
            t.elapsed().as_secs_f64()
        );
    };
    let s: ModelStride<K> = match vg.stride_models_traced::<K>(z, opts, &mut trace) {
        Ok(s) => s,
        Err(e) => {
            println!(
                "K = {K}: FAILED after {:.1} s: {e}",
                t.elapsed().as_secs_f64()
            );
            return;
        }
    };
    let secs = t.elapsed().as_secs_f64();
    let hull = s.hull();
    println!(
        "K = {K}: {} steps, {secs:.1} s; touchdowns θ ∈ {} / {}; durations {} / {} s",
        s.steps, s.touchdowns[0], s.touchdowns[1], s.durations[0], s.durations[1]
    );
    println!(
        "hull widths {:.3e} {:.3e}; remainders {:.3e} {:.3e}",
        hull[0].width(),
        hull[1].width(),
        s.out[0].rem.width(),
        s.out[1].rem.width()
    );
    let at = |k: usize, i: usize| z[k].lo() + (i as f64 / (n - 1) as f64) * z[k].width();
    let (mut widest, mut worst, mut missed) = (0.0f64, 0.0f64, 0);
    for i in 0..n {
        for j in 0..n {
            let p = [at(0, i), at(1, j)];
            let e = s.at(p);
            // with a force bound: constant forces of magnitude F̄ in 8 directions (the
            // enclosure holds every history), and none
            let forces: Vec<[f64; 2]> = if vg.force_bound > 0.0 {
                (0..=8)
                    .map(|k| {
                        let a = std::f64::consts::FRAC_PI_4 * k as f64;
                        let m = if k == 8 { 0.0 } else { vg.force_bound };
                        [m * a.cos(), m * a.sin()]
                    })
                    .collect()
            } else {
                vec![[0.0, 0.0]]
            };
            for force in forces {
                let f = check(p, force);
                for c in 0..2 {
                    widest = widest.max(e[c].width());
                    if e[c].contains(f[c]) {
                        worst = worst.max((f[c] - e[c].mid()).abs() / e[c].rad());
                    } else {
                        missed += 1;
                        println!(
                            "  float stride at {p:?} (force {force:?}): component {c} = {} outside {}",
                            f[c], e[c]
                        );
                    }
                }
            }
        }
    }
    println!(
        "{n}×{n} float strides: {missed} outside; widest pointwise enclosure {widest:.3e}; \
         largest |float − mid| / rad {worst:.3}"
    );
    if let Some((map, ep)) = map {
        let right = map.residual_models(&s).expect("residual");
        let mut wrong = map.clone();
        let zs0 = z[0].mid();
        let delta = BigRational::from_float(1e-4 / zs0.abs()).expect("finite");
        if let Some(t) = wrong.terms[0].iter_mut().find(|(_, e)| *e == [1, 0]) {
            t.0 += delta;
        }
        let bad = wrong.residual_models(&s).expect("residual");
        println!(
            "certified map: proven residual over the box ≤ {:.3e} (empirical e_p {ep:.3e}, ratio {:.3e}); \
             with a wrong coefficient (10⁻⁴ at z*): ≥ {:.3e} at the centre",
            right.upper,
            right.upper / ep,
            bad.lower
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| args.get(i).map_or(d, |s| s.parse().expect("a number"));
    let (gi, r) = (arg(1, 0.0) as usize, arg(2, 1e-3));
    let k = arg(3, 5.0) as usize;
    let opts = FlowOptions {
        h_init: arg(4, 1.0 / 256.0),
        h_max: arg(4, 1.0 / 256.0),
        centre_tol: arg(5, 1e-10),
        ..FlowOptions::default()
    };
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped).expect("built-in gaits");
    let g = &gaits[gi];
    let mut vg = ValidatedGait::new(&biped, &g.steps).expect("yaw-invariant model");
    vg.taylor_jacobian = arg(6, 1.0) != 0.0;
    vg.centred_orders = arg(7, 3.0) as usize;
    let n = arg(8, 10.0) as usize;
    let zs = g.fixed_point;
    let z = [Interval::centered(zs[0], r), Interval::centered(zs[1], r)];
    println!("{} z* ± {r:e}, the whole stride on Taylor models", g.name);
    // `SAFESWITCH_FORCE_BOUND=F` (N): enclose every horizontal pelvis force |F(t)| ≤ F
    // (`ValidatedGait::force_bound`); `SAFESWITCH_MAP_CERT`: the certificate whose map is
    // compared (default certificates/biped3d.json)
    if let Ok(f) = std::env::var("SAFESWITCH_FORCE_BOUND") {
        vg.force_bound = f
            .parse()
            .expect("SAFESWITCH_FORCE_BOUND: a number of newtons");
        println!(
            "every horizontal pelvis force |F(t)| ≤ {} N",
            vg.force_bound
        );
    }
    let cert = std::env::var("SAFESWITCH_MAP_CERT")
        .unwrap_or_else(|_| "certificates/biped3d.json".to_string());
    let map = std::fs::read(&cert).ok().map(|text| {
        use base64::Engine;
        let doc: serde_json::Value = serde_json::from_slice(&text).expect("json");
        let payload: serde_json::Value = serde_json::from_slice(
            &base64::engine::general_purpose::STANDARD
                .decode(doc["payload"].as_str().expect("payload"))
                .expect("base64"),
        )
        .expect("payload json");
        let map = RationalMap::from_json(&payload["primitives"][gi]["map"]).expect("map");
        let ep: f64 = payload["evidence"]["gaits"][gi]["fit"]["residual_bound"]
            .as_str()
            .expect("e_p")
            .parse()
            .expect("a number");
        (map, ep)
    });
    let check = |p: [f64; 2], force: [f64; 2]| {
        stride(
            &biped,
            &g.steps,
            p,
            &ConstantForce(force),
            &StepOptions::default(),
        )
        .expect("a float stride")
        .z
    };
    let w = arg(9, 0.0);
    if w > 0.0 {
        let (map, ep) = map
            .as_ref()
            .expect("certificates/biped3d.json for the fitted map");
        // the library's cover (what `certify --validated-region` runs), with this command's
        // integration settings; each box's enclosure is cached (`$SAFESWITCH_CACHE` or
        // `.safeswitch-cache/`): a cover interrupted or extended later resumes where it stopped
        let vs = ValidatedSettings {
            half_width: [w, w],
            radius: r,
            min_radius: r / 8.0,
            degree: k,
            h_max: opts.h_max,
            centre_tol: opts.centre_tol,
            taylor_jacobian: vg.taylor_jacobian,
            centred_orders: vg.centred_orders,
            force_bound: vg.force_bound,
        };
        let cache = safeswitch::fit::Cache::new(safeswitch::fit::Cache::default_dir());
        let target = arg(10, *ep);
        let t = Instant::now();
        match cover_gait(&biped, g, map, &vs, target, Some(&cache), &|l| {
            println!("{l}")
        }) {
            Ok(c) => println!(
                "cover of z* ± {w:e} (target {target:e}): {} boxes accepted ({} integrated, {} from the cache), {:.1} s; \
                 e_p^valid = {:e} (empirical e_p {ep:.3e})",
                c.boxes.len(),
                c.integrated,
                c.from_cache,
                t.elapsed().as_secs_f64(),
                c.bound
            ),
            Err(e) => println!("cover FAILED after {:.1} s: {e}", t.elapsed().as_secs_f64()),
        }
        return;
    }
    // K = 5 and 6 only: every degree is a whole stride monomorphised into this example, which
    // `cargo test` builds (sessions 10–11 measured K = 3, 4 with K up to 6 here)
    match k {
        5 => report::<5>(&vg, z, &opts, n, &check, map.as_ref()),
        6 => report::<6>(&vg, z, &opts, n, &check, map.as_ref()),
        _ => panic!("K is 5 or 6"),
    }
}
