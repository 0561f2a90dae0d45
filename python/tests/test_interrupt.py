"""Ctrl-C during `run`: a real SIGINT sent to the process raises KeyboardInterrupt within half
a second and leaves the simulation at a step boundary, usable and checkpointable."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

CHILD = textwrap.dedent("""
    import signal, sys, time
    import numpy as np
    import dpd_core
    # Python installs its KeyboardInterrupt handler only when SIGINT is not ignored at start,
    # and a shell that starts a job in the background without job control ignores it: install
    # the handler an interactive session has, so the test means the same however CI is started
    signal.signal(signal.SIGINT, signal.default_int_handler)
    ckpt = sys.argv[1]
    # 3D, 24^3 box at density 3: about 41,000 particles, a few ms per step
    sim = dpd_core.Simulation.from_dict({"dim": 3, "box": 24.0, "density": 3.0,
                                         "fluid": {"a": 25.0, "sigma": 3.0, "s": 2.0}}, threads=1)
    sim.run(2)
    print("running", flush=True)
    try:
        sim.run(10**9)
        print("not interrupted", flush=True)
        sys.exit(1)
    except KeyboardInterrupt:
        print("interrupted", time.monotonic(), sim.step, flush=True)
    step = sim.step
    assert step > 2
    sim.checkpoint(ckpt)
    back = dpd_core.Simulation.restore(ckpt, threads=1)
    sim.run(3)
    back.run(3)
    assert sim.step == back.step == step + 3
    assert sim.state.positions.tobytes() == back.state.positions.tobytes()
    print("ok", flush=True)
""")


def test_sigint_during_run_raises_keyboard_interrupt_within_half_a_second(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path / "c.ckpt")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # a child that misses the signal would run for ever: kill it after two minutes, so the
    # readline below returns and the test fails instead of hanging CI
    watchdog = threading.Timer(120.0, proc.kill)
    watchdog.start()
    try:
        assert proc.stdout.readline().strip() == "running"
        time.sleep(1.0)  # well inside the long run
        sent = time.monotonic()
        os.kill(proc.pid, signal.SIGINT)
        line = proc.stdout.readline().split()
        assert line and line[0] == "interrupted", (line, proc.stderr.read())
        latency = float(line[1]) - sent
        assert 0 <= latency < 0.5, latency
        print(f"SIGINT to KeyboardInterrupt: {1000 * latency:.0f} ms")
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0 and out.strip() == "ok", (out, err)
    finally:
        watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
