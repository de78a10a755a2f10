"""Write one benchmark's section into a shared Markdown page between markers, and time runs.

Each benchmark owns the text between ``<!-- begin NAME -->`` and ``<!-- end NAME -->`` in the
page (``docs/accuracy.md`` by default), so benchmarks can be rerun one at a time;
:func:`cpu_model` names the machine; :func:`timed` and :func:`interleave_runs` time calls.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent.parent / "docs"


def cpu_model() -> str:
    """The CPU's model name (from ``/proc/cpuinfo`` where it exists)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def write_section(name: str, markdown: str, page: Path = DOCS / "accuracy.md") -> None:
    begin, end = f"<!-- begin {name} -->", f"<!-- end {name} -->"
    text = page.read_text() if page.exists() else "# What accuracy costs in time\n\n"
    block = f"{begin}\n{markdown.strip()}\n{end}"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = head + block + tail
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    page.write_text(text)


def timed(fn: Callable[..., Any], *a: Any, **kw: Any) -> tuple[Any, float, float]:
    """``(fn(*a, **kw), wall s, process CPU s)`` (CPU time of all threads)."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*a, **kw)
    return out, time.perf_counter() - w0, time.process_time() - c0


def interleave_runs(fns: dict[str, Callable[[], Any]], rounds: int) -> dict[str, dict[str, Any]]:
    """Call each of ``fns`` in turn, ``rounds`` times: per name the lists ``wall`` and ``cpu``
    (s, one entry per round) and ``res``, the last result."""
    out: dict[str, dict[str, Any]] = {k: {"wall": [], "cpu": [], "res": None} for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            r, w, c = timed(f)
            out[k]["wall"].append(w)
            out[k]["cpu"].append(c)
            out[k]["res"] = r
    return out
