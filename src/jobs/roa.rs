//! `safeswitch roa`: one basin of attraction {V ≤ c} of a polynomial map around its exact
//! fixed point, certified by SoS and checked by the kernel.

use super::Report;
use crate::basin::{BasinOptions, certify_basin};
use crate::expr::{parse_map, parse_vector};
use crate::io::shown_path;
use crate::rational::to_f64;
use anyhow::{Context, bail};
use num_rational::BigRational;
use safeswitch_kernel as kernel;
use serde::Serialize;
use serde_json::json;
use std::fmt;
use std::path::PathBuf;

/// Options of `roa`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct RoaOptions {
    /// A built-in example (see `safeswitch examples`).
    #[arg(long, conflicts_with_all = ["map", "fixed_point"])]
    pub example: Option<String>,
    /// The map, components separated by ';', e.g. "1/2*x0 + x0^2" (exact coefficients).
    #[arg(long, requires = "fixed_point", allow_hyphen_values = true)]
    pub map: Option<String>,
    /// The fixed point, comma separated exact numbers, e.g. "0,0" or "-0.03,1.19".
    #[arg(long, allow_hyphen_values = true)]
    pub fixed_point: Option<String>,
    /// Decay factor λ ∈ (0,1) (default: halfway between the linear rate and 1).
    #[arg(long, allow_hyphen_values = true)]
    pub decay: Option<String>,
    /// Lyapunov matrix P, rows separated by ';' (default: discrete Lyapunov solution).
    #[arg(long, allow_hyphen_values = true)]
    pub lyapunov: Option<String>,
    /// Write the exact certificate as JSON (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The certified basin.
#[derive(Clone, Debug, Serialize)]
pub struct RoaReport {
    /// The map as given.
    pub map: String,
    pub fixed_point: Vec<String>,
    pub spectral_radius: f64,
    /// P of V(z) = (z−z*)ᵀP(z−z*), exact.
    pub lyapunov: Vec<Vec<String>>,
    pub linear_decay: f64,
    pub decay: String,
    pub decay_approx: f64,
    pub level: String,
    pub level_approx: f64,
    /// The smallest level found infeasible (floating point, not a proof).
    pub float_upper_level: Option<f64>,
    /// Area (2-D) or volume of {V ≤ c} of every kernel-checked iterate of the shape search
    /// (one entry without a search); the last is the certificate's.
    pub areas: Vec<f64>,
    /// Gram block sizes of the multiplier S and the remainder Q.
    pub gram_s: usize,
    pub gram_q: usize,
    pub sdp_solves: usize,
    /// The exact certificate's file, when written (`--out`).
    pub wrote: Option<PathBuf>,
}

fn rationals(v: &[BigRational]) -> Vec<String> {
    v.iter().map(ToString::to_string).collect()
}

fn matrix(m: &[Vec<BigRational>]) -> Vec<Vec<String>> {
    m.iter().map(|r| rationals(r)).collect()
}

/// Certifies the basin and (with `out`) writes its exact certificate.
pub fn roa(options: &RoaOptions) -> anyhow::Result<RoaReport> {
    super::check_outputs(options.out.as_deref())?;
    let (map_text, z_text) = match (&options.example, &options.map, &options.fixed_point) {
        (Some(name), _, _) => {
            let (m, z, _) = crate::examples::find(name).with_context(|| {
                format!("no built-in example named {name:?} (see `safeswitch examples`)")
            })?;
            (m.to_string(), z.to_string())
        }
        (None, Some(m), Some(z)) => (m.clone(), z.clone()),
        _ => bail!("give --example NAME, or --map and --fixed-point"),
    };
    let map = parse_map(&map_text)?;
    let fixed_point = parse_vector(&z_text)?;
    check_map_limits("--map", &map, &fixed_point)?;
    let mut basin_options = BasinOptions::default();
    if let Some(d) = &options.decay {
        basin_options.decay = Some(parse_vector(d)?.pop().context("empty --decay")?);
    }
    if let Some(p) = &options.lyapunov {
        basin_options.lyapunov = Some(p.split(';').map(parse_vector).collect::<Result<_, _>>()?);
    }
    let basin = certify_basin(&map, &fixed_point, &basin_options)?;
    // The producer already ran the kernel; run it once more here, visibly, on exactly what is
    // reported and written.
    let cert = &basin.certificate;
    kernel::check_basin(cert, &kernel::Limits::default())
        .context("the exact kernel rejected the certificate")?;
    let areas = if basin.iterates.len() > 1 {
        basin.iterates.iter().map(crate::basin::volume).collect()
    } else {
        vec![crate::basin::volume(cert)]
    };
    if let Some(out) = &options.out {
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
        crate::io::write_atomic(out, &bytes)
            .with_context(|| format!("cannot write {}", shown_path(out)))?;
    }
    Ok(RoaReport {
        map: map_text,
        fixed_point: rationals(&fixed_point),
        spectral_radius: basin.spectral_radius,
        lyapunov: matrix(&cert.lyapunov),
        linear_decay: basin.linear_decay,
        decay: cert.decay.to_string(),
        decay_approx: to_f64(&cert.decay),
        level: cert.level.to_string(),
        level_approx: to_f64(&cert.level),
        float_upper_level: basin.float_upper_level,
        areas,
        gram_s: cert.multiplier.basis.len(),
        gram_q: cert.remainder.basis.len(),
        sdp_solves: basin.sdp_solves,
        wrote: options.out.clone(),
    })
}

/// The kernel's size limits on a map and its fixed point, checked before any SDP is solved
/// (the kernel would refuse the certificate at the end otherwise, after all the work).
pub(crate) fn check_map_limits(
    what: &str,
    map: &[crate::poly::Polynomial<BigRational>],
    fixed_point: &[BigRational],
) -> anyhow::Result<()> {
    let kmap: Vec<kernel::Poly> = map.iter().map(crate::sos::round::kernel_poly).collect();
    kernel::check_map_limits(&kmap, fixed_point, &kernel::Limits::default()).map_err(|e| {
        anyhow::anyhow!(
            "{what}: refused before solving, the exact kernel would not accept it: {e} \
             (kernel/src/limits.rs)"
        )
    })
}

impl fmt::Display for RoaReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "map:            {}", self.map)?;
        writeln!(f, "fixed point z*: ({})", self.fixed_point.join(", "))?;
        writeln!(
            f,
            "spectral radius of the Jacobian at z*: {:.6}",
            self.spectral_radius
        )?;
        writeln!(f, "V(z) = (z−z*)ᵀP(z−z*), P = {:?}", self.lyapunov)?;
        writeln!(f, "linear decay rate of V: {:.6}", self.linear_decay)?;
        writeln!(
            f,
            "decay λ:        {} ({:.6})",
            self.decay, self.decay_approx
        )?;
        writeln!(
            f,
            "certified level c: {} ({:.9})",
            self.level, self.level_approx
        )?;
        if let Some(h) = self.float_upper_level {
            writeln!(
                f,
                "smallest level found infeasible (floating point, not a proof): {h:.9}"
            )?;
        }
        let what = if self.fixed_point.len() == 2 {
            "area"
        } else {
            "volume"
        };
        if self.areas.len() > 1 {
            let areas: Vec<String> = self.areas.iter().map(|a| format!("{a:.4}")).collect();
            writeln!(
                f,
                "shape search (V–s alternation): {} kernel-checked iterates, {what} of {{V ≤ c}}: {}",
                self.areas.len(),
                areas.join(" → ")
            )?;
        } else {
            writeln!(
                f,
                "{what} of {{V ≤ c}}: {:.4}",
                self.areas.last().copied().unwrap_or(f64::NAN)
            )?;
        }
        writeln!(
            f,
            "Gram blocks: S {}×{}, Q {}×{}; SDPs solved: {}",
            self.gram_s, self.gram_s, self.gram_q, self.gram_q, self.sdp_solves
        )?;
        writeln!(
            f,
            "kernel: ACCEPTED — V(ρ(z)) ≤ λ·V(z) for every z with V(z) ≤ c (exact rational check)"
        )?;
        if let Some(out) = &self.wrote {
            writeln!(f, "wrote {}", shown_path(out))?;
        }
        Ok(())
    }
}

impl Report for RoaReport {}
