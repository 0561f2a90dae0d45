//! A body type and an integrator written outside the crate, with nothing but its public API:
//! a harmonic trap (a `Body` in a `Bodies` set, with its energy and virial in the measured
//! stress) and velocity Verlet assembled from the public step helpers.

use crate::common::*;
use dpd_core::bodies::{Bodies, Body, Constituents, add_virial};
use dpd_core::forces::{PairContext, Pass, VirialEnergy};
use dpd_core::integrators::{StepParts, all_forces, half_kick, kick_and_drift, prepare_forces};
use dpd_core::observe::total_energy;
use dpd_core::prelude::*;
use glam::DVec2;

/// A particle held near `anchor` by a spring of stiffness `k`: `F = -k (r - anchor)`. A body
/// of a `Bodies` set is `serde` data (the set's state in checkpoints).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Trap {
    id: u32,
    anchor: DVec2,
    k: f64,
    /// The trapped particle's position and velocity at the last force evaluation.
    seen: (DVec2, DVec2),
    mass: f64,
}

// A body sees only its own particles (here one), through its `Constituents`.
impl Body<D2> for Trap {
    fn members(&self) -> &[u32] {
        std::slice::from_ref(&self.id)
    }
    fn add_forces<B: Boundary<D2>>(
        &mut self,
        c: &mut Constituents<'_, D2>,
        boundary: &B,
        measure: Option<&mut VirialEnergy>,
    ) -> Result<()> {
        let (d, shift) = boundary.minimum_image(c.position(0) - self.anchor);
        let f = -self.k * d;
        c.add_force(0, f);
        self.seen = (self.anchor + d, c.velocity(0) + shift);
        let mut virial = [[0.0; 3]; 3];
        DVec2::add_outer(&mut virial, d, f);
        add_virial(measure, &virial, 0.5 * self.k * d.length_squared());
        Ok(())
    }
    fn centre(&self) -> DVec2 {
        self.seen.0
    }
    fn velocity(&self) -> DVec2 {
        self.seen.1
    }
    fn twice_kinetic_energies<B: Boundary<D2>>(&self, _boundary: &B) -> (f64, f64) {
        (self.mass * self.seen.1.length_squared(), 0.0)
    }
    // the trap keeps no velocity of its own
    fn boost(&mut self, _dv: DVec2) {}
}

/// Velocity Verlet written with the public helpers, as another crate would write a scheme.
#[derive(Clone, Copy, Debug, Default)]
struct MyVerlet;

impl<D: Dim> Integrator<D> for MyVerlet {
    fn name(&self) -> String {
        "my-verlet".into()
    }
    fn prepare(&mut self, s: StepParts<'_, D>) -> Result<()> {
        prepare_forces(s, Pass::All)
    }
    fn step(&mut self, mut s: StepParts<'_, D>) -> Result<()> {
        let (dt, next) = (s.dt, s.step + 1);
        kick_and_drift(&mut s)?;
        s.interactions.refresh(s.particles, s.boundary, next)?;
        let ctx = PairContext::new(s.noise, next, dt);
        all_forces(
            s.interactions,
            s.bodies,
            s.particles,
            None,
            s.boundary,
            &ctx,
            Pass::All,
            s.measure,
        )?;
        half_kick(s.particles, dt, s.threads);
        if s.bodies.active() {
            s.bodies.after_kick(s.particles, s.boundary, dt)?;
        }
        Ok(())
    }
}

/// Traps on the particles of ids `0..n`, each anchored 0.3 from where its particle starts
/// (so that the spring stays far shorter than half the box, where the nearest image of the
/// anchor would jump).
fn traps(p: &Particles<D2>, n: usize) -> Bodies<Trap> {
    Bodies::new(
        (0..n)
            .map(|k| Trap {
                id: k as u32,
                anchor: p.positions()[p.index_of(k as u32).expect("particle")]
                    + DVec2::new(0.3, 0.0),
                k: 40.0,
                seen: (DVec2::ZERO, DVec2::ZERO),
                mass: 1.0,
            })
            .collect(),
    )
}

#[test]
fn an_outside_integrator_steps_bit_for_bit_like_velocity_verlet() {
    let (b, p) = fluid::<D2>(6.0, 4.0, 1.0, 21);
    let t = traps(&p, 3);
    let mine = SimulationBuilder::new(b, p.clone(), paper_force(1.0))
        .integrator(MyVerlet)
        .bodies(t.clone())
        .seed(4)
        .build();
    let theirs = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(t.clone())
        .seed(4)
        .build();
    let (mut mine, mut theirs) = (mine.expect("mine"), theirs.expect("theirs"));
    for _ in 0..300 {
        mine.step().expect("mine");
        theirs.step().expect("theirs");
    }
    assert_eq!(mine.particles().positions(), theirs.particles().positions());
    assert_eq!(
        mine.particles().velocities(),
        theirs.particles().velocities()
    );
    assert_eq!(mine.integrator().name(), "my-verlet");
}

#[test]
fn the_outside_integrator_conserves_momentum_with_the_thermostat() {
    let (b, p) = fluid::<D2>(8.0, 4.0, 1.0, 22);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .integrator(MyVerlet)
        .seed(5)
        .build()
        .expect("sim");
    let p0 = total_momentum(sim.particles());
    let scale: f64 = sim
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length())
        .sum();
    for _ in 0..1000 {
        sim.step().expect("step");
    }
    let drift = (total_momentum(sim.particles()) - p0).length() / scale;
    assert!(drift < 1e-12, "momentum drift {drift:e}");
}

#[test]
fn an_outside_body_conserves_energy_with_its_potential_in_the_measure() {
    // conservative fluid, no thermostat: kinetic + pair + trap energy is a constant of motion
    let (b, p) = fluid::<D2>(6.0, 4.0, 1.0, 23);
    let t = traps(&p, 4);
    let mut sim = SimulationBuilder::new(b, p, conservative_force(25.0))
        .integrator(MyVerlet)
        .bodies(t)
        .dt(0.001)
        .build()
        .expect("sim");
    // relax the random start (its overlaps carry a lot of potential energy) before measuring,
    // as tests/suite/conservation.rs does
    for _ in 0..500 {
        sim.step().expect("step");
    }
    let pair = *sim.step_measured().expect("step");
    let e0 = total_energy(sim.particles(), &pair);
    let trap_energy0 = pair.energy;
    let mut worst = 0.0f64;
    for _ in 0..5000 {
        let pair = *sim.step_measured().expect("step");
        let e = total_energy(sim.particles(), &pair);
        worst = worst.max(((e - e0) / e0).abs());
    }
    assert!(worst < 1e-4, "relative energy error {worst:e}");
    assert!(trap_energy0 > 0.0);
    // the bodies' states in the snapshot: the trapped particle seen next to its anchor
    let states = sim.snapshot().bodies.to_vec();
    assert_eq!(states.len(), 4);
    let p = sim.particles();
    let traps = sim.bodies_as::<Bodies<Trap>>().expect("the traps");
    for (s, t) in states.iter().zip(&traps.bodies) {
        let k = p.index_of(t.id).expect("trapped");
        let (r, _) = p.wrapped(sim.boundary(), k).expect("k");
        let d = sim.boundary().minimum_image(r - t.anchor).0;
        assert!((s.centre - (t.anchor + d)).length() < 1e-12);
    }
}

#[test]
fn a_trapped_particle_oscillates_with_the_trap_frequency() {
    // one particle, no pair partner in range: x(t) = x0 cos(w t), w = sqrt(k / m)
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let mut p = Particles::<D2>::new();
    p.push(DVec2::new(4.5, 3.0), DVec2::ZERO, 1.0, 0)
        .expect("push");
    p.push(DVec2::new(9.0, 9.0), DVec2::ZERO, 1.0, 0)
        .expect("push");
    let mut t = traps(&p, 1);
    t.bodies[0].anchor = DVec2::new(4.0, 3.0);
    let dt = 0.001;
    let mut sim = SimulationBuilder::new(b, p, conservative_force(25.0))
        .bodies(t)
        .dt(dt)
        .build()
        .expect("sim");
    let w = 40f64.sqrt();
    for step in 1..=2000u32 {
        sim.step().expect("step");
        let k = sim.particles().index_of(0).expect("particle");
        let x = sim.particles().positions()[k].x - 4.0;
        let exact = 0.5 * (w * dt * step as f64).cos();
        // velocity Verlet's phase error after n steps: w^3 dt^2 t / 24 ~ 2e-5 here
        assert!((x - exact).abs() < 1e-4, "step {step}: {x} against {exact}");
    }
}

#[test]
fn a_particle_in_two_bodies_of_a_set_is_refused() {
    // the bodies of a set run side by side, each on its own particles: two traps on one
    // particle would race for it, so the set refuses them by name
    let (b, p) = fluid::<D2>(6.0, 4.0, 1.0, 22);
    let mut t = traps(&p, 3);
    let twin = t.bodies[0].clone();
    t.bodies.push(twin);
    let e = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(t)
        .build()
        .expect_err("a shared particle");
    assert!(
        matches!(
            e,
            DpdError::InvalidParameter {
                name: "members",
                ..
            }
        ),
        "{e}"
    );
}
