//! One colloid at the centre of a quiescent box (the paper's Figs. 3 and 4): its spring forces
//! step by step, the temperatures of the solvent, the constituents and the domain, and the
//! radial distribution of the solvent around it and around itself, whose rise defines the
//! exclusion radius.

use crate::bodies::{BodyModel, LayoutKind, Placement};
use crate::error::Result;
use crate::error::invalid;
use crate::geometry::{D2, D3};
use crate::io::Outputs;
use crate::observe::{BlockAverage, EXCLUSION_THRESHOLD, Estimate, SpringForces};
use crate::rheology::RheologySampler;
use crate::scene::{BodiesSpec, FluidSpec, ProgressFn, RunEvent, RunSpec, Scene};
use crate::simulation::{Simulation, Trigger};

/// One colloid's run: the paper's box and fluid at `kbt` unless changed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OneColloid {
    /// 2 (the paper's square of 4) or 3 (an octahedron of 6).
    pub dim: usize,
    /// Side of the square or cube.
    pub box_length: f64,
    /// Number density, constituents included.
    pub density: f64,
    /// Temperature.
    pub kbt: f64,
    /// Time step.
    pub dt: f64,
    /// Production steps.
    pub steps: u64,
    /// Steps before sampling.
    pub equilibrate: u64,
    /// Seed.
    pub seed: u64,
    /// Spring stiffness `H`.
    pub stiffness: f64,
    /// The body model.
    pub model: BodyModel,
    /// Steps between samples of the temperatures (the spring forces are recorded every step).
    pub every: u64,
    /// Also sample the radial distributions (Fig. 4).
    pub rdf: bool,
    /// The colloid's sites.
    pub shape: LayoutKind,
    /// Threads (`None`: all cores).
    pub threads: Option<usize>,
}

impl OneColloid {
    /// The paper's scene (2D, box 10, n = 4, dt = 0.01, H = 3000, its square colloid) at
    /// `kbt`, 2000 steps of equilibration, samples every 10 steps.
    pub fn paper(kbt: f64, steps: u64, seed: u64, model: BodyModel, rdf: bool) -> Self {
        Self {
            dim: 2,
            box_length: 10.0,
            density: 4.0,
            kbt,
            dt: 0.01,
            steps,
            equilibrate: 2000,
            seed,
            stiffness: 3000.0,
            model,
            every: 10,
            rdf,
            shape: LayoutKind::Paper,
            threads: None,
        }
    }

    /// The scene this run is: its settings checked by the scene's validation (named by their
    /// scene keys).
    pub fn scene(&self) -> Scene {
        Scene {
            dim: self.dim,
            box_length: self.box_length,
            density: self.density,
            dt: self.dt,
            seed: self.seed,
            threads: self.threads,
            fluid: FluidSpec {
                kbt: self.kbt,
                ..Default::default()
            },
            bodies: Some(BodiesSpec {
                model: self.model,
                layout: self.shape,
                stiffness: self.stiffness,
                count: Some(1),
                placement: Placement::Centre,
                min_distance: Some(0.0),
                ..Default::default()
            }),
            run: RunSpec {
                steps: self.steps.max(2 * self.every),
                equilibrate: self.equilibrate,
                sample_every: self.every,
                blocks: 2,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    /// Run it, writing the files of `plan` (and continuing from its restart file), telling
    /// `progress` the steps done.
    pub fn run(&self, plan: &Outputs, progress: &ProgressFn) -> Result<Measured> {
        match self.dim {
            2 => self.run_in::<D2>(plan, progress),
            3 => self.run_in::<D3>(plan, progress),
            d => Err(invalid("dim", d.to_string(), "must be 2 or 3")),
        }
    }

    fn run_in<D: crate::bodies::RigidDim>(
        &self,
        plan: &Outputs,
        progress: &ProgressFn,
    ) -> Result<Measured> {
        let mut sim: Simulation<D> = self.scene().simulation(0)?;
        // sampled every `every` steps from the first production step on, as the paper's
        // figures were made
        let mut sampler = RheologySampler::<D>::new(self.every)?
            .with_group("solvent", &[0])
            .with_group("constituents", &[1]);
        if self.rdf {
            let q_max = (0.5 * self.box_length).min(3.0);
            sampler = sampler.with_body_rdf(sim.boundary(), &[0], 0.01, q_max, 10)?;
        }
        let start = self.equilibrate;
        let first = Trigger {
            period: self.every,
            phase: (start + 1) % self.every,
            after: start,
            ..Trigger::default()
        };
        sim.attach("colloid", first, sampler)?;
        sim.attach(
            "springs",
            Trigger::every(1).after(start),
            SpringForces::new(),
        )?;
        plan.prepare(&mut sim)?;
        let total = self.equilibrate + self.steps;
        let tell = progress.clone();
        let seen = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(sim.step_count()));
        if sim.step_count() > 0 {
            progress(RunEvent::Steps(sim.step_count().min(total)));
        }
        sim.add(crate::io::Progress::new(1000, move |step| {
            let before = seen.swap(step, std::sync::atomic::Ordering::Relaxed);
            tell(RunEvent::Steps(step.saturating_sub(before)));
        }));
        sim.run_until(total)?;
        let sampler = sim.find::<RheologySampler<D>>("colloid").ok_or(invalid(
            "operation",
            "colloid",
            "the run lost its sampler",
        ))?;
        let group = |name: &str| {
            sampler
                .group(name)
                .map(|g| g.kbt.clone())
                .unwrap_or_default()
        };
        let (g_body, g_fluid, exclusion_radius) =
            sampler.body_rdf(EXCLUSION_THRESHOLD).unwrap_or_default();
        Ok(Measured {
            kbt: [group("solvent"), group("constituents"), sampler.kbt.clone()],
            spring: sim
                .find::<SpringForces>("springs")
                .map(|s| s.series.clone())
                .unwrap_or_default(),
            g_body,
            g_fluid,
            exclusion_radius,
        })
    }
}

/// What one colloid's run measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measured {
    /// `kBT` of the solvent, the constituents and the domain, one sample per sampling step.
    pub kbt: [BlockAverage; 3],
    /// Per step: spring force on constituent 0 (x, y) and the sum over the body (x, y).
    pub spring: Vec<[f64; 4]>,
    /// `g(q)` of the solvent around the body centre, and around itself (`(q, g)` at bin
    /// centres), when sampled.
    pub g_body: Vec<(f64, f64)>,
    /// See [`Self::g_body`].
    pub g_fluid: Vec<(f64, f64)>,
    /// The exclusion radius: the smallest `q` where `g` around the body reaches
    /// [`EXCLUSION_THRESHOLD`].
    pub exclusion_radius: Option<f64>,
}

/// The block-averaged temperatures and spring-force statistics of one run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// `kBT` of the solvent.
    pub kbt_solvent: Estimate,
    /// `kBT` of the constituents.
    pub kbt_constituents: Estimate,
    /// `kBT` of the domain.
    pub kbt_domain: Estimate,
    /// Spring force on constituent 0: mean of x and y.
    pub spring_mean: [f64; 2],
    /// Spring force on constituent 0: rms of x and y.
    pub spring_rms: [f64; 2],
    /// Rms of the sum of the spring forces over the body, x and y.
    pub sum_rms: [f64; 2],
}

impl Measured {
    /// Reduce the series with `blocks` blocks for the error bars.
    pub fn summary(&self, blocks: usize) -> Summary {
        let mean_rms = |col: usize| {
            let n = self.spring.len().max(1) as f64;
            let mean = self.spring.iter().map(|r| r[col]).sum::<f64>() / n;
            let rms = (self.spring.iter().map(|r| r[col] * r[col]).sum::<f64>() / n).sqrt();
            (mean, rms)
        };
        let ((fx, fx_rms), (fy, fy_rms)) = (mean_rms(0), mean_rms(1));
        let [s, c, d] = &self.kbt;
        Summary {
            kbt_solvent: s.estimate(blocks),
            kbt_constituents: c.estimate(blocks),
            kbt_domain: d.estimate(blocks),
            spring_mean: [fx, fy],
            spring_rms: [fx_rms, fy_rms],
            sum_rms: [mean_rms(2).1, mean_rms(3).1],
        }
    }
}
