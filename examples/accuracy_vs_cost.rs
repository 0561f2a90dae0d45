//! Run time against error for every integrator and time step.
//!
//! For each integrator and `dt` in {0.005, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06}, on three
//! scenes:
//!
//! - `fluid-2d`: the paper's fluid (box 20 x 20, n = 4, a = 18.75, sigma = 3, kBT = 1, s = 1/2);
//! - `fluid-3d`: the standard fluid (box 8^3, n = 3, a = 25, sigma = 3, kBT = 1, s = 2);
//! - `colloids-2d`: the paper's fluid in a box 10 x 10 with 20 spring colloids (balanced base,
//!   `H = 3000`, square of side 0.25);
//!
//! it measures the error in kBT, in pressure and in `g(r)` (L2 over `r < r_c`) against a
//! `dt = 0.001` reference run with velocity Verlet, for the colloids the constituents' kBT error
//! (against the target, which is exact) and the error in their mean tether energy (against the
//! reference), and the cost as wall time per particle per unit of simulated time (stepping only,
//! timed by the example; run it on a quiet machine). Error bars are block-averaged standard
//! errors (20 blocks), combined with the reference's.
//!
//! Writes `accuracy.csv`, `accuracy.md` and `accuracy.svg` under `--out`, and the rows as JSON
//! with `--json PATH`.
//!
//! ```text
//! cargo run --release --example accuracy_vs_cost -- --quick
//! cargo run --release --example accuracy_vs_cost
//! ```

mod common;

use clap::Parser;
use common::plot::{Mark, Panel, Series, write_svg};
use common::{Json, ThreadsArg, fail, non_negative, positive};
use dpd_core::bodies::{BodyHooks, SiteLayout, SitePolicy};
use dpd_core::bodies::{RigidDim, SpringColloids};
use dpd_core::forces::WeightFunction;
use dpd_core::io::Outputs;
use dpd_core::observe::{kinetic_temperature_where, rdf_l2_difference};
use dpd_core::prelude::*;
use dpd_core::simulation::Flow;
use std::fmt::Write as _;
use std::time::Instant;

const DTS: [f64; 7] = [0.005, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06];
const REFERENCE_DT: f64 = 0.001;
const STIFFNESS: f64 = 3000.0;
const BLOCKS: usize = 20;
/// Simulated time between samples.
const SAMPLE_TIME: f64 = 0.06;

/// The integrators compared, by name (`dpd_core::integrators::IntegratorKind`); the last two
/// differ from their inner scheme only when there are tethers.
const ALL_SCHEMES: [&str; 6] = [
    "velocity-verlet",
    "groot-warren-0.65",
    "dpd-vv",
    "shardlow-s1",
    "velocity-verlet+tethers",
    "shardlow-s1+tethers",
];

/// An integrator of the table by name.
fn scheme(name: &str) -> IntegratorKind {
    name.parse()
        .unwrap_or_else(|e| fail(&format!("integrator {name}: {e}")))
}

/// `--threads`, for every run.
static THREADS: std::sync::OnceLock<Option<usize>> = std::sync::OnceLock::new();

/// The scenes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Scene {
    Fluid2d,
    Fluid3d,
    Colloids2d,
}

impl Scene {
    fn name(self) -> &'static str {
        match self {
            Scene::Fluid2d => "fluid-2d",
            Scene::Fluid3d => "fluid-3d",
            Scene::Colloids2d => "colloids-2d",
        }
    }
    fn schemes(self) -> Vec<IntegratorKind> {
        let names: &[&str] = match self {
            Scene::Colloids2d => &ALL_SCHEMES,
            _ => &ALL_SCHEMES[..4],
        };
        names.iter().map(|n| scheme(n)).collect()
    }
}

/// What one run measured.
#[derive(Clone, Debug)]
struct Measured {
    kbt: Estimate,
    pressure: Estimate,
    constituents: Option<Estimate>,
    tethers: Option<Estimate>,
    g: Option<AnyRdf>,
    seconds: f64,
    particles: usize,
    sim_time: f64,
}

/// Mean tether energy per constituent in units of kBT, for scenes that have tethers.
fn tether_energy<D: RigidDim>(bodies: &dyn BodyHooks<D>) -> Option<f64> {
    let set = (bodies as &dyn std::any::Any).downcast_ref::<SpringColloids<D>>()?;
    let (mut e, mut n) = (0.0, 0usize);
    for b in &set.bodies {
        for f in b.spring_forces() {
            e += 0.5 * f.length_squared() / b.stiffness();
            n += 1;
        }
    }
    Some(e / n.max(1) as f64)
}

/// Samples kBT, pressure and the constituents' kBT, the tether energy, g(r) from the
/// neighbour list, and the wall time spent stepping between its samples; saved with the
/// run's checkpoints, so a restart continues them (the time included).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct Sampler<D: Dim> {
    every: u64,
    kbt: BlockAverage,
    pressure: BlockAverage,
    constituents: BlockAverage,
    tethers: BlockAverage,
    g: RadialDistribution<D>,
    seconds: f64,
    #[serde(skip)]
    last: Option<Instant>,
}

impl<D: RigidDim> Operation<D> for Sampler<D> {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.every)
    }
    fn kind(&self) -> &'static str {
        "accuracy"
    }
    fn start(&mut self, _s: &Snapshot<'_, D>) -> Result<()> {
        self.last = Some(Instant::now());
        Ok(())
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        if let Some(t) = self.last {
            self.seconds += t.elapsed().as_secs_f64();
        }
        self.kbt.push(kinetic_temperature(s.particles, s.boundary));
        self.pressure
            .push(pressure(s.particles, s.boundary, s.measured));
        self.constituents
            .push(kinetic_temperature_where(s.particles, s.boundary, |sp| {
                sp == 1
            }));
        // the list is current for the positions right after a step
        self.g.sample_pair_list(
            s.boundary,
            s.particles.positions(),
            s.interactions.list().pairs(),
        )?;
        if let Some(e) = tether_energy(s.body_set) {
            self.tethers.push(e);
        }
        self.last = Some(Instant::now());
        Ok(Flow::Continue)
    }
    fn save(&self) -> Result<Option<Vec<u8>>> {
        dpd_core::io::encode(self).map(Some)
    }
    fn load(&mut self, bytes: &[u8], _step: u64) -> Result<()> {
        *self = dpd_core::io::decode(bytes, "accuracy")?;
        Ok(())
    }
}

/// A g(r) of either dimension.
#[derive(Clone, Debug)]
enum AnyRdf {
    D2(RadialDistribution<D2>),
    D3(RadialDistribution<D3>),
}

impl AnyRdf {
    /// L2 difference over `r < r_c` (NaN between different dimensions).
    fn l2(&self, other: &AnyRdf) -> Result<f64> {
        match (self, other) {
            (AnyRdf::D2(a), AnyRdf::D2(b)) => rdf_l2_difference(a, b, 1.0),
            (AnyRdf::D3(a), AnyRdf::D3(b)) => rdf_l2_difference(a, b, 1.0),
            _ => Ok(f64::NAN),
        }
    }
}

/// The dimensions whose g(r) an [`AnyRdf`] holds.
trait Rdf: RigidDim {
    fn any(g: RadialDistribution<Self>) -> AnyRdf;
}
impl Rdf for D2 {
    fn any(g: RadialDistribution<D2>) -> AnyRdf {
        AnyRdf::D2(g)
    }
}
impl Rdf for D3 {
    fn any(g: RadialDistribution<D3>) -> AnyRdf {
        AnyRdf::D3(g)
    }
}

/// The output flags' plan of every run (run `k` writes `plan.for_run_continuing(k)`) and the
/// runs numbered so far.
static PLAN: std::sync::OnceLock<Outputs> = std::sync::OnceLock::new();
static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// The files of the next run.
fn next_files() -> Outputs {
    let k = RUNS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    PLAN.get()
        .map_or_else(Outputs::default, |p| p.for_run_continuing(k))
}

/// Equilibrate for `equilibrate` and sample for `time` units of simulated time, writing the
/// files of the next run (and continuing from its checkpoint, samples and the measured time
/// included); `what` names the run in its checkpoints.
fn measure<D: Rdf>(
    builder: SimulationBuilder<D>,
    scheme: IntegratorKind,
    dt: f64,
    equilibrate: f64,
    time: f64,
    seed: u64,
    what: &str,
) -> Result<Measured> {
    let description =
        format!("{what}, dt {dt}, seed {seed}, equilibrate {equilibrate}, time {time}");
    let builder = builder
        .integrator_boxed(scheme.build::<D>(STIFFNESS, 1.0, dt)?)
        .dt(dt)
        .seed(seed)
        .describe(description);
    let mut sim = match THREADS.get().copied().flatten() {
        Some(n) => builder.threads(n),
        None => builder,
    }
    .build()?;
    let steps = |t: f64| (t / dt).round() as u64;
    let every = steps(SAMPLE_TIME).max(1);
    let chunks = (steps(time) / every).max(2 * BLOCKS as u64);
    let start = steps(equilibrate);
    let sampler = Sampler {
        every,
        kbt: BlockAverage::new(),
        pressure: BlockAverage::new(),
        constituents: BlockAverage::new(),
        tethers: BlockAverage::new(),
        g: RadialDistribution::<D>::with_default_dq(sim.boundary(), 1.0)?,
        seconds: 0.0,
        last: None,
    };
    let sampler = sim.attach("accuracy", Trigger::every(every).after(start), sampler)?;
    next_files().prepare(&mut sim)?;
    sim.run_until(start)?;
    sim.run_until(start + chunks * every)?;
    let has_bodies = sim.bodies().active();
    let particles = sim.particles().len();
    let s = sim.remove(sampler)?;
    Ok(Measured {
        kbt: s.kbt.estimate(BLOCKS),
        pressure: s.pressure.estimate(BLOCKS),
        constituents: has_bodies.then(|| s.constituents.estimate(BLOCKS)),
        tethers: has_bodies.then(|| s.tethers.estimate(BLOCKS)),
        seconds: s.seconds,
        particles,
        sim_time: (chunks * every) as f64 * dt,
        g: Some(D::any(s.g)),
    })
}

/// A fluid of `n` particles in a periodic cube of side `l`, run with `scheme` at `dt`.
#[allow(clippy::too_many_arguments)]
fn fluid<D: Rdf, W: WeightFunction>(
    l: f64,
    n: usize,
    params: DpdParams,
    weight: W,
    scheme: IntegratorKind,
    dt: f64,
    equilibrate: f64,
    time: f64,
    seed: u64,
) -> Result<Measured> {
    let b = Periodic::<D>::cube(l)?;
    let p = Particles::random_fluid(&b, n, params.kbt, 1.0, seed)?;
    let f = Dpd::<_, _, Conservative, Dissipative, RandomTerm>::new(
        weight,
        OneSpecies(params.coefficients()?),
        params.rc,
    )?;
    let what = format!("{} fluid, N {n}, box {l}, {scheme}", D::D);
    measure(
        SimulationBuilder::new(b, p, f),
        scheme,
        dt,
        equilibrate,
        time,
        seed,
        &what,
    )
}

/// Build the scene and run it with `scheme` at `dt`.
fn run(
    scene: Scene,
    scheme: IntegratorKind,
    dt: f64,
    equilibrate: f64,
    time: f64,
    seed: u64,
) -> Result<Measured> {
    match scene {
        Scene::Fluid2d => fluid::<D2, _>(
            20.0,
            1600,
            DpdParams::paper(),
            WeightSHalf,
            scheme,
            dt,
            equilibrate,
            time,
            seed,
        ),
        Scene::Fluid3d => fluid::<D3, _>(
            8.0,
            1536,
            DpdParams::groot_warren(),
            WeightS2,
            scheme,
            dt,
            equilibrate,
            time,
            seed,
        ),
        Scene::Colloids2d => {
            let b = Periodic::<D2>::cube(10.0)?;
            let layout = SiteLayout::square(0.25)?;
            let (p, bodies) = dpd_core::bodies::SuspensionSpec {
                density: 4.0,
                n_bodies: 20,
                layout: layout.clone(),
                min_distance: 0.8,
                stiffness: STIFFNESS,
                policy: SitePolicy::Balanced,
                kbt: 1.0,
                seed,
                placement: dpd_core::bodies::Placement::Random,
                solvent_clearance: 0.0,
                excluded_volume: None,
            }
            .springs(&b)?;
            let f = Dpd::<_, _, Conservative, Dissipative, RandomTerm>::new(
                WeightSHalf,
                OneSpecies(DpdParams::paper().coefficients()?),
                1.0,
            )?;
            measure(
                SimulationBuilder::new(b, p, f).bodies(bodies),
                scheme,
                dt,
                equilibrate,
                time,
                seed,
                &format!("colloids-2d, {scheme}"),
            )
        }
    }
}

/// One row of the table.
struct Row {
    scene: Scene,
    scheme: String,
    dt: f64,
    /// `None` when the run went unstable (with the message).
    result: std::result::Result<Errors, String>,
}

/// Errors against the reference, each `(value, standard error)`.
struct Errors {
    kbt: (f64, f64),
    pressure: (f64, f64),
    g_l2: f64,
    constituents: Option<(f64, f64)>,
    tethers: Option<(f64, f64)>,
    /// Microseconds of wall time per particle per unit of simulated time.
    cost: f64,
}

fn difference(a: Estimate, b: Estimate) -> (f64, f64) {
    (
        a.mean - b.mean,
        a.stderr
            .unwrap_or(f64::NAN)
            .hypot(b.stderr.unwrap_or(f64::NAN)),
    )
}

fn relative(a: Estimate, b: Estimate) -> (f64, f64) {
    let (d, e) = difference(a, b);
    (d / b.mean, e / b.mean.abs())
}

fn errors(m: &Measured, r: &Measured) -> Result<Errors> {
    Ok(Errors {
        kbt: difference(m.kbt, r.kbt),
        pressure: relative(m.pressure, r.pressure),
        g_l2: match (&m.g, &r.g) {
            (Some(a), Some(b)) => a.l2(b)?,
            _ => f64::NAN,
        },
        constituents: m
            .constituents
            .map(|c| (c.mean - 1.0, c.stderr.unwrap_or(f64::NAN))),
        tethers: match (m.tethers, r.tethers) {
            (Some(a), Some(b)) => Some(relative(a, b)),
            _ => None,
        },
        cost: 1e6 * m.seconds / (m.particles as f64 * m.sim_time),
    })
}

fn pm((v, e): (f64, f64), scale: f64, digits: usize) -> String {
    format!("{:.*} ± {:.*}", digits, v * scale, digits, e * scale)
}

fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| scene | integrator | dt | kBT error (%) | pressure error (%) | g(r) L2 | constituents' kBT error (%) | tether energy error (%) | µs per particle per time unit |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        match &r.result {
            Ok(e) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {:.4} | {} | {} | {:.3} |",
                    r.scene.name(),
                    r.scheme,
                    r.dt,
                    pm(e.kbt, 100.0, 2),
                    pm(e.pressure, 100.0, 2),
                    e.g_l2,
                    e.constituents.map_or("".into(), |c| pm(c, 100.0, 1)),
                    e.tethers.map_or("".into(), |c| pm(c, 100.0, 1)),
                    e.cost
                );
            }
            Err(what) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | unstable: {} | | | | | |",
                    r.scene.name(),
                    r.scheme,
                    r.dt,
                    what.replace('|', "/")
                );
            }
        }
    }
    s
}

fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "scene,integrator,dt,stable,kbt_error,kbt_error_stderr,pressure_rel_error,pressure_rel_error_stderr,g_l2,constituents_kbt_error,constituents_kbt_error_stderr,tether_energy_rel_error,tether_energy_rel_error_stderr,us_per_particle_time\n",
    );
    let opt = |o: Option<(f64, f64)>| o.map_or(",".to_string(), |(v, e)| format!("{v},{e}"));
    for r in rows {
        match &r.result {
            Ok(e) => {
                let _ = writeln!(
                    s,
                    "{},{},{},true,{},{},{},{},{},{},{},{}",
                    r.scene.name(),
                    r.scheme,
                    r.dt,
                    e.kbt.0,
                    e.kbt.1,
                    e.pressure.0,
                    e.pressure.1,
                    e.g_l2,
                    opt(e.constituents),
                    opt(e.tethers),
                    e.cost
                );
            }
            Err(_) => {
                let _ = writeln!(
                    s,
                    "{},{},{},false,,,,,,,,,,",
                    r.scene.name(),
                    r.scheme,
                    r.dt
                );
            }
        }
    }
    s
}

/// The rows of a CSV written by [`csv`] (an unstable row keeps no message).
fn read_csv(text: &str) -> Vec<Row> {
    let scene = |s: &str| match s {
        "fluid-2d" => Scene::Fluid2d,
        "fluid-3d" => Scene::Fluid3d,
        "colloids-2d" => Scene::Colloids2d,
        other => fail(&format!("unknown scene {other} in the CSV")),
    };
    let scheme = |s: &str| {
        ALL_SCHEMES
            .iter()
            .find(|k| **k == s)
            .map(|k| k.to_string())
            .unwrap_or_else(|| fail(&format!("unknown integrator {s} in the CSV")))
    };
    let num = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
    let pair = |a: &str, b: &str| (!a.is_empty()).then(|| (num(a), num(b)));
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            if c.len() < 14 {
                fail(&format!("short CSV line: {l}"));
            }
            let result = if c[3] == "true" {
                Ok(Errors {
                    kbt: (num(c[4]), num(c[5])),
                    pressure: (num(c[6]), num(c[7])),
                    g_l2: num(c[8]),
                    constituents: pair(c[9], c[10]),
                    tethers: pair(c[11], c[12]),
                    cost: num(c[13]),
                })
            } else {
                Err("unstable".to_string())
            };
            Row {
                scene: scene(c[0]),
                scheme: scheme(c[1]),
                dt: num(c[2]),
                result,
            }
        })
        .collect()
}

fn json(rows: &[Row]) -> String {
    let items: Vec<Json> = rows
        .iter()
        .map(|r| {
            let mut j = Json::new();
            j.str("scene", r.scene.name())
                .str("integrator", &r.scheme)
                .num("dt", r.dt);
            match &r.result {
                Ok(e) => {
                    j.value("stable", &true)
                        .num("kbt_error", e.kbt.0)
                        .num("kbt_error_stderr", e.kbt.1)
                        .num("pressure_rel_error", e.pressure.0)
                        .num("pressure_rel_error_stderr", e.pressure.1)
                        .num("g_l2", e.g_l2);
                    if let Some((v, se)) = e.constituents {
                        j.num("constituents_kbt_error", v)
                            .num("constituents_kbt_error_stderr", se);
                    }
                    if let Some((v, se)) = e.tethers {
                        j.num("tether_energy_rel_error", v)
                            .num("tether_energy_rel_error_stderr", se);
                    }
                    j.num("us_per_particle_time", e.cost);
                }
                Err(what) => {
                    j.value("stable", &false).str("unstable", what);
                }
            }
            j
        })
        .collect();
    serde_json::to_string_pretty(&items).unwrap_or_default() + "\n"
}

/// Error against cost, log-log, one curve per integrator: a row of three panels per scene
/// (fluids: kBT, pressure, g(r); colloids: the constituents' kBT, the tether energy, g(r)). Each
/// error is floored at its standard error, so that points within the noise sit on it.
fn plot(rows: &[Row], scenes: &[Scene], path: &str) -> std::result::Result<(), String> {
    type Pick = fn(&Errors) -> Option<(f64, f64)>;
    let fluid: [(&str, Pick); 3] = [
        ("|kBT error|", |e| Some(e.kbt)),
        ("|pressure error| (relative)", |e| Some(e.pressure)),
        ("g(r) L2 error", |e| Some((e.g_l2, 0.0))),
    ];
    let colloids: [(&str, Pick); 3] = [
        ("|constituents' kBT error|", |e| e.constituents),
        ("|tether energy error| (relative)", |e| e.tethers),
        ("g(r) L2 error", |e| Some((e.g_l2, 0.0))),
    ];
    let mut panels = Vec::new();
    for &scene in scenes {
        let quantities = if scene == Scene::Colloids2d {
            &colloids
        } else {
            &fluid
        };
        for &(label, pick) in quantities {
            let mut panel = Panel::new(
                format!("{}: {label}", scene.name()),
                "log10 cost (µs per particle per time unit)",
                &format!("log10 {label}"),
            );
            for (k, scheme) in scene.schemes().iter().enumerate() {
                let mut points: Vec<(f64, f64, f64)> = rows
                    .iter()
                    .filter(|r| r.scene == scene && r.scheme == scheme.to_string())
                    .filter_map(|r| r.result.as_ref().ok())
                    .filter_map(|e| {
                        let (v, se) = pick(e)?;
                        Some((e.cost.log10(), v.abs().max(se).max(1e-5).log10(), 0.0))
                    })
                    .collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut line = Series::new(scheme.to_string(), Mark::Line, k);
                line.points = points.clone();
                let mut marks = Series::new("", Mark::Points, k);
                marks.points = points;
                panel.series.push(line);
                panel.series.push(marks);
            }
            panels.push(panel);
        }
    }
    write_svg(path, &panels, 3, (560, 420))
}

/// Run time against error for every integrator and dt.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true, after_help = common::SWEEP_FILES)]
struct Cli {
    /// Short runs, a few minutes in all (`--quick`, or `--quick true|false`).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    quick: bool,
    /// Simulated time per run (--quick: 15).
    #[arg(long, default_value_t = 300.0, value_parser = positive)]
    time: f64,
    /// Simulated time of each dt = 0.001 reference (--quick: 15).
    #[arg(long = "reference-time", default_value_t = 300.0, value_parser = positive)]
    reference_time: f64,
    /// Simulated time before sampling.
    #[arg(long, default_value_t = 10.0, value_parser = non_negative)]
    equilibrate: f64,
    /// Comma-separated scenes: fluid-2d, fluid-3d, colloids-2d.
    #[arg(long, default_value = "fluid-2d,fluid-3d,colloids-2d", value_parser = scene_list)]
    scenes: String,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory.
    #[arg(long, default_value = "target/accuracy", value_name = "DIR")]
    out: String,
    /// Redraw accuracy.svg and accuracy.md from this accuracy.csv instead of running.
    #[arg(long, value_name = "CSV")]
    replot: Option<String>,
    /// Write the rows as JSON to this path.
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
    #[command(flatten)]
    threads: ThreadsArg,
    #[command(flatten)]
    files: common::RunFiles,
}

/// A list of scene names, checked.
fn scene_list(s: &str) -> std::result::Result<String, String> {
    for t in s.split(',') {
        if !["fluid-2d", "fluid-3d", "colloids-2d"].contains(&t.trim()) {
            return Err(format!(
                "unknown scene `{}` (fluid-2d | fluid-3d | colloids-2d)",
                t.trim()
            ));
        }
    }
    Ok(s.to_string())
}

fn main() {
    let cli: Cli = common::parse();
    let _ = THREADS.set(cli.threads.get());
    // the runs in order: each scene's reference, then every integrator at every dt
    let _ = PLAN.set(cli.files.sweep(10_000));
    let (time, ref_time) = if cli.quick {
        (15.0, 15.0)
    } else {
        (cli.time, cli.reference_time)
    };
    let (equilibrate, seed, out) = (cli.equilibrate, cli.seed, cli.out.clone());
    let scenes: Vec<Scene> = cli
        .scenes
        .split(',')
        .map(|s| match s.trim() {
            "fluid-2d" => Scene::Fluid2d,
            "fluid-3d" => Scene::Fluid3d,
            "colloids-2d" => Scene::Colloids2d,
            other => fail(&format!("--scenes: unknown scene {other}")),
        })
        .collect();
    std::fs::create_dir_all(&out).unwrap_or_else(|e| fail(&format!("cannot create {out}: {e}")));
    if let Some(path) = &cli.replot {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| fail(&format!("cannot read {path}: {e}")));
        let rows = read_csv(&text);
        let svg = format!("{out}/accuracy.svg");
        plot(&rows, &scenes, &svg).unwrap_or_else(|e| fail(&format!("cannot plot {svg}: {e}")));
        let md = format!("{out}/accuracy.md");
        std::fs::write(&md, markdown(&rows))
            .unwrap_or_else(|e| fail(&format!("cannot write {md}: {e}")));
        eprintln!("wrote {svg} and {md} from {path}");
        return;
    }
    let mut rows = Vec::new();
    let mut clock = common::progress::RunClock::new(
        scenes
            .iter()
            .map(|s| 1 + (s.schemes().len() * DTS.len()) as u64)
            .sum(),
    );
    for &scene in &scenes {
        eprintln!("{}: reference at dt = {REFERENCE_DT}", scene.name());
        let reference = run(
            scene,
            scheme("velocity-verlet"),
            REFERENCE_DT,
            equilibrate,
            ref_time,
            seed,
        )
        .unwrap_or_else(|e| fail(&format!("reference run failed: {e}")));
        eprintln!(
            "  kBT {}  p {}{} {}",
            reference.kbt,
            reference.pressure,
            reference
                .constituents
                .map_or(String::new(), |c| format!("  constituents' kBT {c}")),
            clock.tick()
        );
        for scheme in scene.schemes() {
            for &dt in &DTS {
                let result = match run(scene, scheme, dt, equilibrate, time, seed + 1) {
                    Ok(m) => errors(&m, &reference).map_err(|e| e.to_string()),
                    Err(e @ DpdError::Unstable { .. }) => Err(e.to_string()),
                    Err(e) => fail(&format!("{} {} dt {dt}: {e}", scene.name(), scheme)),
                };
                match &result {
                    Ok(e) => eprintln!(
                        "  {:<24} dt {dt:<5} kBT {:>+.4} p {:>+.4} g {:.4} cost {:.3} us {}",
                        scheme,
                        e.kbt.0,
                        e.pressure.0,
                        e.g_l2,
                        e.cost,
                        clock.tick()
                    ),
                    Err(w) => {
                        eprintln!("  {:<24} dt {dt:<5} unstable: {w} {}", scheme, clock.tick())
                    }
                }
                rows.push(Row {
                    scene,
                    scheme: scheme.to_string(),
                    dt,
                    result,
                });
            }
        }
    }
    let svg = format!("{out}/accuracy.svg");
    plot(&rows, &scenes, &svg).unwrap_or_else(|e| fail(&format!("cannot plot {svg}: {e}")));
    let md = markdown(&rows);
    print!("{md}");
    for (name, text) in [("accuracy.md", md), ("accuracy.csv", csv(&rows))] {
        let path = format!("{out}/{name}");
        std::fs::write(&path, text).unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
    }
    if let Some(path) = &cli.json {
        std::fs::write(path, json(&rows))
            .unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
    }
    eprintln!("wrote {out}/accuracy.md, {out}/accuracy.csv and {svg}");
}
