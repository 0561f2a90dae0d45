"""Every public class and method has a docstring, the stubs name everything the module has,
and the example scripts run."""

import inspect
import subprocess
import sys
from pathlib import Path

import dpd_core
from dpd_core import _core, study

HERE = Path(__file__).resolve().parent


def public(obj):
    return [n for n in dir(obj) if not n.startswith("_")]


def test_every_class_and_method_has_a_docstring():
    missing = []
    for name in dpd_core.__all__:
        obj = getattr(dpd_core, name)
        if inspect.isclass(obj):
            if not (obj.__doc__ or "").strip():
                missing.append(name)
            if issubclass(obj, BaseException):
                continue
            for m in public(obj):
                if not (getattr(obj, m).__doc__ or "").strip():
                    missing.append(f"{name}.{m}")
    for name in study.__all__:
        if not (getattr(study, name).__doc__ or "").strip():
            missing.append(f"study.{name}")
    assert not missing, missing


def test_the_stubs_name_everything():
    stub = (Path(_core.__file__).parent / "_core.pyi").read_text()
    for name in public(_core):
        assert f"class {name}" in stub or f"def {name}(" in stub or f"{name}:" in stub, name
    assert (Path(_core.__file__).parent / "py.typed").exists()


def run(script, *args, cwd):
    proc = subprocess.run([sys.executable, str(HERE.parent / "examples" / script), *args],
                          cwd=cwd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_the_sheared_suspension_example_runs(tmp_path):
    out = run("sheared_suspension.py", "--steps", "400", "--equilibrate", "100", "--phis", "0", "0.1",
              "--figure", str(tmp_path / "f.png"), cwd=tmp_path)
    assert "eta_r" in out and "0.10" in out
    assert ("wrote" in out) == (tmp_path / "f.png").exists()


def test_the_trajectory_example_runs(tmp_path):
    out = run("trajectory_gsd.py", "--out", str(tmp_path / "t.gsd"), "--steps", "300", cwd=tmp_path)
    assert "body ids match: True" in out and out.count("step ") == 3
