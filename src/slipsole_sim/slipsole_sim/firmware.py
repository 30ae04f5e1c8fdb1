"""The sole firmware's view of the valves (ROS-free): interlocks, latency, bladder bookkeeping.

:class:`Firmware` is what the sole's MCU does with a valve command; the ``sole_plant`` node
feeds it the commands it receives and publishes its state on ``valve_state`` (docs/graph.md).
Times are sim seconds; commands apply on the plant's integrator step grid.

Interlocks (each refusal is logged with its reason, counted, shown in ``valve_state.detail``,
/diagnostics and the run summary):

* ``invalid_stamp``: a stamp that is malformed, non-finite or before the start of the run;
* ``future_stamp``: a stamp more than ``max_command_lead`` s ahead of the plant;
* ``invalid_mask``: no bladder selected, or bits beyond the sole's bladders;
* ``out_of_sequence``: ``sequence`` not greater than the last accepted (hence applied) one;
* ``refire_empty``: an open command for a bladder that is empty (checked when the command
  applies; the whole command is refused, the controller may resend a smaller mask).

An accepted command applies at ``t_apply = stamp + firmware_latency`` (sim time), at the first
integrator step boundary at or after it, exactly like a scenario valve event at ``t_apply``. If
the plant is already past that step, it applies at once and counts a deadline miss (WARN).
Opening a valve already commanded open (or closing a closed one) leaves it alone.

Bladder empty: a bladder is *vented* once its valve has been opened; it is *empty* while it is
vented and its pressure is within ``empty_pressure_band`` Pa of atmospheric (the firmware reads
the plant's bladder pressure at the latest recorded row, noise-free, so the check is
deterministic in sim time; the noisy stream is ``bladder_<i>/pressure``). A vented bladder
counts as refilled again when its valve is closed and its pressure rises above that band (it
holds air under load). State: FIRED while a valve is commanded open, REFILLING while all are
closed but a bladder is still vented, IDLE otherwise.
"""

from __future__ import annotations

import math

from . import engine as E
from .plant import Plant

MAX_BLADDERS = 4  # ValveState / PlantTruth carry 4 bladders

IDLE, FIRED, REFILLING = 0, 2, 3  # slipsole_msgs/ValveState constants used by the firmware
STATE_NAMES = {IDLE: "IDLE", FIRED: "FIRED", REFILLING: "REFILLING"}

REFUSAL_REASONS = (
    "invalid_stamp",
    "future_stamp",
    "invalid_mask",
    "out_of_sequence",
    "refire_empty",
)


def _bits(mask: int, n: int) -> list:
    return [i for i in range(n) if (mask >> i) & 1]


def _fmt_bladders(idx) -> str:
    return ",".join(str(i) for i in idx) if idx else "none"


class Firmware:
    """The sole MCU's view of the valves: interlocks, latency, bladder bookkeeping.

    Times are sim seconds; ``dt`` is the plant's integrator step (commands apply on its grid).
    ``events`` collects (level, text) lines for the caller to log ('info' | 'warn').
    """

    def __init__(
        self,
        n_bladders: int,
        p_atm: float,
        dt: float,
        latency: float = 0.002,
        empty_band: float = 1000.0,
        max_lead: float = 1.0,
    ):
        self.latency = float(latency)
        self.empty_band = float(empty_band)
        self.max_lead = float(max_lead)
        self.last_accepted = 0
        self.last_applied = 0
        self.max_seen = 0  # highest sequence received (accepted or not)
        self.received = 0
        self.applied = 0
        self.refused = 0
        self.refusals = {r: 0 for r in REFUSAL_REASONS}
        self.refused_log: list = []
        self.applied_log: list = []
        self.misses: list = []
        self.events: list = []
        self.fired_at: float | None = None
        self.detail = "idle"
        self._details: list = []  # what happened since the last snapshot
        self.changed = True
        self.reset_run(n_bladders, p_atm, dt)

    # ---------------------------------------------------------------- per run (loop) state
    def reset_run(self, n_bladders: int, p_atm: float, dt: float):
        """A new pass of the scenario: fresh bladders, no pending command; sequence numbers kept."""
        self.n = int(min(n_bladders, MAX_BLADDERS))
        self.p_atm = float(p_atm)
        self.dt = float(dt)
        self.pending: list = []
        self.unapplied = 0
        self.valve_open = [False] * MAX_BLADDERS
        self.vented = [False] * MAX_BLADDERS
        self.empty = [False] * MAX_BLADDERS
        self.state = IDLE
        self.changed = True
        self._commanded: set = set()

    def drop_pending(self):
        """End of a pass: commands still waiting for their time are not applied."""
        if self.pending:
            self.unapplied += len(self.pending)
            self.events.append(
                (
                    "warn",
                    f"{len(self.pending)} accepted valve command(s) not "
                    "applied: the run ended before their time",
                )
            )
            self.pending = []

    # ---------------------------------------------------------------- commands
    def _refuse(self, reason: str, seq, text: str, t=None):
        self.refused += 1
        self.refusals[reason] += 1
        if len(self.refused_log) < 100:
            self.refused_log.append({"sequence": seq, "reason": reason, "detail": text, "stamp": t})
        self._note(f"seq {seq} refused ({reason}): {text}")
        self.events.append(("warn", f"valve command seq {seq} refused ({reason}): {text}"))
        self.changed = True
        return False, reason

    def receive(
        self,
        seq: int,
        mask: int,
        open_: bool,
        t_cmd,
        step: int,
        reason: str = "",
        t_arrival: float | None = None,
    ):
        """A command arrives while the plant is at integrator step ``step``.

        ``t_cmd`` is the command's stamp in sim seconds (None if malformed). It applies at
        ``t_cmd + latency``, or, given ``t_arrival`` (a sole on the wall clock: when the
        command reached it, sim s), at ``max(t_cmd, t_arrival) + latency``: the MCU path
        starts when the command is there. Returns (accepted, refusal_reason_or_None).
        Accepted commands wait in ``pending``.
        """
        self.received += 1
        self.max_seen = max(self.max_seen, int(seq))
        now = step * self.dt
        if t_cmd is None or not math.isfinite(t_cmd):
            return self._refuse("invalid_stamp", seq, f"non-finite or malformed stamp {t_cmd!r}")
        if t_cmd < -1e-9:
            return self._refuse(
                "invalid_stamp", seq, f"stamp {t_cmd:.6f} s is before the start of the run", t_cmd
            )
        if t_cmd > now + self.max_lead:
            return self._refuse(
                "future_stamp",
                seq,
                f"stamp {t_cmd:.6f} s is more than "
                f"{self.max_lead:g} s ahead of the plant ({now:.6f} s)",
                t_cmd,
            )
        if mask <= 0 or mask >> self.n:
            return self._refuse(
                "invalid_mask",
                seq,
                f"bladder_mask {mask:#06b} selects no "
                f"bladder or bits beyond bladders 0..{self.n - 1}",
                t_cmd,
            )
        if seq <= self.last_accepted:
            return self._refuse(
                "out_of_sequence",
                seq,
                f"sequence {seq} is not greater than the last accepted {self.last_accepted}",
                t_cmd,
            )
        self.last_accepted = seq
        t_apply = (t_cmd if t_arrival is None else max(t_cmd, t_arrival)) + self.latency
        k_apply = int(math.ceil(t_apply / self.dt - 1e-9))
        late = 0.0
        if k_apply < step:
            late = now - t_apply
            self.misses.append(
                {
                    "sequence": seq,
                    "stamp": t_cmd,
                    "t_apply": t_apply,
                    "applied_at": now,
                    "late_s": late,
                }
            )
            self.events.append(
                (
                    "warn",
                    f"valve command seq {seq}: deadline miss, due at "
                    f"{t_apply:.6f} s, plant already at {now:.6f} s "
                    f"({late * 1e3:.3f} ms late): applied now",
                )
            )
            k_apply = step
        self.pending.append(
            {
                "sequence": seq,
                "mask": int(mask),
                "open": bool(open_),
                "stamp": t_cmd,
                "t_apply": t_apply,
                "k_apply": k_apply,
                "late_s": late,
                "reason": reason,
            }
        )
        self.pending.sort(key=lambda c: (c["k_apply"], c["sequence"]))
        return True, None

    def next_due_step(self):
        return self.pending[0]["k_apply"] if self.pending else None

    def apply_due(self, plant: Plant, step: int, row):
        """Apply the pending commands whose step has come (the plant is at ``step``)."""
        while self.pending and self.pending[0]["k_apply"] <= step:
            c = self.pending.pop(0)
            self.observe(plant, row)
            idx = _bits(c["mask"], self.n)
            seq = c["sequence"]
            if c["open"]:
                empty = [i for i in idx if self.empty[i]]
                if empty:
                    self._refuse(
                        "refire_empty",
                        seq,
                        f"bladder(s) {_fmt_bladders(empty)} are "
                        "empty (vented to ambient): not re-fired",
                        c["stamp"],
                    )
                    continue
                eff = [i for i in idx if not self.valve_open[i]]
            else:
                eff = [i for i in idx if self.valve_open[i]]
            if eff:
                plant.command_valves(sum(1 << i for i in eff), c["open"])
                self._commanded = set(eff)
            t_now = step * self.dt
            self.last_applied = seq
            self.applied += 1
            if len(self.applied_log) < 100:
                self.applied_log.append(
                    {
                        "sequence": seq,
                        "mask": c["mask"],
                        "open": c["open"],
                        "stamp": c["stamp"],
                        "t_apply": c["t_apply"],
                        "applied_at": t_now,
                        "late_s": c["late_s"],
                        "changed_bladders": eff,
                    }
                )
            what = "opened" if c["open"] else "closed"
            text = (
                f"seq {seq} applied at {t_now:.4f} s: {what} bladder(s) "
                f"{_fmt_bladders(eff)}"
                + ("" if eff else " (no change)")
                + (f" [{c['reason']}]" if c["reason"] else "")
            )
            self._note(text)
            self.events.append(("info", f"valve command {text}"))
            self.changed = True
            self.observe(plant, row)
            self._commanded = set()

    # ---------------------------------------------------------------- bookkeeping
    def observe(self, plant: Plant, row):
        """Update valve/bladder flags from the plant (valves) and its latest truth row."""
        D = plant.D
        by_scenario = []
        for i in range(self.n):
            is_open = bool(D[E.DVT0 + i] >= 0.0 and D[E.DVOPEN0 + i] > 0.5)
            if is_open and not self.valve_open[i] and self.fired_at is None:
                self.fired_at = float(D[E.DVT0 + i])  # when the valve was commanded
            if is_open != self.valve_open[i]:
                self.valve_open[i] = is_open
                self.changed = True
                if i not in self._commanded:
                    by_scenario.append(i)
                    t_event = float(D[E.DVT0 + i])
            if is_open:
                self.vented[i] = True
            if row is not None:
                dp = float(row[E.OC[f"p{i}"]]) - self.p_atm
                if self.vented[i] and not is_open and dp > self.empty_band:
                    self.vented[i] = False  # holds air again
                empty = self.vented[i] and abs(dp) <= self.empty_band
                if empty != self.empty[i]:
                    self.empty[i] = empty
                    self.changed = True
        if by_scenario:
            what = "opened" if self.valve_open[by_scenario[0]] else "closed"
            text = (
                f"bladder(s) {_fmt_bladders(by_scenario)} {what} by the scenario at {t_event:.4f} s"
            )
            self._note(text)
            self.events.append(("info", text))
        if any(self.valve_open):
            st = FIRED
        elif any(self.vented):
            st = REFILLING
        else:
            st = IDLE
        if st != self.state:
            self.state = st
            self.changed = True

    def _note(self, text: str):
        self._details.append(text)
        self.detail = text

    def snapshot(self) -> tuple:
        """(valve_open, empty, state, detail, last_applied, changed); clears the change flag.

        ``detail`` joins everything that happened since the previous snapshot (so no event is
        hidden from valve_state), else repeats the last event."""
        if self._details:
            self.detail = "; ".join(self._details)
            self._details = []
        snap = (
            list(self.valve_open),
            list(self.empty),
            self.state,
            self.detail,
            self.last_applied,
            self.changed,
        )
        self.changed = False
        return snap

    def summary(self) -> dict:
        return {
            "received": self.received,
            "applied": self.applied,
            "refused": self.refused,
            "refusals": dict(self.refusals),
            "refused_detail": self.refused_log,
            "applied_detail": self.applied_log,
            "not_applied_at_end": self.unapplied,
            "last_sequence": self.last_applied,
        }

    def misses_summary(self) -> dict:
        """The deadline misses: count, the latest (s) and the first 100."""
        return {
            "count": len(self.misses),
            "max_late_s": max((m["late_s"] for m in self.misses), default=0.0),
            "detail": self.misses[:100],
        }

    def status(self) -> tuple:
        """(message, values) for /diagnostics: the state with the latest event, the totals."""
        state = STATE_NAMES.get(self.state, self.state)
        last = self.refused_log[-1] if self.refused_log else None
        values = {
            "state": state,
            "last_sequence": self.last_applied,
            "commands_received": self.received,
            "commands_applied": self.applied,
            "commands_refused": self.refused,
            "deadline_misses": len(self.misses),
            "valve_open": self.valve_open[: self.n],
            "bladder_empty": self.empty[: self.n],
            "last_refusal": (f"seq {last['sequence']} {last['reason']}: {last['detail']}")
            if last
            else "none",
        }
        for r in REFUSAL_REASONS:
            values[f"refused_{r}"] = self.refusals[r]
        return f"{state}: {self.detail}", values
