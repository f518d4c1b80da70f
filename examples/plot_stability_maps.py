"""Stability maps of a drivepop sweep results file, as PNG images.

    python3 examples/plot_stability_maps.py results.h5 --outdir maps

Writes into --outdir:
  stable_fraction.png          heatmap of the stable fraction (linear loop) over the first two
                               sweep axes (a line plot with its 95 % interval for one axis or
                               zipped axes, a single point for a one-variant file); further
                               axes: one panel per combination
  diverged_fraction.png        the same for the fraction of runs that diverged
  lane_exceed_prob.png         the same for the probability that a run leaves the lane
  sdlp_p95.png                 the same for the 95th percentile of SDLP (ft); cells whose
                               percentile rests on fewer than half their runs (the others
                               diverged: survivors only) show that count n, and cells with
                               n < MIN_SDLP_RUNS are hatched
  histograms_sdlp.png          per-variant population histograms of SDLP (non-diverged runs)
  histograms_lin_max_real.png  per-variant histograms of the loop's max Re(lambda) (1/s)

Every histogram's range spans all its finite values (nothing is clipped); --ranges-json FILE
writes the ranges used. Cell labels carry as many decimals as the 95 % interval resolves.

Needs Debian's python3-h5py, python3-numpy and python3-matplotlib (Agg backend, no display).
The file layout is docs/hdf5_layout.md (format versions 1 and 2) and docs/sweeps.md. An
incomplete file (interrupted sweep, complete = 0) is plotted from the cells written so far,
with a warning.
"""

import argparse
import itertools
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors  # noqa: E402
import matplotlib.ticker  # noqa: E402
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MAX_HIST_PANELS = 36
# Fewer non-diverged runs than this and an SDLP percentile is marked: the 95th percentile of
# 20 runs is already interpolated between the two largest values, and a cell where most runs
# diverged describes only the survivors.
MIN_SDLP_RUNS = 20


def read(path):
    with h5py.File(path, "r") as f:
        a = f.attrs
        if a.get("format") != "drivepop.results" or int(a.get("format_version", 0)) not in (1, 2):
            sys.exit(f"{path}: not a drivepop.results file of format_version 1 or 2")
        d = {"complete": int(a["complete"]) == 1, "adaptation": str(a.get("adaptation", "fixed"))}
        v = f["variants"]
        # A sweep names its axes; a simulate file (one variant, no attribute) has none.
        d["axes"] = axes = [s for s in str(v.attrs.get("axes", "")).split(",") if s]
        d["axis_values"] = [v[k][...] for k in axes]
        d["axis_units"] = [str(v[k].attrs.get("units", "")) for k in axes]
        d["labels"] = v["label"].asstr()[...]
        d["combine"] = str(v.attrs.get("combine", a.get("sweep_combine", "factorial")))
        runs = f["runs"]
        for k in ("sdlp", "diverged", "samples", "lin_max_real", "lane_exceed_frac"):
            d[k] = runs[k][...]
        if "summary" in f and d["complete"]:
            s = f["summary"]
            d["summary"] = {k: s[k][...] for k in s.keys() if s[k].ndim == 1}
        else:
            d["summary"] = None
    V = d["sdlp"].shape[0]
    for k in ("sdlp", "diverged", "samples", "lin_max_real", "lane_exceed_frac"):
        d[k] = d[k].reshape(V, -1)  # (V, N) or (V, N, R) -> (V, N * R)
    d["diverged"] = d["diverged"].astype(bool)
    return d


def summary_from_cells(d):
    """The /summary statistics per variant from the written cells (incomplete files)."""
    written = d["samples"] >= 0
    s = {k: [] for k in ("stable_fraction", "diverged_fraction", "lane_exceed_prob", "sdlp_p95",
                         "sdlp_runs")}
    for v in range(written.shape[0]):
        w = written[v]
        lin = d["lin_max_real"][v][w]
        s["stable_fraction"].append(np.mean(lin < 0) if lin.size else np.nan)
        div = d["diverged"][v][w]
        s["diverged_fraction"].append(np.mean(div) if div.size else np.nan)
        left = div | (d["lane_exceed_frac"][v][w] > 0)
        s["lane_exceed_prob"].append(np.mean(left) if left.size else np.nan)
        ok = w & ~d["diverged"][v]
        s["sdlp_p95"].append(np.percentile(d["sdlp"][v][ok], 95) if ok.any() else np.nan)
        s["sdlp_runs"].append(int(ok.sum()))
    return {k: np.array(x) for k, x in s.items()}


def axis_title(d, k):
    u = d["axis_units"][k]
    return d["axes"][k] + (f" ({u})" if u and u != "1" else "")


def cell_label(value, low=None, high=None):
    """value with the decimals its interval resolves (3 significant digits without one); a
    value that is not exactly 0 or 1 is never printed as one."""
    if not np.isfinite(value):
        return ""
    if low is not None and high is not None and np.isfinite(low) and high > low:
        decimals = min(4, max(0, math.ceil(-math.log10((high - low) / 2))))
        text = f"{value:.{decimals}f}"
        while decimals < 4 and float(text) != value and float(text) in (0.0, 1.0):
            decimals += 1
            text = f"{value:.{decimals}f}"
        return text
    return f"{value:.3g}"


def plot_map(d, values, low, high, title, cbar, path, cmap, vmin=None, vmax=None, log=False,
             runs=None, total=None):
    """log: a logarithmic colour scale (SDLP spans decades between stable and unstable cars).
    runs: the number of runs each value rests on, out of total; cells below MIN_SDLP_RUNS are
    hatched, and those resting on fewer than half their runs (survivors) show n."""
    axes = d["axes"]
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    norm = None
    if log and finite.size and finite.min() > 0 and finite.max() > 3 * finite.min():
        norm = matplotlib.colors.LogNorm(vmin=finite.min(), vmax=finite.max())
        vmin = vmax = None
    few = np.zeros(values.size, bool) if runs is None else np.asarray(runs) < MIN_SDLP_RUNS
    survivors = few.copy()
    if runs is not None and total is not None:
        survivors |= 2 * np.asarray(runs) < np.asarray(total)

    def label(i):
        text = cell_label(values[i], None if low is None else low[i],
                          None if high is None else high[i])
        if runs is not None and runs[i] == 0:
            return "all diverged\n(censored)"
        return text + (f"\nn={int(runs[i])}" if survivors[i] else "")

    if len(axes) >= 2 and d["combine"] == "factorial":
        xs = np.unique(d["axis_values"][1])
        ys = np.unique(d["axis_values"][0])
        rest = [np.unique(a) for a in d["axis_values"][2:]]
        combos = list(itertools.product(*rest)) if rest else [()]
        combos = combos[:12]
        ncol = min(3, len(combos))
        nrow = (len(combos) + ncol - 1) // ncol
        fig, axs = plt.subplots(nrow, ncol, figsize=(5.6 * ncol, 4.4 * nrow), squeeze=False)
        for ax, combo in zip(axs.flat, combos):
            grid = np.full((ys.size, xs.size), np.nan)
            for i in range(values.size):
                if any(d["axis_values"][2 + k][i] != c for k, c in enumerate(combo)):
                    continue
                yi = np.searchsorted(ys, d["axis_values"][0][i])
                xi = np.searchsorted(xs, d["axis_values"][1][i])
                grid[yi, xi] = values[i]
                ax.text(xi, yi, label(i), ha="center", va="center", fontsize=7, color="black",
                        bbox=dict(boxstyle="round,pad=0.1", fc="white", alpha=0.6, lw=0))
                if few[i]:
                    ax.add_patch(plt.Rectangle((xi - 0.5, yi - 0.5), 1, 1, fill=False,
                                               hatch="///", edgecolor="black", lw=0))
            im = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax,
                           norm=norm)
            ax.set_xticks(range(xs.size), [f"{x:.4g}" for x in xs], rotation=45, fontsize=7)
            ax.set_yticks(range(ys.size), [f"{y:.4g}" for y in ys], fontsize=7)
            ax.set_xlabel(axis_title(d, 1))
            ax.set_ylabel(axis_title(d, 0))
            sub = ", ".join(f"{axes[2 + k]}={c:.4g}" for k, c in enumerate(combo))
            note = (f"\nn: non-diverged runs where < half; hatched: n < {MIN_SDLP_RUNS}"
                    if survivors.any() else "")
            ax.set_title(title + (f"\n{sub}" if sub else "") + note, fontsize=9)
            fig.colorbar(im, ax=ax, label=cbar)
        for ax in list(axs.flat)[len(combos):]:
            ax.axis("off")
    else:  # one axis, zipped axes, or a one-variant file: values along the variants
        fig, ax = plt.subplots(figsize=(7, 4.2))
        x = d["axis_values"][0] if axes else np.arange(values.size)
        ax.plot(x, values, "o-", color="tab:blue")
        if low is not None and high is not None:
            ax.fill_between(x, low, high, alpha=0.25, color="tab:blue", label="95 % interval")
            if values.size == 1:
                ax.errorbar(x, values, yerr=[values - low, high - values], fmt="none",
                            color="tab:blue", capsize=6)
            ax.legend()
        for i in range(values.size):
            ax.annotate(label(i), (x[i], values[i]), textcoords="offset points", xytext=(4, 6),
                        fontsize=7, color="red" if survivors[i] else "black")
        if survivors.any():
            ax.set_title(title + f"\nred: n non-diverged runs < half the runs or < {MIN_SDLP_RUNS}",
                         fontsize=10)
        else:
            ax.set_title(title)
        if norm is not None:
            ax.set_yscale("log")
        if axes:
            ax.set_xlabel(axis_title(d, 0))
        else:
            ax.set_xticks(x, list(d["labels"]), fontsize=8)
            ax.set_xlabel("variant")
        ax.set_ylabel(cbar)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def histogram_cells(d, key):
    """Boolean mask of the cells a histogram of key counts: written, finite and, for SDLP,
    not diverged."""
    ok = np.isfinite(d[key]) & (d["samples"] >= 0)
    if key == "sdlp":
        ok &= ~d["diverged"]
    return ok


def histogram_bins(d, key):
    """Bin edges spanning every counted value (log-spaced for SDLP when all are > 0)."""
    values = d[key][histogram_cells(d, key)]
    if values.size == 0:
        return np.linspace(0.0, 1.0, 31), False
    lo, hi = float(values.min()), float(values.max())
    log = key == "sdlp" and lo > 0
    if hi <= lo:  # one value: a range around it
        lo, hi = (lo / 2, lo * 2) if log else (lo - 0.5, hi + 0.5)
    if log:
        return np.geomspace(lo, hi, 31), True
    return np.linspace(lo, hi, 31), False


def log_ticks(ax, lo, hi):
    """Enough labelled ticks on a log axis: 1-2-5 per decade, every integer multiple when the
    range spans less than a decade."""
    subs = (1.0, 2.0, 5.0) if hi / lo >= 10 else tuple(float(k) for k in range(1, 10))
    ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=subs))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def plot_histograms(d, key, xlabel, path, marker=None):
    """Returns the bin edges used (the same for every panel)."""
    V = d["sdlp"].shape[0]
    pick = np.unique(np.linspace(0, V - 1, min(V, MAX_HIST_PANELS)).round().astype(int))
    ncol = int(np.ceil(np.sqrt(pick.size)))
    nrow = int(np.ceil(pick.size / ncol))
    fig, axs = plt.subplots(nrow, ncol, figsize=(max(4.8, 2.8 * ncol), max(3.6, 2.2 * nrow)),
                            squeeze=False)
    bins, log = histogram_bins(d, key)
    cells = histogram_cells(d, key)
    for ax, v in zip(axs.flat, pick):
        ax.hist(d[key][v][cells[v]], bins=bins,
                color="tab:blue" if key == "sdlp" else "tab:green")
        if log:
            ax.set_xscale("log")
            log_ticks(ax, bins[0], bins[-1])
        ax.set_xlim(bins[0], bins[-1])
        if marker is not None and bins[0] <= marker <= bins[-1]:
            ax.axvline(marker, color="red", lw=1)
        if not cells[v].any():
            ax.text(0.5, 0.5, "no values" if key != "sdlp" else "no non-diverged run",
                    transform=ax.transAxes, ha="center", va="center", fontsize=7)
        ndiv = int(d["diverged"][v].sum())
        ax.set_title(d["labels"][v] + (f"\n{ndiv} diverged" if ndiv else ""), fontsize=6)
        ax.tick_params(labelsize=6)
        plt.setp(ax.get_xticklabels(), rotation=45)
    for ax in list(axs.flat)[pick.size:]:
        ax.axis("off")
    fig.supxlabel(xlabel, fontsize=9)
    fig.supylabel("drivers x replicates", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return bins


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("results", help="drivepop sweep or simulate results file (HDF5)")
    p.add_argument("--outdir", default="maps", help="directory for the PNG files (created)")
    p.add_argument("--ranges-json", help="also write each histogram's [low, high] range here")
    args = p.parse_args()
    d = read(args.results)
    os.makedirs(args.outdir, exist_ok=True)
    if not d["complete"]:
        print(f"warning: {args.results} is incomplete (interrupted sweep): plotting the cells "
              "written so far", file=sys.stderr)
    s = d["summary"] if d["summary"] is not None else summary_from_cells(d)
    if "sdlp_runs" not in s:  # a simulate file's summary-less runs, or an older writer
        s["sdlp_runs"] = summary_from_cells(d)["sdlp_runs"]
    tag = f" (adaptation: {d['adaptation']})"
    out = []

    def map_of(name, title, cbar, cmap, vmin=None, vmax=None, log=False, runs=None, total=None):
        path = os.path.join(args.outdir, name + ".png")
        plot_map(d, s[name], s.get(name + "_ci_low"), s.get(name + "_ci_high"), title + tag,
                 cbar, path, cmap, vmin, vmax, log=log, runs=runs, total=total)
        out.append(path)

    map_of("stable_fraction", "Stable fraction of drivers", "stable fraction", "RdYlGn", 0, 1)
    map_of("diverged_fraction", "Fraction of runs that diverged", "diverged fraction", "Reds",
           0, 1)
    map_of("lane_exceed_prob", "Probability of leaving the lane", "lane exceedance probability",
           "Oranges", 0, 1)
    total = s["runs"] if "runs" in s else np.full(d["sdlp"].shape[0], d["sdlp"].shape[1])
    map_of("sdlp_p95", "SDLP 95th percentile (non-diverged runs)", "SDLP p95 (ft)", "viridis",
           log=True, runs=s["sdlp_runs"], total=total)
    ranges = {}
    for key, xlabel, marker in (
            ("sdlp", "SDLP (ft), non-diverged runs", None),
            ("lin_max_real", "max Re(lambda) of the linear loop (1/s); < 0: stable", 0.0)):
        path = os.path.join(args.outdir, f"histograms_{key}.png")
        bins = plot_histograms(d, key, xlabel, path, marker=marker)
        ranges[key] = [float(bins[0]), float(bins[-1])]
        out.append(path)
    if args.ranges_json:
        with open(args.ranges_json, "w") as f:
            json.dump(ranges, f)
    for o in out:
        print(o)


if __name__ == "__main__":
    main()
