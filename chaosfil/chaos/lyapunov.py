"""Lyapunov spectra from variational equations with QR re-orthonormalisation.

The algorithm (:func:`_benettin`, ~30 lines) talks to the system only through the small
:class:`TangentIntegrator` interface (``reinit``, ``step``, ``deviations``, ``set_deviations``,
``pop_div``, ``status``), after ChaosTools.jl's ``lyapunovspectrum``. Two kinds of system plug
into it: a :class:`~chaosfil.scene.Scene` with a rigid filament (its field from
:func:`chaosfil.rigid.rigid_field`) and any autonomous ODE given as heyoka
``(variable, expression)`` pairs; any other object implementing the interface (a map, a
test stand-in) works as well.

Conventions: exponents in units of 1/time (U0/L for the filament), sorted as they come out of
the QR (descending for a generic trajectory); ``history[..., i, :]`` is the running estimate
after ``i + 1`` intervals ``tau`` of averaging; ``div_mean`` is the time average of
``div F = tr(dF/dZ)`` over the same trajectory and interval, integrated as one extra ODE
variable (independent of the tangent map, so ``sum(exponents) == div_mean`` is a check on the
integration, Liouville's formula ``d/dt log det M = tr J``).

References
----------
Benettin, Galgani, Giorgilli & Strelcyn (1980), Meccanica 15, 9–20, doi:10.1007/BF02128236.
Shimada & Nagashima (1979), Prog. Theor. Phys. 61, 1605, doi:10.1143/PTP.61.1605.
Ramasubramanian & Sriram (2000), Physica D 139, 72–86, doi:10.1016/S0167-2789(99)00234-1.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import xarray as xr

from chaosfil import limits
from chaosfil._progress import progress_bar
from chaosfil._validate import finite_float, real
from chaosfil.chaos._qr import qr_logs, qr_rows
from chaosfil.engine import FORMS, default_batch, observe
from chaosfil.results import index_coord, result_attrs, status_variables
from chaosfil.rigid_model import TANGENT_LENGTH
from chaosfil.scene import Option, Scene, flag, one_of, ranged, register_options, transient
from chaosfil.systems import as_system

__all__ = [
    "lyapunov_spectrum",
    "lyapunov_dataset",
    "lyapunov_part",
    "LyapunovPart",
    "LyapunovResult",
    "TangentIntegrator",
]

#: Work (members x time, in time units) below which the variational system of a large field
#: (``model.compiles_slowly``: the rigid filament's) is built in compact mode: its cold compile
#: (10–30 s non-compact, ~1 s compact) would dominate.
_COMPACT_WORK = 3e4


# ------------------------------------------------------------------------------ result
@dataclass(frozen=True)
class LyapunovResult:
    """A Lyapunov spectrum with its convergence history.

    Attributes
    ----------
    exponents
        Final estimates, ``(k,)`` for one initial condition or ``(N, k)`` for an ensemble
        (units 1/time; U0/L for the filament). NaN for members whose integration failed.
    history
        Running estimates after each stored QR instant, ``(n_hist, k)`` or ``(N, n_hist, k)``.
    times
        ``(n_hist,)`` averaging time (since the end of the transient) of each history row.
    div_mean
        Time average of ``div F`` on the same trajectory and interval, ``()`` or ``(N,)``.
    tau
        Re-orthonormalisation interval.
    t_transient
        Time integrated before averaging started (tangent vectors reset afterwards).
    n_tau
        Number of averaging intervals (averaging time ``n_tau * tau``).
    status
        ``(N,)`` integration outcome per member (``"ok"`` or the failure).
    initial_states
        ``(N, d)`` initial conditions.
    steps
        Integrator steps taken (summed over integrators; a SIMD batch counts once per step).
    seconds
        Wall time of the computation.
    mean, stderr
        Ensemble mean and standard error ``std(ddof=1)/sqrt(N_ok)`` of the exponents, ``(k,)``;
        ``None`` for a single initial condition.

    Notes
    -----
    Exponents in 1/time (U0/L for the rigid filament), times in L/U0; Benettin et al. (1980) with QR
    re-orthonormalisation, as in the supplement's Table S2; docs/chaos_lyapunov.md.

    Examples
    --------
    >>> import heyoka as hy
    >>> from chaosfil.chaos import lyapunov_spectrum
    >>> x, y = hy.make_vars("x", "y")
    >>> res = lyapunov_spectrum([(x, 0.5 * x), (y, -1.0 * y)], [[1.0, 1.0], [2.0, 0.5]],
    ...                         t_end=10.0, tau=1.0, n_history=5)
    >>> res.exponents.shape, res.history.shape, res.times.shape, res.n_tau
    ((2, 2), (2, 5, 2), (5,), 10)
    """

    exponents: np.ndarray
    history: np.ndarray
    times: np.ndarray
    div_mean: np.ndarray
    tau: float
    t_transient: float
    n_tau: int
    status: np.ndarray
    initial_states: np.ndarray
    steps: int = 0
    seconds: float = 0.0
    mean: np.ndarray | None = None
    stderr: np.ndarray | None = None

    @property
    def dataset(self) -> xr.Dataset:
        """This result in the layout of :func:`lyapunov_dataset` (one trajectory is an
        ensemble of one member); times in the system's own unit."""
        res = self
        if self.exponents.ndim == 1:
            res = dataclasses.replace(
                self,
                exponents=self.exponents[None],
                history=self.history[None],
                div_mean=np.atleast_1d(self.div_mean),
                mean=self.exponents,
                stderr=np.full_like(self.exponents, np.nan),
            )
        return _as_dataset(res, time_unit="time")

    @property
    def success(self) -> bool:
        """True when every member integrated to the end."""
        return bool(np.all(self.status == "ok"))


# ----------------------------------------------------------------------------- interface
@runtime_checkable
class TangentIntegrator(Protocol):
    """What :func:`lyapunov_spectrum` needs from a system (``N`` members, dimension ``d``,
    ``k`` tangent vectors). Implementations take arrays and never raise on a failed member:
    they report it in :meth:`status` and return NaN for it.

    Notes
    -----
    Times in the system's units (L/U0 for the rigid filament); the algorithm is Benettin et al.
    (1980), docs/chaos_lyapunov.md.

    Examples
    --------
    Any object with this interface can be analysed, e.g. an exact stand-in for the linear flow
    ``diag(0.3, -2)`` (its deviations are multiplied by ``exp(A dt)``):

    >>> import numpy as np
    >>> from chaosfil.chaos import lyapunov_spectrum
    >>> class Linear:
    ...     dimension, n_deviations = 2, 2
    ...     def reinit(self, u0):
    ...         self.q = np.tile(np.eye(2), (len(u0), 1, 1))
    ...     def step(self, dt):
    ...         self.q = np.exp(np.array([0.3, -2.0]) * dt)[None, :, None] * self.q
    ...     def deviations(self):
    ...         return self.q.copy()
    ...     def set_deviations(self, q):
    ...         self.q = np.array(q)
    ...     def pop_div(self):
    ...         return np.full(len(self.q), np.nan)
    ...     def status(self):
    ...         return np.array(["ok"] * len(self.q))
    >>> res = lyapunov_spectrum(Linear(), np.zeros((1, 2)), t_end=10.0, tau=1.0)
    >>> np.round(res.exponents, 10).tolist()
    [[0.3, -2.0]]
    """

    dimension: int
    n_deviations: int

    def reinit(self, u0: np.ndarray) -> None:
        """Set states ``u0 (N, d)``, time 0, deviations to the first ``k`` unit vectors."""

    def step(self, dt: float) -> None:
        """Advance states and deviations by ``dt``."""

    def deviations(self) -> np.ndarray:
        """Tangent vectors as columns, ``(N, d, k)`` (a copy)."""

    def set_deviations(self, q: np.ndarray) -> None:
        """Replace the tangent vectors by ``q (N, d, k)``."""

    def pop_div(self) -> np.ndarray:
        """``(N,)`` integral of ``div F`` since the last call (NaN when not tracked)."""

    def status(self) -> np.ndarray:
        """``(N,)`` strings, ``"ok"`` or the failure."""


# ----------------------------------------------------------------------------- algorithm
def _reset_transient(tg: TangentIntegrator, t_transient: float, tau: float) -> None:
    """Integrate ``t_transient`` in chunks of ``tau``, resetting the deviations each time."""
    n, d, k = tg.deviations().shape
    eye = np.broadcast_to(np.eye(d)[:, :k], (n, d, k))
    n_full = int(math.floor(t_transient / tau * (1 + 1e-12)))
    rest = t_transient - n_full * tau
    for dt in [tau] * n_full + ([rest] if rest > 1e-12 * tau else []):
        tg.step(dt)
        tg.set_deviations(eye)
    tg.pop_div()


def _benettin(
    tg: TangentIntegrator,
    u0: np.ndarray,
    n_tau: int,
    tau: float,
    t_transient: float,
    keep: np.ndarray,
    show_progress: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Benettin et al. (1980) with Householder QR every ``tau`` (:func:`~chaosfil.chaos._qr.
    qr_logs`, all members in one compiled call): running estimates at the QR instants ``keep``
    ``(N, n_keep, k)``, final exponents ``(N, k)`` and ``div_mean (N,)``."""
    tg.reinit(u0)
    _reset_transient(tg, t_transient, tau)
    n, k = u0.shape[0], tg.n_deviations
    logs, div = np.zeros((n, k)), np.zeros(n)
    hist = np.empty((n, keep.size, k))
    j = 0
    renormalise = getattr(tg, "renormalise", None)  # in place, for the engine's batches
    with progress_bar(n_tau, "Lyapunov (tau intervals)", show_progress) as bar:
        for i in range(n_tau):
            tg.step(tau)
            if renormalise is not None:
                logs += renormalise()
            else:
                q, log_r = qr_logs(tg.deviations())
                logs += log_r
                tg.set_deviations(q)
            div += tg.pop_div()
            if j < keep.size and keep[j] == i:
                hist[:, j] = logs / ((i + 1) * tau)
                j += 1
            bar.update(1)
    return hist, logs / (n_tau * tau), div / (n_tau * tau)


# --------------------------------------------------------------------- heyoka tangent maps
@dataclass(frozen=True)
class _OdeSpec:
    """An autonomous ODE ready for the engine: its model (rigid or user ODE) and parameters."""

    model: Any  # RigidModel or ode_model.OdeModel (given the tolerance)
    dimension: int
    pars: np.ndarray  # (npars,) or (N, npars)
    angle: int | None = None  # index of a 2 pi angle kept reduced by heyoka's reducer
    period: float | None = None  # lattice period of the first two variables (x, y), if any


def _to_cell(st: np.ndarray, period: float | None) -> None:
    """Map x, y (rows 0, 1 of ``st``) into the lattice cell [-P/2, P/2) in place (the field
    is P-periodic there); nothing for a field without a period."""
    if period is not None:
        st[:2] -= period * np.floor(st[:2] / period + 0.5)


class _BatchTangent:
    """:class:`TangentIntegrator` over one engine batch (its real lanes are the members).

    State rows of the variational integrator: ``[Z (d), M (d k, row-major), w]``."""

    def __init__(self, lanes: Any, d: int, k: int, div: bool, period: float | None) -> None:
        self.lanes, self.dimension, self.n_deviations = lanes, d, k
        self._div, self._period = div, period
        self._rows = slice(d, d + d * k)
        self._state, self._n = lanes.state, lanes.n  # a view of the integrator's own state

    def reinit(self, u0: np.ndarray) -> None:  # the engine has set states, time and pars
        self.set_deviations(
            np.broadcast_to(
                np.eye(self.dimension)[:, : self.n_deviations],
                (self.lanes.n, self.dimension, self.n_deviations),
            )
        )
        if self._div:
            self.lanes.state[-1] = 0.0
        self._reduce()
        self.lanes.remember()

    def _reduce(self) -> None:
        _to_cell(self._state, self._period)

    def step(self, dt: float) -> None:
        self.lanes.step(dt)
        self._reduce()

    def deviations(self) -> np.ndarray:
        n = self.lanes.n
        m = self.lanes.state[self._rows, :n].T.reshape(n, self.dimension, self.n_deviations)
        m = m.copy()
        m[~self.lanes.alive[:n]] = np.nan
        return m

    def set_deviations(self, q: np.ndarray) -> None:
        n, b = self.lanes.n, self.lanes.batch
        q = np.asarray(q).reshape(n, -1)
        q = np.where(np.isnan(q), 0.0, q)  # failed lanes (parked) carry zeros
        if b > n:  # padding lanes repeat the last member
            q = q[np.minimum(np.arange(b), n - 1)]
        self.lanes.state[self._rows] = q.T

    def renormalise(self) -> np.ndarray:
        """The Benettin step on the batch state in place (:func:`~chaosfil.chaos._qr.qr_rows`:
        the deviations replaced by their ``Q``); ``(N, k)`` the logarithms of ``diag R``. The
        same numbers as :func:`qr_logs` of :meth:`deviations` and :meth:`set_deviations`,
        without their copies; a failed member's are those of its parked lane, which the
        result discards by the member's status (as :meth:`pop_div`'s)."""
        return qr_rows(self._state, self.dimension, self.n_deviations, self._n)

    def pop_div(self) -> np.ndarray:
        if not self._div:
            return np.full(self._n, np.nan)
        w = self._state[-1, : self._n].copy()
        self._state[-1] = 0.0
        return w

    def status(self) -> np.ndarray:
        return np.asarray(self.lanes.member_status())


class _BenettinLoop:
    """The Lyapunov part's plan for ``k > 1`` (or ``tangent="qr"``): the whole Benettin loop
    for each batch on its worker thread (one task per batch, so QR and renormalisation cost no
    thread hand-offs), on heyoka's variational system or, with ``linear``, on the model's
    linear tangent system with ``k`` columns
    (:meth:`chaosfil.rigid_model.RigidModel.linear_tangent`: the closed-form ``J`` and its
    derived parameters; the same state layout)."""

    def __init__(
        self,
        spec: _OdeSpec,
        n: int,
        k: int,
        div: bool,
        compact: bool,
        n_tau: int,
        tau: float,
        tt: float,
        keep: np.ndarray,
        linear: bool = False,
    ) -> None:
        self.spec, self.k, self.div, self.compact = spec, k, div, compact
        self.n_tau, self.tau, self.tt, self.keep = n_tau, tau, tt, keep
        self.linear = linear
        self.extra_pars = spec.model.tangent_pars(spec.pars) if linear else ()
        self.hist = np.full((n, keep.size, k), np.nan)
        self.expo = np.full((n, k), np.nan)
        self.divm = np.full(n, np.nan)

    def form(self, model: Any, batch: int | None) -> Any:
        if self.linear:
            return model.linear_tangent(self.div, batch, self.compact, vectors=self.k)
        return model.variational(self.k, self.div, batch, self.compact)

    def advance(self, lanes: Any) -> None:
        tg = _BatchTangent(lanes, self.spec.dimension, self.k, self.div, self.spec.period)
        hist, expo, div = _benettin(
            tg, lanes.z0[: lanes.n], self.n_tau, self.tau, self.tt, self.keep, False
        )
        rows = lanes.members[: lanes.n]
        self.hist[rows], self.expo[rows], self.divm[rows] = hist, expo, div


#: The tangent methods of :func:`lyapunov_spectrum` (its ``tangent`` argument).
TANGENTS = ("auto", "qr", "linear", "cell", "normalised")

#: Length (time units) of the propagation chunks of the k = 1 path: x, y are reduced to the
#: lattice cell and the log-growth variable is reset between chunks (so the state stays O(10)
#: and heyoka's error control stays nearly absolute).
_CHUNK = 10.0


class _K1Loop:
    """What the two ``k = 1`` loops share: their arrays (history, exponent, mean
    divergence), the chunk length in ``tau`` and the start at the transient."""

    def __init__(
        self,
        spec: _OdeSpec,
        n: int,
        div: bool,
        compact: bool,
        n_tau: int,
        tau: float,
        tt: float,
        keep: np.ndarray,
    ) -> None:
        self.spec, self.div, self.compact = spec, div, compact
        self.n_tau, self.tau, self.tt, self.keep = n_tau, tau, tt, keep
        self.per_chunk = max(1, int(round(_CHUNK / tau)))
        self.hist = np.full((n, keep.size, 1), np.nan)
        self.expo = np.full((n, 1), np.nan)
        self.divm = np.full(n, np.nan)

    def _reset(self, lanes: Any) -> None:
        d, st = self.spec.dimension, lanes.state
        st[d:] = 0.0
        st[d] = TANGENT_LENGTH
        _to_cell(st, self.spec.period)

    def begin(self, lanes: Any) -> None:
        self._reset(lanes)

    def _store(self, rows: np.ndarray, n: int, logs: np.ndarray, div: np.ndarray) -> None:
        total = self.n_tau * self.tau
        self.expo[rows, 0] = logs[:n] / total
        self.divm[rows] = div[:n] / total if self.div else np.nan


class _NormalisedLoop(_K1Loop):
    """The Lyapunov part's plan for ``k = 1``: the tangent vector is kept at unit length by the
    ODE itself (:func:`chaosfil.rigid_model.normalised_tangent_system`) and ``rho = log |v|`` is
    integrated, so no renormalisation is needed; the running estimate at each QR instant
    ``t_i = t_transient + i tau`` is ``rho(t_i)/(t_i - t_transient)``, which equals Benettin's
    sum of ``log R_11`` over the same intervals (exactly, in exact arithmetic)."""

    def form(self, model: Any, batch: int | None) -> Any:
        return model.normalised_tangent(self.div, batch, self.compact)

    def advance(self, lanes: Any) -> None:
        d, p, tau = self.spec.dimension, self.spec.period, self.tau
        st = lanes.state
        chunk = self.per_chunk * tau
        while lanes.t < self.tt:
            lanes.until(min(self.tt, lanes.t + chunk))
            _to_cell(st, p)
        self._reset(lanes)
        rho, div = np.zeros(lanes.batch), np.zeros(lanes.batch)
        n, keep, j, i = lanes.n, self.keep, 0, 0
        rows = lanes.members[:n]
        while i < self.n_tau:
            i1 = min(self.n_tau, i + self.per_chunk)
            vals = lanes.grid(self.tt + tau * np.arange(i, i1 + 1))
            while j < keep.size and keep[j] < i1:
                r = rho + vals[keep[j] - i + 1, 2 * d] / TANGENT_LENGTH
                self.hist[rows, j, 0] = r[:n] / ((keep[j] + 1) * tau)
                j += 1
            rho += vals[-1, 2 * d] / TANGENT_LENGTH
            if self.div:
                div += vals[-1, 2 * d + 1]
            st[2 * d :] = 0.0
            _to_cell(st, p)
            u = st[d : 2 * d]
            u *= TANGENT_LENGTH / np.sqrt(np.sum(u * u, axis=0))  # |u| is conserved: drift only
            i = i1
        self._store(rows, n, rho, div)


#: Mean log growth of the tangent vector per chunk that the linear k = 1 path aims at: the
#: chunk (at most :data:`_CHUNK`) is sized from the running exponent so that ``|v|`` stays
#: near ``e^4 TANGENT_LENGTH`` and does not take over heyoka's error control. Measured
#: (gamma = 1 and 1.6, tol 1e-8): steps per unit time are lowest at a growth of ~4 per chunk
#: (11.4 and 12.7); growth 7 costs 8 % more steps, chunks of 2 cost 6–15 % more (the last
#: step of every chunk is cut short).
_CHUNK_GROWTH = 4.0


#: The linear ``k = 1`` path in cell coordinates (the unperturbed cellular flow,
#: :func:`chaosfil.rigid_model.cell_scale`): heyoka's angle reducer keeps x, y in one cell after
#: every step, so a chunk is bounded by the tangent's growth alone. The tangent starts at
#: :data:`_CELL_LENGTH` and chunks (at most :data:`_CELL_CHUNK`) aim at a log growth of
#: :data:`_CELL_GROWTH` in the fastest lane: ``|v|`` stays near ``1e-8 e^12 = 1.6e-3``, below
#: the state's O(1) (docs/accuracy.md, section lyapunov-fig3a, measures them).
_CELL_CHUNK = 50.0
_CELL_LENGTH = 1e-8
_CELL_GROWTH = 12.0


class _TangentLoop(_K1Loop):
    """The Lyapunov part's plan for ``k = 1``: ``[Z' = F, v' = J v]`` with the model's tangent map
    (:meth:`chaosfil.rigid_model.RigidModel.linear_tangent`, closed-form ``J v`` and derived
    parameters), sampled at every QR instant ``t_i = t_transient + i tau`` and renormalised
    between chunks of several ``tau`` (Python runs once per chunk, not per ``tau``).

    For one vector the QR of Benettin's method is the normalisation ``v -> v/|v|``, and the
    linear flow commutes with it, so ``log |v(t_i)|`` read on the grid, plus the logs of the
    norms removed at earlier chunk ends, is exactly Benettin's sum of ``log R_11`` up to
    ``t_i``; the running estimate is that sum over ``t_i - t_transient``. Chunks are at most
    :data:`_CHUNK` long and shortened where the exponent is large (:data:`_CHUNK_GROWTH`).

    With ``cell`` (a field with a known lattice period, nothing read on the way) the system
    runs in cell coordinates ``X = x / k``, ``Y = y / k`` (``v`` likewise) that heyoka's angle
    reducer keeps in ``[0, 2 pi)``; ``|v|`` is measured in the physical coordinates (``k^2
    (v_X^2 + v_Y^2) + v_theta^2``), so the estimate is the same quantity, and the chunks follow
    :data:`_CELL_CHUNK`, :data:`_CELL_LENGTH`, :data:`_CELL_GROWTH`."""

    def __init__(
        self,
        spec: _OdeSpec,
        n: int,
        div: bool,
        compact: bool,
        n_tau: int,
        tau: float,
        tt: float,
        keep: np.ndarray,
        cell: bool = False,
    ) -> None:
        super().__init__(spec, n, div, compact, n_tau, tau, tt, keep)
        self.cell = cell
        self._cell_kw = {"cell": True} if cell else {}  # a user ODE has no cell form
        self.extra_pars = spec.model.tangent_pars(spec.pars, **self._cell_kw)
        self.length, self.growth_target = TANGENT_LENGTH, _CHUNK_GROWTH
        self._w2: np.ndarray | None = None  # weights of |v|^2 (None: all 1)
        if cell:
            # from this flow's period (the model's flow is only its structure: not cell_scale)
            k = spec.period / (2 * math.pi)  # type: ignore[operator]
            self.scale = k
            self.reduced = ("x", "y", "theta")
            self.length, self.growth_target = _CELL_LENGTH, _CELL_GROWTH
            self.per_chunk = max(1, int(round(_CELL_CHUNK / tau)))
            self._w2 = np.array([k * k, k * k, 1.0])

    def form(self, model: Any, batch: int | None) -> Any:
        return model.linear_tangent(self.div, batch, self.compact, **self._cell_kw)

    def begin(self, lanes: Any) -> None:
        if self.cell:  # to cell coordinates, which the reducer keeps in [0, 2 pi)
            st = lanes.state
            st[:2] = np.mod(st[:2] / self.scale, 2 * math.pi)
        self._reset(lanes)

    def _reset(self, lanes: Any) -> None:
        if not self.cell:
            super()._reset(lanes)
            return
        st = lanes.state
        st[self.spec.dimension :] = 0.0
        st[self.spec.dimension] = self.length / self.scale

    def _rate(
        self, logs: np.ndarray, last: np.ndarray, alive: np.ndarray, t: float, dt: float
    ) -> float:
        """The growth rate the next chunk is sized for, from the lanes' log growth ``logs``
        over ``t`` and ``last`` over the last chunk ``dt``: the mean running rate in physical
        coordinates; in cell coordinates, whose chunks are long enough for one fast lane's
        ``|v|`` to take over the error control, the fastest lane's running or last rate."""
        if not alive.any():
            return 0.0
        if not self.cell:
            return float(logs[alive].sum()) / int(alive.sum()) / t
        return max(float(logs[alive].max()) / t, float(last[alive].max()) / dt)

    def _log_norm(self, v: np.ndarray) -> np.ndarray:
        """``log |v|`` over the tangent rows ``v (d, B)`` or ``(T, d, B)``."""
        if self._w2 is None:
            sq = np.einsum("ij,ij->j", v, v) if v.ndim == 2 else np.sum(v**2, axis=1)
        else:
            sq = np.einsum("i,...ij->...j", self._w2, v * v)
        return 0.5 * np.log(sq)

    def advance(self, lanes: Any) -> None:
        d, tau, st = self.spec.dimension, self.tau, lanes.state
        per = min(self.per_chunk, max(1, int(round(_CHUNK / tau))))  # until a rate is known
        while lanes.t < self.tt:
            lanes.until(min(self.tt, lanes.t + per * tau))
            self._reset(lanes)
        self._reset(lanes)
        logs, div = np.zeros(lanes.batch), np.zeros(lanes.batch)
        n, keep, j, i = lanes.n, self.keep, 0, 0
        rows = lanes.members[:n]
        v = st[d : 2 * d]
        log_len = math.log(self.length)
        period = None if self.cell else self.spec.period  # cell coordinates: reduced by heyoka
        with np.errstate(divide="ignore"):  # log |v| of a zero vector is -inf
            while i < self.n_tau:
                i1 = min(self.n_tau, i + per)
                if j < keep.size and keep[j] < i1 - 1:  # running estimates inside the chunk
                    vals = lanes.grid(self.tt + tau * np.arange(i, i1 + 1))
                    growth = self._log_norm(vals[:, d : 2 * d]) - log_len
                else:  # only the chunk's end is needed
                    lanes.until(self.tt + tau * i1)
                    growth = (self._log_norm(v) - log_len)[None]
                while j < keep.size and keep[j] < i1:
                    g = growth[keep[j] - i1]  # row of instant keep[j] (the last row is i1)
                    self.hist[rows, j, 0] = (logs + g)[:n] / ((keep[j] + 1) * tau)
                    j += 1
                logs += growth[-1]
                if self.div:
                    div += st[2 * d]
                    st[2 * d :] = 0.0
                rate = self._rate(logs, growth[-1], lanes.alive, i1 * tau, (i1 - i) * tau)
                if rate > 0:  # chunks of ~growth_target log growth (see _rate)
                    per = min(self.per_chunk, max(1, int(self.growth_target / (rate * tau))))
                _to_cell(st, period)
                v *= np.exp(-growth[-1])  # back to length self.length
                i = i1
        self._store(rows, n, logs, div)


def _tau_option(name: str, v: Any, t_end: float) -> float:
    if t_end < limits.TAU[0]:
        raise ValueError(
            f"{name}: the lyapunov observable needs t_end >= {limits.TAU[0]:g} (one "
            f"re-orthonormalisation interval at least), got t_end = {t_end!r}"
        )
    return real(name, v, limits.TAU[0], min(limits.TAU[1], t_end))


class LyapunovPart:
    """The observer part of a Lyapunov spectrum (:mod:`chaosfil.engine`): it asks for the
    tangent form (``k = 1``, :class:`_TangentLoop`, :class:`_NormalisedLoop`) or the
    variational system (:class:`_BenettinLoop`) and paces the pass with the algorithm's own
    plan (renormalisations every ``tau`` or every chunk); the parts beside it observe those
    propagations. ``tangent="auto"`` runs ``k = 1`` in cell coordinates where the model has
    them (:attr:`chaosfil.rigid_model.RigidModel.has_cell_form`), alone and beside other parts
    (which then read ``x, y`` mapped back from heyoka's reductions, :attr:`cell_scale`).

    Build it with :func:`lyapunov_part`; :meth:`result` and :meth:`dataset` read the pass.
    """

    pace = 2
    #: The options of the ``"lyapunov"`` observable (:data:`chaosfil.scene.OPTIONS`).
    OPTIONS = (
        Option("tau", _tau_option, f"[{limits.TAU[0]:g}, t_end]"),
        transient(),
        ranged("k", "integer", limits.EXPONENTS),
        ranged("workers", "integer", limits.WORKERS),
        flag("compact_mode"),
        ranged("n_history", "integer", limits.N_HISTORY),
        flag("div"),
        one_of("tangent", TANGENTS),
        flag("show_progress"),
    )

    def __init__(
        self,
        spec: _OdeSpec,
        z0: np.ndarray,
        single: bool,
        k: int,
        div: bool,
        compact: bool,
        tangent: str,
        n_tau: int,
        tau: float,
        tt: float,
        keep: np.ndarray,
    ) -> None:
        self.spec, self.z0, self.single, self.k, self.div = spec, z0, single, k, div
        self.compact, self.tangent = compact, tangent
        self.n_tau, self.tau, self.tt, self.keep = n_tau, tau, tt, keep
        self.rank = FORMS.index("tangent" if k == 1 and tangent != "qr" else "variational")
        self.end = tt + n_tau * tau
        n = z0.shape[0]
        simd = default_batch() // 2
        self.engine = {
            "batch": None if n == 1 else (simd if n <= simd else default_batch()),
            "scalar": n == 1,
            "angle": spec.angle,
            "per_task": 1,
        }
        spec, n, args = self.spec, self.z0.shape[0], (self.n_tau, self.tau, self.tt, self.keep)
        self.loop: Any
        if self.rank == FORMS.index("variational"):
            linear = self.tangent != "qr"
            self.loop = _BenettinLoop(spec, n, self.k, self.div, self.compact, *args, linear)
            self.algorithm = "linear_qr" if linear else "qr"
        else:
            cell = self.tangent in ("auto", "cell") and getattr(
                spec.model, "has_cell_form", False
            )  # a user ODE has none
            if self.tangent == "cell" and not cell:
                raise ValueError(
                    "tangent='cell' needs the closed-form field of a flow with a known lattice "
                    "period; use tangent='linear'"
                )
            k1 = _NormalisedLoop if self.tangent == "normalised" else _TangentLoop
            kw = {"cell": True} if cell else {}
            self.loop = k1(spec, n, self.div, self.compact, *args, **kw)
            normalised = self.tangent == "normalised"
            self.algorithm = "normalised" if normalised else ("cell" if cell else "linear")
        self.extra_pars = getattr(self.loop, "extra_pars", ())
        self.reduced = getattr(self.loop, "reduced", ("theta",))
        self.cell_scale = self.loop.scale if self.algorithm == "cell" else None

    def form(self, model: Any, batch: int | None) -> Any:
        return self.loop.form(model, batch)

    def begin(self, lanes: Any) -> None:
        if hasattr(self.loop, "begin"):
            self.loop.begin(lanes)

    def plan(self, lanes: Any) -> None:
        self.loop.advance(lanes)

    def result(self, status: np.ndarray, steps: int, seconds: float) -> LyapunovResult:
        """The :class:`LyapunovResult` of the pass that ran this part."""
        d = self.loop
        return _result(
            np.asarray(status).astype(str),
            steps,
            self.z0,
            self.single,
            d.hist,
            d.expo,
            d.divm,
            (self.keep + 1) * self.tau,
            self.tau,
            self.tt,
            self.n_tau,
            seconds,
        )

    def dataset(self, status: np.ndarray, steps: int, seconds: float = 0.0) -> xr.Dataset:
        """The :func:`lyapunov_dataset` of the pass that ran this part."""
        res = self.result(status, steps, seconds)
        return _as_dataset(res, tol=self.spec.model.tol, tangent=self.algorithm)


# ---------------------------------------------------------------------------- systems
def _system_spec(system: Any, pars: Any, tol: float) -> _OdeSpec:
    """The engine's model of ``system`` (a :class:`~chaosfil.systems.System`) at ``tol``, with
    its parameter values or ``pars`` (``(npars,)`` or per member ``(N, npars)``)."""
    model = system.model(tol)
    p = system.param_values if pars is None else np.asarray(pars, dtype=float)
    if p.ndim not in (1, 2) or p.shape[-1] != len(system.param_names) or not np.all(np.isfinite(p)):
        raise ValueError(
            f"pars must be finite with shape (npars,) or (N, npars), npars = "
            f"{len(system.param_names)} ({', '.join(system.param_names) or 'none'}), got "
            f"shape {p.shape}"
        )
    if p.ndim == 2 and system.lattice is not None:
        # the lattice reductions between intervals use one period: values that change it
        # would move members by a non-period of their own field
        for row in np.unique(p, axis=0):
            values = dict(zip(system.param_names, row.tolist(), strict=True))
            other = system.with_params(**values)
            if other.lattice != system.lattice:
                raise ValueError(
                    f"pars: per-member values must keep the field's lattice period "
                    f"{system.lattice:g}; {values} gives {other.lattice:g} (run one ensemble "
                    "per period)"
                )
    return _OdeSpec(model, system.dimension, p, angle=system.angle, period=system.lattice)


# ------------------------------------------------------------------------------ public API
def _validate_times(t_end: Any, tau: Any, t_transient: Any) -> tuple[float, float, float, int]:
    tau_, tt = finite_float("tau", tau), finite_float("t_transient", t_transient)
    te = finite_float("t_end", t_end)
    if tau_ <= 0:
        raise ValueError(f"tau must be > 0, got {tau!r}")
    if tt < 0:
        raise ValueError(f"t_transient must be >= 0, got {t_transient!r}")
    if te - tt <= tau_:
        raise ValueError(
            f"t_end must exceed t_transient + tau = {tt + tau_:g} (at least two "
            f"re-orthonormalisations), got t_end={t_end!r}"
        )
    n_tau = int(math.floor((te - tt) / tau_ * (1 + 1e-12)))
    return te, tau_, tt, n_tau


def _validate_ic(ic: Any, d: int) -> tuple[np.ndarray, bool]:
    z = np.asarray(ic, dtype=float)
    single = z.ndim == 1
    z = z[None] if single else z
    if z.ndim != 2 or z.shape[1] != d or z.shape[0] == 0:
        raise ValueError(
            f"ic must be one state of shape ({d},) or an ensemble (N, {d}); got "
            f"shape {np.shape(ic)}"
        )
    if not np.all(np.isfinite(z)):
        raise ValueError("ic must be finite (no NaN or inf)")
    return z, single


def _history_index(n_tau: int, n_history: int | None) -> np.ndarray:
    if n_history is None or n_history >= n_tau:
        return np.arange(n_tau)
    if int(n_history) < 1:
        raise ValueError(f"n_history must be >= 1 or None, got {n_history!r}")
    return np.unique(np.round(np.linspace(0, n_tau - 1, int(n_history)))).astype(int)


def lyapunov_spectrum(
    system: Any,
    ic: Any = None,
    t_end: float | None = None,
    tau: float = 1.0,
    t_transient: float = 0.0,
    tol: float | None = None,
    pars: Any = None,
    show_progress: bool = False,
    *,
    k: int | None = None,
    workers: int = 2,
    compact_mode: bool | None = None,
    n_history: int | None = None,
    div: bool = True,
    tangent: str = "auto",
) -> LyapunovResult:
    """Lyapunov spectrum of an autonomous flow from its variational equations.

    ``lyapunov_spectrum(scene)`` or ``lyapunov_spectrum(sys, ic, t_end)`` → :class:`LyapunovResult`.

    Parameters
    ----------
    system
        A system (:class:`~chaosfil.systems.ODE`, :class:`~chaosfil.systems.RigidFilament`,
        or what :func:`~chaosfil.systems.as_system` accepts: a flow, a list of heyoka
        ``(variable, expression)`` pairs), a :class:`~chaosfil.scene.Scene` with a rigid
        filament (its system, states, ``t_end`` and ``tol``), or an object implementing
        :class:`TangentIntegrator`.
    ic
        One state ``(d,)`` or an ensemble ``(N, d)``; ``None`` takes the scene's initial states
        (ensemble layout). Filament states are ``(x, y, theta)`` in units of L and radians.
    t_end
        End time (units of time, L/U0 for the filament); averaging runs over
        ``[t_transient, t_end]`` in ``n_tau = floor((t_end - t_transient)/tau)`` intervals.
        ``None`` takes ``scene.t_end``.
    tau = 1.0
        Re-orthonormalisation interval (the paper's ``tau``).
    t_transient = 0.0
        Time integrated before averaging (ChaosTools' ``Ttr``).
    tol = None
        heyoka tolerance; ``None`` takes ``scene.tol`` or the system's ``default_tol``.
    pars = None
        Parameter values ``(npars,)`` or per member ``(N, npars)`` in the system's
        ``param_names`` order; ``None`` takes the system's own values. Per-member values
        must keep a lattice system's period (the filament's ``gamma``, for instance, may
        not vary: one ensemble per ``gamma``).
    show_progress = False
        A progress bar over the tau intervals.
    k = None
        Number of exponents (the first ``k``); ``None`` means all ``d``. With ``k < d`` only
        ``k`` tangent vectors are integrated (cheaper; ``lambda_1`` alone needs ``k = 1``).
    workers = 2
        Threads for ensembles (SIMD batches of ``hy.recommended_simd_size()`` lanes).
    compact_mode = None
        heyoka compact mode for the variational system; ``None`` chooses compact mode for a
        large field (the rigid filament's, whose cold non-compact compile takes 10–30 s;
        afterwards heyoka's disk cache makes it ~0.1 s and its steps are ~3x faster) when
        ``N * t_end < 3e4``; a small ODE such as Lorenz compiles in milliseconds and is never
        compact by default.
    n_history = None
        Keep the running estimate at this many evenly spaced QR instants (the last included);
        ``None`` keeps all ``n_tau`` (memory ``8 N n_tau k`` bytes).
    div = True
        Integrate ``div F`` (one more ODE variable, ~20–40% more work); ``False`` gives
        ``div_mean = NaN``.
    tangent = "auto"
        How the tangent vectors are carried (:data:`TANGENTS`): ``"qr"``, heyoka's variational
        system with a QR every ``tau`` (any ``k``); ``"linear"``, the model's linear tangent
        system ``[Z, M' = J M]`` (the filament's closed-form ``J``, about half the cost per step
        of ``"qr"`` at ``k = 3``; heyoka's variational system for an ODE), renormalised between
        chunks for ``k = 1`` and with a QR every ``tau`` for ``k > 1``; for ``k = 1`` alone,
        ``"cell"`` (the linear system in cell coordinates, for a closed-form field with a known
        lattice period) or ``"normalised"`` (the norm-preserving tangent of Dieci, Russell &
        Van Vleck 1997). ``"auto"``: ``"cell"`` where available, else ``"linear"``. All give
        the same exponents up to integration error.

    Returns
    -------
    LyapunovResult
        ``exponents (k,)`` or ``(N, k)``, ``history``, ``times``, ``div_mean``, and for an
        ensemble ``mean``/``stderr`` over members.

    Raises
    ------
    ValueError
        ``tau <= 0``, ``t_transient < 0``, ``t_end <= t_transient + tau``, an ``ic`` of the
        wrong shape or non-finite, a bad ``tol``/``k``/``pars``, a flexible filament.

    Notes
    -----
    Method: Benettin et al. (1980) / Shimada & Nagashima (1979) — the tangent vectors (columns
    of ``M``, initially the first ``k`` unit vectors) obey ``M' = J M`` (the model's linear
    tangent system, or heyoka's ``var_ode_sys``, forward mode, order 1, with
    ``tangent="qr"``); every ``tau`` they are replaced by the ``Q`` of a
    Householder QR with the signs of ``diag R`` absorbed (``Q R``, ``R_ii > 0``) and
    ``log R_ii`` is accumulated: ``lambda_i = sum log R_ii / (n_tau tau)``. The paper used
    Gram–Schmidt (same ``Q`` and ``R`` in exact arithmetic) and RK4. ``div F`` is integrated
    as an extra ODE variable and reset every ``tau``. For the filament, theta is kept in
    ``[0, 2 pi)`` by heyoka's angle reducer and, for the unperturbed cellular flow, ``x, y``
    in ``[-W, W)`` between intervals (the field is periodic; tangent vectors are unchanged),
    so heyoka's error control stays absolute at any ``t_end``.

    References
    ----------
    Benettin et al. (1980), Meccanica 15, 9, doi:10.1007/BF02128236;
    Shimada & Nagashima (1979), Prog. Theor. Phys. 61, 1605, doi:10.1143/PTP.61.1605;
    Ramasubramanian & Sriram (2000), Physica D 139, 72, doi:10.1016/S0167-2789(99)00234-1.

    Examples
    --------
    A linear flow ``xdot = 0.5 x, ydot = -y`` has exponents ``(0.5, -1)`` exactly, and their sum is
    the mean divergence (units: 1/time); any heyoka ``(variable, expression)`` list works:

    >>> import heyoka as hy
    >>> import numpy as np
    >>> from chaosfil.chaos import lyapunov_spectrum
    >>> x, y = hy.make_vars("x", "y")
    >>> res = lyapunov_spectrum([(x, 0.5 * x), (y, -1.0 * y)], [1.0, 1.0], t_end=20.0, tau=1.0)
    >>> np.round(res.exponents, 10).tolist(), round(float(res.div_mean), 10)
    ([0.5, -1.0], -0.5)

    The rigid filament of a scene (Table S2; units U0/L):

    >>> import chaosfil as cf
    >>> scene = cf.Scene(cf.CellularFlow(1.0), ic=(0.1, 0.1, 0.5), t_end=20.0, tol=1e-8)
    >>> res = cf.lyapunov_spectrum(scene, tau=1.0)
    >>> res.exponents.shape, bool(np.isclose(res.exponents.sum(), res.div_mean[0]))
    ((1, 3), True)
    """

    t0 = time.perf_counter()
    if isinstance(system, TangentIntegrator):
        if ic is None or t_end is None:
            raise ValueError("ic and t_end are required unless system is a Scene")
        te, tau_, tt, n_tau = _validate_times(t_end, tau, t_transient)
        z0, single = _validate_ic(ic, system.dimension)
        _validate_k(k, tangent, system.dimension)
        keep = _history_index(n_tau, n_history)
        try:
            hist, expo, div_ = _benettin(system, z0, n_tau, tau_, tt, keep, show_progress)
        finally:
            if hasattr(system, "close"):
                system.close()
        status = np.asarray(system.status()).astype(str)
        steps = int(getattr(system, "steps", 0))
        return _result(
            status,
            steps,
            z0,
            single,
            hist,
            expo,
            div_,
            (keep + 1) * tau_,
            tau_,
            tt,
            n_tau,
            time.perf_counter() - t0,
        )
    part = lyapunov_part(
        system,
        ic,
        t_end,
        tau,
        t_transient,
        tol,
        pars,
        k=k,
        compact_mode=compact_mode,
        n_history=n_history,
        div=div,
        tangent=tangent,
    )
    status, steps = _run_alone(part, workers, show_progress)
    return part.result(status, steps, time.perf_counter() - t0)


register_options("lyapunov", LyapunovPart.OPTIONS)


def lyapunov_part(
    system: Any,
    ic: Any = None,
    t_end: float | None = None,
    tau: float = 1.0,
    t_transient: float = 0.0,
    tol: float | None = None,
    pars: Any = None,
    *,
    k: int | None = None,
    compact_mode: bool | None = None,
    n_history: int | None = None,
    div: bool = True,
    tangent: str = "auto",
) -> LyapunovPart:
    """The validated :class:`LyapunovPart` of :func:`lyapunov_spectrum` (the same arguments but
    ``workers`` and ``show_progress``; a system, not a :class:`TangentIntegrator`), for a
    pass of its own or beside other parts.

    Notes
    -----
    Units as in :func:`lyapunov_spectrum`; docs/chaos_lyapunov.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.chaos.lyapunov import lyapunov_part
    >>> scene = cf.Scene(cf.CellularFlow(1.0), ic=(0.1, 0.1, 0.5), t_end=20.0, tol=1e-8)
    >>> part = lyapunov_part(scene, tau=0.5, k=1)
    >>> part.n_tau, part.end, part.rank       # rank 1: the tangent form (chaosfil.engine.FORMS)
    (40, 20.0, 1)
    """
    if isinstance(system, Scene):
        system, ic, t_end, tol = system.inputs(ic, t_end, tol)
    if ic is None or t_end is None:
        raise ValueError("ic and t_end are required unless system is a Scene")
    system = as_system(system, "lyapunov_spectrum")
    tol_ = system.default_tol if tol is None else finite_float("tol", tol)
    if not 0 < tol_ <= 1e-2:
        raise ValueError(f"tol must be in (0, 1e-2], got {tol!r}")
    spec = _system_spec(system, pars, tol_)
    te, tau_, tt, n_tau = _validate_times(t_end, tau, t_transient)
    z0, single = _validate_ic(ic, spec.dimension)
    k_ = _validate_k(k, tangent, spec.dimension)
    if spec.pars.ndim == 2 and spec.pars.shape[0] != z0.shape[0]:
        raise ValueError(
            f"pars of shape (N, npars) needs N = {z0.shape[0]} rows, got {spec.pars.shape[0]}"
        )
    keep = _history_index(n_tau, n_history)
    if compact_mode is None:
        small_run = z0.shape[0] * te < _COMPACT_WORK
        compact = small_run and spec.model.compiles_slowly
    else:
        compact = compact_mode
    return LyapunovPart(spec, z0, single, k_, div, bool(compact), tangent, n_tau, tau_, tt, keep)


def _run_alone(part: LyapunovPart, workers: int, show_progress: bool) -> tuple[Any, Any]:
    """The engine pass of ``part`` alone: per-member status and step counts."""
    return observe(
        part.spec.model,
        part.spec.pars,
        part.z0,
        [part],
        workers=workers,
        progress=show_progress,
        label="Lyapunov (batches)",
    )


def _validate_k(k: Any, tangent: Any, d: int) -> int:
    k_ = d if k is None else int(k)
    if not 1 <= k_ <= d:
        raise ValueError(f"k must be in [1, {d}], got {k!r}")
    if tangent not in TANGENTS:
        raise ValueError(f"tangent must be one of {TANGENTS}, got {tangent!r}")
    if k_ > 1 and tangent not in ("auto", "qr", "linear"):
        raise ValueError(f"tangent={tangent!r} computes lambda_1 alone (k = 1), got k={k_}")
    return k_


def _result(
    status: np.ndarray,
    steps: int,
    z0: np.ndarray,
    single: bool,
    hist: np.ndarray,
    expo: np.ndarray,
    div: np.ndarray,
    times: np.ndarray,
    tau: float,
    tt: float,
    n_tau: int,
    seconds: float,
) -> LyapunovResult:
    bad = status != "ok"
    expo[bad], hist[bad], div[bad] = np.nan, np.nan, np.nan
    common = {
        "times": times,
        "tau": tau,
        "t_transient": tt,
        "n_tau": n_tau,
        "status": status,
        "initial_states": z0,
        "steps": int(steps),
        "seconds": seconds,
    }
    if single:
        return LyapunovResult(expo[0], hist[0], div_mean=np.asarray(div[0]), **common)
    ok = ~bad
    n_ok = int(ok.sum())
    mean = expo[ok].mean(axis=0) if n_ok else np.full(expo.shape[1], np.nan)
    stderr = (
        expo[ok].std(axis=0, ddof=1) / math.sqrt(n_ok)
        if n_ok > 1
        else np.full(expo.shape[1], np.nan)
    )
    return LyapunovResult(expo, hist, div_mean=div, mean=mean, stderr=stderr, **common)


def lyapunov_dataset(
    scene: Any, tau: float = 1.0, t_transient: float = 0.0, **kwargs: Any
) -> xr.Dataset:
    """The ``"lyapunov"`` observable of a scene as an ``xarray.Dataset``.

    Parameters
    ----------
    scene
        A :class:`~chaosfil.scene.Scene` with a rigid filament (its ``t_end``, ``tol`` and
        initial states are used).
    tau = 1.0, t_transient = 0.0
        As in :func:`lyapunov_spectrum` (units L/U0).
    **kwargs
        ``k``, ``workers``, ``compact_mode``, ``n_history``, ``div``, ``show_progress`` of
        :func:`lyapunov_spectrum`.

    Returns
    -------
    xarray.Dataset
        ``lyapunov_exponents (member, exponent)``, ``lyapunov_history (member, tau_time,
        exponent)``, ``div_mean (member)``, ``lyapunov_status`` and
        ``lyapunov_status_reason (member)``,
        ``lyapunov_mean``/``lyapunov_stderr (exponent)``; coords ``member``, ``exponent``
        (1 = largest), ``tau_time`` (averaging time, L/U0); attrs ``lyapunov_tau``,
        ``lyapunov_t_transient``, ``lyapunov_n_tau``, ``lyapunov_steps``, ``lyapunov_method``.

    Notes
    -----
    Exponents in U0/L, ``tau_time`` in L/U0; the spectrum of Table S2 and Fig. 3a of Hu, Chu,
    Shelley & Zhang (Benettin et al. 1980); docs/chaos_lyapunov.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.chaos import lyapunov_dataset
    >>> scene = cf.Scene(cf.CellularFlow(1.0), ic=cf.RandomIC(2, seed=0), t_end=20.0, tol=1e-8)
    >>> ds = lyapunov_dataset(scene, tau=1.0)
    >>> ds.lyapunov_exponents.dims, ds.exponent.values.tolist()
    (('member', 'exponent'), [1, 2, 3])
    """
    t0 = time.perf_counter()
    workers = kwargs.pop("workers", 2)
    show_progress = kwargs.pop("show_progress", False)
    part = lyapunov_part(scene, tau=tau, t_transient=t_transient, **kwargs)
    status, steps = _run_alone(part, workers, show_progress)
    return part.dataset(status, steps, time.perf_counter() - t0)


#: What each tangent method of :data:`TANGENTS` computes (``attrs["lyapunov_tangent"]``).
_TANGENT_METHODS = {
    "qr": "k tangent vectors (heyoka variational equations), Householder QR every tau",
    "linear_qr": "k tangent vectors (the model's linear tangent system), Householder QR every tau",
    "linear": "one tangent vector (the linear tangent system), renormalised between chunks",
    "cell": "one tangent vector in cell coordinates, renormalised between chunks",
    "normalised": "one tangent vector kept at unit length by the ODE, its log growth integrated",
}


def _as_dataset(
    res: LyapunovResult,
    time_unit: str = "L/U0",
    tol: float | None = None,
    tangent: str | None = None,
) -> xr.Dataset:
    n, k = res.exponents.shape
    rate = {"units": f"1/({time_unit})" if time_unit != "L/U0" else "U0/L"}
    return xr.Dataset(
        {
            "lyapunov_exponents": (
                ("member", "exponent"),
                res.exponents,
                {**rate, "long_name": "Lyapunov exponent"},
            ),
            "lyapunov_history": (
                ("member", "tau_time", "exponent"),
                res.history,
                {**rate, "long_name": "running Lyapunov estimate"},
            ),
            "div_mean": (
                "member",
                res.div_mean,
                {**rate, "long_name": "time average of div F on the trajectory"},
            ),
            **status_variables(res.status, prefix="lyapunov_"),
            "lyapunov_mean": ("exponent", res.mean, {**rate, "long_name": "ensemble mean"}),
            "lyapunov_stderr": (
                "exponent",
                res.stderr,
                {**rate, "long_name": "standard error of the ensemble mean"},
            ),
        },
        coords={
            "member": index_coord("member", n=n),
            "exponent": index_coord(
                "exponent", np.arange(1, k + 1), long_name="exponent index (1 = largest)"
            ),
            "tau_time": (
                "tau_time",
                res.times,
                {"units": time_unit, "long_name": "averaging time since the transient"},
            ),
        },
        attrs={
            **result_attrs(),
            "lyapunov_tau": res.tau,
            "lyapunov_t_transient": res.t_transient,
            "lyapunov_n_tau": res.n_tau,
            "lyapunov_steps": res.steps,
            "lyapunov_seconds": res.seconds,
            "lyapunov_method": "Benettin et al. (1980), tangent vectors renormalised every tau; "
            "div F integrated as an extra ODE variable",
            **({} if tol is None else {"lyapunov_tol": tol}),
            **({} if tangent is None else {"lyapunov_tangent": _TANGENT_METHODS[tangent]}),
        },
    )
