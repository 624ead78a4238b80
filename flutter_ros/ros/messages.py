"""A :class:`FinSample` as the node's messages, serialized once (the same CDR bytes are published and
recorded): JointState (joints ``alpha``, ``beta``), WrenchStamped (hinge moment), Vector3Stamped
(flight condition), the actuator's JointState (joint ``fin_actuator``) and the /clock message.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time

from flutter_ros.fin.simulation import FinSample
from flutter_ros.fin.state_cdr import joint_state_encoder, stamped_vector_encoder, time_encoder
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
    """The state messages' CDR bytes straight from a sample (:class:`~flutter_ros.fin.state_cdr.FixedCdr`:
    the frames and joint names are fixed, so one ``struct.pack`` a message, no rclpy message objects: the
    physics tick's encoding costs a tenth of ``serialize_message``'s)."""

    def __init__(self) -> None:
        self._joint = joint_state_encoder(BODY_FRAME, tuple(JOINT_NAMES))
        self._actuator = joint_state_encoder(BODY_FRAME, (ACTUATOR_JOINT,))
        self._wrench = stamped_vector_encoder(HINGE_FRAME, 6)
        self._flight = stamped_vector_encoder(BODY_FRAME, 3)
        self._clock = time_encoder()

    def joint_state(self, s: FinSample) -> bytes:
        """position [rad], velocity [rad/s], effort [N·m]: pitch-support moment (alpha), hinge moment (beta)."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._joint.pack(sec, nanosec, s.alpha, s.beta, s.alpha_rate, s.beta_rate, s.pitch_moment,
                                s.hinge_moment)

    def actuator_state(self, s: FinSample) -> bytes:
        """The actuator's actual position (the band centre) [rad], rate [rad/s] and the hinge moment it carries
        [N·m]."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._actuator.pack(sec, nanosec, s.offset, s.offset_rate, s.hinge_moment)

    def hinge_moment(self, s: FinSample) -> bytes:
        """torque.y = the structural moment through the actuator [N·m]; force and torque.x/z zero."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._wrench.pack(sec, nanosec, 0.0, 0.0, 0.0, 0.0, s.hinge_moment, 0.0)

    def flight_condition(self, s: FinSample) -> bytes:
        """x = U∞ [m/s], y = V = U∞/(ω0 L), z = actuator offset [rad]."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._flight.pack(sec, nanosec, s.airspeed_mps, s.speed_nd, s.offset)

    def clock(self, ns: int) -> bytes:
        """The /clock message at sim time ``ns`` [ns]."""
        return self._clock.pack(*divmod(ns, 1_000_000_000))
