"""Checks that each PNG given exists, decodes, has the size of a real figure and is not blank
(many distinct colours, enough non-white pixels): the figures of examples/plot_course_bands.py
and examples/plot_curve_negotiation.py.

    check_figure.py a.png [b.png ...]
"""

import os
import sys

import matplotlib.image as mpimg
import numpy as np


def main():
    for path in sys.argv[1:]:
        if not os.path.isfile(path):
            sys.exit(f"{path}: missing")
        img = mpimg.imread(path)  # float RGBA in [0, 1]
        h, w = img.shape[:2]
        if h < 300 or w < 400:
            sys.exit(f"{path}: {w}x{h} pixels, too small for a figure")
        rgb = (img[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
        colours = np.unique(rgb, axis=0).shape[0]
        ink = np.mean(np.any(rgb < 250, axis=1))
        if colours < 20 or ink < 0.02:
            sys.exit(f"{path}: looks blank ({colours} colours, {ink:.1%} non-white pixels)")
        print(f"{path}: {w}x{h}, {colours} colours, {ink:.1%} ink")


if __name__ == "__main__":
    main()
