"""Shared input validators of chaosfil (private).

Each raises ``ValueError`` whose message names the parameter, the allowed range and the value
received, so that user-facing functions never have to format their own messages.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["finite_float", "positive_float", "finite_array", "positive_int", "state_array"]


def finite_float(name: str, value: Any) -> float:
    """``value`` as a finite Python float, else ``ValueError`` naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return v


def positive_float(name: str, value: Any) -> float:
    """``value`` as a finite float ``> 0``, else ``ValueError`` naming ``name``."""
    v = finite_float(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be > 0 (a finite positive number), got {value!r}")
    return v


def positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int ``>= minimum``, else ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite_array(name: str, value: Any, ndim: int | tuple[int, ...] = 1) -> np.ndarray:
    """``value`` as a float64 array of the given ndim with only finite entries."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of real numbers, got {type(value).__name__}"
                         ) from None
    dims = (ndim,) if isinstance(ndim, int) else ndim
    if a.ndim not in dims:
        raise ValueError(f"{name} must have ndim in {dims}, got an array of shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise ValueError(f"{name} must contain only finite values, got {bad} non-finite "
                         f"value(s) (NaN or inf)")
    return a


def state_array(name: str, value: Any) -> np.ndarray:
    """One state ``(x, y, theta)`` or an ``(N, 3)`` array of them, finite, as ``(N, 3)``."""
    z = np.asarray(value, dtype=float)
    if z.ndim == 1:
        z = z[None]
    if z.ndim != 2 or z.shape[1] != 3 or z.shape[0] == 0:
        raise ValueError(f"{name} must be (x, y, theta), an (N, 3) array or RandomIC; got "
                         f"shape {np.shape(value)}")
    if not np.all(np.isfinite(z)):
        raise ValueError(f"{name} must be finite (no NaN or inf in the initial states)")
    return z
