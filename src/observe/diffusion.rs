//! The self-diffusion coefficient of bodies from the mean-squared displacement of their
//! centres: what the Peclet number of a sheared suspension needs.

use super::block::{BlockAverage, Estimate};
use crate::boundary::Boundary;
use crate::error::Result;
use crate::error::invalid;
use crate::geometry::{Dim, Vect, Vector};
use crate::simulation::Snapshot;

/// An observer of the bodies' diffusion: every `interval` steps it follows each body's centre
/// (unwrapped through the boundary's minimum image, so the increments between samples must
/// stay below half the box), and over consecutive windows of `window` samples it estimates
///
/// `D = [MSD(tau) - MSD(tau / 2)] / (2 n_axes tau / 2)`,
///
/// the slope of the mean-squared displacement between half the window and the whole of it,
/// over the chosen axes, averaged over the bodies. The difference removes the ballistic start
/// of the MSD (a constant offset `-2 n D tau_v` once `tau / 2` exceeds the velocity relaxation
/// time), so a window of a few tens of relaxation times suffices. Each window gives one
/// sample of `D`; [`CentreDiffusion::diffusion`] averages them with block errors.
///
/// Under Lees-Edwards shear use the axes across the flow (`[1]` in 2D, `[1, 2]` in 3D): the
/// gradient and vorticity directions are not advected. The coefficient is that of the
/// periodic box it was measured in (Hasimoto's finite-size correction is not applied).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct CentreDiffusion<D: Dim> {
    pub(crate) interval: u64,
    pub(crate) window: u64,
    pub(crate) axes: Vec<usize>,
    /// Centres at the last sample (inside the box).
    pub(crate) last: Vec<Vect<D>>,
    /// Displacement of every centre since its window started.
    pub(crate) moved: Vec<Vect<D>>,
    /// The displacements at the window's middle.
    pub(crate) half: Vec<Vect<D>>,
    /// Samples taken in the current window.
    pub(crate) in_window: u64,
    /// Times of the window's start and middle.
    pub(crate) t_start: f64,
    pub(crate) t_half: f64,
    /// One `D` per complete window.
    pub(crate) series: BlockAverage,
}

impl<D: Dim> CentreDiffusion<D> {
    /// Follow the centres every `interval` steps over windows of `window` samples (even,
    /// `>= 2`), along `axes` (distinct, each `< D::D`). Errors name the parameter.
    pub fn new(interval: u64, window: u64, axes: &[usize]) -> Result<Self> {
        let bad = |name: &'static str, value: String, reason: &'static str| {
            Err(invalid(name, value, reason))
        };
        if interval == 0 {
            return bad("interval", "0".into(), "must be at least 1");
        }
        if window < 2 || window % 2 == 1 {
            return bad("window", window.to_string(), "must be even and at least 2");
        }
        let distinct = axes.iter().enumerate().all(|(i, a)| !axes[..i].contains(a));
        if axes.is_empty() || !distinct || axes.iter().any(|&a| a >= D::D) {
            return bad(
                "axes",
                format!("{axes:?}"),
                "must be distinct axes of the dimension, at least one",
            );
        }
        Ok(Self {
            interval,
            window,
            axes: axes.to_vec(),
            last: Vec::new(),
            moved: Vec::new(),
            half: Vec::new(),
            in_window: 0,
            t_start: 0.0,
            t_half: 0.0,
            series: BlockAverage::new(),
        })
    }

    /// Every axis of the dimension.
    pub fn all_axes(interval: u64, window: u64) -> Result<Self> {
        Self::new(interval, window, &(0..D::D).collect::<Vec<_>>())
    }

    /// The axes across a Lees-Edwards flow along x (all but x).
    pub fn across_flow(interval: u64, window: u64) -> Result<Self> {
        Self::new(interval, window, &(1..D::D).collect::<Vec<_>>())
    }

    /// The windows' estimates of `D` so far.
    pub fn samples(&self) -> &[f64] {
        self.series.samples()
    }

    /// `D` with its standard error from `blocks` blocks of windows.
    pub fn diffusion(&self, blocks: usize) -> Estimate {
        self.series.estimate(blocks)
    }

    fn squared(&self, v: Vect<D>) -> f64 {
        self.axes.iter().map(|&a| v.get(a) * v.get(a)).sum()
    }

    fn mean_squared(&self, d: &[Vect<D>]) -> f64 {
        d.iter().map(|&v| self.squared(v)).sum::<f64>() / d.len() as f64
    }
}

crate::sampler_operation!(
    CentreDiffusion<D>,
    "diffusion",
    |d| d.interval,
    reads_no_virial
);

impl<D: Dim> CentreDiffusion<D> {
    /// Take a sample of the bodies' centres in `s`.
    pub fn observe(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        let centres: Vec<Vect<D>> = s.bodies.iter().map(|b| b.centre).collect();
        self.record(s.time, &centres, s.boundary);
        Ok(())
    }

    /// Take a sample of `centres` (inside `boundary`) at `time`: the sampling step of
    /// [`CentreDiffusion::observe`], for centres from anywhere.
    pub fn record(&mut self, time: f64, centres: &[Vect<D>], boundary: &impl Boundary<D>) {
        if centres.is_empty() {
            return;
        }
        if self.last.len() != centres.len() {
            // the first sample (or the bodies changed): a window starts here
            self.last = centres.to_vec();
            self.moved = vec![Vect::<D>::ZERO; centres.len()];
            self.in_window = 0;
            self.t_start = time;
            return;
        }
        for ((last, moved), &c) in self.last.iter_mut().zip(&mut self.moved).zip(centres) {
            *moved += boundary.minimum_image(c - *last).0;
            *last = c;
        }
        self.in_window += 1;
        if self.in_window == self.window / 2 {
            self.half.clone_from(&self.moved);
            self.t_half = time;
        }
        if self.in_window == self.window {
            let dt = time - self.t_half;
            let d = (self.mean_squared(&self.moved) - self.mean_squared(&self.half))
                / (2.0 * self.axes.len() as f64 * dt);
            self.series.push(d);
            self.moved.iter_mut().for_each(|m| *m = Vect::<D>::ZERO);
            self.in_window = 0;
            self.t_start = time;
        }
    }
}
