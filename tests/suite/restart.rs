//! Restarts through `Simulation::checkpoint` and `Simulation::restore` (or
//! `Simulation::continue_from`) are exact: a run of N steps, saved to a file, restored (on
//! another thread count) and run N more steps ends bit for bit where 2N uninterrupted steps
//! end, with the same stress measured on every measured step on the way. Every integrator,
//! periodic and Lees-Edwards boxes, spring and frozen colloids, 2D and 3D. The checkpoint is
//! taken between two neighbour-list builds (where restarting from the current positions would
//! depart, `io_state.rs`), and the restored run rebuilds its list at least once before the end.
//!
//! A checkpoint of another dimension, box, integrator, body type, species count or force
//! parameter is refused by name; a damaged or incomplete file returns its error; a failed or
//! killed save leaves the previous file loadable; a run through its output plan, killed and
//! continued, writes the files of the uninterrupted run.

use crate::common::{paper_force, standard_force};
use dpd_core::bodies::{Placement, SiteLayout, SitePolicy};
use dpd_core::io::{Checkpoint, GsdFrame, GsdReader, Outputs};
use dpd_core::prelude::*;
use dpd_core::simulation::SavedOperation;
use std::path::{Path, PathBuf};

fn scratch(label: &str) -> PathBuf {
    // one directory whatever the label holds (an integrator's name may have a `/`, which
    // would make a parent directory the clean-up leaves behind)
    let label = label.replace('/', "-");
    let dir = std::env::temp_dir().join(format!("dpd-restart-{}-{label}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    dir
}

/// Step `steps` times, measuring every 10th step (by the step count, so a restarted run
/// measures on the same steps), and return what was measured as bit patterns: the pressure
/// tensor, the pair energy and the bodies' temperatures.
fn run<D: Dim>(sim: &mut Simulation<D>, steps: u64) -> Vec<u64> {
    let mut trace = Vec::new();
    for _ in 0..steps {
        if (sim.step_count() + 1).is_multiple_of(10) {
            let energy = sim.step_measured().expect("step").energy;
            let p = pressure_tensor(sim.particles(), sim.boundary(), sim.measured());
            trace.extend(p.iter().flatten().map(|x| x.to_bits()));
            trace.push(energy.to_bits());
            if let Some((t, r)) = sim.snapshot().body_temperatures() {
                trace.extend([t.to_bits(), r.to_bits()]);
            }
        } else {
            sim.step().expect("step");
        }
    }
    trace
}

/// Whether the last step left the particles where the list's last build put them (a step
/// that rebuilt the list).
fn at_a_build<D: Dim>(sim: &Simulation<D>) -> bool {
    let state = sim.interactions().list().state().expect("built");
    state.reference.as_slice() == sim.particles().positions()
}

fn bytes<D: Dim>(sim: &Simulation<D>) -> Vec<u8> {
    sim.to_checkpoint()
        .expect("checkpoint")
        .to_bytes()
        .expect("bytes")
}

/// N steps, a checkpoint, and N more steps against 2N uninterrupted steps on `before`
/// threads, continued two ways on `after` threads: rebuilt from the file alone
/// ([`Simulation::restore`]), and built again by the program and continued
/// ([`Simulation::continue_from`]). Every run spreads its steps over its threads whatever the
/// size (`parallel_from(0)`) but the one rebuilt from the file, which knows no such setting.
fn restart_is_exact<D: dpd_core::bodies::RigidDim>(
    label: &str,
    builder: SimulationBuilder<D>,
    steps: u64,
    (before, after): (usize, usize),
) {
    let builder = builder.parallel_from(0);
    // the uninterrupted run; the checkpoint step is moved on until it lies between builds
    let mut whole = builder.clone().threads(before).build().expect("build");
    run(&mut whole, steps);
    let mut n = steps;
    while at_a_build(&whole) {
        run(&mut whole, 1);
        n += 1;
    }
    let at_n = bytes(&whole);
    let builds_at_n = whole.interactions().list().builds();
    let second_half = run(&mut whole, steps);
    let end = bytes(&whole);
    assert!(end != at_n, "{label}: the run did not move");
    assert!(
        whole.interactions().list().builds() > builds_at_n,
        "{label}: no list build after the restart point"
    );

    // the interrupted run: N steps, a file, a new process's worth of state
    let mut first = builder.clone().threads(before).build().expect("build");
    run(&mut first, n);
    let dir = scratch(label);
    let path = dir.join("run.ckpt");
    first.checkpoint(&path).expect("save");
    drop(first);
    let mut restored = Simulation::<D>::restore(&path).expect("restore");
    restored.set_threads(after).expect("threads");
    let mut continued = builder.threads(after).build().expect("build again");
    continued.continue_from(&path).expect("continue");
    std::fs::remove_dir_all(&dir).expect("clean");
    for (how, sim) in [("restored", &mut restored), ("continued", &mut continued)] {
        assert_eq!(sim.threads().count(), after, "{label}, {how}");
        assert_eq!(sim.step_count(), n, "{label}, {how}");
        assert!(
            bytes(sim) == at_n,
            "{label}, {how}: the restored state is not the saved one"
        );
        let again = run(sim, steps);
        assert!(!second_half.is_empty(), "{label}");
        assert!(
            again == second_half,
            "{label}, {how}: the measured stress departs after the restart"
        );
        assert!(
            bytes(sim) == end,
            "{label}, {how}: the restored run ends elsewhere"
        );
    }
}

/// `restart_is_exact` for velocity Verlet, Groot-Warren 0.65, DPD-VV and Shardlow on the
/// scene `$make` builds.
macro_rules! every_integrator {
    ($label:expr, $steps:expr, $threads:expr, $make:expr) => {{
        let label = $label;
        restart_is_exact(
            &format!("{label}, velocity Verlet"),
            $make().integrator(VelocityVerlet),
            $steps,
            $threads,
        );
        restart_is_exact(
            &format!("{label}, Groot-Warren 0.65"),
            $make().integrator(GrootWarren::new(0.65).expect("lambda")),
            $steps,
            $threads,
        );
        restart_is_exact(
            &format!("{label}, DPD-VV"),
            $make().integrator(DpdVv::new()),
            $steps,
            $threads,
        );
        restart_is_exact(
            &format!("{label}, Shardlow"),
            $make().integrator(Shardlow::new()),
            $steps,
            $threads,
        );
    }};
}

fn fluid<D: Dim, B: Boundary<D>>(boundary: &B, density: f64, seed: u64) -> Particles<D> {
    let n = (density * boundary.lengths().product()).round() as usize;
    let mut p = Particles::random_fluid(boundary, n, 1.0, 1.0, seed).expect("fluid");
    p.add_streaming_velocity(boundary);
    p
}

#[test]
fn fluid_2d_periodic_and_sheared() {
    let periodic = Periodic::<D2>::cube(8.0).expect("box");
    let p = fluid(&periodic, 4.0, 1);
    every_integrator!("2D periodic", 80, (1, 3), || {
        SimulationBuilder::new(periodic, p.clone(), paper_force(1.0)).seed(3)
    });
    let sheared = LeesEdwards::<D2>::steady(8.0, 0.5).expect("box");
    let p = fluid(&sheared, 4.0, 2);
    // a fixed skin here, the automatic one above
    every_integrator!("2D Lees-Edwards", 80, (2, 1), || {
        SimulationBuilder::new(sheared, p.clone(), paper_force(1.0))
            .seed(4)
            .skin(0.3)
    });
}

#[test]
fn fluid_3d_periodic_and_oscillatory_shear() {
    let periodic = Periodic::<D3>::cube(5.0).expect("box");
    let p = fluid(&periodic, 3.0, 3);
    every_integrator!("3D periodic", 60, (1, 3), || {
        SimulationBuilder::new(periodic, p.clone(), standard_force(25.0)).dt(0.02)
    });
    let protocol = ShearProtocol::Oscillatory {
        strain_amplitude: 0.5,
        angular_frequency: 2.0,
    };
    let sheared = LeesEdwards::<D3>::new(glam::DVec3::splat(5.0), protocol).expect("box");
    let p = fluid(&sheared, 3.0, 4);
    every_integrator!("3D Lees-Edwards", 60, (3, 1), || {
        SimulationBuilder::new(sheared, p.clone(), standard_force(25.0)).dt(0.02)
    });
}

fn suspension_2d() -> SuspensionSpec<D2> {
    SuspensionSpec {
        density: 4.0,
        n_bodies: 6,
        layout: SiteLayout::square(0.25).expect("layout"),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 12,
        placement: Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
}

#[test]
fn spring_colloids_2d_sheared_every_integrator_and_tether_substeps() {
    let b = LeesEdwards::<D2>::steady(10.0, 0.3).expect("box");
    let (mut p, bodies) = suspension_2d().springs(&b).expect("suspension");
    p.add_streaming_velocity(&b);
    let force = paper_force(1.0);
    every_integrator!("2D spring colloids", 80, (1, 3), || {
        SimulationBuilder::new(b, p.clone(), force).bodies(bodies.clone())
    });
    restart_is_exact(
        "2D spring colloids, tether split over Shardlow",
        SimulationBuilder::new(b, p.clone(), force)
            .bodies(bodies.clone())
            .integrator(TetherSplit::new(Shardlow::new(), 4).expect("split")),
        80,
        (1, 3),
    );
    restart_is_exact(
        "2D spring colloids, tether split over Groot-Warren 0.65",
        SimulationBuilder::new(b, p, force)
            .bodies(bodies)
            .integrator(
                TetherSplit::new(GrootWarren::new(0.65).expect("lambda"), 3).expect("split"),
            ),
        80,
        (3, 1),
    );
    let spec = SuspensionSpec {
        policy: SitePolicy::NewtonEuler,
        ..suspension_2d()
    };
    let periodic = Periodic::<D2>::cube(10.0).expect("box");
    let (p, bodies) = spec.springs(&periodic).expect("suspension");
    restart_is_exact(
        "2D Newton-Euler spring colloids, velocity Verlet",
        SimulationBuilder::new(periodic, p, force)
            .bodies(bodies)
            .dt(0.005),
        80,
        (1, 3),
    );
}

#[test]
fn frozen_colloids_2d_periodic_and_sheared() {
    let force = paper_force(1.0);
    let periodic = Periodic::<D2>::cube(10.0).expect("box");
    let (p, bodies) = suspension_2d().frozen(&periodic).expect("suspension");
    every_integrator!("2D frozen colloids", 80, (1, 3), || {
        SimulationBuilder::new(periodic, p.clone(), force).bodies(bodies.clone())
    });
    let sheared = LeesEdwards::<D2>::steady(10.0, 0.3).expect("box");
    let (mut p, bodies) = suspension_2d().frozen(&sheared).expect("suspension");
    p.add_streaming_velocity(&sheared);
    restart_is_exact(
        "2D frozen colloids, Lees-Edwards, Shardlow",
        SimulationBuilder::new(sheared, p, force)
            .bodies(bodies)
            .integrator(Shardlow::new()),
        80,
        (2, 3),
    );
}

#[test]
fn spring_and_frozen_colloids_3d() {
    let b = LeesEdwards::<D3>::steady(6.0, 0.3).expect("box");
    let spec = SuspensionSpec {
        density: 3.0,
        n_bodies: 4,
        layout: SiteLayout::<D3>::tetrahedron(0.3).expect("layout"),
        min_distance: 2.0,
        stiffness: 1000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 15,
        placement: Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    };
    let force = standard_force(25.0);
    let (mut p, bodies) = spec.clone().springs(&b).expect("suspension");
    p.add_streaming_velocity(&b);
    restart_is_exact(
        "3D spring colloids, Lees-Edwards, DPD-VV",
        SimulationBuilder::new(b, p, force)
            .bodies(bodies)
            .integrator(DpdVv::new())
            .dt(0.005),
        60,
        (1, 3),
    );
    let periodic = Periodic::<D3>::cube(6.0).expect("box");
    let (p, bodies) = spec.frozen(&periodic).expect("suspension");
    restart_is_exact(
        "3D frozen colloids, Groot-Warren 0.65",
        SimulationBuilder::new(periodic, p, force)
            .bodies(bodies)
            .integrator(GrootWarren::new(0.65).expect("lambda"))
            .dt(0.005),
        60,
        (1, 3),
    );
}

#[test]
fn an_integrator_chosen_at_run_time_restarts_exactly() {
    let b = LeesEdwards::<D2>::steady(10.0, 0.3).expect("box");
    let (mut p, bodies) = suspension_2d().springs(&b).expect("suspension");
    p.add_streaming_velocity(&b);
    let force = paper_force(1.0);
    for name in ["groot-warren-0.65", "shardlow-s1+tethers/4", "dpd-vv"] {
        let kind: IntegratorKind = name.parse().expect("kind");
        let integrator = kind.build::<D2>(3000.0, 1.0, 0.01).expect("integrator");
        restart_is_exact(
            name,
            SimulationBuilder::new(b, p.clone(), force)
                .bodies(bodies.clone())
                .integrator_boxed(integrator),
            60,
            (1, 3),
        );
    }
}

/// A 2D periodic fluid with velocity Verlet, 30 steps in.
fn saved_fluid() -> (Simulation<D2>, Checkpoint) {
    let b = Periodic::<D2>::cube(6.0).expect("box");
    let mut sim = fluid_builder(b).build().expect("build");
    sim.run(30).expect("run");
    let c = sim.to_checkpoint().expect("checkpoint");
    (sim, c)
}

/// The builder of [`saved_fluid`]'s run in box `b`.
fn fluid_builder(b: impl Into<SimBox<D2>>) -> SimulationBuilder<D2> {
    let b = b.into();
    SimulationBuilder::new(b, fluid(&b, 4.0, 9), paper_force(1.0)).threads(1)
}

fn incompatible<T: std::fmt::Debug>(r: dpd_core::Result<T>, what: &str) {
    match r {
        Err(DpdError::Incompatible { what: w, .. }) => {
            assert!(w.contains(what), "`{w}` does not name {what}")
        }
        other => panic!("expected Incompatible ({what}), got {other:?}"),
    }
}

/// The old restore took the types as parameters and refused a section of another type; now a
/// restart compares the saved setup with the simulation it continues in (or builds the saved
/// one from the file), and the first setting that differs is refused, named by its path in
/// the setup.
#[test]
fn another_dimension_box_integrator_body_type_or_species_count_is_refused_by_name() {
    let (_, c) = saved_fluid();
    incompatible(Simulation::<D3>::from_checkpoint(&c), "dimension");
    let b3 = Periodic::<D3>::cube(5.0).expect("box");
    let mut three = SimulationBuilder::new(b3, fluid(&b3, 3.0, 1), standard_force(25.0))
        .threads(1)
        .build()
        .expect("3D");
    incompatible(three.continue_from_checkpoint(&c), "dimension");
    let continued = |builder: SimulationBuilder<D2>| {
        let mut sim = builder.build().expect("build");
        sim.continue_from_checkpoint(&c)
    };
    let sheared = LeesEdwards::<D2>::steady(6.0, 0.1).expect("box");
    incompatible(continued(fluid_builder(sheared)), "setup.boundary");
    let periodic = Periodic::<D2>::cube(6.0).expect("box");
    incompatible(
        continued(fluid_builder(periodic).integrator(DpdVv::new())),
        "setup.integrator",
    );
    let (p, bodies) = SuspensionSpec {
        n_bodies: 2,
        min_distance: 2.0,
        placement: Placement::Random,
        seed: 9,
        ..SuspensionSpec::new(SiteLayout::square(0.25).expect("layout"))
    }
    .springs(&periodic)
    .expect("suspension");
    incompatible(
        continued(
            SimulationBuilder::new(periodic, p, paper_force(1.0))
                .bodies(bodies)
                .threads(1),
        ),
        "setup.bodies",
    );
    // two species where the saved run had one: the coefficients are another table (the old
    // restore named the species count; the setup names the coefficients that differ)
    let coefficients = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c");
    let two: Dpd<WeightSHalf, SpeciesTable> = Dpd::new(
        WeightSHalf,
        SpeciesTable::new(2, coefficients).expect("table"),
        1.0,
    )
    .expect("force");
    incompatible(
        continued(SimulationBuilder::new(periodic, fluid(&periodic, 4.0, 9), two).threads(1)),
        "setup.force.dpd.coefficients",
    );
    // another particle count
    incompatible(
        continued(
            SimulationBuilder::new(periodic, fluid(&periodic, 3.0, 9), paper_force(1.0)).threads(1),
        ),
        "setup.particles",
    );
    // and the right ones load, both ways
    continued(fluid_builder(periodic)).expect("continue");
    Simulation::<D2>::from_checkpoint(&c).expect("restore");
}

/// A restart of a checkpoint with another force parameter (`a`, the temperature, `sigma`, the
/// weight exponent `s`, the cutoff) is refused, naming the parameter by its path in the saved
/// setup.
#[test]
fn another_force_parameter_is_refused_by_name() {
    let periodic = Periodic::<D2>::cube(6.0).expect("box");
    let (_, c) = saved_fluid();
    let saved = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c");
    let with = |s: f64, rc: f64, coefficients: PairCoefficients| {
        let spec = DpdSpec {
            s,
            rc,
            coefficients: dpd_core::forces::CoefficientSpec::Uniform(coefficients),
        };
        let kernel = spec.kernel::<D2>().expect("kernel");
        let mut sim = SimulationBuilder::new(periodic, fluid(&periodic, 4.0, 9), kernel)
            .threads(1)
            .build()
            .expect("build");
        sim.continue_from_checkpoint(&c)
    };
    // the saved force, given by its parameters, continues
    with(0.5, 1.0, saved).expect("the same force");
    let named = |r: dpd_core::Result<()>, path: &str, expected: f64, found: f64| match r {
        Err(DpdError::Incompatible {
            what,
            expected: e,
            found: f,
            ..
        }) => {
            assert_eq!(what, path);
            assert_eq!(e.parse::<f64>().expect("a number"), expected, "{path}");
            assert_eq!(f.parse::<f64>().expect("a number"), found, "{path}");
            let message = DpdError::Incompatible {
                path: String::new(),
                what,
                expected: e,
                found: f,
            }
            .to_string();
            assert!(message.contains(path), "{message}");
        }
        other => panic!("{path}: expected Incompatible, got {other:?}"),
    };
    let a = PairCoefficients { a: 25.0, ..saved };
    named(
        with(0.5, 1.0, a),
        "setup.force.dpd.coefficients.uniform.a",
        25.0,
        18.75,
    );
    // another temperature at the same sigma: gamma = sigma^2 / (2 kBT)
    let hot = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.5).expect("c");
    named(
        with(0.5, 1.0, hot),
        "setup.force.dpd.coefficients.uniform.gamma",
        hot.gamma,
        saved.gamma,
    );
    let sigma = PairCoefficients {
        sigma: 3.5,
        ..saved
    };
    named(
        with(0.5, 1.0, sigma),
        "setup.force.dpd.coefficients.uniform.sigma",
        3.5,
        3.0,
    );
    named(with(2.0, 1.0, saved), "setup.force.dpd.s", 2.0, 0.5);
    named(with(0.5, 1.2, saved), "setup.force.dpd.rc", 1.2, 1.0);
    // through a file and an output plan, as a program restarts
    let dir = scratch("force-parameter");
    let path = dir.join("run.ckpt");
    std::fs::write(&path, c.to_bytes().expect("bytes")).expect("write");
    let plan = Outputs {
        restart: Some(path.clone()),
        ..Outputs::default()
    };
    let mut sim = SimulationBuilder::new(
        periodic,
        fluid(&periodic, 4.0, 9),
        DpdSpec {
            s: 0.5,
            rc: 1.0,
            coefficients: dpd_core::forces::CoefficientSpec::Uniform(a),
        }
        .kernel::<D2>()
        .expect("kernel"),
    )
    .threads(1)
    .build()
    .expect("build");
    match plan.prepare(&mut sim) {
        Err(DpdError::Incompatible { path: p, what, .. }) => {
            assert_eq!(p, path.display().to_string());
            assert_eq!(what, "setup.force.dpd.coefficients.uniform.a");
        }
        other => panic!("{other:?}"),
    }
    // nothing of the refused checkpoint was taken
    assert_eq!(sim.step_count(), 0);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn a_damaged_or_incomplete_checkpoint_returns_its_error() {
    let (_, c) = saved_fluid();
    let dir = scratch("damaged");
    let path = dir.join("cut.ckpt");
    let bytes = c.to_bytes().expect("bytes");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("write");
    let r = Simulation::<D2>::restore(&path);
    assert!(matches!(r, Err(DpdError::Truncated { .. })), "{r:?}");
    let mut flipped = bytes.clone();
    let k = flipped.len() - 40;
    flipped[k] ^= 0x10;
    std::fs::write(&path, &flipped).expect("write");
    let r = Simulation::<D2>::restore(&path);
    assert!(matches!(r, Err(DpdError::ChecksumMismatch { .. })), "{r:?}");
    let r = Simulation::<D2>::restore(dir.join("absent.ckpt"));
    assert!(matches!(r, Err(DpdError::Io { .. })), "{r:?}");
    let mut sim = fluid_builder(Periodic::<D2>::cube(6.0).expect("box"))
        .build()
        .expect("build");
    let r = sim.continue_from(&path);
    assert!(matches!(r, Err(DpdError::ChecksumMismatch { .. })), "{r:?}");
    std::fs::remove_dir_all(&dir).expect("clean");
    // every section a restart needs is required by name, both ways
    for missing in dpd_core::simulation::CHECKPOINT_SECTIONS {
        let mut partial = Checkpoint::new::<D2>();
        for s in c.sections().iter().filter(|s| s.name() != missing) {
            partial
                .put_section(s.name(), s.kind(), s.version(), s.data().to_vec())
                .expect("section");
        }
        match Simulation::<D2>::from_checkpoint(&partial) {
            Err(DpdError::MissingSection { section, .. }) => assert_eq!(section, missing),
            other => panic!("{missing}: expected MissingSection, got {other:?}"),
        }
        match sim.continue_from_checkpoint(&partial) {
            Err(DpdError::MissingSection { section, .. }) => assert_eq!(section, missing),
            other => panic!("{missing}: expected MissingSection, got {other:?}"),
        }
    }
}

#[test]
fn a_failed_or_killed_save_leaves_the_previous_checkpoint_loadable() {
    let (mut sim, _) = saved_fluid();
    let dir = scratch("interrupted");
    let path = dir.join("run.ckpt");
    sim.checkpoint(&path).expect("save");
    let saved = bytes(&sim);
    sim.run(20).expect("run");
    // a save that cannot create its temporary file fails before touching the previous one
    let tmp = dir.join("run.ckpt.tmp");
    std::fs::create_dir(&tmp).expect("block the temporary file");
    assert!(matches!(sim.checkpoint(&path), Err(DpdError::Io { .. })));
    std::fs::remove_dir(&tmp).expect("unblock");
    // a save killed half-way leaves a partial temporary file, never a partial checkpoint
    let newer = bytes(&sim);
    std::fs::write(&tmp, &newer[..newer.len() / 3]).expect("partial write");
    let back = Simulation::<D2>::restore(&path).expect("the previous file loads");
    assert_eq!(back.step_count(), 30);
    assert!(bytes(&back) == saved);
    // and the next save replaces both
    sim.checkpoint(&path).expect("save");
    assert!(
        Checkpoint::load(&path)
            .expect("load")
            .to_bytes()
            .expect("bytes")
            == newer
    );
    assert!(!tmp.exists());
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn the_output_plan_is_checked_and_names_what_is_wrong() {
    use dpd_core::io::run_path;
    let name_of = |o: &Outputs| match o.validate() {
        Err(DpdError::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    let dir = scratch("plan");
    let good = Outputs {
        trajectory: Some(dir.join("t.gsd")),
        log: Some(dir.join("log.csv")),
        checkpoint: Some(dir.join("run.ckpt")),
        ..Outputs::default()
    };
    good.validate().expect("good plan");
    let bad = [
        (
            Outputs {
                trajectory_every: 0,
                ..good.clone()
            },
            "trajectory_every",
        ),
        (
            Outputs {
                log_every: 0,
                ..good.clone()
            },
            "log_every",
        ),
        (
            Outputs {
                checkpoint_every: 0,
                ..good.clone()
            },
            "checkpoint_every",
        ),
        (
            Outputs {
                trajectory: Some(dir.join("t.dcd")),
                ..good.clone()
            },
            "trajectory",
        ),
        (
            Outputs {
                log: Some(dir.join("absent/log.csv")),
                ..good.clone()
            },
            "log",
        ),
        (
            Outputs {
                checkpoint: Some(dir.clone()),
                ..good.clone()
            },
            "checkpoint",
        ),
        (
            Outputs {
                restart: Some(dir.join("none.ckpt")),
                ..good.clone()
            },
            "restart",
        ),
    ];
    for (plan, name) in bad {
        assert_eq!(name_of(&plan), name);
        // attached to a simulation, the same plan is refused by the same name before any
        // work (the restart file is `prepare`'s)
        if name != "restart" {
            let mut sim = fluid_builder(Periodic::<D2>::cube(6.0).expect("box"))
                .build()
                .expect("build");
            match plan.prepare(&mut sim) {
                Err(DpdError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name}: {other:?}"),
            }
            assert!(sim.operation_names().is_empty(), "{name}");
        }
    }
    assert_eq!(
        run_path(&dir.join("x.gsd"), 3),
        dir.join("x.run3.gsd"),
        "a sweep's per-run name"
    );
    assert_eq!(good.for_run(2).checkpoint, Some(dir.join("run.run2.ckpt")));
    // the steps left after a restart (the old `remaining(step, phases)`): a run restarted at
    // step 150 of 100 + 300 has nothing of the first phase and 250 of the second left
    let (mut sim, _) = saved_fluid();
    sim.run(120).expect("run");
    assert_eq!(sim.step_count(), 150);
    sim.run_until(100).expect("nothing of the first phase");
    assert_eq!(sim.step_count(), 150);
    sim.run_until(400).expect("the rest of the second");
    assert_eq!(sim.step_count(), 400);
    sim.run_until(400).expect("nothing");
    assert_eq!(sim.step_count(), 400);
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// Every section but the operations' (whose writers hold their own file names, which differ
/// between the runs compared), as they are in the file.
fn state_sections(c: &Checkpoint) -> Vec<(String, Vec<u8>)> {
    c.sections()
        .iter()
        .filter(|s| s.name() != "operations")
        .map(|s| (s.name().to_string(), s.data().to_vec()))
        .collect()
}

fn saved_operations(c: &Checkpoint) -> Vec<SavedOperation> {
    c.get("operations").expect("operations")
}

#[test]
fn a_run_through_its_output_plan_writes_its_files_and_restarts_exactly() {
    use dpd_core::io::{GsdTrajectory, ThermoLog, read_xyz};
    let dir = scratch("through-plan");
    let b = LeesEdwards::<D2>::steady(8.0, 0.4).expect("box");
    let p = fluid(&b, 4.0, 5);
    let fresh = || SimulationBuilder::new(b, p.clone(), paper_force(1.0)).threads(1);
    let whole_plan = Outputs {
        trajectory: Some(dir.join("whole.gsd")),
        trajectory_every: 25,
        log: Some(dir.join("whole.csv")),
        log_every: 10,
        checkpoint: Some(dir.join("whole.ckpt")),
        checkpoint_every: 60,
        restart: None,
    };
    whole_plan.validate().expect("plan");
    let mut whole = fresh().build().expect("build");
    whole_plan.prepare(&mut whole).expect("plan");
    // two phases of a run: 50 steps, then to step 200
    whole.run_until(50).expect("run");
    whole.run_until(200).expect("run");
    let gsd = whole.find::<GsdTrajectory<D2>>("gsd").expect("trajectory");
    assert_eq!(gsd.n_frames(), 8);
    let log = whole.find::<ThermoLog>("thermo-log").expect("log");
    assert_eq!(log.rows(), 20);
    let gsd = GsdReader::open(dir.join("whole.gsd")).expect("gsd");
    assert_eq!(gsd.n_frames(), 8);
    let log = std::fs::read_to_string(dir.join("whole.csv")).expect("log");
    assert_eq!(log.lines().count(), 21, "a header and 20 rows");
    // the last checkpoint is the end of the run
    let saved = Checkpoint::load(dir.join("whole.ckpt")).expect("load");
    assert!(saved.to_bytes().expect("bytes") == bytes(&whole));
    // it holds the writers and the checkpointer, by name
    let names: Vec<String> = saved_operations(&saved)
        .into_iter()
        .map(|s| s.name)
        .collect();
    assert_eq!(names, ["gsd", "thermo-log", "checkpoint"]);

    // the same run stopped at step 120 (a checkpoint there), then continued through the plan
    let first_plan = Outputs {
        trajectory: Some(dir.join("first.xyz")),
        checkpoint: Some(dir.join("first.ckpt")),
        log: None,
        ..whole_plan.clone()
    };
    let mut first = fresh().build().expect("build");
    first_plan.prepare(&mut first).expect("plan");
    first.run(50).expect("run");
    first.run(70).expect("run");
    drop(first);
    assert_eq!(read_xyz(dir.join("first.xyz")).expect("xyz").len(), 4);
    let at_120 = Checkpoint::load(dir.join("first.ckpt")).expect("first");
    // the log measures the virial on the same steps as in the whole run, so the last
    // measured virial (a section of the checkpoint) is that of the same step
    let second_plan = Outputs {
        trajectory: None,
        log: Some(dir.join("second.csv")),
        checkpoint: Some(dir.join("second.ckpt")),
        restart: Some(dir.join("first.ckpt")),
        ..whole_plan.clone()
    };
    second_plan.validate().expect("plan");
    let mut second = fresh().threads(3).build().expect("build");
    second_plan.prepare(&mut second).expect("plan");
    assert_eq!(second.step_count(), 120);
    // the saved trajectory waits for a writer of its name; the checkpointer continues with its
    // saved interval, writing second.ckpt
    second
        .run_until(50)
        .expect("nothing left of the first phase");
    assert_eq!(second.step_count(), 120);
    second.run_until(200).expect("run");
    let log = std::fs::read_to_string(dir.join("second.csv")).expect("log");
    assert_eq!(log.lines().count(), 1 + 8, "rows from step 130 to 200");
    assert!(
        log.lines()
            .skip(1)
            .eq(std::fs::read_to_string(dir.join("whole.csv"))
                .expect("whole")
                .lines()
                .skip(13)),
        "the rows after the restart are the uninterrupted run's"
    );
    let uninterrupted = Checkpoint::load(dir.join("whole.ckpt")).expect("whole");
    let continued = second.to_checkpoint().expect("checkpoint");
    assert!(
        state_sections(&continued) == state_sections(&uninterrupted),
        "the continued run ends elsewhere"
    );
    assert!(state_sections(&continued) != state_sections(&at_120));
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// GSD frames of a file, as read back.
fn gsd_frames(path: &Path) -> Vec<GsdFrame> {
    let mut r = GsdReader::open(path).expect("gsd");
    (0..r.n_frames())
        .map(|f| r.read_frame(f).expect("frame"))
        .collect()
}

/// Point 4 of the output plan: a run killed after its checkpoint (frames and rows written
/// past it) and restarted from it writes the trajectory and the log of the uninterrupted
/// run, frame for frame and row for row: what the killed run wrote after the checkpoint is
/// dropped, the GSD image counts continue from the last frame kept.
#[test]
fn a_killed_run_restarted_from_its_checkpoint_continues_its_trajectory_and_log_exactly() {
    use dpd_core::io::read_xyz;
    let dir = scratch("killed-files");
    let b = LeesEdwards::<D2>::steady(8.0, 0.6).expect("box");
    let p = fluid(&b, 4.0, 9);
    let fresh = || SimulationBuilder::new(b, p.clone(), paper_force(1.0)).threads(1);
    for ext in ["gsd", "xyz"] {
        let plan = |name: &str| Outputs {
            trajectory: Some(dir.join(format!("{name}.{ext}"))),
            trajectory_every: 20,
            log: Some(dir.join(format!("{name}.{ext}.csv"))),
            log_every: 10,
            checkpoint: Some(dir.join(format!("{name}.{ext}.ckpt"))),
            checkpoint_every: 50,
            restart: None,
        };
        // 250 steps through
        let whole = plan("whole");
        let mut sim = fresh().build().expect("build");
        whole.prepare(&mut sim).expect("plan");
        sim.run(250).expect("run");
        drop(sim);
        // 100 steps with their checkpoints, then 35 more steps written but not checkpointed
        // (the checkpoint at step 100 is the last one when the run is killed)
        let killed = plan("killed");
        let mut sim = fresh().build().expect("build");
        killed.prepare(&mut sim).expect("plan");
        sim.run(100).expect("run");
        let kill_ckpt = dir.join(format!("kill.{ext}.ckpt"));
        std::fs::copy(killed.checkpoint.as_ref().expect("ckpt"), &kill_ckpt).expect("copy");
        sim.run(35).expect("run past the checkpoint");
        drop(sim);
        let log = |name: &str| {
            std::fs::read_to_string(dir.join(format!("{name}.{ext}.csv"))).expect("log")
        };
        assert_eq!(log("killed").lines().count(), 1 + 13, "rows up to step 130");
        // continued from the checkpoint of step 100
        let again = Outputs {
            restart: Some(kill_ckpt),
            ..killed.clone()
        };
        again.validate().expect("plan");
        let mut sim = fresh().threads(2).build().expect("build");
        again.prepare(&mut sim).expect("plan");
        assert_eq!(sim.step_count(), 100);
        // the files are continued when the run starts: after its first step the frames after
        // step 100 are gone
        sim.run(1).expect("step");
        let traj = dir.join(format!("killed.{ext}"));
        let kept = if ext == "gsd" {
            gsd_frames(&traj).len()
        } else {
            read_xyz(&traj).expect("xyz").len()
        };
        assert_eq!(kept, 5, "{ext}: the frames after step 100 are dropped");
        assert_eq!(
            log("killed").lines().count(),
            1 + 10,
            "{ext}: the rows after step 100 are dropped"
        );
        sim.run_until(250).expect("run");
        let end = sim.to_checkpoint().expect("checkpoint");
        drop(sim);
        assert_eq!(log("killed"), log("whole"), "{ext}: the log");
        let (w, k) = (
            dir.join(format!("whole.{ext}")),
            dir.join(format!("killed.{ext}")),
        );
        if ext == "gsd" {
            let (fw, fk) = (gsd_frames(&w), gsd_frames(&k));
            assert_eq!(fw.len(), 12, "frames every 20 steps up to 240");
            assert!(
                fw.iter().any(|f| f.image.iter().any(|i| i != &[0, 0, 0])),
                "some particle crossed a face: the image counts are tested"
            );
            for (a, b) in fw.iter().zip(&fk) {
                assert!(a == b, "gsd frame of step {} differs", a.step);
            }
            assert_eq!(fw.len(), fk.len());
        }
        if ext == "xyz" {
            let (a, b) = (std::fs::read(&w).expect("w"), std::fs::read(&k).expect("k"));
            assert!(a == b, "the XYZ files differ");
        }
        let (a, b) = (
            Checkpoint::load(dir.join(format!("whole.{ext}.ckpt"))).expect("whole"),
            Checkpoint::load(dir.join(format!("killed.{ext}.ckpt"))).expect("continued"),
        );
        assert!(
            state_sections(&a) == state_sections(&b),
            "{ext}: the continued run ends elsewhere"
        );
        assert!(b.to_bytes().expect("bytes") == end.to_bytes().expect("bytes"));
        // and its operations are the killed run's, continued
        let kinds = |c: &Checkpoint| -> Vec<(String, String)> {
            saved_operations(c)
                .into_iter()
                .map(|s| (s.name, s.kind))
                .collect()
        };
        assert_eq!(kinds(&a), kinds(&b));
    }
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// A scene of two runs (phi 0 and 0.1, sheared spring colloids), killed mid-way through the
/// production of its second run (a checkpoint with the sampler's series at step 1,500, frames
/// and rows written up to 2,000), restarted from its checkpoints: the first run comes back
/// from its last checkpoint without stepping, the second continues, and the report, every
/// trajectory frame, every log row and the final checkpoints' states are those of the
/// uninterrupted scene. A restart with another seed is refused by name.
#[test]
fn a_scene_killed_mid_run_and_restarted_reports_the_uninterrupted_numbers() {
    use dpd_core::io::run_path;
    use dpd_core::scene::{BodiesSpec, BoundarySpec, ProgressFn, RunEvent, RunSpec, Scene};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};
    let dir = scratch("scene-killed");
    let scene = Scene {
        box_length: 8.0,
        threads: Some(1),
        boundary: BoundarySpec {
            kind: "lees-edwards".parse().expect("kind"),
            shear_rate: 0.2,
        },
        bodies: Some(BodiesSpec {
            fractions: vec![0.0, 0.1],
            radius: Some(0.38),
            ..BodiesSpec::default()
        }),
        run: RunSpec {
            steps: 2800,
            equilibrate: 200,
            sample_every: 10,
            blocks: 5,
            profile_bins: 8,
        },
        ..Scene::default()
    };
    let plan = |name: &str| Outputs {
        trajectory: Some(dir.join(format!("{name}.gsd"))),
        trajectory_every: 250,
        log: Some(dir.join(format!("{name}.csv"))),
        log_every: 100,
        checkpoint: Some(dir.join(format!("{name}.ckpt"))),
        checkpoint_every: 1500,
        restart: None,
    };
    let quiet: ProgressFn = Arc::new(|_| {});
    let whole = scene.run_with(&plan("whole"), &quiet).expect("whole");
    // the kill: a panic out of the progress callback once 5,000 steps are done (the first
    // run's 3,000 and 2,000 of the second; its last checkpoint is that of step 1,500)
    let killed = plan("killed");
    let done = Arc::new(AtomicU64::new(0));
    let seen = done.clone();
    let kill: ProgressFn = Arc::new(move |e| {
        if let RunEvent::Steps(n) = e
            && seen.fetch_add(n, Ordering::Relaxed) + n == 5000
        {
            panic!("killed");
        }
    });
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        scene.run_with(&killed, &kill)
    }));
    assert!(outcome.is_err(), "the run was not killed");
    assert_eq!(done.load(Ordering::Relaxed), 5000);
    let saved = Checkpoint::load(run_path(killed.checkpoint.as_ref().expect("c"), 1))
        .expect("checkpoint of the second run");
    let run: Vec<SavedOperation> = saved_operations(&saved);
    assert!(
        run.iter()
            .any(|s| s.name == "rheology" && s.kind == "rheology"),
        "the sampler is saved"
    );
    let again = Outputs {
        restart: killed.checkpoint.clone(),
        ..killed.clone()
    };
    let told = Arc::new(AtomicU64::new(0));
    let count = told.clone();
    let counting: ProgressFn = Arc::new(move |e| {
        if let RunEvent::Steps(n) = e {
            count.fetch_add(n, Ordering::Relaxed);
        }
    });
    let continued = scene.run_with(&again, &counting).expect("continued");
    assert_eq!(
        told.load(Ordering::Relaxed),
        6000,
        "the restored steps are told too"
    );
    assert!(whole.runs[1].viscosity.is_some());
    assert_eq!(continued.to_json(), whole.to_json(), "the reports differ");
    assert_eq!(continued, whole);
    for k in 0..2 {
        let w = run_path(&dir.join("whole.gsd"), k);
        let c = run_path(&dir.join("killed.gsd"), k);
        assert!(
            gsd_frames(&w) == gsd_frames(&c),
            "run {k}: trajectories differ"
        );
        assert_eq!(gsd_frames(&w).len(), 12);
        let read = |p: PathBuf| std::fs::read(p).expect("file");
        let csv = |name: &str| read(run_path(&dir.join(format!("{name}.csv")), k));
        assert!(
            csv("whole") == csv("killed"),
            "run {k}: the csv files differ"
        );
        let ckpt = |name: &str| {
            Checkpoint::load(run_path(&dir.join(format!("{name}.ckpt")), k)).expect("ckpt")
        };
        assert!(
            state_sections(&ckpt("whole")) == state_sections(&ckpt("killed")),
            "run {k}: the checkpoints' states differ"
        );
    }
    // the same checkpoints continued by a scene of another seed: refused, naming it
    let other = Scene { seed: 2, ..scene };
    let err = other.run_with(&again, &quiet).expect_err("another seed");
    match &err {
        DpdError::Incompatible {
            expected, found, ..
        } => {
            assert!(expected.contains("seed") && found.contains("seed"), "{err}")
        }
        e => panic!("expected Incompatible, got {e}"),
    }
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// A loop that is not a `Simulation`'s (a distributed run's rank 0 drives the operations with
/// a snapshot of the gathered state; the old `Writers::output_due`, `write_due` and
/// `save_checkpoint`): the operations driven by hand, on the steps their triggers name, write
/// the frames and rows that the same operations write on a simulation's loop, byte for byte,
/// and a checkpoint written by hand holds the same state.
#[test]
fn operations_driven_by_hand_write_the_files_of_the_simulations_loop() {
    use dpd_core::io::{Checkpointer, DEFAULT_THERMO_COLUMNS, GsdTrajectory, ThermoLog};
    use dpd_core::simulation::Flow;
    let dir = scratch("by-hand");
    let b = LeesEdwards::<D2>::steady(8.0, 0.6).expect("box");
    let p = fluid(&b, 4.0, 13);
    let fresh = || {
        SimulationBuilder::new(b, p.clone(), paper_force(1.0))
            .threads(1)
            .build()
            .expect("build")
    };
    let plan = |name: &str| Outputs {
        trajectory: Some(dir.join(format!("{name}.gsd"))),
        trajectory_every: 20,
        log: Some(dir.join(format!("{name}.csv"))),
        log_every: 10,
        checkpoint: Some(dir.join(format!("{name}.ckpt"))),
        checkpoint_every: 1000,
        restart: None,
    };
    let mut sim = fresh();
    plan("observed").prepare(&mut sim).expect("plan");
    sim.run(120).expect("run");
    let observed = sim.to_checkpoint().expect("checkpoint");
    drop(sim);
    // the same operations, held and driven by this loop
    let mut sim = fresh();
    let path = |ext: &str| dir.join(format!("by-hand.{ext}"));
    let mut gsd = GsdTrajectory::<D2>::new(path("gsd"), 20).expect("gsd");
    let mut log = ThermoLog::new(path("csv"), DEFAULT_THERMO_COLUMNS, 10).expect("log");
    let mut ckpt = Checkpointer::new(path("ckpt"), 1000).expect("checkpointer");
    {
        let s = sim.snapshot();
        Operation::<D2>::start(&mut gsd, &s).expect("start");
        Operation::<D2>::start(&mut log, &s).expect("start");
        Operation::<D2>::start(&mut ckpt, &s).expect("start");
    }
    let (tg, tl, tc) = (
        Operation::<D2>::trigger(&gsd),
        Operation::<D2>::trigger(&log),
        Operation::<D2>::trigger(&ckpt),
    );
    let mut due_steps = 0;
    for next in 1..=120u64 {
        let last = next == 120;
        let (g, l) = (tg.due(next), tl.due(next));
        let c = tc.due(next) || (last && tc.at_end);
        if g || l {
            due_steps += 1;
            sim.step_measured().expect("step");
        } else {
            sim.step().expect("step");
        }
        let s = sim.snapshot();
        if g {
            assert_eq!(gsd.act(&s).expect("frame"), Flow::Continue);
        }
        if l {
            assert_eq!(log.act(&s).expect("row"), Flow::Continue);
        }
        if c {
            let Flow::Checkpoint(to) = Operation::<D2>::act(&mut ckpt, &s).expect("ckpt") else {
                panic!("the checkpointer asks for a checkpoint");
            };
            Operation::<D2>::flush(&mut gsd).expect("flush");
            Operation::<D2>::flush(&mut log).expect("flush");
            assert_eq!(to, path("ckpt"));
            sim.checkpoint(&to).expect("save");
        }
    }
    assert_eq!(due_steps, 12, "a row every 10 steps, a frame every 20");
    drop((gsd, log));
    for ext in ["gsd", "csv"] {
        let read = |name: &str| std::fs::read(dir.join(format!("{name}.{ext}"))).expect("file");
        assert!(
            read("observed") == read("by-hand"),
            "the {ext} files differ"
        );
    }
    let by_hand = Checkpoint::load(path("ckpt")).expect("by hand");
    assert!(state_sections(&by_hand) == state_sections(&observed));
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// Whose file a restarted writer writes: [`Simulation::continue_from`] gives each operation
/// the program attached its saved state (interval, labels, columns, the step to continue
/// after), but the writer keeps the path the program gave it, and so does one attached later
/// under a saved name; [`Simulation::restore`], which re-creates the operations from the
/// file alone, writes the files the checkpoint names. The files of the other run are not
/// touched.
#[test]
fn continue_from_keeps_the_programs_paths_and_restore_the_saved_ones() {
    use dpd_core::io::{Checkpointer, DEFAULT_THERMO_COLUMNS, GsdTrajectory, ThermoLog, XyzWriter};
    let dir = scratch("whose-paths");
    let b = LeesEdwards::<D2>::steady(8.0, 0.6).expect("box");
    let p = fluid(&b, 4.0, 17);
    let fresh = || {
        SimulationBuilder::new(b, p.clone(), paper_force(1.0))
            .threads(1)
            .build()
            .expect("build")
    };
    let file = |run: &str, ext: &str| dir.join(format!("{run}.{ext}"));
    let read = |run: &str, ext: &str| std::fs::read(file(run, ext)).expect("file");
    // the writers of run `run`, a frame every 20 steps, a row every 10, checkpoints every 50
    let attach = |sim: &mut Simulation<D2>, run: &str, every: u64| {
        sim.add(GsdTrajectory::<D2>::new(file(run, "gsd"), every).expect("gsd"));
        sim.add(XyzWriter::<D2>::new(file(run, "xyz"), every).expect("xyz"));
        sim.add(ThermoLog::new(file(run, "csv"), DEFAULT_THERMO_COLUMNS, every / 2).expect("log"));
        sim.add(Checkpointer::new(file(run, "ckpt"), 5 * every / 2).expect("checkpointer"));
    };
    let paths = |sim: &Simulation<D2>| {
        let gsd = sim
            .find::<GsdTrajectory<D2>>("gsd")
            .expect("gsd")
            .path()
            .to_path_buf();
        let xyz = sim
            .find::<XyzWriter<D2>>("xyz")
            .map(|x| x.path().to_path_buf());
        let log = sim
            .find::<ThermoLog>("thermo-log")
            .expect("log")
            .path()
            .map(Path::to_path_buf);
        let ckpt = sim
            .find::<Checkpointer>("checkpoint")
            .expect("checkpointer");
        (gsd, xyz, log, ckpt.path().to_path_buf())
    };
    let mut a = fresh();
    attach(&mut a, "a", 20);
    a.run(100).expect("run");
    drop(a);
    let exts = ["gsd", "xyz", "csv", "ckpt"];
    let a_files: Vec<Vec<u8>> = exts.iter().map(|e| read("a", e)).collect();
    let saved = Checkpoint::load(file("a", "ckpt")).expect("the checkpoint of step 100");

    // continued by a program whose writers name other files (and another interval, which the
    // saved state replaces)
    let mut b = fresh();
    attach(&mut b, "b", 40);
    b.continue_from(file("a", "ckpt")).expect("continue");
    assert_eq!(b.step_count(), 100);
    let own = (
        file("b", "gsd"),
        Some(file("b", "xyz")),
        Some(file("b", "csv")),
        file("b", "ckpt"),
    );
    assert_eq!(
        paths(&b),
        own,
        "the program's writers keep the program's files"
    );
    b.run(50).expect("run");
    assert_eq!(paths(&b), own);
    let after_b: Vec<Vec<u8>> = exts.iter().map(|e| read("a", e)).collect();
    assert!(after_b == a_files, "the files of run a are not touched");
    // the saved intervals: a frame at steps 120 and 140, rows every 10 steps from 110
    assert_eq!(
        GsdReader::open(file("b", "gsd")).expect("gsd").n_frames(),
        2
    );
    let steps: Vec<String> = dpd_core::io::read_xyz(file("b", "xyz"))
        .expect("xyz")
        .iter()
        .map(|f| f.info["Step"].clone())
        .collect();
    assert_eq!(steps, ["120", "140"]);
    let log = String::from_utf8(read("b", "csv")).expect("log");
    assert_eq!(
        log.lines().count(),
        1 + 5,
        "a header and the rows of steps 110 to 150"
    );
    // the checkpoint at the end of the run is written where the program said, and names the
    // program's files
    let at_150 = Checkpoint::load(file("b", "ckpt")).expect("b's checkpoint");
    let again = Simulation::<D2>::from_checkpoint(&at_150).expect("restore");
    assert_eq!(again.step_count(), 150);
    assert_eq!(paths(&again), own);

    // a saved state that waits for a writer of its name: one attached later keeps its file
    let mut c = fresh();
    c.add(GsdTrajectory::<D2>::new(file("c", "gsd"), 20).expect("gsd"));
    c.add(ThermoLog::new(file("c", "csv"), DEFAULT_THERMO_COLUMNS, 10).expect("log"));
    c.add(Checkpointer::new(file("c", "ckpt"), 50).expect("checkpointer"));
    c.continue_from_checkpoint(&saved).expect("continue");
    assert_eq!(paths(&c).1, None, "the saved XYZ writer waits");
    let xyz = XyzWriter::<D2>::new(file("c", "xyz"), 20).expect("xyz");
    c.attach("xyz", dpd_core::simulation::Trigger::every(20), xyz)
        .expect("attach");
    assert_eq!(paths(&c).1, Some(file("c", "xyz")));

    // restored from the file alone: the writers of the saved run, on its files
    let mut restored = Simulation::<D2>::restore(file("a", "ckpt")).expect("restore");
    let theirs = (
        file("a", "gsd"),
        Some(file("a", "xyz")),
        Some(file("a", "csv")),
        file("a", "ckpt"),
    );
    assert_eq!(paths(&restored), theirs, "a restore writes the saved files");
    let b_files: Vec<Vec<u8>> = exts.iter().map(|e| read("b", e)).collect();
    restored.run(50).expect("run");
    assert_eq!(paths(&restored), theirs);
    assert_eq!(
        GsdReader::open(file("a", "gsd")).expect("gsd").n_frames(),
        7
    );
    let after: Vec<Vec<u8>> = exts.iter().map(|e| read("b", e)).collect();
    assert!(after == b_files, "the files of run b are not touched");
    std::fs::remove_dir_all(&dir).expect("clean");
}
