"""impulse_monitor: thin rclpy node around slipsole_detector.impulse.FrictionImpulseMonitor.

Inputs
  ground_wrench  geometry_msgs/WrenchStamped (sensor data QoS): F_N = force.z,
                 F_h = force.x; frame must be ``sole_frame``.
  force_plate, load_cell  (rigs) with ``use_rig_sensors`` true: F_N = force_plate
                 force.z, F_h = force.x of the latest load_cell sample (the plate's own
                 force.x until a load cell sample arrives); ground_wrench is then
                 ignored (counted), so the core sees one strictly increasing stream.
  slip_state     slipsole_msgs/SlipState (reliable depth 50): slip_velocity is the
                 velocity estimate; frame must be ``sole_frame``.
  valve_command  slipsole_msgs/ValveCommand (reliable, transient local): open=true
                 marks an actuation at the command's stamp (a re-delivered command,
                 same sequence and stamp, is ignored).
Outputs
  friction_impulse  FrictionImpulseReport (reliable, transient local, depth 10), one
                 per actuation, computed by the core when the input has reached
                 min(t_a + report_delay, next actuation): the wrench stream, and the
                 velocity stream whenever there is one (a slip_state publisher matched,
                 or a slip state seen), whichever of the two topics arrives first: no
                 order between topics is assumed (an events executor takes one
                 topic's backlog whole before the next one's). If the input stalls
                 (``report_timeout`` s on the steady clock with no sample, or since
                 the wrench was complete) it is computed with what there is, and at
                 shutdown any pending report is computed and published (noted in detail).
  run_summary    RunSummary (reliable, transient local, depth 1): the core's summary()
                 JSON plus a "node" section; republished on each report, on shutdown,
                 and once one is out, on each valve command that changes its counts (a
                 re-delivered or closing command may arrive after the report).
  /diagnostics   counts of NaN / out-of-order / wrong-frame samples, 1 Hz (steady
                 clock) and on change.
The report window is [t_a - pre_window, t_a + report_delay): the core's horizon is
report_delay, so the published report and the one in run_summary agree.
Parameters (read-only, docs/parameters.md): the fields of ``ImpulseConfig`` (the analysis,
shared with ``evaluate``) and of ``ImpulseNodeConfig``, declared from their schema.
"""

from __future__ import annotations

import json
import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node

from slipsole_common.rosnode import (
    SENSOR_QOS,
    declare_config,
    diagnostic_array,
    diagnostic_status,
    latched,
    reliable,
    run_node,
    s_to_stamp,
    stamp_to_s,
)
from slipsole_detector.impulse import FrictionImpulseMonitor, ImpulseConfig, ImpulseNodeConfig
from slipsole_msgs.msg import FrictionImpulseReport, RunSummary, SlipState, ValveCommand

LATCHED = latched(10)
SUMMARY_QOS = latched(1)
SLIP_QOS = reliable(50)
RELIABLE_SENSOR_QOS = reliable(1000)


class ImpulseMonitorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("impulse_monitor", **kwargs)
        self.cfg = declare_config(self, ImpulseConfig())  # the analysis (as evaluate's)
        self.opts = declare_config(self, ImpulseNodeConfig())  # inputs, timing, diagnostics
        cfg, opts = self.cfg, self.opts
        self.core = FrictionImpulseMonitor.from_config(cfg)
        self._log = self.get_logger()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._frame = opts.sole_frame
        self._rig = opts.use_rig_sensors
        self.counts = {
            "wrong_frame_wrench": 0,
            "wrong_frame_slip_state": 0,
            "ignored_ground_wrench": 0,
            "ignored_rig_sample": 0,
            "duplicate_valve_command": 0,
            "close_commands": 0,
            "reports_published": 0,
            "reports_forced": 0,
        }
        self._last_wrench = None  # s, stamp of the last wrench sample the core kept
        self._last_velocity = None
        self._last_sample_steady = time.monotonic()
        self._load_cell_fh = None
        self._seen_commands = set()
        self._act_stamps = {}  # actuation index -> ValveCommand stamp message
        self._pending = {}  # actuation index -> steady time the wrench was complete
        self._published = set()
        self._diag_key = (None,)
        self._last_reject_log = {}
        self._rej_seen = self.core.rejected
        self._last_reject_steady = None
        self._summary_out = False  # a run_summary was published

        self.report_pub = self.create_publisher(FrictionImpulseReport, "friction_impulse", LATCHED)
        self.summary_pub = self.create_publisher(RunSummary, "run_summary", SUMMARY_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        sensor_qos = RELIABLE_SENSOR_QOS if opts.sensor_qos == "reliable" else SENSOR_QOS
        self.create_subscription(WrenchStamped, "ground_wrench", self._on_wrench, sensor_qos)
        self.create_subscription(WrenchStamped, "force_plate", self._on_force_plate, sensor_qos)
        self.create_subscription(WrenchStamped, "load_cell", self._on_load_cell, sensor_qos)
        self._slip_sub = self.create_subscription(
            SlipState, "slip_state", self._on_slip_state, SLIP_QOS
        )
        self.create_subscription(ValveCommand, "valve_command", self._on_valve_command, LATCHED)
        self.create_timer(0.05, self._on_timer, clock=self._steady)
        self.create_timer(opts.diagnostics_period, self._publish_diagnostics, clock=self._steady)
        self._log.info(
            f"impulse_monitor: mass {cfg.mass} kg, mu {cfg.mu}, baseline {cfg.baseline}, "
            f"weight {'estimated' if cfg.weight <= 0 else str(cfg.weight) + ' N'}, report "
            f"{cfg.report_delay} s after each actuation, source "
            f"{'force_plate/load_cell' if self._rig else 'ground_wrench'}"
        )
        self._publish_diagnostics()

    # -------------------------------------------------------------- inputs
    def _frame_ok(self, msg, key):
        if self._frame and msg.header.frame_id != self._frame:
            self.counts[key] += 1
            self._last_reject_steady = time.monotonic()
            self._warn(key, f"{key}: frame_id {msg.header.frame_id!r} is not {self._frame!r}")
            return False
        return True

    def _add_wrench(self, stamp, fn, fh):
        self._last_sample_steady = time.monotonic()
        if self.core.add_wrench(stamp, fn, fh):
            self._last_wrench = float(stamp)
            self._check_due()
        else:
            self._warn_rejection()
        self._after_event()

    def _on_wrench(self, msg: WrenchStamped):
        if self._rig:
            self.counts["ignored_ground_wrench"] += 1
            return
        if self._frame_ok(msg, "wrong_frame_wrench"):
            f = msg.wrench.force
            self._add_wrench(stamp_to_s(msg.header.stamp), f.z, f.x)
        else:
            self._after_event()

    def _on_force_plate(self, msg: WrenchStamped):
        if not self._rig:
            self.counts["ignored_rig_sample"] += 1
            return
        f = msg.wrench.force
        fh = self._load_cell_fh if self._load_cell_fh is not None else f.x
        self._add_wrench(stamp_to_s(msg.header.stamp), f.z, fh)

    def _on_load_cell(self, msg: WrenchStamped):
        if not self._rig:
            self.counts["ignored_rig_sample"] += 1
            return
        self._load_cell_fh = msg.wrench.force.x  # NaN passes on: the core skips and counts it

    def _on_slip_state(self, msg: SlipState):
        self._last_sample_steady = time.monotonic()
        if self._frame_ok(msg, "wrong_frame_slip_state"):
            stamp = stamp_to_s(msg.header.stamp)
            if self.core.add_velocity(stamp, msg.slip_velocity):
                self._last_velocity = stamp
                self._check_due()
            else:
                self._warn_rejection()
        self._after_event()

    def _on_valve_command(self, msg: ValveCommand):
        if not msg.open:
            self.counts["close_commands"] += 1
            self._counts_changed()
            return
        key = (msg.sequence, msg.header.stamp.sec, msg.header.stamp.nanosec)
        if key in self._seen_commands:
            self.counts["duplicate_valve_command"] += 1
            self._counts_changed()
            return
        self._seen_commands.add(key)
        stamp = stamp_to_s(msg.header.stamp)
        if self.core.mark_actuation(stamp):
            k = len(self.core.actuations) - 1
            self._act_stamps[k] = msg.header.stamp
            self._pending[k] = None
            self._log.info(
                f"actuation {k} at {stamp:.6f} s (valve_command seq {msg.sequence}); "
                f"report at {stamp + self.cfg.report_delay:.6f} s"
            )
            self._check_due()
        else:
            self._warn_rejection()
        self._after_event()

    def _counts_changed(self):
        """A count of the run summary changed: republish it if one is out already (the
        command stream is not ordered with the wrench one: this command may come after the
        report it would have been counted in)."""
        if self._summary_out:
            self._publish_summary()

    def _on_timer(self):
        self._check_due(stall_check=True)

    # ------------------------------------------------------------- reports
    def _window_end(self, k):
        acts = self.core.actuations
        end = acts[k] + self.cfg.report_delay
        if k + 1 < len(acts):
            end = min(end, acts[k + 1])
        return end

    def _check_due(self, stall_check=False):
        if not self._pending:
            return
        now = time.monotonic()
        timeout = self.opts.report_timeout
        for k in sorted(self._pending):
            end = self._window_end(k)
            wrench_done = self._last_wrench is not None and self._last_wrench >= end
            velocity_done = self._velocity_done(end)
            if wrench_done and self._pending[k] is None:
                self._pending[k] = now
            if wrench_done and velocity_done:
                self._report(k)
            elif stall_check and (
                (self._pending[k] is not None and now - self._pending[k] >= timeout)
                or now - self._last_sample_steady >= timeout
            ):
                self._report(
                    k,
                    note=f"input stalled for {timeout} s before the window end "
                    f"{end:.6f} s; computed with the data received",
                )

    def _velocity_done(self, end):
        """The velocity stream has reached ``end``, or there is none to wait for: no slip
        state seen and no slip_state publisher matched. (Its samples may all arrive after
        the wrench's: "none seen yet" is not "none coming" while a publisher is matched.)"""
        if self._last_velocity is not None:
            return self._last_velocity >= end
        return self._slip_sub.get_publisher_count() == 0

    def _report(self, k, note=""):
        self._pending.pop(k, None)
        rep = self.core.report(k)
        if note:
            self.counts["reports_forced"] += 1
        msg = FrictionImpulseReport()
        made = self._last_wrench if self._last_wrench is not None else rep.actuation_stamp
        msg.header.stamp = s_to_stamp(made)
        msg.header.frame_id = self._frame
        msg.actuation_stamp = self._act_stamps.get(k, s_to_stamp(rep.actuation_stamp))
        msg.impact_stamp = s_to_stamp(rep.impact_stamp)
        for name in (
            "cof_peak",
            "required_cof_peak",
            "impulse_loss",
            "impulse_gain",
            "net_momentum_change",
            "net_velocity_change",
            "stopping_time",
            "stopping_distance",
            "peak_slip_velocity",
            "slip_distance",
        ):
            setattr(msg, name, float(getattr(rep, name)))
        msg.dangerous = bool(rep.dangerous)
        parts = [f"actuation {k}", f"baseline {rep.baseline}"]
        if rep.weight is not None and not rep.weight_estimated:
            parts.append(f"weight {rep.weight:.1f} N (given)")
        if rep.detail:
            parts.append(rep.detail)
        if note:
            parts.append(note)
        msg.detail = "; ".join(parts)
        self.report_pub.publish(msg)
        self._published.add(k)
        self.counts["reports_published"] += 1
        self._log.info(
            f"friction_impulse {k}: net momentum change "
            f"{rep.net_momentum_change:.4g} kg m/s, dv {rep.net_velocity_change:.4g} "
            f"m/s, dangerous {rep.dangerous}; {msg.detail}"
        )
        self._publish_summary()
        self._publish_diagnostics()

    def summary(self, final=False):
        s = self.core.summary()
        s["node"] = {
            **self.counts,
            "source": "force_plate" if self._rig else "ground_wrench",
            "report_delay": self.cfg.report_delay,
            "pending_reports": sorted(self._pending),
            "final": bool(final),
        }
        return s

    def _publish_summary(self, final=False):
        msg = RunSummary()
        msg.header.stamp = (
            s_to_stamp(self._last_wrench)
            if self._last_wrench is not None
            else self.get_clock().now().to_msg()
        )
        msg.json = json.dumps(self.summary(final), sort_keys=True)
        self.summary_pub.publish(msg)
        self._summary_out = True

    def on_shutdown(self):
        """Compute the pending reports, publish the final summary, wait for acknowledgement."""
        for k in sorted(self._pending):
            self._report(k, note="computed at shutdown, before the report window was complete")
        self._publish_summary(final=True)
        for pub in (self.report_pub, self.summary_pub):
            pub.wait_for_all_acked(Duration(seconds=1.0))

    # ---------------------------------------------------------- diagnostics
    def _warn(self, key, text):
        t = time.monotonic()
        if t - self._last_reject_log.get(key, -math.inf) >= 1.0:
            self._last_reject_log[key] = t
            self._log.warn(f"{text} (sample skipped, counted)")

    def _warn_rejection(self):
        after = self.core.rejected
        for key, value in after.items():
            if value != self._rej_seen.get(key, 0):
                self._warn(key, f"{key}: sample rejected by the monitor core ({value} so far)")
        self._rej_seen = after
        self._last_reject_steady = time.monotonic()

    def _health(self):
        rej = self.core.rejected
        bad = {k: v for k, v in rej.items() if v}
        bad.update({k: v for k, v in self.counts.items() if k.startswith("wrong_frame") and v})
        level = 0
        parts = [
            f"{len(self.core.actuations)} actuations, {self.counts['reports_published']} reports"
        ]
        if bad:
            parts.append(
                "skipped samples so far: " + ", ".join(f"{k}={v}" for k, v in sorted(bad.items()))
            )
        if (
            self._last_reject_steady is not None
            and time.monotonic() - self._last_reject_steady <= self.opts.warn_hold
        ):
            level = 1
        if self._rig and self.counts["ignored_ground_wrench"] and self._last_wrench is None:
            level = 1
            parts.append("use_rig_sensors is true but no force_plate sample arrived")
        values = {
            "source": "force_plate/load_cell" if self._rig else "ground_wrench",
            "nan_count": self.core.nan_count,
            "out_of_order_count": self.core.out_of_order_count,
            "actuations": len(self.core.actuations),
            "pending_reports": len(self._pending),
            "last_wrench_stamp": "" if self._last_wrench is None else f"{self._last_wrench:.6f}",
            **{f"rejected/{k}": v for k, v in rej.items()},
            **self.counts,
        }
        return level, "; ".join(parts), values, tuple(sorted(bad))

    def _after_event(self):
        # cheap change test (1 kHz): which counters are non-zero
        bad = tuple(
            sorted(
                [k for k, v in self._rej_seen.items() if v]
                + [k for k in ("wrong_frame_wrench", "wrong_frame_slip_state") if self.counts[k]]
            )
        )
        if bad != self._diag_key[1:]:
            self._publish_diagnostics()

    def _publish_diagnostics(self):
        level, message, values, bad = self._health()
        self._diag_key = (level,) + bad
        status = diagnostic_status(
            f"{self.get_fully_qualified_name()}: impulse monitor", level, message, values
        )
        self.diag_pub.publish(diagnostic_array(self.get_clock().now().to_msg(), [status]))


def main(argv=None):
    """Entry point; SIGINT/SIGTERM flush pending reports and the summary, then exit 0."""
    return run_node(ImpulseMonitorNode, argv, "impulse_monitor")


if __name__ == "__main__":
    sys.exit(main())
