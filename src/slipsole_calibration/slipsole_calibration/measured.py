"""Measured runs: what a lab recorded on a rig or a sole, read from a rosbag2 bag or from CSV.

A measured run is a scenario file (the set-up, docs/scenarios.md, plus an optional top-level
``measurement:`` section) and the recorded channels. The formats are documented in
docs/measured-runs.md; in short:

* **bag** (rosbag2, mcap or sqlite3, read and written with ``slipsole_bags.bagio``): standard
  messages on the topics of docs/graph.md -- ``force_plate``, ``load_cell`` and ``ground_wrench`` as
  geometry_msgs/WrenchStamped, ``bladder_<i>/pressure`` as sensor_msgs/FluidPressure, ``imu``
  as sensor_msgs/Imu, ``valve_command`` as slipsole_msgs/ValveCommand; any namespace (topics
  are matched by their last name components), or names given in ``measurement.topics``.
  Sample time = ``header.stamp`` (the receive time only when the header stamp is zero).
* **CSV** (a folder): ``scenario.yaml`` and one ``<sensor>.csv`` per sensor, header
  ``stamp [s],<field> [<unit>],...`` -- exactly what ``simulate --out`` writes under
  ``sensors/`` -- plus ``valve_commands.csv`` (``stamp [s],bladder_mask,open``).

Every channel is named ``<sensor>.<field>`` with the sensor and field names of
``slipsole_sim.sensors`` (``force_plate.force_z``, ``pressure.p0``, ``imu_accel.accel_x``...),
converted to SI on reading, with stamps in scenario time (t = 0 is the scenario's start; see
``measurement.time_zero``).
"""

from __future__ import annotations

import copy
import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from slipsole_bags import qos as bag_qos
from slipsole_bags.bagio import BagReader, BagWriter
from slipsole_bags.types import TypeRegistry
from slipsole_sim.params import ParameterError, load_yaml
from slipsole_sim.scenarios import Scenario, scenario_from_dict

# SI fields of each sensor (sensors.py); the units a file may use and their factor to SI
SENSOR_FIELDS = {
    "force_plate": (("force_x", "force_y", "force_z"), "N"),
    "load_cell": (("force_x", "force_z"), "N"),
    "wrench": (("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z"), None),
    "imu_accel": (("accel_x", "accel_y", "accel_z"), "m/s^2"),
    "imu_gyro": (("gyro_x", "gyro_y", "gyro_z"), "rad/s"),
    "imu_orientation": (("pitch",), "rad"),
    "pressure": (tuple(f"p{i}" for i in range(16)), "Pa"),
}
SI_UNIT = {
    "N": "N",
    "N m": "N m",
    "Pa": "Pa",
    "m/s^2": "m/s^2",
    "rad/s": "rad/s",
    "rad": "rad",
    "m/m": "m/m",
}
UNIT_FACTORS = {
    "N": ("N", 1.0),
    "kN": ("N", 1e3),
    "mN": ("N", 1e-3),
    "lbf": ("N", 4.4482216152605),
    "N m": ("N m", 1.0),
    "Nm": ("N m", 1.0),
    "N*m": ("N m", 1.0),
    "N.m": ("N m", 1.0),
    "Pa": ("Pa", 1.0),
    "kPa": ("Pa", 1e3),
    "hPa": ("Pa", 1e2),
    "MPa": ("Pa", 1e6),
    "bar": ("Pa", 1e5),
    "mbar": ("Pa", 1e2),
    "psi": ("Pa", 6894.757293168),
    "m/s^2": ("m/s^2", 1.0),
    "m/s2": ("m/s^2", 1.0),
    "g": ("m/s^2", 9.80665),
    "rad/s": ("rad/s", 1.0),
    "deg/s": ("rad/s", math.pi / 180.0),
    "dps": ("rad/s", math.pi / 180),
    "rad": ("rad", 1.0),
    "deg": ("rad", math.pi / 180.0),
    "m/m": ("m/m", 1.0),
    "strain": ("m/m", 1.0),
    "ustrain": ("m/m", 1e-6),
    "s": ("s", 1.0),
    "ms": ("s", 1e-3),
    "us": ("s", 1e-6),
    "ns": ("s", 1e-9),
}
TIME_FIELDS = ("stamp", "t", "time")


class MeasuredRunError(ParameterError):
    """A measured run that cannot be read or does not fit its scenario; names the cause."""


@dataclass
class Channel:
    """One recorded channel in SI units; stamps are scenario time (s)."""

    sensor: str
    field: str
    unit: str
    stamps: np.ndarray
    values: np.ndarray

    @property
    def name(self) -> str:
        return f"{self.sensor}.{self.field}"

    @property
    def rate(self) -> float:
        """Nominal sample rate: 1 / median sample interval (Hz)."""
        if len(self.stamps) < 2:
            return math.nan
        return 1.0 / float(np.median(np.diff(self.stamps)))

    def __len__(self):
        return len(self.stamps)


@dataclass
class MeasuredRun:
    """A measured run: scenario, channels and valve commands (scenario time, SI)."""

    scenario_doc: dict
    channels: dict
    valve_commands: list = field(default_factory=list)  # (t, bladder mask, open)
    source: str = ""
    format: str = ""
    time_zero: float = 0.0  # stamp (s, recording clock) of scenario t = 0
    notes: list = field(default_factory=list)  # what the reader did or noticed
    # columns the reader could not use: [(sensor, column, file)], a bad input (``diagnosis``)
    rejected: list = field(default_factory=list)

    @property
    def measurement(self) -> dict:
        m = self.scenario_doc.get("measurement") or {}
        return m if isinstance(m, dict) else {}

    def scenario(self) -> Scenario:
        return scenario_from_dict(self.scenario_doc, self.source or "<measured run>")

    @property
    def sensors(self) -> list:
        out = []
        for c in self.channels.values():
            if c.sensor not in out:
                out.append(c.sensor)
        return out


# ---------------------------------------------------------------------------- scenario
def _scenario_doc(path) -> dict:
    doc = load_yaml(path)
    if not isinstance(doc, dict) or "scenario" not in doc:
        raise MeasuredRunError(
            str(path),
            "expected a scenario file with a top-level 'scenario' mapping (docs/measured-runs.md)",
        )
    base = Path(path).parent
    sc = doc["scenario"]
    if isinstance(sc, dict) and "sole_file" in sc and not Path(sc["sole_file"]).is_absolute():
        sc["sole_file"] = str((base / sc["sole_file"]).resolve())
    m = doc.get("measurement")
    if m is not None and not isinstance(m, dict):
        raise MeasuredRunError("measurement", "expected a mapping")
    known = {
        "time_zero",
        "topics",
        "channels",
        "max_time_offset",
        "description",
        "noise_floor",
        "timing_jitter",
    }
    for k in m or {}:
        if k not in known:
            raise MeasuredRunError(
                f"measurement.{k}", f"unknown field; known: {', '.join(sorted(known))}"
            )
    return doc


def _parse_header(cell: str, path: str):
    """'force_z [N]' -> ('force_z', 'N'); a name without brackets has no unit."""
    m = re.match(r"^\s*([^\[]+?)\s*(?:\[(.*)\])?\s*$", cell)
    if not m:
        raise MeasuredRunError(path, f"cannot read column header {cell!r}")
    return m.group(1).strip(), (m.group(2) or "").strip()


def _to_si(values, unit: str, path: str):
    if unit == "" or unit == "-":
        return values, ""
    if unit not in UNIT_FACTORS:
        raise MeasuredRunError(
            path, f"unknown unit {unit!r}; known: {', '.join(sorted(UNIT_FACTORS))}"
        )
    si, k = UNIT_FACTORS[unit]
    return values * k, si


def _expected_unit(sensor: str, fld: str) -> str | None:
    if sensor == "wrench":
        return "N m" if fld.startswith("torque") else "N"
    if sensor == "strain":
        return "m/m"
    spec = SENSOR_FIELDS.get(sensor)
    return spec[1] if spec else None


def sensor_fields(sensor: str) -> tuple:
    """The field names of a sensor's channels (strain: the pattern), () if unknown."""
    if sensor == "strain":
        return ("wall<i>_axial", "wall<i>_shear")
    spec = SENSOR_FIELDS.get(sensor)
    return spec[0] if spec else ()


def channel_known(name: str) -> bool:
    """``<sensor>.<field>`` names a channel the calibration can read."""
    sensor, _, fld = str(name).partition(".")
    return bool(fld) and _sensor_known(sensor, fld)


def field_hint(sensor: str, column: str) -> str | None:
    """The field a lab's column name most likely means ('Fz' -> 'force_z'), else None."""
    c = re.sub(r"[\s_\-]+", "", column.lower())
    guess: str | None = None
    m = re.match(r"^(f|force|m|t|torque|moment|a|acc|accel|g|w|gyro|omega)([xyz])$", c)
    if m:
        kind = {"f": "force", "force": "force", "m": "torque", "t": "torque", "torque": "torque"}
        kind |= {"moment": "torque", "a": "accel", "acc": "accel", "accel": "accel"}
        kind |= {"g": "gyro", "w": "gyro", "gyro": "gyro", "omega": "gyro"}
        guess = f"{kind[m.group(1)]}_{m.group(2)}"
    else:
        m = re.match(r"^p(?:ressure)?(\d+)$", c)
        guess = f"p{m.group(1)}" if m else None
    return guess if guess is not None and _sensor_known(sensor, guess) else None


def _sensor_known(sensor: str, fld: str) -> bool:
    if sensor == "strain":
        return re.match(r"^wall\d+_(axial|shear)$", fld) is not None
    spec = SENSOR_FIELDS.get(sensor)
    return spec is not None and fld in spec[0]


# ---------------------------------------------------------------------------- CSV
def read_csv_run(folder, scenario_path=None) -> MeasuredRun:
    """Read a CSV measured run: a folder with scenario.yaml and <sensor>.csv files."""
    folder = Path(folder)
    if not folder.is_dir():
        raise MeasuredRunError(
            str(folder),
            "not a folder (a CSV run is a folder of <sensor>.csv files and scenario.yaml)",
        )
    sp = Path(scenario_path) if scenario_path else folder / "scenario.yaml"
    if not sp.is_file():
        raise MeasuredRunError(
            str(sp), "no scenario file (scenario.yaml beside the CSV files, or --scenario)"
        )
    doc = _scenario_doc(sp)
    files = sorted(folder.glob("*.csv"))
    if (folder / "sensors").is_dir():
        files += sorted((folder / "sensors").glob("*.csv"))
    raw = {}
    commands = []
    notes = []
    rejected = []
    for f in files:
        sensor = f.stem
        if sensor == "valve_commands":
            commands = _read_valve_csv(f)
            continue
        if sensor == "truth":
            continue
        if sensor not in SENSOR_FIELDS and sensor != "strain":
            notes.append(f"{f.name}: not a known sensor, ignored")
            continue
        with open(f, newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows:
            raise MeasuredRunError(str(f), "empty file")
        head = [_parse_header(c, str(f)) for c in rows[0]]
        if head[0][0] not in TIME_FIELDS:
            raise MeasuredRunError(
                f"{f}:1", f"first column must be the stamp ('stamp [s]'), got {rows[0][0]!r}"
            )
        try:
            data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
        except ValueError as exc:
            raise MeasuredRunError(str(f), f"non-numeric value: {exc}") from None
        if data.size == 0:
            data = np.empty((0, len(head)))
        if data.ndim != 2 or data.shape[1] != len(head):
            raise MeasuredRunError(str(f), f"rows must have {len(head)} columns")
        stamps, _ = _to_si(data[:, 0], head[0][1] or "s", f"{f}:stamp")
        for j, (fld, unit) in enumerate(head[1:], start=1):
            if not _sensor_known(sensor, fld):
                rejected.append((sensor, fld, f.name))
                continue
            vals, si = _to_si(data[:, j], unit, f"{f}:{fld}")
            exp = _expected_unit(sensor, fld)
            if si and exp and si != exp:
                raise MeasuredRunError(f"{f}:{fld}", f"unit {unit!r} is not a unit of {exp}")
            raw[f"{sensor}.{fld}"] = Channel(sensor, fld, exp or si, stamps.copy(), vals)
    run = _finish(doc, raw, commands, str(folder), "csv", notes)
    run.rejected = rejected
    return run


def _read_valve_csv(f: Path) -> list:
    with open(f, newline="") as fh:
        rows = list(csv.reader(fh))
    out = []
    for k, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        try:
            out.append(
                (
                    float(r[0]),
                    int(float(r[1])),
                    str(r[2]).strip().lower() in ("1", "true", "yes", "open"),
                )
            )
        except (ValueError, IndexError):
            raise MeasuredRunError(f"{f}:{k}", "expected stamp, bladder_mask, open") from None
    return out


def write_csv_run(run: MeasuredRun, folder) -> Path:
    """Write a measured run as a CSV folder (scenario.yaml, <sensor>.csv, valve_commands.csv).

    Stamps are written in the recording clock (scenario time + time_zero)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scenario.yaml").write_text(yaml.safe_dump(run.scenario_doc, sort_keys=False))
    by_sensor: dict = {}
    for c in run.channels.values():
        by_sensor.setdefault(c.sensor, []).append(c)
    for sensor, chans in by_sensor.items():
        st = chans[0].stamps
        for c in chans[1:]:
            if len(c.stamps) != len(st) or np.any(c.stamps != st):
                raise MeasuredRunError(c.name, "channels of one sensor must share stamps")
        header = ["stamp [s]"] + [f"{c.field} [{c.unit}]" for c in chans]
        data = np.column_stack([st + run.time_zero] + [c.values for c in chans])
        np.savetxt(
            folder / f"{sensor}.csv",
            data,
            delimiter=",",
            header=",".join(header),
            comments="",
            fmt=["%.9f"] + ["%.10g"] * len(chans),
        )
    with open(folder / "valve_commands.csv", "w") as fh:
        fh.write("stamp [s],bladder_mask,open\n")
        for t, m, o in run.valve_commands:
            fh.write(f"{t + run.time_zero:.9f},{int(m)},{'true' if o else 'false'}\n")
    return folder


# ---------------------------------------------------------------------------- bags
DEFAULT_TOPICS = {  # sensor -> topic (relative; matched by suffix)
    "force_plate": "force_plate",
    "load_cell": "load_cell",
    "wrench": "ground_wrench",
    "imu": "imu",
    "valve_command": "valve_command",
    "pressure": "bladder_{i}/pressure",
}


# the numeric fields each message type is read for (``BagReader.columns``)
_BAG_FIELDS = {
    "geometry_msgs/msg/WrenchStamped": ["header.stamp", "wrench"],
    "sensor_msgs/msg/FluidPressure": ["header.stamp", "fluid_pressure"],
    "sensor_msgs/msg/Imu": [
        "header.stamp",
        "linear_acceleration",
        "angular_velocity",
        "orientation",
        "orientation_covariance",
    ],
    "slipsole_msgs/msg/ValveCommand": ["header.stamp", "bladder_mask", "open"],
}
_WRENCH_FIELDS = {
    "force_plate": ("force_x", "force_y", "force_z"),
    "load_cell": ("force_x", "force_z"),
    "wrench": SENSOR_FIELDS["wrench"][0],
}


def _match(topic: str, wanted: str) -> bool:
    t = topic.strip("/")
    w = wanted.strip("/")
    return t == w or t.endswith("/" + w)


def _bag_source(topic: str, typ: str, topics: dict) -> str | None:
    """What a bag topic records: a sensor (force_plate, load_cell, wrench, imu), a bladder's
    pressure (pressure.p<i>), the valve commands (valve_command), or None (not read)."""
    if typ == "geometry_msgs/msg/WrenchStamped":
        for sensor in ("force_plate", "load_cell", "wrench"):
            if _match(topic, topics[sensor]):
                return sensor
    elif typ == "sensor_msgs/msg/FluidPressure":
        m = re.search(r"bladder_(\d+)/pressure$", topic.strip("/"))
        if m:
            return f"pressure.p{m.group(1)}"
    elif typ == "sensor_msgs/msg/Imu":
        if _match(topic, topics["imu"]):
            return "imu"
    elif typ == "slipsole_msgs/msg/ValveCommand":
        if _match(topic, topics["valve_command"]):
            return "valve_command"
    return None


def _stamps(cols) -> np.ndarray:
    """Sample times (s): header.stamp, the receive time where the header stamp is zero."""
    s = cols.stamp()
    return np.where(s != 0.0, s, cols.log_time * 1e-9)


def read_bag_run(bag, scenario_path) -> MeasuredRun:
    """Read a rosbag2 bag (folder or .mcap/.db3 file) of standard messages plus its scenario.

    Read with the project's ``slipsole_bags.bagio.BagReader`` (types from
    ``slipsole_bags.types``), column-wise; what the reader reports about the bag (damage,
    undecodable topics) is kept in the run's notes."""
    bag = Path(bag)
    if not bag.exists():
        raise MeasuredRunError(str(bag), "no such bag")
    if scenario_path is None:
        cand = [bag / "scenario.yaml"] if bag.is_dir() else []
        cand.append(bag.parent / "scenario.yaml")
        scenario_path = next((c for c in cand if c.is_file()), None)
        if scenario_path is None:
            raise MeasuredRunError(
                str(bag), "no scenario file: put scenario.yaml in the bag folder or pass --scenario"
            )
    doc = _scenario_doc(scenario_path)
    topics = dict(DEFAULT_TOPICS)
    topics.update((doc.get("measurement") or {}).get("topics") or {})
    try:
        reader = BagReader(bag)
    except Exception as exc:  # noqa: BLE001 - a bag that cannot be opened at all
        raise MeasuredRunError(str(bag), f"cannot open bag: {exc}") from None
    notes = []
    with reader:
        # the topics read, in the order the bag declares them
        wanted, fields = {}, {}
        for topic in reader.topics.values():
            what = _bag_source(topic.name, topic.type, topics)
            if what is not None:
                wanted[topic.name] = what
                fields[topic.name] = _BAG_FIELDS[topic.type]
        cols = reader.columns(list(wanted), fields=fields)
        notes += [f"bag: {p.text}" for p in reader.problems if p.severity in ("error", "warning")]
    # {key: [(first log time, topic order, stamps, log times, values)]}
    series: dict = {}
    commands = []
    for order, (name, c) in enumerate(cols.items()):
        what = wanted.get(name)
        if what is None or len(c) == 0:
            continue
        t = _stamps(c)
        lt = c.log_time
        first = (int(lt[0]), order)
        if what in _WRENCH_FIELDS:
            f = [c.num(f"wrench.force.{a}") for a in "xyz"]
            q = [c.num(f"wrench.torque.{a}") for a in "xyz"]
            vals = {"force_plate": f, "load_cell": [f[0], f[2]], "wrench": f + q}[what]
            series.setdefault(what, []).append((first, t, lt, np.column_stack(vals)))
        elif what.startswith("pressure."):
            series.setdefault(what, []).append((first, t, lt, c.num("fluid_pressure")[:, None]))
        elif what == "imu":
            acc = np.column_stack([c.num(f"linear_acceleration.{a}") for a in "xyz"])
            gyr = np.column_stack([c.num(f"angular_velocity.{a}") for a in "xyz"])
            series.setdefault("imu_accel", []).append((first, t, lt, acc))
            series.setdefault("imu_gyro", []).append((first, t, lt, gyr))
            has = c.num("orientation_covariance")[:, 0] != -1.0
            if has.any():
                w, x, y, z = (c.num(f"orientation.{a}")[has] for a in "wxyz")
                # pitch about y of the quaternion (REP 103)
                pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
                series.setdefault("imu_orientation", []).append(
                    ((int(lt[has][0]), order), t[has], lt[has], pitch[:, None])
                )
        else:
            commands += [
                (float(tt), int(m), bool(o))
                for tt, m, o in zip(t, c.num("bladder_mask"), c.num("open"))
            ]
    raw_ch = {}
    # channels in the order the bag first has them; samples by stamp (ties: receive time)
    for key, parts in sorted(series.items(), key=lambda kv: min(p[0] for p in kv[1])):
        t = np.concatenate([p[1] for p in parts])
        lt = np.concatenate([p[2] for p in parts])
        v = np.concatenate([p[3] for p in parts])
        idx = np.lexsort((lt, t))
        t, v = t[idx], v[idx]
        if key.startswith("pressure."):
            fld = key.split(".", 1)[1]
            raw_ch[key] = Channel("pressure", fld, "Pa", t, v[:, 0].copy())
            continue
        key_fields = (
            _WRENCH_FIELDS.get(key)
            or {
                "imu_accel": SENSOR_FIELDS["imu_accel"][0],
                "imu_gyro": SENSOR_FIELDS["imu_gyro"][0],
                "imu_orientation": ("pitch",),
            }[key]
        )
        for j, fld in enumerate(key_fields):
            unit = _expected_unit(key, fld)
            assert unit is not None  # every sensor a bag topic maps to has a unit
            raw_ch[f"{key}.{fld}"] = Channel(key, fld, unit, t.copy(), v[:, j].copy())
    return _finish(doc, raw_ch, commands, str(bag), "bag", notes)


def _sensor_qos() -> list:
    """Sensor-data QoS as rosbag2 stores a publisher's offer (best effort, keep last 5)."""
    p = bag_qos.default_profile(5)
    p["reliability"] = "best_effort"
    return [p]


def write_bag_run(run: MeasuredRun, path, storage: str = "mcap") -> Path:
    """Write a measured run as a rosbag2 bag (topics of DEFAULT_TOPICS) plus scenario.yaml.

    ``path`` is the bag folder (must not exist); scenario.yaml is written inside it. Written
    with ``slipsole_bags.bagio.BagWriter``: a version 9 bag with the message definitions and
    type hashes stored, readable by rosbag2 and by rosbags."""
    path = Path(path)
    reg = TypeRegistry()
    T = reg.message_class
    Header = T("std_msgs/msg/Header")
    Time = T("builtin_interfaces/msg/Time")
    Vector3 = T("geometry_msgs/msg/Vector3")
    Wrench = T("geometry_msgs/msg/Wrench")
    WrenchStamped = T("geometry_msgs/msg/WrenchStamped")
    FluidPressure = T("sensor_msgs/msg/FluidPressure")
    Imu = T("sensor_msgs/msg/Imu")
    Quaternion = T("geometry_msgs/msg/Quaternion")
    ValveCommand = T("slipsole_msgs/msg/ValveCommand")
    msgs = []  # (stamp_ns, topic, type, msg)

    def hdr(t, frame):
        ns = int(round(t * 1e9))
        return Header(
            stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame
        )

    tz = run.time_zero
    by_sensor: dict = {}
    for c in run.channels.values():
        by_sensor.setdefault(c.sensor, {})[c.field] = c
    zeros = None
    for sensor, chans in by_sensor.items():
        if sensor in ("force_plate", "load_cell", "wrench"):
            st = next(iter(chans.values())).stamps
            topic = DEFAULT_TOPICS[sensor]
            frame = (
                "force_plate_link"
                if sensor == "force_plate"
                else ("load_cell_link" if sensor == "load_cell" else "sole_link")
            )

            n_st = len(st)

            def col(name, chans=chans, n=n_st):
                return chans[name].values if name in chans else np.zeros(n)

            fx, fy, fz = col("force_x"), col("force_y"), col("force_z")
            tx, ty, tq = col("torque_x"), col("torque_y"), col("torque_z")
            for k in range(len(st)):
                m = WrenchStamped(
                    header=hdr(st[k] + tz, frame),
                    wrench=Wrench(
                        force=Vector3(x=float(fx[k]), y=float(fy[k]), z=float(fz[k])),
                        torque=Vector3(x=float(tx[k]), y=float(ty[k]), z=float(tq[k])),
                    ),
                )
                msgs.append(
                    (int(round((st[k] + tz) * 1e9)), topic, "geometry_msgs/msg/WrenchStamped", m)
                )
        elif sensor == "pressure":
            for fld, c in chans.items():
                i = int(fld[1:])
                for k in range(len(c.stamps)):
                    m = FluidPressure(
                        header=hdr(c.stamps[k] + tz, f"bladder_{i}"),
                        fluid_pressure=float(c.values[k]),
                        variance=0.0,
                    )
                    msgs.append(
                        (
                            int(round((c.stamps[k] + tz) * 1e9)),
                            f"bladder_{i}/pressure",
                            "sensor_msgs/msg/FluidPressure",
                            m,
                        )
                    )
    if "imu_accel" in by_sensor or "imu_gyro" in by_sensor:
        acc = by_sensor.get("imu_accel", {})
        gyr = by_sensor.get("imu_gyro", {})
        ref = next(iter((acc or gyr).values()))
        st = ref.stamps
        zeros = np.zeros(len(st))

        def v3(d, pre):
            return [d[f"{pre}_{a}"].values if f"{pre}_{a}" in d else zeros for a in "xyz"]

        ax, ay, az = v3(acc, "accel")
        gx, gy, gz = v3(gyr, "gyro")
        cov = np.zeros(9)
        ocov = cov.copy()
        ocov[0] = -1.0
        for k in range(len(st)):
            m = Imu(
                header=hdr(st[k] + tz, "sole_imu_link"),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=ocov,
                angular_velocity=Vector3(x=float(gx[k]), y=float(gy[k]), z=float(gz[k])),
                angular_velocity_covariance=cov,
                linear_acceleration=Vector3(x=float(ax[k]), y=float(ay[k]), z=float(az[k])),
                linear_acceleration_covariance=cov,
            )
            msgs.append((int(round((st[k] + tz) * 1e9)), "imu", "sensor_msgs/msg/Imu", m))
    for j, (t, mask, opn) in enumerate(run.valve_commands):
        m = ValveCommand(
            header=hdr(t + tz, "sole_link"),
            sequence=j + 1,
            bladder_mask=int(mask),
            open=bool(opn),
            reason="recorded",
        )
        msgs.append(
            (int(round((t + tz) * 1e9)), "valve_command", "slipsole_msgs/msg/ValveCommand", m)
        )
    msgs.sort(key=lambda x: x[0])
    with BagWriter(path, storage) as w:
        ids = {}
        for stamp, topic, typ, m in msgs:
            if topic not in ids:
                msgdef, rihs = reg.msgdef(typ)
                ids[topic] = w.add_topic(
                    topic,
                    typ,
                    msgdef=msgdef,
                    type_hash=rihs,
                    qos=_sensor_qos() if topic != "valve_command" else [bag_qos.default_profile()],
                )
            w.write(ids[topic], stamp, reg.encode(typ, m))
    (path / "scenario.yaml").write_text(yaml.safe_dump(run.scenario_doc, sort_keys=False))
    return path


# ---------------------------------------------------------------------------- common
def _finish(doc, raw: dict, commands: list, source: str, fmt: str, notes: list) -> MeasuredRun:
    """Time zero, scenario-time stamps, sorted samples, basic sanity of every channel."""
    m = doc.get("measurement") or {}
    commands = sorted(commands, key=lambda c: c[0])
    for name, c in raw.items():
        if len(c.stamps) and not np.all(np.isfinite(c.stamps)):
            raise MeasuredRunError(name, "non-finite stamp")
        order = np.argsort(c.stamps, kind="stable")
        c.stamps = c.stamps[order]
        c.values = c.values[order]
        dup = np.diff(c.stamps) <= 0
        if dup.any():
            keep = np.concatenate([[True], ~dup])
            notes.append(f"{name}: {int(dup.sum())} duplicate stamps dropped")
            c.stamps, c.values = c.stamps[keep], c.values[keep]
        bad = ~np.isfinite(c.values)
        if bad.any():
            notes.append(f"{name}: {int(bad.sum())} non-finite samples dropped")
            c.stamps, c.values = c.stamps[~bad], c.values[~bad]
    tz = m.get("time_zero")
    if tz is not None:
        if isinstance(tz, bool) or not isinstance(tz, (int, float)) or not math.isfinite(tz):
            raise MeasuredRunError(
                "measurement.time_zero", f"expected a stamp in seconds, got {tz!r}"
            )
        tz = float(tz)
        how = "measurement.time_zero"
    else:
        firsts = [c.stamps[0] for c in raw.values() if len(c.stamps)]
        tz = float(min(firsts)) if firsts else 0.0
        # the recording starts at the scenario start unless told otherwise; samples of a
        # sensor start on its own grid, so round to the common 1 ms grid
        tz = math.floor(tz * 1000.0 + 1e-6) / 1000.0
        how = "first sample (no measurement.time_zero)"
    notes.append(f"time zero {tz:.6f} s from the {how}")
    for c in raw.values():
        c.stamps = c.stamps - tz
    cmds = [(t - tz, mask, o) for t, mask, o in commands]
    return MeasuredRun(copy.deepcopy(doc), raw, cmds, source, fmt, tz, notes)


def read_run(path, scenario=None) -> MeasuredRun:
    """A measured run from a bag (folder with metadata.yaml, .mcap, .db3) or a CSV folder."""
    p = Path(path)
    if not p.exists():
        raise MeasuredRunError(str(p), "no such file or folder")
    if p.is_file() and p.suffix in (".mcap", ".db3"):
        return read_bag_run(p, scenario)
    if p.is_dir() and (
        (p / "metadata.yaml").is_file() or list(p.glob("*.mcap")) or list(p.glob("*.db3"))
    ):
        return read_bag_run(p, scenario)
    if p.is_dir():
        return read_csv_run(p, scenario)
    raise MeasuredRunError(str(p), "expected a bag (folder, .mcap or .db3) or a CSV folder")
