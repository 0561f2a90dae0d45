//! `dpd_core.Simulation`: the library's one simulation type, built from a scene (TOML text,
//! a scene file or a dict) or restored from a checkpoint, run with the GIL released and
//! Ctrl-C honoured at a step boundary; its state as numpy copies, its thermodynamics, its box
//! and its operations.

use crate::convert;
use crate::engine::{
    BoxInfo, CALLBACK_KIND, Callback as CallbackOp, Engine, Fields, Held, Live, MEASURE_KIND,
    MeasureAtEnd, RDF_KIND, Restored, RunContext, SharedOp, State as StateArrays, Thermo, box_of,
    lock, on_engine, positions_by_storage, run_error, set_velocities, state_of, thermo_of,
};
use crate::errors::{OrPy, SceneError, guard, panic_error, to_py, value_error};
use crate::ops::{
    Attachment, Callback, Checkpoint, Core, GSD, Operation, RDF, Rheology, Spec, ThermoLog, XYZ,
    trigger_of,
};
use dpd_core::DpdError;
use dpd_core::bodies::RigidDim;
use dpd_core::geometry::{D2, D3, Dim};
use dpd_core::io::{Checkpoint as RustCheckpoint, TrajectoryFormat};
use dpd_core::scene::Scene;
use dpd_core::simulation::{Operation as RustOperation, Simulation as RustSimulation, Trigger};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use std::any::Any;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};
use std::time::Duration;

/// How often a run looks for a signal (Ctrl-C) while it goes on.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// A DPD simulation in 2D or 3D: particles in a periodic or Lees-Edwards box with a pair
/// force, an integrator, suspended bodies (spring or frozen colloids) and the operations it
/// carries out while it runs (samplers, writers, checkpoints, Python callables).
///
/// Build one from a scene (`from_toml`, `from_scene`, `from_dict`: the schema of the
/// `examples/scenes/*.toml` files, with their validation and one-line errors) or continue a
/// checkpoint (`restore`). `run(steps)` advances it with the GIL released; Ctrl-C raises
/// KeyboardInterrupt within half a second and leaves it at a step boundary, usable and
/// checkpointable.
#[pyclass(frozen, module = "dpd_core", name = "Simulation")]
pub struct PySim {
    engine: Mutex<Engine>,
    ctx: Arc<RunContext>,
    interrupt: Arc<AtomicBool>,
    /// The scene and run index it was built from (for `report`).
    scene: Option<(Scene, usize)>,
    /// The Python objects of its operations, by name.
    py_ops: Mutex<Vec<(String, Py<PyAny>)>>,
    dim: usize,
}

fn running_error() -> PyErr {
    PyRuntimeError::new_err(
        "the simulation is running (this is an operation called from sim.run, or another thread \
         runs it): step, time, dim, box, state and thermo can be read, nothing changed",
    )
}

impl PySim {
    fn new(mut engine: Engine, scene: Option<(Scene, usize)>) -> Self {
        let interrupt = Arc::new(AtomicBool::new(false));
        on_engine!(&mut engine, s => {
            s.set_interrupt(interrupt.clone());
            s.add(MeasureAtEnd);
        });
        let dim = engine.dim();
        Self {
            engine: Mutex::new(engine),
            ctx: Arc::new(RunContext::default()),
            interrupt,
            scene,
            py_ops: Mutex::new(Vec::new()),
            dim,
        }
    }

    /// The engine, unless a run holds it.
    fn engine(&self) -> PyResult<MutexGuard<'_, Engine>> {
        match self.engine.try_lock() {
            Ok(g) => Ok(g),
            Err(TryLockError::WouldBlock) => Err(running_error()),
            Err(TryLockError::Poisoned(_)) => Err(PyRuntimeError::new_err(
                "the simulation was left inconsistent by an internal error",
            )),
        }
    }

    /// `now(engine)`, or, while an operation called from a run looks, `live(state there)`.
    fn read<R>(
        &self,
        live: impl FnOnce(&Live) -> PyResult<R>,
        now: impl FnOnce(&mut Engine) -> PyResult<R>,
    ) -> PyResult<R> {
        match self.engine.try_lock() {
            Ok(mut g) => now(&mut g),
            Err(TryLockError::WouldBlock) => match &*lock(&self.ctx.live) {
                Some(l) => live(l),
                None => Err(running_error()),
            },
            Err(TryLockError::Poisoned(_)) => Err(PyRuntimeError::new_err(
                "the simulation was left inconsistent by an internal error",
            )),
        }
    }

    fn state_arrays(&self, fields: Fields) -> PyResult<StateArrays> {
        self.read(
            |l| Ok(l.state.clone()),
            |e| on_engine!(e, s => state_of(s.particles(), s.boundary(), s.bodies(), fields).py()),
        )
    }

    /// Build the scene's run `run` (its samplers attached, and the files of its `[output]`).
    fn from_scene_value(
        py: Python<'_>,
        mut scene: Scene,
        run: i64,
        threads: Option<i64>,
    ) -> PyResult<Self> {
        if let Some(t) = threads {
            if t < 1 {
                return Err(value_error("threads", format!("{t}: must be at least 1")));
            }
            scene.threads = Some(t as usize);
        }
        scene.validate().py()?;
        let runs = scene.body_counts().py()?.len();
        if run < 0 || run as usize >= runs {
            return Err(value_error(
                "run",
                format!("{run}: the scene has {runs} run(s), 0 to {}", runs - 1),
            ));
        }
        let k = run as usize;
        let built = py.detach(|| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match scene.dim {
                2 => scene.build_run::<D2>(k).map(Engine::D2),
                _ => scene.build_run::<D3>(k).map(Engine::D3),
            }))
        });
        let engine = match built {
            Ok(r) => r.py()?,
            Err(p) => return Err(panic_error(&*p)),
        };
        let sim = Self::new(engine, Some((scene.clone(), k)));
        // the scene's files, as the `run` example attaches them (run K of several at .runK)
        let mut plan = scene.output.plan();
        if runs > 1 {
            plan = plan.for_run(k);
        }
        {
            let mut eng = sim.engine()?;
            if let Some(t) = &plan.trajectory {
                let obj: Py<PyAny> = match TrajectoryFormat::of(t).py()? {
                    TrajectoryFormat::Gsd => {
                        Py::new(py, GSD::restored(t.clone(), plan.trajectory_every))?.into_any()
                    }
                    TrajectoryFormat::Xyz => {
                        Py::new(py, XYZ::restored(t.clone(), plan.trajectory_every))?.into_any()
                    }
                };
                sim.append_op(py, &mut eng, obj.bind(py))?;
            }
            if let Some(l) = &plan.log {
                let cols = dpd_core::io::DEFAULT_THERMO_COLUMNS
                    .iter()
                    .map(|s| s.to_string())
                    .collect();
                let obj =
                    Py::new(py, ThermoLog::restored(l.clone(), plan.log_every, cols))?.into_any();
                sim.append_op(py, &mut eng, obj.bind(py))?;
            }
            if let Some(c) = &plan.checkpoint {
                let obj =
                    Py::new(py, Checkpoint::restored(c.clone(), plan.checkpoint_every))?.into_any();
                sim.append_op(py, &mut eng, obj.bind(py))?;
            }
        }
        Ok(sim)
    }

    /// Append the operation object `obj` (one of the package's, or a callable).
    fn append_op(&self, py: Python<'_>, eng: &mut Engine, obj: &Bound<'_, PyAny>) -> PyResult<()> {
        macro_rules! spec {
            ($t:ty) => {
                if let Ok(o) = obj.cast::<$t>() {
                    let name = attach_spec(eng, o.get())?;
                    lock(&self.py_ops).push((name, obj.clone().unbind()));
                    return Ok(());
                }
            };
        }
        spec!(GSD);
        spec!(XYZ);
        spec!(ThermoLog);
        spec!(Checkpoint);
        spec!(Rheology);
        spec!(RDF);
        let callback: Bound<'_, Callback> = if let Ok(c) = obj.cast::<Callback>() {
            c.clone()
        } else if obj.cast::<Operation>().is_ok() {
            return Err(value_error(
                "op",
                "an Operation stands for one a simulation holds; it cannot be appended again",
            ));
        } else if obj.is_callable() {
            Bound::new(
                py,
                Callback {
                    func: obj.clone().unbind(),
                    every: 1,
                    after: 0,
                    core: Core::default(),
                },
            )?
        } else {
            return Err(PyTypeError::new_err(format!(
                "an operation is GSD, XYZ, ThermoLog, Checkpoint, Rheology, RDF, Callback or a \
                 callable, not {}",
                obj.get_type().name()?
            )));
        };
        let c = callback.get();
        if lock(&c.core.slot).is_some() {
            return Err(value_error(
                "op",
                "this operation was appended to a simulation already",
            ));
        }
        let trigger = Trigger::every(c.every).after(c.after);
        let op = CallbackOp {
            func: c.func.clone_ref(py),
            trigger: trigger.clone(),
            ctx: self.ctx.clone(),
        };
        let name = on_engine!(eng, s => {
            let name = free_name(s, CALLBACK_KIND);
            s.attach(&name, trigger, op).py()?;
            name
        });
        // a callback is not shared: its object keeps only its name
        *lock(&c.core.slot) = Some(Attachment {
            held: None,
            name: name.clone(),
            attached: true,
            shear_rate: 0.0,
        });
        lock(&self.py_ops).push((name, callback.into_any().unbind()));
        Ok(())
    }

    /// The Python objects of the operations, in the order they act (made for those the
    /// simulation holds from its scene).
    fn op_objects(&self, py: Python<'_>, eng: &Engine) -> PyResult<Vec<Py<PyAny>>> {
        let names = on_engine!(eng, s => s.operation_names());
        let mut ops = lock(&self.py_ops);
        let mut out = Vec::new();
        for (name, kind) in names {
            if kind == MEASURE_KIND {
                continue;
            }
            if let Some((_, o)) = ops.iter().find(|(n, _)| *n == name) {
                out.push(o.clone_ref(py));
                continue;
            }
            let o = Py::new(
                py,
                Operation {
                    op_name: name.clone(),
                    op_kind: kind.to_string(),
                    core: Core::default(),
                },
            )?
            .into_any();
            ops.push((name, o.clone_ref(py)));
            out.push(o);
        }
        Ok(out)
    }

    /// Remove the operation object `obj`.
    fn remove_op(&self, eng: &mut Engine, obj: &Bound<'_, PyAny>) -> PyResult<()> {
        let name = {
            let ops = lock(&self.py_ops);
            ops.iter()
                .find(|(_, o)| o.is(obj))
                .map(|(n, _)| n.clone())
                .ok_or_else(|| value_error("op", "not among this simulation's operations"))?
        };
        on_engine!(eng, s => remove_named(s, &name))?;
        lock(&self.py_ops).retain(|(n, _)| *n != name);
        with_core(obj, |core| {
            if let Some(a) = lock(&core.slot).as_mut() {
                a.attached = false;
            }
        });
        Ok(())
    }
}

/// `f` of the [`Core`] of an operation object (None for another object).
fn with_core<R>(obj: &Bound<'_, PyAny>, f: impl FnOnce(&Core) -> R) -> Option<R> {
    macro_rules! try_core {
        ($($t:ty),*) => {$(
            if let Ok(o) = obj.cast::<$t>() {
                return Some(f(&o.get().core));
            }
        )*};
    }
    try_core!(
        GSD, XYZ, ThermoLog, Checkpoint, Rheology, RDF, Callback, Operation
    );
    None
}

/// A name not taken in `s`: `base`, or `base#2`, `base#3`, ...
fn free_name<D: Dim>(s: &RustSimulation<D>, base: &str) -> String {
    let names = s.operation_names();
    let taken = |n: &str| names.iter().any(|(m, _)| m == n);
    if !taken(base) {
        return base.to_string();
    }
    (2..)
        .map(|k| format!("{base}#{k}"))
        .find(|n| !taken(n))
        .unwrap_or_default()
}

/// Attach the operation of `spec` to the engine, shared with its object; returns its name.
fn attach_spec<T: Spec>(eng: &mut Engine, spec: &T) -> PyResult<String> {
    if lock(&spec.core().slot).is_some() {
        return Err(value_error(
            "op",
            "this operation was appended to a simulation already",
        ));
    }
    let (held, name, rate) = match eng {
        Engine::D2(s) => {
            let (a, n, r) = attach_in(s, spec)?;
            (Held::D2(a), n, r)
        }
        Engine::D3(s) => {
            let (a, n, r) = attach_in(s, spec)?;
            (Held::D3(a), n, r)
        }
    };
    *lock(&spec.core().slot) = Some(Attachment {
        held: Some(held),
        name: name.clone(),
        attached: true,
        shear_rate: rate,
    });
    Ok(name)
}

type Shared<D> = Arc<Mutex<Box<dyn RustOperation<D>>>>;

fn attach_in<D: RigidDim, T: Spec>(
    s: &mut RustSimulation<D>,
    spec: &T,
) -> PyResult<(Shared<D>, String, f64)> {
    use dpd_core::boundary::Boundary;
    let op = spec.build::<D>(s)?;
    let trigger = trigger_of(&*op, spec.after());
    let name = free_name(s, op.kind());
    let shared: Shared<D> = Arc::new(Mutex::new(op));
    s.attach(&name, trigger, SharedOp(shared.clone())).py()?;
    let b = s.boundary();
    let rate = if b.sheared() { b.shear_rate() } else { 0.0 };
    Ok((shared, name, rate))
}

/// Remove the operation `name` from `s`, whatever its type among those the package attaches
/// or a scene does.
fn remove_named<D: RigidDim>(s: &mut RustSimulation<D>, name: &str) -> PyResult<()> {
    macro_rules! try_remove {
        ($($t:ty),*) => {$(
            if let Some(h) = s.handle::<$t>(name) {
                s.remove(h).py()?;
                return Ok(());
            }
        )*};
    }
    try_remove!(
        SharedOp<D>,
        CallbackOp,
        dpd_core::rheology::RheologySampler<D>,
        dpd_core::observe::CentreDiffusion<D>,
        dpd_core::observe::LeakCheck
    );
    Err(value_error(
        "op",
        format!("`{name}` is of a kind that cannot be removed from Python"),
    ))
}

/// The Python object of an operation a checkpoint held (kind `kind`, shared as `held`).
fn restored_object(
    py: Python<'_>,
    name: &str,
    kind: &str,
    held: Held,
    rate: f64,
) -> PyResult<Py<PyAny>> {
    macro_rules! any_of {
        ($held:expr, $t2:ty, $t3:ty, $x:ident => $body:expr) => {
            match &$held {
                Held::D2(a) => {
                    let g = lock(a);
                    let any: &dyn Any = &**g;
                    any.downcast_ref::<$t2>().map(|$x| $body)
                }
                Held::D3(a) => {
                    let g = lock(a);
                    let any: &dyn Any = &**g;
                    any.downcast_ref::<$t3>().map(|$x| $body)
                }
            }
        };
    }
    let period = match &held {
        Held::D2(a) => lock(a).trigger().period,
        Held::D3(a) => lock(a).trigger().period,
    }
    .max(1);
    use dpd_core::io::{Checkpointer, GsdTrajectory, ThermoLog as TL};
    let obj: Option<Py<PyAny>> = match kind {
        "gsd" => any_of!(held, GsdTrajectory<D2>, GsdTrajectory<D3>, t => t.path().to_path_buf())
            .map(|p| Py::new(py, GSD::restored(p, period)).map(|o| o.into_any()))
            .transpose()?,
        "thermo-log" => {
            any_of!(held, TL, TL, t => (t.path().map(|p| p.to_path_buf()), t.columns().to_vec()))
                .map(|(p, c)| {
                    Py::new(py, ThermoLog::restored(p.unwrap_or_default(), period, c))
                        .map(|o| o.into_any())
                })
                .transpose()?
        }
        "checkpoint" => any_of!(held, Checkpointer, Checkpointer, t => t.path().to_path_buf())
            .map(|p| Py::new(py, Checkpoint::restored(p, period)).map(|o| o.into_any()))
            .transpose()?,
        "rheology" => Some(Py::new(py, Rheology::restored(period))?.into_any()),
        k if k == RDF_KIND => Some(Py::new(py, RDF::restored(period))?.into_any()),
        _ => None,
    };
    let obj = match obj {
        Some(o) => o,
        None => Py::new(
            py,
            Operation {
                op_name: name.into(),
                op_kind: kind.into(),
                core: Core::default(),
            },
        )?
        .into_any(),
    };
    with_core(obj.bind(py), |core| {
        *lock(&core.slot) = Some(Attachment {
            held: Some(held),
            name: name.into(),
            attached: true,
            shear_rate: rate,
        });
    });
    Ok(obj)
}

fn restore_in<D: Restored>(
    c: &RustCheckpoint,
) -> dpd_core::Result<(RustSimulation<D>, Vec<Shared<D>>)> {
    // nothing restored earlier on this thread is left over
    let _ = D::take();
    let sim = RustSimulation::<D>::from_checkpoint_with(
        c,
        dpd_core::bodies::crate_bodies::<D>,
        crate::engine::restore_registry::<D>,
    );
    let restored = D::take();
    Ok((sim?, restored))
}

/// An `n x dim` array of `v` (handed over, not copied).
fn positions_array<'py>(
    py: Python<'py>,
    n: usize,
    dim: usize,
    v: Vec<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, v).reshape([n, dim])
}

fn thermo_dict<'py>(
    py: Python<'py>,
    t: &Thermo,
    dim: usize,
    step: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", step)?;
    d.set_item("kbt", t.kbt)?;
    d.set_item("kbt_solvent", t.kbt_solvent)?;
    d.set_item("kbt_constituents", t.kbt_constituents)?;
    d.set_item("pressure", t.pressure)?;
    d.set_item(
        "pressure_tensor",
        PyArray1::from_vec(py, t.tensor.clone()).reshape([dim, dim])?,
    )?;
    Ok(d)
}

fn scene_error_from_dict(e: DpdError) -> PyErr {
    match e {
        DpdError::SceneFile { key, message, .. } => Python::attach(|py| {
            let err = SceneError::new_err(format!("<dict>: `{key}`: {message}"));
            let v = err.value(py);
            let _ = v.setattr("path", "<dict>");
            let _ = v.setattr("line", 0);
            let _ = v.setattr("key", key);
            err
        }),
        other => to_py(other),
    }
}

#[pymethods]
impl PySim {
    /// The simulation of a scene given as TOML text (the schema of `examples/scenes/*.toml`;
    /// every key optional, the defaults the paper's 2D fluid). `run` picks the run of a scene
    /// of several `fractions`; `threads` overrides the scene's (results do not depend on it).
    /// The scene's samplers (`rheology`, and with bodies `diffusion` and `leaks`) act after
    /// its equilibration, and its `[output]` files (trajectory, log, checkpoint) are written
    /// (its report files, `json` and `csv`, are the `run` example's: `report()` returns the
    /// report). A bad scene raises `SceneError` (a ValueError) naming the key and its line.
    #[staticmethod]
    #[pyo3(signature = (text, run = 0, threads = None))]
    fn from_toml(py: Python<'_>, text: &str, run: i64, threads: Option<i64>) -> PyResult<Self> {
        guard(|| {
            let scene = Scene::from_toml(text, "<toml>").py()?;
            Self::from_scene_value(py, scene, run, threads)
        })
    }

    /// The simulation of the scene file at `path` (see `from_toml`); a missing file raises
    /// OSError naming it, a bad one SceneError (a ValueError) with its path, line and key.
    #[staticmethod]
    #[pyo3(signature = (path, run = 0, threads = None))]
    fn from_scene(py: Python<'_>, path: PathBuf, run: i64, threads: Option<i64>) -> PyResult<Self> {
        guard(|| {
            let scene = Scene::from_file(&path).py()?;
            Self::from_scene_value(py, scene, run, threads)
        })
    }

    /// The simulation of a scene given as a dict of the scene file's keys (tables as nested
    /// dicts: `{"dim": 2, "fluid": {"kbt": 1.0}, "run": {"steps": 1000}}`; a None value takes
    /// the key's default), checked as a scene file is: a bad one raises SceneError (a
    /// ValueError) naming the key.
    #[staticmethod]
    #[pyo3(signature = (scene, run = 0, threads = None))]
    fn from_dict(
        py: Python<'_>,
        scene: &Bound<'_, PyDict>,
        run: i64,
        threads: Option<i64>,
    ) -> PyResult<Self> {
        guard(|| {
            let table = match convert::to_toml(scene.as_any(), "")? {
                Some(toml::Value::Table(t)) => t,
                _ => toml::Table::new(),
            };
            let text = toml::to_string(&table).map_err(|e| value_error("scene", e))?;
            let scene = Scene::from_toml(&text, "<dict>").map_err(scene_error_from_dict)?;
            Self::from_scene_value(py, scene, run, threads)
        })
    }

    /// The simulation saved in the checkpoint at `path` (by `Checkpoint`, `sim.checkpoint`
    /// or a Rust program, the `run` example's `--checkpoint` among them), rebuilt from the
    /// file alone and continuing it bit for bit: its box, force, integrator and bodies, and
    /// the operations it held (samplers keep their series, writers continue their files after
    /// the checkpoint's step, a checkpointer keeps writing to its file). Python callables
    /// are not saved: append them again. A missing file raises OSError, a damaged or foreign
    /// one ValueError naming it.
    #[staticmethod]
    #[pyo3(signature = (path, threads = None))]
    fn restore(py: Python<'_>, path: PathBuf, threads: Option<i64>) -> PyResult<Self> {
        guard(|| {
            let c = RustCheckpoint::load(&path).py()?;
            let built = py.detach(|| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> dpd_core::Result<_> {
                    Ok(match c.dimension() {
                        2 => {
                            let (s, ops) = restore_in::<D2>(&c)?;
                            (
                                Engine::D2(s),
                                ops.into_iter().map(Held::D2).collect::<Vec<_>>(),
                            )
                        }
                        _ => {
                            let (s, ops) = restore_in::<D3>(&c)?;
                            (
                                Engine::D3(s),
                                ops.into_iter().map(Held::D3).collect::<Vec<_>>(),
                            )
                        }
                    })
                }))
            });
            let (mut engine, held) = match built {
                Ok(r) => r.py()?,
                Err(p) => return Err(panic_error(&*p)),
            };
            if let Some(t) = threads {
                if t < 1 {
                    return Err(value_error("threads", format!("{t}: must be at least 1")));
                }
                on_engine!(&mut engine, s => s.set_threads(t as usize)).py()?;
            }
            let (names, rate) = on_engine!(&engine, s => {
                use dpd_core::boundary::Boundary;
                let b = s.boundary();
                (s.operation_names(), if b.sheared() { b.shear_rate() } else { 0.0 })
            });
            let sim = Self::new(engine, None);
            // the restored operations come in the order of the simulation's (its own first)
            let mut objects = Vec::new();
            for ((name, kind), h) in names.iter().zip(held) {
                objects.push((name.clone(), restored_object(py, name, kind, h, rate)?));
            }
            *lock(&sim.py_ops) = objects;
            Ok(sim)
        })
    }

    /// Run `steps` steps, carrying out every operation at the steps its trigger names. The
    /// GIL is released while it runs; Ctrl-C (SIGINT) raises KeyboardInterrupt within half a
    /// second and leaves the simulation at a step boundary (usable, checkpointable). An
    /// exception raised by a Python operation ends the run at its step and is raised here.
    fn run(slf: &Bound<'_, Self>, steps: i64) -> PyResult<()> {
        let py = slf.py();
        let this = slf.get();
        guard(|| {
            if steps < 0 {
                return Err(value_error("steps", format!("{steps}: must be >= 0")));
            }
            let mut eng = this.engine()?;
            *lock(&this.ctx.current) = Some(slf.clone().into_any().unbind());
            *lock(&this.ctx.error) = None;
            this.interrupt.store(false, Ordering::SeqCst);
            let flag = this.interrupt.clone();
            let engine: &mut Engine = &mut eng;
            let (result, signal) = py.detach(move || run_watched(engine, steps as u64, &flag));
            *lock(&this.ctx.current) = None;
            if let Some(e) = signal {
                return Err(e);
            }
            match result {
                Ok(Ok(())) => Ok(()),
                Ok(Err(e)) => Err(run_error(e, &this.ctx)),
                Err(text) => Err(PyRuntimeError::new_err(format!(
                    "internal error in dpd-core (a Rust panic: {text}); the simulation may be \
                     inconsistent, please report it"
                ))),
            }
        })
    }

    /// Run until the step count reaches `step` (nothing if it has): how a restored run
    /// finishes what it was started for.
    fn run_until(slf: &Bound<'_, Self>, step: i64) -> PyResult<()> {
        let now = slf.get().step()?;
        let steps = (step.max(0) as u64).saturating_sub(now);
        Self::run(slf, steps as i64)
    }

    /// Write a checkpoint of the whole simulation to `path` now (atomically, after flushing
    /// every writer): `Simulation.restore(path)` continues it bit for bit.
    fn checkpoint(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        guard(|| {
            let mut eng = self.engine()?;
            let e: &mut Engine = &mut eng;
            py.detach(|| on_engine!(e, s => s.checkpoint(&path))).py()
        })
    }

    /// What the scene's samplers measured so far, as the `run` example reports it (kBT of the
    /// domain, solvent and constituents, pressure, `P_xy`, viscosity under Lees-Edwards, the
    /// measured shear rate, exclusion radius, diffusion, leaks): a dict of
    /// `{"mean", "stderr", "blocks"}` estimates. Only for a simulation built from a scene.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            let (scene, k) = self.scene.as_ref().ok_or_else(|| {
                PyRuntimeError::new_err("report() needs a simulation built from a scene")
            })?;
            let eng = self.engine()?;
            let report = match &*eng {
                Engine::D2(s) => scene.report(s, *k),
                Engine::D3(s) => scene.report(s, *k),
            }
            .py()?;
            convert::to_python(py, &report)
        })
    }

    /// Steps taken.
    #[getter]
    fn step(&self) -> PyResult<u64> {
        guard(|| self.read(|l| Ok(l.step), |e| Ok(on_engine!(e, s => s.step_count()))))
    }

    /// Simulated time, `step * dt`.
    #[getter]
    fn time(&self) -> PyResult<f64> {
        guard(|| self.read(|l| Ok(l.time), |e| Ok(on_engine!(e, s => s.time()))))
    }

    /// The time step.
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        guard(|| self.read(|l| Ok(l.dt), |e| Ok(on_engine!(e, s => s.dt()))))
    }

    /// The dimension, 2 or 3.
    #[getter]
    fn dim(&self) -> usize {
        self.dim
    }

    /// The number of particles (solvent and constituents).
    #[getter]
    fn n_particles(&self) -> PyResult<usize> {
        guard(|| {
            self.read(
                |l| Ok(l.state.n),
                |e| Ok(on_engine!(e, s => s.particles().len())),
            )
        })
    }

    /// The seed of the pair noise.
    #[getter]
    fn seed(&self) -> PyResult<u64> {
        guard(|| Ok(on_engine!(&*self.engine()?, s => s.seed())))
    }

    /// The threads the steps run on (results do not depend on it); settable.
    #[getter]
    fn threads(&self) -> PyResult<usize> {
        guard(|| Ok(on_engine!(&*self.engine()?, s => s.threads().count())))
    }

    #[setter]
    fn set_threads(&self, n: i64) -> PyResult<()> {
        guard(|| {
            if n < 1 {
                return Err(value_error("threads", format!("{n}: must be at least 1")));
            }
            on_engine!(&mut *self.engine()?, s => s.set_threads(n as usize)).py()
        })
    }

    /// The box: its kind (`periodic` or `lees-edwards`), side lengths, volume, shear rate,
    /// the Lees-Edwards image offset and strain.
    #[getter]
    #[pyo3(name = "box")]
    fn get_box(&self) -> PyResult<SimBox> {
        guard(|| {
            let b = self.read(
                |l| Ok(l.boxinfo.clone()),
                |e| Ok(on_engine!(e, s => box_of(s.boundary()))),
            )?;
            Ok(SimBox { b })
        })
    }

    /// The particles: `state.positions` (N x dim, in the box), `state.velocities` (N x dim),
    /// `state.typeid` (species: 0 solvent, 1 constituent) and `state.body` (the body of each
    /// particle, -1 for solvent), each a fresh numpy copy with row `i` the particle of id
    /// `i`; `state.ids` is `arange(N)`. Set `state.positions` or `state.velocities` to an
    /// N x dim array to change them.
    #[getter]
    fn state(slf: &Bound<'_, Self>) -> State {
        State {
            sim: slf.clone().unbind(),
        }
    }

    /// The thermodynamics of the current state: `kbt` (the whole domain, peculiar velocities),
    /// `kbt_solvent`, `kbt_constituents` (None without bodies), `pressure` (`tr P / d`) and
    /// `pressure_tensor` (numpy, dim x dim; the virial of every force: pairs, tethers,
    /// constraints, measured at the last step of the last run), and `step`.
    #[getter]
    fn thermo<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let (t, step) = self.read(
                |l| Ok((l.thermo.clone(), l.step)),
                |e| Ok(on_engine!(e, s => (thermo_of(s.particles(), s.boundary(), s.measured()), s.step_count()))),
            )?;
            thermo_dict(py, &t, self.dim, step)
        })
    }

    /// The operations, in the order they act: a list-like object; `append` a `GSD`, `XYZ`,
    /// `ThermoLog`, `Checkpoint`, `Rheology`, `RDF`, `Callback` or a callable.
    #[getter]
    fn operations(slf: &Bound<'_, Self>) -> Operations {
        Operations {
            sim: slf.clone().unbind(),
        }
    }

    /// For the tests: append an operation that panics when it acts (the run must raise
    /// RuntimeError, not PanicException, and leave the simulation usable).
    #[pyo3(name = "_append_panicking_operation")]
    fn append_panicking_operation(&self, at_step: u64) -> PyResult<()> {
        guard(|| {
            let mut eng = self.engine()?;
            on_engine!(&mut *eng, s => {
                let name = free_name(s, "python-panic");
                s.attach(&name, Trigger::at(&[at_step]), PanicAt).py()
            })?;
            Ok(())
        })
    }

    fn __repr__(&self) -> String {
        match self.engine() {
            Ok(e) => on_engine!(&*e, s => {
                format!(
                    "Simulation(dim={}, particles={}, box={} {:?}, step={})",
                    self.dim,
                    s.particles().len(),
                    s.boundary().kind(),
                    box_of(s.boundary()).lengths,
                    s.step_count()
                )
            }),
            Err(_) => format!("Simulation(dim={}, running)", self.dim),
        }
    }
}

/// Run `steps` steps of `engine` on a thread of its own while this one looks for signals
/// every [`SIGNAL_POLL`]; a signal's exception sets the interrupt, and the run stops at the
/// next step boundary. Returns the run's result (its panic as text) and the signal's
/// exception, if one came.
fn run_watched(
    engine: &mut Engine,
    steps: u64,
    flag: &AtomicBool,
) -> (Result<dpd_core::Result<()>, String>, Option<PyErr>) {
    std::thread::scope(|scope| {
        let (tx, rx) = channel::<()>();
        let worker = scope.spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(
                || on_engine!(engine, s => s.run(steps)),
            ));
            let _ = tx.send(());
            r.map_err(|p| crate::engine::payload_text(&*p))
        });
        let mut signal = None;
        loop {
            match rx.recv_timeout(SIGNAL_POLL) {
                Ok(()) | Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {
                    if signal.is_none()
                        && let Err(e) = Python::attach(|py| py.check_signals())
                    {
                        signal = Some(e);
                        flag.store(true, Ordering::SeqCst);
                    }
                }
            }
        }
        let result = worker
            .join()
            .unwrap_or_else(|p| Err(crate::engine::payload_text(&*p)));
        (result, signal)
    })
}

/// An operation that panics (for the tests of the panic guard).
#[derive(Debug)]
struct PanicAt;

impl<D: Dim> RustOperation<D> for PanicAt {
    fn trigger(&self) -> Trigger {
        Trigger::default()
    }
    fn kind(&self) -> &'static str {
        "python-panic"
    }
    fn act(
        &mut self,
        s: &dpd_core::simulation::Snapshot<'_, D>,
    ) -> dpd_core::Result<dpd_core::simulation::Flow> {
        panic!("a test operation panicked at step {}", s.step)
    }
}

/// The box of a simulation.
#[pyclass(frozen, module = "dpd_core", name = "Box")]
pub struct SimBox {
    b: BoxInfo,
}

#[pymethods]
impl SimBox {
    /// `periodic` or `lees-edwards`.
    #[getter]
    fn kind(&self) -> String {
        self.b.kind.clone()
    }
    /// The dimension.
    #[getter]
    fn dim(&self) -> usize {
        self.b.dim
    }
    /// The side lengths (numpy, dim).
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.b.lengths.clone())
    }
    /// Side along x.
    #[getter(Lx)]
    fn lx(&self) -> f64 {
        self.b.lengths[0]
    }
    /// Side along y.
    #[getter(Ly)]
    fn ly(&self) -> f64 {
        self.b.lengths[1]
    }
    /// Side along z (0 in 2D, as HOOMD's 2D boxes).
    #[getter(Lz)]
    fn lz(&self) -> f64 {
        self.b.lengths.get(2).copied().unwrap_or(0.0)
    }
    /// Area (2D) or volume (3D).
    #[getter]
    fn volume(&self) -> f64 {
        self.b.volume
    }
    /// The shear rate `dv_x / dy` (0 in a periodic box).
    #[getter]
    fn shear_rate(&self) -> f64 {
        self.b.shear_rate
    }
    /// The Lees-Edwards image offset now, in `[-L_x/2, L_x/2)` (0 when periodic).
    #[getter]
    fn image_offset(&self) -> f64 {
        self.b.image_offset
    }
    /// The tilt `xy = offset / L_y` of the equivalent triclinic box (HOOMD's, GSD's).
    #[getter]
    fn xy(&self) -> f64 {
        self.b.image_offset / self.b.lengths[1]
    }
    /// The accumulated strain (0 when periodic).
    #[getter]
    fn strain(&self) -> f64 {
        self.b.strain
    }
    fn __repr__(&self) -> String {
        format!(
            "Box(kind={:?}, lengths={:?}, shear_rate={})",
            self.b.kind, self.b.lengths, self.b.shear_rate
        )
    }
}

/// The particles of a simulation (`sim.state`): every read is a fresh numpy copy, row `i`
/// the particle of id `i`.
#[pyclass(frozen, module = "dpd_core")]
pub struct State {
    sim: Py<PySim>,
}

#[pymethods]
impl State {
    /// Positions, float64 N x dim, wrapped into the box. Settable: an N x dim array of
    /// positions inside the box (the forces are computed afresh there; a frozen body places
    /// its constituents rigidly again).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let s = self.sim.get().state_arrays(Fields {
                positions: true,
                velocities: false,
                labels: false,
            })?;
            positions_array(py, s.n, s.dim, s.positions)
        })
    }

    #[setter]
    fn set_positions(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let sim = self.sim.get();
            let mut eng = sim.engine()?;
            let given = array_of(py, value, "positions", eng_n(&eng), sim.dim)?;
            let e: &mut Engine = &mut eng;
            let r = py.detach(|| {
                on_engine!(e, s => {
                    let storage = positions_by_storage(s.particles(), &given)?;
                    s.set_positions(&storage)
                })
            });
            r.map_err(|e| match e {
                DpdError::ParticleOutsideBox { index, position } => value_error(
                    "positions",
                    format!(
                        "particle {index} at {position} is outside the box [0, L) or not finite"
                    ),
                ),
                other => to_py(other),
            })
        })
    }

    /// Velocities, float64 N x dim (of the images in the box: under Lees-Edwards a particle
    /// across a sliding face moves with the image velocity). Settable: an N x dim array of
    /// finite velocities.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let s = self.sim.get().state_arrays(Fields {
                positions: false,
                velocities: true,
                labels: false,
            })?;
            positions_array(py, s.n, s.dim, s.velocities)
        })
    }

    #[setter]
    fn set_velocities(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let sim = self.sim.get();
            let mut eng = sim.engine()?;
            let given = array_of(py, value, "velocities", eng_n(&eng), sim.dim)?;
            on_engine!(&mut *eng, s => set_velocities(s, &given)).py()
        })
    }

    /// Particle ids, uint32 N (`arange(N)`: the rows of every array are by id).
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        guard(|| {
            let n = self.sim.get().n_particles()? as u32;
            Ok(PyArray1::from_vec(py, (0..n).collect()))
        })
    }

    /// Type ids (species), uint32 N: 0 solvent, 1 a body's constituent.
    #[getter]
    fn typeid<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        guard(|| {
            let s = self.sim.get().state_arrays(Fields {
                positions: false,
                velocities: false,
                labels: true,
            })?;
            Ok(PyArray1::from_vec(py, s.typeid))
        })
    }

    /// The body of each particle, int32 N: -1 for solvent, `k` for a constituent of body `k`.
    #[getter]
    fn body<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        guard(|| {
            let s = self.sim.get().state_arrays(Fields {
                positions: false,
                velocities: false,
                labels: true,
            })?;
            Ok(PyArray1::from_vec(py, s.body))
        })
    }

    /// Number of particles.
    #[getter]
    fn n(&self) -> PyResult<usize> {
        self.sim.get().n_particles()
    }

    /// Every array at once (one pass): a dict of `positions`, `velocities`, `ids`, `typeid`,
    /// `body`.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let s = self.sim.get().state_arrays(Fields::ALL)?;
            let d = PyDict::new(py);
            let (n, dim) = (s.n, s.dim);
            d.set_item("positions", positions_array(py, n, dim, s.positions)?)?;
            d.set_item("velocities", positions_array(py, n, dim, s.velocities)?)?;
            d.set_item("ids", PyArray1::from_vec(py, (0..n as u32).collect()))?;
            d.set_item("typeid", PyArray1::from_vec(py, s.typeid))?;
            d.set_item("body", PyArray1::from_vec(py, s.body))?;
            Ok(d)
        })
    }

    fn __repr__(&self) -> String {
        match self.sim.get().n_particles() {
            Ok(n) => format!("State(n={n}, dim={})", self.sim.get().dim),
            Err(_) => "State(...)".into(),
        }
    }
}

fn eng_n(e: &Engine) -> usize {
    on_engine!(e, s => s.particles().len())
}

/// `value` as an `n x dim` float64 array (row-major), or a ValueError naming `name`.
fn array_of(
    py: Python<'_>,
    value: &Bound<'_, PyAny>,
    name: &str,
    n: usize,
    dim: usize,
) -> PyResult<Vec<f64>> {
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("ascontiguousarray", (value, "float64"))
        .map_err(|e| value_error(name, format!("not an array of numbers ({e})")))?;
    let arr: PyReadonlyArray2<'_, f64> = arr.extract().map_err(|_| {
        value_error(
            name,
            format!("must be a 2-dimensional array of shape ({n}, {dim})"),
        )
    })?;
    if arr.shape() != [n, dim] {
        return Err(value_error(
            name,
            format!("has shape {:?}, expected ({n}, {dim})", arr.shape()),
        ));
    }
    Ok(arr.as_slice()?.to_vec())
}

/// The operations of a simulation (`sim.operations`), in the order they act: `append`,
/// `extend`, `remove`, `clear`, `len()`, iteration, `ops[i]` and `ops["name"]`.
#[pyclass(frozen, module = "dpd_core")]
pub struct Operations {
    sim: Py<PySim>,
}

#[pymethods]
impl Operations {
    /// Add `op` (a `GSD`, `XYZ`, `ThermoLog`, `Checkpoint`, `Rheology`, `RDF`, `Callback`, or
    /// a callable `f(sim)` called every step) after the operations already there. A saved
    /// state of the same name waiting from a restore is loaded into it.
    fn append(&self, py: Python<'_>, op: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let sim = self.sim.get();
            let mut eng = sim.engine()?;
            sim.append_op(py, &mut eng, op)
        })
    }

    /// Append each of `ops`.
    fn extend(&self, py: Python<'_>, ops: &Bound<'_, PyAny>) -> PyResult<()> {
        for op in ops.try_iter()? {
            self.append(py, &op?)?;
        }
        Ok(())
    }

    /// Remove `op` (it keeps what it measured: a removed `Rheology` still answers).
    fn remove(&self, op: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let sim = self.sim.get();
            let mut eng = sim.engine()?;
            sim.remove_op(&mut eng, op)
        })
    }

    /// Remove every operation.
    fn clear(&self, py: Python<'_>) -> PyResult<()> {
        guard(|| {
            let sim = self.sim.get();
            let mut eng = sim.engine()?;
            for o in sim.op_objects(py, &eng)? {
                sim.remove_op(&mut eng, o.bind(py))?;
            }
            Ok(())
        })
    }

    /// The names of the operations, in order.
    fn names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        guard(|| {
            let sim = self.sim.get();
            let eng = sim.engine()?;
            let objs = sim.op_objects(py, &eng)?;
            let ops = lock(&sim.py_ops);
            Ok(objs
                .iter()
                .filter_map(|o| ops.iter().find(|(_, p)| p.is(o)).map(|(n, _)| n.clone()))
                .collect())
        })
    }

    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        guard(|| {
            let sim = self.sim.get();
            let eng = sim.engine()?;
            Ok(sim.op_objects(py, &eng)?.len())
        })
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            let sim = self.sim.get();
            let eng = sim.engine()?;
            let list = PyList::new(py, sim.op_objects(py, &eng)?)?;
            Ok(list.as_any().try_iter()?.into_any())
        })
    }

    fn __getitem__(&self, py: Python<'_>, key: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        guard(|| {
            let sim = self.sim.get();
            let eng = sim.engine()?;
            let objs = sim.op_objects(py, &eng)?;
            if key.is_instance_of::<PyString>() {
                let name: String = key.extract()?;
                let ops = lock(&sim.py_ops);
                return ops
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, o)| o.clone_ref(py))
                    .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(name));
            }
            let i: isize = key.extract()?;
            let n = objs.len() as isize;
            let k = if i < 0 { i + n } else { i };
            if k < 0 || k >= n {
                return Err(PyIndexError::new_err("operation index out of range"));
            }
            Ok(objs[k as usize].clone_ref(py))
        })
    }

    fn __contains__(&self, py: Python<'_>, op: &Bound<'_, PyAny>) -> PyResult<bool> {
        guard(|| {
            let sim = self.sim.get();
            let eng = sim.engine()?;
            Ok(sim.op_objects(py, &eng)?.iter().any(|o| o.is(op)))
        })
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mut parts = Vec::new();
        for o in self.__iter__(py)?.try_iter()? {
            parts.push(o?.repr()?.to_string());
        }
        Ok(format!("Operations([{}])", parts.join(", ")))
    }
}
