"""Fig. 5a at the paper's size, read from its checkpointed store.

The paper-size diagram (:data:`~chaosfil.reproduce.phase_diagram.PAPER_SIZES`: 12 gammas x 11
etas, 32 starts, T = 2e4) runs for hours as ``chaosfil phase-diagram`` with a store
(docs/phase_diagram_cluster.md). This section reads the points finished so far in
``OUT/fig5a_store`` (computing none of them), compares each region of the paper's Fig. 5a on
them with the criteria of the affordable diagram, and, at the finished points that the
affordable diagram disputed (:data:`~chaosfil.reproduce.phase_diagram.DISPUTED`), reruns the
same starts to T/2 (checkpointed in ``OUT/fig5a_half``) to show whether the states have
settled. It runs only in full mode (``chaosfil reproduce --full --only paper_diagram``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from chaosfil.classification import STATES
from chaosfil.pipelines.phase_diagram import phase_diagram, read_phase_diagram
from chaosfil.plots import figure, save
from chaosfil.reproduce.criteria import Threshold, wilson
from chaosfil.reproduce.phase_diagram import (
    DISPUTED,
    PAPER_SIZES,
    Sizes,
    dominant_state,
    grid_index,
    paper_regions,
    phase_rows,
    plot_phase_diagram,
)
from chaosfil.reproduce.report import Section

__all__ = [
    "SIZES",
    "STORE",
    "HALF_STORE",
    "HalfCheck",
    "read_paper",
    "half_checks",
    "section",
    "make",
]

#: Run sizes: the paper's, in full mode only (quick mode has no paper-size diagram).
SIZES: dict[str, Sizes] = {"full": PAPER_SIZES}
#: Folders under the output folder: the diagram's store, and the T/2 reruns of its disputed
#: points.
STORE, HALF_STORE = "fig5a_store", "fig5a_half"


def read_paper(store: Path, sizes: Sizes = PAPER_SIZES) -> xr.Dataset:
    """The finished points of the paper-size store (:func:`read_phase_diagram
    <chaosfil.pipelines.phase_diagram.read_phase_diagram>` at ``sizes``)."""
    return read_phase_diagram(
        sizes.gammas,
        sizes.etas,
        sizes.n_ic,
        sizes.t_end,
        store,
        n_points=sizes.n_points,
        window=sizes.window,
    )


@dataclass(frozen=True)
class HalfCheck:
    """Member states at one point at T and, for the same starts, at T/2."""

    gamma: float
    eta: float
    full: tuple[str, ...]
    half: tuple[str, ...]

    @property
    def dominant(self) -> tuple[str, str]:
        """Dominant state at T and at T/2."""
        return dominant_state(self.full), dominant_state(self.half)

    @property
    def switched(self) -> int:
        """Members whose state differs between T/2 and T."""
        return int(sum(a != b for a, b in zip(self.full, self.half, strict=True)))


def half_checks(
    pd: xr.Dataset, sizes: Sizes, points: tuple[tuple[float, float], ...], out: Path
) -> list[HalfCheck]:
    """Rerun the finished ``points`` of ``pd`` (run at ``sizes``) with the same starts to
    ``t_end / 2``, each checkpointed under ``out`` (resumable)."""
    checks = []
    for g, e in points:
        i, j = grid_index(pd, g, e)
        if not bool(pd.finished.values[i, j]):
            continue
        half = phase_diagram(
            [g],
            [e],
            sizes.n_ic,
            sizes.t_end / 2,
            n_points=sizes.n_points,
            window=sizes.window,
            store=out / f"g{g:g}_e{e:g}",
            progress=True,
        )
        checks.append(
            HalfCheck(
                float(g),
                float(e),
                tuple(str(s) for s in pd.state_member.values[i, j]),
                tuple(str(s) for s in half.state_member.values[0, 0]),
            )
        )
    return checks


def _region_state(g: float, e: float) -> tuple[str, str] | None:
    """The paper's region (name, state) holding the point, if any."""
    for name, _, state, mask in paper_regions(np.array([g]), np.array([e])):
        if bool(mask[0]):
            return name, state
    return None


def _checks_text(pd: xr.Dataset, checks: list[HalfCheck], sizes: Sizes) -> str:
    """Markdown table of the disputed points at the paper's size, with their T/2 states."""
    t = sizes.t_end
    lines = [
        f"The points the affordable diagram disputed, at the paper's size ({sizes.n_ic} starts, "
        f"T = {t:g}), with the same starts rerun to T/2 = {t / 2:g}; the verdict is the "
        "region's criterion (fraction of members in the region's state > 1/2, whole 95 % "
        "Wilson interval) at this point alone.",
        "",
        "| (γ, η) | paper's region | fraction in its state | verdict | dominant at T "
        "| at T/2 | members switching |",
        "|---|---|---|---|---|---|---|",
    ]
    crit = Threshold(0.5)
    for c in checks:
        where = _region_state(c.gamma, c.eta)
        if where is None:
            continue
        name, state = where
        share = wilson(sum(s == state for s in c.full), len(c.full))
        d = c.dominant
        lines.append(
            f"| ({c.gamma:g}, {c.eta:g}) | {name}: {state} | {share.value:.2f} "
            f"[{share.interval[0]:.2f}, {share.interval[1]:.2f}] | {crit.verdict(share)} "
            f"| {d[0]} | {d[1]} | {c.switched}/{len(c.full)} |"
        )
    moved = [f"({c.gamma:g}, {c.eta:g})" for c in checks if len(set(c.dominant)) > 1]
    if not checks:
        summary = "No disputed point is finished yet."
    elif not moved:
        summary = f"The dominant state is the same at T/2 and T at all {len(checks)} points."
    else:
        summary = "The dominant state differs between T/2 and T at " + ", ".join(moved) + "."
    lines += ["", summary]
    return "\n".join(lines)


def _paper_panel(pd: xr.Dataset) -> xr.Dataset:
    """The paper's regions on the grid of ``pd`` as a diagram (no coexistence marked)."""
    g = pd.gamma.values[:, None] * np.ones_like(pd.eta.values)[None, :]
    e = pd.eta.values[None, :] * np.ones_like(pd.gamma.values)[:, None]
    dom = np.full(g.shape, "", dtype=object)
    for _, _, state, mask in paper_regions(g, e):
        dom[mask] = state
    return xr.Dataset(
        {
            "dominant": (("gamma", "eta"), dom.astype(str)),
            "coexisting": (("gamma", "eta"), np.zeros(g.shape, dtype=bool)),
        },
        coords={"gamma": pd.gamma.values, "eta": pd.eta.values},
    )


def make(out: Path, quick: bool) -> Section:
    """Read the paper-size store under ``out``, rerun its finished disputed points to T/2,
    plot ours beside the paper's regions and compare them region by region."""
    if quick:
        raise ValueError("paper_diagram runs only in full mode (chaosfil reproduce --full)")
    return section(Path(out), PAPER_SIZES, DISPUTED)


def section(out: Path, sz: Sizes, disputed: tuple[tuple[float, float], ...]) -> Section:
    """:func:`make` for a diagram of sizes ``sz`` in ``out / STORE``, checking ``disputed``."""
    with warnings.catch_warnings():
        # console noise: the solver redoing a sampling interval at a smaller dt is routine for
        # strongly bent (trapped) filaments; failures still show in the tracks' status
        warnings.filterwarnings("ignore", message=".*adapted dt", category=UserWarning)
        pd = read_paper(out / STORE, sz)
        checks = half_checks(pd, sz, disputed, out / HALF_STORE)
    fig, axes = figure(2, size=(5.6, 3.8))
    plot_phase_diagram(pd, axes[0, 0])
    n_done, n_all = int(pd.finished.sum()), int(pd.finished.size)
    count = f"all {n_all}" if n_done == n_all else f"{n_done} of {n_all}"
    axes[0, 0].set_title(f"ours: {count} points, {sz.n_ic} ICs, T = {sz.t_end:g}")
    plot_phase_diagram(_paper_panel(pd), axes[0, 1])
    axes[0, 1].set_title("the paper's regions (main text)")
    axes[0, 0].set(xlim=axes[0, 1].get_xlim(), ylim=axes[0, 1].get_ylim())  # the whole grid
    name = save(fig, out / "fig5a_paper.png")
    states = ", ".join(STATES)
    text = (
        f"{count.capitalize()} points of the paper-size diagram are finished (store "
        f"`{STORE}`"
        + ("" if n_done == n_all else "; resume it with `chaosfil phase-diagram`")
        + ", docs/phase_diagram_cluster.md). "
        f"States ({states}) by the MSD exponent and trapping evidence (`chaosfil.classify`), "
        f"the criteria of the affordable diagram. The right panel draws the paper's regions "
        "as its text states them; its coexistence circles are not reproduced there.\n\n"
        + _checks_text(pd, checks, sz)
    )
    return Section(
        "Fig. 5a at the paper's size",
        [name],
        phase_rows(pd, sz),
        text,
        sizes=sz,
    )
