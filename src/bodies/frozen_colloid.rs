//! The frozen-particle baseline (Koelman and Hoogerbrugge 1993): constituents held exactly on
//! the sites of a rigid body.

use super::constituents::Constituents;
use super::hooks::{Bodies, Body};
use super::layout::SiteLayout;
use super::members::{add_virial, impulses, member_states, momenta, push_constituents};
use super::rotation::RigidDim;
use super::rotor::Rotor;
use crate::boundary::Boundary;
use crate::error::Result;
use crate::error::invalid;
use crate::forces::VirialEnergy;
use crate::geometry::{Vect, Vector};
use crate::system::Particles;

/// How to make one [`FrozenColloid`] with [`FrozenColloid::attach`].
/// [`FrozenColloidSpec::new`] gives a body at the origin with constituents of mass 1 and
/// species 1 at `kBT = 1`, in group 0 (every frozen body needs a group of its own: set `group`
/// for the second and later ones).
#[derive(Clone, Debug)]
pub struct FrozenColloidSpec<D: RigidDim> {
    /// The sites in the body frame.
    pub layout: SiteLayout<D>,
    /// Where the layout's origin goes.
    pub centre: Vect<D>,
    /// Orientation (layout frame to lab frame).
    pub rotation: D::Rotation,
    /// Temperature of the velocities drawn for the constituents.
    pub kbt: f64,
    /// Mass of each constituent.
    pub mass: f64,
    /// Species of the constituents.
    pub species: u16,
    /// The body's rigid group (pairs inside it are excluded from the forces).
    pub group: u32,
    /// Seed of the velocities.
    pub seed: u64,
}

impl<D: RigidDim> FrozenColloidSpec<D> {
    /// The defaults around `layout` (see the type).
    pub fn new(layout: SiteLayout<D>) -> Self {
        Self {
            layout,
            centre: Vect::<D>::ZERO,
            rotation: D::IDENTITY,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            group: 0,
            seed: 0,
        }
    }
}

/// A rigid body whose constituents sit exactly on its sites, `r_i = R + Q b_i`, and move with it,
/// `v_i = V + w x (r_i - R)`. The body is driven by the summed DPD forces and torques on its
/// constituents; pairs inside the body are excluded from the forces and the virial alike (they
/// would cancel); its constraint forces enter the virial as `sum_i (r_i - R) (x) (m_i a_i - F_i)`
/// with `a_i` the rigid-body acceleration.
///
/// Time stepping is velocity Verlet for the body: half kicks of `V` and of the angular momentum
/// around a drift of `R` and an exact free rotation ([`Rotor`], symplectic, angular momentum
/// kept to round-off in 3D). The constituents' velocities are set from the body's before every
/// force evaluation, so the thermostat never sees stale velocities.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(
    bound = "",
    try_from = "FrozenColloidData<D>",
    into = "FrozenColloidData<D>"
)]
pub struct FrozenColloid<D: RigidDim> {
    layout: SiteLayout<D>,
    members: Vec<u32>,
    masses: Vec<f64>,
    mass: f64,
    centre: Vect<D>,
    velocity: Vect<D>,
    rotor: Rotor<D>,
    axes: D::Rotation,
    force: Vect<D>,
    torque: D::AngularVelocity,
    arms: Vec<Vect<D>>,
}

impl<D: RigidDim> FrozenColloid<D> {
    /// Add the constituents of a frozen body made as `spec` says to `particles` (its own
    /// group `spec.group`, on the sites of its layout placed at its centre and orientation).
    /// The body starts with the centre-of-mass velocity and angular momentum of
    /// Maxwell-Boltzmann velocities drawn at `kbt` for its constituents.
    ///
    /// ```
    /// use dpd_core::prelude::*;
    /// use glam::DVec2;
    ///
    /// let boundary = Periodic::<D2>::cube(10.0)?;
    /// let mut particles = Particles::new();
    /// let spec = FrozenColloidSpec {
    ///     centre: DVec2::splat(5.0),
    ///     ..FrozenColloidSpec::new(SiteLayout::square(0.25)?)
    /// };
    /// let body = FrozenColloid::attach(&mut particles, &boundary, spec)?;
    /// particles.add_random_fluid(&boundary, 396, 1.0, 1.0, 0, 7)?;
    /// let mut bodies = Bodies::new(vec![body]);
    /// bodies.remove_drift(&mut particles);
    /// let force = PaperDpd::paper(1.0)?;
    /// let mut sim = SimulationBuilder::new(boundary, particles, force).bodies(bodies).build()?;
    /// sim.run(50)?;
    /// // the constituents (ids 0-3, the square's corners) move as one rigid body
    /// let p = sim.particles();
    /// let at = |id| p.positions()[p.index_of(id).unwrap()];
    /// let (side, _) = sim.boundary().minimum_image(at(1) - at(0));
    /// assert!((side.length() - 0.25).abs() < 1e-9);
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn attach<B: Boundary<D>>(
        particles: &mut Particles<D>,
        boundary: &B,
        spec: FrozenColloidSpec<D>,
    ) -> Result<Self> {
        let FrozenColloidSpec {
            layout,
            centre,
            rotation,
            kbt,
            mass,
            species,
            group,
            seed,
        } = spec;
        if group == crate::system::NO_GROUP || particles.groups().contains(&group) {
            return Err(invalid(
                "group",
                group.to_string(),
                "each frozen body needs its own group (NO_GROUP and groups in use are rejected)",
            ));
        }
        let members = push_constituents(
            particles, boundary, &layout, centre, rotation, kbt, mass, species, seed,
        )?;
        for &id in &members {
            particles.set_group(id, group)?;
        }
        let states = member_states(particles, &members)?;
        let masses: Vec<f64> = states.iter().map(|s| s.2).collect();
        let arms: Vec<Vect<D>> = layout
            .offsets()
            .iter()
            .map(|&b| D::rotate(rotation, b))
            .collect();
        let (v, l) = momenta(boundary, centre, states.iter().copied());
        let inertia = layout.inertia(&masses)?;
        let q = D::compose(rotation, inertia.axes);
        let w_body = D::inertia_solve(inertia.moments, D::unrotate_angular(q, l));
        let rotor = Rotor::new(inertia.moments, q, D::rotate_angular(q, w_body))?;
        let body = Self {
            mass: masses.iter().sum(),
            layout,
            members,
            masses,
            centre,
            velocity: v,
            rotor,
            axes: inertia.axes,
            force: Vect::<D>::ZERO,
            torque: Default::default(),
            arms,
        };
        Ok(body)
    }

    /// Ids of the constituents.
    pub fn members(&self) -> &[u32] {
        &self.members
    }

    /// Centre `R` (inside the box).
    pub fn centre(&self) -> Vect<D> {
        self.centre
    }

    /// Velocity `V`.
    pub fn velocity(&self) -> Vect<D> {
        self.velocity
    }

    /// Angular velocity `w` (lab frame).
    pub fn angular_velocity(&self) -> D::AngularVelocity {
        self.rotor.angular_velocity()
    }

    /// Total mass.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Orientation of the layout frame.
    pub fn rotation(&self) -> D::Rotation {
        D::compose(self.rotor.orientation(), D::inverse(self.axes))
    }

    /// Put the constituents on the sites with the rigid-body velocities.
    fn place<B: Boundary<D>>(&mut self, c: &mut Constituents<'_, D>, boundary: &B) {
        let q = self.rotation();
        let w = self.rotor.angular_velocity();
        for k in 0..self.members.len() {
            let arm = D::rotate(q, self.layout.offsets()[k]);
            self.arms[k] = arm;
            // the image of the site nearest the constituent's stored position: positions are
            // wrapped into the box only when the neighbour list rebuilds, and its ghost images
            // follow the stored positions in between
            let r = c.position(k);
            let (d, shift) = boundary.minimum_image(self.centre + arm - r);
            c.set_position(k, r + d);
            // a constituent on the other side of a sliding face moves with that image
            c.set_velocity(k, self.velocity + D::cross(w, arm) + shift);
        }
    }

    /// The force and torque of the constituents' forces on the body.
    fn gather(&mut self, c: &Constituents<'_, D>) {
        let mut force = Vect::<D>::ZERO;
        let mut torque = D::AngularVelocity::default();
        for k in 0..self.members.len() {
            let f = c.force(k);
            force += f;
            torque += D::torque(self.arms[k], f);
        }
        self.force = force;
        self.torque = torque;
    }

    fn half_kick(&mut self, dt: f64) {
        self.velocity += self.force * (0.5 * dt / self.mass);
        self.rotor.kick(0.5 * dt, self.torque);
    }
}

/// A set of frozen bodies.
pub type FrozenColloids<D> = Bodies<FrozenColloid<D>>;

impl<D: RigidDim> Body<D> for FrozenColloid<D> {
    fn kind() -> String {
        "frozen-colloid".into()
    }

    fn members(&self) -> &[u32] {
        &self.members
    }

    fn prepare<B: Boundary<D>>(&mut self, c: &mut Constituents<'_, D>, boundary: &B) -> Result<()> {
        self.place(c, boundary);
        Ok(())
    }

    fn after_impulses<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        boundary: &B,
        before: &[Vect<D>],
    ) -> Result<()> {
        // the body takes up the impulses on its constituents, which return to rigid motion
        let (p, l) = impulses::<D>(c, self.arms.iter().copied(), before);
        self.velocity += p / self.mass;
        self.rotor.kick(1.0, l);
        self.place(c, boundary);
        Ok(())
    }

    fn after_drift<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        self.half_kick(dt);
        self.centre += self.velocity * dt;
        self.rotor.drift(dt);
        let shift = boundary.wrap(&mut self.centre);
        self.velocity += shift;
        self.place(c, boundary);
        Ok(())
    }

    fn after_force_update<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        _boundary: &B,
    ) -> Result<()> {
        self.gather(c);
        Ok(())
    }

    fn add_forces<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        _boundary: &B,
        measure: Option<&mut VirialEnergy>,
    ) -> Result<()> {
        self.gather(c);
        let force = self.force;
        if measure.is_some() {
            // constraint forces m_i a_i - F_i with the rigid acceleration
            // a_i = A + alpha x b + w x (w x b), alpha from Euler's equations
            let w = self.rotor.angular_velocity();
            let alpha = self.angular_acceleration();
            let acc = force / self.mass;
            let mut local = [[0.0; 3]; 3];
            for k in 0..self.members.len() {
                let arm = self.arms[k];
                let a = acc + D::cross(alpha, arm) + D::cross(w, D::cross(w, arm));
                let constraint = a * self.masses[k] - c.force(k);
                Vect::<D>::add_outer(&mut local, arm, constraint);
            }
            add_virial(measure, &local, 0.0);
        }
        Ok(())
    }

    fn after_kick<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        self.half_kick(dt);
        self.place(c, boundary);
        Ok(())
    }

    fn centre(&self) -> Vect<D> {
        FrozenColloid::centre(self)
    }

    fn velocity(&self) -> Vect<D> {
        FrozenColloid::velocity(self)
    }

    fn boost(&mut self, dv: Vect<D>) {
        self.velocity += dv;
    }

    fn twice_kinetic_energies<B: Boundary<D>>(&self, boundary: &B) -> (f64, f64) {
        let u = self.velocity - boundary.streaming_velocity(self.centre);
        (
            self.mass * u.length_squared(),
            2.0 * self.rotor.kinetic_energy(),
        )
    }
}

impl<D: RigidDim> FrozenColloid<D> {
    /// Angular acceleration `I^-1 (T - w x I w)` in the lab frame (principal frame inside).
    fn angular_acceleration(&self) -> D::AngularVelocity {
        let q = self.rotor.orientation();
        let i = self.rotor.inertia();
        let w_body = D::unrotate_angular(q, self.rotor.angular_velocity());
        let t_body = D::unrotate_angular(q, self.torque);
        let gyro = D::gyroscopic(i, w_body);
        D::rotate_angular(q, D::inertia_solve(i, t_body - gyro))
    }
}

/// Every field of a [`FrozenColloid`] (what a checkpoint holds, checked when read back).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct FrozenColloidData<D: RigidDim> {
    layout: SiteLayout<D>,
    members: Vec<u32>,
    masses: Vec<f64>,
    mass: f64,
    centre: Vect<D>,
    velocity: Vect<D>,
    rotor: Rotor<D>,
    axes: D::Rotation,
    force: Vect<D>,
    torque: D::AngularVelocity,
    arms: Vec<Vect<D>>,
}

impl<D: RigidDim> From<FrozenColloid<D>> for FrozenColloidData<D> {
    fn from(b: FrozenColloid<D>) -> Self {
        b.to_parts()
    }
}

impl<D: RigidDim> TryFrom<FrozenColloidData<D>> for FrozenColloid<D> {
    type Error = crate::error::DpdError;
    fn try_from(d: FrozenColloidData<D>) -> Result<Self> {
        Self::from_parts(d)
    }
}

impl<D: RigidDim> FrozenColloid<D> {
    /// Copy out every field.
    fn to_parts(&self) -> FrozenColloidData<D> {
        FrozenColloidData {
            layout: self.layout.clone(),
            members: self.members.clone(),
            masses: self.masses.clone(),
            mass: self.mass,
            centre: self.centre,
            velocity: self.velocity,
            rotor: self.rotor,
            axes: self.axes,
            force: self.force,
            torque: self.torque,
            arms: self.arms.clone(),
        }
    }

    /// A frozen body with exactly these fields. Rejects arrays whose lengths differ from the
    /// layout's, a member twice, masses that are not finite and positive, and axes not of
    /// unit length.
    fn from_parts(p: FrozenColloidData<D>) -> Result<Self> {
        let n = p.layout.len();
        for (name, len) in [
            ("members", p.members.len()),
            ("masses", p.masses.len()),
            ("arms", p.arms.len()),
        ] {
            if len != n {
                return Err(crate::error::DpdError::LengthMismatch {
                    name,
                    found: len,
                    expected: n,
                });
            }
        }
        for (k, &id) in p.members.iter().enumerate() {
            if p.members[..k].contains(&id) {
                return Err(invalid(
                    "members",
                    id.to_string(),
                    "a particle can belong to a body only once",
                ));
            }
        }
        for &m in p.masses.iter().chain([&p.mass]) {
            crate::error::positive("mass", m)?;
        }
        if !D::is_unit(p.axes) {
            return Err(invalid(
                "axes",
                format!("{:?}", p.axes),
                "must be a finite rotation of unit length",
            ));
        }
        Ok(Self {
            layout: p.layout,
            members: p.members,
            masses: p.masses,
            mass: p.mass,
            centre: p.centre,
            velocity: p.velocity,
            rotor: p.rotor,
            axes: p.axes,
            force: p.force,
            torque: p.torque,
            arms: p.arms,
        })
    }
}
