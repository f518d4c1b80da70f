"""xarray (Debian's python3-xarray + python3-h5netcdf) opens /runs, /summary and /stability of a
2-axis factorial sweep as labelled arrays: dims variant, driver, replicate; coordinate values equal to
the configuration's; the documented one-liner gives the map; examples/xarray_quicklook.py runs.

    xarray_labelled_test.py DRIVEPOP WORK_DIR QUICKLOOK_SCRIPT
"""

import itertools
import os
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import xarray as xr

CONFIG = """seed = 11
[simulation]
dt_s = 0.02
warmup_s = 5.0
duration_s = 15.0
replicates = 2
[population]
n = 7
# axis values deliberately not ascending: the file keeps the configuration's order
[[sweep.axis]]
parameter = "vehicle.gain_scale"
values = [0.0018, 0.0009]
[[sweep.axis]]
parameter = "gust.ms_deg2"
values = [1.0, 4.0, 2.0]
[sweep]
combine = "factorial"
"""


def check(cond, what):
    if not cond:
        sys.exit("FAIL: " + what)


def main():
    drivepop, work, quicklook = sys.argv[1], sys.argv[2], sys.argv[3]
    os.makedirs(work, exist_ok=True)
    cfg_path, path = os.path.join(work, "grid.toml"), os.path.join(work, "grid.h5")
    with open(cfg_path, "w") as f:
        f.write(CONFIG)
    subprocess.run([drivepop, "sweep", cfg_path, "--quiet", "--force", "--stability", "--out", path],
                   check=True,
                   stdout=subprocess.DEVNULL)
    cfg = tomllib.loads(CONFIG)
    axes = [a["parameter"] for a in cfg["sweep"]["axis"]]
    values = [a["values"] for a in cfg["sweep"]["axis"]]
    grid = list(itertools.product(*values))  # last axis fastest
    V, N, R = len(grid), cfg["population"]["n"], cfg["simulation"]["replicates"]

    runs = xr.open_dataset(path, group="runs", engine="h5netcdf")
    check(runs.sdlp.dims == ("variant", "driver", "replicate"), f"runs dims {runs.sdlp.dims}")
    check(dict(runs.sizes) == {"variant": V, "driver": N, "replicate": R}, str(runs.sizes))
    check(list(runs.variant.values) == list(range(V)), "variant coordinate 0..V-1")
    check(list(runs.driver.values) == list(range(N)), "driver coordinate 0..N-1")
    check(list(runs.replicate.values) == list(range(R)), "replicate coordinate 0..R-1")
    for k, a in enumerate(axes):
        check(a in runs.sdlp.coords, f"{a} is a coordinate of runs.sdlp")
        check(list(runs[a].values) == [g[k] for g in grid], f"runs {a} = configuration's grid")
    check(runs.diverged_at_s.dtype == np.float64, "units 's' is not decoded as a timedelta")
    with h5py.File(path, "r") as f:  # the same numbers as the raw datasets
        check(np.array_equal(runs.sdlp.values, f["runs/sdlp"][...], equal_nan=True), "sdlp")
        raw_stable = f["summary/stable_fraction"][...]
        check(f.attrs["simulation.dt_s"] == cfg["simulation"]["dt_s"], "base dt_s attribute")

    summary = xr.open_dataset(path, group="summary", engine="h5netcdf")
    check(summary.stable_fraction.dims == ("variant",), str(summary.stable_fraction.dims))
    check(all(summary[v].dims == ("variant",) for v in summary.data_vars), "summary dims")
    for k, a in enumerate(axes):
        check(list(summary[a].values) == [g[k] for g in grid], f"summary {a} = configuration's")
    check(list(summary.attrs["grid_shape"]) == [len(v) for v in values], "grid_shape")
    check(summary.attrs["grid_axes"].split(",") == axes, "grid_axes")
    m = summary.set_index(variant=summary.attrs["grid_axes"].split(",")).stable_fraction
    m = m.unstack("variant")  # the documented one-liner
    check(m.dims == tuple(axes), f"map dims {m.dims}")
    for k, a in enumerate(axes):
        check(list(m[a].values) == sorted(values[k]), f"map axis {a}")
    for v, g in enumerate(grid):  # each map cell is its variant's value
        check(m.sel(dict(zip(axes, g))).item() == raw_stable[v], f"map cell {g}")
    check(np.array_equal(raw_stable.reshape(summary.attrs["grid_shape"])[1, 2],
                         raw_stable[1 * 3 + 2]), "the documented reshape")
    drivers = xr.open_dataset(path, group="drivers", engine="h5netcdf")
    check(drivers.k_y.dims == ("driver",), "drivers dims")

    stab = xr.open_dataset(path, group="stability", engine="h5netcdf")  # the sweep's /stability
    check(stab.gain_margin_db.dims == ("variant", "driver"), str(stab.gain_margin_db.dims))
    check(dict(stab.sizes) == {"variant": V, "driver": N}, str(stab.sizes))
    check(list(stab.driver.values) == list(range(N)), "stability driver coordinate 0..N-1")
    check(stab.linear_stable_fraction.dims == ("variant",), "stability fractions per variant")
    check(stab.delay_margin_s.attrs["units"] == "s" and stab.delay_margin_s.dtype == np.float64,
          "delay margin in s, not decoded as a timedelta")
    with h5py.File(path, "r") as f:  # the eigenvalues of /stability are those of /runs
        check(np.array_equal(stab.lin_max_real.values, f["runs/lin_max_real"][..., 0]),
              "stability lin_max_real = runs lin_max_real")
        check(np.array_equal(stab.linear_stable_fraction.values, raw_stable),
              "stability stable fraction = summary stable_fraction")

    png = os.path.join(work, "quicklook.png")
    subprocess.run([sys.executable, quicklook, path, png], check=True)
    check(os.path.getsize(png) > 20000, "quicklook PNG written")
    print(f"xarray: runs {dict(runs.sizes)}, summary map {dict(m.sizes)}: ok")


if __name__ == "__main__":
    main()
