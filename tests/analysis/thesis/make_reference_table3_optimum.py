#!/usr/bin/env python3
"""The Table-3 calibration optimum (docs/calibration.md section 2) computed independently of
drivepop: the linear loop and its stationary mean squares from tests/engine/reference/
reference_model.py (NumPy/SciPy, continuous Lyapunov), the thesis's tables from
data/carson1975/*.csv, and SciPy's optimisers.

The problem, as analysis/include/drivepop/analysis/thesis/thesis.hpp states it:
  drivers   the ten Phase-1 models: Table 2's gains k_y, k_psi, tau = 0.5 s, y0 = psi0 = 0,
            make-work MS delta_H = Table 3's high-pass column, no drift (MS y_m = 0);
  vehicle   the thesis vehicle at 55 mph (80.67 ft/s), K = 3.92 u gain_scale (eq. 27);
  gust      first-order low-pass noise added at the steering, corner w_g fixed at its upper bound
            30 rad/s (the fit drives it there), mean square = intensity * w_g;
  objective sum over the ten models of the squared log errors of MS delta_L, MS y, MS psi
            against Table 3 (30 terms);
  free      theta = (ln gain_scale, ln intensity).
It also gives the Gauss-Newton identification of theta (s^2 (J'J)^-1, s^2 = SSR / (30 - 2)) and
the corner's 95 % profile-likelihood lower bound (the smallest corner in [0.1, 30] rad/s with
30 ln(SSR(w_g) / SSR_min) <= 3.84, the two free parameters re-optimised at each corner).

Usage: make_reference_table3_optimum.py OUT.csv     write the reference file
       make_reference_table3_optimum.py --check CSV  recompute and compare with CSV (relative
                                                      1e-6: the optimisers' spread across
                                                      SciPy and LAPACK builds; the file has
                                                      12 digits)"""
import csv
import os
import sys

import numpy as np
from scipy.optimize import brentq, least_squares, minimize

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "engine", "reference"))
import reference_model as rm  # noqa: E402

DATA = os.path.join(ROOT, "data", "carson1975")
CORNER_MAX = 30.0  # rad/s, CalibrationOptions::corner_max_rad_per_s
SPEED = 80.67  # ft/s, 55 mph
TAU = 0.5  # s
HEADER = ("# The Table-3 calibration optimum, computed by SciPy (not by drivepop) by\n"
          "# tests/analysis/thesis/make_reference_table3_optimum.py; see its docstring.\n")


def table(stem):
    with open(os.path.join(DATA, stem + ".csv")) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


GAINS = [(float(r["k_y"]), float(r["k_psi"])) for r in table("carson1975_table2_gains")]
TABLE3 = [{k: float(v) for k, v in r.items()} for r in table("carson1975_table3_phase1_models")]
assert len(GAINS) == len(TABLE3) == 10


def residuals(theta, corner=CORNER_MAX):
    """Log errors model-major (delta_L, y, psi), as phase1_objective's residuals."""
    gain_scale, intensity = np.exp(theta[0]), np.exp(theta[1])
    veh = rm.vehicle_tf(speed=SPEED, gain_scale=gain_scale)
    out = []
    for (ky, kpsi), t3 in zip(GAINS, TABLE3):
        m = rm.stationary_ms(ky=ky, kpsi=kpsi, tau=TAU, veh=veh, ms_dh=t3["ms_steer_highpass"],
                             ms_gust=intensity * corner, wg=corner, ms_ym=0.0)
        if m is None:  # an unstable loop: far from any optimum
            return np.full(30, 1e3)
        out += [np.log(m["delta_l"] / t3["ms_steer_lowpass"]), np.log(m["y"] / t3["ms_lat"]),
                np.log(m["psi"] / t3["ms_yaw"])]
    return np.array(out)


def ssr(theta, corner=CORNER_MAX):
    r = residuals(theta, corner)
    return float(r @ r)


def optimum(corner=CORNER_MAX, start=None):
    """Least squares (trust-region reflective) from the best point of a coarse grid of its own
    (or from start), polished to the optimiser's limits."""
    if start is None:
        grid = [(np.log(g), np.log(i)) for g in np.geomspace(1e-4, 1e-2, 9)
                for i in np.geomspace(1e-3, 3.0, 9)]
        start = min(grid, key=lambda th: ssr(th, corner))
    fit = least_squares(residuals, start, args=(corner,), method="trf", x_scale=1.0,
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    return fit.x, float(fit.fun @ fit.fun)


def identification(theta):
    """Gauss-Newton: J by central differences in theta, cov = s^2 (J'J)^-1."""
    h = 1e-5
    J = np.column_stack([(residuals(theta + h * e) - residuals(theta - h * e)) / (2 * h)
                         for e in np.eye(2)])
    r = residuals(theta)
    s2 = float(r @ r) / (len(r) - 2)
    cov = s2 * np.linalg.inv(J.T @ J)
    se = np.sqrt(np.diag(cov))
    return se, cov[0, 1] / (se[0] * se[1])


def main(argv):
    if len(argv) != 2 and not (len(argv) == 3 and argv[1] == "--check"):
        print(__doc__)
        return 2
    theta, f = optimum()
    # A second, derivative-free optimiser from another start must land on the same point.
    nm = minimize(ssr, theta + np.array([0.3, -0.3]), method="Nelder-Mead",
                  options=dict(xatol=1e-10, fatol=1e-14, maxfev=5000))
    if np.max(np.abs(nm.x - theta)) > 1e-6:
        print(f"least squares {theta} and Nelder-Mead {nm.x} disagree")
        return 1
    # The bound is active: at a lower corner the best fit is worse.
    _, f10 = optimum(10.0, theta)
    if not f10 > f:
        print(f"corner not at its bound: SSR {f10} at 10 rad/s, {f} at {CORNER_MAX}")
        return 1
    se, corr = identification(theta)
    n = 30

    def excess(log_c):
        return n * np.log(optimum(np.exp(log_c), theta)[1] / f) - 3.84

    lower = 0.1 if excess(np.log(0.1)) <= 0 else float(
        np.exp(brentq(excess, np.log(0.1), np.log(CORNER_MAX) - 1e-9, xtol=1e-8)))
    values = {
        "gain_scale": np.exp(theta[0]),
        "gust_intensity_deg2_s_per_rad": np.exp(theta[1]),
        "gust_ms_deg2": np.exp(theta[1]) * CORNER_MAX,
        "gust_corner_rad_per_s": CORNER_MAX,
        "objective": f,
        "rms_log_error": np.sqrt(f / n),
        "rms_log_error_corner_10": np.sqrt(f10 / n),
        "se_log_gain_scale": se[0],
        "se_log_gust_intensity": se[1],
        "corr_log_gain_scale_log_gust_intensity": corr,
        "corner_lower_bound_rad_per_s": lower,
    }
    if argv[1] != "--check":
        with open(argv[1], "w", newline="") as out:
            out.write(HEADER)
            w = csv.writer(out, lineterminator="\n")
            w.writerow(["quantity", "value"])
            for k, v in values.items():
                w.writerow([k, f"{v:.12g}"])
        print(f"wrote {argv[1]}")
        return 0
    with open(argv[2]) as f_in:
        stored = {r["quantity"]: float(r["value"])
                  for r in csv.DictReader(line for line in f_in if not line.startswith("#"))}
    bad = []
    if set(stored) != set(values):
        bad.append(f"quantities {sorted(stored)} vs {sorted(values)}")
    worst = 0.0
    for k, v in values.items():
        if k not in stored:
            continue
        d = abs(v / stored[k] - 1)
        worst = max(worst, d)
        if d > 1e-6:
            bad.append(f"{k}: stored {stored[k]:.12g}, recomputed {v:.12g}")
    print(f"{len(values)} quantities; largest relative difference from the stored values: "
          f"{worst:.2e}")
    for b in bad:
        print("MISMATCH", b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
