"""The closed-loop answer of issue 13 (slipsole_tools.film_answer): the ROS-free closed loop
reproduces the live graph's demo, and one floor cell runs end to end."""

import copy
import math

import numpy as np
import pytest
import yaml

from slipsole_sim import gait
from slipsole_sim.plant import simulate
from slipsole_sim.scenarios import load_scenario, package_share, scenario_from_dict
from slipsole_tools import film_answer as FA


def test_closed_loop_reproduces_the_live_graphs_former_demo():
    # README "The main job", measured with `make demo` (the live graph, lockstep) on the
    # scenario with the illustrative impact_cof_rise 0.1: armed 10.3 cm / 0.435 m/s,
    # disarmed 19.1 cm / 0.642 m/s; measured before the foot rolled (issue 9), so on the flat
    # foot's IMU
    path = package_share("scenarios", "demo_heel_slip.yaml")
    doc = yaml.safe_load(path.read_text())
    doc["scenario"]["gait"]["foot"] = {"rolling": False}
    sc = scenario_from_dict(doc, str(path), path.parent)
    sc.setup.params.ground_friction.impact_cof_rise = 0.1
    sc.setup.params.ground_friction.impact_cof_ref = 1000.0
    sc.setup.params.ground_friction.impact_cof_scale = 500.0
    sc.setup.params.floor.contaminant = "dry"
    r0, c0, _ = FA.closed_loop(sc, armed=False)
    assert c0 == []
    onset = gait.annotate_truth(r0, sc.setup)["onset_time"]
    ra, cmds, runs = FA.closed_loop(sc, armed=True)
    d, a = FA.slip_measures(r0, onset), FA.slip_measures(ra, onset)
    assert d["slip_distance_m"] == pytest.approx(0.191, abs=5e-4)
    assert d["peak_speed_mps"] == pytest.approx(0.642, abs=5e-4)
    # armed: 10.3 cm / 0.435 m/s with the detector of that measurement (declared 25 ms after
    # onset); the redesigned detector (issue 9) fires later on this slip and the closed loop
    # measures 10.6 cm: the illustrative rise still nearly halves the slide
    assert 0.09 < a["slip_distance_m"] < d["slip_distance_m"] - 0.07
    assert a["peak_speed_mps"] < d["peak_speed_mps"] - 0.15
    opens = [c for c in cmds if c["open"]]
    assert len(opens) == 1 and opens[0]["mask"] == 0b1111
    assert opens[0]["apply"] == pytest.approx(opens[0]["stamp"] + FA.firmware_latency())
    assert runs >= 2  # the fixed point needs the armed re-run to confirm the commands


def test_closed_loop_is_causal_and_settled():
    sc = FA.floor_setup("glycerol_90", "worn", flow=10.0)
    r0, _, _ = FA.closed_loop(sc, armed=False)
    ra, cmds, _ = FA.closed_loop(sc, armed=True)
    t_apply = min(c["apply"] for c in cmds if c["open"])
    before = r0["t"] < t_apply - 1e-9
    # identical up to the first actuation: nothing the armed controller does acts earlier
    np.testing.assert_array_equal(ra.data[before], r0.data[before])
    # the settled run is the plant run with its own commands, and on it the controller
    # sends exactly those commands again (the fixed point)
    s = copy.copy(sc.setup)
    s.valve_events = [(c["apply"], c["mask"], c["open"]) for c in cmds]
    np.testing.assert_array_equal(simulate(s).data, ra.data)
    assert FA.controller_commands(sc, s, ra, FA.firmware_latency()) == cmds


def test_one_floor_cell():
    # 20x: with the redesigned detector (issue 9: it declares this slip ~140 ms after onset,
    # measured) 10x valves no longer shorten it (42.8 vs 43.3 cm); 20x does, partly (39.0 cm)
    row = FA.floor_cell("glycerol_90", "worn", flows=(20.0,))
    d = row["disarmed"]
    a = row["armed"]["20x"]
    assert row["footwear"] == "worn" and row["surface"] == "vinyl"
    assert math.isfinite(row["slip_onset_s"]) and 0.0 < row["slip_onset_s"] < 0.1
    assert a["valve_command_s"] is not None and a["valve_command_s"] > row["slip_onset_s"]
    assert d["max_film_share"] > 0.9  # the wedge lift holds the film under the worn heel
    assert a["distance_change_m"] == pytest.approx(a["slip_distance_m"] - d["slip_distance_m"])
    # measured (docs/friction.md, the closed-loop answer): a partial benefit, still dangerous
    assert a["helped"] and a["slip_distance_m"] < d["slip_distance_m"] - 0.01
    assert a["slip_distance_m"] > 0.10 and a["peak_speed_mps"] > 0.5
    rep = {"valve_flows": ["20x"], "rows": [row]}
    assert "glycerol_90 worn" in FA.table(rep)


def test_demo_reports_its_physical_floor_and_the_verdict():
    from slipsole_tools import demo

    sc = load_scenario(package_share("scenarios", "demo_heel_slip.yaml"))
    p = sc.setup.params
    assert p.ground_friction.impact_cof_rise == 0.0  # no invented rise in the shipped demo
    f = demo.floor_report(p)
    assert (f["contaminant"], f["surface"], f["footwear"]) == ("vegetable_oil", "vinyl", "treaded")
    assert (f["mu_s"], f["mu_k"]) == (0.10, 0.08)  # the wetted asperities' COFs (floors.py)

    def run(dist, speed, dangerous):
        return {"slip_distance_m": dist, "peak_slip_velocity_mps": speed, "dangerous": dangerous}

    worse = demo.verdict(
        {"floor": f, "armed": run(0.174, 0.615, True), "disarmed": run(0.165, 0.571, True)}
    )
    assert not worse["helped"] and "did NOT shorten" in worse["text"]
    assert "+0.9 cm" in worse["text"] and "still a dangerous slip" in worse["text"]
    better = demo.verdict(
        {"floor": f, "armed": run(0.05, 0.3, False), "disarmed": run(0.165, 0.571, True)}
    )
    assert better["helped"] and "shortened" in better["text"] and "dangerous" not in better["text"]
    # within the margin it is no help
    same = demo.verdict(
        {"floor": f, "armed": run(0.162, 0.56, True), "disarmed": run(0.165, 0.571, True)}
    )
    assert not same["helped"]
    dry = demo.floor_report(FA.floor_setup(FA.COULOMB).setup.params)
    assert dry["contaminant"] == "dry" and dry["mu_k"] == pytest.approx(0.069, abs=1e-3)
