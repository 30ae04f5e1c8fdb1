"""The foot rolling through stance (slipsole_sim.foot) and what the sole's sensors see of it."""

import math

import numpy as np
import pytest

from slipsole_sim import foot as F
from slipsole_sim.gait import GaitParams, draw_step, generate_steps, pitch_profile
from slipsole_sim.plant import simulate
from slipsole_sim.run import scenario_pitch
from slipsole_sim.sensors import FootMotion, SensorSuite, sample_all


def _draw(seed=0):
    return draw_step(GaitParams(), np.random.default_rng(seed))


def test_pitch_derivatives_match_the_gait_profile():
    d = _draw(3)
    s = np.linspace(0.0, 1.0, 20001)
    th, d1, d2 = F.pitch_derivatives(s, d)
    np.testing.assert_allclose(th, pitch_profile(s, d), atol=1e-12)
    h = s[1] - s[0]
    inner = slice(2, -2)
    np.testing.assert_allclose(np.gradient(th, h)[inner], d1[inner], atol=2e-3 * abs(d1).max())
    # hand values: the heel rocker peak rate -theta0 pi / (2 s_ff) at s_ff / 2,
    # at toe off 2 theta_to / (1 - s_ho)
    _, r_mid, _ = F.pitch_derivatives(np.array([d["foot_flat_time"] / 2]), d)
    assert r_mid[0] == pytest.approx(-d["pitch_heel_strike"] * math.pi / (2 * d["foot_flat_time"]))
    _, r_end, a_end = F.pitch_derivatives(np.array([1.0]), d)
    assert r_end[0] == pytest.approx(2 * d["pitch_toe_off"] / (1 - d["heel_off_time"]))
    assert a_end[0] == pytest.approx(2 * d["pitch_toe_off"] / (1 - d["heel_off_time"]) ** 2)


def test_imu_kinematics_is_rigid_rotation_about_the_pivot():
    d = _draw(1)
    T = d["stance_time"]
    t = np.linspace(0.0, T, 50001)
    k = F.imu_kinematics(t, d, 0.10, 0.045, v0=(0.5, -0.3))
    h = t[1] - t[0]
    # v = dr/dt and a = dv/dt (away from the kinks: the pivot switch at foot flat, the
    # forefoot rocker's alpha step at heel off, the end of the impact)
    ok = (t > 0.001) & (np.abs(t / T - d["foot_flat_time"]) > 1e-3)
    ok &= (np.abs(t / T - d["heel_off_time"]) > 1e-3) & (np.abs(t - d["impact_duration"]) > 1e-4)
    for col in (0, 1):
        np.testing.assert_allclose(np.gradient(k["r"][:, col], h)[ok], k["v"][ok, col], atol=2e-3)
        np.testing.assert_allclose(
            np.gradient(k["v"][:, col], h)[ok],
            k["a"][ok, col],
            atol=0.05 + 1e-3 * abs(k["a"]).max(),
        )
    # at heel strike the relative velocity is v0 (the foot's arrival) and the impact decelerates
    np.testing.assert_allclose(k["v"][0], [0.5, -0.3], atol=1e-12)
    Ti = d["impact_duration"]
    k0 = F.imu_kinematics(np.array([Ti / 2]), d, 0.10, 0.045)
    k1 = F.imu_kinematics(np.array([Ti / 2]), d, 0.10, 0.045, v0=(0.5, -0.3))
    # the half-sine's peak pi v0 / (2 Ti), decelerating forward, upward (arresting the descent)
    np.testing.assert_allclose(k1["a"][0] - k0["a"][0], [-0.5, 0.3] * np.array(math.pi / (2 * Ti)))
    # foot flat: the rigid geometry, at rest
    i = np.searchsorted(t, 0.5 * (d["foot_flat_time"] + d["heel_off_time"]) * T)
    np.testing.assert_allclose(k["r"][i], [0.10 - d["forefoot_pivot_x"], 0.045], atol=1e-12)
    np.testing.assert_allclose(k["v"][i], [0.0, 0.0], atol=1e-12)
    # hand value at toe off: omega^2 r centripetal, alpha x r tangential
    th, om, al = k["theta"][-1], k["omega"][-1], k["alpha"][-1]
    lx, lz = 0.10 - d["forefoot_pivot_x"], 0.045
    rx, ry = math.cos(th) * lx - math.sin(th) * lz, math.sin(th) * lx + math.cos(th) * lz
    np.testing.assert_allclose(k["a"][-1], [-al * ry - om**2 * rx, al * rx - om**2 * ry])
    assert om == pytest.approx(2 * d["pitch_toe_off"] / ((1 - d["heel_off_time"]) * T))


def test_wall_load_shares_lever_rule_hand_values():
    xw = F.wall_positions(0.25, 3)
    np.testing.assert_allclose(xw, [0.0625, 0.125, 0.1875])
    sh = F.wall_load_shares(np.array([0.125, 0.15, 0.1875]), xw)
    np.testing.assert_allclose(sh.sum(axis=1), 1.0)
    np.testing.assert_allclose(sh[0], [1 / 3] * 3)
    # inside the span the moment is the load's: sum w_i x_i = x_cop
    assert sh[1] @ xw == pytest.approx(0.15)
    # at the front wall the rigid plate lifts off the rear one: 1 + (0.0625)(-0.0625)/var < 0
    np.testing.assert_allclose(sh[2], [0.0, 1.0 / 3.5, 2.5 / 3.5])
    cop = F.cop_position(np.array([0.0, 0.1, 1.0]), _draw(0) | {"foot_flat_time": 0.15})
    d = _draw(0)
    assert cop[0] == pytest.approx(d["heel_pivot_x"]) and cop[2] == pytest.approx(
        d["toe_off_cop_x"]
    )


@pytest.fixture(scope="module")
def dry_step():
    setup = next(generate_steps(1, "normal", seed=0))
    return setup, simulate(setup)


def test_batch_imu_sees_the_gait_pitch_rate_not_noise(dry_step):
    """The issue-9 bug: the batch sampled the IMU with no pitch (|gyro_y| <= noise)."""
    from slipsole_tools.detector_eval import detector_inputs

    setup, r = dry_step
    inp = detector_inputs(r, setup, seed=5, errors=None)  # the ideal IMU: a tight comparison
    t, gy = inp["imu_t"], inp["gyro"][:, 1]
    kin = setup.meta["tables"]["imu"]
    want = -np.interp(t, kin[:, 0], kin[:, 2])  # the gait's pitch rate, ROS sign (+ toes down)
    assert np.abs(want).max() > 3.0  # rad/s: a real stance, not a flat foot
    err = gy - want
    # what is left is the sensor (2.6e-3 rad/s noise, 1e-3 LSB, the 200 Hz low-pass lag)
    assert np.sqrt(np.mean(err**2)) < 0.05 * np.sqrt(np.mean(want**2))
    assert np.corrcoef(gy, want)[0, 1] > 0.999
    # the attitude follows the pitch too, and the accelerometer feels the roll
    assert (
        np.abs(
            inp["pitch"] - np.interp(t, setup.meta["pitch"][:, 0], setup.meta["pitch"][:, 1])
        ).max()
        < 0.05
    )
    assert np.abs(inp["accel"][:, 0]).max() > 20.0
    # with the default IMU errors (rate, bias, scale, misalignment, drops, jitter) it still is
    e = detector_inputs(r, setup, seed=5)
    want = -np.interp(e["imu_t"], kin[:, 0], kin[:, 2])
    assert np.corrcoef(e["gyro"][:, 1], want)[0, 1] > 0.99


def test_rolling_step_moves_the_imu_not_the_contact(dry_step):
    setup, r = dry_step
    kin = setup.meta["tables"]["imu"]
    t = r["t"]
    stuck = t > 0.05  # after the heel-strike micro-slide
    assert np.abs(r["vx2"][stuck]).max() < 1e-3  # the contact point does not slide
    v_imu = r["vx2"] + np.interp(t, kin[:, 0], kin[:, 6])  # the IMU's forward speed
    late = t > setup.meta["heel_off_time"] * setup.meta["stance_time"]
    assert v_imu[late].max() > 0.2
    assert v_imu[stuck & ~late].max() > 0.05  # the heel rocker moves it forward too


def test_node_and_batch_share_the_foot_motion(dry_step):
    setup, r = dry_step
    fm = scenario_pitch(setup)
    assert isinstance(fm, FootMotion)
    ideal = SensorSuite.ideal()
    s = sample_all(r, ideal, setup.params, pitch=fm)
    flat = sample_all(r, ideal, setup.params, pitch=setup.meta["pitch"])
    # the lever arm adds the IMU's acceleration about the contact; the gyro is the pitch rate
    np.testing.assert_array_equal(s["imu_gyro"].values, flat["imu_gyro"].values)
    assert np.abs(s["imu_accel"].values - flat["imu_accel"].values).max() > 10.0
    # each wall's strain follows the load's centre of pressure: the heel wall first, then the front
    ax = s["strain"].values[:, 0::2]
    st = s["strain"].stamps
    early = (st > 0.03) & (st < 0.08)
    late = (st > 0.4) & (st < 0.5)
    assert ax[early, 0].mean() < 2 * ax[early, 2].mean()  # compression is negative
    assert ax[late, 2].mean() < 2 * ax[late, 0].mean()


def test_rolling_off_gives_the_flat_foot_imu():
    g = GaitParams()
    g.foot.rolling = False
    setup = next(generate_steps(1, "normal", seed=0, gait=g))
    assert "imu_lever" not in setup.meta and "wall_strain_offset" not in setup.meta
    assert not isinstance(scenario_pitch(setup), FootMotion)
    np.testing.assert_array_equal(scenario_pitch(setup), setup.meta["pitch"])
