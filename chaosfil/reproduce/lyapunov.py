"""Table S2 (Lyapunov spectra), Fig. 3a (lambda_1 vs gamma) and Fig. 3b–e (mechanism).

Table S2 is reproduced three ways per gamma:

* the paper's protocol — one trajectory from ``(0.1 W, 0.1 W, pi/6)`` over ``T = J tau`` with
  the paper's ``J`` and ``tau`` (a finite-time number that no integrator can match digit for
  digit: trajectories separate like ``e^{lambda_1 t}``, ``e^{0.39 * 190} ~ 1e32``);
* the finite-time distribution at the same ``T`` over random initial conditions in the unit
  cell (where the paper's value falls in it);
* a long-time ensemble mean with its standard error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chaosfil.chaos.lyapunov import LyapunovResult, lyapunov_spectrum
from chaosfil.flows import CellularFlow
from chaosfil.mechanism import (
    end_velocity_correlation,
    small_gamma_variance,
    uc_map,
    velocity_variance,
)
from chaosfil.reproduce.criteria import (
    Contains,
    Estimate,
    Ranking,
    Sign,
    Threshold,
    slope,
    spread,
)
from chaosfil.reproduce.report import Progress, Row, Section, mode_of
from chaosfil.runner import run
from chaosfil.scene import RandomIC, Scene

__all__ = [
    "PAPER_TABLE_S2",
    "paper_protocol",
    "ensemble",
    "table_s2",
    "fig3a",
    "plot_fig3a",
    "mechanism_data",
    "figure_mechanism",
    "table_rows",
    "fig3_rows",
    "make",
    "Sizes",
    "SIZES",
    "TOL_TABLE",
    "TOL_FIG3",
    "TOL_FIG3A",
]

#: Integrator tolerance of Table S2 (protocol and ensembles) and of C_v (Fig. 3b).
TOL_TABLE = 1e-10
TOL_FIG3 = 1e-8
#: Integrator tolerance of the Fig. 3a lambda_1 ensembles: the loosest whose lambda_1 at
#: gamma = 0.5 agrees with tol 1e-10 on the same ICs (docs/chaos_lyapunov.md, "Tolerance of
#: Fig. 3a").
TOL_FIG3A = 1e-7
#: Finite-time values needed before their central 95 % range is trusted to contain or exclude
#: the paper's single-trajectory value (the 2.5 % tails need >= 1 value each on average).
MIN_FINITE = 40

#: Supplement, Table S2: gamma -> (J, tau, (lambda_1, lambda_2, lambda_3)); IC (0.1W, 0.1W, pi/6).
PAPER_TABLE_S2: dict[float, tuple[int, float, tuple[float, float, float]]] = {
    0.7: (1070, 0.36, (0.22032, -0.00035, -0.23374)),
    1.0: (750, 0.25, (0.39158, 0.00045, -0.42781)),
    1.4: (540, 0.18, (0.71167, 0.00051, -0.73723)),
}


@dataclass(frozen=True)
class Sizes:
    """Ensemble sizes: ``quick`` for CI, the default for the paper's sizes."""

    n_table: int = 100  # members of the finite-time and long-time ensembles
    t_long: float = 2e4  # long-time ensemble T (L/U0)
    fig3a_gammas: tuple[float, ...] = tuple(np.round(np.arange(0.5, 1.61, 0.05), 2))
    fig3a_n: int = 400  # the paper's 400 ICs
    fig3a_t: float = 2e4  # the paper's 2e4
    mech_gammas: tuple[float, ...] = tuple(np.round(np.arange(0.3, 1.61, 0.1), 2))
    cv_members: int = 32
    cv_t_end: float = 500.0

    @classmethod
    def quick(cls) -> Sizes:
        return cls(
            n_table=8,
            t_long=400.0,
            fig3a_gammas=(0.5, 0.7, 0.9, 1.1, 1.3, 1.5),
            fig3a_n=8,
            fig3a_t=300.0,
            mech_gammas=(0.3, 0.6, 0.9, 1.2, 1.5),
            cv_members=6,
            cv_t_end=100.0,
        )


#: Run sizes per mode, used by :func:`make` (the report header lists them).
SIZES: dict[str, Sizes] = {"quick": Sizes.quick(), "full": Sizes()}


def _paper_ic(gamma: float) -> tuple[float, float, float]:
    w = 1.0 / gamma
    return (0.1 * w, 0.1 * w, math.pi / 6)


def paper_protocol(gamma: float, tol: float = TOL_TABLE) -> LyapunovResult:
    """One trajectory from the paper's IC over ``T = J tau`` with the paper's ``tau``."""
    j, tau, _ = PAPER_TABLE_S2[gamma]
    sc = Scene(CellularFlow(gamma), ic=_paper_ic(gamma), t_end=j * tau, tol=tol)
    return lyapunov_spectrum(sc, ic=np.array(_paper_ic(gamma)), tau=tau)


def ensemble(
    gamma: float,
    n: int,
    t_end: float,
    tau: float = 1.0,
    tol: float = TOL_TABLE,
    seed: int = 0,
    **kw: Any,
) -> LyapunovResult:
    """Spectra of ``n`` random rigid filaments in the unit cell (``RandomIC(n, seed)``)."""
    sc = Scene(CellularFlow(gamma), ic=RandomIC(n, seed), t_end=t_end, tol=tol)
    return lyapunov_spectrum(sc, tau=tau, **kw)


def table_s2(
    sizes: Sizes, tol: float = TOL_TABLE, show_progress: bool = False, progress: bool = False
) -> dict[float, dict[str, Any]]:
    """Per gamma: ``protocol`` (single trajectory), ``finite`` (ensemble at ``T = J tau``) and
    ``long`` (ensemble at ``sizes.t_long``) :class:`LyapunovResult`, and the paper's values.
    ``progress``: a line on stderr per gamma; ``show_progress``: a bar over the long
    ensemble."""
    out = {}
    bar = Progress(
        f"lyapunov, Table S2 ({sizes.n_table} ICs, T = Jτ and {sizes.t_long:g})",
        len(PAPER_TABLE_S2),
        show=progress,
    )
    for g, (j, tau, paper) in PAPER_TABLE_S2.items():
        out[g] = {
            "paper": np.array(paper),
            "J": j,
            "tau": tau,
            "protocol": paper_protocol(g, tol),
            "finite": ensemble(g, sizes.n_table, j * tau, tau=tau, tol=tol, n_history=1),
            "long": ensemble(
                g,
                sizes.n_table,
                sizes.t_long,
                tau=tau,
                tol=tol,
                n_history=200,
                show_progress=show_progress,
            ),
        }
        bar.step(f"γ = {g:g}")
    return out


def fig3a(
    gammas: Sequence[float],
    n: int,
    t_end: float,
    tau: float = 1.0,
    tol: float = TOL_FIG3A,
    seed: int = 0,
    show_progress: bool = False,
    progress: Progress | None = None,
) -> dict[str, np.ndarray]:
    """lambda_1 vs gamma (Fig. 3a): ``k = 1`` tangent vector, no div F, per gamma an ensemble
    of ``n`` random ICs at tolerance ``tol`` (:data:`TOL_FIG3A`). Returns arrays ``gamma``,
    ``mean``, ``stderr``, ``std``. ``progress``: one step per gamma."""
    rows = []
    for g in gammas:
        r = ensemble(
            g,
            n,
            t_end,
            tau=tau,
            tol=tol,
            seed=seed,
            k=1,
            div=False,
            n_history=1,
            show_progress=show_progress,
        )
        e = r.exponents[:, 0]
        rows.append((g, r.mean[0], r.stderr[0], np.nanstd(e, ddof=1)))
        if progress is not None:
            progress.step(f"γ = {g:g}: λ1 = {r.mean[0]:.3f}")
    a = np.array(rows)
    return {"gamma": a[:, 0], "mean": a[:, 1], "stderr": a[:, 2], "std": a[:, 3]}


def plot_fig3a(
    data: dict[str, np.ndarray], table: dict[float, dict[str, Any]] | None = None
) -> Any:
    """Fig. 3a: ensemble-mean lambda_1 with the member spread (bars, as in the paper) and the
    standard error (caps); Table S2's single-trajectory values as stars."""
    # matplotlib loads on the first figure, so `import chaosfil` stays light
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.6), layout="constrained")
    ax.errorbar(
        data["gamma"],
        data["mean"],
        yerr=data["std"],
        fmt="o-",
        ms=4,
        lw=1,
        capsize=0,
        alpha=0.5,
        label="ensemble mean ± spread (std)",
    )
    ax.errorbar(
        data["gamma"],
        data["mean"],
        yerr=data["stderr"],
        fmt="none",
        capsize=3,
        color="C0",
        label="± standard error",
    )
    if table:
        gs = sorted(table)
        ax.plot(gs, [table[g]["paper"][0] for g in gs], "k*", ms=9, label="paper, Table S2")
    ax.set(xlabel=r"$\gamma = L/W$", ylabel=r"$\lambda_1$ ($U_0/L$)", title="Fig. 3a")
    ax.legend(fontsize=8)
    return fig


def _percentile_note(values: np.ndarray, paper: float) -> str:
    """Where the paper's value falls among our finite-time values (a percentile)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return "no finite-time value"
    return f"the paper's value is at percentile {100.0 * np.mean(v < paper):.0f} of ours"


def table_rows(table: dict[float, dict[str, Any]], sizes: Sizes) -> list[Row]:
    """Table S2: the paper's single-trajectory value against the central 95 % of our
    finite-time values at the same ``T = J tau`` over random ICs (one row per exponent), and
    the sum rule ``sum lambda = <div F>`` of the protocol runs."""
    rows = []
    gaps = []
    for g, t in table.items():
        gaps.append(abs(float(t["protocol"].exponents.sum() - t["protocol"].div_mean)))
        for i in range(3):
            fin = spread(t["finite"].exponents[:, i], fmt=".4f")
            lg = t["long"]
            rows.append(
                Row(
                    quantity=f"λ{i + 1} (U0/L), γ = {g:g}, T = Jτ = {t['J']} × {t['tau']:g}",
                    paper=f"{t['paper'][i]:.5f} (one trajectory from (0.1W, 0.1W, π/6))",
                    ours=fin,
                    criterion=Contains(float(t["paper"][i]), min_n=MIN_FINITE, fmt=".5f"),
                    text=(
                        f"finite-time, {fin.n} random ICs: median {fin.value:.4f}, central 95 % "
                        f"[{fin.interval[0]:.4f}, {fin.interval[1]:.4f}]; the paper's IC: "
                        f"{t['protocol'].exponents[i]:.5f}; long-time mean "
                        f"{lg.mean[i]:.4f} ± {lg.stderr[i]:.4f} (T = {sizes.t_long:g})"
                    ),
                    note=_percentile_note(t["finite"].exponents[:, i], float(t["paper"][i])),
                )
            )
    rows.append(
        Row(
            "Σλ − ⟨div F⟩ of the three protocol runs (U0/L)",
            "0 (an identity of the spectrum, not a number of the paper)",
            Estimate(max(gaps), fmt=".1e"),
            Threshold(1e-8, above=False),
            note=f"largest of the three; integrator tolerance {TOL_TABLE:g}",
        )
    )
    return rows


def fig3_rows(
    data3a: dict[str, np.ndarray], mech: dict[str, np.ndarray], sizes: Sizes
) -> list[Row]:
    """Fig. 3a (λ1 grows with γ) and Fig. 3b (Var(U[r]) grows, C_v falls with γ)."""
    rows = []
    lam = [Estimate.from_se(m, s) for m, s in zip(data3a["mean"], data3a["stderr"], strict=True)]
    rows.append(
        Row(
            "Fig. 3a: slope dλ1/dγ of the ensemble mean (U0/L)",
            "λ grows with γ (Brownian walks more chaotic than Lévy walks)",
            slope(data3a["gamma"], lam),
            Sign(positive=True),
            note=f"least squares over γ = {data3a['gamma'][0]:g}–"
            f"{data3a['gamma'][-1]:g}, {sizes.fig3a_n} ICs × T = "
            f"{sizes.fig3a_t:g} per γ; interval from ±2 standard errors",
        )
    )
    gs = [float(g) for g in mech["gamma"]]
    var = {f"γ {g:g}": Estimate(float(v), fmt=".3f") for g, v in zip(gs, mech["var"], strict=True)}
    rows.append(
        Row(
            "Fig. 3b: Var(U[r]) (U0²) against γ",
            "increases with γ",
            var,
            Ranking(tuple(reversed(list(var)))),
            note="exact quadrature over the unit cell and θ (no statistical error): "
            "the criterion asks for a strictly increasing sequence",
        )
    )
    cv = [Estimate.from_se(m, s) for m, s in zip(mech["cv"], mech["cv_se"], strict=True)]
    rows.append(
        Row(
            "Fig. 3b: slope dC_v/dγ",
            "C_v decreases with γ",
            slope(gs, cv),
            Sign(positive=False),
            note=f"{sizes.cv_members} random filaments × T = {sizes.cv_t_end:g} per γ; "
            "interval from ±2 standard errors over members",
        )
    )
    return rows


def mechanism_data(
    gammas: Sequence[float],
    cv_members: int = 16,
    cv_t_end: float = 200.0,
    seed: int = 0,
    progress: Progress | None = None,
) -> dict[str, np.ndarray]:
    """Fig. 3b numbers: ``gamma``, ``var`` (Var(U[r]), U0^2, exact quadrature), ``cv`` and
    ``cv_se`` (C_v and its standard error over ``cv_members`` random rigid filaments sampled
    every 0.1 up to ``cv_t_end``, tol :data:`TOL_FIG3`)."""
    var, cv, se = [], [], []
    for g in gammas:
        var.append(velocity_variance(g))
        c = end_velocity_correlation(
            run(Scene(CellularFlow(g), ic=RandomIC(cv_members, seed), t_end=cv_t_end, tol=TOL_FIG3))
        )
        cv.append(float(c.mean()))
        se.append(float(c.std(ddof=1) / math.sqrt(c.size)))
        if progress is not None:
            progress.step(f"γ = {g:g}")
    return {
        "gamma": np.asarray(gammas, float),
        "var": np.array(var),
        "cv": np.array(cv),
        "cv_se": np.array(se),
    }


def figure_mechanism(
    gammas: Sequence[float] = tuple(np.round(np.arange(0.3, 1.61, 0.1), 2)),
    map_gammas: Sequence[float] = (0.3, 0.9, 1.4),
    cv_members: int = 16,
    cv_t_end: float = 200.0,
    theta: float = 3 * math.pi / 4,
    seed: int = 0,
    data: dict[str, np.ndarray] | None = None,
) -> Any:
    """Fig. 3b–e: ``Var(U[r])`` and ``C_v`` vs gamma, and ``u_c`` maps at ``theta``.

    The quantities are :func:`chaosfil.mechanism.velocity_variance`,
    :func:`~chaosfil.mechanism.end_velocity_correlation` and :func:`~chaosfil.mechanism.uc_map`.
    ``C_v`` uses ``cv_members`` random rigid filaments in the unit cell (seed ``seed``)
    sampled every 0.1 up to ``cv_t_end`` (tol 1e-8); error bars are standard errors over
    members. ``data``: a :func:`mechanism_data` result to draw instead of computing it.
    Returns a matplotlib ``Figure``.
    """
    # matplotlib loads on the first figure, so `import chaosfil` stays light
    import matplotlib.pyplot as plt

    if data is None:
        data = mechanism_data(gammas, cv_members, cv_t_end, seed)
    gammas = [float(g) for g in data["gamma"]]
    var = data["var"]
    fig = plt.figure(figsize=(13, 3.6), layout="constrained")
    axs = fig.subplots(1, 1 + len(map_gammas))
    ax = axs[0]
    ax.plot(gammas, var, "o-", color="C0")
    gg = np.linspace(0, max(gammas), 100)
    ax.plot(gg, small_gamma_variance(gg), ":", color="C0", label=r"$\pi^2\gamma^2/24$")
    ax.set(xlabel=r"$\gamma$", ylabel=r"Var$(\mathbf{U}[\mathbf{r}])$", title="(b)")
    ax.legend(loc="upper left", fontsize=8)
    ax2 = ax.twinx()
    ax2.errorbar(gammas, data["cv"], yerr=data["cv_se"], fmt="s-", color="C3", ms=4)
    ax2.set_ylabel(r"$C_v$", color="C3")
    for a, g, lab in zip(axs[1:], map_gammas, "cde", strict=False):
        m = uc_map(g, theta)
        lim = float(np.abs(m).max())
        a.pcolormesh(
            m["x"] / (1 / g),
            m["y"] / (1 / g),
            m,
            cmap="RdBu_r",
            vmin=-lim,
            vmax=lim,
            shading="auto",
            rasterized=True,
        )
        a.set(
            aspect="equal",
            xlabel="x/W",
            ylabel="y/W",
            title=rf"({lab}) $u_c$, $\gamma={g}$, $\theta_c={theta / math.pi:.3g}\pi$",
        )
    return fig


def make(out: Path, quick: bool) -> Section:
    """Table S2 rows (paper vs ours), ``fig3a.png`` and ``fig3b-e.png`` in ``out``."""
    sizes = SIZES[mode_of(quick)]
    out = Path(out)
    table = table_s2(sizes, show_progress=not quick, progress=True)
    data3a = fig3a(
        sizes.fig3a_gammas,
        sizes.fig3a_n,
        sizes.fig3a_t,
        show_progress=not quick,
        progress=Progress(
            f"lyapunov, Fig. 3a ({sizes.fig3a_n} ICs × T = {sizes.fig3a_t:g})",
            len(sizes.fig3a_gammas),
        ),
    )
    fig = plot_fig3a(data3a, table)
    fig.savefig(out / "fig3a.png", dpi=120)
    mech = mechanism_data(
        sizes.mech_gammas,
        sizes.cv_members,
        sizes.cv_t_end,
        progress=Progress("lyapunov, Fig. 3b (C_v)", len(sizes.mech_gammas)),
    )
    fig = figure_mechanism(sizes.mech_gammas, data=mech)
    fig.savefig(out / "fig3b-e.png", dpi=120)
    # matplotlib loads on the first figure, so `import chaosfil` stays light
    import matplotlib.pyplot as plt

    plt.close("all")
    text = (
        "Lyapunov spectra by Benettin's method (chaosfil.chaos.lyapunov, tangent='auto'): "
        "Table S2's three exponents on the linear tangent system [Z, M' = J M] with the "
        f"closed-form J and a QR every τ, tol {TOL_TABLE:g}; Fig. 3a's λ1 on one tangent "
        "vector in cell coordinates. The paper's Table S2 values are "
        "single finite-time trajectories from (0.1W, 0.1W, π/6) over T = Jτ; chaos makes "
        "such a number irreproducible digit for digit (trajectories separate like "
        "e^{λ1 t}), so each is compared to the central 95 % of our finite-time values at "
        f"the same T over {sizes.n_table} random ICs in the unit cell. Fig. 3a: λ1 from "
        f"{sizes.fig3a_n} ICs × T = {sizes.fig3a_t:g} per γ (tol {TOL_FIG3A:g}, τ = 1). "
        "Fig. 3b–e: Var(U[r]) (exact quadrature) and C_v along trajectories; u_c maps at "
        "θ = 3π/4."
    )
    return Section(
        title="Lyapunov spectra and mechanism (Table S2, Fig. 3)",
        figures=["fig3a.png", "fig3b-e.png"],
        rows=table_rows(table, sizes) + fig3_rows(data3a, mech, sizes),
        text=text,
        sizes=sizes,
    )
