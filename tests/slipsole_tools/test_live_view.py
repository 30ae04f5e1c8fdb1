"""The live view's core without a server client: the layout reads only the graph's topics and
fields that exist in their types; channels carry the ros2msg schema; throttling is counted."""

import re
from pathlib import Path

import numpy as np
import pytest

from slipsole_bags.types import TypeRegistry
from slipsole_tools import live_view
from slipsole_tools.live_view import LiveView, LiveViewConfig, layout_paths, split_path

GRAPH_MD = Path(__file__).resolve().parents[2] / "docs" / "graph.md"


def graph_topics() -> dict:
    """Relative topic name -> ROS type, from the topic table of docs/graph.md."""
    out = {}
    for line in GRAPH_MD.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 6 or not cells[0].startswith("`"):
            continue
        typ = cells[1].split()[0].rstrip(":")
        pkg, name = typ.split("/")
        for topic in re.findall(r"`([^`]+)`", cells[0]):
            names = [topic.replace("<i>", str(i)) for i in range(4)] if "<i>" in topic else [topic]
            for n in names:
                out[n.lstrip("/")] = f"{pkg}/msg/{name}"
    return out


def resolve(registry, typename, fields):
    """The type of a field path in ``typename`` (raises KeyError / IndexError if absent)."""
    for name, index in fields:
        assert registry.has(typename), typename
        defs = dict(registry.store.fielddefs[typename][1])
        kind, desc = defs[name]  # KeyError: no such field
        if kind.name == "ARRAY":
            (kind, desc), size = desc
            assert index is not None and 0 <= index < size, f"{name}[{index}] of {size}"
        elif kind.name == "SEQUENCE":
            (kind, desc), _ = desc
            assert index is not None
        else:
            assert index is None, f"{name} is not an array"
        typename = desc if kind.name == "NAME" else desc[0]
    return typename


def test_the_graph_table_is_read():
    topics = graph_topics()
    assert topics["imu"] == "sensor_msgs/msg/Imu"
    assert topics["bladder_3/pressure"] == "sensor_msgs/msg/FluidPressure"
    assert topics["valve_controller/state"] == "slipsole_msgs/msg/ValveState"


def test_every_layout_path_is_a_graph_topic_and_a_field_of_its_type():
    topics = graph_topics()
    layout = live_view.load_layout()
    paths = layout_paths(layout)
    registry = TypeRegistry()
    seen_feet = set()
    leaves = {}
    for path in paths:
        topic, fields = split_path(path)
        foot, _, rel = topic.strip("/").partition("/")
        assert foot in ("left", "right"), path
        seen_feet.add(foot)
        assert rel in topics, f"{path}: {rel} is not in the docs/graph.md topic table"
        leaves[path] = resolve(registry, topics[rel], fields)
    assert seen_feet == {"left", "right"}
    # what the issue asks for, per foot: sole speed, normal force, slip state, valve
    # commands, pressures
    for foot in ("left", "right"):
        assert leaves[f"/{foot}/slip_state.slip_velocity"] == "float64"
        assert leaves[f"/{foot}/ground_wrench.wrench.force.z"] == "float64"
        assert leaves[f"/{foot}/slip_state.slipping"] == "bool"
        assert leaves[f"/{foot}/valve_command.open"] == "bool"
        assert f"/{foot}/valve_command" in leaves
        for i in range(4):
            assert leaves[f"/{foot}/bladder_{i}/pressure.fluid_pressure"] == "float64"
    # every panel of the layout tree is configured, and every configured panel is shown
    shown = set()

    def walk(node):
        if isinstance(node, str):
            shown.add(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert shown == set(layout["configById"])


def test_split_path():
    assert split_path("/left/truth.m2_velocity[0]") == ("/left/truth", [("m2_velocity", 0)])
    assert split_path("/right/valve_command") == ("/right/valve_command", [])
    with pytest.raises(ValueError):
        split_path("left.imu")


def test_channel_schema_is_the_ros2msg_definition_and_throttling_is_counted():
    import foxglove

    ctx = foxglove.Context()  # no server: the channels only count
    view = LiveView(LiveViewConfig(max_rate=100.0), context=ctx)
    imu = view.advertise("/left/imu", "sensor_msgs/Imu")
    cmd = view.advertise("/left/valve_command", "slipsole_msgs/msg/ValveCommand")
    assert imu.channel.schema().encoding == "ros2msg"
    text = bytes(imu.channel.schema().data).decode()
    assert text == TypeRegistry().msgdef("sensor_msgs/msg/Imu")[0]
    assert "MSG: std_msgs/Header" in text
    assert imu.channel.message_encoding == "cdr"
    assert view.advertise("/x", "nope_msgs/msg/Nothing") is None and "/x" in view.skipped
    registry = TypeRegistry()
    cls = registry.message_class("sensor_msgs/msg/Imu")
    fwd = []
    for k in range(100):  # 1 kHz for 0.1 s: 10 pass at 100 Hz
        msg = registry.store.types["sensor_msgs/msg/Imu"]
        stamp = registry.store.types["builtin_interfaces/msg/Time"](sec=3, nanosec=k * 1_000_000)
        header = registry.store.types["std_msgs/msg/Header"](stamp=stamp, frame_id="imu")
        v3 = registry.store.types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.81)
        q = registry.store.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
        m = msg(header, q, np.zeros(9), v3, np.zeros(9), v3, np.zeros(9))
        assert cls is msg
        fwd.append(view.forward(imu, registry.encode("sensor_msgs/msg/Imu", m), 0))
    assert sum(fwd) == 10 and imu.throttled == 90 and imu.received == 100
    assert imu.last_ns == 3_000_000_000 + 90_000_000  # the header stamp is the log time
    # events are never throttled
    VC = registry.store.types["slipsole_msgs/msg/ValveCommand"]
    for k in range(5):
        stamp = registry.store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=k)
        header = registry.store.types["std_msgs/msg/Header"](stamp=stamp, frame_id="")
        data = registry.encode(VC.__msgtype__, VC(header, k + 1, 15, True, "slip"))
        assert view.forward(cmd, data, 0)
    assert view.counts()["/left/valve_command"] == {"received": 5, "forwarded": 5, "throttled": 0}


def test_topic_selection():
    view = LiveView(LiveViewConfig(topics=["imu", "/right/valve_command"], exclude="pressure"))
    assert view.wants("/left/imu", "/left")
    assert not view.wants("/right/imu", "/left")
    assert view.wants("/right/valve_command", "/")
    assert LiveView(LiveViewConfig(exclude="pressure")).wants("/left/imu")
    assert not LiveView(LiveViewConfig(exclude="pressure")).wants("/left/bladder_0/pressure")
