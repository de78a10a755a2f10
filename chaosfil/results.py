"""Results as xarray Datasets with their provenance, and their NetCDF round trip.

Every public result carries the scene that produced it (as TOML text), the package versions and
the numerical settings in ``attrs``; what later code needs (member, time, ...) lives in dims and
coords with ``units`` and ``long_name``. attrs hold only netCDF-safe values (str, numbers).
"""

from __future__ import annotations

import datetime as _dt
import functools
import importlib.metadata as _md
import platform
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

__all__ = ["provenance", "write_netcdf", "read_netcdf", "cell_index", "CELL_MISSING"]

_PACKAGES = ("chaosfil", "heyoka", "numpy", "scipy", "numba", "sympy", "xarray")


@functools.lru_cache(maxsize=1)
def _static_provenance() -> tuple[tuple[str, str], ...]:
    """Package versions, Python and platform, read once per process (parsing installed
    metadata costs ~0.5 ms per package)."""
    out = {}
    for p in _PACKAGES:
        try:
            out[f"version_{p}"] = _md.version(p)
        except _md.PackageNotFoundError:
            out[f"version_{p}"] = "not installed"
    out["python"] = platform.python_version()
    out["platform"] = platform.platform()
    return tuple(out.items())


def provenance() -> dict[str, str]:
    """Package versions, Python, platform and the UTC time (netCDF-safe strings)."""
    out = dict(_static_provenance())
    out["created_utc"] = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return out


#: Cell index of a sample that is NaN (a failed member, or a member of a bounded scene after
#: its exit): the int64 minimum.
CELL_MISSING = np.iinfo(np.int64).min


def cell_index(coord: np.ndarray, W: float) -> np.ndarray:
    """Index of the unit cell (side 2W) holding ``coord``; cell 0 is ``[-W, W)`` (units of L).

    A NaN coordinate gets :data:`CELL_MISSING`."""
    c = np.floor((np.asarray(coord) + W) / (2.0 * W))
    ok = np.isfinite(c)
    if ok.all():
        return c.astype(np.int64)
    out = np.full(c.shape, CELL_MISSING, dtype=np.int64)
    out[ok] = c[ok].astype(np.int64)
    return out


def _safe_attr(v: Any) -> Any:
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, str | int | float | np.integer | np.floating):
        return v
    if isinstance(v, list | tuple | np.ndarray) and all(
        isinstance(e, int | float | np.integer | np.floating) for e in np.ravel(v)
    ):
        return np.asarray(v)
    return str(v)


def write_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a chaosfil result to NetCDF (object variables stored as strings)."""
    path = Path(path)
    out = ds.copy()
    out.attrs = {k: _safe_attr(v) for k, v in ds.attrs.items()}
    for name, var in out.variables.items():
        if var.dtype == object:
            out[name] = var.astype(str)
        var.attrs = {k: _safe_attr(v) for k, v in var.attrs.items()}
    out.to_netcdf(path)
    return path


def read_netcdf(path: str | Path) -> xr.Dataset:
    """Read a result written by :func:`write_netcdf` (loaded into memory)."""
    with xr.open_dataset(path) as ds:
        return ds.load()
