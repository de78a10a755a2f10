"""Fig. 2a–b, Fig. S6 and Fig. S8: MSD exponents and step-length statistics of rigid filaments.

* Fig. 2b — MSD exponent ``nu`` vs ``gamma`` (0.5–1.6) with 95 % bootstrap intervals over
  initial conditions, and the inset ``1.075 <= gamma <= 1.095`` where the paper finds
  ``nu ≈ 2``;
* Fig. 2a — ``C(l)`` of turning-point step lengths for ``gamma = 0.7, 1.0, 1.4`` with the
  maximum-likelihood fits of Eq. (S11) and their Akaike weights;
* Fig. S6 — how the fits change with the number of trajectories ``N_p`` and with ``T_max``
  (``gamma = 1.0``);
* Fig. S8 — ``nu`` vs the perturbation ``eps`` of the flow (``CellularFlow(gamma, eps)``) for
  ``gamma = 0.9, 0.95, 1.08, 1.09``.

Everything statistical is :mod:`chaosfil.transport` (``msd_exponent``, ``step_lengths``,
``fit_step_lengths``); the trajectories come from :func:`chaosfil.run`. This module only
chooses sizes, runs ensembles in member chunks (so that the paper's sizes fit in memory),
pools, plots and compares. Units: lengths in ``L``, time in ``L/U0``, ``W = 1/gamma``.

Fits of Fig. 2a are reported at several turning-point thresholds ``l_min = f W``
(:attr:`Sizes.factors`) and scanned over :attr:`Sizes.scan_factors` (:func:`fig2a_scan`), with
the range that reproduces the paper's ordering (:func:`paper_order_range`). Every fit of Figs.
2a and S6 carries each family's Kolmogorov-Smirnov distance and parametric-bootstrap p-value
(Clauset, Shalizi & Newman 2009); a row whose model has ``p < 0.1`` cannot agree with the
paper (:class:`FitsToo`). Why the threshold matters (the ``W``–``sqrt(2) W`` pile-up of step
lengths): docs/transport.md.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from chaosfil.flows import CellularFlow
from chaosfil.plots import FAMILY_COLORS, figure, save, step_length_ccdf
from chaosfil.reproduce.criteria import (
    AGREES,
    DIFFERS,
    INCONCLUSIVE,
    Best,
    Criterion,
    Each,
    Estimate,
    Interval,
    Ranking,
    Sign,
    Threshold,
    difference,
    show,
    slope,
)
from chaosfil.reproduce.report import Progress, Row, Section, mode_of
from chaosfil.runner import run
from chaosfil.scene import RandomIC, Rigid, Scene
from chaosfil.transport import (
    GOF_LEVEL,
    MSDExponent,
    fit_step_lengths,
    msd_exponent,
    scan_l_min,
    step_lengths,
)
from chaosfil.transport.fits import StepLengthFit

__all__ = [
    "PAPER",
    "TOL",
    "Sizes",
    "SIZES",
    "Ensemble",
    "simulate",
    "pooled_steps",
    "fit_steps",
    "fig2b",
    "fig2a",
    "fig2a_scan",
    "paper_order_range",
    "OrderRange",
    "figs6",
    "s6_ensemble",
    "s6_fits",
    "s6_ballistic_text",
    "ballistic_members",
    "BALLISTIC_SHARE",
    "figs8",
    "plot_fig2b",
    "plot_fig2a",
    "plot_fig2a_scan",
    "plot_figs6",
    "plot_figs8",
    "nu_rows",
    "fig2a_rows",
    "scan_row",
    "s6_rows",
    "s8_rows",
    "tier_set",
    "max_tier",
    "Fitted",
    "FitsToo",
    "gof_text",
    "paper_rows",
    "make",
]

#: Integrator tolerance of every run here, a margin inside the tolerances whose statistics
#: the tolerance study tells apart from 1e-10 (benchmarks/transport.py; docs/transport.md,
#: "Tolerance").
TOL = 1e-8

#: The paper's statements (main text, Fig. 2 and its discussion; supplement, Figs. S6, S8).
PAPER: dict[str, str] = {
    "fig2b": "Lévy walks (1 < nu < 2) below gamma ≈ 1.15, Brownian (nu ≈ 1) above; nu falls "
    "with gamma",
    "inset": "nearly ballistic, nu ≈ 2, at gamma ≈ 1.08–1.09",
    "fig2a": "power law at small gamma (0.7), WRW at intermediate (1.0), exponential at large "
    "gamma (1.4)",
    "s6": "gamma = 1: best WRW tier grows with statistics: J = 3 at N_p = 50; J = 4–5 at "
    "N_p = 200; little change at larger N_p; J = 4 bulk / 5 tail at T_max = 1e5",
    "s8": "nu falls fast with eps for gamma = 1.08, 1.09; slowly for gamma = 0.9, 0.95",
}

#: Paper's colours in Fig. 2a: blue power law, red WRW, green exponential.
_COLOURS = FAMILY_COLORS


@dataclass(frozen=True)
class Sizes:
    """Ensemble sizes; the defaults are the paper's (400 tracks × 2e4 per gamma).

    Attributes
    ----------
    n, t_end
        Tracks per gamma and their duration (``L/U0``) for Figs. 2a–b and S8.
    gammas, inset
        ``gamma`` values of Fig. 2b and of its inset.
    step_gammas
        ``gamma`` values of Fig. 2a (step lengths; run at ``dt_steps``).
    factors
        Turning-point thresholds ``l_min = f W`` fitted in Fig. 2a; ``figure_factors`` are
        drawn.
    s6_np, s6_t, s6_tmax, s6_factor
        Fig. S6 (``gamma = 1``): numbers of trajectories at ``s6_t``, then the largest
        ``N_p`` at ``s6_tmax``; threshold factor.
    s8_gammas, s8_eps, s8_n, s8_t
        Fig. S8: gammas, perturbation magnitudes, tracks per point and their duration.
    dt_msd, dt_steps
        Sampling interval (``L/U0``) of the MSD and of the turning points.
    scan_factors
        Thresholds ``l_min = f W`` of the Fig. 2a scan (:func:`fig2a_scan`: steps re-extracted
        at each threshold and fitted above it).
    gof_boot
        Parametric-bootstrap refits per goodness-of-fit p-value (at most: the bootstrap stops
        once ``p < 0.1`` or ``p >= 0.1`` is settled, ``gof_stop``).
    """

    n: int = 400
    t_end: float = 2e4
    gammas: tuple[float, ...] = tuple(float(g) for g in np.round(np.arange(0.5, 1.601, 0.05), 3))
    inset: tuple[float, ...] = tuple(
        float(g) for g in np.round(np.arange(1.075, 1.0951, 0.0025), 4)
    )
    step_gammas: tuple[float, ...] = (0.7, 1.0, 1.4)
    factors: tuple[float, ...] = (1.1, 1.5, 2.0)
    figure_factors: tuple[float, ...] = (1.1, 1.5)
    s6_np: tuple[int, ...] = (50, 200, 400)
    s6_t: float = 2e4
    s6_tmax: float = 1e5
    s6_factor: float = 1.5
    s8_gammas: tuple[float, ...] = (0.9, 0.95, 1.08, 1.09)
    s8_eps: tuple[float, ...] = (0.0, 0.0025, 0.005, 0.01, 0.02, 0.05, 0.1)
    s8_n: int = 400
    s8_t: float = 2e4
    dt_msd: float = 1.0
    dt_steps: float = 0.2
    scan_factors: tuple[float, ...] = tuple(
        float(f) for f in np.round(np.arange(1.0, 1.601, 0.1), 3)
    )
    gof_boot: int = 1000

    @classmethod
    def quick(cls) -> Sizes:
        """CI sizes (about a minute on two shared cores): 24 tracks × T = 2000 (Fig. S8:
        16 × 1000), two thresholds, a scan of seven, at most 200 bootstrap refits."""
        return cls(
            n=24,
            t_end=2000.0,
            gammas=(0.5, 0.7, 0.9, 1.0, 1.2, 1.4, 1.6),
            inset=(1.075, 1.085, 1.09, 1.095),
            factors=(1.1, 1.5),
            s6_np=(6, 12, 24),
            s6_t=2000.0,
            s6_tmax=4000.0,
            s8_eps=(0.0, 0.005, 0.05),
            s8_n=16,
            s8_t=1000.0,
            gof_boot=200,
        )


#: Run sizes per mode, used by :func:`make` (the report header lists them).
SIZES: dict[str, Sizes] = {"quick": Sizes.quick(), "full": Sizes()}


@dataclass
class Ensemble:
    """Statistics of one ensemble of rigid filaments (one Fig. 2b / S8 point).

    Attributes
    ----------
    gamma, eps, n, t_end, tol, dt_sample
        What was run (``n`` random ICs in the unit cell, ``RandomIC(n, seed)``).
    nu
        :class:`~chaosfil.transport.MSDExponent` of the tracks sampled every ``dt_msd``
        (``None`` when not asked for).
    steps
        ``(f, T)`` -> per-member step lengths (units ``L``) with ``l_min = f W`` of the tracks
        cut at time ``T``.
    n_failed
        Members whose integration did not succeed (used as far as they went).
    seconds
        Wall time of the runs (s).
    """

    gamma: float
    eps: float
    n: int
    t_end: float
    tol: float
    dt_sample: float
    nu: MSDExponent | None
    steps: dict[tuple[float, float], list[np.ndarray]] = field(default_factory=dict)
    n_failed: int = 0
    seconds: float = 0.0


def _chunk_size(n_samples: int) -> int:
    """Members per run so that one chunk holds ~4e6 samples (~200 MB with all variables),
    a multiple of 8 (two threads × SIMD batch 4)."""
    return max(8, int(4e6 // max(n_samples, 1)) // 8 * 8)


def simulate(
    gamma: float,
    n: int,
    t_end: float,
    *,
    eps: float = 0.0,
    tol: float = TOL,
    seed: int = 0,
    dt_sample: float = 1.0,
    dt_msd: float | None = 1.0,
    factors: Iterable[float] = (),
    step_times: Iterable[float] | None = None,
    n_nodes: int | None = None,
    chunk: int | None = None,
    progress: Progress | None = None,
) -> Ensemble:
    """Run ``n`` rigid filaments and reduce them to ``nu`` and step lengths, chunk by chunk.

    Parameters
    ----------
    gamma, eps
        ``CellularFlow(gamma, eps)``: ``gamma = L/W`` (> 0), perturbation magnitude (Eq. S12).
    n, t_end
        Number of tracks (random ICs in the unit cell ``[-W, W]^2``, ``theta`` uniform) and their
        duration (``L/U0``).
    tol
        Integrator tolerance (default :data:`TOL`).
    seed
        ``RandomIC`` seed; member ``i`` depends only on ``(seed, i)``, so chunking is exact.
    dt_sample
        Sampling interval of the run (``L/U0``); turning points are found on this grid.
    dt_msd
        Sampling interval of the MSD (a multiple of ``dt_sample``); ``None``: no MSD.
    factors
        Turning-point thresholds ``l_min = f W`` for which step lengths are kept.
    step_times
        Times ``T <= t_end`` at which the tracks are cut for the step lengths (default
        ``(t_end,)``).
    n_nodes
        ``None`` (default): the rigid field in closed form (``Rigid()``, method ``"auto"``;
        the perturbed flow is a finite Fourier sum too). An integer forces Gauss–Legendre
        quadrature with that many nodes.
    chunk
        Members per :func:`chaosfil.run` call (default: ~4e6 samples per chunk).
    progress
        If given, one :meth:`~chaosfil.reproduce.report.Progress.step` per chunk.

    Returns
    -------
    Ensemble
    """
    flow = CellularFlow(gamma, eps=eps)
    factors = tuple(factors)
    times = tuple(step_times) if step_times is not None else (float(t_end),)
    filament = Rigid() if n_nodes is None else Rigid(method="quadrature", n_nodes=n_nodes)
    z0 = RandomIC(n, seed).states(flow)
    n_samples = int(round(t_end / dt_sample)) + 1
    size = chunk or _chunk_size(n_samples)
    sub = 1 if dt_msd is None else int(round(dt_msd / dt_sample))
    if dt_msd is not None and abs(sub * dt_sample - dt_msd) > 1e-9 * dt_msd:
        raise ValueError(f"dt_msd={dt_msd:g} must be a multiple of dt_sample={dt_sample:g}")
    xs, ys, failed = [], [], 0
    steps: dict[tuple[float, float], list[np.ndarray]] = {
        (f, t): [] for f in factors for t in times
    }
    t0 = time.perf_counter()
    for i0 in range(0, n, size):
        sc = Scene(
            flow,
            filament=filament,
            ic=z0[i0 : i0 + size],
            t_end=t_end,
            dt_sample=dt_sample,
            tol=tol,
        )
        ds = run(sc)
        x, y = ds.x.values, ds.y.values
        failed += int(np.sum(ds.status.values != "ok"))
        if dt_msd is not None:
            xs.append(x[:, ::sub])
            ys.append(y[:, ::sub])
        for t in times:
            k = int(round(t / dt_sample)) + 1
            for f in factors:
                steps[(f, t)] += [
                    step_lengths(xi[:k], yi[:k], l_min=f * flow.W)
                    for xi, yi in zip(x, y, strict=True)
                ]
        if progress is not None:
            progress.step(f"members {i0 + 1}-{min(i0 + size, n)} of {n}")
    seconds = time.perf_counter() - t0
    nu = (
        msd_exponent((np.concatenate(xs), np.concatenate(ys)), dt=dt_msd)
        if dt_msd is not None
        else None
    )
    return Ensemble(
        gamma=gamma,
        eps=eps,
        n=n,
        t_end=t_end,
        tol=tol,
        dt_sample=dt_sample,
        nu=nu,
        steps=steps,
        n_failed=failed,
        seconds=seconds,
    )


def pooled_steps(
    ens: Ensemble,
    factor: float,
    n: int | None = None,
    t: float | None = None,
    keep: np.ndarray | None = None,
) -> np.ndarray:
    """Step lengths (units ``L``) of the first ``n`` members cut at ``t``, pooled (only the
    members where the boolean mask ``keep`` is true, when given)."""
    key = (factor, ens.t_end if t is None else t)
    per = ens.steps[key][:n]
    if keep is not None:
        per = [s for s, k in zip(per, keep[: len(per)], strict=True) if k]
    return np.concatenate(per) if per else np.zeros(0)


#: A track runs ballistically when one of its steps holds at least this share of the sum of
#: its step lengths (a flight across most of the run: the ~1e4 L steps of Fig. S6 at T = 1e5).
BALLISTIC_SHARE = 0.5


def ballistic_members(ens: Ensemble, factor: float, t: float | None = None) -> np.ndarray:
    """Boolean mask of the members whose longest step (``l_min = factor W``, cut at ``t``)
    holds at least :data:`BALLISTIC_SHARE` of their summed step lengths."""
    key = (factor, ens.t_end if t is None else t)
    return np.array(
        [s.size > 0 and float(s.max()) >= BALLISTIC_SHARE * float(s.sum()) for s in ens.steps[key]],
        dtype=bool,
    )


def fit_steps(
    ens: Ensemble,
    factor: float,
    n: int | None = None,
    t: float | None = None,
    *,
    gof: bool = False,
    n_boot: int = 1000,
    keep: np.ndarray | None = None,
) -> StepLengthFit:
    """Eq. (S11) fits (power law, exponential, WRW J = 1..8) on ``l >= factor W`` (of the
    members where ``keep`` is true, when given).

    ``gof``: also the parametric-bootstrap p-value of the KS distance of each family's best
    candidate (at most ``n_boot`` refits, early stop once ``p < 0.1`` is settled either way;
    :func:`~chaosfil.transport.fit_step_lengths` with ``gof=True, gof_stop=True``, seed 0).
    """
    return fit_step_lengths(
        pooled_steps(ens, factor, n, t, keep),
        factor / ens.gamma,
        gof=gof,
        n_boot=n_boot,
        gof_stop=gof,
    )


# --------------------------------------------------------------------------- figures
def fig2b(
    sizes: Sizes, tol: float = TOL, seed: int = 0, progress: bool = False
) -> dict[float, Ensemble]:
    """One :class:`Ensemble` per gamma of ``sizes.gammas`` and ``sizes.inset``; the gammas
    of Fig. 2a are sampled every ``dt_steps`` and keep their step lengths. ``progress``: a
    line on stderr per ensemble."""
    out = {}
    gammas = sorted(set(sizes.gammas) | set(sizes.inset))
    bar = Progress("transport, Fig. 2b (ensembles)", len(gammas), show=progress)
    for g in gammas:
        steps = g in sizes.step_gammas
        factors = sorted(set(sizes.factors) | set(sizes.scan_factors)) if steps else ()
        out[g] = simulate(
            g,
            sizes.n,
            sizes.t_end,
            tol=tol,
            seed=seed,
            dt_sample=sizes.dt_steps if steps else sizes.dt_msd,
            dt_msd=sizes.dt_msd,
            factors=factors,
        )
        bar.step(f"γ = {g:g}: {sizes.n} tracks × T = {sizes.t_end:g}, ν = {out[g].nu.nu:.2f}")
    return out


def fig2a(
    ensembles: dict[float, Ensemble], sizes: Sizes, progress: bool = False
) -> dict[tuple[float, float], StepLengthFit]:
    """``(gamma, f)`` -> fit with goodness of fit (at most ``sizes.gof_boot`` refits), for the
    gammas of Fig. 2a and every threshold factor. ``progress``: a line on stderr per fit."""
    keys = [(g, f) for g in sizes.step_gammas for f in sizes.factors]
    bar = Progress("transport, Fig. 2a fits with goodness of fit", len(keys), show=progress)
    out = {}
    for g, f in keys:
        out[(g, f)] = fit = fit_steps(ensembles[g], f, gof=True, n_boot=sizes.gof_boot)
        bar.step(f"γ = {g:g}, l_min = {f:g} W: best {fit.best_candidate} ({fit.n} steps)")
    return out


def fig2a_scan(
    ensembles: dict[float, Ensemble],
    sizes: Sizes,
    progress: bool = False,
    fits: dict[tuple[float, float], StepLengthFit] | None = None,
) -> dict[float, xr.Dataset]:
    """The Fig. 2a fits over the thresholds ``l_min = f W``, ``f`` in ``sizes.scan_factors``.

    At each ``f`` the turning points are re-extracted with threshold ``f W`` (as the paper
    does: the threshold defines the steps) and fitted on ``l >= f W``, with the goodness of fit
    of the best candidate (``gof="best"``: the scan's verdicts read no other p-value; at most
    ``sizes.gof_boot`` refits, early stop).

    Parameters
    ----------
    ensembles, sizes
        As for :func:`fig2a`.
    progress
        A line on stderr per gamma.
    fits
        The fits of :func:`fig2a` (``(gamma, f)`` -> fit): at the thresholds they hold, the
        scan takes its row from them instead of refitting (the same steps, candidates and
        bootstrap stream of the best candidate, so the same row; ``scan_l_min(fits=...)``).

    Returns
    -------
    dict
        gamma -> :func:`~chaosfil.transport.scan_l_min` Dataset along ``l_min`` (units ``L``)
        with the extra coordinate ``factor`` (``l_min / W``): ``best``, ``best_candidate``,
        ``weight``, ``family_weight``, ``ks``, ``p_value``, ``best_fits``, ``n``, ...
    """
    fits = fits or {}
    out = {}
    bar = Progress(
        f"transport, Fig. 2a l_min scan ({len(sizes.scan_factors)} thresholds)",
        len(sizes.step_gammas),
        show=progress,
    )
    for g in sizes.step_gammas:
        e = ensembles[g]
        reused = [f for f in sizes.scan_factors if (g, f) in fits]
        parts = [
            scan_l_min(
                pooled_steps(e, f),
                [f / g],
                gof="best",
                n_boot=sizes.gof_boot,
                gof_stop=True,
                fits=[fits[(g, f)]] if f in reused else [],
            )
            for f in sizes.scan_factors
        ]
        out[g] = xr.concat(parts, "l_min").assign_coords(
            factor=("l_min", [float(f) for f in sizes.scan_factors], {"long_name": "l_min / W"})
        )
        bar.step(
            f"γ = {g:g}: best "
            + " ".join(str(b) or "-" for b in out[g]["best"].values)
            + f" ({len(reused)} of {len(sizes.scan_factors)} rows from the Fig. 2a fits)"
        )
    return out


def s6_ensemble(
    sizes: Sizes, tol: float = TOL, seed: int = 0, gamma: float = 1.0, progress: bool = False
) -> Ensemble:
    """The tracks of Fig. S6: ``max(s6_np)`` members to ``s6_tmax``, steps cut at ``s6_t`` and
    ``s6_tmax``. ``progress``: a line on stderr per chunk of members."""
    n = max(sizes.s6_np)
    size = _chunk_size(int(round(sizes.s6_tmax / sizes.dt_steps)) + 1)
    bar = Progress(
        f"transport, Fig. S6 ({n} tracks × T = {sizes.s6_tmax:g}, chunks)",
        -(-n // size),
        show=progress,
    )
    return simulate(
        gamma,
        n,
        sizes.s6_tmax,
        tol=tol,
        seed=seed,
        dt_sample=sizes.dt_steps,
        dt_msd=None,
        factors=(sizes.s6_factor,),
        step_times=(sizes.s6_t, sizes.s6_tmax),
        chunk=size,
        progress=bar,
    )


def s6_fits(
    ens: Ensemble, sizes: Sizes, drop_ballistic: bool = False, progress: bool = False
) -> dict[tuple[int, float], StepLengthFit]:
    """Fig. S6: ``(N_p, T_max)`` -> fit, for the first ``N_p`` members at ``s6_t`` and for all
    at ``s6_tmax``; ``drop_ballistic``: without the :func:`ballistic_members` (found per cut
    time). ``progress``: a line on stderr per fit."""
    n = max(sizes.s6_np)
    keys = [(k, sizes.s6_t) for k in sizes.s6_np] + [(n, sizes.s6_tmax)]
    label = "without" if drop_ballistic else "with"
    bar = Progress(f"transport, Fig. S6 fits ({label} ballistic tracks)", len(keys), show=progress)
    out = {}
    for k, t in keys:
        keep = ~ballistic_members(ens, sizes.s6_factor, t) if drop_ballistic else None
        out[(k, t)] = fit = fit_steps(
            ens, sizes.s6_factor, k, t, gof=True, n_boot=sizes.gof_boot, keep=keep
        )
        bar.step(f"N_p = {k}, T = {t:g}: best {fit.best_candidate} ({fit.n} steps)")
    return out


def figs6(
    sizes: Sizes, tol: float = TOL, seed: int = 0, gamma: float = 1.0, progress: bool = False
) -> dict[tuple[int, float], StepLengthFit]:
    """Fig. S6: ``(N_p, T_max)`` -> fit (:func:`s6_fits` of :func:`s6_ensemble`)."""
    return s6_fits(s6_ensemble(sizes, tol, seed, gamma, progress), sizes)


def s6_ballistic_text(
    ens: Ensemble,
    sizes: Sizes,
    with_b: dict[tuple[int, float], StepLengthFit],
    without: dict[tuple[int, float], StepLengthFit],
) -> str:
    """A Markdown table: per ``(N_p, T_max)`` the ballistic tracks, their share of the steps
    above 1000 L, and the best model and WRW tier with and without them."""
    lines = [
        f"Fig. S6 with and without the ballistic tracks (one step ≥ {BALLISTIC_SHARE:.0%} "
        "of the track's summed steps):",
        "",
        "| N_p, T_max | ballistic tracks | steps > 1000 L from them | best, all tracks "
        "| best, without them |",
        "|---|---|---|---|---|",
    ]
    for (k, t), fit in with_b.items():
        mask = ballistic_members(ens, sizes.s6_factor, t)[:k]
        per = ens.steps[(sizes.s6_factor, t)][:k]
        long_all = sum(int((s > 1000.0).sum()) for s in per)
        long_b = sum(int((s > 1000.0).sum()) for s, m in zip(per, mask, strict=True) if m)
        cells = []
        for f in (fit, without[(k, t)]):
            tier = tier_set(f)
            j = f", tier J = {tier.value:.0f}" if tier.finite else ""
            cells.append(f"{f.best} (w = {f.family_weights[f.best]:.2f}){j}")
        lines.append(
            f"| {k}, {t:g} | {int(mask.sum())} | {long_b}/{long_all} | {cells[0]} | {cells[1]} |"
        )
    return "\n".join(lines)


def figs8(
    sizes: Sizes,
    base: dict[float, Ensemble] | None = None,
    tol: float = TOL,
    seed: int = 0,
    progress: bool = False,
) -> dict[float, list[Ensemble]]:
    """Fig. S8: per gamma, one :class:`Ensemble` per ``eps`` (the perturbed flow's rigid field
    in closed form, like the unperturbed one). ``eps = 0`` is taken from ``base`` (Fig. 2b)
    when it has the same sizes. ``progress``: a line on stderr per point."""
    out: dict[float, list[Ensemble]] = {}
    bar = Progress(
        f"transport, Fig. S8 ({sizes.s8_n} tracks × T = {sizes.s8_t:g} per point)",
        len(sizes.s8_gammas) * len(sizes.s8_eps),
        show=progress,
    )
    for g in sizes.s8_gammas:
        row = []
        for e in sizes.s8_eps:
            b = (base or {}).get(g)
            if e == 0.0 and b is not None and b.n == sizes.s8_n and b.t_end == sizes.s8_t:
                row.append(b)
            else:
                row.append(
                    simulate(
                        g,
                        sizes.s8_n,
                        sizes.s8_t,
                        eps=e,
                        tol=tol,
                        seed=seed,
                        dt_sample=sizes.dt_msd,
                        dt_msd=sizes.dt_msd,
                    )
                )
            bar.step(f"γ = {g:g}, ε = {e:g}: ν = {row[-1].nu.nu:.2f}")
        out[g] = row
    return out


def _errorbar(ax: Any, x: Sequence[float], ens: Sequence[Ensemble], **kw: Any) -> None:
    nu = np.array([e.nu.nu for e in ens])
    ci = np.array([e.nu.ci for e in ens])
    ax.errorbar(x, nu, yerr=[nu - ci[:, 0], ci[:, 1] - nu], capsize=2, ms=4, lw=1, **kw)


def plot_fig2b(ensembles: dict[float, Ensemble], sizes: Sizes) -> Any:
    """Fig. 2b: ``nu(gamma)`` with 95 % bootstrap intervals; inset ``1.075–1.095``."""
    fig, axes = figure(size=(5.5, 4.0))
    ax = axes[0, 0]
    gs = sorted(ensembles)
    _errorbar(ax, gs, [ensembles[g] for g in gs], fmt="o-", color="k")
    ax.axhspan(1.0, 2.0, color="tab:blue", alpha=0.07, label="Lévy, 1 < ν < 2")
    for v in (1.0, 2.0):
        ax.axhline(v, color="0.6", lw=0.7, ls="--")
    ax.axvline(1.15, color="tab:red", lw=0.8, ls=":", label="paper: transition γ ≈ 1.15")
    ax.set(
        xlabel=r"$\gamma = L/W$",
        ylabel=r"$\nu$",
        ylim=(0.8, 2.15),
        title=f"Fig. 2b: {sizes.n} tracks × T = {sizes.t_end:g} per γ",
    )
    ax.legend(fontsize=7, loc="lower left")
    ins = ax.inset_axes([0.6, 0.6, 0.37, 0.35])
    gi = [g for g in gs if sizes.inset[0] <= g <= sizes.inset[-1]]
    _errorbar(ins, gi, [ensembles[g] for g in gi], fmt="s-", color="tab:purple")
    ins.axhline(2.0, color="0.6", lw=0.7, ls="--")
    ins.set_ylim(1.0, 2.1)
    ins.tick_params(labelsize=6)
    ins.set_title("inset 1.075–1.095", fontsize=7)
    return fig


def _draw_fit(ax: Any, fit: StepLengthFit, title: str) -> None:
    step_length_ccdf(fit, colors=_COLOURS, ax=ax)
    ax.set_title(title, fontsize=8)


def plot_fig2a(fits: dict[tuple[float, float], StepLengthFit], sizes: Sizes) -> Any:
    """Fig. 2a: ``C(l)`` with each family's best fit, one column per gamma, one row per
    threshold of ``sizes.figure_factors``."""
    fig, axes = figure(
        ncols=len(sizes.step_gammas), nrows=len(sizes.figure_factors), size=(3.6, 3.0)
    )
    for r, f in enumerate(sizes.figure_factors):
        for c, g in enumerate(sizes.step_gammas):
            fit = fits[(g, f)]
            _draw_fit(
                axes[r, c],
                fit,
                f"γ = {g}, l_min = {f:g} W: {fit.best_candidate}, "
                f"w = {fit.weights[fit.best_candidate]:.2f}"
                f"{_p_short(fit, fit.best_candidate)}",
            )
    return fig


def _p_short(fit: StepLengthFit, c: str) -> str:
    p = fit.p_value.get(c, float("nan"))
    return "" if not np.isfinite(p) else f", p = {p:.2f}"


def plot_fig2a_scan(scan: dict[float, xr.Dataset], sizes: Sizes) -> Any:
    """Akaike weight of each family against the threshold ``l_min / W``, one panel per gamma
    (the data of :func:`fig2a_scan`). The best family at each threshold is marked: filled when
    its bootstrap KS p-value is ``>= 0.1`` (the model fits), open when ``p < 0.1``. Grey bands:
    thresholds where every gamma's best family is the paper's with weight ``>= STRONG``."""
    rng = paper_order_range(scan)
    fig, axes = figure(ncols=len(scan), size=(3.6, 3.0))
    step = np.min(np.diff(rng.factors)) if len(rng.factors) > 1 else 0.05
    for ax, (g, ds) in zip(axes[0], scan.items(), strict=True):
        f = ds["factor"].values
        for fam in ds["family"].values:
            ax.plot(
                f,
                ds["family_weight"].sel(family=fam).values,
                "-",
                lw=1.2,
                color=_COLOURS.get(str(fam), "k"),
                label=str(fam),
            )
        for i, b in enumerate(ds["best"].values):
            if not b:
                continue
            w = float(ds["family_weight"].sel(family=b).values[i])
            fits = _fits_p(
                float(ds["p_value"].sel(candidate=str(ds["best_candidate"].values[i])).values[i])
            )
            col = _COLOURS.get(str(b), "k")
            ax.plot(f[i], w, "o", ms=6, mec=col, mfc=col if fits else "white")
        for c in rng.clear:
            ax.axvspan(c - step / 2, c + step / 2, color="0.85", zorder=0)
        want = FIG2A_PAPER.get(g, (None, "?"))[1]
        ax.set(
            xlabel="l_min / W",
            ylabel="Akaike weight",
            ylim=(-0.03, 1.03),
            title=f"γ = {g}: paper {want}",
        )
        ax.title.set_fontsize(8)
        ax.legend(fontsize=6, loc="center left")
    fig.suptitle(
        f"Fig. 2a scan, {sizes.n} tracks × T = {sizes.t_end:g}: filled = best model "
        f"fits (p ≥ {GOF_LEVEL:g}), open = it does not; grey = paper's ordering",
        fontsize=8,
    )
    return fig


def plot_figs6(fits: dict[tuple[int, float], StepLengthFit]) -> Any:
    """Fig. S6: ``C(l)`` with fits per (``N_p``, ``T_max``), ``gamma = 1``."""
    fig, axes = figure(ncols=len(fits), size=(3.4, 3.0))
    for ax, ((k, t), fit) in zip(axes[0], fits.items(), strict=True):
        _draw_fit(
            ax,
            fit,
            f"N_p = {k}, T_max = {t:g}\nbest {fit.best_candidate} "
            f"(w = {fit.weights[fit.best_candidate]:.2f})",
        )
    return fig


def plot_figs8(s8: dict[float, list[Ensemble]], sizes: Sizes) -> Any:
    """Fig. S8c: ``nu`` vs ``eps`` per gamma (symlog eps axis, 95 % bootstrap intervals)."""
    fig, axes = figure(size=(5.0, 3.6))
    ax = axes[0, 0]
    for i, (g, row) in enumerate(s8.items()):
        _errorbar(ax, [e.eps for e in row], row, fmt="o-", color=f"C{i}", label=f"γ = {g}")
    positive = [e for e in sizes.s8_eps if e > 0]
    ax.set_xscale("symlog", linthresh=min(positive) if positive else 1e-3)
    ax.axhline(2.0, color="0.6", lw=0.7, ls="--")
    ax.axhline(1.0, color="0.6", lw=0.7, ls="--")
    ax.set(
        xlabel=r"perturbation $\epsilon$",
        ylabel=r"$\nu$",
        ylim=(0.8, 2.15),
        title=f"Fig. S8c: {sizes.s8_n} tracks × T = {sizes.s8_t:g}",
    )
    ax.legend(fontsize=8)
    return fig


# --------------------------------------------------------------------------- report
#: How the paper's words are read, stated in each row's criterion: Lévy walk ``1 < nu < 2``;
#: Brownian ``nu ≈ 1`` as ``0.9 < nu < 1.1``; "nearly ballistic, nu ≈ 2" as ``nu > 1.8``;
#: the transition at ``gamma ≈ 1.15``; the inset's peak window ``1.08 <= gamma <= 1.09``.
LEVY = (1.0, 2.0)
BROWNIAN = (0.9, 1.1)
NEARLY_BALLISTIC = 1.8
GAMMA_C = 1.15
PEAK_WINDOW = (1.08, 1.09)
#: Fig. 2a: the paper's best family per gamma.
FIG2A_PAPER = {
    0.7: ("power_law", "power law (blue)"),
    1.0: ("wrw", "WRW (red)"),
    1.4: ("exponential", "exponential (green)"),
}
#: Fig. S6 (gamma = 1, T_max = 2e4 unless said): N_p -> the paper's best WRW tiers. The panel
#: (c) "N_p further increases" has no stated N_p; "little change" is read as J in 4..5 for
#: any N_p > 200. T_max = 1e5: "bulk 4-tier, tail 5-tier".
S6_PAPER_T = 2e4
S6_PAPER_TMAX = 1e5
S6_PAPER = {50: (3, 3, "3-tier WRW"), 200: (4, 5, "4- and 5-tier WRW")}
S6_PAPER_MORE = (4, 5, "little change from 4–5 tiers")
S6_PAPER_LONG = (4, 5, "bulk 4-tier, tail 5-tier WRW")
#: Fig. S8: gammas where nu falls fast with eps, and where slowly.
S8_FAST = (1.08, 1.09)
S8_SLOW = (0.9, 0.95)
#: Akaike weight above which a family counts as the clear best (criterion of Fig. 2a).
STRONG = 0.9
#: Probability mass of the WRW tiers' Akaike-weight confidence set.
TIER_MASS = 0.95


def _est(nu: Any, n: int | None = None) -> Estimate:
    """ν with its 95 % bootstrap interval."""
    return Estimate(float(nu.nu), float(nu.ci[0]), float(nu.ci[1]), n)


def tier_set(fit: StepLengthFit, mass: float = TIER_MASS) -> Estimate:
    """Best WRW tier ``J`` and the smallest set of tiers holding ``mass`` of the WRW tiers'
    Akaike weight (renormalised among them): ``Estimate(J_best, min J, max J)``."""
    w = {int(k.split("J")[1]): v for k, v in fit.weights.items() if k.startswith("wrw_J")}
    if not w or sum(w.values()) <= 0:
        return Estimate(float("nan"), fmt=".0f")
    tot = sum(w.values())
    order = sorted(w, key=w.get, reverse=True)
    keep, acc = [], 0.0
    for j in order:
        keep.append(j)
        acc += w[j] / tot
        if acc >= mass:
            break
    return Estimate(float(order[0]), float(min(keep)), float(max(keep)), fit.n, fmt=".0f")


def max_tier(fit: StepLengthFit) -> int:
    """Largest WRW tier among the candidates (including degenerate ones)."""
    names = set(fit.weights) | set(getattr(fit, "degenerate", ()) or ())
    tiers = [int(k.split("J")[1]) for k in names if str(k).startswith("wrw_J")]
    return max(tiers) if tiers else 0


def _fits_p(p: float) -> bool | None:
    """``p >= GOF_LEVEL`` (the model is not ruled out), ``None`` when ``p`` is not a number."""
    return bool(p >= GOF_LEVEL) if np.isfinite(p) else None


def _fits(fit: StepLengthFit, candidate: str | None = None) -> bool | None:
    """Whether ``candidate`` (default the best) fits by its bootstrap p-value; ``None`` when
    its p-value was not computed."""
    return _fits_p(fit.p_value.get(candidate or fit.best_candidate, float("nan")))


def _all_fit(flags: Iterable[bool | None]) -> bool | None:
    """``False`` if any flag is False, else ``None`` if any is None, else ``True``."""
    flags = list(flags)
    if any(f is False for f in flags):
        return False
    return None if any(f is None for f in flags) else True


def gof_text(fit: StepLengthFit, candidate: str | None = None) -> str:
    """The goodness-of-fit cell: KS distance ``D`` and bootstrap p of ``candidate`` (default the
    best model) with the refits behind it, whether it fits, then the p of each other family's
    best candidate."""
    c = candidate or fit.best_candidate
    d, p = fit.ks.get(c, float("nan")), fit.p_value.get(c, float("nan"))
    if not np.isfinite(p):
        head = f"{c}: D = {d:.3f}, p not computed"
    else:
        word = "fits" if p >= GOF_LEVEL else "does not fit"
        head = f"{c}: D = {d:.3f}, p = {p:.2f} ({fit.n_boot_used.get(c, 0)} refits), {word}"
    others = [
        f"{m} {fit.p_value[m]:.2f}" for m in fit.p_value if m != c and np.isfinite(fit.p_value[m])
    ]
    return head + (f"; p of {', '.join(others)}" if others else "")


@dataclass(frozen=True)
class Fitted:
    """A measured value with whether the models it comes from fit the data.

    Attributes
    ----------
    value
        What the inner criterion of :class:`FitsToo` takes (e.g. family -> Akaike weight).
    fits
        ``True``: every model involved has a bootstrap KS p-value ``>= 0.1``; ``False``: some
        has ``p < 0.1``; ``None``: some p-value was not computed.
    """

    value: Any
    fits: bool | None

    def __str__(self) -> str:
        return show(self.value)


@dataclass(frozen=True)
class FitsToo(Criterion):
    """``inner``, and the model behind the value fits the data (Clauset et al. 2009).

    The verdict is ``inner``'s, except that ``agrees`` becomes ``differs`` when a model
    involved has bootstrap KS ``p < level`` (it does not fit: the paper's model is the best of
    the candidates but does not describe the data) and ``inconclusive`` when a p-value was not
    computed. So a best model that does not fit never makes a row agree.
    """

    inner: Criterion
    level: float = GOF_LEVEL
    what: str = "the best model"

    def verdict(self, ours: Fitted) -> str:
        v = self.inner.verdict(ours.value)
        if v != AGREES:
            return v
        return {True: AGREES, False: DIFFERS, None: INCONCLUSIVE}[ours.fits]

    def explain(self, ours: Fitted) -> str:
        parts = [self.inner.explain(ours.value)]
        if self.inner.verdict(ours.value) == AGREES and ours.fits is not True:
            parts.append(
                f"{self.what} does not fit (KS p < {self.level:g})"
                if ours.fits is False
                else f"goodness of fit of {self.what} not computed"
            )
        return "; ".join(x for x in parts if x)

    def describe(self) -> str:
        return (
            f"{self.inner.describe()}; and the goodness of fit of {self.what}: bootstrap "
            f"KS p ≥ {self.level:g} (p < {self.level:g}: does not fit, agrees becomes "
            "differs; p not computed: inconclusive)"
        )


def _family_text(fit: StepLengthFit) -> str:
    fam = fit.best
    tier = f", tier {fit.best_candidate.split('_')[-1]}" if fam == "wrw" else ""
    return (
        f"{fam} (w = {fit.family_weights[fam]:.2f}{tier}); "
        + ", ".join(f"{k} {v:.2f}" for k, v in sorted(fit.family_weights.items()) if k != fam)
        + f"; {fit.n} steps"
    )


def nu_rows(ens: dict[float, Ensemble], sizes: Sizes) -> list[Row]:
    """Fig. 2b and its inset: ν regimes below/above γ_c, the trend, the inset's peak."""
    main = [g for g in sorted(ens) if g in sizes.gammas]
    est = {g: _est(ens[g].nu, ens[g].n) for g in ens}
    below = {f"γ {g:g}": est[g] for g in main if g < GAMMA_C}
    above = {f"γ {g:g}": est[g] for g in main if g > GAMMA_C}
    rows = []
    how = f"{sizes.n} tracks × T = {sizes.t_end:g} per γ, 95 % bootstrap interval over tracks"
    if below:
        rows.append(
            Row(
                f"Fig. 2b: ν for γ < {GAMMA_C:g}",
                "Lévy walks, 1 < ν < 2",
                below,
                Each(Interval(*LEVY)),
                note=how,
            )
        )
    if above:
        crit = Each(Interval(*BROWNIAN))
        high = [k for k, e in above.items() if e.interval[0] >= BROWNIAN[1]]
        note = how
        if high and sizes.t_end < 2e4:
            note += (
                f"; {', '.join(high)} lie above ν = {BROWNIAN[1]:g} with tracks of "
                f"T = {sizes.t_end:g} < 2e4 (the paper's): the MSD is fitted up to lag "
                f"T/10 = {sizes.t_end / 10:g}, where a super-diffusive transient may "
                "remain"
            )
        rows.append(
            Row(f"Fig. 2b: ν for γ > {GAMMA_C:g}", "Brownian walks, ν ≈ 1", above, crit, note=note)
        )
    if len(main) >= 3:
        sl = slope(main, [est[g] for g in main])
        rows.append(
            Row(
                "Fig. 2b: slope dν/dγ over the main grid",
                "ν decreases as γ increases",
                sl,
                Sign(positive=False),
                note=f"least squares over γ = {main[0]:g}–{main[-1]:g} (inset "
                "window excluded), interval from the per-γ intervals",
            )
        )
    ins = [g for g in sorted(ens) if sizes.inset and sizes.inset[0] <= g <= sizes.inset[-1]]
    inwin = [g for g in ins if PEAK_WINDOW[0] - 1e-9 <= g <= PEAK_WINDOW[1] + 1e-9]
    outwin = [g for g in ins if g not in inwin]
    if inwin:
        peak = max(inwin, key=lambda g: est[g].value)
        if outwin:
            ours = {f"γ {peak:g}": est[peak], **{f"γ {g:g}": est[g] for g in outwin}}
            rows.append(
                Row(
                    f"Fig. 2b inset: largest ν among γ = {ins[0]:g}–{ins[-1]:g}",
                    f"peak at γ ≈ {PEAK_WINDOW[0]:g}–{PEAK_WINDOW[1]:g}",
                    ours,
                    Ranking((f"γ {peak:g}", tuple(f"γ {g:g}" for g in outwin))),
                    note=f"γ {peak:g}: the largest ν inside the paper's window",
                )
            )
        rows.append(
            Row(
                f"Fig. 2b inset: ν at γ = {peak:g} (largest in the window)",
                "nearly ballistic, ν ≈ 2",
                est[peak],
                Threshold(NEARLY_BALLISTIC),
                note=how,
            )
        )
    return rows


def fig2a_rows(fits: dict[tuple[float, float], StepLengthFit], sizes: Sizes) -> list[Row]:
    """Fig. 2a: the best family per (γ, l_min) against the paper's (Akaike weights)."""
    rows = []
    for f in sizes.factors:
        for g in sizes.step_gammas:
            fit = fits[(g, f)]
            fam, paper = FIG2A_PAPER.get(g, (None, None))
            if fam is None:
                continue
            note = []
            if fit.best == "wrw" and int(fit.best_candidate.split("J")[1]) == max_tier(fit):
                note.append(f"best WRW tier is the largest fitted (J = {max_tier(fit)})")
            rows.append(
                Row(
                    f"Fig. 2a: best model of C(l), γ = {g:g}, l_min = {f:g} W",
                    paper,
                    Fitted(dict(fit.family_weights), _fits(fit)),
                    FitsToo(Best(fam, STRONG)),
                    text=_family_text(fit),
                    note="; ".join(note),
                    gof=gof_text(fit),
                )
            )
    return rows


#: What the goodness-of-fit condition of the Fig. S6 rows is about.
_S6_WHAT = "the best model and the best WRW tier"


def _tier_name(tier: Estimate) -> str | None:
    """Candidate name ``wrw_J{J}`` of a :func:`tier_set` estimate (``None`` if no tier)."""
    return f"wrw_J{int(tier.value)}" if tier.finite else None


def _s6_gof(fit: StepLengthFit, tier: Estimate) -> str:
    """Goodness of fit of the best WRW tier, and of the best model when that is another."""
    c = _tier_name(tier)
    if c is None:
        return gof_text(fit)
    if c == fit.best_candidate:
        return gof_text(fit, c)
    return (
        f"best model {fit.best_candidate}: D = {fit.ks.get(fit.best_candidate, np.nan):.3f}, "
        f"p = {fit.p_value.get(fit.best_candidate, np.nan):.2f}; " + gof_text(fit, c)
    )


def s6_rows(s6: dict[tuple[int, float], StepLengthFit], sizes: Sizes) -> list[Row]:
    """Fig. S6 (γ = 1): best WRW tier per (N_p, T_max) where the paper states one, and the
    growth of the tier with statistics."""
    rows = []
    tiers = {k: tier_set(v) for k, v in s6.items()}
    fits = {k: _all_fit([_fits(v), _fits(v, _tier_name(tiers[k]))]) for k, v in s6.items()}
    n_max = max(k for k, _ in s6)
    for (k, t), fit in s6.items():
        if t == S6_PAPER_T and k in S6_PAPER:
            lo, hi, paper = S6_PAPER[k]
        elif t == S6_PAPER_T and k > max(S6_PAPER):
            lo, hi, paper = S6_PAPER_MORE
        elif t == S6_PAPER_TMAX and k == n_max:
            lo, hi, paper = S6_PAPER_LONG
        else:
            continue
        note = [f"best family {fit.best} (w = {fit.family_weights[fit.best]:.2f})"]
        if tiers[(k, t)].finite and int(tiers[(k, t)].value) == max_tier(fit):
            note.append(
                f"at the largest fitted tier J = {max_tier(fit)}: more tiers might fit better"
            )
        rows.append(
            Row(
                f"Fig. S6: best WRW tier J, N_p = {k}, T_max = {t:g}, "
                f"l_min = {sizes.s6_factor:g} W",
                paper,
                Fitted(tiers[(k, t)], fits[(k, t)]),
                FitsToo(
                    Interval(
                        lo - 0.5,
                        hi + 0.5,
                        label=f"{TIER_MASS:.0%} tier set within J = "
                        + (f"{lo}" if lo == hi else f"{lo}–{hi}"),
                    ),
                    what=_S6_WHAT,
                ),
                text=f"J = {tiers[(k, t)].value:.0f}, {TIER_MASS:.0%} set of tiers "
                f"{tiers[(k, t)].interval[0]:.0f}–{tiers[(k, t)].interval[1]:.0f}",
                note="; ".join(note),
                gof=_s6_gof(fit, tiers[(k, t)]),
            )
        )
    keys = list(s6)
    first, last = keys[0], keys[-1]
    if first != last:
        la = f"N_p = {last[0]}, T_max = {last[1]:g}"
        lb = f"N_p = {first[0]}, T_max = {first[1]:g}"
        pair = {la: tiers[last], lb: tiers[first]}
        note = ""
        if any(int(t.value) == max_tier(s6[k]) for k, t in tiers.items() if t.finite):
            note = f"some best tiers are at the largest fitted tier J = {max_tier(s6[last])}"
        rows.append(
            Row(
                "Fig. S6: best WRW tier, most vs least statistics",
                "higher tiers with more statistics (J = 3 → 4–5)",
                Fitted(pair, _all_fit([fits[last], fits[first]])),
                FitsToo(Ranking((la, lb)), what=_S6_WHAT + " at both ends"),
                text="; ".join(
                    f"{k}: J = {v.value:.0f} (set {v.interval[0]:.0f}–{v.interval[1]:.0f})"
                    for k, v in pair.items()
                ),
                note=note,
                gof=f"{la}: {_s6_gof(s6[last], tiers[last])}. "
                f"{lb}: {_s6_gof(s6[first], tiers[first])}",
            )
        )
    return rows


def s8_rows(s8: dict[float, list[Ensemble]], sizes: Sizes) -> list[Row]:
    """Fig. S8: the drop of ν from ε = 0, fast at γ = 1.08, 1.09 and slow at 0.9, 0.95."""
    rows = []
    fast = [g for g in S8_FAST if g in s8]
    slow = [g for g in S8_SLOW if g in s8]
    eps = [e for e in sizes.s8_eps if e > 0]
    if not fast or not slow or not eps or 0.0 not in sizes.s8_eps:
        return rows
    i0 = list(sizes.s8_eps).index(0.0)
    for e in sorted({eps[0], eps[-1]}):
        j = list(sizes.s8_eps).index(e)
        ours = {f"γ {g:g}": difference(_est(s8[g][i0].nu), _est(s8[g][j].nu)) for g in fast + slow}
        rows.append(
            Row(
                f"Fig. S8: drop ν(0) − ν(ε) at ε = {e:g}",
                f"ν falls fast with ε at γ = {', '.join(map(str, S8_FAST))}, slowly at "
                f"{', '.join(map(str, S8_SLOW))}",
                ours,
                Ranking((tuple(f"γ {g:g}" for g in fast), tuple(f"γ {g:g}" for g in slow))),
                note=f"{sizes.s8_n} tracks × T = {sizes.s8_t:g} per point; the two "
                "ν intervals combined as independent (the same ICs make them "
                "correlated, so this overstates the spread)",
            )
        )
    return rows


def _runs(sub: Sequence[float], grid: Sequence[float]) -> str:
    """``sub`` (a subset of the scanned ``grid``) as runs of consecutive grid points:
    ``"1.1, 1.4–1.6"``; ``"none"`` when empty."""
    idx = [i for i, g in enumerate(grid) if any(abs(g - v) < 1e-9 for v in sub)]
    runs: list[list[int]] = []
    for i in idx:
        if runs and i == runs[-1][-1] + 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    return (
        ", ".join(
            f"{grid[r[0]]:g}" if len(r) == 1 else f"{grid[r[0]]:g}–{grid[r[-1]]:g}" for r in runs
        )
        or "none"
    )


@dataclass(frozen=True)
class OrderRange:
    """Thresholds of a Fig. 2a scan at which the paper's ordering holds (:func:`paper_order_range`).

    Attributes
    ----------
    factors
        Scanned ``l_min / W``.
    ordered
        Those at which every gamma's lowest-AICc family is the paper's (any weight).
    clear
        Those of ``ordered`` at which every such family also has Akaike weight ``>= strong``:
        the range of ``l_min`` that gives the paper's ordering.
    fitting
        Those of ``clear`` at which every gamma's best model also fits (bootstrap KS
        ``p >= 0.1``).
    unknown
        Those of ``clear`` at which some best model's p-value was not computed.
    """

    factors: tuple[float, ...]
    ordered: tuple[float, ...]
    clear: tuple[float, ...]
    fitting: tuple[float, ...]
    unknown: tuple[float, ...]

    def __str__(self) -> str:
        return "f = " + _runs(self.clear, self.factors)


def paper_order_range(scan: dict[float, xr.Dataset], strong: float = STRONG) -> OrderRange:
    """Thresholds ``l_min / W`` of :func:`fig2a_scan` at which the best families are the
    paper's (:data:`FIG2A_PAPER`: power law at 0.7, WRW at 1.0, exponential at 1.4; the gammas
    of the scan that the paper names), with and without weight ``>= strong`` and fits.

    Raises
    ------
    ValueError
        The scan names none of the paper's gammas, or its gammas were scanned over different
        thresholds.
    """
    gs = [g for g in scan if g in FIG2A_PAPER]
    if not gs:
        raise ValueError(f"the scan has none of the paper's gammas {sorted(FIG2A_PAPER)}")
    factors = tuple(float(f) for f in scan[gs[0]]["factor"].values)
    for g in gs:
        if tuple(float(f) for f in scan[g]["factor"].values) != factors:
            raise ValueError("every gamma of the scan must use the same thresholds")
    ordered, clear, fitting, unknown = [], [], [], []
    for i, f in enumerate(factors):
        best = [str(scan[g]["best"].values[i]) for g in gs]
        if any(b != FIG2A_PAPER[g][0] for b, g in zip(best, gs, strict=True)):
            continue
        ordered.append(f)
        if any(
            float(scan[g]["family_weight"].sel(family=FIG2A_PAPER[g][0]).values[i]) < strong
            for g in gs
        ):
            continue
        clear.append(f)
        ok = _all_fit(
            _fits_p(
                float(
                    scan[g]["p_value"]
                    .sel(candidate=str(scan[g]["best_candidate"].values[i]))
                    .values[i]
                )
            )
            for g in gs
        )
        if ok is True:
            fitting.append(f)
        elif ok is None:
            unknown.append(f)
    return OrderRange(factors, tuple(ordered), tuple(clear), tuple(fitting), tuple(unknown))


@dataclass(frozen=True)
class PaperOrder(Criterion):
    """The paper's ordering of Fig. 2a holds at some scanned threshold, clearly and with
    models that fit: some ``f`` in ``OrderRange.fitting`` agrees; an empty range of clear
    ordering, or one where every best model set has ``p < 0.1``, differs; a clear ordering
    whose p-values were not computed is inconclusive."""

    strong: float = STRONG
    level: float = GOF_LEVEL

    def verdict(self, ours: OrderRange) -> str:
        if ours.fitting:
            return AGREES
        return INCONCLUSIVE if ours.unknown else DIFFERS

    def explain(self, ours: OrderRange) -> str:
        if not ours.clear:
            return "no scanned l_min gives the paper's ordering clearly"
        if not ours.fitting and not ours.unknown:
            return (
                f"ordering at f = {_runs(ours.clear, ours.factors)}, but there some best "
                f"model does not fit (p < {self.level:g})"
            )
        return ""

    def describe(self) -> str:
        return (
            f"some scanned l_min where every γ's best family is the paper's with Akaike "
            f"weight ≥ {self.strong:g} and every best model fits (bootstrap KS p ≥ "
            f"{self.level:g}); none: differs"
        )


_SHORT = {"power_law": "PL", "exponential": "exp", "wrw": "WRW"}


def scan_row(scan: dict[float, xr.Dataset], sizes: Sizes) -> Row:
    """Fig. 2a: the range of thresholds ``l_min = f W`` of the scan that gives the paper's
    ordering (power law / WRW / exponential), from :func:`paper_order_range`."""
    rng = paper_order_range(scan)
    gs = [g for g in scan if g in FIG2A_PAPER]
    per_f = []
    for i, f in enumerate(rng.factors):
        cells = []
        for g in gs:
            ds = scan[g]
            b, c = str(ds["best"].values[i]), str(ds["best_candidate"].values[i])
            if not b:
                cells.append("too few steps")
                continue
            w = float(ds["family_weight"].sel(family=b).values[i])
            p = float(ds["p_value"].sel(candidate=c).values[i])
            name = _SHORT.get(b, b) + (f" J{c.split('J')[1]}" if b == "wrw" else "")
            ok = _fits_p(p)
            cells.append(f"{name} {w:.2f}" + {True: " (fits)", False: "", None: " (p ?)"}[ok])
        per_f.append(f"{f:g}: " + " / ".join(cells))
    fits_at = {
        g: [
            float(f)
            for f, p in zip(
                rng.factors,
                [
                    float(scan[g]["p_value"].sel(candidate=str(c)).values[i]) if c else np.nan
                    for i, c in enumerate(scan[g]["best_candidate"].values)
                ],
                strict=True,
            )
            if _fits_p(p)
        ]
        for g in gs
    }
    f0, f1 = rng.factors[0], rng.factors[-1]
    return Row(
        f"Fig. 2a: thresholds l_min = f W, f in [{f0:g}, {f1:g}] "
        f"({len(rng.factors)} values), giving the paper's ordering",
        "power law at γ = 0.7, WRW at 1.0, exponential at 1.4, with l_min 'slightly larger than W'",
        rng,
        PaperOrder(),
        text=(
            f"clear (w ≥ {STRONG:g} at every γ): f = {_runs(rng.clear, rng.factors)}; "
            f"with every best model fitting: f = {_runs(rng.fitting, rng.factors)}; "
            f"in that order by AICc at any weight: "
            f"f = {_runs(rng.ordered, rng.factors)}"
        ),
        note=(
            f"best family and weight per f (γ = {' / '.join(f'{g:g}' for g in gs)}; "
            f"(fits): bootstrap KS p ≥ {GOF_LEVEL:g}, (p ?): not computed): "
            + "; ".join(per_f)
            + f". Steps re-extracted at each threshold; {sizes.n} tracks × "
            f"T = {sizes.t_end:g} per γ"
        ),
        gof="best model fits (p ≥ 0.1) at f = "
        + "; ".join(f"γ {g:g}: {_runs(fits_at[g], rng.factors)}" for g in gs),
    )


def paper_rows(
    ens: dict[float, Ensemble],
    fits: dict[tuple[float, float], StepLengthFit],
    s6: dict[tuple[int, float], StepLengthFit],
    s8: dict[float, list[Ensemble]],
    sizes: Sizes,
    scan: dict[float, xr.Dataset] | None = None,
) -> list[Row]:
    """All rows of the section (Fig. 2b, inset, Fig. 2a per threshold, the ``l_min`` scan
    when given, S6, S8)."""
    scan_rows = [scan_row(scan, sizes)] if scan else []
    return (
        nu_rows(ens, sizes)
        + fig2a_rows(fits, sizes)
        + scan_rows
        + s6_rows(s6, sizes)
        + s8_rows(s8, sizes)
    )


def _shared_text(sizes: Sizes) -> str:
    """The methods sentence on the scan thresholds whose rows are the Fig. 2a fits."""
    shared = sorted(set(sizes.factors) & set(sizes.scan_factors))
    if not shared:
        return "every threshold is fitted anew"
    return (
        f"at f = {_runs(shared, sizes.scan_factors)} its rows are the Fig. 2a fits (the same "
        f"steps, candidates and bootstrap stream of the best model), the others are fitted anew"
    )


def make(out: Path, quick: bool) -> Section:
    """Figs. 2a (with its ``l_min`` scan), 2b, S6, S8 as PNGs in ``out`` and the paper-vs-ours
    rows."""
    sizes = SIZES[mode_of(quick)]
    out = Path(out)
    ens = fig2b(sizes, progress=True)
    fits = fig2a(ens, sizes, progress=True)
    scan = fig2a_scan(ens, sizes, progress=True, fits=fits)
    s6_ens = s6_ensemble(sizes, progress=True)
    s6 = s6_fits(s6_ens, sizes, progress=True)
    s6_text = s6_ballistic_text(
        s6_ens, sizes, s6, s6_fits(s6_ens, sizes, drop_ballistic=True, progress=True)
    )
    s8 = figs8(sizes, base=ens, progress=True)
    names = [
        save(plot_fig2b(ens, sizes), out / "fig2b_nu.png"),
        save(plot_fig2a(fits, sizes), out / "fig2a_steps.png"),
        save(plot_fig2a_scan(scan, sizes), out / "fig2a_lmin_scan.png"),
        save(plot_figs6(s6), out / "figS6_statistics.png"),
        save(plot_figs8(s8, sizes), out / "figS8_perturbation.png"),
    ]
    failed = sum(e.n_failed for e in ens.values()) + sum(e.n_failed for r in s8.values() for e in r)
    text = (
        f"Rigid filaments, {sizes.n} random ICs in the unit cell × T = {sizes.t_end:g} "
        f"per γ (paper: 400 × 2e4), closed-form field (the perturbed flow of Fig. S8 "
        f"too), tol {TOL:g}; Fig. S8 with {sizes.s8_n} ICs × T = {sizes.s8_t:g} per ε. "
        f"ν: slope of "
        f"the ensemble-averaged time-averaged MSD (sampled every {sizes.dt_msd:g}) over "
        f"τ ∈ [10, T/10], 95 % bootstrap interval over ICs (`msd_exponent`). Steps: "
        f"turning points on samples every {sizes.dt_steps:g}, l_min = f W, fits on "
        f"l ≥ l_min (`fit_step_lengths`: power law, exponential, WRW J = 1..8; AICc "
        f"weights; a best family needs w ≥ {STRONG:g} to count). The Akaike weight ranks "
        f"models; it does not say the best one fits: the goodness-of-fit column gives the "
        f"KS distance D of the best model and its parametric-bootstrap p-value (Clauset, "
        f"Shalizi & Newman 2009; at most {sizes.gof_boot} refits, stopped once p < "
        f"{GOF_LEVEL:g} or p ≥ {GOF_LEVEL:g} is settled at 99 %); p < {GOF_LEVEL:g}: the "
        f"model does not fit, and the row cannot agree. The l_min scan re-extracts the "
        f"steps at f = {_runs(sizes.scan_factors, sizes.scan_factors)} "
        f"({len(sizes.scan_factors)} thresholds), with the goodness of fit of the best "
        f"model only; "
        f"{_shared_text(sizes)}. Fig. S6: first N_p of "
        f"{max(sizes.s6_np)} tracks, γ = 1; the WRW tier's uncertainty is the smallest "
        f"set of tiers holding {TIER_MASS:.0%} of the WRW Akaike weight."
        + (f" Failed integrations: {failed}." if failed else " No integration failed.")
        + "\n\n"
        + s6_text
    )
    rows = paper_rows(ens, fits, s6, s8, sizes, scan)
    return Section(
        title="Transport: MSD exponents and step lengths (Fig. 2a–b, S6, S8)",
        figures=names,
        rows=rows,
        text=text,
        sizes=sizes,
    )
