//! The velocity profile `v_x(y)` of a sheared fluid and its linear fit.

use super::block::{BlockAverage, Estimate};
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::{Dim, Vector};
use crate::parallel::{self, Threads};
use crate::system::Particles;

/// `v_x` averaged in `n` slabs along y, one [`BlockAverage`] per slab (one sample per call of
/// [`VelocityProfile::sample`]), so each slab's mean carries its own error bar.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VelocityProfile {
    pub(crate) ly: f64,
    pub(crate) bins: Vec<BlockAverage>,
    /// Scratch of one sample (emptied at every sample; not saved).
    #[serde(skip)]
    sum: Vec<f64>,
    #[serde(skip)]
    count: Vec<usize>,
}

/// A straight line fitted to a profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearFit {
    /// `d v_x / d y`: the measured shear rate.
    pub slope: f64,
    /// Standard error of the slope, propagated from the slabs' standard errors; `None` when a
    /// slab has none (fewer than 2 blocks).
    pub slope_stderr: Option<f64>,
    /// `v_x` at `y = 0`.
    pub intercept: f64,
    /// Largest `|v_x(y_k) - fit(y_k)|` over the slabs.
    pub max_deviation: f64,
    /// Largest ratio of that deviation to the slab's standard error; `None` when a slab has
    /// no standard error.
    pub max_deviation_in_stderr: Option<f64>,
}

impl VelocityProfile {
    /// `n_bins` slabs over `[0, ly)`.
    pub fn new(n_bins: usize, ly: f64) -> Result<Self> {
        positive("ly", ly)?;
        if !(2..=1_000_000).contains(&n_bins) {
            return Err(invalid(
                "n_bins",
                n_bins.to_string(),
                "need between 2 and 10^6 slabs",
            ));
        }
        Ok(Self {
            ly,
            bins: vec![BlockAverage::new(); n_bins],
            sum: vec![0.0; n_bins],
            count: vec![0; n_bins],
        })
    }

    /// Add one sample: the mean `v_x` of the particles in each slab now.
    pub fn sample<D: Dim>(&mut self, particles: &Particles<D>) {
        self.sample_on(particles, Threads::serial());
    }

    /// [`Self::sample`] on `threads`: per-piece slab sums combined in piece order, so the
    /// same bits for any thread count.
    pub(crate) fn sample_on<D: Dim>(&mut self, particles: &Particles<D>, threads: Threads) {
        let n = self.bins.len();
        let (ly, pos, vel) = (self.ly, particles.positions(), particles.velocities());
        let parts = parallel::map_chunks(threads, particles.len(), |range| {
            let mut sum = vec![0.0; n];
            let mut count = vec![0usize; n];
            for k in range {
                let b = ((pos[k].get(1) / ly * n as f64) as usize).min(n - 1);
                sum[b] += vel[k].get(0);
                count[b] += 1;
            }
            (sum, count)
        });
        self.sum.clear();
        self.sum.resize(n, 0.0);
        self.count.clear();
        self.count.resize(n, 0);
        for (sum, count) in parts {
            for k in 0..n {
                self.sum[k] += sum[k];
                self.count[k] += count[k];
            }
        }
        for k in 0..n {
            if self.count[k] > 0 {
                self.bins[k].push(self.sum[k] / self.count[k] as f64);
            }
        }
    }

    /// The slab of height `y` (of a position as stored: clamped into the slabs).
    pub fn slab(&self, y: f64) -> usize {
        let n = self.bins.len();
        ((y / self.ly * n as f64) as usize).min(n - 1)
    }

    /// Add one sample from per-slab sums of `v_x` and particle counts gathered elsewhere (the
    /// ranks of a domain decomposition, their sums added in rank order): slab `k` gets the
    /// mean `sum[k] / count[k]` when it holds a particle. Fails when the lengths differ from
    /// the number of slabs.
    pub fn sample_sums(&mut self, sum: &[f64], count: &[f64]) -> Result<()> {
        let n = self.bins.len();
        for (name, len) in [("slab sums", sum.len()), ("slab counts", count.len())] {
            if len != n {
                return Err(DpdError::LengthMismatch {
                    name,
                    found: len,
                    expected: n,
                });
            }
        }
        for k in 0..n {
            if count[k] > 0.0 {
                self.bins[k].push(sum[k] / count[k]);
            }
        }
        Ok(())
    }

    /// Slab centres.
    pub fn centres(&self) -> Vec<f64> {
        let n = self.bins.len();
        (0..n)
            .map(|k| (k as f64 + 0.5) * self.ly / n as f64)
            .collect()
    }

    /// Each slab's mean `v_x` with its standard error from `n_blocks` blocks.
    pub fn estimates(&self, n_blocks: usize) -> Vec<Estimate> {
        self.bins.iter().map(|b| b.estimate(n_blocks)).collect()
    }

    /// Least-squares line through the slab means, and how far the slabs stray from it.
    pub fn fit(&self, n_blocks: usize) -> LinearFit {
        let y = self.centres();
        let e = self.estimates(n_blocks);
        let n = y.len() as f64;
        let (my, mv) = (
            y.iter().sum::<f64>() / n,
            e.iter().map(|e| e.mean).sum::<f64>() / n,
        );
        let sxy: f64 = y
            .iter()
            .zip(&e)
            .map(|(y, e)| (y - my) * (e.mean - mv))
            .sum();
        let sxx: f64 = y.iter().map(|y| (y - my).powi(2)).sum();
        let slope = sxy / sxx;
        // errors only when every slab has one (at least 2 blocks)
        let slope_var: Option<f64> = y
            .iter()
            .zip(&e)
            .map(|(y, e)| e.stderr.map(|se| ((y - my) / sxx).powi(2) * se * se))
            .sum();
        let intercept = mv - slope * my;
        let mut max_deviation = 0.0f64;
        let mut max_in_se = Some(0.0f64);
        for (y, e) in y.iter().zip(&e) {
            let dev = (e.mean - (intercept + slope * y)).abs();
            max_deviation = max_deviation.max(dev);
            max_in_se = max_in_se.zip(e.stderr).map(|(m, se)| m.max(dev / se));
        }
        LinearFit {
            slope,
            slope_stderr: slope_var.map(f64::sqrt),
            intercept,
            max_deviation,
            max_deviation_in_stderr: max_in_se,
        }
    }
}
