"""Checks a small `drivepop sensitivity` file and the charts of examples/plot_sensitivity.py: the
file is complete with finite Shapley effects that sum to the explained variance, and there is one
PNG per output that decodes, has the size of a real figure and is not blank.

    check_sensitivity.py sensitivity.h5 plots_dir
"""
import os
import sys

import h5py
import matplotlib.image as mpimg
import numpy as np


def main():
    path, plots = sys.argv[1], sys.argv[2]
    with h5py.File(path, "r") as f:
        if f.attrs["format"] != "drivepop.sensitivity" or int(f.attrs["complete"]) != 1:
            sys.exit(f"{path}: not a complete drivepop.sensitivity file")
        shapley = f["shapley"][...]
        if not np.all(np.isfinite(shapley)):
            sys.exit(f"{path}: a Shapley effect is not finite")
        explained = f["explained_variance"][...]
        if not np.allclose(shapley.sum(axis=1), explained, rtol=1e-9, atol=0):
            sys.exit(f"{path}: Shapley effects {shapley.sum(axis=1)} do not sum to {explained}")
        outputs = [s.decode() if isinstance(s, bytes) else s for s in f["output_name"][...]]
    for name in outputs:
        png = os.path.join(plots, f"sensitivity_{name}.png")
        if not os.path.exists(png):
            sys.exit(f"{png}: missing")
        img = mpimg.imread(png)
        if img.shape[0] < 300 or img.shape[1] < 500:
            sys.exit(f"{png}: {img.shape} is too small for a chart")
        colours = len(np.unique(img.reshape(-1, img.shape[-1]).round(2), axis=0))
        if colours < 20:
            sys.exit(f"{png}: {colours} distinct colours, blank?")
    print(f"{path}: {len(outputs)} outputs, charts checked")


if __name__ == "__main__":
    main()
