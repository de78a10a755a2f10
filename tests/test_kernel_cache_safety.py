"""The disk cache of generated kernels loads code (Python modules, numba's pickled cache), so
it is used only while no other user can write to it."""

from __future__ import annotations

import os
import stat
import uuid

import pytest

from chaosfil import _flow_kernels as fk

pytestmark = pytest.mark.skipif(not hasattr(os, "getuid"), reason="POSIX ownership only")


def _source() -> str:
    return f"{fk.CACHE_LINE}VALUE = 7  # {uuid.uuid4().hex}\n"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(fk.CACHE_ENV, str(tmp_path / "c"))
    monkeypatch.setattr(fk, "_WARNED", False)
    return tmp_path / "c" / "kernels"


def test_cache_folder_is_created_private_and_used(cache):
    mod = fk.generated_module("safety", _source())
    assert mod.VALUE == 7 and mod.__file__.startswith(str(cache))
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    for f in cache.glob("*.py"):
        assert not f.stat().st_mode & 0o077


@pytest.mark.parametrize("target", ["folder", "module"])
def test_a_cache_others_can_write_is_not_loaded(cache, target):
    fk.generated_module("safety", _source())  # creates the folder and one module file
    victim = cache if target == "folder" else next(cache.glob("*.py"))
    os.chmod(victim, 0o777 if target == "folder" else 0o666)
    with pytest.warns(RuntimeWarning, match="writable by other users"):
        mod = fk.generated_module("safety", _source())
    assert mod.VALUE == 7
    assert getattr(mod, "__file__", None) is None, "compiled in memory, not imported from disk"
