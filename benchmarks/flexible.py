"""Flexible-filament solver: cost per step, parallel throughput, accuracy vs dt and n.

Run from the repository root: ``python -m benchmarks.flexible`` (add ``--quick`` for fewer
repeats). Writes the ``flexible`` section of ``docs/accuracy.md`` and
``docs/flexible_accuracy.png``.

Units: lengths in L, time in L/U0. Timings are medians over repeats of whole runs
(``simulate`` with one member, thousands of steps), so Python overhead is < 2 %.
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

from benchmarks._report import DOCS, write_section  # noqa: E402
from chaosfil.flexible import Flexible, simulate  # noqa: E402
from chaosfil.flows import CellularFlow  # noqa: E402

FLOW = CellularFlow(1.0)
IC = [[0.1, 0.2, np.pi / 6]]


def us_per_step(n: int, repeats: int, t_end: float = 10.0,
                dt: float = 1e-3) -> tuple[float, float, float]:
    """Median wall, median CPU and minimum CPU microseconds per step of one filament
    (eta = 10, gamma = 1).

    A single member runs in the calling thread, so ``time.thread_time`` is the kernel's own
    CPU time, which other jobs on the machine inflate far less than the wall time.
    """
    fil = Flexible(10.0, n=n, dt=dt)
    simulate(FLOW, fil, IC, 0.01, 0.01)  # compile
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        ds = simulate(FLOW, fil, IC, t_end, t_end / 10, workers=1)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    steps = int(ds.steps[0])
    return (float(np.median(wall)) / steps * 1e6, float(np.median(cpu)) / steps * 1e6,
            float(np.min(cpu)) / steps * 1e6)


def throughput(members: int, workers: int, repeats: int, n: int = 101) -> tuple[float, float]:
    """Median member-steps per wall second, and process CPU / wall (cores kept busy)."""
    rng = np.random.default_rng(1)
    ic = np.column_stack([rng.uniform(-1, 1, (members, 2)), rng.uniform(0, np.pi, members)])
    fil = Flexible(10.0, n=n, dt=1e-3)
    times, busy = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        ds = simulate(FLOW, fil, ic, 2.0, 0.5, workers=workers)
        times.append(time.perf_counter() - t0)
        busy.append((time.process_time() - c0) / times[-1])
    return float(ds.steps.sum()) / float(np.median(times)), float(np.median(busy))


def _state(n: int, dt: float) -> np.ndarray:
    """(x_c, y_c, theta) at t = 1 of the convergence problem (straight start, eta = 30)."""
    ds = simulate(FLOW, Flexible(30.0, n=n, dt=dt), IC, 1.0, 0.5)
    return np.array([float(ds.x[0, -1]), float(ds.y[0, -1]), float(ds.theta[0, -1])])


def accuracy_table() -> tuple[list[tuple[int, float, float]], dict[tuple[int, float], float]]:
    """Errors at t = 1 vs a reference (n = 801, dt = 1.25e-4, Richardson in n with 401)."""
    ref = (4 * _state(801, 1.25e-4) - _state(401, 1.25e-4)) / 3
    grid: dict[tuple[int, float], float] = {}
    rows = []
    for n in (51, 101, 201):
        for dt in (1e-2, 5e-3, 2e-3, 1e-3):
            err = float(np.abs(_state(n, dt) - ref).max())
            grid[(n, dt)] = err
            rows.append((n, dt, err))
    return rows, grid


def _plot(grid: dict[tuple[int, float], float], path: Path) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for n in sorted({k[0] for k in grid}):
        dts = sorted(k[1] for k in grid if k[0] == n)
        ax.loglog(dts, [grid[(n, d)] for d in dts], "o-", label=f"n = {n}")
    d = np.array([1e-3, 1e-2])
    ax.loglog(d, grid[(201, 1e-2)] * (d / 1e-2) ** 2, "k--", lw=0.8, label="slope 2")
    ax.set_xlabel("dt  [L/U0]")
    ax.set_ylabel("max error of (x_c, y_c, theta) at t = 1")
    ax.set_title("flexible filament, gamma = 1, eta = 30")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args(argv)
    reps = 3 if args.quick else 7
    load0 = os.getloadavg()[0]
    step = {n: us_per_step(n, reps) for n in (51, 101, 201)}
    members = 64
    thr1 = throughput(members, 1, max(2, reps // 2))
    thr2 = throughput(members, 2, max(2, reps // 2))
    rows, grid = accuracy_table()
    load1 = os.getloadavg()[0]
    png = DOCS / "flexible_accuracy.png"
    plotted = _plot(grid, png)
    lines = [
        "## Flexible filament (`chaosfil.flexible`)",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
        f"load average {load0:.1f} -> {load1:.1f} during the run (other jobs share the "
        "cores, so timings are upper bounds). Medians of "
        f"{reps} repeats; `python -m benchmarks.flexible`.",
        "",
        "Cost of one time step, one filament, one thread (gamma = 1, eta = 10, dt = 1e-3):",
        "",
        "| n | us / step, thread CPU, median | thread CPU, min | wall, median |",
        "|---|---|---|---|",
        *[f"| {n} | {c:.1f} | {cm:.1f} | {w:.1f} |" for n, (w, c, cm) in step.items()],
        "",
        f"Ensemble of {members} filaments (n = 101), thread pool over a `nogil` numba kernel:",
        "",
        "| workers | member-steps / s (wall) | us / member-step (wall) | CPU / wall |",
        "|---|---|---|---|",
        f"| 1 | {thr1[0]:.3g} | {1e6 / thr1[0]:.1f} | {thr1[1]:.2f} |",
        f"| 2 | {thr2[0]:.3g} | {1e6 / thr2[0]:.1f} | {thr2[1]:.2f} |",
        "",
        f"Wall-clock speed-up with 2 workers: {thr2[0] / thr1[0]:.2f}x (CPU / wall near 2 means "
        "both cores were kept busy; under outside load the wall speed-up understates it).",
        "",
        "Accuracy vs dt and n: max error of (x_c, y_c, theta) at t = 1 (gamma = 1, eta = 30, "
        "straight start at (0.1, 0.2, pi/6)); reference n = 801 and 401 Richardson-extrapolated "
        "in ds at dt = 1.25e-4. Error is second order in both; at the paper's ds = 1e-2 "
        "(n = 101) the ds error dominates for dt <= 5e-3.",
        "",
        "| n | dt | error |",
        "|---|---|---|",
        *[f"| {n} | {dt:g} | {e:.2e} |" for n, dt, e in rows],
    ]
    if plotted:
        lines += ["", f"![accuracy vs dt and n]({png.name})"]
    md = "\n".join(lines)
    write_section("flexible", md)
    print(md)
    return md


if __name__ == "__main__":
    main()
