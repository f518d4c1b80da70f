"""drivepop.fit, PopulationModel: the command line's model from a DataFrame, sampling, errors."""
import os

import numpy as np
import pandas as pd
import pytest

import drivepop
from conftest import SOURCE_DIR, run_cli

TABLE4 = os.path.join(SOURCE_DIR, "data", "carson1975", "carson1975_table4_phase2_parameters.csv")


def table4():
    return pd.read_csv(TABLE4, comment="#")


def test_a_dataframe_of_the_ten_subjects_fits_the_clis_model(tmp_path):
    out = tmp_path / "model.toml"
    status, _, err = run_cli("fit", "--out", out, "--bootstrap", "50", "--seed", "3")
    assert status == 0, err
    cli = drivepop.read_model(out)
    df = drivepop.fit(table4(), bootstrap=50, seed=3)
    assert df.marginals.equals(cli.marginals)
    assert df.correlation.equals(cli.correlation)  # bit for bit (exact comparison)
    assert list(df.subjects.index) == [str(i) for i in range(1, 11)]
    thesis = drivepop.fit(bootstrap=50, seed=3)
    assert thesis.marginals.equals(df.marginals)
    # the same subjects as a dict of arrays and as a structured array
    d = {c: table4()[c].to_numpy() for c in table4().columns}
    assert drivepop.fit(d, bootstrap=0).marginals.equals(drivepop.fit(table4(), bootstrap=0).marginals)
    rec = table4().drop(columns="model").to_records(index=False)
    assert drivepop.fit(rec, bootstrap=0).correlation.shape == (6, 6)
    assert "[marginals" in repr(df) or "family" in repr(df)


def test_sample_equals_the_clis_drivers(tmp_path):
    model_path = tmp_path / "model.toml"
    assert run_cli("fit", "--out", model_path, "--bootstrap", "0")[0] == 0
    csv = tmp_path / "drivers.csv"
    status, _, err = run_cli("sample", "--model", model_path, "--n", "64", "--seed", "9",
                             "--method", "lhs", "--out", csv)
    assert status == 0, err
    cli = pd.read_csv(csv, comment="#", float_precision="round_trip")
    py = drivepop.read_model(model_path).sample(64, seed=9, method="lhs")
    assert list(py.columns) == list(cli.columns)
    # The CSV holds 17 significant digits: the values read back exactly.
    np.testing.assert_array_equal(py.to_numpy(), cli.to_numpy())


def test_loso_and_report():
    m = drivepop.fit(bootstrap=0)
    table = m.loso()
    assert table.index[0] == "aicc + schafer_strimmer" and len(table) > 4
    assert (table["scored"] + table["failed"] == 10).all()
    assert "log score" in table.attrs["report"] or table.attrs["report"]
    assert "k_y" in m.report()


def test_bad_subjects_raise_value_error_naming_row_and_column():
    df = table4()
    df.loc[3, "y0"] = -1.0
    with pytest.raises(ValueError, match=r"subjects:4.*y0"):
        drivepop.fit(df, bootstrap=0)
    with pytest.raises(ValueError, match="bogus"):
        drivepop.fit(table4().assign(bogus=1.0), bootstrap=0)
    with pytest.raises(TypeError):
        drivepop.fit([1, 2, 3])
    with pytest.raises(ValueError):
        drivepop.fit(bootstrap=0).sample(0)
    with pytest.raises(ValueError, match="method|bogus"):
        drivepop.fit(bootstrap=0).sample(5, method="bogus")
