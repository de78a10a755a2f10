"""Matplotlib helpers shared by the figures (non-interactive backend, one style)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def figure(
    ncols: int = 1, nrows: int = 1, size: tuple[float, float] = (4.0, 3.6), **kw: Any
) -> tuple[Any, Any]:
    """A figure with ``nrows x ncols`` axes of ``size`` inches each."""
    return plt.subplots(
        nrows,
        ncols,
        figsize=(size[0] * ncols, size[1] * nrows),
        squeeze=False,
        constrained_layout=True,
        **kw,
    )


def save(fig: Any, path: str | Path) -> str:
    """Save ``fig`` as PNG at 120 dpi, close it, and return the file name."""
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path.name


def cell_grid(ax: Any, W: float, xlim: tuple[float, float], ylim: tuple[float, float]) -> None:
    """Draw the vortex boundaries (lines x, y = n W) in light grey."""
    import numpy as np

    for v in np.arange(np.floor(xlim[0] / W), np.ceil(xlim[1] / W) + 1) * W:
        ax.axvline(v, color="0.85", lw=0.5, zorder=0)
    for v in np.arange(np.floor(ylim[0] / W), np.ceil(ylim[1] / W) + 1) * W:
        ax.axhline(v, color="0.85", lw=0.5, zorder=0)
