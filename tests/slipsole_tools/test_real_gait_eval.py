"""The current detector and valve controller on real walking recordings (real_gait_eval).

The recordings hold no slip: every declared slip is a false alarm. These tests pin the
structure of the evaluation and that its result does not hinge on the derived load; the bar
itself (no valve firing on any real recording) is met: the redesign of issue 9 brought the
firings from 273 of 273 steps to none (declared slides, not fired: 89 of 273).
"""

import json

import numpy as np
import pytest

from slipsole_tools import real_gait_eval as E

FIXTURE = E.fixture_folder()
pytestmark = pytest.mark.skipif(
    FIXTURE is None,
    reason="no real-gait fixture folder ($SLIPSOLE_REAL_GAIT or ../shared/fixtures/real-gait)",
)
HEALTHY_LEFT = E.CATALOGUE[0]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    r = E.evaluate_recording(HEALTHY_LEFT, FIXTURE, tmp_path_factory.mktemp("bags"))
    r.pop("_trace")
    return r


def test_per_step_counts_of_one_recording(baseline):
    r = baseline
    # the labelled stances of the left foot (stride_events_sample.csv): 28
    assert r["recording"] == "healthy_left" and r["stance_source"] == "events"
    assert r["steps"] == len(r["steps_table"]) == 28
    rows = r["steps_table"]
    assert r["declared_steps"] == sum(row["declared"] for row in rows)
    assert r["fired_steps"] == sum(row["valve_firings"] > 0 for row in rows)
    assert (
        r["valve_firings"]
        == sum(row["valve_firings"] for row in rows) + r["valve_firings_outside_steps"]
    )
    assert 0.0 <= r["declared_fraction"] <= 1.0 and 0.0 <= r["fired_fraction"] <= 1.0
    assert r["fired_steps"] <= r["declared_steps"] <= r["steps"]
    assert r["declared_samples_outside_steps"] == 0  # no load outside stance, no decision
    assert r["refused"] == {"detector": 0, "controller": 0} and r["problems"] == []
    assert sum(r["phase_of_first_declaration"].values()) == r["declared_steps"]
    assert sum(r["phase_of_firing"].values()) == r["fired_steps"]
    for row in rows:
        assert row["ic"] < row["foot_flat"] <= row["heel_off"] < row["tc"]
        assert set(row["windows"]) == set(E.WINDOWS)
        if row["declared"]:
            assert row["phase"] in E.WINDOWS
            assert 0.0 <= row["declared_stance_fraction"] <= 1.1
            assert row["estimated_load_bw"] >= 0.15  # the detector's own min_load
        if row["valve_firings"]:
            assert row["declared"]
            assert row["fired_after_ic_s"] >= row["declared_after_ic_s"] - 1e-9


def test_the_pivots_the_foot_rolls_about(baseline):
    """The IMU sits ahead of and above the heel pivot and behind the forefoot pivot."""
    heel = baseline["pivot_fits"]["heel"]
    fore = baseline["pivot_fits"]["forefoot"]
    assert heel["steps"] == fore["steps"] == 28
    hx, _, hz = heel["imu_from_pivot_m"]
    fx, _, fz = fore["imu_from_pivot_m"]
    assert 0.0 < hx < 0.12 and 0.03 < hz < 0.12
    assert -0.25 < fx < -0.05 and -0.02 < fz < hz
    # the heel-to-forefoot pivot distance of an adult foot (heel to metatarsal heads)
    assert 0.12 < hx - fx < 0.22
    # in the forefoot rocker, rolling explains the IMU's forward speed-up
    w = baseline["windows"]["forefoot_rocker"]
    assert w["contact_point_rise_mps"]["median"] < 0.25 * w["imu_rise_mps"]["median"]


LOAD_VARIANTS = (
    "peaks_1.0bw",
    "peaks_1.2bw",
    "stance_early_20ms",
    "stance_late_20ms",
    "cop_heel",
    "cop_forefoot",
)


@pytest.mark.slow  # every recording / three load variants: ~20-50 s
def test_the_result_does_not_hinge_on_the_derived_load(baseline, tmp_path):
    """GRF peaks 1.0 / 1.2 BW, stance timing +-20 ms, centre of pressure +-2.5 cm: the share
    of steps with a declared slip and with a valve firing moves by at most 10 points.

    (On the MS recordings, which the detector fires on in the forefoot rocker, moving the
    CoP forward lowers the firings: the per-bladder gauges put the push-off load on the toe
    bladder, the detector's mean-strain load estimate under-reads it and the controller's
    0.6 BW gate holds more often; docs/real-gait.md gives the numbers.)"""
    for v in LOAD_VARIANTS:
        r = E.evaluate_recording(HEALTHY_LEFT, FIXTURE, tmp_path, v)
        r.pop("_trace")
        assert r["steps"] == baseline["steps"], v
        assert abs(r["declared_fraction"] - baseline["declared_fraction"]) <= 0.1, v
        assert abs(r["fired_fraction"] - baseline["fired_fraction"]) <= 0.1, v


def test_a_variant_that_does_not_apply_is_skipped(tmp_path):
    ms = next(r for r in E.CATALOGUE if r.name == "ms_left")
    assert E.evaluate_recording(ms, FIXTURE, tmp_path, "stance_from_imu") is None
    with pytest.raises(ValueError, match="unknown variant"):
        E.evaluate_recording(ms, FIXTURE, tmp_path, "upside_down")


@pytest.fixture(scope="module")
def folder_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("real_gait")
    return out, E.evaluate_folder(FIXTURE, out, variants=("baseline",))


@pytest.mark.slow  # every recording / three load variants: ~20-50 s
def test_every_recording_is_evaluated_with_json_and_figures(folder_report):
    out, rep = folder_report
    names = {r.name for r in E.CATALOGUE}
    assert set(rep["recordings"]["baseline"]) == names
    doc = json.loads((out / "real_gait.json").read_text())
    assert set(doc["steps"]) == names
    for f in ("real_gait_steps.png", "real_gait_summary.png", "real_gait_rolling.png"):
        assert (out / f).stat().st_size > 10_000
    tot = rep["totals"]["baseline"]
    per = rep["recordings"]["baseline"].values()
    assert tot["steps"] == sum(r["steps"] for r in per) and tot["steps"] > 250
    assert tot["declared_steps"] == sum(r["declared_steps"] for r in per)
    assert tot["valve_firings"] == sum(r["valve_firings"] for r in per)
    for r in per:
        assert r["steps"] > 10, r["recording"]
        assert np.isfinite(r["declared_fraction"]) and np.isfinite(r["fired_fraction"])


# The bar of issue 9, part 3. The old detector fired on 273 of 273 real steps; the redesigned
# one (contact-point velocity, IMU-anchored impact window, rests, firing policy) fired on 5 of
# 273, with the rolling-corrected impact end and no danger at toe off on 3 of 273, with the
# importer's AHRS converged from the first sample on 3 of 273 (other steps), and with nothing
# decided while the foot turns about its vertical axis (policy.turn_rate: the three were the
# MS walk's turns) on none (docs/real-gait.md).
@pytest.mark.slow
def test_no_valve_firing_on_any_real_recording(folder_report):
    _out, rep = folder_report
    assert rep["totals"]["baseline"]["valve_firings"] == 0
    for r in rep["recordings"]["baseline"].values():
        assert r["fired_steps"] == 0 and r["valve_firings_outside_steps"] == 0, r["recording"]
