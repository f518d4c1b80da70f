#!/usr/bin/python3
"""The population's 5/50/95 % bands of lateral position along a course.

Reads one or more `drivepop simulate --history` files of runs on a course (their /course group
and /history/<k> time histories, docs/guide/results-format.md) and draws, for each file, the
5 %, 50 % and 95 % quantiles over the drivers of the lateral offset from the path at every
distance s along it:

  (a) the offset against s, with the lane's edges (solid) and where a wheel is over an edge
      (dashed: the edge less half the vehicle's width), or, for a course with cone lanes
      (iso3888_1), the cone lanes' edges over their extent;
  (b) the plan view (x, y) of the path with the bands drawn at their offsets along the path's
      normal (exaggerated by a stated factor when the course is much larger than the lane).

The run reaches distance s = u (t - warmup_s) at time t (the course starts with the window).

    /usr/bin/python3 examples/plot_course_bands.py run.h5 [other.h5 ...] [--label L ...]
        --out bands.png

Needs Debian's python3-h5py, python3-numpy, python3-matplotlib (Agg backend).
"""

import argparse
import sys
import tomllib

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

QUANTILES = (5.0, 50.0, 95.0)
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def attribute(f, key):
    if key not in f.attrs:
        sys.exit(f"{f.filename}: no root attribute {key!r} (not a drivepop results file?)")
    return float(f.attrs[key])


def read_course(f):
    if "course" not in f:
        sys.exit(f"{f.filename}: no /course (a straight road, or a sweep over the course's keys)")
    c = f["course"]
    course = {name: c[name][()] for name in ("s", "x", "y", "heading", "curvature")}
    course["heading"] = np.unwrap(course["heading"])
    config = tomllib.loads(text(f.attrs.get("config", "")))
    course["kind"] = config.get("course", {}).get("kind", "course")
    course["length"] = float(c.attrs["length_ft"])
    names = [text(n) for n in c["cone_lane_name"][()]] if "cone_lane_name" in c else []
    course["cones"] = [
        (names[i], c["cone_lane_s_start"][i], c["cone_lane_s_end"][i],
         c["cone_lane_right_edge"][i], c["cone_lane_left_edge"][i]) for i in range(len(names))]
    return course


def read_bands(path):
    """Quantiles over the drivers of the lateral offset on the window's distance grid."""
    with h5py.File(path, "r") as f:
        if "history" not in f:
            sys.exit(f"{path}: no /history (run `drivepop simulate ... --history --out`)")
        warmup = attribute(f, "simulation.warmup_s")
        speed = attribute(f, "vehicle.speed_ft_per_s")
        lane = {k: attribute(f, "lane." + k) for k in ("width_ft", "vehicle_width_ft")}
        course = read_course(f)
        rows = sorted(f["history"].keys(), key=int)
        t = f["history"][rows[0]]["t"][()]
        dt = t[1] - t[0]
        keep = (t >= warmup - 0.5 * dt) & (speed * (t - warmup) <= course["length"] + 0.5 * dt)
        s = speed * (t[keep] - warmup)
        ys = np.vstack([f["history"][r]["y"][()][keep] for r in rows])
    return {"s": s, "q": np.percentile(ys, QUANTILES, axis=0), "n": len(rows), "speed": speed,
            "lane": lane, "course": course, "max_abs": float(np.max(np.abs(ys)))}


def on_path(course, s, offset):
    """Points at `offset` from the path (along its normal, > 0 left) at distances s."""
    x = np.interp(s, course["s"], course["x"])
    y = np.interp(s, course["s"], course["y"])
    h = np.interp(s, course["s"], course["heading"])
    return x - offset * np.sin(h), y + offset * np.cos(h)


def edges(band):
    """(s_start, s_end, offset, style) of every edge line to draw, in ft from the path."""
    course, lane = band["course"], band["lane"]
    half_vehicle = 0.5 * lane["vehicle_width_ft"]
    lines = []
    if course["cones"]:
        for _, s0, s1, right, left in course["cones"]:
            lines += [(s0, s1, right, "-"), (s0, s1, left, "-"),
                      (s0, s1, right + half_vehicle, "--"), (s0, s1, left - half_vehicle, "--")]
    else:
        half = 0.5 * lane["width_ft"]
        for sign in (-1.0, 1.0):
            lines += [(0.0, course["length"], sign * half, "-"),
                      (0.0, course["length"], sign * (half - half_vehicle), "--")]
    return lines


def plot_offsets(ax, bands, labels):
    for s0, s1, offset, style in edges(bands[0]):
        ax.plot([s0, s1], [offset, offset], style, color="0.35", lw=1.0)
    for band, label, colour in zip(bands, labels, COLOURS):
        lo, mid, hi = band["q"]
        ax.fill_between(band["s"], lo, hi, color=colour, alpha=0.25, lw=0)
        ax.plot(band["s"], mid, color=colour, lw=1.5, label=f"{label}: median, 5-95 %")
    ax.axhline(0.0, color="black", lw=0.6)
    ax.set_xlim(0.0, bands[0]["course"]["length"])
    ax.set_xlabel("distance along the path s (ft)")
    ax.set_ylabel("lateral offset from the path (ft, > 0 left)")
    edge_kind = "cone-lane" if bands[0]["course"]["cones"] else "lane"
    ax.set_title(f"(a) offset from the path; grey: {edge_kind} edges (solid), "
                 "a wheel over the edge beyond the dashed lines", fontsize=9)
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, alpha=0.3)


def plan_scale(bands):
    """(equal aspect?, exaggeration of the offsets) for the plan view."""
    course = bands[0]["course"]
    span = max(np.ptp(course["x"]), np.ptp(course["y"]))
    reach = max(abs(o) for *_, o, _ in edges(bands[0]))  # the lane's half width
    if min(np.ptp(course["x"]), np.ptp(course["y"])) < 0.1 * span:
        return False, 1.0  # a nearly straight course: stretch the y axis instead
    for factor in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0):
        if reach * factor >= 0.015 * span:
            return True, factor
    return True, 100.0


def plot_plan(ax, bands, labels):
    course = bands[0]["course"]
    equal, factor = plan_scale(bands)
    for s0, s1, offset, style in edges(bands[0]):
        s = np.linspace(s0, s1, 50)
        ax.plot(*on_path(course, s, factor * offset), style, color="0.35", lw=1.0)
    ax.plot(course["x"], course["y"], ":", color="black", lw=0.8, label="path")
    for band, label, colour in zip(bands, labels, COLOURS):
        lo, mid, hi = band["q"]
        xl, yl = on_path(band["course"], band["s"], factor * lo)
        xh, yh = on_path(band["course"], band["s"], factor * hi)
        ax.fill(np.concatenate([xl, xh[::-1]]), np.concatenate([yl, yh[::-1]]), color=colour,
                alpha=0.3, lw=0)
        ax.plot(*on_path(band["course"], band["s"], factor * mid), color=colour, lw=1.3,
                label=label)
    if equal:
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (ft)")
    ax.set_ylabel("y (ft)")
    scale = (f"offsets from the path exaggerated x{factor:g}" if factor != 1.0 else
             "true offsets" + ("" if equal else "; y axis stretched"))
    ax.set_title(f"(b) plan view: bands at their offsets along the path's normal ({scale})",
                 fontsize=9)
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, alpha=0.3)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="+", help="drivepop simulate --history files, one course")
    p.add_argument("--label", action="append", default=[], help="one per file, in order")
    p.add_argument("--out", default="course_bands.png")
    a = p.parse_args()
    if a.label and len(a.label) != len(a.files):
        sys.exit(f"{len(a.label)} --label for {len(a.files)} files")
    if len(a.files) > len(COLOURS):
        sys.exit(f"at most {len(COLOURS)} files")
    bands = [read_bands(path) for path in a.files]
    labels = a.label or [path.rsplit("/", 1)[-1] for path in a.files]
    if any(len(b["s"]) != len(bands[0]["s"]) or b["course"]["length"] !=
           bands[0]["course"]["length"] for b in bands):
        sys.exit("the files drive different courses or windows")
    fig, axes = plt.subplots(2, 1, figsize=(10, 9), gridspec_kw={"height_ratios": [1, 1.2]})
    plot_offsets(axes[0], bands, labels)
    plot_plan(axes[1], bands, labels)
    b0 = bands[0]
    fig.suptitle(f"{b0['course']['kind']}: {b0['n']} drivers at "
                 f"{b0['speed']:g} ft/s, 5 / 50 / 95 % of the lateral offset at each distance",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    plt.close(fig)
    for band, label in zip(bands, labels):
        lo, mid, hi = band["q"]
        print(f"{label}: {band['n']} drivers, {len(band['s'])} distances; 5 % {lo.min():.3f} ft, "
              f"95 % {hi.max():.3f} ft, largest |offset| {band['max_abs']:.3f} ft")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
