#!/usr/bin/env bash
# Side-by-side timing of the hard-sphere gas scene (../shared/peers/scenes.md, scene b: 10^4 elastic
# smooth spheres at packing fraction 0.05 in a periodic cube, dt = 1e-5 s, 1000 steps) with REBOUND
# (tree and line-tree collision search, as ../shared/peers/run_all.sh runs it) and this engine on 1
# and 2 threads, from the same initial state (gen_gas.py). Prints us per particle-step, impacts,
# and the kinetic-energy change. Needs a Python with numpy, scipy and rebound: REBOUND_PY
# (default: .venv/bin/python after `pip install rebound scipy`).
#   usage: benches/gas.sh [N] [STEPS] [REPEATS]      (defaults 10000 1000 3)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
peers="$root/../shared/peers"
n="${1:-10000}"; steps="${2:-1000}"; reps="${3:-3}"
work="${PEERS_WORK:-/tmp/dem-gas}"
mkdir -p "$work"
source "$root/scripts/env.sh"
py="${REBOUND_PY:-python}"
cargo build --quiet --release -p dem-cli --manifest-path "$root/Cargo.toml"
[ -f "$work/gas_$n.data" ] || python "$peers/gen_gas.py" "$n" "$work/gas_$n.data" >/dev/null
python "$root/benches/gen_gas_toml.py" "$work/gas_$n.data" "$work/gas_$n.toml" "$steps" >/dev/null
echo "# benches/gas.sh on $(hostname) $(date -u +%Y-%m-%dT%H:%M:%SZ) nproc=$(nproc) N=$n steps=$steps load=$(cut -d' ' -f1 /proc/loadavg)"
results="$work/gas-results.txt"
: > "$results"
for r in $(seq "$reps"); do
  for coll in tree linetree; do
    "$py" "$peers/gas_rebound.py" "$work/gas_$n.data" "$steps" 1e-5 "$coll" | grep RESULT | sed "s/^/rep=$r /" | tee -a "$results"
  done
  for t in 1 2; do
    "$root/target/release/dem-cli" run "$work/gas_$n.toml" --out "$work/engine" --threads "$t" |
      awk -v r="$r" -v t="$t" '/particles,/ { for (k = 1; k <= NF; k++) if ($k == "per") us = $(k - 2) }
                             /impacts:/ { imp = $2 + $4 }
                             END { printf "rep=%s RESULT code=dem threads=%s us_per_particle_step=%s impacts=%d\n", r, t, us, imp }' |
      tee -a "$results"
  done
done
# medians per code and the ratios to this engine on one thread
awk '{ key = ""; us = ""
       for (k = 1; k <= NF; k++) { split($k, a, "="); if (a[1] == "code" || a[1] == "collision" || a[1] == "threads") key = key " " $k; if (a[1] == "us_per_particle_step") us = a[2] }
       v[key] = v[key] " " us }
     END { for (k in v) { n = split(v[k], x, " ")
             for (i = 2; i <= n; i++) { t = x[i] + 0; j = i - 1; while (j > 0 && x[j] + 0 > t) { x[j + 1] = x[j]; j-- } x[j + 1] = t }
             m[k] = x[int((n + 1) / 2)] }
           for (k in m) if (k ~ /code=dem threads=1/) base = m[k]
           for (k in m) printf "MEDIAN%s us_per_particle_step=%.4f ratio_to_dem_1_thread=%.2f\n", k, m[k], m[k] / base }' "$results" | sort
python - "$work/engine/gas_$n.h5" <<'PY'
import sys, h5py
f = h5py.File(sys.argv[1])
ke = f["observables/kinetic_energy/value"][:]
print(f"dem: KE0={ke[0]:.6e} KE1={ke[-1]:.6e} rel_dKE={(ke[-1] - ke[0]) / ke[0]:.3e} impacts={int(f['observables/collision_count/value'][-1])}")
PY
