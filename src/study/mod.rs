//! The studies of the paper's figures, as another crate or the Python package calls them: one
//! colloid (Figs. 3 and 4, [`colloid`]), the kBT error of sheared suspensions against their
//! area fraction (Fig. 5, [`temperature_study`]) and their relative viscosity with the
//! hydrodynamic radius from the dilute slope (Fig. 6, [`viscosity_study`], [`relative`]). The
//! runs are scenes ([`crate::scene::Scene`]); independent runs go side by side on the cores
//! and the MPI ranks ([`farm`]). The suspensions against hard spheres use a Monte Carlo reference
//! ([`hard_spheres`]), the inversion of the bodies' centre potential ([`inversion`]) and the
//! pressure-matched fill of dense suspensions ([`fill`]). Every
//! result is a plain `serde` value.

pub mod colloid;
pub mod farm;
pub mod fill;
pub mod hard_spheres;
pub mod inversion;

use crate::bodies::{BodyModel, LayoutKind};
use crate::boundary::BoundaryKind;
use crate::error::invalid;
use crate::error::{DpdError, Result};
use crate::geometry::D2;
use crate::integrators::IntegratorKind;
use crate::io::Outputs;
use crate::observe::Estimate;
use crate::rheology::{
    DilutePoint, bodies_for_fraction, fraction_of, hydrodynamic_radius, relative_viscosity,
};
use crate::scene::{
    BodiesSpec, BoundarySpec, FluidSpec, ProgressFn, RunEvent, RunReport, RunSpec, Scene,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Shear rate of the paper's Fig. 5 (`U = 0.5` over a box of 10).
pub const PAPER_RATE: f64 = 0.05;

/// Steps of equilibration before the radial-distribution run of
/// [`Suspensions::exclusion_radius`].
pub const RDF_EQUILIBRATE: u64 = 1000;

/// The settings shared by the runs of a study of sheared 2D suspensions.
#[derive(Clone)]
pub struct Suspensions {
    /// Production steps per run.
    pub steps: u64,
    /// Steps before sampling.
    pub equilibrate: u64,
    /// Seed (run of `N` colloids: `seed + 1000 N`).
    pub seed: u64,
    /// Side of the square box.
    pub box_length: f64,
    /// Spring stiffness `H`.
    pub stiffness: f64,
    /// The colloids' sites.
    pub shape: LayoutKind,
    /// Steps between samples.
    pub every: u64,
    /// Blocks for the standard errors.
    pub blocks: usize,
    /// Threads (`None`: all cores).
    pub threads: Option<usize>,
    /// The fluid run without colloids (the reference of every `eta_r` at its kBT and rate)
    /// runs this many times `steps`: its error enters every relative viscosity.
    pub reference_factor: u64,
    /// The files of the runs: run `k` writes (and restarts from) `plan.for_run_continuing(k)`.
    pub plan: Outputs,
    /// Runs numbered so far (shared by the studies of one program, so every run has its own
    /// number, the same in every invocation).
    pub runs: Arc<AtomicUsize>,
    /// Told each run's start and the steps done.
    pub progress: ProgressFn,
}

impl std::fmt::Debug for Suspensions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Suspensions")
            .field("steps", &self.steps)
            .field("equilibrate", &self.equilibrate)
            .field("seed", &self.seed)
            .field("box_length", &self.box_length)
            .field("shape", &self.shape)
            .field("plan", &self.plan)
            .finish_non_exhaustive()
    }
}

impl Suspensions {
    /// The paper's suspensions (box 10, H = 3000, its square colloid) for runs of `steps`
    /// steps after 2,000 of equilibration, 20 blocks, samples every 10 steps.
    pub fn paper(steps: u64, seed: u64) -> Self {
        Self {
            steps,
            equilibrate: 2000,
            seed,
            box_length: 10.0,
            stiffness: 3000.0,
            shape: LayoutKind::Paper,
            every: 10,
            blocks: 20,
            threads: None,
            reference_factor: 1,
            plan: Outputs::default(),
            runs: Arc::new(AtomicUsize::new(0)),
            progress: Arc::new(|_| {}),
        }
    }

    /// Number the next `n` runs; returns the first number.
    pub fn take_runs(&self, n: usize) -> usize {
        self.runs.fetch_add(n, Ordering::SeqCst)
    }

    /// Box area.
    pub fn area(&self) -> f64 {
        self.box_length * self.box_length
    }

    /// The number of colloids at fraction `phi` of radius `r`, checked: their constituents
    /// replace solvent and must fit among the particles.
    pub fn colloids(&self, phi: f64, r: f64) -> Result<usize> {
        let n = bodies_for_fraction(2, phi, r, self.area())?;
        let sites = self.shape.layout::<D2>()?.len();
        if n * sites > (4.0 * self.area()).round() as usize {
            return Err(invalid(
                "phi",
                format!("{phi} (radius {r}: {n} colloids)"),
                "the colloids' constituents exceed the particles of the box",
            ));
        }
        Ok(n)
    }

    /// The scene of one run: `n` colloids of `model` at `kbt` and `rate`, centres at least
    /// `2 r_eff` apart at the start.
    pub fn scene(&self, kbt: f64, rate: f64, model: BodyModel, n: usize, r_eff: f64) -> Scene {
        Scene {
            dim: 2,
            box_length: self.box_length,
            density: 4.0,
            dt: 0.01,
            seed: self.seed.wrapping_add(1000 * n as u64),
            skin: 0.3,
            threads: self.threads,
            integrator: IntegratorKind::default(),
            fluid: FluidSpec {
                kbt,
                ..FluidSpec::default()
            },
            boundary: BoundarySpec {
                kind: BoundaryKind::LeesEdwards,
                shear_rate: rate,
            },
            bodies: Some(BodiesSpec {
                model,
                layout: self.shape,
                stiffness: self.stiffness,
                count: Some(n),
                min_distance: Some(2.0 * r_eff),
                ..BodiesSpec::default()
            }),
            run: RunSpec {
                steps: if n == 0 {
                    self.steps * self.reference_factor.max(1)
                } else {
                    self.steps
                },
                equilibrate: self.equilibrate,
                sample_every: self.every,
                blocks: self.blocks,
                profile_bins: 20,
            },
            output: Default::default(),
        }
    }

    /// Steps [`temperature_study`] takes with these settings (for a progress bar).
    pub fn temperature_steps(&self, models: &[BodyModel], phis: &[f64]) -> u64 {
        (self.steps + self.equilibrate) * temperature_runs(models, phis)
    }

    /// Steps [`viscosity_study`] takes with these settings: its runs, the fluid runs (one per
    /// kBT and rate) [`Self::reference_factor`] times as long.
    pub fn viscosity_steps(&self, kbts: &[f64], rates: &[f64], phis: &[f64]) -> u64 {
        let references = (kbts.len() * rates.len()) as u64;
        viscosity_runs(kbts, rates, phis) * (self.steps + self.equilibrate)
            + references * self.steps * (self.reference_factor.max(1) - 1)
    }

    /// The exclusion radius of one balanced spring colloid of [`Self::shape`] at `kbt` in the
    /// paper's box (Fig. 4, eq. 25), from a radial-distribution run of `rdf_steps` steps
    /// after [`RDF_EQUILIBRATE`] of equilibration, as run number `k`: what defines `phi_ex`
    /// when no radius is given. One run, on every rank alike (its result is every rank's).
    pub fn exclusion_radius(&self, kbt: f64, rdf_steps: u64, k: usize) -> Result<f64> {
        let one = colloid::OneColloid {
            equilibrate: RDF_EQUILIBRATE,
            shape: self.shape,
            threads: self.threads,
            ..colloid::OneColloid::paper(kbt, rdf_steps, self.seed, BodyModel::default(), true)
        };
        (self.progress)(RunEvent::Note(&format!("RDF for r_eff at kBT = {kbt}")));
        let measured = farm::map(1, self.threads, |_| {
            one.run(&self.plan.for_run_continuing(k), &self.progress)
        })?;
        measured
            .into_iter()
            .next()
            .and_then(|m| m.exclusion_radius)
            .ok_or(invalid(
                "rdf_steps",
                rdf_steps.to_string(),
                "g(q) around the colloid never reached the threshold (run longer)",
            ))
    }

    /// Run `scene` as run number `k` (its files `plan.for_run_continuing(k)`).
    pub fn run(&self, scene: &Scene, k: usize) -> Result<RunReport> {
        let report = scene.run_with(&self.plan.for_run_continuing(k), &self.progress)?;
        report.runs.into_iter().next().ok_or(invalid(
            "scene",
            "no runs",
            "a study's scene has one run",
        ))
    }
}

/// One run's temperatures (Fig. 5).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TemperatureRow {
    /// Area fraction `N_c pi r_eff^2 / A` of the colloids run.
    pub phi: f64,
    /// Colloids.
    pub n_colloids: usize,
    /// Their model.
    pub model: BodyModel,
    /// The thermostat's `kBT`.
    pub kbt_target: f64,
    /// `kBT` of the whole domain (the paper's quantity), the solvent and the constituents.
    pub domain: Estimate,
    /// See [`Self::domain`].
    pub solvent: Estimate,
    /// See [`Self::domain`].
    pub constituents: Estimate,
}

/// `100 (x - target) / target` with its standard error (`None`: no error bar).
pub fn percent_error(e: Estimate, target: f64) -> (f64, Option<f64>) {
    (
        100.0 * (e.mean - target) / target,
        e.stderr.map(|s| 100.0 * s / target),
    )
}

/// Runs the Fig. 5 study makes: every model at every phi, but phi = 0 (no colloids, the same
/// fluid for every model) once.
pub fn temperature_runs(models: &[BodyModel], phis: &[f64]) -> u64 {
    let fluid = phis.iter().filter(|&&p| p == 0.0).count().min(1);
    let per_model = phis.len() - fluid;
    (models.len() * per_model + if models.is_empty() { 0 } else { fluid }) as u64
}

/// Fig. 5: every model at every area fraction at `kbt` and the paper's rate, `phi` from
/// `r_eff`.
pub fn temperature_study(
    s: &Suspensions,
    kbt: f64,
    r_eff: f64,
    models: &[BodyModel],
    phis: &[f64],
) -> Result<Vec<TemperatureRow>> {
    let counts: Vec<usize> = phis
        .iter()
        .map(|&phi| s.colloids(phi, r_eff))
        .collect::<Result<_>>()?;
    // every (model, phi) in order; without colloids the model plays no part: the fluid is
    // run once, by the first model
    let mut cases = Vec::new();
    let mut jobs: Vec<(BodyModel, f64, usize)> = Vec::new();
    for &model in models {
        for (&phi, &n) in phis.iter().zip(&counts) {
            let job = match jobs.iter().position(|&(_, _, m)| n == 0 && m == 0) {
                Some(j) => j,
                None => {
                    jobs.push((model, phi, n));
                    jobs.len() - 1
                }
            };
            cases.push((model, job));
        }
    }
    let first = s.take_runs(jobs.len());
    let reports = farm::map(jobs.len(), s.threads, |j| {
        let (model, phi, n) = jobs[j];
        (s.progress)(RunEvent::Note(&format!(
            "Fig. 5: {}, phi {phi}",
            model.name()
        )));
        s.run(&s.scene(kbt, PAPER_RATE, model, n, r_eff), first + j)
    })?;
    let group = |e: Option<Estimate>| {
        e.ok_or(invalid(
            "run",
            "no group temperature",
            "a suspension's run reports its solvent and constituents",
        ))
    };
    cases
        .iter()
        .map(|&(model, j)| {
            let (n, m) = (jobs[j].2, &reports[j]);
            Ok(TemperatureRow {
                phi: fraction_of(2, n, r_eff, s.area())?,
                n_colloids: n,
                model,
                kbt_target: kbt,
                domain: m.kbt,
                solvent: group(m.kbt_solvent)?,
                constituents: group(m.kbt_constituents)?,
            })
        })
        .collect()
}

/// One sheared run's viscosity (Fig. 6).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EtaPoint {
    /// Temperature.
    pub kbt: f64,
    /// Imposed shear rate.
    pub rate: f64,
    /// Colloid model.
    pub model: BodyModel,
    /// Colloids.
    pub n_colloids: usize,
    /// Exclusion radius at this kBT (defines `phi_ex`).
    pub r_eff: f64,
    /// `-<P_xy> / rate` (full virial).
    pub eta: Estimate,
    /// `kBT` of the domain.
    pub kbt_domain: Estimate,
    /// Shear rate measured from the velocity profile and its standard error (`None`: no fit of
    /// the profile, or no error bar).
    pub rate_measured: Option<(f64, Option<f64>)>,
}

/// A point relative to the fluid (`n_colloids = 0`) at the same kBT and rate.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Relative {
    /// The run.
    pub p: EtaPoint,
    /// `phi_ex = N_c pi r_eff^2 / A`.
    pub phi_ex: f64,
    /// `phi_h = N_c pi r_h^2 / A`, once `r_h` is known for this kBT and rate.
    pub phi_h: Option<f64>,
    /// `eta / eta_0`.
    pub eta_r: f64,
    /// Errors of both viscosities propagated; the fluid against itself is exactly 1 (error
    /// 0); `None`: no error bar.
    pub eta_r_stderr: Option<f64>,
}

impl Relative {
    /// The fluid run, the reference of its kBT and rate.
    pub fn is_reference(&self) -> bool {
        self.p.n_colloids == 0
    }
}

/// The hydrodynamic radius from the dilute Einstein slope at one kBT and rate, or why there
/// is none.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hydrodynamic {
    /// Temperature.
    pub kbt: f64,
    /// Shear rate.
    pub rate: f64,
    /// The exclusion radius at this kBT.
    pub r_eff: f64,
    /// `r_h` and its standard error, or why the fit failed, in words.
    pub fit: std::result::Result<(f64, Option<f64>), String>,
    /// Largest `phi_ex` used in the fit.
    pub phi_ex_max: f64,
    /// Suspension points in the fit.
    pub points: usize,
    /// `None` when `r_h` defines `phi_h`; otherwise why not.
    pub unused: Option<String>,
}

impl Hydrodynamic {
    /// `r_h` when it is known well enough to define `phi_h`.
    pub fn used_radius(&self) -> Option<f64> {
        match (&self.fit, &self.unused) {
            (Ok((r, _)), None) => Some(*r),
            _ => None,
        }
    }
}

/// Runs the Fig. 6 study makes (phi = 0 is always run, as the reference).
pub fn viscosity_runs(kbts: &[f64], rates: &[f64], phis: &[f64]) -> u64 {
    let n_phi = phis.len() + usize::from(!phis.contains(&0.0));
    (kbts.len() * rates.len() * n_phi) as u64
}

/// Fig. 6: `model` at every kBT (with its exclusion radius `r_eff[k]`), rate and area
/// fraction (`phi` from the exclusion radius; phi = 0 is always run, as the reference).
pub fn viscosity_study(
    s: &Suspensions,
    model: BodyModel,
    kbts: &[f64],
    rates: &[f64],
    phis: &[f64],
    r_eff: &[f64],
) -> Result<Vec<EtaPoint>> {
    let mut phis = phis.to_vec();
    if !phis.contains(&0.0) {
        phis.insert(0, 0.0);
    }
    let mut jobs = Vec::new();
    for (k, &kbt) in kbts.iter().enumerate() {
        let r = *r_eff.get(k).or(r_eff.last()).ok_or(invalid(
            "r_eff",
            "[]",
            "one exclusion radius per kBT is needed",
        ))?;
        for &rate in rates {
            for &phi in &phis {
                // every count is checked before the first run starts
                jobs.push((kbt, rate, phi, s.colloids(phi, r)?, r));
            }
        }
    }
    // the runs are independent (each its own seed), so they run side by side on the cores
    // and the ranks: the paper's box (400 particles) is too small to spread one run over
    // threads. The numbers do not depend on it.
    let first = s.take_runs(jobs.len());
    let reports = farm::map(jobs.len(), s.threads, |j| {
        let (kbt, rate, phi, n, r) = jobs[j];
        (s.progress)(RunEvent::Note(&format!(
            "Fig. 6: kBT {kbt}, rate {rate}, phi {phi}"
        )));
        s.run(&s.scene(kbt, rate, model, n, r), first + j)
    })?;
    jobs.iter()
        .zip(reports)
        .map(|(&(kbt, rate, _, n, r), m)| {
            Ok(EtaPoint {
                kbt,
                rate,
                model,
                n_colloids: n,
                r_eff: r,
                eta: m.viscosity.ok_or(invalid(
                    "run",
                    "no viscosity",
                    "a sheared run reports its viscosity",
                ))?,
                kbt_domain: m.kbt,
                rate_measured: m.measured_rate,
            })
        })
        .collect()
}

/// Relative viscosities against the fluid at the same kBT and rate; `phi_h` is filled from the
/// hydrodynamic radius of each kBT and rate fitted on the points with `phi_ex <= dilute_max`,
/// where that radius is known to better than 50 % (the radii, or why there is none, are
/// returned either way).
pub fn relative(
    points: &[EtaPoint],
    area: f64,
    dilute_max: f64,
) -> Result<(Vec<Relative>, Vec<Hydrodynamic>)> {
    let phi_ex = |p: &EtaPoint| fraction_of(2, p.n_colloids, p.r_eff, area);
    let mut rel = Vec::new();
    for p in points {
        let Some(f) = points
            .iter()
            .find(|f| f.n_colloids == 0 && f.kbt == p.kbt && f.rate == p.rate)
        else {
            continue;
        };
        let r = relative_viscosity(p.eta, f.eta)?;
        rel.push(Relative {
            p: *p,
            phi_ex: phi_ex(p)?,
            phi_h: None,
            eta_r: r.mean,
            // the fluid against itself is exactly 1
            eta_r_stderr: if p.n_colloids == 0 {
                Some(0.0)
            } else {
                r.stderr
            },
        });
    }
    let mut radii = Vec::new();
    for f in points.iter().filter(|f| f.n_colloids == 0) {
        let mut dilute = Vec::new();
        for p in points
            .iter()
            .filter(|p| p.kbt == f.kbt && p.rate == f.rate && p.n_colloids > 0)
        {
            if phi_ex(p)? <= dilute_max + 1e-9 {
                dilute.push(p);
            }
        }
        let fit_points: Vec<DilutePoint> = dilute
            .iter()
            .map(|p| DilutePoint {
                n_bodies: p.n_colloids,
                eta: p.eta,
            })
            .collect();
        let fit = if fit_points.is_empty() {
            Err(format!(
                "not enough dilute points (no run with colloids at phi_ex <= {dilute_max})"
            ))
        } else {
            hydrodynamic_radius(2, area, &fit_points, f.eta)
                .map(|fit| (fit.radius, fit.radius_stderr))
                .map_err(|e| match e {
                    DpdError::InvalidParameter { value, reason, .. } => {
                        format!("{reason} ({value})")
                    }
                    other => other.to_string(),
                })
        };
        // phi_h only where the slope is measured (r_h to better than 50 %)
        let unused = match &fit {
            Err(_) => Some("no r_h".to_string()),
            Ok((_, None)) => Some("r_h has no error bar: fewer than 2 blocks".to_string()),
            Ok((r, Some(se))) if se.is_nan() || *se >= 0.5 * r => {
                Some("r_h known to worse than 50 %".to_string())
            }
            Ok(_) => None,
        };
        let mut phi_ex_max = 0.0f64;
        for p in &dilute {
            phi_ex_max = phi_ex_max.max(phi_ex(p)?);
        }
        let h = Hydrodynamic {
            kbt: f.kbt,
            rate: f.rate,
            r_eff: f.r_eff,
            fit,
            phi_ex_max,
            points: dilute.len(),
            unused,
        };
        if let Some(r_h) = h.used_radius() {
            for r in rel
                .iter_mut()
                .filter(|r| r.p.kbt == f.kbt && r.p.rate == f.rate)
            {
                r.phi_h = Some(fraction_of(2, r.p.n_colloids, r_h, area)?);
            }
        }
        radii.push(h);
    }
    Ok((rel, radii))
}
