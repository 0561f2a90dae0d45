//! The simulation of either dimension behind one type, what Python reads of it (the state by
//! particle id, the thermodynamics, the box), and the operations the package adds: an
//! operation shared with its Python object ([`SharedOp`]), the measure at the end of every
//! run ([`MeasureAtEnd`]), a Python callable ([`Callback`]) and the radial distribution
//! ([`RdfOp`]).

use crate::errors::{panic_text, to_py};
use dpd_core::bodies::{BodyHooks, RigidDim};
use dpd_core::boundary::{Boundary, SimBox};
use dpd_core::forces::VirialEnergy;
use dpd_core::geometry::{D2, D3, Dim, Vect, Vector};
use dpd_core::observe::{
    RadialDistribution, kinetic_temperature, kinetic_temperature_where, pressure_tensor,
};
use dpd_core::simulation::{Flow, Operation, Simulation, Snapshot, Trigger};
use dpd_core::system::Particles;
use dpd_core::{DpdError, Result};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex, MutexGuard};

/// A simulation in 2D or 3D.
#[derive(Debug)]
pub enum Engine {
    /// Two dimensions.
    D2(Simulation<D2>),
    /// Three dimensions.
    D3(Simulation<D3>),
}

/// `$body` with `$s` the simulation of either dimension (and `$d` its dimension type).
macro_rules! on_engine {
    ($e:expr, $s:ident => $body:expr) => {
        match $e {
            $crate::engine::Engine::D2($s) => $body,
            $crate::engine::Engine::D3($s) => $body,
        }
    };
}
pub(crate) use on_engine;

impl Engine {
    /// The dimension, 2 or 3.
    pub fn dim(&self) -> usize {
        match self {
            Engine::D2(_) => 2,
            Engine::D3(_) => 3,
        }
    }
}

/// The particles' arrays by particle id (row `i` is the particle of id `i`), positions in
/// the box and velocities as the image there moves.
#[derive(Clone, Debug, Default)]
pub struct State {
    pub n: usize,
    pub dim: usize,
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub typeid: Vec<u32>,
    pub body: Vec<i32>,
}

/// Which arrays [`state_of`] fills.
#[derive(Clone, Copy, Debug)]
pub struct Fields {
    pub positions: bool,
    pub velocities: bool,
    pub labels: bool,
}

impl Fields {
    pub const ALL: Fields = Fields {
        positions: true,
        velocities: true,
        labels: true,
    };
}

/// The storage index of every id (ids are `0..n` in a serial simulation).
fn slots<D: Dim>(p: &Particles<D>) -> Result<Vec<usize>> {
    let n = p.len();
    let mut slot = vec![usize::MAX; n];
    for (k, &id) in p.ids().iter().enumerate() {
        match slot.get_mut(id as usize) {
            Some(s) => *s = k,
            None => return Err(not_contiguous(id as usize)),
        }
    }
    match slot.iter().position(|&k| k == usize::MAX) {
        Some(id) => Err(not_contiguous(id)),
        None => Ok(slot),
    }
}

fn not_contiguous(id: usize) -> DpdError {
    DpdError::InvalidParameter {
        name: "ids",
        value: id.to_string(),
        reason: "particle ids are not 0..N",
    }
}

/// Ids per bucket of [`rows_by_id`]: one bucket's rows (96 KB in 3D) stay in cache.
const SPAN: usize = 4096;

thread_local! {
    /// [`rows_by_id`]'s buckets (ids and rows), kept between reads: allocating them afresh
    /// costs a page fault per 4 KB, as much again as the copy at 10^6 particles.
    static BUCKETS: std::cell::RefCell<(Vec<u32>, Vec<f64>)> = Default::default();
}

/// The wrapped positions and the velocities (those asked for) of `p` in `b`, row `i` the
/// particle of id `i`.
///
/// Storage is in cell order and ids are in creation order (random places for a random
/// fluid), so writing each particle straight to its id's row misses the cache on nearly every
/// store (about 30 ns a particle at 10^6). Instead the rows go first, in storage order, to
/// buckets of [`SPAN`] consecutive ids (one sequential stream per bucket), then each bucket
/// is put in id order in a buffer that stays in cache and appended to the arrays: every pass
/// streams through memory.
fn rows_by_id<D: Dim>(
    p: &Particles<D>,
    b: &SimBox<D>,
    positions: bool,
    velocities: bool,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (n, d) = (p.len(), D::D);
    let w = d * (usize::from(positions) + usize::from(velocities));
    let (ids, pos, vel) = (p.ids(), p.positions(), p.velocities());
    BUCKETS.with_borrow_mut(|(bucket_ids, bucket_rows)| {
        bucket_ids.resize(n, 0);
        bucket_rows.resize(n * w, 0.0);
        // ids 0..n: bucket `k` holds exactly the ids k SPAN .. (k + 1) SPAN
        let mut next: Vec<usize> = (0..n.div_ceil(SPAN)).map(|k| k * SPAN).collect();
        for k in 0..n {
            let id = ids[k] as usize;
            let slot = next.get_mut(id / SPAN).ok_or_else(|| not_contiguous(id))?;
            let c = *slot;
            if c >= n.min((id / SPAN + 1) * SPAN) {
                return Err(not_contiguous(id));
            }
            *slot += 1;
            bucket_ids[c] = ids[k];
            let mut r = pos[k];
            let shift = b.wrap(&mut r);
            let row = &mut bucket_rows[c * w..(c + 1) * w];
            let v = vel[k] + shift;
            for a in 0..d {
                if positions {
                    row[a] = r.get(a);
                }
                if velocities {
                    row[w - d + a] = v.get(a);
                }
            }
        }
        let mut out_r = Vec::with_capacity(if positions { n * d } else { 0 });
        let mut out_v = Vec::with_capacity(if velocities { n * d } else { 0 });
        let mut local = vec![0.0; SPAN * w];
        for (k, start) in (0..n).step_by(SPAN).enumerate() {
            let end = n.min(start + SPAN);
            for c in start..end {
                let at = (bucket_ids[c] as usize - k * SPAN) * w;
                local[at..at + w].copy_from_slice(&bucket_rows[c * w..(c + 1) * w]);
            }
            for row in local[..(end - start) * w].chunks_exact(w) {
                if positions {
                    out_r.extend_from_slice(&row[..d]);
                }
                if velocities {
                    out_v.extend_from_slice(&row[w - d..]);
                }
            }
        }
        Ok((out_r, out_v))
    })
}

/// The state arrays of `p` in `b` with the bodies `bodies` (those `fields` asks for).
pub fn state_of<D: Dim>(
    p: &Particles<D>,
    b: &SimBox<D>,
    bodies: &dyn BodyHooks<D>,
    fields: Fields,
) -> Result<State> {
    let n = p.len();
    let d = D::D;
    let mut s = State {
        n,
        dim: d,
        ..State::default()
    };
    let ids = p.ids();
    if fields.positions || fields.velocities {
        let rows = rows_by_id(p, b, fields.positions, fields.velocities)?;
        s.positions = rows.0;
        s.velocities = rows.1;
    }
    if fields.labels {
        s.typeid = vec![0; n];
        s.body = vec![-1; n];
        for (k, &sp) in p.species().iter().enumerate() {
            if let Some(t) = s.typeid.get_mut(ids[k] as usize) {
                *t = u32::from(sp);
            }
        }
        for (index, members) in bodies.body_members().iter().enumerate() {
            for &id in members.iter() {
                if let Some(slot) = s.body.get_mut(id as usize) {
                    *slot = i32::try_from(index).unwrap_or(i32::MAX);
                }
            }
        }
    }
    Ok(s)
}

/// Positions given by id (`n x dim`, row-major) in storage order, each checked finite.
pub fn positions_by_storage<D: Dim>(p: &Particles<D>, given: &[f64]) -> Result<Vec<Vect<D>>> {
    let slot = slots(p)?;
    let d = D::D;
    let mut out = vec![Vect::<D>::ZERO; p.len()];
    for (id, &k) in slot.iter().enumerate() {
        out[k] = Vect::<D>::from_fn(|a| given[id * d + a]);
    }
    Ok(out)
}

/// Set the velocities given by id (`n x dim`, row-major, the velocities of the images in the
/// box as [`state_of`] gives them); each must be finite.
pub fn set_velocities<D: Dim>(sim: &mut Simulation<D>, given: &[f64]) -> Result<()> {
    let d = D::D;
    if let Some(k) = given.iter().position(|x| !x.is_finite()) {
        return Err(DpdError::InvalidParameter {
            name: "velocities",
            value: format!("{} (particle {}, component {})", given[k], k / d, k % d),
            reason: "must be finite",
        });
    }
    let shifts: Vec<Vect<D>> = {
        let (p, b) = (sim.particles(), sim.boundary());
        p.positions()
            .iter()
            .map(|&r| {
                let mut r = r;
                b.wrap(&mut r)
            })
            .collect()
    };
    let ids: Vec<u32> = sim.particles().ids().to_vec();
    for (k, v) in sim.particles_mut().velocities_mut().iter_mut().enumerate() {
        let id = ids[k] as usize;
        *v = Vect::<D>::from_fn(|a| given[id * d + a]) - shifts[k];
    }
    Ok(())
}

/// The thermodynamics of a state.
#[derive(Clone, Debug, Default)]
pub struct Thermo {
    pub kbt: f64,
    pub kbt_solvent: f64,
    pub kbt_constituents: Option<f64>,
    pub pressure: f64,
    /// `dim x dim`, row-major.
    pub tensor: Vec<f64>,
}

/// The thermodynamics of `p` in `b` with the virial `measured`.
pub fn thermo_of<D: Dim>(p: &Particles<D>, b: &SimBox<D>, measured: &VirialEnergy) -> Thermo {
    let d = D::D;
    let t = pressure_tensor(p, b, measured);
    let has_constituents = p.species().contains(&1);
    Thermo {
        kbt: kinetic_temperature(p, b),
        kbt_solvent: kinetic_temperature_where(p, b, |s| s == 0),
        kbt_constituents: has_constituents.then(|| kinetic_temperature_where(p, b, |s| s == 1)),
        pressure: (0..d).map(|a| t[a][a]).sum::<f64>() / d as f64,
        tensor: (0..d)
            .flat_map(|a| (0..d).map(move |c| (a, c)))
            .map(|(a, c)| t[a][c])
            .collect(),
    }
}

/// The box.
#[derive(Clone, Debug, Default)]
pub struct BoxInfo {
    pub dim: usize,
    pub kind: String,
    pub lengths: Vec<f64>,
    pub volume: f64,
    pub shear_rate: f64,
    pub image_offset: f64,
    pub strain: f64,
}

pub fn box_of<D: Dim>(b: &SimBox<D>) -> BoxInfo {
    let l = b.lengths();
    BoxInfo {
        dim: D::D,
        kind: b.kind().to_string(),
        lengths: (0..D::D).map(|a| l.get(a)).collect(),
        volume: b.volume(),
        shear_rate: if b.sheared() { b.shear_rate() } else { 0.0 },
        image_offset: b.image_offset(),
        strain: b.strain(),
    }
}

/// What an operation acting from Python sees: the state at its step, copied.
#[derive(Clone, Debug, Default)]
pub struct Live {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    pub state: State,
    pub thermo: Thermo,
    pub boxinfo: BoxInfo,
}

impl Live {
    pub fn of<D: Dim>(s: &Snapshot<'_, D>) -> Result<Self> {
        Ok(Self {
            step: s.step,
            time: s.time,
            dt: s.dt,
            state: state_of(s.particles, s.boundary, s.body_set, Fields::ALL)?,
            thermo: thermo_of(s.particles, s.boundary, s.measured),
            boxinfo: box_of(s.boundary),
        })
    }
}

/// What a simulation shares with the operations that call Python while it runs.
#[derive(Default)]
pub struct RunContext {
    /// The Python simulation object, while it runs.
    pub current: Mutex<Option<Py<PyAny>>>,
    /// The state an operation calling Python shows it.
    pub live: Mutex<Option<Live>>,
    /// The exception a Python operation raised (it ends the run).
    pub error: Mutex<Option<PyErr>>,
}

/// Lock `m`, whatever a panic left in it (the data are plain values or a whole operation).
pub fn lock<T: ?Sized>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// An operation held both by the simulation and by its Python object, which reads it
/// (a sampler's series, a writer's frame count) at any time, during a run too.
pub struct SharedOp<D: Dim>(pub Arc<Mutex<Box<dyn Operation<D>>>>);

impl<D: Dim> std::fmt::Debug for SharedOp<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SharedOp({})", lock(&self.0).kind())
    }
}

impl<D: Dim> Operation<D> for SharedOp<D> {
    fn trigger(&self) -> Trigger {
        lock(&self.0).trigger()
    }
    fn kind(&self) -> &'static str {
        lock(&self.0).kind()
    }
    fn needs_virial(&self) -> bool {
        lock(&self.0).needs_virial()
    }
    fn start(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        lock(&self.0).start(s)
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        lock(&self.0).act(s)
    }
    fn flush(&mut self) -> Result<()> {
        lock(&self.0).flush()
    }
    fn save(&self) -> Result<Option<Vec<u8>>> {
        lock(&self.0).save()
    }
    fn load(&mut self, bytes: &[u8], step: u64) -> Result<()> {
        lock(&self.0).load(bytes, step)
    }
}

/// An operation of either dimension, shared with its Python object.
#[derive(Clone)]
pub enum Held {
    D2(Arc<Mutex<Box<dyn Operation<D2>>>>),
    D3(Arc<Mutex<Box<dyn Operation<D3>>>>),
}

/// Measures the virial at the last step of every run, so that `sim.thermo` after a run
/// reads the pressure of the current state (no state of its own; not in checkpoints).
#[derive(Debug, Default)]
pub struct MeasureAtEnd;

/// The kind of [`MeasureAtEnd`] (hidden from `sim.operations`).
pub const MEASURE_KIND: &str = "python-measure";

impl<D: Dim> Operation<D> for MeasureAtEnd {
    fn trigger(&self) -> Trigger {
        Trigger::at_end()
    }
    fn kind(&self) -> &'static str {
        MEASURE_KIND
    }
    fn act(&mut self, _s: &Snapshot<'_, D>) -> Result<Flow> {
        Ok(Flow::Continue)
    }
}

/// A Python callable called with the simulation at the steps of its trigger.
pub struct Callback {
    pub func: Py<PyAny>,
    pub trigger: Trigger,
    pub ctx: Arc<RunContext>,
}

/// The kind of [`Callback`].
pub const CALLBACK_KIND: &str = "python-callback";

impl std::fmt::Debug for Callback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Callback")
            .field("trigger", &self.trigger)
            .finish()
    }
}

impl<D: Dim> Operation<D> for Callback {
    fn trigger(&self) -> Trigger {
        self.trigger.clone()
    }
    fn kind(&self) -> &'static str {
        CALLBACK_KIND
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        *lock(&self.ctx.live) = Some(Live::of(s)?);
        let called = Python::attach(|py| -> PyResult<()> {
            let sim = lock(&self.ctx.current).as_ref().map(|s| s.clone_ref(py));
            match sim {
                Some(sim) => self.func.call1(py, (sim,)).map(|_| ()),
                None => self.func.call1(py, (py.None(),)).map(|_| ()),
            }
        });
        *lock(&self.ctx.live) = None;
        match called {
            Ok(()) => Ok(Flow::Continue),
            Err(e) => {
                let text = Python::attach(|py| e.value(py).to_string());
                *lock(&self.ctx.error) = Some(e);
                Err(DpdError::InvalidParameter {
                    name: "operation",
                    value: text,
                    reason: "a Python operation raised an exception",
                })
            }
        }
    }
}

/// The radial distribution function of some species, among themselves or around the body
/// centres, every `every` steps.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct RdfOp<D: Dim> {
    pub every: u64,
    /// Species of the targets (`None`: every particle).
    pub species: Option<Vec<u16>>,
    /// Around the body centres instead of among the targets.
    pub around_bodies: bool,
    pub rdf: RadialDistribution<D>,
}

/// The kind of [`RdfOp`] (saved in checkpoints; a Python restore rebuilds it).
pub const RDF_KIND: &str = "python-rdf";

impl<D: Dim> Operation<D> for RdfOp<D> {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.every)
    }
    fn kind(&self) -> &'static str {
        RDF_KIND
    }
    fn needs_virial(&self) -> bool {
        false
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        let p = s.particles;
        let targets = p
            .positions()
            .iter()
            .zip(p.species())
            .filter(|(_, sp)| self.species.as_ref().is_none_or(|set| set.contains(sp)))
            .map(|(r, _)| *r);
        if self.around_bodies {
            let centres: Vec<Vect<D>> = s.bodies.iter().map(|b| b.centre).collect();
            if !centres.is_empty() {
                self.rdf.sample(s.boundary, &centres, targets)?;
            }
        } else {
            let targets: Vec<Vect<D>> = targets.collect();
            self.rdf.sample_pairs(s.boundary, &targets)?;
        }
        Ok(Flow::Continue)
    }
    fn save(&self) -> Result<Option<Vec<u8>>> {
        dpd_core::io::encode(self).map(Some)
    }
    fn load(&mut self, bytes: &[u8], _step: u64) -> Result<()> {
        *self = dpd_core::io::decode(bytes, "operation")?;
        Ok(())
    }
}

/// An operation shared with its Python object.
pub type SharedBox<D> = Arc<Mutex<Box<dyn Operation<D>>>>;

thread_local! {
    /// The operations [`restore_registry`] rebuilt on this thread, in order.
    static RESTORED_D2: std::cell::RefCell<Vec<SharedBox<D2>>> = const { std::cell::RefCell::new(Vec::new()) };
    static RESTORED_D3: std::cell::RefCell<Vec<SharedBox<D3>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Where the operations restored in `D` are kept until their Python objects are made.
pub trait Restored: RigidDim {
    fn push(op: Arc<Mutex<Box<dyn Operation<Self>>>>);
    fn take() -> Vec<Arc<Mutex<Box<dyn Operation<Self>>>>>;
}

impl Restored for D2 {
    fn push(op: Arc<Mutex<Box<dyn Operation<D2>>>>) {
        RESTORED_D2.with(|r| r.borrow_mut().push(op));
    }
    fn take() -> Vec<Arc<Mutex<Box<dyn Operation<D2>>>>> {
        RESTORED_D2.with(|r| std::mem::take(&mut *r.borrow_mut()))
    }
}

impl Restored for D3 {
    fn push(op: Arc<Mutex<Box<dyn Operation<D3>>>>) {
        RESTORED_D3.with(|r| r.borrow_mut().push(op));
    }
    fn take() -> Vec<Arc<Mutex<Box<dyn Operation<D3>>>>> {
        RESTORED_D3.with(|r| std::mem::take(&mut *r.borrow_mut()))
    }
}

/// The operations a checkpoint holds, rebuilt: the crate's own kinds
/// ([`dpd_core::io::crate_operations`]) and the radial distribution, each shared so that
/// Python gets an object for it (collected on this thread, [`Restored::take`]).
pub fn restore_registry<D: Restored>(
    kind: &str,
    state: &[u8],
    step: u64,
) -> Option<Result<Box<dyn Operation<D>>>> {
    let op: Result<Box<dyn Operation<D>>> = if kind == RDF_KIND {
        dpd_core::io::decode::<RdfOp<D>>(state, "operation").map(|o| Box::new(o) as _)
    } else {
        dpd_core::io::crate_operations::<D>(kind, state, step)?
    };
    Some(op.map(|op| {
        let shared = Arc::new(Mutex::new(op));
        D::push(shared.clone());
        Box::new(SharedOp(shared)) as Box<dyn Operation<D>>
    }))
}

/// The error of a run as Python's: the exception a Python operation raised, or the
/// library's.
pub fn run_error(e: DpdError, ctx: &RunContext) -> PyErr {
    match lock(&ctx.error).take() {
        Some(py) => py,
        None => to_py(e),
    }
}

/// A panic's payload as text (for a panicked run thread).
pub fn payload_text(p: &(dyn std::any::Any + Send)) -> String {
    panic_text(p)
}
