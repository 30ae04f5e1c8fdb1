"""Fixtures shared by the calibration tests: one full CLI calibration that several tests read."""
import pytest

from slipsole_calibration.calibrate import main
from slipsole_calibration.measured import write_csv_run
from slipsole_calibration.runs_generator import generate_run

DEFLATION = {"scenario": {"type": "standing_deflation", "duration": 1.2}}


@pytest.fixture(scope="session")
def calibrated_deflation(tmp_path_factory):
    """`calibrate RUN --out OUT --quiet` on a CSV standing-deflation run with a valve-manifold
    loss (K = 25) hidden: (exit status, OUT). Read by the CLI test and the plant-node test."""
    d = tmp_path_factory.mktemp("calibrated_deflation")
    run, _ = generate_run(DEFLATION, {"valve_manifold_loss": {"minor_loss_coefficient": 25.0}},
                          seed=7)
    write_csv_run(run, d / "run")
    rc = main([str(d / "run"), "--out", str(d / "out"), "--quiet"])
    return rc, d / "out"
