"""Checks examples/read_results.m without MATLAB (Octave has no h5read): every dataset and
attribute it reads with h5read/h5readatt exists in a real results file (h5dump), and its
column-major reshape of a factorial grid gives the same map as the row-major layout says.

    check_matlab_snippet.py read_results.m results.h5
"""

import re
import subprocess
import sys

import h5py
import numpy as np


def h5dump(args, results):
    r = subprocess.run(["h5dump"] + args + [results], capture_output=True, text=True)
    if r.returncode != 0 or "h5dump error" in r.stdout + r.stderr:
        sys.exit(f"h5dump {' '.join(args)} {results} failed:\n{r.stdout}{r.stderr}")
    return r.stdout


def main():
    snippet, results = sys.argv[1], sys.argv[2]
    text = open(snippet).read()
    datasets = re.findall(r"h5read\(f, '([^']+)'\)", text)
    attributes = re.findall(r"h5readatt\(f, '([^']+)', '([^']+)'\)", text)
    with h5py.File(results, "r") as f:
        axes = str(f["summary"].attrs["grid_axes"]).split(",")
        shape = [int(x) for x in f["summary"].attrs["grid_shape"]]
        stable = f["summary/stable_fraction"][...]
        values = [f["summary"][a][...] for a in axes]
    datasets += ["/summary/" + a for a in axes]  # the h5read(f, ['/summary/' axes{k}]) calls
    if len(datasets) < 6 or len(attributes) < 3:
        sys.exit(f"{snippet}: found only {datasets} and {attributes}")
    for d in datasets:
        h5dump(["-H", "-d", d], results)
    for obj, name in attributes:
        h5dump(["-a", (obj.rstrip("/") + "/" + name)], results)
    # MATLAB's view of the V vector, reshape(stable, fliplr(shape)) in column-major order, then
    # permute(..., k:-1:1), against the row-major grid of docs/guide/results-format.md.
    matlab = np.reshape(stable, shape[::-1], order="F").transpose(range(len(shape))[::-1])
    grid = stable.reshape(shape)
    if not np.array_equal(matlab, grid):
        sys.exit("the snippet's reshape does not give the row-major grid")
    for k, a in enumerate(axes):  # unique(..., 'stable') is the grid's axis k
        first = list(dict.fromkeys(values[k].tolist()))
        idx = np.unravel_index(np.arange(stable.size), shape)[k]
        if not np.array_equal(np.array(first)[idx], values[k]):
            sys.exit(f"axis {a}: first-appearance order is not the grid order")
    print(f"{len(datasets)} datasets, {len(attributes)} attributes found; grid {shape} ok")


if __name__ == "__main__":
    main()
