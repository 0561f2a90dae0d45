//! One colloid in the paper's fluid: the scene and the measurements shared by the
//! `single_colloid` (Fig. 3) and `colloid_rdf` (Fig. 4) examples.

use super::{fail, flag, Flag, Flags};
use dpd_core::bodies::{
    Constraint, FrozenColloid, FrozenColloids, RigidDim, SiteLayout, SitePolicy, SpringColloid,
    SpringColloids,
};
use dpd_core::forces::ForceVisitor;
use dpd_core::observe::{
    kinetic_temperature, kinetic_temperature_where, BlockAverage, RadialDistribution,
};
use dpd_core::prelude::*;
use std::fmt::Write as _;

/// The body model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Model {
    /// Spring colloid with this site policy.
    Spring(SitePolicy),
    /// Frozen (rigid) colloid.
    Frozen,
}

impl Model {
    pub fn parse(s: &str) -> Model {
        match s {
            "spring" => Model::Spring(SitePolicy::Balanced),
            "spring-newton-euler" => Model::Spring(SitePolicy::NewtonEuler),
            "frozen" => Model::Frozen,
            m => fail(&format!(
                "unknown --model {m} (spring | spring-newton-euler | frozen)"
            )),
        }
    }

    /// The flag value that gives this model.
    pub fn name(&self) -> &'static str {
        match self {
            Model::Spring(SitePolicy::Balanced) => "spring",
            Model::Spring(SitePolicy::NewtonEuler) => "spring-newton-euler",
            Model::Frozen => "frozen",
        }
    }
}

/// The colloid's site layout: the paper's square, or a ring from `SiteLayout::polygon`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// 2D: four sites on a square of side 0.25 (the paper); 3D: an octahedron of six at the
    /// same distance from the centre.
    Paper,
    /// 2D only: `n` sites on a circle of this radius.
    Ring { n: usize, radius: f64 },
    /// 2D only: the calibrated ring with this hydrodynamic radius
    /// (`SiteLayout::with_hydrodynamic_radius`).
    Hydrodynamic(f64),
}

impl Shape {
    /// `paper`, `ring:N:RADIUS` or `rh:R_H`.
    pub fn parse(s: &str) -> Shape {
        if s == "paper" {
            return Shape::Paper;
        }
        let parts: Vec<&str> = s.split(':').collect();
        match parts.as_slice() {
            ["rh", r] => match r.parse() {
                Ok(r) => Shape::Hydrodynamic(r),
                _ => fail(&format!("cannot parse --shape {s} (rh:R_H)")),
            },
            ["ring", n, r] => match (n.parse(), r.parse()) {
                (Ok(n), Ok(radius)) => Shape::Ring { n, radius },
                _ => fail(&format!("cannot parse --shape {s} (ring:N:RADIUS)")),
            },
            _ => fail(&format!(
                "unknown --shape {s} (paper | ring:N:RADIUS | rh:R_H)"
            )),
        }
    }

    /// The text that [`Shape::parse`] reads back.
    pub fn name(&self) -> String {
        match self {
            Shape::Paper => "paper".into(),
            Shape::Ring { n, radius } => format!("ring:{n}:{radius}"),
            Shape::Hydrodynamic(r) => format!("rh:{r}"),
        }
    }

    /// The 2D layout.
    pub fn layout2(&self) -> Result<SiteLayout<dpd_core::geometry::D2>> {
        match *self {
            Shape::Paper => SiteLayout::square(dpd_core::bodies::PAPER_SQUARE_SIDE),
            Shape::Ring { n, radius } => SiteLayout::polygon(n, radius),
            Shape::Hydrodynamic(r) => SiteLayout::with_hydrodynamic_radius(r).map(|(l, _)| l),
        }
    }
}

/// Flags shared by the one-colloid examples.
pub fn colloid_flags(steps: &'static str) -> Vec<Flag> {
    let mut spec = vec![
        flag(
            "dim",
            "2",
            "2 (the paper's square of 4) or 3 (an octahedron of 6)",
        ),
        flag("box", "10", "side of the square or cube"),
        flag(
            "density",
            "4",
            "number density, colloid constituents included",
        ),
        flag(
            "kbt",
            "1",
            "temperature; gamma = sigma^2 / (2 kBT) with sigma = 3",
        ),
        flag("dt", "0.01", "time step"),
        flag("model", "spring", "spring | spring-newton-euler | frozen"),
    ];
    spec.extend(super::run_flags(steps));
    spec
}

/// One run's settings.
#[derive(Clone, Copy, Debug)]
pub struct Setup {
    pub dim: usize,
    pub l: f64,
    pub density: f64,
    pub kbt: f64,
    pub dt: f64,
    pub steps: u64,
    pub equilibrate: u64,
    pub seed: u64,
    pub stiffness: f64,
    pub model: Model,
    pub every: u64,
    pub rdf: bool,
    pub shape: Shape,
}

impl Setup {
    /// The paper's scene (2D, box 10, n = 4, dt = 0.01, H = 3000, its square colloid) at
    /// `kbt`, 2000 steps of equilibration, samples every 10 steps.
    pub fn paper(kbt: f64, steps: u64, seed: u64, model: Model, rdf: bool) -> Setup {
        Setup {
            dim: 2,
            l: 10.0,
            density: 4.0,
            kbt,
            dt: 0.01,
            steps,
            equilibrate: 2000,
            seed,
            stiffness: 3000.0,
            model,
            every: 10,
            rdf,
            shape: Shape::Paper,
        }
    }

    pub fn from_flags(f: &Flags, rdf: bool) -> Setup {
        Setup {
            dim: f.get("dim"),
            l: f.get("box"),
            density: f.get("density"),
            // colloid_rdf leaves --kbt empty to run both temperatures; it sets kbt per run
            kbt: f.opt("kbt").map_or(1.0, |_| f.get("kbt")),
            dt: f.get("dt"),
            steps: f.get("steps"),
            equilibrate: f.get("equilibrate"),
            seed: f.get("seed"),
            stiffness: f.get("stiffness"),
            model: Model::parse(&f.get::<String>("model")),
            every: f.get::<u64>("sample-every").max(1),
            rdf,
            shape: Shape::Paper,
        }
    }
}

/// What one run measured.
pub struct Measured {
    pub kbt_solvent: BlockAverage,
    pub kbt_constituents: BlockAverage,
    pub kbt_domain: BlockAverage,
    /// Per step: spring force on constituent 0 (x, y) and the sum over the body (x, y).
    pub spring: Vec<[f64; 4]>,
    /// Solvent around the body centre, and solvent around solvent.
    pub g_body: Vec<(f64, f64)>,
    pub g_fluid: Vec<(f64, f64)>,
    pub exclusion_radius: Option<f64>,
}

/// Read-only view of the one body, whatever its model.
trait OneBody<D: RigidDim>: Constraint<D> {
    fn centre(&self) -> Vect<D>;
    fn springs(&self) -> Option<(Vect<D>, Vect<D>)>;
}

impl<D: RigidDim> OneBody<D> for SpringColloids<D> {
    fn centre(&self) -> Vect<D> {
        self.bodies[0].centre()
    }
    fn springs(&self) -> Option<(Vect<D>, Vect<D>)> {
        let b = &self.bodies[0];
        Some((b.spring_forces()[0], b.spring_force_sum()))
    }
}

impl<D: RigidDim> OneBody<D> for FrozenColloids<D> {
    fn centre(&self) -> Vect<D> {
        self.bodies[0].centre()
    }
    fn springs(&self) -> Option<(Vect<D>, Vect<D>)> {
        None
    }
}

use dpd_core::geometry::Vect;

/// The colloid's layout: `shape` in 2D; in 3D six sites (an octahedron) at the same distance
/// from the centre as the paper's square's corners.
fn layout<D: RigidDim>(shape: Shape) -> Result<SiteLayout<D>> {
    let offsets: Vec<[f64; 3]> = if D::D == 2 {
        shape
            .layout2()?
            .offsets()
            .iter()
            .map(|o| [o.x, o.y, 0.0])
            .collect()
    } else {
        if shape != Shape::Paper {
            fail("--shape ring is 2D only");
        }
        SiteLayout::<dpd_core::geometry::D3>::octahedron(0.125 * 2f64.sqrt())?
            .offsets()
            .iter()
            .map(|o| [o.x, o.y, o.z])
            .collect()
    };
    SiteLayout::from_offsets(
        offsets
            .iter()
            .map(|o| Vect::<D>::from_fn(|a| o[a]))
            .collect(),
    )
}

pub struct Run<D: Dim>(pub Setup, pub std::marker::PhantomData<D>);

impl<D: RigidDim> ForceVisitor<D> for Run<D> {
    type Output = Result<Measured>;
    fn visit<F: PairForce<D>>(self, force: F) -> Result<Measured> {
        let s = self.0;
        let boundary = Periodic::<D>::cube(s.l)?;
        let n_total = (s.density * s.l.powi(D::D as i32)).round() as usize;
        let mut particles = Particles::<D>::new();
        let centre = Vect::<D>::splat(0.5 * s.l);
        let seed = s.seed ^ 0xC0;
        match s.model {
            Model::Spring(policy) => {
                let body = SpringColloid::attach(
                    &mut particles,
                    &boundary,
                    layout(s.shape)?,
                    centre,
                    D::IDENTITY,
                    s.stiffness,
                    policy,
                    s.kbt,
                    1.0,
                    1,
                    seed,
                )?;
                let n_body = body.members().len();
                particles.add_random_fluid(&boundary, n_total - n_body, s.kbt, 1.0, 0, s.seed)?;
                let mut bodies = SpringColloids { bodies: vec![body] };
                bodies.remove_drift(&mut particles);
                measure(s, boundary, particles, force, bodies)
            }
            Model::Frozen => {
                let body = FrozenColloid::attach(
                    &mut particles,
                    &boundary,
                    layout(s.shape)?,
                    centre,
                    D::IDENTITY,
                    s.kbt,
                    1.0,
                    1,
                    0,
                    seed,
                )?;
                let n_body = body.members().len();
                particles.add_random_fluid(&boundary, n_total - n_body, s.kbt, 1.0, 0, s.seed)?;
                let mut bodies = FrozenColloids { bodies: vec![body] };
                bodies.remove_drift(&mut particles);
                measure(s, boundary, particles, force, bodies)
            }
        }
    }
}

fn measure<D: RigidDim, F: PairForce<D>, C: OneBody<D>>(
    s: Setup,
    boundary: Periodic<D>,
    particles: Particles<D>,
    force: F,
    bodies: C,
) -> Result<Measured> {
    let mut sim = SimulationBuilder::new(boundary, particles, force)
        .bodies(bodies)
        .dt(s.dt)
        .seed(s.seed)
        .build()?;
    super::suspension::run_ticking(&mut sim, s.equilibrate, &mut [])?;
    let q_max = (0.5 * s.l).min(3.0);
    let mut rdf_body = RadialDistribution::<D>::new(&boundary, 0.01, q_max)?;
    let mut rdf_fluid = RadialDistribution::<D>::new(&boundary, 0.01, q_max)?;
    let mut m = Measured {
        kbt_solvent: BlockAverage::new(),
        kbt_constituents: BlockAverage::new(),
        kbt_domain: BlockAverage::new(),
        spring: Vec::new(),
        g_body: Vec::new(),
        g_fluid: Vec::new(),
        exclusion_radius: None,
    };
    let mut solvent = Vec::new();
    for k in 0..s.steps {
        sim.step()?;
        if k % 1000 == 999 {
            super::progress::tick(1000);
        }
        if let Some((f0, sum)) = sim.bodies().springs() {
            m.spring
                .push([f0.get(0), f0.get(1), sum.get(0), sum.get(1)]);
        }
        if k % s.every == 0 {
            let (p, b) = (sim.particles(), sim.boundary());
            m.kbt_solvent
                .push(kinetic_temperature_where(p, b, |sp| sp == 0));
            m.kbt_constituents
                .push(kinetic_temperature_where(p, b, |sp| sp == 1));
            m.kbt_domain.push(kinetic_temperature(p, b));
            if s.rdf {
                solvent.clear();
                solvent.extend(
                    p.positions()
                        .iter()
                        .zip(p.species())
                        .filter(|(_, &sp)| sp == 0)
                        .map(|(r, _)| *r),
                );
                rdf_body.sample(b, &[sim.bodies().centre()], solvent.iter().copied())?;
                if k % (10 * s.every) == 0 {
                    rdf_fluid.sample_pairs(b, &solvent)?;
                }
            }
        }
    }
    if s.rdf {
        m.g_body = rdf_body.g();
        m.g_fluid = rdf_fluid.g();
        m.exclusion_radius = rdf_body.exclusion_radius(dpd_core::observe::EXCLUSION_THRESHOLD);
    }
    Ok(m)
}

/// The block-averaged temperatures and spring-force statistics of one run.
pub struct Summary {
    pub kbt_solvent: dpd_core::observe::Estimate,
    pub kbt_constituents: dpd_core::observe::Estimate,
    pub kbt_domain: dpd_core::observe::Estimate,
    /// Spring force on constituent 0: mean and rms of x and y.
    pub spring_mean: [f64; 2],
    pub spring_rms: [f64; 2],
    /// Rms of the sum of the spring forces over the body, x and y.
    pub sum_rms: [f64; 2],
}

impl Measured {
    /// Reduce the series with `blocks` blocks for the error bars.
    pub fn summary(&self, blocks: usize) -> Summary {
        let (fx_mean, fx_rms) = mean_rms(self.spring.iter().map(|r| r[0]));
        let (fy_mean, fy_rms) = mean_rms(self.spring.iter().map(|r| r[1]));
        let (_, sx_rms) = mean_rms(self.spring.iter().map(|r| r[2]));
        let (_, sy_rms) = mean_rms(self.spring.iter().map(|r| r[3]));
        Summary {
            kbt_solvent: self.kbt_solvent.estimate(blocks),
            kbt_constituents: self.kbt_constituents.estimate(blocks),
            kbt_domain: self.kbt_domain.estimate(blocks),
            spring_mean: [fx_mean, fy_mean],
            spring_rms: [fx_rms, fy_rms],
            sum_rms: [sx_rms, sy_rms],
        }
    }
}

impl Summary {
    /// Add the summary's keys to `j`.
    pub fn write_json(&self, j: &mut super::Json) {
        let pair = |v: [f64; 2]| format!("[{}, {}]", v[0], v[1]);
        j.num("kbt_solvent", self.kbt_solvent.mean)
            .num(
                "kbt_solvent_stderr",
                self.kbt_solvent.stderr.unwrap_or(f64::NAN),
            )
            .num("kbt_constituents", self.kbt_constituents.mean)
            .num(
                "kbt_constituents_stderr",
                self.kbt_constituents.stderr.unwrap_or(f64::NAN),
            )
            .num("kbt_domain", self.kbt_domain.mean)
            .num(
                "kbt_domain_stderr",
                self.kbt_domain.stderr.unwrap_or(f64::NAN),
            )
            .raw("spring_force_mean", &pair(self.spring_mean))
            .raw("spring_force_rms", &pair(self.spring_rms))
            .raw("spring_sum_rms", &pair(self.sum_rms));
    }
}

impl Measured {
    /// The spring-force series as CSV: `step,fx,fy,sum_x,sum_y` (every `stride`-th step).
    pub fn spring_csv(&self, stride: usize) -> String {
        let mut csv = String::from("step,fx,fy,sum_x,sum_y\n");
        for (k, r) in self.spring.iter().enumerate().step_by(stride.max(1)) {
            let _ = writeln!(csv, "{k},{},{},{},{}", r[0], r[1], r[2], r[3]);
        }
        csv
    }

    /// The radial distributions as CSV: `q,g_colloid,g_solvent`.
    pub fn rdf_csv(&self) -> String {
        let mut csv = String::from("q,g_colloid,g_solvent\n");
        for ((q, gb), (_, gf)) in self.g_body.iter().zip(&self.g_fluid) {
            let _ = writeln!(csv, "{q},{gb},{gf}");
        }
        csv
    }
}

/// Mean and root mean square of a series.
fn mean_rms(x: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = x.clone().count().max(1) as f64;
    let mean = x.clone().sum::<f64>() / n;
    let rms = (x.map(|v| v * v).sum::<f64>() / n).sqrt();
    (mean, rms)
}

/// The exclusion radius of one colloid of `shape` and `model` at `kbt` (paper Fig. 4, eq. 25):
/// the smallest q with `g(q) >= EXCLUSION_THRESHOLD` (0.01) around the body centre, from a
/// single-colloid run of `steps` steps in the paper's box.
pub fn exclusion_radius(kbt: f64, model: Model, shape: Shape, steps: u64, seed: u64) -> f64 {
    let mut s = Setup::paper(kbt, steps, seed, model, true);
    s.equilibrate = 1000;
    s.shape = shape;
    run(s)
        .exclusion_radius
        .unwrap_or_else(|| fail("no exclusion radius: g(q) never reached the threshold"))
}

/// Run one colloid in 2D or 3D with the paper's fluid at `s.kbt`.
pub fn run(s: Setup) -> Measured {
    let params = DpdParams {
        kbt: s.kbt,
        ..DpdParams::paper()
    };
    let result = match s.dim {
        2 => params.dispatch::<dpd_core::geometry::D2, _>(Run(s, Default::default())),
        3 => params.dispatch::<dpd_core::geometry::D3, _>(Run(s, Default::default())),
        _ => fail("--dim must be 2 or 3"),
    };
    match result.and_then(|r| r) {
        Ok(m) => m,
        Err(e) => fail(&e.to_string()),
    }
}
