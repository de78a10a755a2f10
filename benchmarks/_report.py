"""Write one benchmark's section into a shared Markdown page between markers.

Each benchmark owns the text between ``<!-- begin NAME -->`` and ``<!-- end NAME -->`` in the
page (``docs/accuracy.md`` by default), so benchmarks can be rerun one at a time;
:func:`cpu_model` names the machine.
"""

from __future__ import annotations

import platform
from pathlib import Path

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
