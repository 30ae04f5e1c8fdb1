"""slip_detector as its own process: slip states from IMU + strain, bad input refused."""

import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosutil import NodeProcess, Probe
from sensor_msgs.msg import Imu

from slipsole_common.rosnode import SENSOR_QOS, reliable, s_to_stamp
from slipsole_msgs.msg import SlipState, WallStrain

G = 9.80665
pytestmark = pytest.mark.system


def strain_for(load, c0=4.9, c1=2026.5):
    return 1.0 / (1.0 + (load - c0) / c1) - 1.0


def strain_msg(t, load=700.0):
    s = WallStrain()
    s.header.stamp = s_to_stamp(t)
    s.header.frame_id = "sole_link"
    e = strain_for(load)
    s.strain = [e, 0.0, e, 0.0, e, 0.0]
    s.gauge_names = [
        "wall0_axial",
        "wall0_shear",
        "wall1_axial",
        "wall1_shear",
        "wall2_axial",
        "wall2_shear",
    ]
    return s


def imu_msg(t, ax=0.0, frame="sole_imu_link", nan=False, az=G):
    m = Imu()
    m.header.stamp = s_to_stamp(t)
    m.header.frame_id = frame
    m.linear_acceleration.x = math.nan if nan else ax
    m.linear_acceleration.z = az
    m.orientation.w = 1.0
    m.orientation_covariance[0] = 1e-4
    return m


def send(probe, pubs, t, ax=0.0, load=700.0, frame="sole_imu_link", nan=False, az=G):
    imu_pub, strain_pub = pubs
    strain_pub.publish(strain_msg(t, load))
    imu_pub.publish(imu_msg(t, ax, frame, nan, az))


def test_detector_node_detects_a_slip_and_refuses_bad_samples(ros_domain, tmp_path):
    with (
        NodeProcess("slipsole_detector", "slip_detector", log_dir=tmp_path) as node,
        Probe() as probe,
    ):
        imu_pub = probe.node.create_publisher(Imu, "imu", SENSOR_QOS)
        strain_pub = probe.node.create_publisher(WallStrain, "wall_strain", SENSOR_QOS)
        states = probe.collect(SlipState, "slip_state", reliable(50))
        diags = probe.collect(DiagnosticArray, "/diagnostics")
        probe.wait(
            lambda: (
                imu_pub.get_subscription_count() > 0
                and strain_pub.get_subscription_count() > 0
                and probe.node.count_publishers("slip_state") > 0
            ),
            20.0,
            "discovery",
        )
        t = 0.0
        # stuck, loaded stance: keep streaming until the detector answers (best effort: the
        # first samples after matching may be dropped), then 100 more samples
        deadline = 200
        while not states and deadline:
            send(probe, (imu_pub, strain_pub), t)
            t += 1e-3
            probe.spin(0.002)
            deadline -= 1
        for _k in range(100):
            send(probe, (imu_pub, strain_pub), t)
            t += 1e-3
            probe.spin(0.001)
        probe.wait(
            lambda: states and states[-1].header.stamp.nanosec >= int((t - 0.0015) * 1e9) % 10**9,
            10.0,
            "stance states",
        )
        assert len(states) > 90
        assert all(s.in_stance and not s.slipping for s in states[5:])
        # bad samples: NaN, wrong frame, an old stamp: refused, no slip from them
        send(probe, (imu_pub, strain_pub), t, ax=5.0, nan=True)
        send(probe, (imu_pub, strain_pub), t + 1e-3, ax=5.0, frame="elsewhere")
        probe.spin(0.05)
        n_before = len(states)
        assert not any(s.slipping for s in states)
        t += 2e-3
        for _k in range(40):  # a real forward slide at 3 m/s^2
            send(probe, (imu_pub, strain_pub), t, ax=3.0)
            t += 1e-3
            probe.spin(0.001)
        probe.wait(lambda: any(s.slipping for s in states[n_before:]), 10.0, "slip detected")
        first = next(s for s in states[n_before:] if s.slipping)
        assert first.onset_stamp.sec + first.onset_stamp.nanosec * 1e-9 > 0.09
        probe.wait(
            lambda: any("refused" in st.message for d in diags for st in d.status),
            10.0,
            "diagnostics report the refusals",
        )
        assert node.alive()
        assert node.stop() == 0


def test_detector_node_reports_an_upside_down_imu_and_never_slips(ros_domain, tmp_path):
    """Bad input (issue 9): specific force at rest pointing down the IMU's z axis (mounted
    upside down) -> /diagnostics ERROR naming it, and a forward slide after it is not a slip."""
    with (
        NodeProcess("slipsole_detector", "slip_detector", log_dir=tmp_path) as node,
        Probe() as probe,
    ):
        imu_pub = probe.node.create_publisher(Imu, "imu", SENSOR_QOS)
        strain_pub = probe.node.create_publisher(WallStrain, "wall_strain", SENSOR_QOS)
        states = probe.collect(SlipState, "slip_state", reliable(50))
        diags = probe.collect(DiagnosticArray, "/diagnostics")
        probe.wait(
            lambda: (
                imu_pub.get_subscription_count() > 0
                and strain_pub.get_subscription_count() > 0
                and probe.node.count_publishers("slip_state") > 0
            ),
            20.0,
            "discovery",
        )
        t = 0.0
        deadline = 300
        while len(states) < 150 and deadline:  # at rest, upside down
            send(probe, (imu_pub, strain_pub), t, az=-G)
            t += 1e-3
            probe.spin(0.002)
            deadline -= 1

        def error():
            return [st for d in diags for st in d.status if st.level == b"\x02" or st.level == 2]

        probe.wait(lambda: error(), 10.0, "diagnostics ERROR")
        assert "upside down" in error()[-1].message
        n_before = len(states)
        for _k in range(150):  # a forward slide at 3 m/s^2, still upside down
            send(probe, (imu_pub, strain_pub), t, ax=3.0, az=-G)
            t += 1e-3
            probe.spin(0.001)
        probe.wait(lambda: len(states) > n_before + 100, 10.0, "slide states")
        assert not any(s.slipping for s in states)
        assert node.alive()
        assert node.stop() == 0


def _fields(state):
    return (
        state.header.stamp.sec,
        state.header.stamp.nanosec,
        state.slipping,
        state.in_stance,
        state.confidence,
        state.slip_velocity,
        state.estimated_normal_force,
    )


def test_detector_node_pairs_the_streams_by_stamp_in_any_callback_order(ros_domain):
    """The executor gives no order between topics (the events executor, on its first spin,
    takes one topic's backlog whole, then the other's; then each sample as it comes): the
    slip states must not depend on it. The node's callbacks are called in-process, in four
    orders, on the same samples (a loaded stance, then a slide at 3 m/s^2), and every order
    gives the same states as strain-then-IMU."""
    import time

    import rclpy

    from slipsole_detector.nodes.slip_detector import SlipDetectorNode

    n = 160
    ts = [k * 1e-3 for k in range(n)]
    ax = [0.0 if k < 100 else 3.0 for k in range(n)]

    def strain(k):
        return ("s", k)

    def imu(k):
        return ("i", k)

    backlog = 80  # what came before the executor registered its callbacks (< reader depth)

    def backlog_first(first, then):
        head = [first(k) for k in range(backlog)] + [then(k) for k in range(backlog)]
        return head + [f(k) for k in range(backlog, n) for f in (then, first)]

    orders = {
        "strain then IMU, sample by sample": [f(k) for k in range(n) for f in (strain, imu)],
        "IMU then strain, sample by sample": [f(k) for k in range(n) for f in (imu, strain)],
        "IMU backlog first": backlog_first(imu, strain),
        "strain backlog first": backlog_first(strain, imu),
    }
    rclpy.init()
    try:
        results = {}
        for name, order in orders.items():
            node = SlipDetectorNode()
            out = []
            node.pub.publish = out.append
            for kind, k in order:
                if kind == "s":
                    node._on_strain(strain_msg(ts[k]))
                else:
                    node._on_imu(imu_msg(ts[k], ax[k]))
            results[name] = [_fields(s) for s in out]
            assert node._without_strain == 0, name
            node.destroy_node()
        reference = results["strain then IMU, sample by sample"]
        assert len(reference) == n
        assert all(f[3] for f in reference[5:100])  # in stance from the strain of each instant
        assert any(f[2] for f in reference[100:])  # and the slide is a slip
        for name, states in results.items():
            assert states == reference, name

        # no strain stream at all: after input_timeout the IMU stops waiting for it
        node = SlipDetectorNode()
        out = []
        node.pub.publish = out.append
        for k in range(10):
            node._on_imu(imu_msg(ts[k]))
        assert out == []  # waiting: the strain backlog may still come
        time.sleep(node.opts.input_timeout + 0.02)
        node._flush()  # the steady-clock timer's call
        assert len(out) == 10 and not any(s.in_stance for s in out)
        node._on_imu(imu_msg(ts[10]))
        assert len(out) == 11  # absent: no more waiting
        node._on_strain(strain_msg(ts[11]))  # back: the IMU waits for it again
        node._on_imu(imu_msg(ts[11]))
        assert len(out) == 12 and node._without_strain == 11
        node.destroy_node()
    finally:
        rclpy.shutdown()
