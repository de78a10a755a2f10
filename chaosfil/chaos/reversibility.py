"""Reversibility checks of any system: symbolic, numeric and statistical.

A flow ``Zdot = F(Z)`` is *reversible* under an involution ``G`` (``G o G = id``) when
``(t, Z) -> (-t, G Z)`` maps solutions to solutions, i.e. ``DG F(Z) = -F(G Z)``
(Roberts & Quispel 1992). An involution is an :class:`Involution`, formulas per state
variable in the safe language (``{"q": "q", "p": "-p"}``) or a matrix ``M`` (``G Z = M Z``);
the paper's involution of the rigid filament is :data:`SWAP`,
``G: (x, y, theta) -> (y, x, pi/2 - theta)``. Three checks, each with a pass/fail, the
measured number and the bound it is held to:

(a) ``identity``: ``F(G Z) + DG F(Z) = 0``; for the filament's model with the flow parameters
    symbolic (sympy, with a 30-digit mpmath evaluation at random states), for an ODE on the
    compiled field at random states (float64, relative to the size of the terms);
(b) ``round_trip``: ``T`` forward, ``G``, ``T`` forward must give ``G Z0``, within the
    first-order propagation of heyoka's local error through the round trip's tangent maps;
(c) ``section`` (rigid filament only): the Poincaré section ``theta = angle`` of a forward
    ensemble against the G-image of a backward one (``mode="reversed"``) or of itself
    (``mode="self"``, approximate when ``div F != 0``), by a permutation test over whole members.

The derivation for the filament, the bounds and the caveats are in docs/chaos_sections.md
("Reversibility").

References
----------
J. A. G. Roberts and G. R. W. Quispel, "Chaos and time-reversal symmetry. Order and chaos in
reversible dynamical systems", Phys. Rep. 216, 63 (1992), doi:10.1016/0370-1573(92)90163-T.
P. Good, *Permutation, Parametric, and Bootstrap Tests of Hypotheses*, 3rd ed., Springer (2005).
Y.-N. Hu, H. Chu, M. J. Shelley and J. Zhang, supplement (reversal symmetry paragraph).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mpmath
import numpy as np
import sympy as sp

from chaosfil._validate import describe, finite_array, finite_float
from chaosfil.chaos.poincare import _opt_int, poincare_section, to_cell
from chaosfil.engine import Engine
from chaosfil.expressions import parse_expression
from chaosfil.flows import CellularFlow, StreamFunction, X, Y
from chaosfil.rigid_model import rigid_model
from chaosfil.scene import RandomIC, Scene
from chaosfil.systems import FlexibleFilament, RigidFilament, as_system

__all__ = [
    "Involution",
    "involution_of",
    "SWAP",
    "CheckResult",
    "ReversibilityResult",
    "check_reversibility",
    "symbolic_field",
    "THETA",
]

#: The sympy symbol of the orientation used by :func:`symbolic_field`.
THETA = sp.Symbol("theta", real=True)

#: Safety factor of the round-trip bound (heyoka's tol is a local error estimate, not a bound).
_SAFETY = 10.0


@dataclass(frozen=True)
class Involution:
    """A phase-space involution ``G`` given numerically and symbolically.

    Parameters
    ----------
    name
        A label.
    apply
        ``apply(Z) -> G Z`` on arrays ``(..., d)`` of states (the filament's ``(x, y, theta)``
        in units L, rad).
    symbolic
        ``symbolic(*Z) -> G Z`` with sympy expressions; its Jacobian is ``DG`` in the identity
        ``DG F(Z) = -F(G Z)``.
    variables = ("x", "y", "theta")
        The state names, in state order.

    Notes
    -----
    A reversing symmetry in the sense of Roberts & Quispel, Phys. Rep. 216, 63 (1992);
    docs/chaos_sections.md.

    Examples
    --------
    >>> import numpy as np
    >>> from chaosfil.chaos import SWAP
    >>> z = np.array([0.1, 0.2, 0.3])
    >>> np.round(SWAP.apply(z), 6).tolist(), bool(np.allclose(SWAP.apply(SWAP.apply(z)), z))
    ([0.2, 0.1, 1.270796], True)
    """

    name: str
    apply: Callable[[np.ndarray], np.ndarray]
    symbolic: Callable[..., Sequence[Any]]
    variables: tuple[str, ...] = ("x", "y", "theta")

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        """The real sympy symbols of :attr:`variables` (``X, Y, THETA`` for the filament)."""
        return tuple(sp.Symbol(n, real=True) for n in self.variables)

    def jacobian(self) -> sp.Matrix:
        """``DG`` as a sympy matrix in :attr:`symbols`."""
        s = self.symbols
        return sp.Matrix(list(self.symbolic(*s))).jacobian(sp.Matrix(s))

    def jacobian_at(self, z: np.ndarray) -> np.ndarray:
        """``DG`` at the states ``z (N, d)``, ``(N, d, d)``."""
        f = sp.lambdify(self.symbols, self.jacobian(), "numpy")
        z = np.atleast_2d(np.asarray(z, dtype=float))
        return np.stack([np.asarray(f(*row), dtype=float) for row in z])


def involution_of(system: Any, spec: Any) -> Involution:
    """``spec`` as an :class:`Involution` of ``system``'s state: an :class:`Involution` on
    the same variables, a mapping ``{name: formula}`` for every state variable (the safe
    language of :mod:`chaosfil.expressions`, in the state names; e.g. momentum reversal
    ``{"x": "x", "y": "y", "px": "-px", "py": "-py"}``) or a matrix ``M (d, d)``,
    ``G Z = M Z``.

    Raises
    ------
    ValueError
        One line for a missing or unknown variable, a formula outside the language, a matrix
        of another shape or an object of another kind.

    Examples
    --------
    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.chaos.reversibility import involution_of
    >>> pendulum = cf.ODE({"theta": "omega", "omega": "-sin(theta)"})
    >>> g = involution_of(pendulum, {"theta": "theta", "omega": "-omega"})
    >>> g.apply(np.array([0.5, 0.2])).tolist(), g.name
    ([0.5, -0.2], 'G: (theta, omega) -> (theta, -omega)')
    """
    names = tuple(system.names)
    if isinstance(spec, Involution):
        if tuple(spec.variables) != names:
            raise ValueError(
                f"involution acts on {spec.variables}, but the system's state is {names}"
            )
        return spec
    syms = tuple(sp.Symbol(n, real=True) for n in names)
    if isinstance(spec, Mapping):
        unknown = [k for k in spec if k not in names]
        missing = [n for n in names if n not in spec]
        if unknown or missing:
            raise ValueError(
                f"involution must give a formula for each state variable {list(names)}: "
                f"unknown {unknown}, missing {missing}"
            )
        exprs = [
            parse_expression(spec[n], (), field=f"involution.{n}", variables=names)
            if isinstance(spec[n], str)
            else sp.Float(finite_float(f"involution.{n}", spec[n]))
            for n in names
        ]
        label = ", ".join(str(e) for e in exprs)
        name = f"G: ({', '.join(names)}) -> ({label})"
    else:
        try:
            M = finite_array("involution", spec, 2)
        except ValueError:
            raise ValueError(
                "involution must be an Involution, a mapping {state name: formula} or a "
                f"{len(names)} x {len(names)} matrix, got {describe(spec)}"
            ) from None
        if M.shape != (len(names), len(names)):
            raise ValueError(
                f"involution matrix must have shape {(len(names), len(names))}, got {M.shape}"
            )
        exprs = list(sp.Matrix(M.tolist()) * sp.Matrix(syms))
        name = f"G Z = M Z, M = {M.tolist()}"
    # the expressions come from the safe parser or a float matrix: lambdify prints only those
    f = sp.lambdify(syms, exprs, "numpy")

    def apply(z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        cols = [
            np.broadcast_to(np.asarray(v, float), z.shape[:-1]) for v in f(*np.moveaxis(z, -1, 0))
        ]
        return np.stack(cols, axis=-1)

    def symbolic(*args: Any) -> list[Any]:
        sub = dict(zip(syms, args, strict=True))
        return [e.xreplace(sub) for e in exprs]

    return Involution(name, apply, symbolic, names)


def _swap(z: np.ndarray) -> np.ndarray:
    z = np.asarray(z, dtype=float)
    out = np.empty_like(z)
    out[..., 0], out[..., 1], out[..., 2] = z[..., 1], z[..., 0], math.pi / 2 - z[..., 2]
    return out


#: The paper's involution ``G: (x, y, theta) -> (y, x, pi/2 - theta)``.
SWAP = Involution(
    "G: (x, y, theta) -> (y, x, pi/2 - theta)", _swap, lambda x, y, t: (y, x, sp.pi / 2 - t)
)


@dataclass
class CheckResult:
    """Outcome of one check: ``passed``, the measured ``value``, the ``bound`` and details."""

    name: str
    passed: bool
    value: float
    bound: float
    message: str
    details: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        flag = "PASS" if self.passed else "FAIL"
        return f"[{flag}] {self.name}: {self.message}"


@dataclass
class ReversibilityResult:
    """The checks run by :func:`check_reversibility`, keyed by name.

    Notes
    -----
    Each check's ``value`` and ``bound`` are in the units of what it compares (state differences in
    L and rad); Roberts & Quispel (1992); docs/chaos_sections.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> res = cf.check_reversibility(cf.CellularFlow(1.0), checks=("identity",))
    >>> res["identity"].passed, res.passed
    (True, True)
    """

    involution: str
    model: dict[str, Any]
    checks: dict[str, CheckResult]

    @property
    def passed(self) -> bool:
        """True when every check run passed."""
        return all(c.passed for c in self.checks.values())

    def __getitem__(self, name: str) -> CheckResult:
        return self.checks[name]

    def __str__(self) -> str:
        head = f"reversibility under {self.involution} ({self.model}):"
        return "\n".join([head, *(f"  {c}" for c in self.checks.values())])


# ------------------------------------------------------------------------- (a) identity
def symbolic_field(
    flow: StreamFunction, method: str = "auto", n_nodes: int | None = None, tol: float = 1e-15
) -> tuple[list[sp.Expr], dict[str, Any]]:
    """The rigid field ``F = (xdot, ydot, thetadot)`` as sympy expressions in ``X, Y, THETA``.

    The same definition as the integrators' (:meth:`chaosfil.rigid_model.RigidModel.sympy_field`,
    instantiated with sympy operations), with the flow parameters symbolic: ``"closed"`` uses
    the Fourier closed form (``sinc z = sin z / z``); ``"quadrature"`` uses n-point
    Gauss–Legendre with nodes and weights symmetrised (``s_i = -s_{n-1-i}``, equal weights)
    as 30-digit sympy Floats.
    """
    model = rigid_model(flow, method, n_nodes, tol)
    return model.sympy_field(), model.info


#: Largest residual (sympy operation count) handed to ``simplify`` (it is slow on big sums).
_SIMPLIFY_OPS = 4000


def residual_max(
    flow: StreamFunction, residual: Sequence[sp.Expr], rng: np.random.Generator, n_points: int = 20
) -> tuple[float, list[float] | None]:
    """Max modulus of ``residual`` (sympy expressions in ``x, y, theta`` and the flow's
    parameters) at ``n_points`` random states of the unit cell, parameters substituted,
    evaluated with 30 significant digits (mpmath); returns the maximum and the state where it
    occurs (None when every value is exactly zero)."""

    pars = [flow.symbols[k] for k in flow.param_names]
    f = sp.lambdify((X, Y, THETA, *pars), list(residual), modules="mpmath")
    W = flow.W if isinstance(flow, CellularFlow) else 1.0
    worst, where = 0.0, None
    with mpmath.workdps(30):
        pv = [mpmath.mpf(repr(float(v))) for v in flow.param_values]
        for _ in range(n_points):
            pt = [rng.uniform(-W, W), rng.uniform(-W, W), rng.uniform(0, 2 * math.pi)]
            vals = f(*(mpmath.mpf(repr(float(v))) for v in pt), *pv)
            m = max(float(abs(mpmath.mpmathify(v))) for v in vals)
            if m > worst or where is None:
                worst, where = m, pt
    return worst, where


def _identity_check(
    flow: StreamFunction,
    inv: Involution,
    method: str,
    n_nodes: int | None,
    tol: float,
    rng: np.random.Generator,
) -> CheckResult:
    F, model = symbolic_field(flow, method, n_nodes, tol)
    img = list(inv.symbolic(X, Y, THETA))
    DG = inv.jacobian()
    sub = dict(zip((X, Y, THETA), img, strict=True))
    FG = [e.xreplace(sub) for e in F]
    res = [FG[i] + sum(DG[i, j] * F[j] for j in range(3)) for i in range(3)]
    # screen numerically first (cheap): a counterexample settles it without expanding
    worst, where = residual_max(flow, res, rng)
    bound = 1e-20  # 30-digit evaluation of O(1) terms: rounding is far below this
    if worst <= bound:
        reduced = [sp.expand(r) for r in res]
        if any(r != 0 for r in reduced) and sum(map(sp.count_ops, reduced)) <= _SIMPLIFY_OPS:
            reduced = [sp.simplify(r) for r in reduced]
        if all(r == 0 for r in reduced):
            return CheckResult(
                "identity",
                True,
                0.0,
                0.0,
                "F(GZ) + DG F(Z) reduces to 0 exactly in sympy (flow parameters symbolic)",
                {"model": model, "proof": "sympy"},
            )
    ok = worst <= bound
    msg = (
        f"residual not reduced to 0 symbolically; max |F(GZ) + DG F(Z)| = {worst:.3e} at 20 "
        f"random states (30 digits) {'<=' if ok else '>'} {bound:g}"
    )
    return CheckResult(
        "identity",
        ok,
        worst,
        bound,
        msg,
        {"model": model, "proof": "numeric" if ok else "counterexample", "worst_state": where},
    )


#: Bound of the numeric identity check, relative to the size of its terms: the compiled field
#: is exact to a few ulp, a broken symmetry leaves a residual of the order of the terms.
_NUMERIC_BOUND = 1e-10


def _numeric_identity_check(
    system: Any, model: Any, inv: Involution, states: np.ndarray
) -> CheckResult:
    """``F(G Z) + DG F(Z)`` on the compiled field at ``states (N, d)``, relative to
    ``|F(G Z)| + |DG F(Z)|`` (componentwise maximum)."""
    n = states.shape[0]
    field = model.cfunc()
    pars = np.repeat(system.param_values[:, None], n, axis=1)

    def F(z: np.ndarray) -> np.ndarray:
        kw = {"pars": pars} if pars.size else {}
        return np.asarray(field(np.ascontiguousarray(z.T), **kw)).T

    FG = F(inv.apply(states))
    DGF = np.einsum("nij,nj->ni", inv.jacobian_at(states), F(states))
    res = np.abs(FG + DGF).max(axis=1)
    size = np.maximum(np.abs(FG).max(axis=1) + np.abs(DGF).max(axis=1), 1e-300)
    rel = res / size
    worst = int(np.argmax(rel))
    ok = bool(rel[worst] <= _NUMERIC_BOUND)
    msg = (
        f"max |F(GZ) + DG F(Z)| / (|F(GZ)| + |DG F(Z)|) = {rel[worst]:.3e} at {n} random "
        f"states (compiled field, float64) {'<=' if ok else '>'} {_NUMERIC_BOUND:g}"
    )
    return CheckResult(
        "identity",
        ok,
        float(rel[worst]),
        _NUMERIC_BOUND,
        msg,
        {"proof": "numeric" if ok else "counterexample", "worst_state": states[worst].tolist()},
    )


# ----------------------------------------------------------------------- (b) round trip
def _wrap(d: np.ndarray) -> np.ndarray:
    return (d + math.pi) % (2 * math.pi) - math.pi


def _distance(a: np.ndarray, b: np.ndarray, angle: int | None = 2) -> float:
    """Largest componentwise difference of states, the angle variable (index ``angle``)
    compared modulo 2 pi."""
    d = np.abs(np.asarray(a, float) - np.asarray(b, float))
    if angle is not None:
        a_, b_ = np.asarray(a, float)[..., angle], np.asarray(b, float)[..., angle]
        d[..., angle] = np.abs(_wrap(a_ - b_))
    return float(d.max())


class _RoundTripPass:
    """The engine pass of the round trips: ``T`` forward, ``G``, ``T`` forward again, in
    ``n_seg`` segments per leg on the variational integrator (tangent map of each segment
    restarted at the identity)."""

    def __init__(self, inv: Involution, T: float, n_seg: int, n: int, d: int) -> None:
        self.inv, self.T, self.n_seg, self.d = inv, T, n_seg, d
        self.out: list[dict[str, Any] | None] = [None] * n

    def form(self, model: Any, batch: int | None) -> Any:
        return model.variational(self.d, False, batch, True)

    def advance(self, lanes: Any) -> None:
        st, b, d = lanes.state, lanes.batch, self.d
        dt = self.T / self.n_seg
        segs: list[np.ndarray] = []
        steps: list[np.ndarray] = []
        scale: list[np.ndarray] = []
        eye = np.eye(d).ravel()[:, None]
        for leg in range(2):
            if leg == 1:
                z = st[:d].T.copy()
                segs.append(self.inv.jacobian_at(z))
                st[:d] = self.inv.apply(z).T
                steps.append(np.zeros(b))
                scale.append(np.zeros(b))
            for _ in range(self.n_seg):
                z = st[:d].copy()
                st[d : d + d * d] = eye
                lanes.step(dt)
                segs.append(st[d : d + d * d].T.reshape(b, d, d).copy())
                steps.append(lanes.lane_steps.astype(float))
                scale.append(
                    np.maximum(1.0, np.maximum(np.abs(st[:d]).max(axis=0), np.abs(z).max(axis=0)))
                )
        self._store(lanes, np.stack(segs, 1), np.stack(steps, 1), np.stack(scale, 1))

    def _store(self, lanes: Any, segs: np.ndarray, steps: np.ndarray, scale: np.ndarray) -> None:
        for i in range(lanes.n):
            self.out[int(lanes.members[i])] = {
                "z": lanes.state[: self.d, i].copy(),
                "segs": segs[i],
                "steps": steps[i],
                "scale": scale[i],
            }


def _round_trip_stats(
    r: dict[str, Any],
    z0: np.ndarray,
    inv: Involution,
    T: float,
    n_seg: int,
    tol: float,
    angle: int | None,
) -> dict[str, Any]:
    """Error of one round trip and its first-order bound (module docstring, check b)."""
    segs, steps, scale = r["segs"], r["steps"], r["scale"]
    d = len(r["z"])
    err = _distance(r["z"], inv.apply(np.asarray(z0, float)), angle)
    # tangent map from the start of segment j to the end: products from the right end
    tail = np.eye(d)
    weights = np.zeros(len(segs))
    for j in range(len(segs) - 1, -1, -1):
        tail = tail @ segs[j]
        weights[j] = np.linalg.norm(tail, 2)
    # a local error committed inside segment j is propagated by at most ~||M(t_j -> end)||
    eps = (tol + 2.3e-16) * np.asarray(scale)
    bound = _SAFETY * float(np.sum(np.asarray(steps) * eps * np.maximum(weights, 1.0)))
    leg1 = np.eye(d)
    for S in segs[:n_seg]:
        leg1 = S @ leg1
    lam = math.log(np.linalg.norm(leg1, 2)) / T
    return {
        "error": err,
        "bound": bound,
        "ftle": lam,
        "steps": int(np.sum(steps)),
        "growth": float(weights[0]),
    }


def _round_trip_check(
    model: Any,
    pars: np.ndarray,
    angle: int | None,
    inv: Involution,
    ics: np.ndarray,
    T: float,
    tol: float,
) -> CheckResult:
    n_seg = max(4, math.ceil(T))
    drv = _RoundTripPass(inv, T, n_seg, len(ics), ics.shape[1])
    status, _ = Engine(model, pars, angle=angle).run(ics, drv, label="round trips")
    bad = [i for i, st in enumerate(status) if st != "ok"]
    if bad:
        raise ValueError(
            f"ic: the round trip from start {bad[0]} ({ics[bad[0]].tolist()}) failed "
            f"({status[bad[0]]}); {len(bad)} of {len(status)} starts failed: pass starts whose "
            "orbits stay bounded (ic=...)"
        )
    out = [
        _round_trip_stats(r, z, inv, T, n_seg, tol, angle)
        for r, z in zip(drv.out, ics, strict=True)
    ]
    err = np.array([o["error"] for o in out])
    bnd = np.array([o["bound"] for o in out])
    ratio = err / bnd
    ok = bool(np.all(err <= bnd))
    worst = int(np.argmax(ratio))
    msg = (
        f"{len(out)} round trips of 2 x {T:g} time units: max error/bound = "
        f"{ratio.max():.3g} (error {err[worst]:.3e}, bound {bnd[worst]:.3e}); finite-time "
        f"Lyapunov growth {np.mean([o['ftle'] for o in out]):.3f} per time unit"
    )
    return CheckResult(
        "round_trip",
        ok,
        float(err[worst]),
        float(bnd[worst]),
        msg,
        {
            "errors": err.tolist(),
            "bounds": bnd.tolist(),
            "ftle": [o["ftle"] for o in out],
            "growth": [o["growth"] for o in out],
            "T": T,
            "tol": tol,
        },
    )


# ------------------------------------------------------------------------- (c) section
def _hist(
    xc: np.ndarray, yc: np.ndarray, dr: np.ndarray, member: np.ndarray, n_members: int, bins: int
) -> np.ndarray:
    """Per-member counts ``(n_members, bins * bins * 2)`` over ``[-1, 1)^2 x {-1, +1}``."""
    ix = np.clip(((xc + 1.0) * 0.5 * bins).astype(np.int64), 0, bins - 1)
    iy = np.clip(((yc + 1.0) * 0.5 * bins).astype(np.int64), 0, bins - 1)
    idd = (dr > 0).astype(np.int64)
    flat = (ix * bins + iy) * 2 + idd
    out = np.zeros((n_members, bins * bins * 2))
    np.add.at(out, (member, flat), 1.0)
    return out


def _swap_bins(h: np.ndarray, bins: int) -> np.ndarray:
    """Counts of the swap image ``(x, y) -> (y, x)``: the bin grid is swap-symmetric."""
    return h.reshape(-1, bins, bins, 2).transpose(0, 2, 1, 3).reshape(h.shape)


def _chi2_distance(a: np.ndarray, b: np.ndarray) -> float:
    pa, pb = a / max(a.sum(), 1.0), b / max(b.sum(), 1.0)
    s = pa + pb
    m = s > 0
    return float(np.sum((pa[m] - pb[m]) ** 2 / s[m]))


def _section_coords(W: float, ds: Any, inv: Involution | None) -> tuple[np.ndarray, ...]:
    z = np.stack([ds["x"].values, ds["y"].values, ds["theta"].values], axis=-1)
    if inv is not None:
        z = inv.apply(z)

    return to_cell(z[:, 0], W), to_cell(z[:, 1], W), ds["direction"].values, ds["member"].values


def _section_check(
    flow: StreamFunction,
    inv: Involution,
    angle: float,
    T: float,
    n: int,
    mode: str,
    tol: float,
    method: str,
    n_nodes: int | None,
    bins: int,
    alpha: float,
    n_perm: int,
    rng: np.random.Generator,
    workers: int,
    W: float,
) -> CheckResult:

    # the section must be G-invariant: theta = angle (mod pi) maps onto itself
    probe = inv.apply(np.array([[0.1, 0.2, angle], [0.3, -0.2, angle + math.pi]]))
    dev = np.abs(np.remainder(probe[:, 2] - angle + math.pi / 2, math.pi) - math.pi / 2)
    if dev.max() > 1e-12:
        raise ValueError(
            f"angle={angle!r}: the section theta = angle (mod pi) is not mapped "
            f"onto itself by {inv.name}; use an invariant angle (pi/4 for G)"
        )
    box = (-W, W, -W, W)
    icA = RandomIC(n, seed=int(rng.integers(2**31)), box=box).states(flow)
    fil = RigidFilament(flow, method, n_nodes)
    kw = dict(angle=angle, tol=tol, workers=workers)
    dsA = poincare_section(fil, icA, T, **kw)
    xa, ya, da, ma = _section_coords(W, dsA, None)
    hA = _hist(xa, ya, da, ma, n, bins)
    if mode == "reversed":
        icB = RandomIC(n, seed=int(rng.integers(2**31)), box=box).states(flow)
        dsB = poincare_section(fil, icB, -T, **kw)
        xb, yb, db, mb = _section_coords(W, dsB, inv)
        # image orbit Z'(t') = G Z(-t'): its dtheta'/dt' equals the physical dtheta/dt of the
        # backward crossing (the `direction` variable), so directions carry over unchanged
        hB = _hist(xb, yb, db, mb, n, bins)
        pooled = np.concatenate([hA, hB])
        stat = _chi2_distance(hA.sum(0), hB.sum(0))
        null = np.empty(n_perm)
        for i in range(n_perm):
            p = rng.permutation(2 * n)
            null[i] = _chi2_distance(pooled[p[:n]].sum(0), pooled[p[n:]].sum(0))
        counts = (int(hA.sum()), int(hB.sum()))
    elif mode == "self":
        hG = (
            _swap_bins(hA, bins)
            if inv is SWAP
            else _hist(*_section_coords(W, dsA, inv)[:2], da, ma, n, bins)
        )
        stat = _chi2_distance(hA.sum(0), hG.sum(0))
        null = np.empty(n_perm)
        for i in range(n_perm):
            f = rng.random(n) < 0.5
            a = np.where(f[:, None], hG, hA).sum(0)
            b = np.where(f[:, None], hA, hG).sum(0)
            null[i] = _chi2_distance(a, b)
        counts = (int(hA.sum()), int(hG.sum()))
    else:
        raise ValueError(f"section_mode must be 'reversed' or 'self', got {mode!r}")
    p_value = (1.0 + float(np.sum(null >= stat))) / (n_perm + 1.0)
    ok = p_value > alpha
    msg = (
        f"mode={mode}: chi-square distance {stat:.4g} of {counts[0]} vs {counts[1]} crossings "
        f"({n} members each, T = {T:g}); permutation p = {p_value:.3g} "
        f"{'>' if ok else '<='} alpha = {alpha:g}"
    )
    return CheckResult(
        "section",
        ok,
        p_value,
        alpha,
        msg,
        {
            "statistic": stat,
            "null_median": float(np.median(null)),
            "crossings": counts,
            "mode": mode,
            "bins": bins,
        },
    )


# ---------------------------------------------------------------------------- public
def check_reversibility(
    system: Any,
    involution: Involution | Mapping[str, Any] | Any = None,
    *,
    checks: Sequence[str] | None = None,
    tol: float = 1e-13,
    ic: Any = None,
    n_round_trips: int = 4,
    t_round_trip: float = 10.0,
    angle: float = math.pi / 4,
    section_mode: str = "reversed",
    n_section: int = 32,
    t_section: float = 200.0,
    section_tol: float = 1e-10,
    bins: int = 8,
    alpha: float = 0.01,
    n_permutations: int = 999,
    cell: float | None = None,
    seed: int = 0,
    workers: int = 2,
) -> ReversibilityResult:
    """Check the reversal symmetry ``(t, Z) -> (-t, G Z)`` of a system under an involution.

    Call form: ``check_reversibility(system, involution; ...) -> result`` with
    ``result.passed`` and ``result["identity" | "round_trip" | "section"]``.

    Parameters
    ----------
    system
        A :class:`~chaosfil.systems.System` with a heyoka field (an :class:`~chaosfil.ODE`, the
        :class:`~chaosfil.systems.RigidFilament` or its flow), or a rigid-filament
        :class:`~chaosfil.scene.Scene` (its system and initial states).
    involution = None
        An :class:`Involution`, formulas for every state variable in the state names
        (``{"x": "x", "y": "y", "px": "-px", "py": "-py"}``) or a matrix ``M`` (``G Z = M Z``);
        :func:`involution_of`. ``None`` is the paper's ``G`` (:data:`SWAP`) of the filament
        (required for other systems).
    checks = None
        Which checks to run; ``None``: all three for the filament, ``("identity",
        "round_trip")`` for other systems (``"section"`` is the filament's only).
    tol = 1e-13
        heyoka tolerance of the round trips (the bound scales with it).
    ic = None
        Round-trip initial states ``(N, d)`` (the system's units); ``None``: the scene's first
        ``n_round_trips`` states, or random states in the cell (give them for a system whose
        orbits escape from ``[-cell, cell)^d``).
    n_round_trips = 4, t_round_trip = 10.0
        Number of round trips and the duration ``T`` of each leg (time units of the system).
    angle = pi/4
        Section angle (filament); the section must be mapped onto itself by the involution.
    section_mode = "reversed"
        ``"reversed"`` (forward ensemble vs G-image of a backward ensemble; exact) or ``"self"``
        (forward section vs its own G-image; approximate when ``div F != 0``).
    n_section = 32, t_section = 200.0, section_tol = 1e-10
        Members per ensemble, their duration (L/U0) and tolerance.
    bins = 8
        Bins per axis of the fundamental cell (units of W) for the chi-square distance.
    alpha = 0.01, n_permutations = 999
        Significance level and permutation count of the section test.
    cell = None
        Half-side ``W`` of the box ``[-W, W)`` per state variable (an angle in ``[0, 2 pi)``)
        that holds the random states; for the filament (units L) also the square into which
        crossings are folded for binning, ``None``: ``flow.W`` of a
        :class:`~chaosfil.flows.CellularFlow` (required for other flows; use the flow's true
        period: folding a flow with another period washes out differences, less power);
        ``None`` is 1 for other systems.
    seed = 0
        Seed of the random states and permutations.
    workers = 2
        Threads for the section ensembles.

    Returns
    -------
    ReversibilityResult
        ``checks`` maps each name to a :class:`CheckResult` (``passed``, ``value``, ``bound``,
        ``message``, ``details``); ``passed`` is their conjunction.

    Raises
    ------
    ValueError
        For invalid arguments, a flexible filament, the section check of another system, an
        ``involution`` whose numeric and symbolic forms disagree or that is not an involution.

    Examples
    --------
    The reversing symmetry ``G: (x, y, theta) -> (y, x, pi/2 - theta)`` of Eqs. 3-4, checked
    symbolically (``DG F(Z) = -F(G Z)``):

    >>> import chaosfil as cf
    >>> res = cf.check_reversibility(cf.CellularFlow(0.7), checks=("identity",))
    >>> res.passed, list(res.checks)
    (True, ['identity'])

    The pendulum under momentum reversal, on the compiled field and by round trips:

    >>> pendulum = cf.ODE({"theta": "omega", "omega": "-sin(theta)"})
    >>> res = cf.check_reversibility(pendulum, {"theta": "theta", "omega": "-omega"})
    >>> res.passed, list(res.checks)
    (True, ['identity', 'round_trip'])
    """
    if isinstance(system, Scene):
        if ic is None:
            ic = system.initial_states()[:n_round_trips]
        system = system.system
    system = as_system(system, "check_reversibility")
    if isinstance(system, FlexibleFilament):
        raise ValueError(
            "check_reversibility needs a heyoka vector field (an ODE or a RigidFilament), got "
            f"{system!r}"
        )
    known = ("identity", "round_trip", "section")
    rigid = isinstance(system, RigidFilament)
    if checks is None:
        checks = known if rigid else ("identity", "round_trip")
    if isinstance(checks, str) or not checks or any(c not in known for c in checks):
        raise ValueError(f"checks must be a non-empty list from {known}, got {checks!r}")
    if "section" in checks and not rigid:
        raise ValueError(
            "checks: 'section' is the rigid filament's check (sections theta = angle); for "
            f"{system!r} use checks=('identity', 'round_trip')"
        )
    if involution is None and not rigid:
        raise ValueError(
            "involution is required for a system other than the rigid filament: formulas per "
            f"state variable of {system.names}, a matrix or an Involution, got None"
        )
    inv = SWAP if involution is None else involution_of(system, involution)
    if section_mode not in ("reversed", "self"):
        raise ValueError(f"section_mode must be 'reversed' or 'self', got {section_mode!r}")
    tol, angle = finite_float("tol", tol), finite_float("angle", angle)
    if not 0 < tol <= 1e-2:
        raise ValueError(f"tol must be in (0, 1e-2], got {tol!r}")
    t_round_trip = finite_float("t_round_trip", t_round_trip)
    t_section = finite_float("t_section", t_section)
    if t_round_trip <= 0 or t_section <= 0:
        raise ValueError(
            "t_round_trip and t_section must be > 0 (time units of the system), got "
            f"{t_round_trip!r}, {t_section!r}"
        )
    alpha = finite_float("alpha", alpha)
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    n_round_trips = _opt_int("n_round_trips", n_round_trips)
    n_section = _opt_int("n_section", n_section, 2)
    bins = _opt_int("bins", bins, 1)
    n_permutations = _opt_int("n_permutations", n_permutations, 19)
    rng = np.random.default_rng(seed)
    if cell is not None:
        W = finite_float("cell", cell)
        if W <= 0:
            raise ValueError(f"cell must be > 0 (units of the state), got {cell!r}")
    elif not rigid:
        W = 1.0
    elif isinstance(system.flow, CellularFlow):
        W = system.flow.W
    elif "section" in checks or ic is None:
        raise ValueError(
            "cell (half-side W of the fundamental square, units L) is required "
            f"for a flow other than CellularFlow, got None for {system.flow!r}"
        )
    else:
        W = 1.0
    d, ang = system.dimension, system.angle
    _validate_involution(inv, rng, d, ang)
    if ic is None:
        ic = _random_states(rng, n_round_trips, d, ang, W)
    ics = np.atleast_2d(np.asarray(ic, dtype=float))
    if ics.shape[1] != d or not np.all(np.isfinite(ics)):
        raise ValueError(f"ic must be finite states of shape (N, {d}), got shape {ics.shape}")
    if not rigid:
        return _check_ode(system, inv, checks, tol, ics, t_round_trip, rng, W)
    flow, method, n_nodes = system.flow, system.method, system.n_nodes
    model = rigid_model(flow, method, n_nodes, tol)
    m, n = model.method, model.n_nodes
    out: dict[str, CheckResult] = {}
    if "identity" in checks:
        out["identity"] = _identity_check(flow, inv, m, n_nodes, tol, rng)
    if "round_trip" in checks:
        trip = rigid_model(flow, m, n if m == "quadrature" else None, tol)
        out["round_trip"] = _round_trip_check(
            trip, flow.param_values, ang, inv, ics, t_round_trip, tol
        )
    if "section" in checks:
        out["section"] = _section_check(
            flow,
            inv,
            angle,
            t_section,
            n_section,
            section_mode,
            finite_float("section_tol", section_tol),
            m,
            n_nodes,
            bins,
            alpha,
            n_permutations,
            rng,
            workers,
            W,
        )
    return ReversibilityResult(inv.name, {"flow": repr(flow), "method": m, "n_nodes": n}, out)


def _check_ode(
    system: Any,
    inv: Involution,
    checks: Sequence[str],
    tol: float,
    ics: np.ndarray,
    T: float,
    rng: np.random.Generator,
    W: float,
) -> ReversibilityResult:
    """The identity (numeric) and round-trip checks of a system other than the filament."""
    out: dict[str, CheckResult] = {}
    if "identity" in checks:
        states = _random_states(rng, _IDENTITY_POINTS, system.dimension, system.angle, W)
        out["identity"] = _numeric_identity_check(system, system.model(tol), inv, states)
    if "round_trip" in checks:
        model = system.model(tol)
        out["round_trip"] = _round_trip_check(
            model, system.param_values, system.angle, inv, ics, T, tol
        )
    return ReversibilityResult(inv.name, system.describe(), out)


#: Random states of the numeric identity check.
_IDENTITY_POINTS = 64


def _random_states(
    rng: np.random.Generator, n: int, d: int, angle: int | None, W: float
) -> np.ndarray:
    """``n`` states uniform in ``[-W, W)`` per variable, the angle variable in ``[0, 2 pi)``
    (drawn after the others)."""
    if angle is None:
        return rng.uniform(-W, W, (n, d))
    rest = rng.uniform(-W, W, (n, d - 1))
    return np.insert(rest, angle, rng.uniform(0, 2 * math.pi, n), axis=1)


def _validate_involution(
    inv: Involution, rng: np.random.Generator, d: int = 3, angle: int | None = 2
) -> None:
    """The numeric and symbolic forms must agree and square to the identity (mod 2 pi)."""
    z = _random_states(rng, 5, d, angle, 2.0)
    try:
        gz = np.asarray(inv.apply(z.copy()), dtype=float)
        ggz = np.asarray(inv.apply(gz.copy()), dtype=float)
    except Exception as e:  # user callable
        raise ValueError(f"involution.apply failed on a (5, {d}) array: {e}") from None
    if gz.shape != z.shape:
        raise ValueError(f"involution.apply must map (N, {d}) to (N, {d}), got {gz.shape}")
    if _distance(ggz, z, angle) > 1e-12:
        raise ValueError(f"involution {inv.name!r} is not an involution: G(G(Z)) != Z")
    f = sp.lambdify(inv.symbols, list(inv.symbolic(*inv.symbols)), "numpy")
    sym = np.array([np.broadcast_to(np.asarray(v, float), (5,)) for v in f(*z.T)]).T
    if _distance(sym, gz, angle) > 1e-12:
        raise ValueError(
            f"involution {inv.name!r}: apply and symbolic disagree "
            f"(max difference {_distance(sym, gz, angle):.3g})"
        )
