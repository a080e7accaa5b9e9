"""Named QoS profiles: the single place that fixes reliability, durability and depth.

Which topic uses which profile is a column of the topic table (:data:`auv_sync_ros.interface.topics.TOPICS`).

Why these choices
-----------------
* Every publisher is RELIABLE so that a reliable recorder loses nothing (a best-effort reader, such
  as rclpy's own ``/clock`` TimeSource subscription, still matches a reliable writer).
* State, command and clock writers are TRANSIENT_LOCAL: the nodes of a graph start in any order and
  discovery is asynchronous, so a reader that matches a little late still receives the samples
  published before it matched (the lockstep protocol would otherwise deadlock on a lost first
  sample). Readers in our nodes request TRANSIENT_LOCAL for the same reason.
* KEEP_LAST with a deep history (:data:`HISTORY_DEPTH` samples, 100 s at 100 Hz) instead of
  KEEP_ALL: a stalled reader can never block a publisher (which would stall the simulation), and
  any reader that keeps within 100 s of sim time of the writer loses nothing (why not shallower:
  docs/performance.md, "History depth"). A full history costs a writer about its depth in samples
  of memory, reached after 100 s of sim time (the clock's, which publishes every 20th sample in
  lockstep, after 2000 s): bounded, whatever the mission's length.
* ``/diagnostics`` is transient-local too (with a shorter history: it is ~1 Hz per publisher), so the
  recorder also gets the first reports, sent while it was still matching the publishers; a
  volatile reader (the ROS convention, e.g. a diagnostic aggregator) still matches.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from auv_sync_ros.interface import topics

HISTORY_DEPTH = 10000
"""Writer and reader history of the 100 Hz topics (samples)."""


def _profile(depth: int, durability: DurabilityPolicy) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=durability,
    )


CLOCK_QOS = _profile(HISTORY_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL)
"""``/clock``: reliable, transient-local, depth :data:`HISTORY_DEPTH`."""

STATE_QOS = _profile(HISTORY_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL)
"""``/auv_m/odom``, ``/auv_s/odom``: reliable, transient-local, depth :data:`HISTORY_DEPTH`."""

COMMAND_QOS = _profile(HISTORY_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL)
"""``/auv_s/wrench_cmd``: reliable, transient-local, depth :data:`HISTORY_DEPTH`."""

STATUS_QOS = _profile(HISTORY_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL)
"""``/auv_s/controller/status`` and ``/sync/*``: reliable, transient-local, depth :data:`HISTORY_DEPTH`."""

DIAGNOSTICS_QOS = _profile(100, DurabilityPolicy.TRANSIENT_LOCAL)
"""``/diagnostics``: reliable, transient-local, depth 100 (about 1 Hz per publisher)."""

PROFILES: dict[str, QoSProfile] = {
    "CLOCK_QOS": CLOCK_QOS,
    "STATE_QOS": STATE_QOS,
    "COMMAND_QOS": COMMAND_QOS,
    "STATUS_QOS": STATUS_QOS,
    "DIAGNOSTICS_QOS": DIAGNOSTICS_QOS,
}
"""The named profiles; each topic of :data:`auv_sync_ros.interface.topics.TOPICS` names one of them."""

QOS_BY_TOPIC: dict[str, QoSProfile] = {name: PROFILES[t.qos] for name, t in topics.TOPICS.items()}
"""The profile every publisher of a topic offers; readers (recorder included) should request it."""

PROFILE_NAMES: dict[str, str] = {name: t.qos for name, t in topics.TOPICS.items()}
"""Name of each topic's profile (a view of the topic table, kept for the bag tools)."""


def qos_for(topic: str) -> QoSProfile:
    """Return the named profile of ``topic`` (KeyError for a topic outside the graph)."""
    return QOS_BY_TOPIC[topic]
