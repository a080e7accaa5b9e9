"""The one topic table of the graph: name, type, QoS profile, publishing and subscribing nodes.

Every other view is derived from :data:`TOPICS`: the nodes' readiness check (each endpoint of a
node waits for the peers the table names, :func:`expected_peers`), the recorder's default topic
list and types (:data:`TOPIC_TYPES`), the QoS of every endpoint (:func:`auv_sync_ros.ros.qos.qos_for`
looks the profile up by :attr:`Topic.qos`) and the topic table of ``docs/ros-interface.md``
(:func:`markdown_table`; ``test/test_graph_lockstep.py`` checks the page against it). Standard
library only: the launcher and the bag tools import it without rclpy.

Node names are the nodes' defaults (the plants' per role); the recorder subscribes to every topic
and is listed nowhere, :func:`expected_peers` adds it when the graph has one.

Names and namespaces: the constants (:data:`ODOM_MASTER` = ``/auv_m/odom`` ...) are the names *in
the pair's namespace*, what an un-namespaced graph shows and what every bag of a pair holds. The
nodes create their endpoints with :func:`rel` (``auv_m/odom``), so ``-r __ns:=/team_a`` moves every
topic of the pair to ``/team_a/...``. Only :data:`CLOCK` stays absolute: ``/clock`` is the ROS
convention rclpy's time source subscribes to; the launcher of a namespaced graph remaps it to
``/<ns>/clock`` in every process (:func:`clock_remap`), so two lockstep clocks never collide.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

CLOCK = "/clock"
ODOM_MASTER = "/auv_m/odom"
ODOM_SLAVE = "/auv_s/odom"
ODOM_MASTER_TRUTH = "/auv_m/odom/ground_truth"
ODOM_SLAVE_TRUTH = "/auv_s/odom/ground_truth"
WRENCH_CMD = "/auv_s/wrench_cmd"
CONTROLLER_STATUS = "/auv_s/controller/status"
DIAGNOSTICS = "/diagnostics"
SYNC_E1 = "/sync/e1"
SYNC_E2 = "/sync/e2"
SYNC_S = "/sync/s"
SYNC_RHO = "/sync/rho"
SYNC_PROGRESS = "/sync/progress"
MARKERS = "/sync/markers"
MASTER_LINK = "/auv_s/master_link"
SYNC_OFFSET = "/auv_s/sync/offset"
"""The standoff goal (docs/operations.md): from a mission manager, ``auv-sync ctl``, or the
controller announcing a goal set as its ``offset`` parameter."""
SYNC_DOCKING = "/sync/docking"
STANDOFF_REF = "/auv_s/controller/standoff"
"""The shaped standoff the controller tracked at each sample (while engaged): what a bag's
analysis subtracts from eta_S - eta_M to get the controller's E1, E2 (analysis/read.py)."""
LINK = "link"
"""The link node (core/link.py): in the graph when the controller is not given AUV-M's odometry and
model directly; it then reads ``/auv_m/odom`` in the controller's place."""

# Navigation (core/navigation/, docs/navigation.md): each plant's sensors, each vehicle's estimator.
ESTIMATORS = {"master": "auv_m_estimator", "slave": "auv_s_estimator"}
"""The estimator node of each vehicle (in the graph with ``navigation.mode: estimator``)."""
_NAV = {"master": "/auv_m", "slave": "/auv_s"}
IMU = {r: f"{p}/imu/data" for r, p in _NAV.items()}
DVL = {r: f"{p}/dvl/twist" for r, p in _NAV.items()}
DEPTH = {r: f"{p}/depth/pose" for r, p in _NAV.items()}
PRESSURE = {r: f"{p}/depth/pressure" for r, p in _NAV.items()}
USBL = {r: f"{p}/usbl/pose" for r, p in _NAV.items()}
SENSOR_SAMPLE = {r: f"{p}/sensors/sample" for r, p in _NAV.items()}
USBL_RELATIVE = "/auv_s/usbl/relative"
"""AUV-S's relative fix: its position less AUV-M's (``sensors.slave.relative``)."""
RELATIVE_FIX = "relative_fix"
"""Not a node: in a graph's composition when AUV-S has the relative fix. Its plant then reads AUV-M's
ground truth (the fix is of both vehicles' truths) and its estimator AUV-M's estimate (the fix's frame)."""
FILTERED = {r: f"{p}/odometry/filtered" for r, p in _NAV.items()}
"""The estimator's odometry (robot_localization's output name); the controller's odometry inputs are
remapped to it in an estimator graph."""
NAV_TOPICS = frozenset([*(t for d in (IMU, DVL, DEPTH, PRESSURE, USBL, SENSOR_SAMPLE, FILTERED)
                          for t in d.values()), USBL_RELATIVE])  # fmt: skip
"""Topics that exist only when the sensors or the estimators are on (the recorder records them then)."""

THRUSTERS_CMD = "/auv_s/thrusters/cmd"
WRENCH_ALLOCATED = "/auv_s/wrench_allocated"
THRUSTERS_ENVELOPE = "/auv_s/thrusters/envelope"
"""The attainable envelope with the thrusters left (the allocator's, on every re-plan and each
diagnostics period); the monitor reports it and WARNs when ``wrench_limit`` exceeds it."""
ALLOCATOR = "allocator"
"""The allocator node (core/actuation): in the graph with a thruster layout; it then reads
``/auv_s/wrench_cmd`` in the slave plant's place, which reads ``/auv_s/thrusters/cmd`` instead."""
THRUSTER_CMD_THRUST = "/auv_s/thrusters/{name}/cmd_thrust"
"""Per-thruster command (std_msgs/Float64, N; the Gazebo Thruster plugin's convention) under the
thruster's name in its layout (a ROS name token cannot start with a digit, so not its index): one
topic per thruster, so outside the fixed table below; no node of the graph reads them."""


def thruster_topic(name: str) -> str:
    """The per-thruster command topic of the thruster called ``name`` (:data:`THRUSTER_CMD_THRUST`)."""
    return THRUSTER_CMD_THRUST.format(name=name)


FRAME_WORLD = "world_ned"
FRAME_MASTER = "auv_m/base_link_frd"
FRAME_SLAVE = "auv_s/base_link_frd"

GLOBAL_TOPICS = frozenset({CLOCK})
"""Topics that keep their absolute name (remapped, not namespaced)."""


def rel(name: str) -> str:
    """The name a node creates its endpoint with: relative (``auv_m/odom``), ``/clock`` as it is."""
    return name if name in GLOBAL_TOPICS else name.lstrip("/")


def in_namespace(name: str, namespace: str) -> str:
    """The fully resolved name of table topic ``name`` in ``namespace`` (``/`` or ``/team_a``)."""
    ns = namespace.rstrip("/")
    return f"{ns}{name}" if ns and name not in GLOBAL_TOPICS else name


def clock_remap(namespace: str) -> list[str]:
    """The ``--ros-args`` remap that gives a namespaced graph its own clock (``/clock:=/ns/clock``)."""
    ns = namespace.rstrip("/")
    return ["-r", f"{CLOCK}:={ns}{CLOCK}"] if ns else []


def pair_namespaces(names: Iterable[str], required: Sequence[str]) -> list[str]:
    """The namespaces (``""`` for none, else ``/a/b``) under which every table topic of ``required``
    is among the resolved topic ``names`` (a bag's topics), sorted."""
    have = set(names)
    out = set()
    for n in have:
        if n.endswith(required[0]):
            ns = n[: len(n) - len(required[0])]
            if (ns == "" or ns.startswith("/")) and all(in_namespace(t, ns) in have for t in required):
                out.add(ns)
    return sorted(out)


def pair_namespace(names: Iterable[str], required: Sequence[str], namespace: str | None = None) -> str | None:
    """The one namespace of the pair among ``names`` (:func:`pair_namespaces`), ``""`` for none.

    ``namespace`` (``--namespace``) chooses one; None: the only one there is. Returns None when no
    namespace holds every ``required`` topic. ValueError (one line, naming those found) when the
    chosen one is not there, or several are and none was chosen.
    """
    found = pair_namespaces(names, required)
    listed = ", ".join(ns or "/" for ns in found)
    if namespace is not None:
        ns = check_namespace(namespace)
        if ns not in found:
            raise ValueError(f"no pair under the namespace {ns or '/'} (found: {listed or 'none'})")
        return ns
    if len(found) > 1:
        raise ValueError(f"pairs under several namespaces ({listed}): choose one with --namespace")
    return found[0] if found else None


def check_namespace(namespace: str) -> str:
    """``namespace`` as ``/a/b`` (ValueError naming the problem if it is not a valid ROS namespace)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    for token in ns.split("/")[1:]:
        if not token or not (token[0].isalpha() or token[0] == "_") or not all(
            c.isalnum() or c == "_" for c in token
        ):
            raise ValueError(f"{namespace!r} is not a ROS namespace (tokens of letters, digits, _; "
                             "not starting with a digit)")
    return ns


RECORDER = "recorder"
"""The recorder's node name: it subscribes to every topic of the table."""

_PLANTS = ("auv_m_plant", "auv_s_plant")
_STATE_READERS = ("controller", "monitor", "markers")


@dataclass(frozen=True)
class Topic:
    """One row of the table.

    Attributes
    ----------
    name, type_name : str
        Topic name and ROS type as bags write it (``pkg/msg/Name``).
    qos : str
        Name of the profile in :mod:`auv_sync_ros.ros.qos` every endpoint uses.
    publishers, subscribers : tuple of str
        Nodes with a writer / a reader on the topic (the recorder aside).
    lockstep_subscribers : tuple of str
        Readers that exist only in lockstep mode.
    doc : str
        What the topic carries (the docs' table).
    """

    name: str
    type_name: str
    qos: str
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]
    lockstep_subscribers: tuple[str, ...] = ()
    doc: str = ""

    def readers(self, lockstep: bool) -> tuple[str, ...]:
        """The nodes reading the topic in this mode (the recorder aside)."""
        return self.subscribers + (self.lockstep_subscribers if lockstep else ())


_SYNC_DOC = "monitor's {}, std_msgs/Float64MultiArray of the 5 DOF (x, y, z, theta, psi)"


def _navigation_topics() -> list[Topic]:
    """Per vehicle: the plant's sensor messages (read by the vehicle's estimator) and the estimate."""
    out = []
    for role, plant in (("master", "auv_m_plant"), ("slave", "auv_s_plant")):
        est = ESTIMATORS[role]
        out += [
            Topic(IMU[role], "sensor_msgs/msg/Imu", "STATE_QOS", (plant,), (est,),
                  doc="AHRS/IMU: orientation (pitch, yaw) and gyro rates with covariances, no acceleration"),
            Topic(DVL[role], "geometry_msgs/msg/TwistWithCovarianceStamped", "STATE_QOS", (plant,), (est,),
                  doc="DVL bottom-track velocity in the body frame, with covariance (none while lost)"),
            Topic(DEPTH[role], "geometry_msgs/msg/PoseWithCovarianceStamped", "STATE_QOS", (plant,), (est,),
                  doc="depth as a pose carrying z (x, y, attitude with variance 1e6: not measured)"),
            Topic(PRESSURE[role], "sensor_msgs/msg/FluidPressure", "STATE_QOS", (plant,), (),
                  doc="the pressure sensor itself: p_atm + rho g z (Pa), with variance"),
            Topic(USBL[role], "geometry_msgs/msg/PoseWithCovarianceStamped", "STATE_QOS", (plant,), (est,),
                  doc="USBL fix: position with covariance, stamped at the fix's instant (delivered later)"),
            Topic(SENSOR_SAMPLE[role], "sensor_msgs/msg/TimeReference", "STATE_QOS", (plant,), (est,),
                  doc="per sample, after its readings: stamp t_k, source = the readings published "
                      "(imu,dvl,depth,usbl), time_ref = the USBL fix's stamp (lockstep pacing)"),
            Topic(FILTERED[role], "nav_msgs/msg/Odometry", "STATE_QOS", (est,),
                  ("controller", *((LINK, ESTIMATORS["slave"]) if role == "master" else ())),
                  doc="the estimator's odometry with covariance, every sample (the controller's input; "
                      "AUV-M's also AUV-S's estimator's with the relative fix)"),
        ]
    out.append(Topic(USBL_RELATIVE, "geometry_msgs/msg/PoseWithCovarianceStamped", "STATE_QOS",
                     ("auv_s_plant",), (ESTIMATORS["slave"],),
                     doc="AUV-S's relative fix: its position minus AUV-M's (earth axes), with covariance, "
                         "stamped at the fix's instant (delivered later)"))  # fmt: skip
    return out

TOPICS: dict[str, Topic] = {
    t.name: t
    for t in (
        Topic(CLOCK, "rosgraph_msgs/msg/Clock", "CLOCK_QOS", ("clock",),
              (*_PLANTS, "controller", "monitor"), doc="sim time, lockstep or realtime"),
        Topic(ODOM_MASTER, "nav_msgs/msg/Odometry", "STATE_QOS", ("auv_m_plant",), (*_STATE_READERS, LINK),
              doc=f"AUV-M state: pose in {FRAME_WORLD}, twist in {FRAME_MASTER}"),
        Topic(ODOM_SLAVE, "nav_msgs/msg/Odometry", "STATE_QOS", ("auv_s_plant",), _STATE_READERS,
              doc=f"AUV-S state: pose in {FRAME_WORLD}, twist in {FRAME_SLAVE}"),
        # Published only while sensor noise makes the odometry differ from the true state.
        Topic(ODOM_MASTER_TRUTH, "nav_msgs/msg/Odometry", "STATE_QOS", ("auv_m_plant",), ("auv_s_plant",),
              doc="AUV-M true state when /auv_m/odom is noisy or the sensors are on (analysis and metrics "
                  "use it; AUV-S's plant for the relative fix)"),
        Topic(ODOM_SLAVE_TRUTH, "nav_msgs/msg/Odometry", "STATE_QOS", ("auv_s_plant",), (),
              doc="AUV-S true state when /auv_s/odom is noisy (analysis and metrics use it)"),
        Topic(MASTER_LINK, "std_msgs/msg/Float64MultiArray", "STATE_QOS", (LINK,),
              ("controller", ESTIMATORS["slave"]),
              doc="AUV-M as the controller is given it over the acoustic link: state, acceleration "
                  "estimate, age, packets (interface/link.py); with the relative fix AUV-S's estimator's "
                  "frame"),
        Topic(WRENCH_CMD, "geometry_msgs/msg/WrenchStamped", "COMMAND_QOS", ("controller",),
              ("auv_s_plant", ALLOCATOR, "auv_s_estimator"),
              doc="body wrench of AUV-S, stamped with the states it was computed from (read by the "
                  "allocator instead of the plant with a thruster layout)"),
        Topic(THRUSTERS_CMD, "std_msgs/msg/Float64MultiArray", "COMMAND_QOS", (ALLOCATOR,), ("auv_s_plant",),
              doc="thrust command of every thruster (N), data = [t_k, f_0 .. f_n-1], layout label "
                  "t,<thruster names>; stamped t_k like the wrench it realises"),
        Topic(WRENCH_ALLOCATED, "geometry_msgs/msg/WrenchStamped", "STATUS_QOS", (ALLOCATOR,), (),
              doc="body wrench B f of the thrust commands (what the allocation achieves of wrench_cmd)"),
        Topic(THRUSTERS_ENVELOPE, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", (ALLOCATOR,), ("monitor",),
              doc="attainable envelope per axis X Y Z M N with the thrusters left, and which failed at "
                  "what thrust: labelled t, envelope, failed,<names>, thrust,<names>; on each re-plan "
                  "and diagnostics period"),
        Topic(CONTROLLER_STATUS, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", ("controller",),
              ("monitor",), doc="labelled fields: t, s, rho, S, tau, wrench, cost, J, H, flags, weights"),
        Topic(SYNC_E1, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", ("monitor",), (),
              doc=_SYNC_DOC.format("E1 = eta_S - eta_M")),
        Topic(SYNC_E2, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", ("monitor",), (),
              doc=_SYNC_DOC.format("E2 = eta_dot_S - eta_dot_M")),
        Topic(SYNC_S, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", ("monitor",), (),
              doc=_SYNC_DOC.format("s = K E1 + E2")),
        Topic(SYNC_RHO, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", ("monitor",), (),
              doc=_SYNC_DOC.format("rho(t)")),
        # The latest t_k whose monitor outputs are out and controller status is in (at most every
        # few ms of wall time): the lockstep clock follows it.
        Topic(SYNC_PROGRESS, "rosgraph_msgs/msg/Clock", "STATUS_QOS", ("monitor",), (),
              lockstep_subscribers=("clock",), doc="latest t_k the monitor has checked (lockstep pacing)"),
        Topic(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", "DIAGNOSTICS_QOS",
              ("monitor", "controller", *_PLANTS, LINK, ALLOCATOR, *ESTIMATORS.values()), (),
              doc="OK/WARN/ERROR of every node, about 1 Hz"),
        Topic(MARKERS, "visualization_msgs/msg/MarkerArray", "STATUS_QOS", ("markers",), (),
              doc="3-D view: both hulls, their trails, the E1 arrow; one per 0.1 s of sim time"),
        Topic(SYNC_OFFSET, "geometry_msgs/msg/PoseStamped", "COMMAND_QOS", ("controller",),
              ("controller", "monitor"),
              doc=f"standoff goal: AUV-S's pose in {FRAME_MASTER}'s heading frame (x, y, z, yaw), "
                  "applied from header.stamp (0: at once); also from a mission manager or auv-sync ctl"),
        Topic(SYNC_DOCKING, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", ("monitor",), (),
              doc="monitor's docking check: docked (0/1), docking time, distance and heading error "
                  "to the docking pose, once per diagnostics period"),
        Topic(STANDOFF_REF, "std_msgs/msg/Float64MultiArray", "STATUS_QOS", ("controller",), (),
              doc=f"shaped standoff the controller tracked at t_k (in {FRAME_MASTER}'s heading frame), "
                  "labelled t, o, o_dot, o_dd; only while a standoff is engaged (analysis: E1, E2)"),
        *_navigation_topics(),
    )
}  # fmt: skip
"""Every topic the graph publishes; the recorder records all of them by default."""

TOPIC_TYPES: dict[str, str] = {name: t.type_name for name, t in TOPICS.items()}
"""``{topic: type name}`` (a view of :data:`TOPICS`)."""

NODES: tuple[str, ...] = tuple(
    dict.fromkeys(n for t in TOPICS.values() for n in (*t.publishers, *t.readers(True)))
)
"""Every node the table names (the recorder aside)."""


def graph_readers(t: Topic, graph: Iterable[str], lockstep: bool) -> set[str]:
    """The nodes of ``graph`` (node names) that read ``t``, the recorder included if it is there."""
    members = set(graph)
    readers = set(t.readers(lockstep)) | ({RECORDER} if RECORDER in members else set())
    # With the estimators, the controller (and the link) read them in place of the plants' odometry.
    nav = ESTIMATORS["master"] in members
    if RELATIVE_FIX not in members and t.name in (ODOM_MASTER_TRUTH, FILTERED["master"], MASTER_LINK):
        readers -= {"auv_s_plant", ESTIMATORS["slave"]}
    if nav and t.name in (ODOM_MASTER, ODOM_SLAVE):
        readers -= {"controller", LINK}
    if not nav and t.name in FILTERED.values():
        readers -= {"controller", LINK}
    # The controller reads AUV-M from the link node when there is one, else from its odometry.
    master = FILTERED["master"] if nav else ODOM_MASTER
    if t.name == (master if LINK in members else MASTER_LINK):
        readers.discard("controller")
    # With a thruster layout the allocator reads the wrench and the slave plant the thrusts.
    if t.name == WRENCH_CMD:
        readers.discard("auv_s_plant" if ALLOCATOR in members else ALLOCATOR)
    if t.name == THRUSTERS_CMD and ALLOCATOR not in members:
        readers.discard("auv_s_plant")
    return readers & members


def expected_peers(node: str, graph: Iterable[str], lockstep: bool) -> dict[tuple[str, str], int]:
    """How many peers each endpoint of ``node`` must have matched in a graph of ``graph`` nodes.

    Returns ``{("pub" | "sub", topic): count}``: for each of ``node``'s writers the number of
    other nodes of the graph that read the topic (the recorder included if the graph has one),
    for each of its readers the number of nodes that write it.
    """
    members = set(graph)
    out: dict[tuple[str, str], int] = {}
    for t in TOPICS.values():
        readers = graph_readers(t, members, lockstep)
        if node in t.publishers:
            out[("pub", t.name)] = len((readers & members) - {node})
        if node in readers:
            out[("sub", t.name)] = len((set(t.publishers) & members) - {node})
    return out


def message_class(type_name: str) -> Any:
    """The Python message class of ``pkg/msg/Name`` (ImportError or AttributeError if not installed)."""
    pkg, ns, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def markdown_table() -> str:
    """The topic table of ``docs/ros-interface.md``."""
    rows = ["| topic | type | QoS | publishers | subscribers (+ recorder) | what |",
            "|---|---|---|---|---|---|"]
    for t in TOPICS.values():
        subs = ", ".join(t.subscribers) or "-"
        if t.lockstep_subscribers:
            subs = (subs + ", " if t.subscribers else "") + ", ".join(t.lockstep_subscribers) + " (lockstep)"
        pubs = ", ".join(t.publishers)
        rows.append(f"| `{rel(t.name)}` | {t.type_name} | {t.qos} | {pubs} | {subs} | {t.doc} |")
    return "\n".join(rows)
