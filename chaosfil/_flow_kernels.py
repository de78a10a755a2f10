"""Numba kernels of a flow's velocity and velocity gradient, generated from its sympy form.

The source is printed from the flow's (whitelisted, see :mod:`chaosfil.expressions`) sympy
derivatives, never from user text, and compiled once per flow structure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import sympy as sp

if TYPE_CHECKING:
    from chaosfil.flows import StreamFunction

__all__ = ["numba_kernels"]

_NUMBA_CACHE: dict[str, tuple[Callable[..., Any], Callable[..., Any]]] = {}


def numba_kernels(key: str, flow: StreamFunction) -> tuple[Callable[..., Any], Callable[..., Any]]:
    if key in _NUMBA_CACHE:
        return _NUMBA_CACHE[key]
    import numba

    d = flow.derivatives
    psyms = [flow._symbols[k] for k in flow.param_names]
    p = sp.IndexedBase("p")
    sub = {s: p[i] for i, s in enumerate(psyms)}
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True})

    def body(names: list[str]) -> str:
        exprs = [d[n].subs(sub) for n in names]
        reps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
        lines = [f"    {s} = {printer.doprint(e)}" for s, e in reps]
        lines.append("    return (" + ", ".join(printer.doprint(e) for e in reduced) + ",)")
        return "\n".join(lines)

    src = (
        f"def _velocity(x, y, p):\n{body(['u', 'v'])}\n"
        f"def _velocity_gradient(x, y, p):\n{body(['u_x', 'u_y', 'v_x', 'v_y'])}\n"
    )
    namespace: dict[str, Any] = {"math": math}
    exec(compile(src, f"<chaosfil flow kernel {flow.name}>", "exec"), namespace)
    kernels = (
        numba.njit(cache=False, fastmath=False)(namespace["_velocity"]),
        numba.njit(cache=False, fastmath=False)(namespace["_velocity_gradient"]),
    )
    _NUMBA_CACHE[key] = kernels
    return kernels
