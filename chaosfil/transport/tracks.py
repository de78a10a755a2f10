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
finite samples, or any ``inf``, is an error. A Dataset of a bounded scene (one with
``exit_time``, :class:`chaosfil.BoundedArray`) has NaN samples after each member's exit, which
are trimmed as above; a member with fewer than 2 finite samples there (it left the block within
the first sampling interval) has no step and no lag and is left out. Units are the caller's: for
chaosfil results, lengths are in ``L`` and time in ``L/U0``.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._validate import finite_array, positive_float, real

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


def _build(
    t: np.ndarray, x: np.ndarray, y: np.ndarray, member: np.ndarray, drop_short: bool = False
) -> Tracks:
    """Tracks from (N, T) arrays sharing the time grid ``t`` (T,); with ``drop_short``
    members with fewer than 2 finite samples are left out (a bounded run's early exits)."""
    t = finite_array("t", t, ndim=1)
    if t.size != x.shape[1]:
        raise ValueError(
            f"t must have one entry per sample: got {t.size} times for {x.shape[1]} samples"
        )
    if t.size >= 2 and not np.all(np.diff(t) > 0):
        raise ValueError("t (time) must be strictly increasing")
    ts, xs, ys, kept = [], [], [], []
    for i, m in enumerate(member):
        if drop_short and np.count_nonzero(np.isfinite(x[i]) & np.isfinite(y[i])) < 2:
            continue
        ti, xi, yi = _trim(m, t, x[i], y[i])
        ts.append(ti)
        xs.append(xi)
        ys.append(yi)
        kept.append(i)
    if not kept:
        raise ValueError("no track has >= 2 finite samples (every member exited at once)")
    return Tracks(tuple(ts), tuple(xs), tuple(ys), np.asarray(member)[kept])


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
        drop_short="exit_time" in ds,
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
    path: str | os.PathLike,
    *,
    time: str = "time",
    x: str = "x",
    y: str = "y",
    id: str = "id",
    length_scale: float | None = None,
    time_scale: float | None = None,
) -> xr.Dataset:
    """Read tracked centre-of-mass positions from a CSV file into a tracks Dataset.

    Parameters
    ----------
    path
        CSV file with a header row. Columns ``time``, ``x``, ``y`` (decimal numbers, finite)
        and optionally ``id`` (track label, any text; without it all rows are one track).
        Other columns are ignored. Rows may come in any order. Values are parsed by
        ``float()`` only (nothing is evaluated).
    time, x, y, id
        Column names, if the file uses others.
    length_scale
        The length unit of chaosfil, the filament length ``L``, expressed in the file's length
        unit (``> 0``): e.g. ``length_scale=24.0`` for a 24 mm ribbon tracked in millimetres.
        ``x`` and ``y`` are divided by it, so the result is in units of ``L`` like a
        :func:`chaosfil.run` result and goes through the same analysis (step lengths in ``L``,
        ``l_min = 1.5 W`` with ``W = 1/gamma``; the experiment's ``W = 19 mm`` and ``L = 24
        mm`` give ``gamma = L/W = 1.26``). Default: positions kept in the file's units.
    time_scale
        The time unit of chaosfil, ``L/U0``, in the file's time unit (``> 0``; e.g. seconds:
        ``time_scale = L / U0`` with ``L`` in mm and the roller surface speed ``U0`` in mm/s).
        ``time`` is divided by it. Default: times kept in the file's units.

    Returns
    -------
    xarray.Dataset
        Variables ``x``, ``y`` with dims ``(member, time)``; coordinate ``time`` is the sorted
        union of all tracks' times and ``member`` the track labels (sorted; strings unless every
        label is an integer). A track not observed at a time holds ``NaN`` there, so tracks may
        start and end at different times; they must be sampled on a common grid (a ``NaN``
        *between* a track's observations is rejected later by the transport functions).
        Units: ``attrs['units']`` of ``x, y`` is ``'L'`` with ``length_scale`` (else ``'as in
        file'``), of ``time`` ``'L/U0'`` with ``time_scale``; the Dataset's ``attrs`` record
        ``length_scale`` and ``time_scale`` (NaN when not given).

    Raises
    ------
    ValueError
        Missing columns; an empty file; a value that is not a finite number (the message names
        the column, the file line and the value received); a row with fewer fields than the
        header; a repeated ``(id, time)`` pair; ``length_scale`` or ``time_scale`` not a finite
        positive number.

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
    ls = None if length_scale is None else real("length_scale", length_scale, 0.0, lo_open=True)
    ts = None if time_scale is None else real("time_scale", time_scale, 0.0, lo_open=True)
    where = os.fspath(path)
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        cols = reader.fieldnames or []
        missing = [c for c in (time, x, y) if c not in cols]
        if missing:
            raise ValueError(f"CSV {where!r} lacks column(s) {missing}; has {cols}")
        tl, xl, yl, labels = [], [], [], []
        for r in reader:
            line = reader.line_num
            vals = []
            for c in (time, x, y):
                text = r[c]
                if text is None:
                    raise ValueError(
                        f"CSV {where!r}, line {line}: column {c!r} is missing (the row has "
                        f"fewer fields than the header {cols})"
                    )
                try:
                    v = float(text)
                except ValueError:
                    v = float("nan")
                if not np.isfinite(v):
                    raise ValueError(
                        f"CSV {where!r}, line {line}: column {c!r} must be a finite number, "
                        f"got {text!r} (non-numeric or not finite)"
                    )
                vals.append(v)
            tl.append(vals[0])
            xl.append(vals[1])
            yl.append(vals[2])
            lab = r.get(id) if id in cols else "0"
            labels.append("" if lab is None else lab)
    if not tl:
        raise ValueError(f"CSV {where!r} has no data rows")
    tv, xv, yv = np.array(tl), np.array(xl), np.array(yl)
    if ls is not None:
        xv, yv = xv / ls, yv / ls
    if ts is not None:
        tv = tv / ts
    as_int = all(s.strip().lstrip("-").isdigit() for s in labels)
    lab = np.array([int(s) for s in labels]) if as_int else np.array(labels, dtype=str)
    members, mi = np.unique(lab, return_inverse=True)
    times, ti = np.unique(tv, return_inverse=True)
    if len(set(zip(mi.tolist(), ti.tolist(), strict=True))) != tv.size:
        raise ValueError(f"CSV {where!r} repeats an (id, time) pair")
    X = np.full((members.size, times.size), np.nan)
    Y = np.full_like(X, np.nan)
    X[mi, ti], Y[mi, ti] = xv, yv
    lu = "as in file" if ls is None else "L"
    tu = "as in file" if ts is None else "L/U0"
    return xr.Dataset(
        {
            "x": (("member", "time"), X, {"long_name": "CoM x", "units": lu}),
            "y": (("member", "time"), Y, {"long_name": "CoM y", "units": lu}),
        },
        coords={
            "member": ("member", members, {"long_name": "track id"}),
            "time": ("time", times, {"long_name": "time", "units": tu}),
        },
        attrs={
            "source": where,
            "length_scale": float("nan") if ls is None else ls,
            "time_scale": float("nan") if ts is None else ts,
        },
    )
