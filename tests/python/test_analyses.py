"""Study.sensitivity and drivepop.reproduce: the command line's files bit for bit."""
import os
import re

import h5py
import pytest

import drivepop
from conftest import SOURCE_DIR, run_cli
from test_sweep import same_bits

SMALL = {"permutations": 8, "variance_samples": 60, "sobol_samples": 20, "max_runs": 3000,
         "bootstrap": 20, "duration_s": 10.0}


def small_sensitivity_toml(tmp_path):
    """examples/sensitivity_default.toml at the size tests/CMakeLists.txt runs it."""
    with open(os.path.join(SOURCE_DIR, "examples", "sensitivity_default.toml")) as f:
        text = f.read()
    for key, value in SMALL.items():
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


def assert_files_equal(a_path, b_path):
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        names = []
        a.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert names
        for n in names:
            x, y = a[n], b[n]
            if x.dtype.kind == "O":
                assert list(x.asstr()[...]) == list(y.asstr()[...]), n
            else:
                assert same_bits(x[...], y[...]), n


def test_sensitivity_equals_the_command_lines(tmp_path):
    toml = small_sensitivity_toml(tmp_path)
    cli = tmp_path / "cli.h5"
    status, _, err = run_cli("sensitivity", toml, "-q", "--out", cli, "--threads", "2")
    assert status == 0, err
    batches = []
    py = tmp_path / "py.h5"
    ds = drivepop.Study.from_toml(toml).sensitivity(threads=1, out=py,
                                                    progress=lambda *p: batches.append(p))
    assert_files_equal(cli, py)
    assert batches and batches[-1][0] == ds.attrs["batches"]
    assert ds.shapley.dims == ("output", "input")
    assert ds.shapley_normalised.attrs["units"] == "1"
    # Shapley effects add up to the explained variance (an identity of the estimator).
    total = ds.shapley.sum("input").values
    assert total == pytest.approx(ds.explained_variance.values, rel=1e-9)
    with pytest.raises(ValueError):
        drivepop.Study({"population.adaptation": "crossover"}).sensitivity()  # needs fixed


def test_reproduce_equals_the_command_lines(tmp_path):
    cli = tmp_path / "cli.h5"
    status, _, err = run_cli("reproduce", "--out", cli, "--no-profile", "--quiet")
    assert status == 0, err
    py = tmp_path / "py.h5"
    r = drivepop.reproduce(profile=False, out=py)
    assert_files_equal(cli, py)
    assert "Table 6" in r["report"]
    assert len(r["table2"]) == 10 and list(r["table6/drivepop"].columns)[:1]
    assert r["environment"]["attrs"]["name"] == "default"
    with pytest.raises(ValueError):
        drivepop.reproduce(environment="bogus")
