"""The cost of Table S2's three-exponent ensembles: today's code against the code before the
linear tangent form, in one process.

Table S2's spectra (``k = 3``, a QR every ``tau`` of 0.18-0.36, tol 1e-10) were the largest
part of the Lyapunov section of ``reproduce --full``. Three sides, alternating, the same ICs
and two worker threads each:

* *before*: ``lyapunov_spectrum`` of commit :data:`BEFORE` (heyoka's ``var_ode_sys``, the QR
  through copies of the deviations), imported beside today's package from git
  (:func:`benchmarks.baseline.baseline_package`);
* *variational*: today's ``tangent="qr"`` (``var_ode_sys``, the QR in place on the batch
  state);
* *linear*: today's default (the linear tangent system with the closed-form ``J``, the QR in
  place).

The exponents of the three are compared as ensemble means with their standard errors (the
trajectories separate under chaos, so member by member they differ). Writes the section
``table-s2`` of docs/accuracy.md.

Run: ``python -m benchmarks.table_s2 [--quick]``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
from typing import Any

import numpy as np

import chaosfil as cf
from benchmarks._report import cpu_model, interleave_runs, write_section
from benchmarks.baseline import baseline_package
from chaosfil.reproduce.lyapunov import PAPER_TABLE_S2, TOL_TABLE

#: The code before the linear tangent form for k > 1.
BEFORE = "516bac4"
GAMMA = 1.0


def _sides(n: int, t_end: float) -> dict[str, Any]:
    base = baseline_package(BEFORE, "chaosfil_s2before")
    base_lyap = importlib.import_module(f"{base.__name__}.chaos").lyapunov_spectrum
    tau = PAPER_TABLE_S2[GAMMA][1]
    # not compact: what lyapunov_spectrum picks for Table S2's 100 ICs x T = 2e4
    kw = {"tau": tau, "n_history": 1, "workers": 2, "compact_mode": False}

    def scene(pkg: Any) -> Any:
        return pkg.Scene(pkg.CellularFlow(GAMMA), ic=pkg.RandomIC(n, 0), t_end=t_end, tol=TOL_TABLE)

    now, before = scene(cf), scene(base)
    if not np.array_equal(now.initial_states(), before.initial_states()):
        raise RuntimeError("the two versions draw different initial states")
    return {
        "before": lambda: base_lyap(before, **kw),
        "variational": lambda: cf.lyapunov_spectrum(now, tangent="qr", **kw),
        "linear": lambda: cf.lyapunov_spectrum(now, **kw),
    }


def measure(n: int, t_end: float, rounds: int) -> str:
    """The interleaved timings and the exponents, as the markdown section."""
    sides = _sides(n, t_end)
    small = _sides(4, 5.0)
    for f in small.values():  # compile every form (heyoka JIT, numba) before timing
        f()
    load0 = os.getloadavg()[0]
    runs = interleave_runs(sides, rounds)
    load1 = os.getloadavg()[0]
    med = {k: (statistics.median(v["wall"]), statistics.median(v["cpu"])) for k, v in runs.items()}
    rows = []
    for k, v in runs.items():
        r = v["res"]
        lam = ", ".join(f"{m:.4f} ± {s:.4f}" for m, s in zip(r.mean, r.stderr, strict=True))
        wall, cpu = med[k]
        rows.append(
            f"| {k} | {wall:.2f} | {cpu:.2f} | {med['before'][1] / cpu:.2f} | "
            f"{int((r.status == 'ok').sum())}/{r.status.size} | {lam} |"
        )
    tau = PAPER_TABLE_S2[GAMMA][1]
    return "\n".join(
        [
            "## Table S2's ensembles: the linear tangent form (benchmarks/table_s2.py)",
            "",
            f"{os.cpu_count()} cores, {cpu_model()}; load average {load0:.2f} at the start "
            f"and {load1:.2f} at the end. {n} ICs (RandomIC seed 0) x T = {t_end:g}, "
            f"gamma = {GAMMA:g}, k = 3, tau = {tau:g} (the paper's), tol {TOL_TABLE:g}, two "
            "worker threads each, heyoka's non-compact mode (as the full Table S2 runs); the "
            f"three sides alternate, {rounds} rounds, medians. "
            f"*before*: commit {BEFORE} (heyoka's variational system, the QR through copies); "
            '*variational*: today\'s `tangent="qr"` (the same system, the QR in place on the '
            "batch state); *linear*: today's default (the closed-form tangent map, the QR in "
            "place). Speed-up: *before*'s CPU time over the side's.",
            "",
            "| side | wall s | CPU s | speed-up (CPU) | members ok | lambda_1, lambda_2, "
            "lambda_3 (mean ± s.e., U0/L) |",
            "|---|---:|---:|---:|---|---|",
            *rows,
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, docs untouched")
    a = ap.parse_args()
    md = measure(8, 50.0, 2) if a.quick else measure(32, 300.0, 5)
    print(md)
    if not a.quick:
        write_section("table-s2", md)


if __name__ == "__main__":
    main()
