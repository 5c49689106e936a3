"""rosbag2 bag metadata (``metadata.yaml`` and the MCAP ``rosbag2`` metadata record), format version 9.

Version 9 is what rosbag2 on Jazzy writes: QoS policies by name
(``reliable``, ``transient_local``, ...), ``offered_qos_profiles`` as a YAML
sequence in ``metadata.yaml`` and as a YAML document (string) in the MCAP
channel metadata, ``type_description_hash`` per topic, ``custom_data`` and
``ros_distro``.  Durations are ``{sec, nsec}``; "infinite" is
``RMW_DURATION_INFINITE`` = 9223372036 s 854775807 ns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

VERSION = 9
ROS_DISTRO = "jazzy"
INFINITE_NS = 0x7FFF_FFFF_FFFF_FFFF  # RMW_DURATION_INFINITE

#: Policy names as rmw_qos_*_policy_to_str writes them (plus rosbag2's "unknown").
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown", "best_available")


def duration(ns: int) -> dict[str, int]:
    """Nanoseconds -> rosbag2's ``{sec, nsec}`` (an rmw_time_t)."""
    ns = max(0, min(int(ns), INFINITE_NS))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def duration_ns(d: dict[str, int]) -> int:
    return int(d.get("sec", 0)) * 1_000_000_000 + int(d.get("nsec", 0))


def qos_profile(*, history: str = "unknown", depth: int = 0, reliability: str = "reliable",
                durability: str = "volatile", deadline_ns: int = INFINITE_NS, lifespan_ns: int = INFINITE_NS,
                liveliness: str = "automatic", liveliness_lease_duration_ns: int = INFINITE_NS,
                avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """One offered QoS profile in rosbag2's serialised form (keys in rosbag2's order)."""
    for value, names, what in ((history, HISTORY, "history"), (reliability, RELIABILITY, "reliability"),
                               (durability, DURABILITY, "durability"), (liveliness, LIVELINESS, "liveliness")):
        if value not in names:
            raise ValueError(f"QoS {what} {value!r} is not one of {', '.join(names)}")
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": duration(deadline_ns),
        "lifespan": duration(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


class _Dumper(yaml.SafeDumper):
    """Block style, sequences indented under their key (as yaml-cpp writes them)."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:  # noqa: ARG002
        super().increase_indent(flow, False)

    def ignore_aliases(self, data: Any) -> bool:  # noqa: ARG002 -- never write &id001 / *id001
        return True


def dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_Dumper, default_flow_style=False, sort_keys=False, allow_unicode=True,
                     width=100000)


def dump_qos(profiles: list[dict[str, Any]]) -> str:
    """The ``offered_qos_profiles`` string of an MCAP channel (a YAML sequence document)."""
    if not profiles:
        return ""
    return dump(profiles).rstrip("\n")


def load_qos(text: str | list | None) -> list[dict[str, Any]]:
    """Parse channel metadata / metadata.yaml ``offered_qos_profiles`` (v9 list, or a pre-v9 string).

    A string that is not valid YAML (a bag of another tool, a flipped bit) raises ``ValueError`` with a
    one-line reason; a document of the wrong shape gives ``[]`` (QoS unknown).
    """
    if text is None or text == "":
        return []
    if isinstance(text, str):
        from nerd_herd_ros.params import yaml_error_text

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f"offered_qos_profiles: {yaml_error_text(exc)}") from exc
        except RecursionError as exc:
            raise ValueError("offered_qos_profiles: not valid YAML (nested too deeply)") from exc
    else:
        data = text
    if not isinstance(data, list):
        return []
    out = []
    for p in data:
        if not isinstance(p, dict):
            continue
        q = dict(p)
        for key, names in (("history", HISTORY), ("reliability", RELIABILITY), ("durability", DURABILITY),
                           ("liveliness", LIVELINESS)):
            v = q.get(key)
            if isinstance(v, int) and 0 <= v < len(names):  # pre-v9 integers (rmw enum values)
                q[key] = names[v]
        out.append(q)
    return out


@dataclass
class TopicInfo:
    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class FileInfo:
    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass
class BagMetadata:
    topics: list[TopicInfo]
    files: list[FileInfo]
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0
    storage_identifier: str = "mcap"
    compression_format: str = ""
    compression_mode: str = ""
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO
    version: int = VERSION

    def to_dict(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping, keys in rosbag2's order."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": int(self.message_count),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": list(t.offered_qos_profiles),
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": int(t.message_count),
                }
                for t in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": [f.path for f in self.files],
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                    "duration": {"nanoseconds": int(f.duration_ns)},
                    "message_count": int(f.message_count),
                }
                for f in self.files
            ],
            # Always a mapping (rosbag2 decodes it as a map; an empty one is written as {}).
            "custom_data": {str(k): str(v) for k, v in self.custom_data.items()},
            "ros_distro": self.ros_distro,
        }

    def serialized(self) -> str:
        """The ``serialized_metadata`` of the MCAP ``rosbag2`` metadata record (no top-level key)."""
        return dump(self.to_dict())

    def yaml(self) -> str:
        """The text of ``metadata.yaml``."""
        return dump({"rosbag2_bagfile_information": self.to_dict()})

    @classmethod
    def from_dict(cls, info: dict[str, Any]) -> BagMetadata:
        """Parse a ``rosbag2_bagfile_information`` mapping (any version rosbag2 still reads)."""
        topics = []
        for entry in info.get("topics_with_message_count") or []:
            tm = entry.get("topic_metadata", {})
            topics.append(TopicInfo(
                name=str(tm.get("name", "")), type=str(tm.get("type", "")),
                serialization_format=str(tm.get("serialization_format", "cdr")),
                offered_qos_profiles=load_qos(tm.get("offered_qos_profiles")),
                type_description_hash=str(tm.get("type_description_hash", "") or ""),
                message_count=int(entry.get("message_count", 0)),
            ))
        files = [FileInfo(path=str(f.get("path", "")),
                          starting_time_ns=int((f.get("starting_time") or {}).get("nanoseconds_since_epoch", 0)),
                          duration_ns=int((f.get("duration") or {}).get("nanoseconds", 0)),
                          message_count=int(f.get("message_count", 0)))
                 for f in info.get("files") or []]
        if not files:
            files = [FileInfo(path=str(p), starting_time_ns=0, duration_ns=0, message_count=0)
                     for p in info.get("relative_file_paths") or []]
        return cls(
            topics=topics, files=files,
            starting_time_ns=int((info.get("starting_time") or {}).get("nanoseconds_since_epoch", 0)),
            duration_ns=int((info.get("duration") or {}).get("nanoseconds", 0)),
            message_count=int(info.get("message_count", 0)),
            storage_identifier=str(info.get("storage_identifier", "")),
            compression_format=str(info.get("compression_format", "") or ""),
            compression_mode=str(info.get("compression_mode", "") or ""),
            custom_data={str(k): str(v) for k, v in (info.get("custom_data") or {}).items()},
            ros_distro=str(info.get("ros_distro", "") or ""),
            version=int(info.get("version", 0)),
        )

    @classmethod
    def from_yaml(cls, text: str) -> BagMetadata:
        """Parse the text of ``metadata.yaml``; ``ValueError`` or ``yaml.YAMLError`` if it is not one."""
        try:
            data = yaml.safe_load(text)
        except RecursionError as exc:  # e.g. thousands of '[': PyYAML's composer recurses per level
            raise ValueError("not valid YAML (nested too deeply)") from exc
        if not isinstance(data, dict):
            raise ValueError("not a rosbag2 metadata document")
        info = data.get("rosbag2_bagfile_information", data)
        if not isinstance(info, dict) or "version" not in info:
            raise ValueError("no rosbag2_bagfile_information in the metadata document")
        return cls.from_dict(info)
