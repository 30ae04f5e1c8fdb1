"""The calibration workflow end to end: several measured runs fitted jointly, a gait run as
the measured run, and the calibrated parameters loaded by the sole_plant node (fixed seeds)."""

import json

import pytest
import yaml
from rosutil import NodeProcess, Probe

from slipsole_calibration.options import Options
from slipsole_calibration.runs_generator import generate_run
from slipsole_calibration.workflow import calibrate
from slipsole_sim.scenarios import package_share

# the horizontal-force rig with its spike at 0.25 s, 0.6 s long (test_catalogue.py)
HORIZONTAL = {
    "scenario": {
        "type": "horizontal_force",
        "duration": 0.6,
        "horizontal_force": {"spike_start": 0.25},
    }
}


def _opts():
    return Options(progress=False)


@pytest.mark.slow
def test_several_runs_are_fitted_jointly():
    """Two runs of one rig share the effect's parameter: the joint fit names it once, within
    5 %, with a narrower interval than one run alone, and brings both runs' gaps down."""
    delay = {"sensor_delay": {"sensor": "load_cell", "delay": 0.006}}
    runs = [generate_run(HORIZONTAL, delay, seed)[0] for seed in (21, 22)]
    joint = calibrate(runs, [], _opts())
    assert joint.verdict == "explained"
    assert [e.name for e in joint.effects] == ["sensor_delay"]
    e = joint.effects[0]
    assert e.parameters["delay"] == pytest.approx(0.006, rel=0.05)
    # the same candidate on the first run alone (only it: the comparison is of its interval)
    alone = calibrate(runs[:1], [], Options(progress=False, effects=("sensor_delay",)))
    assert [x.name for x in alone.effects] == ["sensor_delay"]

    def width(rep):
        lo, hi = rep.effects[0].ci["delay"]
        return hi - lo

    assert width(joint) < width(alone)
    # every channel of the joint fit is brought down, the load cell's far below its start
    for k, before in joint.rms_before.items():
        assert joint.rms_after[k] <= before * 1.001
    lc = [k for k in joint.rms_before if k.endswith("load_cell.force_x")]
    assert lc and all(joint.rms_after[k] < 0.1 * joint.rms_before[k] for k in lc)


@pytest.mark.slow
def test_gait_run_as_measured_run():
    """A gait step (gait.py) recorded by the sole's own sensors, with a viscous rise hidden."""
    doc = yaml.safe_load(open(package_share("scenarios", "gait_contaminated.yaml")))
    run, _ = generate_run(doc, {"viscous_friction": {"viscous": 0.1}}, 3)
    assert {c.split(".")[0] for c in run.channels} == {
        "wrench",
        "pressure",
        "imu_accel",
        "imu_gyro",
    }
    rep = calibrate([run], [], _opts())
    assert rep.verdict == "explained"
    assert [e.name for e in rep.effects] == ["viscous_friction"]
    assert rep.effects[0].parameters["viscous"] == pytest.approx(0.1, rel=0.05)
    base, _ = generate_run(doc, {}, 4)
    assert calibrate([base], [], _opts()).verdict == "no_discrepancy"


@pytest.mark.system
@pytest.mark.slow  # it reads a full calibration (conftest.calibrated_deflation)
def test_plant_node_loads_the_calibrated_parameters(ros_domain, tmp_path, calibrated_deflation):
    """calibrate writes calibrated_sole.yaml; sole_plant started with it as its params file
    simulates with the named effect switched on at the fitted value."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from slipsole_msgs.msg import RunSummary

    out = calibrated_deflation.out  # `calibrate RUN --holdout H --out OUT` on CSV (conftest)
    assert calibrated_deflation.rc == 0
    rep = json.loads((out / "report.json").read_text())
    assert [e["name"] for e in rep["effects"]] == ["valve_manifold_loss"]
    fitted = rep["effects"][0]["parameters"]["minor_loss_coefficient"]
    scen = tmp_path / "standing.yaml"
    scen.write_text(
        "scenario:\n  name: calibrated_probe\n  type: standing_actuation\n"
        "  duration: 0.05\n  standing_actuation: {t_fire: 0.02}\n"
    )
    summary = "sole_plant/run_summary"
    qos = QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    with Probe() as probe:
        box = probe.collect(RunSummary, summary, qos)
        node = NodeProcess(
            "slipsole_sim",
            "sole_plant",
            log_dir=tmp_path,
            ros_args=[
                "--params-file",
                str(out / "calibrated_sole.yaml"),
                "-p",
                f"scenario:={scen}",
                "-p",
                f"wait_for_subscribers:=[{summary}]",
                "-p",
                "exit_when_done:=true",
                "-p",
                "real_time_factor:=0.0",
            ],
        ).start()
        probe.wait(lambda: box or not node.alive(), 30.0, "run summary")
        probe.wait(lambda: box, 3.0, f"run summary (log: {node.log()[-2000:]})")
        probe.wait(lambda: not node.alive(), 10.0, "node exit")
        assert node.stop() == 0, node.log()
    s = json.loads(box[-1].json)
    assert s["completed"]
    assert s["sole"]["valves"]["minor_loss_coefficient"] == pytest.approx(fitted, rel=1e-9)
    assert fitted == pytest.approx(25.0, rel=0.05)
    assert s["sole"]["valves"]["minor_loss_coefficient"] != 0.0  # the base model has none
