"""Checks a results file of a course with cone lanes against itself, computed independently of
the program's summary: a run passed every gate exactly when it hit no cone lane side and did not
diverge, and /summary/all_gates_passed_frac is the fraction of such runs in each variant (with
its Wilson interval around it).

    check_gates.py results.h5
"""

import sys

import h5py
import numpy as np


def main():
    with h5py.File(sys.argv[1], "r") as f:
        runs, summary = f["runs"], f["summary"]
        hit = runs["cones_hit"][()]
        passed = runs["all_gates_passed"][()]
        diverged = runs["diverged"][()].astype(bool)
        frac = summary["all_gates_passed_frac"][()]
        low = summary["all_gates_passed_frac_ci_low"][()]
        high = summary["all_gates_passed_frac_ci_high"][()]
    ok = ~diverged
    if not np.array_equal(passed[ok] == 1, hit[ok] == 0):
        sys.exit("all_gates_passed disagrees with cones_hit == 0 in some run")
    mine = (ok & (passed == 1)).reshape(passed.shape[0], -1).mean(axis=1)
    if not np.allclose(mine, frac, rtol=0, atol=1e-12):
        sys.exit(f"all_gates_passed_frac {frac} differs from the runs' fraction {mine}")
    if not np.all((low <= frac) & (frac <= high)):
        sys.exit("a Wilson interval does not contain its fraction")
    print(f"{len(frac)} variants: fractions {np.round(frac, 3)} agree with the runs")


if __name__ == "__main__":
    main()
