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

__all__ = [
    "provenance",
    "write_netcdf",
    "read_netcdf",
    "cell_index",
    "CELL_MISSING",
    "STATUS_WORDS",
    "status_variables",
    "result_attrs",
    "status_scalars",
    "index_coord",
]

#: The per-member outcome words of every result: ``"ok"`` (integrated to the end),
#: ``"adapted"`` (flexible: finished after the solver reduced dt), ``"unstable"`` (flexible:
#: stopped by the stability guard), ``"exited"`` (left a bounded domain), ``"not_converged"``
#: (an iteration, e.g. a Newton corrector, did not converge) and ``"failed"`` (an integration
#: failed). The reason, where there is one, is in the companion ``..._reason`` variable.
STATUS_WORDS = ("ok", "adapted", "unstable", "exited", "not_converged", "failed")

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
    """Package versions, Python, platform and the UTC time (netCDF-safe strings).

    Notes
    -----
    Strings only (no units); they are written into every result's attributes (docs/chaos_engine.md,
    "Result schema of trajectories").

    Examples
    --------
    >>> from chaosfil.results import provenance
    >>> p = provenance()
    >>> p["version_chaosfil"], "created_utc" in p
    ('0.1.0', True)
    """
    out = dict(_static_provenance())
    out["created_utc"] = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return out


#: Cell index of a sample that is NaN (a failed member, or a member of a bounded scene after
#: its exit): the int64 minimum.
CELL_MISSING = np.iinfo(np.int64).min


def cell_index(coord: np.ndarray, W: float) -> np.ndarray:
    """Index of the unit cell (side 2W) holding ``coord``; cell 0 is ``[-W, W)`` (units of L).

    A NaN coordinate gets :data:`CELL_MISSING`.

    Notes
    -----
    The unit cell of four counter-rotating vortices of Hu, Chu, Shelley & Zhang (main text Eq. 1),
    side 2W; docs/model.md.

    Examples
    --------
    Cells of side ``2W`` (here ``W = 1``, units of L), cell 0 being ``[-1, 1)``:

    >>> import numpy as np
    >>> from chaosfil.results import cell_index
    >>> cell_index(np.array([-1.5, -1.0, 0.99, 1.0, 3.0]), 1.0).tolist()
    [-1, 0, 0, 1, 2]
    """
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
    """Write a chaosfil result to NetCDF (object variables stored as strings).

    Notes
    -----
    Variables keep their units (x, y in L, theta in rad, time in L/U0) in their ``units``
    attributes; the layout is the result schema of docs/chaos_engine.md.

    Examples
    --------
    >>> import os, tempfile
    >>> import chaosfil as cf
    >>> ds = cf.run(cf.Scene(cf.CellularFlow(1.0), ic=(0.1, 0.1, 0.5), t_end=1.0, dt_sample=0.5))
    >>> path = cf.write_netcdf(ds, os.path.join(tempfile.mkdtemp(), "run.nc"))
    >>> back = cf.read_netcdf(path)
    >>> bool((back.x == ds.x).all()), cf.Scene.from_result(back) == cf.Scene.from_result(ds)
    (True, True)
    """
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
    """Read a result written by :func:`write_netcdf` (loaded into memory).

    Notes
    -----
    Units as written (x, y in L, theta in rad, time in L/U0); the layout is the result schema of
    docs/chaos_engine.md.

    Examples
    --------
    >>> import os, tempfile
    >>> import chaosfil as cf
    >>> scene = cf.Scene(cf.CellularFlow(0.7), ic=(0.1, 0.1, 0.5), t_end=1.0, dt_sample=0.5)
    >>> path = cf.write_netcdf(cf.run(scene), os.path.join(tempfile.mkdtemp(), "run.nc"))
    >>> ds = cf.read_netcdf(path)
    >>> ds.x.shape, cf.Scene.from_result(ds) == scene
    ((1, 3), True)
    """
    with xr.open_dataset(path) as ds:
        return ds.load()


def status_variables(
    raw: Any, dim: str = "member", prefix: str = ""
) -> dict[str, tuple[str, np.ndarray, dict[str, str]]]:
    """The ``{prefix}status`` and ``{prefix}status_reason`` variables on ``dim`` from the
    engine's or a solver's outcome strings (a word of :data:`STATUS_WORDS`, or ``"success"``
    for ``"ok"``, followed by the reason: ``"failed near t=3.2: err_nf_state"``).

    Raises
    ------
    ValueError
        For an outcome whose word is not one of :data:`STATUS_WORDS`.

    Examples
    --------
    >>> from chaosfil.results import status_variables
    >>> v = status_variables(["success", "failed near t=3.2: err_nf_state"])
    >>> v["status"][1].tolist(), v["status_reason"][1].tolist()
    (['ok', 'failed'], ['', 'near t=3.2: err_nf_state'])
    """
    words, reasons = [], []
    for r in np.asarray(raw, dtype=str).ravel():
        word, _, reason = r.partition(" ")
        word = "ok" if word == "success" else word
        if word not in STATUS_WORDS:
            raise ValueError(f"status {r!r} does not start with one of {STATUS_WORDS}")
        words.append(word)
        reasons.append(reason)
    meanings = " ".join(STATUS_WORDS)
    return {
        f"{prefix}status": (
            dim,
            np.array(words, dtype=str),
            {"long_name": "outcome", "flag_meanings": meanings},
        ),
        f"{prefix}status_reason": (
            dim,
            np.array(reasons, dtype=str),
            {"long_name": "why the outcome is not ok (empty when it is)"},
        ),
    }


def index_coord(
    dim: str, values: Any = None, long_name: str = "ensemble member", n: int | None = None
) -> tuple[str, np.ndarray, dict[str, str]]:
    """A coordinate that counts things (members, steps, replicates), with units ``"1"``.

    Returns ``(dim, values, {"units": "1", "long_name": long_name})``, ``values`` by default
    ``0 .. n - 1``.

    Examples
    --------
    >>> from chaosfil.results import index_coord
    >>> dim, values, attrs = index_coord("member", n=3)
    >>> values.tolist(), attrs
    ([0, 1, 2], {'units': '1', 'long_name': 'ensemble member'})
    """
    v = np.arange(n) if values is None else np.asarray(values)
    return (dim, v, {"units": "1", "long_name": long_name})


def result_attrs(system: Any = None, **settings: Any) -> dict[str, Any]:
    """The attributes every result carries: :func:`provenance`, the system's
    ``describe()`` (``system_*``) and the analysis settings given (netCDF-safe values).

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.results import result_attrs
    >>> a = result_attrs(cf.RigidFilament(cf.CellularFlow(1.0)), tol=1e-10)
    >>> a["system_kind"], a["tol"], "version_chaosfil" in a
    ('rigid_filament', 1e-10, True)
    """
    out = provenance()
    if system is not None:
        out.update(system.describe())
    out.update({k: _safe_attr(v) for k, v in settings.items()})
    return out


def status_scalars(raw: str, prefix: str = "") -> dict[str, tuple[tuple[()], Any, dict[str, str]]]:
    """:func:`status_variables` of a result with one outcome (a fit), as 0-d variables.

    Examples
    --------
    >>> from chaosfil.results import status_scalars
    >>> v = status_scalars("ok")
    >>> str(v["status"][1]), str(v["status_reason"][1])
    ('ok', '')
    """
    return {k: ((), v[1][0], v[2]) for k, v in status_variables([raw], prefix=prefix).items()}


def complex_variables(
    name: str, dims: tuple[str, ...], values: Any, long_name: str, modulus: bool = False
) -> dict[str, tuple[tuple[str, ...], np.ndarray, dict[str, str]]]:
    """Dataset variables of a complex, dimensionless array (netCDF has no complex type):
    ``<name>_real`` and ``<name>_imag``, with ``modulus`` also ``<name>_abs``.

    Examples
    --------
    >>> sorted(complex_variables("mu", ("k",), [1j, 2.0], "multiplier", modulus=True))
    ['mu_abs', 'mu_imag', 'mu_real']
    """
    z = np.asarray(values, dtype=complex)
    parts = {"real": (z.real, "real part"), "imag": (z.imag, "imaginary part")}
    if modulus:
        parts["abs"] = (np.abs(z), "modulus")
    return {
        f"{name}_{k}": (dims, v, {"units": "1", "long_name": f"{long_name}, {what}"})
        for k, (v, what) in parts.items()
    }
