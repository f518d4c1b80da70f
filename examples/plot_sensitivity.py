#!/usr/bin/python3
"""Bar charts of a `drivepop sensitivity` file (format "drivepop.sensitivity", docs/hdf5_layout.md).

One PNG per output: the normalised Shapley effect of every input (its share of the output's
explained variance) with its 95 % bootstrap interval and, for the independent inputs (vehicle and
gust ranges, the drivers as one group), the first-order and total Sobol indices with theirs.

    /usr/bin/python3 examples/plot_sensitivity.py sensitivity.h5 --outdir plots
"""
import argparse
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
import numpy as np  # noqa: E402


def strings(ds):
    return [s.decode() if isinstance(s, bytes) else str(s) for s in ds[()]]


def error_bars(value, lower, upper):
    # matplotlib wants non-negative distances from the value.
    return np.vstack([np.maximum(value - lower, 0.0), np.maximum(upper - value, 0.0)])


def plot_output(f, k, outdir):
    inputs = strings(f["input_name"])
    name = strings(f["output_name"])[k]
    units = strings(f["output_units"])[k]
    sh = f["shapley_normalised"][k]
    lo = f["shapley_normalised_lower"][k]
    hi = f["shapley_normalised_upper"][k]
    has_sobol = "sobol_first" in f
    fig, axes = plt.subplots(1, 2 if has_sobol else 1, figsize=(11 if has_sobol else 6.5, 4.2),
                             squeeze=False)
    ax = axes[0][0]
    y = np.arange(len(inputs))
    colors = ["tab:blue" if kind == "driver" else "tab:orange" for kind in strings(f["input_kind"])]
    ax.barh(y, sh, xerr=error_bars(sh, lo, hi), color=colors, capsize=3)
    ax.set_yticks(y, inputs)
    ax.invert_yaxis()
    ax.axvline(0.0, color="black", linewidth=0.8)
    ax.set_xlabel("Shapley effect / explained variance")
    # Below the axes: inside, it hid the last bars and their intervals.
    ax.legend(handles=[Patch(color="tab:blue", label="driver (population model)"),
                       Patch(color="tab:orange", label="vehicle / gust (uniform range)")],
              fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    noise = f["noise_variance"][k] / f["variance"][k] if f["variance"][k] > 0 else 0.0
    ax.set_title(f"{name} [{units}]: Shapley (noise {100 * noise:.1f} % of variance)", fontsize=10)
    if has_sobol:
        ax = axes[0][1]
        names = strings(f["sobol_input_name"])
        ys = np.arange(len(names))
        for offset, field, label in ((-0.2, "sobol_first", "first order"),
                                     (0.2, "sobol_total", "total")):
            v = f[field][k]
            ax.barh(ys + offset, v, height=0.4,
                    xerr=error_bars(v, f[field + "_lower"][k], f[field + "_upper"][k]),
                    capsize=3, label=label)
        ax.set_yticks(ys, names)
        ax.invert_yaxis()
        ax.axvline(0.0, color="black", linewidth=0.8)
        ax.set_xlabel("Sobol index")
        ax.set_title("independent inputs: Sobol cross-check", fontsize=10)
        ax.legend(fontsize=8)
    fig.suptitle(f"{f.attrs['runs']} runs, {f.attrs['batches']} batches; "
                 f"{'converged' if f.attrs['converged'] else 'run budget spent'} "
                 f"(widest 95 % interval {f.attrs['widest_interval']:.3f}, "
                 f"target {f.attrs['target_width']:.3f})", fontsize=9)
    fig.tight_layout()
    path = os.path.join(outdir, f"sensitivity_{name}.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file")
    p.add_argument("--outdir", default=".")
    a = p.parse_args()
    os.makedirs(a.outdir, exist_ok=True)
    with h5py.File(a.file, "r") as f:
        if f.attrs.get("format") != "drivepop.sensitivity" or not f.attrs.get("complete"):
            sys.exit(f"{a.file}: not a complete drivepop.sensitivity file")
        for k in range(len(f["output"])):
            print(plot_output(f, k, a.outdir))


if __name__ == "__main__":
    main()
