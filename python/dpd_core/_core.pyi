"""Type stubs of the extension module dpd_core._core (re-exported by dpd_core)."""

import os
from typing import Any, Callable, Iterator, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "os.PathLike[str]"]
_Pair = Tuple[float, float]
Op = Union["GSD", "XYZ", "ThermoLog", "Checkpoint", "Rheology", "RDF", "Callback", Callable[["Simulation"], Any]]

class SceneError(ValueError):
    """A scene that is not valid; `path`, `line` (0 when unknown) and `key` say where."""

    path: str
    line: int
    key: str

class UnstableError(RuntimeError):
    """The run went numerically unstable and stopped before writing garbage."""

class Box:
    """The box of a simulation."""

    @property
    def kind(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def lengths(self) -> npt.NDArray[np.float64]: ...
    @property
    def Lx(self) -> float: ...
    @property
    def Ly(self) -> float: ...
    @property
    def Lz(self) -> float: ...
    @property
    def volume(self) -> float: ...
    @property
    def shear_rate(self) -> float: ...
    @property
    def image_offset(self) -> float: ...
    @property
    def xy(self) -> float: ...
    @property
    def strain(self) -> float: ...

class State:
    """The particles of a simulation; every read is a fresh numpy copy, row i the particle of id i."""

    @property
    def positions(self) -> npt.NDArray[np.float64]:
        """N x dim, in the box; settable (positions inside the box)."""
    @positions.setter
    def positions(self, value: npt.ArrayLike) -> None: ...
    @property
    def velocities(self) -> npt.NDArray[np.float64]:
        """N x dim; settable (finite velocities)."""
    @velocities.setter
    def velocities(self, value: npt.ArrayLike) -> None: ...
    @property
    def ids(self) -> npt.NDArray[np.uint32]: ...
    @property
    def typeid(self) -> npt.NDArray[np.uint32]: ...
    @property
    def body(self) -> npt.NDArray[np.int32]: ...
    @property
    def n(self) -> int: ...
    def snapshot(self) -> dict[str, np.ndarray]:
        """Every array at once: positions, velocities, ids, typeid, body."""

class Operations:
    """The operations of a simulation, in the order they act."""

    def append(self, op: Op) -> None: ...
    def extend(self, ops: Sequence[Op]) -> None: ...
    def remove(self, op: Any) -> None: ...
    def clear(self) -> None: ...
    def names(self) -> list[str]: ...
    def __len__(self) -> int: ...
    def __iter__(self) -> Iterator[Any]: ...
    def __getitem__(self, key: Union[int, str]) -> Any: ...
    def __contains__(self, op: Any) -> bool: ...

class Simulation:
    """A DPD simulation in 2D or 3D, built from a scene or restored from a checkpoint."""

    @staticmethod
    def from_toml(text: str, run: int = 0, threads: Optional[int] = None) -> "Simulation":
        """The simulation of a scene given as TOML text (SceneError on a bad scene)."""
    @staticmethod
    def from_scene(path: _Path, run: int = 0, threads: Optional[int] = None) -> "Simulation":
        """The simulation of a scene file (OSError if missing, SceneError if bad)."""
    @staticmethod
    def from_dict(scene: Mapping[str, Any], run: int = 0, threads: Optional[int] = None) -> "Simulation":
        """The simulation of a scene given as a dict of the scene file's keys."""
    @staticmethod
    def restore(path: _Path, threads: Optional[int] = None) -> "Simulation":
        """Continue the checkpoint at path, bit for bit."""
    def run(self, steps: int) -> None:
        """Run steps steps (GIL released; Ctrl-C raises KeyboardInterrupt at a step boundary)."""
    def run_until(self, step: int) -> None:
        """Run until the step count reaches step."""
    def checkpoint(self, path: _Path) -> None:
        """Write a checkpoint now."""
    def report(self) -> dict[str, Any]:
        """The scene samplers' report (a simulation built from a scene)."""
    @property
    def step(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @threads.setter
    def threads(self, n: int) -> None: ...
    @property
    def box(self) -> Box: ...
    @property
    def state(self) -> State: ...
    @property
    def thermo(self) -> dict[str, Any]:
        """kbt, kbt_solvent, kbt_constituents, pressure, pressure_tensor (dim x dim), step."""
    @property
    def operations(self) -> Operations: ...

class _OperationBase:
    @property
    def name(self) -> Optional[str]: ...
    @property
    def attached(self) -> bool: ...
    @property
    def kind(self) -> str: ...

class GSD(_OperationBase):
    """A GSD trajectory (HOOMD schema), a frame every `every` steps."""

    def __init__(self, path: _Path, every: int = 100, after: int = 0) -> None: ...
    @property
    def path(self) -> "os.PathLike[str]": ...
    @property
    def every(self) -> int: ...
    @property
    def n_frames(self) -> int: ...

class XYZ(_OperationBase):
    """An extended XYZ trajectory, a frame every `every` steps."""

    def __init__(self, path: _Path, every: int = 100, after: int = 0) -> None: ...
    @property
    def path(self) -> "os.PathLike[str]": ...
    @property
    def every(self) -> int: ...
    @property
    def n_frames(self) -> int: ...

class ThermoLog(_OperationBase):
    """A CSV thermo log, a row every `every` steps."""

    def __init__(self, path: _Path, every: int = 100, columns: Optional[Sequence[str]] = None, after: int = 0) -> None: ...
    @property
    def path(self) -> "os.PathLike[str]": ...
    @property
    def every(self) -> int: ...
    @property
    def columns(self) -> list[str]: ...
    @property
    def rows(self) -> int: ...
    def last(self) -> Optional[dict[str, float]]: ...

class Checkpoint(_OperationBase):
    """A checkpoint every `every` steps and at the end of every run."""

    def __init__(self, path: _Path, every: int = 10000) -> None: ...
    @property
    def path(self) -> "os.PathLike[str]": ...
    @property
    def every(self) -> int: ...

class Rheology(_OperationBase):
    """kBT, the pressure tensor and the velocity profile, block-averaged."""

    def __init__(self, every: int = 10, after: int = 0, profile_bins: int = 20) -> None: ...
    @property
    def every(self) -> int: ...
    @property
    def samples(self) -> int: ...
    def viscosity(self, rate: Optional[float] = None, blocks: int = 20) -> _Pair:
        """eta = -<P_xy> / rate and its standard error."""
    def relative_viscosity(self, fluid: Union["Rheology", _Pair], blocks: int = 20) -> _Pair:
        """eta / eta_0 against the fluid, errors propagated."""
    def kbt(self, blocks: int = 20) -> _Pair: ...
    def kbt_solvent(self, blocks: int = 20) -> _Pair: ...
    def kbt_constituents(self, blocks: int = 20) -> _Pair: ...
    def pressure(self, blocks: int = 20) -> _Pair: ...
    def pressure_tensor(self, blocks: int = 20) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def measured_shear_rate(self, blocks: int = 20) -> Optional[_Pair]: ...
    def series(self) -> dict[str, npt.NDArray[np.float64]]: ...

class RDF(_OperationBase):
    """g(r) among particles of some species, or around the body centres."""

    def __init__(
        self,
        every: int = 10,
        r_max: float = 3.0,
        dr: float = 0.01,
        species: Optional[Sequence[int]] = None,
        around_bodies: bool = False,
        after: int = 0,
    ) -> None: ...
    @property
    def every(self) -> int: ...
    @property
    def samples(self) -> int: ...
    def g(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def result(self, blocks: int = 20) -> dict[str, npt.NDArray[np.float64]]: ...
    def exclusion_radius(self, threshold: float = 0.01) -> Optional[float]: ...

class Callback(_OperationBase):
    """A Python callable func(sim) called every `every` steps after step `after`."""

    def __init__(self, func: Callable[[Simulation], Any], every: int = 1, after: int = 0) -> None: ...
    @property
    def func(self) -> Callable[[Simulation], Any]: ...
    @property
    def every(self) -> int: ...

class Operation:
    """An operation the simulation holds from its scene or checkpoint."""

    @property
    def name(self) -> str: ...
    @property
    def kind(self) -> str: ...

def temperature_study(
    kbt: float = 1.0,
    r_eff: float = 0.38,
    models: Sequence[str] = ("spring", "spring-newton-euler", "frozen"),
    phis: Sequence[float] = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4),
    steps: int = 10000,
    equilibrate: int = 2000,
    seed: int = 1,
    box_length: float = 10.0,
    stiffness: float = 3000.0,
    layout: str = "paper",
    every: int = 10,
    blocks: int = 20,
    threads: Optional[int] = None,
) -> dict[str, Any]: ...
def viscosity_study(
    model: str = "spring",
    kbts: Sequence[float] = (1.0,),
    rates: Sequence[float] = (0.1,),
    phis: Sequence[float] = (0.0, 0.05, 0.1),
    r_eff: Sequence[float] = (0.38,),
    steps: int = 10000,
    equilibrate: int = 2000,
    seed: int = 1,
    box_length: float = 10.0,
    stiffness: float = 3000.0,
    layout: str = "paper",
    every: int = 10,
    blocks: int = 20,
    threads: Optional[int] = None,
    reference_factor: int = 1,
) -> dict[str, Any]: ...
def relative(points: Any, area: float = 100.0, dilute_max: float = 0.12) -> dict[str, Any]: ...
def hydrodynamic_radius(
    points: Sequence[Tuple[int, float, float]], eta0: _Pair, volume: float = 100.0, dim: int = 2
) -> dict[str, Any]: ...
def run_scene(
    scene: Union[_Path, str, Mapping[str, Any]],
    steps: Optional[int] = None,
    equilibrate: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
) -> dict[str, Any]: ...
def ring_for_hydrodynamic_radius(r_h: float) -> dict[str, Any]: ...
def _panic_for_tests(message: str) -> None: ...
