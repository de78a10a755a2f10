"""Modules that are also callable, so that a top-level function never hides a module.

``chaosfil.dispersal``, ``chaosfil.classify`` and ``chaosfil.phase_diagram`` are modules (you
can import from them) *and* call their main function: ``chaosfil.classify(ds)`` is
``chaosfil.classify.classify(ds)``.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any

__all__ = ["callable_module"]


def callable_module(name: str, func: Callable[..., Any]) -> types.ModuleType:
    """Make the imported module ``name`` callable as ``func`` and return it."""
    mod = sys.modules[name]
    if getattr(type(mod), "_chaosfil_callable", None) is func:
        return mod

    class _CallableModule(types.ModuleType):
        _chaosfil_callable = func

        def __call__(self, *args: Any, **kwargs: Any) -> Any:
            return func(*args, **kwargs)

    _CallableModule.__call__.__doc__ = func.__doc__
    mod.__class__ = _CallableModule
    return mod
