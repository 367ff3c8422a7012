"""The model atmosphere (Richardson et al. 2011, sec. 4.1), the hard-sphere method's own test.

Runs `scenes/model-atmosphere.toml` (999 elastic smooth spheres of masses 1, 3 and 10 in a cylinder
under gravity) for 25 simulated seconds through the CLI, then `scripts/model_atmosphere.py`:
each species' scale height must be within 5% of h_m = (2/5)<E>/(m g) after 5 s of equilibration,
and the total energy, with no dissipation anywhere, must be conserved to 1e-10.
"""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"
sys.path.insert(0, str(ROOT / "scripts"))
import model_atmosphere  # noqa: E402


def test_scale_heights_match_the_isothermal_atmosphere(tmp_path):
    out = tmp_path / "atm"
    subprocess.run(
        [str(CLI), "run", str(ROOT / "scenes" / "model-atmosphere.toml"), "--out", str(out), "--quiet", "--set", "simulation.duration=25"],
        check=True,
    )
    h5 = out / "model-atmosphere.h5"
    rows, kT, drift, frames = model_atmosphere.analyse(str(h5), t_eq=5.0)
    assert frames >= 400
    assert drift < 1e-10, f"total energy drift {drift:.2e}"
    assert len(rows) == 3
    masses = sorted(r["mass"] for r in rows)
    assert abs(masses[1] / masses[0] - 3) < 1e-12 and abs(masses[2] / masses[0] - 10) < 1e-12
    for r in rows:
        err = r["h_fit"] / r["h_theory"] - 1.0
        assert abs(err) < 0.05, f"mass {r['mass']:.3e}: h_fit {r['h_fit']:.4f} vs {r['h_theory']:.4f} ({100 * err:+.2f}%)"
    # the script itself: exit 0 and a plot
    plot = tmp_path / "profile.png"
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "model_atmosphere.py"), str(h5), "--equilibrate", "5", "--plot", str(plot)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert plot.stat().st_size > 10_000
