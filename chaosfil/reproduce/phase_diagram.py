"""Fig. 5a: the (gamma, eta) phase diagram of transport states, at reduced size in quick mode."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from scipy import stats

from chaosfil import plots
from chaosfil.classification import STATES
from chaosfil.pipelines.phase_diagram import COEXIST_SHARE, phase_diagram
from chaosfil.plots import figure, save
from chaosfil.reproduce.criteria import AGREES, Bracket, Each, Estimate, Some, Threshold, wilson
from chaosfil.reproduce.report import Row, Section, mode_of

__all__ = [
    "Sizes",
    "SIZES",
    "PAPER_SIZES",
    "CHECK_POINTS",
    "DISPUTED",
    "Check",
    "dominant_state",
    "grid_index",
    "convergence",
    "convergence_text",
    "plot_phase_diagram",
    "phase_rows",
    "paper_regions",
    "make",
]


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


#: Run sizes per mode. Full mode is a smaller diagram than the paper's: one eta per region of
#: Fig. 5a and a second inside each, gammas across the Lévy/Brownian boundary at 1.15, the
#: paper's grid ``n = 101``; :func:`convergence` checks it at :data:`CHECK_POINTS`. The
#: paper-size diagram (:data:`PAPER_SIZES`) is a long resumable run of its own; the costs of
#: both: docs/reproduction.md, docs/phase_diagram_cluster.md.
SIZES: dict[str, Sizes] = {
    "quick": Sizes((0.8, 1.0, 1.2, 1.4), (0.0, 0.5, 50.0, 1000.0), 4, 300.0, 31, (5.0, 30.0)),
    "full": Sizes(
        (0.6, 0.8, 1.0, 1.1, 1.2, 1.4), (0.0, 1.0, 10.0, 30.0, 100.0, 1000.0), 16, 4000.0, 101, None
    ),
}
#: The paper's diagram (Fig. 5a: gamma 0.5 to 1.6, eta 0 to 1000, 32 ICs, T = 2e4, ds = 1e-2):
#: ``chaosfil phase-diagram --jobqueue ...`` (docs/phase_diagram_cluster.md).
PAPER_SIZES = Sizes(
    tuple(float(g) for g in np.round(np.arange(0.5, 1.61, 0.1), 2)),
    (0.0, 0.1, 0.5, 1.0, 5.0, 10.0, 30.0, 50.0, 100.0, 300.0, 1000.0),
    32,
    2e4,
    101,
    None,
)
#: Points (gamma, eta) of the convergence check, one per region of Fig. 5a (Lévy, Brownian,
#: ballistic, trapped); quick mode checks the first two.
CHECK_POINTS: dict[str, tuple[tuple[float, float], ...]] = {
    "quick": ((0.8, 0.5), (1.4, 0.5)),
    "full": ((0.8, 1.0), (1.4, 1.0), (1.0, 30.0), (1.0, 1000.0)),
}
#: Points (gamma, eta) of the affordable diagram (``SIZES["full"]``) where its Fig. 5a rows
#: differed from the paper or were inconclusive at the point (the "differs at" and "open at"
#: points of the report's verdicts, region by region: trapped, ballistic, Lévy, Brownian) in
#: the run that ordered the paper-size one, which computes them first (``chaosfil
#: phase-diagram --first-disputed``) and reruns them to T/2. All lie on the paper's grid. The
#: test suite checks that they include every such point of the committed report record (a
#: later realization of the chaotic members may settle some of them).
DISPUTED: tuple[tuple[float, float], ...] = (
    (1.2, 100.0), (1.4, 100.0), (0.6, 100.0), (1.0, 100.0), (1.1, 100.0),
    (0.6, 10.0), (0.6, 30.0), (0.8, 10.0), (0.8, 30.0), (1.0, 10.0),
    (1.2, 10.0), (1.2, 30.0), (1.4, 10.0), (1.4, 30.0),
    (0.6, 0.0), (0.6, 1.0), (0.8, 1.0),
    (1.2, 0.0), (1.2, 1.0), (1.4, 0.0), (1.4, 1.0),
)  # fmt: skip
#: The paper's track length and grid behind Fig. 5a; smaller runs get a caveat on the rows
#: they fail to settle.
PAPER_T, PAPER_N = PAPER_SIZES.t_end, PAPER_SIZES.n_points
#: The paper's Lévy/Brownian boundary below eta ~ 10 ("around 1.15", main text), and how near
#: counts as near it: one step of the paper's gamma grid either side.
GAMMA_C, GAMMA_C_NEAR = 1.15, 0.1


_COLORS = plots.STATE_COLORS


def plot_phase_diagram(pd: xr.Dataset, ax: Any = None) -> Any:
    """Fig. 5a: dominant state per point (colour), coexisting states circled.

    ``pd`` is a :func:`chaosfil.phase_diagram` result; draws into ``ax`` (a new figure's axes
    by default) and returns it. Drawn by :func:`chaosfil.plots.phase_diagram` (the rigid row,
    ``eta = 0``, a decade below the smallest ``eta > 0`` on the log axis).
    """
    return plots.phase_diagram(pd, colors=_COLORS, ax=ax)


def _point_states(pd: xr.Dataset, where: np.ndarray) -> dict[str, list[str]]:
    """Per point of ``where`` (gamma, eta mask), named ``(γ g, η e)``: its members' states
    (members without one, ``None`` or NaN, left out)."""
    st = pd.state_member.values
    return {
        f"(γ {float(pd.gamma[i]):g}, η {float(pd.eta[j]):g})": [
            str(s) for s in st[i, j] if s is not None and s == s
        ]
        for i, j in zip(*np.nonzero(where), strict=True)
    }


def _share(pd: xr.Dataset, state: str, where: np.ndarray) -> dict[str, Any]:
    """Per point of ``where`` (gamma, eta mask): fraction of members in ``state`` with its
    Wilson interval."""
    return {
        name: wilson(members.count(state), len(members))
        for name, members in _point_states(pd, where).items()
    }


def _dominant(pd: xr.Dataset, where: np.ndarray) -> str:
    sel = pd.dominant.values[where]
    vals, counts = np.unique(sel, return_counts=True)
    return ", ".join(f"{v} at {c}/{sel.size} points" for v, c in zip(vals, counts, strict=True))


def paper_regions(g: np.ndarray, e: np.ndarray) -> list[tuple[str, str, str, np.ndarray]]:
    """The regions of the paper's Fig. 5a on a grid (``g``, ``e``: gamma and eta of every
    point, same shape): ``(name, the paper's words, state, mask)`` for trapping at
    ``eta >~ 100``, the ballistic band ``10 <~ eta < 100`` and, below ``eta ~ 10``, Lévy walks
    for ``gamma <`` :data:`GAMMA_C` and Brownian ones above it (main text, "Flexible filament
    simulations")."""
    return [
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


def phase_rows(pd: xr.Dataset, sizes: Sizes, checks: Sequence[Check] = ()) -> list[Row]:
    """The paper's regions of Fig. 5a: per point, the fraction of members in the region's
    state must exceed 1/2 (95 % Wilson interval). A region holding a checked point whose
    dominant state moves when T or the member count doubles says so in its note. Only the
    ``finished`` points of a partly computed diagram (:func:`read_phase_diagram
    <chaosfil.pipelines.phase_diagram.read_phase_diagram>`) are compared, and the note says
    how many of the region's points that is."""
    e = pd.eta.values[None, :] * np.ones_like(pd.gamma.values)[:, None]
    g = pd.gamma.values[:, None] * np.ones_like(pd.eta.values)[None, :]
    small = []
    if sizes.t_end < PAPER_T:
        small.append(f"tracks of T = {sizes.t_end:g} (paper {PAPER_T:g})")
    if sizes.n_points < PAPER_N:
        small.append(f"n = {sizes.n_points} grid points per filament (paper {PAPER_N})")
    regions = paper_regions(g, e)
    finished = pd.finished.values if "finished" in pd else np.ones(e.shape, dtype=bool)
    rows = []
    for name, paper, state, region in regions:
        where = region & finished
        if not where.any():
            continue
        ours = _share(pd, state, where)
        crit = Each(Threshold(0.5))
        note = [f"dominant: {_dominant(pd, where)}"]
        if not finished[region].all():
            note.append(f"{int(where.sum())} of {int(region.sum())} points of the region finished")
        coex = int(pd.coexisting.values[where].sum())
        if coex:
            note.append(f"coexisting states at {coex} point(s)")
        for c in checks:
            i = int(np.argmin(np.abs(pd.gamma.values - c.gamma)))
            j = int(np.argmin(np.abs(pd.eta.values - c.eta)))
            if where[i, j] and not c.unchanged:
                d = c.dominant
                note.append(
                    f"not converged at (γ {c.gamma:g}, η {c.eta:g}): dominant {d[0]}, "
                    f"{d[1]} at 2T, {d[2]} at 2× members"
                )
        if state in ("levy", "brownian"):
            nu = pd.nu_median.values[where]
            note.append("median ν " + ", ".join(f"{v:.2f}" for v in nu))
        if small and crit.verdict(ours) != AGREES:
            note.append(_caveat(small))
        rows.append(
            Row(
                f"Fig. 5a region {name}: fraction of members {state}",
                paper,
                ours,
                crit,
                note="; ".join(note),
            )
        )
    rows.append(_boundary_row(pd, finished, small))
    rows.append(_coexistence_row(pd, finished))
    return rows


def _bonferroni_z(m: int) -> float:
    """``z`` of two-sided 95 % intervals over ``m`` points tested together (Bonferroni:
    ``1 - 0.05 / (2 m)``; ``m = 0`` as one)."""
    return float(stats.norm.ppf(1 - 0.05 / (2 * max(m, 1))))


def _caveat(small: Sequence[str]) -> str:
    """The note of a row that a run smaller than the paper's (``small``: how) fails to
    settle."""
    return (
        "not settled at "
        + " and ".join(small)
        + ": finite-time exponents of short tracks are biased"
    )


def _boundary(gammas: np.ndarray, shares: list[Estimate]) -> Estimate:
    """Where the Brownian share of one eta row's walkers crosses 1/2 (``gammas`` and their
    share estimates): the bracket of :class:`~chaosfil.reproduce.criteria.Bracket`, ``lo``
    the largest gamma settled Lévy (whole interval below 1/2; −∞ without one) and ``hi`` the
    smallest settled Brownian (whole interval above; ∞ without one; ``lo > hi`` where the
    states interleave); the value is the first crossing of the point shares through 1/2 in
    gamma order, linear in gamma (NaN without one)."""
    order = np.argsort(gammas)
    g = [float(gammas[k]) for k in order]
    sh = [shares[k] for k in order]
    lo = max((x for x, s in zip(g, sh, strict=True) if s.interval[1] < 0.5), default=-np.inf)
    hi = min((x for x, s in zip(g, sh, strict=True) if s.interval[0] > 0.5), default=np.inf)
    value = float("nan")
    for k in range(len(g) - 1):
        p0, p1 = sh[k].value, sh[k + 1].value
        if p0 < 0.5 <= p1:
            value = g[k] + (0.5 - p0) / (p1 - p0) * (g[k + 1] - g[k])
            break
    return Estimate(value, float(lo), float(hi), sum(s.n or 0 for s in sh))


def _boundary_row(pd: xr.Dataset, finished: np.ndarray, small: Sequence[str] = ()) -> Row:
    """The paper's Lévy/Brownian boundary near :data:`GAMMA_C` for eta < 10: per eta row, the
    walkers' (Lévy or Brownian members') Brownian share at each finished gamma, bracketed by
    :func:`_boundary` from Wilson intervals corrected for the number of points tested
    (Bonferroni: ``z`` at ``1 - 0.05 / (2 M)``), judged by
    :class:`~chaosfil.reproduce.criteria.Bracket` within ``GAMMA_C ± GAMMA_C_NEAR``.
    ``small``: what makes the run smaller than the paper's (a caveat where it does not
    agree)."""
    st = pd.state_member.values
    rows: dict[str, tuple[list[float], list[tuple[int, int]]]] = {}
    empty, n_row = [], 0
    for j, eta in enumerate(pd.eta.values):
        if eta >= 10:
            continue
        n_row += pd.gamma.size
        gammas, counts = [], []
        for i, g in enumerate(pd.gamma.values):
            walkers = [m for m in st[i, j] if m in ("levy", "brownian")] if finished[i, j] else []
            if walkers:
                gammas.append(float(g))
                counts.append((walkers.count("brownian"), len(walkers)))
        if gammas:
            rows[f"η {float(eta):g}"] = (gammas, counts)
        elif finished[:, j].any():
            empty.append(f"η {float(eta):g}")
    m = sum(len(g) for g, _ in rows.values())
    z = _bonferroni_z(m)
    ours = {
        name: _boundary(np.array(g), [wilson(k, n, z=z) for k, n in c])
        for name, (g, c) in rows.items()
    }
    crit = Each(Bracket(GAMMA_C, GAMMA_C_NEAR))
    note = [
        f"bracket: the largest γ whose walkers (Lévy or Brownian members) are settled Lévy "
        f"(the Brownian share's whole interval below 1/2) and the smallest settled Brownian "
        f"(whole interval above), intervals at z = {z:.2f} for {m} points tested; ±∞: none "
        "settled; value: the first crossing of the shares through 1/2, linear in γ (nan: none)"
    ]
    inverted = [name for name, e in ours.items() if e.lo > e.hi]  # type: ignore[operator]
    if inverted:
        note.append("Lévy above Brownian (interleaved states) at " + ", ".join(inverted))
    if empty:
        note.append("no walkers at " + ", ".join(empty))
    fin = int(sum(finished[:, j].sum() for j, e in enumerate(pd.eta.values) if e < 10))
    if fin < n_row:
        note.append(f"{fin} of {n_row} points below η = 10 finished")
    if small and crit.verdict(ours) != AGREES:
        note.append(_caveat(small))
    return Row(
        "Fig. 5a Lévy/Brownian boundary γ_c below η ≈ 10 (walkers' Brownian share = 1/2)",
        f"near γ = {GAMMA_C:g}, for every η ≲ 10",
        ours,
        crit,
        note="; ".join(note),
    )


def _coexistence_row(pd: xr.Dataset, finished: np.ndarray) -> Row:
    """The paper's circles: ballistic and trapped members at one point. Per finished point
    holding both, the smaller of the two fractions, with a Wilson interval at the 95 % level
    corrected for the number of points tested (Bonferroni: ``z`` at ``1 - 0.05 / (2 M)``);
    the claim holds where that share's whole interval exceeds :data:`COEXIST_SHARE`. A point
    without one of the two states is not tested, so the row agrees or stays open."""
    counts = {
        name: (min(members.count("ballistic"), members.count("trapped")), len(members))
        for name, members in _point_states(pd, finished).items()
    }
    tested = {name: kn for name, kn in counts.items() if kn[0]}
    z = _bonferroni_z(len(tested))
    ours = {name: wilson(k, n, z=z) for name, (k, n) in tested.items()}
    n_fin = int(finished.sum())
    note = (
        f"{len(ours)} of {n_fin} points hold both states; intervals at z = {z:.2f} for "
        f"{len(ours)} points tested"
        if ours
        else f"none of {n_fin} points holds both states"
    )
    return Row(
        "Fig. 5a coexistence: smaller of the ballistic and trapped fractions at a point",
        "ballistic states coexist with trapping, depending on the ICs (circles)",
        ours,
        Some(Threshold(COEXIST_SHARE)),
        note=note,
    )


def dominant_state(states: Sequence[str]) -> str:
    """The most frequent of ``states`` (the first in sorted order on a tie)."""
    vals, counts = np.unique(np.asarray(states, dtype=str), return_counts=True)
    return str(vals[np.argmax(counts)])


def grid_index(pd: xr.Dataset, gamma: float, eta: float) -> tuple[int, int]:
    """Indices ``(i, j)`` of the point ``(gamma, eta)`` in the diagram ``pd``; ``ValueError``
    when it is not a point of its grid."""
    i = int(np.argmin(np.abs(pd.gamma.values - gamma)))
    j = int(np.argmin(np.abs(pd.eta.values - eta)))
    if not (np.isclose(pd.gamma.values[i], gamma) and np.isclose(pd.eta.values[j], eta)):
        raise ValueError(f"point (gamma {gamma:g}, eta {eta:g}) is not on the diagram's grid")
    return i, j


@dataclass(frozen=True)
class Check:
    """States at one point of the diagram at its sizes and with one size doubled.

    ``base``: every member's state at ``n_ic`` ICs and T; ``longer``: the same ICs tracked for
    2T (state per member, so changes are counted member by member); ``more``: ``n_ic`` further
    ICs (``RandomIC(n_ic, seed + 1)``) at T, pooled with ``base`` into ``2 n_ic`` members.
    """

    gamma: float
    eta: float
    base: tuple[str, ...]
    longer: tuple[str, ...]
    extra: tuple[str, ...]

    @property
    def dominant(self) -> tuple[str, str, str]:
        """Dominant state at (n, T), (n, 2T) and (2n, T)."""
        return (
            dominant_state(self.base),
            dominant_state(self.longer),
            dominant_state(self.base + self.extra),
        )

    @property
    def switched(self) -> int:
        """Members whose state changes when T doubles."""
        return int(sum(a != b for a, b in zip(self.base, self.longer, strict=True)))

    def shift(self, state: str) -> float:
        """Change of the fraction of members in ``state`` when the member count doubles."""
        both = self.base + self.extra
        return both.count(state) / len(both) - self.base.count(state) / len(self.base)

    @property
    def unchanged(self) -> bool:
        """Dominant state the same at all three sizes."""
        return len(set(self.dominant)) == 1


def convergence(
    pd: xr.Dataset, sizes: Sizes, points: Sequence[tuple[float, float]], out: Path | None
) -> list[Check]:
    """Rerun the diagram ``pd`` (run at ``sizes``) at ``points`` with T doubled and with the
    member count doubled (:class:`Check`); checkpointed under ``out`` when given."""
    checks = []
    for g, e in points:
        i, j = grid_index(pd, g, e)
        runs = {}
        for tag, t_end, seed in (("longer", 2 * sizes.t_end, 0), ("extra", sizes.t_end, 1)):
            store = None if out is None else out / f"check_{tag}_g{g:g}_e{e:g}"
            runs[tag] = phase_diagram(
                [g],
                [e],
                sizes.n_ic,
                t_end,
                n_points=sizes.n_points,
                window=sizes.window,
                seed=seed,
                store=store,
                progress=out is not None,
            )
        checks.append(
            Check(
                float(g),
                float(e),
                tuple(str(s) for s in pd.state_member.values[i, j]),
                tuple(str(s) for s in runs["longer"].state_member.values[0, 0]),
                tuple(str(s) for s in runs["extra"].state_member.values[0, 0]),
            )
        )
    return checks


def convergence_text(checks: Sequence[Check], sizes: Sizes) -> str:
    """A Markdown table of the checks and one computed summary sentence."""
    n, t = sizes.n_ic, sizes.t_end
    lines = [
        f"Convergence check at {len(checks)} points: the same {n} ICs tracked for 2T = "
        f"{2 * t:g}, and {n} further ICs pooled into {2 * n} members at T = {t:g}.",
        "",
        f"| (γ, η) | dominant at ({n}, T) | at ({n}, 2T) | members switching at 2T "
        f"| at ({2 * n}, T) | largest fraction change at {2 * n} members |",
        "|---|---|---|---|---|---|",
    ]
    for c in checks:
        d = c.dominant
        big = max(STATES, key=lambda s: abs(c.shift(s)))
        lines.append(
            f"| ({c.gamma:g}, {c.eta:g}) | {d[0]} | {d[1]} | {c.switched}/{len(c.base)} "
            f"| {d[2]} | {big} {c.shift(big):+.2f} |"
        )
    moved = [f"({c.gamma:g}, {c.eta:g})" for c in checks if not c.unchanged]
    lines += [
        "",
        "The dominant state is unchanged at every checked point."
        if not moved
        else "The dominant state changes at " + ", ".join(moved) + ": not converged there.",
    ]
    return "\n".join(lines)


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
        checks = convergence(
            pd, sz, CHECK_POINTS[mode_of(quick)], None if quick else out / "phase_diagram_store"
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
        + ".\n\n"
        + convergence_text(checks, sz)
    )
    return Section(
        "Fig. 5a: phase diagram in (gamma, eta)",
        [name],
        phase_rows(pd, sz, checks),
        text,
        sizes=sz,
    )
