"""The Python module `dem` (crates/dem-py): the same engine as dem-cli.

- a TOML scene run from Python gives a bit-identical state to `dem-cli run` of the same scene
  (soft and hard spheres), and a scene built with add_* calls equals its TOML twin;
- state arrays have the right shapes, dtypes and values; setters validate shape and dtype;
- each error class gives its exception;
- a sweep over restitution gives the achieved restitutions within 0.5%;
- write/load round trip; Ctrl-C (KeyboardInterrupt) leaves the state intact; the GIL is released.
"""
import math
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import dem

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"

SOFT = """
[simulation]
duration = 0.01
gravity = [0.0, 0.0, -9.81]
seed = 3

[output]
interval = 0.01

[[material]]
name = "glass"
density = 2500.0
stiffness = 2000.0
restitution = 0.5
friction = 0.5
rolling-friction = 0.1

[[particles]]
material = "glass"
radius = { min = 0.4e-3, max = 0.6e-3 }
lattice = { min = [0.0, 0.0, 0.0], max = [0.0085, 0.0085, 0.0085], spacing = 1.4e-3, jitter = 0.05 }

[[wall]]
type = "plane"

[[wall]]
type = "cylinder-infinite"
radius = 0.009
origin = [0.004, 0.004, 0.0]
"""

HARD = """
[simulation]
integrator = "hard"
duration = 0.05
dt = 1e-4
gravity = [0.0, 0.0, -9.81]
seed = 4

[output]
interval = 0.05

[[material]]
name = "grain"
density = 2500.0
restitution = 0.8
tangential-restitution = 0.4

[[particles]]
material = "grain"
radius = 0.002
random = { region = { box = { min = [-0.03, -0.03, 0.01], max = [0.03, 0.03, 0.06] } }, count = 300 }
random-velocity = { speed = 0.5 }

[[wall]]
type = "plane"

[[wall]]
type = "shell"
radius = 0.1
open-angle = 120.0
origin = [0.0, 0.0, 0.09]
"""


def cli_final_state(tmp_path, text, name):
    scene = tmp_path / f"{name}.toml"
    scene.write_text(text)
    out = tmp_path / f"{name}-out"
    subprocess.run([str(CLI), "run", str(scene), "--out", str(out), "--quiet"], check=True)
    return scene, dem.load(out / f"{name}.h5")


@pytest.mark.parametrize("name,text", [("soft", SOFT), ("hard", HARD)])
def test_toml_scene_from_python_is_bit_identical_to_the_cli(tmp_path, name, text):
    scene, traj = cli_final_state(tmp_path, text, name)
    sim = dem.Simulation.from_toml(scene)
    sim.run(progress=False)
    assert sim.step_count == traj.step[-1]
    np.testing.assert_array_equal(sim.positions, traj.positions[-1])
    np.testing.assert_array_equal(sim.velocities, traj.velocities[-1])
    np.testing.assert_array_equal(sim.angular_velocities, traj.angular_velocities[-1])
    # and on one thread, cut into uneven calls
    sim1 = dem.Simulation.from_toml(scene, threads=1)
    total = sim.step_count
    sim1.step(7)
    sim1.step(total - 7)
    np.testing.assert_array_equal(sim1.positions, sim.positions)


def test_scene_built_in_python_equals_its_toml_twin(tmp_path):
    rng = np.random.default_rng(1)
    pos = np.stack(np.meshgrid(*[np.arange(6) * 1.3e-3 + 0.7e-3] * 3, indexing="ij"), -1).reshape(-1, 3)
    pos[:, :2] += rng.uniform(-5e-5, 5e-5, size=(len(pos), 2))
    radii = rng.uniform(0.45e-3, 0.55e-3, size=len(pos))
    vel = rng.normal(0, 0.01, size=pos.shape)

    def build():
        sim = dem.Simulation(gravity=[0.0, 0.0, -9.81], duration=0.005, seed=2)
        sim.add_material("glass", density=2500.0, stiffness=2000.0, restitution=0.5, friction=0.5)
        sim.add_particles(pos, radii=radii, velocities=vel, material="glass")
        sim.add_wall("plane")
        sim.add_wall("cylinder-finite", origin=[4e-3, 4e-3, 4e-3], radius=6e-3, length=8e-3, taper=0.1, angular_speed=2.0)
        return sim

    built = build()
    text = built.scene_toml
    assert "[[particles]]" in text and "radii" in text
    twin_path = tmp_path / "twin.toml"
    twin_path.write_text(text)
    twin = dem.Simulation.from_toml(twin_path)
    built.run(progress=False)
    twin.run(progress=False)
    assert built.step_count == twin.step_count > 0
    np.testing.assert_array_equal(built.positions, twin.positions)
    np.testing.assert_array_equal(built.angular_velocities, twin.angular_velocities)
    # the input arrays arrived exactly
    fresh = build()
    np.testing.assert_array_equal(fresh.positions, pos)
    np.testing.assert_array_equal(fresh.radii, radii)
    np.testing.assert_array_equal(fresh.velocities, vel)


def test_state_arrays_shapes_dtypes_values_and_setters(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SOFT)
    sim = dem.Simulation.from_toml(scene)
    n = len(sim)
    assert n == 6 ** 3
    for name in ["positions", "velocities", "angular_velocities"]:
        a = getattr(sim, name)
        assert a.shape == (n, 3) and a.dtype == np.float64, name
    assert sim.radii.shape == (n,) and sim.radii.dtype == np.float64
    assert sim.ids.dtype == np.uint64 and list(sim.ids) == list(range(n))
    m = 2500.0 * 4.0 / 3.0 * math.pi * sim.radii ** 3
    np.testing.assert_allclose(sim.masses, m, rtol=1e-15)
    assert sim.removed.dtype == np.bool_ and not sim.removed.any()
    assert sim.time == 0.0 and sim.step_count == 0
    e = sim.energy()
    assert set(e) >= {"kinetic", "rotational", "gravitational", "elastic", "total"}
    assert e["gravitational"] == pytest.approx(float(np.sum(sim.masses * 9.81 * sim.positions[:, 2])), rel=1e-12)
    # setters
    x = sim.positions
    x[:, 2] += 1e-4
    sim.positions = x
    np.testing.assert_array_equal(sim.positions, x)
    v = np.zeros((n, 3))
    v[:, 0] = 0.01
    sim.velocities = v
    assert sim.energy()["kinetic"] == pytest.approx(0.5 * 0.01 ** 2 * sim.masses.sum(), rel=1e-12)
    with pytest.raises(ValueError, match=r"shape \(216, 3\)"):
        sim.positions = np.zeros((n - 1, 3))
    with pytest.raises(TypeError, match="float64"):
        sim.velocities = np.zeros((n, 3), dtype=np.float32)
    with pytest.raises(ValueError, match="finite"):
        sim.velocities = np.full((n, 3), np.nan)
    for _ in range(100):  # until the bottom layer lands on the floor
        sim.step(1000)
        c = sim.contacts()
        if len(c["i"]):
            break
    k = len(c["i"])
    assert k > 0 and c["force"].shape == (k, 3) and c["overlap"].shape == (k,) and c["wall"].dtype == np.bool_
    assert (c["overlap"] > 0).all()
    assert sim.time == pytest.approx(sim.step_count * sim.dt, rel=1e-12)


def test_error_classes(tmp_path):
    with pytest.raises(FileNotFoundError):
        dem.Simulation.from_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(SOFT.replace("restitution = 0.5", "restitusion = 0.5"))
    with pytest.raises(dem.SceneError, match=r"bad.toml:\d+:\d+") as info:
        dem.Simulation.from_toml(bad)
    assert "did you mean `restitution`" in str(info.value)
    assert isinstance(info.value, ValueError)
    with pytest.raises(dem.SceneError, match="simulation.dt"):
        dem.Simulation.from_toml(tmp_path / ".." / tmp_path.name / "bad.toml" if False else _good(tmp_path), overrides={"simulation.dt": 1.0})
    sim = dem.Simulation()
    with pytest.raises(ValueError, match=r"material\[0\].restitution"):
        sim.add_material("glass", density=2500.0, stiffness=2000.0, restitution=2.0)
    sim = dem.Simulation()
    with pytest.raises(ValueError, match="did you mean `friction`"):
        sim.add_material("glass", density=2500.0, stiffness=2000.0, restitution=0.5, frictoin=0.3)
    sim = dem.Simulation()
    sim.add_material("glass", density=2500.0, stiffness=2000.0, restitution=0.5)
    with pytest.raises(ValueError, match="shape"):
        sim.add_particles(np.zeros((3, 2)), radii=1e-3, material="glass")
    with pytest.raises(ValueError, match="no material named"):
        sim.add_particles(np.zeros((1, 3)), radii=1e-3, material="glas")
    with pytest.raises(ValueError, match="not a wall type"):
        sim.add_wall("cylindre")
    # the hard-sphere impact cap: a SimulationError, not a crash
    sim = dem.Simulation(integrator="hard", dt=1e-3, gravity=[0, 0, -9.81], collapse_speed=0.0, max_collisions_per_step=50)
    sim.add_material("m", density=2500.0, restitution=0.5)
    sim.add_particles([[0.0, 0.0, 0.05]], radii=0.01, material="m")
    sim.add_wall("plane")
    with pytest.raises(dem.SimulationError, match="impacts"):
        sim.step(2000)
    with pytest.raises(RuntimeError, match="scene is fixed"):
        sim.add_wall("plane")


def _good(tmp_path):
    p = tmp_path / "good.toml"
    p.write_text(SOFT)
    return p


def test_restitution_sweep_from_python():
    """Head-on impacts of two spheres (Hooke, no gravity) over restitutions 0.1..0.9: the achieved
    restitution -(v2 - v1)' / (v2 - v1) within 0.5% of the requested one at the automatic dt."""
    for e in [0.1, 0.3, 0.5, 0.7, 0.9]:
        sim = dem.Simulation(duration=0.01)
        sim.add_material("m", density=2500.0, stiffness=1.0e4, restitution=e)
        sim.add_particles([[0.0, 0.0, 0.0], [2.2e-3, 0.0, 0.0]], radii=1e-3, velocities=[[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]], material="m")
        before = -0.2
        while True:
            sim.step(20)
            if len(sim.contacts()["i"]) == 0 and sim.velocities[0, 0] < 0.1:
                break
        v = sim.velocities
        achieved = (v[1, 0] - v[0, 0]) / -before
        assert abs(achieved / e - 1) < 0.005, f"e = {e}: achieved {achieved}"


def _two_frames(tmp_path):
    """A simulation that wrote frames at steps 0 and 30 to tmp_path/frames.h5 (file still open)."""
    sim = dem.Simulation.from_toml(_good(tmp_path))
    path = tmp_path / "frames.h5"
    sim.write(path)
    sim.step(30)
    sim.write(path)
    return sim, path


def test_write_and_load_round_trip(tmp_path):
    sim, path = _two_frames(tmp_path)
    t = dem.load(path)  # while the writer still holds the file
    sim.close()
    assert len(t) == 2 and t.positions.shape == (2, len(sim), 3)
    np.testing.assert_array_equal(t.positions[1], sim.positions)
    assert list(t.step) == [0, 30]
    assert t.observables["kinetic_energy"][1] == pytest.approx(sim.energy()["kinetic"], rel=1e-14)
    assert "[[material]]" in t.scene


def test_load_leaves_out_a_frame_killed_before_its_steps(tmp_path):
    import h5py

    sim, path = _two_frames(tmp_path)
    sim.close()
    # what a kill between a frame's values and its step entries leaves: one more row of values
    with h5py.File(path, "r+") as f:
        v = f["particles/all/position/value"]
        v.resize(v.shape[0] + 1, axis=0)
    t = dem.load(path)
    assert len(t) == 2 and t.positions.shape[0] == 2 and t.velocities.shape[0] == 2
    assert all(len(o) == 2 for o in t.observables.values())
    np.testing.assert_array_equal(t.positions[1], sim.positions)


def test_ctrl_c_interrupts_run_with_state_intact(tmp_path):
    import _thread
    import signal

    sim = dem.Simulation.from_toml(_good(tmp_path), overrides={"simulation.duration": 100.0})
    # a process started in the background by a non-interactive shell ignores SIGINT, and then
    # interrupt_main does nothing: give SIGINT Python's own handler for this test
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.run(progress=False)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    n = sim.step_count
    assert 0 < n < round(100.0 / sim.dt)
    assert np.isfinite(sim.positions).all()
    assert sim.time == pytest.approx(n * sim.dt, rel=1e-12)
    sim.step(5)  # and it goes on
    assert sim.step_count == n + 5


def test_gil_is_released_while_stepping(tmp_path):
    sim = dem.Simulation.from_toml(_good(tmp_path), overrides={"simulation.duration": 100.0}, threads=1)
    done = threading.Event()

    def work():
        sim.step(100000)
        done.set()

    th = threading.Thread(target=work)
    count = 0
    th.start()
    t0 = time.perf_counter()
    while not done.is_set():
        count += 1
        time.sleep(0.001)
    th.join()
    elapsed = time.perf_counter() - t0
    # with the GIL held by step(), this loop could not run at all until it returned
    assert elapsed > 0.05 and count > 10, (elapsed, count)


def test_run_callback_every_and_until(tmp_path):
    sim = dem.Simulation.from_toml(_good(tmp_path))
    times = []
    sim.run(until=0.002, every=0.0005, callback=lambda s: times.append(round(s.time / s.dt)), progress=False)
    k, last = round(0.0005 / sim.dt), round(0.002 / sim.dt)
    # every `every` seconds (rounded to whole steps), and once more at the end if that is not one
    expect = list(range(k, last + 1, k))
    if expect[-1] != last:
        expect.append(last)
    assert times == expect
    assert sim.step_count == last


def test_live_views_share_engine_memory(tmp_path):
    sim = dem.Simulation.from_toml(_good(tmp_path))
    x = sim.view("positions")
    r = sim.view("radii")
    assert x.shape == (len(sim), 3) and x.dtype == np.float64 and not x.flags.writeable
    np.testing.assert_array_equal(x, sim.positions)
    np.testing.assert_array_equal(r, sim.radii)
    before = sim.positions
    sim.step(2000)
    np.testing.assert_array_equal(x, sim.positions)  # live: it moved with the simulation
    assert not np.array_equal(x, before)
    with pytest.raises(ValueError):
        x[0, 0] = 1.0
    with pytest.raises(ValueError, match="no view named"):
        sim.view("forces")
    del sim  # the view keeps the engine alive
    assert np.isfinite(x).all()


def test_errors_inside_a_callback_reach_the_caller(tmp_path):
    sim = dem.Simulation.from_toml(_good(tmp_path))

    class Stop(Exception):
        pass

    def cb(s):
        if s.time > 0.001:
            raise Stop("from the callback")

    with pytest.raises(Stop, match="from the callback"):
        sim.run(every=0.0005, callback=cb, progress=False)
    t = sim.time
    assert 0.001 < t < 0.002, t
    sim.step(10)  # the simulation is still usable
    # an engine error raised while a callback drives the run is a SimulationError
    unstable = dem.Simulation.from_toml(_good(tmp_path))
    with pytest.raises(dem.SimulationError):
        # the callback throws the particles at each other at 1 km/s: the contacts go deep
        unstable.run(every=0.0005, callback=lambda s: setattr(s, "velocities", np.where(s.positions > s.positions.mean(0), -1e3, 1e3)), progress=False)


def test_checkpoint_from_python_continues_bit_identically(tmp_path):
    a = dem.Simulation.from_toml(_good(tmp_path))
    a.step(400)
    a.save_checkpoint(tmp_path / "c.ckpt")
    a.step(400)
    b = dem.Simulation.from_toml(_good(tmp_path))
    b.load_checkpoint(tmp_path / "c.ckpt")
    b.step(400)
    assert np.array_equal(a.positions.view(np.uint64), b.positions.view(np.uint64))
    assert np.array_equal(a.velocities.view(np.uint64), b.velocities.view(np.uint64))
    (tmp_path / "bad.ckpt").write_bytes(b"DEMCKPT1" + b"\0" * 40)
    with pytest.raises(dem.SimulationError, match="checksum|truncated"):
        b.load_checkpoint(tmp_path / "bad.ckpt")
    with pytest.raises(OSError):
        b.load_checkpoint(tmp_path / "missing.ckpt")
