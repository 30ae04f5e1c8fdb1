"""Generator of measured runs with a hidden effect, for testing and benchmarking the calibration.

``generate_run(scenario, effects, seed)`` simulates a scenario with catalogue effects switched
on (or a hidden change outside the catalogue), with an integrator step and record interval
different from the fitting model's (dt / 6 and four steps, 0.133 ms, by default; the fitting
model uses dt, dt / 2 or dt / 4 and records every step; the held-out runs a quarter of
that), and records it the way a
lab's data acquisition would: each sensor's datasheet noise (times ``noise.scale``), a random
constant bias, quantization, sample-instant jitter and the sensor's low-pass filter, on a
recording clock that does not start at zero. The result is a ``MeasuredRun`` whose scenario
document is the *un*-modified set-up (what the lab believes it ran): the effect is hidden.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfilt

from slipsole_sim.params import ParameterError, load_yaml
from slipsole_sim.plant import Plant
from slipsole_sim.scenarios import scenario_from_dict
from slipsole_sim.sensors import SENSOR_NAMES, sample_all, sensor_suite_from_dict

from .effects import CATALOGUE
from .measured import Channel, MeasuredRun

# realistic constant offsets left after taring (std of the random bias, sensor units)
BIAS_STD = {
    "force_plate": 0.5,
    "load_cell": 0.5,
    "wrench": [0.3, 0.3, 0.3, 0.003, 0.003, 0.003],
    "pressure": 100.0,
    "imu_accel": 0.03,
    "imu_gyro": 0.003,
    "strain": 5e-6,
    "imu_orientation": 0.005,
}
# ADC steps where the sensor spec has none: a 16-bit plate amplifier over +-1.6 kN, a 2 kN
# load cell on a 16-bit ADC, the ATI cell's 1/16 N force resolution
QUANT = {
    "force_plate": 0.05,
    "load_cell": 0.06,
    "wrench": [0.0625, 0.0625, 0.0625, 1 / 376.0, 1 / 376.0, 1 / 376.0],
}
# which sensors a rig records (the rest of the default suite is the sole's own electronics)
RIG_SENSORS = {
    "compression": ("force_plate",),
    "drop_test": ("force_plate",),
    "sliding_impact": ("force_plate", "load_cell"),
    "horizontal_force": ("force_plate", "load_cell"),
    "standing_deflation": ("force_plate", "pressure"),
    "standing_actuation": ("wrench", "pressure", "imu_accel"),
    "combined_slip": ("wrench", "pressure", "imu_accel", "imu_gyro"),
    "gait": ("wrench", "pressure", "imu_accel", "imu_gyro"),
    "block": ("wrench", "imu_accel"),
}
# hidden changes that no catalogue effect models (for the 'unexplained' verdict)
OUTSIDE_CATALOGUE = {
    # the dropped load is 15 % heavier than the scenario says, the lab weighed it wrong
    "heavier_drop_mass": lambda p: setattr(p.masses, "m1", p.masses.m1 * 1.15),
    # a stiffer foot-mold contact (harder rubber than the scenario's Hertz estimate)
    "stiffer_contact": lambda p: setattr(
        p.inner_contact, "stiffness", p.inner_contact.stiffness * 4
    ),
    # the valves open 30 % wider than rated (a larger Lohm flow): faster deflation
    "faster_valves": lambda p: setattr(p.valves, "lohms", p.valves.lohms * 0.6),
    # the bladders are softer than the scenario's 2000 N/m
    "softer_bladder": lambda p: setattr(
        p.walls, "linear_stiffness", p.walls.linear_stiffness * 0.5
    ),
}


# The generator's step, as a fraction of the scenario's. Measured data carry no integration
# error, so the generator's own should be far below the noise: at dt / 3 it was 0.42 of the
# lowest benchmark noise on the drop test's plate force with a ringing support (RMS against
# dt / 24), at dt / 6 it is 0.04 (every other case: at most 0.12 at dt / 6, 0.18 at dt / 3).
GENERATOR_DT_FACTOR = 1.0 / 6.0


@dataclass
class NoiseModel:
    scale: float = 1.0  # multiplies each sensor's datasheet noise std
    bias: bool = True  # a random constant offset per channel (BIAS_STD)
    quantization: bool = True  # ADC steps (the sensor spec's, else QUANT)
    jitter_std: float = 5e-6  # s, std of the sample instants around their stamps (DAQ clock)
    # Hz, 0 = white noise; else the noise passes a 2nd-order Butterworth low-pass at this
    # cutoff (an amplifier's or DAQ's anti-alias filter), rescaled to keep its per-sample std
    noise_cutoff_hz: float = 0.0
    clock_zero: float | None = None  # stamp of t = 0 (default: a random epoch-like value)


# no noise, bias, ADC steps or jitter: the run a perfect model of the set-up predicts
CLEAN = NoiseModel(scale=0.0, bias=False, quantization=False, jitter_std=0.0, clock_zero=0.0)


def _doc(scenario) -> dict:
    if isinstance(scenario, dict):
        return copy.deepcopy(scenario)
    return load_yaml(scenario)


def generate_run(
    scenario,
    effects: dict | None = None,
    seed: int = 0,
    noise: NoiseModel | None = None,
    dt_factor: float = GENERATOR_DT_FACTOR,
    record_interval: float = 2e-4 / 1.5,
    sensors=None,
    outside: str | None = None,
    duration: float | None = None,
):
    """Simulate ``scenario`` (path or document) with hidden effects; return (run, truth).

    ``effects``: {name: {parameter: value}} of catalogue effects; ``sensor_delay`` takes
    ``{"sensor": name, "delay": s}``. ``outside``: a key of OUTSIDE_CATALOGUE. ``sensors``:
    the sensors recorded (default: the rig's, RIG_SENSORS).
    """
    noise = noise or NoiseModel()
    effects = dict(effects or {})
    doc = _doc(scenario)
    if duration is not None:
        doc["scenario"]["duration"] = duration
    doc.pop("measurement", None)
    sc = scenario_from_dict(copy.deepcopy(doc), "<generator>")
    setup = copy.deepcopy(sc.setup)
    p = setup.params
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    # a different integrator step and record interval from the fitting model's
    dt = p.integrator.dt * dt_factor
    p.integrator.dt = dt
    p.integrator.record_interval = max(1, round(record_interval / dt)) * dt
    delays = {}
    for name, vals in effects.items():
        if name not in CATALOGUE:
            raise ParameterError(
                f"effects.{name}", f"not a catalogue effect; known: {', '.join(CATALOGUE)}"
            )
        if name == "sensor_delay":
            delays[vals["sensor"]] = float(vals["delay"])
            continue
        CATALOGUE[name].apply(p, vals)
    if outside is not None:
        OUTSIDE_CATALOGUE[outside](p)
    p.validate("generator")
    truth = Plant(setup).run()
    # the sensors: the scenario's specs (rate, filter), with noise, bias and ADC steps
    spec_doc = copy.deepcopy(sc.sensors)
    used = tuple(sensors) if sensors is not None else RIG_SENSORS.get(sc.type, ("wrench",))
    clean = sensor_suite_from_dict(spec_doc, "scenario.sensors")
    for name in SENSOR_NAMES:
        s = getattr(clean, name)
        s.enabled = name in used
        s.noise_std, s.bias, s.quantization = 0.0, 0.0, 0.0
        s.delay = s.delay + delays.get(name, 0.0)
    lab = sensor_suite_from_dict(spec_doc, "scenario.sensors")
    streams = sample_all(truth, clean, setup.params, seed=seed, pitch=setup.meta.get("pitch"))
    tz = (
        noise.clock_zero
        if noise.clock_zero is not None
        else float(1.7e9 + rng.integers(0, 10**6) + 0.123)
    )
    channels = {}
    for name, st in streams.items():
        spec = getattr(lab, name)
        m = len(st.fields)
        nstd, q = _noise_and_steps(spec, name, m, noise)
        bstd = np.broadcast_to(np.asarray(BIAS_STD.get(name, 0.0), dtype=float), (m,))
        t = st.stamps
        jit = rng.normal(0.0, noise.jitter_std, len(t)) if noise.jitter_std > 0 else 0.0
        for j, fld in enumerate(st.fields):
            v = st.values[:, j]
            if noise.jitter_std > 0:
                v = np.interp(t + jit, t, v)
            if noise.bias:
                v = v + rng.normal(0.0, bstd[j])
            v = v + _noise(rng, len(v), noise.noise_cutoff_hz, spec.rate) * nstd[j]
            if q[j] > 0:
                v = np.round(v / q[j]) * q[j]
            channels[f"{name}.{fld}"] = Channel(name, fld, st.units[j], t.copy(), v)
    cmds = [(float(t), int(mk), bool(o)) for t, mk, o in setup.valve_events]
    if truth.fired_at is not None:
        # only the scenario's trigger fires the plant, so a firing set-up has one
        assert setup.trigger is not None
        cmds.append((float(truth.fired_at), int(setup.trigger[2]), True))
    cmds.sort()
    out_doc = copy.deepcopy(doc)
    out_doc["measurement"] = {
        "time_zero": tz,
        "description": "generated by slipsole_calibration.runs_generator",
    }
    if noise.jitter_std > 0:  # the DAQ's sample-clock jitter, as its datasheet states it
        out_doc["measurement"]["timing_jitter"] = float(noise.jitter_std)
    run = MeasuredRun(out_doc, channels, cmds, "<generated>", "generated", 0.0, [])
    run.time_zero = tz
    return run, truth


def _noise(rng, n: int, cutoff_hz: float, rate: float) -> np.ndarray:
    """n samples of unit-std noise: white, or low-passed (2nd-order Butterworth) and rescaled."""
    if cutoff_hz <= 0.0:
        return rng.normal(0.0, 1.0, n)
    sos = butter(2, cutoff_hz, btype="low", fs=rate, output="sos")
    gain = math.sqrt(float(np.sum(sosfilt(sos, np.r_[1.0, np.zeros(4095)]) ** 2)))
    warm = 512  # the filter's start-up transient is dropped
    return sosfilt(sos, rng.normal(0.0, 1.0, n + warm))[warm:] / gain


def _noise_and_steps(spec, name: str, m: int, noise: NoiseModel):
    """Per field of a sensor: the white noise std and the ADC step the generator applies."""
    nstd = np.broadcast_to(np.asarray(spec.noise_std, dtype=float), (m,)) * noise.scale
    q = np.broadcast_to(np.asarray(spec.quantization, dtype=float), (m,)).copy()
    if noise.quantization:
        q = np.where(q > 0, q, np.broadcast_to(np.asarray(QUANT.get(name, 0.0)), (m,)))
    else:
        q[:] = 0.0
    return nstd, q


def generated_noise(run, noise: NoiseModel | None = None) -> dict:
    """{channel: std} of what ``generate_run`` added to ``run``: white noise and quantization.

    The truth a benchmark judges the estimated noise floor and the held-out residual against
    (sqrt(std^2 + step^2 / 12)); the calibration itself never sees it."""
    noise = noise or NoiseModel()
    lab = sensor_suite_from_dict(copy.deepcopy(run.scenario().sensors), "scenario.sensors")
    out = {}
    by_sensor: dict[str, list[str]] = {}
    for k, c in run.channels.items():
        by_sensor.setdefault(c.sensor, []).append(k)
    for name, chans in by_sensor.items():  # in the stream's field order, as generated
        nstd, q = _noise_and_steps(getattr(lab, name), name, len(chans), noise)
        for j, k in enumerate(chans):
            out[k] = float(math.sqrt(nstd[j] ** 2 + q[j] ** 2 / 12.0))
    return out


def effect_gap(scenario, effects: dict, sensors=None, duration=None) -> dict:
    """RMS difference (per channel, sensor units) the effect makes, noise-free: its 'gap'."""
    with_e, _ = generate_run(scenario, effects, 0, CLEAN, 1.0, 4e-4, sensors, duration=duration)
    without, _ = generate_run(scenario, {}, 0, CLEAN, 1.0, 4e-4, sensors, duration=duration)
    out = {}
    for k, c in with_e.channels.items():
        d = c.values - without.channels[k].values
        out[k] = float(math.sqrt(np.mean(d**2))) if len(d) else 0.0
    return out
