"""Chaos-indicator maps: cost per grid point and what the tolerance changes.

Run from the repository root: ``python -m benchmarks.orbits`` (``--quick`` for fewer repeats).
Writes the ``indicator-map`` section of ``docs/chaos_indicators.md``.

The map is MEGNO (and FLI, from the same integrations) at gamma = 0.7 on a grid of the section
plane ``theta = pi/4`` over the unit cell, ``T = 100``. Timings: medians of repeats with the
tolerances interleaved (each repeat runs every tolerance once, in turn), two threads. The
tolerance study compares each map with one at ``tol = 1e-12``: the share of grid points whose
regular/chaotic verdict (``<Y> < 3``) changes, and the median relative change of the FLI.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import DOCS, cpu_model, write_section  # noqa: E402
from chaosfil.chaos import indicator_map  # noqa: E402
from chaosfil.flows import CellularFlow  # noqa: E402

FLOW = CellularFlow(0.7)
T_END = 100.0
TOLS = (1e-6, 1e-8, 1e-10)
REFERENCE_TOL = 1e-12


def _grid(n: int) -> np.ndarray:
    W = FLOW.W
    edges = np.linspace(-W, W, n + 1)
    return 0.5 * (edges[1:] + edges[:-1])


def _machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"{os.cpu_count()} cores, {cpu_model()}, Python {platform.python_version()}, "
        f"load {load:.1f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    n, repeats = (16, 2) if args.quick else (32, 3)
    xs = _grid(n)
    for tol in (*TOLS, REFERENCE_TOL):  # compile every integrator before timing
        indicator_map(FLOW, {"x": xs[:2], "y": xs[:2]}, t_end=1.0, kind="megno", tol=tol)
    times: dict[float, list[float]] = {t: [] for t in TOLS}
    maps: dict[float, np.ndarray] = {}
    for _ in range(repeats):
        for tol in TOLS:
            t0 = time.perf_counter()
            m = indicator_map(FLOW, {"x": xs, "y": xs}, t_end=T_END, kind="megno", tol=tol)
            times[tol].append(time.perf_counter() - t0)
            maps[tol] = m["megno"].values
    ref_m = indicator_map(FLOW, {"x": xs, "y": xs}, t_end=T_END, kind="megno", tol=REFERENCE_TOL)[
        "megno"
    ].values
    ref_f = indicator_map(FLOW, {"x": xs, "y": xs}, t_end=T_END, kind="fli", tol=REFERENCE_TOL)[
        "fli"
    ].values
    rows = []
    for tol in TOLS:
        f = indicator_map(FLOW, {"x": xs, "y": xs}, t_end=T_END, kind="fli", tol=tol)["fli"].values
        flips = float(np.mean((maps[tol] < 3.0) != (ref_m < 3.0)))
        dfli = float(np.median(np.abs(f - ref_f) / np.maximum(np.abs(ref_f), 1e-12)))
        per_point = 1e3 * float(np.median(times[tol])) / xs.size**2
        rows.append(
            f"| {tol:g} | {per_point:.2f} | {per_point / T_END * 1e3:.1f} | "
            f"{100 * flips:.1f} % | {dfli:.2e} |"
        )
    md = "\n".join(
        [
            "### What an indicator map costs (measured)",
            "",
            f"MEGNO on a {n} x {n} grid of the section plane at gamma = 0.7, T = {T_END:g}, both "
            f"threads; medians of {repeats} repeats with the tolerances interleaved. Verdict flips "
            f"and FLI changes are against tol = {REFERENCE_TOL:g}. Machine: {_machine()}.",
            "",
            "| tol | ms per grid point | µs per point and time unit | regular/chaotic verdict "
            "flips | median relative FLI change |",
            "|---|---|---|---|---|",
            *rows,
            "",
            "Run: `python -m benchmarks.orbits`.",
        ]
    )
    write_section("indicator-map", md, page=DOCS / "chaos_indicators.md")
    print(md)


if __name__ == "__main__":
    main()
