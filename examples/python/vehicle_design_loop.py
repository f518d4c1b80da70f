#!/usr/bin/python3
"""A vehicle-design loop: for each speed, the steering gain at which 5 % of the drivers' loops are
unstable, read from sweeps over the gain (docs/python.md).
    /usr/bin/python3 examples/python/vehicle_design_loop.py [DRIVERS [OUT.png]]   (default 500)"""
import sys
import matplotlib; matplotlib.use("Agg")  # noqa: E702
import matplotlib.pyplot as plt
import numpy as np
import drivepop

n = int(sys.argv[1]) if len(sys.argv) > 1 else 500
gains = np.geomspace(0.0005, 0.004, 15)
base = drivepop.Study({"population.n": n, "simulation.duration_s": 30.0, "simulation.warmup_s": 5.0})
speeds, boundary = [40.0, 60.0, 80.67, 100.0, 120.0], []
for speed in speeds:
    ds = base.replace({"vehicle.speed_ft_per_s": speed}).with_axis("vehicle.gain_scale", gains).sweep()
    unstable = np.maximum.accumulate(1.0 - ds.summary_stable_fraction.values)  # per gain, rising
    boundary.append(np.interp(0.05, unstable, gains) if unstable.max() >= 0.05 else np.nan)
    print(f"speed {speed:6.2f} ft/s: 5 % of drivers unstable at gain_scale {boundary[-1]:.5f}")
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.plot(speeds, boundary, "o-")
ax.set(xlabel="speed (ft/s)", ylabel="gain_scale (1)", title="5 % instability boundary")
fig.tight_layout()
fig.savefig(sys.argv[2] if len(sys.argv) > 2 else "boundary.png", dpi=100)
