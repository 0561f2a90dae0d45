//! Does a body's shell keep the solvent out? [`LeakCheck`] counts, over a run, the solvent
//! particles found deep inside any body.

use crate::bodies::SiteLayout;
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{Result, positive};
use crate::geometry::{Dim, Vector};
use crate::simulation::Snapshot;

/// [`LeakCheck::for_layout`] calls a solvent particle inside a body when it is closer to the
/// centre than this fraction of the layout's outer radius: well inside the shell of sites,
/// where no solvent particle belongs, and clear of the shell itself, which the solvent touches.
pub const LEAK_DEPTH: f64 = 0.75;

/// An observer that flags layouts that leak: every `interval` steps it counts the particles of
/// the solvent species closer than `radius` (minimum image) to any body's centre.
///
/// A shell whose sites are too far apart lets the solvent in and out (the body is then a
/// permeable cage, with another hydrodynamic size); [`LeakCheck::leaks`] says whether any was
/// found. The cost is `N_bodies x N` distances per sample, so sample it sparsely.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LeakCheck {
    interval: u64,
    radius: f64,
    species: Vec<u16>,
    /// Samples taken.
    samples: u64,
    /// Samples in which at least one solvent particle was inside a body.
    leaking_samples: u64,
    /// Most solvent particles inside bodies in one sample.
    max_inside: u64,
    /// Solvent particles inside bodies, summed over the samples.
    total_inside: u64,
}

impl LeakCheck {
    /// Count particles of species 0 (the solvent of [`crate::bodies::SuspensionSpec`]) closer
    /// than `radius` to a body centre, every `interval` steps. Errors: `interval` 0, `radius`
    /// not finite and `> 0` (named).
    pub fn new(interval: u64, radius: f64) -> Result<Self> {
        if interval == 0 {
            return Err(invalid("interval", "0", "must be at least 1"));
        }
        positive("radius", radius)?;
        Ok(Self {
            interval,
            radius,
            species: vec![0],
            samples: 0,
            leaking_samples: 0,
            max_inside: 0,
            total_inside: 0,
        })
    }

    /// [`LeakCheck::new`] with the radius [`LEAK_DEPTH`] times the layout's outer radius.
    pub fn for_layout<D: Dim>(interval: u64, layout: &SiteLayout<D>) -> Result<Self> {
        Self::new(interval, LEAK_DEPTH * layout.max_radius())
    }

    /// Count these species as solvent instead of species 0.
    pub fn with_species(mut self, species: &[u16]) -> Self {
        self.species = species.to_vec();
        self
    }

    /// Steps between samples.
    pub fn every(&self) -> u64 {
        self.interval
    }

    /// The radius within which a solvent particle counts as inside.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The species counted as solvent.
    pub fn species(&self) -> &[u16] {
        &self.species
    }

    /// Samples taken.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Samples in which at least one solvent particle was inside a body.
    pub fn leaking_samples(&self) -> u64 {
        self.leaking_samples
    }

    /// Most solvent particles inside bodies in one sample.
    pub fn max_inside(&self) -> u64 {
        self.max_inside
    }

    /// Solvent particles inside bodies per sample, on average (`0` before any sample).
    pub fn mean_inside(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            self.total_inside as f64 / self.samples as f64
        }
    }

    /// Whether any solvent particle was found inside a body.
    pub fn leaks(&self) -> bool {
        self.leaking_samples > 0
    }

    /// Count, in this state, the solvent particles inside the bodies centred at `centres`.
    pub fn count_inside<D: Dim, B: Boundary<D>>(
        &self,
        particles: &crate::system::Particles<D>,
        boundary: &B,
        centres: impl Iterator<Item = crate::geometry::Vect<D>> + Clone,
    ) -> u64 {
        let r2 = self.radius * self.radius;
        let mut inside = 0;
        for (x, s) in particles.positions().iter().zip(particles.species()) {
            if !self.species.contains(s) {
                continue;
            }
            if centres
                .clone()
                .any(|c| boundary.minimum_image(*x - c).0.length_squared() < r2)
            {
                inside += 1;
            }
        }
        inside
    }
}

crate::sampler_operation!(LeakCheck, "leaks", |l| l.every(), reads_no_virial);

impl LeakCheck {
    /// Take a sample: count the solvent inside the bodies of `s`.
    pub fn observe<D: Dim>(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        let inside = self.count_inside(s.particles, s.boundary, s.bodies.iter().map(|b| b.centre));
        self.samples += 1;
        self.total_inside += inside;
        self.max_inside = self.max_inside.max(inside);
        if inside > 0 {
            self.leaking_samples += 1;
        }
        Ok(())
    }
}
