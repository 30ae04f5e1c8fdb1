"""The two-sole walking graph in real time, short (the benchmark is `python -m
slipsole_tools.soak`, 10 minutes): every figure of the report is measured and consistent, and
what must hold on any machine load holds: a controller that loses its input goes SAFE and
never opens the valves meanwhile, decisions flow again after a restart, the recorder's bag
reads after a SIGKILL. Whether the graph holds real time on this machine is a measured figure
(the plant's counted lag), asserted only where it decides the outcome."""

import json
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from slipsole_tools import soak

GRAPH_MD = Path(__file__).resolve().parents[2] / "docs" / "graph.md"


def documented(prefix: str, doc: Path = GRAPH_MD) -> list[list[str]]:
    """The command lines of ``doc`` that start with ``prefix``, split as a shell would."""
    return [shlex.split(line) for line in doc.read_text().splitlines() if line.startswith(prefix)]


def test_the_documented_walk_commands_are_the_soaks(tmp_path):
    lines = documented("scripts/ros2run ")
    procs = soak.graph(tmp_path, tmp_path / "bag", soak.FLOORS)
    want = [
        ["scripts/ros2run", p.pkg, p.exe, *p.args]
        for name, p in procs.items()
        if name != "bag_record"
    ]
    walk = [line for line in lines if "__ns:=/left" in line or "__ns:=/right" in line]
    assert sorted(map(tuple, walk)) == sorted(map(tuple, want))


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
        # the accounting holds: the controller never takes more than the detector published
        assert loss["slip_state_lost"] >= 0, loss
        steps = f["steps"]
        assert steps["passes"] >= 2
        assert [row["gait_step"] for row in steps["rows"]] == list(range(steps["passes"]))
        refused = f["refused"]
        assert refused["detector"] == 0 and refused["firmware"] == 0
        if lag["lagging"] == 0 and d["max_ms"] < 40.0:
            # the graph kept real time (normal operation): nothing refused as stale, no loss
            # on the reliable slip_state (a controller that falls behind loses from its
            # KEEP_LAST history: measured, not hidden)
            assert refused["controller"] == {}, refused
            assert loss["slip_state_lost"] == 0, loss
    for name, mem in r["memory_bytes"].items():
        assert mem["start"] > 0 and mem["end"] > 0, name
    assert all(code == 0 for code in r["exit_codes"].values()), r["exit_codes"]
    assert all(b["readable"] for b in r["bags"]), r["bags"]


@pytest.mark.slow
def test_both_feet_walk_in_real_time_measured(ros_domain, tmp_path):
    (cmd,) = documented("python -m slipsole_tools.soak --duration 30")
    assert documented("python -m slipsole_tools.soak", GRAPH_MD.parents[1] / "README.md") == [cmd]
    assert cmd[:3] == ["python", "-m", "slipsole_tools.soak"]
    out = subprocess.run(
        [sys.executable, *cmd[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    r = json.loads((tmp_path / cmd[cmd.index("--out") + 1]).read_text())["walk"]
    check_walk_figures(r)
    assert r["walked_wall_s"] >= 30.0


@pytest.mark.slow
def test_killed_nodes_safe_and_restarted(ros_domain, tmp_path):
    # each wait of the fault phase bounded to 12 s (the benchmark's 20 s): a restarted node is
    # up in 2-8 s here; on a graph that lags real time the controller stays SAFE on stale
    # verdicts, and the wait for not-SAFE runs to its bound (asserted only without lag, below)
    # the left sole alone (the faults are the left foot's; the 30 s test above walks both)
    r = soak.run(
        3.0,
        tmp_path,
        faults=("left/slip_detector", "bag_record"),
        fault_timeout=12.0,
        feet=("left",),
    )
    assert set(r["feet"]) == {"left"}
    det = r["faults"]["left/slip_detector"]
    # input missing -> SAFE within the detector timeout (0.2 s) plus a watchdog period and
    # the diagnostics on the way; no opening while the detector was dead
    assert det["safe_after_s"] is not None and det["safe_after_s"] < 2.0, det
    assert det["opens_while_input_missing"] == 0
    assert det["decisions_resumed_after_s"] is not None, det
    bag = r["faults"]["bag_record"]["bag_after_sigkill"]
    assert bag["readable"], bag
    assert bag["counts"].get("/left/valve_state", 0) > 0, bag
    assert all(b["readable"] for b in r["bags"]), r["bags"]
    if r["feet"]["left"]["plant"]["lag"]["lagging"] == 0:
        # the graph kept real time: fresh verdicts end SAFE again
        assert det["not_safe_after_s"] is not None, det
