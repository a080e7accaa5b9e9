"""Independent checks of a recorded bag: read it with ``rosbags`` and with ``mcap`` (neither is ours).

A bag "readable after a fault" means here: both third-party readers open it, every message
deserializes, and the wrench commands it holds are finite. Our own tools (``auv-sync bag
recover``, ``auv-sync analyze``) are exercised by the tests through the CLI.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class BagCheck:
    """What the third-party readers found in a bag."""

    counts_rosbags: dict[str, int] = field(default_factory=dict)
    counts_mcap: dict[str, int] = field(default_factory=dict)
    wrench_nonfinite: int = 0
    wrench_stamps_ns: list[int] = field(default_factory=list)
    clock_last_ns: int = -1


def check_bag(bag: Path) -> BagCheck:
    """Read every message of ``bag`` with rosbags and with mcap-ros2; raise on any failure.

    Parameters
    ----------
    bag : Path
        rosbag2 directory (``metadata.yaml`` + one or more ``.mcap`` files).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    out = BagCheck()
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        counts: Counter[str] = Counter()
        for conn, _t, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            counts[conn.topic] += 1
            if conn.topic == "/auv_s/wrench_cmd":
                f, tq = msg.wrench.force, msg.wrench.torque
                vals = (f.x, f.y, f.z, tq.x, tq.y, tq.z)
                out.wrench_nonfinite += not all(math.isfinite(v) for v in vals)
                out.wrench_stamps_ns.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            elif conn.topic == "/clock":
                out.clock_last_ns = max(out.clock_last_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)
        out.counts_rosbags = dict(counts)
    mc: Counter[str] = Counter()
    for mcap_file in sorted(Path(bag).glob("*.mcap")):
        with open(mcap_file, "rb") as fh:
            # Every record walked; the commands also decoded (rosbags decoded everything already).
            r = make_reader(fh, decoder_factories=[DecoderFactory()])
            here: Counter[str] = Counter()
            for _schema, channel, _message in r.iter_messages():
                here[channel.topic] += 1
            fh.seek(0)
            r = make_reader(fh, decoder_factories=[DecoderFactory()])
            decoded = sum(1 for _ in r.iter_decoded_messages(topics=["/auv_s/wrench_cmd"]))
            assert decoded == here["/auv_s/wrench_cmd"]
            mc.update(here)
    out.counts_mcap = dict(mc)
    return out
