"""The Hénon–Heiles rows of docs/validation.md recomputed at reduced size by the functions of
``benchmarks/validation_sections.py`` that write them."""

from __future__ import annotations

from benchmark_modules import load

sections = load("validation_sections")


def test_energy_is_conserved_on_the_section_inside_the_zero_velocity_curve():
    for e in (1 / 12, 1 / 6):
        row = sections.section_row(e, n=16, seed=3)
        assert row["max_energy_error"] < 1e-11, row
        assert row["outside"] == 0, row
        assert row["crossings"] >= 2 * 16 * 20, row


def test_chaotic_share_follows_the_1964_statements():
    """Hénon & Heiles: no ergodic orbit at E = 1/12, the ergodic trajectory covers almost the
    whole area at E = 1/6 (Fig. 7: about 0 and 0.9 of the area). With 30 pairs the sampling
    spread of a share of 0.9 is about 0.06."""
    low = sections.section_row(1 / 12, n=30, seed=5)
    high = sections.section_row(1 / 6, n=30, seed=5)
    assert low["share"] <= 0.05, low
    assert high["share"] >= 0.7, high
