//! A scene described as data: the box, the fluid, the boundary, the integrator, the bodies, the
//! run lengths and what to write, in one struct ([`Scene`]) that a command line builds from
//! flags and that reads from a TOML file ([`Scene::from_toml`]). Running it
//! ([`Scene::run`]) builds its simulation ([`Scene::build_run`], which another program can
//! run with operations of its own) and returns what a rheology run reports ([`SceneReport`]).
//!
//! A scene file (every key optional; the defaults are the paper's 2D fluid):
//!
//! ```toml
//! dim = 2
//! box = 10.0
//! density = 4.0
//! dt = 0.01
//! seed = 1
//! integrator = "velocity-verlet"
//!
//! [fluid]            # a, sigma, kBT, s (eqs. 4-12)
//! kbt = 1.0
//!
//! [boundary]
//! kind = "lees-edwards"
//! shear_rate = 0.1
//!
//! [bodies]
//! model = "spring"   # spring | spring-newton-euler | frozen
//! layout = "paper"
//! radius = 0.38      # the exclusion radius that defines phi
//! fractions = [0.0, 0.05, 0.1]
//!
//! [run]
//! steps = 20000
//! equilibrate = 2000
//!
//! [output]
//! json = "target/scene.json"
//! ```
//!
//! With `fractions`, one run per fraction (`N = round(phi V / v(r))` bodies, [`bodies_for_fraction`];
//! run `k` seeded `seed + 1000 N`, as the paper examples do); under Lees-Edwards each run reports
//! `eta = -<P_xy> / rate`, and against the run at `phi = 0` the relative viscosity and the
//! dilute fit of the hydrodynamic radius.

use crate::bodies::{
    BodyHooks, BodyModel, CentreContact, LayoutKind, NoBodies, Placement, RigidDim, SuspensionSpec,
};
use crate::boundary::{BoundaryKind, LeesEdwards, Periodic, SimBox};
use crate::error::invalid;
use crate::error::{DpdError, Result};
use crate::forces::{DpdParams, PairCoefficients, SpeciesTable};
use crate::geometry::{D2, D3};
use crate::integrators::IntegratorKind;
use crate::io::{Outputs, Progress};
use crate::observe::{
    BodyPairs, BodyPairsReport, CentreDiffusion, EXCLUSION_THRESHOLD, Estimate, LeakCheck,
};
use crate::rheology::{
    DilutePoint, HydrodynamicFit, RheologySampler, bodies_for_fraction, fraction_of,
    hydrodynamic_radius, relative_viscosity,
};
use crate::simulation::{Operation, Simulation, SimulationBuilder, Trigger};
use crate::system::Particles;
use std::fmt::Write as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A whole run, as data. [`Scene::default`] is the paper's 2D fluid in a periodic 10 x 10 box,
/// velocity Verlet at `dt = 0.01`, 10,000 steps after 2,000 of equilibration.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    /// Spatial dimension, 2 or 3.
    pub dim: usize,
    /// Side of the square or cube (key `box`).
    #[serde(rename = "box")]
    pub box_length: f64,
    /// Number density of all particles, constituents included.
    pub density: f64,
    /// Time step.
    pub dt: f64,
    /// Seed of the initial state and of the pair noise.
    pub seed: u64,
    /// Verlet-list skin.
    pub skin: f64,
    /// Threads (`None`: all cores; results do not depend on it).
    pub threads: Option<usize>,
    /// The integrator by name ([`IntegratorKind`]).
    pub integrator: IntegratorKind,
    /// The DPD fluid.
    pub fluid: FluidSpec,
    /// The box's boundary.
    pub boundary: BoundarySpec,
    /// Bodies, if any.
    pub bodies: Option<BodiesSpec>,
    /// Run lengths and sampling.
    pub run: RunSpec,
    /// What to write.
    pub output: OutputSpec,
}

/// The fluid: amplitudes of eqs. 4 and 6, the temperature (`gamma = sigma^2 / (2 kBT)`, eq. 10)
/// and the weight exponent `s` (eq. 12). Default: the paper's fluid.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct FluidSpec {
    /// Conservative amplitude `a`.
    pub a: f64,
    /// Random amplitude `sigma`.
    pub sigma: f64,
    /// Temperature `kBT`.
    pub kbt: f64,
    /// Weight exponent `s`.
    pub s: f64,
}

impl Default for FluidSpec {
    fn default() -> Self {
        let p = DpdParams::paper();
        Self {
            a: p.a,
            sigma: p.sigma,
            kbt: p.kbt,
            s: p.s,
        }
    }
}

impl FluidSpec {
    /// The parameters as [`DpdParams`] (`r_c = 1`).
    pub fn params(&self) -> DpdParams {
        DpdParams {
            a: self.a,
            sigma: self.sigma,
            kbt: self.kbt,
            s: self.s,
            rc: 1.0,
        }
    }
}

/// The boundary: periodic, or Lees-Edwards steady shear at `shear_rate` (flow along x,
/// gradient along y).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoundarySpec {
    /// `periodic` or `lees-edwards`.
    pub kind: BoundaryKind,
    /// Shear rate `dv_x / dy` (Lees-Edwards only).
    pub shear_rate: f64,
}

impl Default for BoundarySpec {
    fn default() -> Self {
        Self {
            kind: BoundaryKind::Periodic,
            shear_rate: 0.05,
        }
    }
}

/// The bodies: a model, a layout, and either a `count` or a list of `fractions` (one run per
/// fraction, phi defined by `radius`).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodiesSpec {
    /// The body model ([`BodyModel`]).
    pub model: BodyModel,
    /// The site layout ([`LayoutKind`]).
    pub layout: LayoutKind,
    /// Spring stiffness `H` (spring models).
    pub stiffness: f64,
    /// Number of bodies (one run).
    pub count: Option<usize>,
    /// Area (2D) or volume (3D) fractions, one run each.
    pub fractions: Vec<f64>,
    /// The radius that defines the fraction (the exclusion radius, paper Fig. 4).
    pub radius: Option<f64>,
    /// Smallest distance between two centres at the start (default `2 radius`, or 0.8).
    pub min_distance: Option<f64>,
    /// `random` or `centre` (one body at the box centre).
    pub placement: Placement,
    /// Also sample the solvent's radial distribution around the bodies (and the exclusion
    /// radius).
    pub rdf: bool,
    /// Largest fraction of the runs in the dilute fit of the hydrodynamic radius.
    pub dilute_max: f64,
    /// The volume one body takes from the solvent: with it the solvent fills `V - N v` at
    /// `density` and the constituents come in addition (for hollow shells,
    /// [`SuspensionSpec::excluded_volume`]; the run of one body with `rdf` reports it as
    /// `excess_volume`); without it constituents replace solvent, the paper's convention.
    pub excluded_volume: Option<f64>,
    /// One excluded volume per fraction, in place of `excluded_volume`: the fill of each run
    /// set on its own, as the pressure-matched fill of [`crate::study::fill`] finds it (the
    /// exclusion shells of touching bodies overlap, so one volume per body overfills the
    /// solvent's room in a dense suspension).
    pub excluded_volumes: Vec<f64>,
    /// No solvent starts closer than this to a body's centre (default: in 3D the layout's
    /// outer radius plus [`crate::bodies::SHELL_CLEARANCE`], in 2D 0); a dense start needs
    /// less, since the clearances of neighbouring bodies cover the box.
    pub solvent_clearance: Option<f64>,
    /// Time window of the bodies' self-diffusion ([`CentreDiffusion`]; across the flow under
    /// Lees-Edwards), in time units (default 20).
    pub diffusion_window: f64,
    /// A hard-sphere core between the bodies' centres of mass ([`CentreContact`]), none by
    /// default.
    pub contact: Option<ContactSpec>,
    /// The conservative amplitude `a` between two constituents (species 1; the pairs of one
    /// body's constituents included), the fluid's `a` by default; `gamma` and `sigma` stay the
    /// fluid's.
    pub a_constituents: Option<f64>,
    /// Also sample the bodies' centre-to-centre radial distribution, their closest approach
    /// and the shear stress of the forces between them ([`BodyPairs`]).
    pub pairs: bool,
}

/// The scene's [`CentreContact`]: `diameter`, and `epsilon` (default `kBT / 1.5`, the
/// pseudo-hard-sphere's temperature).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Hard-sphere diameter between centres (twice the radius the bodies should have).
    pub diameter: f64,
    /// Energy scale; `kBT / 1.5` when not given.
    pub epsilon: Option<f64>,
    /// A tabulated correction beyond the core ([`CentreContact::with_correction`]): its step.
    pub correction_step: Option<f64>,
    /// The correction's values, from `r = diameter` on, ending at 0.
    #[serde(default)]
    pub correction: Vec<f64>,
}

impl ContactSpec {
    /// The contact at the fluid's temperature `kbt`.
    pub fn contact(&self, kbt: f64) -> Result<CentreContact> {
        let core = match self.epsilon {
            Some(e) => CentreContact::new(self.diameter, e)?,
            None => CentreContact::hard_sphere(self.diameter, kbt)?,
        };
        match (self.correction_step, self.correction.is_empty()) {
            (None, true) => Ok(core),
            (Some(h), _) => core.with_correction(h, self.correction.clone()),
            (None, false) => Err(invalid(
                "bodies.contact.correction_step",
                "none",
                "a correction needs its step",
            )),
        }
    }
}

impl BodiesSpec {
    /// The excluded volume of run `k`: `excluded_volume`, or the `k`-th of
    /// `excluded_volumes`, or none (constituents replace solvent).
    pub fn excluded_volume_of(&self, k: usize) -> Option<f64> {
        self.excluded_volume
            .or_else(|| self.excluded_volumes.get(k).copied())
    }
}

impl Default for BodiesSpec {
    fn default() -> Self {
        Self {
            model: BodyModel::default(),
            layout: LayoutKind::Paper,
            stiffness: 3000.0,
            count: None,
            fractions: Vec::new(),
            radius: None,
            min_distance: None,
            placement: Placement::Random,
            rdf: false,
            dilute_max: 0.12,
            excluded_volume: None,
            excluded_volumes: Vec::new(),
            solvent_clearance: None,
            diffusion_window: 20.0,
            contact: None,
            a_constituents: None,
            pairs: false,
        }
    }
}

/// Run lengths and sampling.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunSpec {
    /// Production steps (per run).
    pub steps: u64,
    /// Steps before sampling (per run).
    pub equilibrate: u64,
    /// Steps between samples.
    pub sample_every: u64,
    /// Blocks for the standard errors (at least 2).
    pub blocks: usize,
    /// Slabs of the velocity profile (Lees-Edwards).
    pub profile_bins: usize,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            steps: 10_000,
            equilibrate: 2_000,
            sample_every: 10,
            blocks: 20,
            profile_bins: 20,
        }
    }
}

/// What to write besides the printed report: the report's files, and the files of the run
/// ([`OutputSpec::plan`], an [`Outputs`] plan: trajectory, thermo log, checkpoints; in a
/// scene of several runs, one file per run, [`crate::io::run_path`]).
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// The report as JSON ([`SceneReport::to_json`]).
    pub json: Option<String>,
    /// The report as CSV, one row per run ([`SceneReport::to_csv`]).
    pub csv: Option<String>,
    /// Trajectory file, `.gsd` or `.xyz`.
    pub trajectory: Option<String>,
    /// Steps between trajectory frames (default 100).
    pub trajectory_every: Option<u64>,
    /// Thermo log (CSV).
    pub log: Option<String>,
    /// Steps between log rows (default 100).
    pub log_every: Option<u64>,
    /// Checkpoint file, rewritten atomically.
    pub checkpoint: Option<String>,
    /// Steps between checkpoints (default 10,000).
    pub checkpoint_every: Option<u64>,
}

impl OutputSpec {
    /// The run's files as an output plan (defaults where the scene gives no interval; no
    /// restart: that is the command line's).
    pub fn plan(&self) -> Outputs {
        let d = Outputs::default();
        Outputs {
            trajectory: self.trajectory.as_ref().map(Into::into),
            trajectory_every: self.trajectory_every.unwrap_or(d.trajectory_every),
            log: self.log.as_ref().map(Into::into),
            log_every: self.log_every.unwrap_or(d.log_every),
            checkpoint: self.checkpoint.as_ref().map(Into::into),
            checkpoint_every: self.checkpoint_every.unwrap_or(d.checkpoint_every),
            restart: None,
        }
    }
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            dim: 2,
            box_length: 10.0,
            density: 4.0,
            dt: 0.01,
            seed: 1,
            skin: 0.3,
            threads: None,
            integrator: IntegratorKind::default(),
            fluid: FluidSpec::default(),
            boundary: BoundarySpec::default(),
            bodies: None,
            run: RunSpec::default(),
            output: OutputSpec::default(),
        }
    }
}

fn check_positive(name: &'static str, x: f64) -> Result<()> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(name, x, "must be finite and > 0"))
    }
}

fn check_non_negative(name: &'static str, x: f64) -> Result<()> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(invalid(name, x, "must be finite and >= 0"))
    }
}

/// Largest number of particles a scene may ask for.
pub const MAX_PARTICLES: f64 = 1e8;

impl Scene {
    /// The box volume `L^d`.
    pub fn volume(&self) -> f64 {
        self.box_length.powi(self.dim as i32)
    }

    /// The number of particles, `round(density L^d)`.
    pub fn n_particles(&self) -> usize {
        (self.density * self.volume()).round() as usize
    }

    /// The bodies of each run: `count`, or one count per fraction.
    pub fn body_counts(&self) -> Result<Vec<usize>> {
        let Some(b) = &self.bodies else {
            return Ok(vec![0]);
        };
        if let Some(n) = b.count {
            return Ok(vec![n]);
        }
        let r = b.radius.ok_or(invalid(
            "bodies.radius",
            "none",
            "fractions need the radius that defines them",
        ))?;
        b.fractions
            .iter()
            .map(|&phi| {
                bodies_for_fraction(self.dim, phi, r, self.volume()).map_err(|e| match e {
                    DpdError::InvalidParameter {
                        name: "phi",
                        value,
                        reason,
                    } => invalid("bodies.fractions", value, reason),
                    DpdError::InvalidParameter { value, reason, .. } => {
                        invalid("bodies.radius", value, reason)
                    }
                    other => other,
                })
            })
            .collect()
    }

    /// Check every value before any work starts; the error names the scene key (`box`,
    /// `fluid.kbt`, `bodies.stiffness`, `run.blocks`, ...) and the value.
    pub fn validate(&self) -> Result<()> {
        if self.dim != 2 && self.dim != 3 {
            return Err(invalid("dim", self.dim, "must be 2 or 3"));
        }
        check_positive("box", self.box_length)?;
        check_positive("density", self.density)?;
        let wanted = self.density * self.volume();
        if wanted.is_nan() || wanted > MAX_PARTICLES {
            return Err(invalid(
                "density",
                self.density,
                "asks for more than 10^8 particles in this box",
            ));
        }
        if self.n_particles() < 2 {
            return Err(invalid(
                "density",
                self.density,
                "gives fewer than 2 particles in this box",
            ));
        }
        check_positive("dt", self.dt)?;
        check_non_negative("skin", self.skin)?;
        if 2.0 * (1.0 + self.skin) > self.box_length {
            return Err(invalid(
                "box",
                self.box_length,
                "must be at least 2 (r_c + skin) = 2.6 with the default skin",
            ));
        }
        if self.threads == Some(0) {
            return Err(invalid("threads", 0, "must be at least 1"));
        }
        let f = &self.fluid;
        for (name, x) in [("fluid.a", f.a)] {
            if !x.is_finite() {
                return Err(invalid(name, x, "must be finite"));
            }
        }
        check_non_negative("fluid.sigma", f.sigma)?;
        check_non_negative("fluid.kbt", f.kbt)?;
        check_positive("fluid.s", f.s)?;
        if f.kbt == 0.0 && f.sigma != 0.0 {
            return Err(invalid(
                "fluid.sigma",
                f.sigma,
                "must be 0 at kBT = 0 (kBT = sigma^2 / (2 gamma), eq. 10)",
            ));
        }
        if self.boundary.kind == BoundaryKind::LeesEdwards
            && !(self.boundary.shear_rate.is_finite() && self.boundary.shear_rate != 0.0)
        {
            return Err(invalid(
                "boundary.shear_rate",
                self.boundary.shear_rate,
                "must be finite and non-zero under Lees-Edwards",
            ));
        }
        if let crate::integrators::Scheme::GrootWarren { lambda } = self.integrator.scheme
            && !lambda.is_finite()
        {
            return Err(invalid(
                "integrator",
                self.integrator,
                "lambda must be finite",
            ));
        }
        let r = &self.run;
        if r.steps == 0 {
            return Err(invalid("run.steps", 0, "must be at least 1"));
        }
        if r.sample_every == 0 {
            return Err(invalid("run.sample_every", 0, "must be at least 1"));
        }
        if r.blocks < 2 {
            return Err(invalid(
                "run.blocks",
                r.blocks,
                "a standard error needs at least 2 blocks",
            ));
        }
        if r.steps / r.sample_every < r.blocks as u64 {
            return Err(invalid(
                "run.steps",
                r.steps,
                "gives fewer samples (steps / sample_every) than blocks",
            ));
        }
        if r.profile_bins < 2 {
            return Err(invalid(
                "run.profile_bins",
                r.profile_bins,
                "must be at least 2",
            ));
        }
        if let Some(b) = &self.bodies {
            if !b.layout.fits(self.dim) {
                return Err(invalid(
                    "bodies.layout",
                    b.layout,
                    "this layout does not exist in this dimension",
                ));
            }
            check_positive("bodies.stiffness", b.stiffness)?;
            check_positive("bodies.dilute_max", b.dilute_max)?;
            check_positive("bodies.diffusion_window", b.diffusion_window)?;
            if b.diffusion_window < 2.0 * self.dt * self.run.sample_every as f64 {
                return Err(invalid(
                    "bodies.diffusion_window",
                    b.diffusion_window,
                    "must span at least two samples (2 dt run.sample_every)",
                ));
            }
            if let Some(r) = b.radius {
                check_positive("bodies.radius", r)?;
            }
            if let Some(c) = &b.contact {
                c.contact(self.fluid.kbt)?;
            }
            if let Some(a) = b.a_constituents {
                check_non_negative("bodies.a_constituents", a)?;
            }
            if let Some(d) = b.min_distance {
                check_non_negative("bodies.min_distance", d)?;
            }
            match (b.count, b.fractions.is_empty()) {
                (Some(_), false) => {
                    return Err(invalid(
                        "bodies.count",
                        "count and fractions",
                        "give either count or fractions, not both",
                    ));
                }
                (None, true) => {
                    return Err(invalid("bodies.count", "none", "give count or fractions"));
                }
                _ => {}
            }
            if b.placement == Placement::Centre && b.count != Some(1) {
                return Err(invalid(
                    "bodies.placement",
                    "centre",
                    "the centred placement holds exactly one body (count = 1)",
                ));
            }
            let sites = match self.dim {
                2 => b.layout.layout::<D2>()?.len(),
                _ => b.layout.layout::<D3>()?.len(),
            };
            if let Some(v) = b.excluded_volume {
                check_non_negative("bodies.excluded_volume", v)?;
            }
            if !b.excluded_volumes.is_empty() {
                if b.excluded_volume.is_some() {
                    return Err(invalid(
                        "bodies.excluded_volumes",
                        "excluded_volume and excluded_volumes",
                        "give one excluded volume for all runs or one per fraction, not both",
                    ));
                }
                if b.excluded_volumes.len() != b.fractions.len() {
                    return Err(invalid(
                        "bodies.excluded_volumes",
                        format!(
                            "{} volumes for {} fractions",
                            b.excluded_volumes.len(),
                            b.fractions.len()
                        ),
                        "needs one volume per fraction",
                    ));
                }
                for &v in &b.excluded_volumes {
                    check_non_negative("bodies.excluded_volumes", v)?;
                }
            }
            if let Some(c) = b.solvent_clearance {
                check_non_negative("bodies.solvent_clearance", c)?;
            }
            for (k, n) in self.body_counts()?.into_iter().enumerate() {
                if let Some(v) = b.excluded_volume_of(k) {
                    if n as f64 * v >= self.volume() {
                        let name = if b.excluded_volume.is_some() {
                            "bodies.excluded_volume"
                        } else {
                            "bodies.excluded_volumes"
                        };
                        return Err(invalid(
                            name,
                            v,
                            "the bodies' excluded volumes fill the box",
                        ));
                    }
                    continue;
                }
                if n.saturating_mul(sites) > self.n_particles() {
                    let name = if b.count.is_some() {
                        "bodies.count"
                    } else {
                        "bodies.fractions"
                    };
                    return Err(invalid(
                        name,
                        n,
                        "the bodies' constituents alone exceed the particles of this density",
                    ));
                }
            }
        }
        self.output.plan().validate().map_err(|e| match e {
            DpdError::InvalidParameter {
                name,
                value,
                reason,
            } => invalid(
                match name {
                    "trajectory" => "output.trajectory",
                    "trajectory_every" => "output.trajectory_every",
                    "log" => "output.log",
                    "log_every" => "output.log_every",
                    "checkpoint" => "output.checkpoint",
                    "checkpoint_every" => "output.checkpoint_every",
                    other => other,
                },
                value,
                reason,
            ),
            other => other,
        })?;
        self.fluid.params().coefficients().map_err(|e| match e {
            DpdError::InvalidParameter { value, reason, .. } => invalid("fluid", value, reason),
            other => other,
        })?;
        Ok(())
    }

    /// Steps the scene takes in all (for a progress bar).
    pub fn total_steps(&self) -> u64 {
        let runs = self.body_counts().map_or(1, |c| c.len()) as u64;
        runs * (self.run.steps + self.run.equilibrate)
    }

    /// Run the scene: one run per body count, each sampled by a [`RheologySampler`]; then,
    /// under Lees-Edwards, the relative viscosities against the run without bodies and the
    /// dilute fit of the hydrodynamic radius; silently ([`Self::run_with`] writes files and
    /// tells a progress callback).
    ///
    /// ```
    /// use dpd_core::scene::Scene;
    /// // the paper's fluid, sheared at rate 0.1, a short run after relaxing the random start
    /// let mut scene = Scene::default();
    /// scene.boundary.kind = "lees-edwards".parse()?;
    /// scene.boundary.shear_rate = 0.1;
    /// (scene.run.steps, scene.run.equilibrate, scene.run.blocks) = (100, 200, 2);
    /// let report = scene.run()?;
    /// let run = &report.runs[0];
    /// assert_eq!(run.n_particles, 400);
    /// assert!((run.kbt.mean - 1.0).abs() < 0.3 && run.viscosity.is_some());
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn run(&self) -> Result<SceneReport> {
        self.run_with(
            &Outputs::default(),
            &(Arc::new(|_: RunEvent<'_>| {}) as ProgressFn),
        )
    }

    /// [`Self::run`], telling `progress` about each run's start and the steps done (every
    /// 1,000), writing the files of `outputs` (trajectory, thermo log, checkpoints;
    /// [`OutputSpec::plan`] is the scene's own) and, with a restart file, continuing the run
    /// saved there: the simulation, the samplers' series and the files continue where the
    /// checkpoint was written, so the report is the one of the uninterrupted run, bit for bit.
    /// A scene of several runs writes and restarts run `k` from
    /// [`crate::io::run_path`]`(path, k)`; a run without a checkpoint of its own starts
    /// afresh, and a finished run comes back from its last checkpoint without stepping.
    ///
    /// Every checkpoint holds a description of its run (the scene without its threads and
    /// files, the run's body count and seed): continuing it with other settings is
    /// [`DpdError::Incompatible`] naming the first setting that differs.
    pub fn run_with(&self, outputs: &Outputs, progress: &ProgressFn) -> Result<SceneReport> {
        self.validate()?;
        let counts = self.body_counts()?;
        if counts.len() > 1 {
            outputs.validate_sweep()?;
        } else {
            outputs.validate()?;
        }
        let mut runs = Vec::with_capacity(counts.len());
        for (k, &n) in counts.iter().enumerate() {
            progress(RunEvent::Run {
                n_bodies: n,
                of: counts.len(),
            });
            let plan = if counts.len() > 1 {
                outputs.for_run_continuing(k)
            } else {
                outputs.clone()
            };
            let report = match self.dim {
                2 => self.run_one::<D2>(k, &plan, progress)?,
                _ => self.run_one::<D3>(k, &plan, progress)?,
            };
            runs.push(report);
        }
        Ok(self.reduce(runs))
    }

    /// Run `k` of the scene: built, its files attached (continued from a restart file), run
    /// to its end, reported.
    fn run_one<D: RigidDim>(
        &self,
        k: usize,
        plan: &Outputs,
        progress: &ProgressFn,
    ) -> Result<RunReport> {
        let mut sim = self.build_run::<D>(k)?;
        plan.prepare(&mut sim)?;
        let done = Arc::new(AtomicU64::new(sim.step_count()));
        if sim.step_count() > 0 {
            progress(RunEvent::Steps(
                sim.step_count().min(self.total_steps_per_run()),
            ));
        }
        let tell = progress.clone();
        let seen = done.clone();
        sim.add(Progress::new(1000, move |step| {
            let before = seen.swap(step, Ordering::Relaxed);
            tell(RunEvent::Steps(step.saturating_sub(before)));
        }));
        sim.run_until(self.total_steps_per_run())?;
        self.report(&sim, k)
    }

    /// Steps of one run: equilibration and production.
    pub fn total_steps_per_run(&self) -> u64 {
        self.run.equilibrate.saturating_add(self.run.steps)
    }

    /// The simulation of the scene's first run ([`Self::build_run`]`(0)`).
    pub fn build<D: RigidDim>(&self) -> Result<Simulation<D>> {
        self.build_run(0)
    }

    /// The simulation of run `k` (the `k`-th of [`Self::body_counts`]), ready to run: the box,
    /// the fluid, the bodies placed, the integrator, and the scene's samplers attached to act
    /// after the equilibration: `rheology` (a [`RheologySampler`]: kBT of the domain and, with
    /// bodies, of the solvent and the constituents; the pressure tensor; under Lees-Edwards the
    /// velocity profile; the RDF around the bodies when asked), and with bodies `diffusion`
    /// ([`CentreDiffusion`]) and `leaks` ([`LeakCheck`]). Attach operations of your own and
    /// [`Simulation::run_until`] the scene's [`Self::total_steps_per_run`];
    /// [`Self::report`] reads the samplers. Errors: the scene's ([`Self::validate`]), and a
    /// dimension `D` other than the scene's `dim`.
    pub fn build_run<D: RigidDim>(&self, k: usize) -> Result<Simulation<D>> {
        let mut sim = self.simulation::<D>(k)?;
        self.attach_samplers(&mut sim, k)?;
        Ok(sim)
    }

    /// The simulation of run `k` without operations: the box, the fluid, the bodies placed
    /// (started on the flow under Lees-Edwards), the integrator, the run's seed and
    /// description.
    pub fn simulation<D: RigidDim>(&self, k: usize) -> Result<Simulation<D>> {
        self.validate()?;
        if self.dim != D::D {
            return Err(invalid(
                "dim",
                self.dim,
                "is not the dimension the simulation is built for",
            ));
        }
        let counts = self.body_counts()?;
        let n_bodies = *counts
            .get(k)
            .ok_or(invalid("run", k, "the scene has fewer runs"))?;
        let seed = self.run_seed(n_bodies);
        let sheared = self.boundary.kind == BoundaryKind::LeesEdwards;
        let boundary: SimBox<D> = if sheared {
            LeesEdwards::<D>::steady(self.box_length, self.boundary.shear_rate)?.into()
        } else {
            Periodic::<D>::cube(self.box_length)?.into()
        };
        let kbt = self.fluid.kbt;
        let (particles, bodies): (Particles<D>, Box<dyn BodyHooks<D>>) = match &self.bodies {
            None => (
                Particles::random_fluid(&boundary, self.n_particles(), kbt, 1.0, seed)?,
                Box::new(NoBodies),
            ),
            Some(b) => {
                let spec = SuspensionSpec {
                    density: self.density,
                    n_bodies,
                    min_distance: b.min_distance.or(b.radius.map(|r| 2.0 * r)).unwrap_or(0.8),
                    stiffness: b.stiffness,
                    policy: Default::default(),
                    kbt,
                    seed,
                    placement: b.placement,
                    excluded_volume: b.excluded_volume_of(k),
                    ..SuspensionSpec::new(b.layout.layout::<D>()?)
                };
                let spec = SuspensionSpec {
                    solvent_clearance: b.solvent_clearance.unwrap_or(spec.solvent_clearance),
                    ..spec
                };
                // placement fails on the count; in a scene the key to change is the placement
                b.model.suspension(&spec, &boundary).map_err(|e| match e {
                    DpdError::InvalidParameter {
                        name: "n_bodies",
                        value,
                        reason,
                    } => invalid(
                        "bodies.placement",
                        format!("{} with {value} bodies", b.placement),
                        reason,
                    ),
                    other => other,
                })?
            }
        };
        let (mut bodies, kernel) = (bodies, self.pair_kernel::<D>()?);
        if let Some(c) = self.bodies.as_ref().and_then(|b| b.contact.as_ref()) {
            bodies.set_contact(Some(c.contact(kbt)?))?;
        }
        let stiffness = self.bodies.as_ref().map_or(3000.0, |b| b.stiffness);
        let integrator = self.integrator.build::<D>(stiffness, 1.0, self.dt)?;
        let mut builder = SimulationBuilder::new(boundary, particles, kernel)
            .bodies_boxed(bodies)
            .integrator_boxed(integrator)
            .dt(self.dt)
            .seed(seed)
            .skin(self.skin)
            .describe(self.run_description(n_bodies, seed))
            .start_on_flow();
        if let Some(n) = self.threads {
            builder = builder.threads(n);
        }
        builder.build()
    }

    /// The scene's pair force: the fluid's, with `bodies.a_constituents` between constituents
    /// (species 1) when given.
    fn pair_kernel<D: RigidDim>(&self) -> Result<Box<dyn crate::forces::PairKernel<D>>> {
        let fluid = self.fluid.params();
        match self.bodies.as_ref().and_then(|b| b.a_constituents) {
            None => fluid.kernel::<D>(),
            Some(a) => {
                let f = self.fluid;
                let solvent = PairCoefficients::from_sigma_kbt(f.a, f.sigma, f.kbt)?;
                let mut table = SpeciesTable::new(2, solvent)?;
                table.set(1, 1, PairCoefficients::from_sigma_kbt(a, f.sigma, f.kbt)?)?;
                fluid.with_table(table)?.kernel::<D>()
            }
        }
    }

    /// Attach the scene's samplers to `sim`, the simulation of run `k` ([`Self::build_run`]).
    pub fn attach_samplers<D: RigidDim>(&self, sim: &mut Simulation<D>, k: usize) -> Result<()> {
        let n_bodies = self.body_counts()?.get(k).copied().unwrap_or(0);
        let sheared = self.boundary.kind == BoundaryKind::LeesEdwards;
        let run = self.run;
        let after = |t: Trigger| t.after(run.equilibrate);
        let mut sampler = RheologySampler::<D>::new(run.sample_every)?;
        if sheared {
            sampler = sampler.with_profile(run.profile_bins, self.box_length)?;
        }
        let with_bodies = n_bodies > 0;
        // a scene with bodies reports the solvent and the constituents even where a run has
        // none (the fluid reference), as the groups they are
        if let Some(b) = &self.bodies {
            sampler = sampler
                .with_group("solvent", &[0])
                .with_group("constituents", &[1]);
            if with_bodies && b.rdf {
                let q_max = (0.5 * self.box_length).min(3.0);
                sampler = sampler.with_body_rdf(sim.boundary(), &[0], 0.01, q_max, 10)?;
            }
        }
        let trigger = after(Operation::<D>::trigger(&sampler));
        sim.attach("rheology", trigger, sampler)?;
        // the bodies' diffusion and the leak check, where there are bodies
        if let Some(b) = self.bodies.as_ref().filter(|_| with_bodies) {
            let window = (b.diffusion_window / (self.dt * run.sample_every as f64) / 2.0)
                .round()
                .max(1.0) as u64
                * 2;
            let diffusion = if sheared {
                CentreDiffusion::<D>::across_flow(run.sample_every, window)?
            } else {
                CentreDiffusion::<D>::all_axes(run.sample_every, window)?
            };
            let trigger = after(Operation::<D>::trigger(&diffusion));
            sim.attach("diffusion", trigger, diffusion)?;
            let leaks = LeakCheck::for_layout(
                run.sample_every.saturating_mul(10),
                &b.layout.layout::<D>()?,
            )?;
            let trigger = after(Operation::<D>::trigger(&leaks));
            sim.attach("leaks", trigger, leaks)?;
            if b.pairs && n_bodies >= 2 {
                let q_max = (0.5 * self.box_length).min(6.0);
                let every = run.sample_every.saturating_mul(10);
                let pairs = BodyPairs::<D>::new(sim.boundary(), every, 0.02, q_max)?;
                let trigger = after(Operation::<D>::trigger(&pairs));
                sim.attach("body-pairs", trigger, pairs)?;
            }
        }
        Ok(())
    }

    /// The seed of the run of `n_bodies` bodies: with `fractions`, `seed + 1000 N`, as the
    /// paper examples do; the scene's seed otherwise.
    pub fn run_seed(&self, n_bodies: usize) -> u64 {
        match &self.bodies {
            Some(b) if b.count.is_none() => self.seed.wrapping_add(1000 * n_bodies as u64),
            _ => self.seed,
        }
    }

    /// What run `k` measured: the scene's samplers of `sim` ([`Self::build_run`]) reduced
    /// with the scene's blocks.
    pub fn report<D: RigidDim>(&self, sim: &Simulation<D>, k: usize) -> Result<RunReport> {
        let n_bodies = self.body_counts()?.get(k).copied().unwrap_or(0);
        let sampler = sim.find::<RheologySampler<D>>("rheology").ok_or(invalid(
            "operation",
            "rheology",
            "the simulation has no scene sampler",
        ))?;
        let blocks = self.run.blocks;
        let sheared = self.boundary.kind == BoundaryKind::LeesEdwards;
        let with_bodies = n_bodies > 0;
        let group = |name: &str| sampler.group(name).map(|g| g.kbt.estimate(blocks));
        let viscosity = if sheared {
            Some(sampler.shear_viscosity(self.boundary.shear_rate, blocks)?)
        } else {
            None
        };
        let fraction = self
            .bodies
            .as_ref()
            .and_then(|b| b.radius)
            .map(|r| fraction_of(D::D, n_bodies, r, self.volume()))
            .transpose()?;
        let diffusion = sim.find::<CentreDiffusion<D>>("diffusion");
        let leaks = sim.find::<LeakCheck>("leaks");
        Ok(RunReport {
            n_bodies,
            fraction,
            n_particles: sim.particles().len(),
            kbt: sampler.kbt.estimate(blocks),
            kbt_solvent: group("solvent"),
            kbt_constituents: group("constituents"),
            kbt_bodies: (with_bodies && !sampler.body_kbt.0.is_empty()).then(|| {
                (
                    sampler.body_kbt.0.estimate(blocks),
                    sampler.body_kbt.1.estimate(blocks),
                )
            }),
            pressure: sampler.pressure.estimate(blocks),
            pxy: sampler.pressure_component(0, 1, blocks)?,
            viscosity,
            relative_viscosity: None,
            measured_rate: sampler
                .profile_fit(blocks)
                .map(|f| (f.slope, f.slope_stderr)),
            exclusion_radius: sampler
                .body_rdf(EXCLUSION_THRESHOLD)
                .and_then(|(_, _, r)| r),
            excess_volume: sampler
                .body_rdf(EXCLUSION_THRESHOLD)
                .map(|(g, _, _)| excess_volume(D::D, &g)),
            diffusion: diffusion.map(|d| d.diffusion(blocks)),
            leaks: leaks.cloned(),
            pairs: sim
                .find::<BodyPairs<D>>("body-pairs")
                .map(|p| p.report(blocks)),
        })
    }

    /// The description of the run of `n_bodies` bodies seeded `seed` that its checkpoints
    /// hold ([`crate::simulation::SimulationBuilder::describe`]): the scene without what does not change the
    /// numbers (threads) or is not the run's (the files).
    pub fn run_description(&self, n_bodies: usize, seed: u64) -> String {
        let scene = Scene {
            threads: None,
            output: OutputSpec::default(),
            ..self.clone()
        };
        format!("n_bodies: {n_bodies}, seed: {seed}, scene: {scene:?}")
    }

    /// Relative viscosities and the hydrodynamic fit from the runs.
    fn reduce(&self, mut runs: Vec<RunReport>) -> SceneReport {
        let reference = runs
            .iter()
            .find(|r| r.n_bodies == 0)
            .and_then(|r| r.viscosity);
        let mut hydrodynamic = None;
        let mut hydrodynamic_failure = None;
        if let Some(eta0) = reference {
            for r in runs.iter_mut() {
                r.relative_viscosity = r.viscosity.and_then(|eta| {
                    if r.n_bodies == 0 {
                        Some(Estimate {
                            mean: 1.0,
                            stderr: Some(0.0),
                            blocks: eta.blocks,
                        })
                    } else {
                        relative_viscosity(eta, eta0).ok()
                    }
                });
            }
            if let (Some(b), Some(_)) = (&self.bodies, self.bodies.as_ref().and_then(|b| b.radius))
            {
                let points: Vec<DilutePoint> = runs
                    .iter()
                    .filter(|r| r.n_bodies > 0)
                    .filter(|r| r.fraction.is_some_and(|phi| phi <= b.dilute_max + 1e-9))
                    .filter_map(|r| {
                        r.viscosity.map(|eta| DilutePoint {
                            n_bodies: r.n_bodies,
                            eta,
                        })
                    })
                    .collect();
                match hydrodynamic_radius(self.dim, self.volume(), &points, eta0) {
                    Ok(h) => hydrodynamic = Some(h),
                    Err(e) => hydrodynamic_failure = Some(e.to_string()),
                }
            }
        }
        SceneReport {
            runs,
            hydrodynamic,
            hydrodynamic_failure,
        }
    }
}

/// What [`Scene::run`] tells its progress callback.
#[derive(Clone, Copy, Debug)]
pub enum RunEvent<'a> {
    /// A run of `n_bodies` bodies starts (one of `of`).
    Run {
        /// Bodies in it.
        n_bodies: usize,
        /// Runs in the scene.
        of: usize,
    },
    /// This many more steps are done.
    Steps(u64),
    /// A message.
    Note(&'a str),
}

/// The progress callback of [`Scene::run`].
pub type ProgressFn = Arc<dyn Fn(RunEvent<'_>) + Send + Sync>;

/// What one run of a scene measured (block-averaged, `blocks` blocks).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunReport {
    /// Bodies in the run.
    pub n_bodies: usize,
    /// Their area or volume fraction (when the scene gives a radius).
    pub fraction: Option<f64>,
    /// Particles in all.
    pub n_particles: usize,
    /// `kBT` of the whole domain.
    pub kbt: Estimate,
    /// `kBT` of the solvent (species 0) and of the constituents (species 1), with bodies.
    pub kbt_solvent: Option<Estimate>,
    /// `kBT` of the constituents.
    pub kbt_constituents: Option<Estimate>,
    /// Translational and rotational temperatures of the bodies.
    pub kbt_bodies: Option<(Estimate, Estimate)>,
    /// Pressure `tr P / d`.
    pub pressure: Estimate,
    /// `P_xy`.
    pub pxy: Estimate,
    /// `eta = -<P_xy> / rate` (Lees-Edwards).
    pub viscosity: Option<Estimate>,
    /// `eta / eta_0` against the run without bodies.
    pub relative_viscosity: Option<Estimate>,
    /// The shear rate measured from the velocity profile, with its standard error.
    pub measured_rate: Option<(f64, Option<f64>)>,
    /// Exclusion radius from the RDF around the bodies (when sampled and reached).
    pub exclusion_radius: Option<f64>,
    /// The volume a body takes from the solvent, `integral (1 - g(q)) dV` over the sampled
    /// range of the solvent's g(q) around the bodies (when sampled): what
    /// `bodies.excluded_volume` asks for.
    pub excess_volume: Option<f64>,
    /// The bodies' self-diffusion coefficient (all axes; across the flow under Lees-Edwards),
    /// one sample per window of `bodies.diffusion_window`; with bodies.
    pub diffusion: Option<Estimate>,
    /// Solvent found inside the bodies' shells ([`LeakCheck`], every `10 run.sample_every`
    /// steps); with bodies.
    pub leaks: Option<LeakCheck>,
    /// How the bodies met ([`BodyPairs`]), with `bodies.pairs` and at least two bodies.
    #[serde(default)]
    pub pairs: Option<BodyPairsReport>,
}

/// What [`Scene::run`] returns; [`SceneReport::to_json`] writes it and
/// [`SceneReport::from_json`] reads it back.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SceneReport {
    /// One per run.
    pub runs: Vec<RunReport>,
    /// The dilute fit of the hydrodynamic radius (Lees-Edwards runs with fractions).
    pub hydrodynamic: Option<HydrodynamicFit>,
    /// Why the dilute fit gave no radius, when it was tried and failed (in words).
    pub hydrodynamic_failure: Option<String>,
}

impl SceneReport {
    /// The report as JSON (every run's estimates as `{"mean", "stderr", "blocks"}`, the
    /// dilute fit of the hydrodynamic radius), which [`Self::from_json`] reads back.
    pub fn to_json(&self) -> String {
        // every field is a number, a string or a list of them: this cannot fail
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// A report read back from [`Self::to_json`]'s text; `source` names it in the error.
    pub fn from_json(text: &str, source: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| DpdError::SceneFile {
            path: source.into(),
            line: e.line(),
            key: String::new(),
            message: e.to_string(),
        })
    }

    /// One CSV row per run: `n_bodies,fraction,kbt,kbt_stderr,pressure,pressure_stderr,
    /// viscosity,viscosity_stderr,relative_viscosity,relative_viscosity_stderr,kbt_solvent,
    /// kbt_solvent_stderr,kbt_constituents,kbt_constituents_stderr,exclusion_radius,diffusion,
    /// diffusion_stderr,leak_samples,leaking_samples,n_particles,excess_volume` (empty cells
    /// where a run has no value).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "n_bodies,fraction,kbt,kbt_stderr,pressure,pressure_stderr,viscosity,viscosity_stderr,relative_viscosity,relative_viscosity_stderr,kbt_solvent,kbt_solvent_stderr,kbt_constituents,kbt_constituents_stderr,exclusion_radius,diffusion,diffusion_stderr,leak_samples,leaking_samples,n_particles,excess_volume\n",
        );
        let pair = |e: Option<&Estimate>| {
            e.map_or(",".to_string(), |e| {
                let se = e.stderr.map_or(String::new(), |x| x.to_string());
                format!("{},{se}", e.mean)
            })
        };
        let opt = |x: Option<String>| x.unwrap_or_default();
        for r in &self.runs {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.n_bodies,
                r.fraction.map_or(String::new(), |x| x.to_string()),
                pair(Some(&r.kbt)),
                pair(Some(&r.pressure)),
                pair(r.viscosity.as_ref()),
                pair(r.relative_viscosity.as_ref()),
                pair(r.kbt_solvent.as_ref()),
                pair(r.kbt_constituents.as_ref()),
                opt(r.exclusion_radius.map(|x| x.to_string())),
                pair(r.diffusion.as_ref()),
                opt(r.leaks.as_ref().map(|l| l.samples().to_string())),
                opt(r.leaks.as_ref().map(|l| l.leaking_samples().to_string())),
                r.n_particles,
                opt(r.excess_volume.map(|x| x.to_string()))
            );
        }
        s
    }

    /// A readable summary, one line per run.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        for r in &self.runs {
            let _ = write!(s, "{:>4} bodies", r.n_bodies);
            if let Some(phi) = r.fraction {
                let _ = write!(s, " (phi {phi:.3})");
            }
            let _ = write!(s, ": kBT {}, pressure {}", r.kbt, r.pressure);
            if let Some(e) = &r.kbt_constituents {
                let _ = write!(s, ", constituents kBT {e}");
            }
            if let Some(e) = &r.viscosity {
                let _ = write!(s, ", eta {e}");
            }
            if let Some(e) = &r.relative_viscosity {
                let _ = write!(s, ", eta_r {e}");
            }
            if let Some(x) = r.exclusion_radius {
                let _ = write!(s, ", exclusion radius {x:.2}");
            }
            if let Some(e) = &r.diffusion {
                let _ = write!(s, ", D {e}");
            }
            if let Some(p) = &r.pairs {
                let onset = p.onset.map_or("-".into(), |x| format!("{x:.2}"));
                let _ = write!(
                    s,
                    ", bodies meet from {onset} (closest {:.3}), direct P_xy {} + contact {} of {}",
                    p.closest_ever, p.constituent_stress, p.contact_stress, r.pxy
                );
            }
            if let Some(l) = r.leaks.as_ref().filter(|l| l.leaks()) {
                let _ = write!(
                    s,
                    ", LEAKS: solvent inside in {} of {} samples (at most {})",
                    l.leaking_samples(),
                    l.samples(),
                    l.max_inside()
                );
            }
            s.push('\n');
        }
        if let Some(h) = &self.hydrodynamic {
            let se = h
                .radius_stderr
                .map_or("no error estimate".to_string(), |x| format!("{x:.4}"));
            let _ = writeln!(
                s,
                "hydrodynamic radius (dilute Einstein slope, {} points): {:.4} ± {se}",
                h.points, h.radius
            );
        } else if let Some(why) = &self.hydrodynamic_failure {
            let _ = writeln!(s, "hydrodynamic radius: none ({why})");
        }
        s
    }
}

/// `integral (1 - g(q) / g_far) dV` over the bins `(q, g)` of equal width (bin centres): the
/// volume the solvent leaves to a body. `g_far` is g's volume-weighted mean over the outer
/// fifth of the range: in a finite box the bodies' own excluded volume raises the solvent's
/// density above the `N / V` that normalises g, and g tends to that ratio, not to 1.
fn excess_volume(dim: usize, g: &[(f64, f64)]) -> f64 {
    let dq = match g {
        [a, b, ..] => b.0 - a.0,
        _ => return f64::NAN,
    };
    let shell = |q: f64| {
        let (lo, hi) = (q - 0.5 * dq, q + 0.5 * dq);
        if dim == 2 {
            std::f64::consts::PI * (hi * hi - lo * lo)
        } else {
            4.0 / 3.0 * std::f64::consts::PI * (hi.powi(3) - lo.powi(3))
        }
    };
    let q_max = g.last().map_or(0.0, |b| b.0);
    let (mut w, mut wg) = (0.0, 0.0);
    for &(q, g) in g.iter().filter(|b| b.0 > 0.8 * q_max) {
        w += shell(q);
        wg += shell(q) * g;
    }
    let far = wg / w;
    g.iter().map(|&(q, g)| shell(q) * (1.0 - g / far)).sum()
}

mod file {
    use super::Scene;
    use crate::error::{DpdError, Result, invalid};

    /// The 1-based line of byte `offset` in `text`.
    fn line_of(text: &str, offset: usize) -> usize {
        text[..offset.min(text.len())].matches('\n').count() + 1
    }

    /// The line where the dotted `key` (`bodies.stiffness`) is set, if it is.
    fn find_key(text: &str, key: &str) -> Option<usize> {
        let (table, name) = match key.rsplit_once('.') {
            Some((t, n)) => (t, n),
            None => ("", key),
        };
        let mut current = String::new();
        let mut table_line = None;
        for (k, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if let Some(h) = line.strip_prefix('[') {
                current = h.trim_end_matches(']').trim().to_string();
                if current == key {
                    table_line = Some(k + 1);
                }
                continue;
            }
            if let Some((lhs, _)) = line.split_once('=')
                && current == table
                && lhs.trim() == name
            {
                return Some(k + 1);
            }
        }
        table_line
    }

    /// The key set on line `line` (1-based), dotted with its table.
    fn key_on(text: &str, line: usize) -> String {
        let mut current = String::new();
        for (k, raw) in text.lines().enumerate() {
            let l = raw.split('#').next().unwrap_or("").trim();
            if let Some(h) = l.strip_prefix('[') {
                current = h.trim_end_matches(']').trim().to_string();
                if k + 1 == line {
                    return current;
                }
                continue;
            }
            if k + 1 == line {
                let name = l.split_once('=').map_or(l, |(lhs, _)| lhs).trim();
                return if current.is_empty() {
                    name.to_string()
                } else {
                    format!("{current}.{name}")
                };
            }
        }
        String::new()
    }

    impl Scene {
        /// Read a scene from TOML `text` (from the file `path`, for messages) and validate it
        /// ([`Scene::validate`]). Every error is a [`DpdError::SceneFile`] naming the key and
        /// its line: a syntax error, an unknown key, a value of the wrong type, an unknown
        /// name (integrator, model, layout, boundary), a value out of range.
        ///
        /// ```
        /// use dpd_core::scene::Scene;
        /// let scene = Scene::from_toml("dt = 0.005\n[fluid]\nkbt = 0.5\n", "inline")?;
        /// assert_eq!((scene.dt, scene.fluid.kbt), (0.005, 0.5));
        /// let err = Scene::from_toml("[run]\nsteps = 100\nblocks = 1\n", "inline").unwrap_err();
        /// assert_eq!(err.to_string().split(':').take(2).collect::<Vec<_>>(), ["inline", "3"]);
        /// # Ok::<(), dpd_core::DpdError>(())
        /// ```
        pub fn from_toml(text: &str, path: &str) -> Result<Scene> {
            let scene: Scene = toml::from_str(text).map_err(|e| {
                let line = e.span().map_or(0, |s| line_of(text, s.start));
                let message = e.message().trim().to_string();
                // serde names an unknown key in its message, without its table: take the
                // dotted key set on the error's line when it is that key
                let on_line = key_on(text, line);
                let key = match message
                    .strip_prefix("unknown field `")
                    .and_then(|m| m.split('`').next())
                {
                    Some(name) if on_line.rsplit('.').next() != Some(name) => name.to_string(),
                    _ => on_line,
                };
                DpdError::SceneFile {
                    path: path.to_string(),
                    line,
                    key,
                    message,
                }
            })?;
            scene.validate().map_err(|e| {
                let key = match &e {
                    DpdError::InvalidParameter { name, .. } => name.to_string(),
                    _ => String::new(),
                };
                DpdError::SceneFile {
                    path: path.to_string(),
                    line: find_key(text, &key).unwrap_or(0),
                    key,
                    message: e.to_string(),
                }
            })?;
            Ok(scene)
        }

        /// Read and validate the scene file at `path` ([`Scene::from_toml`]).
        pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Scene> {
            let p = path.as_ref();
            let text = std::fs::read_to_string(p).map_err(|e| DpdError::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })?;
            Self::from_toml(&text, &p.display().to_string())
        }

        /// The scene as TOML text (which [`Scene::from_toml`] reads back).
        pub fn to_toml(&self) -> Result<String> {
            toml::to_string(self)
                .map_err(|e| invalid("scene", e.to_string(), "cannot be written as TOML"))
        }
    }
}
