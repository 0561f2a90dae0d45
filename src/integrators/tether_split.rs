//! Sub-stepped tethers around any integrator.

use super::{Integrator, IntegratorKind, StepParts, Tethers};
use crate::error::Result;
use crate::error::invalid;
use crate::geometry::Dim;

/// A multiple-time-step splitting (r-RESPA, Tuckerman, Berne and Martyna, J. Chem. Phys. 97,
/// 1990, 1992) for the stiff tethers of spring colloids (eq. 15): the inner integrator's step
/// is unchanged for everything but the tethers, which are integrated inside the step's drift
/// with `substeps` velocity-Verlet substeps of `dt / substeps` (the constituents under their
/// springs alone, the sites following the fit or the base's own motion). Composes with any
/// inner integrator and any body set (bodies without tethers ignore it).
///
/// Why: velocity Verlet on a harmonic mode of frequency `w` samples
/// `<v^2> = (1 - w^2 dt^2 / 4) w^2 <x^2>` (so, at equal kinetic temperature, the springs are
/// stretched `1 / (1 - w^2 dt^2 / 4)` times too much in energy): 7.5 % at the paper's
/// `H = 3000`, `dt = 0.01` (`w dt = 0.548`), and unstable beyond `w dt = 2`. With `n`
/// substeps the error is `w^2 dt^2 / (4 n^2)` and the limit `w dt < 2 n`.
///
/// ```
/// use dpd_core::prelude::*;
/// // the paper's tethers (H = 3000, m = 1) at dt = 0.01 for a harmonic error of 1e-3: 9 substeps
/// let n = TetherSplit::<Shardlow>::substeps_for(3000.0, 1.0, 0.01, 1e-3)?;
/// assert_eq!(n, 9);
/// let boundary = Periodic::<D2>::cube(6.0)?;
/// let spec = SuspensionSpec { n_bodies: 3, ..SuspensionSpec::new(SiteLayout::square(0.25)?) };
/// let (particles, bodies) = spec.springs(&boundary)?;
/// let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?)
///     .bodies(bodies)
///     .integrator(TetherSplit::new(Shardlow::new(), n)?)
///     .build()?;
/// sim.run(10)?;
/// assert!(TetherSplit::new(Shardlow::new(), 0).is_err());
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct TetherSplit<I> {
    inner: I,
    substeps: u32,
}

impl<I> TetherSplit<I> {
    /// `inner` with `substeps` (at least 1) tether substeps per step.
    pub fn new(inner: I, substeps: u32) -> Result<Self> {
        if substeps == 0 {
            return Err(invalid("substeps", "0", "must be at least 1"));
        }
        Ok(Self { inner, substeps })
    }

    /// The smallest number of substeps that keeps the harmonic error
    /// `w^2 h^2 / 4` (with `h = dt / n`, `w = sqrt(stiffness / mass)`) below `tolerance`.
    pub fn substeps_for(stiffness: f64, mass: f64, dt: f64, tolerance: f64) -> Result<u32> {
        for (name, v) in [
            ("stiffness", stiffness),
            ("mass", mass),
            ("dt", dt),
            ("tolerance", tolerance),
        ] {
            crate::error::positive(name, v)?;
        }
        let w_dt = (stiffness / mass).sqrt() * dt;
        let n = (0.5 * w_dt / tolerance.sqrt()).ceil().max(1.0);
        if n > f64::from(u32::MAX) {
            return Err(invalid(
                "tolerance",
                format!("{tolerance}"),
                "needs more substeps than fit in a u32",
            ));
        }
        Ok(n as u32)
    }

    /// The inner integrator.
    pub fn inner(&self) -> &I {
        &self.inner
    }

    /// Substeps per step.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }
}

impl<D: Dim, I: Integrator<D> + Clone + 'static> Integrator<D> for TetherSplit<I> {
    fn name(&self) -> String {
        format!("{}+tethers/{}", self.inner.name(), self.substeps)
    }

    fn kind(&self) -> Option<IntegratorKind> {
        self.inner.kind().map(|k| IntegratorKind {
            tethers: Tethers::Substeps(self.substeps),
            ..k
        })
    }

    fn prepare(&mut self, s: StepParts<'_, D>) -> Result<()> {
        s.bodies.set_tether_substeps(self.substeps)?;
        self.inner.prepare(s)
    }

    fn step(&mut self, s: StepParts<'_, D>) -> Result<()> {
        self.inner.step(s)
    }
}
