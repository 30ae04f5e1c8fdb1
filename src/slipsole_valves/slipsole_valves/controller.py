"""Valve controller core: when to vent the bladders (ROS-free, plain Python, SI units).

The ``valve_controller`` node is a thin rclpy wrapper around ``ValveController``;
bag replay and batch evaluation drive the same class with the same calls. It
sees only what a real sole's controller could see: the detector's slip state
and the firmware's valve state. It never imports slipsole_sim and never sees
ground truth.

State machine (values are the ``slipsole_msgs/ValveState`` constants)
---------------------------------------------------------------------
IDLE       started armed, no valid slip state accepted yet; the watchdog starts
           with the first accepted one (so start-up order does not matter).
ARMED      ready: fires on the first valid slip state with slipping, in_stance,
           confidence >= min_confidence and estimated_normal_force >=
           load_fraction * body weight ("most of the user's weight on the
           slipping foot", thesis ch. 4, Fig. 4.18 discussion).
FIRED      the open command was sent (one per stance). The close command
           follows on the first slip state out of stance or when
           open_duration has elapsed since firing, whichever comes first.
REFILLING  valves closed; waiting to re-arm. Re-arm = the foot has been out of
           stance at least once since firing AND the bladders are refilled:
           the firmware reported a bladder empty after firing and then all
           four not empty; if it never reported one empty (no valve_state),
           refill_time after the close stands in for the report.
SAFE       no valid slip state for detector_timeout (node clock), counted from the
           first slip state received: verdicts that all arrive older than stale_limit
           (a detector or a sole that cannot keep up) are as good as none. SAFE never
           sends any command (neither open nor close): the valves are left as
           the firmware has them. Recovery: recovery_count consecutive valid
           slip states (a rejected one restarts the count) return to the
           state the machine would otherwise be in; a firing latched before
           the fault still needs its swing and refill.
DISARMED   arm(False); sends no command, like SAFE. arm(True) returns to the
           underlying state (the once-per-stance latch is kept).
Priority when several hold: SAFE > DISARMED > IDLE/ARMED/FIRED/REFILLING.

Start-up: before the node clock has run at all (sim time before the first /clock,
``now_s`` None) inputs wait: never acted on, counted in ``before_clock`` per input,
not rejections (no warning: the graph is starting).

Input hygiene: a slip state is rejected (counted per reason, last reason kept,
never acted on) when the clock stopped after it ran (``now_s`` None again), any numeric
field is NaN/inf, the confidence is outside [0, 1], the frame is not
``sole_frame``, the stamp is more than ``max_future`` ahead of the clock, more
than ``stale_limit`` behind it, or not after the last accepted stamp. Valve
states get the same time checks (prefix ``valve_state/``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

from slipsole_common import schema
from slipsole_common.schema import param

__all__ = [
    "ALL_BLADDERS",
    "G",
    "N_BLADDERS",
    "NODE_ONLY_PARAMETERS",
    "Command",
    "ControllerConfig",
    "ControllerNodeConfig",
    "Health",
    "State",
    "ValveController",
]

#: m/s^2, standard gravity (body weight from body mass).
G = 9.80665
N_BLADDERS = 4
ALL_BLADDERS = (1 << N_BLADDERS) - 1


class State:
    """Controller states; the values are those of slipsole_msgs/ValveState."""

    IDLE = 0
    ARMED = 1
    FIRED = 2
    REFILLING = 3
    SAFE = 4
    DISARMED = 5
    NAMES = {0: "IDLE", 1: "ARMED", 2: "FIRED", 3: "REFILLING", 4: "SAFE", 5: "DISARMED"}

    @classmethod
    def name(cls, value: int) -> str:
        return cls.NAMES.get(value, f"UNKNOWN({value})")


@dataclass(frozen=True)
class ControllerConfig:
    """Typed controller configuration (SI units): the valve_controller node's parameters.

    Each field carries its unit, range and meaning (``slipsole_common.schema``); the node
    declares its parameters from them and the same checks refuse bad YAML or direct use.
    """

    body_mass: float = param(
        70.0,
        unit="kg",
        lo=1.0,
        hi=500.0,
        desc="user body mass; body weight = body_mass * 9.80665 unless body_weight > 0",
    )
    body_weight: float = param(
        0.0, unit="N", lo=0.0, hi=5000.0, desc="user body weight; 0 = derive it from body_mass"
    )
    load_fraction: float = param(
        0.6,
        lo=0.0,
        hi=2.0,
        desc="fire only while estimated_normal_force >= load_fraction * body weight",
    )
    min_confidence: float = param(
        0.5, lo=0.0, hi=1.0, desc="fire only while the slip state confidence is at least this"
    )
    stale_limit: float = param(
        0.05,
        unit="s",
        lo=0.0,
        hi=10.0,
        desc="reject input stamped more than this before the node clock",
    )
    max_future: float = param(
        0.05,
        unit="s",
        lo=0.0,
        hi=10.0,
        desc="reject input stamped more than this after the node clock",
    )
    detector_timeout: float = param(
        0.2,
        unit="s",
        lo=0.001,
        hi=60.0,
        desc="no valid slip_state for this long on the node clock -> SAFE",
    )
    recovery_count: int = param(
        10, lo=1, hi=100000, desc="consecutive valid slip states that end SAFE"
    )
    open_duration: float = param(
        0.5,
        unit="s",
        lo=0.001,
        hi=60.0,
        desc="valves are closed this long after firing at the latest "
        "(earlier on the first slip state out of stance)",
    )
    refill_time: float = param(
        0.5,
        unit="s",
        lo=0.0,
        hi=60.0,
        desc="after the close: stands in for the refill report when the "
        "firmware never reported a bladder empty",
    )
    bladder_mask: int = param(
        ALL_BLADDERS, lo=1, hi=ALL_BLADDERS, desc="bladders to vent on a slip, bit i = bladder i"
    )
    armed_on_start: bool = param(True, desc="start armed (true) or DISARMED (false)")
    sole_frame: str = param("sole_link", nonempty=True, desc="required frame_id of slip_state")
    warn_hold: float = param(
        1.0,
        unit="s",
        lo=0.0,
        hi=60.0,
        desc="diagnostics stay WARN this long after a rejected input",
    )

    def __post_init__(self):
        self.validate()

    @property
    def weight(self) -> float:
        """N, the body weight the load rule uses."""
        return self.body_weight if self.body_weight > 0.0 else self.body_mass * G

    @property
    def fire_threshold(self) -> float:
        """N, the minimum estimated normal force for firing."""
        return self.load_fraction * self.weight

    def validate(self):
        """Raise ValueError (ParameterError) naming the first field of the wrong type or out of
        range."""
        schema.validate(self)

    @classmethod
    def from_mapping(cls, mapping: Mapping) -> ControllerConfig:
        """Config from a dict, e.g. the ``ros__parameters`` of a node YAML; unknown keys raise.

        Integer values are accepted for float fields (YAML ``1`` for ``1.0``); the node's own
        parameters (``NODE_ONLY_PARAMETERS``) are skipped.
        """
        return schema.from_dict(cls, dict(mapping), ignore=NODE_ONLY_PARAMETERS)

    def to_dict(self):
        return asdict(self)


@dataclass(frozen=True)
class ControllerNodeConfig:
    """The valve_controller node's own parameters (besides :class:`ControllerConfig`)."""

    watchdog_period: float = param(
        0.02,
        unit="s",
        lo=0.001,
        hi=1.0,
        desc="watchdog timer period on the node clock (detector timeout, timed close)",
    )
    diagnostics_period: float = param(
        1.0, unit="s", lo=0.05, hi=60.0, desc="/diagnostics period on the steady clock"
    )


#: Parameters of the node that are not controller configuration (ignored by from_mapping).
NODE_ONLY_PARAMETERS = ("use_sim_time",) + tuple(f.name for f in fields(ControllerNodeConfig))


@dataclass(frozen=True)
class Command:
    """A valve command: stamp (s) = stamp of the input that caused it."""

    sequence: int
    bladder_mask: int
    open: bool
    reason: str
    stamp: float


@dataclass(frozen=True)
class Health:
    """Health for /diagnostics: level 0 OK, 1 WARN, 2 ERROR; values are strings."""

    level: int
    message: str
    values: tuple[tuple[str, str], ...]

    OK, WARN, ERROR = 0, 1, 2


def _clock(now_s):
    """The node clock as a float, or None if it is not running (None, NaN, not a number)."""
    try:
        now_s = float(now_s)
    except (TypeError, ValueError):
        return None
    return now_s if _isfinite(now_s) else None


def _finite(*values) -> bool:
    try:
        return all(math.isfinite(float(v)) for v in values)
    except (TypeError, ValueError):
        return False


_READY, _FIRED, _REFILLING = "ready", "fired", "refilling"
_PHASE_STATE = {_READY: State.ARMED, _FIRED: State.FIRED, _REFILLING: State.REFILLING}
_isfinite = math.isfinite


class ValveController:
    """The state machine; feed it with on_slip_state / on_valve_state / tick / arm (times in s).

    ``now_s`` is the node clock (sim time under use_sim_time), None while that
    clock is not running yet. Every call that may act returns an optional
    ``Command``; ``last_outcome`` says what became of the last slip state.
    """

    def __init__(self, config: ControllerConfig | None = None):
        self.config = config or ControllerConfig()
        self._armed = bool(self.config.armed_on_start)
        self._fed = False  # a slip state was accepted at least once
        self._fault = False  # SAFE by the watchdog
        self._recovery_left = 0
        self._phase = _READY
        # node time of the last accepted slip state (or the first one)
        self._watch_ref: float | None = None
        self._last_stamp: float | None = None  # last accepted slip state stamp
        self._last_valve_stamp: float | None = None
        self._sequence = 0
        # firing latch
        self._fire_now = None
        self._fire_stamp = None
        self._close_now = None
        self._swing_seen = False
        self._empty_seen = False
        self._refilled_seen = False
        # observations
        self._valve_open = [False] * N_BLADDERS  # as last commanded by us
        self._bladder_empty = [False] * N_BLADDERS  # as last reported by the firmware
        self._applied_sequence: int | None = None
        self._last_now = None
        # counters
        self.accepted = 0
        self.firings = 0
        self.commands = 0
        self.faults = 0
        self.rejections: dict[str, int] = {}
        self.before_clock = {"slip_state": 0, "valve_state": 0}  # inputs before any clock
        self.last_rejection = ""
        self.last_rejection_detail = ""
        self._last_rejection_now = None
        self._outcome: str | int = "nothing processed yet"  # or a state (int): 'accepted; <state>'
        self._rejected_count = 0
        # (now_s, text) of state changes, newest last, bounded
        self.events: list[tuple[float, str]] = []

    # ------------------------------------------------------------ state
    @property
    def state(self) -> int:
        if self._fault:
            return State.SAFE
        if not self._armed:
            return State.DISARMED
        if not self._fed:
            return State.IDLE
        return _PHASE_STATE[self._phase]

    @property
    def last_outcome(self) -> str:
        """What became of the last slip state (accepted and the state then, sent, rejected)."""
        out = self._outcome
        return f"accepted; {State.name(out)}" if isinstance(out, int) else out

    @last_outcome.setter
    def last_outcome(self, text: str):
        self._outcome = str(text)

    @property
    def state_name(self) -> str:
        return State.name(self.state)

    @property
    def active(self) -> bool:
        """True when commands may be sent (not SAFE, not DISARMED)."""
        return self._armed and not self._fault

    @property
    def sequence(self) -> int:
        """Sequence number of the last command (0 = none yet)."""
        return self._sequence

    @property
    def valve_open(self):
        return list(self._valve_open)

    @property
    def bladder_empty(self):
        return list(self._bladder_empty)

    @property
    def rejected_total(self) -> int:
        return self._rejected_count

    def _event(self, now, text):
        self.events.append((now, text))
        del self.events[:-100]

    def _reject(self, reason, detail, now):
        self.rejections[reason] = self.rejections.get(reason, 0) + 1
        self._rejected_count += 1
        self.last_rejection = reason
        self.last_rejection_detail = detail
        self._last_rejection_now = now if now is not None else self._last_now
        return None

    # ------------------------------------------------------------ checks
    def _time_check(self, prefix, stamp, last, now):
        """Reason and detail if stamp fails the clock/order checks, else None."""
        if now is None:
            return f"{prefix}/no_clock", "the node clock stopped (no /clock) after it ran"
        if stamp > now + self.config.max_future:
            return (
                f"{prefix}/future",
                f"stamp {stamp:.6f} s is {stamp - now:.6f} s after the "
                f"clock (max_future {self.config.max_future} s)",
            )
        if now - stamp > self.config.stale_limit:
            return (
                f"{prefix}/stale",
                f"stamp {stamp:.6f} s is {now - stamp:.6f} s old "
                f"(stale_limit {self.config.stale_limit} s)",
            )
        if last is not None and stamp <= last:
            return (
                f"{prefix}/out_of_order",
                f"stamp {stamp:.6f} s is not after the last accepted {last:.6f} s",
            )
        return None

    def _watchdog(self, now):
        if self._watch_ref is None:  # armed by the first slip state received
            return
        if not self._fault and now - self._watch_ref > self.config.detector_timeout:
            self._fault = True
            self.faults += 1
            self._recovery_left = self.config.recovery_count
            self._event(
                now,
                f"no valid slip_state for {now - self._watch_ref:.3f} s "
                f"(detector_timeout {self.config.detector_timeout} s)",
            )

    # ------------------------------------------------------------ inputs
    def on_slip_state(
        self,
        stamp_s,
        slipping,
        confidence,
        in_stance,
        estimated_normal_force,
        slip_velocity,
        frame_id,
        now_s,
        *,
        slip_distance=0.0,
    ) -> Command | None:
        """Process one slip state; the open (or a pending close) command it causes, if any."""
        now_s = _clock(now_s)
        if now_s is not None:
            self._last_now = now_s
            if self._watch_ref is None:  # the first slip state, valid or not, starts it
                self._watch_ref = now_s
            self._watchdog(now_s)
        elif self._last_now is None:
            self.before_clock["slip_state"] += 1
            self.last_outcome = "waiting for the first clock: not acted on"
            return None
        bad = self._check_slip_state(
            stamp_s,
            confidence,
            estimated_normal_force,
            slip_velocity,
            slip_distance,
            frame_id,
            now_s,
        )
        if bad is not None:
            reason, detail = bad
            self._reject(reason, detail, now_s)
            if self._fault and self._recovery_left < self.config.recovery_count:
                self._recovery_left = self.config.recovery_count  # recovery restarts
            self.last_outcome = f"rejected {reason}: {detail}"
            return None

        stamp = float(stamp_s)
        self._last_stamp = stamp
        self._watch_ref = now_s
        self.accepted += 1
        self._fed = True
        if self._fault:
            self._recovery_left -= 1
            if self._recovery_left <= 0:
                self._fault = False
                self._event(
                    now_s,
                    f"recovered from SAFE after {self.config.recovery_count} valid slip states",
                )
        if not in_stance and self._phase in (_FIRED, _REFILLING):
            self._swing_seen = True

        cmd = self._advance(now_s, stamp)
        if cmd is None and self._should_fire(
            slipping, confidence, in_stance, estimated_normal_force
        ):
            cmd = self._fire(now_s, stamp, confidence, estimated_normal_force, slip_velocity)
        if cmd is not None:
            self.last_outcome = (
                f"accepted; sent seq {cmd.sequence} {'open' if cmd.open else 'close'}: {cmd.reason}"
            )
        else:
            self._outcome = self.state
        return cmd

    def _check_slip_state(self, stamp, confidence, force, velocity, distance, frame_id, now):
        try:  # the common case first: five finite floats, in range, the sole frame, in time
            if (
                _isfinite(stamp)
                and _isfinite(force)
                and _isfinite(velocity)
                and _isfinite(distance)
                and 0.0 <= confidence <= 1.0
                and frame_id == self.config.sole_frame
            ):
                return self._time_check("slip_state", float(stamp), self._last_stamp, now)
        except TypeError:
            pass
        values = {
            "stamp": stamp,
            "confidence": confidence,
            "estimated_normal_force": force,
            "slip_velocity": velocity,
            "slip_distance": distance,
        }
        for name, value in values.items():
            if not _finite(value):
                return "slip_state/nan", f"{name} is {value!r}"
        if not 0.0 <= float(confidence) <= 1.0:
            return "slip_state/range", f"confidence {float(confidence)!r} is outside [0, 1]"
        if frame_id != self.config.sole_frame:
            return (
                "slip_state/frame",
                f"frame_id {frame_id!r} is not the sole frame {self.config.sole_frame!r}",
            )
        return self._time_check("slip_state", float(stamp), self._last_stamp, now)

    def on_valve_state(
        self, stamp_s, last_sequence, valve_open, open_fraction, bladder_empty, pressure, now_s
    ) -> Command | None:
        """Process one firmware valve state (refill tracking); never causes an open command."""
        now_s = _clock(now_s)
        if now_s is not None:
            self._last_now = now_s
        elif self._last_now is None:
            self.before_clock["valve_state"] += 1
            return None
        bad = self._check_valve_state(
            stamp_s, valve_open, open_fraction, bladder_empty, pressure, now_s
        )
        if bad is not None:
            reason, detail = bad
            return self._reject(reason, detail, now_s)
        self._last_valve_stamp = float(stamp_s)
        self._applied_sequence = int(last_sequence)
        self._bladder_empty = [bool(x) for x in bladder_empty]
        if self._phase in (_FIRED, _REFILLING):
            if any(self._bladder_empty):
                self._empty_seen = True
            elif self._empty_seen and self._phase == _REFILLING:
                self._refilled_seen = True
        return self._advance(now_s, float(stamp_s)) if self._phase == _REFILLING else None

    def _check_valve_state(self, stamp, valve_open, open_fraction, bladder_empty, pressure, now):
        for name, seq in (
            ("valve_open", valve_open),
            ("open_fraction", open_fraction),
            ("bladder_empty", bladder_empty),
            ("pressure", pressure),
        ):
            if len(seq) != N_BLADDERS:
                return "valve_state/size", f"{name} has {len(seq)} entries, not {N_BLADDERS}"
        if not _finite(stamp):
            return "valve_state/nan", f"stamp is {stamp!r}"
        for name, seq in (("open_fraction", open_fraction), ("pressure", pressure)):
            for i, value in enumerate(seq):
                if not _finite(value):
                    return "valve_state/nan", f"{name}[{i}] is {value!r}"
        return self._time_check("valve_state", float(stamp), self._last_valve_stamp, now)

    def tick(self, now_s) -> Command | None:
        """Watchdog and timed close, called periodically on the node clock."""
        if now_s is None or not _finite(now_s):
            return None
        now_s = float(now_s)
        self._last_now = now_s
        self._watchdog(now_s)
        return self._advance(now_s, now_s)

    def arm(self, enable: bool) -> tuple[bool, str]:
        """Arm (True) or disarm (False); returns (success, message) for std_srvs/SetBool."""
        enable = bool(enable)
        if enable == self._armed:
            return True, f"already {'armed' if enable else 'disarmed'} ({self.state_name})"
        self._armed = enable
        self._event(self._last_now, "armed" if enable else "disarmed")
        if not enable:
            return True, "disarmed: the controller sends no valve command until armed"
        note = ""
        if self._fault:
            note = f"; SAFE until {self._recovery_left} more valid slip states arrive"
        elif self._phase != _READY:
            note = f"; {self.state_name}: waits for swing and refill before it can fire"
        return True, f"armed ({self.state_name}){note}"

    # ------------------------------------------------------------ actions
    def _should_fire(self, slipping, confidence, in_stance, force):
        c = self.config
        return (
            self.active
            and self._phase == _READY
            and bool(slipping)
            and bool(in_stance)
            and float(confidence) >= c.min_confidence
            and float(force) >= c.fire_threshold
        )

    def _command(self, open_, reason, stamp):
        # after the firmware's last applied one: a restarted controller is not refused as
        # out of sequence by a sole that already applied commands of its predecessor
        self._sequence = max(self._sequence, self._applied_sequence or 0) + 1
        self.commands += 1
        mask = self.config.bladder_mask
        for i in range(N_BLADDERS):
            if mask & (1 << i):
                self._valve_open[i] = open_
        return Command(self._sequence, mask, open_, reason, stamp)

    def _fire(self, now, stamp, confidence, force, velocity):
        self._phase = _FIRED
        self._fire_now, self._fire_stamp = now, stamp
        self._close_now = None
        self._swing_seen = self._empty_seen = self._refilled_seen = False
        self.firings += 1
        reason = (
            f"slip: v={float(velocity):.3f} m/s, F_N={float(force):.1f} N >= "
            f"{self.config.fire_threshold:.1f} N, confidence {float(confidence):.2f}"
        )
        self._event(now, f"FIRED at stamp {stamp:.6f} s ({reason})")
        return self._command(True, reason, stamp)

    def _advance(self, now, stamp):
        """Close after firing, re-arm after refill; commands only while active."""
        if self._phase == _FIRED and self.active and now is not None:
            if self._swing_seen:
                why = "close: stance ended"
            elif now - self._fire_now >= self.config.open_duration:
                why = f"close: open_duration {self.config.open_duration} s elapsed"
            else:
                return None
            self._phase = _REFILLING
            self._close_now = now
            self._event(now, why)
            return self._command(False, why, stamp)
        if self._phase == _REFILLING and now is not None and self._swing_seen:
            if self._refilled_seen:
                why = "re-armed: swing seen and bladders reported refilled"
            elif not self._empty_seen and now - self._close_now >= self.config.refill_time:
                why = (
                    f"re-armed: swing seen, refill_time {self.config.refill_time} s after "
                    f"the close (no empty bladder was reported)"
                )
            else:
                return None
            self._phase = _READY
            self._event(now, why)
        return None

    # ------------------------------------------------------------ health
    def level(self, now_s=None) -> int:
        if self._fault:
            return Health.ERROR
        now = self._last_now if now_s is None else now_s
        recent = (
            self._last_rejection_now is not None
            and now is not None
            and now - self._last_rejection_now <= self.config.warn_hold
        )
        if recent or not self._armed or not self._fed:
            return Health.WARN
        return Health.OK

    def health(self, now_s=None) -> Health:
        """Level, message and key-values for /diagnostics (now_s: node clock, s)."""
        c = self.config
        now = self._last_now if now_s is None else now_s
        level = self.level(now)
        parts = [self.state_name]
        if self._fault:
            parts.append(
                f"no valid slip_state for > {c.detector_timeout} s: never fires, valves "
                f"left as the firmware has them; recovers after "
                f"{self._recovery_left} more valid slip states"
            )
        if not self._armed:
            parts.append("disarmed: never fires")
        if self.state == State.IDLE:
            parts.append(
                "waiting for the first clock"
                if self._last_now is None
                else "waiting for the first valid slip_state"
            )
        recent = (
            self._last_rejection_now is not None
            and now is not None
            and now - self._last_rejection_now <= c.warn_hold
        )
        if recent:
            parts.append(f"rejected input: {self.last_rejection} ({self.last_rejection_detail})")
        since = None if now is None or self._watch_ref is None else now - self._watch_ref
        values = [
            ("state", self.state_name),
            ("armed", str(self._armed)),
            ("body_weight_N", f"{c.weight:.1f}"),
            ("fire_threshold_N", f"{c.fire_threshold:.1f}"),
            ("min_confidence", f"{c.min_confidence:g}"),
            ("bladder_mask", str(c.bladder_mask)),
            ("accepted", str(self.accepted)),
            ("firings", str(self.firings)),
            ("commands", str(self.commands)),
            ("last_sequence", str(self._sequence)),
            (
                "firmware_last_sequence",
                "" if self._applied_sequence is None else str(self._applied_sequence),
            ),
            ("valve_open", "".join("1" if v else "0" for v in self._valve_open)),
            ("bladder_empty", "".join("1" if v else "0" for v in self._bladder_empty)),
            ("swing_seen_since_firing", str(self._swing_seen)),
            ("time_since_valid_slip_state", "" if since is None else f"{since:.3f}"),
            ("faults", str(self.faults)),
            ("recovery_left", str(self._recovery_left if self._fault else 0)),
            ("rejected_total", str(self.rejected_total)),
            ("before_clock/slip_state", str(self.before_clock["slip_state"])),
            ("before_clock/valve_state", str(self.before_clock["valve_state"])),
            ("last_rejection", self.last_rejection),
            ("last_rejection_detail", self.last_rejection_detail),
        ]
        values += [(f"rejected/{k}", str(v)) for k, v in sorted(self.rejections.items())]
        return Health(level, "; ".join(parts), tuple(values))

    def summary(self) -> dict:
        """JSON-serialisable summary (for batch evaluation and tools)."""
        return {
            "state": self.state_name,
            "config": self.config.to_dict(),
            "accepted": self.accepted,
            "firings": self.firings,
            "commands": self.commands,
            "faults": self.faults,
            "rejections": dict(self.rejections),
            "before_clock": dict(self.before_clock),
            "last_rejection": self.last_rejection,
            "events": [[t, text] for t, text in self.events],
        }
