"""The Benettin step's QR (chaosfil.chaos._qr: qr_logs, qr_rows) against LAPACK's
(numpy.linalg.qr)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from chaosfil.chaos._qr import qr_logs, qr_rows


def _reference(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q, r = np.linalg.qr(m)
    diag = np.diagonal(r, axis1=-2, axis2=-1)
    return q * np.sign(diag)[:, None, :], np.log(np.abs(diag))


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 6)
    .flatmap(lambda d: st.tuples(st.just(d), st.integers(1, d), st.integers(1, 4)))
    .flatmap(
        lambda dkn: arrays(
            np.float64,
            (dkn[2], dkn[0], dkn[1]),
            elements=st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False),
        )
    )
)
def test_matches_lapack_with_positive_diagonal(m):
    _, r = np.linalg.qr(m)
    diag = np.abs(np.diagonal(r, axis1=-2, axis2=-1))
    scale = np.abs(m).max(initial=0.0)
    if scale == 0 or diag.min() < 1e-6 * scale:  # (nearly) dependent columns: Q not unique
        return
    q, logs = qr_logs(m)
    q_ref, logs_ref = _reference(m)
    np.testing.assert_allclose(logs, logs_ref, atol=1e-9)
    cond = diag.max() / diag.min()
    np.testing.assert_allclose(q, q_ref, atol=1e-11 * cond)
    np.testing.assert_allclose(
        np.einsum("nij,nik->njk", q, q), np.eye(m.shape[2])[None].repeat(m.shape[0], 0), atol=1e-12
    )


def test_ill_conditioned_tangent_basis():
    """Tangent vectors after a tau of the Lorenz flow differ in length by e^15: Q stays
    orthonormal to rounding and the logs are LAPACK's."""
    rng = np.random.default_rng(0)
    u, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    m = (
        u
        @ np.diag([np.exp(0.9), 1.0, np.exp(-14.6)])
        @ np.linalg.qr(rng.standard_normal((3, 3)))[0]
    )[None]
    q, logs = qr_logs(m)
    np.testing.assert_allclose(q[0].T @ q[0], np.eye(3), atol=1e-14)
    np.testing.assert_allclose(logs, _reference(m)[1], atol=1e-10)
    np.testing.assert_allclose(logs.sum(), np.log(abs(np.linalg.det(m[0]))), atol=1e-10)


def test_tiny_and_huge_columns_neither_underflow_nor_overflow():
    m = np.array([[[3.3e-193, 1.0], [1e-200, 2.0]], [[1e200, 1.0], [3e199, 0.0]]])
    q, logs = qr_logs(m)
    np.testing.assert_allclose(logs, _reference(m)[1], rtol=1e-13)
    assert np.isfinite(q).all()


def test_non_finite_member_is_nan_and_others_are_untouched():
    m = np.stack([np.eye(3), np.full((3, 3), np.nan), 2 * np.eye(3)])
    q, logs = qr_logs(m)
    assert np.isnan(q[1]).all() and np.isnan(logs[1]).all()
    np.testing.assert_array_equal(q[0], np.eye(3))
    np.testing.assert_allclose(logs[2], np.log(2.0))


def test_shape_is_checked():
    with pytest.raises(ValueError, match=r"shape \(n, d, k\) with k <= d"):
        qr_logs(np.zeros((1, 2, 3)))


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 5)
    .flatmap(lambda d: st.tuples(st.just(d), st.integers(1, d), st.integers(1, 6)))
    .flatmap(
        lambda dkb: st.tuples(
            st.just(dkb),
            arrays(
                np.float64,
                (dkb[0] + dkb[0] * dkb[1] + 1, dkb[2]),
                elements=st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False),
            ),
        )
    )
)
def test_rows_in_place_are_qr_logs_bit_for_bit(case):
    """``qr_rows`` on a batch state (``Z``, row-major ``M``, one more row) gives ``qr_logs`` of
    the same matrices, bit for bit, and leaves the other rows alone."""
    (d, k, b), state = case
    m = state[d : d + d * k].T.reshape(b, d, k)
    q_ref, logs_ref = qr_logs(m)
    out = state.copy()
    logs = qr_rows(out, d, k, b)
    np.testing.assert_array_equal(logs, logs_ref)
    np.testing.assert_array_equal(out[d : d + d * k], q_ref.reshape(b, d * k).T)
    np.testing.assert_array_equal(out[:d], state[:d])
    np.testing.assert_array_equal(out[d + d * k :], state[d + d * k :])


def test_rows_non_finite_lane_gets_zeros_and_nan_logs_padding_lanes_none():
    state = np.zeros((3 + 9, 3))
    state[3:] = np.eye(3).reshape(-1)[:, None]
    state[5, 1] = np.inf
    logs = qr_rows(state, 3, 3, 2)  # lane 2 pads the batch: transformed, no logs
    assert logs.shape == (2, 3) and np.isnan(logs[1]).all()
    np.testing.assert_array_equal(logs[0], 0.0)
    np.testing.assert_array_equal(state[3:, 1], 0.0)
    np.testing.assert_array_equal(state[3:, 2], np.eye(3).reshape(-1))
    with pytest.raises(ValueError, match="state must have shape"):
        qr_rows(np.zeros((5, 2)), 2, 2, 2)
