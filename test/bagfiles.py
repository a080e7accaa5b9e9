"""Bags written with the ``mcap`` library directly (not our writer), as other tools would write them.

:func:`write_library_bag` writes a trajectory as the graph would have published it into one or
more MCAP files with the library's own :class:`mcap.writer.Writer` and the chunk compression asked
for, then optionally a ``metadata.yaml``: what ``ros2 bag record -s mcap`` (with or without
``--max-bag-size``) or a foreign tool leaves, for the tests that run every command on any bag.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from auv_sync_ros.bag import msgdefs
from auv_sync_ros.bag.metadata import FileInfo, TopicInfo, metadata_dict
from auv_sync_ros.bag.writer import write_metadata
from auv_sync_ros.bench.synthetic import GRAPH_TOPICS, trajectory_messages
from auv_sync_ros.interface import topics as T

COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


def write_library_bag(traj: Any, bag: Path, compression: str, files: int = 1, metadata: bool = True,
                      chunk_size: int = 1 << 16) -> list[Path]:
    """Write ``traj`` into ``bag/<name>_<i>.mcap`` (``files`` of them, split by row), then metadata.

    Returns the MCAP paths in order.
    """
    bag.mkdir(parents=True)
    msgs = list(trajectory_messages(traj))
    per_file = -(-len(msgs) // files)
    paths, infos = [], []
    topics = {t: TopicInfo(t, T.TOPIC_TYPES[t]) for t in GRAPH_TOPICS}
    for i in range(files):
        part = msgs[i * per_file:(i + 1) * per_file]
        path = bag / f"{bag.name}_{i}.mcap"
        with path.open("wb") as f:
            w = Writer(f, chunk_size=chunk_size, compression=COMPRESSION[compression])
            w.start(profile="ros2", library="test/bagfiles.py")
            ids = {}
            for t in GRAPH_TOPICS:
                type_name = T.TOPIC_TYPES[t]
                sid = w.register_schema(type_name, "ros2msg", msgdefs.full_definition(type_name).encode())
                ids[t] = w.register_channel(t, "cdr", sid, {"offered_qos_profiles": ""})
            for topic, ns, data in part:
                w.add_message(ids[topic], ns, data, ns)
                topics[topic].message_count += 1
            w.finish()
        paths.append(path)
        infos.append(FileInfo(path.name, part[0][1], part[-1][1], len(part)))
    if metadata:
        custom = {"controller": traj.controller}
        write_metadata(bag, metadata_dict(list(topics.values()), infos, custom_data=custom))
    return paths
