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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::Periodic;
    use crate::geometry::D3;
    use crate::system::gaussian;
    use glam::DVec3;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Brownian walkers with a known D, wrapped into a small box: the estimate finds D within
    /// five standard errors, and a ballistic walker gives `3 v^2 tau / (4 n)` exactly.
    #[test]
    fn brownian_walkers_give_their_diffusion_coefficient() {
        let boundary = Periodic::<D3>::cube(5.0).unwrap();
        let (d_true, dt): (f64, f64) = (0.04, 0.1);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut x = [DVec3::splat(2.5); 8];
        let mut all = CentreDiffusion::<D3>::all_axes(1, 40).unwrap();
        let mut across = CentreDiffusion::<D3>::across_flow(1, 40).unwrap();
        for step in 0..40_001u64 {
            for c in x.iter_mut() {
                let jump = DVec3::new(gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng));
                *c = (*c + jump * (2.0 * d_true * dt).sqrt()).rem_euclid(DVec3::splat(5.0));
            }
            all.record(step as f64 * dt, &x, &boundary);
            across.record(step as f64 * dt, &x, &boundary);
        }
        assert_eq!(all.samples().len(), 1000);
        for est in [all.diffusion(20), across.diffusion(20)] {
            let se = est.stderr.unwrap();
            assert!((est.mean - d_true).abs() < 5.0 * se, "{est:?}");
            assert!(se < 0.1 * d_true, "{est:?}");
        }
        // ballistic: x = v t along y, window 4 samples of dt
        let mut ballistic = CentreDiffusion::<D3>::new(1, 4, &[1]).unwrap();
        let v = 0.3;
        for step in 0..5u64 {
            let t = step as f64 * dt;
            ballistic.record(t, &[DVec3::new(1.0, 1.0 + v * t, 1.0)], &boundary);
        }
        let tau = 4.0 * dt;
        let expected = 3.0 * v * v * tau / 4.0;
        assert!((ballistic.samples()[0] - expected).abs() < 1e-12 * expected);
    }

    #[test]
    fn bad_settings_are_named() {
        for (i, w, a) in [
            (0, 4, vec![0]),
            (1, 3, vec![0]),
            (1, 0, vec![0]),
            (1, 4, vec![3]),
        ] {
            assert!(CentreDiffusion::<D3>::new(i, w, &a).is_err());
        }
        assert!(CentreDiffusion::<D3>::new(1, 4, &[1, 1]).is_err());
        assert!(CentreDiffusion::<D3>::new(1, 4, &[]).is_err());
    }
}
