"""Continuation in a parameter against published and closed-form values: the Lorenz equations.

Run from the repository root: ``python -m benchmarks.validation_continuation`` (writes only
its sections of ``docs/validation.md``; ``benchmarks/validation.py`` calls :func:`main`'s
parts too). The tests recompute rows at reduced size (``tests/test_validation_continuation.py``).

* The AB orbit (Viswanath's period at rho = 28) continued in rho down towards the homoclinic
  explosion (Kaplan & Yorke 1979; Sparrow 1982: rho_hom = 13.926): its period grows without
  bound there; the fit ``T = a - b ln(rho - rho_h)`` to the rows nearest it gives the rho_h
  that the continuation implies.
* The unstable orbit around C+ from its subcritical Hopf: found at rho = 24 from the Hopf
  normal-form guess, continued up to rho_H = sigma (sigma + beta + 3) / (sigma - beta - 1)
  (470/19), where it shrinks onto C+ with the period ``2 pi / omega``, ``omega^2 = beta
  (sigma + rho_H)``, and its non-trivial multiplier reaches 1.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import DOCS, cpu_model, write_section  # noqa: E402
from chaosfil import ODE, continue_orbit, periodic_orbit  # noqa: E402

PAGE = DOCS / "validation.md"
SIGMA, BETA = 10.0, 8 / 3
LORENZ = ODE(
    {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"},
    params={"sigma": SIGMA, "rho": 28.0, "beta": BETA},
)
#: AB's point on z = 27 at rho = 28 (Viswanath 2003, as in ``benchmarks/validation.py``).
AB_START = (-13.763610682134, -19.578751942452, 27.0)
#: rho of the homoclinic explosion: Sparrow (1982), as printed; HomCont's value as copied in
#: code; and an independent check (bisection in rho on whether the x > 0 branch of the
#: origin's unstable manifold crosses x = 0), computed for this page, not published.
RHO_HOM_SPARROW = 13.926
RHO_HOM_HOMCONT = 13.92655741
RHO_HOM_MANIFOLD = 13.9265574075
#: AB's period by single shooting at rho (an independent computation, tol 1e-16, with a
#: phase condition about the previous solution; not published), for the rows with exact rho.
AB_SINGLE_SHOOTING = {
    27.0: 1.5995993810,
    26.0: 1.6443063205,
    25.0: 1.6934389694,
    24.0: 1.7478536920,
    22.0: 1.8774386924,
    20.0: 2.0483434122,
    18.0: 2.2950680796,
    16.0: 2.7292688815,
}
AB_RHOS = (
    *AB_SINGLE_SHOOTING,
    15.0,
    14.5,
    14.2,
    14.0,
    13.95,
    13.94,
    13.93,
    13.928,
    13.927,
    13.9267,
    13.9266,
)
#: The fit uses the rows this close to RHO_HOM_MANIFOLD.
FIT_WITHIN = 0.03
RHO_HOPF = SIGMA * (SIGMA + BETA + 3) / (SIGMA - BETA - 1)
HOPF_RHOS = (24.4, 24.6, 24.7, 24.73, 24.736, 24.7368)


def ab_branch(rhos: tuple[float, ...] = AB_RHOS, **options: Any) -> Any:
    """AB at rho = 28 (shooting on ``z = 27``) continued through ``rhos``: the Dataset."""
    ab = periodic_orbit(LORENZ, AB_START, surface="z - 27", tol=1e-15)
    return continue_orbit(ab, "rho", list(rhos), **options)


def ab_rows(ds: Any) -> list[dict[str, Any]]:
    """One row per rho of the branch."""
    rows = []
    for i, rho in enumerate(ds.rho.values):
        T = float(ds.period[i])
        ref = AB_SINGLE_SHOOTING.get(float(rho))
        rows.append(
            {
                "rho": float(rho),
                "distance": float(rho) - RHO_HOM_MANIFOLD,
                "status": str(ds.status.values[i]),
                "period": T,
                "multiplier": float(np.max(ds.multiplier_abs.values[i])),
                "single": ref,
                "rel": None if ref is None else T / ref - 1,
                "steps": int(ds.steps[i]),
            }
        )
    return rows


def _law(rho: np.ndarray, a: float, b: float, rho_h: float) -> np.ndarray:
    return a - b * np.log(rho - rho_h)


def fit_explosion(rho: Any, T: Any) -> dict[str, float]:
    """Least-squares fit of ``T = a - b ln(rho - rho_h)``: ``a``, ``b``, ``rho_h`` and the
    largest residual (time units)."""
    rho, T = np.asarray(rho, dtype=float), np.asarray(T, dtype=float)
    start = (float(T.max()), 0.7, float(rho.min()) - 1e-3)
    bounds = ([-np.inf, 0.0, -np.inf], [np.inf, np.inf, float(rho.min()) - 1e-12])
    p = least_squares(
        lambda q: _law(rho, *q) - T, start, bounds=bounds, xtol=1e-15, ftol=1e-15, gtol=1e-15
    ).x
    return {
        "a": float(p[0]),
        "b": float(p[1]),
        "rho_h": float(p[2]),
        "max_residual": float(np.max(np.abs(_law(rho, *p) - T))),
        "n": int(rho.size),
    }


def hopf_branch(rhos: tuple[float, ...] = HOPF_RHOS) -> Any:
    """The orbit around C+ at rho = 24, from C+ plus 2.6 along the real part of the
    eigenvector of the complex pair (the Hopf normal form's amplitude ~ sqrt(rho_H - rho)),
    with the pair's period as the guess, continued through ``rhos``."""
    rho = 24.0
    c = math.sqrt(BETA * (rho - 1))
    jac = np.array([[-SIGMA, SIGMA, 0.0], [1.0, -1.0, -c], [c, c, -BETA]])
    w, v = np.linalg.eig(jac)
    k = int(np.argmax(w.imag))
    re = np.real(v[:, k]) / np.linalg.norm(np.real(v[:, k]))
    guess = np.array([c, c, rho - 1]) + 2.6 * re
    orbit = periodic_orbit(
        LORENZ.with_params(rho=rho), guess, period=2 * math.pi / w[k].imag, tol=1e-14
    )
    return continue_orbit(orbit, "rho", list(rhos))


def hopf_rows(ds: Any) -> dict[str, Any]:
    """The rows and the Hopf point they imply: the root of the non-trivial multiplier's
    ``mu - 1`` (a line through the last two rows) and the period there (the same line)."""
    rho = ds.rho.values.astype(float)
    mu = np.max(ds.multiplier_abs.values, axis=1)
    T = ds.period.values
    root = float(rho[-2] + (1 - mu[-2]) * (rho[-1] - rho[-2]) / (mu[-1] - mu[-2]))
    t_at = float(T[-2] + (T[-1] - T[-2]) * (root - rho[-2]) / (rho[-1] - rho[-2]))
    T_hopf = 2 * math.pi / math.sqrt(BETA * (SIGMA + RHO_HOPF))
    return {
        "rows": [
            {"rho": float(r), "status": str(s), "period": float(t), "multiplier": float(m)}
            for r, s, t, m in zip(rho, ds.status.values, T, mu, strict=True)
        ],
        "rho_hopf": root,
        "period_hopf": t_at,
        "rho_closed": RHO_HOPF,
        "period_closed": T_hopf,
    }


def _ab_markdown(rows: list[dict[str, Any]], fit: dict[str, float], seconds: float) -> str:
    lines = [
        "## Lorenz AB orbit continued in rho towards the homoclinic explosion",
        "",
        "Published: the homoclinic explosion at rho = 13.926 (Sparrow 1982; Kaplan & Yorke "
        "1979), where the periodic orbits' periods grow without bound. Ours: "
        '`continue_orbit(ab, "rho", rhos)` from AB at rho = 28 (shooting on z = 27 from '
        "Viswanath's point), by multiple shooting over the orbit, the mesh refined as the "
        "expanding multiplier grows. "
        "The single-shooting column is an independent computation (tol 1e-16, 10 decimals "
        "kept), not a published value.",
        "",
        "| rho | rho - 13.9265574075 | T (ours) | single shooting | relative difference | "
        "expanding multiplier | steps |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        single = "" if r["single"] is None else f"{r['single']:.10f}"
        rel = "" if r["rel"] is None else f"{r['rel']:.1e}"
        lines.append(
            f"| {r['rho']:g} | {r['distance']:.4g} | {r['period']:.10f} | {single} | {rel} | "
            f"{r['multiplier']:.4g} | {r['steps']} |"
        )
    lines += [
        "",
        f"Fit of `T = a - b ln(rho - rho_h)` to the {fit['n']} rows within {FIT_WITHIN} of "
        f"rho_hom: a = {fit['a']:.6f}, b = {fit['b']:.6f}, largest residual "
        f"{fit['max_residual']:.1e} (b is close to 2/beta = {2 / BETA:.6f}, an observation "
        "here, not a derived value). The rho_h it implies:",
        "",
        "| rho_hom | value | ours (fit) | difference |",
        "|---|---|---|---|",
        f"| Sparrow 1982 (published, 3 decimals) | {RHO_HOM_SPARROW} | {fit['rho_h']:.10f} | "
        f"{fit['rho_h'] - RHO_HOM_SPARROW:.1e} |",
        f"| HomCont (as copied in code) | {RHO_HOM_HOMCONT} | {fit['rho_h']:.10f} | "
        f"{fit['rho_h'] - RHO_HOM_HOMCONT:.1e} |",
        f"| unstable manifold bisection (ours, not published) | {RHO_HOM_MANIFOLD} | "
        f"{fit['rho_h']:.10f} | {fit['rho_h'] - RHO_HOM_MANIFOLD:.1e} |",
        "",
        f"One continuation, {seconds:.0f} s on {cpu_model()}.",
    ]
    return "\n".join(lines)


def _hopf_markdown(h: dict[str, Any]) -> str:
    lines = [
        "## Lorenz: the orbit around C+ ends at the Hopf bifurcation",
        "",
        "Closed form: C+ loses stability in a subcritical Hopf bifurcation at "
        "rho_H = sigma (sigma + beta + 3) / (sigma - beta - 1) = 470/19 with the period "
        "2 pi / omega, omega^2 = beta (sigma + rho_H). Ours: the unstable orbit around C+ found "
        "at rho = 24 from the Hopf normal-form guess and continued up towards rho_H; its "
        "non-trivial multiplier falls to 1 and the orbit shrinks onto C+. The Hopf point is "
        "the root of `mu - 1` on the line through the last two rows.",
        "",
        "| rho | status | T | non-trivial multiplier |",
        "|---|---|---|---|",
    ]
    for r in h["rows"]:
        lines.append(
            f"| {r['rho']:g} | {r['status']} | {r['period']:.10f} | {r['multiplier']:.8f} |"
        )
    lines += [
        "",
        "| quantity | closed form | ours | difference |",
        "|---|---|---|---|",
        f"| rho_H | {h['rho_closed']:.10f} | {h['rho_hopf']:.10f} | "
        f"{h['rho_hopf'] - h['rho_closed']:.1e} |",
        f"| period at rho_H | {h['period_closed']:.10f} | {h['period_hopf']:.10f} | "
        f"{h['period_hopf'] - h['period_closed']:.1e} |",
    ]
    return "\n".join(lines)


def write() -> None:
    """Compute and write this module's two sections of ``docs/validation.md``."""
    t0 = time.perf_counter()
    ds = ab_branch()
    seconds = time.perf_counter() - t0
    rows = ab_rows(ds)
    near = [r for r in rows if r["status"] == "ok" and r["distance"] < FIT_WITHIN]
    fit = fit_explosion([r["rho"] for r in near], [r["period"] for r in near])
    write_section("lorenz-explosion", _ab_markdown(rows, fit, seconds), PAGE)
    write_section("lorenz-hopf", _hopf_markdown(hopf_rows(hopf_branch())), PAGE)


if __name__ == "__main__":
    write()
