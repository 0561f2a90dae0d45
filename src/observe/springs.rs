//! The spring forces of the paper's Fig. 3: on one constituent of the first spring colloid and
//! summed over its body, step by step.

use crate::bodies::{Bodies, RigidDim, SpringColloid};
use crate::error::Result;
use crate::geometry::Vector;
use crate::simulation::{Flow, Operation, Snapshot, Trigger};
use std::any::Any;

/// Records, at every step it acts, the spring force `F_S = -H (r - rbar)` (eq. 15) on the first
/// constituent of the first spring colloid and the sum of the spring forces over that body
/// (x and y): the series of the paper's Fig. 3. The sum is zero to round-off for the balanced
/// base. Acts on no other body type. Saved in checkpoints.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpringForces {
    /// Per step: force on constituent 0 (x, y) and the sum over the body (x, y).
    pub series: Vec<[f64; 4]>,
}

impl SpringForces {
    /// An empty series.
    pub fn new() -> Self {
        Self::default()
    }
}

impl<D: RigidDim> Operation<D> for SpringForces {
    fn trigger(&self) -> Trigger {
        Trigger::every(1)
    }

    fn kind(&self) -> &'static str {
        "springs"
    }

    fn needs_virial(&self) -> bool {
        false
    }

    crate::whole_state!();

    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        let set = (s.body_set as &dyn Any).downcast_ref::<Bodies<SpringColloid<D>>>();
        if let Some(c) = set.and_then(|b| b.bodies.first()) {
            let (f0, sum) = (c.spring_forces()[0], c.spring_force_sum());
            self.series
                .push([f0.get(0), f0.get(1), sum.get(0), sum.get(1)]);
        }
        Ok(Flow::Continue)
    }
}
