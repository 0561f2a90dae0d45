//! A sheared suspension of colloids in the paper's 2D fluid: the scene and the measurements
//! shared by `shear_temperature` (Fig. 5), `suspension_viscosity` (Fig. 6) and `paper`.

use super::colloid::{Model, Setup, Shape};
use super::progress;
use dpd_core::bodies::{
    frozen_suspension, spring_suspension, Bodies, Constraint, RigidBody, SiteLayout,
};
use dpd_core::forces::ForceVisitor;
use dpd_core::geometry::{Vect, D2};
use dpd_core::observe::{kinetic_temperature, kinetic_temperature_where, VelocityProfile};
use dpd_core::prelude::*;

/// One sheared-suspension run (2D, Lees-Edwards, flow along x, gradient along y): the
/// one-colloid scene's settings (`scene.dim` is 2, `scene.rdf` unused) plus the shear and the
/// number of colloids.
#[derive(Clone, Copy, Debug)]
pub struct ShearRun {
    pub scene: Setup,
    /// Imposed shear rate `U / L`.
    pub rate: f64,
    pub n_colloids: usize,
    /// Smallest distance between two colloid centres at the start.
    pub min_distance: f64,
}

/// The sampled series of one run.
pub struct Sheared {
    pub kbt_domain: BlockAverage,
    pub kbt_solvent: BlockAverage,
    pub kbt_constituents: BlockAverage,
    /// `P_xy` with the full virial (pairs, tethers or constraint forces).
    pub pxy: BlockAverage,
    pub profile: VelocityProfile,
    pub n_particles: usize,
}

impl Sheared {
    /// `eta = -<P_xy> / rate` with its block-averaged standard error.
    pub fn viscosity(&self, rate: f64, blocks: usize) -> Estimate {
        let e = self.pxy.estimate(blocks);
        Estimate {
            mean: -e.mean / rate,
            stderr: e.stderr.map(|se| se / rate.abs()),
            blocks: e.blocks,
        }
    }
}

struct Sampler {
    every: u64,
    out: Sheared,
}

impl<B: Boundary<D2>> Observer<D2, B> for Sampler {
    fn interval(&self) -> u64 {
        self.every
    }
    fn observe(&mut self, s: &Snapshot<'_, D2, B>) -> Result<()> {
        let (p, b) = (s.particles, s.boundary);
        self.out.kbt_domain.push(kinetic_temperature(p, b));
        self.out
            .kbt_solvent
            .push(kinetic_temperature_where(p, b, |sp| sp == 0));
        self.out
            .kbt_constituents
            .push(kinetic_temperature_where(p, b, |sp| sp == 1));
        self.out.pxy.push(pressure_tensor(p, b, s.pair)[0][1]);
        self.out.profile.sample(p);
        Ok(())
    }
}

/// Start every particle and body on the streaming profile, so that the start-up of the shear
/// flow (a diffusion time `L^2 n / eta`, about 130 time units in the paper's box) is skipped.
fn stream<T: RigidBody<D2>>(
    particles: &mut Particles<D2>,
    bodies: &mut [T],
    centre: impl Fn(&T) -> Vect<D2>,
    boundary: &LeesEdwards<D2>,
) {
    particles.add_streaming_velocity(boundary);
    for b in bodies.iter_mut() {
        let u = boundary.streaming_velocity(centre(b));
        b.boost(u);
    }
}

struct Visit(ShearRun);

impl ForceVisitor<D2> for Visit {
    type Output = Result<Sheared>;
    fn visit<F: PairForce<D2>>(self, force: F) -> Result<Sheared> {
        let s = self.0;
        let boundary = LeesEdwards::<D2>::steady(s.scene.l, s.rate)?;
        let layout: SiteLayout<D2> = s.scene.shape.layout2()?;
        match s.scene.model {
            Model::Spring(policy) => {
                let scene = spring_suspension(
                    &boundary,
                    s.scene.density,
                    s.n_colloids,
                    &layout,
                    s.min_distance,
                    s.scene.stiffness,
                    policy,
                    s.scene.kbt,
                    s.scene.seed,
                )?;
                start(s, boundary, force, scene, |b| b.centre())
            }
            Model::Frozen => {
                let scene = frozen_suspension(
                    &boundary,
                    s.scene.density,
                    s.n_colloids,
                    &layout,
                    s.min_distance,
                    s.scene.kbt,
                    s.scene.seed,
                )?;
                start(s, boundary, force, scene, |b| b.centre())
            }
        }
    }
}

/// Put the scene on the streaming profile and sample it.
fn start<F: PairForce<D2>, T: RigidBody<D2>>(
    s: ShearRun,
    boundary: LeesEdwards<D2>,
    force: F,
    (mut particles, mut bodies): (Particles<D2>, Bodies<T>),
    centre: impl Fn(&T) -> Vect<D2>,
) -> Result<Sheared> {
    stream(&mut particles, &mut bodies.bodies, centre, &boundary);
    sample(s, boundary, particles, force, bodies)
}

fn sample<F: PairForce<D2>, C: Constraint<D2>>(
    s: ShearRun,
    boundary: LeesEdwards<D2>,
    particles: Particles<D2>,
    force: F,
    bodies: C,
) -> Result<Sheared> {
    let n_particles = particles.len();
    let mut sim = SimulationBuilder::new(boundary, particles, force)
        .bodies(bodies)
        .dt(s.scene.dt)
        .seed(s.scene.seed)
        .build()?;
    run_ticking(&mut sim, s.scene.equilibrate, &mut [])?;
    let mut sampler = Sampler {
        every: s.scene.every.max(1),
        out: Sheared {
            kbt_domain: BlockAverage::new(),
            kbt_solvent: BlockAverage::new(),
            kbt_constituents: BlockAverage::new(),
            pxy: BlockAverage::new(),
            profile: VelocityProfile::new(20, s.scene.l)?,
            n_particles,
        },
    };
    run_ticking(&mut sim, s.scene.steps, &mut [&mut sampler])?;
    Ok(sampler.out)
}

/// Run `steps` steps in chunks, counting them on the progress bar.
pub fn run_ticking<D: Dim, B: Boundary<D>, F: PairForce<D>, I: Integrator<D>, C: Constraint<D>>(
    sim: &mut Simulation<D, B, F, I, C>,
    steps: u64,
    observers: &mut [&mut dyn Observer<D, B>],
) -> Result<()> {
    const CHUNK: u64 = 1000;
    let mut done = 0;
    while done < steps {
        let n = CHUNK.min(steps - done);
        sim.run(n, observers)?;
        progress::tick(n);
        done += n;
    }
    Ok(())
}

/// Run one sheared suspension with the paper's fluid at `s.scene.kbt`.
pub fn run(s: ShearRun) -> Result<Sheared> {
    let params = DpdParams {
        kbt: s.scene.kbt,
        ..DpdParams::paper()
    };
    params.dispatch::<D2, _>(Visit(s)).and_then(|r| r)
}

/// Number of colloids of radius `r` that make area fraction `phi` in area `area`
/// (`phi = N_c pi r^2 / A`, rounded to the nearest whole colloid).
pub fn colloids_for(phi: f64, r: f64, area: f64) -> usize {
    (phi * area / (std::f64::consts::PI * r * r)).round() as usize
}

/// Area fraction of `n` colloids of radius `r` in area `area`.
pub fn area_fraction(n: usize, r: f64, area: f64) -> f64 {
    n as f64 * std::f64::consts::PI * r * r / area
}

/// Flags shared by the suspension examples (`shear_temperature`, `suspension_viscosity`,
/// `paper`); `steps` is the default number of production steps per run.
pub fn suspension_flags(steps: &'static str) -> Vec<super::Flag> {
    use super::flag;
    let mut spec = super::run_flags(steps);
    spec.extend([
        flag("box", "10", "side of the square box"),
        flag(
            "shape",
            "paper",
            "colloid sites: paper (square of side 0.25) | ring:N:RADIUS | rh:R_H (calibrated ring of hydrodynamic radius R_H)",
        ),
        flag(
            "r-eff",
            "",
            "exclusion radius per kBT, comma-separated (default: measured by a single-colloid RDF run)",
        ),
        flag("rdf-steps", "30000", "steps of the RDF run that measures r_eff"),
        flag("quiet", "false", "no progress bar"),
    ]);
    spec
}

/// The values of [`suspension_flags`].
#[derive(Clone, Debug)]
pub struct Study {
    pub steps: u64,
    pub equilibrate: u64,
    pub seed: u64,
    pub l: f64,
    pub stiffness: f64,
    pub shape: Shape,
    pub every: u64,
    pub blocks: usize,
    pub r_eff: Vec<f64>,
    pub rdf_steps: u64,
}

impl Study {
    /// Read the flags.
    pub fn from_flags(f: &super::Flags) -> Study {
        Study {
            steps: f.get("steps"),
            equilibrate: f.get("equilibrate"),
            seed: f.get("seed"),
            l: f.get("box"),
            stiffness: f.get("stiffness"),
            shape: Shape::parse(&f.get::<String>("shape")),
            every: f.get::<u64>("sample-every").max(1),
            blocks: f.get("blocks"),
            r_eff: f
                .opt("r-eff")
                .map_or_else(Vec::new, |s| super::parse_list(&s, "r-eff")),
            rdf_steps: f.get("rdf-steps"),
        }
    }

    /// The exclusion radius at the `k`-th temperature `kbt`: from `--r-eff`, or measured with
    /// the balanced spring colloid (the one radius that defines phi for every model).
    pub fn exclusion_radius(&self, k: usize, kbt: f64) -> f64 {
        if let Some(&r) = self.r_eff.get(k).or(self.r_eff.last()) {
            return r;
        }
        progress::message(&format!("RDF for r_eff at kBT = {kbt}"));
        super::colloid::exclusion_radius(
            kbt,
            Model::Spring(dpd_core::bodies::SitePolicy::Balanced),
            self.shape,
            self.rdf_steps,
            self.seed,
        )
    }

    /// Where r_eff comes from, for the printout.
    pub fn r_eff_source(&self) -> &'static str {
        if self.r_eff.is_empty() {
            "measured"
        } else {
            "given"
        }
    }

    /// Steps one r_eff measurement takes (0 when given by a flag).
    pub fn rdf_cost(&self) -> u64 {
        if self.r_eff.is_empty() {
            self.rdf_steps + 1000
        } else {
            0
        }
    }

    /// One run of `n_colloids` colloids of `model` at `kbt` and `rate`, colloid centres at
    /// least `2 r_eff` apart at the start.
    pub fn run(
        &self,
        kbt: f64,
        rate: f64,
        model: Model,
        n_colloids: usize,
        r_eff: f64,
    ) -> ShearRun {
        let mut scene = Setup::paper(
            kbt,
            self.steps,
            self.seed.wrapping_add(1000 * n_colloids as u64),
            model,
            false,
        );
        scene.l = self.l;
        scene.equilibrate = self.equilibrate;
        scene.stiffness = self.stiffness;
        scene.shape = self.shape;
        scene.every = self.every;
        ShearRun {
            scene,
            rate,
            n_colloids,
            min_distance: 2.0 * r_eff,
        }
    }

    /// Box area.
    pub fn area(&self) -> f64 {
        self.l * self.l
    }
}
