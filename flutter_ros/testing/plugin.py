"""pytest plugin (entry point ``pytest11: flutter_ros``): isolated ROS domains, the ``fin_sim`` fixture,
and the bag of a failed test kept and named in the failure message.

Fixtures
--------
``ros_domain``
    A ROS_DOMAIN_ID for this test, leased host-wide (:mod:`flutter_ros.testing.domains`) so that no
    other test run on the machine uses it at the same time, exported with
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` for the test and its child processes.
``fin_sim``
    A :class:`~flutter_ros.testing.harness.FinSim` on that domain (options from
    ``@pytest.mark.fin_sim(mode=..., launch=..., period=..., parameters={...})``); its bags go to a
    temporary folder, deleted when the test passes and kept, with the path in the report, when it fails.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from flutter_ros.executables import command_hint
from flutter_ros.testing.domains import lease_domain
from flutter_ros.testing.harness import FinSim, SimOptions

__all__ = ["pytest_addoption", "pytest_configure", "ros_domain", "fin_sim"]

_BAGS_KEY = pytest.StashKey[list]()


def pytest_addoption(parser: pytest.Parser) -> None:
    """Add ``--flutter-ros-keep-bags`` (keep the bags of passing tests too) to pytest's ``parser``."""
    group = parser.getgroup("flutter_ros")
    group.addoption("--flutter-ros-keep-bags", action="store_true",
                    help="keep the MCAP bags of passing tests too")


def pytest_configure(config: pytest.Config) -> None:
    """Register the ``fin_sim(**options)`` marker in pytest's ``config``."""
    config.addinivalue_line("markers", "fin_sim(**options): SimOptions of the fin_sim fixture")


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    with lease_domain() as lease:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(lease.domain_id))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        yield lease.domain_id


@pytest.fixture
def fin_sim(request: pytest.FixtureRequest, ros_domain: int,
            tmp_path_factory: pytest.TempPathFactory) -> Iterator[FinSim]:
    marker = request.node.get_closest_marker("fin_sim")
    options = SimOptions(**marker.kwargs) if marker is not None else SimOptions()
    folder = tmp_path_factory.mktemp(f"bags_{request.node.name[:40]}", numbered=True)
    sim = FinSim(ros_domain, Path(folder), options)
    request.node.stash[_BAGS_KEY] = sim.bags
    yield sim
    report = getattr(request.node, "_flutter_ros_call_report", None)
    failed = report is not None and report.failed
    if not failed and not request.config.getoption("--flutter-ros-keep-bags"):
        shutil.rmtree(folder, ignore_errors=True)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()
    if report.when != "call":
        return
    item._flutter_ros_call_report = report  # type: ignore[attr-defined]
    bags = item.stash.get(_BAGS_KEY, None)
    if report.failed and bags:
        lines = [f"kept bag: {b}    (inspect: {command_hint(f'analyze {b}')})" for b in bags if b.exists()]
        if lines:
            text = "\n".join(lines)
            longrepr = report.longrepr
            if hasattr(longrepr, "addsection"):
                longrepr.addsection("flutter_ros: bags of this test", text)
            report.sections.append(("flutter_ros bags", text))
