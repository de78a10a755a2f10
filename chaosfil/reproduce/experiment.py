"""The experiment's twin: flexible filaments in a bounded 9 x 9 vortex array (Table S3, Fig. 5b-c).

The paper's ribbons move in a 9 x 9 roller array and leave it at its edge; their step lengths
favour a truncated power law (TPL) at gamma = 0.82 and 1.26 and a truncated exponential (TE) at
gamma = 1.5 (supplement, Table S3), so the experimental Lévy/Brownian boundary sits near
gamma = 1.4 where the unbounded simulations put it at 1.15. The paper suggests the roller
boundaries cause the difference without testing it. Here the same filaments are simulated
twice from the same initial conditions near the centre of the array: in
:class:`~chaosfil.domain.BoundedArray` ``(9, 9)`` until their centre of mass leaves it (or a
stated cap), and on the unbounded lattice for the same cap. Both are fitted with TPL vs TE
(``fit_step_lengths(..., models=("tpl", "te"))``); the weights' uncertainty is a bootstrap over
trajectories. A gamma scan at one eta in the experiment's range locates the TPL -> TE change in
both geometries.

Units: lengths in L, time in L/U0; ``W = 1/gamma``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chaosfil import plots
from chaosfil.domain import EXITED, BoundedArray
from chaosfil.flexible import Flexible
from chaosfil.flows import CellularFlow
from chaosfil.plots import figure, save
from chaosfil.reproduce.criteria import Contains, Estimate, Threshold
from chaosfil.reproduce.report import Progress, Row, Section, mode_of
from chaosfil.runner import run
from chaosfil.scene import RandomIC, Scene
from chaosfil.transport import fit_step_lengths, step_lengths
from chaosfil.transport.fits import StepLengthFit

__all__ = [
    "CASES",
    "Case",
    "Sizes",
    "SIZES",
    "Twin",
    "simulate",
    "tpl_weight",
    "boundary",
    "answer",
    "plot_ccdfs",
    "plot_scan",
    "make",
]

#: The experiment's roller array.
ARRAY = BoundedArray(9, 9)


@dataclass(frozen=True)
class Case:
    """One row group of Table S3: ``gamma``, ``eta`` and the experiment's TPL Akaike weight
    (TE's is ``1 - w_tpl``)."""

    gamma: float
    eta: float
    w_tpl: float
    note: str = ""

    @property
    def preferred(self) -> str:
        """The experiment's better model: ``"tpl"`` or ``"te"``."""
        return "tpl" if self.w_tpl > 0.5 else "te"


#: Supplement, Table S3 (52 trajectories per case). The last case's two rows both read
#: "truncated power law" (1 and 0); by the pattern of the table (TE first) and the text
#: ("for gamma = 1.5 ... better supports truncated exponential") TE has w = 1.
CASES: tuple[Case, ...] = (
    Case(0.82, 25.0, 0.95),
    Case(1.26, 35.0, 1.0),
    Case(1.26, 85.0, 1.0),
    Case(1.26, 112.0, 0.96),
    Case(1.5, 118.0, 0.0),
    Case(1.5, 166.0, 0.0, "the table labels both rows TPL; read as TE w = 1"),
)
#: The experiment's number of trajectories per case (Fig. 5b-c, Table S3).
PAPER_TRAJECTORIES = 52
#: The experimental boundary (main text) and the simulated one (Fig. 2b, 5a).
GAMMA_EXPERIMENT, GAMMA_SIMULATION = 1.4, 1.15


@dataclass(frozen=True)
class Sizes:
    """``n_traj`` trajectories per case from ``RandomIC`` in the centre vortex, flexible
    filaments of ``n_points`` grid points, sampled every ``dt_sample`` up to ``t_cap`` (L/U0);
    turning points with ``l_min = factor W``; ``n_boot`` bootstrap resamples of trajectories;
    the scan over ``scan_gammas`` at ``scan_eta`` with ``scan_traj`` trajectories each; the
    solver's time stepping ``scheme`` (``Flexible.scheme``, as the flexible section's)."""

    n_traj: int
    t_cap: float
    n_points: int
    dt_sample: float
    factor: float
    n_boot: int
    scan_gammas: tuple[float, ...]
    scan_eta: float
    scan_traj: int
    seed: int = 0
    scheme: str = "auto"


SIZES: dict[str, Sizes] = {
    "quick": Sizes(8, 300.0, 31, 0.5, 1.5, 50, (1.0, 1.5), 85.0, 8),
    "full": Sizes(
        PAPER_TRAJECTORIES,
        1000.0,
        101,
        0.2,
        1.5,
        200,
        (1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6),
        85.0,
        104,
    ),
}


@dataclass
class Twin:
    """One ``(gamma, eta)`` run in one geometry.

    ``steps``: per-trajectory step lengths (L); ``exited``: trajectories that left the array
    before the cap (bounded only); ``l_min``: the fit's lower bound (L); ``l_max``: the
    truncation given (the array's diagonal when bounded; ``None``: the sample maximum);
    ``w``: TPL weight with its bootstrap interval; ``fit``: the TPL vs TE fit of all steps
    (``None`` when there are too few)."""

    gamma: float
    eta: float
    bounded: bool
    steps: list[np.ndarray]
    exited: int
    n: int
    l_min: float
    l_max: float | None
    w: Estimate
    fit: StepLengthFit | None


def _scene(gamma: float, eta: float, n: int, sizes: Sizes, bounded: bool) -> Scene:
    flow = CellularFlow(gamma)
    W = flow.W
    x0, y0 = ARRAY.centre(flow)
    box = (x0 - W / 2, x0 + W / 2, y0 - W / 2, y0 + W / 2)  # the centre vortex
    return Scene(
        flow,
        ic=RandomIC(n, sizes.seed, box=box),
        t_end=sizes.t_cap,
        dt_sample=sizes.dt_sample,
        filament=Flexible(eta, n=sizes.n_points, scheme=sizes.scheme),
        domain=ARRAY if bounded else None,
        observe=["trajectory"],
    )


def tpl_weight(
    steps: list[np.ndarray], l_min: float, l_max: float | None, n_boot: int, seed: int = 0
) -> tuple[Estimate, StepLengthFit | None]:
    """Akaike weight of TPL against TE on the pooled ``steps`` (``l >= l_min``; truncation
    ``l_max``, or the sample maximum when ``None``), with the central 95 % range of the weight
    over ``n_boot`` resamples of whole trajectories, and the fit of all steps. NaN
    (inconclusive) and no fit when there are too few steps; ``n`` is the number of steps
    fitted."""
    pooled = np.concatenate(steps) if steps else np.zeros(0)
    try:
        fit = fit_step_lengths(pooled, l_min, l_max, models=("tpl", "te"))
    except ValueError:
        return Estimate(float("nan"), n=int(np.sum(pooled >= l_min))), None
    w0 = float(fit.family_weights["truncated_power_law"])
    rng = np.random.default_rng(seed)
    ws = []
    for _ in range(n_boot):
        pick = rng.integers(0, len(steps), len(steps))
        sample = np.concatenate([steps[i] for i in pick])
        try:
            f = fit_step_lengths(sample, l_min, l_max, models=("tpl", "te"))
        except ValueError:
            continue
        ws.append(float(f.family_weights["truncated_power_law"]))
    if len(ws) < max(10, n_boot // 2):
        return Estimate(w0, n=fit.n), fit
    lo, hi = np.percentile(ws, [2.5, 97.5])
    return Estimate(w0, float(lo), float(hi), n=fit.n), fit


def simulate(gamma: float, eta: float, n: int, sizes: Sizes, bounded: bool, seed: int = 0) -> Twin:
    """Run ``n`` filaments at ``(gamma, eta)`` (bounded array or unbounded lattice), extract
    their steps and the bootstrapped TPL weight."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*adapted dt", category=UserWarning)
        ds = run(_scene(gamma, eta, n, sizes, bounded))
    W = 1.0 / gamma
    l_min = sizes.factor * W
    steps = []
    for m in range(ds.sizes["member"]):
        x, y = ds.x.values[m], ds.y.values[m]
        ok = np.isfinite(x) & np.isfinite(y)
        steps.append(step_lengths(x[ok], y[ok], l_min=l_min) if ok.sum() > 2 else np.zeros(0))
    exited = int(np.sum(ds.status.values.astype(str) == EXITED)) if bounded else 0
    l_max = float(math.hypot(ARRAY.nx, ARRAY.ny) * W) if bounded else None
    w, fit = tpl_weight(steps, l_min, l_max, sizes.n_boot, seed)
    return Twin(gamma, eta, bounded, steps, exited, n, l_min, l_max, w, fit)


def boundary(twins: list[Twin]) -> Estimate:
    """Where TPL first gives way to TE along a gamma scan (``twins`` in increasing gamma).

    A gamma is *TPL* when its TPL weight interval lies above 1/2, *TE* when it lies below, and
    unsettled otherwise. The change lies between the first TE gamma that follows a TPL gamma
    and the last TPL gamma before it: the interval is those two gammas, the value their
    midpoint. With TE gammas and no TPL one before them, the change lies below the scan:
    ``(0, first TE gamma]``; with TPL gammas and no TE one after them, above it:
    ``[last TPL gamma, inf)``. NaN (inconclusive) when no gamma is settled. A return to TPL at
    larger gamma is reported by :func:`answer`, not here.
    """
    tw = sorted((t for t in twins if t.w.finite), key=lambda t: t.gamma)
    tpl = [t.gamma for t in tw if t.w.interval[0] > 0.5]
    te = [t.gamma for t in tw if t.w.interval[1] < 0.5]
    n = len(twins)
    for g in te:
        before = [h for h in tpl if h < g]
        if before:
            lo = max(before)
            return Estimate(0.5 * (lo + g), lo, g, n=n)
    if te:
        return Estimate(te[0], 0.0, te[0], n=n)
    if tpl:
        return Estimate(tpl[-1], tpl[-1], math.inf, n=n)
    return Estimate(float("nan"), n=n)


def _returns(twins: list[Twin], e: Estimate) -> list[float]:
    """Gammas above a located change whose weights prefer TPL again."""
    if not math.isfinite(e.value) or math.isinf(e.interval[1]):
        return []
    return [
        t.gamma for t in twins if t.w.finite and t.w.interval[0] > 0.5 and t.gamma > e.interval[1]
    ]


def _where(e: Estimate) -> str:
    """Where a :func:`boundary` lies, in words."""
    lo, hi = e.interval
    if not math.isfinite(e.value):
        return "is not located by the scan (weights unsettled at every γ)"
    if lo == 0.0:
        return f"lies below the scan (no γ prefers TPL; TE from γ = {hi:g})"
    if math.isinf(hi):
        return f"lies above the scan (no γ prefers TE; TPL up to γ = {lo:g})"
    return f"lies between γ = {lo:g} and {hi:g}"


def _w_text(t: Twin) -> str:
    return "n/a (too few steps)" if not math.isfinite(t.w.value) else str(t.w)


def _table(cases: tuple[Case, ...], twins: dict[tuple[float, float, bool], Twin]) -> str:
    lines = [
        "| (γ, η) | experiment w_TPL (w_TE) | bounded 9 × 9: w_TPL [95 %], steps, exited "
        "| unbounded: w_TPL [95 %], steps |",
        "|---|---|---|---|",
    ]
    for c in cases:
        b, u = twins[(c.gamma, c.eta, True)], twins[(c.gamma, c.eta, False)]
        lines.append(
            f"| ({c.gamma:g}, {c.eta:g}) | {c.w_tpl:g} ({1 - c.w_tpl:g}) "
            f"| {_w_text(b)}, {b.w.n}, {b.exited}/{b.n} | {_w_text(u)}, {u.w.n} |"
        )
    return "\n".join(lines)


def _scan_table(scan: dict[bool, list[Twin]]) -> str:
    lines = ["| γ | bounded: w_TPL [95 %] (steps, exited) | unbounded: w_TPL [95 %] (steps) |"]
    lines.append("|---|---|---|")
    for b, u in zip(scan[True], scan[False], strict=True):
        lines.append(
            f"| {b.gamma:g} | {_w_text(b)} ({b.w.n}, {b.exited}/{b.n}) | {_w_text(u)} ({u.w.n}) |"
        )
    return "\n".join(lines)


def _preferred_weight(c: Case, t: Twin) -> Estimate:
    """Our weight of the experiment's preferred model (TE's is one minus TPL's)."""
    if c.preferred == "tpl":
        return t.w
    lo, hi = t.w.interval
    return Estimate(1.0 - t.w.value, 1.0 - hi, 1.0 - lo, n=t.w.n)


def _rows(
    cases: tuple[Case, ...],
    twins: dict[tuple[float, float, bool], Twin],
    scan: dict[bool, list[Twin]],
    sizes: Sizes,
) -> list[Row]:
    rows = []
    for c in cases:
        b, u = twins[(c.gamma, c.eta, True)], twins[(c.gamma, c.eta, False)]
        name, other = ("TPL", "TE") if c.preferred == "tpl" else ("TE", "TPL")
        note = [f"{b.exited}/{b.n} left the array before T = {sizes.t_cap:g}"]
        uw = _preferred_weight(c, u)
        if uw.finite:
            note.append(f"unbounded lattice: {name} w = {uw}")
        rows.append(
            Row(
                f"Table S3 (γ {c.gamma:g}, η {c.eta:g}): Akaike weight of {name} vs {other}, "
                "bounded 9 × 9 array",
                f"w = {max(c.w_tpl, 1 - c.w_tpl):g} ({name})" + (f"; {c.note}" if c.note else ""),
                _preferred_weight(c, b),
                Threshold(0.5),
                note="; ".join(note),
            )
        )
    for bounded, paper, label in (
        (True, GAMMA_EXPERIMENT, "bounded 9 × 9 array"),
        (False, GAMMA_SIMULATION, "unbounded lattice"),
    ):
        est = boundary(scan[bounded])
        rows.append(
            Row(
                f"γ where TPL gives way to TE, {label} (η {sizes.scan_eta:g})",
                f"≈ {paper:g} ("
                + ("experiment" if bounded else "simulated Lévy/Brownian boundary")
                + ")",
                est,
                Contains(paper),
                text=_where(est).replace("lies ", "", 1),
            )
        )
    return rows


def answer(scan: dict[bool, list[Twin]]) -> str:
    """One computed sentence: does confinement move the TPL/TE boundary toward 1.4?"""
    b, u = boundary(scan[True]), boundary(scan[False])
    text = (
        f"The TPL → TE change {_where(b)} in the bounded array and {_where(u)} on the "
        "unbounded lattice"
    )
    if math.isfinite(b.value) and math.isfinite(u.value):
        (b0, b1), (u0, u1) = b.interval, u.interval
        if b0 >= u1:
            text += ": confinement moves the change to larger γ"
            text += (
                f", as far as the experiment's {GAMMA_EXPERIMENT:g}"
                if b0 <= GAMMA_EXPERIMENT <= b1
                else f", but not to the experiment's {GAMMA_EXPERIMENT:g}"
            )
        elif b1 <= u0:
            text += (
                ": confinement moves the change to smaller γ, away from the experiment's "
                f"{GAMMA_EXPERIMENT:g}; this twin does not support the roller boundaries as the "
                "cause of the experiment's larger boundary"
            )
        else:
            text += ": the two overlap at this scan's resolution (no shift resolved)"
    for label, e, tw in (("bounded", b, scan[True]), ("unbounded", u, scan[False])):
        back = _returns(tw, e)
        if back:
            text += f". In the {label} scan TPL is preferred again at γ = " + ", ".join(
                f"{g:g}" for g in back
            )
    return text + "."


def plot_ccdfs(twins: dict[tuple[float, float, bool], Twin], cases: tuple[Case, ...]) -> Any:
    """Fig. 5b-c style: C(l) of the bounded runs of the first TPL case and the first TE case
    of ``cases``, with both truncated fits."""
    picks = [next(c for c in cases if c.preferred == k) for k in ("tpl", "te")]
    fig, axes = figure(ncols=len(picks))
    for ax, c in zip(axes[0], picks, strict=True):
        t = twins[(c.gamma, c.eta, True)]
        if t.fit is None:
            ax.text(0.5, 0.5, "too few steps to fit", transform=ax.transAxes, ha="center")
        else:
            plots.step_length_ccdf(t.fit, ax=ax)
        ax.set_title(f"bounded 9 × 9: γ = {c.gamma:g}, η = {c.eta:g}", fontsize=9)
    return fig


def plot_scan(scan: dict[bool, list[Twin]]) -> Any:
    """TPL weight against gamma, bounded and unbounded, with the bootstrap intervals."""
    fig, axes = figure()
    ax = axes[0, 0]
    for bounded, style in ((True, "o-"), (False, "s--")):
        tw = [t for t in scan[bounded] if t.w.finite]
        g = np.array([t.gamma for t in tw])
        w = np.array([t.w.value for t in tw])
        lo = np.array([t.w.interval[0] for t in tw])
        hi = np.array([t.w.interval[1] for t in tw])
        ax.errorbar(
            g,
            w,
            yerr=[w - lo, hi - w],
            fmt=style,
            capsize=2,
            ms=4,
            label="bounded 9 × 9" if bounded else "unbounded",
        )
    ax.axhline(0.5, color="0.6", lw=0.8)
    ax.axvline(GAMMA_EXPERIMENT, color="tab:red", lw=0.8, ls=":", label="experiment ≈ 1.4")
    ax.axvline(GAMMA_SIMULATION, color="tab:blue", lw=0.8, ls=":", label="simulation ≈ 1.15")
    ax.set(xlabel=r"$\gamma = L/W$", ylabel="Akaike weight of TPL vs TE", ylim=(-0.05, 1.05))
    ax.legend(fontsize=7)
    return fig


def make(out: Path, quick: bool) -> Section:
    """Table S3 cases bounded and unbounded, the gamma scan, the C(l) figure, the answer."""
    sz = SIZES[mode_of(quick)]
    out = Path(out)
    bar = Progress(
        f"experiment twin ({sz.n_traj} filaments × T ≤ {sz.t_cap:g} per case and geometry)",
        2 * (len(CASES) + len(sz.scan_gammas)),
        show=not quick,
    )
    twins: dict[tuple[float, float, bool], Twin] = {}
    for c in CASES:
        for bounded in (True, False):
            twins[(c.gamma, c.eta, bounded)] = t = simulate(c.gamma, c.eta, sz.n_traj, sz, bounded)
            bar.step(
                f"γ = {c.gamma:g}, η = {c.eta:g}, {'bounded' if bounded else 'unbounded'}: "
                f"w_TPL = {_w_text(t)}"
            )
    scan: dict[bool, list[Twin]] = {True: [], False: []}
    for g in sz.scan_gammas:
        for bounded in (True, False):
            t = simulate(g, sz.scan_eta, sz.scan_traj, sz, bounded, seed=1)
            scan[bounded].append(t)
            bar.step(
                f"scan γ = {g:g}, {'bounded' if bounded else 'unbounded'}: w_TPL = {_w_text(t)}"
            )
    names = [
        save(plot_ccdfs(twins, CASES), out / "experiment_ccdf.png"),
        save(plot_scan(scan), out / "experiment_scan.png"),
    ]
    text = (
        f"Flexible filaments (n = {sz.n_points}) from {sz.n_traj} random ICs in the centre "
        f"vortex of a {ARRAY.nx} × {ARRAY.ny} block (`BoundedArray`), run until their centre "
        f"of mass leaves it or T = {sz.t_cap:g}, sampled every {sz.dt_sample:g}; the same ICs "
        f"on the unbounded lattice to T = {sz.t_cap:g}. The flow is the lattice flow "
        f"everywhere: the array is a finite window on it (tracks end where the centre of mass "
        f"leaves the block), not a model of the roller walls or of the tank's edge. Steps "
        f"from turning points with l_min = "
        f"{sz.factor:g} W, fitted with TPL vs TE on l ≥ l_min (bounded: l_max = the array's "
        f"diagonal {math.hypot(ARRAY.nx, ARRAY.ny):.2f} W; unbounded: l_max = the sample "
        f"maximum, an estimated parameter); weight intervals: central 95 % of {sz.n_boot} "
        f"bootstrap resamples of trajectories. The experiment had {PAPER_TRAJECTORIES} "
        f"trajectories per case.\n\n"
        + _table(CASES, twins)
        + f"\n\nScan at η = {sz.scan_eta:g}, {sz.scan_traj} trajectories per γ:\n\n"
        + _scan_table(scan)
        + "\n\n"
        + answer(scan)
    )
    return Section(
        "Experiment twin: bounded 9 × 9 array (Table S3, Fig. 5b–c)",
        names,
        _rows(CASES, twins, scan, sz),
        text,
        sizes=sz,
    )
