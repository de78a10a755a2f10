"""Beyond the paper: the running periodic orbits behind the ballistic spike of Fig. 2b's inset.

At gamma = 1.09 most random starts settle on a filament running along an axis (a periodic
orbit closing up to a lattice shift). This section follows the two running orbits found there
(:func:`chaosfil.orbits.periodic_orbit`) through gamma (:func:`chaosfil.orbits.continue_orbit`),
reads off the interval of gamma on which one of them attracts (both non-trivial Floquet
multipliers inside the unit circle), and compares it with the interval where the MSD exponent
of random starts is close to 2, measured here at the same gammas.

Units: lengths in L, time in L/U0, ``W = 1/gamma``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from chaosfil.flows import CellularFlow
from chaosfil.orbits import continue_orbit, periodic_orbit
from chaosfil.plots import figure, save
from chaosfil.reproduce.criteria import Estimate, Threshold, wilson
from chaosfil.reproduce.report import Progress, Row, Section, mode_of
from chaosfil.runner import run
from chaosfil.scene import RandomIC, Scene
from chaosfil.transport import msd_exponent

__all__ = [
    "SIZES",
    "START_GAMMA",
    "GUESSES",
    "WINDOW",
    "OrbitSizes",
    "branches",
    "covers",
    "attracting_interval",
    "nu_scan",
    "plot",
    "rows",
    "make",
]

#: Where the orbits are found, and section points of the two running orbits there (6 digits,
#: read off settled trajectories; Newton refines them).
START_GAMMA = 1.09
GUESSES = {
    "along x, lattice (2, 0)": (0.890851, 0.147301, math.pi / 4),
    "along y, lattice (0, 4)": (-0.773995, 0.893429, math.pi / 4),
}
#: The paper's ballistic window (Fig. 2b inset): nu ≈ 2 at gamma ≈ 1.08-1.09.
WINDOW = (1.08, 1.09)
#: nu above this counts as ballistic (the paper's "nu ≈ 2").
BALLISTIC_NU = 1.8


@dataclass(frozen=True)
class OrbitSizes:
    """Run sizes of the section: the gamma grid and the MSD ensembles."""

    gamma_lo: float
    gamma_hi: float
    step: float
    n: int
    t_end: float


#: Run sizes per mode, in one place.
SIZES = {
    "quick": OrbitSizes(1.07, 1.10, 0.005, 16, 2000.0),
    "full": OrbitSizes(1.06, 1.12, 0.001, 64, 10000.0),
}


def _grid(s: OrbitSizes) -> tuple[np.ndarray, np.ndarray]:
    down = np.round(np.arange(START_GAMMA - s.step, s.gamma_lo - 1e-9, -s.step), 6)
    up = np.round(np.arange(START_GAMMA + s.step, s.gamma_hi + 1e-9, s.step), 6)
    return down, up


def branches(sizes: OrbitSizes) -> dict[str, xr.Dataset]:
    """Each running orbit continued over the gamma grid (one Dataset per orbit, on gamma)."""
    flow = CellularFlow(START_GAMMA)
    down, up = _grid(sizes)
    out = {}
    for name, guess in GUESSES.items():
        orbit = periodic_orbit(flow, guess)
        out[name] = continue_orbit(orbit, "gamma", np.concatenate([down[::-1], [START_GAMMA], up]))
    return out


def covers(br: dict[str, xr.Dataset]) -> dict[str, np.ndarray]:
    """Per branch, the gammas where it is another branch's orbit traversed ``k >= 2`` times
    (period ``k`` times the other's to 1e-6; its multipliers are then the other's to the
    ``k``-th power): a branch that has merged into a multiple cover of a shorter orbit."""
    out = {}
    for name, ds in br.items():
        mask = np.zeros(ds.sizes["gamma"], dtype=bool)
        for other, od in br.items():
            if other == name:
                continue
            ratio = ds.period.values / od.period.values
            k = np.round(ratio)
            mask |= (k >= 2) & (np.abs(ratio - k) < 1e-6 * k)
        out[name] = mask
    return out


def attracting_interval(ds: xr.Dataset) -> tuple[float, float, float] | None:
    """``(lo, hi, half_width)``: the run of gammas around the start where the orbit attracts,
    its ends placed halfway to the first non-attracting neighbour (half a grid step is the
    uncertainty), or None if it attracts nowhere."""
    g, ok = ds.gamma.values, ds.stable.values.astype(bool)
    i0 = int(np.argmin(np.abs(g - START_GAMMA)))
    if not ok[i0]:
        return None
    lo, hi = i0, i0
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < g.size - 1 and ok[hi + 1]:
        hi += 1
    half = float(np.median(np.diff(g))) / 2
    return (
        float(g[lo] - half if lo > 0 else g[lo]),
        float(g[hi] + half if hi < g.size - 1 else g[hi]),
        half,
    )


def nu_scan(gammas: np.ndarray, sizes: OrbitSizes, seed: int = 0) -> xr.Dataset:
    """MSD exponent ``nu`` with its 95 % bootstrap interval at each gamma (random starts)."""
    nus, lo, hi = [], [], []
    for g in gammas:
        sc = Scene(
            CellularFlow(float(g)),
            ic=RandomIC(sizes.n, seed=seed),
            t_end=sizes.t_end,
            dt_sample=1.0,
            tol=1e-8,
        )
        e = msd_exponent(run(sc))
        nus.append(e.nu)
        lo.append(e.ci[0])
        hi.append(e.ci[1])
    return xr.Dataset(
        {"nu": ("gamma", nus), "nu_lo": ("gamma", lo), "nu_hi": ("gamma", hi)},
        coords={"gamma": gammas},
    )


def plot(br: dict[str, xr.Dataset], nu: xr.Dataset) -> object:
    """Non-trivial multipliers against gamma for each orbit (where a branch has become a
    multiple cover of another, dropped), and nu(gamma) beside them."""
    fig, axes = figure(ncols=2, size=(5.0, 3.8))
    a, b = axes[0]
    cov = covers(br)
    for (name, ds), c in zip(br.items(), ("C0", "C3"), strict=False):
        own = ds.where(~xr.DataArray(cov[name], dims="gamma"))
        for k in range(ds.sizes["multiplier"]):
            a.semilogy(
                own.gamma,
                own.multiplier_abs.isel(multiplier=k),
                "o-",
                ms=3,
                color=c,
                label=name if k == 0 else None,
            )
        st = ds.gamma.values[ds.stable.values.astype(bool) & ~cov[name]]
        if st.size:
            a.axvspan(st.min(), st.max(), color=c, alpha=0.12)
    a.axhline(1.0, color="k", lw=0.8)
    a.set(xlabel="γ", ylabel="|Floquet multiplier|", title="running orbits (shaded: attracting)")
    a.legend(fontsize=7)
    b.errorbar(nu.gamma, nu.nu, yerr=[nu.nu - nu.nu_lo, nu.nu_hi - nu.nu], fmt="o-", ms=3)
    b.axhline(2.0, color="k", lw=0.8, ls=":")
    b.axvspan(*WINDOW, color="0.8", alpha=0.5, label="paper: ν ≈ 2")
    b.set(xlabel="γ", ylabel="ν", title="MSD exponent of random starts")
    b.legend(fontsize=7)
    return fig


def rows(
    intervals: dict[str, tuple[float, float, float] | None], ballistic: np.ndarray
) -> list[Row]:
    """Per running orbit: do the ends of its attracting interval enclose the paper's window,
    and are the gammas measured ballistic here inside it."""
    paper = f"ν ≈ 2 at γ ≈ {WINDOW[0]:g}–{WINDOW[1]:g} (Fig. 2b inset)"
    out = []
    for name, iv in intervals.items():
        nan = Estimate(math.nan)
        lo = nan if iv is None else Estimate(iv[0], iv[0] - iv[2], iv[0] + iv[2], fmt=".4f")
        hi = nan if iv is None else Estimate(iv[1], iv[1] - iv[2], iv[1] + iv[2], fmt=".4f")
        note = "attracts nowhere on the grid" if iv is None else ""
        out.append(
            Row(
                f"orbit {name}: lower end of its attracting interval (γ)",
                paper,
                lo,
                Threshold(WINDOW[0], above=False, fmt=".3f"),
                note,
            )
        )
        out.append(
            Row(
                f"orbit {name}: upper end of its attracting interval (γ)",
                paper,
                hi,
                Threshold(WINDOW[1], above=True, fmt=".3f"),
                note,
            )
        )
        inside = 0 if iv is None else sum(iv[0] <= g <= iv[1] for g in ballistic)
        frac = wilson(int(inside), int(ballistic.size))
        out.append(
            Row(
                f"orbit {name}: share of the ballistic γ (ν > {BALLISTIC_NU:g} here) "
                f"inside its attracting interval",
                paper,
                frac,
                Threshold(0.5, above=True, min_n=3),
                f"{inside} of {ballistic.size}: γ = "
                + (", ".join(f"{g:g}" for g in ballistic) or "none"),
            )
        )
    return out


def make(out: Path, quick: bool) -> Section:
    """The continuation figure and the attracting intervals against the ballistic window."""
    sizes = SIZES[mode_of(quick)]
    progress = Progress("orbits", 2)
    br = branches(sizes)
    progress.step("continuation of the running orbits")
    gammas = next(iter(br.values())).gamma.values
    nu = nu_scan(gammas, sizes)
    progress.step("MSD exponents")
    name = save(plot(br, nu), Path(out) / "orbits_running.png")
    cov = covers(br)
    intervals = {
        k: attracting_interval(ds.assign(stable=ds.stable & ~cov[k])) for k, ds in br.items()
    }
    ballistic = gammas[nu.nu.values > BALLISTIC_NU]
    text = (
        f"Orbits found at γ = {START_GAMMA} by Newton shooting from the section points "
        f"of settled trajectories, continued in steps of {sizes.step:g} over "
        f"[{sizes.gamma_lo:g}, {sizes.gamma_hi:g}]; an orbit attracts where both "
        f"non-trivial Floquet multipliers lie inside the unit circle, and the ends of its "
        f"interval are placed halfway to the first non-attracting neighbour (± half a "
        f"step). ν from {sizes.n} random starts × T = {sizes.t_end:g} per γ."
    )
    merged = [
        f"the orbit {k} is another branch's orbit traversed several times at γ = "
        f"{', '.join(f'{g:g}' for g in gammas[m])} (not counted as its own attracting "
        f"range)"
        for k, m in cov.items()
        if m.any()
    ]
    if merged:
        text += " Beyond its own range, " + "; ".join(merged) + "."
    located = [
        f"orbit {k}: "
        + ", ".join(
            f"{kind.replace('_', ' ')} at γ = {v:.6f}"
            for kind, v in zip(ds.event_kind.values, ds.event_value.values, strict=True)
        )
        for k, ds in br.items()
        if ds.sizes["event"]
    ]
    if located:
        text += " Bifurcations located on the way (to 1e-6 in γ): " + "; ".join(located) + "."
    return Section(
        title="Beyond the paper: running periodic orbits and the ballistic window",
        figures=[name],
        rows=rows(intervals, ballistic),
        text=text,
    )
