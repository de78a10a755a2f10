"""Tracks in, one representation out: the single input adapter of :mod:`chaosfil.transport`.

Every public function of the package that consumes trajectories calls :func:`as_tracks`, so the
accepted forms and their checks live here only:

* an ``xarray.Dataset`` with variables ``x`` and ``y`` on dims ``(member, time)`` (or just
  ``(time,)``) and a coordinate ``time`` -- what :func:`chaosfil.run` returns;
* a pair ``(x, y)`` of arrays of shape ``(T,)`` (one track) or ``(N, T)`` (``N`` tracks sharing
  one time grid), with either ``dt`` (uniform sampling, ``t = t0 + k dt``) or ``t`` (shape
  ``(T,)``);
* a path (``str`` or ``os.PathLike``) to a CSV of tracked centre-of-mass positions, read by
  :func:`read_tracks_csv`;
* a :class:`Tracks` (returned unchanged).

Missing samples: ``NaN`` at the *start or end* of a member means "not observed" (a CSV track
that starts late or ends early, an integration that stopped) and is trimmed; a ``NaN`` between
finite samples, or any ``inf``, is an error. Units are the caller's: for chaosfil results,
lengths are in ``L`` and time in ``L/U0``.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._validate import finite_array, positive_float

__all__ = ["Tracks", "as_tracks", "read_tracks_csv"]

#: Relative tolerance on sampling intervals when checking uniform sampling.
DT_RTOL = 1e-6


@dataclass(frozen=True, eq=False)
class Tracks:
    """Validated tracks: one ``(t, x, y)`` triple of equal-length 1-D arrays per member.

    Attributes
    ----------
    t, x, y
        Tuples with one float64 array per member (time; position, in the caller's units).
        Each member has at least 2 samples, finite values and strictly increasing ``t``.
    member
        Member labels (1-D array, the ``member`` coordinate of the source when there is one).

    Notes
    -----
    Units are the input's (L and L/U0 for chaosfil results); docs/transport.md.

    Examples
    --------
    >>> import numpy as np
    >>> from chaosfil.transport import as_tracks
    >>> tr = as_tracks((np.arange(4.0), np.zeros(4)), dt=1.0)
    >>> tr.member.tolist(), tr.x[0].tolist()
    ([0], [0.0, 1.0, 2.0, 3.0])
    """

    t: tuple[np.ndarray, ...]
    x: tuple[np.ndarray, ...]
    y: tuple[np.ndarray, ...]
    member: np.ndarray

    def __len__(self) -> int:
        return len(self.x)

    @property
    def lengths(self) -> np.ndarray:
        """Number of samples per member."""
        return np.array([len(a) for a in self.x], dtype=int)

    @property
    def spans(self) -> np.ndarray:
        """Observed duration ``t[-1] - t[0]`` per member (time units)."""
        return np.array([t[-1] - t[0] for t in self.t], dtype=float)

    def uniform_dt(self) -> float:
        """The common sampling interval; ``ValueError`` unless every member is uniformly sampled
        with the same interval (relative tolerance :data:`DT_RTOL`)."""
        dts = []
        for m, t in zip(self.member, self.t, strict=True):
            d = np.diff(t)
            if not np.allclose(d, d[0], rtol=DT_RTOL, atol=0.0):
                raise ValueError(
                    f"tracks must be uniformly sampled in time (MSD by FFT); member {m!r} has "
                    f"intervals between {d.min():g} and {d.max():g}"
                )
            dts.append(float(np.mean(d)))
        dt = float(np.median(dts))
        if not np.allclose(dts, dt, rtol=DT_RTOL, atol=0.0):
            raise ValueError(
                f"all tracks must share one sampling interval; got intervals from {min(dts):g} "
                f"to {max(dts):g}"
            )
        return dt


def _trim(m: Any, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """Drop leading/trailing NaN (not observed); reject interior NaN and any inf."""
    if np.any(np.isinf(x)) or np.any(np.isinf(y)):
        raise ValueError(f"x and y must be finite; member {m!r} contains inf")
    ok = np.isfinite(x) & np.isfinite(y)
    idx = np.flatnonzero(ok)
    if idx.size < 2:
        raise ValueError(f"each track needs >= 2 finite samples; member {m!r} has {idx.size}")
    lo, hi = idx[0], idx[-1] + 1
    if not np.all(ok[lo:hi]):
        raise ValueError(
            f"x and y must be finite; member {m!r} has NaN between finite samples (only leading "
            f"or trailing NaN, meaning 'not observed', are allowed)"
        )
    return t[lo:hi], x[lo:hi], y[lo:hi]


def _build(t: np.ndarray, x: np.ndarray, y: np.ndarray, member: np.ndarray) -> Tracks:
    """Tracks from (N, T) arrays sharing the time grid ``t`` (T,)."""
    t = finite_array("t", t, ndim=1)
    if t.size != x.shape[1]:
        raise ValueError(
            f"t must have one entry per sample: got {t.size} times for {x.shape[1]} samples"
        )
    if t.size >= 2 and not np.all(np.diff(t) > 0):
        raise ValueError("t (time) must be strictly increasing")
    ts, xs, ys = [], [], []
    for i, m in enumerate(member):
        ti, xi, yi = _trim(m, t, x[i], y[i])
        ts.append(ti)
        xs.append(xi)
        ys.append(yi)
    return Tracks(tuple(ts), tuple(xs), tuple(ys), np.asarray(member))


def _from_dataset(ds: xr.Dataset) -> Tracks:
    for v in ("x", "y"):
        if v not in ds:
            raise ValueError(
                f"tracks Dataset must have variables 'x' and 'y'; missing {v!r} "
                f"(has {sorted(map(str, ds.data_vars))})"
            )
    if "time" not in ds.coords:
        raise ValueError("tracks Dataset must have a coordinate 'time'")
    x, y = ds["x"], ds["y"]
    if x.dims != y.dims or x.dims not in (("member", "time"), ("time",)):
        raise ValueError(
            f"x and y must both have dims ('member', 'time') or ('time',); got "
            f"{x.dims} and {y.dims}"
        )
    if x.dims == ("time",):
        x, y = x.expand_dims("member"), y.expand_dims("member")
        member = np.array([ds["member"].item()]) if "member" in ds.coords else np.array([0])
    else:
        member = ds["member"].values if "member" in ds.coords else np.arange(x.shape[0])
    return _build(
        ds["time"].values.astype(float),
        np.asarray(x.values, dtype=float),
        np.asarray(y.values, dtype=float),
        member,
    )


def _from_arrays(x: Any, y: Any, dt: float | None, t: Any, need_time: bool) -> Tracks:
    try:
        xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("x and y must be arrays of real numbers") from None
    if xa.shape != ya.shape or xa.ndim not in (1, 2):
        raise ValueError(
            f"x and y must have the same shape, (T,) or (N, T); got {xa.shape} and {ya.shape}"
        )
    xa, ya = np.atleast_2d(xa), np.atleast_2d(ya)
    if dt is not None and t is not None:
        raise ValueError("give either dt or t, not both")
    if t is None:
        if dt is None and need_time:
            raise ValueError(
                "arrays carry no time: pass dt (sampling interval, > 0) or t (times, shape (T,))"
            )
        step = 1.0 if dt is None else positive_float("dt", dt)
        t = step * np.arange(xa.shape[1], dtype=float)
    return _build(np.asarray(t, dtype=float), xa, ya, np.arange(xa.shape[0]))


def as_tracks(
    tracks: Any, y: Any = None, *, dt: float | None = None, t: Any = None, need_time: bool = True
) -> Tracks:
    """Validate any accepted form of tracks (see the module docstring) into :class:`Tracks`.

    Parameters
    ----------
    tracks
        ``xarray.Dataset``, ``(x, y)`` pair of arrays, CSV path, or :class:`Tracks`; if ``y`` is
        given, ``tracks`` is the ``x`` array.
    y
        The ``y`` array when ``tracks`` is the ``x`` array.
    dt, t
        Time of array input: sampling interval (``> 0``) or times ``(T,)`` (strictly increasing).
        Not allowed with a Dataset, CSV or :class:`Tracks`, which carry their own time.
    need_time
        If ``True`` (default) array input without ``dt``/``t`` is an error; if ``False`` the
        sample index is used as time (for order-only statistics such as turning points).

    Raises
    ------
    ValueError
        Unsupported type, missing variables or coordinates, shape mismatch, non-finite values
        (other than leading/trailing NaN), fewer than 2 samples in a member, non-increasing time.

    Notes
    -----
    Units are the input's (L and L/U0 for chaosfil results); the rules are docs/transport.md's
    "Tracks in".

    Examples
    --------
    >>> import numpy as np
    >>> from chaosfil.transport import as_tracks
    >>> tr = as_tracks((np.zeros((3, 5)), np.ones((3, 5))), dt=0.5)
    >>> len(tr.x), tr.t[0].tolist()
    (3, [0.0, 0.5, 1.0, 1.5, 2.0])
    """
    if y is not None:
        return _from_arrays(tracks, y, dt, t, need_time)
    carries_time = isinstance(tracks, Tracks | xr.Dataset | str | os.PathLike)
    if carries_time and (dt is not None or t is not None):
        raise ValueError(
            f"dt/t are only for array input; a {type(tracks).__name__} carries its own time"
        )
    if isinstance(tracks, Tracks):
        return tracks
    if isinstance(tracks, xr.Dataset):
        return _from_dataset(tracks)
    if isinstance(tracks, str | os.PathLike):
        return _from_dataset(read_tracks_csv(tracks))
    if isinstance(tracks, Sequence) and len(tracks) == 2:
        return _from_arrays(tracks[0], tracks[1], dt, t, need_time)
    raise ValueError(
        f"tracks must be an xarray.Dataset with x, y on (member, time), an (x, y) pair of arrays, "
        f"a CSV path or a Tracks; got {type(tracks).__name__}"
    )


def read_tracks_csv(
    path: str | os.PathLike, *, time: str = "time", x: str = "x", y: str = "y", id: str = "id"
) -> xr.Dataset:
    """Read tracked centre-of-mass positions from a CSV file into a tracks Dataset.

    Parameters
    ----------
    path
        CSV file with a header row. Columns ``time``, ``x``, ``y`` and optionally ``id`` (track
        label; without it all rows are one track). Other columns are ignored. Rows may come in
        any order.
    time, x, y, id
        Column names, if the file uses others.

    Returns
    -------
    xarray.Dataset
        Variables ``x``, ``y`` with dims ``(member, time)``; coordinate ``time`` is the sorted
        union of all tracks' times and ``member`` the track labels (sorted; strings unless every
        label is an integer). A track not observed at a time holds ``NaN`` there, so tracks may
        start and end at different times; they must be sampled on a common grid (a ``NaN``
        *between* a track's observations is rejected later by the transport functions).
        Units are those of the file (recorded as ``attrs['units'] = 'as in file'``).

    Raises
    ------
    ValueError
        Missing columns, unparsable numbers, an empty file, or a repeated ``(id, time)`` pair.

    Notes
    -----
    The accepted forms of tracks are listed in docs/transport.md ("Tracks in") and docs/tracks.md.

    Examples
    --------
    >>> import os, tempfile
    >>> from chaosfil.transport import read_tracks_csv
    >>> path = os.path.join(tempfile.mkdtemp(), "tracks.csv")
    >>> with open(path, "w") as f:
    ...     for row in ["id,time,x,y", "1,0,0,0", "1,1,1,0", "2,1,5,5", "2,2,6,5"]:
    ...         print(row, file=f)
    >>> ds = read_tracks_csv(path)
    >>> ds.x.dims, ds.member.values.tolist(), ds.time.values.tolist()
    (('member', 'time'), [1, 2], [0.0, 1.0, 2.0])
    >>> ds.x.values.tolist()                     # NaN where a track is not observed
    [[0.0, 1.0, nan], [nan, 5.0, 6.0]]
    """
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        cols = reader.fieldnames or []
        missing = [c for c in (time, x, y) if c not in cols]
        if missing:
            raise ValueError(f"CSV {os.fspath(path)!r} lacks column(s) {missing}; has {cols}")
        rows = list(reader)
    if not rows:
        raise ValueError(f"CSV {os.fspath(path)!r} has no data rows")
    try:
        tv = np.array([float(r[time]) for r in rows])
        xv = np.array([float(r[x]) for r in rows])
        yv = np.array([float(r[y]) for r in rows])
    except (TypeError, ValueError) as err:
        raise ValueError(f"CSV {os.fspath(path)!r}: non-numeric time/x/y value ({err})") from None
    labels = [r[id] for r in rows] if id in cols else ["0"] * len(rows)
    as_int = all(s.strip().lstrip("-").isdigit() for s in labels)
    lab = np.array([int(s) for s in labels]) if as_int else np.array(labels, dtype=str)
    members, mi = np.unique(lab, return_inverse=True)
    times, ti = np.unique(tv, return_inverse=True)
    if len(set(zip(mi.tolist(), ti.tolist(), strict=True))) != len(rows):
        raise ValueError(f"CSV {os.fspath(path)!r} repeats an (id, time) pair")
    X = np.full((members.size, times.size), np.nan)
    Y = np.full_like(X, np.nan)
    X[mi, ti], Y[mi, ti] = xv, yv
    return xr.Dataset(
        {
            "x": (("member", "time"), X, {"long_name": "CoM x", "units": "as in file"}),
            "y": (("member", "time"), Y, {"long_name": "CoM y", "units": "as in file"}),
        },
        coords={
            "member": ("member", members, {"long_name": "track id"}),
            "time": ("time", times, {"long_name": "time", "units": "as in file"}),
        },
        attrs={"source": os.fspath(path)},
    )
