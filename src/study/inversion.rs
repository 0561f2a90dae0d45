//! Iterative Boltzmann inversion of the bodies' centre potential (Reith, Pütz and
//! Müller-Plathe, J. Comput. Chem. 24, 1624, 2003): find the tabulated correction of a
//! [`crate::bodies::CentreContact`] that brings the bodies' centre-to-centre `g(r)` of a scene
//! to a target's, for example hard spheres of the contact's diameter
//! ([`super::hard_spheres`]).
//!
//! One iteration runs the scene's first run with the current correction, reads the bodies'
//! `g(r)` ([`crate::observe::BodyPairs`]) and updates the table at `r_k = d + k h`:
//!
//! `U_c(r_k) <- U_c(r_k) + ramp(r_k) S[ clip( alpha kBT ln(g(r_k) / g_target(r_k)), +-max_change ) ]`
//!
//! where `S` is the mean over three neighbouring values (the ends repeated), `ramp` goes
//! linearly from 1 to 0 over the last `ramp` of the range so that `U_c` ends at 0, and both g
//! are read by linear interpolation of their bins (at `d + 0.6 dq` for `r_0`, the first bin
//! wholly outside the core). Values are rounded to 4 decimals, as a scene file holds them.

use crate::bodies::RigidDim;
use crate::error::{Result, invalid, positive};
use crate::scene::{ContactSpec, Scene};

/// How the inversion proceeds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InversionSpec {
    /// The step `h` of the table.
    pub step: f64,
    /// Where the table ends (its last value is 0).
    pub r_max: f64,
    /// The width over which the update is ramped to 0 before `r_max`.
    pub ramp: f64,
    /// The largest change of one value in one iteration, in kBT.
    pub max_change: f64,
    /// The damping `alpha` of each iteration, in order (the number of iterations).
    pub alphas: Vec<f64>,
}

impl Default for InversionSpec {
    /// The schedule of docs/hard_spheres.md: 13 iterations, alpha 0.7 twice, 1.0 four times,
    /// 1.2 seven times, a table of step 0.02 to 2.1 ramped over its last 0.2.
    fn default() -> Self {
        let mut alphas = vec![0.7; 2];
        alphas.extend([1.0; 4]);
        alphas.extend([1.2; 7]);
        Self {
            step: 0.02,
            r_max: 2.1,
            ramp: 0.2,
            max_change: 2.0,
            alphas,
        }
    }
}

/// One iteration: the correction it ran with, and how far the bodies' g was from the target.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Iteration {
    /// The table the run used.
    pub correction: Vec<f64>,
    /// `g / g_target` at the table's points.
    pub ratio: Vec<f64>,
}

/// The iterations and the final table (the update of the last run).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Inversion {
    /// Every iteration, in order.
    pub iterations: Vec<Iteration>,
    /// The table after the last update.
    pub correction: Vec<f64>,
}

/// Linear interpolation of `(x, y)` points (sorted by `x`) at `x`, the end values beyond them.
pub fn interpolate(points: &[(f64, f64)], x: f64) -> f64 {
    let k = points.partition_point(|p| p.0 < x);
    match k {
        0 => points.first().map_or(f64::NAN, |p| p.1),
        k if k >= points.len() => points.last().map_or(f64::NAN, |p| p.1),
        k => {
            let ((x0, y0), (x1, y1)) = (points[k - 1], points[k]);
            y0 + (y1 - y0) * (x - x0) / (x1 - x0)
        }
    }
}

/// The update of `current` from the bodies' `g` and the `target`, both as `(r, g)` bins of
/// width `dq` (see the module's formula).
pub fn update(
    current: &[f64],
    g: &[(f64, f64)],
    target: &[(f64, f64)],
    diameter: f64,
    dq: f64,
    alpha: f64,
    spec: &InversionSpec,
) -> (Vec<f64>, Vec<f64>) {
    let r: Vec<f64> = (0..current.len())
        .map(|k| diameter + spec.step * k as f64)
        .collect();
    let at = |points: &[(f64, f64)], k: usize| {
        interpolate(points, if k == 0 { diameter + 0.6 * dq } else { r[k] })
    };
    let ratio: Vec<f64> = (0..r.len())
        .map(|k| at(g, k).max(1e-3) / at(target, k).max(1e-3))
        .collect();
    let change: Vec<f64> = ratio
        .iter()
        .map(|q| (alpha * q.ln()).clamp(-spec.max_change, spec.max_change))
        .collect();
    let n = change.len();
    let smooth = |k: usize| {
        let (a, b) = (change[k.saturating_sub(1)], change[(k + 1).min(n - 1)]);
        (a + change[k] + b) / 3.0
    };
    let mut next: Vec<f64> = (0..n)
        .map(|k| {
            let ramp = ((spec.r_max - r[k]) / spec.ramp).clamp(0.0, 1.0);
            let u = (current[k] + smooth(k)) * ramp;
            (u * 1e4).round() / 1e4
        })
        .collect();
    if let Some(last) = next.last_mut() {
        *last = 0.0;
    }
    (next, ratio)
}

/// Invert `scene`'s centre potential towards `target` (`(r, g)` bins): the scene must have
/// bodies with `pairs` and a `contact` (its correction, if any, is the start), and its first
/// run is the one iterated. Errors: a scene without those, and any run's.
pub fn boltzmann_inversion<D: RigidDim>(
    scene: &Scene,
    target: &[(f64, f64)],
    spec: &InversionSpec,
) -> Result<Inversion> {
    positive("step", spec.step)?;
    positive("ramp", spec.ramp)?;
    positive("max_change", spec.max_change)?;
    let bodies = scene.bodies.as_ref().filter(|b| b.pairs).ok_or(invalid(
        "bodies.pairs",
        "false",
        "the inversion reads the bodies' g(r): set bodies.pairs",
    ))?;
    let contact = bodies.contact.clone().ok_or(invalid(
        "bodies.contact",
        "none",
        "the inversion corrects a centre contact: give one",
    ))?;
    positive("r_max - diameter", spec.r_max - contact.diameter)?;
    let n = ((spec.r_max - contact.diameter) / spec.step).round() as usize + 1;
    let mut current = if contact.correction.is_empty() {
        vec![0.0; n]
    } else {
        contact.correction.clone()
    };
    if current.len() != n {
        return Err(invalid(
            "bodies.contact.correction",
            current.len(),
            "the starting table must have the inversion's length",
        ));
    }
    let mut iterations = Vec::new();
    for &alpha in &spec.alphas {
        let mut trial = scene.clone();
        if let Some(b) = trial.bodies.as_mut() {
            b.contact = Some(ContactSpec {
                correction_step: Some(spec.step),
                correction: current.clone(),
                ..contact.clone()
            });
        }
        let mut sim = trial.build::<D>()?;
        sim.run_until(trial.total_steps_per_run())?;
        let report = trial.report(&sim, 0)?;
        let pairs = report.pairs.ok_or(invalid(
            "bodies",
            report.n_bodies,
            "the run has fewer than two bodies to pair",
        ))?;
        let g: Vec<(f64, f64)> = pairs.rdf.iter().map(|&(r, g, _)| (r, g)).collect();
        let dq = g.get(1).map_or(spec.step, |p| p.0) - g.first().map_or(0.0, |p| p.0);
        let (next, ratio) = update(&current, &g, target, contact.diameter, dq, alpha, spec);
        iterations.push(Iteration {
            correction: current,
            ratio,
        });
        current = next;
    }
    Ok(Inversion {
        iterations,
        correction: current,
    })
}
