"""Calibration building blocks: effect physics, core hooks, noise floor, measured-run I/O,
bad-input diagnoses, outputs and the CLI (docs/calibration.md, docs/measured-runs.md)."""

import copy
import json
import math

import numpy as np
import pytest

from slipsole_calibration import noise
from slipsole_calibration.calibrate import main
from slipsole_calibration.effects import CATALOGUE
from slipsole_calibration.fit import FitPool, FitTask
from slipsole_calibration.measured import (
    MeasuredRunError,
    read_csv_run,
    read_run,
    write_bag_run,
    write_csv_run,
)
from slipsole_calibration.options import Options
from slipsole_calibration.problem import Problem, Spec
from slipsole_calibration.report import Report
from slipsole_calibration.run_model import RunModel
from slipsole_calibration.runs_generator import NoiseModel, effect_gap, generate_run
from slipsole_calibration.workflow import calibrate
from slipsole_sim.params import SoleParams, load_sole_params
from slipsole_sim.physics import effects as fx
from slipsole_sim.plant import Plant
from slipsole_sim.scenarios import load_scenario, package_share, scenario_from_dict

HORIZONTAL = {"scenario": {"type": "horizontal_force", "duration": 1.0}}
DEFLATION = {"scenario": {"type": "standing_deflation", "duration": 1.2}}
DROP = {"scenario": {"type": "drop_test", "duration": 0.8}}
COMPRESSION = {
    "scenario": {
        "type": "compression",
        "duration": 2.0,
        "compression": {"max_compression": 0.035, "speed": 0.035},
    }
}
QUIET = NoiseModel(scale=0.0, bias=False, quantization=False, jitter_std=0.0, clock_zero=0.0)


# ---------------------------------------------------------------- physics (hand-computed)
def test_outer_wall_force_is_linear_and_pulls_only_when_attached():
    assert fx.outer_wall_force(0.01, 27.0, True) == pytest.approx(0.27)
    assert fx.outer_wall_force(-0.002, 27.0, True) == pytest.approx(-0.054)
    assert fx.outer_wall_force(-0.002, 27.0, False) == 0.0


def test_initial_buckling_bump_peaks_at_its_compression():
    # F_b s e^(1-s): s = 1 -> F_b; s = 2 -> 2 F_b / e; s = 0.5 -> 0.5 e^0.5 F_b
    assert fx.initial_buckling_force(0.003, 5.0, 0.003) == pytest.approx(5.0)
    assert fx.initial_buckling_force(0.006, 5.0, 0.003) == pytest.approx(10.0 / math.e)
    assert fx.initial_buckling_force(0.0015, 5.0, 0.003) == pytest.approx(2.5 * math.exp(0.5))
    assert fx.initial_buckling_force(-0.001, 5.0, 0.003) == 0.0


def test_rubber_shear_and_air_film_rates():
    assert fx.rubber_shear_rate(0.25, True, 0.5) == pytest.approx(1.5)  # (1 - 0.25) / 0.5
    assert fx.rubber_shear_rate(0.25, False, 0.5) == pytest.approx(-0.5)
    assert fx.rubber_shear_coefficient(0.5, 0.04) == pytest.approx(0.02)
    # k_f v - F / tau = 1e6 * 0.01 - 100 / 0.02 = 5000 N/s
    assert fx.air_film_rate(100.0, 0.01, 1e6, 0.02, True) == pytest.approx(5000.0)
    assert fx.air_film_rate(0.0, -0.01, 1e6, 0.02, True) == 0.0  # never pulls


def test_rig_support_stiffness_damping_and_acceleration():
    k = fx.rig_stiffness(20.0, 20.0)
    assert k == pytest.approx(20.0 * (2 * math.pi * 20.0) ** 2)  # 315827 N/m
    assert fx.rig_damping(20.0, 20.0, 0.1) == pytest.approx(2 * 0.1 * 20.0 * 2 * math.pi * 20.0)
    assert fx.rig_support_acceleration(-0.001, 0.0, 100.0, 20.0, 1e5, 0.0) == pytest.approx(0.0)


# ---------------------------------------------------------------- core hooks
def test_effects_are_off_by_default_and_in_the_config():
    p = SoleParams()
    for sec in (
        "outer_wall_stiffness",
        "initial_buckling",
        "rubber_shear",
        "air_film",
        "rig_compliance",
    ):
        assert getattr(p, sec).enabled is False
    sole = load_sole_params(package_share("config", "sole.yaml"))
    assert sole.rig_compliance.frequency == 20.0 and not sole.air_film.enabled


def _run(doc, **effects):
    sc = scenario_from_dict(copy.deepcopy(doc))
    s = copy.deepcopy(sc.setup)
    for name, vals in effects.items():
        CATALOGUE[name].apply(s.params, vals)
    return Plant(s).run()


def test_outer_walls_add_k_times_compression_on_the_plate():
    r0 = _run(COMPRESSION)
    r1 = _run(COMPRESSION, outer_wall_stiffness={"stiffness": 27.0})
    i = np.searchsorted(r0["t"], 0.5)  # 17.5 mm into the quasi-static push
    comp = 0.040 - r0["gap"][i]
    assert r1["normal_ground"][i] - r0["normal_ground"][i] == pytest.approx(27.0 * comp, rel=0.02)


def test_rubber_shear_and_viscous_friction_add_their_coefficient_times_normal():
    r0 = _run(HORIZONTAL)
    r1 = _run(HORIZONTAL, rubber_shear={"coefficient": 0.05, "time_constant": 0.1})
    r2 = _run(HORIZONTAL, viscous_friction={"viscous": 0.5})
    i = np.searchsorted(r0["t"], 0.45)  # steady sliding, held load, z = 1 - e^-4.5
    N = r0["normal_ground"][i]
    z = 1.0 - math.exp(-0.45 / 0.1)
    assert abs(r1["friction_ground"][i] - r0["friction_ground"][i]) == pytest.approx(
        0.05 * z * N, rel=0.02
    )
    assert abs(r2["friction_ground"][i] - r0["friction_ground"][i]) == pytest.approx(
        0.5 * 0.05 * N, rel=0.02
    )


def test_rig_compliance_and_air_film_keep_the_static_load():
    r0 = _run(DEFLATION)
    r1 = _run(
        DEFLATION,
        rig_compliance={"frequency": 20.0, "damping_ratio": 0.1},
        air_film={"stiffness": 1e6, "time_constant": 0.02},
    )
    i = np.searchsorted(r0["t"], 0.15)  # before the valves open: static equilibrium
    assert r1["normal_ground"][i] == pytest.approx(r0["normal_ground"][i], rel=1e-3)


# ---------------------------------------------------------------- noise floor
def test_noise_floor_of_white_noise_on_a_signal():
    rng = np.random.default_rng(1)
    t = np.arange(2000) / 1000.0
    signal = 300.0 * np.clip(1 - (t - 0.5) / 0.6, 0, 1) ** 2 + 20 * np.sin(2 * np.pi * 3 * t)
    est = noise.noise_floor(signal + rng.normal(0, 0.5, t.size))
    assert est == pytest.approx(0.5, rel=0.08)


def _bounces(t):
    """A drop test's plate force: half-sine impacts of 2 kN and less, flights between, and a
    20 Hz support ringing on the last contact (few quiet windows, most of them signal)."""
    f = np.zeros_like(t)
    for t0, width, peak in ((0.09, 0.08, 2000.0), (0.28, 0.12, 1500.0), (0.44, 0.12, 1100.0)):
        on = (t >= t0) & (t < t0 + width)
        f[on] = peak * np.sin(np.pi * (t[on] - t0) / width)
    s = t[t >= 0.6] - 0.6
    f[t >= 0.6] = 500.0 + 400.0 * np.exp(-3.0 * s) * np.sin(2 * np.pi * 20 * s)
    return f


def test_noise_floor_on_a_drop_test_with_few_quiet_windows():
    """The 0.25 N noise of a bouncing, ringing plate force: the estimate is not pulled up by
    the many windows of signal (the previous estimator read 0.30-0.34 N here)."""
    t = np.arange(800) / 1000.0
    est = [
        noise.noise_floor(_bounces(t) + np.random.default_rng(s).normal(0, 0.25, t.size))
        for s in range(10)
    ]
    assert np.mean(est) == pytest.approx(0.25, rel=0.05)
    assert max(est) < 0.25 * 1.15 and min(est) > 0.25 * 0.85


def test_noise_floor_of_filtered_noise():
    """Noise through a 2nd-order Butterworth at 100 Hz of 1 kHz (most of its power below the
    detrend's pass band) on a curved signal: the lag model brings it back to within 10 %."""
    from scipy import signal as sps

    sos = sps.butter(2, 100, fs=1000, output="sos")
    gain = math.sqrt(np.sum(sps.sosfilt(sos, np.r_[1.0, np.zeros(3000)]) ** 2))
    t = np.arange(1500) / 1000.0
    curve = 300 * np.clip(1 - (t - 0.5) / 0.6, 0, 1) ** 2 + 20 * np.sin(2 * np.pi * 3 * t)
    est, rho = [], []
    for s in range(10):
        e = sps.sosfilt(sos, np.random.default_rng(s).normal(0, 1, t.size + 300))[300:] / gain
        est.append(noise.noise_floor(curve + e))
        rho.append(noise.noise_estimate(curve + e)[1][1:4])
    assert np.mean(est) == pytest.approx(1.0, rel=0.1)
    # its autocorrelation too (what the evidence is discounted by), against a long realization;
    # measured: 0.895/0.651/0.394 against 0.886/0.621/0.344 (the curve leaks a little into
    # the windows taken for noise: 1 + 2 sum rho over lags 1-6 is 5.5 against 5.0)
    long = sps.sosfilt(sos, np.random.default_rng(99).normal(0, 1, 200_000))[500:]
    ref = [np.mean(long[:-k] * long[k:]) / np.mean(long * long) for k in (1, 2, 3)]
    assert np.mean(rho, axis=0) == pytest.approx(ref, abs=0.06)
    assert noise.noise_estimate(np.random.default_rng(5).normal(0, 1, 1500))[1][1:].max() == 0.0


def test_noise_floor_leaves_out_constant_windows():
    """A dead band (exactly constant samples) is not a noise-free sensor: the floor comes from
    the windows that do vary; an all-constant channel has none (0)."""
    rng = np.random.default_rng(4)
    v = np.r_[np.zeros(600), rng.normal(0, 0.3, 600)]
    assert noise.noise_floor(v) == pytest.approx(0.3, rel=0.1)
    assert noise.noise_floor(np.full(500, 2.0)) == 0.0


def test_noise_floor_is_at_least_the_adc_step():
    """Noise well below a 1.0 ADC step on a ramp: the samples are the ramp's staircase, which
    no model matches closer than the step's q / sqrt(12) = 0.289 (the error here: 0.29)."""
    t = np.arange(2000) / 1000.0
    ramp = 50.0 * t
    v = np.round(ramp + np.random.default_rng(0).normal(0, 0.05, t.size))
    assert noise.adc_step(v) == 1.0
    assert noise.adc_step(v * 1e-3) == pytest.approx(1e-3)  # after a unit conversion
    assert np.std(v - ramp) == pytest.approx(0.29, abs=0.01)
    assert noise.noise_floor(v) == pytest.approx(1.0 / math.sqrt(12.0), rel=0.03)


# ---------------------------------------------------------------- measured-run I/O
@pytest.fixture(scope="module")
def delay_run():
    run, _ = generate_run(
        HORIZONTAL, {"sensor_delay": {"sensor": "load_cell", "delay": 0.006}}, seed=3
    )
    return run


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_round_trip(delay_run, tmp_path, storage):
    write_bag_run(delay_run, tmp_path / "bag", storage=storage)
    back = read_run(tmp_path / "bag")
    assert set(back.channels) == set(delay_run.channels)
    for k, c in delay_run.channels.items():
        assert np.allclose(back.channels[k].values, c.values)
        assert np.max(np.abs(back.channels[k].stamps - c.stamps)) < 1e-6


def test_bag_of_a_measured_run_is_read_by_rosbags(tmp_path):
    """write_bag_run writes with the project's BagWriter; rosbags' own reader (AnyReader, the
    definitions stored in the bag, no slipsole type registered) reads every sample back,
    slipsole_msgs/ValveCommand included."""
    from rosbags.highlevel import AnyReader

    run, _ = generate_run(DEFLATION, {}, seed=2, duration=0.3)
    assert run.valve_commands
    write_bag_run(run, tmp_path / "bag")
    got = {}
    with AnyReader([tmp_path / "bag"]) as r:
        for conn, _ts, raw in r.messages():
            got.setdefault(conn.topic, []).append(r.deserialize(raw, conn.msgtype))
    for topic, ch in (
        ("force_plate", "force_plate.force_z"),
        ("bladder_2/pressure", "pressure.p2"),
    ):
        c = run.channels[ch]
        vals = [
            m.wrench.force.z if topic == "force_plate" else m.fluid_pressure for m in got[topic]
        ]
        assert np.array_equal(vals, c.values), topic
        t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got[topic]])
        assert np.max(np.abs(t - run.time_zero - c.stamps)) < 1e-6
    assert [(m.bladder_mask, m.open) for m in got["valve_command"]] == [
        (mask, opn) for _t, mask, opn in run.valve_commands
    ]


def test_bag_topics_in_any_namespace_and_receive_time_without_stamp(tmp_path):
    """A lab's bag: the plate under a namespace, header stamps left at zero (the receive time
    is the sample time then), and a topic of another type that is not read."""
    from slipsole_bags.bagio import BagWriter
    from slipsole_bags.types import TypeRegistry

    reg = TypeRegistry()
    T = reg.message_class
    W, V = T("geometry_msgs/msg/WrenchStamped"), T("geometry_msgs/msg/Vector3")
    with BagWriter(tmp_path / "bag") as w:
        plate = w.add_topic(
            "/lab/rig1/force_plate",
            "geometry_msgs/msg/WrenchStamped",
            msgdef=reg.msgdef("geometry_msgs/msg/WrenchStamped")[0],
        )
        other = w.add_topic("/lab/rig1/force_plate_temperature", "std_msgs/msg/Float64")
        for k in range(5):
            m = W(
                header=T("std_msgs/msg/Header")(
                    stamp=T("builtin_interfaces/msg/Time")(sec=0, nanosec=0), frame_id=""
                ),
                wrench=T("geometry_msgs/msg/Wrench")(
                    force=V(x=0.0, y=0.0, z=100.0 + k), torque=V(x=0.0, y=0.0, z=0.0)
                ),
            )
            w.write(
                plate,
                5_000_000_000 + k * 1_000_000,
                reg.encode("geometry_msgs/msg/WrenchStamped", m),
            )
            w.write(
                other,
                5_000_000_000 + k * 1_000_000,
                reg.encode("std_msgs/msg/Float64", T("std_msgs/msg/Float64")(data=20.0)),
            )
    (tmp_path / "bag" / "scenario.yaml").write_text("scenario: {type: drop_test}\n")
    run = read_run(tmp_path / "bag")
    assert set(run.channels) == {
        "force_plate.force_x",
        "force_plate.force_y",
        "force_plate.force_z",
    }
    c = run.channels["force_plate.force_z"]
    assert run.time_zero == pytest.approx(5.0)
    assert np.allclose(c.stamps, [0.0, 0.001, 0.002, 0.003, 0.004], atol=1e-9)
    assert list(c.values) == [100.0, 101.0, 102.0, 103.0, 104.0]


def test_csv_round_trip_and_unit_conversion(tmp_path):
    run, _ = generate_run(DEFLATION, {}, seed=2, sensors=("pressure",))
    write_csv_run(run, tmp_path / "csv")
    back = read_run(tmp_path / "csv")
    assert back.valve_commands[0][1] == 15 and back.valve_commands[0][0] == pytest.approx(0.2)
    for k, c in run.channels.items():
        assert np.allclose(back.channels[k].values, c.values, atol=1e-3)
    # a file in kPa is converted to Pa
    f = tmp_path / "csv" / "pressure.csv"
    lines = f.read_text().splitlines()
    head = lines[0].replace("[Pa]", "[kPa]")
    rows = [
        ",".join([r.split(",")[0]] + [f"{float(v) / 1000.0:.9g}" for v in r.split(",")[1:]])
        for r in lines[1:]
    ]
    f.write_text("\n".join([head] + rows) + "\n")
    kpa = read_csv_run(tmp_path / "csv")
    assert np.allclose(
        kpa.channels["pressure.p0"].values, run.channels["pressure.p0"].values, rtol=1e-6
    )


def test_csv_errors_name_the_cause(tmp_path):
    with pytest.raises(MeasuredRunError, match="scenario"):
        read_csv_run(tmp_path)
    (tmp_path / "scenario.yaml").write_text("scenario: {type: drop_test}\n")
    (tmp_path / "force_plate.csv").write_text("stamp [s],force_z [furlong]\n0,1\n")
    with pytest.raises(MeasuredRunError, match="unknown unit 'furlong'"):
        read_csv_run(tmp_path)


# ---------------------------------------------------------------- bad input
def _codes(rep):
    return {d.code for d in rep.diagnoses}


def test_wrong_rig_is_diagnosed_not_fitted():
    run, _ = generate_run(HORIZONTAL, {}, seed=4)
    run.scenario_doc["scenario"] = {"type": "drop_test", "duration": 1.0}
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "bad_input" and "wrong_rig" in _codes(rep)
    assert rep.effects == []


def test_missing_channel_is_diagnosed():
    run, _ = generate_run(HORIZONTAL, {}, seed=4)
    run.channels = {k: c for k, c in run.channels.items() if not k.startswith("load_cell")}
    run.channels = {k: c for k, c in run.channels.items() if k != "force_plate.force_x"}
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "bad_input" and "missing_channel" in _codes(rep)
    assert "load_cell.force_x" in rep.diagnoses[0].message


def test_units_off_by_1000_are_diagnosed():
    run, _ = generate_run(DEFLATION, {}, seed=5)
    for k, c in run.channels.items():
        if k.startswith("pressure"):
            c.values = c.values / 1000.0  # kPa written as Pa
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "bad_input" and "units" in _codes(rep)
    assert "1000" in rep.diagnoses[0].message


def test_clipped_sensor_is_diagnosed():
    run, _ = generate_run(HORIZONTAL, {}, seed=6)
    c = run.channels["force_plate.force_z"]
    c.values = np.minimum(c.values, 1500.0)  # a plate amplifier range of 1.5 kN
    rep = calibrate([run], [], Options(progress=False))
    assert rep.verdict == "bad_input" and "clipped" in _codes(rep)


# ---------------------------------------------------------------- outputs and CLI
@pytest.mark.slow
def test_cli_on_a_csv_run_writes_report_and_loadable_parameters(calibrated_deflation):
    out = calibrated_deflation.out  # `calibrate RUN --holdout H --out OUT` on CSV (conftest)
    assert calibrated_deflation.rc == 0
    rep = json.loads((out / "report.json").read_text())
    for key in (
        "verdict",
        "effects",
        "rms_before",
        "rms_after",
        "holdout_rms_before",
        "holdout_rms_after",
        "noise_floor",
    ):
        assert key in rep
    assert rep["verdict"] == "explained"
    assert [e["name"] for e in rep["effects"]] == ["valve_manifold_loss"]
    e = rep["effects"][0]
    lo, hi = e["ci"]["minor_loss_coefficient"]
    assert lo <= e["parameters"]["minor_loss_coefficient"] <= hi
    assert (out / "overlay.png").stat().st_size > 10000
    sole = load_sole_params(out / "calibrated_sole.yaml")
    assert sole.valves.minor_loss_coefficient == pytest.approx(25.0, rel=0.05)
    sc = load_scenario(out / "calibrated_scenario.yaml")
    assert sc.setup.params.valves.minor_loss_coefficient == sole.valves.minor_loss_coefficient
    assert rep["rms_after"]["force_plate.force_z"] < 0.1 * rep["rms_before"]["force_plate.force_z"]
    # report.json is the Report's plain data: read back, it gives the same document
    assert Report.from_dict(rep).to_dict() == rep


def test_cli_bad_input_exits_2(tmp_path):
    run, _ = generate_run(HORIZONTAL, {}, seed=8)
    run.scenario_doc["scenario"] = {"type": "drop_test", "duration": 1.0}
    write_csv_run(run, tmp_path / "run")
    rc = main([str(tmp_path / "run"), "--out", str(tmp_path / "out"), "--quiet"])
    assert rc == 2
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["verdict"] == "bad_input" and rep["diagnoses"]
    assert Report.from_dict(rep).to_dict() == rep  # only the verdict, diagnoses, runs
    assert set(rep) == {
        "verdict",
        "effects",
        "warnings",
        "diagnoses",
        "runs",
        "holdout_runs",
        "files",
    }


def test_fit_pool_workers_fit_what_they_are_sent():
    """FitPool sends each task with its problem: two workers give what one process gives, in
    the order asked, whatever they fitted before (no state kept between tasks)."""
    run, _ = generate_run(
        DROP, {"rig_compliance": {"frequency": 20.0, "damping_ratio": 0.1}}, seed=3, duration=0.15
    )
    opts = Options(progress=False, grid_points=4, max_nfev=2, n_starts=1)
    prob = Problem([RunModel(run, opts)], opts)
    # one fitted to the end, one pruned after its grid (no improvement on a cost of 0)
    tasks = [
        FitTask(Spec([("rig_compliance", None)]), np.zeros(1)),
        FitTask(Spec([("viscous_friction", None)]), np.zeros(1), None, 0.0),
    ]

    def plain(r):
        return {k: v for k, v in r.items() if k != "seconds"}

    serial = [plain(r) for r in FitPool(1).fit(prob, tasks)]
    with FitPool(2) as pool:
        parallel = [plain(r) for r in pool.fit(prob, tasks)]
        reverse = [plain(r) for r in pool.fit(prob, tasks[::-1])]
    assert serial == parallel == reverse[::-1]
    assert [r["key"] for r in serial] == ["rig_compliance", "viscous_friction"]
    assert not serial[0]["failed"] and len(serial[0]["x"]) == 3  # 2 parameters + 1 offset
    assert not serial[0]["pruned"] and serial[1]["pruned"]


def test_effect_gap_is_zero_without_effect_and_positive_with_it():
    g0 = effect_gap(COMPRESSION, {})
    g1 = effect_gap(COMPRESSION, {"outer_wall_stiffness": {"stiffness": 27.0}})
    assert max(g0.values()) == 0.0
    assert g1["force_plate.force_z"] > 0.3  # N


@pytest.mark.slow
def test_bench_returns_the_confusion_matrix(tmp_path):
    from slipsole_tools.calibrate_bench import bench_calibrate

    short = {
        "scenario": {
            "type": "horizontal_force",
            "duration": 0.6,
            "horizontal_force": {"spike_start": 0.25},
        }
    }
    cases = [
        ("sensor_delay", short, {"sensor_delay": {"sensor": "load_cell", "delay": 0.006}}, None),
        ("none", DROP, {}, None),
    ]
    res = bench_calibrate(
        seeds=(0,),
        noise_scales=(1.0,),
        cases=cases,
        progress=False,
        out=tmp_path / "calibrate.json",
    )
    assert res["confusion"] == {"sensor_delay": {"sensor_delay": 1}, "none": {"no_discrepancy": 1}}
    assert res["identification"]["rate"] == 1.0 and res["false_positive"]["rate"] == 0.0
    assert res["parameter_error"]["sensor_delay.delay"]["max"] < 0.05
    hw = res["holdout_within_10pct"]  # the explained run, against its measurement floor
    assert hw["runs"] == 1 and hw["within"] == 1 and 0.9 < hw["ratio_max"] <= 1.1
    assert (
        json.loads((tmp_path / "calibrate.json").read_text())["runs"][0]["case"] == "sensor_delay"
    )
