"""Classification on synthetic tracks of known kind (>= 95 % right) and its bad-input errors."""

from __future__ import annotations

import numpy as np
import pytest

from chaosfil.classification import Rules, classify

T, DT = 20000.0, 1.0  # the paper's track length; unit sampling
N_PER_KIND = 24


def _flights(rng, durations, speed):
    """Piecewise-straight walk along diagonals with the given flight durations, sampled every
    DT up to T."""
    ends = np.cumsum(durations)
    dirs = rng.integers(0, 4, durations.size)
    ang = np.pi / 4 + dirs * np.pi / 2
    t = np.arange(0.0, T + DT / 2, DT)
    k = np.searchsorted(ends, t)  # flight index at each sample
    start_t = np.concatenate([[0.0], ends])[k]
    vx, vy = speed * np.cos(ang), speed * np.sin(ang)
    x0 = np.concatenate([[0.0], np.cumsum(vx * durations)])
    y0 = np.concatenate([[0.0], np.cumsum(vy * durations)])
    return x0[k] + vx[k] * (t - start_t), y0[k] + vy[k] * (t - start_t)


def levy(rng, beta):
    """Lévy walk: Pareto flight durations, P(tau > s) = s^-beta (s >= 1); nu = 3 - beta."""
    n = int(3 * T)
    return _flights(rng, (1.0 - rng.random(n)) ** (-1.0 / beta), 1.0)


def brownian(rng):
    """Persistent random walk with exponential flight durations (mean 1): nu -> 1."""
    return _flights(rng, rng.exponential(1.0, int(3 * T)), 1.0)


def ballistic(rng):
    """Undulating motion along a diagonal at speed 0.5 (the ballistic state's conveyor belts)."""
    t = np.arange(0.0, T + DT / 2, DT)
    phase = rng.uniform(0, 2 * np.pi)
    return 0.35 * t + 0.3 * np.sin(t + phase), 0.35 * t + 0.3 * np.cos(t + phase)


def trapped(rng):
    """Orbit inside the vortex (0, 1) x (0, 1) with noise."""
    t = np.arange(0.0, T + DT / 2, DT)
    r = rng.uniform(0.1, 0.4)
    return (
        0.5 + r * np.cos(2 * t) + 0.02 * rng.standard_normal(t.size),
        0.5 + r * np.sin(2 * t) + 0.02 * rng.standard_normal(t.size),
    )


KINDS = {
    "levy": lambda rng: levy(rng, 1.5),
    "brownian": brownian,
    "ballistic": ballistic,
    "trapped": trapped,
}


@pytest.fixture(scope="module")
def labelled():
    rng = np.random.default_rng(7)
    xs, ys, truth = [], [], []
    for kind, make in KINDS.items():
        for _ in range(N_PER_KIND):
            x, y = make(rng)
            xs.append(x)
            ys.append(y)
            truth.append(kind)
    return np.array(xs), np.array(ys), np.array(truth)


def test_classification_is_at_least_95_percent_right(labelled):
    x, y, truth = labelled
    res = classify((x, y), W=1.0, dt=DT)
    got = res.state.values
    acc = {k: float(np.mean(got[truth == k] == k)) for k in KINDS}
    total = float(np.mean(got == truth))
    assert total >= 0.95, f"accuracy {total:.1%} < 95 %; per kind {acc}"
    assert all(a >= 0.85 for a in acc.values()), f"a kind is badly recognised: {acc}"


def test_levy_exponent_matches_3_minus_beta(labelled):
    """For 1 < beta < 2 a Lévy walk's MSD exponent is 3 - beta (Zaburdaev, Denisov & Klafter,
    RMP 87, 483 (2015)); single finite tracks (T = 2e4) bias the time-averaged estimate low by
    about 0.1 (slow convergence of the flight-time average), hence the tolerance 0.2."""
    x, y, truth = labelled
    res = classify((x[truth == "levy"], y[truth == "levy"]), W=1.0, dt=DT)
    med = float(np.median(res.nu.values))
    assert abs(med - 1.5) < 0.2, f"median nu {med:.3f} for beta = 1.5 (expected 1.5)"
    inside = np.mean((res.nu_low.values <= 1.5 + 0.2) & (res.nu_high.values >= 1.5 - 0.2))
    assert inside >= 0.8, f"block intervals cover nu = 1.5 (+-0.2) for only {inside:.0%}"


def test_brownian_and_ballistic_exponents(labelled):
    x, y, truth = labelled
    for kind, nu_true in (("brownian", 1.0), ("ballistic", 2.0)):
        sel = truth == kind
        res = classify((x[sel], y[sel]), W=1.0, dt=DT)
        med = float(np.median(res.nu.values))
        assert abs(med - nu_true) < 0.06, f"{kind}: median nu {med:.3f}, expected {nu_true}"


def test_result_carries_evidence_and_rules(labelled):
    x, y, truth = labelled
    res = classify((x[:2], y[:2]), W=1.0, dt=DT, rules=Rules(brownian_max=1.2))
    assert set(res.data_vars) >= {
        "state",
        "nu",
        "nu_low",
        "nu_high",
        "excursion",
        "vortex_fraction",
        "rule",
    }
    assert '"brownian_max": 1.2' in res.attrs["rules"]
    tr = classify((x[truth == "trapped"][:1], y[truth == "trapped"][:1]), W=1.0, dt=DT)
    assert tr.state.values[0] == "trapped" and tr.excursion.values[0] < 0.5
    assert np.isnan(tr.nu.values[0]), "trapped tracks are decided before any MSD fit"


def test_reads_gamma_from_a_run_result():
    import chaosfil as cf

    scene = cf.Scene(
        cf.CellularFlow(1.4), ic=cf.RandomIC(2, seed=0), t_end=400.0, dt_sample=1.0, tol=1e-8
    )
    res = classify(cf.run(scene))
    assert res.attrs["W"] == pytest.approx(1 / 1.4)
    assert set(res.state.values) <= {"trapped", "brownian", "levy", "ballistic"}


@pytest.mark.parametrize(
    "kw, name", [({"W": -1.0}, "W"), ({"gamma": 0.0}, "gamma"), ({"n_blocks": 1}, "n_blocks")]
)
def test_bad_input(kw, name):
    x = np.cumsum(np.ones((1, 500)), axis=1)
    with pytest.raises(ValueError, match=name):
        classify((x, x), dt=1.0, **({"W": 1.0} | kw if "W" not in kw and "gamma" not in kw else kw))


def test_rules_are_validated():
    with pytest.raises(ValueError, match="brownian_max"):
        Rules(brownian_max=2.0, ballistic_min=1.5)
    with pytest.raises(ValueError, match="trap_fraction"):
        Rules(trap_fraction=0.0)


def test_unknown_vortex_side_is_an_error():
    x = np.cumsum(np.ones((1, 500)), axis=1)
    with pytest.raises(ValueError, match="vortex side"):
        classify((x, x), dt=1.0)


def test_wander_then_trapped_uses_the_late_track():
    """A filament that travels 30 W and is then caught by a vortex is trapped (default
    trap_after = 0.5); judged on the whole track it would not be."""
    t = np.arange(0.0, T + DT / 2, DT)
    x = np.where(t < 0.3 * T, 30.0 * t / (0.3 * T), 30.5 + 0.3 * np.cos(2 * t))
    y = np.where(t < 0.3 * T, 0.5 + 0 * t, 0.5 + 0.3 * np.sin(2 * t))
    assert classify((x[None], y[None]), W=1.0, dt=DT).state.values[0] == "trapped"
    whole = classify((x[None], y[None]), W=1.0, dt=DT, rules=Rules(trap_after=0.0))
    assert whole.state.values[0] != "trapped", whole.rule.values[0]
