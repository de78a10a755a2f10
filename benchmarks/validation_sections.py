"""Hénon–Heiles sections at E = 1/12, 1/8 and 1/6 against Hénon & Heiles (1964).

Run from the repository root: ``python -m benchmarks.validation_sections`` (``--quick``: fewer
starts, writes nothing). Writes the section ``sections`` of ``docs/validation.md`` and the
figure ``docs/henon_heiles_sections.png``; ``tests/test_validation_sections.py`` recomputes
the rows at reduced size.

The system ``H = (px^2 + py^2)/2 + (x^2 + y^2)/2 + x^2 y - y^3/3``, its section ``x = 0``
crossed with ``px > 0`` (``chaosfil.poincare_section``). What is checked:

* the energy on the section, ``max |H - E|`` over every crossing (an invariant: its error is
  the section's and the integrator's alone), and that every point lies inside the
  zero-velocity curve ``py^2/2 + y^2/2 - y^3/3 <= E``;
* the share of starts that are chaotic by Hénon and Heiles's own criterion (two starts
  ``1e-7`` apart, 25 iterates of the section map, chaotic when the sum of the squared
  distances exceeds ``1e-4``), the starts uniform over the allowed area of the ``(y, py)``
  plane: the share of the area that is not covered by invariant curves, which the paper's
  Fig. 7 plots against the energy (read off the figure, about +-0.03 in area) and its text
  states qualitatively.

M. Hénon and C. Heiles, "The applicability of the third integral of motion: some numerical
experiments", Astron. J. 69 (1964) 73-79, doi:10.1086/109234.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import DOCS, cpu_model, write_section  # noqa: E402
from chaosfil import ODE, poincare_section  # noqa: E402

PAGE = DOCS / "validation.md"
FIGURE = DOCS / "henon_heiles_sections.png"

HENON_HEILES = ODE({"x": "px", "y": "py", "px": "-x - 2*x*y", "py": "-y - x**2 + y**2"})
TOL = 1e-12
#: Hénon & Heiles's criterion: separation of the pair, iterates, threshold on sum d^2.
PAIR_SEPARATION, ITERATES, MU_CRITICAL = 1e-7, 25, 1e-4
#: Energy: (what the 1964 paper says, chaotic share read off its Fig. 7).
PUBLISHED = {
    1 / 12: ('"the curves ... fill completely the available area" (no ergodic orbit)', 0.0),
    1 / 8: ("curves cover about 0.7 of the area (Fig. 7)", 0.3),
    1 / 6: ("\"this 'ergodic' trajectory covers almost the whole area\"", 0.9),
}
#: Tolerance on the chaotic share: the read-off's +-0.03 and the sampling spread.
SHARE_TOL = 0.1


def energy(x, y, px, py):
    """The Hénon–Heiles Hamiltonian (dimensionless)."""
    return 0.5 * (px**2 + py**2) + 0.5 * (x**2 + y**2) + x**2 * y - y**3 / 3


def _starts(e: float, n: int, seed: int) -> np.ndarray:
    """``n`` states on ``x = 0`` with ``px > 0`` at energy ``e``, ``(y, py)`` uniform over the
    area inside the zero-velocity curve (rejection sampling)."""
    rng = np.random.default_rng(seed)
    out = np.empty((0, 2))
    while out.shape[0] < n:
        y = rng.uniform(-0.5, 1.0, 4 * n)
        py = rng.uniform(-0.6, 0.6, 4 * n)
        inside = (0.5 * py**2 + 0.5 * y**2 - y**3 / 3 < e) & (y < 1.0)
        out = np.concatenate([out, np.column_stack([y, py])[inside]])
    y, py = out[:n].T
    px = np.sqrt(2 * (e - energy(0.0, y, 0.0, py)))
    return np.column_stack([np.zeros(n), y, px, py])


def _partner(z: np.ndarray, e: float) -> np.ndarray:
    """The starts moved by :data:`PAIR_SEPARATION` in ``y``, ``px`` set back to energy ``e``."""
    w = z.copy()
    w[:, 1] += PAIR_SEPARATION
    w[:, 2] = np.sqrt(2 * (e - energy(0.0, w[:, 1], 0.0, w[:, 3])))
    return w


def section_row(e: float, n: int = 200, seed: int = 0) -> dict:
    """The row of energy ``e`` from ``n`` pairs of starts."""
    z = _starts(e, n, seed)
    both = np.concatenate([z, _partner(z, e)])
    t0 = time.perf_counter()
    ds = poincare_section(
        HENON_HEILES, both, 40.0 * ITERATES, surface="x", direction="positive",
        max_crossings=ITERATES, tol=TOL,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    ok = ds.member_status.values == "ok"
    counts = ds.member_crossings.values
    full = ok & (counts == ITERATES)
    pts = np.full((2 * n, ITERATES, 2), np.nan)
    for m in np.flatnonzero(full):
        sel = ds.member.values == m
        pts[m] = np.column_stack([ds.y.values[sel], ds.py.values[sel]])
    pair = full[:n] & full[n:]
    mu = np.sum((pts[:n] - pts[n:]) ** 2, axis=(1, 2))
    chaotic = mu[pair] > MU_CRITICAL
    h = energy(ds.x.values, ds.y.values, ds.px.values, ds.py.values)
    zv = 0.5 * ds.py.values**2 + 0.5 * ds.y.values**2 - ds.y.values**3 / 3
    statement, share = PUBLISHED.get(e, ("", float("nan")))
    ours = float(chaotic.mean()) if chaotic.size else float("nan")
    return {
        "energy": e,
        "statement": statement,
        "published_share": share,
        "share": ours,
        "pairs": int(pair.sum()),
        "starts": n,
        "crossings": int(ds.sizes["crossing"]),
        "max_energy_error": float(np.abs(h - e).max()),
        "outside": int(np.count_nonzero(zv > e + 1e-12)),
        "max_deviation": float(ds.attrs["section_max_deviation"]),
        "wall": wall,
        "ok": bool(abs(ours - share) <= SHARE_TOL),
    }


def figure_sections(energies=(1 / 12, 1 / 6), n: int = 40, crossings: int = 400) -> dict:
    """Section points ``(y, py)`` of ``n`` starts per energy (``crossings`` each)."""
    out = {}
    for e in energies:
        ds = poincare_section(
            HENON_HEILES, _starts(e, n, 1), 8.0 * crossings, surface="x",
            direction="positive", max_crossings=crossings, tol=TOL,
        )  # fmt: skip
        out[e] = (ds.y.values, ds.py.values)
    return out


def write_figure(points: dict, path: Path = FIGURE) -> None:
    # matplotlib loads only when the figure is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(points), figsize=(3.2 * len(points), 3.2), dpi=110)
    for ax, (e, (y, py)) in zip(np.atleast_1d(axes), points.items(), strict=True):
        ax.plot(y, py, ",", color="k", alpha=0.6)
        yy = np.linspace(-0.6, 1.0, 400)
        lim = 2 * (e - 0.5 * yy**2 + yy**3 / 3)
        ok = lim >= 0
        ax.plot(yy[ok], np.sqrt(lim[ok]), "C0", lw=0.8)
        ax.plot(yy[ok], -np.sqrt(lim[ok]), "C0", lw=0.8)
        ax.set_title(f"E = 1/{round(1 / e)}", fontsize=9)
        ax.set_xlabel("y", fontsize=8)
        ax.set_ylabel("py", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown(rows: list[dict], wall: float) -> str:
    table = [
        "| E | Hénon & Heiles (1964) | chaotic share, Fig. 7 read-off | ours (pairs) | "
        "difference | max abs(H − E) on the section | points outside the zero-velocity curve "
        f"| within ±{SHARE_TOL:g} |",
        "|---|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        table.append(
            f"| 1/{round(1 / r['energy'])} | {r['statement']} | {r['published_share']:.1f} | "
            f"{r['share']:.3f} ({r['pairs']}) | {r['share'] - r['published_share']:+.3f} | "
            f"{r['max_energy_error']:.1e} | {r['outside']} | {'yes' if r['ok'] else 'no'} |"
        )
    return "\n".join(
        [
            "## Hénon–Heiles sections",
            "",
            '`poincare_section(ODE(...), starts, surface="x", direction="positive", '
            f"max_crossings={ITERATES}, tol={TOL:g})` of H = (px² + py²)/2 + (x² + y²)/2 + "
            "x²y − y³/3. Starts uniform over the area inside the zero-velocity curve of the "
            "(y, py) plane on x = 0 (px > 0 from the energy), each with a partner "
            f"{PAIR_SEPARATION:g} away in y; a pair is chaotic by Hénon and Heiles's own "
            f"criterion, the sum of the squared distances of {ITERATES} iterates of the section "
            f"map above {MU_CRITICAL:g}. The share of chaotic pairs estimates the share of the "
            "area not covered by invariant curves, which the paper plots in its Fig. 7 "
            "(read off the figure to about ±0.03; the paper prints no number) and states in "
            'words in its text (p. 77: "up to a critical energy (about E = 0.11) the curves '
            'cover the whole area"). Not a published number at E = 1/8: a read-off only. '
            "The energy column is an invariant checked on every crossing. M. Hénon and C. "
            "Heiles, *Astron. J.* 69 (1964) 73-79, doi:10.1086/109234.",
            "",
            *table,
            "",
            "![Hénon–Heiles sections at E = 1/12 and 1/6](henon_heiles_sections.png)",
            "",
            f"Computed in {wall:.0f} s on {cpu_model()} "
            "(`python -m benchmarks.validation_sections`).",
        ]
    )


def rows(n: int = 200) -> list[dict]:
    return [section_row(e, n) for e in PUBLISHED]


def write(n: int = 300) -> str:
    """Compute the rows from ``n`` pairs per energy, draw the figure and write the section
    ``sections`` of ``docs/validation.md``; returns its markdown."""
    t0 = time.perf_counter()
    rs = rows(n)
    write_figure(figure_sections())
    md = markdown(rs, time.perf_counter() - t0)
    write_section("sections", md, PAGE)
    return md


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="40 starts per energy; writes nothing")
    args = ap.parse_args()
    if args.quick:
        t0 = time.perf_counter()
        print(markdown(rows(40), time.perf_counter() - t0))
    else:
        print(write())


if __name__ == "__main__":
    main()
