"""The live view's core, without ROS: Foxglove channels for the graph's topics, throttling,
counts, and the layout file (docs/graph.md, "Watch it live").

``LiveView`` advertises one Foxglove channel per ROS topic, with the topic's ROS 2 type as the
schema (``ros2msg`` text as rosbag2 stores it, from ``slipsole_bags.types.TypeRegistry``) and
``cdr`` as the message encoding, so a Foxglove client decodes the serialized messages the
bridge forwards unchanged. Each topic is forwarded at most ``max_rate`` times per second of
message time (the rest is counted as throttled, never dropped silently); event topics
(``unthrottled``) are forwarded in full. The rclpy layer (``nodes/foxglove_bridge.py``)
discovers topics, subscribes only to what a client subscribed to, and feeds this.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import foxglove

from slipsole_bags.types import DefinitionError, TypeRegistry, header_stamp_ns, normalize_type
from slipsole_common.schema import param

#: The layout shipped with the repository (installed to share/slipsole_tools/foxglove/).
LAYOUT = Path(__file__).resolve().parents[1] / "foxglove" / "slipsole_live.json"


@dataclass
class LiveViewConfig:
    """The foxglove_bridge node's parameters (read-only, read at start)."""

    host: str = param("127.0.0.1", desc="address the Foxglove WebSocket server binds to")
    port: int = param(
        8765, lo=0, hi=65535, desc="TCP port of the Foxglove WebSocket server (0: any free one)"
    )
    topics: list[str] = param(
        [], desc="topics to bridge (absolute or relative names); empty: every topic"
    )
    exclude: str = param("", desc="regular expression: topics matching it are not bridged")
    max_rate: float = param(
        100.0,
        unit="Hz",
        lo=0.0,
        hi=100000.0,
        desc="at most this many messages per second of message time per topic (the rest "
        "is counted as throttled); 0 = every message",
    )
    unthrottled: list[str] = param(
        ["valve_command", "friction_impulse", "run_summary", "diagnostics"],
        desc="topics (last name component) always forwarded in full (events)",
    )
    poll_period: float = param(
        0.2, unit="s", lo=0.01, hi=60.0, desc="topic discovery period (wall time)"
    )
    time_period: float = param(
        0.1,
        unit="s",
        lo=0.01,
        hi=60.0,
        desc="with use_sim_time: how often the server tells clients the ROS time",
    )


@dataclass
class BridgedTopic:
    """One ROS topic on one Foxglove channel, with its counts."""

    name: str
    type: str
    channel: foxglove.Channel
    header: bool
    throttle_s: float
    received: int = 0
    forwarded: int = 0
    throttled: int = 0
    last_ns: int | None = None
    subscribed: bool = False


@dataclass
class LiveView:
    """Foxglove channels for ROS topics (see the module doc)."""

    config: LiveViewConfig = field(default_factory=LiveViewConfig)
    context: foxglove.Context | None = None  # None: the global one

    def __post_init__(self):
        self.registry = TypeRegistry()
        self.topics: dict[str, BridgedTopic] = {}
        self.by_channel: dict[int, BridgedTopic] = {}
        self.skipped: dict[str, str] = {}
        self._exclude = re.compile(self.config.exclude) if self.config.exclude else None
        self._unthrottled = {t.strip("/").split("/")[-1] for t in self.config.unthrottled}

    def wants(self, name: str, namespace: str = "/") -> bool:
        """Whether topic ``name`` (absolute) is bridged; relative names in ``topics`` are
        taken in ``namespace``."""
        full = "/" + name.lstrip("/")
        if self._exclude is not None and self._exclude.search(full):
            return False
        wanted = [t.strip() for t in self.config.topics if t.strip()]
        if not wanted:
            return True
        ns = "/" + namespace.strip("/")
        return any(full == (t if t.startswith("/") else f"{ns.rstrip('/')}/{t}") for t in wanted)

    def schema(self, msgtype: str) -> foxglove.Schema:
        """The Foxglove schema of a ROS 2 type: its ros2msg definition text."""
        text, _hash = self.registry.msgdef(msgtype)
        return foxglove.Schema(
            name=normalize_type(msgtype), encoding="ros2msg", data=text.encode("utf-8")
        )

    def advertise(self, name: str, msgtype: str) -> BridgedTopic | None:
        """A channel for topic ``name`` of ``msgtype``; None (and ``skipped``) if the type has
        no definition here."""
        if name in self.topics:
            return self.topics[name]
        msgtype = normalize_type(msgtype)
        try:
            schema = self.schema(msgtype)
        except DefinitionError as exc:
            self.skipped[name] = str(exc)
            return None
        channel = foxglove.Channel(
            name,
            schema=schema,
            message_encoding="cdr",
            context=self.context,
            metadata={"ros_type": msgtype},
        )
        last = name.strip("/").split("/")[-1]
        rate = self.config.max_rate
        throttle = 0.0 if rate <= 0 or last in self._unthrottled else 1.0 / rate
        topic = BridgedTopic(
            name, msgtype, channel, self.registry.first_field_is_header(msgtype), throttle
        )
        self.topics[name] = topic
        self.by_channel[channel.id()] = topic
        return topic

    def forward(self, topic: BridgedTopic, data: bytes, receive_ns: int) -> bool:
        """Log one serialized message on its channel, unless throttled; the log time is the
        header stamp (receive time if it has none). Returns whether it was forwarded."""
        topic.received += 1
        stamp = header_stamp_ns(data) if topic.header else None
        t_ns = receive_ns if stamp is None else stamp
        if (
            topic.throttle_s > 0
            and topic.last_ns is not None
            and 0 <= t_ns - topic.last_ns < topic.throttle_s * 1e9
        ):
            topic.throttled += 1
            return False
        topic.last_ns = t_ns
        topic.channel.log(data, log_time=t_ns)
        topic.forwarded += 1
        return True

    def counts(self) -> dict:
        """Per topic: received, forwarded, throttled (for /diagnostics and tests)."""
        return {
            name: {"received": t.received, "forwarded": t.forwarded, "throttled": t.throttled}
            for name, t in self.topics.items()
        }


# ---------------------------------------------------------------------------- the layout
_PATH = re.compile(r"^(?P<topic>/[A-Za-z0-9_/]+?)(?P<fields>(\.[A-Za-z0-9_]+(\[\d+\])?)+)$")


def layout_paths(layout: dict) -> list[str]:
    """Every message path a Foxglove layout's panels read (plot series, state transitions,
    raw messages)."""
    out = []
    for config in layout.get("configById", {}).values():
        for p in config.get("paths", []):
            out.append(p["value"])
        if "topicPath" in config:
            out.append(config["topicPath"])
    return out


def split_path(path: str) -> tuple[str, list[tuple[str, int | None]]]:
    """'/left/ground_wrench.wrench.force.z' -> ('/left/ground_wrench', [('wrench', None),
    ('force', None), ('z', None)]); a bare topic has no fields."""
    m = _PATH.match(path)
    if m is None:
        if re.match(r"^/[A-Za-z0-9_/]+$", path):
            return path, []
        raise ValueError(f"{path!r}: not a message path /topic.field[.field|[i]]")
    fields = []
    for part in m.group("fields").strip(".").split("."):
        name, _, idx = part.partition("[")
        fields.append((name, int(idx.rstrip("]")) if idx else None))
    return m.group("topic"), fields


def load_layout(path: Path = LAYOUT) -> dict:
    return json.loads(Path(path).read_text())
