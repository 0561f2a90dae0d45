//! A DPD fluid under steady Lees-Edwards shear: viscosity, velocity profile, temperature.
//!
//! Flow along x, gradient along y. Defaults are the paper's 2D fluid at shear rate 0.05 (image
//! speed 0.5 over a box of 10). The viscosity is `eta = -<P_xy> / shear_rate` with the kinetic
//! stress taken relative to the streaming profile; it is printed next to the 2D mean-field
//! kinetic-theory estimate.
//!
//! ```text
//! cargo run --release --example shear -- --help
//! cargo run --release --example shear -- --shear-rate 0.1 --steps 50000 --out target/shear
//! ```

mod common;

use common::{fail, flag, Flags, FluidSetup, Json, WithSimulation};
use dpd_core::forces::ForceVisitor;
use dpd_core::observe::{
    kinetic_temperature, pressure_tensor, BlockAverage, Estimate, LinearFit, VelocityProfile,
};
use dpd_core::prelude::*;
use std::fmt::Write as _;
use std::time::Instant;

struct Sampler {
    every: u64,
    kbt: BlockAverage,
    pxy: BlockAverage,
    profile: VelocityProfile,
}

impl<D: Dim, B: Boundary<D>> Observer<D, B> for Sampler {
    fn interval(&self) -> u64 {
        self.every
    }
    fn observe(&mut self, s: &Snapshot<'_, D, B>) -> Result<()> {
        self.kbt.push(kinetic_temperature(s.particles, s.boundary));
        self.pxy
            .push(pressure_tensor(s.particles, s.boundary, s.pair)[0][1]);
        self.profile.sample(s.particles);
        Ok(())
    }
}

#[derive(Clone, Copy)]
struct Shear {
    fluid: FluidSetup,
    rate: f64,
    bins: usize,
}

struct Run<D: Dim>(Shear, std::marker::PhantomData<D>);

struct Outcome {
    kbt: Estimate,
    pxy: Estimate,
    fit: LinearFit,
    profile: Vec<(f64, Estimate)>,
    ns_per_particle_step: f64,
    rebuilds_per_step: f64,
    pairs_per_particle: f64,
}

impl<D: Dim> ForceVisitor<D> for Run<D> {
    type Output = Result<Outcome>;
    fn visit<F: PairForce<D>>(self, force: F) -> Result<Outcome> {
        let Shear { fluid: s, rate, .. } = self.0;
        let boundary = LeesEdwards::<D>::steady(s.l, rate)?;
        let mut particles = Particles::random_fluid(&boundary, s.n, s.params.kbt, 1.0, s.seed)?;
        // start on the streaming profile so that equilibration is short
        particles.add_streaming_velocity(&boundary);
        s.build(SimulationBuilder::new(boundary, particles, force), self)
    }
}

impl<D: Dim, F: PairForce<D>> WithSimulation<D, LeesEdwards<D>, F> for Run<D> {
    type Output = Outcome;
    fn run<I: Integrator<D>>(
        self,
        mut sim: Simulation<D, LeesEdwards<D>, F, I>,
    ) -> Result<Outcome> {
        let Shear {
            fluid: s,
            rate: _,
            bins,
        } = self.0;
        sim.run(s.equilibrate, &mut [])?;
        let mut sampler = Sampler {
            every: s.every,
            kbt: BlockAverage::new(),
            pxy: BlockAverage::new(),
            profile: VelocityProfile::new(bins, s.l)?,
        };
        let builds0 = sim.interactions().list().builds();
        let t0 = Instant::now();
        sim.run(s.steps, &mut [&mut sampler])?;
        let wall = t0.elapsed().as_secs_f64();
        let profile = sampler
            .profile
            .centres()
            .into_iter()
            .zip(sampler.profile.estimates(s.blocks))
            .collect();
        Ok(Outcome {
            kbt: sampler.kbt.estimate(s.blocks),
            pxy: sampler.pxy.estimate(s.blocks),
            fit: sampler.profile.fit(s.blocks),
            profile,
            ns_per_particle_step: wall * 1e9 / (s.n as f64 * s.steps.max(1) as f64),
            rebuilds_per_step: (sim.interactions().list().builds() - builds0) as f64
                / s.steps.max(1) as f64,
            pairs_per_particle: sim.interactions().list().n_pairs() as f64 / s.n as f64,
        })
    }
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
    let mut spec = common::fluid_flags();
    spec.push(flag("shear-rate", "0.05", "imposed shear rate dv_x/dy"));
    spec.push(flag("bins", "20", "slabs of the velocity profile"));
    spec.push(flag("out", "", "directory for profile.csv"));
    let f = Flags::parse(
        "A DPD fluid under Lees-Edwards shear: viscosity, velocity profile and kBT.",
        &spec,
    );
    let run = Shear {
        fluid: FluidSetup::from_flags(&f),
        rate: f.get("shear-rate"),
        bins: f.get("bins"),
    };
    if run.rate == 0.0 {
        fail("--shear-rate must be non-zero to measure a viscosity");
    }
    let s = run.fluid;
    let result = match s.dim {
        2 => s
            .params
            .dispatch::<D2, _>(Run::<D2>(run, Default::default())),
        _ => s
            .params
            .dispatch::<D3, _>(Run::<D3>(run, Default::default())),
    };
    let o = match result.and_then(|r| r) {
        Ok(o) => o,
        Err(e) => fail(&e.to_string()),
    };
    let eta = -o.pxy.mean / run.rate;
    let eta_se = o.pxy.stderr.unwrap_or(f64::NAN) / run.rate.abs();
    let gamma = s.params.coefficients().map(|c| c.gamma).unwrap_or(f64::NAN);
    println!(
        "Sheared DPD fluid, {}, shear rate {}",
        s.describe(),
        run.rate
    );
    println!("  viscosity   = {eta:.4} ± {eta_se:.4}");
    if s.dim == 2 {
        let kt = kinetic_theory_2d(s.params.kbt, gamma, s.density, s.params.s, s.params.rc);
        println!(
            "  2D kinetic theory: {kt:.4} (measured / theory = {:.3})",
            eta / kt
        );
    }
    println!(
        "  shear rate  = {:.5} measured from the profile, {} imposed",
        o.fit.slope, run.rate
    );
    println!(
        "  profile     : largest deviation from the fit {:.4} ({:.1} standard errors)",
        o.fit.max_deviation,
        o.fit.max_deviation_in_stderr.unwrap_or(f64::NAN)
    );
    println!(
        "  kBT         = {} (peculiar, target {})",
        o.kbt, s.params.kbt
    );
    println!(
        "  speed       = {:.1} ns per particle-step ({:.3} rebuilds per step, {:.2} listed pairs per particle)",
        o.ns_per_particle_step, o.rebuilds_per_step, o.pairs_per_particle
    );
    if let Some(dir) = f.opt("out") {
        let mut csv = String::from("y,vx,vx_stderr\n");
        for (y, e) in &o.profile {
            let _ = writeln!(csv, "{y},{},{}", e.mean, e.stderr.unwrap_or(f64::NAN));
        }
        std::fs::create_dir_all(&dir)
            .and_then(|_| std::fs::write(format!("{dir}/profile.csv"), csv))
            .unwrap_or_else(|e| fail(&format!("cannot write {dir}/profile.csv: {e}")));
    }
    if let Some(path) = f.opt("json") {
        let mut j = Json::new();
        j.int("dim", s.dim as u64)
            .int("n_particles", s.n as u64)
            .int("steps", s.steps)
            .num("dt", s.dt)
            .num("kbt_target", s.params.kbt)
            .num("viscosity", eta)
            .num("viscosity_stderr", eta_se)
            .num("shear_rate_imposed", run.rate)
            .num("shear_rate_measured", o.fit.slope)
            .num("profile_max_deviation", o.fit.max_deviation)
            .num("kbt", o.kbt.mean)
            .num("kbt_stderr", o.kbt.stderr.unwrap_or(f64::NAN))
            .num("ns_per_particle_step", o.ns_per_particle_step);
        j.write(&path);
    }
}
