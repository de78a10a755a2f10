"""The rigid-filament model as one object: field definition, forms and the one cache.

A :class:`RigidModel` is built once per (flow structure, method, node count, tolerance) by
:func:`rigid_model` and owns the field of Hu et al. (2022), Eqs. 3–4,

    xdot = dH/dy,   ydot = -dH/dx,   thetadot = 12 H - 6 (Phi(r(1/2)) + Phi(r(-1/2))),

``H = int_{-1/2}^{1/2} Phi(r_c + s p) ds``, ``p = (cos theta, sin theta)``. The field is
written **once**, in :func:`_closed_field` and :func:`_quadrature_field`, over a small table of
operations (``cos``, ``sin``, ``sinc``, constants, ``Phi``); instantiating that table with
heyoka gives the integrators, with sympy the symbolic form used by the reversibility checks
(:meth:`RigidModel.sympy_field`), so the two cannot drift apart.

Closed form (any stream function that is a finite sum of Fourier modes): with
``Phi = sum_j c_j exp(i q_j . r)`` the rod integral of each mode is
``exp(i q_j . r_c) sinc(q_j . p / 2)`` and the two ends sum to
``2 exp(i q_j . r_c) cos(q_j . p / 2)``. Modes come in conjugate pairs ``(c, q), (c*, -q)``
(``Phi`` is real); a pair contributes ``(C_r cos u - C_i sin u) sinc(w)`` to ``H`` with
``u = q . r_c``, ``w = q . p / 2``, ``C = 2 c``. The amplitudes and wave vectors stay symbolic
in the flow's parameters (``hy.par[i]`` in :attr:`StreamFunction.param_names` order), so one
compiled integrator serves a whole parameter sweep; for the base cellular flow this is exactly
``H = [cos k(x-y) sinc(k(c-s)/2) - cos k(x+y) sinc(k(c+s)/2)] / (2k)``.

``sinc`` is written with a Taylor branch near its removable singularity (:func:`_safe_sinc`)
whose width depends on the tolerance: every form of one model is built with the model's
``tol`` and so picks the same branch.

Forms, each compiled on first use and kept in the model (the one cache is
:data:`_MODELS`, keyed by flow structure, method, nodes and tolerance):

* :meth:`RigidModel.plain` — scalar or SIMD-batch integrator (optionally another float type);
* :meth:`RigidModel.terminal` — integrator with terminal events (the exit of a bounded domain);
* :meth:`RigidModel.variational` — batch/scalar variational system (Lyapunov, round trips);
* :meth:`RigidModel.linear_tangent` — ``[Z, v]`` with the closed-form tangent map of
  :meth:`RigidModel.tangent_field` (Lyapunov ``k = 1``);
* :meth:`RigidModel.cfunc` — the compiled field (:func:`chaosfil.rigid.rigid_rhs`);
* :meth:`RigidModel.sympy_field` — the same definition in sympy.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, ClassVar

import numpy as np
import sympy as sp

from chaosfil.flows import CellularFlow, StreamFunction, X, Y, fourier_modes, to_heyoka
from chaosfil.quadrature import gauss_legendre, node_count

__all__ = [
    "RigidModel",
    "rigid_model",
    "closed_form_available",
    "resolve_method",
    "nodes_for",
    "THETA",
    "METHODS",
    "compile_system",
    "variational_system",
    "normalised_tangent_system",
]

#: The accepted ``method`` words.
METHODS = ("auto", "quadrature", "closed")

#: The sympy symbol of the orientation in :meth:`RigidModel.sympy_field`.
THETA = sp.Symbol("theta", real=True)

#: Smallest quadrature tolerance the node rule is asked for (the field is then exact to rounding).
_FIELD_TOL_FLOOR = 1e-20

#: Taylor branch of sinc: (tolerance threshold, z^2 bound, polynomial degree d in z^2, whether
#: sinc' near 0 is the derivative of that polynomial, formed from its Horner partial sums) for
#: integrator tolerances >= 1e-8 and below (:func:`_safe_sinc`, :func:`_safe_sinc_pair`).
#: Truncation at the branch edge, sinc: (1e-2)^4/9! = 3e-14 and 1/25! = 6e-26; sinc':
#: 8 (0.1)^7/9! = 2.2e-12 (the derivative's tail 2 (d+1) z^(2d+1)/(2d+3)!; 2.2e-4 of the
#: tolerance at 1e-8) and, with one more term of its own, 26/27! = 2.4e-27.
_SINC_BRANCHES = ((1e-8, 1e-2, 3, True), (0.0, 1.0, 11, False))


# ------------------------------------------------------------------------- mode analysis
@dataclass(frozen=True)
class _Pair:
    """One conjugate pair of Fourier modes of Phi: ``C_r cos(a x + b y) - C_i sin(a x + b y)``
    (sympy expressions in the flow's parameter symbols)."""

    cr: sp.Expr
    ci: sp.Expr
    a: sp.Expr
    b: sp.Expr


@functools.lru_cache(maxsize=64)
def _pairs_for(structure_key: str, expr: sp.Expr) -> tuple[tuple[_Pair, ...], sp.Expr] | None:
    """Conjugate mode pairs and the constant mode of ``expr``, or None (no closed form)."""
    try:
        modes = fourier_modes(expr)
    except (ValueError, TypeError, AttributeError, NotImplementedError):
        return None
    const, pairs, used = sp.Integer(0), [], set()
    index = {(sp.expand(a), sp.expand(b)): i for i, (_, a, b) in enumerate(modes)}
    for i, (c, a, b) in enumerate(modes):
        if i in used:
            continue
        if a == 0 and b == 0:
            const += c
            used.add(i)
            continue
        j = index.get((sp.expand(-a), sp.expand(-b)))
        if j is None or j in used or j == i:
            return None  # not real-valued as written
        used.update((i, j))
        if sp.simplify(sp.expand_complex(modes[j][0] - sp.conjugate(c))) != 0:
            return None
        big = sp.expand_complex(2 * c)
        pairs.append(_Pair(sp.simplify(sp.re(big)), sp.simplify(sp.im(big)), a, b))
    const = sp.simplify(sp.expand_complex(const))
    if sp.im(const) != 0:
        return None
    return tuple(pairs), sp.re(const)


def _pairs(flow: StreamFunction) -> tuple[tuple[_Pair, ...], sp.Expr] | None:
    return _pairs_for(flow.structure_key, flow.expr)


def closed_form_available(flow: StreamFunction) -> bool:
    """True when the closed-form H applies: ``Phi`` is a finite sum of Fourier modes.

    Notes
    -----
    The rod integral of a Fourier mode ``exp(i q.r)`` is ``exp(i q.r_c) sinc(q.p/2)``
    (docs/chaos_engine.md), which gives H of Eqs. 3-4 in closed form.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.rigid_model import closed_form_available
    >>> closed_form_available(cf.CellularFlow(1.0))
    True
    >>> closed_form_available(cf.StreamFunction("exp(-x**2)*y", wavenumber=3.0, amplitude=1.0))
    False
    """
    p = _pairs(flow)
    return p is not None and len(p[0]) > 0


def resolve_method(flow: StreamFunction, method: str) -> str:
    """``"closed"`` or ``"quadrature"`` for ``method`` in :data:`METHODS`.

    Notes
    -----
    How H of Eqs. 3-4 (Hu, Chu, Shelley & Zhang) is evaluated; docs/model.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.rigid_model import resolve_method
    >>> resolve_method(cf.CellularFlow(1.0), "auto")
    'closed'
    """
    if method not in METHODS:
        raise ValueError(f"method must be 'auto', 'quadrature' or 'closed', got {method!r}")
    avail = closed_form_available(flow)
    if method == "closed" and not avail:
        raise ValueError(
            "method='closed' needs a stream function that is a finite sum of "
            f"Fourier modes; got {flow!r}; use method='quadrature'"
        )
    if method == "auto":
        return "closed" if avail else "quadrature"
    return method


def nodes_for(flow: StreamFunction, tol: float) -> int:
    """Gauss–Legendre node count for ``flow`` whose field error is below ``tol``.

    Notes
    -----
    ``tol`` bounds the field error in U0 (velocity) and U0/L (angular velocity); the bound is that
    of :func:`chaosfil.quadrature.node_count` (Abramowitz & Stegun 25.4.30).

    Examples
    --------
    Tighter tolerances need more Gauss-Legendre nodes (the bound of
    :func:`chaosfil.quadrature.node_count`):

    >>> import chaosfil as cf
    >>> from chaosfil.rigid_model import nodes_for
    >>> nodes_for(cf.CellularFlow(1.0), 1e-10), nodes_for(cf.CellularFlow(1.0), 1e-15)
    (8, 10)
    """
    return node_count(flow.wavenumber, flow.amplitude, max(min(tol, 1e-2), _FIELD_TOL_FLOOR))


# --------------------------------------------------------------------- the field, once
@dataclass(frozen=True)
class _Ops:
    """The operations the field definition uses, for one backend (heyoka or sympy)."""

    cos: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    sinc: Callable[[Any], Any]
    num: Callable[[float], Any]  # a numeric constant (quadrature nodes, weights)
    par: Callable[[sp.Expr], Any]  # a sympy expression in the flow parameters
    phi: Callable[[Any, Any, str], Any]  # Phi or one of flow.derivatives at (x, y)
    half: Any  # 1/2


@dataclass(frozen=True)
class _PairTerms:
    """One conjugate pair's pieces of the closed form (:func:`_pair_terms`), in one backend."""

    a: Any  # wave vector components (None where the component is 0)
    b: Any
    ua: Any  # the phase's coefficients of x and y: a, b (a k, b k in cell units k)
    ub: Any
    ra: Any  # the components weighting the x and y rows: a, b (a / k, b / k in cell units)
    rb: Any
    w: Any  # q . p / 2
    val: Any  # C_r cos u - C_i sin u, u = q . r_c
    dval: Any  # d val / du = -C_r sin u - C_i cos u


def _pair_terms(
    ops: _Ops, x: Any, y: Any, c: Any, s: Any, p: _Pair, k: sp.Expr | None = None
) -> _PairTerms | None:
    """The pieces of pair ``p`` at ``(x, y)``, ``cos theta = c``, ``sin theta = s``; None when
    its amplitude is zero. With ``k``, ``x`` and ``y`` are in units of ``k`` L (the phase is
    ``(a k) x + (b k) y``; the row weights are ``a / k``, ``b / k``)."""
    a, b = _coef(ops, p.a), _coef(ops, p.b)
    ua, ub, ra, rb = a, b, a, b
    if k is not None:
        ua, ub = _coef(ops, p.a * k), _coef(ops, p.b * k)
        ra, rb = _coef(ops, p.a / k), _coef(ops, p.b / k)
    if a is None:
        u, w = _times(ub, y), ops.half * (b * s)
    elif b is None:
        u, w = _times(ua, x), ops.half * (a * c)
    else:
        u, w = _times(ua, x) + _times(ub, y), ops.half * (a * c + b * s)
    cu, su = ops.cos(u), ops.sin(u)
    val = dval = None
    if p.cr != 0:
        cr = ops.par(p.cr)
        val, dval = _acc(val, cr * cu), _acc(dval, -(cr * su))
    if p.ci != 0:
        ci = ops.par(p.ci)
        val, dval = _acc(val, -(ci * su)), _acc(dval, -(ci * cu))
    if val is None:
        return None
    return _PairTerms(a, b, ua, ub, ra, rb, w, val, dval)


def _coef(ops: _Ops, e: sp.Expr) -> Any:
    """``ops.par(e)``, None for a zero coefficient."""
    return None if e == 0 else ops.par(e)


def _times(coef: Any, v: Any) -> Any:
    """``coef * v`` without the product for a unit coefficient (``+-1.0``)."""
    if isinstance(coef, float) and abs(coef) == 1.0:
        return v if coef > 0 else -v
    return coef * v


def _acc(total: Any, term: Any) -> Any:
    return term if total is None else total + term


def _closed_field(
    ops: _Ops,
    x: Any,
    y: Any,
    th: Any,
    pairs: tuple[_Pair, ...],
    const: sp.Expr,
    k: sp.Expr | None = None,
) -> list[Any]:
    """The closed-form field from the conjugate mode pairs of Phi (module docstring); with
    ``k``, in cell coordinates ``(x, y) / k`` (:func:`cell_scale`)."""
    c, s = ops.cos(th), ops.sin(th)
    h = hx = hy_ = ends = None
    for p in pairs:
        t = _pair_terms(ops, x, y, c, s, p, k)
        if t is None:
            continue
        sw = ops.sinc(t.w)
        h = _acc(h, t.val * sw)
        if t.a is not None:
            hx = _acc(hx, t.ra * (t.dval * sw))
        if t.b is not None:
            hy_ = _acc(hy_, t.rb * (t.dval * sw))
        ends = _acc(ends, t.val * ops.cos(t.w))
    if const != 0:
        h = _acc(h, ops.par(const))
        ends = _acc(ends, ops.par(const))
    zero = ops.num(0.0)
    hx, hy_ = (zero if hx is None else hx), (zero if hy_ is None else hy_)
    # ends holds (Phi(r+) + Phi(r-))/2 mode by mode: 2 cos(w) per mode, halved
    return [hy_, -hx, 12 * h - 12 * ends]


def _quadrature_field(
    ops: _Ops, x: Any, y: Any, th: Any, nodes: np.ndarray, weights: np.ndarray
) -> list[Any]:
    """The Gauss–Legendre field: ``H``, ``grad H`` as weighted sums over the rod."""
    c, s = ops.cos(th), ops.sin(th)
    h = h_x = h_y = 0
    for si, wi in zip(nodes, weights, strict=True):
        sn, wn = ops.num(si), ops.num(wi)
        xi, yi = x + sn * c, y + sn * s
        h = h + wn * ops.phi(xi, yi, "phi")
        h_x = h_x + wn * ops.phi(xi, yi, "phi_x")
        h_y = h_y + wn * ops.phi(xi, yi, "phi_y")
    phi_p = ops.phi(x + ops.half * c, y + ops.half * s, "phi")
    phi_m = ops.phi(x - ops.half * c, y - ops.half * s, "phi")
    return [h_y, -h_x, 12 * h - 6 * (phi_p + phi_m)]


def _sinc_coeffs(n: int) -> list[float]:
    """The first ``n`` Taylor coefficients of sinc in ``z^2``: ``(-1)^k/(2k+1)!``."""
    return [(-1.0) ** k / math.factorial(2 * k + 1) for k in range(n)]


def _sinc_horner(z2: Any, deg: int) -> list[Any]:
    """Horner's partial sums ``h_k = sum_{k<=i<=deg} c_i z2^(i-k)``, ``k = 0 .. deg``, of
    sinc's Taylor polynomial ``h_0 = sum_{i<=deg} c_i z2^i`` (:func:`_sinc_coeffs`)."""
    coeffs = _sinc_coeffs(deg + 1)
    h = [coeffs[-1]]
    for co in reversed(coeffs[:-1]):
        h.append(co + z2 * h[-1])
    return h[::-1]


def _sinc_branch(tol: float) -> tuple[float, int, bool]:
    """The z^2 bound, degree and derivative rule of the sinc branch for ``tol``."""
    return next(row[1:] for row in _SINC_BRANCHES if tol >= row[0])


def _safe_sinc(z: Any, tol: float = 0.0) -> Any:
    """``sin(z)/z`` as a heyoka expression, finite with well-conditioned Taylor coefficients.

    Near ``z = 0`` the Taylor polynomial ``sum_{n<=d} (-1)^n z^(2n)/(2n+1)!`` replaces the
    quotient. For tight tolerances (< 1e-8) the branch is wide (``z^2 < 1``, ``d = 11``):
    heyoka's division recurrence for ``sin(z)/z`` is ill-conditioned while ``|z|`` is small
    compared with its change over a step, which spoils high-order coefficients (and the
    variational equations) at the 1e-14 level long before ``z = 0``. For looser tolerances that
    level is irrelevant and a narrow branch (``z^2 < 1e-2``, ``d = 3``) is cheaper. The
    divisor is guarded so that neither branch is ever evaluated at ``z = 0``.
    """
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    r2, deg, _ = _sinc_branch(tol)
    z2 = z * z
    near = hy.lt(z2, r2)
    return hy.select(near, _sinc_horner(z2, deg)[0], hy.sin(z) / hy.select(near, 1.0, z))


def _heyoka_ops(flow: StreamFunction, tol: float, fp_type: Any = float) -> _Ops:
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    syms = {flow.symbols[k]: hy.par[i] for i, k in enumerate(flow.param_names)}
    if fp_type is float:
        num: Callable[[float], Any] = float
    else:  # constants carry the integrator's precision (float64 nodes cap a long-double run)

        def num(v: float) -> Any:
            return hy.expression(fp_type(v))

    def par(e: sp.Expr) -> Any:
        return to_heyoka(e, syms)

    return _Ops(
        hy.cos,
        hy.sin,
        lambda z: _safe_sinc(z, tol),
        num,
        par,
        lambda px, py, which: flow.heyoka_phi(px, py, which=which),
        0.5,
    )


def _sympy_ops(flow: StreamFunction) -> _Ops:
    def phi(px: Any, py: Any, which: str) -> Any:
        return flow.derivatives[which].xreplace({X: px, Y: py})

    return _Ops(
        sp.cos,
        sp.sin,
        lambda z: sp.sin(z) / z,
        lambda v: sp.Float(v, 30),
        lambda e: e,
        phi,
        sp.Rational(1, 2),
    )


# ------------------------------------------------------------------------------- model
@dataclass(eq=False)
class RigidModel:
    """The rigid field of one flow structure with one method, node count and tolerance.

    Build it with :func:`rigid_model` (cached); parameter values are not part of the model
    (they are ``hy.par``, set per integration from ``flow.param_values``).

    Attributes
    ----------
    flow
        A flow of this structure (the first one the model was built for). Only its structure
        (expression, parameter names) is used: parameter *values* belong to each integration.
    method
        ``"closed"`` or ``"quadrature"``.
    n_nodes
        Gauss–Legendre nodes (0 for the closed form).
    tol
        The integrator tolerance every form is built for (and picks the sinc branch).

    Notes
    -----
    One symbolic field (Eqs. 3-4 of Hu, Chu, Shelley & Zhang; state in L and rad, time in L/U0) and
    the compiled heyoka forms derived from it (plain, variational, event); docs/chaos_engine.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.rigid_model import rigid_model
    >>> model = rigid_model(cf.CellularFlow(1.0), method="quadrature", tol=1e-12)
    >>> model.method, model.n_nodes
    ('quadrature', 9)
    """

    flow: StreamFunction
    method: str
    n_nodes: int
    tol: float
    #: A cold non-compact compile of the field takes 10–30 s (as
    #: :attr:`chaosfil.ode_model.OdeModel.compiles_slowly`).
    compiles_slowly: ClassVar[bool] = True
    _forms: dict[tuple[Any, ...], Any] = field(default_factory=dict, repr=False)
    _lock: threading.RLock = field(default_factory=threading.RLock, repr=False)

    # -- description
    @property
    def info(self) -> dict[str, Any]:
        """``{"method", "n_nodes"}`` as stored in results."""
        return {"method": self.method, "n_nodes": self.n_nodes}

    @property
    def n_pars(self) -> int:
        """Number of flow parameters (``hy.par[0 .. n_pars-1]``); extra event parameters
        follow them."""
        return len(self.flow.param_names)

    @property
    def has_cell_form(self) -> bool:
        """Whether the tangent system has a cell-coordinate form (:func:`cell_scale`): the
        closed form of a flow with a known lattice period (the unperturbed cellular flow)."""
        return self.method == "closed" and _period_expr(self.flow) is not None

    def par_index(self, name: str) -> int:
        """Index of the flow parameter ``name`` in ``hy.par``."""
        try:
            return self.flow.param_names.index(name)
        except ValueError:
            raise ValueError(
                f"flow {self.flow!r} has no parameter {name!r}; it has {self.flow.param_names}"
            ) from None

    # -- the field
    def _exprs(self, ops: _Ops, x: Any, y: Any, th: Any, fp_type: Any = float) -> list[Any]:
        if self.method == "closed":
            pairs, const = _pairs(self.flow)  # type: ignore[misc]
            return _closed_field(ops, x, y, th, pairs, const)
        nodes, weights = gauss_legendre(self.n_nodes, fp_type)
        return _quadrature_field(ops, x, y, th, nodes, weights)

    def heyoka_field(self, fp_type: Any = float) -> tuple[list[Any], list[Any]]:
        """Heyoka variables ``[x, y, theta]`` and the field expressions."""
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        key = ("field", np.dtype(fp_type).str)
        with self._lock:
            if key not in self._forms:
                x, y, th = hy.make_vars("x", "y", "theta")
                ops = _heyoka_ops(self.flow, self.tol, fp_type)
                self._forms[key] = ([x, y, th], self._exprs(ops, x, y, th, fp_type))
            return self._forms[key]

    def sympy_field(self) -> list[sp.Expr]:
        """The same field in sympy, in ``X, Y, THETA`` and the flow's parameter symbols.

        Closed form: ``sinc z = sin z / z``. Quadrature: nodes and weights symmetrised
        (``s_i = -s_{n-1-i}``, equal weights) as 30-digit Floats, so that each node maps to its
        mirror exactly (the GL nodes are symmetric to rounding).
        """
        key = ("sympy",)
        with self._lock:
            if key not in self._forms:
                ops = _sympy_ops(self.flow)
                if self.method == "closed":
                    pairs, const = _pairs(self.flow)  # type: ignore[misc]
                    f = _closed_field(ops, X, Y, THETA, pairs, const)
                else:
                    nodes, weights = gauss_legendre(self.n_nodes)
                    sn = 0.5 * (nodes - nodes[::-1])
                    wn = 0.5 * (weights + weights[::-1])
                    f = _quadrature_field(ops, X, Y, THETA, sn, wn)
                self._forms[key] = f
            return list(self._forms[key])

    # -- compiled forms
    def _system(self, fp_type: Any = float) -> list[tuple[Any, Any]]:
        vars_, exprs = self.heyoka_field(fp_type)
        return list(zip(vars_, exprs, strict=True))

    def _build(self, key: tuple[Any, ...], make: Callable[[], Any]) -> Any:
        with self._lock:
            if key not in self._forms:
                self._forms[key] = make()
            return self._forms[key]

    def plain(
        self, batch: int | None = None, fp_type: Any = float, compact_mode: bool = False
    ) -> Any:
        """The compiled plain integrator (template: deep-copy it before use).

        ``batch=None``: scalar ``taylor_adaptive`` (any ``fp_type``); else a SIMD
        ``taylor_adaptive_batch`` of ``batch`` lanes (float64).
        """
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        def make() -> Any:
            sys = self._system(fp_type)
            if batch is None:
                return hy.taylor_adaptive(
                    sys,
                    np.zeros(3, dtype=fp_type),
                    tol=fp_type(self.tol),
                    pars=np.ones(self.n_pars, dtype=fp_type),
                    fp_type=fp_type,
                    compact_mode=compact_mode,
                )
            return hy.taylor_adaptive_batch(
                sys,
                np.zeros((3, batch)),
                tol=self.tol,
                pars=np.ones((self.n_pars, batch)),
                compact_mode=compact_mode,
            )

        return self._build(("plain", batch, np.dtype(fp_type).str, compact_mode), make)

    def terminal(
        self,
        tag: str,
        make_events: Callable[[list[Any], int, int | None], list[Any]],
        n_extra: int,
        batch: int | None = None,
    ) -> Any:
        """A compiled plain integrator with terminal events (e.g. the exit test of a bounded
        domain, :func:`chaosfil.domain.exit_events`), one per ``tag``.

        ``make_events(vars_, npar, batch)`` returns the ``hy.t_event`` (``batch=None``) or
        ``hy.t_event_batch`` list; events may use ``n_extra`` parameters ``hy.par[npar:]``
        after the flow's. A lane stopped by event ``k`` reports outcome ``-(k + 1)``; the other
        lanes of a batch go on (:class:`chaosfil.engine.Lanes`).
        """
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        def make() -> Any:
            vars_, _ = self.heyoka_field()
            evs = make_events(vars_, self.n_pars, batch)
            npar = self.n_pars + n_extra
            if batch is None:
                return hy.taylor_adaptive(
                    self._system(), np.zeros(3), tol=self.tol, pars=np.ones(npar), t_events=evs
                )
            return hy.taylor_adaptive_batch(
                self._system(),
                np.zeros((3, batch)),
                tol=self.tol,
                pars=np.ones((npar, batch)),
                t_events=evs,
            )

        return self._build(("terminal", tag, batch), make)

    def variational(
        self,
        k: int = 3,
        div: bool = False,
        batch: int | None = None,
        compact_mode: bool = True,
    ) -> Any:
        """The compiled variational integrator (template).

        State layout ``[Z (3), M (3 k, row-major: M[i, j] = dZ_i/dZ0_j), w]`` with
        ``w' = div F`` when ``div`` (heyoka ``var_ode_sys``, forward mode, order 1).
        """

        def make() -> Any:
            vsys = variational_system(*self.heyoka_field(), k=k, div=div)
            return compile_system(vsys, self.tol, self.n_pars, batch, compact_mode)

        return self._build(("variational", k, div, batch, compact_mode), make)

    def normalised_tangent(
        self, div: bool = False, batch: int | None = None, compact_mode: bool = False
    ) -> Any:
        """The compiled :func:`normalised_tangent_system` (lambda_1 without renormalising)."""
        return self._build(
            ("normalised", div, batch, compact_mode),
            lambda: compile_system(
                normalised_tangent_system(*self.heyoka_field(), div=div),
                self.tol,
                self.n_pars,
                batch,
                compact_mode,
            ),
        )

    def tangent_field(self, cell: bool = False) -> TangentField:
        """The field and its tangent map ``J(Z) v`` along one tangent vector ``v``; with
        ``cell``, in the cell coordinates of :func:`cell_scale` (``x, y, v_x, v_y`` in units of
        ``k = P / (2 pi)``, the field's lattice period ``P``; closed form only).

        Closed form: ``J v`` is the directional derivative of the same field definition, written
        per conjugate mode pair (:func:`_closed_tangent`) on the pieces it shares with
        :func:`_closed_field` (:func:`_pair_terms`) and grouped so that a pair costs nine
        products of two series; ``sinc'`` takes the same Taylor branch as ``sinc``
        (:func:`_safe_sinc_pair`), and every parameter-only factor (``pi gamma``,
        ``1/(2 pi gamma)``, ...) is a parameter of its own after the flow's
        (:attr:`TangentField.derived`), so that heyoka multiplies by it in O(1) per Taylor order
        instead of forming a product of two series. Quadrature: heyoka's ``var_ode_sys``
        (``k = 1``) of :meth:`heyoka_field`, no derived parameters.
        """
        with self._lock:
            key = ("tangent_field", cell)
            if key not in self._forms:
                self._forms[key] = _tangent_field(self, cell)
            return self._forms[key]

    def linear_tangent(
        self,
        div: bool = False,
        batch: int | None = None,
        compact_mode: bool = False,
        cell: bool = False,
        vectors: int = 1,
    ) -> Any:
        """The compiled system ``[Z' = F(Z), M' = J(Z) M]`` (and ``w' = div F`` with ``div``)
        of :meth:`tangent_field` (template), ``M`` the ``3 x vectors`` tangent vectors in
        columns, stored row-major after ``Z`` (``M[i, j] = dZ_i/dZ0_j``, the layout of
        :meth:`variational`). Parameters: the flow's, then :meth:`tangent_pars` (set them from
        ``tangent_pars(flow.param_values, cell)``). With ``cell`` the system is in cell
        coordinates (:func:`cell_scale`): ``x, y`` and the tangents' ``v_x, v_y`` divided by
        ``k``, which an angle reducer on ``x, y`` can then keep in one cell. The columns share
        the field's pieces (heyoka's decomposition forms each once)."""
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        def make() -> Any:
            tf = self.tangent_field(cell)
            cols = [tf.tangent] + [
                hy.make_vars(*(f"_chaosfil_m{i}_{j}" for i in range(3))) for j in range(1, vectors)
            ]
            jvs = [tf.jv] + [
                hy.subs(tf.jv, dict(zip(tf.tangent, c, strict=True))) for c in cols[1:]
            ]
            sys = [*zip(tf.variables, tf.exprs, strict=True)]
            sys += [(cols[j][i], jvs[j][i]) for i in range(3) for j in range(vectors)]
            if div:
                tr = sum(
                    (hy.diff(e, v) for e, v in zip(tf.exprs, tf.variables, strict=True)),
                    hy.expression(0.0),
                )
                sys.append((hy.expression("_chaosfil_div"), tr))
            return compile_system(sys, self.tol, self.n_pars + len(tf.derived), batch, compact_mode)

        return self._build(("linear_tangent", div, batch, compact_mode, cell, vectors), make)

    def tangent_pars(self, values: Any, cell: bool = False) -> np.ndarray:
        """Values of the derived parameters of :meth:`tangent_field` (``cell`` as there) at
        the flow parameter values ``values``, ``(n_pars,)`` or per member ``(N, n_pars)`` (in
        ``flow.param_names`` order): ``(n_derived,)`` or ``(N, n_derived)``."""
        derived = self.tangent_field(cell).derived
        vals = np.asarray(values, dtype=float)
        if vals.ndim == 2:
            rows, back = np.unique(vals, axis=0, return_inverse=True)
            return np.stack([self.tangent_pars(r, cell) for r in rows])[back.reshape(-1)]
        subs = {
            self.flow.symbols[k]: float(v) for k, v in zip(self.flow.param_names, vals, strict=True)
        }
        return np.array([float(sp.N(e.xreplace(subs), 30)) for e in derived], dtype=float)

    def section_tangent(self, angle: float, variational: bool = True) -> Any:
        """A scalar integrator that stops at every crossing of ``theta = angle (mod pi)``
        (terminal event on ``sin(theta - angle)``), carrying ``int div F`` and, with
        ``variational``, the first-order variational equations (compact mode).

        State layout ``[Z (3), M (9, row-major: M[i, j] = dZ_i/dZ0_j), w]`` (``[Z, w]``
        without ``variational``), ``w' = div F``. Used by the periodic-orbit shooting.
        """
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        def make() -> Any:
            vars_, exprs = self.heyoka_field()
            if variational:
                sys = variational_system(vars_, exprs, k=3, div=True)
            else:
                tr = sum(
                    (hy.diff(e, v) for e, v in zip(exprs, vars_, strict=True)), hy.expression(0.0)
                )
                sys = [*zip(vars_, exprs, strict=True), (hy.expression("_chaosfil_div"), tr)]
            event = hy.t_event(hy.sin(vars_[2] - float(angle)))
            return hy.taylor_adaptive(
                sys,
                np.zeros(len(sys)),
                tol=self.tol,
                pars=np.ones(self.n_pars),
                compact_mode=variational,
                t_events=[event],
            )

        return self._build(("section", float(angle), bool(variational)), make)

    def cfunc(self) -> Any:
        """The compiled field ``F(Z; pars)`` (heyoka ``cfunc``; thread-safe)."""
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        def make() -> Any:
            vars_, exprs = self.heyoka_field()
            return hy.cfunc(exprs, vars_)

        return self._build(("cfunc",), make)


def _period_expr(flow: StreamFunction) -> sp.Expr | None:
    """The lattice period in x and y of the rigid field of ``flow`` in its parameter symbols,
    where known (the unperturbed cellular flow: ``2W = 2/gamma``), else None."""
    if isinstance(flow, CellularFlow) and flow.eps == 0.0:
        return 2 / flow.symbols["gamma"]
    return None


def periodic_cell(flow: StreamFunction) -> float | None:
    """Lattice period (units L) in x and y of the rigid field of ``flow``, where known (the
    unperturbed cellular flow: ``2W``), else None."""
    e = _period_expr(flow)
    if e is None:
        return None
    return float(e.xreplace({flow.symbols[k]: v for k, v in flow.params.items()}))


def cell_scale(flow: StreamFunction) -> float | None:
    """The unit ``k = P / (2 pi)`` (units L) of the cell coordinates ``X = x / k``,
    ``Y = y / k`` in which the lattice period ``P`` (:func:`periodic_cell`) is ``2 pi``, so
    that heyoka's angle reducer keeps them in ``[0, 2 pi)`` (see
    :meth:`RigidModel.linear_tangent`); None where the period is not known."""
    p = periodic_cell(flow)
    return None if p is None else p / (2 * math.pi)


def variational_system(
    variables: list[Any], exprs: list[Any], k: int | None = None, div: bool = False
) -> list[tuple[Any, Any]]:
    """``(variable, expression)`` pairs of the first-order variational system of an ODE.

    ``k`` tangent vectors (the first ``k`` variables; ``None``: all); with ``div`` one more
    variable integrating ``div F = tr(dF/dZ)``. The layout is heyoka's ``var_ode_sys``
    (Biscani & Izzo 2021): the state, then the tangent components.

    Examples
    --------
    >>> import heyoka as hy
    >>> from chaosfil.rigid_model import variational_system
    >>> x, y = hy.make_vars("x", "y")
    >>> len(variational_system([x, y], [y, -x], k=1, div=True))    # 2 + 2 + div
    5
    """
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    d = len(variables)
    sys = list(zip(variables, exprs, strict=True))
    args = hy.var_args.vars if k in (None, d) else list(variables[:k])
    vsys = list(hy.var_ode_sys(sys, args, order=1).sys)
    if div:
        tr = sum((hy.diff(e, v) for e, v in zip(exprs, variables, strict=True)), hy.expression(0.0))
        vsys.append((hy.expression("_chaosfil_div"), tr))
    return vsys


#: Length at which :func:`normalised_tangent_system` carries its tangent vector, and the
#: scale of its log-growth variable: heyoka's error control is on the whole state, so the
#: tangent part's relative error is bounded by ``tol / TANGENT_LENGTH`` (the choice and its
#: step counts: docs/chaos_lyapunov.md).
TANGENT_LENGTH = 1e-3


def normalised_tangent_system(
    variables: list[Any], exprs: list[Any], div: bool = False, scale: float = TANGENT_LENGTH
) -> list[tuple[Any, Any]]:
    """The ODE with one tangent vector kept at constant length and its log growth rate.

    State ``[Z (d), u (d), r]`` (and ``w`` with ``div``):
    ``u' = J u - (u.Ju / u.u) u`` (so ``|u|`` is conserved), ``r' = scale u.Ju / u.u``, hence
    ``r(t)/scale = log(|v(t)|/|v(0)|)`` for the solution ``v`` of the linear variational
    equation ``v' = J v`` from ``v(0) = u(0)`` (the one-vector case of continuous QR; Dieci,
    Russell & Van Vleck 1997, SIAM J. Numer. Anal. 34, 402, doi:10.1137/S0036142994277818).
    Start ``u`` at length ``scale`` so that every extra variable is O(scale).

    Examples
    --------
    >>> import heyoka as hy
    >>> from chaosfil.rigid_model import normalised_tangent_system
    >>> x, y = hy.make_vars("x", "y")
    >>> len(normalised_tangent_system([x, y], [y, -x]))    # Z, u, r
    5
    """
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    d = len(variables)
    vsys = variational_system(variables, exprs, k=1)
    tan_vars = [v for v, _ in vsys[d:]]
    ju = [e for _, e in vsys[d:]]
    uju = sum((u * j for u, j in zip(tan_vars, ju, strict=True)), hy.expression(0.0))
    uu = sum((u * u for u in tan_vars), hy.expression(0.0))
    rate = uju / uu
    out = list(vsys[:d])
    out += [(u, j - rate * u) for u, j in zip(tan_vars, ju, strict=True)]
    out.append((hy.expression("_chaosfil_rho"), scale * rate))
    if div:
        tr = sum((hy.diff(e, v) for e, v in zip(exprs, variables, strict=True)), hy.expression(0.0))
        out.append((hy.expression("_chaosfil_div"), tr))
    return out


@functools.lru_cache(maxsize=8)
def _derivative_weights(deg: int) -> tuple[float, ...]:
    """``beta_k`` (``k = 1 .. deg``) with ``P'(z2) = sum_k beta_k h_k`` for sinc's polynomial
    ``P`` of degree ``deg`` in ``z2`` and its Horner partial sums ``h_k`` (:func:`_sinc_horner`),
    solved exactly (``h_k`` has degree ``deg - k`` and leading coefficient ``c_deg``)."""
    c = [Fraction((-1) ** n, math.factorial(2 * n + 1)) for n in range(deg + 1)]
    rest = [n * c[n] for n in range(1, deg + 1)]  # coefficients of P' in powers of z2
    beta = []
    for k in range(1, deg + 1):
        top = deg - k
        beta.append(rest[top] / c[deg])
        for j in range(top + 1):
            rest[j] -= beta[-1] * c[k + j]
    return tuple(float(b) for b in beta)


def _safe_sinc_pair(z: Any, tol: float) -> tuple[Any, Any]:
    """``sinc z`` exactly as :func:`_safe_sinc` builds it, and ``sinc' z = (cos z - sinc z)/z``
    with the same branch. Near 0 (:data:`_SINC_BRANCHES`): narrow branch, ``2 z P'(z^2)`` for
    the branch's polynomial ``P``, a fixed combination of its Horner partial sums (which the
    field already forms), so one product of series (the sum of the absolute terms is at most
    5.2 |P'| on the branch, so a few ulp of rounding); wide branch, its own Horner polynomial
    with one more term (the same combination of the degree-11 sums: up to 2e4 |P'|)."""
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    r2, deg, from_sums = _sinc_branch(tol)
    z2 = z * z
    near = hy.lt(z2, r2)
    h = _sinc_horner(z2, deg)
    guard = hy.select(near, 1.0, z)
    s = hy.select(near, h[0], hy.sin(z) / guard)
    if from_sums:
        beta = _derivative_weights(deg)
        dpoly = 2 * beta[-1] * h[deg]  # h[deg] is the constant c_deg
        for k in range(deg - 1, 0, -1):
            dpoly = dpoly + (2 * beta[k - 1]) * h[k]
    else:
        coeffs = _sinc_coeffs(deg + 2)
        dco = [2 * n * coeffs[n] for n in range(1, deg + 2)]
        dpoly = dco[-1]
        for co in reversed(dco[:-1]):
            dpoly = co + z2 * dpoly
    return s, hy.select(near, z * dpoly, (hy.cos(z) - s) / guard)


def _closed_tangent(
    ops: _Ops,
    x: Any,
    y: Any,
    th: Any,
    v: list[Any],
    pairs: tuple[_Pair, ...],
    sinc_pair: Callable[[Any], tuple[Any, Any]],
    k: sp.Expr | None = None,
) -> list[Any]:
    """``J v`` of :func:`_closed_field` (same ``ops`` and ``k``, so its subexpressions are the
    field's; with ``k``, ``v_x`` and ``v_y`` are in the cell units too).

    Per pair, with ``du = a v_x + b v_y``, ``dw = (b cos(theta) - a sin(theta)) v_theta / 2`` and
    ``ds = sinc'(w) dw``, and since ``d val/du = dval``, ``d dval/du = -val``:

    * ``d(dval sinc w) = dval ds - (val sinc w) du`` (``val sinc w`` is a term of ``H``),
      weighted by ``a`` in ``dH_x`` and by ``b`` in ``dH_y``;
    * ``d(val (sinc w - cos w)) = val (ds + sin(w) dw) - (dval (cos w - sinc w)) du``
      (``cos w - sinc w`` is also the numerator of ``sinc'``).

    Nine products of two series per pair and ``cos(theta) v_theta``, ``sin(theta) v_theta``;
    the constant mode drops out.
    """
    vx, vy, vth = v
    c, s = ops.cos(th), ops.sin(th)
    cv, sv = c * vth, s * vth
    jx = jy = j3 = None
    for p in pairs:
        t = _pair_terms(ops, x, y, c, s, p, k)
        if t is None:
            continue
        if t.a is None:
            du, dw = _times(t.ub, vy), ops.half * (t.b * cv)
        elif t.b is None:
            du, dw = _times(t.ua, vx), -(ops.half * (t.a * sv))
        else:
            du, dw = _times(t.ua, vx) + _times(t.ub, vy), ops.half * (t.b * cv - t.a * sv)
        sw, dsw = sinc_pair(t.w)
        ds = dsw * dw
        grad = t.dval * ds - (t.val * sw) * du
        if t.a is not None:
            jx = _acc(jx, t.ra * grad)
        if t.b is not None:
            jy = _acc(jy, t.rb * grad)
        ends = t.val * (ds + ops.sin(t.w) * dw) - (t.dval * (ops.cos(t.w) - sw)) * du
        j3 = _acc(j3, ends)
    zero = ops.num(0.0)
    return [
        zero if jy is None else jy,
        zero if jx is None else -jx,
        zero if j3 is None else 12 * j3,
    ]


@dataclass(frozen=True)
class TangentField:
    """The field with its tangent map along one vector (:meth:`RigidModel.tangent_field`).

    ``variables`` ``[x, y, theta]``, ``exprs`` F, ``tangent`` the heyoka variables of ``v``,
    ``jv`` the expressions of ``J(Z) v``; ``derived`` the sympy expressions (in the flow's
    parameter symbols) of the parameters ``hy.par[n_pars + j]`` the expressions use.
    """

    variables: list[Any]
    exprs: list[Any]
    tangent: list[Any]
    jv: list[Any]
    derived: tuple[sp.Expr, ...]


def _tangent_field(model: RigidModel, cell: bool = False) -> TangentField:
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    x, y, th = hy.make_vars("x", "y", "theta")
    tangent = list(hy.make_vars("_chaosfil_vx", "_chaosfil_vy", "_chaosfil_vtheta"))
    if cell and not model.has_cell_form:
        raise ValueError(
            "cell coordinates need the closed form of a flow with a known lattice period (the "
            f"unperturbed cellular flow); got {model.flow!r} with method {model.method!r}"
        )
    if model.method != "closed":
        vars_, exprs = model.heyoka_field()
        vsys = variational_system(vars_, exprs, k=1)
        return TangentField(
            [v for v, _ in vsys[:3]],
            [e for _, e in vsys[:3]],
            [v for v, _ in vsys[3:]],
            [e for _, e in vsys[3:]],
            (),
        )
    flow, tol = model.flow, model.tol
    index = {flow.symbols[k]: i for i, k in enumerate(flow.param_names)}
    derived: dict[sp.Expr, int] = {}

    def par(e: sp.Expr) -> Any:
        if not isinstance(e, sp.Basic):  # a plain number
            return float(e)
        if e.is_number:
            return float(sp.N(e, 30))
        if e in index:
            return hy.par[index[e]]
        key = sp.simplify(e)  # one parameter per distinct factor (its sign included)
        if key not in derived:
            derived[key] = len(index) + len(derived)
        return hy.par[derived[key]]

    def _no_phi(*_: Any) -> Any:
        raise ValueError("the closed form does not evaluate Phi at points")

    ops = _Ops(hy.cos, hy.sin, lambda z: _safe_sinc(z, tol), float, par, _no_phi, 0.5)
    pairs, const = _pairs(flow)  # type: ignore[misc]
    k = _period_expr(flow) / (2 * sp.pi) if cell else None
    exprs = _closed_field(ops, x, y, th, pairs, const, k)
    jv = _closed_tangent(ops, x, y, th, tangent, pairs, lambda z: _safe_sinc_pair(z, tol), k)
    jv = [hy.expression(0.0) if isinstance(e, float) else e for e in jv]
    order = sorted(derived, key=derived.get)
    return TangentField([x, y, th], exprs, tangent, jv, tuple(order))


def compile_system(
    sys: list[tuple[Any, Any]],
    tol: float,
    n_pars: int,
    batch: int | None,
    compact_mode: bool,
) -> Any:
    """A heyoka integrator of ``sys``: scalar (``batch=None``) or SIMD batch of ``batch``
    lanes, ``n_pars`` runtime parameters, zero state (set per integration by the engine).

    Examples
    --------
    >>> import heyoka as hy
    >>> from chaosfil.rigid_model import compile_system
    >>> x = hy.make_vars("x")
    >>> compile_system([(x, -hy.par[0] * x)], 1e-12, 1, 4, True).state.shape
    (1, 4)
    """
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    nv = len(sys)
    if batch is None:
        return hy.taylor_adaptive(
            sys, np.zeros(nv), tol=tol, pars=np.ones(n_pars), compact_mode=compact_mode
        )
    return hy.taylor_adaptive_batch(
        sys,
        np.zeros((nv, batch)),
        tol=tol,
        pars=np.ones((n_pars, batch)),
        compact_mode=compact_mode,
    )


#: The one cache: (flow structure, method, nodes, tolerance) -> RigidModel.
_MODELS: dict[tuple[str, str, int, float], RigidModel] = {}
_MODELS_LOCK = threading.Lock()


def rigid_model(
    flow: StreamFunction, method: str = "auto", n_nodes: int | None = None, tol: float = 1e-15
) -> RigidModel:
    """The :class:`RigidModel` of ``flow`` (cached by structure, method, nodes, tolerance).

    Parameters
    ----------
    flow
        The background flow.
    method = "auto"
        ``"closed"`` (Fourier closed form), ``"quadrature"`` (Gauss–Legendre) or ``"auto"``
        (closed form where ``Phi`` is a finite sum of Fourier modes).
    n_nodes = None
        Quadrature nodes; ``None``: the smallest count whose error bound is below ``tol``.
        Ignored for the closed form.
    tol = 1e-15
        The integrator tolerance the forms are built for.

    Notes
    -----
    The field of Eqs. 3-4 of Hu, Chu, Shelley & Zhang (units: U0 for xdot, ydot, U0/L for thetadot);
    docs/chaos_engine.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.rigid_model import rigid_model
    >>> m = rigid_model(cf.CellularFlow(1.0))
    >>> m.method, m is rigid_model(cf.CellularFlow(2.0))    # gamma is a runtime parameter
    ('closed', True)
    """
    if not isinstance(flow, StreamFunction):
        raise ValueError(f"flow must be a chaosfil StreamFunction, got {type(flow).__name__}")
    m = resolve_method(flow, method)
    n = 0 if m == "closed" else (int(n_nodes) if n_nodes is not None else nodes_for(flow, tol))
    key = (flow.structure_key, m, n, float(tol))
    with _MODELS_LOCK:
        if key not in _MODELS:
            _MODELS[key] = RigidModel(flow, m, n, float(tol))
        return _MODELS[key]
