"""A rosbag2 bag directory (``metadata.yaml`` v9 + one MCAP file), written with the stdlib only.

Layout as ``ros2 bag record -s mcap`` makes it: ``<bag>/metadata.yaml`` and ``<bag>/<bag>_0.mcap``.
Schemas are the ros2msg definitions from the ament index, channels use message encoding ``cdr``
and carry ``offered_qos_profiles`` and ``topic_type_hash`` metadata, and the MCAP file ends with
a ``rosbag2`` metadata record holding the same YAML as ``metadata.yaml``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from auv_sync_ros.bag import mcap_writer, msgdefs
from auv_sync_ros.bag.metadata import (
    QosDict,
    TopicInfo,
    dump_metadata,
    dump_qos_profiles,
    dump_yaml,
    metadata_dict,
)
from auv_sync_ros.errors import BagError

METADATA_FILE = "metadata.yaml"
LIBRARY = "auv_sync_ros.bag.mcap_writer"


def mcap_name(bag_dir: Path) -> str:
    """File name of the bag's (single) storage file."""
    return f"{Path(bag_dir).name}_0.mcap"


@dataclass
class _Topic:
    info: TopicInfo
    channel_id: int


class Rosbag2Writer:
    """Create a rosbag2 directory and write serialized messages into it.

    Parameters
    ----------
    bag_dir : pathlib.Path
        Directory to create; it must not exist (BagError otherwise).
    chunk_size : int
        MCAP chunk size in bytes.
    custom_data : mapping of str to str, optional
        Stored in ``custom_data`` of ``metadata.yaml``.
    """

    def __init__(
        self, bag_dir: Path, chunk_size: int = mcap_writer.DEFAULT_CHUNK_SIZE,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            raise BagError(f"bag_path {self.bag_dir} already exists; choose a new directory")
        try:
            self.bag_dir.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f"cannot create bag directory {self.bag_dir}: {exc.strerror}") from None
        self.file_name = mcap_name(self.bag_dir)
        self.mcap = mcap_writer.McapWriter(self.bag_dir / self.file_name, chunk_size, library=LIBRARY)
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._closed = False

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: Sequence[QosDict] = ()) -> int:
        """Register a topic; returns the channel id to pass to :meth:`write`.

        Raises
        ------
        BagError
            If the topic already exists with another type, or the type's ``.msg`` is not installed.
        """
        if name in self._topics:
            t = self._topics[name]
            if t.info.type != type_name:
                raise BagError(f"topic {name} is already recorded as {t.info.type}, not {type_name}")
            return t.channel_id
        sid = self._schemas.get(type_name)
        if sid is None:
            text = msgdefs.full_definition(type_name)
            sid = self.mcap.add_schema(type_name, "ros2msg", text.encode("utf-8"))
            self._schemas[type_name] = sid
        qos = list(offered_qos_profiles)
        thash = msgdefs.type_hash(type_name)
        meta = {"offered_qos_profiles": dump_qos_profiles(qos), "topic_type_hash": thash}
        cid = self.mcap.add_channel(name, "cdr", sid, meta)
        self._topics[name] = _Topic(TopicInfo(name, type_name, qos, thash), cid)
        return cid

    def has_topic(self, name: str) -> bool:
        """True if :meth:`add_topic` was called for ``name``."""
        return name in self._topics

    def write(self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int | None = None,
              sequence: int = 0) -> None:
        """Store one serialized message (CDR bytes as received)."""
        pub = log_time_ns if publish_time_ns is None else publish_time_ns
        self.mcap.write_message(channel_id, log_time_ns, pub, data, sequence)

    def flush(self) -> None:
        """Close the open chunk and flush it to disk (bounds what a SIGKILL can lose)."""
        self.mcap.flush_chunk()

    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return {n: self.mcap.channel_counts[t.channel_id] for n, t in self._topics.items()}

    def close(self) -> dict[str, object]:
        """Finish the MCAP file and write ``metadata.yaml``; returns the metadata mapping."""
        if self._closed:
            raise BagError(f"bag {self.bag_dir} is already closed")
        self.mcap.flush_chunk()
        topics = []
        for t in self._topics.values():
            t.info.message_count = self.mcap.channel_counts[t.channel_id]
            topics.append(t.info)
        start = self.mcap.start_time or 0
        duration = (self.mcap.end_time or 0) - start
        info = metadata_dict(topics, [self.file_name], start, duration, custom_data=self.custom_data)
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(info).rstrip("\n")})
        self.mcap.close()
        write_metadata(self.bag_dir, info)
        self._closed = True
        return info


def write_metadata(bag_dir: Path, info: Mapping[str, object]) -> Path:
    """Write ``metadata.yaml`` atomically (temp file + rename) so a crash never leaves half a file."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(dump_metadata(info), encoding="utf-8")
    os.replace(tmp, path)
    return path
