"""The calibration workflow on generated measured runs (fixed seeds): every catalogue effect,
no effect, two effects, a confounded pair and an effect outside the catalogue.

Each run is simulated with the effect hidden, at dt / 6 with datasheet noise, bias,
quantization and jitter (runs_generator); the workflow runs on the base model with the whole
catalogue. Sizes are the thesis' discrepancies where it gives one (docs/calibration.md).
"""

import json

import pytest

from slipsole_calibration.options import Options
from slipsole_calibration.report import Report
from slipsole_calibration.runs_generator import generate_run
from slipsole_calibration.workflow import calibrate

# The rigs of the benchmark (calibrate_bench), shortened where the verdicts and the recovered
# values do not depend on the length: the compression pushed at 70 mm/s (1 s instead of 2),
# the deflation ended 0.6 s after the valves open (1.2 s), the horizontal test's spike at
# 0.25 s and 0.6 s long (1 s). The combined slip stays 1.3 s (cut at 1.0 s the viscous rise
# is left unexplained), and the filtered-noise runs are the benchmark's own (HORIZONTAL_BENCH:
# at 0.6 s both verdicts change).
COMPRESSION = {
    "scenario": {
        "type": "compression",
        "duration": 1.0,
        "compression": {"max_compression": 0.035, "speed": 0.07},
    }
}
DEFLATION = {"scenario": {"type": "standing_deflation", "duration": 1.0}}
HORIZONTAL = {
    "scenario": {
        "type": "horizontal_force",
        "duration": 0.6,
        "horizontal_force": {"spike_start": 0.25},
    }
}
HORIZONTAL_BENCH = {"scenario": {"type": "horizontal_force", "duration": 1.0}}
DROP = {"scenario": {"type": "drop_test", "duration": 0.8}}
SLIP = {"scenario": {"type": "combined_slip", "duration": 1.3}}

CASES = {
    # +100 % of the inner walls' 72 N/m (the thesis' +37 %, 27 N/m, is 0.8 noise floors on
    # this rig: named, but its parameter is not within 5 %; docs/calibration.md)
    "outer_wall_stiffness": (COMPRESSION, {"stiffness": 72.0}),
    "initial_buckling": (COMPRESSION, {"peak_force": 5.0, "peak_compression": 0.003}),
    "valve_manifold_loss": (DEFLATION, {"minor_loss_coefficient": 25.0}),  # 600 ms deflation
    "sensor_delay": (HORIZONTAL, {"sensor": "load_cell", "delay": 0.006}),  # 6 ms
    "rubber_shear": (HORIZONTAL, {"coefficient": 0.05, "time_constant": 0.3}),
    "viscous_friction": (SLIP, {"viscous": 0.1}),
    "rig_compliance": (DROP, {"frequency": 20.0, "damping_ratio": 0.1}),  # AFS ~20 Hz
    "air_film": (HORIZONTAL, {"stiffness": 1e6, "time_constant": 0.02}),
    "impact_cof_rise": (HORIZONTAL, {"rise": 0.1, "reference_force": 1000.0, "scale": 500.0}),
}


def _cal(doc, effects, seed, holdout=True, **kw):
    run, _ = generate_run(doc, effects, seed, **kw)
    hold = [generate_run(doc, effects, seed + 1000, **kw)[0]] if holdout else []
    return calibrate([run], hold, Options(progress=False))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_names_each_catalogue_effect_and_recovers_it(name, request):
    doc, true = CASES[name]
    if name == "valve_manifold_loss":
        # this case is the one the CLI test calibrates (through CSV files, conftest.py): its
        # report.json, read back, is the report
        cli = request.getfixturevalue("calibrated_deflation")
        assert (cli.doc, cli.effects, cli.seed) == (doc, {name: true}, 11)
        rep = Report.from_dict(json.loads((cli.out / "report.json").read_text()))
    else:
        rep = _cal(doc, {name: true}, seed=11)
    assert rep.verdict == "explained", rep.closest_candidate
    assert [e.name for e in rep.effects] == [name]
    e = rep.effects[0]
    if name == "sensor_delay":
        assert e.sensor == "load_cell"
    for p in e.fitted:
        assert e.parameters[p] == pytest.approx(true[p], rel=0.05), p
        lo, hi = e.ci[p]
        assert lo <= e.parameters[p] <= hi
    # the gap shrinks to the floor on the held-out run too
    for ch, after in rep.holdout_ratio_after.items():
        assert after <= 1.1 + 0.15, ch
    worst = max(rep.ratio_before.values())
    assert worst > 1.15 and max(rep.ratio_after.values()) <= 1.1


@pytest.mark.slow
@pytest.mark.parametrize(
    "doc",
    [COMPRESSION, DEFLATION, HORIZONTAL, DROP],
    ids=["compression", "deflation", "horizontal", "drop"],
)
def test_no_effect_names_nothing(doc):
    rep = _cal(doc, {}, seed=21, holdout=False)
    assert rep.verdict == "no_discrepancy"
    assert rep.effects == []


@pytest.mark.slow
def test_two_effects_are_named_one_after_the_other():
    effects = {
        "impact_cof_rise": CASES["impact_cof_rise"][1],
        "sensor_delay": CASES["sensor_delay"][1],
    }
    rep = _cal(HORIZONTAL, effects, seed=31, holdout=False)
    assert rep.verdict == "explained"
    assert sorted(e.name for e in rep.effects) == ["impact_cof_rise", "sensor_delay"]
    d = next(e for e in rep.effects if e.name == "sensor_delay")
    assert d.parameters["delay"] == pytest.approx(0.006, rel=0.05)
    r = next(e for e in rep.effects if e.name == "impact_cof_rise")
    assert r.parameters["rise"] == pytest.approx(0.1, rel=0.05)


@pytest.mark.slow
def test_confounded_pair_is_flagged():
    # at constant sliding speed, seen only after the first 150 ms, a viscous rise and a
    # fast rubber-shear build-up both add a COF proportional to the normal force
    run, _ = generate_run(HORIZONTAL, {"viscous_friction": {"viscous": 0.5}}, 41)
    for c in run.channels.values():
        keep = c.stamps >= 0.15
        c.stamps, c.values = c.stamps[keep], c.values[keep]
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "explained"
    names = {rep.effects[0].name} | set(rep.confounded_with or [])
    assert {"viscous_friction", "rubber_shear"} <= names
    assert any("cannot be told apart" in w for w in rep.warnings)


@pytest.mark.slow
@pytest.mark.parametrize(
    "doc,outside",
    [(DROP, "heavier_drop_mass"), (DEFLATION, "faster_valves")],
    ids=["heavier_drop_mass", "faster_valves"],
)
def test_effect_outside_the_catalogue_is_unexplained(doc, outside):
    rep = _cal(doc, {}, seed=51, holdout=False, outside=outside)
    assert rep.verdict == "unexplained"
    assert rep.effects == []


# ------------------------------------------------------------------ coloured (filtered) noise
def test_filtered_noise_widens_the_margins_by_its_correlation():
    """_widened: the white-noise margin times sqrt(1 + 2 sum rho^2) (hand values)."""
    from slipsole_calibration.criteria import widened

    assert widened(1.10, {"spread": 1.0}) == pytest.approx(1.10)
    assert widened(1.10, {"spread": 4.0}) == pytest.approx(1.20)
    assert widened(1.6, {}) == pytest.approx(1.6)


@pytest.mark.slow
@pytest.mark.parametrize(
    "effects", [{}, {"sensor_delay": CASES["sensor_delay"][1]}], ids=["no_effect", "sensor_delay"]
)
def test_noise_through_a_100_hz_filter(effects):
    """A lab's noise is low-passed with its signal (2nd-order Butterworth, 100 Hz of 1 kHz:
    about four samples of it are worth one independent one). Seed 0 is the benchmark's
    (calibrate_bench --quick --noise-cutoff 100): with the white-noise margins both runs were
    called 'unexplained' (and six of the nine effects were not named there)."""
    from slipsole_calibration.runs_generator import NoiseModel

    noise = NoiseModel(noise_cutoff_hz=100.0)
    rep = _cal(HORIZONTAL_BENCH, effects, seed=0, noise=noise)
    if not effects:
        assert rep.verdict == "no_discrepancy"
        return
    assert rep.verdict == "explained"
    assert [e.name for e in rep.effects] == ["sensor_delay"]
    assert rep.effects[0].parameters["delay"] == pytest.approx(0.006, rel=0.05)
