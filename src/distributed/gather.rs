//! The whole state on rank 0: every rank's owned particles and bodies gathered there, for the
//! operations that act on rank 0, checkpoints and comparisons (`O(N)` memory on rank 0).

use super::domain::{DistributedSimulation, lost};
use crate::bodies::{BodyHooks, RigidDim};
use crate::error::{Result, invalid};
use crate::forces::Interactions;
use crate::geometry::{Dim, Vect, Vector};
use crate::system::{NO_GROUP, ParticleArrays, Particles};

/// The whole state gathered on rank 0: every particle, sorted into the cell order of a
/// serial neighbour list built for them there, that list, and the whole body set.
pub(super) struct Gathered<D: Dim> {
    pub(super) particles: Particles<D>,
    /// The pair force and a list current for `particles` (what a serial snapshot holds, and
    /// what a serial restart rebuilds its list from).
    pub(super) interactions: Interactions<D>,
    pub(super) bodies: Box<dyn BodyHooks<D>>,
}

impl<D: RigidDim> DistributedSimulation<D> {
    /// Every rank's owned particles on rank 0 in id order (ids `0..N`), positions wrapped
    /// into the box with the velocity shift of the wrap, with their forces and rigid groups
    /// (`None` on the other ranks): for frames, checkpoints and comparisons. `O(N)` memory on
    /// rank 0; collective. The one gather of the particles: each rank's owned particles,
    /// wrapped, placed by id on rank 0.
    pub fn gather(&self) -> Result<Option<Particles<D>>> {
        let p = &self.particles;
        let mut mine = ParticleArrays::<D>::default();
        let mut outcome = Ok(());
        for k in self.owned_indices() {
            let Some((pos, vel)) = p.wrapped(&self.boundary, k) else {
                outcome = Err(lost("owned particle", p.id[k]));
                break;
            };
            mine.push_from(p, k, pos, vel, p.force[k]);
        }
        let bytes = self
            .comm
            .agree(outcome.and_then(|()| crate::io::encode(&mine)))?;
        let parts = self.comm.gather_to_root(&bytes)?;
        // rank 0's failure is every rank's: callers go on to other collectives
        let placed = parts.map(|parts| self.place_by_id(&parts)).transpose();
        self.comm.agree(placed)
    }

    /// Rank 0: the whole set in id order from every rank's particles (`parts`, the bytes of
    /// each rank's arrays).
    fn place_by_id(&self, parts: &[Vec<u8>]) -> Result<Particles<D>> {
        let n = self.n_global;
        let mut a = ParticleArrays::<D> {
            pos: vec![Vect::<D>::ZERO; n],
            vel: vec![Vect::<D>::ZERO; n],
            force: vec![Vect::<D>::ZERO; n],
            mass: vec![1.0; n],
            inv_mass: vec![1.0; n],
            species: vec![0; n],
            id: (0..n as u32).collect(),
            group: vec![NO_GROUP; n],
            grouped: false,
        };
        let mut seen = vec![false; n];
        for part in parts {
            let arrays = crate::io::decode(part, "a rank's particles")?;
            let r = Particles::<D>::from_arrays_in(arrays, n)?;
            for (k, &id) in r.id.iter().enumerate() {
                let id = id as usize;
                if seen[id] {
                    return Err(invalid("particle id", id, "is owned by two ranks"));
                }
                seen[id] = true;
                a.species[id] = r.species[k];
                a.group[id] = r.group[k];
                a.mass[id] = r.mass[k];
                a.inv_mass[id] = r.inv_mass[k];
                a.pos[id] = r.pos[k];
                a.vel[id] = r.vel[k];
                a.force[id] = r.force[k];
            }
        }
        if let Some(id) = seen.iter().position(|&s| !s) {
            return Err(invalid(
                "particle id",
                id,
                "is owned by no rank (lost in a migration)",
            ));
        }
        Particles::from_arrays(a)
    }

    /// The whole state on rank 0 (`None` elsewhere): every particle ([`Self::gather`]),
    /// sorted into the cell order of a serial neighbour list built for them there (an
    /// operation's snapshot holds the list, and a checkpoint's particles are in its order), and
    /// every body, in the order of its first particle id, as one set of the bodies' type.
    /// Fails on every rank when any fails.
    pub(super) fn gather_state(&self) -> Result<Option<Gathered<D>>> {
        let particles = self.gather()?;
        // each body keyed by its first particle id
        let mine = self.body_set().and_then(|set| {
            let mut keyed: Vec<(u32, Vec<u8>)> = Vec::with_capacity(set.count());
            for b in 0..set.count() {
                let key = set.members_of(b).first().copied().unwrap_or(u32::MAX);
                keyed.push((key, set.encode_one(b)?));
            }
            crate::io::encode(&keyed)
        });
        let parts = self.comm.gather_to_root(&self.comm.agree(mine)?)?;
        let whole = match (particles, parts) {
            (Some(particles), Some(parts)) => self.assemble(particles, &parts).map(Some),
            _ => Ok(None),
        };
        self.comm.agree(whole)
    }

    /// Rank 0: the serial list of the whole set, and the whole body set.
    fn assemble(&self, mut particles: Particles<D>, parts: &[Vec<u8>]) -> Result<Gathered<D>> {
        let mut interactions = self.fresh_interactions()?;
        interactions.refresh(&mut particles, &self.boundary, self.step)?;
        Ok(Gathered {
            particles,
            interactions,
            bodies: self.assemble_bodies(parts)?,
        })
    }

    /// Rank 0: the whole body set from every rank's keyed bodies, in the order of their
    /// first particle id.
    fn assemble_bodies(&self, parts: &[Vec<u8>]) -> Result<Box<dyn BodyHooks<D>>> {
        let mut keyed: Vec<(u32, Vec<u8>)> = Vec::new();
        for part in parts {
            keyed.extend(crate::io::decode::<Vec<(u32, Vec<u8>)>>(
                part,
                "a rank's bodies",
            )?);
        }
        keyed.sort_by_key(|&(k, _)| k);
        let bytes: Vec<&[u8]> = keyed.iter().map(|(_, b)| b.as_slice()).collect();
        self.body_set()?.assemble(&bytes)
    }
}
