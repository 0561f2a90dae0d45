//! A soak run: the paper's sheared suspension (box 10 x 10, n = 4, a = 18.75, sigma = 3,
//! s = 1/2, kBT = 1, 44 spring colloids of the square of 4 with H = 3000 and the balanced
//! base, phi_ex = 0.2, Lees-Edwards rate 0.1, dt = 0.01) for 10^7 steps by default, reporting
//! how the temperature drifts, how well the conserved momentum components hold, the largest
//! tether stretch, and writing checkpoints as it goes.
//!
//! Checkpoints (`--checkpoint`, every `--checkpoint-every` steps, default 10^6) are the
//! simulation's (`Simulation::restore` loads them) and also hold the soak's own statistics;
//! `--restart` continues a killed soak where its checkpoint was written and reports what the
//! uninterrupted soak reports. `--trajectory` and `--log` write a trajectory and a thermo log
//! as in every example.
//!
//! ```sh
//! cargo run --release --example soak -- --help
//! cargo run --release --example soak -- --steps 100000 --json soak.json
//! cargo run --release --example soak -- --checkpoint soak.ckpt --restart soak.ckpt
//! ```

mod common;

use clap::Parser;
use dpd_core::bodies::{PAPER_SQUARE_SIDE, SiteLayout, SitePolicy, SpringColloids, SuspensionSpec};
use dpd_core::io::Progress;
use dpd_core::observe::{BlockAverage, Estimate, kinetic_temperature, total_momentum};
use dpd_core::prelude::*;
use dpd_core::simulation::Flow;
use glam::DVec2;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// Soak run of the paper's sheared suspension: temperature drift, momentum, tether stretch.
#[derive(Parser, Debug)]
#[command(version, about, allow_negative_numbers = true)]
struct Args {
    /// Steps to run.
    #[arg(long, default_value_t = 10_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Lees-Edwards shear rate (0: an unsheared box with the same sliding images at rest).
    #[arg(long, default_value_t = 0.1, value_parser = common::finite)]
    rate: f64,
    /// Number of colloids (44 is the paper's phi_ex = 0.2 at kBT = 1).
    #[arg(long, default_value_t = 44)]
    colloids: usize,
    /// Tether stiffness H.
    #[arg(long, default_value_t = 3000.0, value_parser = common::positive)]
    stiffness: f64,
    /// Temperature kBT (sigma = 3, gamma = sigma^2 / (2 kBT)).
    #[arg(long, default_value_t = 1.0, value_parser = common::positive)]
    kbt: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.01, value_parser = common::positive)]
    dt: f64,
    /// Box side.
    #[arg(long = "box", default_value_t = 10.0, value_parser = common::positive)]
    side: f64,
    /// Steps at the start left out of the temperature statistics (the suspension starts out
    /// of equilibrium); momentum and tether stretch are watched from the first step.
    #[arg(long, default_value_t = 10_000)]
    equilibrate: u64,
    /// Sample the observables every this many steps.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    sample_every: u64,
    /// Blocks for the error bars and the drift fit (at least 3).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(3..=100_000))]
    blocks: u64,
    /// Seed of the initial state and of the pair noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Threads (default: all cores); the trajectory does not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=4096))]
    threads: Option<u64>,
    /// Write the results as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// No progress line.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    files: common::RunFiles,
    /// Stop, as if killed (exit status 3), after this step: for the tests of the restart.
    #[arg(long = "stop-after-steps", hide = true)]
    stop_after_steps: Option<u64>,
}

/// The paper's force: a = 18.75, sigma = 3, s = 1/2.
type Force = Dpd<WeightSHalf, OneSpecies>;

/// What the soak accumulates as it goes: an operation, saved with every checkpoint.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Watch {
    every: u64,
    equilibrate: u64,
    stiffness: f64,
    /// The total momentum at the start.
    p0: DVec2,
    kbt: BlockAverage,
    max_stretch: f64,
    stretch2: f64,
    n_stretch: u64,
    momentum_conserved: f64,
}

impl Operation<D2> for Watch {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.every)
    }
    fn kind(&self) -> &'static str {
        "soak"
    }
    fn needs_virial(&self) -> bool {
        false
    }
    fn act(&mut self, s: &Snapshot<'_, D2>) -> dpd_core::Result<Flow> {
        if s.step > self.equilibrate {
            self.kbt.push(kinetic_temperature(s.particles, s.boundary));
        }
        let n = s.particles.len() as f64;
        let dp = total_momentum(s.particles) - self.p0;
        self.momentum_conserved = self.momentum_conserved.max(dp.y.abs() / n);
        let bodies = (s.body_set as &dyn std::any::Any).downcast_ref::<SpringColloids<D2>>();
        for body in bodies.map_or(&[][..], |b| &b.bodies[..]) {
            for f in body.spring_forces() {
                let st = f.length() / self.stiffness;
                self.max_stretch = self.max_stretch.max(st);
                self.stretch2 += st * st;
                self.n_stretch += 1;
            }
        }
        Ok(Flow::Continue)
    }
    fn save(&self) -> dpd_core::Result<Option<Vec<u8>>> {
        dpd_core::io::encode(self).map(Some)
    }
    fn load(&mut self, bytes: &[u8], _step: u64) -> dpd_core::Result<()> {
        *self = dpd_core::io::decode(bytes, "soak")?;
        Ok(())
    }
}

/// What the run measured.
struct Soak {
    n: usize,
    steps: u64,
    kbt: Estimate,
    first_tenth: f64,
    last_tenth: f64,
    /// Slope of the block means of kBT (after the equilibration) against time, per 10^6
    /// steps, and its standard error.
    drift: (f64, Option<f64>),
    /// Largest `|P_a(t) - P_a(0)|` over the run and the conserved axes (y in 2D), per
    /// particle.
    momentum_conserved: f64,
    /// `P_x(end) - P_x(0)` per particle (changed by the Lees-Edwards pushes).
    momentum_x: f64,
    max_stretch: f64,
    rms_stretch: f64,
    checkpoints: u64,
    wall: f64,
}

/// Least-squares slope of `y` against `0, 1, ...` with its standard error (`None` below 3
/// points).
fn slope(y: &[f64]) -> (f64, Option<f64>) {
    let n = y.len() as f64;
    let mx = (n - 1.0) / 2.0;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = (0..y.len()).map(|i| (i as f64 - mx).powi(2)).sum();
    let sxy: f64 = y
        .iter()
        .enumerate()
        .map(|(i, v)| (i as f64 - mx) * (v - my))
        .sum();
    let b = sxy / sxx;
    if y.len() < 3 {
        return (b, None);
    }
    let rss: f64 = y
        .iter()
        .enumerate()
        .map(|(i, v)| (v - my - b * (i as f64 - mx)).powi(2))
        .sum();
    (b, Some((rss / (n - 2.0) / sxx).sqrt()))
}

/// The soak's description in its checkpoints (its settings but the threads and the files).
fn files_description(a: &Args) -> String {
    format!(
        "soak: rate {}, colloids {}, stiffness {}, kbt {}, dt {}, box {}, seed {}, steps {}, equilibrate {}, sample_every {}",
        a.rate,
        a.colloids,
        a.stiffness,
        a.kbt,
        a.dt,
        a.side,
        a.seed,
        a.steps,
        a.equilibrate,
        a.sample_every
    )
}

fn run(a: &Args) -> dpd_core::Result<Soak> {
    let plan = a.files.outputs(1_000_000);
    let boundary = LeesEdwards::<D2>::steady(a.side, a.rate)?;
    let layout = SiteLayout::square(PAPER_SQUARE_SIDE)?;
    let spec = SuspensionSpec {
        n_bodies: a.colloids,
        stiffness: a.stiffness,
        policy: SitePolicy::Balanced,
        kbt: a.kbt,
        seed: a.seed,
        ..SuspensionSpec::new(layout)
    };
    let (mut particles, bodies) = spec.springs(&boundary)?;
    particles.add_streaming_velocity(&boundary);
    let coefficients = PairCoefficients::from_sigma_kbt(18.75, 3.0, a.kbt)?;
    let force: Force = Dpd::new(WeightSHalf, OneSpecies(coefficients), 1.0)?;
    let mut builder = SimulationBuilder::new(boundary, particles, force)
        .bodies(bodies)
        .dt(a.dt)
        .seed(a.seed)
        // a checkpoint is continued only by the soak that wrote it
        .describe(files_description(a));
    if let Some(t) = a.threads {
        builder = builder.threads(t as usize);
    }
    let mut sim = builder.build()?;
    let n = sim.particles().len();
    let watch = Watch {
        every: a.sample_every,
        equilibrate: a.equilibrate,
        stiffness: a.stiffness,
        p0: total_momentum(sim.particles()),
        kbt: BlockAverage::new(),
        max_stretch: 0.0,
        stretch2: 0.0,
        n_stretch: 0,
        momentum_conserved: 0.0,
    };
    let watch = sim.add(watch);
    plan.prepare(&mut sim)?;
    let done = sim.step_count();
    let start = Instant::now();
    let (quiet, total, stop) = (a.quiet, a.steps, a.stop_after_steps);
    sim.add(Progress::new(1, move |step| {
        if stop == Some(step) {
            eprintln!("stopped after step {step}, as if killed (--stop-after-steps)");
            std::process::exit(3);
        }
        let every = total.div_ceil(200).max(1);
        if !quiet && (step % every == 0 || step == total) {
            let elapsed = start.elapsed().as_secs_f64();
            let rate = (step - done) as f64 / elapsed.max(1e-9);
            let clock = common::progress::clock;
            eprint!(
                "\rstep {step}/{total} ({:.0} %, elapsed {}, eta {}), {:.0} steps/s   ",
                100.0 * step as f64 / total as f64,
                clock(elapsed),
                clock((total - step) as f64 / rate),
                rate
            );
            let _ = std::io::stderr().flush();
        }
    }));
    sim.run_until(a.steps)?;
    let w = sim.operation(&watch)?.clone();
    let checkpoints = if plan.checkpoint.is_some() {
        a.steps.div_ceil(plan.checkpoint_every)
    } else {
        0
    };
    let (kbt, max_stretch, stretch2, n_stretch, momentum_conserved, p0) = (
        w.kbt.clone(),
        w.max_stretch,
        w.stretch2,
        w.n_stretch,
        w.momentum_conserved,
        w.p0,
    );
    if !a.quiet {
        eprintln!();
    }
    let blocks = a.blocks as usize;
    let samples = kbt.samples();
    let tenth = (samples.len() / 10).max(1).min(samples.len());
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let b = blocks.min(samples.len()).max(1);
    let len = samples.len() / b;
    let block_means: Vec<f64> = if len > 0 {
        samples[..len * b].chunks_exact(len).map(mean).collect()
    } else {
        Vec::new()
    };
    let (s, se) = slope(&block_means);
    let steps_per_block = (len as u64 * a.sample_every) as f64;
    let per_million = 1e6 / steps_per_block.max(1.0);
    Ok(Soak {
        n,
        steps: sim.step_count(),
        kbt: kbt.estimate(blocks),
        first_tenth: mean(&samples[..tenth]),
        last_tenth: mean(&samples[samples.len() - tenth..]),
        drift: (s * per_million, se.map(|e| e * per_million)),
        momentum_conserved,
        momentum_x: (total_momentum(sim.particles()) - p0).x / n as f64,
        max_stretch,
        rms_stretch: (stretch2 / n_stretch.max(1) as f64).sqrt(),
        checkpoints,
        wall: start.elapsed().as_secs_f64(),
    })
}

fn main() {
    let args: Args = common::parse();
    args.files
        .outputs(1_000_000)
        .validate()
        .unwrap_or_else(|e| common::fail(&common::message(&e)));
    let sampled = args.steps.saturating_sub(args.equilibrate);
    if sampled / args.sample_every < args.blocks {
        eprintln!(
            "error: --steps {} after --equilibrate {} give fewer samples than --blocks {} (one \
             sample every {} steps)",
            args.steps, args.equilibrate, args.blocks, args.sample_every
        );
        std::process::exit(2);
    }
    let r = match run(&args) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {}", common::message(&e));
            std::process::exit(1);
        }
    };
    let words = |v: Option<f64>| v.map_or("no estimate".into(), |x| format!("{x:.2e}"));
    println!(
        "Soak: the paper's suspension ({} colloids, H = {}, {} particles), rate {}, dt {}, {} steps in {:.0} s",
        args.colloids, args.stiffness, r.n, args.rate, args.dt, r.steps, r.wall
    );
    println!(
        "  kBT {} (target {}); first tenth {:.5}, last tenth {:.5}; drift {:+.2e} ± {} per 10^6 steps",
        r.kbt,
        args.kbt,
        r.first_tenth,
        r.last_tenth,
        r.drift.0,
        words(r.drift.1)
    );
    println!(
        "  momentum: largest |P_y - P_y(0)| / N = {:.3e} (conserved); P_x - P_x(0) = {:+.3e} per particle (Lees-Edwards pushes)",
        r.momentum_conserved, r.momentum_x
    );
    println!(
        "  tethers: largest stretch {:.5}, rms {:.5} (r_c units); {} checkpoints written",
        r.max_stretch, r.rms_stretch, r.checkpoints
    );
    if let Some(path) = &args.json {
        let mut j = common::Json::new();
        j.int("steps", r.steps)
            .int("equilibrate", args.equilibrate)
            .num("dt", args.dt)
            .num("shear_rate", args.rate)
            .int("n_particles", r.n as u64)
            .int("n_colloids", args.colloids as u64)
            .num("kbt_target", args.kbt)
            .mean("kbt", &r.kbt)
            .stderr("kbt_stderr", &r.kbt)
            .num("kbt_first_tenth", r.first_tenth)
            .num("kbt_last_tenth", r.last_tenth)
            .num("kbt_drift_per_million_steps", r.drift.0)
            .opt("kbt_drift_stderr", r.drift.1, "fewer than 3 blocks")
            .num("momentum_conserved_max_per_particle", r.momentum_conserved)
            .num("momentum_x_change_per_particle", r.momentum_x)
            .num("max_tether_stretch", r.max_stretch)
            .num("rms_tether_stretch", r.rms_stretch)
            .int("checkpoints", r.checkpoints)
            .num("wall_seconds", r.wall);
        j.write(&path.display().to_string());
    }
}
