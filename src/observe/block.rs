//! Block averages with standard errors.

use crate::error::invalid;

/// A mean with its standard error, when there is one.
///
/// The standard error comes from the scatter of block means, so it needs at least two blocks:
/// with fewer (a short run, `n_blocks < 2`) there is no error bar, and the type says so
/// (`stderr` is `None`), as does [`std::fmt::Display`] ("no estimate"), instead of a `NaN`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Estimate {
    /// Sample mean (`NaN` only when there are no samples at all, `blocks == 0`).
    pub mean: f64,
    /// Standard error of the mean from the block means; `None` with fewer than 2 blocks.
    pub stderr: Option<f64>,
    /// Number of complete blocks used.
    pub blocks: usize,
}

impl Estimate {
    /// The standard error, or an error saying that there is none (fewer than 2 blocks), named
    /// `what` (the quantity), for callers that cannot go on without it.
    pub fn error_bar(&self, what: &'static str) -> crate::Result<f64> {
        self.stderr.ok_or_else(|| {
            invalid(
                what,
                format!("{} blocks", self.blocks),
                "no error estimate: a standard error needs at least 2 blocks of samples",
            )
        })
    }
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.stderr {
            _ if self.blocks == 0 => write!(f, "no estimate (no samples)"),
            Some(se) => write!(f, "{:.5} ± {:.5}", self.mean, se),
            None => write!(
                f,
                "{:.5} ± no estimate ({} block; an error bar needs 2)",
                self.mean, self.blocks
            ),
        }
    }
}

/// A time series reduced to block means, so that correlated samples give an honest error bar:
/// the standard error is that of the block means, which are nearly independent once a block is
/// much longer than the correlation time.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlockAverage {
    samples: Vec<f64>,
}

impl BlockAverage {
    /// An empty series.
    pub fn new() -> Self {
        Self::default()
    }

    /// A series of these samples (for example samples measured elsewhere).
    pub fn from_samples(samples: Vec<f64>) -> Self {
        Self { samples }
    }

    /// Add one sample.
    pub fn push(&mut self, x: f64) {
        self.samples.push(x);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True with no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The samples.
    pub fn samples(&self) -> &[f64] {
        &self.samples
    }

    /// Mean of all samples (`NaN` with none).
    pub fn mean(&self) -> f64 {
        self.samples.iter().sum::<f64>() / self.samples.len() as f64
    }

    /// Mean and standard error from `n_blocks` equal blocks (a trailing remainder is dropped
    /// from the error estimate but kept in the mean). With fewer than 2 blocks (or samples)
    /// the estimate has no standard error (`stderr: None`).
    pub fn estimate(&self, n_blocks: usize) -> Estimate {
        let n = self.samples.len();
        let mean = self.mean();
        let b = n_blocks.min(n);
        if b < 2 {
            return Estimate {
                mean,
                stderr: None,
                blocks: b,
            };
        }
        let len = n / b;
        let means: Vec<f64> = self.samples[..len * b]
            .chunks_exact(len)
            .map(|c| c.iter().sum::<f64>() / len as f64)
            .collect();
        let m = means.iter().sum::<f64>() / b as f64;
        let var = means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (b as f64 - 1.0);
        Estimate {
            mean,
            stderr: Some((var / b as f64).sqrt()),
            blocks: b,
        }
    }
}
