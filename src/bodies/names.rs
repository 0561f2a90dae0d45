//! The body models and site layouts by name ([`BodyModel`], [`LayoutKind`]), as scene files
//! and command lines give them; each is a `FromStr` / `Display` pair whose text round-trips.
//!
//! ```
//! use dpd_core::bodies::{BodyModel, LayoutKind};
//! let m: BodyModel = "frozen".parse()?;
//! let l: LayoutKind = "ring:6:0.25".parse()?;
//! assert_eq!((m.to_string(), l.to_string()), ("frozen".into(), "ring:6:0.25".into()));
//! # Ok::<(), dpd_core::DpdError>(())
//! ```

use super::{
    Bodies, BodyHooks, FrozenColloid, NoBodies, PAPER_SQUARE_SIDE, Placement, RigidDim, SiteLayout,
    SitePolicy, SpringColloid, SuspensionSpec,
};
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{DpdError, Result};
use crate::geometry::{D2, D3, Vect, Vector};
use crate::system::Particles;
use std::fmt::{self, Display};
use std::str::FromStr;

fn unknown(name: &'static str, value: &str, reason: &'static str) -> DpdError {
    invalid(name, format!("`{value}`"), reason)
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
    /// replaces `spec.policy`), its bodies behind the trait the simulation drives.
    pub fn suspension<D: RigidDim, B: Boundary<D>>(
        &self,
        spec: &SuspensionSpec<D>,
        boundary: &B,
    ) -> Result<(Particles<D>, Box<dyn BodyHooks<D>>)> {
        match *self {
            BodyModel::Spring(policy) => {
                let spec = SuspensionSpec {
                    policy,
                    ..spec.clone()
                };
                let (p, b) = spec.springs(boundary)?;
                Ok((p, Box::new(b)))
            }
            BodyModel::Frozen => {
                let (p, b) = spec.frozen(boundary)?;
                Ok((p, Box::new(b)))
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
            return Err(invalid(
                "layout",
                self.to_string(),
                "this layout does not exist in this dimension",
            ));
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
    Err(invalid(
        "layout",
        "?",
        "no layout of this kind in this dimension",
    ))
}

impl FromStr for Placement {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "random" => Ok(Placement::Random),
            "centre" | "center" => Ok(Placement::Centre),
            "lattice" => Ok(Placement::Lattice),
            _ => Err(unknown(
                "placement",
                s,
                "unknown placement (random | centre | lattice)",
            )),
        }
    }
}

impl Display for Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Placement::Random => "random",
            Placement::Centre => "centre",
            Placement::Lattice => "lattice",
        })
    }
}

/// The bodies of the crate, rebuilt by kind from a checkpoint's state: what
/// [`crate::simulation::Simulation::restore`] uses.
pub fn crate_bodies<D: RigidDim>(
    kind: &str,
    state: &[u8],
) -> Option<Result<Box<dyn BodyHooks<D>>>> {
    fn whole<D: RigidDim, T: BodyHooks<D> + serde::de::DeserializeOwned>(
        state: &[u8],
    ) -> Result<Box<dyn BodyHooks<D>>> {
        Ok(Box::new(crate::io::decode::<T>(state, "bodies")?))
    }
    Some(match kind {
        "none" => Ok(Box::new(NoBodies)),
        "spring-colloid" => whole::<D, Bodies<SpringColloid<D>>>(state),
        "frozen-colloid" => whole::<D, Bodies<FrozenColloid<D>>>(state),
        _ => return None,
    })
}

crate::serde_by_name!(BodyModel, LayoutKind, Placement);
