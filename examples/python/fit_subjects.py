#!/usr/bin/python3
"""A population model fitted to a DataFrame of one's own subjects (here the thesis's ten, Table 4),
its marginals and copula, and synthetic drivers sampled from it (docs/python.md).
    /usr/bin/python3 examples/python/fit_subjects.py [DRIVERS [OUT.png]]   (default 1000)"""
import os
import sys
import matplotlib; matplotlib.use("Agg")  # noqa: E702
import pandas as pd
import drivepop

# One subject a row: the six free parameters (deg/ft, deg/deg, ft, deg, deg^2, ft^2) and an id.
here = os.path.dirname(os.path.abspath(__file__))
subjects = pd.read_csv(os.path.join(here, "..", "..", "data", "carson1975",
                                    "carson1975_table4_phase2_parameters.csv"), comment="#")
model = drivepop.fit(subjects, bootstrap=200, seed=1)
print(model.marginals[["family", "p_zero"]])
drivers = model.sample(int(sys.argv[1]) if len(sys.argv) > 1 else 1000, seed=2, method="sobol")
print(drivers.describe().loc[["mean", "std"]].round(3))
ax = drivers.plot.scatter(x="k_y", y="k_psi", s=4, alpha=0.4)
subjects.plot.scatter(x="k_y", y="k_psi", color="red", ax=ax, label="subjects")
ax.figure.savefig(sys.argv[2] if len(sys.argv) > 2 else "drivers.png", dpi=100)
