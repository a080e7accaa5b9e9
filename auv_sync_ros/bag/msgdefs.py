"""Message definitions for bag schemas, from the ``.msg`` files of the ament index (stdlib only).

rosbag2 stores, per type, the type's own ``.msg`` text followed by every type it depends on,
each introduced by a line of 80 ``=`` and ``MSG: pkg/Type``, dependencies visited depth first in
sorted order and each written once (rosbag2_cpp ``LocalMessageDefinitionSource``). This module
rebuilds exactly that text, and reads the RIHS01 type description hash from the ``.json`` file
rosidl installs next to each ``.msg``.

Share directories are searched in ``AMENT_PREFIX_PATH`` (a native install) and then in
``sys.prefix`` (the dev venv, whose ROS wheels install into ``<venv>/share``).
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import cache
from pathlib import Path

from auv_sync_ros.errors import BagError

SEPARATOR = "=" * 80

# First token of a line followed by whitespace: the field type (rosbag2's MSG_FIELD_TYPE_REGEX).
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset(
    {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
     "uint32", "int64", "uint64", "string", "wstring"}
)


def _prefixes() -> list[Path]:
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    out.append(Path(sys.prefix))
    return out


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise BagError(f"message type {type_name!r} is not of the form pkg/msg/Type")


def _find(type_name: str, ext: str) -> Path:
    pkg, ns, name = _split(type_name)
    for prefix in _prefixes():
        p = prefix / "share" / pkg / ns / f"{name}{ext}"
        if p.is_file():
            return p
    raise BagError(
        f"no {ext} definition for {type_name} in the ament index "
        f"(searched share/{pkg}/{ns}/ under AMENT_PREFIX_PATH and {sys.prefix})"
    )


@cache
def _msg_text(type_name: str) -> str:
    return _find(type_name, ".msg").read_text(encoding="utf-8")


def _dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


@cache
def full_definition(type_name: str) -> str:
    """The concatenated ros2msg definition rosbag2 stores for ``type_name`` (e.g. ``nav_msgs/msg/Odometry``).

    Raises
    ------
    BagError
        If a ``.msg`` file of the type or of one of its dependencies is not installed.
    """
    seen: set[str] = set()

    def walk(name: str) -> str:
        pkg = _split(name)[0]
        text = _msg_text(name)
        out = text
        for dep in _dependencies(text, pkg):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + SEPARATOR + "\nMSG: " + dep + "\n" + walk(dep)
        return out

    return walk(type_name)


@cache
def type_hash(type_name: str) -> str:
    """RIHS01 type description hash of ``type_name`` ('' if rosidl installed no ``.json`` for it)."""
    try:
        path = _find(type_name, ".json")
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (BagError, OSError, ValueError):
        return ""
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return str(entry.get("hash_string", ""))
    return ""
