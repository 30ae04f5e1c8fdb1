"""Naming an effect requires a discrepancy (issue 10): a sensor gain error inside the noise
floor is not named as a physical effect."""

import pytest

from slipsole_calibration.options import Options
from slipsole_calibration.runs_generator import NoiseModel, generate_run
from slipsole_calibration.workflow import calibrate

COMPRESSION = {
    "scenario": {
        "type": "compression",
        "duration": 1.0,
        "compression": {"max_compression": 0.035, "speed": 0.07},
    }
}


@pytest.mark.slow
def test_gain_error_within_the_floor_names_nothing():
    # +4 % on the force plate of a compression test at twice the datasheet noise: every
    # channel within its floor (1.09 here, as in issue 10, where outer_wall_stiffness was
    # named on BIC alone), and a better BIC there is a candidate, not a finding
    run, _ = generate_run(COMPRESSION, {}, seed=21, noise=NoiseModel(scale=2.0))
    c = run.channels["force_plate.force_z"]
    c.values = 1.04 * c.values
    rep = calibrate([run], [], Options(progress=False))
    assert max(rep.ratio_before.values()) < 1.15, rep.ratio_before
    assert rep.verdict == "no_discrepancy"
    assert rep.effects == []
    if rep.closest_candidate is not None:
        assert any("not named" in w for w in rep.warnings)
