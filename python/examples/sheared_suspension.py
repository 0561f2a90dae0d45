"""The relative viscosity of a sheared suspension (the paper's Fig. 6, short).

Spring colloids (the paper's square of 4 sites) in the paper's 2D fluid under Lees-Edwards
shear, at a few area fractions (phi from the exclusion radius 0.38): the viscosity of each run
from `eta = -<P_xy> / rate` (with the tethers' virial), relative to the fluid's, both errors
propagated. With matplotlib installed it also draws eta_r(phi) with Einstein's 1 + 2 phi.

    python python/examples/sheared_suspension.py                 # about 4 s
    python python/examples/sheared_suspension.py --steps 20000 --figure eta_r.png
"""

import argparse

import dpd_core


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="production steps per run")
    ap.add_argument("--equilibrate", type=int, default=1000, help="steps before sampling")
    ap.add_argument("--rate", type=float, default=0.5, help="shear rate")
    ap.add_argument("--phis", type=float, nargs="+", default=[0.0, 0.1, 0.2], help="area fractions")
    ap.add_argument("--figure", default="sheared_suspension.png", help="where to draw (needs matplotlib)")
    args = ap.parse_args()

    scene = {
        "seed": 1,
        "boundary": {"kind": "lees-edwards", "shear_rate": args.rate},
        "bodies": {"model": "spring", "layout": "paper", "radius": 0.38, "fractions": args.phis},
        "run": {"steps": args.steps, "equilibrate": args.equilibrate},
    }
    runs = []
    for k, phi in enumerate(args.phis):
        sim = dpd_core.Simulation.from_dict(scene, run=k)
        rheology = dpd_core.Rheology(every=10, after=args.equilibrate)
        sim.operations.append(rheology)
        sim.run(args.equilibrate + args.steps)
        n_bodies = int(sim.state.body.max()) + 1
        runs.append((phi, n_bodies, rheology))
        eta, se = rheology.viscosity()
        kbt, kse = rheology.kbt()
        print(f"phi {phi:4.2f}: {n_bodies:3d} colloids, kBT {kbt:.4f} ± {kse:.4f}, eta {eta:.3f} ± {se:.3f}")

    fluid = next(r for phi, n, r in runs if n == 0)
    print("\n  phi    eta_r")
    table = []
    for phi, n, r in runs:
        eta_r, se = (1.0, 0.0) if r is fluid else r.relative_viscosity(fluid)
        table.append((phi, eta_r, se))
        print(f"  {phi:4.2f}   {eta_r:.3f} ± {se:.3f}")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("\n(matplotlib is not installed: no figure)")
        return
    phi, eta_r, se = zip(*table)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.errorbar(phi, eta_r, yerr=se, fmt="o", capsize=3, label="spring colloids")
    ax.plot([0, max(phi)], [1, 1 + 2 * max(phi)], "--", label="Einstein, 1 + 2 phi")
    ax.set_xlabel("phi (exclusion radius 0.38)")
    ax.set_ylabel("eta / eta_0")
    ax.set_title(f"sheared suspension, rate {args.rate}, {args.steps} steps")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.figure, dpi=120)
    print(f"\nwrote {args.figure}")


if __name__ == "__main__":
    main()
