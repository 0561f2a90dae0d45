//! A DPD fluid under steady Lees-Edwards shear: viscosity, velocity profile, temperature.
//!
//! Flow along x, gradient along y. Defaults are the paper's 2D fluid at shear rate 0.05 (image
//! speed 0.5 over a box of 10). The viscosity is `eta = -<P_xy> / shear_rate` with the kinetic
//! stress taken relative to the streaming profile (`dpd_core::rheology::shear_viscosity`); it
//! is printed next to the 2D mean-field kinetic-theory estimate.
//!
//! Built with the feature `mpi` and launched on two or more ranks (`mpirun -np P`), the same
//! run is split over the ranks by space (`dpd_core::distributed`), with the same flags and
//! files; rank 0 prints and writes.
//!
//! ```text
//! cargo run --release --example shear -- --help
//! cargo run --release --example shear -- --shear-rate 0.1 --steps 50000 --out target/shear
//! ```

mod common;

use clap::Parser;
use common::{FluidArgs, Json, Sampling, ThreadsArg, fail, nonzero_list, or_fail};
use dpd_core::bodies::RigidDim;
use dpd_core::observe::LinearFit;
use dpd_core::prelude::*;
use dpd_core::simulation::Handle;
use std::fmt::Write as _;
use std::time::Instant;

/// A DPD fluid under Lees-Edwards shear: viscosity, velocity profile and kBT.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true)]
struct Cli {
    #[command(flatten)]
    fluid: FluidArgs,
    /// Production steps.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Imposed shear rate dv_x/dy (finite, non-zero).
    #[arg(long = "shear-rate", default_value = "0.05", value_parser = nonzero_list)]
    shear_rate: common::List,
    /// Slabs of the velocity profile (at least 2).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(2..=1_000_000))]
    bins: u64,
    #[command(flatten)]
    sampling: Sampling,
    /// Directory for profile.csv.
    #[arg(long, value_name = "DIR")]
    out: Option<String>,
    /// Write the results as JSON to this path.
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
    #[command(flatten)]
    threads: ThreadsArg,
    #[command(flatten)]
    files: common::RunFiles,
}

struct Outcome {
    kbt: Estimate,
    eta: Estimate,
    fit: LinearFit,
    profile: Vec<(f64, Estimate)>,
    /// Production steps this process ran (fewer than asked after a restart) and their wall
    /// seconds.
    steps_run: u64,
    wall: f64,
    rebuilds_per_step: f64,
    /// Serial only.
    pairs_per_particle: f64,
}

/// What a distributed run adds to the report (on rank 0): where it ran, its halos, and the
/// MPI keys of the JSON.
struct Ranks {
    on: String,
    halo: String,
    json: Box<dyn Fn(&mut Json)>,
}

/// The run every process describes alike: the sheared box, the fluid started on the
/// streaming profile (so that equilibration is short), force, integrator, settings.
fn scene<D: RigidDim>(cli: &Cli, rate: f64, n: usize) -> Result<SimulationBuilder<D>> {
    let (c, s) = (&cli.fluid, &cli.sampling);
    let boundary = LeesEdwards::<D>::steady(c.l, rate)?;
    let mut particles = Particles::random_fluid(&boundary, n, c.kbt, 1.0, s.seed)?;
    particles.add_streaming_velocity(&boundary);
    let builder = SimulationBuilder::new(boundary, particles, c.params().kernel::<D>()?)
        .integrator_boxed(c.integrator().build::<D>(3000.0, 1.0, c.dt)?)
        .dt(c.dt)
        .seed(s.seed)
        // the run lengths are not part of it: a restart may run on further
        .describe("example shear");
    let builder = match c.skin {
        Some(skin) => builder.skin(skin),
        None => builder,
    };
    Ok(cli.threads.apply(builder))
}

/// The sampler both runs carry (with the velocity profile), acting after the equilibration.
fn sampler<D: Dim>(cli: &Cli) -> Result<(Trigger, RheologySampler<D>)> {
    let s = &cli.sampling;
    let sampler =
        RheologySampler::<D>::new(s.sample_every)?.with_profile(cli.bins as usize, cli.fluid.l)?;
    Ok((Trigger::every(s.sample_every).after(s.equilibrate), sampler))
}

/// The outcome from the sampler.
fn outcome<D: Dim>(
    cli: &Cli,
    rate: f64,
    sampler: &RheologySampler<D>,
    [steps_run, rebuilds]: [u64; 2],
    wall: f64,
) -> Result<Outcome> {
    let blocks = cli.sampling.blocks();
    let profile = match &sampler.profile {
        Some(p) => p.centres().into_iter().zip(p.estimates(blocks)).collect(),
        None => Vec::new(),
    };
    let fit = sampler
        .profile_fit(blocks)
        .ok_or(DpdError::InvalidParameter {
            name: "bins",
            value: cli.bins.to_string(),
            reason: "no profile was sampled",
        })?;
    Ok(Outcome {
        kbt: sampler.kbt.estimate(blocks),
        eta: sampler.shear_viscosity(rate, blocks)?,
        fit,
        profile,
        steps_run,
        wall,
        rebuilds_per_step: rebuilds as f64 / steps_run.max(1) as f64,
        pairs_per_particle: f64::NAN,
    })
}

fn run<D: RigidDim>(cli: &Cli, rate: f64, n: usize) -> Result<Outcome> {
    let s = &cli.sampling;
    let mut sim = scene::<D>(cli, rate, n)?.build()?;
    let (trigger, sampler) = sampler::<D>(cli)?;
    let sampler: Handle<RheologySampler<D>> = sim.attach("rheology", trigger, sampler)?;
    // the files, and a restart's state (the sampler comes back)
    cli.files.plan().prepare(&mut sim)?;
    sim.run_until(s.equilibrate)?;
    let from = sim.step_count();
    let builds0 = sim.interactions().list().builds();
    let t0 = Instant::now();
    sim.run_until(s.equilibrate + cli.steps)?;
    let wall = t0.elapsed().as_secs_f64();
    let steps_run = sim.step_count() - from;
    let rebuilds = sim.interactions().list().builds() - builds0;
    let mut o = outcome(
        cli,
        rate,
        sim.operation(&sampler)?,
        [steps_run, rebuilds],
        wall,
    )?;
    o.pairs_per_particle = sim.interactions().list().n_pairs() as f64 / n as f64;
    Ok(o)
}

/// The same run split over the ranks of `mpirun -np P`.
#[cfg(feature = "mpi")]
fn run_distributed<D: RigidDim>(
    cli: &Cli,
    job: &common::mpi::Job,
    rate: f64,
    n: usize,
) -> Result<(Outcome, Option<Ranks>)> {
    use dpd_core::distributed::DistributedSimulation;
    let s = &cli.sampling;
    let mut sim = DistributedSimulation::new(job.world(), None, scene::<D>(cli, rate, n)?)?;
    let (trigger, sampler) = sampler::<D>(cli)?;
    let sampler = sim.attach("rheology", trigger, sampler)?;
    sim.prepare(&cli.files.plan())?;
    sim.run_until(s.equilibrate)?;
    let (from, stats0) = (sim.step_count(), sim.gather_stats());
    let rebuilds0 = sim.stats().rebuilds;
    let t0 = Instant::now();
    sim.run_until(s.equilibrate + cli.steps)?;
    let wall = t0.elapsed().as_secs_f64();
    let steps_run = sim.step_count() - from;
    let rebuilds = sim.stats().rebuilds - rebuilds0;
    let ranks = stats0
        .zip(sim.gather_stats())
        .map(|(start, end)| common::mpi::RankCounts {
            start,
            end,
            steps: steps_run,
            grid: sim.grid().dims(),
        });
    let o = outcome(
        cli,
        rate,
        sim.operation(&sampler)?,
        [steps_run, rebuilds],
        wall,
    )?;
    let ranks = ranks.map(|r| Ranks {
        on: format!(" on {} MPI ranks (grid {:?})", job.size, r.grid),
        halo: r.line(),
        json: Box::new(move |j: &mut Json| common::mpi::json(j, &r)),
    });
    Ok((o, ranks))
}

/// 2D mean-field kinetic theory: `m kBT (s+1)(s+2) / (2 pi gamma rc^2)` (kinetic) plus
/// `3 pi gamma n^2 rc^4 / (4 (s+1)(s+2)(s+3)(s+4))` (dissipative), with m = 1.
fn kinetic_theory_2d(kbt: f64, gamma: f64, n: f64, s: f64, rc: f64) -> f64 {
    let pi = std::f64::consts::PI;
    kbt * (s + 1.0) * (s + 2.0) / (2.0 * pi * gamma * rc * rc)
        + 3.0 * pi * gamma * n * n * rc.powi(4)
            / (4.0 * (s + 1.0) * (s + 2.0) * (s + 3.0) * (s + 4.0))
}

fn main() {
    let cli: Cli = common::parse();
    cli.files.plan();
    cli.sampling.check_steps(cli.steps);
    let [rate] = cli.shear_rate.0[..] else {
        fail("--shear-rate takes one rate")
    };
    let n = cli.fluid.n_particles();
    #[cfg(feature = "mpi")]
    if let Some(job) = common::mpi::launched() {
        let (o, ranks) = or_fail(match cli.fluid.dim {
            2 => run_distributed::<D2>(&cli, &job, rate, n),
            _ => run_distributed::<D3>(&cli, &job, rate, n),
        });
        // rank 0 holds every rank's counts, and reports
        if let Some(ranks) = &ranks {
            report(&cli, rate, n, &o, Some(ranks));
        }
        return;
    }
    let o = or_fail(match cli.fluid.dim {
        2 => run::<D2>(&cli, rate, n),
        _ => run::<D3>(&cli, rate, n),
    });
    report(&cli, rate, n, &o, None);
}

/// Print the outcome and write profile.csv and the JSON (rank 0, or the one process).
fn report(cli: &Cli, rate: f64, n: usize, o: &Outcome, ranks: Option<&Ranks>) {
    let params = cli.fluid.params();
    let ns = o.wall * 1e9 / (n as f64 * o.steps_run.max(1) as f64);
    let on = ranks.map_or("", |r| r.on.as_str());
    println!(
        "Sheared DPD fluid{on}, {}, shear rate {}",
        cli.fluid.describe(n, cli.steps),
        rate
    );
    println!("  viscosity   = {}", common::pm_est(&o.eta, 4));
    if cli.fluid.dim == 2 && ranks.is_none() {
        let gamma = params.coefficients().map(|c| c.gamma).unwrap_or(f64::NAN);
        let kt = kinetic_theory_2d(params.kbt, gamma, cli.fluid.density, params.s, params.rc);
        println!(
            "  2D kinetic theory: {kt:.4} (measured / theory = {:.3})",
            o.eta.mean / kt
        );
    }
    println!(
        "  shear rate  = {:.5} measured from the profile, {} imposed",
        o.fit.slope, rate
    );
    if ranks.is_none() {
        let in_se = o
            .fit
            .max_deviation_in_stderr
            .map_or(common::NO_ERROR_BAR.to_string(), |z| {
                format!("{z:.1} standard errors")
            });
        println!(
            "  profile     : largest deviation from the fit {:.4} ({in_se})",
            o.fit.max_deviation
        );
    }
    println!(
        "  kBT         = {} (peculiar, target {})",
        o.kbt, params.kbt
    );
    match ranks {
        Some(r) => {
            println!(
                "  speed       = {ns:.1} ns per particle-step ({:.3} rebuilds per step)",
                o.rebuilds_per_step
            );
            println!("  halo        = {}", r.halo);
        }
        None => println!(
            "  speed       = {ns:.1} ns per particle-step ({:.3} rebuilds per step, {:.2} listed pairs per particle)",
            o.rebuilds_per_step, o.pairs_per_particle
        ),
    }
    if let Some(dir) = &cli.out {
        // an empty cell: no error bar (fewer than 2 blocks)
        let mut csv = String::from("y,vx,vx_stderr\n");
        for (y, e) in &o.profile {
            let _ = writeln!(csv, "{y},{},{}", e.mean, common::cell(e.stderr));
        }
        common::write_file(dir, "profile.csv", &csv);
    }
    if let Some(path) = &cli.json {
        let mut j = Json::new();
        j.int("dim", cli.fluid.dim)
            .int("n_particles", n as u64)
            .int("steps", cli.steps)
            .num("dt", cli.fluid.dt)
            .num("kbt_target", params.kbt)
            .mean("viscosity", &o.eta)
            .stderr("viscosity_stderr", &o.eta)
            .num("shear_rate_imposed", rate)
            .num("shear_rate_measured", o.fit.slope)
            .num("profile_max_deviation", o.fit.max_deviation)
            .mean("kbt", &o.kbt)
            .stderr("kbt_stderr", &o.kbt)
            .num("ns_per_particle_step", ns);
        if let Some(r) = ranks {
            (r.json)(&mut j);
        }
        j.write(path);
    }
}
