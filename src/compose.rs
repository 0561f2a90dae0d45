//! Runtime composition: the integrator, the body model, the site layout, the weight exponent and
//! the boundary chosen by name (each a [`FromStr`] / [`Display`] enum whose text round-trips),
//! and the two types that carry a runtime choice into statically composed code:
//! [`AnyIntegrator`] and [`AnyBodies`]. A scene read from a file ([`crate::scene`]) is built
//! from these.
//!
//! ```
//! use dpd_core::compose::{BodyModel, IntegratorKind, LayoutKind};
//! let i: IntegratorKind = "shardlow-s1+tethers".parse()?;
//! assert_eq!(i.to_string(), "shardlow-s1+tethers");
//! let m: BodyModel = "frozen".parse()?;
//! let l: LayoutKind = "ring:6:0.25".parse()?;
//! assert_eq!((m.to_string(), l.to_string()), ("frozen".into(), "ring:6:0.25".into()));
//! assert!("leapfrog".parse::<IntegratorKind>().is_err());
//! # Ok::<(), dpd_core::DpdError>(())
//! ```

use crate::bodies::{
    BodyHooks, BodyState, FrozenColloids, RigidDim, SiteLayout, SitePolicy, SpringColloids,
    SuspensionSpec, PAPER_SQUARE_SIDE,
};
use crate::boundary::Boundary;
use crate::error::{DpdError, Result};
use crate::forces::{PairForce, VirialEnergy};
use crate::geometry::{Dim, Vect, Vector, D2, D3};
use crate::integrators::{DpdVv, GrootWarren, Integrator, Shardlow, StepParts, TetherSplit};
use crate::system::Particles;
use std::fmt::{self, Display};
use std::str::FromStr;

/// Harmonic error allowed per tether substep, `(w h)^2 / 4`, when [`Tethers::Auto`] picks the
/// substep count ([`TetherSplit::substeps_for`]).
pub const TETHER_TOLERANCE: f64 = 1e-3;

fn unknown(name: &'static str, value: &str, reason: &'static str) -> DpdError {
    DpdError::InvalidParameter {
        name,
        value: format!("`{value}`"),
        reason,
    }
}

/// A time-stepping scheme by name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scheme {
    /// `velocity-verlet`: Groot-Warren with `lambda = 1/2`.
    VelocityVerlet,
    /// `groot-warren-LAMBDA` (plain `groot-warren`: `lambda = 0.65`, Groot and Warren's choice
    /// for `a = 25`).
    GrootWarren {
        /// The predictor's `lambda`.
        lambda: f64,
    },
    /// `dpd-vv`.
    DpdVv,
    /// `shardlow-s1`.
    Shardlow,
}

/// Tether substeps around a scheme ([`TetherSplit`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tethers {
    /// None (the tethers are forces like any other).
    Off,
    /// `+tethers`: the count that keeps the harmonic error below [`TETHER_TOLERANCE`].
    Auto,
    /// `+tethers/N`: `N` substeps.
    Substeps(u32),
}

/// An integrator by name: `velocity-verlet`, `groot-warren`, `groot-warren-LAMBDA`, `dpd-vv` or
/// `shardlow-s1`, optionally followed by `+tethers` or `+tethers/N`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorKind {
    /// The scheme.
    pub scheme: Scheme,
    /// Tether substeps around it.
    pub tethers: Tethers,
}

impl Default for IntegratorKind {
    fn default() -> Self {
        Self {
            scheme: Scheme::VelocityVerlet,
            tethers: Tethers::Off,
        }
    }
}

/// The names [`IntegratorKind`] reads.
pub const INTEGRATOR_NAMES: &str =
    "velocity-verlet | groot-warren[-LAMBDA] | dpd-vv | shardlow-s1, optionally +tethers[/N]";

impl FromStr for IntegratorKind {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        let (base, tethers) = match s.split_once('+') {
            None => (s, Tethers::Off),
            Some((b, "tethers")) => (b, Tethers::Auto),
            Some((b, t)) => match t.strip_prefix("tethers/").map(str::parse::<u32>) {
                Some(Ok(n)) if n > 0 => (b, Tethers::Substeps(n)),
                _ => {
                    return Err(unknown(
                        "integrator",
                        s,
                        "the suffix must be +tethers or +tethers/N with N >= 1",
                    ))
                }
            },
        };
        let scheme = match base {
            "velocity-verlet" => Scheme::VelocityVerlet,
            "groot-warren" => Scheme::GrootWarren { lambda: 0.65 },
            "dpd-vv" => Scheme::DpdVv,
            "shardlow-s1" => Scheme::Shardlow,
            other => match other.strip_prefix("groot-warren-").map(str::parse::<f64>) {
                Some(Ok(lambda)) if lambda.is_finite() => Scheme::GrootWarren { lambda },
                _ => {
                    return Err(unknown(
                        "integrator",
                        s,
                        "unknown integrator (velocity-verlet | groot-warren[-LAMBDA] | dpd-vv | shardlow-s1, optionally +tethers[/N])",
                    ))
                }
            },
        };
        Ok(Self { scheme, tethers })
    }
}

impl Display for IntegratorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let scheme = match self.scheme {
            Scheme::VelocityVerlet => "velocity-verlet".to_string(),
            Scheme::GrootWarren { lambda } => format!("groot-warren-{lambda}"),
            Scheme::DpdVv => "dpd-vv".into(),
            Scheme::Shardlow => "shardlow-s1".into(),
        };
        let tethers = match self.tethers {
            Tethers::Off => String::new(),
            Tethers::Auto => "+tethers".into(),
            Tethers::Substeps(n) => format!("+tethers/{n}"),
        };
        // `pad`, so that widths and alignment apply (`{:<24}` in tables)
        f.pad(&format!("{scheme}{tethers}"))
    }
}

impl IntegratorKind {
    /// The integrator, for tethers of `stiffness` between constituents of mass `mass` at time
    /// step `dt` (which [`Tethers::Auto`] needs to pick the substeps).
    pub fn build(&self, stiffness: f64, mass: f64, dt: f64) -> Result<AnyIntegrator> {
        let plain = match self.scheme {
            Scheme::VelocityVerlet => PlainIntegrator::GrootWarren(GrootWarren::velocity_verlet()),
            Scheme::GrootWarren { lambda } => {
                PlainIntegrator::GrootWarren(GrootWarren::new(lambda)?)
            }
            Scheme::DpdVv => PlainIntegrator::DpdVv(DpdVv::new()),
            Scheme::Shardlow => PlainIntegrator::Shardlow(Shardlow::new()),
        };
        let substeps = match self.tethers {
            Tethers::Off => return Ok(AnyIntegrator::Plain(plain)),
            Tethers::Auto => {
                TetherSplit::<()>::substeps_for(stiffness, mass, dt, TETHER_TOLERANCE)?
            }
            Tethers::Substeps(n) => n,
        };
        Ok(AnyIntegrator::Tethers(TetherSplit::new(plain, substeps)?))
    }
}

/// One of the three schemes, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlainIntegrator {
    /// [`GrootWarren`] (velocity Verlet at `lambda = 1/2`).
    GrootWarren(GrootWarren),
    /// [`DpdVv`].
    DpdVv(DpdVv),
    /// [`Shardlow`].
    Shardlow(Shardlow),
}

impl<D: Dim> Integrator<D> for PlainIntegrator {
    fn name(&self) -> String {
        match self {
            Self::GrootWarren(i) => Integrator::<D>::name(i),
            Self::DpdVv(i) => Integrator::<D>::name(i),
            Self::Shardlow(i) => Integrator::<D>::name(i),
        }
    }
    fn prepare<B: Boundary<D>, F: PairForce<D>, C: BodyHooks<D>>(
        &mut self,
        parts: StepParts<'_, D, B, F, C>,
    ) -> Result<()> {
        match self {
            Self::GrootWarren(i) => i.prepare(parts),
            Self::DpdVv(i) => i.prepare(parts),
            Self::Shardlow(i) => i.prepare(parts),
        }
    }
    fn step<B: Boundary<D>, F: PairForce<D>, C: BodyHooks<D>>(
        &mut self,
        parts: StepParts<'_, D, B, F, C>,
    ) -> Result<()> {
        match self {
            Self::GrootWarren(i) => i.step(parts),
            Self::DpdVv(i) => i.step(parts),
            Self::Shardlow(i) => i.step(parts),
        }
    }
}

/// An integrator chosen at run time ([`IntegratorKind::build`]): the same steps, bit for bit,
/// as the statically chosen scheme.
#[derive(Clone, Debug)]
pub enum AnyIntegrator {
    /// A scheme alone.
    Plain(PlainIntegrator),
    /// A scheme with tether substeps.
    Tethers(TetherSplit<PlainIntegrator>),
}

impl<D: Dim> Integrator<D> for AnyIntegrator {
    fn name(&self) -> String {
        match self {
            Self::Plain(i) => Integrator::<D>::name(i),
            Self::Tethers(i) => Integrator::<D>::name(i),
        }
    }
    fn prepare<B: Boundary<D>, F: PairForce<D>, C: BodyHooks<D>>(
        &mut self,
        parts: StepParts<'_, D, B, F, C>,
    ) -> Result<()> {
        match self {
            Self::Plain(i) => i.prepare(parts),
            Self::Tethers(i) => i.prepare(parts),
        }
    }
    fn step<B: Boundary<D>, F: PairForce<D>, C: BodyHooks<D>>(
        &mut self,
        parts: StepParts<'_, D, B, F, C>,
    ) -> Result<()> {
        match self {
            Self::Plain(i) => i.step(parts),
            Self::Tethers(i) => i.step(parts),
        }
    }
}

/// A body model by name: `spring` (balanced base), `spring-newton-euler` (the paper's eqs.
/// 20-24 literally) or `frozen`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyModel {
    /// [`crate::bodies::SpringColloid`] with this site policy.
    Spring(SitePolicy),
    /// [`crate::bodies::FrozenColloid`].
    Frozen,
}

impl Default for BodyModel {
    /// The balanced spring colloid.
    fn default() -> Self {
        BodyModel::Spring(SitePolicy::Balanced)
    }
}

impl BodyModel {
    /// Every model, in the order of the paper's Fig. 5.
    pub const ALL: [BodyModel; 3] = [
        BodyModel::Spring(SitePolicy::Balanced),
        BodyModel::Spring(SitePolicy::NewtonEuler),
        BodyModel::Frozen,
    ];

    /// The name [`FromStr`] reads.
    pub fn name(&self) -> &'static str {
        match self {
            BodyModel::Spring(SitePolicy::Balanced) => "spring",
            BodyModel::Spring(SitePolicy::NewtonEuler) => "spring-newton-euler",
            BodyModel::Frozen => "frozen",
        }
    }

    /// A suspension of this model as `spec` says ([`SuspensionSpec`]; the model's policy
    /// replaces `spec.policy`).
    pub fn suspension<D: RigidDim, B: Boundary<D>>(
        &self,
        spec: &SuspensionSpec<D>,
        boundary: &B,
    ) -> Result<(Particles<D>, AnyBodies<D>)> {
        match *self {
            BodyModel::Spring(policy) => {
                let spec = SuspensionSpec {
                    policy,
                    ..spec.clone()
                };
                let (p, b) = spec.springs(boundary)?;
                Ok((p, AnyBodies::Spring(b)))
            }
            BodyModel::Frozen => {
                let (p, b) = spec.frozen(boundary)?;
                Ok((p, AnyBodies::Frozen(b)))
            }
        }
    }
}

impl FromStr for BodyModel {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "spring" => Ok(BodyModel::Spring(SitePolicy::Balanced)),
            "spring-newton-euler" => Ok(BodyModel::Spring(SitePolicy::NewtonEuler)),
            "frozen" => Ok(BodyModel::Frozen),
            _ => Err(unknown(
                "model",
                s,
                "unknown body model (spring | spring-newton-euler | frozen)",
            )),
        }
    }
}

impl Display for BodyModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

/// Bodies of a model chosen at run time (or none), driven through [`BodyHooks`] like the
/// statically chosen set: the same steps, bit for bit.
#[derive(Clone, Debug)]
pub enum AnyBodies<D: RigidDim> {
    /// No bodies.
    None,
    /// Spring colloids.
    Spring(SpringColloids<D>),
    /// Frozen colloids.
    Frozen(FrozenColloids<D>),
}

impl<D: RigidDim> AnyBodies<D> {
    /// Number of bodies.
    pub fn len(&self) -> usize {
        match self {
            Self::None => 0,
            Self::Spring(b) => b.len(),
            Self::Frozen(b) => b.len(),
        }
    }

    /// True without bodies.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Start the particles and the bodies on the streaming profile of `boundary`
    /// ([`crate::bodies::Bodies::start_on_flow`]).
    pub fn start_on_flow<B: Boundary<D>>(&mut self, particles: &mut Particles<D>, boundary: &B) {
        match self {
            Self::None => particles.add_streaming_velocity(boundary),
            Self::Spring(b) => b.start_on_flow(particles, boundary),
            Self::Frozen(b) => b.start_on_flow(particles, boundary),
        }
    }

    /// Spring force on the first constituent and the sum over the first body (paper Fig. 3),
    /// for spring colloids.
    pub fn first_springs(&self) -> Option<(Vect<D>, Vect<D>)> {
        match self {
            Self::Spring(b) => b
                .bodies
                .first()
                .map(|c| (c.spring_forces()[0], c.spring_force_sum())),
            _ => None,
        }
    }
}

macro_rules! each {
    ($self:ident, $b:ident => $e:expr, $none:expr) => {
        match $self {
            AnyBodies::None => $none,
            AnyBodies::Spring($b) => $e,
            AnyBodies::Frozen($b) => $e,
        }
    };
}

impl<D: RigidDim> BodyHooks<D> for AnyBodies<D> {
    fn prepare<B: Boundary<D>>(&mut self, p: &mut Particles<D>, boundary: &B) -> Result<()> {
        each!(self, b => b.prepare(p, boundary), Ok(()))
    }
    fn before_drift<B: Boundary<D>>(
        &mut self,
        p: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        each!(self, b => b.before_drift(p, boundary, dt), Ok(()))
    }
    fn after_impulses<B: Boundary<D>>(
        &mut self,
        p: &mut Particles<D>,
        boundary: &B,
        before: &[Vect<D>],
    ) -> Result<()> {
        each!(self, b => b.after_impulses(p, boundary, before), Ok(()))
    }
    fn set_tether_substeps(&mut self, substeps: u32) -> Result<()> {
        each!(self, b => b.set_tether_substeps(substeps), Ok(()))
    }
    fn set_threads(&mut self, threads: crate::parallel::Threads) {
        each!(self, b => b.set_threads(threads), ())
    }
    fn after_drift<B: Boundary<D>>(
        &mut self,
        p: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        each!(self, b => b.after_drift(p, boundary, dt), Ok(()))
    }
    fn add_forces<B: Boundary<D>>(
        &mut self,
        p: &mut Particles<D>,
        boundary: &B,
        measure: Option<&mut VirialEnergy>,
    ) -> Result<()> {
        each!(self, b => b.add_forces(p, boundary, measure), Ok(()))
    }
    fn after_force_update<B: Boundary<D>>(
        &mut self,
        p: &mut Particles<D>,
        boundary: &B,
    ) -> Result<()> {
        each!(self, b => b.after_force_update(p, boundary), Ok(()))
    }
    fn after_kick<B: Boundary<D>>(
        &mut self,
        p: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        each!(self, b => b.after_kick(p, boundary, dt), Ok(()))
    }
    fn states<B: Boundary<D>>(&self, boundary: &B, out: &mut Vec<BodyState<D>>) {
        each!(self, b => b.states(boundary, out), out.clear())
    }
    fn add_streaming_velocity<B: Boundary<D>>(&mut self, boundary: &B) {
        each!(self, b => BodyHooks::<D>::add_streaming_velocity(b, boundary), ())
    }
}

/// A site layout by name: `paper` (2D: the paper's square of side 0.25; 3D: an octahedron of
/// six sites at the same distance from the centre), `square:SIDE`, `ring:N:RADIUS`, `rh:R_H`
/// (the calibrated ring of hydrodynamic radius `R_H`, [`SiteLayout::with_hydrodynamic_radius`])
/// in 2D; `tetrahedron:R`, `octahedron:R`, `icosahedron:R`, `sphere:R` (geodesic shell at
/// [`crate::bodies::SPHERE_SPACING`], [`SiteLayout::sphere`]), `geodesic:F:R`
/// ([`SiteLayout::geodesic`]), `filled-sphere:R` ([`SiteLayout::filled_sphere`]) and `rh:R_H`
/// (the calibrated sphere, [`crate::bodies::SPHERE_CALIBRATION`]) in 3D.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum LayoutKind {
    /// The paper's colloid.
    #[default]
    Paper,
    /// A square of this side (2D).
    Square(f64),
    /// `n` sites on a circle of this radius (2D).
    Ring {
        /// Sites.
        n: usize,
        /// Radius.
        radius: f64,
    },
    /// The calibrated ring (2D) or sphere (3D) of this hydrodynamic radius.
    Hydrodynamic(f64),
    /// A tetrahedron of this circumradius (3D).
    Tetrahedron(f64),
    /// An octahedron of this circumradius (3D).
    Octahedron(f64),
    /// An icosahedron of this circumradius (3D).
    Icosahedron(f64),
    /// A geodesic shell of this radius at the standard spacing (3D).
    Sphere(f64),
    /// A geodesic shell of this frequency and radius (3D).
    Geodesic {
        /// Frequency (`10 f^2 + 2` sites).
        frequency: usize,
        /// Radius.
        radius: f64,
    },
    /// A sphere with inner shells and a centre site (3D).
    FilledSphere(f64),
}

impl FromStr for LayoutKind {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || {
            unknown(
                "layout",
                s,
                "expected paper | square:SIDE | ring:N:RADIUS | rh:R_H | tetrahedron:R | octahedron:R | icosahedron:R | sphere:R | geodesic:F:R | filled-sphere:R",
            )
        };
        if s == "paper" {
            return Ok(LayoutKind::Paper);
        }
        let parts: Vec<&str> = s.split(':').collect();
        let num = |t: &str| t.parse::<f64>().ok().filter(|x| x.is_finite());
        let one = |f: fn(f64) -> LayoutKind| match parts.as_slice() {
            [_, r] => num(r).map(f).ok_or_else(bad),
            _ => Err(bad()),
        };
        match parts[0] {
            "square" => one(LayoutKind::Square),
            "rh" => one(LayoutKind::Hydrodynamic),
            "tetrahedron" => one(LayoutKind::Tetrahedron),
            "octahedron" => one(LayoutKind::Octahedron),
            "icosahedron" => one(LayoutKind::Icosahedron),
            "sphere" => one(LayoutKind::Sphere),
            "filled-sphere" => one(LayoutKind::FilledSphere),
            "geodesic" => match parts.as_slice() {
                [_, n, r] => match (n.parse::<usize>(), num(r)) {
                    (Ok(frequency), Some(radius)) => Ok(LayoutKind::Geodesic { frequency, radius }),
                    _ => Err(bad()),
                },
                _ => Err(bad()),
            },
            "ring" => match parts.as_slice() {
                [_, n, r] => match (n.parse::<usize>(), num(r)) {
                    (Ok(n), Some(radius)) => Ok(LayoutKind::Ring { n, radius }),
                    _ => Err(bad()),
                },
                _ => Err(bad()),
            },
            _ => Err(bad()),
        }
    }
}

impl Display for LayoutKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            LayoutKind::Paper => write!(f, "paper"),
            LayoutKind::Square(a) => write!(f, "square:{a}"),
            LayoutKind::Ring { n, radius } => write!(f, "ring:{n}:{radius}"),
            LayoutKind::Hydrodynamic(r) => write!(f, "rh:{r}"),
            LayoutKind::Tetrahedron(r) => write!(f, "tetrahedron:{r}"),
            LayoutKind::Octahedron(r) => write!(f, "octahedron:{r}"),
            LayoutKind::Icosahedron(r) => write!(f, "icosahedron:{r}"),
            LayoutKind::Sphere(r) => write!(f, "sphere:{r}"),
            LayoutKind::Geodesic { frequency, radius } => {
                write!(f, "geodesic:{frequency}:{radius}")
            }
            LayoutKind::FilledSphere(r) => write!(f, "filled-sphere:{r}"),
        }
    }
}

impl LayoutKind {
    /// Whether the layout exists in dimension `dim`.
    pub fn fits(&self, dim: usize) -> bool {
        match self {
            LayoutKind::Paper | LayoutKind::Hydrodynamic(_) => true,
            LayoutKind::Square(_) | LayoutKind::Ring { .. } => dim == 2,
            _ => dim == 3,
        }
    }

    /// The layout in dimension `D` (an error naming `layout` when it has no such dimension).
    pub fn layout<D: RigidDim>(&self) -> Result<SiteLayout<D>> {
        if !self.fits(D::D) {
            return Err(DpdError::InvalidParameter {
                name: "layout",
                value: self.to_string(),
                reason: "this layout does not exist in this dimension",
            });
        }
        let offsets: Vec<[f64; 3]> = if D::D == 2 {
            let l = match *self {
                LayoutKind::Paper => SiteLayout::<D2>::square(PAPER_SQUARE_SIDE)?,
                LayoutKind::Square(a) => SiteLayout::<D2>::square(a)?,
                LayoutKind::Ring { n, radius } => SiteLayout::<D2>::polygon(n, radius)?,
                _ => match self {
                    LayoutKind::Hydrodynamic(r) => {
                        SiteLayout::<D2>::with_hydrodynamic_radius(*r)?.0
                    }
                    _ => unreachable_layout()?,
                },
            };
            l.offsets().iter().map(|o| [o.x, o.y, 0.0]).collect()
        } else {
            let l = match *self {
                // the paper's square's corners are 0.25 / sqrt 2 from its centre
                LayoutKind::Paper => SiteLayout::<D3>::octahedron(0.125 * 2f64.sqrt())?,
                LayoutKind::Tetrahedron(r) => SiteLayout::<D3>::tetrahedron(r)?,
                LayoutKind::Octahedron(r) => SiteLayout::<D3>::octahedron(r)?,
                LayoutKind::Icosahedron(r) => SiteLayout::<D3>::icosahedron(r)?,
                LayoutKind::Sphere(r) => SiteLayout::<D3>::sphere(r)?,
                LayoutKind::Geodesic { frequency, radius } => {
                    SiteLayout::<D3>::geodesic(frequency, radius)?
                }
                LayoutKind::FilledSphere(r) => SiteLayout::<D3>::filled_sphere(r)?,
                LayoutKind::Hydrodynamic(r) => {
                    SiteLayout::<D3>::sphere_with_hydrodynamic_radius(r)?.0
                }
                _ => unreachable_layout()?,
            };
            l.offsets().iter().map(|o| [o.x, o.y, o.z]).collect()
        };
        SiteLayout::from_offsets(
            offsets
                .iter()
                .map(|o| Vect::<D>::from_fn(|a| o[a]))
                .collect(),
        )
    }
}

/// `fits` rules these out; an error rather than a panic all the same.
fn unreachable_layout<T>() -> Result<T> {
    Err(DpdError::InvalidParameter {
        name: "layout",
        value: "?".into(),
        reason: "no layout of this kind in this dimension",
    })
}

/// The boundary by name: `periodic` or `lees-edwards` (steady shear, flow along x, gradient
/// along y).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BoundaryKind {
    /// [`crate::boundary::Periodic`].
    #[default]
    Periodic,
    /// [`crate::boundary::LeesEdwards`].
    LeesEdwards,
}

impl FromStr for BoundaryKind {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "periodic" => Ok(BoundaryKind::Periodic),
            "lees-edwards" => Ok(BoundaryKind::LeesEdwards),
            _ => Err(unknown(
                "boundary",
                s,
                "unknown boundary (periodic | lees-edwards)",
            )),
        }
    }
}

impl Display for BoundaryKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BoundaryKind::Periodic => "periodic",
            BoundaryKind::LeesEdwards => "lees-edwards",
        })
    }
}

/// The weight exponent `s` of `w_D = (1 - r/r_c)^s` (eq. 12) by name: `2`, `1`, `1/2` (or
/// `0.5`), which [`crate::forces::DpdParams::dispatch`] compiles to specialised weights, or any
/// other positive number (the general weight).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WeightKind {
    /// `s = 2` (the standard DPD weight).
    S2,
    /// `s = 1`.
    S1,
    /// `s = 1/2` (the paper's).
    SHalf,
    /// Any other exponent.
    General(f64),
}

impl WeightKind {
    /// The weight of exponent `s` (finite, `> 0`).
    pub fn from_exponent(s: f64) -> Result<Self> {
        crate::error::positive("s", s)?;
        Ok(if s == 2.0 {
            WeightKind::S2
        } else if s == 1.0 {
            WeightKind::S1
        } else if s == 0.5 {
            WeightKind::SHalf
        } else {
            WeightKind::General(s)
        })
    }

    /// The exponent `s`.
    pub fn exponent(&self) -> f64 {
        match *self {
            WeightKind::S2 => 2.0,
            WeightKind::S1 => 1.0,
            WeightKind::SHalf => 0.5,
            WeightKind::General(s) => s,
        }
    }
}

impl FromStr for WeightKind {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        if s == "1/2" {
            return Ok(WeightKind::SHalf);
        }
        match s.parse::<f64>() {
            Ok(x) => Self::from_exponent(x),
            Err(_) => Err(unknown(
                "s",
                s,
                "the weight exponent must be a positive number (2, 1, 1/2, ...)",
            )),
        }
    }
}

impl Display for WeightKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WeightKind::SHalf => write!(f, "1/2"),
            w => write!(f, "{}", w.exponent()),
        }
    }
}

impl FromStr for crate::bodies::Placement {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "random" => Ok(crate::bodies::Placement::Random),
            "centre" | "center" => Ok(crate::bodies::Placement::Centre),
            _ => Err(unknown(
                "placement",
                s,
                "unknown placement (random | centre)",
            )),
        }
    }
}

impl Display for crate::bodies::Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            crate::bodies::Placement::Random => "random",
            crate::bodies::Placement::Centre => "centre",
        })
    }
}

/// Serde through the names of [`FromStr`] and [`Display`], so that a scene file says
/// `integrator = "shardlow-s1+tethers"`.
#[cfg(feature = "serde")]
macro_rules! serde_by_name {
    ($($t:ty),*) => {$(
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                s.collect_str(self)
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<De: serde::Deserializer<'de>>(d: De) -> std::result::Result<Self, De::Error> {
                let text = String::deserialize(d)?;
                text.parse().map_err(|e: DpdError| serde::de::Error::custom(e))
            }
        }
    )*};
}

#[cfg(feature = "serde")]
serde_by_name!(
    IntegratorKind,
    BodyModel,
    LayoutKind,
    BoundaryKind,
    WeightKind,
    crate::bodies::Placement
);

#[cfg(test)]
mod layout_tests {
    use super::*;

    #[test]
    fn layout_names_round_trip_and_build_in_their_dimension() {
        for (name, dim, sites) in [
            ("paper", 2, 4),
            ("square:0.3", 2, 4),
            ("ring:6:0.25", 2, 6),
            ("paper", 3, 6),
            ("icosahedron:0.5", 3, 12),
            ("sphere:1", 3, 42),
            ("geodesic:3:1.4", 3, 92),
            ("filled-sphere:1", 3, 42 + 12 + 1),
        ] {
            let kind: LayoutKind = name.parse().unwrap();
            assert_eq!(kind.to_string(), name);
            assert!(kind.fits(dim), "{name} in {dim}D");
            let n = if dim == 2 {
                kind.layout::<D2>().unwrap().len()
            } else {
                kind.layout::<D3>().unwrap().len()
            };
            assert_eq!(n, sites, "{name}");
        }
        // a layout of the other dimension: parsed, but `fits` says no and `layout` refuses it
        // in that dimension (while building in its own)
        let sphere: LayoutKind = "sphere:1".parse().unwrap();
        assert!(!sphere.fits(2) && sphere.layout::<D2>().is_err());
        assert!(sphere.layout::<D3>().is_ok());
        let ring: LayoutKind = "ring:6:0.25".parse().unwrap();
        assert!(!ring.fits(3) && ring.layout::<D3>().is_err());
        assert!(ring.layout::<D2>().is_ok());
        // a geodesic sphere of frequency 0 does not exist: refused by the parser or the builder
        let geodesic = "geodesic:0:1".parse::<LayoutKind>();
        assert!(!geodesic.is_ok_and(|k| k.layout::<D3>().is_ok()));
        assert!("sphere".parse::<LayoutKind>().is_err());
        assert!("geodesic:2".parse::<LayoutKind>().is_err());
        // the calibrated sizes exist in both dimensions
        let rh: LayoutKind = "rh:0.3".parse().unwrap();
        assert!(rh.fits(2) && rh.fits(3));
    }
}
