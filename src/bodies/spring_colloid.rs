//! The paper's oscillating solid body: constituents tied by linear springs to rigid, massless
//! reference sites (eqs. 13-24), with two site-update policies.

use super::constituents::Constituents;
use super::fit::{centred_offsets, fit_centred};
use super::hooks::{Bodies, Body};
use super::layout::SiteLayout;
use super::members::{add_virial, impulses, member_states, momenta, push_constituents};
use super::rotation::{Angular, RigidDim};
use super::rotor::Rotor;
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::forces::VirialEnergy;
use crate::geometry::{Vect, Vector};
use crate::system::Particles;

/// How the reference sites of a [`SpringColloid`] move.
///
/// Measured with the paper's parameters (box 10 x 10, n = 4, one colloid of 4 constituents on a
/// square of side 0.25, `H = 3000`, s = 1/2, 1,000 time units after 20 of equilibration; the
/// `single_colloid` example), constituent temperature against the target:
///
/// | policy | kBT = 1, dt = 0.01 | kBT = 1, dt = 0.0025 | kBT = 0.5, dt = 0.01 | kBT = 0.5, dt = 0.0025 |
/// |---|---|---|---|---|
/// | `Balanced` | 1.003 +- 0.008 | 0.991 +- 0.005 | 0.5006 +- 0.0023 | 0.5012 +- 0.0027 |
/// | `NewtonEuler` | 1.85 +- 0.05 | 1.95 +- 0.07 | 3.57 +- 0.04 | 5.48 +- 0.05 |
///
/// (the solvent stays at the target within 0.3 % in every case). The literal policy overheats
/// the constituents, and a smaller time step does not cure it: the error is in the model, not in
/// the integration. The mechanism: under `NewtonEuler` the base is driven by the DPD force and
/// torque on the constituents only (eqs. 20-21), while the constituents also exchange momentum
/// and angular momentum with the base through the springs, a reaction the base never feels. The
/// base therefore moves and turns on its own (its velocity and angular momentum drift away from
/// the constituents' centre-of-mass velocity and angular momentum), the springs are pulled out
/// of balance (the rms of their sum over the body is 19.6 against 75 on one constituent,
/// where a base in balance has zero), and the stiff springs keep pumping that mismatch into the
/// constituents' thermal motion. The effect is larger at lower `kBT` because the base's drift is
/// set by the DPD forces, which do not shrink with the temperature as fast as the thermal
/// motion does. A base of negligible mass (the paper's own assumption) must be in force and
/// torque balance at every instant, which is what `Balanced` imposes: the sites sit at the
/// constituents' best rigid fit, where the spring forces sum to zero force and zero torque.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SitePolicy {
    /// Massless base in force and torque balance: each step the sites are placed at the
    /// constituents' best rigid fit (centroid and optimal rotation). The default.
    #[default]
    Balanced,
    /// The paper's eqs. 20-24 as written: the base is a rigid body of mass `M = sum m_i` and
    /// the constituents' inertia, driven by the DPD force and torque on the constituents only
    /// (springs excluded), with Euler's equations in their correct form
    /// `I dw/dt = T - w x (I w)`; the sites move rigidly with the `V` and `w` of the previous
    /// step.
    NewtonEuler,
}

/// How to make one [`SpringColloid`] with [`SpringColloid::attach`]. [`SpringColloidSpec::new`]
/// gives the paper's colloid at the origin: `H = 3000`, the balanced base, constituents of mass
/// 1 and species 1 at `kBT = 1`.
#[derive(Clone, Debug)]
pub struct SpringColloidSpec<D: RigidDim> {
    /// The sites in the body frame.
    pub layout: SiteLayout<D>,
    /// Where the layout's origin goes.
    pub centre: Vect<D>,
    /// Orientation (layout frame to lab frame).
    pub rotation: D::Rotation,
    /// Spring stiffness `H` (eq. 15).
    pub stiffness: f64,
    /// How the base moves.
    pub policy: SitePolicy,
    /// Temperature of the constituents' Maxwell-Boltzmann velocities.
    pub kbt: f64,
    /// Mass of each constituent.
    pub mass: f64,
    /// Species of the constituents.
    pub species: u16,
    /// Seed of the velocities.
    pub seed: u64,
}

impl<D: RigidDim> SpringColloidSpec<D> {
    /// The paper's defaults around `layout` (see the type).
    pub fn new(layout: SiteLayout<D>) -> Self {
        Self {
            layout,
            centre: Vect::<D>::ZERO,
            rotation: D::IDENTITY,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed: 0,
        }
    }
}

/// One spring colloid: `p` constituent particles (by id), each tied by a spring of stiffness
/// `H` to its site `rbar_i = R + Q b_i` (spring force `F_S,i = -H (r_i - rbar_i)`, eq. 15).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(
    bound = "",
    try_from = "SpringColloidData<D>",
    into = "SpringColloidData<D>"
)]
pub struct SpringColloid<D: RigidDim> {
    layout: SiteLayout<D>,
    members: Vec<u32>,
    stiffness: f64,
    policy: SitePolicy,
    mass: f64,
    /// Lab position of the layout origin, kept inside the box.
    centre: Vect<D>,
    /// Layout frame to lab frame.
    rotation: D::Rotation,
    /// Principal axes to layout frame.
    axes: D::Rotation,
    /// Principal moments of inertia of the constituents on their sites.
    moments: D::Inertia,
    /// `NewtonEuler`: the base's velocity and rotational state; `Balanced`: the constituents'
    /// centre-of-mass velocity and angular velocity after the last step.
    velocity: Vect<D>,
    angular_velocity: D::AngularVelocity,
    rotor: Option<Rotor<D>>,
    /// DPD force and torque on the constituents at the last evaluation (eqs. 20-21).
    force: Vect<D>,
    torque: D::AngularVelocity,
    /// Spring force on each constituent at the last evaluation.
    spring: Vec<Vect<D>>,
    /// Constituent positions unwrapped next to `centre`.
    unwrapped: Vec<Vect<D>>,
    /// Weights of the rigid fit (all 1: the springs share one stiffness).
    unit_weights: Vec<f64>,
    /// The layout's offsets about their centroid, and the centroid (derived from `layout`).
    centred: Vec<Vect<D>>,
    centroid: Vect<D>,
    /// The centred member positions of the last fit.
    fit_scratch: Vec<Vect<D>>,
    /// Tether substeps per step (1: tethers are forces like any other).
    substeps: u32,
    /// Substeps: the members' velocities next to the centre, the velocity shift of the image
    /// each is seen through, and what the drift must add back.
    sub_velocity: Vec<Vect<D>>,
    sub_shift: Vec<Vect<D>>,
    drift_correction: Vec<Vect<D>>,
}

impl<D: RigidDim> SpringColloid<D> {
    /// Add the constituents of a colloid made as `spec` says to `particles` (on the sites of
    /// its layout placed at its centre and orientation, with Maxwell-Boltzmann velocities at
    /// its `kbt`); returns the colloid. Rejects a non-positive `stiffness` or `mass`, and a
    /// body wider than half the smallest box side.
    ///
    /// ```
    /// use dpd_core::prelude::*;
    /// use glam::DVec2;
    ///
    /// let boundary = Periodic::<D2>::cube(10.0)?;
    /// let mut particles = Particles::new();
    /// let spec = SpringColloidSpec {
    ///     centre: DVec2::splat(5.0),
    ///     ..SpringColloidSpec::new(SiteLayout::square(0.25)?)
    /// };
    /// let colloid = SpringColloid::attach(&mut particles, &boundary, spec)?;
    /// particles.add_random_fluid(&boundary, 396, 1.0, 1.0, 0, 7)?;
    /// let mut bodies = Bodies::new(vec![colloid]);
    /// bodies.remove_drift(&mut particles);
    /// let force = PaperDpd::paper(1.0)?;
    /// let mut sim = SimulationBuilder::new(boundary, particles, force).bodies(bodies).build()?;
    /// sim.run(50)?;
    /// // the balanced base keeps the springs in force balance
    /// let bodies = sim.bodies_as::<SpringColloids<D2>>().expect("spring colloids");
    /// assert!(bodies.bodies[0].spring_force_sum().length() < 1e-9);
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn attach<B: Boundary<D>>(
        particles: &mut Particles<D>,
        boundary: &B,
        spec: SpringColloidSpec<D>,
    ) -> Result<Self> {
        positive("stiffness", spec.stiffness)?;
        let members = push_constituents(
            particles,
            boundary,
            &spec.layout,
            spec.centre,
            spec.rotation,
            spec.kbt,
            spec.mass,
            spec.species,
            spec.seed,
        )?;
        Self::new(
            particles,
            boundary,
            spec.layout,
            members,
            spec.stiffness,
            spec.policy,
        )
    }

    /// A colloid over existing particles `members` (ids, one per site of `layout`), with its
    /// base placed at the members' best rigid fit.
    pub fn new<B: Boundary<D>>(
        particles: &Particles<D>,
        boundary: &B,
        layout: SiteLayout<D>,
        members: Vec<u32>,
        stiffness: f64,
        policy: SitePolicy,
    ) -> Result<Self> {
        positive("stiffness", stiffness)?;
        if members.len() != layout.len() {
            return Err(DpdError::LengthMismatch {
                name: "members",
                found: members.len(),
                expected: layout.len(),
            });
        }
        for (k, &id) in members.iter().enumerate() {
            if members[..k].contains(&id) {
                return Err(invalid(
                    "members",
                    id.to_string(),
                    "a particle can belong to a colloid only once",
                ));
            }
        }
        let states = member_states(particles, &members)?;
        let masses: Vec<f64> = states.iter().map(|s| s.2).collect();
        if masses.iter().any(|&m| m != masses[0]) {
            return Err(invalid(
                "members",
                format!("masses {masses:?}"),
                "the constituents of a colloid must have equal masses (site layouts are centred on their unweighted centroid)",
            ));
        }
        let mass = masses.iter().sum();
        let inertia = layout.inertia(&masses)?;
        let n = members.len();
        let (centred, centroid) = centred_offsets(&layout);
        let mut body = Self {
            layout,
            members,
            stiffness,
            policy,
            mass,
            centre: Vect::<D>::ZERO,
            rotation: D::IDENTITY,
            axes: inertia.axes,
            moments: inertia.moments,
            velocity: Vect::<D>::ZERO,
            angular_velocity: Default::default(),
            rotor: None,
            force: Vect::<D>::ZERO,
            torque: Default::default(),
            spring: vec![Vect::<D>::ZERO; n],
            unwrapped: vec![Vect::<D>::ZERO; n],
            unit_weights: vec![1.0; n],
            centred,
            centroid,
            fit_scratch: Vec::new(),
            substeps: 1,
            sub_velocity: Vec::new(),
            sub_shift: Vec::new(),
            drift_correction: Vec::new(),
        };
        // first guess of the centre: the first member; then the rigid fit
        body.centre = states[0].0;
        body.unwrap_from(boundary, |k| states[k].0);
        body.fit_unwrapped()?;
        if policy == SitePolicy::NewtonEuler {
            let (v, l) = momenta(boundary, body.centre, states.iter().copied());
            body.velocity = v;
            let q = D::compose(body.rotation, body.axes);
            let w_body = D::inertia_solve(inertia.moments, D::unrotate_angular(q, l));
            body.rotor = Some(Rotor::new(
                inertia.moments,
                q,
                D::rotate_angular(q, w_body),
            )?);
        }
        Ok(body)
    }

    /// Ids of the constituents, in site order.
    pub fn members(&self) -> &[u32] {
        &self.members
    }

    /// Spring stiffness `H`.
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// The site policy.
    pub fn policy(&self) -> SitePolicy {
        self.policy
    }

    /// Total mass `M = sum m_i` (eq. 14).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Lab position of the base's origin (inside the box).
    pub fn centre(&self) -> Vect<D> {
        self.centre
    }

    /// Orientation of the base (layout frame to lab frame).
    pub fn rotation(&self) -> D::Rotation {
        self.rotation
    }

    /// Lab positions of the sites, next to [`Self::centre`] (not wrapped).
    pub fn sites(&self) -> impl Iterator<Item = Vect<D>> + '_ {
        self.layout
            .offsets()
            .iter()
            .map(move |&b| self.centre + D::rotate(self.rotation, b))
    }

    /// Spring force on each constituent at the last force evaluation (paper Fig. 3, top).
    pub fn spring_forces(&self) -> &[Vect<D>] {
        &self.spring
    }

    /// Sum of the spring forces on the constituents (paper Fig. 3, bottom): zero to round-off
    /// with [`SitePolicy::Balanced`].
    pub fn spring_force_sum(&self) -> Vect<D> {
        self.spring.iter().fold(Vect::<D>::ZERO, |s, &f| s + f)
    }

    /// DPD force on the constituents at the last evaluation (eq. 20).
    pub fn dpd_force(&self) -> Vect<D> {
        self.force
    }

    /// DPD torque on the constituents about the centre at the last evaluation (eq. 21).
    pub fn dpd_torque(&self) -> D::AngularVelocity {
        self.torque
    }

    /// Velocity of the base: `V` under `NewtonEuler`, the constituents' centre-of-mass
    /// velocity under `Balanced`.
    pub fn velocity(&self) -> Vect<D> {
        self.velocity
    }

    /// Angular velocity: `w` of the base under `NewtonEuler`; under `Balanced`, the one that
    /// carries the constituents' angular momentum about the centre, `I^-1 L`.
    pub fn angular_velocity(&self) -> D::AngularVelocity {
        match &self.rotor {
            Some(r) => r.angular_velocity(),
            None => self.angular_velocity,
        }
    }

    /// Constituent positions next to the current centre (minimum image through the boundary,
    /// so a body straddling a face, periodic or Lees-Edwards, is seen whole).
    fn unwrap_from<B: Boundary<D>>(&mut self, boundary: &B, position: impl Fn(usize) -> Vect<D>) {
        for k in 0..self.members.len() {
            let r = position(k);
            self.unwrapped[k] = self.centre + boundary.minimum_image(r - self.centre).0;
        }
    }

    /// [`Self::unwrap_from`] the constituents' stored positions.
    fn unwrap_members<B: Boundary<D>>(&mut self, c: &Constituents<'_, D>, boundary: &B) {
        self.unwrap_from(boundary, |k| c.position(k));
    }

    /// Place the base at the members' best rigid fit.
    fn fit_sites<B: Boundary<D>>(&mut self, c: &Constituents<'_, D>, boundary: &B) -> Result<()> {
        self.unwrap_members(c, boundary);
        self.fit_unwrapped()
    }

    /// Place the base at the best rigid fit of the unwrapped member positions.
    fn fit_unwrapped(&mut self) -> Result<()> {
        // equal weights: every spring has the same H, so this fit balances the springs
        // the layout was checked when the body was made, and the positions are the members'
        // (finite while the step's guard passes): the fit without its checks or allocations
        let fit = fit_centred::<D>(
            &self.centred,
            self.centroid,
            &self.unwrapped,
            &self.unit_weights,
            &mut self.fit_scratch,
        );
        self.centre = fit.centre;
        self.rotation = fit.rotation;
        Ok(())
    }

    /// Newton-Euler: move the base with its own velocity and angular velocity for `dt`
    /// (eq. 24).
    fn drift_base(&mut self, dt: f64) {
        self.centre += self.velocity * dt;
        if let Some(rotor) = self.rotor.as_mut() {
            rotor.drift(dt);
            self.rotation = D::compose(rotor.orientation(), D::inverse(self.axes));
        }
    }

    /// The DPD force and torque on the constituents (eqs. 20-21) from the particles' forces,
    /// taking this body's springs out of them when `springs_included`.
    fn gather_dpd(&mut self, c: &Constituents<'_, D>, springs_included: bool) {
        let mut force = Vect::<D>::ZERO;
        let mut torque = D::AngularVelocity::default();
        for k in 0..self.members.len() {
            let mut f_dpd = c.force(k);
            if springs_included {
                f_dpd -= self.spring[k];
            }
            force += f_dpd;
            torque += D::torque(self.unwrapped[k] - self.centre, f_dpd);
        }
        self.force = force;
        self.torque = torque;
    }

    /// Site `k` in the lab frame (next to the centre).
    fn site(&self, k: usize) -> Vect<D> {
        self.centre + D::rotate(self.rotation, self.layout.offsets()[k])
    }

    /// Recompute the spring forces `F_S,k = -H (r_k - rbar_k)` (eq. 15) from the unwrapped
    /// member positions and the current sites.
    fn update_springs(&mut self) {
        for k in 0..self.members.len() {
            self.spring[k] = (self.unwrapped[k] - self.site(k)) * (-self.stiffness);
        }
    }

    /// Tether substeps of one step of `dt`: velocity Verlet of the members under their springs
    /// alone with step `dt / substeps`, the sites following (the fit, or the base's own
    /// motion). The drift that follows moves the members by their mean velocity over the step,
    /// which lands them where the substeps did; [`BodyHooks::after_drift`] then adds back the
    /// difference to their final velocity.
    fn tether_substeps<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        let n = self.members.len();
        let h = dt / f64::from(self.substeps);
        let half_h_inv_m = 0.5 * h * n as f64 / self.mass;
        // next to the centre as it is now (the last step may have wrapped it into the box)
        self.unwrap_members(c, boundary);
        for k in 0..n {
            // the velocity of the image the unwrapped position belongs to
            let shift = boundary.minimum_image(c.position(k) - self.centre).1;
            self.sub_velocity[k] = c.velocity(k) + shift;
            self.sub_shift[k] = shift;
            self.drift_correction[k] = self.unwrapped[k];
        }
        for _ in 0..self.substeps {
            for k in 0..n {
                self.sub_velocity[k] += self.spring[k] * half_h_inv_m;
                self.unwrapped[k] += self.sub_velocity[k] * h;
            }
            match self.policy {
                SitePolicy::Balanced => self.fit_unwrapped()?,
                SitePolicy::NewtonEuler => self.drift_base(h),
            }
            self.update_springs();
            for k in 0..n {
                self.sub_velocity[k] += self.spring[k] * half_h_inv_m;
            }
        }
        for k in 0..n {
            let mean = (self.unwrapped[k] - self.drift_correction[k]) / dt;
            self.drift_correction[k] = self.sub_velocity[k] - mean;
            c.set_velocity(k, mean - self.sub_shift[k]);
        }
        Ok(())
    }
}

/// A set of spring colloids, driven by any integrator through [`super::BodyHooks`].
pub type SpringColloids<D> = Bodies<SpringColloid<D>>;

impl<D: RigidDim> Body<D> for SpringColloid<D> {
    fn kind() -> String {
        "spring-colloid".into()
    }

    fn members(&self) -> &[u32] {
        &self.members
    }

    fn prepare<B: Boundary<D>>(&mut self, c: &mut Constituents<'_, D>, boundary: &B) -> Result<()> {
        self.unwrap_members(c, boundary);
        Ok(())
    }

    fn before_drift<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        if self.substeps > 1 {
            self.tether_substeps(c, boundary, dt)?;
        }
        Ok(())
    }

    fn after_impulses<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        _boundary: &B,
        before: &[Vect<D>],
    ) -> Result<()> {
        // a balanced base follows its constituents; a Newton-Euler base feels the DPD impulses
        // on them as it feels their DPD forces (eqs. 20-21)
        if self.policy == SitePolicy::NewtonEuler {
            let arms = self.unwrapped.iter().map(|&r| r - self.centre);
            let (p, l) = impulses::<D>(c, arms, before);
            self.velocity += p / self.mass;
            if let Some(rotor) = self.rotor.as_mut() {
                rotor.kick(1.0, l);
            }
        }
        Ok(())
    }

    fn set_tether_substeps(&mut self, substeps: u32) -> Result<()> {
        if substeps == 0 {
            return Err(invalid("tether substeps", "0", "must be at least 1"));
        }
        self.substeps = substeps;
        let n = self.members.len();
        self.sub_velocity = vec![Vect::<D>::ZERO; n];
        self.sub_shift = vec![Vect::<D>::ZERO; n];
        self.drift_correction = vec![Vect::<D>::ZERO; n];
        Ok(())
    }

    fn after_drift<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        if self.substeps > 1 {
            for k in 0..self.members.len() {
                c.set_velocity(k, c.velocity(k) + self.drift_correction[k]);
            }
        }
        match self.policy {
            SitePolicy::Balanced => self.fit_sites(c, boundary),
            SitePolicy::NewtonEuler => {
                // eq. 24 with V and w of the previous step (done by the substeps when split)
                if self.substeps == 1 {
                    self.drift_base(dt);
                }
                self.unwrap_members(c, boundary);
                Ok(())
            }
        }
    }

    fn add_forces<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        _boundary: &B,
        measure: Option<&mut VirialEnergy>,
    ) -> Result<()> {
        // the particles' forces are the pair forces alone at this point
        self.gather_dpd(c, false);
        self.update_springs();
        let mut local = [[0.0; 3]; 3];
        let mut energy = 0.0;
        for k in 0..self.members.len() {
            let spring = self.spring[k];
            // sub-stepped tethers act inside the substeps, not through the step's forces
            if self.substeps == 1 {
                c.add_force(k, spring);
            }
            // tether virial: sum_i (r_i - R) (x) F_S,i (docs/ARCHITECTURE.md, "The stress of bodies")
            Vect::<D>::add_outer(&mut local, self.unwrapped[k] - self.centre, spring);
            energy += 0.5 * spring.length_squared() / self.stiffness;
        }
        add_virial(measure, &local, energy);
        Ok(())
    }

    fn after_force_update<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        _boundary: &B,
    ) -> Result<()> {
        // the springs are among the particles' forces unless sub-stepped
        self.gather_dpd(c, self.substeps == 1);
        Ok(())
    }

    fn after_kick<B: Boundary<D>>(
        &mut self,
        c: &mut Constituents<'_, D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        match self.policy {
            SitePolicy::Balanced => {
                let (v, l) = momenta(boundary, self.centre, c.iter());
                self.velocity = v;
                let q = D::compose(self.rotation, self.axes);
                let w_body = D::inertia_solve(self.moments, D::unrotate_angular(q, l));
                self.angular_velocity = D::rotate_angular(q, w_body);
            }
            SitePolicy::NewtonEuler => {
                // eqs. 22-23: M dV/dt = F, I dw/dt = T - w x (I w) (the rotor's free rotation)
                self.velocity += self.force * (dt / self.mass);
                if let Some(rotor) = self.rotor.as_mut() {
                    rotor.kick(dt, self.torque);
                }
            }
        }
        // keep the centre in the box; under Lees-Edwards crossing a y face shifts V_x
        let shift = boundary.wrap(&mut self.centre);
        self.velocity += shift;
        Ok(())
    }

    fn centre(&self) -> Vect<D> {
        SpringColloid::centre(self)
    }

    fn velocity(&self) -> Vect<D> {
        SpringColloid::velocity(self)
    }

    fn boost(&mut self, dv: Vect<D>) {
        self.velocity += dv;
    }

    fn twice_kinetic_energies<B: Boundary<D>>(&self, boundary: &B) -> (f64, f64) {
        let u = self.velocity - boundary.streaming_velocity(self.centre);
        let q = D::compose(self.rotation, self.axes);
        let w = self.angular_velocity();
        let iw = D::rotate_angular(q, D::inertia_mul(self.moments, D::unrotate_angular(q, w)));
        (self.mass * u.length_squared(), w.dot(iw))
    }
}

/// Every field of a [`SpringColloid`] (what a checkpoint holds, checked when read back): what the
/// next step reads, including the last step's spring forces, gathered force and torque,
/// unwrapped positions and the substeps' carried arrays.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct SpringColloidData<D: RigidDim> {
    layout: SiteLayout<D>,
    members: Vec<u32>,
    stiffness: f64,
    policy: SitePolicy,
    mass: f64,
    centre: Vect<D>,
    rotation: D::Rotation,
    axes: D::Rotation,
    moments: D::Inertia,
    velocity: Vect<D>,
    angular_velocity: D::AngularVelocity,
    rotor: Option<Rotor<D>>,
    force: Vect<D>,
    torque: D::AngularVelocity,
    spring: Vec<Vect<D>>,
    unwrapped: Vec<Vect<D>>,
    substeps: u32,
    sub_velocity: Vec<Vect<D>>,
    sub_shift: Vec<Vect<D>>,
    drift_correction: Vec<Vect<D>>,
}

impl<D: RigidDim> From<SpringColloid<D>> for SpringColloidData<D> {
    fn from(b: SpringColloid<D>) -> Self {
        b.to_parts()
    }
}

impl<D: RigidDim> TryFrom<SpringColloidData<D>> for SpringColloid<D> {
    type Error = crate::error::DpdError;
    fn try_from(d: SpringColloidData<D>) -> Result<Self> {
        Self::from_parts(d)
    }
}

impl<D: RigidDim> SpringColloid<D> {
    /// Copy out every field.
    fn to_parts(&self) -> SpringColloidData<D> {
        SpringColloidData {
            layout: self.layout.clone(),
            members: self.members.clone(),
            stiffness: self.stiffness,
            policy: self.policy,
            mass: self.mass,
            centre: self.centre,
            rotation: self.rotation,
            axes: self.axes,
            moments: self.moments,
            velocity: self.velocity,
            angular_velocity: self.angular_velocity,
            rotor: self.rotor,
            force: self.force,
            torque: self.torque,
            spring: self.spring.clone(),
            unwrapped: self.unwrapped.clone(),
            substeps: self.substeps,
            sub_velocity: self.sub_velocity.clone(),
            sub_shift: self.sub_shift.clone(),
            drift_correction: self.drift_correction.clone(),
        }
    }

    /// A colloid with exactly these fields. Rejects what no colloid can be (so that a bad
    /// file cannot make a later step index out of bounds): arrays whose lengths differ from
    /// the layout's, a member twice, a stiffness or mass that is not finite and positive, a
    /// rotation not of unit length, zero substeps, and a rotor that the policy does not
    /// have (`NewtonEuler` has one, `Balanced` none).
    fn from_parts(p: SpringColloidData<D>) -> Result<Self> {
        let n = p.layout.len();
        for (name, len) in [
            ("members", p.members.len()),
            ("spring forces", p.spring.len()),
            ("unwrapped positions", p.unwrapped.len()),
        ] {
            if len != n {
                return Err(DpdError::LengthMismatch {
                    name,
                    found: len,
                    expected: n,
                });
            }
        }
        let carried = if p.substeps > 1 {
            n
        } else {
            p.sub_velocity.len()
        };
        for (name, len) in [
            ("substep velocities", p.sub_velocity.len()),
            ("substep shifts", p.sub_shift.len()),
            ("drift corrections", p.drift_correction.len()),
        ] {
            if len != carried || (len != 0 && len != n) {
                return Err(DpdError::LengthMismatch {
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
                    "a particle can belong to a colloid only once",
                ));
            }
        }
        positive("stiffness", p.stiffness)?;
        positive("mass", p.mass)?;
        if p.substeps == 0 {
            return Err(invalid("tether substeps", "0", "must be at least 1"));
        }
        for (name, q) in [("rotation", p.rotation), ("axes", p.axes)] {
            if !D::is_unit(q) {
                return Err(invalid(
                    name,
                    format!("{q:?}"),
                    "must be a finite rotation of unit length",
                ));
            }
        }
        if p.rotor.is_some() != (p.policy == SitePolicy::NewtonEuler) {
            return Err(invalid(
                "rotor",
                format!("{:?} with policy {:?}", p.rotor.is_some(), p.policy),
                "a Newton-Euler base has a rotor, a balanced one none",
            ));
        }
        let (centred, centroid) = centred_offsets(&p.layout);
        Ok(Self {
            layout: p.layout,
            members: p.members,
            stiffness: p.stiffness,
            policy: p.policy,
            mass: p.mass,
            centre: p.centre,
            rotation: p.rotation,
            axes: p.axes,
            moments: p.moments,
            velocity: p.velocity,
            angular_velocity: p.angular_velocity,
            rotor: p.rotor,
            force: p.force,
            torque: p.torque,
            spring: p.spring,
            unwrapped: p.unwrapped,
            unit_weights: vec![1.0; n],
            centred,
            centroid,
            fit_scratch: Vec::new(),
            substeps: p.substeps,
            sub_velocity: p.sub_velocity,
            sub_shift: p.sub_shift,
            drift_correction: p.drift_correction,
        })
    }
}
