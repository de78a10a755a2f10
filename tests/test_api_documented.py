"""Every public name is on an API page, and every public function and class has an example.

Compares ``chaosfil.__all__`` and the ``__all__`` of every public module (``public_api``)
with the object directives of ``docs/api/*.md`` (read as text: no Sphinx needed). The
objects are compared, not the names, so a re-export (``chaosfil.msd`` is
``chaosfil.transport.msd``) is documented once, on its module's page. The built site's
inventory is checked against the same list in ``test_docs_build.py``.
"""

from __future__ import annotations

import re

import pytest
from public_api import (
    API_DIR,
    PUBLIC_MODULES,
    documented_entries,
    examples_section,
    kind_of,
    public_objects,
    resolve,
    unclassified_modules,
)

import chaosfil


def _documented() -> tuple[set[int], set[str]]:
    """Ids of the documented functions/classes/modules and the documented qualified names."""
    ids, names = set(), set()
    for _page, _kind, qual in documented_entries():
        obj = resolve(qual)
        names.add(qual)
        if kind_of(obj) != "data":
            ids.add(id(obj))
    return ids, names


def test_every_submodule_is_public_or_internal():
    assert unclassified_modules() == [], (
        "new chaosfil submodules: add them to PUBLIC_MODULES (with a page in docs/api/) or "
        "INTERNAL_MODULES in tests/public_api.py"
    )


def test_every_public_module_has_a_page():
    pages = {p for p, kind, _q in documented_entries() if kind in ("automodule", "module")}
    modules = {q for _p, kind, q in documented_entries() if kind in ("automodule", "module")}
    assert pages, "no API pages found"
    missing = [m for m in PUBLIC_MODULES if m not in modules]
    assert missing == [], f"public modules without an API page in {API_DIR}: {missing}"


def test_every_documented_name_exists():
    stale = []
    for page, _kind, qual in documented_entries():
        try:
            resolve(qual)
        except (ImportError, AttributeError):
            stale.append(f"{page}: {qual}")
    assert stale == [], f"API pages name objects that do not exist: {stale}"


def test_every_public_name_is_documented():
    ids, names = _documented()
    missing = []
    for modname, name, obj in public_objects():
        if kind_of(obj) == "data":
            ok = f"{modname}.{name}" in names or any(
                q.rsplit(".", 1)[-1] == name and resolve(q) is obj for q in names
            )
        else:
            ok = id(obj) in ids
        if not ok:
            missing.append(f"{modname}.{name}")
    assert missing == [], f"public names missing from docs/api/*.md: {missing}"


def test_top_level_table_lists_all_of_chaosfil():
    """The API index's table names every ``chaosfil.__all__`` entry (by its object)."""
    text = (API_DIR / "index.md").read_text(encoding="utf-8")
    listed = set()
    for entry in re.findall(r"^   ~(\S+)$", text, re.M):
        listed.add(id(resolve(f"chaosfil.{entry}")))
    for mod in re.findall(r":mod:`(chaosfil[\w.]*)`", text):
        listed.add(id(resolve(mod)))
    data = set(re.findall(r"^\.\. data:: (\S+)$", text, re.M))
    missing = [
        n
        for n in chaosfil.__all__
        if (
            n not in data
            if kind_of(getattr(chaosfil, n)) == "data"
            else id(getattr(chaosfil, n)) not in listed
        )
    ]
    assert missing == [], f"chaosfil.__all__ names missing from docs/api/index.md: {missing}"


#: Public callables whose docstring has no Examples section yet (to be emptied, not grown).
NOT_YET: set[str] = set()


def _callables() -> list[tuple[str, object]]:
    """Each public function and class once, named on its module's page (``chaosfil`` last)."""
    seen, out = set(), []
    objs = public_objects()
    for modname, name, obj in [o for o in objs if o[0] != "chaosfil"] + [
        o for o in objs if o[0] == "chaosfil"
    ]:
        if kind_of(obj) in ("function", "class") and id(obj) not in seen:
            seen.add(id(obj))
            out.append((f"{modname}.{name}", obj))
    return out


@pytest.mark.parametrize("qual, obj", _callables(), ids=[q for q, _ in _callables()])
def test_public_callable_has_an_example(qual, obj):
    if kind_of(obj) == "class" and getattr(obj, "__module__", "").startswith("typing"):
        pytest.skip("a typing alias, not a class")
    if qual in NOT_YET:
        pytest.skip("no example yet (NOT_YET in tests/test_api_documented.py)")
    assert examples_section(obj), f"{qual}: the docstring has no Examples section with >>>"


def test_not_yet_names_exist_and_still_lack_examples():
    """The allowance only shrinks: a name that got its example leaves NOT_YET."""
    quals = dict(_callables())
    for q in sorted(NOT_YET & quals.keys()):  # a name that went away needs no allowance
        assert not examples_section(quals[q]), f"{q} has an example now: remove it from NOT_YET"
