"""drivepop.fit and PopulationModel: the population model of subjects' parameters
(docs/science/population.md), as `drivepop fit` and `drivepop sample` make and use it."""
import os

import numpy as np

from . import _core

_ID_COLUMNS = ("model", "subject", "id")


def _columns(subjects):
    """(names, columns, ids) of a DataFrame, a mapping of arrays or a structured array."""
    if hasattr(subjects, "dtype") and getattr(subjects.dtype, "names", None):
        data = {n: subjects[n] for n in subjects.dtype.names}
    elif hasattr(subjects, "columns") and hasattr(subjects, "__getitem__"):
        data = {str(c): subjects[c].to_numpy() for c in subjects.columns}
    elif hasattr(subjects, "items"):
        data = {str(k): np.asarray(v) for k, v in subjects.items()}
    else:
        raise TypeError("subjects are a pandas DataFrame, a dict of arrays or a NumPy structured "
                        f"array, not {type(subjects).__name__}")
    ids = []
    for c in _ID_COLUMNS:
        if c in data:
            ids = [str(x) for x in data.pop(c)]
            break
    names = [n.lower() for n in data]
    try:
        columns = [np.asarray(v, dtype=float).ravel().tolist() for v in data.values()]
    except (TypeError, ValueError) as e:
        raise TypeError(f"subject columns are numbers: {e}") from None
    return names, columns, ids


class PopulationModel:
    """A fitted population model: hurdle marginals chosen by AICc, a shrunk Gaussian copula,
    bootstrap intervals. ``repr`` and ``to_toml()`` are its model file (`drivepop fit --out`)."""

    __slots__ = ("_core",)

    def __init__(self, core):
        object.__setattr__(self, "_core", core)

    def __setattr__(self, name, value):
        raise AttributeError("a PopulationModel is immutable")

    @property
    def marginals(self):
        """One row per free parameter: family, its parameters, P(0), zeros and positives."""
        import pandas as pd
        rows = self._core.marginals()
        return pd.DataFrame(rows).set_index("parameter")

    @property
    def correlation(self):
        """The copula's correlation matrix (free parameters x free parameters)."""
        import pandas as pd
        names = _core.free_parameters()
        return pd.DataFrame(self._core.correlation(), index=names, columns=names)

    @property
    def subjects(self):
        import pandas as pd
        return pd.DataFrame(self._core.subjects(), columns=_core.free_parameters(),
                            index=pd.Index(self._core.ids(), name="subject"))

    def sample(self, n, *, seed=1, method="mc", threads=0):
        """n synthetic drivers (`drivepop sample`: mc, lhs or sobol) as a DataFrame with the
        driver file's columns."""
        import pandas as pd
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"n is an int, not {type(n).__name__}")
        if n < 1:
            raise ValueError(f"n = {n} violates >= 1")
        return pd.DataFrame(self._core.sample(int(n), int(seed), str(method), int(threads)))

    def loso(self):
        """The leave-one-subject-out predictive comparison (`drivepop fit --loso`) as a
        DataFrame, one model a row; attrs["report"] is the command's table."""
        import pandas as pd
        rows, report = self._core.loso()
        df = pd.DataFrame(rows).set_index("model")
        df.attrs["report"] = report
        return df

    def report(self):
        """What `drivepop fit` prints: every candidate family and the copula."""
        return self._core.report()

    def to_toml(self):
        return self._core.to_toml()

    def to_file(self, path):
        """Writes the model file (`drivepop sample --model` reads it)."""
        self._core.write(os.fspath(path))

    def __repr__(self):
        return self.to_toml()


def fit(subjects=None, *, seed=1, bootstrap=1000, ci_level=0.95):
    """Fits the population model to subjects (a DataFrame, dict of arrays or structured array
    with the columns k_y, k_psi, y0, psi0, ms_delta_h, ms_y_m, optionally tau and an id column
    model|subject|id; one subject a row); None: the thesis's ten subjects (Table 4). Bad values
    raise ValueError naming "subjects:<row>" and the column, as `drivepop fit` names the CSV
    line."""
    if subjects is None:
        return PopulationModel(_core.fit_thesis(int(seed), int(bootstrap), float(ci_level)))
    names, columns, ids = _columns(subjects)
    return PopulationModel(_core.fit_columns(names, columns, ids, "subjects", int(seed),
                                             int(bootstrap), float(ci_level)))


def read_model(path_or_text):
    """A model file (path) or its TOML text."""
    if isinstance(path_or_text, os.PathLike) or (
            isinstance(path_or_text, str) and "\n" not in path_or_text):
        return PopulationModel(_core.read_model(os.fspath(path_or_text)))
    return PopulationModel(_core.parse_model(path_or_text, "<toml>"))
