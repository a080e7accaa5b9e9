"""A bag cut short anywhere stays readable up to its last complete chunk; `bag recover` repairs it.

The bags have zstd chunks (the recorder's default); where chunks end comes from the intact file's
summary as the ``mcap`` library reads it.
"""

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

from auv_sync_ros.bag.reader import BagReader
from auv_sync_ros.bag.recover import bag_info, recover_bag
from auv_sync_ros.bag.writer import Rosbag2Writer
from auv_sync_ros.cli import main
from auv_sync_ros.errors import BagError

N = 400


def _msg(i: int) -> bytes:
    b = f"message {i}".encode() + b"\0"
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(b)) + b


def _write(bag: Path, compression: str = "zstd") -> Path:
    w = Rosbag2Writer(bag, chunk_size=1500, compression=compression)
    for t in ("/a", "/b"):
        w.add_topic(t, "std_msgs/msg/String")
    for i in range(N):
        w.write(("/a", "/b")[i % 2], 10 + i, _msg(i))
    w.close()
    return bag


@pytest.fixture(scope="module")
def intact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write(tmp_path_factory.mktemp("src") / "run")


def _cut(intact: Path, tmp: Path, size: int) -> Path:
    bag = tmp / "run"
    shutil.copytree(intact, bag)
    (bag / "metadata.yaml").unlink()  # a killed recorder never wrote it
    with (bag / "run_0.mcap").open("r+b") as f:
        f.truncate(size)
    return bag


def _expected(intact: Path, cut: int) -> int:
    """Messages in the chunks that lie wholly before byte ``cut`` (their indexes may be lost)."""
    with (intact / "run_0.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 5
    expected = 0
    for c in summary.chunk_indexes:
        if c.chunk_start_offset + c.chunk_length <= cut:
            expected = c.message_end_time - 10 + 1  # message i is logged at 10 + i, in order
    return expected


def _check_recovered(bag: Path, expected: int) -> None:
    with AnyReader([bag]) as r:
        got = [bytes(d) for _, _, d in r.messages()]
    assert got == [_msg(i) for i in range(expected)]
    with (bag / "run_0.mcap").open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert sum(1 for _ in reader.iter_messages()) == expected
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == expected and meta["version"] == 9
    assert not BagReader(bag).truncated


@settings(max_examples=30, deadline=None)
@given(frac=st.floats(0.02, 0.999))
def test_cut_anywhere_recovers_every_complete_chunk(intact: Path, tmp_path_factory: pytest.TempPathFactory,
                                                    frac: float) -> None:
    size = (intact / "run_0.mcap").stat().st_size
    cut = int(size * frac)
    expected = _expected(intact, cut)
    bag = _cut(intact, tmp_path_factory.mktemp("cut"), cut)
    info = bag_info(bag)
    assert not info["complete"] and info["message_count"] == expected
    if expected == 0:
        with pytest.raises(BagError, match="no complete chunk"):
            recover_bag(bag)
        return
    result = recover_bag(bag)
    assert result["recovered"] and sum(result["messages"].values()) == expected
    _check_recovered(bag, expected)


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_cut_bags_of_other_compressions_recover(tmp_path: Path, compression: str) -> None:
    src = _write(tmp_path / "src" / "run", compression)
    cut = (src / "run_0.mcap").stat().st_size * 2 // 3
    expected = _expected(src, cut)
    bag = _cut(src, tmp_path / "cut", cut)
    assert 0 < expected < N
    assert recover_bag(bag)["recovered"]
    _check_recovered(bag, expected)
    with (bag / "run_0.mcap").open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes  # type: ignore[union-attr]
    assert {c.compression for c in chunks} == {"" if compression == "none" else compression}


def test_intact_bag_is_left_alone(intact: Path, tmp_path: Path) -> None:
    bag = tmp_path / "run"
    shutil.copytree(intact, bag)
    before = (bag / "run_0.mcap").read_bytes()
    result = recover_bag(bag)
    assert result["recovered"] == [] and not result["metadata_written"]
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
    elif kind == "badmeta":
        (path / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    elif kind == "notrosbag":
        (path / "metadata.yaml").write_text("just: a mapping\n")
    elif kind == "missingfile":
        (path / "metadata.yaml").write_text(
            "rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths: [bag_0.mcap]\n")
    return path


@pytest.mark.parametrize("kind, needle", [
    ("missing", "no such file"),
    ("dir", "neither metadata.yaml nor an .mcap"),
    ("empty", "empty"),
    ("garbage", "not an MCAP file"),
    ("badmeta", "metadata.yaml cannot be read as YAML"),
    ("notrosbag", "metadata.yaml is not a rosbag2 metadata.yaml"),
    ("missingfile", "metadata.yaml lists bag_0.mcap, which is not in"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str,
                                          needle: str) -> None:
    bag = _bad(tmp_path / "bag", kind)
    for action in ("recover", "info"):
        assert main(["bag", action, str(bag)]) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1 and "Traceback" not in err
