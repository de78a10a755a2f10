"""Flexible filaments: the supplement's Videos 1-5, Fig. S2a (buckling) and Fig. S7 (sorting).

* **Videos 1-5** — the five named states of Fig. 5a (trapped, ballistic along x, ballistic along
  a diagonal, Lévy walk, Brownian walk), run by
  :func:`chaosfil.reproduce.video_cases.run_video_cases`;
  CoM tracks, a strip of filament shapes of one member, the ensemble MSD exponent
  (:func:`chaosfil.transport.msd_exponent`, 95 % bootstrap interval over tracks, explicit window)
  and the per-track state from :func:`chaosfil.classify`.
* **Fig. S2a** — a short, very flexible filament (``gamma = 0.3``, ``eta = 1000``) that buckles
  when it approaches the stagnation points and so crosses from vortex to vortex: shapes at
  several times over the streamlines, numbered in time order, and the CoM path.
* **Fig. S7** — dynamical sorting in the ballistic state: ``(gamma, eta) = (1, 10), (1.1, 10),
  (1, 100), (1.1, 100)`` from random straight starts in ``[-W/2, W/2]^2``; CoM scatter at three
  times and the fraction of displacement directions near the diagonals vs near the axes.

This module only chooses sizes, runs, plots and compares; the physics is
:mod:`chaosfil.flexible`, the statistics :mod:`chaosfil.transport` and
:mod:`chaosfil.classification`.
Units: lengths in ``L`` internally, plotted in units of the vortex side ``W = 1/gamma``; time in
``L/U0``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from chaosfil.classification import classify
from chaosfil.flexible import Flexible, simulate
from chaosfil.flows import CellularFlow
from chaosfil.plots import cell_grid, figure, save, streamlines, trajectory
from chaosfil.reproduce.criteria import Estimate, Ranking, Threshold, wilson
from chaosfil.reproduce.report import Progress, Row, Section, mode_of
from chaosfil.reproduce.video_cases import VIDEO_CASES, VideoCase, run_video_cases
from chaosfil.transport import MSDExponent, msd_exponent

__all__ = [
    "Sizes",
    "QUICK",
    "FULL",
    "SIZES",
    "S2A",
    "S7_CASES",
    "VideoResult",
    "run_videos",
    "plot_videos",
    "video_rows",
    "s2a_scan_starts",
    "run_s2a",
    "buckling_events",
    "plot_s2a",
    "s2a_rows",
    "s7_rows",
    "run_s7",
    "direction_fractions",
    "plot_s7",
    "make",
]


@dataclass(frozen=True)
class Sizes:
    """Run sizes of one mode (times in ``L/U0``).

    Attributes
    ----------
    n
        Grid points per filament (``ds = 1/(n-1)``; the paper's ``ds = 1e-2`` is ``n = 101``).
    video_t_end, video_members, video_dt_sample
        Track length, filaments per video case and sampling interval.
    video_window
        MSD fit window ``(tau_min, tau_max)`` of the video cases (time units).
    shape_span
        Length of the strip of shapes drawn per video case, at the end of the rerun of member 0
        with ``keep_shapes`` (which runs to ``min(video_t_end, shape_t_end)``).
    shape_t_end
        End of that rerun.
    s2a_t_end
        Duration of the Fig. S2a scan and run.
    s2a_scan
        Number of random starts scanned for Fig. S2a (:func:`run_s2a`).
    s7_members, s7_t_end, s7_times
        Filaments per ``(gamma, eta)`` of Fig. S7, duration, and the three snapshot times.
    seed
        Generator seed of the random initial conditions.
    scheme
        The solver's time stepping for every run of the section (``Flexible.scheme``; the
        ``"auto"`` scheme, about 4x cheaper than the paper's BDF2 at matched accuracy,
        docs/flexible.md).
    """

    n: int
    video_t_end: float
    video_members: int
    video_dt_sample: float
    video_window: tuple[float, float]
    shape_span: float
    shape_t_end: float
    s2a_t_end: float
    s7_members: int
    s7_t_end: float
    s7_times: tuple[float, float, float]
    s2a_scan: int = 32
    seed: int = 0
    scheme: str = "auto"


#: Quick mode: shorter runs of fewer members on a coarser grid.
QUICK = Sizes(
    n=51,
    video_t_end=600.0,
    video_members=4,
    video_dt_sample=0.5,
    video_window=(5.0, 60.0),
    shape_span=12.0,
    shape_t_end=300.0,
    s2a_t_end=80.0,
    s7_members=16,
    s7_t_end=400.0,
    s7_times=(0.1, 100.0, 400.0),
)
#: Full mode: the paper's grid (ds = 1e-2), track length (2e4, Fig. 5a) and Fig. S7 times.
#: The number of filaments of Fig. S7 is not stated; 200 per (gamma, eta) are used.
FULL = Sizes(
    n=101,
    video_t_end=2e4,
    video_members=16,
    video_dt_sample=0.5,
    video_window=(10.0, 2000.0),
    shape_span=12.0,
    shape_t_end=300.0,
    s2a_t_end=80.0,
    s7_members=200,
    s7_t_end=1000.0,
    s7_times=(0.1, 100.0, 1000.0),
)

#: Run sizes per mode, used by :func:`make` (the report header lists them).
SIZES: dict[str, Sizes] = {"quick": QUICK, "full": FULL}

#: Fig. S2a: gamma, eta, and the band of the scan: straight starts with CoM uniform in
#: ``x in [0, W]``, ``|y| <= band W`` (next to the separatrix y = 0) and angle uniform in
#: ``[0, pi)``. :func:`run_s2a` runs ``Sizes.s2a_scan`` of them to ``Sizes.s2a_t_end`` and
#: draws the one with the most vortex changes (ties: the first drawn).
S2A: dict[str, Any] = {"gamma": 0.3, "eta": 1000.0, "band": 0.06}

#: Fig. S7: (gamma, eta, colour of the paper's figure).
S7_CASES: tuple[tuple[float, float, str], ...] = (
    (1.0, 10.0, "tab:blue"),
    (1.1, 10.0, "gold"),
    (1.0, 100.0, "tab:red"),
    (1.1, 100.0, "tab:green"),
)

#: Displacements shorter than this (units W) have no meaningful direction in Fig. S7.
S7_MIN_DISPLACEMENT = 2.0


def _quiet_simulate(*args: Any, **kw: Any) -> xr.Dataset:
    """:func:`chaosfil.flexible.simulate` with its dt-adaptation warnings silenced.

    Adaptation is reported through the ``status`` variable, which the rows summarise.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return simulate(*args, **kw)


def _status_note(ds: xr.Dataset) -> str:
    """``"k adapted dt"`` / ``"k failed"`` summary of the members' ``status``."""
    st = ds.status.values
    parts = [f"{np.count_nonzero(st == 1)} adapted dt"] if np.any(st == 1) else []
    if np.any(st >= 2):
        parts.append(f"{np.count_nonzero(st >= 2)} stopped: {ds.message.values[st >= 2][0]}")
    return "; ".join(parts)


class _Clock:
    """CPU (all threads) and wall time of consecutive parts, in seconds."""

    def __init__(self) -> None:
        self.laps: list[tuple[str, float, float]] = []
        self._c, self._w = time.process_time(), time.perf_counter()

    def lap(self, name: str) -> None:
        c, w = time.process_time(), time.perf_counter()
        self.laps.append((name, c - self._c, w - self._w))
        self._c, self._w = c, w

    def __str__(self) -> str:
        parts = [f"{n} {c:.1f}/{w:.1f} s" for n, c, w in self.laps]
        tc, tw = sum(c for _, c, _ in self.laps), sum(w for _, _, w in self.laps)
        return ", ".join(parts) + f"; total {tc:.1f}/{tw:.1f} s"


# --------------------------------------------------------------------------------- Videos 1-5


@dataclass
class VideoResult:
    """One video case: its tracks, the shape strip of member 0 and the statistics.

    Attributes
    ----------
    case
        The :class:`chaosfil.reproduce.video_cases.VideoCase`.
    tracks
        :func:`run_video_cases` output (CoM in ``L``, time in ``L/U0``).
    shapes
        Rerun of member 0 with ``keep_shapes`` up to ``Sizes.shape_t_end`` (same start, same
        solver: identical to the track over that time).
    nu
        Ensemble MSD exponent over the window of the sizes.
    states
        :func:`chaosfil.classify` output (per member).
    """

    case: VideoCase
    tracks: xr.Dataset
    shapes: xr.Dataset
    nu: MSDExponent
    states: xr.Dataset

    @property
    def state_counts(self) -> Counter[str]:
        """How many members ``classify`` put in each state."""
        return Counter(str(s) for s in self.states.state.values)


def run_videos(
    sizes: Sizes, cases: Sequence[VideoCase] = VIDEO_CASES, progress: Progress | None = None
) -> list[VideoResult]:
    """Run the video cases at ``sizes`` and fit / classify their tracks.

    Parameters
    ----------
    sizes
        Run sizes (``video_*``, ``shape_t_end``, ``n``, ``seed``).
    cases
        Which cases (default all five of :data:`chaosfil.reproduce.video_cases.VIDEO_CASES`).
    progress
        One step per case run, if given.

    Returns
    -------
    list of VideoResult
        In the order of ``cases``.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # trapped filaments adapt dt
        res = run_video_cases(
            t_end=sizes.video_t_end,
            members=sizes.video_members,
            n=sizes.n,
            dt_sample=sizes.video_dt_sample,
            seed=sizes.seed,
            scheme=sizes.scheme,
            cases=tuple(cases),
            progress=None if progress is None else progress.step,
        )
    out = []
    for case in cases:
        ds = res[case.name]
        # the straight start of member 0 is its first sample: CoM and end-to-end angle
        ic = [[float(ds.x[0, 0]), float(ds.y[0, 0]), float(ds.theta[0, 0])]]
        t_shape = min(sizes.video_t_end, sizes.shape_t_end)
        shapes = _quiet_simulate(
            CellularFlow(case.gamma),
            Flexible(case.eta, n=sizes.n, scheme=sizes.scheme),
            ic,
            t_shape,
            sizes.video_dt_sample,
            keep_shapes=True,
        )
        nu = msd_exponent(ds, window=sizes.video_window)
        states = classify(ds, gamma=case.gamma, window=sizes.video_window)
        out.append(VideoResult(case, ds, shapes, nu, states))
    return out


def plot_videos(results: Sequence[VideoResult], sizes: Sizes, path: Path) -> str:
    """Row 1: CoM tracks of every member; row 2: shapes of member 0 over the streamlines.

    Returns the file name written.
    """
    fig, axes = figure(ncols=len(results), nrows=2, size=(3.2, 3.2))
    for k, r in enumerate(results):
        c, W = r.case, 1.0 / r.case.gamma
        ax = axes[0, k]
        x, y = r.tracks.x.values / W, r.tracks.y.values / W
        cx, cy = 0.5 * (np.nanmax(x) + np.nanmin(x)), 0.5 * (np.nanmax(y) + np.nanmin(y))
        half = max(np.nanmax(x) - np.nanmin(x), np.nanmax(y) - np.nanmin(y), 2.0) * 0.55
        xl, yl = (cx - half, cx + half), (cy - half, cy + half)
        trajectory(
            r.tracks,
            flow=CellularFlow(c.gamma),
            units="W",
            grid=half < 30,
            xlim=xl,
            ylim=yl,
            ax=ax,
        )
        counts = ", ".join(f"{v} {s}" for s, v in r.state_counts.most_common())
        ax.set_title(f"Video {c.video}: {c.state}\n$\\gamma$={c.gamma:g}, $\\eta$={c.eta:g}")
        lo, hi = r.nu.ci
        ax.text(
            0.02,
            0.98,
            f"$\\nu$ = {r.nu.nu:.2f} [{lo:.2f}, {hi:.2f}]\n{counts}",
            transform=ax.transAxes,
            va="top",
            fontsize=7,
            bbox={"fc": "white", "ec": "none", "alpha": 0.8},
        )
        # shapes
        ax = axes[1, k]
        sh = r.shapes
        t = sh.time.values
        sel = np.flatnonzero(t >= t[-1] - sizes.shape_span)[
            :: max(1, int(round(1.0 / sizes.video_dt_sample)))
        ]
        sx, sy = sh.shape_x.values[0, sel] / W, sh.shape_y.values[0, sel] / W
        pad = 0.3
        xl = (np.nanmin(sx) - pad, np.nanmax(sx) + pad)
        yl = (np.nanmin(sy) - pad, np.nanmax(sy) + pad)
        half = 0.5 * max(xl[1] - xl[0], yl[1] - yl[0])
        xl = (0.5 * sum(xl) - half, 0.5 * sum(xl) + half)
        yl = (0.5 * sum(yl) - half, 0.5 * sum(yl) + half)
        streamlines(ax, CellularFlow(c.gamma), xl, yl, units="W", levels=4)
        cmap = _cmap()
        for j in range(sel.size):
            ax.plot(sx[j], sy[j], color=cmap(j / max(1, sel.size - 1)), lw=1.2)
        ax.plot(
            sh.x.values[0, sel] / W, sh.y.values[0, sel] / W, color="tab:green", lw=1.5, alpha=0.6
        )
        ax.set(
            xlim=xl,
            ylim=yl,
            aspect="equal",
            xlabel="$x/W$",
            ylabel="$y/W$",
            title=f"member 0 (blue), t = {t[sel[0]]:g}–{t[sel[-1]]:g}",
        )
    return save(fig, path)


def _cmap() -> Any:
    # matplotlib loads on the first figure, so `import chaosfil` stays light
    import matplotlib

    return matplotlib.colormaps["viridis"]


#: Video case -> the ``chaosfil.classify`` state the paper names, and its MSD exponent.
_VIDEO_STATE = {
    "trapped": ("trapped", "no long-range transport"),
    "ballistic_x": ("ballistic", "ν ≈ 2"),
    "ballistic_diagonal": ("ballistic", "ν ≈ 2"),
    "levy": ("levy", "1 < ν < 2"),
    "brownian": ("brownian", "ν ≈ 1"),
}
#: The paper's track length for the states of Fig. 5a.
PAPER_T = 2e4


def video_rows(results: Sequence[VideoResult], sizes: Sizes) -> list[Row]:
    """Per case: the fraction of tracks ``classify`` puts in the paper's state (95 % Wilson
    interval above 1/2 agrees); for the two ballistic cases, the direction of travel."""
    rows = []
    by = {r.case.name: r for r in results}
    overlap = ""
    if "levy" in by and "brownian" in by:
        a, b = by["levy"].nu.ci, by["brownian"].nu.ci
        if a[0] <= b[1] and b[0] <= a[1]:
            overlap = (
                f"the Lévy (γ {by['levy'].case.gamma:g}) and Brownian (γ "
                f"{by['brownian'].case.gamma:g}) cases are not separated: their ν "
                "intervals overlap"
                + (
                    f" (tracks of T = {sizes.video_t_end:g}; the paper's {PAPER_T:g})"
                    if sizes.video_t_end < PAPER_T
                    else ""
                )
            )
    for r in results:
        c = r.case
        state, paper_nu = _VIDEO_STATE[c.name]
        st = [str(v) for v in r.states.state.values]
        share = wilson(sum(v == state for v in st), len(st))
        counts = ", ".join(f"{v}/{len(st)} {k}" for k, v in r.state_counts.most_common())
        note = [
            f"{len(st)} tracks of T = {sizes.video_t_end:g}, n = {sizes.n}; MSD window "
            f"{sizes.video_window[0]:g}–{sizes.video_window[1]:g}"
        ]
        if overlap and c.name in ("levy", "brownian"):
            note.append(overlap)
        stn = _status_note(r.tracks)
        if stn:
            note.append(stn)
        rows.append(
            Row(
                f"Video {c.video} (γ {c.gamma:g}, η {c.eta:g}): fraction of tracks "
                f"classified {state}",
                f"{c.state} ({paper_nu})",
                share,
                Threshold(0.5),
                text=f"{share} ({counts}); ensemble ν = {r.nu.nu:.2f} "
                f"[{r.nu.ci[0]:.2f}, {r.nu.ci[1]:.2f}]",
                note="; ".join(note),
            )
        )
        if c.name.startswith("ballistic"):
            d = direction_fractions(r.tracks, c.gamma, float(r.tracks.time.values[-1]))
            diag = wilson(int(round(d["diagonal"] * d["moved"])) if d["moved"] else 0, d["moved"])
            along = c.name == "ballistic_diagonal"
            rows.append(
                Row(
                    f"Video {c.video}: fraction of displacements within π/8 of a diagonal",
                    "along a diagonal" if along else "along x (an axis)",
                    diag,
                    Threshold(0.5, above=along),
                    text=f"{diag} ({d['moved']} of {len(st)} tracks moved ≥ "
                    f"{S7_MIN_DISPLACEMENT:g} W)",
                    note="displacement from the start to the end of the track",
                )
            )
    return rows


# ---------------------------------------------------------------------------------- Fig. S2a


def s2a_scan_starts(sizes: Sizes) -> np.ndarray:
    """The ``(s2a_scan, 3)`` straight starts ``(x_c, y_c, theta_c)`` (L, rad) of the Fig. S2a
    scan (:data:`S2A`; ``numpy.random.default_rng(seed)``)."""
    W, m = 1.0 / S2A["gamma"], sizes.s2a_scan
    rng = np.random.default_rng(sizes.seed)
    return np.column_stack(
        [
            rng.uniform(0, W, m),
            rng.uniform(-S2A["band"] * W, S2A["band"] * W, m),
            rng.uniform(0, np.pi, m),
        ]
    )


def run_s2a(sizes: Sizes) -> xr.Dataset:
    """The Fig. S2a filament with shapes, sampled every 0.5 ``L/U0``, chosen by a scan.

    The :func:`s2a_scan_starts` are run to ``s2a_t_end``; the start with the most vortex
    changes (ties: the first) is run again with ``keep_shapes``. ``attrs``: ``scan_crossings``
    (vortex changes of every scanned start), ``chosen`` (its index) and ``ic``.
    """
    flow = CellularFlow(S2A["gamma"])
    fil = Flexible(S2A["eta"], n=sizes.n, scheme=sizes.scheme)
    ic = s2a_scan_starts(sizes)
    scan = _quiet_simulate(flow, fil, ic, sizes.s2a_t_end, 0.5)
    W = flow.W
    changes = np.array(
        [_crossings(scan.x.values[i] / W, scan.y.values[i] / W) for i in range(ic.shape[0])]
    )
    k = int(np.argmax(changes))
    ds = _quiet_simulate(flow, fil, ic[k : k + 1], sizes.s2a_t_end, 0.5, keep_shapes=True)
    ds.attrs.update(scan_crossings=changes, chosen=k, ic=ic[k])
    return ds


def buckling_events(
    ds: xr.Dataset, gamma: float = S2A["gamma"], threshold: float = 1.0
) -> dict[str, np.ndarray]:
    """Buckling events of member 0: local maxima of ``max_s |theta_s|`` above ``threshold``.

    Parameters
    ----------
    ds
        :func:`simulate` output with ``keep_shapes``.
    gamma
        ``L/W`` of the flow.
    threshold
        Curvature (units 1/L) a peak must exceed (a straight rod has 0; a half circle 2 pi).

    Returns
    -------
    dict
        ``curvature`` (time,) ``max_s |theta_s|``; ``index`` of the peaks; ``distance`` of
        the CoM from the nearest stagnation point ``(n W, m W)`` at each peak (units W);
        ``mean_distance`` over all samples (units W) for comparison (0.383 for positions
        uniform in a cell).
    """
    th = ds.shape_theta.values[0]
    ds_ = 1.0 / (th.shape[1] - 1)
    k = np.max(np.abs(np.diff(th, axis=1)), axis=1) / ds_
    peak = np.flatnonzero((k[1:-1] > k[:-2]) & (k[1:-1] >= k[2:]) & (k[1:-1] > threshold)) + 1
    W = 1.0 / gamma
    fx, fy = ds.x.values[0] / W, ds.y.values[0] / W
    dist = np.hypot(fx - np.round(fx), fy - np.round(fy))
    return {
        "curvature": k,
        "index": peak,
        "distance": dist[peak],
        "mean_distance": np.array(np.mean(dist)),
    }


def _crossings(x: np.ndarray, y: np.ndarray) -> int:
    """Number of vortex changes of a track given in units of W."""
    ok = np.isfinite(x) & np.isfinite(y)
    cx, cy = np.floor(x[ok]), np.floor(y[ok])
    return int(np.count_nonzero((np.diff(cx) != 0) | (np.diff(cy) != 0)))


def plot_s2a(ds: xr.Dataset, events: dict[str, np.ndarray], path: Path, n_shapes: int = 9) -> str:
    """Shapes at the strongest buckling events and between them, numbered in time order.

    Left: shapes over the streamlines with the CoM path (thick green, as in the paper). Right:
    ``max_s |theta_s|`` against time with the buckling peaks and the CoM distance from the nearest
    stagnation point. Returns the file name.
    """
    W = 1.0 / S2A["gamma"]
    flow = CellularFlow(S2A["gamma"])
    t = ds.time.values
    peaks = events["index"]
    strongest = peaks[np.argsort(events["curvature"][peaks])[::-1][: n_shapes // 2]]
    even = np.linspace(0, t.size - 1, n_shapes - strongest.size + 2).round().astype(int)[1:-1]
    sel = np.unique(np.concatenate([[0], strongest, even]))
    sel = sel[np.r_[True, np.diff(sel) > 4]]  # drop near-duplicates (< 2.5 L/U0 apart)
    fig, axes = figure(ncols=2, size=(4.6, 4.2))
    ax = axes[0, 0]
    x, y = ds.x.values[0] / W, ds.y.values[0] / W
    sx, sy = ds.shape_x.values[0] / W, ds.shape_y.values[0] / W
    pad = 0.25
    xl = (np.floor(np.nanmin(sx) - pad), np.ceil(np.nanmax(sx) + pad))
    yl = (np.floor(np.nanmin(sy) - pad), np.ceil(np.nanmax(sy) + pad))
    streamlines(ax, flow, xl, yl, units="W", levels=6)
    cell_grid(ax, 1.0, xl, yl)
    ax.plot(x, y, color="tab:green", lw=2.5, alpha=0.6, zorder=1)
    cmap = _cmap()
    for j, i in enumerate(sel):
        col = cmap(j / max(1, sel.size - 1))
        ax.plot(sx[i], sy[i], color=col, lw=1.6, zorder=2)
        ax.annotate(
            str(j + 1),
            (x[i], y[i]),
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=7,
            color="k",
            zorder=3,
        )
    ax.set(
        xlim=xl,
        ylim=yl,
        aspect="equal",
        xlabel="$x/W$",
        ylabel="$y/W$",
        title=(f"$\\gamma$ = {S2A['gamma']:g}, $\\eta$ = {S2A['eta']:g}: shapes 1–{sel.size}"),
    )
    ax.text(
        0.01,
        0.01,
        "t: " + ", ".join(f"{j + 1}:{t[i]:g}" for j, i in enumerate(sel)),
        transform=ax.transAxes,
        fontsize=6,
        bbox={"fc": "white", "ec": "none", "alpha": 0.8},
    )
    ax = axes[0, 1]
    ax.plot(t, events["curvature"], lw=0.8, color="k", label=r"max$_s|\theta_s|$ (1/L)")
    ax.plot(t[peaks], events["curvature"][peaks], "rv", ms=4, label="buckling peaks")
    dist = np.hypot(x - np.round(x), y - np.round(y))
    ax2 = ax.twinx()
    ax2.plot(t, dist, lw=0.6, color="tab:blue")
    ax2.set_ylabel("CoM distance to nearest stagnation point (W)", color="tab:blue")
    ax.set(xlabel="t (L/U0)", ylabel=r"max$_s|\theta_s|$ (1/L)", title="buckling vs position")
    ax.legend(fontsize=7, loc="upper right")
    return save(fig, path)


#: Mean distance (units W) of a point uniform in a vortex cell from its nearest corner (the
#: stagnation points): ``(sqrt(2) + asinh(1)) / 6``.
UNIFORM_DISTANCE = (math.sqrt(2) + math.asinh(1.0)) / 6


def _median_ci(v: np.ndarray, n_boot: int = 2000, seed: int = 0, fmt: str = ".2f") -> Estimate:
    """Median with a 95 % bootstrap percentile interval (``n`` values)."""
    v = np.asarray(v, float)
    if v.size < 2:
        return Estimate(float(np.median(v)) if v.size else float("nan"), n=v.size, fmt=fmt)
    rng = np.random.default_rng(seed)
    meds = np.median(rng.choice(v, size=(n_boot, v.size)), axis=1)
    lo, hi = np.percentile(meds, [2.5, 97.5])
    return Estimate(float(np.median(v)), float(lo), float(hi), v.size, fmt)


def s2a_rows(ds: xr.Dataset, events: dict[str, np.ndarray], sizes: Sizes) -> list[Row]:
    """Vortex crossings of the scanned starts and buckling near the stagnation points of the
    drawn run (Fig. S2a)."""
    W = 1.0 / S2A["gamma"]
    x, y = ds.x.values[0] / W, ds.y.values[0] / W
    scan = np.asarray(ds.attrs["scan_crossings"])
    cross = wilson(int(np.count_nonzero(scan > 0)), scan.size)
    mine = _crossings(x, y)
    note = [
        f"n = {sizes.n}, T = {sizes.s2a_t_end:g}; drawn: start {int(ds.attrs['chosen'])} "
        f"of the scan (the most vortex changes, {int(scan.max())}; {mine} in the rerun with "
        f"shapes, {len(set(zip(np.floor(x), np.floor(y), strict=True)))} vortices "
        "visited)"
    ]
    if mine != int(scan.max()):
        note.append("the rerun with shapes does not repeat the scanned track")
    stn = _status_note(ds)
    if stn:
        note.append(stn)
    pk = _median_ci(events["distance"])
    mean = float(events["mean_distance"])
    ours = {"at buckling peaks (median)": pk, "over the track (mean)": Estimate(mean)}
    return [
        Row(
            f"Fig. S2a (γ {S2A['gamma']:g}, η {S2A['eta']:g}): fraction of starts within "
            f"{S2A['band']:g} W of a separatrix that change vortex by t = {sizes.s2a_t_end:g}",
            "crosses vortices",
            cross,
            Threshold(0.0),
            text=f"{cross} ({int(np.count_nonzero(scan > 0))} of {scan.size}; vortex changes "
            f"per start: median {np.median(scan):.0f}, max {scan.max()})",
            note="; ".join(note),
        ),
        Row(
            "Fig. S2a: CoM distance from the nearest stagnation point (W)",
            "buckles when approaching stagnation points",
            ours,
            Ranking(("over the track (mean)", "at buckling peaks (median)")),
            text=f"{pk.n} peaks of max_s |θ_s| > 1/L: median {pk}; track mean {mean:.2f}",
            note=f"uniform positions in a cell average {UNIFORM_DISTANCE:.3f} W; largest "
            f"curvature {events['curvature'].max():.1f}/L; 95 % bootstrap interval of the "
            "median",
        ),
    ]


# ----------------------------------------------------------------------------------- Fig. S7


def run_s7(sizes: Sizes, progress: Progress | None = None) -> list[xr.Dataset]:
    """One ensemble per :data:`S7_CASES`: random straight starts in ``[-W/2, W/2]^2``.

    Orientations are uniform in ``[0, pi)``; ``numpy.random.default_rng(seed + k)`` for the
    k-th case. Sampled every 0.1 ``L/U0`` (the first snapshot is ``t = 0.1``).
    """
    out = []
    for k, (g, eta, _) in enumerate(S7_CASES):
        rng = np.random.default_rng(sizes.seed + k)
        W, m = 1.0 / g, sizes.s7_members
        ic = np.column_stack([rng.uniform(-W / 2, W / 2, (m, 2)), rng.uniform(0, np.pi, m)])
        ds = _quiet_simulate(
            CellularFlow(g), Flexible(eta, n=sizes.n, scheme=sizes.scheme), ic, sizes.s7_t_end, 0.1
        )
        ds.attrs.update(gamma=g, eta=eta)
        out.append(ds)
        if progress is not None:
            progress.step(f"Fig. S7 (γ {g:g}, η {eta:g}): {m} filaments × T = {sizes.s7_t_end:g}")
    return out


def direction_fractions(
    ds: xr.Dataset, gamma: float, t: float, min_displacement: float = S7_MIN_DISPLACEMENT
) -> dict[str, float]:
    """Directions of the CoM displacements from the start to time ``t``.

    Parameters
    ----------
    ds
        Ensemble (CoM in ``L``).
    gamma
        ``L/W`` of the flow (positions are converted to units of ``W``).
    t
        Time (``L/U0``).
    min_displacement
        Members displaced less than this (units W) are not counted (no direction).

    Returns
    -------
    dict
        ``moved`` (number counted), ``diagonal`` (fraction whose displacement angle lies within
        ``pi/8`` of a diagonal ``pi/4 + k pi/2``; the rest lie within ``pi/8`` of an axis),
        ``median`` displacement (units W) of all members.
    """
    W = 1.0 / gamma
    i = int(np.argmin(np.abs(ds.time.values - t)))
    dx = (ds.x.values[:, i] - ds.x.values[:, 0]) / W
    dy = (ds.y.values[:, i] - ds.y.values[:, 0]) / W
    r = np.hypot(dx, dy)
    ok = np.isfinite(r) & (r >= min_displacement)
    ang = np.mod(np.arctan2(dy[ok], dx[ok]), np.pi / 2)
    diag = np.abs(ang - np.pi / 4) < np.pi / 8
    return {
        "moved": int(ok.sum()),
        "diagonal": float(diag.mean()) if ok.any() else float("nan"),
        "median": float(np.nanmedian(r)),
    }


def plot_s7(runs: Sequence[xr.Dataset], sizes: Sizes, path: Path) -> str:
    """CoM scatter of the four ensembles at :attr:`Sizes.s7_times` (units W). File name."""
    fig, axes = figure(ncols=3, size=(3.6, 3.6))
    for ax, t in zip(axes[0], sizes.s7_times, strict=True):
        lim = 1.0
        for ds, (g, eta, col) in zip(runs, S7_CASES, strict=True):
            i = int(np.argmin(np.abs(ds.time.values - t)))
            x, y = ds.x.values[:, i] * g, ds.y.values[:, i] * g
            ax.plot(x, y, ".", color=col, ms=3, label=f"$\\gamma$={g:g}, $\\eta$={eta:g}")
            lim = max(lim, float(np.nanmax(np.abs(np.r_[x, y]))) * 1.08)
        for d in (1, -1):
            ax.plot([-lim, lim], [-d * lim, d * lim], color="0.85", lw=0.5, zorder=0)
        ax.axhline(0, color="0.85", lw=0.5, zorder=0)
        ax.axvline(0, color="0.85", lw=0.5, zorder=0)
        ax.set(
            xlim=(-lim, lim),
            ylim=(-lim, lim),
            aspect="equal",
            xlabel="$x_c/W$",
            ylabel="$y_c/W$",
            title=f"t = {t:g}",
        )
    axes[0, 0].legend(fontsize=7, loc="upper left")
    return save(fig, path)


def _displacements(ds: xr.Dataset, gamma: float, t: float) -> np.ndarray:
    i = int(np.argmin(np.abs(ds.time.values - t)))
    W = 1.0 / gamma
    r = np.hypot(ds.x.values[:, i] - ds.x.values[:, 0], ds.y.values[:, i] - ds.y.values[:, 0])
    r = r / W
    return r[np.isfinite(r)]


def s7_rows(runs: Sequence[xr.Dataset], sizes: Sizes) -> list[Row]:
    """Fig. S7: direction of transport per (γ, η) (diagonals for γ > 1, axes for γ <= 1), and
    larger η ahead (median displacement) at each γ."""
    t = sizes.s7_times[-1]
    rows = []
    med = {}
    for ds, (g, eta, _) in zip(runs, S7_CASES, strict=True):
        f = direction_fractions(ds, g, t)
        k = int(round(f["diagonal"] * f["moved"])) if f["moved"] else 0
        diag = wilson(k, f["moved"])
        long = g > 1
        med[(g, eta)] = _median_ci(_displacements(ds, g, t), fmt=".1f")
        note = [
            f"counted: filaments displaced ≥ {S7_MIN_DISPLACEMENT:g} W from the start "
            f"({f['moved']} of {ds.sizes['member']})"
        ]
        stn = _status_note(ds)
        if stn:
            note.append(stn)
        rows.append(
            Row(
                f"Fig. S7 (γ {g:g}, η {eta:g}): fraction of displacements within π/8 "
                f"of a diagonal at t = {t:g}",
                "along diagonals (γ > 1)" if long else "along ±x and ±y (γ ≤ 1)",
                diag,
                Threshold(0.5, above=long),
                note="; ".join(note),
            )
        )
    for g in sorted({c[0] for c in S7_CASES}):
        etas = sorted(e for gg, e, _ in S7_CASES if gg == g)
        if len(etas) < 2:
            continue
        ours = {f"η {e:g}": med[(g, e)] for e in reversed(etas)}
        rows.append(
            Row(
                f"Fig. S7 (γ {g:g}): median displacement at t = {t:g} (W)",
                "larger η occupies the dispersal fronts (shorter meandering time)",
                ours,
                Ranking(tuple(ours)),
                note=f"{sizes.s7_members} filaments each, n = {sizes.n}; 95 % bootstrap "
                "interval of the median",
            )
        )
    return rows


# ------------------------------------------------------------------------------------ report


def make(out: Path, quick: bool) -> Section:
    """Run Videos 1-5, Fig. S2a and Fig. S7 into ``out`` and return the report section.

    Parameters
    ----------
    out
        Output folder (PNG files are written there).
    quick
        ``SIZES["quick"]`` or ``SIZES["full"]`` (the paper's grid and lengths); their costs
        are in ``docs/flexible.md``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sizes = SIZES[mode_of(quick)]
    clock = _Clock()
    bar = Progress(f"flexible (n = {sizes.n})", len(VIDEO_CASES) + 1 + len(S7_CASES))
    videos = run_videos(sizes, progress=bar)
    figs = [plot_videos(videos, sizes, out / "flexible_videos.png")]
    rows = video_rows(videos, sizes)
    clock.lap("videos")
    s2a = run_s2a(sizes)
    ev = buckling_events(s2a)
    figs.append(plot_s2a(s2a, ev, out / "flexible_figS2a.png"))
    rows += s2a_rows(s2a, ev, sizes)
    clock.lap("Fig. S2a")
    bar.step(f"Fig. S2a: scan of {sizes.s2a_scan} starts, T = {sizes.s2a_t_end:g}")
    s7 = run_s7(sizes, progress=bar)
    figs.append(plot_s7(s7, sizes, out / "flexible_figS7.png"))
    rows += s7_rows(s7, sizes)
    clock.lap("Fig. S7")
    text = (
        "Flexible filaments (supplement Videos 1–5, Fig. S2a, Fig. S7; `chaosfil.flexible`). "
        f"Grid n = {sizes.n} (ds = {1 / (sizes.n - 1):.3g}; paper 0.01). Video cases: "
        f"{sizes.video_members} straight starts per case in the vortex [0, W]^2, T = "
        f"{sizes.video_t_end:g}; top row CoM tracks (units W, dots = starts), bottom row shapes "
        "of member 0 over the streamlines (dark to light = time, green = CoM). The MSD exponent "
        "is the ensemble fit over the stated window with a 95 % bootstrap interval over tracks; "
        "the state counts are `chaosfil.classify` per track over the same window. Fig. S2a: "
        f"{sizes.s2a_scan} straight starts with the CoM uniform in x ∈ [0, W], |y| ≤ "
        f"{S2A['band']:g} W (next to the separatrix y = 0) and the angle uniform are run to "
        f"t = {sizes.s2a_t_end:g}; the one with the most vortex changes is drawn: numbered "
        "shapes (time order) at the strongest buckling events and evenly between, over "
        "the streamlines; green = CoM path. Fig. S7: CoM positions of the four (gamma, eta) "
        f"ensembles ({sizes.s7_members} each) at t = "
        f"{', '.join(f'{t:g}' for t in sizes.s7_times)}; grey lines = axes and diagonals. "
        f"Timings (CPU / wall, CPU counts both worker threads; the first part includes "
        f"numba compilation unless the kernels are already in the disk cache): {clock}."
    )
    return Section(
        "Flexible filaments: Videos 1–5, Fig. S2a, Fig. S7", figs, rows, text, sizes=sizes
    )
