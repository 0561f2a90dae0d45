"""The library's study drivers, returning plain dicts and numpy arrays.

- ``temperature_study``: paper Fig. 5, the kBT of sheared suspensions against their area
  fraction, every body model.
- ``viscosity_study`` and ``relative``: paper Fig. 6, the viscosity of sheared suspensions
  and its reduction (relative viscosity against the fluid, errors propagated, and the
  hydrodynamic radius from the dilute Einstein slope).
- ``run_scene``: every run of a scene and its reduction, as the Rust ``run`` example does;
  ``calibrate_hydrodynamic_radius`` runs a calibration scene (``examples/scenes/calibration``)
  and returns its r_h.
- ``hydrodynamic_radius``: the dilute fit alone; ``ring_for_hydrodynamic_radius``: the
  calibrated ring of a chosen r_h.

These run for as long as their lengths ask (the GIL is released; Ctrl-C is seen when they
return).
"""

from ._core import (
    hydrodynamic_radius,
    relative,
    ring_for_hydrodynamic_radius,
    run_scene,
    temperature_study,
    viscosity_study,
)

__all__ = [
    "calibrate_hydrodynamic_radius",
    "hydrodynamic_radius",
    "percent_error",
    "relative",
    "ring_for_hydrodynamic_radius",
    "run_scene",
    "temperature_study",
    "viscosity_study",
]


def calibrate_hydrodynamic_radius(scene, steps=None, equilibrate=None, seed=None, threads=None):
    """The hydrodynamic radius a calibration scene measures (the fluid and dilute suspensions
    under shear, r_h from the Einstein slope): a dict of ``radius``, ``radius_stderr``,
    ``slope``, ``slope_stderr``, ``points`` and ``report`` (the whole ``run_scene`` report).
    Raises ValueError when the fit gives no radius (it says why)."""
    report = run_scene(scene, steps=steps, equilibrate=equilibrate, seed=seed, threads=threads)
    fit = report.get("hydrodynamic")
    if fit is None:
        why = report.get("hydrodynamic_failure") or "the scene is not a calibration (Lees-Edwards, fractions, a radius)"
        raise ValueError(f"no hydrodynamic radius: {why}")
    return dict(fit, report=report)


def percent_error(value, stderr, target):
    """``100 (value - target) / target`` and its standard error: a pair."""
    return 100.0 * (value - target) / target, 100.0 * stderr / target
