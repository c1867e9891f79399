//! An adaptive cover of a region of `z` by boxes, each with a proven bound (issue 15, item 4):
//! the region is tiled by boxes of a starting radius, every box's bound is computed (in
//! parallel), and a box whose bound exceeds the target, or whose enclosure fails, is split into
//! four and tried again, down to a smallest radius; what still fails there is reported, never
//! dropped. For the biped the bound is the proven fit residual over the box
//! (`ValidatedGait::stride_models` + `RationalMap::residual_models`), and the cover's largest
//! bound is `e_p^valid` (`proofs/validated-numerics.md` §11).
//!
//! Tiling: the edges of a row of boxes are computed once and shared by the neighbours, and a
//! split uses the float midpoint of its box for all four children, so the closed boxes' union
//! is the whole region (no float gap between neighbours).

use super::Interval;
use rayon::prelude::*;

/// How to cover.
#[derive(Clone, Copy, Debug)]
pub struct CoverOptions {
    /// Half-width of the first tiling's boxes: the region is divided evenly into the fewest
    /// boxes of half-width at most `radius·(1 + 10⁻⁹)` (the slack absorbs the outward rounding
    /// of a region whose width is a whole multiple of `2·radius`).
    pub radius: f64,
    /// Boxes are not split below this half-width.
    pub min_radius: f64,
    /// A box is accepted when its bound is at most this.
    pub target: f64,
}

/// A box with its bound (`bound ≤ target`).
#[derive(Clone, Debug, PartialEq)]
pub struct Covered {
    pub z: [Interval; 2],
    pub bound: f64,
}

/// A box at the smallest radius that could not be accepted, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    pub z: [Interval; 2],
    pub why: String,
}

/// The result of [`cover`].
#[derive(Clone, Debug, PartialEq)]
pub struct Cover {
    pub accepted: Vec<Covered>,
    pub refused: Vec<Refused>,
    /// Boxes whose bound was computed (accepted, split or refused).
    pub evaluated: usize,
}

impl Cover {
    /// Every part of the region is in an accepted box.
    pub fn complete(&self) -> bool {
        self.refused.is_empty()
    }

    /// The largest accepted bound — the bound over the whole region — when the cover is
    /// complete.
    pub fn bound(&self) -> Option<f64> {
        self.complete()
            .then(|| self.accepted.iter().map(|c| c.bound).fold(0.0, f64::max))
    }
}

/// The fewest boxes of half-width ≤ `radius·(1 + 10⁻⁹)` across `width` (at least one).
fn tiles(width: f64, radius: f64) -> usize {
    ((width / (2.0 * radius) * (1.0 - 1e-9)).ceil() as usize).max(1)
}

/// `n` boxes' shared edges over `[lo, hi]`.
fn edges(x: Interval, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|i| match i {
            0 => x.lo(),
            _ if i == n => x.hi(),
            _ => x.lo() + (x.hi() - x.lo()) * (i as f64 / n as f64),
        })
        .collect()
}

/// The four children of a box, split at its float midpoint.
fn split(z: [Interval; 2]) -> [[Interval; 2]; 4] {
    let m = z.map(|x| x.mid());
    let halves = |k: usize| {
        [
            Interval::new(z[k].lo(), m[k]),
            Interval::new(m[k], z[k].hi()),
        ]
    };
    let (a, b) = (halves(0), halves(1));
    [[a[0], b[0]], [a[1], b[0]], [a[0], b[1]], [a[1], b[1]]]
}

/// Cover `region` with boxes whose `bound` is at most `opts.target` (see the module comment).
/// `bound(z)` must hold for every point of `z` (an error: no bound for this box). Boxes are
/// evaluated in parallel, generation by generation; the result's order is deterministic.
pub fn cover<F>(region: [Interval; 2], opts: &CoverOptions, bound: F) -> Cover
where
    F: Fn([Interval; 2]) -> Result<f64, String> + Sync,
{
    let n = region.map(|x| tiles(x.width(), opts.radius));
    let (e0, e1) = (edges(region[0], n[0]), edges(region[1], n[1]));
    let mut todo: Vec<[Interval; 2]> = (0..n[1])
        .flat_map(|j| {
            let (e0, e1) = (&e0, &e1);
            (0..n[0]).map(move |i| {
                [
                    Interval::new(e0[i], e0[i + 1]),
                    Interval::new(e1[j], e1[j + 1]),
                ]
            })
        })
        .collect();
    let mut out = Cover {
        accepted: Vec::new(),
        refused: Vec::new(),
        evaluated: 0,
    };
    while !todo.is_empty() {
        let results: Vec<([Interval; 2], Result<f64, String>)> =
            todo.par_iter().map(|&z| (z, bound(z))).collect();
        out.evaluated += results.len();
        let mut next = Vec::new();
        for (z, b) in results {
            let why = match b {
                Ok(u) if u <= opts.target => {
                    out.accepted.push(Covered { z, bound: u });
                    continue;
                }
                Ok(u) => format!("bound {u:e} above the target {:e}", opts.target),
                Err(e) => e,
            };
            let r = z[0].rad().max(z[1].rad());
            if 0.5 * r >= opts.min_radius {
                next.extend(split(z));
            } else {
                out.refused.push(Refused { z, why });
            }
        }
        todo = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bound with the dependency effect: `|g(Z)|` for `g(z) = 4 z₀ (1 − z₀) z₁`, evaluated
    /// naively (`z₀` twice), so the bound of a box exceeds `g`'s range by about its width and
    /// falls as boxes shrink; the true maximum over `[0, 1] × [0.5, 1]` is `1` at `(½, 1)`.
    fn naive(z: [Interval; 2]) -> Result<f64, String> {
        let g = Interval::point(4.0) * z[0] * (Interval::ONE - z[0]) * z[1];
        Ok(g.mag())
    }

    fn region() -> [Interval; 2] {
        [Interval::new(0.0, 1.0), Interval::new(0.5, 1.0)]
    }

    #[test]
    fn a_region_a_whole_number_of_boxes_wide_gets_that_many_boxes() {
        // z* ± 6·10⁻³ at r = 3·10⁻³ (the session-12 cover): the outward-rounded width is a few
        // ulps above 4r, which a bare `ceil` turned into 3 × 3 boxes
        let z = [-0.30122452251120196, 1.3787409407586122];
        let (w, r) = (6e-3, 3e-3);
        let region = z.map(|c| Interval::centered(c, w));
        assert!(region[0].width() > 2.0 * w, "the region is rounded outward");
        let opts = CoverOptions {
            radius: r,
            min_radius: r,
            target: f64::INFINITY,
        };
        let c = cover(region, &opts, |_| Ok(0.0));
        assert_eq!(c.accepted.len(), 4);
        for b in &c.accepted {
            assert!(b.z.iter().all(|x| x.rad() <= r * (1.0 + 1e-9)), "{:?}", b.z);
        }
        // a hair wider than a whole number of boxes still gets the extra row and column
        assert_eq!(tiles(4.0 * r * (1.0 + 1e-6), r), 3);
        assert_eq!(tiles(4.0 * r, r), 2);
        assert_eq!(tiles(0.0, r), 1);
    }

    #[test]
    fn the_cover_tiles_the_region_refines_where_needed_and_holds_the_maximum() {
        let opts = CoverOptions {
            radius: 0.125,
            min_radius: 1e-3,
            target: 1.05,
        };
        let c = cover(region(), &opts, naive);
        assert!(c.complete(), "{:?}", c.refused);
        let area: f64 = c
            .accepted
            .iter()
            .map(|b| b.z[0].width() * b.z[1].width())
            .sum();
        assert!((area - 0.5).abs() < 1e-12, "area {area}");
        // every sampled point of the region is in an accepted box, and the bound there holds g
        for i in 0..=40 {
            for j in 0..=20 {
                let p = [i as f64 / 40.0, 0.5 + j as f64 / 40.0];
                let holder = c
                    .accepted
                    .iter()
                    .find(|b| b.z[0].contains(p[0]) && b.z[1].contains(p[1]))
                    .unwrap_or_else(|| panic!("{p:?} is in no box"));
                let g = 4.0 * p[0] * (1.0 - p[0]) * p[1];
                assert!(g <= holder.bound, "{p:?}: g = {g} above {}", holder.bound);
            }
        }
        let b = c.bound().unwrap();
        assert!((1.0..=1.05).contains(&b), "cover bound {b}");
        // refined near the maximum, not far from it (there the first boxes already pass)
        let radius_at = |p: [f64; 2]| {
            c.accepted
                .iter()
                .find(|b| b.z[0].contains(p[0]) && b.z[1].contains(p[1]))
                .map(|b| b.z[0].rad())
                .unwrap()
        };
        assert!(radius_at([0.5, 0.99]) < 0.03, "{}", radius_at([0.5, 0.99]));
        assert!(
            radius_at([0.02, 0.52]) > 0.06,
            "{}",
            radius_at([0.02, 0.52])
        );
        assert!(c.evaluated > c.accepted.len());
        // deterministic
        assert_eq!(c, cover(region(), &opts, naive));
    }

    /// A target below the true maximum cannot be met: the boxes at the maximum are refused at
    /// the smallest radius, with the reason, the cover is incomplete and has no bound; a box
    /// whose enclosure fails is split and then refused with the enclosure's message.
    #[test]
    fn what_cannot_be_covered_is_refused_not_dropped() {
        let opts = CoverOptions {
            radius: 0.25,
            min_radius: 0.01,
            target: 0.99,
        };
        let c = cover(region(), &opts, naive);
        assert!(!c.complete() && c.bound().is_none());
        assert!(
            c.refused
                .iter()
                .any(|r| r.z[0].contains(0.5) && r.z[1].contains(1.0))
        );
        assert!(c.refused.iter().all(|r| r.why.contains("above the target")));
        assert!(c.refused.iter().all(|r| r.z[0].rad() < 0.02));
        let failing = |z: [Interval; 2]| {
            if z[0].contains(0.3) && z[1].contains(0.7) {
                Err("no a-priori box".to_string())
            } else {
                naive(z)
            }
        };
        let c = cover(
            region(),
            &CoverOptions {
                target: 1.1,
                ..opts
            },
            failing,
        );
        assert!(!c.refused.is_empty());
        assert!(
            c.refused
                .iter()
                .all(|r| r.why == "no a-priori box" && r.z[0].contains(0.3))
        );
    }
}
