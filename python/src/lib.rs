//! `dpd_core._core`: the Python extension module of dpd-core (re-exported by the package
//! `dpd_core`). Every entry point runs under [`errors::guard`], so a Rust panic reaches Python
//! as a `RuntimeError`, never as `PanicException`; the library's errors become `ValueError`
//! (a bad value, naming the parameter; a bad file, naming it), `OSError` (the operating
//! system's refusal), `SceneError` (a `ValueError`: a bad scene, with its key and line) and
//! `UnstableError` (a `RuntimeError`: a run that blew up).

mod convert;
mod engine;
mod errors;
mod ops;
mod sim;
mod study;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<sim::PySim>()?;
    m.add_class::<sim::State>()?;
    m.add_class::<sim::SimBox>()?;
    m.add_class::<sim::Operations>()?;
    m.add_class::<ops::GSD>()?;
    m.add_class::<ops::XYZ>()?;
    m.add_class::<ops::ThermoLog>()?;
    m.add_class::<ops::Checkpoint>()?;
    m.add_class::<ops::Rheology>()?;
    m.add_class::<ops::RDF>()?;
    m.add_class::<ops::Callback>()?;
    m.add_class::<ops::Operation>()?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("UnstableError", py.get_type::<errors::UnstableError>())?;
    m.add_function(wrap_pyfunction!(study::temperature_study, m)?)?;
    m.add_function(wrap_pyfunction!(study::viscosity_study, m)?)?;
    m.add_function(wrap_pyfunction!(study::relative, m)?)?;
    m.add_function(wrap_pyfunction!(study::hydrodynamic_radius, m)?)?;
    m.add_function(wrap_pyfunction!(study::run_scene, m)?)?;
    m.add_function(wrap_pyfunction!(study::ring_for_hydrodynamic_radius, m)?)?;
    m.add_function(wrap_pyfunction!(panic_for_tests, m)?)?;
    Ok(())
}

/// For the tests: a Rust panic inside an entry point (it must reach Python as RuntimeError,
/// not PanicException).
#[pyfunction]
#[pyo3(name = "_panic_for_tests")]
fn panic_for_tests(message: &str) -> PyResult<()> {
    errors::guard(|| panic!("{message}"))
}
