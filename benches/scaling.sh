#!/usr/bin/env bash
# Cost per particle-step and memory per particle against N and threads, on the settle scene's
# material, with the footprint scaled so N = 10^4, 10^5, 10^6: a simple-cubic stack of 10 layers
# of touching beads (spacing = diameter) standing in the frictional box under gravity, so every
# bead is in contact from the first step (a falling bed, as this script used before, has no
# contacts for thousands of steps and measured only the lists and the kicks). Prints one MEDIAN
# line per (N, threads): stepping microseconds per particle-step (median of REPS runs) and peak
# RSS per particle.
#   benches/scaling.sh [REPS]        (default 3)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh >/dev/null
cargo build --release -p dem-cli >/dev/null 2>&1
CLI=target/release/dem-cli
REPS=${1:-3}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
# N -> nx ny (10 layers) and steps
for spec in "10000 40 25 2000" "100000 125 80 400" "1000000 400 250 120"; do
  read -r N NX NY STEPS <<<"$spec"
  LX=$(python3 -c "print($NX*1.0e-3)")
  LY=$(python3 -c "print($NY*1.0e-3)")
  DUR=$(python3 -c "print($STEPS*1e-6)")
  for T in 1 2; do
    vals=()
    rss=0
    for r in $(seq "$REPS"); do
      out=$($(command -v /usr/bin/time) -f "RSS %M" "$CLI" run scenes/settle.toml --out "$TMP/o" --threads "$T" --quiet --timing \
        --set "particles.0.lattice={ min = [0.0, 0.0, 0.0], max = [$LX, $LY, 0.010], spacing = 1.0e-3, jitter = 0.0 }" \
        --set "wall.2.origin=[$LX, 0.0, 0.0]" --set "wall.4.origin=[0.0, $LY, 0.0]" \
        --set "simulation.duration=$DUR" --set "output.interval=$DUR" 2>&1)
      s=$(echo "$out" | grep TIMING | tail -1 | sed 's/.*stepping_s=\([0-9.]*\).*/\1/')
      m=$(echo "$out" | grep '^RSS' | awk '{print $2}')
      vals+=("$(python3 -c "print($s*1e6/($N*$STEPS))")")
      rss=$(( m > rss ? m : rss ))
    done
    med=$(printf '%s\n' "${vals[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
    echo "MEDIAN N=$N threads=$T: $med us/particle-step (runs: ${vals[*]}), peak RSS $(python3 -c "print(round($rss*1024/$N))") bytes/particle"
  done
done
