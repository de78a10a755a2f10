"""A member's result does not depend on how the ensemble is split (bitwise).

Member ``i`` of ``RandomIC(n, seed)`` must give the same bits for every ``n > i`` and for every
chunk size, including chunks of one member, for rigid and for flexible filaments. The rigid
runs go to t = 60 at gamma = 1, where the largest Lyapunov exponent is about 0.39 (Table S2):
a last-bit difference would grow by e^23 and show, so equality here is not luck.
"""

from __future__ import annotations

import numpy as np
import pytest

import chaosfil as cf
from chaosfil.ensemble import run_ensemble

VARS = ("x", "y", "theta")


def _members(ds):
    return {v: ds[v].values for v in VARS}


def _assert_prefix(ref, got, n, what):
    for v in VARS:
        np.testing.assert_array_equal(got[v], ref[v][:n], err_msg=f"{what}: {v} differs")


@pytest.fixture(scope="module")
def rigid_case():
    base = cf.Scene(
        cf.CellularFlow(1.0), ic=cf.RandomIC(9, seed=11), t_end=60.0, dt_sample=1.0, tol=1e-8
    )
    return base, _members(cf.run(base))


@pytest.mark.parametrize("n", range(1, 9))
def test_rigid_member_does_not_depend_on_n(rigid_case, n):
    base, ref = rigid_case
    got = _members(cf.run(base.replace(ic=cf.RandomIC(n, seed=11))))
    _assert_prefix(ref, got, n, f"RandomIC({n})")


@pytest.mark.parametrize("chunk", [1, 2, 4, 8])
def test_rigid_member_does_not_depend_on_chunk_size(rigid_case, chunk):
    base, ref = rigid_case
    got = _members(run_ensemble(base, chunk_size=chunk, progress=False))
    _assert_prefix(ref, got, 9, f"chunk_size={chunk}")


def test_rigid_chaos_would_expose_a_last_bit_difference(rigid_case):
    base, ref = rigid_case
    z0 = base.initial_states()
    z0[0, 0] = np.nextafter(z0[0, 0], np.inf)
    moved = _members(cf.run(base.replace(ic=z0)))
    assert np.max(np.abs(moved["x"][0] - ref["x"][0])) > 1e-6, (
        "a one-ulp change must grow visibly by t_end, else the equality tests prove nothing"
    )


@pytest.fixture(scope="module")
def flexible_case():
    base = cf.Scene(
        cf.CellularFlow(1.2),
        filament=cf.Flexible(5.0, n=21),
        ic=cf.RandomIC(5, seed=2),
        t_end=2.0,
        dt_sample=0.5,
    )
    return base, _members(cf.run(base))


@pytest.mark.parametrize("n", range(1, 5))
def test_flexible_member_does_not_depend_on_n(flexible_case, n):
    base, ref = flexible_case
    got = _members(cf.run(base.replace(ic=cf.RandomIC(n, seed=2))))
    _assert_prefix(ref, got, n, f"flexible RandomIC({n})")


@pytest.mark.parametrize("chunk", [1, 2, 3])
def test_flexible_member_does_not_depend_on_chunk_size(flexible_case, chunk):
    base, ref = flexible_case
    got = _members(run_ensemble(base, chunk_size=chunk, progress=False))
    _assert_prefix(ref, got, 5, f"flexible chunk_size={chunk}")
