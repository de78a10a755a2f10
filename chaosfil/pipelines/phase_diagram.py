"""The (gamma, eta) phase diagram of transport states (Hu et al. 2022, Fig. 5a).

For each ``(gamma, eta)`` an ensemble of filaments from random initial conditions in the unit
cell is simulated — the rigid heyoka model where ``eta = 0``, the flexible solver otherwise —
and every member is classified by :func:`chaosfil.classification.classify`. A point where members
reach different states (e.g. ballistic and trapped, depending on initial conditions) is marked
as coexisting. The paper's figure of it (Fig. 5a) is drawn by
:func:`chaosfil.reproduce.phase_diagram.plot_phase_diagram`.

With a store, each point is a checkpointed ensemble (:mod:`chaosfil.ensemble`) whose chunk is
classified where it ran (:class:`PointRecord`, the ensemble's per-chunk reduce step): the store
keeps a few kB per point (states, MSD exponents, wall time, estimate, provenance), not the
tracks.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import xarray as xr

from chaosfil import limits
from chaosfil._validate import choice, format_duration
from chaosfil.classification import STATES, Rules, classify
from chaosfil.ensemble import Store, open_ensemble, plan_chunks, reduce_spec, run_ensembles
from chaosfil.flexible import Flexible
from chaosfil.flows import CellularFlow
from chaosfil.results import index_coord, read_netcdf, result_attrs
from chaosfil.scene import RandomIC, Rigid, Scene

__all__ = [
    "phase_diagram",
    "phase_scenes",
    "cost_estimate",
    "store_status",
    "read_phase_diagram",
    "PointRecord",
    "MEMBER_VARS",
    "COEXIST_SHARE",
]

#: Wall seconds per 100 L/U0 of one point of 32 filaments on a 2-core machine, the rates of
#: :func:`cost_estimate`: rigid filaments, and flexible ones with n = 101 at the two
#: flexibilities of :data:`COST_ETAS` (the measurement: docs/classify.md, "Cost of the full
#: diagram").
COST_PER_100 = {"rigid": 240.0 / 12 / 200, "flexible_soft": 1.6, "flexible_stiff": 2.5}
#: How much cheaper the ``"auto"`` scheme (BDF3 where stable) is than the paper's BDF2 (default),
#: at the two flexibilities of :data:`COST_ETAS`: CPU per 100 L/U0 of 32 filaments, n = 101,
#: gamma = 1.1, the two side by side in one process (``benchmarks/flexible.py``,
#: docs/flexible.md, "Performance"). The rates of :data:`COST_PER_100` are BDF2's.
SCHEME_SPEEDUP = {"flexible_soft": 2.75 / 0.56, "flexible_stiff": 3.49 / 1.82}
#: The flexibilities at which the two flexible costs were measured.
COST_ETAS = (50.0, 1000.0)
#: Share of a point's members (0-1) that each of two states must hold for the point to be
#: ``coexisting``.
COEXIST_SHARE = 0.1


def _check_axis(name: str, values: Sequence[float], allow_zero: bool) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a non-empty sequence of finite numbers, got {values!r}")
    if np.any(v < 0) or (not allow_zero and np.any(v == 0)):
        bound = ">= 0 (0 = rigid)" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {values!r}")
    return v


def phase_scenes(
    gammas: Sequence[float],
    etas: Sequence[float],
    n_ic: int,
    t_end: float,
    dt_sample: float = 1.0,
    tol: float = 1e-8,
    seed: int = 0,
    n_points: int = 51,
    scheme: str = "bdf2",
) -> list[Scene]:
    """The scenes of a phase diagram, gamma-major: one per ``(gamma, eta)``.

    ``eta = 0`` gives a :class:`~chaosfil.scene.Rigid` filament, ``eta > 0`` a
    ``Flexible(eta, n=n_points, scheme=scheme)`` one (the time-stepping schemes of
    :class:`~chaosfil.Flexible`). Initial conditions are ``RandomIC(n_ic, seed)``, the same
    draws in units of W at every point.

    Notes
    -----
    Times in L/U0; the flexible filaments of Hu, Chu, Shelley & Zhang (Tornberg & Shelley 2004
    model); docs/classify.md.

    Examples
    --------
    >>> from chaosfil.pipelines.phase_diagram import phase_scenes
    >>> scenes = phase_scenes([0.5, 1.0], [100.0], n_ic=2, t_end=10.0)
    >>> [(s.flow.gamma, s.filament.eta) for s in scenes]
    [(0.5, 100.0), (1.0, 100.0)]
    """
    g = _check_axis("gammas", gammas, allow_zero=False)
    e = _check_axis("etas", etas, allow_zero=True)
    scenes = []
    for gamma in g:
        for eta in e:
            if eta == 0:
                fil: Any = Rigid()
            else:
                fil = Flexible(float(eta), n=n_points, scheme=scheme)
            scenes.append(
                Scene(
                    CellularFlow(float(gamma)),
                    filament=fil,
                    ic=RandomIC(n_ic, seed),
                    t_end=t_end,
                    dt_sample=dt_sample,
                    tol=tol,
                )
            )
    return scenes


#: Per-member variables of :func:`chaosfil.classification.classify` (and the run's ``status``) that
#: a :class:`PointRecord` keeps and :func:`phase_diagram` returns as ``<name>_member``.
MEMBER_VARS = ("state", "nu", "nu_low", "nu_high", "excursion", "vortex_fraction", "status")


@dataclass(frozen=True)
class PointRecord:
    """The record of one point of a checkpointed phase diagram: the reduce step that
    :func:`~chaosfil.ensemble.run_ensembles` applies to a point's chunk where it ran (on the Dask
    worker), so that the store keeps this and not the tracks.

    ``record(result, scene)`` classifies every member (:func:`chaosfil.classification.classify`
    with ``rules`` and ``window``) and returns the per-member ``state``, ``nu``, ``nu_low``,
    ``nu_high``, ``excursion``, ``vortex_fraction``, ``rule`` and the run's ``status``;
    ``attrs`` add the point (``gamma``, ``eta`` with 0 for rigid, ``n_points``, ``t_end``,
    ``dt_sample``) and ``estimated_seconds``, :func:`cost_estimate`'s wall time for these
    members, which the chunk's measured ``chunk_seconds`` sits next to.

    Notes
    -----
    gamma = L/W, times in L/U0, seconds of wall time; docs/classify.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.pipelines.phase_diagram import PointRecord, phase_scenes
    >>> scene = phase_scenes([1.2], [0.0], n_ic=2, t_end=40.0)[0]
    >>> rec = PointRecord(window=(2.0, 4.0))(cf.run(scene), scene)
    >>> rec.state.dims, rec.attrs["gamma"], rec.attrs["eta"]
    (('member',), 1.2, 0.0)
    """

    #: The name stores record for this step (kept if the class moves to another module).
    REDUCE_NAME: ClassVar[str] = "chaosfil phase-diagram point record/1"

    rules: Rules = field(default_factory=Rules)
    window: tuple[float, float] | None = None

    def __call__(self, result: xr.Dataset, scene: Scene) -> xr.Dataset:
        gamma = float(scene.flow.gamma)
        rigid = scene.is_rigid
        eta = 0.0 if rigid else float(scene.filament.eta)
        n_points = 0 if rigid else int(scene.filament.n)
        c = classify(result, gamma=gamma, rules=self.rules, window=self.window)
        c["status"] = ("member", result["status"].values.astype(str), {"long_name": "run status"})
        est = cost_estimate(
            [eta], 1, result.sizes["member"], scene.t_end, n_points or 101, _scheme(scene)
        )
        c.attrs.update(
            {
                "gamma": gamma,
                "eta": eta,
                "n_points": n_points,
                "t_end": float(scene.t_end),
                "dt_sample": float(scene.dt_sample),
                "estimated_seconds": float(est["per_point_seconds"][0]),
            }
        )
        return c


def _order(g: np.ndarray, e: np.ndarray, first: Sequence[tuple[float, float]]) -> list[int]:
    """Grid indices (gamma-major) in the order of work: ``first`` (points of the grid), then
    the others."""
    head: list[int] = []
    for pt in first:
        gg, ee = (float(v) for v in pt)
        i = np.flatnonzero(np.isclose(g, gg, rtol=0, atol=1e-9))
        j = np.flatnonzero(np.isclose(e, ee, rtol=0, atol=1e-9))
        if not (i.size and j.size):
            raise ValueError(f"first: (gamma {gg:g}, eta {ee:g}) is not a point of the grid")
        k = int(i[0]) * e.size + int(j[0])
        if k not in head:
            head.append(k)
    return head + [k for k in range(g.size * e.size) if k not in head]


def phase_diagram(
    gammas: Sequence[float],
    etas: Sequence[float],
    n_ic: int,
    t_end: float,
    *,
    dt_sample: float = 1.0,
    tol: float = 1e-8,
    seed: int = 0,
    n_points: int = 51,
    scheme: str = "bdf2",
    rules: Rules | None = None,
    window: tuple[float, float] | None = None,
    store: str | Path | None = None,
    client: Any = None,
    progress: bool = False,
    first: Sequence[tuple[float, float]] = (),
) -> xr.Dataset:
    """Classify filaments over a ``(gamma, eta)`` grid.

    Parameters
    ----------
    gammas, etas
        Relative lengths ``gamma = L/W`` (> 0) and flexibilities ``eta`` (>= 0; 0 = rigid).
    n_ic
        Initial conditions per point (``RandomIC(n_ic, seed)``).
    t_end, dt_sample
        Duration and sampling interval (units L/U0).
    tol
        Rigid-integrator tolerance.
    n_points, scheme
        Grid points and time-stepping scheme of a flexible filament
        (:class:`~chaosfil.Flexible`; ``"bdf2"`` is the paper's).
    rules, window
        Passed to :func:`chaosfil.classification.classify`.
    store, client
        With ``store`` (a folder) every point is a checkpointed ensemble of
        :mod:`chaosfil.ensemble` in ``store/pointNNNN`` (grid index, gamma-major), one chunk
        per point, classified where it ran (:class:`PointRecord`): the store keeps the
        classification, not the tracks. Rerun with the same arguments to resume; a store made
        for other settings is refused (``ValueError``). With ``client`` (a
        ``dask.distributed.Client``; needs ``store``) every point is submitted at once.
        Without either, the points run in this process and nothing is kept.
    progress
        One line per finished point on stderr: its states, its wall time next to
        :func:`cost_estimate`'s, and the time left at the pace so far.
    first
        ``(gamma, eta)`` points of the grid to run first, in this order (e.g. the disputed
        points of a smaller diagram); the others follow gamma-major. Only the order of work
        changes, never the store or the result.

    Returns
    -------
    xarray.Dataset
        ``fraction (gamma, eta, state)``: fraction of members in each of
        :data:`~chaosfil.classification.STATES`; ``dominant (gamma, eta)`` the most frequent state;
        ``coexisting (gamma, eta)`` true where more than one state holds at least
        :data:`COEXIST_SHARE` of the members; ``nu_median (gamma, eta)`` median MSD exponent
        of the untrapped members;
        ``<v>_member (gamma, eta, member)`` for every ``v`` of :data:`MEMBER_VARS` (the
        member's state, MSD exponent with its interval, trapping evidence, run status);
        ``seconds (gamma, eta)`` the measured wall time of each point beside
        ``estimated_seconds``, :func:`cost_estimate`'s.

    Notes
    -----
    gamma = L/W and eta dimensionless, times in L/U0; the transport states of Hu, Chu, Shelley &
    Zhang (main text Fig. 5a, flexible filaments), classified by
    :func:`chaosfil.classification.classify`; docs/classify.md.

    Examples
    --------
    A 2 x 1 diagram of flexible filaments (``eta = 100``), two per point, to t = 50 (units
    L/U0); a real diagram uses hundreds of filaments over T ~ 1e3 (``docs/classify.md``):

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> pd = cf.phase_diagram([0.5, 1.0], [100.0], n_ic=2, t_end=50.0, window=(1.0, 5.0))
    >>> pd.fraction.dims, pd.state.values.tolist()
    (('gamma', 'eta', 'state'), ['trapped', 'brownian', 'levy', 'ballistic'])
    >>> bool(np.allclose(pd.fraction.sum("state"), 1.0))       # fractions of classified members
    True
    """
    rules = Rules() if rules is None else rules
    scenes = phase_scenes(gammas, etas, n_ic, t_end, dt_sample, tol, seed, n_points, scheme)
    g = np.asarray(gammas, dtype=float)
    e = np.asarray(etas, dtype=float)
    order = _order(g, e, first)
    records = _simulate(scenes, order, store, client, PointRecord(rules, window), progress)
    return _diagram(records, g, e, n_ic, rules, window, (t_end, dt_sample, tol, seed, n_points))


def _diagram(
    records: Sequence[xr.Dataset | None],
    g: np.ndarray,
    e: np.ndarray,
    n_ic: int,
    rules: Rules,
    window: tuple[float, float] | None,
    settings: tuple[float, float, float, int, int],
) -> xr.Dataset:
    """The diagram Dataset of :func:`phase_diagram` from one :class:`PointRecord` result per
    point (grid order, gamma-major); ``None`` for a point not finished (its fractions and
    medians NaN, its member states empty, ``finished`` false)."""
    done = [r for r in records if r is not None]
    if not done:
        raise ValueError("no point of the phase diagram is finished")
    template = done[0]
    frac = np.full((g.size, e.size, len(STATES)), np.nan)
    nu_med = np.full((g.size, e.size), np.nan)
    seconds = np.full((g.size, e.size), np.nan)
    estimated = np.full((g.size, e.size), np.nan)
    finished = np.zeros((g.size, e.size), dtype=bool)
    members: dict[str, np.ndarray] = {}
    for v in MEMBER_VARS:
        vals = template[v].values
        if vals.dtype.kind in "OSU":  # strings as objects: no truncation to the first's width
            members[v] = np.full((g.size, e.size, n_ic), "", dtype=object)
        elif vals.dtype.kind == "f":
            members[v] = np.full((g.size, e.size, n_ic), np.nan)
        else:
            members[v] = np.zeros((g.size, e.size, n_ic), dtype=vals.dtype)
    for k, rec in enumerate(records):
        if rec is None:
            continue
        i, j = divmod(k, e.size)
        finished[i, j] = True
        for v in MEMBER_VARS:
            members[v][i, j] = rec[v].values
        st = rec.state.values
        frac[i, j] = [np.mean(st == s) for s in STATES]
        free = rec.nu.values[st != "trapped"]
        if free.size:
            nu_med[i, j] = float(np.median(free))
        seconds[i, j] = float(rec.attrs["chunk_seconds_total"])
        estimated[i, j] = float(rec.attrs["estimated_seconds"])
    dominant = np.where(finished, np.array(STATES)[np.argmax(np.nan_to_num(frac), axis=-1)], "")
    coexist = (frac >= COEXIST_SHARE).sum(axis=-1) > 1
    dims3 = ("gamma", "eta", "member")
    per_member = {f"{v}_member": (dims3, members[v], dict(template[v].attrs)) for v in MEMBER_VARS}
    for v in ("state", "status"):
        name = f"{v}_member"
        per_member[name] = (dims3, members[v].astype(str), per_member[name][2])
    t_end, dt_sample, tol, seed, n_points = settings
    return xr.Dataset(
        {
            "fraction": (
                ("gamma", "eta", "state"),
                frac,
                {"units": "1", "long_name": "fraction of members in each state"},
            ),
            "dominant": (
                ("gamma", "eta"),
                dominant.astype(str),
                {"long_name": "the state of the most members"},
            ),
            "coexisting": (
                ("gamma", "eta"),
                coexist,
                {"long_name": f">1 state with >= {COEXIST_SHARE:.0%} of the members"},
            ),
            "nu_median": (
                ("gamma", "eta"),
                nu_med,
                {"units": "1", "long_name": "median MSD exponent of untrapped members"},
            ),
            **per_member,
            "seconds": (
                ("gamma", "eta"),
                seconds,
                {"units": "s", "long_name": "measured wall time of the point (run + classify)"},
            ),
            "finished": (
                ("gamma", "eta"),
                finished,
                {"long_name": "point computed (false: not yet finished in the store)"},
            ),
            "estimated_seconds": (
                ("gamma", "eta"),
                estimated,
                {"units": "s", "long_name": "wall time predicted by cost_estimate"},
            ),
        },
        coords={
            "gamma": ("gamma", g, {"units": "1", "long_name": "L/W"}),
            "eta": ("eta", e, {"units": "1", "long_name": "effective flexibility (0 = rigid)"}),
            "state": ("state", list(STATES), {"long_name": "transport state"}),
            "member": index_coord("member", n=n_ic),
        },
        attrs={
            **result_attrs(
                n_ic=n_ic,
                t_end=t_end,
                dt_sample=dt_sample,
                tol=tol,
                seed=seed,
                n_points=n_points,
                rules=json.dumps(rules.__dict__),
                window=json.dumps(None if window is None else [float(w) for w in window]),
            ),
            # the versions that computed the points (a store may be older than this process)
            **{k: v for k, v in template.attrs.items() if k.startswith("version_")},
        },
    )


def cost_estimate(
    etas: Sequence[float],
    n_gammas: int,
    n_ic: int,
    t_end: float,
    n_points: int = 101,
    scheme: str = "bdf2",
) -> dict[str, Any]:
    """Wall time a phase diagram is expected to take, from the measured rates
    :data:`COST_PER_100` (no compilation or start-up included).

    Cost per point scales linearly with ``n_ic / 32`` and ``t_end / 100``; for a flexible
    filament it is the soft rate at ``eta <=`` ``COST_ETAS[0]``, the stiff one at
    ``eta >=`` ``COST_ETAS[1]``, linear in ``log eta`` in between, scaled by
    ``n_points / 101`` (an assumption: the rates are for ``n = 101``); with the ``"auto"`` or
    ``"bdf3"`` scheme divided by the measured :data:`SCHEME_SPEEDUP`.

    Returns
    -------
    dict
        ``per_point_seconds`` (one per eta, in order), ``total_seconds`` (all
        ``n_gammas x len(etas)`` points, one after another) and ``source`` (where the numbers
        come from, a sentence).

    Notes
    -----
    Seconds of wall time on a 2-core machine; the measured rates: docs/classify.md.

    Examples
    --------
    >>> from chaosfil.pipelines.phase_diagram import cost_estimate
    >>> est = cost_estimate([100.0, 1000.0], n_gammas=4, n_ic=32, t_end=1000.0)
    >>> sorted(est), est["total_seconds"] > 0
    (['per_point_seconds', 'source', 'total_seconds'], True)
    """
    e = _check_axis("etas", etas, allow_zero=True)
    scale = (n_ic / 32.0) * (t_end / 100.0)
    lo, hi = COST_ETAS
    soft, stiff = COST_PER_100["flexible_soft"], COST_PER_100["flexible_stiff"]
    scheme = choice("scheme", scheme, limits.FLEXIBLE_SCHEMES)
    if scheme != "bdf2":
        soft /= SCHEME_SPEEDUP["flexible_soft"]
        stiff /= SCHEME_SPEEDUP["flexible_stiff"]
    per = []
    for eta in e:
        if eta == 0:
            c = COST_PER_100["rigid"]
        else:
            f = float(np.clip(np.log(eta / lo) / np.log(hi / lo), 0.0, 1.0))
            c = (soft + f * (stiff - soft)) * n_points / 101.0
        per.append(c * scale)
    return {
        "per_point_seconds": per,
        "total_seconds": float(n_gammas * sum(per)),
        "source": "measured per-point costs of docs/classify.md (an idle 2-core machine) and "
        f"docs/flexible.md (scheme {scheme}): "
        f"32 flexible filaments with n = 101 cost {soft:.3g} s (eta <= {lo:g}) to {stiff:g} s "
        f"(eta = {hi:g}) per 100 L/U0, rigid ones {COST_PER_100['rigid']:g} s; scaled linearly "
        "in members, t_end and n_points (the n_points scaling is assumed, not measured); "
        "compilation not included",
    }


def _scheme(scene: Scene) -> str:
    """The flexible scheme of ``scene`` (the default for a rigid one, which has none)."""
    return limits.FLEXIBLE_SCHEMES[0] if scene.is_rigid else scene.filament.scheme


def _point_stores(store: str | Path, n: int) -> list[Path]:
    return [Path(store) / f"point{k:04d}" for k in range(n)]


def _simulate(
    scenes: list[Scene],
    order: list[int],
    store: str | Path | None,
    client: Any,
    record: PointRecord,
    progress: bool,
) -> list[xr.Dataset]:
    """One :class:`PointRecord` result per scene (in grid order), computed in ``order`` by
    :func:`~chaosfil.ensemble.run_ensembles` (one chunk per point, the record made where it
    ran), in this process or on ``client`` with every point submitted at once."""

    if client is not None and store is None:
        raise ValueError("a Dask client needs a store folder (store=...) for the results")
    stores: list[Path | None] = (
        list(_point_stores(store, len(scenes))) if store is not None else [None] * len(scenes)
    )
    n_ic = max(s.n_members for s in scenes)
    report = _Progress(
        scenes, order, record, stream=sys.stderr if progress else None, slots=_slots(client)
    )
    out = run_ensembles(
        [(scenes[k], stores[k]) for k in order],
        chunk_size=n_ic,
        client=client,
        progress=False,
        reduce=record,
        on_start=report.start,
        on_done=report.done,
    )
    report.finish()
    records: list[xr.Dataset] = [xr.Dataset()] * len(scenes)
    for k, rec in zip(order, out, strict=True):
        records[k] = rec
    return records


def _slots(client: Any) -> Callable[[], int]:
    """How many points can run at once, asked when needed: the worker threads that ``client``
    has at that moment (workers of a batch system come and go), 1 without a client (one point
    after another)."""
    if client is None:
        return lambda: 1

    def threads() -> int:
        try:
            return int(sum(client.nthreads().values()))
        except Exception:  # a progress line must not end a run of hours: count one
            return 1

    return threads


class _Progress:
    """Progress lines of a phase diagram: one per finished point, with its measured wall
    time against :func:`cost_estimate`'s, and the time left: the estimates of the points
    left, scaled by the measured-over-estimated ratio so far, shared by the ``slots()``
    points that can run at once (never less than the longest of them; points in flight
    count whole, so it errs long by up to one point per slot)."""

    def __init__(
        self,
        scenes: list[Scene],
        order: list[int],
        record: PointRecord,
        stream: Any,
        slots: Callable[[], int] = lambda: 1,
    ) -> None:
        self.scenes, self.order, self.stream, self.slots = scenes, order, stream, slots
        self.estimates = []
        for s in scenes:
            eta = 0.0 if s.is_rigid else float(s.filament.eta)
            n = 101 if s.is_rigid else int(s.filament.n)
            est = cost_estimate([eta], 1, s.n_members, s.t_end, n, _scheme(s))
            self.estimates.append(float(est["per_point_seconds"][0]))
        self.todo: list[int] = []
        self.finished: list[int] = []
        self.measured = self.predicted = 0.0
        self.t0 = time.perf_counter()

    def _say(self, text: str) -> None:
        if self.stream is not None:
            print(text, file=self.stream, flush=True)

    def start(self, pending: list[int]) -> None:
        self.todo = [self.order[i] for i, n in enumerate(pending) if n]
        n = len(self.scenes)
        est = sum(self.estimates[k] for k in self.todo)
        self._say(
            f"phase diagram: {n} points, {n - len(self.todo)} already done, "
            f"{len(self.todo)} to compute; cost_estimate for them: {format_duration(est)} "
            "(2-core machine, one point after another)"
        )
        self.t0 = time.perf_counter()

    def done(self, i: int, chunk: Any, ds: xr.Dataset) -> None:
        k = self.order[i]
        sc = self.scenes[k]
        secs = float(ds.attrs["chunk_seconds"])
        est = float(ds.attrs.get("estimated_seconds", self.estimates[k]))
        self.finished.append(k)
        self.measured += secs
        self.predicted += est
        states, counts = np.unique(ds["state"].values.astype(str), return_counts=True)
        rest = [self.estimates[j] for j in self.todo if j not in self.finished]
        par = max(1, min(self.slots(), len(rest)))
        left = self.measured / self.predicted * max(sum(rest) / par, max(rest, default=0.0))
        wall = time.perf_counter() - self.t0
        eta = 0.0 if sc.is_rigid else float(sc.filament.eta)
        self._say(
            f"[{len(self.finished)}/{len(self.todo)}] point {k} (gamma {sc.flow.gamma:g}, "
            f"eta {eta:g}): "
            + ", ".join(f"{c} {s}" for s, c in zip(states, counts, strict=True))
            + f"; {format_duration(secs)}, estimate {format_duration(est)} (x{secs / est:.2f}); "
            f"all so far x{self.measured / self.predicted:.2f}; elapsed {format_duration(wall)}, "
            f"about {format_duration(left)} left at this pace"
            + (f" on {par} worker threads" if par > 1 else "")
        )

    def finish(self) -> None:
        if self.finished:
            self._say(
                f"phase diagram: {len(self.finished)} points computed in "
                f"{format_duration(time.perf_counter() - self.t0)} wall; their measured time "
                f"{format_duration(self.measured)} against the estimate "
                f"{format_duration(self.predicted)} "
                f"(x{self.measured / self.predicted:.2f})"
            )


def _stores(
    gammas: Sequence[float],
    etas: Sequence[float],
    n_ic: int,
    t_end: float,
    store: str | Path,
    settings: dict[str, Any],
) -> list[tuple[Store, list[Any]]]:
    """The checkpoint store of every point (grid order) opened for reading, with its chunks;
    a store made for other settings is refused (``ValueError``) as :func:`phase_diagram`
    would."""
    rules = settings.pop("rules", None)
    window = settings.pop("window", None)
    scenes = phase_scenes(gammas, etas, n_ic, t_end, **settings)
    spec = reduce_spec(PointRecord(Rules() if rules is None else rules, window))
    out = []
    for sc, path in zip(scenes, _point_stores(store, len(scenes)), strict=True):
        chunks = plan_chunks([sc], n_ic)
        out.append((Store(path, [sc], n_ic, chunks, reduce=spec, create=False), chunks))
    return out


def store_status(
    gammas: Sequence[float],
    etas: Sequence[float],
    n_ic: int,
    t_end: float,
    store: str | Path,
    *,
    dt_sample: float = 1.0,
    tol: float = 1e-8,
    seed: int = 0,
    n_points: int = 51,
    scheme: str = "bdf2",
    rules: Rules | None = None,
    window: tuple[float, float] | None = None,
) -> list[dict[str, Any] | None]:
    """Which points of a checkpointed :func:`phase_diagram` are finished, without computing
    or creating anything: per point (grid order), ``None`` if still to compute, else
    ``{"seconds": measured, "estimated_seconds": ...}``. A store made for other settings
    is refused (``ValueError``) as :func:`phase_diagram` would.

    Examples
    --------
    >>> import os, tempfile
    >>> from chaosfil.pipelines.phase_diagram import store_status
    >>> store_status([1.0], [0.0], 2, 40.0, os.path.join(tempfile.mkdtemp(), "pd"))
    [None]
    """

    settings = dict(dt_sample=dt_sample, tol=tol, seed=seed, n_points=n_points, scheme=scheme)
    opened = _stores(
        gammas, etas, n_ic, t_end, store, {**settings, "rules": rules, "window": window}
    )
    out: list[dict[str, Any] | None] = []
    for st, chunks in opened:
        if st.pending():
            out.append(None)
            continue
        parts = [read_netcdf(st.chunk_path(c)).attrs for c in chunks]
        out.append(
            {
                "seconds": float(sum(a["chunk_seconds"] for a in parts)),
                "estimated_seconds": float(sum(a["estimated_seconds"] for a in parts)),
            }
        )
    return out


def read_phase_diagram(
    gammas: Sequence[float],
    etas: Sequence[float],
    n_ic: int,
    t_end: float,
    store: str | Path,
    *,
    dt_sample: float = 1.0,
    tol: float = 1e-8,
    seed: int = 0,
    n_points: int = 51,
    scheme: str = "bdf2",
    rules: Rules | None = None,
    window: tuple[float, float] | None = None,
) -> xr.Dataset:
    """The finished points of a checkpointed :func:`phase_diagram`, computing nothing.

    Takes the arguments :func:`phase_diagram` was called with (a store made for other
    settings is refused, ``ValueError``) and returns its Dataset, in which the points still to
    compute have ``finished`` false, NaN fractions and medians, an empty ``dominant`` and
    empty member states. Raises ``ValueError`` when no point is finished yet.

    Notes
    -----
    For reading a long run while it goes on (the paper-size diagram of Hu, Chu, Shelley &
    Zhang, Fig. 5a: docs/phase_diagram_cluster.md); gamma = L/W, times in L/U0.

    Examples
    --------
    >>> import os, tempfile
    >>> import chaosfil as cf
    >>> from chaosfil.pipelines.phase_diagram import read_phase_diagram
    >>> store = os.path.join(tempfile.mkdtemp(), "pd")
    >>> full = cf.phase_diagram([1.2], [0.0], 2, 40.0, window=(2.0, 4.0), store=store)
    >>> pd = read_phase_diagram([1.2], [0.0], 2, 40.0, store, window=(2.0, 4.0))
    >>> bool(pd.finished.all()), pd.dominant.equals(full.dominant)
    (True, True)
    """

    settings = dict(dt_sample=dt_sample, tol=tol, seed=seed, n_points=n_points, scheme=scheme)
    opened = _stores(
        gammas, etas, n_ic, t_end, store, {**settings, "rules": rules, "window": window}
    )
    records = [None if st.pending() else open_ensemble(st.path) for st, _ in opened]
    g, e = np.asarray(gammas, dtype=float), np.asarray(etas, dtype=float)
    return _diagram(
        records,
        g,
        e,
        n_ic,
        Rules() if rules is None else rules,
        window,
        (t_end, dt_sample, tol, seed, n_points),
    )
