"""QoS profiles of the sim node's topics (from the ``qos.*`` parameters) and the incompatible-QoS
reports, so that a peer whose QoS cannot match is named in the log and in /diagnostics.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy

__all__ = ["CLOCK_QOS", "DIAGNOSTICS_QOS", "describe_incompatible", "keep_last", "policy_name"]

#: rclcpp's ClockQoS (what use_sim_time subscribers request): best effort, keep last 1, volatile.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
#: What diagnostic_updater publishes with: reliable, keep last 10 (the aggregator requests this).
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)


def keep_last(reliability: str, depth: int) -> QoSProfile:
    """A volatile keep-last profile of ``depth`` messages; ``reliability`` is ``"best_effort"`` or ``"reliable"``."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy[reliability.upper()], durability=DurabilityPolicy.VOLATILE)


def policy_name(kind: QoSPolicyKind | int) -> str:
    """``RELIABILITY`` for the policy an incompatible-QoS event names."""
    return QoSPolicyKind(kind).name


def describe_incompatible(topic: str, ours: QoSProfile, peer: str, policy: str) -> str:
    """The log line for an incompatible ``peer`` ("publisher"/"subscription") on ``topic``.

    ``ours`` is this node's profile on the topic (its reliability, durability and depth are quoted),
    ``policy`` the name of the policy the event reports (:func:`policy_name`).
    """
    return (f"{topic}: a {peer} with incompatible QoS ({policy}) was discovered; no messages flow between it "
            f"and this node (ours: {ours.reliability.name.lower()}, {ours.durability.name.lower()}, "
            f"depth {ours.depth})")
