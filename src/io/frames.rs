//! From a state to a trajectory frame: particle types and bodies ([`Labels`]), the box as a
//! (triclinic) cell ([`Cell`]), positions wrapped the way HOOMD and OVITO expect, and image
//! counts ([`HoomdFrames`]).
//!
//! # The box
//!
//! A periodic box `[0, L)` is written centred on the origin, `[-L/2, L/2)`, as HOOMD's boxes
//! are. A Lees-Edwards box is, at each instant, a periodic lattice whose second vector is
//! `(delta, L_y, 0)`, `delta` the current image offset (`Boundary::image_offset`, in
//! `[-L_x/2, L_x/2)`): the image of `r` across the upper face is `r + (delta, L_y)`. That is
//! HOOMD's triclinic box with tilt `xy = delta / L_y` (dimensionless), and OVITO's triclinic
//! cell with second vector `(delta, L_y, 0)`. The engine keeps particles in the rectangle
//! `[0, L_x) x [0, L_y)`, which is also a fundamental domain of that lattice; a writer moves
//! each particle by a multiple of `L_x` along x (an image, so nothing physical changes) into
//! the parallelogram the cell describes: `-L_x/2 <= x - xy y < L_x/2` for HOOMD (centred),
//! `0 <= x - xy y < L_x` for extended XYZ (cell at the origin). In 2D the box has
//! `L_z = 0` and `configuration/dimensions = 2` (HOOMD's convention since version 3, which
//! its GSD reader also imposes on older files), and `z = 0`.
//!
//! # Images
//!
//! GSD stores with each position its image `(i_x, i_y, i_z)`, and the unwrapped position is
//! `x_u = x + i_x L_x + xy i_y L_y`, `y_u = y + i_y L_y`, `z_u = z + i_z L_z` with the
//! frame's box. The engine does not count images, so [`HoomdFrames`] follows each particle
//! from frame to frame: it picks the images that put the unwrapped position nearest to the
//! previous frame's (the minimum image of the displacement in the current lattice). The
//! first frame has every image 0. Under Lees-Edwards the current tilt makes the unwrapped
//! position a position in the infinite sheared lattice, where the images of a particle one
//! box height apart drift apart at the image speed `U`: the counts follow the image that was
//! in the primary cell at the first frame (`tests/suite/io_gsd.rs` checks them against each
//! particle's path integrated step by step). The counts are right while no particle moves
//! more than half a box side (relative to the lattice) between two frames.

use super::gsd::GsdFrame;
use crate::boundary::Boundary;
use crate::error::{DpdError, Result, invalid};
use crate::geometry::{Dim, Vector};
use crate::system::Particles;
use std::marker::PhantomData;

/// [`DpdError::InvalidParameter`] naming `types` for no names, an empty name or one with a NUL
/// byte.
pub(crate) fn check_type_names<S: AsRef<str>>(names: &[S]) -> Result<()> {
    if names.is_empty() {
        return Err(invalid("types", "[]", "at least one type name is needed"));
    }
    match names
        .iter()
        .map(AsRef::as_ref)
        .find(|t| t.is_empty() || t.contains('\0'))
    {
        Some(t) => Err(invalid(
            "types",
            format!("{t:?}"),
            "a type name is non-empty and has no NUL byte",
        )),
        None => Ok(()),
    }
}

/// What a trajectory says of each particle beyond its state: a type name and a body, by
/// particle id.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Labels {
    types: Vec<String>,
    typeid: Vec<u32>,
    body: Vec<i32>,
}

impl Labels {
    /// `n` particles of type `types[0]` in no body. Rejects no types, an empty name and a
    /// name with a NUL byte.
    pub fn uniform(types: &[&str], n: usize) -> Result<Self> {
        check_type_names(types)?;
        Ok(Self {
            types: types.iter().map(|t| t.to_string()).collect(),
            typeid: vec![0; n],
            body: vec![-1; n],
        })
    }

    /// The type of each particle is its species: `names[s]` names species `s` (the crate's
    /// suspensions have `["solvent", "constituent"]`). Rejects a species without a name.
    pub fn by_species<D: Dim>(particles: &Particles<D>, names: &[&str]) -> Result<Self> {
        let mut l = Self::uniform(names, particles.len())?;
        for (&id, &s) in particles.ids().iter().zip(particles.species()) {
            if usize::from(s) >= names.len() {
                return Err(DpdError::UnknownSpecies {
                    index: id as usize,
                    species: usize::from(s),
                    n_species: names.len(),
                });
            }
            l.typeid[id as usize] = u32::from(s);
        }
        Ok(l)
    }

    /// Mark the constituents of body `k` with body index `k`, each body given by its member
    /// ids ([`crate::bodies::BodyHooks::body_members`]). Rejects a member id beyond the
    /// labelled particles.
    pub fn with_members(mut self, bodies: &[&[u32]]) -> Result<Self> {
        for (k, members) in bodies.iter().enumerate() {
            let index = i32::try_from(k)
                .map_err(|_| invalid("bodies", k, "body indices are int32 in GSD"))?;
            for &id in members.iter() {
                let slot = self.body.get_mut(id as usize);
                *slot.ok_or_else(|| invalid("member id", id, "beyond the labelled particles"))? =
                    index;
            }
        }
        Ok(self)
    }

    /// The labels of a simulation's particles: each species named by `names` (species
    /// beyond them `species2`, `species3`, ...; the crate's suspensions have `solvent` and
    /// `constituent`), each body's members marked with the body's index.
    pub fn of<D: Dim>(
        particles: &Particles<D>,
        bodies: &dyn crate::bodies::BodyHooks<D>,
        names: &[String],
    ) -> Result<Self> {
        let species = particles.species().iter().map(|&s| usize::from(s) + 1);
        let n_species = species.max().unwrap_or(1);
        let mut all: Vec<String> = names.to_vec();
        all.extend((all.len()..n_species).map(|s| format!("species{s}")));
        let refs: Vec<&str> = all.iter().map(String::as_str).collect();
        Self::by_species(particles, &refs)?.with_members(&bodies.body_members())
    }

    /// Set the type and body of particle `id`.
    pub fn set(&mut self, id: u32, typeid: u32, body: i32) -> Result<()> {
        if typeid as usize >= self.types.len() {
            return Err(invalid("typeid", typeid, "must name one of the types"));
        }
        let k = id as usize;
        if k >= self.typeid.len() {
            return Err(invalid("id", id, "beyond the labelled particles"));
        }
        self.typeid[k] = typeid;
        self.body[k] = body;
        Ok(())
    }

    /// The type names.
    pub fn types(&self) -> &[String] {
        &self.types
    }

    /// The type id of each particle, by id.
    pub fn typeids(&self) -> &[u32] {
        &self.typeid
    }

    /// The body of each particle, by id (-1: none).
    pub fn bodies(&self) -> &[i32] {
        &self.body
    }

    /// The type name of particle `id`.
    pub fn type_name(&self, id: u32) -> Option<&str> {
        let t = *self.typeid.get(id as usize)?;
        self.types.get(t as usize).map(String::as_str)
    }

    /// Number of particles labelled.
    pub fn len(&self) -> usize {
        self.typeid.len()
    }

    /// True when no particle is labelled.
    pub fn is_empty(&self) -> bool {
        self.typeid.is_empty()
    }

    /// [`DpdError::LengthMismatch`] unless `n` particles are labelled.
    pub(crate) fn check_len(&self, n: usize) -> Result<()> {
        if self.len() == n {
            return Ok(());
        }
        Err(DpdError::LengthMismatch {
            name: "labels",
            found: self.len(),
            expected: n,
        })
    }
}

/// The box of a frame as a cell: side lengths (`L_z = 0` in 2D) and the Lees-Edwards offset
/// as a tilt of the second cell vector (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Dimensions, 2 or 3.
    pub dimensions: u8,
    /// `L_x, L_y, L_z` (`L_z = 0` in 2D).
    pub lengths: [f64; 3],
    /// The offset of the image across the upper y face, `delta = xy L_y`.
    pub offset: f64,
}

impl Cell {
    /// The cell of `boundary` now.
    pub fn of<D: Dim, B: Boundary<D>>(boundary: &B) -> Self {
        Self {
            dimensions: D::D as u8,
            lengths: three(boundary.lengths()),
            offset: boundary.image_offset(),
        }
    }

    /// HOOMD's tilt `xy = delta / L_y`.
    pub fn tilt_xy(&self) -> f64 {
        self.offset / self.lengths[1]
    }

    /// `configuration/box`: `L_x, L_y, L_z, xy, 0, 0` in float32.
    pub fn hoomd_box(&self) -> [f32; 6] {
        let [lx, ly, lz] = self.lengths.map(|l| l as f32);
        [lx, ly, lz, self.tilt_xy() as f32, 0.0, 0.0]
    }

    /// The three cell vectors as rows (extended XYZ's `Lattice`): `(L_x, 0, 0)`,
    /// `(delta, L_y, 0)`, `(0, 0, L_z)`, the last `(0, 0, 1)` in 2D.
    pub fn vectors(&self) -> [[f64; 3]; 3] {
        let [lx, ly, lz] = self.lengths;
        let c = if self.dimensions == 2 { 1.0 } else { lz };
        [[lx, 0.0, 0.0], [self.offset, ly, 0.0], [0.0, 0.0, c]]
    }

    /// `r` (in the engine's box `[0, L)`) moved by a multiple of `L_x` into the cell's
    /// parallelogram with lower corner `origin` (`-1/2` for HOOMD's centred box, `0` for a cell
    /// at the origin): `origin L_x <= x - xy y' < (origin + 1) L_x` with `y'` the returned y.
    pub fn place<V: Vector>(&self, r: V, origin: f64) -> [f64; 3] {
        let lx = self.lengths[0];
        let mut p = three(r);
        for (x, l) in p.iter_mut().zip(self.lengths).take(V::DIM) {
            *x += origin * l;
        }
        if self.offset != 0.0 {
            let s = p[0] - self.tilt_xy() * p[1];
            p[0] -= ((s - origin * lx) / lx).floor() * lx;
        }
        p
    }
}

/// `v` as three components (`z = 0` in 2D).
fn three<V: Vector>(v: V) -> [f64; 3] {
    [0, 1, 2].map(|a| if a < V::DIM { v.get(a) } else { 0.0 })
}

/// The positions (placed in the cell of `boundary` with lower corner `origin`, see
/// [`Cell::place`]) and velocities of the particles, by id: between neighbour-list builds a
/// position may stand outside the box, and is wrapped into it.
pub(crate) fn by_id<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    boundary: &B,
    origin: f64,
) -> Vec<([f64; 3], [f64; 3])> {
    let cell = Cell::of::<D, B>(boundary);
    let mut out = vec![([0.0; 3], [0.0; 3]); particles.len()];
    for (k, &id) in particles.ids().iter().enumerate() {
        let (r, v) = particles
            .wrapped(boundary, k)
            .unwrap_or((particles.positions()[k], particles.velocities()[k]));
        out[id as usize] = (cell.place(r, origin), three(v));
    }
    out
}

/// Positions by particle id, placed in the cell of `boundary` with lower corner `origin`
/// (see [`Cell::place`]), as `f64`.
pub fn placed_by_id<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    boundary: &B,
    origin: f64,
) -> Vec<[f64; 3]> {
    by_id(particles, boundary, origin)
        .into_iter()
        .map(|(r, _)| r)
        .collect()
}

/// The largest `f32` below `hi` when `v` rounded onto it (a coordinate a hair under the upper
/// face must stay inside the half-open box in float32 too).
fn below(v: f32, hi: f32) -> f32 {
    if v >= hi && hi > 0.0 {
        f32::from_bits(hi.to_bits() - 1)
    } else {
        v
    }
}

/// The unwrapped position of `p` at image `[i_x, i_y, i_z]` in the cell of side `lengths` and
/// Lees-Edwards offset `offset` (module docs).
fn unwrapped(p: [f64; 3], [ix, iy, iz]: [f64; 3], [lx, ly, lz]: [f64; 3], offset: f64) -> [f64; 3] {
    [p[0] + ix * lx + iy * offset, p[1] + iy * ly, p[2] + iz * lz]
}

/// Turns states into HOOMD frames: particles in id order, positions in the centred (tilted)
/// box, float32, and image counts followed from frame to frame (module docs).
#[derive(Clone, Debug)]
pub struct HoomdFrames<D: Dim> {
    labels: Labels,
    /// Unwrapped position of each particle (by id) at the last frame (empty before the first).
    unwrapped: Vec<[f64; 3]>,
    _dim: PhantomData<D>,
}

impl<D: Dim> HoomdFrames<D> {
    /// Frames of particles labelled by `labels`.
    pub fn new(labels: Labels) -> Self {
        Self {
            labels,
            unwrapped: Vec::new(),
            _dim: PhantomData,
        }
    }

    /// Frames that continue a trajectory whose last frame is `last` (a run restarted from a
    /// checkpoint): the images of the next frame follow from `last`'s positions and images in
    /// its box. Since those are stored in float32, the counts are those of the uninterrupted
    /// run unless a particle moves about half a box side between two frames, where image
    /// counts are ambiguous anyway (module docs). Rejects a frame of another particle count.
    pub fn resume(labels: Labels, last: &GsdFrame) -> Result<Self> {
        labels.check_len(last.len())?;
        let lengths = [0, 1, 2].map(|a| f64::from(last.cell[a]));
        let offset = f64::from(last.cell[3]) * lengths[1];
        let unwrap = |(p, i): (&[f32; 3], &[i32; 3])| {
            unwrapped(p.map(f64::from), i.map(f64::from), lengths, offset)
        };
        Ok(Self {
            unwrapped: last.position.iter().zip(&last.image).map(unwrap).collect(),
            ..Self::new(labels)
        })
    }

    /// The labels.
    pub fn labels(&self) -> &Labels {
        &self.labels
    }

    /// The frame of `particles` in `boundary` at step `step` (no log entries). Rejects a
    /// particle count other than the labels'.
    pub fn frame<B: Boundary<D>>(
        &mut self,
        step: u64,
        particles: &Particles<D>,
        boundary: &B,
    ) -> Result<GsdFrame> {
        let n = particles.len();
        self.labels.check_len(n)?;
        let cell = Cell::of::<D, B>(boundary);
        let [lx, ly, lz] = cell.lengths;
        let hi = [lx, ly, lz].map(|l| (0.5 * l) as f32);
        let started = !self.unwrapped.is_empty() || n == 0;
        let (mut position, mut velocity, mut image) = (Vec::new(), Vec::new(), Vec::new());
        for (i, (p, v)) in by_id(particles, boundary, -0.5).into_iter().enumerate() {
            let mut img = [0i32; 3];
            if started {
                let u = self.unwrapped[i];
                let iy = ((u[1] - p[1]) / ly).round();
                let ix = ((u[0] - p[0] - iy * cell.offset) / lx).round();
                let iz = if D::D == 3 {
                    ((u[2] - p[2]) / lz).round()
                } else {
                    0.0
                };
                img = [ix as i32, iy as i32, iz as i32];
                self.unwrapped[i] = unwrapped(p, [ix, iy, iz], cell.lengths, cell.offset);
            } else {
                self.unwrapped.push(p);
            }
            let mut q = p.map(|x| x as f32);
            q[1] = below(q[1], hi[1]);
            q[2] = below(q[2], hi[2]);
            if cell.offset == 0.0 {
                q[0] = below(q[0], hi[0]);
            }
            position.push(q);
            velocity.push(v.map(|x| x as f32));
            image.push(img);
        }
        Ok(GsdFrame {
            step,
            dimensions: cell.dimensions,
            cell: cell.hoomd_box(),
            types: self.labels.types.clone(),
            typeid: self.labels.typeid.clone(),
            body: self.labels.body.clone(),
            position,
            velocity,
            image,
            log: Vec::new(),
        })
    }
}
