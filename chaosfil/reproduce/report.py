"""The report page of ``chaosfil reproduce``: sections with figures and paper-vs-ours rows.

Each row carries the paper's value (a number, or the feature of a figure that is compared),
ours with its uncertainty, the criterion that compares them
(:mod:`chaosfil.reproduce.criteria`) and the verdict that criterion computes. Caveats in a
row's note are computed from the data by the section that builds the row.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import os
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from chaosfil.reproduce.criteria import VERDICTS, Criterion, show
from chaosfil.results import provenance

__all__ = [
    "MODULES",
    "OPTIONAL_MODULES",
    "Row",
    "Section",
    "Progress",
    "render",
    "render_records",
    "record",
    "run_all",
    "describe_sizes",
    "mode_of",
    "machine",
    "cpu_model",
    "load_average",
]

#: Modules of :mod:`chaosfil.reproduce`, in report order. Each has ``make(out, quick)`` and a
#: ``SIZES = {"quick": ..., "full": ...}`` table of its run sizes.
MODULES: tuple[str, ...] = (
    "trajectories",
    "transport",
    "lyapunov",
    "poincare",
    "dispersal",
    "flexible",
    "phase_diagram",
    "orbits",
    "experiment",
)
#: Modules run only when named (``--only``): the paper-size Fig. 5a, read from its long
#: checkpointed run (``paper_diagram``, full mode only). They follow :data:`MODULES` in the
#: report.
OPTIONAL_MODULES: tuple[str, ...] = ("paper_diagram",)


def mode_of(quick: bool) -> str:
    """``"quick"`` or ``"full"``: the key of the ``SIZES`` tables."""
    return "quick" if quick else "full"


@dataclass
class Row:
    """One compared quantity.

    Attributes
    ----------
    quantity
        What is compared (with its units).
    paper
        The paper's value with its stated uncertainty, or the feature of its figure.
    ours
        Our measurement with its uncertainty: an :class:`~chaosfil.reproduce.criteria.Estimate`
        or a mapping of them (what ``criterion`` takes).
    criterion
        The rule that turns ``ours`` into the verdict.
    note
        Computed caveats and context (empty when none applies).
    text
        How ``ours`` reads in the table (default :func:`~chaosfil.reproduce.criteria.show`).
    gof
        Goodness of fit of the model the row is about (Fig. 2a and S6 rows: KS distance and
        bootstrap p-value); ``None`` elsewhere.
    """

    quantity: str
    paper: str
    ours: Any
    criterion: Criterion
    note: str = ""
    text: str = ""
    gof: str | None = None

    @property
    def verdict(self) -> str:
        """``agrees`` / ``differs`` / ``inconclusive at this size`` (from ``criterion``)."""
        v = self.criterion.verdict(self.ours)
        if v not in VERDICTS:
            raise ValueError(f"criterion {self.criterion!r} returned {v!r}")
        return v

    @property
    def ours_text(self) -> str:
        return self.text or show(self.ours)

    def cells(self) -> list[str]:
        """Table cells: quantity, paper, ours, criterion, verdict (with its detail), note."""
        why = self.criterion.explain(self.ours)
        verdict = f"**{self.verdict}**" + (f" ({why})" if why else "")
        return [
            self.quantity,
            self.paper,
            self.ours_text,
            self.criterion.describe(),
            verdict,
            self.note,
        ]


@dataclass
class Section:
    """One figure group of the report."""

    title: str
    figures: list[str] = field(default_factory=list)  # file names relative to the output folder
    rows: list[Row] = field(default_factory=list)
    text: str = ""
    seconds: float = 0.0  # wall time of make()
    cpu_seconds: float = 0.0  # CPU time of the process during make() (all threads)
    sizes: Any = None  # the sizes the section ran at (a dataclass), listed in the header


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, tuple) and len(v) > 6 and all(isinstance(x, int | float) for x in v):
        return f"{v[0]:g}…{v[-1]:g} ({len(v)} values)"
    if isinstance(v, tuple):
        return "(" + ", ".join(_value(x) for x in v) + ")"
    return str(v)


def describe_sizes(sizes: Any) -> str:
    """``name = value`` list of a sizes dataclass (long numeric tuples shortened)."""
    if sizes is None:
        return ""
    if dataclasses.is_dataclass(sizes):
        items = [(f.name, getattr(sizes, f.name)) for f in dataclasses.fields(sizes)]
    else:
        items = list(dict(sizes).items())
    return ", ".join(f"{k} = {_value(v)}" for k, v in items)


def _cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def load_average() -> str:
    """The 1-minute load average, or ``"unknown"`` where the platform has none."""
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except OSError:
        return "unknown"


def machine() -> str:
    """One line on where the report ran: cores, CPU model, the 1-min load average now, and
    the versions of :func:`chaosfil.results.provenance`."""

    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    prov = provenance()
    versions = ", ".join(
        f"{k.removeprefix('version_')} {v}" for k, v in prov.items() if k.startswith("version_")
    )
    return (
        f"{os.cpu_count()} cores ({model}), load average {load_average()}; Python "
        f"{prov['python']} on "
        f"{prov['platform']}; {versions}"
    )


def cpu_model(line: str) -> str:
    """The CPU model of a :func:`machine` line (``"unknown CPU"`` if it names none).

    Examples
    --------
    >>> from chaosfil.reproduce.report import cpu_model
    >>> cpu_model("2 cores (Intel(R) Xeon(R) Processor), load average 4.7; Python 3.11.7")
    'Intel(R) Xeon(R) Processor'
    """
    m = re.search(r"cores \((.*?)\), load average", line)
    return m.group(1) if m else "unknown CPU"


def record(sec: Section, module: str, quick: bool, machine_line: str = "") -> dict[str, Any]:
    """A finished section as plain data (JSON-safe): everything :func:`render_records` needs.

    Written by :func:`run_all` to ``OUT/sections/MODULE.json``, so that runs of different
    modules into one folder (e.g. two processes, or a section rerun later) make one page.
    """
    counts = {v: sum(r.verdict == v for r in sec.rows) for v in VERDICTS}
    gof = any(r.gof is not None for r in sec.rows)
    rows = []
    for r in sec.rows:
        cells = r.cells()
        if gof:
            cells.insert(3, r.gof if r.gof is not None else "")
        rows.append([str(c) for c in cells])
    return {
        "module": module,
        "mode": mode_of(quick),
        "title": sec.title,
        "figures": list(sec.figures),
        "text": sec.text,
        "gof": gof,
        "rows": rows,
        "counts": counts,
        "seconds": float(sec.seconds),
        "cpu_seconds": float(sec.cpu_seconds),
        "sizes": describe_sizes(sec.sizes) if sec.sizes is not None else None,
        "machine": machine_line,
        "load_end": load_average(),
        "finished_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def render(
    sections: Sequence[Section],
    quick: bool,
    pending: Sequence[str] = (),
    where: Sequence[str] = (),
) -> str:
    """The Markdown report page of ``sections`` (see :func:`render_records`); ``where`` holds
    the :func:`machine` line of the start."""
    line = where[0] if where else ""
    return render_records([record(s, "", quick, line) for s in sections], quick, pending)


def render_records(
    records: Sequence[dict[str, Any]], quick: bool, pending: Sequence[str] = ()
) -> str:
    """The Markdown report page: header (mode, machine, verdict counts, wall and CPU time per
    section, sizes), then the sections. ``pending`` names modules still to run (a page written
    while a run goes on)."""
    mode = "quick (reduced sizes)" if quick else "full (the paper's sizes where affordable)"
    out = [f"# chaosfil reproduction of Hu, Chu, Shelley & Zhang — {mode}", ""]
    out += [
        "Each row compares one quantity: the paper's value (or the feature of its figure "
        "that is compared), ours with its uncertainty, the criterion, and the verdict the "
        "criterion computes from them: **agrees**, **differs**, or **inconclusive at this "
        "size** (our interval straddles the criterion's boundary, or the sample is below "
        "the criterion's stated minimum). Verdicts hold at the sizes run, listed below."
        + (
            " Quick mode runs reduced sizes: its verdicts are a smoke test of the pipeline; "
            "`--full` settles what its sizes can."
            if quick
            else ""
        ),
        "",
    ]
    machines = list(dict.fromkeys(r["machine"] for r in records if r["machine"]))
    out += [f"Machine: {m}." for m in machines] + ([""] if machines else [])
    if pending:
        out += [
            "**Run in progress**: not yet run: " + ", ".join(f"`{m}`" for m in pending) + ".",
            "",
        ]
    done = {r["module"] for r in records}
    absent = [m for m in MODULES if m not in done and m not in pending]
    if absent and all(r["module"] for r in records):
        out += [
            "**Not in this report** (no finished run of these modules in this folder and mode): "
            + ", ".join(f"`{m}`" for m in absent)
            + ".",
            "",
        ]
    counts = {v: sum(r["counts"][v] for r in records) for v in VERDICTS}
    out += ["Verdicts: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + ".", ""]
    out += [
        "| section | agrees | differs | inconclusive | wall (s) | CPU (s) | CPU/2 (min) "
        "| CPU model | load when done | finished |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in records:
        c = [r["counts"][v] for v in VERDICTS]
        out.append(
            f"| {_cell(r['title'])} | {c[0]} | {c[1]} | {c[2]} | {r['seconds']:.0f} "
            f"| {r['cpu_seconds']:.0f} | {r['cpu_seconds'] / 120:.1f} "
            f"| {_cell(cpu_model(r['machine']))} | {r['load_end']} | {r['finished_utc']} |"
        )
    total = sum(r["seconds"] for r in records)
    cpu = sum(r["cpu_seconds"] for r in records)
    out += [
        "",
        f"Total: {total:.0f} s wall, {cpu:.0f} s CPU, {cpu / 120:.1f} min of CPU/2 (all threads "
        "of each process; sections run in separate processes add up although they overlapped "
        "in time). CPU/2 is the CPU time over the two cores of this kind of machine: the wall "
        "time of a section on two idle cores if it kept both busy (one that runs on one thread "
        "for part of its time takes longer).",
        "",
    ]
    out += ["Run sizes (set per mode in each module's `SIZES` table; times in L/U0):", ""]
    out += [f"- {r['title']}: {r['sizes']}" for r in records if r["sizes"] is not None]
    out.append("")
    for r in records:
        out += [f"## {r['title']}", "", r["text"], ""] if r["text"] else [f"## {r['title']}", ""]
        out += [f"![{f}]({f})" for f in r["figures"]]
        if r["rows"]:
            head = ["quantity", "paper", "chaosfil", "criterion", "verdict", "note"]
            if r["gof"]:
                head.insert(3, "goodness of fit")
            out += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            out += ["| " + " | ".join(_cell(c) for c in cells) + " |" for cells in r["rows"]]
        out += [
            "",
            f"_computed in {r['seconds']:.1f} s wall, {r['cpu_seconds']:.1f} s CPU; load "
            f"average {r['load_end']} when done_",
            "",
        ]
    return "\n".join(out)


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _records(folder: Path, quick: bool) -> list[dict[str, Any]]:
    """The section records of ``folder`` run in this mode, in report order."""
    found = {}
    for f in folder.glob("*.json"):
        try:
            r = json.loads(f.read_text())
        except (OSError, ValueError):
            continue
        if (
            isinstance(r, dict)
            and r.get("mode") == mode_of(quick)
            and r.get("module") in MODULES + OPTIONAL_MODULES
        ):
            found[r["module"]] = r
    return [found[m] for m in MODULES + OPTIONAL_MODULES if m in found]


def _pending(folder: Path) -> list[str]:
    """Modules still to run by live ``run_all`` processes writing into ``folder``."""
    out: set[str] = set()
    for f in folder.glob("_pending_*.txt"):
        try:
            pid = int(f.stem.rsplit("_", 1)[1])
            os.kill(pid, 0)
            out.update(f.read_text().split())
        except (ValueError, OSError):
            continue
    return [m for m in MODULES + OPTIONAL_MODULES if m in out]


class Progress:
    """Periodic progress lines on stderr for a section's long loops.

    ``Progress("transport", total)``; ``step(label)`` after each unit of work prints
    ``[chaosfil reproduce] transport 3/40 label (12.3 s; elapsed 45 s, ~560 s left)``.
    The estimate of the time left assumes the remaining units cost the mean so far;
    ``show=False`` keeps it silent (library calls outside the report).
    """

    def __init__(self, name: str, total: int, stream: Any = None, show: bool = True) -> None:
        self.name, self.total, self.done = name, max(int(total), 1), 0
        self.stream, self.show = stream, show
        self._t0 = self._last = time.perf_counter()

    def step(self, label: str = "") -> None:
        """One unit done: print a line."""
        self.done += 1
        now = time.perf_counter()
        lap, elapsed = now - self._last, now - self._t0
        self._last = now
        if not self.show:
            return
        left = elapsed / self.done * (self.total - self.done)
        eta = f", ~{left:.0f} s left" if self.done < self.total and math.isfinite(left) else ""
        print(
            f"[chaosfil reproduce] {self.name} {self.done}/{self.total} {label} "
            f"({lap:.1f} s; elapsed {elapsed:.0f} s{eta})",
            file=self.stream or sys.stderr,
            flush=True,
        )


def run_all(out: Path, quick: bool = True, only: Sequence[str] | None = None) -> Path:
    """Run reproduction modules into ``out`` and write ``out/report.md``; returns its path.

    Each finished section is kept in ``out/sections/MODULE.json`` (:func:`record`) and the page
    is rewritten from every section of that folder run in the same mode, after every section:
    a long ``--full`` run can be read while it goes on (naming the modules still to run), a
    stopped run keeps what finished, and runs of different modules into one folder — in
    parallel processes, or a section rerun later — make one page.
    """
    out = Path(out)
    folder = out / "sections"
    folder.mkdir(parents=True, exist_ok=True)
    names = [m for m in MODULES + OPTIONAL_MODULES if m in only] if only else list(MODULES)
    page = out / "report.md"
    plan = folder / f"_pending_{os.getpid()}.txt"
    line = machine()
    try:
        for k, name in enumerate(names):
            _atomic_write(plan, " ".join(names[k:]))
            mod = importlib.import_module(f"chaosfil.reproduce.{name}")
            t0, c0 = time.perf_counter(), time.process_time()
            sec = mod.make(out, quick)
            sec.seconds = time.perf_counter() - t0
            sec.cpu_seconds = time.process_time() - c0
            if sec.sizes is None:
                sec.sizes = mod.SIZES[mode_of(quick)]
            print(
                f"[chaosfil reproduce] {sec.title}: {sec.seconds:.1f} s wall, "
                f"{sec.cpu_seconds:.1f} s CPU",
                flush=True,
            )
            _atomic_write(folder / f"{name}.json", json.dumps(record(sec, name, quick, line)))
            _atomic_write(plan, " ".join(names[k + 1 :]))
            _atomic_write(page, render_records(_records(folder, quick), quick, _pending(folder)))
    finally:
        plan.unlink(missing_ok=True)
    _atomic_write(page, render_records(_records(folder, quick), quick, _pending(folder)))
    return page
