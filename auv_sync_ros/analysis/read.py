"""Any rosbag2 MCAP bag -> a core :class:`~auv_sync_ros.core.sim.Trajectory`, streamed.

Rows are the header stamps present on all of ``/auv_m/odom``, ``/auv_s/odom``,
``/auv_s/wrench_cmd`` and ``/auv_s/controller/status`` (the status carries its stamp in its
``t`` field). Poses come from the odometry (pose in ``world_ned``, twist in the body frame; yaw
from the quaternion, unwrapped), E1/E2 from the states (E2 from earth-frame rates, as the core
computes them), the wrench from ``/auv_s/wrench_cmd`` and everything else from the controller
status, sliced by its layout labels (never by position). A bag of a run with the link node
(``/auv_s/master_link``) also gives what the controller was given of AUV-M (``eta_m_seen``,
``master_age``, ``master_accel_est``), as ``simulate()`` does. A bag of a standoff mission
(``/auv_s/controller/standoff``, the shaped reference the controller tracked) gives E1/E2
relative to that reference and ``standoff_ref``, as ``simulate()`` does; samples before the
standoff engaged have a zero reference (E1 = eta_S - eta_M). Bags without the topic (no standoff,
or recorded before it existed) read as before. A bag of a run with a thruster layout
(``/auv_s/thrusters/cmd``, data ``[t_k, f_0 .. f_n-1]``) gives each thruster's command history,
``thrust_cmd`` (the thrusters' output after their lag is the plant's and is not recorded).

The bag is read message by message (:class:`auv_sync_ros.bag.reader.BagReader`, i.e. rosbags
and the ``mcap`` library) and each message is decoded at once with :mod:`auv_sync_ros.interface.cdr`
(stdlib only; the same decoder the nodes use) into arrays of the few values the trajectory needs,
preallocated from the message counts of the bag's summary, so memory is of the order of the
trajectory arrays whatever the bag's length, never the bag's bytes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.bag.reader import BagReader
from auv_sync_ros.core.sim import earth_rates
from auv_sync_ros.core.standoff import shift_table
from auv_sync_ros.errors import BagError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.interface.link import LinkDecoder

Array = NDArray[np.float64]

REQUIRED_TOPICS = (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.CONTROLLER_STATUS)
TRUTH_TOPICS = (T.ODOM_MASTER_TRUTH, T.ODOM_SLAVE_TRUTH)
"""The plants' true states, recorded when their odometry is noisy: then the states, E1/E2 and the
metrics come from them, and the odometry becomes the trajectory's measured states."""
STATUS_LABELS = ("t", "s", "rho", "S", "tau", "cost", "critic", "hjb", "guard", "weights")
STANDOFF_LABELS = (("t", 1), ("o", 4), ("o_dot", 4), ("o_dd", 4))
"""The fields of ``/auv_s/controller/standoff`` (label, size): ``standoff_ref`` is o, o_dot, o_dd."""


@dataclass
class ReadInfo:
    """Where a trajectory came from and what was found wrong on the way."""

    path: Path
    counts: dict[str, int]
    custom_data: dict[str, str]
    warnings: list[str] = field(default_factory=list)
    truncated: bool = False
    namespace: str = ""
    """The namespace the pair was recorded under (``/pair_a``; empty: none)."""


class _Columns:
    """Stamps and fixed-width float rows of one topic, filled message by message.

    Preallocated for the topic's message count when the bag's summary gives it (no copy, no
    growth); doubled when a bag holds more than announced (or announced nothing).
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = max(int(capacity), 16)
        self.n = 0
        self.stamps = np.empty(self.capacity, np.int64)
        self.values: Array | None = None

    def add(self, stamp: int, values: tuple[float, ...]) -> None:
        if self.values is None:
            self.values = np.empty((self.capacity, len(values)))
        if self.n == self.capacity:
            self.capacity *= 2
            self.stamps = np.resize(self.stamps, self.capacity)
            self.values = np.resize(self.values, (self.capacity, self.values.shape[1]))
        self.stamps[self.n] = stamp
        self.values[self.n] = values
        self.n += 1

    def rows(self, width: int) -> tuple[NDArray[np.int64], Array]:
        v = self.values if self.values is not None else np.empty((0, width))
        return self.stamps[:self.n], v[:self.n]


class _Collector:
    """Decode the four topics the trajectory needs as they stream past."""

    def __init__(self, path: Path, counts: dict[str, int]) -> None:
        self.path = path
        self.odom = {t: _Columns(counts.get(t, 0)) for t in (T.ODOM_MASTER, T.ODOM_SLAVE, *TRUTH_TOPICS)}
        self.wrench = _Columns(counts.get(T.WRENCH_CMD, 0))
        self.status = _Columns(counts.get(T.CONTROLLER_STATUS, 0))
        self.status_reader = cdr.Float64ArrayReader()
        self.link = _Columns(counts.get(T.MASTER_LINK, 0))
        self.link_decoder = LinkDecoder()
        self.ref = _Columns(counts.get(T.STANDOFF_REF, 0))
        self.ref_reader = cdr.Float64ArrayReader()
        self.ref_slices: list[slice] | None = None
        self.thrust = _Columns(counts.get(T.THRUSTERS_CMD, 0))
        self.thrust_reader = cdr.Float64ArrayReader()
        self.thrust_width = 0
        self.layout: list[tuple[str, int, int]] | None = None
        self.status_width = 0
        self.seen = dict.fromkeys(REQUIRED_TOPICS + TRUTH_TOPICS + OPTIONAL_TOPICS, 0)

    def add(self, topic: str, data: bytes) -> None:
        try:
            if topic in self.odom:
                stamp, pose, twist = cdr.decode_odometry(data)
                self.odom[topic].add(stamp, pose + twist)
            elif topic == T.WRENCH_CMD:
                stamp, ft = cdr.decode_wrench(data)
                self.wrench.add(stamp, ft)
            elif topic == T.CONTROLLER_STATUS:
                dims, values = self.status_reader.read(data)
                if self.layout is None:
                    self.layout, self.status_width = dims, len(values)
                elif dims != self.layout or len(values) != self.status_width:
                    raise BagError(f"{self.path}: {T.CONTROLLER_STATUS}: the status layout changes "
                                   "during the bag")
                self.status.add(0, values)
            elif topic == T.MASTER_LINK:
                m = self.link_decoder.decode(data)
                self.link.add(m.ns, (*m.x[:5], m.age, *(m.accel or (0.0,) * 5)))
            elif topic == T.STANDOFF_REF:
                dims, values = self.ref_reader.read(data)
                if self.ref_slices is None:
                    self.ref_slices = _standoff_slices(self.path, dims, len(values))
                ref = [v for sl in self.ref_slices for v in values[sl]]
                self.ref.add(round(ref[0] * 1e9), tuple(ref[1:]))
            elif topic == T.THRUSTERS_CMD:
                _, values = self.thrust_reader.read(data)
                if self.thrust_width == 0:
                    self.thrust_width = len(values)
                if len(values) != self.thrust_width or len(values) < 2:
                    raise BagError(f"{self.path}: {T.THRUSTERS_CMD}: {len(values)} values where the bag "
                                   f"began with {self.thrust_width} ([t_k, one thrust per thruster])")
                self.thrust.add(round(values[0] * 1e9), tuple(values[1:]))
            else:
                return
        except (ValueError, IndexError, UnicodeDecodeError) as exc:  # struct.error is a ValueError
            raise BagError(f"{self.path}: a {topic} message does not decode as "
                           f"{T.TOPIC_TYPES.get(topic, '?')} ({exc})") from None
        self.seen[topic] += 1


OPTIONAL_TOPICS = (T.MASTER_LINK, T.STANDOFF_REF, T.THRUSTERS_CMD)
"""Topics read when the bag has them (the link's output, the standoff reference, the thrust commands)."""


def _standoff_slices(path: Path, dims: list[tuple[str, int, int]], n: int) -> list[slice]:
    """Where t, o, o_dot, o_dd are in a standoff message (by label; BagError naming what is wrong)."""
    layout = {label: (stride, size) for label, size, stride in dims}
    out = []
    for label, size in STANDOFF_LABELS:
        off, got = layout.get(label, (-1, 0))
        if got != size or off < 0 or off + size > n:
            raise BagError(f"{path}: {T.STANDOFF_REF}: layout has no field {label} of {size} value(s) "
                           f"(labels found: {', '.join(layout) or 'none'})")
        out.append(slice(off, off + size))
    return out


def _odometry_states(values: Array) -> Array:
    """10-states ``(x, y, z, theta, psi, u, v, w, q, r)`` (psi wrapped) from pose(7) + twist(6) rows."""
    qx, qy, qz, qw = values[:, 3], values[:, 4], values[:, 5], values[:, 6]
    # Same ZYX extraction as ros.conversions.quaternion_to_attitude (roll = 0 for Rz(psi) Ry(theta)).
    theta = np.arcsin(np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
    psi = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return np.column_stack([values[:, 0], values[:, 1], values[:, 2], theta, psi,
                            values[:, 7], values[:, 8], values[:, 9], values[:, 11], values[:, 12]])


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


def _take(a: Array, idx: NDArray[np.intp]) -> Array:
    # Every message aligned, in order (the normal case): no copy of the topic's rows.
    if len(idx) == len(a) and np.array_equal(idx, np.arange(len(a))):
        return a
    return a[idx]


def trajectory_from_messages(messages: Iterable[tuple[str, bytes]], path: Path,
                             custom_data: dict[str, str] | None = None,
                             warnings: list[str] | None = None,
                             counts: dict[str, int] | None = None) -> Any:
    """Build the Trajectory from ``(topic, CDR bytes)`` pairs (see the module docstring).

    ``counts`` (messages per topic, from the bag's summary) sizes the arrays up front.

    Raises
    ------
    BagError
        If a required topic is missing or empty, a message does not decode, the status lacks a
        required label, or the topics share no stamp.
    """
    from auv_sync_ros.core.sim import Trajectory

    warnings = [] if warnings is None else warnings
    col = _Collector(path, counts or {})
    for topic, data in messages:
        col.add(topic, data)
    empty = [t for t in REQUIRED_TOPICS if not col.seen[t]]
    if empty:
        raise BagError(f"{path}: no messages on {', '.join(empty)} (needs {', '.join(REQUIRED_TOPICS)})")
    assert col.layout is not None
    layout = {label: (stride, size) for label, size, stride in col.layout}
    lacking = [lab for lab in STATUS_LABELS if lab not in layout]
    if lacking:
        raise BagError(f"{T.CONTROLLER_STATUS}: layout has no field(s) {', '.join(lacking)} "
                       f"(labels found: {', '.join(layout) or 'none'})")
    truth = all(col.seen[t] for t in TRUTH_TOPICS)
    sm, vm = col.odom[T.ODOM_MASTER_TRUTH if truth else T.ODOM_MASTER].rows(13)
    ss, vs = col.odom[T.ODOM_SLAVE_TRUTH if truth else T.ODOM_SLAVE].rows(13)
    sw, wr = col.wrench.rows(6)
    _, status = col.status.rows(col.status_width)
    xm, xs = _odometry_states(vm), _odometry_states(vs)
    wr = wr[:, [0, 1, 2, 4, 5]]

    t_off = layout["t"][0]
    st = np.asarray(np.rint(status[:, t_off] * 1e9), dtype=np.int64)
    keys = {T.ODOM_MASTER: _key(sm), T.ODOM_SLAVE: _key(ss), T.WRENCH_CMD: _key(sw),
            T.CONTROLLER_STATUS: _key(st)}
    link = col.seen[T.MASTER_LINK] > 0
    if link:  # what the controller was given of AUV-M (the link node's output), aligned like the rest
        s_link, v_link = col.link.rows(11)
        keys[T.MASTER_LINK] = _key(s_link)
    measured: dict[str, Array] = {}
    if truth:  # the odometry the controller received, aligned like the rest
        for topic in (T.ODOM_MASTER, T.ODOM_SLAVE):
            s_, v_ = col.odom[topic].rows(13)
            keys[f"{topic} (measured)"] = _key(s_)
            measured[f"{topic} (measured)"] = _odometry_states(v_)
    common = keys[T.ODOM_MASTER]
    for k in keys.values():
        common = np.intersect1d(common, k)
    if len(common) < 2:
        raise BagError(f"{path}: the topics {', '.join(REQUIRED_TOPICS)} share fewer than 2 stamps; "
                       "nothing to align")
    for topic, k in keys.items():
        extra = len(np.unique(k)) - len(common)
        if extra > 0:
            warnings.append(f"{topic}: {extra} stamps have no match on the other topics and were dropped")
    idx = {topic: _index_of(k, common, topic, warnings) for topic, k in keys.items()}
    xm = _take(xm, idx[T.ODOM_MASTER])
    xs = _take(xs, idx[T.ODOM_SLAVE])
    xm[:, 4] = np.unwrap(xm[:, 4])
    xs[:, 4] = np.unwrap(xs[:, 4])
    stat = _take(status, idx[T.CONTROLLER_STATUS])
    meas: dict[str, Array | None] = dict.fromkeys(("eta_m_meas", "nu_m_meas", "eta_s_meas", "nu_s_meas"))
    for topic, v in ((T.ODOM_MASTER, "m"), (T.ODOM_SLAVE, "s")):
        if truth:
            y = _take(measured[f"{topic} (measured)"], idx[f"{topic} (measured)"])
            y[:, 4] = np.unwrap(y[:, 4])
            meas[f"eta_{v}_meas"] = np.ascontiguousarray(y[:, :5])
            meas[f"nu_{v}_meas"] = np.ascontiguousarray(y[:, 5:])
    seen: dict[str, Array | None] = dict.fromkeys(("eta_m_seen", "master_age", "master_accel_est"))
    if link:
        y = _take(v_link, idx[T.MASTER_LINK])
        seen.update(eta_m_seen=np.ascontiguousarray(y[:, :5]), master_age=y[:, 5].copy(),
                    master_accel_est=np.ascontiguousarray(y[:, 6:]))
    ref: Array | None = None
    if col.seen[T.STANDOFF_REF]:  # the reference the controller tracked, zero before it engaged
        s_ref, v_ref = col.ref.rows(12)
        uniq, first = np.unique(_key(s_ref), return_index=True)
        pos = np.clip(np.searchsorted(uniq, common), 0, len(uniq) - 1)
        hit = uniq[pos] == common
        ref = np.zeros((len(common), 12))
        ref[hit] = v_ref[first[pos[hit]]]
        if not hit.any():
            warnings.append(f"{T.STANDOFF_REF}: no stamp matches the other topics; E1 is eta_S - eta_M")
    thrust_cmd: Array | None = None
    if col.seen[T.THRUSTERS_CMD]:  # every aligned sample's commands, or none (never a partial history)
        s_th, v_th = col.thrust.rows(col.thrust_width - 1)
        uniq, first = np.unique(_key(s_th), return_index=True)
        pos = np.clip(np.searchsorted(uniq, common), 0, len(uniq) - 1)
        hit = uniq[pos] == common
        if hit.all() and np.all(np.isfinite(v_th)):
            thrust_cmd = np.ascontiguousarray(v_th[first[pos]])
        else:
            warnings.append(f"{T.THRUSTERS_CMD}: {int((~hit).sum())} of the aligned samples have no thrust "
                            "command (or a command is not finite); thrust_cmd left out")  # fmt: skip
    del col, status, vm, vs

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
    controller = (custom_data or {}).get("controller") or ("adp" if nw == 10 else "osm_adp")
    arrays = [xm, xs, f("s"), f("rho"), f("tau")]
    if ref is not None:
        arrays.append(ref)
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise BagError(f"{path}: non-finite values in the recorded states or controller status")
    e1 = xs[:, :5] - xm[:, :5]
    e2 = earth_rates(xs) - earth_rates(xm)
    if ref is not None:  # relative to the standoff the controller tracked, as simulate() gives it
        d1, d2 = shift_table(xm, ref)
        e1 -= d1
        e2 -= d2
    return Trajectory(
        controller=controller,
        dt=dt,
        t=t,
        eta_m=np.ascontiguousarray(xm[:, :5]),
        nu_m=np.ascontiguousarray(xm[:, 5:]),
        eta_s=np.ascontiguousarray(xs[:, :5]),
        nu_s=np.ascontiguousarray(xs[:, 5:]),
        e1=e1,
        e2=e2,
        tau=f("tau"),
        wrench_s=np.ascontiguousarray(_take(wr, idx[T.WRENCH_CMD])),
        s=f("s"),
        rho=f("rho"),
        S=f("S"),
        weights=f("weights"),
        cost=f("cost")[:, 0].copy(),
        critic=f("critic")[:, 0].copy(),
        hjb=f("hjb")[:, 0].copy(),
        guard=f("guard")[:, 0] > 0.5,
        standoff_ref=ref,
        thrust_cmd=thrust_cmd,
        **meas,
        **seen,
    )


def read_trajectory(bag: str | Path, namespace: str | None = None) -> tuple[Any, ReadInfo]:
    """Trajectory of a recorded run and what was read (counts, custom data, warnings).

    The pair's topics are found under whatever namespace they were recorded in (a bag names the
    topics as they were on the wire, ``/pair_a/auv_m/odom``); ``namespace`` chooses one when the
    bag holds several pairs. ``ReadInfo.counts`` are by the table's names.

    Raises
    ------
    BagError
        Not a bag, a bag missing a topic the trajectory needs (named), several pairs and no
        ``namespace`` (the namespaces named), or bad contents.
    """
    path = Path(bag)
    reader = BagReader(path)
    try:
        ns = T.pair_namespace(reader.counts, REQUIRED_TOPICS, namespace)
    except ValueError as exc:
        raise BagError(f"{path}: {exc}") from None
    ns = ns or ""
    wire = {T.in_namespace(t, ns): t for t in T.TOPICS}
    counts = {wire[t]: n for t, n in reader.counts.items() if t in wire}
    absent = [t for t in REQUIRED_TOPICS if t not in counts]
    if absent:
        raise BagError(f"{path}: missing topic(s) {', '.join(absent)} (needs {', '.join(REQUIRED_TOPICS)})")
    info = ReadInfo(path, counts, reader.custom_data, list(reader.warnings), reader.truncated, ns)
    optional = (*TRUTH_TOPICS, *OPTIONAL_TOPICS)
    wanted = REQUIRED_TOPICS + tuple(t for t in optional if counts.get(t))
    on_wire = [T.in_namespace(t, ns) for t in wanted]
    messages = ((wire[topic], data) for topic, _, data in reader.messages(on_wire))
    traj = trajectory_from_messages(messages, path, info.custom_data, info.warnings, counts)
    return traj, info
