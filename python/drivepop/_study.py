"""drivepop.Study: an immutable, checked study (docs/python.md)."""
import copy
import numbers
import os
import re
import shutil
import tempfile
import tomllib

from . import _core, _toml
from ._results import open_results


def _key_kind(key):
    """('numeric', units) or ('setting', ''): the key resolved by the configuration's registry
    (KeyError for an unknown key). The one place a key is resolved."""
    if not isinstance(key, str):
        raise TypeError(f"a configuration key is a str, not {type(key).__name__}")
    return _core.resolve_key(key)


def _numeric_value(key, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{key} is a number ({_core.resolve_key(key)[1] or 'no units'}), "
                        f"not {type(value).__name__} ({value!r})")
    return float(value)


def _progress_callback(progress):
    """(callback(done, total) or None, close())."""
    if progress is None or progress is False:
        return None, lambda: None
    if callable(progress):
        return progress, lambda: None
    if progress is True:
        from tqdm.auto import tqdm
        bar = {}

        def update(done, total):
            if "bar" not in bar:
                bar["bar"] = tqdm(total=total, unit="runs", desc="drivepop sweep")
            bar["bar"].update(done - bar["bar"].n)

        return update, lambda: bar["bar"].close() if "bar" in bar else None
    raise TypeError(f"progress is True, False, None or a callable(done, total), not {progress!r}")


class Study:
    """A study: a configuration (the keys of docs/guide/configuration.md), its variants and its
    drivers, checked when made and never changed; ``with_axis`` and ``replace`` return new
    studies.

    ``Study(dict)`` takes the keys of a study file, nested (``{"vehicle": {"gain_scale": 0.002}}``)
    or dotted (``{"vehicle.gain_scale": 0.002}``), sweep axes as
    ``{"sweep": {"axis": [{"parameter": ..., "values": [...]}]}}``; ``Study()`` is every key at
    its default (one variant); ``Study.default()`` the built-in default study of
    ``drivepop sweep``; ``Study.from_toml(path_or_text)`` a study file. Bad input raises
    ValueError with the command line's one-line message, an unknown key KeyError, a value of
    the wrong type TypeError.
    """

    __slots__ = ("_core", "_given", "_label")

    def __init__(self, config=None, *, base_dir=""):
        given = _toml.nest({} if config is None else config)
        core = self._build(given, {}, "Study(dict)", os.fspath(base_dir))
        self._init(core, given, "Study(dict)")

    # ---- construction ----------------------------------------------------------------------

    def _init(self, core, given, label):
        object.__setattr__(self, "_core", core)
        object.__setattr__(self, "_given", given)
        object.__setattr__(self, "_label", label)

    @classmethod
    def _make(cls, core, given, label):
        s = cls.__new__(cls)
        s._init(core, given, label)
        return s

    @staticmethod
    def _build(given, origins, label, base_dir):
        """The core study of `given`: parsed from its TOML text; a message naming a line of that
        text names the key's origin instead (its file:line, or the call that set it)."""
        text, line_keys = _toml.dump(given)
        try:
            core = _core.CoreStudy.from_text(text, label, base_dir)
        except ValueError as e:
            where = re.compile(re.escape(label) + r":(\d+)")
            msg = where.sub(lambda m: origins.get(line_keys.get(int(m[1])), label), str(e))
            if "unknown key" in msg:
                raise KeyError(msg) from None
            raise ValueError(msg) from None
        core.set_origins(origins)
        return core

    @classmethod
    def from_toml(cls, path_or_text, *, base_dir=None):
        """A study from a TOML file (a path, or a str naming an existing file) or from TOML
        text; relative names in it (population.file) resolve next to the file (text: in
        `base_dir`, default the working directory)."""
        if isinstance(path_or_text, os.PathLike) or (
                isinstance(path_or_text, str) and "\n" not in path_or_text
                and "=" not in path_or_text):
            path = os.fspath(path_or_text)
            if not os.path.isfile(path):
                raise FileNotFoundError(2, "no such study file", path)
            core = _core.CoreStudy.from_file(path)
            with open(path, "rb") as f:
                given = tomllib.load(f)
            return cls._make(core, given, path)
        if not isinstance(path_or_text, str):
            raise TypeError(f"from_toml takes a path or TOML text, not {type(path_or_text).__name__}")
        core = _core.CoreStudy.from_text(path_or_text, "<toml>", os.fspath(base_dir or ""))
        return cls._make(core, tomllib.loads(path_or_text), "<toml>")

    @classmethod
    def default(cls):
        """The built-in default study (`drivepop sweep` without CONFIG, docs/guide/sweeps.md):
        1000 drivers fitted to the ten subjects, the thesis vehicle over 5 speeds x 5 gains."""
        full = tomllib.loads(_core.default_config_toml())
        defaults = _toml.flatten(tomllib.loads(_core.defaults_toml()))
        given = _toml.nest({k: v for k, v in _toml.flatten(full).items()
                            if k in _toml.TABLE_ARRAYS or defaults.get(k) != v})
        return cls._make(cls._build(given, {}, "default study", ""), given, "default study")

    # ---- what-if -----------------------------------------------------------------------------

    def _derive(self, given, changed, call):
        origins = dict(self._core.origins())
        origins.update({k: call for k in changed})
        core = self._build(given, origins, self._core.source or self._label, self._core.base_dir)
        return Study._make(core, given, self._label)

    def with_axis(self, key, values):
        """A new study with a sweep axis over the numeric key, or over course.kind with course
        names (a list of courses), replacing an axis of that key."""
        if key == "course.kind":  # names, each read as the configuration reads course.kind
            vals = list(_toml._plain(values, key))
        else:
            kind, _ = _key_kind(key)
            if kind != "numeric":
                raise ValueError(f"with_axis({key!r}): sweep.axis '{key}' violates: a numeric "
                                 "key (drivepop.numeric_keys()) or course.kind")
            vals = [_numeric_value(key, v) for v in _toml._plain(values, key)]
        given = copy.deepcopy(self._given)
        axes = given.setdefault("sweep", {}).setdefault("axis", [])
        axes[:] = [a for a in axes if a.get("parameter") != key]
        axes.append({"parameter": key, "values": vals})
        return self._derive(given, [key], f"with_axis({key})")

    def without_axes(self):
        """A new study without sweep axes (one variant)."""
        given = copy.deepcopy(self._given)
        given.get("sweep", {}).pop("axis", None)
        return self._derive(given, [], "without_axes()")

    def replace(self, changes=None, /, **keys):
        """A new study with keys set: ``replace({"vehicle.gain_scale": 0.002}, seed=3)`` or
        ``replace(vehicle={"gain_scale": 0.002})``; a value of None removes the key (its
        default again)."""
        flat = _toml.flatten(_toml.nest({**(changes or {}), **keys}))
        given = copy.deepcopy(self._given)
        for key, value in flat.items():
            kind, _ = _key_kind(key)
            section, _, name = key.rpartition(".")
            table = given.setdefault(section, {}) if section else given
            if value is None:
                table.pop(name, None)
            else:
                table[name] = _numeric_value(key, value) if kind == "numeric" else value
        return self._derive(given, list(flat), "replace(" + ", ".join(flat) + ")")

    # ---- reading -----------------------------------------------------------------------------

    def to_toml(self, full=False):
        """The study as TOML: the keys given (full=True: every key that acts, defaults included,
        as results files store it)."""
        return self._core.to_toml() if full else _toml.dump(self._given)[0]

    def __repr__(self):
        return (f"# drivepop.Study ({self._label}): {self._core.variant_count()} variants\n"
                + self.to_toml())

    def __setattr__(self, name, value):
        raise AttributeError("a Study is immutable: use replace() or with_axis()")

    def __eq__(self, other):
        return isinstance(other, Study) and self.to_toml(True) == other.to_toml(True)

    def __hash__(self):
        return hash(self.to_toml(True))

    def __getitem__(self, key):
        """The value of a numeric key (its default when not given)."""
        kind, _ = _key_kind(key)
        if kind != "numeric":
            raise KeyError(f"{key} is not a numeric key")
        return self._core.get_numeric(key)

    @property
    def seed(self):
        return self._core.seed

    @property
    def drivers(self):
        """The study's drivers (resolved: fitted and sampled, or read), a pandas DataFrame."""
        import pandas as pd
        return pd.DataFrame(self._core.drivers())

    @property
    def variants(self):
        """The variants: label and one column per axis, a pandas DataFrame."""
        import pandas as pd
        labels, axes = self._core.variants()
        return pd.DataFrame({"label": labels, **{k: v for k, _, v in axes}})

    # ---- running -----------------------------------------------------------------------------

    def to_hdf5(self, path, *, threads=0, seed=None, progress=False, stability=False,
                resume=False, force=False, block_drivers=0):
        """Runs the sweep into the results file `path` (what `drivepop sweep` writes: OUT.part
        with checkpoints, renamed when complete; docs/guide/results-format.md) and returns the
        run's report (a dict). Ctrl-C raises KeyboardInterrupt once the blocks in flight are
        written and leaves OUT.part for resume=True, as the command line does."""
        study = self if seed is None else self.replace(seed=seed)
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise FileNotFoundError(2, "no such directory for the results file", folder)
        callback, close = _progress_callback(progress)
        try:
            return _core.sweep(study._core, path, threads=threads, block_drivers=block_drivers,
                               resume=resume, force=force, stability=stability,
                               progress=callback, command="python: drivepop.Study.to_hdf5")
        finally:
            close()

    def sweep(self, *, threads=0, seed=None, progress=False, stability=False, block_drivers=0):
        """Runs the sweep and returns its results as an xarray.Dataset (open_results of the
        file the sweep wrote, in memory; the file is removed)."""
        folder = tempfile.mkdtemp(prefix="drivepop-")
        try:
            path = os.path.join(folder, "results.h5")
            self.to_hdf5(path, threads=threads, seed=seed, progress=progress,
                         stability=stability, block_drivers=block_drivers)
            return open_results(path)
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    def stability(self, *, boundary=None, boundary_range=None, bootstrap=200, populations=0,
                  threads=0, seed=None, out=None):
        """`drivepop stability`: margins and limit cycles of every (variant, driver) pair, and
        with ``boundary="vehicle.speed_ft_per_s"`` the values at which 1 %, 5 %, 50 % of the
        drivers are unstable (``boundary_range=(low, high)``, default a decade either side of
        the configured value; ``populations=P`` adds intervals over refitted populations).
        Returns an xarray.Dataset (``stability_*`` and ``boundary_*`` variables, the drivers);
        with ``out=path`` the file is also kept there (written atomically)."""
        study = self if seed is None else self.replace(seed=seed)
        if boundary is not None:
            kind, _ = _key_kind(boundary)
            if kind != "numeric":
                raise ValueError(f"boundary = \"{boundary}\" violates: a numeric vehicle key")
        low, high = (float("nan"), float("nan"))
        if boundary_range is not None:
            low, high = (_numeric_value("boundary_range", v) for v in boundary_range)
        folder = tempfile.mkdtemp(prefix="drivepop-")
        try:
            path = os.path.join(folder, "stability.h5") if out is None else os.fspath(out)
            _core.stability(study._core, path, boundary=boundary or "", low=low, high=high,
                            bootstrap=int(bootstrap), populations=int(populations),
                            threads=int(threads), command="python: drivepop.Study.stability")
            return open_results(path)
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    def sensitivity(self, *, threads=0, seed=None, progress=None, out=None):
        """`drivepop sensitivity`: Shapley effects and Sobol indices of the study's
        [sensitivity] outputs as the Dataset of its file (dims output, input, sobol_input);
        ``out=path`` keeps the file; `progress(batch, runs, max_runs, widest, target)` after
        each batch."""
        from ._analyses import sensitivity
        return sensitivity(self, threads=threads, seed=seed, progress=progress, out=out)
