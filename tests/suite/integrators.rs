//! Every integrator: temperature, momentum, reduction to velocity Verlet without a thermostat,
//! tether sub-stepping, and blow-up detection.
//!
//! Temperature bound: |<kBT> - 1| < 5 standard errors of the block-averaged mean (20 blocks),
//! with the standard error itself below 0.6 % so that the check has teeth. The time-step biases
//! at dt = 0.01 (measured with the `accuracy_vs_cost` example over long runs) are well below
//! that bound.

use crate::common::*;
use dpd_core::bodies::{Bodies, SiteLayout, SitePolicy, SpringColloid, SpringColloids};
use dpd_core::prelude::*;
use dpd_core::simulation::Flow;
use glam::DVec2;

/// The integrators under test, by name, each built fresh.
#[derive(Clone, Copy, Debug)]
enum Scheme {
    VelocityVerlet,
    GrootWarren,
    DpdVv,
    Shardlow,
    ShardlowTethers,
}

const SCHEMES: [Scheme; 5] = [
    Scheme::VelocityVerlet,
    Scheme::GrootWarren,
    Scheme::DpdVv,
    Scheme::Shardlow,
    Scheme::ShardlowTethers,
];

impl Scheme {
    /// The integrator of this scheme, built fresh.
    fn build<D: Dim>(self) -> Box<dyn Integrator<D>> {
        match self {
            Scheme::VelocityVerlet => Box::new(VelocityVerlet),
            Scheme::GrootWarren => Box::new(GrootWarren::new(0.65).expect("lambda")),
            Scheme::DpdVv => Box::new(DpdVv::new()),
            Scheme::Shardlow => Box::new(Shardlow::new()),
            Scheme::ShardlowTethers => {
                Box::new(TetherSplit::new(Shardlow::new(), 8).expect("split"))
            }
        }
    }
}

/// `builder` with the integrator of `scheme`.
fn with_scheme<D: Dim>(scheme: Scheme, builder: SimulationBuilder<D>) -> SimulationBuilder<D> {
    builder.integrator_boxed(scheme.build())
}

/// Build, equilibrate for `equilibrate` steps, and measure kBT over `steps` steps.
fn measured_kbt<D: Dim>(builder: SimulationBuilder<D>, equilibrate: u64, steps: u64) -> Estimate {
    let mut sim = builder.build().expect("sim");
    sim.run(equilibrate).expect("equilibrate");
    let t = sim.add(Thermometer(BlockAverage::new()));
    sim.run(steps).expect("run");
    sim.operation(&t).expect("thermometer").0.estimate(20)
}

fn check_kbt(name: &str, e: Estimate) {
    eprintln!("{name}: kBT = {e}");
    let se = e.stderr.expect("20 blocks");
    assert!(se < 0.006, "{name}: standard error {e} too large");
    assert!((e.mean - 1.0).abs() < 5.0 * se, "{name}: kBT = {e}");
}

#[test]
fn every_integrator_holds_kbt_on_the_paper_fluid() {
    // Two schemes run measurably cold on the paper's fluid at dt = 0.01, whose friction is
    // strong (s = 1/2, gamma = 4.5: about 0.3 of a velocity relaxed per step): Groot-Warren
    // with lambda = 0.65 (0.981 +- 0.002 here) and DPD-VV (0.971 +- 0.002). Their bias is
    // asserted in the next test; they hold kBT on the 3D standard fluid they were designed on
    // (below, and tests/temperature.rs).
    for scheme in SCHEMES.into_iter().filter(|s| {
        !matches!(
            s,
            Scheme::GrootWarren | Scheme::DpdVv | Scheme::ShardlowTethers
        )
    }) {
        let (b, p) = fluid::<D2>(15.0, 4.0, 1.0, 41);
        let builder = SimulationBuilder::new(b, p, paper_force(1.0))
            .dt(0.01)
            .seed(42);
        let e = measured_kbt(with_scheme(scheme, builder), 500, 4000);
        check_kbt(&format!("{scheme:?}"), e);
    }
}

/// The two schemes left out above run cold on the paper's fluid at dt = 0.01, a property of
/// the schemes with this strong friction (DESIGN.md section 3: a one-pair analysis gives
/// DPD-VV's bias as about `-kappa dt / 4`), not a bug: measured by the `accuracy_vs_cost`
/// example (docs/integrators.md, 2D fluid of N = 1,600, 300 time units against a dt = 0.001
/// reference): Groot-Warren with lambda = 0.65 -1.91 +- 0.08 %, DPD-VV -3.08 +- 0.09 %. Each
/// must read that bias within 5 combined standard errors, and lie more than 10 of its own
/// below kBT (the bias is measured, not just tolerated). Velocity Verlet holds kBT in the same
/// scene (the test above).
#[test]
fn groot_warren_and_dpd_vv_run_cold_on_the_paper_fluid_by_their_known_bias() {
    for (scheme, bias, bias_se) in [
        (Scheme::GrootWarren, -0.0191, 0.0008),
        (Scheme::DpdVv, -0.0308, 0.0009),
    ] {
        let (b, p) = fluid::<D2>(15.0, 4.0, 1.0, 41);
        let builder = SimulationBuilder::new(b, p, paper_force(1.0))
            .dt(0.01)
            .seed(43);
        let e = measured_kbt(with_scheme(scheme, builder), 500, 20_000);
        let se = e.stderr.expect("20 blocks");
        eprintln!("{scheme:?}: kBT = {e} (documented bias {bias:+} +- {bias_se})");
        assert!(se < 0.0015, "{scheme:?}: standard error {e} too large");
        let combined = (se * se + bias_se * bias_se).sqrt();
        assert!(
            (e.mean - 1.0 - bias).abs() < 5.0 * combined,
            "{scheme:?}: kBT = {e}, expected {} +- {bias_se}",
            1.0 + bias
        );
        assert!(
            e.mean < 1.0 - 10.0 * se,
            "{scheme:?}: kBT = {e} is not cold"
        );
    }
}

#[test]
fn sub_stepped_tethers_hold_kbt_with_spring_colloids() {
    let b = Periodic::<D2>::cube(15.0).expect("box");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 20,
        layout: SiteLayout::square(0.25).expect("layout"),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 58,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let builder = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .integrator(TetherSplit::new(Shardlow::new(), 10).expect("split"))
        .dt(0.01)
        .seed(59);
    check_kbt(
        "Shardlow + 10 tether substeps, 20 colloids",
        measured_kbt(builder, 500, 4000),
    );
}

#[test]
fn dpd_vv_holds_kbt_on_the_standard_3d_fluid() {
    let (b, p) = fluid::<D3>(7.0, 3.0, 1.0, 54);
    let builder = SimulationBuilder::new(b, p, standard_force(25.0))
        .integrator(DpdVv::new())
        .dt(0.01)
        .seed(55);
    check_kbt(
        "DPD-VV, 3D standard fluid",
        measured_kbt(builder, 500, 3000),
    );
}

#[test]
fn shardlow_holds_kbt_under_lees_edwards() {
    let (_, p) = fluid::<D2>(15.0, 4.0, 1.0, 43);
    let le = LeesEdwards::<D2>::steady(15.0, 0.1).expect("box");
    let builder = SimulationBuilder::new(le, p, paper_force(1.0))
        .integrator(Shardlow::new())
        .dt(0.01)
        .seed(44);
    check_kbt(
        "Shardlow, sheared at rate 0.1",
        measured_kbt(builder, 1000, 4000),
    );
}

/// The largest component of the total momentum over `steps` steps, relative to the momentum
/// scale `sqrt(N m kBT)`.
fn momentum_drift(sim: &mut Simulation<D2>, steps: u64) -> f64 {
    let p0 = total_momentum(sim.particles());
    let scale = (sim.particles().len() as f64).sqrt();
    let mut worst = 0.0f64;
    for _ in 0..steps {
        sim.step().expect("step");
        let dp = total_momentum(sim.particles()) - p0;
        worst = worst.max(dp.abs().max_element() / scale);
    }
    worst
}

#[test]
fn every_integrator_conserves_momentum() {
    for scheme in SCHEMES {
        // fluid only
        let (b, p) = fluid::<D2>(10.0, 4.0, 1.0, 45);
        let builder = SimulationBuilder::new(b, p, paper_force(1.0)).seed(46);
        let fluid_drift =
            momentum_drift(&mut with_scheme(scheme, builder).build().expect("sim"), 300);
        // balanced spring colloids: the springs cancel on each body
        let b = Periodic::<D2>::cube(10.0).expect("box");
        let (p, bodies) = dpd_core::bodies::SuspensionSpec {
            density: 4.0,
            n_bodies: 10,
            layout: SiteLayout::square(0.25).expect("layout"),
            min_distance: 0.8,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            seed: 47,
            placement: dpd_core::bodies::Placement::Random,
            solvent_clearance: 0.0,
            excluded_volume: None,
        }
        .springs(&b)
        .expect("suspension");
        let builder = SimulationBuilder::new(b, p, paper_force(1.0))
            .bodies(bodies)
            .seed(48);
        let spring_drift =
            momentum_drift(&mut with_scheme(scheme, builder).build().expect("sim"), 300);
        // frozen colloids: the bodies take up every impulse on their constituents
        let b = Periodic::<D2>::cube(10.0).expect("box");
        let (p, bodies) = dpd_core::bodies::SuspensionSpec {
            density: 4.0,
            n_bodies: 10,
            layout: SiteLayout::square(0.25).expect("layout"),
            min_distance: 0.8,
            stiffness: 3000.0,
            policy: dpd_core::bodies::SitePolicy::Balanced,
            kbt: 1.0,
            seed: 49,
            placement: dpd_core::bodies::Placement::Random,
            solvent_clearance: 0.0,
            excluded_volume: None,
        }
        .frozen(&b)
        .expect("suspension");
        let builder = SimulationBuilder::new(b, p, paper_force(1.0))
            .bodies(bodies)
            .seed(50);
        let frozen_drift =
            momentum_drift(&mut with_scheme(scheme, builder).build().expect("sim"), 300);
        eprintln!("{scheme:?}: {fluid_drift:.1e} {spring_drift:.1e} {frozen_drift:.1e}");
        for (what, d) in [
            ("fluid", fluid_drift),
            ("spring colloids", spring_drift),
            ("frozen colloids", frozen_drift),
        ] {
            assert!(d < 1e-11, "{scheme:?}, {what}: momentum drift {d:e}");
        }
    }
}

/// A force with all three terms active but `gamma = sigma = 0`.
fn thermostat_off() -> PaperForce {
    let c = PairCoefficients {
        a: 18.75,
        gamma: 0.0,
        sigma: 0.0,
    };
    Dpd::new(WeightSHalf, OneSpecies(c), 1.0).expect("force")
}

fn trajectory(sim: &mut Simulation<D2>, steps: u64) -> Vec<(DVec2, DVec2)> {
    sim.run(steps).expect("run");
    let p = sim.particles();
    let (r, v) = (by_id(p, p.positions()), by_id(p, p.velocities()));
    r.into_iter().zip(v).collect()
}

fn reduction_scene<B: Boundary<D2>>(b: &B) -> (Particles<D2>, SpringColloids<D2>) {
    dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 6,
        layout: SiteLayout::square(0.25).expect("layout"),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 51,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(b)
    .expect("suspension")
}

#[test]
fn without_a_thermostat_every_scheme_is_velocity_verlet() {
    for shear in [0.0, 0.2] {
        let le = LeesEdwards::<D2>::steady(8.0, shear).expect("box");
        let (p, bodies) = reduction_scene(&le);
        let base = SimulationBuilder::new(le, p, thermostat_off())
            .bodies(bodies)
            .dt(0.005);
        let vv = trajectory(
            &mut base.clone().integrator(VelocityVerlet).build().expect("vv"),
            400,
        );
        for scheme in [Scheme::DpdVv, Scheme::Shardlow] {
            let other = trajectory(
                &mut with_scheme(scheme, base.clone()).build().expect("sim"),
                400,
            );
            assert!(
                vv == other,
                "{scheme:?} differs from velocity Verlet (shear {shear})"
            );
        }
        let one_substep = trajectory(
            &mut base
                .integrator(TetherSplit::new(VelocityVerlet, 1).expect("split"))
                .build()
                .expect("split"),
            400,
        );
        assert!(
            vv == one_substep,
            "one tether substep differs (shear {shear})"
        );
    }
}

#[test]
fn dpd_vv_forces_are_the_full_force_at_the_final_velocity() {
    // after a step, DPD-VV's forces must be F_C + F_R (this step's noise) + F_D(v_new),
    // computed here from scratch over all pairs
    let (_, p) = fluid::<D2>(8.0, 4.0, 1.0, 52);
    let le = LeesEdwards::<D2>::steady(8.0, 0.3).expect("box");
    let dt = 0.01;
    let mut sim = SimulationBuilder::new(le, p, paper_force(1.0))
        .integrator(DpdVv::new())
        .dt(dt)
        .seed(53)
        .build()
        .expect("sim");
    sim.run(37).expect("run");
    let ctx = dpd_core::forces::PairContext::new(
        dpd_core::noise::PairNoise::new(53),
        sim.step_count(),
        dt,
    );
    let (reference, _) = dpd_core::forces::pair_loop::brute_force(
        sim.particles(),
        None,
        sim.boundary(),
        // the force the simulation was built with
        &paper_force(1.0),
        &ctx,
    )
    .expect("brute force");
    let scale = abs_sum(&reference) / reference.len() as f64;
    for (f, r) in sim.particles().forces().iter().zip(&reference) {
        assert!((*f - *r).length() < 1e-12 * scale, "{f} vs {r}");
    }
}

/// Records whether every value it was shown was finite, and the first step at which the
/// kinetic temperature was beyond ten times the target (the run is garbage from there on).
struct Watch {
    all_finite: bool,
    first_hot: Option<u64>,
}

impl<D: Dim> Operation<D> for Watch {
    fn trigger(&self) -> Trigger {
        Trigger::every(1)
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> dpd_core::Result<Flow> {
        let p = s.particles;
        let finite = p.positions().iter().all(|r| r.is_finite())
            && p.velocities().iter().all(|v| v.is_finite())
            && p.forces().iter().all(|f| f.is_finite())
            && s.measured.energy.is_finite()
            && s.measured.virial.iter().flatten().all(|x| x.is_finite());
        self.all_finite &= finite;
        if self.first_hot.is_none() && kinetic_temperature(p, s.boundary) > 10.0 {
            self.first_hot = Some(s.step);
        }
        Ok(Flow::Continue)
    }
}

/// The paper's scene with stiff springs at a far too large time step, with the given checks,
/// for at most `steps` steps: the error if it stopped, and what the watching operation saw.
fn blow_up(
    integrator: impl Integrator<D2> + 'static,
    displacement: f64,
    runaway: f64,
    steps: u64,
) -> (Option<DpdError>, Watch) {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 20,
        layout: SiteLayout::square(0.25).expect("layout"),
        min_distance: 0.8,
        stiffness: 30000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 56,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .integrator(integrator)
        .dt(0.2)
        .max_step_displacement(displacement)
        .temperature_runaway(runaway)
        .build()
        .expect("sim");
    let watch = sim.add(Watch {
        all_finite: true,
        first_hot: None,
    });
    let err = sim.run(steps).err();
    (err, sim.remove(watch).expect("watch"))
}

#[test]
fn a_blow_up_stops_before_anything_non_finite_is_seen() {
    for scheme in [Scheme::VelocityVerlet, Scheme::DpdVv, Scheme::Shardlow] {
        let with = |d: f64, t: f64, steps: u64| match scheme {
            Scheme::DpdVv => blow_up(DpdVv::new(), d, t, steps),
            Scheme::Shardlow => blow_up(Shardlow::new(), d, t, steps),
            _ => blow_up(VelocityVerlet, d, t, steps),
        };
        // every check but the non-finite one off. Such a run need not ever turn non-finite
        // (DPD forces are bounded, and the springs see their sites through the minimum image:
        // the temperature saturates near 1e36 with the particles scrambled), which is why the
        // displacement and runaway checks exist; if it does, it must stop right there.
        let (reference, watch) = with(f64::INFINITY, f64::INFINITY, 1000);
        assert!(
            watch.all_finite,
            "{scheme:?}: an observer saw a non-finite value"
        );
        let first_non_finite = match &reference {
            None => u64::MAX,
            Some(DpdError::Unstable { step, what, .. }) => {
                assert!(what.contains("non-finite"), "{scheme:?}: {what}");
                *step
            }
            Some(other) => panic!("{scheme:?}: expected Unstable, got {other}"),
        };
        let first_hot = watch.first_hot.expect("the reference run must overheat");
        // the default checks stop the run, no later than the state turns non-finite or hot
        let (err, watch) = with(0.5, dpd_core::simulation::DEFAULT_RUNAWAY_FACTOR, 10_000);
        assert!(
            watch.all_finite,
            "{scheme:?}: an observer saw a non-finite value"
        );
        let stopped = match err {
            Some(DpdError::Unstable {
                step,
                what,
                particle,
            }) => {
                eprintln!("{scheme:?}: unstable at step {step}, particle {particle}: {what}");
                step
            }
            other => panic!("{scheme:?}: expected Unstable, got {other:?}"),
        };
        eprintln!("{scheme:?}: hot from step {first_hot}, non-finite from {first_non_finite}");
        // the runaway check alone also stops it
        let (err, watch) = with(
            f64::INFINITY,
            dpd_core::simulation::DEFAULT_RUNAWAY_FACTOR,
            10_000,
        );
        assert!(watch.all_finite);
        match err {
            Some(DpdError::Unstable { step, what, .. }) => {
                assert!(what.contains("temperature_runaway"), "{scheme:?}: {what}");
                assert!(
                    step <= first_hot,
                    "{scheme:?}: runaway seen at {step}, hot from {first_hot}"
                );
            }
            other => panic!("{scheme:?}: expected Unstable, got {other:?}"),
        }
        assert!(
            stopped <= first_hot.min(first_non_finite),
            "{scheme:?}: stopped at {stopped}, hot from {first_hot}, non-finite from {first_non_finite}"
        );
    }
}

/// Worst deviation of the energy of one isolated spring colloid (no pair forces, tethers only)
/// from its start over `steps` steps, relative to the start.
fn tether_energy_error(integrator: impl Integrator<D2> + 'static, dt: f64, steps: u64) -> f64 {
    let b = Periodic::<D2>::cube(8.0).expect("box");
    let mut p = Particles::<D2>::new();
    let body = SpringColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::SpringColloidSpec {
            layout: SiteLayout::square(0.25).expect("layout"),
            centre: DVec2::new(4.0, 4.0),
            rotation: <D2 as dpd_core::bodies::RigidDim>::IDENTITY,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed: 57,
        },
    )
    .expect("colloid");
    let no_pairs = PairCoefficients {
        a: 0.0,
        gamma: 0.0,
        sigma: 0.0,
    };
    let force: PaperForce = Dpd::new(WeightSHalf, OneSpecies(no_pairs), 1.0).expect("force");
    let mut sim = SimulationBuilder::new(b, p, force)
        .bodies(Bodies::new(vec![body]))
        .integrator(integrator)
        .dt(dt)
        .build()
        .expect("sim");
    let mut energy = || -> f64 {
        let tethers = sim.step_measured().expect("step").energy;
        dpd_core::observe::kinetic_energy(sim.particles()) + tethers
    };
    let e0 = energy();
    (0..steps)
        .map(|_| (energy() - e0).abs() / e0)
        .fold(0.0, f64::max)
}

#[test]
fn sub_stepped_tethers_integrate_the_springs_accurately() {
    // H = 3000 at dt = 0.01: w dt = 0.548, the paper's setting. Ten substeps make the tether
    // integration as accurate as velocity Verlet at dt / 10 (the error goes as (w h)^2).
    let vv = tether_energy_error(VelocityVerlet, 0.01, 2000);
    let split = tether_energy_error(
        TetherSplit::new(VelocityVerlet, 10).expect("split"),
        0.01,
        2000,
    );
    let fine = tether_energy_error(VelocityVerlet, 0.001, 20_000);
    eprintln!("tether energy error: VV {vv:.2e}, 10 substeps {split:.2e}, VV at dt/10 {fine:.2e}");
    assert!(split < 0.05 * vv, "VV {vv:e}, split {split:e}");
    assert!(
        split < 2.0 * fine,
        "split {split:e}, VV at dt / 10 {fine:e}"
    );
}
