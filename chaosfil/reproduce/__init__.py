"""Reproductions of the paper's figures: one module per figure group.

Each module exposes ``make(out: pathlib.Path, quick: bool) -> Section``; :func:`run_all` calls
them in order and :mod:`chaosfil.reproduce.report` writes the report page that joins them.
"""

from chaosfil.reproduce.report import Row, Section, run_all

__all__ = ["Row", "Section", "run_all"]
