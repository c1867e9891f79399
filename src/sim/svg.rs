//! An SVG figure in the style of the paper's Fig. 4: the basins B_p as dashed ellipses, the
//! certified reach M(μ^N̄0 ω) of each primitive lightly filled in its colour, the start set
//! ∩p Mp(ω) dotted, the fixed points, and trajectory points coloured by the active primitive,
//! the points of one run joined in order by a thin line; points that left ∩p int Bp are red
//! crosses drawn above everything. The legend sits to the right of the plot area, one sample
//! per entry. Two-dimensional states only.
//!
//! Element conventions (the tests read them): the plot area is `<rect id="plot-area" …>`, the
//! legend `<g id="legend" transform="translate(X,Y)">` holding one `<g class="entry">` per entry
//! (a sample element, then its `<text>`), tick labels `<text class="tick" …>`.

use super::System;
use std::fmt::Write;

const COLORS: [&str; 6] = [
    "#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

/// `x` rounded to 3 significant digits, without trailing zeros (`1`, `0.123`, `1.23e+04`).
pub fn sig3(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if !(-3..6).contains(&e) {
        return format!("{x:.2e}");
    }
    let digits = (2 - e).max(0) as usize;
    let t = format!("{x:.digits$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// Tick values covering `[lo, hi]` with a step of 1, 2 or 5 × 10^k (about `target` ticks), and
/// the number of decimals that prints the step exactly.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
    let span = (hi - lo).abs().max(1e-12);
    let raw = span / target.max(1) as f64;
    let k = raw.log10().floor();
    let base = 10f64.powf(k);
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * base)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * base);
    let decimals = (-(step.log10().floor()) as i32).max(0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let ticks = (first..=last).map(|i| i as f64 * step).collect();
    (ticks, decimals)
}

fn tick_text(v: f64, decimals: usize) -> String {
    let t = format!("{v:.decimals$}");
    if t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.') {
        t[1..].to_string()
    } else {
        t
    }
}

/// XML-escapes a text.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Points of the ellipse `(z − c)ᵀP(z − c) = level` (P 2×2 row-major).
fn ellipse(center: &[f64], p: &[f64], level: f64, k: usize) -> Vec<(f64, f64)> {
    // P = L Lᵀ; z = c + √level · L⁻ᵀ u.
    let l11 = p[0].sqrt();
    let l21 = p[2] / l11;
    let l22 = (p[3] - l21 * l21).max(1e-300).sqrt();
    (0..=k)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / k as f64;
            let (u0, u1) = (t.cos() * level.sqrt(), t.sin() * level.sqrt());
            // Solve Lᵀ y = u: [l11 l21; 0 l22] y = u.
            let y1 = u1 / l22;
            let y0 = (u0 - l21 * y1) / l11;
            (center[0] + y0, center[1] + y1)
        })
        .collect()
}

/// A legend being built: entries stacked downwards from the origin of its group.
struct Legend {
    body: String,
    rows: usize,
}

impl Legend {
    fn entry(&mut self, sample: &str, label: &str) {
        let y = 18.0 * self.rows as f64;
        let _ = writeln!(
            self.body,
            r#"<g class="entry" transform="translate(0,{y:.0})">{sample}<text x="30" y="4">{}</text></g>"#,
            escape(label)
        );
        self.rows += 1;
    }
}

/// Renders the figure. `traces` are runs: the active primitive and state after each stride.
pub fn figure(sys: &System, traces: &[Vec<(usize, Vec<f64>)>], title: &str) -> Option<String> {
    if sys.n != 2 {
        return None;
    }
    let basins: Vec<Vec<(f64, f64)>> = sys
        .prims
        .iter()
        .map(|p| ellipse(&p.center, &p.p, p.level, 256))
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in basins.iter().flatten() {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let pad = 0.05 * (x1 - x0).max(y1 - y0);
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    // Plot area [ml, ml + pw] × [mt, mt + ph]; the legend to its right.
    let (ml, mt, pw, ph) = (84.0, 50.0, 460.0, 440.0);
    let (w, h) = (ml + pw + 300.0, mt + ph + 62.0);
    let sx = |x: f64| ml + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| mt + ph - (y - y0) / (y1 - y0) * ph;
    let path = |pts: &[(f64, f64)]| {
        let mut d = String::new();
        for (i, (x, y)) in pts.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.1},{:.1} ",
                if i == 0 { "M" } else { "L" },
                sx(*x),
                sy(*y)
            );
        }
        d.push('Z');
        d
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="13">"#
    );
    let _ = writeln!(
        s,
        r#"<defs><clipPath id="clip"><rect x="{ml}" y="{mt}" width="{pw}" height="{ph}"/></clipPath></defs>"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="28" text-anchor="middle" font-size="15">{}</text>"#,
        ml + pw / 2.0,
        escape(title)
    );
    let _ = writeln!(s, r#"<g clip-path="url(#clip)">"#);
    // The certified reach M_p(μ^N̄0 ω), lightly filled in each primitive's colour.
    for (k, p) in sys.prims.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let e = ellipse(&p.center, &p.p, sys.reach, 128);
        let _ = writeln!(
            s,
            r#"<path d="{}" fill="{c}" fill-opacity="0.08" stroke="{c}" stroke-width="1" stroke-opacity="0.7"/>"#,
            path(&e)
        );
    }
    // The start set ∩p Mp(ω), dotted black.
    let start: Vec<(f64, f64)> = (0..96)
        .filter_map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 96.0;
            sys.ray_point(0, &[t.cos(), t.sin()], 1.0)
                .map(|z| (z[0], z[1]))
        })
        .collect();
    if start.len() > 2 {
        let _ = writeln!(
            s,
            r#"<path d="{}" fill="none" stroke="black" stroke-width="1.2" stroke-dasharray="1.5,3"/>"#,
            path(&start)
        );
    }
    // Basins, dashed.
    for (k, e) in basins.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let _ = writeln!(
            s,
            r#"<path d="{}" fill="none" stroke="{c}" stroke-width="2" stroke-dasharray="8,5"/>"#,
            path(e)
        );
    }
    // Trajectories: each run's points joined in order by a thin line, then the points.
    let mut escapes = Vec::new();
    for t in traces {
        let mut pts = Vec::new();
        for (sigma, z) in t {
            if !(z[0].is_finite() && z[1].is_finite()) {
                continue;
            }
            if sys.basin_ratio(z) >= 1.0 {
                escapes.push((z[0], z[1]));
            }
            pts.push((*sigma, sx(z[0]), sy(z[1])));
        }
        if pts.len() > 1 {
            let line: Vec<String> = pts
                .iter()
                .map(|(_, x, y)| format!("{x:.1},{y:.1}"))
                .collect();
            let _ = writeln!(
                s,
                r##"<polyline points="{}" fill="none" stroke="#444444" stroke-width="0.6" stroke-opacity="0.5"/>"##,
                line.join(" ")
            );
        }
        for (sigma, x, y) in pts {
            let _ = writeln!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="2.2" fill="{}" fill-opacity="0.85"/>"#,
                COLORS[sigma % COLORS.len()]
            );
        }
    }
    // Fixed points: diamonds in the primitive's colour with a black edge.
    let diamond = |x: f64, y: f64, c: &str| {
        format!(
            r#"<path d="M{:.1},{:.1} l5,5 l-5,5 l-5,-5 Z" fill="{c}" stroke="black" stroke-width="0.8"/>"#,
            x,
            y - 5.0
        )
    };
    for (k, p) in sys.prims.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let _ = writeln!(s, "{}", diamond(sx(p.center[0]), sy(p.center[1]), c));
    }
    s.push_str("</g>\n");
    // Escapes: red crosses with a white halo, above everything, clamped to the plot area.
    let cross = |x: f64, y: f64| {
        let d = format!("M{:.1},{:.1} l12,12 m-12,0 l12,-12", x - 6.0, y - 6.0);
        format!(
            r##"<g class="escape"><path d="{d}" stroke="white" stroke-width="5"/><path d="{d}" stroke="#ff0000" stroke-width="2.5"/></g>"##
        )
    };
    for (x, y) in &escapes {
        let cx = sx(*x).clamp(ml, ml + pw);
        let cy = sy(*y).clamp(mt, mt + ph);
        let _ = writeln!(s, "{}", cross(cx, cy));
    }
    // Axes and nice ticks.
    let _ = writeln!(
        s,
        r#"<rect id="plot-area" x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let (xt, xd) = nice_ticks(x0, x1, 7);
    for v in xt {
        let x = sx(v);
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{0}" x2="{x:.1}" y2="{1}" stroke="black"/><text class="tick" x="{x:.1}" y="{2}" text-anchor="middle">{3}</text>"#,
            mt + ph,
            mt + ph + 5.0,
            mt + ph + 19.0,
            tick_text(v, xd)
        );
    }
    let (yt, yd) = nice_ticks(y0, y1, 7);
    for v in yt {
        let y = sy(v);
        let _ = writeln!(
            s,
            r#"<line x1="{0}" y1="{y:.1}" x2="{ml}" y2="{y:.1}" stroke="black"/><text class="tick" x="{1}" y="{2:.1}" text-anchor="end">{3}</text>"#,
            ml - 5.0,
            ml - 8.0,
            y + 4.0,
            tick_text(v, yd)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">z₁ (q̇1, rad/s)</text>"#,
        ml + pw / 2.0,
        mt + ph + 44.0
    );
    let ly = mt + ph / 2.0;
    let _ = writeln!(
        s,
        r#"<text x="20" y="{ly}" text-anchor="middle" transform="rotate(-90 20 {ly})">z₂ (q̇2, rad/s)</text>"#
    );
    // Legend, right of the plot area.
    let mut lg = Legend {
        body: String::new(),
        rows: 0,
    };
    for (k, p) in sys.prims.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        lg.entry(
            &format!(
                r#"<line x1="0" y1="0" x2="24" y2="0" stroke="{c}" stroke-width="2" stroke-dasharray="8,5"/>"#
            ),
            &format!("basin B of {}", p.name),
        );
    }
    for (k, p) in sys.prims.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        lg.entry(
            &format!(
                r#"<rect x="0" y="-6" width="24" height="12" fill="{c}" fill-opacity="0.08" stroke="{c}" stroke-opacity="0.7"/>"#
            ),
            &format!("certified reach M(μ^N̄0 ω), {}", p.name),
        );
    }
    lg.entry(
        r#"<line x1="0" y1="0" x2="24" y2="0" stroke="black" stroke-width="1.2" stroke-dasharray="1.5,3"/>"#,
        "start set ∩p Mp(ω)",
    );
    for (k, p) in sys.prims.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        lg.entry(
            &diamond(12.0, 0.0, c),
            &format!("fixed point of {}", p.name),
        );
    }
    for (k, p) in sys.prims.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        lg.entry(
            &format!(r#"<circle cx="12" cy="0" r="2.6" fill="{c}"/>"#),
            &format!("z after a stride of {}", p.name),
        );
    }
    lg.entry(
        r##"<line x1="0" y1="0" x2="24" y2="0" stroke="#444444" stroke-width="0.8"/>"##,
        "one run, in stride order",
    );
    lg.entry(
        &cross(12.0, 0.0),
        &format!("left ∩p int Bp ({} points)", escapes.len()),
    );
    let _ = writeln!(
        s,
        "<g id=\"legend\" transform=\"translate({},{})\" font-size=\"12\">\n{}</g>",
        ml + pw + 18.0,
        mt + 8.0,
        lg.body
    );
    s.push_str("</svg>\n");
    Some(s)
}
