"""Fixtures shared by the calibration tests: one full CLI calibration that several tests read."""

from types import SimpleNamespace

import pytest

from slipsole_calibration.calibrate import main
from slipsole_calibration.measured import write_csv_run
from slipsole_calibration.runs_generator import generate_run

# test_catalogue.py's valve-manifold case: the deflation ended 0.6 s after the valves open
DEFLATION = {"scenario": {"type": "standing_deflation", "duration": 1.0}}
VALVE_LOSS = {"valve_manifold_loss": {"minor_loss_coefficient": 25.0}}


@pytest.fixture(scope="session")
def calibrated_deflation(tmp_path_factory):
    """`calibrate RUN --holdout HELD_OUT --out OUT --quiet` on CSV standing-deflation runs with
    a valve-manifold loss (K = 25) hidden, seeds 11 and 1011 (test_catalogue.py's case).

    Read by the CLI test, the plant-node test and the catalogue test of this effect: returns
    rc (exit status), out (the output folder), doc, effects and seed of the runs."""
    d = tmp_path_factory.mktemp("calibrated_deflation")
    for name, seed in (("run", 11), ("holdout", 1011)):
        run, _ = generate_run(DEFLATION, VALVE_LOSS, seed=seed)
        write_csv_run(run, d / name)
    rc = main([str(d / "run"), "--holdout", str(d / "holdout"), "--out", str(d / "out"), "--quiet"])
    return SimpleNamespace(rc=rc, out=d / "out", doc=DEFLATION, effects=VALVE_LOSS, seed=11)
