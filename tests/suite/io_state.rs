//! State through serde: a state saved in a checkpoint and restored continues bit for bit.
//!
//! These tests check the state's sections on their own: they drive the integrators through
//! their public `Integrator::step` with the same `StepParts` a `Simulation` lends them (the
//! first test shows that this is the `Simulation`'s trajectory, bit for bit), and save and
//! read back each part of the state (particles, box, bodies, the integrator by kind, the list's
//! last build) through `Checkpoint::put` and `get`, the serde encoding every checkpoint uses.
//! `restart.rs` checks the same through `Simulation::checkpoint` and `Simulation::restore`. A
//! run A is saved right after a neighbour-list build, where the saved positions are the list's
//! reference positions; run B is rebuilt from the file (particles, box, bodies, integrator,
//! step count), builds its list from the saved reference positions, and takes the forces
//! from the file. Both then step on, and every byte of their states must agree. A periodic run
//! saved between two builds does the same; its control, a list built from the current
//! positions instead of the reference ones, departs, which shows that the comparison can fail
//! and why the reference positions are saved.

use crate::common::{paper_force, standard_force};
use dpd_core::bodies::{RigidDim, SiteLayout, SitePolicy, crate_bodies};
use dpd_core::forces::{Interactions, IntoKernel};
use dpd_core::geometry::Vect;
use dpd_core::integrators::{Scheme, StepParts, Tethers};
use dpd_core::io::Checkpoint;
use dpd_core::neighbours::ListState;
use dpd_core::noise::PairNoise;
use dpd_core::prelude::*;
use dpd_core::simulation::{CHECKPOINT_SECTIONS, Setup};
use glam::DVec3;

const SKIN: f64 = 0.3;
const LIMIT: f64 = 0.5;

/// The counters of a harness run (the simulation's own are private to it).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Counters {
    step: u64,
    dt: f64,
    seed: u64,
    skin: f64,
}

/// A run driven through `Integrator::step`, as `Simulation::step` drives it.
struct Run<D: RigidDim> {
    particles: Particles<D>,
    bodies: Box<dyn BodyHooks<D>>,
    boundary: SimBox<D>,
    interactions: Interactions<D>,
    integrator: Box<dyn Integrator<D>>,
    seed: u64,
    step: u64,
    dt: f64,
    /// The list's last build as this harness saw it: the positions at the end of a step that
    /// rebuilt the list are its reference positions (nothing moves them after the build).
    list: ListState<D>,
    /// The integrator's scratch array (`StepParts::scratch`).
    scratch: Vec<Vect<D>>,
}

impl<D: RigidDim> Run<D> {
    #[allow(clippy::too_many_arguments)]
    fn start(
        boundary: impl Into<SimBox<D>>,
        particles: Particles<D>,
        bodies: impl BodyHooks<D>,
        force: impl IntoKernel<D>,
        integrator: impl Integrator<D> + 'static,
        dt: f64,
        seed: u64,
    ) -> Self {
        let boundary = boundary.into();
        let interactions =
            Interactions::new(force.into_kernel(), &boundary, SKIN).expect("interactions");
        let mut run = Self {
            particles,
            bodies: Box::new(bodies),
            boundary,
            interactions,
            integrator: Box::new(integrator),
            seed,
            step: 0,
            dt,
            list: ListState {
                reference: Vec::new(),
                strain_at_build: 0.0,
                offset_at_build: 0.0,
                wraps_at_build: 0.0,
                builds: 0,
                skin: SKIN,
                steps_since_build: 0,
                displacement_rate: 0.0,
            },
            scratch: Vec::new(),
        };
        let parts = StepParts {
            particles: &mut run.particles,
            bodies: &mut *run.bodies,
            boundary: &mut run.boundary,
            interactions: &mut run.interactions,
            noise: PairNoise::new(seed),
            step: 0,
            dt,
            measure: false,
            max_displacement: LIMIT,
            threads: dpd_core::parallel::Threads::serial(),
            scratch: &mut run.scratch,
        };
        run.integrator.prepare(parts).expect("prepare");
        run.note_build(0);
        run
    }

    /// Record the list's build if the last step (or the preparation) made one.
    fn note_build(&mut self, builds_before: u64) {
        if self.interactions.list().builds() > builds_before {
            self.list = self.interactions.list().state().expect("built");
        }
    }

    fn step(&mut self) {
        let builds = self.interactions.list().builds();
        let parts = StepParts {
            particles: &mut self.particles,
            bodies: &mut *self.bodies,
            boundary: &mut self.boundary,
            interactions: &mut self.interactions,
            noise: PairNoise::new(self.seed),
            step: self.step,
            dt: self.dt,
            measure: false,
            max_displacement: LIMIT,
            threads: dpd_core::parallel::Threads::serial(),
            scratch: &mut self.scratch,
        };
        self.integrator.step(parts).expect("step");
        self.step += 1;
        self.note_build(builds);
    }

    /// Step until a step has rebuilt the neighbour list, at least `min` steps.
    fn run_to_rebuild(&mut self, min: u64) {
        for _ in 0..min {
            self.step();
        }
        loop {
            let before = self.interactions.list().builds();
            self.step();
            if self.interactions.list().builds() > before {
                return;
            }
        }
    }

    /// Step until a step has rebuilt the list, then `after` more steps without a rebuild.
    fn run_between_rebuilds(&mut self, min: u64, after: u64) {
        'again: loop {
            self.run_to_rebuild(min);
            let builds = self.interactions.list().builds();
            for _ in 0..after {
                self.step();
                if self.interactions.list().builds() > builds {
                    continue 'again;
                }
            }
            return;
        }
    }

    /// Everything a restart needs, with `list` as the neighbour list's section.
    fn save_with(&self, list: &ListState<D>) -> Checkpoint {
        let mut c = Checkpoint::new::<D>();
        c.put("particles", &self.particles).expect("particles");
        c.put("boundary", &self.boundary).expect("boundary");
        let bodies = self.bodies.save().expect("bodies");
        c.put_section("bodies", &self.bodies.kind(), 1, bodies)
            .expect("bodies");
        let kind = self.integrator.kind().expect("an integrator of the crate");
        c.put("integrator", &kind).expect("integrator");
        let run = Counters {
            step: self.step,
            dt: self.dt,
            seed: self.seed,
            skin: SKIN,
        };
        c.put("run", &run).expect("run");
        c.put("neighbours", list).expect("neighbours");
        c
    }

    /// Everything a restart needs.
    fn save(&self) -> Checkpoint {
        self.save_with(&self.list)
    }

    /// The parts every restart reads alike: particles, box, bodies (by their kind),
    /// integrator (by its kind), counters.
    #[allow(clippy::type_complexity)]
    fn parts(
        c: &Checkpoint,
    ) -> (
        Particles<D>,
        SimBox<D>,
        Box<dyn BodyHooks<D>>,
        Box<dyn Integrator<D>>,
        Counters,
    ) {
        let particles: Particles<D> = c.get("particles").expect("particles");
        let boundary: SimBox<D> = c.get("boundary").expect("boundary");
        let s = c.section("bodies").expect("bodies");
        let bodies = crate_bodies::<D>(s.kind(), s.data())
            .expect("bodies of the crate")
            .expect("bodies");
        let run: Counters = c.get("run").expect("run");
        let kind: IntegratorKind = c.get("integrator").expect("integrator");
        // the substeps are in the kind, so no stiffness is needed
        let integrator = kind.build::<D>(1.0, 1.0, run.dt).expect("integrator");
        (particles, boundary, bodies, integrator, run)
    }

    /// A run from a checkpoint: the list built from the saved reference positions, the
    /// forces the saved ones. Through the public API the list can be built only with the
    /// boundary as it is now, so under shear the checkpoint must be of a step that rebuilt
    /// the list (the boundary's clock then is that of the build).
    fn restore(c: &Checkpoint, force: impl IntoKernel<D>) -> Self {
        let (particles, boundary, bodies, integrator, run) = Self::parts(c);
        let list: ListState<D> = c.get("neighbours").expect("neighbours");
        // the saved list fits the saved particles and box (what a simulation checks too)
        assert_eq!(list.reference.len(), particles.len());
        assert!(
            list.reference
                .iter()
                .all(|&r| dpd_core::boundary::Boundary::contains(&boundary, r))
        );
        let mut interactions =
            Interactions::new(force.into_kernel(), &boundary, run.skin).expect("interactions");
        // the list as it was: built from the saved reference positions and sliding state
        interactions
            .restore_list(&particles, &boundary, &list)
            .expect("list");
        Self::assemble(
            particles,
            bodies,
            boundary,
            interactions,
            integrator,
            run,
            list,
        )
    }

    /// The control: a restart that builds the list from the current positions (and so sorts
    /// the particles anew), as one that did not save the reference positions would.
    fn restore_naively(c: &Checkpoint, force: impl IntoKernel<D>) -> Self {
        let (mut particles, boundary, bodies, integrator, run) = Self::parts(c);
        let mut interactions =
            Interactions::new(force.into_kernel(), &boundary, run.skin).expect("interactions");
        interactions
            .refresh(&mut particles, &boundary, run.step)
            .expect("list");
        let list = c.get("neighbours").expect("neighbours");
        Self::assemble(
            particles,
            bodies,
            boundary,
            interactions,
            integrator,
            run,
            list,
        )
    }

    fn assemble(
        particles: Particles<D>,
        bodies: Box<dyn BodyHooks<D>>,
        boundary: SimBox<D>,
        interactions: Interactions<D>,
        integrator: Box<dyn Integrator<D>>,
        run: Counters,
        list: ListState<D>,
    ) -> Self {
        Self {
            particles,
            bodies,
            boundary,
            interactions,
            integrator,
            seed: run.seed,
            step: run.step,
            dt: run.dt,
            list,
            scratch: Vec::new(),
        }
    }

    /// Positions and velocities by id, wrapped into the box, as bit patterns: the physical
    /// state, whatever the storage order (and whether a list build has wrapped them yet).
    fn physical(&self) -> Vec<u64> {
        let p = &self.particles;
        let mut out = vec![0u64; 2 * D::D * p.len()];
        for (k, &id) in p.ids().iter().enumerate() {
            let (r, v) = p.wrapped(&self.boundary, k).expect("particle");
            for a in 0..D::D {
                out[2 * D::D * id as usize + a] = r.get(a).to_bits();
                out[2 * D::D * id as usize + D::D + a] = v.get(a).to_bits();
            }
        }
        out
    }

    /// Every byte of the state: particles (all arrays, storage order), box, bodies.
    fn state(&self) -> Vec<u8> {
        state_bytes(&self.particles, &self.boundary, &*self.bodies)
    }
}

/// Every byte of a state: particles (all arrays, storage order), box, bodies.
fn state_bytes<D: Dim>(
    particles: &Particles<D>,
    boundary: &SimBox<D>,
    bodies: &dyn BodyHooks<D>,
) -> Vec<u8> {
    let mut c = Checkpoint::new::<D>();
    c.put("particles", particles).expect("particles");
    c.put("boundary", boundary).expect("boundary");
    c.put_section("bodies", &bodies.kind(), 1, bodies.save().expect("bodies"))
        .expect("bodies");
    c.to_bytes().expect("bytes")
}

/// Save A after a list build (at least `before` steps in), write the file atomically, load
/// it into B, step both `after` steps, and require every byte of their states to agree, at
/// the restart and at the end. Returns the number of list builds A made meanwhile.
fn continues_bit_for_bit<D: RigidDim>(
    mut a: Run<D>,
    force: impl IntoKernel<D>,
    before: u64,
    after: u64,
    label: &str,
) -> u64 {
    a.run_to_rebuild(before);
    let dir = std::env::temp_dir().join(format!("dpd-io-state-{}-{label}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("run.ckpt");
    a.save().save_atomic(&path).expect("save");
    let c = Checkpoint::load(&path).expect("load");
    std::fs::remove_dir_all(&dir).expect("clean");
    let mut b = Run::<D>::restore(&c, force);
    assert_eq!(b.step, a.step, "{label}");
    assert!(
        a.state() == b.state(),
        "{label}: the restored state differs from the saved one"
    );
    let start = a.state();
    let builds = a.interactions.list().builds();
    for k in 0..after {
        a.step();
        b.step();
        if k % 50 == 49 {
            assert!(
                a.state() == b.state(),
                "{label}: departed within {} steps of the restart",
                k + 1
            );
        }
    }
    assert!(a.state() == b.state(), "{label}: departed by the end");
    assert!(a.state() != start, "{label}: the run did not move");
    a.interactions.list().builds() - builds
}

#[test]
fn the_test_harness_is_the_simulation_bit_for_bit() {
    let (b, p) = crate::common::fluid::<D2>(8.0, 4.0, 1.0, 11);
    let force = paper_force(1.0);
    let gw = GrootWarren::new(0.65).expect("lambda");
    let mut sim = SimulationBuilder::new(b, p.clone(), force)
        .integrator(gw)
        .dt(0.01)
        .seed(5)
        .skin(SKIN)
        .build()
        .expect("sim");
    let mut run = Run::start(b, p, NoBodies, force, gw, 0.01, 5);
    for _ in 0..200 {
        sim.step().expect("step");
        run.step();
    }
    assert!(state_bytes(sim.particles(), sim.boundary(), sim.bodies()) == run.state());
    assert!(sim.interactions().list().builds() > 1);
}

#[test]
fn periodic_fluid_groot_warren_continues_bit_for_bit() {
    let (b, p) = crate::common::fluid::<D2>(8.0, 4.0, 1.0, 3);
    let force = paper_force(1.0);
    let a = Run::start(
        b,
        p,
        NoBodies,
        force,
        GrootWarren::new(0.65).expect("lambda"),
        0.01,
        7,
    );
    let builds = continues_bit_for_bit(a, force, 150, 300, "gw");
    assert!(builds >= 2, "{builds} list builds after the restart");
}

#[test]
fn sheared_fluid_dpd_vv_continues_bit_for_bit() {
    let b = LeesEdwards::<D2>::steady(8.0, 0.3).expect("box");
    let mut p = Particles::random_fluid(&b, 256, 1.0, 1.0, 4).expect("particles");
    p.add_streaming_velocity(&b);
    let force = paper_force(1.0);
    let a = Run::start(b, p, NoBodies, force, DpdVv::new(), 0.01, 8);
    let builds = continues_bit_for_bit(a, force, 150, 300, "dpdvv-le");
    assert!(builds >= 2);
}

#[test]
fn oscillatory_shear_3d_shardlow_continues_bit_for_bit() {
    let protocol = ShearProtocol::Oscillatory {
        strain_amplitude: 0.5,
        angular_frequency: 2.0,
    };
    let b = LeesEdwards::<D3>::new(DVec3::splat(5.0), protocol).expect("box");
    let p = Particles::random_fluid(&b, 375, 1.0, 1.0, 5).expect("particles");
    let force = standard_force(25.0);
    let a = Run::start(b, p, NoBodies, force, Shardlow::new(), 0.01, 9);
    let builds = continues_bit_for_bit(a, force, 100, 200, "shardlow-3d");
    assert!(builds >= 1);
}

#[test]
fn balanced_spring_colloids_under_shear_with_tether_substeps_continue_bit_for_bit() {
    let b = LeesEdwards::<D2>::steady(10.0, 0.2).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (mut p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 6,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 12,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    p.add_streaming_velocity(&b);
    let force = paper_force(1.0);
    let integrator = TetherSplit::new(Shardlow::new(), 4).expect("split");
    let a = Run::start(b, p, bodies, force, integrator, 0.01, 10);
    let builds = continues_bit_for_bit(a, force, 100, 300, "spring-balanced");
    assert!(builds >= 1);
}

#[test]
fn newton_euler_spring_colloids_continue_bit_for_bit() {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 6,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::NewtonEuler,
        kbt: 1.0,
        seed: 13,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let force = paper_force(1.0);
    let a = Run::start(b, p, bodies, force, VelocityVerlet, 0.005, 11);
    continues_bit_for_bit(a, force, 100, 300, "spring-newton-euler");
}

#[test]
fn frozen_colloids_shardlow_continue_bit_for_bit() {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 6,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: dpd_core::bodies::SitePolicy::Balanced,
        kbt: 1.0,
        seed: 14,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .frozen(&b)
    .expect("suspension");
    let force = paper_force(1.0);
    let a = Run::start(b, p, bodies, force, Shardlow::new(), 0.01, 12);
    continues_bit_for_bit(a, force, 100, 300, "frozen");
}

#[test]
fn spring_colloids_3d_dpd_vv_continue_bit_for_bit() {
    let b = Periodic::<D3>::cube(6.0).expect("box");
    let layout = SiteLayout::tetrahedron(0.3).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 3.0,
        n_bodies: 4,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 1000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 15,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let force = standard_force(25.0);
    let a = Run::start(b, p, bodies, force, DpdVv::new(), 0.005, 13);
    continues_bit_for_bit(a, force, 100, 200, "spring-3d");
}

/// A periodic run saved between two list builds (5 steps after one): restored with the list
/// built from the saved reference positions it continues bit for bit; the control, a restart
/// that builds the list from the current positions, ends elsewhere (its particles by id).
fn between_builds(mut a: Run<D2>, force: impl IntoKernel<D2> + Clone, label: &str) {
    a.run_between_rebuilds(100, 5);
    assert_ne!(
        a.list.reference.as_slice(),
        a.particles.positions(),
        "{label}"
    );
    let c = a.save();
    let mut exact = Run::<D2>::restore(&c, force.clone());
    let mut control = Run::<D2>::restore_naively(&c, force);
    assert!(a.state() == exact.state(), "{label}");
    assert!(a.physical() == control.physical(), "{label}");
    let builds = a.interactions.list().builds();
    for _ in 0..200 {
        a.step();
        exact.step();
        control.step();
    }
    assert!(a.interactions.list().builds() > builds, "{label}");
    assert!(a.state() == exact.state(), "{label}: departed");
    assert!(
        a.physical() != control.physical(),
        "{label}: the control did not depart"
    );
}

#[test]
fn a_run_saved_between_list_builds_continues_from_the_reference_positions() {
    let (b, p) = crate::common::fluid::<D2>(8.0, 4.0, 1.0, 3);
    let force = paper_force(1.0);
    let a = Run::start(b, p, NoBodies, force, VelocityVerlet, 0.01, 7);
    between_builds(a, force, "fluid");
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 6,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: dpd_core::bodies::SitePolicy::Balanced,
        kbt: 1.0,
        seed: 21,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .frozen(&b)
    .expect("suspension");
    let force = paper_force(1.0);
    let a = Run::start(b, p, bodies, force, Shardlow::new(), 0.01, 5);
    between_builds(a, force, "frozen");
}

/// What a simulation's checkpoint holds, by section and kind. (The hand-written codecs gave
/// every section a kind of its own; now every section is a postcard value but the bodies',
/// which is of the bodies' kind, and the integrator and its substeps are in the saved setup.)
#[test]
fn kinds_and_counts_are_in_the_checkpoint() {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 3,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 13,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let n = p.len();
    let sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .integrator(TetherSplit::new(VelocityVerlet, 3).expect("split"))
        .dt(0.01)
        .seed(1)
        .threads(1)
        .build()
        .expect("sim");
    let c = sim.to_checkpoint().expect("checkpoint");
    assert_eq!(c.count("particles"), Some(n as u64));
    assert_eq!(c.dimension(), 2);
    let kinds: Vec<(&str, &str)> = c.sections().iter().map(|s| (s.name(), s.kind())).collect();
    let expected: Vec<(&str, &str)> = CHECKPOINT_SECTIONS
        .iter()
        .map(|&s| {
            (
                s,
                if s == "bodies" {
                    "spring-colloid"
                } else {
                    "postcard"
                },
            )
        })
        .collect();
    assert_eq!(kinds, expected);
    // the three bodies (the old header counted them; their section holds them)
    let s = c.section("bodies").expect("bodies");
    let back: Bodies<dpd_core::bodies::SpringColloid<D2>> =
        dpd_core::io::decode(s.data(), "bodies").expect("bodies");
    assert_eq!(back.bodies.len(), 3);
    // the substep count survives (it is the integrator's parameter)
    let setup: Setup = c.get("setup").expect("setup");
    let kind = setup.integrator_kind.expect("an integrator of the crate");
    assert_eq!(kind.scheme, Scheme::VelocityVerlet);
    assert_eq!(kind.tethers, Tethers::Substeps(3));
    let again = Simulation::<D2>::from_checkpoint(&c).expect("restore");
    assert_eq!(again.integrator().kind(), Some(kind));
    assert_eq!(again.bodies().body_members().len(), 3);
}
