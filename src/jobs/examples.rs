//! `safeswitch examples`: the built-in example maps (for `roa --example`).

use super::Report;
use serde::Serialize;
use std::fmt;

/// One built-in example map.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct Example {
    pub name: String,
    pub about: String,
    /// The map, components separated by ';', exact coefficients.
    pub map: String,
    /// The fixed point, comma separated.
    pub fixed_point: String,
}

/// The list `examples` prints.
#[derive(Clone, Debug, Serialize)]
pub struct ExamplesReport {
    pub examples: Vec<Example>,
}

/// The built-in example maps.
pub fn examples() -> ExamplesReport {
    ExamplesReport {
        examples: crate::examples::EXAMPLES
            .iter()
            .map(|(name, map, z, about)| Example {
                name: name.to_string(),
                about: about.to_string(),
                map: map.to_string(),
                fixed_point: z.to_string(),
            })
            .collect(),
    }
}

impl fmt::Display for ExamplesReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for e in &self.examples {
            writeln!(
                f,
                "{}\n    {}\n    map: {}\n    fixed point: {}",
                e.name, e.about, e.map, e.fixed_point
            )?;
        }
        Ok(())
    }
}

impl Report for ExamplesReport {}
