"""Sandpile by the lifted cylinder: rolling resistance makes the pile (issue 10, the trend of Zhou
et al. 2002; `scenes/sandpile.toml`, `scripts/sandpile.py`).

The test-size pile: the scene's column narrowed to a 19 mm cylinder and 30 mm of grains (about
580), lifted for 1.5 s and left 0.5 s. With mu_s = 0.5 and the scene's rolling friction
mu_r = 0.1 the grains stand in a pile; with mu_r = 0 they roll apart into a layer (no flank, or
one below 5 degrees). The full-size sweep (docs/validation.md, 2791 grains) measured 19.3 degrees
and a layer.

A pile this small scatters: over 21 seeds its angle was 11.4 +- 1.9 degrees (8.1-15.5) with the
engine of a70aded and 10.8 +- 2.4 (5.4-14.7) with that of 49023c4, whose only change here is the
round-off of the wall forces' sums (the two means differ by 0.9 of their standard error). One
seed's angle is below 10 degrees for a fifth to two fifths of the seeds, so the test takes the
mean over six seeds (its standard deviation about 1 degree) and asks for 8-35 degrees: a pile,
at least 2.5 of those standard deviations above the smaller pile's mean and three above a layer.
"""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"
sys.path.insert(0, str(ROOT / "scripts"))
import sandpile  # noqa: E402


def pile(tmp_path, rolling, seed=1):
    text = (ROOT / "scenes" / "sandpile.toml").read_text()
    small = (
        text.replace("min = [-0.0145, -0.0145, 0.0], max = [0.0145, 0.0145, 0.06]", "min = [-0.0095, -0.0095, 0.0], max = [0.0095, 0.0095, 0.03]")
        .replace("origin = [0.0, 0.0, 0.03], radius = 0.0145, length = 0.06", "origin = [0.0, 0.0, 0.015], radius = 0.0095, length = 0.03")
        .replace("radius = 0.0145\nlength = 0.1", "radius = 0.0095\nlength = 0.1")
        .replace("duration = 4.0", "duration = 2.0")
        .replace("rolling-friction = 0.1", f"rolling-friction = {rolling}")
        .replace("\nseed = 1\n", f"\nseed = {seed}\n")
    )
    assert small.count("0.0095") == 6 and "duration = 2.0" in small and f"\nseed = {seed}\n" in small
    scene = tmp_path / f"pile{rolling}_seed{seed}.toml"
    scene.write_text(small)
    subprocess.run([str(CLI), "run", str(scene), "--out", str(tmp_path / scene.stem), "--quiet"], check=True)
    return str(tmp_path / scene.stem / f"{scene.stem}.h5")


def test_rolling_resistance_makes_the_pile(tmp_path):
    angles = []
    for seed in range(1, 7):
        res = sandpile.analyse(pile(tmp_path, 0.1, seed))
        print(f"mu_r = 0.1, seed {seed}: {res['n']} grains, angle {res['angle']:.1f} deg, pile {res['heights'].max() * 1e3:.1f} mm tall")
        angles.append(res["angle"])
    mean = sum(angles) / len(angles)
    assert 8.0 < mean < 35.0, f"mean angle {mean:.1f} deg over six seeds with mu_r = 0.1: {angles}"
    flat = pile(tmp_path, 0.0)
    try:
        angle = sandpile.analyse(flat)["angle"]
    except SystemExit:
        angle = 0.0  # no flank at all: a layer
    print(f"mu_r = 0: angle {angle:.1f} deg")
    assert angle < 5.0, f"angle {angle:.1f} deg without rolling resistance"
