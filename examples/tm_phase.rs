//! The first step's phase A of a built-in gait over a box, with the Taylor-model set of
//! degree K against the affine Lohner set (proofs/validated-numerics.md §10):
//! `cargo run --release --example tm_phase -- <gait 0|1|2> <radius> <length> [K 1..8] [h_max] [tol] [skip_affine 0|1] [taylor_jacobian 0|1] [centred_orders] [model_orders]`
//! (the last two as in `validated_stride`, default `1 3`: they set the Jacobian of both sets'
//! error parts; model_orders: the time orders computed on the models, the rest as intervals over
//! the hull, 0 = all)
//! prints, for each set, the steps, the run time and the widest pointwise enclosure of
//! (q̇1, q̇2) after `length` radians of θ (the width that a residual bound pays for).
use safeswitch::biped::{Biped, GaitFile};
use safeswitch::interval::biped::ValidatedGait;
use safeswitch::interval::linalg::IMatrix;
use safeswitch::interval::tm_flow::TmSet;
use safeswitch::interval::{FlowOptions, Interval};
use std::time::Instant;

fn widest<const K: usize>(set: &TmSet<K>) -> f64 {
    let mut w: f64 = 0.0;
    for a in [-1.0, 0.0, 1.0] {
        for b in [-1.0, 0.0, 1.0] {
            let e = set.at([a, b]);
            w = w.max(e[1].width()).max(e[2].width());
        }
    }
    w
}

fn run<const K: usize>(
    vg: &ValidatedGait,
    z: [Interval; 2],
    len: f64,
    opts: &FlowOptions,
    mo: usize,
) {
    let t = Instant::now();
    match vg.first_phase_models::<K>(z, len, opts, mo) {
        Ok((set, steps)) => println!(
            "Taylor models K = {K}: {steps} steps, {:.1} s, widest pointwise (q̇1, q̇2) width {:.3e}, error-part radii {:.2e} {:.2e}",
            t.elapsed().as_secs_f64(),
            widest(&set),
            set.r[1].rad(),
            set.r[2].rad()
        ),
        Err(e) => println!(
            "Taylor models K = {K}: FAILED after {:.1} s: {e}",
            t.elapsed().as_secs_f64()
        ),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| args.get(i).map_or(d, |s| s.parse().expect("a number"));
    let (gi, r, len) = (arg(1, 0.0) as usize, arg(2, 1e-3), arg(3, 0.125));
    let k = arg(4, 4.0) as usize;
    let opts = FlowOptions {
        h_init: arg(5, 1.0 / 256.0),
        h_max: arg(5, 1.0 / 256.0),
        centre_tol: arg(6, 1e-10),
        ..FlowOptions::default()
    };
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped).expect("built-in gaits");
    let g = &gaits[gi];
    let mut vg = ValidatedGait::new(&biped, &g.steps).expect("yaw-invariant model");
    vg.taylor_jacobian = arg(8, 1.0) != 0.0;
    vg.centred_orders = arg(9, 3.0) as usize;
    let zs = g.fixed_point;
    let z = [Interval::centered(zs[0], r), Interval::centered(zs[1], r)];
    let mo = arg(10, 0.0) as usize;
    println!(
        "{} z* ± {r:e}, phase A of step 1 over {len} rad (time orders on models: {})",
        g.name,
        if mo == 0 {
            "all".to_string()
        } else {
            mo.to_string()
        }
    );
    match k {
        1 => run::<1>(&vg, z, len, &opts, mo),
        2 => run::<2>(&vg, z, len, &opts, mo),
        3 => run::<3>(&vg, z, len, &opts, mo),
        4 => run::<4>(&vg, z, len, &opts, mo),
        5 => run::<5>(&vg, z, len, &opts, mo),
        6 => run::<6>(&vg, z, len, &opts, mo),
        _ => panic!("K in 1..=6"),
    }
    if arg(7, 0.0) == 0.0 {
        let t = Instant::now();
        match vg.first_phase_affine(z, len, &opts) {
            Ok(set) => {
                let e = IMatrix::from_f64(&set.basis).mul_vec(&set.r);
                println!(
                    "affine Lohner: {:.1} s, pointwise (q̇1, q̇2) width {:.3e}",
                    t.elapsed().as_secs_f64(),
                    e[1].width().max(e[2].width())
                );
            }
            Err(e) => println!(
                "affine Lohner: FAILED after {:.1} s: {e}",
                t.elapsed().as_secs_f64()
            ),
        }
    }
}
