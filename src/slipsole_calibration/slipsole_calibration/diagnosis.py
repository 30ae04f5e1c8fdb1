"""Input diagnosis: checks before any fit (a missing channel, units off by ~1000, a clipped
sensor, data that do not look like the scenario's set-up at all: wrong rig or scenario file).
A run that fails them is not fitted; the verdict is ``bad_input`` with the diagnoses.
"""

from __future__ import annotations

import math

import numpy as np

from .measured import (
    DEFAULT_TOPICS,
    MeasuredRun,
    MeasuredRunError,
    channel_known,
    field_hint,
    sensor_fields,
)
from .phases import PHASES
from .report import Diagnosis
from .run_model import RunModel

# which channels a rig must have recorded (one of each inner tuple)
RIG_REQUIRED = {
    "compression": (("force_plate.force_z", "load_cell.force_z"),),
    "drop_test": (("force_plate.force_z",),),
    "sliding_impact": (("force_plate.force_z",), ("load_cell.force_x", "force_plate.force_x")),
    "horizontal_force": (
        ("load_cell.force_x", "force_plate.force_x"),
        ("force_plate.force_z", "load_cell.force_z"),
    ),
    "standing_deflation": (
        (
            "force_plate.force_z",
            "pressure.p0",
            "pressure.p1",
            "pressure.p2",
            "pressure.p3",
            "wrench.force_z",
        ),
    ),
}


class CalibrationInputError(MeasuredRunError):
    """The measured run does not fit its scenario: ``diagnoses`` says why (no fit is made)."""

    def __init__(self, diagnoses: list):
        self.diagnoses = diagnoses
        text = "; ".join(f"{d.code}: {d.message}" for d in diagnoses)
        super().__init__("measured run", text)


def diagnose(run: MeasuredRun, model: RunModel | None, pred: dict | None = None) -> list:
    """Bad-input checks before any fit: missing channel, units, clipping, wrong set-up."""
    out = []
    sc_type = run.scenario_doc.get("scenario", {}).get("type")
    m = run.measurement
    out += _unknown_names(run)
    present = {n for n, c in run.channels.items() if len(c) > 0}
    required = m.get("channels")
    if required:
        for ch in required:
            if ch not in present and channel_known(ch):
                out.append(
                    Diagnosis(
                        "missing_channel",
                        ch,
                        f"channel {ch} is declared in measurement.channels but "
                        f"the run has no samples of it",
                    )
                )
    for alts in RIG_REQUIRED.get(sc_type, ()):
        if not any(a in present for a in alts):
            out.append(
                Diagnosis(
                    "missing_channel",
                    alts[0],
                    f"a {sc_type} run needs {' or '.join(alts)}; the run has "
                    f"{', '.join(sorted(present)) or 'no channels'}",
                )
            )
    if not present:
        out.append(Diagnosis("no_data", None, "the run has no samples"))
        return out
    if model is None:
        return out
    span = max(float(np.max(c.stamps)) for c in run.channels.values() if len(c))
    if span < 0.5 * model.duration:
        out.append(
            Diagnosis(
                "duration",
                None,
                f"the data cover {span:.3g} s of the scenario's "
                f"{model.duration:.3g} s: wrong scenario (or time_zero)?",
            )
        )
    elif span > 1.5 * model.duration + 0.1:
        out.append(
            Diagnosis(
                "duration",
                None,
                f"the data run for {span:.3g} s, the scenario for "
                f"{model.duration:.3g} s: wrong scenario (or set its duration "
                f"to the recording's)?",
            )
        )
    if pred is None:
        return out
    for n in model.names:
        y = model.meas[n]
        s = pred[n]
        sig = model.sigma[n]
        if len(y) < 10:
            continue
        rng_y = float(np.percentile(y, 99.5) - np.percentile(y, 0.5))
        rng_s = float(np.percentile(s, 99.5) - np.percentile(s, 0.5))
        # the model side is judged against the sensor's datasheet noise (the data's own
        # noise floor is in the data's units, which may be wrong)
        sig_ref = model.spec_noise(n) or sig
        if rng_s < 3.0 * sig_ref and rng_y > 40.0 * sig:
            out.append(
                Diagnosis(
                    "wrong_rig",
                    n,
                    f"{n} varies over {rng_y:.4g} ({rng_y / sig:.0f} x its noise) "
                    f"where the scenario's {model.scenario.type} set-up has no "
                    f"signal: wrong rig or scenario file?" + likely_cause(model, n, pred),
                )
            )
            continue
        if rng_y < 8.0 * sig and rng_s > 40.0 * sig_ref:
            out.append(
                Diagnosis(
                    "wrong_rig",
                    n,
                    f"{n} is flat (noise only) where the scenario's "
                    f"{model.scenario.type} set-up varies over {rng_s:.4g}: "
                    f"wrong rig or scenario file?" + likely_cause(model, n, pred),
                )
            )
            continue
        # units off by ~1000 (e.g. kPa recorded as Pa): the range and, where the level
        # matters, the level too are ~1000x the model's
        rng_m = float(np.percentile(y, 99) - np.percentile(y, 1))
        rng_s = float(np.percentile(s, 99) - np.percentile(s, 1))
        lev_m, lev_s = float(np.median(y)), float(np.median(s))
        rr = rng_m / rng_s if rng_s > 0 else None
        lr = lev_m / lev_s if lev_s != 0 and abs(lev_s) > 0.1 * rng_s else None

        def band(r):
            return r is not None and (200.0 < abs(r) < 5000.0 or 1 / 5000.0 < abs(r) < 1 / 200.0)

        if (
            (rr is not None or lr is not None)
            and (rr is None or band(rr))
            and (lr is None or band(lr))
        ):
            r = lr if lr is not None else rr
            assert r is not None  # one of the two ratios is set (the condition above)
            unit = model.channels_by_name[n].unit
            out.append(
                Diagnosis(
                    "units",
                    n,
                    f"{n}: measured values are {abs(r):.4g} x the model's: "
                    f"units off by a factor of ~1000 (the file says {unit!r}; "
                    f"kPa recorded as Pa, kN as N?)",
                )
            )
            continue
        # clipped: a plateau exactly at an extreme while the (bias-aligned) model goes beyond
        for ext, sign in ((float(np.max(y)), 1.0), (float(np.min(y)), -1.0)):
            at = y == ext
            run_len = _longest_run(at)
            # identical samples also come from an ADC step coarse against the noise: then
            # ask for a longer run
            u = np.unique(y)
            q = float(np.median(np.diff(u))) if len(u) > 2 else 0.0
            need = 10 if sig >= q else 30
            if run_len >= need and at.mean() < 0.5:
                b = float(np.median((y - s)[~at]))
                beyond = sign * (s[at] + b - ext) > 3.0 * sig + 0.02 * max(rng_s, 1e-12)
                # a clipped peak: flat in the data where the model still varies (a quantized
                # but real plateau, e.g. a static pressure, is flat in the model too)
                shaped = float(np.ptp(s[at])) > 5.0 * sig
                if beyond.mean() > 0.5 and shaped:
                    out.append(
                        Diagnosis(
                            "clipped",
                            n,
                            f"{n}: {int(at.sum())} samples sit at {ext:.6g} "
                            f"({run_len} in a row) where the model goes beyond "
                            f"it: the sensor clipped (out of range)",
                        )
                    )
                    break
    return out


# unit slips a lab makes, as (factor the data are off by, what it would mean); the units
# check covers the 200-5000x band (kPa as Pa, kN as N) on its own
_UNIT_SLIPS = {
    "N": ((4.4482216152605, "recorded in lbf"),),
    "Pa": ((1e5, "recorded in bar"), (6894.757, "recorded in psi"), (100.0, "recorded in hPa")),
    "m/s^2": ((9.80665, "recorded in g"),),
    "rad/s": ((180 / math.pi, "recorded in deg/s"),),
    "rad": ((180 / math.pi, "recorded in deg"),),
}


def likely_cause(model: RunModel, n: str, pred: dict) -> str:
    """ " Likely cause: ..." for a wrong_rig diagnosis of channel ``n`` where one transform
    of the data matches the model: gauge for absolute pressure, a flipped sign, another axis
    of the same sensor, a unit (a factor); "" when none fits.

    A transform fits when, after a constant offset, the data match the model to within 15 %
    of the model's range (and 3x better than untransformed)."""
    y = model.meas[n]
    c = model.channels_by_name[n]
    s = pred[n]
    p_atm = float(model.setup.params.air.atmospheric_pressure)

    def misfit(yy, ss, offset=True):
        # rms difference over the model's range, a constant offset (a bias) removed unless
        # the level is what is tested (gauge vs absolute)
        if len(yy) != len(ss) or len(yy) < 10:
            return math.inf
        r = yy - ss
        if offset:
            r = r - np.median(r)
        span = float(np.percentile(ss, 99.5) - np.percentile(ss, 0.5))
        return float(np.sqrt(np.mean(r * r))) / max(span, 3.0 * model.sigma[n], 1e-12)

    tries = [(-y, s, "the sign is flipped (the sensor's axis points the other way)", True)]
    if c.sensor == "pressure":
        gauge = f"gauge pressure recorded where the channel is absolute (add {p_atm:g} Pa)"
        tries.append((y + p_atm, s, gauge, False))
        tries.append((y - p_atm, s, "absolute pressure recorded where gauge was expected", False))
    for k, what in _UNIT_SLIPS.get(c.unit, ()):
        tries.append((y * k, s, f"{what} (a factor {1 / k:.4g}), the file says {c.unit!r}", True))
    for other in model.names:
        o = model.channels_by_name[other]
        if other != n and o.sensor == c.sensor and len(pred[other]) == len(y):
            tries.append((y, pred[other], f"{n} holds {other}'s signal: axes swapped?", True))
            tries.append((-y, pred[other], f"{n} holds {other}'s signal, sign flipped", True))
    # the data as they are, judged the same way (a level transform against the level too)
    base = {True: misfit(y, s, True), False: misfit(y, s, False)}
    best = (math.inf, "")
    for yy, ss, what, off in tries:
        e = misfit(yy, ss, off)
        if e < best[0] and e < base[off] / 3.0:
            best = (e, what)
    if best[0] < 0.15:
        return f" Likely cause: {best[1]}."
    return ""


def _unknown_names(run: MeasuredRun) -> list:
    """Columns the reader could not use and channel names in ``measurement:`` that name no
    channel: each a diagnosis naming it (a lab's data must not be judged without them)."""
    out = []
    for sensor, col, fname in run.rejected:
        hint = field_hint(sensor, col)
        out.append(
            Diagnosis(
                "unknown_column",
                f"{sensor}.{col}",
                f"{fname}: column {col!r} is not a field of {sensor} (its fields: "
                f"{', '.join(sensor_fields(sensor))})"
                + (f"; rename it {hint!r}" if hint else "")
                + " (docs/measured-runs.md)",
            )
        )
    m = run.measurement
    for key in ("channels", "noise_floor"):
        names = m.get(key) or []
        for name in names:
            if not channel_known(name):
                sensor, _, col = str(name).partition(".")
                hint = field_hint(sensor, col) if col else None
                out.append(
                    Diagnosis(
                        "unknown_channel",
                        str(name),
                        f"measurement.{key} names {name!r}, which is not a channel "
                        f"(<sensor>.<field>, docs/measured-runs.md)"
                        + (f"; did you mean '{sensor}.{hint}'?" if hint else ""),
                    )
                )
    for name in m.get("topics") or {}:
        if name not in DEFAULT_TOPICS:
            out.append(
                Diagnosis(
                    "unknown_channel",
                    str(name),
                    f"measurement.topics names {name!r}, not a sensor; known: "
                    f"{', '.join(DEFAULT_TOPICS)}",
                )
            )
    return out


def _longest_run(mask):
    best = cur = 0
    for v in mask:
        cur = cur + 1 if v else 0
        best = max(best, cur)
    return best


def match_check(model: RunModel, pred: dict, opts) -> list:
    """Does the data look like this set-up at all? Structural checks, before any fit.

    A catalogue effect changes the shape and size of a signal, not its existence or the
    state the test starts from, so the set-up is judged wrong (wrong rig, wrong scenario
    file) when a channel shows a signal where the set-up has none (or none where it has
    one), when the level at the start or overall differs by more than 3x, or when the data
    cover less than half of the scenario.
    """
    out = []
    for n in model.names:
        y, s = model.meas[n], pred[n]
        sig = model.sigma[n]
        if len(y) < 20:
            continue
        rng_s = float(np.percentile(s, 99.5) - np.percentile(s, 0.5))
        # the size of the signal: a catalogue effect reshapes it, it does not scale it 20x
        rng_y = float(np.percentile(y, 99.5) - np.percentile(y, 0.5))
        if rng_y > 20.0 * sig and rng_s > 20.0 * sig and not (1 / 20.0 < rng_y / rng_s < 20.0):
            out.append(
                Diagnosis(
                    "wrong_rig",
                    n,
                    f"{n} varies over {rng_y:.4g}, the scenario's "
                    f"{model.scenario.type} set-up over {rng_s:.4g} (ratio "
                    f"{rng_y / rng_s:.3g}): wrong rig or scenario file?"
                    + likely_cause(model, n, pred),
                )
            )
            continue
        # the state the test starts from (static or free fall in the model), and the level
        lab = model.labels[n] if model.labels is not None else None
        t = model.t[n]
        early = t <= 0.1 * model.duration
        if lab is not None:
            early &= np.isin(lab, (PHASES.index("static_load"), PHASES.index("free_fall")))
        for what, sel, lim in (
            ("at the start", early, 3.0),
            ("overall", np.ones(len(y), bool), 10.0),
        ):
            if sel.sum() < 5:
                continue
            ly, ls = float(np.median(y[sel])), float(np.median(s[sel]))
            level_channel = abs(ls) > 0.5 * rng_s or what == "at the start"
            if level_channel and (abs(ls) > 20.0 * sig or abs(ly) > 20.0 * sig):
                r = ly / ls if ls != 0 else math.inf
                if not (1 / lim < r < lim):
                    out.append(
                        Diagnosis(
                            "wrong_rig",
                            n,
                            f"{n} reads {ly:.4g} {what} where the scenario's "
                            f"{model.scenario.type} set-up gives {ls:.4g} "
                            f"(ratio {r:.3g}): wrong rig or scenario file?"
                            + likely_cause(model, n, pred),
                        )
                    )
                    break
    return out
