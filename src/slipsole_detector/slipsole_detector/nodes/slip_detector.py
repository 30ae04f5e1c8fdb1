"""slip_detector: thin rclpy node around slipsole_detector.detector.SlipDetector.

Subscribes ``imu`` (sensor_msgs/Imu, REP 145) and ``wall_strain`` (WallStrain), both with
the sensor-data QoS, and optionally ``ground_wrench`` (to calibrate the strain gauges to
the normal force at start-up). Publishes one ``slip_state`` (SlipState, reliable) per IMU
sample, stamped with that sample's stamp, and /diagnostics. An IMU sample is processed once
the strain sample of the same instant has arrived (or after ``strain_wait`` samples), the
same order the offline evaluation uses, so live and offline runs agree.

Parameters (read-only, docs/parameters.md): the fields of ``DetectorConfig`` (the load model
as ``load_model.c0`` .. ``c2``) and of ``DetectorNodeConfig``, declared from their schema.
"""

from __future__ import annotations

import math
import sys
from collections import deque

import numpy as np
from geometry_msgs.msg import WrenchStamped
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
        self._pending: deque = deque()
        self._last_strain = -math.inf
        self._last_imu_wall = None
        self._published = 0
        self._calib = [] if self.opts.calibrate_from_wrench else None
        self._wrench = deque(maxlen=2000)
        self.pub = self.create_publisher(SlipState, "slip_state", reliable(50))
        self.create_subscription(Imu, "imu", self._on_imu, sensor_subscription_qos())
        self.create_subscription(
            WallStrain, "wall_strain", self._on_strain, sensor_subscription_qos()
        )
        self._wrench_sub = None
        if self._calib is not None:
            self._wrench_sub = self.create_subscription(
                WrenchStamped, "ground_wrench", self._on_wrench, sensor_subscription_qos()
            )
        self.diag = Diagnostics(self, "slip detector")
        self.create_timer(0.05, self._watch)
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
        try:
            self.core.on_strain(stamp, axial, msg.header.frame_id)
        except InputError as exc:
            self._refuse(str(exc))
            return
        self._last_strain = stamp
        if self._calib is not None:
            self._calibrate(stamp, float(axial.mean()))
        self._flush()

    def _on_imu(self, msg: Imu):
        self._pending.append(msg)
        self._last_imu_wall = self.get_clock().now().nanoseconds * 1e-9
        self._flush()

    def _on_wrench(self, msg: WrenchStamped):
        self._wrench.append((stamp_to_s(msg.header.stamp), msg.wrench.force.z))

    def _calibrate(self, stamp, strain):
        if not self._wrench:
            return
        t_w, f = self._wrench[-1]
        if abs(t_w - stamp) < 1e-6 and math.isfinite(f):
            self._calib.append((strain, f))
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

    def _flush(self):
        while self._pending:
            msg = self._pending[0]
            t = stamp_to_s(msg.header.stamp)
            if t > self._last_strain and len(self._pending) <= self.opts.strain_wait:
                return  # wait for the strain of this instant
            self._pending.popleft()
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
