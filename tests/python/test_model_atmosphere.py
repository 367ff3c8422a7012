"""The model atmosphere (Richardson et al. 2011, sec. 4.1), the hard-sphere method's own test.

Runs `scenes/model-atmosphere.toml` (999 elastic smooth spheres of masses 1, 3 and 10 in a cylinder
under gravity) for 50 simulated seconds through the CLI, then `scripts/model_atmosphere.py`:
each species' scale height must be within 5% of h_m = (2/5)<E>/(m g) after 5 s of equilibration,
and the total energy, with no dissipation anywhere, must be conserved to 1e-10.

The same scene under `integrator = "hybrid"` (the dilute limit of issue 9), with a soft spring of
k_N = 25 N/m for the rare slow contacts: its scale heights must match the hard-sphere run's within
5% (the issue's bound) and theory within 5%. Single runs scatter by about 2.5% per species around
theory (seeds 11-13 here, either integrator, 25 s), hence 50 s: the comparison of two runs then
has a standard error near 1.6%. Its energy (leapfrog kicks around the event-driven
drift, soft contacts for approaches slower than about 0.03 m/s) is conserved to 1e-3, a bound set
after a first measurement of 6.2e-4. Both hybrid rules: impulses for every fast approach, and
`hybrid-substeps = true` (a fast approach onto a grain with a third body within reach, e.g. one
resting on the floor, is a soft contact sub-stepped at its own dt).
"""
import subprocess

import h5py
import pytest
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"
sys.path.insert(0, str(ROOT / "scripts"))
import model_atmosphere  # noqa: E402


def hybrid_scene(substeps):
    """The atmosphere scene under the hybrid integrator, with a soft spring of k_N = 25 N/m."""
    text = (ROOT / "scenes" / "model-atmosphere.toml").read_text()
    text = text.replace('integrator = "hard"', f'integrator = "hybrid"\ndt-fraction = 0.05\nhybrid-substeps = {str(substeps).lower()}')
    text = "\n".join('dt = "auto"' if line.startswith("dt = ") else line for line in text.splitlines()) + "\n"
    text = text.replace("restitution = 1.0", "restitution = 1.0\nstiffness = 25.0")
    assert text.count("stiffness = 25.0") == 3 and 'dt = "auto"' in text
    return text


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The hard-sphere run and the two hybrid ones (keys "hard", False, True: hybrid-substeps),
    50 simulated seconds each, started at once: each is mostly serial (the event-driven drift), so
    the three share the machine's cores instead of running one after another."""
    d = tmp_path_factory.mktemp("atm")
    scenes = {"hard": ROOT / "scenes" / "model-atmosphere.toml"}
    for substeps in (False, True):
        scenes[substeps] = d / f"atm-hybrid-{str(substeps).lower()}.toml"
        scenes[substeps].write_text(hybrid_scene(substeps))
    procs = {}
    for key, scene in scenes.items():
        out = d / f"out-{key}"
        cmd = [str(CLI), "run", str(scene), "--out", str(out), "--quiet", "--set", "simulation.duration=50"]
        log = d / f"err-{key}.txt"
        with open(log, "w") as f:
            procs[key] = (subprocess.Popen(cmd, stderr=f), log, out / (Path(scene).stem + ".h5"))
    codes = {key: p.wait() for key, (p, _, _) in procs.items()}  # all three end before any check
    for key, (_, log, _) in procs.items():
        assert codes[key] == 0, f"the {key} run failed: {log.read_text()}"
    return {key: h5 for key, (_, _, h5) in procs.items()}


@pytest.fixture(scope="module")
def hard(runs):
    """The hard-sphere run's analysis, once for the module's tests: (rows, kT, drift, frames)."""
    return model_atmosphere.analyse(str(runs["hard"]), t_eq=5.0)


def test_scale_heights_match_the_isothermal_atmosphere(runs, hard, tmp_path):
    h5 = runs["hard"]
    rows, kT, drift, frames = hard
    assert frames >= 900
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


@pytest.mark.parametrize("substeps", [False, True])
def test_hybrid_matches_the_hard_sphere_atmosphere(runs, hard, substeps):
    h5 = runs[substeps]
    hyb, _, drift, frames = model_atmosphere.analyse(str(h5), t_eq=5.0)
    assert frames >= 900
    assert drift < 1e-3, f"hybrid energy drift {drift:.2e}"
    for a, b in zip(sorted(hard[0], key=lambda r: r["mass"]), sorted(hyb, key=lambda r: r["mass"])):
        assert abs(a["mass"] / b["mass"] - 1) < 1e-12
        vs_hard = b["h_fit"] / a["h_fit"] - 1.0
        vs_theory = b["h_fit"] / b["h_theory"] - 1.0
        assert abs(vs_hard) < 0.05, f"mass {b['mass']:.3e}: hybrid {b['h_fit']:.4f} vs hard {a['h_fit']:.4f} ({100 * vs_hard:+.2f}%)"
        assert abs(vs_theory) < 0.05, f"mass {b['mass']:.3e}: hybrid {b['h_fit']:.4f} vs theory {b['h_theory']:.4f} ({100 * vs_theory:+.2f}%)"
    # the run really was a hybrid one
    with h5py.File(h5, "r") as f:
        assert f["parameters"].attrs["integrator"] == "hybrid"
