"""qos.py: rosbag2 v9 QoS, the metadata.yaml sequence and the identical channel-metadata string."""

from __future__ import annotations

import pytest
import yaml
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from flutter_ros.bag.errors import BagError
from flutter_ros.bag.qos import INFINITE, QosProfile, parse_qos_profiles, qos_sequence, qos_yaml

# The example of shared/formats/rosbag2_mcap.md §3.2, written out.
DOC_EXAMPLE = (
    "- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n"
    "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  liveliness: automatic\n"
    "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  avoid_ros_namespace_conventions: false"
)


def test_default_profile_is_the_documented_string():
    assert qos_yaml(QosProfile()) == DOC_EXAMPLE


def test_rclpy_profile_with_unspecified_durations_reads_as_infinite():
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC)
    assert qos_yaml(profile) == DOC_EXAMPLE


def test_sequence_and_string_hold_the_same_content():
    profile = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, deadline=Duration(seconds=1, nanoseconds=5))
    sequence = qos_sequence(profile)
    assert yaml.safe_load(qos_yaml(profile)) == sequence
    assert sequence[0]["reliability"] == "best_effort"
    assert sequence[0]["durability"] == "transient_local"
    assert sequence[0]["deadline"] == {"sec": 1, "nsec": 5}
    assert list(sequence[0]) == ["history", "depth", "reliability", "durability", "deadline", "lifespan",
                                 "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def test_v8_integer_profiles_parse_to_the_same_profile():
    v8 = ("- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 9223372036\n"
          "    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n"
          "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
          "  avoid_ros_namespace_conventions: false")
    assert parse_qos_profiles(v8) == (QosProfile(),)
    assert parse_qos_profiles(DOC_EXAMPLE) == (QosProfile(),)


def test_plain_dict_and_several_profiles():
    profiles = qos_sequence([{"reliability": "best_effort", "depth": 1}, QosProfile(durability="transient_local")])
    assert [p["reliability"] for p in profiles] == ["best_effort", "reliable"]
    assert profiles[0]["deadline"] == {"sec": INFINITE[0], "nsec": INFINITE[1]}
    assert qos_yaml(profiles).count("- history") == 2
    assert parse_qos_profiles("") == ()


@pytest.mark.parametrize("bad", [{"reliability": "sometimes"}, {"history": 9}, {"colour": "red"}])
def test_invalid_profiles_raise(bad):
    with pytest.raises(BagError):
        qos_sequence(bad)


def test_to_rclpy_for_republishing():
    recorded = parse_qos_profiles(
        "- history: unknown\n  depth: 0\n  reliability: best_effort\n  durability: transient_local\n"
        "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n"
        "    nsec: 854775807\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n"
        "    nsec: 854775807\n  avoid_ros_namespace_conventions: false")[0]
    profile = recorded.to_rclpy()
    assert profile.history == HistoryPolicy.KEEP_LAST and profile.depth == 10
    assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert profile.deadline == Duration()
