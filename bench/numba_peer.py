#!/usr/bin/python3
"""A Numba peer of drivepop's closed loop: the NumPy peer's model, compiled, prange over drivers.

The same model, drivers, discretisation and noise as bench/numpy_peer.py (whose closed_loop,
dominant_factor and drivers_table4 it imports: the thesis vehicle, lag, make-work, drift, the
default band-pass gust at the steering or with --former-default the first-order gust, the
steering low-pass; exact zero-order hold; the engine's five normals a step from per-source
dominant factors; eq. 5's gates; the same measures: mean squares, SDLP, max |y|, lane
exceedance, steering reversals, divergence). Each driver's loop runs on its own in a
numba.prange over drivers (every core; NUMBA_NUM_THREADS to change), with Numba's per-thread
normal generator. The JIT compilation is done by a small warm-up call before the clock starts.
It prints driver-steps per second; bench/compare_numpy.sh runs it next to `drivepop bench`.
"""
import argparse
import time

import numba
import numpy as np
from numba import njit, prange

from numpy_peer import FORMER_DEFAULT, closed_loop, dominant_factor, drivers_table4


@njit(parallel=True, fastmath=False)
def simulate(Ad, bd, F, c_lat, c_yaw, x0, scale, k_y, k_psi, y0, psi0, idx, total, k_window,
             dt, bound, margin, gap, beta, seed):
    n, N = x0.shape
    idl, imw, iym, ilp = idx[0], idx[1], idx[2], idx[3]
    sums = np.zeros((8, N))  # steer, lp, hp, dl, dh, y2, psi2, y
    max_abs = np.zeros(N)
    out_lane = np.zeros(N)
    reversals = np.zeros(N)
    diverged_at = np.full(N, np.nan)
    np.random.seed(seed)
    for d in prange(N):
        x = x0[:, d].copy()
        xn = np.zeros(n)
        w = np.zeros(5)
        lo = hi = ext = direction = 0.0
        for k in range(total):
            y = 0.0
            psi = 0.0
            for i in range(n):
                y += c_lat[i] * x[i]
                psi += c_yaw[i] * x[i]
            if not (np.isfinite(y) and np.isfinite(psi) and abs(y) <= bound):
                diverged_at[d] = k * dt
                break
            e = y - x[iym]
            u = 0.0 if (e < y0[d] and -e < y0[d]) else -k_y[d] * e
            if not (psi < psi0[d] and -psi < psi0[d]):
                u -= k_psi[d] * psi
            if k >= k_window:
                dl = x[idl]
                dh = beta * x[imw + 1]
                st = dl + dh
                lp = x[ilp]
                hp = st - lp
                sums[0, d] += st * st
                sums[1, d] += lp * lp
                sums[2, d] += hp * hp
                sums[3, d] += dl * dl
                sums[4, d] += dh * dh
                sums[5, d] += y * y
                sums[6, d] += psi * psi
                sums[7, d] += y
                ay = abs(y)
                if ay > max_abs[d]:
                    max_abs[d] = ay
                if ay > margin:
                    out_lane[d] += 1.0
                if k == k_window:
                    lo = hi = st
                    ext = 0.0
                    direction = 0.0
                elif direction == 0.0:
                    lo = min(lo, st)
                    hi = max(hi, st)
                    if st - lo >= gap:
                        ext, direction = st, 1.0
                    elif hi - st >= gap:
                        ext, direction = st, -1.0
                elif direction > 0.0:
                    if st > ext:
                        ext = st
                    elif ext - st >= gap:
                        ext, direction = st, -1.0
                        reversals[d] += 1.0
                else:
                    if st < ext:
                        ext = st
                    elif st - ext >= gap:
                        ext, direction = st, 1.0
                        reversals[d] += 1.0
            for j in range(5):
                w[j] = scale[j, d] * np.random.standard_normal()
            for i in range(n):
                acc = bd[i] * u
                for j in range(n):
                    acc += Ad[i, j] * x[j]
                for j in range(5):
                    acc += F[i, j] * w[j]
                xn[i] = acc
            x[:] = xn
    return sums, max_abs, out_lane, reversals, diverged_at


def run(N, duration, warmup, dt, seed, bound=100.0, margin=3.0, gap=0.5, former_default=False):
    L = closed_loop(dt, **(FORMER_DEFAULT if former_default else {}))
    D = drivers_table4()
    D = D[np.arange(N) % len(D)]
    k_y, k_psi, y0, psi0, ms_dh, ms_ym = (np.ascontiguousarray(c) for c in D.T)
    n = L["n"]
    F = np.ascontiguousarray(np.hstack([dominant_factor(U, k)
                                        for U, k in zip(L["units"], (2, 1, 2))]))
    scale = np.vstack([np.sqrt(ms_dh), np.sqrt(ms_dh), np.sqrt(ms_ym),
                       np.full(N, np.sqrt(L["gust_ms"])), np.full(N, np.sqrt(L["gust_ms"]))])
    rng = np.random.default_rng(seed)
    X = np.zeros((n, N))
    imw, iym = L["imw"], L["iym"]
    X[imw] = np.sqrt(ms_dh) / (L["beta"] * np.sqrt(L["w0sq"])) * rng.standard_normal(N)
    X[imw + 1] = np.sqrt(ms_dh) / L["beta"] * rng.standard_normal(N)
    X[iym] = np.sqrt(ms_ym) * rng.standard_normal(N)
    for i, sd in zip(L["gust_states"], L["gust_init"]):
        X[i] = np.sqrt(L["gust_ms"]) * sd * rng.standard_normal(N)
    idx = np.array([L["idl"], imw, iym, L["ilp"]], dtype=np.int64)
    total = int(round((warmup + duration) / dt))
    k_window = int(round(warmup / dt))
    sums, max_abs, out_lane, rev, div = simulate(
        np.ascontiguousarray(L["Ad"]), np.ascontiguousarray(L["Bd"]), F, L["c_lat"], L["c_yaw"],
        X, scale, k_y, k_psi, y0, psi0, idx, total, k_window, dt, bound, margin, gap, L["beta"],
        seed)
    cnt = float(total - k_window)
    res = {k: sums[i] / cnt for i, k in enumerate(("steer", "lp", "hp", "dl", "dh", "y2", "psi2",
                                                   "y"))}
    res["sdlp"] = np.sqrt(np.maximum(0.0, res["y2"] - res["y"] ** 2))
    res["diverged"] = np.isfinite(div)
    for k in ("sdlp", "dl", "y2"):
        res[k][res["diverged"]] = np.nan
    return total, res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drivers", type=int, default=2000)
    ap.add_argument("--duration", type=float, default=60.0, help="simulated s per run (10 s warm-up)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--former-default", action="store_true",
                    help="gain_scale 9.0e-4 and the first-order gust 2.59 deg^2 at 30 rad/s")
    a = ap.parse_args()
    warmup = 10.0
    run(2, 0.02, 0.01, 0.01, a.seed, former_default=a.former_default)  # JIT compilation
    t0, c0 = time.perf_counter(), time.process_time()
    total, res = run(a.drivers, a.duration - warmup, warmup, 0.01, a.seed,
                     former_default=a.former_default)
    t, cpu = time.perf_counter() - t0, time.process_time() - c0
    steps = total * a.drivers
    print(f"numba peer: {steps} driver-steps in {t:.3f} s = {steps / t:.3e} driver-steps/s "
          f"(cpu {cpu:.3f} s; numba {numba.__version__}, {a.drivers} drivers, prange on "
          f"{numba.get_num_threads()} threads; {int(res['diverged'].sum())} diverged; mean SDLP "
          f"{np.nanmean(res['sdlp']):.3f} ft, mean MS delta_L {np.nanmean(res['dl']):.4f} deg^2, "
          f"MS y {np.nanmean(res['y2']):.4f} ft^2)")


if __name__ == "__main__":
    main()
