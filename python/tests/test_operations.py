"""`sim.operations`: the list, Python callables, samplers and what a callable may do."""

import numpy as np
import pytest

import dpd_core
from conftest import suspension


def test_operations_are_a_list_of_objects():
    sim = dpd_core.Simulation.from_toml(suspension())
    # the scene's samplers
    assert [o.kind for o in sim.operations] == ["rheology", "diffusion", "leaks"]
    assert sim.operations.names() == ["rheology", "diffusion", "leaks"]
    r = dpd_core.Rheology(every=5)
    assert r.name is None and not r.attached
    sim.operations.append(r)
    assert r.name == "rheology#2" and r.attached
    assert len(sim.operations) == 4 and sim.operations[-1] is r and sim.operations["rheology#2"] is r
    assert r in sim.operations
    with pytest.raises(ValueError, match="already"):
        sim.operations.append(r)
    f = dpd_core.Callback(lambda s: None, every=50)
    sim.operations.extend([f, lambda s: None])
    assert len(sim.operations) == 6
    sim.run(100)
    sim.operations.remove(r)
    assert not r.attached and len(sim.operations) == 5
    assert r.samples == 20  # it keeps what it measured
    sim.run(10)
    assert r.samples == 20
    sim.operations.clear()
    assert len(sim.operations) == 0
    sim.run(10)


def test_a_callable_is_called_with_the_simulation_at_its_trigger():
    sim = dpd_core.Simulation.from_toml(suspension())
    seen = []

    def look(s):
        assert s is sim
        t = s.thermo
        seen.append((s.step, s.time, s.state.positions.copy(), t["kbt"], t["pressure"], s.box.strain))

    sim.operations.append(dpd_core.Callback(look, every=25, after=50))
    every_step = []
    sim.operations.append(lambda s: every_step.append(s.step))
    sim.run(200)
    assert [x[0] for x in seen] == [75, 100, 125, 150, 175, 200]
    assert every_step == list(range(1, 201))
    assert seen[0][1] == pytest.approx(0.75)
    # the state it saw is the state at that step
    assert np.array_equal(seen[-1][2], sim.state.positions)
    assert seen[-1][3] == sim.thermo["kbt"] and seen[-1][4] == sim.thermo["pressure"]
    assert 0 < seen[0][5] < seen[-1][5]


def test_a_callable_cannot_change_the_run_and_its_exception_ends_it():
    sim = dpd_core.Simulation.from_dict({})
    errors = []

    def meddle(s):
        for attempt in (lambda: s.run(1), lambda: setattr(s.state, "velocities", s.state.velocities),
                        lambda: s.operations.append(dpd_core.Rheology()), lambda: s.checkpoint("x.ckpt")):
            try:
                attempt()
            except RuntimeError as e:
                errors.append(str(e))
        if s.step == 30:
            raise KeyError("stop here")

    sim.operations.append(dpd_core.Callback(meddle, every=10))
    with pytest.raises(KeyError, match="stop here"):
        sim.run(100)
    assert len(errors) == 12 and all("running" in e for e in errors)
    assert sim.step == 30  # at the step boundary where it stopped
    sim.run(5)  # usable
    assert sim.step == 35


def test_rheology_reads_the_viscosity_of_a_sheared_run():
    sim = dpd_core.Simulation.from_toml(suspension(seed=5))
    sim.run(200)
    r = dpd_core.Rheology(every=10)
    sim.operations.append(r)
    sim.run(2000)
    eta, se = r.viscosity()
    assert np.isfinite(eta) and 0 < se < 2, (eta, se)
    eta2, _ = r.viscosity(rate=0.2)
    assert eta2 == pytest.approx(eta / 2)
    rel, rel_se = r.relative_viscosity((eta, 0.0))
    assert rel == pytest.approx(1.0) and rel_se == pytest.approx(se / eta)
    rel, _ = r.relative_viscosity(r)
    assert rel == pytest.approx(1.0)
    rate, rate_se = r.measured_shear_rate()
    assert abs(rate - 0.1) < 0.05
    values, errs = r.pressure_tensor()
    assert values.shape == errs.shape == (2, 2)
    assert -values[0, 1] / 0.1 == pytest.approx(eta)
    kbt, kse = r.kbt_constituents()
    assert np.isfinite(kbt) and abs(kbt - 1) < 0.5
    series = r.series()
    assert set(series) == {"kbt", "pressure", "pxy"} and series["kbt"].shape == (200,)


def test_the_rdf_of_the_fluid_goes_to_one():
    sim = dpd_core.Simulation.from_dict({"seed": 4})
    sim.run(500)
    rdf = dpd_core.RDF(every=20, r_max=3.0, dr=0.05)
    sim.operations.append(rdf)
    sim.run(1000)
    assert rdf.samples == 50
    r, g = rdf.g()
    assert r.shape == g.shape == (60,)
    assert abs(np.mean(g[r > 2.0]) - 1.0) < 0.05
    res = rdf.result(blocks=5)
    assert np.array_equal(res["g"], g) and np.all(res["stderr"][r > 0.5] >= 0)
    # soft DPD particles overlap: g is far from zero at contact
    assert rdf.exclusion_radius() == 0.0 and g[0] > 0.01


def test_rdf_around_bodies_gives_an_exclusion_radius():
    sim = dpd_core.Simulation.from_toml(suspension())
    rdf = dpd_core.RDF(every=5, r_max=2.0, dr=0.02, species=[0], around_bodies=True, after=300)
    sim.operations.append(rdf)
    sim.run(1000)
    assert rdf.samples == 140
    r, g = rdf.g()
    # the solvent is kept out of the colloid's core and is the bulk fluid far from it
    assert np.mean(g[r < 0.15]) < 0.05 and abs(np.mean(g[r > 1.2]) - 1) < 0.1
    assert 0.0 < rdf.exclusion_radius() < 0.6


def test_thermo_log_and_xyz_write_their_rows_and_frames(tmp_path):
    sim = dpd_core.Simulation.from_dict({})
    log = dpd_core.ThermoLog(tmp_path / "t.csv", every=10, columns=["step", "kbt", "pressure"])
    xyz = dpd_core.XYZ(tmp_path / "t.xyz", every=50)
    sim.operations.extend([log, xyz])
    sim.run(100)
    assert log.rows == 10 and xyz.n_frames == 2
    assert log.last()["step"] == 100
    text = (tmp_path / "t.csv").read_text().splitlines()
    assert text[0].split(",") == ["step", "kbt", "pressure"] and len(text) == 11
