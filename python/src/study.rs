//! The library's study drivers: the paper's Fig. 5 (kBT of sheared suspensions against their
//! area fraction) and Fig. 6 (their viscosity, relative to the fluid, with the hydrodynamic
//! radius from the dilute slope), a whole scene's runs and reduction (the r_h calibrations
//! of `examples/scenes/calibration/`), the dilute fit itself and the calibrated ring of a
//! chosen r_h. Each returns plain dicts and numpy arrays.

use crate::convert::{from_python, to_python, to_toml};
use crate::errors::{OrPy, panic_error, value_error};
use dpd_core::bodies::{BodyModel, LayoutKind, SiteLayout};
use dpd_core::geometry::D2;
use dpd_core::observe::Estimate;
use dpd_core::rheology::DilutePoint;
use dpd_core::scene::Scene;
use dpd_core::study::{self, EtaPoint, Suspensions};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Run `f` with the GIL released, a panic as RuntimeError.
fn detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> dpd_core::Result<T> + Send,
) -> PyResult<T> {
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(r) => r.py(),
        Err(p) => Err(panic_error(&*p)),
    }
}

fn positive_u64(name: &str, x: i64) -> PyResult<u64> {
    if x < 1 {
        return Err(value_error(name, format!("{x}: must be at least 1")));
    }
    Ok(x as u64)
}

#[allow(clippy::too_many_arguments)]
fn suspensions(
    steps: i64,
    equilibrate: i64,
    seed: u64,
    box_length: f64,
    stiffness: f64,
    layout: &str,
    every: i64,
    blocks: i64,
    threads: Option<i64>,
) -> PyResult<Suspensions> {
    let mut s = Suspensions::paper(positive_u64("steps", steps)?, seed);
    if equilibrate < 0 {
        return Err(value_error(
            "equilibrate",
            format!("{equilibrate}: must be >= 0"),
        ));
    }
    s.equilibrate = equilibrate as u64;
    if !(box_length.is_finite() && box_length > 0.0) {
        return Err(value_error(
            "box",
            format!("{box_length}: must be finite and > 0"),
        ));
    }
    s.box_length = box_length;
    if !(stiffness.is_finite() && stiffness > 0.0) {
        return Err(value_error(
            "stiffness",
            format!("{stiffness}: must be finite and > 0"),
        ));
    }
    s.stiffness = stiffness;
    s.shape = layout.parse::<LayoutKind>().py()?;
    s.every = positive_u64("every", every)?;
    if blocks < 2 {
        return Err(value_error(
            "blocks",
            format!("{blocks}: a standard error needs at least 2 blocks"),
        ));
    }
    s.blocks = blocks as usize;
    if let Some(t) = threads {
        s.threads = Some(positive_u64("threads", t)? as usize);
    }
    Ok(s)
}

fn column<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, name: &str, v: Vec<f64>) -> PyResult<()> {
    d.set_item(name, PyArray1::from_vec(py, v))
}

fn se(e: &Estimate) -> f64 {
    e.stderr.unwrap_or(f64::NAN)
}

/// Paper Fig. 5: the kBT of sheared suspensions (the paper's box and rate 0.05) of every
/// model at every area fraction (phi from the exclusion radius `r_eff`), the fluid run once.
/// Returns a dict: `rows` (one dict per run: phi, n_colloids, model, kbt_target and the
/// domain's, solvent's and constituents' kBT as `{"mean", "stderr", "blocks"}`) and numpy
/// columns `phi`, `n_colloids`, `domain`, `domain_stderr`, `solvent`, `solvent_stderr`,
/// `constituents`, `constituents_stderr`, `error_percent`, `error_percent_stderr` (the
/// domain's kBT error in per cent), and `model` (a list). Runs side by side on the cores;
/// the GIL is released (Ctrl-C is seen when it returns).
#[pyfunction]
#[pyo3(signature = (kbt = 1.0, r_eff = 0.38, models = vec!["spring".to_string(), "spring-newton-euler".to_string(), "frozen".to_string()],
    phis = vec![0.0, 0.05, 0.1, 0.2, 0.3, 0.4], steps = 10_000, equilibrate = 2000, seed = 1, box_length = 10.0,
    stiffness = 3000.0, layout = "paper", every = 10, blocks = 20, threads = None))]
#[allow(clippy::too_many_arguments)]
pub fn temperature_study<'py>(
    py: Python<'py>,
    kbt: f64,
    r_eff: f64,
    models: Vec<String>,
    phis: Vec<f64>,
    steps: i64,
    equilibrate: i64,
    seed: u64,
    box_length: f64,
    stiffness: f64,
    layout: &str,
    every: i64,
    blocks: i64,
    threads: Option<i64>,
) -> PyResult<Bound<'py, PyDict>> {
    crate::errors::guard(|| {
        let s = suspensions(
            steps,
            equilibrate,
            seed,
            box_length,
            stiffness,
            layout,
            every,
            blocks,
            threads,
        )?;
        let models: Vec<BodyModel> = models
            .iter()
            .map(|m| m.parse::<BodyModel>())
            .collect::<dpd_core::Result<_>>()
            .py()?;
        let rows = detached(py, || {
            study::temperature_study(&s, kbt, r_eff, &models, &phis)
        })?;
        let d = PyDict::new(py);
        d.set_item("rows", to_python(py, &rows)?)?;
        column(py, &d, "phi", rows.iter().map(|r| r.phi).collect())?;
        column(
            py,
            &d,
            "n_colloids",
            rows.iter().map(|r| r.n_colloids as f64).collect(),
        )?;
        column(
            py,
            &d,
            "domain",
            rows.iter().map(|r| r.domain.mean).collect(),
        )?;
        column(
            py,
            &d,
            "domain_stderr",
            rows.iter().map(|r| se(&r.domain)).collect(),
        )?;
        column(
            py,
            &d,
            "solvent",
            rows.iter().map(|r| r.solvent.mean).collect(),
        )?;
        column(
            py,
            &d,
            "solvent_stderr",
            rows.iter().map(|r| se(&r.solvent)).collect(),
        )?;
        column(
            py,
            &d,
            "constituents",
            rows.iter().map(|r| r.constituents.mean).collect(),
        )?;
        column(
            py,
            &d,
            "constituents_stderr",
            rows.iter().map(|r| se(&r.constituents)).collect(),
        )?;
        let errors: Vec<(f64, Option<f64>)> = rows
            .iter()
            .map(|r| study::percent_error(r.domain, r.kbt_target))
            .collect();
        column(
            py,
            &d,
            "error_percent",
            errors.iter().map(|e| e.0).collect(),
        )?;
        column(
            py,
            &d,
            "error_percent_stderr",
            errors.iter().map(|e| e.1.unwrap_or(f64::NAN)).collect(),
        )?;
        d.set_item(
            "model",
            rows.iter().map(|r| r.model.name()).collect::<Vec<_>>(),
        )?;
        Ok(d)
    })
}

/// Paper Fig. 6, the runs: the viscosity `eta = -<P_xy> / rate` of sheared suspensions of
/// `model` at every kBT (its exclusion radius `r_eff[k]`), rate and area fraction (phi = 0,
/// the fluid, is always run: the reference). Returns a dict: `points` (one dict per run: kbt,
/// rate, model, n_colloids, r_eff, eta, kbt_domain, rate_measured), which `relative` reduces,
/// and numpy columns `kbt`, `rate`, `n_colloids`, `r_eff`, `eta`, `eta_stderr`.
#[pyfunction]
#[pyo3(signature = (model = "spring", kbts = vec![1.0], rates = vec![0.1], phis = vec![0.0, 0.05, 0.1],
    r_eff = vec![0.38], steps = 10_000, equilibrate = 2000, seed = 1, box_length = 10.0, stiffness = 3000.0,
    layout = "paper", every = 10, blocks = 20, threads = None, reference_factor = 1))]
#[allow(clippy::too_many_arguments)]
pub fn viscosity_study<'py>(
    py: Python<'py>,
    model: &str,
    kbts: Vec<f64>,
    rates: Vec<f64>,
    phis: Vec<f64>,
    r_eff: Vec<f64>,
    steps: i64,
    equilibrate: i64,
    seed: u64,
    box_length: f64,
    stiffness: f64,
    layout: &str,
    every: i64,
    blocks: i64,
    threads: Option<i64>,
    reference_factor: i64,
) -> PyResult<Bound<'py, PyDict>> {
    crate::errors::guard(|| {
        let mut s = suspensions(
            steps,
            equilibrate,
            seed,
            box_length,
            stiffness,
            layout,
            every,
            blocks,
            threads,
        )?;
        s.reference_factor = positive_u64("reference_factor", reference_factor)?;
        let model = model.parse::<BodyModel>().py()?;
        let points = detached(py, || {
            study::viscosity_study(&s, model, &kbts, &rates, &phis, &r_eff)
        })?;
        let d = PyDict::new(py);
        d.set_item("points", to_python(py, &points)?)?;
        column(py, &d, "kbt", points.iter().map(|p| p.kbt).collect())?;
        column(py, &d, "rate", points.iter().map(|p| p.rate).collect())?;
        column(
            py,
            &d,
            "n_colloids",
            points.iter().map(|p| p.n_colloids as f64).collect(),
        )?;
        column(py, &d, "r_eff", points.iter().map(|p| p.r_eff).collect())?;
        column(py, &d, "eta", points.iter().map(|p| p.eta.mean).collect())?;
        column(
            py,
            &d,
            "eta_stderr",
            points.iter().map(|p| se(&p.eta)).collect(),
        )?;
        Ok(d)
    })
}

/// Paper Fig. 6, the reduction: the relative viscosity of every point of `points` (the
/// `points` of `viscosity_study`, or a list of such dicts) against the fluid at its kBT and
/// rate, errors propagated, and per kBT and rate the hydrodynamic radius from the Einstein
/// slope of the points with `phi_ex <= dilute_max` (`phi_h` filled where it is known to
/// better than 50 %). `area` is the box's. Returns a dict: `relative` (dicts: p, phi_ex,
/// phi_h, eta_r, eta_r_stderr), `radii` (dicts: kbt, rate, r_eff, fit (`{"Ok": [r_h,
/// stderr]}` or `{"Err": why}`), phi_ex_max, points, unused) and numpy columns `phi_ex`,
/// `phi_h` (NaN where unknown), `eta_r`, `eta_r_stderr`.
#[pyfunction]
#[pyo3(signature = (points, area = 100.0, dilute_max = 0.12))]
pub fn relative<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    area: f64,
    dilute_max: f64,
) -> PyResult<Bound<'py, PyDict>> {
    crate::errors::guard(|| {
        let points: Vec<EtaPoint> = if let Ok(d) = points.cast::<PyDict>() {
            match d.get_item("points")? {
                Some(p) => from_python(&p, "points")?,
                None => return Err(value_error("points", "a dict without `points`")),
            }
        } else {
            from_python(points, "points")?
        };
        let (rel, radii) = study::relative(&points, area, dilute_max).py()?;
        let d = PyDict::new(py);
        d.set_item("relative", to_python(py, &rel)?)?;
        d.set_item("radii", to_python(py, &radii)?)?;
        column(py, &d, "phi_ex", rel.iter().map(|r| r.phi_ex).collect())?;
        column(
            py,
            &d,
            "phi_h",
            rel.iter().map(|r| r.phi_h.unwrap_or(f64::NAN)).collect(),
        )?;
        column(py, &d, "eta_r", rel.iter().map(|r| r.eta_r).collect())?;
        column(
            py,
            &d,
            "eta_r_stderr",
            rel.iter()
                .map(|r| r.eta_r_stderr.unwrap_or(f64::NAN))
                .collect(),
        )?;
        Ok(d)
    })
}

/// The hydrodynamic radius from the dilute Einstein slope: `points` are the suspensions'
/// `(n_bodies, eta, eta_stderr)`, `eta0` the fluid's `(eta, stderr)`, in a box of `volume`
/// (area in 2D) and dimension `dim`. Returns a dict: `radius`, `radius_stderr`, `slope`,
/// `slope_stderr`, `points`.
#[pyfunction]
#[pyo3(signature = (points, eta0, volume = 100.0, dim = 2))]
pub fn hydrodynamic_radius<'py>(
    py: Python<'py>,
    points: Vec<(usize, f64, f64)>,
    eta0: (f64, f64),
    volume: f64,
    dim: usize,
) -> PyResult<Bound<'py, PyAny>> {
    crate::errors::guard(|| {
        let est = |mean: f64, stderr: f64| Estimate {
            mean,
            stderr: (!stderr.is_nan()).then_some(stderr),
            blocks: 0,
        };
        let pts: Vec<DilutePoint> = points
            .iter()
            .map(|&(n, eta, s)| DilutePoint {
                n_bodies: n,
                eta: est(eta, s),
            })
            .collect();
        let fit =
            dpd_core::rheology::hydrodynamic_radius(dim, volume, &pts, est(eta0.0, eta0.1)).py()?;
        to_python(py, &fit)
    })
}

/// Run every run of a scene (a scene file's path, TOML text, or a dict of its keys) as the
/// `run` example does, and return its report: `runs` (one dict per run: n_bodies, fraction,
/// kbt, pressure, viscosity, relative_viscosity, exclusion_radius, ... as `{"mean",
/// "stderr", "blocks"}`), `hydrodynamic` (the dilute fit of r_h: radius, radius_stderr,
/// slope, points; the calibration scenes' result) or `hydrodynamic_failure`, and `summary`
/// (text). `steps`, `equilibrate`, `seed` and `threads` override the scene's.
#[pyfunction]
#[pyo3(signature = (scene, steps = None, equilibrate = None, seed = None, threads = None))]
pub fn run_scene<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    steps: Option<i64>,
    equilibrate: Option<i64>,
    seed: Option<u64>,
    threads: Option<i64>,
) -> PyResult<Bound<'py, PyAny>> {
    crate::errors::guard(|| {
        let mut sc = if let Ok(d) = scene.cast::<PyDict>() {
            let table = match to_toml(d.as_any(), "")? {
                Some(toml::Value::Table(t)) => t,
                _ => toml::Table::new(),
            };
            let text = toml::to_string(&table).map_err(|e| value_error("scene", e))?;
            Scene::from_toml(&text, "<dict>").py()?
        } else if scene.is_instance_of::<PyString>() && {
            let t: String = scene.extract()?;
            t.contains('\n') || t.contains('=')
        } {
            let t: String = scene.extract()?;
            Scene::from_toml(&t, "<toml>").py()?
        } else {
            let p: std::path::PathBuf = scene.extract()?;
            Scene::from_file(&p).py()?
        };
        if let Some(n) = steps {
            sc.run.steps = positive_u64("steps", n)?;
        }
        if let Some(n) = equilibrate {
            if n < 0 {
                return Err(value_error("equilibrate", format!("{n}: must be >= 0")));
            }
            sc.run.equilibrate = n as u64;
        }
        if let Some(s) = seed {
            sc.seed = s;
        }
        if let Some(t) = threads {
            sc.threads = Some(positive_u64("threads", t)? as usize);
        }
        // the files are the scene's own ([output]); a program writes json and csv itself
        let plan = sc.output.plan();
        let report = detached(py, || {
            let quiet: dpd_core::scene::ProgressFn = std::sync::Arc::new(|_| {});
            sc.run_with(&plan, &quiet)
        })?;
        let out = to_python(py, &report)?;
        out.set_item("summary", report.summary())?;
        Ok(out)
    })
}

/// The calibrated ring (2D, the paper's fluid at kBT = 1) whose hydrodynamic radius is
/// `r_h`: a dict of `sites`, `ring_radius` and `layout` (the scene's `bodies.layout` name,
/// `ring:N:R`).
#[pyfunction]
pub fn ring_for_hydrodynamic_radius<'py>(
    py: Python<'py>,
    r_h: f64,
) -> PyResult<Bound<'py, PyDict>> {
    crate::errors::guard(|| {
        let (layout, radius) = SiteLayout::<D2>::with_hydrodynamic_radius(r_h).py()?;
        let d = PyDict::new(py);
        d.set_item("sites", layout.len())?;
        d.set_item("ring_radius", radius)?;
        d.set_item("layout", format!("ring:{}:{}", layout.len(), radius))?;
        Ok(d)
    })
}
