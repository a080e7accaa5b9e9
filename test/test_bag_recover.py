"""A bag cut short anywhere stays readable up to its last complete chunk; `bag recover` repairs it."""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from auv_sync_ros.bag import mcap_writer
from auv_sync_ros.bag.recover import bag_info, recover_bag
from auv_sync_ros.bag.rosbag2 import Rosbag2Writer
from auv_sync_ros.cli import main
from auv_sync_ros.errors import BagError

N = 400


def _msg(i: int) -> bytes:
    b = f"message {i}".encode() + b"\0"
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(b)) + b


@pytest.fixture(scope="module")
def intact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("src") / "run"
    w = Rosbag2Writer(bag, chunk_size=1500)
    cids = [w.add_topic(t, "std_msgs/msg/String") for t in ("/a", "/b")]
    for i in range(N):
        w.write(cids[i % 2], 10 + i, _msg(i))
    w.close()
    return bag


def _cut(intact: Path, tmp: Path, size: int) -> Path:
    bag = tmp / "run"
    shutil.copytree(intact, bag)
    (bag / "metadata.yaml").unlink()  # a killed recorder never wrote it
    with (bag / "run_0.mcap").open("r+b") as f:
        f.truncate(size)
    return bag


def _chunk_ends(intact: Path) -> list[tuple[int, int]]:
    """(byte offset where chunk i and its indexes end, messages in chunks 0..i)."""
    sr = mcap_writer.scan(intact / "run_0.mcap")
    data = (intact / "run_0.mcap").read_bytes()
    out, total = [], 0
    for c in sr.chunks:
        body = data[c.offset + 9:c.offset + c.length]
        total += sum(1 for op, _, _ in mcap_writer.iter_records(body[40:]) if op == mcap_writer.OP_MESSAGE)
        out.append((c.offset + c.length + c.index_length, total))
    return out


@settings(max_examples=30, deadline=None)
@given(frac=st.floats(0.02, 0.999))
def test_cut_anywhere_recovers_every_complete_chunk(intact: Path, tmp_path_factory: pytest.TempPathFactory,
                                                    frac: float) -> None:
    size = (intact / "run_0.mcap").stat().st_size
    cut = int(size * frac)
    ends = _chunk_ends(intact)
    # Messages of the chunks that lie wholly before the cut (the chunk itself is enough; its
    # indexes may be lost).
    sr0 = mcap_writer.scan(intact / "run_0.mcap")
    expected = 0
    for c, (_, total) in zip(sr0.chunks, ends, strict=True):
        if c.offset + c.length <= cut:
            expected = total
    bag = _cut(intact, tmp_path_factory.mktemp("cut"), cut)
    info = bag_info(bag)
    assert not info["complete"] and info["message_count"] == expected
    if expected == 0:
        with pytest.raises(BagError, match="no complete chunk"):
            recover_bag(bag)
        return
    result = recover_bag(bag)
    assert result["recovered"] and sum(result["messages"].values()) == expected
    with AnyReader([bag]) as r:
        got = [bytes(d) for _, _, d in r.messages()]
    assert got == [_msg(i) for i in range(expected)]
    with (bag / "run_0.mcap").open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert sum(1 for _ in reader.iter_messages()) == expected
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == expected and meta["version"] == 9


def test_intact_bag_is_left_alone(intact: Path, tmp_path: Path) -> None:
    bag = tmp_path / "run"
    shutil.copytree(intact, bag)
    before = (bag / "run_0.mcap").read_bytes()
    result = recover_bag(bag)
    assert not result["recovered"] and not result["metadata_written"]
    assert (bag / "run_0.mcap").read_bytes() == before


def test_missing_metadata_is_rebuilt_from_the_mcap(intact: Path, tmp_path: Path) -> None:
    bag = tmp_path / "run"
    shutil.copytree(intact, bag)
    (bag / "metadata.yaml").unlink()
    assert recover_bag(bag)["metadata_written"]
    assert yaml.safe_load((bag / "metadata.yaml").read_text()) == yaml.safe_load(
        (intact / "metadata.yaml").read_text())


def test_cli_recover_and_info(intact: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = _cut(intact, tmp_path, (intact / "run_0.mcap").stat().st_size - 100)
    assert main(["bag", "info", str(bag)]) == 0
    assert "TRUNCATED" in capsys.readouterr().out
    assert main(["bag", "recover", str(bag)]) == 0
    assert "recovered" in capsys.readouterr().out
    assert main(["bag", "info", str(bag)]) == 0
    assert "complete" in capsys.readouterr().out


def _bad(path: Path, kind: str) -> Path:
    if kind != "missing":
        path.mkdir()
    if kind == "empty":
        (path / "x_0.mcap").write_bytes(b"")
    elif kind == "garbage":
        (path / "x_0.mcap").write_bytes(b"not an mcap file at all")
    return path


@pytest.mark.parametrize("kind, needle", [
    ("missing", "no such file"),
    ("dir", "neither metadata.yaml nor an .mcap"),
    ("empty", "empty"),
    ("garbage", "not an MCAP file"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str,
                                          needle: str) -> None:
    bag = _bad(tmp_path / "bag", kind)
    for action in ("recover", "info"):
        assert main(["bag", action, str(bag)]) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1 and "Traceback" not in err
