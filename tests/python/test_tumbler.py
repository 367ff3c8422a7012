"""Rotating drum: the dynamic angle of repose rises with the Froude number (issue 10, after
Brucks et al. 2007; `scenes/tumbler.toml`, `scripts/tumbler.py`).

The scene as committed (1052 grains in a drum 10 grain diameters in radius lined with 200 glued
grains, 40% full, glass-like soft spheres), run for 1.5 turns at Fr = 0.03 and at Fr = 0.3, the
angle averaged over the last 0.75 turn. Required: both in the range of glass beads' dynamic
angles (25-60 degrees), the bed not centrifuged (its centre of mass more than 0.35 R from the
axis), and the angle at Fr = 0.3 at least 5 degrees above the one at Fr = 0.03. The full sweep
(docs/validation.md) measured 38.3 and 49.5 degrees (centre-of-mass method) with standard
errors of 0.2-0.3 degrees; Brucks et al. report the same rise of the angle with Fr in the
rolling and cascading regimes.

Hard spheres in the same drum (scripts/tumbler.py's hard variant: impulses, slow impacts elastic
by the collapse rule) at Fr = 0.1 for one turn: the glued grains must lift the bed (a smooth
drum left it flat, at 0 degrees, when its grip came from wall friction alone), to an angle
between 15 and 45 degrees; the full sweep measured 29 degrees.
"""
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"
sys.path.insert(0, str(ROOT / "scripts"))
import tumbler  # noqa: E402


def angle_at(fr, out, turns=1.5, scene=ROOT / "scenes" / "tumbler.toml"):
    omega = math.sqrt(fr * tumbler.G / 0.04)
    duration = turns * 2.0 * math.pi / omega
    sets = [f"simulation.duration={duration!r}", f"output.interval={duration / 80!r}"] + [f"wall.{w}.angular-speed={omega!r}" for w in range(3)]
    cmd = [str(CLI), "run", str(scene), "--out", str(out), "--quiet"] + sum((["--set", s] for s in sets), [])
    subprocess.run(cmd, check=True)
    return tumbler.analyse(str(out / f"{Path(scene).stem}.h5"), skip_turns=turns / 2)


def test_the_dynamic_angle_of_repose_rises_with_the_froude_number(tmp_path):
    slow = angle_at(0.03, tmp_path / "slow")
    fast = angle_at(0.3, tmp_path / "fast")
    for r in (slow, fast):
        assert abs(r["Fr"] / (0.03 if r is slow else 0.3) - 1.0) < 1e-6
        assert 25.0 < r["com"] < 60.0, f"Fr = {r['Fr']:.3g}: angle {r['com']:.1f} deg"
        assert r["r_com"] > 0.35, f"Fr = {r['Fr']:.3g}: centre of mass at {r['r_com']:.2f} R: centrifuged"
    assert fast["com"] - slow["com"] > 5.0, f"angle {slow['com']:.1f} deg at Fr = 0.03, {fast['com']:.1f} deg at Fr = 0.3"


def test_glued_grains_lift_a_hard_sphere_bed(tmp_path):
    scene = tmp_path / "tumbler-hard.toml"
    scene.write_text(tumbler.hard_variant((ROOT / "scenes" / "tumbler.toml").read_text()))
    r = angle_at(0.1, tmp_path / "hard", turns=1.0, scene=scene)
    assert 15.0 < r["com"] < 45.0, f"hard spheres at Fr = 0.1: angle {r['com']:.1f} deg"
    assert r["r_com"] > 0.35, f"centre of mass at {r['r_com']:.2f} R: centrifuged"
