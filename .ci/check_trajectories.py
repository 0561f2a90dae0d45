#!/usr/bin/env python3
"""Read trajectories written by the `trajectory` example with the `gsd` Python package (the
HOOMD authors' reader, which OVITO's and freud's follow) and a plain extended XYZ parser, and
check them against the JSON sidecar the example wrote: frame count, N, box and tilt, types,
bodies, the first and last frames' positions, the log chunks; the XYZ lattice, pbc and last
positions.

    check_trajectories.py --json SIDECAR [--gsd FILE] [--xyz FILE]
    check_trajectories.py --pair GSD XYZ --frames K --n N [--dim D] [--sheared]

The second form checks two trajectories of one run written by an example's `--trajectory`
flag (the run made twice, once per format: the examples are deterministic): both have K
frames of N particles, the GSD box and tilt are the XYZ lattice, and the first and last
frames' positions agree (float32 against the text's full precision; the GSD box is centred,
the XYZ cell starts at the origin, and x may differ by whole periods of the tilted cell; without
`--sheared` only for a particle the XYZ file has outside the box).

Prints one line per check and `N passed, N failed`; exits 1 when a check fails.
"""

import argparse
import json
import sys

import numpy as np
import gsd.fl
import gsd.hoomd
import gsd.pygsd

results = []


def check(name, ok, detail=""):
    results.append(bool(ok))
    print(("ok    " if ok else "FAIL  ") + name + (f": {detail}" if detail and not ok else ""))


def check_gsd(path, side):
    n, frames, dim = side["n"], side["frames"], side["dimensions"]
    with gsd.fl.open(name=path, mode="r") as f:
        check("GSD file layer 2.x", f.gsd_version[0] == 2, f.gsd_version)
        check("HOOMD schema", f.schema == "hoomd", f.schema)
        check("frame count (file layer)", f.nframes == frames, f"{f.nframes} != {frames}")
        # the exact types the schema (and OVITO's reader) require
        types = {
            "configuration/step": (np.uint64, (1,)),
            "configuration/dimensions": (np.uint8, (1,)),
            "configuration/box": (np.float32, (6,)),
            "particles/N": (np.uint32, (1,)),
            "particles/typeid": (np.uint32, (n,)),
            "particles/body": (np.int32, (n,)),
            "particles/position": (np.float32, (n, 3)),
            "particles/velocity": (np.float32, (n, 3)),
            "particles/image": (np.int32, (n, 3)),
            "particles/types": (np.int8, None),
            "log/kbt": (np.float64, (1,)),
            "log/pressure_tensor": (np.float64, (6,)),
        }
        for chunk, (dtype, shape) in types.items():
            data = f.read_chunk(frame=frames - 1, name=chunk)
            ok = data.dtype == dtype and (shape is None or data.shape == shape)
            check(f"{chunk} is {np.dtype(dtype).name}", ok, f"{data.dtype} {data.shape}")
    with open(path, "rb") as fh:
        pure = gsd.pygsd.GSDFile(fh)
        check("pure-Python reader agrees on the frame count", pure.nframes == frames)
    traj = gsd.hoomd.open(path, "r")
    check("frame count", len(traj) == frames, f"{len(traj)} != {frames}")
    first, last = traj[0], traj[len(traj) - 1]
    steps = side["gsd_steps_first_last"]
    check("steps of the first and last frames",
          [int(first.configuration.step), int(last.configuration.step)] == steps)
    for k, frame in enumerate(traj):
        if frame.particles.N != n:
            check(f"N in frame {k}", False, f"{frame.particles.N} != {n}")
            break
    else:
        check("N in every frame", True)
    check("dimensions", all(fr.configuration.dimensions == dim for fr in traj))
    check("types", list(last.particles.types) == side["types"], last.particles.types)
    for label, frame, key in (("first", first, "box_first"), ("last", last, "box_last")):
        box = np.asarray(frame.configuration.box, dtype=np.float32)
        want = np.asarray(side[key], dtype=np.float32)
        check(f"box of the {label} frame", np.array_equal(box, want), f"{box} != {want}")
        length = side["box_length"]
        tilt = (side["offset_first"] if label == "first" else side["offset_last"]) / length[1]
        check(f"tilt xy = offset / L_y ({label} frame)", box[3] == np.float32(tilt), f"{box[3]} != {tilt}")
        if dim == 2:
            check(f"2D box has L_z = 0 ({label} frame)", box[2] == 0)
        pos = frame.particles.position
        want = np.asarray(side["positions_first" if label == "first" else "positions_last"], dtype=np.float32)
        check(f"positions of the {label} frame", np.array_equal(pos, want),
              f"max difference {np.abs(pos - want).max()}")
        lx, ly = float(box[0]), float(box[1])
        s = pos[:, 0].astype(np.float64) - float(box[3]) * pos[:, 1]
        inside = (np.all(np.abs(pos[:, 1]) <= ly / 2) and np.all(s >= -lx / 2 - 1e-4)
                  and np.all(s < lx / 2 + 1e-4))
        check(f"positions inside the (tilted) box, {label} frame", inside)
        if dim == 2:
            check(f"z = 0 in 2D ({label} frame)", np.all(pos[:, 2] == 0))
    body = last.particles.body
    n_bodies = side["n_bodies"]
    check("body indices: -1 for solvent, 0..B-1 for constituents",
          body.min() >= -1 and body.max() == n_bodies - 1 and (body >= 0).sum() == np.sum(last.particles.typeid == 1))
    # unwrapped displacements between frames stay below half a box (a wrong image count would
    # show as a jump of a box length)
    jumps = 0.0
    for a, b in zip(traj[:-1], traj[1:]):
        def unwrapped(fr):
            p = fr.particles.position.astype(np.float64)
            i = fr.particles.image.astype(np.float64)
            lx, ly, lz, xy = (float(v) for v in fr.configuration.box[:4])
            return np.stack([p[:, 0] + i[:, 0] * lx + xy * i[:, 1] * ly,
                             p[:, 1] + i[:, 1] * ly, p[:, 2] + i[:, 2] * lz], axis=1)
        jumps = max(jumps, float(np.abs(unwrapped(b) - unwrapped(a)).max()))
    check("unwrapped positions move continuously between frames", jumps < 0.5 * side["box_length"][0],
          f"largest move {jumps}")
    log = gsd.hoomd.read_log(path)
    check("log chunks per frame", log["log/kbt"].shape == (frames,) and log["log/pressure_tensor"].shape == (frames, 6))
    check("log/step agrees with configuration/step", np.array_equal(log["log/step"], log["configuration/step"].astype(np.float64)))
    check("log/shear_offset is the tilt times L_y",
          np.allclose(log["log/shear_offset"], [float(fr.configuration.box[3]) * side["box_length"][1] for fr in traj], atol=1e-5))


def parse_xyz(path):
    frames = []
    with open(path) as fh:
        lines = fh.read().splitlines()
    at = 0
    while at < len(lines):
        if not lines[at].strip():
            at += 1
            continue
        n = int(lines[at])
        comment = lines[at + 1]
        info = {}
        rest = comment.strip()
        while rest:
            key, _, rest = rest.partition("=")
            if rest.startswith('"'):
                value, _, rest = rest[1:].partition('"')
            else:
                value, _, rest = rest.partition(" ")
            info[key.strip()] = value
            rest = rest.strip()
        props = info["Properties"].split(":")
        cols, k = {}, 0
        for name, kind, width in zip(props[0::3], props[1::3], props[2::3]):
            cols[name] = (kind, k, int(width))
            k += int(width)
        rows = [lines[at + 2 + i].split() for i in range(n)]
        frames.append((n, info, cols, rows))
        at += 2 + n
    return frames


def check_xyz(path, side):
    frames = parse_xyz(path)
    check("XYZ frame count", len(frames) == side["xyz_frames"], f"{len(frames)}")
    n, info, cols, rows = frames[-1]
    check("XYZ N", n == side["n"])
    lattice = [float(v) for v in info["Lattice"].split()]
    check("XYZ Lattice (the sheared box as its triclinic cell)", lattice == side["xyz_lattice_last"],
          f"{lattice} != {side['xyz_lattice_last']}")
    want_pbc = "T T T" if side["dimensions"] == 3 else "T T F"
    check("XYZ pbc", info["pbc"] == want_pbc, info["pbc"])
    if side["dimensions"] == 2:
        check("XYZ 2D third cell vector is (0, 0, 1)", lattice[6:] == [0.0, 0.0, 1.0])
    check("XYZ Properties", set(cols) >= {"species", "pos", "velo", "id", "body"})
    _, k, _ = cols["pos"]
    pos = [[float(r[k]), float(r[k + 1]), float(r[k + 2])] for r in rows]
    check("XYZ positions of the last frame, to the last bit", pos == side["xyz_positions_last"])
    _, ks, _ = cols["species"]
    check("XYZ species are the type names", {r[ks] for r in rows} <= set(side["types"]))


def check_pair(gsd_path, xyz_path, frames, n, dim, sheared):
    traj = gsd.hoomd.open(gsd_path, "r")
    xyz = parse_xyz(xyz_path)
    check("GSD frame count", len(traj) == frames, f"{len(traj)} != {frames}")
    check("XYZ frame count", len(xyz) == frames, f"{len(xyz)} != {frames}")
    check("N in every GSD frame", all(fr.particles.N == n for fr in traj))
    check("N in every XYZ frame", all(fx[0] == n for fx in xyz))
    check("dimensions", all(fr.configuration.dimensions == dim for fr in traj))
    for label, k in (("first", 0), ("last", frames - 1)):
        if k >= len(traj) or k >= len(xyz):
            check(f"{label} frame present", False)
            continue
        fr = traj[k]
        _, info, cols, rows = xyz[k]
        box = np.asarray(fr.configuration.box, dtype=np.float64)
        lattice = [float(v) for v in info["Lattice"].split()]
        check(f"step of the {label} frame", int(fr.configuration.step) == int(info["Step"]))
        check(f"box lengths = lattice ({label} frame)",
              np.allclose(box[:2], [lattice[0], lattice[4]], rtol=1e-6)
              and (dim == 2 and box[2] == 0 or dim == 3 and np.isclose(box[2], lattice[8])))
        offset = lattice[3]
        check(f"tilt xy = offset / L_y ({label} frame)",
              np.isclose(box[3], offset / lattice[4], rtol=1e-6, atol=1e-7), f"{box[3]} vs {offset}")
        if sheared and label == "last":
            check("the sheared box has tilted", abs(box[3]) > 0)
        _, kp, _ = cols["pos"]
        _, kid, _ = cols["id"]
        pos_x = np.zeros((n, 3))
        for r in rows:
            pos_x[int(r[kid])] = [float(r[kp]), float(r[kp + 1]), float(r[kp + 2])]
        pos_g = fr.particles.position.astype(np.float64)
        lengths = np.array([box[0], box[1], box[2] if dim == 3 else 0.0])
        d = pos_g - (pos_x - lengths / 2)
        tol = 1e-5 * max(lengths)
        periods = d[:, 0] / lengths[0]
        check(f"positions of the {label} frame agree (y, z)",
              np.abs(d[:, 1:]).max() < tol, f"largest difference {np.abs(d[:, 1:]).max()}")
        check(f"positions of the {label} frame agree (x, up to whole periods)",
              np.abs(periods - np.round(periods)).max() * lengths[0] < tol,
              f"largest difference {np.abs(periods - np.round(periods)).max() * lengths[0]}")
        if not sheared:
            # without shear the two boxes differ by half a box only: a whole period is allowed
            # only for a particle the XYZ file has outside [0, L) (positions are wrapped at
            # neighbour-list builds, the GSD file wraps every frame)
            shifted = np.round(periods) != 0
            outside = (pos_x[:, 0] < 0) | (pos_x[:, 0] >= lengths[0])
            check(f"unsheared {label} frame: x differs by a period only outside the box",
                  np.all(outside[shifted]),
                  f"{np.count_nonzero(shifted & ~outside)} particles inside the box a period apart")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json")
    ap.add_argument("--gsd")
    ap.add_argument("--xyz")
    ap.add_argument("--pair", nargs=2, metavar=("GSD", "XYZ"))
    ap.add_argument("--frames", type=int)
    ap.add_argument("--n", type=int)
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--sheared", action="store_true")
    a = ap.parse_args()
    if a.pair:
        if a.frames is None or a.n is None:
            ap.error("--pair needs --frames and --n")
        print(f"== {a.pair[0]} and {a.pair[1]} ({a.dim}D, N = {a.n}, {a.frames} frames)")
        check_pair(a.pair[0], a.pair[1], a.frames, a.n, a.dim, a.sheared)
        failed = results.count(False)
        print(f"{results.count(True)} passed, {failed} failed")
        sys.exit(1 if failed or not results else 0)
    if not a.json:
        ap.error("--json is required without --pair")
    with open(a.json) as fh:
        side = json.load(fh)
    print(f"== {a.gsd or ''} {a.xyz or ''} ({side['dimensions']}D, N = {side['n']}, sheared: {side['sheared']})")
    if a.gsd:
        check_gsd(a.gsd, side)
    if a.xyz:
        check_xyz(a.xyz, side)
    failed = results.count(False)
    print(f"{results.count(True)} passed, {failed} failed")
    sys.exit(1 if failed or not results else 0)


if __name__ == "__main__":
    main()
