"""examples/plot_stability_maps.py on the files that broke or misled it: one variant (a sweep
without axes, a simulate file), every run diverged, every driver stable, and a 2-axis grid.
Every PNG is written and decodes, and each histogram's range (--ranges-json) contains every
finite value it is meant to show, computed here from the file with h5py.

    plot_cases_test.py DRIVEPOP WORK_DIR PLOT_SCRIPT
"""

import json
import os
import subprocess
import sys

import h5py
import matplotlib.image as mpimg
import numpy as np

SHORT = "seed = 4\n[simulation]\ndt_s = 0.02\nwarmup_s = 5.0\nduration_s = 10.0\n"
CASES = {
    # the thesis vehicle, no sweep axis: one variant
    "one_variant": SHORT + "[population]\nn = 12\n",
    # 20x the steering gain: every driver's loop unstable, every run diverges
    "all_diverged": SHORT + "[population]\nn = 10\n[[sweep.axis]]\n"
                            "parameter = \"vehicle.gain_scale\"\nvalues = [0.02, 0.03]\n",
    # slow car, low gain, light wind: every driver stable
    "all_stable": SHORT + "[vehicle]\nspeed_ft_per_s = 40.0\n[gust]\nms_deg2 = 0.5\n"
                          "[population]\nn = 10\n[[sweep.axis]]\n"
                          "parameter = \"vehicle.gain_scale\"\nvalues = [0.0005, 0.0006]\n",
    "grid": SHORT + "[population]\nn = 10\n[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\n"
                    "values = [0.0009, 0.0027]\n[[sweep.axis]]\nparameter = \"gust.ms_deg2\"\n"
                    "values = [1.0, 3.0]\n",
}
PNGS = ["stable_fraction", "diverged_fraction", "lane_exceed_prob", "sdlp_p95",
        "histograms_sdlp", "histograms_lin_max_real"]


def fail(msg):
    sys.exit("FAIL: " + msg)


def expected_values(path):
    with h5py.File(path, "r") as f:
        r = f["runs"]
        written = r["samples"][...] >= 0
        sdlp, lin = r["sdlp"][...], r["lin_max_real"][...]
        div = r["diverged"][...].astype(bool)
    return {"sdlp": sdlp[written & ~div & np.isfinite(sdlp)],
            "lin_max_real": lin[written & np.isfinite(lin)]}


def run_plot(plot, path, outdir):
    ranges = os.path.join(outdir, "ranges.json")
    subprocess.run([sys.executable, plot, path, "--outdir", outdir, "--ranges-json", ranges],
                   check=True, stdout=subprocess.DEVNULL)
    for name in PNGS:
        img = mpimg.imread(os.path.join(outdir, name + ".png"))
        if img.shape[0] < 250 or img.shape[1] < 350 or np.all(img[..., :3] > 0.98):
            fail(f"{outdir}/{name}.png is too small or blank")
    with open(ranges) as f:
        return json.load(f)


def main():
    drivepop, work, plot = sys.argv[1], sys.argv[2], sys.argv[3]
    os.makedirs(work, exist_ok=True)
    files = {}
    for name, text in CASES.items():
        cfg, out = os.path.join(work, name + ".toml"), os.path.join(work, name + ".h5")
        with open(cfg, "w") as f:
            f.write(text)
        subprocess.run([drivepop, "sweep", cfg, "--quiet", "--force", "--out", out], check=True,
                       stdout=subprocess.DEVNULL)
        files[name] = out
    sim = os.path.join(work, "simulate.h5")  # the ten Table 4 drivers, one variant, no summary
    subprocess.run([drivepop, "simulate", "--force", "--out", sim], check=True, stdout=subprocess.DEVNULL)
    files["simulate"] = sim
    for name, path in files.items():
        ranges = run_plot(plot, path, os.path.join(work, "maps_" + name))
        values = expected_values(path)
        for key, (lo, hi) in ranges.items():
            x = values[key]
            if x.size and (x.min() < lo or x.max() > hi):
                fail(f"{name}: {key} range [{lo}, {hi}] misses values in "
                     f"[{x.min()}, {x.max()}]")
        if name == "all_diverged" and values["sdlp"].size:
            fail("all_diverged: a run did not diverge; the case tests nothing")
        if name == "all_stable" and not np.all(values["lin_max_real"] < 0):
            fail("all_stable: a driver is unstable; the case tests nothing")
        print(f"{name}: {len(PNGS)} PNGs, ranges {ranges}")
    print("plot cases: ok")


if __name__ == "__main__":
    main()
