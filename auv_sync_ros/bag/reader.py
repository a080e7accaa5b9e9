"""Open any rosbag2 MCAP bag with the ``mcap`` library: find its files, scan them, stream messages.

A bag is any of

* a rosbag2 directory with ``metadata.yaml``: its ``relative_file_paths``, in order;
* a directory of ``*.mcap`` files without ``metadata.yaml`` (a recorder killed before it wrote
  one): every ``.mcap`` file, in the order of the index rosbag2 appends (``<name>_<i>.mcap``);
* a single ``.mcap`` file.

Chunks may be compressed with zstd or lz4 or not at all; the library decompresses them. An
intact file is read through its summary (chunk indexes: only the chunks holding the topics
asked for are read). A file without a readable summary (cut short by SIGKILL) is read linearly
with the library's stream reader up to the first record that does not parse whole, which is
where it was cut: every complete chunk before it is read, the rest is reported.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from auv_sync_ros.bag.writer import METADATA_FILE
from auv_sync_ros.errors import BagError

MAGIC = b"\x89MCAP0\r\n"


# -- finding the files --------------------------------------------------------------------------


def _file_index(p: Path) -> tuple[int, str]:
    m = re.search(r"_(\d+)\.mcap$", p.name)
    return (int(m.group(1)) if m else -1, p.name)


def load_metadata(meta: Path) -> dict[str, Any]:
    import yaml

    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        why = getattr(exc, "problem", None) or type(exc).__name__
        raise BagError(f"{meta} cannot be read as YAML ({why})") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{meta} is not a rosbag2 metadata.yaml (no rosbag2_bagfile_information mapping)")
    storage = info.get("storage_identifier", "mcap")
    if storage != "mcap":
        raise BagError(f"{meta}: storage {storage!r} is not supported, only rosbag2 MCAP bags")
    paths = info.get("relative_file_paths")
    if not isinstance(paths, list) or not paths or not all(isinstance(p, str) for p in paths):
        raise BagError(f"{meta}: relative_file_paths must be a non-empty list of file names")
    return info


def find_files(bag: Path) -> tuple[list[Path], dict[str, Any] | None]:
    """The MCAP files of a bag in order, and its ``metadata.yaml`` mapping (None if it has none).

    Raises
    ------
    BagError
        If ``bag`` does not exist, is neither a bag directory nor an MCAP file, or its
        ``metadata.yaml`` is broken or lists a file that is not there.
    """
    bag = Path(bag)
    if not bag.exists():
        raise BagError(f"{bag}: no such file or directory")
    if bag.is_file():
        return [bag], None
    meta = bag / METADATA_FILE
    if meta.is_file():
        info = load_metadata(meta)
        files = [bag / p for p in info["relative_file_paths"]]
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise BagError(f"{meta} lists {missing[0].name}, which is not in {bag}")
        return files, info
    files = sorted(bag.glob("*.mcap"), key=_file_index)
    if not files:
        raise BagError(f"{bag} is not a rosbag2 MCAP bag: it has neither metadata.yaml nor an .mcap file")
    return files, None


# -- scanning one file --------------------------------------------------------------------------


@dataclass
class FileScan:
    """What one MCAP file holds (from its summary, or from a linear read up to a cut)."""

    path: Path
    size: int
    complete: bool = False
    problem: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    chunks: int = 0
    compression: set[str] = field(default_factory=set)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        """Messages in the file (the readable part of it)."""
        return sum(self.counts.values())

    def topic_of(self, channel_id: int) -> str:
        """Topic of a channel id."""
        return self.channels[channel_id].topic

    def type_of(self, channel: Channel) -> str:
        """Message type of a channel ('' without a schema)."""
        s = self.schemas.get(channel.schema_id)
        return s.name if s is not None else ""


def _check_magic(path: Path) -> int:
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise BagError(f"{path}: {exc.strerror}") from None
    if size == 0:
        raise BagError(f"{path} is empty (0 bytes): the recorder wrote nothing")
    if head != MAGIC:
        raise BagError(f"{path} is not an MCAP file (it does not start with the MCAP magic)")
    return size


def _summary_scan(f: IO[bytes], scan: FileScan) -> bool:
    """Fill ``scan`` from the summary section; False if there is none to trust."""
    reader = SeekingReader(f)
    try:
        summary = reader.get_summary()
    except Exception:  # no footer, or a summary that does not parse: the file was cut short
        return False
    if summary is None or summary.statistics is None:
        return False
    st = summary.statistics
    scan.schemas = dict(summary.schemas)
    scan.channels = dict(summary.channels)
    scan.counts = {cid: int(st.channel_message_counts.get(cid, 0)) for cid in scan.channels}
    scan.start_ns, scan.end_ns = int(st.message_start_time), int(st.message_end_time)
    scan.chunks = len(summary.chunk_indexes)
    scan.compression = {c.compression or "none" for c in summary.chunk_indexes}
    try:
        scan.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception:  # metadata records are optional extras: a bad one does not spoil the file
        scan.metadata = {}
    scan.complete = True
    return True


class LinearReader:
    """Linear read of a file with the library's stream reader, stopping cleanly at a cut."""

    def __init__(self, f: IO[bytes], scan: FileScan) -> None:
        self.f = f
        self.scan = scan

    def records(self) -> Iterator[Schema | Channel | Message]:
        scan = self.scan
        scan.problem = ""
        stream = StreamReader(self.f, emit_chunks=True, validate_crcs=True)
        it = iter(stream.records)
        while True:
            try:
                record = next(it)
                inner: list[Any] = (breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk)
                                    else [record])
            except StopIteration:
                return
            except Exception as exc:  # the first record that does not parse whole: the cut
                scan.problem = _describe(exc, self.f.tell(), scan.size)
                return
            if isinstance(record, Chunk):
                scan.chunks += 1
                scan.compression.add(record.compression or "none")
            elif isinstance(record, Footer):
                scan.complete = True
            elif isinstance(record, Metadata):
                scan.metadata[record.name] = dict(record.metadata)
            for r in inner:
                if isinstance(r, Schema):
                    scan.schemas[r.id] = r
                elif isinstance(r, Channel):
                    scan.channels[r.id] = r
                    scan.counts.setdefault(r.id, 0)
                if isinstance(r, (Schema, Channel, Message)):
                    yield r


def _describe(exc: Exception, at: int, size: int) -> str:
    what = type(exc).__name__
    detail = str(exc).strip()
    where = f"cut at or before byte {at} of {size}"
    return f"{where} ({what}{': ' + detail[:80] if detail else ''})"


def scan_file(path: Path) -> FileScan:
    """Scan one MCAP file: from its summary when intact, else linearly up to where it was cut.

    Raises
    ------
    BagError
        If the file is empty, unreadable or not an MCAP file.
    """
    size = _check_magic(path)
    scan = FileScan(path, size)
    with path.open("rb") as f:
        if _summary_scan(f, scan):
            return scan
        f.seek(0)
        for r in LinearReader(f, scan).records():
            if isinstance(r, Message):
                scan.counts[r.channel_id] = scan.counts.get(r.channel_id, 0) + 1
                if scan.start_ns == 0 and scan.end_ns == 0:
                    scan.start_ns = scan.end_ns = r.log_time
                else:
                    scan.start_ns = min(scan.start_ns, r.log_time)
                    scan.end_ns = max(scan.end_ns, r.log_time)
    if not scan.problem and not scan.complete:
        scan.problem = "no footer"
    return scan


# -- a whole bag --------------------------------------------------------------------------------


class BagReader:
    """A rosbag2 MCAP bag, opened and scanned; :meth:`messages` streams it.

    Parameters
    ----------
    bag : path-like
        Bag directory (with or without ``metadata.yaml``) or one ``.mcap`` file.

    Raises
    ------
    BagError
        If the path is not a bag or one of its files is not a readable MCAP file.
    """

    def __init__(self, bag: str | Path) -> None:
        self.path = Path(bag)
        self.files, self.metadata = find_files(self.path)
        self.scans = [scan_file(f) for f in self.files]
        self.warnings: list[str] = []
        for s in self.scans:
            if not s.complete:
                self.warnings.append(f"{s.path.name} is truncated ({s.problem}); reading its {s.chunks} "
                                     f"complete chunks ({s.message_count} messages). Repair it with "
                                     f"`auv-sync bag recover {self.path}`")
        if self.path.is_dir() and self.metadata is None:
            self.warnings.append(f"{self.path} has no metadata.yaml (run `auv-sync bag recover {self.path}`)")
        if not any(s.channels for s in self.scans):
            raise BagError(f"{self.path} holds no topics: nothing was recorded")

    @property
    def truncated(self) -> bool:
        """True if a file was cut short (only its complete chunks are read)."""
        return any(not s.complete for s in self.scans)

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> message type, over every file."""
        out: dict[str, str] = {}
        for s in self.scans:
            for c in s.channels.values():
                out.setdefault(c.topic, s.type_of(c))
        return out

    @property
    def counts(self) -> dict[str, int]:
        """Topic -> messages (readable ones), over every file."""
        out = dict.fromkeys(self.topics, 0)
        for s in self.scans:
            for cid, n in s.counts.items():
                out[s.topic_of(cid)] += n
        return out

    @property
    def custom_data(self) -> dict[str, str]:
        """``custom_data`` of ``metadata.yaml`` (or of the rosbag2 metadata record in the files)."""
        info = self.metadata
        if info is None:
            for s in reversed(self.scans):
                text = s.metadata.get("rosbag2", {}).get("serialized_metadata")
                if text:
                    import yaml

                    try:
                        info = yaml.safe_load(text)
                    except yaml.YAMLError:
                        info = None
                    break
        cd = info.get("custom_data") if isinstance(info, dict) else None
        return {str(k): str(v) for k, v in cd.items()} if isinstance(cd, dict) else {}

    def offered_qos(self, topic: str) -> list[dict[str, Any]]:
        """The QoS profiles the topic's publishers offered, as recorded ([] if unknown)."""
        import yaml

        if self.metadata is not None:
            for e in self.metadata.get("topics_with_message_count") or []:
                tm = e.get("topic_metadata") or {} if isinstance(e, dict) else {}
                if tm.get("name") == topic:
                    q = tm.get("offered_qos_profiles") or []
                    if isinstance(q, str):
                        q = yaml.safe_load(q) or []
                    return [dict(p) for p in q if isinstance(p, dict)]
        for s in self.scans:
            for c in s.channels.values():
                if c.topic == topic:
                    try:
                        q = yaml.safe_load(c.metadata.get("offered_qos_profiles", "") or "") or []
                    except yaml.YAMLError:
                        return []
                    return [dict(p) for p in q if isinstance(p, dict)] if isinstance(q, list) else []
        return []

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """``(topic, log_time_ns, data)`` of every message, file by file, in file order.

        File order is write order: the recorder's receive order. Intact files are read with
        rosbags (about 3x faster than the ``mcap`` library's pure-Python record parser), which
        decompresses only the chunks holding the topics asked for; a file cut short is read
        with the ``mcap`` stream reader up to the cut.
        """
        wanted = None if topics is None else set(topics)
        for s in self.scans:
            if s.complete and s.chunks:
                yield from _rosbags_messages(s.path, wanted)
                continue
            with s.path.open("rb") as f:
                names: dict[int, str] = {}
                for r in LinearReader(f, FileScan(s.path, s.size)).records():
                    if isinstance(r, Channel):
                        names[r.id] = r.topic
                    elif isinstance(r, Message):
                        t = names.get(r.channel_id)
                        if t is not None and (wanted is None or t in wanted):
                            yield t, r.log_time, r.data


def _rosbags_messages(path: Path, wanted: set[str] | None) -> Iterator[tuple[str, int, bytes]]:
    from rosbags.highlevel import AnyReader

    reader = AnyReader([path])
    try:
        reader.open()
    except Exception:  # a valid MCAP file rosbags will not take (e.g. no ros2 schema): the library's reader
        yield from _mcap_messages(path, wanted)
        return
    try:
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if conns:
            for con, log_time, data in reader.messages(connections=conns):
                yield con.topic, log_time, bytes(data)
    finally:
        reader.close()


def _mcap_messages(path: Path, wanted: set[str] | None) -> Iterator[tuple[str, int, bytes]]:
    with path.open("rb") as f:
        for _, ch, m in SeekingReader(f).iter_messages(topics=wanted, log_time_order=False):
            yield ch.topic, m.log_time, m.data


@dataclass
class RawMessages:
    """Every message of some topics held in memory, per topic in file order (replay, tests)."""

    reader: BagReader
    raw: dict[str, list[bytes]]
    log_times: dict[str, list[int]]

    @property
    def warnings(self) -> list[str]:
        """What was found wrong with the bag."""
        return self.reader.warnings


def read_raw(bag: str | Path, topics: Iterable[str] | None = None) -> RawMessages:
    """The messages of ``topics`` (default: every topic, including empty ones) in memory."""
    reader = BagReader(bag)
    names = list(reader.topics) if topics is None else [t for t in topics if t in reader.topics]
    raw: dict[str, list[bytes]] = {t: [] for t in names}
    times: dict[str, list[int]] = {t: [] for t in names}
    for topic, log_time, data in reader.messages(names):
        raw[topic].append(data)
        times[topic].append(log_time)
    return RawMessages(reader, raw, times)
