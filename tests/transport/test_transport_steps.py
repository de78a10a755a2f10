"""Turning points and step lengths on hand-built tracks whose turning points are known.

Every expected index below is derived by hand from the rule quoted in chaosfil.transport.steps:
extrema of x and of y separately (plateau -> last sample), drop the earlier extremum of any
neighbouring pair closer than l_min (2-D distance), merge with start and end.
"""

import numpy as np
import pytest
import xarray as xr

from chaosfil.transport import step_lengths, turning_points


def _path(*corners, n=10):
    """Piecewise-linear track through ``corners`` with ``n`` samples per segment.

    Returns x, y and the sample index of each corner."""
    xs, ys, idx = [corners[0][0]], [corners[0][1]], [0]
    for (x0, y0), (x1, y1) in zip(corners[:-1], corners[1:], strict=True):
        s = np.arange(1, n + 1) / n
        xs.extend(x0 + s * (x1 - x0))
        ys.extend(y0 + s * (y1 - y0))
        idx.append(len(xs) - 1)
    return np.array(xs), np.array(ys), idx


def test_zigzag_turning_points_are_the_apexes():
    # x zig-zags 0 -> 5 -> 0 -> 5 -> 0 while y rises slowly: x apexes are the turning points;
    # y is monotone (no y extrema).
    x, y, c = _path((0, 0), (5, 1), (0, 2), (5, 3), (0, 4))
    tp = turning_points(x, y, l_min=1.0)
    assert tp.tolist() == c, f"zig-zag turning points {tp.tolist()} != corners {c}"
    l = step_lengths(x, y, l_min=1.0)
    np.testing.assert_allclose(
        l, np.hypot(5, 1), rtol=1e-12, err_msg="zig-zag steps must all be |(5, 1)|"
    )


def test_staircase_has_no_turning_points_inside():
    # Neither coordinate ever reverses: the whole staircase is one step (start to end).
    x, y, c = _path((0, 0), (2, 0), (2, 2), (4, 2), (4, 4), (6, 4))
    tp = turning_points(x, y, l_min=0.5)
    assert tp.tolist() == [0, x.size - 1], f"staircase: expected only ends, got {tp.tolist()}"
    np.testing.assert_allclose(
        step_lengths(x, y, l_min=0.5),
        [np.hypot(6, 4)],
        rtol=1e-12,
        err_msg="staircase: one straight step start->end",
    )


def test_snake_path_plateau_extremum_is_its_last_sample():
    # right 10, up 3, left 10, up 3, right 10: x has plateaus at x=10 and x=0 (the vertical
    # moves); each counts once, at its last sample = the corner where x starts to reverse.
    x, y, c = _path((0, 0), (10, 0), (10, 3), (0, 3), (0, 6), (10, 6))
    tp = turning_points(x, y, l_min=1.0)
    assert tp.tolist() == [0, c[2], c[4], c[5]], f"snake: got {tp.tolist()}, corners {c}"
    np.testing.assert_allclose(
        step_lengths(x, y, l_min=1.0),
        [np.hypot(10, 3), np.hypot(10, 3), 10.0],
        rtol=1e-12,
        err_msg="snake: steps between plateau ends",
    )


def test_small_wiggle_leading_extremum_dropped():
    # x: 0 -> 5 (A) -> 4.8 (B) -> 10 (C) -> 0. |AB| = 0.2 < l_min: A (the leading/earlier one)
    # is discarded; |BC| = 5.2 >= l_min keeps B; C is the last x extremum and is kept.
    x, y, c = _path((0, 0), (5, 0), (4.8, 0), (10, 0), (0, 0))
    tp = turning_points(x, y, l_min=1.0)
    assert c[1] not in tp, f"leading wiggle extremum A={c[1]} must be dropped, got {tp}"
    assert tp.tolist() == [0, c[2], c[3], c[4]], f"wiggle: got {tp.tolist()}"
    # with l_min below the wiggle size both wiggle extrema are turning points
    assert turning_points(x, y, l_min=0.1).tolist() == c, "l_min < wiggle keeps A and B"


def test_train_of_undulations_reduces_to_its_last_member():
    # An x run, then a y run of length 6 during which x undulates with amplitude 0.05 and
    # y-period 2W (W = 1): neighbouring x extrema are ~W = 1 apart (< l_min = 1.1 W), so the
    # whole train is represented by its last extremum (the reversal of x at the end).
    W = 1.0
    s = np.linspace(0, 6, 601)
    x = np.concatenate(
        [np.linspace(0, 5, 101)[:-1], 5 + 0.05 * np.sin(np.pi * s / W), np.linspace(5, 0, 101)[1:]]
    )
    y = np.concatenate([np.zeros(100), s, np.full(100, 6.0)])
    tp = turning_points(x, y, l_min=1.1 * W)
    d = np.diff(x)
    ext_x = [i for i in range(1, x.size - 1) if np.sign(d[i - 1]) * np.sign(d[i]) < 0]
    assert len(ext_x) >= 6, "construction must produce a train of x extrema"
    assert tp.tolist() == [0, ext_x[-1], x.size - 1], f"train: got {tp.tolist()}"


def test_distance_equal_to_l_min_is_kept():
    # "smaller than l_min" discards: a pair at exactly l_min keeps both.
    x, y, c = _path((0, 0), (2, 0), (1, 0), (3, 0))
    assert turning_points(x, y, l_min=1.0).tolist() == c, "distance == l_min must be kept"
    assert turning_points(x, y, l_min=1.0 + 1e-9).tolist() == [0, c[2], c[3]], (
        "distance just below l_min drops the leading extremum"
    )


def test_extremum_of_both_coordinates_counted_once():
    # the apex of a "V" in both x and y at the same sample
    x, y, c = _path((0, 0), (4, 4), (0, 8 - 8))
    tp = turning_points(x, y, l_min=1.0)
    assert tp.tolist() == [0, c[1], c[2]], f"shared extremum must appear once, got {tp}"


def test_step_lengths_on_dataset_pool_members_and_gamma_default():
    x, y, _ = _path((0, 0), (5, 1), (0, 2), (5, 3), (0, 4))
    ds = xr.Dataset(
        {
            "x": (("member", "time"), np.stack([x, 2 * x])),
            "y": (("member", "time"), np.stack([y, 2 * y])),
        },
        coords={"time": np.arange(x.size) * 0.1, "member": [0, 1]},
    )
    l = step_lengths(ds, gamma=1.0)  # l_min = 1.5 (the default 1.5 W)
    expected = np.r_[np.full(4, np.hypot(5, 1)), np.full(4, 2 * np.hypot(5, 1))]
    np.testing.assert_allclose(l, expected, rtol=1e-12, err_msg="pooled member by member")
    np.testing.assert_array_equal(step_lengths(ds, l_min=1.5), l, err_msg="gamma=1 -> 1.5")
    np.testing.assert_array_equal(
        step_lengths((x, y), l_min=1.1), l[:4], err_msg="(x, y) pair == x, y arrays"
    )


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"l_min": 0.0}, r"l_min must be > 0"),
        ({"l_min": -1.0}, r"l_min must be > 0"),
        ({"l_min": np.nan}, r"l_min must be a finite"),
        ({}, r"give l_min .* or gamma"),
        ({"l_min": 1.0, "gamma": 1.0}, r"either l_min or gamma"),
        ({"gamma": 0.0}, r"gamma must be > 0"),
    ],
)
def test_step_lengths_parameter_errors(kw, match):
    x = np.arange(5.0)
    with pytest.raises(ValueError, match=match):
        step_lengths(x, x, **kw)


def test_turning_points_input_errors():
    with pytest.raises(ValueError, match=r"x must contain only finite"):
        turning_points([0, np.nan, 1], [0, 1, 2], 1.0)
    with pytest.raises(ValueError, match=r"same length|one length"):
        turning_points([0, 1, 2], [0, 1], 1.0)
    with pytest.raises(ValueError, match=r"l_min must be > 0"):
        turning_points([0, 1, 2], [0, 1, 2], 0.0)
