#!/usr/bin/env python3
"""Kill `dem-cli run` with SIGKILL at random moments, many times, and count damaged trajectories.

Runs a 1000-bead settle scene that writes a frame every 10 steps (so most kills land near a
write) and a checkpoint every 500 steps; after each kill the HDF5 file must open with h5py, its
frames must be in order and finite, and `--resume` must finish the run.

    python3 scripts/kill_stress.py [--runs 100] [--seed 1]
"""
import argparse
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CLI = ROOT / "target" / "release" / "dem-cli"


def scene(d):
    text = (ROOT / "scenes" / "settle.toml").read_text()
    text = text.replace("max = [0.048, 0.030, 0.012]", "max = [0.012, 0.012, 0.012]")
    text = text.replace("origin = [0.048, 0.0, 0.0]", "origin = [0.012, 0.0, 0.0]").replace("origin = [0.0, 0.030, 0.0]", "origin = [0.0, 0.012, 0.0]")
    text = text.replace("duration = 0.06", "duration = 0.03").replace("interval = 0.005", "interval = 0.00001\ncheckpoint-interval = 0.0005")
    p = d / "heavy.toml"
    p.write_text(text)
    return p


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    d = Path(tempfile.mkdtemp())
    s = scene(d)
    damaged = 0
    for k in range(a.runs):
        out = d / f"o{k}"
        p = subprocess.Popen([str(CLI), "run", str(s), "--out", str(out), "--quiet"])
        time.sleep(rng.uniform(0.2, 1.5))
        p.kill()
        p.wait()
        try:
            with h5py.File(out / "heavy.h5", "r") as f:
                step = f["particles/all/position/step"][:]
                v = f["particles/all/position/value"][: len(step)]
                assert np.all(np.diff(step) > 0) and np.all(np.isfinite(v))
            subprocess.run([str(CLI), "run", str(s), "--out", str(out), "--quiet", "--resume"], check=True, capture_output=True)
        except Exception as e:  # noqa: BLE001 - every failure is counted and shown
            damaged += 1
            print(f"run {k}: {e!r}"[:300])
        shutil.rmtree(out, ignore_errors=True)
    shutil.rmtree(d, ignore_errors=True)
    print(f"{a.runs} kills: {damaged} damaged trajectories or failed resumes")
    return 1 if damaged else 0


if __name__ == "__main__":
    sys.exit(main())
