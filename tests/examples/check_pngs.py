"""Checks the maps of examples/plot_stability_maps.py: every PNG exists, decodes, has the size of
a real figure and is not blank (many distinct colours, the heatmap's colours spread), and the
results file it came from is complete with a finite summary.

    check_pngs.py results.h5 maps_dir
"""

import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_figure import check  # noqa: E402

EXPECTED = ["stable_fraction.png", "diverged_fraction.png", "lane_exceed_prob.png",
            "sdlp_p95.png", "histograms_sdlp.png", "histograms_lin_max_real.png"]


def main():
    results, maps = sys.argv[1], sys.argv[2]
    with h5py.File(results, "r") as f:
        if int(f.attrs["complete"]) != 1:
            sys.exit(f"{results}: complete != 1")
        for k in f["summary"].keys():
            if f["summary"][k].dtype.kind not in "fiu":  # e.g. the `label` coordinate
                continue
            if not np.all(np.isfinite(f["summary"][k][...])):
                sys.exit(f"{results}: /summary/{k} has a non-finite value")
        variants = f["variants/label"].shape[0]
    for name in EXPECTED:
        print(f"{name}: {check(os.path.join(maps, name))}")
    print(f"{variants} variants")


if __name__ == "__main__":
    main()
