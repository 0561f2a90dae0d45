//! The shear viscosity of one DPD fluid measured three ways, each from its own run:
//!
//! 1. Lees-Edwards steady shear: `eta = -<P_xy> / rate` (block-averaged standard error);
//! 2. Green-Kubo in the unsheared box: `eta = V / kBT int_0^t_cut <P_xy(0) P_xy(t)> dt` over
//!    the traceless stress (`observe::StressAutocorrelation`), error from block integrals;
//! 3. oscillatory Lees-Edwards shear `gamma(t) = gamma_0 sin(omega t)`: `G''/omega`, which is
//!    `eta` for a Newtonian fluid, and `G'`, which is then near 0 (`observe::OscillatoryShear`).
//!
//! The Lees-Edwards and Green-Kubo values must agree within their errors; the report gives
//! their difference in combined standard errors.
//!
//! The three runs write the output flags' files one per run (run 0 Green-Kubo, 1 steady, 2
//! oscillatory: `PATH` with `.runK` before its extension) and restart from them, the
//! estimators' state included, so a killed run continues to the uninterrupted numbers.
//!
//! ```sh
//! cargo run --release --example viscosity_two_ways -- --help
//! cargo run --release --example viscosity_two_ways -- --time 1000 --json eta.json
//! ```

mod common;

use clap::Parser;
use dpd_core::geometry::Vect;
use dpd_core::io::{check_description, Checkpoint, Labels, Outputs, SaveState, Writers};
use dpd_core::observe::{
    kinetic_temperature, pressure_tensor, BlockAverage, Estimate, OscillatoryShear,
    StressAutocorrelation, StressComponents,
};
use dpd_core::prelude::*;
use std::io::Write;
use std::path::PathBuf;

/// The shear viscosity of one DPD fluid from Lees-Edwards shear, from the Green-Kubo
/// integral of the equilibrium stress autocorrelation, and from oscillatory shear.
#[derive(Parser, Debug, Clone)]
#[command(version, about, allow_negative_numbers = true, after_help = common::SWEEP_FILES)]
struct Args {
    /// Dimension (2 or 3).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    dim: u8,
    /// Box side (a square or cube).
    #[arg(long = "box", default_value_t = 10.0)]
    side: f64,
    /// Number density.
    #[arg(long, default_value_t = 4.0)]
    density: f64,
    /// Conservative amplitude a.
    #[arg(long, default_value_t = 18.75)]
    a: f64,
    /// Random amplitude sigma (gamma = sigma^2 / (2 kBT)).
    #[arg(long, default_value_t = 3.0)]
    sigma: f64,
    /// Temperature kBT.
    #[arg(long, default_value_t = 1.0)]
    kbt: f64,
    /// Exponent s of the dissipative weight.
    #[arg(long, default_value_t = 0.5)]
    s: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Sampled time units of each of the three runs.
    #[arg(long, default_value_t = 1000.0)]
    time: f64,
    /// Time units of equilibration before each run's sampling.
    #[arg(long, default_value_t = 20.0)]
    equilibrate: f64,
    /// Lees-Edwards shear rate of the steady run.
    #[arg(long, default_value_t = 0.1)]
    rate: f64,
    /// Angular frequency of the oscillatory run.
    #[arg(long, default_value_t = 0.2)]
    omega: f64,
    /// Strain amplitude of the oscillatory run (default: rate / omega, the same peak rate).
    #[arg(long)]
    strain_amplitude: Option<f64>,
    /// Upper limit of the Green-Kubo integral (on the plateau of the running integral).
    #[arg(long, default_value_t = 2.0)]
    t_cut: f64,
    /// Longest lag of the autocorrelation kept (>= t_cut).
    #[arg(long, default_value_t = 5.0)]
    max_lag: f64,
    /// Blocks for the error bars (at least 2).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(2..=10_000))]
    blocks: u64,
    /// Seed of the initial state and of the pair noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Threads (default: all cores); the results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=4096))]
    threads: Option<u64>,
    /// Write the results as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the running Green-Kubo integral (t, eta, stderr) as CSV to this file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// No progress line.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    files: common::RunFiles,
}

impl Args {
    /// What the checkpoints of run `k` hold to say which run they are: the settings that
    /// change its numbers.
    fn description(&self, k: usize) -> String {
        let a = Args {
            threads: None,
            json: None,
            csv: None,
            quiet: false,
            files: Default::default(),
            ..self.clone()
        };
        format!("viscosity_two_ways run {k}: {a:?}")
    }
}

/// A run's simulation, its files and the checkpoint it continues from (if any).
type Started<D, B, F> = (
    Simulation<D, B, F, GrootWarren, NoBodies>,
    Writers<D>,
    Option<Checkpoint>,
);

/// A run of the three, built fresh or from its checkpoint, with its files open; the
/// checkpoint is returned to restore the estimators from.
fn start<D, B, F>(
    plan: &Outputs,
    description: String,
    fresh: SimulationBuilder<D, B, F>,
    force: F,
    threads: Option<usize>,
) -> dpd_core::Result<Started<D, B, F>>
where
    D: Dim,
    B: Boundary<D> + dpd_core::io::Persist,
    F: PairForce<D>,
{
    let resume = plan.load_restart()?;
    if let Some(c) = &resume {
        check_description(c, &description)?;
    }
    let builder = match &resume {
        Some(c) => SimulationBuilder::restore(c, force)?,
        None => fresh,
    };
    let sim = with_threads(threads, builder).build()?;
    let labels = Labels::by_species(sim.particles(), &["fluid"])?;
    let mut files = plan.open_at(labels, sim.step_count())?;
    files.describe(description);
    Ok((sim, files, resume))
}

/// What the three runs measured.
struct Report {
    n: usize,
    lees_edwards: Estimate,
    green_kubo: Estimate,
    dynamic: Estimate,
    storage: Estimate,
    strain_amplitude: f64,
    kbt_equilibrium: Estimate,
    kbt_sheared: Estimate,
    running: Vec<(f64, Estimate)>,
}

/// Steps of `time` time units at `dt`.
fn steps_of(time: f64, dt: f64) -> dpd_core::Result<u64> {
    let n = time / dt;
    if !(0.0..1e12).contains(&n) {
        return Err(DpdError::InvalidParameter {
            name: "time",
            value: format!("{time} at dt {dt}"),
            reason: "must be finite, >= 0 and fewer than 10^12 steps",
        });
    }
    Ok(n.round() as u64)
}

/// A progress line on stderr, about every percent: the run, the share done, the elapsed time
/// and the estimated time left.
struct Progress {
    label: &'static str,
    total: u64,
    shown: u64,
    quiet: bool,
    started: std::time::Instant,
}

/// `m:ss`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}", s / 60, s % 60)
}

impl Progress {
    fn new(label: &'static str, total: u64, quiet: bool) -> Self {
        Self {
            label,
            total,
            shown: u64::MAX,
            quiet,
            started: std::time::Instant::now(),
        }
    }
    fn at(&mut self, step: u64) {
        if self.quiet || self.total == 0 {
            return;
        }
        let pct = 100 * step / self.total;
        if pct != self.shown {
            self.shown = pct;
            let elapsed = self.started.elapsed().as_secs_f64();
            let left = elapsed * (self.total - step) as f64 / step.max(1) as f64;
            eprint!(
                "\r{}: {pct:3}%, elapsed {}, eta {}   ",
                self.label,
                clock(elapsed),
                clock(left)
            );
            let _ = std::io::stderr().flush();
            if step == self.total {
                eprintln!();
            }
        }
    }
}

/// `builder` on `threads` threads, or on the builder's default (all cores).
fn with_threads<D: Dim, B: Boundary<D>, F: PairForce<D>>(
    threads: Option<usize>,
    builder: SimulationBuilder<D, B, F>,
) -> SimulationBuilder<D, B, F> {
    match threads {
        Some(t) => builder.threads(t),
        None => builder,
    }
}

/// The three runs for one composed force.
struct Runs<'a> {
    args: &'a Args,
}

impl<D: Dim> ForceVisitor<D> for Runs<'_> {
    type Output = dpd_core::Result<Report>;

    fn visit<F: PairForce<D>>(self, force: F) -> dpd_core::Result<Report> {
        let a = self.args;
        let threads = a.threads.map(|t| t as usize);
        let equilibrate = steps_of(a.equilibrate, a.dt)?;
        let steps = steps_of(a.time, a.dt)?;
        let blocks = a.blocks as usize;
        let n = (a.density * a.side.powi(D::D as i32)).round();
        if !(n.is_finite() && (2.0..=1e8).contains(&n)) {
            return Err(DpdError::InvalidParameter {
                name: "density",
                value: a.density.to_string(),
                reason: "density times volume must give between 2 and 10^8 particles",
            });
        }
        let n = n as usize;

        let plan = a.files.outputs(10_000);

        // 1. Green-Kubo in the periodic box
        let periodic = Periodic::<D>::cube(a.side)?;
        let particles = Particles::random_fluid(&periodic, n, a.kbt, 1.0, a.seed)?;
        let fresh = SimulationBuilder::new(periodic, particles, force.clone())
            .dt(a.dt)
            .seed(a.seed);
        let (mut sim, mut files, resume) = start(
            &plan.for_run_continuing(0),
            a.description(0),
            fresh,
            force.clone(),
            threads,
        )?;
        let max_lag = steps_of(a.max_lag, a.dt)?.max(1) as usize;
        let block_samples = ((steps as usize) / blocks).max(max_lag + 1);
        let mut acf = StressAutocorrelation::new(
            sim.boundary(),
            a.dt,
            max_lag,
            block_samples,
            StressComponents::Traceless,
        )?;
        let mut kbt_eq = BlockAverage::new();
        if let Some(c) = &resume {
            acf.restore_state("acf", c)?;
            kbt_eq.restore_state("kbt", c)?;
        }
        let mut progress = Progress::new("run 1 of 3, Green-Kubo", equilibrate + steps, a.quiet);
        for k in sim.step_count()..equilibrate + steps {
            files.step(&mut sim, k >= equilibrate)?;
            if k >= equilibrate {
                acf.push(&pressure_tensor(
                    sim.particles(),
                    sim.boundary(),
                    sim.pair_measure(),
                ))?;
                kbt_eq.push(kinetic_temperature(sim.particles(), sim.boundary()));
            }
            files.checkpoint_if_due(&sim, &[("acf", &acf as &dyn SaveState), ("kbt", &kbt_eq)])?;
            progress.at(k + 1);
        }
        files.finish(&sim, &[("acf", &acf as &dyn SaveState), ("kbt", &kbt_eq)])?;
        let green_kubo = acf.viscosity(a.kbt, a.t_cut)?;
        let running = acf.running_integral(a.kbt)?;

        // 2. steady Lees-Edwards shear
        let sheared = LeesEdwards::<D>::steady(a.side, a.rate)?;
        let mut particles = Particles::random_fluid(&sheared, n, a.kbt, 1.0, a.seed + 1)?;
        particles.add_streaming_velocity(&sheared);
        let fresh = SimulationBuilder::new(sheared, particles, force.clone())
            .dt(a.dt)
            .seed(a.seed + 1);
        let (mut sim, mut files, resume) = start(
            &plan.for_run_continuing(1),
            a.description(1),
            fresh,
            force.clone(),
            threads,
        )?;
        let mut eta = BlockAverage::new();
        let mut kbt_sh = BlockAverage::new();
        if let Some(c) = &resume {
            eta.restore_state("eta", c)?;
            kbt_sh.restore_state("kbt", c)?;
        }
        let mut progress = Progress::new("run 2 of 3, Lees-Edwards", equilibrate + steps, a.quiet);
        for k in sim.step_count()..equilibrate + steps {
            files.step(&mut sim, k >= equilibrate)?;
            if k >= equilibrate {
                let p = pressure_tensor(sim.particles(), sim.boundary(), sim.pair_measure());
                eta.push(-p[0][1] / a.rate);
                kbt_sh.push(kinetic_temperature(sim.particles(), sim.boundary()));
            }
            files.checkpoint_if_due(&sim, &[("eta", &eta as &dyn SaveState), ("kbt", &kbt_sh)])?;
            progress.at(k + 1);
        }
        files.finish(&sim, &[("eta", &eta as &dyn SaveState), ("kbt", &kbt_sh)])?;
        let lees_edwards = eta.estimate(blocks);

        // 3. oscillatory Lees-Edwards shear, blocks of whole periods
        let strain_amplitude = a.strain_amplitude.unwrap_or(a.rate / a.omega);
        let protocol = ShearProtocol::Oscillatory {
            strain_amplitude,
            angular_frequency: a.omega,
        };
        let oscillating = LeesEdwards::<D>::new(Vect::<D>::splat(a.side), protocol)?;
        let mut particles = Particles::random_fluid(&oscillating, n, a.kbt, 1.0, a.seed + 2)?;
        particles.add_streaming_velocity(&oscillating);
        let fresh = SimulationBuilder::new(oscillating, particles, force.clone())
            .dt(a.dt)
            .seed(a.seed + 2);
        let (mut sim, mut files, resume) = start(
            &plan.for_run_continuing(2),
            a.description(2),
            fresh,
            force,
            threads,
        )?;
        let periods = a.time * a.omega / std::f64::consts::TAU;
        let per_block = (periods / blocks as f64).floor().max(1.0) as u32;
        let mut fit = OscillatoryShear::new(strain_amplitude, a.omega, per_block)?;
        if let Some(c) = &resume {
            fit.restore_state("oscillatory", c)?;
        }
        let mut progress = Progress::new("run 3 of 3, oscillatory", equilibrate + steps, a.quiet);
        for k in sim.step_count()..equilibrate + steps {
            files.step(&mut sim, k >= equilibrate)?;
            if k >= equilibrate {
                let p = pressure_tensor(sim.particles(), sim.boundary(), sim.pair_measure());
                fit.push(sim.boundary().time(), p[0][1])?;
            }
            files.checkpoint_if_due(&sim, &[("oscillatory", &fit)])?;
            progress.at(k + 1);
        }
        files.finish(&sim, &[("oscillatory", &fit)])?;
        Ok(Report {
            n,
            lees_edwards,
            green_kubo,
            dynamic: fit.dynamic_viscosity(),
            storage: fit.storage_modulus(),
            strain_amplitude,
            kbt_equilibrium: kbt_eq.estimate(blocks),
            kbt_sheared: kbt_sh.estimate(blocks),
            running,
        })
    }
}

/// `(a - b) / sqrt(se_a^2 + se_b^2)`, or `None` without both errors.
fn z(a: &Estimate, b: &Estimate) -> Option<f64> {
    let (sa, sb) = (a.stderr?, b.stderr?);
    Some((a.mean - b.mean) / sa.hypot(sb))
}

/// A JSON number, or the string "no estimate" for a missing error bar.
fn json_num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x}"),
        _ => "\"no estimate\"".into(),
    }
}

fn main() {
    let args: Args = common::parse();
    args.files.sweep(10_000);
    let params = DpdParams {
        a: args.a,
        sigma: args.sigma,
        kbt: args.kbt,
        s: args.s,
        rc: 1.0,
    };
    let runs = Runs { args: &args };
    let result = if args.dim == 2 {
        params.dispatch::<D2, _>(runs)
    } else {
        params.dispatch::<D3, _>(runs)
    };
    let r = match result.and_then(|r| r) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {}", common::message(&e));
            std::process::exit(2);
        }
    };
    let difference = z(&r.green_kubo, &r.lees_edwards);
    let dynamic_vs_le = z(&r.dynamic, &r.lees_edwards);
    println!(
        "Shear viscosity of the DPD fluid a = {}, sigma = {}, kBT = {}, s = {}, {}D box {} \
         (N = {}), dt = {}, {} time units per run",
        args.a, args.sigma, args.kbt, args.s, args.dim, args.side, r.n, args.dt, args.time
    );
    println!(
        "  Lees-Edwards, rate {}:               eta = {}",
        args.rate, r.lees_edwards
    );
    println!(
        "  Green-Kubo, t_cut {}:                eta = {}",
        args.t_cut, r.green_kubo
    );
    println!(
        "  oscillatory, omega {}, gamma_0 {:.3}: G''/omega = {}, G' = {}",
        args.omega, r.strain_amplitude, r.dynamic, r.storage
    );
    let words = |z: Option<f64>| z.map_or("no estimate".into(), |z| format!("{z:+.2}"));
    println!(
        "  Green-Kubo - Lees-Edwards: {} combined standard errors; G''/omega - Lees-Edwards: {}",
        words(difference),
        words(dynamic_vs_le)
    );
    println!(
        "  kBT: equilibrium {}, sheared {} (target {})",
        r.kbt_equilibrium, r.kbt_sheared, args.kbt
    );
    if let Some(path) = &args.csv {
        let mut csv = String::from("t_cut,eta,eta_stderr\n");
        for (t, e) in &r.running {
            csv.push_str(&format!("{t},{},{}\n", e.mean, json_num(e.stderr)));
        }
        if let Err(e) = std::fs::write(path, csv) {
            eprintln!("error: cannot write {}: {e}", path.display());
            std::process::exit(2);
        }
    }
    if let Some(path) = &args.json {
        let fields = [
            ("dim", format!("{}", args.dim)),
            ("n_particles", format!("{}", r.n)),
            ("kbt_target", format!("{}", args.kbt)),
            ("dt", format!("{}", args.dt)),
            ("time_per_run", format!("{}", args.time)),
            ("shear_rate", format!("{}", args.rate)),
            ("angular_frequency", format!("{}", args.omega)),
            ("strain_amplitude", format!("{}", r.strain_amplitude)),
            ("t_cut", format!("{}", args.t_cut)),
            ("eta_lees_edwards", json_num(Some(r.lees_edwards.mean))),
            ("eta_lees_edwards_stderr", json_num(r.lees_edwards.stderr)),
            ("eta_green_kubo", json_num(Some(r.green_kubo.mean))),
            ("eta_green_kubo_stderr", json_num(r.green_kubo.stderr)),
            ("eta_dynamic", json_num(Some(r.dynamic.mean))),
            ("eta_dynamic_stderr", json_num(r.dynamic.stderr)),
            ("storage_modulus", json_num(Some(r.storage.mean))),
            ("storage_modulus_stderr", json_num(r.storage.stderr)),
            (
                "green_kubo_minus_lees_edwards_in_stderr",
                json_num(difference),
            ),
            (
                "dynamic_minus_lees_edwards_in_stderr",
                json_num(dynamic_vs_le),
            ),
            ("kbt_equilibrium", json_num(Some(r.kbt_equilibrium.mean))),
            ("kbt_sheared", json_num(Some(r.kbt_sheared.mean))),
        ];
        let body: Vec<String> = fields
            .iter()
            .map(|(k, v)| format!("  \"{k}\": {v}"))
            .collect();
        if let Err(e) = std::fs::write(path, format!("{{\n{}\n}}\n", body.join(",\n"))) {
            eprintln!("error: cannot write {}: {e}", path.display());
            std::process::exit(2);
        }
    }
}
