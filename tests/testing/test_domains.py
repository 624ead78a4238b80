"""Domain leases: exclusive host-wide, dropped with the process, and a domain with a foreign node skipped."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from flutter_ros.testing.domains import lease_domain

FOREIGN_NODE = textwrap.dedent("""
    import sys, time, rclpy
    rclpy.init(domain_id=int(sys.argv[1]))
    node = rclpy.create_node("foreign_sim")
    print("up", flush=True)
    time.sleep(60)
""")


def test_a_leased_domain_is_not_leased_twice(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("FLUTTER_ROS_DOMAIN_LOCK_DIR", str(tmp_path))
    with lease_domain([5, 6], start=0) as first, lease_domain([5, 6], start=0) as second:
        assert {first.domain_id, second.domain_id} == {5, 6}
    with lease_domain([5], start=0) as again:
        assert again.domain_id == 5  # released at the end of the block


def test_a_domain_with_a_node_that_took_no_lease_is_skipped(tmp_path, monkeypatch) -> None:
    # two domains no other flutter_ros run holds; then a private lock folder, as a run of a checkout
    # whose locks this one cannot see: only the graph check tells the busy domain
    with lease_domain() as busy_lease, lease_domain() as spare_lease:
        busy, spare = busy_lease.domain_id, spare_lease.domain_id
        monkeypatch.setenv("FLUTTER_ROS_DOMAIN_LOCK_DIR", str(tmp_path))
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        foreign = subprocess.Popen([sys.executable, "-c", FOREIGN_NODE, str(busy)], stdout=subprocess.PIPE,
                                   text=True, env=env)
        try:
            assert foreign.stdout.readline().strip() == "up"
            # one probe per domain and process: a second participant of this process on the same domain
            # can reuse the first one's GUID and wait out its lease before it is told of the node again
            with lease_domain([busy, spare], start=0, check_empty=True) as lease:
                assert lease.domain_id == spare
            with lease_domain([busy, spare], start=0) as lease:
                assert lease.domain_id == busy  # without the check only the lock files count
        finally:
            foreign.kill()
            foreign.wait()
    with pytest.raises(ValueError):
        lease_domain([])
