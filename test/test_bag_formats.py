"""Every command that takes a bag works on any rosbag2 MCAP bag, and refuses what is not one.

The bags are written with the ``mcap`` library itself (test/bagfiles.py), not with our writer:
zstd, lz4 or uncompressed chunks; one file or split into several; with ``metadata.yaml``, a bare
directory of ``*.mcap`` files, or a single ``.mcap`` path.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from auv_sync_ros.bag.reader import BagReader, read_raw
from auv_sync_ros.cli import main
from auv_sync_ros.core import Scenario, compute_metrics, simulate
from auv_sync_ros.nodes.replay import plan
from test.bagfiles import write_library_bag

LAYOUTS = {
    # name: (files, metadata.yaml, the path given to the command is the .mcap file itself)
    "file": (1, False, True),
    "dir": (1, True, False),
    "split": (3, True, False),
    "split_bare": (12, False, False),  # _10 and _11 must come after _9
}


@pytest.fixture(scope="module")
def traj() -> object:
    return simulate(dataclasses.replace(Scenario(), duration=2.0))


def _bag(traj: object, root: Path, compression: str, layout: str) -> Path:
    files, metadata, single = LAYOUTS[layout]
    paths = write_library_bag(traj, root / f"{layout}_{compression}", compression, files, metadata)
    return paths[0] if single else paths[0].parent


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_every_bag_command_works(traj: object, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 compression: str, layout: str) -> None:
    bag = _bag(traj, tmp_path, compression, layout)
    total = 5 * len(traj.t)  # type: ignore[attr-defined]
    # analyze: the run's metrics
    assert main(["analyze", str(bag), "--out", str(tmp_path / "a"), "--no-figures"]) == 0
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())["osm_adp"]
    expected = compute_metrics(traj)  # type: ignore[arg-type]
    key = "steady_state_abs_error"
    np.testing.assert_allclose(metrics[key], expected[key], rtol=1e-9)
    assert metrics["settling_time_s"] == expected["settling_time_s"]
    # bag info: every file, every message
    capsys.readouterr()
    assert main(["bag", "info", str(bag), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["complete"] and info["message_count"] == total
    assert len(info["files"]) == LAYOUTS[layout][0]
    assert info["compression"] == ["none" if compression == "none" else compression]
    # bag recover: intact files are left alone; a bare directory gets its metadata.yaml
    before = {p: p.read_bytes() for p in (bag.parent if bag.is_file() else bag).glob("*.mcap")}
    assert main(["bag", "recover", str(bag)]) == 0
    assert {p: p.read_bytes() for p in before} == before
    if layout == "split_bare":
        assert (bag / "metadata.yaml").is_file()
        with AnyReader([bag]) as r:
            assert r.message_count == total
    # replay's plan and the raw reader: every message, files in order
    p = plan(bag)
    assert len(p.log_times) == total
    raw = read_raw(bag)
    times = raw.log_times["/auv_m/odom"]
    assert times == sorted(times) and len(times) == len(traj.t)  # type: ignore[attr-defined]


def test_compare_two_bags_of_different_layouts(traj: object, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    adp = simulate(dataclasses.replace(Scenario(), duration=2.0), "adp")
    a = _bag(traj, tmp_path, "zstd", "split_bare")
    b = _bag(adp, tmp_path, "lz4", "file")
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "cmp")]) == 0
    metrics = json.loads((tmp_path / "cmp" / "metrics.json").read_text())
    assert list(metrics) == ["osm_adp", "adp"]
    assert metrics["adp"]["cost_initial"] == pytest.approx(compute_metrics(adp)["cost_initial"], rel=1e-9)


def test_cut_split_bag_reads_its_complete_files_and_recovers(traj: object, tmp_path: Path) -> None:
    bag = _bag(traj, tmp_path, "zstd", "split")
    (bag / "metadata.yaml").unlink()
    last = sorted(bag.glob("*.mcap"))[-1]
    with last.open("r+b") as f:
        f.truncate(last.stat().st_size // 2)
    reader = BagReader(bag)
    assert reader.truncated and any("truncated" in w for w in reader.warnings)
    kept = sum(reader.counts.values())
    assert 2 * 5 * len(traj.t) // 3 <= kept < 5 * len(traj.t)  # type: ignore[attr-defined]
    assert main(["bag", "recover", str(bag)]) == 0
    with AnyReader([bag]) as r:
        assert r.message_count == kept
    assert not BagReader(bag).truncated


def _bad(root: Path, kind: str) -> tuple[Path, str]:
    if kind == "not_mcap":
        p = root / "x.mcap"
        p.write_bytes(b"PK\x03\x04 a zip file, not mcap")
        return p, f"{p} is not an MCAP file"
    if kind == "not_a_bag":
        d = root / "photos"
        d.mkdir()
        (d / "a.jpg").write_bytes(b"\xff\xd8")
        return d, f"{d} is not a rosbag2 MCAP bag"
    d = root / "badmeta"
    d.mkdir()
    (d / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: [9\n")
    (d / "badmeta_0.mcap").write_bytes(b"\x89MCAP0\r\n")
    return d, f"{d / 'metadata.yaml'} cannot be read as YAML"


@pytest.mark.parametrize("kind", ["not_mcap", "not_a_bag", "broken_metadata"])
def test_bad_bags_are_one_line_naming_the_file_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                      kind: str) -> None:
    bag, needle = _bad(tmp_path, kind)
    commands = [["analyze", str(bag), "--out", str(tmp_path / "o")], ["bag", "info", str(bag)],
                ["compare", str(bag), str(bag), "--out", str(tmp_path / "c")], ["replay", str(bag)]]
    if kind != "broken_metadata":  # recovery rebuilds a broken metadata.yaml (from an MCAP file it can read)
        commands.append(["bag", "recover", str(bag)])
    for argv in commands:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1 and "Traceback" not in err, (argv, err)


def test_an_mcap_file_rosbags_refuses_is_read_with_the_mcap_library(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "plain.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="", library="not ros2")  # rosbags: "Profile is not ros2"
        ch = w.register_channel("/a", "cdr", 0, {})
        for i in range(10):
            w.add_message(ch, i, b"\x00\x01\x00\x00" + bytes([i]) * 8, i)
        w.finish()
    reader = BagReader(path)
    assert reader.counts == {"/a": 10} and not reader.truncated
    assert [d[-1] for _, _, d in reader.messages()] == list(range(10))
