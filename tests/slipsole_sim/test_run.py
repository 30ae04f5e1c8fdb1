"""Run stepping and scenario resolution (slipsole_sim.run), without DDS."""

from __future__ import annotations

import numpy as np
import yaml
from simutil import SHARE, SOLE_YAML, STANDING, standing, write

from slipsole_sim.firmware import Firmware
from slipsole_sim.plant import Plant
from slipsole_sim.run import (
    SoleRun,
    TruthSampler,
    build_scenario,
    resolve_scenario,
    scenario_pitch,
    walk_overrides,
)
from slipsole_sim.scenarios import load_scenario
from slipsole_sim.sensors import sample_all, sensor_suite_from_dict


def test_scenario_precedence_and_resolution(tmp_path):
    from slipsole_sim.params import SoleParams

    assert resolve_scenario("thesis_standing_v0") == resolve_scenario("thesis_standing_v0.yaml")
    node_sole = SoleParams()
    node_sole.masses.m2 = 0.6
    node_sole.ground_friction.mu_k = 0.2
    scen = standing(tmp_path, extra="  sole: {ground_friction: {mu_k: 0.22}}\n")
    sc, used = build_scenario(scen, node_sole)
    p = sc.setup.params
    assert used and p.masses.m2 == 0.6 and p.ground_friction.mu_k == 0.22
    assert sc.setup.valve_events == [(0.1, 0b1111, True)]
    sc, _ = build_scenario(scen, node_sole, scenario_valves=False)
    assert sc.setup.valve_events == [] and sc.setup.trigger is None
    # a scenario naming its own sole_file starts from that file, not from the node's sole
    write(tmp_path, "other_sole.yaml", SOLE_YAML.read_text())
    scen2 = write(
        tmp_path,
        "with_file.yaml",
        STANDING.format(duration=0.3, t_fire=0.1) + "  sole_file: other_sole.yaml\n",
    )
    sc, used = build_scenario(scen2, node_sole)
    assert not used and sc.setup.params.masses.m2 == 0.5


def test_truth_sampler_is_chunking_independent():
    sc = load_scenario(SHARE / "scenarios" / "thesis_standing_v0.yaml")
    sc.setup.duration = 0.3
    r = Plant(sc.setup).run()
    whole = TruthSampler(1000.0)
    q1, v1 = whole.update(r.data)
    parts = TruthSampler(1000.0)
    q2, v2 = [], []
    for a in range(0, len(r.data), 3):
        q, v = parts.update(r.data[a : a + 3])
        q2 += q
        v2 += v
    assert q1 == q2 and len(q1) == 300
    np.testing.assert_array_equal(np.array(v1), np.array(v2))
    # at the recorded rows (every 2 ms with a 0.4 ms record interval) it is the row (row times
    # are step * dt, so 0.018000000000000002 against the instant 18 / 1000: float rounding)
    np.testing.assert_allclose(np.array(v1)[::2, 1:], r.data[::5][:150, 1:], rtol=1e-9, atol=1e-12)


def test_ticks_equal_batch_sample_all(tmp_path):
    """Blocks of clock ticks (SoleRun.compute) handed out tick by tick (TickSamples), as the
    node publishes them, give the samples of sensors.sample_all on a batch run."""
    doc = yaml.safe_load((SHARE / "scenarios" / "gait_contaminated.yaml").read_text())
    doc["scenario"]["duration"] = 0.25
    doc["scenario"]["seed"] = 7
    sc = load_scenario(write(tmp_path, "gait.yaml", yaml.safe_dump(doc)))
    p = sc.setup.params
    run = SoleRun(
        sc, Firmware(p.geometry.n_bladders, p.air.atmospheric_pressure, p.integrator.dt), 1000.0
    )
    imu, strain, truth = [], [], []
    k = 0
    while k <= run.k_end:
        kb = min(k + 6, run.k_end)  # odd blocks on purpose
        snaps, samples = run.compute(k, kb)
        assert len(snaps) == kb - k + 1
        for j in range(k, kb + 1):
            T, last = run.tick_time(j), j == run.k_end
            got = samples.imu(T, last, run.imu_latest)
            assert all(t <= T + 1e-9 for t, *_ in got) or last
            imu += got
            strain += samples.take("strain", T, last)
            truth += samples.truth(T, last)
        k = kb + 1
    ref = sample_all(
        Plant(load_scenario(tmp_path / "gait.yaml").setup).run(),
        sensor_suite_from_dict(sc.sensors),
        p,
        seed=sc.seed,
        pitch=scenario_pitch(sc.setup),  # what the node's bank and detector_eval use
    )
    acc = ref["imu_accel"]
    assert len(imu) == len(acc.stamps) == 250 and len(truth) == 250
    np.testing.assert_array_equal([t for t, *_ in imu], acc.stamps)
    np.testing.assert_array_equal([a for _, a, _, _ in imu], acc.values)
    np.testing.assert_array_equal([w for _, _, w, _ in imu], ref["imu_gyro"].values)
    np.testing.assert_array_equal([o for _, _, _, o in imu], ref["imu_orientation"].values)
    np.testing.assert_array_equal([t for t, _ in strain], ref["strain"].stamps)
    np.testing.assert_array_equal([v for _, v in strain], ref["strain"].values)


def test_walk_overrides_draw_the_next_gait_step_on_the_floor_schedule():
    path = resolve_scenario("walk.yaml")
    first, _ = build_scenario(path)
    assert walk_overrides(first, 0) == {"gait": {"step": 0}}
    over = walk_overrides(first, 4, ["dry", "dry", "contaminated"])
    assert over == {"gait": {"step": 4, "floor": "dry"}}
    step5, _ = build_scenario(path, None, True, walk_overrides(first, 5, ["dry", "contaminated"]))
    assert step5.setup.meta["step_index"] == 5 and step5.setup.meta["floor"] == "contaminated"
    assert step5.duration != first.duration  # a new draw of the stance time
    # other scenario types do not walk
    rig, _ = build_scenario(resolve_scenario("thesis_slip_1mps.yaml"))
    assert walk_overrides(rig, 3, ["dry"]) == {}
