#!/usr/bin/env bash
# Two builds of dem-cli side by side on 6,000 steps (or AB_STEPS) of the settle scene
# (../shared/peers/scenes.md, N = 10^4): segment C's first (steps 30,000-36,000), or with
# AB_SEGMENT=D its last (54,000-60,000), or with AB_SEGMENT=B steps 22,000-28,000; resumed from
# one checkpoint, both binaries at once on one thread each, the launch order swapped every other
# run. Checks that the two wrote
# bit-identical output (every dataset of the HDF5 file), then prints each run's ratios, new over
# base, of the stepping time, the pair pass, the particle pass, and the pair pass over the
# particle pass; and their medians, and the ratios of each binary's quickest run. AB_STEPS=N
# (at most 6000) makes the segment N steps long, from its own checkpoint: shorter runs, more of
# them in the same minutes.
#
# On a shared machine the two vCPUs differ by several percent from minute to minute (one binary
# run alone, one after another on one pinned vCPU, varied by 18% on a two-core Zen 1), so there
# only runs at once compare. For a change confined to one pass, that pass over the other cancels
# most of the difference between the vCPUs: eight runs of a change that did nothing gave
# 0.990-1.027. Some machines are the other way round: on the Zen 3 of 2026-12-24 runs at once
# gave 0.86-1.14 for one pair of binaries, while the same binary run alone in turn kept its pair
# pass within 1.5% (3.18-3.23 s in segment D). AB_MODE=turns runs the two alone, one after the
# other (the order swapped every other run); try both on a new machine, base against base.
# In a noisy hour of the same Zen 3 (one binary's runs of 2,000 steps in segment C spread by 40%),
# each binary's quickest of eight runs in turn (AB_MODE=turns AB_STEPS=2000 ... 8) came within
# 0.3% of itself: there the MIN line resolves what the medians do not.
#
# AB_THREADS=2 (with AB_MODE=turns) runs each binary on two threads.
# AB_DIFFERENT=1 times a change that alters the results' last bits (a new summation order), which
# the run then only reports.
#
#   usage: [AB_SEGMENT=B|C|D] [AB_MODE=turns] [AB_STEPS=N] [AB_THREADS=T] [AB_DIFFERENT=1] benches/ab.sh BASE NEW [RUNS]
#          (two dem-cli binaries; default 6 runs)
# e.g. the working tree against its last commit:
#   git stash && cargo build --release -p dem-cli && cp target/release/dem-cli /tmp/dem-base
#   git stash pop && cargo build --release -p dem-cli && benches/ab.sh /tmp/dem-base target/release/dem-cli
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ $# -lt 2 ]; then
  echo "usage: $0 BASE NEW [RUNS]  (two dem-cli binaries)" >&2
  exit 2
fi
base="$(realpath "$1")" new="$(realpath "$2")" runs="${3:-6}"
for b in "$base" "$new"; do
  [ -x "$b" ] || { echo "$0: $b is not an executable (a dem-cli binary)" >&2; exit 2; }
done
work="${AB_WORK:-/tmp/dem-ab}"
mkdir -p "$work"
source "$root/scripts/env.sh"
# the segment: C (default) the start of the packed segment, D its end, where the pile holds three
# times as many contacts and the contact arithmetic leads the profile; B the pile forming under
# the last grains' impacts
case "${AB_SEGMENT:-C}" in
  B) first=22000 ;;
  C) first=30000 ;;
  D) first=54000 ;;
  *) echo "$0: AB_SEGMENT is B (steps from 22,000), C (from 30,000) or D (from 54,000), not ${AB_SEGMENT}" >&2; exit 2 ;;
esac
# AB_STEPS: the segment's length (default 6000, the three segments' ends 28,000, 36,000, 60,000)
len="${AB_STEPS:-6000}"
if ! [[ "$len" =~ ^[1-9][0-9]{0,3}$ ]] || [ "$len" -gt 6000 ]; then
  echo "$0: AB_STEPS is a whole number of steps from 1 to 6000, not '${len}'" >&2
  exit 2
fi
# dt = 1 us: simulated times in seconds
from="$(python -c "print($first / 1e6)")" to="$(python -c "print(($first + $len) / 1e6)")"
steps="$first-$((first + len))"
threads="${AB_THREADS:-1}"
[ "$threads" = 1 ] || [ "${AB_MODE:-}" = turns ] || { echo "$0: AB_THREADS=$threads needs AB_MODE=turns (two binaries at once on two threads each would share the cores)" >&2; exit 2; }
case "${AB_MODE:-}" in
  "" | turns) ;;
  *) echo "$0: AB_MODE is turns (the two binaries alone, one after the other) or unset (both at once), not ${AB_MODE}" >&2; exit 2 ;;
esac
[ -f "$work/settle.toml" ] || python "$root/../shared/peers/gen_settle_toml.py" 40 25 10 "$work/settle.toml"
# the scene up to the segment's end, a checkpoint at its start, frames every 10 ms: the same
# overrides for the run that makes the checkpoint and the runs that resume from it
sets=(--set "simulation.duration=$to" --set output.interval=0.01 --set "output.checkpoint-interval=$from")
ck="ck-${AB_SEGMENT:-C}"
[ "$len" = 6000 ] || ck="$ck-$len"
if [ ! -f "$work/$ck/settle.ckpt" ]; then
  echo "the scene up to segment $steps, once, for the checkpoint at its start (a minute or two on a two-core Zen 1)..." >&2
  rm -rf "$work/$ck.tmp"
  "$base" run "$work/settle.toml" "${sets[@]}" --threads 1 --quiet --out "$work/$ck.tmp"
  mv "$work/$ck.tmp" "$work/$ck"
fi

one() { # $1 binary, $2 output name: resumes the segment, prints its last TIMING line
  rm -rf "$work/$2" && cp -r "$work/$ck" "$work/$2"
  "$1" run "$work/settle.toml" "${sets[@]}" --threads "$threads" --timing --quiet --resume --out "$work/$2" 2>&1 | grep '^TIMING' | tail -1
}
: >"$work/raw.txt"
for r in $(seq "$runs"); do
  # base first in odd runs, new first in even ones; at once, or one after the other
  if [ $((r % 2)) = 1 ]; then order=(base new); else order=(new base); fi
  for name in "${order[@]}"; do
    if [ "$name" = base ]; then bin="$base"; else bin="$new"; fi
    if [ "${AB_MODE:-}" = turns ]; then
      one "$bin" "$name" >"$work/t-$name"
    else
      one "$bin" "$name" >"$work/t-$name" &
    fi
  done
  wait
  python - "$work" "$r" <<'EOF'
import os, sys, h5py, numpy as np
work, r = sys.argv[1], sys.argv[2]
a, b = h5py.File(f"{work}/base/settle.h5", "r"), h5py.File(f"{work}/new/settle.h5", "r")
names = []
a.visititems(lambda k, v: names.append(k) if isinstance(v, h5py.Dataset) else None)
differ = [k for k in names if k not in b or np.asarray(a[k][()]).tobytes() != np.asarray(b[k][()]).tobytes()]
if differ and os.environ.get("AB_DIFFERENT") != "1":
    sys.exit(f"run {r}: {len(differ)} of {len(names)} datasets differ, e.g. {differ[0]}: not the same results")
def timing(name):
    line = open(f"{work}/t-{name}").read().split()
    return {k: float(v) for k, v in (f.split("=") for f in line[1:])}
tb, tn = timing("base"), timing("new")
s, p, q = (tn[k] / tb[k] for k in ("stepping_s", "pairs_s", "particles_s"))
same = f"{len(names)} datasets identical" if not differ else f"{len(differ)} of {len(names)} datasets differ, allowed by AB_DIFFERENT"
print(f"RUN {r} stepping {s:.3f} pairs {p:.3f} particles {q:.3f} pairs/particles {p / q:.3f} ({same})")
with open(f"{work}/raw.txt", "a") as raw:
    raw.write(" ".join(f"{t[k]}" for t in (tb, tn) for k in ("stepping_s", "pairs_s", "particles_s")) + "\n")
EOF
done | tee "$work/runs.txt"
python - "$work/runs.txt" "$work/raw.txt" <<'EOF'
import sys, statistics
rows = [l.split() for l in open(sys.argv[1]) if l.startswith("RUN")]
cols = {name: [float(r[k]) for r in rows] for k, name in ((3, "stepping"), (5, "pairs"), (7, "particles"), (9, "pairs/particles"))}
print("MEDIAN " + " ".join(f"{k} {statistics.median(v):.3f}" for k, v in cols.items()))
# the quickest run of each binary, new over base: a shared machine's interference only adds time
raw = [[float(x) for x in l.split()] for l in open(sys.argv[2])]
best = [min(r[k] for r in raw) for k in range(6)]
s, p, q = (best[3 + k] / best[k] for k in range(3))
print(f"MIN stepping {s:.3f} pairs {p:.3f} particles {q:.3f} pairs/particles {p / q:.3f} (each binary's quickest run, new over base)")
EOF
