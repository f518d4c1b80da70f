#!/usr/bin/python3
"""An honest NumPy peer of drivepop's closed loop, vectorised across drivers.

The same model as the engine (engine/src/closed_loop.cpp): thesis (Carson 1975) vehicle at its
calibrated defaults, driver lag, make-work band-pass, reference drift, the default band-pass
noise gust at the steering (0.339 deg^2 at 1 rad/s, docs/science/calibration.md section 5; with
--former-default the former default's first-order gust 2.59 deg^2 at 30 rad/s and gain_scale
9.0e-4), steering low-pass; exact zero-order-hold discretisation (scipy.linalg.expm) and the
exact discrete noise covariance (Van Loan); eq. 5's gates; every measure of RunMeasures (mean
squares, SDLP, max |y|, lane exceedance, steering reversals, divergence), but not the field's
later measures (TLC, filtered SRR, lane departures). Table 4 drivers, cycled.
It prints driver-steps per second; bench/compare_numpy.sh runs it next to `drivepop bench`.
"""
import argparse
import csv
import os
import time

import numpy as np
from scipy.linalg import expm


def drivers_table4():
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "data", "carson1975", "carson1975_table4_phase2_parameters.csv")
    rows = []
    with open(path) as f:
        for line in csv.DictReader(l for l in f if not l.startswith("#")):
            rows.append([float(line[k]) for k in ("k_y", "k_psi", "y0", "psi0", "ms_delta_h", "ms_y_m")])
    return np.array(rows)


def closed_loop(dt, tau=0.5, speed=80.67, gain_scale=7.26e-4, a=10.5, b=1.6, c=7.0, k1=1.17,
                mw_low=1.0, mw_high=2.5, drift_corner=0.1, gust_ms=0.339, gust_corner=1.0,
                band_pass=True, damping=0.7071067811865476):
    K = 3.92 * speed * gain_scale
    nv = 4
    n = nv + 6 + (1 if band_pass else 0)
    idl, imw, iym, ig, ilp = nv, nv + 1, nv + 3, nv + 4, nv + 5
    ig2 = n - 1  # band-pass: the gust's second state, after the low-pass (as the engine)
    A = np.zeros((n, n))
    A[0, 1] = A[1, 2] = A[2, 3] = 1.0
    A[3, 2], A[3, 3] = -c, -b
    Bv = np.zeros(nv)
    Bv[3] = 1.0
    c_lat = np.zeros(n)
    c_lat[:nv] = [K * a, K, 0, 0]
    c_yaw = np.zeros(n)
    c_yaw[:nv] = [0, k1 * K * a, k1 * K, 0]
    beta = mw_high - mw_low
    w0sq = mw_low * mw_high
    c_steer = np.zeros(n)
    c_steer[idl] = 1.0
    c_steer[imw + 1] = beta
    # Unit-variance gust filters. First order: g' = -w g + xi, density 2w. Band-pass
    # 2 zeta w s / (s^2 + 2 zeta w s + w^2): p' = q, q' = -w^2 p - 2 zeta w q + xi, n = 2 zeta w q;
    # with density S var(q) = S / (4 zeta w), var(p) = S / (4 zeta w^3), var(n) = zeta w S: S =
    # 1 / (zeta w).
    c_gust = np.zeros(n)
    if band_pass:
        c_gust[ig2] = 2.0 * damping * gust_corner
        gust_state, gust_density = ig2, 1.0 / (damping * gust_corner)
        gust_init = np.sqrt([gust_density / (4 * damping * gust_corner ** 3),
                             gust_density / (4 * damping * gust_corner)])
    else:
        c_gust[ig] = 1.0
        gust_state, gust_density, gust_init = ig, 2.0 * gust_corner, np.array([1.0])
    A[:nv, :] += np.outer(Bv, c_steer + c_gust)
    Bu = np.zeros((n, 1))
    A[idl, idl] = -1.0 / tau
    Bu[idl, 0] = 1.0 / tau
    A[imw, imw + 1] = 1.0
    A[imw + 1, imw] = -w0sq
    A[imw + 1, imw + 1] = -beta
    A[iym, iym] = -drift_corner
    if band_pass:
        A[ig, ig2] = 1.0
        A[ig2, ig] = -gust_corner ** 2
        A[ig2, ig2] = -2.0 * damping * gust_corner
    else:
        A[ig, ig] = -gust_corner
    A[ilp, :] += c_steer
    A[ilp, ilp] -= 1.0
    # Exact discretisation: [[A, Bu], [0, 0]] for the held input.
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n:] = Bu
    E = expm(M * dt)
    Ad, Bd = E[:n, :n], E[:n, n]
    # Unit-density noise covariances per source, Van Loan.
    def van_loan(Q):
        V = np.zeros((2 * n, 2 * n))
        V[:n, :n] = -A
        V[:n, n:] = Q
        V[n:, n:] = A.T
        G = expm(V * dt)
        return G[n:, n:].T @ G[:n, n:]
    units = []
    for i, dens in ((imw + 1, 2.0 / beta), (iym, 2.0 * drift_corner), (gust_state, gust_density)):
        Q = np.zeros((n, n))
        Q[i, i] = dens
        Qd = van_loan(Q)
        units.append(0.5 * (Qd + Qd.T))
    # Stationary initial draw of the filters (unit make-work covariance: diag(1/(beta^2 w0^2), 1/beta^2)).
    gust_states = [ig, ig2] if band_pass else [ig]
    return dict(n=n, Ad=Ad, Bd=Bd, units=units, c_lat=c_lat, c_yaw=c_yaw, idl=idl, imw=imw,
                iym=iym, ig=ig, ilp=ilp, beta=beta, w0sq=w0sq, gust_ms=gust_ms,
                gust_states=gust_states, gust_init=gust_init)


def dominant_factor(Q, keep):
    w, V = np.linalg.eigh(Q)  # ascending
    return V[:, ::-1][:, :keep] * np.sqrt(np.clip(w[::-1][:keep], 0, None))


FORMER_DEFAULT = dict(gain_scale=9.0e-4, gust_ms=2.59, gust_corner=30.0, band_pass=False)


def run(N, duration, warmup, dt, seed, bound=100.0, margin=3.0, gap=0.5, former_default=False):
    L = closed_loop(dt, **(FORMER_DEFAULT if former_default else {}))
    D = drivers_table4()
    D = D[np.arange(N) % len(D)]
    k_y, k_psi, y0, psi0, ms_dh, ms_ym = D.T
    n = L["n"]
    # The engine's noise: per-source unit covariances truncated to their dominant eigenvectors
    # (make-work 2, drift 1, gust 2), five normals a step, scaled per driver.
    F = np.hstack([dominant_factor(U, k) for U, k in zip(L["units"], (2, 1, 2))])
    scale = np.vstack([np.sqrt(ms_dh), np.sqrt(ms_dh), np.sqrt(ms_ym),
                       np.full(N, np.sqrt(L["gust_ms"])), np.full(N, np.sqrt(L["gust_ms"]))])
    rng = np.random.default_rng(seed)
    X = np.zeros((n, N))
    imw, iym, ig = L["imw"], L["iym"], L["ig"]
    X[imw] = np.sqrt(ms_dh) / (L["beta"] * np.sqrt(L["w0sq"])) * rng.standard_normal(N)
    X[imw + 1] = np.sqrt(ms_dh) / L["beta"] * rng.standard_normal(N)
    X[iym] = np.sqrt(ms_ym) * rng.standard_normal(N)
    for i, sd in zip(L["gust_states"], L["gust_init"]):
        X[i] = np.sqrt(L["gust_ms"]) * sd * rng.standard_normal(N)
    Ad, bd = L["Ad"], L["Bd"]
    c_lat, c_yaw = L["c_lat"], L["c_yaw"]
    total = int(round((warmup + duration) / dt))
    k_window = int(round(warmup / dt))
    acc = {k: np.zeros(N) for k in ("steer", "lp", "hp", "dl", "dh", "y2", "psi2", "y")}
    max_abs = np.zeros(N)
    out_lane = np.zeros(N)
    alive = np.ones(N, bool)
    diverged_at = np.full(N, np.nan)
    lo = hi = ext = direction = None
    count = np.zeros(N)
    samples = 0
    for k in range(total):
        y = c_lat @ X
        psi = c_yaw @ X
        bad = alive & ~(np.isfinite(y) & np.isfinite(psi) & (np.abs(y) <= bound))
        if bad.any():
            diverged_at[bad] = k * dt
            alive &= ~bad
            X[:, bad] = 0.0
            y[bad] = 0.0
            psi[bad] = 0.0
        e = y - X[iym]
        u = np.where((e < y0) & (-e < y0), 0.0, -k_y * e)
        u = np.where((psi < psi0) & (-psi < psi0), u, u - k_psi * psi)
        if k >= k_window:
            dl = X[L["idl"]]
            dh = L["beta"] * X[imw + 1]
            st = dl + dh
            lp = X[L["ilp"]]
            hp = st - lp
            acc["steer"] += st * st
            acc["lp"] += lp * lp
            acc["hp"] += hp * hp
            acc["dl"] += dl * dl
            acc["dh"] += dh * dh
            acc["y2"] += y * y
            acc["psi2"] += psi * psi
            acc["y"] += y
            ay = np.abs(y)
            np.maximum(max_abs, ay, out=max_abs)
            out_lane += ay > margin
            if k == k_window:
                lo, hi, ext, direction = st.copy(), st.copy(), np.zeros(N), np.zeros(N)
            else:
                z, p, m = direction == 0, direction > 0, direction < 0
                lo = np.where(z, np.minimum(lo, st), lo)
                hi = np.where(z, np.maximum(hi, st), hi)
                zu = z & (st - lo >= gap)
                zd = z & ~zu & (hi - st >= gap)
                pe = p & (st > ext)
                pr = p & ~pe & (ext - st >= gap)
                ne = m & (st < ext)
                nr = m & ~ne & (st - ext >= gap)
                ext = np.where(zu | zd | pe | pr | ne | nr, st, ext)
                count += pr | nr
                direction = np.where(zu | nr, 1.0, np.where(zd | pr, -1.0, direction))
            samples += 1
        W = Ad @ X
        W += np.outer(bd, u)
        W += F @ (scale * rng.standard_normal((5, N)))
        X = W
    cnt = float(samples)
    res = {k: v / cnt for k, v in acc.items()}
    res["sdlp"] = np.sqrt(np.maximum(0.0, res["y2"] - res["y"] ** 2))
    res["max_abs_lat"] = max_abs
    res["lane_exceed_frac"] = out_lane / cnt
    res["srr"] = count / (cnt * dt / 60.0)
    res["diverged"] = ~alive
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
    t0, c0 = time.perf_counter(), time.process_time()
    total, res = run(a.drivers, a.duration - warmup, warmup, 0.01, a.seed,
                     former_default=a.former_default)
    t, cpu = time.perf_counter() - t0, time.process_time() - c0
    steps = total * a.drivers
    print(f"numpy peer: {steps} driver-steps in {t:.3f} s = {steps / t:.3e} driver-steps/s "
          f"(cpu {cpu:.3f} s; numpy {np.__version__}, {a.drivers} drivers vectorised, one process; "
          f"{int(res['diverged'].sum())} diverged; mean SDLP {np.nanmean(res['sdlp']):.3f} ft, "
          f"mean MS delta_L {np.nanmean(res['dl']):.4f} deg^2, MS y {np.nanmean(res['y2']):.4f} ft^2)")


if __name__ == "__main__":
    main()
