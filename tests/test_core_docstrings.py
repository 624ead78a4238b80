"""Every public function, method and record field of the documented core modules names each of its
arguments in a numpydoc entry (python-control's rule; flutter_ros.analysis has its own test)."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from collections.abc import Callable, Iterator
from typing import Any, Protocol

import pytest

from tests.analysis.test_analysis_docstrings import documented

MODULES = (
    "flutter_ros.extras",
    "flutter_ros.model.system",
    "flutter_ros.integrate.base",
    "flutter_ros.integrate.batch_base",
    "flutter_ros.integrate.batch_dense",
    "flutter_ros.integrate.methods",
    "flutter_ros.integrate.stepper_batch",
    "flutter_ros.integrate.region_tables",
    "flutter_ros.integrate.compiled",
    "flutter_ros.integrate.exact",
    "flutter_ros.integrate.henon",
    "flutter_ros.integrate.propagator",
    "flutter_ros.integrate.step_table",
    "flutter_ros.integrate.switching",
    "flutter_ros.studies.simulate",
    "flutter_ros.studies.figures",
    "flutter_ros.analysis.trajectory",
)


def _public() -> Iterator[tuple[str, Any]]:
    for module_name in MODULES:
        module = importlib.import_module(module_name)
        for name in module.__all__:
            obj = getattr(module, name)
            if getattr(obj, "__module__", None) != module_name:
                continue  # re-exported, checked where it is defined
            yield f"{module_name}.{name}", obj


def _callables() -> Iterator[tuple[str, Callable[..., Any]]]:
    for name, obj in _public():
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            if "__init__" in vars(obj) and Protocol not in obj.__mro__:
                yield name, obj
            for meth_name, meth in vars(obj).items():
                if inspect.isfunction(meth) and not meth_name.startswith("_"):
                    yield f"{name}.{meth_name}", meth


@pytest.mark.parametrize(("name", "func"), list(_callables()), ids=lambda v: v if isinstance(v, str) else "")
def test_arguments_are_documented(name: str, func: Callable[..., Any]) -> None:
    doc = inspect.getdoc(func) or ""
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    if "Parameters" not in doc:
        assert len(params) <= 1 or all(p in doc for p in params), f"{name} documents no parameters"
        return
    missing = [p for p in params if not documented(doc, p)]
    assert not missing, f"{name}: undocumented {missing}"


@pytest.mark.parametrize(("name", "cls"), [(n, o) for n, o in _public() if dataclasses.is_dataclass(o)],
                         ids=lambda v: v if isinstance(v, str) else "")
def test_record_fields_are_documented(name: str, cls: type) -> None:
    doc = inspect.getdoc(cls) or ""
    missing = [f.name for f in dataclasses.fields(cls) if not documented(doc, f.name)]
    assert not missing, f"{name}: undocumented fields {missing}"
