//! An SVG figure in the style of the paper's Fig. 4: the basins B_p as dashed ellipses, the set
//! M(μ^N̄0 ω) shaded, the fixed points, and trajectory points coloured by the active primitive.
//! Two-dimensional states only.

use super::System;
use std::fmt::Write;

const COLORS: [&str; 6] = [
    "#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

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
    let (w, h, m) = (640.0, 560.0, 60.0);
    let sx = |x: f64| m + (x - x0) / (x1 - x0) * (w - 2.0 * m);
    let sy = |y: f64| h - m - (y - y0) / (y1 - y0) * (h - 2.0 * m);
    let path = |pts: &[(f64, f64)]| {
        let mut d = String::new();
        for (i, (x, y)) in pts.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.2},{:.2} ",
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
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="24" text-anchor="middle" font-size="15">{title}</text>"#,
        w / 2.0
    );
    // Shaded M(μ^N̄0 ω).
    for p in &sys.prims {
        let e = ellipse(&p.center, &p.p, sys.reach, 128);
        let _ = writeln!(
            s,
            r##"<path d="{}" fill="#999999" fill-opacity="0.35" stroke="none"/>"##,
            path(&e)
        );
    }
    // Basins.
    for (k, (p, e)) in sys.prims.iter().zip(&basins).enumerate() {
        let c = COLORS[k % COLORS.len()];
        let _ = writeln!(
            s,
            r#"<path d="{}" fill="none" stroke="{c}" stroke-width="2" stroke-dasharray="8,5"/>"#,
            path(e)
        );
        let (cx, cy) = (sx(p.center[0]), sy(p.center[1]));
        let _ = writeln!(
            s,
            r#"<path d="M{:.1},{:.1} l8,8 m-8,0 l8,-8" stroke="{c}" stroke-width="2" transform="translate(-4,-4)"/>"#,
            cx, cy
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" fill="{c}">B of {} (dashed)</text>"#,
            m + 10.0,
            m + 10.0 + 18.0 * k as f64,
            p.name
        );
    }
    let k = sys.prims.len();
    let _ = writeln!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="14" height="10" fill="#999999" fill-opacity="0.35"/><text x="{:.1}" y="{:.1}">M(μ^N̄0 ω), the certified reach</text>"##,
        m + 10.0,
        m + 1.0 + 18.0 * k as f64,
        m + 30.0,
        m + 10.0 + 18.0 * k as f64
    );
    // Trajectory points.
    for t in traces {
        for (sigma, z) in t {
            let _ = writeln!(
                s,
                r#"<circle cx="{:.2}" cy="{:.2}" r="2.2" fill="{}" fill-opacity="0.8"/>"#,
                sx(z[0]),
                sy(z[1]),
                COLORS[sigma % COLORS.len()]
            );
        }
    }
    // Axes.
    let _ = writeln!(
        s,
        r#"<rect x="{m}" y="{m}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        w - 2.0 * m,
        h - 2.0 * m
    );
    for i in 0..=4 {
        let fx = x0 + (x1 - x0) * i as f64 / 4.0;
        let fy = y0 + (y1 - y0) * i as f64 / 4.0;
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{fx:.3}</text>"#,
            sx(fx),
            h - m + 18.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{fy:.3}</text>"#,
            m - 6.0,
            sy(fy) + 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">z₁ (q̇1, rad/s)</text>"#,
        w / 2.0,
        h - 16.0
    );
    let _ = writeln!(
        s,
        r#"<text x="16" y="{}" text-anchor="middle" transform="rotate(-90 16 {})">z₂ (q̇2, rad/s)</text>"#,
        h / 2.0,
        h / 2.0
    );
    s.push_str("</svg>\n");
    Some(s)
}
