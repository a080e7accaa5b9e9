"""The rosbag2 writer (mcap library), checked by independent readers (rosbags, mcap + mcap-ros2-support)."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

from auv_sync_ros.bag import msgdefs
from auv_sync_ros.bag.metadata import qos_dict
from auv_sync_ros.bag.reader import BagReader
from auv_sync_ros.bag.writer import Rosbag2Writer
from auv_sync_ros.errors import BagError


def _string_msg(text: str) -> bytes:
    """CDR (little endian) of std_msgs/String."""
    b = text.encode() + b"\0"
    pad = b"\0" * (-len(b) % 4)
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(b)) + b + pad


def _write(bag: Path, n: int, chunk_size: int, **kw: object) -> list[bytes]:
    w = Rosbag2Writer(bag, chunk_size, **kw)  # type: ignore[arg-type]
    w.add_topic("/a", "std_msgs/msg/String", [qos_dict(depth=7, durability="transient_local")])
    w.add_topic("/b", "std_msgs/msg/String")
    sent = []
    for i in range(n):
        data = _string_msg(f"m{i}")
        w.write("/a" if i % 3 else "/b", 1_000 + 10 * i, data, publish_time_ns=5 + i)
        sent.append(data)
    w.close()
    return sent


def test_rosbags_reads_every_message_and_the_qos(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    sent = _write(bag, 500, 2000)
    with AnyReader([bag]) as r:
        got = [(c.topic, t, bytes(d)) for c, t, d in r.messages()]
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
        assert r.message_count == 500
    assert [g[2] for g in got] == sent
    assert [g[1] for g in got] == [1_000 + 10 * i for i in range(500)]
    assert qos["/a"][0].depth == 7
    assert qos["/a"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/b"] == []


def test_mcap_reader_validates_crcs_and_decodes(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    _write(bag, 300, 1500)
    path = bag / "bag_0.mcap"
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 300
        assert len(summary.chunk_indexes) > 1
        decoded = [m.data for _, _, _, m in reader.iter_decoded_messages()]
        assert sum(1 for _ in reader.iter_attachments()) == 0
    assert decoded[5] == "m5"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    with path.open("rb") as f:  # linear read: data section, CRCs and footer
        assert sum(1 for r in NonSeekingReader(f, validate_crcs=True).iter_messages()) == 300


def test_metadata_yaml_is_version_9_in_jazzy_field_order(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    _write(bag, 10, 1 << 20)
    text = (bag / "metadata.yaml").read_text()
    info = yaml.safe_load(text)["rosbag2_bagfile_information"]
    assert list(info) == ["version", "storage_identifier", "duration", "starting_time", "message_count",
                          "topics_with_message_count", "compression_format", "compression_mode",
                          "relative_file_paths", "files", "custom_data", "ros_distro"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["bag_0.mcap"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1000
    assert info["duration"]["nanoseconds"] == 90
    assert info["message_count"] == 10 == info["files"][0]["message_count"]
    topic = info["topics_with_message_count"][0]["topic_metadata"]
    assert list(topic) == ["name", "type", "serialization_format", "offered_qos_profiles",
                           "type_description_hash"]
    q = topic["offered_qos_profiles"][0]
    assert q["history"] == "keep_last" and q["reliability"] == "reliable"
    assert q["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert topic["type_description_hash"].startswith("RIHS01_")
    assert "custom_data: ~" in text


def test_schema_is_the_rosbag2_concatenated_definition() -> None:
    text = msgdefs.full_definition("nav_msgs/msg/Odometry")
    sep = "\n" + "=" * 80 + "\nMSG: "
    names = [part.split("\n", 1)[0] for part in text.split(sep)[1:]]
    # Depth first, sorted, each dependency once, ROS 1 style names as rosbag2 writes them.
    assert names[0] == "geometry_msgs/PoseWithCovariance"
    assert "std_msgs/Header" in names and "builtin_interfaces/Time" in names
    assert len(names) == len(set(names))
    assert text.startswith(Path(msgdefs._find("nav_msgs/msg/Odometry", ".msg")).read_text())


def test_unknown_type_is_a_bag_error(tmp_path: Path) -> None:
    w = Rosbag2Writer(tmp_path / "bag")
    with pytest.raises(BagError, match="no_such_msgs/msg/Thing"):
        w.add_topic("/x", "no_such_msgs/msg/Thing")


def test_existing_bag_path_is_refused(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match="already exists"):
        Rosbag2Writer(tmp_path / "bag")


@settings(max_examples=25, deadline=None)
@given(sizes=st.lists(st.integers(0, 300), min_size=1, max_size=60), chunk=st.integers(64, 5000),
       compression=st.sampled_from(["zstd", "lz4", "none"]))
def test_any_payloads_round_trip_through_both_readers(tmp_path_factory: pytest.TempPathFactory,
                                                      sizes: list[int], chunk: int, compression: str) -> None:
    bag = tmp_path_factory.mktemp("h") / "f"
    w = Rosbag2Writer(bag, chunk, compression)
    names = [f"/t{i}" for i in range(3)]
    for n in names:
        w.add_topic(n, "std_msgs/msg/String")
    payloads = [bytes([i % 251]) * n for i, n in enumerate(sizes)]
    for i, p in enumerate(payloads):
        w.write(names[i % 3], 100 + i, p, publish_time_ns=50 + i, sequence=i)
    w.close()
    with (bag / "f_0.mcap").open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        got = [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
               for _, c, m in reader.iter_messages(log_time_order=False)]
        chunks = reader.get_summary().chunk_indexes  # type: ignore[union-attr]
    assert got == [(names[i % 3], 100 + i, 50 + i, i, p) for i, p in enumerate(payloads)]
    assert {c.compression for c in chunks} == {"" if compression == "none" else compression}
    ours = BagReader(bag)
    assert not ours.truncated and sum(ours.counts.values()) == len(payloads)
    assert [d for _, _, d in ours.messages()] == payloads


@pytest.mark.parametrize("split", [{"max_bag_size": 6000}, {"max_bag_duration_ns": 1_000}])
def test_split_bag_lists_every_file_and_opens_in_both_readers(tmp_path: Path, split: dict[str, int]) -> None:
    bag = tmp_path / "bag"
    sent = _write(bag, 600, 1024, **split)
    files = sorted(bag.glob("*.mcap"))
    assert len(files) >= 3
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == [f"bag_{i}.mcap" for i in range(len(files))]
    assert [f["path"] for f in info["files"]] == info["relative_file_paths"]
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"] == 600
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in info["files"]]
    assert starts == sorted(starts) and starts[0] == info["starting_time"]["nanoseconds_since_epoch"] == 1000
    last = info["files"][-1]
    end = last["starting_time"]["nanoseconds_since_epoch"] + last["duration"]["nanoseconds"]
    assert end == 1000 + 10 * 599
    if "max_bag_duration_ns" in split:
        assert all(f["duration"]["nanoseconds"] < 1_000 for f in info["files"])
    for f, entry in zip(files, info["files"], strict=True):
        with f.open("rb") as fh:
            summary = make_reader(fh, validate_crcs=True).get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == entry["message_count"]
        # Every file registers every topic, so each opens on its own.
        assert {c.topic for c in summary.channels.values()} == {"/a", "/b"}
    with AnyReader([bag]) as r:
        assert [bytes(d) for _, _, d in r.messages()] == sent
    with Reader(bag) as r:
        assert r.message_count == 600
    assert [d for _, _, d in BagReader(bag).messages()] == sent


def test_topic_without_messages_is_still_a_channel(tmp_path: Path) -> None:
    w = Rosbag2Writer(tmp_path / "bag")
    w.add_topic("/a", "std_msgs/msg/String")
    w.write("/a", 5, _string_msg("x"))
    w.add_topic("/silent", "std_msgs/msg/String")
    w.close()
    with (tmp_path / "bag" / "bag_0.mcap").open("rb") as f:  # linear read of the data section
        channels = {r.topic for r in StreamReader(f).records if isinstance(r, Channel)}
    assert channels == {"/a", "/silent"}
    with AnyReader([tmp_path / "bag"]) as r:
        assert {c.topic: c.msgcount for c in r.connections} == {"/a": 1, "/silent": 0}
