"""sole_plant: the simulated SlipSole as a ROS 2 node (the contract is docs/graph.md).

The thin rclpy layer (parameters, publishers, subscriptions, messages) around ROS-free cores:
``run.SoleRun`` steps the plant, the sensor bank and the truth sampler clock tick by clock tick
(``run`` also resolves the scenario and holds the sole parameter precedence);
``firmware.Firmware`` is what the sole's MCU does with a valve command (interlocks, latency,
bladder bookkeeping reported on ``valve_state``); ``lockstep.Lockstep`` and
``lockstep.RealTimePacer`` decide when a sample may go out. The plumbing every node shares
(QoS, stamps, diagnostics, JSON, main) is ``slipsole_common``. Parameters (read-only,
docs/parameters.md): the fields of ``node_config.SolePlantConfig`` and every ``SoleParams``
field as ``sole.<section>.<field>``, declared from their schema.

Topics (docs/graph.md): /clock, ``imu`` (Imu: linear_acceleration = imu_accel, angular_velocity
= imu_gyro, orientation = the imu_orientation sensor, the onboard AHRS pitch about y in the floor
(= world) frame, roll = yaw = 0; covariances = noise_std^2 + quantization^2 / 12, yaw variance
pi^2 / 3 (not observed); a disabled sensor gets covariance[0] = -1), ``wall_strain``,
``ground_wrench``, ``bladder_<i>/pressure``, ``force_plate`` / ``load_cell`` when the suite enables
them, ``valve_state`` (100 Hz and on change), ``truth`` (PlantTruth resampled at ``truth_rate``;
slipping = ground contact, not stuck, |vx2| > ground_friction.epsilon; slip_onset_time from
``setup.meta`` when the scenario annotates one, in ROS seconds, else -1),
``sole_plant/run_summary`` (RunSummary JSON, at the end or on SIGINT), /diagnostics (1 Hz wall
and on change). Subscribes ``valve_command`` and the ``lockstep_topics``.

Time. Sim time t (s) starts at 0 with the scenario; every stamp is ``t + time_offset`` (ROS time,
published on /clock every 1 ms); samples equal a batch ``sensors.sample_all`` of the same
scenario and seed (``run``). ``loop`` restarts the scenario with ``time_offset`` moved on, so ROS
time keeps increasing.

Start: unless ``autostart``, the run starts once every ``wait_for_subscribers`` topic has a
subscriber and every ``wait_for_publishers`` topic a (matched) publisher, or after
``wait_timeout`` wall seconds (WARN).

Speed: while nobody can command the valves (no publisher on ``valve_command`` or a lockstep
topic) the node simulates ``max_batch`` ticks per sensor-bank call and publishes them tick by
tick at ``real_time_factor``; otherwise it steps one 1 ms tick at a time, so a command is never
overtaken by the plant. Measured with every sensor at 1 kHz and ``real_time_factor`` 0 on the
2-core development machine: about 6-7x real time free-running, 2.5-2.9x tick by tick.

Sole parameters (``sole.*``) and their precedence under the scenario's: ``run``. Firmware
interlocks (each refusal is logged with its reason, counted, shown in ``valve_state.detail``,
/diagnostics and the run summary) and bladder bookkeeping: ``firmware``. Lockstep
(``lockstep``, ``lockstep_topics``, ``lockstep_period``, ``lockstep_timeout``): ``lockstep``.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu

from slipsole_common.jsonutil import jsonable
from slipsole_common.rosnode import (
    SENSOR_QOS,
    best_effort,
    checked_stamp_to_s,
    declare_config,
    diagnostic_array,
    diagnostic_status,
    latched,
    reliable,
    run_node,
    s_to_stamp,
)
from slipsole_msgs.msg import (
    PlantTruth,
    RunSummary,
    SlipState,
    ValveCommand,
    ValveState,
    WallStrain,
)

from .. import engine as E
from ..firmware import MAX_BLADDERS, Firmware
from ..lockstep import Lockstep, RealTimePacer
from ..node_config import SolePlantConfig
from ..params import ParameterError
from ..params import to_dict as params_to_dict
from ..run import (
    CLOCK_RATE,
    SoleRun,
    build_scenario,
    resolve_scenario,
    slip_onset_time,
    walk_overrides,
)
from ..scenarios import default_sole

NODE_NAME = "sole_plant"
# /clock: best effort like the clock QoS, but a deeper writer history: Clock is a bounded type,
# so Fast DDS delivers it by data sharing, whose pool is the history depth; with depth 1 every
# publish waited for the subscribers (~0.6 ms per tick with two use_sim_time nodes, measured)
CLOCK_DEPTH = 100
VALVE_STATE_EVERY = 10  # clock ticks: valve_state at 100 Hz (and on change)


def _fill_strain(m, v):
    m.strain = v


def _fill_wrench(m, v):
    fo, to = m.wrench.force, m.wrench.torque
    fo.x, fo.y, fo.z, to.x, to.y, to.z = v


def _fill_force_plate(m, v):
    fo = m.wrench.force
    fo.x, fo.y, fo.z = v


def _fill_load_cell(m, v):
    fo = m.wrench.force
    fo.x, fo.z = v


# (sensor, message type, topic, frame parameter, how a sample fills the message): the streams
# with one message per sample besides imu and the bladder pressures, in publishing order
STREAMS = (
    ("strain", WallStrain, "wall_strain", "sole_frame", _fill_strain),
    ("wrench", WrenchStamped, "ground_wrench", "sole_frame", _fill_wrench),
    ("force_plate", WrenchStamped, "force_plate", "force_plate_frame", _fill_force_plate),
    ("load_cell", WrenchStamped, "load_cell", "load_cell_frame", _fill_load_cell),
)


def _variance(spec_value, n: int, quant, k: int) -> float:
    """Per-sample variance of channel k: noise_std^2 + q^2 / 12 (quantization)."""
    s = np.broadcast_to(np.asarray(spec_value, dtype=float), (n,))[k]
    q = np.broadcast_to(np.asarray(quant, dtype=float), (n,))[k]
    return float(s * s + q * q / 12.0)


def _count_spec(entry: str, param: str):
    """'topic' or 'topic>=N' -> (topic, N)."""
    name, sep, num = entry.partition(">=")
    name = name.strip()
    try:
        k = int(num) if sep else 1
    except ValueError:
        k = 0
    if not name or k < 1:
        raise ParameterError(param, f"{entry!r}: expected 'topic' or 'topic>=N' (N >= 1)")
    return name, k


class SolePlantNode:
    """The thin rclpy layer around :class:`SoleRun` (composition: owns an rclpy Node)."""

    def __init__(self, context=None):
        self.node = Node(NODE_NAME, context=context)
        self.log = self.node.get_logger()
        self.stop = threading.Event()  # run_node hands execute() its signal-driven one
        self.offset = 0.0
        self._declare_parameters()
        self._read_parameters()  # may raise ParameterError
        self._load_scenario()  # may raise ParameterError
        self._make_ros_interfaces()
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    @property
    def stop_requested(self) -> bool:
        return self.stop.is_set()

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self):
        """The node's parameters (SolePlantConfig) and every sole field as ``sole.*``, declared
        from their schema (descriptors with range, unit, description) and read back
        validated; errors are ParameterErrors naming the parameter."""
        self.opts = declare_config(self.node, SolePlantConfig())
        self._base_sole = default_sole()
        self.sole = declare_config(self.node, self._base_sole, prefix="sole")
        self.sole_changed = params_to_dict(self.sole) != params_to_dict(self._base_sole)

    def _read_parameters(self):
        o = self.opts
        self.scenario_name = o.scenario
        self.scenario_valves = o.scenario_valves
        self.rtf = o.real_time_factor
        self.lockstep = o.lockstep
        self.lock_names = [t for t in o.lockstep_topics if t]
        self.lock_timeout = o.lockstep_timeout
        self.lock_period_param = o.lockstep_period
        self.latency = o.firmware_latency
        self.max_lead = o.max_command_lead
        self.empty_band = o.empty_pressure_band
        self.publish_truth = o.publish_truth
        self.truth_rate = o.truth_rate
        self.publish_clock = o.publish_clock
        self.time_offset = o.time_offset
        self.frames = {
            k: getattr(o, k)
            for k in (
                "imu_frame",
                "sole_frame",
                "bladder_frame_prefix",
                "world_frame",
                "force_plate_frame",
                "load_cell_frame",
            )
        }
        self.autostart = o.autostart
        self.wait_subs = [
            _count_spec(t, "wait_for_subscribers") for t in o.wait_for_subscribers if t.strip()
        ]
        self.wait_pubs = [
            _count_spec(t, "wait_for_publishers") for t in o.wait_for_publishers if t.strip()
        ]
        self.wait_timeout = o.wait_timeout
        self.exit_when_done = o.exit_when_done
        self.loop = o.loop
        self.max_batch = o.max_batch
        self.diag_period = o.diagnostics_period
        self.walk_floors = [f.strip() for f in o.walk_floors if f.strip()]
        self.wall = o.clock == "wall"
        self.start_delay = o.start_delay
        self.lag_limit = o.lag_limit
        if self.loop and self.exit_when_done:
            self.log.warning("loop is true: exit_when_done is ignored")
        if self.wall:
            if self.rtf != 1.0:
                raise ParameterError(
                    "real_time_factor", f"clock wall runs at real time: must be 1.0, not {self.rtf}"
                )
            if self.lockstep:
                raise ParameterError(
                    "lockstep", "clock wall: a real sole does not wait for the detector: false"
                )
            if self.time_offset:
                raise ParameterError("time_offset", "clock wall stamps the wall time: must be 0")
            self.publish_clock = False  # the system clock is the graph's clock
        self.ahead = max(1, int(math.floor(self.latency * CLOCK_RATE + 1e-9)))

    def _load_scenario(self, pass_index: int = 0):
        if pass_index:  # a loop's next pass: a walk's next step, else the same scenario again
            over = walk_overrides(self.first_scenario, pass_index, self.walk_floors)
            if over:
                self.scenario, _ = build_scenario(
                    self.scenario_path, self.sole, self.scenario_valves, over
                )
            self.run = SoleRun(self.scenario, self.fw, self.truth_rate)
            return
        self.scenario_path = resolve_scenario(self.scenario_name)
        self.scenario, used = build_scenario(self.scenario_path, self.sole, self.scenario_valves)
        if self.walk_floors and self.scenario.type != "gait":
            raise ParameterError(
                "walk_floors", f"applies to a gait scenario, not {self.scenario.type}"
            )
        self.first_scenario = self.scenario
        if self.walk_floors:  # the first pass on the first floor of the schedule
            self.scenario, used = build_scenario(
                self.scenario_path,
                self.sole,
                self.scenario_valves,
                walk_overrides(self.scenario, 0, self.walk_floors),
            )
        if not used and self.sole_changed:
            self.log.warning(
                "the scenario names a sole_file: the node's sole.* parameters are not used"
            )
        p = self.scenario.setup.params
        self.fw = Firmware(
            p.geometry.n_bladders,
            p.air.atmospheric_pressure,
            p.integrator.dt,
            self.latency,
            self.empty_band,
            self.max_lead,
        )
        self.run = SoleRun(self.scenario, self.fw, self.truth_rate)
        suite = self.run.suite
        imu_rate = (
            suite.imu_accel.rate
            if suite.imu_accel.enabled
            else (suite.imu_gyro.rate if suite.imu_gyro.enabled else CLOCK_RATE)
        )
        self.lock_period = self.lock_period_param or max(1.0 / imu_rate, 1.0 / CLOCK_RATE)
        self.log.info(
            f"scenario {self.scenario.name!r} ({self.scenario.type}, "
            f"{self.scenario.duration:g} s, seed {self.scenario.seed}) from "
            f"{self.scenario_path}; sensors: {', '.join(self.run.bank.names)}"
        )

    # ------------------------------------------------------------------ interfaces
    def _make_ros_interfaces(self):
        n = self.node
        names = self.run.bank.names
        self.pubs = {}
        self.count = {}

        def pub(key, typ, topic, qos):
            self.pubs[key] = n.create_publisher(typ, topic, qos)
            self.count[topic.replace("~", NODE_NAME)] = 0

        if self.publish_clock:
            pub("clock", Clock, "/clock", best_effort(CLOCK_DEPTH))
        if "imu_accel" in names or "imu_gyro" in names or "imu_orientation" in names:
            pub("imu", Imu, "imu", SENSOR_QOS)
        for sensor, typ, topic, _, _ in STREAMS:
            if sensor in names:
                pub(sensor, typ, topic, SENSOR_QOS)
        if "pressure" in names:
            for i in range(min(self.scenario.setup.params.geometry.n_bladders, MAX_BLADDERS)):
                pub(f"p{i}", FluidPressure, f"bladder_{i}/pressure", SENSOR_QOS)
        pub("valve_state", ValveState, "valve_state", reliable(10))
        if self.publish_truth:
            pub("truth", PlantTruth, "truth", reliable(100))
        pub("summary", RunSummary, "~/run_summary", latched(1))
        pub("diag", DiagnosticArray, "/diagnostics", 10)
        self.cmd_sub = n.create_subscription(
            ValveCommand, "valve_command", self._on_command, latched(10)
        )
        self.lock = Lockstep(
            [e.split(":", 1)[0] for e in self.lock_names], self.lock_period, self.lock_timeout
        )
        self.lock_subs = [
            n.create_subscription(
                self._lock_type(entry), lt.name, lambda m, i=i: self._on_lock(i, m), reliable(50)
            )
            for i, (entry, lt) in enumerate(zip(self.lock_names, self.lock.topics))
        ]
        self._make_messages()

    def _lock_type(self, entry: str):
        if ":" in entry:
            name, tname = entry.split(":", 1)
            parts = tname.split("/")
            if len(parts) != 3 or parts[1] != "msg":
                raise ParameterError("lockstep_topics", f"{entry!r}: expected name:pkg/msg/Type")
            import importlib

            try:
                return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
            except (ImportError, AttributeError):
                raise ParameterError(
                    "lockstep_topics", f"{entry!r}: unknown type {tname}"
                ) from None
        if entry.rstrip("/").endswith("slip_state"):
            return SlipState
        if entry.rstrip("/").endswith("state"):
            return ValveState
        raise ParameterError(
            "lockstep_topics", f"{entry!r}: unknown message type; write name:pkg/msg/Type"
        )

    def _make_messages(self):
        """Pre-filled messages, mutated and re-published (publish serializes at once)."""
        s = self.run.suite
        f = self.frames
        self.m_clock = Clock()
        m = Imu()
        m.header.frame_id = f["imu_frame"]
        for spec, cov in (
            (s.imu_accel, m.linear_acceleration_covariance),
            (s.imu_gyro, m.angular_velocity_covariance),
        ):
            if spec.enabled:
                for k in range(3):
                    cov[4 * k] = _variance(spec.noise_std, 3, spec.quantization, k)
            else:
                cov[0] = -1.0  # not provided (Imu.msg)
        so = getattr(s, "imu_orientation", None)
        if so is not None and so.enabled:
            var = _variance(so.noise_std, 1, so.quantization, 0)
            m.orientation_covariance[0] = var  # roll (0 in the sagittal plant), as pitch
            m.orientation_covariance[4] = var  # pitch
            m.orientation_covariance[8] = math.pi**2 / 3.0  # yaw: not observed (no magnetometer)
        else:
            m.orientation_covariance[0] = -1.0  # not provided (Imu.msg)
        self.m_imu = m
        self.m_streams = []  # (sensor, publisher, message, fill, topic) per STREAMS entry
        for sensor, typ, topic, frame, fill in STREAMS:
            if sensor in self.pubs:
                msg = typ()
                msg.header.frame_id = f[frame]
                if sensor == "strain":
                    msg.gauge_names = list(self.run.bank.fields("strain"))
                self.m_streams.append((sensor, self.pubs[sensor], msg, fill, topic))
        n_b = self.scenario.setup.params.geometry.n_bladders
        self.m_press = []
        for i in range(MAX_BLADDERS):
            mp = FluidPressure()
            mp.header.frame_id = f"{f['bladder_frame_prefix']}{i}"
            mp.variance = _variance(
                s.pressure.noise_std, n_b, s.pressure.quantization, min(i, n_b - 1)
            )
            self.m_press.append(mp)
        self.m_truth = PlantTruth()
        self.m_truth.header.frame_id = f["world_frame"]
        self.onset = slip_onset_time(self.scenario.setup)
        self.m_truth.slip_onset_time = (self.onset + self.time_offset) if self.onset >= 0 else -1.0
        self.m_valve = ValveState()
        self.m_valve.header.frame_id = f["sole_frame"]
        self.eps_slip = self.scenario.setup.params.ground_friction.epsilon

    # ------------------------------------------------------------------ callbacks
    def _on_command(self, msg):
        t = checked_stamp_to_s(msg.header.stamp)
        t_sim = None if t is None else t - self.offset
        arrival = None
        if self.wall:  # the MCU path starts when the command is there
            arrival = time.time() - self.offset
            if t_sim is not None:
                self.command_latency.append(arrival - t_sim)
        self.fw.receive(
            int(msg.sequence),
            int(msg.bladder_mask),
            bool(msg.open),
            t_sim,
            self.run.step,
            msg.reason,
            t_arrival=arrival,
        )
        self._flush_events()
        self._diag_due = True

    def _on_lock(self, i: int, msg):
        t = checked_stamp_to_s(msg.header.stamp)
        if t is None:
            return
        self.lock.on_stamp(i, t - self.offset, getattr(msg, "last_sequence", None))
        self._flush_events()

    def _flush_events(self):
        for events in (self.fw.events, self.lock.events):
            for level, text in events:
                # one call site per severity: rclpy refuses a severity change at a call site
                if level == "warn":
                    self.log.warning(text)
                else:
                    self.log.info(text)
            events.clear()

    # ------------------------------------------------------------------ polling
    def _drain(self, sub, limit=50):
        """Take waiting messages straight from a subscription (cheaper than an executor spin)."""
        cb = sub.callback
        for _ in range(limit):
            with sub.handle:
                info = sub.handle.take_message(sub.msg_type, sub.raw)
            if info is None:
                return
            cb(info[0])

    def _poll(self):
        self._drain(self.cmd_sub)
        for sub in self.lock_subs:
            self._drain(sub)

    def _spin_some(self, timeout=0.0):
        try:
            self.executor.spin_once(timeout_sec=timeout)
        except Exception:  # noqa: BLE001 - shutdown while spinning
            if not self.node.context.ok():
                self.stop.set()
            else:
                raise

    # ------------------------------------------------------------------ pacing
    def _lock_gate(self, T: float):
        """Take in messages until the lockstep lets the sample stamped T out (or times out)."""
        lock = self.lock
        n_timeouts = len(lock.timeouts)
        while not lock.may_publish(T, self.fw.max_seen, time.monotonic()):
            if self.stop_requested:
                lock.end_wait(time.monotonic())
                break
            self._spin_some(min(0.005, lock.time_left(time.monotonic())))
            self._poll()
        self._flush_events()
        if len(lock.timeouts) != n_timeouts:
            self._diag_due = True

    def _closed_loop(self) -> bool:
        return self.cmd_sub.get_publisher_count() > 0 or self.lock.any_active

    def wait_for_start(self):
        if self.autostart or not (self.wait_subs or self.wait_pubs):
            return
        n = self.node
        t0 = time.monotonic()
        last_log = t0
        subs, pubs = self.wait_subs, self.wait_pubs
        while not self.stop_requested:
            missing = [f"{k} subscriber(s) on {t}" for t, k in subs if n.count_subscribers(t) < k]
            missing += [f"{k} publisher(s) on {t}" for t, k in pubs if self._publisher_count(t) < k]
            if not missing:
                self.log.info("starting: " + ", ".join(t for t, _ in subs + pubs) + " matched")
                return
            now = time.monotonic()
            if self.wait_timeout > 0 and now - t0 > self.wait_timeout:
                self.log.warning(
                    f"starting without {', '.join(missing)} after {self.wait_timeout:g} s"
                )
                return
            if now - last_log > 5.0:
                self.log.info(f"waiting for {', '.join(missing)}")
                last_log = now
            if now - self._last_diag >= self.diag_period:
                self.status = f"waiting for {', '.join(missing)}"
                self._publish_diagnostics(0.0)
            self._spin_some(0.01)
            self._poll()

    def _publisher_count(self, topic: str) -> int:
        """Matched publishers of our own subscription on ``topic`` (so transient-local history
        is on its way), else the graph's count."""
        subs = {
            "valve_command": self.cmd_sub,
            **{lt.name: sub for lt, sub in zip(self.lock.topics, self.lock_subs)},
        }
        sub = (
            subs.get(topic.lstrip("/"))
            if not topic.startswith("/") or self.node.get_namespace() == "/"
            else None
        )
        if sub is not None:
            return sub.get_publisher_count()
        return self.node.count_publishers(topic)

    # ------------------------------------------------------------------ main loop
    def execute(self, stop=None) -> int:
        """Run the scenario (and its loops) to the end or until ``stop`` is set; exit code."""
        if stop is not None:
            self.stop = stop
        self.offset = self.time_offset
        self.loops = 0
        self.pacer = RealTimePacer(self.rtf)
        self.sim_total = 0.0
        self.completed = False
        self._diag_due = True
        self._last_diag = -1e9
        self._last_T = 0.0
        self.status = "waiting"
        self.command_latency: list[float] = []  # clock wall: arrival - stamp of each command
        self.lag = {"ticks": 0, "lagging": 0, "max_s": 0.0, "now_s": 0.0}
        self.wait_for_start()
        if self.start_delay > 0:
            end = time.monotonic() + self.start_delay
            while not self.stop_requested and time.monotonic() < end:
                self._spin_some(min(0.01, max(0.0, end - time.monotonic())))
                self._poll()
        if self.wall:
            self.offset = time.time()  # sample t = 0 is due now
        self.status = "running"
        self.wall0 = time.monotonic()
        self.passes: list[dict] = []
        while not self.stop_requested:
            self._begin_pass()
            self._run_pass()
            self.passes[-1]["t1"] = self._ros_t(self._last_T)
            if self.stop_requested:
                break
            self.loops += 1
            self.fw.drop_pending()
            self._flush_events()
            if not self.loop:
                self.completed = True
                break
            delta = self.run.tick_time(self.run.k_end) + 1.0 / CLOCK_RATE
            self.offset += delta  # ROS time keeps increasing across passes
            self.lock.shift(delta)  # the stamps received, in the new pass's sim time
            self._load_scenario(self.loops)  # a walk's next step; the same scenario otherwise
            self.log.info(
                f"loop {self.loops}: restarting the scenario at ROS time {self.offset:.3f} s"
                + (
                    f" (gait step {self.scenario.setup.meta.get('step_index')}, floor "
                    f"{self.scenario.setup.meta.get('floor', '?')})"
                    if self.scenario.type == "gait"
                    else ""
                )
            )
        self.wall_run = time.monotonic() - self.wall0
        self.status = "done" if self.completed else "interrupted"
        self._publish_summary()
        self._publish_diagnostics(self._last_T)
        if self.completed and not self.exit_when_done and not self.stop_requested:
            self.log.info("scenario done; holding (exit_when_done is false): SIGINT to stop")
            while not self.stop_requested:
                self._spin_some(0.05)
                self._poll()
                self._flush_events()
                if time.monotonic() - self._last_diag >= self.diag_period:
                    self._publish_diagnostics(self._last_T)
        self._wait_acked()
        return 0

    def _run_pass(self):
        run = self.run
        k = 0
        self.pacer.start(time.monotonic())
        it = 0
        closed = True
        while k <= run.k_end and not self.stop_requested:
            self._poll()
            T = run.tick_time(k)
            # graph queries every 10 ticks in closed loop, every batch otherwise
            if it % 10 == 0 or not closed:
                if self.lockstep and self.lock.topics:
                    self.lock.update_membership(
                        T, [s.get_publisher_count() for s in self.lock_subs]
                    )
                    self._flush_events()
                closed = self._closed_loop()
            it += 1
            if not closed:
                kb = min(k + self.max_batch - 1, run.k_end)
            elif self.wall:
                # a command applies at (arrival + firmware_latency): the plant may compute
                # that far ahead of the tick it publishes without overtaking one
                kb = min(k + self.ahead - 1, run.k_end)
            else:
                kb = k
            gated = self.lockstep and closed
            # In lockstep the tick is computed while the others still work on the previous
            # sample when that is safe (SoleRun.may_compute_ahead); otherwise wait first.
            ahead = run.may_compute_ahead(k, self.latency)
            if gated and not ahead:
                self._lock_gate(T)
                if self.stop_requested:
                    break
            snaps, samples = run.compute(k, kb)
            self._flush_events()
            if gated and ahead:
                self._lock_gate(T)
                if self.stop_requested:
                    break
            for j in range(k, kb + 1):
                Tj = run.tick_time(j)
                if self.wall:
                    wait = Tj + self.offset - time.time()  # due at its stamp
                else:
                    wait = self.pacer.delay(Tj, time.monotonic())
                if wait > 0:
                    time.sleep(wait)  # real_time_factor pacing
                self._publish_tick(samples, j, Tj, snaps[j - k], last=(j == run.k_end))
                self._last_T = Tj
                if self.wall:
                    self._count_lag(time.time() - (Tj + self.offset))
            self.sim_total += (kb - k + 1) / CLOCK_RATE
            k = kb + 1
            if self._diag_due or time.monotonic() - self._last_diag >= self.diag_period:
                self._publish_diagnostics(self._last_T)
                self._spin_some(0.0)  # parameter services etc.

    def _begin_pass(self):
        """Record the pass (ROS time of its first tick, gait step, floor) for the run summary,
        and stamp this pass's slip onset on the truth."""
        meta = self.scenario.setup.meta
        self.onset = slip_onset_time(self.scenario.setup)
        self.m_truth.slip_onset_time = self._ros_t(self.onset) if self.onset >= 0 else -1.0
        rec = {"index": self.loops, "t0": self._ros_t(0.0), "t1": None}
        if self.scenario.type == "gait":
            rec.update(gait_step=meta.get("step_index"), floor=meta.get("floor"))
        self.passes.append(rec)
        del self.passes[:-100000]

    def _count_lag(self, lag: float):
        """clock wall: how late the tick went out after its stamp (counted, never hidden)."""
        L = self.lag
        L["ticks"] += 1
        L["now_s"] = lag
        if lag > L["max_s"]:
            L["max_s"] = lag
        if lag > self.lag_limit:
            L["lagging"] += 1

    # ------------------------------------------------------------------ publishing
    def _ros_t(self, t):
        return t + self.offset

    def _publish_tick(self, samples, k, T, snap, last):
        P = self.pubs
        if "clock" in P:
            s_to_stamp(self._ros_t(T), self.m_clock.clock)
            P["clock"].publish(self.m_clock)
            self.count["/clock"] += 1
        if "imu" in P:
            self._publish_imu(samples.imu(T, last, self.run.imu_latest))
        for sensor, pub, m, fill, topic in self.m_streams:
            for t, v in samples.take(sensor, T, last):
                s_to_stamp(self._ros_t(t), m.header.stamp)
                fill(m, v)
                pub.publish(m)
                self.count[topic] += 1
        if "p0" in P:
            for t, v in samples.take("pressure", T, last):
                for i in range(len(v)):
                    key = f"p{i}"
                    if key not in P:
                        break
                    m = self.m_press[i]
                    s_to_stamp(self._ros_t(t), m.header.stamp)
                    m.fluid_pressure = v[i]
                    P[key].publish(m)
                    self.count[f"bladder_{i}/pressure"] += 1
        for t, r in samples.truth(T, last):  # truth and valve state at this tick
            if "truth" in P:
                self._publish_truth(t, r)
            self._truth_row = r
        opened, empty, state, detail, last_seq, changed = snap
        if changed or k % VALVE_STATE_EVERY == 0 or last:
            self._publish_valve_state(T, opened, empty, state, detail, last_seq)
            if changed:
                self._diag_due = True

    def _publish_imu(self, samples):
        m = self.m_imu
        la, av, q = m.linear_acceleration, m.angular_velocity, m.orientation
        P = self.pubs["imu"]
        for t, a, w, o in samples:
            if a is not None:
                la.x, la.y, la.z = a
            if w is not None:
                av.x, av.y, av.z = w
            if o is not None:  # sole pitch about y (REP 103: + = toes down), roll = yaw = 0
                h = 0.5 * o[0]
                q.x, q.y, q.z, q.w = 0.0, math.sin(h), 0.0, math.cos(h)
            s_to_stamp(self._ros_t(t), m.header.stamp)
            P.publish(m)
            self.count["imu"] += 1

    def _publish_truth(self, t, r):
        m = self.m_truth
        OC = E.OC
        s_to_stamp(self._ros_t(t), m.header.stamp)
        m.m1_position[0], m.m1_position[1] = r[OC["x1"]], r[OC["y1"]]
        m.m1_velocity[0], m.m1_velocity[1] = r[OC["vx1"]], r[OC["vy1"]]
        m.m2_position[0], m.m2_position[1] = r[OC["x2"]], r[OC["y2"]]
        m.m2_velocity[0], m.m2_velocity[1] = r[OC["vx2"]], r[OC["vy2"]]
        m.gap = float(r[OC["gap"]])
        N = float(r[OC["normal_ground"]])
        m.normal_force_ground = N
        m.friction_force_ground = float(r[OC["friction_ground"]])
        m.normal_force_contact = float(r[OC["normal_inner"]])
        m.pressure[:] = r[OC["p0"] : OC["p0"] + 4]
        m.moles[:] = r[OC["n0"] : OC["n0"] + 4]
        stuck_g = bool(r[OC["locked_ground"]] > 0.5)
        m.stuck_ground = stuck_g
        m.stuck_inner = bool(r[OC["locked_inner"]] > 0.5)
        m.slipping = bool(N > 0.0 and not stuck_g and abs(r[OC["vx2"]]) > self.eps_slip)
        self.pubs["truth"].publish(m)
        self.count["truth"] += 1

    def _publish_valve_state(self, T, opened, empty, state, detail, last_seq):
        m = self.m_valve
        s_to_stamp(self._ros_t(T), m.header.stamp)
        m.last_sequence = int(last_seq)
        m.valve_open = opened
        m.bladder_empty = empty
        r = getattr(self, "_truth_row", None)
        OC = E.OC
        p_atm = self.scenario.setup.params.air.atmospheric_pressure
        for i in range(MAX_BLADDERS):
            if r is not None:
                m.open_fraction[i] = r[OC[f"valve{i}"]]
                m.pressure[i] = r[OC[f"p{i}"]]
            else:
                m.open_fraction[i] = 0.0
                m.pressure[i] = p_atm
        m.state = state
        m.detail = detail
        self.pubs["valve_state"].publish(m)
        self.count["valve_state"] += 1

    # ------------------------------------------------------------------ reports
    def _publish_diagnostics(self, T):
        """Two statuses: simulation and firmware. Level WARN when something went wrong since
        the previous report (lockstep timeout, real-time overrun; refusal, deadline miss),
        else OK; the values carry the totals."""
        self._diag_due = False
        self._last_diag = time.monotonic()
        fw, lock = self.fw, self.lock
        lag = getattr(self, "lag", {"ticks": 0, "lagging": 0, "max_s": 0.0, "now_s": 0.0})
        now = (
            len(lock.timeouts),
            self.pacer.overruns,
            fw.refused,
            len(fw.misses),
            lag["lagging"],
        )
        prev = getattr(self, "_diag_prev", (0, 0, 0, 0, 0))
        self._diag_prev = now
        new_timeouts, new_overruns, new_refused, new_misses, new_lagging = (
            a - b for a, b in zip(now, prev)
        )
        wall = max(time.monotonic() - getattr(self, "wall0", time.monotonic()), 1e-9)
        fq = self.node.get_fully_qualified_name()
        message = (
            f"{self.status}: {self.scenario.name} at {T:.3f} s"
            + (f"; {new_timeouts} new lockstep timeout(s)" if new_timeouts else "")
            + (f"; {new_overruns} new real-time overrun(s)" if new_overruns else "")
            + (
                f"; {new_lagging} tick(s) more than {self.lag_limit:g} s behind the wall clock"
                if new_lagging
                else ""
            )
        )
        vals = {
            "scenario": self.scenario.name,
            "sim_time": f"{T:.6f}",
            "ros_time": f"{self._ros_t(T):.6f}",
            "loops": self.loops,
            "real_time_factor_target": self.rtf,
            "real_time_factor_achieved": f"{self.sim_total / wall:.3f}",
            "lockstep": self.lockstep,
            "lockstep_active_topics": ",".join(lock.active_names()) or "none",
            "lockstep_waits": lock.waits,
            "lockstep_timeouts": len(lock.timeouts),
            "realtime_overruns": self.pacer.overruns,
            "clock": "wall" if self.wall else "sim",
            "lag_now_s": f"{lag['now_s']:.6f}",
            "lag_max_s": f"{lag['max_s']:.6f}",
            "lagging_ticks": lag["lagging"],
        }
        sim = diagnostic_status(
            f"{fq}: simulation",
            1 if new_timeouts or new_overruns or new_lagging else 0,
            message,
            vals,
        )
        fws = diagnostic_status(
            f"{fq}: firmware", 1 if new_refused or new_misses else 0, *fw.status()
        )
        self.pubs["diag"].publish(diagnostic_array(s_to_stamp(self._ros_t(T)), [sim, fws]))
        self.count["/diagnostics"] += 1

    def summary(self) -> dict:
        wall = getattr(self, "wall_run", None) or max(time.monotonic() - self.wall0, 1e-9)
        return jsonable(
            {
                "node": NODE_NAME,
                "scenario": self.scenario.name,
                "type": self.scenario.type,
                "source": str(self.scenario_path),
                "seed": self.scenario.seed,
                "duration_s": self.scenario.duration,
                "sim_time_s": self.sim_total,
                "wall_time_s": wall,
                "real_time_factor_target": self.rtf,
                "real_time_factor_achieved": self.sim_total / wall if wall > 0 else None,
                "completed": self.completed,
                "interrupted": not self.completed,
                "loops_completed": self.loops,
                "time_offset_s": self.time_offset,
                "firmware_latency_s": self.latency,
                "scenario_valves": self.scenario_valves,
                "fired_at_s": self.fw.fired_at,
                "valve_commands": self.fw.summary(),
                "deadline_misses": self.fw.misses_summary(),
                "lockstep": {"enabled": self.lockstep, **self.lock.summary()},
                "realtime_overruns": self.pacer.overruns,
                "clock": "wall" if self.wall else "sim",
                "lag": {"limit_s": self.lag_limit, **getattr(self, "lag", {})},
                "command_latency_s": list(getattr(self, "command_latency", [])),
                "passes": list(getattr(self, "passes", [])),
                "walk": {
                    "floors": self.walk_floors,
                    "gait_step": self.scenario.setup.meta.get("step_index"),
                },
                "published": dict(self.count),
                "sensors": list(self.run.bank.names),
                "sole": params_to_dict(self.scenario.setup.params),
            }
        )

    def _publish_summary(self):
        s = self.summary()
        msg = RunSummary()
        msg.header.stamp = s_to_stamp(self._ros_t(self._last_T))
        msg.json = json.dumps(s)
        self.pubs["summary"].publish(msg)
        self.count[f"{NODE_NAME}/run_summary"] += 1
        vc = s["valve_commands"]
        rtf = s["real_time_factor_achieved"] or 0.0
        self.log.info(
            f"run summary: {s['scenario']} {s['sim_time_s']:.3f} s sim in "
            f"{s['wall_time_s']:.3f} s wall (x{rtf:.2f}); "
            f"valve commands {vc['received']} received, {vc['applied']} applied, "
            f"{vc['refused']} refused; {s['deadline_misses']['count']} deadline "
            f"miss(es); {s['lockstep']['timeouts']} lockstep timeout(s)"
        )

    def _wait_acked(self, timeout=2.0):
        """Let reliable subscribers receive the last messages (summary, valve state, truth)."""
        end = time.monotonic() + timeout
        for key in ("summary", "valve_state", "diag", "truth"):
            pub = self.pubs.get(key)
            left = end - time.monotonic()
            if pub is None or left <= 0 or pub.get_subscription_count() == 0:
                continue
            try:
                pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass

    def destroy(self):
        try:
            self.executor.shutdown(timeout_sec=0.5)
        except Exception:  # noqa: BLE001
            pass
        self.node.destroy_node()


def main(argv=None):
    """Entry point; SIGINT/SIGTERM end the run (summary published), exit 0; 2 on an invalid
    configuration (a bad parameter or scenario, named in the log)."""
    return run_node(SolePlantNode, argv, NODE_NAME, config_errors=(ParameterError,))


if __name__ == "__main__":
    sys.exit(main())
