"""drivepop.simulate: `drivepop simulate` from Python (docs/python.md)."""
import os
import shutil
import tempfile

from . import _core
from ._population import _columns
from ._results import open_results


def _driver_columns(drivers):
    names, columns, _ = _columns(drivers)
    by_name = dict(zip(names, columns))
    out = []
    for c in _core.driver_columns():
        if c not in by_name:
            raise KeyError(f"drivers: column '{c}' missing (a driver has "
                           f"{', '.join(_core.driver_columns())})")
        out.append(by_name.pop(c))
    if by_name:
        raise ValueError(f"drivers: unknown column '{next(iter(by_name))}' (a driver has "
                         f"{', '.join(_core.driver_columns())})")
    return out


def simulate(drivers=None, study=None, *, seed=None, record=False, threads=0, out=None):
    """Each driver (a DataFrame, dict of arrays or structured array with the driver file's
    columns k_y, k_psi, y0, psi0, tau, ms_delta_h, ms_y_m; None: the ten Phase-2 drivers of
    Table 4) `simulation.replicates` times on the study's one vehicle (a Study without sweep
    axes; None: every key at its default). Returns the results as an xarray.Dataset (the file
    `drivepop simulate --out` writes: /runs with V = 1, /drivers); with ``record=True`` also the
    time histories of replicate 0, one dict per driver of arrays t, y, psi, delta, delta_l,
    delta_h, y_m, gust (s, ft, deg, deg, deg, deg, ft, the gust entry's unit), handed over
    without a copy (each array owns its memory): ``(ds, histories)``. ``out=path`` keeps the
    file there (refused if it exists)."""
    from ._study import Study
    study = Study() if study is None else study
    if not isinstance(study, Study):
        raise TypeError(f"study is a drivepop.Study, not {type(study).__name__}")
    if seed is not None:
        study = study.replace(seed=seed)
    columns = [] if drivers is None else _driver_columns(drivers)
    if out is not None and os.path.exists(out):
        raise FileExistsError(17, "the results file exists", os.fspath(out))
    folder = tempfile.mkdtemp(prefix="drivepop-")
    try:
        path = os.path.join(folder, "simulate.h5") if out is None else os.fspath(out)
        histories, _ = _core.simulate(study._core, [list(map(float, c)) for c in columns],
                                      bool(record), int(threads), path,
                                      "python: drivepop.simulate")
        ds = open_results(path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return (ds, histories) if record else ds


__all__ = ["simulate"]
