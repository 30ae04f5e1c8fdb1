"""The calibration report as plain data: what ``calibrate()`` returns and report.json holds.

``Report`` and its parts are dataclasses of numbers, strings, lists and dicts (no models, no
simulation results): ``Report.to_dict()`` is exactly the content of report.json (before the
JSON writer maps non-finite numbers to null), ``Report.from_dict`` reads it back, and
``outputs`` writes the files from it. The one exception is ``Report.traces``: the measured
and modelled samples of the first fitted run that overlay.png draws, arrays that are not part
of report.json (``to_dict`` leaves them out).

A ``bad_input`` report has only the verdict, the diagnoses, the runs and the warnings (no
fit was made); the other fields are then None.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from slipsole_common.jsonutil import jsonable as _jsonable

VERDICTS = ("explained", "unexplained", "no_discrepancy", "bad_input")


@dataclass
class Diagnosis:
    """Why a run was not fitted: ``code`` (missing_channel, no_data, duration, wrong_rig, units,
    clipped, scenario), the channel concerned (or None) and a message naming the cause."""

    code: str
    channel: str | None
    message: str

    def to_dict(self) -> dict:
        return {"code": self.code, "channel": self.channel, "message": self.message}


@dataclass
class Discrepancy:
    """A channel (``phase`` "all") or one phase of it above its floor on the baseline model."""

    run: int
    channel: str
    phase: str
    ratio: float  # RMS / floor

    def to_dict(self) -> dict:
        return {"run": self.run, "channel": self.channel, "phase": self.phase, "ratio": self.ratio}


@dataclass
class NamedEffect:
    """An effect of the final model, with its fitted values and 95 % intervals."""

    name: str
    parameters: dict  # every parameter of the effect: {name: value} (fitted and fixed)
    ci: dict  # the fitted ones: {name: [lo, hi]}
    units: dict
    fitted: list
    kind: str  # "plant" or "sensor"
    model: str
    evidence: str
    sensor: str | None = None  # for a sensor effect: which sensor

    def to_dict(self) -> dict:
        d = {
            "name": self.name,
            "parameters": dict(self.parameters),
            "ci": {p: list(v) for p, v in self.ci.items()},
            "units": dict(self.units),
            "fitted": list(self.fitted),
            "kind": self.kind,
            "model": self.model,
            "evidence": self.evidence,
        }
        if self.sensor is not None:
            d["sensor"] = self.sensor
        return d


@dataclass
class Candidate:
    """One candidate model as ranked: fitted (``status`` None), or skipped / failed / pruned
    (``status`` says which; a pruned one keeps its evaluations and time)."""

    name: str
    status: str | None = None
    bic: float | None = None
    delta_bic: float | None = None
    rms_ratio: float | None = None  # worst channel, RMS / floor, fitted part
    holdout_ratio: float | None = None  # the same on the held-out blocks
    explains: bool | None = None
    parameters: dict | None = None  # {"effect.param": value} (fitted ones)
    ci: dict | None = None  # {"effect.param": [lo, hi]}
    nfev: int | None = None
    seconds: float | None = None
    at_bound: list | None = None

    def to_dict(self) -> dict:
        if self.status is not None:
            d: dict[str, object] = {"name": self.name, "status": self.status}
            if self.nfev is not None:
                d.update(nfev=self.nfev, seconds=self.seconds)
            return d
        return {
            "name": self.name,
            "bic": self.bic,
            "delta_bic": self.delta_bic,
            "rms_ratio": self.rms_ratio,
            "holdout_ratio": self.holdout_ratio,
            "explains": self.explains,
            "parameters": dict(self.parameters or {}),
            "ci": {k: list(v) for k, v in (self.ci or {}).items()},
            "nfev": self.nfev,
            "seconds": self.seconds,
            "at_bound": self.at_bound,
        }


@dataclass
class PhaseRow:
    """One phase of one channel, before and after (RMS in channel units, ratio to the floor);
    the after values are None where the final model has no such phase."""

    n: int
    rms_before: float
    rms_after: float | None
    ratio_before: float
    ratio_after: float | None

    def to_dict(self) -> dict:
        return {
            "n": self.n,
            "rms_before": self.rms_before,
            "rms_after": self.rms_after,
            "ratio_before": self.ratio_before,
            "ratio_after": self.ratio_after,
        }


@dataclass
class ChannelTrace:
    """One channel of the first fitted run as overlay.png draws it (not in report.json)."""

    unit: str
    t: np.ndarray  # scenario time of the measured samples (s)
    measured: np.ndarray
    before: np.ndarray  # the baseline model, its bias added
    after: np.ndarray  # the final model, its bias added
    residual_before: np.ndarray  # (measured - model - bias) / floor
    residual_after: np.ndarray


# fields every report has; a bad_input report has only these
_BASE = ("verdict", "effects", "warnings", "diagnoses", "runs", "holdout_runs")
# fields present only where they apply (left out of to_dict when None)
_OPTIONAL = (
    "refit_dt",
    "confounded_with",
    "closest_candidate",
    "holdout_noise_floor",
    "holdout_measurement_floor",
    "holdout_ratio_measurement_floor",
    "holdout_phases",
    "files",
)


@dataclass
class Report:
    """What the calibration found (docs/calibration.md lists the fields of report.json).

    Per-channel maps are {channel: value}; ``phases`` / ``holdout_phases`` are
    {channel: {phase: PhaseRow}}; time offsets are per fitted run (s)."""

    verdict: str | None = None
    effects: list = field(default_factory=list)  # [NamedEffect]
    warnings: list = field(default_factory=list)  # [str]
    diagnoses: list = field(default_factory=list)  # [Diagnosis]
    runs: list = field(default_factory=list)  # sources of the fitted runs
    holdout_runs: list = field(default_factory=list)
    # -- the fit (None on bad input)
    model_numerical_error: dict | None = None  # first run: RMS of the model's numerical error
    fit_dt: float | None = None  # the fitting step after the numerical check (s)
    noise_floor: dict | None = None  # first run, estimated (or declared) noise std
    time_offset_s: list | None = None  # final model
    time_offset_baseline_s: list | None = None
    discrepancies: list | None = None  # [Discrepancy] of the baseline
    rms_before: dict | None = None  # first run, fitted part
    rms_after: dict | None = None
    ratio_before: dict | None = None
    ratio_after: dict | None = None
    phases: dict | None = None
    holdout_source: str | None = None
    holdout_rms_before: dict | None = None
    holdout_rms_after: dict | None = None
    holdout_ratio_before: dict | None = None
    holdout_ratio_after: dict | None = None
    holdout_ratio_after_max: float | None = None
    holdout_part_rms_after: dict | None = None  # the fitted run's held-out blocks
    biases: dict | None = None  # final model, first run
    candidates: list | None = None  # [Candidate], ranked by BIC
    bic_baseline: float | None = None
    correlation_factor: float | None = None
    notes: list | None = None  # what the readers did or noticed
    seconds: float | None = None
    # -- where they apply
    refit_dt: float | None = None  # the named effect was refitted with this step
    confounded_with: list | None = None  # candidates that explain as well
    # the best candidate with evidence, not named: unexplained (it leaves a gap), or
    # no_discrepancy (nothing above the floor to explain)
    closest_candidate: str | None = None
    holdout_noise_floor: dict | None = None  # held-out runs given: theirs
    holdout_measurement_floor: dict | None = None
    holdout_ratio_measurement_floor: dict | None = None
    holdout_phases: dict | None = None
    files: dict | None = None  # written by outputs.write_outputs
    # -- not in report.json
    traces: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def bad_input(self) -> bool:
        return self.verdict == "bad_input"

    def to_dict(self) -> dict:
        """The report as report.json holds it (plain Python values, floats not rounded)."""
        out = {}
        for f in dataclasses.fields(self):
            name = f.name
            if name == "traces":
                continue
            v = getattr(self, name)
            if name in _OPTIONAL:
                if v is None:
                    continue
            elif self.bad_input and name not in _BASE:
                continue
            out[name] = _plain(v)
        return out

    def to_json(self, **kw) -> str:
        """report.json's text: ``to_dict`` with non-finite numbers as null."""
        return json.dumps(_jsonable(self.to_dict()), **kw)

    @classmethod
    def from_dict(cls, d: dict) -> Report:
        """A report read back from report.json (``to_dict``'s form); unknown keys are errors."""
        names = {f.name for f in dataclasses.fields(cls)} - {"traces"}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"report: unknown field(s) {', '.join(unknown)}")
        kw = dict(d)
        kw["effects"] = [NamedEffect(**e) for e in d.get("effects") or []]
        kw["diagnoses"] = [Diagnosis(**x) for x in d.get("diagnoses") or []]
        if d.get("discrepancies") is not None:
            kw["discrepancies"] = [Discrepancy(**x) for x in d["discrepancies"]]
        if d.get("candidates") is not None:
            kw["candidates"] = [Candidate(**c) for c in d["candidates"]]
        for key in ("phases", "holdout_phases"):
            if d.get(key) is not None:
                kw[key] = {
                    ch: {ph: PhaseRow(**row) for ph, row in rows.items()}
                    for ch, rows in d[key].items()
                }
        return cls(**kw)


@runtime_checkable
class _ToDict(Protocol):
    """A report row (Diagnosis, Discrepancy, NamedEffect, Candidate, PhaseRow)."""

    def to_dict(self) -> dict: ...


def _plain(v):
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        if not isinstance(v, _ToDict):
            raise TypeError(f"{type(v).__name__} in a report has no to_dict()")
        return v.to_dict()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v
