"""foxglove_bridge: the graph's topics on a Foxglove WebSocket server (docs/graph.md, "Watch
it live").

    scripts/ros2run slipsole_tools foxglove_bridge --ros-args -p port:=8765

Every topic of the graph (or the ``topics`` listed) is advertised as a Foxglove channel with
its ROS 2 schema (``ros2msg``) and ``cdr`` encoding; a ROS subscription (raw: the serialized
message is forwarded unchanged) exists only while a client is subscribed to the channel, with
a QoS that matches the topic's publishers (best effort if any publisher is, transient local if
all are). Message log times are header stamps (sim time under ``use_sim_time``; the server then
also sends the ROS time to clients, ``Capability.Time``). Counts (received, forwarded,
throttled) on /diagnostics at 1 Hz. Parameters: ``live_view.LiveViewConfig``.
"""

from __future__ import annotations

import queue
import sys
import time

import foxglove
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from slipsole_common.rosnode import Diagnostics, declare_config, run_node

from ..live_view import LiveView, LiveViewConfig

NODE_NAME = "foxglove_bridge"


def _message_class(typename: str):
    import importlib

    pkg, kind, name = typename.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class _Listener:
    """Foxglove server callbacks (a server thread): queued for the executor's thread."""

    def __init__(self, todo: queue.SimpleQueue):
        self.todo = todo

    def on_subscribe(self, client, channel):
        self.todo.put(("subscribe", channel.id))

    def on_unsubscribe(self, client, channel):
        self.todo.put(("unsubscribe", channel.id))


class FoxgloveBridge(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        self.opts = declare_config(self, LiveViewConfig())
        self.view = LiveView(self.opts)
        self.todo: queue.SimpleQueue = queue.SimpleQueue()
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        caps = [foxglove.Capability.Time] if self.sim_time else []
        self.server = foxglove.start_server(
            name=f"slipsole {self.get_fully_qualified_name()}",
            host=self.opts.host,
            port=self.opts.port,
            capabilities=caps,
            server_listener=_Listener(self.todo),
            supported_encodings=["cdr"],
        )
        self.port = self.server.port
        self.subs: dict[str, object] = {}
        self.n_client_subs = 0  # channels with a subscribed client, summed over clients
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{self.opts.host}:{self.port} "
            f"(open it in Foxglove; layout src/slipsole_tools/foxglove/slipsole_live.json)"
        )
        self.diag = Diagnostics(self, "live view")
        self.create_timer(self.opts.poll_period, self.discover)
        self.create_timer(0.02, self.handle_requests)
        if self.sim_time:
            self.create_timer(self.opts.time_period, self.broadcast_time)
        self.discover()

    # ------------------------------------------------------------------ topics
    def discover(self):
        for name, types in self.get_topic_names_and_types():
            if name in self.view.topics or name in self.view.skipped:
                continue
            if not self.view.wants(name, self.get_namespace()):
                continue
            if not self.count_publishers(name):
                continue
            if len(types) > 1:
                self.get_logger().warning(f"{name} has several types {types}: using {types[0]}")
            topic = self.view.advertise(name, types[0])
            if topic is None:
                self.get_logger().warning(f"not bridging {name}: {self.view.skipped[name]}")
            else:
                self.get_logger().info(f"advertised {name} ({topic.type})")
        self._report()

    def _qos(self, name: str) -> QoSProfile:
        infos = self.get_publishers_info_by_topic(name)
        best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
        latched = bool(infos) and all(
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
        )
        return QoSProfile(
            depth=100,
            reliability=ReliabilityPolicy.BEST_EFFORT
            if best_effort
            else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

    def handle_requests(self):
        while True:
            try:
                what, channel_id = self.todo.get_nowait()
            except queue.Empty:
                break
            topic = self.view.by_channel.get(channel_id)
            if topic is None:
                continue
            if what == "subscribe":
                self.n_client_subs += 1
                if topic.name not in self.subs:
                    self.subs[topic.name] = self._subscribe(topic)
                    topic.subscribed = True
            else:
                self.n_client_subs = max(0, self.n_client_subs - 1)
                if not topic.channel.has_sinks() and topic.name in self.subs:
                    self.destroy_subscription(self.subs.pop(topic.name))
                    topic.subscribed = False

    def _subscribe(self, topic):
        view = self.view
        holder = []

        def callback(data, info=None):
            now = time.time_ns() if not self.sim_time else self.get_clock().now().nanoseconds
            view.forward(topic, data, now)
            # take what else is queued on this topic now: one executor cycle per batch
            sub = holder[0]
            with sub.handle:
                for _ in range(1000):
                    taken = sub.handle.take_message(sub.msg_type, True)
                    if taken is None:
                        break
                    view.forward(topic, taken[0], now)

        sub = self.create_subscription(
            _message_class(topic.type), topic.name, callback, self._qos(topic.name), raw=True
        )
        holder.append(sub)
        self.get_logger().info(f"client subscribed: forwarding {topic.name}")
        return sub

    def broadcast_time(self):
        self.server.broadcast_time(self.get_clock().now().nanoseconds)

    def _report(self):
        counts = self.view.counts()
        values = {"url": f"ws://{self.opts.host}:{self.port}", "channels": len(counts)}
        for name, c in counts.items():
            values[f"{name}"] = (
                f"received {c['received']}, forwarded {c['forwarded']}, throttled {c['throttled']}"
            )
        for name, why in self.view.skipped.items():
            values[f"skipped {name}"] = why
        level = 1 if self.view.skipped else 0
        self.diag.update(
            level,
            f"{len(counts)} channels on port {self.port}, {len(self.subs)} forwarded",
            values.items(),
        )

    def destroy_node(self):
        try:
            self.server.stop()
        finally:
            super().destroy_node()


def main(argv=None):
    from slipsole_common.schema import ParameterError

    return run_node(FoxgloveBridge, argv, NODE_NAME, config_errors=(ParameterError,))


if __name__ == "__main__":
    sys.exit(main())
