"""The report's criterion objects: each verdict follows from the interval and flips with it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chaosfil.reproduce.criteria import (
    AGREES,
    DIFFERS,
    INCONCLUSIVE,
    Best,
    Bracket,
    Contains,
    Each,
    Estimate,
    Interval,
    Ranking,
    Sign,
    Some,
    Threshold,
    combine,
    difference,
    slope,
    spread,
    wilson,
)


def E(lo: float, hi: float, n: int | None = None) -> Estimate:
    return Estimate(0.5 * (lo + hi), lo, hi, n)


def test_interval_inside_outside_across():
    c = Interval(1.0, 2.0)
    assert c.verdict(E(1.2, 1.8)) == AGREES
    assert c.verdict(E(2.1, 2.3)) == DIFFERS
    assert c.verdict(E(0.5, 0.9)) == DIFFERS
    assert c.verdict(E(1.9, 2.1)) == INCONCLUSIVE
    assert c.verdict(Estimate(1.5)) == AGREES  # a value without an interval
    assert c.verdict(Estimate(float("nan"))) == INCONCLUSIVE
    assert "(1, 2)" in c.describe()


def test_bracket_near_a_switch():
    inf, nan = math.inf, math.nan
    c = Bracket(1.15, 0.1)
    assert c.verdict(Estimate(1.15, 1.1, 1.2)) == AGREES
    assert c.verdict(Estimate(nan, 1.3, inf)) == DIFFERS  # settled A above the window
    assert c.verdict(Estimate(nan, 1.25, inf)) == DIFFERS  # at its edge
    assert c.verdict(Estimate(nan, -inf, 1.0)) == DIFFERS  # settled B below it
    assert c.verdict(Estimate(1.1, 1.0, 1.2)) == INCONCLUSIVE  # wider than the window
    assert c.verdict(Estimate(nan, 1.2, inf)) == INCONCLUSIVE
    assert c.verdict(Estimate(nan, -inf, inf)) == INCONCLUSIVE
    assert c.verdict(Estimate(1.15, 1.2, 1.1)) == INCONCLUSIVE, "interleaved states"
    assert c.verdict(Estimate(1.15, 1.4, 0.9)) == DIFFERS, "interleaved beyond the window"
    assert c.verdict(Estimate(1.15, nan, 1.2)) == INCONCLUSIVE
    assert Bracket(1.15, 0.1, min_n=40).verdict(Estimate(1.15, 1.1, 1.2, n=39)) == INCONCLUSIVE
    assert "1.15 ± 0.1" in c.describe()


def test_min_n_turns_any_verdict_inconclusive():
    c = Interval(1.0, 2.0, min_n=40)
    assert c.verdict(E(1.2, 1.8, n=39)) == INCONCLUSIVE
    assert c.verdict(E(1.2, 1.8, n=40)) == AGREES
    assert c.verdict(E(2.2, 2.8, n=40)) == DIFFERS
    assert "n ≥ 40" in c.describe()


def test_threshold_and_sign_both_sides():
    assert Threshold(1.8).verdict(E(1.85, 1.95)) == AGREES
    assert Threshold(1.8).verdict(E(1.6, 1.75)) == DIFFERS
    assert Threshold(1.8).verdict(E(1.75, 1.85)) == INCONCLUSIVE
    below = Threshold(0.5, above=False)
    assert below.verdict(E(0.1, 0.4)) == AGREES
    assert below.verdict(E(0.6, 0.9)) == DIFFERS
    assert Sign(True).verdict(E(0.1, 0.2)) == AGREES
    assert Sign(True).verdict(E(-0.2, -0.1)) == DIFFERS
    assert Sign(False).verdict(E(-0.2, -0.1)) == AGREES
    assert Sign(False).verdict(E(-0.1, 0.1)) == INCONCLUSIVE


def test_contains_with_width_limit():
    c = Contains(2.0, max_width=0.5)
    assert c.verdict(E(1.9, 2.1)) == AGREES
    assert c.verdict(E(2.1, 2.3)) == DIFFERS
    assert c.verdict(E(1.0, 3.0)) == INCONCLUSIVE  # contains 2 but too wide to tell


def test_ranking_groups():
    ours = {"a": E(1.0, 1.2), "b": E(0.9, 1.1), "c": E(0.1, 0.3)}
    c = Ranking((("a", "b"), "c"))
    assert c.verdict(ours) == AGREES
    flipped = {**ours, "c": E(1.5, 1.7)}
    assert c.verdict(flipped) == DIFFERS
    assert "reversed" in c.explain(flipped)
    touching = {**ours, "c": E(1.0, 1.05)}
    assert c.verdict(touching) == INCONCLUSIVE
    assert "overlapping" in c.explain(touching)
    # consecutive groups only: a strictly increasing sequence of exact values
    seq = {k: Estimate(v) for k, v in zip("pqr", (3.0, 2.0, 1.0), strict=True)}
    assert Ranking(("p", "q", "r")).verdict(seq) == AGREES
    assert Ranking(("r", "q", "p")).verdict(seq) == DIFFERS


def test_best_model():
    c = Best("wrw", strong=0.9)
    assert c.verdict({"wrw": 0.95, "power_law": 0.05}) == AGREES
    assert c.verdict({"wrw": 0.04, "power_law": 0.96}) == DIFFERS
    assert c.verdict({"wrw": 0.6, "power_law": 0.4}) == INCONCLUSIVE
    assert Best(("wrw", "power_law")).verdict({"wrw": 0.0, "power_law": 1.0}) == AGREES


def test_each_and_combine():
    c = Each(Interval(1.0, 2.0))
    assert c.verdict({"x": E(1.2, 1.4), "y": E(1.5, 1.6)}) == AGREES
    ours = {"x": E(1.2, 1.4), "y": E(2.5, 2.6), "z": E(1.9, 2.1)}
    assert c.verdict(ours) == DIFFERS
    assert c.explain(ours) == "differs at y; open at z"
    assert c.explain({"x": E(2.5, 2.6), "y": E(2.7, 2.8)}) == ""  # all the same: nothing to add
    assert c.verdict({"x": E(1.2, 1.4), "z": E(1.9, 2.1)}) == INCONCLUSIVE
    assert combine([]) == INCONCLUSIVE


def test_some_is_an_existence_claim():
    c = Some(Interval(1.0, 2.0), label="point ")
    ours = {"x": E(2.5, 2.6), "y": E(1.5, 1.6), "z": E(1.9, 2.1)}
    assert c.verdict(ours) == AGREES, "one item inside is enough"
    assert c.explain(ours) == "agrees at point y"
    assert c.verdict({"x": E(2.5, 2.6), "z": E(1.9, 2.1)}) == INCONCLUSIVE
    assert c.verdict({"x": E(2.5, 2.6), "w": E(0.1, 0.2)}) == DIFFERS
    assert c.explain({"x": E(2.5, 2.6)}) == ""
    assert c.verdict({}) == INCONCLUSIVE, "nothing measured settles nothing"


def test_wilson_interval_matches_closed_form_and_covers():
    e = wilson(4, 4)
    # Wilson lower bound for 4/4: n / (n + z^2)
    assert e.lo == pytest.approx(4 / (4 + 1.96**2), rel=1e-12)
    assert e.hi == pytest.approx(1.0)
    # coverage over many binomial draws is near 95 %
    rng = np.random.default_rng(1)
    p, n = 0.3, 50
    hits = [wilson(k, n) for k in rng.binomial(n, p, 4000)]
    cover = np.mean([h.lo <= p <= h.hi for h in hits])
    assert 0.93 < cover < 0.97, cover


def test_slope_difference_spread():
    x = [0.0, 1.0, 2.0]
    ests = [Estimate.from_se(v, 0.1, k=1.96) for v in (1.0, 2.0, 3.0)]
    s = slope(x, ests)
    assert s.value == pytest.approx(1.0)
    # OLS slope se = sqrt(sum dx^2 s^2) / sum dx^2 = 0.1 / sqrt(2)
    assert (s.hi - s.lo) / (2 * 1.96) == pytest.approx(0.1 / math.sqrt(2), rel=1e-9)
    d = difference(ests[2], ests[0])
    assert d.value == pytest.approx(2.0)
    assert (d.hi - d.lo) / (2 * 1.96) == pytest.approx(0.1 * math.sqrt(2), rel=1e-9)
    sp = spread(np.linspace(0, 1, 1001))
    assert sp.value == pytest.approx(0.5) and sp.lo == pytest.approx(0.025)
    assert sp.n == 1001


def test_wilson_refuses_impossible_counts():
    for k, n in ((-1, 5), (6, 5), (1.5, 5), (True, 5), (1, 2.0)):
        with pytest.raises(ValueError, match="wilson"):
            wilson(k, n)
    assert math.isnan(wilson(0, 0).value)
    assert wilson(np.int64(3), np.int64(4)).value == 0.75


def test_slope_needs_two_distinct_x():
    e = Estimate(1.0, 0.9, 1.1)
    with pytest.raises(ValueError, match="two distinct"):
        slope([1.0, 1.0], [e, e])
    with pytest.raises(ValueError, match="x values for"):
        slope([1.0, 2.0], [e])
    # closed form: y = 2 x exactly, intervals +-0.1 -> se of the slope from propagation
    b = slope([0.0, 1.0, 2.0], [Estimate(2.0 * x, 2.0 * x - 0.1, 2.0 * x + 0.1) for x in (0, 1, 2)])
    assert b.value == pytest.approx(2.0)
    se = (0.2 / (2 * 1.96)) * math.sqrt(2.0) / 2.0
    assert b.interval == pytest.approx((2.0 - 1.96 * se, 2.0 + 1.96 * se))


def test_contains_does_not_judge_a_value_without_an_interval():
    c = Contains(1.0)
    assert c.verdict(Estimate(1.3)) == INCONCLUSIVE
    assert c.verdict(Estimate(1.0)) == INCONCLUSIVE
    assert c.verdict(Estimate(1.3, 1.2, 1.4)) == DIFFERS
    assert c.verdict(Estimate(1.1, 0.9, 1.2)) == AGREES
