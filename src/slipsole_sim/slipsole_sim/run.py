"""One run of a scenario as the ``sole_plant`` node steps it (ROS-free).

Scenario and sole: :func:`resolve_scenario` finds the scenario file, :func:`build_scenario`
loads it on top of the node's sole. Sole parameters, precedence (lowest first):

1. ``config/sole.yaml`` of the package (= the dataclass defaults of ``params.SoleParams``): the
   declared defaults of the ``sole.*`` parameters;
2. the node's ``sole.*`` parameters (``--params-file config/sole.yaml`` or ``-p sole.x.y:=v``);
3. the scenario's ``sole_file`` replaces 1-2 entirely when the scenario names one (the node
   WARNs if ``sole.*`` parameters were changed);
4. the scenario's own ``sole:`` overrides;
5. what the scenario type itself sets (e.g. a rig's holed bladders, the gait's effective mass).

Time. Sim time t (s) starts at 0 with the scenario; the node stamps ``t + time_offset``. Clock
tick k is at k / ``clock_rate`` (1 ms). :class:`SoleRun` steps the plant tick by tick: a sensor
sample falls due once the plant's recorded truth reaches its stamp, so the plant runs at most
one record interval plus one integrator step (0.6 ms with the default sole) ahead of the newest
sample. Samples equal what ``sensors.sample_all`` gives on a batch run of the same scenario
with the same seed (the run stops at the last row of ``plant.advance(duration)``, as the batch
run does). :class:`TruthSampler` resamples the recorded truth on the ``truth_rate`` grid;
:class:`TickSamples` hands a computed block of ticks out tick by tick.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from . import engine as E
from .firmware import Firmware
from .params import ParameterError, SoleParams, load_yaml
from .params import to_dict as params_to_dict
from .plant import Plant
from .scenarios import Scenario, package_share, scenario_from_dict
from .sensors import (
    FootMotion,
    SensorBank,
    first_sample_index,
    last_sample_index,
    sensor_suite_from_dict,
)

CLOCK_RATE = 1000.0  # Hz: a clock tick every 1 ms of sim time (docs/graph.md)
IMU_SENSORS = ("imu_accel", "imu_gyro", "imu_orientation")  # the Imu message's parts, lead first


# ---------------------------------------------------------------- scenario and sole
def resolve_scenario(name: str) -> Path:
    """A scenario path as given, or a name in the package share ``scenarios/`` (.yaml optional)."""
    if not name:
        raise ParameterError("scenario", "empty scenario name")
    p = Path(name).expanduser()
    if p.is_file():
        return p
    for cand in (name, name + ".yaml"):
        q = package_share("scenarios", cand)
        if q.is_file():
            return q
    raise ParameterError(
        "scenario",
        f"no scenario file {name!r} (neither a file nor a name in {package_share('scenarios')})",
    )


def _deep_merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def build_scenario(
    path: Path,
    sole: SoleParams | None = None,
    scenario_valves: bool = True,
    overrides: dict | None = None,
):
    """Load a scenario on top of the node's sole (the precedence in the module docstring);
    ``overrides`` are merged into its ``scenario:`` section (a walk's next gait step, floor).

    Returns (Scenario, used_node_sole: bool). Errors are ParameterErrors naming the field.
    """
    doc = load_yaml(path)
    if overrides and isinstance(doc, dict) and isinstance(doc.get("scenario"), dict):
        doc["scenario"] = _deep_merge(doc["scenario"], overrides)
    used = False
    if sole is not None and isinstance(doc, dict) and isinstance(doc.get("scenario"), dict):
        sc = doc["scenario"]
        own = sc.get("sole")
        if "sole_file" not in sc and (own is None or isinstance(own, dict)):
            sc["sole"] = _deep_merge(params_to_dict(sole), own or {})
            used = True
    scenario = scenario_from_dict(doc, str(path), Path(path).parent)
    if not scenario_valves:
        scenario.setup.valve_events = []
        scenario.setup.trigger = None
    return scenario, used


def walk_overrides(first: Scenario, pass_index: int, floors=()) -> dict:
    """What pass ``pass_index`` of a looped run changes in the scenario whose first pass is
    ``first``: for a gait scenario the gait step (the first pass's step + pass_index: a new
    draw of every gait parameter) and, if ``floors`` is non-empty, the floor
    ``floors[pass_index % len(floors)]``; nothing for the other types."""
    if first.type != "gait":
        return {}
    gait: dict = {"step": int(first.setup.meta.get("step_index", 0)) + pass_index}
    if floors:
        gait["floor"] = floors[pass_index % len(floors)]
    return {"gait": gait}


# ---------------------------------------------------------------- stepping
_DISCRETE_COLS = [E.OC["locked_inner"], E.OC["locked_ground"]]


class TruthSampler:
    """The plant's recorded truth resampled on a fixed grid k / rate.

    Continuous columns are linearly interpolated between recorded rows (exact at the rows),
    the stick flags are taken from the row at or before the instant. A grid instant falls due
    once the truth reaches it, as for the sensors. Fed a few rows per call (one clock tick), so
    it works on Python lists of row views rather than whole-array numpy operations.
    """

    def __init__(self, rate: float):
        self.rate = float(rate)
        self.k_next: int | None = None
        self._t: list = []  # buffered row times (the row at/before the next instant onwards)
        self._rows: list = []

    def update(self, rows: np.ndarray):
        """New recorded rows -> (instants [s], list of resampled rows in engine.OUT_NAMES)."""
        if rows is None or not len(rows):
            return [], []
        bt = self._t + rows[:, 0].tolist()
        bv = self._rows + list(rows)
        if self.k_next is None:
            self.k_next = first_sample_index(bt[0], self.rate)
        k1 = last_sample_index(bt[-1], self.rate)
        qs, out = [], []
        j = 0
        nb = len(bt)
        for k in range(self.k_next, k1 + 1):
            q = k / self.rate
            while j + 1 < nb and bt[j + 1] <= q:
                j += 1
            if j + 1 < nb and q > bt[j]:
                w = (q - bt[j]) / (bt[j + 1] - bt[j])
                v = bv[j] * (1.0 - w) + bv[j + 1] * w
                v[_DISCRETE_COLS] = bv[j][_DISCRETE_COLS]
            else:
                v = bv[j].copy()
            v[0] = q
            qs.append(q)
            out.append(v)
        if k1 >= self.k_next:
            self.k_next = k1 + 1
        q_next = self.k_next / self.rate
        while j + 1 < nb and bt[j + 1] <= q_next:
            j += 1
        self._t = bt[j:]
        self._rows = [r.copy() for r in bv[j:]]  # rows may be views of the plant's buffers
        return qs, out


def scenario_pitch(setup):
    """The sole motion the sensors see, for the node and the batch tools alike.

    ``setup.meta['pitch']`` (None, a callable or a [t, theta] table); a gait step also has
    ``imu_lever`` and ``wall_strain_offset`` tables (the foot rolling over its rockers, the
    load following the centre of pressure), returned together as a ``sensors.FootMotion``.
    """
    meta = setup.meta or {}
    pitch = meta.get("pitch")
    lever, strain = meta.get("imu_lever"), meta.get("wall_strain_offset")
    if pitch is None or (lever is None and strain is None):
        return pitch
    return FootMotion.from_tables(pitch, lever, strain)


def slip_onset_time(setup) -> float:
    """Slip onset (sim s) annotated in the scenario's meta, or -1 if none."""
    meta = setup.meta or {}
    cands = [meta.get("slip_onset_time"), meta.get("onset_time")]
    for sub in ("truth_annotations", "annotations", "ground_truth", "truth"):
        d = meta.get(sub)
        if isinstance(d, dict):
            cands += [d.get("slip_onset_time"), d.get("onset_time")]
    for v in cands:
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0:
            return float(v)
    return -1.0


class SoleRun:
    """One pass of a scenario: plant, sensor bank, truth sampler, firmware.

    ``step_for(T)`` is the integrator step count after which the recorded truth reaches T;
    ``advance(n)`` steps the plant to step n, applying due valve commands on the way, and
    returns the new truth rows. The last clock tick is ``k_end`` (the last row of
    ``plant.advance(duration)``); a batch run of the same scenario records the same rows.
    """

    def __init__(
        self,
        scenario: Scenario,
        firmware: Firmware,
        truth_rate: float,
        clock_rate: float = CLOCK_RATE,
    ):
        setup = scenario.setup
        self.scenario = scenario
        self.plant = Plant(setup)
        p = setup.params
        self.params = p
        self.dt = p.integrator.dt
        self.rec = self.plant.rec_every
        self.final_step = int(math.floor(setup.duration / self.dt + 1e-9))
        last_row_step = ((self.final_step - 1) // self.rec) * self.rec
        self.t_last_row = last_row_step * self.dt
        self.clock_rate = float(clock_rate)
        self.k_end = last_sample_index(self.t_last_row, self.clock_rate)
        self.suite = sensor_suite_from_dict(scenario.sensors, "scenario.sensors")
        self.pitch = scenario_pitch(setup)
        self.bank = SensorBank(self.suite, p, scenario.seed, self.pitch)
        self.truth = TruthSampler(truth_rate)
        self.fw = firmware
        firmware.reset_run(p.geometry.n_bladders, p.air.atmospheric_pressure, self.dt)
        self.last_row = None
        self.imu_latest: dict = {}  # newest sample of each IMU part (TickSamples.imu)
        firmware.observe(self.plant, None)

    @property
    def step(self) -> int:
        return int(self.plant.D[E.DSTEP])

    def step_for(self, T: float) -> int:
        s_row = int(math.ceil(T / (self.rec * self.dt) - 1e-9)) * self.rec
        return min(max(s_row + 1, 0), self.final_step)

    def advance(self, n_target: int) -> list:
        out = []
        plant, fw = self.plant, self.fw
        while True:
            step = self.step
            if fw.pending:
                fw.apply_due(plant, step, self.last_row)
            if step >= n_target:
                break
            k = fw.next_due_step()
            stop = n_target if k is None or k > n_target or k <= step else k
            n = plant.advance(stop * self.dt)
            if n:
                rows = plant._chunks[-1]  # the rows this call recorded (Plant keeps them all)
                out.append(rows)
                self.last_row = rows[-1]
            fw.observe(plant, self.last_row)
        return out

    def tick_time(self, k: int) -> float:
        return k / self.clock_rate

    def target_step(self, k: int) -> int:
        """The integrator step the plant must reach to publish clock tick k."""
        return self.final_step if k == self.k_end else self.step_for(self.tick_time(k))

    def may_compute_ahead(self, k: int, latency: float) -> bool:
        """Whether tick k may be computed before the lockstep peers have answered tick k - 1.

        A command they may still send carries a stamp >= T(k - 1), so it applies at
        >= T(k - 1) + ``latency``; the plant must not be past that after tick k.
        """
        return k == 0 or self.target_step(k) * self.dt <= self.tick_time(k - 1) + latency - 1e-9

    def compute(self, k0: int, k1: int) -> tuple[list, TickSamples]:
        """Step the plant through clock ticks k0..k1: (the firmware's snapshot after each tick,
        the sensor samples and truth instants that fell due)."""
        rows = []
        snaps = []
        for j in range(k0, k1 + 1):
            rows += self.advance(self.target_step(j))
            snaps.append(self.fw.snapshot())
        if rows:
            block = rows[0] if len(rows) == 1 else np.concatenate(rows)
            streams = self.bank.update_streams(block[:, 0], block)
            tq, tv = self.truth.update(block)
        else:
            streams = {name: None for name in self.bank.names}
            tq, tv = [], []
        return snaps, TickSamples(streams, tq, tv)


class TickSamples:
    """The samples of a computed block of clock ticks, handed out tick by tick.

    ``streams`` are the sensor bank's new samples by sensor name (None: none), ``tq`` / ``tv``
    the truth instants and rows. Each ``take`` returns what is stamped at or before the tick
    and was not taken yet (everything left at the run's last tick), as Python lists (the node
    copies them into messages field by field).
    """

    def __init__(self, streams: dict, tq: list, tv: list):
        self._batch: dict = {}
        for name, st in streams.items():
            if st is None or not len(st.stamps):
                self._batch[name] = ([], [], 0)
                continue
            self._batch[name] = (st.stamps.tolist(), st.values.tolist(), 0)
        self._truth = (tq, tv, 0)

    def take(self, name: str, T: float, last: bool) -> list:
        """[(stamp, values)] of sensor ``name`` stamped at or before T (all left if last)."""
        b = self._batch.get(name)
        if not b:
            return []
        stamps, values, i = b
        j = i
        lim = T + 1e-9
        while j < len(stamps) and (last or stamps[j] <= lim):
            j += 1
        if j == i:
            return []
        self._batch[name] = (stamps, values, j)
        return list(zip(stamps[i:j], values[i:j]))

    def truth(self, T: float, last: bool) -> list:
        """[(instant, row)] of the resampled truth at or before T (all left if last)."""
        tq, tv, i = self._truth
        j = i
        while j < len(tq) and (last or tq[j] <= T + 1e-9):
            j += 1
        self._truth = (tq, tv, j)
        return list(zip(tq[i:j], tv[i:j]))

    def imu(self, T: float, last: bool, latest: dict) -> list:
        """[(stamp, accel, gyro, orientation)]: one per sample of the IMU's lead stream (accel,
        else gyro, else orientation), with the newest sample of the other two at or before its
        stamp (None: none yet). ``latest`` carries those newest samples from tick to tick."""
        parts = {n: self.take(n, T, last) for n in IMU_SENSORS}
        lead = next((n for n in IMU_SENSORS if n in self._batch), None)
        if lead is None:
            return []
        idx = {n: 0 for n in parts}
        out = []
        for t, _ in parts[lead]:
            for n, samples in parts.items():
                i = idx[n]
                while i < len(samples) and samples[i][0] <= t + 1e-12:
                    latest[n] = samples[i][1]
                    i += 1
                idx[n] = i
            out.append(
                (t, latest.get("imu_accel"), latest.get("imu_gyro"), latest.get("imu_orientation"))
            )
        for n, samples in parts.items():  # samples after the lead's last one
            if idx[n] < len(samples):
                latest[n] = samples[-1][1]
        return out
