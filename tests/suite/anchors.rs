//! Absolute anchors: quantities the crate measures against values published by others, each
//! with its source, value and error bar beside the check (the other tests compare the crate
//! with itself: exact identities, conservation laws, its own longer runs).

use crate::common::*;
use dpd_core::prelude::*;

/// Run `builder` for `equilibrate` steps, then sample every 10 steps for `steps` steps.
fn sample<D: Dim>(
    builder: SimulationBuilder<D>,
    equilibrate: u64,
    steps: u64,
) -> RheologySampler<D> {
    let mut sim = builder.build().expect("sim");
    sim.run(equilibrate).expect("equilibrate");
    let sampler = sim.add(RheologySampler::<D>::new(10).expect("sampler"));
    sim.run(steps).expect("run");
    sim.remove(sampler).expect("sampler")
}

/// `|x - reference| < k` combined standard errors of the measurement and the reference.
fn agrees(label: &str, x: Estimate, reference: (f64, f64), k: f64) {
    let se = x.stderr.expect("20 blocks");
    let combined = (se * se + reference.1 * reference.1).sqrt();
    let z = (x.mean - reference.0) / combined;
    eprintln!(
        "{label}: {x}, reference {} +- {} (z = {z:+.2})",
        reference.0, reference.1
    );
    assert!(
        z.abs() < k,
        "{label}: {x}, reference {} +- {}",
        reference.0,
        reference.1
    );
}

/// The equation of state of the standard 3D DPD fluid of Groot and Warren (J. Chem. Phys. 107,
/// 4423, 1997): density 3, a = 25 (their a = 75 kBT / rho), sigma = 3, gamma = 4.5, kBT = 1,
/// r_c = 1, w_D = (1 - r)^2. Reference pressure: 23.636 +- 0.002, from the reference runs that
/// accompany Allen and Tildesley, *Computer Simulation of Liquids* (2nd ed., 2017; programs
/// github.com/Allen-Tildesley/examples, wiki page "Fortran Simulation DPD": T = 1, rho = 3,
/// a rho / T = 75: P = 23.637(2) with the Lowe-Andersen thermostat and 23.635(2) with
/// Shardlow's; here the mean of the two, with their error bar). Their revised equation of state
/// (Liyana-Arachchi et al., J. Chem. Phys. 142, 044902, 2015) gives 23.587 there. Groot and
/// Warren's own fit `p = rho kBT + alpha a rho^2`, alpha = 0.101 +- 0.001, gives 25.7 +- 0.2:
/// `(p - rho kBT) / (a rho^2)` is 0.0917 at rho = 3 in those runs and here, and nears 0.1 only
/// at higher densities (0.095 at rho = 4 and 0.097 at rho = 5, a rho / kBT = 75, in the same
/// table), so the fit is not the anchor at the standard density.
///
/// Shardlow's splitting, whose pair updates are exact (no thermostat bias in kBT), at dt =
/// 0.01 in a box of 6 (648 particles): the pressure agrees within 3 combined standard errors
/// (the error bar bounded by each test below). Measured with the `fluid` example (40,000 to 60,000 steps):
/// 23.642 +- 0.012 at dt = 0.005, 23.647 +- 0.006 at 0.01, 23.655 +- 0.008 at 0.02, 23.641 +-
/// 0.010 at 0.01 in a box of 8 (no finite-size effect at this precision); velocity Verlet and
/// Groot-Warren 0.65 at dt = 0.01 read 23.697 +- 0.010 and 23.671 +- 0.009, 0.25 % and 0.15 %
/// high, which is why the anchor is Shardlow's.
fn standard_fluid_pressure(steps: u64, max_se: f64) {
    let (b, p) = fluid::<D3>(6.0, 3.0, 1.0, 71);
    let builder = SimulationBuilder::new(b, p, standard_force(25.0))
        .integrator(Shardlow::new())
        .dt(0.01)
        .seed(72)
        .threads(1);
    let s = sample(builder, 2000, steps);
    let (pressure, kbt) = (s.pressure.estimate(20), s.kbt.estimate(20));
    eprintln!("{steps} steps: kBT {kbt}");
    let se = |e: Estimate| e.stderr.expect("20 blocks");
    assert!(
        se(pressure) < max_se,
        "pressure {pressure}: error bar too wide"
    );
    assert!((kbt.mean - 1.0).abs() < 5.0 * se(kbt), "kBT {kbt}");
    agrees(
        "3D standard fluid, pressure",
        pressure,
        (23.636, 0.002),
        3.0,
    );
}

/// 12,000 steps: the error bar of at most 0.03 (0.13 %) lets the check fail on a 0.4 % error
/// of the pressure (a 1 % error of kBT alone moves it by 0.03).
#[test]
fn the_standard_3d_fluid_has_the_published_pressure() {
    standard_fluid_pressure(12_000, 0.03);
}

/// 200,000 steps (`--ignored`; about 40 CPU-seconds): an error bar of at most 0.006.
#[test]
#[ignore = "long: about 40 CPU-seconds"]
fn the_standard_3d_fluid_has_the_published_pressure_to_0_03_percent() {
    standard_fluid_pressure(200_000, 0.006);
}

/// The dissipative viscosity of kinetic theory, `eta_D = (gamma rho^2 / 2) integral d^d r
/// w_D(r) r^2 <e_x^2 e_y^2>` (Marsh, Backx and Ernst, Phys. Rev. E 56, 1676, 1997; in 3D with
/// s = 2 it is Groot and Warren's `2 pi gamma rho^2 r_c^5 / 1575`, J. Chem. Phys. 107, 4423,
/// 1997), is exact for the stress an ideal gas (a = 0, uniform positions: g = 1) exerts the
/// instant it is put in an affine shear flow: the mean-field assumptions (g = 1, relative
/// velocities affine) hold exactly there. With `w_D = (1 - r)^s`:
///
/// - 2D: `eta_D = 3 pi gamma rho^2 / (4 (s + 1)(s + 2)(s + 3)(s + 4))`
/// - 3D: `eta_D = (2 pi gamma rho^2 / 15) 24 / ((s + 1)(s + 2)(s + 3)(s + 4)(s + 5))`
///
/// each times `(N - 1) / N` for `N` particles (the pair density of N uniform points). Measured
/// here: `-P_xy / rate` of the dissipative pair virial, at kBT = 0 (so that no thermal velocity
/// adds noise), across the Lees-Edwards faces with their velocity shift, averaged over 400
/// independent uniform configurations; within 4 standard errors of at most 0.2 %. (The
/// viscosity of the fluid in steady shear also carries the kinetic part and the correlations
/// that mean-field theory leaves out; docs/tests.md lists how far it is from the theory.)
fn instantaneous_dissipative_viscosity<D: Dim, W: dpd_core::forces::WeightFunction>(
    weight: W,
    l: f64,
    density: f64,
    gamma: f64,
) -> Estimate {
    use dpd_core::forces::{Interactions, PairContext, PairKernel, Pass};
    use dpd_core::noise::PairNoise;
    let rate = 0.5;
    let b = LeesEdwards::<D>::steady(l, rate).expect("box");
    let c = PairCoefficients {
        a: 0.0,
        gamma,
        sigma: 0.0,
    };
    let force: Dpd<W, OneSpecies, Off, Dissipative, Off> =
        Dpd::new(weight, OneSpecies(c), 1.0).expect("force");
    let sim_box: SimBox<D> = b.into();
    let n = (density * b.volume()).round() as usize;
    let mut eta = BlockAverage::new();
    for k in 0..400 {
        let mut p = Particles::random_fluid(&b, n, 0.0, 1.0, 100 + k).expect("gas");
        p.add_streaming_velocity(&b);
        let kernel: Box<dyn PairKernel<D>> = Box::new(force);
        let mut inter = Interactions::new(kernel, &sim_box, 0.3).expect("interactions");
        inter.refresh(&mut p, &sim_box, 0).expect("list");
        let ctx = PairContext::new(PairNoise::new(1), 0, 0.01);
        inter
            .compute(&mut p, None, &sim_box, &ctx, Pass::All, true)
            .expect("forces");
        eta.push(-inter.measure().virial[0][1] / (b.volume() * rate));
    }
    eta.estimate(20)
}

#[test]
fn an_ideal_gas_in_shear_exerts_the_kinetic_theory_dissipative_stress() {
    let pi = std::f64::consts::PI;
    let (gamma, rho2, rho3) = (4.5, 4.0, 3.0);
    let eta_2d = |s: f64| {
        3.0 * pi * gamma * rho2 * rho2 / (4.0 * (s + 1.0) * (s + 2.0) * (s + 3.0) * (s + 4.0))
    };
    let eta_3d = |s: f64| {
        2.0 * pi * gamma * rho3 * rho3 / 15.0 * 24.0
            / ((s + 1.0) * (s + 2.0) * (s + 3.0) * (s + 4.0) * (s + 5.0))
    };
    // Groot and Warren's form of the 3D s = 2 value
    assert!((eta_3d(2.0) - 2.0 * pi * gamma * rho3 * rho3 / 1575.0).abs() < 1e-12);
    let n2 = 4.0 * 20.0 * 20.0;
    let n3 = 3.0 * 8.0f64.powi(3);
    let cases = [
        (
            "2D, s = 1/2",
            instantaneous_dissipative_viscosity::<D2, _>(WeightSHalf, 20.0, rho2, gamma),
            eta_2d(0.5) * (n2 - 1.0) / n2,
        ),
        (
            "2D, s = 2",
            instantaneous_dissipative_viscosity::<D2, _>(WeightS2, 20.0, rho2, gamma),
            eta_2d(2.0) * (n2 - 1.0) / n2,
        ),
        (
            "3D, s = 2",
            instantaneous_dissipative_viscosity::<D3, _>(WeightS2, 8.0, rho3, gamma),
            eta_3d(2.0) * (n3 - 1.0) / n3,
        ),
    ];
    for (label, e, theory) in cases {
        let se = e.stderr.expect("20 blocks");
        assert!(se < 0.002 * theory, "{label}: {e}: error bar too wide");
        agrees(label, e, (theory, 0.0), 4.0);
    }
}
