"""Valve controller core (slipsole_valves.controller): the state machine, ROS-free.

Times are seconds on a made-up node clock; every input is stamped at the clock
unless the test is about stamps. Deterministic, no ROS.
"""

import ast
import math
from pathlib import Path

import pytest
import yaml

from slipsole_common import schema
from slipsole_valves import controller as vc
from slipsole_valves.controller import Command, ControllerConfig, Health, State, ValveController

W = 70.0 * vc.G  # N, default body weight (686.47 N)
LOADED = 0.8 * W  # N, above the default 0.6 W threshold
T0 = 100.0  # s


def slip(
    c,
    t,
    slipping=True,
    conf=0.9,
    stance=True,
    force=LOADED,
    v=0.3,
    frame="sole_link",
    now=None,
    **kw,
):
    return c.on_slip_state(
        t, slipping, conf, stance, force, v, frame, t if now is None else now, **kw
    )


def valve(
    c,
    t,
    empty=(False,) * 4,
    seq=1,
    now=None,
    pressure=(101325.0,) * 4,
    fraction=(0.0,) * 4,
    open_=(False,) * 4,
):
    return c.on_valve_state(
        t, seq, list(open_), list(fraction), list(empty), list(pressure), t if now is None else now
    )


def fired(t=T0, **cfg):
    """A controller that has just fired at t (its open command returned too)."""
    c = ValveController(ControllerConfig(**cfg))
    assert slip(c, t - 0.002, slipping=False) is None
    cmd = slip(c, t)
    assert cmd is not None and cmd.open
    return c, cmd


# ------------------------------------------------------------------ config


def test_config_defaults_weight_and_threshold():
    cfg = ControllerConfig()
    assert cfg.body_mass == 70.0 and cfg.load_fraction == 0.6 and cfg.bladder_mask == 15
    assert cfg.weight == pytest.approx(686.4655)  # 70 kg * 9.80665 m/s^2
    assert cfg.fire_threshold == pytest.approx(0.6 * 686.4655)
    assert ControllerConfig(body_weight=800.0).weight == 800.0  # N given: mass ignored
    # the schema covers exactly the config's fields, each with a description
    assert {e.name for e in schema.entries(cfg)} == set(cfg.to_dict())
    assert all(e.desc for e in schema.entries(cfg))


@pytest.mark.parametrize(
    "field,value",
    [
        ("load_fraction", -0.1),
        ("min_confidence", 1.5),
        ("stale_limit", math.nan),
        ("detector_timeout", 0.0),
        ("bladder_mask", 0),
        ("bladder_mask", 16),
        ("recovery_count", 1.5),
        ("armed_on_start", 1),
        ("sole_frame", ""),
        ("body_mass", "x"),
    ],
)
def test_config_rejects_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ControllerConfig(**{field: value})


def test_config_from_yaml_params_file():
    text = """
valve_controller:
  ros__parameters:
    use_sim_time: true
    watchdog_period: 0.01
    body_mass: 80
    load_fraction: 0.5
    bladder_mask: 5
    armed_on_start: false
"""
    params = yaml.safe_load(text)["valve_controller"]["ros__parameters"]
    cfg = ControllerConfig.from_mapping(params)
    assert cfg.body_mass == 80.0 and isinstance(cfg.body_mass, float)
    assert cfg.bladder_mask == 5 and cfg.armed_on_start is False
    with pytest.raises(ValueError, match="bogus"):
        ControllerConfig.from_mapping({"bogus": 1})


# ------------------------------------------------------------------ firing


def test_fires_once_per_stance_with_mask_stamp_and_sequence():
    c = ValveController()
    assert c.state == State.IDLE
    assert slip(c, T0, slipping=False) is None
    assert c.state == State.ARMED
    cmd = slip(c, T0 + 0.001)
    assert cmd == Command(1, 15, True, cmd.reason, T0 + 0.001)
    assert "slip" in cmd.reason and c.state == State.FIRED and c.firings == 1
    # still in the same stance: never a second open
    for k in range(2, 50):
        assert slip(c, T0 + 0.001 * k) is None
    assert c.state == State.FIRED and c.sequence == 1
    assert c.valve_open == [True] * 4


@pytest.mark.parametrize(
    "kw",
    [
        dict(slipping=False),
        dict(conf=0.49),
        dict(stance=False),
        dict(force=0.59 * W),
    ],
)
def test_does_not_fire_unless_slipping_confident_loaded_in_stance(kw):
    c = ValveController()
    assert slip(c, T0, **kw) is None
    assert c.state == State.ARMED and c.sequence == 0


def test_load_rule_boundary_and_custom_mask():
    c = ValveController(
        ControllerConfig(body_weight=1000.0, load_fraction=0.5, bladder_mask=0b0101)
    )
    assert slip(c, T0, force=499.999) is None
    cmd = slip(c, T0 + 0.001, force=500.0)  # exactly 0.5 * 1000 N fires
    assert cmd.bladder_mask == 0b0101 and cmd.open
    assert c.valve_open == [True, False, True, False]


def test_close_on_stance_exit_and_rearm_after_refill_report():
    c, first = fired()
    t = T0 + 0.05
    assert valve(c, t, empty=(True,) * 4) is None  # firmware: bladders vented
    close = slip(c, t + 0.01, stance=False, slipping=False)  # foot lifts: close
    assert close == Command(2, 15, False, close.reason, t + 0.01)
    assert "stance ended" in close.reason and c.state == State.REFILLING
    assert slip(c, t + 0.02, stance=False) is None  # no re-arm before the refill
    assert c.state == State.REFILLING
    assert valve(c, t + 0.03, empty=(False, True, False, False)) is None
    assert c.state == State.REFILLING  # one still empty
    valve(c, t + 0.04)  # all refilled
    assert c.state == State.ARMED
    again = slip(c, t + 0.05)  # next stance fires again
    assert again.sequence == 3 and again.open


def test_timed_close_in_long_stance_then_rearm_needs_swing():
    c, _ = fired(open_duration=0.2, detector_timeout=5.0)
    assert c.tick(T0 + 0.199) is None
    close = c.tick(T0 + 0.2)
    assert close.sequence == 2 and not close.open and "open_duration" in close.reason
    assert close.stamp == T0 + 0.2
    valve(c, T0 + 0.21, empty=(True,) * 4)
    valve(c, T0 + 0.22)  # refilled (reported) ...
    assert slip(c, T0 + 0.23) is None  # ... but same stance: no re-arm
    assert c.state == State.REFILLING
    assert slip(c, T0 + 0.24, stance=False, slipping=False) is None  # swing
    assert c.state == State.ARMED
    assert slip(c, T0 + 0.3).sequence == 3


def test_refill_time_stands_in_when_firmware_never_reports_empty():
    c, _ = fired(refill_time=0.3, detector_timeout=5.0)
    slip(c, T0 + 0.1, stance=False, slipping=False)  # close at T0 + 0.1
    assert c.state == State.REFILLING
    assert c.tick(T0 + 0.399) is None and c.state == State.REFILLING
    c.tick(T0 + 0.4)
    assert c.state == State.ARMED


# ------------------------------------------------------------------ bad input

BAD = [
    ("slip_state/nan", dict(conf=math.nan)),
    ("slip_state/nan", dict(force=math.inf)),
    ("slip_state/nan", dict(v=-math.inf)),
    ("slip_state/nan", dict(slip_distance=math.nan)),
    ("slip_state/range", dict(conf=1.5)),
    ("slip_state/frame", dict(frame="world")),
    ("slip_state/stale", dict(now=T0 + 0.051)),
    ("slip_state/future", dict(now=T0 - 0.051)),
]


@pytest.mark.parametrize("reason,kw", BAD)
def test_bad_slip_state_never_fires_and_is_counted(reason, kw):
    c = ValveController()
    if kw.get("now", 0) is None:
        assert c.on_slip_state(T0, True, 0.9, True, LOADED, 0.3, "sole_link", None) is None
    else:
        assert slip(c, T0, **kw) is None
    assert c.rejections == {reason: 1} and c.last_rejection == reason
    assert c.last_outcome.startswith(f"rejected {reason}")
    assert c.accepted == 0 and c.sequence == 0
    # survives: the next valid input fires, as the first command
    assert slip(c, T0 + 0.001).sequence == 1


def test_before_the_first_clock_inputs_wait_counted_without_a_rejection():
    c = ValveController()
    assert c.on_slip_state(T0, True, 0.9, True, LOADED, 0.3, "sole_link", None) is None
    assert c.on_valve_state(T0, 0, [False] * 4, [0.0] * 4, [False] * 4, [1e5] * 4, None) is None
    assert c.before_clock == {"slip_state": 1, "valve_state": 1}
    assert c.rejections == {} and c.rejected_total == 0 and c.last_rejection == ""
    assert c.accepted == 0 and c.sequence == 0 and c.state == State.IDLE
    assert "waiting for the first clock" in c.health().message
    assert c.summary()["before_clock"] == {"slip_state": 1, "valve_state": 1}
    assert slip(c, T0 + 0.001).sequence == 1  # the clock runs: the next valid input fires


def test_a_clock_that_stops_after_it_ran_is_a_rejection():
    c = ValveController()
    assert slip(c, T0, slipping=False) is None
    assert c.on_slip_state(T0 + 0.001, True, 0.9, True, LOADED, 0.3, "sole_link", None) is None
    assert c.rejections == {"slip_state/no_clock": 1} and c.last_rejection == "slip_state/no_clock"
    assert c.last_outcome.startswith("rejected slip_state/no_clock")
    assert c.sequence == 0 and c.before_clock == {"slip_state": 0, "valve_state": 0}
    assert slip(c, T0 + 0.002).sequence == 1


def test_a_restarted_controller_numbers_after_the_firmwares_last_applied_command():
    c = ValveController()
    assert c.on_valve_state(T0, 6, [True] * 4, [1.0] * 4, [False] * 4, [1e5] * 4, T0) is None
    assert slip(c, T0 + 0.001).sequence == 7  # the firmware applied 6 of a predecessor


def test_nan_stamp_and_out_of_order_stamps():
    c = ValveController()
    assert slip(c, math.nan, now=T0) is None
    assert c.last_rejection == "slip_state/nan"
    assert slip(c, T0, slipping=False) is None
    assert slip(c, T0, now=T0 + 0.001) is None  # equal stamp
    assert slip(c, T0 - 0.001, now=T0 + 0.001) is None  # older stamp
    assert c.rejections == {"slip_state/nan": 1, "slip_state/out_of_order": 2}
    assert c.sequence == 0
    # a rejected future stamp does not move the order reference
    assert slip(c, T0 + 5.0, now=T0 + 0.002) is None
    assert c.last_rejection == "slip_state/future"
    assert slip(c, T0 + 0.002).sequence == 1


def test_bad_valve_state_rejected_and_never_acts():
    c, _ = fired()
    n = c.rejected_total
    assert valve(c, T0 + 0.01, pressure=(math.nan, 1e5, 1e5, 1e5)) is None
    assert c.last_rejection == "valve_state/nan"
    assert (
        c.on_valve_state(T0 + 0.01, 1, [False] * 3, [0.0] * 3, [False] * 3, [1e5] * 3, T0 + 0.01)
        is None
    )
    assert c.last_rejection == "valve_state/size"
    valve(c, T0 + 0.02, empty=(True,) * 4)
    assert valve(c, T0 + 0.02) is None  # same stamp again
    assert c.last_rejection == "valve_state/out_of_order"
    assert valve(c, T0 - 1.0, now=T0 + 0.03) is None
    assert c.last_rejection == "valve_state/stale"
    assert c.rejected_total == n + 4 and c.sequence == 1 and c.bladder_empty == [True] * 4


# ------------------------------------------------------------------ watchdog


def test_detector_silence_safe_then_recovery_rule():
    c = ValveController(ControllerConfig(detector_timeout=0.2, recovery_count=3))
    assert c.tick(T0) is None and c.state == State.IDLE  # no watchdog before first input
    assert c.tick(T0 + 10.0) is None and c.state == State.IDLE
    t = T0 + 10.0
    slip(c, t, slipping=False)
    c.tick(t + 0.199)
    assert c.state == State.ARMED  # within the timeout
    c.tick(t + 0.201)
    assert c.state == State.SAFE and c.faults == 1
    h = c.health()
    assert h.level == Health.ERROR and "SAFE" in h.message and "never fires" in h.message
    # slip states resume: a slip during recovery does not fire
    t += 1.0
    assert slip(c, t) is None and slip(c, t + 0.001) is None
    assert c.state == State.SAFE
    assert slip(c, t + 0.002, conf=math.nan) is None  # a rejection restarts the count
    assert slip(c, t + 0.003) is None and slip(c, t + 0.004) is None
    assert c.state == State.SAFE
    cmd = slip(c, t + 0.005)  # 3rd valid in a row: ARMED, fires
    assert cmd.sequence == 1 and c.state == State.FIRED
    assert any("recovered" in text for _, text in c.events)


def test_only_stale_verdicts_are_as_good_as_none_safe():
    c = ValveController(ControllerConfig(detector_timeout=0.2, recovery_count=2))
    t = T0
    for k in range(30):  # every verdict 60 ms old (stale_limit 50 ms), 10 ms apart
        assert slip(c, t + 0.01 * k, now=t + 0.01 * k + 0.06) is None
        c.tick(t + 0.01 * k + 0.06)
    assert c.accepted == 0 and c.rejections == {"slip_state/stale": 30}
    assert c.state == State.SAFE and c.faults == 1 and c.level() == Health.ERROR
    assert slip(c, t + 0.4) is None and slip(c, t + 0.401).sequence == 1  # fresh ones: back


def test_safe_sends_no_command_and_keeps_the_firing_latch():
    c, _ = fired(detector_timeout=0.1, recovery_count=2, open_duration=0.3)
    assert c.tick(T0 + 0.2) is None and c.state == State.SAFE
    assert c.tick(T0 + 0.5) is None  # timed close not sent in SAFE
    assert slip(c, T0 + 0.6, stance=False, slipping=False) is None
    close = slip(c, T0 + 0.601, stance=False, slipping=False)  # recovered: pending close now
    assert close.sequence == 2 and not close.open
    assert c.state == State.REFILLING  # latch kept: no re-fire


def test_arm_service_semantics():
    c = ValveController()
    ok, msg = c.arm(False)
    assert ok and "disarmed" in msg
    ok, msg = c.arm(False)
    assert ok and "already disarmed" in msg
    assert c.state == State.DISARMED and c.health().level == Health.WARN
    assert slip(c, T0) is None and c.sequence == 0
    ok, msg = c.arm(True)
    assert ok and "armed" in msg and c.state == State.ARMED
    assert slip(c, T0 + 0.001).sequence == 1
    c2 = ValveController(ControllerConfig(armed_on_start=False))
    assert c2.state == State.DISARMED


def test_health_warns_on_recent_rejection_then_ok():
    c = ValveController(ControllerConfig(warn_hold=1.0))
    slip(c, T0, slipping=False)
    assert c.health(T0).level == Health.OK
    slip(c, T0 + 0.1, frame="base_link")
    h = c.health(T0 + 0.1)
    values = dict(h.values)
    assert h.level == Health.WARN and "slip_state/frame" in h.message
    assert values["last_rejection"] == "slip_state/frame"
    assert values["rejected/slip_state/frame"] == "1" and values["state"] == "ARMED"
    assert c.health(T0 + 1.2).level == Health.OK
    assert c.summary()["rejections"] == {"slip_state/frame": 1}


def _imports(path):
    with open(path, encoding="utf-8") as fh:
        source = fh.read()
    tree = ast.parse(source)
    names = [a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names]
    names += [node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    return {x.split(".")[0] for x in names}, source


def test_core_imports_neither_sim_nor_ros_and_node_never_sees_truth():
    names, _ = _imports(vc.__file__)
    assert not names & {"slipsole_sim", "rclpy", "slipsole_msgs"}
    node_file = Path(vc.__file__).parent / "nodes" / "valve_controller.py"
    names, source = _imports(node_file)
    assert "slipsole_sim" not in names
    assert "PlantTruth" not in source and "'truth'" not in source
