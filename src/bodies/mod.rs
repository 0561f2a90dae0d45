//! Rigid bodies made of particles: the pure mathematics under the spring and frozen colloids.
//!
//! - [`RigidDim`]: rotations, angular velocities, torques and inertia per dimension (2D angle as a
//!   unit complex number and scalar `w`; 3D unit quaternion and `DVec3`).
//! - [`SiteLayout`]: where a body's reference sites sit in its frame (the paper's square of 4,
//!   regular polygons, tetrahedron, octahedron, icosahedron, geodesic spheres and filled
//!   spheres, any offsets), and its principal inertia.
//! - [`best_rigid_fit`]: the placement of a layout closest to a set of particle positions
//!   (closed form in 2D, Horn's quaternion method in 3D).
//! - [`Rotor`]: symplectic, time-reversible integration of Euler's equations
//!   `I dw/dt = T - w x (I w)` (the sign of the paper's eq. 23 corrected).
//!
//! - [`BodyHooks`]: the step hooks of a set of bodies, each with a default that does nothing;
//!   [`NoBodies`] costs nothing; [`Bodies`] drives a set of any [`Body`] type through them, on
//!   several threads, each body seeing only its own particles ([`Constituents`]).
//! - [`members`]: what the body types share (members by id, their momenta and impulses, the
//!   virial of a body), public for body types written in other crates.
//! - [`SuspensionSpec`]: a suspension's particles and bodies, placed; [`BodyModel`] and
//!   [`LayoutKind`]: the models and layouts by name.
//! - [`SpringColloid`]: the paper's oscillating body, with the [`SitePolicy`] of its base.
//! - [`FrozenColloid`]: the rigid baseline, constituents held on the sites.
//! - [`CentreContact`]: a hard-sphere core between bodies' centres of mass.

mod constituents;
pub mod contact;
mod eigen;
mod fit;
mod frozen_colloid;
mod hooks;
mod layout;
pub mod members;
mod names;
mod rotation;
mod rotor;
mod shells;
mod spring_colloid;
mod suspension;

pub use constituents::Constituents;
pub use contact::CentreContact;
pub use eigen::{SymmetricEigen, symmetric_eigen};
pub use fit::{RigidFit, best_rigid_fit};
pub use frozen_colloid::{FrozenColloid, FrozenColloidSpec, FrozenColloids};
pub use hooks::{Bodies, Body, BodyHooks, BodyState, CloneBodies, NoBodies, body_temperatures};
pub use layout::{
    MAX_SITES, MIN_SITE_SEPARATION, PAPER_SQUARE_SIDE, PrincipalInertia, RING_CALIBRATION,
    RING_SPACING, RingCalibration, SiteLayout, weighted_line,
};
pub use members::add_virial;
pub use names::{BodyModel, LayoutKind, crate_bodies};
pub use rotation::{Angular, RigidDim};
pub use rotor::Rotor;
pub use shells::{
    MAX_GEODESIC_FREQUENCY, SPHERE_CALIBRATION, SPHERE_SPACING, SphereCalibration,
    sphere_calibration_line,
};
pub use spring_colloid::{SitePolicy, SpringColloid, SpringColloidSpec, SpringColloids};
pub use suspension::{
    Placement, SHELL_CLEARANCE, SuspensionSpec, lattice_placements, random_placements,
};
