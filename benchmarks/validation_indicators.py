"""Hénon–Heiles against its known limits and published figure: MEGNO of test orbits and maps.

Run from the repository root: ``python -m benchmarks.validation_indicators`` (``--quick`` for
a coarser grid). Writes the sections ``henon-heiles-megno`` and ``henon-heiles-fractions`` of
``docs/validation.md`` and the figure ``docs/henon_heiles_megno.png``;
``tests/test_validation_indicators.py`` recomputes them at reduced size.

* MEGNO of ChaosTools' test orbits (stable periodic ``sp``, quasi-periodic ``qp``, chaotic
  ``ch``, state ``(x, y, px, py)``): ``<Y> -> 2`` on a torus, ``<Y> ~ lambda T / 2`` in chaos
  (Cincotta & Simó 2000, Astron. Astrophys. Suppl. Ser. 147, 205, doi:10.1051/aas:2000108);
* MEGNO maps of the section ``x = 0`` (``px >= 0`` from the energy) at ``E = 1/12, 1/8, 1/6``,
  and the chaotic share of the section's area against the values read off Fig. 7 of Hénon &
  Heiles (1964, Astron. J. 69, 73, doi:10.1086/109234).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import DOCS, cpu_model, write_section  # noqa: E402
from chaosfil import ODE, indicator_map  # noqa: E402

PAGE = DOCS / "validation.md"
FIGURE = DOCS / "henon_heiles_megno.png"

#: H = (px^2 + py^2)/2 + (x^2 + y^2)/2 + x^2 y - y^3/3 (Hénon & Heiles 1964).
HENON_HEILES = ODE({"x": "px", "y": "py", "px": "-x - 2*x*y", "py": "-y - x**2 + y**2"})

#: ChaosTools.jl's test orbits (``test/chaosdetection/gali.jl``), ``(x, y, px, py)``, and what
#: MEGNO must do on each. The 6-digit ``sp`` start lies on a torus next to the stable periodic
#: orbit (where ``<Y> -> 0``), so it heads to 2 as well.
TEST_ORBITS = {
    "sp": ((0.0, 0.295456, 0.407308431, 0.0), "torus"),
    "qp": ((0.0, 0.483, 0.27898039, 0.0), "torus"),
    "ch": ((0.0, -0.25, 0.42081, 0.0), "chaos"),
}
#: Torus verdict: ``|<Y>(T) - 2| <= 0.2`` at T = 5000 (``<Y> - 2`` decays like 1/T).
TORUS_TOL = 0.2
#: Chaos verdict: ``<Y>(T) / (lambda T / 2)`` within 25 %, ``lambda`` the FTLE of the same run.
CHAOS_TOL = 0.25

#: Chaotic share of the section's area read off Hénon & Heiles' Fig. 7 ("relative area covered
#: by the curves", one minus it), +-0.03 in the reading; no number is printed in the paper.
FIG7_READOFF = {1 / 12: 0.0, 1 / 8: 0.3, 1 / 6: 0.9}
#: Tolerance of the comparison: the reading's +-0.03 and the difference of criteria (theirs:
#: the separation of two points 1e-7 apart after 25 section iterates; ours: MEGNO at T).
READOFF_TOL = 0.1
#: A start counts as chaotic where ``<Y>(T) > 4`` (regular starts stay near 2 or below).
CHAOS_THRESHOLD = 4.0
#: Samples of ln |w| per time unit (the orbits oscillate with period ~ 2 pi).
SAMPLES_PER_UNIT = 10


def energy(z: Any) -> float:
    """The Hénon–Heiles energy of a state ``(x, y, px, py)``."""
    x, y, px, py = (float(v) for v in z)
    return 0.5 * (px**2 + py**2) + 0.5 * (x**2 + y**2) + x**2 * y - y**3 / 3


def megno_orbit_rows(t_end: float = 5000.0) -> list[dict[str, Any]]:
    """``<Y>(T)`` and the FTLE of each test orbit with its verdict."""
    rows = []
    for name, (z, kind) in TEST_ORBITS.items():
        ds = indicator_map(
            HENON_HEILES,
            {"y": [z[1]], "px": [z[2]]},
            fixed={"x": z[0], "py": z[3]},
            t_end=t_end,
            kind=("megno", "ftle"),
            n_times=int(SAMPLES_PER_UNIT * t_end) + 1,
        )
        megno, ftle = float(ds.megno[0, 0]), float(ds.ftle[0, 0])
        if kind == "torus":
            ok = abs(megno - 2.0) <= TORUS_TOL
        else:
            ok = abs(megno / (ftle * t_end / 2) - 1) <= CHAOS_TOL
        rows.append(
            {
                "name": name,
                "start": z,
                "energy": energy(z),
                "kind": kind,
                "megno": megno,
                "ftle": ftle,
                "t_end": t_end,
                "status": str(ds.status[0, 0].item()),
                "ok": bool(ok),
            }
        )
    return rows


def section_grid(E: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` interior points per axis of the box around the section ``x = 0`` at energy
    ``E``: ``y`` between the roots of ``y^2 - 2 y^3/3 = 2E``, ``|py| <= sqrt(2E)``."""
    r = np.roots([-2 / 3, 1.0, 0.0, -2 * E])
    real = np.sort(r[np.abs(r.imag) < 1e-6].real)
    ys = np.linspace(real[0], real[1], n + 2)[1:-1]
    pys = np.linspace(-math.sqrt(2 * E), math.sqrt(2 * E), n + 2)[1:-1]
    return ys, pys


def section_map(E: float, n: int, t_end: float) -> xr.Dataset:
    """MEGNO on the section ``x = 0`` at energy ``E``, ``px >= 0`` from the energy (starts
    outside the energy curve have status ``failed`` and NaN)."""
    ys, pys = section_grid(E, n)
    return indicator_map(
        HENON_HEILES,
        {"y": ys, "py": pys},
        fixed={"x": 0.0, "px": f"sqrt({2 * E!r} - py**2 - y**2 + 2*y**3/3)"},
        t_end=t_end,
        kind="megno",
        tol=1e-10,
        n_times=int(SAMPLES_PER_UNIT * t_end) + 1,
    )


def chaotic_fraction(ds: xr.Dataset, threshold: float = CHAOS_THRESHOLD) -> tuple[float, int]:
    """Share of the integrated starts (the section's area, on a uniform grid) with
    ``<Y> > threshold``, and their number."""
    ok = ds.status.values == "ok"
    return float(np.mean(ds.megno.values[ok] > threshold)), int(ok.sum())


#: A stricter threshold, reported beside the verdict to show how much the share depends on it.
STRICT_THRESHOLD = 10.0


def fraction_rows(n: int = 48, t_end: float = 500.0) -> tuple[list[dict[str, Any]], dict]:
    """The chaotic share at each energy of :data:`FIG7_READOFF` against the read-off, and the
    maps (by energy) for the figure."""
    rows, maps = [], {}
    for E, readoff in FIG7_READOFF.items():
        ds = section_map(E, n, t_end)
        frac, count = chaotic_fraction(ds)
        maps[E] = ds
        rows.append(
            {
                "E": E,
                "ours": frac,
                "strict": chaotic_fraction(ds, STRICT_THRESHOLD)[0],
                "readoff": readoff,
                "diff": frac - readoff,
                "ok": abs(frac - readoff) <= READOFF_TOL,
                "starts": count,
                "n": n,
                "t_end": t_end,
            }
        )
    return rows, maps


def plot_maps(maps: dict[float, xr.Dataset], path: Path = FIGURE) -> Path:
    """The MEGNO maps side by side (colour clipped at 8), written to ``path``."""
    # matplotlib only for the figure, so the rows and their tests do not import it
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(maps), figsize=(4.6 * len(maps), 3.8), squeeze=False, layout="constrained"
    )
    names = {1 / 12: "1/12", 1 / 8: "1/8", 1 / 6: "1/6"}
    for ax, (E, ds) in zip(axes[0], maps.items(), strict=True):
        im = ax.pcolormesh(
            ds.y.values, ds.py.values, np.clip(ds.megno.values, 0, 8), cmap="magma", vmin=0, vmax=8
        )
        ax.set(xlabel="y", ylabel="py", title=f"E = {names.get(E, f'{E:g}')}", aspect="equal")
    fig.colorbar(im, ax=axes[0].tolist(), label="<Y> (clipped at 8)", shrink=0.9)
    fig.suptitle("Hénon–Heiles, section x = 0 (px >= 0): MEGNO")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    py = platform.python_version()
    return f"{os.cpu_count()} cores, {cpu_model()}, Python {py}, load {load:.1f}"


def _orbits_markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "### Hénon–Heiles: MEGNO of the test orbits",
        "",
        "ChaosTools.jl's test orbits of `H = (px² + py²)/2 + (x² + y²)/2 + x²y - y³/3` "
        "(`test/chaosdetection/gali.jl`; state `(x, y, px, py)`). Expected (Cincotta & Simó "
        f"2000): `<Y>(T) -> 2` on a quasi-periodic torus (here `|<Y> - 2| <= {TORUS_TOL}`), "
        f"`<Y>(T) ~ lambda T / 2` in chaos (within {CHAOS_TOL:.0%}, `lambda` the FTLE of the "
        "same run), and `-> 0` only on an exactly stable periodic orbit: the 6-digit `sp` start "
        "lies on a nearby torus, so it heads to 2. `indicator_map(kind=('megno', 'ftle'))`, "
        f"tol 1e-12, {SAMPLES_PER_UNIT} samples per time unit.",
        "",
        "| orbit | start (x, y, px, py) | E | T | expected | <Y>(T) | FTLE | lambda T / 2 | "
        "verdict |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        expect = "-> 2" if r["kind"] == "torus" else "~ lambda T / 2"
        half = r["ftle"] * r["t_end"] / 2
        lines.append(
            f"| {r['name']} | {tuple(r['start'])} | {r['energy']:.7f} | {r['t_end']:g} | {expect} "
            f"| {r['megno']:.3f} | {r['ftle']:.4f} | {half:.1f} | "
            f"{'ok' if r['ok'] else 'OFF'} |"
        )
    return "\n".join(lines)


def _fractions_markdown(rows: list[dict[str, Any]], seconds: float) -> str:
    r0 = rows[0]
    lines = [
        "### Hénon–Heiles: chaotic share of the section x = 0",
        "",
        "**The published values are read off a figure**: Hénon & Heiles (1964) print no "
        "fraction; their Fig. 7 plots the relative area of the section covered by invariant "
        "curves against E, and the values below are one minus a reading of it (+-0.03 in the "
        "reading; the text says the curves fill the whole area at E = 1/12 and the ergodic "
        "orbit covers almost all of it at 1/6). Their criterion differs from ours (two points "
        "1e-7 apart, 25 section iterates); "
        f"the comparison holds to +-{READOFF_TOL}. Ours: MEGNO on a uniform {r0['n']} x "
        f"{r0['n']} grid of `(y, py)` at `x = 0`, `px >= 0` from the energy, starts inside the "
        f"energy curve only, T = {r0['t_end']:g}, chaotic where `<Y> > {CHAOS_THRESHOLD:g}`; "
        "the share of starts is the share of the section's area. The maps are in "
        f"[`{FIGURE.name}`]({FIGURE.name}).",
        "",
        "| E | read off Fig. 7 (chaotic share) | ours | difference | starts | within +-"
        f"{READOFF_TOL} | ours with `<Y> > {STRICT_THRESHOLD:g}` |",
        "|---|---|---|---|---|---|---|",
    ]
    names = {1 / 12: "1/12", 1 / 8: "1/8", 1 / 6: "1/6"}
    for r in rows:
        lines.append(
            f"| {names[r['E']]} | {r['readoff']:.1f} | {r['ours']:.3f} | {r['diff']:+.3f} | "
            f"{r['starts']} | {'yes' if r['ok'] else 'NO'} | {r['strict']:.3f} |"
        )
    off = [names[r["E"]] for r in rows if not r["ok"]]
    if off:
        lines += [
            "",
            f"Not matched at E = {', '.join(off)}: ours lies outside the tolerance of the "
            "reading. There the share depends on the criterion (last column): chaotic orbits "
            "that stick to the islands' borders have a small `<Y>` at this T, and a short "
            "criterion like Hénon & Heiles' 25 iterates can count them as curves. We report "
            "the difference and do not claim agreement there.",
        ]
    lines += ["", f"Computed in {seconds:.0f} s on {_machine()}."]
    return "\n".join(lines)


def write(quick: bool = False) -> None:
    """Compute the rows, write both sections of :data:`PAGE` and the figure."""
    write_section("henon-heiles-megno", _orbits_markdown(megno_orbit_rows()), PAGE)
    t0 = time.perf_counter()
    rows, maps = fraction_rows(n=24 if quick else 48)
    seconds = time.perf_counter() - t0
    plot_maps({E: maps[E] for E in (1 / 12, 1 / 8, 1 / 6)})
    write_section("henon-heiles-fractions", _fractions_markdown(rows, seconds), PAGE)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="a 24 x 24 grid instead of 48 x 48")
    args = ap.parse_args()
    write(args.quick)
    print(PAGE.read_text())


if __name__ == "__main__":
    main()
