"""``auv-sync bag info`` and ``auv-sync bag recover``: inspect a bag, repair one cut by SIGKILL.

A recorder killed with SIGKILL leaves its current MCAP file without summary and footer (and no
``metadata.yaml``), but every chunk it closed is on disk, since the writer hands each chunk to
the OS when it closes it (at ``chunk_size`` bytes or every ``flush_period`` seconds). Only the
open chunk is lost. :func:`recover_bag` reads each such file with the ``mcap`` library's stream
reader up to the cut (:func:`auv_sync_ros.bag.reader.scan_file`), writes what it holds into a new
valid MCAP file with the ``mcap`` writer (same chunk compression, with indexes and summary),
replaces the cut file with it, and writes ``metadata.yaml`` from all the bag's files. The result
opens with rosbags, the ``mcap`` reader and ``ros2 bag``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from mcap.records import Channel, Message, Schema
from mcap.writer import Writer

from auv_sync_ros.bag.metadata import FileInfo, TopicInfo, dump_yaml, metadata_dict
from auv_sync_ros.bag.reader import FileScan, LinearReader, find_files, load_metadata, scan_file
from auv_sync_ros.bag.writer import COMPRESSIONS, LIBRARY, METADATA_FILE, PROFILE, write_metadata
from auv_sync_ros.errors import BagError


def _qos_list(text: str) -> list[dict[str, Any]]:
    if not text.strip():
        return []
    try:
        import yaml

        value = yaml.safe_load(text)
    except Exception:  # unparsable profiles: keep the topic, drop the profiles
        return []
    return [dict(v) for v in value] if isinstance(value, list) else []


def _topics(scans: list[FileScan]) -> list[TopicInfo]:
    """Every topic of the files, in first-registration order, with counts summed over the files."""
    out: dict[str, TopicInfo] = {}
    for s in scans:
        for cid, ch in sorted(s.channels.items()):
            t = out.get(ch.topic)
            if t is None:
                t = out[ch.topic] = TopicInfo(
                    name=ch.topic,
                    type=s.type_of(ch),
                    offered_qos_profiles=_qos_list(ch.metadata.get("offered_qos_profiles", "")),
                    type_description_hash=ch.metadata.get("topic_type_hash", ""),
                    serialization_format=ch.message_encoding,
                )
            t.message_count += s.counts.get(cid, 0)
    return list(out.values())


def _files(bag_dir: Path, scans: list[FileScan]) -> list[FileInfo]:
    out = []
    for s in scans:
        try:
            rel = str(s.path.relative_to(bag_dir))
        except ValueError:
            rel = s.path.name
        out.append(FileInfo(rel, s.start_ns, s.end_ns, s.message_count))
    return out


def _open(bag: Path) -> tuple[Path, list[Path], dict[str, Any] | None, list[FileScan]]:
    files, meta = find_files(bag)
    bag_dir = bag if bag.is_dir() else bag.parent
    return bag_dir, files, meta, [scan_file(f) for f in files]


def bag_info(bag: str | Path) -> dict[str, Any]:
    """What a bag holds and whether each of its files is intact."""
    bag = Path(bag)
    _, _, meta, scans = _open(bag)
    used = [s for s in scans if s.message_count]
    start = min((s.start_ns for s in used), default=0)
    end = max((s.end_ns for s in used), default=0)
    return {
        "bag": str(bag),
        "files": [
            {"file": str(s.path), "size_bytes": s.size, "complete": s.complete, "problem": s.problem,
             "chunks": s.chunks, "compression": sorted(s.compression), "message_count": s.message_count}
            for s in scans
        ],
        "size_bytes": sum(s.size for s in scans),
        "complete": all(s.complete for s in scans),
        "metadata_yaml": meta is not None,
        "chunks": sum(s.chunks for s in scans),
        "compression": sorted(set().union(*(s.compression for s in scans))),
        "message_count": sum(s.message_count for s in scans),
        "start_ns": start,
        "end_ns": end,
        "duration_s": (end - start) / 1e9,
        "topics": [
            {"name": t.name, "type": t.type, "count": t.message_count,
             "serialization_format": t.serialization_format}
            for t in _topics(scans)
        ],
    }


def format_info(info: dict[str, Any]) -> str:
    """``ros2 bag info``-like text of :func:`bag_info`."""
    state = "complete" if info["complete"] else "TRUNCATED; run `auv-sync bag recover`"
    lines = [f"Files:             {len(info['files'])}"]
    for f in info["files"]:
        what = "complete" if f["complete"] else f"TRUNCATED ({f['problem']})"
        lines.append(f"  {f['file']}  {f['size_bytes'] / 1e6:.2f} MB, {f['chunks']} chunks "
                     f"({'/'.join(f['compression']) or '-'}), {f['message_count']} messages, {what}")
    lines += [
        f"Bag size:          {info['size_bytes'] / 1e6:.2f} MB",
        "Storage id:        mcap",
        f"Compression:       {', '.join(info['compression']) or '-'} (MCAP chunks)",
        f"State:             {state}",
        f"metadata.yaml:     {'yes' if info['metadata_yaml'] else 'missing'}",
        f"Duration:          {info['duration_s']:.3f} s",
        f"Start:             {info['start_ns'] / 1e9:.9f} s",
        f"End:               {info['end_ns'] / 1e9:.9f} s",
        f"Chunks:            {info['chunks']}",
        f"Messages:          {info['message_count']}",
        "Topic information:",
    ]
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    for t in info["topics"]:
        lines.append(f"  {t['name']:<{width}}  {t['type']:<36} count {t['count']:>8}  "
                     f"{t['serialization_format']}")
    return "\n".join(lines)


def _rewrite(scan: FileScan, last_metadata: dict[str, Any] | None) -> None:
    """Replace a cut file by a valid one holding everything its complete chunks hold."""
    compression = next(iter(sorted(scan.compression)), "zstd")
    tmp = scan.path.with_name(scan.path.name + ".recover")
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    with scan.path.open("rb") as src, tmp.open("wb") as out:
        w = Writer(out, compression=COMPRESSIONS.get(compression, COMPRESSIONS["zstd"]))
        w.start(profile=PROFILE, library=LIBRARY)
        for r in LinearReader(src, FileScan(scan.path, scan.size)).records():
            if isinstance(r, Schema):
                if r.id not in schema_ids:
                    schema_ids[r.id] = w.register_schema(r.name, r.encoding, r.data)
            elif isinstance(r, Channel):
                if r.id not in channel_ids:
                    channel_ids[r.id] = w.register_channel(r.topic, r.message_encoding,
                                                           schema_ids.get(r.schema_id, 0), dict(r.metadata))
            elif isinstance(r, Message) and r.channel_id in channel_ids:
                w.add_message(channel_ids[r.channel_id], r.log_time, r.data, r.publish_time, r.sequence)
        if last_metadata is not None:
            w.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(last_metadata).rstrip("\n")})
        w.finish()
    os.replace(tmp, scan.path)


def recover_bag(bag: str | Path) -> dict[str, Any]:
    """Make a bag cut short readable again (see module docstring); a no-op on an intact bag.

    A missing or broken ``metadata.yaml`` is rebuilt from the bag's MCAP files.

    Returns
    -------
    dict
        ``recovered`` (files rewritten), ``metadata_written``, ``messages`` (per topic, after
        recovery) and ``problem`` (what was wrong with each cut file, '' if nothing).

    Raises
    ------
    BagError
        If the path is not a bag, a file is not MCAP, or nothing readable is left.
    """
    bag = Path(bag)
    bag_dir = bag if bag.is_dir() else bag.parent
    broken_meta = ""
    try:
        _, files, meta, scans = _open(bag)
    except BagError as exc:
        # A broken metadata.yaml is what recovery rebuilds; anything else wrong stops it.
        meta_path = bag_dir / METADATA_FILE
        if not (bag.is_dir() and meta_path.is_file() and str(meta_path) in str(exc)):
            raise
        broken_meta = str(exc)
        files = sorted(bag.glob("*.mcap"))
        if not files:
            raise
        meta, scans = None, [scan_file(f) for f in files]
    cut = [s for s in scans if not s.complete]
    problems = [f"{s.path.name}: {s.problem}" for s in cut]
    result: dict[str, Any] = {"bag": str(bag), "problem": "; ".join(problems), "recovered": [],
                              "metadata_written": False}
    if broken_meta:
        result["problem"] = "; ".join(p for p in (result["problem"], broken_meta) if p)
    if cut:
        if not any(s.message_count for s in scans):
            raise BagError(f"{cut[0].path} holds no complete chunk ({cut[0].problem}): "
                           "nothing can be recovered")
        custom = (meta or {}).get("custom_data") if meta else None
        info = metadata_dict(_topics(scans), _files(bag_dir, scans), custom_data=custom)
        for s in cut:
            _rewrite(s, info if s is scans[-1] else None)
            result["recovered"].append(str(s.path))
        scans = [scan_file(f) for f in files]
        still = [s for s in scans if not s.complete]
        if still:
            raise BagError(f"{still[0].path}: recovery failed ({still[0].problem})")
    if bag.is_dir() and (cut or meta is None):
        custom = (meta or {}).get("custom_data") if meta else None
        write_metadata(bag_dir, metadata_dict(_topics(scans), _files(bag_dir, scans), custom_data=custom))
        result["metadata_written"] = True
        load_metadata(bag_dir / METADATA_FILE)  # what we wrote must read back
    result["messages"] = {t.name: t.message_count for t in _topics(scans)}
    return result
