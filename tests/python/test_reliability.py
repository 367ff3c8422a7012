"""Crash safety: `dem-cli run` killed at random moments, stopped by SIGTERM, then `--resume`d.

A frictional settle scene of 1000 beads (tangential history, walls) with a checkpoint every
1000 steps runs once uninterrupted as the reference. Then, for several seeds, a run is killed
with SIGKILL at a random moment; the trajectory must open with h5py, hold only complete frames
(every series with matching step and time counts, steps increasing, values finite), and a
checkpoint must exist; `dem-cli run --resume` must then end with every frame bit-identical to
the reference. SIGTERM must stop the run at a frame with a checkpoint and a message, and the
resumed run must match too.
"""
import random
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"

SERIES = ["particles/all/position", "particles/all/velocity", "particles/all/angular_velocity", "particles/all/removed", "observables/kinetic_energy"]


def small_settle(tmp_path):
    text = (ROOT / "scenes" / "settle.toml").read_text()
    text = text.replace("max = [0.048, 0.030, 0.012]", "max = [0.012, 0.012, 0.012]")
    text = text.replace("origin = [0.048, 0.0, 0.0]", "origin = [0.012, 0.0, 0.0]").replace("origin = [0.0, 0.030, 0.0]", "origin = [0.0, 0.012, 0.0]")
    text = text.replace("duration = 0.06", "duration = 0.03").replace("interval = 0.005", "interval = 0.002\ncheckpoint-interval = 0.001")
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


def frames(h5):
    """The complete frames of a trajectory, checked; returns {series: values}."""
    with h5py.File(h5, "r") as f:
        counts = []
        for s in SERIES:
            step, t = f[s + "/step"][:], f[s + "/time"][:]
            assert len(step) == len(t), f"{s}: {len(step)} steps but {len(t)} times"
            assert np.all(np.diff(step) > 0) and np.all(np.diff(t) > 0), f"{s}: frames not in time order"
            assert f[s + "/value"].shape[0] >= len(step)
            counts.append(len(step))
        k = min(counts)
        out = {s: f[s + "/value"][:k] for s in SERIES}
    for s, v in out.items():
        assert np.all(np.isfinite(v)), f"{s}: non-finite values in a kept frame"
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    scene = small_settle(d)
    t0 = time.perf_counter()
    subprocess.run([str(CLI), "run", str(scene), "--out", str(d / "out"), "--quiet"], check=True)
    # the signals below fall at fractions of this run's length, whatever the machine's speed
    return scene, frames(d / "out" / "small.h5"), time.perf_counter() - t0


def same(a, b):
    for s in SERIES[:3]:
        assert a[s].shape == b[s].shape, f"{s}: {a[s].shape} vs {b[s].shape}"
        assert np.array_equal(a[s].view(np.uint64), b[s].view(np.uint64)), f"{s}: not bit-identical"


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_sigkill_then_resume_is_bit_identical(reference, tmp_path, seed):
    scene, ref, length = reference
    out = tmp_path / "out"
    p = subprocess.Popen([str(CLI), "run", str(scene), "--out", str(out), "--quiet"])
    time.sleep(random.Random(seed).uniform(0.05, 0.6) * length)  # the first run is the slowest: stay well inside
    p.kill()
    p.wait()
    h5, ckpt = out / "small.h5", out / "small.ckpt"
    if p.returncode == 0:
        pytest.skip("the run finished before the kill (machine faster than expected)")
    partial = frames(h5)
    n = len(partial[SERIES[0]])
    if not ckpt.exists():
        # killed before the first checkpoint (step 1000, frame 1): nothing to resume from yet
        assert n <= 1, f"{n} frames but no checkpoint"
        res = subprocess.run([str(CLI), "run", str(scene), "--out", str(out), "--quiet", "--resume"], capture_output=True, text=True)
        assert res.returncode == 2 and "no checkpoint" in res.stderr
        return
    assert 1 <= n <= len(ref[SERIES[0]])
    for s in SERIES[:3]:  # the frames kept are the reference's
        assert np.array_equal(partial[s].view(np.uint64), ref[s][:n].view(np.uint64))
    subprocess.run([str(CLI), "run", str(scene), "--out", str(out), "--quiet", "--resume"], check=True)
    same(frames(h5), ref)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_and_sigint_stop_at_a_frame_with_a_checkpoint(reference, tmp_path, sig):
    scene, ref, length = reference
    out = tmp_path / "out"
    p = subprocess.Popen([str(CLI), "run", str(scene), "--out", str(out), "--quiet"], stderr=subprocess.PIPE, text=True)
    time.sleep(0.5 * length)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("the run finished before the signal")
    assert p.returncode == 130, err
    assert "stopped by a signal" in err and "--resume" in err, err
    assert (out / "small.ckpt").exists()
    frames(out / "small.h5")
    subprocess.run([str(CLI), "run", str(scene), "--out", str(out), "--quiet", "--resume"], check=True)
    same(frames(out / "small.h5"), ref)


def test_resume_without_a_checkpoint_is_an_error(tmp_path):
    scene = small_settle(tmp_path)
    res = subprocess.run([str(CLI), "run", str(scene), "--out", str(tmp_path / "none"), "--resume"], capture_output=True, text=True)
    assert res.returncode == 2
    assert "no checkpoint" in res.stderr and "without --resume" in res.stderr, res.stderr


def test_unwritable_output_is_an_error_before_the_run(tmp_path):
    scene = small_settle(tmp_path)
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    res = subprocess.run([str(CLI), "run", str(scene), "--out", str(blocker / "out")], capture_output=True, text=True)
    assert res.returncode == 2
    assert "cannot create the output directory" in res.stderr, res.stderr
    assert "panicked" not in res.stderr


def test_not_enough_disk_space_is_an_error_before_the_run(tmp_path):
    import shutil

    free = shutil.disk_usage(tmp_path).free
    # three times what the disk holds, for 1000 particles (ten times left a disk of 74 GB beyond
    # the scene's cap of 1e7 frames, and the test skipped on this project's machines)
    frames = 3 * free / (1000 * 73)
    if frames > 9e6:
        pytest.skip(f"{free / 1e9:.0f} GB free: more than the frame cap can fill")
    scene = small_settle(tmp_path)
    # 10 s at dt = 1e-6 is 1e7 steps, so every one of those frames is a step of its own
    scene.write_text(scene.read_text().replace("duration = 0.03", "duration = 10.0").replace("interval = 0.002\n", f"interval = {10.0 / frames:.6e}\n"))
    res = subprocess.run([str(CLI), "run", str(scene), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert res.returncode == 2, res.stderr
    assert "MB free" in res.stderr and "output.interval" in res.stderr, res.stderr
    assert not (tmp_path / "out" / "small.h5").exists()
