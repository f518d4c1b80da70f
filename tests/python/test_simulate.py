"""drivepop.simulate: the command line's /runs bit for bit, histories without a copy."""
import h5py
import numpy as np
import pandas as pd
import pytest

import drivepop
from conftest import run_cli
from test_sweep import assert_groups_equal

DRIVERS = pd.DataFrame({
    "k_y": [0.54, 0.84, 1.10], "k_psi": [1.13, 1.31, 1.35], "y0": [0.59, 0.59, 0.64],
    "psi0": [0.28, 0.07, 0.07], "tau": [0.5, 0.5, 0.4], "ms_delta_h": [0.0552, 0.1163, 0.1422],
    "ms_y_m": [0.1847, 0.1378, 0.0762]})
CONFIG = "[simulation]\nduration_s = 30.0\nreplicates = 2\n\n[vehicle]\ngain_scale = 0.0018\n"


def test_simulate_equals_the_command_lines_file(tmp_path):
    csv, toml = tmp_path / "d.csv", tmp_path / "c.toml"
    DRIVERS.to_csv(csv, index=False, float_format="%.17g")
    toml.write_text(CONFIG)
    cli = tmp_path / "cli.h5"
    status, _, err = run_cli("simulate", "--drivers", csv, "--config", toml, "--seed", "4",
                             "--out", cli, "--history")
    assert status == 0, err
    py = tmp_path / "py.h5"
    ds, hist = drivepop.simulate(DRIVERS, drivepop.Study.from_toml(toml), seed=4, record=True,
                                 out=py)
    assert_groups_equal(cli, py, ("runs", "drivers"))
    assert dict(ds.sizes) == {"variant": 1, "driver": 3, "replicate": 2}
    with h5py.File(cli, "r") as f:
        for i, h in enumerate(hist):
            for name in ("t", "y", "psi", "delta", "delta_l", "delta_h", "y_m", "gust"):
                np.testing.assert_array_equal(h[name], f[f"history/{i}/{name}"][...])
    # The same drivers as a dict of arrays and as a structured array.
    d = {c: DRIVERS[c].to_numpy() for c in DRIVERS.columns}
    again = drivepop.simulate(d, drivepop.Study.from_toml(toml), seed=4)
    assert again.sdlp.values.tobytes() == ds.sdlp.values.tobytes()
    rec = drivepop.simulate(DRIVERS.to_records(index=False), drivepop.Study.from_toml(toml), seed=4)
    assert rec.sdlp.values.tobytes() == ds.sdlp.values.tobytes()


def test_histories_are_owned_by_their_arrays_not_copied():
    _, hist = drivepop.simulate(DRIVERS, record=True)
    y = hist[0]["y"]
    assert not y.flags.owndata and type(y.base).__name__ == "PyCapsule"  # the engine's buffer
    assert y.dtype == np.float64 and y.shape == hist[0]["t"].shape and y.size > 1000
    t = hist[0]["t"]
    assert np.all(np.diff(t) > 0)
    del hist  # the arrays keep their buffers alive
    assert np.isfinite(y).all()


def test_default_drivers_and_errors():
    ds = drivepop.simulate()  # the ten Phase-2 drivers of Table 4
    assert ds.sizes["driver"] == 10
    with pytest.raises(KeyError, match="tau"):
        drivepop.simulate(DRIVERS.drop(columns="tau"))
    with pytest.raises(ValueError, match="drivers:2"):
        drivepop.simulate(DRIVERS.assign(tau=[0.5, -1.0, 0.5]))
    with pytest.raises(ValueError, match="sweep.axis"):
        drivepop.simulate(DRIVERS, drivepop.Study().with_axis("vehicle.gain_scale", [0.001, 0.002]))
    with pytest.raises(TypeError):
        drivepop.simulate(DRIVERS, study="study.toml")
