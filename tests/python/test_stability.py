"""Study.stability: the command line's /stability (and its boundary) bit for bit."""
import h5py
import numpy as np
import pytest

import drivepop
from test_sweep import same_bits


def test_stability_equals_the_command_lines(small_toml, tmp_path):
    from conftest import run_cli
    cli = tmp_path / "cli.h5"
    status, _, err = run_cli("stability", small_toml, "--out", cli, "--boundary",
                             "vehicle.speed_ft_per_s", "--boundary-range", "20,400",
                             "--bootstrap", "20", "--threads", "2")
    assert status == 0, err
    kept = tmp_path / "py.h5"
    ds = drivepop.Study.from_toml(small_toml).stability(
        boundary="vehicle.speed_ft_per_s", boundary_range=(20, 400), bootstrap=20, threads=1,
        out=kept)
    with h5py.File(cli, "r") as a, h5py.File(kept, "r") as b:
        def walk(g, prefix=""):
            for k, v in g.items():
                if isinstance(v, h5py.Group):
                    yield from walk(v, prefix + k + "/")
                else:
                    yield prefix + k
        names = sorted(walk(a["stability"]))
        assert names == sorted(walk(b["stability"])) and "boundary/value" in names
        for n in names:
            assert same_bits(a["stability"][n][...], b["stability"][n][...]), n
        assert same_bits(ds.stability_phase_margin_deg.values, a["stability/phase_margin_deg"][...])
        assert same_bits(ds.boundary_value.values, a["stability/boundary/value"][...])
    assert ds.stability_gain_margin_db.dims == ("variant", "driver")
    assert ds.boundary_value.dims == ("variant", "fraction")
    assert list(ds.fraction.values) == [0.01, 0.05, 0.5]
    assert ds.attrs["boundary_parameter"] == "vehicle.speed_ft_per_s"
    # Independent check: the linear stable fraction is the share of negative lin_max_real.
    np.testing.assert_array_equal(ds.stability_linear_stable_fraction.values,
                                  (ds.stability_lin_max_real < 0).mean("driver").values)


def test_stability_errors():
    s = drivepop.Study({"population.n": 5})
    with pytest.raises(KeyError):
        s.stability(boundary="vehicle.nothing")
    with pytest.raises(KeyError):
        drivepop.stability(s, boundary="vehicle.nothing")
    with pytest.raises(ValueError, match="populations"):
        s.stability(populations=3)
    with pytest.raises(ValueError):
        s.stability(boundary="vehicle.speed_ft_per_s", boundary_range=(400, 20))
