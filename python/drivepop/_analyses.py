"""The sensitivity study and the thesis reproduction from Python (docs/python.md)."""
import os
import shutil
import tempfile

from . import _core
from ._results import _attrs, _read, _scale_dims


def open_labelled(path):
    """A file whose root holds labelled arrays (a drivepop.sensitivity file) as a Dataset."""
    import h5py
    import xarray as xr
    with h5py.File(os.fspath(path), "r") as f:
        data, coords = {}, {}
        for key, d in f.items():
            if not isinstance(d, h5py.Dataset):
                continue
            if h5py.h5ds.is_scale(d.id):  # a scale is the coordinate of its own dimension
                coords[key] = xr.Variable((key,), _read(d), _attrs(d))
            else:
                data[key] = xr.Variable(_scale_dims(d), _read(d), _attrs(d))
        return xr.Dataset(data, coords=coords, attrs=_attrs(f))


def _tables(path):
    """Every group of a drivepop.reproduce file: a DataFrame when its datasets are 1-D of one
    length (per subject), else a dict of values; the groups' attributes in .attrs / "attrs"."""
    import h5py
    import pandas as pd
    out = {}

    def visit(name, g):
        if not isinstance(g, h5py.Group):
            return
        cols = {k: _read(d) for k, d in g.items() if isinstance(d, h5py.Dataset)}
        if not cols:
            return
        lengths = {c.shape for c in cols.values()}
        if len(lengths) == 1 and len(next(iter(lengths))) == 1:
            t = pd.DataFrame(cols)
            t.attrs.update(_attrs(g))
        else:
            t = {k: (v.item() if v.ndim == 0 else v) for k, v in cols.items()}
            t["attrs"] = _attrs(g)
        out[name] = t

    with h5py.File(os.fspath(path), "r") as f:
        f.visititems(visit)
    return out


def sensitivity(study, *, threads=0, seed=None, progress=None, out=None):
    """`drivepop sensitivity`: Shapley effects and Sobol indices of the study's [sensitivity]
    outputs (docs/science/sensitivity.md), as the Dataset of its file (dims output, input,
    sobol_input); ``out=path`` keeps the file. `progress` is called after each batch as
    progress(batch, runs, max_runs, widest_interval, target_width)."""
    if seed is not None:
        study = study.replace(seed=seed)
    if progress is not None and not callable(progress):
        raise TypeError("progress is None or a callable(batch, runs, max_runs, widest, target)")
    folder = tempfile.mkdtemp(prefix="drivepop-")
    try:
        path = os.path.join(folder, "sensitivity.h5") if out is None else os.fspath(out)
        if out is not None and os.path.exists(path):
            raise FileExistsError(17, "the sensitivity file exists", path)
        _core.sensitivity(study._core, path, int(threads), progress,
                          "python: drivepop.Study.sensitivity")
        return open_labelled(path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def reproduce(*, seed=1975, environment="default", profile=True, threads=0, out=None):
    """`drivepop reproduce`: the thesis pipeline (Table 2, the calibration against Table 3,
    Phase 2 against Tables 4-5, Table 6; docs/science/calibration.md). Returns a dict: "report"
    (the Markdown report `--report` writes) and one entry per group of the `--out` file
    ("table2", "calibration", "phase2", "table6/thesis", ...): a DataFrame for the per-subject
    groups, else a dict. ``profile=False`` skips the objective's profile (`--no-profile`);
    ``out=path`` keeps the file."""
    if environment not in ("default", "table3"):
        raise ValueError(f"environment = {environment!r} violates: default or table3")
    folder = tempfile.mkdtemp(prefix="drivepop-")
    try:
        path = os.path.join(folder, "reproduce.h5") if out is None else os.fspath(out)
        if out is not None and os.path.exists(path):
            raise FileExistsError(17, "the reproduction file exists", path)
        report = _core.reproduce(int(seed), environment, bool(profile), int(threads), path,
                                 "python: drivepop.reproduce")
        return {"report": report, **_tables(path)}
    finally:
        shutil.rmtree(folder, ignore_errors=True)
