//! A validated stride of a built-in gait over a box, checked against float strides and the
//! reference certificate's fitted map:
//! `cargo run --release --example validated_stride -- <gait 0|1|2> <radius> [h_max] [tol] [dz0 dz1] [order] [taylor_jacobian 0|1] [theta_param 0|1] [centred_orders]`
//! (a box of that radius about z*p + dz; Taylor order 10 by default; taylor_jacobian 1: the
//! high-order Taylor Jacobian, ~3.5× slower and ~10× narrower at r = 1e-5; theta_param 1, the
//! default: integrate in the phase θ, 0: in time; centred_orders m > 0, with taylor_jacobian 1:
//! the Taylor Jacobian's orders 1..=m in the centred form, 3 in the README's rows).
use safeswitch::biped::{Biped, ConstantForce, GaitFile, StepOptions, stride};
use safeswitch::interval::biped::{RationalMap, ValidatedGait};
use safeswitch::interval::{FlowOptions, Interval};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| args.get(i).map_or(d, |s| s.parse().expect("a number"));
    let (gi, r) = (arg(1, 0.0) as usize, arg(2, 1e-5));
    let opts = FlowOptions {
        h_init: arg(3, 1.0 / 256.0),
        h_max: arg(3, 1.0 / 256.0),
        centre_tol: arg(4, 1e-10),
        ..FlowOptions::default()
    };
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped).expect("built-in gaits");
    let g = &gaits[gi];
    let mut vg = ValidatedGait::new(&biped, &g.steps).expect("yaw-invariant model");
    vg.taylor_order = arg(7, 10.0) as usize;
    vg.taylor_jacobian = arg(8, 0.0) != 0.0;
    vg.theta_param = arg(9, 1.0) != 0.0;
    vg.centred_orders = arg(10, 0.0) as usize;
    let zs = [
        g.fixed_point[0] + arg(5, 0.0),
        g.fixed_point[1] + arg(6, 0.0),
    ];
    let z = [Interval::centered(zs[0], r), Interval::centered(zs[1], r)];
    let t = Instant::now();
    let b = match vg.stride(z, &opts) {
        Ok(b) => b,
        Err(e) => {
            println!(
                "{}: FAILED after {:.1} s: {e}",
                g.name,
                t.elapsed().as_secs_f64()
            );
            std::process::exit(1);
        }
    };
    let el = t.elapsed().as_secs_f64();
    println!(
        "{} r = {r:e}: {el:.1} s, {} steps ({} of 4 crossings straddling), hull widths {:.3e} {:.3e}, err radii {:.3e} {:.3e}",
        g.name,
        b.steps,
        b.straddled,
        b.hull[0].width(),
        b.hull[1].width(),
        b.err[0].rad(),
        b.err[1].rad()
    );
    let mut inside = 0;
    let grid = b.grid(10);
    let n = grid.len();
    for zz in grid {
        let f = stride(
            &biped,
            &g.steps,
            zz,
            &ConstantForce::default(),
            &StepOptions::default(),
        )
        .expect("float stride");
        let e = b.at(zz);
        if e[0].contains(f.z[0]) && e[1].contains(f.z[1]) {
            inside += 1;
        }
    }
    println!("float strides inside the affine enclosure: {inside}/{n}");
    println!(
        "step durations: {:?} s, {:?} s (lengths in the integration variable: {:?}, {:?})",
        b.durations[0], b.durations[1], b.lengths[0], b.lengths[1]
    );
    let cert = std::path::Path::new("certificates/biped3d.json");
    if let Ok(text) = std::fs::read(cert) {
        use base64::Engine;
        let doc: serde_json::Value = serde_json::from_slice(&text).expect("json");
        let payload: serde_json::Value = serde_json::from_slice(
            &base64::engine::general_purpose::STANDARD
                .decode(doc["payload"].as_str().expect("payload"))
                .expect("base64"),
        )
        .expect("payload json");
        let map = RationalMap::from_json(&payload["primitives"][gi]["map"]).expect("map");
        let res = map.residual(&b).expect("residual");
        let p = map.at_point(zs).expect("the map at the box centre");
        let f = stride(
            &biped,
            &g.steps,
            zs,
            &ConstantForce::default(),
            &StepOptions::default(),
        )
        .expect("float stride");
        let float_res = (f.z[0] - p[0].mid()).hypot(f.z[1] - p[1].mid());
        println!(
            "residual of the certified map over the box: ≤ {:.3e} (at the centre ≥ {:.3e}); float residual at the centre {:.3e}",
            res.upper, res.lower, float_res
        );
    }
}
