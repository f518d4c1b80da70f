"""drivepop.Study: construction, what-if copies, errors with the command line's messages."""
import os

import pytest

import drivepop
from conftest import SMALL_TOML, run_cli


def test_from_toml_path_text_and_dict_are_the_same_study(small_toml):
    from_path = drivepop.Study.from_toml(small_toml)
    from_str_path = drivepop.Study.from_toml(str(small_toml))
    from_text = drivepop.Study.from_toml(SMALL_TOML)
    from_dict = drivepop.Study({
        "seed": 7,
        "population": {"n": 40},
        "simulation.duration_s": 20.0, "simulation.warmup_s": 5.0, "simulation.replicates": 2,
        "sweep": {"axis": [
            {"parameter": "vehicle.speed_ft_per_s", "values": [60.0, 80.67]},
            {"parameter": "vehicle.gain_scale", "values": [0.000726, 0.00145, 0.0025]}]},
    })
    full = from_path.to_toml(full=True)
    assert "gain_scale" in full and "seed = 7" in full
    for s in (from_str_path, from_text, from_dict):
        assert s.to_toml(full=True) == full
        assert s == from_path
    assert from_path.variants.shape == (6, 3)
    assert list(from_path.variants.columns) == ["label", "vehicle.speed_ft_per_s",
                                                 "vehicle.gain_scale"]
    assert from_path.drivers.shape == (40, 7)


def test_default_study_is_the_command_lines_default():
    s = drivepop.Study.default()
    assert s.to_toml(full=True) == drivepop._core.default_config_toml()  # default_config()
    v = s.variants
    assert len(v) == 25 and s.seed == 1 and len(s.drivers) == 1000
    assert v["vehicle.speed_ft_per_s"].iloc[0] == pytest.approx(0.5 * 80.67)
    # repr reads like its TOML: the keys given, the two axes, and it parses back.
    r = repr(s)
    assert r.startswith("# drivepop.Study (default study): 25 variants\n")
    assert "[[sweep.axis]]" in r and 'parameter = "vehicle.gain_scale"' in r
    assert drivepop.Study.from_toml(r) == s


def test_with_axis_and_replace_return_new_studies():
    base = drivepop.Study({"population.n": 10})
    assert len(base.variants) == 1
    swept = base.with_axis("vehicle.gain_scale", [0.001, 0.002])
    assert len(base.variants) == 1 and len(swept.variants) == 2
    again = swept.with_axis("vehicle.gain_scale", [0.001, 0.002, 0.003])  # replaces the axis
    assert list(again.variants["vehicle.gain_scale"]) == [0.001, 0.002, 0.003]
    fast = swept.replace({"vehicle.speed_ft_per_s": 100}, seed=5)
    assert fast["vehicle.speed_ft_per_s"] == 100.0 and fast.seed == 5
    assert swept["vehicle.speed_ft_per_s"] == pytest.approx(80.67) and swept.seed == 1
    nested = swept.replace(vehicle={"speed_ft_per_s": 100}, seed=5)
    assert nested == fast
    back = fast.replace({"vehicle.speed_ft_per_s": None, "seed": None})
    assert back == swept
    bicycle = base.replace({"vehicle.model": "bicycle"})
    assert 'model = "bicycle"' in bicycle.to_toml()
    assert len(swept.without_axes().variants) == 1
    with pytest.raises(AttributeError):
        base.seed = 3


def test_bad_values_raise_value_error_with_the_clis_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle]\ngain_scale = -1.0\n")
    status, _, err = run_cli("sweep", bad, "--out", tmp_path / "x.h5")
    assert status == 1
    cli_message = err.strip().removeprefix("drivepop: error: ")
    with pytest.raises(ValueError) as e:
        drivepop.Study.from_toml(bad)
    assert str(e.value) == cli_message
    assert str(e.value).startswith(f"{bad}:2: vehicle.gain_scale = -1")


def test_a_replaced_value_is_blamed_on_the_call(small_toml):
    s = drivepop.Study.from_toml(small_toml)
    with pytest.raises(ValueError, match=r"^replace\(vehicle.gain_scale\): vehicle.gain_scale"):
        s.replace({"vehicle.gain_scale": -1})
    with pytest.raises(ValueError, match=r"^Study\(dict\): population.n = 0 violates"):
        drivepop.Study({"population.n": 0})
    # A key left as the file gave it keeps its file:line.
    with pytest.raises(ValueError, match=r"study.toml:\d+: sweep.axis 'vehicle.gain_scale'"):
        s.replace({"vehicle.model": "bicycle"})


def test_unknown_keys_and_wrong_types():
    with pytest.raises(KeyError, match="vehicle.gain_scal"):
        drivepop.Study({"vehicle.gain_scal": 1.0})
    with pytest.raises(KeyError, match="bogus"):
        drivepop.Study().with_axis("bogus.key", [1.0])
    with pytest.raises(KeyError):
        drivepop.Study().replace({"vehicle.nothing": 1})
    with pytest.raises(TypeError, match="vehicle.gain_scale is a number"):
        drivepop.Study().replace({"vehicle.gain_scale": "fast"})
    with pytest.raises(TypeError):
        drivepop.Study().with_axis("vehicle.gain_scale", ["a"])
    with pytest.raises(ValueError, match="sweep.axis 'population.method'|numeric"):
        drivepop.Study().with_axis("population.method", [1.0])
    with pytest.raises(TypeError):
        drivepop.Study([("seed", 1)])


def test_missing_files_raise_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        drivepop.Study.from_toml(tmp_path / "missing.toml")
    with pytest.raises(OSError):
        drivepop.open_results(tmp_path / "missing.h5")
    s = drivepop.Study({"population.n": 2, "simulation.duration_s": 5.0})
    with pytest.raises(FileNotFoundError):
        s.to_hdf5(tmp_path / "no" / "such" / "dir.h5")


def test_population_file_resolves_next_to_the_study(tmp_path):
    (tmp_path / "drivers.csv").write_text(
        "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m\n0.9,3.0,0.1,0.1,0.2,1.0,0.05\n")
    (tmp_path / "s.toml").write_text('[population]\nsource = "file"\nfile = "drivers.csv"\n')
    s = drivepop.Study.from_toml(tmp_path / "s.toml")
    assert s.drivers["k_y"].tolist() == [0.9]
    cwd = os.getcwd()
    assert cwd != str(tmp_path)


def test_with_axis_over_a_list_of_courses():
    s = drivepop.Study({"population.n": 3}).with_axis("course.kind", ["straight", "iso3888_1"])
    v = s.variants
    assert list(v["course.kind"]) == ["straight", "iso3888_1"]
    assert list(v["label"]) == ["course.kind=straight", "course.kind=iso3888_1"]
    with pytest.raises(ValueError, match=r'course.kind = "oval" violates one of'):
        drivepop.Study().with_axis("course.kind", ["straight", "oval"])
