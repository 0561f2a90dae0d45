"""The same scene and seed give the same bits from Python as from the Rust `run` example
(`cargo run --release --example run`), and running in pieces gives the bits of one run."""

import json

import numpy as np

import dpd_core
from conftest import run_example, suspension


def same_state(a, b):
    sa, sb = a.state.snapshot(), b.state.snapshot()
    for name in ("positions", "velocities", "typeid", "body"):
        assert sa[name].tobytes() == sb[name].tobytes(), name
    assert a.step == b.step


def test_python_runs_the_bits_of_the_rust_run_example(tmp_path, scene_file):
    text = suspension(steps=300, equilibrate=100)
    scene = scene_file(text)
    ckpt, report = tmp_path / "rust.ckpt", tmp_path / "rust.json"
    run_example(scene, "--checkpoint", ckpt, "--json", report, "--quiet")
    rust = dpd_core.Simulation.restore(ckpt)
    assert rust.step == 400
    py = dpd_core.Simulation.from_scene(scene)
    py.run(400)
    same_state(py, rust)
    # the report of the scene's samplers: the same numbers, bit for bit
    ours = py.report()
    theirs = json.loads(report.read_text())["runs"][0]
    for key in ("kbt", "kbt_solvent", "kbt_constituents", "pressure", "pxy", "viscosity"):
        assert ours[key] == theirs[key], key
    assert ours["n_bodies"] == theirs["n_bodies"] == 2


def test_running_in_pieces_gives_the_bits_of_one_run():
    whole = dpd_core.Simulation.from_toml(suspension())
    pieces = dpd_core.Simulation.from_toml(suspension())
    whole.run(400)
    for n in (1, 99, 37, 163, 100):
        pieces.run(n)
    same_state(whole, pieces)
    assert whole.report() == pieces.report()
    # and with Python operations between and during the pieces
    again = dpd_core.Simulation.from_toml(suspension())
    again.operations.append(dpd_core.Callback(lambda s: s.state.positions, every=7))
    for n in (200, 200):
        again.run(n)
    same_state(whole, again)


def test_threads_do_not_change_the_bits():
    one = dpd_core.Simulation.from_toml(suspension(), threads=1)
    two = dpd_core.Simulation.from_toml(suspension(), threads=2)
    one.run(150)
    two.run(150)
    same_state(one, two)
    assert (one.threads, two.threads) == (1, 2)
