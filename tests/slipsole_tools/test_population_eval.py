"""The population benchmark's pieces (slipsole_tools.population_eval), on a step or two."""

import math

import pytest

from slipsole_detector.detector import DetectorConfig
from slipsole_sim.imu_errors import ImuErrorModel
from slipsole_sim.population import generate_population
from slipsole_tools.population_eval import evaluate_step, metrics, upper95


def test_upper95_hand_values():
    # no event in n trials: 1 - 0.05^(1/n) (the "rule of three" ~3/n)
    assert upper95(0, 30000) == pytest.approx(1 - 0.05 ** (1 / 30000))
    assert 1e4 * upper95(0, 30000) < 1.0  # 30,000 clean steps bound the rate below 1 per 10k
    assert upper95(5, 5) == 1.0 and math.isnan(upper95(0, 0))


def _row(label, declared, t_fire, onset=0.02, t_05=0.12, **kw):
    r = {
        "label": label,
        "band": "dry",
        "speed": 1.3,
        "body_mass": 70.0,
        "imu_rate": 1000.0,
        "onset": onset,
        "t_05": t_05,
        "declared": declared,
        "t_declare": 0.04 if declared else math.nan,
        "t_fire": t_fire,
    }
    r.update(kw)
    return r


def test_metrics_hand_counts():
    rows = [
        _row("dangerous", True, 0.05),  # fired 30 ms after onset, before 0.5 m/s
        _row("dangerous", True, 0.20),  # fired after the sole passed 0.5 m/s
        _row("recoverable", True, math.nan),
        _row("normal", False, math.nan),
        _row("normal", True, 0.03),
    ]
    m = metrics(rows)
    d = m["dangerous"]
    assert d["steps"] == 2 and d["fired_before_05"] == 0.5 and d["declared_before_05"] == 1.0
    assert d["fire_latency_median_s"] == pytest.approx(0.105)
    assert m["normal"]["fired"] == 1 and m["normal"]["fired_per_10k"] == 5000.0
    assert m["recoverable"]["declared"] == 1 and m["recoverable"]["fired"] == 0
    assert m["not_dangerous"]["steps"] == 3 and m["not_dangerous"]["fired"] == 1


def test_one_population_step_runs_the_detector_and_the_controller():
    setup = next(generate_population(1, seed=0))
    row = evaluate_step(setup, DetectorConfig(), seed=1, errors=ImuErrorModel())
    assert row["label"] in ("normal", "recoverable", "dangerous")
    assert any(abs(row["imu_rate"] - f) < 0.02 * f for f in (200.0, 500.0, 1000.0))
    assert row["refused"] == 0
    # the controller only fires on a declared slip
    assert row["declared"] or math.isnan(row["t_fire"])
