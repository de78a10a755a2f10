"""The one propagation engine: every heyoka integration of chaosfil runs here.

An analysis never builds or drives an integrator. It hands the engine a *pass* (a small
object with four hooks) and the members' initial states; the engine

* takes the compiled form the pass asks for from the model (:mod:`chaosfil.rigid_model`, or
  :class:`chaosfil.ode_model.OdeModel` for a user ODE) and keeps one copy of it per worker thread;
* cuts the members into SIMD batches (twice heyoka's recommended SIMD size by default),
  padding the last batch with copies of its last member;
* sets time, state (theta reduced to ``[0, 2 pi)``) and parameters of each batch, keeps theta
  reduced after every step (``hy.callback.angle_reducer``) so error control stays absolute;
* applies **one success rule** to every call (:func:`lane_ok`): a lane succeeds while heyoka's
  outcome is ``time_limit`` or ``success``, the lane reached the requested time and its state
  is finite; a failed lane gets the status ``"failed near t=...: <outcome>"`` and is parked on
  its initial state so the rest of its batch keeps going (its results are NaN);
* runs batches on a persistent pool of worker threads (heyoka releases the GIL while it
  propagates) and shows progress.

Pass hooks (all optional except ``form``), called per batch on a worker thread:

``form(model, batch)``
    the compiled template to copy (e.g. ``model.plain(batch)``);
``extra_pars``
    attribute: parameters appended after the flow's (derived parameters, event thresholds),
    shared ``(n_extra,)`` or per member ``(N, n_extra)``, or ``()``;
``begin(lanes)``
    after time, state and parameters are set (tangent vectors, coordinates);
``advance(lanes)``
    the propagation plan: calls :meth:`Lanes.until`, :meth:`Lanes.grid` or :meth:`Lanes.step`
    and does what the analysis needs between them (store samples, renormalise);
``finish(lanes)``
    read what the batch produced into the pass's own arrays (rows ``lanes.members``).
``reduced``
    attribute (optional): the variables heyoka's angle reducer keeps in ``[0, 2 pi)`` after
    every step (default ``("theta",)``; the Lyapunov ``k = 1`` loop adds ``x, y`` in cell
    coordinates);
``stop_word``, ``stop_pars``
    attributes (optional): a form with *terminal* events stops a lane where one fires; the
    lane gets the status word ``stop_word`` (e.g. ``"exited"``,
    :data:`chaosfil.domain.EXITED`), its stop time and event index are kept in
    :attr:`Lanes.stop_time`, :attr:`Lanes.stop_event`, and it is parked like a failed lane,
    so the rest of its batch goes on (:meth:`Lanes.until`, :meth:`Lanes.grid` resume the
    batch, which heyoka stops as a whole). ``stop_pars`` (optional) replaces the last
    parameters of a stopped lane (event thresholds that keep its events from firing while
    it is parked). Without ``stop_word`` a terminal event is a failure.

Per-member outcomes come back as the status words ``"ok"`` (:data:`SUCCESS`), ``"failed near
t=...: <outcome>"`` or the pass's ``stop_word`` (the words of
:data:`chaosfil.results.STATUS_WORDS`, which results split into a word and a reason with
:func:`chaosfil.results.status_variables`).
"""

from __future__ import annotations

import copy
import functools
import math
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numba import njit

from chaosfil._progress import progress_bar
from chaosfil.domain import EXITED, N_EVENT_PARS, PARKED_EVENT_PARS, event_pars, exit_events

__all__ = [
    "Engine",
    "Lanes",
    "Pass",
    "lane_ok",
    "terminal_index",
    "SUCCESS",
    "default_batch",
    "FORMS",
    "Call",
    "ObserverPart",
    "ObserverPass",
    "TrajectoryPart",
    "ExitPart",
    "dense_values",
    "observe",
    "span_ends",
]

#: The status word of a member that integrated to the end.
SUCCESS = "ok"

_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()
_LOCAL = threading.local()


def _pool(workers: int) -> ThreadPoolExecutor:
    """A persistent pool of ``workers`` threads (their integrator copies survive calls)."""
    with _POOLS_LOCK:
        if workers not in _POOLS:
            _POOLS[workers] = ThreadPoolExecutor(
                max_workers=workers, thread_name_prefix="chaosfil-engine"
            )
        return _POOLS[workers]


def default_batch() -> int:
    """Lanes per batch: two SIMD vectors (measured 1.3–1.8x faster than one here).

    Notes
    -----
    A count of lanes (no units); measured in benchmarks/engine.py (docs/accuracy.md).

    Examples
    --------
    >>> from chaosfil.engine import default_batch
    >>> default_batch() >= 2
    True
    """
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    return 2 * int(hy.recommended_simd_size())


@functools.lru_cache(maxsize=1)
def _ok_outcomes() -> tuple[Any, ...]:
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    return (hy.taylor_outcome.time_limit, hy.taylor_outcome.success)


def _reducer(names: Sequence[str] = ("theta",)) -> Any:
    """heyoka's angle reducer (a stateless C++ step callback) on the variables ``names``: the
    rigid model's ``theta``, and ``x, y`` in cell coordinates
    (:func:`chaosfil.rigid_model.cell_scale`)."""
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    return hy.callback.angle_reducer([hy.expression(v) for v in names])


def terminal_index(outcome: Any) -> int:
    """The index ``k`` of the terminal event that stopped a propagation (heyoka's outcome
    ``-(k + 1)``), or ``-1`` for any other outcome.

    Notes
    -----
    heyoka reports a stop by terminal event ``k`` as the outcome ``-(k + 1)``; the bounded
    domain's exit events (:func:`chaosfil.domain.exit_events`) are read this way.

    Examples
    --------
    >>> import heyoka as hy
    >>> from chaosfil.engine import terminal_index
    >>> terminal_index(-3), terminal_index(hy.taylor_outcome.time_limit)
    (2, -1)
    """
    code = int(outcome)
    return -code - 1 if -(2**32) < code < 0 else -1


def lane_ok(outcome: Any, t_reached: float, t_target: float, finite: bool) -> bool:
    """The one success rule: an accepted outcome, the target time reached, a finite state.

    Notes
    -----
    Times in the model's units (L/U0 for the rigid filament); the rule is docs/chaos_engine.md's.

    Examples
    --------
    >>> import heyoka as hy
    >>> from chaosfil.engine import lane_ok
    >>> lane_ok(hy.taylor_outcome.time_limit, 1.0, 1.0, True)
    True
    >>> lane_ok(hy.taylor_outcome.time_limit, 0.5, 1.0, True)     # stopped short of the target
    False
    """
    reached = abs(t_reached - t_target) <= 1e-12 * max(1.0, abs(t_target))
    return outcome in _ok_outcomes() and reached and finite


#: Steps below which :meth:`Lanes.until_dense` records the Taylor coefficients in a step
#: callback instead of asking heyoka for its continuous output: recorded steps are cheaper for
#: calls of up to ~1000 steps, the two cost about the same at ~5000 (benchmarks/one_pass.py,
#: docs/accuracy.md section one-pass).
RECORD_STEPS = 2000

#: Steps per time unit assumed before a batch has taken any (the cellular flow at gamma ~ 1,
#: tol 1e-8 to 1e-12, takes 10-25).
_FIRST_RATE = 20.0


class _Tape:
    """A heyoka step callback copying each step's Taylor coefficients and end time into
    buffers that grow as needed: it holds views of the integrator's own ``tc`` and ``time``
    and copies their bytes by ``memoryview`` (no numpy call and no heyoka attribute lookup per
    step). :meth:`start` begins a call, :meth:`result` returns views of what it recorded."""

    def __init__(self, ta: Any, scalar: bool) -> None:
        tc = ta.tc
        self._src = memoryview(tc.reshape(-1)).cast("B")
        self._tsrc = None if scalar else memoryview(np.ravel(ta.time)).cast("B")
        self.batch = 1 if scalar else int(ta.batch_size)
        self._shape = (*tc.shape[:2], self.batch)
        self._dtype = tc.dtype
        self._nb = tc.nbytes
        self._tb = self.batch * tc.dtype.itemsize
        self.n = 0
        self._alloc(0)

    def _alloc(self, cap: int) -> None:
        tcs = np.empty((cap, *self._shape), dtype=self._dtype)
        times = np.empty((cap + 1, self.batch), dtype=self._dtype)
        if self.n:
            tcs[: self.n] = self.tcs[: self.n]
        if cap:
            times[: self.n + 1] = self.times[: self.n + 1]
        self.tcs, self.times, self.cap = tcs, times, cap
        self._m = memoryview(tcs.reshape(-1)).cast("B")
        self._mt = memoryview(times.reshape(-1)).cast("B")

    def start(self, t0: Any, expected: int) -> None:
        """Begin a call at times ``t0`` (per lane) expecting about ``expected`` steps."""
        self.n = 0
        if expected > self.cap:
            self._alloc(max(64, int(1.25 * expected)))
        self.times[0] = t0

    def __call__(self, ta: Any) -> bool:
        n = self.n
        if n == self.cap:
            self._alloc(2 * self.cap)
        o = n * self._nb
        self._m[o : o + self._nb] = self._src
        if self._tsrc is None:
            self.times[n + 1, 0] = ta.time
        else:
            o = (n + 1) * self._tb
            self._mt[o : o + self._tb] = self._tsrc
        self.n = n + 1
        return True

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """``times (S + 1, B)``, ``tcs (S, nvars, order + 1, B)`` of the call (views)."""
        return self.times[: self.n + 1], self.tcs[: self.n]


class Lanes:
    """One integrator (a SIMD batch or a scalar) seen by a pass.

    Attributes
    ----------
    ta
        The heyoka integrator (the calling thread's copy).
    members
        ``(B,)`` member index of each lane (padding lanes repeat the last member).
    n
        Number of real (unpadded) lanes.
    batch
        Lanes ``B`` (1 for a scalar integrator).
    state
        ``(nvars, B)`` view of the integrator state.
    status
        ``(B,)`` ``None`` while a lane is healthy, else its failure message.
    steps
        Integrator steps taken (a SIMD step counts once).
    t
        The common time all healthy lanes have reached.
    stop_word
        Status word of a lane stopped by a terminal event (``None``: such a stop is a failure).
    stop_time, stop_event
        ``(B,)`` time and event index of each lane's terminal-event stop (NaN, -1: none).

    Notes
    -----
    Times in the model's units (L/U0 for the rigid filament); docs/chaos_engine.md.

    Examples
    --------
    A pass that only looks at its lanes: three members in one batch of four lanes (the last
    lane pads), all at the time they were propagated to:

    >>> import chaosfil as cf
    >>> from chaosfil.engine import Engine
    >>> from chaosfil.rigid_model import rigid_model
    >>> class Seen:
    ...     def form(self, model, batch):
    ...         return model.plain(batch)
    ...     def advance(self, lanes):
    ...         lanes.until(0.5)
    ...         self.seen = (lanes.n, lanes.batch, lanes.t, lanes.state.shape)
    >>> flow = cf.CellularFlow(1.0)
    >>> z0 = cf.Scene(flow, ic=cf.RandomIC(3, seed=0)).initial_states()
    >>> seen = Seen()
    >>> _ = Engine(rigid_model(flow), flow.param_values, batch=4).run(z0, seen)
    >>> seen.seen
    (3, 4, 0.5, (3, 4))
    """

    def __init__(
        self,
        ta: Any,
        members: np.ndarray,
        n: int,
        z0: np.ndarray,
        pars: np.ndarray,
        angle: int | None,
        t0: float = 0.0,
        reducer: Any = None,
        stop_word: str | None = None,
        stop_pars: Any = None,
    ) -> None:
        self.ta, self.members, self.n = ta, members, n
        self.scalar = not hasattr(ta, "batch_size")
        self.batch = 1 if self.scalar else int(ta.batch_size)
        self.status: list[str | None] = [None] * self.batch
        self.stop_word = stop_word
        self._stop_pars = None if stop_pars is None else np.asarray(stop_pars, dtype=float)
        self.stop_time = np.full(self.batch, np.nan)
        self.stop_event = np.full(self.batch, -1, dtype=np.int64)
        self.steps = 0
        self.t = self._t0 = t0
        self._cb = None if angle is None else (reducer or _reducer())
        self.z0 = z0
        d = z0.shape[1]
        s = ta.state
        fp = s.dtype.type
        if self.scalar:
            ta.time = fp(t0)
        else:
            ta.set_time(t0)  # a scalar sets every lane
        st = s.reshape(s.shape[0], -1)
        st[:] = 0
        st[:d] = z0.T
        if angle is not None:
            st[angle] %= fp(2 * math.pi)
        if pars.size:
            if self.scalar:
                ta.pars[:] = pars[0].astype(fp)
            else:
                ta.pars[:] = pars.T
        self._initial: np.ndarray | None = None
        self._healthy = True
        self._time = None if self.scalar else ta.time  # a view: heyoka never reallocates it
        self._tape: _Tape | None = None

    @property
    def state(self) -> np.ndarray:
        s = self.ta.state
        return s.reshape(s.shape[0], -1)

    @property
    def alive(self) -> np.ndarray:
        """``(B,)`` True for lanes that have neither failed nor stopped."""
        return np.array([s is None for s in self.status])

    @property
    def failed(self) -> np.ndarray:
        """``(B,)`` True for lanes that failed (not those stopped by a terminal event)."""
        return ~self.alive & (self.stop_event < 0)

    def store(
        self, out: np.ndarray, j0: int, block: np.ndarray, keep_stopped: bool = False
    ) -> None:
        """Write the real lanes' ``block (T, nvars, B)`` into ``out[members, j0 : j0 + T]``
        (``out (N, T_all, nvars)``): NaN for a lane that failed and, unless ``keep_stopped``,
        for one stopped by a terminal event."""
        k = self.n
        rows = block[:, :, :k].transpose(2, 0, 1)
        if not self._healthy:
            rows = rows.copy()
            rows[self.failed[:k] if keep_stopped else ~self.alive[:k]] = np.nan
        out[self.members[:k], j0 : j0 + block.shape[0]] = rows

    def remember(self) -> None:
        """Keep the current full state as the parking state of failed lanes."""
        self._initial = self.state.copy()

    # -- propagation (the success rule is applied after each call)
    def until(self, t: float) -> None:
        """Propagate every lane to time ``t``."""
        if self.stop_word is not None and not self.scalar:
            self._through_stops(t)
            return
        res = self.ta.propagate_until(t, callback=self._cb)
        self._check(res, t)

    def until_dense(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Propagate every lane to time ``t`` keeping heyoka's continuous output.

        Returns
        -------
        times, tcs
            ``(S + 1, B)`` the boundaries of the call's ``S`` steps and ``(S, nvars, order + 1,
            B)`` the Taylor coefficients of every variable over each step, in powers of ``t -
            times[k]`` (a scalar integrator gives ``B = 1``). The steps are those of
            :meth:`until` to ``t``, bit for bit. Both may be views of buffers that the next
            call overwrites: copy what must outlive it.

        Notes
        -----
        A call expected to take fewer than :data:`RECORD_STEPS` steps (from the steps per
        time unit so far) records each step's Taylor coefficients in a step callback (heyoka's
        ``write_tc``, copied from views of the integrator's buffers); a longer one asks heyoka
        for its continuous output (``c_output``), whose fixed cost per call is larger and
        whose cost per step is smaller (measured by benchmarks/one_pass.py). Both give the
        same numbers, bit for bit.
        """
        if self.stop_word is not None:
            raise ValueError("until_dense does not take terminal events (the pass's stop_word)")
        ta = self.ta
        rate = self.steps / abs(self.t - self._t0) if self.t != self._t0 else _FIRST_RATE
        expected = rate * abs(t - self.t)
        if expected < RECORD_STEPS:
            if self._tape is None:
                self._tape = _Tape(ta, self.scalar)
            tape = self._tape
            tape.start(ta.time, int(expected) + 16)
            cbs = [tape] if self._cb is None else [self._cb, tape]
            res = ta.propagate_until(t, callback=cbs, write_tc=True)
            self._check(res, t)
            return tape.result()
        res = ta.propagate_until(t, callback=self._cb, c_output=True)
        c_out = res[4] if self.scalar else res[0]
        self._check(res, t)
        times, tcs = np.asarray(c_out.times), np.asarray(c_out.tcs)
        if self.scalar:
            return times.reshape(-1, 1), tcs.reshape(*tcs.shape[:3], 1)
        return times, tcs

    def step(self, dt: float) -> None:
        """Propagate every lane by ``dt``."""
        self.until(self.t + dt)

    def until_event(self, t: float) -> bool:
        """Scalar integrators with terminal events: propagate toward ``t``; True when a
        terminal event stopped the step (the state is at the event, ``self.t`` its time),
        False once ``t`` is reached (the success rule applies as for :meth:`until`)."""
        if not self.scalar:
            raise ValueError("until_event needs a scalar integrator (Engine(scalar=True))")
        res = self.ta.propagate_until(t, callback=self._cb)
        code = int(res[0])
        if -(2**32) < code < 0:  # heyoka reports terminal event i as outcome -(i + 1)
            self.steps += int(res[3])
            self.t = float(self.ta.time)
            return True
        self._check(res, t)
        return False

    def grid(self, times: np.ndarray) -> np.ndarray:
        """Propagate over ``times`` (``times[0]`` is the current time; ``(T,)``, or already
        ``(T, B)``); states at them, ``(T, nvars, B)``."""
        g = (
            times
            if (self.scalar or np.ndim(times) == 2)
            else np.repeat(np.asarray(times)[:, None], self.batch, axis=1)
        )
        if self.stop_word is not None and not self.scalar:
            return self._through_stops(float(np.ravel(times)[-1]), g)
        res = self.ta.propagate_grid(g, callback=self._cb)
        vals = res[-1]
        self._check(res, float(np.ravel(times)[-1]))
        return vals[:, :, None] if self.scalar else vals

    # -- terminal events in a SIMD batch
    def _through_stops(self, target: float, g: np.ndarray | None = None) -> np.ndarray | None:
        """Propagate a batch with terminal events to ``target``; states at the grid ``g``
        ``(T, B)`` (``g[0]`` the current times) when given, ``(T, nvars, B)``.

        heyoka stops the *whole* batch when a terminal event fires in one lane (the others at
        the end of their current step, outcome ``success``). So the call is repeated until
        every healthy lane reaches ``target``: lanes stopped by an event get :attr:`stop_word`,
        lanes that failed get their failure (both are parked on their initial state, a stopped
        one with the pass's ``stop_pars``; a parked lane that fires again only interrupts the
        batch once more), and the interrupted lanes go on from where they are: their steps,
        hence their bits, are those of an uninterrupted call. Samples come from
        ``propagate_grid`` up to the first stop and from the dense output (``c_output``) of the
        later calls, which gives bitwise the values of an uninterrupted ``propagate_grid`` (a
        ``propagate_grid`` restarted mid-chunk does not: its outputs differ in the last bits).
        A lane's samples after its stop are NaN. Once every lane of the batch has stopped or
        failed nothing is propagated any more. Cost: one dense-output call per stop (about
        1.5 ms, plus about 4 us per batch step to the end of the call; heyoka 7.13, 8 lanes).
        """
        ta = self.ta
        if all(s is not None for s in self.status):  # every lane stopped or failed: no work
            ta.set_time(np.full(self.batch, target))
            self.t = target
            if g is None:
                return None
            return np.full((g.shape[0], self.state.shape[0], self.batch), np.nan)
        out = None
        if g is not None:  # the first call on the grid (what an uninterrupted run is)
            res = ta.propagate_grid(g, callback=self._cb)
            t_now = np.ravel(ta.time).copy()
            out = np.where((g <= t_now[None])[:, None, :], res[-1], np.nan)
        else:
            res = ta.propagate_until(target, callback=self._cb)
            t_now = np.ravel(ta.time).copy()
        while self._settle(target, t_now):
            self.steps += max(int(r[3]) for r in ta.propagate_res)
            t_prev = t_now
            res = ta.propagate_until(target, callback=self._cb, c_output=g is not None)
            t_now = np.ravel(ta.time).copy()
            if g is not None:
                rows = (g > t_prev[None]) & (g <= t_now[None])
                hit = np.flatnonzero(rows.any(axis=1))
                if hit.size:
                    r0, r1 = int(hit[0]), int(hit[-1]) + 1
                    vals = np.asarray(res[0](g[r0:r1]))
                    out[r0:r1] = np.where(rows[r0:r1, None, :], vals, out[r0:r1])
        self._check(res, target)
        return out

    def _settle(self, target: float, t_now: np.ndarray) -> bool:
        """After one call of :meth:`_through_stops`: record lanes stopped by a terminal event
        and lanes that failed; True when healthy lanes were interrupted short of ``target``."""
        ta = self.ta
        finite = np.isfinite(self.state).all(axis=0)
        ok = _ok_outcomes()
        # an event in any lane (a parked one too) stops the whole batch
        fired = any(terminal_index(r[0]) >= 0 for r in ta.propagate_res)
        short = False
        for i, r in enumerate(ta.propagate_res):
            if self.status[i] is not None:
                continue
            o = r[0]
            k = terminal_index(o)
            if k >= 0 and finite[i]:
                self.status[i] = self.stop_word
                self.stop_time[i], self.stop_event[i] = t_now[i], k
                if self._initial is not None:
                    self.state[:, i] = self._initial[:, i]
                if self._stop_pars is not None:
                    ta.pars[ta.pars.shape[0] - self._stop_pars.size :, i] = self._stop_pars
                self._healthy = False
            elif o not in ok or not finite[i]:
                what = o if finite[i] or o not in ok else "non-finite state"
                self.status[i] = f"failed near t={t_now[i]:g}: {what}"
                if self._initial is not None:
                    self.state[:, i] = self._initial[:, i]
                self._healthy = False
            elif t_now[i] < target:
                short = True
        # without an event in this call a lane short of the target is a failure (_check)
        return fired and short

    def _check(self, res: Any, target: float) -> None:
        ta = self.ta
        if not self.scalar and self._healthy:
            # fast path: every lane reached the target with an accepted outcome
            pr = ta.propagate_res
            ok = _ok_outcomes()
            if all(r[0] in ok for r in pr) and (self._time == target).all():
                steps = [r[3] for r in pr]
                self.lane_steps = np.array(steps)
                self.steps += max(steps)
                self.t = target
                return
        if self.scalar:
            if (
                self._healthy
                and res[0] in _ok_outcomes()
                and ta.time == target
                and np.isfinite(self.state).all()
            ):  # fast path, as for a batch
                self.lane_steps = np.array([int(res[3])])
                self.steps += int(res[3])
                self.t = target
                return
            lanes = [(res[0], float(ta.time), int(res[3]))]
        else:
            tt = np.ravel(ta.time)
            lanes = [(r[0], float(tt[i]), int(r[3])) for i, r in enumerate(ta.propagate_res)]
        self.lane_steps = np.array([s for _, _, s in lanes])
        self.steps += int(self.lane_steps.max())
        finite = np.isfinite(self.state).all(axis=0)
        bad = []
        for i, (o, t, _) in enumerate(lanes):
            if self.status[i] is not None:
                continue
            k = terminal_index(o) if self.stop_word is not None else -1
            if k >= 0 and finite[i]:  # stopped by terminal event k: a result, not a failure
                self.status[i] = self.stop_word
                self.stop_time[i], self.stop_event[i] = t, k
            elif not lane_ok(o, t, target, bool(finite[i])):
                bad.append(i)
        self.t = target
        self._healthy = not bad and all(s is None for s in self.status)
        for i in bad:
            o, t, _ = lanes[i]
            what = o if finite[i] or o not in _ok_outcomes() else "non-finite state"
            self.status[i] = f"failed near t={t:g}: {what}"
        if bad or any(s is not None for s in self.status):
            self._park([i for i, s in enumerate(self.status) if s is not None], target)

    def _park(self, lanes: Sequence[int], target: float) -> None:
        """Put failed lanes back on their initial state at the common time."""
        st = self.state
        for i in lanes:
            if self._initial is not None:
                st[:, i] = self._initial[:, i]
            else:
                st[:, i] = np.nan_to_num(st[:, i], nan=0.0, posinf=0.0, neginf=0.0)
        if self.scalar:
            self.ta.time = target
        else:
            self.ta.set_time(np.full(self.batch, target))

    def member_status(self) -> list[str]:
        """Status words of the real lanes."""
        return [SUCCESS if s is None else s for s in self.status[: self.n]]


class Pass(Protocol):
    """What an analysis gives the engine (see the module docstring).

    Notes
    -----
    The hooks are described in the module docstring and docs/chaos_engine.md; times in L/U0 for the
    rigid model.

    Examples
    --------
    The hooks in the order the engine calls them, once per batch of lanes (a pass written out
    against a reference: :class:`Engine`):

    >>> import chaosfil as cf
    >>> from chaosfil.engine import Engine
    >>> from chaosfil.rigid_model import rigid_model
    >>> class Hooks:
    ...     def __init__(self):
    ...         self.calls = []
    ...     def form(self, model, batch):
    ...         return model.plain(batch)
    ...     def begin(self, lanes):
    ...         self.calls.append("begin")
    ...     def advance(self, lanes):
    ...         lanes.step(0.25)
    ...         lanes.step(0.25)
    ...         self.calls.append(f"advance to t = {lanes.t:g}")
    ...     def finish(self, lanes):
    ...         self.calls.append("finish")
    >>> flow = cf.CellularFlow(1.0)
    >>> z0 = cf.Scene(flow, ic=cf.RandomIC(3, seed=0)).initial_states()
    >>> hooks = Hooks()
    >>> _ = Engine(rigid_model(flow), flow.param_values).run(z0, hooks)
    >>> hooks.calls
    ['begin', 'advance to t = 0.5', 'finish']
    """

    def form(self, model: Any, batch: int | None) -> Any: ...

    def advance(self, lanes: Lanes) -> None: ...


def _thread_copy(key: tuple[Any, ...], template: Any) -> Any:
    """The calling thread's own copy of ``template`` (made once, reused by later calls)."""
    mine = _LOCAL.__dict__.setdefault("copies", {})
    ent = mine.get(key)
    if ent is None or ent[0] is not template:
        ent = (template, copy.deepcopy(template))
        mine[key] = ent
    return ent[1]


class Engine:
    """Propagate members of one model through a pass's plan.

    Parameters
    ----------
    model
        A :class:`~chaosfil.rigid_model.RigidModel` or an :class:`~chaosfil.ode_model.OdeModel`
        (a system's :meth:`~chaosfil.systems.System.model`).
    pars
        Flow parameters ``(npar,)`` (shared) or ``(N, npar)`` (per member).
    workers = 2
        Worker threads (>= 1).
    batch = None
        Lanes per SIMD batch (default :func:`default_batch`); ``1`` with ``scalar=True`` runs
        scalar integrators (any float type).
    angle = 2
        Index of the angle variable kept in ``[0, 2 pi)`` (``None``: none).

    Notes
    -----
    Times in L/U0 for the rigid model (a user ODE's own units otherwise). Integration is heyoka's
    Taylor method (Biscani & Izzo 2021, MNRAS 504, 2614); the design is docs/chaos_engine.md.

    Examples
    --------
    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.engine import Engine, TrajectoryPart, observe
    >>> from chaosfil.rigid_model import rigid_model
    >>> class ToTime:                       # a pass: integrate to t, keep the final states
    ...     def __init__(self, n, t):
    ...         self.out, self.t = np.full((n, 3), np.nan), t
    ...     def form(self, model, batch):
    ...         return model.plain(batch)
    ...     def advance(self, lanes):
    ...         lanes.until(self.t)
    ...     def finish(self, lanes):
    ...         self.out[lanes.members[: lanes.n]] = lanes.state[:3, : lanes.n].T
    >>> flow = cf.CellularFlow(1.0)
    >>> z0 = cf.Scene(flow, ic=cf.RandomIC(5, seed=0)).initial_states()
    >>> one = ToTime(5, 1.0)
    >>> status, steps = Engine(rigid_model(flow), flow.param_values).run(z0, one)
    >>> status.tolist()
    ['ok', 'ok', 'ok', 'ok', 'ok']
    >>> bool(np.isfinite(one.out).all()), steps > 0
    (True, True)
    >>> bool(((0 <= one.out[:, 2]) & (one.out[:, 2] < 2 * np.pi)).all())   # theta reduced
    True

    The same states as the sampled integration (theta compared modulo 2 pi; units L and rad):

    >>> samples = TrajectoryPart(np.array([0.0, 1.0]), 24 / np.pi, 5)
    >>> _ = observe(rigid_model(flow, tol=1e-15), flow.param_values, z0, [samples])
    >>> ref = samples.states[:, -1]
    >>> bool(np.abs(np.angle(np.exp(1j * (one.out - ref)))).max() < 1e-9)
    True
    """

    def __init__(
        self,
        model: Any,
        pars: Any,
        workers: int = 2,
        batch: int | None = None,
        scalar: bool = False,
        angle: int | None = 2,
    ) -> None:
        self.model = model
        self.pars = np.asarray(pars, dtype=float)
        self.workers = max(1, int(workers))
        self.scalar = scalar
        self.batch = 1 if scalar else (default_batch() if batch is None else int(batch))
        self.angle = angle

    def run(
        self,
        z0: np.ndarray,
        plan: Any,
        progress: bool = False,
        label: str = "",
        per_task: int | None = None,
        t0: float = 0.0,
    ) -> tuple[np.ndarray, int]:
        """Run the pass ``plan`` (a :class:`Pass`) over members ``z0 (N, d)``; returns
        ``(status (N,), steps)``."""

        z0 = np.asarray(z0)
        nmem = z0.shape[0]
        b = self.batch
        form_batch = None if self.scalar else b
        template = plan.form(self.model, form_batch)  # compile once, on this thread
        key = (id(self.model), id(template))
        stop_word = getattr(plan, "stop_word", None)
        stop_pars = getattr(plan, "stop_pars", None)
        reduced = getattr(plan, "reduced", ("theta",))
        extra = np.asarray(getattr(plan, "extra_pars", ()), dtype=float)
        pars = self.pars
        if pars.ndim == 1:
            pars = np.broadcast_to(pars, (nmem, pars.size))
        if extra.size:  # shared (n_extra,) or per member (N, n_extra)
            extra = np.broadcast_to(extra, (nmem, extra.shape[-1]))
            pars = np.concatenate([pars, extra], axis=1)
        starts = list(range(0, nmem, b))
        if per_task is None:
            per_task = max(1, min(16, len(starts) // (4 * self.workers)))
        tasks = [starts[i : i + per_task] for i in range(0, len(starts), per_task)]
        status = np.empty(nmem, dtype=object)
        begin, finish = getattr(plan, "begin", None), getattr(plan, "finish", None)

        def job(task: list[int]) -> int:
            ta = _thread_copy(key, template)
            red = None if self.angle is None else _reducer(reduced)
            steps = 0
            for s in task:
                idx = np.minimum(np.arange(s, s + b), nmem - 1)
                lanes = Lanes(
                    ta,
                    idx,
                    min(b, nmem - s),
                    z0[idx],
                    pars[idx],
                    self.angle,
                    t0,
                    red,
                    stop_word,
                    stop_pars,
                )
                if begin is not None:
                    begin(lanes)
                lanes.remember()
                plan.advance(lanes)
                if finish is not None:
                    finish(lanes)
                status[s : s + lanes.n] = lanes.member_status()
                steps += lanes.steps
            return steps

        total = 0
        with progress_bar(len(starts), label or "rigid filaments", progress) as bar:
            if self.workers == 1 or len(tasks) == 1:
                results: Any = map(job, tasks)
            else:
                results = _pool(self.workers).map(job, tasks)
            for task, steps in zip(tasks, results, strict=True):
                total += steps
                bar.update(len(task))
        return status.astype(str), total


# ------------------------------------------------------------------------ standard passes
def _unwrap_theta(start: np.ndarray, reduced: np.ndarray) -> np.ndarray:
    """Unwrapped theta ``(T, B)`` from its reduced values ``reduced (T, B)`` at points after
    the unwrapped ``start (B,)``, between which theta moves by less than ``pi`` (so each
    difference mapped into ``[-pi, pi)`` is the true one; radians)."""
    seq = np.concatenate([start[None], reduced], axis=0)
    d = (np.diff(seq, axis=0) + np.pi) % (2 * np.pi) - np.pi
    return start[None] + np.cumsum(d, axis=0)


def sample_grid_pass(
    times: np.ndarray, theta_rate: float, on_samples: Callable[..., None], fp_type: Any = float
) -> Any:
    """A pass that samples every lane at ``times`` with theta unwrapped.

    Internally the grid is refined so that theta moves by less than ``0.9 pi`` between points
    (``theta_rate`` bounds ``|thetadot|``), which makes unwrapping exact;
    ``on_samples(lanes, i0, i1, block)`` receives the states at ``times[i0+1 : i1+1]`` as
    ``block (i1 - i0, 3, B)`` (theta unwrapped).
    """
    return _SamplePass(times, theta_rate, on_samples, fp_type)


class _SamplePass:
    def __init__(
        self, times: np.ndarray, rate: float, on_samples: Callable[..., None], fp_type: Any
    ) -> None:
        self.times = np.asarray(times, dtype=fp_type)
        self.fp_type = fp_type
        dt_out = float(np.max(np.diff(times))) if times.size > 1 else 1.0
        # |thetadot| <= rate, so theta moves by < 0.9 pi between fine points: unwrapping the
        # reduced values (differences mapped into [-pi, pi)) is exact
        self.sub = max(1, math.ceil(dt_out * rate / (0.9 * math.pi)))
        chunk = max(1, 4096 // self.sub)
        frac = np.arange(1, self.sub + 1, dtype=fp_type) / self.sub
        self.chunks = []
        for i0 in range(0, self.times.size - 1, chunk):
            i1 = min(i0 + chunk, self.times.size - 1)
            # sub points in each sample interval (the intervals may differ), the last one the
            # sample time itself
            t = self.times[i0 : i1 + 1]
            fine = t[:-1, None] + (t[1:] - t[:-1])[:, None] * frac[None]
            fine[:, -1] = t[1:]
            self.chunks.append((i0, i1, np.concatenate([t[:1], fine.ravel()])))
        self.on_samples = on_samples
        self._grids: dict[tuple[int, int], np.ndarray] = {}  # fine grids repeated over lanes

    def form(self, model: Any, batch: int | None) -> Any:
        return model.plain(batch, self.fp_type, self.fp_type is not float)

    def advance(self, lanes: Lanes) -> None:
        theta_prev = lanes.z0[:, 2].astype(self.fp_type)  # the unreduced start anchors theta
        sel = slice(self.sub - 1, None, self.sub)
        for i0, i1, fine in self.chunks:
            if not lanes.scalar:
                key = (id(fine), lanes.batch)
                g = self._grids.get(key)
                if g is None:
                    g = self._grids[key] = np.repeat(fine[:, None], lanes.batch, axis=1)
                fine = g
            vals = lanes.grid(fine)
            th = _unwrap_theta(theta_prev, vals[1:, 2, :])
            theta_prev = th[-1]
            block = np.empty((i1 - i0, 3, lanes.batch), dtype=vals.dtype)
            block[:, :2] = vals[1:][sel, :2]
            block[:, 2] = th[sel]
            self.on_samples(lanes, i0, i1, block)


# ------------------------------------------------------------ observer parts, one pass
#: The compiled forms a part may ask for, each holding the one before it: the plain field, the
#: field with one tangent vector (``k = 1``), the variational system (``k`` vectors).
FORMS = ("plain", "tangent", "variational")


def span_ends(t0: float, t_end: float, span: float) -> list[float]:
    """The stops of a propagation from ``t0`` to ``t_end`` in calls of at most ``span``
    (every ``span`` after ``t0``, then ``t_end``; backward when ``t_end < t0``; time units of
    the model).

    Examples
    --------
    >>> from chaosfil.engine import span_ends
    >>> span_ends(0.0, 25.0, 10.0), span_ends(5.0, -5.0, 4.0), span_ends(1.0, 1.0, 4.0)
    ([10.0, 20.0, 25.0], [1.0, -3.0, -5.0], [])
    """
    dist = abs(t_end - t0)
    if dist == 0:
        return []
    sign = 1.0 if t_end > t0 else -1.0
    n = 1 if math.isinf(span) else max(1, math.ceil(dist / span - 1e-12))
    return [t0 + sign * min(k * span, dist) for k in range(1, n)] + [t_end]


@njit(cache=True, nogil=True)
def dense_values(
    times: np.ndarray, tcs: np.ndarray, grid: np.ndarray
) -> np.ndarray:  # pragma: no cover
    """Every variable at the times ``grid`` from a batch's continuous output.

    Parameters
    ----------
    times, tcs
        As :meth:`Lanes.until_dense` returns them: ``(S + 1, B)`` step boundaries (increasing,
        or decreasing for a backward integration) and ``(S, nvars, order + 1, B)`` Taylor
        coefficients in powers of ``t - times[k]``.
    grid
        ``(G, B)`` times of each lane, in the integration's direction, within
        ``[times[0], times[S]]`` (time units of the model).

    Returns
    -------
    ``(G, nvars, B)`` the values, each from the polynomial of the step that holds its time
    (a variable that the integrator reduces after every step, like theta, in that step's
    frame, as heyoka's ``propagate_grid`` gives it); NaN for a time outside the steps.

    Examples
    --------
    Two steps of one variable, ``1 + t`` on ``[0, 1]`` and ``2 - (t - 1)`` on ``[1, 3]``:

    >>> import numpy as np
    >>> from chaosfil.engine import dense_values
    >>> times = np.array([[0.0], [1.0], [3.0]])
    >>> tcs = np.array([[[[1.0], [1.0]]], [[[2.0], [-1.0]]]])      # (steps, nvars, order + 1, B)
    >>> dense_values(times, tcs, np.array([[0.5], [2.0], [4.0]]))[:, 0, 0].tolist()
    [1.5, 1.0, nan]
    """
    n_steps, nv, order, n_b = tcs.shape[0], tcs.shape[1], tcs.shape[2] - 1, tcs.shape[3]
    n_g = grid.shape[0]
    out = np.full((n_g, nv, n_b), np.nan)
    for b in range(n_b):
        if n_steps == 0:
            continue
        sign = 1.0 if times[n_steps, b] >= times[0, b] else -1.0
        k = 0
        for i in range(n_g):
            g = grid[i, b]
            while k < n_steps - 1 and sign * (g - times[k + 1, b]) > 0.0:
                k += 1
            h = g - times[k, b]
            if not (sign * h >= 0.0 and sign * (times[k + 1, b] - g) >= 0.0):
                continue
            for v in range(nv):
                acc = tcs[k, v, order, b]
                for j in range(order - 1, -1, -1):
                    acc = acc * h + tcs[k, v, j, b]
                out[i, v, b] = acc
    return out


@njit(cache=True, nogil=True)
def _from_cell(
    times: np.ndarray, tcs: np.ndarray, end: np.ndarray, offset: np.ndarray, cell: float
) -> None:  # pragma: no cover
    """Cell coordinates ``X = x / cell`` (which heyoka's angle reducer maps into ``[0, 2 pi)``
    after every step) to physical ``x, y`` in the steps' coefficients ``tcs (S, d, order + 1,
    B)`` (rows 0, 1), in place: a step's reduction is the multiple of ``2 pi`` between the
    end of the step before (``end (2, B)``, its own frame, on entry that of the last step
    before ``tcs``) and its start, an integer read exactly; ``x = cell X + offset`` with
    ``offset (2, B)`` growing by ``2 pi cell`` per turn. ``end`` and ``offset`` are updated
    for the next steps."""
    n_steps, order, n_b = tcs.shape[0], tcs.shape[2] - 1, tcs.shape[3]
    turn = 2.0 * math.pi
    for k in range(n_steps):  # in memory order (lanes innermost)
        for v in range(2):
            for b in range(n_b):
                offset[v, b] += turn * cell * np.rint((end[v, b] - tcs[k, v, 0, b]) / turn)
                h = times[k + 1, b] - times[k, b]
                acc = tcs[k, v, order, b]
                for j in range(order - 1, -1, -1):
                    acc = acc * h + tcs[k, v, j, b]
                end[v, b] = acc
            for j in range(order + 1):
                for b in range(n_b):
                    tcs[k, v, j, b] *= cell
            for b in range(n_b):
                tcs[k, v, 0, b] += offset[v, b]


@dataclass
class Call:
    """A stretch of the integration as the observing parts see it (on the worker thread, after
    the propagation calls it covers, before the pacing part changes the state again).

    With continuous output it covers one or several of the pacing part's calls (gathered up to
    :data:`GATHER_STEPS` steps, so that the parts' Python runs once per stretch, not per call),
    without it exactly one.

    Attributes
    ----------
    t0, t1
        Start and end time of the stretch.
    times
        ``(T,)`` the times of :attr:`values`, ``times[0] == t0`` (``None``: no values).
    values
        ``(T, d, B)`` the state variables at :attr:`times` (the reduced angle as the
        integrator keeps it).
    dense
        ``(times, tcs)`` the continuous output of the stretch, ``(S + 1, B)`` step boundaries
        and ``(S, d, order + 1, B)`` Taylor coefficients of the state variables, when a part
        asked for it, else ``None`` (views of buffers reused once ``on_call`` returns).
    shift
        ``(2, B)`` what to add to the first two variables (``x, y``) read in this stretch to
        undo the lattice reductions that the pacing part made since the start (zero with
        continuous output: the shifts are then already in :attr:`dense` and :attr:`values`).
    valid
        ``(B,)`` False for a lane that failed before or during the stretch (its values are not
        the integration's).

    Examples
    --------
    What an observing part receives (see :class:`ObserverPart`), e.g. a stretch without values:

    >>> import numpy as np
    >>> from chaosfil.engine import Call
    >>> call = Call(0.0, 1.0, None, None, None, np.zeros((2, 4)), np.ones(4, dtype=bool))
    >>> call.t1 - call.t0, call.shift.shape
    (1.0, (2, 4))
    """

    t0: float
    t1: float
    times: np.ndarray | None
    values: np.ndarray | None
    dense: tuple[np.ndarray, np.ndarray] | None
    shift: np.ndarray
    valid: np.ndarray


#: Steps of continuous output that :class:`PassLanes` gathers over the pacing part's calls
#: before showing them to the observing parts (about 2.3 kB per step of an 8-lane batch).
GATHER_STEPS = 2048


class ObserverPart(Protocol):
    """One observable computed on the engine's integration (docs/chaos_engine.md).

    Declarations (attributes): ``rank`` (index in :data:`FORMS` of the form it needs),
    ``end`` (the time the integration must reach for it), and optionally ``extra_pars``,
    ``reduced``, ``stop_word``, ``stop_pars`` (as for :class:`Pass`; read from the part of
    the highest rank), ``dense`` (True: every call keeps heyoka's continuous output),
    ``span`` (longest call it accepts), ``pace`` (priority of its :meth:`plan`), ``engine``
    (engine settings it asks for: ``batch``, ``scalar``, ``angle``, ``per_task``),
    ``cell_scale`` (a pacing part that runs ``x, y`` in cell coordinates ``x / cell_scale``,
    reduced into ``[0, 2 pi)`` by heyoka: the observing parts then read physical ``x, y``),
    ``dense_vars`` (how many leading variables of its form it reads in the continuous output,
    when more than the state's: e.g. an auxiliary variable appended to the state).

    Hooks (all optional but ``form``), called per batch on its worker thread: ``form(model,
    batch)``; ``begin(lanes)``; ``plan(lanes)`` (the propagation plan of the pacing part,
    which may change the state between calls); ``points(t0, t1)`` (times in ``(t0, t1]`` at
    which it needs the state during a stretch); ``on_call(lanes, call)`` (every stretch of
    the integration, a :class:`Call`); ``done(lanes)`` (True: it needs no more integration);
    ``finish(lanes)`` (read the batch's results into its own arrays).

    Notes
    -----
    Times in the model's units (L/U0 for the rigid filament).

    Examples
    --------
    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.engine import observe
    >>> from chaosfil.rigid_model import rigid_model
    >>> class Final:                        # a part: the state at the end of the pass
    ...     rank, end = 0, 1.0
    ...     def __init__(self, n):
    ...         self.out = np.full((n, 3), np.nan)
    ...     def form(self, model, batch):
    ...         return model.plain(batch)
    ...     def finish(self, lanes):
    ...         self.out[lanes.members[: lanes.n]] = lanes.state[:3, : lanes.n].T
    >>> flow = cf.CellularFlow(1.0)
    >>> z0 = cf.Scene(flow, ic=cf.RandomIC(3, seed=0)).initial_states()
    >>> part = Final(3)
    >>> status, steps = observe(rigid_model(flow), flow.param_values, z0, [part])
    >>> status.tolist(), bool(np.isfinite(part.out).all())
    (['ok', 'ok', 'ok'], True)
    """

    rank: int
    end: float

    def form(self, model: Any, batch: int | None) -> Any: ...


class PassLanes:
    """The :class:`Lanes` that the pacing part propagates: every call is run once, in the
    mode the observing parts need, and shown to each of them (:class:`Call`). With continuous
    output (a part asked for it) the calls are split at the parts' ``span``, the state
    variables' Taylor coefficients of their steps are gathered (the lattice shifts of ``x, y``
    folded into them) and shown to the parts every :data:`GATHER_STEPS` steps, when a lane
    fails, and at :meth:`flush`; without it each call is a grid holding the times the parts
    need, shown at once. Everything else is the wrapped :class:`Lanes`."""

    def __init__(
        self,
        lanes: Lanes,
        observers: Sequence[Any],
        dense: bool,
        span: float,
        cell: float | None = None,
    ) -> None:
        self._lanes, self._observers, self._dense, self._span = lanes, observers, dense, span
        self._last = lanes.z0[:, :2].T.astype(float).copy()  # the unreduced start
        self._shift = np.zeros((2, lanes.batch))
        # the variables gathered: the state's, or more for a part that reads an auxiliary one
        self._d = max([lanes.z0.shape[1]] + [getattr(o, "dense_vars", 0) for o in observers])
        self._cell = cell
        self._cell_end: np.ndarray | None = None  # x, y at the end of the last step, cell frame
        self._cell_offset = np.zeros((2, lanes.batch))  # physical = cell * X + offset
        self._n = 0  # gathered steps
        self._t0 = self._t1 = lanes.t
        self._times: np.ndarray | None = None
        self._tcs: np.ndarray | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._lanes, name)

    def until(self, t: float) -> None:
        """Propagate every lane to time ``t``."""
        if not self._observers:
            self._lanes.until(t)
            return
        self._call(np.array([self._lanes.t, t]), False)

    def step(self, dt: float) -> None:
        """Propagate every lane by ``dt``."""
        self.until(self._lanes.t + dt)

    def grid(self, times: np.ndarray) -> np.ndarray:
        """States at ``times`` (``times[0]`` the current time; ``(T,)``, or ``(T, B)`` the same
        in every lane), ``(T, nvars, B)``, as :meth:`Lanes.grid`."""
        if not self._observers:
            return self._lanes.grid(times)
        g = np.asarray(times, dtype=float)
        return self._call(g if g.ndim == 1 else g[:, 0])

    def _call(self, times: np.ndarray, values: bool = True) -> np.ndarray:
        """Propagate over ``times`` (``values``: return the states at them)."""
        lanes = self._lanes
        st = lanes.state
        self._shift += self._last - st[:2]  # what the pacing part moved since the last call
        sign = 1.0 if times[-1] >= times[0] else -1.0
        out = np.empty((times.size, st.shape[0], lanes.batch))
        out[0] = st
        r0 = 1
        span = self._span if self._dense else math.inf
        for te in span_ends(lanes.t, float(times[-1]), span):
            t0 = lanes.t
            r1 = r0 + int(np.count_nonzero(sign * (times[r0:] - te) <= 0.0))
            if self._dense:
                valid = ~lanes.failed if not lanes._healthy else None
                dt, dc = lanes.until_dense(te)
                if values and r1 > r0:
                    g = np.repeat(times[r0:r1, None], lanes.batch, axis=1)
                    out[r0:r1] = dense_values(dt, dc, g)
                self._gather(dt, dc, t0, valid)
            else:
                wanted = [times[r0:r1]] + [
                    o.points(t0, te) for o in self._observers if hasattr(o, "points")
                ]
                pts = np.unique(np.concatenate([[t0, te], *wanted]))
                if sign < 0:
                    pts = pts[::-1]
                vals = lanes.grid(pts)
                call = Call(t0, te, pts, vals, None, self._shift.copy(), ~lanes.failed)
                self._show(call)
                out[r0:r1] = vals[np.searchsorted(sign * pts, sign * times[r0:r1])]
            r0 = r1
        self._last = st[:2].copy()
        return out

    def _gather(
        self, times: np.ndarray, tcs: np.ndarray, t0: float, valid: np.ndarray | None
    ) -> None:
        """Add a call's steps (from ``t0``; ``valid``: the lanes healthy before it, ``None``:
        all) to the gathered ones, showing these first if a lane failed in the call."""
        s, d = tcs.shape[0], self._d
        if valid is None and not self._lanes._healthy:
            valid = np.ones(self._lanes.batch, dtype=bool)
        if s and valid is not None and not np.array_equal(valid, ~self._lanes.failed):
            # what came before the failure, with the lanes valid and the state as they were
            self.flush(valid, tcs[0, :, 0])
        n = self._n
        if self._times is None or n + s > self._tcs.shape[0]:  # type: ignore[union-attr]
            cap = max(GATHER_STEPS, n + s) + 64
            tb = np.empty((cap + 1, times.shape[1]), dtype=times.dtype)
            cb = np.empty((cap, d, *tcs.shape[2:]), dtype=tcs.dtype)
            if self._times is not None:
                tb[: n + 1], cb[:n] = self._times[: n + 1], self._tcs[:n]  # type: ignore[index]
            self._times, self._tcs = tb, cb
        if n == 0:
            self._times[0], self._t0 = times[0], t0
        self._times[n + 1 : n + s + 1] = times[1:]
        block = self._tcs[n : n + s]  # type: ignore[index]
        block[:] = tcs[:, :d]
        if self._cell is None:
            block[:, :2, 0] += self._shift[None]  # the pacing part's lattice reductions undone
        self._n, self._t1 = n + s, self._lanes.t
        if self._n >= GATHER_STEPS:
            self.flush()

    def _from_cell(self, times: np.ndarray, tcs: np.ndarray) -> None:
        """Cell coordinates to physical ``x, y`` in the gathered steps (:func:`_from_cell`)."""
        if self._cell_end is None:  # the first step starts at the start (X0, Y0)
            self._cell_end = tcs[0, :2, 0].copy()
            self._cell_offset = self._lanes.z0[:, :2].T - self._cell * self._cell_end
        _from_cell(times, tcs, self._cell_end, self._cell_offset, self._cell)

    def flush(self, valid: np.ndarray | None = None, state: np.ndarray | None = None) -> None:
        """Show the gathered steps to the observing parts (``valid``: the lanes healthy over
        them, ``state`` the full state at their end; default both now)."""
        n = self._n
        if n == 0:
            return
        lanes = self._lanes
        times, tcs = self._times[: n + 1], self._tcs[:n]  # type: ignore[index]
        t0, t1 = self._t0, self._t1
        if self._cell is not None:
            self._from_cell(times, tcs)
        wanted = [o.points(t0, t1) for o in self._observers if hasattr(o, "points")]
        pts = np.unique(np.concatenate([[t0, t1], *wanted]))
        if t1 < t0:
            pts = pts[::-1]
        vals = dense_values(times, tcs, np.repeat(pts[:, None], lanes.batch, axis=1))
        ok = ~lanes.failed if valid is None else valid
        seen = lanes if state is None else _HeldLanes(lanes, state)
        self._show(Call(t0, t1, pts, vals, (times, tcs), np.zeros((2, lanes.batch)), ok), seen)
        self._n = 0

    def _show(self, call: Call, lanes: Any = None) -> None:
        for o in self._observers:
            if hasattr(o, "on_call"):
                o.on_call(self._lanes if lanes is None else lanes, call)


class _HeldLanes:
    """:class:`Lanes` as they were at the end of a stretch shown late: ``state`` then."""

    def __init__(self, lanes: Lanes, state: np.ndarray) -> None:
        self._lanes, self.state = lanes, state

    def __getattr__(self, name: str) -> Any:
        return getattr(self._lanes, name)


class ObserverPass:
    """The engine's pass of a list of observer parts: one integration for all of them.

    The form is that of the part of the highest ``rank`` (its ``extra_pars``, ``reduced``,
    ``stop_word``, ``stop_pars`` too); the part with the highest ``pace`` among those with a
    ``plan`` paces the propagation, the others observe every call (:class:`PassLanes`); after
    its plan (or without one, in calls of the parts' shortest ``span``, stopping early once
    every part is ``done``) the pass goes on to the farthest ``end`` of the parts.

    Parameters
    ----------
    parts
        The :class:`ObserverPart` objects (at least one).

    Raises
    ------
    ValueError
        For no parts, or two parts that each ask for a form above the plain one (each
        writes its own tangent vectors, which two parts cannot share).

    Notes
    -----
    Times in the model's units; the design is docs/chaos_engine.md.

    Examples
    --------
    Samples beside a section: the samples pace the pass, the section observes its calls on
    heyoka's continuous output; both reach ``t_end``:

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.chaos.poincare import section_part
    >>> from chaosfil.engine import ObserverPass, TrajectoryPart
    >>> scene = cf.Scene(cf.CellularFlow(1.0), ic=cf.RandomIC(2, seed=0), t_end=10.0)
    >>> samples = TrajectoryPart(np.linspace(0.0, 10.0, 11), 24 / np.pi, 2)
    >>> one = ObserverPass([samples, section_part(scene)])
    >>> one.pacer is samples, one.dense, one.end
    (True, True, 10.0)
    """

    def __init__(self, parts: Sequence[Any]) -> None:
        if not parts:
            raise ValueError("an observer pass needs at least one part, got none")
        self.parts = list(parts)
        top = max(p.rank for p in self.parts)
        owners = [p for p in self.parts if p.rank == top]
        stops = [p for p in self.parts if getattr(p, "stop_word", None) is not None]
        # a part above the plain form writes its own tangent vectors: it cannot share them
        tangents = [FORMS[p.rank] for p in self.parts if p.rank > 0]
        if len(tangents) > 1:
            raise ValueError(
                f"one pass carries one tangent or variational system; got {len(tangents)} parts "
                f"asking for one ({', '.join(tangents)})"
            )
        if len(stops) > 1 or (stops and stops[0].rank < top):
            raise ValueError(
                "one pass carries one set of terminal events, on the plain field; got "
                f"{len(stops)} parts with terminal events beside a {FORMS[top]} system"
            )
        self.owner = stops[0] if stops else owners[0]  # the events' form holds the plain one
        pacers = [p for p in self.parts if hasattr(p, "plan")]
        self.pacer = max(pacers, key=lambda p: p.pace) if pacers else None
        # the parts that read the integration on the way (an exit part only sets the form)
        self.observers = [
            p
            for p in self.parts
            if p is not self.pacer and (hasattr(p, "on_call") or hasattr(p, "points"))
        ]
        # a pacing part in cell coordinates (x, y reduced by heyoka after every step) is
        # observed on its continuous output, where the reductions are read exactly
        self.cell = getattr(self.pacer, "cell_scale", None) if self.observers else None
        self.dense = self.cell is not None or any(
            getattr(p, "dense", False) for p in self.observers
        )
        self.span = min([getattr(p, "span", math.inf) for p in self.parts] + [math.inf])
        ends = [float(p.end) for p in self.parts]
        self.end = max(ends, key=abs)
        self.extra_pars = getattr(self.owner, "extra_pars", ())
        self.reduced = getattr(self.owner, "reduced", ("theta",))
        self.stop_word = getattr(self.owner, "stop_word", None)
        self.stop_pars = getattr(self.owner, "stop_pars", None)

    def form(self, model: Any, batch: int | None) -> Any:
        return self.owner.form(model, batch)

    def engine_options(self) -> dict[str, Any]:
        """The engine settings the parts ask for (the form owner's over the others')."""
        opts: dict[str, Any] = {}
        for p in sorted(self.parts, key=lambda p: p.rank):
            opts.update(getattr(p, "engine", {}))
        return opts

    def begin(self, lanes: Lanes) -> None:
        for p in self.parts:
            if hasattr(p, "begin"):
                p.begin(lanes)

    def advance(self, lanes: Lanes) -> None:
        pl = PassLanes(lanes, self.observers, self.dense, self.span, self.cell)
        if self.pacer is not None:
            self.pacer.plan(pl)
            pl.flush()
        sign = 1.0 if self.end >= lanes.t else -1.0
        done = [getattr(p, "done", None) for p in self.parts]
        for te in span_ends(lanes.t, self.end, self.span):
            if sign * (te - lanes.t) <= 0:
                continue
            pl.until(te)
            pl.flush()
            if all(d is not None and d(lanes) for d in done):
                break
        pl.flush()

    def finish(self, lanes: Lanes) -> None:
        for p in self.parts:
            if hasattr(p, "finish"):
                p.finish(lanes)


def observe(
    model: Any,
    pars: Any,
    z0: np.ndarray,
    parts: Sequence[Any],
    *,
    workers: int = 2,
    progress: bool = False,
    label: str = "",
) -> tuple[np.ndarray, int]:
    """Run ``parts`` on one integration of ``z0 (N, d)``: one :meth:`Engine.run` of their
    :class:`ObserverPass`; returns ``(status (N,), steps)``, each part's results in its own
    arrays.

    Parameters
    ----------
    model, pars, workers
        As for :class:`Engine` (its ``batch``, ``scalar`` and ``angle`` as the parts ask,
        :meth:`ObserverPass.engine_options`).
    z0
        Initial states ``(N, d)``.
    parts
        :class:`ObserverPart` objects.
    progress, label
        A progress bar over batches and its label.

    Notes
    -----
    Times in the model's units (L/U0 for the rigid filament); docs/chaos_engine.md.

    Examples
    --------
    The samples and the section of two filaments from one integration:

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.chaos.poincare import section_part
    >>> from chaosfil.engine import TrajectoryPart, observe
    >>> scene = cf.Scene(cf.CellularFlow(1.0), ic=cf.RandomIC(2, seed=0), t_end=10.0)
    >>> samples = TrajectoryPart(np.linspace(0.0, 10.0, 11), 24 / np.pi, 2)
    >>> section = section_part(scene)
    >>> status, steps = observe(section.model, scene.system.param_values,
    ...                         scene.initial_states(), [samples, section])
    >>> status.tolist(), samples.states.shape, section.dataset(status, steps).sizes["crossing"] > 0
    (['ok', 'ok'], (2, 11, 3), True)
    """
    drv = ObserverPass(parts)
    opts = drv.engine_options()
    per_task = opts.pop("per_task", None)
    eng = Engine(model, pars, workers=workers, **opts)
    return eng.run(z0, drv, progress=progress, label=label, per_task=per_task)


class TrajectoryPart:
    """Samples ``(x, y, theta)`` of every member at ``times`` (theta unwrapped, ``x, y`` with
    the pacing part's lattice reductions undone): ``states (N, T, 3)``, NaN for a failed
    member, ``steps (N,)`` of each member's batch.

    Alone it paces the pass with the plan of :func:`sample_grid_pass` (the fine grid on
    which theta moves by less than ``0.9 pi`` between points); beside a pacing part it adds to
    each call the sample times and a fine grid of the same spacing. A member stopped by a
    terminal event (:class:`ExitPart` beside it) keeps its samples up to its stop, NaN after.

    Parameters
    ----------
    times
        ``(T,)`` sample times, ``times[0]`` the start (time units of the model).
    theta_rate
        A bound on ``|thetadot|`` (rad per time unit).
    n
        Number of members.
    fp_type = float
        The integrator's floating-point type; another than float64 (e.g.
        ``numpy.longdouble`` for references) runs scalar integrators.

    Notes
    -----
    Times in L/U0, positions in L, theta in rad; docs/chaos_engine.md.

    Examples
    --------
    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.engine import TrajectoryPart, observe
    >>> from chaosfil.rigid_model import rigid_model
    >>> flow = cf.CellularFlow(1.0)
    >>> part = TrajectoryPart(np.array([0.0, 0.5, 1.0]), 24 / np.pi, 1)
    >>> status, _ = observe(rigid_model(flow), flow.param_values, np.array([[0.1, 0.2, 0.3]]),
    ...                     [part])
    >>> part.states.shape, part.states[0, 0].tolist()
    ((1, 3, 3), [0.1, 0.2, 0.3])
    """

    rank = 0
    pace = 1

    def __init__(
        self,
        times: np.ndarray,
        theta_rate: float,
        n: int,
        fp_type: Any = float,
    ) -> None:
        self.times = np.asarray(times, dtype=float)
        self.fp_type = fp_type
        if fp_type is not float:
            self.engine = {"scalar": True}
        self.end = float(self.times[-1])
        self.rate = theta_rate
        self.spacing = 0.9 * math.pi / max(theta_rate, 1e-300)
        self.states = np.full((n, self.times.size, 3), np.nan)
        self.steps = np.zeros(n, dtype=np.int64)
        self._per: dict[int, list[Any]] = {}  # per integrator: next sample, theta, lanes

    def form(self, model: Any, batch: int | None) -> Any:
        return model.plain(batch, self.fp_type, self.fp_type is not float)

    def plan(self, lanes: Any) -> None:
        sampler = sample_grid_pass(self.times, self.rate, self._on_samples, self.fp_type)
        sampler.advance(lanes)

    def _on_samples(self, lanes: Any, i0: int, i1: int, block: np.ndarray) -> None:
        lanes.store(self.states, i0 + 1, block, keep_stopped=True)

    def begin(self, lanes: Lanes) -> None:
        self.states[lanes.members[: lanes.n], 0] = lanes.z0[: lanes.n, :3]
        self._per[id(lanes.ta)] = [1, lanes.z0[:, 2].astype(float).copy()]

    def points(self, t0: float, t1: float) -> np.ndarray:
        nfine = max(1, math.ceil(abs(t1 - t0) / self.spacing))
        i0, i1 = np.searchsorted(self.times, [t0, t1], side="right")
        return np.concatenate([np.linspace(t0, t1, nfine + 1), self.times[i0:i1]])

    def on_call(self, lanes: Lanes, call: Call) -> None:
        per = self._per[id(lanes.ta)]
        nxt, theta = per
        assert call.times is not None and call.values is not None
        th = _unwrap_theta(theta, call.values[1:, 2, :])
        per[1] = th[-1]
        j1 = int(np.searchsorted(self.times, call.t1, side="right"))
        samples = self.times[nxt:j1]
        if samples.size:
            k = np.searchsorted(call.times, samples)
            n = lanes.n
            block = np.empty((n, samples.size, 3))
            block[..., :2] = (call.values[k, :2, :n] + call.shift[None, :, :n]).transpose(2, 0, 1)
            block[..., 2] = th[k - 1, :n].T
            block[~call.valid[:n]] = np.nan
            self.states[lanes.members[:n], nxt:j1] = block
            per[0] = j1

    def finish(self, lanes: Lanes) -> None:
        del self._per[id(lanes.ta)]
        rows = lanes.members[: lanes.n]
        self.steps[rows] = lanes.steps
        stop = lanes.stop_time[: lanes.n]
        if np.isfinite(stop).any():  # members stopped by a terminal event: NaN after the stop
            late = self.times[None, :] > stop[:, None]
            self.states[rows] = np.where(late[..., None], np.nan, self.states[rows])


class ExitPart:
    """The exits of a bounded domain (:class:`chaosfil.domain.BoundedArray`): its form carries
    the terminal exit events (:func:`chaosfil.domain.exit_events`, the plain field's steps bit
    for bit), so a member whose centre of mass leaves the block ``edges`` stops there with
    the status ``"exited"`` (:data:`chaosfil.domain.EXITED`; the rest of its batch goes on);
    ``exit_time (N,)`` (NaN: did not exit) and ``exit_side (N,)`` (index into
    :data:`chaosfil.domain.SIDES`, -1: none) say when and where.

    Parameters
    ----------
    edges
        ``(x_lo, x_hi, y_lo, y_hi)`` (units L; :meth:`chaosfil.domain.BoundedArray.edges`).
    n
        Number of members.
    t_end
        The end of the integration (units L/U0).

    Notes
    -----
    Times in L/U0, positions in L; docs/scenes.md (bounded arrays), docs/chaos_engine.md.

    Examples
    --------
    A filament started near the right edge of a one-vortex block leaves it:

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.engine import ExitPart, TrajectoryPart, observe
    >>> from chaosfil.rigid_model import rigid_model
    >>> flow = cf.CellularFlow(1.0)
    >>> exits = ExitPart((-0.5, 0.5, -0.5, 0.5), 1, 10.0)
    >>> samples = TrajectoryPart(np.linspace(0.0, 10.0, 11), 24 / np.pi, 1)
    >>> status, _ = observe(rigid_model(flow), flow.param_values, np.array([[0.45, 0.0, 0.3]]),
    ...                     [samples, exits])
    >>> status.tolist(), bool(exits.exit_time[0] < 10.0), int(exits.exit_side[0]) >= 0
    (['exited'], True, True)
    """

    rank = 0
    stop_word = EXITED
    stop_pars = PARKED_EVENT_PARS

    def __init__(self, edges: Any, n: int, t_end: float) -> None:
        self.edges, self.end = edges, float(t_end)
        self.extra_pars = event_pars(edges)
        self.exit_time = np.full(n, np.nan)
        self.exit_side = np.full(n, -1, dtype=np.int64)

    def form(self, model: Any, batch: int | None) -> Any:
        return model.terminal("exit", exit_events, N_EVENT_PARS, batch)

    def finish(self, lanes: Lanes) -> None:
        rows = lanes.members[: lanes.n]
        self.exit_time[rows] = lanes.stop_time[: lanes.n]
        self.exit_side[rows] = lanes.stop_event[: lanes.n]
