//! The largest stable time step of every integrator, against the tether stiffness `H` and the
//! conservative amplitude `a`.
//!
//! Scene: the paper's 2D suspension (box 10 x 10, n = 4, sigma = 3, kBT = 1, s = 1/2, 20
//! balanced spring colloids of 4 constituents on a square of side 0.25), with `a` and `H` varied
//! over `H` in {300, 1000, 3000, 10000, 30000} and `a` in {18.75, 75, 300}. A time step is
//! stable when `--steps` steps (default 10^4) run without `DpdError::Unstable` (non-finite
//! state, a particle moving more than `r_c / 2` in one step, or the kinetic temperature beyond
//! ten times the target). The largest stable `dt` is found by bisection in `log dt` between
//! 0.001 and 0.2 (stability is assumed monotonic in `dt`; one seed, so a value near the edge
//! can move by a bisection step with another seed).
//!
//! ```text
//! cargo run --release --example stability_map -- --quick
//! cargo run --release --example stability_map -- --json stability.json
//! ```

mod common;

use clap::Parser;
use common::{Json, ThreadsArg, fail};
use dpd_core::bodies::{SiteLayout, SitePolicy};
use dpd_core::io::Outputs;
use dpd_core::prelude::*;
use std::fmt::Write as _;

/// The integrators compared, by name (`dpd_core::integrators::IntegratorKind`).
const ALL_SCHEMES: [&str; 6] = [
    "velocity-verlet",
    "groot-warren-0.65",
    "dpd-vv",
    "shardlow-s1",
    "velocity-verlet+tethers",
    "shardlow-s1+tethers",
];

const STIFFNESSES: [f64; 5] = [300.0, 1000.0, 3000.0, 10000.0, 30000.0];
const AMPLITUDES: [f64; 3] = [18.75, 75.0, 300.0];
const DT_MIN: f64 = 0.001;
const DT_MAX: f64 = 0.2;

type Force = Dpd<WeightSHalf, OneSpecies, Conservative, Dissipative, RandomTerm>;

/// A relaxed scene every trial at its `a` and `H` starts from.
struct Start {
    builder: SimulationBuilder<D2>,
    /// Its settings, for the trials' checkpoints.
    what: String,
}

/// The output flags' plan of every trial (trial `k` writes `plan.for_run_continuing(k)`)
/// and the trials numbered so far.
static PLAN: std::sync::OnceLock<Outputs> = std::sync::OnceLock::new();
static TRIALS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// The scene at `a` and `H`, relaxed from its random start (where overlapping particles at
/// large `a` would trip the runaway check at any `dt`) by one unit of time at `dt = 0.001`
/// with the checks off and the thermostat on.
fn relaxed(a: f64, stiffness: f64, seed: u64) -> Result<Start> {
    let b = Periodic::<D2>::cube(10.0)?;
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 20,
        layout: SiteLayout::square(0.25)?,
        min_distance: 0.8,
        stiffness,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)?;
    let c = PairCoefficients::from_sigma_kbt(a, 3.0, 1.0)?;
    let f: Force = Dpd::new(WeightSHalf, OneSpecies(c), 1.0)?;
    let mut sim = with_threads(SimulationBuilder::new(b, p, f))
        .bodies(bodies)
        .dt(DT_MIN)
        .seed(seed)
        .max_step_displacement(f64::INFINITY)
        .temperature_runaway(f64::INFINITY)
        .build()?;
    sim.run(1000)?;
    // a running simulation wraps positions only at list builds: bring them into the box
    let mut relaxed = sim.particles().clone();
    relaxed.wrap_into(&b);
    Ok(Start {
        builder: SimulationBuilder::new(b, relaxed, f)
            .bodies_boxed(sim.bodies().clone_bodies())
            .seed(seed + 1),
        what: format!("a {a}, H {stiffness}, seed {seed}"),
    })
}

/// Whether `steps` steps at `dt` from `start` run without an `Unstable` error.
fn stable(
    scheme: IntegratorKind,
    start: &Start,
    stiffness: f64,
    dt: f64,
    steps: u64,
) -> Result<bool> {
    // every trial is a run with its own files, continued from its checkpoint after a
    // restart (a trial that went unstable goes unstable again from its last checkpoint)
    let k = TRIALS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let plan = PLAN
        .get()
        .map_or_else(Outputs::default, |p| p.for_run_continuing(k));
    let description = format!("{}, {scheme}, dt {dt}, steps {steps}", start.what);
    let builder = start
        .builder
        .clone()
        .dt(dt)
        .integrator_boxed(scheme.build::<D2>(stiffness, 1.0, dt)?)
        .describe(description);
    let outcome = with_threads(builder).build().and_then(|mut sim| {
        plan.prepare(&mut sim)?;
        sim.run_until(steps)
    });
    match outcome {
        Ok(()) => Ok(true),
        Err(DpdError::Unstable { .. }) => Ok(false),
        Err(e) => Err(e),
    }
}

/// Bisection in `log dt`: the largest stable `dt` found within `iterations` halvings of the
/// log interval (`None` if even `DT_MIN` is unstable).
fn largest_stable(
    scheme: IntegratorKind,
    start: &Start,
    stiffness: f64,
    steps: u64,
    iterations: u32,
) -> Result<Option<f64>> {
    if !stable(scheme, start, stiffness, DT_MIN, steps)? {
        return Ok(None);
    }
    if stable(scheme, start, stiffness, DT_MAX, steps)? {
        return Ok(Some(DT_MAX));
    }
    let (mut lo, mut hi) = (DT_MIN.ln(), DT_MAX.ln());
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        if stable(scheme, start, stiffness, mid.exp(), steps)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Some(lo.exp()))
}

/// Largest stable dt per integrator against H and a.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true, after_help = common::SWEEP_FILES)]
struct Cli {
    /// 10^3 steps per trial and a coarser bisection (`--quick`, or `--quick true|false`).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    quick: bool,
    /// Steps a stable dt must survive.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Bisection steps in log dt.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(0..=60))]
    iterations: u32,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the table as JSON to this path.
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
    #[command(flatten)]
    threads: ThreadsArg,
    #[command(flatten)]
    files: common::RunFiles,
}

/// `--threads`, for every run.
static THREADS: std::sync::OnceLock<Option<usize>> = std::sync::OnceLock::new();

/// Apply `--threads` to a builder.
fn with_threads(b: SimulationBuilder<D2>) -> SimulationBuilder<D2> {
    match THREADS.get().copied().flatten() {
        Some(n) => b.threads(n),
        None => b,
    }
}

fn main() {
    let cli: Cli = common::parse();
    let steps = if cli.quick { 1000 } else { cli.steps };
    let iterations = if cli.quick { 5 } else { cli.iterations };
    let seed = cli.seed;
    let _ = THREADS.set(cli.threads.get());
    // the trials in the order they run (the relaxations of the starts are not written)
    let _ = PLAN.set(cli.files.sweep(10_000));
    let mut md = String::from("| integrator | a |");
    for h in STIFFNESSES {
        let _ = write!(md, " H = {h} |");
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(STIFFNESSES.len()));
    md.push('\n');
    let mut rows = Vec::new();
    let mut starts = Vec::new();
    for a in AMPLITUDES {
        for h in STIFFNESSES {
            starts.push(
                relaxed(a, h, seed)
                    .unwrap_or_else(|e| fail(&format!("relaxing a = {a}, H = {h}: {e}"))),
            );
        }
    }
    let mut clock = common::progress::RunClock::new(
        (ALL_SCHEMES.len() * AMPLITUDES.len() * STIFFNESSES.len()) as u64,
    );
    for scheme in ALL_SCHEMES.map(|n| n.parse::<IntegratorKind>()) {
        let scheme = scheme.unwrap_or_else(|e| fail(&e.to_string()));
        for (ia, a) in AMPLITUDES.into_iter().enumerate() {
            let _ = write!(md, "| {} | {a} |", scheme);
            for (ih, h) in STIFFNESSES.into_iter().enumerate() {
                let start = &starts[ia * STIFFNESSES.len() + ih];
                let dt = largest_stable(scheme, start, h, steps, iterations)
                    .unwrap_or_else(|e| fail(&format!("{}: {e}", scheme)));
                let shown = dt.map_or("< 0.001".to_string(), |d| format!("{d:.4}"));
                eprintln!(
                    "{:<24} a {a:<6} H {h:<6} largest stable dt {shown} {}",
                    scheme,
                    clock.tick()
                );
                let _ = write!(md, " {shown} |");
                let mut j = Json::new();
                j.str("integrator", &scheme.to_string())
                    .num("a", a)
                    .num("stiffness", h)
                    .opt(
                        "largest_stable_dt",
                        dt,
                        "unstable at every dt tried (< 0.001)",
                    )
                    .int("steps", steps);
                rows.push(j.finish());
            }
            md.push('\n');
        }
    }
    print!("{md}");
    if let Some(path) = &cli.json {
        std::fs::write(path, format!("[\n{}]\n", rows.join(",\n")))
            .unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
    }
}
