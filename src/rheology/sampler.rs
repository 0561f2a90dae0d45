//! An operation that samples what a rheology run reports, block-averaged.

use crate::boundary::Boundary;
use crate::error::Result;
use crate::error::invalid;
use crate::geometry::{Dim, Vect};
use crate::observe::{
    BlockAverage, Estimate, LinearFit, RadialDistribution, VelocityProfile, thermo,
};
use crate::simulation::{Snapshot, body_temperatures};

/// The temperature of one group of particles, chosen by species.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroupSeries {
    /// A name for tables (`"solvent"`, `"constituents"`).
    pub name: String,
    /// The species of the group.
    pub species: Vec<u16>,
    /// `kBT` of the group over its share of the degrees of freedom
    /// ([`crate::observe::kinetic_temperature_where`]), one sample per observation.
    pub kbt: BlockAverage,
}

/// Samples, every `interval` steps: the kinetic temperature of the whole domain and of groups
/// of species (peculiar velocities, relative to the streaming profile), the pressure tensor
/// with every virial (`P = (sum m u (x) u + W) / V`, `W` the pairs' and the bodies' tether or
/// constraint virial; docs/ARCHITECTURE.md, "The stress of bodies"), optionally the velocity profile `v_x(y)`, the
/// bodies' translational and rotational temperatures, and the radial distribution of chosen
/// species around the body centres (paper eq. 25). Each series is a [`BlockAverage`], so every
/// reported number carries a standard error.
///
/// ```
/// use dpd_core::prelude::*;
/// use dpd_core::rheology::RheologySampler;
///
/// let boundary = LeesEdwards::<D2>::steady(8.0, 0.1)?;
/// let mut particles = Particles::random_fluid(&boundary, 256, 1.0, 1.0, 3)?;
/// particles.add_streaming_velocity(&boundary);
/// let force = PaperDpd::paper(1.0)?;
/// let mut sim = SimulationBuilder::new(boundary, particles, force).build()?;
/// let sampler = sim.add(RheologySampler::new(10)?.with_profile(8, 8.0)?);
/// sim.run(200)?;
/// let sampler = sim.operation(&sampler)?;
/// assert_eq!(sampler.kbt.len(), 20);
/// let eta = sampler.shear_viscosity(0.1, 4)?;
/// assert!(eta.mean.is_finite() && eta.stderr.is_some_and(|se| se >= 0.0));
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct RheologySampler<D: Dim> {
    pub(crate) interval: u64,
    /// `kBT` of the whole domain.
    pub kbt: BlockAverage,
    /// `kBT` of each group.
    pub groups: Vec<GroupSeries>,
    /// The pressure tensor's components `P_ab` (the first `d x d` are used).
    pub tensor: [[BlockAverage; 3]; 3],
    /// The scalar pressure `tr P / d`.
    pub pressure: BlockAverage,
    /// The velocity profile, when asked for.
    pub profile: Option<VelocityProfile>,
    /// Translational and rotational temperature of the bodies (when the scene has bodies).
    pub body_kbt: (BlockAverage, BlockAverage),
    pub(crate) rdf: Option<BodyRdf<D>>,
}

/// `g(q)` of some species around the body centres, and among themselves.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub(crate) struct BodyRdf<D: Dim> {
    pub(crate) species: Vec<u16>,
    pub(crate) around_bodies: RadialDistribution<D>,
    pub(crate) among: RadialDistribution<D>,
    /// Sample the (costlier) distribution among the targets every this many observations.
    pub(crate) among_every: u64,
    pub(crate) seen: u64,
    /// Scratch of one observation (not saved).
    #[serde(skip)]
    pub(crate) targets: Vec<Vect<D>>,
    #[serde(skip)]
    pub(crate) centres: Vec<Vect<D>>,
}

impl<D: Dim> RheologySampler<D> {
    /// A sampler that observes every `interval` steps (at least 1).
    pub fn new(interval: u64) -> Result<Self> {
        if interval == 0 {
            return Err(invalid("sample_every", "0", "must be at least 1"));
        }
        Ok(Self {
            interval,
            kbt: BlockAverage::new(),
            groups: Vec::new(),
            tensor: Default::default(),
            pressure: BlockAverage::new(),
            profile: None,
            body_kbt: (BlockAverage::new(), BlockAverage::new()),
            rdf: None,
        })
    }

    /// Also sample `v_x(y)` in `bins` slabs over `[0, ly)`.
    pub fn with_profile(mut self, bins: usize, ly: f64) -> Result<Self> {
        self.profile = Some(VelocityProfile::new(bins, ly)?);
        Ok(self)
    }

    /// Also sample the temperature of the particles of `species`, under `name`.
    pub fn with_group(mut self, name: &str, species: &[u16]) -> Self {
        self.groups.push(GroupSeries {
            name: name.into(),
            species: species.to_vec(),
            kbt: BlockAverage::new(),
        });
        self
    }

    /// Also sample `g(q)` of the particles of `species` around every body centre and among
    /// themselves (the latter every `among_every`-th observation), bins of `dq` up to `q_max`.
    pub fn with_body_rdf<B: Boundary<D>>(
        mut self,
        boundary: &B,
        species: &[u16],
        dq: f64,
        q_max: f64,
        among_every: u64,
    ) -> Result<Self> {
        self.rdf = Some(BodyRdf {
            species: species.to_vec(),
            around_bodies: RadialDistribution::new(boundary, dq, q_max)?,
            among: RadialDistribution::new(boundary, dq, q_max)?,
            among_every: among_every.max(1),
            seen: 0,
            targets: Vec::new(),
            centres: Vec::new(),
        });
        Ok(self)
    }

    /// The group called `name`.
    pub fn group(&self, name: &str) -> Option<&GroupSeries> {
        self.groups.iter().find(|g| g.name == name)
    }

    /// `P_ab` with its standard error from `blocks` blocks.
    pub fn pressure_component(&self, a: usize, b: usize, blocks: usize) -> Result<Estimate> {
        if a >= D::D || b >= D::D {
            return Err(invalid(
                "component",
                format!("({a}, {b})"),
                "outside the dimension's tensor",
            ));
        }
        Ok(self.tensor[a][b].estimate(blocks))
    }

    /// The Lees-Edwards viscosity `eta = -<P_xy> / rate` ([`super::shear_viscosity`]).
    pub fn shear_viscosity(&self, rate: f64, blocks: usize) -> Result<Estimate> {
        super::shear_viscosity(self.pressure_component(0, 1, blocks)?, rate)
    }

    /// The straight line through the velocity profile (its slope is the measured shear
    /// rate), when a profile was sampled.
    pub fn profile_fit(&self, blocks: usize) -> Option<LinearFit> {
        self.profile.as_ref().map(|p| p.fit(blocks))
    }

    /// `g(q)` around the body centres and among the targets, as `(q, g)` at bin centres, and
    /// the exclusion radius (the smallest `q` with `g(q) >= threshold` around the bodies),
    /// when an RDF was sampled.
    #[allow(clippy::type_complexity)]
    pub fn body_rdf(
        &self,
        threshold: f64,
    ) -> Option<(Vec<(f64, f64)>, Vec<(f64, f64)>, Option<f64>)> {
        self.rdf.as_ref().map(|r| {
            (
                r.around_bodies.g(),
                r.among.g(),
                r.around_bodies.exclusion_radius(threshold),
            )
        })
    }
}

crate::sampler_operation!(RheologySampler<D>, "rheology", |r| r.interval);

impl<D: Dim> RheologySampler<D> {
    /// Take one sample of `s` (what [`crate::simulation::Operation::act`] does).
    pub fn observe(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        let (p, b, pair) = (s.particles, s.boundary, s.measured);
        let groups: Vec<&[u16]> = self.groups.iter().map(|g| g.species.as_slice()).collect();
        // the sums over particles on the simulation's threads (the same bits on any count)
        let (kbt, group_kbt, t) = s.in_pool(|threads| {
            let drift = thermo::drift(p, b, threads);
            let kbt = thermo::group_temperature(p, b, drift, threads, |_| true);
            let species = p.species();
            let group_kbt: Vec<f64> = groups
                .iter()
                .map(|g| {
                    thermo::group_temperature(p, b, drift, threads, |k| g.contains(&species[k]))
                })
                .collect();
            let kinetic = thermo::kinetic_tensor(p, b, drift, threads);
            (kbt, group_kbt, thermo::pressure_from(&kinetic, b, pair))
        });
        self.kbt.push(kbt);
        for (g, x) in self.groups.iter_mut().zip(group_kbt) {
            g.kbt.push(x);
        }
        for (series, row) in self.tensor.iter_mut().zip(&t).take(D::D) {
            for (s, &x) in series.iter_mut().zip(row).take(D::D) {
                s.push(x);
            }
        }
        self.pressure
            .push((0..D::D).map(|a| t[a][a]).sum::<f64>() / D::D as f64);
        if let Some(profile) = self.profile.as_mut() {
            s.in_pool(|threads| profile.sample_on(p, threads));
        }
        if !s.bodies.is_empty() {
            let (t, r) = body_temperatures(s.bodies);
            self.body_kbt.0.push(t);
            self.body_kbt.1.push(r);
        }
        if let Some(rdf) = self.rdf.as_mut() {
            rdf.targets.clear();
            rdf.targets.extend(
                p.positions()
                    .iter()
                    .zip(p.species())
                    .filter(|(_, sp)| rdf.species.contains(sp))
                    .map(|(r, _)| *r),
            );
            rdf.centres.clear();
            rdf.centres.extend(s.bodies.iter().map(|body| body.centre));
            if !rdf.centres.is_empty() {
                let (around, centres, targets) =
                    (&mut rdf.around_bodies, &rdf.centres, &rdf.targets);
                s.in_pool(|threads| around.sample_on(b, centres, targets, threads))?;
            }
            if rdf.seen % rdf.among_every == 0 {
                let (among, targets) = (&mut rdf.among, &rdf.targets);
                s.in_pool(|threads| among.sample_pairs_on(b, targets, threads))?;
            }
            rdf.seen += 1;
        }
        Ok(())
    }
}
