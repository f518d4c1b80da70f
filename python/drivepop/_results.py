"""drivepop.open_results: a results file (format 1 or 2) as one xarray.Dataset (docs/python.md)."""
import os

import numpy as np

# HDF5 dimension-scale and netCDF bookkeeping, not a dataset's meaning.
_SKIP_ATTRS = {"DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME", "_Netcdf4Dimid",
               "_Netcdf4Coordinates", "coordinates", "dims"}
_DIMS = ("variant", "driver", "replicate")
# Group -> (prefix of its variables in the combined dataset, dims by number of axes).
_GROUPS = {
    "runs": ("", {3: _DIMS, 4: _DIMS + ("segment",)}),
    "summary": ("summary_", {1: ("variant",), 2: ("variant", "segment")}),
    "drivers": ("drivers_", {1: ("driver",)}),
    "stability": ("stability_", {2: ("variant", "driver"), 1: ("variant",)}),
    "adaptation": ("adaptation_", {2: ("variant", "driver")}),
}


def _value(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray) and v.dtype.kind in "OS":
        return [_value(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _attrs(obj):
    return {k: _value(v) for k, v in obj.attrs.items() if k not in _SKIP_ATTRS}


def _read(d):
    if d.dtype.kind in "OS":
        return np.asarray(d.asstr()[...], dtype=object)
    return d[...]


def _check(f, path):
    fmt = _value(f.attrs.get("format", ""))
    version = _value(f.attrs.get("format_version", 0))
    if fmt not in ("drivepop.results", "drivepop.drivers"):
        raise ValueError(f"{path}: not a drivepop results file (format = {fmt!r})")
    if version not in (1, 2):
        raise ValueError(f"{path}: format_version = {version} of {fmt} is not known "
                         "(this drivepop reads 1 and 2)")


def _coords(f):
    """variant, driver, replicate, segment and, along variant, label and the swept parameters."""
    import h5py
    import xarray as xr
    coords = {}
    v = f.get("variants")
    if v is not None:
        n = len(v["label"])
        coords["variant"] = ("variant", np.arange(n, dtype=np.int64))
        for name, d in v.items():
            if isinstance(d, h5py.Dataset) and name != "variant":
                coords[name] = xr.Variable("variant", _read(d), _attrs(d))
    if "drivers" in f:
        n = len(f["drivers/k_y"])
        coords["driver"] = ("driver", np.arange(n, dtype=np.int64))
    if "runs/segment" in f:  # a course's segments: their names along the segment axis
        coords["segment"] = xr.Variable("segment", _read(f["runs/segment"]),
                                        _attrs(f["runs/segment"]))
    return coords


def _group_vars(f, name, prefix, coords):
    import h5py
    import xarray as xr
    g = f.get(name)
    if not isinstance(g, h5py.Group):
        return {}
    _, by_rank = _GROUPS[name]
    out = {}
    for key, d in g.items():
        if not isinstance(d, h5py.Dataset) or key in _DIMS or key in coords:
            continue
        data = _read(d)
        if name == "runs" and data.ndim == 2:  # format 1 with R = 1: (V, N)
            data = data[:, :, np.newaxis]
        dims = by_rank.get(data.ndim)
        if dims is None:
            continue
        out[prefix + key] = xr.Variable(dims, data, _attrs(d))
    return out


def _scale_dims(d):
    """The names of the dimension scales attached to each axis (netCDF-4's model)."""
    dims = []
    for i, axis in enumerate(d.dims):
        scales = list(axis.values())
        dims.append(scales[0].name.rsplit("/", 1)[-1] if scales else f"{d.name.rsplit('/', 1)[-1]}_dim{i}")
    return tuple(dims)


def _boundary_vars(f, prefix):
    """/stability/boundary: its datasets on their own scales (grid, fraction, population)."""
    import h5py
    import xarray as xr
    g = f.get("stability/boundary")
    if not isinstance(g, h5py.Group):
        return {}, {}, {}
    data, coords = {}, {}
    for key, d in g.items():
        if not isinstance(d, h5py.Dataset):
            continue
        dims = _scale_dims(d)
        if key in ("grid", "fraction", "population"):
            coords[key] = xr.Variable((key,), _read(d), _attrs(d))
        else:
            data[prefix + key] = xr.Variable(dims, _read(d), _attrs(d))
    return data, coords, {"boundary_" + k: _value(v) for k, v in g.attrs.items()}


def open_results(path, group=None):
    """A results file as an xarray.Dataset, read into memory (the file is closed).

    Without `group`: one dataset with dims variant, driver, replicate (and segment, a course's
    segments by name, for /runs/segment_* and /summary/segment_*); the variables of /runs
    under their own names, those of /summary, /drivers, /stability and /adaptation prefixed
    ``summary_``, ``drivers_``, ``stability_``, ``adaptation_``; the variants' label and swept
    parameters as coordinates along variant; every variable's ``units`` and ``description``
    as attributes; the file's root attributes (format, seed, config, the base parameters,
    ...) and the group attributes ``grid_axes``/``grid_shape`` in ``attrs``. With `group`
    ("runs", "summary", "drivers", "stability", "adaptation"): that group alone, unprefixed.
    Format 1's (V, N) /runs are read as R = 1. OSError when the file cannot be read,
    ValueError when it is not a drivepop results file of a known version.
    """
    import h5py  # imported on first use: `import drivepop` stays quick
    import xarray as xr
    path = os.fspath(path)
    if group is not None and group not in _GROUPS:
        raise ValueError(f"group = {group!r} violates: one of {', '.join(_GROUPS)}")
    with h5py.File(path, "r") as f:
        _check(f, path)
        coords = _coords(f)
        attrs = _attrs(f)
        for g in ("summary", "variants", "runs"):
            if g in f:
                for k in ("grid_axes", "grid_shape"):
                    if k in f[g].attrs:
                        attrs[k] = _value(f[g].attrs[k])
        names = [group] if group else list(_GROUPS)
        data = {}
        for name in names:
            data.update(_group_vars(f, name, "" if group else _GROUPS[name][0], coords))
        if "stability" in names:
            bdata, bcoords, battrs = _boundary_vars(f, "boundary_")
            data.update(bdata)
            coords.update(bcoords)
            attrs.update(battrs)
    with_replicates = [v for v in data.values() if "replicate" in v.dims]
    if with_replicates:
        r = with_replicates[0].shape[with_replicates[0].dims.index("replicate")]
        coords["replicate"] = ("replicate", np.arange(r, dtype=np.int64))
    used = {d for v in data.values() for d in v.dims}
    coords = {k: c for k, c in coords.items()
              if (c.dims if isinstance(c, xr.Variable) else (c[0],))[0] in used}
    return xr.Dataset(data, coords=coords, attrs=attrs)
