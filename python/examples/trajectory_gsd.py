"""A trajectory written from Python and read back with the `gsd` package.

A sheared suspension of four spring colloids writes a GSD file (HOOMD schema: OVITO and
HOOMD-blue open it too) with a frame every 100 steps; the `gsd` package reads it back, and the
last frame is checked against the simulation's own state.

    pip install gsd
    python python/examples/trajectory_gsd.py [--out suspension.gsd]
"""

import argparse

import gsd.hoomd
import numpy as np

import dpd_core


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="suspension.gsd", help="the trajectory file")
    ap.add_argument("--steps", type=int, default=1000)
    args = ap.parse_args()

    sim = dpd_core.Simulation.from_toml("""
        seed = 5
        [boundary]
        kind = "lees-edwards"
        shear_rate = 0.1
        [bodies]
        model = "spring"
        count = 4
    """)
    sim.operations.append(dpd_core.GSD(args.out, every=100))
    sim.run(args.steps)
    print(f"wrote {args.out}: {sim.n_particles} particles, {args.steps // 100} frames")

    with gsd.hoomd.open(args.out, "r") as traj:
        for frame in traj:
            Lx, Ly, _, xy = frame.configuration.box[:4]
            print(f"step {frame.configuration.step:5d}: N = {frame.particles.N}, "
                  f"kBT {frame.log['kbt'][0]:.3f}, pressure {frame.log['pressure'][0]:.2f}, tilt xy {xy:+.3f}")
        last = traj[-1]
    # GSD holds float32 positions in the centred box, each moved by whole box lengths along x
    # into the sheared (tilted) cell; the simulation's are in [0, L)
    x = last.particles.position[:, :2].astype(np.float64) + [Lx / 2, Ly / 2]
    d = x - sim.state.positions
    d[:, 0] -= Lx * np.round(d[:, 0] / Lx)
    print(f"last frame against sim.state: largest position difference {np.abs(d).max():.1e} (float32)")
    bodies = last.particles.body
    print(f"types {list(last.particles.types)}; {np.count_nonzero(bodies >= 0)} constituents in "
          f"{len(set(bodies[bodies >= 0]))} bodies; body ids match: {np.array_equal(bodies, sim.state.body)}")


if __name__ == "__main__":
    main()
