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
