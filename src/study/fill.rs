//! How much solvent a suspension holds: the pressure-matched fill.
//!
//! A suspension in osmotic equilibrium with a reservoir of pure solvent has the reservoir's
//! pressure plus the colloids' osmotic pressure. For bodies that should be hard spheres of
//! radius `r_h`, that is `P = P_0 + n kBT Z(phi_h)` with `n` the bodies' number density and
//! `Z` the hard-sphere compressibility factor ([`hard_sphere_compressibility`]). One excluded
//! volume per body (the excess volume of one body's g(q), `bodies.excluded_volume`) counts the
//! exclusion shells of two bodies closer than twice the exclusion radius twice, and underfills
//! the solvent of a dense suspension; [`pressure_matched_fill`] finds, per fraction, the
//! excluded volume whose solvent gives the target pressure, by the secant method on short
//! runs of the scene itself.

use crate::error::{Result, invalid};
use crate::observe::Estimate;
use crate::scene::Scene;

/// `Z = P / (n kBT)` of hard spheres at packing fraction `phi`: Carnahan-Starling in 3D,
/// `(1 + phi + phi^2 - phi^3) / (1 - phi)^3` (J. Chem. Phys. 51, 635, 1969), and Henderson's
/// `(1 + phi^2 / 8) / (1 - phi)^2` for hard disks in 2D (Mol. Phys. 30, 971, 1975).
pub fn hard_sphere_compressibility(dim: usize, phi: f64) -> Result<f64> {
    if !(0.0..1.0).contains(&phi) {
        return Err(invalid("phi", phi, "must lie in [0, 1)"));
    }
    Ok(match dim {
        2 => (1.0 + phi * phi / 8.0) / ((1.0 - phi) * (1.0 - phi)),
        3 => (1.0 + phi + phi * phi - phi.powi(3)) / (1.0 - phi).powi(3),
        _ => return Err(invalid("dim", dim, "must be 2 or 3")),
    })
}

/// The pressure a suspension of `n_bodies` hard spheres at fraction `phi` in `volume` has in
/// osmotic equilibrium with solvent at pressure `p0`: `p0 + (n_bodies / volume) kBT Z(phi)`.
pub fn osmotic_target(
    p0: f64,
    n_bodies: usize,
    volume: f64,
    kbt: f64,
    dim: usize,
    phi: f64,
) -> Result<f64> {
    Ok(p0 + n_bodies as f64 / volume * kbt * hard_sphere_compressibility(dim, phi)?)
}

/// How [`pressure_matched_fill`] searches.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FillSpec {
    /// Production steps of each trial run.
    pub steps: u64,
    /// Steps before sampling in each trial run.
    pub equilibrate: u64,
    /// The first two excluded volumes tried.
    pub first: (f64, f64),
    /// Stop when the pressure is this close to the target.
    pub tolerance: f64,
    /// At most this many trial runs.
    pub max_runs: usize,
}

impl Default for FillSpec {
    fn default() -> Self {
        Self {
            steps: 5_000,
            equilibrate: 2_000,
            first: (3.0, 2.0),
            tolerance: 0.02,
            max_runs: 6,
        }
    }
}

/// One trial of [`pressure_matched_fill`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FillTrial {
    /// The excluded volume per body tried.
    pub excluded_volume: f64,
    /// The solvent particles it gives.
    pub n_particles: usize,
    /// The pressure measured.
    pub pressure: Estimate,
}

/// What [`pressure_matched_fill`] found for one run of a scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fill {
    /// The run's fraction.
    pub fraction: f64,
    /// Its bodies.
    pub n_bodies: usize,
    /// The pressure aimed at.
    pub target: f64,
    /// Every trial, in order.
    pub trials: Vec<FillTrial>,
    /// The excluded volume of the trial closest to the target: the one to use.
    pub excluded_volume: f64,
}

/// The excluded volume per body at which run `k` of `scene` (a scene of `fractions`) has the
/// pressure `target`: trial runs of `spec.steps` of that run alone (the same bodies, seed and
/// settings, its samplers of body pairs and g(q) off), the first two at `spec.first`, then the
/// secant through the last two, until the pressure is within `spec.tolerance` or
/// `spec.max_runs` trials are done. The pressure falls as the excluded volume grows (less
/// solvent); a trial that would leave the solvent no volume is held at 99 % of the box.
pub fn pressure_matched_fill(
    scene: &Scene,
    k: usize,
    target: f64,
    spec: &FillSpec,
) -> Result<Fill> {
    let bodies = scene.bodies.as_ref().ok_or(invalid(
        "bodies",
        "none",
        "the fill needs a scene with bodies",
    ))?;
    let fraction =
        *bodies
            .fractions
            .get(k)
            .ok_or(invalid("run", k, "the scene has fewer fractions"))?;
    let n_bodies = scene.body_counts()?[k];
    if n_bodies == 0 {
        return Err(invalid("run", k, "has no bodies to fill around"));
    }
    if spec.max_runs < 2 {
        return Err(invalid(
            "max_runs",
            spec.max_runs,
            "the secant needs at least 2",
        ));
    }
    let largest = 0.99 * scene.volume() / n_bodies as f64;
    let trial = |v: f64| -> Result<FillTrial> {
        let mut one = scene.clone();
        one.run.steps = spec.steps;
        one.run.equilibrate = spec.equilibrate;
        one.output = Default::default();
        if let Some(b) = one.bodies.as_mut() {
            b.fractions = vec![fraction];
            b.excluded_volume = None;
            b.excluded_volumes = vec![v];
            b.pairs = false;
            b.rdf = false;
        }
        let run = one.run()?.runs.remove(0);
        Ok(FillTrial {
            excluded_volume: v,
            n_particles: run.n_particles,
            pressure: run.pressure,
        })
    };
    let mut trials = vec![
        trial(spec.first.0.clamp(0.0, largest))?,
        trial(spec.first.1.clamp(0.0, largest))?,
    ];
    while trials.len() < spec.max_runs {
        let (a, b) = (&trials[trials.len() - 2], &trials[trials.len() - 1]);
        if (b.pressure.mean - target).abs() <= spec.tolerance {
            break;
        }
        let slope = (b.pressure.mean - a.pressure.mean) / (b.excluded_volume - a.excluded_volume);
        if !slope.is_finite() || slope == 0.0 {
            break;
        }
        let next = (b.excluded_volume + (target - b.pressure.mean) / slope).clamp(0.0, largest);
        trials.push(trial(next)?);
    }
    let best = trials
        .iter()
        .min_by(|x, y| {
            (x.pressure.mean - target)
                .abs()
                .total_cmp(&(y.pressure.mean - target).abs())
        })
        .map_or(spec.first.0, |t| t.excluded_volume);
    Ok(Fill {
        fraction,
        n_bodies,
        target,
        trials,
        excluded_volume: best,
    })
}
