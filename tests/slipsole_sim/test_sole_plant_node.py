"""The sole_plant node (slipsole_sim.nodes.sole_plant) against docs/graph.md.

The node's ROS-free cores have their own tests (test_firmware.py, test_run.py,
test_lockstep.py). Here the installed executable runs as its own process in a fresh ROS
domain, watched by a Probe. Runs are short open-loop scenarios (or a probe standing in for
the controller). Where several tests can read one run, a module-scoped fixture runs the node
once for them (the open-loop run; the invalid configurations, started all at once).
"""

from __future__ import annotations

import json
import math
import signal
import time
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosutil import NodeProcess, Probe
from simutil import SHARE, SOLE_YAML, standing, write

from slipsole_sim.plant import Plant
from slipsole_sim.run import scenario_pitch
from slipsole_sim.scenarios import load_scenario
from slipsole_sim.sensors import sample_all, sensor_suite_from_dict

SUMMARY = "sole_plant/run_summary"
OPEN_LOOP_DURATION = 0.3  # s


# ---------------------------------------------------------------------------- helpers
def best_effort(depth=5000):
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)


def reliable(depth=1000):
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def latched(depth=10):
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def waits(*topics) -> str:
    """Start once these topics (and the run summary) have a subscriber: nothing is missed."""
    return f"wait_for_subscribers:=[{','.join([*topics, SUMMARY])}]"


def plant_node(tmp_path, params=(), params_files=(), name="sole_plant"):
    ros_args = []
    for f in params_files:
        ros_args += ["--params-file", str(f)]
    for p in params:
        ros_args += ["-p", p]
    return NodeProcess("slipsole_sim", "sole_plant", ros_args=ros_args, log_dir=tmp_path, name=name)


def summary_box(probe):
    from slipsole_msgs.msg import RunSummary

    return probe.collect(RunSummary, SUMMARY, latched(1))


def finish(probe, node, box, timeout=20.0) -> dict:
    """Wait for the run summary and the node's exit (exit_when_done); return the summary."""
    probe.wait(lambda: box or not node.alive(), timeout, "run summary")
    # the node waits for the summary's acknowledgement before it exits, but on a loaded machine
    # the probe may still be working through the samples queued before it
    probe.wait(lambda: box, timeout, f"run summary (log: {node.log()[-2000:]})")
    probe.wait(lambda: not node.alive(), 10.0, "node exit")
    assert node.stop() == 0, node.log()
    return json.loads(box[-1].json)


def command(seq, stamp, mask=0b1111, open_=True, reason="test"):
    from slipsole_msgs.msg import ValveCommand

    m = ValveCommand()
    ns = int(round(stamp * 1e9))
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    m.sequence = seq
    m.bladder_mask = mask
    m.open = open_
    m.reason = reason
    return m


# ---------------------------------------------------------------------------- ROS-free part


# ---------------------------------------------------------------------------- the node
@pytest.fixture(scope="module")
def open_loop(module_ros_domain, tmp_path_factory):
    """One open-loop run read by two tests: a standing scenario (the scripted fire at 0.1 s,
    the rig sensors on) started with --params-file config/sole.yaml and an override file,
    the scenario overriding one of the overridden values again."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Imu

    from slipsole_msgs.msg import PlantTruth, ValveState, WallStrain

    tmp_path = tmp_path_factory.mktemp("open_loop")
    override = write(
        tmp_path,
        "override.yaml",
        yaml.safe_dump(
            {
                "/**": {
                    "ros__parameters": {
                        "sole": {"masses": {"m2": 0.6}, "ground_friction": {"mu_k": 0.2}}
                    }
                }
            }
        ),
    )
    scen = standing(
        tmp_path,
        duration=OPEN_LOOP_DURATION,
        t_fire=0.1,
        extra="  sensors: {force_plate: {enabled: true}, "
        "load_cell: {enabled: true}}\n"
        "  sole: {ground_friction: {mu_k: 0.22}}\n",
    )
    topics = {
        "imu": (Imu, "sole_imu_link"),
        "wall_strain": (WallStrain, "sole_link"),
        "ground_wrench": (WrenchStamped, "sole_link"),
        "force_plate": (WrenchStamped, "force_plate_link"),
        "load_cell": (WrenchStamped, "load_cell_link"),
        "truth": (PlantTruth, "world"),
    }
    for i in range(4):
        topics[f"bladder_{i}/pressure"] = (FluidPressure, f"bladder_{i}")
    with Probe() as probe:
        boxes = {
            t: probe.collect(typ, t, reliable() if t == "truth" else best_effort())
            for t, (typ, _) in topics.items()
        }
        clock = probe.collect(Clock, "/clock", best_effort())
        valve = probe.collect(ValveState, "valve_state", reliable())
        diag = probe.collect(DiagnosticArray, "/diagnostics", reliable(100))
        box = summary_box(probe)
        node = plant_node(
            tmp_path,
            [
                f"scenario:={scen}",
                "exit_when_done:=true",
                "real_time_factor:=0.5",
                waits(*topics, "valve_state", "/clock", "/diagnostics"),
            ],
            [SOLE_YAML, override],
        ).start()
        s = finish(probe, node, box)
        try:  # samples still queued in the probe; a lost one fails the open-loop test itself
            probe.wait(lambda: all(len(b) >= 300 for b in boxes.values()), 20.0, "all samples")
        except TimeoutError:
            pass
    return SimpleNamespace(
        summary=s, topics=topics, boxes=boxes, clock=clock, valve=valve, diag=diag
    )


@pytest.mark.system
def test_params_file_and_precedence(open_loop):
    """--params-file config/sole.yaml loads; node params, then scenario overrides apply."""
    s = open_loop.summary
    sole = s["sole"]
    assert sole["masses"]["m2"] == 0.6  # node parameter (second params file)
    assert sole["masses"]["m1"] == 70.0  # config/sole.yaml
    assert sole["ground_friction"]["mu_k"] == 0.22  # the scenario's own sole: wins
    assert s["completed"] and s["sim_time_s"] == pytest.approx(OPEN_LOOP_DURATION, abs=1e-9)


@pytest.fixture(scope="module")
def failed_starts(module_ros_domain, tmp_path_factory):
    """The invalid configurations of the next tests, each its own node process, all started
    at once (each exits at start-up): {key: NodeProcess}."""
    tmp_path = tmp_path_factory.mktemp("failed_starts")
    nodes = {}
    for value, _ in BAD_SOLE:
        nodes[("sole", value)] = plant_node(
            tmp_path,
            [f"sole.masses.m1:={value}", "autostart:=true"],
            [SOLE_YAML],
            name=f"bad_sole_{len(nodes)}",
        )
    for text, field in BAD_SCENARIOS:
        scen = write(tmp_path, f"bad_{len(nodes)}.yaml", text)
        nodes[("scenario", field)] = plant_node(
            tmp_path, [f"scenario:={scen}", "autostart:=true"], name=f"bad_scenario_{len(nodes)}"
        )
    nodes["unknown"] = plant_node(
        tmp_path, ["scenario:=no_such_scenario", "autostart:=true"], name="unknown_scenario"
    )
    for node in nodes.values():
        node.start()
    yield nodes
    for node in nodes.values():
        node.stop()


def exited(node, timeout=60.0) -> int:
    """The exit code of a node that ends by itself (several start at once: a long timeout)."""
    node.proc.wait(timeout)
    return node.stop()


BAD_SOLE = [("-70.0", "sole.masses.m1"), ("70", "sole.masses.m1")]
BAD_SCENARIOS = [
    (
        "scenario:\n  type: standing_actuation\n  sole: {masses: {m1: -70.0}}\n",
        "scenario.sole.masses.m1",
    ),
    (
        "scenario:\n  type: combined_slip\n  combined_slip: {push_forse: 1.0}\n",
        "scenario.combined_slip.push_forse",
    ),
    ("scenario:\n  type: standing_actuation\n  duration: -1\n", "scenario.duration"),
    ("scenario: [1, 2\n", "malformed YAML"),
]


@pytest.mark.system
@pytest.mark.parametrize("value,expect", BAD_SOLE)
def test_bad_sole_parameter_exits_nonzero(failed_starts, value, expect):
    node = failed_starts[("sole", value)]
    assert exited(node) == 2
    log = node.log()
    assert expect in log and "Traceback" not in log


@pytest.mark.system
@pytest.mark.parametrize("text,field", BAD_SCENARIOS)
def test_malformed_scenario_exits_nonzero_naming_the_field(failed_starts, text, field):
    node = failed_starts[("scenario", field)]
    assert exited(node) == 2
    log = node.log()
    assert field in log and "Traceback" not in log, log


@pytest.mark.system
def test_unknown_scenario_name_exits_nonzero(failed_starts):
    node = failed_starts["unknown"]
    assert exited(node) == 2
    assert "no_such_scenario" in node.log()


@pytest.mark.system
def test_open_loop_topics_types_frames_rates(open_loop):
    from slipsole_msgs.msg import ValveState

    s, topics, boxes = open_loop.summary, open_loop.topics, open_loop.boxes
    clock, valve, diag = open_loop.clock, open_loop.valve, open_loop.diag
    expect = np.arange(300) * 1_000_000  # ns: 0 .. 0.299 s every 1 ms
    for t, (typ, frame) in topics.items():
        msgs = boxes[t]
        assert all(isinstance(m, typ) for m in msgs)
        assert {m.header.frame_id for m in msgs} == {frame}, t
        np.testing.assert_array_equal([stamp_ns(m.header.stamp) for m in msgs], expect, err_msg=t)
        assert s["published"][t] == 300
    np.testing.assert_array_equal([stamp_ns(m.clock) for m in clock], expect)
    # REP 145: specific force +g on z at rest, covariances from the noise std
    imu = boxes["imu"]
    assert np.mean([m.linear_acceleration.z for m in imu[:50]]) == pytest.approx(9.80665, abs=0.05)
    assert imu[0].linear_acceleration_covariance[0] == pytest.approx(0.0438**2, rel=0.05)
    assert imu[0].orientation_covariance[4] > 0.0
    # wrench: ground reaction on the sole, normal force on z, about the weight
    assert np.mean([m.wrench.force.z for m in boxes["ground_wrench"][:50]]) == pytest.approx(
        70.5 * 9.80665, rel=0.02
    )
    assert boxes["bladder_0/pressure"][0].fluid_pressure > 101325.0 + 20e3  # loaded bladder
    # valve_state: 100 Hz plus changes; the scripted fire at 0.1 s shows
    vs_t = [stamp_s(m.header.stamp) for m in valve]
    assert len(valve) >= 30 and vs_t == sorted(vs_t)
    before = [m for m in valve if stamp_s(m.header.stamp) < 0.099]
    after = [m for m in valve if stamp_s(m.header.stamp) > 0.12]
    assert before and all(m.state == ValveState.IDLE and not any(m.valve_open) for m in before)
    assert after and all(m.state == ValveState.FIRED and all(m.valve_open) for m in after)
    assert after[-1].open_fraction.tolist() == [1.0] * 4
    assert any("by the scenario" in m.detail for m in valve)
    assert any(st.name.endswith("sole_plant: firmware") for a in diag for st in a.status)
    assert s["scenario"] == "standing_probe" and s["completed"]


@pytest.mark.system
def test_imu_equals_batch_sample_all(ros_domain, tmp_path):
    """The node's IMU stream equals sensors.sample_all on a batch run of the same scenario."""
    from sensor_msgs.msg import Imu

    doc = yaml.safe_load((SHARE / "scenarios" / "gait_contaminated.yaml").read_text())
    doc["scenario"]["duration"] = 0.25
    doc["scenario"]["seed"] = 7
    scen = write(tmp_path, "gait.yaml", yaml.safe_dump(doc))
    with Probe() as probe:
        imu = probe.collect(Imu, "imu", best_effort())
        box = summary_box(probe)
        node = plant_node(
            tmp_path,
            [f"scenario:={scen}", "exit_when_done:=true", "real_time_factor:=1.0", waits("imu")],
        ).start()
        finish(probe, node, box)
    sc = load_scenario(scen)
    ref = sample_all(
        Plant(sc.setup).run(),
        sensor_suite_from_dict(sc.sensors),
        sc.setup.params,
        seed=sc.seed,
        pitch=scenario_pitch(sc.setup),  # the foot motion detector_eval samples too
    )
    acc, gyr, ori = ref["imu_accel"], ref["imu_gyro"], ref["imu_orientation"]
    assert len(imu) == len(acc.stamps) == 250
    np.testing.assert_array_equal(
        [stamp_ns(m.header.stamp) for m in imu], np.round(acc.stamps * 1e9).astype(np.int64)
    )
    got_a = np.array(
        [[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for m in imu]
    )
    got_w = np.array(
        [[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in imu]
    )
    got_p = np.array([2.0 * math.atan2(m.orientation.y, m.orientation.w) for m in imu])
    np.testing.assert_array_equal(got_a, acc.values)
    np.testing.assert_array_equal(got_w, gyr.values)
    np.testing.assert_allclose(got_p, ori.values[:, 0], rtol=0, atol=1e-12)
    assert np.ptp(got_w[:, 1]) > 0.1  # the gait pitches the foot: a live gyro


@pytest.mark.system
def test_valve_command_opens_valves(ros_domain, tmp_path):
    from slipsole_msgs.msg import PlantTruth, ValveCommand, ValveState

    scen = standing(tmp_path, duration=0.8, t_fire=10.0)  # no scripted fire in the run
    with Probe() as probe:
        # published before the node starts: transient local history reaches it within ~0.1 s
        # wall of the start, far ahead of 0.3 s sim at real_time_factor 0.5
        pub = probe.node.create_publisher(ValveCommand, "valve_command", latched(10))
        pub.publish(command(1, 0.3, reason="probe"))
        truth = probe.collect(PlantTruth, "truth", reliable())
        valve = probe.collect(ValveState, "valve_state", reliable())
        box = summary_box(probe)
        node = plant_node(
            tmp_path,
            [
                f"scenario:={scen}",
                "exit_when_done:=true",
                "real_time_factor:=0.5",
                "scenario_valves:=false",
                waits("truth", "valve_state"),
                "wait_for_publishers:=[valve_command]",
            ],
        ).start()
        s = finish(probe, node, box)
    vc = s["valve_commands"]
    assert vc["received"] == 1 and vc["applied"] == 1 and vc["refused"] == 0
    assert vc["applied_detail"][0]["applied_at"] == pytest.approx(0.302, abs=1e-9)
    assert s["deadline_misses"]["count"] == 0
    fired = [m for m in valve if m.last_sequence == 1]
    assert fired and all(m.state == ValveState.FIRED and all(m.valve_open) for m in fired)
    assert all(stamp_s(m.header.stamp) >= 0.302 - 1e-9 for m in fired)
    assert any("seq 1 applied" in m.detail for m in valve)
    assert (
        max(m.open_fraction[0] for m in valve if stamp_s(m.header.stamp) < 0.3059) == 0.0
    )  # 4 ms solenoid dead time
    # truth: the bladders empty and the gap collapses onto the inner contact
    gap = {round(stamp_s(m.header.stamp), 3): m.gap for m in truth}
    assert gap[0.0] > 0.025 and min(gap.values()) < 0.005
    assert truth[-1].pressure[0] == pytest.approx(101325.0, abs=1000.0)


@pytest.mark.system
def test_refused_commands_are_reported(ros_domain, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray

    from slipsole_msgs.msg import ValveCommand, ValveState

    scen = standing(tmp_path, duration=0.85, t_fire=10.0)
    with Probe() as probe:
        pub = probe.node.create_publisher(ValveCommand, "valve_command", latched(10))
        pub.publish(command(1, 0.3))
        pub.publish(command(1, 0.31))  # repeated sequence
        pub.publish(command(2, 0.8))  # re-fire: the bladders are empty by then
        valve = probe.collect(ValveState, "valve_state", reliable())
        diag = probe.collect(DiagnosticArray, "/diagnostics", reliable(100))
        box = summary_box(probe)
        node = plant_node(
            tmp_path,
            [
                f"scenario:={scen}",
                "exit_when_done:=true",
                "real_time_factor:=0.5",
                "scenario_valves:=false",
                waits("valve_state", "/diagnostics"),
                "wait_for_publishers:=[valve_command]",
            ],
        ).start()
        s = finish(probe, node, box)
    details = [m.detail for m in valve]
    assert any("out_of_sequence" in d for d in details), details
    assert any("refire_empty" in d and "empty" in d for d in details), details
    empty = [m for m in valve if stamp_s(m.header.stamp) > 0.77]
    assert empty and all(all(m.bladder_empty) for m in empty)
    assert all(m.last_sequence == 1 for m in empty)
    fw = [st for a in diag for st in a.status if st.name.endswith("firmware")]
    values = {kv.key: kv.value for kv in fw[-1].values}
    assert values["refused_out_of_sequence"] == "1"  # totals
    assert values["refused_refire_empty"] == "1"
    warn = [st for st in fw if st.level == bytes([1])]  # WARN: reported on change
    assert any("refire_empty" in st.message for st in warn)
    assert any("out_of_sequence" in st.message for st in warn)
    vc = s["valve_commands"]
    assert vc["refusals"]["out_of_sequence"] == 1 and vc["refusals"]["refire_empty"] == 1
    assert vc["applied"] == 1 and vc["refused"] == 2 and s["deadline_misses"]["count"] == 0
    log = node.log()
    assert "out_of_sequence" in log and "refire_empty" in log


@pytest.mark.system
def test_late_command_is_a_deadline_miss(ros_domain, tmp_path):
    from rosgraph_msgs.msg import Clock

    from slipsole_msgs.msg import ValveCommand

    scen = standing(tmp_path, duration=0.3, t_fire=10.0)
    with Probe() as probe:
        pub = probe.node.create_publisher(ValveCommand, "valve_command", latched(10))
        clock = probe.collect(Clock, "/clock", best_effort())
        box = summary_box(probe)
        node = plant_node(
            tmp_path,
            [
                f"scenario:={scen}",
                "exit_when_done:=true",
                "real_time_factor:=1.0",
                "scenario_valves:=false",
                waits("/clock"),
                "wait_for_publishers:=[valve_command]",
            ],
        ).start()
        probe.wait(lambda: clock and stamp_s(clock[-1].clock) > 0.1, 15.0, "clock > 0.1 s")
        pub.publish(command(1, 0.01))
        s = finish(probe, node, box)
    miss = s["deadline_misses"]
    assert miss["count"] == 1 and miss["detail"][0]["late_s"] > 0.08
    assert s["valve_commands"]["applied"] == 1
    assert "deadline miss" in node.log()


@pytest.mark.system
def test_lockstep_paces_on_slip_state_and_times_out(ros_domain, tmp_path):
    """The plant waits for slip_state; when it stops coming, it continues after the timeout."""
    from sensor_msgs.msg import Imu

    from slipsole_msgs.msg import SlipState

    scen = standing(tmp_path, duration=0.12, t_fire=10.0)
    stop_at = 0.05
    with Probe() as probe:
        echo = probe.node.create_publisher(SlipState, "slip_state", reliable(50))
        seen = []  # (imu stamp, newest echoed stamp when it arrived, wall time)
        sent = [-1.0]

        def on_imu(m):
            t = stamp_s(m.header.stamp)
            seen.append((t, sent[0], time.monotonic()))
            if t <= stop_at + 1e-9:
                out = SlipState()
                out.header.stamp = m.header.stamp
                echo.publish(out)
                sent[0] = t

        probe.node.create_subscription(Imu, "imu", on_imu, best_effort())
        box = summary_box(probe)
        node = plant_node(
            tmp_path,
            [
                f"scenario:={scen}",
                "exit_when_done:=true",
                "real_time_factor:=1.0",
                "lockstep_timeout:=0.5",
                waits("imu"),
                "wait_for_publishers:=[slip_state]",
            ],
        ).start()
        s = finish(probe, node, box)
    assert len(seen) == 120
    # while the probe answers, no sample is more than one period ahead of its answers
    for t, last, _ in seen:
        if t <= stop_at + 0.001 + 1e-9:
            assert t <= max(last, 0.0) + 0.001 + 1e-9 or (t == 0.0 and last < 0), (t, last)
    # the sample after the last allowed one waited for the timeout (0.5 s wall)
    i = next(k for k, (t, _, _) in enumerate(seen) if t > stop_at + 0.001 + 1e-9)
    assert seen[i][2] - seen[i - 1][2] >= 0.4
    ls = s["lockstep"]
    assert ls["timeouts"] == 1 and ls["timeout_detail"][0]["topic"] == "slip_state"
    assert ls["received"]["slip_state"] == 51
    assert "lockstep: no slip_state" in node.log()


@pytest.mark.system
def test_sigint_exits_cleanly(ros_domain, tmp_path):
    from rosgraph_msgs.msg import Clock

    with Probe() as probe:
        clock = probe.collect(Clock, "/clock", best_effort())
        box = summary_box(probe)
        node = plant_node(
            tmp_path, ["scenario:=thesis_slip_1mps", "real_time_factor:=1.0", waits("/clock")]
        ).start()
        probe.wait(lambda: len(clock) > 20, 15.0, "clock running")
        node.proc.send_signal(signal.SIGINT)
        node.proc.wait(10)
        probe.wait(lambda: box, 3.0, "summary")
        assert node.stop() == 0
    log = node.log()
    assert "Traceback" not in log and "KeyboardInterrupt" not in log
    s = json.loads(box[-1].json)
    assert s["interrupted"] and not s["completed"] and 0.0 < s["sim_time_s"] < 2.0


@pytest.mark.system
def test_lockstep_waits_for_an_announced_command(ros_domain, tmp_path):
    """valve_controller/state announcing a command (last_sequence) holds the plant until the
    command itself arrives, so it still applies on time."""
    from sensor_msgs.msg import Imu

    from slipsole_msgs.msg import ValveCommand, ValveState

    scen = standing(tmp_path, duration=0.06, t_fire=10.0)
    with Probe() as probe:
        state = probe.node.create_publisher(ValveState, "valve_controller/state", reliable(50))
        cmd = probe.node.create_publisher(ValveCommand, "valve_command", latched(10))
        seen = []

        def on_imu(m):
            t = stamp_s(m.header.stamp)
            seen.append(t)
            out = ValveState()
            out.header.stamp = m.header.stamp
            out.last_sequence = 1 if t >= 0.02 - 1e-9 else 0  # "sent" seq 1 at 0.02 s
            state.publish(out)

        probe.node.create_subscription(Imu, "imu", on_imu, best_effort())
        box = summary_box(probe)
        node = plant_node(
            tmp_path,
            [
                f"scenario:={scen}",
                "exit_when_done:=true",
                "real_time_factor:=0.0",
                "lockstep_timeout:=5.0",
                waits("imu"),
                "scenario_valves:=false",
                "wait_for_publishers:=[valve_controller/state,valve_command]",
            ],
        ).start()
        probe.wait(lambda: seen and seen[-1] >= 0.02 - 1e-9, 15.0, "plant at 0.02 s")
        probe.spin(0.3)  # the command is late on the wire: the plant must hold meanwhile
        assert max(seen) == pytest.approx(0.02, abs=1e-9)
        cmd.publish(command(1, 0.02))
        s = finish(probe, node, box)
    assert len(seen) == 60
    assert s["deadline_misses"]["count"] == 0
    assert s["valve_commands"]["applied_detail"][0]["applied_at"] == pytest.approx(0.022)
    assert s["lockstep"]["timeouts"] == 0
