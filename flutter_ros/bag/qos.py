"""QoS profiles in rosbag2's v9 form: the ``offered_qos_profiles`` sequence of metadata.yaml and the
identical YAML string of the MCAP channel metadata (shared/formats/rosbag2_mcap.md §2 and §3.2).

Policies are written as rmw's strings (``keep_last``, ``reliable``...), durations as ``{sec, nsec}``
integers with rmw's "infinite" (``9223372036.854775807`` s) for rclpy's unspecified 0 duration, which
is what ``get_publishers_info_by_topic`` reports for a publisher with default QoS. Mappings (other
bags' metadata) are taken as they are.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Union

import yaml

from flutter_ros.bag.errors import BagError

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

__all__ = [
    "INFINITE",
    "QosProfile",
    "QosLike",
    "parse_qos_profiles",
    "qos_sequence",
    "qos_yaml",
]

#: rmw's RMW_DURATION_INFINITE as (sec, nsec), INT64_MAX nanoseconds.
INFINITE: tuple[int, int] = (9223372036, 854775807)

# rmw enum values (rmw/types.h), used by bags of version <= 8 and by rclpy's enums.
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
_LIVELINESS = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"}
_INFINITE_DICT = {"sec": INFINITE[0], "nsec": INFINITE[1]}
_KEYS = (
    "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
    "liveliness_lease_duration", "avoid_ros_namespace_conventions",
)


def _policy(value: object, table: Mapping[int, str], key: str) -> str:
    if isinstance(value, bool):
        raise BagError(f"QoS {key}: not a policy: {value!r}")
    if isinstance(value, int):
        if value not in table:
            raise BagError(f"QoS {key}: unknown rmw value {value}")
        return table[value]
    name = getattr(value, "name", value)  # an rclpy policy enum, or a string
    if not isinstance(name, str) or name.lower() not in table.values():
        raise BagError(f"QoS {key}: expected one of {sorted(table.values())}, got {value!r}")
    return name.lower()


def _duration(value: object, key: str) -> tuple[int, int]:
    if isinstance(value, Mapping):
        sec, nsec = int(value["sec"]), int(value["nsec"])
    elif hasattr(value, "nanoseconds"):  # rclpy.duration.Duration; 0 is rclpy's "unspecified"
        sec, nsec = divmod(int(value.nanoseconds), 1_000_000_000)
        return INFINITE if (sec, nsec) == (0, 0) else (sec, nsec)
    else:
        raise BagError(f"QoS {key}: expected {{sec, nsec}} or a Duration, got {value!r}")
    return sec, nsec


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile, as rosbag2 v9 records it.

    Policies are rmw's lower-case names; durations are ``(sec, nsec)``.

    ``history`` (keep_last, keep_all) with ``depth`` (messages kept under keep_last), ``reliability``
    (reliable, best_effort), ``durability`` (volatile, transient_local), ``deadline`` and ``lifespan``
    (:data:`INFINITE`: none), ``liveliness`` (automatic, manual_by_topic) with its
    ``liveliness_lease_duration``, and ``avoid_ros_namespace_conventions``; each may also be
    ``system_default``, ``unknown`` or ``best_available`` where rmw has it.
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE
    lifespan: tuple[int, int] = INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE
    avoid_ros_namespace_conventions: bool = False

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> QosProfile:
        """From a v9 (string policies) or v4-v8 (integer policies) mapping; missing keys take defaults."""
        unknown = set(values) - set(_KEYS)
        if unknown:
            raise BagError(f"unknown QoS keys: {sorted(unknown)}")
        default = cls()
        return cls(
            history=_policy(values.get("history", default.history), _HISTORY, "history"),
            depth=int(values.get("depth", default.depth)),
            reliability=_policy(values.get("reliability", default.reliability), _RELIABILITY, "reliability"),
            durability=_policy(values.get("durability", default.durability), _DURABILITY, "durability"),
            deadline=_duration(values.get("deadline", _INFINITE_DICT), "deadline"),
            lifespan=_duration(values.get("lifespan", _INFINITE_DICT), "lifespan"),
            liveliness=_policy(values.get("liveliness", default.liveliness), _LIVELINESS, "liveliness"),
            liveliness_lease_duration=_duration(
                values.get("liveliness_lease_duration", _INFINITE_DICT), "liveliness_lease_duration"
            ),
            avoid_ros_namespace_conventions=bool(
                values.get("avoid_ros_namespace_conventions", default.avoid_ros_namespace_conventions)
            ),
        )

    @classmethod
    def from_rclpy(cls, profile: QoSProfile) -> QosProfile:
        """From an ``rclpy.qos.QoSProfile``."""
        return cls.from_mapping({key: getattr(profile, key) for key in _KEYS})

    def to_dict(self) -> dict[str, Any]:
        """The v9 mapping, keys in rosbag2's order."""
        def duration(value: tuple[int, int]) -> dict[str, int]:
            return {"sec": value[0], "nsec": value[1]}

        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": duration(self.deadline),
            "lifespan": duration(self.lifespan),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": duration(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    def to_rclpy(self) -> QoSProfile:
        """An ``rclpy.qos.QoSProfile`` that matches the recorded publisher, for republishing.

        ``unknown`` policies (what DDS discovery reports for history) become rclpy's defaults,
        a depth of 0 becomes 10, and infinite durations stay rclpy's unspecified default.
        """
        from rclpy.duration import Duration
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, ReliabilityPolicy
        from rclpy.qos import QoSProfile as RclpyQoSProfile

        def policy(enum: Any, value: str, fallback: str) -> Any:
            return enum[(fallback if value == "unknown" else value).upper()]

        def duration(value: tuple[int, int]) -> Duration:
            return Duration() if value == INFINITE else Duration(seconds=value[0], nanoseconds=value[1])

        return RclpyQoSProfile(
            history=policy(HistoryPolicy, self.history, "keep_last"),
            depth=self.depth if self.depth > 0 else 10,
            reliability=policy(ReliabilityPolicy, self.reliability, "reliable"),
            durability=policy(DurabilityPolicy, self.durability, "volatile"),
            deadline=duration(self.deadline),
            lifespan=duration(self.lifespan),
            liveliness=policy(LivelinessPolicy, self.liveliness, "system_default"),
            liveliness_lease_duration=duration(self.liveliness_lease_duration),
            avoid_ros_namespace_conventions=self.avoid_ros_namespace_conventions,
        )


#: What the functions below accept for one profile.
QosLike = Union[QosProfile, Mapping[str, Any], "QoSProfile"]


def _as_profile(profile: QosLike) -> QosProfile:
    if isinstance(profile, QosProfile):
        return profile
    if isinstance(profile, Mapping):
        return QosProfile.from_mapping(profile)
    if all(hasattr(profile, key) for key in _KEYS):
        return QosProfile.from_rclpy(profile)
    raise BagError(f"not a QoS profile: {profile!r}")


def _as_profiles(profiles: QosLike | Iterable[QosLike]) -> list[QosProfile]:
    if isinstance(profiles, (QosProfile, Mapping)) or all(hasattr(profiles, key) for key in _KEYS):
        return [_as_profile(profiles)]  # type: ignore[arg-type]
    return [_as_profile(item) for item in profiles]  # type: ignore[union-attr]


def qos_sequence(profiles: QosLike | Iterable[QosLike]) -> list[dict[str, Any]]:
    """metadata.yaml's v9 ``offered_qos_profiles``: a list of mappings (one profile or several)."""
    return [profile.to_dict() for profile in _as_profiles(profiles)]


def qos_yaml(profiles: QosLike | Iterable[QosLike]) -> str:
    """The channel metadata's ``offered_qos_profiles`` string: the YAML of :func:`qos_sequence`,
    block style, no trailing newline, as ``YAML::Dump`` writes it; ``""`` for no profiles."""
    sequence = qos_sequence(profiles)
    if not sequence:
        return ""
    return yaml.safe_dump(sequence, sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_qos_profiles(value: str | Iterable[Mapping[str, Any]] | None) -> tuple[QosProfile, ...]:
    """Profiles from a channel-metadata string or a metadata.yaml entry, any bag version."""
    if not value:
        return ()
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise BagError(f"offered_qos_profiles is not YAML: {err}") from None
        if not value:
            return ()
    if isinstance(value, Mapping) or not isinstance(value, Iterable):
        raise BagError(f"offered_qos_profiles is not a sequence: {value!r}")
    return tuple(QosProfile.from_mapping(item) for item in value)
