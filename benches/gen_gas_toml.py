#!/usr/bin/env python3
"""Write the peers' 'gas' scene (../shared/peers/scenes.md) as an engine scene file with exactly the
initial state gen_gas.py gives REBOUND and LAMMPS: elastic, frictionless hard spheres in a periodic cube.
usage: gen_gas_toml.py GAS.data OUT.toml [STEPS]   (dt = 1e-5 s, as REBOUND runs it)"""
import sys

data, out = sys.argv[1], sys.argv[2]
steps = int(sys.argv[3]) if len(sys.argv) > 3 else 1000
lines = open(data).read().splitlines()
L = next(float(l.split()[1]) for l in lines if l.endswith("xlo xhi"))
ia, iv = lines.index("Atoms"), lines.index("Velocities")
atoms = [l.split() for l in lines[ia + 2:iv] if l.strip()]
vels = [l.split() for l in lines[iv + 2:] if l.strip()]
d, rho = float(atoms[0][2]), float(atoms[0][3])
with open(out, "w") as f:
    f.write(f"""# Peers' gas scene: {len(atoms)} elastic smooth spheres at packing fraction 0.05, periodic cube.
[simulation]
integrator = "hard"
dt = 1.0e-5
duration = {steps * 1e-5:.6e}
seed = 1

[domain]
min = [0.0, 0.0, 0.0]
max = [{L:.12e}, {L:.12e}, {L:.12e}]
periodic = [true, true, true]

[output]
interval = {steps * 1e-5:.6e}

[[material]]
name = "glass"
density = {rho}
restitution = 1.0

[[particles]]
material = "glass"
radius = {d / 2}
""")
    f.write("positions = [\n" + ",\n".join(f"[{a[4]}, {a[5]}, {a[6]}]" for a in atoms) + "]\n")
    f.write("velocities = [\n" + ",\n".join(f"[{v[1]}, {v[2]}, {v[3]}]" for v in vels) + "]\n")
print(f"wrote {out}: {len(atoms)} particles, L = {L:.6e} m, {steps} steps of 1e-5 s")
