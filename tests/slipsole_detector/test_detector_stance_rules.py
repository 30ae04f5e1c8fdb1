"""The detector's stance rules of issue 9's second round, each against a hand-computed value.

- the specific force less what the foot's turning explains (``_impact_force``: tangential
  alpha x r plus centripetal omega x (omega x r)),
- the impact end found on it (``policy.impact_rolling``),
- the reference velocity averaged over ``policy.reference_time``,
- no dangerous slide at toe off (``geometry.toe_off_cop``).

Synthetic streams at 1024 Hz, so that every stamp and every difference of stamps is exact in
binary and the window counts below are not at the mercy of rounding: a window of T seconds
holds the samples k - j with j / 1024 <= T (10 ms: j <= 10, 11 samples; 20 ms: j <= 20), and
"60 ms after sample k" is sample k + 62 (61 / 1024 = 0.0596 s, 62 / 1024 = 0.0605 s).
"""

import math

import numpy as np
import pytest

from slipsole_detector.detector import (
    DetectorConfig,
    SlipDetector,
    StrainLoadModel,
    _impact_force,
    _pack_config,
)

G = 9.80665
DT = 1.0 / 1024.0
N_BLADDERS = 4


def bladder_strains(n, bladder, load=700.0, model=StrainLoadModel()):
    """(n, 4) axial strains with the whole ``load`` on one bladder: each bladder is an air
    spring of a quarter of the sole, F_i = (N(e_i) - c0) / 4, so bladder i needs
    N(e_i) = c0 + 4 load, i.e. x = 4 load / c1, e = 1 / (1 + x) - 1; the others read e = 0
    (F = 0). The detector's load is c0 + 700 = 704.9 N and its centre of pressure that
    bladder's centre, (i + 1/2) / 4 of the sole: 0.125 (heel), 0.625, 0.875 (toe)."""
    e = np.zeros((n, N_BLADDERS))
    x = N_BLADDERS * load / model.c1
    e[:, bladder] = 1.0 / (1.0 + x) - 1.0
    return e


def test_specific_force_less_the_rolling_by_hand():
    """Default geometry: IMU at (0.10, 0.045) m in sole_link, heel contact (0.02, 0), forefoot
    (0.185, 0.025). Pitch rate w = 4 rad/s, rate change alpha = 100 rad/s^2, measured
    specific force f = (5.0, 20.0) m/s^2 (x, z in the IMU's sole-aligned frame).

    Heel: r = (0.10 - 0.02, 0.045 - 0) = (0.08, 0.045).
      tangential alpha x r = (alpha r_z, -alpha r_x) = (100 * 0.045, -100 * 0.08) = (4.5, -8.0)
      centripetal omega x (omega x r) = -w^2 r = -16 * (0.08, 0.045) = (-1.28, -0.72)
      rolling (3.22, -8.72); f less it: (5.0 - 3.22, 20.0 + 8.72) = (1.78, 28.72).
    Forefoot: r = (0.10 - 0.185, 0.045 - 0.025) = (-0.085, 0.02).
      tangential (100 * 0.02, -100 * -0.085) = (2.0, 8.5); centripetal -16 r = (1.36, -0.32)
      rolling (3.36, 8.18); f less it: (5.0 - 3.36, 20.0 - 8.18) = (1.64, 11.82).
    """
    c = _pack_config(DetectorConfig())
    assert _impact_force(c, 0, 5.0, 20.0, 4.0, 100.0) == pytest.approx((1.78, 28.72), abs=1e-12)
    assert _impact_force(c, 1, 5.0, 20.0, 4.0, 100.0) == pytest.approx((1.64, 11.82), abs=1e-12)
    # not turning: nothing to remove
    assert _impact_force(c, 0, 5.0, 20.0, 0.0, 0.0) == (5.0, 20.0)


def heel_stance(n=200, slide=3.0, burst=None, spike=(0, 14)):
    """A loaded stance on the heel bladder (CoP 0.125: heel contact) from sample 0, the heel
    sliding forward at ``slide`` m/s^2 from touchdown, a vertical heel-strike impact of
    +25 m/s^2 on samples spike[0]..spike[1] (|f| ~ 35 m/s^2 > 2 g), and optionally the foot
    turning toes down about the detector's own heel point (``burst`` = (first sample,
    samples, total turn in rad)): theta = Theta (u - sin(2 pi u) / (2 pi)), u from 0 to 1,
    a rate pulse from 0 to 2 Theta / T and back to 0. Returns t, f, gyro, pitch, strains."""
    geo = DetectorConfig().geometry
    rx, rz = geo.imu_x - geo.heel_x, geo.imu_z - geo.heel_z
    t = np.arange(n) * DT
    th, w, al = np.zeros(n), np.zeros(n), np.zeros(n)
    if burst is not None:
        k0, m, big = burst
        T = m * DT
        u = np.clip((t - k0 * DT) / T, 0.0, 1.0)
        on = (u > 0.0) & (u < 1.0)
        th = big * (u - np.sin(2 * np.pi * u) / (2 * np.pi))
        w = np.where(on, big / T * (1 - np.cos(2 * np.pi * u)), 0.0)
        al = np.where(on, big / T**2 * 2 * np.pi * np.sin(2 * np.pi * u), 0.0)
    # the IMU's acceleration in its own frame: R^T (slide, impact) + the rolling about the heel
    c, s = np.cos(th), np.sin(th)
    az_floor = np.where((np.arange(n) >= spike[0]) & (np.arange(n) <= spike[1]), 25.0, 0.0)
    fx = c * slide - s * (az_floor + G) + (al * rz - w * w * rx)
    fz = s * slide + c * (az_floor + G) + (-al * rx - w * w * rz)
    f = np.column_stack([fx, np.zeros(n), fz])
    gyr = np.column_stack([np.zeros(n), w, np.zeros(n)])
    return t, f, gyr, th, bladder_strains(n, 0)


def first_declared(res):
    return int(np.flatnonzero(res["slipping"] > 0.5)[0])


@pytest.mark.parametrize("ref_time, declared", [(0.0, 76 + 17), (0.01, 76 + 13), (0.02, 76 + 8)])
def test_reference_velocity_is_averaged_over_reference_time(ref_time, declared):
    """The heel slides at 3 m/s^2 from touchdown: v_c(k) = 3 k / 1024 = k dv, dv = 0.0029297
    m/s. The impact's last sample above 2 g is 14, so slides are judged from sample
    14 + 62 = 76 (k0); until then the running minimum follows v_c, at sample 75 it is v_c(75).
    At k0 the minimum becomes the mean of v_c over reference_time, which lags v_c by half the
    window: 0 ms: v_c(76) > v_c(75), the minimum stays v_c(k0) - dv; 10 ms (11 samples): v_c(k0)
    - 5 dv; 20 ms (21 samples): v_c(k0) - 10 dv. Declared at the first k with v_c(k) - min >
    slide_speed = 0.05 m/s = 17.07 dv: k - k0 + 1 > 17.07 -> k0 + 17; k - k0 + 5 > 17.07 ->
    k0 + 13; k - k0 + 10 > 17.07 -> k0 + 8."""
    cfg = DetectorConfig()
    cfg.policy.reference_time = ref_time
    t, f, gyr, th, e = heel_stance()
    res = SlipDetector(cfg).run(t, f, gyr, th, t, e)
    assert res["contact"][0] == 0 and res["cop"][0] == pytest.approx(0.125)
    assert res["velocity"][100] == pytest.approx(100 * 3.0 * DT, rel=1e-9)
    k = first_declared(res)
    assert k == declared
    dv = 3.0 * DT
    lag = {0.0: 1, 0.01: 5, 0.02: 10}[ref_time]
    assert res["slip_velocity"][k] == pytest.approx((k - 76 + lag) * dv, rel=1e-9)


def test_impact_end_is_found_on_the_specific_force_less_the_rolling():
    """The same heel slide, and from sample 30 to 70 the foot turning 0.06 rad toes down about
    its heel (peak rate 2 Theta / T = 3.15 rad/s, peak rate change 2 pi Theta / T^2 = 247
    rad/s^2): the rolling swings the IMU to |f| up to ~30 m/s^2 > 2 g without any impact.
    With impact_rolling the impact ends at the heel strike's last sample (14) as without the
    turn, so the slide is declared at 14 + 62 + 13 = 89 (previous test); on the raw |f| it
    ends at the turn's last sample above 2 g, K (computed here from the input: 66), and the
    slide is declared at K + 62 + 13 = 141. (What the correction leaves, up to 1.18 g, is the
    detector's backward-difference rate change lagging the true one by half a sample.)"""
    burst = (30, 40, 0.06)
    t, f, gyr, th, e = heel_stance(burst=burst)
    g2 = (2.0 * G) ** 2
    fn2 = (f**2).sum(axis=1)
    K = int(np.flatnonzero(fn2[:154] > g2)[-1])  # impact_span 0.15 s: samples 0..153
    assert K == 66 and fn2[30:70].max() > (2.8 * G) ** 2
    # what the detector's rolling correction leaves of the turn is far below 2 g
    c = _pack_config(DetectorConfig())
    wy_prev = np.concatenate([[0.0], gyr[:-1, 1]])
    alpha = (gyr[:, 1] - wy_prev) / DT
    rest = [_impact_force(c, 0, f[k, 0], f[k, 2], gyr[k, 1], alpha[k]) for k in range(15, 154)]
    assert max(math.hypot(*r) for r in rest) < 1.5 * G

    on = SlipDetector(DetectorConfig()).run(t, f, gyr, th, t, e)
    assert first_declared(on) == 14 + 62 + 13
    cfg = DetectorConfig()
    cfg.policy.impact_rolling = False
    off = SlipDetector(cfg).run(t, f, gyr, th, t, e)
    assert first_declared(off) == K + 62 + 13
    # the contact point does not move with the turn: v_c stays the heel's own 3 m/s^2 slide
    assert np.abs(on["velocity"][80:] - 3.0 * t[80:]).max() < 1e-4


def toe_off_stance(cop_bladders, fire_backward=True):
    """Heel load (CoP 0.125) and a still foot for samples 0..109: the impact window (no |f|
    above 2 g: 60 ms from touchdown, sample 62) and a 20 ms rest (21 samples) give a rest
    at sample 83, so v_c is absolute (zero at the rest) and the stance has been on its heel
    (a forefoot slide after it is push-off). From sample 110 the load moves forward onto
    the bladder cop_bladders[j - 1] (j = 1, 2, ... counts the samples from 110) and the sole
    slides backward at 3 m/s^2."""
    n = 110 + 100
    t = np.arange(n) * DT
    ax = np.where(np.arange(n) >= 110, -3.0, 0.0)
    f = np.column_stack([ax, np.zeros(n), np.full(n, G)])
    e = bladder_strains(n, 0)
    for j in range(1, 101):
        e[109 + j] = bladder_strains(1, cop_bladders(j))[0]
    cfg = DetectorConfig()
    cfg.policy.fire_backward = fire_backward
    return SlipDetector(cfg).run(t, f, np.zeros((n, 3)), np.zeros(n), t, e)


def test_no_dangerous_slide_is_declared_at_toe_off():
    """Backward slide after the rest: v_c(j) = -3 (j - 1/2) / 1024 (trapezoid from the rest's
    a_x = 0), its slope over 30 ms exactly -3 m/s^2.

    CoP 0.625 (bladder 2; > cop_forefoot 0.6: forefoot contact, below toe_off_cop 0.85):
    declared once 3 (j - 1/2) / 1024 > 0.05 -> j = 18 (sample 127); dangerous once projected
    to 0.5 m/s in the 0.1 s horizon: u + 3 x 0.1 >= 0.5, u >= 0.2 -> j - 1/2 >= 68.27 -> j =
    69 (sample 178; the distance projection, < 0.05 m, is short of 10 cm there).
    CoP 0.875 (bladder 3, toe off) from the start: no slide declared at all.
    CoP 0.625 until j = 39, then toe off: declared at j = 18 and kept, never dangerous."""
    fore = toe_off_stance(lambda j: 2)
    assert fore["contact"][127] == 1 and fore["cop"][127] == pytest.approx(0.625)
    assert first_declared(fore) == 110 + 18 - 1
    assert fore["slip_velocity"][127] == pytest.approx(-3.0 * 17.5 * DT, rel=1e-9)
    fired = int(np.flatnonzero(fore["dangerous"] > 0.5)[0])
    assert fired == 110 + 69 - 1 and fore["confidence"][fired] >= 0.5

    toe = toe_off_stance(lambda j: 3)
    assert toe["cop"][150] == pytest.approx(0.875)
    assert not (toe["slipping"] > 0.5).any() and not (toe["dangerous"] > 0.5).any()

    late = toe_off_stance(lambda j: 2 if j < 40 else 3)
    assert first_declared(late) == 127
    assert (late["slipping"][127:] > 0.5).all()  # the slide goes on ...
    assert not (late["dangerous"] > 0.5).any()  # ... but is not dangerous at toe off
    assert (late["confidence"] < 0.5).all()


def test_a_backward_push_off_slide_is_declared_but_fires_only_if_asked():
    """The same backward slide (CoP 0.625) with the default policy (fire_backward false):
    declared at j = 18 (sample 127) with the same signed speed, never dangerous, confidence
    below the controller's 0.5; with fire_backward true dangerous at j = 69 (sample 178)."""
    held = toe_off_stance(lambda j: 2, fire_backward=False)
    assert DetectorConfig().policy.fire_backward is False
    assert first_declared(held) == 110 + 18 - 1
    assert held["slip_velocity"][127] == pytest.approx(-3.0 * 17.5 * DT, rel=1e-9)
    assert (held["slipping"][127:] > 0.5).all()
    assert not (held["dangerous"] > 0.5).any() and (held["confidence"] < 0.5).all()
    fired = toe_off_stance(lambda j: 2, fire_backward=True)
    assert int(np.flatnonzero(fired["dangerous"] > 0.5)[0]) == 110 + 69 - 1


def turning_stance(turn_rate=None, peak=8.0, T=0.25):
    """Still on the heel bladder (CoP 0.125: heel contact) until 0.15 s (a rest at sample 83),
    then the loaded foot turns about the vertical through its forefoot (heel raised, as the
    MS walk's right foot at a turn of the walk): w_z = peak sin(pi u) over T, the IMU
    r = (imu_x - forefoot_x, 0) = (-0.085, 0) m from the pivot. Its specific force is
    omega x (omega x r) + alpha x r + g = (0.085 w_z^2, -0.085 dw_z/dt, g): a forward
    centripetal acceleration the sagittal detector integrates as a forward speed."""
    cfg = DetectorConfig()
    if turn_rate is not None:
        cfg.policy.turn_rate = turn_rate
    geo = cfg.geometry
    rx = geo.imu_x - geo.forefoot_x
    n = 512
    t = np.arange(n) * DT
    u = np.clip((t - 0.15) / T, 0.0, 1.0)
    wz = peak * np.sin(np.pi * u)
    dwz = peak * np.pi / T * np.cos(np.pi * u) * ((u > 0) & (u < 1))
    f = np.column_stack([-rx * wz**2, rx * dwz, np.full(n, G)])
    gyr = np.column_stack([np.zeros(n), np.zeros(n), wz])
    return SlipDetector(cfg).run(t, f, gyr, np.zeros(n), t, bladder_strains(n, 0))


def test_a_foot_turning_about_its_vertical_axis_is_not_a_slide():
    """The speed the turn's centripetal term integrates to: 0.085 x int w_z^2 dt = 0.085 x
    peak^2 T / 2 = 0.085 x 64 x 0.125 = 0.68 m/s. Without the turn rule (turn_rate beyond any
    rate) the detector, absolute from the rest, declares it as a forward heel slide and fires;
    with it (|w_z| > 1.5 rad/s and > |w_y|: from u = asin(1.5 / 8) / pi = 0.06 to 0.94 of the
    turn) nothing is declared: before and after those limits the turn adds
    0.085 x 64 x 0.25 x 2 x int_0^0.06 sin^2(pi u) du = 0.002 m/s, below slide_speed."""
    off = turning_stance(turn_rate=1000.0)
    end = 410  # the turn ends at 0.4 s = sample 409.6 (a rest follows: v_c = 0 again)
    assert off["velocity"][end] == pytest.approx(0.085 * 64 * 0.125, rel=0.01)
    assert (off["slipping"] > 0.5).any() and (off["dangerous"] > 0.5).any()
    on = turning_stance()
    assert not (on["slipping"] > 0.5).any() and not (on["dangerous"] > 0.5).any()
    assert (on["in_stance"] > 0.5).all()
