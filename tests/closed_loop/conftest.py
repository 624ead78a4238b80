"""The kit's pytest plugin: from the installed entry point, else (source tree) registered here; pytester
for the test of the failure report."""

from importlib.metadata import entry_points

_installed = any(ep.value == "flutter_ros.testing.plugin" for ep in entry_points(group="pytest11"))
pytest_plugins = ["pytester"] if _installed else ["pytester", "flutter_ros.testing.plugin"]
