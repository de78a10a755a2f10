"""Fig. 5a: the (gamma, eta) phase diagram of transport states, at reduced size in quick mode."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from chaosfil.classify import STATES
from chaosfil.phase_diagram import phase_diagram
from chaosfil.plots import figure, save
from chaosfil.reproduce.report import Row, Section

__all__ = ["SIZES", "plot_phase_diagram", "make"]

#: (gammas, etas, n_ic, t_end, n_points, MSD fit window) per mode.
SIZES = {
    True: ((0.8, 1.0, 1.2, 1.4), (0.0, 0.5, 50.0, 1000.0), 4, 300.0, 31, (5.0, 30.0)),
    False: (tuple(np.round(np.arange(0.5, 1.61, 0.1), 2)),
            (0.0, 0.1, 0.5, 1.0, 5.0, 10.0, 30.0, 50.0, 100.0, 300.0, 1000.0), 32, 2e4, 101,
            None),
}


_COLORS = {"trapped": "tab:gray", "brownian": "tab:green", "levy": "tab:blue",
           "ballistic": "tab:red"}


def plot_phase_diagram(pd: xr.Dataset, ax: Any = None) -> Any:
    """Fig. 5a: dominant state per point (colour), coexisting states circled.

    ``pd`` is a :func:`chaosfil.phase_diagram` result; draws into ``ax`` (a new figure's axes
    by default) and returns it. The rigid row (``eta = 0``) is drawn a decade below the
    smallest ``eta > 0`` on the log axis.
    """
    if ax is None:
        _, axes = figure()
        ax = axes[0, 0]
    e = pd.eta.values
    e_plot = np.where(e == 0, np.min(e[e > 0]) / 10 if np.any(e > 0) else 1e-2, e)
    for s in STATES:
        gi, ej = np.nonzero(pd.dominant.values == s)
        ax.scatter(pd.gamma.values[gi], e_plot[ej], c=_COLORS[s], s=60, label=s, marker="s")
    gi, ej = np.nonzero(pd.coexisting.values)
    ax.scatter(pd.gamma.values[gi], e_plot[ej], facecolors="none", edgecolors="k", s=160,
               label="coexisting")
    ax.set(yscale="log", xlabel=r"$\gamma$", ylabel=r"$\eta$ (bottom row: rigid)")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    return ax


def _states_where(pd, cond) -> str:
    sel = pd.dominant.values[cond]
    vals, counts = np.unique(sel, return_counts=True)
    return ", ".join(f"{v} {c}/{sel.size}" for v, c in zip(vals, counts, strict=True))


def make(out: Path, quick: bool) -> Section:
    """Run the sweep (rigid heyoka at eta = 0, flexible solver otherwise), classify, plot."""
    gammas, etas, n_ic, t_end, n_points, window = SIZES[quick]
    pd = phase_diagram(gammas, etas, n_ic, t_end, n_points=n_points, window=window,
                       store=None if quick else out / "phase_diagram_store")
    fig, axes = figure()
    plot_phase_diagram(pd, axes[0, 0])
    axes[0, 0].set_title(f"{n_ic} ICs per point, T = {t_end:g}")
    name = save(fig, out / "fig5a_phase_diagram.png")
    e = pd.eta.values[None, :] * np.ones_like(pd.gamma.values)[:, None]
    rows = [
        Row("eta >~ 100", "trapped for all gamma", _states_where(pd, e >= 100)),
        Row("10 <~ eta <~ 100", "ballistic (coexisting with trapping for some ICs)",
            _states_where(pd, (e >= 10) & (e < 100)),
            f"coexisting points: {int(pd.coexisting.values[(e >= 10) & (e < 100)].sum())}"),
        Row("eta <~ 10", "Lévy below gamma ~ 1.15, Brownian above",
            _states_where(pd, e < 10),
            "median nu by gamma: " + ", ".join(
                f"{g:g}: {np.nanmedian(pd.nu_median.values[i][pd.eta.values < 10]):.2f}"
                for i, g in enumerate(pd.gamma.values))),
    ]
    text = (f"States by the MSD exponent and trapping evidence (`chaosfil.classify`), {n_ic} "
            f"random initial conditions per point, tracks of T = {t_end:g}"
            + (f", MSD fit window {window}" if window else "") + ". Quick mode uses short "
            "tracks and coarse filaments (n = 31): the Lévy/Brownian boundary is not resolved "
            "there (finite-time exponents of short tracks are biased); `--full` runs the "
            "paper's sizes through the checkpointed ensemble store.")
    return Section("Fig. 5a: phase diagram in (gamma, eta)", [name], rows, text)
