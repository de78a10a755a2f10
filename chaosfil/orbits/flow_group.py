"""Symmetries and reversing symmetries of the rigid-filament dynamics in a cellular flow.

A map ``S: (x, y, theta) -> (R r + c W, s theta + phi)`` with ``R`` in the dihedral group of the
square (rotations by multiples of pi/2 and reflections across axes and diagonals), ``c`` an
offset in units of the vortex side ``W``, and the rod's direction carried along by ``R``
(``s = det R``) is a *symmetry* of ``Zdot = F(Z)`` when ``DS F(Z) = F(S Z)`` and a *reversing
symmetry* when ``DS F(Z) = -F(S Z)`` (Lamb & Roberts 1998). Angles are modulo pi: a rod at
``theta`` and at ``theta + pi`` is the same rod.

:func:`flow_symmetries` finds them for a :class:`~chaosfil.flows.CellularFlow`: the candidates
that pass the numeric screen of the system layer (:func:`chaosfil.systems.filament_symmetries`,
the compiled field at random states; they are the :class:`~chaosfil.RigidFilament`'s
``symmetries``), each confirmed on the symbolic field
(:func:`chaosfil.chaos.reversibility.symbolic_field`) evaluated with 30 digits at other random
states; the pure translations among them are the lattice of :func:`lattice_vectors`.

Reference: J. S. W. Lamb and J. A. G. Roberts, "Time-reversal symmetry in dynamical systems: a
survey", Physica D 112, 1 (1998), doi:10.1016/S0167-2789(97)00199-1.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from chaosfil.chaos.reversibility import (
    THETA,
    Involution,
    check_reversibility,
    residual_max,
    symbolic_field,
)
from chaosfil.flows import CellularFlow, X, Y
from chaosfil.systems import Symmetry, filament_map, filament_symmetries, screen_filament_maps

__all__ = ["FlowSymmetry", "flow_symmetries", "lattice_vectors", "reversing_involutions"]

#: Residual (30-digit evaluation) below which the symbolic confirmation accepts a map.
_CONFIRM_TOL = 1e-20


@dataclass(frozen=True)
class FlowSymmetry:
    """``S: (x, y, theta) -> (R (x, y) + offset W, sign theta + theta_offset)``.

    Attributes
    ----------
    R
        The 2x2 orthogonal matrix (integer entries).
    offset
        Translation in units of W.
    sign, theta_offset
        Action on the orientation: ``theta -> sign * theta + theta_offset`` (rad, modulo pi).
    reversing
        True for a reversing symmetry (``DS F = -F o S``), False for a symmetry.
    W
        Vortex side of the flow it was found for (units L).

    Notes
    -----
    Offsets in units of W, angles in rad; reversing symmetries after Lamb & Roberts, Physica D 112,
    1 (1998); docs/periodic_orbits.md.

    Examples
    --------
    The reversing symmetry ``G: (x, y, theta) -> (y, x, pi/2 - theta)`` of Eqs. 3-4:

    >>> import math
    >>> import numpy as np
    >>> from chaosfil.orbits import FlowSymmetry
    >>> G = FlowSymmetry(R=((0, 1), (1, 0)), offset=(0.0, 0.0), sign=-1,
    ...                  theta_offset=math.pi / 2, reversing=True, W=1.0)
    >>> np.round(G.apply(np.array([0.1, 0.2, 0.3])), 6).tolist(), G.is_involution
    ([0.2, 0.1, 1.270796], True)
    """

    R: tuple[tuple[int, int], tuple[int, int]]
    offset: tuple[float, float]
    sign: int
    theta_offset: float
    reversing: bool
    W: float

    @property
    def matrix(self) -> np.ndarray:
        """``R`` as a float array."""
        return np.array(self.R, dtype=float)

    @property
    def jacobian(self) -> np.ndarray:
        """``DS``, the 3x3 linear part."""
        out = np.zeros((3, 3))
        out[:2, :2] = self.matrix
        out[2, 2] = self.sign
        return out

    @property
    def is_translation(self) -> bool:
        """True when ``S`` only translates (``R = I``, theta unchanged modulo pi)."""
        return (
            self.R == ((1, 0), (0, 1))
            and self.sign == 1
            and abs(math.remainder(self.theta_offset, math.pi)) < 1e-12
        )

    @property
    def is_involution(self) -> bool:
        """True when ``S o S`` is the identity (angles modulo pi)."""
        z = np.array([[0.123, -0.456, 0.789]])
        zz = self.apply(self.apply(z))
        return bool(
            np.allclose(zz[:, :2], z[:, :2], atol=1e-12)
            and abs(math.remainder(zz[0, 2] - z[0, 2], math.pi)) < 1e-12
        )

    def apply(self, Z: np.ndarray) -> np.ndarray:
        """``S Z`` for states ``(..., 3)``."""
        Z = np.asarray(Z, dtype=float)
        out = np.empty_like(Z)
        out[..., :2] = Z[..., :2] @ self.matrix.T + np.asarray(self.offset) * self.W
        out[..., 2] = self.sign * Z[..., 2] + self.theta_offset
        return out

    def preserves_section(self, angle: float) -> bool:
        """True when ``S`` maps the section ``theta = angle (mod pi)`` onto itself."""
        return abs(math.remainder(self.sign * angle + self.theta_offset - angle, math.pi)) < 1e-12

    def involution(self, flow: CellularFlow) -> Any:
        """This map as a :class:`chaosfil.chaos.reversibility.Involution` of ``flow`` (offsets in
        units of the flow's ``W``, 30 digits), for :func:`chaosfil.check_reversibility`."""

        R = [[int(v) for v in row] for row in self.R]
        # gamma as its shortest decimal, as the 30-digit identity check substitutes it
        off = [sp.Rational(v) / sp.Float(repr(flow.gamma), 30) for v in self.offset]
        phi = sp.Rational(round(4 * self.theta_offset / math.pi), 4) * sp.pi

        def symbolic(x: Any, y: Any, t: Any) -> tuple[Any, Any, Any]:
            return (
                R[0][0] * x + R[0][1] * y + off[0],
                R[1][0] * x + R[1][1] * y + off[1],
                self.sign * t + phi,
            )

        return Involution(self.describe(), self.apply, symbolic)

    def describe(self) -> str:
        """A readable formula, e.g. ``(x, y, theta) -> (y, x + W, pi/2 - theta)``."""
        names = ("x", "y")
        parts = []
        for i in range(2):
            terms = [("" if r == 1 else "-") + names[j] for j, r in enumerate(self.R[i]) if r]
            c = self.offset[i]
            if c:
                terms.append(f"{c:+g} W".replace("+", "+ ").replace("-", "- ").strip())
            parts.append(" ".join(terms).replace("  ", " "))
        th = ("" if self.sign == 1 else "-") + "theta"
        phi = self.theta_offset
        if abs(phi) > 1e-12:
            th = f"{phi / math.pi:g} pi {'+' if self.sign == 1 else '-'} theta"
        kind = "reversing" if self.reversing else "symmetry"
        return f"{kind}: (x, y, theta) -> ({parts[0]}, {parts[1]}, {th})"


def _flow_symmetry(s: Symmetry, W: float) -> FlowSymmetry:
    """A map of :func:`chaosfil.systems.filament_map` (offsets, multiples of W/2, in L) as a
    :class:`FlowSymmetry`."""
    m = s.matrix
    R = ((int(m[0][0]), int(m[0][1])), (int(m[1][0]), int(m[1][1])))
    off = (round(2 * s.offset[0] / W) / 2, round(2 * s.offset[1] / W) / 2)
    return FlowSymmetry(R, off, int(m[2][2]), s.offset[2], s.reversing, W)


def _confirm(flow: CellularFlow, c: FlowSymmetry, rng: np.random.Generator) -> bool:
    """The identity ``DS F(Z) = +-F(S Z)`` on the symbolic field, 30 digits, fresh states."""

    F, _ = symbolic_field(flow, method="auto", tol=1e-14)
    R, W = c.matrix, sp.Symbol("_W")
    # offsets are exact binary fractions and theta offsets multiples of pi/4: keep them exact
    off = [sp.Rational(v) for v in c.offset]
    phi = sp.Rational(round(4 * c.theta_offset / math.pi), 4) * sp.pi
    img = [
        int(R[0, 0]) * X + int(R[0, 1]) * Y + off[0] * W,
        int(R[1, 0]) * X + int(R[1, 1]) * Y + off[1] * W,
        c.sign * THETA + phi,
    ]
    gamma = flow.symbols["gamma"]
    moved = [f.xreplace({X: img[0], Y: img[1], THETA: img[2]}).xreplace({W: 1 / gamma}) for f in F]
    DS = c.jacobian
    sig = -1 if c.reversing else 1
    residual = [sum(int(DS[i, j]) * F[j] for j in range(3)) - sig * moved[i] for i in range(3)]
    worst, _ = residual_max(flow, residual, rng, n_points=6)
    return worst < _CONFIRM_TOL


@functools.lru_cache(maxsize=32)
def _find(flow: CellularFlow) -> tuple[FlowSymmetry, ...]:
    rng = np.random.default_rng(20261215)
    found = [_flow_symmetry(s, flow.W) for s in filament_symmetries(flow)]
    return tuple(c for c in found if _confirm(flow, c, rng))


def flow_symmetries(flow: CellularFlow) -> list[FlowSymmetry]:
    """All symmetries and reversing symmetries of the rigid field with offsets in
    ``{0, W/2, W, 3W/2}^2`` (representatives; compose with :func:`lattice_vectors` for the rest).

    Parameters
    ----------
    flow
        A :class:`~chaosfil.flows.CellularFlow` (perturbed or not).

    Returns
    -------
    list of FlowSymmetry
        Each confirmed on the symbolic field; the identity is included.

    Notes
    -----
    Offsets in units of W; each candidate is confirmed symbolically on the field of Eqs. 3-4 (Lamb &
    Roberts 1998); docs/periodic_orbits.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.orbits import flow_symmetries
    >>> syms = flow_symmetries(cf.CellularFlow(1.0))
    >>> len(syms), sum(s.reversing for s in syms)
    (32, 16)
    """
    if not isinstance(flow, CellularFlow):
        raise ValueError(
            f"flow_symmetries needs a chaosfil.CellularFlow (its vortex side W sets "
            f"the lattice), got {type(flow).__name__}"
        )
    return list(_find(flow))


@functools.lru_cache(maxsize=32)
def _lattice(flow: CellularFlow) -> tuple[tuple[int, int], ...]:
    cands = [
        filament_map(((1, 0), (0, 1)), (float(p), float(q)), 1, 0.0, False, flow.W)
        for p, q in itertools.product(range(-8, 9), repeat=2)
    ]
    found = screen_filament_maps(flow, cands, np.random.default_rng(7))
    return tuple(sorted((round(c.offset[0] / flow.W), round(c.offset[1] / flow.W)) for c in found))


def lattice_vectors(flow: CellularFlow) -> np.ndarray:
    """Integer pairs ``(p, q)``, ``|p|, |q| <= 8``, whose translation by ``(p W, q W)`` is a
    symmetry of the field, shape ``(n, 2)``: the lattice that orbits may close up to (for the
    unperturbed flow, ``p + q`` even: generated by ``(1, 1)`` and ``(2, 0)``).

    Notes
    -----
    Integer multiples of W; translations that leave the field of Eqs. 3-4 unchanged
    (docs/periodic_orbits.md).

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.orbits import lattice_vectors
    >>> v = lattice_vectors(cf.CellularFlow(1.0))
    >>> [2, 0] in v.tolist(), [1, 0] in v.tolist()     # (2W, 0) leaves the field unchanged
    (True, False)
    """
    if not isinstance(flow, CellularFlow):
        raise ValueError(
            f"lattice_vectors needs a chaosfil.CellularFlow, got {type(flow).__name__}"
        )
    return np.array(_lattice(flow), dtype=int)


def reversing_involutions(
    flow: CellularFlow, section_angle: float = math.pi / 4
) -> list[FlowSymmetry]:
    """Reversing symmetries that are involutions and map the section onto itself, each a
    reflection whose fixed line meets the section (the families DeVogelaere's method uses);
    each is confirmed by the identity check of :func:`chaosfil.check_reversibility`.

    Notes
    -----
    Offsets in units of W, ``section_angle`` in rad; the involutions of DeVogelaere's method (1958;
    Roberts & Quispel 1992); docs/periodic_orbits.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.orbits import reversing_involutions
    >>> invs = reversing_involutions(cf.CellularFlow(1.0))
    >>> all(g.reversing and g.is_involution for g in invs)
    True
    """
    return list(_involutions(flow, float(section_angle)))


@functools.lru_cache(maxsize=32)
def _involutions(flow: CellularFlow, angle: float) -> tuple[FlowSymmetry, ...]:
    out = []
    for c in flow_symmetries(flow):
        if (
            c.reversing
            and c.is_involution
            and c.sign == -1
            and c.preserves_section(angle)
            and _fixed_line(c, angle) is not None
        ):
            res = check_reversibility(flow, c.involution(flow), checks=("identity",))
            if res.passed:
                out.append(c)
    return tuple(out)


def _fixed_line(c: FlowSymmetry, angle: float) -> tuple[np.ndarray, np.ndarray] | None:
    """``(point, direction)`` of ``Fix(S)`` on the section plane (units L), or None."""
    th = c.sign * angle + c.theta_offset
    if abs(math.remainder(th - angle, math.pi)) > 1e-12:
        return None
    R = c.matrix
    w, v = np.linalg.eig(R)
    if not np.any(np.isclose(w, 1.0)):
        return None
    d = np.real(v[:, np.argmin(np.abs(w - 1.0))])
    off = np.asarray(c.offset) * c.W
    # (R - I) r = -off has solutions iff off is orthogonal to the fixed direction of R
    if abs(float(d @ off)) > 1e-12:
        return None
    point = np.linalg.lstsq(R - np.eye(2), -off, rcond=None)[0]
    return point, d / np.linalg.norm(d)
