#!/usr/bin/python3
"""The default study and its stability map, from Python (docs/python.md).
    /usr/bin/python3 examples/python/default_study.py [DRIVERS [OUT.png]]   (default 1000 drivers)"""
import sys
import matplotlib; matplotlib.use("Agg")  # noqa: E702
import drivepop

study = drivepop.Study.default().replace({"population.n": int(sys.argv[1]) if len(sys.argv) > 1 else 1000})
ds = study.sweep(progress=True)  # xarray.Dataset: /runs, /summary, /drivers, /variants
stable = ds.summary_stable_fraction.set_index(variant=ds.attrs["grid_axes"].split(",")).unstack()
stable.plot(cmap="RdYlGn", vmin=0, vmax=1).figure.savefig(sys.argv[2] if len(sys.argv) > 2 else "stable_fraction.png")
print(stable.to_pandas().round(3))
