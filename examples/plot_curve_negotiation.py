#!/usr/bin/python3
"""Speed x radius map of the fitted population's lane-departure probability on a curve.

Reads the results file of examples/curve_negotiation.toml (a factorial sweep over
vehicle.speed_ft_per_s and course.radius_ft, and optionally any further axes, e.g.
anticipation.gain: one panel per combination of their values) and draws, per variant, the
fraction of runs with at least one lane departure (/runs/lane_departures >= 1: a wheel over a
lane edge, |y| > (lane.width_ft - lane.vehicle_width_ft) / 2, anywhere in the window; a diverged
run counts as a departure), with its 95 % Wilson interval in each cell.

    /usr/bin/python3 examples/plot_curve_negotiation.py curve_negotiation.h5 --out map.png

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

SPEED, RADIUS = "vehicle.speed_ft_per_s", "course.radius_ft"


def wilson(k, n, z=1.96):
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def departure_probability(f):
    """Per variant: runs with a departure (diverged included) and runs."""
    runs = f["runs"]
    departed = np.nan_to_num(runs["lane_departures"][()], nan=1.0) >= 1.0
    departed |= runs["diverged"][()].astype(bool)
    v = departed.shape[0]
    flat = departed.reshape(v, -1)
    return flat.sum(axis=1), flat.shape[1]


def swept(f):
    axes = f["variants"].attrs.get("axes", b"")
    axes = axes.decode() if isinstance(axes, bytes) else str(axes)
    keys = [k.strip() for k in axes.split(",") if k.strip()]
    for key in (SPEED, RADIUS):
        if key not in keys:
            sys.exit(f"{f.filename}: {key} is not a sweep axis (axes: {axes or 'none'})")
    return {k: f["variants"][k][()] for k in keys}


def draw_panel(ax, values, k, n, mask, title, first):
    speeds, radii = np.unique(values[SPEED][mask]), np.unique(values[RADIUS][mask])
    grid = np.full((len(radii), len(speeds)), np.nan)
    for v in np.flatnonzero(mask):
        i = np.searchsorted(radii, values[RADIUS][v])
        j = np.searchsorted(speeds, values[SPEED][v])
        grid[i, j] = k[v] / n
        lo, hi = wilson(k[v], n)
        ax.text(j, i, f"{k[v] / n:.2f}\n[{lo:.2f}, {hi:.2f}]", ha="center", va="center",
                fontsize=7, color="white" if k[v] / n < 0.6 else "black")
    image = ax.imshow(grid, origin="lower", cmap="viridis", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(speeds)), [f"{s:g}" for s in speeds])
    ax.set_yticks(range(len(radii)), [f"{r:g}" for r in radii])
    ax.set_xlabel("speed (ft/s)")
    if first:
        ax.set_ylabel("curve radius (ft)")
    ax.set_title(title, fontsize=9)
    return image


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file")
    p.add_argument("--out", default="curve_negotiation.png")
    a = p.parse_args()
    with h5py.File(a.file, "r") as f:
        if int(f.attrs.get("complete", 0)) != 1:
            sys.exit(f"{a.file}: not a complete results file")
        values = swept(f)
        k, n = departure_probability(f)
        drivers = f["runs"]["lane_departures"].shape[1]
    others = [key for key in values if key not in (SPEED, RADIUS)]
    combos = list(itertools.product(*[np.unique(values[key]) for key in others]))
    fig, axes = plt.subplots(1, len(combos), figsize=(6.4 * len(combos) + 1.2, 4.8),
                             squeeze=False)
    for panel, (ax, combo) in enumerate(zip(axes[0], combos)):
        mask = np.ones(len(values[SPEED]), bool)
        for key, x in zip(others, combo):
            mask &= values[key] == x
        title = ", ".join(f"{key} = {x:g}" for key, x in zip(others, combo)) or "all variants"
        image = draw_panel(ax, values, k, n, mask, title, panel == 0)
        for v in np.flatnonzero(mask):
            print(f"{SPEED}={values[SPEED][v]:g} {RADIUS}={values[RADIUS][v]:g} {title}: "
                  f"P(departure) = {k[v] / n:.3f} ({k[v]} of {n} runs)")
    fig.colorbar(image, ax=axes[0].tolist(), label="P(at least one lane departure)")
    fig.suptitle(f"Lane-departure probability of the fitted population ({drivers} drivers, "
                 f"{n} runs a cell; 95 % Wilson interval in brackets)", fontsize=10)
    fig.savefig(a.out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
