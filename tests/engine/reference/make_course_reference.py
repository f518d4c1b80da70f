#!/usr/bin/env python3
"""Writes tests/engine/reference/course_clothoid_reference.csv: points of single clothoids
(Euler spirals) from SciPy's Fresnel integrals, independent of drivepop (no drivepop code or
output is read). That CSV is this script's output; tests/engine/course_test.cpp compares
engine::Course::pose_at with it.

A clothoid starting at (0, 0) heading along +x with curvature k(s) = k0 + c s (c = (k1 - k0)/L,
units 1/ft and ft) has heading th(s) = k0 s + c s^2 / 2. Completing the square,
th = (c/2) (s + k0/c)^2 - k0^2/(2c), and with u = s + k0/c = sqrt(pi/|c|) t,

    x + i y = exp(-i k0^2/(2c)) sqrt(pi/c) [C(t) + i S(t)] from t_a = k0/sqrt(pi c) to
              t_b = (s + k0/c) sqrt(c/pi)                                   (c > 0),

C, S = scipy.special.fresnel (integrals of cos, sin of pi t^2 / 2). For c < 0 the mirrored
clothoid (-k0, -c) is computed and y, heading negated. Every value is also recomputed with
mpmath's Fresnel integrals at 40 digits and stored beside SciPy's (x_mpmath_ft, y_mpmath_ft);
the script fails if SciPy's differs by more than TOL_FT, or if either differs by more than
QUAD_TOL_FT from a direct adaptive quadrature of cos and sin of the heading
(scipy.integrate.quad, a check of the Fresnel formula itself). The largest difference from
mpmath is written in the CSV's header; the C++ test's tolerance is that of its own quadrature on
top of it.

Usage: /usr/bin/python3 make_course_reference.py [OUT.csv]   write (default: next to this file)
       /usr/bin/python3 make_course_reference.py --check CSV regenerate and compare, exit 1 if
                                                            any value differs beyond 1e-12 ft
"""
import csv
import io
import math
import os
import sys

import mpmath
import numpy as np
from scipy.special import fresnel

TOL_FT = 1e-11  # SciPy against mpmath, per coordinate
QUAD_TOL_FT = 1e-6  # either against scipy.integrate.quad

# (name, k0 per ft, k1 per ft, length ft): entries to curves of a road, a sharp spiral with
# several turns of heading, a spiral between two arcs of either sign, a spiral to the right.
CASES = [
    ("entry_r1000", 0.0, 1.0 / 1000.0, 300.0),
    ("entry_r500_right", 0.0, -1.0 / 500.0, 200.0),
    ("exit_r300", 1.0 / 300.0, 0.0, 150.0),
    ("arc_to_arc", 1.0 / 800.0, 1.0 / 200.0, 250.0),
    ("reversing", -1.0 / 400.0, 1.0 / 250.0, 400.0),
    ("tight_turns", 0.0, 0.05, 500.0),
    ("iso_like", 0.0, 0.0093, 25.0),
]
FRACTIONS = [0.0, 0.1, 0.25, 0.5, 0.7, 0.9, 1.0]


def clothoid_scipy(k0, c, s):
    if c < 0.0:
        x, y, h = clothoid_scipy(-k0, -c, s)
        return x, -y, -h
    scale = math.sqrt(math.pi / c)
    ta = k0 / math.sqrt(math.pi * c)
    tb = (s + k0 / c) * math.sqrt(c / math.pi)
    sa, ca = fresnel(ta)
    sb, cb = fresnel(tb)
    z = np.exp(-1j * k0 * k0 / (2.0 * c)) * scale * complex(cb - ca, sb - sa)
    return z.real, z.imag, k0 * s + 0.5 * c * s * s


def clothoid_mpmath(k0, c, s):
    mpmath.mp.dps = 40
    if c < 0.0:
        x, y = clothoid_mpmath(-k0, -c, s)
        return x, -y
    k0, c, s = mpmath.mpf(k0), mpmath.mpf(c), mpmath.mpf(s)
    scale = mpmath.sqrt(mpmath.pi / c)
    ta = k0 / mpmath.sqrt(mpmath.pi * c)
    tb = (s + k0 / c) * mpmath.sqrt(c / mpmath.pi)
    dc = mpmath.fresnelc(tb) - mpmath.fresnelc(ta)
    ds = mpmath.fresnels(tb) - mpmath.fresnels(ta)
    z = mpmath.exp(-1j * k0 * k0 / (2 * c)) * scale * mpmath.mpc(dc, ds)
    return float(z.real), float(z.imag)


def clothoid_quad(k0, c, s):
    from scipy.integrate import quad
    if s == 0.0:
        return 0.0, 0.0
    th = lambda v: k0 * v + 0.5 * c * v * v  # noqa: E731
    opts = dict(epsabs=1e-12, epsrel=1e-13, limit=500)
    return (quad(lambda v: math.cos(th(v)), 0.0, s, **opts)[0],
            quad(lambda v: math.sin(th(v)), 0.0, s, **opts)[0])


def rows():
    out, worst = [], 0.0
    for name, k0, k1, length in CASES:
        c = (k1 - k0) / length
        for f in FRACTIONS:
            s = f * length
            x, y, h = clothoid_scipy(k0, c, s) if s > 0.0 else (0.0, 0.0, 0.0)
            xm, ym = clothoid_mpmath(k0, c, s) if s > 0.0 else (0.0, 0.0)
            worst = max(worst, abs(x - xm), abs(y - ym))
            xq, yq = clothoid_quad(k0, c, s)
            if max(abs(x - xq), abs(y - yq), abs(xm - xq), abs(ym - yq)) > QUAD_TOL_FT:
                raise SystemExit(f"{name} at s = {s}: Fresnel ({x}, {y}) vs quad ({xq}, {yq})")
            out.append([name] + [repr(float(v)) for v in (k0, k1, length, s, x, y, h, xm, ym)])
    if worst > TOL_FT:
        raise SystemExit(f"SciPy and mpmath differ by {worst:.3g} ft > {TOL_FT} ft")
    return out, worst


HEADER = ["case", "curvature_start_per_ft", "curvature_end_per_ft", "length_ft", "s_ft", "x_ft",
          "y_ft", "heading_rad", "x_mpmath_ft", "y_mpmath_ft"]


def text():
    body, worst = rows()
    buf = io.StringIO()
    buf.write("# Output of tests/engine/reference/make_course_reference.py (SciPy "
              f"{__import__('scipy').__version__} Fresnel integrals; independent of drivepop).\n")
    buf.write(f"# Largest difference from mpmath at 40 digits: {worst:.3g} ft.\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HEADER)
    w.writerows(body)
    return buf.getvalue()


def check(path):
    def numbers(t):
        lines = [line for line in t.splitlines() if not line.startswith("#")]
        return list(csv.reader(lines))[1:]
    with open(path) as f:
        stored = numbers(f.read())
    fresh = numbers(text())
    if len(stored) != len(fresh):
        print(f"{path}: {len(stored)} rows, the script gives {len(fresh)}")
        return 1
    for a, b in zip(stored, fresh):
        if a[0] != b[0] or any(abs(float(p) - float(q)) > 1e-12 for p, q in zip(a[1:], b[1:])):
            print(f"{path}: row {a} differs from the regenerated {b}")
            return 1
    print(f"{path}: {len(stored)} rows agree with the regenerated values")
    return 0


def main(argv):
    if len(argv) >= 2 and argv[1] == "--check":
        return check(argv[2])
    out = argv[1] if len(argv) >= 2 else os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                      "course_clothoid_reference.csv")
    with open(out, "w") as f:
        f.write(text())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
