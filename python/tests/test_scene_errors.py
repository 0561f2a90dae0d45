"""Every bad input of the scene tests (tests/scenes.rs, tests/cli.rs and the checks of
`Scene::validate`) raises a ValueError naming its key, from TOML text, a scene file and a dict;
bad values elsewhere name their parameter; a bad file names the file."""

import pytest

import dpd_core

# (TOML text, the dict of the same keys or None, the key the error names)
CASES = [
    # tests/scenes.rs
    ("dim = 2\ndtt = 0.01\n", {"dim": 2, "dtt": 0.01}, "dtt"),
    ('dim = 2\n\n[bodies]\nmodel = "spring"\nmodle = "frozen"\n',
     {"dim": 2, "bodies": {"model": "spring", "modle": "frozen"}}, "bodies.modle"),
    ('seed = 3\ndt = "fast"\n', {"seed": 3, "dt": "fast"}, "dt"),
    ('dim = 2\n# the scheme\nintegrator = "leapfrog"\n', {"dim": 2, "integrator": "leapfrog"}, "integrator"),
    ("dim = 2\nbox = 10.0\ndensity = -4.0\n", {"dim": 2, "box": 10.0, "density": -4.0}, "density"),
    ("[fluid]\nkbt = 1.0\n\n[run]\nsteps = 100\nblocks = 1\n",
     {"fluid": {"kbt": 1.0}, "run": {"steps": 100, "blocks": 1}}, "run.blocks"),
    ('[bodies]\nmodel = "glass"\ncount = 3\n', {"bodies": {"model": "glass", "count": 3}}, "bodies.model"),
    ('[bodies]\nlayout = "paper"\nradius = 0.001\nfractions = [0.2]\n',
     {"bodies": {"layout": "paper", "radius": 0.001, "fractions": [0.2]}}, "bodies.fractions"),
    # tests/cli.rs
    ("dim = 2\nboxx = 10.0\n", {"dim": 2, "boxx": 10.0}, "boxx"),
    ('dim = 2\n[run]\nsteps = "many"\n', {"dim": 2, "run": {"steps": "many"}}, "run.steps"),
    ("dim = 2\ndensity = -1.0\n", {"dim": 2, "density": -1.0}, "density"),
    # Scene::validate, key by key
    ("dim = 4\n", {"dim": 4}, "dim"),
    ("box = 0.0\n", {"box": 0.0}, "box"),
    ("box = nan\n", {"box": float("nan")}, "box"),
    ("box = 2.0\n", {"box": 2.0}, "box"),
    ("density = 1e9\n", {"density": 1e9}, "density"),
    ("density = 0.001\n", {"density": 0.001}, "density"),
    ("dt = -0.01\n", {"dt": -0.01}, "dt"),
    ("dt = inf\n", {"dt": float("inf")}, "dt"),
    ("skin = -0.1\n", {"skin": -0.1}, "skin"),
    ("threads = 0\n", {"threads": 0}, "threads"),
    ("[fluid]\na = inf\n", {"fluid": {"a": float("inf")}}, "fluid.a"),
    ("[fluid]\nsigma = -3.0\n", {"fluid": {"sigma": -3.0}}, "fluid.sigma"),
    ("[fluid]\nkbt = -1.0\n", {"fluid": {"kbt": -1.0}}, "fluid.kbt"),
    ("[fluid]\ns = 0.0\n", {"fluid": {"s": 0.0}}, "fluid.s"),
    ("[fluid]\nkbt = 0.0\nsigma = 3.0\n", {"fluid": {"kbt": 0.0, "sigma": 3.0}}, "fluid.sigma"),
    ('[boundary]\nkind = "lees-edwards"\nshear_rate = 0.0\n',
     {"boundary": {"kind": "lees-edwards", "shear_rate": 0.0}}, "boundary.shear_rate"),
    ('[boundary]\nkind = "moebius"\n', {"boundary": {"kind": "moebius"}}, "boundary.kind"),
    ("[run]\nsteps = 0\n", {"run": {"steps": 0}}, "run.steps"),
    ("[run]\nsample_every = 0\n", {"run": {"sample_every": 0}}, "run.sample_every"),
    ("[run]\nsteps = 100\nsample_every = 10\nblocks = 20\n",
     {"run": {"steps": 100, "sample_every": 10, "blocks": 20}}, "run.steps"),
    ("[run]\nprofile_bins = 1\n", {"run": {"profile_bins": 1}}, "run.profile_bins"),
    ('dim = 2\n[bodies]\nlayout = "octahedron"\ncount = 1\n',
     {"dim": 2, "bodies": {"layout": "octahedron", "count": 1}}, "bodies.layout"),
    ("[bodies]\nstiffness = 0.0\ncount = 1\n", {"bodies": {"stiffness": 0.0, "count": 1}}, "bodies.stiffness"),
    ("[bodies]\ndilute_max = -0.1\ncount = 1\n", {"bodies": {"dilute_max": -0.1, "count": 1}}, "bodies.dilute_max"),
    ("[bodies]\ndiffusion_window = 0.1\ncount = 1\n",
     {"bodies": {"diffusion_window": 0.1, "count": 1}}, "bodies.diffusion_window"),
    ("[bodies]\nradius = -0.4\ncount = 1\n", {"bodies": {"radius": -0.4, "count": 1}}, "bodies.radius"),
    ("[bodies]\nmin_distance = -1.0\ncount = 1\n", {"bodies": {"min_distance": -1.0, "count": 1}}, "bodies.min_distance"),
    ("[bodies]\ncount = 2\nradius = 0.4\nfractions = [0.1]\n",
     {"bodies": {"count": 2, "radius": 0.4, "fractions": [0.1]}}, "bodies.count"),
    ('[bodies]\nmodel = "spring"\n', {"bodies": {"model": "spring"}}, "bodies.count"),
    ("[bodies]\nfractions = [0.1]\n", {"bodies": {"fractions": [0.1]}}, "bodies.radius"),
    ('[bodies]\nplacement = "centre"\ncount = 2\n', {"bodies": {"placement": "centre", "count": 2}}, "bodies.placement"),
    ("[bodies]\nexcluded_volume = -1.0\ncount = 1\n", {"bodies": {"excluded_volume": -1.0, "count": 1}}, "bodies.excluded_volume"),
    ("[bodies]\nexcluded_volume = 60.0\ncount = 2\n", {"bodies": {"excluded_volume": 60.0, "count": 2}}, "bodies.excluded_volume"),
    ("[bodies]\ncount = 200\n", {"bodies": {"count": 200}}, "bodies.count"),
    ('[output]\ntrajectory = "run.pdb"\n', {"output": {"trajectory": "run.pdb"}}, "output.trajectory"),
    ('[output]\ntrajectory = "t.gsd"\ntrajectory_every = 0\n',
     {"output": {"trajectory": "t.gsd", "trajectory_every": 0}}, "output.trajectory_every"),
    ("[output]\nlog_every = 0\n", {"output": {"log_every": 0}}, "output.log_every"),
    ('[output]\nlog = "/nonexistent-dir/x.csv"\n', {"output": {"log": "/nonexistent-dir/x.csv"}}, "output.log"),
    ("[output]\ncheckpoint_every = 0\n", {"output": {"checkpoint_every": 0}}, "output.checkpoint_every"),
    ('[output]\ncheckpoint = "/nonexistent-dir/c.ckpt"\n',
     {"output": {"checkpoint": "/nonexistent-dir/c.ckpt"}}, "output.checkpoint"),
]


def check(err, key):
    e = err.value
    assert isinstance(e, ValueError) and isinstance(e, dpd_core.SceneError)
    assert e.key == key, (e.key, key, str(e))
    assert f"`{key}`" in str(e), str(e)
    assert "\n" not in str(e), str(e)  # one line


@pytest.mark.parametrize("text,_,key", CASES, ids=[c[2] + ":" + c[0].splitlines()[-1][:30] for c in CASES])
def test_a_bad_scene_text_names_its_key_and_line(text, _, key):
    with pytest.raises(ValueError) as err:
        dpd_core.Simulation.from_toml(text)
    check(err, key)
    e = err.value
    assert e.path == "<toml>"
    assert str(e).startswith(f"<toml>:{e.line}: ")
    # the line is the key's (or its table's) when the key is set in the text
    last = key.split(".")[-1]
    lines = text.splitlines()
    if 0 < e.line <= len(lines) and any(l.strip().startswith(last) for l in lines):
        assert lines[e.line - 1].strip().startswith((last, "[")), (e.line, text)


@pytest.mark.parametrize("_,d,key", CASES, ids=[c[2] + ":" + c[0].splitlines()[-1][:30] for c in CASES])
def test_a_bad_scene_dict_names_its_key(_, d, key):
    with pytest.raises(ValueError) as err:
        dpd_core.Simulation.from_dict(d)
    check(err, key)
    assert str(err.value).startswith(f"<dict>: `{key}`: ")


@pytest.mark.parametrize("text,_,key", CASES[:6], ids=[c[2] for c in CASES[:6]])
def test_a_bad_scene_file_names_its_path_line_and_key(scene_file, text, _, key):
    path = scene_file(text, "bad.toml")
    with pytest.raises(ValueError) as err:
        dpd_core.Simulation.from_scene(path)
    check(err, key)
    assert err.value.path == str(path)
    assert str(err.value).startswith(f"{path}:")


def test_a_syntax_error_is_located():
    with pytest.raises(ValueError) as err:
        dpd_core.Simulation.from_toml("dim = 2\n[run\nsteps = 3\n")
    assert err.value.line == 2


def test_a_missing_scene_file_is_an_os_error_naming_it(tmp_path):
    missing = tmp_path / "nowhere.toml"
    with pytest.raises(OSError, match="nowhere.toml"):
        dpd_core.Simulation.from_scene(missing)


def test_a_value_a_dict_cannot_hold_is_named():
    with pytest.raises(ValueError, match="fluid.kbt"):
        dpd_core.Simulation.from_dict({"fluid": {"kbt": object()}})


def test_bad_arguments_name_their_parameter(tmp_path):
    sim = dpd_core.Simulation.from_dict({})
    cases = [
        (lambda: sim.run(-1), "steps"),
        (lambda: dpd_core.Simulation.from_dict({}, run=3), "run"),
        (lambda: dpd_core.Simulation.from_dict({}, threads=0), "threads"),
        (lambda: setattr(sim, "threads", 0), "threads"),
        (lambda: dpd_core.GSD(tmp_path / "t.txt"), "path"),
        (lambda: dpd_core.GSD(tmp_path / "t.gsd", every=0), "every"),
        (lambda: dpd_core.GSD(tmp_path / "no" / "t.gsd"), "trajectory"),
        (lambda: dpd_core.XYZ(tmp_path / "t.gsd"), "path"),
        (lambda: dpd_core.ThermoLog(tmp_path / "t.csv", columns=["kbt", "colour"]), "colour"),
        (lambda: dpd_core.ThermoLog(tmp_path / "t.csv", every=-5), "every"),
        (lambda: dpd_core.Checkpoint(tmp_path / "c.ckpt", every=0), "every"),
        (lambda: dpd_core.Rheology(every=0), "every"),
        (lambda: dpd_core.Rheology(after=-1), "after"),
        (lambda: dpd_core.RDF(r_max=-1.0), "r_max"),
        (lambda: dpd_core.RDF(dr=0.0), "dr"),
        (lambda: dpd_core.Callback(42), "func"),
    ]
    for call, name in cases:
        with pytest.raises(ValueError, match=name):
            call()
    rdf = dpd_core.RDF(r_max=6.0)  # more than half the box side
    with pytest.raises(ValueError, match="r_max"):
        sim.operations.append(rdf)
    r = dpd_core.Rheology()
    sim.operations.append(r)
    sim.run(50)
    with pytest.raises(ValueError, match="rate"):
        r.viscosity()  # a periodic box has no shear rate
    with pytest.raises(ValueError, match="blocks"):
        r.kbt(blocks=1)
    with pytest.raises(ValueError, match="fluid"):
        r.relative_viscosity("water", )
    with pytest.raises(TypeError):
        sim.operations.append(42)


def test_a_bad_checkpoint_names_its_file(tmp_path):
    with pytest.raises(OSError, match="missing.ckpt"):
        dpd_core.Simulation.restore(tmp_path / "missing.ckpt")
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"not a checkpoint at all, just text" * 4)
    with pytest.raises(ValueError, match="junk.ckpt"):
        dpd_core.Simulation.restore(junk)
    sim = dpd_core.Simulation.from_dict({})
    good = tmp_path / "good.ckpt"
    sim.checkpoint(good)
    data = bytearray(good.read_bytes())
    data[len(data) // 2] ^= 0xFF
    cut = tmp_path / "flipped.ckpt"
    cut.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="flipped.ckpt"):
        dpd_core.Simulation.restore(cut)
    short = tmp_path / "short.ckpt"
    short.write_bytes(good.read_bytes()[:100])
    with pytest.raises(ValueError, match="short.ckpt"):
        dpd_core.Simulation.restore(short)


def test_a_rust_panic_is_a_runtime_error_not_a_panic_exception():
    with pytest.raises(RuntimeError, match="a Rust panic: boom") as err:
        dpd_core._core._panic_for_tests("boom")
    assert type(err.value).__name__ != "PanicException"
    sim = dpd_core.Simulation.from_dict({})
    sim._append_panicking_operation(7)
    with pytest.raises(RuntimeError, match="a Rust panic") as err:
        sim.run(20)
    assert type(err.value).__name__ != "PanicException"
    assert sim.step == 7  # stopped at a step boundary, still readable
