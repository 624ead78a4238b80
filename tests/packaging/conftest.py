"""Fixtures of the packaging tests (helpers in packaging_helpers.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from packaging_helpers import copy_package


@pytest.fixture
def package_copy(tmp_path: Path) -> Path:
    """A copy of the package sources at ``<tmp>/ws/src/flutter_ros``."""
    return copy_package(tmp_path)
