"""impulse_monitor node as a process: one report per actuation, computed like the core.

A Probe publishes a synthetic wrench trace (stance at W, a free-fall dip after the
actuation, an impact pulse; the eq. 4.3 trace of tests/slipsole_detector/test_impulse.py at 1 kHz)
with NaN, out-of-order and wrong-frame samples mixed in, a slip-velocity trace
and a valve command. The expected report is computed in the test with the same
core (FrictionImpulseMonitor fed the same samples) and the batch functions.
The node runs with sensor_qos 'reliable' (the Probe publishes reliably with a
deep history) so that no sample is lost and the expectation is exact.
"""

import json
import math

import numpy as np
import pytest
import yaml
from rosutil import NodeProcess, Probe

rclpy = pytest.importorskip("rclpy")
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from slipsole_detector import impulse as imp  # noqa: E402
from slipsole_msgs.msg import (  # noqa: E402
    FrictionImpulseReport,
    RunSummary,
    SlipState,  # noqa: E402
    ValveCommand,
)

LATCHED = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
SUMMARY_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
DEEP = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
SLIP_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)

G = 9.80665
W, D, A, R = 400.0, 400.0, 1200.0, 80.0  # N
T0_NS = 10_000_000_000  # trace starts at 10 s
T_ACT_NS = T0_NS + 200_000_000  # actuation at 10.2 s
T1, T2, T3, TR = 10.21, 10.31, 10.36, 0.05  # s
MASS, MU = 40.0, 0.25
DELAY = 0.6  # s, report_delay
PARAMS = dict(
    mass=MASS,
    mu=MU,
    baseline="weight",
    report_delay=DELAY,
    sensor_qos="reliable",
    report_timeout=20.0,
)


def to_time(ns):
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_s(ns):
    """Seconds exactly as the node converts a stamp (sec + nanosec * 1e-9)."""
    t = to_time(ns)
    return t.sec + t.nanosec * 1e-9


def normal_force(t):
    if T1 <= t < T2:
        return W - D * math.sin(math.pi * (t - T1) / (T2 - T1))
    if T2 <= t < T3:
        return W + A * math.sin(math.pi * (t - T2) / (T3 - T2))
    if T3 <= t < T3 + TR:
        return W - R * math.sin(math.pi * (t - T3) / TR)
    return W


def velocity(t):
    if t < 10.15:
        return 0.0
    if t < 10.17:
        return (t - 10.15) / 0.02
    if t < T1:
        return 1.0
    return max(0.0, 1.0 - MU * G * (t - T1))


def wrench_samples():
    """(stamp ns, frame, F_N, F_h) at 1 kHz from 10.0 to 10.9 s, with bad samples mixed in."""
    out = []
    for k in range(901):
        ns = T0_NS + k * 1_000_000
        fn = normal_force(stamp_s(ns))
        out.append((ns, "sole_link", fn, MU * fn))
        if k in (50, 300, 600):
            out.append((ns + 500_000, "sole_link", math.nan, 1.0))  # NaN: skipped
        if k == 400:
            out.append((ns - 500_000, "sole_link", W, 1.0))  # out of order
        if k == 450:
            out.append((ns + 500_000, "world", 1e6, 1.0))  # wrong frame
    return out


def velocity_samples():
    out = [
        (T0_NS + k * 20_000_000, velocity(stamp_s(T0_NS + k * 20_000_000))) for k in range(46)
    ]  # 10.0 .. 10.9 s
    out.insert(20, (out[19][0] + 1_000_000, math.nan))  # NaN: skipped
    return out


def wrench_msg(ns, frame, fn, fh, fx=None):
    msg = WrenchStamped()
    msg.header.stamp = to_time(ns)
    msg.header.frame_id = frame
    msg.wrench.force.z = fn
    msg.wrench.force.x = fh if fx is None else fx
    return msg


def expected_report(wrench, vel):
    mon = imp.FrictionImpulseMonitor(MASS, MU, baseline="weight", horizon=DELAY)
    for ns, frame, fn, fh in wrench:
        if frame == "sole_link":
            mon.add_wrench(stamp_s(ns), fn, fh)
    for ns, v in vel:
        mon.add_velocity(stamp_s(ns), v)
    mon.mark_actuation(stamp_s(T_ACT_NS))
    return mon, mon.report()


def start(tmp_path, name, **params):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"impulse_monitor": {"ros__parameters": params}}))
    return NodeProcess(
        "slipsole_detector",
        "impulse_monitor",
        log_dir=tmp_path,
        name=name,
        ros_args=["--params-file", str(path)],
    ).start()


def wait_matched(probe, *pubs):
    probe.wait(
        lambda: all(p.get_subscription_count() >= 1 for p in pubs),
        20.0,
        "impulse_monitor subscriptions matched",
    )


def send_command(pub, seq, open_=True, ns=T_ACT_NS):
    cmd = ValveCommand()
    cmd.header.stamp = to_time(ns)
    cmd.sequence = seq
    cmd.bladder_mask = 15
    cmd.open = open_
    cmd.reason = "test"
    pub.publish(cmd)


def test_report_matches_core_and_bad_samples_are_counted(ros_domain, tmp_path):
    proc = start(tmp_path, "impulse_monitor", **PARAMS)
    wrench, vel = wrench_samples(), velocity_samples()
    mon, exp = expected_report(wrench, vel)
    with Probe("impulse_probe") as probe:
        n = probe.node
        w_pub = n.create_publisher(WrenchStamped, "ground_wrench", DEEP)
        s_pub = n.create_publisher(SlipState, "slip_state", SLIP_QOS)
        c_pub = n.create_publisher(ValveCommand, "valve_command", LATCHED)
        reports = probe.collect(FrictionImpulseReport, "friction_impulse", LATCHED)
        summaries = probe.collect(RunSummary, "run_summary", SUMMARY_QOS)
        diags = probe.collect(DiagnosticArray, "/diagnostics", 10)
        wait_matched(probe, w_pub, s_pub, c_pub)

        send_command(c_pub, 1)
        send_command(c_pub, 1)  # re-delivered: ignored
        send_command(c_pub, 2, open_=False, ns=T_ACT_NS + 100_000_000)  # close: not actuation
        for ns, v in vel:
            msg = SlipState()
            msg.header.stamp = to_time(ns)
            msg.header.frame_id = "sole_link"
            msg.slip_velocity = v
            s_pub.publish(msg)
        for sample in wrench:
            w_pub.publish(wrench_msg(*sample))
        probe.wait(lambda: len(reports) >= 1, 30.0, "friction_impulse report")
        rep = reports[0]

        # the same core on the same samples
        assert exp.impact_stamp is not None and exp.pulse_end_stamp is not None
        assert rep.actuation_stamp == to_time(T_ACT_NS)
        assert abs(rep.impact_stamp.sec + rep.impact_stamp.nanosec * 1e-9 - exp.impact_stamp) < 2e-9
        for name in (
            "impulse_loss",
            "impulse_gain",
            "net_momentum_change",
            "net_velocity_change",
            "cof_peak",
            "required_cof_peak",
            "stopping_time",
            "stopping_distance",
            "peak_slip_velocity",
            "slip_distance",
        ):
            assert getattr(rep, name) == pytest.approx(getattr(exp, name), rel=1e-12), name
        assert rep.dangerous == exp.dangerous
        # and the batch functions on the finite, in-order samples of the window
        t = np.array(
            [stamp_s(ns) for ns, f, fn, _ in wrench if f == "sole_link" and math.isfinite(fn)]
        )
        fnv = np.array([fn for ns, f, fn, _ in wrench if f == "sole_link" and math.isfinite(fn)])
        keep = np.concatenate(([True], np.diff(t) > 0))  # drop the out-of-order one
        t, fnv = t[keep], fnv[keep]
        inside = t < stamp_s(T_ACT_NS) + DELAY
        win = imp.impulse_windows(t[inside], fnv[inside], W, stamp_s(T_ACT_NS))
        bal = imp.net_momentum_change(t[inside], fnv[inside], MU, MASS, W, win, "weight")
        assert rep.net_momentum_change == pytest.approx(bal.net_momentum_change, rel=1e-9)
        # hand value (tests/slipsole_detector/test_impulse.py): mu * 40 kg / pi ... = 0.25 * 40 / pi N s
        assert rep.net_momentum_change == pytest.approx(0.25 * 40 / math.pi, rel=5e-3)
        assert "weight 400.0 N estimated" in rep.detail

        # bad samples: counted, not fatal
        assert proc.alive(), proc.log()
        assert mon.rejected["nan_wrench"] == 3 and mon.rejected["nan_velocity"] == 1

        # the commands are not ordered with the wrench stream: the re-delivered and the
        # closing one may reach the node after the report, and the summary is republished then
        def summary_counts_commands():
            if not summaries:
                return False
            s = json.loads(summaries[-1].json)
            node = s["node"]
            return (
                s["actuations"] == 1
                and node["duplicate_valve_command"] >= 1
                and node["close_commands"] >= 1
            )

        probe.wait(summary_counts_commands, 10.0, "run_summary counting every command")
        summary = json.loads(summaries[-1].json)
        assert summary["rejected"] == mon.rejected
        assert summary["nan_count"] == 4 and summary["out_of_order_count"] == 1
        assert summary["node"]["wrong_frame_wrench"] == 1
        assert summary["node"]["duplicate_valve_command"] == 1
        assert summary["node"]["close_commands"] == 1
        assert summary["reports"][0]["net_momentum_change"] == rep.net_momentum_change

        def monitor_statuses():
            return [st for arr in diags for st in arr.status if "impulse monitor" in st.name]

        probe.wait(
            lambda: any(
                {kv.key: kv.value for kv in st.values}.get("nan_count") == "4"
                for st in monitor_statuses()
            ),
            10.0,
            "diagnostics nan_count 4",
        )
        status = [
            st
            for st in monitor_statuses()
            if {kv.key: kv.value for kv in st.values}.get("nan_count") == "4"
        ][0]
        values = {kv.key: kv.value for kv in status.values}
        assert values["out_of_order_count"] == "1" and values["wrong_frame_wrench"] == "1"
        assert "nan_wrench=3" in status.message and "nan_velocity=1" in status.message
        # WARN while samples are being skipped (published on change, when a kind first appears)
        assert any(st.level == st.WARN and "nan_wrench" in st.message for st in monitor_statuses())

        # SIGINT: exit 0, final summary republished
        code = proc.stop()
        assert code == 0, proc.log()
        assert "Traceback" not in proc.log() and "RuntimeWarning" not in proc.log()
        probe.wait(
            lambda: json.loads(summaries[-1].json)["node"]["final"], 10.0, "final run_summary"
        )
        assert len(reports) == 1


def test_rig_sensors_force_plate_and_load_cell(ros_domain, tmp_path):
    proc = start(tmp_path, "impulse_monitor_rig", **PARAMS, use_rig_sensors=True)
    fh = 0.1 * W  # N, constant pull of the gantry
    wrench = [
        (T0_NS + k * 1_000_000, "sole_link", normal_force(stamp_s(T0_NS + k * 1_000_000)), fh)
        for k in range(901)
    ]
    mon, exp = expected_report(wrench, [])
    try:
        with Probe("impulse_rig_probe") as probe:
            n = probe.node
            plate = n.create_publisher(WrenchStamped, "force_plate", DEEP)
            cell = n.create_publisher(WrenchStamped, "load_cell", DEEP)
            ground = n.create_publisher(WrenchStamped, "ground_wrench", DEEP)
            c_pub = n.create_publisher(ValveCommand, "valve_command", LATCHED)
            reports = probe.collect(FrictionImpulseReport, "friction_impulse", LATCHED)
            wait_matched(probe, plate, cell, ground, c_pub)
            send_command(c_pub, 1)
            for ns, _, fn, _ in wrench:
                # the plate's own force.x equals the load cell's: pairing order cannot matter
                cell.publish(wrench_msg(ns, "load_cell_link", 0.0, 0.0, fx=fh))
                plate.publish(wrench_msg(ns, "force_plate_link", fn, 0.0, fx=fh))
                ground.publish(wrench_msg(ns, "sole_link", 5 * W, 0.0))  # ignored
            probe.wait(lambda: len(reports) >= 1, 30.0, "friction_impulse report")
            rep = reports[0]
            assert rep.net_momentum_change == pytest.approx(exp.net_momentum_change, rel=1e-12)
            assert rep.required_cof_peak == pytest.approx(exp.required_cof_peak, rel=1e-12)
            # RCOF = F_h / F_N with F_h from the load cell: largest where F_N is smallest >= 10 N
            assert rep.required_cof_peak > fh / W
            assert math.isnan(rep.stopping_time) and "velocity" in rep.detail
    finally:
        assert proc.stop() == 0, proc.log()


def test_node_imports_neither_sim_nor_truth():
    import ast

    from slipsole_detector.nodes import impulse_monitor

    with open(impulse_monitor.__file__, encoding="utf-8") as fh:
        source = fh.read()
    tree = ast.parse(source)
    names = [a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names]
    names += [node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    assert not [x for x in names if x.split(".")[0] == "slipsole_sim"]
    assert "PlantTruth" not in source and "'truth'" not in source
