#!/usr/bin/env python3
"""Draws docs/work-precision-<problem>.png from the CSVs `cargo bench --bench work_precision` writes:
error (log) against stepping wall time (log), one line per integrator, each point labelled with
its accuracy knob.   usage: python3 scripts/plot_work_precision.py [docs/work-precision-*.csv]"""
import csv
import glob
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

FLOOR = 1e-16  # an exact result (error 0) is drawn at round-off


def main(paths):
    root = Path(__file__).resolve().parents[1]
    paths = paths or sorted(glob.glob(str(root / "docs" / "work-precision-*.csv")))
    for p in paths:
        lines = Path(p).read_text().splitlines()
        notes = [l[2:] for l in lines if l.startswith("# ")]
        rows = list(csv.DictReader([l for l in lines if not l.startswith("#")]))
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        labels = {"hybrid": "hybrid (impulses)", "substep": "hybrid, hybrid-substeps = true"}
        for integ, style in [("soft", "o-"), ("hard", "s--"), ("hybrid", "^-."), ("substep", "v-")]:
            sel = [r for r in rows if r["integrator"] == integ]
            if not sel:
                continue
            x = [float(r["wall_s"]) for r in sel]
            y = [max(float(r["error"]), FLOOR) for r in sel]
            ax.loglog(x, y, style, label=labels.get(integ, f"{integ} spheres"))
            for r, xi, yi in zip(sel, x, y):
                ax.annotate(r["knob"], (xi, yi), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("wall time of the stepping (s)")
        ax.set_ylabel("error")
        ax.set_title(Path(p).stem.replace("work-precision-", ""), fontsize=10)
        fig.text(0.01, 0.005, "\n".join(notes), fontsize=6, va="bottom")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout(rect=(0, 0.06, 1, 1))
        out = Path(p).with_suffix(".png")
        fig.savefig(out, dpi=110)
        plt.close(fig)
        print(out)


if __name__ == "__main__":
    main(sys.argv[1:])
