//! A reference for the body-body radial distribution of colloid suspensions: hard disks (2D)
//! and hard spheres (3D) of diameter `sigma` in a periodic square or cube, by Metropolis Monte
//! Carlo ([`hard_sphere_rdf`]). Hard cores have no temperature: a trial move is accepted
//! exactly when it creates no overlap, so the only parameter of the fluid is its packing
//! fraction `phi`.
//!
//! The measured `g(r)` is checked against the analytic contact values
//! `g(sigma+)` of the equations of state it is known to follow closely in the fluid:
//! Carnahan-Starling in 3D ([`carnahan_starling_contact`]) and Henderson in 2D
//! ([`henderson_contact`]); [`HardSphereRdf::contact`] extrapolates the histogram to contact.

use crate::boundary::{Boundary, Periodic};
use crate::error::{DpdError, Result, invalid, positive};
use crate::geometry::{Dim, Vect, Vector};
use crate::observe::{DEFAULT_DQ, Estimate, RadialDistribution};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The acceptance ratio the step size is tuned towards during equilibration: about 0.4 is the
/// usual compromise between many small accepted moves and few large ones for hard cores.
pub const TARGET_ACCEPTANCE: f64 = 0.4;

/// Largest packing fraction accepted in 3D (above the freezing point 0.494: a metastable fluid
/// at the top of the range). The simple-cubic start holds no more than `pi / 6 = 0.524`, and
/// that only for `n = k^3`; [`HardSphereSpec::validate`] refuses a start with overlaps.
pub const MAX_PHI_3D: f64 = 0.55;

/// Largest area fraction accepted in 2D (the hard-disk fluid ends near 0.70-0.72).
pub const MAX_PHI_2D: f64 = 0.7;

/// The displacement before any tuning, in units of `sigma`.
const INITIAL_STEP: f64 = 0.1;

/// Carnahan-Starling contact value of hard spheres at packing fraction `phi`:
/// `g(sigma+) = (1 - phi/2) / (1 - phi)^3` (N. F. Carnahan and K. E. Starling, J. Chem. Phys.
/// 51, 635 (1969)), from their equation of state `Z = (1 + phi + phi^2 - phi^3) / (1 - phi)^3`
/// through `Z = 1 + 4 phi g(sigma+)`. Within a few tenths of a percent of simulations across
/// the fluid.
///
/// ```
/// use dpd_core::study::hard_spheres::carnahan_starling_contact;
/// assert_eq!(carnahan_starling_contact(0.0), 1.0);
/// assert!((carnahan_starling_contact(0.3) - 0.85 / 0.343).abs() < 1e-12);
/// ```
pub fn carnahan_starling_contact(phi: f64) -> f64 {
    (1.0 - 0.5 * phi) / (1.0 - phi).powi(3)
}

/// Henderson's contact value of hard disks at area fraction `phi`:
/// `g(sigma+) = (1 - 7 phi / 16) / (1 - phi)^2` (D. Henderson, Mol. Phys. 30, 971 (1975)),
/// from his equation of state `Z = (1 + phi^2 / 8) / (1 - phi)^2` through
/// `Z = 1 + 2 phi g(sigma+)`.
///
/// ```
/// use dpd_core::study::hard_spheres::henderson_contact;
/// assert_eq!(henderson_contact(0.0), 1.0);
/// assert!((henderson_contact(0.3) - (1.0 - 2.1 / 16.0) / 0.49).abs() < 1e-12);
/// ```
pub fn henderson_contact(phi: f64) -> f64 {
    (1.0 - 7.0 * phi / 16.0) / (1.0 - phi).powi(2)
}

/// The analytic contact value of dimension `D`: [`henderson_contact`] in 2D,
/// [`carnahan_starling_contact`] in 3D.
pub fn analytic_contact<D: Dim>(phi: f64) -> f64 {
    match D::D {
        2 => henderson_contact(phi),
        _ => carnahan_starling_contact(phi),
    }
}

/// A Monte Carlo run of hard disks or spheres ([`hard_sphere_rdf`]). Lengths (`sigma`, `dq`,
/// `q_max`) are in the same units; the box side follows from `n` and `phi`
/// ([`Self::box_length`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HardSphereSpec {
    /// Number of disks or spheres (at least 2).
    pub n: usize,
    /// Packing fraction `n v_1 / V` (area fraction in 2D), in `(0, 0.55)` in 3D and
    /// `(0, 0.7)` in 2D; the lattice start also needs its spacing to be at least `sigma`.
    pub phi: f64,
    /// Diameter.
    pub sigma: f64,
    /// Production sweeps (one sweep is `n` trial moves), after [`Self::equilibrate`].
    pub sweeps: u64,
    /// Sweeps before sampling, during which the step size is tuned.
    pub equilibrate: u64,
    /// Sweeps between samples of `g(r)`.
    pub sample_every: u64,
    /// Bin width of `g(r)`; a multiple of `sigma / k` keeps a bin edge at contact.
    pub dq: f64,
    /// Range of `g(r)`: above `sigma`, at most half the box side.
    pub q_max: f64,
    /// Blocks of samples for the standard errors (at least 2, at most the number of samples).
    pub blocks: usize,
    /// Seed of the random numbers.
    pub seed: u64,
}

impl Default for HardSphereSpec {
    /// 500 spheres of diameter 1 at `phi = 0.3`, 1,000 sweeps of equilibration, 10,000 of
    /// production sampled every 10, bins of the paper's [`DEFAULT_DQ`] (0.01) to 3, 20 blocks,
    /// seed 1.
    fn default() -> Self {
        Self {
            n: 500,
            phi: 0.3,
            sigma: 1.0,
            sweeps: 10_000,
            equilibrate: 1_000,
            sample_every: 10,
            dq: DEFAULT_DQ,
            q_max: 3.0,
            blocks: 20,
            seed: 1,
        }
    }
}

impl HardSphereSpec {
    /// Side of the periodic square (`D = 2`) or cube (`D = 3`) that holds `n` disks or spheres
    /// at fraction `phi`: `L^d = n v_1 / phi`, `v_1 = pi sigma^2 / 4` or `pi sigma^3 / 6`.
    pub fn box_length<D: Dim>(&self) -> f64 {
        (self.n as f64 * particle_volume::<D>(self.sigma) / self.phi).powf(1.0 / D::D as f64)
    }

    /// Number of samples of `g(r)` the run takes: `sweeps / sample_every`.
    pub fn samples(&self) -> u64 {
        self.sweeps.checked_div(self.sample_every).unwrap_or(0)
    }

    /// Refuse a spec that cannot run in dimension `D`, naming the parameter.
    pub fn validate<D: Dim>(&self) -> Result<()> {
        if self.n < 2 {
            return Err(invalid("n", self.n, "need at least 2 particles for pairs"));
        }
        positive("sigma", self.sigma)?;
        self.check_phi::<D>()?;
        self.check_counts()?;
        positive("dq", self.dq)?;
        positive("q_max", self.q_max)?;
        let half = 0.5 * self.box_length::<D>();
        if self.q_max > half {
            return Err(invalid(
                "q_max",
                format!("{} (half the box side is {half})", self.q_max),
                "must be <= half the box side",
            ));
        }
        if self.q_max < self.sigma + self.dq {
            return Err(invalid(
                "q_max",
                format!("{} (sigma {}, dq {})", self.q_max, self.sigma, self.dq),
                "must be >= sigma + dq: g(r) is measured beyond contact",
            ));
        }
        Ok(())
    }

    /// The fraction in its dimension's range, and the lattice start free of overlaps.
    fn check_phi<D: Dim>(&self) -> Result<()> {
        let (max, reason) = match D::D {
            2 => (MAX_PHI_2D, "must be in (0, 0.7) for hard disks (2D)"),
            _ => (MAX_PHI_3D, "must be in (0, 0.55) for hard spheres (3D)"),
        };
        if !(self.phi > 0.0 && self.phi < max) {
            return Err(invalid("phi", self.phi, reason));
        }
        let spacing = self.box_length::<D>() / lattice_side::<D>(self.n) as f64;
        // the start must be a valid hard-core configuration: the Monte Carlo only keeps one
        if spacing < self.sigma {
            return Err(invalid(
                "phi",
                format!("{} (n = {}: lattice spacing {spacing})", self.phi, self.n),
                "the square / simple-cubic start needs a spacing >= sigma: lower phi, \
                 or take n = k^d",
            ));
        }
        Ok(())
    }

    /// Sweeps, sampling and blocks that give at least two blocks of samples.
    fn check_counts(&self) -> Result<()> {
        if self.sweeps == 0 {
            return Err(invalid("sweeps", 0, "must be > 0"));
        }
        if self.sample_every == 0 || self.sample_every > self.sweeps {
            return Err(invalid(
                "sample_every",
                format!("{} (sweeps {})", self.sample_every, self.sweeps),
                "must be in 1..=sweeps",
            ));
        }
        if self.blocks < 2 {
            return Err(invalid(
                "blocks",
                self.blocks,
                "must be >= 2 (a standard error needs two blocks)",
            ));
        }
        if self.samples() < self.blocks as u64 {
            return Err(invalid(
                "blocks",
                format!("{} ({} samples)", self.blocks, self.samples()),
                "must be <= sweeps / sample_every, the number of samples",
            ));
        }
        Ok(())
    }
}

/// Area (2D) or volume (3D) of one disk or sphere of diameter `sigma`.
fn particle_volume<D: Dim>(sigma: f64) -> f64 {
    match D::D {
        2 => std::f64::consts::PI * sigma * sigma / 4.0,
        _ => std::f64::consts::PI * sigma.powi(3) / 6.0,
    }
}

/// Smallest `k` with `k^d >= n`: sites per side of the lattice that holds `n`.
fn lattice_side<D: Dim>(n: usize) -> usize {
    // the float root is only a first guess: integer steps make it exact at perfect powers
    let mut k = (n as f64).powf(1.0 / D::D as f64).round().max(1.0) as usize;
    let fits = |k: usize| (k as u128).pow(D::D as u32) >= n as u128;
    while !fits(k) {
        k += 1;
    }
    while k > 1 && fits(k - 1) {
        k -= 1;
    }
    k
}

/// The first `n` sites of the square (2D) or simple-cubic (3D) lattice of `k` sites per side
/// in a box of side `l`, at the centres of the lattice's cells.
fn lattice<D: Dim>(n: usize, l: f64) -> Vec<Vect<D>> {
    let k = lattice_side::<D>(n);
    let a = l / k as f64;
    (0..n)
        .map(|m| {
            Vect::<D>::from_fn(|axis| {
                let c = (m / k.pow(axis as u32)) % k;
                (c as f64 + 0.5) * a
            })
        })
        .collect()
}

/// Cells of side at least `sigma` over the box: any disk or sphere that overlaps one in a cell
/// is in that cell or one of its `3^d - 1` neighbours.
#[derive(Clone, Debug)]
struct Cells {
    per_axis: usize,
    width: f64,
    /// Indices of the particles in each cell (order immaterial: only the overlap test reads
    /// it).
    members: Vec<Vec<u32>>,
    /// The cell of each particle.
    of: Vec<usize>,
}

impl Cells {
    fn new<D: Dim>(l: f64, sigma: f64, positions: &[Vect<D>]) -> Self {
        // a hair wider than sigma: a partner exactly sigma away, with the round-off of the
        // division, can never land two cells away
        let per_axis = ((l / (sigma * (1.0 + 1e-9))).floor() as usize).max(1);
        let mut cells = Self {
            per_axis,
            width: l / per_axis as f64,
            members: vec![Vec::new(); per_axis.pow(D::D as u32)],
            of: Vec::with_capacity(positions.len()),
        };
        for (i, &r) in positions.iter().enumerate() {
            let c = cells.cell_of::<D>(r);
            cells.members[c].push(i as u32);
            cells.of.push(c);
        }
        cells
    }

    /// Cell coordinate along one axis of a coordinate in `[0, L)`.
    fn coordinate(&self, x: f64) -> usize {
        // the last cell also takes round-off at the upper face
        ((x / self.width) as usize).min(self.per_axis - 1)
    }

    fn cell_of<D: Dim>(&self, r: Vect<D>) -> usize {
        (0..D::D).rev().fold(0, |c, axis| {
            c * self.per_axis + self.coordinate(r.get(axis))
        })
    }

    /// Call `f` with the members of the `3^d` cells around `r` until it returns `true`
    /// (repeats with fewer than 3 cells per axis, harmless for an overlap test).
    fn any_near<D: Dim>(&self, r: Vect<D>, mut f: impl FnMut(u32) -> bool) -> bool {
        let p = self.per_axis;
        // on the stack: this runs for every trial move
        let mut home = [0usize; 3];
        for (axis, h) in home.iter_mut().enumerate().take(D::D) {
            *h = self.coordinate(r.get(axis));
        }
        (0..3usize.pow(D::D as u32)).any(|code| {
            let cell = (0..D::D).rev().fold(0, |c, axis| {
                let shift = (code / 3usize.pow(axis as u32)) % 3; // 0, 1, 2 for -1, 0, +1
                c * p + (home[axis] + p + shift - 1) % p
            });
            self.members[cell].iter().any(|&j| f(j))
        })
    }

    /// Move particle `i` from its cell to cell `to`.
    fn relocate(&mut self, i: usize, to: usize) {
        let from = self.of[i];
        if from == to {
            return;
        }
        if let Some(k) = self.members[from].iter().position(|&j| j as usize == i) {
            self.members[from].swap_remove(k);
        }
        self.members[to].push(i as u32);
        self.of[i] = to;
    }
}

/// The state of a hard-disk or hard-sphere Monte Carlo: positions in a periodic box, the step
/// size, the random numbers. [`hard_sphere_rdf`] runs one; programs that want the
/// configurations themselves drive it with [`Self::sweep`].
#[derive(Clone, Debug)]
pub struct HardSpheres<D: Dim> {
    boundary: Periodic<D>,
    sigma: f64,
    positions: Vec<Vect<D>>,
    cells: Cells,
    step: f64,
    rng: Xoshiro256PlusPlus,
}

impl<D: Dim> HardSpheres<D> {
    /// `spec.n` particles on the first sites of the smallest square or simple-cubic lattice
    /// that holds them, in the cube of side [`HardSphereSpec::box_length`], with a step of
    /// `0.1 sigma` and the random numbers of `spec.seed`. Refuses what
    /// [`HardSphereSpec::validate`] refuses.
    pub fn new(spec: &HardSphereSpec) -> Result<Self> {
        spec.validate::<D>()?;
        let l = spec.box_length::<D>();
        let boundary = Periodic::<D>::cube(l)?;
        let positions = lattice::<D>(spec.n, l);
        Ok(Self {
            boundary,
            sigma: spec.sigma,
            cells: Cells::new::<D>(l, spec.sigma, &positions),
            positions,
            step: INITIAL_STEP * spec.sigma,
            rng: Xoshiro256PlusPlus::seed_from_u64(spec.seed),
        })
    }

    /// The periodic box.
    pub fn boundary(&self) -> &Periodic<D> {
        &self.boundary
    }

    /// The positions, in the box.
    pub fn positions(&self) -> &[Vect<D>] {
        &self.positions
    }

    /// Largest displacement along each axis of a trial move.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// One sweep: `n` trial moves of a particle chosen at random, each coordinate displaced
    /// uniformly in `[-step, step]`, accepted when the particle then overlaps no other (no
    /// minimum-image distance below `sigma`; touching is allowed). Returns the moves accepted.
    pub fn sweep(&mut self) -> u64 {
        let n = self.positions.len();
        let mut accepted = 0;
        for _ in 0..n {
            let i = self.rng.gen_range(0..n);
            let step = self.step;
            let d = Vect::<D>::from_fn(|_| step * (2.0 * self.rng.r#gen::<f64>() - 1.0));
            let mut trial = self.positions[i] + d;
            self.boundary.wrap(&mut trial);
            if !self.overlaps(i, trial) {
                self.positions[i] = trial;
                let to = self.cells.cell_of::<D>(trial);
                self.cells.relocate(i, to);
                accepted += 1;
            }
        }
        accepted
    }

    /// Whether particle `i` at `r` would overlap another.
    fn overlaps(&self, i: usize, r: Vect<D>) -> bool {
        let s2 = self.sigma * self.sigma;
        self.cells.any_near::<D>(r, |j| {
            let j = j as usize;
            j != i && {
                let (d, _) = self.boundary.minimum_image(r - self.positions[j]);
                d.length_squared() < s2
            }
        })
    }

    /// Scale the step towards [`TARGET_ACCEPTANCE`] after a sweep that accepted `acceptance`
    /// of its moves: by the square root of the ratio (at most a factor 2 either way), so
    /// that the noise of one sweep's acceptance moves the step little. A non-finite
    /// `acceptance` leaves the step as it is.
    pub fn tune(&mut self, acceptance: f64) {
        if !acceptance.is_finite() {
            return;
        }
        let ratio = (acceptance / TARGET_ACCEPTANCE).clamp(0.25, 4.0);
        // above half the box a move is a random placement; below 1e-9 sigma it is none
        let largest = 0.5 * self.boundary.lengths().min_element();
        self.step = (self.step * ratio.sqrt()).clamp(1e-9 * self.sigma, largest);
    }

    /// The smallest minimum-image distance between two particles, by the brute-force loop
    /// over all pairs (independent of the cells the moves use): at least `sigma` in every
    /// configuration of a run.
    pub fn closest_distance(&self) -> f64 {
        let mut closest2 = f64::INFINITY;
        for (i, &ri) in self.positions.iter().enumerate() {
            for &rj in &self.positions[i + 1..] {
                let (d, _) = self.boundary.minimum_image(ri - rj);
                closest2 = closest2.min(d.length_squared());
            }
        }
        closest2.sqrt()
    }
}

/// What [`hard_sphere_rdf`] measured: `g(r)` per bin with block-averaged error bars, the
/// block means the errors came from, and the state of the Monte Carlo.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HardSphereRdf {
    /// 2 (disks) or 3 (spheres).
    pub dim: usize,
    /// The run.
    pub spec: HardSphereSpec,
    /// Side of the periodic box.
    pub box_length: f64,
    /// Bin width.
    pub dq: f64,
    /// Bin centres `(k + 1/2) dq`; bin `k` covers `[k dq, (k + 1) dq)`.
    pub r: Vec<f64>,
    /// `g` in each bin with its standard error from [`HardSphereSpec::blocks`] blocks.
    pub g: Vec<Estimate>,
    /// `g` in each bin averaged over each block of samples, `block_g[b][k]` (the complete
    /// blocks [`Self::g`]'s errors come from): what [`Self::contact`] takes its error from,
    /// with the correlations between bins.
    pub block_g: Vec<Vec<f64>>,
    /// Samples of `g(r)` taken.
    pub samples: usize,
    /// Fraction of the production moves accepted.
    pub acceptance: f64,
    /// The step size, tuned during equilibration and fixed in production.
    pub step: f64,
    /// Smallest pair distance in the final configuration (at least `sigma`).
    pub closest: f64,
}

/// `g(sigma+)` extrapolated from the bins next to contact ([`HardSphereRdf::contact`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactFit {
    /// Intercept of the fit at `r = sigma`, with the standard error of that intercept over
    /// the blocks (the bins' errors and their correlations).
    pub value: Estimate,
    /// Slope `dg/dr` of the fit.
    pub slope: f64,
    /// Bins in the fit.
    pub bins: usize,
    /// The error the bins' standard errors give if the bins were independent (the textbook
    /// weighted least-squares error), for comparison with [`Self::value`]'s.
    pub uncorrelated_stderr: f64,
}

impl HardSphereRdf {
    /// Extrapolate `g` to contact, `r -> sigma+`: a straight line `g = a + b (r - sigma)`
    /// fitted by least squares to the bins inside `[sigma, sigma + width]` (every bin whose
    /// lower edge is at or above `sigma` and upper edge at or below `sigma + width`; at least
    /// two), each weighted by the inverse square of its standard error (equally when a bin
    /// has none).
    ///
    /// The intercept is a fixed linear combination of the bins' `g`; its standard error is
    /// that combination's scatter over the blocks ([`Self::block_g`]), so it includes the
    /// correlations between neighbouring bins ([`ContactFit::uncorrelated_stderr`] leaves
    /// them out).
    ///
    /// `g` is convex at contact, so a straight line underestimates `g(sigma+)` by an amount
    /// that grows as `width^2`: at phi 0.3 in 3D, six bins of `0.01 sigma` (width
    /// `0.06 sigma`) read 0.1 % under the narrowest fits, five bins of `0.02 sigma` (width
    /// `0.1 sigma`) 0.8 % under. Compare with [`carnahan_starling_contact`] (3D) or
    /// [`henderson_contact`] (2D).
    ///
    /// Refuses a `width` that is not positive or holds fewer than two bins, and a result
    /// whose `g` or `block_g` rows do not have one value per bin of `r` (read from a file).
    pub fn contact(&self, width: f64) -> Result<ContactFit> {
        positive("width", width)?;
        self.check_lengths()?;
        let bins = self.contact_bins(width);
        if bins.len() < 2 {
            return Err(invalid(
                "width",
                format!("{width} (bin width {})", self.dq),
                "must span at least 2 whole bins above sigma",
            ));
        }
        let weights = self.fit_weights(&bins);
        let c = intercept_coefficients(&self.fit_x(&bins), &weights);
        let combine =
            |g: &dyn Fn(usize) -> f64| bins.iter().zip(&c).map(|(&k, ck)| ck * g(k)).sum();
        let mean: f64 = combine(&|k| self.g[k].mean);
        let per_block: Vec<f64> = self.block_g.iter().map(|b| combine(&|k| b[k])).collect();
        let uncorrelated = bins
            .iter()
            .zip(&c)
            .map(|(&k, ck)| (ck * self.g[k].stderr.unwrap_or(0.0)).powi(2))
            .sum::<f64>()
            .sqrt();
        Ok(ContactFit {
            value: Estimate {
                mean,
                stderr: standard_error(&per_block),
                blocks: per_block.len(),
            },
            slope: self.fit_slope(&bins, &weights),
            bins: bins.len(),
            uncorrelated_stderr: uncorrelated,
        })
    }

    /// One `g` and one value per block row for each bin.
    fn check_lengths(&self) -> Result<()> {
        let expected = self.r.len();
        let rows = std::iter::once(("g", self.g.len()))
            .chain(self.block_g.iter().map(|b| ("block_g", b.len())));
        for (name, found) in rows {
            if found != expected {
                return Err(DpdError::LengthMismatch {
                    name,
                    found,
                    expected,
                });
            }
        }
        Ok(())
    }

    /// The bins wholly inside `[sigma, sigma + width]`.
    fn contact_bins(&self, width: f64) -> Vec<usize> {
        let sigma = self.spec.sigma;
        // bin edges are k dq in floating point: a relative hair of tolerance keeps the bin
        // that starts at sigma = k dq
        let eps = 1e-9 * self.dq;
        (0..self.r.len())
            .filter(|&k| {
                let (lo, hi) = (k as f64 * self.dq, (k + 1) as f64 * self.dq);
                lo >= sigma - eps && hi <= sigma + width + eps
            })
            .collect()
    }

    /// Distances of the bins' centres from contact.
    fn fit_x(&self, bins: &[usize]) -> Vec<f64> {
        bins.iter().map(|&k| self.r[k] - self.spec.sigma).collect()
    }

    /// Inverse-variance weights, or equal weights when a bin has no positive error bar.
    fn fit_weights(&self, bins: &[usize]) -> Vec<f64> {
        let inverse: Option<Vec<f64>> = bins
            .iter()
            .map(|&k| match self.g[k].stderr {
                Some(se) if se > 0.0 && se.is_finite() => Some(1.0 / (se * se)),
                _ => None,
            })
            .collect();
        inverse.unwrap_or_else(|| vec![1.0; bins.len()])
    }

    fn fit_slope(&self, bins: &[usize], w: &[f64]) -> f64 {
        let x = self.fit_x(bins);
        let y: Vec<f64> = bins.iter().map(|&k| self.g[k].mean).collect();
        let s = Sums::new(&x, w);
        let sy: f64 = w.iter().zip(&y).map(|(w, y)| w * y).sum();
        let sxy: f64 = w.iter().zip(&x).zip(&y).map(|((w, x), y)| w * x * y).sum();
        (s.s * sxy - s.sx * sy) / s.det()
    }
}

/// The weighted sums of a straight-line fit.
struct Sums {
    s: f64,
    sx: f64,
    sxx: f64,
}

impl Sums {
    fn new(x: &[f64], w: &[f64]) -> Self {
        Self {
            s: w.iter().sum(),
            sx: w.iter().zip(x).map(|(w, x)| w * x).sum(),
            sxx: w.iter().zip(x).map(|(w, x)| w * x * x).sum(),
        }
    }

    fn det(&self) -> f64 {
        self.s * self.sxx - self.sx * self.sx
    }
}

/// The coefficients `c_k` of the weighted least-squares intercept `a = sum_k c_k y_k` at
/// `x = 0`: `c_k = w_k (S_xx - S_x x_k) / (S S_xx - S_x^2)`.
fn intercept_coefficients(x: &[f64], w: &[f64]) -> Vec<f64> {
    let s = Sums::new(x, w);
    let det = s.det();
    w.iter()
        .zip(x)
        .map(|(w, x)| w * (s.sxx - s.sx * x) / det)
        .collect()
}

/// Standard error of the mean of independent values (`None` with fewer than 2).
fn standard_error(v: &[f64]) -> Option<f64> {
    let n = v.len();
    if n < 2 {
        return None;
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    Some((var / n as f64).sqrt())
}

/// Each bin's mean over each of `blocks` equal blocks of its samples, `[block][bin]`, the
/// blocks of [`crate::observe::BlockAverage::estimate`] (a trailing remainder dropped).
fn block_means<D: Dim>(rdf: &RadialDistribution<D>, blocks: usize) -> Vec<Vec<f64>> {
    let n = rdf.samples();
    let b = blocks.min(n);
    if b == 0 {
        return Vec::new();
    }
    let len = n / b;
    (0..b)
        .map(|block| {
            rdf.bins()
                .iter()
                .map(|bin| {
                    let s = &bin.samples()[block * len..(block + 1) * len];
                    s.iter().sum::<f64>() / len as f64
                })
                .collect()
        })
        .collect()
}

/// The radial distribution of hard disks (`D2`) or hard spheres (`D3`) by Metropolis Monte
/// Carlo, the reference for the body-body `g(r)` of colloid suspensions.
///
/// Method: `spec.n` particles of diameter `spec.sigma` start on the first sites of the
/// smallest square / simple-cubic lattice that holds them, in the periodic square or cube of
/// fraction `spec.phi` ([`Periodic::cube`], distances by [`Boundary::minimum_image`]). A
/// sweep is `n` trial displacements of random particles, uniform in `[-step, step]` per axis,
/// accepted when they create no overlap (a cell list of side `sigma` finds the candidates).
/// During `spec.equilibrate` sweeps the step is tuned towards an acceptance of
/// [`TARGET_ACCEPTANCE`] ([`HardSpheres::tune`]), then fixed, so the production chain is a
/// proper Markov chain with uniform weight on every non-overlapping configuration. Every
/// `spec.sample_every` of the `spec.sweeps` production sweeps, all pairs are histogrammed
/// into a [`RadialDistribution`] ([`RadialDistribution::sample_pairs`], normalised by
/// `N (N - 1) / V`), whose per-bin block averages give the error bars. Random numbers:
/// [`Xoshiro256PlusPlus`] from `spec.seed`, so one seed gives the same bits every time.
///
/// Analytic anchors at contact: Carnahan-Starling in 3D,
/// `g(sigma+) = (1 - phi/2) / (1 - phi)^3` (Carnahan & Starling, J. Chem. Phys. 51, 635,
/// 1969), and Henderson in 2D, `g(sigma+) = (1 - 7 phi/16) / (1 - phi)^2` (Henderson,
/// Mol. Phys. 30, 971, 1975); see [`HardSphereRdf::contact`].
///
/// Cost: about `n (sweeps + equilibrate)` moves of a few neighbours each, plus one pair
/// histogram per sample; 2,000 spheres for 10^4 sweeps take seconds in a release build.
/// Refuses a bad spec naming the parameter ([`HardSphereSpec::validate`]).
///
/// ```
/// use dpd_core::geometry::D2;
/// use dpd_core::study::hard_spheres::{hard_sphere_rdf, HardSphereSpec};
///
/// let spec = HardSphereSpec {
///     n: 64,
///     phi: 0.2,
///     sweeps: 100,
///     equilibrate: 50,
///     sample_every: 5,
///     dq: 0.05,
///     q_max: 2.0,
///     blocks: 4,
///     ..HardSphereSpec::default()
/// };
/// let rdf = hard_sphere_rdf::<D2>(&spec)?;
/// assert!(rdf.closest >= 1.0); // never an overlap
/// assert!(rdf.g[..20].iter().all(|g| g.mean == 0.0)); // r < sigma: no pairs
/// assert!(rdf.contact(0.2)?.value.mean > 1.0); // disks pile up at contact
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn hard_sphere_rdf<D: Dim>(spec: &HardSphereSpec) -> Result<HardSphereRdf> {
    let mut mc = HardSpheres::<D>::new(spec)?;
    let n = spec.n as f64;
    for _ in 0..spec.equilibrate {
        let accepted = mc.sweep();
        mc.tune(accepted as f64 / n);
    }
    let mut rdf = RadialDistribution::new(mc.boundary(), spec.dq, spec.q_max)?;
    let mut accepted = 0u64;
    for sweep in 1..=spec.sweeps {
        accepted += mc.sweep();
        if sweep % spec.sample_every == 0 {
            rdf.sample_pairs(mc.boundary(), mc.positions())?;
        }
    }
    Ok(HardSphereRdf {
        dim: D::D,
        spec: *spec,
        box_length: mc.boundary().lengths().get(0),
        dq: rdf.dq(),
        r: rdf.centres(),
        g: rdf.estimates(spec.blocks),
        block_g: block_means(&rdf, spec.blocks),
        samples: rdf.samples(),
        acceptance: accepted as f64 / (n * spec.sweeps as f64),
        step: mc.step(),
        closest: mc.closest_distance(),
    })
}
