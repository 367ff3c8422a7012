"""The HDF5 output of `dem-cli run` is H5MD 1.1 that h5py and pyh5md read.

Runs a small scene through the CLI, then checks the layout (h5md metadata, particle time
series, fixed per-particle data, box, observables with units) with h5py, reads the positions
back with pyh5md, and checks that a killed run keeps every frame it flushed.
"""
import os
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"

SCENE = """
[simulation]
duration = 0.02
gravity = [0.0, 0.0, -9.81]

[output]
interval = 0.005

[[material]]
name = "glass"
density = 2500.0
stiffness = 2000.0
restitution = 0.5
friction = 0.5

[[particles]]
material = "glass"
radius = 0.5e-3
lattice = { min = [0.0, 0.0, 0.0], max = [0.006, 0.006, 0.006], spacing = 1.2e-3, jitter = 0.04 }

[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]
color = [0.2, 0.4, 0.6]
transparency = 0.25
"""


def run(tmp_path, text=SCENE, name="small"):
    scene = tmp_path / f"{name}.toml"
    scene.write_text(text)
    out = tmp_path / "out"
    subprocess.run([str(CLI), "run", str(scene), "--out", str(out), "--quiet"], check=True)
    return out / f"{name}.h5"


def test_layout_and_units(tmp_path):
    path = run(tmp_path)
    with h5py.File(path, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert "name" in f["h5md/creator"].attrs and "name" in f["h5md/author"].attrs
        pos = f["particles/all/position"]
        n = 125
        frames = 5  # t = 0, 5, 10, 15, 20 ms
        assert pos["value"].shape == (frames, n, 3)
        assert pos["step"].shape == (frames,) and pos["time"].shape == (frames,)
        dt = f["parameters"].attrs["dt"]
        # frame k at the step nearest k * interval
        assert np.allclose(pos["time"][:], [0.0, 0.005, 0.01, 0.015, 0.02], rtol=0, atol=0.5 * dt + 1e-12)
        assert np.all(np.diff(pos["step"][:]) > 0)
        assert pos["value"].attrs["unit"] == "m"
        assert f["particles/all/velocity/value"].attrs["unit"] == "m s-1"
        assert f["particles/all/radius"].shape == (n,)
        assert np.allclose(f["particles/all/radius"][:], 0.5e-3)
        assert f["particles/all/mass"].attrs["unit"] == "kg"
        assert sorted(f["particles/all/id"][:]) == list(range(n))
        box = f["particles/all/box"]
        assert box.attrs["dimension"] == 3
        assert [b.decode() if isinstance(b, bytes) else b for b in box.attrs["boundary"]] == ["none"] * 3
        for name in ["kinetic_energy", "rotational_energy", "potential_energy", "elastic_energy",
                     "contact_count", "max_overlap", "particle_count"]:
            g = f["observables"][name]
            assert g["value"].shape == (frames,), name
            assert np.array_equal(g["step"][:], pos["step"][:]), name
        assert np.all(f["observables/particle_count/value"][:] == n)
        # the particles fall: potential energy (-m g.r) drops, kinetic energy appears
        pe = f["observables/potential_energy/value"][:]
        ke = f["observables/kinetic_energy/value"][:]
        assert pe[-1] < pe[0] and ke[0] == 0.0 and ke[2] > 0.0
        wall = f["parameters/walls/0"].attrs
        assert wall["type"] == "plane"
        assert np.allclose(wall["color"], [0.2, 0.4, 0.6]) and np.allclose(wall["transparency"], 0.25)
        assert np.allclose(wall["orient"], [0, 0, 1])
        assert f["particles/all/removed/value"].shape == (frames, n)
        assert not f["particles/all/removed/value"][:].any()
        scene = f["parameters"].attrs["scene"]
        scene = scene.decode() if isinstance(scene, bytes) else scene
        assert "[[material]]" in scene


def test_pyh5md_reads_the_trajectory(tmp_path):
    pyh5md = pytest.importorskip("pyh5md", reason="pyh5md is installed by .ci/run; pip install pyh5md")
    path = run(tmp_path)
    with pyh5md.File(str(path), "r") as f:
        part = f.particles_group("all")
        pos = pyh5md.element(part, "position")
        assert pos.value.shape == (5, 125, 3)
        assert np.allclose(pos.time[:], [0.0, 0.005, 0.01, 0.015, 0.02], rtol=0, atol=1e-6)
        ke = pyh5md.element(f["observables"], "kinetic_energy")
        assert ke.value.shape == (5,)


def test_killed_run_keeps_flushed_frames(tmp_path):
    text = SCENE.replace("duration = 0.02", "duration = 20.0").replace("interval = 0.005", "interval = 0.001")
    scene = tmp_path / "long.toml"
    scene.write_text(text)
    out = tmp_path / "out"
    proc = subprocess.Popen([str(CLI), "run", str(scene), "--out", str(out), "--quiet"])
    path = out / "long.h5"
    deadline = time.time() + 60
    while time.time() < deadline and not path.exists():
        time.sleep(0.1)
    time.sleep(3.0)  # a frame every millisecond of simulated time: many frames in 3 s
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with h5py.File(path, "r") as f:
        t = f["particles/all/position/time"][:]
        v = f["particles/all/position/value"]
        assert len(t) >= 3, f"only {len(t)} frames survived"
        # a frame counts once its step and time are written, which the writer does after its
        # values: a kill between the two leaves one row of values more than of times, never less
        assert len(t) <= v.shape[0] <= len(t) + 1, f"{v.shape[0]} rows of positions for {len(t)} times"
        assert np.all(np.diff(t) > 0)
        assert np.all(np.isfinite(v[: len(t)]))
