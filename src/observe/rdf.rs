//! Radial distribution functions: around centres (a colloid's centre, paper eq. 25) and among
//! the particles of one set (fluid-fluid), with per-bin error bars from block averages.

use super::block::{BlockAverage, Estimate};
use super::rdf_cells::TargetCells;
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::{Dim, Vect, Vector};
use crate::parallel::{self, Threads};
use std::marker::PhantomData;

/// The paper's bin width `dq = 0.01` (Section 4, Fig. 4).
pub const DEFAULT_DQ: f64 = 0.01;

/// Most bins a histogram may have.
const MAX_BINS: usize = 1_000_000;

/// The threshold that defines the exclusion radius: the smallest `q` with `g(q) >= 0.01`
/// (see [`RadialDistribution::exclusion_radius`]). The paper reads the radius "where `g` leaves
/// zero" (0.4 at `kBT = 1`, 0.5 at `kBT = 0.5`); 0.01 makes that reading reproducible.
pub const EXCLUSION_THRESHOLD: f64 = 0.01;

/// Area (2D) or volume (3D) of the shell `q <= r < q + dq`: `pi ((q + dq)^2 - q^2)` in 2D,
/// `(4 pi / 3) ((q + dq)^3 - q^3)` in 3D.
///
/// Paper eq. 25 writes the 2D shell as `2 pi q dq`; the exact annulus is used here, which agrees
/// with it to relative order `dq / q` and, unlike it, stays finite in the first bin (`q = 0`).
pub fn shell_volume<D: Dim>(q: f64, dq: f64) -> f64 {
    let d = D::D as i32;
    let unit_ball = match D::D {
        2 => std::f64::consts::PI,
        _ => 4.0 / 3.0 * std::f64::consts::PI,
    };
    unit_ball * ((q + dq).powi(d) - q.powi(d))
}

/// A histogram of distances, normalised to a radial distribution function `g(q)` one sample at
/// a time (paper eq. 25, in `D` dimensions):
///
/// `g(q) = p(q) / ( (N_t / V) * shell_volume(q, dq) )`
///
/// per centre and per sample, where `p(q)` is the number of targets in the shell
/// `q <= r < q + dq` around a centre (minimum-image distance from [`Boundary::minimum_image`]),
/// `N_t` the number of targets, `V` the box volume and [`shell_volume`] the exact shell. Bin `k`
/// covers `[k dq, (k + 1) dq)`, `k < n_bins = floor(q_max / dq)`; [`Self::g`] reports it at its
/// centre `(k + 1/2) dq`.
///
/// Each call of a `sample*` method pushes the per-centre mean `g` of every bin as one sample of
/// that bin's [`BlockAverage`], so [`Self::estimates`] gives honest error bars for correlated
/// samples. Memory: one `f64` per bin per sample (500 bins x 3000 samples = 12 MB).
///
/// `V` is the volume of the box given to [`Self::new`]; pass the same box to the `sample*`
/// methods (a Lees-Edwards box keeps its volume while its images slide).
///
/// ```
/// use dpd_core::prelude::*;
/// use dpd_core::observe::RadialDistribution;
/// use glam::DVec2;
///
/// let boundary = Periodic::<D2>::cube(10.0)?;
/// let mut rdf = RadialDistribution::new(&boundary, 0.01, 2.0)?;
/// // one centre, one target 0.505 away across the periodic face
/// rdf.sample(&boundary, &[DVec2::new(0.2, 5.0)], [DVec2::new(9.695, 5.0)])?;
/// assert_eq!(rdf.exclusion_radius(0.01), Some(0.5)); // lower edge of bin [0.50, 0.51)
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "", try_from = "RdfData", into = "RdfData")]
pub struct RadialDistribution<D: Dim> {
    pub(crate) dq: f64,
    pub(crate) n_bins: usize,
    pub(crate) volume: f64,
    pub(crate) bins: Vec<BlockAverage>,
    /// Scratch of one sample (zero between samples).
    pub(crate) counts: Vec<u64>,
    pub(crate) _dim: PhantomData<D>,
}

/// What a checkpoint holds of a [`RadialDistribution`]: bin width, the volume that normalises
/// it, each bin's samples (checked when read back).
#[derive(serde::Serialize, serde::Deserialize)]
struct RdfData {
    dq: f64,
    volume: f64,
    bins: Vec<BlockAverage>,
}

impl<D: Dim> From<RadialDistribution<D>> for RdfData {
    fn from(r: RadialDistribution<D>) -> Self {
        Self {
            dq: r.dq,
            volume: r.volume,
            bins: r.bins,
        }
    }
}

impl<D: Dim> TryFrom<RdfData> for RadialDistribution<D> {
    type Error = DpdError;
    fn try_from(d: RdfData) -> Result<Self> {
        if !(d.dq.is_finite() && d.dq > 0.0 && d.volume.is_finite() && d.volume > 0.0)
            || d.bins.is_empty()
        {
            return Err(invalid(
                "radial distribution",
                format!(
                    "bin width {}, volume {}, {} bins",
                    d.dq,
                    d.volume,
                    d.bins.len()
                ),
                "bin width and volume must be finite and > 0, with at least one bin",
            ));
        }
        Ok(Self {
            dq: d.dq,
            n_bins: d.bins.len(),
            volume: d.volume,
            counts: vec![0; d.bins.len()],
            bins: d.bins,
            _dim: PhantomData,
        })
    }
}

impl<D: Dim> RadialDistribution<D> {
    /// Bins of width `dq` up to `q_max` for distances in `boundary`.
    ///
    /// Rejects `dq` or `q_max` that are not finite and positive, `q_max < dq` (no bin), and
    /// `q_max` beyond half the smallest box side (distances there are not unique under the
    /// minimum image, and shells would be cut by the box).
    pub fn new<B: Boundary<D>>(boundary: &B, dq: f64, q_max: f64) -> Result<Self> {
        positive("dq", dq)?;
        positive("q_max", q_max)?;
        let half_side = 0.5 * boundary.lengths().min_element();
        if q_max > half_side {
            return Err(invalid(
                "q_max",
                format!("{q_max}"),
                "must be <= half the smallest box side",
            ));
        }
        // tolerate q_max / dq a hair below an integer (0.3 / 0.1 = 2.9999999999999996)
        let n_bins = (q_max / dq * (1.0 + 1e-12)).floor() as usize;
        if n_bins == 0 {
            return Err(invalid(
                "q_max",
                format!("{q_max}"),
                "must be >= dq (at least one bin)",
            ));
        }
        if n_bins > MAX_BINS {
            return Err(invalid(
                "dq",
                format!("{dq}"),
                "gives more than 10^6 bins below q_max",
            ));
        }
        Ok(Self {
            dq,
            n_bins,
            volume: boundary.volume(),
            bins: vec![BlockAverage::new(); n_bins],
            counts: vec![0; n_bins],
            _dim: PhantomData,
        })
    }

    /// Bins of the paper's width [`DEFAULT_DQ`] up to `q_max`.
    pub fn with_default_dq<B: Boundary<D>>(boundary: &B, q_max: f64) -> Result<Self> {
        Self::new(boundary, DEFAULT_DQ, q_max)
    }

    /// Bin width.
    pub fn dq(&self) -> f64 {
        self.dq
    }

    /// Number of bins.
    pub fn n_bins(&self) -> usize {
        self.n_bins
    }

    /// Upper edge of the last bin, `n_bins dq` (at most the `q_max` given).
    pub fn range(&self) -> f64 {
        self.n_bins as f64 * self.dq
    }

    /// Number of samples taken.
    pub fn samples(&self) -> usize {
        self.bins.first().map_or(0, BlockAverage::len)
    }

    /// Bin of distance squared `r2`, if below the range.
    #[inline]
    fn bin(&self, r2: f64) -> Option<usize> {
        let k = r2.sqrt() / self.dq;
        // NaN and distances beyond the last bin fall out here
        if k < self.n_bins as f64 {
            Some(k as usize)
        } else {
            None
        }
    }

    /// Push the counts of one sample as `g`, normalised by `pair_norm` = (number of centres) x
    /// (target density).
    fn push_counts(&mut self, pair_norm: f64) {
        for (k, (bin, count)) in self.bins.iter_mut().zip(&mut self.counts).enumerate() {
            let shell = shell_volume::<D>(k as f64 * self.dq, self.dq);
            bin.push(*count as f64 / (pair_norm * shell));
            *count = 0;
        }
    }

    /// Add one sample of distances from every centre to every target (paper eq. 25: centres are
    /// body centres, targets the solvent particles). The targets are sorted into cells at least
    /// [`Self::range`] wide, so the cost is `centres x` (targets in the 3^d cells around one),
    /// with the counts of the brute-force loop exactly (every distance is the boundary's minimum
    /// image; boxes of fewer than three cells along an axis use the brute-force loop).
    ///
    /// Targets are taken by value (`slice.iter().copied()`, or a filter over particles by
    /// species); a target at the position of a centre counts at distance 0. Rejects an empty set
    /// of centres or targets and a non-finite distance (naming `centres` or `targets`).
    pub fn sample<B: Boundary<D>>(
        &mut self,
        boundary: &B,
        centres: &[Vect<D>],
        targets: impl IntoIterator<Item = Vect<D>>,
    ) -> Result<()> {
        let targets: Vec<Vect<D>> = targets.into_iter().collect();
        self.sample_on(boundary, centres, &targets, Threads::serial())
    }

    /// [`Self::sample`] over a slice of targets on `threads` (integer counts per piece of
    /// targets, added up: the same counts for any thread count).
    pub(crate) fn sample_on<B: Boundary<D>>(
        &mut self,
        boundary: &B,
        centres: &[Vect<D>],
        targets: &[Vect<D>],
        threads: Threads,
    ) -> Result<()> {
        if centres.is_empty() {
            return Err(invalid("centres", "[]", "need at least one centre"));
        }
        if targets.is_empty() {
            return Err(invalid("targets", "[]", "need at least one target"));
        }
        check_finite::<D>("targets", targets)?;
        check_finite::<D>("centres", centres)?;
        let this = &*self;
        let parts = match TargetCells::new(boundary, targets, self.range()) {
            // each centre against the targets in the cells around it
            Some(cells) => {
                let piece = (parallel::CHUNK / 64).max(1);
                parallel::map_pieces(threads, centres.len(), piece, |range| {
                    let mut counts = vec![0u64; this.n_bins];
                    for &c in &centres[range] {
                        cells.for_candidates(boundary, c, |k| {
                            let t = targets[k as usize];
                            let (d, _) = boundary.minimum_image(t - c);
                            if let Some(b) = this.bin(d.length_squared()) {
                                counts[b] += 1;
                            }
                        });
                    }
                    counts
                })
            }
            // pieces of about CHUNK minimum images: targets x centres
            None => {
                let piece = (parallel::CHUNK / centres.len()).max(1);
                parallel::map_pieces(threads, targets.len(), piece, |range| {
                    let mut counts = vec![0u64; this.n_bins];
                    for &t in &targets[range] {
                        for &c in centres {
                            let (d, _) = boundary.minimum_image(t - c);
                            if let Some(k) = this.bin(d.length_squared()) {
                                counts[k] += 1;
                            }
                        }
                    }
                    counts
                })
            }
        };
        self.add_counts(parts);
        self.push_counts(centres.len() as f64 * targets.len() as f64 / self.volume);
        Ok(())
    }

    /// Add per-piece counts into the histogram.
    fn add_counts(&mut self, parts: Vec<Vec<u64>>) {
        // the scratch is not saved in checkpoints: sized here
        self.counts.resize(self.n_bins, 0);
        for part in parts {
            for (c, p) in self.counts.iter_mut().zip(part) {
                *c += p;
            }
        }
    }

    /// Add one sample of the fluid-fluid `g(r)` among `positions`, every pair closer than
    /// [`Self::range`] once: through cells as [`Self::sample`] does (`N x` neighbours in the
    /// cells; the counts of the brute-force `N (N - 1) / 2` loop exactly), or that loop in a box
    /// of fewer than three cells along an axis.
    ///
    /// Every particle is a centre and the other `N - 1` its targets, so the normalisation is
    /// `N (N - 1) / V` (each pair counted for both ends); an ideal gas gives `g = 1` exactly in
    /// expectation. Rejects fewer than 2 positions and non-finite distances (`positions`).
    pub fn sample_pairs<B: Boundary<D>>(
        &mut self,
        boundary: &B,
        positions: &[Vect<D>],
    ) -> Result<()> {
        self.sample_pairs_on(boundary, positions, Threads::serial())
    }

    /// [`Self::sample_pairs`] on `threads` (integer counts per piece of rows, added up: the
    /// same counts for any thread count).
    pub(crate) fn sample_pairs_on<B: Boundary<D>>(
        &mut self,
        boundary: &B,
        positions: &[Vect<D>],
        threads: Threads,
    ) -> Result<()> {
        let n = positions.len();
        self.check_pair_count(n)?;
        check_finite::<D>("positions", positions)?;
        let this = &*self;
        let parts = match TargetCells::new(boundary, positions, self.range()) {
            // each pair once, from its lower index, with the brute force's difference
            Some(cells) => {
                let piece = (parallel::CHUNK / 64).max(1);
                parallel::map_pieces(threads, n, piece, |rows| {
                    let mut counts = vec![0u64; this.n_bins];
                    for i in rows {
                        let ri = positions[i];
                        cells.for_candidates(boundary, ri, |j| {
                            if (j as usize) > i {
                                let (d, _) = boundary.minimum_image(ri - positions[j as usize]);
                                if let Some(k) = this.bin(d.length_squared()) {
                                    counts[k] += 2; // once from each end
                                }
                            }
                        });
                    }
                    counts
                })
            }
            // rows of about CHUNK pairs on average
            None => {
                let piece = (2 * parallel::CHUNK / n).max(1);
                parallel::map_pieces(threads, n, piece, |rows| {
                    let mut counts = vec![0u64; this.n_bins];
                    for i in rows {
                        let ri = positions[i];
                        for &rj in &positions[i + 1..] {
                            let (d, _) = boundary.minimum_image(ri - rj);
                            if let Some(k) = this.bin(d.length_squared()) {
                                counts[k] += 2; // once from each end
                            }
                        }
                    }
                    counts
                })
            }
        };
        self.add_counts(parts);
        self.push_pair_counts(n);
        Ok(())
    }

    /// Like [`Self::sample_pairs`] but over the pairs `[i, j]` (indices into `positions`) that
    /// `pairs` yields, each pair once; pairs at `r >= range` are ignored. Cost: one minimum image
    /// per listed pair.
    ///
    /// The result equals [`Self::sample_pairs`] only if every pair closer than [`Self::range`]
    /// is listed. A [`crate::neighbours::VerletList`] guarantees that for pairs within its
    /// `cutoff()` while it is current for the positions (right after `update`, as at the start of
    /// a step): use `list.pairs()` with `particles.positions()` and build this
    /// histogram with `q_max <= cutoff`. Rejects an index beyond `positions` (`pairs`).
    pub fn sample_pair_list<B: Boundary<D>>(
        &mut self,
        boundary: &B,
        positions: &[Vect<D>],
        pairs: impl IntoIterator<Item = [u32; 2]>,
    ) -> Result<()> {
        let n = positions.len();
        self.check_pair_count(n)?;
        for [i, j] in pairs {
            match (positions.get(i as usize), positions.get(j as usize)) {
                (Some(&ri), Some(&rj)) => self.count_pair(boundary, ri, rj)?,
                _ => {
                    self.counts.iter_mut().for_each(|c| *c = 0);
                    return Err(invalid(
                        "pairs",
                        format!("[{i}, {j}]"),
                        "index beyond the positions",
                    ));
                }
            }
        }
        self.push_pair_counts(n);
        Ok(())
    }

    fn check_pair_count(&self, n: usize) -> Result<()> {
        if n < 2 {
            return Err(invalid(
                "positions",
                n.to_string(),
                "need at least 2 particles for pair distances",
            ));
        }
        Ok(())
    }

    #[inline]
    fn count_pair<B: Boundary<D>>(&mut self, boundary: &B, ri: Vect<D>, rj: Vect<D>) -> Result<()> {
        let (d, _) = boundary.minimum_image(ri - rj);
        let r2 = d.length_squared();
        if !r2.is_finite() {
            self.counts.iter_mut().for_each(|c| *c = 0);
            return Err(invalid(
                "positions",
                format!("{ri} - {rj}"),
                "distance must be finite",
            ));
        }
        if let Some(k) = self.bin(r2) {
            self.counts[k] += 2; // once from each end
        }
        Ok(())
    }

    fn push_pair_counts(&mut self, n: usize) {
        let n = n as f64;
        self.push_counts(n * (n - 1.0) / self.volume);
    }

    /// Bin centres `(k + 1/2) dq`.
    pub fn centres(&self) -> Vec<f64> {
        (0..self.n_bins)
            .map(|k| (k as f64 + 0.5) * self.dq)
            .collect()
    }

    /// `(q, g(q))` with `q` the bin centre and `g` the mean over all samples (`NaN` before the
    /// first sample).
    pub fn g(&self) -> Vec<(f64, f64)> {
        self.centres()
            .into_iter()
            .zip(self.bins.iter().map(|b| b.mean()))
            .collect()
    }

    /// Each bin's `g` with its standard error from `n_blocks` blocks of samples.
    pub fn estimates(&self, n_blocks: usize) -> Vec<Estimate> {
        self.bins.iter().map(|b| b.estimate(n_blocks)).collect()
    }

    /// The per-bin series of samples (bin `k` covers `[k dq, (k + 1) dq)`).
    pub fn bins(&self) -> &[BlockAverage] {
        &self.bins
    }

    /// The exclusion radius: the smallest `q` with `g(q) >= threshold`, reported as the **lower
    /// edge** `k dq` of the first such bin (the `q` of the shell `q -> q + dq` in eq. 25; the bin
    /// centre of [`Self::g`] is `dq / 2` above it). The true first contact distance lies in
    /// `[q, q + dq)`. `None` before any sample or if no bin reaches the threshold. The crate's
    /// threshold is [`EXCLUSION_THRESHOLD`].
    pub fn exclusion_radius(&self, threshold: f64) -> Option<f64> {
        if self.samples() == 0 {
            return None;
        }
        self.bins
            .iter()
            .position(|b| b.mean() >= threshold)
            .map(|k| k as f64 * self.dq)
    }
}

/// L2 norm of the difference of two RDFs over `r < r_max`:
/// `sqrt( sum_k (g_a(q_k) - g_b(q_k))^2 dq )` over the bins whose centre `q_k < r_max`, a
/// discrete `(integral (g_a - g_b)^2 dr)^(1/2)` (for accuracy studies against a reference run).
///
/// Rejects different bin widths (`dq`), different bin counts (`n_bins`), `r_max` that is not
/// positive or beyond the histograms' range (`r_max`), and a histogram with no samples
/// (`samples`).
pub fn rdf_l2_difference<D: Dim>(
    a: &RadialDistribution<D>,
    b: &RadialDistribution<D>,
    r_max: f64,
) -> Result<f64> {
    if a.dq != b.dq {
        return Err(invalid(
            "dq",
            format!("{} vs {}", a.dq, b.dq),
            "both RDFs must use the same bins",
        ));
    }
    if a.n_bins != b.n_bins {
        return Err(invalid(
            "n_bins",
            format!("{} vs {}", a.n_bins, b.n_bins),
            "both RDFs must use the same bins",
        ));
    }
    positive("r_max", r_max)?;
    if r_max > a.range() * (1.0 + 1e-12) {
        return Err(invalid(
            "r_max",
            format!("{r_max}"),
            "must not exceed the RDFs' range n_bins dq",
        ));
    }
    for n in [a.samples(), b.samples()] {
        if n == 0 {
            return Err(invalid(
                "samples",
                "0",
                "both RDFs need at least one sample",
            ));
        }
    }
    let sum: f64 = a
        .g()
        .iter()
        .zip(b.g())
        .take_while(|((q, _), _)| *q < r_max)
        .map(|((_, ga), (_, gb))| (ga - gb).powi(2))
        .sum();
    Ok((sum * a.dq).sqrt())
}

/// Reject a non-finite position (naming `what`): its distances would be NaN.
fn check_finite<D: Dim>(what: &'static str, positions: &[Vect<D>]) -> Result<()> {
    match positions.iter().find(|r| !r.is_finite()) {
        Some(r) => Err(invalid(what, format!("{r}"), "positions must be finite")),
        None => Ok(()),
    }
}
