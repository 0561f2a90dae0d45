//! What a set of bodies does inside a time step, so that any integrator can drive any body
//! type: [`BodyHooks`], the step hooks; [`Body`], one body of a [`Bodies`] set; [`NoBodies`].

use super::constituents::{Constituents, MemberTable};
use super::contact::{CentreContact, ContactList, contact_forces};
use super::members::{add_virial, centre_of_mass};
use crate::boundary::{Boundary, SimBox};
use crate::error::Result;
use crate::error::invalid;
use crate::forces::VirialEnergy;
use crate::geometry::{Dim, Tensor, Vect, Vector};
use crate::parallel::Threads;
use crate::system::Particles;
use std::any::Any;
use std::fmt::Debug;

/// The step hooks of the bodies of a scene, called by the integrators. A
/// velocity-Verlet-like step calls, in order:
///
/// 0. (Shardlow's splitting only) the pair impulses of the thermostat, then
///    [`BodyHooks::after_impulses`];
/// 1. the particles' half kick, [`BodyHooks::before_drift`] (bodies that sub-step their
///    tethers run the substeps here), the drift (constituents included), then
///    [`BodyHooks::after_drift`] (bodies place their sites or their constituents for the new
///    positions);
/// 2. the pair forces, then [`BodyHooks::add_forces`] (bodies gather the force and torque on
///    themselves, add tether or constraint forces to their constituents, and their virial);
/// 3. the particles' second half kick, then [`BodyHooks::after_kick`] (bodies finish their
///    own step).
///
/// Every hook has a default that does nothing, so a body type implements only the moments it
/// needs. [`NoBodies`] has `ACTIVE = false` and costs nothing.
///
/// A body type written in another crate: a harmonic trap that pulls particle 0 towards a
/// point, with its potential energy and virial in the measured stress.
///
/// ```
/// use dpd_core::bodies::{add_virial, BodyHooks};
/// use dpd_core::error::invalid;
/// use dpd_core::forces::VirialEnergy;
/// use dpd_core::prelude::*;
/// use glam::DVec2;
///
/// #[derive(Clone, Debug)]
/// struct Trap { anchor: DVec2, k: f64 }
///
/// impl BodyHooks<D2> for Trap {
///     fn add_forces(
///         &mut self,
///         particles: &mut Particles<D2>,
///         boundary: &SimBox<D2>,
///         measure: Option<&mut VirialEnergy>,
///     ) -> Result<()> {
///         let i = particles.index_of(0).ok_or(invalid("trap", 0, "no particle 0"))?;
///         let d = boundary.minimum_image(particles.positions()[i] - self.anchor).0;
///         let f = -self.k * d;
///         particles.forces_mut()[i] += f;
///         let mut virial = [[0.0; 3]; 3];
///         DVec2::add_outer(&mut virial, d, f);
///         add_virial(measure, &virial, 0.5 * self.k * d.length_squared());
///         Ok(())
///     }
/// }
///
/// let boundary = Periodic::<D2>::cube(6.0)?;
/// let particles = Particles::random_fluid(&boundary, 144, 1.0, 1.0, 5)?;
/// let force = PaperDpd::paper(1.0)?;
/// let trap = Trap { anchor: DVec2::splat(3.0), k: 10.0 };
/// let mut sim = SimulationBuilder::new(boundary, particles, force).bodies(trap).build()?;
/// sim.run(100)?;
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub trait BodyHooks<D: Dim>: Debug + Send + Sync + CloneBodies<D> + Any {
    /// `false` when there are no bodies ([`NoBodies`]): integrators skip every call.
    fn active(&self) -> bool {
        true
    }

    /// What the bodies are, for checkpoints: a restart rebuilds bodies of the crate's kinds
    /// (`"none"`, `"spring-colloid"`, `"frozen-colloid"`) by this name. The default is the
    /// type's name.
    fn kind(&self) -> String {
        std::any::type_name::<Self>().into()
    }

    /// The bodies' whole state, for a checkpoint ([`crate::io::encode`]). The default refuses:
    /// a body type that keeps state must save it for a restart to continue bit for bit.
    fn save(&self) -> Result<Vec<u8>> {
        Err(invalid(
            "bodies",
            self.kind(),
            "this body type cannot be saved in a checkpoint (implement BodyHooks::save and load)",
        ))
    }

    /// The ids of each body's particles, body by body (for writers that label particles by
    /// body); the default has none.
    fn body_members(&self) -> Vec<&[u32]> {
        Vec::new()
    }

    /// Replace the state by one [`Self::save`] wrote.
    fn load(&mut self, _bytes: &[u8]) -> Result<()> {
        Err(invalid(
            "bodies",
            self.kind(),
            "this body type cannot be restored from a checkpoint (implement BodyHooks::save and load)",
        ))
    }

    /// Called once before the first force evaluation.
    fn prepare(&mut self, _particles: &mut Particles<D>, _boundary: &SimBox<D>) -> Result<()> {
        Ok(())
    }

    /// After the particles' first half kick, before they drift by `dt`.
    fn before_drift(
        &mut self,
        _particles: &mut Particles<D>,
        _boundary: &SimBox<D>,
        _dt: f64,
    ) -> Result<()> {
        Ok(())
    }

    /// After velocities were changed by pair impulses (Shardlow's sweep); `before` holds every
    /// particle's velocity before them, in storage order. Bodies take up the impulses on their
    /// constituents: a rigid body absorbs them and puts its constituents back on rigid
    /// velocities, a Newton-Euler base is kicked by them.
    fn after_impulses(
        &mut self,
        _particles: &mut Particles<D>,
        _boundary: &SimBox<D>,
        _before: &[Vect<D>],
    ) -> Result<()> {
        Ok(())
    }

    /// Integrate tethers with `substeps` velocity-Verlet substeps of `dt / substeps` inside
    /// each step ([`crate::integrators::TetherSplit`]); 1 (the default) leaves the tether forces
    /// among the particles' forces like any other. Bodies without tethers ignore it.
    fn set_tether_substeps(&mut self, _substeps: u32) -> Result<()> {
        Ok(())
    }

    /// The threads the next hooks may use (the simulation sets them before every step; the
    /// results do not depend on them). The default ignores them.
    fn set_threads(&mut self, _threads: Threads) {}

    /// After the particles drifted by `dt` (positions are wrapped only when the neighbour
    /// list rebuilds: see [`Particles::wrapped`]).
    fn after_drift(
        &mut self,
        _particles: &mut Particles<D>,
        _boundary: &SimBox<D>,
        _dt: f64,
    ) -> Result<()> {
        Ok(())
    }

    /// After the pair forces were computed: add the bodies' own forces to the particles
    /// ([`Particles::forces_mut`]), and their contribution to the virial and the potential
    /// energy when `measure` is given ([`add_virial`](super::add_virial)).
    fn add_forces(
        &mut self,
        _particles: &mut Particles<D>,
        _boundary: &SimBox<D>,
        _measure: Option<&mut VirialEnergy>,
    ) -> Result<()> {
        Ok(())
    }

    /// The pair forces on the particles changed after [`BodyHooks::add_forces`] (DPD-VV's
    /// dissipative update): bodies that gather the force and torque on themselves gather them
    /// again (without adding anything to the particles).
    fn after_force_update(
        &mut self,
        _particles: &mut Particles<D>,
        _boundary: &SimBox<D>,
    ) -> Result<()> {
        Ok(())
    }

    /// After the particles' final half kick of a step of `dt`.
    fn after_kick(
        &mut self,
        _particles: &mut Particles<D>,
        _boundary: &SimBox<D>,
        _dt: f64,
    ) -> Result<()> {
        Ok(())
    }

    /// The state of every body for observers ([`crate::simulation::Snapshot::bodies`]),
    /// written into `out` (cleared first). The default reports none.
    fn states(&self, _boundary: &SimBox<D>, out: &mut Vec<BodyState<D>>) {
        out.clear();
    }

    /// Add the streaming velocity `u(R)` of `boundary` at each body's centre to the body's own
    /// velocity, after [`Particles::add_streaming_velocity`] did so for the particles (a
    /// sheared run started on its flow). The default does nothing: bodies that keep no
    /// velocity of their own follow their constituents.
    fn add_streaming_velocity(&mut self, _boundary: &SimBox<D>) {}

    /// Make the bodies repel each other through their centres of mass ([`CentreContact`]),
    /// or stop it with `None`. The crate's [`Bodies`] sets carry a contact (saved in their
    /// checkpoints); the default refuses one, naming the body type.
    fn set_contact(&mut self, contact: Option<CentreContact>) -> Result<()> {
        match contact {
            None => Ok(()),
            Some(_) => Err(invalid(
                "bodies.contact",
                self.kind(),
                "this body type has no centre-to-centre contact (the crate's Bodies sets do)",
            )),
        }
    }

    /// The centre-to-centre contact the bodies repel each other with, if any.
    fn contact(&self) -> Option<CentreContact> {
        None
    }
}

/// What an observer sees of one body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState<D: Dim> {
    /// Centre (inside the box).
    pub centre: Vect<D>,
    /// Velocity of the centre.
    pub velocity: Vect<D>,
    /// Twice the translational kinetic energy relative to the streaming profile,
    /// `M |V - u(R)|^2`.
    pub twice_translational: f64,
    /// Twice the rotational kinetic energy `w . I w`.
    pub twice_rotational: f64,
}

/// Translational and rotational temperatures of bodies, `sum M |V - u|^2 / (d N_b)` and
/// `sum w . I w / (n_rot N_b)` with `n_rot` = 1 in 2D and 3 in 3D (equipartition; no degrees
/// of freedom removed for the total momentum). `(0, 0)` without bodies.
pub fn body_temperatures<D: Dim>(states: &[BodyState<D>]) -> (f64, f64) {
    let (mut t, mut r) = (0.0, 0.0);
    for s in states {
        t += s.twice_translational;
        r += s.twice_rotational;
    }
    let n = states.len().max(1) as f64;
    let n_rot = if D::D == 2 { 1.0 } else { 3.0 };
    (t / (D::D as f64 * n), r / (n_rot * n))
}

/// A scene without bodies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NoBodies;

impl<D: Dim> BodyHooks<D> for NoBodies {
    fn active(&self) -> bool {
        false
    }
    fn kind(&self) -> String {
        "none".into()
    }
    fn save(&self) -> Result<Vec<u8>> {
        Ok(Vec::new())
    }
    fn load(&mut self, _bytes: &[u8]) -> Result<()> {
        Ok(())
    }
}

/// Cloning behind a box, for every `Clone` body set.
pub trait CloneBodies<D: Dim> {
    /// A copy behind a new box.
    fn clone_bodies(&self) -> Box<dyn BodyHooks<D>>;
}

impl<D: Dim, T: BodyHooks<D> + Clone> CloneBodies<D> for T {
    fn clone_bodies(&self) -> Box<dyn BodyHooks<D>> {
        Box::new(self.clone())
    }
}

impl<D: Dim> Clone for Box<dyn BodyHooks<D>> {
    fn clone(&self) -> Self {
        self.clone_bodies()
    }
}

/// One body of a [`Bodies`] set. Its hooks are the moments of a step of [`BodyHooks`], each
/// seeing only the body's own particles ([`Constituents`], in the order of
/// [`Body::members`]), so that [`Bodies`] can run the bodies of a set on several threads with
/// the same bits as on one. A particle belongs to at most one body of a set (checked).
pub trait Body<D: Dim>:
    Clone + Debug + Send + Sync + serde::Serialize + serde::de::DeserializeOwned + 'static
{
    /// What the body is, for checkpoints ([`BodyHooks::kind`] of its set); the default is the
    /// type's name.
    fn kind() -> String {
        std::any::type_name::<Self>().into()
    }

    /// Ids of the body's particles; its [`Constituents`] follow this order.
    fn members(&self) -> &[u32];

    /// Once before the first force evaluation ([`BodyHooks::prepare`]).
    fn prepare<B: Boundary<D>>(
        &mut self,
        _c: &mut Constituents<'_, D>,
        _boundary: &B,
    ) -> Result<()> {
        Ok(())
    }

    /// After the first half kick, before the drift ([`BodyHooks::before_drift`]).
    fn before_drift<B: Boundary<D>>(
        &mut self,
        _c: &mut Constituents<'_, D>,
        _boundary: &B,
        _dt: f64,
    ) -> Result<()> {
        Ok(())
    }

    /// After pair impulses ([`BodyHooks::after_impulses`]); `before` holds every particle's
    /// velocity before them in storage order ([`Constituents::storage_index`]).
    fn after_impulses<B: Boundary<D>>(
        &mut self,
        _c: &mut Constituents<'_, D>,
        _boundary: &B,
        _before: &[Vect<D>],
    ) -> Result<()> {
        Ok(())
    }

    /// Tether substeps per step ([`BodyHooks::set_tether_substeps`]).
    fn set_tether_substeps(&mut self, _substeps: u32) -> Result<()> {
        Ok(())
    }

    /// After the drift ([`BodyHooks::after_drift`]).
    fn after_drift<B: Boundary<D>>(
        &mut self,
        _c: &mut Constituents<'_, D>,
        _boundary: &B,
        _dt: f64,
    ) -> Result<()> {
        Ok(())
    }

    /// After the pair forces ([`BodyHooks::add_forces`]): add the body's forces to its
    /// constituents, and its virial and potential energy to `measure` when given (a
    /// body's own, summed over the set in body order).
    fn add_forces<B: Boundary<D>>(
        &mut self,
        _c: &mut Constituents<'_, D>,
        _boundary: &B,
        _measure: Option<&mut VirialEnergy>,
    ) -> Result<()> {
        Ok(())
    }

    /// The pair forces changed after [`Body::add_forces`] ([`BodyHooks::after_force_update`]).
    fn after_force_update<B: Boundary<D>>(
        &mut self,
        _c: &mut Constituents<'_, D>,
        _boundary: &B,
    ) -> Result<()> {
        Ok(())
    }

    /// After the final half kick ([`BodyHooks::after_kick`]).
    fn after_kick<B: Boundary<D>>(
        &mut self,
        _c: &mut Constituents<'_, D>,
        _boundary: &B,
        _dt: f64,
    ) -> Result<()> {
        Ok(())
    }

    /// Centre of the body (inside the box).
    fn centre(&self) -> Vect<D>;
    /// Velocity of the centre.
    fn velocity(&self) -> Vect<D>;
    /// Translational and rotational kinetic energy, twice: `M |V - u(R)|^2` (with `u` the
    /// streaming profile) and `w . I w`.
    fn twice_kinetic_energies<B: Boundary<D>>(&self, boundary: &B) -> (f64, f64);
    /// Add `dv` to the body's own velocity (after the particles were boosted by the same, e.g.
    /// by [`Particles::remove_drift`]).
    fn boost(&mut self, dv: Vect<D>);

    /// What an observer sees of the body ([`BodyState`]).
    fn state<B: Boundary<D>>(&self, boundary: &B) -> BodyState<D> {
        let (t, r) = self.twice_kinetic_energies(boundary);
        BodyState {
            centre: self.centre(),
            velocity: self.velocity(),
            twice_translational: t,
            twice_rotational: r,
        }
    }
}

/// A set of bodies of one type, driven by any integrator through [`BodyHooks`]. Its hooks run
/// the bodies on the simulation's threads ([`BodyHooks::set_threads`]) when there are enough
/// of them; the results are the same bits for any thread count.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Bodies<T> {
    /// The bodies.
    pub bodies: Vec<T>,
    /// Where every body's members are stored (found again after a restart).
    #[serde(skip)]
    table: MemberTable,
    #[serde(skip)]
    threads: Threads,
    /// Each body's virial and energy at the last measured force evaluation, summed in body
    /// order.
    #[serde(skip)]
    measures: Vec<VirialEnergy>,
    /// A repulsion between the bodies' centres of mass, if any ([`BodyHooks::set_contact`]).
    contact: Option<CentreContact>,
    #[serde(skip)]
    contact_list: ContactList,
}

impl<T> Bodies<T> {
    /// A set of `bodies`.
    pub fn new(bodies: Vec<T>) -> Self {
        Self {
            bodies,
            table: MemberTable::default(),
            threads: Threads::serial(),
            measures: Vec::new(),
            contact: None,
            contact_list: ContactList::default(),
        }
    }

    /// Every body's own forces ([`Body::add_forces`]), each body's virial in its own slot and
    /// summed in body order.
    fn add_own_forces<D: Dim>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        measure: Option<&mut VirialEnergy>,
    ) -> Result<()>
    where
        T: Body<D>,
    {
        let Some(measure) = measure else {
            return self.each(particles, |_, b, c| b.add_forces(c, boundary, None));
        };
        // each body's virial in its own slot, then summed in body order
        let mut slots = std::mem::take(&mut self.measures);
        slots.clear();
        slots.resize(self.bodies.len(), VirialEnergy::default());
        let out = crate::parallel::Disjoint::new(&mut slots);
        let done = self.each(particles, |k, b, c| {
            // SAFETY: slot k belongs to body k alone, and k < bodies.len() == slots.len()
            let slot = unsafe { out.get_mut(k) };
            b.add_forces(c, boundary, Some(slot))
        });
        for m in &slots {
            measure.accumulate(m);
        }
        self.measures = slots;
        done
    }

    /// Every body's centre of mass (inside the box) and mass, from its constituents: what
    /// [`CentreContact`] acts between.
    fn centres_of_mass<D: Dim>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
    ) -> Result<Vec<(Vect<D>, f64)>>
    where
        T: Body<D>,
    {
        let mut out = vec![(Vect::<D>::ZERO, 0.0); self.bodies.len()];
        let slots = crate::parallel::Disjoint::new(&mut out);
        self.each(particles, |k, _, c| {
            let members = (0..c.len()).map(|i| (c.position(i), c.mass(i)));
            if let Some(com) = centre_of_mass(boundary, members) {
                // SAFETY: slot k belongs to body k alone, and k < bodies.len() == out.len()
                *unsafe { slots.get_mut(k) } = com;
            }
            Ok(())
        })?;
        Ok(out)
    }

    /// Add the [`CentreContact`] forces, shared among each body's particles by mass, and their
    /// virial and energy to `measure`.
    fn add_contact_forces<D: Dim>(
        &mut self,
        contact: &CentreContact,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        measure: Option<&mut VirialEnergy>,
    ) -> Result<()>
    where
        T: Body<D>,
    {
        let centres = self.centres_of_mass(particles, boundary)?;
        let mut forces = vec![Vect::<D>::ZERO; centres.len()];
        let mut virial = Tensor::default();
        let energy = contact_forces(
            contact,
            &mut self.contact_list,
            &centres,
            boundary,
            &mut forces,
            &mut virial,
        );
        add_virial(measure, &virial, energy);
        self.each(particles, |k, _, c| {
            let per_mass = forces[k] * (1.0 / centres[k].1);
            for i in 0..c.len() {
                let f = per_mass * c.mass(i);
                c.add_force(i, f);
            }
            Ok(())
        })
    }

    /// `f(index, body, its constituents)` for every body, on the set's threads.
    fn each<D: Dim>(
        &mut self,
        particles: &mut Particles<D>,
        f: impl Fn(usize, &mut T, &mut Constituents<'_, D>) -> Result<()> + Sync + Send,
    ) -> Result<()>
    where
        T: Body<D>,
    {
        self.table
            .for_each(&mut self.bodies, particles, self.threads, f)
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    /// True without bodies.
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    /// Remove the particles' total momentum and boost every body with them, so that bodies
    /// holding their own velocity stay in step with their constituents.
    pub fn remove_drift<D: Dim>(&mut self, particles: &mut Particles<D>)
    where
        T: Body<D>,
    {
        let v = particles.remove_drift();
        for b in &mut self.bodies {
            b.boost(-v);
        }
    }

    /// Start the particles and the bodies on the streaming profile of `boundary`: every
    /// particle gets `u(r)` ([`Particles::add_streaming_velocity`]) and every body `u(R)` at
    /// its centre, so that the start-up of the shear flow (a diffusion time `L^2 n / eta`,
    /// about 130 time units in the paper's box) is skipped.
    pub fn start_on_flow<D: Dim, B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
    ) where
        T: Body<D>,
    {
        particles.add_streaming_velocity(boundary);
        for b in &mut self.bodies {
            let u = boundary.streaming_velocity(b.centre());
            b.boost(u);
        }
    }

    /// Translational and rotational temperatures of the bodies ([`body_temperatures`]).
    pub fn temperatures<D: Dim, B: Boundary<D>>(&self, boundary: &B) -> (f64, f64)
    where
        T: Body<D>,
    {
        let states: Vec<BodyState<D>> = self.bodies.iter().map(|b| b.state(boundary)).collect();
        body_temperatures(&states)
    }
}

// The loops over the bodies of a set: every hook runs them here, in one place.
impl<D: Dim, T: Body<D>> BodyHooks<D> for Bodies<T> {
    fn kind(&self) -> String {
        T::kind()
    }

    fn save(&self) -> Result<Vec<u8>> {
        crate::io::encode(self)
    }

    fn body_members(&self) -> Vec<&[u32]> {
        self.bodies.iter().map(|b| b.members()).collect()
    }

    /// Also refuses a state saved with another centre contact than this set's, when this
    /// set has bodies (a restart with other body-body forces would continue silently).
    fn load(&mut self, bytes: &[u8]) -> Result<()> {
        let saved: Self = crate::io::decode(bytes, "bodies")?;
        if !self.bodies.is_empty() && saved.contact != self.contact {
            return Err(invalid(
                "bodies.contact",
                format!("{:?}", self.contact),
                "differs from the contact the checkpoint was saved with",
            ));
        }
        *self = saved;
        Ok(())
    }

    fn prepare(&mut self, particles: &mut Particles<D>, boundary: &SimBox<D>) -> Result<()> {
        self.each(particles, |_, b, c| b.prepare(c, boundary))
    }

    fn before_drift(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        dt: f64,
    ) -> Result<()> {
        self.each(particles, |_, b, c| b.before_drift(c, boundary, dt))
    }

    fn after_impulses(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        before: &[Vect<D>],
    ) -> Result<()> {
        if before.len() != particles.len() {
            return Err(crate::error::DpdError::LengthMismatch {
                name: "velocities before the impulses",
                found: before.len(),
                expected: particles.len(),
            });
        }
        self.each(particles, |_, b, c| b.after_impulses(c, boundary, before))
    }

    fn set_tether_substeps(&mut self, substeps: u32) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.set_tether_substeps(substeps))
    }

    /// Also has the set compare its bodies' members with its table of storage indices at the
    /// next hook (the simulation calls this before every step; drive the hooks by hand after
    /// changing [`Bodies::bodies`], and call it again).
    fn set_threads(&mut self, threads: Threads) {
        self.threads = threads;
        self.table.recheck();
    }

    fn after_drift(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        dt: f64,
    ) -> Result<()> {
        self.each(particles, |_, b, c| b.after_drift(c, boundary, dt))
    }

    fn add_forces(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        mut measure: Option<&mut VirialEnergy>,
    ) -> Result<()> {
        self.add_own_forces(particles, boundary, measure.as_deref_mut())?;
        match self.contact.take() {
            Some(contact) => {
                let done = self.add_contact_forces(&contact, particles, boundary, measure);
                self.contact = Some(contact);
                done
            }
            None => Ok(()),
        }
    }

    fn set_contact(&mut self, contact: Option<CentreContact>) -> Result<()> {
        if let Some(c) = &contact {
            c.validate()?;
        }
        self.contact = contact;
        self.contact_list = ContactList::default();
        Ok(())
    }

    fn contact(&self) -> Option<CentreContact> {
        self.contact.clone()
    }
    fn after_force_update(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
    ) -> Result<()> {
        self.each(particles, |_, b, c| b.after_force_update(c, boundary))
    }

    fn after_kick(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        dt: f64,
    ) -> Result<()> {
        self.each(particles, |_, b, c| b.after_kick(c, boundary, dt))
    }

    fn states(&self, boundary: &SimBox<D>, out: &mut Vec<BodyState<D>>) {
        out.clear();
        out.extend(self.bodies.iter().map(|b| b.state(boundary)));
    }

    fn add_streaming_velocity(&mut self, boundary: &SimBox<D>) {
        for b in &mut self.bodies {
            let u = boundary.streaming_velocity(b.centre());
            b.boost(u);
        }
    }
}
