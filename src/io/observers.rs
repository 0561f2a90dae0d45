//! State codecs of what a run accumulates beside the simulation: the observers' samples and
//! the bodies chosen at run time, so that a run killed mid-way and restarted from its
//! checkpoint reports exactly the numbers of the uninterrupted run ([`Persist`]).
//!
//! | type | kind | holds |
//! |---|---|---|
//! | `Vec<f64>` | `numbers` | the numbers |
//! | [`BlockAverage`] | `block-average` | every sample, in order (a block average's estimate depends on all of them) |
//! | [`VelocityProfile`] | `velocity-profile` | the box height and each slab's samples |
//! | [`RadialDistribution`] | `radial-distribution` | bin width, bin count, the box volume that normalises it, each bin's samples |
//! | [`RheologySampler`] | `rheology-sampler` | the interval, every series (domain, groups with their species, the pressure tensor, the pressure, the velocity profile, the bodies' temperatures) and the RDF around the bodies with its observation count |
//! | [`StressAutocorrelation`] | `stress-autocorrelation` | its settings, the ring of past samples, the sums of the block in progress and every finished block's autocorrelation |
//! | [`OscillatoryShear`] | `oscillatory-shear` | its settings, the first sample's time, the block in progress and its normal equations, the moduli of the finished blocks |
//! | [`LeakCheck`] | `leak-check` | its interval, radius and solvent species, the four counters |
//! | [`CentreDiffusion`] | `centre-diffusion` | its settings, the centres at the last sample, the displacements of the window in progress and at its middle, the window's times, every finished window's `D` |
//! | [`AnyBodies`] | `any-bodies` | which body type (none, spring, frozen), its layout version, then the section of that [`crate::bodies::Bodies`] set |
//!
//! Scratch arrays refilled at every sample (an RDF's counts, the profile's slab sums, the
//! sampler's target and centre lists) carry nothing from one sample to the next and are not
//! saved. `tests/io_observers.rs` shows that a sampler saved and restored mid-run ends with
//! the same samples, bit for bit, as one that ran through.

use super::checkpoint::{Decoder, Encoder, Persist};
use super::state::StateDim;
use crate::bodies::{Bodies, FrozenColloid, SpringColloid};
use crate::compose::AnyBodies;
use crate::error::Result;
use crate::geometry::Dim;
use crate::observe::{
    BlockAverage, CentreDiffusion, LeakCheck, OscillatoryShear, RadialDistribution,
    StressAutocorrelation, StressComponents, VelocityProfile,
};
use crate::rheology::{BodyRdf, GroupSeries, RheologySampler};
use std::borrow::Cow;
use std::marker::PhantomData;

/// A list of numbers (what a program keeps beside its observers: a momentum at the start of
/// a phase, counters as `f64`), bit for bit.
impl Persist for Vec<f64> {
    fn kind() -> Cow<'static, str> {
        "numbers".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        e.put_f64s(self);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        d.get_f64s("numbers")
    }
}

impl Persist for BlockAverage {
    fn kind() -> Cow<'static, str> {
        "block-average".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        e.put_f64s(self.samples());
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        Ok(BlockAverage::from_samples(d.get_f64s("samples")?))
    }
}

fn put_series(e: &mut Encoder, series: &[BlockAverage]) {
    e.put_len(series.len());
    for s in series {
        s.encode(e);
    }
}

fn get_series(d: &mut Decoder<'_>, what: &str) -> Result<Vec<BlockAverage>> {
    // every series takes at least its count (8 bytes)
    let n = d.get_len(8, what)?;
    (0..n).map(|_| BlockAverage::decode(d, 1)).collect()
}

impl Persist for VelocityProfile {
    fn kind() -> Cow<'static, str> {
        "velocity-profile".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        e.put_f64(self.ly);
        put_series(e, &self.bins);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let ly = d.get_f64()?;
        let bins = get_series(d, "slabs")?;
        let mut p = VelocityProfile::new(bins.len(), ly).map_err(|e| d.invalid(e))?;
        p.bins = bins;
        Ok(p)
    }
}

impl<D: Dim> Persist for RadialDistribution<D> {
    fn kind() -> Cow<'static, str> {
        "radial-distribution".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);
    fn encode(&self, e: &mut Encoder) {
        e.put_u32(D::D as u32);
        e.put_f64(self.dq);
        e.put_f64(self.volume);
        put_series(e, &self.bins);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let dim = d.get_u32()?;
        if dim as usize != D::D {
            return Err(d.malformed(format!("written for {dim} dimensions, read as {}", D::D)));
        }
        let dq = d.get_f64()?;
        let volume = d.get_f64()?;
        if !(dq.is_finite() && dq > 0.0 && volume.is_finite() && volume > 0.0) {
            return Err(d.malformed(format!(
                "bin width {dq} and volume {volume} must be finite and > 0"
            )));
        }
        let bins = get_series(d, "bins")?;
        if bins.is_empty() {
            return Err(d.malformed("a radial distribution has at least one bin"));
        }
        Ok(Self {
            dq,
            n_bins: bins.len(),
            volume,
            counts: vec![0; bins.len()],
            bins,
            _dim: PhantomData,
        })
    }
}

impl<D: Dim> Persist for RheologySampler<D> {
    fn kind() -> Cow<'static, str> {
        "rheology-sampler".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);
    fn encode(&self, e: &mut Encoder) {
        e.put_u32(D::D as u32);
        e.put_u64(self.interval);
        self.kbt.encode(e);
        e.put_len(self.groups.len());
        for g in &self.groups {
            e.put_str(&g.name);
            e.put_u16s(&g.species);
            g.kbt.encode(e);
        }
        for row in &self.tensor {
            put_series(e, row);
        }
        self.pressure.encode(e);
        e.put_bool(self.profile.is_some());
        if let Some(p) = &self.profile {
            p.encode(e);
        }
        self.body_kbt.0.encode(e);
        self.body_kbt.1.encode(e);
        e.put_bool(self.rdf.is_some());
        if let Some(r) = &self.rdf {
            e.put_u16s(&r.species);
            r.around_bodies.encode(e);
            r.among.encode(e);
            e.put_u64(r.among_every);
            e.put_u64(r.seen);
        }
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let dim = d.get_u32()?;
        if dim as usize != D::D {
            return Err(d.malformed(format!("written for {dim} dimensions, read as {}", D::D)));
        }
        let mut s = RheologySampler::<D>::new(d.get_u64()?).map_err(|e| d.invalid(e))?;
        s.kbt = BlockAverage::decode(d, 1)?;
        // a group takes at least its name's and its species' counts
        let n_groups = d.get_len(12, "groups")?;
        for _ in 0..n_groups {
            s.groups.push(GroupSeries {
                name: d.get_str()?,
                species: d.get_u16s("species")?,
                kbt: BlockAverage::decode(d, 1)?,
            });
        }
        for row in s.tensor.iter_mut() {
            let series = get_series(d, "pressure tensor row")?;
            if series.len() != 3 {
                return Err(d.malformed(format!(
                    "a pressure tensor row has {} entries, not 3",
                    series.len()
                )));
            }
            for (to, from) in row.iter_mut().zip(series) {
                *to = from;
            }
        }
        s.pressure = BlockAverage::decode(d, 1)?;
        if d.get_bool()? {
            s.profile = Some(VelocityProfile::decode(d, 1)?);
        }
        s.body_kbt = (BlockAverage::decode(d, 1)?, BlockAverage::decode(d, 1)?);
        if d.get_bool()? {
            let species = d.get_u16s("rdf species")?;
            let around_bodies = RadialDistribution::decode(d, 1)?;
            let among = RadialDistribution::decode(d, 1)?;
            let among_every = d.get_u64()?.max(1);
            let seen = d.get_u64()?;
            s.rdf = Some(BodyRdf {
                species,
                around_bodies,
                among,
                among_every,
                seen,
                targets: Vec::new(),
                centres: Vec::new(),
            });
        }
        Ok(s)
    }
}

fn get_count(d: &mut Decoder<'_>, what: &str) -> Result<usize> {
    let n = d.get_u64()?;
    usize::try_from(n).map_err(|_| d.malformed(format!("{what} {n} does not fit this machine")))
}

impl<D: Dim> Persist for StressAutocorrelation<D> {
    fn kind() -> Cow<'static, str> {
        "stress-autocorrelation".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);
    fn encode(&self, e: &mut Encoder) {
        e.put_u32(D::D as u32);
        e.put_f64(self.interval);
        e.put_u64(self.max_lag as u64);
        e.put_u64(self.block_samples as u64);
        e.put_u8(match self.components {
            StressComponents::OffDiagonal => 0,
            StressComponents::Traceless => 1,
        });
        e.put_f64(self.volume);
        e.put_f64s(&self.history);
        e.put_u64(self.samples as u64);
        e.put_f64s(&self.current);
        e.put_len(self.current_counts.len());
        for &c in &self.current_counts {
            e.put_u64(c);
        }
        e.put_len(self.blocks.len());
        for b in &self.blocks {
            e.put_f64s(b);
        }
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let dim = d.get_u32()?;
        if dim as usize != D::D {
            return Err(d.malformed(format!("written for {dim} dimensions, read as {}", D::D)));
        }
        let interval = d.get_f64()?;
        let max_lag = get_count(d, "max_lag")?;
        let block_samples = get_count(d, "block_samples")?;
        let components = match d.get_u8()? {
            0 => StressComponents::OffDiagonal,
            1 => StressComponents::Traceless,
            t => return Err(d.malformed(format!("unknown stress components {t}"))),
        };
        let volume = d.get_f64()?;
        // the ring and the block in progress follow: no allocation beyond what the file holds
        if (max_lag as u64 + 1).saturating_mul(16) > d.remaining() as u64 {
            return Err(d.malformed(format!("max_lag {max_lag} needs more bytes than are left")));
        }
        let mut s = Self::with_volume(volume, interval, max_lag, block_samples, components)
            .map_err(|e| d.invalid(e))?;
        let history = d.get_f64s("history")?;
        if history.len() != s.history.len() {
            return Err(d.malformed(format!(
                "history of {} values, expected {}",
                history.len(),
                s.history.len()
            )));
        }
        s.history = history;
        s.samples = get_count(d, "samples")?;
        let current = d.get_f64s("current block")?;
        let n = d.get_len(8, "current counts")?;
        let counts: Vec<u64> = (0..n).map(|_| d.get_u64()).collect::<Result<_>>()?;
        if current.len() != max_lag + 1 || counts.len() != max_lag + 1 {
            return Err(d.malformed("the current block has another number of lags"));
        }
        s.current = current;
        s.current_counts = counts;
        let n_blocks = d.get_len(8, "blocks")?;
        for _ in 0..n_blocks {
            let b = d.get_f64s("block")?;
            if b.len() != max_lag + 1 {
                return Err(d.malformed("a finished block has another number of lags"));
            }
            s.blocks.push(b);
        }
        Ok(s)
    }
}

impl Persist for OscillatoryShear {
    fn kind() -> Cow<'static, str> {
        "oscillatory-shear".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        e.put_f64(self.strain_amplitude);
        e.put_f64(self.angular_frequency);
        e.put_u32(self.periods_per_block);
        e.put_bool(self.start.is_some());
        e.put_f64(self.start.unwrap_or(0.0));
        e.put_u64(self.block);
        for row in &self.normal {
            for &x in row {
                e.put_f64(x);
            }
        }
        for &x in &self.rhs {
            e.put_f64(x);
        }
        self.storage.encode(e);
        self.loss.encode(e);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let (a, w, p) = (d.get_f64()?, d.get_f64()?, d.get_u32()?);
        let mut s = OscillatoryShear::new(a, w, p).map_err(|e| d.invalid(e))?;
        let started = d.get_bool()?;
        let start = d.get_f64()?;
        s.start = started.then_some(start);
        s.block = d.get_u64()?;
        for row in s.normal.iter_mut() {
            for x in row.iter_mut() {
                *x = d.get_f64()?;
            }
        }
        for x in s.rhs.iter_mut() {
            *x = d.get_f64()?;
        }
        s.storage = BlockAverage::decode(d, 1)?;
        s.loss = BlockAverage::decode(d, 1)?;
        Ok(s)
    }
}

impl<D: StateDim> Persist for AnyBodies<D> {
    fn kind() -> Cow<'static, str> {
        "any-bodies".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);
    fn encode(&self, e: &mut Encoder) {
        match self {
            Self::None => e.put_u8(0),
            Self::Spring(b) => {
                e.put_u8(1);
                e.put_u32(<Bodies<SpringColloid<D>> as Persist>::VERSION);
                b.encode(e);
            }
            Self::Frozen(b) => {
                e.put_u8(2);
                e.put_u32(<Bodies<FrozenColloid<D>> as Persist>::VERSION);
                b.encode(e);
            }
        }
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let tag = d.get_u8()?;
        if tag == 0 {
            return Ok(Self::None);
        }
        let version = d.get_u32()?;
        let newest = match tag {
            1 => <Bodies<SpringColloid<D>> as Persist>::VERSION,
            2 => <Bodies<FrozenColloid<D>> as Persist>::VERSION,
            t => return Err(d.malformed(format!("unknown body type {t}"))),
        };
        if version > newest {
            return Err(d.malformed(format!(
                "bodies of layout version {version}, newer than {newest}"
            )));
        }
        Ok(match tag {
            1 => Self::Spring(Bodies::decode(d, version)?),
            _ => Self::Frozen(Bodies::decode(d, version)?),
        })
    }
    fn count(&self) -> Option<(&'static str, u64)> {
        Some(("bodies", self.len() as u64))
    }
}

impl Persist for LeakCheck {
    fn kind() -> Cow<'static, str> {
        "leak-check".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = None;
    fn encode(&self, e: &mut Encoder) {
        e.put_u64(self.every());
        e.put_f64(self.radius());
        e.put_u16s(self.species());
        for c in self.counters() {
            e.put_u64(c);
        }
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let interval = d.get_u64()?;
        let radius = d.get_f64()?;
        let species = d.get_u16s("species")?;
        let mut c = [0; 4];
        for x in c.iter_mut() {
            *x = d.get_u64()?;
        }
        let mut l = LeakCheck::new(interval, radius)
            .map_err(|e| d.invalid(e))?
            .with_species(&species);
        l.set_counters(c);
        Ok(l)
    }
}

impl<D: Dim> Persist for CentreDiffusion<D> {
    fn kind() -> Cow<'static, str> {
        "centre-diffusion".into()
    }
    const VERSION: u32 = 1;
    const DIMENSION: Option<usize> = Some(D::D);
    fn encode(&self, e: &mut Encoder) {
        e.put_u64(self.interval);
        e.put_u64(self.window);
        e.put_len(self.axes.len());
        for &a in &self.axes {
            e.put_u64(a as u64);
        }
        e.put_vectors(&self.last);
        e.put_vectors(&self.moved);
        e.put_vectors(&self.half);
        e.put_u64(self.in_window);
        e.put_f64(self.t_start);
        e.put_f64(self.t_half);
        self.series.encode(e);
    }
    fn decode(d: &mut Decoder<'_>, _version: u32) -> Result<Self> {
        let interval = d.get_u64()?;
        let window = d.get_u64()?;
        let n = d.get_len(8, "axes")?;
        let mut axes = Vec::with_capacity(n);
        for _ in 0..n {
            axes.push(d.get_u64()? as usize);
        }
        let mut c = CentreDiffusion::<D>::new(interval, window, &axes).map_err(|e| d.invalid(e))?;
        c.last = d.get_vectors("centres")?;
        c.moved = d.get_vectors("displacements")?;
        c.half = d.get_vectors("half-window displacements")?;
        c.in_window = d.get_u64()?;
        c.t_start = d.get_f64()?;
        c.t_half = d.get_f64()?;
        c.series = BlockAverage::decode(d, 1)?;
        if c.moved.len() != c.last.len() {
            return Err(d.malformed("displacements and centres differ in number".to_string()));
        }
        Ok(c)
    }
}
