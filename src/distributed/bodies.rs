//! What the decomposition needs of a set of bodies beyond its step hooks: each body's members,
//! centre and bytes, so that a body moves from rank to rank with its particles.
//!
//! The crate's sets ([`NoBodies`], [`Bodies`] of [`SpringColloid`] and of [`FrozenColloid`])
//! are found behind a `dyn BodyHooks` by downcasting; a body travels as
//! [`crate::io::encode`]`(&body)` (the body types derive `serde`), so it arrives bit for bit as
//! it left.

use crate::bodies::{Bodies, Body, BodyHooks, FrozenColloid, NoBodies, RigidDim, SpringColloid};
use crate::error::{DpdError, Result, invalid};
use crate::geometry::{Dim, Vect, Vector};
use crate::parallel::Threads;
use std::any::Any;

/// A set of bodies that the ranks can split and hand on.
pub(super) trait BodySet<D: Dim> {
    /// Number of bodies held.
    fn count(&self) -> usize;
    /// Ids of the particles of body `k`.
    fn members_of(&self, k: usize) -> &[u32];
    /// Centre of body `k` (as the body keeps it; not necessarily inside the box).
    fn centre_of(&self, k: usize) -> Vect<D>;
    /// The bytes body `k` travels as.
    fn encode_one(&self, k: usize) -> Result<Vec<u8>>;
    /// Keep the bodies whose flag in `keep` is set, in order, then add those decoded from
    /// `arrivals`; the set then runs its hooks on `threads`.
    fn rebuild(&mut self, keep: &[bool], arrivals: &[&[u8]], threads: Threads) -> Result<()>;
    /// A new set of the same type made of the bodies `bodies` (each one body's bytes), in
    /// order: how rank 0 puts the whole set together from the ranks' parts.
    fn assemble(&self, bodies: &[&[u8]]) -> Result<Box<dyn BodyHooks<D>>>;
}

impl<D: Dim> BodySet<D> for NoBodies {
    fn count(&self) -> usize {
        0
    }
    fn members_of(&self, _k: usize) -> &[u32] {
        &[]
    }
    fn centre_of(&self, _k: usize) -> Vect<D> {
        Vect::<D>::ZERO
    }
    fn encode_one(&self, _k: usize) -> Result<Vec<u8>> {
        Ok(Vec::new())
    }
    fn rebuild(&mut self, _keep: &[bool], _arrivals: &[&[u8]], _threads: Threads) -> Result<()> {
        Ok(())
    }
    fn assemble(&self, _bodies: &[&[u8]]) -> Result<Box<dyn BodyHooks<D>>> {
        Ok(Box::new(NoBodies))
    }
}

impl<D: Dim, T: Body<D>> BodySet<D> for Bodies<T> {
    fn count(&self) -> usize {
        self.bodies.len()
    }
    fn members_of(&self, k: usize) -> &[u32] {
        self.bodies[k].members()
    }
    fn centre_of(&self, k: usize) -> Vect<D> {
        self.bodies[k].centre()
    }
    fn encode_one(&self, k: usize) -> Result<Vec<u8>> {
        crate::io::encode(&self.bodies[k])
    }
    fn rebuild(&mut self, keep: &[bool], arrivals: &[&[u8]], threads: Threads) -> Result<()> {
        let mut bodies: Vec<T> = std::mem::take(&mut self.bodies)
            .into_iter()
            .zip(keep)
            .filter_map(|(b, &k)| k.then_some(b))
            .collect();
        for bytes in arrivals {
            bodies.push(crate::io::decode(bytes, "a migrating body")?);
        }
        // a new set: its table of members' storage indices is made again at the next hook
        *self = Bodies::new(bodies);
        BodyHooks::<D>::set_threads(self, threads);
        Ok(())
    }
    fn assemble(&self, bodies: &[&[u8]]) -> Result<Box<dyn BodyHooks<D>>> {
        let set: Vec<T> = bodies
            .iter()
            .map(|b| crate::io::decode(b, "a gathered body"))
            .collect::<Result<_>>()?;
        Ok(Box::new(Bodies::new(set)))
    }
}

/// The crate's body sets behind `bodies` (`None` for a body type of another crate).
pub(super) fn body_set<D: RigidDim>(bodies: &dyn BodyHooks<D>) -> Option<&dyn BodySet<D>> {
    let any = bodies as &dyn Any;
    if let Some(b) = any.downcast_ref::<NoBodies>() {
        Some(b)
    } else if let Some(b) = any.downcast_ref::<Bodies<SpringColloid<D>>>() {
        Some(b)
    } else {
        let b = any.downcast_ref::<Bodies<FrozenColloid<D>>>();
        b.map(|b| b as &dyn BodySet<D>)
    }
}

/// [`body_set`], mutably.
pub(super) fn body_set_mut<D: RigidDim>(
    bodies: &mut dyn BodyHooks<D>,
) -> Option<&mut dyn BodySet<D>> {
    let any = bodies as &mut dyn Any;
    if any.is::<NoBodies>() {
        any.downcast_mut::<NoBodies>()
            .map(|b| b as &mut dyn BodySet<D>)
    } else if any.is::<Bodies<SpringColloid<D>>>() {
        let b = any.downcast_mut::<Bodies<SpringColloid<D>>>();
        b.map(|b| b as &mut dyn BodySet<D>)
    } else {
        let b = any.downcast_mut::<Bodies<FrozenColloid<D>>>();
        b.map(|b| b as &mut dyn BodySet<D>)
    }
}

/// The error of bodies the decomposition cannot hand from rank to rank.
pub(super) fn not_distributed<D: Dim>(bodies: &dyn BodyHooks<D>) -> DpdError {
    invalid(
        "bodies",
        bodies.kind(),
        "cannot be distributed (the ranks hand on spring-colloid and frozen-colloid \
                 bodies only)",
    )
}

/// The largest distance of a body's particle from the body's centre among `set`'s bodies,
/// through the box's minimum image; `position(id)` finds a member (`None`: lost).
pub(super) fn extent<D: Dim>(
    set: &dyn BodySet<D>,
    boundary: &impl crate::boundary::Boundary<D>,
    position: impl Fn(u32) -> Option<Vect<D>>,
) -> Result<f64> {
    let mut extent = 0.0f64;
    for b in 0..set.count() {
        let c = set.centre_of(b);
        for &id in set.members_of(b) {
            let r = position(id).ok_or(super::domain::lost("body member", id))?;
            let (d, _) = boundary.minimum_image(r - c);
            extent = extent.max(d.length_squared().sqrt());
        }
    }
    Ok(extent)
}
