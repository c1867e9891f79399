//! Built-in example maps, so that the tool can be tried without writing any input.

/// `(name, map, fixed point, description)`; maps in the syntax of [`crate::expr`].
pub const EXAMPLES: &[(&str, &str, &str, &str)] = &[
    (
        "scalar-quadratic",
        "1/2*x0 + x0^2",
        "0",
        "x⁺ = x/2 + x²; with V = x² the exact basin level tends to 1/4 as λ → 1",
    ),
    (
        "planar-quadratic",
        "0.5*x0 + 0.2*x1 + 0.6*x0^2 - 0.3*x0*x1; -0.1*x0 + 0.4*x1 + 0.5*x1^2 + 0.4*x0*x1",
        "0,0",
        "a 2-D quadratic map with a stable fixed point at the origin",
    ),
    (
        "planar-cubic",
        "0.55*x0 + 0.25*x1 + 0.4*x0^2 - 0.2*x0*x1 + 0.3*x1^3 - 0.5*x0^3; -0.15*x0 + 0.45*x1 + 0.3*x1^2 + 0.35*x0*x1 - 0.4*x0^2*x1",
        "0,0",
        "a 2-D cubic map (the benchmark problem): a restricted Poincaré map of the shape the biped's fits take",
    ),
];

pub fn find(name: &str) -> Option<(&'static str, &'static str, &'static str)> {
    EXAMPLES
        .iter()
        .find(|(n, ..)| *n == name)
        .map(|(_, m, z, d)| (*m, *z, *d))
}
