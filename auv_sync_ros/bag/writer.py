"""Write a rosbag2 bag directory (``metadata.yaml`` v9 + MCAP files) with the ``mcap`` library.

Layout as ``ros2 bag record -s mcap`` makes it: ``<bag>/metadata.yaml`` and ``<bag>/<bag>_0.mcap``,
``<bag>_1.mcap``, ... when the bag is split by size or duration. Each MCAP file is chunked
(zstd by default, what rosbag2's MCAP plugin writes), with message indexes, a summary (schemas,
channels, statistics, chunk indexes) and a ``rosbag2`` metadata record holding the bag's YAML.
Schemas are the ros2msg definitions from the ament index; channels use message encoding ``cdr``
and carry ``offered_qos_profiles`` and ``topic_type_hash`` metadata. Every file registers every
topic, so each opens on its own.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from auv_sync_ros.bag import msgdefs
from auv_sync_ros.bag.metadata import (
    FileInfo,
    QosDict,
    TopicInfo,
    dump_metadata,
    dump_qos_profiles,
    dump_yaml,
    metadata_dict,
)
from auv_sync_ros.errors import BagError

METADATA_FILE = "metadata.yaml"
LIBRARY = "auv_sync_ros.bag.writer (mcap python)"
PROFILE = "ros2"
DEFAULT_CHUNK_SIZE = 1 << 20
COMPRESSIONS: dict[str, CompressionType] = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
"""Chunk compression by name (``none`` = uncompressed chunks)."""


def mcap_name(bag_dir: Path, index: int = 0) -> str:
    """File name of storage file ``index`` of a bag (rosbag2's ``<bag name>_<index>.mcap``)."""
    return f"{Path(bag_dir).name}_{index}.mcap"


@dataclass
class _Topic:
    info: TopicInfo
    definition: str
    channel_meta: dict[str, str]


@dataclass
class _File:
    path: Path
    stream: IO[bytes]
    writer: Writer
    channels: dict[str, int] = field(default_factory=dict)
    schemas: dict[str, int] = field(default_factory=dict)
    info: FileInfo | None = None
    pending: int = 0  # messages since the last flush


class Rosbag2Writer:
    """Create a rosbag2 directory and write serialized messages into it.

    Parameters
    ----------
    bag_dir : pathlib.Path
        Directory to create; it must not exist (BagError otherwise).
    chunk_size : int
        MCAP chunk size in (uncompressed) bytes: a chunk is compressed and written when it grows
        past this.
    compression : str
        Chunk compression, a key of :data:`COMPRESSIONS`.
    max_bag_size : int
        Split to a new file once the current one holds at least this many bytes (0: never). The
        size grows a chunk at a time, so a file ends up to one compressed chunk past it.
    max_bag_duration_ns : int
        Split to a new file once a message's log time is this far past the file's first (0: never).
    custom_data : mapping of str to str, optional
        Stored in ``custom_data`` of ``metadata.yaml``.
    """

    def __init__(
        self, bag_dir: Path, chunk_size: int = DEFAULT_CHUNK_SIZE, compression: str = "zstd",
        max_bag_size: int = 0, max_bag_duration_ns: int = 0,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"compression {compression!r} is not one of {', '.join(COMPRESSIONS)}")
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            raise BagError(f"bag_path {self.bag_dir} already exists; choose a new directory")
        try:
            self.bag_dir.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f"cannot create bag directory {self.bag_dir}: {exc.strerror}") from None
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.max_bag_size = int(max_bag_size)
        self.max_bag_duration_ns = int(max_bag_duration_ns)
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, _Topic] = {}
        self._done: list[FileInfo] = []
        self._closed = False
        self._file = self._open_file(0)

    # -- files ----------------------------------------------------------------------------------

    def _open_file(self, index: int) -> _File:
        path = self.bag_dir / mcap_name(self.bag_dir, index)
        try:
            stream = path.open("xb")
        except OSError as exc:
            raise BagError(f"cannot create {path}: {exc.strerror}") from None
        writer = Writer(stream, chunk_size=self.chunk_size, compression=COMPRESSIONS[self.compression])
        writer.start(profile=PROFILE, library=LIBRARY)
        f = _File(path, stream, writer)
        for name in self._topics:
            self._register(f, name)
        # The header and the registrations on disk at once: a killed recorder leaves a file that
        # names its topics even before its first chunk.
        stream.flush()
        return f

    def _register(self, f: _File, name: str) -> int:
        t = self._topics[name]
        sid = f.schemas.get(t.info.type)
        if sid is None:
            sid = f.writer.register_schema(t.info.type, "ros2msg", t.definition.encode("utf-8"))
            f.schemas[t.info.type] = sid
        cid = f.writer.register_channel(name, "cdr", sid, t.channel_meta)
        f.channels[name] = cid
        return cid

    def _finish_file(self, f: _File) -> FileInfo:
        info = f.info or FileInfo(f.path.name)
        f.writer.finish()
        f.stream.close()
        return info

    def _split(self) -> None:
        self._done.append(self._finish_file(self._file))
        self._file = self._open_file(len(self._done))

    # -- topics and messages --------------------------------------------------------------------

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: Sequence[QosDict] = ()) -> int:
        """Register a topic; returns its channel id in the current file (for :meth:`write_channel`).

        Raises
        ------
        BagError
            If the topic already exists with another type, or the type's ``.msg`` is not installed.
        """
        if name in self._topics:
            t = self._topics[name]
            if t.info.type != type_name:
                raise BagError(f"topic {name} is already recorded as {t.info.type}, not {type_name}")
            return self._file.channels[name]
        text = msgdefs.full_definition(type_name)
        qos = list(offered_qos_profiles)
        thash = msgdefs.type_hash(type_name)
        meta = {"offered_qos_profiles": dump_qos_profiles(qos), "topic_type_hash": thash}
        self._topics[name] = _Topic(TopicInfo(name, type_name, qos, thash), text, meta)
        cid = self._register(self._file, name)
        self._file.stream.flush()
        return cid

    def has_topic(self, name: str) -> bool:
        """True if :meth:`add_topic` was called for ``name``."""
        return name in self._topics

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None,
              sequence: int = 0) -> None:
        """Store one serialized message (CDR bytes as received) of a registered topic."""
        f = self._file
        if f.info is not None and (
            (self.max_bag_duration_ns and log_time_ns - f.info.start_ns >= self.max_bag_duration_ns)
            or (self.max_bag_size and f.stream.tell() >= self.max_bag_size)
        ):
            self._split()
            f = self._file
        pub = log_time_ns if publish_time_ns is None else publish_time_ns
        f.writer.add_message(f.channels[topic], log_time_ns, data, pub, sequence)
        if f.info is None:
            f.info = FileInfo(f.path.name, start_ns=log_time_ns, end_ns=log_time_ns)
        else:
            f.info.start_ns = min(f.info.start_ns, log_time_ns)
            f.info.end_ns = max(f.info.end_ns, log_time_ns)
        f.info.message_count += 1
        f.pending += 1
        self._topics[topic].info.message_count += 1

    def flush(self) -> bool:
        """Close the open chunk and hand it to the OS (bounds what a SIGKILL loses); False if empty."""
        f = self._file
        if not f.pending:
            return False
        f.writer.flush()
        f.pending = 0
        return True

    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return {n: t.info.message_count for n, t in self._topics.items()}

    @property
    def files(self) -> list[Path]:
        """The bag's MCAP files so far, in order."""
        return [self.bag_dir / i.path for i in self._done] + [self._file.path]

    def close(self) -> dict[str, Any]:
        """Finish the current MCAP file and write ``metadata.yaml``; returns the metadata mapping."""
        if self._closed:
            raise BagError(f"bag {self.bag_dir} is already closed")
        f = self._file
        files = [*self._done, f.info or FileInfo(f.path.name)]
        info = metadata_dict([t.info for t in self._topics.values()], files, custom_data=self.custom_data)
        # Like rosbag2: the last file carries the whole bag's metadata as an MCAP metadata record.
        f.writer.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(info).rstrip("\n")})
        self._finish_file(f)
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
