"""The (gamma, eta) phase diagram: rigid vs flexible dispatch, states, schema, bad input, and
its checkpointed store of per-member classifications (resume, refusal, Dask, order)."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

import chaosfil as cf
from chaosfil._validate import format_duration
from chaosfil.ensemble import read_log
from chaosfil.pipelines.phase_diagram import (
    MEMBER_VARS,
    PointRecord,
    _Progress,
    _slots,
    cost_estimate,
    phase_scenes,
    read_phase_diagram,
    store_status,
)
from chaosfil.results import read_netcdf, write_netcdf


def test_scenes_dispatch_rigid_and_flexible():
    sc = phase_scenes([0.9, 1.2], [0.0, 50.0], n_ic=2, t_end=10.0, n_points=31)
    assert [type(s.filament).__name__ for s in sc] == ["Rigid", "Flexible"] * 2
    assert [s.flow.gamma for s in sc] == [0.9, 0.9, 1.2, 1.2], "gamma-major order"
    a, b = sc[0].ic.states(sc[0].flow), sc[2].ic.states(sc[2].flow)
    np.testing.assert_allclose(
        a[:, :2] / sc[0].flow.W,
        b[:, :2] / sc[2].flow.W,
        rtol=1e-14,
        err_msg="the same draws in units of W at every point",
    )


@pytest.fixture(scope="module")
def small():
    # eta = 1000 is the paper's trapped state (Video 1 at gamma 1.2); eta = 0 the rigid filament
    return cf.phase_diagram(
        [1.2], [0.0, 1000.0], n_ic=3, t_end=150.0, n_points=31, window=(5.0, 15.0)
    )


def test_trapped_at_large_eta_transported_when_rigid(small):
    st = small.state_member.sel(gamma=1.2)
    assert list(st.sel(eta=1000.0).values) == ["trapped"] * 3, st.values
    assert "trapped" not in st.sel(eta=0.0).values, "rigid filaments at 1.2 are not trapped"
    np.testing.assert_allclose(small.fraction.sum("state"), 1.0, atol=1e-12)
    assert small.dominant.sel(gamma=1.2, eta=1000.0).item() == "trapped"


def test_store_path_gives_the_same_states(small, tmp_path):
    again = cf.phase_diagram(
        [1.2], [0.0, 1000.0], n_ic=3, t_end=150.0, n_points=31, window=(5.0, 15.0), store=tmp_path
    )
    np.testing.assert_array_equal(again.state_member.values, small.state_member.values)
    np.testing.assert_allclose(
        again.nu_median.values, small.nu_median.values, rtol=0, atol=1e-12, equal_nan=True
    )


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"gammas": [0.0]}, "gammas"),
        ({"etas": [-1.0]}, "etas"),
        ({"gammas": []}, "gammas"),
        ({"etas": [float("nan")]}, "etas"),
    ],
)
def test_bad_axes(kw, name):
    args = {"gammas": [1.0], "etas": [0.0]} | kw
    with pytest.raises(ValueError, match=name):
        cf.phase_diagram(args["gammas"], args["etas"], n_ic=1, t_end=10.0)


def test_plot_marks_every_point_once_and_circles_coexisting():
    """Fig. 5a drawing (moved to chaosfil.reproduce.phase_diagram): one square per point in its
    dominant state's colour, a circle at each coexisting point, the rigid row below eta > 0."""
    import matplotlib

    matplotlib.use("Agg")
    from chaosfil.classification import STATES
    from chaosfil.reproduce.phase_diagram import plot_phase_diagram

    g, e = np.array([0.9, 1.2]), np.array([0.0, 50.0, 1000.0])
    dominant = np.array([["levy", "ballistic", "trapped"], ["brownian", "ballistic", "trapped"]])
    coexist = np.array([[False, True, False], [False, False, False]])
    pd = xr.Dataset(
        {"dominant": (("gamma", "eta"), dominant), "coexisting": (("gamma", "eta"), coexist)},
        coords={"gamma": g, "eta": e},
    )
    ax = plot_phase_diagram(pd)
    offsets = {c.get_label(): np.asarray(c.get_offsets()) for c in ax.collections}
    for s in STATES:
        want = sorted(
            (float(g[i]), float(e[j])) for i, j in zip(*np.nonzero(dominant == s), strict=True)
        )
        got = sorted((float(x), float(y)) for x, y in offsets[s])
        want = [(x, y if y > 0 else 5.0) for x, y in want]  # rigid row: a decade below 50
        assert sorted(want) == got, f"{s}: {got} vs {want}"
    np.testing.assert_allclose(offsets["coexisting"], [[0.9, 50.0]])


# ------------------------------------------------------- the checkpointed (compact) store
#: A small diagram for the store tests: rigid and flexible points, three members each.
GRID = {"gammas": [1.0, 1.3], "etas": [0.0, 30.0], "n_ic": 3, "t_end": 60.0}
KW = {"n_points": 31, "window": (2.0, 6.0)}
PER_MEMBER = [f"{v}_member" for v in MEMBER_VARS]


@pytest.fixture(scope="module")
def in_process():
    return cf.phase_diagram(**GRID, **KW)


def _assert_same_members(a: xr.Dataset, b: xr.Dataset, what: str) -> None:
    for v in PER_MEMBER:
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=f"{what}: {v}")
    for v in ("fraction", "dominant", "coexisting", "nu_median"):
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=f"{what}: {v}")


def test_store_keeps_the_classification_not_the_tracks(in_process, tmp_path):
    """Each point's store holds one small chunk: per-member states and MSD exponents, the
    point's parameters, its wall time beside the estimate, provenance; no track."""
    pd = cf.phase_diagram(**GRID, **KW, store=tmp_path)
    _assert_same_members(pd, in_process, "store vs in-process")
    files = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.nc"))
    assert files == [f"point{k:04d}/chunks/s000-c00000.nc" for k in range(4)], files
    rec = read_netcdf(tmp_path / "point0003" / "chunks" / "s000-c00000.nc")
    assert set(MEMBER_VARS) <= set(rec.data_vars) and "time" not in rec.dims, rec
    assert not {"x", "y", "theta"} & set(rec.data_vars), "the tracks must not be stored"
    assert (rec.attrs["gamma"], rec.attrs["eta"], rec.attrs["n_points"]) == (1.3, 30.0, 31)
    est = cost_estimate([30.0], 1, 3, 60.0, 31)["per_point_seconds"][0]
    assert rec.attrs["estimated_seconds"] == pytest.approx(est)
    assert rec.attrs["chunk_seconds"] > 0 and "version_chaosfil" in rec.attrs
    for k in range(4):
        size = (tmp_path / f"point{k:04d}" / "chunks" / "s000-c00000.nc").stat().st_size
        assert size < 64_000, f"point {k}: {size} bytes"
    # the wall time next to the estimate, per point
    assert np.all(pd.seconds.values > 0)
    np.testing.assert_allclose(
        pd.estimated_seconds.values[1],
        cost_estimate([0.0, 30.0], 1, 3, 60.0, 31)["per_point_seconds"],
    )
    manifest = json.loads((tmp_path / "point0000" / "manifest.json").read_text())
    assert manifest["reduce"]["name"] == PointRecord.REDUCE_NAME, "a name that survives moves"
    # a store made with another classifier is refused in one line
    with pytest.raises(ValueError, match="different reduce step") as err:
        cf.phase_diagram(**GRID, n_points=31, window=(2.0, 5.0), store=tmp_path)
    assert "\n" not in str(err.value)


def test_compact_result_round_trips_through_netcdf(in_process, tmp_path):
    back = read_netcdf(write_netcdf(in_process, tmp_path / "pd.nc"))
    xr.testing.assert_identical(back.drop_vars(PER_MEMBER), in_process.drop_vars(PER_MEMBER))
    for v in PER_MEMBER:
        np.testing.assert_array_equal(back[v].values, in_process[v].values, err_msg=v)
    assert back.state_member.dims == ("gamma", "eta", "member")


def test_a_store_for_other_settings_is_refused_in_one_line(tmp_path):
    cf.phase_diagram([1.2], [0.0], n_ic=2, t_end=40.0, window=(2.0, 4.0), store=tmp_path)
    for change in ({"n_ic": 3}, {"t_end": 50.0}, {"seed": 1}):
        kw = {"n_ic": 2, "t_end": 40.0, "window": (2.0, 4.0)} | change
        with pytest.raises(ValueError, match="was made for a different") as err:
            cf.phase_diagram([1.2], [0.0], **kw, store=tmp_path)
        assert "\n" not in str(err.value), err.value
    with pytest.raises(ValueError, match=r"store: \[flow\] gamma = 1.2, request: \[flow\] gamma"):
        cf.phase_diagram([1.1], [0.0], n_ic=2, t_end=40.0, window=(2.0, 4.0), store=tmp_path)


# The diagram of the kill test, as code so that the subprocess runs exactly the same one.
KILL_CODE = """
import chaosfil as cf
GRID = dict(gammas=[0.9, 1.0, 1.1, 1.2, 1.3, 1.4], etas=[0.0], n_ic=4, t_end=400.0,
            window=(2.0, 20.0))
"""


@pytest.mark.slow
def test_killed_run_resumes_with_the_same_states(tmp_path):
    """SIGKILL mid-diagram: the finished points are kept untouched, the resumed run computes
    exactly the missing ones, and its per-member states equal an uninterrupted run's."""
    store = tmp_path / "killed"
    code = KILL_CODE + f"cf.phase_diagram(**GRID, store={str(store)!r})\n"
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(store.glob("point*/chunks/*.nc"))) >= 2:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-2000:]
    before = {p: p.stat().st_mtime_ns for p in store.glob("point*/chunks/*.nc")}
    assert 2 <= len(before) < 6, f"the kill should land mid-diagram: {len(before)} points done"

    ns: dict = {}
    exec(KILL_CODE, ns)
    grid = ns["GRID"]
    torn = store / "point0005" / "chunks" / ".s000-c00000.nc.tmp-1"
    torn.parent.mkdir(parents=True, exist_ok=True)
    torn.write_bytes(b"half a chunk")  # what a kill during a write leaves
    status = store_status(**grid, store=store)
    assert sum(s is not None for s in status) == len(before)
    assert torn.exists(), "a read-only status check must not touch a writer's files"
    resumed = cf.phase_diagram(**grid, store=store)
    assert all(p.stat().st_mtime_ns == t for p, t in before.items()), "a point was redone"
    assert not torn.exists(), "the resumed run removes a torn temporary chunk"
    me = os.getpid()
    unlogged = 0
    for k in range(6):
        log = read_log(store / f"point{k:04d}")
        dones = [e["pid"] for e in log if e["event"] == "done"]
        chunk = store / f"point{k:04d}" / "chunks" / "s000-c00000.nc"
        kept = chunk in before
        with xr.open_dataset(chunk) as ds:
            assert ds.attrs["chunk_pid"] == (proc.pid if kept else me), f"point {k}"
        # the chunk is the record; a kill between its rename and its log line leaves it unlogged
        unlogged += kept and dones == []
        assert dones in ([proc.pid], []) if kept else dones == [me], f"point {k}: {dones}"
        mine = [e for e in log if e["event"] == "start" and e["pid"] == me]
        assert len(mine) == (0 if kept else 1), f"point {k}: resumed {len(mine)} times"
    assert unlogged <= 1, f"{unlogged} finished points without their log line"
    clean = cf.phase_diagram(**grid)
    _assert_same_members(resumed, clean, "resumed vs uninterrupted")


def test_first_points_run_first_and_change_nothing_else(in_process, tmp_path, capsys):
    first = [(1.3, 30.0), (1.0, 0.0)]
    pd = cf.phase_diagram(**GRID, **KW, store=tmp_path, first=first, progress=True)
    _assert_same_members(pd, in_process, "first= vs in-process")
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("[")]
    assert [ln.split(":")[0] for ln in lines] == [
        "[1/4] point 3 (gamma 1.3, eta 30)",
        "[2/4] point 0 (gamma 1, eta 0)",
        "[3/4] point 1 (gamma 1, eta 30)",
        "[4/4] point 2 (gamma 1.3, eta 0)",
    ], err
    assert all("estimate" in ln and "left at this pace" in ln for ln in lines)
    assert "4 points, 0 already done, 4 to compute" in err
    with pytest.raises(ValueError, match="not a point of the grid"):
        cf.phase_diagram(**GRID, **KW, first=[(0.7, 0.0)])


def test_time_left_shares_the_rest_among_the_workers():
    """The time left: the points left's estimates, times the measured/estimated ratio so far,
    over the points that can run at once (never more than are left), and never less than the
    longest point left."""
    scenes = phase_scenes([1.0, 1.3], [0.0, 30.0], n_ic=2, t_end=40.0, n_points=31)
    out = io.StringIO()
    rep = _Progress(scenes, [0, 1, 2, 3], PointRecord(), out, slots=lambda: 2)
    rep.start([1, 1, 1, 1])
    est = rep.estimates
    assert est[1] != est[0], "a flexible point costs more than a rigid one"

    def done(k: int, ratio: float) -> str:
        ds = xr.Dataset(
            {"state": ("member", np.array(["levy", "levy"]))},
            attrs={"chunk_seconds": ratio * est[k], "estimated_seconds": est[k]},
        )
        rep.done(k, None, ds)
        return out.getvalue().splitlines()[-1]

    def left(r: float, rest: list[float], par: int) -> str:
        return f"about {format_duration(r * max(sum(rest) / par, max(rest)))} left"

    line = done(0, 3.0)  # three times its estimate; three points left on two threads
    assert left(3.0, [est[1], est[2], est[3]], 2) in line
    assert line.endswith("on 2 worker threads")
    line = done(1, 1.0)  # all so far: (3 e0 + e1) / (e0 + e1)
    r = (3.0 * est[0] + est[1]) / (est[0] + est[1])
    assert left(r, [est[2], est[3]], 2) in line
    line = done(2, 1.0)  # one point left: its own estimate, on one thread
    r = (3.0 * est[0] + est[1] + est[2]) / (est[0] + est[1] + est[2])
    assert line.endswith(left(r, [est[3]], 1) + " at this pace")
    assert _slots(None)() == 1

    class Client:  # what dask.distributed's Client.nthreads() returns: threads per worker
        def nthreads(self) -> dict:
            return {"tcp://a": 1, "tcp://b": 2}

    class Gone:
        def nthreads(self) -> dict:
            raise OSError("scheduler unreachable")

    assert _slots(Client())() == 3
    assert _slots(Gone())() == 1, "a scheduler error must not end the run"


@pytest.mark.slow
def test_local_dask_processes_give_the_in_process_result(in_process, tmp_path, capsys):
    """A LocalCluster of one worker process of one thread (the route of the paper-size run):
    the same per-member states as in this process, each point classified on the worker, in
    the order asked for (``first``, then gamma-major)."""
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        got = cf.phase_diagram(
            **GRID, **KW, store=tmp_path, client=client, first=[(1.3, 0.0)], progress=True
        )
        pids = set(client.run(os.getpid).values())
    _assert_same_members(got, in_process, "Dask worker process vs in-process")
    for k in range(4):
        rec = read_netcdf(tmp_path / f"point{k:04d}" / "chunks" / "s000-c00000.nc")
        assert rec.attrs["chunk_pid"] in pids and rec.attrs["chunk_pid"] != os.getpid()
        starts = [e for e in read_log(tmp_path / f"point{k:04d}") if e["event"] == "submitted"]
        assert [e["where"] for e in starts] == ["dask"]
    done = [ln.split()[2] for ln in capsys.readouterr().err.splitlines() if ln.startswith("[")]
    assert done == ["2", "0", "1", "3"], done


def test_disputed_points_hold_the_reports_and_lie_on_the_paper_grid():
    """Every point that the committed report record of the affordable diagram calls "differs
    at" or "open at" in its Fig. 5a verdicts is in DISPUTED (rerun at the paper's size)."""
    import re
    from pathlib import Path

    from chaosfil.reproduce.phase_diagram import DISPUTED, PAPER_SIZES, SIZES

    path = Path(__file__).parents[1] / "docs" / "reproduction" / "sections" / "phase_diagram.json"
    rec = json.loads(path.read_text())
    assert rec["mode"] == "full"
    listed = []
    points = r"((?:\(γ [\d.]+, η [\d.]+\)(?:, )?)+)"
    for row in rec["rows"]:
        for part in re.findall(r"(?:differs|open) at " + points, row[4]):
            pairs = re.findall(r"γ ([\d.]+), η ([\d.]+)", part)
            listed += [(float(g), float(e)) for g, e in pairs]
    assert listed, "the record lists disputed points"
    assert set(listed) <= set(DISPUTED), set(listed) - set(DISPUTED)
    assert len(set(DISPUTED)) == len(DISPUTED)
    full = SIZES["full"]
    for g, e in DISPUTED:
        assert g in full.gammas and e in full.etas
        assert np.isclose(PAPER_SIZES.gammas, g).any() and e in PAPER_SIZES.etas, (g, e)


def test_a_partly_finished_store_reads_its_finished_points_only(in_process, tmp_path):
    """Reading computes nothing: a point whose chunk is gone reads as unfinished, the others
    as the in-process run has them."""
    cf.phase_diagram(**GRID, **KW, store=tmp_path)
    (tmp_path / "point0002" / "chunks" / "s000-c00000.nc").unlink()
    pd = read_phase_diagram(
        GRID["gammas"], GRID["etas"], GRID["n_ic"], GRID["t_end"], tmp_path, **KW
    )
    assert pd.finished.values.tolist() == [[True, True], [False, True]]
    assert not (tmp_path / "point0002" / "chunks" / "s000-c00000.nc").exists()
    done = pd.finished.values
    for v in PER_MEMBER + ["fraction", "dominant", "nu_median"]:
        np.testing.assert_array_equal(pd[v].values[done], in_process[v].values[done], err_msg=v)
    assert pd.dominant.values[1, 0] == "" and np.isnan(pd.fraction.values[1, 0]).all()
    assert set(pd.state_member.values[1, 0]) == {""}
    # a store read with other settings is refused, as phase_diagram refuses it
    with pytest.raises(ValueError, match="different"):
        read_phase_diagram(
            GRID["gammas"], GRID["etas"], GRID["n_ic"], 2 * GRID["t_end"], tmp_path, **KW
        )
    with pytest.raises(ValueError, match="no point"):
        read_phase_diagram([0.7], [0.0], 2, 40.0, tmp_path / "empty")
