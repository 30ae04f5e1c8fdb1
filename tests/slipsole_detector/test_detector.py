"""Slip detector core on synthetic streams with hand-computed expectations."""

import math

import numpy as np
import pytest

from slipsole_detector.detector import (
    DetectorConfig,
    InputError,
    SlipDetector,
    StrainLoadModel,
    run_batch,
)

G = 9.80665
DT = 1e-3


def stance_strain(load, model=StrainLoadModel()):
    """Axial strain that the default load model maps to ``load`` newtons (inverse by hand)."""
    # load = c0 + c1 x, x = 1/(1+e) - 1  ->  e = 1/(1 + (load - c0)/c1) - 1
    x = (load - model.c0) / model.c1
    return 1.0 / (1.0 + x) - 1.0


def feed(det, n, ax=0.0, t0=0.0, load=700.0, pitch=0.0, gyro_y=0.0):
    out = []
    e = stance_strain(load)
    for k in range(n):
        t = t0 + k * DT
        det.on_strain(t, [e, e, e])
        c, s = math.cos(pitch), math.sin(pitch)
        # specific force in the pitched IMU frame: R_y^T (ax, 0, g)
        f = np.array([c * ax - s * G, 0.0, s * ax + c * G])
        out.append(det.on_imu(t, f, [0.0, gyro_y, 0.0], pitch))
    return out


def test_load_model_inverts_the_isothermal_air_spring():
    m = StrainLoadModel()
    # e = -0.25: x = 1/0.75 - 1 = 0.33333; load = 4.9 + 2026.5 * 0.33333 = 680.4 N
    assert m.load(-0.25) == pytest.approx(4.9 + 2026.5 / 3.0, rel=1e-9)
    e = np.linspace(-0.4, 0.0, 50)
    f = 12.0 + 1900.0 * (1 / (1 + e) - 1) + 300.0 * (1 / (1 + e) - 1) ** 2
    fit = StrainLoadModel.fit(e, f)
    assert (fit.c0, fit.c1, fit.c2) == pytest.approx((12.0, 1900.0, 300.0), rel=1e-6)


def test_stuck_loaded_sole_never_slips_even_pitched():
    det = SlipDetector(DetectorConfig())
    out = feed(det, 500, ax=0.0, pitch=math.radians(20))
    assert all(o.in_stance for o in out)
    assert not any(o.slipping for o in out)
    assert max(abs(o.accel_x) for o in out) < 1e-9  # gravity removed exactly by the attitude


def test_forward_acceleration_is_declared_then_fired_with_hand_computed_latency():
    """Replaces the old pin (declared at a 0.01 m/s rise): issue 9 asks to fire on a slide
    that becomes dangerous, not on any micro-slip. A slide is declared at slide_speed
    (0.05 m/s), dangerous (confidence >= 0.5, the valve controller's gate) when projected to
    reach 0.5 m/s within the 0.1 s horizon."""
    det = SlipDetector(DetectorConfig())
    feed(det, 100)  # 100 ms stuck stance: a foot-flat rest (v_c = 0)
    assert det.health()["rests"] == 1
    out = feed(det, 200, ax=2.0, t0=0.1)
    first = next(i for i, o in enumerate(out) if o.slipping)
    # trapezoid from the last still sample (a_x = 0): v_k = 2.0 * (k + 0.5) * 1e-3, so the
    # speed exceeds 0.05 m/s first at k = 25 (v = 0.051)
    assert first == 25
    assert out[first].onset_stamp == pytest.approx(0.099, abs=1.5e-3)  # back-dated to the rest
    assert out[first].slip_velocity == pytest.approx(0.051, rel=1e-6)
    # the slope over the 30 ms window is exact for a constant 2 m/s^2: projected 0.051 + 0.2
    assert out[first].contact_accel == pytest.approx(2.0, rel=1e-6)
    assert not out[first].dangerous and out[first].confidence < 0.5
    assert out[first].confidence == pytest.approx(0.49 * 0.251 / 0.5, rel=1e-6)
    # dangerous once v + 2.0 x 0.1 >= 0.5: v_k >= 0.3 first at k = 150 (the distance
    # projection, 0.022 + 0.03 + 0.01 m, is still short of 10 cm there)
    fired = next(i for i, o in enumerate(out) if o.dangerous)
    assert fired == 150 and out[fired].confidence >= 0.5
    assert all(o.slipping for o in out[first:])


def test_a_foot_rolling_over_its_heel_is_not_a_slide_but_a_sliding_heel_is():
    """A rigid foot turning about its heel contact (toes up 0.3 rad -> flat in 0.15 s): the
    IMU on the shoe, 5.5 cm ahead of and 7 cm above the heel, moves forward by omega x r
    while the heel does not slide; with the heel also sliding forward at 4 m/s^2 from 60 ms it
    is a slip."""
    cfg = DetectorConfig()
    cfg.geometry.imu_x, cfg.geometry.imu_z = 0.075, 0.07
    geo = cfg.geometry
    r = np.array([geo.imu_x - geo.heel_x, geo.imu_z - geo.heel_z])
    T, n = 0.15, 250
    t = np.arange(n) * DT
    th = np.where(t < T, -0.3 + 0.3 * (1 - np.cos(np.pi * t / T)) / 2, 0.0)
    w = np.gradient(th, DT)

    def imu(slide_acc):
        x_heel = np.where(t > 0.06, 0.5 * slide_acc * (t - 0.06) ** 2, 0.0)
        c, s = np.cos(th), np.sin(th)
        px = x_heel + c * r[0] + s * r[1]  # R_y(theta) r in the floor frame
        pz = -s * r[0] + c * r[1]
        ax, az = np.gradient(np.gradient(px, DT), DT), np.gradient(np.gradient(pz, DT), DT)
        f = np.column_stack([c * ax - s * (az + G), np.zeros(n), s * ax + c * (az + G)])
        return f, np.gradient(px, DT)

    e = np.full((n, 4), stance_strain(700.0))
    for slide, want in ((0.0, False), (4.0, True)):
        f, v_imu = imu(slide)
        gyr = np.column_stack([np.zeros(n), w, np.zeros(n)])
        res = SlipDetector(cfg).run(t, f, gyr, th, t, e)
        if not slide:
            assert v_imu.max() - v_imu.min() > 0.2  # the IMU moves forward by rolling
            assert np.abs(res["velocity"][10:]).max() < 0.02  # the contact point does not
        assert bool(res["slipping"].any()) is want and bool(res["dangerous"].any()) is want


@pytest.mark.parametrize(
    "case, msg",
    [
        ("deg/s", "deg/s sent as rad/s"),
        ("g", "accelerometer in g or mg"),
        ("upside down", "mounted upside down"),
    ],
)
def test_wrong_units_or_frame_latch_a_fault_and_block_any_slip(case, msg):
    """Bad input (issue 9): a gyro in deg/s, an accelerometer in g, a sensor upside down are
    told apart from real motion, reported, and no slip is declared however the sole moves."""
    det = SlipDetector(DetectorConfig())
    e = stance_strain(700.0)
    ok = SlipDetector(DetectorConfig())
    for k in range(400):
        t = k * DT
        ax = 3.0 if k >= 200 else 0.0  # still, then a real forward slide
        wy = 1.0 if 100 <= k < 110 else 0.0  # a short roll
        f = np.array([ax, 0.0, G])
        gyro = np.array([0.0, wy, 0.0])
        if case == "deg/s":
            gyro = np.degrees(gyro) * 50.0  # 2865 deg/s read as rad/s
        elif case == "g":
            f = f / G
        elif case == "upside down":
            f = f * np.array([1.0, -1.0, -1.0])
        det.on_strain(t, [e, e, e, e])
        o = det.on_imu(t, f, gyro, None)
        ok.on_strain(t, [e, e, e, e])
        o_ok = ok.on_imu(t, [ax, 0.0, G], [0.0, wy, 0.0], None)
        assert not o.slipping
    assert msg in det.health()["fault"] and det.fault == det.health()["fault"]
    assert o.fault != 0
    # the same motion in the right units: no fault, and the slide is declared and fires
    assert ok.health()["fault"] == "" and o_ok.slipping and o_ok.dangerous


def test_light_load_is_not_a_slip():
    det = SlipDetector(DetectorConfig(body_mass=70.0))
    # 0.15 BW stance threshold = 103 N; 80 N is swing/unloading: no stance, no slip
    out = feed(det, 80, ax=3.0, load=80.0)
    assert not any(o.in_stance or o.slipping for o in out)


def test_zero_velocity_update_ends_a_slip():
    det = SlipDetector(DetectorConfig())
    feed(det, 50)
    out = feed(det, 40, ax=2.0, t0=0.05)
    assert out[-1].slipping
    out = feed(det, 30, ax=0.0, t0=0.09)
    # still for rest_time (20 ms) -> zero-velocity update -> the slip ends
    assert not out[-1].slipping and out[-1].velocity == 0.0


@pytest.mark.parametrize(
    "bad, reason",
    [
        (dict(accel=[math.nan, 0, G]), "non-finite imu sample"),
        (dict(accel=[0, 0, math.inf]), "non-finite imu sample"),
        (dict(gyro=[0, math.nan, 0]), "non-finite imu sample"),
        (dict(stamp=0.0495), "out-of-order imu stamp"),
        (dict(frame_id="wrong_frame"), "imu frame 'wrong_frame', expected 'sole_imu_link'"),
    ],
)
def test_bad_imu_samples_are_refused_counted_and_harmless(bad, reason):
    det = SlipDetector(DetectorConfig())
    feed(det, 51)
    kw = dict(stamp=0.051, accel=[5.0, 0, G], gyro=[0, 0, 0], pitch=0.0, frame_id="sole_imu_link")
    kw.update(bad)
    with pytest.raises(InputError, match=reason.split("'")[0]):
        det.on_imu(kw["stamp"], kw["accel"], kw["gyro"], kw["pitch"], kw["frame_id"])
    assert det.rejected == {reason: 1}
    out = feed(det, 20, t0=0.052)  # it goes on as before
    assert all(o.in_stance and not o.slipping for o in out)


def test_stale_strain_means_unknown_load_and_no_detection():
    det = SlipDetector(DetectorConfig(strain_timeout=0.05))
    feed(det, 50)
    out = []
    for k in range(100):  # IMU only: strain stops at t = 0.049
        t = 0.05 + k * DT
        out.append(det.on_imu(t, [3.0, 0, G], [0, 0, 0], 0.0))
    assert not any(o.slipping for o in out[60:])
    assert math.isnan(out[-1].estimated_normal_force)


def test_batch_equals_streaming():
    rng = np.random.default_rng(3)
    n = 400
    t = np.arange(n) * DT
    acc = np.column_stack(
        [
            np.where(t > 0.2, 2.5, 0.0) + 0.04 * rng.standard_normal(n),
            np.zeros(n),
            G + 0.04 * rng.standard_normal(n),
        ]
    )
    gyr = np.zeros((n, 3))
    e = np.full((n, 3), stance_strain(650.0))
    a = run_batch(SlipDetector(), t, acc, gyr, np.zeros(n), t, e)
    det = SlipDetector()
    s = []
    for i in range(n):
        det.on_strain(t[i], e[i])
        s.append(det.on_imu(t[i], acc[i], gyr[i], 0.0).slipping)
    assert np.array_equal(a["slipping"] > 0.5, np.array(s))
    assert a["slipping"][t < 0.2].sum() == 0 and a["slipping"][-1] == 1


def test_orientation_and_axial_gauge_rules():
    """One rule each for the node and the offline evaluation: an IMU orientation is provided
    unless orientation_covariance[0] < 0 (Imu.msg: -1); the load reads the *_axial gauges."""
    from slipsole_detector.detector import axial_gauges, has_orientation

    assert has_orientation(0.0) is True and has_orientation(1e-4) is True
    assert has_orientation(-1.0) is False
    np.testing.assert_array_equal(has_orientation(np.array([-1.0, 0.0, 2.0])), [False, True, True])
    names = ["wall0_axial", "wall0_shear", "wall1_axial", "wall1_shear"]
    assert axial_gauges(names) == [0, 2] and axial_gauges(("wall0_shear",)) == []
