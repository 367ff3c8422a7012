#!/usr/bin/env python3
"""Angle of repose of a conical pile (scenes/sandpile.toml) from a run's HDF5 output.

The surface height h(r) is the highest grain top (z + radius) in each 1-diameter ring about the
pile's axis (the vertical through the grains' centroid); the angle is atan of minus the slope of
a straight-line fit to h(r) over the rings whose height lies between 20% and 80% of the pile's
top, i.e. the cone's flank without its rounded top and the single-layer skirt.

    python3 scripts/sandpile.py RUN.h5 [--frame -1] [--plot pile.png]
    python3 scripts/sandpile.py --sweep [--out DIR]   # angle against mu_s and mu_r (docs/validation.md)
    python3 scripts/sandpile.py --dense-limit --seeds 1-6   # soft against hybrid at mu_s 0.5, mu_r 0.1
"""
import argparse
import math
import sys
from pathlib import Path

import h5py
import numpy as np

import sweeps

ROOT = Path(__file__).resolve().parents[1]


def profile(pos, radius):
    """(ring centres, surface heights) of a pile: positions (N, 3), radii (N,)."""
    d = 2.0 * float(np.median(radius))
    c = pos[:, :2].mean(axis=0)
    r = np.linalg.norm(pos[:, :2] - c, axis=1)
    top = pos[:, 2] + radius
    nbin = int(r.max() / d) + 1
    rs, hs = [], []
    for k in range(nbin):
        sel = (r >= k * d) & (r < (k + 1) * d)
        if sel.sum() >= 1:
            rs.append((k + 0.5) * d)
            hs.append(top[sel].max())
    return np.array(rs), np.array(hs)


def angle(pos, radius):
    """Angle of repose in degrees, and the fit's rings (r, h) and line (slope, intercept)."""
    rs, hs = profile(pos, radius)
    h_top = hs[:3].max()
    sel = (hs > 0.2 * h_top) & (hs < 0.8 * h_top)
    if sel.sum() < 3:
        raise SystemExit("fewer than three rings on the pile's flank: no angle (is it a pile?)")
    slope, icpt = np.polyfit(rs[sel], hs[sel], 1)
    return math.degrees(math.atan(-slope)), rs, hs, sel, (slope, icpt)


def analyse(path, frame=-1):
    with h5py.File(path, "r") as f:
        part = f["particles/all"]
        pos = part["position/value"][frame]
        radius = part["radius"][:]
        t = float(part["position/time"][frame])
        ke = f["observables/kinetic_energy/value"][frame]
        removed = part["removed/value"][frame].astype(bool) if "removed" in part else np.zeros(len(radius), bool)
    keep = np.isfinite(pos).all(axis=1) & ~removed  # removed: destroyed, or not yet inserted
    theta, rs, hs, sel, fit = angle(pos[keep], radius[keep])
    return dict(angle=theta, time=t, kinetic=float(ke), rings=rs, heights=hs, flank=sel, fit=fit, n=int(keep.sum()))


def plot(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    rs, hs, sel = res["rings"] * 1e3, res["heights"] * 1e3, res["flank"]
    ax.plot(rs, hs, "o", ms=3, color="0.6", label="surface (highest grain top per ring)")
    ax.plot(rs[sel], hs[sel], "o", ms=4, color="C0", label="flank used in the fit")
    slope, icpt = res["fit"]
    x = np.array([rs[sel].min(), rs[sel].max()])
    ax.plot(x, (slope * x / 1e3 + icpt) * 1e3, "-", color="C3", label=f"fit: {res['angle']:.1f} deg")
    ax.set_xlabel("distance from the axis (mm)")
    ax.set_ylabel("height (mm)")
    ax.set_aspect("equal")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("h5", nargs="?")
    ap.add_argument("--frame", type=int, default=-1)
    ap.add_argument("--plot")
    ap.add_argument("--sweep", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "out" / "sandpile-sweep"))
    ap.add_argument("--threads", type=int, help="worker threads per run (default: all cores)")
    ap.add_argument("--reuse", action="store_true", help="analyse the sweep's existing outputs instead of running them again")
    ap.add_argument("--integrators", default="soft,hybrid", help="soft: the friction grid; hybrid: mu_s = 0.5, mu_r = 0.1")
    ap.add_argument("--dense-limit", action="store_true", help="soft and hybrid over seeds at mu_s = 0.5, mu_r = 0.1 (issue 9)")
    ap.add_argument("--seeds", default="1-6", help="seeds for --dense-limit: a range a-b or a comma list")
    a = ap.parse_args(argv)
    if a.dense_limit:
        if "-" in a.seeds:
            lo, hi = map(int, a.seeds.split("-"))
            seeds = list(range(lo, hi + 1))
        else:
            seeds = [int(x) for x in a.seeds.split(",")]
        return dense_limit(Path(a.out), seeds, a.threads, a.reuse)
    if a.sweep:
        return sweep(Path(a.out), a.threads, a.reuse, a.integrators.split(","))
    if not a.h5:
        ap.error("give a run's .h5 file, or --sweep")
    res = analyse(a.h5, a.frame)
    print(f"{a.h5}: t = {res['time']:.3f} s, {res['n']} grains, kinetic energy {res['kinetic']:.3e} J, angle of repose {res['angle']:.2f} deg")
    if a.plot:
        plot(res, a.plot)
        print(a.plot)
    return 0


def sweep(out, threads=None, reuse=False, integrators=("soft",)):
    rows = []
    grid = [(mu_s, mu_r) for mu_r in [0.0, 0.1] for mu_s in [0.2, 0.5, 0.8]]
    for integrator in integrators:
        for mu_s, mu_r in grid if integrator == "soft" else [(0.5, 0.1)]:
            d = out / f"{integrator}-mus{mu_s}-mur{mu_r}"
            h5 = d / "sandpile.h5"
            if not (reuse and h5.exists()):
                sets = [f"material.0.friction={mu_s}", f"material.0.rolling-friction={mu_r}"]
                sets += [f"simulation.integrator={integrator}"] if integrator != "soft" else []
                sweeps.run(ROOT / "scenes" / "sandpile.toml", d, sets, threads)
            try:
                res = analyse(str(h5))
            except SystemExit as e:  # no flank: the grains spread into a layer
                print(f"{integrator:6s} mu_s {mu_s:4.2f}  mu_r {mu_r:4.2f}  no pile: {e}", flush=True)
                rows.append((integrator, mu_s, mu_r, float("nan")))
                continue
            rows.append((integrator, mu_s, mu_r, res["angle"]))
            print(f"{integrator:6s} mu_s {mu_s:4.2f}  mu_r {mu_r:4.2f}  angle {res['angle']:5.1f} deg  ({res['n']} grains, "
                  f"kinetic energy {res['kinetic']:.2e} J, pile {res['heights'].max() * 1e3:.1f} mm tall)", flush=True)
    return 0


def dense_limit(out, seeds, threads=None, reuse=False):
    """The hybrid's dense limit: the angle of soft and hybrid piles at mu_s = 0.5, mu_r = 0.1 over
    seeds (the seed jitters the lattice and so the column's collapse); the means, their scatter and
    the difference of the means with its standard error."""
    angles = {"soft": [], "hybrid": []}
    for integrator in angles:
        for seed in seeds:
            d = out / f"{integrator}-seed{seed}"
            h5 = d / "sandpile.h5"
            if not (reuse and h5.exists()):
                sets = ["material.0.friction=0.5", "material.0.rolling-friction=0.1", f"simulation.seed={seed}"]
                sets += [f"simulation.integrator={integrator}"] if integrator != "soft" else []
                sweeps.run(ROOT / "scenes" / "sandpile.toml", d, sets, threads)
            a = analyse(str(h5))["angle"]
            angles[integrator].append(a)
            print(f"{integrator:6s} seed {seed}: angle {a:5.2f} deg", flush=True)
    stats = {}
    for integrator, v in angles.items():
        v = np.array(v)
        sd = v.std(ddof=1) if len(v) > 1 else float("nan")
        stats[integrator] = (v.mean(), sd, sd / math.sqrt(len(v)))
        print(f"{integrator:6s} mean {v.mean():5.2f} deg, scatter (SD) {sd:4.2f}, standard error {stats[integrator][2]:4.2f} ({len(v)} seeds)")
    diff = stats["hybrid"][0] - stats["soft"][0]
    se = math.hypot(stats["hybrid"][2], stats["soft"][2])
    print(f"hybrid - soft: {diff:+.2f} +- {se:.2f} deg (standard error); 95% interval {diff - 1.96 * se:+.2f} .. {diff + 1.96 * se:+.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
