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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{D2, D3};
    use glam::{DQuat, DVec2, DVec3};

    #[test]
    fn constructor_converts_lab_velocity_to_body_momentum() {
        let q = DQuat::from_scaled_axis(DVec3::new(0.2, 0.9, -0.4));
        let w = DVec3::new(0.5, -1.0, 2.0);
        let r = Rotor::<D3>::new(DVec3::new(1.0, 2.0, 3.0), q, w).unwrap();
        assert!((r.angular_velocity() - w).length() < 1e-14);
        let wb = q.conjugate() * w;
        assert!((r.body_angular_momentum() - DVec3::new(1.0, 2.0, 3.0) * wb).length() < 1e-14);
        let e = 0.5 * (wb.x * wb.x + 2.0 * wb.y * wb.y + 3.0 * wb.z * wb.z);
        assert!((r.kinetic_energy() - e).abs() < 1e-14);
    }

    #[test]
    fn constructor_rejects_bad_input_by_name() {
        let name = |e: DpdError| match e {
            DpdError::InvalidParameter { name, .. } => name,
            other => panic!("{other:?}"),
        };
        let q = DQuat::IDENTITY;
        let e = Rotor::<D3>::new(DVec3::new(0.0, 1.0, 1.0), q, DVec3::X).unwrap_err();
        assert_eq!(name(e), "inertia");
        let e = Rotor::<D3>::new(DVec3::ONE, q * 2.0, DVec3::X).unwrap_err();
        assert_eq!(name(e), "orientation");
        let e = Rotor::<D3>::new(DVec3::ONE, q, DVec3::new(f64::NAN, 0.0, 0.0)).unwrap_err();
        assert_eq!(name(e), "angular velocity");
        let e = Rotor::<D2>::new(1.0, DVec2::new(0.6, 0.8), f64::INFINITY).unwrap_err();
        assert_eq!(name(e), "angular velocity");
        assert_eq!(
            name(Rotor::<D2>::new(-1.0, DVec2::X, 0.0).unwrap_err()),
            "inertia"
        );
    }

    #[test]
    fn symmetric_top_precesses_at_the_analytic_rate() {
        // I1 = I2 = 1, I3 = 2: the body-frame momentum turns about axis 3 at
        // Omega = L3 (1/I1 - 1/I3); the splitting's exact sub-flows make this nearly exact
        let inertia = DVec3::new(1.0, 1.0, 2.0);
        let w0 = DVec3::new(0.3, 0.0, 1.0);
        let mut r = Rotor::<D3>::new(inertia, DQuat::IDENTITY, w0).unwrap();
        let l0 = r.body_angular_momentum();
        let (dt, n) = (1e-3, 2000);
        for _ in 0..n {
            r.drift(dt);
        }
        let omega = l0.z * (1.0 / inertia.x - 1.0 / inertia.z);
        let t = dt * n as f64;
        // dL/dt = L x w = L3 (1/I3 - 1/I1) L x e3: L_perp turns by +Omega t about z
        let want = DQuat::from_rotation_z(omega * t) * l0;
        let got = r.body_angular_momentum();
        assert!(
            (got - want).length() < 1e-6 * l0.length(),
            "{got} vs {want}"
        );
        // L3 is a constant of the exact motion; the splitting keeps it to O(dt^2), not exactly
        assert!(
            (got.z - l0.z).abs() < 1e-9 * l0.length(),
            "{} vs {}",
            got.z,
            l0.z
        );
    }
}
