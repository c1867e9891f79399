//! The one trait every movement primitive implements: a stride map `z ↦ ρ(z, w)`.
//!
//! A polynomial primitive of a library, a sampled fit and the biped's true restricted
//! Poincaré map are all just implementations; the simulator and the sampler only see this.

use crate::biped::force::SegmentForce;
use crate::biped::{Biped, ConstantForce, Fell, Gait, StepOptions, stride};
use std::sync::Arc;

/// Why a stride produced no state.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepFailure {
    #[error("the robot fell: {0}")]
    Fell(#[from] Fell),
    #[error("bad input: {0}")]
    Input(String),
}

pub trait Primitive: Send + Sync {
    fn name(&self) -> &str;
    /// Dimension of the state z.
    fn dim(&self) -> usize;
    /// Dimension of the disturbance input w.
    fn input_dim(&self) -> usize;
    fn fixed_point(&self) -> Vec<f64>;
    /// One stride: `out = ρ(z, w)`.
    fn step(&self, z: &[f64], w: &[f64], out: &mut [f64]) -> Result<(), StepFailure>;
}

impl Primitive for crate::sim::SimPrimitive {
    fn name(&self) -> &str {
        &self.name
    }
    fn dim(&self) -> usize {
        self.center.len()
    }
    fn input_dim(&self) -> usize {
        self.center.len()
    }
    fn fixed_point(&self) -> Vec<f64> {
        self.center.clone()
    }
    /// The polynomial map with an additive disturbance: `ρ(z) + w`.
    fn step(&self, z: &[f64], w: &[f64], out: &mut [f64]) -> Result<(), StepFailure> {
        let n = self.center.len();
        if z.len() != n || w.len() != n || out.len() != n {
            return Err(StepFailure::Input(format!("expected {n}-vectors")));
        }
        self.step_polynomial(z, out);
        for (o, d) in out.iter_mut().zip(w) {
            *o += d;
        }
        Ok(())
    }
}

/// A gait of the biped as a primitive: `z = (q̇1, q̇2)` at the pre-impact instant, `w` a
/// horizontal force on the pelvis (N, world frame): a constant one (`w = (F_x, F_y)`), or, when
/// `force_segments = K > 1`, a piecewise-constant profile `w = (F_x,0, F_y,0, …)` on `K`
/// segments of `segment_time` seconds (the last to the end of the stride; see
/// [`crate::biped::force::SegmentForce`]).
#[derive(Clone, Debug)]
pub struct BipedGait {
    pub biped: Arc<Biped>,
    pub gait: Gait,
    pub options: StepOptions,
    pub force_segments: usize,
    pub segment_time: f64,
}

impl Primitive for BipedGait {
    fn name(&self) -> &str {
        &self.gait.name
    }
    fn dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        2 * self.force_segments.max(1)
    }
    fn fixed_point(&self) -> Vec<f64> {
        self.gait.fixed_point.to_vec()
    }
    fn step(&self, z: &[f64], w: &[f64], out: &mut [f64]) -> Result<(), StepFailure> {
        let k = self.force_segments.max(1);
        if z.len() != 2 || out.len() != 2 || (w.len() != 2 && w.len() != 2 * k) {
            return Err(StepFailure::Input(format!(
                "the biped's z is a 2-vector and its force a 2-vector or a {k}-segment profile"
            )));
        }
        if !w.iter().all(|x| x.is_finite()) {
            return Err(StepFailure::Input("the force is not finite".into()));
        }
        let r = if w.len() == 2 {
            stride(
                &self.biped,
                &self.gait.steps,
                [z[0], z[1]],
                &ConstantForce([w[0], w[1]]),
                &self.options,
            )?
        } else {
            let f = SegmentForce::new(
                self.segment_time,
                w.chunks(2).map(|c| [c[0], c[1]]).collect(),
            )
            .map_err(StepFailure::Input)?;
            stride(
                &self.biped,
                &self.gait.steps,
                [z[0], z[1]],
                &f,
                &self.options,
            )?
        };
        out.copy_from_slice(&r.z);
        Ok(())
    }
}
