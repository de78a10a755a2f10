"""Fig. 5a: the (gamma, eta) phase diagram of transport states, at reduced size in quick mode."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from chaosfil import plots
from chaosfil.phase_diagram import phase_diagram
from chaosfil.plots import figure, save
from chaosfil.reproduce.criteria import Each, Threshold, wilson
from chaosfil.reproduce.report import Row, Section, mode_of

__all__ = ["Sizes", "SIZES", "plot_phase_diagram", "phase_rows", "make"]


@dataclass(frozen=True)
class Sizes:
    """Grid ``gammas`` x ``etas`` (``eta = 0``: rigid), ``n_ic`` random ICs per point, tracks
    of ``t_end`` (L/U0), ``n_points`` grid points per flexible filament, MSD fit ``window``
    (``None``: the classifier's default)."""

    gammas: tuple[float, ...]
    etas: tuple[float, ...]
    n_ic: int
    t_end: float
    n_points: int
    window: tuple[float, float] | None


#: Run sizes per mode.
SIZES: dict[str, Sizes] = {
    "quick": Sizes((0.8, 1.0, 1.2, 1.4), (0.0, 0.5, 50.0, 1000.0), 4, 300.0, 31, (5.0, 30.0)),
    "full": Sizes(
        tuple(float(g) for g in np.round(np.arange(0.5, 1.61, 0.1), 2)),
        (0.0, 0.1, 0.5, 1.0, 5.0, 10.0, 30.0, 50.0, 100.0, 300.0, 1000.0),
        32,
        2e4,
        101,
        None,
    ),
}
#: The paper's sizes behind Fig. 5a (tracks of 2e4, ds = 1e-2); smaller runs get a caveat
#: on the rows they fail to settle.
PAPER_T, PAPER_N = 2e4, 101
GAMMA_C = 1.15


_COLORS = plots.STATE_COLORS


def plot_phase_diagram(pd: xr.Dataset, ax: Any = None) -> Any:
    """Fig. 5a: dominant state per point (colour), coexisting states circled.

    ``pd`` is a :func:`chaosfil.phase_diagram` result; draws into ``ax`` (a new figure's axes
    by default) and returns it. Drawn by :func:`chaosfil.plots.phase_diagram` (the rigid row,
    ``eta = 0``, a decade below the smallest ``eta > 0`` on the log axis).
    """
    return plots.phase_diagram(pd, colors=_COLORS, ax=ax)


def _share(pd: xr.Dataset, state: str, where: np.ndarray) -> dict[str, Any]:
    """Per point of ``where`` (gamma, eta mask): fraction of members in ``state`` with its
    Wilson interval."""
    out = {}
    st = pd.state_member.values
    for i, j in zip(*np.nonzero(where), strict=True):
        members = [s for s in st[i, j] if s is not None and s == s]
        k = sum(str(s) == state for s in members)
        out[f"(γ {float(pd.gamma[i]):g}, η {float(pd.eta[j]):g})"] = wilson(k, len(members))
    return out


def _dominant(pd: xr.Dataset, where: np.ndarray) -> str:
    sel = pd.dominant.values[where]
    vals, counts = np.unique(sel, return_counts=True)
    return ", ".join(f"{v} at {c}/{sel.size} points" for v, c in zip(vals, counts, strict=True))


def phase_rows(pd: xr.Dataset, sizes: Sizes) -> list[Row]:
    """The paper's regions of Fig. 5a: per point, the fraction of members in the region's
    state must exceed 1/2 (95 % Wilson interval)."""
    e = pd.eta.values[None, :] * np.ones_like(pd.gamma.values)[:, None]
    g = pd.gamma.values[:, None] * np.ones_like(pd.eta.values)[None, :]
    small = []
    if sizes.t_end < PAPER_T:
        small.append(f"tracks of T = {sizes.t_end:g} (paper {PAPER_T:g})")
    if sizes.n_points < PAPER_N:
        small.append(f"n = {sizes.n_points} grid points per filament (paper {PAPER_N})")
    regions = [
        ("η ≳ 100", "trapped for all γ", "trapped", e >= 100),
        (
            "10 ≲ η < 100",
            "ballistic (coexisting with trapping for some ICs)",
            "ballistic",
            (e >= 10) & (e < 100),
        ),
        (f"η < 10, γ < {GAMMA_C:g}", "Lévy walks (1 < ν < 2)", "levy", (e < 10) & (g < GAMMA_C)),
        (
            f"η < 10, γ > {GAMMA_C:g}",
            "Brownian walks (ν ≈ 1)",
            "brownian",
            (e < 10) & (g > GAMMA_C),
        ),
    ]
    rows = []
    for name, paper, state, where in regions:
        if not where.any():
            continue
        ours = _share(pd, state, where)
        crit = Each(Threshold(0.5))
        note = [f"dominant: {_dominant(pd, where)}"]
        coex = int(pd.coexisting.values[where].sum())
        if coex:
            note.append(f"coexisting states at {coex} point(s)")
        if state in ("levy", "brownian"):
            nu = pd.nu_median.values[where]
            note.append("median ν " + ", ".join(f"{v:.2f}" for v in nu))
        if small and crit.verdict(ours) != "agrees":
            note.append(
                "not settled at "
                + " and ".join(small)
                + ": finite-time exponents of short tracks are biased"
            )
        rows.append(
            Row(
                f"Fig. 5a region {name}: fraction of members {state}",
                paper,
                ours,
                crit,
                note="; ".join(note),
            )
        )
    return rows


def make(out: Path, quick: bool) -> Section:
    """Run the sweep (rigid heyoka at eta = 0, flexible solver otherwise), classify, plot."""
    sz = SIZES[mode_of(quick)]
    with warnings.catch_warnings():
        # console noise: the solver redoing a sampling interval at a smaller dt is routine for
        # strongly bent (trapped) filaments; failures still show in the tracks' status
        warnings.filterwarnings("ignore", message=".*adapted dt", category=UserWarning)
        pd = phase_diagram(
            sz.gammas,
            sz.etas,
            sz.n_ic,
            sz.t_end,
            n_points=sz.n_points,
            window=sz.window,
            store=None if quick else out / "phase_diagram_store",
            progress=not quick,
        )
    fig, axes = figure()
    plot_phase_diagram(pd, axes[0, 0])
    axes[0, 0].set_title(f"{sz.n_ic} ICs per point, T = {sz.t_end:g}")
    name = save(fig, out / "fig5a_phase_diagram.png")
    text = (
        f"States by the MSD exponent and trapping evidence (`chaosfil.classify`), "
        f"{sz.n_ic} random initial conditions per point, tracks of T = {sz.t_end:g}, "
        f"n = {sz.n_points} grid points per flexible filament"
        + (f", MSD fit window {sz.window}" if sz.window else "")
        + "."
    )
    return Section(
        "Fig. 5a: phase diagram in (gamma, eta)", [name], phase_rows(pd, sz), text, sizes=sz
    )
