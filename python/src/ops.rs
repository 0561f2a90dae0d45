//! The operations Python appends to `sim.operations`: the writers (`GSD`, `XYZ`,
//! `ThermoLog`), the checkpointer (`Checkpoint`), the samplers (`Rheology`, `RDF`), a Python
//! callable (`Callback`, or the callable itself), and `Operation`, which stands for one the
//! simulation holds from its scene or its checkpoint.
//!
//! Each object holds its settings until it is appended; then it shares the operation with
//! the simulation (the engine runs it, the object reads it: a sampler's series, a writer's
//! frame count), during a run too and after it is removed.
//!
//! The classes carry Python's names (`GSD`, `XYZ`, `RDF`), acronyms and all.
#![allow(clippy::upper_case_acronyms)]

use crate::engine::{CALLBACK_KIND, Held, RDF_KIND, RdfOp, lock};
use crate::errors::{OrPy, value_error};
use dpd_core::bodies::RigidDim;
use dpd_core::geometry::{D2, D3};
use dpd_core::io::{
    Checkpointer, DEFAULT_THERMO_COLUMNS, GsdTrajectory, ThermoLog as RustThermoLog, XyzWriter,
};
use dpd_core::observe::{Estimate, RadialDistribution};
use dpd_core::rheology::RheologySampler;
use dpd_core::simulation::{Operation as RustOperation, Simulation, Trigger};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::any::Any;
use std::path::PathBuf;
use std::sync::Mutex;

/// Where an operation object stands: its simulation's share of it and its name there.
pub struct Attachment {
    /// The operation, shared (None for a callback, which only the simulation holds).
    pub held: Option<Held>,
    pub name: String,
    /// Still in the simulation (false once removed).
    pub attached: bool,
    /// The box's shear rate when it was appended (0: periodic).
    pub shear_rate: f64,
}

/// What every operation object has.
#[derive(Default)]
pub struct Core {
    pub slot: Mutex<Option<Attachment>>,
}

impl Core {
    pub fn held(&self) -> PyResult<(Held, f64)> {
        match &*lock(&self.slot) {
            Some(Attachment {
                held: Some(h),
                shear_rate,
                ..
            }) => Ok((h.clone(), *shear_rate)),
            Some(_) => Err(PyRuntimeError::new_err(
                "a callback holds no data of its own",
            )),
            None => Err(PyRuntimeError::new_err(
                "this operation has not been appended to a simulation yet (sim.operations.append(op))",
            )),
        }
    }
    pub fn name(&self) -> Option<String> {
        lock(&self.slot).as_ref().map(|a| a.name.clone())
    }
    pub fn attached(&self) -> bool {
        lock(&self.slot).as_ref().is_some_and(|a| a.attached)
    }
}

/// `$body` with `$x` the operation of type `$t2` (2D) or `$t3` (3D) that `$core` shares.
macro_rules! read_op {
    ($core:expr, $t2:ty, $t3:ty, $x:ident => $body:expr) => {{
        let (held, _rate) = $core.held()?;
        match held {
            Held::D2(a) => {
                let guard = lock(&a);
                let any: &dyn Any = &**guard;
                match any.downcast_ref::<$t2>() {
                    Some($x) => Ok($body),
                    None => Err(PyRuntimeError::new_err("the operation is of another type")),
                }
            }
            Held::D3(a) => {
                let guard = lock(&a);
                let any: &dyn Any = &**guard;
                match any.downcast_ref::<$t3>() {
                    Some($x) => Ok($body),
                    None => Err(PyRuntimeError::new_err("the operation is of another type")),
                }
            }
        }
    }};
}

/// An operation object that builds its operation for a simulation of either dimension.
pub trait Spec {
    /// The operation for `sim`.
    fn build<D: RigidDim>(&self, sim: &Simulation<D>) -> PyResult<Box<dyn RustOperation<D>>>;
    /// Act periodically only after this step.
    fn after(&self) -> u64;
    fn core(&self) -> &Core;
}

fn check_every(every: i64) -> PyResult<u64> {
    if every < 1 {
        return Err(value_error("every", format!("{every}: must be at least 1")));
    }
    Ok(every as u64)
}

fn check_after(after: i64) -> PyResult<u64> {
    if after < 0 {
        return Err(value_error("after", format!("{after}: must be >= 0")));
    }
    Ok(after as u64)
}

fn check_blocks(blocks: i64) -> PyResult<usize> {
    if blocks < 2 {
        return Err(value_error(
            "blocks",
            format!("{blocks}: a standard error needs at least 2 blocks"),
        ));
    }
    Ok(blocks as usize)
}

/// Two numpy arrays.
type Arrays<'py, A> = PyResult<(Bound<'py, A>, Bound<'py, A>)>;

/// `(mean, stderr)`, the error NaN when there is none.
pub fn pair(e: Estimate) -> (f64, f64) {
    (e.mean, e.stderr.unwrap_or(f64::NAN))
}

/// The trigger of `op` acting periodically only after `after`.
pub fn trigger_of<D: RigidDim>(op: &dyn RustOperation<D>, after: u64) -> Trigger {
    Trigger {
        after,
        ..op.trigger()
    }
}

fn common_repr(kind: &str, core: &Core, what: String) -> String {
    match core.name() {
        Some(n) if core.attached() => format!("{kind}({what}, name={n:?})"),
        Some(n) => format!("{kind}({what}, name={n:?}, removed)"),
        None => format!("{kind}({what})"),
    }
}

// ---------------------------------------------------------------------------------------
// writers

/// The Python class of a trajectory writer: `$class(path, every=100, after=0)` over the
/// crate's `$writer`, its files ending in `.$ext` (one definition for GSD and XYZ).
macro_rules! trajectory_class {
    ($(#[$doc:meta])* $class:ident, $kind:literal, $writer:ident, $ext:literal, $wrong:literal) => {
        $(#[$doc])*
        #[pyclass(frozen, module = "dpd_core")]
        pub struct $class {
            path: PathBuf,
            every: u64,
            after: u64,
            pub(crate) core: Core,
        }

        #[pymethods]
        impl $class {
            /// The operation's name in its simulation (and in its checkpoints); None before
            /// it is appended.
            #[getter]
            fn name(&self) -> Option<String> {
                self.core.name()
            }
            /// Whether it is in a simulation's operations now.
            #[getter]
            fn attached(&self) -> bool {
                self.core.attached()
            }
            /// Its kind, as checkpoints name it.
            #[getter]
            fn kind(&self) -> &'static str {
                $kind
            }
            #[new]
            #[pyo3(signature = (path, every = 100, after = 0))]
            fn new(path: PathBuf, every: i64, after: i64) -> PyResult<Self> {
                crate::errors::guard(|| {
                    let every = check_every(every)?;
                    // checked now, so that a bad path is refused where it is given
                    $writer::<D2>::new(&path, every).py()?;
                    if !path
                        .extension()
                        .is_some_and(|e| e.eq_ignore_ascii_case($ext))
                    {
                        return Err(value_error(
                            "path",
                            format!("{}: {}", path.display(), $wrong),
                        ));
                    }
                    Ok(Self {
                        path,
                        every,
                        after: check_after(after)?,
                        core: Core::default(),
                    })
                })
            }
            /// The file.
            #[getter]
            fn path(&self) -> PathBuf {
                self.path.clone()
            }
            /// Steps between frames.
            #[getter]
            fn every(&self) -> u64 {
                self.every
            }
            /// Frames in the file so far.
            #[getter]
            fn n_frames(&self) -> PyResult<u64> {
                read_op!(self.core, $writer<D2>, $writer<D3>, t => t.n_frames())
            }
            fn __repr__(&self) -> String {
                let what = format!("{:?}, every={}", self.path.display().to_string(), self.every);
                common_repr(stringify!($class), &self.core, what)
            }
        }

        impl Spec for $class {
            fn build<D: RigidDim>(
                &self,
                _sim: &Simulation<D>,
            ) -> PyResult<Box<dyn RustOperation<D>>> {
                Ok(Box::new($writer::<D>::new(&self.path, self.every).py()?))
            }
            fn after(&self) -> u64 {
                self.after
            }
            fn core(&self) -> &Core {
                &self.core
            }
        }

        impl $class {
            /// The writer a restored checkpoint held, as a Python object.
            pub fn restored(path: PathBuf, every: u64) -> Self {
                Self {
                    path,
                    every,
                    after: 0,
                    core: Core::default(),
                }
            }
        }
    };
}

trajectory_class!(
    /// A GSD trajectory (HOOMD schema, read by the `gsd` package, OVITO and HOOMD-blue): a
    /// frame every `every` steps (positions, velocities, type ids, bodies, images and a `log/`
    /// of step, time, kBT, pressure and its tensor, shear offset and strain).
    ///
    /// `GSD(path, every=100, after=0)`; `path` must end in `.gsd`, in a folder that exists.
    GSD, "gsd", GsdTrajectory, "gsd", "a GSD file ends in .gsd"
);

trajectory_class!(
    /// An extended XYZ trajectory (OVITO reads it; positions written so that they read back
    /// bit for bit): a frame every `every` steps.
    ///
    /// `XYZ(path, every=100, after=0)`; `path` must end in `.xyz`, in a folder that exists.
    XYZ, "xyz", XyzWriter, "xyz", "an XYZ file ends in .xyz"
);

/// A CSV thermo log, a row every `every` steps of the chosen columns (default: step, time,
/// kbt, pressure, p_xy and more; any of step, time, kbt, kbt_solvent, kbt_constituents,
/// kbt_species_S, pressure, p_xx, p_yy, p_zz, p_xy, p_xz, p_yz, shear_offset, strain,
/// potential_energy, kinetic_energy, momentum_x, momentum_y, momentum_z).
///
/// `ThermoLog(path, every=100, columns=None, after=0)`.
#[pyclass(frozen, module = "dpd_core")]
pub struct ThermoLog {
    path: PathBuf,
    every: u64,
    after: u64,
    columns: Vec<String>,
    pub(crate) core: Core,
}

#[pymethods]
impl ThermoLog {
    /// The operation's name in its simulation (and in its checkpoints); None before it is
    /// appended.
    #[getter]
    fn name(&self) -> Option<String> {
        self.core.name()
    }
    /// Whether it is in a simulation's operations now.
    #[getter]
    fn attached(&self) -> bool {
        self.core.attached()
    }
    /// Its kind, as checkpoints name it.
    #[getter]
    fn kind(&self) -> &'static str {
        "thermo-log"
    }
    #[new]
    #[pyo3(signature = (path, every = 100, columns = None, after = 0))]
    fn new(path: PathBuf, every: i64, columns: Option<Vec<String>>, after: i64) -> PyResult<Self> {
        crate::errors::guard(|| {
            let every = check_every(every)?;
            let columns = columns.unwrap_or_else(|| {
                DEFAULT_THERMO_COLUMNS
                    .iter()
                    .map(|s| s.to_string())
                    .collect()
            });
            let refs: Vec<&str> = columns.iter().map(String::as_str).collect();
            RustThermoLog::new(&path, &refs, every).py()?;
            Ok(Self {
                path,
                every,
                after: check_after(after)?,
                columns,
                core: Core::default(),
            })
        })
    }
    /// The file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }
    /// Steps between rows.
    #[getter]
    fn every(&self) -> u64 {
        self.every
    }
    /// The columns.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.columns.clone()
    }
    /// Rows written so far.
    #[getter]
    fn rows(&self) -> PyResult<u64> {
        read_op!(self.core, RustThermoLog, RustThermoLog, t => t.rows())
    }
    /// The last row as a dict of column to value (None before the first).
    fn last<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let row: Option<Vec<f64>> =
            read_op!(self.core, RustThermoLog, RustThermoLog, t => t.last().map(|r| r.to_vec()))?;
        match row {
            None => Ok(None),
            Some(r) => {
                let d = PyDict::new(py);
                for (c, x) in self.columns.iter().zip(r) {
                    d.set_item(c, x)?;
                }
                Ok(Some(d))
            }
        }
    }
    fn __repr__(&self) -> String {
        common_repr(
            "ThermoLog",
            &self.core,
            format!(
                "{:?}, every={}",
                self.path.display().to_string(),
                self.every
            ),
        )
    }
}

impl Spec for ThermoLog {
    fn build<D: RigidDim>(&self, _sim: &Simulation<D>) -> PyResult<Box<dyn RustOperation<D>>> {
        let refs: Vec<&str> = self.columns.iter().map(String::as_str).collect();
        Ok(Box::new(
            RustThermoLog::new(&self.path, &refs, self.every).py()?,
        ))
    }
    fn after(&self) -> u64 {
        self.after
    }
    fn core(&self) -> &Core {
        &self.core
    }
}

impl ThermoLog {
    pub fn restored(path: PathBuf, every: u64, columns: Vec<String>) -> Self {
        Self {
            path,
            every,
            after: 0,
            columns,
            core: Core::default(),
        }
    }
}

/// Writes a checkpoint of the whole simulation (every operation's state included) every
/// `every` steps and at the end of every run, atomically; `Simulation.restore(path)`
/// continues it bit for bit, and so does the Rust `run` example (`--restart`).
///
/// `Checkpoint(path, every=10000)`.
#[pyclass(frozen, module = "dpd_core")]
pub struct Checkpoint {
    path: PathBuf,
    every: u64,
    pub(crate) core: Core,
}

#[pymethods]
impl Checkpoint {
    /// The operation's name in its simulation (and in its checkpoints); None before it is
    /// appended.
    #[getter]
    fn name(&self) -> Option<String> {
        self.core.name()
    }
    /// Whether it is in a simulation's operations now.
    #[getter]
    fn attached(&self) -> bool {
        self.core.attached()
    }
    /// Its kind, as checkpoints name it.
    #[getter]
    fn kind(&self) -> &'static str {
        "checkpoint"
    }
    #[new]
    #[pyo3(signature = (path, every = 10_000))]
    fn new(path: PathBuf, every: i64) -> PyResult<Self> {
        crate::errors::guard(|| {
            let every = check_every(every)?;
            Checkpointer::new(&path, every).py()?;
            Ok(Self {
                path,
                every,
                core: Core::default(),
            })
        })
    }
    /// The file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }
    /// Steps between checkpoints.
    #[getter]
    fn every(&self) -> u64 {
        self.every
    }
    fn __repr__(&self) -> String {
        common_repr(
            "Checkpoint",
            &self.core,
            format!(
                "{:?}, every={}",
                self.path.display().to_string(),
                self.every
            ),
        )
    }
}

impl Spec for Checkpoint {
    fn build<D: RigidDim>(&self, _sim: &Simulation<D>) -> PyResult<Box<dyn RustOperation<D>>> {
        Ok(Box::new(Checkpointer::new(&self.path, self.every).py()?))
    }
    fn after(&self) -> u64 {
        0
    }
    fn core(&self) -> &Core {
        &self.core
    }
}

impl Checkpoint {
    pub fn restored(path: PathBuf, every: u64) -> Self {
        Self {
            path,
            every,
            core: Core::default(),
        }
    }
}

// ---------------------------------------------------------------------------------------
// samplers

/// Samples, every `every` steps after step `after`: kBT of the domain, of the solvent
/// (species 0) and of the constituents (species 1), the pressure tensor with every virial
/// (pairs, tethers, constraints), and under Lees-Edwards the velocity profile
/// (`profile_bins` slabs). Every number comes block-averaged with its standard error.
///
/// `Rheology(every=10, after=0, profile_bins=20)`.
#[pyclass(frozen, module = "dpd_core")]
pub struct Rheology {
    every: u64,
    after: u64,
    profile_bins: usize,
    pub(crate) core: Core,
}

type Rh2 = RheologySampler<D2>;
type Rh3 = RheologySampler<D3>;

#[pymethods]
impl Rheology {
    /// The operation's name in its simulation (and in its checkpoints); None before it is
    /// appended.
    #[getter]
    fn name(&self) -> Option<String> {
        self.core.name()
    }
    /// Whether it is in a simulation's operations now.
    #[getter]
    fn attached(&self) -> bool {
        self.core.attached()
    }
    /// Its kind, as checkpoints name it.
    #[getter]
    fn kind(&self) -> &'static str {
        "rheology"
    }
    #[new]
    #[pyo3(signature = (every = 10, after = 0, profile_bins = 20))]
    fn new(every: i64, after: i64, profile_bins: i64) -> PyResult<Self> {
        let every = check_every(every)?;
        if profile_bins < 2 {
            return Err(value_error(
                "profile_bins",
                format!("{profile_bins}: must be at least 2"),
            ));
        }
        Ok(Self {
            every,
            after: check_after(after)?,
            profile_bins: profile_bins as usize,
            core: Core::default(),
        })
    }
    /// Steps between samples.
    #[getter]
    fn every(&self) -> u64 {
        self.every
    }
    /// Samples taken so far.
    #[getter]
    fn samples(&self) -> PyResult<usize> {
        read_op!(self.core, Rh2, Rh3, r => r.kbt.len())
    }
    /// The shear viscosity `eta = -<P_xy> / rate` and its standard error from `blocks`
    /// blocks, `rate` the box's shear rate unless given: `(value, stderr)`.
    #[pyo3(signature = (rate = None, blocks = 20))]
    fn viscosity(&self, rate: Option<f64>, blocks: i64) -> PyResult<(f64, f64)> {
        Ok(pair(self.eta(rate, blocks)?))
    }
    /// The relative viscosity `eta / eta_0` against `fluid` (the `Rheology` of the fluid's
    /// run, or its `(eta_0, stderr)`), both errors propagated: `(value, stderr)`.
    #[pyo3(signature = (fluid, blocks = 20))]
    fn relative_viscosity(&self, fluid: &Bound<'_, PyAny>, blocks: i64) -> PyResult<(f64, f64)> {
        let eta0 = if let Ok(r) = fluid.cast::<Rheology>() {
            r.get().eta(None, blocks)?
        } else if let Ok((mean, stderr)) = fluid.extract::<(f64, f64)>() {
            Estimate {
                mean,
                stderr: (!stderr.is_nan()).then_some(stderr),
                blocks: blocks as usize,
            }
        } else {
            return Err(value_error(
                "fluid",
                "a Rheology of the fluid's run, or its viscosity as (value, stderr)",
            ));
        };
        let eta = self.eta(None, blocks)?;
        Ok(pair(
            dpd_core::rheology::relative_viscosity(eta, eta0).py()?,
        ))
    }
    /// kBT of the whole domain: `(value, stderr)`.
    #[pyo3(signature = (blocks = 20))]
    fn kbt(&self, blocks: i64) -> PyResult<(f64, f64)> {
        let b = check_blocks(blocks)?;
        read_op!(self.core, Rh2, Rh3, r => pair(r.kbt.estimate(b)))
    }
    /// kBT of the solvent (species 0): `(value, stderr)`.
    #[pyo3(signature = (blocks = 20))]
    fn kbt_solvent(&self, blocks: i64) -> PyResult<(f64, f64)> {
        self.group("solvent", blocks)
    }
    /// kBT of the bodies' constituents (species 1): `(value, stderr)` (NaN without any).
    #[pyo3(signature = (blocks = 20))]
    fn kbt_constituents(&self, blocks: i64) -> PyResult<(f64, f64)> {
        self.group("constituents", blocks)
    }
    /// The pressure `tr P / d`: `(value, stderr)`.
    #[pyo3(signature = (blocks = 20))]
    fn pressure(&self, blocks: i64) -> PyResult<(f64, f64)> {
        let b = check_blocks(blocks)?;
        read_op!(self.core, Rh2, Rh3, r => pair(r.pressure.estimate(b)))
    }
    /// The pressure tensor, `(values, stderrs)`: two `dim x dim` arrays.
    #[pyo3(signature = (blocks = 20))]
    fn pressure_tensor<'py>(&self, py: Python<'py>, blocks: i64) -> Arrays<'py, PyArray2<f64>> {
        let b = check_blocks(blocks)?;
        let (dim, values): (usize, Vec<(f64, f64)>) = read_op!(self.core, Rh2, Rh3, r => {
            let d = if self.dim() == 2 { 2 } else { 3 };
            (d, (0..d).flat_map(|a| (0..d).map(move |c| (a, c))).map(|(a, c)| pair(r.tensor[a][c].estimate(b))).collect())
        })?;
        let means: Vec<f64> = values.iter().map(|v| v.0).collect();
        let errs: Vec<f64> = values.iter().map(|v| v.1).collect();
        Ok((
            PyArray1::from_vec(py, means).reshape([dim, dim])?,
            PyArray1::from_vec(py, errs).reshape([dim, dim])?,
        ))
    }
    /// The shear rate measured from the velocity profile (its slope) under Lees-Edwards:
    /// `(value, stderr)`, or None in a periodic box.
    #[pyo3(signature = (blocks = 20))]
    fn measured_shear_rate(&self, blocks: i64) -> PyResult<Option<(f64, f64)>> {
        let b = check_blocks(blocks)?;
        read_op!(self.core, Rh2, Rh3, r => r.profile_fit(b).map(|f| (f.slope, f.slope_stderr.unwrap_or(f64::NAN))))
    }
    /// Every sample so far, as numpy arrays: `kbt`, `pressure` and `pxy`.
    fn series<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (kbt, p, pxy): (Vec<f64>, Vec<f64>, Vec<f64>) = read_op!(self.core, Rh2, Rh3, r => (
            r.kbt.samples().to_vec(),
            r.pressure.samples().to_vec(),
            r.tensor[0][1].samples().to_vec()
        ))?;
        let d = PyDict::new(py);
        d.set_item("kbt", PyArray1::from_vec(py, kbt))?;
        d.set_item("pressure", PyArray1::from_vec(py, p))?;
        d.set_item("pxy", PyArray1::from_vec(py, pxy))?;
        Ok(d)
    }
    fn __repr__(&self) -> String {
        common_repr(
            "Rheology",
            &self.core,
            format!("every={}, after={}", self.every, self.after),
        )
    }
}

impl Rheology {
    fn dim(&self) -> usize {
        match self.core.held() {
            Ok((Held::D3(_), _)) => 3,
            _ => 2,
        }
    }

    fn eta(&self, rate: Option<f64>, blocks: i64) -> PyResult<Estimate> {
        let b = check_blocks(blocks)?;
        let (_, box_rate) = self.core.held()?;
        let rate = match rate {
            Some(r) => r,
            None if box_rate != 0.0 => box_rate,
            None => {
                return Err(value_error(
                    "rate",
                    "the box is not sheared: give the shear rate (viscosity(rate=...))",
                ));
            }
        };
        let e: dpd_core::Result<Estimate> =
            read_op!(self.core, Rh2, Rh3, r => r.shear_viscosity(rate, b))?;
        e.py()
    }

    fn group(&self, name: &str, blocks: i64) -> PyResult<(f64, f64)> {
        let b = check_blocks(blocks)?;
        read_op!(self.core, Rh2, Rh3, r => r.group(name).map_or((f64::NAN, f64::NAN), |g| pair(g.kbt.estimate(b))))
    }

    pub fn restored(every: u64) -> Self {
        Self {
            every,
            after: 0,
            profile_bins: 20,
            core: Core::default(),
        }
    }
}

impl Spec for Rheology {
    fn build<D: RigidDim>(&self, sim: &Simulation<D>) -> PyResult<Box<dyn RustOperation<D>>> {
        use dpd_core::boundary::Boundary;
        use dpd_core::geometry::Vector;
        let mut s = RheologySampler::<D>::new(self.every)
            .py()?
            .with_group("solvent", &[0])
            .with_group("constituents", &[1]);
        if sim.boundary().sheared() {
            s = s
                .with_profile(self.profile_bins, sim.boundary().lengths().get(1))
                .py()?;
        }
        Ok(Box::new(s))
    }
    fn after(&self) -> u64 {
        self.after
    }
    fn core(&self) -> &Core {
        &self.core
    }
}

/// The radial distribution function `g(r)` every `every` steps: among the particles of
/// `species` (all when None), or, with `around_bodies=True`, of those particles around the
/// body centres (the paper's eq. 25, whose rise defines the exclusion radius); bins of `dr`
/// up to `r_max` (at most half the box side).
///
/// `RDF(every=10, r_max=3.0, dr=0.01, species=None, around_bodies=False, after=0)`.
#[pyclass(frozen, module = "dpd_core")]
pub struct RDF {
    every: u64,
    after: u64,
    r_max: f64,
    dr: f64,
    species: Option<Vec<u16>>,
    around_bodies: bool,
    pub(crate) core: Core,
}

type Rdf2 = RdfOp<D2>;
type Rdf3 = RdfOp<D3>;

#[pymethods]
impl RDF {
    /// The operation's name in its simulation (and in its checkpoints); None before it is
    /// appended.
    #[getter]
    fn name(&self) -> Option<String> {
        self.core.name()
    }
    /// Whether it is in a simulation's operations now.
    #[getter]
    fn attached(&self) -> bool {
        self.core.attached()
    }
    /// Its kind, as checkpoints name it.
    #[getter]
    fn kind(&self) -> &'static str {
        RDF_KIND
    }
    #[new]
    #[pyo3(signature = (every = 10, r_max = 3.0, dr = 0.01, species = None, around_bodies = false, after = 0))]
    fn new(
        every: i64,
        r_max: f64,
        dr: f64,
        species: Option<Vec<u16>>,
        around_bodies: bool,
        after: i64,
    ) -> PyResult<Self> {
        let every = check_every(every)?;
        if !(r_max.is_finite() && r_max > 0.0) {
            return Err(value_error(
                "r_max",
                format!("{r_max}: must be finite and > 0"),
            ));
        }
        if !(dr.is_finite() && dr > 0.0 && dr <= r_max) {
            return Err(value_error(
                "dr",
                format!("{dr}: must be finite, > 0 and <= r_max"),
            ));
        }
        Ok(Self {
            every,
            after: check_after(after)?,
            r_max,
            dr,
            species,
            around_bodies,
            core: Core::default(),
        })
    }
    /// Steps between samples.
    #[getter]
    fn every(&self) -> u64 {
        self.every
    }
    /// Samples taken so far.
    #[getter]
    fn samples(&self) -> PyResult<usize> {
        read_op!(self.core, Rdf2, Rdf3, r => r.rdf.samples())
    }
    /// `(r, g)`: the bin centres and `g` there (numpy arrays).
    fn g<'py>(&self, py: Python<'py>) -> Arrays<'py, PyArray1<f64>> {
        let g: Vec<(f64, f64)> = read_op!(self.core, Rdf2, Rdf3, r => r.rdf.g())?;
        Ok((
            PyArray1::from_vec(py, g.iter().map(|x| x.0).collect()),
            PyArray1::from_vec(py, g.iter().map(|x| x.1).collect()),
        ))
    }
    /// `g` of every bin with its standard error from `blocks` blocks: a dict of numpy arrays
    /// `r`, `g`, `stderr`.
    #[pyo3(signature = (blocks = 20))]
    fn result<'py>(&self, py: Python<'py>, blocks: i64) -> PyResult<Bound<'py, PyDict>> {
        let b = check_blocks(blocks)?;
        let (r, e): (Vec<f64>, Vec<Estimate>) =
            read_op!(self.core, Rdf2, Rdf3, x => (x.rdf.centres(), x.rdf.estimates(b)))?;
        let d = PyDict::new(py);
        d.set_item("r", PyArray1::from_vec(py, r))?;
        d.set_item(
            "g",
            PyArray1::from_vec(py, e.iter().map(|x| x.mean).collect()),
        )?;
        d.set_item(
            "stderr",
            PyArray1::from_vec(py, e.iter().map(|x| x.stderr.unwrap_or(f64::NAN)).collect()),
        )?;
        Ok(d)
    }
    /// The exclusion radius: the lower edge of the first bin with `g >= threshold` (None if
    /// no bin reaches it).
    #[pyo3(signature = (threshold = 0.01))]
    fn exclusion_radius(&self, threshold: f64) -> PyResult<Option<f64>> {
        read_op!(self.core, Rdf2, Rdf3, r => r.rdf.exclusion_radius(threshold))
    }
    fn __repr__(&self) -> String {
        common_repr(
            "RDF",
            &self.core,
            format!(
                "every={}, r_max={}, dr={}, around_bodies={}",
                self.every,
                self.r_max,
                self.dr,
                if self.around_bodies { "True" } else { "False" }
            ),
        )
    }
}

impl Spec for RDF {
    fn build<D: RigidDim>(&self, sim: &Simulation<D>) -> PyResult<Box<dyn RustOperation<D>>> {
        // the library names the range q_max and the bin dq; here they are r_max and dr
        let rdf = RadialDistribution::<D>::new(sim.boundary(), self.dr, self.r_max).map_err(
            |e| match e {
                dpd_core::DpdError::InvalidParameter {
                    name,
                    value,
                    reason,
                } => value_error(
                    match name {
                        "q_max" => "r_max",
                        "dq" => "dr",
                        other => other,
                    },
                    format!("{value}: {reason}"),
                ),
                other => crate::errors::to_py(other),
            },
        )?;
        Ok(Box::new(RdfOp {
            every: self.every,
            species: self.species.clone(),
            around_bodies: self.around_bodies,
            rdf,
        }))
    }
    fn after(&self) -> u64 {
        self.after
    }
    fn core(&self) -> &Core {
        &self.core
    }
}

impl RDF {
    pub fn restored(every: u64) -> Self {
        Self {
            every,
            after: 0,
            r_max: 0.0,
            dr: 0.0,
            species: None,
            around_bodies: false,
            core: Core::default(),
        }
    }
}

// ---------------------------------------------------------------------------------------
// Python callables

/// A Python callable as an operation: `func(sim)` is called every `every` steps after
/// step `after`, with the simulation at that step (its `step`, `time`, `box`, `state` and
/// `thermo` can be read; it cannot be changed from there). An exception raised by `func`
/// stops the run at that step and is raised by `sim.run`. Appending a bare callable to
/// `sim.operations` is `Callback(func, every=1)`. Not saved in checkpoints.
#[pyclass(frozen, module = "dpd_core")]
pub struct Callback {
    pub func: Py<PyAny>,
    pub every: u64,
    pub after: u64,
    pub core: Core,
}

#[pymethods]
impl Callback {
    /// The operation's name in its simulation (and in its checkpoints); None before it is
    /// appended.
    #[getter]
    fn name(&self) -> Option<String> {
        self.core.name()
    }
    /// Whether it is in a simulation's operations now.
    #[getter]
    fn attached(&self) -> bool {
        self.core.attached()
    }
    /// Its kind, as checkpoints name it.
    #[getter]
    fn kind(&self) -> &'static str {
        CALLBACK_KIND
    }
    #[new]
    #[pyo3(signature = (func, every = 1, after = 0))]
    fn new(func: &Bound<'_, PyAny>, every: i64, after: i64) -> PyResult<Self> {
        if !func.is_callable() {
            return Err(value_error("func", "must be callable"));
        }
        Ok(Self {
            func: func.clone().unbind(),
            every: check_every(every)?,
            after: check_after(after)?,
            core: Core::default(),
        })
    }
    /// The callable.
    #[getter]
    fn func(&self, py: Python<'_>) -> Py<PyAny> {
        self.func.clone_ref(py)
    }
    /// Steps between calls.
    #[getter]
    fn every(&self) -> u64 {
        self.every
    }
    fn __repr__(&self) -> String {
        common_repr(
            "Callback",
            &self.core,
            format!("every={}, after={}", self.every, self.after),
        )
    }
}

/// An operation the simulation holds from its scene (the scene's samplers `rheology`,
/// `diffusion`, `leaks`) or from its checkpoint, known by its name and kind.
#[pyclass(frozen, module = "dpd_core")]
pub struct Operation {
    pub op_name: String,
    pub op_kind: String,
    pub core: Core,
}

#[pymethods]
impl Operation {
    /// Its name in the simulation.
    #[getter]
    fn name(&self) -> String {
        self.op_name.clone()
    }
    /// Its kind (`rheology`, `diffusion`, `leaks`, `gsd`, ...).
    #[getter]
    fn kind(&self) -> String {
        self.op_kind.clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "Operation(name={:?}, kind={:?})",
            self.op_name, self.op_kind
        )
    }
}
