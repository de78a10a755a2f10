"""The flow and its tangent map between crossings of the section ``theta = angle (mod pi)``.

One scalar heyoka integrator per (flow structure, method, nodes, tolerance, angle) carries the
rigid field (:func:`chaosfil.rigid.rigid_field`, built for that tolerance), the integral of
``div F`` as a fourth variable, the first-order variational equations with respect to
``(x, y, theta)`` (compact mode: they are large), and a terminal event at the section. It is the
only place in :mod:`chaosfil.orbits` that drives an integrator.
"""

from __future__ import annotations

import copy
import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from chaosfil.flows import StreamFunction
from chaosfil.rigid import rigid_field

_TEMPLATES: dict[tuple[Any, ...], Any] = {}
#: Crossings closer than this to the start (L/U0) are the start itself, seen again.
_START_GAP = 1e-9
_LOCK = threading.Lock()


@dataclass
class Segment:
    """The state ``Z`` (3,), time ``t`` (L/U0), tangent map ``M = dZ(t)/dZ(0)`` (3, 3) and
    ``div_integral = int_0^t div F`` at the end of an integration."""

    t: float
    Z: np.ndarray
    M: np.ndarray
    div_integral: float


class SectionFlow:
    """Integrate from a state to the k-th next crossing of the section, or to a time.

    Parameters
    ----------
    flow
        The stream function; its parameters are used as they are now.
    tol
        heyoka tolerance (the field is built for it).
    method
        ``"auto"``, ``"quadrature"`` or ``"closed"`` (as :class:`~chaosfil.scene.Rigid`).
    angle
        Section angle (rad); the section is ``theta = angle + n pi``.
    variational
        Carry the tangent map (``False`` for scans that only need positions: then ``M`` is
        NaN and ``div_integral`` is still integrated).
    """

    def __init__(self, flow: StreamFunction, tol: float, method: str = "auto",
                 angle: float = math.pi / 4, variational: bool = True) -> None:
        self.flow, self.tol, self.angle = flow, float(tol), float(angle)
        self.variational = bool(variational)
        vars_, exprs, info = rigid_field(flow, method, None, tol=self.tol)
        self.method, self.n_nodes = info["method"], info["n_nodes"]
        key = (flow.structure_key, self.method, self.n_nodes, self.tol, self.angle,
               self.variational)
        with _LOCK:
            if key not in _TEMPLATES:
                _TEMPLATES[key] = _build(vars_, exprs, self.tol, self.angle,
                                         len(flow.param_names), self.variational)
            self._ta = copy.deepcopy(_TEMPLATES[key])
        self._ta.pars[:] = flow.param_values

    def _reset(self, z0: np.ndarray) -> None:
        ta = self._ta
        ta.time = 0.0
        ta.state[:4] = [z0[0], z0[1], z0[2], 0.0]
        if self.variational:
            ta.state[4:] = np.concatenate([np.eye(3), np.zeros((1, 3))]).ravel()
        ta.reset_cooldowns()

    def _segment(self) -> Segment:
        st = self._ta.state
        M = st[4:].reshape(4, 3)[:3].copy() if self.variational else np.full((3, 3), np.nan)
        return Segment(float(self._ta.time), st[:3].copy(), M, float(st[3]))

    def crossings(self, z0: Any, k: int, max_time: float) -> list[Segment]:
        """The first ``k`` crossings of the section after ``t = 0`` from ``z0`` (a start on the
        section is not counted as a crossing); fewer if ``max_time`` comes first."""
        self._reset(np.asarray(z0, dtype=float))
        out: list[Segment] = []
        while len(out) < k:
            if not _event(self._ta.propagate_until(max_time)[0], self._ta.time):
                break
            if self._ta.time > _START_GAP:
                out.append(self._segment())
        return out

    def until(self, z0: Any, t: float) -> Segment:
        """The state and tangent map at time ``t`` from ``z0`` (crossings do not stop it)."""
        self._reset(np.asarray(z0, dtype=float))
        while _event(self._ta.propagate_until(t)[0], self._ta.time):
            pass
        return self._segment()

    def rhs(self, Z: np.ndarray) -> np.ndarray:
        """The field ``F(Z)`` of this model (same method and nodes)."""
        from chaosfil.rigid import rigid_rhs

        return rigid_rhs(self.flow, Z, method=self.method,
                         n_nodes=self.n_nodes or None, tol=self.tol)

    def section_jacobian(self, seg: Segment) -> np.ndarray:
        """``dP/dZ0`` of the map to this crossing, with the crossing-time correction
        ``(I - F e_theta^T / F_theta) M`` (the section is a level set of theta), 3x3."""
        F = self.rhs(seg.Z)
        if abs(F[2]) < 1e-14:
            raise RuntimeError("the orbit grazes the section (thetadot = 0 at a crossing)")
        proj = np.eye(3) - np.outer(F, [0.0, 0.0, 1.0]) / F[2]
        return proj @ seg.M


def _event(outcome: Any, t: float) -> bool:
    """True if a terminal event stopped the step; False at the time limit; raises otherwise.

    heyoka reports terminal event ``i`` as outcome ``-(i + 1)`` and its own outcomes as values
    below ``-2**32``."""
    import heyoka as hy

    code = int(outcome)
    if -(2**32) < code < 0:
        return True
    if outcome == hy.taylor_outcome.time_limit:
        return False
    raise RuntimeError(f"integration failed ({outcome}) at t = {t:g}")


def _build(vars_: list[Any], exprs: list[Any], tol: float, angle: float, npar: int,
           variational: bool) -> Any:
    import heyoka as hy

    d = hy.make_vars("div_integral")
    div = sum(hy.diff(e, v) for e, v in zip(exprs, vars_, strict=True))
    sys = [*zip(vars_, exprs, strict=True), (d, div)]
    event = hy.t_event(hy.sin(vars_[2] - angle))
    if variational:
        return hy.taylor_adaptive(hy.var_ode_sys(sys, list(vars_), order=1), np.zeros(4),
                                  tol=tol, pars=np.ones(npar), compact_mode=True,
                                  t_events=[event])
    return hy.taylor_adaptive(sys, np.zeros(4), tol=tol, pars=np.ones(npar), t_events=[event])
