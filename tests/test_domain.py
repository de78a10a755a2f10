"""Bounded arrays of vortices (``Scene(domain=BoundedArray(nx, ny))``): geometry, validation,
exits against independent oracles, member-split independence, and truncated tracks.

Oracles: the block edges against the flow's own separatrices (``u_x = 0`` on ``x = n W``); the
rigid exit time against a root of a cubic Hermite interpolant of the *unbounded* run's samples
with velocities from the numpy field of ``conftest`` (independent of heyoka's events); the
flexible exit time against the first step outside the block of the flexible solver's own
unbounded trajectory sampled at every step; transport statistics of a bounded result against
the same statistics of the tracks cut by hand.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import chaosfil as cf
from chaosfil import limits
from chaosfil.domain import EXITED, SIDES, BoundedArray, domain_from_dict, segment_exit
from chaosfil.ensemble import run_ensemble
from chaosfil.results import STATUS_WORDS
from chaosfil.scene import Scene

G = 1.0
FLOW = cf.CellularFlow(G)
SMALL = BoundedArray(2, 2)  # [-W, W]^2: members of the unit cell leave it within ~20 L/U0


# ------------------------------------------------------------------ geometry
@pytest.mark.parametrize("n", [1, 2, 3, 8, 9, 10])
def test_block_edges_lie_on_lattice_lines_and_hold_n_whole_vortices(n):
    gamma = 1.3
    flow = cf.CellularFlow(gamma)
    W = flow.W
    dom = BoundedArray(n, n + 1)
    e = dom.edges(flow)
    i0, i1, j0, j1 = dom.index_edges
    assert (i1 - i0, j1 - j0) == (n, n + 1)
    # the edges are separatrices of the flow: no normal velocity along them
    s = np.linspace(e[2], e[3], 17)
    for xe in e[:2]:
        u = flow.velocity(np.full_like(s, xe), s)[0]
        np.testing.assert_allclose(u, 0.0, atol=1e-12)
    # the vortex centres (k + 1/2) W inside the block: exactly n along x
    centres = (np.arange(-4 * n, 4 * n) + 0.5) * W
    assert np.count_nonzero((centres > e[0]) & (centres < e[1])) == n
    # centred on the origin for even counts, on the vortex [0, W] for odd counts
    cx, cy = dom.centre(flow)
    assert math.isclose(cx, 0.0 if n % 2 == 0 else W / 2, abs_tol=1e-15)
    assert math.isclose(cy, 0.0 if (n + 1) % 2 == 0 else W / 2, abs_tol=1e-15)


def test_default_is_the_experiments_9_by_9_array():
    dom = cf.BoundedArray()
    assert (dom.nx, dom.ny) == (9, 9)
    np.testing.assert_allclose(dom.edges(cf.CellularFlow(2.0)), [-2.0, 2.5, -2.0, 2.5])
    # the default RandomIC box, the unit cell [-W, W]^2, lies inside
    assert dom.contains(FLOW, [-1.0, 1.0], [-1.0, 1.0]).all()


def test_segment_exit_picks_the_first_edge_crossed():
    e = np.array([-1.0, 1.0, -1.0, 1.0])
    assert segment_exit(0.0, 0.0, 0.5, 0.5, e) == (-1, 0.0)
    assert segment_exit(0.0, 0.0, 2.0, 0.0, e) == (1, 0.5)
    assert segment_exit(0.0, 0.0, -3.0, 0.0, e) == (0, pytest.approx(1 / 3))
    assert segment_exit(0.0, 0.5, 0.0, 1.5, e) == (3, 0.5)
    assert segment_exit(0.0, 0.0, 0.0, -2.0, e) == (2, 0.5)
    # through a corner region: x reaches its edge at f = 0.5, y at f = 0.8 -> right
    assert segment_exit(0.0, 0.2, 2.0, 1.2, e)[0] == 1
    assert segment_exit(0.0, 0.0, np.nan, 0.0, e) == (-1, 0.0)


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize("key", ["nx", "ny"])
def test_counts_are_checked_with_name_range_and_value(key):
    lo, hi = limits.ARRAY_VORTICES
    BoundedArray(**{key: lo})
    BoundedArray(**{key: hi})
    for bad in (lo - 1, hi + 1, 9.0, True, "9", None):
        with pytest.raises(ValueError) as err:
            BoundedArray(**{key: bad})
        msg = str(err.value)
        assert f"domain.{key}" in msg and f"[{lo}, {hi}]" in msg and repr(bad) in msg, msg


@settings(max_examples=150, deadline=None)
@given(st.integers(-(10**6), 10**6), st.integers(-(10**6), 10**6))
def test_generated_counts_accepted_exactly_in_range(nx, ny):
    lo, hi = limits.ARRAY_VORTICES
    ok = lo <= nx <= hi and lo <= ny <= hi
    try:
        dom = BoundedArray(nx, ny)
    except ValueError as err:
        assert not ok, err
        bad = "nx" if not lo <= nx <= hi else "ny"
        assert f"domain.{bad} must be an integer in [{lo}, {hi}]" in str(err)
        assert "\n" not in str(err)
    else:
        assert ok and dom.to_dict() == {"kind": "bounded_array", "nx": nx, "ny": ny}


_JUNK = st.one_of(
    st.booleans(),
    st.text(max_size=4),
    st.floats(allow_nan=False),
    st.integers(),
    st.lists(st.integers(), max_size=2),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(["kind", "nx", "ny", "extra"]), _JUNK)
def test_generated_domain_tables_raise_value_error_naming_the_key(key, value):
    table = {"kind": "bounded_array", "nx": 3, "ny": 4, key: value}
    try:
        dom = domain_from_dict(table)
    except ValueError as err:
        msg = str(err)
        assert "\n" not in msg and "domain" in msg, msg
        assert key in msg, msg
    else:
        assert key in ("nx", "ny") and isinstance(value, int) and not isinstance(value, bool)
        assert getattr(dom, key) == value


@settings(max_examples=40, deadline=None)
@given(
    st.integers(2, 40),
    st.integers(2, 40),
    st.floats(0.05, 20.0),
    st.sampled_from(["rigid", "flexible"]),
    st.lists(st.sampled_from(["trajectory", "msd"]), min_size=1, max_size=2, unique=True),
)
def test_generated_bounded_scenes_round_trip_through_toml(nx, ny, gamma, kind, observe):
    fil = cf.Rigid() if kind == "rigid" else cf.Flexible(5.0, n=21)
    scene = Scene(
        cf.CellularFlow(gamma),
        filament=fil,
        ic=cf.RandomIC(3, seed=nx),
        t_end=1.0,
        dt_sample=0.5,
        observe=observe,
        domain=BoundedArray(nx, ny),
    )
    text = scene.to_toml()
    assert "[domain]" in text
    back = Scene.from_toml(text)
    assert back == scene and back.domain == scene.domain and back.to_toml() == text


def test_scene_rules_of_a_domain():
    kw = {"t_end": 2.0, "dt_sample": 0.5, "domain": SMALL}
    Scene(FLOW, ic=(0.5, -0.5, 0.1), **kw)
    with pytest.raises(ValueError, match="needs a CellularFlow"):
        Scene(cf.StreamFunction("sin(x)*sin(y)"), ic=(0.5, 0.5, 0.0), **kw)
    with pytest.raises(ValueError, match=r"observe \['poincare'\] is not supported with a domain"):
        Scene(FLOW, observe=["trajectory", "poincare"], **kw)
    with pytest.raises(ValueError, match="domain must be None or chaosfil.BoundedArray"):
        Scene(FLOW, t_end=2.0, domain=(9, 9))
    with pytest.raises(ValueError, match=r"strictly inside .* member 1 at \(1, 0\)"):
        Scene(FLOW, ic=[(0.5, 0.5, 0.0), (1.0, 0.0, 0.0)], **kw)
    with pytest.raises(ValueError, match=r"ic.box must lie within .*\(-1.0, 1.5, 0.0, 1.0\)"):
        Scene(FLOW, ic=cf.RandomIC(2, box=(-1.0, 1.5, 0.0, 1.0)), **kw)
    with pytest.raises(ValueError, match="the default box"):
        Scene(FLOW, ic=cf.RandomIC(2), t_end=2.0, domain=BoundedArray(1, 1))
    text = Scene(FLOW, ic=cf.RandomIC(2), **kw).to_toml()
    with pytest.raises(ValueError, match=re.escape("unknown domain keys ['size']")):
        Scene.from_toml(text + "size = 3\n")


def test_memory_estimate_and_summary_mention_the_domain():
    base = Scene(FLOW, ic=cf.RandomIC(10), t_end=2.0, dt_sample=0.5)
    bounded = base.replace(domain=BoundedArray(9, 9))
    assert "exit records" not in base.memory_estimate()
    assert bounded.memory_estimate()["exit records"] == 32 * 10
    assert "domain" not in base.summary()
    line = next(s for s in bounded.summary().splitlines() if s.startswith("domain:"))
    assert "9 x 9 vortices" in line and "[-4W, 5W]" in line and "exited" in line, line


def test_every_outcome_is_worded_once_in_the_status_words(rigid_exits, flexible_exits):
    """The flexible solver's outcome codes (``_kernel_build``, numba constants) are the indices
    of its flag names (``STATUS_NAMES``, read here, not retyped); ``run`` words each code as a
    different one of ``STATUS_WORDS``; and in a bounded run a member's code, its word and its
    exit time agree: the members that left carry the exit word of the rigid engine."""
    from chaosfil.flexible import _kernel_build as D
    from chaosfil.flexible.simulate import STATUS_NAMES
    from chaosfil.runner import _FLEXIBLE_WORDS

    for code, name in enumerate(STATUS_NAMES):
        assert getattr(D, name.upper()) == code, name
    words = [_FLEXIBLE_WORDS.get(name, name) for name in STATUS_NAMES]
    assert len(set(words)) == len(words) and set(words) <= set(STATUS_WORDS), words
    ds = flexible_exits
    meanings = ds.status_code.attrs["flag_meanings"].split()
    codes = ds.status_code.values.astype(int)
    status = ds.status.values.astype(str)
    assert [words[STATUS_NAMES.index(meanings[c])] for c in codes] == status.tolist(), codes
    left = np.isfinite(ds.exit_time.values)
    assert left.any() and not left.all(), "the case must have members that leave and stay"
    assert (status[left] == words[D.EXITED]).all() and (status[~left] != EXITED).all(), status
    rigid = set(rigid_exits[0].status.values)
    assert words[D.EXITED] in rigid and rigid <= set(STATUS_WORDS), rigid


# ------------------------------------------------------------------ no domain: nothing changes
def test_a_scene_without_domain_builds_no_event_and_gives_the_same_bits(monkeypatch):
    scene = Scene(FLOW, ic=cf.RandomIC(11, seed=5), t_end=20.0, dt_sample=0.5)
    from chaosfil.rigid_model import RigidModel

    real_terminal = RigidModel.terminal

    def refuse(*a, **k):
        raise AssertionError("a scene without domain must not build the terminal form")

    monkeypatch.setattr(RigidModel, "terminal", refuse)
    plain = cf.run(scene)
    assert "exit_time" not in plain and "[domain]" not in plain.attrs["scene"]
    monkeypatch.setattr(RigidModel, "terminal", real_terminal)
    # a block nobody can leave: the event integrator's steps are the plain one's (scaled
    # events), so the samples agree to the last bit
    huge = cf.run(scene.replace(domain=BoundedArray(10**4, 10**4)))
    assert (huge.status.values == "ok").all() and np.isnan(huge.exit_time.values).all()
    for v in ("x", "y", "theta", "steps", "cell_x", "cell_y"):
        np.testing.assert_array_equal(huge[v].values, plain[v].values, err_msg=v)


# ------------------------------------------------------------------ rigid exits vs an oracle
def _hermite_root(t0, t1, p0, p1, v0, v1, edge):
    """Root of the cubic Hermite interpolant of one coordinate minus ``edge`` on [t0, t1]."""
    h = t1 - t0

    def f(t):
        s = (t - t0) / h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1 - edge

    return brentq(f, t0, t1, xtol=1e-15, rtol=1e-15)


FLEXIBLE_BOUNDED = Scene(
    FLOW,
    filament=cf.Flexible(5.0, n=21),
    ic=cf.RandomIC(3, seed=4),
    t_end=4.0,
    dt_sample=0.5,
    domain=SMALL,
)


@pytest.fixture(scope="module")
def flexible_exits():
    return cf.run(FLEXIBLE_BOUNDED)


@pytest.fixture(scope="module")
def rigid_exits():
    ic = np.vstack([cf.RandomIC(10, seed=3).states(FLOW), [(0.9, 0.5, 0.0), (0.5, 0.5, 0.3)]])
    t_end = 25.0
    bounded = Scene(FLOW, ic=ic, t_end=t_end, dt_sample=0.5, tol=1e-10, domain=SMALL)
    free = Scene(FLOW, ic=ic, t_end=t_end, dt_sample=0.002, tol=1e-10)
    return cf.run(bounded), cf.run(free), cf.run(bounded.replace(domain=None))


def test_rigid_exit_time_and_side_match_a_dense_root_of_the_unbounded_run(rigid_exits, oracles):
    ds, free, _ = rigid_exits
    e = SMALL.edges(FLOW)
    t = free.time.values
    n_exit = 0
    for m in range(ds.sizes["member"]):
        x, y = free.x.values[m], free.y.values[m]
        out = (x < e[0]) | (x > e[1]) | (y < e[2]) | (y > e[3])
        if not out.any():
            assert ds.status.values[m] == "ok" and np.isnan(ds.exit_time.values[m])
            assert ds.exit_side.values[m] == ""
            continue
        n_exit += 1
        j = int(np.argmax(out))
        side = [x[j] < e[0], x[j] > e[1], y[j] < e[2], y[j] > e[3]].index(True)
        c = 0 if side < 2 else 1
        z = np.stack([x[j - 1 : j + 1], y[j - 1 : j + 1], free.theta.values[m, j - 1 : j + 1]], 1)
        v = oracles.closed_field(z, G)
        p = (x, y)[c]
        root = _hermite_root(t[j - 1], t[j], p[j - 1], p[j], v[0, c], v[1, c], e[side])
        assert ds.status.values[m] == EXITED, (m, ds.status.values[m])
        assert ds.exit_side.values[m] == SIDES[side], m
        assert abs(ds.exit_time.values[m] - root) < 1e-8, (m, ds.exit_time.values[m] - root)
    assert n_exit >= 8, "the case must exercise exits"
    assert {"ok", EXITED} <= set(ds.status.values), "and a member that stays"
    assert ds.exit_side.values[10] == "right", "the rod placed near the right edge leaves there"


def test_rigid_samples_after_the_exit_are_nan_and_before_it_the_unbounded_ones(rigid_exits):
    ds, _, free = rigid_exits
    for m in range(ds.sizes["member"]):
        te = ds.exit_time.values[m]
        after = ds.time.values > te
        for v in ("x", "y", "theta"):
            got = ds[v].values[m]
            assert np.isnan(got[after]).all(), (m, v)
            # before the exit: bitwise the run without domain (the same steps and chunks)
            np.testing.assert_array_equal(got[~after], free[v].values[m][~after])
        assert (ds.cell_x.values[m, after] == cf.results.CELL_MISSING).all()


def test_bounded_results_round_trip_through_netcdf(rigid_exits, tmp_path):
    ds, _, _ = rigid_exits
    back = cf.read_netcdf(cf.write_netcdf(ds, tmp_path / "b.nc"))
    np.testing.assert_array_equal(back.exit_time.values, ds.exit_time.values)
    assert back.exit_side.values.astype(str).tolist() == ds.exit_side.values.tolist()
    assert Scene.from_result(back).domain == SMALL


# ------------------------------------------------------------------ flexible exits
def test_flexible_exit_within_one_step_of_its_own_unbounded_trajectory():
    dt = 0.005
    fil = cf.Flexible(5.0, n=21, dt=dt, adapt=False)
    ic = [(0.9, 0.5, 0.0), (0.5, 0.9, 0.0), (0.2, -0.3, 1.0)]
    bounded = cf.run(
        Scene(FLOW, filament=fil, ic=ic, t_end=12.0, dt_sample=0.1, domain=SMALL),
    )
    free = cf.run(Scene(FLOW, filament=fil, ic=ic, t_end=12.0, dt_sample=dt))
    e = SMALL.edges(FLOW)
    t = free.time.values
    exited = 0
    for m in range(len(ic)):
        x, y = free.x.values[m], free.y.values[m]
        out = (x < e[0]) | (x > e[1]) | (y < e[2]) | (y > e[3])
        if not out.any():
            assert bounded.status.values[m] == "ok", m
            continue
        exited += 1
        j = int(np.argmax(out))  # the first step ending outside
        side = [x[j] < e[0], x[j] > e[1], y[j] < e[2], y[j] > e[3]].index(True)
        te = bounded.exit_time.values[m]
        assert bounded.status.values[m] == EXITED and bounded.exit_side.values[m] == SIDES[side]
        assert t[j - 1] - 1e-9 <= te <= t[j] + 1e-9, (m, te, t[j - 1], t[j])
        after = bounded.time.values > t[j - 1]  # samples after the exit step are NaN
        assert np.isnan(bounded.x.values[m, bounded.time.values >= t[j]]).all()
        np.testing.assert_allclose(
            bounded.x.values[m, ~after], free.x.values[m, :: round(0.1 / dt)][~after], atol=1e-12
        )
    assert exited >= 2


# ------------------------------------------------------------------ member-split independence
VARS = ("x", "y", "theta", "exit_time", "status", "exit_side")


def _members(ds):
    return {v: ds[v].values for v in VARS}


@pytest.fixture(scope="module")
def split_case():
    base = Scene(
        FLOW,
        ic=cf.RandomIC(9, seed=11),
        t_end=25.0,
        dt_sample=1.0,
        tol=1e-8,
        domain=BoundedArray(4, 4),
    )
    ref = _members(cf.run(base))
    assert 2 <= np.count_nonzero(ref["status"] == EXITED) <= 8, "exits at different times"
    return base, ref


@pytest.mark.parametrize("n", [1, 3, 5, 8])
def test_bounded_member_does_not_depend_on_n(split_case, n):
    base, ref = split_case
    got = _members(cf.run(base.replace(ic=cf.RandomIC(n, seed=11))))
    for v in VARS:
        np.testing.assert_array_equal(got[v], ref[v][:n], err_msg=f"RandomIC({n}): {v}")


@pytest.mark.parametrize("chunk", [1, 2, 4])
def test_bounded_member_does_not_depend_on_chunk_size(split_case, chunk):
    base, ref = split_case
    got = _members(run_ensemble(base, chunk_size=chunk, progress=False))
    for v in VARS:
        np.testing.assert_array_equal(got[v], ref[v], err_msg=f"chunk_size={chunk}: {v}")


def test_bounded_flexible_member_does_not_depend_on_chunk_size(flexible_exits):
    ref = _members(flexible_exits)
    assert EXITED in set(ref["status"]), "the case must exercise an exit"
    got = _members(run_ensemble(FLEXIBLE_BOUNDED, chunk_size=1, progress=False))
    for v in VARS:
        np.testing.assert_array_equal(got[v], ref[v], err_msg=f"flexible chunk_size=1: {v}")


# ------------------------------------------------------------------ transport on truncated tracks
def test_step_lengths_and_msd_of_a_bounded_result_are_those_of_the_cut_tracks(rigid_exits):
    ds, _, _ = rigid_exits
    cut = []
    for m in range(ds.sizes["member"]):
        ok = np.isfinite(ds.x.values[m])
        cut.append((ds.x.values[m, ok], ds.y.values[m, ok]))
    kept = [c for c in cut if c[0].size >= 2]
    want = np.concatenate([cf.step_lengths(x, y, gamma=G) for x, y in kept])
    np.testing.assert_array_equal(cf.step_lengths(ds, gamma=G), want)
    for x, y in kept:  # turning points of a NaN-tailed track: those of its finite part
        pad = np.r_[x, np.full(5, np.nan)], np.r_[y, np.full(5, np.nan)]
        np.testing.assert_array_equal(cf.turning_points(*pad, 1.1), cf.turning_points(x, y, 1.1))
    res = cf.msd(ds, lags=[0.5, 1.0, 2.0])
    assert res.sizes["member"] == len(kept)
    for i, (x, y) in enumerate(kept):
        for k, lag in enumerate((1, 2, 4)):
            if lag >= x.size:
                assert np.isnan(res.msd.values[i, k])
                continue
            direct = np.mean((x[lag:] - x[:-lag]) ** 2 + (y[lag:] - y[:-lag]) ** 2)
            np.testing.assert_allclose(res.msd.values[i, k], direct, rtol=1e-10, atol=1e-14)


def test_a_member_that_leaves_within_the_first_interval_has_no_track():
    x = np.array([[0.0, 1.0, 2.0, 3.0], [0.5, np.nan, np.nan, np.nan]])
    ds = xr.Dataset(
        {
            "x": (("member", "time"), x),
            "y": (("member", "time"), np.zeros_like(x) + 0.1 * np.isfinite(x)),
            "exit_time": ("member", [np.nan, 0.4]),
        },
        coords={"member": [0, 1], "time": [0.0, 1.0, 2.0, 3.0]},
    )
    assert cf.msd(ds, lags=[1.0]).member.values.tolist() == [0]
    np.testing.assert_array_equal(cf.step_lengths(ds, l_min=0.5), [3.0])
    with pytest.raises(ValueError, match=">= 2 finite samples"):
        cf.msd(ds.drop_vars("exit_time"), lags=[1.0])  # without a domain it stays an error


# ------------------------------------------------------------------ the command line
def test_cli_runs_a_scene_file_with_a_domain(tmp_path):
    from chaosfil.cli import main

    text = (
        "t_end = 10.0\ndt_sample = 0.5\n[flow]\ngamma = 1.0\n"
        "[ic]\nkind = 'states'\nstates = [[0.9, 0.5, 0.0], [0.5, 0.5, 0.3]]\n"
        "[domain]\nkind = 'bounded_array'\nnx = 2\nny = 2\n"
    )
    path = tmp_path / "b.toml"
    path.write_text(text)
    assert main(["run", str(path), "-o", str(tmp_path / "o.nc"), "--no-progress"]) == 0
    ds = cf.read_netcdf(tmp_path / "o.nc")
    assert ds.status.values.astype(str).tolist() == [EXITED, "ok"]
    assert ds.exit_side.values.astype(str).tolist() == ["right", ""]
    assert 0 < ds.exit_time.values[0] < 10.0 and np.isnan(ds.exit_time.values[1])
    assert Scene.from_result(ds).domain == SMALL
