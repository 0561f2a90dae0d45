//! Property tests (proptest) over the public constructors and the simulation builder: random
//! values including NaN, +-inf, 0, -0, negative, subnormal and huge ones, random site layouts
//! and random species tables. Every call returns `Ok` with a usable value or a named
//! `DpdError`; none panics (a panic fails the case), none allocates more than a bound in
//! proportion to the particles asked for (the heap of each case is counted by the allocator of
//! `counting`, which also refuses any single request above 1 GiB), and none hangs: the inputs
//! are bounded by construction (at most 600 particles, 5 steps, `MAX_SITES` sites) and a
//! watchdog thread ends the test binary, naming the case, if one case runs for more than a
//! minute. Nothing is timed against a speed.
//!
//! `DPD_PROPTEST_CASES` sets the cases per property (default 1000; the seed is fixed, so a CI
//! run is reproducible).

use crate::counting;
use dpd_core::bodies::{
    FrozenColloid, FrozenColloidSpec, FrozenColloids, RigidDim, Rotor, SiteLayout, SitePolicy,
    SpringColloid, SpringColloidSpec, SpringColloids, best_rigid_fit,
};
use dpd_core::forces::{Coefficients, Interactions, PairKernel};
use dpd_core::geometry::Vect;
use dpd_core::neighbours::{CellGrid, VerletList};
use dpd_core::observe::{BlockAverage, VelocityProfile};
use dpd_core::parallel::Threads;
use dpd_core::prelude::*;
use glam::{DQuat, DVec2, DVec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// Heap a case may use: a fixed allowance plus this much per particle asked for (a
/// simulation holds about 300 bytes per particle and a grid of at most max(4 N, 4096) cells).
const BASE_BYTES: usize = 16 << 20;
const BYTES_PER_PARTICLE: usize = 16 << 10;

fn config() -> Config {
    let cases = std::env::var("DPD_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(12),
        ..Config::default()
    }
}

/// The per-case guard: starts the heap count and the watchdog's clock for this thread.
mod watchdog {
    use std::sync::{Mutex, Once};
    use std::thread::ThreadId;
    use std::time::{Duration, Instant};

    /// A case running longer than this is a hang (the slowest case takes well under a second
    /// on one loaded core in release).
    const LIMIT: Duration = Duration::from_secs(60);
    static CASES: Mutex<Vec<(ThreadId, Instant, String)>> = Mutex::new(Vec::new());
    static START: Once = Once::new();

    /// Running case; dropping it ends the case.
    pub struct Case(ThreadId);

    pub fn case(label: String) -> Case {
        START.call_once(|| {
            std::thread::spawn(|| {
                loop {
                    std::thread::sleep(Duration::from_millis(250));
                    let cases = CASES.lock().unwrap_or_else(|e| e.into_inner());
                    if let Some((_, _, label)) = cases.iter().find(|(_, t, _)| t.elapsed() > LIMIT)
                    {
                        eprintln!("watchdog: a case ran for more than {LIMIT:?}: {label}");
                        std::process::abort();
                    }
                }
            });
        });
        let id = std::thread::current().id();
        let mut cases = CASES.lock().unwrap_or_else(|e| e.into_inner());
        cases.retain(|(t, _, _)| *t != id);
        cases.push((id, Instant::now(), label));
        super::counting::reset();
        Case(id)
    }

    impl Drop for Case {
        fn drop(&mut self) {
            let mut cases = CASES.lock().unwrap_or_else(|e| e.into_inner());
            cases.retain(|(t, _, _)| *t != self.0);
        }
    }
}

/// The heap of this case stayed within the bound for `particles` particles asked for.
fn within_bound(particles: usize, label: &str) -> std::result::Result<(), TestCaseError> {
    let used = counting::usage();
    let bound = BASE_BYTES + BYTES_PER_PARTICLE * particles;
    prop_assert!(
        used.peak <= bound && used.largest <= bound,
        "{label}: peak heap {} bytes, largest request {}, bound {bound} for {particles} particles",
        used.peak,
        used.largest
    );
    Ok(())
}

/// An error is "named": it says which parameter or object and what was wrong.
fn named(e: &DpdError) -> std::result::Result<(), TestCaseError> {
    let text = e.to_string();
    prop_assert!(!text.is_empty());
    if let DpdError::InvalidParameter { name, value, .. } = e {
        prop_assert!(!name.is_empty() && !value.is_empty(), "{e:?}");
    }
    Ok(())
}

/// The special values every float parameter meets.
const SPECIAL: [f64; 16] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    5e-324,
    1e-310,
    f64::MIN_POSITIVE,
    f64::MAX,
    -f64::MAX,
    1e300,
    -1e300,
    1e-300,
    1.0,
    -1.0,
    1e8,
];

/// Any float: special values, ordinary ones of either sign, and arbitrary bit patterns.
fn wild() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        2 => prop::sample::select(SPECIAL.to_vec()),
        2 => -10.0..10.0f64,
        1 => any::<f64>(),
    ]
}

/// Mostly a value in `range`, sometimes a wild one: deep paths need valid values to reach.
fn mostly(range: std::ops::Range<f64>) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![4 => range, 1 => wild()]
}

fn vec2(x: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = DVec2> {
    (x.clone(), x).prop_map(|(a, b)| DVec2::new(a, b))
}

fn vec3(x: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = DVec3> {
    (x.clone(), x.clone(), x).prop_map(|(a, b, c)| DVec3::new(a, b, c))
}

/// A shear protocol with wild parameters.
fn protocol() -> impl Strategy<Value = ShearProtocol> {
    prop_oneof![
        mostly(-0.5..0.5).prop_map(|shear_rate| ShearProtocol::Steady { shear_rate }),
        (mostly(0.0..2.0), mostly(0.0..1.0)).prop_map(|(a, w)| ShearProtocol::Oscillatory {
            strain_amplitude: a,
            angular_frequency: w,
        }),
    ]
}

/// Which integrator a built simulation gets.
#[derive(Clone, Copy, Debug)]
enum Scheme {
    GrootWarren(f64),
    DpdVv,
    Shardlow,
    Tethers(u32),
}

fn scheme() -> impl Strategy<Value = Scheme> {
    prop_oneof![
        mostly(0.3..0.8).prop_map(Scheme::GrootWarren),
        Just(Scheme::DpdVv),
        Just(Scheme::Shardlow),
        (0u32..12).prop_map(Scheme::Tethers),
    ]
}

/// Everything the builder takes besides the scene.
#[derive(Clone, Copy, Debug)]
struct Knobs {
    dt: f64,
    skin: f64,
    seed: u64,
    threads: usize,
    max_step: Option<f64>,
    runaway: Option<f64>,
    scheme: Scheme,
    steps: usize,
}

fn knobs() -> impl Strategy<Value = Knobs> {
    (
        mostly(0.001..0.05),
        mostly(0.0..0.6),
        any::<u64>(),
        prop_oneof![4 => Just(1usize), 1 => Just(0usize), 1 => Just(2usize)],
        prop::option::of(wild()),
        prop::option::of(prop_oneof![mostly(1.0..20.0), Just(f64::INFINITY)]),
        scheme(),
        0usize..6,
    )
        .prop_map(
            |(dt, skin, seed, threads, max_step, runaway, scheme, steps)| Knobs {
                dt,
                skin,
                seed,
                threads,
                max_step,
                runaway,
                scheme,
                steps,
            },
        )
}

/// Build with `knobs` and step; every failure must be a named error, and a run that steps
/// must hold finite positions.
fn exercise<D: Dim>(
    builder: SimulationBuilder<D>,
    k: Knobs,
) -> std::result::Result<(), TestCaseError> {
    let mut b = builder
        .dt(k.dt)
        .skin(k.skin)
        .seed(k.seed)
        .threads(k.threads);
    if let Some(m) = k.max_step {
        b = b.max_step_displacement(m);
    }
    if let Some(r) = k.runaway {
        b = b.temperature_runaway(r);
    }
    match k.scheme {
        Scheme::GrootWarren(lambda) => match GrootWarren::new(lambda) {
            Ok(i) => run(b.integrator(i), k.steps),
            Err(e) => named(&e),
        },
        Scheme::DpdVv => run(b.integrator(DpdVv::new()), k.steps),
        Scheme::Shardlow => run(b.integrator(Shardlow::new()), k.steps),
        Scheme::Tethers(n) => match TetherSplit::new(Shardlow::new(), n) {
            Ok(i) => run(b.integrator(i), k.steps),
            Err(e) => named(&e),
        },
    }
}

fn run<D: Dim>(
    builder: SimulationBuilder<D>,
    steps: usize,
) -> std::result::Result<(), TestCaseError> {
    let mut sim = match builder.build() {
        Ok(sim) => sim,
        Err(e) => return named(&e),
    };
    for _ in 0..steps {
        match sim.step() {
            Ok(()) => {
                let p = sim.particles();
                prop_assert!(p.positions().iter().all(|r| r.is_finite()));
                prop_assert!(p.velocities().iter().all(|v| v.is_finite()));
            }
            Err(e) => {
                // a run that goes wrong stops with a named error (Unstable, mostly)
                named(&e)?;
                break;
            }
        }
    }
    Ok(())
}

/// The fluid of a case: box side, density (capped at 600 particles), temperature, mass.
#[derive(Clone, Copy, Debug)]
struct FluidSpec {
    side: [f64; 3],
    density: f64,
    kbt: f64,
    mass: f64,
    a: f64,
    sigma: f64,
    seed: u64,
}

fn fluid_spec() -> impl Strategy<Value = FluidSpec> {
    (
        [mostly(2.0..9.0), mostly(2.0..9.0), mostly(2.0..9.0)],
        prop_oneof![4 => 0.0..5.0f64, 1 => wild()],
        mostly(0.0..2.0),
        mostly(0.5..2.0),
        mostly(0.0..40.0),
        mostly(0.0..5.0),
        any::<u64>(),
    )
        .prop_map(|(side, density, kbt, mass, a, sigma, seed)| FluidSpec {
            side,
            density,
            kbt,
            mass,
            a,
            sigma,
            seed,
        })
}

/// Particles asked for: `density` times the volume, at most 600 (0 for a density that is not
/// finite and positive).
fn particle_count<D: Dim>(spec: &FluidSpec) -> usize {
    let volume: f64 = spec.side.iter().take(D::D).product();
    let n = spec.density * volume;
    if n.is_finite() && n > 0.0 {
        n.round().min(600.0) as usize
    } else {
        0
    }
}

fn lengths<D: Dim>(side: &[f64; 3]) -> Vect<D> {
    Vect::<D>::from_fn(|a| side[a])
}

/// A periodic or sheared fluid simulation from `spec` and `knobs`.
fn fluid_case<D: Dim>(
    spec: FluidSpec,
    protocol: Option<ShearProtocol>,
    k: Knobs,
) -> std::result::Result<(), TestCaseError> {
    let n = particle_count::<D>(&spec);
    let _case = watchdog::case(format!("fluid {}D {spec:?} {protocol:?} {k:?}", D::D));
    let c = match PairCoefficients::from_sigma_kbt(spec.a, spec.sigma, spec.kbt) {
        Ok(c) => c,
        Err(e) => return named(&e),
    };
    let force: Dpd<WeightSHalf, OneSpecies> = match Dpd::new(WeightSHalf, OneSpecies(c), 1.0) {
        Ok(f) => f,
        Err(e) => return named(&e),
    };
    let l = lengths::<D>(&spec.side);
    match protocol {
        None => match Periodic::<D>::new(l) {
            Ok(b) => match Particles::random_fluid(&b, n, spec.kbt, spec.mass, spec.seed) {
                Ok(p) => exercise(SimulationBuilder::new(b, p, force), k)?,
                Err(e) => named(&e)?,
            },
            Err(e) => named(&e)?,
        },
        Some(pr) => match LeesEdwards::<D>::new(l, pr) {
            Ok(b) => match Particles::random_fluid(&b, n, spec.kbt, spec.mass, spec.seed) {
                Ok(mut p) => {
                    p.add_streaming_velocity(&b);
                    exercise(SimulationBuilder::new(b, p, force), k)?
                }
                Err(e) => named(&e)?,
            },
            Err(e) => named(&e)?,
        },
    }
    within_bound(n, "fluid")
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn boxes_and_clocks(
        l2 in vec2(wild()),
        l3 in vec3(wild()),
        cube in wild(),
        pr in protocol(),
        t in wild(),
        dt in wild(),
    ) {
        let _case = watchdog::case(format!("boxes {l2} {l3} {cube} {pr:?} {t} {dt}"));
        for r in [Periodic::<D2>::new(l2).map(|b| b.lengths().extend(1.0)),
                  Periodic::<D3>::new(l3).map(|b| b.lengths()),
                  Periodic::<D3>::cube(cube).map(|b| b.lengths())] {
            match r {
                Ok(l) => prop_assert!(l.is_finite() && l.min_element() > 0.0),
                Err(e) => named(&e)?,
            }
        }
        match LeesEdwards::<D2>::new(l2, pr) {
            Ok(mut b) => {
                match b.set_time(t) {
                    Ok(()) => prop_assert!(b.image_offset().is_finite() && b.time() == t),
                    Err(e) => named(&e)?,
                }
                prop_assert!(b.image_offset().is_finite());
                if dt.is_finite() && dt > 0.0 && dt < 1e6 {
                    b.advance(dt);
                }
                // within [-L_x/2, L_x/2), and never more than one length (subnormal sides
                // round); a clock advanced past an overflowing displacement has a NaN offset,
                // which a simulation's guard reports as Unstable at that step
                if (b.strain() * b.lengths().y).is_finite() {
                    prop_assert!(b.image_offset().abs() <= b.lengths().x);
                } else {
                    prop_assert!(b.image_offset().is_nan());
                }
            }
            Err(e) => named(&e)?,
        }
        within_bound(0, "boxes")?;
    }

    #[test]
    fn coefficients_and_species_tables(
        a in wild(), sigma in wild(), gamma in wild(), kbt in wild(),
        n in prop_oneof![3 => 0usize..12, 1 => 0usize..70_000, 1 => any::<usize>()],
        sets in prop::collection::vec((0usize..14, 0usize..14, wild(), wild(), wild()), 0..8),
        lookups in prop::collection::vec((any::<u16>(), 0u16..16), 0..8),
    ) {
        let _case = watchdog::case(format!("coefficients {a} {sigma} {gamma} {kbt} {n}"));
        for r in [PairCoefficients::from_sigma_kbt(a, sigma, kbt),
                  PairCoefficients::from_gamma_kbt(a, gamma, kbt),
                  PairCoefficients::checked(a, gamma, sigma, kbt)] {
            match r {
                Ok(c) => {
                    prop_assert!(c.validate().is_ok(), "{c:?}");
                    prop_assert!(c.kbt().is_finite());
                }
                Err(e) => named(&e)?,
            }
        }
        let base = PairCoefficients::from_sigma_kbt(25.0, 3.0, 1.0).expect("base");
        match SpeciesTable::new(n, base) {
            Ok(mut t) => {
                for (si, sj, a, g, s) in sets {
                    let c = PairCoefficients { a, gamma: g, sigma: s };
                    match t.set(si, sj, c) {
                        Ok(()) => prop_assert_eq!(t.pair(sj, si), Ok(c)),
                        Err(e) => named(&e)?,
                    }
                }
                for (si, sj) in lookups {
                    let c = Coefficients::get(&t, si, sj);
                    match t.pair(si as usize, sj as usize) {
                        Ok(p) => prop_assert_eq!(p, c),
                        Err(e) => {
                            named(&e)?;
                            prop_assert!(c.a.is_nan());
                        }
                    }
                }
                match t.validate() {
                    Ok(()) => prop_assert!(Dpd::<WeightS2, SpeciesTable>::new(WeightS2, t, 1.0).is_ok()),
                    Err(e) => {
                        named(&e)?;
                        prop_assert!(Dpd::<WeightS2, SpeciesTable>::new(WeightS2, t, 1.0).is_err());
                    }
                }
            }
            Err(e) => named(&e)?,
        }
        within_bound(0, "species table")?;
    }

    #[test]
    fn forces_weights_and_integrator_parameters(
        s in wild(), rc in wild(), lambda in wild(), substeps in any::<u32>(),
        h in wild(), m in wild(), dt in wild(), tol in wild(),
        params in (wild(), wild(), wild(), wild(), wild()),
    ) {
        let _case = watchdog::case(format!("forces {s} {rc} {lambda} {params:?}"));
        if let Err(e) = WeightGeneral::new(s) { named(&e)?; }
        let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c");
        if let Err(e) = Dpd::<WeightSHalf, OneSpecies>::new(WeightSHalf, OneSpecies(c), rc) {
            named(&e)?;
        }
        if let Err(e) = GrootWarren::new(lambda) { named(&e)?; }
        if let Err(e) = TetherSplit::new(Shardlow::new(), substeps) { named(&e)?; }
        match TetherSplit::<Shardlow>::substeps_for(h, m, dt, tol) {
            Ok(n) => prop_assert!(n >= 1),
            Err(e) => named(&e)?,
        }
        let (a, sigma, kbt, s, rc) = params;
        let p = DpdParams { a, sigma, kbt, s, rc };
        let steps = |seed: u64, force: Box<dyn PairKernel<D2>>| -> dpd_core::Result<()> {
            let b = Periodic::<D2>::cube(6.0)?;
            let particles = Particles::random_fluid(&b, 100, 1.0, 1.0, seed)?;
            let mut sim = SimulationBuilder::new(b, particles, force).threads(1).build()?;
            sim.step()?;
            sim.step()
        };
        match p.kernel::<D2>() {
            Ok(force) => match steps(3, force) {
                Ok(()) => {}
                Err(e) => named(&e)?,
            },
            Err(e) => named(&e)?,
        }
        within_bound(100, "forces")?;
    }

    #[test]
    fn site_layouts_inertia_rotors_and_fits(
        side in wild(), radius in wild(), r_h in wild(), min_sep in wild(),
        n in prop_oneof![4 => 0usize..40, 1 => 0usize..5000, 1 => any::<usize>()],
        offsets2 in prop::collection::vec(vec2(mostly(-0.5..0.5)), 0..12),
        offsets3 in prop::collection::vec(vec3(mostly(-0.5..0.5)), 0..12),
        masses in prop::collection::vec(mostly(0.1..3.0), 0..14),
        inertia in vec3(mostly(0.0..2.0)),
        q in (wild(), wild(), wild(), wild()),
        w in vec3(wild()),
        positions in prop::collection::vec(vec3(mostly(-1.0..1.0)), 0..12),
    ) {
        let _case = watchdog::case(format!("layouts {side} {radius} {n} {offsets2:?}"));
        let mut layouts2 = Vec::new();
        for r in [SiteLayout::square(side), SiteLayout::polygon(n, radius),
                  SiteLayout::ring(radius),
                  SiteLayout::with_hydrodynamic_radius(r_h).map(|(l, _)| l),
                  SiteLayout::from_offsets(offsets2.clone()),
                  SiteLayout::with_min_separation(offsets2, min_sep)] {
            match r {
                Ok(l) => layouts2.push(l),
                Err(e) => named(&e)?,
            }
        }
        let mut layouts3 = Vec::new();
        for r in [SiteLayout::<D3>::tetrahedron(radius), SiteLayout::octahedron(radius),
                  SiteLayout::icosahedron(radius), SiteLayout::from_offsets(offsets3)] {
            match r {
                Ok(l) => layouts3.push(l),
                Err(e) => named(&e)?,
            }
        }
        for l in &layouts2 {
            prop_assert!(!l.is_empty() && l.len() <= dpd_core::bodies::MAX_SITES);
            prop_assert!(l.offsets().iter().all(|b| b.is_finite()));
            prop_assert!(l.max_radius().is_finite());
            let m: Vec<f64> = masses.iter().copied().cycle().take(l.len()).collect();
            match l.inertia(&m) {
                Ok(i) => prop_assert!(i.moments.is_finite() && i.moments >= 0.0),
                Err(e) => named(&e)?,
            }
        }
        for l in &layouts3 {
            prop_assert!(l.offsets().iter().all(|b| b.is_finite()));
            match l.inertia(&masses) {
                Ok(i) => prop_assert!(i.moments.is_finite() && i.moments.min_element() >= 0.0),
                Err(e) => named(&e)?,
            }
            let pts: Vec<DVec3> = positions.iter().copied().take(l.len()).collect();
            let wts: Vec<f64> = masses.iter().copied().take(l.len()).collect();
            match best_rigid_fit::<D3>(l.offsets(), &pts, &wts) {
                Ok(fit) => prop_assert!(D3::is_unit(fit.rotation)),
                Err(e) => named(&e)?,
            }
        }
        let orientation = DQuat::from_xyzw(q.0, q.1, q.2, q.3);
        match Rotor::<D3>::new(inertia, orientation, w) {
            Ok(mut r) => {
                r.drift(0.01);
                prop_assert!(r.angular_momentum().is_finite());
            }
            Err(e) => named(&e)?,
        }
        within_bound(0, "layouts")?;
    }

    #[test]
    fn grids_lists_and_observers(
        l in vec3(wild()), range in wild(), skin in wild(),
        n in prop_oneof![3 => 0usize..10_000, 1 => any::<usize>()],
        dq in wild(), q_max in wild(), bins in any::<usize>(), ly in wild(),
        threads in any::<usize>(),
        samples in prop::collection::vec(-1e3..1e3f64, 0..50), blocks in any::<usize>(),
    ) {
        let _case = watchdog::case(format!("grids {l} {range} {skin} {n} {dq} {q_max}"));
        match CellGrid::<D3>::new(l, range, n) {
            Ok(g) => {
                prop_assert!(g.n_cells() <= (4 * n.min(usize::MAX / 8)).max(4096), "{g:?}");
                prop_assert!(g.stencil_rows(g.n_cells()).is_err());
            }
            Err(e) => named(&e)?,
        }
        match Periodic::<D3>::new(l) {
            Ok(b) => {
                if let Err(e) = VerletList::new(&b, range, skin) { named(&e)?; }
                let c = PairCoefficients::from_sigma_kbt(25.0, 3.0, 1.0).expect("c");
                let force: Dpd<WeightS2, OneSpecies> =
                    Dpd::new(WeightS2, OneSpecies(c), 1.0).expect("force");
                if let Err(e) = Interactions::new(Box::new(force), &SimBox::from(b), skin) {
                    named(&e)?;
                }
                if let Err(e) = RadialDistribution::new(&b, dq, q_max) { named(&e)?; }
            }
            Err(e) => named(&e)?,
        }
        if let Err(e) = VelocityProfile::new(bins, ly) { named(&e)?; }
        if let Err(e) = Threads::new(threads) { named(&e)?; }
        let mut s = BlockAverage::new();
        samples.iter().for_each(|&x| s.push(x));
        let e = s.estimate(blocks);
        prop_assert!(e.blocks <= samples.len());
        prop_assert_eq!(e.stderr.is_some(), e.blocks >= 2);
        prop_assert!(!e.to_string().contains("NaN"), "{e}");
        within_bound(0, "grids")?;
    }

    #[test]
    fn particles_from_wild_values(
        pos in vec3(wild()), vel in vec3(wild()), mass in wild(), species in any::<u16>(),
        spec in fluid_spec(),
    ) {
        let _case = watchdog::case(format!("particles {pos} {vel} {mass} {spec:?}"));
        let mut p = Particles::<D3>::new();
        match p.push(pos, vel, mass, species) {
            Ok(id) => prop_assert_eq!(p.index_of(id), Some(0)),
            Err(e) => named(&e)?,
        }
        let n = particle_count::<D2>(&spec);
        match Periodic::<D2>::new(lengths::<D2>(&spec.side)) {
            Ok(b) => match Particles::random_fluid(&b, n, spec.kbt, spec.mass, spec.seed) {
                Ok(f) => {
                    prop_assert_eq!(f.len(), n);
                    prop_assert!(f.check_inside(&b).is_ok());
                }
                Err(e) => named(&e)?,
            },
            Err(e) => named(&e)?,
        }
        within_bound(n, "particles")?;
    }

    #[test]
    fn periodic_fluids_build_and_step_or_refuse(spec in fluid_spec(), k in knobs()) {
        fluid_case::<D2>(spec, None, k)?;
    }

    #[test]
    fn sheared_fluids_build_and_step_or_refuse(
        spec in fluid_spec(), pr in protocol(), k in knobs(), three in any::<bool>(),
    ) {
        if three {
            fluid_case::<D3>(spec, Some(pr), k)?;
        } else {
            fluid_case::<D2>(spec, Some(pr), k)?;
        }
    }

    #[test]
    fn species_mixtures_build_and_step_or_refuse(
        n_species in 1usize..6,
        entries in prop::collection::vec((0usize..6, 0usize..6, mostly(0.0..40.0), mostly(1.0..5.0)), 0..6),
        species in prop::collection::vec(0u16..8, 1..200),
        kbt in mostly(0.5..1.5),
        k in knobs(),
    ) {
        let _case = watchdog::case(format!("mixture {n_species} {entries:?} {kbt} {k:?}"));
        let base = PairCoefficients::from_sigma_kbt(25.0, 3.0, 1.0).expect("base");
        let mut table = SpeciesTable::new(n_species, base).expect("table");
        for (si, sj, a, sigma) in entries {
            match PairCoefficients::from_sigma_kbt(a, sigma, kbt) {
                Ok(c) => if let Err(e) = table.set(si, sj, c) { named(&e)?; },
                Err(e) => named(&e)?,
            }
        }
        match Dpd::<WeightS2, SpeciesTable>::new(WeightS2, table, 1.0) {
            Ok(force) => {
                let b = Periodic::<D2>::cube(7.0).expect("box");
                let mut p = Particles::random_fluid(&b, 0, 1.0, 1.0, 1).expect("empty");
                for (k, &s) in species.iter().enumerate() {
                    let r = DVec2::new((k % 14) as f64 * 0.5 + 0.1, (k / 14) as f64 * 0.5 + 0.1);
                    p.push(r, DVec2::new(0.1, -0.2), 1.0, s).expect("push");
                }
                exercise(SimulationBuilder::new(b, p, force), k)?;
            }
            Err(e) => named(&e)?,
        }
        within_bound(species.len(), "mixture")?;
    }

    #[test]
    fn suspensions_of_random_bodies_build_and_step_or_refuse(
        sites in prop::collection::vec(vec2(mostly(-0.4..0.4)), 1..8),
        centre in vec2(mostly(0.0..7.0)),
        angle in wild(),
        stiffness in mostly(100.0..5000.0),
        policy in prop::bool::ANY,
        frozen in prop::bool::ANY,
        kbt in mostly(0.5..1.5),
        mass in mostly(0.5..2.0),
        k in knobs(),
    ) {
        let _case = watchdog::case(format!("body {sites:?} {centre} {angle} {stiffness} {k:?}"));
        let b = Periodic::<D2>::cube(7.0).expect("box");
        let mut p = Particles::random_fluid(&b, 150, 1.0, 1.0, 5).expect("fluid");
        let rotation = DVec2::from_angle(if angle.is_finite() { angle } else { 0.0 });
        let rotation = if angle.is_nan() { DVec2::new(angle, 0.0) } else { rotation };
        let force: Dpd<WeightSHalf, OneSpecies> = Dpd::new(
            WeightSHalf,
            OneSpecies(PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c")),
            1.0,
        )
        .expect("force");
        let layout = match SiteLayout::from_offsets(sites) {
            Ok(l) => l,
            Err(e) => return named(&e),
        };
        if frozen {
            match FrozenColloid::attach(&mut p, &b, FrozenColloidSpec { layout, centre, rotation, kbt, mass, species: 1, group: 1, seed: 9 }) {
                Ok(body) => exercise(
                    SimulationBuilder::new(b, p, force).bodies(FrozenColloids::new(vec![body])),
                    k,
                )?,
                Err(e) => named(&e)?,
            }
        } else {
            let policy = if policy { SitePolicy::Balanced } else { SitePolicy::NewtonEuler };
            match SpringColloid::attach(
                &mut p,
                &b,
                SpringColloidSpec { layout, centre, rotation, stiffness, policy, kbt, mass, species: 1, seed: 9 },
            ) {
                Ok(body) => exercise(
                    SimulationBuilder::new(b, p, force).bodies(SpringColloids::new(vec![body])),
                    k,
                )?,
                Err(e) => named(&e)?,
            }
        }
        within_bound(160, "suspension")?;
    }
}
