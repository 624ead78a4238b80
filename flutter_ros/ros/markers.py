"""The fin in 3-D: the body and the fin as visualization_msgs markers in frame ``world`` that pitch with α and
rotate with β, serialized once and re-stamped and re-posed per frame; and the robot description (the shipped
URDF, expanded with the node's topic names) for ``/robot_description``.

``world`` is the URDF's root, its origin on the pitch axis, REP-103 (x forward, y left, z up: what RViz and
Foxglove draw upright); the sim's frames (docs/node.md: x forward, y starboard along the pitch and hinge axis,
z down) are a half turn about x from it, as the URDF's ``fin_base``. Drawn: the body as a cylinder of its largest
diameter τL over its length L, the fin's two delta panels with the planform of the model
(:mod:`flutter_ros.model.geometry`).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from flutter_ros.fin.topics import ROBOT_DESCRIPTION
from flutter_ros.model.config import FinConfig
from flutter_ros.model.geometry import geometry_from_config

__all__ = ["FRAME", "FinMarkers", "MARKERS_QOS", "ROBOT_DESCRIPTION_QOS", "SimDisplay", "URDF_FILE",
           "fin_panel_points", "robot_description", "urdf_path"]

#: The markers' frame: the URDF's root link (its origin on the pitch axis, z up).
FRAME = "world"
#: The robot description the sim publishes (installed under share/flutter_ros/urdf).
URDF_FILE = "flutter_fin.urdf.xacro"

_BODY, _FIN = 0, 1
_POSE = struct.Struct("<7d")  # position x, y, z, orientation x, y, z, w
_STAMP = struct.Struct("<iI")


def fin_panel_points(config: FinConfig) -> list[tuple[float, float, float]]:
    """The fin's two delta panels as a triangle list [m], in a frame at the hinge (x forward, y starboard).

    Each panel is the triangle of its root leading edge (x0, a(x0)), root trailing edge (xf, a(xf)) and tip
    (xf, s(xf)) of the model's planform: a the body radius, s the local semi-span, x aft from the nose.
    """
    geometry = geometry_from_config(config)
    length = config.reference.length
    x0, xf, hinge = config.wing.x_leading, config.wing.x_trailing, config.wing.hinge
    root_le, root_te = float(geometry.radius(np.array([x0]))[0]), float(geometry.radius(np.array([xf]))[0])
    tip = float(geometry.span(np.array([xf]))[0])
    points = []
    for side in (1.0, -1.0):
        for x, y in ((x0, root_le), (xf, root_te), (xf, tip)):
            points.append(((hinge - x) * length, side * y * length, 0.0))
    return points


def _in_world(angle: float) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) in ``world`` of a rotation by ``angle`` [rad] about the sim's +y (starboard):
    the half turn about x from world to the sim's frames, then the rotation, q_x(π) ⊗ q_y(angle)."""
    return math.cos(angle / 2.0), 0.0, math.sin(angle / 2.0), 0.0


class FinMarkers:
    """The MarkerArray of one configuration; :meth:`render` gives its CDR bytes for a state.

    The array is serialized once; a frame rewrites the two markers' stamps and poses in a copy of those bytes
    (their offsets found by serializing with two values of each field), a few microseconds instead of the
    fraction of a millisecond rclpy takes to serialize a MarkerArray.

    Parameters
    ----------
    config : FinConfig
        The model: body length L [m] and thickness τ, pitch axis, wing stations, hinge, planform.
    """

    def __init__(self, config: FinConfig) -> None:
        length = config.reference.length
        self._pitch_axis = config.body.pitch_axis
        self._length = length
        #: the cylinder's centre and the hinge, forward of the pitch axis [m]
        self._body_x = (self._pitch_axis - 0.5) * length
        self._hinge_x = (self._pitch_axis - config.wing.hinge) * length
        self._build = lambda: self._message(config)
        self._template = serialize_message(self._build())
        self._pose_offsets = [self._offset(lambda m, v, i=i: self._set_pose(m, i, v), 8 * 7) for i in (_BODY, _FIN)]
        self._stamp_offsets = [self._offset(lambda m, v, i=i: self._set_stamp(m, i, v), 8) for i in (_BODY, _FIN)]

    @staticmethod
    def _message(config: FinConfig) -> MarkerArray:
        length = config.reference.length
        diameter = config.body.tau * length
        body = Marker(ns="flutter_fin", id=_BODY, type=Marker.CYLINDER, action=Marker.ADD)
        body.scale.x = body.scale.y = diameter
        body.scale.z = length
        body.color.r, body.color.g, body.color.b, body.color.a = 0.6, 0.6, 0.65, 1.0
        fin = Marker(ns="flutter_fin", id=_FIN, type=Marker.TRIANGLE_LIST, action=Marker.ADD)
        fin.scale.x = fin.scale.y = fin.scale.z = 1.0
        fin.points = [Point(x=x, y=y, z=z) for x, y, z in fin_panel_points(config)]
        fin.color.r, fin.color.g, fin.color.b, fin.color.a = 0.85, 0.2, 0.15, 1.0
        for marker in (body, fin):
            marker.header.frame_id = FRAME
            marker.pose.orientation.w = 1.0
        return MarkerArray(markers=[body, fin])

    @staticmethod
    def _set_pose(message: MarkerArray, index: int, value: float) -> None:
        pose = message.markers[index].pose
        for vector in (pose.position, pose.orientation):
            for axis in ("x", "y", "z"):
                setattr(vector, axis, value)
        pose.orientation.w = value

    @staticmethod
    def _set_stamp(message: MarkerArray, index: int, value: float) -> None:
        stamp = message.markers[index].header.stamp
        stamp.sec, stamp.nanosec = int(value), int(value)

    def _offset(self, change: Callable[[MarkerArray, float], None], size: int) -> int:
        """Where a field of ``size`` bytes sits in the serialized array: the bytes two values of it change."""
        changed = []
        for value in (3.0, 5.0):
            message = self._build()
            change(message, value)
            changed.append(serialize_message(message))
        diff = [i for i, (a, b) in enumerate(zip(changed[0], changed[1])) if a != b]
        start = diff[0] - diff[0] % 4 if size == 8 else diff[0] - (diff[0] - 4) % 8
        if diff[-1] >= start + size or len(changed[0]) != len(self._template):
            raise AssertionError(f"marker field not contiguous at {diff}")  # a message layout this does not know
        return start

    def render(self, alpha: float, beta: float, stamp_ns: int) -> bytes:
        """The MarkerArray's CDR bytes: the body pitched by ``alpha`` about the pitch axis, the fin by
        ``alpha + beta`` about its hinge [rad], both stamped ``stamp_ns`` [ns, ≥ 0]."""
        data = bytearray(self._template)
        ca, sa = math.cos(alpha), math.sin(alpha)
        # R_y(alpha) (x, 0, 0) = (x cos a, 0, -x sin a) in the sim's z-down frame; z flips in world: nose up is +z
        body = (self._body_x * ca, 0.0, self._body_x * sa, *_in_world(alpha + math.pi / 2.0))  # cylinder axis z -> x
        fin = (self._hinge_x * ca, 0.0, self._hinge_x * sa, *_in_world(alpha + beta))
        for offset, pose in zip(self._pose_offsets, (body, fin)):
            _POSE.pack_into(data, offset, *pose)
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        for offset in self._stamp_offsets:
            _STAMP.pack_into(data, offset, sec, nanosec)
        return bytes(data)


def urdf_path() -> Path:
    """The shipped ``urdf/flutter_fin.urdf.xacro``: the source tree's when running from one, else the install's."""
    source = Path(__file__).resolve().parents[2] / "urdf" / URDF_FILE
    if source.is_file():
        return source
    from flutter_ros.bag.schema import find_share_dir

    return find_share_dir("flutter_ros") / "urdf" / URDF_FILE


def robot_description(mappings: Mapping[str, str] | None = None, path: Path | None = None) -> str:
    """The URDF text: ``path`` (default :func:`urdf_path`) expanded by xacro with the arguments ``mappings``
    (``joint_commands_topic``, ``joint_states_topic``, ``max_offset``).

    Raises
    ------
    xacro.XacroException
        The file does not expand (a missing include, a bad argument).
    OSError
        The file cannot be read.
    """
    import xacro

    document = xacro.process_file(str(path or urdf_path()), mappings=dict(mappings or {}))
    return str(document.toprettyxml(indent="  "))


#: What Jazzy's controller_manager subscribes with (and robot_state_publisher offers): reliable, transient local.
ROBOT_DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Markers: reliable (RViz's default), keep the last one.
MARKERS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


class SimDisplay:
    """The sim's display outputs, on its executor: the markers at ``display.rate`` (the state read then, off the
    physics thread), the robot description once, and the Foxglove server's time.

    Parameters
    ----------
    node : FinSimNode
        The sim: settings, parameters (``display.angle_scale``), model, clock, logger.
    config : FinConfig
        The model drawn.
    server : SimFoxglove or None
        The node's Foxglove server: it gets the markers, the description and the time too.
    guard : callable
        The node's fault boundary for callbacks (``guard(where, callback)``).
    """

    def __init__(self, node: Any, config: FinConfig, server: Any | None,
                 guard: Callable[[str, Callable[[], None]], Callable[[], None]]) -> None:
        self._node = node
        self._server = server
        s = node.settings
        self._markers = FinMarkers(config) if s["display.markers"] else None
        self._topic = node.resolve_topic_name(s["topics.markers"])
        self._publisher = node.create_publisher(MarkerArray, self._topic, MARKERS_QOS) if self._markers else None
        #: frames rendered
        self.frames = 0
        if s["display.robot_description"]:
            self._publish_description(s)
        if self._markers is not None or server is not None:
            node.create_timer(1.0 / s["display.rate"], guard("display", self._tick))

    def _publish_description(self, s: Any) -> None:
        import xacro

        mappings = {"joint_commands_topic": self._node.resolve_topic_name(s["topics.joint_commands"]),
                    "joint_states_topic": self._node.resolve_topic_name(s["topics.joint_states"]),
                    "max_offset": repr(float(s["limits.max_offset"]))}
        try:
            text = robot_description(mappings)
        except (xacro.XacroException, OSError) as err:
            self._node.get_logger().warning(f"no /robot_description: {urdf_path()} does not expand: {err}")
            return
        message = String(data=text)
        self._node.create_publisher(String, ROBOT_DESCRIPTION.name, ROBOT_DESCRIPTION_QOS).publish(message)
        if self._server is not None:
            self._server.server.latch(ROBOT_DESCRIPTION.name, serialize_message(message), self._node.runner.clock_ns())

    def _tick(self) -> None:
        node = self._node
        stamp = node.runner.clock_ns()
        if self._markers is not None and self._publisher is not None:
            sample = node.sim.sample(stamp)
            scale = node.get_parameter("display.angle_scale").value
            data = self._markers.render(scale * sample.alpha, scale * sample.beta, stamp)
            self._publisher.publish(data)
            if self._server is not None:
                self._server.log(self._topic, data, stamp)
            self.frames += 1
        if self._server is not None:
            self._server.server.broadcast_time(stamp)
