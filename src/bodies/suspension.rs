//! Placing bodies in a box: random non-overlapping centres and random orientations.

use super::frozen_colloid::{FrozenColloid, FrozenColloidSpec, FrozenColloids};
use super::layout::SiteLayout;
use super::rotation::{Angular, RigidDim};
use super::spring_colloid::{SitePolicy, SpringColloid, SpringColloidSpec, SpringColloids};
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{Result, non_negative, positive};
use crate::geometry::{Vect, Vector};
use crate::system::{Particles, gaussian};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// How far beyond a 3D layout's outer radius the solvent starts ([`SuspensionSpec::new`]), in
/// units of `r_c = 1`. A particle started in the shell itself, in a gap between sites, sits on
/// the ridge of their repulsion and may be pushed inwards; half a cut-off beyond the sites it
/// is only pushed out. (Measured: with the clearance at the outer radius alone, one solvent
/// particle of 1,536 started inside a shell of 92 sites of radius 1.4 and stayed there.)
pub const SHELL_CLEARANCE: f64 = 0.5;

/// `n` centres uniformly at random in `boundary`, every two at least `min_distance` apart
/// (minimum image), each with a random orientation (2D: uniform angle; 3D: a rotation by an
/// angle uniform in `[0, pi)` about a uniformly random axis, which is random but not uniform on
/// the rotation group). Fails with a named error when
/// 10,000 attempts per body do not find room.
pub fn random_placements<D: RigidDim, B: Boundary<D>>(
    boundary: &B,
    n: usize,
    min_distance: f64,
    seed: u64,
) -> Result<Vec<(Vect<D>, D::Rotation)>> {
    non_negative("min_distance", min_distance)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let l = boundary.lengths();
    let mut out: Vec<(Vect<D>, D::Rotation)> = Vec::with_capacity(n);
    for _ in 0..n {
        let mut placed = false;
        for _ in 0..10_000 {
            let c = Vect::<D>::from_fn(|a| rng.r#gen::<f64>() * l.get(a));
            let free = out.iter().all(|(o, _)| {
                boundary.minimum_image(c - *o).0.length_squared() >= min_distance * min_distance
            });
            if free {
                out.push((c, random_rotation::<D>(&mut rng)));
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(invalid(
                "n_bodies",
                n.to_string(),
                "no room for this many bodies at the requested minimum centre distance (the lattice placement holds more)",
            ));
        }
    }
    Ok(out)
}

/// `n` centres on a random subset of the sites of a lattice that fills `boundary`, each with a
/// random orientation (as [`random_placements`]). The lattice is face-centred cubic in 3D (4
/// sites per cell) and centred rectangular in 2D (2 per cell: a square lattice turned by 45
/// degrees when the cells are square), with as many cells along each axis as make the cells
/// nearly cubic
/// and hold at least `n` sites; the subset and the orientations come from `seed`. Fails with
/// a named error when two sites would be closer than `min_distance` (minimum image): the
/// fraction is beyond what the lattice holds at that distance.
pub fn lattice_placements<D: RigidDim, B: Boundary<D>>(
    boundary: &B,
    n: usize,
    min_distance: f64,
    seed: u64,
) -> Result<Vec<(Vect<D>, D::Rotation)>> {
    non_negative("min_distance", min_distance)?;
    let l = boundary.lengths();
    let basis: &[[f64; 3]] = if D::D == 3 {
        &[
            [0.0, 0.0, 0.0],
            [0.5, 0.5, 0.0],
            [0.5, 0.0, 0.5],
            [0.0, 0.5, 0.5],
        ]
    } else {
        &[[0.0, 0.0, 0.0], [0.5, 0.5, 0.0]]
    };
    // the cell edge that holds n sites in the volume, then whole cells per axis, grown along
    // the axis whose cells are longest until they hold n
    let edge = (boundary.volume() * basis.len() as f64 / n.max(1) as f64).powf(1.0 / D::D as f64);
    let mut cells: Vec<usize> = (0..D::D)
        .map(|a| ((l.get(a) / edge).floor() as usize).max(1))
        .collect();
    while cells.iter().product::<usize>() * basis.len() < n {
        let a = (0..D::D)
            .max_by(|&i, &j| (l.get(i) / cells[i] as f64).total_cmp(&(l.get(j) / cells[j] as f64)))
            .unwrap_or(0);
        cells[a] += 1;
    }
    let cell = Vect::<D>::from_fn(|a| l.get(a) / cells[a] as f64);
    // nearest sites: the half face diagonal of a cell, or one cell edge when shorter
    let mut nearest = f64::INFINITY;
    for a in 0..D::D {
        nearest = nearest.min(cell.get(a));
        for b in 0..a {
            nearest = nearest.min(0.5 * cell.get(a).hypot(cell.get(b)));
        }
    }
    if nearest < min_distance {
        return Err(invalid(
            "n_bodies",
            format!("{n} (lattice sites {nearest:.3} apart)"),
            "the lattice that holds this many bodies is closer than the minimum centre distance",
        ));
    }
    let mut sites = Vec::new();
    let total: usize = cells.iter().product();
    for c in 0..total {
        let mut rest = c;
        let index: Vec<usize> = (0..D::D)
            .map(|a| {
                let i = rest % cells[a];
                rest /= cells[a];
                i
            })
            .collect();
        for b in basis {
            sites.push(Vect::<D>::from_fn(|a| {
                (index[a] as f64 + b[a]) * cell.get(a)
            }));
        }
    }
    // a seeded partial Fisher-Yates shuffle picks the occupied sites
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let j = rng.gen_range(k..sites.len());
        sites.swap(k, j);
        out.push((sites[k], random_rotation::<D>(&mut rng)));
    }
    Ok(out)
}

/// A random orientation (see [`random_placements`]).
fn random_rotation<D: RigidDim>(rng: &mut impl Rng) -> D::Rotation {
    // 2D: uniform in [0, 2 pi); 3D: uniform in [0, pi) about a random axis
    let turns = if D::D == 2 { 2.0 } else { 1.0 };
    let angle = rng.r#gen::<f64>() * std::f64::consts::PI * turns;
    // a random direction in angle space: in 2D the one axis with a random sign
    let mut axis = D::AngularVelocity::default();
    for _ in 0..8 {
        let trial = random_angular::<D>(rng);
        if trial.norm_squared() > 1e-6 {
            axis = trial * (1.0 / trial.norm_squared().sqrt());
            break;
        }
    }
    D::rotate_by(D::IDENTITY, axis * angle)
}

/// A Gaussian angular vector (isotropic).
fn random_angular<D: RigidDim>(rng: &mut impl Rng) -> D::AngularVelocity {
    // build it as the torque of two Gaussian vectors' cross product: isotropic in 3D, a signed
    // scalar in 2D, without knowing the representation
    let a = Vect::<D>::from_fn(|_| gaussian(rng));
    let b = Vect::<D>::from_fn(|_| gaussian(rng));
    D::torque(a, b)
}

/// A suspension: `n_bodies` bodies of `layout` at random non-overlapping positions (centres at
/// least `min_distance` apart, [`random_placements`]) and random orientations, in a solvent
/// that fills the box to number density `density`: constituents (species 1) replace solvent
/// particles (species 0), so the total stays `round(density V)`. Velocities are
/// Maxwell-Boltzmann at `kbt` with zero total momentum. [`SuspensionSpec::springs`] makes spring
/// colloids (`stiffness`, `policy`), [`SuspensionSpec::frozen`] frozen ones.
///
/// Every value is checked before anything is placed: a count whose constituents alone exceed
/// `round(density V)` is rejected at once (a tiny exclusion radius asks for millions of
/// bodies), and placement gives up after 10,000 tries per body.
///
/// ```
/// use dpd_core::prelude::*;
///
/// let boundary = LeesEdwards::<D2>::steady(10.0, 0.1)?;
/// let spec = SuspensionSpec {
///     n_bodies: 11,
///     min_distance: 0.76,
///     ..SuspensionSpec::new(SiteLayout::square(0.25)?)
/// };
/// let (mut particles, mut bodies) = spec.springs(&boundary)?;
/// assert_eq!(particles.len(), 400);
/// bodies.start_on_flow(&mut particles, &boundary);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Debug)]
pub struct SuspensionSpec<D: RigidDim> {
    /// Number density of all particles, constituents included (4, the paper's).
    pub density: f64,
    /// Number of bodies (0: the fluid alone).
    pub n_bodies: usize,
    /// The sites of every body.
    pub layout: SiteLayout<D>,
    /// Smallest distance between two centres at the start (0.8).
    pub min_distance: f64,
    /// Spring colloids: stiffness `H` (3000, the paper's).
    pub stiffness: f64,
    /// Spring colloids: how the base moves (balanced).
    pub policy: SitePolicy,
    /// Temperature of the initial velocities (1).
    pub kbt: f64,
    /// Seed of the placement and of the velocities.
    pub seed: u64,
    /// Where the bodies go.
    pub placement: Placement,
    /// No solvent particle starts closer than this to a body's centre. [`SuspensionSpec::new`]
    /// sets the layout's outer radius plus [`SHELL_CLEARANCE`] in 3D, so that no solvent is
    /// trapped inside a closed shell (a sphere's interior is not fluid: a particle there stays,
    /// see [`crate::observe::LeakCheck`]), and 0 in 2D, where the paper's colloids are four
    /// sites the solvent passes between (this keeps the paper's starting states).
    pub solvent_clearance: f64,
    /// How much solvent there is. `None` (the paper's convention, [`SuspensionSpec::new`]):
    /// constituents replace solvent particles, `round(density V)` particles in all.
    /// `Some(v)`: the solvent fills the volume the bodies leave it, `round(density (V - N v))`
    /// solvent particles, the constituents in addition, where `v` is the volume one body takes
    /// from the solvent (its excess volume `integral (1 - g(q)) dV`, from the solvent's g(q)
    /// around one body: [`crate::scene::RunReport::excess_volume`]). Hollow 3D shells need it:
    /// with the paper's convention a shell's constituents take the solvent's place while the
    /// shell keeps it out of its interior too, so the solvent thins (measured: the pressure of
    /// the 3D standard fluid falls from 23.70 to 22.78 with 27 shells of 12 sites in a box of
    /// 1,000) and with it the viscosity the relative viscosity is taken against.
    pub excluded_volume: Option<f64>,
}

/// Where [`SuspensionSpec`] puts its bodies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Placement {
    /// At random non-overlapping centres with random orientations ([`random_placements`];
    /// seeds: the placement `seed`, body `k` `seed + 1 + k`, the solvent `seed ^ 0x5017`).
    #[default]
    Random,
    /// One body at the centre of the box, in its layout's orientation (the paper's Figs. 3
    /// and 4; seeds: the body `seed ^ 0xC0`, the solvent `seed`). Needs `n_bodies = 1`.
    Centre,
    /// On a random subset of the sites of a lattice that fills the box ([`lattice_placements`]:
    /// face-centred cubic in 3D, centred rectangular in 2D), with random orientations: a start
    /// for fractions that random placement cannot reach (it jams near phi 0.38 in 3D). Same
    /// seeds as [`Placement::Random`].
    Lattice,
}

impl<D: RigidDim> SuspensionSpec<D> {
    /// The paper's suspension settings with no bodies yet, around `layout` (see the fields).
    pub fn new(layout: SiteLayout<D>) -> Self {
        let solvent_clearance = if D::D == 3 {
            layout.max_radius() + SHELL_CLEARANCE
        } else {
            0.0
        };
        Self {
            solvent_clearance,
            excluded_volume: None,
            density: 4.0,
            n_bodies: 0,
            layout,
            min_distance: 0.8,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            seed: 0,
            placement: Placement::Random,
        }
    }

    /// Centres, orientations and velocity seeds of the bodies, and the seed of the solvent.
    #[allow(clippy::type_complexity)]
    fn placements<B: Boundary<D>>(
        &self,
        boundary: &B,
    ) -> Result<(Vec<(Vect<D>, D::Rotation, u64)>, u64)> {
        match self.placement {
            Placement::Random | Placement::Lattice => {
                let place = if self.placement == Placement::Random {
                    random_placements::<D, B>
                } else {
                    lattice_placements::<D, B>
                };
                let p = place(boundary, self.n_bodies, self.min_distance, self.seed)?;
                let seeded = p
                    .into_iter()
                    .enumerate()
                    .map(|(k, (c, q))| (c, q, self.seed.wrapping_add(1 + k as u64)))
                    .collect();
                Ok((seeded, self.seed ^ 0x5017))
            }
            Placement::Centre => {
                if self.n_bodies != 1 {
                    return Err(invalid(
                        "n_bodies",
                        self.n_bodies.to_string(),
                        "the centred placement holds exactly one body",
                    ));
                }
                let centre = boundary.lengths() * 0.5;
                Ok((vec![(centre, D::IDENTITY, self.seed ^ 0xC0)], self.seed))
            }
        }
    }

    /// The number of particles in all: `round(density V)` after checking that the bodies'
    /// constituents fit among them, or with an excluded volume the solvent of the free volume
    /// and the constituents.
    fn total<B: Boundary<D>>(&self, boundary: &B) -> Result<usize> {
        crate::error::positive("density", self.density)?;
        non_negative("kbt", self.kbt)?;
        let needed = self.n_bodies.saturating_mul(self.layout.len());
        let volume = match self.excluded_volume {
            None => boundary.volume(),
            Some(v) => {
                non_negative("excluded_volume", v)?;
                boundary.volume() - self.n_bodies as f64 * v
            }
        };
        if volume.is_nan() || volume < 0.0 {
            return Err(invalid(
                "excluded_volume",
                format!("{:?}", self.excluded_volume),
                "the bodies' excluded volumes exceed the box",
            ));
        }
        let solvent = (self.density * volume).round();
        if solvent.is_nan() || solvent >= 1e9 {
            return Err(invalid(
                "density",
                format!("{}", self.density),
                "asks for more than 10^9 particles in this box",
            ));
        }
        let solvent = solvent as usize;
        if self.excluded_volume.is_some() {
            return Ok(solvent + needed);
        }
        if needed > solvent {
            return Err(invalid(
                "n_bodies",
                self.n_bodies.to_string(),
                "the bodies' constituents alone exceed the particles of this density",
            ));
        }
        Ok(solvent)
    }

    /// The suspension with spring colloids.
    pub fn springs<B: Boundary<D>>(
        &self,
        boundary: &B,
    ) -> Result<(Particles<D>, SpringColloids<D>)> {
        positive("stiffness", self.stiffness)?;
        let (mut particles, bodies) =
            self.assemble(boundary, |particles, _, centre, rotation, seed| {
                SpringColloid::attach(
                    particles,
                    boundary,
                    SpringColloidSpec {
                        layout: self.layout.clone(),
                        centre,
                        rotation,
                        stiffness: self.stiffness,
                        policy: self.policy,
                        kbt: self.kbt,
                        mass: 1.0,
                        species: 1,
                        seed,
                    },
                )
            })?;
        let mut bodies = SpringColloids::new(bodies);
        bodies.remove_drift(&mut particles);
        Ok((particles, bodies))
    }

    /// The same suspension with frozen bodies (each its own rigid group).
    pub fn frozen<B: Boundary<D>>(
        &self,
        boundary: &B,
    ) -> Result<(Particles<D>, FrozenColloids<D>)> {
        let (mut particles, bodies) =
            self.assemble(boundary, |particles, k, centre, rotation, seed| {
                FrozenColloid::attach(
                    particles,
                    boundary,
                    FrozenColloidSpec {
                        layout: self.layout.clone(),
                        centre,
                        rotation,
                        kbt: self.kbt,
                        mass: 1.0,
                        species: 1,
                        group: k as u32,
                        seed,
                    },
                )
            })?;
        let mut bodies = FrozenColloids::new(bodies);
        bodies.remove_drift(&mut particles);
        Ok((particles, bodies))
    }

    /// The bodies, each made by `attach(particles, k, centre, rotation, velocity seed)` at its
    /// placement, then the solvent around them: what every body model shares.
    fn assemble<B: Boundary<D>, T>(
        &self,
        boundary: &B,
        mut attach: impl FnMut(&mut Particles<D>, usize, Vect<D>, D::Rotation, u64) -> Result<T>,
    ) -> Result<(Particles<D>, Vec<T>)> {
        let total = self.total(boundary)?;
        let mut particles = Particles::new();
        let (placements, solvent_seed) = self.placements(boundary)?;
        let centres: Vec<Vect<D>> = placements.iter().map(|p| p.0).collect();
        let mut bodies = Vec::with_capacity(placements.len());
        for (k, (centre, rotation, seed)) in placements.into_iter().enumerate() {
            bodies.push(attach(&mut particles, k, centre, rotation, seed)?);
        }
        fill_solvent(
            boundary,
            total,
            &mut particles,
            self.kbt,
            solvent_seed,
            (self.solvent_clearance, centres),
        )?;
        Ok((particles, bodies))
    }
}

/// Add solvent up to `total` particles in all, none closer than `clearance` to a centre.
fn fill_solvent<D: RigidDim, B: Boundary<D>>(
    boundary: &B,
    total: usize,
    particles: &mut Particles<D>,
    kbt: f64,
    seed: u64,
    (clearance, centres): (f64, Vec<Vect<D>>),
) -> Result<()> {
    if particles.len() > total {
        return Err(invalid(
            "n_bodies",
            particles.len().to_string(),
            "the bodies' constituents alone exceed the requested density",
        ));
    }
    let n = total - particles.len();
    if clearance <= 0.0 || centres.is_empty() {
        return particles.add_random_fluid(boundary, n, kbt, 1.0, 0, seed);
    }
    non_negative("kbt", kbt)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let l = boundary.lengths();
    let scale = kbt.sqrt();
    let c2 = clearance * clearance;
    // the clearances overlap in a dense suspension, so the room left is not known in advance:
    // give up after a generous number of tries instead
    let max_tries = 1000 * n as u64 + 100_000;
    let (mut added, mut tries) = (0, 0u64);
    while added < n {
        tries += 1;
        if tries > max_tries {
            return Err(invalid(
                "solvent_clearance",
                clearance.to_string(),
                "the bodies' clearances leave the solvent no room (1,000 tries a particle)",
            ));
        }
        let r = Vect::<D>::from_fn(|a| rng.r#gen::<f64>() * l.get(a));
        if centres
            .iter()
            .any(|c| boundary.minimum_image(r - *c).0.length_squared() < c2)
        {
            continue;
        }
        let v = Vect::<D>::from_fn(|_| gaussian(&mut rng) * scale);
        particles.push(r, v, 1.0, 0)?;
        added += 1;
    }
    Ok(())
}
