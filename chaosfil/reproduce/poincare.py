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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from chaosfil import plots
from chaosfil.chaos.poincare import poincare_section
from chaosfil.chaos.sticking import PowerLawFit, box_visits, fit_sticking
from chaosfil.flows import CellularFlow
from chaosfil.plots import figure, save
from chaosfil.reproduce.criteria import Estimate, Ranking, Sign, Threshold
from chaosfil.reproduce.report import Progress, Row, Section, mode_of
from chaosfil.scene import RandomIC, Scene

__all__ = [
    "make",
    "compute",
    "plot_s3",
    "plot_s4",
    "Sizes",
    "SIZES",
    "TOL",
    "empty_fraction",
    "island_estimate",
    "power_vs_exponential",
    "mean_visit",
    "section_rows",
]

GAMMAS = (0.7, 1.0, 1.4)
#: Integrator tolerance of the sections (heyoka; crossings found on its continuous output).
TOL = 1e-10


@dataclass(frozen=True)
class Sizes:
    """Members (random ICs in the unit cell) and their duration ``t_end`` (L/U0) per gamma;
    ``min_tail``: fewest visits in a sticking-time tail to fit it."""

    members: int
    t_end: float
    min_tail: int = 30
    seed: int = 7


#: Run sizes per mode. Full: 40 trajectories of 2e4 (the paper's run length).
SIZES: dict[str, Sizes] = {"quick": Sizes(6, 1500.0), "full": Sizes(40, 2.0e4)}


def empty_fraction(ds: xr.Dataset, points_per_bin: float = 20.0, bins: int | None = None) -> float:
    """Fraction of the fundamental cell the section never visits.

    The cell ``[-1, 1)^2`` (units of W) is cut into ``b x b`` bins with
    ``b = floor(sqrt(N / points_per_bin))``, so that a uniform cloud of the same ``N`` points
    would leave a bin empty with probability ``exp(-points_per_bin)`` (~2e-9); the returned
    fraction of empty bins therefore measures regions the chaotic sea does not enter (regular
    islands, or places where theta never equals the section angle), not sampling noise.
    ``bins`` fixes ``b`` instead (to compare subsets of one section at the same resolution).
    """
    n = ds.sizes["crossing"]
    b = bins if bins is not None else max(2, int(math.sqrt(n / points_per_bin)))
    h, _, _ = np.histogram2d(ds.x_cell.values, ds.y_cell.values, bins=b, range=[[-1, 1], [-1, 1]])
    return float(np.mean(h == 0))


def island_estimate(ds: xr.Dataset, points_per_bin: float = 20.0) -> Estimate:
    """:func:`empty_fraction` of the whole section ``± |f_even - f_odd|``, the difference of
    its two halves (even and odd members on the same bins; each half has
    ``points_per_bin / 2`` expected points per bin), about two standard errors of the whole if
    the members are independent; ``n`` the number of crossings."""
    n = ds.sizes["crossing"]
    b = max(2, int(math.sqrt(n / points_per_bin)))
    full = empty_fraction(ds, bins=b)
    m = ds.member.values
    halves = [
        empty_fraction(ds.isel(crossing=np.flatnonzero(m % 2 == k)), bins=b)
        for k in (0, 1)
        if np.any(m % 2 == k)
    ]
    d = abs(halves[0] - halves[1]) if len(halves) == 2 else float("nan")
    return Estimate(full, full - d, full + d, n, fmt=".3f")


def power_vs_exponential(durations: np.ndarray, t_min: float) -> Estimate:
    """Vuong's normalised log-likelihood ratio, power law against exponential, on the tail
    ``t >= t_min`` (both fitted there by maximum likelihood): the mean per-visit
    log-likelihood ratio with its 95 % interval (``mean ± 1.96 sd / sqrt(n)``); positive
    favours the power law (Clauset, Shalizi & Newman 2009, Sec. 5)."""
    t = np.asarray(durations, float)
    t = t[t >= t_min]
    n = t.size
    if n < 2:
        return Estimate(float("nan"), n=n)
    beta = n / np.sum(np.log(t / t_min))
    lp = np.log(beta / t_min) - (beta + 1) * np.log(t / t_min)
    rate = 1.0 / max(np.mean(t - t_min), 1e-300)
    le = np.log(rate) - rate * (t - t_min)
    r = lp - le
    m, s = float(np.mean(r)), float(np.std(r, ddof=1))
    h = 1.96 * s / math.sqrt(n)
    return Estimate(m, m - h, m + h, n)


def mean_visit(durations: np.ndarray) -> Estimate:
    """Mean sticking time per visit (L/U0) ± 2 standard errors, ``n`` visits."""
    d = np.asarray(durations, float)
    if d.size < 2:
        return Estimate(float(d.mean()) if d.size else float("nan"), n=d.size)
    return Estimate.from_se(float(d.mean()), float(d.std(ddof=1) / math.sqrt(d.size)), d.size)


def compute(quick: bool = True, seed: int | None = None, progress: bool = False) -> dict[str, Any]:
    """Sections for each gamma and the sticking times (Figs. S3, S4) at ``SIZES``;
    ``progress``: a line on stderr per gamma."""
    sz = SIZES[mode_of(quick)]
    seed = sz.seed if seed is None else seed
    sections = {}
    bar = Progress(f"poincare ({sz.members} ICs × T = {sz.t_end:g})", len(GAMMAS), show=progress)
    for g in GAMMAS:
        sc = Scene(
            CellularFlow(g),
            ic=RandomIC(sz.members, seed=seed),
            t_end=sz.t_end,
            tol=TOL,
            observe=("poincare",),
        )
        sections[g] = poincare_section(sc)
        bar.step(f"γ = {g:g}: {sections[g].sizes['crossing']} crossings")
    st = {g: box_visits(sections[g]) for g in GAMMAS}
    fits: dict[float, PowerLawFit | None] = {}
    for g in GAMMAS:
        try:
            fits[g] = fit_sticking(st[g], min_tail=sz.min_tail)
        except ValueError:
            fits[g] = None
    return {
        "sections": sections,
        "sticking": st,
        "fits": fits,
        "n": sz.members,
        "t_end": sz.t_end,
        "sizes": sz,
    }


def plot_s3(sections: dict[float, xr.Dataset], path: Path | None = None) -> Any:
    """Fig. S3 a-d: the three sections and the zoom at gamma = 0.7 (colours: members).

    Each panel is :func:`chaosfil.plots.poincare_section`. Returns the figure (closed after
    writing when ``path`` is given).
    """
    fig, axes = figure(ncols=4, size=(4.0, 4.2))
    for ax, g in zip(axes[0, :3], GAMMAS, strict=True):
        plots.poincare_section(sections[g], s=0.05, ax=ax)
        ax.set_title(f"gamma = {g}")
    plots.poincare_section(sections[0.7], extent=0.2, s=0.5, ax=axes[0, 3])
    axes[0, 3].set_title("gamma = 0.7, zoom")
    fig.suptitle("Poincare sections theta_c = pi/4 (mod pi), fundamental cell [-W, W)^2")
    if path is not None:
        save(fig, path)
    return fig


def plot_s4(st: xr.Dataset, fit: PowerLawFit | None, path: Path | None = None) -> Any:
    """Fig. S4: CCDF of sticking times with the fitted power law
    (:func:`chaosfil.plots.sticking_ccdf`). Returns the figure (closed after writing when
    ``path`` is given)."""
    fig, axes = figure(size=(5.0, 4.0))
    plots.sticking_ccdf(st, fit, ax=axes[0, 0])
    axes[0, 0].set_title("gamma = 0.7, boxes [-0.1, 0.1]^2 W")
    if path is not None:
        save(fig, path)
    return fig


def section_rows(res: dict[str, Any]) -> list[Row]:
    """Rows from a :func:`compute` result: islands, sticking tail, sticking 0.7 vs 1.4, and
    the accuracy of the section."""
    rows = []
    holes = {f"γ {g:g}": island_estimate(res["sections"][g]) for g in GAMMAS}
    rows.append(
        Row(
            "unvisited fraction of the fundamental cell in the section",
            "regular islands at γ = 0.7; none at 1.4",
            holes,
            Ranking(("γ 0.7", "γ 1.4")),
            text="; ".join(f"{k}: {v}" for k, v in holes.items()),
            note="bins with ≥ 20 expected points per bin; interval: ± the difference "
            "between the two halves of the members (same bins); also counts "
            "places θ never reaches π/4, so it is not 0 without islands",
        )
    )
    f = res["fits"][0.7]
    d07 = res["sticking"][0.7].duration.values
    if f is not None:
        lr = power_vs_exponential(d07, f.t_min)
        rows.append(
            Row(
                "sticking-time CCDF tail at γ = 0.7: power law vs exponential",
                "approximately a power law (no exponent given)",
                lr,
                Sign(True),
                text=f"mean log-likelihood ratio per visit {lr} (t ≥ {f.t_min:.3g}, "
                f"{lr.n} visits); power-law β = {f.beta:.2f} ± {f.stderr:.2f}, "
                f"KS distance {f.ks:.3f}",
                note=f"Vuong's test: > 0 favours the power law; longest visit {d07.max():.0f} L/U0",
            )
        )
    else:
        rows.append(
            Row(
                "sticking-time CCDF tail at γ = 0.7: power law vs exponential",
                "approximately a power law (no exponent given)",
                Estimate(float("nan"), n=d07.size),
                Sign(True),
                text=f"{d07.size} visits: too few to fit a tail (needs {res['sizes'].min_tail})",
            )
        )
    mv = {f"γ {g:g}": mean_visit(res["sticking"][g].duration.values) for g in (0.7, 1.4)}
    rows.append(
        Row(
            "mean time per visit to the [-0.1, 0.1]² W boxes (L/U0)",
            "sticking at γ = 0.7; no sticking regions at 1.4",
            mv,
            Ranking(("γ 0.7", "γ 1.4")),
            text="; ".join(f"{k}: {v} ({v.n} visits)" for k, v in mv.items()),
            note="section visits (consecutive crossings inside a box, n + m even); "
            "interval ± 2 standard errors",
        )
    )
    raw = max(float(ds.attrs["section_max_root_deviation"]) for ds in res["sections"].values())
    bad = sum(int(ds.attrs["section_inconsistent"]) for ds in res["sections"].values())
    dev = max(float(ds.attrs["section_max_deviation"]) for ds in res["sections"].values())
    tol = 10 * TOL
    rows.append(
        Row(
            "section accuracy: the crossings' roots on the Taylor polynomials, max |θ − π/4| mod π",
            "— (accuracy check, not a number of the paper)",
            Estimate(raw, fmt=".1e"),
            Threshold(tol, above=False),
            note=f"integrator tol {TOL:g}; after projection {dev:.1e}"
            + (
                f"; {bad} inconsistent crossing sequences (lost or doubled crossings)"
                if bad
                else ""
            ),
        )
    )
    return rows


def make(out: Path, quick: bool) -> Section:
    """Figs. S3/S4 into ``out`` and the rows: islands, sticking-time tail."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = compute(quick, progress=True)
    plot_s3(res["sections"], out / "fig_s3_poincare.png")
    plot_s4(res["sticking"][0.7], res["fits"][0.7], out / "fig_s4_sticking.png")
    text = (
        f"{res['n']} trajectories of {res['t_end']:g} L/U0 per gamma, random initial "
        f"states in the unit cell, heyoka tol {TOL:g}; crossings on the Taylor polynomials, "
        "mapped to [-W, W)^2 in units of W."
    )
    return Section(
        "Poincaré sections and sticking times (Figs. S3, S4)",
        ["fig_s3_poincare.png", "fig_s4_sticking.png"],
        section_rows(res),
        text,
        sizes=res["sizes"],
    )
