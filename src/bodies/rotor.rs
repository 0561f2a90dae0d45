//! Rigid-body rotation: a symplectic, time-reversible integrator for Euler's equations.
//!
//! The body's rotational state is its orientation `q` and its angular momentum in the body
//! frame, `L = I w` (principal frame, `I` diagonal). Euler's equations with the correct sign,
//! `I dw/dt = T - w x (I w)` (the paper's eq. 23 prints `+`, a typo), are split as
//!
//! ```text
//! kick(dt/2):  L_lab += dt/2 T          (lab-frame torque)
//! drift(dt):   free rotation, T = 0     (exact in 2D; see below in 3D)
//! kick(dt/2):  L_lab += dt/2 T(t + dt)
//! ```
//!
//! which is velocity Verlet for rotations. The 3D free rotation is the symmetric splitting of
//! Dullweber, Leimkuhler and McLachlan (J. Chem. Phys. 107, 5840, 1997) of the kinetic energy
//! `sum L_k^2 / 2 I_k` into its three principal terms, each flowed exactly (a rotation about one
//! principal axis): axis 1 for `dt/2`, axis 2 for `dt/2`, axis 3 for `dt`, axis 2 for `dt/2`,
//! axis 1 for `dt/2`. Every sub-step is a rotation, so the lab-frame angular momentum is kept to
//! round-off and `|L|` exactly; the scheme is symplectic and time-reversible, of second order,
//! and its energy error stays bounded (no drift). The orientation is renormalised each drift.
//!
//! In 2D the free rotation is the angle advancing by `w dt` with `I dw/dt = T`; the same
//! interface serves both.

use super::rotation::{Angular, RigidDim};
use crate::error::invalid;
use crate::error::{DpdError, Result};

/// The rotational state of a rigid body: orientation, body-frame angular momentum and principal
/// moments of inertia.
///
/// The body frame here is the principal frame. For a [`super::SiteLayout`] whose
/// [`super::PrincipalInertia::axes`] are `axes`, a site at layout offset `b` sits at
/// `R + rotate(q, rotate(inverse(axes), b))`, i.e. the layout frame's orientation is
/// `compose(q, inverse(axes))`.
///
/// `dt` is not checked by [`Rotor::kick`], [`Rotor::drift`] and [`Rotor::step`] (the caller,
/// which validates it once, owns the step); a negative `dt` runs the scheme backwards.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "", try_from = "RotorData<D>", into = "RotorData<D>")]
pub struct Rotor<D: RigidDim> {
    inertia: D::Inertia,
    orientation: D::Rotation,
    body_momentum: D::AngularVelocity,
}

impl<D: RigidDim> Rotor<D> {
    /// A rotor with principal moments `inertia` (every one finite and `> 0`; so a single-site or
    /// linear 3D body is rejected), orientation `orientation` (principal frame to lab frame; of
    /// unit length) and lab-frame angular velocity `angular_velocity` (finite).
    ///
    /// Errors: `InvalidParameter` named `"inertia"`, `"orientation"` or `"angular velocity"`.
    pub fn new(
        inertia: D::Inertia,
        orientation: D::Rotation,
        angular_velocity: D::AngularVelocity,
    ) -> Result<Self> {
        let inertia = D::check_inertia(inertia)?;
        if !D::is_unit(orientation) {
            return Err(invalid(
                "orientation",
                format!("{orientation:?}"),
                "must be a finite rotation of unit length",
            ));
        }
        if !angular_velocity.all_finite() {
            return Err(invalid(
                "angular velocity",
                format!("{angular_velocity:?}"),
                "must be finite",
            ));
        }
        let orientation = D::renormalise(orientation);
        let body_w = D::unrotate_angular(orientation, angular_velocity);
        let body_momentum = D::inertia_mul(inertia, body_w);
        // finite moments and angular velocity can still overflow in their product, or in the
        // rotations of it (which square its components)
        if !body_momentum.norm_squared().is_finite() {
            return Err(invalid(
                "angular velocity",
                format!("{angular_velocity:?}"),
                "its angular momentum I w is too large to square",
            ));
        }
        Ok(Self {
            inertia,
            orientation,
            body_momentum,
        })
    }

    /// Principal moments of inertia.
    pub fn inertia(&self) -> D::Inertia {
        self.inertia
    }

    /// Orientation (principal frame to lab frame).
    pub fn orientation(&self) -> D::Rotation {
        self.orientation
    }

    /// Angular momentum in the body (principal) frame, `I w_body`.
    pub fn body_angular_momentum(&self) -> D::AngularVelocity {
        self.body_momentum
    }

    /// Angular momentum in the lab frame; constant without torque.
    pub fn angular_momentum(&self) -> D::AngularVelocity {
        D::rotate_angular(self.orientation, self.body_momentum)
    }

    /// Angular velocity in the body frame, `I^-1 L`.
    pub fn body_angular_velocity(&self) -> D::AngularVelocity {
        D::inertia_solve(self.inertia, self.body_momentum)
    }

    /// Angular velocity in the lab frame: what [`RigidDim::cross`] needs for a site's velocity.
    pub fn angular_velocity(&self) -> D::AngularVelocity {
        D::rotate_angular(self.orientation, self.body_angular_velocity())
    }

    /// Rotational kinetic energy `L . w / 2`.
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.body_momentum.dot(self.body_angular_velocity())
    }

    /// Change the angular momentum by the impulse `dt T` of the lab-frame torque `torque`.
    pub fn kick(&mut self, dt: f64, torque: D::AngularVelocity) {
        self.body_momentum += D::unrotate_angular(self.orientation, torque) * dt;
    }

    /// Rotate freely (no torque) for `dt` (module docs).
    pub fn drift(&mut self, dt: f64) {
        let (q, l) = D::free_rotation(self.inertia, self.orientation, self.body_momentum, dt);
        self.orientation = q;
        self.body_momentum = l;
    }

    /// One step with a torque held fixed over the step: `kick(dt/2)`, `drift(dt)`, `kick(dt/2)`.
    /// When the torque depends on the orientation, call [`Rotor::kick`] with the old torque,
    /// [`Rotor::drift`], recompute the torque, and kick again, as in velocity Verlet.
    pub fn step(&mut self, dt: f64, torque: D::AngularVelocity) {
        self.kick(0.5 * dt, torque);
        self.drift(dt);
        self.kick(0.5 * dt, torque);
    }
}

/// A [`Rotor`]'s fields as a checkpoint holds them, checked when read back.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct RotorData<D: RigidDim> {
    inertia: D::Inertia,
    orientation: D::Rotation,
    body_momentum: D::AngularVelocity,
}

impl<D: RigidDim> From<Rotor<D>> for RotorData<D> {
    fn from(r: Rotor<D>) -> Self {
        Self {
            inertia: r.inertia,
            orientation: r.orientation,
            body_momentum: r.body_momentum,
        }
    }
}

impl<D: RigidDim> TryFrom<RotorData<D>> for Rotor<D> {
    type Error = DpdError;
    fn try_from(d: RotorData<D>) -> Result<Self> {
        Rotor::from_raw(d.inertia, d.orientation, d.body_momentum)
    }
}

impl<D: RigidDim> Rotor<D> {
    /// A rotor with exactly these fields (what a checkpoint restores): unlike
    /// [`Rotor::new`] nothing is converted or renormalised, so a restored rotor continues bit
    /// for bit. Rejects what [`Rotor::new`] rejects.
    pub(crate) fn from_raw(
        inertia: D::Inertia,
        orientation: D::Rotation,
        body_momentum: D::AngularVelocity,
    ) -> Result<Self> {
        let inertia = D::check_inertia(inertia)?;
        if !D::is_unit(orientation) {
            return Err(invalid(
                "orientation",
                format!("{orientation:?}"),
                "must be a finite rotation of unit length",
            ));
        }
        if !body_momentum.all_finite() {
            return Err(invalid(
                "angular momentum",
                format!("{body_momentum:?}"),
                "must be finite",
            ));
        }
        Ok(Self {
            inertia,
            orientation,
            body_momentum,
        })
    }
}
