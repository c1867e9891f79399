//! The validated fit residual of a built-in biped certificate (issue 15, item 5): every gait's
//! region is covered by boxes ([`crate::interval::cover`]), each box's true stride map is
//! enclosed on degree-K Taylor models ([`ValidatedGait::stride_models_cached`], cached per
//! box) and the certified map's residual over the box is bounded
//! ([`RationalMap::residual_models`]); the largest bound is `e^valid`, and the certificate's
//! force budget spends it in place of the empirical e_p + h.
//!
//! What is proved, and what is assumed (libm's accuracy, the model's smoothness), is in
//! `proofs/validated-numerics.md` §11–13. The kernel does **not** re-check any of it: the
//! certificate's `validated` section says so, and `verify --recheck-residual`
//! ([`recheck`]) re-derives it for a reviewer: the exact geometry (the boxes tile each region,
//! each basin lies inside its region) and every box's enclosure and bound.
//!
//! The section (`validated`, beside `evidence`; the kernel reads it only as text):
//! `label`, `claim`, `method`, `model_sha256` (the URDF and gait file: the true maps),
//! `settings` ([`ValidatedSettings`]), `bound` (a rational ≥ every box bound) and per gait
//! `name`, `region` (`[[lo, hi], [lo, hi]]`, floats), `boxes` (`{z, bound}`), `bound`.

use super::{Biped, Gait, GaitFile};
use crate::fit::Cache;
use crate::interval::biped::{RationalMap, ValidatedGait};
use crate::interval::cover::{CoverOptions, cover};
use crate::interval::{FlowOptions, Interval};
use num_rational::BigRational;
use num_traits::{Signed, Zero};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// The label every `validated` section carries.
pub const LABEL: &str =
    "validated numerics (outward-rounded interval arithmetic), not re-checked by the kernel";

/// How the enclosures are computed (every field is part of each box's cache key).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidatedSettings {
    /// Half-widths of each gait's region about its fixed point (the library's sampled box).
    pub half_width: [f64; 2],
    /// Half-width of the cover's first boxes.
    pub radius: f64,
    /// Boxes are not split below this half-width.
    pub min_radius: f64,
    /// Taylor-model degree K: 6, the one degree compiled into the library (each degree is a
    /// whole stride monomorphised, ~30 s of every release build; the README's budget).
    pub degree: usize,
    /// The integrator's step bound and the Taylor centre's tolerance.
    pub h_max: f64,
    pub centre_tol: f64,
    pub taylor_jacobian: bool,
    pub centred_orders: usize,
    /// `F̄ > 0` (N): enclose every horizontal pelvis force history `|F(t)| ≤ F̄` (the
    /// differential inclusion, proofs/validated-numerics.md §14); 0 (and absent from a
    /// section): the force-free map.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub force_bound: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl ValidatedSettings {
    /// Regions of half-width `w` about each fixed point, boxes of radius `w/2` (a 2 × 2 tiling)
    /// on degree-6 models: what session 13 measured to close at `w = 1.2·10⁻²`.
    pub fn for_region(w: f64) -> Self {
        ValidatedSettings {
            half_width: [w, w],
            radius: w / 2.0,
            min_radius: w / 16.0,
            degree: 6,
            h_max: 1.0 / 256.0,
            centre_tol: 1e-9,
            taylor_jacobian: true,
            centred_orders: 3,
            force_bound: 0.0,
        }
    }

    fn check(&self) -> Result<(), String> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !self.half_width.iter().all(|w| positive(*w))
            || !positive(self.radius)
            || !positive(self.min_radius)
            || !positive(self.h_max)
            || !positive(self.centre_tol)
            || !self.force_bound.is_finite()
            || self.force_bound < 0.0
        {
            return Err(format!(
                "validated settings {self:?}: widths, radii, step and tolerance must be finite and positive, the force bound finite and ≥ 0"
            ));
        }
        if self.degree != 6 {
            return Err(format!(
                "validated settings: Taylor-model degree {} (the library's covers are degree 6)",
                self.degree
            ));
        }
        Ok(())
    }

    /// The integrator's options.
    pub fn flow_options(&self) -> FlowOptions {
        FlowOptions {
            h_init: self.h_max,
            h_max: self.h_max,
            centre_tol: self.centre_tol,
            ..FlowOptions::default()
        }
    }

    /// The region of a gait whose float fixed point is `z` (outward rounded).
    pub fn region(&self, z: [f64; 2]) -> [Interval; 2] {
        [
            Interval::centered(z[0], self.half_width[0]),
            Interval::centered(z[1], self.half_width[1]),
        ]
    }
}

/// A box of a cover with its proven residual bound.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxBound {
    /// `[[lo, hi], [lo, hi]]`.
    pub z: [[f64; 2]; 2],
    pub bound: f64,
}

/// One gait's cover.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaitCover {
    pub name: String,
    pub region: [[f64; 2]; 2],
    pub boxes: Vec<BoxBound>,
    /// The largest box bound.
    pub bound: f64,
    /// Boxes integrated now / taken from the cache (not in the certificate).
    #[serde(skip)]
    pub integrated: usize,
    #[serde(skip)]
    pub from_cache: usize,
    #[serde(skip)]
    pub seconds: f64,
}

fn pair(x: Interval) -> [f64; 2] {
    [x.lo(), x.hi()]
}

/// Where a box's enclosure comes from.
#[derive(Clone, Copy)]
pub enum Source<'c> {
    /// Integrated (no cache).
    Integrate,
    /// From the cache when it has an intact entry, else integrated and stored.
    Cached(&'c Cache),
    /// From the cache only: a box without an intact entry is an error (a test's or a quick
    /// reviewer's mode: the residuals and the geometry are re-derived, not the integration).
    CacheOnly(&'c Cache),
}

/// The committed or cached degree-6 enclosure of the stride over the box `z` (the key as
/// [`box_bound`] stores it); a missing or damaged entry is an error naming the box.
pub fn cached_enclosure(
    vg: &ValidatedGait,
    s: &ValidatedSettings,
    z: [Interval; 2],
    cache: &Cache,
) -> Result<Box<crate::interval::biped::ModelStride<6>>, String> {
    use crate::interval::biped::stride_cache::{Lookup, key, load};
    s.check()?;
    let k = key(
        vg.biped,
        vg.gait,
        6,
        &s.flow_options(),
        vg.taylor_order,
        vg.taylor_jacobian,
        vg.centred_orders,
        vg.theta_param,
        z,
        vg.force_bound,
    );
    match load::<6>(cache, &k, z) {
        Lookup::Hit(m) => Ok(m),
        Lookup::Miss => Err(format!(
            "no enclosure of the box {} × {} in the stride cache {}",
            z[0],
            z[1],
            cache.dir().display()
        )),
        Lookup::Corrupt(why) => Err(format!("the stride cache entry is damaged: {why}")),
    }
}

fn residual_of(
    r: Result<crate::interval::biped::ResidualBound, crate::interval::IntervalError>,
    hit: bool,
) -> Result<(f64, bool), String> {
    match r {
        Ok(r) if r.upper.is_finite() => Ok((r.upper, hit)),
        Ok(r) => Err(format!("the residual bound is {}", r.upper)),
        Err(e) => Err(format!("the residual: {e}")),
    }
}

/// The validated residual bound of `map` on one box: `(bound, from the cache)`.
pub fn box_bound(
    vg: &ValidatedGait,
    map: &RationalMap,
    s: &ValidatedSettings,
    z: [Interval; 2],
    source: Source,
) -> Result<(f64, bool), String> {
    let opts = s.flow_options();
    let cache = match source {
        Source::Integrate => None,
        Source::Cached(c) => Some(c),
        Source::CacheOnly(c) => {
            let m = cached_enclosure(vg, s, z, c)?;
            return residual_of(map.residual_models(&m), true);
        }
    };
    let res = match s.degree {
        6 => vg
            .stride_models_cached::<6>(z, &opts, cache)
            .map(|(m, hit)| (map.residual_models(&m), hit)),
        k => {
            return Err(format!(
                "Taylor-model degree {k} (the library's covers are degree 6)"
            ));
        }
    };
    match res {
        Ok((r, hit)) => residual_of(r, hit),
        Err(e) => Err(format!("the enclosure: {e}")),
    }
}

/// A cover's accepted boxes as the section writes them.
fn box_bounds(c: &crate::interval::cover::Cover) -> Vec<BoxBound> {
    c.accepted
        .iter()
        .map(|b| BoxBound {
            z: [pair(b.z[0]), pair(b.z[1])],
            bound: b.bound,
        })
        .collect()
}

/// The validated gait of `gait` with the settings' flags.
pub fn validated_gait<'a>(
    biped: &'a Biped,
    gait: &'a Gait,
    s: &ValidatedSettings,
) -> Result<ValidatedGait<'a>, String> {
    let mut vg =
        ValidatedGait::new(biped, &gait.steps).map_err(|e| format!("gait {}: {e}", gait.name))?;
    vg.taylor_jacobian = s.taylor_jacobian;
    vg.centred_orders = s.centred_orders;
    vg.force_bound = s.force_bound;
    Ok(vg)
}

/// Covers `gait`'s region (about its float fixed point `gait.fixed_point`) and bounds the
/// residual of `map` on every box, splitting boxes whose bound exceeds `target`. `progress`
/// hears of every box. An incomplete cover is an error naming the boxes refused.
pub fn cover_gait(
    biped: &Biped,
    gait: &Gait,
    map: &RationalMap,
    s: &ValidatedSettings,
    target: f64,
    cache: Option<&Cache>,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<GaitCover, String> {
    s.check()?;
    let vg = validated_gait(biped, gait, s)?;
    let region = s.region(gait.fixed_point);
    let t = std::time::Instant::now();
    let hits = std::sync::atomic::AtomicUsize::new(0);
    let copts = CoverOptions {
        radius: s.radius,
        min_radius: s.min_radius,
        target,
    };
    let c = cover(region, &copts, |z| {
        let t = std::time::Instant::now();
        let r = box_bound(
            &vg,
            map,
            s,
            z,
            cache.map_or(Source::Integrate, Source::Cached),
        );
        if let Ok((_, true)) = r {
            hits.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        progress(&format!(
            "  {} box {} × {}: {} ({:.1} s{})",
            gait.name,
            z[0],
            z[1],
            match &r {
                Ok((b, _)) => format!("residual ≤ {b:.3e}"),
                Err(e) => format!("no bound: {e}"),
            },
            t.elapsed().as_secs_f64(),
            if matches!(r, Ok((_, true))) {
                ", cached"
            } else {
                ""
            }
        ));
        r.map(|(b, _)| b)
    });
    if !c.complete() {
        let why: Vec<String> = c
            .refused
            .iter()
            .map(|r| format!("{} × {}: {}", r.z[0], r.z[1], r.why))
            .collect();
        return Err(format!(
            "gait {}: the validated cover of its region is incomplete ({} boxes refused at the smallest radius {:e}): {}",
            gait.name,
            c.refused.len(),
            s.min_radius,
            why.join("; ")
        ));
    }
    let boxes = box_bounds(&c);
    let from_cache = hits.into_inner();
    Ok(GaitCover {
        name: gait.name.clone(),
        region: [pair(region[0]), pair(region[1])],
        bound: c.bound().unwrap_or(0.0),
        integrated: c.evaluated - from_cache,
        from_cache,
        seconds: t.elapsed().as_secs_f64(),
        boxes,
    })
}

/// SHA-256 of the built-in URDF and `gait_file`: the true maps the section encloses.
pub fn model_sha256(gait_file: &GaitFile) -> String {
    super::library::true_maps_hash(gait_file)
}

fn exact(x: f64) -> Result<BigRational, String> {
    BigRational::from_float(x).ok_or_else(|| format!("{x} is not a finite number"))
}

/// `V(z) = (z − z*)ᵀP(z − z*) ≤ c` lies inside the box `region` (exact): per axis `i`, the
/// ellipse's extent is `√(c·(P⁻¹)_ii)`, so the test is `z*_i − lo_i ≥ 0`, `hi_i − z*_i ≥ 0`
/// and both squared ≥ `c·(P⁻¹)_ii`, with `(P⁻¹)_00 = P_11/det`, `(P⁻¹)_11 = P_00/det`.
pub fn basin_inside(
    p: &[Vec<BigRational>],
    c: &BigRational,
    z: &[BigRational],
    region: &[[f64; 2]; 2],
) -> Result<bool, String> {
    if p.len() != 2 || p.iter().any(|r| r.len() != 2) || z.len() != 2 {
        return Err("the basin test needs a 2 × 2 P and a 2-vector z*".into());
    }
    let det = &p[0][0] * &p[1][1] - &p[0][1] * &p[1][0];
    if !det.is_positive() || !p[0][0].is_positive() || c.is_negative() {
        return Err("P must be positive definite and c ≥ 0".into());
    }
    let inv_diag = [&p[1][1] / &det, &p[0][0] / &det];
    for i in 0..2 {
        let reach = c * &inv_diag[i];
        let below = &z[i] - exact(region[i][0])?;
        let above = exact(region[i][1])? - &z[i];
        if below.is_negative() || above.is_negative() {
            return Ok(false);
        }
        if &below * &below < reach || &above * &above < reach {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The boxes tile `region` exactly: each inside it, no two overlapping in their interiors,
/// and their areas summing to its area (rationals), so their closed union is the region.
pub fn tiles_region(boxes: &[BoxBound], region: &[[f64; 2]; 2]) -> Result<bool, String> {
    let r: Vec<[BigRational; 2]> = region
        .iter()
        .map(|x| Ok([exact(x[0])?, exact(x[1])?]))
        .collect::<Result<_, String>>()?;
    if r.iter().any(|x| x[1] < x[0]) {
        return Ok(false);
    }
    let area = |b: &[[BigRational; 2]]| (&b[0][1] - &b[0][0]) * (&b[1][1] - &b[1][0]);
    let bs: Vec<Vec<[BigRational; 2]>> = boxes
        .iter()
        .map(|b| {
            b.z.iter()
                .map(|x| Ok([exact(x[0])?, exact(x[1])?]))
                .collect::<Result<Vec<_>, String>>()
        })
        .collect::<Result<_, String>>()?;
    let mut total = BigRational::zero();
    for b in &bs {
        if (0..2).any(|i| b[i][1] <= b[i][0] || b[i][0] < r[i][0] || b[i][1] > r[i][1]) {
            return Ok(false);
        }
        total += area(b);
    }
    for (k, a) in bs.iter().enumerate() {
        for b in &bs[k + 1..] {
            // interiors overlap iff they overlap on both axes with positive length
            if (0..2).all(|i| a[i][0] < b[i][1] && b[i][0] < a[i][1]) {
                return Ok(false);
            }
        }
    }
    Ok(total == area(&r))
}

/// The certificate section from the covers (`bound` is a rational ≥ every box bound).
pub fn section(
    gait_file: &GaitFile,
    s: &ValidatedSettings,
    covers: &[GaitCover],
) -> Result<(Value, BigRational), String> {
    let e = covers.iter().map(|c| c.bound).fold(0.0, f64::max);
    let eq = super::library::rational_above(e)?;
    let v = json!({
        "label": LABEL,
        "claim": "for every gait p and every z in its region: the Euclidean norm |ρ_p(z) − map_p(z)| ≤ bound, where ρ_p is the true zero-dynamics stride map of the model (model_sha256) without force and map_p the certificate's map of p; each gait's basin {V_p ≤ c_p} lies inside its region",
        "method": format!(
            "whole-stride Taylor models of degree {} in z over each box (Lohner sets with a Taylor-model centre, event enclosure, impact and relabel in intervals), the certified map's residual bounded on the box's own models (proofs/validated-numerics.md §11–13)",
            s.degree
        ),
        "model_sha256": model_sha256(gait_file),
        "settings": s,
        "bound": crate::cert::body::q(&eq),
        "gaits": covers,
    });
    Ok((v, eq))
}

/// The section's `force` part for covers under every horizontal pelvis force history
/// `|F(t)| ≤ F̄` (`vf.force_bound`), and the budget that spends it: `F̄q` the simplest rational
/// in `[F̄(1 − 10⁻⁶), F̄]` (at most the float the enclosures were computed for), `B` the largest
/// forced box bound rounded up, `e = eq` (the force-free bound), `g1 = (B − e)/F̄q` rounded
/// up (0 when `B ≤ e`), `g2 = h = 0` — so `e + g1·F̄q ≥ B`. Refused when that exceeds `δ`.
pub fn force_section(
    vf: &ValidatedSettings,
    forced: &[GaitCover],
    eq: &BigRational,
    delta: &BigRational,
) -> Result<(Value, safeswitch_kernel::ForceBudget), String> {
    use crate::rational::to_f64;
    let f = vf.force_bound;
    // refuses a bound that is not a positive finite number
    let fq = super::library::rational_below(f).map_err(|e| format!("the force bound: {e}"))?;
    let b = forced.iter().map(|c| c.bound).fold(0.0, f64::max);
    let bq = super::library::rational_above(b)?;
    let zero = BigRational::zero();
    let gap = &bq - eq;
    let g1 = if gap.is_positive() {
        super::library::rational_above(to_f64(&(&gap / &fq)))?
    } else {
        zero.clone()
    };
    let spent = eq + &g1 * &fq;
    if spent < bq {
        return Err(format!(
            "the validated force gain {g1} does not reach the forced bound {bq} (a rounding bug)"
        ));
    }
    if &spent > delta {
        return Err(format!(
            "the validated residual under every pelvis force |F(t)| ≤ {f} N is ≤ {b:.3e}, more than δ = {delta} ≈ {:.3e}: choose a smaller --validated-force",
            to_f64(delta)
        ));
    }
    let v = json!({
        "claim": "for every gait p, every z in its region and every horizontal pelvis force history with |F(t)| ≤ force_bound N (any dependence on time or state): the Euclidean norm |ρ_p(z, F) − map_p(z)| ≤ bound, where ρ_p(z, F) is the true zero-dynamics stride map of the model under that force (the differential inclusion, proofs/validated-numerics.md §14)",
        "force_bound": f,
        "bound": crate::cert::body::q(&bq),
        "gaits": forced,
    });
    let budget = safeswitch_kernel::ForceBudget {
        residual: eq.clone(),
        shift: zero.clone(),
        gain: g1,
        gain2: zero,
        bound: fq,
    };
    Ok((crate::cert::body::stringify_floats(v), budget))
}

/// One gait of [`recheck`].
#[derive(Clone, Debug, Serialize)]
pub struct RecheckedGait {
    pub name: String,
    pub boxes: usize,
    /// The section's largest box bound for the gait, and the largest one recomputed.
    pub stated: f64,
    pub recomputed: f64,
    /// Boxes whose enclosure came from a stride cache (`--stride-cache`) instead of being
    /// integrated again.
    pub from_cache: usize,
    pub seconds: f64,
}

/// What [`recheck`] re-derived.
#[derive(Clone, Debug, Serialize)]
pub struct Rechecked {
    /// The section's bound `e^valid` ("p/q").
    pub bound: String,
    pub gaits: Vec<RecheckedGait>,
    /// The forced covers, when the section has them.
    pub force: Option<RecheckedForce>,
}

/// The forced part of [`Rechecked`].
#[derive(Clone, Debug, Serialize)]
pub struct RecheckedForce {
    /// F̄ (N) the enclosures hold for.
    pub force_bound: f64,
    /// The section's forced bound ("p/q").
    pub bound: String,
    pub gaits: Vec<RecheckedGait>,
}

fn field<'a>(v: &'a Value, path: &str, key: &str) -> Result<&'a Value, String> {
    v.get(key)
        .ok_or_else(|| format!("validated section: {path}.{key} is missing"))
}

/// A float of the section (written as a decimal string, or a JSON number).
fn float(v: &Value, what: &str) -> Result<f64, String> {
    let x = match v {
        Value::String(s) => s
            .parse::<f64>()
            .map_err(|_| format!("validated section: {what} = {s:?} is not a number"))?,
        Value::Number(n) => n
            .as_f64()
            .ok_or_else(|| format!("validated section: {what} is not a number"))?,
        _ => return Err(format!("validated section: {what} is not a number")),
    };
    if !x.is_finite() {
        return Err(format!("validated section: {what} = {x} is not finite"));
    }
    Ok(x)
}

fn floats<const N: usize>(v: &Value, what: &str) -> Result<[f64; N], String> {
    let a = v
        .as_array()
        .filter(|a| a.len() == N)
        .ok_or_else(|| format!("validated section: {what} must be {N} numbers"))?;
    let mut out = [0.0; N];
    for (k, x) in a.iter().enumerate() {
        out[k] = float(x, &format!("{what}[{k}]"))?;
    }
    Ok(out)
}

fn interval_pair(v: &Value, what: &str) -> Result<[[f64; 2]; 2], String> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 2)
        .ok_or_else(|| format!("validated section: {what} must be two [lo, hi] pairs"))?;
    let p = [
        floats::<2>(&a[0], &format!("{what}[0]"))?,
        floats::<2>(&a[1], &format!("{what}[1]"))?,
    ];
    if p.iter().any(|x| x[0] > x[1]) {
        return Err(format!("validated section: {what} has lo > hi"));
    }
    Ok(p)
}

fn rational(v: &Value, what: &str) -> Result<BigRational, String> {
    let s = v
        .as_str()
        .ok_or_else(|| format!("{what} is not a rational string"))?;
    crate::rational::parse_rational(s).map_err(|e| format!("{what}: {e}"))
}

/// The settings as written in a section.
pub fn read_settings(v: &Value) -> Result<ValidatedSettings, String> {
    let p = "settings";
    let uint = |k: &str| -> Result<usize, String> {
        field(v, p, k)?
            .as_u64()
            .map(|x| x as usize)
            .ok_or_else(|| format!("validated section: settings.{k} is not a whole number"))
    };
    let boolean = |k: &str| -> Result<bool, String> {
        field(v, p, k)?
            .as_bool()
            .ok_or_else(|| format!("validated section: settings.{k} is not true or false"))
    };
    let s = ValidatedSettings {
        half_width: floats::<2>(field(v, p, "half_width")?, "settings.half_width")?,
        radius: float(field(v, p, "radius")?, "settings.radius")?,
        min_radius: float(field(v, p, "min_radius")?, "settings.min_radius")?,
        degree: uint("degree")?,
        h_max: float(field(v, p, "h_max")?, "settings.h_max")?,
        centre_tol: float(field(v, p, "centre_tol")?, "settings.centre_tol")?,
        taylor_jacobian: boolean("taylor_jacobian")?,
        centred_orders: uint("centred_orders")?,
        force_bound: match v.get("force_bound") {
            None => 0.0,
            Some(f) => float(f, "settings.force_bound")?,
        },
    };
    s.check()?;
    Ok(s)
}

/// Re-derives a certificate body's `validated` section (the body the kernel has verified):
/// the label and the true maps' hash; for every primitive, its gait's boxes tile the stated
/// region and the basin `{V_p ≤ c_p}` lies inside it (exact rationals); every box's enclosure
/// integrated again (or taken from a cache, per `source` — then only the residual is
/// recomputed)
/// and its residual bound at most the section's bound; and the force budget spends at least
/// that bound. Boxes run in parallel. `Err` names the first thing that does not hold.
pub fn recheck(
    body: &Value,
    source: Source,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Rechecked, String> {
    let v = body
        .get("validated")
        .ok_or("the certificate has no validated section (its fit residual is empirical)")?;
    if v.get("label").and_then(Value::as_str) != Some(LABEL) {
        return Err(format!("validated section: the label must be {LABEL:?}"));
    }
    let file = GaitFile::builtin();
    let sha = field(v, "validated", "model_sha256")?
        .as_str()
        .unwrap_or("");
    if sha != model_sha256(&file) {
        return Err(format!(
            "validated section: model_sha256 {sha:?} is not the built-in biped's ({}): these enclosures are of other true maps",
            model_sha256(&file)
        ));
    }
    let s = read_settings(field(v, "validated", "settings")?)?;
    let e = rational(field(v, "validated", "bound")?, "validated.bound")?;
    let spent = body
        .pointer("/disturbance/force/residual")
        .ok_or("validated section: the certificate states no force budget to spend the bound in")?;
    let spent = rational(spent, "disturbance.force.residual")?;
    if spent < e {
        return Err(format!(
            "the force budget spends e = {spent}, less than the validated bound {e}"
        ));
    }
    let biped = Biped::builtin();
    let (_, gaits) = file
        .gaits(&biped)
        .map_err(|e| format!("the built-in gaits: {e}"))?;
    let covers = field(v, "validated", "gaits")?
        .as_array()
        .ok_or("validated section: gaits must be a list")?;
    let prims = body
        .get("primitives")
        .and_then(Value::as_array)
        .ok_or("the body has no primitives")?;
    if covers.len() != prims.len() {
        return Err(format!(
            "validated section: {} gait covers for {} primitives",
            covers.len(),
            prims.len()
        ));
    }
    let mut out = Vec::new();
    for (k, prim) in prims.iter().enumerate() {
        let at = format!("validated.gaits[{k}]");
        out.push(recheck_cover(
            &biped, &gaits, prim, &covers[k], &at, &s, &e, source, progress,
        )?);
    }
    // under a force: the same checks on the forced covers against the forced bound, and the
    // budget states at most the force bound the enclosures hold for and spends at least the
    // forced bound at it
    let mut forced = Vec::new();
    let mut force_bound = None;
    if let Some(fv) = v.get("force") {
        if s.force_bound != 0.0 {
            return Err("validated section: the force-free settings carry a force bound".into());
        }
        let f = float(
            field(fv, "validated.force", "force_bound")?,
            "validated.force.force_bound",
        )?;
        let sf = ValidatedSettings {
            force_bound: f,
            ..s.clone()
        };
        sf.check()?;
        if f <= 0.0 {
            return Err("validated.force.force_bound must be > 0".into());
        }
        let fb = rational(
            field(fv, "validated.force", "bound")?,
            "validated.force.bound",
        )?;
        let stated = |p: &str| -> Result<BigRational, String> {
            rational(
                body.pointer(p)
                    .ok_or_else(|| format!("validated force: the certificate has no {p}"))?,
                p,
            )
        };
        let (fbar, g1, g2) = (
            stated("/disturbance/force/bound")?,
            stated("/disturbance/force/gain")?,
            stated("/disturbance/force/gain2")?,
        );
        if fbar > exact(f)? {
            return Err(format!(
                "the force budget states F̄ = {fbar}, more than the {f} N the forced enclosures hold for"
            ));
        }
        let at_fbar = &spent + &g1 * &fbar + &g2 * &fbar * &fbar;
        if at_fbar < fb {
            return Err(format!(
                "the force budget spends e + g1·F̄ + g2·F̄² = {at_fbar}, less than the validated forced bound {fb}"
            ));
        }
        let fcovers = field(fv, "validated.force", "gaits")?
            .as_array()
            .ok_or("validated section: force.gaits must be a list")?;
        if fcovers.len() != prims.len() {
            return Err(format!(
                "validated section: {} forced covers for {} primitives",
                fcovers.len(),
                prims.len()
            ));
        }
        for (k, prim) in prims.iter().enumerate() {
            let at = format!("validated.force.gaits[{k}]");
            forced.push(recheck_cover(
                &biped,
                &gaits,
                prim,
                &fcovers[k],
                &at,
                &sf,
                &fb,
                source,
                progress,
            )?);
        }
        force_bound = Some((f, fb.to_string()));
    }
    Ok(Rechecked {
        bound: e.to_string(),
        gaits: out,
        force: force_bound.map(|(f, b)| RecheckedForce {
            force_bound: f,
            bound: b,
            gaits: forced,
        }),
    })
}

/// One cover of [`recheck`]: `c` (at `at` in the section) is primitive `prim`'s, its boxes tile
/// its region, the basin lies inside the region, every stated box bound is ≤ `e`, and every
/// box's enclosure (with `s`, forced when `s.force_bound > 0`) gives a residual ≤ `e`.
#[allow(clippy::too_many_arguments)]
fn recheck_cover(
    biped: &Biped,
    gaits: &[Gait],
    prim: &Value,
    c: &Value,
    at: &str,
    s: &ValidatedSettings,
    e: &BigRational,
    source: Source,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<RecheckedGait, String> {
    use rayon::prelude::*;
    let name = prim.get("name").and_then(Value::as_str).unwrap_or("");
    if c.get("name").and_then(Value::as_str) != Some(name) {
        return Err(format!("{at}: not the cover of primitive {name:?}"));
    }
    let gait = gaits
        .iter()
        .find(|g| g.name == name)
        .ok_or_else(|| format!("primitive {name:?} is not a built-in gait"))?;
    let region = interval_pair(field(c, at, "region")?, &format!("{at}.region"))?;
    let boxes: Vec<BoxBound> = field(c, at, "boxes")?
        .as_array()
        .ok_or_else(|| format!("{at}.boxes must be a list"))?
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let w = format!("{at}.boxes[{i}]");
            Ok(BoxBound {
                z: interval_pair(field(b, &w, "z")?, &format!("{w}.z"))?,
                bound: float(field(b, &w, "bound")?, &format!("{w}.bound"))?,
            })
        })
        .collect::<Result<_, String>>()?;
    if !tiles_region(&boxes, &region)? {
        return Err(format!(
            "{at}: the boxes do not tile the region {region:?} (a gap, an overlap or a box outside)"
        ));
    }
    let lyap: Vec<Vec<BigRational>> = prim
        .get("lyapunov")
        .and_then(Value::as_array)
        .ok_or_else(|| format!("primitive {name}: no lyapunov"))?
        .iter()
        .map(|r| {
            r.as_array()
                .ok_or_else(|| format!("primitive {name}: lyapunov rows"))?
                .iter()
                .map(|x| rational(x, "lyapunov"))
                .collect()
        })
        .collect::<Result<_, String>>()?;
    let level = rational(field(prim, name, "level")?, "level")?;
    let zs: Vec<BigRational> = prim
        .get("fixed_point")
        .and_then(Value::as_array)
        .ok_or_else(|| format!("primitive {name}: no fixed_point"))?
        .iter()
        .map(|x| rational(x, "fixed_point"))
        .collect::<Result<_, String>>()?;
    if !basin_inside(&lyap, &level, &zs, &region)? {
        return Err(format!(
            "primitive {name}: its basin {{V ≤ {level}}} is not inside the validated region {region:?}"
        ));
    }
    for (i, b) in boxes.iter().enumerate() {
        if exact(b.bound)? > *e {
            return Err(format!(
                "{at}.boxes[{i}]: bound {:e} exceeds the section's bound {e}",
                b.bound
            ));
        }
    }
    let map = RationalMap::from_json(field(prim, name, "map")?)
        .map_err(|e| format!("primitive {name}: {e}"))?;
    let vg = validated_gait(biped, gait, s)?;
    let t = std::time::Instant::now();
    let results: Vec<Result<(f64, bool), String>> = boxes
        .par_iter()
        .map(|b| {
            let z = [
                Interval::new(b.z[0][0], b.z[0][1]),
                Interval::new(b.z[1][0], b.z[1][1]),
            ];
            let t = std::time::Instant::now();
            let r = box_bound(&vg, &map, s, z, source);
            progress(&format!(
                "  {name} box {} × {}: {} ({:.1} s)",
                z[0],
                z[1],
                match &r {
                    Ok((u, hit)) =>
                        format!("residual ≤ {u:.3e}{}", if *hit { ", cached" } else { "" }),
                    Err(e) => e.clone(),
                },
                t.elapsed().as_secs_f64()
            ));
            r
        })
        .collect();
    let mut recomputed = 0.0f64;
    let mut from_cache = 0;
    for (i, r) in results.into_iter().enumerate() {
        let (u, hit) = r.map_err(|e| format!("{at}.boxes[{i}]: {e}"))?;
        if exact(u)? > *e {
            return Err(format!(
                "{at}.boxes[{i}]: the recomputed bound {u:e} exceeds the section's bound {e}"
            ));
        }
        recomputed = recomputed.max(u);
        from_cache += usize::from(hit);
    }
    Ok(RecheckedGait {
        name: name.to_string(),
        boxes: boxes.len(),
        stated: boxes.iter().map(|b| b.bound).fold(0.0, f64::max),
        recomputed,
        from_cache,
        seconds: t.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_bigint::BigInt;

    fn q(n: i64, d: i64) -> BigRational {
        BigRational::new(BigInt::from(n), BigInt::from(d))
    }

    #[test]
    fn a_basin_is_inside_a_box_exactly_when_its_extent_is() {
        // P = [[2, 1], [1, 1]] (det 1, P⁻¹ = [[1, −1], [−1, 2]]): extents √c and √(2c)
        let p = vec![vec![q(2, 1), q(1, 1)], vec![q(1, 1), q(1, 1)]];
        let z = vec![q(1, 2), q(-1, 4)];
        let c = q(1, 64); // extents 1/8 and √2/8 ≈ 0.1768
        let boxed = |w0: f64, w1: f64| [[0.5 - w0, 0.5 + w0], [-0.25 - w1, -0.25 + w1]];
        assert!(basin_inside(&p, &c, &z, &boxed(0.125, 0.18)).unwrap());
        // touching (axis 0: 0.5 ± 1/8 exactly) is inside, closed sets; a hair less is not
        assert!(basin_inside(&p, &c, &z, &boxed(0.125, 0.1768)).unwrap());
        assert!(!basin_inside(&p, &c, &z, &boxed(0.125, 0.1767)).unwrap());
        assert!(!basin_inside(&p, &c, &z, &boxed(0.1249999, 0.18)).unwrap());
        // a box off-centre on one side only
        let mut b = boxed(0.125, 0.18);
        b[1][1] = -0.25 + 0.17;
        assert!(!basin_inside(&p, &c, &z, &b).unwrap());
        // z* outside the box altogether
        assert!(!basin_inside(&p, &q(0, 1), &z, &[[0.6, 0.7], [-1.0, 1.0]]).unwrap());
        // not positive definite
        let bad = vec![vec![q(1, 1), q(2, 1)], vec![q(2, 1), q(1, 1)]];
        assert!(basin_inside(&bad, &c, &z, &boxed(1.0, 1.0)).is_err());
    }

    #[test]
    fn a_cover_tiles_its_region_and_gaps_overlaps_and_strays_do_not() {
        let region = [
            Interval::centered(-0.30122452251120196, 1.2e-2),
            Interval::centered(1.3787409407586122, 1.2e-2),
        ];
        let opts = CoverOptions {
            radius: 6e-3,
            min_radius: 6e-3,
            target: 1.0,
        };
        let c = cover(region, &opts, |_| Ok(0.5));
        let boxes = box_bounds(&c);
        assert_eq!(boxes.len(), 4);
        let r = [pair(region[0]), pair(region[1])];
        assert!(tiles_region(&boxes, &r).unwrap());
        // a box missing: a gap
        assert!(!tiles_region(&boxes[1..], &r).unwrap());
        // a box twice (the areas add up only if another is dropped): an overlap
        let mut twice = boxes.clone();
        twice[3] = twice[0].clone();
        assert!(!tiles_region(&twice, &r).unwrap());
        // a box moved by one ulp: a gap and an overlap, or a stray outside
        let mut moved = boxes.clone();
        moved[0].z[0][1] = moved[0].z[0][1].next_down();
        assert!(!tiles_region(&moved, &r).unwrap());
        let mut out = boxes.clone();
        out[0].z[0][0] = out[0].z[0][0].next_down();
        assert!(!tiles_region(&out, &r).unwrap());
        // the region claimed larger than the boxes
        let mut wide = r;
        wide[1][1] = wide[1][1].next_up();
        assert!(!tiles_region(&boxes, &wide).unwrap());
    }

    #[test]
    fn the_settings_survive_the_certificate_round_trip_and_bad_ones_are_named() {
        let s = ValidatedSettings::for_region(1.2e-2);
        let v = crate::cert::body::stringify_floats(serde_json::to_value(&s).unwrap());
        assert!(
            v["radius"].is_string(),
            "floats are written as decimal strings"
        );
        assert_eq!(read_settings(&v).unwrap(), s);
        // the force-free settings write no force bound (the committed certificate's bytes);
        // a forced one round-trips, a negative or NaN one is refused
        assert!(v.get("force_bound").is_none());
        let forced = ValidatedSettings {
            force_bound: 7e-4,
            ..s.clone()
        };
        let fv = crate::cert::body::stringify_floats(serde_json::to_value(&forced).unwrap());
        assert_eq!(read_settings(&fv).unwrap(), forced);
        for f in ["-1e-3", "NaN"] {
            let mut bad = fv.clone();
            bad["force_bound"] = json!(f);
            assert!(read_settings(&bad).unwrap_err().contains("force"), "{f}");
        }
        let mut bad = v.clone();
        bad["degree"] = json!(4);
        assert!(read_settings(&bad).unwrap_err().contains("degree 4"));
        let mut bad = v.clone();
        bad["h_max"] = json!("NaN");
        assert!(read_settings(&bad).unwrap_err().contains("h_max"));
        let mut bad = v;
        bad.as_object_mut().unwrap().remove("radius");
        assert!(
            read_settings(&bad)
                .unwrap_err()
                .contains("settings.radius is missing")
        );
    }
}
