//! The domain decomposition against the serial run, under `mpirun -np P` (P = 1, 2, 3, 4):
//!
//! ```text
//! cargo build --release --features mpi --test mpi
//! mpirun -np 2 target/release/deps/mpi-*   # or: cargo test --release --features mpi --test mpi
//! ```
//!
//! Every rank also runs the serial simulation of the same scene and seed; rank 0 compares.
//! For each scene (2D and 3D, periodic and Lees-Edwards, slabs across x and across y, bricks
//! on 4 ranks): positions after 100 steps within 1e-10 of the serial run (velocities 1e-9),
//! the whole-box kBT and pressure tensor of a measured step within 1e-9, the
//! total momentum conserved to 1e-12 at every step (across the sliding faces only its
//! components other than x, which the Lees-Edwards pushes change), every id owned by exactly
//! one rank after every rebuild, and the same momentum as the serial run. A longer run checks
//! that the mean temperature and pressure agree with the serial run's.
//!
//! Checkpoints (2D and 3D Lees-Edwards fluids and spring colloids, 2D frozen colloids): a restart on the same ranks
//! continues bit for bit (its checkpoint after 100 more steps is the uninterrupted run's, byte
//! for byte); a checkpoint written on 2 ranks (a sub-communicator) continues on 1 rank and on
//! every rank of the job within 1e-10 of the serial code continuing the same file, with the
//! momentum conserved; a serial checkpoint continues on every rank. The files go to the
//! build's `CARGO_TARGET_TMPDIR`.
//!
//! Operations: a sampler attached to the distributed run (acting on every rank from
//! reductions) gives the serial sampler's series within 1e-9 (the velocity profile's inner
//! slabs), the same on every rank, and a thermo log (acting on rank 0 on the gathered state)
//! the serial log's rows.

use dpd_core::bodies::{NoBodies, RigidDim, SiteLayout, SuspensionSpec};
use dpd_core::distributed::mpi;
use dpd_core::distributed::{DistributedSimulation, RankGrid, read_checkpoint};
use dpd_core::forces::IntoKernel;
use dpd_core::io::{DEFAULT_THERMO_COLUMNS, ThermoLog};
use dpd_core::prelude::*;
use mpi::topology::{Color, SimpleCommunicator};
use mpi::traits::*;
use std::path::PathBuf;

struct Case<'a> {
    name: &'a str,
    grid: Option<&'a [usize]>,
    steps: u64,
    threads: usize,
}

/// How a case steps (the old `DistributedConfig`'s fields): Groot-Warren velocity Verlet,
/// `dt`, seed, and the skin both runs use.
#[derive(Clone, Copy, Debug)]
struct Config {
    integrator: GrootWarren,
    dt: f64,
    seed: u64,
    skin: f64,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            integrator: GrootWarren::new(0.5).unwrap(),
            dt: 0.01,
            seed: 0,
            skin: 0.3,
        }
    }
}

/// A case's scene: its builder (for the serial run and the distributed one alike) and the
/// particles as given (before the bodies' preparation places a frozen body's constituents).
#[derive(Clone)]
struct Scene<D: RigidDim> {
    builder: SimulationBuilder<D>,
    particles: Particles<D>,
}

impl<D: RigidDim> Scene<D> {
    /// The momentum scale of tests/conservation.rs: `sum m |v|` of the particles given.
    fn scale(&self) -> f64 {
        self.particles
            .velocities()
            .iter()
            .zip(self.particles.masses())
            .map(|(v, m)| m * v.length_squared().sqrt())
            .sum()
    }
}

fn scene<D: RigidDim>(
    boundary: impl Into<SimBox<D>>,
    particles: &Particles<D>,
    bodies: impl BodyHooks<D>,
    force: impl IntoKernel<D>,
    config: Config,
) -> Scene<D> {
    let builder = SimulationBuilder::new(boundary, particles.clone(), force)
        .bodies(bodies)
        .integrator(config.integrator)
        .dt(config.dt)
        .seed(config.seed)
        .skin(config.skin);
    Scene {
        builder,
        particles: particles.clone(),
    }
}

/// Bodies whose particles stand in more than one rank's domain.
fn straddling<D: Dim, B: Boundary<D>>(
    bodies: &dyn BodyHooks<D>,
    particles: &Particles<D>,
    boundary: &B,
    grid: &RankGrid<D>,
) -> usize {
    bodies
        .body_members()
        .iter()
        .filter(|members| {
            let mut owners: Vec<usize> = members
                .iter()
                .map(|&id| {
                    let k = particles.index_of(id).unwrap();
                    grid.owner(particles.wrapped(boundary, k).unwrap().0)
                })
                .collect();
            owners.dedup();
            owners.len() > 1
        })
        .count()
}

/// Run `case` serially and distributed; returns (max position difference, max velocity
/// difference, max momentum drift, rebuilds) on rank 0.
fn compare<D: RigidDim>(
    world: &SimpleCommunicator,
    case: &Case<'_>,
    scene: Scene<D>,
) -> Option<(f64, f64, f64, u64)> {
    if !selected(case.name) {
        return None;
    }
    let mut serial = scene.builder.clone().build().unwrap();
    let particles = &scene.particles;
    let boundary = *serial.boundary();
    let active = serial.bodies().active();
    let grid = case
        .grid
        .map(|dims| RankGrid::<D>::new(dims, boundary.lengths()).unwrap());
    let mut dist = DistributedSimulation::new(
        world.duplicate(),
        grid,
        scene.builder.clone().threads(case.threads),
    )
    .unwrap();
    let straddle = straddling(serial.bodies(), particles, &boundary, dist.grid());
    dist.check_ids().unwrap();
    let p0 = dist.thermo().momentum;
    let serial_p0 = serial.particles().momentum();
    let (mut drift, mut serial_drift) = (0.0f64, 0.0f64);
    let scale = scene.scale();
    let mut rebuilds = 0;
    let mut straddle_later = 0;
    for _ in 0..case.steps {
        serial.step().unwrap();
        dist.step().unwrap();
        if dist.rebuilt_last_step() {
            dist.check_ids().unwrap();
            rebuilds += 1;
            if active {
                let here = straddling(
                    dist.local_bodies(),
                    dist.local_particles(),
                    dist.boundary(),
                    dist.grid(),
                );
                let all = dist.sum_in_rank_order(&[here as f64])[0] as usize;
                straddle_later = straddle_later.max(all);
            }
        }
        let p = dist.thermo().momentum;
        let first = if boundary.sheared() { 1 } else { 0 };
        for a in first..D::D {
            drift = drift.max((p.get(a) - p0.get(a)).abs());
            let sp = serial.particles().momentum();
            serial_drift = serial_drift.max((sp.get(a) - serial_p0.get(a)).abs());
        }
    }
    // one measured step more: the whole-box measures reduced over the ranks (a pair across
    // two ranks counted half on each) against the serial ones
    let t = {
        serial.step_measured().unwrap();
        dist.step_measured().unwrap();
        dist.thermo()
    };
    let serial_kbt = kinetic_temperature(serial.particles(), serial.boundary());
    let serial_p = pressure_tensor(serial.particles(), serial.boundary(), serial.measured());
    let dp = (0..D::D * D::D)
        .map(|k| (t.pressure_tensor[k / D::D][k % D::D] - serial_p[k / D::D][k % D::D]).abs())
        .fold(0.0f64, f64::max);
    assert!(
        (t.kbt - serial_kbt).abs() < 1e-9 && dp < 1e-9,
        "{}: kBT {} vs serial {serial_kbt}, pressure differs by {dp:e}",
        case.name,
        t.kbt
    );
    assert!(
        (p0 - serial_p0).length_squared().sqrt() < 1e-12,
        "{}: initial momentum {p0} vs serial {serial_p0}",
        case.name
    );
    let gathered = dist.gather().unwrap();
    let stats = dist.gather_stats();
    let all = gathered?;
    let b = serial.boundary();
    let sp = serial.particles();
    let (mut dr, mut dv) = (0.0f64, 0.0f64);
    for k in 0..sp.len() {
        let id = sp.ids()[k] as usize;
        let (r, v) = sp.wrapped(b, k).unwrap();
        let (d, shift) = b.minimum_image(all.positions()[id] - r);
        dr = dr.max(d.length_squared().sqrt());
        dv = dv.max((all.velocities()[id] - v + shift).length_squared().sqrt());
    }
    let stats = stats.unwrap();
    if active {
        let n: usize = stats.iter().map(|s| s.bodies).sum();
        println!(
            "{:<34} {n} bodies, {straddle} straddling rank faces at the start, up to \
             {straddle_later} at a rebuild, halo width {:.3}",
            case.name, stats[0].halo_width
        );
        assert!(
            straddle.max(straddle_later) > 0 || world.size() == 1,
            "{}: no body straddles",
            case.name
        );
    }
    let halo: Vec<usize> = stats.iter().map(|s| s.halo).collect();
    let bytes: Vec<usize> = stats.iter().map(|s| s.bytes_sent_last_step).collect();
    println!(
        "{:<34} grid {:?}: max |dr| {dr:.3e}, max |dv| {dv:.3e}, momentum drift {drift:.3e}, \
         kBT and P vs serial {:.1e} {dp:.1e}, {rebuilds} rebuilds (ids checked), halo per rank \
         {halo:?}, bytes sent last step {bytes:?}",
        case.name,
        dist.grid().dims(),
        (t.kbt - serial_kbt).abs(),
    );
    // the bodies' tethers (H = 3000) carry forces 100 times the fluid's: the serial run itself
    // drifts by 1e-12 there; both are held to the repository's bound, 1e-12 of sum m |v|
    let bound = if active { 1e-12 * scale } else { 1e-12 };
    println!(
        "{:<34} momentum drift {drift:.3e} (serial {serial_drift:.3e}, bound {bound:.1e})",
        case.name
    );
    assert!(
        serial_drift < bound,
        "{}: serial drift {serial_drift:e}",
        case.name
    );
    Some((dr, dv, drift / bound * 1e-12, rebuilds))
}

fn check(name: &str, out: Option<(f64, f64, f64, u64)>) {
    if let Some((dr, dv, drift, rebuilds)) = out {
        assert!(dr < 1e-10, "{name}: positions differ by {dr:e}");
        // the bound of the positions, scaled by their ratio in a chaotic run: the differences
        // grow from the last bits of the forces, which reach the velocities first (measured:
        // |dv| / |dr| is 5 to 10)
        assert!(dv < 1e-9, "{name}: velocities differ by {dv:e}");
        // (drift scaled to its bound: 1e-12 for a fluid, 1e-12 sum m |v| with bodies)
        assert!(drift < 1e-12, "{name}: momentum drifted beyond its bound");
        assert!(rebuilds > 0, "{name}: no rebuild (migration untested)");
    }
}

fn paper_fluid_2d() -> (Particles<D2>, PaperDpd) {
    let b = Periodic::<D2>::cube(10.0).unwrap();
    (
        Particles::random_fluid(&b, 400, 1.0, 1.0, 11).unwrap(),
        PaperDpd::paper(1.0).unwrap(),
    )
}

fn standard_fluid_3d() -> (Particles<D3>, StandardDpd) {
    let b = Periodic::<D3>::cube(6.0).unwrap();
    let force = StandardDpd::new(
        WeightS2,
        OneSpecies(DpdParams::groot_warren().coefficients().unwrap()),
        1.0,
    )
    .unwrap();
    (
        Particles::random_fluid(&b, 648, 1.0, 1.0, 12).unwrap(),
        force,
    )
}

/// Mean kBT and pressure over `steps` after `skip`, measured every 10 steps, serial and
/// distributed, with the standard error of the serial means from 10 blocks.
fn statistics(world: &SimpleCommunicator) {
    let (particles, force) = paper_fluid_2d();
    let boundary = LeesEdwards::<D2>::steady(10.0, 0.5).unwrap();
    let config = Config {
        seed: 5,
        ..Config::default()
    };
    let builder = scene(boundary, &particles, NoBodies, force, config).builder;
    let mut serial = builder.clone().build().unwrap();
    let mut dist = DistributedSimulation::new(world.duplicate(), None, builder).unwrap();
    let (skip, steps, every) = (500u64, 4000u64, 10u64);
    let (mut s_kbt, mut d_kbt, mut s_p, mut d_p) = (vec![], vec![], vec![], vec![]);
    for step in 1..=skip + steps {
        let measure = step > skip && step % every == 0;
        if measure {
            dist.step_measured().unwrap();
            serial.step_measured().unwrap();
        } else {
            dist.step().unwrap();
            serial.step().unwrap();
        }
        if measure {
            let t = dist.thermo();
            d_kbt.push(t.kbt);
            d_p.push(t.pressure_tensor[0][1]);
            s_kbt.push(kinetic_temperature(serial.particles(), serial.boundary()));
            s_p.push(
                pressure_tensor(serial.particles(), serial.boundary(), serial.measured())[0][1],
            );
        }
    }
    if world.rank() != 0 {
        return;
    }
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let stderr = |x: &[f64]| {
        let blocks: Vec<f64> = x.chunks(x.len() / 10).map(mean).collect();
        let m = mean(&blocks);
        (blocks.iter().map(|b| (b - m).powi(2)).sum::<f64>() / (90.0)).sqrt()
    };
    for (what, s, d) in [("kBT", &s_kbt, &d_kbt), ("P_xy", &s_p, &d_p)] {
        let (ms, md) = (mean(s), mean(d));
        let err = (stderr(s).powi(2) + stderr(d).powi(2)).sqrt();
        println!(
            "statistics, Lees-Edwards 2D, {steps} steps: {what} serial {ms:.5}, distributed \
             {md:.5}, difference {:.2} standard errors",
            (ms - md) / err
        );
        assert!(
            (ms - md).abs() < 4.0 * err,
            "{what}: {ms} vs {md} (stderr {err})"
        );
    }
}

/// Where the checkpoint tests write (a directory of the build's own target tree).
fn checkpoint_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mpi-checkpoints");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Cases run so far (a case filtered out by `MPI_TEST_ONLY` is not counted).
static CASES_RUN: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// `MPI_TEST_ONLY=word` runs the cases whose name holds it; a selected case is counted, so
/// that a filter matching nothing cannot report that every case passed.
fn selected(name: &str) -> bool {
    let run = std::env::var("MPI_TEST_ONLY").map_or(true, |only| name.contains(&only));
    if run {
        CASES_RUN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
    run
}

/// The largest position and velocity differences between `by_id` (particles in id order,
/// wrapped) and `other` (any order), through the box's images.
fn differences<D: Dim, B: Boundary<D>>(
    boundary: &B,
    by_id: &Particles<D>,
    other: &Particles<D>,
) -> (f64, f64) {
    let (mut dr, mut dv) = (0.0f64, 0.0f64);
    for k in 0..other.len() {
        let id = other.ids()[k] as usize;
        let (r, v) = other.wrapped(boundary, k).unwrap();
        let (d, shift) = boundary.minimum_image(by_id.positions()[id] - r);
        dr = dr.max(d.length_squared().sqrt());
        dv = dv.max((by_id.velocities()[id] - v + shift).length_squared().sqrt());
    }
    (dr, dv)
}

/// Run `sim` for `steps` steps (every 10th measured); returns the largest change of the
/// momentum's components that the box conserves (all but x under Lees-Edwards).
fn run_conserving<D: RigidDim>(sim: &mut DistributedSimulation<D>, steps: u64) -> f64 {
    let p0 = sim.thermo().momentum;
    let first = if sim.boundary().sheared() { 1 } else { 0 };
    let mut drift = 0.0f64;
    for k in 1..=steps {
        if k % 10 == 0 {
            sim.step_measured().unwrap();
        } else {
            sim.step().unwrap();
        }
        let p = sim.thermo().momentum;
        for a in first..D::D {
            drift = drift.max((p.get(a) - p0.get(a)).abs());
        }
    }
    drift
}

/// A checkpoint after 100 steps, restarted on the same ranks and run 100 more, against an
/// uninterrupted run of 200 steps: the two runs' checkpoints (every particle's position,
/// velocity and force, every body, every rank's halo and list) must be the same bytes.
fn restart_bitwise<D: RigidDim>(
    world: &SimpleCommunicator,
    name: &str,
    grid: Option<&[usize]>,
    scene: Scene<D>,
) {
    let scene = scene.builder;
    if !selected(name) {
        return;
    }
    let size = world.size();
    let lengths = scene.clone().build().unwrap().boundary().lengths();
    let grid = grid.map(|dims| RankGrid::<D>::new(dims, lengths).unwrap());
    let start = || DistributedSimulation::new(world.duplicate(), grid, scene.clone()).unwrap();
    let mut whole = start();
    run_conserving(&mut whole, 200);
    let mut first = start();
    run_conserving(&mut first, 100);
    let slug: String = name
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '-' })
        .collect();
    let path = checkpoint_dir().join(format!("{slug}.np{size}.ckpt"));
    first.checkpoint(&path).unwrap();
    let rebuilds_before = first.stats().rebuilds;
    drop(first);
    let ckpt = read_checkpoint(world, &path).unwrap();
    let mut second =
        DistributedSimulation::<D>::restore(world.duplicate(), None, &ckpt, None).unwrap();
    second.check_ids().unwrap();
    assert_eq!(second.step_count(), 100, "{name}: step count");
    assert_eq!(second.grid().dims(), whole.grid().dims(), "{name}: grid");
    let drift = run_conserving(&mut second, 100);
    let rebuilds_after = second.stats().rebuilds - rebuilds_before;
    let a = whole.to_checkpoint().unwrap();
    let b = second.to_checkpoint().unwrap();
    let (ga, gb) = (whole.gather().unwrap(), second.gather().unwrap());
    if let (Some(a), Some(b), Some(ga), Some(gb)) = (a, b, ga, gb) {
        let (dr, dv) = differences(whole.boundary(), &ga, &gb);
        println!(
            "{name:<34} restart on the same {size} ranks (grid {:?}): max |dr| {dr:e}, max |dv| \
             {dv:e} after 100 + 100 steps ({rebuilds_after} halo rebuilds after the restart), \
             momentum drift {drift:.2e}, checkpoints of {} bytes {}",
            whole.grid().dims(),
            a.to_bytes().unwrap().len(),
            if a.to_bytes().unwrap() == b.to_bytes().unwrap() {
                "identical"
            } else {
                "DIFFERENT"
            }
        );
        assert!(dr == 0.0 && dv == 0.0, "{name}: the restart is not bitwise");
        assert!(
            a.to_bytes().unwrap() == b.to_bytes().unwrap(),
            "{name}: checkpoints differ"
        );
        assert!(rebuilds_after > 0, "{name}: no rebuild after the restart");
    }
}

/// A checkpoint written on 2 ranks (a sub-communicator; 1 when the job has one), restarted on
/// 1 rank and on every rank of the job, against the serial run restarted from the same file
/// (positions within 1e-10 and velocities within 1e-9 after 100 steps, the momentum conserved);
/// and a checkpoint of the serial run restarted on every rank.
fn restart_elsewhere<D: RigidDim>(world: &SimpleCommunicator, name: &str, scene: Scene<D>) {
    if !selected(name) {
        return;
    }
    let active = scene.builder.clone().build().unwrap().bodies().active();
    let (rank, size) = (world.rank(), world.size());
    let writers = size.min(2);
    let slug: String = name
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '-' })
        .collect();
    let path = checkpoint_dir().join(format!("{slug}.np{size}.on{writers}.ckpt"));
    let bound = if active { 1e-12 * scene.scale() } else { 1e-12 };
    let color = |on: bool| {
        if on {
            Color::with_value(0)
        } else {
            Color::undefined()
        }
    };
    if let Some(sub) = world.split_by_color(color(rank < writers)) {
        let mut sim = DistributedSimulation::new(sub, None, scene.builder.clone()).unwrap();
        run_conserving(&mut sim, 100);
        sim.checkpoint(&path).unwrap();
    }
    // rank 0 wrote the file and reads it for every rank
    let ckpt = read_checkpoint(world, &path).unwrap();
    let mut serial = Simulation::<D>::from_checkpoint(&ckpt).unwrap();
    serial.set_threads(1).unwrap();
    assert_eq!(serial.step_count(), 100);
    for _ in 0..100 {
        serial.step().unwrap();
    }
    let mut results = Vec::new();
    let alone = world.split_by_color(color(rank == 0));
    for (ranks, comm) in [(1, alone), (size, Some(world.duplicate()))] {
        let Some(comm) = comm else { continue };
        let mut sim = DistributedSimulation::<D>::restore(comm, None, &ckpt, None).unwrap();
        sim.check_ids().unwrap();
        let drift = run_conserving(&mut sim, 100);
        sim.check_ids().unwrap();
        if let Some(all) = sim.gather().unwrap() {
            let (dr, dv) = differences(sim.boundary(), &all, serial.particles());
            let bodies = sim.stats().bodies;
            results.push((ranks, dr, dv, drift, bodies));
        }
    }
    // and the other way: the serial run's checkpoint continued on every rank
    let mut serial_first = scene.builder.threads(1).build().unwrap();
    for _ in 0..100 {
        serial_first.step().unwrap();
    }
    let from_serial = serial_first.to_checkpoint().unwrap();
    for _ in 0..100 {
        serial_first.step().unwrap();
    }
    let mut sim =
        DistributedSimulation::<D>::restore(world.duplicate(), None, &from_serial, None).unwrap();
    let drift = run_conserving(&mut sim, 100);
    let back = sim.gather().unwrap();
    if rank != 0 {
        return;
    }
    for &(ranks, dr, dv, drift, _) in &results {
        println!(
            "{name:<34} written on {writers}, restarted on {ranks}: max |dr| {dr:.3e}, max |dv| \
             {dv:.3e} vs the serial restart after 100 steps, momentum drift {drift:.2e} (bound \
             {bound:.1e})"
        );
        assert!(
            dr < 1e-10,
            "{name}: on {ranks} ranks positions differ by {dr:e}"
        );
        assert!(
            dv < 1e-9,
            "{name}: on {ranks} ranks velocities differ by {dv:e}"
        );
        assert!(
            drift < bound,
            "{name}: on {ranks} ranks momentum drift {drift:e}"
        );
    }
    assert_eq!(results.len(), 2, "{name}: both restarts ran");
    if active {
        // rank 0 of the one-rank restart holds every body
        assert!(results[0].4 > 0, "{name}: the bodies did not survive");
    }
    let all = back.unwrap();
    let (dr, dv) = differences(sim.boundary(), &all, serial_first.particles());
    println!(
        "{name:<34} serial checkpoint restarted on {size}: max |dr| {dr:.3e}, max |dv| {dv:.3e} \
         vs the serial run after 100 steps, momentum drift {drift:.2e}"
    );
    assert!(
        dr < 1e-10 && dv < 1e-9,
        "{name}: serial checkpoint on {size} ranks"
    );
    assert!(drift < bound, "{name}: momentum drift {drift:e}");
}

/// The operations of a distributed run against the serial run's, on 40 sheared spring
/// colloids: the sampler acts on every rank from reductions, and its series (kBT, pressure
/// tensor, the solvent's and the constituents' temperatures, the velocity profile, the bodies'
/// temperatures; of the profile the inner slabs) are the serial sampler's within 1e-9 and the
/// same bits on every rank; a thermo
/// log acts on rank 0 on the gathered state and writes the serial log's rows (values within
/// 1e-9 relative).
fn operations(world: &SimpleCommunicator, f2: PaperDpd, vv: Config) {
    let name = "operations, 2D sheared spring colloids";
    if !selected(name) {
        return;
    }
    let sheared = LeesEdwards::<D2>::steady(10.0, 1.0).unwrap();
    let spec = SuspensionSpec {
        n_bodies: 40,
        seed: 23,
        ..SuspensionSpec::new(SiteLayout::<D2>::square(0.25).unwrap())
    };
    let (p, bodies) = spec.springs(&sheared).unwrap();
    let builder = scene(sheared, &p, bodies, f2, vv).builder;
    let sampler = || {
        RheologySampler::<D2>::new(10)
            .unwrap()
            .with_profile(10, 10.0)
            .unwrap()
            .with_group("solvent", &[0])
            .with_group("constituents", &[1])
    };
    let size = world.size();
    let dir = checkpoint_dir();
    let (serial_log, dist_log) = (
        dir.join(format!("operations.np{size}.serial.csv")),
        dir.join(format!("operations.np{size}.distributed.csv")),
    );
    let mut serial = builder.clone().threads(1).build().unwrap();
    let s_sampler = serial.add(sampler());
    if world.rank() == 0 {
        serial.add(ThermoLog::new(&serial_log, DEFAULT_THERMO_COLUMNS, 20).unwrap());
    }
    let mut dist = DistributedSimulation::new(world.duplicate(), None, builder).unwrap();
    let d_sampler = dist.add(sampler());
    dist.add(ThermoLog::new(&dist_log, DEFAULT_THERMO_COLUMNS, 20).unwrap());
    serial.run(100).unwrap();
    dist.run(100).unwrap();
    let (a, b) = (
        serial.operation(&s_sampler).unwrap(),
        dist.operation(&d_sampler).unwrap(),
    );
    // every rank's sampler holds the same bits
    let bytes = dpd_core::io::encode(b).unwrap();
    let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| {
        (h ^ u64::from(x)).wrapping_mul(0x0100_0000_01b3)
    });
    let mut hashes = vec![0u64; size as usize];
    world.all_gather_into(&hash, &mut hashes[..]);
    assert!(
        hashes.iter().all(|&h| h == hash),
        "{name}: the ranks' samplers differ"
    );
    if world.rank() != 0 {
        return;
    }
    let mut worst = 0.0f64;
    let mut series = |what: &str, x: &[f64], y: &[f64]| {
        assert_eq!(x.len(), y.len(), "{name}: {what}: sample counts");
        assert!(!x.is_empty(), "{name}: {what}: no samples");
        let d = x
            .iter()
            .zip(y)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-9, "{name}: {what} differs by {d:e}");
        worst = worst.max(d);
    };
    series("kBT", a.kbt.samples(), b.kbt.samples());
    series("pressure", a.pressure.samples(), b.pressure.samples());
    for i in 0..2 {
        for j in 0..2 {
            series("P_ab", a.tensor[i][j].samples(), b.tensor[i][j].samples());
        }
    }
    for (g, h) in a.groups.iter().zip(&b.groups) {
        series(&g.name, g.kbt.samples(), h.kbt.samples());
    }
    series(
        "bodies' kBT",
        a.body_kbt.0.samples(),
        b.body_kbt.0.samples(),
    );
    series(
        "bodies' rotation",
        a.body_kbt.1.samples(),
        b.body_kbt.1.samples(),
    );
    // the slabs bin positions as stored, and the two runs wrap a particle that crossed a
    // sliding face at different steps (at their own list and halo rebuilds): only the edge
    // slabs may see it on the other side, so the inner slabs are compared
    let inner = |s: &RheologySampler<D2>| -> Vec<f64> {
        let e = s.profile.as_ref().unwrap().estimates(1);
        e[1..e.len() - 1].iter().map(|e| e.mean).collect()
    };
    series("velocity profile", &inner(a), &inner(b));
    let rows = |path: &PathBuf| -> Vec<Vec<f64>> {
        std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
            .collect()
    };
    let (ra, rb) = (rows(&serial_log), rows(&dist_log));
    assert_eq!(ra.len(), 5, "{name}: serial log rows");
    assert_eq!(ra.len(), rb.len(), "{name}: log rows");
    let mut log_worst = 0.0f64;
    for (x, y) in ra.iter().zip(&rb) {
        assert_eq!(x[0], y[0], "{name}: log steps");
        for (u, v) in x.iter().zip(y) {
            let d = (u - v).abs() / u.abs().max(1.0);
            assert!(d < 1e-9, "{name}: log values {u} and {v}");
            log_worst = log_worst.max(d);
        }
    }
    println!(
        "{name:<34} sampler on every rank vs serial: largest difference {worst:.2e} over {} \
         samples; thermo log on rank 0: {} rows, largest relative difference {log_worst:.2e}",
        a.kbt.len(),
        rb.len()
    );
}

/// Checkpoints: the bitwise restart on the same ranks, and restarts on other rank counts and
/// in one process, for fluids under Lees-Edwards and spring colloids, 2D and 3D.
#[allow(clippy::too_many_arguments)]
fn checkpoints(
    world: &SimpleCommunicator,
    p2: &Particles<D2>,
    f2: PaperDpd,
    p3: &Particles<D3>,
    f3: StandardDpd,
    vv: Config,
    gw: Config,
) {
    let size = world.size() as usize;
    let sheared2 = LeesEdwards::<D2>::steady(10.0, 1.0).unwrap();
    let sheared3 = LeesEdwards::<D3>::steady(6.0, 0.5).unwrap();
    let slabs_x: &[usize] = &[size, 1];
    let slabs_z3: &[usize] = &[1, 1, size];
    let spec2 = SuspensionSpec {
        n_bodies: 40,
        seed: 21,
        ..SuspensionSpec::new(SiteLayout::<D2>::square(0.25).unwrap())
    };
    let (pb, bodies) = spec2.springs(&sheared2).unwrap();
    let spec3 = SuspensionSpec {
        n_bodies: 20,
        density: 3.0,
        seed: 22,
        ..SuspensionSpec::new(SiteLayout::<D3>::octahedron(0.3).unwrap())
    };
    let (pb3, bodies3) = spec3.springs(&sheared3).unwrap();
    let small_dt = Config { dt: 0.01, ..gw };
    let ckpt = "checkpoint, ";
    let name = format!("{ckpt}2D Lees-Edwards fluid");
    let fluid2 = scene(sheared2, p2, NoBodies, f2, vv);
    restart_bitwise(world, &name, None, fluid2.clone());
    restart_elsewhere(world, &name, fluid2);
    let name = format!("{ckpt}2D sheared spring colloids");
    let springs2 = scene(sheared2, &pb, bodies, f2, vv);
    restart_bitwise(world, &name, Some(slabs_x), springs2.clone());
    restart_elsewhere(world, &name, springs2);
    // frozen colloids: rigid groups (pairs inside a body excluded) survive the round trip
    let (pf, frozen) = spec2.frozen(&sheared2).unwrap();
    let name = format!("{ckpt}2D sheared frozen colloids");
    let frozen2 = scene(sheared2, &pf, frozen, f2, vv);
    restart_bitwise(world, &name, Some(slabs_x), frozen2.clone());
    restart_elsewhere(world, &name, frozen2);
    let name = format!("{ckpt}3D Lees-Edwards fluid");
    let fluid3 = scene(sheared3, p3, NoBodies, f3, gw);
    restart_bitwise(world, &name, Some(slabs_z3), fluid3.clone());
    restart_elsewhere(world, &name, fluid3);
    let name = format!("{ckpt}3D sheared spring colloids");
    let springs3 = scene(sheared3, &pb3, bodies3, f3, small_dt);
    restart_bitwise(world, &name, None, springs3.clone());
    restart_elsewhere(world, &name, springs3);
}

/// A blow-up on one rank ends the step on every rank with an error (no rank left waiting in
/// a collective), as it ends the serial run: the ranks holding the particle report it, every
/// other rank names the first of them.
fn failure_on_one_rank(world: &SimpleCommunicator, vv: Config) {
    const STEPS: u64 = 5;
    let name = "a blow-up on one rank stops every rank";
    if !selected(name) {
        return;
    }
    let (mut p, f2) = paper_fluid_2d();
    // one particle at speed 100 moves about 1.0 in its first step, twice the largest
    // displacement a step may make (0.5, `max_step_displacement`): only the ranks that hold
    // it see it fail
    p.velocities_mut()[0] = glam::DVec2::new(100.0, 0.0);
    let builder = scene(Periodic::<D2>::cube(10.0).unwrap(), &p, NoBodies, f2, vv).builder;
    let mut serial = builder.clone().threads(1).build().unwrap();
    let serial_error = serial.run(STEPS).unwrap_err().to_string();
    let mut dist = DistributedSimulation::new(world.duplicate(), None, builder).unwrap();
    let outcome = dist.run(STEPS);
    let failed = u8::from(outcome.is_err());
    let mut all = vec![0u8; world.size() as usize];
    world.all_gather_into(&failed, &mut all[..]);
    assert!(
        all.iter().all(|&f| f == 1),
        "{name}: ranks that went on: {all:?}"
    );
    let text = outcome.unwrap_err().to_string();
    // the ranks that hold particle 0 (its owner and those with a halo copy of it, whose
    // copy moved v dt without a force of its own) report it as the serial run does; every
    // other rank names the lowest of them
    let head = "unstable at step 1, particle id 0: moved";
    assert!(
        serial_error.starts_with(head),
        "{name}: serial: {serial_error}"
    );
    let holder = u8::from(text.starts_with(head));
    let mut holders = vec![0u8; world.size() as usize];
    world.all_gather_into(&holder, &mut holders[..]);
    let first = holders.iter().position(|&h| h == 1);
    assert!(
        first.is_some(),
        "{name}: no rank reported particle 0: {text}"
    );
    if holder == 0 {
        let expected = format!("`rank` = {}: failed in this step", first.unwrap());
        assert!(
            text.contains(&expected),
            "{name}: rank {}: {text}",
            world.rank()
        );
    }
    if world.rank() == 0 {
        println!("{name:34} serial: {serial_error}");
        println!("{name:34} rank 0 of {}: {text}", world.size());
    }
}

fn main() {
    // a panic on one rank must end the job, not leave the others waiting in a collective
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        report(info);
        std::process::abort();
    }));
    let universe = mpi::initialize().expect("MPI initialises once");
    let world = universe.world();
    let size = world.size() as usize;
    let root = world.rank() == 0;
    if root {
        println!("the domain decomposition on {size} ranks against the serial run");
    }
    let vv = Config {
        seed: 3,
        ..Config::default()
    };
    let gw = Config {
        integrator: GrootWarren::new(0.65).unwrap(),
        dt: 0.02,
        seed: 4,
        ..Config::default()
    };
    let slabs_x: &[usize] = &[size, 1];
    let slabs_y: &[usize] = &[1, size];
    let slabs_x3: &[usize] = &[size, 1, 1];
    let slabs_z3: &[usize] = &[1, 1, size];

    let (p2, f2) = paper_fluid_2d();
    let periodic2 = Periodic::<D2>::cube(10.0).unwrap();
    for (name, grid, threads) in [
        ("2D periodic fluid, chosen grid", None, 1),
        ("2D periodic fluid, slabs across y", Some(slabs_y), 2),
    ] {
        let case = Case {
            name,
            grid,
            steps: 100,
            threads,
        };
        check(
            name,
            compare(&world, &case, scene(periodic2, &p2, NoBodies, f2, vv)),
        );
    }
    // rate 1 on L_y = 10: the offset sweeps the whole box in 100 steps, so the ranks each
    // sliding face connects change many times
    let sheared2 = LeesEdwards::<D2>::steady(10.0, 1.0).unwrap();
    for (name, grid) in [
        ("2D Lees-Edwards, slabs across x", Some(slabs_x)),
        ("2D Lees-Edwards, slabs across y", Some(slabs_y)),
    ] {
        let case = Case {
            name,
            grid,
            steps: 100,
            threads: 1,
        };
        check(
            name,
            compare(&world, &case, scene(sheared2, &p2, NoBodies, f2, vv)),
        );
    }
    // a run started on the shear flow: the builder's start_on_flow under MPI as in one process
    let case = Case {
        name: "2D Lees-Edwards, on the flow",
        grid: Some(slabs_x),
        steps: 100,
        threads: 1,
    };
    let mut on_flow = scene(sheared2, &p2, NoBodies, f2, vv);
    on_flow.builder = on_flow.builder.start_on_flow();
    check(case.name, compare(&world, &case, on_flow));
    let (p3, f3) = standard_fluid_3d();
    let periodic3 = Periodic::<D3>::cube(6.0).unwrap();
    let sheared3 = LeesEdwards::<D3>::steady(6.0, 0.5).unwrap();
    let case = Case {
        name: "3D periodic fluid, chosen grid",
        grid: None,
        steps: 100,
        threads: 1,
    };
    check(
        case.name,
        compare(&world, &case, scene(periodic3, &p3, NoBodies, f3, gw)),
    );
    for (name, grid) in [
        ("3D Lees-Edwards, slabs across x", Some(slabs_x3)),
        ("3D Lees-Edwards, slabs across z", Some(slabs_z3)),
    ] {
        let case = Case {
            name,
            grid,
            steps: 100,
            threads: 1,
        };
        check(
            name,
            compare(&world, &case, scene(sheared3, &p3, NoBodies, f3, gw)),
        );
    }
    if size == 4 {
        let bricks2: &[usize] = &[2, 2];
        let bricks3: &[usize] = &[2, 1, 2];
        let case = Case {
            name: "2D Lees-Edwards, bricks",
            grid: Some(bricks2),
            steps: 100,
            threads: 1,
        };
        check(
            case.name,
            compare(&world, &case, scene(sheared2, &p2, NoBodies, f2, vv)),
        );
        let case = Case {
            name: "3D Lees-Edwards, bricks",
            grid: Some(bricks3),
            steps: 100,
            threads: 1,
        };
        check(
            case.name,
            compare(&world, &case, scene(sheared3, &p3, NoBodies, f3, gw)),
        );
    }
    // bodies: spring colloids (the paper's 40 in its box, H = 3000) and frozen colloids, 2D
    // and 3D, periodic and sheared; a body is owned by the rank holding its centre
    let square = SiteLayout::<D2>::square(0.25).unwrap();
    let spec2 = SuspensionSpec {
        n_bodies: 40,
        seed: 21,
        ..SuspensionSpec::new(square)
    };
    for (name, grid) in [
        ("2D spring colloids, slabs across x", Some(slabs_x)),
        ("2D spring colloids, slabs across y", Some(slabs_y)),
    ] {
        let (p, bodies) = spec2.springs(&periodic2).unwrap();
        let case = Case {
            name,
            grid,
            steps: 100,
            threads: 1,
        };
        check(
            name,
            compare(&world, &case, scene(periodic2, &p, bodies, f2, vv)),
        );
    }
    for (name, grid) in [
        ("2D sheared spring colloids", Some(slabs_x)),
        ("2D sheared frozen colloids", Some(slabs_y)),
    ] {
        let case = Case {
            name,
            grid,
            steps: 100,
            threads: 1,
        };
        let out = if name.contains("spring") {
            let (p, bodies) = spec2.springs(&sheared2).unwrap();
            compare(&world, &case, scene(sheared2, &p, bodies, f2, vv))
        } else {
            let (p, bodies) = spec2.frozen(&sheared2).unwrap();
            compare(&world, &case, scene(sheared2, &p, bodies, f2, vv))
        };
        check(name, out);
    }
    let (p, bodies) = spec2.frozen(&periodic2).unwrap();
    let case = Case {
        name: "2D frozen colloids, slabs across x",
        grid: Some(slabs_x),
        steps: 100,
        threads: 1,
    };
    check(
        case.name,
        compare(&world, &case, scene(periodic2, &p, bodies, f2, vv)),
    );
    let spec3 = SuspensionSpec {
        n_bodies: 20,
        density: 3.0,
        seed: 22,
        ..SuspensionSpec::new(SiteLayout::<D3>::octahedron(0.3).unwrap())
    };
    let small_dt = Config { dt: 0.01, ..gw };
    let (p, bodies) = spec3.springs(&sheared3).unwrap();
    let case = Case {
        name: "3D sheared spring colloids",
        grid: Some(slabs_x3),
        steps: 100,
        threads: 1,
    };
    check(
        case.name,
        compare(&world, &case, scene(sheared3, &p, bodies, f3, small_dt)),
    );
    let (p, bodies) = spec3.frozen(&periodic3).unwrap();
    let case = Case {
        name: "3D frozen colloids",
        grid: Some(slabs_z3),
        steps: 100,
        threads: 1,
    };
    check(
        case.name,
        compare(&world, &case, scene(periodic3, &p, bodies, f3, small_dt)),
    );
    checkpoints(&world, &p2, f2, &p3, f3, vv, gw);
    operations(&world, f2, vv);
    failure_on_one_rank(&world, vv);
    if selected("statistics of a long sheared run") {
        statistics(&world);
    }
    let ran = CASES_RUN.load(std::sync::atomic::Ordering::Relaxed);
    let only = std::env::var("MPI_TEST_ONLY").ok();
    // a filter that matches no case fails (the panic hook aborts every rank)
    assert!(
        ran > 0,
        "MPI_TEST_ONLY={only:?} matches no case: nothing was tested"
    );
    if root {
        match only {
            Some(word) => println!("mpi: the {ran} cases matching {word:?} passed on {size} ranks"),
            None => println!("mpi: all {ran} cases passed on {size} ranks"),
        }
    }
}
