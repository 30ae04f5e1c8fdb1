"""Node plumbing shared by every SlipSole node: stamps, parameters, QoS, diagnostics, main().

Parameters: every node declares its parameters from its dataclasses with
:func:`declare_config` (descriptors with range, unit and description from
``slipsole_common.schema``) and reads them back into a validated instance.

Kept here once so that the nodes stay thin and alike: each node only converts messages into
calls of its package's ROS-free core and back. (The JSON conversion the nodes and tools share
is ROS-free: ``slipsole_common.jsonutil``.)
"""

from __future__ import annotations

import array
import math
import os
import signal
import sys
import threading

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions

from slipsole_common import schema
from slipsole_common.schema import ParameterError

SENSOR_QOS = qos_profile_sensor_data  # sensor streams: best effort, volatile, depth 5


def sensor_subscription_qos(depth: int = 100) -> QoSProfile:
    """The sensor-data QoS (best effort, volatile) with a deeper reader history: a 1 kHz
    stream must survive a few ms of executor stall without the reader dropping samples."""
    return QoSProfile(
        depth=depth,
        reliability=qos_profile_sensor_data.reliability,
        durability=qos_profile_sensor_data.durability,
        history=qos_profile_sensor_data.history,
    )


def reliable(depth: int = 10) -> QoSProfile:
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def best_effort(depth: int = 1) -> QoSProfile:
    """Best effort, volatile (e.g. /clock, whose depth is the writer's history)."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)


def latched(depth: int = 10) -> QoSProfile:
    """Reliable, transient local: late joiners still get the last ``depth`` messages."""
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def stamp_to_s(stamp) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def checked_stamp_to_s(stamp) -> float | None:
    """builtin_interfaces/Time -> seconds, or None if malformed (nanosec out of range)."""
    if not 0 <= stamp.nanosec < 1_000_000_000:
        return None
    return stamp_to_s(stamp)


def s_to_stamp(t, out=None) -> TimeMsg:
    """Seconds -> builtin_interfaces/Time (zero time for None or a non-finite value), written
    into ``out`` (e.g. a pre-filled message's header.stamp) when given."""
    out = TimeMsg() if out is None else out
    if t is None or not math.isfinite(t):
        out.sec, out.nanosec = 0, 0
    else:
        out.sec, out.nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return out


def parameter_descriptor(entry: schema.Entry, read_only: bool = True) -> ParameterDescriptor:
    """The ROS parameter descriptor of one schema entry: its description (with the unit),
    a FloatingPointRange / IntegerRange when both bounds are set (ROS ranges are closed: an
    open bound is enforced by the schema when the value is read back), and the allowed values
    as text in ``additional_constraints``."""
    text = f"{entry.desc} [{entry.unit}]" if entry.unit else entry.desc
    d = ParameterDescriptor(name=entry.name, description=text, read_only=read_only)
    sp = entry.spec
    if entry.range:
        d.additional_constraints = entry.range + (
            f" {entry.unit}" if entry.unit and sp.choices is None else ""
        )
    if sp.lo is not None and sp.hi is not None and sp.choices is None:
        if entry.kind == "float":
            d.floating_point_range = [
                FloatingPointRange(from_value=float(sp.lo), to_value=float(sp.hi), step=0.0)
            ]
        elif entry.kind == "int":
            d.integer_range = [
                IntegerRange(
                    from_value=int(math.ceil(sp.lo)), to_value=int(math.floor(sp.hi)), step=1
                )
            ]
    return d


_ROS_KINDS = ("float", "int", "bool", "str", "str_list")


def _ros_default(entry: schema.Entry):
    """The value to declare (an empty string list declares the type only)."""
    if entry.kind == "str_list":
        return list(entry.default) if entry.default else Parameter.Type.STRING_ARRAY
    return entry.default


def declare_config(node, base, prefix: str = "", path: str | None = None):
    """Declare one ROS parameter per leaf field of dataclass instance ``base`` (names
    ``prefix.section.field``; defaults = ``base``'s values; descriptors from the schema,
    read-only) and read them back into a new, validated instance of its class.

    Fields of a type a ROS parameter cannot hold (pairs, per-channel lists) keep ``base``'s
    value. Errors (wrong type, out of the descriptor's range, out of the schema's range) are
    ParameterErrors naming the parameter."""
    names = []
    for e in schema.entries(base, prefix):
        if e.kind not in _ROS_KINDS:
            continue
        try:
            node.declare_parameter(e.name, _ros_default(e), parameter_descriptor(e))
        except InvalidParameterTypeException as exc:
            hint = " (write a decimal point, e.g. 70.0)" if e.kind == "float" else ""
            raise ParameterError(
                e.name, f"wrong parameter type: expected {e.type_name}{hint} ({exc})"
            ) from None
        except InvalidParameterValueException as exc:
            raise ParameterError(e.name, f"invalid value, allowed {e.range}: {exc}") from None
        names.append(e.name)
    return read_config(node, base, names, prefix, path)


def read_config(node, base, names, prefix: str = "", path: str | None = None):
    """The declared parameters ``names`` (dotted, with ``prefix``) read back into a copy of
    ``base``, validated by the schema (errors name ``path`` or ``prefix``)."""
    data = {}
    for name in names:
        try:
            value = node.get_parameter(name).value
        except ParameterUninitializedException:  # a typed parameter without a value
            value = None
        if isinstance(value, array.array):
            value = list(value)
        data[name[len(prefix) + 1 :] if prefix else name] = value
    return schema.from_dict(base, schema.unflatten(data), prefix if path is None else path)


def known_parameters(*configs) -> set:
    """The parameter names of a node that declares ``configs`` ((base, prefix) pairs)."""
    return {e.name for base, prefix in configs for e in schema.entries(base, prefix)}


_LEVELS = {
    0: DiagnosticStatus.OK,
    1: DiagnosticStatus.WARN,
    2: DiagnosticStatus.ERROR,
    "ok": DiagnosticStatus.OK,
    "warn": DiagnosticStatus.WARN,
    "error": DiagnosticStatus.ERROR,
}


def diagnostic_status(
    name: str, level, message: str, values=(), hardware_id: str = "slipsole"
) -> DiagnosticStatus:
    """One DiagnosticStatus. ``level``: 0/1/2, 'ok'/'warn'/'error' or a DiagnosticStatus level;
    ``values``: a mapping or (key, value) pairs, written as strings."""
    if not isinstance(level, bytes):
        level = _LEVELS[level]
    items = values.items() if hasattr(values, "items") else values
    st = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in items]
    return st


def diagnostic_array(stamp, statuses) -> DiagnosticArray:
    """A /diagnostics message: the statuses, stamped ``stamp`` (builtin_interfaces/Time)."""
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    arr.status = list(statuses)
    return arr


class Diagnostics:
    """Publishes one DiagnosticStatus for its node on /diagnostics, periodically (steady
    clock) and whenever ``update`` sees the level or message change."""

    def __init__(self, node, what: str, period: float = 1.0):
        self.node = node
        self.name = f"{node.get_fully_qualified_name()}: {what}"
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._last = (0, "starting", ())
        self._key = None
        node.create_timer(period, self._tick, clock=self._steady)

    def update(self, level: int, message: str, values=()):
        self._last = (level, message, tuple(values))
        key = (level, message)
        if key != self._key:
            self.publish()

    def _tick(self):
        self.publish()

    def publish(self):
        level, message, values = self._last
        self._key = (level, message)
        self.pub.publish(
            diagnostic_array(
                self.node.get_clock().now().to_msg(),
                [diagnostic_status(self.name, level, message, values)],
            )
        )


class StopRequest(threading.Event):
    """Set by SIGINT/SIGTERM (see :func:`stop_on_signals`): the spin loop ends between
    callbacks (a KeyboardInterrupt raised inside the executor would abandon its work
    mid-callback). A threading.Event, so a worker thread can wait on it too."""

    def __call__(self, signum, frame):
        self.set()

    @property
    def requested(self) -> bool:
        return self.is_set()


def stop_on_signals() -> StopRequest:
    """A StopRequest installed as the SIGINT and SIGTERM handler (rclpy's own handlers are
    not installed: rclpy.init with SignalHandlerOptions.NO)."""
    stop = StopRequest()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    return stop


EXECUTOR_ENV = "SLIPSOLE_EXECUTOR"
EXECUTORS = ("events", "single")


def make_executor(kind: str | None = None, context=None):
    """The executor the nodes spin in: ``events`` (rclpy's experimental EventsExecutor, the
    default) or ``single`` (SingleThreadedExecutor); ``kind`` None reads $SLIPSOLE_EXECUTOR.

    Why events: on this 2-core machine it takes 198 us of CPU per received and republished
    Imu where the single-threaded executor takes 554 us (side by side, a 2 kHz stream: the
    single one also lost 1,718 of 5,200 messages, the events one none), and the live graph
    is CPU-bound (the soak, both executors: docs/graph.md). Neither executor orders the
    callbacks of different topics as a graph would not either (the events executor, on its
    first spin, takes one topic's whole backlog before the next one's): the nodes merge
    their inputs by stamp and do not depend on it."""
    kind = kind or os.environ.get(EXECUTOR_ENV) or "events"
    if kind not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={kind!r}: one of {', '.join(EXECUTORS)}")
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def run_node(factory, argv=None, name="node", config_errors=()) -> int:
    """rclpy.init, build the node, spin; SIGINT/SIGTERM end it cleanly with exit code 0.

    On a stop request the node's ``on_shutdown()`` (if it has one) runs before it is
    destroyed, so it can flush pending work. A node may end the run itself by setting
    ``node.done = True`` (and ``node.exit_code``). A failure while building the node (a bad
    parameter, a malformed file) is reported in one line, without a traceback, exit code 1;
    an exception of one of the ``config_errors`` types is an invalid configuration, exit
    code 2.

    A node that runs its own loop instead of the executor's (the plant) has
    ``execute(stop) -> exit code``, which must return soon after ``stop`` is set; such an
    object may own its rclpy Node as ``.node`` and have its own ``destroy()``.
    """
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = stop_on_signals()
    executor = make_executor()
    node = None
    code = 0
    try:
        node = factory()
        execute = getattr(node, "execute", None)
        if execute is not None:
            code = execute(stop)
        else:
            executor.add_node(node)
            while not stop.is_set() and rclpy.ok() and not getattr(node, "done", False):
                executor.spin_once(timeout_sec=0.05)
            hook = getattr(node, "on_shutdown", None)
            if hook is not None:
                hook()
            code = getattr(node, "exit_code", 0)
    except ExternalShutdownException:
        pass
    except Exception as exc:  # noqa: BLE001 - report why, no traceback
        config = isinstance(exc, tuple(config_errors))
        text = f"{name}: invalid configuration: {exc}" if config else f"{name}: {exc}"
        if node is not None:
            getattr(node, "node", node).get_logger().fatal(text)
        elif config:
            rclpy.logging.get_logger(name).fatal(text)
        else:
            print(f"{name}: {type(exc).__name__}: {exc}", file=sys.stderr)
        code = 2 if config else 1
    finally:
        executor.shutdown()
        if node is not None:
            destroy = getattr(node, "destroy", None)
            if destroy is not None:
                destroy()
            else:
                node.destroy_node()
        rclpy.try_shutdown()
    return code
