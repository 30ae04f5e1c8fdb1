"""The IMU error model (slipsole_sim.imu_errors): per-recording draws within the datasheet
ranges, and what they do to the sampled streams."""

import math

import numpy as np
import pytest

from slipsole_sim.imu_errors import (
    ImuErrorModel,
    apply_imu_errors,
    chip_matrix,
    draw_imu_errors,
    sample_with_errors,
    suite_with_errors,
)
from slipsole_sim.sensors import SensorStream, SensorSuite, butterworth_enbw

G = 9.80665


def _draw(seed=0, **over):
    d = draw_imu_errors(ImuErrorModel(), np.random.default_rng(seed))
    d.update(over)
    return d


def test_draws_stay_in_the_datasheet_ranges_and_repeat():
    m = ImuErrorModel()
    rates = set()
    for seed in range(40):
        d = _draw(seed)
        rates.add(d["rate"])
        assert np.all(np.abs(d["accel_bias"]) <= 20e-3 * G)
        assert np.all(np.abs(d["gyro_bias"]) <= math.radians(1.0))
        assert np.all(np.abs(d["misalignment"]) <= math.radians(3.0))
        assert abs(d["attitude_error"]) <= math.radians(2.0)
        assert 0.0 <= d["attitude_latency"] <= 0.02
        assert m.accel_noise_density[0] <= d["accel_noise_density"] <= m.accel_noise_density[1]
    assert rates == {200.0, 500.0, 1000.0}
    a, b = _draw(7), _draw(7)
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_suite_with_errors_hand_values():
    d = _draw(1, rate=200.0, accel_noise_density=100e-6 * G, attitude_latency=0.01)
    s = suite_with_errors(SensorSuite(), d)
    assert s.imu_accel.rate == s.imu_gyro.rate == s.imu_orientation.rate == 200.0
    assert s.imu_accel.cutoff_hz == 80.0  # 0.4 x 200 Hz, below Nyquist (BMI088: 80 Hz)
    want = 100e-6 * G * math.sqrt(butterworth_enbw(80.0, 2))
    assert s.imu_accel.noise_std == pytest.approx(want)
    assert s.imu_accel.bias == pytest.approx(list(d["accel_bias"]))
    assert s.imu_orientation.delay == 0.01 and s.imu_orientation.bias == d["attitude_error"]
    assert SensorSuite().imu_accel.rate == 1000.0  # the input suite is left alone


def test_misalignment_scale_drops_and_jitter():
    n = 2000
    st = np.arange(n) / 500.0
    f = np.tile([0.0, 0.0, G], (n, 1))
    w = np.tile([0.0, 1.0, 0.0], (n, 1))
    streams = {
        "imu_accel": SensorStream("imu_accel", ("x", "y", "z"), ("",) * 3, st, f),
        "imu_gyro": SensorStream("imu_gyro", ("x", "y", "z"), ("",) * 3, st, w),
        "imu_orientation": SensorStream("imu_orientation", ("p",), ("",), st, np.zeros((n, 1))),
        "strain": SensorStream("strain", ("a",), ("",), st, np.zeros((n, 1))),
    }
    delta = math.radians(3.0)  # chip pitched toes-down on the sole, unseen by the AHRS
    d = _draw(
        2,
        rate=500.0,
        misalignment=np.array([0.0, delta, 0.0]),
        accel_scale_error=np.array([0.0, 0.0, 0.01]),
        dropped_fraction=0.25,
        timestamp_jitter=1e-4,
    )
    out = apply_imu_errors(streams, d, np.random.default_rng(0))
    a = out["imu_accel"].values
    # R^T (0, 0, g) for R = Ry(delta): x reads -g sin(delta) (0.51 m/s^2 at 3 deg)
    np.testing.assert_allclose(a[:, 0], -G * math.sin(delta))
    np.testing.assert_allclose(a[:, 2], 1.01 * G * math.cos(delta))
    np.testing.assert_allclose(chip_matrix(d, "imu_gyro") @ [0, 1, 0], out["imu_gyro"].values[0])
    kept = len(out["imu_accel"].stamps)
    assert 0.70 * n < kept < 0.80 * n
    assert len(out["imu_gyro"].stamps) == len(out["imu_orientation"].stamps) == kept
    assert np.all(np.diff(out["imu_accel"].stamps) > 0)
    assert out["strain"] is streams["strain"]


@pytest.fixture(scope="module")
def dry_step():
    from slipsole_sim.gait import generate_steps
    from slipsole_sim.plant import simulate

    setup = next(generate_steps(1, "normal", seed=0))
    return setup, simulate(setup)


def test_sample_with_errors_off_is_the_ideal_model_on_draws_per_seed(dry_step):
    from slipsole_sim.run import scenario_pitch
    from slipsole_sim.sensors import sample_all

    setup, r = dry_step
    pitch = scenario_pitch(setup)
    suite = SensorSuite()
    ref = sample_all(r, suite, setup.params, seed=3, pitch=pitch)
    off, none = sample_with_errors(r, suite, setup.params, 3, pitch, None)
    assert none is None
    np.testing.assert_array_equal(off["imu_accel"].values, ref["imu_accel"].values)
    on, d = sample_with_errors(r, suite, setup.params, 3, pitch, ImuErrorModel())
    o = on["imu_orientation"]
    assert np.median(np.diff(o.stamps)) == pytest.approx(1.0 / d["rate"], rel=0.01)
    # the attitude: the sole's pitch, late by the latency, off by the error (+ 0.005 rad noise)
    tab = setup.meta["pitch"]
    want = np.interp(o.stamps - d["attitude_latency"], tab[:, 0], tab[:, 1]) + d["attitude_error"]
    assert np.median(np.abs(o.values[:, 0] - want)) < 0.01
    again, d2 = sample_with_errors(r, suite, setup.params, 3, pitch, ImuErrorModel())
    np.testing.assert_array_equal(again["imu_accel"].values, on["imu_accel"].values)
    _, d3 = sample_with_errors(r, suite, setup.params, 4, pitch, ImuErrorModel())
    assert not np.array_equal(d3["accel_bias"], d["accel_bias"])
