"""Checks the maps of examples/plot_stability_maps.py: every PNG exists, decodes, has the size of
a real figure and is not blank (many distinct colours, the heatmap's colours spread), and the
results file it came from is complete with a finite summary.

    check_pngs.py results.h5 maps_dir
"""

import os
import sys

import h5py
import matplotlib.image as mpimg
import numpy as np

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
        path = os.path.join(maps, name)
        if not os.path.isfile(path):
            sys.exit(f"{path}: missing")
        img = mpimg.imread(path)  # float RGBA in [0, 1]
        h, w = img.shape[:2]
        if h < 300 or w < 400:
            sys.exit(f"{path}: {w}x{h} pixels, too small for a figure")
        rgb = (img[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
        colours = np.unique(rgb, axis=0).shape[0]
        ink = np.mean(np.any(rgb < 250, axis=1))  # fraction of non-white pixels
        if colours < 20 or ink < 0.02:
            sys.exit(f"{path}: looks blank ({colours} colours, {ink:.1%} non-white pixels)")
        print(f"{name}: {w}x{h}, {colours} colours, {ink:.1%} ink")
    print(f"{variants} variants")


if __name__ == "__main__":
    main()
