//! Restarts through `Simulation::checkpoint` and `SimulationBuilder::restore` are exact: a run
//! of N steps, saved to a file, restored (on another thread count) and run N more steps ends
//! bit for bit where 2N uninterrupted steps end, with the same stress measured on every
//! measured step on the way. Every integrator, periodic and Lees-Edwards boxes, spring and
//! frozen colloids, 2D and 3D. The checkpoint is taken between two neighbour-list builds
//! (where restarting from the current positions would depart, `tests/io_state.rs`), and the
//! restored run rebuilds its list at least once before the end.
//!
//! A checkpoint of another dimension, box, integrator, body type or species count is refused
//! by name; a damaged or incomplete file returns its error; a failed or killed save leaves the
//! previous file loadable.

mod common;

use common::{paper_force, standard_force};
use dpd_core::bodies::{BodyHooks, Placement, SiteLayout, SitePolicy, SpringColloids};
use dpd_core::compose::AnyIntegrator;
use dpd_core::io::{Checkpoint, Persist};
use dpd_core::prelude::*;
use std::path::PathBuf;

fn scratch(label: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpd-restart-{}-{label}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    dir
}

/// Step `steps` times, measuring every 10th step (by the step count, so a restarted run
/// measures on the same steps), and return what was measured as bit patterns: the pressure
/// tensor, the pair energy and the bodies' temperatures.
fn run<D, B, F, I, C>(sim: &mut Simulation<D, B, F, I, C>, steps: u64) -> Vec<u64>
where
    D: Dim,
    B: Boundary<D>,
    F: PairForce<D>,
    I: Integrator<D>,
    C: BodyHooks<D>,
{
    let mut trace = Vec::new();
    for _ in 0..steps {
        if (sim.step_count() + 1).is_multiple_of(10) {
            let energy = sim.step_measured().expect("step").energy;
            let p = pressure_tensor(sim.particles(), sim.boundary(), sim.pair_measure());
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
fn at_a_build<D, B, F, I, C>(sim: &Simulation<D, B, F, I, C>) -> bool
where
    D: Dim,
    B: Boundary<D>,
    F: PairForce<D>,
    I: Integrator<D>,
    C: BodyHooks<D>,
{
    let state = sim.interactions().list().state().expect("built");
    state.reference.as_slice() == sim.particles().positions()
}

/// N steps, a checkpoint, a restore on `after` threads and N more steps against 2N
/// uninterrupted steps on `before` threads.
fn restart_is_exact<D, B, F, I, C>(
    label: &str,
    builder: SimulationBuilder<D, B, F, I, C>,
    force: F,
    steps: u64,
    (before, after): (usize, usize),
) where
    D: Dim,
    B: Boundary<D> + Persist + Clone,
    F: PairForce<D> + Clone,
    I: Integrator<D> + Persist + Clone,
    C: BodyHooks<D> + Persist + Clone,
{
    // the uninterrupted run; the checkpoint step is moved on until it lies between builds
    let mut whole = builder.clone().threads(before).build().expect("build");
    run(&mut whole, steps);
    let mut n = steps;
    while at_a_build(&whole) {
        run(&mut whole, 1);
        n += 1;
    }
    let at_n = whole.to_checkpoint().expect("checkpoint").to_bytes();
    let builds_at_n = whole.interactions().list().builds();
    let second_half = run(&mut whole, steps);
    let end = whole.to_checkpoint().expect("checkpoint").to_bytes();
    assert!(end != at_n, "{label}: the run did not move");
    assert!(
        whole.interactions().list().builds() > builds_at_n,
        "{label}: no list build after the restart point"
    );

    // the interrupted run: N steps, a file, a new process's worth of state
    let mut first = builder.threads(before).build().expect("build");
    run(&mut first, n);
    let dir = scratch(label);
    let path = dir.join("run.ckpt");
    first.checkpoint(&path).expect("save");
    drop(first);
    let mut restored = SimulationBuilder::<D, B, F, I, C>::restore_file(&path, force)
        .expect("restore")
        .threads(after)
        .build()
        .expect("build restored");
    std::fs::remove_dir_all(&dir).expect("clean");
    assert_eq!(restored.threads().count(), after, "{label}");
    assert_eq!(restored.step_count(), n, "{label}");
    assert!(
        restored.to_checkpoint().expect("checkpoint").to_bytes() == at_n,
        "{label}: the restored state is not the saved one"
    );
    let continued = run(&mut restored, steps);
    assert!(!second_half.is_empty(), "{label}");
    assert!(
        continued == second_half,
        "{label}: the measured stress departs after the restart"
    );
    assert!(
        restored.to_checkpoint().expect("checkpoint").to_bytes() == end,
        "{label}: the restored run ends elsewhere"
    );
}

/// `restart_is_exact` for velocity Verlet, Groot-Warren 0.65, DPD-VV and Shardlow on the
/// scene `$make` builds.
macro_rules! every_integrator {
    ($label:expr, $steps:expr, $force:expr, $threads:expr, $make:expr) => {{
        let label = $label;
        restart_is_exact(
            &format!("{label}, velocity Verlet"),
            $make().integrator(GrootWarren::velocity_verlet()),
            $force,
            $steps,
            $threads,
        );
        restart_is_exact(
            &format!("{label}, Groot-Warren 0.65"),
            $make().integrator(GrootWarren::new(0.65).expect("lambda")),
            $force,
            $steps,
            $threads,
        );
        restart_is_exact(
            &format!("{label}, DPD-VV"),
            $make().integrator(DpdVv::new()),
            $force,
            $steps,
            $threads,
        );
        restart_is_exact(
            &format!("{label}, Shardlow"),
            $make().integrator(Shardlow::new()),
            $force,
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
    every_integrator!("2D periodic", 80, paper_force(1.0), (1, 3), || {
        SimulationBuilder::new(periodic, p.clone(), paper_force(1.0)).seed(3)
    });
    let sheared = LeesEdwards::<D2>::steady(8.0, 0.5).expect("box");
    let p = fluid(&sheared, 4.0, 2);
    // a fixed skin here, the automatic one above
    every_integrator!("2D Lees-Edwards", 80, paper_force(1.0), (2, 1), || {
        SimulationBuilder::new(sheared, p.clone(), paper_force(1.0))
            .seed(4)
            .skin(0.3)
    });
}

#[test]
fn fluid_3d_periodic_and_oscillatory_shear() {
    let periodic = Periodic::<D3>::cube(5.0).expect("box");
    let p = fluid(&periodic, 3.0, 3);
    every_integrator!("3D periodic", 60, standard_force(25.0), (1, 3), || {
        SimulationBuilder::new(periodic, p.clone(), standard_force(25.0)).dt(0.02)
    });
    let protocol = ShearProtocol::Oscillatory {
        strain_amplitude: 0.5,
        angular_frequency: 2.0,
    };
    let sheared = LeesEdwards::<D3>::new(glam::DVec3::splat(5.0), protocol).expect("box");
    let p = fluid(&sheared, 3.0, 4);
    every_integrator!("3D Lees-Edwards", 60, standard_force(25.0), (3, 1), || {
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
    every_integrator!("2D spring colloids", 80, force, (1, 3), || {
        SimulationBuilder::new(b, p.clone(), force).bodies(bodies.clone())
    });
    restart_is_exact(
        "2D spring colloids, tether split over Shardlow",
        SimulationBuilder::new(b, p.clone(), force)
            .bodies(bodies.clone())
            .integrator(TetherSplit::new(Shardlow::new(), 4).expect("split")),
        force,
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
        force,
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
        force,
        80,
        (1, 3),
    );
}

#[test]
fn frozen_colloids_2d_periodic_and_sheared() {
    let force = paper_force(1.0);
    let periodic = Periodic::<D2>::cube(10.0).expect("box");
    let (p, bodies) = suspension_2d().frozen(&periodic).expect("suspension");
    every_integrator!("2D frozen colloids", 80, force, (1, 3), || {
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
        force,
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
        force,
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
        force,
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
        let kind: dpd_core::compose::IntegratorKind = name.parse().expect("kind");
        let integrator: AnyIntegrator = kind.build(3000.0, 1.0, 0.01).expect("integrator");
        restart_is_exact(
            name,
            SimulationBuilder::new(b, p.clone(), force)
                .bodies(bodies.clone())
                .integrator(integrator),
            force,
            60,
            (1, 3),
        );
    }
}

/// A 2D periodic fluid with velocity Verlet, 30 steps in.
fn saved_fluid() -> (
    FluidSimulation<D2, Periodic<D2>, common::PaperForce>,
    Checkpoint,
) {
    let b = Periodic::<D2>::cube(6.0).expect("box");
    let mut sim = SimulationBuilder::new(b, fluid(&b, 4.0, 9), paper_force(1.0))
        .threads(1)
        .build()
        .expect("build");
    sim.run(30, &mut []).expect("run");
    let c = sim.to_checkpoint().expect("checkpoint");
    (sim, c)
}

fn incompatible<T: std::fmt::Debug>(r: dpd_core::Result<T>, what: &str) {
    match r {
        Err(DpdError::Incompatible { what: w, .. }) => {
            assert!(w.contains(what), "`{w}` does not name {what}")
        }
        other => panic!("expected Incompatible ({what}), got {other:?}"),
    }
}

#[test]
fn another_dimension_box_integrator_body_type_or_species_count_is_refused_by_name() {
    let (_, c) = saved_fluid();
    let dims = SimulationBuilder::<D3, Periodic<D3>, _, GrootWarren, NoBodies>::restore(
        &c,
        standard_force(25.0),
    );
    incompatible(dims, "dimension");
    let sheared = SimulationBuilder::<D2, LeesEdwards<D2>, _, GrootWarren, NoBodies>::restore(
        &c,
        paper_force(1.0),
    );
    incompatible(sheared, "boundary");
    let integrator =
        SimulationBuilder::<D2, Periodic<D2>, _, DpdVv, NoBodies>::restore(&c, paper_force(1.0));
    incompatible(integrator, "integrator");
    let bodies = SimulationBuilder::<D2, Periodic<D2>, _, GrootWarren, SpringColloids<D2>>::restore(
        &c,
        paper_force(1.0),
    );
    incompatible(bodies, "bodies");
    let coefficients = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c");
    let two: Dpd<WeightSHalf, SpeciesTable> = Dpd::new(
        WeightSHalf,
        SpeciesTable::new(2, coefficients).expect("table"),
        1.0,
    )
    .expect("force");
    let species = SimulationBuilder::<D2, Periodic<D2>, _, GrootWarren, NoBodies>::restore(&c, two);
    incompatible(species, "species");
    // the right types load
    SimulationBuilder::<D2, Periodic<D2>, _, GrootWarren, NoBodies>::restore(&c, paper_force(1.0))
        .expect("restore")
        .build()
        .expect("build");
}

#[test]
fn a_damaged_or_incomplete_checkpoint_returns_its_error() {
    let (_, c) = saved_fluid();
    let dir = scratch("damaged");
    let path = dir.join("cut.ckpt");
    let bytes = c.to_bytes();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("write");
    type Fluid = SimulationBuilder<D2, Periodic<D2>, common::PaperForce, GrootWarren, NoBodies>;
    let r = Fluid::restore_file(&path, paper_force(1.0));
    assert!(matches!(r, Err(DpdError::Truncated { .. })), "{r:?}");
    let mut flipped = bytes.clone();
    let k = flipped.len() - 40;
    flipped[k] ^= 0x10;
    std::fs::write(&path, &flipped).expect("write");
    let r = Fluid::restore_file(&path, paper_force(1.0));
    assert!(matches!(r, Err(DpdError::ChecksumMismatch { .. })), "{r:?}");
    let r = Fluid::restore_file(dir.join("absent.ckpt"), paper_force(1.0));
    assert!(matches!(r, Err(DpdError::Io { .. })), "{r:?}");
    std::fs::remove_dir_all(&dir).expect("clean");
    // every section a restart needs is required by name
    for missing in dpd_core::simulation::CHECKPOINT_SECTIONS {
        let mut partial = Checkpoint::new::<D2>();
        for s in c.sections().iter().filter(|s| s.name() != missing) {
            partial
                .put_section(s.name(), s.kind(), s.version(), s.data().to_vec())
                .expect("section");
        }
        match Fluid::restore(&partial, paper_force(1.0)) {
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
    let saved = sim.to_checkpoint().expect("checkpoint").to_bytes();
    sim.run(20, &mut []).expect("run");
    // a save that cannot create its temporary file fails before touching the previous one
    let tmp = dir.join("run.ckpt.tmp");
    std::fs::create_dir(&tmp).expect("block the temporary file");
    assert!(matches!(sim.checkpoint(&path), Err(DpdError::Io { .. })));
    std::fs::remove_dir(&tmp).expect("unblock");
    // a save killed half-way leaves a partial temporary file, never a partial checkpoint
    let newer = sim.to_checkpoint().expect("checkpoint").to_bytes();
    std::fs::write(&tmp, &newer[..newer.len() / 3]).expect("partial write");
    type Fluid = SimulationBuilder<D2, Periodic<D2>, common::PaperForce, GrootWarren, NoBodies>;
    let back = Fluid::restore_file(&path, paper_force(1.0))
        .expect("the previous file loads")
        .build()
        .expect("build");
    assert_eq!(back.step_count(), 30);
    assert!(back.to_checkpoint().expect("checkpoint").to_bytes() == saved);
    // and the next save replaces both
    sim.checkpoint(&path).expect("save");
    assert!(Checkpoint::load(&path).expect("load").to_bytes() == newer);
    assert!(!tmp.exists());
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn the_output_plan_is_checked_and_names_what_is_wrong() {
    use dpd_core::io::{remaining, run_path, Outputs};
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
    }
    assert_eq!(
        run_path(&dir.join("x.gsd"), 3),
        dir.join("x.run3.gsd"),
        "a sweep's per-run name"
    );
    assert_eq!(good.for_run(2).checkpoint, Some(dir.join("run.run2.ckpt")));
    // after a restart at step 150 of 100 + 300: nothing of the first phase, 250 of the second
    assert_eq!(remaining(150, [100, 300]), [0, 250]);
    assert_eq!(remaining(40, [100, 300]), [60, 300]);
    assert_eq!(remaining(500, [100, 300]), [0, 0]);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn a_run_through_its_output_plan_writes_its_files_and_restarts_exactly() {
    use dpd_core::io::{read_xyz, remaining, run_with_outputs, GsdReader, Labels, Outputs};
    let dir = scratch("through-plan");
    let b = LeesEdwards::<D2>::steady(8.0, 0.4).expect("box");
    let p = fluid(&b, 4.0, 5);
    let labels = || Labels::by_species(&p, &["fluid"]).expect("labels");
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
    let mut whole = whole_plan
        .builder(fresh(), paper_force(1.0))
        .expect("builder")
        .build()
        .expect("build");
    let mut files = whole_plan.open::<D2>(labels()).expect("open");
    let [a, b2] = remaining(whole.step_count(), [50, 150]);
    run_with_outputs(&mut whole, a, &mut [], &mut files).expect("run");
    run_with_outputs(&mut whole, b2, &mut [], &mut files).expect("run");
    assert_eq!(files.frames(), 8);
    assert_eq!(files.log_rows(), 20);
    drop(files);
    let gsd = GsdReader::open(dir.join("whole.gsd")).expect("gsd");
    assert_eq!(gsd.n_frames(), 8);
    let log = std::fs::read_to_string(dir.join("whole.csv")).expect("log");
    assert_eq!(log.lines().count(), 21, "a header and 20 rows");
    // the last checkpoint is the end of the run
    let saved = Checkpoint::load(dir.join("whole.ckpt")).expect("load");
    assert!(saved.to_bytes() == whole.to_checkpoint().expect("checkpoint").to_bytes());

    // the same run stopped at step 120 (a checkpoint there), then continued through the plan
    let first_plan = Outputs {
        trajectory: Some(dir.join("first.xyz")),
        checkpoint: Some(dir.join("first.ckpt")),
        log: None,
        ..whole_plan.clone()
    };
    let mut first = first_plan
        .builder(fresh(), paper_force(1.0))
        .expect("builder")
        .build()
        .expect("build");
    let mut files = first_plan.open::<D2>(labels()).expect("open");
    run_with_outputs(&mut first, 50, &mut [], &mut files).expect("run");
    run_with_outputs(&mut first, 70, &mut [], &mut files).expect("run");
    drop(files);
    drop(first);
    assert_eq!(read_xyz(dir.join("first.xyz")).expect("xyz").len(), 4);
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
    let mut second = second_plan
        .builder(fresh(), paper_force(1.0))
        .expect("builder")
        .threads(3)
        .build()
        .expect("build");
    assert_eq!(second.step_count(), 120);
    let mut files = second_plan.open::<D2>(labels()).expect("open");
    let [a, b2] = remaining(second.step_count(), [50, 150]);
    assert_eq!((a, b2), (0, 80));
    run_with_outputs(&mut second, b2, &mut [], &mut files).expect("run");
    drop(files);
    let continued = std::fs::read(dir.join("second.ckpt")).expect("second");
    let uninterrupted = std::fs::read(dir.join("whole.ckpt")).expect("whole");
    assert!(
        continued == uninterrupted,
        "the continued run ends elsewhere"
    );
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// GSD frames of a file, as read back.
fn gsd_frames(path: &std::path::Path) -> Vec<dpd_core::io::GsdFrame> {
    let mut r = dpd_core::io::GsdReader::open(path).expect("gsd");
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
    use dpd_core::io::{remaining, run_with_outputs, Labels, Outputs};
    let dir = scratch("killed-files");
    let b = LeesEdwards::<D2>::steady(8.0, 0.6).expect("box");
    let p = fluid(&b, 4.0, 9);
    let labels = || Labels::by_species(&p, &["fluid"]).expect("labels");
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
        let mut files = whole.open_at::<D2>(labels(), 0).expect("open");
        run_with_outputs(&mut sim, 250, &mut [], &mut files).expect("run");
        drop(files);
        // 100 steps with their checkpoints, then 35 more steps written but not checkpointed
        // (the checkpoint at step 100 is the last one when the run is killed)
        let killed = plan("killed");
        let mut sim = fresh().build().expect("build");
        let mut files = killed.open_at::<D2>(labels(), 0).expect("open");
        run_with_outputs(&mut sim, 100, &mut [], &mut files).expect("run");
        let kill_ckpt = dir.join(format!("kill.{ext}.ckpt"));
        std::fs::copy(killed.checkpoint.as_ref().expect("ckpt"), &kill_ckpt).expect("copy");
        files
            .run(&mut sim, 35, &mut [])
            .expect("run past the checkpoint");
        drop(files);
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
        let mut sim = again
            .builder(fresh(), paper_force(1.0))
            .expect("builder")
            .threads(2)
            .build()
            .expect("build");
        assert_eq!(sim.step_count(), 100);
        let mut files = again.open_at::<D2>(labels(), 100).expect("open");
        assert_eq!(
            files.frames(),
            5,
            "{ext}: the frames after step 100 are dropped"
        );
        let [left] = remaining(sim.step_count(), [250]);
        run_with_outputs(&mut sim, left, &mut [], &mut files).expect("run");
        drop(files);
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
        } else {
            let (a, b) = (std::fs::read(&w).expect("w"), std::fs::read(&k).expect("k"));
            assert!(a == b, "the XYZ files differ");
        }
        let (a, b) = (
            std::fs::read(dir.join(format!("whole.{ext}.ckpt"))).expect("whole"),
            std::fs::read(dir.join(format!("killed.{ext}.ckpt"))).expect("continued"),
        );
        assert!(a == b, "{ext}: the continued run ends elsewhere");
    }
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// A scene of two runs (phi 0 and 0.1, sheared spring colloids), killed mid-way through the
/// production of its second run (a checkpoint with the sampler's series at step 1,500, frames
/// and rows written up to 2,500), restarted from its checkpoints: the first run comes back
/// from its last checkpoint without stepping, the second continues, and the report, every
/// trajectory frame, every log row and the final checkpoints are those of the uninterrupted
/// scene. A restart with another seed is refused by name.
#[test]
fn a_scene_killed_mid_run_and_restarted_reports_the_uninterrupted_numbers() {
    use dpd_core::io::{run_path, Outputs};
    use dpd_core::scene::{BodiesSpec, BoundarySpec, Progress, RunSpec, Scene};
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
    let whole = scene.run_with(&plan("whole"), &mut |_| {}).expect("whole");
    // the kill: a panic out of the progress callback once 5,500 steps are done (the first
    // run's 3,000 and 2,500 of the second; its last checkpoint is that of step 1,500)
    let killed = plan("killed");
    let mut done = 0;
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        scene.run_with(&killed, &mut |p| {
            if let Progress::Steps(n) = p {
                done += n;
                if done == 5500 {
                    panic!("killed");
                }
            }
        })
    }));
    assert!(outcome.is_err(), "the run was not killed");
    let saved = Checkpoint::load(run_path(killed.checkpoint.as_ref().expect("c"), 1))
        .expect("checkpoint of the second run");
    assert!(
        saved.section("state/rheology").is_ok(),
        "the sampler is saved"
    );
    let again = Outputs {
        restart: killed.checkpoint.clone(),
        ..killed.clone()
    };
    let mut told = 0;
    let continued = scene
        .run_with(&again, &mut |p| {
            if let Progress::Steps(n) = p {
                told += n;
            }
        })
        .expect("continued");
    assert_eq!(told, 6000, "the restored steps are told too");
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
        for ext in ["csv", "ckpt"] {
            let w = std::fs::read(run_path(&dir.join(format!("whole.{ext}")), k)).expect("w");
            let c = std::fs::read(run_path(&dir.join(format!("killed.{ext}")), k)).expect("c");
            assert!(w == c, "run {k}: the {ext} files differ");
        }
    }
    // the same checkpoints continued by a scene of another seed: refused, naming it
    let other = Scene { seed: 2, ..scene };
    let err = other
        .run_with(&again, &mut |_| {})
        .expect_err("another seed");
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

/// A loop that is not a `Simulation`'s (a distributed run's rank 0 hands the writers a
/// snapshot of the gathered state): `Writers::output_due`, `Writers::write_due` and
/// `Writers::save_checkpoint` write the frames, rows and checkpoint that the observers of
/// `run_with_outputs` write, byte for byte.
#[test]
fn snapshots_written_by_hand_give_the_files_of_the_observers() {
    use dpd_core::io::{run_with_outputs, Labels, Outputs};
    use dpd_core::simulation::Snapshot;
    let dir = scratch("by-hand");
    let b = LeesEdwards::<D2>::steady(8.0, 0.6).expect("box");
    let p = fluid(&b, 4.0, 13);
    let labels = || Labels::by_species(&p, &["fluid"]).expect("labels");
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
    let observed = plan("observed");
    let mut sim = fresh();
    let mut files = observed.open_at::<D2>(labels(), 0).expect("open");
    run_with_outputs(&mut sim, 120, &mut [], &mut files).expect("run");
    drop(files);
    let by_hand = plan("by-hand");
    let mut sim = fresh();
    let mut files = by_hand.open_at::<D2>(labels(), 0).expect("open");
    let mut due_steps = 0;
    for next in 1..=120u64 {
        if files.output_due(next) {
            due_steps += 1;
            sim.step_measured().expect("step");
            files
                .write_due(&Snapshot {
                    step: sim.step_count(),
                    time: sim.time(),
                    particles: sim.particles(),
                    boundary: sim.boundary(),
                    pair: sim.pair_measure(),
                    bodies: &[],
                    threads: dpd_core::parallel::Threads::serial(),
                    pool: None,
                })
                .expect("write");
        } else {
            sim.step().expect("step");
        }
    }
    assert_eq!(due_steps, 12, "a row every 10 steps, a frame every 20");
    let c = sim.to_checkpoint().expect("checkpoint");
    files.save_checkpoint(c, 120, &[]).expect("save");
    drop(files);
    for ext in ["gsd", "csv", "ckpt"] {
        let read = |name: &str| std::fs::read(dir.join(format!("{name}.{ext}"))).expect("file");
        assert!(
            read("observed") == read("by-hand"),
            "the {ext} files differ"
        );
    }
    std::fs::remove_dir_all(&dir).expect("clean");
}
