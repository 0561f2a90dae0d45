"""Shared helpers: the repository's root, the Rust `run` example, small scenes."""

import os
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# a sheared suspension of two spring colloids in the paper's fluid: the scene the
# cross-language tests run from Python and from the Rust `run` example
SUSPENSION = """\
dim = 2
box = 10.0
density = 4.0
dt = 0.01
seed = {seed}
integrator = "velocity-verlet"

[fluid]
kbt = 1.0

[boundary]
kind = "lees-edwards"
shear_rate = 0.1

[bodies]
model = "spring"
layout = "paper"
count = 2

[run]
steps = {steps}
equilibrate = {equilibrate}
sample_every = 10
blocks = 5
"""


def suspension(steps=300, equilibrate=100, seed=3):
    """The TOML text of the test suspension."""
    return SUSPENSION.format(steps=steps, equilibrate=equilibrate, seed=seed)


def run_example(*args, check=True):
    """Run the Rust `run` example (`cargo run --release --example run -- ARGS`, or the
    command in DPD_RUN_EXAMPLE); returns the completed process."""
    base = os.environ.get("DPD_RUN_EXAMPLE")
    cmd = shlex.split(base) if base else [
        "cargo", "run", "--release", "--quiet", "--example", "run", "--"]
    proc = subprocess.run(cmd + [str(a) for a in args], cwd=ROOT, capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"{cmd + list(map(str, args))} failed ({proc.returncode}):\n{proc.stderr}")
    return proc


@pytest.fixture
def scene_file(tmp_path):
    """Write a scene's text to a file; returns its path."""
    def write(text, name="scene.toml"):
        path = tmp_path / name
        path.write_text(text)
        return path
    return write
