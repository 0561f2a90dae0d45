//! A plain DPD fluid in 2D or 3D: temperature, pressure, momentum drift and speed.
//!
//! Defaults are the paper's 2D fluid (box 10 x 10, n = 4, a = 18.75, sigma = 3, kBT = 1,
//! s = 1/2, dt = 0.01, velocity Verlet).
//!
//! ```text
//! cargo run --release --example fluid -- --help
//! cargo run --release --example fluid -- --dim 3 --density 3 --a 25 --s 2 --box 10
//! ```

mod common;

use common::{fail, Flags, FluidSetup, Json, WithSimulation};
use dpd_core::forces::ForceVisitor;
use dpd_core::observe::{kinetic_temperature, pressure, BlockAverage, Estimate};
use dpd_core::prelude::*;
use std::time::Instant;

struct Sampler {
    every: u64,
    kbt: BlockAverage,
    pressure: BlockAverage,
}

impl<D: Dim, B: Boundary<D>> Observer<D, B> for Sampler {
    fn interval(&self) -> u64 {
        self.every
    }
    fn observe(&mut self, s: &Snapshot<'_, D, B>) -> Result<()> {
        self.kbt.push(kinetic_temperature(s.particles, s.boundary));
        self.pressure
            .push(pressure(s.particles, s.boundary, s.pair));
        Ok(())
    }
}

struct Run<D: Dim>(FluidSetup, std::marker::PhantomData<D>);

struct Outcome {
    kbt: Estimate,
    pressure: Estimate,
    ns_per_particle_step: f64,
    momentum_drift: f64,
    rebuilds_per_step: f64,
    pairs_per_particle: f64,
    memory_per_particle: f64,
}

impl<D: Dim> ForceVisitor<D> for Run<D> {
    type Output = Result<Outcome>;
    fn visit<F: PairForce<D>>(self, force: F) -> Result<Outcome> {
        let s = self.0;
        let boundary = Periodic::<D>::cube(s.l)?;
        let particles = Particles::random_fluid(&boundary, s.n, s.params.kbt, 1.0, s.seed)?;
        s.build(SimulationBuilder::new(boundary, particles, force), self)
    }
}

impl<D: Dim, F: PairForce<D>> WithSimulation<D, Periodic<D>, F> for Run<D> {
    type Output = Outcome;
    fn run<I: Integrator<D>>(self, mut sim: Simulation<D, Periodic<D>, F, I>) -> Result<Outcome> {
        let s = self.0;
        sim.run(s.equilibrate, &mut [])?;
        let p0 = total_momentum(sim.particles());
        let momentum_scale: f64 = sim
            .particles()
            .velocities()
            .iter()
            .zip(sim.particles().masses())
            .map(|(v, m)| m * v.length_squared().sqrt())
            .sum();
        let mut sampler = Sampler {
            every: s.every,
            kbt: BlockAverage::new(),
            pressure: BlockAverage::new(),
        };
        let builds0 = sim.interactions().list().builds();
        let t0 = Instant::now();
        sim.run(s.steps, &mut [&mut sampler])?;
        let wall = t0.elapsed().as_secs_f64();
        let drift = total_momentum(sim.particles()) - p0;
        let steps = s.steps.max(1) as f64;
        Ok(Outcome {
            kbt: sampler.kbt.estimate(s.blocks),
            pressure: sampler.pressure.estimate(s.blocks),
            ns_per_particle_step: wall * 1e9 / (s.n as f64 * steps),
            momentum_drift: drift.length_squared().sqrt() / momentum_scale,
            rebuilds_per_step: (sim.interactions().list().builds() - builds0) as f64 / steps,
            pairs_per_particle: sim.interactions().list().n_pairs() as f64 / s.n as f64,
            memory_per_particle: sim.memory_bytes() as f64 / s.n as f64,
        })
    }
}

fn main() {
    let f = Flags::parse(
        "A DPD fluid: measured kBT, pressure, momentum drift and ns per particle-step.",
        &common::fluid_flags(),
    );
    let s = FluidSetup::from_flags(&f);
    let result = match s.dim {
        2 => s.params.dispatch::<D2, _>(Run::<D2>(s, Default::default())),
        _ => s.params.dispatch::<D3, _>(Run::<D3>(s, Default::default())),
    };
    let o = match result.and_then(|r| r) {
        Ok(o) => o,
        Err(e) => fail(&e.to_string()),
    };
    println!("DPD fluid, {}", s.describe());
    println!("  kBT        = {}  (target {})", o.kbt, s.params.kbt);
    println!("  pressure   = {}", o.pressure);
    println!("  |dP| / sum m|v| over the run = {:.3e}", o.momentum_drift);
    println!(
        "  speed      = {:.1} ns per particle-step ({:.3} rebuilds per step, {:.2} listed pairs per particle)",
        o.ns_per_particle_step, o.rebuilds_per_step, o.pairs_per_particle
    );
    println!(
        "  memory     = {:.0} bytes per particle",
        o.memory_per_particle
    );
    if let Some(path) = f.opt("json") {
        let mut j = Json::new();
        j.int("dim", s.dim as u64)
            .int("n_particles", s.n as u64)
            .int("steps", s.steps)
            .num("dt", s.dt)
            .num("kbt_target", s.params.kbt)
            .num("kbt", o.kbt.mean)
            .num("kbt_stderr", o.kbt.stderr.unwrap_or(f64::NAN))
            .num("pressure", o.pressure.mean)
            .num("pressure_stderr", o.pressure.stderr.unwrap_or(f64::NAN))
            .num("ns_per_particle_step", o.ns_per_particle_step)
            .num("momentum_drift", o.momentum_drift)
            .num("rebuilds_per_step", o.rebuilds_per_step)
            .num("memory_bytes_per_particle", o.memory_per_particle);
        j.write(&path);
    }
}
