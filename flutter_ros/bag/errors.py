"""Error types of :mod:`flutter_ros.bag`: one base class, one subclass per layer."""

from __future__ import annotations

__all__ = ["BagError", "BagReaderError", "BagRepairError", "BagWriterError", "SchemaError"]


class BagError(Exception):
    """Base class of every error raised by :mod:`flutter_ros.bag`."""


class SchemaError(BagError):
    """A message type name is malformed or its definition is not installed."""


class BagWriterError(BagError):
    """A bag cannot be created or written (existing directory, unwritable folder, unknown topic...)."""


class BagReaderError(BagError):
    """A bag cannot be opened or does not hold what was asked for."""


class BagRepairError(BagError):
    """An unfinished bag cannot be repaired (in use, no MCAP file, not an MCAP file...)."""
