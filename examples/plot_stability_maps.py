#!/usr/bin/python3
"""Stability maps of a drivepop sweep results file, as PNG images.

    python3 examples/plot_stability_maps.py results.h5 --outdir maps

Writes into --outdir:
  stable_fraction.png          heatmap of the stable fraction (linear loop) over the first two
                               sweep axes (a line plot with its 95 % interval for one axis or
                               zipped axes); further axes: one panel per combination
  sdlp_p95.png                 the same for the 95th percentile of SDLP (ft)
  histograms_sdlp.png          per-variant population histograms of SDLP (non-diverged runs)
  histograms_lin_max_real.png  per-variant histograms of the loop's max Re(lambda) (1/s)

Needs Debian's python3-h5py, python3-numpy and python3-matplotlib (Agg backend, no display).
The file layout is docs/hdf5_layout.md and docs/sweeps.md. An incomplete file (interrupted
sweep, complete = 0) is plotted from the cells written so far, with a warning.
"""

import argparse
import itertools
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors  # noqa: E402
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MAX_HIST_PANELS = 36


def read(path):
    with h5py.File(path, "r") as f:
        a = f.attrs
        if a.get("format") != "drivepop.results" or int(a.get("format_version", 0)) != 1:
            sys.exit(f"{path}: not a drivepop.results version 1 file")
        d = {"complete": int(a["complete"]) == 1, "adaptation": str(a.get("adaptation", "fixed"))}
        v = f["variants"]
        axes = [s for s in str(v.attrs.get("axes", "")).split(",") if s]
        if not axes:  # files of other writers: every parameter dataset, name order
            axes = [k for k in v.keys() if k != "label"]
        d["axes"] = axes
        d["axis_values"] = [v[k][...] for k in axes]
        d["axis_units"] = [str(v[k].attrs.get("units", "")) for k in axes]
        d["labels"] = v["label"].asstr()[...]
        d["combine"] = str(v.attrs.get("combine", a.get("sweep_combine", "factorial")))
        runs = f["runs"]
        d["sdlp"] = runs["sdlp"][...]
        d["diverged"] = runs["diverged"][...].astype(bool)
        d["samples"] = runs["samples"][...]
        d["lin_max_real"] = runs["lin_max_real"][...]
        if "summary" in f and d["complete"]:
            s = f["summary"]
            d["summary"] = {k: s[k][...] for k in s.keys()}
        else:
            d["summary"] = None
    V = d["sdlp"].shape[0]
    d["sdlp"] = d["sdlp"].reshape(V, -1)
    d["diverged"] = d["diverged"].reshape(V, -1)
    d["samples"] = d["samples"].reshape(V, -1)
    d["lin_max_real"] = d["lin_max_real"].reshape(V, -1)
    return d


def summary_from_cells(d):
    """Stable fraction and SDLP p95 per variant from the written cells (incomplete files)."""
    written = d["samples"] >= 0
    stable, p95 = [], []
    for v in range(written.shape[0]):
        w = written[v]
        lin = d["lin_max_real"][v][w]
        stable.append(np.mean(lin < 0) if lin.size else np.nan)
        ok = w & ~d["diverged"][v]
        p95.append(np.percentile(d["sdlp"][v][ok], 95) if ok.any() else np.nan)
    return np.array(stable), np.array(p95), None, None


def axis_title(d, k):
    u = d["axis_units"][k]
    return d["axes"][k] + (f" ({u})" if u and u != "1" else "")


def plot_map(d, values, low, high, title, cbar, path, cmap, vmin=None, vmax=None, log=False):
    """log: a logarithmic colour scale (SDLP spans decades between stable and unstable cars)."""
    axes = d["axes"]
    finite = values[np.isfinite(values)]
    norm = None
    if log and finite.size and finite.min() > 0 and finite.max() > 3 * finite.min():
        norm = matplotlib.colors.LogNorm(vmin=finite.min(), vmax=finite.max())
        vmin = vmax = None
    if len(axes) >= 2 and d["combine"] == "factorial":
        xs = np.unique(d["axis_values"][1])
        ys = np.unique(d["axis_values"][0])
        rest = [np.unique(a) for a in d["axis_values"][2:]]
        combos = list(itertools.product(*rest)) if rest else [()]
        combos = combos[:12]
        ncol = min(3, len(combos))
        nrow = (len(combos) + ncol - 1) // ncol
        fig, axs = plt.subplots(nrow, ncol, figsize=(5.2 * ncol, 4.2 * nrow), squeeze=False)
        for ax, combo in zip(axs.flat, combos):
            grid = np.full((ys.size, xs.size), np.nan)
            for i in range(values.size):
                if any(d["axis_values"][2 + k][i] != c for k, c in enumerate(combo)):
                    continue
                yi = np.searchsorted(ys, d["axis_values"][0][i])
                xi = np.searchsorted(xs, d["axis_values"][1][i])
                grid[yi, xi] = values[i]
            im = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax,
                           norm=norm)
            for yi in range(ys.size):
                for xi in range(xs.size):
                    if np.isfinite(grid[yi, xi]):
                        ax.text(xi, yi, f"{grid[yi, xi]:.2g}", ha="center", va="center",
                                fontsize=7, color="black",
                                bbox=dict(boxstyle="round,pad=0.1", fc="white", alpha=0.6, lw=0))
            ax.set_xticks(range(xs.size), [f"{x:.4g}" for x in xs], rotation=45, fontsize=7)
            ax.set_yticks(range(ys.size), [f"{y:.4g}" for y in ys], fontsize=7)
            ax.set_xlabel(axis_title(d, 1))
            ax.set_ylabel(axis_title(d, 0))
            sub = ", ".join(f"{axes[2 + k]}={c:.4g}" for k, c in enumerate(combo))
            ax.set_title(title + (f"\n{sub}" if sub else ""), fontsize=9)
            fig.colorbar(im, ax=ax, label=cbar)
        for ax in list(axs.flat)[len(combos):]:
            ax.axis("off")
    else:
        fig, ax = plt.subplots(figsize=(7, 4.2))
        x = d["axis_values"][0] if axes else np.arange(values.size)
        ax.plot(x, values, "o-", color="tab:blue")
        if low is not None:
            ax.fill_between(x, low, high, alpha=0.25, color="tab:blue", label="95 % interval")
            ax.legend()
        if norm is not None:
            ax.set_yscale("log")
        ax.set_xlabel(axis_title(d, 0) if axes else "variant")
        ax.set_ylabel(cbar)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_histograms(d, key, xlabel, path, marker=None):
    V = d["sdlp"].shape[0]
    pick = np.unique(np.linspace(0, V - 1, min(V, MAX_HIST_PANELS)).round().astype(int))
    ncol = int(np.ceil(np.sqrt(pick.size)))
    nrow = int(np.ceil(pick.size / ncol))
    fig, axs = plt.subplots(nrow, ncol, figsize=(2.6 * ncol, 2.1 * nrow), squeeze=False)
    data = d[key]
    finite = data[np.isfinite(data) & ~(d["diverged"] if key == "sdlp" else False)]
    if finite.size == 0:
        finite = np.array([0.0, 1.0])
    lo, hi = np.percentile(finite, [0.5, 99.5])
    log = key == "sdlp" and lo > 0  # SDLP spans decades between stable and unstable variants
    if hi <= lo:
        hi = lo * 2.0 if log else lo + 1.0
    bins = np.geomspace(lo, hi, 31) if log else np.linspace(lo, hi, 31)
    for ax, v in zip(axs.flat, pick):
        x = data[v]
        ok = np.isfinite(x) & (d["samples"][v] >= 0)
        if key == "sdlp":
            ok &= ~d["diverged"][v]
        ax.hist(np.clip(x[ok], lo, hi), bins=bins, color="tab:blue" if key == "sdlp" else "tab:green")
        if log:
            ax.set_xscale("log")
        if marker is not None:
            ax.axvline(marker, color="red", lw=1)
        ndiv = int(d["diverged"][v].sum())
        ax.set_title(d["labels"][v] + (f"\n{ndiv} diverged" if ndiv else ""), fontsize=6)
        ax.tick_params(labelsize=6)
    for ax in list(axs.flat)[pick.size:]:
        ax.axis("off")
    fig.supxlabel(xlabel, fontsize=9)
    fig.supylabel("drivers x replicates", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("results", help="drivepop sweep results file (HDF5)")
    p.add_argument("--outdir", default="maps", help="directory for the PNG files (created)")
    args = p.parse_args()
    d = read(args.results)
    os.makedirs(args.outdir, exist_ok=True)
    if not d["complete"]:
        print(f"warning: {args.results} is incomplete (interrupted sweep): plotting the cells "
              "written so far", file=sys.stderr)
    s = d["summary"]
    if s is not None:
        stable, p95 = s["stable_fraction"], s["sdlp_p95"]
        st_lo, st_hi = s.get("stable_fraction_ci_low"), s.get("stable_fraction_ci_high")
        p_lo, p_hi = s.get("sdlp_p95_ci_low"), s.get("sdlp_p95_ci_high")
    else:
        stable, p95, st_lo, st_hi = summary_from_cells(d)
        p_lo = p_hi = None
    tag = f" (adaptation: {d['adaptation']})"
    out = []
    path = os.path.join(args.outdir, "stable_fraction.png")
    plot_map(d, stable, st_lo, st_hi, "Stable fraction of drivers" + tag, "stable fraction",
             path, "RdYlGn", 0.0, 1.0)
    out.append(path)
    path = os.path.join(args.outdir, "sdlp_p95.png")
    plot_map(d, p95, p_lo, p_hi, "SDLP 95th percentile" + tag, "SDLP p95 (ft)", path, "viridis",
             log=True)
    out.append(path)
    path = os.path.join(args.outdir, "histograms_sdlp.png")
    plot_histograms(d, "sdlp", "SDLP (ft), non-diverged runs", path)
    out.append(path)
    path = os.path.join(args.outdir, "histograms_lin_max_real.png")
    plot_histograms(d, "lin_max_real", "max Re(lambda) of the linear loop (1/s); < 0: stable",
                    path, marker=0.0)
    out.append(path)
    for o in out:
        print(o)


if __name__ == "__main__":
    main()
