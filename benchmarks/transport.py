"""What one Fig. 2b point costs, and which tolerance its statistics need.

One Fig. 2b point = 400 rigid filaments × T = 2e4 sampled every 1 (the paper's sizes), reduced to
the MSD exponent ``nu`` with its 95 % bootstrap interval. On chaotic trajectories individual
tracks computed at different tolerances separate after a few Lyapunov times, so the tolerance
study compares *statistics*: ``nu`` and its interval, the Akaike weights of the step-length fits,
and a two-sample Kolmogorov–Smirnov test between the step-length samples. A second table checks
the sampling interval of the turning points.

Run ``python -m benchmarks.transport [--quick]`` from the repository root; writes the section
``transport`` of ``docs/accuracy.md``. Times are wall clock and process CPU (all threads); the
machine's load average is printed beside them, since other jobs share the cores.

``python -m benchmarks.transport --fits`` measures only the step-length fits (section
``transport-fits`` of ``docs/transport.md``): ``fit_step_lengths`` with the WRW start grid in
one kernel against the per-point loop it replaced (``WRW._grid_start_reference``), interleaved
in one process (medians of alternating repeats), with the largest change of any result, and
the cost of the goodness-of-fit bootstrap (``gof=True``). ``--refits`` times the fits with
their goodness of fit as the reproduction runs them, with the code before the WRW Newton steps
stopped at the bounds of ``1/q`` (:data:`BEFORE_REFITS`, imported from git by
:func:`benchmarks.baseline.baseline_package`) and now, alternating in one process (section
``transport-refits`` of ``docs/transport.md``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import time
from typing import Any

import numpy as np
from scipy import stats

from benchmarks._report import DOCS, cpu_model, interleave_runs, timed, write_section
from chaosfil.reproduce.transport import TOL, Ensemble, fit_steps, pooled_steps, simulate
from chaosfil.transport import StepLengthFit, fit_step_lengths, sample_step_lengths
from chaosfil.transport.models import WRW

#: Threshold factor (l_min = f W) of the step-length statistics compared here (the smallest one
#: above the sqrt(2) W pile-up; see chaosfil/reproduce/transport.py).
FACTOR = 1.5


def _load() -> float:
    return os.getloadavg()[0]


def _timed(fn: Any, *a: Any, **kw: Any) -> tuple[Any, float, float, float]:
    """``(result, wall s, CPU s, load average at the end)``."""
    return (*timed(fn, *a, **kw), _load())


def _fit_cells(fit: StepLengthFit) -> tuple[str, str]:
    fw = ", ".join(f"{k} {v:.2f}" for k, v in fit.family_weights.items())
    return f"{fit.best_candidate} ({fit.weights[fit.best_candidate]:.2f})", f"{fw}; n = {fit.n}"


#: The gammas of the tolerance study: Lévy walks, the ballistic window, Brownian walks.
GAMMAS = (0.7, 1.0, 1.085, 1.4)
#: Level of each test of a tolerance at a gamma (the difference of nu, the KS test of the
#: steps), uncorrected for the number of tests: a screen for a difference, where a correction
#: would only make a tolerance pass more easily.
LEVEL = 0.05
#: The two-sided critical z of :data:`LEVEL`.
Z_CRIT = float(stats.norm.ppf(1 - LEVEL / 2))


def _dnu(a: Ensemble, b: Ensemble) -> tuple[float, float, float, float]:
    """``(nu_a - nu_b, low, high, z)``: the difference with its paired 95 % bootstrap interval
    and ``z = |nu_a - nu_b| / sd``, ``sd`` the standard deviation of the paired replicates.

    The two ensembles have the same number of tracks and ``msd_exponent``'s fixed bootstrap
    seed, so replicate ``k`` of both resamples the same track indices: the differences of
    their replicates are a bootstrap of the difference over pairs of tracks, valid whether the
    pairs are correlated (same starts, tracks that stay regular) or not (other starts). NaN
    where the ensembles differ in size or the replicates have no spread."""
    d = a.nu.nu - b.nu.nu
    ra, rb = a.nu.nu_boot, b.nu.nu_boot
    if a.nu.n_members != b.nu.n_members or ra.size != rb.size or ra.size < 2:
        return d, float("nan"), float("nan"), float("nan")
    diff = ra - rb
    sd = float(np.std(diff, ddof=1))
    lo, hi = (float(q) for q in np.percentile(diff, (2.5, 97.5)))
    return d, lo, hi, abs(d) / sd if sd > 0 else float("nan")


def tolerance_table(
    gammas: tuple[float, ...], n: int, t_end: float, tols: tuple[float, ...]
) -> tuple[str, str, str, float | None]:
    """Statistics vs tolerance: same ICs, dt_sample 0.2 (steps) and 1 (MSD), against the
    tightest tolerance, with the tightest tolerance on other ICs (seed 1) as the size of a
    difference between two draws.

    A tolerance passes at a gamma when the difference of ``nu`` from the tightest
    tolerance's (z) and the KS test of the steps are both not significant at ``LEVEL`` and
    the best family is the same. Where seed 1 itself fails a test at a gamma (the test tells
    two draws of ICs apart there), a tolerance passes it if it is no farther from the
    tightest tolerance than seed 1 (z, the KS distance D). Returns the Markdown table, the
    verdict per gamma, the summary per tolerance (all computed from the rows) and the
    loosest tolerance that passes at every gamma (``None``: none but the tightest)."""
    rows = [
        "| γ | tol | ν [95 % CI] | Δν [paired 95 %] | z of Δν | best fit (weight) | "
        "family weights; steps | "
        "KS D, p vs tightest | wall s | CPU s | load |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    tight = min(tols)
    runs = [(t, 0) for t in tols if t != tight] + [(tight, 1)]
    passed = {r: True for r in runs}
    z_max: dict[tuple[float, int], float] = {r: 0.0 for r in runs}
    p_min: dict[tuple[float, int], float] = {r: 1.0 for r in runs}
    half: dict[tuple[float, int], float] = {r: 0.0 for r in runs}
    verdict = []
    for g in gammas:
        res = {
            (tol, seed): _timed(
                simulate,
                g,
                n,
                t_end,
                tol=tol,
                seed=seed,
                dt_sample=0.2,
                dt_msd=1.0,
                factors=(FACTOR,),
            )
            for tol, seed in [*runs[:-1], (tight, 0), runs[-1]]
        }
        fits = {r: fit_steps(out[0], FACTOR) for r, out in res.items()}
        ref_ens = res[tight, 0][0]
        ref = pooled_steps(ref_ens, FACTOR)
        ref_family = fits[tight, 0].best
        tests = {}
        for r in runs:
            ens = res[r][0]
            ks = stats.ks_2samp(pooled_steps(ens, FACTOR), ref)
            same = fits[r].best == ref_family
            tests[r] = (_dnu(ens, ref_ens), float(ks.statistic), float(ks.pvalue), same)
        (*_, zb), db, pb, fb = tests[tight, 1]
        z_ok, ks_ok = zb < Z_CRIT, pb > LEVEL
        for (tol, seed), (ens, wall, cpu, load) in res.items():
            best, fw = _fit_cells(fits[tol, seed])
            label = f"{tol:.0e}" + (f", seed {seed}" if seed else "")
            t = tests.get((tol, seed))
            rows.append(
                f"| {g} | {label} | {ens.nu.nu:.3f} [{ens.nu.ci[0]:.3f}, "
                f"{ens.nu.ci[1]:.3f}] | {'—' if t is None else _dnu_cell(t[0])} | "
                f"{'—' if t is None else f'{t[0][3]:.1f}'} | {best} | "
                f"{fw} | {'—' if t is None else f'{t[1]:.3f}, {t[2]:.2g}'} | {wall:.1f} | "
                f"{cpu:.1f} | {load:.1f} |"
            )
            print(rows[-1], flush=True)
        fails = []
        for r in runs:
            (_, lo, hi, z), d, p, same = tests[r]
            half[r] = max(half[r], (hi - lo) / 2)
            z_max[r], p_min[r] = max(z_max[r], z), min(p_min[r], p)
            if r == (tight, 1):
                continue
            ok = (z < Z_CRIT if z_ok else z <= zb) and (p > LEVEL if ks_ok else d <= db)
            ok = ok and (same or not fb)
            passed[r] = passed[r] and ok
            if not ok:
                fails.append(f"{r[0]:.0e}")
        relaxed = [
            f"{what} (seed 1: {val}), so a tolerance there must be no farther than seed 1"
            for what, val, u in (
                ("the ν test", f"z = {zb:.1f}", z_ok),
                ("the KS test", f"D = {db:.3f}, p = {pb:.2g}", ks_ok),
            )
            if not u
        ] + ([] if fb else ["the family (seed 1: another family), which is not compared here"])
        cpu = {t: res[t, 0][2] for t in tols}
        verdict.append(
            f"γ = {g}: "
            + (f"fails at {', '.join(fails)}" if fails else "every tolerance passes")
            + ("; two draws of ICs differ here in " + "; ".join(relaxed) if relaxed else "")
            + "; CPU "
            + ", ".join(f"{cpu[t]:.1f} s at {t:.0e}" for t in tols)
            + "."
        )
    summary = (
        "Over the γ, the largest z of Δν, the widest paired interval of Δν (its half-width: "
        "the smallest change of ν the comparison resolves) and the smallest KS p: "
    ) + "; ".join(
        f"{r[0]:.0e}{', seed 1 (two draws of ICs)' if r[1] else ''}: z {z_max[r]:.1f}, "
        f"± {half[r]:.3f}, p {p_min[r]:.2g}"
        for r in runs
    )
    loosest = max((r[0] for r in runs[:-1] if passed[r]), default=None)
    return "\n".join(rows), " ".join(verdict), summary + ".", loosest


def _dnu_cell(dnu: tuple[float, float, float, float]) -> str:
    d, lo, hi, _ = dnu
    return f"{d:+.3f} [{lo:+.3f}, {hi:+.3f}]"


def sampling_table(gamma: float, n: int, t_end: float, dts: tuple[float, ...], tol: float) -> str:
    """Step-length statistics vs the sampling interval of the turning points."""
    rows = [
        "| dt_sample | best fit (weight) | family weights; steps | wall s |",
        "|---|---|---|---|",
    ]
    for dt in dts:
        ens, wall, _, _ = _timed(
            simulate, gamma, n, t_end, tol=tol, dt_sample=dt, dt_msd=None, factors=(FACTOR,)
        )
        best, fw = _fit_cells(fit_steps(ens, FACTOR))
        rows.append(f"| {dt:g} | {best} | {fw} | {wall:.1f} |")
        print(rows[-1], flush=True)
    return "\n".join(rows)


def point_cost(
    gamma: float, n: int, t_end: float, tol: float
) -> tuple[Ensemble, float, float, float]:
    """Wall and CPU of one Fig. 2b point (run + MSD + bootstrap), dt_sample = 1."""
    simulate(gamma, 8, 20.0, tol=tol, dt_msd=None)  # compile / load the JIT cache
    return _timed(simulate, gamma, n, t_end, tol=tol, dt_sample=1.0, dt_msd=1.0)


def _fit_datasets(quick: bool) -> list[tuple[str, np.ndarray, float]]:
    """(label, step lengths, l_min): synthetic samples and turning-point steps of rigid
    filaments (24 tracks x T = 2000, the quick report's Fig. 2a sizes)."""
    rng = np.random.default_rng(0)
    out = [
        (
            f"WRW J=3 synthetic, n = {n}",
            sample_step_lengths("wrw_J3", n, l_min=1.0, q=2.0, b=0.3, rng=rng),
            1.0,
        )
        for n in ((300, 3000) if quick else (300, 3000, 30000))
    ]
    out.append(
        (
            "power law synthetic, n = 3000",
            sample_step_lengths("power_law", 3000, l_min=1.0, beta=1.2, rng=rng),
            1.0,
        )
    )
    gammas = (1.0,) if quick else (0.7, 1.0, 1.4)
    return out + _turning_point_steps(gammas, (1.1, 1.5), 24, 2000.0)


def _turning_point_steps(
    gammas: tuple[float, ...], factors: tuple[float, ...], n: int, t_end: float
) -> list[tuple[str, np.ndarray, float]]:
    """``(label, steps, l_min)`` per gamma and threshold factor: the pooled turning-point
    steps (l_min = f W) of ``n`` rigid filaments to ``t_end``, sampled every 0.2."""
    out = []
    for g in gammas:
        ens = simulate(g, n, t_end, dt_sample=0.2, dt_msd=None, factors=factors)
        out += [
            (f"γ = {g}, l_min = {f} W ({n} × {t_end:g})", pooled_steps(ens, f), f / g)
            for f in factors
        ]
    return out


def _max_change(a: Any, b: Any) -> tuple[float, float]:
    """Largest |Δ ln L| and |Δ weight| over the candidates of two fits."""
    dll = max(abs(a.loglik[m] - b.loglik[m]) for m in a.loglik)
    dw = max(abs(a.weights.get(m, 0.0) - b.weights.get(m, 0.0)) for m in a.loglik)
    return dll, dw


def fits_table(quick: bool, repeats: int = 5) -> str:
    """Markdown: fit_step_lengths old grid vs new grid (interleaved), and with gof=True."""
    new_grid, old_grid = WRW._grid_start, WRW._grid_start_reference
    load0 = _load()
    rows = [
        "| data | n fitted | before (loop grid) s | after (grid kernel) s | ratio | "
        "max Δ ln L | max Δ weight | best | gof=True, 1000 refits, s | p of best |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, l, lm in _fit_datasets(quick):
        times: dict[str, list[float]] = {"old": [], "new": []}
        fits = {}
        fit_step_lengths(l, lm)  # warm (JIT cache)
        for _ in range(repeats):
            for side, grid in (("old", old_grid), ("new", new_grid)):
                WRW._grid_start = grid
                t0 = time.perf_counter()
                fits[side] = fit_step_lengths(l, lm)
                times[side].append(time.perf_counter() - t0)
        WRW._grid_start = new_grid
        to, tn = float(np.median(times["old"])), float(np.median(times["new"]))
        dll, dw = _max_change(fits["new"], fits["old"])
        t0 = time.perf_counter()
        g = fit_step_lengths(l, lm, gof=True, n_boot=1000)
        tg = time.perf_counter() - t0
        best = fits["new"].best_candidate + (
            "" if best_same(fits) else f" (before: {fits['old'].best_candidate})"
        )
        rows.append(
            f"| {label} | {g.n} | {to:.3f} | {tn:.3f} | {to / tn:.1f}× | {dll:.1e} | "
            f"{dw:.1e} | {best} | {tg:.1f} | {g.p_value[g.best_candidate]:.3f} |"
        )
        print(rows[-1], flush=True)
    head = (
        f"*{cpu_model()}, {os.cpu_count()} cores · load "
        f"average {load0:.1f} at the start, {_load():.1f} at the end (shared machine); "
        f"medians of {repeats} alternating repeats per side in one process.* Rerun: "
        f"`python -m benchmarks.transport --fits`."
    )
    return head + "\n\n" + "\n".join(rows)


#: The main before the WRW Newton steps stopped at the bound of ``1/q`` they would cross
#: (they halved the whole step instead) and before ``ln L`` was summed with compensation.
BEFORE_REFITS = "cf1d720"


def _refit_datasets(quick: bool) -> list[tuple[str, np.ndarray, float]]:
    """``(label, steps, l_min)``: the pooled step lengths of Fig. 2a's gammas at l_min = 1.1 W
    and 2 W, from ensembles of the paper's size (400 tracks x 2e4; quick: 24 x 2000), and of
    Fig. S6's longest run (gamma 1, l_min 1.5 W, 400 x 1e5; quick: 24 x 4000), the sample
    sizes whose fits the reproduction pays for."""
    n, t_end = (24, 2000.0) if quick else (400, 2e4)
    return _turning_point_steps((1.0, 1.4), (1.1, 2.0), n, t_end) + _turning_point_steps(
        (1.0,), (1.5,), n, 2 * t_end if quick else 5 * t_end
    )


def refits_table(quick: bool, rounds: int = 2) -> str:
    """Markdown: ``fit_step_lengths(..., gof=True, gof_stop=True)`` of the reproduction's fits,
    with the code of :data:`BEFORE_REFITS` and now, alternating ``rounds`` times in one
    process (medians), with what each finds."""
    from benchmarks.baseline import baseline_package

    base = baseline_package(BEFORE_REFITS, "chaosfil_refits_before")
    base_fit = importlib.import_module(f"{base.__name__}.transport").fit_step_lengths
    kw = {"gof": True, "n_boot": 1000, "gof_stop": True}
    load0 = _load()
    rows = [
        "| data | n | before s (CPU s) | now s (CPU s) | wall ratio | best before → now | "
        "p of best before → now | largest ln L gain of a WRW tier |",
        "|---|---:|---:|---:|---:|---|---|---:|",
    ]
    for label, l, lm in _refit_datasets(quick):
        base_fit(l[:2000], lm, **kw)  # compile both (numba) before timing
        fit_step_lengths(l[:2000], lm, **kw)
        runs = interleave_runs(
            {
                "before": lambda l=l, lm=lm: base_fit(l, lm, **kw),
                "now": lambda l=l, lm=lm: fit_step_lengths(l, lm, **kw),
            },
            rounds,
        )
        med = {
            k: (float(np.median(r["wall"])), float(np.median(r["cpu"]))) for k, r in runs.items()
        }
        old, new = runs["before"]["res"], runs["now"]["res"]
        gain = max(new.loglik[m] - old.loglik[m] for m in new.loglik if m.startswith("wrw"))
        rows.append(
            f"| {label} | {new.n} | {med['before'][0]:.1f} ({med['before'][1]:.1f}) | "
            f"{med['now'][0]:.1f} ({med['now'][1]:.1f}) | "
            f"{med['before'][0] / med['now'][0]:.1f}× | "
            f"{old.best_candidate} → {new.best_candidate} | "
            f"{old.p_value[old.best_candidate]:.3f} → {new.p_value[new.best_candidate]:.3f} | "
            f"{gain:.3f} |"
        )
        print(rows[-1], flush=True)
    head = (
        f"*{cpu_model()}, {os.cpu_count()} cores · load average {load0:.1f} at the start, "
        f"{_load():.1f} at the end (shared machine); medians of {rounds} alternating rounds "
        f"per side in one process, wall s with process CPU s (all threads).* The fits of "
        f"Fig. 2a with the goodness of fit of each family's best candidate (at most 1000 "
        f"refits, early stop), and Fig. S6's longest, with the code of {BEFORE_REFITS} "
        f"(a Newton step in 1/q that would cross a bound halved as a whole; ln L summed "
        f"plainly; BFGS on all data before the Newton) and now. Rerun: "
        f"`python -m benchmarks.transport --refits`."
    )
    return head + "\n\n" + "\n".join(rows)


def best_same(fits: dict[str, Any]) -> bool:
    return fits["new"].best_candidate == fits["old"].best_candidate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke test)")
    ap.add_argument(
        "--fits", action="store_true", help="only the step-length fit timings (docs/transport.md)"
    )
    ap.add_argument(
        "--refits",
        action="store_true",
        help="only the goodness-of-fit refits before and now (docs/transport.md)",
    )
    a = ap.parse_args()
    if a.refits:
        md = "### Cost of the goodness of fit (benchmarks/transport.py --refits)\n\n"
        md += refits_table(a.quick)
        if not a.quick:
            write_section("transport-refits", md, page=DOCS / "transport.md")
        print(md)
        return
    if a.fits:
        md = "### Cost of the step-length fits (benchmarks/transport.py --fits)\n\n"
        md += fits_table(a.quick)
        if not a.quick:
            write_section("transport-fits", md, page=DOCS / "transport.md")
        print(md)
        return
    n_pt, t_pt = (48, 2000.0) if a.quick else (400, 2e4)
    n_tol, t_tol = (24, 2000.0) if a.quick else (200, 2e4)
    n_dt, t_dt = (24, 1000.0) if a.quick else (100, 5000.0)
    tols = (1e-6, 1e-7, 1e-8, 1e-10)
    t0, load0 = time.perf_counter(), _load()
    print(f"load average {load0:.1f} at start", flush=True)
    ens, wall, cpu, load = point_cost(1.0, n_pt, t_pt, TOL)
    frac = n_pt * t_pt / (400 * 2e4)
    cost = (
        f"One Fig. 2b point: γ = 1.0, {n_pt} tracks × T = {t_pt:g}, dt_sample 1, tol {TOL:g}, "
        f"closed-form field, SIMD batches of 4 on 2 threads, including the MSD (FFT) and "
        f"1000 bootstrap resamples: **wall {wall:.0f} s, CPU {cpu:.0f} s** (load average "
        f"{load:.1f} on 2 cores at the end); on two otherwise idle cores about CPU/2 = "
        f"{cpu / 2:.0f} s. ν = {ens.nu.nu:.3f} [{ens.nu.ci[0]:.3f}, {ens.nu.ci[1]:.3f}]."
    )
    if frac < 1:
        cost += (
            f" This is {frac:.1%} of the paper's point; extrapolated linearly in "
            f"tracks × T: wall {wall / frac / 60:.1f} min as measured, "
            f"{cpu / 2 / frac / 60:.1f} min idle."
        )
    print(cost, flush=True)
    tol_md, verdict, summary, loosest = tolerance_table(GAMMAS, n_tol, t_tol, tols)
    choice = (
        "No tolerance looser than the tightest passes at every γ."
        if loosest is None
        else f"The loosest tolerance that passes at every γ is {loosest:.0e}."
    )
    choice += f" The reproduction runs at tol {TOL:g} (`chaosfil.reproduce.transport.TOL`)."
    samp_md = sampling_table(1.0, n_dt, t_dt, (0.1, 0.2, 0.5, 1.0), TOL)
    md = f"""## Transport statistics (benchmarks/transport.py)

*{platform.processor() or platform.machine()}, \
{os.cpu_count()} cores · load average {load0:.1f} at the start, {_load():.1f} at the end (the \
machine is shared).* Rerun: `python -m benchmarks.transport` \
(`--quick` for a smoke test).

### Cost of one Fig. 2b point

{cost}

Target: ≤ 5 min per γ. A Fig. 2a γ (turning points need `dt_sample` 0.2) takes the same
integrator steps: theta must move less than 0.9 π between internal samples
(`chaosfil.rigid._integrate`; every 0.37 L/U0 at γ = 1, from the bound on |dθ/dt|), which
refines `dt_sample` 1 to 3 points
per unit and leaves 0.2 as it is (5 per unit); the grid values come from heyoka's dense output
without shortening a step, and the step-length reduction is added.

### Statistics vs tolerance

Same {n_tol} random ICs × T = {t_tol:g} per row (the paper's track length), turning points
on samples every 0.2 with l_min = {FACTOR} W, MSD on samples every 1, fit window
τ ∈ [10, T/10]; γ = {", ".join(f"{g:g}" for g in GAMMAS)}: Lévy walks, the ballistic window,
Brownian walks. Tracks at different tolerances separate after a few Lyapunov times
(λ₁ ≈ 0.4–0.7), so each row is in effect a new draw of the same statistics; the row
"seed 1" is the tightest tolerance on other ICs, the size of a difference between two draws.
A tolerance passes at a γ when neither test against the tightest tolerance is significant at
{LEVEL:g} (uncorrected for the number of tests: a screen, where a correction would only make
passing easier): the difference of ν (Δν with its paired 95 % bootstrap interval: replicate k
of both runs resamples the same tracks, so the interval counts the correlation of rows on the
same starts; z of Δν: |Δν| over the standard deviation of the paired replicates, below
{Z_CRIT:.2f}) and the two-sample Kolmogorov–Smirnov test between the
step-length samples (D and p; the steps of one track are not independent, so p is only a
guide); and the best family is the same. Where seed 1 fails a test at a γ, two draws of ICs
differ there by more than the test allows, and a tolerance passes it if it is no farther from
the tightest tolerance than seed 1. Passing is a screen, not proof that a tolerance is as good
as the tightest: a change of ν smaller than the half-width of the paired interval goes unseen.

{tol_md}

{verdict}

{summary} {choice}

### Step lengths vs sampling interval

γ = 1.0, {n_dt} tracks × T = {t_dt:g}, tol {TOL:g}, l_min = {FACTOR} W. Turning points are
extrema of the sampled x(t), y(t); a grid as coarse as the time to cross a vortex (~1) aliases
the undulations inside cells into spurious extrema (more, shorter steps), so Fig. 2a and S6 use
0.2, where the step count and the fits no longer change with the grid.

{samp_md}

_total {time.perf_counter() - t0:.0f} s_
"""
    if not a.quick:
        write_section("transport", md)
    print(md)


if __name__ == "__main__":
    main()
