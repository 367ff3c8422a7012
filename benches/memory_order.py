#!/usr/bin/env python3
"""What the particles' order in memory costs: one dense bed of 97,336 grains (a 46^3 lattice at
spacing 1.995 mm of 1 mm grains, so every grain starts in contact with six neighbours; friction
and rolling friction on, as in the hopper) run for 200 steps with the grains listed in lattice
order and again in a random order (the same positions, shuffled: a bed that has flowed for a
while), each with the engine's Hilbert renumbering (`sort-every`, default) and without it
(`sort-every = 0`). Prints the stepping time per particle-step of each, the median of REPS
alternating runs, and their ratios.

    python3 benches/memory_order.py [REPS] [THREADS]     (defaults 3 and 1)
"""
import random
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = ROOT / "target" / "release" / "dem-cli"
HEAD = """[simulation]
duration = 0.002
gravity = [0.0, 0.0, -9.81]
dt = 1.0e-5

[output]
interval = 0.002

[[material]]
name = "glass"
density = 2500.0
stiffness = 2000.0
restitution = 0.5
friction = 0.5
rolling-friction = 0.05

[[wall]]
type = "plane"
origin = [0.0, 0.0, -0.001]

[[particles]]
material = "glass"
radius = 1.0e-3
positions = [
"""


def write(path, pos):
    path.write_text(HEAD + ",\n".join(f"[{x:.7e}, {y:.7e}, {z:.7e}]" for x, y, z in pos) + "\n]\n")


def main(argv):
    reps = int(argv[0]) if argv else 3
    threads = argv[1] if len(argv) > 1 else "1"
    subprocess.run(["cargo", "build", "--quiet", "--release", "-p", "dem-cli"], cwd=ROOT, check=True)
    n, s = 46, 1.995e-3
    pos = [(i * s, j * s, k * s) for k in range(n) for j in range(n) for i in range(n)]
    shuffled = pos[:]
    random.Random(1).shuffle(shuffled)
    cases = {"lattice order": ("lattice order", []), "shuffled": ("shuffled", []),
             "lattice, unsorted": ("lattice order", ["--set", "simulation.sort-every=0"]),
             "shuffled, unsorted": ("shuffled", ["--set", "simulation.sort-every=0"])}
    times = {k: [] for k in cases}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write(tmp / "lattice order.toml", pos)
        write(tmp / "shuffled.toml", shuffled)
        for _ in range(reps):
            for name, (scene, extra) in cases.items():
                out = subprocess.run([str(CLI), "run", str(tmp / f"{scene}.toml"), "--out", str(tmp / "o"), "--threads", threads] + extra,
                                     capture_output=True, text=True, check=True)
                us = float(re.search(r"([0-9.]+) us per particle-step", out.stdout + out.stderr).group(1))
                times[name].append(us)
    med = {k: sorted(v)[len(v) // 2] for k, v in times.items()}
    for k, v in times.items():
        print(f"{k:19s} median {med[k]:.4f} us per particle-step (runs: {', '.join(f'{x:.4f}' for x in v)})")
    print(f"unsorted: shuffled / lattice order: {med['shuffled, unsorted'] / med['lattice, unsorted']:.2f}")
    print(f"sorted:   shuffled / lattice order: {med['shuffled'] / med['lattice order']:.2f}")
    print(f"shuffled: unsorted / sorted: {med['shuffled, unsorted'] / med['shuffled']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
