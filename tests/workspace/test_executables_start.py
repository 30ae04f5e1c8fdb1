"""Every installed executable starts from where `ros2 run` finds it; nodes exit 0 on SIGINT."""

import subprocess

import pytest
from rosutil import NodeProcess, Probe, executable

pytestmark = pytest.mark.system

NODES = [
    ("slipsole_sim", "sole_plant", "sole_plant"),
    ("slipsole_detector", "slip_detector", "slip_detector"),
    ("slipsole_detector", "impulse_monitor", "impulse_monitor"),
    ("slipsole_valves", "valve_controller", "valve_controller"),
    ("slipsole_tools", "foxglove_bridge", "foxglove_bridge"),
]
COMMANDS = [
    ("slipsole_sim", "simulate"),
    ("slipsole_tools", "reproduce"),
    ("slipsole_calibration", "calibrate"),
    ("slipsole_tools", "evaluate"),
    ("slipsole_tools", "demo"),
    ("slipsole_tools", "bench"),
    ("slipsole_tools", "detector_eval"),
    ("slipsole_tools", "campaign"),
    ("slipsole_bags", "bag_record"),
    ("slipsole_bags", "bag_replay"),
    ("slipsole_bags", "bag_info"),
]


@pytest.mark.parametrize("pkg, exe, node_name", NODES)
def test_node_executable_starts_joins_the_graph_and_stops_cleanly(
    pkg, exe, node_name, ros_domain, tmp_path
):
    with Probe() as probe:
        proc = NodeProcess(pkg, exe, log_dir=tmp_path).start()
        try:
            probe.wait(
                lambda: node_name in probe.node.get_node_names(), 30.0, f"{node_name} in the graph"
            )
            assert proc.alive()
        finally:
            code = proc.stop()
        assert code == 0, proc.log()
        assert "Traceback" not in proc.log()


@pytest.mark.parametrize("pkg, exe", COMMANDS)
def test_command_executable_runs(pkg, exe):
    out = subprocess.run(
        [str(executable(pkg, exe)), "--help"], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()
