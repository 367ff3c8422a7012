#!/usr/bin/env bash
# Side-by-side timing of the settle scene (../shared/peers/scenes.md, N = 10^4, 60,000 steps of
# 1 us) with LAMMPS and LIGGGHTS and this engine, in one sitting, from the same initial positions.
# Prints us per particle-step per segment (A = steps 0-20k, B = 20k-30k, C = 30k-60k) and the
# whole run (with its shares by stage: neighbour builds, pairs, particles), then the ratio of the
# engine's cost to each peer's on as many ranks as threads.
# Needs: apt-get install -y liggghts lammps openmpi-bin; numpy.
#   usage: benches/peers.sh [peers|engine|all]     (default all)
#          benches/peers.sh rounds [K]             (default K = 3)
#          benches/peers.sh memory [K]             (default K = 3)
# `rounds` runs LAMMPS and the engine in turn, K times over (LAMMPS on one rank, the engine on one
# thread, LAMMPS on two ranks, the engine on two threads), and prints each round's ratios (the
# whole run's, and segments A/B/C's), the whole run's medians, and the ratio of each code's
# quickest run: on a shared machine whose speed drifts from minute to minute, the runs of one
# round are minutes apart, not the tens of minutes of `all`.
# `memory` runs the whole scene under GNU time with LAMMPS (one rank and two, their peak resident
# sets summed over the ranks) and the engine (one thread and two), at N = 10^4 and at N = 40 (the
# same lattice, 4 x 5 x 2), and prints each peak and the bytes per particle between the two sizes
# (what a particle adds, without the libraries and buffers every run holds); each peak is the
# median of K runs.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
peers="$root/../shared/peers"
what="${1:-all}"
work="${PEERS_WORK:-/tmp/dem-peers}"
mkdir -p "$work"
source "$root/scripts/env.sh"
cargo build --quiet --release -p dem-cli --manifest-path "$root/Cargo.toml"
if [ ! -f "$work/settle-peers.toml" ]; then
  python "$peers/gen_settle_toml.py" 40 25 10 "$work/settle-peers.toml"
  # frames every 10 ms so the TIMING lines give the segment boundaries
  sed -i 's/^interval = 0.06$/interval = 0.01/' "$work/settle-peers.toml"
fi
results="$work/results"

# the engine on the settle scene: one RESULT line of us per particle-step by segment and for the
# whole run, and the whole run's shares by stage (argument: threads)
engine_run() {
  "$root/target/release/dem-cli" run "$work/settle-peers.toml" --out "$work/engine" --threads "$1" --timing 2>&1 >/dev/null |
    awk -v t="$1" -v n=10000 '
      /^TIMING/ { for (k = 2; k <= NF; k++) { split($k, f, "="); v[f[1]] = f[2] }; s[v["step"]] = v["stepping_s"] }
      END {
        A = s[20000] / (n * 20000) * 1e6; B = (s[30000] - s[20000]) / (n * 10000) * 1e6
        C = (s[60000] - s[30000]) / (n * 30000) * 1e6; W = s[60000] / (n * 60000) * 1e6
        pc = 100 / v["stepping_s"]
        printf "RESULT code=dem threads=%d scene=settle N=%d A=%.4f B=%.4f C=%.4f whole=%.4f us/particle-step", t, n, A, B, C, W
        printf " neighbor=%.0f%% pairs=%.0f%% particles=%.0f%% drift+extra=%.0f%% builds=%d\n", v["neighbor_s"] * pc, v["pairs_s"] * pc,
          v["particles_s"] * pc, (v["drift_s"] + v["extra_s"]) * pc, v["builds"]
      }'
}

# LAMMPS's cost on the same scene, as ../shared/peers/run_all.sh runs it (argument: ranks): us per
# particle-step over the whole run and over segments A, B and C, on one line
lammps_costs() {
  local pre="" log="out/settle_lammps_10k_np$1.log"
  [ "$1" -gt 1 ] && pre="mpirun --allow-run-as-root --bind-to core -np $1"
  (cd "$work/peers" &&
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 $pre lmp -in in.settle.lmp -var data out/settle_10k.data \
      -var lx 4.800000e-02 -var ly 3.000000e-02 -var s1 20000 -var s2 10000 -var s3 30000 -log "$log" > "$log.screen" 2>&1 &&
    python parse_log.py "$log" LAMMPS-20220106 settle "$1" |
      awk '{ split($NF, f, "=") } $1 == "TOTAL" { w = f[2] } $1 == "RESULT" { for (k = 2; k <= NF; k++) if ($k ~ /^segment=/) { split($k, g, "="); seg[g[2]] = f[2] } }
           END { print w, seg[1], seg[2], seg[3] }')
}

if [ "$what" = rounds ]; then
  k="${2:-3}"
  rm -rf "$work/peers" && cp -r "$peers" "$work/peers"
  mkdir -p "$work/peers/out"
  (cd "$work/peers" && python gen_settle.py 40 25 10 out/settle_10k.data > /dev/null)
  : > "$work/rounds.txt"
  for r in $(seq 1 "$k"); do
    for t in 1 2; do
      l=$(lammps_costs "$t") || { echo "error: LAMMPS failed on $t rank(s); see $work/peers/out/settle_lammps_10k_np$t.log.screen" >&2; exit 1; }
      d=$(engine_run "$t" | awk '{ for (k = 2; k <= NF; k++) { split($k, f, "="); v[f[1]] = f[2] }; print v["whole"], v["A"], v["B"], v["C"] }')
      # the whole run's ratio, then segments A, B and C's (where the engine gains or loses)
      echo "$d $l" | awk -v r="$r" -v t="$t" -v at="$(date -u +%H:%M:%S)" '{
          printf "ROUND %d threads=%d dem=%s lammps=%s ratio=%.3f segments=%.3f/%.3f/%.3f at %s\n", r, t, $1, $5, $1 / $5, $2 / $6, $3 / $7, $4 / $8, at }' |
        tee -a "$work/rounds.txt"
    done
  done
  for t in 1 2; do
    awk -v t="threads=$t" '$3 == t { split($6, f, "="); print f[2] }' "$work/rounds.txt" | sort -g |
      awk -v t="$t" '{ v[NR] = $1 } END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
                     printf "MEDIAN dem/LAMMPS-20220106 threads=ranks=%d: %.3f over %d rounds (target <= 0.5)\n", t, m, NR }'
    # each code's quickest run of the sitting, the least disturbed by the machine's other tenants
    awk -v t="threads=$t" -v n="$t" '$3 == t { split($4, d, "="); split($5, l, "="); k++; if (k == 1 || d[2] < dm) dm = d[2]; if (k == 1 || l[2] < lm) lm = l[2] }
      END { printf "QUICKEST dem/LAMMPS-20220106 threads=ranks=%d: %.3f (dem %s, LAMMPS %s us per particle-step, quickest of %d rounds each)\n", n, dm / lm, dm, lm, k }' "$work/rounds.txt"
  done
  exit 0
fi
if [ "$what" = memory ]; then
  k="${2:-3}"
  rm -rf "$work/peers" && cp -r "$peers" "$work/peers"
  mkdir -p "$work/peers/out"
  # peak resident set in kB of one run: argument code (lammps|dem), ranks or threads, nx ny nz
  peak() {
    local code="$1" t="$2" nx="$3" ny="$4" nz="$5" tag="$3x$4x$5"
    if [ "$code" = lammps ]; then
      local pre="" lx ly
      [ "$t" -gt 1 ] && pre="mpirun --allow-run-as-root --bind-to core -np $t"
      lx=$(python -c "print(f'{$nx * 1.2e-3:.6e}')") ly=$(python -c "print(f'{$ny * 1.2e-3:.6e}')")
      (cd "$work/peers" && { [ -f "out/settle_$tag.data" ] || python gen_settle.py "$nx" "$ny" "$nz" "out/settle_$tag.data" > /dev/null; } &&
        OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 $pre /usr/bin/time -f "PEAK_KB %M" lmp -in in.settle.lmp \
          -var data "out/settle_$tag.data" -var lx "$lx" -var ly "$ly" -var s1 20000 -var s2 10000 -var s3 30000 \
          -log "out/memory_$tag.log" 2>&1 | awk '$1 == "PEAK_KB" { s += $2; k++ } END { if (k) print s }')
    else
      [ -f "$work/settle-$tag.toml" ] || python "$peers/gen_settle_toml.py" "$nx" "$ny" "$nz" "$work/settle-$tag.toml"
      /usr/bin/time -f "PEAK_KB %M" "$root/target/release/dem-cli" run "$work/settle-$tag.toml" --out "$work/memory" --threads "$t" --quiet 2>&1 >/dev/null |
        awk '$1 == "PEAK_KB" { print $2 }'
    fi
  }
  # the median of k runs' peaks (same arguments as peak)
  median_peak() {
    for r in $(seq "$k"); do peak "$@"; done | sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'
  }
  for code in lammps dem; do
    for t in 1 2; do
      # the median of k runs each: the resident set's file-backed part (code, libraries) moves
      # by a few hundred kB from run to run, some 20-50 bytes a particle
      small=$(median_peak "$code" "$t" 4 5 2) large=$(median_peak "$code" "$t" 40 25 10)
      [ -n "$small" ] && [ -n "$large" ] || { echo "error: no peak resident set for $code on $t thread(s) or rank(s): is GNU time (/usr/bin/time) installed, and did the run succeed (LAMMPS' logs: $work/peers/out/memory_*.log)?" >&2; exit 1; }
      echo "$code $t $small $large" | awk '{ printf "MEMORY code=%s threads=ranks=%d peak_N40=%.1fMB peak_N10000=%.1fMB per_particle=%.0fB\n", $1, $2, $3 / 1024, $4 / 1024, ($4 - $3) * 1024 / (10000 - 40) }'
    done
  done
  exit 0
fi
if [ "$what" = all ] || [ "$what" = peers ]; then
  rm -rf "$work/peers" && cp -r "$peers" "$work/peers"
  (cd "$work/peers" && ./run_all.sh settle10k) | grep -E "^(RESULT|TOTAL|SANITY|WALL|WARNING)" | tee "$work/peers.txt"
fi
if [ "$what" = all ] || [ "$what" = engine ]; then
  : > "$work/engine.txt"
  for t in 1 2; do
    engine_run "$t" | tee -a "$work/engine.txt"
  done
fi
# ratios of the whole-run costs, engine over each peer on as many ranks as the engine has threads
# (from this sitting's files; a part run with `peers` or `engine` reuses the other's last figures)
if [ -f "$work/peers.txt" ] && [ -f "$work/engine.txt" ]; then
  tail -n 2 "$work/engine.txt" > "$results.engine"
  awk '
    FNR == NR { if ($1 == "RESULT") { for (k = 2; k <= NF; k++) { split($k, f, "="); v[f[1]] = f[2] }
                eng[v["threads"]] = v["whole"] } ; next }
    $1 == "TOTAL" { for (k = 2; k <= NF; k++) { split($k, f, "="); w[f[1]] = f[2] }
                    if (w["ranks"] in eng) printf "RATIO dem/%s ranks=%s: %.2f (dem %.4f, %s %.4f us per particle-step; target <= 0.5)\n",
                      w["code"], w["ranks"], eng[w["ranks"]] / w["us_per_particle_step"], eng[w["ranks"]], w["code"], w["us_per_particle_step"] }
  ' "$results.engine" "$work/peers.txt"
fi
