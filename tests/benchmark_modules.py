"""Load a module of ``benchmarks/`` by its file (the directory is not a package), so that
tests can recompute its rows and share its reference tables. Not a test module itself."""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load(name: str) -> types.ModuleType:
    """``benchmarks/<name>.py`` as a module (loaded once per process)."""
    key = f"benchmarks_{name}"
    if str(ROOT) not in sys.path:  # for the modules that import ``benchmarks._report``
        sys.path.append(str(ROOT))
    if key not in sys.modules:
        spec = importlib.util.spec_from_file_location(key, ROOT / "benchmarks" / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[key] = module  # its dataclasses look their module up there
        spec.loader.exec_module(module)
    return sys.modules[key]
