"""A :class:`FinSample` as the node's messages, serialized once (the same CDR bytes are published and
recorded): JointState (joints ``alpha``, ``beta``), WrenchStamped (hinge moment), Vector3Stamped
(flight condition), the actuator's JointState (joint ``fin_actuator``) and the /clock message.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from flutter_ros.fin.simulation import FinSample
from flutter_ros.fin.topics import ACTUATOR_JOINT, JOINT_NAMES

__all__ = ["BODY_FRAME", "HINGE_FRAME", "JOINT_NAMES", "StateEncoder", "stamp"]

#: Frames (docs/node.md): x forward, y to starboard along the hinge axis (+y rotation: nose / leading edge
#: up), z down.
HINGE_FRAME = "fin_hinge"
BODY_FRAME = "fin_body"


def stamp(ns: int) -> Time:
    """``ns`` [ns, ≥ 0] as a builtin_interfaces Time (whole seconds and the nanoseconds left over)."""
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


class StateEncoder:
    """Reuses one message of each type; every call returns freshly serialized bytes."""

    def __init__(self) -> None:
        self._joint = JointState(name=list(JOINT_NAMES))
        self._joint.header.frame_id = BODY_FRAME
        self._actuator = JointState(name=[ACTUATOR_JOINT])
        self._actuator.header.frame_id = BODY_FRAME
        self._wrench = WrenchStamped()
        self._wrench.header.frame_id = HINGE_FRAME
        self._flight = Vector3Stamped()
        self._flight.header.frame_id = BODY_FRAME
        self._clock = Clock()

    def joint_state(self, s: FinSample) -> bytes:
        """position [rad], velocity [rad/s], effort [N·m]: pitch-support moment (alpha), hinge moment (beta)."""
        m = self._joint
        m.header.stamp = stamp(s.stamp_ns)
        m.position = [s.alpha, s.beta]
        m.velocity = [s.alpha_rate, s.beta_rate]
        m.effort = [s.pitch_moment, s.hinge_moment]
        return serialize_message(m)

    def actuator_state(self, s: FinSample) -> bytes:
        """The actuator's actual position (the band centre) [rad], rate [rad/s] and the hinge moment it carries
        [N·m]."""
        m = self._actuator
        m.header.stamp = stamp(s.stamp_ns)
        m.position = [s.offset]
        m.velocity = [s.offset_rate]
        m.effort = [s.hinge_moment]
        return serialize_message(m)

    def hinge_moment(self, s: FinSample) -> bytes:
        """torque.y = the structural moment through the actuator [N·m]; force and torque.x/z zero."""
        m = self._wrench
        m.header.stamp = stamp(s.stamp_ns)
        m.wrench.torque.y = s.hinge_moment
        return serialize_message(m)

    def flight_condition(self, s: FinSample) -> bytes:
        """x = U∞ [m/s], y = V = U∞/(ω0 L), z = actuator offset [rad]."""
        m = self._flight
        m.header.stamp = stamp(s.stamp_ns)
        m.vector.x, m.vector.y, m.vector.z = s.airspeed_mps, s.speed_nd, s.offset
        return serialize_message(m)

    def clock(self, ns: int) -> bytes:
        """The /clock message at sim time ``ns`` [ns]."""
        self._clock.clock = stamp(ns)
        return serialize_message(self._clock)
