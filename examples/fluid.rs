//! A plain DPD fluid in 2D or 3D: temperature, pressure, momentum drift and speed.
//!
//! Defaults are the paper's 2D fluid (box 10 x 10, n = 4, a = 18.75, sigma = 3, kBT = 1,
//! s = 1/2, dt = 0.01, velocity Verlet). Built with the feature `mpi` and launched on two or
//! more ranks (`mpirun -np P`), the same run is split over the ranks by space
//! (`dpd_core::distributed`), with the same flags and files; rank 0 prints and writes.
//!
//! ```text
//! cargo run --release --example fluid -- --help
//! cargo run --release --example fluid -- --dim 3 --density 3 --a 25 --s 2 --box 10
//! ```

mod common;

use clap::Parser;
use common::{FluidArgs, Json, Sampling, ThreadsArg, or_fail};
use dpd_core::bodies::RigidDim;
use dpd_core::geometry::Vect;
use dpd_core::prelude::*;
use dpd_core::simulation::{Flow, Handle};
use std::time::Instant;

/// A DPD fluid: measured kBT, pressure, momentum drift and ns per particle-step.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true)]
struct Cli {
    #[command(flatten)]
    fluid: FluidArgs,
    /// Production steps.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    #[command(flatten)]
    sampling: Sampling,
    /// Write the results as JSON to this path.
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
    #[command(flatten)]
    threads: ThreadsArg,
    #[command(flatten)]
    files: common::RunFiles,
}

/// The total momentum and `sum m |v|` at the start of production (after `at` steps): the
/// reference of the momentum drift. An operation, so that a checkpoint keeps it and a restart
/// measures the drift of the whole production.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
struct ProductionStart {
    at: u64,
    /// `[P_x, P_y(, P_z), sum m |v|]`.
    start: Option<Vec<f64>>,
}

impl ProductionStart {
    fn keep<D: Dim>(&mut self, momentum: Vect<D>, scale: f64) {
        if self.start.is_none() {
            self.start = Some((0..D::D).map(|a| momentum.get(a)).chain([scale]).collect());
        }
    }

    /// `|P(now) - P(start)| / sum m |v|(start)`.
    fn drift<D: Dim>(&self, momentum: Vect<D>) -> f64 {
        let Some(s) = &self.start else {
            return f64::NAN;
        };
        let p0 = Vect::<D>::from_fn(|a| s[a]);
        (momentum - p0).length_squared().sqrt() / s[D::D]
    }
}

impl<D: Dim> Operation<D> for ProductionStart {
    fn trigger(&self) -> Trigger {
        Trigger::at(&[self.at])
    }
    fn kind(&self) -> &'static str {
        "production-start"
    }
    fn needs_virial(&self) -> bool {
        false
    }
    fn start(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        // a run that starts in production (no equilibration) starts here
        if s.step >= self.at {
            Operation::<D>::act(self, s)?;
        }
        Ok(())
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        let p = s.particles;
        let scale: f64 = p
            .velocities()
            .iter()
            .zip(p.masses())
            .map(|(v, m)| m * v.length_squared().sqrt())
            .sum();
        self.keep::<D>(total_momentum(p), scale);
        Ok(Flow::Continue)
    }
    fn save(&self) -> Result<Option<Vec<u8>>> {
        dpd_core::io::encode(self).map(Some)
    }
    fn load(&mut self, bytes: &[u8], _step: u64) -> Result<()> {
        *self = dpd_core::io::decode(bytes, "production-start")?;
        Ok(())
    }
}

/// Under MPI: the same numbers from the ranks' sums (the same bits on every rank).
#[cfg(feature = "mpi")]
impl<D: RigidDim> dpd_core::distributed::DistributedOperation<D> for ProductionStart {
    fn start_on_ranks(&mut self, v: &dpd_core::distributed::RankView<'_, D>) -> Result<()> {
        if v.step() >= self.at {
            self.act_on_ranks(v)?;
        }
        Ok(())
    }
    fn act_on_ranks(&mut self, v: &dpd_core::distributed::RankView<'_, D>) -> Result<Flow> {
        if self.start.is_none() {
            let p = v.local_particles();
            let local: f64 = v
                .owned()
                .into_iter()
                .map(|k| p.masses()[k] * p.velocities()[k].length_squared().sqrt())
                .sum();
            let scale = v.sum_in_rank_order(&[local])[0];
            self.keep::<D>(v.thermo().momentum, scale);
        }
        Ok(Flow::Continue)
    }
}

/// The run every process describes alike: box, fluid, force, integrator, settings.
fn scene<D: RigidDim>(cli: &Cli, n: usize) -> Result<SimulationBuilder<D>> {
    let (c, s) = (&cli.fluid, &cli.sampling);
    let boundary = Periodic::<D>::cube(c.l)?;
    let particles = Particles::random_fluid(&boundary, n, c.kbt, 1.0, s.seed)?;
    let builder = SimulationBuilder::new(boundary, particles, c.params().kernel::<D>()?)
        .integrator_boxed(c.integrator().build::<D>(3000.0, 1.0, c.dt)?)
        .dt(c.dt)
        .seed(s.seed)
        // the run lengths are not part of it: a restart may run on further
        .describe("example fluid");
    let builder = match c.skin {
        Some(skin) => builder.skin(skin),
        None => builder,
    };
    Ok(cli.threads.apply(builder))
}

/// The operations both runs carry: the sampler after the equilibration and the production
/// start.
fn samplers<D: Dim>(cli: &Cli) -> Result<(Trigger, RheologySampler<D>, ProductionStart)> {
    let s = &cli.sampling;
    let trigger = Trigger::every(s.sample_every).after(s.equilibrate);
    let start = ProductionStart {
        at: s.equilibrate,
        start: None,
    };
    Ok((trigger, RheologySampler::new(s.sample_every)?, start))
}

struct Outcome {
    kbt: Estimate,
    pressure: Estimate,
    momentum_drift: f64,
    /// Production steps this process ran (fewer than asked after a restart) and their
    /// wall seconds.
    steps_run: u64,
    wall: f64,
    rebuilds_per_step: f64,
    /// Serial only.
    pairs_per_particle: f64,
    memory_per_particle: f64,
}

/// What a distributed run adds to the report (on rank 0): where it ran, its halos, and the
/// MPI keys of the JSON.
struct Ranks {
    on: String,
    halo: String,
    json: Box<dyn Fn(&mut Json)>,
}

fn run<D: RigidDim>(cli: &Cli, n: usize) -> Result<Outcome> {
    let s = &cli.sampling;
    let mut sim = scene::<D>(cli, n)?.build()?;
    let (trigger, sampler, start) = samplers::<D>(cli)?;
    let sampler = sim.attach("rheology", trigger, sampler)?;
    let start: Handle<ProductionStart> =
        sim.attach("production-start", Trigger::at(&[s.equilibrate]), start)?;
    // the files, and a restart's state (the sampler and the production start come back)
    cli.files.plan().prepare(&mut sim)?;
    sim.run_until(s.equilibrate)?;
    let from = sim.step_count();
    let builds0 = sim.interactions().list().builds();
    let t0 = Instant::now();
    sim.run_until(s.equilibrate + cli.steps)?;
    let wall = t0.elapsed().as_secs_f64();
    let steps_run = sim.step_count() - from;
    let steps = steps_run.max(1) as f64;
    let sampler = sim.operation(&sampler)?;
    Ok(Outcome {
        kbt: sampler.kbt.estimate(s.blocks()),
        pressure: sampler.pressure.estimate(s.blocks()),
        momentum_drift: sim
            .operation(&start)?
            .drift::<D>(total_momentum(sim.particles())),
        steps_run,
        wall,
        rebuilds_per_step: (sim.interactions().list().builds() - builds0) as f64 / steps,
        pairs_per_particle: sim.interactions().list().n_pairs() as f64 / n as f64,
        memory_per_particle: sim.memory_bytes() as f64 / n as f64,
    })
}

/// The same run split over the ranks of `mpirun -np P`.
#[cfg(feature = "mpi")]
fn run_distributed<D: RigidDim>(
    cli: &Cli,
    job: &common::mpi::Job,
    n: usize,
) -> Result<(Outcome, Option<Ranks>)> {
    use dpd_core::distributed::DistributedSimulation;
    let s = &cli.sampling;
    let mut sim = DistributedSimulation::new(job.world(), None, scene::<D>(cli, n)?)?;
    let (trigger, sampler, start) = samplers::<D>(cli)?;
    let sampler = sim.attach("rheology", trigger, sampler)?;
    let start = sim.attach_on_ranks("production-start", Trigger::at(&[s.equilibrate]), start)?;
    sim.prepare(&cli.files.plan())?;
    sim.run_until(s.equilibrate)?;
    let (from, stats0) = (sim.step_count(), sim.gather_stats());
    let t0 = Instant::now();
    sim.run_until(s.equilibrate + cli.steps)?;
    let wall = t0.elapsed().as_secs_f64();
    let steps_run = sim.step_count() - from;
    let ranks = stats0
        .zip(sim.gather_stats())
        .map(|(start, end)| common::mpi::RankCounts {
            start,
            end,
            steps: steps_run,
            grid: sim.grid().dims(),
        });
    let momentum = sim.thermo().momentum;
    let sampler = sim.operation(&sampler)?;
    let outcome = Outcome {
        kbt: sampler.kbt.estimate(s.blocks()),
        pressure: sampler.pressure.estimate(s.blocks()),
        momentum_drift: sim.operation(&start)?.drift::<D>(momentum),
        steps_run,
        wall,
        rebuilds_per_step: ranks.as_ref().map_or(0.0, |r| r.rebuilds_per_step()),
        pairs_per_particle: f64::NAN,
        memory_per_particle: f64::NAN,
    };
    let ranks = ranks.map(|r| Ranks {
        on: format!(" on {} MPI ranks (grid {:?})", job.size, r.grid),
        halo: r.line(),
        json: Box::new(move |j: &mut Json| {
            j.opt("memory_bytes_per_particle", None, "not measured under MPI");
            common::mpi::json(j, &r);
        }),
    });
    Ok((outcome, ranks))
}

fn main() {
    let cli: Cli = common::parse();
    cli.files.plan();
    cli.sampling.check_steps(cli.steps);
    let n = cli.fluid.n_particles();
    #[cfg(feature = "mpi")]
    if let Some(job) = common::mpi::launched() {
        let (o, ranks) = or_fail(match cli.fluid.dim {
            2 => run_distributed::<D2>(&cli, &job, n),
            _ => run_distributed::<D3>(&cli, &job, n),
        });
        // rank 0 holds every rank's counts, and reports
        if let Some(ranks) = &ranks {
            report(&cli, n, &o, Some(ranks));
        }
        return;
    }
    let o = or_fail(match cli.fluid.dim {
        2 => run::<D2>(&cli, n),
        _ => run::<D3>(&cli, n),
    });
    report(&cli, n, &o, None);
}

/// Print the outcome and write the JSON (rank 0, or the one process).
fn report(cli: &Cli, n: usize, o: &Outcome, ranks: Option<&Ranks>) {
    let ns = o.wall * 1e9 / (n as f64 * o.steps_run.max(1) as f64);
    let on = ranks.map_or("", |r| r.on.as_str());
    println!("DPD fluid{on}, {}", cli.fluid.describe(n, cli.steps));
    println!("  kBT        = {}  (target {})", o.kbt, cli.fluid.kbt);
    println!("  pressure   = {}", o.pressure);
    println!("  |dP| / sum m|v| over the run = {:.3e}", o.momentum_drift);
    match ranks {
        Some(r) => {
            println!(
                "  speed      = {ns:.1} ns per particle-step ({:.3} rebuilds per step)",
                o.rebuilds_per_step
            );
            println!("  halo       = {}", r.halo);
        }
        None => {
            println!(
                "  speed      = {ns:.1} ns per particle-step ({:.3} rebuilds per step, {:.2} listed pairs per particle)",
                o.rebuilds_per_step, o.pairs_per_particle
            );
            println!(
                "  memory     = {:.0} bytes per particle",
                o.memory_per_particle
            );
        }
    }
    let Some(path) = &cli.json else {
        return;
    };
    let mut j = Json::new();
    j.int("dim", cli.fluid.dim)
        .int("n_particles", n as u64)
        .int("steps", cli.steps)
        .num("dt", cli.fluid.dt)
        .num("kbt_target", cli.fluid.kbt)
        .mean("kbt", &o.kbt)
        .stderr("kbt_stderr", &o.kbt)
        .mean("pressure", &o.pressure)
        .stderr("pressure_stderr", &o.pressure)
        .num("ns_per_particle_step", ns)
        .num("momentum_drift", o.momentum_drift)
        .num("rebuilds_per_step", o.rebuilds_per_step);
    match ranks {
        Some(r) => (r.json)(&mut j),
        None => {
            j.num("memory_bytes_per_particle", o.memory_per_particle);
        }
    }
    j.write(path);
}
