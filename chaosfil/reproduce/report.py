"""The report page of ``chaosfil reproduce``: sections with figures and paper-vs-ours rows."""

from __future__ import annotations

import importlib
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

#: Modules of :mod:`chaosfil.reproduce`, in report order. Each has ``make(out, quick)``.
MODULES: tuple[str, ...] = ("trajectories", "transport", "lyapunov", "poincare", "dispersal",
                           "flexible",
                           "phase_diagram")


@dataclass
class Row:
    """One quantity: what the paper reports beside what chaosfil measured."""

    quantity: str
    paper: str
    ours: str
    note: str = ""


@dataclass
class Section:
    """One figure group of the report."""

    title: str
    figures: list[str] = field(default_factory=list)  # file names relative to the output folder
    rows: list[Row] = field(default_factory=list)
    text: str = ""
    seconds: float = 0.0


def render(sections: Sequence[Section], quick: bool) -> str:
    """The Markdown report page."""
    mode = "quick (reduced sizes)" if quick else "full (the paper's sizes)"
    out = [f"# chaosfil reproduction of Hu, Chu, Shelley & Zhang — {mode}", ""]
    for s in sections:
        out += [f"## {s.title}", "", s.text, ""] if s.text else [f"## {s.title}", ""]
        out += [f"![{f}]({f})" for f in s.figures]
        if s.rows:
            out += ["", "| quantity | paper | chaosfil | note |", "|---|---|---|---|"]
            out += [f"| {r.quantity} | {r.paper} | {r.ours} | {r.note} |" for r in s.rows]
        out += ["", f"_computed in {s.seconds:.1f} s_", ""]
    return "\n".join(out)


def run_all(out: Path, quick: bool = True, only: Sequence[str] | None = None) -> Path:
    """Run every reproduction module into ``out`` and write ``out/report.md``; returns its path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sections = []
    for name in MODULES:
        if only and name not in only:
            continue
        mod = importlib.import_module(f"chaosfil.reproduce.{name}")
        t0 = time.perf_counter()
        sec = mod.make(out, quick)
        sec.seconds = time.perf_counter() - t0
        sections.append(sec)
        print(f"[chaosfil reproduce] {sec.title}: {sec.seconds:.1f} s", flush=True)
    page = out / "report.md"
    page.write_text(render(sections, quick))
    return page
