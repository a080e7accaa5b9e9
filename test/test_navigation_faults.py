"""The estimator node's bad input (issue 20): a bad parameter exits 2 with one line; NaN readings
are refused and counted, a silent sensor is reported, on /diagnostics, and its covariance grows; a
message whose bytes are not its type's is refused and counted."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auv_sync_ros.core import Scenario
from auv_sync_ros.core.navigation.sensors import ImuReading
from auv_sync_ros.interface import topics as T
from test.faults.outside import Outside, start_node, wait_matched

pytestmark = pytest.mark.graph

BIN = Path(sys.executable).parent
ROLL = "[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"
IMU_ON = ["-p", "sensors.imu.enabled:=true"]
BAD = [
    ([*IMU_ON, "-p", "frequency:=50.0"], "frequency: must be the controller rate 1/dt"),
    ([*IMU_ON, "-p", f"imu0_config:={ROLL}"], "imu0_config[3]: roll cannot be fused"),
    (["-p", "pose1_rejection_threshold:=-1.0"], "pose1_rejection_threshold: must be > 0, got -1.0"),
    (["-p", "sensors.usbl.enabled:=true", "-p", "history_length:=0.1"], "history_length: must be >= the"),
    ([], "sensors: enable at least one sensor"),
    ([*IMU_ON, "-p", "output_time_constant:=0.004"], "output_time_constant: must be 0 (off) or >= the"),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_estimator_parameter_exits_2_with_one_line(domain: int, args: list[str], message: str) -> None:
    from auv_sync_ros.ros import dds

    cmd = [str(BIN / "auv-sync"), "node", "estimator", "--ros-args", *args]
    env = dds.graph_env(domain)
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60, check=False)
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2, (p.returncode, err)
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0], err


def test_refused_readings_and_a_silent_sensor_are_reported(domain: int, tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, TimeReference

    from auv_sync_ros.ros import navigation as N
    from auv_sync_ros.ros.diagnostics import WARN

    reliable = [a for t in (T.IMU["master"], T.USBL["master"], T.SENSOR_SAMPLE["master"])
                for a in ("-p", f"qos_overrides.{t}.subscription.reliability:=reliable")]  # fmt: skip
    run = start_node("estimator", domain, tmp_path / "estimator.log", "-p", "sensors.imu.enabled:=true",
                     "-p", "sensors.usbl.enabled:=true", "-p", "sensor_timeout:=0.5", *reliable)  # fmt: skip
    x0 = Scenario().x0_master
    with Outside(domain) as out:
        imu = out.publisher(Imu, T.IMU["master"], "default")
        usbl = out.publisher(PoseWithCovarianceStamped, T.USBL["master"], "default")
        mark = out.publisher(TimeReference, T.SENSOR_SAMPLE["master"], "default")
        diag_sub = out.subscription(DiagnosticArray, T.DIAGNOSTICS, "default")
        odom_sub = out.subscription(Odometry, T.FILTERED["master"], "default")
        assert all(wait_matched(p, 1, 30.0) == 1 for p in (imu, usbl, mark, diag_sub, odom_sub))
        time.sleep(0.5)
        var = (1e-5, 3e-4, 1e-6, 1e-6)
        for k in range(301):
            ns = k * 10_000_000
            pitch = math.nan if k == 30 else x0[3]
            imu.publish(N.imu_msg(ImuReading(pitch, x0[4], 0.0, 0.0, var), ns, T.FRAME_MASTER, False))
            if k == 40:  # bytes that are no Imu (a header, then nothing): refused, counted, not fatal
                imu.publish(b"\x00\x01\x00\x00" + bytes(12))
            src = ["imu"]
            if k == 50:  # the only fix: of t = 0, 0.5 s late; then the USBL falls silent
                usbl.publish(N.pose_msg(x0[:3], (0.04, 0.04, 0.04), 0, T.FRAME_WORLD, False))
                src.append("usbl")
            mark.publish(N.sample_msg(ns, src, 0, T.FRAME_WORLD))
            time.sleep(0.003)
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (
            any(m.header.stamp.sec == 3 for _, m in out.got(T.FILTERED["master"]))
            and any(m.header.stamp.sec == 3 for _, m in out.got(T.DIAGNOSTICS))
        ):  # the last sample's estimate and then its diagnostics (published after it)
            time.sleep(0.05)
        odom = out.got(T.FILTERED["master"])
        diags = [s for _, m in out.got(T.DIAGNOSTICS) for s in m.status]
    code = run.stop()
    text = run.output()
    assert code == 0 and "Traceback" not in text, text[-2000:]
    st = run.stats()  # one estimate per sample, the NaN one too
    assert st["received"][T.IMU["master"]] == 302 and st["published"][T.FILTERED["master"]] == 301
    assert st["rejected"] == {T.IMU["master"]: 1} and "malformed message" in text, st
    msgs = {round(float(dict((v.key, v.value) for v in s.values)["t"]), 2): s for s in diags}
    assert msgs[1.0].level == WARN and "imu0 (1 refused" in msgs[1.0].message, msgs[1.0].message
    assert msgs[2.0].level == WARN and "silent longer than sensor_timeout: pose1" in msgs[2.0].message
    assert dict((v.key, v.value) for v in msgs[3.0].values)["imu0.refused"] == "1"
    # Without position aiding the position covariance grows (the prediction alone), once the fix's
    # held-back correction, whose covariance the published one carries, has faded (a^2 per sample,
    # output_time_constant 0.25 s: 3e-4 of it left 1 s after the fix).
    # (The test's own reader is keep-last 10: on a loaded machine it may miss a few.)
    var_x = {round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) / 1e7): m.pose.covariance[0]
             for _, m in odom}  # fmt: skip
    assert len(var_x) > 250

    def at(lo: int, hi: int) -> float:
        return next(var_x[k] for k in range(lo, hi) if k in var_x)

    assert at(290, 301) > at(200, 220) > at(150, 170)


