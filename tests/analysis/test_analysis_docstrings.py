"""Every public function and method of flutter_ros.analysis documents each of its arguments."""

import dataclasses
import inspect
import re

import pytest

import flutter_ros.analysis as analysis
from flutter_ros.commands import analyze


def documented(doc, name):
    """True if ``name`` starts a numpydoc entry (``name : type`` or ``a, name : type``)."""
    return re.search(rf"^\s*(?:[\w*]+,\s*)*\*{{0,2}}{re.escape(name)}(?:,\s*[\w*]+)*\s*(?::|$)", doc, re.M) is not None


def public_callables():
    for name in analysis.__all__:
        obj = getattr(analysis, name)
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            for meth_name, meth in vars(obj).items():
                if inspect.isfunction(meth) and not meth_name.startswith("_"):
                    yield f"{name}.{meth_name}", meth
    yield "analyze.default_output_dir", analyze.default_output_dir


@pytest.mark.parametrize(("name", "func"), list(public_callables()), ids=lambda v: v if isinstance(v, str) else "")
def test_arguments_are_documented(name, func):
    doc = inspect.getdoc(func) or ""
    params = [p for p in inspect.signature(func).parameters if p != "self"]
    if "Parameters" not in doc:
        assert len(params) <= 1 or all(p in doc for p in params), f"{name} documents no parameters"
        return
    missing = [p for p in params if not documented(doc, p)]
    assert not missing, f"{name}: undocumented {missing}"


@pytest.mark.parametrize("name", [n for n in analysis.__all__ if dataclasses.is_dataclass(getattr(analysis, n))])
def test_dataclass_fields_are_documented(name):
    cls = getattr(analysis, name)
    doc = inspect.getdoc(cls) or ""
    missing = [f.name for f in dataclasses.fields(cls) if not documented(doc, f.name)]
    assert not missing, f"{name}: undocumented fields {missing}"
