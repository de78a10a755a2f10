"""The paper-size Fig. 5a section: read from a partly finished store, with the T/2 reruns of
its disputed points on the same starts."""

from __future__ import annotations

import shutil

import matplotlib
import numpy as np
import pytest
import xarray as xr

import chaosfil as cf
from chaosfil.reproduce import paper_diagram
from chaosfil.reproduce.phase_diagram import Sizes

matplotlib.use("Agg")

SZ = Sizes((1.0, 1.3), (0.0, 30.0), 3, 60.0, 31, (2.0, 6.0))


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    cf.phase_diagram(
        SZ.gammas,
        SZ.etas,
        SZ.n_ic,
        SZ.t_end,
        n_points=SZ.n_points,
        window=SZ.window,
        store=out / paper_diagram.STORE,
    )
    whole = tmp_path_factory.mktemp("paper_whole")
    shutil.copytree(out / paper_diagram.STORE, whole / paper_diagram.STORE)
    # point 3 is (gamma 1.3, eta 30), gamma-major: as if still to compute
    (out / paper_diagram.STORE / "point0003" / "chunks" / "s000-c00000.nc").unlink()
    sec = paper_diagram.section(out, SZ, ((1.0, 30.0), (1.3, 30.0)))
    return out, sec, whole


def test_the_text_says_how_far_the_store_is(made):
    _, sec, whole = made
    assert sec.text.startswith("3 of 4 points of the paper-size diagram are finished")
    assert "resume it with `chaosfil phase-diagram`" in sec.text.split("\n")[0]
    done = paper_diagram.section(whole, SZ, ())
    assert done.text.startswith("All 4 points of the paper-size diagram are finished")
    assert "resume" not in done.text.split("\n")[0]


def test_disputed_points_rerun_to_half_the_time_on_the_same_starts(made):
    out, sec, _ = made
    half = cf.phase_diagram(
        [1.0], [30.0], SZ.n_ic, SZ.t_end / 2, n_points=SZ.n_points, window=SZ.window
    )
    full = paper_diagram.read_paper(out / paper_diagram.STORE, SZ)
    row = next(line for line in sec.text.splitlines() if line.startswith("| (1, 30)"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    st_full = full.state_member.sel(gamma=1.0, eta=30.0).values.tolist()
    st_half = half.state_member.values[0, 0].tolist()
    switched = sum(a != b for a, b in zip(st_full, st_half, strict=True))
    assert cells[-1] == f"{switched}/{SZ.n_ic}", row
    assert float(cells[2].split()[0]) == pytest.approx(
        st_full.count("ballistic") / SZ.n_ic, abs=5e-3
    )
    # the unfinished disputed point is not checked (nothing computed for it)
    assert "| (1.3, 30)" not in sec.text
    assert not (out / paper_diagram.HALF_STORE / "g1.3_e30").exists()
    assert (out / sec.figures[0]).stat().st_size > 0


def test_rows_compare_the_finished_points_of_each_region_only(made):
    _, sec, _ = made
    names = [r.quantity for r in sec.rows]
    regions = [n for n in names if "region" in n]
    assert len(regions) == 3 and not any("η ≳ 100" in n for n in regions), names
    assert sum("coexistence" in n for n in names) == 1, names
    ballistic = next(r for r in sec.rows if "10 ≲ η < 100" in r.quantity)
    assert "1 of 2 points of the region finished" in ballistic.note
    assert sorted(ballistic.ours) == ["(γ 1, η 30)"], ballistic.ours
    assert (
        "1 of 2 points of the region finished"
        not in next(r for r in sec.rows if "γ < 1.15" in r.quantity).note
    )


def test_quick_mode_is_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError, match="only in full mode"):
        paper_diagram.make(tmp_path, quick=True)


def test_paper_panel_draws_the_papers_regions():
    grid = xr.Dataset(coords={"gamma": [0.6, 1.2, 1.6], "eta": [0.0, 5.0, 30.0, 100.0]})
    pd = paper_diagram._paper_panel(grid)
    assert pd.dominant.values.tolist() == [
        ["levy", "levy", "ballistic", "trapped"],
        ["brownian", "brownian", "ballistic", "trapped"],
        ["brownian", "brownian", "ballistic", "trapped"],
    ]
    assert not np.any(pd.coexisting.values)
