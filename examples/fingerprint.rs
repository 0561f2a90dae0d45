//! A fingerprint of the state after a few hundred steps of several scenes: a 64-bit hash of
//! every particle array (storage order), the bodies' state and the measured stress, one line
//! per scene.
//!
//! The same seed and inputs give the same bits whatever the thread count and whether or not
//! the crate was built with its `parallel` feature (DESIGN.md section 7). CI compares the lines
//! of a default build on several thread counts with those of a build without default features:
//!
//! ```text
//! cargo run --release --example fingerprint -- --threads 3
//! cargo run --release --no-default-features --example fingerprint -- --threads 1
//! ```
//!
//! It takes none of the trajectory, log and checkpoint flags of the other examples: its runs
//! are a few hundred steps whose only output is the hash CI compares, and a restart would
//! only repeat what the restart tests check. The hash is over the raw bits of every particle
//! array, the bodies' saved state, the box and the pressure tensor.

use clap::Parser;
use dpd_core::bodies::{SiteLayout, SitePolicy, SuspensionSpec};
use dpd_core::prelude::*;

/// FNV-1a over bytes.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Step `sim` `steps` times (every tenth measured) and hash its state.
fn hash<D: Dim>(mut sim: Simulation<D>, steps: u64) -> Result<u64> {
    for s in 0..steps {
        if s % 10 == 9 {
            sim.step_measured()?;
        } else {
            sim.step()?;
        }
    }
    let p = sim.particles();
    let mut bytes = Vec::new();
    let mut put = |x: f64| bytes.extend_from_slice(&x.to_bits().to_le_bytes());
    for k in 0..p.len() {
        for v in [p.positions()[k], p.velocities()[k], p.forces()[k]] {
            for a in 0..D::D {
                put(v.get(a));
            }
        }
        put(f64::from(p.ids()[k]));
    }
    for row in pressure_tensor(p, sim.boundary(), sim.measured()) {
        for x in row {
            put(x);
        }
    }
    put(sim.boundary().image_offset());
    if std::env::var("FP_NO_BODIES").is_err() {
        bytes.extend_from_slice(&sim.bodies().save()?);
    }
    Ok(fnv(&bytes))
}

fn force_2d() -> Result<Dpd<WeightSHalf, OneSpecies>> {
    Dpd::new(
        WeightSHalf,
        OneSpecies(DpdParams::paper().coefficients()?),
        1.0,
    )
}

fn force_3d() -> Result<Dpd<WeightS2, OneSpecies>> {
    Dpd::new(
        WeightS2,
        OneSpecies(DpdParams::groot_warren().coefficients()?),
        1.0,
    )
}

fn run(threads: usize) -> Result<Vec<(&'static str, u64)>> {
    let mut out = Vec::new();
    // 2D fluid under shear, Shardlow
    let b = LeesEdwards::<D2>::steady(40.0, 0.1)?;
    let mut p = Particles::random_fluid(&b, 6400, 1.0, 1.0, 1)?;
    p.add_streaming_velocity(&b);
    let sim = SimulationBuilder::new(b, p, force_2d()?)
        .integrator(Shardlow::new())
        .threads(threads)
        .parallel_from(0)
        .build()?;
    out.push(("2d-lees-edwards-shardlow", hash(sim, 200)?));
    // 3D fluid, Groot-Warren 0.65
    let b = Periodic::<D3>::cube(16.0)?;
    let p = Particles::random_fluid(&b, 12288, 1.0, 1.0, 2)?;
    let sim = SimulationBuilder::new(b, p, force_3d()?)
        .integrator(GrootWarren::new(0.65)?)
        .dt(0.02)
        .threads(threads)
        .parallel_from(0)
        .build()?;
    out.push(("3d-periodic-groot-warren", hash(sim, 100)?));
    // 2D spring colloids under shear, DPD-VV
    let b = LeesEdwards::<D2>::steady(40.0, 0.1)?;
    let layout = SiteLayout::<D2>::square(0.25)?;
    let (p, bodies) = SuspensionSpec {
        n_bodies: 400,
        policy: SitePolicy::Balanced,
        seed: 3,
        ..SuspensionSpec::new(layout)
    }
    .springs(&b)?;
    let sim = SimulationBuilder::new(b, p, force_2d()?)
        .bodies(bodies)
        .integrator(DpdVv::new())
        .threads(threads)
        .parallel_from(0)
        .build()?;
    out.push(("2d-spring-colloids-dpd-vv", hash(sim, 200)?));
    // 3D frozen colloids, velocity Verlet
    let b = LeesEdwards::<D3>::steady(16.0, 0.2)?;
    let layout = SiteLayout::<D3>::octahedron(0.3)?;
    let (p, bodies) = SuspensionSpec {
        density: 3.0,
        n_bodies: 120,
        min_distance: 1.2,
        seed: 4,
        ..SuspensionSpec::new(layout)
    }
    .frozen(&b)?;
    let sim = SimulationBuilder::new(b, p, force_3d()?)
        .bodies(bodies)
        .dt(0.005)
        .threads(threads)
        .parallel_from(0)
        .build()?;
    out.push(("3d-frozen-colloids-velocity-verlet", hash(sim, 100)?));
    Ok(out)
}

/// A hash of the state after a few hundred steps of four scenes; the same on every thread
/// count and with or without the `parallel` feature.
#[derive(Parser, Debug)]
#[command(about)]
struct Cli {
    /// Threads to run on (default: all cores; the hashes do not depend on it).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    threads: Option<u64>,
}

fn main() {
    let cli = Cli::parse();
    let threads = cli.threads.map_or_else(
        || dpd_core::parallel::Threads::all_cores().count(),
        |n| n as usize,
    );
    match run(threads) {
        Ok(lines) => {
            for (scene, h) in lines {
                println!("{scene} {h:016x}");
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2)
        }
    }
}
