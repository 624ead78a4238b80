"""The Foxglove protocol client of the tests: tests/ros/foxglove_js/client.js (@foxglove/ws-protocol's own
client over ws, subprotocol foxglove.sdk.v1, CDR decoded by @foxglove/rosmsg2-serialization), its npm packages
installed once outside the repo as tests/bag/js's are."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from tests.bag.bag_helpers import npm_modules

JS_DIR = Path(__file__).resolve().parent / "foxglove_js"

#: ``run(url, scenario, **arguments)`` → the client's JSON answer
FoxgloveClient = Callable[..., dict[str, Any]]


def client_fixture() -> Callable[[], FoxgloveClient]:
    """A module-scoped fixture that runs one scenario of client.js against a server (the scenarios: the script's
    header); a test module takes it with ``fox = client_fixture()``, as rosharness's ``ros``."""

    @pytest.fixture(scope="module")
    def fox() -> FoxgloveClient:
        return _client()

    return fox


def _client() -> FoxgloveClient:
    node, modules = npm_modules(JS_DIR, "foxglove-ws-check")

    def run(url: str, scenario: str, timeout: float = 60.0, **arguments: Any) -> dict[str, Any]:
        env = dict(os.environ, NODE_PATH=str(modules))
        command = [node, str(JS_DIR / "client.js"), url, scenario]
        if arguments:
            command.append(json.dumps(arguments))
        done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=timeout)
        assert done.returncode == 0, f"client.js {scenario} failed:\n{done.stderr[-3000:]}"
        result: dict[str, Any] = json.loads(done.stdout)
        return result

    return run
