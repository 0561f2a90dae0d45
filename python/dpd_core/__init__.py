"""dpd-core from Python: Dissipative Particle Dynamics with suspended solid bodies, in 2D and 3D.

The engine is the Rust library dpd-core; this package drives its one simulation type::

    import dpd_core
    sim = dpd_core.Simulation.from_scene("examples/scenes/fig6.toml")
    rheology = dpd_core.Rheology(every=10, after=2000)
    sim.operations.append(rheology)
    sim.run(12_000)
    print(sim.thermo["kbt"], rheology.viscosity())

A scene (TOML text, a scene file, or a dict of its keys) describes the box, the fluid, the
boundary, the integrator, the bodies and the run; operations (writers, samplers,
checkpoints, Python callables) act on the steps their triggers name; ``sim.state`` gives
the particles as numpy copies. ``dpd_core.study`` runs the paper's studies.
"""

from ._core import (
    __version__,
    Box,
    Callback,
    Checkpoint,
    GSD,
    Operation,
    Operations,
    RDF,
    Rheology,
    SceneError,
    Simulation,
    State,
    ThermoLog,
    UnstableError,
    XYZ,
)
from . import study

__all__ = [
    "__version__",
    "Box",
    "Callback",
    "Checkpoint",
    "GSD",
    "Operation",
    "Operations",
    "RDF",
    "Rheology",
    "SceneError",
    "Simulation",
    "State",
    "ThermoLog",
    "UnstableError",
    "XYZ",
    "study",
]
