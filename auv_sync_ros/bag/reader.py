"""Read a recorded bag back into a core :class:`~auv_sync_ros.core.sim.Trajectory`.

Rows are the header stamps present on all of ``/auv_m/odom``, ``/auv_s/odom``,
``/auv_s/wrench_cmd`` and ``/auv_s/controller/status`` (the status carries its stamp in its
``t`` field). Poses come from the odometry (pose in ``world_ned``, twist in the body frame; yaw
from the quaternion, unwrapped), E1/E2 from the states (E2 from earth-frame rates, as the core
computes them), the wrench from ``/auv_s/wrench_cmd`` and everything else from the controller
status, sliced by its layout labels (never by position).

Messages are read with ``rosbags`` (an independent reader of what our writer wrote). The fixed
layouts of Odometry and WrenchStamped are decoded with numpy straight from the CDR bytes (every
message of a topic has the same length when its frame ids do not change); anything else falls
back to rosbags' CDR decoder. A bag whose MCAP file was cut short (no summary) is read from its
complete chunks with the stdlib scanner, with a warning.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.bag import mcap_writer
from auv_sync_ros.bag.rosbag2 import METADATA_FILE
from auv_sync_ros.errors import BagError
from auv_sync_ros.ros import topics as T

Array = NDArray[np.float64]

REQUIRED_TOPICS = (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.CONTROLLER_STATUS)
STATUS_LABELS = ("t", "s", "rho", "S", "tau", "cost", "critic", "hjb", "guard", "weights")


@dataclass
class BagContents:
    """Raw messages of the topics asked for, plus what was found wrong with the bag."""

    path: Path
    mcap_path: Path
    topics: dict[str, str]
    counts: dict[str, int]
    raw: dict[str, list[bytes]]
    log_times: dict[str, list[int]]
    custom_data: dict[str, str]
    warnings: list[str] = field(default_factory=list)
    truncated: bool = False


def find_mcap(bag: Path) -> Path:
    """The MCAP file of a bag directory (or ``bag`` itself if it is an ``.mcap`` file).

    Raises
    ------
    BagError
        If ``bag`` does not exist or is not a rosbag2 MCAP bag.
    """
    bag = Path(bag)
    if not bag.exists():
        raise BagError(f"{bag}: no such file or directory")
    if bag.is_file():
        if bag.suffix == ".mcap":
            return bag
        raise BagError(f"{bag} is not a bag: expected a rosbag2 directory or an .mcap file")
    files = sorted(bag.glob("*.mcap"))
    if not files:
        what = "has metadata.yaml but no .mcap file" if (bag / METADATA_FILE).exists() else \
            "has neither metadata.yaml nor an .mcap file"
        raise BagError(f"{bag} is not a rosbag2 MCAP bag: it {what}")
    if len(files) > 1:
        raise BagError(f"{bag} holds {len(files)} .mcap files; split bags are not supported")
    return files[0]


class _AllTopics(dict[str, tuple[list[bytes], list[int]]]):
    """A collector that accepts every topic the scanner asks about."""

    def get(self, key: str, default: object = None) -> tuple[list[bytes], list[int]]:
        if key not in self:
            self[key] = ([], [])
        return self[key]


def read_raw(bag: Path, topics: Sequence[str] | None = None) -> BagContents:
    """Raw CDR messages (file order) of ``topics`` (default: all) from a bag.

    Our own (uncompressed) MCAP files are walked with the stdlib scanner, which also reads the
    complete chunks of a file cut short; files with compressed chunks (``ros2 bag record
    --compression-mode``) are read with rosbags.

    Raises
    ------
    BagError
        Not a bag, an empty or unreadable MCAP file.
    """
    bag = Path(bag)
    mcap_path = find_mcap(bag)
    try:
        size = mcap_path.stat().st_size
    except OSError as exc:
        raise BagError(f"{mcap_path}: {exc.strerror}") from None
    if size == 0:
        raise BagError(f"{mcap_path} is empty (0 bytes): the recorder wrote nothing")
    collect: mcap_writer.Collector = {}
    wanted = None if topics is None else set(topics)

    if wanted is None:
        collect = _AllTopics()
    else:
        collect = {t: ([], []) for t in wanted}
    try:
        sr = mcap_writer.scan(mcap_path, collect)
    except mcap_writer.McapUnsupportedError:
        return _read_rosbags(bag, mcap_path, topics)
    except mcap_writer.McapFormatError as exc:
        raise BagError(str(exc)) from None
    warnings = []
    if not sr.complete:
        if not sr.chunks:
            raise BagError(f"{mcap_path} is truncated and holds no complete chunk ({sr.problem}): "
                           "nothing to read")
        warnings.append(f"{mcap_path.name} is truncated ({sr.problem}); reading its {len(sr.chunks)} "
                        f"complete chunks ({sr.message_count} messages). Repair it with "
                        f"`auv-sync bag recover {bag}`")
    elif bag.is_dir() and not (bag / METADATA_FILE).exists():
        warnings.append(f"{bag} has no metadata.yaml (run `auv-sync bag recover {bag}`)")
    types = {c.topic: sr.schemas[c.schema_id].name for c in sr.channels.values() if c.schema_id in sr.schemas}
    present = {c.topic for c in sr.channels.values()}
    raw = {t: v[0] for t, v in collect.items() if t in present}
    times = {t: v[1] for t, v in collect.items() if t in present}
    counts = {c.topic: sr.channel_counts.get(cid, 0) for cid, c in sr.channels.items()}
    custom = _custom_data(bag)
    return BagContents(bag, mcap_path, types, counts, raw, times, custom, warnings, truncated=not sr.complete)


def _custom_data(bag: Path) -> dict[str, str]:
    # metadata.yaml is ours (block YAML); PyYAML is a dependency of the analysis side.
    meta = bag / METADATA_FILE if bag.is_dir() else None
    if meta is None or not meta.is_file():
        return {}
    try:
        import yaml

        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
        cd = doc["rosbag2_bagfile_information"].get("custom_data") or {}
        return {str(k): str(v) for k, v in cd.items()}
    except Exception:  # a broken metadata.yaml does not stop the analysis of the MCAP file
        return {}


def _read_rosbags(bag: Path, mcap_path: Path, topics: Sequence[str] | None) -> BagContents:
    from rosbags.highlevel import AnyReader, AnyReaderError

    src = bag if bag.is_dir() and (bag / METADATA_FILE).exists() else mcap_path
    try:
        with AnyReader([src]) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            types = {c.topic: c.msgtype for c in reader.connections}
            raw: dict[str, list[bytes]] = {c.topic: [] for c in conns}
            times: dict[str, list[int]] = {c.topic: [] for c in conns}
            for con, stamp, data in reader.messages(connections=conns):
                raw[con.topic].append(bytes(data))
                times[con.topic].append(stamp)
    except (AnyReaderError, OSError, KeyError, ValueError, AssertionError) as exc:
        raise BagError(f"{src} cannot be read: {exc}") from None
    counts = {t: len(v) for t, v in raw.items()}
    return BagContents(bag, mcap_path, types, counts, raw, times, _custom_data(bag), [])


# -- decoding -----------------------------------------------------------------------------------


def _align(o: int, a: int) -> int:
    return (o + a - 1) // a * a


def _fixed(raws: list[bytes]) -> NDArray[np.uint8] | None:
    if not raws:
        return None
    n = len(raws[0])
    if any(len(r) != n for r in raws) or raws[0][:2] != b"\x00\x01":
        return None  # frame ids changed length, or big-endian CDR: use the generic decoder
    return np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), n)


def _header_end(buf: bytes) -> int:
    """Body offset just after ``std_msgs/Header`` (stamp + frame_id string)."""
    (n,) = np.frombuffer(buf[12:16], dtype="<u4")
    return 8 + 4 + int(n)


def _f64(arr: NDArray[np.uint8], body_off: int, count: int) -> Array:
    o = 4 + body_off
    return np.ascontiguousarray(arr[:, o:o + 8 * count]).view("<f8").reshape(len(arr), count)


def _stamps(arr: NDArray[np.uint8]) -> NDArray[np.int64]:
    sec = np.ascontiguousarray(arr[:, 4:8]).view("<i4").astype(np.int64).ravel()
    nsec = np.ascontiguousarray(arr[:, 8:12]).view("<u4").astype(np.int64).ravel()
    return sec * 1_000_000_000 + nsec


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def decode_odometry(raws: list[bytes]) -> tuple[NDArray[np.int64], Array]:
    """Stamps (ns) and 10-states ``(x, y, z, theta, psi, u, v, w, q, r)`` (psi wrapped) of Odometries."""
    arr = _fixed(raws)
    if arr is not None:
        o = _header_end(raws[0])
        o = _align(o, 4)
        (n2,) = np.frombuffer(raws[0][4 + o:4 + o + 4], dtype="<u4")
        o = _align(o + 4 + int(n2), 8)
        pose = _f64(arr, o, 7)
        twist = _f64(arr, o + 8 * (7 + 36), 6)
        stamps = _stamps(arr)
    else:
        ts = _typestore()
        msgs = [ts.deserialize_cdr(r, "nav_msgs/msg/Odometry") for r in raws]
        stamps = np.array([_stamp_ns(m.header.stamp) for m in msgs], np.int64)
        pose = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z,
                          m.pose.pose.orientation.x, m.pose.pose.orientation.y, m.pose.pose.orientation.z,
                          m.pose.pose.orientation.w] for m in msgs]).reshape(-1, 7)
        twist = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z,
                           m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z]
                          for m in msgs]).reshape(-1, 6)
    qx, qy, qz, qw = pose[:, 3], pose[:, 4], pose[:, 5], pose[:, 6]
    # Same ZYX extraction as ros.conversions.quaternion_to_attitude (roll = 0 for Rz(psi) Ry(theta)).
    theta = np.arcsin(np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
    psi = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    x = np.column_stack([pose[:, 0], pose[:, 1], pose[:, 2], theta, psi,
                         twist[:, 0], twist[:, 1], twist[:, 2], twist[:, 4], twist[:, 5]])
    return stamps, x


def decode_wrench(raws: list[bytes]) -> tuple[NDArray[np.int64], Array]:
    """Stamps (ns) and body wrenches ``[X, Y, Z, M, N]`` of WrenchStamped messages."""
    arr = _fixed(raws)
    if arr is not None:
        o = _align(_header_end(raws[0]), 8)
        w = _f64(arr, o, 6)
        stamps = _stamps(arr)
    else:
        ts = _typestore()
        msgs = [ts.deserialize_cdr(r, "geometry_msgs/msg/WrenchStamped") for r in raws]
        stamps = np.array([_stamp_ns(m.header.stamp) for m in msgs], np.int64)
        w = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                       m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in msgs]).reshape(-1, 6)
    return stamps, w[:, [0, 1, 2, 4, 5]]


def decode_status(raws: list[bytes]) -> tuple[dict[str, tuple[int, int]], Array]:
    """Field slices ``{label: (offset, size)}`` and the data rows of Float64MultiArray messages.

    The layout is read from the first message; all messages must share it (the controller never
    changes it during a run).
    """
    ts = _typestore()
    first = ts.deserialize_cdr(raws[0], "std_msgs/msg/Float64MultiArray")
    layout = {d.label: (int(d.stride), int(d.size)) for d in first.layout.dim}
    n = len(first.data)
    arr = _fixed(raws)
    if arr is not None:
        data = np.ascontiguousarray(arr[:, arr.shape[1] - 8 * n:]).view("<f8").reshape(len(raws), n)
    else:
        rows = [ts.deserialize_cdr(r, "std_msgs/msg/Float64MultiArray").data for r in raws]
        if any(len(r) != n for r in rows):
            raise BagError(f"{T.CONTROLLER_STATUS}: the status layout changes during the bag")
        data = np.array(rows, dtype=float).reshape(len(raws), n)
    return layout, data


# -- trajectory ---------------------------------------------------------------------------------


def earth_rates(x: Array) -> Array:
    """``eta_dot = R(eta) nu`` for rows of 10-states (vectorised core.vehicle.body_to_earth)."""
    th, ps = x[:, 3], x[:, 4]
    u, v, w, q, r = x[:, 5], x[:, 6], x[:, 7], x[:, 8], x[:, 9]
    ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
    return np.column_stack([cp * ct * u - sp * v + cp * st * w, sp * ct * u + cp * v + sp * st * w,
                            -st * u + ct * w, q, r / ct])


def _key(ns: NDArray[np.int64]) -> NDArray[np.int64]:
    # Match stamps to the microsecond: the status carries its stamp as float seconds.
    return np.asarray(np.rint(ns / 1000.0), dtype=np.int64)


def _index_of(keys: NDArray[np.int64], want: NDArray[np.int64], topic: str,
              warnings: list[str]) -> NDArray[np.intp]:
    uniq, first = np.unique(keys, return_index=True)
    if len(uniq) != len(keys):
        warnings.append(f"{topic}: {len(keys) - len(uniq)} messages repeat a stamp; first kept")
    pos = np.searchsorted(uniq, want)
    return np.asarray(first[pos], dtype=np.intp)


def trajectory_from_contents(bc: BagContents) -> Any:
    """Build the Trajectory from raw messages (see module docstring).

    Raises
    ------
    BagError
        If a required topic is missing or empty, the status lacks a required label, or the
        topics share no stamp.
    """
    from auv_sync_ros.core.sim import Trajectory

    missing = [t for t in REQUIRED_TOPICS if not bc.raw.get(t)]
    if missing:
        absent = [t for t in missing if t not in bc.raw]
        empty = [t for t in missing if t in bc.raw]
        parts = []
        if absent:
            parts.append("missing topic(s) " + ", ".join(absent))
        if empty:
            parts.append("no messages on " + ", ".join(empty))
        raise BagError(f"{bc.path}: {'; '.join(parts)} (needs {', '.join(REQUIRED_TOPICS)})")
    warnings = bc.warnings
    sm, xm = decode_odometry(bc.raw[T.ODOM_MASTER])
    ss, xs = decode_odometry(bc.raw[T.ODOM_SLAVE])
    sw, wr = decode_wrench(bc.raw[T.WRENCH_CMD])
    layout, status = decode_status(bc.raw[T.CONTROLLER_STATUS])
    lacking = [lab for lab in STATUS_LABELS if lab not in layout]
    if lacking:
        raise BagError(f"{T.CONTROLLER_STATUS}: layout has no field(s) {', '.join(lacking)} "
                       f"(labels found: {', '.join(layout) or 'none'})")

    t_off = layout["t"][0]
    st = np.asarray(np.rint(status[:, t_off] * 1e9), dtype=np.int64)
    keys = {T.ODOM_MASTER: _key(sm), T.ODOM_SLAVE: _key(ss), T.WRENCH_CMD: _key(sw),
            T.CONTROLLER_STATUS: _key(st)}
    common = keys[T.ODOM_MASTER]
    for k in keys.values():
        common = np.intersect1d(common, k)
    if len(common) < 2:
        raise BagError(f"{bc.path}: the topics {', '.join(REQUIRED_TOPICS)} share fewer than 2 stamps; "
                       "nothing to align")
    for topic, k in keys.items():
        extra = len(np.unique(k)) - len(common)
        if extra > 0:
            warnings.append(f"{topic}: {extra} stamps have no match on the other topics and were dropped")
    idx = {topic: _index_of(k, common, topic, warnings) for topic, k in keys.items()}
    xm = xm[idx[T.ODOM_MASTER]]
    xs = xs[idx[T.ODOM_SLAVE]]
    xm[:, 4] = np.unwrap(xm[:, 4])
    xs[:, 4] = np.unwrap(xs[:, 4])
    stat = status[idx[T.CONTROLLER_STATUS]]

    def f(label: str) -> Array:
        off, size = layout[label]
        return np.ascontiguousarray(stat[:, off:off + size])

    # t_k = k dt exactly as the simulator makes it (stamps are k dt rounded to the microsecond).
    t_us = common
    dt_us = int(np.median(np.diff(t_us)))
    k = (t_us - t_us[0]) / dt_us
    dt = dt_us / 1e6
    t = np.rint(k) * dt + t_us[0] / 1e6
    gaps = int(np.count_nonzero(np.diff(t_us) != dt_us))
    if gaps:
        warnings.append(f"{gaps} gaps in the aligned samples (dt = {dt:g} s)")
    nw = layout["weights"][1]
    controller = bc.custom_data.get("controller") or ("adp" if nw == 10 else "osm_adp")
    em = earth_rates(xm)
    es = earth_rates(xs)
    arrays = [xm, xs, f("s"), f("rho"), f("tau")]
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise BagError(f"{bc.path}: non-finite values in the recorded states or controller status")
    return Trajectory(
        controller=controller,
        dt=dt,
        t=t,
        eta_m=np.ascontiguousarray(xm[:, :5]),
        nu_m=np.ascontiguousarray(xm[:, 5:]),
        eta_s=np.ascontiguousarray(xs[:, :5]),
        nu_s=np.ascontiguousarray(xs[:, 5:]),
        e1=xs[:, :5] - xm[:, :5],
        e2=es - em,
        tau=f("tau"),
        wrench_s=np.ascontiguousarray(wr[idx[T.WRENCH_CMD]]),
        s=f("s"),
        rho=f("rho"),
        S=f("S"),
        weights=f("weights"),
        cost=f("cost")[:, 0].copy(),
        critic=f("critic")[:, 0].copy(),
        hjb=f("hjb")[:, 0].copy(),
        guard=f("guard")[:, 0] > 0.5,
    )


def read_trajectory(bag: Path) -> tuple[Any, BagContents]:
    """Trajectory of a recorded run and the bag's contents (with any warnings)."""
    bc = read_raw(bag, REQUIRED_TOPICS)
    return trajectory_from_contents(bc), bc

