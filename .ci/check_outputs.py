#!/usr/bin/env python3
"""Check the contents of files the examples write (CSV tables and SVG figures), not only
that they exist. Standard library only; one subcommand per kind of file:

    check_outputs.py profile CSV --bins N --ly L [--rate R]
        a velocity profile `y,vx,vx_stderr` (the `shear` example): N bins whose centres are
        (k + 1/2) L / N, finite values, positive error bars; with --rate, the weighted
        least-squares slope of vx(y) is R within 2 % and within 5 of its standard errors, and
        no bin lies more than 5 of its standard errors off the fitted line
    check_outputs.py rdf CSV [CSV ...]
        radial distributions `q,g_colloid,g_solvent` (the `colloid_rdf` example): bins of
        width 0.01, no solvent within 0.2 of a colloid's centre (its constituents sit at
        0.177), and far from it (2 <= q < 3) both distributions 1 within 10 %
    check_outputs.py accuracy JSON CSV
        the `accuracy_vs_cost` table: the CSV holds the JSON's rows with the same numbers;
        Shardlow and velocity Verlet at dt <= 0.01 on the 2D fluid read kBT within 5 standard
        errors; DPD-VV on the 2D fluid runs cold at dt >= 0.03 (by more than 3 standard
        errors); on the colloids (H = 3000, velocity Verlet's tether limit w dt = 2 at
        dt = 0.037) every scheme without tether substeps is unstable from dt = 0.04 and every
        scheme with them is stable to 0.06
    check_outputs.py svg SVG [SVG ...]
        each figure is well-formed XML (a file cut short is not) with an <svg> root that
        holds plotted data (polylines or circles) and text

Prints one line per file and exits 1 on the first failure.
"""

import csv
import json
import math
import sys
import xml.etree.ElementTree as ET


def fail(message):
    print(f"FAIL {message}", file=sys.stderr)
    sys.exit(1)


def rows_of(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail(f"{path}: no rows")
    return rows


def number(row, key, path):
    try:
        x = float(row[key])
    except (KeyError, ValueError):
        fail(f"{path}: {key} = {row.get(key)!r} is not a number")
    if not math.isfinite(x):
        fail(f"{path}: {key} = {x} is not finite")
    return x


def option(args, name, default=None):
    if name in args:
        return float(args[args.index(name) + 1])
    if default is None:
        fail(f"missing {name}")
    return default


def profile(args):
    path = args[0]
    bins, ly = int(option(args, "--bins")), option(args, "--ly")
    rate = option(args, "--rate", math.nan)
    rows = rows_of(path)
    if len(rows) != bins:
        fail(f"{path}: {len(rows)} bins, expected {bins}")
    y, v, se = [], [], []
    for k, r in enumerate(rows):
        y.append(number(r, "y", path))
        v.append(number(r, "vx", path))
        se.append(number(r, "vx_stderr", path))
        if abs(y[-1] - (k + 0.5) * ly / bins) > 1e-9 * ly:
            fail(f"{path}: bin {k} at y = {y[-1]}")
        if se[-1] <= 0:
            fail(f"{path}: bin {k} has error bar {se[-1]}")
    if not math.isnan(rate):
        w = [1 / s**2 for s in se]
        sw = sum(w)
        my = sum(wi * yi for wi, yi in zip(w, y)) / sw
        mv = sum(wi * vi for wi, vi in zip(w, v)) / sw
        syy = sum(wi * (yi - my) ** 2 for wi, yi in zip(w, y))
        slope = sum(wi * (yi - my) * (vi - mv) for wi, yi, vi in zip(w, y, v)) / syy
        slope_se = 1 / math.sqrt(syy)
        if abs(slope - rate) > 0.02 * abs(rate) or abs(slope - rate) > 5 * slope_se:
            fail(f"{path}: slope {slope:.5f} +- {slope_se:.5f}, imposed rate {rate}")
        for yi, vi, si in zip(y, v, se):
            off = vi - (mv + slope * (yi - my))
            if abs(off) > 5 * si:
                fail(f"{path}: vx({yi}) = {vi} is {off / si:.1f} standard errors off the line")
        print(f"{path}: {bins} bins, slope {slope:.5f} +- {slope_se:.5f} (rate {rate})")
    else:
        print(f"{path}: {bins} bins at their centres, finite, with error bars")


def rdf(args):
    for path in args:
        rows = rows_of(path)
        far = [[], []]
        for k, r in enumerate(rows):
            q = number(r, "q", path)
            if abs(q - (k + 0.5) * 0.01) > 1e-9:
                fail(f"{path}: bin {k} at q = {q}")
            g = (number(r, "g_colloid", path), number(r, "g_solvent", path))
            if q < 0.2 and g[0] != 0:
                fail(f"{path}: solvent at q = {q} from the colloid's centre (g = {g[0]})")
            if 2 <= q < 3:
                far[0].append(g[0])
                far[1].append(g[1])
        if len(far[0]) < 90:
            fail(f"{path}: {len(far[0])} bins in 2 <= q < 3")
        means = [sum(x) / len(x) for x in far]
        for what, m in zip(("around the colloid", "solvent-solvent"), means):
            if abs(m - 1) > 0.1:
                fail(f"{path}: g far from the colloid {what} is {m:.3f}, not 1")
        print(f"{path}: empty core, far g {means[0]:.3f} and {means[1]:.3f}")


def accuracy(args):
    json_path, csv_path = args
    doc = json.load(open(json_path))
    rows = rows_of(csv_path)
    if len(rows) != len(doc):
        fail(f"{csv_path}: {len(rows)} rows, {json_path}: {len(doc)}")
    for j, c in zip(doc, rows):
        for key, value in j.items():
            if key not in c:
                # the JSON alone says why a run stopped; every number is in both
                if isinstance(value, str):
                    continue
                fail(f"{csv_path}: no column {key}")
            if isinstance(value, bool):
                same = c[key] == str(value).lower()
            elif isinstance(value, (int, float)):
                same = c[key] != "" and float(c[key]) == value
            elif value is None:
                same = c[key] == ""
            else:
                same = c[key] == value
            if not same:
                fail(f"{csv_path}: {key} = {c[key]!r}, the JSON says {value!r}")

    def z(r):
        return r["kbt_error"] / r["kbt_error_stderr"]

    checked = 0
    for r in doc:
        what = f'{r["scene"]} {r["integrator"]} dt {r["dt"]}'
        if r["scene"] == "fluid-2d" and r["stable"]:
            if r["integrator"] == "shardlow-s1" or (
                r["integrator"] == "velocity-verlet" and r["dt"] <= 0.01
            ):
                if abs(z(r)) >= 5:
                    fail(f"{what}: kBT error {r['kbt_error']} is {z(r):.1f} standard errors")
                checked += 1
            if r["integrator"] == "dpd-vv" and r["dt"] >= 0.03:
                if z(r) >= -3:
                    fail(f"{what}: DPD-VV should run cold here, kBT error {z(r):.1f} SE")
                checked += 1
        if r["scene"] == "colloids-2d" and r["dt"] >= 0.04 - 1e-12:
            tethers = r["integrator"].endswith("+tethers")
            if r["stable"] != tethers:
                fail(f"{what}: stable = {r['stable']}")
            checked += 1
    if checked < 20:
        fail(f"{json_path}: only {checked} rows checked")
    print(f"{csv_path}: the JSON's {len(doc)} rows; {checked} rows' kBT and stability checked")


def svg(args):
    for path in args:
        try:
            root = ET.parse(path).getroot()
        except (ET.ParseError, OSError) as e:
            fail(f"{path}: not a well-formed SVG: {e}")
        if not root.tag.endswith("svg"):
            fail(f"{path}: root element {root.tag}")
        tags = [e.tag.rsplit("}", 1)[-1] for e in root.iter()]
        data = tags.count("polyline") + tags.count("circle")
        if data == 0 or tags.count("text") == 0:
            fail(f"{path}: {data} data elements, {tags.count('text')} labels")
        print(f"{path}: {data} data elements, {tags.count('text')} labels")


def main():
    if len(sys.argv) < 3 or sys.argv[1] not in ("profile", "rdf", "accuracy", "svg"):
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    {"profile": profile, "rdf": rdf, "accuracy": accuracy, "svg": svg}[sys.argv[1]](sys.argv[2:])


if __name__ == "__main__":
    main()
