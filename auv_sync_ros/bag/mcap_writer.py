"""A stdlib-only MCAP v1 writer (and the record scanner `bag recover` needs).

The recorder node runs in a native ROS 2 install where nothing pip-only may be imported, so this
module uses only the standard library. It writes what rosbag2's MCAP storage plugin writes:

* header (profile ``ros2``), then the data section made of uncompressed chunks; each chunk holds
  the schema and channel records first needed in it and its messages, and is followed by one
  message index per channel;
* at close: a ``rosbag2`` metadata record, the data-end record (with the CRC of the data
  section), the summary section (schemas, channels, statistics, chunk indexes, metadata index,
  summary offsets) and the footer (with the CRC of the summary).

Each chunk is written to disk and flushed as soon as it is closed, so a process killed with
SIGKILL leaves a file whose complete chunks are intact; :func:`scan` finds them again and
:meth:`McapWriter.resume` appends a new summary and footer after the last complete one.

All times are integer nanoseconds. Specification: https://mcap.dev/spec.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_REC = struct.Struct("<BQ")
# Message record prefix: opcode, length, channel id, sequence, log time, publish time.
_MSG = struct.Struct("<BQHIQQ")
_MSG_BODY = 2 + 4 + 8 + 8

DEFAULT_CHUNK_SIZE = 1 << 20
"""Uncompressed bytes after which a chunk is closed (rosbag2's MCAP plugin default, 1 MiB)."""


class McapFormatError(ValueError):
    """A file is not MCAP, or a record in it is malformed."""


class McapUnsupportedError(McapFormatError):
    """A valid MCAP feature the stdlib scanner does not handle (compressed chunks)."""


def _string(s: str) -> bytes:
    b = s.encode("utf-8")
    return _U32.pack(len(b)) + b


def _bytes(b: bytes) -> bytes:
    return _U32.pack(len(b)) + b


def _string_map(d: dict[str, str]) -> bytes:
    # Map<string,string> is a byte-length-prefixed sequence of key/value strings; keys sorted so
    # the same content always gives the same bytes.
    body = b"".join(_string(k) + _string(v) for k, v in sorted(d.items()))
    return _U32.pack(len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return _REC.pack(op, len(body)) + body


def schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    """Serialized Schema record (op 0x03)."""
    return _record(OP_SCHEMA, _U16.pack(schema_id) + _string(name) + _string(encoding) + _bytes(data))


def channel_record(
    channel_id: int, schema_id: int, topic: str, message_encoding: str, metadata: dict[str, str]
) -> bytes:
    """Serialized Channel record (op 0x04)."""
    body = (
        _U16.pack(channel_id) + _U16.pack(schema_id) + _string(topic) + _string(message_encoding)
        + _string_map(metadata)
    )
    return _record(OP_CHANNEL, body)


@dataclass
class SchemaInfo:
    """A schema as stored: id, name (``pkg/msg/Type``), encoding (``ros2msg``) and text."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class ChannelInfo:
    """A channel as stored: id, schema id, topic, message encoding and metadata map."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class ChunkInfo:
    """Where a closed chunk lies and what it holds (the content of its Chunk Index record)."""

    start_time: int
    end_time: int
    offset: int
    length: int
    index_offsets: dict[int, int]
    index_length: int
    uncompressed_size: int


@dataclass
class _OpenChunk:
    buf: bytearray = field(default_factory=bytearray)
    start_time: int = 0
    end_time: int = 0
    # channel id -> flat list [log_time, offset, log_time, offset, ...]
    index: dict[int, list[int]] = field(default_factory=dict)
    count: int = 0


class McapWriter:
    """Write one MCAP file incrementally.

    Parameters
    ----------
    path : pathlib.Path
        File to create; it must not exist.
    chunk_size : int
        Uncompressed chunk size (bytes) at which a chunk is closed and flushed to disk.
    library : str
        Written into the header's ``library`` field.
    profile : str
        MCAP profile, ``ros2`` for rosbag2 bags.
    """

    def __init__(
        self,
        path: Path,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        library: str = "auv_sync_ros",
        profile: str = "ros2",
        *,
        _resume: _ResumeState | None = None,
    ) -> None:
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1 byte, got {chunk_size}")
        self.path = Path(path)
        self.chunk_size = chunk_size
        self.schemas: dict[int, SchemaInfo] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self.chunks: list[ChunkInfo] = []
        self.channel_counts: dict[int, int] = {}
        self.message_count = 0
        self.start_time: int | None = None
        self.end_time: int | None = None
        self._metadata: list[tuple[str, dict[str, str]]] = []
        self._pending_defs: list[bytes] = []
        self._chunk = _OpenChunk()
        self._closed = False
        if _resume is None:
            self._f: BinaryIO = open(self.path, "xb")
            self._pos = 0
            self._crc = 0
            self._write(MAGIC + _record(OP_HEADER, _string(profile) + _string(library)))
            self._f.flush()
        else:
            self._f = open(self.path, "r+b")
            self._f.truncate(_resume.data_end)
            self._f.seek(_resume.data_end)
            self._pos = _resume.data_end
            self._crc = _resume.crc
            self.schemas = _resume.schemas
            self.channels = _resume.channels
            self.chunks = _resume.chunks
            self.channel_counts = _resume.channel_counts
            self.message_count = sum(_resume.channel_counts.values())
            self.start_time = _resume.start_time
            self.end_time = _resume.end_time
            if self.chunks and not self.chunks[-1].index_offsets:
                self._reindex(self.chunks[-1])

    # -- data section -------------------------------------------------------------------------

    def _write(self, data: bytes | bytearray) -> None:
        self._f.write(data)
        self._pos += len(data)
        self._crc = zlib.crc32(data, self._crc)

    def _reindex(self, chunk: ChunkInfo) -> None:
        """Write message indexes for a chunk that lost its own (the file was cut just after it)."""
        self._f.seek(chunk.offset)
        body = self._f.read(chunk.length)[9:]
        self._f.seek(self._pos)
        (n,) = _U32.unpack_from(body, 28)
        records = memoryview(body)[32 + n + 8:]
        index: dict[int, list[int]] = {}
        for op, off, rb in iter_records(records):
            if op == OP_MESSAGE:
                (cid,) = _U16.unpack_from(rb, 0)
                (log_time,) = _U64.unpack_from(rb, 6)
                index.setdefault(cid, []).extend((log_time, off))
        start = self._pos
        out = bytearray()
        for cid in sorted(index):
            flat = index[cid]
            chunk.index_offsets[cid] = start + len(out)
            entries = struct.pack(f"<{len(flat)}Q", *flat)
            out += _REC.pack(OP_MESSAGE_INDEX, 2 + 4 + len(entries))
            out += _U16.pack(cid) + _U32.pack(len(entries)) + entries
        self._write(out)
        chunk.index_length = len(out)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema; returns its id (1-based). The record goes into the next chunk."""
        sid = len(self.schemas) + 1
        self.schemas[sid] = SchemaInfo(sid, name, encoding, data)
        self._pending_defs.append(schema_record(sid, name, encoding, data))
        return sid

    def add_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        """Register a channel; returns its id (1-based). The record goes into the next chunk."""
        if schema_id not in self.schemas:
            raise ValueError(f"unknown schema id {schema_id}")
        cid = len(self.channels) + 1
        self.channels[cid] = ChannelInfo(cid, schema_id, topic, message_encoding, dict(metadata))
        self.channel_counts[cid] = 0
        self._pending_defs.append(channel_record(cid, schema_id, topic, message_encoding, metadata))
        return cid

    def write_message(
        self, channel_id: int, log_time: int, publish_time: int, data: bytes | memoryview, sequence: int = 0
    ) -> None:
        """Append one message to the open chunk (closing the chunk when it is full).

        Parameters
        ----------
        channel_id : int
            From :meth:`add_channel`.
        log_time, publish_time : int
            Nanoseconds; log time is what readers order and index by.
        data : bytes
            The serialized message, stored as is.
        sequence : int
            Publisher sequence number (0 if unknown), truncated to 32 bits.
        """
        ch = self._chunk
        if self._pending_defs:
            for rec in self._pending_defs:
                ch.buf += rec
            self._pending_defs.clear()
        if ch.count == 0:
            ch.start_time = ch.end_time = log_time
        elif log_time < ch.start_time:
            ch.start_time = log_time
        elif log_time > ch.end_time:
            ch.end_time = log_time
        idx = ch.index.get(channel_id)
        if idx is None:
            if channel_id not in self.channels:
                raise ValueError(f"unknown channel id {channel_id}")
            idx = ch.index[channel_id] = []
        idx.append(log_time)
        idx.append(len(ch.buf))
        ch.buf += _MSG.pack(
            OP_MESSAGE, _MSG_BODY + len(data), channel_id, sequence & 0xFFFFFFFF, log_time, publish_time
        )
        ch.buf += data
        ch.count += 1
        self.channel_counts[channel_id] += 1
        if len(ch.buf) >= self.chunk_size:
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Close the open chunk (if it holds anything), write it and its indexes, flush to disk."""
        ch = self._chunk
        if ch.count == 0 and not self._pending_defs:
            return
        if ch.count == 0:
            # Definitions only: keep them for the next chunk (a chunk without messages has no time range).
            return
        body = bytes(ch.buf)
        crc = zlib.crc32(body)
        chunk_offset = self._pos
        header = (
            _U64.pack(ch.start_time) + _U64.pack(ch.end_time) + _U64.pack(len(body)) + _U32.pack(crc)
            + _string("") + _U64.pack(len(body))
        )
        self._write(_REC.pack(OP_CHUNK, len(header) + len(body)) + header)
        self._write(body)
        chunk_length = self._pos - chunk_offset
        index_start = self._pos
        index_offsets: dict[int, int] = {}
        out = bytearray()
        for cid in sorted(ch.index):
            flat = ch.index[cid]
            index_offsets[cid] = index_start + len(out)
            entries = struct.pack(f"<{len(flat)}Q", *flat)
            out += _REC.pack(OP_MESSAGE_INDEX, 2 + 4 + len(entries))
            out += _U16.pack(cid) + _U32.pack(len(entries)) + entries
        self._write(out)
        # The chunk is on disk (in the page cache) before we go on: a SIGKILL now loses nothing of it.
        self._f.flush()
        self.chunks.append(
            ChunkInfo(ch.start_time, ch.end_time, chunk_offset, chunk_length, index_offsets, len(out),
                      len(body))
        )
        self.message_count += ch.count
        if self.start_time is None or ch.start_time < self.start_time:
            self.start_time = ch.start_time
        if self.end_time is None or ch.end_time > self.end_time:
            self.end_time = ch.end_time
        self._chunk = _OpenChunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Queue a Metadata record (written at close, before the data-end record)."""
        self._metadata.append((name, dict(data)))

    @property
    def pending_messages(self) -> int:
        """Messages in the open chunk, not yet on disk."""
        return self._chunk.count

    # -- summary ------------------------------------------------------------------------------

    def close(self) -> None:
        """Flush the last chunk, write metadata, data end, summary section and footer."""
        if self._closed:
            return
        self.flush_chunk()
        if self._pending_defs:
            # Schemas/channels that never got a message: top-level records, so a linear scan of the
            # data section (recover, our reader) still finds every channel.
            self._write(b"".join(self._pending_defs))
            self._pending_defs.clear()
        metadata_index = bytearray()
        for name, entries in self._metadata:
            off = self._pos
            rec = _record(OP_METADATA, _string(name) + _string_map(entries))
            self._write(rec)
            metadata_index += _record(OP_METADATA_INDEX, _U64.pack(off) + _U64.pack(len(rec)) + _string(name))
        self._write(_record(OP_DATA_END, _U32.pack(self._crc)))

        summary_start = self._pos
        groups: list[tuple[int, bytes]] = []
        groups.append((OP_SCHEMA, b"".join(
            schema_record(s.id, s.name, s.encoding, s.data) for s in self.schemas.values()
        )))
        groups.append((OP_CHANNEL, b"".join(
            channel_record(c.id, c.schema_id, c.topic, c.message_encoding, c.metadata)
            for c in self.channels.values()
        )))
        counts = b"".join(_U16.pack(cid) + _U64.pack(n) for cid, n in sorted(self.channel_counts.items()))
        stats = (
            _U64.pack(self.message_count) + _U16.pack(len(self.schemas)) + _U32.pack(len(self.channels))
            + _U32.pack(0) + _U32.pack(len(self._metadata)) + _U32.pack(len(self.chunks))
            + _U64.pack(self.start_time or 0) + _U64.pack(self.end_time or 0)
            + _U32.pack(len(counts)) + counts
        )
        groups.append((OP_STATISTICS, _record(OP_STATISTICS, stats)))
        groups.append((OP_CHUNK_INDEX, b"".join(_chunk_index_record(c) for c in self.chunks)))
        groups.append((OP_METADATA_INDEX, bytes(metadata_index)))
        summary = bytearray()
        offsets = bytearray()
        for op, data in groups:
            if not data:
                continue
            offsets += _record(OP_SUMMARY_OFFSET, bytes([op]) + _U64.pack(summary_start + len(summary))
                               + _U64.pack(len(data)))
            summary += data
        summary_offset_start = summary_start + len(summary)
        footer_head = (_REC.pack(OP_FOOTER, 8 + 8 + 4) + _U64.pack(summary_start)
                       + _U64.pack(summary_offset_start))
        summary_crc = zlib.crc32(bytes(summary) + bytes(offsets) + footer_head)
        self._write(bytes(summary) + bytes(offsets) + footer_head + _U32.pack(summary_crc) + MAGIC)
        self._f.flush()
        self._f.close()
        self._closed = True

    def abort(self) -> None:
        """Close the file without a summary (what a crash leaves, minus the open chunk)."""
        if not self._closed:
            self._f.close()
            self._closed = True

    @classmethod
    def resume(cls, path: Path, scan_result: ScanResult, chunk_size: int = DEFAULT_CHUNK_SIZE) -> McapWriter:
        """Reopen a file cut short: drop everything after its last complete chunk and continue.

        ``close()`` on the returned writer then adds the summary and footer.
        """
        return cls(path, chunk_size, _resume=scan_result.resume_state())


def _chunk_index_record(c: ChunkInfo) -> bytes:
    offs = b"".join(_U16.pack(cid) + _U64.pack(off) for cid, off in sorted(c.index_offsets.items()))
    body = (
        _U64.pack(c.start_time) + _U64.pack(c.end_time) + _U64.pack(c.offset) + _U64.pack(c.length)
        + _U32.pack(len(offs)) + offs + _U64.pack(c.index_length) + _string("")
        + _U64.pack(c.uncompressed_size) + _U64.pack(c.uncompressed_size)
    )
    return _record(OP_CHUNK_INDEX, body)


# -- scanning (for recover and info) ------------------------------------------------------------


@dataclass
class _ResumeState:
    data_end: int
    crc: int
    schemas: dict[int, SchemaInfo]
    channels: dict[int, ChannelInfo]
    chunks: list[ChunkInfo]
    channel_counts: dict[int, int]
    start_time: int | None
    end_time: int | None


@dataclass
class ScanResult:
    """What a linear scan of an MCAP data section found.

    Attributes
    ----------
    good_end : int
        Byte offset just after the last complete chunk and its complete message indexes.
    complete : bool
        True if the file ends with a valid footer and magic (it was closed properly).
    problem : str
        Why the scan stopped early ('' if the file is complete).
    """

    path: Path
    good_end: int
    crc: int
    complete: bool
    problem: str
    schemas: dict[int, SchemaInfo]
    channels: dict[int, ChannelInfo]
    chunks: list[ChunkInfo]
    channel_counts: dict[int, int]
    start_time: int | None
    end_time: int | None
    file_size: int

    @property
    def message_count(self) -> int:
        """Messages in the complete chunks."""
        return sum(self.channel_counts.values())

    def resume_state(self) -> _ResumeState:
        """State a writer needs to continue after :attr:`good_end`."""
        return _ResumeState(self.good_end, self.crc, self.schemas, self.channels, self.chunks,
                            self.channel_counts, self.start_time, self.end_time)


def _read_string(buf: bytes | memoryview, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    pos += 4
    if pos + n > len(buf):
        raise McapFormatError("string runs past its record")
    return bytes(buf[pos:pos + n]).decode("utf-8"), pos + n


def _read_map(buf: bytes | memoryview, pos: int) -> tuple[dict[str, str], int]:
    (n,) = _U32.unpack_from(buf, pos)
    pos += 4
    end = pos + n
    out: dict[str, str] = {}
    while pos < end:
        k, pos = _read_string(buf, pos)
        v, pos = _read_string(buf, pos)
        out[k] = v
    return out, end


def parse_schema(body: bytes | memoryview) -> SchemaInfo:
    """Decode a Schema record body."""
    (sid,) = _U16.unpack_from(body, 0)
    name, pos = _read_string(body, 2)
    enc, pos = _read_string(body, pos)
    (n,) = _U32.unpack_from(body, pos)
    return SchemaInfo(sid, name, enc, bytes(body[pos + 4:pos + 4 + n]))


def parse_channel(body: bytes | memoryview) -> ChannelInfo:
    """Decode a Channel record body."""
    cid, sid = struct.unpack_from("<HH", body, 0)
    topic, pos = _read_string(body, 4)
    enc, pos = _read_string(body, pos)
    meta, _ = _read_map(body, pos)
    return ChannelInfo(cid, sid, topic, enc, meta)


def iter_records(buf: bytes | memoryview) -> Iterator[tuple[int, int, memoryview]]:
    """Yield (opcode, offset, body) of each complete record in ``buf``; stops at a partial record."""
    mv = memoryview(buf)
    pos = 0
    n = len(mv)
    while pos + 9 <= n:
        op, length = _REC.unpack_from(mv, pos)
        if pos + 9 + length > n:
            return
        yield op, pos, mv[pos + 9:pos + 9 + length]
        pos += 9 + length


def scan(path: Path, collect: Collector | None = None) -> ScanResult:
    """Scan an MCAP file record by record, verifying every chunk's CRC.

    Never raises for a truncated or corrupt tail: it reports where the good data ends and why.
    With ``collect`` (topic -> two empty lists), the messages of those topics in the complete
    chunks are appended to the lists as they are met (file order).

    Raises
    ------
    McapFormatError
        If the file does not start with the MCAP magic and a header record.
    """
    path = Path(path)
    data = path.read_bytes()
    if len(data) < len(MAGIC) + 9 or data[:len(MAGIC)] != MAGIC:
        raise McapFormatError(f"{path} is not an MCAP file (no MCAP magic at its start)")
    mv = memoryview(data)
    pos = len(MAGIC)
    op, length = _REC.unpack_from(mv, pos)
    if op != OP_HEADER or pos + 9 + length > len(data):
        raise McapFormatError(f"{path} has no MCAP header record")
    pos += 9 + length
    good_end = pos
    schemas: dict[int, SchemaInfo] = {}
    channels: dict[int, ChannelInfo] = {}
    chunks: list[ChunkInfo] = []
    counts: dict[int, int] = {}
    t0: int | None = None
    t1: int | None = None
    problem = ""
    complete = False
    pending: ChunkInfo | None = None
    pending_counts: dict[int, int] = {}
    pending_indexes: set[int] = set()
    n = len(data)

    def commit() -> None:
        nonlocal pending, t0, t1
        if pending is None:
            return
        if not pending_indexes >= set(pending_counts):
            # Some message indexes are missing: advertise none (readers then scan the chunk itself).
            pending.index_offsets = {}
        chunks.append(pending)
        for cid, k in pending_counts.items():
            counts[cid] = counts.get(cid, 0) + k
        t0 = pending.start_time if t0 is None else min(t0, pending.start_time)
        t1 = pending.end_time if t1 is None else max(t1, pending.end_time)
        pending = None

    while True:
        if pos + 9 > n:
            problem = (f"file ends inside a record header at byte {pos}" if pos < n
                       else "file ends without footer")
            break
        op, length = _REC.unpack_from(mv, pos)
        end = pos + 9 + length
        if end > n:
            problem = f"record (op 0x{op:02x}) at byte {pos} is cut short ({n - pos - 9} of {length} bytes)"
            break
        body = mv[pos + 9:end]
        if op == OP_MESSAGE_INDEX and pending is not None:
            (cid,) = _U16.unpack_from(body, 0)
            pending_indexes.add(cid)
            pending.index_offsets[cid] = pos
            pending.index_length = end - (pending.offset + pending.length)
            if pending_indexes >= set(pending_counts):
                commit()
                good_end = end
            pos = end
            continue
        if pending is not None:
            # A chunk whose indexes never all arrived: its messages are intact, keep it.
            commit()
            good_end = pos
        if op == OP_CHUNK:
            try:
                info, pcounts, new_schemas, new_channels = _parse_chunk(body, pos, end - pos, channels,
                                                                        collect)
            except McapUnsupportedError:
                raise
            except (McapFormatError, struct.error, UnicodeDecodeError) as exc:
                problem = f"chunk at byte {pos} is corrupt: {exc}"
                break
            schemas.update(new_schemas)
            channels.update(new_channels)
            pending = info
            pending_counts = pcounts
            pending_indexes = set()
            if not pcounts:
                commit()
                good_end = end
            pos = end
            continue
        if op == OP_SCHEMA:
            s = parse_schema(body)
            schemas[s.id] = s
        elif op == OP_CHANNEL:
            c = parse_channel(body)
            channels[c.id] = c
        elif op in (OP_DATA_END, OP_FOOTER, OP_METADATA, OP_METADATA_INDEX, OP_STATISTICS,
                    OP_CHUNK_INDEX, OP_SUMMARY_OFFSET, OP_MESSAGE_INDEX):
            if op == OP_DATA_END:
                good_end = pos
            if op == OP_FOOTER:
                complete = data[end:end + len(MAGIC)] == MAGIC
                if not complete:
                    problem = "footer is not followed by the MCAP magic"
                break
            pos = end
            continue
        pos = end
        good_end = pos
    if pending is not None:
        last = pending
        commit()
        # The last chunk's indexes were cut: drop them all (commit advertised none) and end at the chunk.
        good_end = last.offset + last.length
        last.index_length = 0
    crc = zlib.crc32(mv[:good_end])
    for cid in channels:
        counts.setdefault(cid, 0)
    return ScanResult(path, good_end, crc, complete, problem, schemas, channels, chunks, counts, t0, t1, n)


Collector = dict[str, tuple[list[bytes], list[int]]]
"""topic -> (serialized messages, log times), filled by :func:`scan` for the topics it is asked for."""


def _parse_chunk(
    body: memoryview, offset: int, length: int, channels_so_far: dict[int, ChannelInfo],
    collect: Collector | None,
) -> tuple[ChunkInfo, dict[int, int], dict[int, SchemaInfo], dict[int, ChannelInfo]]:
    start, end, usize, crc = struct.unpack_from("<QQQI", body, 0)
    comp, pos = _read_string(body, 28)
    if comp:
        raise McapUnsupportedError(f"compressed chunks ({comp}) are not supported by the stdlib scanner")
    (csize,) = _U64.unpack_from(body, pos)
    pos += 8
    records = body[pos:pos + csize]
    if len(records) != csize or csize != usize:
        raise McapFormatError("chunk size fields disagree")
    if crc and zlib.crc32(records) != crc:
        raise McapFormatError("chunk CRC mismatch")
    counts: dict[int, int] = {}
    schemas: dict[int, SchemaInfo] = {}
    channels: dict[int, ChannelInfo] = {}
    sinks: dict[int, tuple[list[bytes], list[int]] | None] = {}
    if collect is not None:
        for cid, c in channels_so_far.items():
            sinks[cid] = collect.get(c.topic)
    rec = _REC.unpack_from
    u16 = _U16.unpack_from
    u64 = _U64.unpack_from
    p = 0
    n = len(records)
    # A tight loop: this walks every message of a bag (100k for a 200-s run) in analysis.
    while p + 9 <= n:
        op, ln = rec(records, p)
        b = p + 9
        e = b + ln
        if e > n:
            raise McapFormatError("record runs past the end of its chunk")
        if op == OP_MESSAGE:
            (cid,) = u16(records, b)
            counts[cid] = counts.get(cid, 0) + 1
            sink = sinks.get(cid)
            if sink is not None:
                sink[0].append(bytes(records[b + 22:e]))
                sink[1].append(u64(records, b + 6)[0])
        elif op == OP_SCHEMA:
            sc = parse_schema(records[b:e])
            schemas[sc.id] = sc
        elif op == OP_CHANNEL:
            c = parse_channel(records[b:e])
            channels[c.id] = c
            if collect is not None:
                sinks[c.id] = collect.get(c.topic)
        p = e
    info = ChunkInfo(start, end, offset, length, {}, 0, usize)
    return info, counts, schemas, channels
