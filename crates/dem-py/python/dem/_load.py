"""Reading H5MD files written by `dem-cli run` or `Simulation.write` back into numpy arrays."""
from dataclasses import dataclass, field
from typing import Dict

import numpy as np


@dataclass
class Trajectory:
    """Frames of an H5MD file: arrays indexed [frame, particle, component], SI units."""

    time: np.ndarray
    step: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    removed: np.ndarray
    radii: np.ndarray
    masses: np.ndarray
    ids: np.ndarray
    species: np.ndarray
    observables: Dict[str, np.ndarray] = field(default_factory=dict)
    scene: str = ""
    dt: float = float("nan")

    def __len__(self) -> int:
        return len(self.time)


def _open(path):
    import h5py

    try:
        return h5py.File(path, "r")
    except BlockingIOError:
        # still open for writing (by a Simulation's write(), or a running dem-cli): every frame is
        # flushed as written, so reading without HDF5's file lock sees the complete frames
        return h5py.File(path, "r", locking=False)


def _complete_frames(f) -> int:
    """Frames complete in every time series. The writer stores a frame's values first and its
    step and time entries after them, so a run killed while writing a frame can leave one more
    row of values than of steps or times; that row is not a frame and is left out."""
    groups = [f["particles/all"][name] for name in ("position", "velocity", "angular_velocity", "removed")]
    groups += list(f["observables"].values())
    return min(min(len(g["step"]), len(g["time"]), g["value"].shape[0]) for g in groups)


def load(path) -> Trajectory:
    """Reads every complete frame of an H5MD file written by this engine (also while it is being
    written, or after the run writing it was killed)."""
    with _open(path) as f:
        p = f["particles/all"]
        k = _complete_frames(f)
        obs = {name: g["value"][:k] for name, g in f["observables"].items()}
        params = f["parameters"].attrs
        scene = params.get("scene", "")
        if isinstance(scene, bytes):
            scene = scene.decode()
        return Trajectory(
            time=p["position/time"][:k],
            step=p["position/step"][:k],
            positions=p["position/value"][:k],
            velocities=p["velocity/value"][:k],
            angular_velocities=p["angular_velocity/value"][:k],
            removed=p["removed/value"][:k].astype(bool),
            radii=p["radius"][:],
            masses=p["mass"][:],
            ids=p["id"][:],
            species=p["species"][:],
            observables=obs,
            scene=str(scene),
            dt=float(params.get("dt", float("nan"))),
        )
