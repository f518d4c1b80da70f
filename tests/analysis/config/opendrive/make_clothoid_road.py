#!/usr/bin/python3
"""Writes clothoid_road.xodr: drivepop's own OpenDRIVE test road (one road, id "7", a
line, a spiral, an arc, a spiral and a line), whose <geometry> start poses x, y, hdg are
computed here from the shapes with SciPy's Fresnel integrals, independently of drivepop's own
clothoid geometry (engine::Course::pose_at integrates by Gauss-Legendre quadrature).

Run with Debian's /usr/bin/python3 (it has SciPy; a pyenv python3 first on PATH may not):
    /usr/bin/python3 tests/analysis/config/opendrive/make_clothoid_road.py
The committed clothoid_road.xodr is this script's output. opendrive_test.cpp reads it, checks
that the reader's continuity check passes (drivepop's poses agree with these), and builds the
same course from segments.

Geometry (OpenDRIVE 1.6 planView, metres and radians; curvature > 0 bends left):
  heading(u) = hdg0 + k0 u + c u^2 / 2,  c = (k1 - k0) / L  (curvature linear in u)
  line:   x = x0 + u cos hdg0,                      y = y0 + u sin hdg0
  arc:    x = x0 + (sin h(u) - sin hdg0) / k,       y = y0 - (cos h(u) - cos hdg0) / k
  spiral: completing the square, h(u) = h* + (c/2)(u + k0/c)^2, h* = hdg0 - k0^2/(2c);
          a = sqrt(pi/|c|), sg = sign(c), t = (u + k0/c)/a, so (c/2)(u + k0/c)^2 = sg pi t^2/2:
          x = x0 + a (cos h* dC - sg sin h* dS),  y = y0 + a (sin h* dC + sg cos h* dS),
          dC, dS the differences of the Fresnel C and S between t(0) and t(u).
(scipy.special.fresnel(z) returns (S(z), C(z)), S = int_0^z sin(pi t^2/2) dt.)
The end of each piece is checked against adaptive quadrature of cos and sin of the heading
(scipy.integrate.quad) to 1e-9 m before it is written.
"""
import math
import os

from scipy.integrate import quad
from scipy.special import fresnel

# (shape, length m, curvature at start 1/m, curvature at end 1/m): short decimal numbers, written
# as given, so that the test builds the same segments from the same numbers.
PIECES = [
    ("line", 20.0, 0.0, 0.0),
    ("spiral", 30.0, 0.0, 0.02),
    ("arc", 25.0, 0.02, 0.02),
    ("spiral", 30.0, 0.02, -0.01),
    ("line", 40.0, 0.0, 0.0),
]
START = (12.5, -4.0, 0.3)  # x0 m, y0 m, hdg0 rad of the first geometry


def end_pose(x0, y0, h0, length, k0, k1):
    """The pose after `length` m of a piece starting at (x0, y0, h0), by the closed forms."""
    c = (k1 - k0) / length
    h1 = h0 + k0 * length + c * length * length / 2
    if c == 0 and k0 == 0:
        return x0 + length * math.cos(h0), y0 + length * math.sin(h0), h1
    if c == 0:
        return x0 + (math.sin(h1) - math.sin(h0)) / k0, y0 - (math.cos(h1) - math.cos(h0)) / k0, h1
    a = math.sqrt(math.pi / abs(c))
    sg = 1.0 if c > 0 else -1.0
    hs = h0 - k0 * k0 / (2 * c)
    s0, c0 = fresnel((k0 / c) / a)
    s1, c1 = fresnel((length + k0 / c) / a)
    dc, ds = c1 - c0, s1 - s0
    return (x0 + a * (math.cos(hs) * dc - sg * math.sin(hs) * ds),
            y0 + a * (math.sin(hs) * dc + sg * math.cos(hs) * ds), h1)


def quad_pose(x0, y0, h0, length, k0, k1):
    c = (k1 - k0) / length
    h = lambda u: h0 + k0 * u + c * u * u / 2
    dx = quad(lambda u: math.cos(h(u)), 0, length, epsabs=1e-13, epsrel=1e-13)[0]
    dy = quad(lambda u: math.sin(h(u)), 0, length, epsabs=1e-13, epsrel=1e-13)[0]
    return x0 + dx, y0 + dy, h(length)


def main():
    x, y, h = START
    s = 0.0
    geometries = []
    for shape, length, k0, k1 in PIECES:
        geometries.append((s, x, y, h, length, shape, k0, k1))
        nxt = end_pose(x, y, h, length, k0, k1)
        ref = quad_pose(x, y, h, length, k0, k1)
        assert math.hypot(nxt[0] - ref[0], nxt[1] - ref[1]) < 1e-9, (shape, nxt, ref)
        x, y, h = nxt
        s += length
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<!-- drivepop's own test road, written by make_clothoid_road.py (do not edit) -->",
        "<OpenDRIVE>",
        '  <header revMajor="1" revMinor="6" name="drivepop clothoid test road" version="1"/>',
        '  <road name="clothoid test road" length="%r" id="7" junction="-1">' % s,
        "    <planView>",
    ]
    for gs, gx, gy, gh, length, shape, k0, k1 in geometries:
        lines.append('      <geometry s="%r" x="%r" y="%r" hdg="%r" length="%r">'
                     % (gs, gx, gy, gh, length))
        if shape == "line":
            lines.append("        <line/>")
        elif shape == "arc":
            lines.append('        <arc curvature="%r"/>' % k0)
        else:
            lines.append('        <spiral curvStart="%r" curvEnd="%r"/>' % (k0, k1))
        lines.append("      </geometry>")
    lines += [
        "    </planView>",
        "    <lanes>",
        "      <laneSection s=\"0.0\">",
        "        <center><lane id=\"0\" type=\"none\" level=\"false\"/></center>",
        "      </laneSection>",
        "    </lanes>",
        "  </road>",
        "</OpenDRIVE>",
    ]
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "clothoid_road.xodr")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()
