//! `safeswitch`: certify safe switching among gait primitives.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use num_rational::BigRational;
use safeswitch::basin::{BasinOptions, certify_basin};
use safeswitch::expr::{parse_map, parse_vector};
use safeswitch::rational::to_f64;
use safeswitch_kernel as kernel;
use serde_json::json;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "safeswitch",
    version,
    about = "Certified safe switching among dynamical movement primitives"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Certify a basin of attraction {V ≤ c} of a polynomial map around its fixed point, with
    /// an SoS certificate checked by the exact kernel.
    Roa(RoaArgs),
    /// List the built-in example maps.
    Examples,
}

#[derive(clap::Args)]
struct RoaArgs {
    /// A built-in example (see `safeswitch examples`).
    #[arg(long, conflicts_with_all = ["map", "fixed_point"])]
    example: Option<String>,
    /// The map, components separated by ';', e.g. "1/2*x0 + x0^2" (exact coefficients).
    #[arg(long, requires = "fixed_point")]
    map: Option<String>,
    /// The fixed point, comma separated exact numbers, e.g. "0,0".
    #[arg(long)]
    fixed_point: Option<String>,
    /// Decay factor λ ∈ (0,1) (default: halfway between the linear rate and 1).
    #[arg(long)]
    decay: Option<String>,
    /// Lyapunov matrix P, rows separated by ';' (default: discrete Lyapunov solution).
    #[arg(long)]
    lyapunov: Option<String>,
    /// Write the exact certificate as JSON (atomically).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Roa(args) => roa(args),
        Command::Examples => {
            for (name, map, z, about) in safeswitch::examples::EXAMPLES {
                println!("{name}\n    {about}\n    map: {map}\n    fixed point: {z}");
            }
            Ok(())
        }
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn rationals(v: &[BigRational]) -> Vec<String> {
    v.iter().map(ToString::to_string).collect()
}

fn matrix(m: &[Vec<BigRational>]) -> Vec<Vec<String>> {
    m.iter().map(|r| rationals(r)).collect()
}

fn roa(args: RoaArgs) -> Result<()> {
    let (map_text, z_text) = match (&args.example, &args.map, &args.fixed_point) {
        (Some(name), _, _) => {
            let (m, z, _) = safeswitch::examples::find(name).with_context(|| {
                format!("no built-in example named {name:?} (see `safeswitch examples`)")
            })?;
            (m.to_string(), z.to_string())
        }
        (None, Some(m), Some(z)) => (m.clone(), z.clone()),
        _ => bail!("give --example NAME, or --map and --fixed-point"),
    };
    let map = parse_map(&map_text)?;
    let fixed_point = parse_vector(&z_text)?;
    let mut options = BasinOptions::default();
    if let Some(d) = &args.decay {
        options.decay = Some(parse_vector(d)?.pop().context("empty --decay")?);
    }
    if let Some(p) = &args.lyapunov {
        options.lyapunov = Some(p.split(';').map(parse_vector).collect::<Result<_, _>>()?);
    }
    let basin = certify_basin(&map, &fixed_point, &options)?;
    // The producer already ran the kernel; run it once more here, visibly, on exactly what is
    // reported and written.
    let cert = &basin.certificate;
    kernel::check_basin(cert, &kernel::Limits::default())
        .context("the exact kernel rejected the certificate")?;

    println!("map:            {map_text}");
    println!("fixed point z*: ({})", rationals(&fixed_point).join(", "));
    println!(
        "spectral radius of the Jacobian at z*: {:.6}",
        basin.spectral_radius
    );
    println!("V(z) = (z−z*)ᵀP(z−z*), P = {:?}", matrix(&cert.lyapunov));
    println!("linear decay rate of V: {:.6}", basin.linear_decay);
    println!(
        "decay λ:        {} ({:.6})",
        cert.decay,
        to_f64(&cert.decay)
    );
    println!(
        "certified level c: {} ({:.9})",
        cert.level,
        to_f64(&cert.level)
    );
    if let Some(h) = basin.float_upper_level {
        println!("smallest level found infeasible (floating point, not a proof): {h:.9}");
    }
    println!(
        "Gram blocks: S {}×{}, Q {}×{}; SDPs solved: {}",
        cert.multiplier.basis.len(),
        cert.multiplier.basis.len(),
        cert.remainder.basis.len(),
        cert.remainder.basis.len(),
        basin.sdp_solves
    );
    println!(
        "kernel: ACCEPTED — V(ρ(z)) ≤ λ·V(z) for every z with V(z) ≤ c (exact rational check)"
    );

    if let Some(out) = &args.out {
        let poly = |p: &kernel::Poly| {
            p.terms()
                .map(|(e, c)| json!({"exponents": e, "coefficient": c.to_string()}))
                .collect::<Vec<_>>()
        };
        let doc = json!({
            "kind": "safeswitch basin certificate (pre-release format)",
            "map": cert.map.iter().map(poly).collect::<Vec<_>>(),
            "fixed_point": rationals(&cert.fixed_point),
            "lyapunov": matrix(&cert.lyapunov),
            "decay": cert.decay.to_string(),
            "level": cert.level.to_string(),
            "multiplier": {"basis": cert.multiplier.basis, "gram": matrix(&cert.multiplier.matrix)},
            "remainder": {"basis": cert.remainder.basis, "gram": matrix(&cert.remainder.matrix)},
        });
        let mut bytes = serde_json::to_vec_pretty(&doc)?;
        bytes.push(b'\n');
        safeswitch::io::write_atomic(out, &bytes)
            .with_context(|| format!("cannot write {}", out.display()))?;
        println!("wrote {}", out.display());
    }
    Ok(())
}
