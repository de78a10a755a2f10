"""Fixtures of the transport tests."""

import pytest

from chaosfil.transport import scan as scan_module


@pytest.fixture
def scan_fit_calls(monkeypatch) -> list[float]:
    """The ``l_min`` of every ``fit_step_lengths`` call that ``scan_l_min`` makes (in order)."""
    calls: list[float] = []
    real = scan_module.fit_step_lengths

    def spy(l, l_min, *args, **kw):
        calls.append(l_min)
        return real(l, l_min, *args, **kw)

    monkeypatch.setattr(scan_module, "fit_step_lengths", spy)
    return calls
