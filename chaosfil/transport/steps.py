"""Turning points of a track and the step lengths between them (Hu et al., supplement).

The rule, quoted from the supplement (section "Step-length distribution analysis"):

    "To identify the turning points, we first find the local minimums and maximums of the x
    coordinate of the CoM trajectories, and then calculate the straight-line distances between
    each two neighbor extremums. If a distance is smaller than a minimum value l_min, we discard
    the corresponding leading extremum used in computing that distance. The same procedure is
    repeated for y coordinates. The turning points are the aggregate of the remaining extremums
    of x and y coordinates while keeping their time ordering. We take l_min to be slightly
    larger than the vortex size W."  Fig. S5: "... (including the start and end points)".

Our exact reading (documented in ``docs/transport.md``):

1. *Extrema* of a coordinate ``z`` are interior samples where the sign of the increment
   changes (local maxima and minima alternate). Zero increments are skipped, so a plateau is
   one extremum, placed at its **last** sample (the limit of a cluster of extrema, of which
   step 2 keeps the last). Monotone stretches, including staircases, have no extrema.
2. With ``e_0 < e_1 < ... < e_{m-1}`` the extrema of ``z`` in time order, ``e_i`` is discarded
   iff the 2-D distance ``|r(e_{i+1}) - r(e_i)| < l_min``: the *leading* extremum of a short
   pair is the earlier one. All distances are between neighbours of the *original* list; a
   sequential walk that discards the earlier member and moves on gives the same result
   (the later member is the next one compared either way). The last extremum has no
   successor and is kept. Hence a cluster of extrema closer than ``l_min`` to each other is
   represented by its last member.
3. Turning points = sample 0, the kept extrema of ``x`` and of ``y``, and the last sample,
   merged in time order (a sample that is both an ``x`` and a ``y`` extremum counts once).

Distances use the caller's length units (``L`` for chaosfil results, where ``W = 1/gamma``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from chaosfil._validate import finite_array, positive_float
from chaosfil.transport.tracks import as_tracks

__all__ = ["turning_points", "step_lengths", "default_l_min", "L_MIN_FACTOR"]

#: Default ``l_min`` in units of the vortex size ``W``. The supplement says "slightly larger
#: than W"; 1.5 W is chosen from the full-size ``l_min`` scan of ``chaosfil reproduce --full``
#: (400 tracks x T = 2e4 per gamma, docs/reproduction.md): the paper's Fig. 2a ordering (power
#: law at gamma 0.7, WRW at 1.0, exponential at 1.4) holds, with Akaike weights 1.00, only for
#: ``l_min`` = 1.4-1.5 W of the scanned 1.0-1.6 W; below, the steps between W and sqrt(2) W (one
#: vortex diagonal) decide every fit and the power law wins at all three gammas.
L_MIN_FACTOR = 1.5


def default_l_min(gamma: float) -> float:
    """Default ``l_min = 1.5 W = 1.5 / gamma`` (units of ``L``), for ``gamma > 0``
    (:data:`L_MIN_FACTOR`: why 1.5)."""
    return L_MIN_FACTOR / positive_float("gamma", gamma)


def _resolve_l_min(l_min: float | None, gamma: float | None) -> float:
    if l_min is None and gamma is None:
        raise ValueError(
            f"give l_min (> 0, length units) or gamma (> 0; then l_min = {L_MIN_FACTOR:g}/gamma)"
        )
    if l_min is not None and gamma is not None:
        raise ValueError("give either l_min or gamma, not both")
    return positive_float("l_min", l_min) if l_min is not None else default_l_min(gamma)


def _extrema(z: np.ndarray) -> np.ndarray:
    """Indices of the interior local extrema of ``z`` (plateau -> its last sample)."""
    d = np.diff(z)
    nz = np.flatnonzero(d)
    s = np.sign(d[nz])
    change = np.flatnonzero(s[1:] != s[:-1])
    return nz[change + 1]


def _keep(ext: np.ndarray, x: np.ndarray, y: np.ndarray, l_min: float) -> np.ndarray:
    """Extrema surviving rule 2: drop ``e_i`` when its successor is closer than ``l_min``."""
    if ext.size < 2:
        return ext
    dist = np.hypot(np.diff(x[ext]), np.diff(y[ext]))
    keep = np.append(dist >= l_min, True)
    return ext[keep]


def _finite_prefix(x: Any, y: Any) -> tuple[Any, Any]:
    """``x, y`` without a common trailing run of NaN (a truncated track); other input as is."""
    try:
        xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    except (TypeError, ValueError):
        return x, y
    if xa.ndim != 1 or xa.shape != ya.shape:
        return x, y
    nan = np.isnan(xa) & np.isnan(ya)
    end = xa.size
    while end > 0 and nan[end - 1]:
        end -= 1
    return (xa[:end], ya[:end]) if end < xa.size else (x, y)


def turning_points(x: Any, y: Any, l_min: float) -> np.ndarray:
    """Indices of the turning points of one track, by the rule of the supplement.

    Parameters
    ----------
    x, y
        Centre-of-mass coordinates of one track, shape ``(T,)``, ``T >= 2``, in time order,
        finite (length units; ``L`` for chaosfil results). A NaN tail (the same samples NaN in
        both, as after a member's exit from a bounded domain) is a truncated track: the rule
        applies to the finite samples before it.
    l_min
        Minimum distance between neighbouring extrema (``> 0``, same units as ``x, y``); the
        paper takes "slightly larger than the vortex size W" (see :data:`L_MIN_FACTOR` for the
        default, 1.5 W).

    Returns
    -------
    numpy.ndarray
        Sorted unique sample indices (int), always starting with ``0`` and ending with ``T-1``
        (the last finite sample of a truncated track).

    Raises
    ------
    ValueError
        ``l_min <= 0`` or not finite; ``x, y`` not 1-D of one length ``>= 2``; non-finite values.

    Notes
    -----
    See the module docstring for the quoted rule and our exact reading: extrema of ``x`` and of
    ``y`` separately; the earlier extremum of any neighbouring pair closer than ``l_min``
    (2-D distance) is discarded; the rest are merged with the start and end points.

    References
    ----------
    Hu, Chu, Shelley & Zhang, supplement, "Step-length distribution analysis" and Fig. S5.

    Examples
    --------
    Out 3 steps, back 3, out 4 along x: the turning points are the ends of each straight run
    (supplement, step-length analysis; ``l_min`` in the track's length unit):

    >>> import numpy as np
    >>> from chaosfil.transport import turning_points
    >>> x = np.array([0, 1, 2, 3, 2, 1, 0, 1, 2, 3, 4.0])
    >>> turning_points(x, np.zeros_like(x), l_min=0.5).tolist()
    [0, 3, 6, 10]
    """
    l_min = positive_float("l_min", l_min)
    x, y = _finite_prefix(x, y)
    xa, ya = finite_array("x", x), finite_array("y", y)
    if xa.shape != ya.shape or xa.size < 2:
        raise ValueError(
            f"x and y must be 1-D of one length >= 2; got shapes {xa.shape} and {ya.shape}"
        )
    kx = _keep(_extrema(xa), xa, ya, l_min)
    ky = _keep(_extrema(ya), xa, ya, l_min)
    return np.unique(np.concatenate([[0], kx, ky, [xa.size - 1]])).astype(np.intp)


def step_lengths(
    tracks: Any, y: Any = None, l_min: float | None = None, *, gamma: float | None = None
) -> np.ndarray:
    """Straight-line distances between successive turning points, pooled over tracks.

    Parameters
    ----------
    tracks
        One ``x`` array (then pass ``y``), or tracks in any form accepted by
        :func:`chaosfil.transport.tracks.as_tracks` (Dataset, ``(x, y)`` pair, CSV path).
        Time is not used, only the sample order.
    y
        The ``y`` array when ``tracks`` is the ``x`` array (shape ``(T,)`` or ``(N, T)``).
    l_min
        Turning-point threshold (``> 0``, length units). Exactly one of ``l_min`` and ``gamma``.
    gamma
        Relative filament length ``L/W`` (``> 0``); sets ``l_min = 1.5 W = 1.5/gamma`` in units
        of ``L`` (:data:`L_MIN_FACTOR`, chosen from the full-size ``l_min`` scan).

    Returns
    -------
    numpy.ndarray
        Step lengths (length units), member by member in time order. Steps shorter than
        ``l_min`` can occur (an ``x`` and a ``y`` turning point close together, or a turning
        point near the start or end); :func:`fit_step_lengths` fits only ``l >= l_min``.

    Raises
    ------
    ValueError
        Neither or both of ``l_min``/``gamma``; values ``<= 0``; invalid tracks.

    Notes
    -----
    Lengths in the tracks' unit (L for chaosfil results); the turning-point rule of the supplement
    of Hu, Chu, Shelley & Zhang ("Step-length distribution analysis"); docs/transport.md.

    Examples
    --------
    >>> import numpy as np
    >>> from chaosfil.transport import step_lengths
    >>> x = np.array([0, 1, 2, 3, 2, 1, 0, 1, 2, 3, 4.0])
    >>> step_lengths((x, np.zeros_like(x)), l_min=0.5).tolist()
    [3.0, 3.0, 4.0]
    """
    lm = _resolve_l_min(l_min, gamma)
    tr = as_tracks(tracks, y, need_time=False)
    out = []
    for xi, yi in zip(tr.x, tr.y, strict=True):
        tp = turning_points(xi, yi, lm)
        out.append(np.hypot(np.diff(xi[tp]), np.diff(yi[tp])))
    return np.concatenate(out)
