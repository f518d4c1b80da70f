"""examples/compare_courses.toml's file: a list of courses as a sweep axis (docs/guide/sweeps.md,
"A list of courses"). Each variant's course is in /course/variant_<v> (none for the straight
road) with the length and end point the configuration gives it, computed here from the [course]
keys and the ISO 3888-1 sections, stored once for the variants that share it; /variants/course.kind names the courses, factorial with the speed; the
courses' segments differ, so there are no per-segment datasets and /runs says why."""
import sys

import h5py
import numpy as np

FT_PER_M = 1.0 / 0.3048
R, ARC = 2000.0, 1000.0  # [course] radius_ft, arc_length_ft
PHI = ARC / R            # the heading turned on the arc


def end_point(kind):
    """Where the path ends, from the configuration alone: the arc's circle (constant_radius);
    the double lane change's lanes end where they began in y, after lead_in + the standard's
    15 + 30 + 25 + 25 + 15 + 15 m + run_out along x (docs/guide/configuration.md, "Courses")."""
    if kind == "constant_radius":
        return (100.0 + R * np.sin(PHI) + 100.0 * np.cos(PHI),
                R * (1.0 - np.cos(PHI)) + 100.0 * np.sin(PHI))
    if kind == "iso3888_1":
        return 100.0 + 125.0 * FT_PER_M + 100.0, 0.0
    return None


# The path's length: the segments' lengths (lead_in + arc + run_out; lead_in + entry + arc +
# exit + run_out); the lane change's S-bends are longer than their extent along x.
LENGTHS = {"constant_radius": 100.0 + ARC + 100.0,
           "clothoid_curve": 100.0 + 250.0 + ARC + 250.0 + 100.0}


def main(path):
    with h5py.File(path, "r") as f:
        kinds = list(f["variants/course.kind"].asstr()[...])
        assert kinds == [k for k in ("straight", "constant_radius", "clothoid_curve", "iso3888_1")
                         for _ in (0, 1)], kinds
        assert list(f["variants/vehicle.speed_ft_per_s"][...]) == [60.0, 80.67] * 4
        assert list(f["variants"].attrs["grid_shape"]) == [4, 2]
        assert f["course"].attrs["variants"] == 8
        for v, kind in enumerate(kinds):
            name = f"variant_{v}"
            if kind == "straight":
                assert name not in f["course"], name
                continue
            g = f["course"][name]
            if kind in LENGTHS:
                assert np.isclose(g.attrs["length_ft"], LENGTHS[kind], rtol=1e-12), (
                    kind, g.attrs["length_ft"], LENGTHS[kind])
            assert g["s"][-1] == g.attrs["length_ft"]
            end = end_point(kind)
            if end is not None:
                assert np.allclose((g["x"][-1], g["y"][-1]), end, rtol=0, atol=1e-6), (
                    kind, g["x"][-1], g["y"][-1], end)
        # The two speeds drive the same course: one group under both names (a hard link).
        for v in (2, 4, 6):
            assert f["course"][f"variant_{v}"] == f["course"][f"variant_{v + 1}"], v
        assert f["course/variant_2"] != f["course/variant_4"]
        assert "segment_sdlp" not in f["runs"] and "cones_hit" not in f["runs"]
        assert f["runs"].attrs["per_segment"].startswith("absent: variants 0 and 2"), \
            f["runs"].attrs["per_segment"]
        assert f["runs/sdlp"].shape[0] == 8 and np.all(np.isfinite(f["runs/sdlp"][...]))
    print(f"{path}: 8 variants over 4 courses, each variant's course as configured")


if __name__ == "__main__":
    main(sys.argv[1])
