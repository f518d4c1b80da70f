"""drivepop: Monte Carlo populations of drivers in the lane-keeping task (Carson 1975), from
Python (docs/python.md).

    import drivepop
    study = drivepop.Study.default()              # the built-in default study
    ds = study.sweep(threads=2, progress=True)    # xarray.Dataset: runs, summary, drivers
    ds.summary_stable_fraction                    # per variant

A study is immutable: ``study.with_axis("vehicle.gain_scale", [...])`` and
``study.replace({"population.n": 200}, seed=3)`` return new ones. Bad input raises ValueError
with the command line's one-line message; I/O failures raise OSError.
"""
from . import _core
from ._analyses import reproduce
from ._population import PopulationModel, fit, read_model
from ._results import open_results
from ._simulate import simulate
from ._study import Study

__version__ = _core.__version__


def stability(study, **options):
    """The same as ``study.stability(**options)`` (`drivepop stability`)."""
    return study.stability(**options)


def sensitivity(study, **options):
    """The same as ``study.sensitivity(**options)`` (`drivepop sensitivity`)."""
    return study.sensitivity(**options)


def numeric_keys():
    """The configuration keys a sweep axis may set (docs/guide/configuration.md)."""
    return list(_core.numeric_keys())


__all__ = ["Study", "PopulationModel", "fit", "read_model", "open_results", "simulate", "stability",
           "sensitivity", "reproduce",
           "numeric_keys",
           "__version__"]
