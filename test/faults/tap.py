"""A test's own tap on a graph: raw captures of topics, raw publishing, runtime parameters.

What the launcher used to do for the tests (its ``capture``/``publish``/``set_parameters``
hooks), now in a node of the test process, on its own :class:`rclpy.context.Context` in the
graph's domain, reading with a reliable volatile profile. Create it before the graph and give the
graph its :attr:`Tap.observers`: the graph's writers then wait for its readers before the clock
starts, so it misses nothing from t_0.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from typing import Any

from test.faults.injector import prepare_process_env, wait_until_quiet


class Tap:
    """Captures ``capture`` topics as ``(monotonic ns, serialized bytes)`` and publishes raw bytes.

    Parameters
    ----------
    domain_id : int
        ROS_DOMAIN_ID of the graph.
    capture : iterable of str
        Topics of the table to record (:attr:`captured`).
    publish : iterable of str
        Topics of the table to publish on (:meth:`publish`).
    namespace : str
        The graph's namespace (``/team_a``; default none): the tap reads the pair's topics there.
    """

    def __init__(self, domain_id: int, capture: Iterable[str] = (), publish: Iterable[str] = (),
                 namespace: str = "") -> None:  # fmt: skip
        prepare_process_env()
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from auv_sync_ros.interface import topics as T
        from auv_sync_ros.ros.qos import qos_for, reader_qos_for

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("test_tap", context=self.context)
        self.captured: dict[str, list[tuple[int, bytes]]] = {}
        self.observers = dict.fromkeys(capture, 1)
        """``{topic: 1}`` per captured topic, for the graph's ``observers``."""
        self._lock = threading.Lock()
        self._subs: dict[str, Any] = {}
        for topic in capture:
            store = self.captured.setdefault(topic, [])

            def on_raw(data: bytes, store: list[tuple[int, bytes]] = store) -> None:
                with self._lock:
                    store.append((time.monotonic_ns(), data))

            self._subs[topic] = self.node.create_subscription(
                T.message_class(T.TOPIC_TYPES[topic]), T.in_namespace(topic, namespace), on_raw,
                reader_qos_for(topic), raw=True)  # fmt: skip
        self._pubs = {t: self.node.create_publisher(T.message_class(T.TOPIC_TYPES[t]),
                                                    T.in_namespace(t, namespace), qos_for(t))
                      for t in publish}  # fmt: skip
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name="test_tap", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # the context went down under us
                return

    def wait_matched(self, topic: str, timeout: float = 10.0) -> bool:
        """Wait until the capture of ``topic`` has matched a writer (a node started beside the tap,
        not by a graph with the tap among its observers, publishes before that match is made)."""
        sub = self._subs[topic]
        deadline = time.monotonic() + timeout
        while sub.get_publisher_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        return bool(sub.get_publisher_count())

    def publish(self, topic: str, data: bytes, match_timeout: float = 10.0) -> None:
        """Publish serialized ``data`` on ``topic`` (waits for a first matched reader)."""
        pub = self._pubs[topic]
        deadline = time.monotonic() + match_timeout
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        pub.publish(data)

    def handshake(self, messages: Iterable[tuple[str, bytes]], reply: str, timeout: float = 60.0,
                  every: float = 0.25) -> bool:  # fmt: skip
        """Publish ``messages`` again every ``every`` s until something arrives on ``reply``.

        A matched writer (:meth:`publish`) only says the node's reader is known here: the node
        may not yet know this writer and then drops what it is sent. A reply is the one proof
        that the node hears us; what follows the handshake is then delivered (reliable QoS).
        """
        messages = list(messages)
        store = self.captured[reply]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for topic, data in messages:
                self.publish(topic, data, match_timeout=max(0.0, deadline - time.monotonic()))
            until = time.monotonic() + every
            while time.monotonic() < until:
                if store:
                    return True
                time.sleep(0.01)
        return bool(store)

    def set_parameters(
        self, node: str, values: dict[str, Any], timeout: float = 10.0
    ) -> list[tuple[bool, str]]:
        """``set_parameters`` on a graph node; one ``(successful, reason)`` per value."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node)
        if not client.wait_for_services(timeout_sec=timeout):
            raise TimeoutError(f"{node}: parameter service not available")
        fut = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        deadline = time.monotonic() + timeout
        while not fut.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{node}: set_parameters timed out")
            time.sleep(0.01)
        res = fut.result()
        return [(bool(r.successful), str(r.reason)) for r in res.results] if res is not None else []

    def drain(self, quiet_s: float = 0.5, max_s: float = 60.0) -> None:
        """Wait until nothing new arrived for ``quiet_s``: the executor dispatches what DDS holds.

        The writers count a sample as delivered once it is in this reader's history, so a graph
        can stop while the tap's executor (slower than a lockstep graph) is still behind.
        """
        def total() -> int:
            with self._lock:
                return sum(len(v) for v in self.captured.values())

        wait_until_quiet(total, quiet_s, max_s)

    def close(self) -> None:
        """Dispatch what is still queued, stop spinning and shut the context down (idempotent)."""
        if self.context.ok():
            self.drain()
        if self.context.ok():
            self._rclpy.shutdown(context=self.context)
        self._thread.join(timeout=5.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        except Exception:  # already gone with its context
            pass

    def __enter__(self) -> Tap:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
