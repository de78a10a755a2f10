"""Figs. S3 and S4 of the supplement: Poincaré sections and sticking times.

Fig. S3: sections ``theta = pi/4 (mod pi)`` of rigid filaments mapped to the fundamental cell
``[-W, W)^2`` (units of W) for ``gamma = 0.7, 1.0, 1.4`` and the zoom ``[-0.2, 0.2]^2`` at
0.7. Fig. S4: CCDF of the sticking times in the boxes ``[-0.1, 0.1]^2`` (units of W) around the
lattice points at ``gamma = 0.7`` with the power-law MLE.

``make(out, quick)`` writes ``fig_s3_poincare.png`` and ``fig_s4_sticking.png`` and returns a
:class:`~chaosfil.reproduce.report.Section`; quick mode takes well under a minute on 2 cores.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from chaosfil.chaos.poincare import poincare_section
from chaosfil.chaos.sticking import PowerLawFit, ccdf, fit_sticking, sticking_times
from chaosfil.flows import CellularFlow
from chaosfil.reproduce.report import Row, Section
from chaosfil.scene import RandomIC, Scene

__all__ = ["make", "compute", "plot_s3", "plot_s4", "SIZES", "empty_fraction"]

GAMMAS = (0.7, 1.0, 1.4)

#: (members, t_end in L/U0) per mode. Full: 40 trajectories of 2e4 (the paper's run length).
SIZES = {"quick": (6, 1500.0), "full": (40, 2.0e4)}


def empty_fraction(ds: xr.Dataset, points_per_bin: float = 20.0) -> float:
    """Fraction of the fundamental cell the section never visits.

    The cell ``[-1, 1)^2`` (units of W) is cut into ``b x b`` bins with
    ``b = floor(sqrt(N / points_per_bin))``, so that a uniform cloud of the same ``N`` points
    would leave a bin empty with probability ``exp(-points_per_bin)`` (~2e-9); the returned
    fraction of empty bins therefore measures regions the chaotic sea does not enter (regular
    islands, or places where theta never equals the section angle), not sampling noise.
    """
    n = ds.sizes["crossing"]
    b = max(2, int(math.sqrt(n / points_per_bin)))
    h, _, _ = np.histogram2d(ds.x_cell.values, ds.y_cell.values, bins=b,
                             range=[[-1, 1], [-1, 1]])
    return float(np.mean(h == 0))


def compute(quick: bool = True, seed: int = 7) -> dict[str, Any]:
    """Sections for each gamma and the sticking times at gamma = 0.7 (Figs. S3, S4)."""
    n, t_end = SIZES["quick" if quick else "full"]
    sections = {}
    for g in GAMMAS:
        sc = Scene(CellularFlow(g), ic=RandomIC(n, seed=seed), t_end=t_end, tol=1e-10,
                   observe=("poincare",))
        sections[g] = poincare_section(sc)
    st = {g: sticking_times(sections[g]) for g in GAMMAS}
    fits: dict[float, PowerLawFit | None] = {}
    for g in GAMMAS:
        try:
            fits[g] = fit_sticking(st[g], min_tail=30)
        except ValueError:
            fits[g] = None
    return {"sections": sections, "sticking": st, "fits": fits, "n": n, "t_end": t_end}


def plot_s3(sections: dict[float, xr.Dataset], path: Path | None = None) -> Any:
    """Fig. S3 a-d: the three sections and the zoom at gamma = 0.7 (colours: members)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(16, 4.2))
    for ax, g in zip(axes[:3], GAMMAS, strict=True):
        ds = sections[g]
        ax.scatter(ds.x_cell, ds.y_cell, c=ds.member, s=0.05, cmap="tab20", rasterized=True)
        ax.set(xlim=(-1, 1), ylim=(-1, 1), aspect="equal", xlabel="x_c / W", ylabel="y_c / W",
               title=f"gamma = {g}")
    ds = sections[0.7]
    axes[3].scatter(ds.x_cell, ds.y_cell, c=ds.member, s=0.5, cmap="tab20", rasterized=True)
    axes[3].set(xlim=(-0.2, 0.2), ylim=(-0.2, 0.2), aspect="equal", xlabel="x_c / W",
                ylabel="y_c / W", title="gamma = 0.7, zoom")
    fig.suptitle("Poincare sections theta_c = pi/4 (mod pi), fundamental cell [-W, W)^2")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def plot_s4(st: xr.Dataset, fit: PowerLawFit | None, path: Path | None = None) -> Any:
    """Fig. S4: CCDF of sticking times with the fitted power law."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    t, p = ccdf(st.duration.values)
    ax.loglog(t, p, ".", ms=3, label=f"{t.size} visits")
    if fit is not None:
        tt = np.geomspace(fit.t_min, t.max(), 50)
        ax.loglog(tt, fit.ccdf(tt), "b-", label=f"power law, beta = {fit.beta:.2f}")
    ax.set(xlabel="sticking time (L/U0)", ylabel="P(T >= t)",
           title="gamma = 0.7, boxes [-0.1, 0.1]^2 W")
    ax.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def make(out: Path, quick: bool) -> Section:
    """Figs. S3/S4 into ``out`` and the rows: islands, sticking-time exponent."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = compute(quick)
    plot_s3(res["sections"], out / "fig_s3_poincare.png")
    plot_s4(res["sticking"][0.7], res["fits"][0.7], out / "fig_s4_sticking.png")
    rows = []
    holes = {g: empty_fraction(res["sections"][g]) for g in GAMMAS}
    rows.append(Row("islands (unvisited fraction of the cell in the section)",
                    "islands at 0.7; none at 1.4",
                    ", ".join(f"{g}: {holes[g]:.3f}" for g in GAMMAS),
                    "bins with >= 20 expected points; also counts places theta never hits pi/4"))
    for g in GAMMAS:
        f = res["fits"][g]
        d = res["sticking"][g].duration.values
        ours = (f"beta = {f.beta:.2f} +- {f.stderr:.2f} (t >= {f.t_min:.3g}, n = {f.n_tail})"
                if f is not None else "too few visits to fit")
        rows.append(Row(f"sticking-time CCDF tail, gamma = {g}",
                        "approximately a power law at 0.7 (no exponent given)" if g == 0.7
                        else "no sticking regions at 1.4" if g == 1.4 else "-",
                        ours + (f"; longest {d.max():.0f}" if d.size else ""),
                        "section visits to [-0.1, 0.1]^2 W boxes, n+m even"))
    dev = max(float(ds.attrs["max_section_deviation"]) for ds in res["sections"].values())
    raw = max(float(ds.attrs["max_root_deviation"]) for ds in res["sections"].values())
    bad = sum(int(ds.attrs["inconsistent"]) for ds in res["sections"].values())
    rows.append(Row("section accuracy |theta - pi/4| mod pi", "-",
                    f"{dev:.1e} (heyoka root before projection: {raw:.1e})",
                    f"{bad} inconsistent crossing sequences (lost/doubled crossings)"))
    text = (f"{res['n']} trajectories of {res['t_end']:g} L/U0 per gamma, random initial "
            "states in the unit cell, heyoka tol 1e-10; crossings by events, mapped to "
            "[-W, W)^2 in units of W.")
    return Section("Poincaré sections and sticking times (Figs. S3, S4)",
                   ["fig_s3_poincare.png", "fig_s4_sticking.png"], rows, text)
