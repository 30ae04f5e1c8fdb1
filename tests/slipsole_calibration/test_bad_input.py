"""Lab-user mistakes in the files are bad input that names its cause (issue 10): unknown CSV
columns, unknown channel names in ``measurement:``, gauge pressure, a flipped sign."""

import json

import pytest

from slipsole_calibration.calibrate import main
from slipsole_calibration.measured import write_csv_run
from slipsole_calibration.options import Options
from slipsole_calibration.report import Report
from slipsole_calibration.runs_generator import generate_run
from slipsole_calibration.workflow import calibrate

DEFLATION = {"scenario": {"type": "standing_deflation", "duration": 0.5}}


def _codes(rep):
    return {d.code: d for d in rep.diagnoses}


def test_unknown_csv_columns_are_bad_input_naming_them(tmp_path):
    run, _ = generate_run(DEFLATION, {}, seed=4)
    write_csv_run(run, tmp_path / "run")
    f = tmp_path / "run" / "force_plate.csv"
    lines = f.read_text().splitlines()
    lines[0] = "stamp [s],Fx [N],Fy [N],Fz [N]"
    f.write_text("\n".join(lines) + "\n")
    rc = main([str(tmp_path / "run"), "--out", str(tmp_path / "out"), "--quiet"])
    assert rc == 2
    rep = Report.from_dict(json.loads((tmp_path / "out" / "report.json").read_text()))
    assert rep.verdict == "bad_input"
    bad = {d.channel: d.message for d in rep.diagnoses if d.code == "unknown_column"}
    assert set(bad) == {"force_plate.Fx", "force_plate.Fy", "force_plate.Fz"}
    assert "'Fz'" in bad["force_plate.Fz"] and "force_z" in bad["force_plate.Fz"]


@pytest.mark.parametrize("key", ["noise_floor", "channels"])
def test_unknown_channel_in_measurement_is_bad_input(key):
    run, _ = generate_run(DEFLATION, {}, seed=4)
    names = ["force_plate.force_z", "force_plate.Fz"]
    run.scenario_doc["measurement"][key] = (
        {n: 0.5 for n in names} if key == "noise_floor" else names
    )
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "bad_input"
    d = _codes(rep)["unknown_channel"]
    assert d.channel == "force_plate.Fz"
    assert f"measurement.{key}" in d.message and "force_plate.force_z" in d.message


def test_wrong_rig_names_gauge_pressure():
    run, _ = generate_run(DEFLATION, {}, seed=5)
    run.valve_commands = []  # the scenario's own valve event: one simulation
    for k, c in run.channels.items():
        if k.startswith("pressure"):
            c.values = c.values - 101325.0  # gauge recorded, the channel is absolute
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "bad_input"
    d = _codes(rep)["wrong_rig"]
    assert d.channel.startswith("pressure") and "gauge" in d.message, d.message


def test_wrong_rig_names_a_flipped_sign():
    run, _ = generate_run(DEFLATION, {}, seed=5)
    run.valve_commands = []
    c = run.channels["force_plate.force_z"]
    c.values = -c.values
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "bad_input"
    d = _codes(rep)["wrong_rig"]
    assert d.channel == "force_plate.force_z" and "sign is flipped" in d.message, d.message
