//! How bodies meet: [`BodyPairs`] samples the radial distribution of the bodies' centres of
//! mass, their closest approach, and the shear stress carried by the forces acting directly
//! between two bodies (their constituents' conservative and dissipative pair forces and a
//! [`crate::bodies::CentreContact`]), to set against the suspension's whole stress.

use super::block::{BlockAverage, Estimate};
use super::rdf::RadialDistribution;
use crate::bodies::members::centre_of_mass;
use crate::boundary::{Boundary, SimBox};
use crate::error::{Result, invalid};
use crate::forces::{
    CoefficientSpec, Dpd, ForceSpec, OneSpecies, PairContext, PairForce, PairIds, SpeciesTable,
    WeightGeneral,
};
use crate::geometry::{Dim, Vect, Vector};
use crate::noise::PairNoise;
use crate::simulation::Snapshot;
use crate::system::Particles;

/// Every `interval` steps: the centres of mass of the bodies (from their members), their
/// pair `g(r)` up to `q_max` ([`RadialDistribution::sample_pairs`]), the smallest distance
/// between two centres, and the `xy` virial stress `(1/V) sum d_x f_y` of the direct
/// body-body forces: for every two constituents of different bodies within `r_c`, the
/// conservative and dissipative DPD forces of the simulation's pair force (the random force
/// averages to zero), and the [`crate::bodies::CentreContact`] between the centres when the bodies have one.
///
/// Compared with the pressure tensor's `P_xy` (which includes these forces) this says what
/// share of a suspension's stress the bodies carry by touching rather than through the solvent.
/// The cost per sample is `N_b^2 / 2` centre distances and the constituent pairs of the close
/// bodies: sample it sparsely.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct BodyPairs<D: Dim> {
    interval: u64,
    rdf: RadialDistribution<D>,
    /// Per sample, the smallest centre-to-centre distance.
    closest: BlockAverage,
    /// The smallest centre-to-centre distance of every sample.
    closest_ever: f64,
    /// Per sample, `P_xy` of the constituents' forces between bodies.
    constituent_stress: BlockAverage,
    /// Per sample, `P_xy` of the centre contact.
    contact_stress: BlockAverage,
}

/// What [`BodyPairs`] measured, reduced with block averages.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyPairsReport {
    /// `(r, g, error of g)` of the centres, bin by bin.
    pub rdf: Vec<(f64, f64, Option<f64>)>,
    /// The smallest `r` with `g >= 0.01`: where the bodies start to meet.
    pub onset: Option<f64>,
    /// The mean over samples of the smallest centre distance.
    pub closest_mean: Estimate,
    /// The smallest centre distance seen.
    pub closest_ever: f64,
    /// `P_xy` of the constituents' pair forces between different bodies.
    pub constituent_stress: Estimate,
    /// `P_xy` of the centre contact.
    pub contact_stress: Estimate,
    /// Samples taken.
    pub samples: usize,
}

impl<D: Dim> BodyPairs<D> {
    /// Sample every `interval` steps, `g(r)` in bins of `dq` up to `q_max` in the box of
    /// `boundary`. Errors: `interval` 0, and the histogram's ([`RadialDistribution::new`]).
    pub fn new(boundary: &SimBox<D>, interval: u64, dq: f64, q_max: f64) -> Result<Self> {
        if interval == 0 {
            return Err(invalid("interval", "0", "must be at least 1"));
        }
        Ok(Self {
            interval,
            rdf: RadialDistribution::new(boundary, dq, q_max)?,
            closest: BlockAverage::new(),
            closest_ever: f64::INFINITY,
            constituent_stress: BlockAverage::new(),
            contact_stress: BlockAverage::new(),
        })
    }

    /// The measurements reduced with `blocks` blocks.
    pub fn report(&self, blocks: usize) -> BodyPairsReport {
        let g = self.rdf.estimates(blocks);
        let rdf: Vec<(f64, f64, Option<f64>)> = self
            .rdf
            .centres()
            .into_iter()
            .zip(&g)
            .map(|(r, e)| (r, e.mean, e.stderr))
            .collect();
        BodyPairsReport {
            onset: self.rdf.exclusion_radius(super::EXCLUSION_THRESHOLD),
            rdf,
            closest_mean: self.closest.estimate(blocks),
            closest_ever: self.closest_ever,
            constituent_stress: self.constituent_stress.estimate(blocks),
            contact_stress: self.contact_stress.estimate(blocks),
            samples: self.closest.len(),
        }
    }

    /// Take one sample of `s`.
    pub fn observe(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        let members = s.body_set.body_members();
        if members.len() < 2 {
            return Err(invalid(
                "bodies",
                members.len(),
                "the body-pair observer needs at least two bodies",
            ));
        }
        let p = s.particles;
        let boundary = s.boundary;
        let index: Vec<Vec<usize>> = members
            .iter()
            .map(|m| {
                m.iter()
                    .map(|&id| {
                        p.index_of(id)
                            .ok_or(invalid("member id", id, "no particle has it"))
                    })
                    .collect()
            })
            .collect::<Result<_>>()?;
        let centres: Vec<Vect<D>> = index
            .iter()
            .map(|m| {
                let members = m.iter().map(|&i| (p.positions()[i], p.masses()[i]));
                centre_of_mass(boundary, members).map_or(Vect::<D>::ZERO, |c| c.0)
            })
            .collect();
        self.rdf.sample_pairs(boundary, &centres)?;
        let reach: Vec<f64> = index
            .iter()
            .zip(&centres)
            .map(|(m, &c)| {
                m.iter()
                    .map(|&i| {
                        boundary
                            .minimum_image(p.positions()[i] - c)
                            .0
                            .length_squared()
                    })
                    .fold(0.0f64, f64::max)
                    .sqrt()
            })
            .collect();
        let direct = DirectForce::of(&s.interactions.kernel().spec())?;
        let contact = s.body_set.contact();
        let volume = boundary.volume();
        let (mut closest, mut constituents, mut contacts) = (f64::INFINITY, 0.0, 0.0);
        for i in 0..centres.len() {
            for j in i + 1..centres.len() {
                let (d, _) = boundary.minimum_image(centres[i] - centres[j]);
                let r = d.length_squared().sqrt();
                closest = closest.min(r);
                if let Some(c) = &contact {
                    let (_, f) = c.energy_and_force(r);
                    contacts += d.get(0) * d.get(1) * f / r;
                }
                if let Some(force) = &direct
                    && r < reach[i] + reach[j] + force.rc
                {
                    constituents += force.virial_xy(p, boundary, &index[i], &index[j]);
                }
            }
        }
        self.closest.push(closest);
        self.closest_ever = self.closest_ever.min(closest);
        self.constituent_stress.push(constituents / volume);
        self.contact_stress.push(contacts / volume);
        Ok(())
    }
}

/// The simulation's DPD force, rebuilt from its description, of which the observer sums the
/// conservative and dissipative parts (the random part averages to zero).
struct DirectForce {
    rc: f64,
    force: Coefficients,
}

/// The force with the coefficients it was built with.
enum Coefficients {
    Uniform(Dpd<WeightGeneral, OneSpecies>),
    Table(Dpd<WeightGeneral, SpeciesTable>),
}

impl DirectForce {
    /// `None` for a force written outside the crate, whose pairs the observer cannot recompute.
    fn of(spec: &ForceSpec) -> Result<Option<Self>> {
        let ForceSpec::Dpd(d) = spec else {
            return Ok(None);
        };
        let w = WeightGeneral::new(d.s)?;
        let force = match &d.coefficients {
            CoefficientSpec::Uniform(c) => {
                Coefficients::Uniform(Dpd::new(w, OneSpecies(*c), d.rc)?)
            }
            CoefficientSpec::Table(t) => Coefficients::Table(Dpd::new(w, t.clone(), d.rc)?),
        };
        Ok(Some(Self { rc: d.rc, force }))
    }

    /// `sum d_x f_y` of the conservative and dissipative forces between the particles of two
    /// bodies (eqs. 4 and 5).
    fn virial_xy<D: Dim>(&self, p: &Particles<D>, b: &SimBox<D>, i: &[usize], j: &[usize]) -> f64 {
        match &self.force {
            Coefficients::Uniform(f) => between(f, p, b, i, j),
            Coefficients::Table(f) => between(f, p, b, i, j),
        }
    }
}

fn between<D: Dim, F: PairForce<D>>(
    force: &F,
    p: &Particles<D>,
    boundary: &SimBox<D>,
    a: &[usize],
    b: &[usize],
) -> f64 {
    let (x, v, sp, ids) = (p.positions(), p.velocities(), p.species(), p.ids());
    let rc2 = force.cutoff() * force.cutoff();
    let ctx = PairContext::new(PairNoise::new(0), 0, 1.0);
    let mut sum = 0.0;
    for &i in a {
        for &j in b {
            let (d, dv) = boundary.minimum_image(x[i] - x[j]);
            let r2 = d.length_squared();
            if r2 >= rc2 || r2 == 0.0 {
                continue;
            }
            let pair = PairIds {
                species_i: sp[i],
                species_j: sp[j],
                id_i: ids[i],
                id_j: ids[j],
            };
            let value = force.evaluate(force.radial(r2), d, v[i] - v[j] + dv, pair, &ctx);
            sum += d.get(0) * d.get(1) * (value.conservative + value.dissipative);
        }
    }
    sum
}

crate::sampler_operation!(BodyPairs<D>, "body-pairs", |p| p.interval, reads_no_virial);
