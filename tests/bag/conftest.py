"""Fixtures of the bag tests; the plain helpers live in ``bag_helpers`` (imported by name, so that no
other folder's conftest can shadow them)."""

from tests.bag.bag_helpers import fixtures_dir, js_checker, sample_bag  # noqa: F401  (fixtures)
