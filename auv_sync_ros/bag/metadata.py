"""rosbag2 ``metadata.yaml``, version 9, as ROS 2 Jazzy writes it (stdlib only).

Field order and forms follow rosbag2_storage's YAML encoder (yaml-cpp block style): QoS policies
as strings (``keep_last``, ``reliable``, ...), durations as ``sec``/``nsec``, ``custom_data: ~``
when empty, and ``offered_qos_profiles`` as a YAML sequence (the MCAP channel metadata holds the
same sequence dumped to a string).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

VERSION = 9

INFINITE_NS = 0x7FFFFFFFFFFFFFFF
"""RMW_DURATION_INFINITE in nanoseconds: written as sec 9223372036, nsec 854775807."""

QosDict = dict[str, Any]


def qos_dict(
    *,
    history: str = "keep_last",
    depth: int = 10,
    reliability: str = "reliable",
    durability: str = "volatile",
    deadline_ns: int = INFINITE_NS,
    lifespan_ns: int = INFINITE_NS,
    liveliness: str = "automatic",
    liveliness_lease_duration_ns: int = INFINITE_NS,
    avoid_ros_namespace_conventions: bool = False,
) -> QosDict:
    """One offered QoS profile in the v9 form (policy names lower case, durations as sec/nsec)."""

    def dur(ns: int) -> dict[str, int]:
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dur(deadline_ns),
        "lifespan": dur(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": dur(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


@dataclass
class TopicInfo:
    """A recorded topic: name, type, QoS profiles offered by its publishers, hash and count."""

    name: str
    type: str
    offered_qos_profiles: list[QosDict] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0
    serialization_format: str = "cdr"


_PLAIN = re.compile(r"^[A-Za-z0-9_/.][A-Za-z0-9_/.\-]*$")
_RESERVED = frozenset({"~", "null", "true", "false", "yes", "no", "on", "off", "y", "n"})


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if v is None:
        return "~"
    s = str(v)
    if s == "":
        return '""'
    if _PLAIN.match(s) and s.lower() not in _RESERVED and not _looks_numeric(s):
        return s
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _looks_numeric(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _emit(value: Any, indent: int, lines: list[str], prefix: str) -> None:
    """Block-style YAML like yaml-cpp: maps ``key: value``, sequences ``- item`` indented 2 more."""
    pad = " " * indent
    if isinstance(value, Mapping):
        if not value:
            lines.append(f"{pad}{prefix}{{}}")
            return
        first = True
        for k, v in value.items():
            lead = pad + (prefix if first else " " * len(prefix))
            first = False
            key = _scalar(k)
            if isinstance(v, Mapping) and v:
                lines.append(f"{lead}{key}:")
                _emit(v, indent + len(prefix) + 2, lines, "")
            elif isinstance(v, Sequence) and not isinstance(v, str) and v:
                lines.append(f"{lead}{key}:")
                _emit(v, indent + len(prefix) + 2, lines, "")
            elif isinstance(v, Sequence) and not isinstance(v, str):
                lines.append(f"{lead}{key}: []")
            elif isinstance(v, Mapping):
                lines.append(f"{lead}{key}: {{}}")
            else:
                lines.append(f"{lead}{key}: {_scalar(v)}")
        return
    if isinstance(value, Sequence) and not isinstance(value, str):
        for item in value:
            if isinstance(item, Mapping) and item:
                _emit(item, indent, lines, "- ")
            else:
                lines.append(f"{pad}- {_scalar(item)}")
        return
    lines.append(f"{pad}{prefix}{_scalar(value)}")


def dump_yaml(value: Any) -> str:
    """Dump maps/sequences/scalars as block YAML (the subset metadata.yaml uses)."""
    lines: list[str] = []
    _emit(value, 0, lines, "")
    return "\n".join(lines) + "\n"


def dump_qos_profiles(profiles: Sequence[QosDict]) -> str:
    """The QoS list as the string rosbag2 puts into MCAP channel metadata (``offered_qos_profiles``)."""
    if not profiles:
        return ""
    return dump_yaml(list(profiles)).rstrip("\n")


@dataclass
class FileInfo:
    """One storage file of a bag: its path relative to the bag, log-time span and message count."""

    path: str
    start_ns: int = 0
    end_ns: int = 0
    message_count: int = 0


def metadata_dict(
    topics: Sequence[TopicInfo],
    files: Sequence[FileInfo],
    *,
    custom_data: Mapping[str, str] | None = None,
    ros_distro: str | None = None,
    storage_identifier: str = "mcap",
) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping, keys in rosbag2's order.

    The bag's start and duration span every file that holds a message; a file without messages
    is listed with start 0 and duration 0, as rosbag2 lists it.
    """
    total = sum(t.message_count for t in topics)
    used = [f for f in files if f.message_count]
    start = min((f.start_ns for f in used), default=0)
    end = max((f.end_ns for f in used), default=0)
    entries = [
        {
            "path": f.path,
            "starting_time": {"nanoseconds_since_epoch": int(f.start_ns)},
            "duration": {"nanoseconds": int(f.end_ns - f.start_ns)},
            "message_count": int(f.message_count),
        }
        for f in files
    ]
    return {
        "version": VERSION,
        "storage_identifier": storage_identifier,
        "duration": {"nanoseconds": int(end - start)},
        "starting_time": {"nanoseconds_since_epoch": int(start)},
        "message_count": total,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": list(t.offered_qos_profiles),
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        # rosbag2's own (file or message) compression: none. MCAP compresses inside, per chunk.
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": entries,
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro or os.environ.get("ROS_DISTRO") or "jazzy",
    }


def dump_metadata(info: Mapping[str, Any]) -> str:
    """The text of ``metadata.yaml`` for a ``rosbag2_bagfile_information`` mapping."""
    return dump_yaml({"rosbag2_bagfile_information": info})
