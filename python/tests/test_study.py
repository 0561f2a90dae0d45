"""The study drivers from Python: plain dicts and numpy arrays."""

import math

import numpy as np
import pytest

import dpd_core
from dpd_core import study
from conftest import ROOT


def test_fig5_temperature_study_returns_columns():
    out = study.temperature_study(models=["spring", "frozen"], phis=[0.0, 0.05], steps=200,
                                  equilibrate=100, blocks=4)
    # the fluid once, then each model at phi = 0.05
    assert len(out["rows"]) == 4 and out["model"] == ["spring", "spring", "frozen", "frozen"]
    for k in ("phi", "n_colloids", "domain", "domain_stderr", "solvent", "constituents", "error_percent"):
        assert isinstance(out[k], np.ndarray) and out[k].shape == (4,), k
    assert out["n_colloids"][0] == 0 and out["n_colloids"][1] > 0
    assert np.all(np.abs(out["domain"] - 1.0) < 0.3)
    assert out["rows"][1]["domain"]["mean"] == out["domain"][1]


def test_fig6_viscosity_study_and_its_reduction():
    pts = study.viscosity_study(model="frozen", kbts=[1.0], rates=[0.5], phis=[0.0, 0.05],
                                r_eff=[0.38], steps=300, equilibrate=100, blocks=4)
    n = round(0.05 * 100 / (math.pi * 0.38**2))
    assert list(pts["n_colloids"]) == [0, n]
    assert np.all(np.isfinite(pts["eta"])) and np.all(pts["eta_stderr"] > 0)
    rel = study.relative(pts, area=100.0)
    assert rel["eta_r"][0] == 1.0 and rel["eta_r_stderr"][0] == 0.0
    assert np.isfinite(rel["eta_r"][1]) and rel["phi_ex"][1] == pytest.approx(n * math.pi * 0.38**2 / 100)
    assert len(rel["radii"]) == 1 and rel["radii"][0]["points"] == 1
    # the points round-trip through plain dicts
    again = study.relative(pts["points"], area=100.0)
    assert np.array_equal(again["eta_r"], rel["eta_r"])


def test_the_dilute_fit_recovers_a_known_radius():
    area, r_h = 100.0, 0.3
    point = lambda n: (n, 3.0 * (1 + 2 * n * math.pi * r_h**2 / area), 0.0)
    fit = study.hydrodynamic_radius([point(10), point(20)], (3.0, 0.0), volume=area, dim=2)
    assert fit["radius"] == pytest.approx(r_h, abs=1e-12) and fit["points"] == 2
    with pytest.raises(ValueError, match="eta0"):
        study.hydrodynamic_radius([point(10)], (0.0, 0.0))


def test_the_calibrated_ring_and_a_calibration_scene():
    ring = study.ring_for_hydrodynamic_radius(0.4)
    assert ring["sites"] >= 3 and ring["layout"].startswith("ring:")
    with pytest.raises(ValueError, match="hydrodynamic_radius"):
        study.ring_for_hydrodynamic_radius(5.0)
    # the calibration scene of examples/scenes/calibration at a tiny length: a radius comes out
    scene = ROOT / "examples/scenes/calibration/ring_r0.5.toml"
    text = scene.read_text().split("[output]")[0]  # not its json/csv files
    report = study.run_scene(text, steps=2000, equilibrate=200, seed=7)
    assert len(report["runs"]) == 3 and "hydrodynamic radius" in report["summary"]
    assert [r["n_bodies"] for r in report["runs"]][0] == 0
    assert all(r["viscosity"]["stderr"] > 0 for r in report["runs"])
    # 2,000 steps measure the slope roughly: a radius, or the reason there is none
    try:
        fit = study.calibrate_hydrodynamic_radius(text, steps=2000, equilibrate=200, seed=7)
    except ValueError as e:
        assert "no hydrodynamic radius" in str(e) and report["hydrodynamic"] is None
    else:
        assert fit["points"] == 2 and fit["radius"] == report["hydrodynamic"]["radius"]
