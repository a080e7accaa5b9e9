"""Bag -> Trajectory -> metrics (analysis.read): a bag of a simulated run gives back the run, metrics too."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from auv_sync_ros.analysis.compare import analyze_bag
from auv_sync_ros.analysis.read import read_trajectory, trajectory_from_messages
from auv_sync_ros.bag.reader import read_raw
from auv_sync_ros.bench.synthetic import trajectory_to_bag
from auv_sync_ros.cli import main
from auv_sync_ros.core import Scenario, compute_metrics, simulate
from auv_sync_ros.errors import BagError
from auv_sync_ros.interface import topics as T

FIELDS = ("t", "eta_m", "nu_m", "eta_s", "nu_s", "e1", "e2", "tau", "wrench_s", "s", "rho", "S", "weights",
          "cost", "critic", "hjb", "guard")


@pytest.fixture(scope="module")
def runs() -> dict[str, object]:
    sc = dataclasses.replace(Scenario(), duration=8.0)
    return {c: simulate(sc, c) for c in ("osm_adp", "adp")}


@pytest.fixture(scope="module")
def bag(runs: dict[str, object], tmp_path_factory: pytest.TempPathFactory) -> Path:
    b = tmp_path_factory.mktemp("bags") / "osm"
    trajectory_to_bag(runs["osm_adp"], b, chunk_size=1 << 16)
    return b


def _close(a: object, b: object) -> None:
    for f in FIELDS:
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        assert x.shape == y.shape, f
        if x.dtype == bool:
            assert np.array_equal(x, y), f
        else:
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-12, err_msg=f)


@pytest.mark.parametrize("controller", ["osm_adp", "adp"])
def test_round_trip_gives_the_run_and_its_metrics(runs: dict[str, object], tmp_path: Path,
                                                  controller: str) -> None:
    traj = runs[controller]
    trajectory_to_bag(traj, tmp_path / "b")
    got, contents = read_trajectory(tmp_path / "b")
    assert contents.warnings == []
    assert got.controller == controller
    _close(traj, got)
    m1, m2 = compute_metrics(traj), compute_metrics(got)
    assert m1.keys() == m2.keys()
    for k in m1:
        if isinstance(m1[k], str) or m1[k] is None:
            assert m2[k] == m1[k], k
            continue
        np.testing.assert_allclose(np.asarray(m2[k], dtype=float), np.asarray(m1[k], dtype=float),
                                   rtol=1e-9, atol=1e-12, err_msg=k)


def test_yaw_is_unwrapped_from_the_quaternions(runs: dict[str, object], tmp_path: Path) -> None:
    traj = runs["osm_adp"]
    turn = np.array([0, 0, 0, 0, 3.0])
    shifted = dataclasses.replace(traj, eta_m=traj.eta_m + turn, eta_s=traj.eta_s + turn)
    trajectory_to_bag(shifted, tmp_path / "b")
    got, _ = read_trajectory(tmp_path / "b")
    # psi crosses +pi (3 + the master's yaw): a wrapped reading would jump by 2 pi.
    assert np.max(shifted.eta_m[:, 4]) > np.pi
    np.testing.assert_allclose(got.eta_m[:, 4], shifted.eta_m[:, 4], atol=1e-9)


def test_status_fields_are_found_by_label_not_position(bag: Path) -> None:
    contents = read_raw(bag)
    reference, _ = read_trajectory(bag)
    # Reverse the field order of every status message, keeping labels and strides consistent.
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    out = []
    for raw in contents.raw[T.CONTROLLER_STATUS]:
        m = ts.deserialize_cdr(raw, "std_msgs/msg/Float64MultiArray")
        dims = list(reversed(m.layout.dim))
        msg = Float64MultiArray()
        data: list[float] = []
        for d in dims:
            msg.layout.dim.append(MultiArrayDimension(label=d.label, size=d.size, stride=len(data)))
            data += list(m.data[d.stride:d.stride + d.size])
        msg.data = data
        out.append(serialize_message(msg))
    contents.raw[T.CONTROLLER_STATUS] = out
    got = trajectory_from_messages(((t, d) for t, raws in contents.raw.items() for d in raws), bag)
    _close(reference, got)


def test_gaps_are_dropped_with_a_warning(runs: dict[str, object], tmp_path: Path) -> None:
    traj = runs["osm_adp"]
    trajectory_to_bag(traj, tmp_path / "b", drop={T.ODOM_SLAVE: {100, 101}, T.WRENCH_CMD: {400}})
    got, contents = read_trajectory(tmp_path / "b")
    assert len(got.t) == len(traj.t) - 3
    assert any("gaps" in w for w in contents.warnings)
    keep = np.setdiff1d(np.arange(len(traj.t)), [100, 101, 400])
    np.testing.assert_allclose(got.e1, traj.e1[keep], atol=1e-12)


def test_missing_topic_is_named(runs: dict[str, object], tmp_path: Path) -> None:
    traj = runs["osm_adp"]
    n = len(traj.t)
    trajectory_to_bag(traj, tmp_path / "b", drop={T.CONTROLLER_STATUS: set(range(n))})
    with pytest.raises(BagError, match=r"no messages on /auv_s/controller/status"):
        read_trajectory(tmp_path / "b")


def test_truncated_bag_gives_a_partial_trajectory_with_a_warning(bag: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    mcap = next(cut.glob("*.mcap"))
    with mcap.open("r+b") as f:
        f.truncate(mcap.stat().st_size // 2)
    got, contents = read_trajectory(cut)
    assert contents.truncated and any("truncated" in w for w in contents.warnings)
    full, _ = read_trajectory(bag)
    assert 1 < len(got.t) < len(full.t)
    np.testing.assert_allclose(got.e1, full.e1[: len(got.t)], atol=1e-12)


def test_analyze_writes_the_compare_outputs(bag: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["analyze", str(bag), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "report:" in printed and "settling_time_s" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics) == ["osm_adp"]
    traj, _ = read_trajectory(bag)
    expected = compute_metrics(traj)
    assert metrics["osm_adp"].keys() == expected.keys()
    assert metrics["osm_adp"]["settling_time_s"] == expected["settling_time_s"]
    assert (out / "report.md").is_file()
    from auv_sync_ros.analysis.figures import FIGURE_NAMES

    assert sorted(p.stem for p in (out / "figures").glob("*.png")) == sorted(FIGURE_NAMES)


def test_analyze_truncated_bag_is_partial_and_exits_2(bag: Path, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    mcap = next(cut.glob("*.mcap"))
    with mcap.open("r+b") as f:
        f.truncate(mcap.stat().st_size * 2 // 3)
    assert main(["analyze", str(cut), "--out", str(tmp_path / "o"), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "truncated" in err and "bag recover" in err and "Traceback" not in err
    assert (tmp_path / "o" / "metrics.json").is_file()
    res = analyze_bag(cut, tmp_path / "o2", figures=False)
    assert res["partial"]


@pytest.mark.parametrize("setup, needle", [
    ("missing", "no such file"),
    ("dir", "neither metadata.yaml nor an .mcap"),
    ("empty", "empty"),
    ("garbage", "not an MCAP file"),
    ("wrong_topics", "missing topic(s) /auv_m/odom"),
])
def test_analyze_bad_input_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              setup: str, needle: str) -> None:
    b = tmp_path / "bag"
    if setup != "missing":
        b.mkdir()
    if setup == "empty":
        (b / "bag_0.mcap").write_bytes(b"")
    elif setup == "garbage":
        (b / "bag_0.mcap").write_bytes(b"\x89MCAX" * 10)
    elif setup == "wrong_topics":
        b.rmdir()
        from auv_sync_ros.bag.writer import Rosbag2Writer

        w = Rosbag2Writer(b)
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/chatter", 1, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00")
        w.close()
    assert main(["analyze", str(b), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_compare_accepts_two_bags(runs: dict[str, object], tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("osm_adp", "adp"):
        trajectory_to_bag(runs[name], tmp_path / name)
    out = tmp_path / "cmp"
    assert main(["compare", str(tmp_path / "osm_adp"), str(tmp_path / "adp"), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics) == ["osm_adp", "adp"]
    for name in ("osm_adp", "adp"):
        expected = compute_metrics(runs[name])
        key = "steady_state_abs_error"
        np.testing.assert_allclose(metrics[name][key], expected[key], rtol=1e-9)
