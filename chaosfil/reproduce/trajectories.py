"""Fig. 2c–e: typical centre-of-mass trajectories of rigid filaments for gamma = 0.7, 1.0, 1.4."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from chaosfil.flows import CellularFlow
from chaosfil.plots import cell_grid, figure, save
from chaosfil.reproduce.report import Row, Section
from chaosfil.runner import run
from chaosfil.scene import Scene

GAMMAS = (0.7, 1.0, 1.4)


def make(out: Path, quick: bool) -> Section:
    """Integrate one filament per gamma from (0.1 W, 0.1 W, pi/6) and plot its CoM path."""
    t_end = 2000.0 if quick else 2e4
    fig, axes = figure(ncols=len(GAMMAS))
    rows = []
    for ax, g in zip(axes[0], GAMMAS, strict=True):
        flow = CellularFlow(g)
        scene = Scene(flow, ic=(0.1 * flow.W, 0.1 * flow.W, math.pi / 6), t_end=t_end,
                      dt_sample=0.5, tol=1e-10)
        ds = run(scene)
        x, y = ds.x.values[0] / flow.W, ds.y.values[0] / flow.W
        ax.plot(x, y, lw=0.4, color="tab:blue")
        lim = max(np.abs(x).max(), np.abs(y).max()) * 1.05
        if lim < 40:
            cell_grid(ax, 1.0, (-lim, lim), (-lim, lim))
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal",
               xlabel="$x_c/W$", ylabel="$y_c/W$", title=f"$\\gamma$ = {g}, T = {t_end:g}")
        d = float(np.hypot(x[-1] - x[0], y[-1] - y[0]))
        rows.append(Row(f"net displacement at T={t_end:g}, gamma={g}", "Fig. 2c–e (qualitative)",
                        f"{d:.0f} W", ds.status.values[0]))
    name = save(fig, out / "fig2cde_trajectories.png")
    text = ("Typical trajectories (Fig. 2c–e): clusters of short steps with long flights at "
            "gamma = 0.7 (Lévy walk), shorter mixed steps at 1.0, Brownian-like meandering at 1.4. "
            "Axes in units of W (vortex side); grey lines, where drawn, are vortex boundaries.")
    return Section("Fig. 2c–e: typical rigid-filament trajectories", [name], rows, text)
