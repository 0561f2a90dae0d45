//! One body's view of its own particles ([`Constituents`]), and the table that gives every
//! body of a set its view, so that the bodies of a set can step on several threads at once.
//!
//! Why this is safe and deterministic: a body's hooks reach the particles only through its
//! [`Constituents`], which address the body's own members and nothing else; the table checks,
//! whenever the members or the particles' storage order change, that no particle belongs to
//! two bodies. Bodies of a set therefore never read or write the same particle, and each
//! body's result depends on that body alone, whichever thread runs it. What bodies add to a
//! shared sum (their virial) is kept per body and summed in body order.

use super::hooks::Body;
use crate::error::invalid;
use crate::error::{DpdError, Result};
use crate::geometry::{Dim, Vect};
use crate::parallel::{self, Threads};
use crate::system::Particles;
use std::marker::PhantomData;

/// Raw pointers to the arrays of a [`Particles`] set that bodies read and write.
#[derive(Clone, Copy)]
pub(crate) struct ParticleArrays<D: Dim> {
    pos: *mut Vect<D>,
    vel: *mut Vect<D>,
    force: *mut Vect<D>,
    mass: *const f64,
    id: *const u32,
}

// SAFETY: only pointers; every access goes through a `Constituents`, whose indices are
// disjoint from those of every other body (checked by `MemberTable::refresh`).
unsafe impl<D: Dim> Send for ParticleArrays<D> {}
unsafe impl<D: Dim> Sync for ParticleArrays<D> {}

impl<D: Dim> ParticleArrays<D> {
    fn of(particles: &mut Particles<D>) -> Self {
        Self {
            pos: particles.pos.as_mut_ptr(),
            vel: particles.vel.as_mut_ptr(),
            force: particles.force.as_mut_ptr(),
            mass: particles.mass.as_ptr(),
            id: particles.id.as_ptr(),
        }
    }
}

/// The particles of one body, in member order (the order of [`Body::members`]): their
/// positions, velocities, forces and masses. Values are read and written by copy, member `k`
/// at a time; a body's hooks see no other particle, which is what lets the bodies of a set
/// run on several threads with the same result as on one.
pub struct Constituents<'a, D: Dim> {
    arrays: ParticleArrays<D>,
    /// Storage index of member `k`, each below the particle count.
    index: &'a [u32],
    _particles: PhantomData<&'a mut Particles<D>>,
}

impl<D: Dim> std::fmt::Debug for Constituents<'_, D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Constituents")
            .field("index", &self.index)
            .finish()
    }
}

impl<'a, D: Dim> Constituents<'a, D> {
    /// The view of `members` (storage indices from the table, below the particle count and
    /// disjoint from every other live view's).
    fn new(arrays: ParticleArrays<D>, index: &'a [u32]) -> Self {
        Self {
            arrays,
            index,
            _particles: PhantomData,
        }
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// True without members.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Storage index of member `k` in the [`Particles`] set (to read arrays kept in storage
    /// order, such as the velocities before Shardlow's impulses).
    pub fn storage_index(&self, k: usize) -> usize {
        self.index[k] as usize
    }

    /// Id of member `k`.
    pub fn id(&self, k: usize) -> u32 {
        // SAFETY: table indices are below the particle count; ids are only read
        unsafe { *self.arrays.id.add(self.storage_index(k)) }
    }

    /// Position of member `k` (as stored: wrapped into the box only at list rebuilds).
    pub fn position(&self, k: usize) -> Vect<D> {
        // SAFETY: index below the particle count, member of this body alone (module docs)
        unsafe { *self.arrays.pos.add(self.storage_index(k)) }
    }

    /// Set the position of member `k`.
    pub fn set_position(&mut self, k: usize, r: Vect<D>) {
        // SAFETY: as for `position`; `&mut self` keeps this view's own accesses sequential
        unsafe { *self.arrays.pos.add(self.storage_index(k)) = r }
    }

    /// Velocity of member `k`.
    pub fn velocity(&self, k: usize) -> Vect<D> {
        // SAFETY: as for `position`
        unsafe { *self.arrays.vel.add(self.storage_index(k)) }
    }

    /// Set the velocity of member `k`.
    pub fn set_velocity(&mut self, k: usize, v: Vect<D>) {
        // SAFETY: as for `set_position`
        unsafe { *self.arrays.vel.add(self.storage_index(k)) = v }
    }

    /// Force on member `k`.
    pub fn force(&self, k: usize) -> Vect<D> {
        // SAFETY: as for `position`
        unsafe { *self.arrays.force.add(self.storage_index(k)) }
    }

    /// Add `f` to the force on member `k`.
    pub fn add_force(&mut self, k: usize, f: Vect<D>) {
        // SAFETY: as for `set_position`
        unsafe { *self.arrays.force.add(self.storage_index(k)) += f }
    }

    /// Mass of member `k`.
    pub fn mass(&self, k: usize) -> f64 {
        // SAFETY: as for `position`; masses are only read
        unsafe { *self.arrays.mass.add(self.storage_index(k)) }
    }

    /// `(position, velocity, mass)` of every member, in member order.
    pub fn iter(&self) -> impl Iterator<Item = (Vect<D>, Vect<D>, f64)> + Clone + '_ {
        (0..self.len()).map(|k| (self.position(k), self.velocity(k), self.mass(k)))
    }
}

/// Bodies per piece of work handed to a thread: a few hundred constituents, enough to pay
/// for the hand-over.
const BODIES_PER_PIECE: usize = 32;

/// Where every body's members are stored: the members' ids of all bodies in body order, each
/// body's range in that list, and the members' storage indices, checked disjoint.
#[derive(Clone, Debug, Default)]
pub(crate) struct MemberTable {
    ids: Vec<u32>,
    /// Body `b`'s members are `ids[offsets[b]..offsets[b + 1]]`.
    offsets: Vec<usize>,
    index: Vec<u32>,
    /// The [`Particles::version`] and length the storage indices were found for.
    version: Option<(u64, usize)>,
    /// The bodies' members were compared with the table since the last [`Self::recheck`].
    checked: bool,
}

impl MemberTable {
    /// Bring the table up to date with `bodies` and `particles`: when any body's members
    /// differ from the table's, rebuild the id list and check that no particle belongs to two
    /// bodies and every member exists; when the particles were reordered, look the members up
    /// again.
    fn refresh<D: Dim, T: Body<D>>(
        &mut self,
        bodies: &[T],
        particles: &Particles<D>,
        threads: Threads,
    ) -> Result<()> {
        // comparing every body's members costs about 5 % of a suspension's step if done at
        // every hook: it is done at the first hook after `recheck` (every step), and whenever
        // the number of bodies changed
        if !self.checked || self.offsets.len() != bodies.len() + 1 {
            if !self.same_members(bodies, threads) {
                self.rebuild_ids(bodies, particles)?;
            }
            self.checked = true;
        }
        let key = (particles.version(), particles.len());
        if self.version != Some(key) {
            let looked_up = parallel::map_chunks(threads, self.ids.len(), |range| {
                self.ids[range]
                    .iter()
                    .map(|&id| {
                        particles
                            .index_of(id)
                            .map(|i| i as u32)
                            .ok_or_else(|| missing(id))
                    })
                    .collect::<Result<Vec<u32>>>()
            });
            self.index.clear();
            for piece in looked_up {
                self.index.extend(piece?);
            }
            self.version = Some(key);
        }
        Ok(())
    }

    /// Compare the bodies' members with the table again at the next hook.
    pub(crate) fn recheck(&mut self) {
        self.checked = false;
    }

    /// True when every body's members equal the table's (compared in parallel pieces).
    fn same_members<D: Dim, T: Body<D>>(&self, bodies: &[T], threads: Threads) -> bool {
        if self.offsets.len() != bodies.len() + 1 {
            return false;
        }
        // an inline loop: the members are a handful of ids, where a call to memcmp per body
        // cost about 4 % of a suspension's step
        let same =
            |a: &[u32], b: &[u32]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x == y);
        let pieces = parallel::map_chunks(threads, bodies.len(), |range| {
            range.into_iter().all(|b| {
                same(
                    bodies[b].members(),
                    &self.ids[self.offsets[b]..self.offsets[b + 1]],
                )
            })
        });
        pieces.into_iter().all(|same| same)
    }

    fn rebuild_ids<D: Dim, T: Body<D>>(
        &mut self,
        bodies: &[T],
        particles: &Particles<D>,
    ) -> Result<()> {
        self.ids.clear();
        self.offsets.clear();
        self.offsets.push(0);
        let mut owner = vec![u32::MAX; particles.len()];
        for (b, body) in bodies.iter().enumerate() {
            for &id in body.members() {
                let i = particles.index_of(id).ok_or_else(|| missing(id))?;
                if owner[i] != u32::MAX {
                    return Err(invalid(
                        "members",
                        id.to_string(),
                        "a particle belongs to two bodies of the set (or twice to one)",
                    ));
                }
                owner[i] = b as u32;
                self.ids.push(id);
            }
            self.offsets.push(self.ids.len());
        }
        self.version = None;
        Ok(())
    }

    /// `f(body, its constituents)` for every body, on `threads` when there are enough bodies;
    /// the first error in body order.
    pub(crate) fn for_each<D: Dim, T: Body<D>>(
        &mut self,
        bodies: &mut [T],
        particles: &mut Particles<D>,
        threads: Threads,
        f: impl Fn(usize, &mut T, &mut Constituents<'_, D>) -> Result<()> + Sync + Send,
    ) -> Result<()> {
        self.refresh(bodies, particles, threads)?;
        let arrays = ParticleArrays::of(particles);
        let (index, offsets) = (&self.index, &self.offsets);
        let run = |first: usize, piece: &mut [T]| -> Result<()> {
            for (k, body) in piece.iter_mut().enumerate() {
                let b = first + k;
                let mut c = Constituents::new(arrays, &index[offsets[b]..offsets[b + 1]]);
                f(b, body, &mut c)?;
            }
            Ok(())
        };
        parallel::try_for_pieces_mut(threads, bodies, BODIES_PER_PIECE, run)
    }
}

fn missing(id: u32) -> DpdError {
    invalid("member id", id.to_string(), "no particle has this id")
}
