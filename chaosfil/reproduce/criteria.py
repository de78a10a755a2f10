"""Paper-vs-ours criteria of the report: one verdict rule per kind of claim.

Every row of the report compares a measured quantity (with its uncertainty) to what the paper
states, through one criterion object with ``verdict(ours) -> str`` and ``describe() -> str``.
The verdict is one of :data:`VERDICTS`:

* ``agrees`` — the uncertainty interval of ours satisfies the claim everywhere;
* ``differs`` — it violates the claim everywhere;
* ``inconclusive at this size`` — it straddles the claim's boundary, or the sample is smaller
  than the criterion's stated minimum, or the value is not finite.

Measured values are :class:`Estimate` objects (a value with an optional interval ``[lo, hi]``,
e.g. a 95 % bootstrap interval, ±2 standard errors, or a Wilson interval of a fraction) or,
for :class:`Ranking`, :class:`Best`, :class:`Each` and :class:`Some`, mappings of them. One
criterion class per kind of claim: :class:`Interval`, :class:`Threshold`, :class:`Sign`,
:class:`Contains`, :class:`Ranking`, :class:`Best`, :class:`Each` (a claim about every item),
:class:`Some` (a claim that some item exists; its items' intervals must carry the correction
for testing many, e.g. :func:`wilson` with a larger ``z``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "AGREES",
    "DIFFERS",
    "INCONCLUSIVE",
    "VERDICTS",
    "Estimate",
    "Criterion",
    "Interval",
    "Bracket",
    "Threshold",
    "Sign",
    "Contains",
    "Ranking",
    "Best",
    "Each",
    "Some",
    "wilson",
    "combine",
    "show",
    "slope",
    "difference",
    "spread",
]

AGREES = "agrees"
DIFFERS = "differs"
INCONCLUSIVE = "inconclusive at this size"
#: The only verdicts a row may carry.
VERDICTS: tuple[str, ...] = (AGREES, DIFFERS, INCONCLUSIVE)


def _num(x: float, fmt: str) -> str:
    if x is None or not math.isfinite(x):
        return "nan" if x is None or math.isnan(x) else ("∞" if x > 0 else "−∞")
    return format(x, fmt)


@dataclass(frozen=True)
class Estimate:
    """A measured value with its uncertainty interval.

    Attributes
    ----------
    value
        Point estimate (units of the quantity).
    lo, hi
        Uncertainty interval (same units); ``None`` for a value without one (a single
        trajectory, an exact count).
    n
        Sample size behind it (tracks, members, steps...), checked against a criterion's
        ``min_n``; ``None`` if not applicable.
    fmt
        Format of the numbers in the report.
    """

    value: float
    lo: float | None = None
    hi: float | None = None
    n: int | None = None
    fmt: str = ".2f"

    @property
    def interval(self) -> tuple[float, float]:
        """``(lo, hi)``, or ``(value, value)`` for a value without an interval."""
        lo = self.value if self.lo is None else self.lo
        hi = self.value if self.hi is None else self.hi
        return float(lo), float(hi)

    @property
    def finite(self) -> bool:
        """Value and interval are finite numbers."""
        return all(math.isfinite(v) for v in (self.value, *self.interval))

    def __str__(self) -> str:
        s = _num(self.value, self.fmt)
        if self.lo is not None and self.hi is not None:
            s += f" [{_num(self.lo, self.fmt)}, {_num(self.hi, self.fmt)}]"
        return s

    @classmethod
    def from_se(
        cls, value: float, se: float, n: int | None = None, k: float = 2.0, fmt: str = ".2f"
    ) -> Estimate:
        """``value ± k se`` (default two standard errors, ~95 %)."""
        return cls(float(value), float(value - k * se), float(value + k * se), n, fmt)


def wilson(k: int, n: int, z: float = 1.96) -> Estimate:
    """Fraction ``k/n`` with its 95 % Wilson score interval (``n`` the sample size; ``n = 0``
    gives NaN, which every criterion reads as inconclusive). ``ValueError`` unless
    ``0 <= k <= n`` are integers."""
    if not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in (k, n)):
        raise ValueError(f"wilson: k and n must be integers, got k={k!r}, n={n!r}")
    if not 0 <= k <= n:
        raise ValueError(f"wilson: need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return Estimate(float("nan"), float("nan"), float("nan"), n)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return Estimate(p, max(0.0, c - h), min(1.0, c + h), n)


def _se(e: Estimate) -> float:
    """Standard error read from an interval taken as a Gaussian 95 % interval (0 if none)."""
    lo, hi = e.interval
    return (hi - lo) / (2 * 1.96)


def slope(x: Sequence[float], ests: Sequence[Estimate]) -> Estimate:
    """Least-squares slope of the estimates against ``x``, with a 95 % interval propagated
    from their own intervals (read as independent Gaussian 95 % intervals; points without
    an interval count as exact, so the slope of exact values has no interval)."""
    xs = [float(v) for v in x]
    if len(xs) != len(ests):
        raise ValueError(f"slope: {len(xs)} x values for {len(ests)} estimates")
    if len(set(xs)) < 2:
        raise ValueError(f"slope: needs at least two distinct x values, got {xs}")
    ys = [e.value for e in ests]
    ss = [_se(e) for e in ests]
    xm, ym = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((a - xm) ** 2 for a in xs)
    b = sum((a - xm) * (y - ym) for a, y in zip(xs, ys, strict=True)) / sxx
    se = math.sqrt(sum((a - xm) ** 2 * s * s for a, s in zip(xs, ss, strict=True))) / sxx
    return Estimate(b, b - 1.96 * se, b + 1.96 * se, len(xs), fmt=".3f")


def difference(a: Estimate, b: Estimate) -> Estimate:
    """``a - b`` with the two 95 % intervals combined in quadrature (independent reading)."""
    se = math.hypot(_se(a), _se(b))
    d = a.value - b.value
    return Estimate(d, d - 1.96 * se, d + 1.96 * se, fmt=a.fmt)


def spread(values: Sequence[float], q: float = 0.95, fmt: str = ".2f") -> Estimate:
    """Median and central ``q`` range of a sample (the spread of values, not an error of the
    median); non-finite values are dropped, ``n`` counts the finite ones."""

    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return Estimate(float("nan"), float("nan"), float("nan"), 0, fmt)
    lo, med, hi = np.percentile(v, [50 * (1 - q), 50, 50 * (1 + q)])
    return Estimate(float(med), float(lo), float(hi), int(v.size), fmt)


def show(ours: Any) -> str:
    """How a measured value reads in the report (mappings as ``key: value; ...``)."""
    if isinstance(ours, Mapping):
        return "; ".join(f"{k}: {show(v)}" for k, v in ours.items())
    if isinstance(ours, float):
        return f"{ours:.2f}"
    return str(ours)


def combine(verdicts: Sequence[str]) -> str:
    """``differs`` if any differs, ``agrees`` if all agree (and there is one), else inconclusive."""
    if any(v == DIFFERS for v in verdicts):
        return DIFFERS
    if verdicts and all(v == AGREES for v in verdicts):
        return AGREES
    return INCONCLUSIVE


class Criterion:
    """Base class: a rule turning a measured value into one of :data:`VERDICTS`."""

    min_n: int | None = None

    def verdict(self, ours: Any) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def explain(self, ours: Any) -> str:
        """Which parts decided the verdict (empty unless the criterion has parts)."""
        return ""

    def _too_small(self, est: Estimate) -> bool:
        return (not est.finite) or (
            self.min_n is not None and est.n is not None and est.n < self.min_n
        )

    def _size_text(self) -> str:
        return f" (needs n ≥ {self.min_n})" if self.min_n is not None else ""


@dataclass(frozen=True)
class Interval(Criterion):
    """The paper's claim is a range ``lo < x < hi``: ours' interval inside it agrees, disjoint
    from it differs, across a boundary is inconclusive."""

    lo: float
    hi: float
    fmt: str = "g"
    min_n: int | None = None
    label: str = ""

    def verdict(self, ours: Estimate) -> str:
        if self._too_small(ours):
            return INCONCLUSIVE
        a, b = ours.interval
        if self.lo < a and b < self.hi:
            return AGREES
        if b <= self.lo or a >= self.hi:
            return DIFFERS
        return INCONCLUSIVE

    def describe(self) -> str:
        if self.label:
            return self.label + self._size_text()
        lo = _num(self.lo, self.fmt)
        hi = _num(self.hi, self.fmt)
        return f"in ({lo}, {hi}), whole interval" + self._size_text()


@dataclass(frozen=True)
class Bracket(Criterion):
    """The paper's claim is a switch between two states near ``center``: state A below, state
    B above. Ours is a bracket ``lo, hi`` (:class:`Estimate`): ``lo`` the largest coordinate
    settled in A, ``hi`` the smallest settled in B (``-inf``, ``inf``: none settled; ``lo >
    hi`` when the states interleave). Agrees when ``center - near < lo < hi < center +
    near``; differs when a settled point lies on the wrong side of that window (``lo >=
    center + near`` or ``hi <= center - near``); otherwise inconclusive, as with a NaN bound."""

    center: float
    near: float
    fmt: str = "g"
    min_n: int | None = None

    def verdict(self, ours: Estimate) -> str:
        lo, hi = float(ours.lo), float(ours.hi)  # type: ignore[arg-type]
        small = self.min_n is not None and ours.n is not None and ours.n < self.min_n
        if math.isnan(lo) or math.isnan(hi) or small:
            return INCONCLUSIVE
        a, b = self.center - self.near, self.center + self.near
        if lo >= b or hi <= a:
            return DIFFERS
        if a < lo < hi < b:
            return AGREES
        return INCONCLUSIVE

    def describe(self) -> str:
        c, d = _num(self.center, self.fmt), _num(self.near, self.fmt)
        return f"bracket within {c} ± {d}; a settled point beyond it on the wrong side differs" + (
            self._size_text()
        )


@dataclass(frozen=True)
class Threshold(Criterion):
    """One-sided claim ``x > value`` (``above``) or ``x < value``: ours' whole interval on the
    claimed side agrees, on the other side differs, across it is inconclusive."""

    value: float
    above: bool = True
    fmt: str = "g"
    min_n: int | None = None

    def verdict(self, ours: Estimate) -> str:
        if self._too_small(ours):
            return INCONCLUSIVE
        a, b = ours.interval
        lo, hi = (a, b) if self.above else (-b, -a)
        t = self.value if self.above else -self.value
        if lo > t:
            return AGREES
        if hi <= t:
            return DIFFERS
        return INCONCLUSIVE

    def describe(self) -> str:
        return (
            f"{'>' if self.above else '<'} {_num(self.value, self.fmt)}, whole interval"
            + self._size_text()
        )


@dataclass(frozen=True)
class Sign(Criterion):
    """A difference or slope has the claimed sign: its interval excludes 0 on that side."""

    positive: bool = True
    min_n: int | None = None

    def verdict(self, ours: Estimate) -> str:
        return Threshold(0.0, self.positive, min_n=self.min_n).verdict(ours)

    def describe(self) -> str:
        return f"{'> 0' if self.positive else '< 0'}, whole interval" + self._size_text()


@dataclass(frozen=True)
class Contains(Criterion):
    """The paper gives a number: ours' interval (uncertainty or spread) contains it.

    ``max_width``: an interval wider than this cannot tell (inconclusive), so that agreement
    is never claimed from a uselessly wide interval. A value without an interval (``lo`` or
    ``hi`` ``None``) cannot be said to differ or agree: inconclusive.
    """

    value: float
    max_width: float | None = None
    fmt: str = "g"
    min_n: int | None = None

    def verdict(self, ours: Estimate) -> str:
        if self._too_small(ours) or ours.lo is None or ours.hi is None:
            return INCONCLUSIVE
        a, b = ours.interval
        if not a <= self.value <= b:
            return DIFFERS
        if self.max_width is not None and b - a > self.max_width:
            return INCONCLUSIVE
        return AGREES

    def describe(self) -> str:
        w = f", width ≤ {_num(self.max_width, 'g')}" if self.max_width is not None else ""
        return f"interval contains {_num(self.value, self.fmt)}{w}" + self._size_text()


@dataclass(frozen=True)
class Ranking(Criterion):
    """Groups of quantities are ordered, largest first: every item of a group exceeds every
    item of the next group.

    A pair is resolved when the intervals do not overlap: all pairs in the claimed order
    agrees; any pair in the opposite order differs; otherwise inconclusive. ``order`` holds
    groups (tuples of keys of ``ours``) or single keys.
    """

    order: tuple[Any, ...]
    min_n: int | None = None

    def _groups(self) -> list[tuple[Any, ...]]:
        return [g if isinstance(g, tuple) else (g,) for g in self.order]

    def _pairs(self, ours: Mapping[Any, Estimate]) -> list[tuple[Any, Any, str]]:
        out = []
        gs = self._groups()
        for ga, gb in zip(gs[:-1], gs[1:], strict=True):
            for a in ga:
                for b in gb:
                    ea, eb = ours[a], ours[b]
                    if self._too_small(ea) or self._too_small(eb):
                        v = INCONCLUSIVE
                    elif ea.interval[0] > eb.interval[1]:
                        v = AGREES
                    elif ea.interval[1] < eb.interval[0]:
                        v = DIFFERS
                    else:
                        v = INCONCLUSIVE
                    out.append((a, b, v))
        return out

    def verdict(self, ours: Mapping[Any, Estimate]) -> str:
        return combine([v for _, _, v in self._pairs(ours)])

    def explain(self, ours: Mapping[Any, Estimate]) -> str:
        bad = [f"{a} < {b}" for a, b, v in self._pairs(ours) if v == DIFFERS]
        open_ = [f"{a} vs {b}" for a, b, v in self._pairs(ours) if v == INCONCLUSIVE]
        parts = ([f"reversed: {', '.join(bad)}"] if bad else []) + (
            [f"overlapping: {', '.join(open_)}"] if open_ else []
        )
        return "; ".join(parts)

    def describe(self) -> str:
        txt = " > ".join(
            "{" + ", ".join(map(str, g)) + "}" if len(g) > 1 else str(g[0]) for g in self._groups()
        )
        return f"{txt}, intervals disjoint" + self._size_text()


@dataclass(frozen=True)
class Best(Criterion):
    """Model selection: the expected family has the largest Akaike weight and at least
    ``strong``; another family with weight ``>= strong`` differs; otherwise inconclusive.

    ``ours`` maps family -> summed Akaike weight; ``expected`` is one family or a tuple of
    acceptable ones.
    """

    expected: Any
    strong: float = 0.9

    def _ok(self) -> tuple[str, ...]:
        return self.expected if isinstance(self.expected, tuple) else (self.expected,)

    def verdict(self, ours: Mapping[str, float]) -> str:
        if not ours or not all(math.isfinite(w) for w in ours.values()):
            return INCONCLUSIVE
        best = max(ours, key=ours.get)
        if ours[best] >= self.strong:
            return AGREES if best in self._ok() else DIFFERS
        return INCONCLUSIVE

    def describe(self) -> str:
        return f"best family {' or '.join(self._ok())} with Akaike weight ≥ {self.strong:g}"


@dataclass(frozen=True)
class Each(Criterion):
    """``criterion`` applied to every item of a mapping (keys name the items): ``differs`` if
    any item differs, ``agrees`` if all agree, otherwise inconclusive."""

    criterion: Criterion
    label: str = ""

    def verdict(self, ours: Mapping[Any, Any]) -> str:
        return combine([self.criterion.verdict(v) for v in ours.values()])

    def explain(self, ours: Mapping[Any, Any]) -> str:
        by: dict[str, list[str]] = {}
        for k, v in ours.items():
            by.setdefault(self.criterion.verdict(v), []).append(str(k))
        parts = [
            f"{word} at {self.label}{', '.join(by[name])}"
            for name, word in ((DIFFERS, "differs"), (INCONCLUSIVE, "open"))
            if name in by and len(by) > 1
        ]
        return "; ".join(parts)

    def describe(self) -> str:
        return f"each: {self.criterion.describe()}"


@dataclass(frozen=True)
class Some(Criterion):
    """An existence claim ("at some point ..."): ``criterion`` applied to every item of a
    mapping (keys name the items): ``agrees`` if any item agrees, ``differs`` if every item
    differs (and there is one), otherwise inconclusive."""

    criterion: Criterion
    label: str = ""

    def verdict(self, ours: Mapping[Any, Any]) -> str:
        verdicts = [self.criterion.verdict(v) for v in ours.values()]
        if AGREES in verdicts:
            return AGREES
        if verdicts and all(v == DIFFERS for v in verdicts):
            return DIFFERS
        return INCONCLUSIVE

    def explain(self, ours: Mapping[Any, Any]) -> str:
        hits = [str(k) for k, v in ours.items() if self.criterion.verdict(v) == AGREES]
        return f"agrees at {self.label}{', '.join(hits)}" if hits else ""

    def describe(self) -> str:
        return f"some item: {self.criterion.describe()}"
