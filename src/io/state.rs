//! State codecs: the full state of particles, boxes, bodies and integrators as checkpoint
//! sections ([`Persist`]), bit for bit.
//!
//! | type | kind | holds |
//! |---|---|---|
//! | [`Particles`] | `particles` | every array in storage order: positions, velocities, forces of the last evaluation, masses, inverse masses, species, ids, rigid groups |
//! | [`Periodic`] | `periodic` | side lengths |
//! | [`LeesEdwards`] | `lees-edwards` | side lengths, protocol, the clock (the offset and image velocity follow from it exactly, [`LeesEdwards::set_time`]) |
//! | [`NoBodies`] | `no-bodies` | nothing |
//! | [`Bodies`] of [`SpringColloid`] | `bodies/spring-colloid` | per body: layout, members, stiffness, policy, mass, centre, rotation, principal axes and moments, velocity, angular velocity, the Newton-Euler rotor (orientation and body-frame angular momentum), the last gathered DPD force and torque, spring forces, unwrapped positions, tether substeps and the arrays they carry |
//! | [`Bodies`] of [`FrozenColloid`] | `bodies/frozen-colloid` | per body: layout, members, masses, centre, velocity, rotor, principal axes, gathered force and torque, arms |
//! | [`GrootWarren`], [`DpdVv`], [`Shardlow`], [`TetherSplit`] | `groot-warren`, `dpd-vv`, `shardlow-s1`, `tether-split/INNER` | the parameters (`lambda`, substeps); their scratch arrays are refilled before every use and carry nothing between steps |
//! | [`RunState`] | `run` | step count, dt, seed, skin (and whether it is chosen at every build), the blow-up checks' settings, species count |
//! | [`VirialEnergy`] | `pair-measure` | the pair virial and energy of the last measured step (what [`crate::simulation::Simulation::pair_measure`] returns) |
//! | [`PlainIntegrator`], [`AnyIntegrator`] | `plain-integrator`, `any-integrator` | a tag for the scheme (and the tether substeps), then the scheme's parameters |
//! | [`VerletState`] | `neighbours/verlet` | what rebuilds the neighbour list exactly as it was: the reference positions of its last build, the strain, image offset and its periods then |
//!
//! A restored state continues bit for bit when the neighbour list is rebuilt from the saved
//! reference positions (storage order is the list's cell order, so that build sorts nothing
//! and finds the same pairs in the same order), when the forces are taken from the
//! checkpoint rather than recomputed (they were computed with the half-step velocities of the
//! last step), and when the step count keys the pair noise as before. The tests in
//! `tests/io_state.rs` show it by driving the integrators directly; `Simulation` restores
//! through these sections.

use super::checkpoint::{Decoder, Encoder, Persist};
use crate::bodies::{
    Bodies, FrozenColloid, FrozenColloidParts, NoBodies, RigidDim, Rotor, SiteLayout, SitePolicy,
    SpringColloid, SpringColloidParts,
};
use crate::boundary::{Boundary, LeesEdwards, Periodic, ShearProtocol};
use crate::compose::{AnyIntegrator, PlainIntegrator};
use crate::error::{DpdError, Result};
use crate::forces::VirialEnergy;
use crate::geometry::{Dim, Vect, Vector, D2, D3};
use crate::integrators::{DpdVv, GrootWarren, Shardlow, TetherSplit};
use crate::neighbours::ListState;
use crate::system::{ParticleArrays, Particles};
use glam::{DQuat, DVec2, DVec3};
use std::borrow::Cow;

/// How a dimension's rotations, angular velocities and inertias are written (2D: a unit
/// complex number, a scalar, a scalar; 3D: a quaternion as `x, y, z, w`, a vector, a vector).
pub trait StateDim: RigidDim {
    /// Write a rotation.
    fn put_rotation(e: &mut Encoder, q: Self::Rotation);
    /// Read a rotation (finite; unit length is checked by whoever uses it).
    fn get_rotation(d: &mut Decoder<'_>) -> Result<Self::Rotation>;
    /// Write an angular velocity, torque or angular momentum.
    fn put_angular(e: &mut Encoder, a: Self::AngularVelocity);
    /// Read an angular velocity, torque or angular momentum.
    fn get_angular(d: &mut Decoder<'_>) -> Result<Self::AngularVelocity>;
    /// Write principal moments of inertia.
    fn put_inertia(e: &mut Encoder, i: Self::Inertia);
    /// Read principal moments of inertia.
    fn get_inertia(d: &mut Decoder<'_>) -> Result<Self::Inertia>;
}

impl StateDim for D2 {
    fn put_rotation(e: &mut Encoder, q: DVec2) {
        e.put_vector(q);
    }
    fn get_rotation(d: &mut Decoder<'_>) -> Result<DVec2> {
        d.get_vector()
    }
    fn put_angular(e: &mut Encoder, a: f64) {
        e.put_f64(a);
    }
    fn get_angular(d: &mut Decoder<'_>) -> Result<f64> {
        d.get_f64()
    }
    fn put_inertia(e: &mut Encoder, i: f64) {
        e.put_f64(i);
    }
    fn get_inertia(d: &mut Decoder<'_>) -> Result<f64> {
        d.get_f64()
    }
}

impl StateDim for D3 {
    fn put_rotation(e: &mut Encoder, q: DQuat) {
        for c in [q.x, q.y, q.z, q.w] {
            e.put_f64(c);
        }
    }
    fn get_rotation(d: &mut Decoder<'_>) -> Result<DQuat> {
        let (x, y, z, w) = (d.get_f64()?, d.get_f64()?, d.get_f64()?, d.get_f64()?);
        Ok(DQuat::from_xyzw(x, y, z, w))
    }
    fn put_angular(e: &mut Encoder, a: DVec3) {
        e.put_vector(a);
    }
    fn get_angular(d: &mut Decoder<'_>) -> Result<DVec3> {
        d.get_vector()
    }
    fn put_inertia(e: &mut Encoder, i: DVec3) {
        e.put_vector(i);
    }
    fn get_inertia(d: &mut Decoder<'_>) -> Result<DVec3> {
        d.get_vector()
    }
}

/// Read the dimension a section was written for and check it.
fn expect_dim<D: Dim>(d: &mut Decoder<'_>) -> Result<()> {
    let found = d.get_u32()?;
    if found as usize == D::D {
        Ok(())
    } else {
        Err(d.malformed(format!("written for {found} dimensions, read as {}", D::D)))
    }
}

impl<D: Dim> Persist for Particles<D> {
    fn kind() -> Cow<'static, str> {
        "particles".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);

    fn encode(&self, e: &mut Encoder) {
        e.put_u32(D::D as u32);
        e.put_vectors(&self.pos);
        e.put_vectors(&self.vel);
        e.put_vectors(&self.force);
        e.put_f64s(&self.mass);
        e.put_f64s(&self.inv_mass);
        e.put_u16s(&self.species);
        e.put_u32s(&self.id);
        e.put_u32s(&self.group);
        e.put_bool(self.grouped);
    }

    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        expect_dim::<D>(d)?;
        let arrays = ParticleArrays {
            pos: d.get_vectors("positions")?,
            vel: d.get_vectors("velocities")?,
            force: d.get_vectors("forces")?,
            mass: d.get_f64s("masses")?,
            inv_mass: d.get_f64s("inverse masses")?,
            species: d.get_u16s("species")?,
            id: d.get_u32s("ids")?,
            group: d.get_u32s("groups")?,
            grouped: d.get_bool()?,
        };
        Particles::from_arrays(arrays).map_err(|e| d.invalid(e))
    }

    fn count(&self) -> Option<(&'static str, u64)> {
        Some(("particles", self.len() as u64))
    }
}

impl<D: Dim> Persist for Periodic<D> {
    fn kind() -> Cow<'static, str> {
        "periodic".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);

    fn encode(&self, e: &mut Encoder) {
        e.put_u32(D::D as u32);
        e.put_vector(self.lengths());
    }

    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        expect_dim::<D>(d)?;
        let lengths: Vect<D> = d.get_vector()?;
        Periodic::new(lengths).map_err(|e| d.invalid(e))
    }
}

impl<D: Dim> Persist for LeesEdwards<D> {
    fn kind() -> Cow<'static, str> {
        "lees-edwards".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);

    fn encode(&self, e: &mut Encoder) {
        e.put_u32(D::D as u32);
        e.put_vector(self.lengths());
        match self.protocol() {
            ShearProtocol::Steady { shear_rate } => {
                e.put_u8(0);
                e.put_f64(shear_rate);
            }
            ShearProtocol::Oscillatory {
                strain_amplitude,
                angular_frequency,
            } => {
                e.put_u8(1);
                e.put_f64(strain_amplitude);
                e.put_f64(angular_frequency);
            }
        }
        e.put_f64(self.time());
    }

    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        expect_dim::<D>(d)?;
        let lengths: Vect<D> = d.get_vector()?;
        let protocol = match d.get_u8()? {
            0 => ShearProtocol::Steady {
                shear_rate: d.get_f64()?,
            },
            1 => ShearProtocol::Oscillatory {
                strain_amplitude: d.get_f64()?,
                angular_frequency: d.get_f64()?,
            },
            t => return Err(d.malformed(format!("unknown shear protocol {t}"))),
        };
        let time = d.get_finite("the Lees-Edwards clock")?;
        let mut b = LeesEdwards::new(lengths, protocol).map_err(|e| d.invalid(e))?;
        // the offset is a function of the clock: no drift, no state of its own
        b.set_time(time).map_err(|e| d.invalid(e))?;
        Ok(b)
    }
}

impl Persist for NoBodies {
    fn kind() -> Cow<'static, str> {
        "no-bodies".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, _e: &mut Encoder) {}
    fn decode(_d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        Ok(NoBodies)
    }
    fn count(&self) -> Option<(&'static str, u64)> {
        Some(("bodies", 0))
    }
}

/// One body's state, for the section of a [`Bodies`] set.
pub trait BodyCodec: Sized {
    /// What kind of body (`"spring-colloid"`, `"frozen-colloid"`).
    const BODY_KIND: &'static str;
    /// Layout version of one body's bytes.
    const BODY_VERSION: u32;
    /// Dimension of the body.
    const BODY_DIMENSION: usize;
    /// Write the body.
    fn encode_body(&self, e: &mut Encoder);
    /// Read a body written by `encode_body`.
    fn decode_body(d: &mut Decoder<'_>, version: u32) -> Result<Self>;
}

impl<T: BodyCodec> Persist for Bodies<T> {
    fn kind() -> Cow<'static, str> {
        format!("bodies/{}", T::BODY_KIND).into()
    }
    const VERSION: u32 = T::BODY_VERSION;
    const DIMENSION: Option<usize> = Some(T::BODY_DIMENSION);

    fn encode(&self, e: &mut Encoder) {
        e.put_len(self.bodies.len());
        for b in &self.bodies {
            b.encode_body(e);
        }
    }

    fn decode(d: &mut Decoder<'_>, version: u32) -> Result<Self> {
        // every body takes at least a few bytes: the count is bounded by what is left
        let n = d.get_len(1, "bodies")?;
        let mut bodies = Vec::with_capacity(n);
        for _ in 0..n {
            bodies.push(T::decode_body(d, version)?);
        }
        Ok(Bodies::new(bodies))
    }

    fn count(&self) -> Option<(&'static str, u64)> {
        Some(("bodies", self.bodies.len() as u64))
    }
}

fn put_layout<D: Dim>(e: &mut Encoder, layout: &SiteLayout<D>) {
    e.put_vectors(layout.offsets());
}

fn get_layout<D: Dim>(d: &mut Decoder<'_>) -> Result<SiteLayout<D>> {
    let offsets = d.get_vectors::<Vect<D>>("site offsets")?;
    SiteLayout::from_raw_offsets(offsets).map_err(|e| d.invalid(e))
}

fn put_rotor<D: StateDim>(e: &mut Encoder, r: &Rotor<D>) {
    D::put_inertia(e, r.inertia());
    D::put_rotation(e, r.orientation());
    D::put_angular(e, r.body_angular_momentum());
}

fn get_rotor<D: StateDim>(d: &mut Decoder<'_>) -> Result<Rotor<D>> {
    let inertia = D::get_inertia(d)?;
    let orientation = D::get_rotation(d)?;
    let momentum = D::get_angular(d)?;
    Rotor::from_raw(inertia, orientation, momentum).map_err(|e| d.invalid(e))
}

impl<D: StateDim> BodyCodec for SpringColloid<D> {
    const BODY_KIND: &'static str = "spring-colloid";
    const BODY_VERSION: u32 = 1;
    const BODY_DIMENSION: usize = D::D;

    fn encode_body(&self, e: &mut Encoder) {
        let p = self.to_parts();
        put_layout(e, &p.layout);
        e.put_u32s(&p.members);
        e.put_f64(p.stiffness);
        e.put_u8(match p.policy {
            SitePolicy::Balanced => 0,
            SitePolicy::NewtonEuler => 1,
        });
        e.put_f64(p.mass);
        e.put_vector(p.centre);
        D::put_rotation(e, p.rotation);
        D::put_rotation(e, p.axes);
        D::put_inertia(e, p.moments);
        e.put_vector(p.velocity);
        D::put_angular(e, p.angular_velocity);
        e.put_bool(p.rotor.is_some());
        if let Some(r) = &p.rotor {
            put_rotor(e, r);
        }
        e.put_vector(p.force);
        D::put_angular(e, p.torque);
        e.put_vectors(&p.spring);
        e.put_vectors(&p.unwrapped);
        e.put_u32(p.substeps);
        e.put_vectors(&p.sub_velocity);
        e.put_vectors(&p.sub_shift);
        e.put_vectors(&p.drift_correction);
    }

    fn decode_body(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let layout = get_layout::<D>(d)?;
        let members = d.get_u32s("members")?;
        let stiffness = d.get_f64()?;
        let policy = match d.get_u8()? {
            0 => SitePolicy::Balanced,
            1 => SitePolicy::NewtonEuler,
            t => return Err(d.malformed(format!("unknown site policy {t}"))),
        };
        let mass = d.get_f64()?;
        let centre = d.get_vector()?;
        let rotation = D::get_rotation(d)?;
        let axes = D::get_rotation(d)?;
        let moments = D::get_inertia(d)?;
        let velocity = d.get_vector()?;
        let angular_velocity = D::get_angular(d)?;
        let rotor = if d.get_bool()? {
            Some(get_rotor::<D>(d)?)
        } else {
            None
        };
        let parts = SpringColloidParts {
            layout,
            members,
            stiffness,
            policy,
            mass,
            centre,
            rotation,
            axes,
            moments,
            velocity,
            angular_velocity,
            rotor,
            force: d.get_vector()?,
            torque: D::get_angular(d)?,
            spring: d.get_vectors("spring forces")?,
            unwrapped: d.get_vectors("unwrapped positions")?,
            substeps: d.get_u32()?,
            sub_velocity: d.get_vectors("substep velocities")?,
            sub_shift: d.get_vectors("substep shifts")?,
            drift_correction: d.get_vectors("drift corrections")?,
        };
        SpringColloid::from_parts(parts).map_err(|e| d.invalid(e))
    }
}

impl<D: StateDim> BodyCodec for FrozenColloid<D> {
    const BODY_KIND: &'static str = "frozen-colloid";
    const BODY_VERSION: u32 = 1;
    const BODY_DIMENSION: usize = D::D;

    fn encode_body(&self, e: &mut Encoder) {
        let p = self.to_parts();
        put_layout(e, &p.layout);
        e.put_u32s(&p.members);
        e.put_f64s(&p.masses);
        e.put_f64(p.mass);
        e.put_vector(p.centre);
        e.put_vector(p.velocity);
        put_rotor(e, &p.rotor);
        D::put_rotation(e, p.axes);
        e.put_vector(p.force);
        D::put_angular(e, p.torque);
        e.put_vectors(&p.arms);
    }

    fn decode_body(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let parts = FrozenColloidParts {
            layout: get_layout::<D>(d)?,
            members: d.get_u32s("members")?,
            masses: d.get_f64s("masses")?,
            mass: d.get_f64()?,
            centre: d.get_vector()?,
            velocity: d.get_vector()?,
            rotor: get_rotor::<D>(d)?,
            axes: D::get_rotation(d)?,
            force: d.get_vector()?,
            torque: D::get_angular(d)?,
            arms: d.get_vectors("arms")?,
        };
        FrozenColloid::from_parts(parts).map_err(|e| d.invalid(e))
    }
}

impl Persist for GrootWarren {
    fn kind() -> Cow<'static, str> {
        "groot-warren".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        e.put_f64(self.lambda());
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let lambda = d.get_f64()?;
        GrootWarren::new(lambda).map_err(|e| d.invalid(e))
    }
}

impl Persist for DpdVv {
    fn kind() -> Cow<'static, str> {
        "dpd-vv".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, _e: &mut Encoder) {}
    fn decode(_d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        Ok(DpdVv::new())
    }
}

impl Persist for Shardlow {
    fn kind() -> Cow<'static, str> {
        "shardlow-s1".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, _e: &mut Encoder) {}
    fn decode(_d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        Ok(Shardlow::new())
    }
}

impl<I: Persist> Persist for TetherSplit<I> {
    fn kind() -> Cow<'static, str> {
        format!("tether-split/{}", I::kind()).into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = I::DIMENSION;
    fn encode(&self, e: &mut Encoder) {
        e.put_u32(self.substeps());
        e.put_u32(I::VERSION);
        self.inner().encode(e);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let substeps = d.get_u32()?;
        let inner_version = d.get_u32()?;
        if inner_version > I::VERSION {
            return Err(d.malformed(format!(
                "inner integrator `{}` has version {inner_version}, newer than {}",
                I::kind(),
                I::VERSION
            )));
        }
        let inner = I::decode(d, inner_version)?;
        TetherSplit::new(inner, substeps).map_err(|e| d.invalid(e))
    }
}

impl Persist for PlainIntegrator {
    fn kind() -> Cow<'static, str> {
        "plain-integrator".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        match self {
            Self::GrootWarren(g) => {
                e.put_u8(0);
                g.encode(e);
            }
            Self::DpdVv(_) => e.put_u8(1),
            Self::Shardlow(_) => e.put_u8(2),
        }
    }
    fn decode(d: &mut Decoder<'_>, version: u32) -> Result<Self> {
        match d.get_u8()? {
            0 => Ok(Self::GrootWarren(GrootWarren::decode(d, version)?)),
            1 => Ok(Self::DpdVv(DpdVv::new())),
            2 => Ok(Self::Shardlow(Shardlow::new())),
            t => Err(d.malformed(format!("unknown integrator scheme {t}"))),
        }
    }
}

impl Persist for AnyIntegrator {
    fn kind() -> Cow<'static, str> {
        "any-integrator".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        match self {
            Self::Plain(p) => {
                e.put_u8(0);
                p.encode(e);
            }
            Self::Tethers(t) => {
                e.put_u8(1);
                t.encode(e);
            }
        }
    }
    fn decode(d: &mut Decoder<'_>, version: u32) -> Result<Self> {
        match d.get_u8()? {
            0 => Ok(Self::Plain(PlainIntegrator::decode(d, version)?)),
            1 => Ok(Self::Tethers(TetherSplit::<PlainIntegrator>::decode(
                d, version,
            )?)),
            t => Err(d.malformed(format!("unknown integrator composition {t}"))),
        }
    }
}

impl Persist for VirialEnergy {
    fn kind() -> Cow<'static, str> {
        "pair-measure".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        for row in &self.virial {
            for &x in row {
                e.put_f64(x);
            }
        }
        e.put_f64(self.energy);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let mut m = VirialEnergy::default();
        for row in m.virial.iter_mut() {
            for x in row.iter_mut() {
                *x = d.get_f64()?;
            }
        }
        m.energy = d.get_f64()?;
        Ok(m)
    }
}

/// What a run is beyond its components: the step count (which keys the pair noise), the time
/// step, the noise seed, the neighbour skin, the blow-up checks' settings and the species
/// count of the pair force (a checkpoint of a two-species run does not load into a
/// one-species one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunState {
    /// Steps taken.
    pub step: u64,
    /// Time step.
    pub dt: f64,
    /// Seed of the pair noise.
    pub seed: u64,
    /// Verlet skin.
    pub skin: f64,
    /// Largest displacement of a particle in one step.
    pub max_step_displacement: f64,
    /// Temperature-runaway factor.
    pub runaway_factor: f64,
    /// Temperature-runaway reference.
    pub runaway_reference: f64,
    /// Species the pair force has coefficients for.
    pub n_species: u64,
    /// Whether the skin is chosen at every build from the measured motion (`skin` is then
    /// the current one); a restart must choose it the same way to rebuild the list on the
    /// same steps. Layout version 1 has no flag and reads as `false`.
    pub auto_skin: bool,
}

impl Persist for RunState {
    fn kind() -> Cow<'static, str> {
        "run".into()
    }
    const VERSION: u32 = 2;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        e.put_u64(self.step);
        e.put_f64(self.dt);
        e.put_u64(self.seed);
        e.put_f64(self.skin);
        e.put_f64(self.max_step_displacement);
        e.put_f64(self.runaway_factor);
        e.put_f64(self.runaway_reference);
        e.put_u64(self.n_species);
        e.put_bool(self.auto_skin);
    }
    fn decode(d: &mut Decoder<'_>, version: u32) -> Result<Self> {
        let s = RunState {
            step: d.get_u64()?,
            dt: d.get_f64()?,
            seed: d.get_u64()?,
            skin: d.get_f64()?,
            max_step_displacement: d.get_f64()?,
            runaway_factor: d.get_f64()?,
            runaway_reference: d.get_f64()?,
            n_species: d.get_u64()?,
            auto_skin: if version >= 2 { d.get_bool()? } else { false },
        };
        if !(s.dt.is_finite() && s.dt > 0.0) {
            return Err(d.malformed(format!("dt is {}, not finite and > 0", s.dt)));
        }
        if !(s.skin.is_finite() && s.skin >= 0.0) {
            return Err(d.malformed(format!("skin is {}, not finite and >= 0", s.skin)));
        }
        Ok(s)
    }
}

/// The neighbour list's section: what rebuilds it exactly as it was
/// ([`crate::neighbours::VerletList::restore`]): the reference positions of its last build,
/// the strain, image offset and whole periods of the offset then, and the build count.
pub type VerletState<D> = ListState<D>;

impl<D: Dim> Persist for ListState<D> {
    fn kind() -> Cow<'static, str> {
        "neighbours/verlet".into()
    }
    const VERSION: u32 = 3;
    const DIMENSION: Option<usize> = Some(D::D);
    fn encode(&self, e: &mut Encoder) {
        e.put_u32(D::D as u32);
        e.put_vectors(&self.reference);
        e.put_f64(self.strain_at_build);
        e.put_f64(self.offset_at_build);
        e.put_f64(self.wraps_at_build);
        e.put_u64(self.builds);
        e.put_f64(self.skin);
        e.put_u64(self.steps_since_build);
        e.put_f64(self.displacement_rate);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        expect_dim::<D>(d)?;
        let reference: Vec<Vect<D>> = d.get_vectors("reference positions")?;
        if let Some(r) = reference.iter().find(|r| !r.is_finite()) {
            return Err(d.malformed(format!("reference position {r} is not finite")));
        }
        Ok(Self {
            reference,
            strain_at_build: d.get_finite("the strain at the last build")?,
            offset_at_build: d.get_finite("the image offset at the last build")?,
            wraps_at_build: d.get_finite("the image offset's periods at the last build")?,
            builds: d.get_u64()?,
            skin: d.get_finite("the skin")?,
            steps_since_build: d.get_u64()?,
            displacement_rate: d.get_finite("the displacement rate")?,
        })
    }
}

/// [`DpdError::Incompatible`] unless `particles` and the neighbour list's `list` fit `boundary`:
/// one reference position per particle, every reference position inside the box (they were
/// wrapped at the build) and every position finite (between builds a position may stand
/// outside the box). The check a restored state needs before it runs, since the particles'
/// section does not know the box.
pub fn check_restored<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    list: &ListState<D>,
    boundary: &B,
    source: &str,
) -> Result<()> {
    let bad = |expected: &str, found: String| DpdError::Incompatible {
        path: source.into(),
        what: "particles and box".into(),
        expected: expected.into(),
        found,
    };
    if list.reference.len() != particles.len() {
        return Err(bad(
            "one reference position per particle",
            format!("{} for {} particles", list.reference.len(), particles.len()),
        ));
    }
    if let Some((k, r)) = list
        .reference
        .iter()
        .enumerate()
        .find(|(_, &r)| !boundary.contains(r))
    {
        return Err(bad(
            "every reference position inside the box",
            format!("reference position {r} of particle {k} (storage index)"),
        ));
    }
    if let Some((k, r)) = particles
        .positions()
        .iter()
        .enumerate()
        .find(|(_, r)| !r.is_finite())
    {
        return Err(bad(
            "every position finite",
            format!("position {r} of particle {k} (storage index)"),
        ));
    }
    Ok(())
}
