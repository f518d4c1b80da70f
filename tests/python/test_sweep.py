"""Study.sweep / to_hdf5 / open_results: the results file's layout, the command line's bits,
the GIL, Ctrl-C and progress."""
import os
import signal
import threading
import time

import h5py
import numpy as np
import pytest

import drivepop
from conftest import SOURCE_DIR, run_cli


def same_bits(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_groups_equal(path_a, path_b, groups=("runs", "summary")):
    with h5py.File(path_a, "r") as fa, h5py.File(path_b, "r") as fb:
        assert fa.attrs["config"] == fb.attrs["config"]
        for g in groups:
            assert sorted(fa[g]) == sorted(fb[g])
            for name in fa[g]:
                a, b = fa[g][name], fb[g][name]
                if a.dtype.kind == "O":
                    assert list(a.asstr()[...]) == list(b.asstr()[...]), f"/{g}/{name}"
                else:
                    assert same_bits(a[...], b[...]), f"/{g}/{name} differs"


def test_runs_and_summary_equal_the_command_lines_bit_for_bit(small_toml, tmp_path):
    cli = tmp_path / "cli.h5"
    status, out, err = run_cli("sweep", small_toml, "--out", cli, "--threads", "2", "-q",
                               "--stability")
    assert status == 0, err
    py = tmp_path / "py.h5"
    report = drivepop.Study.from_toml(small_toml).to_hdf5(py, threads=1, stability=True)
    assert report["complete"] and report["runs_total"] == 6 * 40 * 2
    assert_groups_equal(cli, py, ("runs", "summary", "drivers", "variants", "stability"))
    # The in-memory Dataset holds the same values, bit for bit.
    ds = drivepop.Study.from_toml(small_toml).sweep(threads=2)
    with h5py.File(cli, "r") as f:
        for name in ("sdlp", "ms_steer", "lin_max_real", "diverged", "samples"):
            assert same_bits(ds[name].values, f["runs"][name][...])
        for name in ("stable_fraction", "sdlp_p50", "runs"):
            assert same_bits(ds["summary_" + name].values, f["summary"][name][...])


def test_the_dataset_has_the_files_dims_coords_units_and_descriptions(small_toml):
    ds = drivepop.Study.from_toml(small_toml).sweep(seed=3)
    assert dict(ds.sizes) == {"variant": 6, "driver": 40, "replicate": 2}
    assert ds.sdlp.dims == ("variant", "driver", "replicate")
    assert ds.sdlp.attrs["units"] == "ft" and ds.sdlp.attrs["description"]
    assert ds.summary_stable_fraction.dims == ("variant",)
    assert ds.summary_stable_fraction.attrs["units"] == "1"
    assert ds.drivers_k_y.dims == ("driver",) and ds.drivers_k_y.attrs["units"] == "deg/ft"
    assert ds["vehicle.gain_scale"].dims == ("variant",)
    assert list(ds.label.values[:2]) == [
        "vehicle.speed_ft_per_s=60 vehicle.gain_scale=0.000726",
        "vehicle.speed_ft_per_s=60 vehicle.gain_scale=0.00145"]
    assert ds.attrs["seed"] == 3 and ds.attrs["format"] == "drivepop.results"
    assert ds.attrs["grid_axes"] == "vehicle.speed_ft_per_s,vehicle.gain_scale"
    # A stable fraction computed independently from /runs equals /summary's.
    stable = (ds.lin_max_real.isel(replicate=0) < 0).mean("driver")
    np.testing.assert_allclose(stable.values, ds.summary_stable_fraction.values, rtol=0, atol=0)
    # The grid unstacks as examples/xarray_quicklook.py does it.
    grid = ds.summary_stable_fraction.set_index(
        variant=ds.attrs["grid_axes"].split(",")).unstack()
    assert grid.shape == (2, 3)


def test_open_results_reads_format_1_and_one_group():
    v1 = os.path.join(SOURCE_DIR, "tests", "analysis", "io", "data", "v1_sweep_r1.h5")
    ds = drivepop.open_results(v1)
    assert ds.attrs["format_version"] == 1
    assert ds.sdlp.dims == ("variant", "driver", "replicate") and ds.sizes["replicate"] == 1
    with h5py.File(v1, "r") as f:
        assert same_bits(ds.sdlp.values[:, :, 0], f["runs/sdlp"][...])
    summary = drivepop.open_results(v1, group="summary")
    assert "stable_fraction" in summary and "sdlp" not in summary
    with pytest.raises(ValueError, match="group"):
        drivepop.open_results(v1, group="bogus")


def test_open_results_refuses_other_files(tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something.else"
    with pytest.raises(ValueError, match="not a drivepop results file"):
        drivepop.open_results(other)


def test_an_existing_output_is_refused_as_os_error(small_toml, tmp_path):
    out = tmp_path / "r.h5"
    s = drivepop.Study.from_toml(small_toml).replace({"population.n": 3})
    s.to_hdf5(out)
    with pytest.raises(OSError, match=str(out)):
        s.to_hdf5(out)
    s.to_hdf5(out, force=True)


def test_progress_callback_and_tqdm(small_toml):
    calls = []
    drivepop.Study.from_toml(small_toml).sweep(progress=lambda d, t: calls.append((d, t)),
                                               block_drivers=5)
    assert calls and calls[-1] == (480, 480)
    assert all(t == 480 for _, t in calls) and [d for d, _ in calls] == sorted(d for d, _ in calls)
    drivepop.Study.from_toml(small_toml).replace({"population.n": 4}).sweep(progress=True)
    with pytest.raises(TypeError):
        drivepop.Study.from_toml(small_toml).sweep(progress="yes")


def big_study():
    return drivepop.Study({"seed": 2, "population.n": 800, "simulation.duration_s": 60.0}) \
        .with_axis("vehicle.gain_scale", [0.001, 0.00145, 0.002, 0.0025])


def test_the_gil_is_released_while_the_engine_runs(tmp_path):
    # The engine's part alone (to_hdf5: no reading back into Python afterwards), long enough on
    # the widest SIMD path: 4 variants x 4000 drivers x 600 s, about 2e8 driver-steps.
    study = big_study().replace({"population.n": 4000, "simulation.duration_s": 600.0})
    done = threading.Event()
    result = {}

    def work():
        result["report"] = study.to_hdf5(tmp_path / "g.h5", threads=1)
        done.set()

    t = threading.Thread(target=work)
    t0 = time.perf_counter()
    t.start()
    last, longest = t0, 0.0
    while not done.is_set():  # this thread keeps running: no long gap between iterations
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
    elapsed = time.perf_counter() - t0
    t.join()
    assert elapsed > 0.5  # the sweep took a while ...
    assert longest < min(0.4, elapsed / 3), f"stood still {longest:.3f} s of {elapsed:.3f} s"
    assert result["report"]["complete"] and result["report"]["variants"] == 4


def test_ctrl_c_stops_within_a_block_and_leaves_part_for_resume(tmp_path):
    out = tmp_path / "r.h5"
    seen = {}

    def progress(done, total):
        if done > 0 and "at" not in seen:
            seen["at"] = done
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        big_study().to_hdf5(out, threads=2, block_drivers=10, progress=progress)
    assert not out.exists()
    part = tmp_path / "r.h5.part"
    with h5py.File(part, "r") as f:
        assert f.attrs["complete"] == 0
        written = int((f["runs/samples"][...] >= 0).sum())
    # Stopped within the blocks in flight: a block is 10 runs (10 drivers of one variant, one
    # replicate) and the runner keeps at most 2 x cores blocks in flight. The count the callback
    # saw was read before it ran, and blocks of 10 short runs keep finishing until the stop flag
    # is set (after the interpreter handles the signal): one more window of blocks in flight
    # allows for that lag.
    in_flight = 2 * max(2, os.cpu_count() or 2)
    assert seen["at"] <= written <= seen["at"] + 2 * in_flight * 10 and written < 3200
    report = big_study().to_hdf5(out, threads=2, resume=True)
    assert report["complete"] and report["runs_resumed"] == written
    whole = tmp_path / "whole.h5"
    big_study().to_hdf5(whole, threads=2)
    assert_groups_equal(out, whole)


def test_a_course_sweep_has_the_segment_dimension_named_by_the_segments(tmp_path):
    path = tmp_path / "iso.toml"
    path.write_text("seed = 2\n[simulation]\nwarmup_s = 2.0\nduration_s = 8.0\n"
                    "[course]\nkind = \"iso3888_1\"\n[population]\nn = 6\n[[sweep.axis]]\n"
                    "parameter = \"vehicle.speed_ft_per_s\"\nvalues = [60.0, 80.0]\n")
    ds = drivepop.Study.from_toml(path).sweep(threads=1)
    assert ds.segment_sdlp.dims == ("variant", "driver", "replicate", "segment")
    assert list(ds.segment.values[:3]) == ["entry", "change_1", "change_2"]
    assert ds.summary_segment_sdlp_p50.dims == ("variant", "segment")
    assert ds.cones_hit.dims == ("variant", "driver", "replicate")
    # The fraction that passed every gate, from /runs, is /summary's.
    passed = (ds.all_gates_passed == 1).mean(("driver", "replicate"))
    np.testing.assert_array_equal(passed.values, ds.summary_all_gates_passed_frac.values)
    assert ds.sdlp.dims == ("variant", "driver", "replicate")


def test_a_list_of_courses_is_a_string_coordinate_and_each_variant_has_its_course(tmp_path):
    path = tmp_path / "kinds.toml"
    path.write_text("seed = 2\n[simulation]\nwarmup_s = 2.0\nduration_s = 10.0\n"
                    "[course]\nlead_in_ft = 50.0\nradius_ft = 900.0\narc_length_ft = 400.0\n"
                    "[population]\nn = 5\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
                    "values = [\"straight\", \"constant_radius\", \"iso3888_1\"]\n")
    study = drivepop.Study.from_toml(path)
    assert list(study.variants["course.kind"]) == ["straight", "constant_radius", "iso3888_1"]
    out = tmp_path / "kinds.h5"
    study.to_hdf5(out, threads=1)
    ds = drivepop.open_results(out)
    assert ds["course.kind"].dims == ("variant",)
    assert list(ds["course.kind"].values) == ["straight", "constant_radius", "iso3888_1"]
    # Different segments: no segment axis, and the file says why; the whole-run measures stay.
    assert "segment" not in ds.dims
    assert ds.sdlp.dims == ("variant", "driver", "replicate")
    import h5py
    with h5py.File(out, "r") as f:
        assert f["runs"].attrs["per_segment"].startswith("absent: variants 0 and 1")
        assert "variant_0" not in f["course"]
        assert list(f["course/variant_1/segment_name"].asstr()[...]) == ["lead_in", "arc"]
        assert len(f["course/variant_2/cone_lane"]) == 4
