"""``auv-sync bag info`` and ``auv-sync bag recover``: inspect a bag, repair one cut by SIGKILL.

A recorder killed with SIGKILL leaves its MCAP file without summary and footer (and no
``metadata.yaml``), but every chunk it closed is on disk with its message indexes, since the
writer flushes each chunk when it closes it. Only the open chunk (at most ``chunk_size`` bytes or
``flush_period`` seconds of messages) is lost. :func:`recover_bag` truncates the file after its
last complete chunk, appends a new summary section and footer, and writes ``metadata.yaml``
from what the chunks hold. The result opens with rosbags, the ``mcap`` reader and ``ros2 bag``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from auv_sync_ros.bag import mcap_writer
from auv_sync_ros.bag.metadata import TopicInfo, dump_yaml, metadata_dict
from auv_sync_ros.bag.reader import find_mcap
from auv_sync_ros.bag.rosbag2 import METADATA_FILE, write_metadata
from auv_sync_ros.errors import BagError


def _scan(bag: Path) -> tuple[Path, mcap_writer.ScanResult]:
    path = find_mcap(bag)
    if path.stat().st_size == 0:
        raise BagError(f"{path} is empty (0 bytes): nothing to recover")
    try:
        return path, mcap_writer.scan(path)
    except mcap_writer.McapFormatError as exc:
        raise BagError(str(exc)) from None


def _qos_list(text: str) -> list[dict[str, Any]]:
    if not text.strip():
        return []
    try:
        import yaml

        value = yaml.safe_load(text)
    except Exception:  # unparsable profiles: keep the topic, drop the profiles
        return []
    return [dict(v) for v in value] if isinstance(value, list) else []


def _topics(sr: mcap_writer.ScanResult) -> list[TopicInfo]:
    out = []
    for cid, ch in sorted(sr.channels.items()):
        schema = sr.schemas.get(ch.schema_id)
        out.append(TopicInfo(
            name=ch.topic,
            type=schema.name if schema else "",
            offered_qos_profiles=_qos_list(ch.metadata.get("offered_qos_profiles", "")),
            type_description_hash=ch.metadata.get("topic_type_hash", ""),
            message_count=sr.channel_counts.get(cid, 0),
            serialization_format=ch.message_encoding,
        ))
    return out


def _metadata(path: Path, sr: mcap_writer.ScanResult) -> dict[str, Any]:
    start = sr.start_time or 0
    return metadata_dict(_topics(sr), [path.name], start, (sr.end_time or 0) - start)


def bag_info(bag: str | Path) -> dict[str, Any]:
    """What a bag holds and whether it is intact (from a full scan of its MCAP file)."""
    bag = Path(bag)
    path, sr = _scan(bag)
    start, end = sr.start_time or 0, sr.end_time or 0
    return {
        "bag": str(bag),
        "file": str(path),
        "size_bytes": sr.file_size,
        "complete": sr.complete,
        "problem": sr.problem,
        "metadata_yaml": (bag / METADATA_FILE).is_file() if bag.is_dir() else False,
        "chunks": len(sr.chunks),
        "message_count": sr.message_count,
        "start_ns": start,
        "end_ns": end,
        "duration_s": (end - start) / 1e9,
        "topics": [
            {"name": t.name, "type": t.type, "count": t.message_count,
             "serialization_format": t.serialization_format}
            for t in _topics(sr)
        ],
        "recoverable_bytes": sr.good_end,
    }


def format_info(info: dict[str, Any]) -> str:
    """``ros2 bag info``-like text of :func:`bag_info`."""
    state = "complete" if info["complete"] else f"TRUNCATED ({info['problem']}); run `auv-sync bag recover`"
    lines = [
        f"Files:             {info['file']}",
        f"Bag size:          {info['size_bytes'] / 1e6:.2f} MB",
        "Storage id:        mcap",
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


def recover_bag(bag: str | Path) -> dict[str, Any]:
    """Make a bag cut short readable again (see module docstring); a no-op on an intact bag.

    Returns
    -------
    dict
        ``recovered`` (True if the MCAP file was repaired), ``metadata_written``, ``messages``
        (per topic), ``dropped_bytes`` (the incomplete tail removed) and ``problem`` (what was
        wrong, '' if nothing).

    Raises
    ------
    BagError
        If the path is not a bag or its MCAP file has no readable header.
    """
    bag = Path(bag)
    path, sr = _scan(bag)
    bag_dir = bag if bag.is_dir() else path.parent
    result: dict[str, Any] = {"bag": str(bag), "problem": sr.problem, "recovered": False,
                              "metadata_written": False, "dropped_bytes": 0}
    if not sr.complete:
        if not sr.chunks:
            raise BagError(f"{path} holds no complete chunk ({sr.problem}): nothing can be recovered")
        info = _metadata(path, sr)
        writer = mcap_writer.McapWriter.resume(path, sr)
        writer.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(info).rstrip("\n")})
        writer.close()
        result["recovered"] = True
        result["dropped_bytes"] = sr.file_size - sr.good_end
        sr = mcap_writer.scan(path)
        if not sr.complete:
            raise BagError(f"{path}: recovery failed ({sr.problem})")
    if not sr.complete or result["recovered"] or not (bag_dir / METADATA_FILE).is_file():
        write_metadata(bag_dir, _metadata(path, sr))
        result["metadata_written"] = True
    result["messages"] = {t.name: t.message_count for t in _topics(sr)}
    return result
