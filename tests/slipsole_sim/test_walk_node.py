"""sole_plant walking on the wall clock (docs/graph.md, "Walking in real time"): the loop's
passes are successive gait steps on the floor schedule, stamps come from the system clock and
only move forward, on the 1 ms grid across passes, no /clock; the lag is counted."""

from __future__ import annotations

import json
import time

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosutil import NodeProcess, Probe

pytestmark = pytest.mark.system
SUMMARY = "sole_plant/run_summary"
WALK = [
    "scenario:=walk.yaml",
    "loop:=true",
    "clock:=wall",
    "lockstep:=false",
    "scenario_valves:=false",
    "walk_floors:=[dry,contaminated]",
    "truth_rate:=100.0",
    f"wait_for_subscribers:=[imu,{SUMMARY}]",
]


def plant(tmp_path, params, name="sole_plant"):
    args = [a for p in params for a in ("-p", p)]
    return NodeProcess("slipsole_sim", "sole_plant", ros_args=args, log_dir=tmp_path, name=name)


def test_walk_on_the_wall_clock(ros_domain, tmp_path):
    from sensor_msgs.msg import Imu

    from slipsole_msgs.msg import RunSummary

    with Probe() as probe:
        got = []
        probe.node.create_subscription(
            Imu,
            "imu",
            lambda m: got.append(
                (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, time.time_ns())
            ),
            QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT),
        )
        box = probe.collect(
            RunSummary,
            SUMMARY,
            QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        )
        started = time.time_ns()
        node = plant(tmp_path, WALK).start()
        try:
            # three passes (~0.63 s each): two pass boundaries
            probe.wait(lambda: len(got) >= 2000, 60.0, f"2000 imu samples: {node.log()[-800:]}")
            assert probe.node.count_publishers("/clock") == 0
        finally:
            node.proc.send_signal(2)
        probe.wait(lambda: box, 20.0, "the run summary")
        probe.wait(lambda: not node.alive(), 20.0, "the plant's exit")
        assert node.stop() == 0, node.log()
    s = json.loads(box[-1].json)
    stamps = [a for a, _ in got]
    # the system clock: the first sample is stamped after the node started and before it
    # arrived; every sample arrives after its stamp
    assert started <= stamps[0] <= got[0][1]
    assert all(recv >= stamp for stamp, recv in got)
    # one clock tick apart, across the passes too (lost best-effort samples leave whole ticks)
    steps = [(b - a) / 1e6 for a, b in zip(stamps, stamps[1:])]
    assert all(d >= 0.999 and abs(d - round(d)) < 1e-3 for d in steps), min(steps)
    assert s["published"]["imu"] >= sum(round(d) for d in steps) + 1  # the ticks in between
    assert s["clock"] == "wall" and s["loops_completed"] >= 2
    passes = s["passes"]
    assert [p["gait_step"] for p in passes] == list(range(len(passes)))
    assert [p["floor"] for p in passes] == [
        ("dry", "contaminated")[i % 2] for i in range(len(passes))
    ]
    for a, b in zip(passes, passes[1:]):
        assert abs(b["t0"] - (a["t1"] + 0.001)) < 1e-6  # stamps go on, 1 ms after the last
    assert abs(passes[0]["t0"] - stamps[0] * 1e-9) < 1e-6
    # every tick counted against the wall clock; the lag figures are consistent
    lag = s["lag"]
    assert lag["ticks"] == s["published"]["imu"] and 0 <= lag["lagging"] <= lag["ticks"]
    assert lag["max_s"] >= lag["now_s"] and lag["limit_s"] == 0.005
    assert lag["max_s"] <= max(recv - stamp for stamp, recv in got) * 1e-9 + 1.0


def test_wall_clock_refuses_what_a_real_sole_cannot_do(ros_domain, tmp_path):
    bad = {
        "lockstep": plant(tmp_path, ["clock:=wall", "autostart:=true"], "lockstep"),
        "real_time_factor": plant(
            tmp_path,
            ["clock:=wall", "lockstep:=false", "real_time_factor:=2.0", "autostart:=true"],
            "rtf",
        ),
        "walk_floors": plant(
            tmp_path,
            ["walk_floors:=[dry]", "scenario:=thesis_slip_1mps.yaml", "autostart:=true"],
            "floors",
        ),
    }
    for node in bad.values():
        node.start()
    for name, node in bad.items():
        node.proc.wait(60.0)
        assert node.stop() == 2, node.log()
        assert name in node.log()
