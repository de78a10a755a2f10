"""``chaosfil.reproduce.flexible`` at tiny size: robust properties and the files it writes.

Run time ~15-25 s, most of it numba compilation of the flexible kernels.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from chaosfil.reproduce import flexible as F
from chaosfil.reproduce.criteria import VERDICTS
from chaosfil.reproduce.video_cases import VIDEO_CASES

#: Tiny sizes: coarse grid, two filaments, short tracks (times in L/U0).
TINY = F.Sizes(
    n=41,
    video_t_end=100.0,
    video_members=2,
    video_dt_sample=0.5,
    video_window=(2.0, 20.0),
    shape_span=5.0,
    shape_t_end=20.0,
    s2a_t_end=20.0,
    s7_members=4,
    s7_t_end=20.0,
    s7_times=(0.1, 10.0, 20.0),
    s2a_scan=4,
)


@pytest.fixture(scope="module")
def two_cases() -> list[F.VideoResult]:
    cases = [c for c in VIDEO_CASES if c.name in ("trapped", "ballistic_x")]
    return F.run_videos(TINY, cases)


def test_trapped_stays_ballistic_x_travels_along_an_axis(two_cases):
    """Over the second half of the tracks (t = 50-100, after the initial meandering, which at
    this coarse grid can carry a trapped filament a few W first): trapped (gamma 1.2, eta 1000)
    stays within 0.5 W of its mean position; ballistic along x (gamma 1, eta 50) goes several W
    along an axis (small perpendicular component)."""
    trapped, ballistic = two_cases
    for r in two_cases:
        assert (r.tracks.status.values <= 1).all(), list(r.tracks.message.values)
    h = trapped.tracks.sizes["time"] // 2
    W = 1.0 / trapped.case.gamma
    x, y = trapped.tracks.x.values[:, h:] / W, trapped.tracks.y.values[:, h:] / W
    exc = np.hypot(x - x.mean(1, keepdims=True), y - y.mean(1, keepdims=True)).max(1)
    print("trapped: excursion over t = 50-100 (W)", exc, "states", trapped.states.state.values)
    assert np.all(exc < 0.5)
    W = 1.0 / ballistic.case.gamma
    dx = np.abs(ballistic.tracks.x.values[:, -1] - ballistic.tracks.x.values[:, h]) / W
    dy = np.abs(ballistic.tracks.y.values[:, -1] - ballistic.tracks.y.values[:, h]) / W
    print("ballistic_x: displacement over t = 50-100 (W)", dx, dy, "nu", ballistic.nu)
    assert np.all(np.hypot(dx, dy) > 5.0)
    assert np.all(np.minimum(dx, dy) / np.maximum(dx, dy) < 0.2)
    assert ballistic.nu.nu > 1.6 and trapped.nu.nu < 1.0


def test_shape_rerun_reproduces_member_0(two_cases):
    """The keep_shapes rerun of member 0 starts from its first sample and repeats its track."""
    for r in two_cases:
        k = r.shapes.sizes["time"]
        np.testing.assert_allclose(r.shapes.x.values[0], r.tracks.x.values[0, :k], atol=1e-12)
        np.testing.assert_allclose(r.shapes.y.values[0], r.tracks.y.values[0, :k], atol=1e-12)
        assert r.shapes.shape_x.shape == (1, k, TINY.n)


def _synthetic(dx: np.ndarray, dy: np.ndarray) -> xr.Dataset:
    t = np.array([0.0, 1.0])
    x = np.column_stack([np.zeros_like(dx), dx])
    y = np.column_stack([np.zeros_like(dy), dy])
    return xr.Dataset(
        {"x": (("member", "time"), x), "y": (("member", "time"), y)}, coords={"time": t}
    )


def test_direction_fractions():
    """Displacements along diagonals count as diagonal, along axes as axis, short ones not."""
    r = 10.0
    diag = _synthetic(np.array([r, -r, r, 0.1]), np.array([r, r, -r * 1.2, 0.0]))
    f = F.direction_fractions(diag, gamma=1.0, t=1.0)
    assert f["moved"] == 3 and f["diagonal"] == 1.0
    axis = _synthetic(np.array([r, 0.0, -r, 0.3 * r]), np.array([0.2 * r, -r, 0.0, r]))
    f = F.direction_fractions(axis, gamma=2.0, t=1.0)  # W = 0.5: r = 20 W
    assert f["moved"] == 4 and f["diagonal"] == 0.0


def test_make_writes_figures_and_rows(tmp_path: Path, monkeypatch):
    """``make`` at tiny size writes its three PNGs and one row per quantity."""
    monkeypatch.setitem(F.SIZES, "quick", dataclasses.replace(TINY))
    sec = F.make(tmp_path, quick=True)
    assert sec.figures == ["flexible_videos.png", "flexible_figS2a.png", "flexible_figS7.png"]
    for name in sec.figures:
        assert (tmp_path / name).stat().st_size > 10_000
    # videos (+1 direction row per ballistic case), S2a (2), S7 (4 directions + 2 fronts)
    assert len(sec.rows) == len(VIDEO_CASES) + 2 + 2 + 4 + 2
    assert all(r.verdict in VERDICTS for r in sec.rows)
    assert sec.sizes == TINY
