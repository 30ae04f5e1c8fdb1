"""Layout of the built workspace: what `ros2 run`, `ros2 pkg` and nodes rely on.

Run against the built workspace (`make test` sources install/setup.bash and
puts the venv prefix on AMENT_PREFIX_PATH).
"""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import (
    get_package_prefix,
    get_package_share_directory,
    get_packages_with_prefixes,
)

REPO = Path(__file__).resolve().parents[2]

EXECUTABLES = {
    "slipsole_sim": ["sole_plant", "simulate"],
    "slipsole_detector": ["slip_detector", "impulse_monitor"],
    "slipsole_valves": ["valve_controller"],
    "slipsole_bags": ["bag_record", "bag_replay", "bag_info"],
    "slipsole_calibration": ["calibrate"],
    "slipsole_tools": [
        "demo",
        "reproduce",
        "evaluate",
        "bench",
        "detector_eval",
        "foxglove_bridge",
        "campaign",
    ],
}
PACKAGES = ["slipsole_msgs", "slipsole_common", *EXECUTABLES]

MESSAGE_TYPES = [
    "SlipState",
    "ValveCommand",
    "ValveState",
    "WallStrain",
    "FrictionImpulseReport",
    "PlantTruth",
    "RunSummary",
]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_registered_in_ament_index(pkg):
    prefixes = get_packages_with_prefixes()
    assert pkg in prefixes, f"{pkg} not in the ament index (AMENT_PREFIX_PATH)"
    prefix = get_package_prefix(pkg)
    assert Path(prefix, "share", "ament_index", "resource_index", "packages", pkg).is_file()
    assert Path(get_package_share_directory(pkg), "package.xml").is_file()


def test_ros_packages_from_venv_are_found():
    # the venv prefix must be on AMENT_PREFIX_PATH besides the workspace
    for pkg in ("rclpy", "std_msgs", "builtin_interfaces", "rmw_fastrtps_cpp"):
        assert get_package_prefix(pkg)


@pytest.mark.parametrize(
    "pkg,exe", [(pkg, exe) for pkg, exes in EXECUTABLES.items() for exe in exes]
)
def test_executable_installed_where_ros2_run_looks(pkg, exe):
    path = Path(get_package_prefix(pkg), "lib", pkg, exe)
    assert path.is_file(), f"{path} missing"
    assert os.access(path, os.X_OK), f"{path} not executable"


@pytest.mark.parametrize("pkg", list(EXECUTABLES))
def test_python_package_importable(pkg):
    module = __import__(pkg)
    # imported from the workspace, not from some other copy
    assert str(REPO) in str(Path(module.__path__[0]).resolve())


@pytest.mark.parametrize("pkg", PACKAGES)
def test_source_package_xml_is_valid(pkg):
    from catkin_pkg.package import parse_package

    package = parse_package(str(REPO / "src" / pkg / "package.xml"))  # validates
    assert package.name == pkg
    assert package.package_format == 3
    assert package.licenses == ["Apache-2.0"]


def test_sim_share_has_config_and_scenarios():
    share = Path(get_package_share_directory("slipsole_sim"))
    assert (share / "config").is_dir()
    assert (share / "scenarios").is_dir()
    src = REPO / "src" / "slipsole_sim"
    for sub in ("config", "scenarios"):
        for yaml_file in (src / sub).glob("*.yaml"):
            assert (share / sub / yaml_file.name).is_file(), f"{yaml_file.name} not installed"


def _filled(msg_type):
    """An instance of msg_type with some non-default field values."""
    from slipsole_msgs import msg as m

    msg = msg_type()
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 345
    msg.header.frame_id = "sole"
    if msg_type is m.SlipState:
        msg.slipping = True
        msg.confidence = 0.75
        msg.slip_velocity = 0.42
        msg.slip_distance = 0.013
        msg.onset_stamp.sec = 11
        msg.in_stance = True
        msg.estimated_normal_force = 650.0
    elif msg_type is m.ValveCommand:
        msg.sequence = 7
        msg.bladder_mask = 0b1011
        msg.open = True
        msg.reason = "slip onset"
    elif msg_type is m.ValveState:
        msg.last_sequence = 7
        msg.valve_open = [True, False, True, True]
        msg.open_fraction = [1.0, 0.0, 0.5, 0.25]
        msg.bladder_empty = [False, False, True, False]
        msg.pressure = [101325.0, 150000.0, 101325.0, 120000.0]
        msg.state = m.ValveState.FIRED
        msg.detail = "fired"
    elif msg_type is m.WallStrain:
        msg.strain = [1e-4, -2e-4, 3.5e-5]
        msg.gauge_names = ["heel_l", "heel_r", "toe"]
    elif msg_type is m.FrictionImpulseReport:
        msg.actuation_stamp.sec = 11
        msg.impact_stamp.nanosec = 5
        msg.cof_peak = 0.6
        msg.required_cof_peak = 0.3
        msg.impulse_loss = 1.5
        msg.impulse_gain = 2.5
        msg.net_momentum_change = 1.0
        msg.net_velocity_change = 0.0125
        msg.stopping_time = 0.08
        msg.stopping_distance = 0.01
        msg.peak_slip_velocity = 0.4
        msg.slip_distance = 0.012
        msg.dangerous = True
        msg.detail = "ok"
    elif msg_type is m.PlantTruth:
        msg.m1_position = [0.1, 0.02]
        msg.m1_velocity = [0.5, -0.1]
        msg.m2_position = [0.1, 0.0]
        msg.m2_velocity = [0.4, 0.0]
        msg.gap = 0.02
        msg.normal_force_ground = 700.0
        msg.friction_force_ground = 120.0
        msg.normal_force_contact = 690.0
        msg.pressure = [101325.0] * 4
        msg.moles = [1e-3, 1e-3, 2e-3, 0.0]
        msg.stuck_ground = False
        msg.stuck_inner = True
        msg.slipping = True
        msg.slip_onset_time = 0.25
    elif msg_type is m.RunSummary:
        msg.json = '{"slip_distance": 0.012}'
    else:  # pragma: no cover - a new type must be added above
        raise AssertionError(f"no test values for {msg_type.__name__}")
    return msg


def _assert_same(a, b):
    for field in a.get_fields_and_field_types():
        va, vb = getattr(a, field), getattr(b, field)
        if isinstance(va, np.ndarray) or isinstance(vb, np.ndarray):
            np.testing.assert_array_equal(np.asarray(va), np.asarray(vb), err_msg=field)
        else:
            assert va == vb, field


@pytest.mark.parametrize("name", MESSAGE_TYPES)
def test_message_serialization_round_trip(name):
    from rclpy.serialization import deserialize_message, serialize_message

    from slipsole_msgs import msg as m

    msg_type = getattr(m, name)
    default = msg_type()  # default-constructible
    assert msg_type.get_fields_and_field_types()["header"] == "std_msgs/Header"
    assert deserialize_message(serialize_message(default), msg_type) == default

    msg = _filled(msg_type)
    data = serialize_message(msg)
    assert isinstance(data, bytes) and data
    back = deserialize_message(data, msg_type)
    _assert_same(msg, back)
    assert back == msg


def test_message_field_types_and_constants():
    from slipsole_msgs import msg as m

    fields = m.ValveState.get_fields_and_field_types()
    assert fields["valve_open"] == "boolean[4]"
    assert fields["open_fraction"] == "double[4]"
    assert fields["pressure"] == "double[4]"
    constants = {"IDLE": 0, "ARMED": 1, "FIRED": 2, "REFILLING": 3, "SAFE": 4, "DISARMED": 5}
    for constant, value in constants.items():
        assert getattr(m.ValveState, constant) == value
    assert m.SlipState.get_fields_and_field_types()["confidence"] == "float"
    assert m.SlipState.get_fields_and_field_types()["onset_stamp"] == "builtin_interfaces/Time"
    assert m.PlantTruth.get_fields_and_field_types()["moles"] == "double[4]"
    assert m.WallStrain.get_fields_and_field_types()["gauge_names"] == "sequence<string>"
    assert m.ValveCommand.get_fields_and_field_types()["bladder_mask"] == "uint8"


@pytest.mark.system
def test_ros2run_resolves_executables():
    ros2run = REPO / "scripts" / "ros2run"
    expected = Path(
        get_package_prefix("slipsole_valves"), "lib", "slipsole_valves", "valve_controller"
    )
    out = subprocess.run(
        [str(ros2run), "--prefix", "echo", "slipsole_valves", "valve_controller", "x"],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert out.stdout.strip() == f"{expected} x"

    missing = subprocess.run(
        [str(ros2run), "slipsole_valves", "no_such_exe"],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert missing.returncode != 0
    assert "No executable found" in missing.stderr

    no_pkg = subprocess.run(
        [str(ros2run), "no_such_pkg", "x"],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert no_pkg.returncode != 0
    assert "Package 'no_such_pkg' not found" in no_pkg.stderr
