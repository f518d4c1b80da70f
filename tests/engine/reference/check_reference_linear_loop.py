#!/usr/bin/env python3
"""Recomputes every row of tests/engine/reference_linear_loop.csv with reference_model.py (an
independent NumPy/SciPy model of the linear loop, docs/model.md) and fails when any stored
value (ms_lat, ms_yaw, ms_delta_l, max_real_eig) differs from the recomputation by more than the
rounding of its six printed digits (relative 1e-5), or when a row's emptiness (no stationary
state: unstable loop) differs. Usage: check_reference_linear_loop.py CSV [--write OUT]
(--write: also write the regenerated file, as ../shared/data/make_reference_linear_loop.py)."""
import csv
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reference_model as rm  # noqa: E402


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    src = argv[1]
    with open(src) as f:
        head = [line for line in f if line.startswith("#")]
        f.seek(0)
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    if not rows:
        print(f"{src}: no rows")
        return 1
    out, worst, bad = [], 0.0, []
    for i, r in enumerate(rows, 1):
        x = {k: float(v) for k, v in r.items() if v != ""}
        veh = rm.vehicle_tf(speed=x["speed_ft_per_s"], gain_scale=x["gain_scale"], a=x["a"],
                            b=x["b"], c=x["c"], k1=x["k1"])
        eig = float(np.max(rm.linear_eigs(x["k_y"], x["k_psi"], x["tau"], veh).real))
        m = rm.stationary_ms(ky=x["k_y"], kpsi=x["k_psi"], tau=x["tau"], veh=veh,
                             ms_dh=x["ms_delta_h"], ms_gust=x["gust_ms_deg2"],
                             wg=x["gust_corner_rad_per_s"], ms_ym=x["ms_y_m"],
                             wm=x["y_m_corner_rad_per_s"])
        new = dict(r)
        new["max_real_eig"] = f"{eig:.6g}"
        d = abs(eig / float(r["max_real_eig"]) - 1)
        worst = max(worst, d)
        if d > 1e-5:
            bad.append(f"row {i} max_real_eig {r['max_real_eig']} vs {eig:.6g}")
        for k, name in (("ms_lat", "y"), ("ms_yaw", "psi"), ("ms_delta_l", "delta_l")):
            new[k] = "" if m is None else f"{m[name]:.6g}"
            if (m is None) != (r[k] == ""):
                bad.append(f"row {i} {k}: stored '{r[k]}', recomputed '{new[k]}'")
            elif m is not None:
                d = abs(m[name] / float(r[k]) - 1)
                worst = max(worst, d)
                if d > 1e-5:
                    bad.append(f"row {i} {k} {r[k]} vs {m[name]:.6g}")
        out.append(new)
    if "--write" in argv:
        dst = argv[argv.index("--write") + 1]
        with open(dst, "w", newline="") as f:
            f.writelines(head)
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()), lineterminator="\n")
            w.writeheader()
            w.writerows(out)
    print(f"{len(rows)} rows; largest relative difference from the stored values: {worst:.2e}")
    for b in bad:
        print("MISMATCH", b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
