"""Each section's row builder on synthetic results: a result like the paper's agrees, one that
contradicts it differs, and caveats appear only when their condition holds in the data.

Nothing here runs a simulation: the inputs are built by hand (or sampled from known
distributions), so each verdict is predictable from the construction.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
from collections import Counter
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from chaosfil.reproduce import dispersal as D
from chaosfil.reproduce import flexible as F
from chaosfil.reproduce import lyapunov as L
from chaosfil.reproduce import phase_diagram as PD
from chaosfil.reproduce import poincare as P
from chaosfil.reproduce import trajectories as TR
from chaosfil.reproduce import transport as T
from chaosfil.reproduce.criteria import AGREES, DIFFERS, INCONCLUSIVE, VERDICTS, Estimate
from chaosfil.reproduce.report import MODULES, Row, Section, mode_of, render
from chaosfil.reproduce.video_cases import VIDEO_CASES


def by_name(rows: list[Row], part: str) -> Row:
    hits = [r for r in rows if part in r.quantity]
    assert len(hits) == 1, (part, [r.quantity for r in rows])
    return hits[0]


# ------------------------------------------------------------------------------- transport
def _nu(v: float, h: float = 0.03) -> SimpleNamespace:
    return SimpleNamespace(nu=v, ci=(v - h, v + h))


def _ens(nus: dict[float, float], n: int = 400) -> dict[float, SimpleNamespace]:
    return {g: SimpleNamespace(nu=_nu(v), n=n) for g, v in nus.items()}


def _sizes(**kw) -> T.Sizes:
    base = dict(
        n=400,
        t_end=2e4,
        gammas=(0.7, 0.9, 1.0, 1.2, 1.4, 1.6),
        inset=(1.075, 1.085, 1.095),
        step_gammas=(0.7, 1.0, 1.4),
        factors=(1.5,),
        s6_np=(50, 200, 400),
        s6_t=2e4,
        s6_tmax=1e5,
        s8_gammas=(0.9, 0.95, 1.08, 1.09),
        s8_eps=(0.0, 0.0025, 0.05),
        s8_n=400,
        s8_t=2e4,
    )
    base.update(kw)
    return T.Sizes(**base)


PAPER_NU = {
    0.7: 1.6,
    0.9: 1.5,
    1.0: 1.4,
    1.2: 1.02,
    1.4: 1.0,
    1.6: 0.98,
    1.075: 1.5,
    1.085: 1.96,
    1.095: 1.5,
}


def test_nu_rows_agree_then_flip():
    rows = T.nu_rows(_ens(PAPER_NU), _sizes())
    assert all(r.verdict == AGREES for r in rows), [(r.quantity, r.verdict) for r in rows]
    # Brownian side contradicted: nu = 1.5 at gamma 1.4
    bad = T.nu_rows(_ens({**PAPER_NU, 1.4: 1.5}), _sizes())
    assert by_name(bad, "γ > 1.15").verdict == DIFFERS
    assert "γ 1.4" in by_name(bad, "γ > 1.15").criterion.explain(by_name(bad, "γ > 1.15").ours)
    # the inset's peak outside the paper's window, and not ballistic
    bad = T.nu_rows(_ens({**PAPER_NU, 1.085: 1.3, 1.095: 1.9}), _sizes())
    assert by_name(bad, "largest ν among").verdict == DIFFERS
    assert by_name(bad, "inset: ν at").verdict == DIFFERS
    # nu rising with gamma contradicts the trend
    rising = {g: 1.0 + 0.5 * g for g in PAPER_NU}
    assert by_name(T.nu_rows(_ens(rising), _sizes()), "slope").verdict == DIFFERS
    # wide intervals straddling nu = 2 below gamma_c: inconclusive
    wide = {g: SimpleNamespace(nu=SimpleNamespace(nu=1.95, ci=(1.85, 2.05)), n=8) for g in PAPER_NU}
    assert by_name(T.nu_rows(wide, _sizes()), "γ < 1.15").verdict == INCONCLUSIVE


def test_nu_rows_short_track_caveat_only_when_high_and_short():
    high = {**PAPER_NU, 1.4: 1.3}
    note = by_name(T.nu_rows(_ens(high), _sizes(t_end=2000.0)), "γ > 1.15").note
    assert "super-diffusive transient" in note
    assert (
        "super-diffusive transient" not in by_name(T.nu_rows(_ens(high), _sizes()), "γ > 1.15").note
    )
    assert (
        "super-diffusive transient"
        not in by_name(T.nu_rows(_ens(PAPER_NU), _sizes(t_end=2000.0)), "γ > 1.15").note
    )


def _fit(
    fam: dict[str, float],
    tiers: dict[int, float] | None = None,
    n: int = 5000,
    degenerate: tuple[str, ...] = (),
    p: float = 0.5,
    p_tier: float | None = None,
    d: float = 0.01,
) -> SimpleNamespace:
    """A fake StepLengthFit: family weights, WRW tier weights, and the goodness of fit of each
    family's best candidate (bootstrap p = ``p`` for the best model, ``p_tier`` for the best
    WRW tier when that is another candidate, 0.5 for the rest; KS distance ``d``)."""
    tiers = tiers or {3: 1.0}
    wrw = fam.get("wrw", 0.0)
    tot = sum(tiers.values())
    weights = {"power_law": fam.get("power_law", 0.0), "exponential": fam.get("exponential", 0.0)}
    weights.update({f"wrw_J{j}": wrw * w / tot for j, w in tiers.items()})
    for j in range(1, 9):
        weights.setdefault(f"wrw_J{j}", 0.0)
    best = max(fam, key=fam.get)
    tier = f"wrw_J{max(tiers, key=tiers.get)}"
    cand = best if best != "wrw" else tier
    fam_best = {"power_law": "power_law", "exponential": "exponential", "wrw": tier}
    p_value = {c: 0.5 for c in fam_best.values()}
    p_value[tier] = p if p_tier is None else p_tier
    p_value[cand] = p
    ks = {c: d for c in weights}
    p_value.update({c: float("nan") for c in weights if c not in p_value})
    best_fits = bool(p >= 0.1) if np.isfinite(p) else None
    return SimpleNamespace(
        best=best,
        best_candidate=cand,
        weights=weights,
        family_weights=dict(fam),
        n=n,
        degenerate=degenerate,
        ks=ks,
        p_value=p_value,
        n_boot_used={c: 200 for c in fam_best.values()},
        best_fits=best_fits,
    )


def test_fig2a_rows_flip_and_cap_caveat():
    s = _sizes()
    good = {
        (0.7, 1.5): _fit({"power_law": 0.98, "wrw": 0.02, "exponential": 0.0}),
        (1.0, 1.5): _fit({"power_law": 0.01, "wrw": 0.99, "exponential": 0.0}),
        (1.4, 1.5): _fit({"power_law": 0.0, "wrw": 0.03, "exponential": 0.97}),
    }
    rows = T.fig2a_rows(good, s)
    assert [r.verdict for r in rows] == [AGREES] * 3
    assert all(r.gof is not None for r in rows), "Fig. 2a rows keep a goodness-of-fit column"
    assert not any("largest fitted" in r.note for r in rows)
    bad = {**good, (1.4, 1.5): _fit({"power_law": 1.0, "wrw": 0.0, "exponential": 0.0})}
    assert T.fig2a_rows(bad, s)[2].verdict == DIFFERS
    capped = {
        **good,
        (1.0, 1.5): _fit(
            {"power_law": 0.0, "wrw": 1.0, "exponential": 0.0}, tiers={8: 0.9, 7: 0.1}
        ),
    }
    assert "largest fitted (J = 8)" in T.fig2a_rows(capped, s)[1].note
    split = {**good, (1.0, 1.5): _fit({"power_law": 0.5, "wrw": 0.5, "exponential": 0.0})}
    assert T.fig2a_rows(split, s)[1].verdict == INCONCLUSIVE


def test_fig2a_rows_gof_column_and_a_best_model_that_does_not_fit():
    """The goodness-of-fit column shows the best model's KS distance and p; a best model with
    p < 0.1 turns 'agrees' into 'differs', a p-value not computed into 'inconclusive', and
    never changes a verdict that is not 'agrees'."""
    s = _sizes()
    fams = {
        0.7: {"power_law": 0.98, "wrw": 0.02, "exponential": 0.0},
        1.0: {"power_law": 0.01, "wrw": 0.99, "exponential": 0.0},
        1.4: {"power_law": 0.0, "wrw": 0.03, "exponential": 0.97},
    }

    def rows(p: float, d: float = 0.0123) -> list[Row]:
        return T.fig2a_rows({(g, 1.5): _fit(w, p=p, d=d) for g, w in fams.items()}, s)

    fit_rows = rows(0.42)
    assert [r.verdict for r in fit_rows] == [AGREES] * 3
    for r, cand in zip(fit_rows, ("power_law", "wrw_J3", "exponential"), strict=True):
        assert r.gof.startswith(f"{cand}: D = 0.012, p = 0.42 (200 refits), fits"), r.gof
    bad = rows(0.03)
    assert [r.verdict for r in bad] == [DIFFERS] * 3
    assert all("does not fit" in r.gof for r in bad)
    assert all("does not fit" in r.criterion.explain(r.ours) for r in bad)
    assert "p ≥ 0.1" in bad[0].criterion.describe(), "the criterion states the gof rule"
    assert [r.verdict for r in rows(float("nan"))] == [INCONCLUSIVE] * 3
    assert all("p not computed" in r.gof for r in rows(float("nan")))
    # p exactly at the level fits (Clauset et al.: p < 0.1 rules out)
    assert [r.verdict for r in rows(0.1)] == [AGREES] * 3
    # a wrong best family differs whether or not it fits; a split stays inconclusive
    wrong = {
        (g, 1.5): _fit({"power_law": 1.0, "wrw": 0.0, "exponential": 0.0}, p=p)
        for g in (0.7, 1.0, 1.4)
        for p in (0.5,)
    }
    assert T.fig2a_rows(wrong, s)[2].verdict == DIFFERS
    for p in (0.5, 0.01):
        split = {
            **{(g, 1.5): _fit(w, p=p) for g, w in fams.items()},
            (1.0, 1.5): _fit({"power_law": 0.5, "wrw": 0.5, "exponential": 0.0}, p=p),
        }
        assert T.fig2a_rows(split, s)[1].verdict == INCONCLUSIVE


_WRW = {"wrw": 1.0, "power_law": 0.0, "exponential": 0.0}


def _s6_paper_fits() -> dict:
    """Fig. S6 fits whose WRW tiers follow the paper's (3 at N_p = 50, 4-5 above)."""
    return {
        (50, 2e4): _fit(_WRW, {3: 0.97, 4: 0.03}),
        (200, 2e4): _fit(_WRW, {4: 0.6, 5: 0.4}),
        (400, 2e4): _fit(_WRW, {4: 0.5, 5: 0.5}),
        (400, 1e5): _fit(_WRW, {5: 0.7, 4: 0.3}),
    }


def test_s6_rows_paper_tiers_flip_and_trend():
    s = _sizes()
    wrw, good = _WRW, _s6_paper_fits()
    rows = T.s6_rows(good, s)
    assert [r.verdict for r in rows] == [AGREES] * 5, [(r.quantity, r.verdict) for r in rows]
    cap = {k: _fit(wrw, {8: 0.99, 7: 0.01}) for k in good}
    rows = T.s6_rows(cap, s)
    assert [r.verdict for r in rows[:4]] == [DIFFERS] * 4
    assert all("largest fitted tier J = 8" in r.note for r in rows[:4])
    assert rows[4].verdict == INCONCLUSIVE  # J = 8 everywhere: no growth to see
    # quick sizes (N_p not the paper's): only the trend row
    q = _sizes(s6_np=(6, 12, 24), s6_t=2000.0, s6_tmax=4000.0)
    quick = {
        (6, 2000.0): _fit(wrw, {2: 1.0}),
        (12, 2000.0): _fit(wrw, {3: 1.0}),
        (24, 2000.0): _fit(wrw, {3: 1.0}),
        (24, 4000.0): _fit(wrw, {4: 1.0}),
    }
    rows = T.s6_rows(quick, q)
    assert len(rows) == 1 and rows[0].verdict == AGREES
    quick[(24, 4000.0)] = _fit(wrw, {1: 1.0})
    assert T.s6_rows(quick, q)[0].verdict == DIFFERS


def test_s6_rows_flip_when_the_best_model_or_tier_does_not_fit():
    s = _sizes()
    wrw, good = _WRW, _s6_paper_fits()
    rows = T.s6_rows(good, s)
    assert [r.verdict for r in rows] == [AGREES] * 5
    assert rows[0].gof.startswith("wrw_J3: D = 0.010, p = 0.50"), rows[0].gof
    bad = {k: _fit(wrw, {int(f.best_candidate[-1]): 1.0}, p=0.0) for k, f in good.items()}
    rows = T.s6_rows(bad, s)
    assert [r.verdict for r in rows] == [DIFFERS] * 5, [(r.quantity, r.verdict) for r in rows]
    assert all("does not fit" in r.gof for r in rows)
    # only one end of the trend does not fit: the trend row cannot agree either
    one = {**good, (50, 2e4): _fit(wrw, {3: 0.97, 4: 0.03}, p=0.02)}
    rows = T.s6_rows(one, s)
    assert rows[0].verdict == DIFFERS and rows[-1].verdict == DIFFERS
    assert [r.verdict for r in rows[1:4]] == [AGREES] * 3
    # the best model is the exponential (it fits) but the best WRW tier does not: the tier
    # row cannot agree, and its gof cell names both
    mixed = _fit({"exponential": 0.6, "wrw": 0.4, "power_law": 0.0}, {3: 1.0}, p=0.5, p_tier=0.01)
    row = T.s6_rows({**good, (50, 2e4): mixed}, s)[0]
    assert row.verdict == DIFFERS
    assert "best model exponential" in row.gof and "wrw_J3" in row.gof, row.gof


def _scan_ds(factors: list[float], best: list[tuple[str, str, float, float]]) -> xr.Dataset:
    """A fake fig2a_scan Dataset: per factor (family, candidate, its family weight, its p)."""
    fams, cands = (
        ["power_law", "exponential", "wrw"],
        ["power_law", "exponential", "wrw_J3", "wrw_J8"],
    )
    fw = np.zeros((len(factors), 3))
    p = np.full((len(factors), 4), np.nan)
    for i, (fam, cand, w, pv) in enumerate(best):
        fw[i] = (1 - w) / 2
        fw[i, fams.index(fam)] = w
        p[i, cands.index(cand)] = pv
    return xr.Dataset(
        {
            "best": ("l_min", [b[0] for b in best]),
            "best_candidate": ("l_min", [b[1] for b in best]),
            "family_weight": (("l_min", "family"), fw),
            "p_value": (("l_min", "candidate"), p),
            "best_fits": ("l_min", [bool(b[3] >= 0.1) for b in best]),
        },
        coords={
            "l_min": np.array(factors),
            "family": fams,
            "candidate": cands,
            "factor": ("l_min", factors),
        },
    )


def test_scan_row_range_with_and_without_the_paper_ordering():
    f = [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6]
    pl, ex = ("power_law", "power_law", 0.99, 0.5), ("exponential", "exponential", 0.99, 0.5)
    wr = ("wrw", "wrw_J3", 0.99, 0.5)
    # the paper's ordering at f = 1.3-1.5 (below: power law everywhere; above: WRW at 0.7)
    scan = {
        0.7: _scan_ds(f, [pl] * 6 + [("wrw", "wrw_J8", 0.99, 0.02)]),
        1.0: _scan_ds(f, [pl] * 3 + [wr] * 4),
        1.4: _scan_ds(f, [pl] * 2 + [wr] + [ex] * 4),
    }
    rng = T.paper_order_range(scan)
    assert rng.clear == rng.ordered == rng.fitting == (1.3, 1.4, 1.5), rng
    row = T.scan_row(scan, _sizes())
    assert row.verdict == AGREES
    assert "f = 1.3–1.5" in row.ours_text and str(rng) == "f = 1.3–1.5"
    assert "γ 0.7: 1–1.5" in row.gof, row.gof
    # no threshold with the ordering: the row says so and differs
    none = {**scan, 1.4: _scan_ds(f, [pl] * 7)}
    row = T.scan_row(none, _sizes())
    assert T.paper_order_range(none).clear == ()
    assert row.verdict == DIFFERS and "clear (w ≥ 0.9 at every γ): f = none" in row.ours_text
    assert "no scanned l_min" in row.criterion.explain(row.ours)
    # the ordering with a weak weight at one threshold narrows the clear range
    weak = {**scan, 1.0: _scan_ds(f, [pl] * 3 + [("wrw", "wrw_J3", 0.6, 0.5)] + [wr] * 3)}
    rng = T.paper_order_range(weak)
    assert rng.ordered == (1.3, 1.4, 1.5) and rng.clear == (1.4, 1.5)
    assert T.scan_row(weak, _sizes()).verdict == AGREES
    # the ordering holds but the best models do not fit there: differs; not computed: open
    nofit = {**scan, 1.0: _scan_ds(f, [pl] * 3 + [("wrw", "wrw_J8", 0.99, 0.0)] * 4)}
    assert T.paper_order_range(nofit).fitting == ()
    assert T.scan_row(nofit, _sizes()).verdict == DIFFERS
    unk = {**scan, 1.0: _scan_ds(f, [pl] * 3 + [("wrw", "wrw_J8", 0.99, np.nan)] * 4)}
    assert T.scan_row(unk, _sizes()).verdict == INCONCLUSIVE
    # one threshold where all fit is enough
    some = {**scan, 1.0: _scan_ds(f, [pl] * 3 + [wr] + [("wrw", "wrw_J8", 0.99, 0.0)] * 3)}
    assert T.paper_order_range(some).fitting == (1.3,)
    assert T.scan_row(some, _sizes()).verdict == AGREES


def test_s8_rows_ranking_flips():
    s = _sizes()

    def s8(drop_fast: float, drop_slow: float) -> dict:
        out = {}
        for g in s.s8_gammas:
            d = drop_fast if g > 1 else drop_slow
            out[g] = [SimpleNamespace(nu=_nu(v)) for v in (1.9, 1.9 - d, 1.9 - 1.5 * d)]
        return out

    rows = T.s8_rows(s8(0.6, 0.05), s)
    assert len(rows) == 2 and all(r.verdict == AGREES for r in rows)
    assert all(r.verdict == DIFFERS for r in T.s8_rows(s8(0.05, 0.6), s))
    assert all(r.verdict == INCONCLUSIVE for r in T.s8_rows(s8(0.1, 0.08), s))


# ------------------------------------------------------------------------------- lyapunov
def _table(shift: float, n: int) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    for g, (j, tau, paper) in L.PAPER_TABLE_S2.items():
        p = np.array(paper)
        fin = p + shift + 0.02 * rng.standard_normal((n, 3))
        out[g] = {
            "paper": p,
            "J": j,
            "tau": tau,
            "protocol": SimpleNamespace(exponents=p + 0.01, div_mean=float((p + 0.01).sum())),
            "finite": SimpleNamespace(exponents=fin),
            "long": SimpleNamespace(mean=p, stderr=np.full(3, 0.001)),
        }
    return out


def test_table_s2_rows_contain_flip_and_size():
    s = L.Sizes()
    rows = L.table_rows(_table(0.0, 200), s)
    assert len(rows) == 10
    assert all(r.verdict == AGREES for r in rows), [(r.quantity, r.verdict) for r in rows]
    shifted = L.table_rows(_table(0.2, 200), s)
    assert all(r.verdict == DIFFERS for r in shifted[:9])
    small = L.table_rows(_table(0.0, 8), s)
    assert all(r.verdict == INCONCLUSIVE for r in small[:9])
    broken = _table(0.0, 200)
    broken[1.0]["protocol"].div_mean += 1e-3
    assert L.table_rows(broken, s)[-1].verdict == DIFFERS


def test_fig3_rows_trends_flip():
    s = L.Sizes.quick()
    g = np.array([0.5, 0.9, 1.3])
    up = {"gamma": g, "mean": 0.5 * g, "stderr": np.full(3, 0.01), "std": np.full(3, 0.1)}
    mech = {"gamma": g, "var": 0.2 * g, "cv": 1 - 0.5 * g, "cv_se": np.full(3, 0.01)}
    assert [r.verdict for r in L.fig3_rows(up, mech, s)] == [AGREES] * 3
    down = {**up, "mean": 1 - 0.5 * g}
    mech2 = {**mech, "var": np.array([0.3, 0.2, 0.25]), "cv": 0.5 * g}
    assert [r.verdict for r in L.fig3_rows(down, mech2, s)] == [DIFFERS] * 3


# ------------------------------------------------------------------------------- poincare
def _section(points: np.ndarray, members: int = 6) -> xr.Dataset:
    n = points.shape[0]
    return xr.Dataset(
        {
            "x_cell": ("crossing", points[:, 0]),
            "y_cell": ("crossing", points[:, 1]),
            "member": ("crossing", np.arange(n) % members),
        },
        attrs={
            "section_max_deviation": 0.0,
            "section_max_root_deviation": 3e-11,
            "section_inconsistent": 0,
        },
    )


def _sticking(d: np.ndarray) -> xr.Dataset:
    return xr.Dataset({"duration": ("visit", d)})


def _poincare(hole: bool, pareto: bool) -> dict:
    rng = np.random.default_rng(2)
    u = rng.uniform(-1, 1, (40000, 2))
    holed = u[np.hypot(u[:, 0], u[:, 1]) > 0.6] if hole else u
    d = (
        1.0 * (1 - rng.uniform(size=2000)) ** (-1 / 1.5)
        if pareto
        else 1.0 + rng.exponential(2.0, 2000)
    )
    sticking = {
        0.7: _sticking(d),
        1.0: _sticking(1 + rng.exponential(1.0, 200)),
        1.4: _sticking(1 + rng.exponential(0.3, 200)),
    }
    fit = SimpleNamespace(t_min=1.0, beta=1.5, stderr=0.05, ks=0.02)
    return {
        "sections": {0.7: _section(holed), 1.0: _section(u), 1.4: _section(u)},
        "sticking": sticking,
        "fits": {0.7: fit, 1.0: None, 1.4: None},
        "sizes": P.SIZES["quick"],
    }


def test_poincare_rows_flip():
    rows = P.section_rows(_poincare(hole=True, pareto=True))
    assert [r.verdict for r in rows] == [AGREES] * 4, [(r.quantity, r.verdict) for r in rows]
    rows = P.section_rows(_poincare(hole=False, pareto=False))
    assert by_name(rows, "power law vs exponential").verdict == DIFFERS
    assert by_name(rows, "unvisited").verdict != AGREES
    res = _poincare(True, True)
    res["sticking"][1.4] = _sticking(1 + np.random.default_rng(3).exponential(30.0, 300))
    assert by_name(P.section_rows(res), "mean time per visit").verdict == DIFFERS
    res["sections"][1.0].attrs["section_inconsistent"] = 3
    assert "3 inconsistent" in by_name(P.section_rows(res), "accuracy").note
    assert "inconsistent" not in by_name(P.section_rows(_poincare(True, True)), "accuracy").note


# ------------------------------------------------------------------------------- dispersal
EDGES = np.arange(-80.5, 80.6, 1.0)


def _snapshot(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    h, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=[EDGES, EDGES])
    x, y = xy[:, 0], xy[:, 1]
    mom = np.array(
        [
            x.size,
            (x * x).sum(),
            (y * y).sum(),
            (x * y).sum(),
            (x**4).sum(),
            (y**4).sum(),
            (x * x * y * y).sum(),
        ]
    )
    return h, mom


def _dispersal(samples: list[np.ndarray], gamma: float) -> xr.Dataset:
    hs, ms = zip(*(_snapshot(s) for s in samples), strict=True)
    c = 0.5 * (EDGES[1:] + EDGES[:-1])
    return xr.Dataset(
        {
            "counts": (("time", "x", "y"), np.array(hs).astype(np.int64)),
            "moments": (("time", "moment"), np.array(ms)),
            "x_edges": ("x_edge", EDGES),
            "y_edges": ("y_edge", EDGES),
        },
        coords={
            "time": list(D.TIMES),
            "x": c,
            "y": c,
            "moment": ["1", "xx", "yy", "xy", "xxxx", "yyyy", "xxyy"],
        },
        attrs={"gamma": gamma, "n": samples[0].shape[0]},
    )


def _gauss(n: int, s: float, rng) -> np.ndarray:
    return rng.normal(0, s, (n, 2))


def _star(n: int, rng, axes: bool = False) -> np.ndarray:
    r = rng.uniform(0, 60, n)
    k = rng.integers(0, 8 if axes else 4, n)
    ang = np.pi / 4 + k * np.pi / 2 if not axes else k * np.pi / 4
    p = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    return p + rng.normal(0, 1.0, p.shape)


def _fit_ds(beta=(1.5, 1.5), sigma=(10.0, 10.0 * 2 ** (1 / 1.5)), c=(0.5, 0.5)) -> xr.Dataset:
    t = list(D.TIMES)
    return xr.Dataset(
        {
            "beta": ("time", list(beta)),
            "sigma": ("time", list(sigma)),
            "c": ("time", list(c)),
            "deviance_per_dof": ("time", [1.0, 1.0]),
        },
        coords={"time": t},
    )


def test_dispersal_rows_agree_and_flip():
    rng = np.random.default_rng(4)
    n = 40000
    res = {
        0.7: _dispersal([_star(n, rng), _star(n, rng)], 0.7),
        0.96: _dispersal([_star(n, rng, True), _star(n, rng, True)], 0.96),
        1.4: _dispersal([_gauss(n, 10.0, rng), _gauss(n, 10.0 * np.sqrt(2), rng)], 1.4),
    }
    rows = D.dispersal_rows(res, _fit_ds(), n)
    assert all(r.verdict == AGREES for r in rows), [(r.quantity, r.verdict) for r in rows]
    # contradictions: an isotropic Gaussian at 0.7, a uniform disc at 1.4 (kurtosis 4/3),
    # ballistic spreading at 1.4 (variance ratio 4), sigma and c inconsistent over time
    disc = np.sqrt(rng.uniform(0, 1, n)) * 40
    ang = rng.uniform(0, 2 * np.pi, n)
    disc = np.column_stack([disc * np.cos(ang), disc * np.sin(ang)])
    bad = {
        0.7: _dispersal([_gauss(n, 20.0, rng), _gauss(n, 25.0, rng)], 0.7),
        0.96: res[0.96],
        1.4: _dispersal([disc * 0.5, disc], 1.4),
    }
    rows = D.dispersal_rows(bad, _fit_ds(sigma=(10.0, 30.0), c=(0.5, 0.2)), n)
    assert by_name(rows, "γ = 0.7 (isotropic").verdict != AGREES
    assert by_name(rows, "kurtosis").verdict == DIFFERS
    assert by_name(rows, "⟨r²⟩(").verdict == DIFFERS
    assert by_name(rows, "σ(").verdict == DIFFERS
    assert by_name(rows, "front speed").verdict == DIFFERS
    beta_bad = D.dispersal_rows(res, _fit_ds(beta=(2.0, 2.0)), n)
    assert by_name(beta_bad, "fit: β").verdict == DIFFERS


def test_sector_mass_is_one_for_isotropic_samples():
    """An isotropic Gaussian (sigma = 20 bins, steep enough that a ring-constant reference
    would put the axis sectors ~2 % high) gives sector masses of 1 on average over seeds,
    and each within ~3 of its standard errors."""
    vals: dict[str, list[float]] = {}
    for seed in range(6):
        rng = np.random.default_rng(seed)
        m = D.sector_mass(_dispersal([_gauss(200000, 20.0, rng)] * 2, 1.4))
        for k, e in m.items():
            se = (e.hi - e.lo) / 3.92
            assert abs(e.value - 1.0) < 3.5 * se, (seed, k, e)
            vals.setdefault(k, []).append(e.value)
    for k, v in vals.items():
        assert abs(np.mean(v) - 1.0) < 0.005, (k, v)


# ------------------------------------------------------------------------------- trajectories
def test_trajectory_rows_flip_and_size():
    s = TR.SIZES["full"]
    good = {0.7: Estimate(80.0, n=1000), 1.0: Estimate(90.0, n=1000), 1.4: Estimate(7.0, n=1000)}
    assert TR.trajectory_rows(good, s)[0].verdict == AGREES
    bad = {**good, 1.4: Estimate(200.0, n=1000)}
    assert TR.trajectory_rows(bad, s)[0].verdict == DIFFERS
    few = {**good, 0.7: Estimate(80.0, n=10)}
    assert TR.trajectory_rows(few, s)[0].verdict == INCONCLUSIVE


def test_step_contrast_of_a_synthetic_track():
    # a zig-zag of equal steps with one long flight: contrast = long / median step
    W = 1.0
    pts = [(0.0, 0.0)]
    for k in range(40):
        x, y = pts[-1]
        pts.append((x + 3.0, y + (3.0 if k % 2 == 0 else -3.0)))
    x, y = pts[-1]
    pts.append((x + 60.0, y + 60.0))
    xy = np.array(pts)
    t = np.linspace(0, 1, 400)
    # sample densely along the polyline
    seg = (
        np.interp(t * (len(xy) - 1), np.arange(len(xy)), xy[:, 0]),
        np.interp(t * (len(xy) - 1), np.arange(len(xy)), xy[:, 1]),
    )
    e = TR.step_contrast(seg[0], seg[1], W, 1.5)
    assert e.n >= 30 and e.value > 10


# ------------------------------------------------------------------------------- phase diagram
def _pd(states: dict[tuple[float, float], list[str]]) -> xr.Dataset:
    gs = sorted({g for g, _ in states})
    es = sorted({e for _, e in states})
    n = len(next(iter(states.values())))
    sm = np.empty((len(gs), len(es), n), dtype=object)
    dom = np.empty((len(gs), len(es)), dtype=object)
    coex = np.zeros((len(gs), len(es)), dtype=bool)
    for (g, e), v in states.items():
        i, j = gs.index(g), es.index(e)
        sm[i, j] = v
        cnt = Counter(v)
        dom[i, j] = cnt.most_common(1)[0][0]
        coex[i, j] = sum(c >= 0.1 * n for c in cnt.values()) > 1
    return xr.Dataset(
        {
            "state_member": (("gamma", "eta", "member"), sm),
            "dominant": (("gamma", "eta"), dom),
            "coexisting": (("gamma", "eta"), coex),
            "nu_median": (("gamma", "eta"), np.full((len(gs), len(es)), 1.3)),
        },
        coords={"gamma": gs, "eta": es},
    )


def _paper_states(n: int = 8) -> dict:
    out = {}
    for g in (0.8, 1.4):
        out[(g, 1000.0)] = ["trapped"] * n
        out[(g, 50.0)] = ["ballistic"] * n
        out[(g, 0.5)] = ["levy" if g < 1.15 else "brownian"] * n
    return out


def test_phase_rows_flip_and_caveat():
    full = dataclasses.replace(PD.SIZES["full"], t_end=PD.PAPER_T, n_points=PD.PAPER_N)
    quick = PD.SIZES["quick"]
    rows = PD.phase_rows(_pd(_paper_states()), full)
    assert [r.verdict for r in rows[:4]] == [AGREES] * 4
    coexistence = by_name(rows, "coexistence")
    assert coexistence.verdict == INCONCLUSIVE and coexistence.ours == {}
    assert coexistence.note == "none of 6 points holds both states"
    st = _paper_states()
    st[(1.4, 1000.0)] = ["ballistic"] * 8
    st[(1.4, 0.5)] = ["levy"] * 8
    rows = PD.phase_rows(_pd(st), full)
    assert by_name(rows, "η ≳ 100").verdict == DIFFERS
    assert by_name(rows, "γ > 1.15").verdict == DIFFERS
    assert not any("not settled" in r.note for r in rows), "paper sizes: no size caveat"
    rows = PD.phase_rows(_pd(st), quick)
    assert "not settled at tracks of T = 300" in by_name(rows, "γ > 1.15").note
    assert "not settled" not in by_name(rows, "10 ≲ η").note, "agreeing rows carry no caveat"
    st[(0.8, 50.0)] = ["ballistic"] * 4 + ["trapped"] * 4
    rows = PD.phase_rows(_pd(st), full)
    assert "coexisting states at 1" in by_name(rows, "10 ≲ η").note
    # 4 of 8 each: the smaller share's Wilson interval lies above the coexistence share
    assert by_name(rows, "coexistence").verdict == AGREES
    assert list(by_name(rows, "coexistence").ours) == ["(γ 0.8, η 50)"]
    st[(0.8, 50.0)] = ["ballistic"] * 7 + ["trapped"]
    coexistence = by_name(PD.phase_rows(_pd(st), full), "coexistence")
    assert coexistence.verdict == INCONCLUSIVE, "one trapped member of 8 cannot settle it"
    assert coexistence.ours["(γ 0.8, η 50)"].value == 1 / 8
    st[(0.8, 50.0)] = ["ballistic"] * 4 + ["levy"] * 4
    coexistence = by_name(PD.phase_rows(_pd(st), full), "coexistence")
    assert coexistence.ours == {}, "ballistic beside Lévy walks is not the paper's circle"


def _walkers(shares: dict[float, int], eta: float = 0.0, n: int = 32) -> dict:
    """Points at ``eta`` whose members are ``k`` Brownian walkers of ``n``, the rest Lévy."""
    return {(g, eta): ["brownian"] * k + ["levy"] * (n - k) for g, k in shares.items()}


def test_boundary_row_brackets_the_crossing():
    full = dataclasses.replace(PD.SIZES["full"], t_end=PD.PAPER_T, n_points=PD.PAPER_N)

    def row(states: dict, sizes: PD.Sizes = full) -> Row:
        return by_name(PD.phase_rows(_pd(states), sizes), "boundary")

    near = row(_walkers({1.0: 0, 1.1: 2, 1.2: 30, 1.3: 32}))
    est = near.ours["η 0"]
    assert (est.lo, est.hi) == (1.1, 1.2)  # 2/32 settled Lévy, 30/32 settled Brownian
    assert est.value == pytest.approx(1.1 + (0.5 - 2 / 32) / (28 / 32) * 0.1)
    z = stats.norm.ppf(1 - 0.05 / (2 * 4))  # Bonferroni over the 4 points tested
    assert near.verdict == AGREES and f"z = {z:.2f} for 4 points tested" in near.note
    late = row(_walkers({1.0: 0, 1.2: 0, 1.3: 0, 1.4: 32}))
    assert (late.ours["η 0"].lo, late.ours["η 0"].hi) == (1.3, 1.4)
    assert late.verdict == DIFFERS
    lone = row(_walkers({1.0: 0, 1.1: 0, 1.3: 0}))
    assert lone.ours["η 0"].hi == math.inf and lone.verdict == DIFFERS, "Lévy beyond the window"
    early = row(_walkers({0.8: 32, 1.0: 32, 1.4: 32}))
    assert early.ours["η 0"].lo == -math.inf and early.verdict == DIFFERS
    wide = row(_walkers({0.8: 0, 1.4: 32}))
    assert (wide.ours["η 0"].lo, wide.ours["η 0"].hi) == (0.8, 1.4)
    assert wide.verdict == INCONCLUSIVE, "a bracket wider than the window"
    # a settled Brownian point below a settled Lévy one is kept: interleaved, and it differs
    inter = row(_walkers({1.0: 32, 1.1: 0, 1.2: 32}))
    assert (inter.ours["η 0"].lo, inter.ours["η 0"].hi) == (1.1, 1.0)
    assert inter.verdict == DIFFERS and "interleaved states) at η 0" in inter.note
    # only walkers count: 8 Brownian of 8 walkers is settled Brownian (of 32 members, Lévy)
    st = _walkers({1.0: 0, 1.1: 2, 1.3: 32})
    st[(1.2, 0.0)] = ["trapped"] * 24 + ["brownian"] * 8
    assert row(st).ours["η 0"].hi == 1.2
    st[(1.2, 0.0)] = ["trapped"] * 32
    assert row(st).ours["η 0"].hi == 1.3, "a point without walkers is left out"
    # rows at eta >= 10 are not the boundary's; a row without walkers is named
    st = _walkers({1.0: 0, 1.1: 2, 1.2: 30, 1.3: 32})
    st.update(_walkers({1.0: 32, 1.1: 32, 1.2: 32, 1.3: 32}, eta=10.0))
    st.update({(g, 5.0): ["trapped"] * 32 for g in (1.0, 1.1, 1.2, 1.3)})
    mixed = row(st)
    assert list(mixed.ours) == ["η 0"] and "no walkers at η 5" in mixed.note
    # unfinished points are left out and counted
    pd = _pd(_walkers({1.0: 0, 1.1: 2, 1.2: 30, 1.3: 32}))
    pd["finished"] = (("gamma", "eta"), np.array([[True], [True], [False], [True]]))
    part = by_name(PD.phase_rows(pd, full), "boundary")
    assert part.ours["η 0"].hi == 1.3 and "3 of 4 points below η = 10 finished" in part.note
    # a smaller run says why a row that does not agree is not settled
    assert "not settled at tracks of T = 300" in row(_walkers({1.0: 0}), PD.SIZES["quick"]).note


def test_coexistence_intervals_widen_with_the_points_tested():
    full = dataclasses.replace(PD.SIZES["full"], t_end=PD.PAPER_T, n_points=PD.PAPER_N)
    one = _paper_states(32)
    one[(0.8, 50.0)] = ["ballistic"] * 26 + ["trapped"] * 6
    alone = by_name(PD.phase_rows(_pd(one), full), "coexistence").ours["(γ 0.8, η 50)"]
    many = dict(one)
    for g in (0.8, 1.4):  # five more points holding both states
        for e in (1000.0, 0.5):
            many[(g, e)] = ["ballistic"] * 3 + ["trapped"] * 29
    many[(1.4, 50.0)] = ["ballistic"] * 29 + ["trapped"] * 3
    wide = by_name(PD.phase_rows(_pd(many), full), "coexistence").ours["(γ 0.8, η 50)"]
    assert wide.value == alone.value == 6 / 32
    assert wide.lo < alone.lo and wide.hi > alone.hi, "more points tested: a wider interval"


def test_phase_convergence_check_reports_a_moved_state():
    sizes = PD.SIZES["quick"]
    st = _paper_states()
    pd = _pd(st)
    same = PD.Check(0.8, 0.5, tuple(st[(0.8, 0.5)]), tuple(st[(0.8, 0.5)]), ("levy",) * 8)
    assert same.unchanged and same.switched == 0 and same.shift("levy") == 0.0
    moved = PD.Check(
        1.4, 0.5, ("brownian",) * 8, ("brownian",) * 3 + ("levy",) * 5, ("brownian",) * 8
    )
    assert not moved.unchanged
    assert moved.dominant == ("brownian", "levy", "brownian")
    assert moved.switched == 5
    half = PD.Check(1.4, 0.5, ("brownian",) * 8, ("brownian",) * 8, ("levy",) * 8)
    assert half.shift("levy") == pytest.approx(0.5) and half.shift("brownian") == -0.5
    assert "unchanged at every checked point" in PD.convergence_text([same], sizes)
    text = PD.convergence_text([same, moved], sizes)
    assert "changes at (1.4, 0.5)" in text and "| 5/8 |" in text
    rows = PD.phase_rows(pd, sizes, [same, moved])
    assert "not converged at (γ 1.4, η 0.5)" in by_name(rows, "γ > 1.15").note
    assert "not converged" not in by_name(rows, "γ < 1.15").note


def test_phase_convergence_points_lie_on_the_grids():
    for mode, points in PD.CHECK_POINTS.items():
        sz = PD.SIZES[mode]
        for g, e in points:
            assert g in sz.gammas and e in sz.etas, (mode, g, e)


# ------------------------------------------------------------------------------- flexible
def _track(dx: float, dy: float, m: int = 8) -> xr.Dataset:
    t = np.linspace(0, 100, 11)
    x = np.outer(np.ones(m), t * dx / 100)
    y = np.outer(np.ones(m), t * dy / 100)
    return xr.Dataset(
        {
            "x": (("member", "time"), x),
            "y": (("member", "time"), y),
            "status": ("member", np.zeros(m, int)),
            "message": ("member", np.array([""] * m, dtype=object)),
        },
        coords={"time": t},
    )


def _video(case, state: str, nu: float, h: float = 0.05, m: int = 8) -> SimpleNamespace:
    direction = (50.0, 50.0) if case.name == "ballistic_diagonal" else (50.0, 0.0)
    st = xr.Dataset({"state": ("member", np.array([state] * m, dtype=object))})
    return SimpleNamespace(
        case=case,
        tracks=_track(*direction, m=m),
        nu=_nu(nu, h),
        states=st,
        state_counts=Counter([state] * m),
    )


PAPER_VIDEOS = {
    "trapped": ("trapped", 0.2),
    "ballistic_x": ("ballistic", 1.98),
    "ballistic_diagonal": ("ballistic", 1.97),
    "levy": ("levy", 1.5),
    "brownian": ("brownian", 1.02),
}


def test_video_rows_flip_and_overlap_caveat():
    s = F.SIZES["full"]
    good = [_video(c, *PAPER_VIDEOS[c.name]) for c in VIDEO_CASES]
    rows = F.video_rows(good, s)
    assert len(rows) == len(VIDEO_CASES) + 2
    assert all(r.verdict == AGREES for r in rows), [(r.quantity, r.verdict) for r in rows]
    assert not any("not separated" in r.note for r in rows)
    bad = [
        _video(c, "levy", 1.45) if c.name == "brownian" else _video(c, *PAPER_VIDEOS[c.name])
        for c in VIDEO_CASES
    ]
    rows = F.video_rows(bad, s)
    assert by_name(rows, "Video 5").verdict == DIFFERS
    assert "not separated" in by_name(rows, "Video 5").note
    assert "not separated" in by_name(rows, "Video 4").note
    assert "paper's" not in by_name(rows, "Video 4").note.split("not separated")[1], (
        "full-length tracks: no track-length remark"
    )
    short = F.video_rows(bad, F.SIZES["quick"])
    assert "tracks of T = 600" in by_name(short, "Video 4").note
    # a ballistic-x case that travels diagonally contradicts "along x"
    diag = [_video(c, *PAPER_VIDEOS[c.name]) for c in VIDEO_CASES]
    diag[1].tracks = _track(50.0, 50.0)
    assert by_name(F.video_rows(diag, s), "Video 2: fraction").verdict == DIFFERS


def _s2a(scan: np.ndarray, peak_d: np.ndarray, mean_d: float) -> tuple[xr.Dataset, dict]:
    W = 1.0 / F.S2A["gamma"]
    t = np.arange(5.0)
    x = (np.array([0.5, 1.5, 1.5, 2.5, 2.5]) * W)[None, :]
    y = (np.full(5, 0.5) * W)[None, :]
    ds = xr.Dataset(
        {
            "x": (("member", "time"), x),
            "y": (("member", "time"), y),
            "status": ("member", [0]),
            "message": ("member", np.array([""], object)),
        },
        coords={"time": t},
        attrs={"scan_crossings": scan, "chosen": 0},
    )
    ev = {
        "distance": peak_d,
        "mean_distance": np.array(mean_d),
        "curvature": np.array([0.0, 5.0, 0.0]),
    }
    return ds, ev


def test_s2a_rows_flip():
    s = F.SIZES["quick"]
    ds, ev = _s2a(np.array([2, 0, 1, 0]), np.array([0.05, 0.06, 0.04, 0.05, 0.07]), 0.2)
    rows = F.s2a_rows(ds, ev, s)
    assert [r.verdict for r in rows] == [AGREES, AGREES]
    assert "does not repeat" not in rows[0].note  # scan max 2 == 2 changes in the rerun
    ds, ev = _s2a(np.array([0, 0, 0, 0]), np.array([0.3, 0.35, 0.32, 0.31, 0.33]), 0.2)
    rows = F.s2a_rows(ds, ev, s)
    assert [r.verdict for r in rows] == [INCONCLUSIVE, DIFFERS]
    assert "does not repeat" in rows[0].note


def _s7_run(diag_fraction: float, spread: float, m: int = 40) -> xr.Dataset:
    k = int(round(diag_fraction * m))
    ang = np.where(np.arange(m) < k, np.pi / 4, 0.0)
    r = np.full(m, spread)
    t = np.array([0.0, 1.0])
    x = np.column_stack([np.zeros(m), r * np.cos(ang)])
    y = np.column_stack([np.zeros(m), r * np.sin(ang)])
    return xr.Dataset(
        {
            "x": (("member", "time"), x),
            "y": (("member", "time"), y),
            "status": ("member", np.zeros(m, int)),
            "message": ("member", np.array([""] * m, dtype=object)),
        },
        coords={"time": t},
    )


def test_s7_rows_flip():
    s = F.Sizes(**{**F.SIZES["quick"].__dict__, "s7_times": (0.1, 0.5, 1.0)})
    # cases: (1, 10), (1.1, 10), (1, 100), (1.1, 100)
    good = [_s7_run(0.1, 10.0), _s7_run(0.9, 10.0), _s7_run(0.05, 40.0), _s7_run(0.95, 40.0)]
    rows = F.s7_rows(good, s)
    assert all(r.verdict == AGREES for r in rows), [(r.quantity, r.verdict) for r in rows]
    bad = [_s7_run(0.9, 40.0), _s7_run(0.1, 40.0), _s7_run(0.95, 10.0), _s7_run(0.05, 10.0)]
    rows = F.s7_rows(bad, s)
    assert all(r.verdict == DIFFERS for r in rows), [(r.quantity, r.verdict) for r in rows]


# ------------------------------------------------------------------------------- the page
def test_render_lists_verdicts_sizes_and_a_gof_column():
    rows = T.fig2a_rows(
        {
            (g, 1.5): _fit({"power_law": 1.0, "wrw": 0.0, "exponential": 0.0})
            for g in (0.7, 1.0, 1.4)
        },
        _sizes(),
    )
    sec = Section("Transport", rows=rows, sizes=_sizes())
    page = render([sec], quick=False)
    assert "goodness of fit" in page
    assert "1 agrees, 2 differs, 0 inconclusive at this size" in page
    assert "n = 400, t_end = 20000" in page
    for line in page.splitlines():
        if line.startswith("| Fig. 2a"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            assert cells[5].strip("*").split(" (")[0].strip("*") in VERDICTS, cells


@pytest.mark.parametrize("name", MODULES)
def test_every_report_module_has_what_run_all_reads(name):
    """``run_all`` calls ``make(out, quick)`` of each module of ``MODULES`` and reads its
    ``SIZES[mode_of(quick)]``; ``--quick`` must then run other (smaller) sizes than ``--full``."""
    module = importlib.import_module(f"chaosfil.reproduce.{name}")
    assert list(inspect.signature(module.make).parameters) == ["out", "quick"]
    quick, full = (module.SIZES[mode_of(q)] for q in (True, False))
    assert dataclasses.is_dataclass(quick) and type(quick) is type(full) and quick != full


def test_s6_rows_without_any_wrw_tier_are_inconclusive():
    s = _sizes()
    no_wrw = SimpleNamespace(
        best="power_law",
        best_candidate="power_law",
        weights={"power_law": 1.0, "exponential": 0.0},
        family_weights={"power_law": 1.0, "exponential": 0.0},
        n=100,
        degenerate=(),
        ks={"power_law": 0.01, "exponential": 0.2},
        p_value={"power_law": 0.6, "exponential": 0.0},
        n_boot_used={"power_law": 200, "exponential": 75},
        best_fits=True,
    )
    rows = T.s6_rows({(50, 2e4): no_wrw, (400, 1e5): no_wrw}, s)
    assert rows and all(r.verdict == INCONCLUSIVE for r in rows)


def test_sector_mass_without_far_filaments_is_inconclusive():
    rng = np.random.default_rng(6)
    ds = _dispersal([_gauss(1000, 1.0, rng)] * 2, 1.4)  # nobody beyond R_MIN
    m = D.sector_mass(ds)
    assert all(not e.finite for e in m.values())
    row = D.dispersal_rows({1.4: ds, 0.7: ds}, _fit_ds(), 1000)[0]
    assert row.verdict == INCONCLUSIVE


# ------------------------------------------------------------------- Fig. S6 ballistic tracks
def _s6_ensemble(rng, n: int = 60, n_ballistic: int = 3) -> T.Ensemble:
    """Exponential steps above 1.5 for most tracks; ``n_ballistic`` tracks with one flight of
    most of their path (as the tracks that run across the whole T)."""
    sizes = _sizes(s6_np=(20, n), s6_t=2e4, s6_tmax=1e5, gof_boot=20)
    steps = {}
    for t in (sizes.s6_t, sizes.s6_tmax):
        per = []
        for m in range(n):
            s = 1.5 + rng.exponential(2.0, size=int(t / 200))
            if m < n_ballistic:
                s = np.append(s, 40.0 * s.sum())
            per.append(s)
        steps[(sizes.s6_factor, t)] = per
    return T.Ensemble(1.0, 0.0, n, 1e5, 1e-10, 0.2, None, steps=steps)


def test_s6_ballistic_tracks_found_and_dropped(rng):
    ens = _s6_ensemble(rng)
    sizes = _sizes(s6_np=(20, 60), s6_t=2e4, s6_tmax=1e5, gof_boot=20)
    mask = T.ballistic_members(ens, sizes.s6_factor, 2e4)
    np.testing.assert_array_equal(np.nonzero(mask)[0], [0, 1, 2])
    kept = T.pooled_steps(ens, sizes.s6_factor, 60, 2e4, keep=~mask)
    assert kept.size == sum(s.size for s in ens.steps[(sizes.s6_factor, 2e4)][3:])
    assert kept.max() < min(s.max() for s in ens.steps[(sizes.s6_factor, 2e4)][:3])
    with_b = T.s6_fits(ens, sizes)
    without = T.s6_fits(ens, sizes, drop_ballistic=True)
    assert set(with_b) == set(without) == {(20, 2e4), (60, 2e4), (60, 1e5)}
    assert without[(60, 2e4)].n < with_b[(60, 2e4)].n
    text = T.s6_ballistic_text(ens, sizes, with_b, without)
    row = next(ln for ln in text.splitlines() if ln.startswith("| 60, 20000 |"))
    assert row.split("|")[2].strip() == "3"
    assert row.split("|")[3].strip().startswith("3/")
