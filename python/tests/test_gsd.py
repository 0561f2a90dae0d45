"""A GSD trajectory written from Python and read back by the `gsd` package."""

import gsd.hoomd
import numpy as np

import dpd_core
from conftest import suspension


def test_a_gsd_file_reads_back_with_the_gsd_package(tmp_path):
    path = tmp_path / "t.gsd"
    sim = dpd_core.Simulation.from_toml(suspension())
    traj = dpd_core.GSD(path, every=50)
    frames = []
    sim.operations.append(traj)
    sim.operations.append(dpd_core.Callback(
        lambda s: frames.append((s.state.positions, s.state.velocities, s.box.image_offset)), every=50))
    sim.run(200)
    assert traj.n_frames == 4 and traj.path == path
    with gsd.hoomd.open(str(path), "r") as f:
        assert len(f) == 4
        for k, frame in enumerate(f):
            assert frame.configuration.step == 50 * (k + 1)
            assert frame.configuration.dimensions == 2
            assert frame.particles.N == sim.n_particles
            assert list(frame.particles.types) == ["solvent", "constituent"]
            assert np.array_equal(frame.particles.typeid, sim.state.typeid)
            assert np.array_equal(frame.particles.body, sim.state.body)
            Lx, Ly, Lz, xy = frame.configuration.box[:4]
            assert (Lx, Ly, Lz) == (10.0, 10.0, 0.0)
            r, v, offset = frames[k]
            assert xy == np.float32(offset / 10.0)
            # GSD's box is centred, and tilted by the Lees-Edwards offset: a particle is moved
            # by whole box lengths along x into the tilted cell
            x = frame.particles.position[:, :2].astype(np.float64) + 5.0
            d = x - r
            d[:, 0] -= 10.0 * np.round(d[:, 0] / 10.0)
            assert np.max(np.abs(d)) < 1e-5, np.max(np.abs(d))
            assert np.allclose(frame.particles.velocity[:, :2], v, atol=1e-5)
            assert np.all(frame.particles.position[:, 2] == 0)
            assert frame.log["step"][0] == 50 * (k + 1)
