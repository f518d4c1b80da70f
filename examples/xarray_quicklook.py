#!/usr/bin/python3
"""A factorial sweep's stable-fraction map and one variant's SDLP histogram, with xarray.
    python3 examples/xarray_quicklook.py results.h5 quicklook.png   (docs/hdf5_layout.md)"""
import sys
import matplotlib; matplotlib.use("Agg")  # noqa: E702
import matplotlib.pyplot as plt
import xarray as xr

path, out = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "quicklook.png")
summary = xr.open_dataset(path, group="summary", engine="h5netcdf")  # dim: variant
runs = xr.open_dataset(path, group="runs", engine="h5netcdf")  # dims: variant, driver, replicate
stable = summary.set_index(variant=summary.attrs["grid_axes"].split(",")).stable_fraction.unstack()
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
stable.plot(ax=left, cmap="RdYlGn", vmin=0, vmax=1)
v = runs.isel(variant=0)
v.sdlp.where(v.diverged == 0).plot.hist(ax=right, bins=30)
right.set(xlabel="SDLP (ft)", ylabel="runs"); right.set_title(f"SDLP, {v.label.item()}", fontsize=9)  # noqa: E702
fig.tight_layout()
fig.savefig(out, dpi=110)
