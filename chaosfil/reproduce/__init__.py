"""Reproductions of the paper's figures: one module per figure group.

Each module exposes ``make(out: pathlib.Path, quick: bool) -> Section`` and a
``SIZES = {"quick": ..., "full": ...}`` table of its run sizes; :func:`run_all` calls them in
order and :mod:`chaosfil.reproduce.report` writes the report page that joins them. Every row
compares one quantity through a criterion of :mod:`chaosfil.reproduce.criteria`, which computes
its verdict (:data:`VERDICTS`).
"""

from chaosfil.reproduce.criteria import VERDICTS, Estimate
from chaosfil.reproduce.report import Row, Section, run_all

__all__ = ["Row", "Section", "run_all", "Estimate", "VERDICTS"]
