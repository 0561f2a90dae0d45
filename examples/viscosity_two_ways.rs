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
use dpd_core::observe::{Estimate, OscillatoryShear, StressAutocorrelation, StressComponents};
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

/// A run of the three: built fresh, with a `RheologySampler` (`rheology`, kBT and `P_xy`)
/// and what `attach` adds sampling after `equilibrate` steps, its files attached and, with a
/// restart file in the plan, continued from it; run to its end.
#[allow(clippy::too_many_arguments)]
fn one_run<D: Dim>(
    a: &Args,
    k: usize,
    boundary: SimBox<D>,
    force: &dyn Fn() -> dpd_core::Result<Box<dyn dpd_core::forces::PairKernel<D>>>,
    n: usize,
    attach: impl FnOnce(&mut Simulation<D>, Trigger) -> dpd_core::Result<()>,
    equilibrate: u64,
    total: u64,
    label: &'static str,
) -> dpd_core::Result<Simulation<D>> {
    let seed = a.seed + k as u64;
    let mut particles = Particles::random_fluid(&boundary, n, a.kbt, 1.0, seed)?;
    particles.add_streaming_velocity(&boundary);
    let mut builder = SimulationBuilder::new(boundary, particles, force()?)
        .dt(a.dt)
        .seed(seed)
        .describe(a.description(k));
    if let Some(t) = a.threads {
        builder = builder.threads(t as usize);
    }
    let mut sim = builder.build()?;
    let after = Trigger::every(1).after(equilibrate);
    sim.attach("rheology", after.clone(), RheologySampler::<D>::new(1)?)?;
    attach(&mut sim, after)?;
    a.files
        .outputs(10_000)
        .for_run_continuing(k)
        .prepare(&mut sim)?;
    let shown = std::sync::Mutex::new(ProgressLine::new(label, total, a.quiet));
    sim.add(dpd_core::io::Progress::new(1, move |step| {
        if let Ok(mut p) = shown.lock() {
            p.at(step);
        }
    }));
    sim.run_until(total)?;
    Ok(sim)
}

/// The operation named `name` of `sim`, or an error.
fn found<'a, D: Dim, T: Operation<D>>(
    sim: &'a Simulation<D>,
    name: &str,
) -> dpd_core::Result<&'a T> {
    sim.find::<T>(name).ok_or(DpdError::InvalidParameter {
        name: "operation",
        value: name.into(),
        reason: "missing after the run",
    })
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
#[derive(Clone)]
struct ProgressLine {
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

impl ProgressLine {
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

/// The three runs, in dimension `D`.
fn runs<D: Dim>(a: &Args) -> dpd_core::Result<Report> {
    let params = DpdParams {
        a: a.a,
        sigma: a.sigma,
        kbt: a.kbt,
        s: a.s,
        rc: 1.0,
    };
    let force = || params.kernel::<D>();
    let equilibrate = steps_of(a.equilibrate, a.dt)?;
    let steps = steps_of(a.time, a.dt)?;
    let total = equilibrate + steps;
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

    // 1. Green-Kubo in the periodic box
    let periodic = Periodic::<D>::cube(a.side)?;
    let max_lag = steps_of(a.max_lag, a.dt)?.max(1) as usize;
    let block_samples = ((steps as usize) / blocks).max(max_lag + 1);
    let acf = StressAutocorrelation::new(
        &periodic,
        a.dt,
        max_lag,
        block_samples,
        StressComponents::Traceless,
    )?;
    let attach = |sim: &mut Simulation<D>, t: Trigger| sim.attach("green-kubo", t, acf).map(|_| ());
    let label = "run 1 of 3, Green-Kubo";
    let eq = one_run(
        a,
        0,
        periodic.into(),
        &force,
        n,
        attach,
        equilibrate,
        total,
        label,
    )?;
    let acf = found::<D, StressAutocorrelation<D>>(&eq, "green-kubo")?;
    let green_kubo = acf.viscosity(a.kbt, a.t_cut)?;
    let running = acf.running_integral(a.kbt)?;
    let kbt_equilibrium = found::<D, RheologySampler<D>>(&eq, "rheology")?
        .kbt
        .estimate(blocks);

    // 2. steady Lees-Edwards shear: eta = -<P_xy> / rate
    let sheared = LeesEdwards::<D>::steady(a.side, a.rate)?;
    let label = "run 2 of 3, Lees-Edwards";
    let nothing = |_: &mut Simulation<D>, _: Trigger| Ok(());
    let sh = one_run(
        a,
        1,
        sheared.into(),
        &force,
        n,
        nothing,
        equilibrate,
        total,
        label,
    )?;
    let sampler = found::<D, RheologySampler<D>>(&sh, "rheology")?;
    let lees_edwards = sampler.shear_viscosity(a.rate, blocks)?;
    let kbt_sheared = sampler.kbt.estimate(blocks);

    // 3. oscillatory Lees-Edwards shear, blocks of whole periods
    let strain_amplitude = a.strain_amplitude.unwrap_or(a.rate / a.omega);
    let protocol = ShearProtocol::Oscillatory {
        strain_amplitude,
        angular_frequency: a.omega,
    };
    let oscillating = LeesEdwards::<D>::new(Vect::<D>::splat(a.side), protocol)?;
    let periods = a.time * a.omega / std::f64::consts::TAU;
    let per_block = (periods / blocks as f64).floor().max(1.0) as u32;
    let fit = OscillatoryShear::new(strain_amplitude, a.omega, per_block)?;
    let attach =
        |sim: &mut Simulation<D>, t: Trigger| sim.attach("oscillatory", t, fit).map(|_| ());
    let label = "run 3 of 3, oscillatory";
    let os = one_run(
        a,
        2,
        oscillating.into(),
        &force,
        n,
        attach,
        equilibrate,
        total,
        label,
    )?;
    let fit = found::<D, OscillatoryShear>(&os, "oscillatory")?;
    Ok(Report {
        n,
        lees_edwards,
        green_kubo,
        dynamic: fit.dynamic_viscosity(),
        storage: fit.storage_modulus(),
        strain_amplitude,
        kbt_equilibrium,
        kbt_sheared,
        running,
    })
}

/// `(a - b) / sqrt(se_a^2 + se_b^2)`, or `None` without both errors.
fn z(a: &Estimate, b: &Estimate) -> Option<f64> {
    let (sa, sb) = (a.stderr?, b.stderr?);
    Some((a.mean - b.mean) / sa.hypot(sb))
}

fn main() {
    let args: Args = common::parse();
    args.files.sweep(10_000);
    let result = if args.dim == 2 {
        runs::<D2>(&args)
    } else {
        runs::<D3>(&args)
    };
    let r = match result {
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
            let se = e
                .stderr
                .map_or("no estimate".to_string(), |x| x.to_string());
            csv.push_str(&format!("{t},{},{se}\n", e.mean));
        }
        if let Err(e) = std::fs::write(path, csv) {
            eprintln!("error: cannot write {}: {e}", path.display());
            std::process::exit(2);
        }
    }
    if let Some(path) = &args.json {
        let mut j = common::Json::new();
        j.int("dim", u64::from(args.dim))
            .int("n_particles", r.n as u64)
            .num("kbt_target", args.kbt)
            .num("dt", args.dt)
            .num("time_per_run", args.time)
            .num("shear_rate", args.rate)
            .num("angular_frequency", args.omega)
            .num("strain_amplitude", r.strain_amplitude)
            .num("t_cut", args.t_cut);
        for (k, e) in [
            ("eta_lees_edwards", &r.lees_edwards),
            ("eta_green_kubo", &r.green_kubo),
            ("eta_dynamic", &r.dynamic),
            ("storage_modulus", &r.storage),
        ] {
            j.mean(k, e).stderr(&format!("{k}_stderr"), e);
        }
        j.opt(
            "green_kubo_minus_lees_edwards_in_stderr",
            difference,
            "no error bar",
        )
        .opt(
            "dynamic_minus_lees_edwards_in_stderr",
            dynamic_vs_le,
            "no error bar",
        )
        .mean("kbt_equilibrium", &r.kbt_equilibrium)
        .mean("kbt_sheared", &r.kbt_sheared);
        j.write(&path.display().to_string());
    }
}
