"""Restarts continue bit for bit: in Python, from a Rust checkpoint in Python, and from a
Python checkpoint in Rust."""

import json

import dpd_core
from conftest import run_example, suspension
from test_bits import same_state


def test_a_python_restart_continues_bit_for_bit(tmp_path):
    path = tmp_path / "py.ckpt"
    a = dpd_core.Simulation.from_toml(suspension())
    rdf = dpd_core.RDF(every=10, r_max=2.0, dr=0.1)
    a.operations.append(rdf)
    a.operations.append(dpd_core.Checkpoint(path, every=150))
    a.run(250)  # checkpoints at 150 and at the end (250)
    kept = tmp_path / "kept.ckpt"
    kept.write_bytes(path.read_bytes())  # a goes on writing to path
    b = dpd_core.Simulation.restore(path)
    assert b.step == 250
    assert [o.kind for o in b.operations] == ["rheology", "diffusion", "leaks", "python-rdf", "checkpoint"]
    b.operations.remove(b.operations["checkpoint"])
    a.run(150)
    b.run(150)
    same_state(a, b)
    # the samplers continued their series: the same numbers as the uninterrupted run
    rh = b.operations["rheology"]
    assert rh.kbt(blocks=5) == tuple(a.report()["kbt"][k] for k in ("mean", "stderr"))
    assert rh.viscosity(blocks=5) == tuple(a.report()["viscosity"][k] for k in ("mean", "stderr"))
    r0, g0 = rdf.g()
    r1, g1 = b.operations["python-rdf"].g()
    assert g0.tobytes() == g1.tobytes() and rdf.samples == b.operations["python-rdf"].samples == 40
    # on another thread count too
    c = dpd_core.Simulation.restore(kept, threads=1)
    c.operations.remove(c.operations["checkpoint"])
    c.run(150)
    same_state(a, c)


def test_a_rust_checkpoint_continues_in_python_bit_for_bit(tmp_path, scene_file):
    # the Rust run: 250 steps and a checkpoint; the uninterrupted one: 400 steps
    short, whole = tmp_path / "short.ckpt", tmp_path / "whole.ckpt"
    run_example(scene_file(suspension(steps=150), "short.toml"), "--checkpoint", short, "--quiet")
    run_example(scene_file(suspension(steps=300), "whole.toml"), "--checkpoint", whole, "--quiet")
    py = dpd_core.Simulation.restore(short)
    assert py.step == 250
    py.run(150)
    same_state(py, dpd_core.Simulation.restore(whole))


def test_a_python_checkpoint_continues_in_rust_bit_for_bit(tmp_path, scene_file):
    scene = scene_file(suspension(steps=300))
    whole, mine, continued = tmp_path / "whole.ckpt", tmp_path / "py.ckpt", tmp_path / "cont.ckpt"
    run_example(scene, "--checkpoint", whole, "--json", tmp_path / "whole.json", "--quiet")
    py = dpd_core.Simulation.from_scene(scene)
    py.run(170)
    py.checkpoint(mine)
    run_example(scene, "--restart", mine, "--checkpoint", continued, "--json", tmp_path / "cont.json", "--quiet")
    same_state(dpd_core.Simulation.restore(continued), dpd_core.Simulation.restore(whole))
    # and the Rust report of the continued run is the uninterrupted run's
    a = json.loads((tmp_path / "whole.json").read_text())
    b = json.loads((tmp_path / "cont.json").read_text())
    assert a == b
    # Python continues its own checkpoint to the same end
    back = dpd_core.Simulation.restore(mine)
    back.run_until(400)
    same_state(back, dpd_core.Simulation.restore(whole))
