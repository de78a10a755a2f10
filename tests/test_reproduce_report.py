"""``chaosfil reproduce --quick`` end to end at tiny sizes: every row of the page it writes has
a verdict from the allowed set, and the header lists the sizes that were run."""

from __future__ import annotations

from pathlib import Path

from chaosfil.cli import main
from chaosfil.reproduce import poincare as P
from chaosfil.reproduce import trajectories as TR
from chaosfil.reproduce.criteria import VERDICTS


def _verdicts(page: str) -> list[str]:
    out, col = [], None
    for line in page.splitlines():
        if line.startswith("| quantity"):
            col = [c.strip() for c in line.strip().strip("|").split("|")].index("verdict")
            continue
        if col is None or not line.startswith("|") or line.startswith("|---"):
            if not line.startswith("|"):
                col = None
            continue
        cell = line.strip().strip("|").split(" | ")[col].strip()
        out.append(cell.split("**")[1] if cell.startswith("**") else cell)
    return out


def test_cli_quick_report_rows_have_allowed_verdicts(tmp_path: Path, monkeypatch, capsys):
    monkeypatch.setitem(TR.SIZES, "quick", TR.Sizes(t_end=300.0))
    monkeypatch.setitem(P.SIZES, "quick", P.Sizes(members=2, t_end=300.0, min_tail=5))
    out = tmp_path / "rq"
    assert main(["reproduce", "--quick", "-o", str(out), "--only", "trajectories", "poincare"]) == 0
    page = (out / "report.md").read_text()
    v = _verdicts(page)
    assert len(v) >= 5, page
    assert all(x in VERDICTS for x in v), v
    assert "t_end = 300" in page and "members = 2" in page, "sizes listed in the header"
    err = capsys.readouterr().err
    assert "[chaosfil reproduce] poincare" in err, "progress lines on stderr"


def test_report_is_rewritten_after_every_section(tmp_path: Path, monkeypatch):
    """A long run can be read while it goes on: after each section the page holds the
    sections done, names the modules still to run, and gives wall and CPU seconds."""
    import types

    from chaosfil.reproduce import report
    from chaosfil.reproduce.report import Section

    seen = {}

    def module(name: str) -> types.SimpleNamespace:
        def make(out: Path, quick: bool) -> Section:
            page = out / "report.md"
            seen[name] = page.read_text() if page.exists() else ""
            sum(i * i for i in range(200_000))  # some CPU time
            return Section(f"section {name}", sizes={"n": 1})

        return types.SimpleNamespace(make=make, SIZES={"quick": {"n": 1}})

    monkeypatch.setattr(report, "MODULES", ("one", "two", "three"))
    monkeypatch.setattr(report.importlib, "import_module", lambda m: module(m.rsplit(".", 1)[1]))
    page = report.run_all(tmp_path, quick=True, only=["one", "two", "three"])
    assert seen["one"] == ""
    assert "## section one" in seen["two"] and "not yet run: `two`, `three`" in seen["two"]
    assert "## section two" in seen["three"] and "not yet run: `three`" in seen["three"]
    final = page.read_text()
    assert "not yet run" not in final and "## section three" in final
    assert "cores (" in final.split("Machine: ")[1] and "load average" in final
    assert "| wall (s) | CPU (s) | CPU/2 (min) | CPU model | load when done | finished |" in final
    assert sorted(p.name for p in (tmp_path / "sections").iterdir()) == [
        "one.json",
        "three.json",
        "two.json",
    ], "one record per section, no pending file left behind"


def test_sections_run_apart_make_one_page(tmp_path: Path, monkeypatch):
    """Two runs of different modules into one folder (parallel processes, or a section rerun
    later) give one page in report order; a quick record never mixes into a full page."""
    import types

    from chaosfil.reproduce import report
    from chaosfil.reproduce.criteria import Estimate, Threshold
    from chaosfil.reproduce.report import Row, Section

    def module(name: str) -> types.SimpleNamespace:
        def make(out: Path, quick: bool) -> Section:
            row = Row(f"q {name}", "p", Estimate(2.0, 1.5, 2.5), Threshold(1.0))
            return Section(f"section {name}", rows=[row], sizes={"n": 1})

        return types.SimpleNamespace(make=make, SIZES={"quick": {"n": 1}, "full": {"n": 1}})

    monkeypatch.setattr(report, "MODULES", ("one", "two", "three"))
    monkeypatch.setattr(report.importlib, "import_module", lambda m: module(m.rsplit(".", 1)[1]))
    report.run_all(tmp_path, quick=False, only=["three"])
    report.run_all(tmp_path / "q", quick=True, only=["two"])
    page = report.run_all(tmp_path, quick=False, only=["one"]).read_text()
    assert page.index("## section one") < page.index("## section three")
    assert "## section two" not in page and "Verdicts: 2 agrees" in page
    assert "not yet run" not in page
    assert (
        "**Not in this report** (no finished run of these modules in this folder and mode): `two`"
        in page
    )


def test_section_table_gives_each_section_its_cpu_over_two_cores_and_machine():
    """CPU/2 in minutes per section and in the total, the CPU model read from the section's
    machine line and the load when it finished, from the records alone."""
    from chaosfil.reproduce.report import render_records

    def rec(module: str, cpu: float, model: str, load: str) -> dict:
        return {
            "module": module,
            "title": f"section {module}",
            "figures": [],
            "text": "",
            "gof": False,
            "rows": [],
            "counts": {"agrees": 0, "differs": 0, "inconclusive at this size": 0},
            "seconds": cpu / 2 + 7.0,
            "cpu_seconds": cpu,
            "sizes": None,
            "machine": f"2 cores ({model}), load average 0.3; Python 3.11.7",
            "load_end": load,
            "finished_utc": "now",
        }

    page = render_records(
        [rec("one", 1530.0, "Intel(R) Xeon(R) Processor", "2.1"), rec("two", 90.0, "EPYC", "0.4")],
        quick=False,
    )
    lines = page.splitlines()
    one = next(x for x in lines if x.startswith("| section one |"))
    two = next(x for x in lines if x.startswith("| section two |"))
    assert one.split(" | ")[5:9] == ["1530", "12.8", "Intel(R) Xeon(R) Processor", "2.1"]
    assert two.split(" | ")[5:9] == ["90", "0.8", "EPYC", "0.4"]
    assert "1620 s CPU, 13.5 min of CPU/2" in page
