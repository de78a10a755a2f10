"""The compiled forms of a user ODE, in the model interface the engine propagates.

:class:`OdeModel` is to :class:`chaosfil.ODE` what :class:`chaosfil.rigid_model.RigidModel` is to
the rigid filament: the heyoka integrators (variational, normalised and linear tangent systems)
built once per structure and tolerance, parameters left as ``hy.par``.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
import sympy as sp

from chaosfil._validate import describe, real
from chaosfil.expressions import parse_expression
from chaosfil.flows import to_heyoka
from chaosfil.rigid_model import compile_system, normalised_tangent_system, variational_system

__all__ = ["OdeModel", "SURFACE_SCALE", "state_formula", "surface_text"]

#: Factor (a power of two, so exact) on the surface variable of :meth:`OdeModel.surface_plain`:
#: its Taylor coefficients then stay below the state's and leave heyoka's step-size control,
#: which takes the norm over all variables, to the state alone (the plain run's steps).
SURFACE_SCALE = 2.0**-30


def state_formula(system: Any, text: Any, name: str) -> Any:
    """The heyoka expression of a formula in an ODE's state and parameters.

    Parameters
    ----------
    system
        A :class:`chaosfil.ODE` (its ``names`` and ``param_names``).
    text
        The formula, in the safe language of :mod:`chaosfil.expressions` (parsed, never
        evaluated); it must depend on a state variable.
    name
        The argument's name in error messages.

    Raises
    ------
    ValueError
        One line naming ``name``: not text, outside the language, an unknown name, or no
        state variable in it.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.ode_model import state_formula
    >>> osc = cf.ODE({"x": "y", "y": "-w**2*x"}, params={"w": 2.0})
    >>> str(state_formula(osc, "x - w", "surface"))
    '(x - p0)'
    """
    # heyoka loads on first integration, so `import chaosfil` stays light
    import heyoka as hy

    if not isinstance(text, str):
        raise ValueError(
            f"{name} must be a formula in the state variables {', '.join(system.names)} "
            f"(text), got {describe(text)}"
        )
    expr = parse_expression(text, system.param_names, field=name, variables=system.names)
    used = {str(s) for s in expr.free_symbols}
    if not used & set(system.names):
        raise ValueError(
            f"{name} must depend on the state variables {', '.join(system.names)}, got {text!r}"
        )
    syms = {sp.Symbol(n, real=True): hy.expression(n) for n in system.names}
    syms.update({sp.Symbol(p, real=True): hy.par[i] for i, p in enumerate(system.param_names)})
    return to_heyoka(expr, syms)


def surface_text(system: Any, surface: Any) -> str:
    """``surface`` (a formula, or a pair ``(variable, value)``) as formula text.

    Raises
    ------
    ValueError
        One line for a pair whose variable is not a state variable or whose value is not a
        finite real, or a surface that is neither text nor such a pair.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.ode_model import surface_text
    >>> lorenz = cf.ODE({"x": "10*(y - x)", "y": "x*(28 - z) - y", "z": "x*y - 8/3*z"})
    >>> surface_text(lorenz, ("z", 27)), surface_text(lorenz, "z - 27")
    ('z - (27.0)', 'z - 27')
    """
    if isinstance(surface, tuple | list) and len(surface) == 2 and isinstance(surface[0], str):
        name, value = surface
        if name not in system.names:
            raise ValueError(
                f"surface variable must be one of the state variables "
                f"{', '.join(system.names)}, got {name!r}"
            )
        v = real("surface value", value)
        return f"{name} - ({v!r})"
    if not isinstance(surface, str):
        raise ValueError(
            f"surface must be a formula in the state variables (e.g. 'z - 27') or a pair "
            f"(variable, value), got {describe(surface)}"
        )
    return surface


class OdeModel:
    """A user ODE (``(variable, expression)`` pairs) in the engine's model interface.

    Notes
    -----
    Any autonomous ODE in its own units, integrated by heyoka (Biscani & Izzo 2021); the model
    of a :class:`chaosfil.ODE` system (:meth:`chaosfil.ODE.model`), cached by structure and
    tolerance; docs/architecture.md.

    Examples
    --------
    The harmonic oscillator ``xdot = y, ydot = -x`` from ``(1, 0)`` to ``t = pi`` reaches
    ``(-1, 0)``:

    >>> import heyoka as hy
    >>> import numpy as np
    >>> from chaosfil.engine import Engine
    >>> from chaosfil.ode_model import OdeModel
    >>> x, y = hy.make_vars("x", "y")
    >>> model = OdeModel.of([x, y], [y, -x], n_pars=0, tol=1e-12)
    >>> class Half:
    ...     out = None
    ...     def form(self, model, batch):
    ...         return model.variational(1, batch=batch)
    ...     def advance(self, lanes):
    ...         lanes.until(np.pi)
    ...     def finish(self, lanes):
    ...         Half.out = lanes.state[:2, 0].copy()
    >>> status, _ = Engine(model, np.zeros(0), angle=None).run(np.array([[1.0, 0.0]]), Half())
    >>> status.tolist(), np.round(Half.out, 9).tolist()
    (['ok'], [-1.0, 0.0])
    """

    _CACHE: dict[tuple[Any, ...], OdeModel] = {}

    #: Printed length of the field's expressions above which a non-compact compile is slow
    #: enough (seconds, cold) for an analysis to prefer compact mode on short runs; the Lorenz
    #: field is ~40 characters, the rigid filament's tens of thousands.
    SLOW_COMPILE_CHARS = 5000

    def __init__(
        self, variables: list[Any], exprs: list[Any], n_pars: int, key: tuple[Any, ...]
    ) -> None:
        self.variables, self.exprs, self.n_pars, self.key = variables, exprs, n_pars, key
        #: Whether a cold non-compact compile of this field takes long (see
        #: :attr:`SLOW_COMPILE_CHARS`).
        self.compiles_slowly = sum(len(str(e)) for e in exprs) > self.SLOW_COMPILE_CHARS
        self._forms: dict[tuple[Any, ...], Any] = {}
        self._lock = threading.Lock()

    @classmethod
    def of(cls, variables: list[Any], exprs: list[Any], n_pars: int, tol: float) -> OdeModel:
        key = (tuple(str(v) for v in variables), tuple(str(e) for e in exprs), n_pars, float(tol))
        if key not in cls._CACHE:
            cls._CACHE[key] = cls(variables, exprs, n_pars, key)
            cls._CACHE[key].tol = float(tol)
        return cls._CACHE[key]

    def _build(self, key: tuple[Any, ...], sys: Any) -> Any:
        """The compiled form ``key`` of the system ``sys()``, built once (thread-safe)."""
        with self._lock:
            if key not in self._forms:
                self._forms[key] = compile_system(sys(), self.tol, self.n_pars, *key[-2:])
            return self._forms[key]

    def variational(
        self, k: int, div: bool = False, batch: int | None = None, compact_mode: bool = True
    ) -> Any:
        """heyoka's ``var_ode_sys`` with ``k`` tangent vectors (and ``w' = div F``)."""
        return self._build(
            ("variational", k, div, batch, compact_mode),
            lambda: variational_system(self.variables, self.exprs, k=k, div=div),
        )

    def normalised_tangent(
        self, div: bool = False, batch: int | None = None, compact_mode: bool = False
    ) -> Any:
        """The compiled :func:`chaosfil.rigid_model.normalised_tangent_system` (lambda_1
        without renormalising)."""
        return self._build(
            ("normalised", div, batch, compact_mode),
            lambda: normalised_tangent_system(self.variables, self.exprs, div=div),
        )

    def linear_tangent(
        self,
        div: bool = False,
        batch: int | None = None,
        compact_mode: bool = False,
        vectors: int = 1,
    ) -> Any:
        """``[Z' = F, M' = J M]`` (and ``w' = div F``): heyoka's ``var_ode_sys`` with
        ``vectors`` tangent vectors (the first variables' columns), as
        :meth:`chaosfil.rigid_model.RigidModel.linear_tangent`."""
        return self._build(
            ("linear_tangent", vectors, div, batch, compact_mode),
            lambda: variational_system(self.variables, self.exprs, k=vectors, div=div),
        )

    def section_tangent(self, surface: Any = None, direction: int = 1) -> Any:
        """A scalar integrator of the variational system with ``w' = div F`` that stops where
        ``surface(Z) = 0`` is crossed in ``direction`` (``1``: the formula increases, ``-1``:
        decreases, ``0``: both); ``surface=None``: no event. Compact mode.

        State layout ``[Z (d), M (d * d, row-major: M[i, j] = dZ_i/dZ0_j), w]``. Used by the
        periodic-orbit shooting (:func:`chaosfil.orbits.periodic_orbit`).
        """
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        def make() -> Any:
            sys = variational_system(self.variables, self.exprs, div=True)
            events = []
            if surface is not None:
                how = {1: "positive", -1: "negative", 0: "any"}[direction]
                events = [hy.t_event(surface, direction=getattr(hy.event_direction, how))]
            return hy.taylor_adaptive(
                sys,
                np.zeros(len(sys)),
                tol=self.tol,
                pars=np.ones(self.n_pars),
                compact_mode=True,
                t_events=events,
            )

        key = ("section", None if surface is None else str(surface), int(direction))
        with self._lock:
            if key not in self._forms:
                self._forms[key] = make()
            return self._forms[key]

    def surface_plain(
        self, surface: Any, batch: int | None = None, compact_mode: bool = False
    ) -> Any:
        """The plain system followed by the surface variable ``s = SURFACE_SCALE * g(Z)``,
        ``s' = SURFACE_SCALE * grad g . F`` (``surface``: the heyoka expression ``g`` of the
        state; scalar for ``batch=None``, else a SIMD batch): the Taylor polynomials of ``s``
        over each step locate the crossings of ``g = 0`` (:func:`chaosfil.poincare_section`).
        The engine sets ``s`` to zero; the caller sets it to ``SURFACE_SCALE * g(Z0)``."""
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        def sys() -> list[tuple[Any, Any]]:
            rate = hy.sum(
                [hy.diff(surface, v) * f for v, f in zip(self.variables, self.exprs, strict=True)]
            )
            s = hy.expression("surface_s")
            pairs = list(zip(self.variables, self.exprs, strict=True))
            return [*pairs, (s, SURFACE_SCALE * rate)]

        return self._build(("surface", str(surface), batch, compact_mode), sys)

    def cfunc(self, extra: Any = ()) -> Any:
        """The compiled field followed by the expressions ``extra`` of the state and
        parameters: ``[F(Z), *extra](Z; pars)`` (heyoka ``cfunc``; thread-safe), cached by the
        expressions' text."""
        # heyoka loads on first integration, so `import chaosfil` stays light
        import heyoka as hy

        extra = list(extra)
        key = ("cfunc", tuple(str(e) for e in extra))
        with self._lock:
            if key not in self._forms:
                self._forms[key] = hy.cfunc([*self.exprs, *extra], self.variables)
            return self._forms[key]

    def tangent_pars(self, values: Any) -> np.ndarray:
        """No derived parameters (the user's ``hy.par`` are used as given)."""
        return np.zeros(0)
