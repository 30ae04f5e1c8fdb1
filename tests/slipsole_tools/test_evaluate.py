"""Offline evaluation of the shipped bags, and the same bag replayed through the live nodes."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from rosutil import NodeProcess, Probe, executable

from slipsole_common.rosnode import latched, reliable
from slipsole_msgs.msg import SlipState, ValveCommand
from slipsole_tools.evaluate import evaluate_bag

BAGS = Path(__file__).resolve().parents[2] / "bags"
PERIOD = 1e-3  # the IMU sample period


@pytest.mark.parametrize(
    "name, slips", [("slip_stopped", True), ("slip_not_stopped", True), ("normal_step", False)]
)
def test_offline_evaluation_agrees_with_the_recorded_live_graph(name, slips, tmp_path):
    rep = evaluate_bag(BAGS / name, tmp_path, mass=70.0)
    assert (tmp_path / "evaluation.json").exists() and (tmp_path / "evaluation.png").exists()
    assert rep["samples"]["imu"] > 600 and rep["refused"]["detector"] == 0
    if slips:
        assert rep["detection_time_s"] == pytest.approx(rep["live_detection_time_s"], abs=PERIOD)
        assert rep["actuation_command_s"] == pytest.approx(
            rep["live_actuation_command_s"], abs=PERIOD
        )
        assert rep["impulse_reports"], "one friction-impulse report per actuation"
    else:
        assert rep["detection_time_s"] is None and not rep["actuated"]
        assert rep.get("live_detection_time_s") is None


def test_rig_bag_carries_the_force_plate_and_load_cell():
    from slipsole_bags.bagio import BagReader

    with BagReader(BAGS / "rig_drop_test") as r:
        fz = [o.wrench.force.z for m, o in r.decoded(topics=["/force_plate"])]
        n_load = sum(1 for _ in r.messages(topics=["/load_cell"]))
    assert len(fz) > 700 and n_load == len(fz)
    assert max(fz) > 2000.0  # 40.6 kg falling 40 mm onto the holed bladders


@pytest.mark.system
def test_the_same_bag_through_the_live_nodes_gives_the_same_times(ros_domain, tmp_path):
    name = "slip_not_stopped"
    off = evaluate_bag(BAGS / name, None, mass=70.0)
    sim = ["-p", "use_sim_time:=true", "-p", "body_mass:=70.0"]
    det = NodeProcess("slipsole_detector", "slip_detector", log_dir=tmp_path, ros_args=sim)
    ctl = NodeProcess("slipsole_valves", "valve_controller", log_dir=tmp_path, ros_args=sim)
    with Probe() as probe:
        # a deep reader history: the probe in this process may stall under load (the first
        # run of a fresh clone compiles the numba kernels on both workers meanwhile)
        states = probe.collect(SlipState, "slip_state", reliable(1000))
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
            # the bag's own /clock is the plant's sim time; played at the recorded pace (at 2x,
            # on a fresh clone's first loaded run, 60 of 632 slip states were lost on the way)
            player = subprocess.Popen(
                [
                    str(executable("slipsole_bags", "bag_replay")),
                    str(BAGS / name),
                    "--rate",
                    "1",
                    "--wait-for-subscribers",
                    "30",
                    "--topics",
                    "/clock",
                    "/imu",
                    "/wall_strain",
                    "/valve_state",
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
            # best effort: a replayed IMU sample may be lost under load, but not many
            assert len(states) >= 0.95 * off["samples"]["imu"]
            live_det = min(
                s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states if s.slipping
            )
            opens = [c for c in cmds if c.open]
            assert opens, "the live controller fired"
            live_cmd = opens[0].header.stamp.sec + opens[0].header.stamp.nanosec * 1e-9
            assert live_det == pytest.approx(off["detection_time_s"], abs=PERIOD)
            assert live_cmd == pytest.approx(off["actuation_command_s"], abs=PERIOD)
        finally:
            assert det.stop() == 0, det.log()
            assert ctl.stop() == 0, ctl.log()


def test_evaluate_names_a_missing_topic_and_reads_a_truncated_bag(tmp_path):
    exe = str(executable("slipsole_tools", "evaluate"))
    # a bag without the IMU: a clear error naming it, exit 2, nothing written
    from slipsole_bags.bagio import BagReader, BagWriter

    src = BAGS / "normal_step"
    only = tmp_path / "no_imu"
    with BagReader(src) as r, BagWriter(only) as w:
        topics = {t.name: t for t in r.select()}
        keep = ["/ground_wrench", "/wall_strain"]
        ids = {
            t: w.add_topic(t, topics[t].type, msgdef=topics[t].msgdef, qos=topics[t].qos)
            for t in keep
        }
        for m in r.messages(topics=keep):
            w.write(ids[m.topic], m.stamp_ns, m.data)
    res = subprocess.run(
        [exe, str(only), "--out", str(tmp_path / "e1")], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 2
    assert "/imu" in res.stderr and not (tmp_path / "e1" / "evaluation.json").exists()
    # a truncated storage file: what is readable is still evaluated, the damage reported
    cut = tmp_path / "cut"
    shutil.copytree(src, cut)
    f = next(cut.glob("*.mcap"))
    data = f.read_bytes()
    f.write_bytes(data[: len(data) * 2 // 3])
    res = subprocess.run(
        [exe, str(cut), "--out", str(tmp_path / "e2")], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    rep = json.loads((tmp_path / "e2" / "evaluation.json").read_text())
    assert 0 < rep["samples"]["imu"] < 640
    assert rep["problems"]
