"""Which flexible scheme traps the right number of filaments at (gamma 0.8, eta 10)?

At the paper's size the ``"auto"`` scheme (BDF3 at its automatic dt = 2.5e-2 there) trapped 18
of 32 filaments where the paper's BDF2 (dt = 1e-2) trapped 6. This study reruns the same 32
starts (``RandomIC(32, seed=0)`` of the phase diagram's scene, n = 101, samples every L/U0) with
each scheme at its automatic dt, at dt/2 (BDF3 also at dt/4) and at the other scheme's dt, and
BDF2 with the C library's sines (a run that differs from the default only in rounding: the
null), to ``T`` (default 6000 L/U0), and compares

* the states by :func:`chaosfil.classify` (the phase diagram's rules) at ``T``, member by member;
* the capture rate: a member is *captured* at the end of its last excursion farther than
  ``2 W`` from the centre of its final orbit, if its CoM spans at most ``CAPTURE_SPAN`` W over
  the last ``CAPTURE_TAIL`` samples (the trapped attractor is a periodic orbit around a vortex
  centre, 0.34 W across); members captured within ``START_TRAPPED`` L/U0 are trapped by their
  start and left out; the rate is captures per free member-time (maximum likelihood for a
  constant rate, Poisson 95 % interval), two rates are compared by the conditional binomial
  test of two Poisson counts, all of them by a chi-square test of one common rate;
* the trapped orbit itself (radius, and its centre's distance from a vortex centre, of the
  members trapped from the start);
* how long two runs of one member stay together (first time the CoMs are more than ``APART`` W
  apart): beyond it, member-by-member comparisons measure chaos, not the scheme;
* the CoM error at t = 5 and 20 against BDF3 at ``REF_DT`` (within that time the members do
  converge in dt).

Run from the repository root: ``NUMBA_NUM_THREADS=1 python -m benchmarks.flexible_schemes``
(``--runs LABEL,...`` computes only those runs, ``--runs none`` none, so that the page is
rewritten from the cache; ``--cache DIR`` keeps the tracks, ``--stores DIR`` holds the
paper-size stores, ``--t-end``;
~14 min CPU for all runs, 2-4x that in wall time on a loaded machine). Each run is cached as a
``.npz`` of its tracks, so the page can be rewritten without recomputing them; the section
``flexible-schemes`` of ``docs/flexible.md`` is written from the cached runs (a run cached to
the paper's T = 2e4, e.g. by ``--t-end 20000 --runs bdf3-vector-0.025 --no-write``, is also
reported there). Units: lengths in L (W = L/gamma the vortex
side), time in L/U0.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import DOCS, cpu_model, write_section  # noqa: E402
from chaosfil.classification import classify  # noqa: E402
from chaosfil.ensemble import open_ensemble  # noqa: E402
from chaosfil.flexible import Flexible, simulate  # noqa: E402
from chaosfil.flows import CellularFlow  # noqa: E402
from chaosfil.scene import RandomIC, Scene  # noqa: E402

GAMMA, ETA, N_POINTS, N_IC, SEED = 0.8, 10.0, 101, 32, 0
W = 1.0 / GAMMA
#: Captured: the CoM spans at most this many W over the last ``CAPTURE_TAIL`` samples.
CAPTURE_SPAN = 0.5
CAPTURE_TAIL = 500
#: Captures before this time (L/U0) are set by the start, not by the chaotic transient.
START_TRAPPED = 100.0
#: Two runs of one member are "together" while their CoMs are closer than this (units W).
APART = 0.1
PAGE = DOCS / "flexible.md"
#: The phase diagram's track length (L/U0).
PAPER_T = 2e4


@dataclass(frozen=True)
class Run:
    """One scheme, sine evaluation and fixed dt (L/U0)."""

    scheme: str
    trig: str
    dt: float

    @property
    def label(self) -> str:
        """``scheme-trig-dt``, the run's name in the tables and the cache."""
        return f"{self.scheme}-{self.trig}-{self.dt:g}"


#: The runs, in the order of the table: production dt first, then refinements, then the other
#: scheme's dt; ``bdf2-libm-0.01`` differs from ``bdf2-vector-0.01`` only in rounding (the null).
RUNS = (
    Run("bdf3", "vector", 0.025),
    Run("bdf3", "vector", 0.0125),
    Run("bdf3", "vector", 0.01),
    Run("bdf3", "vector", 0.00625),
    Run("bdf2", "vector", 0.01),
    Run("bdf2", "libm", 0.01),
    Run("bdf2", "vector", 0.005),
    Run("bdf2", "vector", 0.025),
)


#: The schemes' automatic steps at this point (``"auto"`` picks BDF3 at 2.5e-2 here).
PRODUCTION = (Run("bdf3", "vector", 0.025), Run("bdf2", "vector", 0.01))


def initial_states() -> np.ndarray:
    """The phase diagram's starts at this point: ``RandomIC(32, seed=0)`` (units L, rad)."""
    return Scene(CellularFlow(GAMMA), ic=RandomIC(N_IC, seed=SEED)).initial_states()


def cached(run: Run, t_end: float, cache: Path) -> bool:
    """Whether ``cache`` holds ``run`` to at least ``t_end``."""
    return any(float(f.stem.rsplit("-T", 1)[1]) >= t_end for f in cache.glob(f"{run.label}-T*.npz"))


def compute(run: Run, t_end: float, cache: Path) -> dict[str, np.ndarray]:
    """Tracks ``x, y`` (member, time; samples every L/U0) of ``run`` to ``t_end``, from the
    cache when a run at least as long is there; ``cpu`` the process CPU seconds of the run
    (of a longer cached run, scaled to ``t_end``). Refuses a run that adapted ``dt``."""
    for f in sorted(cache.glob(f"{run.label}-T*.npz")):
        if float(f.stem.rsplit("-T", 1)[1]) >= t_end:
            d = dict(np.load(f))
            n = int(round(t_end)) + 1
            return {
                "x": d["x"][:, :n],
                "y": d["y"][:, :n],
                "cpu": d["cpu"] * (n - 1) / (d["x"].shape[1] - 1),
            }
    fil = Flexible(ETA, n=N_POINTS, dt=run.dt, adapt=True, scheme=run.scheme, trig=run.trig)
    c0 = time.process_time()
    ds = simulate(CellularFlow(GAMMA), fil, initial_states(), t_end, 1.0, workers=1)
    cpu = time.process_time() - c0
    if ds.attrs["scheme"] != run.scheme or not np.all(ds.dt.values == run.dt):
        raise RuntimeError(f"{run.label}: the solver changed the scheme or adapted dt")
    out = {"x": ds.x.values, "y": ds.y.values, "cpu": np.float64(cpu)}
    np.savez(cache / f"{run.label}-T{int(round(t_end))}.npz", **out)
    return out


def captures(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per member the capture time (L/U0; NaN if not captured): the end of the last excursion
    farther than ``2 W`` from the mean of the last ``CAPTURE_TAIL`` samples, if those span at
    most ``CAPTURE_SPAN`` W."""
    out = np.full(x.shape[0], np.nan)
    for i in range(x.shape[0]):
        xt, yt = x[i, -CAPTURE_TAIL:], y[i, -CAPTURE_TAIL:]
        if max(np.ptp(xt), np.ptp(yt)) > CAPTURE_SPAN * W:
            continue
        far = np.nonzero(np.hypot(x[i] - xt.mean(), y[i] - yt.mean()) > 2.0 * W)[0]
        out[i] = float(far[-1] + 1) if far.size else 0.0
    return out


def rate(tc: np.ndarray, t_end: float) -> tuple[int, float]:
    """``(captures, free member-time)`` of the members not trapped from their start."""
    free = ~(tc < START_TRAPPED)
    k = int(np.sum(np.isfinite(tc[free])))
    exposure = float(np.sum(np.where(np.isfinite(tc[free]), tc[free], t_end)))
    return k, exposure


def poisson_ci(k: int, exposure: float) -> tuple[float, float]:
    """Exact 95 % interval of a Poisson rate with ``k`` events in ``exposure``."""
    lo = 0.0 if k == 0 else stats.chi2.ppf(0.025, 2 * k) / 2.0 / exposure
    return lo, stats.chi2.ppf(0.975, 2 * k + 2) / 2.0 / exposure


def rate_pvalue(k1: int, e1: float, k2: int, e2: float) -> float:
    """Two-sided p of equal Poisson rates: ``k1 ~ Binomial(k1 + k2, e1 / (e1 + e2))``."""
    if k1 + k2 == 0:
        return 1.0
    return float(stats.binomtest(k1, k1 + k2, e1 / (e1 + e2)).pvalue)


def homogeneity_pvalue(counts: list[int], exposures: list[float]) -> float:
    """p of one Poisson rate for all runs: Pearson's chi-square of the counts against
    ``K e_i / E`` (``K, E`` the totals), ``len(counts) - 1`` degrees of freedom."""
    k, e = np.asarray(counts, float), np.asarray(exposures, float)
    expected = k.sum() * e / e.sum()
    return float(stats.chi2.sf(np.sum((k - expected) ** 2 / expected), k.size - 1))


def orbit(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Mean distance (units W) of the last ``CAPTURE_TAIL`` CoM samples from their mean, and
    their mean distance from the nearest vortex centre (units W)."""
    xt, yt = x[-CAPTURE_TAIL:], y[-CAPTURE_TAIL:]
    r = float(np.hypot(xt - xt.mean(), yt - yt.mean()).mean()) / W
    cx = (np.floor(xt.mean() / W) + 0.5) * W
    cy = (np.floor(yt.mean() / W) + 0.5) * W
    return r, float(np.hypot(xt.mean() - cx, yt.mean() - cy)) / W


def together(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> np.ndarray:
    """Per member the first time (L/U0) two runs' CoMs are more than ``APART`` W apart."""
    d = np.hypot(a["x"] - b["x"], a["y"] - b["y"]) / W
    n = min(a["x"].shape[1], b["x"].shape[1])
    out = np.full(d.shape[0], float(n - 1))
    for i in range(d.shape[0]):
        hit = np.nonzero(d[i, :n] > APART)[0]
        if hit.size:
            out[i] = float(hit[0])
    return out


#: Short runs against a reference: BDF3 at this dt (L/U0), to these times.
REF_DT = 0.003125
SHORT_TIMES = (5.0, 20.0)


#: The paper-size stores of this point (directory under ``--stores``) and what they ran.
STORES = {
    "fig5a_store_bdf2": "BDF2, C library sines, dt 1e-2",
    "fig5a_store": "BDF2, vector sines, dt 1e-2 (the default)",
    "fig5a_store_auto": "auto: BDF3, vector sines, dt 2.5e-2",
}
#: This point's index in the gamma-major grid of ``PAPER_SIZES`` (gamma 0.8, eta 10).
POINT = "point0038"


def store_rows(stores: Path) -> list[str]:
    """Table rows of the trapped count (of :data:`N_IC`, ``classify`` at T = 2e4) in each
    finished store of :data:`STORES` under ``stores``."""
    rows = []
    for name, what in STORES.items():
        point = stores / name / POINT
        if not any((point / "chunks").glob("*.nc")):
            continue
        st = open_ensemble(point).state.values
        rows.append(f"| {what} | `{name}` | {int(np.sum(st == 'trapped'))} |")
    return rows


def short_errors(runs: list[Run]) -> dict[Run, list[float]]:
    """Per run the median and largest CoM distance (units W) over the members from the
    reference run (BDF3 at :data:`REF_DT`) at each of :data:`SHORT_TIMES`, from the start."""
    t_end = max(SHORT_TIMES)
    ic = initial_states()

    def tracks(scheme: str, trig: str, dt: float) -> tuple[np.ndarray, np.ndarray]:
        fil = Flexible(ETA, n=N_POINTS, dt=dt, adapt=True, scheme=scheme, trig=trig)
        ds = simulate(CellularFlow(GAMMA), fil, ic, t_end, 1.0, workers=1)
        return ds.x.values, ds.y.values

    xr_, yr_ = tracks("bdf3", "vector", REF_DT)
    out = {}
    for run in runs:
        x, y = tracks(run.scheme, run.trig, run.dt)
        row = []
        for t in SHORT_TIMES:
            e = np.hypot(x[:, int(t)] - xr_[:, int(t)], y[:, int(t)] - yr_[:, int(t)]) / W
            row += [float(np.median(e)), float(np.max(e))]
        out[run] = row
    return out


_LETTER = {"trapped": "T", "brownian": "B", "levy": "L", "ballistic": "X"}


def section(
    results: dict[Run, dict[str, np.ndarray]],
    t_end: float,
    long: dict[Run, dict[str, np.ndarray]],
    short: dict[Run, list[float]],
    stores: list[str],
) -> str:
    """The markdown of the study from the runs to ``t_end``, those to the paper's T = 2e4
    (``long``), the short runs' errors (:func:`short_errors`) and the stores' rows
    (:func:`store_rows`)."""
    tcs = {run: captures(d["x"], d["y"]) for run, d in results.items()}
    ref = Run("bdf2", "vector", 0.01)
    rows, members, orbits = [], [], []
    for run, d in results.items():
        st = classify((d["x"], d["y"]), W=W, dt=1.0).state.values
        tc = tcs[run]
        k, e = rate(tc, t_end)
        lo, hi = poisson_ci(k, e)
        p = f"{rate_pvalue(k, e, *rate(tcs[ref], t_end)):.2g}" if ref in tcs else ""
        rows.append(
            f"| {run.scheme} | {run.trig} | {run.dt:g} | {int(np.sum(st == 'trapped'))} | "
            f"{int(np.sum(tc < START_TRAPPED))} | {k} | {e:.3g} | "
            f"{1e5 * k / e:.2f} [{1e5 * lo:.2f}, {1e5 * hi:.2f}] | {p} | {float(d['cpu']):.0f} |"
        )
        members.append(f"| {run.label} | `{''.join(_LETTER[s] for s in st)}` |")
        start_members = np.nonzero(tc < START_TRAPPED)[0]
        if start_members.size:
            r = [orbit(d["x"][i], d["y"][i]) for i in start_members]
            orbits.append(
                f"| {run.label} | {', '.join(str(i) for i in start_members)} | "
                f"{np.mean([q[0] for q in r]):.5f} | {np.max([q[1] for q in r]):.1e} |"
            )
    k_e = [rate(tcs[run], t_end) for run in results]
    lam = sum(q[0] for q in k_e) / sum(q[1] for q in k_e)
    start = float(np.mean([np.sum(tc < START_TRAPPED) for tc in tcs.values()]))
    pt = 1.0 - np.exp(-lam * PAPER_T / 2.0)
    pooled = (
        f"\n\nAll {len(k_e)} runs against one common rate: p = "
        f"{homogeneity_pvalue([q[0] for q in k_e], [q[1] for q in k_e]):.2g} (Pearson "
        "chi-square); their pooled rate "
        f"{1e5 * lam:.2f} x 1e-5 per L/U0. At that rate, with the mean {start:.1f} members "
        f"trapped from the start, a run to the paper's T = {PAPER_T:g} traps (captured before "
        f"T/2, the classifier's window) {start + (N_IC - start) * pt:.1f} +- "
        f"{np.sqrt((N_IC - start) * pt * (1 - pt)):.1f} members (binomial)."
    )
    longer = ""
    for run, d in long.items():
        st = classify((d["x"], d["y"]), W=W, dt=1.0).state.values
        k, e = rate(captures(d["x"], d["y"]), PAPER_T)
        longer += (
            f" {run.label} continued to the paper's T = {PAPER_T:g}: "
            f"{int(np.sum(st == 'trapped'))} of {N_IC} trapped, {k} captures in {e:.3g} "
            f"free member-time, rate {1e5 * k / e:.2f} x 1e-5 per L/U0."
        )
    pairs = []
    keys = list(results)
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            if a in PRODUCTION or b in PRODUCTION:
                tt = together(results[a], results[b])
                pairs.append(
                    f"| {a.label} | {b.label} | {np.median(tt):.0f} | {np.min(tt):.0f} | "
                    f"{int(np.sum(tt >= t_end))} |"
                )
    head = (
        f"Machine: {cpu_model()}, 2 cores shared with other jobs; one thread "
        f"(`NUMBA_NUM_THREADS=1 python -m benchmarks.flexible_schemes`, Python "
        f"{platform.python_version()}). gamma = {GAMMA}, eta = {ETA:g}, n = {N_POINTS}, the "
        f"{N_IC} starts of the phase diagram (`RandomIC({N_IC}, seed={SEED})`), T = {t_end:g}, "
        "samples every L/U0, dt fixed (no run adapted it).\n\n"
        "Trapped: `chaosfil.classify` with the phase diagram's rules at T. From the start: "
        f"captured before t = {START_TRAPPED:g}. Rate: captures of the other members per "
        f"free member-time, x 1e-5 per L/U0, Poisson 95 % interval; p: equal rate as "
        "bdf2-vector-0.01 (conditional binomial test). CPU: process seconds for the 32 "
        "members.\n\n"
        "| scheme | trig | dt | trapped at T | from the start | captures | free member-time "
        "| rate [95 %] | p vs BDF2 1e-2 | CPU s |\n|---|---|---|---|---|---|---|---|---|---|\n"
    )
    return (
        head
        + "\n".join(rows)
        + pooled
        + longer
        + "\n\nThe paper-size runs of this point (32 members, T = 2e4), trapped members:\n\n"
        "| run | store | trapped |\n|---|---|---|\n"
        + "\n".join(stores)
        + "\n\nState per member at T (members 0 to 31; T trapped, B Brownian, L Lévy, X "
        "ballistic):\n\n| run | members 0-31 |\n|---|---|\n"
        + "\n".join(members)
        + "\n\nThe orbit of the members trapped from the start (mean radius of the CoM's "
        "circle, units W; largest distance of its centre from a vortex centre, units W):\n\n"
        "| run | members | radius | centre offset |\n|---|---|---|---|\n"
        + "\n".join(orbits)
        + f"\n\nHow long two runs of one member stay within {APART} W (L/U0; median and "
        "smallest over the members; members together up to T):\n\n"
        "| run | other run | median | smallest | together to T |\n|---|---|---|---|---|\n"
        + "\n".join(pairs)
        + "\n\nFrom the start, CoM distance (units W) from the reference (BDF3 at "
        f"dt = {REF_DT:g}), median and largest over the members:\n\n| run | "
        + " | ".join(f"t = {t:g}, median | t = {t:g}, largest" for t in SHORT_TIMES)
        + " |\n|---|"
        + "---|" * (2 * len(SHORT_TIMES))
        + "\n"
        + "\n".join(
            f"| {run.label} | " + " | ".join(f"{v:.1e}" for v in row) + " |"
            for run, row in short.items()
        )
        + "\n"
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=6000.0)
    ap.add_argument("--runs", default="", help="comma-separated labels to compute (default all)")
    ap.add_argument(
        "--cache", type=Path, default=Path(tempfile.gettempdir()) / "chaosfil_flexible_schemes"
    )
    ap.add_argument(
        "--stores", type=Path, default=DOCS / "reproduction", help="the paper-size stores"
    )
    ap.add_argument("--no-write", action="store_true", help="compute only, do not write the page")
    args = ap.parse_args(argv)
    args.cache.mkdir(parents=True, exist_ok=True)
    want = [r for r in RUNS if not args.runs or r.label in args.runs.split(",")]
    for run in want:
        d = compute(run, args.t_end, args.cache)
        print(f"{run.label}: {float(d['cpu']):.0f} s CPU", flush=True)
    if args.no_write:
        return
    have = {
        r: compute(r, args.t_end, args.cache) for r in RUNS if cached(r, args.t_end, args.cache)
    }
    long = {r: compute(r, PAPER_T, args.cache) for r in RUNS if cached(r, PAPER_T, args.cache)}
    short = short_errors(list(have))
    rows = store_rows(args.stores)
    write_section("flexible-schemes", section(have, args.t_end, long, short, rows), PAGE)


if __name__ == "__main__":
    main()
