"""`sim.state`: shapes, dtypes, copies, and setting positions and velocities."""

import numpy as np
import pytest

import dpd_core
from conftest import suspension


@pytest.fixture
def sim():
    return dpd_core.Simulation.from_toml(suspension())


def test_state_arrays_have_the_right_shapes_and_dtypes(sim):
    n, d = sim.n_particles, sim.dim
    s = sim.state
    assert s.n == n == 400
    for name, shape, dtype in [
        ("positions", (n, d), np.float64),
        ("velocities", (n, d), np.float64),
        ("ids", (n,), np.uint32),
        ("typeid", (n,), np.uint32),
        ("body", (n,), np.int32),
    ]:
        a = getattr(s, name)
        assert isinstance(a, np.ndarray), name
        assert a.shape == shape and a.dtype == dtype, (name, a.shape, a.dtype)
        assert a.flags.c_contiguous and a.flags.writeable, name
    assert np.array_equal(s.ids, np.arange(n))
    # two spring colloids of the paper's 4 sites: 8 constituents (species 1) in bodies 0 and 1
    body, typeid = s.body, s.typeid
    assert sorted(np.unique(body)) == [-1, 0, 1]
    assert np.count_nonzero(body == 0) == 4 and np.count_nonzero(body == 1) == 4
    assert np.array_equal(typeid == 1, body >= 0)
    snap = s.snapshot()
    for name in ("positions", "velocities", "ids", "typeid", "body"):
        assert np.array_equal(snap[name], getattr(s, name)), name
    L = sim.box.lengths
    assert np.all(s.positions >= 0) and np.all(s.positions < L)


def test_state_arrays_are_copies(sim):
    a = sim.state.positions
    b = sim.state.positions
    assert a is not b and not np.shares_memory(a, b)
    a[:] = -1.0
    assert np.all(sim.state.positions >= 0)
    v = sim.state.velocities
    v *= 100
    assert not np.array_equal(sim.state.velocities, v)
    before = sim.state.positions
    sim.run(20)
    assert not np.array_equal(before, sim.state.positions)  # the copy did not follow the run


def test_positions_and_velocities_can_be_set(sim):
    v = sim.state.velocities
    sim.state.velocities = v
    assert np.array_equal(sim.state.velocities, v)
    sim.state.velocities = 0.5 * v
    assert np.allclose(sim.state.velocities, 0.5 * v, rtol=0, atol=1e-12)
    r = sim.state.positions
    k = int(np.flatnonzero(sim.state.body == -1)[0])  # a solvent particle
    r[k] = [5.0, 5.0]
    sim.state.positions = r
    assert np.array_equal(sim.state.positions[k], [5.0, 5.0])
    # the forces are those of the new positions: the run goes on
    sim.run(10)
    assert sim.step == 10


def test_bad_state_values_raise_value_errors_naming_them(sim):
    n, d = sim.n_particles, sim.dim
    with pytest.raises(ValueError, match="positions"):
        sim.state.positions = np.zeros((n - 1, d))
    with pytest.raises(ValueError, match="positions"):
        sim.state.positions = np.full((n, d), 10.5)  # outside the 10 x 10 box
    bad = sim.state.positions
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="positions"):
        sim.state.positions = bad
    with pytest.raises(ValueError, match="positions"):
        sim.state.positions = "not an array"
    v = sim.state.velocities
    v[7, 0] = np.inf
    with pytest.raises(ValueError, match="velocities"):
        sim.state.velocities = v
    with pytest.raises(ValueError, match="velocities"):
        sim.state.velocities = np.zeros((n, 3))
    # nothing changed
    sim.run(5)
    assert sim.step == 5
