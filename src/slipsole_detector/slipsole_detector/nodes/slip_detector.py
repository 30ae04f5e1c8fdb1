"""slip_detector: thin rclpy node around slipsole_detector.detector.SlipDetector.

Subscribes ``imu`` (sensor_msgs/Imu, REP 145) and ``wall_strain`` (WallStrain), both with
the sensor-data QoS, and optionally ``ground_wrench`` (to calibrate the strain gauges to
the normal force at start-up). Publishes one ``slip_state`` (SlipState, reliable) per IMU
sample, stamped with that sample's stamp, and /diagnostics.

The two streams are merged by stamp, whatever the order their callbacks run in (the
executor gives none: the events executor takes one topic's whole backlog before the other's):
the strain samples wait for the IMU sample they precede, and an IMU sample is processed once
the strain stream has reached its instant (the strain of that stamp, or a later one: that one
was lost), the order the offline evaluation uses, so live and offline runs agree. The wait
ends when more than ``strain_wait`` waiting IMU samples arrived after the last strain sample
(the subscription depth before the first one: the strain's backlog may come after the IMU's),
or after ``input_timeout`` on the steady clock (the strain stream then counts as absent and
the IMU stops waiting for it until a strain sample comes); such samples are counted on
/diagnostics.

Parameters (read-only, docs/parameters.md): the fields of ``DetectorConfig`` (the load model
as ``load_model.c0`` .. ``c2``) and of ``DetectorNodeConfig``, declared from their schema.
"""

from __future__ import annotations

import math
import sys
import time
from collections import OrderedDict, deque

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu

from slipsole_common.rosnode import (
    Diagnostics,
    declare_config,
    reliable,
    run_node,
    s_to_stamp,
    sensor_subscription_qos,
    stamp_to_s,
)
from slipsole_detector.detector import (
    DetectorConfig,
    DetectorNodeConfig,
    InputError,
    SlipDetector,
    StrainLoadModel,
    axial_gauges,
    has_orientation,
    quaternion_pitch,
)
from slipsole_msgs.msg import SlipState, WallStrain

DEPTH = 100  # reader history of each sensor subscription, and so the longest backlog


def pitch_from_quaternion(q) -> float:
    """Pitch (rotation about y, REP 103) of a unit quaternion (the core's function)."""
    return float(quaternion_pitch(q.w, q.x, q.y, q.z))


class SlipDetectorNode(Node):
    def __init__(self):
        super().__init__("slip_detector")
        # parameters: DetectorConfig (load_model.c0..c2 included) and DetectorNodeConfig
        self.cfg = declare_config(self, DetectorConfig())
        self.opts = declare_config(self, DetectorNodeConfig())
        self.core = SlipDetector(self.cfg)
        self._imu: deque = deque()  # (msg, stamp, steady arrival): waiting for their strain
        self._strain: deque = deque()  # (stamp, axial, frame): waiting for their IMU sample
        self._strain_latest = -math.inf  # newest strain stamp received
        self._strain_live = None  # None: none seen yet, True: running, False: absent
        self._imu_count = 0  # IMU samples arrived
        self._imu_count_at_strain = 0  # ... when the last strain sample arrived
        self._last_imu_wall = None
        self._published = 0
        self._without_strain = 0  # IMU samples processed before the strain of their instant
        self._calib = [] if self.opts.calibrate_from_wrench else None
        self._wrench: OrderedDict = OrderedDict()  # stamp -> F_z (calibration)
        self._calib_strain: OrderedDict = OrderedDict()  # stamp -> mean axial strain
        self.pub = self.create_publisher(SlipState, "slip_state", reliable(50))
        self.create_subscription(Imu, "imu", self._on_imu, sensor_subscription_qos(DEPTH))
        self.create_subscription(
            WallStrain, "wall_strain", self._on_strain, sensor_subscription_qos(DEPTH)
        )
        self._wrench_sub = None
        if self._calib is not None:
            self._wrench_sub = self.create_subscription(
                WrenchStamped, "ground_wrench", self._on_wrench, sensor_subscription_qos(DEPTH)
            )
        self.diag = Diagnostics(self, "slip detector")
        self.create_timer(0.05, self._watch)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(0.05, self.opts.input_timeout / 2), self._flush, clock=steady)
        p, g = self.cfg.policy, self.cfg.geometry
        self.get_logger().info(
            f"slip_detector: contact-point slides over {p.slide_speed} m/s declared, fired when "
            f"projected to {p.fire_speed} m/s or {p.fire_distance} m within {p.horizon} s; "
            f"IMU at ({g.imu_x}, {g.imu_z}) m in sole_link; stance above {self.cfg.stance_on} BW "
            f"of {self.cfg.body_mass} kg"
        )
        self._fault_logged = False

    # ---------------------------------------------------------------- inputs
    def _on_strain(self, msg: WallStrain):
        idx = axial_gauges(msg.gauge_names)
        if not idx or len(msg.strain) != len(msg.gauge_names):
            self._refuse("strain message without axial gauges")
            return
        stamp = stamp_to_s(msg.header.stamp)
        axial = np.asarray(msg.strain, float)[idx]
        self._strain.append((stamp, axial, msg.header.frame_id))
        if stamp > self._strain_latest:
            self._strain_latest = stamp
        self._strain_live = True
        self._imu_count_at_strain = self._imu_count
        while len(self._strain) > DEPTH:  # no IMU sample to wait for: the oldest goes in
            self._apply_strain(*self._strain.popleft())
        if self._calib is not None and msg.header.frame_id == self.cfg.strain_frame:
            self._pair(self._calib_strain, self._wrench, stamp, float(axial.mean()), True)
        self._flush()

    def _on_imu(self, msg: Imu):
        self._imu.append((msg, stamp_to_s(msg.header.stamp), time.monotonic()))
        self._imu_count += 1
        self._last_imu_wall = self.get_clock().now().nanoseconds * 1e-9
        self._flush()

    def _on_wrench(self, msg: WrenchStamped):
        if self._calib is not None:
            f = msg.wrench.force.z
            self._pair(self._wrench, self._calib_strain, stamp_to_s(msg.header.stamp), f, False)

    def _pair(self, mine, theirs, stamp, value, is_strain):
        """Calibration: a strain and a wrench sample of the same stamp, whichever came first."""
        other = theirs.pop(stamp, None)
        if other is None:
            mine[stamp] = value
            while len(mine) > 2 * DEPTH:
                mine.popitem(last=False)
            return
        strain, f = (value, other) if is_strain else (other, value)
        if math.isfinite(f) and math.isfinite(strain):
            self._calib.append((strain, f))
        self._calibrate()

    def _calibrate(self):
        if len(self._calib) >= self.opts.calibration_samples:
            e, fz = np.array(self._calib).T
            try:
                self.cfg.load_model = StrainLoadModel.fit(e, fz)
                self.get_logger().info(f"strain calibrated to the wrench: {self.cfg.load_model}")
            except ValueError as exc:
                self.get_logger().warn(f"strain calibration failed: {exc}")
            self._calib = None
            # the wrench was only for the calibration: 1000 callbacks a second less
            if self._wrench_sub is not None:
                self.destroy_subscription(self._wrench_sub)
                self._wrench_sub = None
            self._wrench.clear()
            self._calib_strain.clear()

    def _apply_strain(self, stamp, axial, frame_id):
        try:
            self.core.on_strain(stamp, axial, frame_id)
        except InputError as exc:
            self._refuse(str(exc))

    def _flush(self):
        """Process the IMU samples whose strain has come, in stamp order with the strain."""
        while self._imu:
            msg, t, arrived = self._imu[0]
            while self._strain and self._strain[0][0] <= t:  # the strain up to this instant
                self._apply_strain(*self._strain.popleft())
            if self._strain_latest < t:  # the strain stream has not reached this instant
                if self._strain_live is None:
                    limit = DEPTH  # no strain yet: its backlog may come after the IMU's
                elif self._strain_live:
                    limit = self.opts.strain_wait
                else:
                    limit = 0  # absent: do not wait for it
                # waiting and arrived since the last strain sample: the strain is late
                late = min(len(self._imu), self._imu_count - self._imu_count_at_strain)
                if late <= limit:
                    if time.monotonic() - arrived < self.opts.input_timeout:
                        return  # wait for the strain of this instant
                    self._strain_live = False  # nothing for input_timeout: absent
                self._without_strain += 1
            self._imu.popleft()
            self._process(msg, t)

    def _process(self, msg: Imu, t: float):
        a = msg.linear_acceleration
        w = msg.angular_velocity
        pitch = None
        if has_orientation(msg.orientation_covariance[0]):
            pitch = pitch_from_quaternion(msg.orientation)
        try:
            e = self.core.on_imu(t, (a.x, a.y, a.z), (w.x, w.y, w.z), pitch, msg.header.frame_id)
        except InputError as exc:
            self._refuse(str(exc))
            return
        out = SlipState()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = self.opts.sole_frame
        out.slipping = e.slipping
        out.confidence = float(e.confidence)
        out.slip_velocity = float(e.slip_velocity)
        out.slip_distance = float(e.slip_distance)
        if e.slipping and math.isfinite(e.onset_stamp):
            out.onset_stamp = s_to_stamp(e.onset_stamp)
        out.in_stance = e.in_stance
        out.estimated_normal_force = float(e.estimated_normal_force)
        self.pub.publish(out)
        self._published += 1
        if e.fault and not self._fault_logged:
            self._diag()

    def _refuse(self, reason: str):
        self.get_logger().warn(f"refused input: {reason}", throttle_duration_sec=1.0)
        self._diag()

    def _watch(self):
        self._diag()

    def _diag(self):
        h = self.core.health()
        now = self.get_clock().now().nanoseconds * 1e-9
        silent = self._last_imu_wall is None or now - self._last_imu_wall > self.opts.input_timeout
        level, msg = 0, "slipping" if h["slipping"] else ("stance" if h["in_stance"] else "swing")
        if h["rejected"]:
            level, msg = 1, f"refused inputs: {h['last_rejection']}"
        if silent:
            level, msg = 1, "no IMU input"
        if h["fault"]:  # wrong units or frame: the detector declares nothing until restarted
            level, msg = 2, h["fault"]
            if not self._fault_logged:
                self.get_logger().error(f"input fault: {h['fault']}")
                self._fault_logged = True
        values = [("published", self._published), ("rejected", sum(h["rejected"].values()))]
        values += [("IMU samples before their strain", self._without_strain)]
        values += [
            ("rests", h["rests"]),
            ("attitude error at rest [deg]", f"{math.degrees(h['attitude_error_rad']):.2f}"),
            ("gyro bias at rest [rad/s]", f"{h['gyro_bias_rad_s']:.4f}"),
        ]
        values += [(f"rejected: {k}", n) for k, n in h["rejected"].items()]
        self.diag.update(level, msg, values)


def main(argv=None):
    return run_node(SlipDetectorNode, argv, "slip_detector")


if __name__ == "__main__":
    sys.exit(main())
