"""An imported real recording replayed through the live detector and controller nodes."""

import subprocess

import pytest
from rosutil import NodeProcess, Probe, executable

from slipsole_common.rosnode import latched, reliable
from slipsole_msgs.msg import SlipState, ValveCommand
from slipsole_tools import imu_import as I
from slipsole_tools import real_gait_eval as E
from slipsole_tools.evaluate import evaluate_bag

FIXTURE = E.fixture_folder()
PERIOD = 1.0 / 204.8  # the recording's sample period


@pytest.mark.system
@pytest.mark.skipif(FIXTURE is None, reason="no real-gait fixture folder")
def test_the_live_graph_replays_an_imported_bag_as_evaluate_does(ros_domain, tmp_path):
    # the first 1400 samples of the healthy walk: standing, then five left strides
    lines = (FIXTURE / "imu_sample.csv").read_text().splitlines(keepends=True)[:1402]
    (tmp_path / "slice.csv").write_text("".join(lines))
    rec = E.CATALOGUE[0]
    bag = tmp_path / "bag"
    I.import_recording(tmp_path / "slice.csv", bag, E.recording_spec(rec, FIXTURE))
    off = evaluate_bag(bag, None, mass=70.0, figure=False)
    # the redesigned detector (issue 9) fires on none of these normal strides (the earlier one
    # fired on every one): offline nothing fires, and the live graph must agree
    assert off["actuation_command_s"] is None
    sim = ["-p", "use_sim_time:=true", "-p", "body_mass:=70.0"]
    det = NodeProcess("slipsole_detector", "slip_detector", log_dir=tmp_path, ros_args=sim)
    # what is compared is the decisions on the bag's data, not the controller's timing
    # hygiene: on a loaded machine slip states may trail the replayed /clock by more than
    # the default 50 ms stale limit (and 0.2 s watchdog), so both are relaxed here
    ctl = NodeProcess(
        "slipsole_valves",
        "valve_controller",
        log_dir=tmp_path,
        ros_args=sim + ["-p", "stale_limit:=1.0", "-p", "detector_timeout:=2.0"],
    )
    with Probe() as probe:
        states = probe.collect(SlipState, "slip_state", reliable(50))
        cmds = probe.collect(ValveCommand, "valve_command", latched(10))
        det.start()
        ctl.start()
        try:
            probe.wait(
                lambda: (
                    probe.node.count_subscribers("imu") >= 1
                    and probe.node.count_subscribers("slip_state") >= 2
                ),
                30.0,
                "nodes up",
            )
            player = subprocess.Popen(
                [
                    str(executable("slipsole_bags", "bag_replay")),
                    str(bag),
                    "--rate",
                    "1",
                    "--wait-for-subscribers",
                    "30",
                    "--topics",
                    "/clock",
                    "/imu",
                    "/wall_strain",
                ],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            probe.wait(lambda: player.poll() is not None, 120.0, "the replay to end")
            assert player.returncode == 0, player.stderr.read()
            seen = [-1]

            def settled():  # no new slip state for 0.5 s after the replay ended
                probe.spin(0.5)
                done = len(states) == seen[0]
                seen[0] = len(states)
                return done

            probe.wait(settled, 30.0, "the slip states to settle")
            # best effort: replayed IMU samples may be lost on a loaded machine (measured
            # 90-100 % received with other test suites running); the times below need the
            # samples around the first detection
            assert len(states) >= 0.8 * off["samples"]["imu"]
            declared = [
                s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states if s.slipping
            ]
            if off["detection_time_s"] is None:
                assert declared == [], "live declared a slide offline did not"
            else:
                assert min(declared) == pytest.approx(off["detection_time_s"], abs=PERIOD)
            assert [c for c in cmds if c.open] == [], "the live controller fired on a walk"
        finally:
            assert det.stop() == 0, det.log()
            assert ctl.stop() == 0, ctl.log()


@pytest.mark.system
@pytest.mark.parametrize("exe", ["import_imu", "real_gait_eval"])
def test_the_commands_run_where_ros2_run_finds_them(exe):
    out = subprocess.run(
        [str(executable("slipsole_tools", exe)), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()
