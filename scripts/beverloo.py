#!/usr/bin/env python3
"""Silo and hopper discharge against the Beverloo law (scenes/silo.toml, scenes/hopper.toml)
from runs' HDF5 output.

Mass flow W: the slope of the removed mass (grains that left through the outlet and met the sink)
against time, fitted over the steady part (from the time a tenth of the run's outflow has left
to the time 60% of the grains above the outlet have; the silo then still holds a column higher
than its width, where the rate does not depend on the fill height). Bulk density rho_b: the
mass of the grains with centres in a slab 5-10 d above the silo's floor (or the hopper's cone),
over that slab's volume (the silo's width from the grains' extent at the start), averaged over
the window's frames in which the column still stands 2.5 d above the slab.

    python3 scripts/beverloo.py RUN.h5                  # W, rho_b, C at k = 1.5
    python3 scripts/beverloo.py --sweep [--plot P.png]  # D = 4 .. 7 grain diameters: fit C and k
    python3 scripts/beverloo.py --sweep --scene funnel  # the same through a 30-degree cone
"""
import argparse
import math
import sys
from pathlib import Path

import h5py
import numpy as np

import sweeps

ROOT = Path(__file__).resolve().parents[1]
G = 9.81
K_BEVERLOO, C_BEVERLOO = 1.5, 0.58


def geometry(walls, d):
    """Outlet diameter D and the bulk-density slab (z0, z1, cross-section area, lowest column top)
    of a flat-bottomed silo (a disk with a hole, inside four planes) or a conical hopper (a
    tapered finite cylinder below a straight one)."""
    num = lambda g, key: float(np.ravel(g.attrs[key])[0])
    disks = [g for g in walls if g.attrs["type"] == "disk" and num(g, "hole-radius") > 0.0]
    cones = [g for g in walls if g.attrs["type"] == "cylinder-finite" and num(g, "taper") > 0.0]
    if disks:
        # the silo: a 5 d slab 5 d above the floor; width from the grains' extent (set by the caller)
        z_floor = float(np.ravel(disks[0].attrs["origin"])[2])
        return dict(D=2.0 * num(disks[0], "hole-radius"), z0=z_floor + 5 * d, z1=z_floor + 10 * d, area=None, top=z_floor + 12.5 * d)
    if cones:
        c = cones[0]
        top = float(np.ravel(c.attrs["origin"])[2]) + 0.5 * num(c, "length")
        r = num(c, "radius")
        return dict(D=2.0 * r * (1.0 - num(c, "taper")), z0=top + 5 * d, z1=top + 10 * d, area=math.pi * r * r, top=top + 12.5 * d)
    raise SystemExit("no outlet: expected a disk with a hole-radius (silo) or a tapered cylinder-finite (hopper)")


def analyse(path):
    with h5py.File(path, "r") as f:
        part = f["particles/all"]
        mass = part["mass"][:]
        radius = part["radius"][:]
        removed = part["removed/value"][:].astype(bool)
        t = part["removed/time"][:]
        pos = part["position/value"]
        d = 2.0 * float(np.median(radius))
        geo = geometry(list(f["parameters/walls"].values()), d)
        out_mass = (removed * mass).sum(axis=1)
        total = mass.sum()
        lo, hi = 0.1 * out_mass[-1], 0.6 * total
        sel = (out_mass >= lo) & (out_mass <= hi)
        if sel.sum() < 5:
            raise SystemExit(f"{path}: fewer than five frames in the steady discharge window")
        w, b = np.polyfit(t[sel], out_mass[sel], 1)
        resid = out_mass[sel] - (w * t[sel] + b)
        r2 = 1.0 - (resid ** 2).sum() / ((out_mass[sel] - out_mass[sel].mean()) ** 2).sum()
        area = geo["area"]
        if area is None:
            # the square silo's inner width from the grains' lateral extent at the start
            width = 2.0 * (np.abs(pos[0][:, :2]).max() + radius.max())
            area = width * width
        rho = []
        for k in np.nonzero(sel)[0]:
            z = pos[k][:, 2]
            live = ~removed[k]
            if z[live].max() < geo["top"]:
                continue  # the slab is no longer buried
            inside = live & (z > geo["z0"]) & (z < geo["z1"])
            rho.append(mass[inside].sum() / (area * (geo["z1"] - geo["z0"])))
        if not rho:
            raise SystemExit(f"{path}: the column fell below the bulk-density slab before the window")
    return dict(W=w, r2=r2, rho_b=float(np.mean(rho)), D=geo["D"], d=d, t0=t[sel][0], t1=t[sel][-1])


def beverloo(rho_b, D, d, C=C_BEVERLOO, k=K_BEVERLOO):
    return C * rho_b * math.sqrt(G) * max(D - k * d, 0.0) ** 2.5


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("h5", nargs="?")
    ap.add_argument("--sweep", action="store_true")
    ap.add_argument("--scene", choices=["silo", "funnel"], default="silo", help="flat-bottomed silo or conical funnel")
    ap.add_argument("--threads", type=int, help="worker threads per run (default: all cores)")
    ap.add_argument("--out", help="sweep directory (default out/<scene>-sweep)")
    ap.add_argument("--plot")
    ap.add_argument("--reuse", action="store_true", help="analyse the sweep's existing outputs instead of running them again")
    a = ap.parse_args(argv)
    if a.sweep:
        return sweep(Path(a.out or ROOT / "out" / f"{a.scene}-sweep"), a.plot, a.reuse, a.scene, a.threads)
    if not a.h5:
        ap.error("give a run's .h5 file, or --sweep")
    r = analyse(a.h5)
    c = r["W"] / (r["rho_b"] * math.sqrt(G) * (r["D"] - K_BEVERLOO * r["d"]) ** 2.5)
    print(f"{a.h5}: D = {r['D'] * 1e3:.1f} mm = {r['D'] / r['d']:.2f} d; W = {r['W'] * 1e3:.3f} g/s (R^2 {r['r2']:.4f} over {r['t0']:.2f}-{r['t1']:.2f} s); "
          f"rho_b = {r['rho_b']:.0f} kg/m^3; C at k = {K_BEVERLOO}: {c:.3f} (Beverloo: about {C_BEVERLOO}); "
          f"Beverloo's W at C = {C_BEVERLOO}, k = {K_BEVERLOO}: {beverloo(r['rho_b'], r['D'], r['d']) * 1e3:.3f} g/s")
    return 0


def funnel_scene(n_d, d=2e-3):
    """scenes/funnel.toml with an outlet of n_d grain diameters: the cone keeps its half-angle
    (30 degrees), radius and top (z = 17.3205 mm), so its length, taper and centre change."""
    radius, top = 0.015, 0.0173205
    r_out = 0.5 * n_d * d
    length = (radius - r_out) / math.tan(math.radians(30.0))
    text = (ROOT / "scenes" / "funnel.toml").read_text()
    for old, new in [("[0.0, 0.0, 0.0086603]", f"[0.0, 0.0, {top - 0.5 * length:.7f}]"),
                     ("length = 0.0173205", f"length = {length:.7f}"),
                     ("taper = 0.6666667", f"taper = {1.0 - r_out / radius:.7f}")]:
        assert old in text, old
        text = text.replace(old, new)
    return text


def sweep(out, plot, reuse=False, scene="silo", threads=None):
    rows = []
    for n_d in [4, 5, 6, 7]:
        hole = n_d * 2e-3 / 2.0
        d = out / f"D{n_d}d"
        h5 = d / f"{scene}.h5"
        if not (reuse and h5.exists()):
            if scene == "silo":
                sweeps.run(ROOT / "scenes" / "silo.toml", d, [f"wall.0.hole-radius={hole}"], threads)
            else:
                d.mkdir(parents=True, exist_ok=True)
                (d / "funnel.toml").write_text(funnel_scene(n_d))
                sweeps.run(d / "funnel.toml", d, (), threads)
        r = analyse(str(h5))
        rows.append(r)
        c15 = r["W"] / (r["rho_b"] * math.sqrt(G) * (r["D"] - K_BEVERLOO * r["d"]) ** 2.5)
        print(f"D = {n_d} d ({r['D'] / r['d']:.2f} d): W = {r['W'] * 1e3:.3f} g/s, R^2 {r['r2']:.4f} over {r['t0']:.2f}-{r['t1']:.2f} s, "
              f"rho_b {r['rho_b']:.0f} kg/m^3, C at k = 1.5: {c15:.3f}", flush=True)
    D = np.array([r["D"] for r in rows])
    W = np.array([r["W"] for r in rows])
    rho_b = np.mean([r["rho_b"] for r in rows])  # one packing: the runs differ only below the slab
    d = rows[0]["d"]
    # W^(2/5) is linear in D: (C rho_b sqrt g)^(2/5) (D - k d)
    slope, icpt = np.polyfit(D, W ** 0.4, 1)
    C = slope ** 2.5 / (rho_b * math.sqrt(G))
    k = -icpt / slope / d
    c15 = [r["W"] / (rho_b * math.sqrt(G) * (r["D"] - 1.5 * d) ** 2.5) for r in rows]
    print(f"fit: C = {C:.3f}, k = {k:.2f} (Beverloo: C about 0.58, k about 1.5); C at k = 1.5: " + ", ".join(f"{c:.3f}" for c in c15))
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5.5, 4))
        ax.plot(D / d, W * 1e3, "o", label=f"this engine ({scene}, soft spheres)")
        x = np.linspace(D.min() / d - 0.5, D.max() / d + 0.5, 50)
        ax.plot(x, [beverloo(rho_b, xi * d, d) * 1e3 for xi in x], "-", label="Beverloo, C = 0.58, k = 1.5")
        ax.plot(x, [beverloo(rho_b, xi * d, d, C, k) * 1e3 for xi in x], "--", label=f"fit: C = {C:.2f}, k = {k:.2f}")
        ax.set_xlabel("outlet diameter D / d")
        ax.set_ylabel("mass flow W (g/s)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(plot, dpi=110)
        print(plot)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
