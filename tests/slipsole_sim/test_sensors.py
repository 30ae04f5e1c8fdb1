"""Sensor models (slipsole_sim.sensors): frames, delay, filters, ADC, noise, streaming = batch.

Synthetic truth dicts keep most tests fast; one short plant run checks the real rows.
"""

import math

import numpy as np
import pytest

from slipsole_sim.params import ParameterError, SoleParams
from slipsole_sim.plant import Setup, simulate
from slipsole_sim.sensors import (
    SENSOR_NAMES,
    PitchProfile,
    SensorBank,
    SensorSpec,
    SensorSuite,
    merge_streams,
    noise_std_from_density,
    sample_all,
    sensor_suite_from_dict,
)

G = 9.80665
ROW_DT = 0.0005  # s, synthetic truth rows (the plant's record interval)


def only(name, **spec):
    """A suite with one sensor enabled (ideal unless spec says otherwise), the rest off."""
    suite = SensorSuite(**{n: SensorSpec(enabled=False) for n in SENSOR_NAMES})
    setattr(suite, name, SensorSpec(**spec))
    return suite


def truth(duration, dt=ROW_DT, **cols):
    """Synthetic truth rows every dt from 0; columns are 0 unless given (value, array or fn)."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    names = [
        "ax2",
        "ay2",
        "wall_u_axial",
        "wall_u_transverse",
        "friction_ground",
        "normal_ground",
        "p0",
        "p1",
        "p2",
        "p3",
        "drive_fx",
        "drive_fy",
    ]
    out = {"t": t}
    for n in names:
        v = cols.get(n, 0.0)
        v = v(t) if callable(v) else v
        out[n] = np.broadcast_to(np.asarray(v, dtype=float), t.shape).copy()
    return out


# --------------------------------------------------------------------------- IMU
def test_imu_at_rest_reads_plus_g_on_z_ideal():
    # a = 0, g_vec = (0, 0, -g) -> specific force a - g_vec = (0, 0, +9.80665) (REP 145)
    st = sample_all(truth(0.1), only("imu_accel"), SoleParams())["imu_accel"]
    assert len(st) == 101  # stamps 0, 1 ms, ..., 100 ms
    assert st.fields == ("accel_x", "accel_y", "accel_z")
    assert np.all(st.column("accel_x") == 0.0) and np.all(st.column("accel_y") == 0.0)
    assert np.all(st.column("accel_z") == G)


def test_imu_at_rest_with_default_noise_reads_g_within_noise():
    suite = only("imu_accel")
    suite.imu_accel = SensorSuite().imu_accel  # MPU-6500-class defaults: noise, filter, 16-bit
    st = sample_all(truth(2.0), suite, SoleParams(), seed=3)["imu_accel"]
    sigma = suite.imu_accel.noise_std
    n = len(st)
    assert n == 2001
    # mean of n samples is within 4 sigma/sqrt(n), plus half an ADC step of rounding bias
    tol = 4 * sigma / math.sqrt(n) + suite.imu_accel.quantization / 2
    assert abs(st.column("accel_z").mean() - G) < tol
    assert abs(st.column("accel_x").mean()) < tol
    assert abs(st.column("accel_y").mean()) < tol
    assert 0.9 * sigma < st.column("accel_z").std() < 1.1 * sigma


def test_constant_horizontal_acceleration_appears_on_x():
    # M2 accelerating forward at 2 m/s^2 on a level floor: f = (2, 0, g)
    st = sample_all(truth(0.05, ax2=2.0), only("imu_accel"), SoleParams())["imu_accel"]
    assert np.all(st.column("accel_x") == 2.0)
    assert np.all(st.column("accel_z") == G)


def test_vertical_acceleration_adds_to_z():
    # free fall: ay2 = -g -> the accelerometer reads 0 on every axis
    st = sample_all(truth(0.02, ay2=-G), only("imu_accel"), SoleParams())["imu_accel"]
    assert np.all(st.values == 0.0)


def test_pitch_rotates_gravity_into_x():
    # at rest, sole pitched theta = 0.1 rad about the IMU y axis (toe down for theta > 0):
    # f_sensor = R_y(theta)^T (0, 0, g) = (-g sin theta, 0, g cos theta)
    # hand: sin 0.1 = 0.0998334166, g sin = 0.97903138; cos 0.1 = 0.9950041653, g cos = 9.7576576
    st = sample_all(
        truth(0.05), only("imu_accel"), SoleParams(), pitch=lambda t: np.full_like(t, 0.1)
    )["imu_accel"]
    np.testing.assert_allclose(st.column("accel_x"), -0.97903138, atol=1e-7)
    np.testing.assert_allclose(st.column("accel_z"), 9.7576576, atol=1e-6)
    assert np.all(st.column("accel_y") == 0.0)


def test_floor_slope_tilts_gravity_in_the_plant_frame():
    # slope 10 deg, sole at rest on it: g_vec (floor frame) = (-g sin 10, -g cos 10)
    # hand: sin 10 deg = 0.17364818, g sin = 1.7029069; cos 10 deg = 0.98480775, g cos = 9.6576650
    p = SoleParams()
    p.environment.slope_deg = 10.0
    st = sample_all(truth(0.02), only("imu_accel"), p)["imu_accel"]
    np.testing.assert_allclose(st.column("accel_x"), 1.7029069, atol=1e-6)
    np.testing.assert_allclose(st.column("accel_z"), 9.6576650, atol=1e-6)


def test_gyro_reads_pitch_rate_of_a_table_profile():
    # theta ramps 0 -> 0.5 rad over 0.1..0.2 s: rate 5 rad/s inside, 0 outside; only gyro_y
    table = [[0.0, 0.0], [0.1, 0.0], [0.2, 0.5], [1.0, 0.5]]
    st = sample_all(truth(0.3), only("imu_gyro"), SoleParams(), pitch=table)["imu_gyro"]
    wy = st.column("gyro_y")
    inside = (st.stamps >= 0.1 + 1e-9) & (st.stamps < 0.2 - 1e-9)
    np.testing.assert_allclose(wy[inside], 5.0, rtol=1e-12)
    assert np.all(wy[st.stamps > 0.2 + 1e-9] == 0.0) and np.all(wy[st.stamps < 0.1 - 1e-9] == 0.0)
    assert np.all(st.column("gyro_x") == 0.0) and np.all(st.column("gyro_z") == 0.0)
    # integrating the gyro gives the angle back: 5 rad/s x 0.1 s = 0.5 rad
    assert math.isclose(wy.sum() * 0.001, 0.5, rel_tol=1e-9)


def test_gyro_rate_of_a_callable_profile_is_its_derivative():
    # theta = 0.2 sin(2 pi 2 t) -> rate = 0.2 * 4 pi cos(4 pi t); central difference h = 1e-5 s
    prof = PitchProfile.from_callable(lambda t: 0.2 * np.sin(4 * np.pi * t))
    st = sample_all(truth(0.5), only("imu_gyro"), SoleParams(), pitch=prof)["imu_gyro"]
    expected = 0.2 * 4 * np.pi * np.cos(4 * np.pi * st.stamps)
    np.testing.assert_allclose(st.column("gyro_y"), expected, atol=1e-6)


# --------------------------------------------------------------------------- other sensors
def test_strain_gauges_per_wall_from_wall_deformation():
    # H = 0.04 m: axial -0.004 m -> -0.1; transverse 0.002 m -> shear 0.05; 3 walls
    p = SoleParams()
    st = sample_all(truth(0.01, wall_u_axial=-0.004, wall_u_transverse=0.002), only("strain"), p)[
        "strain"
    ]
    assert st.fields == (
        "wall0_axial",
        "wall0_shear",
        "wall1_axial",
        "wall1_shear",
        "wall2_axial",
        "wall2_shear",
    )
    np.testing.assert_allclose(st.values[:, 0::2], -0.1, rtol=1e-12)
    np.testing.assert_allclose(st.values[:, 1::2], 0.05, rtol=1e-12)


def test_wrench_plate_and_load_cell_map_plant_forces_to_ros_axes():
    tr = truth(0.01, friction_ground=12.0, normal_ground=700.0, drive_fx=3.0, drive_fy=-4.0)
    suite = SensorSuite.ideal()
    out = sample_all(tr, suite, SoleParams())
    assert np.all(out["wrench"].values == [12.0, 0.0, 700.0, 0.0, 0.0, 0.0])
    assert np.all(out["force_plate"].values == [12.0, 0.0, 700.0])
    assert out["load_cell"].fields == ("force_x", "force_z")
    assert np.all(out["load_cell"].values == [3.0, -4.0])


def test_pressure_reads_each_bladder():
    tr = truth(0.01, p0=101325.0, p1=120000.0, p2=130000.0, p3=140000.0)
    st = sample_all(tr, only("pressure"), SoleParams())["pressure"]
    assert st.fields == ("p0", "p1", "p2", "p3")
    assert np.all(st.values == [101325.0, 120000.0, 130000.0, 140000.0])


def test_truth_is_interpolated_linearly_between_rows():
    # rows every 0.7 ms of a ramp 3 t; 1 kHz samples fall between rows: reading = 3 * stamp
    st = sample_all(
        truth(0.1, dt=0.0007, drive_fx=lambda t: 3 * t), only("load_cell"), SoleParams()
    )["load_cell"]
    np.testing.assert_allclose(st.column("force_x"), 3 * st.stamps, rtol=0, atol=1e-14)


def test_rate_sets_the_stamp_grid():
    st = sample_all(truth(1.0), only("pressure", rate=250.0), SoleParams())["pressure"]
    assert len(st) == 251
    assert np.array_equal(st.stamps, np.arange(251) / 250.0)


# --------------------------------------------------------------------------- acquisition
def test_delay_shifts_a_step_by_the_delay():
    # normal force steps 0 -> 100 N at t = 0.1 s; a 5 ms delay moves the first 100 N sample
    step = truth(0.3, normal_ground=lambda t: np.where(t >= 0.1 - 1e-12, 100.0, 0.0))

    def rise(delay):
        st = sample_all(step, only("force_plate", delay=delay), SoleParams())["force_plate"]
        return st.stamps[np.argmax(st.column("force_z") >= 100.0)]

    t0, t1 = rise(0.0), rise(0.005)
    assert math.isclose(t0, 0.1, abs_tol=1e-12)
    assert abs((t1 - t0) - 0.005) <= 0.001  # within one sample at 1 kHz
    st = sample_all(step, only("force_plate", delay=0.0037), SoleParams())["force_plate"]
    k = np.argmax(st.column("force_z") > 0)
    # first non-zero sample at 0.104 s shows truth at 0.1003 s (>= 0.1 s: 100 N)
    assert math.isclose(st.stamps[k], 0.104, abs_tol=1e-12)
    assert st.column("force_z")[k] == 100.0


def _step_response(order, cutoff=10.0, rate=1000.0):
    tr = truth(0.6, drive_fx=lambda t: np.where(t >= 0.2 - 1e-12, 1.0, 0.0))
    return sample_all(
        tr, only("load_cell", rate=rate, cutoff_hz=cutoff, filter_order=order), SoleParams()
    )["load_cell"]


def test_first_order_filter_step_response_at_one_time_constant():
    # tau = 1/(2 pi fc) = 15.915 ms at fc = 10 Hz; analog step response 1 - e^-1 = 0.63212.
    # The Butterworth design is the bilinear (Tustin) map, whose sampled step behaves as the
    # analog one started half a sample (T/2 = 0.5 ms) earlier: 1 - exp(-(tau + T/2)/tau) = 0.64350
    st = _step_response(1)
    tau, T = 1 / (2 * math.pi * 10.0), 1e-3
    y = np.interp(0.2 + tau, st.stamps, st.column("force_x"))
    assert abs(y - (1 - math.exp(-(tau + T / 2) / tau))) < 2e-4
    assert abs(y - (1 - math.exp(-1))) < 0.012  # the half-sample lead, 0.5 ms x slope 23/s
    assert np.all(st.column("force_x")[st.stamps < 0.2 - 1e-9] == 0.0)  # causal


def test_second_order_filter_step_response_at_one_time_constant():
    # Butterworth, zeta = 1/sqrt2, wn = 2 pi fc; at t = 1/wn: zeta wn t = wd t = 0.70711 and
    # y = 1 - e^-0.70711 (cos 0.70711 + sin 0.70711) = 1 - 0.49307 * 1.40987 = 0.30483
    st = _step_response(2)
    wn, T = 2 * math.pi * 10.0, 1e-3
    z = 1 / math.sqrt(2)

    def analog(t):
        wd = wn * math.sqrt(1 - z * z)
        return 1 - math.exp(-z * wn * t) * (
            math.cos(wd * t) + z / math.sqrt(1 - z * z) * math.sin(wd * t)
        )

    y = np.interp(0.2 + 1 / wn, st.stamps, st.column("force_x"))
    assert math.isclose(analog(1 / wn), 0.30483, abs_tol=1e-5)
    assert abs(y - analog(1 / wn + T / 2)) < 2e-4  # Tustin half-sample lead, as above
    assert abs(y - 0.30483) < 0.016
    # settles to the step without bias (0.4 s after it the envelope e^(-zeta wn t) is 2e-8)
    assert abs(st.column("force_x")[-1] - 1.0) < 1e-6


def test_filter_starts_at_steady_state():
    # constant 5 N from the first row: a filtered sensor reads 5 N from its first sample
    st = sample_all(truth(0.05, drive_fx=5.0), only("load_cell", cutoff_hz=20.0), SoleParams())[
        "load_cell"
    ]
    np.testing.assert_allclose(st.column("force_x"), 5.0, rtol=1e-12)


def test_quantization_rounds_to_the_step():
    # step 100 Pa: 101325 -> 1013.25 steps -> 1013 -> 101300; 101351 -> 1013.51 -> 101400
    tr = truth(0.01, p0=101325.0, p1=101351.0, p2=-149.0, p3=0.0)
    st = sample_all(tr, only("pressure", quantization=100.0), SoleParams())["pressure"]
    assert np.all(st.values == [101300.0, 101400.0, -100.0, 0.0])


def test_bias_is_added_and_quantization_applies_per_channel():
    tr = truth(0.01, friction_ground=0.26, normal_ground=700.26)
    st = sample_all(
        tr, only("force_plate", bias=[0.0, 1.0, 0.0], quantization=[0.5, 0, 0.1]), SoleParams()
    )["force_plate"]
    # x: 0.26 -> 0.5 steps -> 0.5; y: 0 + bias 1 (no step); z: 700.26 -> 700.3
    np.testing.assert_allclose(st.values, [[0.5, 1.0, 700.3]] * len(st), rtol=1e-12)


def test_noise_std_matches_the_spec_over_10k_samples():
    st = sample_all(
        truth(10.0), only("load_cell", noise_std=[0.5, 2.0], bias=1.5), SoleParams(), seed=11
    )["load_cell"]
    assert len(st) == 10001
    for j, sigma in enumerate([0.5, 2.0]):
        x = st.values[:, j]
        assert abs(x.std() - sigma) < 0.1 * sigma
        assert abs(x.mean() - 1.5) < 4 * sigma / math.sqrt(len(x))
    # the two channels are independent draws
    assert abs(np.corrcoef(st.values.T)[0, 1]) < 0.05


def test_noise_is_reproducible_per_seed_and_independent_per_sensor():
    tr = truth(0.5)
    a = sample_all(tr, SensorSuite(), SoleParams(), seed=5)
    b = sample_all(tr, SensorSuite(), SoleParams(), seed=5)
    c = sample_all(tr, SensorSuite(), SoleParams(), seed=6)
    assert np.array_equal(a["pressure"].values, b["pressure"].values)
    assert not np.array_equal(a["pressure"].values, c["pressure"].values)
    # disabling another sensor does not change this sensor's noise stream
    suite = SensorSuite()
    suite.imu_accel.enabled = False
    d = sample_all(tr, suite, SoleParams(), seed=5)
    assert "imu_accel" not in d
    assert np.array_equal(a["wrench"].values, d["wrench"].values)


def test_noise_std_from_datasheet_density():
    # 300 ug/sqrt(Hz) behind a 2nd-order 200 Hz Butterworth: ENBW = 200 * (pi/4)/sin(pi/4)
    # = 222.14 Hz; std = 300e-6 * 9.80665 * sqrt(222.14) = 0.043849 m/s^2
    assert math.isclose(
        noise_std_from_density(300e-6 * G, 1000.0, 200.0, 2), 0.043849, rel_tol=1e-4
    )
    # no filter: Nyquist bandwidth 500 Hz -> 1.0 * sqrt(500) = 22.36
    assert math.isclose(noise_std_from_density(1.0, 1000.0), math.sqrt(500.0))


# --------------------------------------------------------------------------- streaming = batch
def _mixed_suite():
    s = SensorSuite()  # realistic defaults: noise, filters, ADC steps
    s.force_plate.enabled = True
    s.load_cell.enabled = True
    s.imu_accel.delay = 0.0013
    s.strain.rate = 500.0
    s.strain.cutoff_hz = 50.0
    s.strain.filter_order = 1
    s.pressure.rate = 333.0
    s.pressure.delay = 0.002
    s.wrench.cutoff_hz = 100.0
    return s


@pytest.fixture(scope="module")
def plant_run():
    # a short real run with the valves opened at 50 ms, so the truth moves
    return simulate(Setup(SoleParams(), 0.2, valve_events=[(0.05, 0b1111, True)]))


def test_streaming_row_by_row_and_in_chunks_equals_batch(plant_run):
    r = plant_run
    p = r.setup.params
    pitch = [[0.0, 0.0], [0.1, 0.2], [0.2, -0.1]]
    batch = sample_all(r, _mixed_suite(), p, seed=9, pitch=pitch)
    assert set(batch) == set(SENSOR_NAMES)

    # row by row, through update() with dict rows (as a node would)
    bank = SensorBank(_mixed_suite(), p, seed=9, pitch=pitch)
    cols = r.as_dict()
    got = {n: ([], []) for n in SENSOR_NAMES}
    last = -1.0
    for i in range(len(r)):
        for name, stamp, values in bank.update(
            float(r["t"][i]), {c: float(v[i]) for c, v in cols.items()}
        ):
            assert stamp >= last  # time-ordered across sensors
            last = stamp
            got[name][0].append(stamp)
            got[name][1].append(values)
    for name in SENSOR_NAMES:
        assert np.array_equal(np.array(got[name][0]), batch[name].stamps), name
        assert np.array_equal(np.array(got[name][1]), batch[name].values), name

    # irregular chunks of raw rows through update_streams
    rng = np.random.default_rng(2)
    bank = SensorBank(_mixed_suite(), p, seed=9, pitch=pitch)
    chunks, i = [], 0
    while i < len(r):
        j = min(len(r), i + int(rng.integers(0, 40)))
        chunks.append(bank.update_streams(r["t"][i:j], r.data[i:j]))
        i = j
    merged = merge_streams(chunks)
    for name in SENSOR_NAMES:
        assert np.array_equal(merged[name].stamps, batch[name].stamps), name
        assert np.array_equal(merged[name].values, batch[name].values), name


def test_real_run_sensors_read_the_physics(plant_run):
    r = plant_run
    p = r.setup.params
    out = sample_all(r, SensorSuite.ideal(), p)
    # at rest before the valves open the IMU reads +g, the wrench the weight of both masses
    pre = out["imu_accel"].stamps < 0.04
    np.testing.assert_allclose(out["imu_accel"].column("accel_z")[pre], G, atol=1e-6)
    weight = (p.masses.m1 + p.masses.m2) * G  # 70.5 kg x 9.80665 = 691.37 N
    np.testing.assert_allclose(out["wrench"].column("force_z")[pre], weight, rtol=1e-6)
    # the samples are the truth at 1 ms instants (rows every record interval)
    k = np.searchsorted(r["t"], 0.1)
    assert math.isclose(r["t"][k], 0.1, abs_tol=1e-9)
    i = np.argmin(np.abs(out["pressure"].stamps - 0.1))
    assert math.isclose(
        out["pressure"].values[i, 0], np.interp(0.1, r["t"], r["p0"]), rel_tol=1e-12
    )
    # strain = wall length change over the 40 mm wall
    j = np.argmin(np.abs(out["strain"].stamps - 0.15))
    assert math.isclose(
        out["strain"].values[j, 0],
        np.interp(out["strain"].stamps[j], r["t"], r["wall_u_axial"]) / 0.04,
        rel_tol=1e-12,
    )


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "data, path",
    [
        ({"imu_accel": {"rate": -5.0}}, "sensors.imu_accel.rate"),
        ({"imu_accel": {"rat": 5.0}}, "sensors.imu_accel.rat"),
        ({"imu_acel": {}}, "sensors.imu_acel"),
        ({"imu_gyro": {"cutoff_hz": 600.0}}, "sensors.imu_gyro.cutoff_hz"),
        ({"strain": {"filter_order": 3}}, "sensors.strain.filter_order"),
        ({"pressure": {"noise_std": -1.0}}, "sensors.pressure.noise_std"),
        ({"wrench": {"noise_std": [1.0, "a"]}}, "sensors.wrench.noise_std[1]"),
        ({"load_cell": {"delay": -0.001}}, "sensors.load_cell.delay"),
        ({"force_plate": {"enabled": "yes"}}, "sensors.force_plate.enabled"),
        ({"imu_accel.quantization": -0.1}, "sensors.imu_accel.quantization"),
    ],
)
def test_bad_spec_names_the_field(data, path):
    with pytest.raises(ParameterError) as exc:
        sensor_suite_from_dict(data)
    assert exc.value.path == path
    assert path in str(exc.value)


def test_good_dict_overlays_defaults():
    s = sensor_suite_from_dict({"imu_accel.rate": 500.0, "wrench": {"noise_std": [1] * 6}})
    assert s.imu_accel.rate == 500.0 and s.wrench.noise_std == [1] * 6
    assert s.imu_gyro == SensorSuite().imu_gyro


def test_per_channel_list_of_wrong_length_names_the_field():
    suite = only("wrench", noise_std=[0.1, 0.1, 0.1])
    with pytest.raises(ParameterError, match=r"sensors\.wrench\.noise_std.*6 channels"):
        SensorBank(suite, SoleParams())


def test_bad_truth_names_the_column():
    bank = SensorBank(only("wrench"), SoleParams())
    with pytest.raises(ParameterError, match=r"truth\.normal_ground: missing"):
        bank.update(0.0, {"friction_ground": 0.0})
    with pytest.raises(ParameterError, match=r"truth\.friction_ground: non-finite"):
        bank.update(0.0, {"friction_ground": float("nan"), "normal_ground": 1.0})
    bank.update(0.001, {"friction_ground": 0.0, "normal_ground": 1.0})
    with pytest.raises(ParameterError, match=r"truth\.t: times must be strictly increasing"):
        bank.update(0.001, {"friction_ground": 0.0, "normal_ground": 1.0})


def test_bad_pitch_and_seed_are_refused():
    with pytest.raises(ParameterError, match="pitch"):
        SensorBank(SensorSuite(), SoleParams(), pitch=[[0.0, 0.1], [0.0, 0.2]])
    with pytest.raises(ParameterError, match="pitch"):
        SensorBank(SensorSuite(), SoleParams(), pitch="up")
    with pytest.raises(ParameterError, match="seed"):
        SensorBank(SensorSuite(), SoleParams(), seed=-1)


def test_rig_sensor_override_keeps_it_enabled():
    # docs/sensors.md's form: a rig's plate at another rate stays enabled unless told not to
    from slipsole_sim.scenarios import scenario_from_dict

    def plate(sensors):
        doc = {"scenario": {"type": "drop_test", "duration": 0.1, "sensors": sensors}}
        return sensor_suite_from_dict(scenario_from_dict(doc, "t").sensors).force_plate

    p = plate({"force_plate": {"rate": 2000.0}})
    assert p.enabled and p.rate == 2000.0
    assert plate({}).enabled
    assert not plate({"force_plate": {"rate": 2000.0, "enabled": False}}).enabled
