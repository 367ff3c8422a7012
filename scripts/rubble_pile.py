#!/usr/bin/env python3
"""Bulk density and shape of a gravitational aggregate (scenes/rubble-pile.toml).

Reads the last frame of an H5MD trajectory, keeps the particles bound to the largest aggregate
(kinetic energy in the centre-of-mass frame plus potential energy from every other particle
below zero), and reports:

- the bound mass fraction;
- the aggregate's shape: the uniform ellipsoid with the same inertia tensor, semi-axes
  a >= b >= c from the principal moments I_k = M/5 (sum of the other two squared semi-axes);
- its bulk density M / (4/3 pi a b c), and the packing fraction bulk / grain density.

G comes from the scene text stored in the file (`[self-gravity] G`, default 6.674e-11).

    python3 scripts/rubble_pile.py out/rubble-pile/rubble-pile.h5 [--frame -1]
"""

import argparse
import sys

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

import h5py
import numpy as np


def potential(pos, mass, G, chunk=512):
    """phi_i = -G sum_j m_j / |r_i - r_j| (j != i), by direct summation in chunks."""
    phi = np.zeros(len(mass))
    for a in range(0, len(mass), chunk):
        d = np.linalg.norm(pos[a : a + chunk, None, :] - pos[None, :, :], axis=2)
        with np.errstate(divide="ignore"):
            inv = np.where(d > 0, 1.0 / d, 0.0)
        phi[a : a + chunk] = -G * inv @ mass
    return phi


def analyse(path, frame=-1):
    with h5py.File(path, "r") as f:
        part = f["particles/all"]
        mass = part["mass"][:]
        radius = part["radius"][:]
        pos = part["position/value"][frame]
        vel = part["velocity/value"][frame]
        t = float(part["position/time"][frame])
        removed = part["removed/value"][frame].astype(bool) if "removed" in part else np.zeros(len(mass), bool)
        scene = tomllib.loads(f["parameters"].attrs["scene"])
        density = {m["name"]: m["density"] for m in scene.get("material", [])}
    G = scene.get("self-gravity", {}).get("G", 6.674e-11)
    keep = ~removed
    mass, radius, pos, vel = mass[keep], radius[keep], pos[keep], vel[keep]
    # iterate: bound set -> its centre-of-mass frame -> bound set
    bound = np.ones(len(mass), bool)
    for _ in range(20):
        m = mass[bound].sum()
        com = (mass[bound, None] * pos[bound]).sum(0) / m
        vcom = (mass[bound, None] * vel[bound]).sum(0) / m
        phi = potential(pos, mass * bound, G)
        e = 0.5 * np.sum((vel - vcom) ** 2, axis=1) + phi
        new = e < 0
        if (new == bound).all():
            break
        bound = new
    m = mass[bound].sum()
    d = pos[bound] - com
    mb = mass[bound]
    inertia = np.eye(3) * np.sum(mb * np.sum(d * d, axis=1)) - (mb[:, None, None] * d[:, :, None] * d[:, None, :]).sum(0)
    # add each grain's own moment 2/5 m r^2 (the aggregate is made of spheres, not points)
    inertia += np.eye(3) * np.sum(0.4 * mb * radius[bound] ** 2)
    moments = np.sort(np.linalg.eigvalsh(inertia))  # I1 <= I2 <= I3
    # I1 = M/5 (b^2 + c^2), I2 = M/5 (a^2 + c^2), I3 = M/5 (a^2 + b^2)
    s = 5.0 * moments / m
    a2 = 0.5 * (s[1] + s[2] - s[0])
    b2 = 0.5 * (s[0] + s[2] - s[1])
    c2 = 0.5 * (s[0] + s[1] - s[2])
    a, b, c = np.sqrt(np.maximum([a2, b2, c2], 0.0))
    bulk = m / (4.0 / 3.0 * np.pi * a * b * c)
    grain = np.sum(mass[bound]) / np.sum(4.0 / 3.0 * np.pi * radius[bound] ** 3)
    return dict(
        time=t,
        n=len(mass),
        n_bound=int(bound.sum()),
        bound_fraction=float(m / mass.sum()),
        a=a,
        b=b,
        c=c,
        bulk_density=bulk,
        grain_density=grain,
        packing=bulk / grain,
        materials=density,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("h5")
    ap.add_argument("--frame", type=int, default=-1)
    args = ap.parse_args()
    r = analyse(args.h5, args.frame)
    print(f"{args.h5}: t = {r['time']:.1f} s, {r['n_bound']} of {r['n']} particles bound ({100 * r['bound_fraction']:.1f}% of the mass)")
    print(f"  equivalent ellipsoid semi-axes a, b, c = {r['a']:.2f}, {r['b']:.2f}, {r['c']:.2f} m; b/a = {r['b'] / r['a']:.3f}, c/a = {r['c'] / r['a']:.3f}")
    print(f"  bulk density {r['bulk_density']:.1f} kg/m^3 (grains {r['grain_density']:.1f}): packing fraction {r['packing']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
