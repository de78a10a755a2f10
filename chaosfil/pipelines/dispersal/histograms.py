"""Dispersal of many rigid filaments (Hu et al. 2022, Fig. 4) as streaming histograms.

:func:`dispersal` integrates ``n`` rigid filaments started uniformly in the unit cell
``[-W, W]^2`` at the origin with ``theta`` uniform in ``[0, 2 pi)``
(:class:`~chaosfil.scene.RandomIC`, so member ``i`` is the same filament whatever ``n``,
``chunk`` or ``workers``) and keeps, at each snapshot time, only a 2-D histogram of the
centre of mass and its power sums: no trajectory is stored. The analyses of that result are
in :mod:`chaosfil.pipelines.dispersal.statistics`.

Units: time in L/U0; positions of the result (bin edges, centres, moments) in units of
``W = 1/gamma`` (the vortex side), as in the paper's figure.

Method: the closed-form rigid field (``method="closed"``, exact for the unperturbed cellular
flow) propagated by :mod:`chaosfil.engine` (SIMD batches on ``workers`` threads, theta kept
in ``[0, 2 pi)``, the engine's success rule). Every lane of a batch integrator has its own
step size, so a member's result does not depend on which batch or thread it ran in.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._progress import progress_bar
from chaosfil.engine import Engine, default_batch
from chaosfil.flows import CellularFlow
from chaosfil.results import provenance
from chaosfil.rigid_model import rigid_model
from chaosfil.scene import RandomIC

__all__ = ["dispersal", "MOMENTS", "DEFAULT_TOL"]

#: Power sums kept per snapshot: sum over members of x^a y^b (x, y in units of W).
MOMENTS: tuple[str, ...] = ("1", "x", "y", "xx", "yy", "xy", "xxxx", "yyyy", "xxyy")
_POWERS = {m: (m.count("x"), m.count("y")) for m in MOMENTS}

#: Default tolerance: chosen by ``benchmarks/dispersal.py`` (PDFs unchanged at 1e-6, 1e-9).
DEFAULT_TOL = 1e-3


# ----------------------------------------------------------------------------- validation
def _check_int(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _check_pos(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _snapshot_times(times: Sequence[float], t_end: float) -> np.ndarray:
    try:
        t = np.unique(np.append(np.asarray(times, dtype=float).ravel(), t_end))
    except (TypeError, ValueError):
        raise ValueError(f"times must be a sequence of numbers, got {times!r}") from None
    if not np.all(np.isfinite(t)) or t[0] <= 0 or t[-1] > t_end:
        raise ValueError(f"times must be finite and in (0, t_end={t_end:g}], got {times!r}")
    return t


def _bin_edges(bins: Any, gamma: float, t_end: float) -> np.ndarray:
    """Bin edges in units of W: a width (float) over the reachable square, or explicit edges.

    ``|v_c| <= max|U| = 1``, so no filament gets farther than ``t_end`` (L) = ``gamma t_end``
    (W) from its start in ``[-W, W]^2``: the default range holds every member.
    """
    if np.ndim(bins) == 0:
        width = _check_pos("bins", bins)
        nhalf = 8 * math.ceil((gamma * t_end + 1.0) / width / 8)  # so coarsen(2, 4, 8) stays
        edges = np.linspace(-nhalf * width, nhalf * width, 2 * nhalf + 1)  # symmetric
    else:
        edges = np.asarray(bins, dtype=float)
        if (
            edges.ndim != 1
            or edges.size < 2
            or not np.all(np.isfinite(edges))
            or np.any(np.diff(edges) <= 0)
        ):
            raise ValueError(
                "bins must be a bin width (> 0, units W) or a 1-D strictly "
                f"increasing array of >= 2 finite edges; got {bins!r}"
            )
    return edges


# ------------------------------------------------------------------------------- kernels
class _Accumulator:
    """Streaming 2-D histograms and power sums, per snapshot time."""

    def __init__(self, edges: np.ndarray, n_times: int) -> None:
        self.edges = edges
        nb = edges.size - 1
        self.counts = np.zeros((n_times, nb, nb), dtype=np.int64)
        self.outside = np.zeros(n_times, dtype=np.int64)
        self.sums = np.zeros((n_times, len(MOMENTS)))

    def add(self, pos: np.ndarray) -> None:
        """Add positions ``pos (m, T, 2)`` in units of W (non-finite rows are skipped)."""
        nb = self.edges.size - 1
        for j in range(pos.shape[1]):
            x, y = pos[:, j, 0], pos[:, j, 1]
            ok = np.isfinite(x) & np.isfinite(y)
            x, y = x[ok], y[ok]
            ix = np.searchsorted(self.edges, x, side="right") - 1
            iy = np.searchsorted(self.edges, y, side="right") - 1
            inside = (ix >= 0) & (ix < nb) & (iy >= 0) & (iy < nb)
            self.outside[j] += int(np.count_nonzero(~inside))
            flat = ix[inside] * nb + iy[inside]
            self.counts[j] += np.bincount(flat, minlength=nb * nb).reshape(nb, nb)
            for k, m in enumerate(MOMENTS):
                a, b = _POWERS[m]
                self.sums[j, k] += float(np.sum(x**a * y**b))


class _SnapshotPass:
    """Engine pass: propagate to each snapshot time and keep the centre of mass (L); NaN
    for a failed member from the snapshot where it failed on."""

    def __init__(self, times: np.ndarray, out: np.ndarray) -> None:
        self.times, self.out = times, out

    def form(self, model: Any, batch: int | None) -> Any:
        return model.plain(batch)

    def advance(self, lanes: Any) -> None:
        n, rows = lanes.n, lanes.members[: lanes.n]
        for j, t in enumerate(self.times):
            lanes.until(float(t))
            xy = lanes.state[:2, :n].T.copy()
            xy[~lanes.alive[:n]] = np.nan
            self.out[rows, j] = xy
            if not lanes.alive[:n].any():
                self.out[rows, j + 1 :] = np.nan
                return


# ------------------------------------------------------------------------------ public API
def dispersal(
    gamma: float,
    n: int = 10**6,
    t_end: float = 500.0,
    times: Sequence[float] = (250.0, 500.0),
    bins: Any = 1.0,
    tol: float = DEFAULT_TOL,
    chunk: int = 2**16,
    seed: int = 0,
    batch: int | None = None,
    workers: int = 2,
    progress: bool = True,
) -> xr.Dataset:
    """Streaming 2-D histograms ``P(x, y, t)`` of ``n`` rigid filaments (Fig. 4).

    Parameters
    ----------
    gamma
        ``L/W`` of the cellular flow (> 0).
    n
        Number of filaments (>= 1); members uniform in ``[-W, W]^2``, theta uniform in
        ``[0, 2 pi)``, member ``i`` drawn from ``default_rng([seed, i])`` (:class:`RandomIC`).
    t_end
        Final time (L/U0, > 0); always a snapshot.
    times
        Snapshot times (L/U0) in ``(0, t_end]``; default ``(250, 500)`` as in Fig. 4d.
    bins
        Bin width in units of W (default 1 W, edges on the vortex boundaries ``x = k W``)
        over ``[-R, R]^2`` with ``R >= gamma t_end + 1`` (every member fits, since
        ``|v_c| <= 1``; ``R/width`` is rounded up to a multiple of 8 so that :func:`coarsen`
        by 2, 4, 8 keeps the edges symmetric), or explicit increasing edges (units W) for both
        axes.
    tol
        heyoka tolerance (default :data:`DEFAULT_TOL`; see ``docs/accuracy.md``, section
        "dispersal", for the evidence that the PDFs do not change at tighter tolerance).
    chunk
        Members integrated between histogram updates (memory ``~ 48 chunk len(times)`` bytes).
    seed
        Seed of the initial conditions (>= 0).
    batch
        SIMD batch size; default ``2 * hy.recommended_simd_size()`` (8 here, measured 30 %
        faster than 4 on this AVX-512 machine).
    workers
        Threads over batches (>= 1); default 2, both cores.
    progress
        Show a tqdm bar over chunks.

    Returns
    -------
    xarray.Dataset
        ``counts (time, x, y)`` int64 and ``density (time, x, y)`` (1/W^2, normalised by
        ``n``), coordinates ``x, y`` (bin centres, W) and ``time`` (L/U0), ``x_edges`` and
        ``y_edges`` (W), ``outside (time)`` (members beyond the edges), ``failed (time)``
        (members whose integration failed; excluded), ``moments (time, moment)`` (sums of
        ``x^a y^b`` over members in units of W^(a+b), ``moment`` in :data:`MOMENTS`) and
        attrs ``gamma, n, seed, tol, method, batch, steps, wall_seconds, cpu_seconds`` plus
        provenance. ``counts.sum() + outside + failed == n`` at every time.

    Raises
    ------
    ValueError
        For a bad parameter, naming it.

    Examples
    --------
    2000 filaments to t = 20 (units L/U0), histogrammed in bins of width W (positions in units
    of W = 1/gamma):

    >>> import chaosfil as cf
    >>> ds = cf.dispersal(1.0, n=2000, t_end=20.0, times=(10.0, 20.0), bins=1.0, progress=False)
    >>> ds.counts.dims, ds.time.values.tolist()
    (('time', 'x', 'y'), [10.0, 20.0])
    >>> (ds.counts.sum(("x", "y")) + ds.outside + ds.failed).values.tolist()   # every filament
    [2000, 2000]
    """
    gamma = _check_pos("gamma", gamma)
    n = _check_int("n", n, 1)
    t_end = _check_pos("t_end", t_end)
    tol = _check_pos("tol", tol)
    if tol > 1e-2:
        raise ValueError(f"tol must be in (0, 1e-2], got {tol!r}")
    chunk = _check_int("chunk", chunk, 1)
    seed = _check_int("seed", seed, 0)
    workers = _check_int("workers", workers, 1)
    t = _snapshot_times(times, t_end)
    edges = _bin_edges(bins, gamma, t_end)

    batch = default_batch() if batch is None else _check_int("batch", batch, 1)
    flow = CellularFlow(gamma)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    z0_all = RandomIC(n, seed).states(flow)
    ic_seconds = time.perf_counter() - wall0
    engine = Engine(
        rigid_model(flow, "closed", tol=tol), flow.param_values, workers=workers, batch=batch
    )
    acc = _Accumulator(edges, t.size)
    failed = np.zeros(t.size, dtype=np.int64)
    steps = 0
    starts = range(0, n, chunk)
    with progress_bar(len(starts), f"dispersal gamma={gamma:g}", progress) as bar:
        for s in starts:
            z0 = z0_all[s : s + chunk]
            out = np.empty((z0.shape[0], t.size, 2))
            _, st = engine.run(z0, _SnapshotPass(t, out))
            steps += st
            failed += np.count_nonzero(~np.all(np.isfinite(out), axis=2), axis=0)
            acc.add(out / flow.W)
            bar.update(1)
    return _build(
        acc,
        failed,
        t,
        gamma,
        n,
        seed,
        tol,
        batch,
        steps,
        time.perf_counter() - wall0,
        time.process_time() - cpu0,
        ic_seconds,
    )


def _build(
    acc: _Accumulator,
    failed: np.ndarray,
    t: np.ndarray,
    gamma: float,
    n: int,
    seed: int,
    tol: float,
    batch: int,
    steps: int,
    wall: float,
    cpu: float,
    ic_seconds: float,
) -> xr.Dataset:
    e = acc.edges
    centres = 0.5 * (e[1:] + e[:-1])
    area = np.outer(np.diff(e), np.diff(e))
    ds = xr.Dataset(
        {
            "counts": (
                ("time", "x", "y"),
                acc.counts,
                {"units": "1", "long_name": "filaments per bin"},
            ),
            "density": (
                ("time", "x", "y"),
                acc.counts / (n * area),
                {"units": "1/W^2", "long_name": "P(x, y, t), normalised by n"},
            ),
            "x_edges": ("x_edge", e, {"units": "W", "long_name": "bin edges in x"}),
            "y_edges": ("y_edge", e.copy(), {"units": "W", "long_name": "bin edges in y"}),
            "outside": (
                "time",
                acc.outside,
                {"units": "1", "long_name": "filaments beyond the bin edges"},
            ),
            "failed": (
                "time",
                failed,
                {"units": "1", "long_name": "filaments whose integration failed"},
            ),
            "moments": (
                ("time", "moment"),
                acc.sums,
                {"units": "W^(a+b)", "long_name": "sum over filaments of x^a y^b"},
            ),
        },
        coords={
            "time": ("time", t, {"units": "L/U0", "long_name": "time"}),
            "x": ("x", centres, {"units": "W", "long_name": "CoM x (bin centre)"}),
            "y": ("y", centres.copy(), {"units": "W", "long_name": "CoM y (bin centre)"}),
            "moment": ("moment", list(MOMENTS), {"long_name": "monomial x^a y^b"}),
        },
        attrs={
            "gamma": gamma,
            "n": n,
            "seed": seed,
            "tol": tol,
            "method": "closed",
            "batch": batch,
            "steps": steps,
            "wall_seconds": wall,
            "cpu_seconds": cpu,
            "ic_seconds": ic_seconds,
            "ic": "uniform in [-W, W]^2, theta in [0, 2 pi)",
        },
    )
    ds.attrs.update(provenance())
    return ds
