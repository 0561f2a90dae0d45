//! Equilibrium and oscillatory estimators of the shear viscosity, to check the Lees-Edwards
//! value `eta = -<P_xy> / rate` two independent ways.
//!
//! - [`StressAutocorrelation`]: the Green-Kubo integral of the shear-stress autocorrelation
//!   in an unsheared box, `eta = V / kBT int_0^inf <P_xy(0) P_xy(t)> dt` (Green 1954, Kubo
//!   1957; Allen and Tildesley, *Computer Simulation of Liquids*, 2nd ed., eq. 2.119), averaged
//!   over the off-diagonal components or over the whole traceless symmetric stress (Daivis and
//!   Evans, J. Chem. Phys. 100, 541 (1994)), with the error from the scatter of block
//!   integrals.
//! - [`OscillatoryShear`]: the storage and loss moduli `G'`, `G''` under the strain
//!   `gamma(t) = gamma_0 sin(omega t)` of [`crate::boundary::ShearProtocol::Oscillatory`],
//!   from a least-squares fit of the shear stress `sigma_xy = -P_xy` to
//!   `c + gamma_0 (G' sin(omega t) + G'' cos(omega t))` over whole periods; a Newtonian fluid
//!   has `G'' / omega = eta` and `G' = 0`. The box average of the stress is `eta` times the
//!   imposed rate at any frequency (the departure of the flow from the linear profile is
//!   periodic in `y`, so its mean gradient vanishes), so a small box serves.

use super::block::{BlockAverage, Estimate};
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::Dim;
use std::marker::PhantomData;

/// Which parts of the stress tensor [`StressAutocorrelation`] correlates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StressComponents {
    /// The off-diagonal components (`xy` in 2D; `xy`, `xz`, `yz` in 3D), averaged.
    OffDiagonal,
    /// The traceless symmetric part `P_ab - delta_ab tr(P) / d`, whose full contraction has
    /// `(d - 1)(d + 2)` times the autocorrelation of one off-diagonal component in an
    /// isotropic fluid (4 in 2D, 10 in 3D; Daivis and Evans 1994): more independent signal
    /// from the same run. The default.
    #[default]
    Traceless,
}

/// Most lags [`StressAutocorrelation`] keeps.
pub const MAX_LAGS: usize = 1_000_000;

/// The shear-stress autocorrelation of an equilibrium run and its Green-Kubo integral
/// (module docs), sampled every `interval` time units from the pressure tensor of each
/// measured step ([`crate::observe::pressure_tensor`]).
///
/// The samples are cut into blocks of `block_samples`; each product `x(i) x(i - k)` belongs
/// to the block of sample `i`. Each block gives its own autocorrelation and integral, and the
/// error of the viscosity is the standard error of the block integrals (which are nearly
/// independent once a block is much longer than the lag window).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "", try_from = "AutocorrelationData<D>")]
pub struct StressAutocorrelation<D: Dim> {
    pub(crate) interval: f64,
    pub(crate) max_lag: usize,
    pub(crate) block_samples: usize,
    pub(crate) components: StressComponents,
    pub(crate) volume: f64,
    /// Components per sample (the last `max_lag + 1` samples, a ring).
    pub(crate) width: usize,
    pub(crate) history: Vec<f64>,
    pub(crate) samples: usize,
    /// Sums of products per lag in the current block, and their counts.
    pub(crate) current: Vec<f64>,
    pub(crate) current_counts: Vec<u64>,
    /// The autocorrelation (per lag, normalised per component) of each finished block.
    pub(crate) blocks: Vec<Vec<f64>>,
    _dim: PhantomData<D>,
}

/// A [`StressAutocorrelation`] as read from a checkpoint, checked before use: its settings
/// must be valid and every array of the length they imply.
#[derive(serde::Deserialize)]
#[serde(bound = "")]
struct AutocorrelationData<D: Dim> {
    interval: f64,
    max_lag: usize,
    block_samples: usize,
    components: StressComponents,
    volume: f64,
    width: usize,
    history: Vec<f64>,
    samples: usize,
    current: Vec<f64>,
    current_counts: Vec<u64>,
    blocks: Vec<Vec<f64>>,
    #[serde(default)]
    _dim: PhantomData<D>,
}

impl<D: Dim> TryFrom<AutocorrelationData<D>> for StressAutocorrelation<D> {
    type Error = DpdError;
    fn try_from(d: AutocorrelationData<D>) -> Result<Self> {
        let mut s = Self::with_volume(
            d.volume,
            d.interval,
            d.max_lag,
            d.block_samples,
            d.components,
        )?;
        let lags = d.max_lag + 1;
        if d.width != s.width
            || d.history.len() != s.history.len()
            || d.current.len() != lags
            || d.current_counts.len() != lags
            || d.blocks.iter().any(|b| b.len() != lags)
        {
            return Err(invalid(
                "stress autocorrelation",
                format!("{} lags", lags),
                "its history, block in progress and finished blocks must have the lengths its settings imply",
            ));
        }
        s.history = d.history;
        s.samples = d.samples;
        s.current = d.current;
        s.current_counts = d.current_counts;
        s.blocks = d.blocks;
        Ok(s)
    }
}

impl<D: Dim> StressAutocorrelation<D> {
    /// An autocorrelation of the stress in `boundary` (its volume enters the Green-Kubo
    /// integral), sampled every `interval` time units (finite, `> 0`), over lags `0 ..=
    /// max_lag` samples (`1 ..= MAX_LAGS`), in blocks of `block_samples` samples (at least
    /// `max_lag + 1`; ten times that or more for nearly independent blocks).
    pub fn new<B: Boundary<D>>(
        boundary: &B,
        interval: f64,
        max_lag: usize,
        block_samples: usize,
        components: StressComponents,
    ) -> Result<Self> {
        Self::with_volume(
            boundary.volume(),
            interval,
            max_lag,
            block_samples,
            components,
        )
    }

    /// [`Self::new`] for a box of volume `volume` (finite, `> 0`).
    pub(crate) fn with_volume(
        volume: f64,
        interval: f64,
        max_lag: usize,
        block_samples: usize,
        components: StressComponents,
    ) -> Result<Self> {
        positive("volume", volume)?;
        positive("interval", interval)?;
        if !(1..=MAX_LAGS).contains(&max_lag) {
            return Err(invalid(
                "max_lag",
                max_lag.to_string(),
                "must be between 1 and MAX_LAGS (10^6) samples",
            ));
        }
        if block_samples <= max_lag {
            return Err(invalid(
                "block_samples",
                block_samples.to_string(),
                "a block must be longer than the lag window (max_lag + 1 samples)",
            ));
        }
        let width = match components {
            StressComponents::OffDiagonal => D::D * (D::D - 1) / 2,
            StressComponents::Traceless => D::D * D::D,
        };
        Ok(Self {
            interval,
            max_lag,
            block_samples,
            components,
            volume,
            width,
            history: vec![0.0; width * (max_lag + 1)],
            samples: 0,
            current: vec![0.0; max_lag + 1],
            current_counts: vec![0; max_lag + 1],
            blocks: Vec::new(),
            _dim: PhantomData,
        })
    }

    /// The components of a sample (the tensor is indexed by axis pairs, hence the index
    /// loops).
    #[allow(clippy::needless_range_loop)]
    fn components_of(&self, p: &[[f64; 3]; 3], out: &mut [f64]) {
        let d = D::D;
        match self.components {
            StressComponents::OffDiagonal => {
                let mut k = 0;
                for a in 0..d {
                    for b in a + 1..d {
                        // the symmetric part: the virial of pair forces is symmetric, a body's
                        // tether virial need not be exactly
                        out[k] = 0.5 * (p[a][b] + p[b][a]);
                        k += 1;
                    }
                }
            }
            StressComponents::Traceless => {
                let trace = (0..d).map(|a| p[a][a]).sum::<f64>() / d as f64;
                for a in 0..d {
                    for b in 0..d {
                        let sym = 0.5 * (p[a][b] + p[b][a]);
                        out[a * d + b] = if a == b { sym - trace } else { sym };
                    }
                }
            }
        }
    }

    /// The factor that turns the contraction of two samples into the autocorrelation of one
    /// off-diagonal component.
    fn normaliser(&self) -> f64 {
        let d = D::D as f64;
        match self.components {
            StressComponents::OffDiagonal => self.width as f64,
            StressComponents::Traceless => (d - 1.0) * (d + 2.0),
        }
    }

    /// Add the pressure tensor of one measured step. Non-finite entries are refused (a run
    /// going unstable), leaving the series as it was.
    pub fn push(&mut self, pressure_tensor: &[[f64; 3]; 3]) -> Result<()> {
        if let Some(x) = pressure_tensor.iter().flatten().find(|x| !x.is_finite()) {
            return Err(invalid(
                "pressure tensor",
                x.to_string(),
                "every entry must be finite",
            ));
        }
        let (w, lags) = (self.width, self.max_lag + 1);
        let slot = self.samples % lags;
        let mut x = [0.0; 9];
        self.components_of(pressure_tensor, &mut x[..w]);
        self.history[slot * w..(slot + 1) * w].copy_from_slice(&x[..w]);
        let reach = self.samples.min(self.max_lag);
        for k in 0..=reach {
            let past = (slot + lags - k) % lags;
            let y = &self.history[past * w..(past + 1) * w];
            self.current[k] += x[..w].iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
            self.current_counts[k] += 1;
        }
        self.samples += 1;
        if self.samples.is_multiple_of(self.block_samples) {
            let norm = self.normaliser();
            let acf = self
                .current
                .iter()
                .zip(&self.current_counts)
                .map(|(&s, &n)| if n > 0 { s / (n as f64 * norm) } else { 0.0 })
                .collect();
            self.blocks.push(acf);
            self.current.iter_mut().for_each(|s| *s = 0.0);
            self.current_counts.iter_mut().for_each(|n| *n = 0);
        }
        Ok(())
    }

    /// Samples pushed.
    pub fn len(&self) -> usize {
        self.samples
    }

    /// True before the first sample.
    pub fn is_empty(&self) -> bool {
        self.samples == 0
    }

    /// Finished blocks.
    pub fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// Time between samples.
    pub fn interval(&self) -> f64 {
        self.interval
    }

    /// The longest lag, in time: `max_lag * interval`.
    pub fn max_lag_time(&self) -> f64 {
        self.max_lag as f64 * self.interval
    }

    /// The autocorrelation `C(t) = <P_xy(0) P_xy(t)>` per lag, averaged over the finished
    /// blocks, as `(t, C(t))`; empty before the first block ends.
    pub fn autocorrelation(&self) -> Vec<(f64, f64)> {
        if self.blocks.is_empty() {
            return Vec::new();
        }
        let nb = self.blocks.len() as f64;
        (0..=self.max_lag)
            .map(|k| {
                let c = self.blocks.iter().map(|b| b[k]).sum::<f64>() / nb;
                (k as f64 * self.interval, c)
            })
            .collect()
    }

    /// The Green-Kubo viscosity `V / kBT int_0^t_cut C(t) dt` (trapezoid rule over the
    /// samples) at temperature `kbt` (finite, `> 0`; the thermostat's), with its standard
    /// error from the finished blocks (`None` with fewer than 2). `t_cut` (finite, `>= 0`, at
    /// most [`Self::max_lag_time`]) should lie on the plateau of [`Self::running_integral`]:
    /// past the decay of `C`, before its noise dominates.
    pub fn viscosity(&self, kbt: f64, t_cut: f64) -> Result<Estimate> {
        positive("kbt", kbt)?;
        crate::error::non_negative("t_cut", t_cut)?;
        if t_cut > self.max_lag_time() * (1.0 + 1e-12) {
            return Err(invalid(
                "t_cut",
                t_cut.to_string(),
                "beyond the longest lag kept (max_lag * interval)",
            ));
        }
        let k_cut = ((t_cut / self.interval).round() as usize).min(self.max_lag);
        let scale = self.volume / kbt * self.interval;
        let mut per_block = BlockAverage::new();
        for b in &self.blocks {
            per_block.push(scale * trapezoid(&b[..=k_cut]));
        }
        Ok(per_block.estimate(self.blocks.len()))
    }

    /// [`Self::viscosity`] at every lag: `(t_cut, eta(t_cut))` for `t_cut = 0, interval, ...,
    /// max_lag_time`, to find the plateau.
    pub fn running_integral(&self, kbt: f64) -> Result<Vec<(f64, Estimate)>> {
        positive("kbt", kbt)?;
        let scale = self.volume / kbt * self.interval;
        let mut running: Vec<f64> = vec![0.0; self.blocks.len()];
        let mut out = Vec::with_capacity(self.max_lag + 1);
        for k in 0..=self.max_lag {
            let mut series = BlockAverage::new();
            for (r, b) in running.iter_mut().zip(&self.blocks) {
                if k > 0 {
                    *r += 0.5 * (b[k - 1] + b[k]);
                }
                series.push(scale * *r);
            }
            out.push((k as f64 * self.interval, series.estimate(self.blocks.len())));
        }
        Ok(out)
    }
}

/// `sum` of the trapezoid rule with unit spacing over `y`.
fn trapezoid(y: &[f64]) -> f64 {
    match y.len() {
        0 | 1 => 0.0,
        n => y.iter().sum::<f64>() - 0.5 * (y[0] + y[n - 1]),
    }
}

/// Storage and loss moduli from an oscillatory shear run (module docs): the shear stress
/// `sigma = -P_xy` fitted by least squares to `c + gamma_0 (G' sin(omega t) + G'' cos(omega
/// t))`, block by block, each block a whole number of periods from the first sample.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct OscillatoryShear {
    pub(crate) strain_amplitude: f64,
    pub(crate) angular_frequency: f64,
    pub(crate) periods_per_block: u32,
    pub(crate) start: Option<f64>,
    pub(crate) block: u64,
    /// Normal equations of the current block: sums of `f_i f_j` and `f_i sigma` over the
    /// basis `(1, sin, cos)`.
    pub(crate) normal: [[f64; 3]; 3],
    pub(crate) rhs: [f64; 3],
    pub(crate) storage: BlockAverage,
    pub(crate) loss: BlockAverage,
}

impl OscillatoryShear {
    /// A fit for strain amplitude `strain_amplitude` (finite, `!= 0`) and angular frequency
    /// `angular_frequency` (finite, `> 0`), as in the boundary's
    /// [`crate::boundary::ShearProtocol::Oscillatory`], with blocks of `periods_per_block`
    /// (`>= 1`) whole periods.
    pub fn new(
        strain_amplitude: f64,
        angular_frequency: f64,
        periods_per_block: u32,
    ) -> Result<Self> {
        if !(strain_amplitude.is_finite() && strain_amplitude != 0.0) {
            return Err(invalid(
                "strain_amplitude",
                strain_amplitude.to_string(),
                "must be finite and non-zero",
            ));
        }
        positive("angular_frequency", angular_frequency)?;
        if periods_per_block == 0 {
            return Err(invalid(
                "periods_per_block",
                "0",
                "a block needs at least one whole period",
            ));
        }
        Ok(Self {
            strain_amplitude,
            angular_frequency,
            periods_per_block,
            start: None,
            block: 0,
            normal: [[0.0; 3]; 3],
            rhs: [0.0; 3],
            storage: BlockAverage::new(),
            loss: BlockAverage::new(),
        })
    }

    /// Add the stress at time `t` (the boundary's clock, [`crate::boundary::LeesEdwards::time`]):
    /// `p_xy` is the `xy` entry of the pressure tensor. Times must not decrease; non-finite
    /// values are refused.
    pub fn push(&mut self, t: f64, p_xy: f64) -> Result<()> {
        crate::error::finite("time", t)?;
        crate::error::finite("p_xy", p_xy)?;
        let start = *self.start.get_or_insert(t);
        let period = std::f64::consts::TAU / self.angular_frequency;
        let block_len = period * f64::from(self.periods_per_block);
        let elapsed = t - start;
        if elapsed < 0.0 {
            return Err(invalid(
                "time",
                t.to_string(),
                "earlier than the first sample",
            ));
        }
        let block = (elapsed / block_len).floor() as u64;
        if block != self.block {
            self.close_block();
            self.block = block;
        }
        let (s, c) = (self.angular_frequency * t).sin_cos();
        let f = [1.0, s, c];
        let sigma = -p_xy;
        for i in 0..3 {
            for j in 0..3 {
                self.normal[i][j] += f[i] * f[j];
            }
            self.rhs[i] += f[i] * sigma;
        }
        Ok(())
    }

    /// Solve the current block's normal equations (if it has enough samples to) and start a
    /// new block.
    fn close_block(&mut self) {
        if let Some([_, a, b]) = solve3(self.normal, self.rhs) {
            self.storage.push(a / self.strain_amplitude);
            self.loss.push(b / self.strain_amplitude);
        }
        self.normal = [[0.0; 3]; 3];
        self.rhs = [0.0; 3];
    }

    /// Finished blocks (the one in progress is not counted).
    pub fn n_blocks(&self) -> usize {
        self.storage.len()
    }

    /// The storage modulus `G'` over the finished blocks, with its standard error.
    pub fn storage_modulus(&self) -> Estimate {
        self.storage.estimate(self.storage.len())
    }

    /// The loss modulus `G''` over the finished blocks, with its standard error.
    pub fn loss_modulus(&self) -> Estimate {
        self.loss.estimate(self.loss.len())
    }

    /// The dynamic viscosity `eta' = G'' / omega`, which is `eta` for a Newtonian fluid.
    pub fn dynamic_viscosity(&self) -> Estimate {
        let g = self.loss_modulus();
        Estimate {
            mean: g.mean / self.angular_frequency,
            stderr: g.stderr.map(|s| s / self.angular_frequency),
            blocks: g.blocks,
        }
    }
}

/// Solve the symmetric 3 x 3 system `m x = r` by Cramer's rule; `None` when it is singular
/// (fewer than three distinct sample phases).
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    let scale = m[0][0].abs().max(1e-300).powi(3);
    if !(d.is_finite() && d.abs() > 1e-12 * scale) {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut mk = m;
        for (row, &rv) in mk.iter_mut().zip(&r) {
            row[k] = rv;
        }
        *xk = det(&mk) / d;
    }
    Some(x)
}

/// The autocorrelation as an operation: the pressure tensor of every step it acts on is
/// pushed ([`StressAutocorrelation::push`]); its trigger must act every `interval / dt` steps
/// (its default acts every step: `interval = dt`). Saved in checkpoints.
impl<D: Dim> crate::simulation::Operation<D> for StressAutocorrelation<D> {
    fn trigger(&self) -> crate::simulation::Trigger {
        crate::simulation::Trigger::every(1)
    }

    fn kind(&self) -> &'static str {
        "green-kubo"
    }

    crate::whole_state!();

    fn act(&mut self, s: &crate::simulation::Snapshot<'_, D>) -> Result<crate::simulation::Flow> {
        self.push(&super::pressure_tensor(s.particles, s.boundary, s.measured))?;
        Ok(crate::simulation::Flow::Continue)
    }
}

/// The fit as an operation: `P_xy` of every step it acts on, at the box's clock
/// ([`OscillatoryShear::push`]). Saved in checkpoints.
impl<D: Dim> crate::simulation::Operation<D> for OscillatoryShear {
    fn trigger(&self) -> crate::simulation::Trigger {
        crate::simulation::Trigger::every(1)
    }

    fn kind(&self) -> &'static str {
        "oscillatory"
    }

    crate::whole_state!();

    fn act(&mut self, s: &crate::simulation::Snapshot<'_, D>) -> Result<crate::simulation::Flow> {
        let p = super::pressure_tensor(s.particles, s.boundary, s.measured);
        let t = s.boundary.lees_edwards().map_or(s.time, |b| b.time());
        self.push(t, p[0][1])?;
        Ok(crate::simulation::Flow::Continue)
    }
}
