//! Particle storage: one array per property (structure of arrays).
//!
//! Storage order is not id order: the neighbour list sorts particles by cell so that the pair
//! loop walks memory in order. Every particle keeps the id it was given when added, and
//! [`Particles::index_of`] finds it. Noise is keyed by ids, so reordering changes nothing physical.

use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::{Dim, Vect, Vector};
use crate::parallel::{self, Threads};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The group of a particle that belongs to no rigid group.
pub const NO_GROUP: u32 = u32::MAX;

/// The particles of a simulation.
#[derive(Clone, Debug)]
pub struct Particles<D: Dim> {
    pub(crate) pos: Vec<Vect<D>>,
    pub(crate) vel: Vec<Vect<D>>,
    pub(crate) force: Vec<Vect<D>>,
    pub(crate) mass: Vec<f64>,
    pub(crate) inv_mass: Vec<f64>,
    pub(crate) species: Vec<u16>,
    pub(crate) id: Vec<u32>,
    /// Rigid group (frozen body) of each particle, [`NO_GROUP`] for none: pairs within one
    /// group are excluded from the pair forces and the virial.
    pub(crate) group: Vec<u32>,
    /// True when some particle has a group.
    pub(crate) grouped: bool,
    /// `index_of_id[id]` = storage index.
    index_of_id: Vec<u32>,
    /// Changes (to a value no other set has had) whenever particles are added, reordered or
    /// regrouped; a neighbour list built for another version is stale.
    version: u64,
    scratch_vec: Vec<Vect<D>>,
    scratch_f64: Vec<f64>,
    scratch_u16: Vec<u16>,
    scratch_u32: Vec<u32>,
}

impl<D: Dim> Default for Particles<D> {
    fn default() -> Self {
        Self::new()
    }
}

impl<D: Dim> Particles<D> {
    /// No particles.
    pub fn new() -> Self {
        Self {
            pos: Vec::new(),
            vel: Vec::new(),
            force: Vec::new(),
            mass: Vec::new(),
            inv_mass: Vec::new(),
            species: Vec::new(),
            id: Vec::new(),
            group: Vec::new(),
            grouped: false,
            index_of_id: Vec::new(),
            version: next_version(),
            scratch_vec: Vec::new(),
            scratch_f64: Vec::new(),
            scratch_u16: Vec::new(),
            scratch_u32: Vec::new(),
        }
    }

    /// Add a particle; returns its id (ids count up from 0 in the order of addition).
    /// The position is checked against the box when the simulation is built.
    pub fn push(&mut self, pos: Vect<D>, vel: Vect<D>, mass: f64, species: u16) -> Result<u32> {
        positive("mass", mass)?;
        if !vel.is_finite() {
            return Err(invalid("velocity", format!("{vel}"), "must be finite"));
        }
        let id = u32::try_from(self.pos.len()).map_err(|_| {
            invalid(
                "n_particles",
                self.pos.len().to_string(),
                "at most 2^32 - 1 particles",
            )
        })?;
        self.index_of_id.push(id);
        self.pos.push(pos);
        self.vel.push(vel);
        self.force.push(Vect::<D>::ZERO);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.species.push(species);
        self.id.push(id);
        self.group.push(NO_GROUP);
        self.version = next_version();
        Ok(id)
    }

    /// `n` particles of mass `mass` at uniformly random positions in `boundary`, with
    /// Maxwell-Boltzmann velocities at `kbt` and zero total momentum, species 0.
    pub fn random_fluid<B: Boundary<D>>(
        boundary: &B,
        n: usize,
        kbt: f64,
        mass: f64,
        seed: u64,
    ) -> Result<Self> {
        let mut p = Self::new();
        p.add_random_fluid(boundary, n, kbt, mass, 0, seed)?;
        p.remove_drift();
        Ok(p)
    }

    /// Add `n` particles of mass `mass` and species `species` at uniformly random positions,
    /// with Maxwell-Boltzmann velocities at `kbt` (the total momentum is left as it comes; see
    /// [`Self::remove_drift`]).
    pub fn add_random_fluid<B: Boundary<D>>(
        &mut self,
        boundary: &B,
        n: usize,
        kbt: f64,
        mass: f64,
        species: u16,
        seed: u64,
    ) -> Result<()> {
        positive("mass", mass)?;
        crate::error::non_negative("kbt", kbt)?;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let l = boundary.lengths();
        let scale = (kbt / mass).sqrt();
        for _ in 0..n {
            let r = Vect::<D>::from_fn(|a| rng.r#gen::<f64>() * l.get(a));
            let v = Vect::<D>::from_fn(|_| gaussian(&mut rng) * scale);
            self.push(r, v, mass, species)?;
        }
        Ok(())
    }

    /// Subtract the centre-of-mass velocity so that the total momentum is zero; returns the
    /// velocity removed (bodies holding their own velocity must be boosted by minus it, see
    /// [`crate::bodies::Body::boost`]).
    pub fn remove_drift(&mut self) -> Vect<D> {
        let m: f64 = self.mass.iter().sum();
        if m > 0.0 {
            let vcm = self.momentum() / m;
            for v in &mut self.vel {
                *v -= vcm;
            }
            vcm
        } else {
            Vect::<D>::ZERO
        }
    }

    /// Add the boundary's streaming velocity (the linear shear profile under Lees-Edwards) to
    /// every particle, so that a sheared run starts near its steady state.
    pub fn add_streaming_velocity<B: Boundary<D>>(&mut self, boundary: &B) {
        for (v, &r) in self.vel.iter_mut().zip(&self.pos) {
            *v += boundary.streaming_velocity(r);
        }
    }

    /// Wrap every position into the box of `boundary`, with the velocity shift of each
    /// crossing (the Lees-Edwards push), as a neighbour-list build does. Between builds a
    /// running simulation's particles may stand slightly outside the box, which
    /// [`crate::simulation::SimulationBuilder::build`] refuses: wrap a copy of them to start a
    /// new simulation from that state. Non-finite positions are left as they are (and then
    /// refused by the build).
    pub fn wrap_into<B: Boundary<D>>(&mut self, boundary: &B) {
        for (r, v) in self.pos.iter_mut().zip(self.vel.iter_mut()) {
            if r.is_finite() {
                *v += boundary.wrap(r);
            }
        }
    }

    /// Total momentum `sum m v`.
    pub fn momentum(&self) -> Vect<D> {
        self.vel
            .iter()
            .zip(&self.mass)
            .fold(Vect::<D>::ZERO, |acc, (&v, &m)| acc + v * m)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Positions, in storage order. Between two builds of the neighbour list positions are
    /// not wrapped into the box: a particle that crossed a face stands outside it (by at most
    /// the distance the list's skin allows, plus, under shear, the flow's displacement) until
    /// the next build wraps it back. Use [`crate::boundary::Boundary::wrap`] on a copy for a
    /// position inside the box.
    pub fn positions(&self) -> &[Vect<D>] {
        &self.pos
    }

    /// Particle `k` (storage index) brought into the box: its position wrapped by
    /// `boundary`, and its velocity as the image there moves (under Lees-Edwards an image
    /// across a sliding face moves with the image velocity). `None` for `k` out of range.
    pub fn wrapped<B: Boundary<D>>(&self, boundary: &B, k: usize) -> Option<(Vect<D>, Vect<D>)> {
        let mut r = *self.pos.get(k)?;
        let shift = boundary.wrap(&mut r);
        Some((r, self.vel[k] + shift))
    }

    /// Replace every position (storage order; the caller checked the length), as a new
    /// particle set version: a neighbour list built before is stale.
    pub(crate) fn replace_positions(&mut self, positions: &[Vect<D>]) {
        self.pos.copy_from_slice(positions);
        self.version = next_version();
    }

    /// Velocities, in storage order.
    pub fn velocities(&self) -> &[Vect<D>] {
        &self.vel
    }

    /// Velocities, mutable (to impose a profile, rescale, ...).
    pub fn velocities_mut(&mut self) -> &mut [Vect<D>] {
        &mut self.vel
    }

    /// Forces of the last evaluation, in storage order.
    pub fn forces(&self) -> &[Vect<D>] {
        &self.force
    }

    /// The forces, mutable: what a body type adds its tether, trap or constraint forces to
    /// (in [`crate::bodies::BodyHooks::add_forces`]), and what an integrator written outside
    /// the crate may fill.
    pub fn forces_mut(&mut self) -> &mut [Vect<D>] {
        &mut self.force
    }

    /// Masses, in storage order.
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// Species, in storage order.
    pub fn species(&self) -> &[u16] {
        &self.species
    }

    /// Ids, in storage order.
    pub fn ids(&self) -> &[u32] {
        &self.id
    }

    /// Rigid groups, in storage order ([`NO_GROUP`] for a free particle).
    pub fn groups(&self) -> &[u32] {
        &self.group
    }

    /// Put particle `id` in rigid group `group`: its pairs with other members of the group are
    /// excluded from the pair forces and the virial (a frozen body's internal forces cancel).
    pub fn set_group(&mut self, id: u32, group: u32) -> Result<()> {
        let k = self
            .index_of(id)
            .ok_or_else(|| invalid("id", id.to_string(), "no particle has this id"))?;
        self.group[k] = group;
        self.grouped |= group != NO_GROUP;
        self.version = next_version();
        Ok(())
    }

    /// True when particles `k` and `l` (storage indices) belong to the same rigid group.
    #[inline(always)]
    pub(crate) fn same_group(&self, k: usize, l: usize) -> bool {
        self.group[k] != NO_GROUP && self.group[k] == self.group[l]
    }

    /// Storage index of the particle with id `id`.
    pub fn index_of(&self, id: u32) -> Option<usize> {
        // a set holding part of the ids (a rank's share of a domain decomposition) has holes
        self.index_of_id
            .get(id as usize)
            .filter(|&&i| i != u32::MAX)
            .map(|&i| i as usize)
    }

    /// Check every position against the box.
    pub fn check_inside<B: Boundary<D>>(&self, boundary: &B) -> Result<()> {
        for (k, &r) in self.pos.iter().enumerate() {
            if !boundary.contains(r) {
                return Err(DpdError::ParticleOutsideBox {
                    index: self.id[k] as usize,
                    position: format!("{r}"),
                });
            }
        }
        Ok(())
    }

    /// Reorder storage so that new index `k` holds what was at `order[k]`.
    pub(crate) fn permute(&mut self, order: &[u32], threads: Threads) {
        // a gather per array, in pieces (in parallel when it pays; a copy, so the same bits)
        fn apply<T: Copy + Default + Send + Sync>(
            v: &mut Vec<T>,
            order: &[u32],
            scratch: &mut Vec<T>,
            threads: Threads,
        ) {
            scratch.clear();
            scratch.resize(order.len(), T::default());
            let src: &[T] = v;
            parallel::for_chunks_mut(threads, scratch, |off, out| {
                for (o, &k) in out.iter_mut().zip(&order[off..]) {
                    *o = src[k as usize];
                }
            });
            std::mem::swap(v, scratch);
        }
        apply(&mut self.pos, order, &mut self.scratch_vec, threads);
        apply(&mut self.vel, order, &mut self.scratch_vec, threads);
        apply(&mut self.force, order, &mut self.scratch_vec, threads);
        apply(&mut self.mass, order, &mut self.scratch_f64, threads);
        apply(&mut self.inv_mass, order, &mut self.scratch_f64, threads);
        apply(&mut self.species, order, &mut self.scratch_u16, threads);
        apply(&mut self.id, order, &mut self.scratch_u32, threads);
        apply(&mut self.group, order, &mut self.scratch_u32, threads);
        for (k, &id) in self.id.iter().enumerate() {
            self.index_of_id[id as usize] = k as u32;
        }
        self.version = next_version();
    }

    /// A value that changes whenever particles are added, reordered or regrouped, and that no
    /// other particle set has had (a clone shares it until either changes): what a neighbour
    /// list checks to know it was built for these particles in this order.
    pub fn version(&self) -> u64 {
        self.version
    }
}

/// A fresh [`Particles::version`].
fn next_version() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// Every array of [`Particles`] in storage order: what a checkpoint holds of them (read back
/// through [`Particles::from_arrays`], which checks it).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub(crate) struct ParticleArrays<D: Dim> {
    pub(crate) pos: Vec<Vect<D>>,
    pub(crate) vel: Vec<Vect<D>>,
    pub(crate) force: Vec<Vect<D>>,
    pub(crate) mass: Vec<f64>,
    pub(crate) inv_mass: Vec<f64>,
    pub(crate) species: Vec<u16>,
    pub(crate) id: Vec<u32>,
    pub(crate) group: Vec<u32>,
    pub(crate) grouped: bool,
}

/// [`ParticleArrays`] borrowed from a [`Particles`], so that saving does not copy the arrays.
#[derive(serde::Serialize)]
#[serde(bound = "")]
struct ParticleArraysRef<'a, D: Dim> {
    pos: &'a [Vect<D>],
    vel: &'a [Vect<D>],
    force: &'a [Vect<D>],
    mass: &'a [f64],
    inv_mass: &'a [f64],
    species: &'a [u16],
    id: &'a [u32],
    group: &'a [u32],
    grouped: bool,
}

impl<D: Dim> serde::Serialize for Particles<D> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        ParticleArraysRef::<D> {
            pos: &self.pos,
            vel: &self.vel,
            force: &self.force,
            mass: &self.mass,
            inv_mass: &self.inv_mass,
            species: &self.species,
            id: &self.id,
            group: &self.group,
            grouped: self.grouped,
        }
        .serialize(s)
    }
}

impl<'de, D: Dim> serde::Deserialize<'de> for Particles<D> {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> std::result::Result<Self, De::Error> {
        let arrays = ParticleArrays::<D>::deserialize(d)?;
        Particles::from_arrays(arrays).map_err(serde::de::Error::custom)
    }
}

impl<D: Dim> ParticleArrays<D> {
    /// Append particle `k` of `p` at position `pos` with velocity `vel` and force `force`.
    #[cfg(feature = "mpi")]
    pub(crate) fn push_from(
        &mut self,
        p: &Particles<D>,
        k: usize,
        pos: Vect<D>,
        vel: Vect<D>,
        force: Vect<D>,
    ) {
        self.pos.push(pos);
        self.vel.push(vel);
        self.force.push(force);
        self.mass.push(p.mass[k]);
        self.inv_mass.push(p.inv_mass[k]);
        self.species.push(p.species[k]);
        self.id.push(p.id[k]);
        self.group.push(p.group[k]);
    }
}

impl<D: Dim> Particles<D> {
    /// The arrays, taken out (`grouped` as it was).
    #[cfg(feature = "mpi")]
    pub(crate) fn into_arrays(self) -> ParticleArrays<D> {
        ParticleArrays {
            pos: self.pos,
            vel: self.vel,
            force: self.force,
            mass: self.mass,
            inv_mass: self.inv_mass,
            species: self.species,
            id: self.id,
            group: self.group,
            grouped: self.grouped,
        }
    }

    /// Refuse a species index beyond the force's `n_species`.
    pub(crate) fn check_species(&self, n_species: usize) -> Result<()> {
        match self.species.iter().position(|&s| s as usize >= n_species) {
            Some(k) => Err(DpdError::UnknownSpecies {
                index: self.id[k] as usize,
                species: self.species[k] as usize,
                n_species,
            }),
            None => Ok(()),
        }
    }

    /// Particles from arrays in storage order, bit for bit as given. Rejects arrays of unequal
    /// lengths, ids that are not a permutation of `0..n`, a mass that is not finite and
    /// positive, an inverse mass or a position, velocity or force that is not finite (no valid
    /// state has them); positions are checked against the box by whoever knows it.
    pub(crate) fn from_arrays(a: ParticleArrays<D>) -> Result<Self> {
        let n = a.pos.len();
        Self::from_arrays_in(a, n)
    }

    /// [`Self::from_arrays`] for a part of a larger set: the ids are distinct and below
    /// `n_ids` (a rank's particles and halo copies in a domain decomposition keep their global
    /// ids, so that the pair noise, keyed by ids, is the one the whole set would draw).
    pub(crate) fn from_arrays_in(a: ParticleArrays<D>, n_ids: usize) -> Result<Self> {
        let n = a.pos.len();
        for (name, len) in [
            ("velocities", a.vel.len()),
            ("forces", a.force.len()),
            ("masses", a.mass.len()),
            ("inverse masses", a.inv_mass.len()),
            ("species", a.species.len()),
            ("ids", a.id.len()),
            ("groups", a.group.len()),
        ] {
            if len != n {
                return Err(DpdError::LengthMismatch {
                    name,
                    found: len,
                    expected: n,
                });
            }
        }
        let bad = |name: &'static str, k: usize, value: String, reason: &'static str| {
            invalid(name, format!("{value} (storage index {k})"), reason)
        };
        let mut index_of_id = vec![u32::MAX; n_ids];
        let rule = if n_ids == n {
            "ids must be a permutation of 0..n"
        } else {
            "ids must be distinct and below the number of particles"
        };
        for (k, &id) in a.id.iter().enumerate() {
            match index_of_id.get_mut(id as usize) {
                Some(slot) if *slot == u32::MAX => *slot = k as u32,
                _ => return Err(bad("id", k, id.to_string(), rule)),
            }
        }
        for k in 0..n {
            let (m, im) = (a.mass[k], a.inv_mass[k]);
            if !(m.is_finite() && m > 0.0) {
                return Err(bad("mass", k, m.to_string(), "must be finite and > 0"));
            }
            if !(im.is_finite() && im > 0.0) {
                return Err(bad(
                    "inverse mass",
                    k,
                    im.to_string(),
                    "must be finite and > 0",
                ));
            }
            for (name, v) in [
                ("position", a.pos[k]),
                ("velocity", a.vel[k]),
                ("force", a.force[k]),
            ] {
                if !v.is_finite() {
                    return Err(bad(name, k, format!("{v}"), "must be finite"));
                }
            }
        }
        Ok(Self {
            pos: a.pos,
            vel: a.vel,
            force: a.force,
            mass: a.mass,
            inv_mass: a.inv_mass,
            species: a.species,
            id: a.id,
            // a group without the flag would let a frozen body's internal pairs interact
            grouped: a.grouped || a.group.iter().any(|&g| g != NO_GROUP),
            group: a.group,
            index_of_id,
            version: next_version(),
            scratch_vec: Vec::new(),
            scratch_f64: Vec::new(),
            scratch_u16: Vec::new(),
            scratch_u32: Vec::new(),
        })
    }
}

/// A standard normal variable by Box-Muller (initialisation only; the pair noise is hashed).
pub(crate) fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.r#gen::<f64>();
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
