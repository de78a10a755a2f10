"""Dynamical systems: the first argument of every analysis.

:class:`System` is the protocol of an autonomous ODE ``dZ/dt = F(Z; p)`` that the engine
integrates; :class:`ODE` (any autonomous system, from formulas of :mod:`chaosfil.expressions`
or heyoka pairs), :class:`RigidFilament` (Hu, Chu, Shelley & Zhang, Eqs. 3-4, state
``(x, y, theta)``) and :class:`FlexibleFilament` (no heyoka form) implement it.
:func:`as_system` turns a flow or a list of heyoka pairs into a system. What a system holds
and where it sits among the layers: docs/architecture.md ("Systems").
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import sympy as sp

from chaosfil import limits
from chaosfil._validate import describe, finite_array, integer, real
from chaosfil.expressions import (
    check_expression,
    check_param_name,
    expression_text,
    parse_expression,
)
from chaosfil.flexible import Flexible
from chaosfil.flows import CellularFlow, StreamFunction, flow_from_dict, to_heyoka
from chaosfil.ode_model import OdeModel
from chaosfil.rigid_model import periodic_cell, resolve_method, rigid_model

__all__ = [
    "rigid_filament",
    "System",
    "Symmetry",
    "filament_map",
    "filament_symmetries",
    "screen_filament_maps",
    "ODE",
    "RigidFilament",
    "FlexibleFilament",
    "as_system",
    "ODE_TOL",
    "RIGID_TOL",
]

#: Default integrator tolerance of an :class:`ODE` (heyoka's error control, absolute while
#: ``|Z| < 1`` and relative beyond).
ODE_TOL = 1e-12
#: Default integrator tolerance of a :class:`RigidFilament` (the scenes' default).
RIGID_TOL = 1e-10


@runtime_checkable
class System(Protocol):
    """What the engine and the analyses need of an autonomous ODE ``dZ/dt = F(Z; p)``.

    Attributes
    ----------
    names
        State variable names, in state order.
    units
        The unit of each state variable (text, e.g. ``"L"``, ``"rad"``, ``"1"``).
    params
        Parameter values by name, in ``hy.par`` order.
    angle
        Index of the state variable that is an angle kept in ``[0, 2 pi)``, or None.
    lattice
        Period of the field in the first two state variables (a lattice shift by it maps
        solutions to solutions), or None.
    symmetries
        The :class:`Symmetry` maps (symmetries and reversing symmetries) the system is known
        to have, possibly none.
    default_tol
        The tolerance an analysis uses when none is given.

    Notes
    -----
    Any object with these attributes and methods is a system; docs/architecture.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.systems import System
    >>> isinstance(cf.RigidFilament(cf.CellularFlow(1.0)), System)
    True
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    params: Mapping[str, float]
    angle: int | None
    lattice: float | None
    symmetries: tuple[Symmetry, ...]
    default_tol: float

    @property
    def dimension(self) -> int: ...

    @property
    def param_names(self) -> tuple[str, ...]: ...

    @property
    def param_values(self) -> np.ndarray: ...

    def model(self, tol: float | None = None) -> Any: ...

    def with_params(self, **values: float) -> System: ...

    def describe(self) -> dict[str, Any]: ...


def _resolve_tol(system: System, tol: float | None) -> float:
    t = system.default_tol if tol is None else tol
    return real("tol", t, *limits.TOL, lo_open=True)


def _check_known(kind: str, known: Sequence[str], values: Mapping[str, float]) -> None:
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(
            f"{kind} has no parameter {unknown[0]!r}; its parameters are "
            f"{', '.join(known) or 'none'}"
        )


def _check_flow(flow: Any) -> StreamFunction:
    if not isinstance(flow, StreamFunction):
        raise ValueError(
            f"flow must be a chaosfil StreamFunction (e.g. CellularFlow), got {describe(flow)}"
        )
    return flow


def _flow_with(flow: StreamFunction, values: Mapping[str, float]) -> StreamFunction:
    """``flow`` with some of its parameters changed (validated by the flow itself)."""
    d = flow.to_dict()
    known = [k for k in d if k not in ("kind", "expr", "name", "wavenumber", "amplitude")]
    _check_known("the flow", known, values)
    return flow_from_dict({**d, **values})


# ------------------------------------------------------------------------------ symmetries
@dataclass(frozen=True)
class Symmetry:
    """An affine map ``S Z = A Z + b`` of a system's state that maps solutions to solutions:
    a *symmetry* when ``A F(Z) = F(S Z)``, a *reversing symmetry* (with ``t -> -t``) when
    ``A F(Z) = -F(S Z)`` (Lamb & Roberts, Physica D 112, 1 (1998)).

    Attributes
    ----------
    name
        A label.
    matrix
        ``A``, the linear part, as ``d`` rows of ``d`` numbers.
    offset
        ``b``, in the units of each state variable (an angle's in rad; angles modulo their
        period).
    reversing = False
        True for a reversing symmetry.

    Notes
    -----
    Build one with :meth:`from_formulas` (images in the safe formula language of
    :mod:`chaosfil.expressions`, affine in the state) or :meth:`from_matrix`; a system checks
    the ones it is given (:class:`ODE`). docs/architecture.md ("Systems").

    Examples
    --------
    The symmetry ``(x, y, z) -> (-x, -y, z)`` of the Lorenz equations:

    >>> import numpy as np
    >>> from chaosfil.systems import Symmetry
    >>> s = Symmetry.from_formulas("flip", {"x": "-x", "y": "-y"}, ("x", "y", "z"))
    >>> s.matrix, s.is_linear, s.formula(("x", "y", "z"))
    (((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)), True, '(x, y, z) -> (-x, -y, z)')
    >>> s.apply(np.array([1.0, 2.0, 3.0])).tolist()
    [-1.0, -2.0, 3.0]
    """

    name: str
    matrix: tuple[tuple[float, ...], ...]
    offset: tuple[float, ...]
    reversing: bool = False

    @property
    def is_linear(self) -> bool:
        """True when ``b = 0``."""
        return not any(self.offset)

    def apply(self, Z: Any) -> np.ndarray:
        """``S Z`` for states ``(..., d)``."""
        Z = np.asarray(Z, dtype=float)
        return Z @ np.array(self.matrix).T + np.array(self.offset)

    def formula(self, names: Sequence[str]) -> str:
        """The map as text in the state names, e.g. ``(x, y, z) -> (-x, -y, z)``."""
        images = []
        for row, b in zip(self.matrix, self.offset, strict=True):
            terms = [
                ("" if a == 1 else "-" if a == -1 else f"{a:g}*") + n
                for a, n in zip(row, names, strict=True)
                if a
            ]
            if b:
                terms.append(f"{b:.6g}")
            images.append(" + ".join(terms).replace("+ -", "- ") or "0")
        return f"({', '.join(names)}) -> ({', '.join(images)})"

    def describe(self, names: Sequence[str]) -> str:
        """``name: formula`` (the name alone when it is a formula itself, ``->`` in it), with
        ``(reversing)`` for a reversing symmetry."""
        text = self.name if "->" in self.name else f"{self.name}: {self.formula(names)}"
        return text + (" (reversing)" if self.reversing else "")

    @classmethod
    def from_formulas(
        cls,
        name: str,
        images: Mapping[str, str] | Sequence[str],
        names: Sequence[str],
        reversing: bool = False,
    ) -> Symmetry:
        """The map whose image of each state variable is a formula in the state names
        (numbers and ``pi``; a variable left out of a mapping is unchanged).

        Raises
        ------
        ValueError
            One line naming the variable for a formula outside the language or not affine in
            the state.
        """
        names = tuple(names)
        if isinstance(images, Mapping):
            unknown = sorted(set(images) - set(names))
            if unknown:
                raise ValueError(
                    f"symmetries.{name}: {unknown[0]!r} is not a state variable {names}"
                )
            texts = [images.get(n, n) for n in names]
        else:
            texts = list(images)
            if len(texts) != len(names) or not all(isinstance(t, str) for t in texts):
                raise ValueError(
                    f"symmetries.{name} must give {len(names)} formulas (one per state "
                    f"variable {', '.join(names)}), got {images!r}"
                )
        syms = [sp.Symbol(n, real=True) for n in names]
        zero = dict.fromkeys(syms, 0)
        rows, offset = [], []
        for n, text in zip(names, texts, strict=True):
            field = f"symmetries.{name}.{n}"
            e = parse_expression(text, (), field=field, variables=names)
            row = [sp.diff(e, s) for s in syms]
            if any(r.free_symbols for r in row):
                raise ValueError(f"{field}: {text!r} must be affine in the state (a A Z + b)")
            rows.append(tuple(float(r) for r in row))
            offset.append(float(e.xreplace(zero)))
        return cls(name, tuple(rows), tuple(offset), bool(reversing))

    @classmethod
    def from_matrix(
        cls, name: str, matrix: Any, offset: Any = None, reversing: bool = False
    ) -> Symmetry:
        """The map ``Z -> matrix @ Z + offset`` (``offset`` default 0).

        Raises
        ------
        ValueError
            For a matrix that is not square and finite, or an offset of another length.
        """
        A = finite_array(f"symmetries.{name}", matrix, 2)
        if A.shape[0] != A.shape[1]:
            raise ValueError(f"symmetries.{name} must be a square matrix, got shape {A.shape}")
        b = np.zeros(A.shape[0]) if offset is None else finite_array("offset", offset, 1)
        if b.shape != (A.shape[0],):
            raise ValueError(
                f"symmetries.{name}: offset must have {A.shape[0]} entries, got {b.shape}"
            )
        return cls(
            name,
            tuple(tuple(float(v) for v in r) for r in A),
            tuple(float(v) for v in b),
            bool(reversing),
        )


def _symmetries_of(names: tuple[str, ...], spec: Any) -> tuple[Symmetry, ...]:
    """An :class:`ODE`'s ``symmetries=`` as :class:`Symmetry` objects: a mapping ``{name:
    images}`` (formulas by variable, one formula per variable, or a matrix) or a sequence of
    :class:`Symmetry`."""
    if spec is None:
        return ()
    if isinstance(spec, Mapping):
        out = []
        for name, images in spec.items():
            if isinstance(images, Symmetry):
                out.append(images)
            elif isinstance(images, Mapping) or (
                isinstance(images, Sequence) and images and isinstance(images[0], str)
            ):
                out.append(Symmetry.from_formulas(str(name), images, names))
            else:
                out.append(Symmetry.from_matrix(str(name), images))
    elif isinstance(spec, Sequence) and all(isinstance(s, Symmetry) for s in spec):
        out = list(spec)
    else:
        raise ValueError(
            "symmetries must be a mapping {name: images} (formulas or a matrix) or a sequence "
            f"of chaosfil.Symmetry, got {describe(spec)}"
        )
    d = len(names)
    for s in out:
        if len(s.matrix) != d:
            raise ValueError(
                f"symmetries.{s.name} must act on the {d} state variables, got a "
                f"{len(s.matrix)} x {len(s.matrix)} map"
            )
    return tuple(out)


def _check_symmetries(system: ODE) -> None:
    """Each declared symmetry maps solutions to solutions: ``A F(Z) = +-F(S Z)`` at random
    states (relative 1e-9: the compiled field in float64)."""
    if not system.symmetries:
        return
    d, pv = system.dimension, system.param_values
    field = system.model().cfunc()
    Z = np.random.default_rng(0).standard_normal((8, d))

    def F(Z: np.ndarray) -> np.ndarray:
        flat = np.ascontiguousarray(Z.T)
        out = (
            field(flat, pars=np.repeat(pv[:, None], Z.shape[0], axis=1)) if pv.size else field(flat)
        )
        return np.asarray(out).T

    F0 = F(Z)
    for s in system.symmetries:
        lhs = F0 @ np.array(s.matrix).T
        rhs = F(s.apply(Z)) * (-1.0 if s.reversing else 1.0)
        err = np.abs(lhs - rhs).max(axis=1)
        bad = np.flatnonzero(err > 1e-9 * np.maximum(1.0, np.abs(lhs).max(axis=1)))
        if bad.size:
            kind = "reversing symmetry (A F(Z) = -F(S Z))" if s.reversing else "symmetry"
            raise ValueError(
                f"symmetries.{s.name}: {s.formula(system.names)} is not a {kind} of the "
                f"equations: A F(Z) != {'-' if s.reversing else ''}F(S Z) at "
                f"Z = {np.round(Z[bad[0]], 6).tolist()}"
            )


#: Offsets of the filament maps tried, in units of W (representatives modulo the lattice).
_OFFSETS = (0.0, 0.5, 1.0, 1.5)
#: Relative residual below which the numeric screen keeps a map of the filament.
_SCREEN_TOL = 1e-9


def filament_map(
    R: Any, offset: Sequence[float], sign: int, theta_offset: float, reversing: bool, W: float
) -> Symmetry:
    """The map ``(x, y, theta) -> (R (x, y) + offset W, sign theta + theta_offset)`` of the
    filament's state as a :class:`Symmetry` (``R`` a 2x2 integer matrix, ``offset`` in units
    of the vortex side ``W``, angles in rad), named by its formula in units of W.

    Examples
    --------
    The reversing symmetry ``G`` of Eqs. 3-4:

    >>> from chaosfil.systems import filament_map
    >>> import math
    >>> G = filament_map(((0, 1), (1, 0)), (0.0, 0.0), -1, math.pi / 2, True, 1.0)
    >>> G.describe(("x", "y", "theta"))
    '(x, y, theta) -> (y, x, 0.5 pi - theta) (reversing)'
    """
    R = [[int(v) for v in row] for row in R]
    names = ("x", "y")
    parts = []
    for i in range(2):
        terms = [("" if r == 1 else "-") + names[j] for j, r in enumerate(R[i]) if r]
        if offset[i]:
            terms.append(f"{offset[i]:+g} W".replace("+", "+ ").replace("-", "- ").strip())
        parts.append(" ".join(terms).replace("  ", " "))
    th = ("" if sign == 1 else "-") + "theta"
    if abs(theta_offset) > 1e-12:
        th = f"{theta_offset / math.pi:g} pi {'+' if sign == 1 else '-'} theta"
    matrix = ((*map(float, R[0]), 0.0), (*map(float, R[1]), 0.0), (0.0, 0.0, float(sign)))
    b = (float(offset[0]) * W, float(offset[1]) * W, float(theta_offset))
    name = f"(x, y, theta) -> ({parts[0]}, {parts[1]}, {th})"
    return Symmetry(name, matrix, b, bool(reversing))


def _point_group() -> list[tuple[tuple[tuple[int, int], tuple[int, int]], int, float]]:
    """``(R, s, phi)``: the 8 orthogonal maps of the square and their action on theta."""
    out = []
    for k in range(4):
        a = k * math.pi / 2
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]).round()
        out.append((rot, 1, a))
        b = k * math.pi / 4
        ref = np.array(
            [[math.cos(2 * b), math.sin(2 * b)], [math.sin(2 * b), -math.cos(2 * b)]]
        ).round()
        out.append((ref, -1, 2 * b))
    return [(tuple(tuple(int(v) for v in row) for row in R), s, p) for R, s, p in out]  # type: ignore[misc]


def screen_filament_maps(
    flow: StreamFunction, maps: Sequence[Symmetry], rng: np.random.Generator
) -> list[Symmetry]:
    """The maps of the filament's state that pass the numeric screen ``A F(Z) = +-F(S Z)``
    (relative :data:`_SCREEN_TOL`) at 16 random states of ``[-2W, 2W]^2 x [-pi, pi]``, the
    rigid field of ``flow`` by 24-point Gauss–Legendre quadrature (Eqs. 3-4 of Hu, Chu,
    Shelley & Zhang).

    Examples
    --------
    The translation by ``(W, W)`` maps solutions to solutions, the one by ``(W, 0)`` reverses
    them:

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.systems import filament_map, screen_filament_maps
    >>> flow = cf.CellularFlow(1.0)
    >>> maps = [filament_map(((1, 0), (0, 1)), c, 1, 0.0, False, flow.W)
    ...         for c in ((1.0, 1.0), (1.0, 0.0))]
    >>> [m.name for m in screen_filament_maps(flow, maps, np.random.default_rng(0))]
    ['(x, y, theta) -> (x + 1 W, y + 1 W, theta)']
    """
    W = flow.W  # type: ignore[attr-defined]
    Z = np.column_stack([rng.uniform(-2 * W, 2 * W, (16, 2)), rng.uniform(-math.pi, math.pi, 16)])
    field = rigid_model(flow, "quadrature", 24, 1e-15).cfunc()
    pars = flow.param_values

    def F(Z: np.ndarray) -> np.ndarray:
        flat = np.ascontiguousarray(Z.T)
        p = np.repeat(pars[:, None], flat.shape[1], axis=1)
        return np.asarray(field(flat, pars=p) if flow.param_names else field(flat)).T

    F0 = F(Z)
    scale = float(np.max(np.abs(F0)))
    keep = []
    for c in maps:
        lhs = F0 @ np.array(c.matrix).T
        rhs = F(c.apply(Z))
        if np.max(np.abs(lhs - (-rhs if c.reversing else rhs))) < _SCREEN_TOL * scale:
            keep.append(c)
    return keep


@functools.lru_cache(maxsize=32)
def filament_symmetries(flow: CellularFlow) -> tuple[Symmetry, ...]:
    """The symmetries and reversing symmetries of the rigid filament in ``flow`` with offsets
    in ``{0, W/2, W, 3W/2}^2`` (representatives modulo the lattice), each a map of the square's
    point group carried to the rod's angle, found by :func:`screen_filament_maps`
    (:func:`chaosfil.orbits.flow_symmetries` confirms each on the symbolic field). Angle
    offsets modulo pi; the identity first.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.systems import filament_symmetries
    >>> syms = filament_symmetries(cf.CellularFlow(1.0))
    >>> len(syms), sum(s.reversing for s in syms), syms[0].name
    (32, 16, '(x, y, theta) -> (x, y, theta)')
    """
    cands = [
        filament_map(R, (cx, cy), s, phi, rev, flow.W)
        for (R, s, phi), cx, cy in itertools.product(_point_group(), _OFFSETS, _OFFSETS)
        for rev in (False, True)
    ]
    unique: dict[tuple, Symmetry] = {}
    for c in screen_filament_maps(flow, cands, np.random.default_rng(20261215)):
        key = (c.matrix, c.offset[:2], round(math.remainder(c.offset[2], math.pi), 12), c.reversing)
        unique.setdefault(key, c)
    return tuple(unique.values())


# ---------------------------------------------------------------------------------------- ODE
class ODE:
    """An autonomous ODE ``dZ/dt = F(Z; p)`` in its own units.

    Parameters
    ----------
    equations
        Either a mapping ``{state name: formula}`` in the safe language of
        :mod:`chaosfil.expressions` (numbers, the state names, the parameters, ``pi``, ``E``,
        ``+ - * / **`` and ``sin cos tan exp log sqrt sinh cosh tanh``; text is parsed, never
        evaluated), or a sequence of heyoka ``(variable, expression)`` pairs whose parameters
        are ``hy.par[i]`` in the order of ``params``.
    params = None
        Parameter values by name (reals in :data:`chaosfil.limits.PARAM`).
    angle = None
        Name of a state variable that is an angle (kept in ``[0, 2 pi)`` during integration).
    units = None
        The unit of each state variable (default ``"1"``: dimensionless).
    symmetries = None
        Known symmetries: a mapping ``{name: images}``, the images the new value of each
        state variable as a formula in the state (``{"x": "-x", "y": "-y"}``; a variable left
        out is unchanged), or a square matrix; or a sequence of :class:`Symmetry` (also
        reversing ones). Each is checked against the equations (:class:`Symmetry`).
    tol = 1e-12
        Default integrator tolerance (:data:`chaosfil.limits.TOL`).

    Raises
    ------
    ValueError
        One line naming the equation or parameter for a formula outside the language, an
        unknown name, a parameter out of range or an empty system; naming the symmetry for
        one that is not affine or does not map solutions to solutions.

    Notes
    -----
    Integrated by heyoka's Taylor method (Biscani & Izzo 2021, MNRAS 504, 2614); the system's
    compiled forms are cached by structure, so :meth:`with_params` compiles nothing.

    Examples
    --------
    The Lorenz system (Lorenz 1963), parameters by name:

    >>> import chaosfil as cf
    >>> lorenz = cf.ODE({"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"},
    ...                 params={"sigma": 10.0, "rho": 28.0, "beta": 8 / 3})
    >>> lorenz.names, lorenz.param_names
    (('x', 'y', 'z'), ('sigma', 'rho', 'beta'))
    >>> lorenz.with_params(rho=24.0).params["rho"]
    24.0
    >>> cf.ODE(lorenz.equations, params=lorenz.params,
    ...        symmetries={"flip": {"x": "-x", "y": "-y"}}).describe()["system_symmetries"]
    'flip: (x, y, z) -> (-x, -y, z)'
    >>> cf.ODE({"x": "__import__('os')"})
    Traceback (most recent call last):
    ...
    ValueError: equations.x: "__import__('os')" is not allowed: only sin, cos, ... may be called
    """

    def __init__(
        self,
        equations: Mapping[str, Any] | Sequence[tuple[Any, Any]],
        params: Mapping[str, float] | None = None,
        *,
        angle: str | None = None,
        units: Sequence[str] | None = None,
        symmetries: Any = None,
        tol: float = ODE_TOL,
    ) -> None:
        params = {} if params is None else params
        if not isinstance(params, Mapping):
            raise ValueError(f"params must be a mapping of name to value, got {describe(params)}")
        if isinstance(equations, Mapping):
            self._init_formulas(equations, params)
        else:
            self._init_pairs(equations, params)
        self.params: dict[str, float] = {
            k: real(f"params.{k}", v, *limits.PARAM) for k, v in params.items()
        }
        self.default_tol = real("tol", tol, *limits.TOL, lo_open=True)
        if angle is not None and angle not in self.names:
            raise ValueError(f"angle must be one of the state names {self.names}, got {angle!r}")
        self.angle: int | None = None if angle is None else self.names.index(angle)
        self.lattice: float | None = None
        u = ("1",) * len(self.names) if units is None else tuple(units)
        if len(u) != len(self.names) or not all(isinstance(s, str) and s for s in u):
            raise ValueError(
                f"units must be {len(self.names)} non-empty strings (one per state variable), "
                f"got {units!r}"
            )
        self.units: tuple[str, ...] = u
        self.symmetries: tuple[Symmetry, ...] = _symmetries_of(self.names, symmetries)
        _check_symmetries(self)

    def _init_formulas(self, equations: Mapping[str, Any], params: Mapping[str, float]) -> None:
        if not equations:
            raise ValueError("equations must give at least one state variable")
        names = tuple(check_param_name(n, "state variable", ()) for n in equations)
        pnames = [check_param_name(p, "parameter", names) for p in params]
        self.names = names
        self._sympy = tuple(
            parse_expression(f, pnames, field=f"equations.{n}", variables=names)
            if isinstance(f, str)
            else _sympy_formula(f, pnames, n, names)
            for n, f in equations.items()
        )
        self._pairs: tuple[tuple[Any, Any], ...] | None = None
        self._text = tuple(expression_text(e) for e in self._sympy)

    def _init_pairs(self, pairs: Sequence[tuple[Any, Any]], params: Mapping[str, float]) -> None:
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        try:
            pairs = [(v, e) for v, e in pairs]
        except (TypeError, ValueError):
            raise ValueError(
                "equations must be a mapping {name: formula} or a sequence of heyoka "
                f"(variable, expression) pairs, got {describe(pairs)}"
            ) from None
        if not pairs:
            raise ValueError("equations must give at least one state variable")
        for v, e in pairs:
            if not isinstance(v, hy.expression) or not isinstance(e, hy.expression | float | int):
                raise ValueError(
                    "equations must be heyoka (variable, expression) pairs, got "
                    f"({describe(v)}, {describe(e)})"
                )
        self.names = tuple(str(v) for v, _ in pairs)
        for p in params:
            check_param_name(p, "parameter", self.names)
        rhs = [hy.expression(e) for _, e in pairs]
        used = sorted(int(str(q)[1:]) for q in hy.get_params(rhs))
        if used and used[-1] >= len(params):
            raise ValueError(
                f"the equations use hy.par[{used[-1]}], but params names {len(params)} "
                "parameter(s): give one name per hy.par index, in index order"
            )
        stray = sorted(set(hy.get_variables(rhs)) - set(self.names))
        if stray:
            raise ValueError(
                f"the equations use variables {stray} that are not state variables "
                f"{list(self.names)}"
            )
        self._sympy = None
        self._pairs = tuple((v, e) for (v, _), e in zip(pairs, rhs, strict=True))
        self._text = tuple(str(e) for _, e in self._pairs)

    # -- the System protocol
    @property
    def dimension(self) -> int:
        """Number of state variables."""
        return len(self.names)

    @property
    def equations(self) -> dict[str, str] | list[tuple[Any, Any]]:
        """The equations as given: ``{name: formula}`` (the parsed formulas' text) or the
        heyoka pairs."""
        if self._pairs is not None:
            return list(self._pairs)
        return dict(zip(self.names, self._text, strict=True))

    @property
    def param_names(self) -> tuple[str, ...]:
        """Parameter names in ``hy.par`` order."""
        return tuple(self.params)

    @property
    def param_values(self) -> np.ndarray:
        """Parameter values (float64) in :attr:`param_names` order."""
        return np.array(list(self.params.values()), dtype=float)

    def heyoka_field(self) -> tuple[list[Any], list[Any]]:
        """The heyoka state variables and right-hand sides, parameters as ``hy.par[i]``."""
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        if self._pairs is not None:
            return [v for v, _ in self._pairs], [e for _, e in self._pairs]
        xs = list(hy.make_vars(*self.names)) if len(self.names) > 1 else [hy.make_vars(*self.names)]
        syms = {sp.Symbol(n, real=True): v for n, v in zip(self.names, xs, strict=True)}
        syms.update({sp.Symbol(p, real=True): hy.par[i] for i, p in enumerate(self.params)})
        return xs, [to_heyoka(e, syms) for e in self._sympy]

    def model(self, tol: float | None = None) -> Any:
        """The engine's model of this system at ``tol`` (default :attr:`default_tol`), cached
        by structure and tolerance."""

        variables, exprs = self.heyoka_field()
        return OdeModel.of(variables, exprs, len(self.params), _resolve_tol(self, tol))

    def with_params(self, **values: float) -> ODE:
        """The same system with some parameters changed (nothing is recompiled).

        Raises ``ValueError`` for a name the system does not have, or a declared symmetry
        that the new values break.
        """
        new = object.__new__(ODE)
        new.__dict__.update(self.__dict__)
        _check_known("the ODE", self.param_names, values)
        new.params = {
            k: real(f"params.{k}", values.get(k, v), *limits.PARAM) for k, v in self.params.items()
        }
        _check_symmetries(new)
        return new

    def describe(self) -> dict[str, Any]:
        """A netCDF-safe description (``system_*`` attributes of results)."""
        return {
            "system_kind": "ode",
            "system_names": ",".join(self.names),
            "system_equations": "; ".join(
                f"d{n}/dt = {t}" for n, t in zip(self.names, self._text, strict=True)
            ),
            "system_params": ", ".join(f"{k}={v!r}" for k, v in self.params.items()),
            **_symmetry_attrs(self),
        }

    def __repr__(self) -> str:
        eqs = ", ".join(f"{n!r}: {t!r}" for n, t in zip(self.names, self._text, strict=True))
        ps = f", params={self.params!r}" if self.params else ""
        return f"ODE({{{eqs}}}{ps})"


def _symmetry_attrs(system: Any) -> dict[str, str]:
    """``system_symmetries``: each symmetry's :meth:`Symmetry.describe`, joined by ``"; "``
    (absent when there is none)."""
    if not system.symmetries:
        return {}
    return {"system_symmetries": "; ".join(s.describe(system.names) for s in system.symmetries)}


def _sympy_formula(f: Any, pnames: Sequence[str], name: str, names: Sequence[str]) -> sp.Expr:
    return check_expression(f, pnames, field=f"equations.{name}", variables=names)


class _FilamentSystem:
    """What the rigid and flexible filaments share: the state ``(x, y, theta)`` and the
    flow's parameters."""

    names = ("x", "y", "theta")
    units = ("L", "L", "rad")
    angle = 2
    default_tol = RIGID_TOL
    flow: StreamFunction

    @property
    def dimension(self) -> int:
        """Number of state variables (3)."""
        return 3

    @property
    def params(self) -> dict[str, float]:
        """The flow's parameters (``gamma``, and ``eps, xi, alpha, beta`` when perturbed)."""
        return dict(self.flow.params)

    @property
    def param_names(self) -> tuple[str, ...]:
        """The flow's parameter names, in ``hy.par`` order."""
        return self.flow.param_names

    @property
    def param_values(self) -> np.ndarray:
        """The flow's parameter values, in :attr:`param_names` order."""
        return self.flow.param_values


# ---------------------------------------------------------------------------- rigid filament
class RigidFilament(_FilamentSystem):
    """The rigid filament of length L in a steady stream-function flow.

    State ``(x, y, theta)``: centre in units of L, orientation in radians (kept in
    ``[0, 2 pi)``); time in L/U0. The field is Eqs. 3-4 of Hu, Chu, Shelley & Zhang (slender-body
    theory of a rod in a cellular Stokes flow), its rod average ``H`` in closed form or by
    Gauss–Legendre quadrature (docs/model.md).

    Parameters
    ----------
    flow
        The background flow (:class:`~chaosfil.CellularFlow` or any
        :class:`~chaosfil.StreamFunction`).
    method = "auto"
        ``"closed"``, ``"quadrature"`` or ``"auto"`` (closed form where ``Phi`` is a finite sum
        of Fourier modes).
    n_nodes = None
        Gauss–Legendre nodes; ``None`` picks the smallest count whose error bound is below the
        tolerance. Ignored by the closed form.

    Notes
    -----
    The compiled forms are those of :func:`chaosfil.rigid_model.rigid_model`, cached by flow
    structure, so :meth:`with_params` (e.g. another ``gamma``) compiles nothing.

    Examples
    --------
    >>> import chaosfil as cf
    >>> fil = cf.RigidFilament(cf.CellularFlow(1.0))
    >>> fil.names, fil.units, fil.lattice, len(fil.symmetries)
    (('x', 'y', 'theta'), ('L', 'L', 'rad'), 2.0, 32)
    >>> fil.with_params(gamma=0.5).flow
    CellularFlow(gamma=0.5)
    """

    def __init__(
        self, flow: StreamFunction, method: str = "auto", n_nodes: int | None = None
    ) -> None:
        self.flow = _check_flow(flow)
        self.method = resolve_method(flow, method)
        self.n_nodes = None if n_nodes is None else integer("n_nodes", n_nodes, *limits.N_NODES)
        self.lattice = periodic_cell(flow)

    @property
    def symmetries(self) -> tuple[Symmetry, ...]:
        """The filament's symmetries and reversing symmetries in a :class:`CellularFlow`
        (:func:`filament_symmetries`, computed on first use), none in another flow."""
        return filament_symmetries(self.flow) if isinstance(self.flow, CellularFlow) else ()

    def model(self, tol: float | None = None) -> Any:
        """The cached :class:`~chaosfil.rigid_model.RigidModel` at ``tol``."""

        return rigid_model(self.flow, self.method, self.n_nodes, _resolve_tol(self, tol))

    def with_params(self, **values: float) -> RigidFilament:
        """The filament in the same flow with some flow parameters changed."""
        return RigidFilament(_flow_with(self.flow, values), self.method, self.n_nodes)

    def describe(self) -> dict[str, Any]:
        return {
            "system_kind": "rigid_filament",
            "system_names": ",".join(self.names),
            "system_flow": repr(self.flow),
            "system_method": self.method,
            **({} if self.lattice is None else {"system_lattice": self.lattice}),
            **_symmetry_attrs(self),
        }

    def __repr__(self) -> str:
        return f"RigidFilament({self.flow!r}, method={self.method!r})"


# ------------------------------------------------------------------------- flexible filament
class FlexibleFilament(_FilamentSystem):
    """The flexible filament (Tornberg & Shelley 2004 model) in a steady flow.

    It is integrated by the numba solver of :mod:`chaosfil.flexible`, not by heyoka, so it
    serves the analyses of trajectories (centre of mass, mean orientation), MSD, classification
    and exits; :meth:`model` refuses the heyoka-based ones (Lyapunov spectra, sections, orbits)
    in one line.

    Parameters
    ----------
    flow
        The background flow.
    eta, n = 101, dt = None, adapt = True, scheme = "bdf2", trig = "vector"
        The filament's flexibility, grid, time step and solver, as in
        :class:`chaosfil.Flexible` (validated there).

    Examples
    --------
    >>> import chaosfil as cf
    >>> cf.FlexibleFilament(cf.CellularFlow(1.0), eta=100.0).names
    ('x', 'y', 'theta')
    """

    def __init__(
        self,
        flow: StreamFunction,
        eta: float,
        n: int = 101,
        dt: float | None = None,
        adapt: bool = True,
        scheme: str = "bdf2",
        trig: str = "vector",
    ) -> None:
        self.flow = _check_flow(flow)
        self.filament = Flexible(eta, n=n, dt=dt, adapt=adapt, scheme=scheme, trig=trig)
        self.lattice: float | None = None
        self.symmetries: tuple[Symmetry, ...] = ()

    def model(self, tol: float | None = None) -> Any:
        raise ValueError(
            "a flexible filament has no heyoka vector field: this analysis needs a rigid "
            "filament (Rigid(), RigidFilament) or an ODE; trajectories, MSD, classification and "
            "exits of a flexible filament run through chaosfil.run"
        )

    def with_params(self, **values: float) -> FlexibleFilament:
        """The filament in the same flow with some flow parameters changed."""
        f = self.filament
        flow = _flow_with(self.flow, values)
        return FlexibleFilament(flow, f.eta, f.n, f.dt, f.adapt, f.scheme, f.trig)

    def describe(self) -> dict[str, Any]:
        return {
            "system_kind": "flexible_filament",
            "system_names": ",".join(self.names),
            "system_flow": repr(self.flow),
            "system_eta": self.filament.eta,
            "system_n": self.filament.n,
            "system_scheme": self.filament.scheme,
        }

    def __repr__(self) -> str:
        return f"FlexibleFilament({self.flow!r}, eta={self.filament.eta!r}, n={self.filament.n})"


# ----------------------------------------------------------------------------------- coercion
def as_system(obj: Any, analysis: str = "this analysis") -> System:
    """``obj`` as a :class:`System`: a system as it is, a flow as its
    :class:`RigidFilament`, a sequence of heyoka ``(variable, expression)`` pairs as an
    :class:`ODE` without named parameters.

    Raises
    ------
    ValueError
        Naming ``analysis`` and what it accepts, for anything else.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.systems import as_system
    >>> as_system(cf.CellularFlow(1.0))
    RigidFilament(CellularFlow(gamma=1.0), method='closed')
    """
    if isinstance(obj, ODE | RigidFilament | FlexibleFilament):
        return obj
    if isinstance(obj, StreamFunction):
        return RigidFilament(obj)
    if isinstance(obj, Sequence) and not isinstance(obj, str) and obj:
        return ODE(obj)
    if isinstance(obj, System):
        return obj
    raise ValueError(
        f"{analysis} takes a system (chaosfil.ODE, chaosfil.RigidFilament, a flow, or a list "
        f"of heyoka (variable, expression) pairs), got {describe(obj)}"
    )


def rigid_filament(
    obj: Any, analysis: str, flow_type: type[StreamFunction] = StreamFunction
) -> RigidFilament:
    """``obj`` as a :class:`RigidFilament` in a flow of ``flow_type`` (a flow stands for its
    filament), for an analysis of the rigid filament only.

    Raises
    ------
    ValueError
        One line naming ``analysis``, what it takes and what it received.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.systems import rigid_filament
    >>> rigid_filament(cf.CellularFlow(1.0), "periodic_orbit").method
    'closed'
    """
    system = as_system(obj, analysis)
    if not isinstance(system, RigidFilament) or not isinstance(system.flow, flow_type):
        raise ValueError(
            f"{analysis} takes the rigid filament in a {flow_type.__name__} (RigidFilament or "
            f"the flow itself), got {system!r}"
        )
    return system
