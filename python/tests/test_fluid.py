"""The paper's fluid from Python: its kBT and its momentum."""

import numpy as np

import dpd_core


def test_the_paper_fluid_holds_its_kbt_and_momentum():
    # every key at its default: the paper's 2D fluid (10 x 10, n = 4, kBT = 1)
    sim = dpd_core.Simulation.from_dict({"seed": 11})
    assert sim.dim == 2 and sim.n_particles == 400
    p0 = sim.state.velocities.sum(axis=0)
    assert np.all(np.abs(p0) < 1e-10), p0
    sim.run(1000)  # the random start relaxes
    rheology = dpd_core.Rheology(every=10)
    sim.operations.append(rheology)
    sim.run(4000)
    kbt, se = rheology.kbt(blocks=20)
    assert 0 < se < 0.02, se
    assert abs(kbt - 1.0) < 5 * se, (kbt, se)
    assert abs(sim.thermo["kbt"] - 1.0) < 0.2
    # pairwise forces conserve momentum to round-off (unit masses: the sum of velocities)
    p = sim.state.velocities.sum(axis=0)
    assert np.all(np.abs(p - p0) < 1e-10 * sim.n_particles), p
    # the pressure of the paper's fluid (tests/scenes.rs: about 40.5)
    pressure, pse = rheology.pressure()
    assert 38 < pressure < 43, (pressure, pse)


def test_thermo_is_the_state_now():
    sim = dpd_core.Simulation.from_dict({"seed": 2})
    sim.run(300)
    t = sim.thermo
    assert set(t) == {"step", "kbt", "kbt_solvent", "kbt_constituents", "pressure", "pressure_tensor"}
    assert t["step"] == 300
    assert t["kbt_constituents"] is None
    assert t["kbt_solvent"] == t["kbt"]
    tensor = t["pressure_tensor"]
    assert tensor.shape == (2, 2) and tensor.dtype == np.float64
    assert abs(np.trace(tensor) / 2 - t["pressure"]) < 1e-12 * abs(t["pressure"])
    assert abs(tensor[0, 1] - tensor[1, 0]) < 1e-9 * abs(t["pressure"])
