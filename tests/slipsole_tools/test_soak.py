"""The two-sole walking graph in real time, short (the benchmark is `python -m
slipsole_tools.soak`, 10 minutes): every figure of the report is measured and consistent, and
what must hold on any machine load holds: a controller that loses its input goes SAFE and
never opens the valves meanwhile, decisions flow again after a restart, the recorder's bag
reads after a SIGKILL. Whether the graph holds real time on this machine is a measured figure
(the plant's counted lag), asserted only where it decides the outcome."""

import json

import pytest

from slipsole_tools import soak

pytestmark = [pytest.mark.system, pytest.mark.slow]


def check_walk_figures(r):
    for foot in soak.FEET:
        f = r["feet"][foot]
        d = f["latency_imu_to_decision"]
        assert d["n"] > 500, d  # decisions on both feet (1 kHz when the plant keeps up)
        assert 0 < d["p50_ms"] <= d["p99_ms"] <= d["max_ms"]
        lag = f["plant"]["lag"]
        assert lag["ticks"] > 500 and 0 <= lag["lagging"] <= lag["ticks"]
        loss = f["loss"]
        assert loss["imu_sensor_published"] >= loss["imu_sensor_processed"] > 500
        assert loss["valve_command_sequence_gaps"] == 0
        assert loss["slip_state_lost"] == 0, loss  # reliable: none lost
        steps = f["steps"]
        assert steps["passes"] >= 2
        assert [row["gait_step"] for row in steps["rows"]] == list(range(steps["passes"]))
        refused = f["refused"]
        assert refused["detector"] == 0 and refused["firmware"] == 0
        if lag["lagging"] == 0 and d["max_ms"] < 40.0:
            # the graph kept real time: nothing may have been refused as stale
            assert refused["controller"] == {}, refused
    for name, mem in r["memory_bytes"].items():
        assert mem["start"] > 0 and mem["end"] > 0, name
    assert all(code == 0 for code in r["exit_codes"].values()), r["exit_codes"]
    assert all(b["readable"] for b in r["bags"]), r["bags"]


def test_both_feet_walk_in_real_time_measured(ros_domain, tmp_path):
    r = soak.run(30.0, tmp_path)
    (tmp_path / "soak.json").write_text(json.dumps(r, indent=2))
    check_walk_figures(r)
    assert r["walked_wall_s"] >= 30.0


def test_killed_nodes_safe_and_restarted(ros_domain, tmp_path):
    r = soak.run(3.0, tmp_path, faults=("left/slip_detector", "bag_record"))
    det = r["faults"]["left/slip_detector"]
    # input missing -> SAFE within the detector timeout (0.2 s) plus a watchdog period and
    # the diagnostics on the way; no opening while the detector was dead
    assert det["safe_after_s"] is not None and det["safe_after_s"] < 2.0, det
    assert det["opens_while_input_missing"] == 0
    assert det["decisions_resumed_after_s"] is not None, det
    bag = r["faults"]["bag_record"]["bag_after_sigkill"]
    assert bag["readable"], bag
    assert bag["counts"].get("/left/valve_controller/state", 0) > 0, bag
    assert all(b["readable"] for b in r["bags"]), r["bags"]
    if r["feet"]["left"]["plant"]["lag"]["lagging"] == 0:
        # the graph kept real time: fresh verdicts end SAFE again
        assert det["not_safe_after_s"] is not None, det
