"""Type stubs of the extension module (the engine)."""
from os import PathLike
from typing import Any, Callable, Dict, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.ArrayLike, Sequence[Sequence[float]]]

__version__: str

class SceneError(ValueError):
    """A scene file that cannot be used: the message names the file, line, column and key."""

class SimulationError(RuntimeError):
    """A run that cannot go on (non-finite state, the hard-sphere impact cap, an output failure)."""

class Simulation:
    """A simulation: from a scene file (`from_toml`) or built with the constructor and `add_*`."""

    def __init__(
        self,
        integrator: str = "soft",
        dt: Union[float, str, None] = None,
        gravity: Optional[Sequence[float]] = None,
        duration: float = 1.0,
        seed: int = 1,
        domain: Optional[Mapping[str, Any]] = None,
        threads: Optional[int] = None,
        **simulation_keys: Any,
    ) -> None: ...
    @staticmethod
    def from_toml(path: Union[str, PathLike], overrides: Optional[Mapping[str, Any]] = None, threads: Optional[int] = None) -> "Simulation": ...
    def add_material(self, name: str, density: float, **material_keys: Any) -> None: ...
    def add_particles(
        self,
        positions: ArrayLike,
        radii: Union[float, ArrayLike],
        material: str,
        velocities: Optional[ArrayLike] = None,
        angular_velocities: Optional[ArrayLike] = None,
        **particle_keys: Any,
    ) -> None: ...
    def add_wall(self, type: str, **wall_keys: Any) -> None: ...
    def add_pair(self, a: str, b: str, **pair_keys: Any) -> None: ...
    @property
    def scene_toml(self) -> str: ...
    def step(self, n: int = 1) -> None: ...
    def run(
        self,
        until: Optional[float] = None,
        callback: Optional[Callable[["Simulation"], Any]] = None,
        every: Optional[float] = None,
        progress: Optional[bool] = None,
    ) -> None: ...
    @property
    def time(self) -> float: ...
    @property
    def step_count(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def duration(self) -> float: ...
    def __len__(self) -> int: ...
    positions: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    def view(self, name: str) -> np.ndarray:
        """Live read-only view (no copy) of "positions", "velocities", "angular_velocities", "radii" or "masses"."""
    @property
    def radii(self) -> np.ndarray: ...
    @property
    def masses(self) -> np.ndarray: ...
    @property
    def ids(self) -> np.ndarray: ...
    @property
    def materials(self) -> np.ndarray: ...
    @property
    def removed(self) -> np.ndarray: ...
    def energy(self) -> Dict[str, float]: ...
    def contacts(self) -> Dict[str, np.ndarray]: ...
    def write(self, path: Union[str, PathLike]) -> None: ...
    def save_checkpoint(self, path: Union[str, PathLike]) -> None:
        """Writes the whole state to `path` atomically; `load_checkpoint` continues bit-identically."""
    def load_checkpoint(self, path: Union[str, PathLike]) -> None:
        """Restores a checkpoint of this scene (from `save_checkpoint` or `dem-cli run`)."""
    def close(self) -> None: ...
