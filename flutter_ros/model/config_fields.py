"""The field specifications of the fin configuration: what each field means, its units and its range.

:class:`FieldSpec` rides on every field of the records in :mod:`flutter_ros.model.config` (as dataclass
field metadata) and checks a value against it, raising :class:`ConfigError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

__all__ = ["ConfigError", "FieldSpec", "spec_field", "validate_section"]


class ConfigError(ValueError):
    """An invalid configuration value; the message names the field and the allowed range."""


@dataclass(frozen=True)
class FieldSpec:
    """What a configuration field means: ``description``, ``units`` (``"-"``: a ratio or a choice), the
    allowed range [``minimum``, ``maximum``] (``None``: unbounded that side; ``min_exclusive``: the minimum
    itself is not allowed) or, for a string field, its ``choices``."""

    description: str
    units: str = "-"
    minimum: float | None = None
    maximum: float | None = None
    min_exclusive: bool = False
    choices: tuple[str, ...] | None = None

    def range_text(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        lo = "-inf" if self.minimum is None else repr(self.minimum)
        hi = "inf" if self.maximum is None else repr(self.maximum)
        left = "(" if self.min_exclusive or self.minimum is None else "["
        right = "]" if self.maximum is not None else ")"
        return f"{left}{lo}, {hi}{right}"

    def check(self, name: str, value: Any) -> None:
        """Raise :class:`ConfigError` (quoting the dotted field ``name``) unless ``value`` is one of the
        choices or a finite number in the range; a bool always passes (bool fields carry no range)."""
        if self.choices is not None:
            if value not in self.choices:
                raise ConfigError(f"{name} = {value!r} is not allowed: must be {self.range_text()}")
            return
        if isinstance(value, bool):
            return
        if not isinstance(value, (int, float)):
            raise ConfigError(f"{name} = {value!r} must be a number in {self.range_text()}")
        v = float(value)
        if not math.isfinite(v):
            raise ConfigError(f"{name} = {value!r} must be finite, in {self.range_text()}")
        if self.minimum is not None and (v < self.minimum or (self.min_exclusive and v == self.minimum)):
            raise ConfigError(f"{name} = {value!r} is out of range: must be in {self.range_text()} [{self.units}]")
        if self.maximum is not None and v > self.maximum:
            raise ConfigError(f"{name} = {value!r} is out of range: must be in {self.range_text()} [{self.units}]")


def spec_field(default: Any, spec: FieldSpec) -> Any:
    """A dataclass field with ``default`` [the field's units] and its :class:`FieldSpec` ``spec`` as metadata."""
    return field(default=default, metadata={"spec": spec})


def validate_section(section: Any, prefix: str) -> None:
    """Check every field of the configuration record ``section`` against its spec, naming it ``prefix.field``
    in the :class:`ConfigError` raised."""
    for f in fields(section):
        f.metadata["spec"].check(f"{prefix}.{f.name}", getattr(section, f.name))
