"""The Foxglove bridge as a lab uses it: a client speaking the Foxglove WebSocket protocol
connects, sees the graph's topics advertised with their ROS 2 schemas, subscribes, and decodes
the CDR messages it receives (rclpy.serialization)."""

import asyncio
import importlib
import json
import re
import struct
import time
from pathlib import Path

import pytest
import websockets
from rclpy.serialization import deserialize_message
from rosutil import NodeProcess, Probe, wait_until

from slipsole_bags.types import TypeRegistry
from slipsole_common.rosnode import latched, s_to_stamp
from slipsole_msgs.msg import ValveCommand

pytestmark = pytest.mark.system
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
GRAPH_MD = Path(__file__).resolve().parents[2] / "docs" / "graph.md"
WANTED = ("/left/imu", "/left/valve_state", "/left/ground_wrench", "/left/valve_command")


def documented_command() -> list[str]:
    """The bridge's command line as docs/graph.md and the README show it (the same line)."""
    found = {}
    for doc in (GRAPH_MD, GRAPH_MD.parents[1] / "README.md"):
        for line in doc.read_text().splitlines():
            if line.startswith("scripts/ros2run slipsole_tools foxglove_bridge"):
                found[doc.name] = line.split()
    assert set(found) == {"graph.md", "README.md"}, found
    assert found["graph.md"] == found["README.md"]
    return found["graph.md"]


def message_class(typename):
    pkg, kind, name = typename.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


async def watch(url, wanted, enough, timeout):
    """Connect, subscribe to ``wanted`` once advertised, collect decoded messages until
    ``enough(received)`` or ``timeout`` s. Returns (channels by topic, received by topic)."""
    channels, subs, received = {}, {}, {}
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS, proxy=None, max_size=None) as ws:
        info = json.loads(await ws.recv())
        assert info["op"] == "serverInfo"
        deadline = time.monotonic() + timeout
        while not enough(received):
            left = deadline - time.monotonic()
            if left <= 0:
                break
            try:
                frame = await asyncio.wait_for(ws.recv(), left)
            except TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] != "advertise":
                    continue
                new = []
                for ch in msg["channels"]:
                    channels[ch["topic"]] = ch
                    if ch["topic"] in wanted and ch["topic"] not in subs.values():
                        sid = len(subs) + 1
                        subs[sid] = ch["topic"]
                        new.append({"id": sid, "channelId": ch["id"]})
                if new:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            opcode, sid, log_time = struct.unpack_from("<BIQ", frame)
            if opcode != 1:  # 1 = message data
                continue
            topic = subs[sid]
            cls = message_class(channels[topic]["schemaName"])
            received.setdefault(topic, []).append((log_time, deserialize_message(frame[13:], cls)))
    return channels, received


def test_a_foxglove_client_subscribes_and_decodes_the_graph(ros_domain, tmp_path):
    plant = NodeProcess(
        "slipsole_sim",
        "sole_plant",
        log_dir=tmp_path,
        ros_args=[
            "-r",
            "__ns:=/left",
            "-p",
            "scenario:=demo_heel_slip.yaml",
            "-p",
            "loop:=true",
            "-p",
            "lockstep:=false",
            "-p",
            "scenario_valves:=false",
        ],
    )
    # the documented command, with a free port (a later -p overrides the documented one)
    _ros2run, pkg, exe, *args = documented_command()
    bridge = NodeProcess(pkg, exe, args=[*args, "-p", "port:=0"], log_dir=tmp_path)
    with Probe("commander", namespace="/left") as probe, plant, bridge:
        # a latched valve command, as the controller sends it: the bridge subscribes to it
        # with transient local, so a client that comes later still sees it
        pub = probe.node.create_publisher(ValveCommand, "valve_command", latched(10))
        cmd = ValveCommand(sequence=7, bladder_mask=0b1111, open=False, reason="test")
        s_to_stamp(0.5, cmd.header.stamp)
        pub.publish(cmd)
        url = []

        def port_known():
            m = re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.log())
            if m:
                url.append(f"ws://127.0.0.1:{m.group(1)}")
            return bool(url)

        wait_until(port_known, 30.0, what="the bridge's port in its log")
        wait_until(
            lambda: (
                "advertised /left/imu" in bridge.log()
                and "advertised /left/valve_command" in bridge.log()
            ),
            30.0,
            what="the bridge advertising the graph's topics",
        )

        def enough(got):
            return all(len(got.get(t, [])) >= (1 if t.endswith("command") else 30) for t in WANTED)

        channels, got = asyncio.run(watch(url[0], WANTED, enough, 30.0))
        assert bridge.alive() and plant.alive(), bridge.log() + plant.log()

    registry = TypeRegistry()
    for topic, typ in (
        ("/left/imu", "sensor_msgs/msg/Imu"),
        ("/left/valve_state", "slipsole_msgs/msg/ValveState"),
        ("/left/valve_command", "slipsole_msgs/msg/ValveCommand"),
        ("/left/truth", "slipsole_msgs/msg/PlantTruth"),
    ):
        ch = channels[topic]
        assert (ch["schemaName"], ch["encoding"], ch["schemaEncoding"]) == (typ, "cdr", "ros2msg")
        assert ch["schema"] == registry.msgdef(typ)[0]
    assert enough(got), {t: len(v) for t, v in got.items()}
    # decoded messages are the plant's: frames, physics, stamps moving forward
    imu = [m for _, m in got["/left/imu"]]
    assert {m.header.frame_id for m in imu} == {"sole_imu_link"}
    assert all(abs(m.linear_acceleration.z) < 200.0 for m in imu)
    stamps = [t for t, _ in got["/left/imu"]]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    # log time = the header stamp; at most 100 per second of message time (max_rate)
    assert all(
        t == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        for t, m in got["/left/imu"]
    )
    assert min(b - a for a, b in zip(stamps, stamps[1:])) >= 10_000_000
    states = [m for _, m in got["/left/valve_state"]]
    assert all(len(m.pressure) == 4 and m.pressure[0] > 50_000.0 for m in states)
    assert all(m.wrench.force.z >= 0.0 for _, m in got["/left/ground_wrench"])
    (_, c), *_ = got["/left/valve_command"]
    assert (c.sequence, c.bladder_mask, c.open, c.reason) == (7, 15, False, "test")
