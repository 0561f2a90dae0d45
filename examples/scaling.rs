//! How the cost of a step scales with the system size and the number of threads.
//!
//! For each scene, dimension, particle count `N` and thread count, a simulation is built,
//! equilibrated briefly, and timed over whole steps (velocity Verlet, `dt = 0.01`): the table
//! gives ns per particle-step (the median of three timed rounds), the speed-up over one thread
//! at the same `N`, and the memory the simulation holds per particle. Scenes: the DPD fluid
//! (2D: the paper's, `s = 1/2`, density 4; 3D: the standard one, `s = 2`, density 3), the same
//! fluid under Lees-Edwards shear (rate 0.05), and (2D) a suspension of the paper's spring
//! colloids at 40 per 100 area units (square of 4, `H = 3000`, balanced base).
//!
//! ```text
//! cargo run --release --example scaling
//! cargo run --release --example scaling -- --sizes 1000,40000,1000000 --threads 1,2 --json target/scaling.json
//! ```
//!
//! It takes none of the trajectory, log and checkpoint flags of the other examples: it times
//! bare steps, and writing files would put the cost of the disk into the figures it reports;
//! its runs are short, and restarting one would change what is timed.

mod common;

use clap::Parser;
use common::{Json, fail};
use dpd_core::bodies::{SiteLayout, SitePolicy, SuspensionSpec};
use dpd_core::geometry::Vect;
use dpd_core::prelude::*;
use std::time::Instant;

/// One measured row.
struct Row {
    scene: &'static str,
    dim: usize,
    n: usize,
    threads: usize,
    ns: f64,
    bytes: f64,
}

#[derive(Clone, Copy, PartialEq)]
enum Scene {
    Fluid,
    Sheared,
    Suspension,
}

impl Scene {
    fn name(self) -> &'static str {
        match self {
            Scene::Fluid => "fluid",
            Scene::Sheared => "lees-edwards",
            Scene::Suspension => "suspension",
        }
    }
}

/// Time `sim` over rounds of steps: the median of three rounds' ns per particle-step.
fn time<D: Dim>(sim: &mut Simulation<D>, budget_ns: f64) -> Result<f64> {
    let n = sim.particles().len() as f64;
    // a first round sizes the rounds to the budget
    let t0 = Instant::now();
    sim.run(5)?;
    let per_step = t0.elapsed().as_secs_f64() * 1e9 / 5.0;
    let steps = ((budget_ns / per_step) as u64).clamp(5, 2000);
    let mut rounds = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        sim.run(steps)?;
        rounds.push(t.elapsed().as_secs_f64() * 1e9 / (steps as f64 * n));
    }
    rounds.sort_by(f64::total_cmp);
    Ok(rounds[1])
}

struct Measure<D: Dim> {
    scene: Scene,
    n: usize,
    threads: usize,
    budget_ns: f64,
    dim: std::marker::PhantomData<D>,
}

impl<D: Dim> Measure<D> {
    fn density() -> f64 {
        if D::D == 2 { 4.0 } else { 3.0 }
    }

    /// Box side for `n` particles.
    fn side(&self) -> f64 {
        (self.n as f64 / Self::density()).powf(1.0 / D::D as f64)
    }

    fn finish(&self, mut sim: Simulation<D>) -> Result<(f64, f64)> {
        sim.run(20)?;
        let ns = time(&mut sim, self.budget_ns)?;
        Ok((ns, sim.memory_bytes() as f64 / sim.particles().len() as f64))
    }
}

impl<D: dpd_core::bodies::RigidDim> Measure<D> {
    fn run(&self, force: Box<dyn dpd_core::forces::PairKernel<D>>) -> Result<(f64, f64)> {
        let l = self.side();
        let n = self.n;
        match self.scene {
            Scene::Fluid => {
                let b = Periodic::<D>::cube(l)?;
                let p = Particles::random_fluid(&b, n, 1.0, 1.0, 1)?;
                self.finish(
                    SimulationBuilder::new(b, p, force)
                        .threads(self.threads)
                        .build()?,
                )
            }
            Scene::Sheared => {
                let b = LeesEdwards::<D>::steady(l, 0.05)?;
                let mut p = Particles::random_fluid(&b, n, 1.0, 1.0, 1)?;
                p.add_streaming_velocity(&b);
                self.finish(
                    SimulationBuilder::new(b, p, force)
                        .threads(self.threads)
                        .build()?,
                )
            }
            Scene::Suspension => {
                let b = Periodic::<D>::cube(l)?;
                let bodies = (0.4 * b.volume()).round() as usize;
                // the paper's square of side 0.25 (the scene is run in 2D)
                let h = 0.125;
                let corners = [[-h, -h], [h, -h], [h, h], [-h, h]];
                let layout = SiteLayout::<D>::from_offsets(
                    corners
                        .iter()
                        .map(|c| Vect::<D>::from_fn(|a| if a < 2 { c[a] } else { 0.0 }))
                        .collect(),
                )?;
                let (p, colloids) = SuspensionSpec {
                    density: Measure::<D>::density(),
                    n_bodies: bodies,
                    policy: SitePolicy::Balanced,
                    seed: 3,
                    ..SuspensionSpec::new(layout)
                }
                .springs(&b)?;
                self.finish(
                    SimulationBuilder::new(b, p, force)
                        .bodies(colloids)
                        .threads(self.threads)
                        .build()?,
                )
            }
        }
    }
}

fn measure<D: Dim + dpd_core::bodies::RigidDim>(
    scene: Scene,
    n: usize,
    threads: usize,
    budget_ns: f64,
) -> Result<(f64, f64)> {
    let m = Measure::<D> {
        scene,
        n,
        threads,
        budget_ns,
        dim: Default::default(),
    };
    let params = if D::D == 2 {
        DpdParams::paper()
    } else {
        DpdParams::groot_warren()
    };
    m.run(params.kernel::<D>()?)
}

/// ns per particle-step against the particle count and the thread count (fluid,
/// Lees-Edwards, 2D suspension), with the memory per particle.
#[derive(Parser, Debug)]
#[command(about)]
struct Cli {
    /// Dimensions.
    #[arg(long, value_delimiter = ',', default_value = "2,3",
          value_parser = clap::value_parser!(u64).range(2..=3))]
    dims: Vec<u64>,
    /// Particle counts (at least 100 each).
    #[arg(long, value_delimiter = ',', default_value = "1000,10000,40000,100000,1000000",
          value_parser = clap::value_parser!(u64).range(100..=100_000_000))]
    sizes: Vec<u64>,
    /// Thread counts.
    #[arg(long, value_delimiter = ',', default_value = "1,2",
          value_parser = clap::value_parser!(u64).range(1..=1024))]
    threads: Vec<u64>,
    /// Scenes: fluid, lees-edwards, suspension.
    #[arg(long, value_delimiter = ',', default_value = "fluid,lees-edwards,suspension",
          value_parser = ["fluid", "lees-edwards", "suspension"])]
    scenes: Vec<String>,
    /// Timed seconds per round (three rounds per row).
    #[arg(long, default_value_t = 1.5, value_parser = common::positive)]
    seconds: f64,
    /// Write the rows as JSON to this path.
    #[arg(long)]
    json: Option<String>,
}

fn main() {
    let cli = Cli::parse();
    let dims: Vec<usize> = cli.dims.iter().map(|&d| d as usize).collect();
    let sizes: Vec<usize> = cli.sizes.iter().map(|&n| n as usize).collect();
    let threads: Vec<usize> = cli.threads.iter().map(|&t| t as usize).collect();
    let scenes: Vec<Scene> = cli
        .scenes
        .iter()
        .map(|s| match s.as_str() {
            "fluid" => Scene::Fluid,
            "lees-edwards" => Scene::Sheared,
            _ => Scene::Suspension,
        })
        .collect();
    let seconds = cli.seconds;
    println!(
        "{:<13} {:>3} {:>9} {:>7} {:>22} {:>9} {:>16}",
        "scene", "dim", "N", "threads", "ns per particle-step", "speed-up", "bytes / particle"
    );
    let mut rows: Vec<Row> = Vec::new();
    for &scene in &scenes {
        for &dim in &dims {
            if scene == Scene::Suspension && dim == 3 {
                continue;
            }
            for &n in &sizes {
                let mut one = None;
                for &t in &threads {
                    let r = match dim {
                        2 => measure::<D2>(scene, n, t, seconds * 1e9),
                        _ => measure::<D3>(scene, n, t, seconds * 1e9),
                    };
                    let (ns, bytes) = r.unwrap_or_else(|e| fail(&e.to_string()));
                    let base = *one.get_or_insert(if t == 1 { ns } else { f64::NAN });
                    let speedup = if base.is_finite() {
                        format!("{:.2}", base / ns)
                    } else {
                        "-".into()
                    };
                    println!(
                        "{:<13} {:>3} {:>9} {:>7} {:>22.1} {:>9} {:>16.0}",
                        scene.name(),
                        dim,
                        n,
                        t,
                        ns,
                        speedup,
                        bytes
                    );
                    rows.push(Row {
                        scene: scene.name(),
                        dim,
                        n,
                        threads: t,
                        ns,
                        bytes,
                    });
                }
            }
        }
    }
    if let Some(path) = cli.json {
        let rows: Vec<Json> = rows
            .iter()
            .map(|r| {
                let mut j = Json::new();
                j.str("scene", r.scene)
                    .int("dim", r.dim as u64)
                    .int("n_particles", r.n as u64)
                    .int("threads", r.threads as u64)
                    .num("ns_per_particle_step", r.ns)
                    .num("memory_bytes_per_particle", r.bytes);
                j
            })
            .collect();
        common::write_json(&path, &rows);
    }
}
