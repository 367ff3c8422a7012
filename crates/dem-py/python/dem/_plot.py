"""Energy, contacts and maximum overlap against time, from a run's H5MD file, as a PNG.

    python -m dem plot RUN.h5 [-o RUN-observables.png]

or `dem.plot(path, out=None)` from Python (returns the PNG path). Needs matplotlib.
"""
import argparse
import sys

from ._load import load


def plot(path, out=None):
    """Draws the observables of an H5MD run file into a PNG (default: beside it); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = load(path)
    o = t.observables
    time = t.time
    hard = o.get("collision_count") is not None and o["collision_count"].max() > 0
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for name, label in [("kinetic_energy", "kinetic"), ("rotational_energy", "rotational"), ("potential_energy", "gravitational"), ("elastic_energy", "elastic")]:
        ax[0].plot(time, o[name], label=label)
    total = o["kinetic_energy"] + o["rotational_energy"] + o["potential_energy"] + o["elastic_energy"]
    ax[0].plot(time, total, "k--", label="total")
    ax[0].set_ylabel("energy (J)")
    ax[0].legend(fontsize=8)
    if hard:
        ax[1].plot(time, o["collision_count"], label="impacts (cumulative)")
        ax[1].plot(time, o["collapse_count"], label="made elastic by the collapse rule")
        ax[1].set_ylabel("impacts")
        ax[1].legend(fontsize=8)
    else:
        ax[1].plot(time, o["contact_count"])
        ax[1].set_ylabel("contacts")
    ax[2].plot(time, o["max_overlap"])
    ax[2].set_ylabel("max overlap (m)")
    ax[2].set_xlabel("time (s)")
    fig.suptitle(str(path))
    fig.tight_layout()
    out = out or str(path).rsplit(".", 1)[0] + "-observables.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dem plot", description="Plot a run's energies, contacts and maximum overlap against time.")
    ap.add_argument("run", help="the run's .h5 file")
    ap.add_argument("-o", "--out", help="PNG to write (default: beside the run file)")
    a = ap.parse_args(argv)
    print(plot(a.run, a.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
