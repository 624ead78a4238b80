"""Every module of flutter_ros has a docstring, and every public class, function and method in it has one
that names each of its arguments: a numpydoc ``Parameters`` entry (python-control's rule), or, for a
docstring without a ``Parameters`` section, the argument's name in the text (one argument may go unnamed
when the summary says what it is); records (dataclasses) document each field.

The gaps that existed when this test was widened to the whole package are listed in
``tests/docstring_gaps.txt`` (``<check>:<name>``, one a line) and marked as strict expected failures: a
new gap fails, and so does a listed one that has been closed (remove its line), so the list only shrinks.

Public means: defined in that module (re-exports are checked where they are defined) and listed in its
``__all__``, or, in a module without one, not starting with ``_``; for methods, not starting with ``_``.
A record field may also be documented by a ``#:`` comment on or above its line.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol

import pytest

import flutter_ros

#: modules that run as scripts only (no public API of their own)
SCRIPTS = {"flutter_ros.__main__"}
GAPS_FILE = Path(__file__).with_name("docstring_gaps.txt")
KNOWN_GAPS = {line.strip() for line in GAPS_FILE.read_text(encoding="utf-8").splitlines()
              if line.strip() and not line.startswith("#")}


def documented(doc: str, name: str) -> bool:
    """True if ``name`` starts a numpydoc entry (``name : type`` or ``a, name : type``)."""
    return re.search(rf"^\s*(?:[\w*]+,\s*)*\*{{0,2}}{re.escape(name)}(?:,\s*[\w*]+)*\s*(?::|$)", doc, re.M) is not None


def _modules() -> list[ModuleType]:
    names = [info.name for info in pkgutil.walk_packages(flutter_ros.__path__, "flutter_ros.")]
    return [importlib.import_module(name) for name in ["flutter_ros", *sorted(names)] if name not in SCRIPTS]


MODULES = _modules()


def _public_names(module: ModuleType) -> list[str]:
    if hasattr(module, "__all__"):
        return list(module.__all__)
    return [name for name in vars(module) if not name.startswith("_")]


def _public() -> Iterator[tuple[str, Any]]:
    for module in MODULES:
        for name in _public_names(module):
            obj = getattr(module, name)
            defined_here = getattr(obj, "__module__", None) == module.__name__
            if defined_here and (inspect.isclass(obj) or inspect.isfunction(obj)):
                yield f"{module.__name__}.{name}", obj


def _callables() -> Iterator[tuple[str, Callable[..., Any]]]:
    for name, obj in _public():
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            init = vars(obj).get("__init__")
            # a record's generated __init__ (code from "<string>") takes its fields: the fields check covers it
            written = inspect.isfunction(init) and init.__code__.co_filename != "<string>"
            if written and Protocol not in obj.__mro__:
                yield name, obj
            for meth_name, meth in vars(obj).items():
                function = meth.__func__ if isinstance(meth, (staticmethod, classmethod)) else meth
                if inspect.isfunction(function) and not meth_name.startswith("_"):
                    yield f"{name}.{meth_name}", function


def _cases(check: str, items: Iterable[tuple[str, Any]]) -> list[Any]:
    """pytest params of ``(name, obj)``, the known gaps of ``check`` marked as strict expected failures."""
    gap = pytest.mark.xfail(strict=True, reason=f"known gap, listed in {GAPS_FILE.name}")
    return [pytest.param(name, obj, id=name, marks=[gap] if f"{check}:{name}" in KNOWN_GAPS else [])
            for name, obj in items]


@pytest.mark.parametrize(("name", "module"), _cases("module", ((m.__name__, m) for m in MODULES)))
def test_every_module_has_a_docstring(name: str, module: ModuleType) -> None:
    assert (module.__doc__ or "").strip(), f"{module.__name__} has no docstring"


@pytest.mark.parametrize(("name", "obj"), _cases("docstring", _public()))
def test_every_public_class_and_function_has_a_docstring(name: str, obj: Any) -> None:
    assert (inspect.getdoc(obj) or "").strip(), f"{name} has no docstring"


@pytest.mark.parametrize(("name", "func"), _cases("arguments", _callables()))
def test_arguments_are_documented(name: str, func: Callable[..., Any]) -> None:
    doc = inspect.getdoc(func) or ""
    params = [p for p, spec in inspect.signature(func).parameters.items()
              if p not in ("self", "cls") and spec.kind not in (spec.VAR_POSITIONAL, spec.VAR_KEYWORD)]
    if "Parameters" not in doc:
        unnamed = [p for p in params if not re.search(rf"\b{re.escape(p)}\b", doc)]
        assert len(unnamed) <= (1 if len(params) == 1 else 0), f"{name} documents no parameters: {unnamed}"
        return
    missing = [p for p in params if not documented(doc, p)]
    assert not missing, f"{name}: undocumented {missing}"


@pytest.mark.parametrize(("name", "cls"), _cases("fields", ((n, o) for n, o in _public()
                                                         if dataclasses.is_dataclass(o))))
def test_record_fields_are_documented(name: str, cls: type) -> None:
    doc = inspect.getdoc(cls) or ""
    source = inspect.getsource(cls)
    def commented(field: str) -> bool:  # a ``#:`` comment above the field or on its line
        pattern = rf"(#:[^\n]*\n\s*{re.escape(field)}\s*:|^\s*{re.escape(field)}\s*:[^\n]*#:)"
        return re.search(pattern, source, re.M) is not None

    missing = [f.name for f in dataclasses.fields(cls)
               if not re.search(rf"\b{re.escape(f.name)}\b", doc) and not commented(f.name)]
    assert not missing, f"{name}: undocumented fields {missing}"


def test_every_listed_gap_is_a_case() -> None:
    """A line of the gaps file that names nothing the checks see (a renamed or removed object) is stale."""
    cases = {f"module:{m.__name__}" for m in MODULES}
    cases |= {f"docstring:{name}" for name, _ in _public()}
    cases |= {f"arguments:{name}" for name, _ in _callables()}
    cases |= {f"fields:{name}" for name, obj in _public() if dataclasses.is_dataclass(obj)}
    stale = sorted(KNOWN_GAPS - cases)
    assert not stale, f"remove from {GAPS_FILE.name}: {stale}"
