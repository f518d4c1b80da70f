#!/usr/bin/python3
"""The fraction of a population that passes every gate of a double lane change, against speed.

Reads the results file of examples/double_lane_change.toml (a sweep on the iso3888_1 course
with vehicle.speed_ft_per_s as an axis; every further axis, e.g. a vehicle parameter, gives
one line per value) and draws /summary/all_gates_passed_frac (the fraction of runs in which
the vehicle body crossed no cone lane side; a diverged run did not pass) with its 95 % Wilson
interval, per variant.

    /usr/bin/python3 examples/plot_double_lane_change.py double_lane_change.h5 --out dlc.png

Needs Debian's python3-h5py, python3-numpy, python3-matplotlib (Agg backend).
"""

import argparse
import itertools
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

SPEED = "vehicle.speed_ft_per_s"


def swept(f):
    axes = f["variants"].attrs.get("axes", b"")
    axes = axes.decode() if isinstance(axes, bytes) else str(axes)
    keys = [k.strip() for k in axes.split(",") if k.strip()]
    if SPEED not in keys:
        sys.exit(f"{f.filename}: {SPEED} is not a sweep axis (axes: {axes or 'none'})")
    return {k: f["variants"][k][()] for k in keys}


def read(path):
    with h5py.File(path, "r") as f:
        if int(f.attrs.get("complete", 0)) != 1:
            sys.exit(f"{path}: not a complete results file")
        if "all_gates_passed_frac" not in f["summary"]:
            sys.exit(f"{path}: no /summary/all_gates_passed_frac (a course with cone lanes, "
                     "such as iso3888_1, writes it)")
        s = f["summary"]
        frac = s["all_gates_passed_frac"][()]
        low = s["all_gates_passed_frac_ci_low"][()]
        high = s["all_gates_passed_frac_ci_high"][()]
        runs = f["runs"]["all_gates_passed"].shape
        return swept(f), frac, low, high, runs[1] * runs[2]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file")
    p.add_argument("--out", default="double_lane_change.png")
    a = p.parse_args()
    values, frac, low, high, n = read(a.file)
    others = [key for key in values if key != SPEED]
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    for combo in itertools.product(*[np.unique(values[key]) for key in others]):
        mask = np.ones(len(values[SPEED]), bool)
        for key, x in zip(others, combo):
            mask &= values[key] == x
        order = np.flatnonzero(mask)[np.argsort(values[SPEED][mask])]
        label = ", ".join(f"{key} = {x:g}" for key, x in zip(others, combo)) or "all variants"
        speed = values[SPEED][order]
        ax.errorbar(speed, frac[order], yerr=[frac[order] - low[order], high[order] - frac[order]],
                    marker="o", capsize=3, label=label)
        for v in order:
            print(f"{SPEED}={values[SPEED][v]:g} {label}: passed every gate {frac[v]:.3f} "
                  f"[{low[v]:.3f}, {high[v]:.3f}] of {n} runs")
    ax.axvline(72.91, color="grey", linestyle="--", linewidth=0.8)
    ax.text(72.91, 0.5, " ISO 3888-1 entry speed, 80 km/h", rotation=90, va="center",
            ha="right", fontsize=8, color="grey")
    ax.set_xlabel("speed (ft/s)")
    ax.set_ylabel("fraction of runs passing every gate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"ISO 3888-1 double lane change: {n} runs a point, 95 % Wilson intervals",
                 fontsize=10)
    fig.savefig(a.out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
