"""The foot rolling through stance: rockers, the IMU's lever-arm motion, the centre of pressure.

ROS-free. The plant (``plant.py``) holds one contact point, the sole bottom M2 on the floor;
its x2 is the sole's slide. A real foot does not stay flat on it: it rolls through stance
over three rockers (Perry 1992, ch. 3):

* heel rocker, heel strike -> foot flat: the foot lands toes up (theta0 15-25 deg) and
  rotates toes-down about the heel's contact point;
* foot flat -> heel off: the sole is flat on the floor (theta = 0);
* forefoot rocker, heel off -> toe off: the heel rises and the foot rotates toes-down about
  the metatarsal heads.

A point of the foot at (x, z) in the foot frame (x forward from the heel end of the sole, z up
from the sole bottom) is, relative to the rocker's pivot p (on the floor, in contact, not
sliding unless the plant's contact slides), at ``r = R(theta) (x - p_x, z)`` in the floor frame
(x forward, y up; theta + = toes up, R the rotation turning +x towards +y). Its motion relative
to the pivot is the rigid-body kinematics (velocity ``omega x r``; acceleration tangential
``alpha x r`` plus centripetal ``-omega^2 r``)::

    v_rel = omega (-r_y, r_x),     a_rel = alpha (-r_y, r_x) - omega^2 (r_x, r_y)

so the IMU moves forward (and gets a pitch rate and an acceleration) while the contact point
does not slide. At the heel strike the foot arrives faster than the plant's contact point
(the plant lands the sole with the momentum-equivalent velocity, ``gait.py``) and moving down;
the IMU's velocity relative to the contact, (v_heel_x - vx_contact, v_heel_y), is arrested in
``impact_duration`` by a half-sine deceleration (the heel pad and the sole's compliance): the
heel-strike impact transient of a foot-worn IMU (Whittle 1999: a spike in the first
~10-30 ms; real foot IMUs show 30-110 m/s^2, docs/real-gait.md).

The centre of pressure (CoP) follows the rockers (approximate shape after Perry 1992 and
Chiu et al. 2013, Gait Posture 37(1): 43-48): at the heel pivot through the heel rocker,
moving forward at constant speed through foot flat to the metatarsal heads at heel off, then
on to the toe region at toe off. The load shares of the sole's inner walls follow from the
lever rule of a rigid plate on equal springs (:func:`wall_load_shares`).

Units SI (s, m, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slipsole_common.schema import ParameterError, param

Range = tuple[float, float]


@dataclass
class FootGeometry:
    """Where the rocker pivots, the centre of pressure and the IMU sit on the sole.

    Foot frame: x forward from the heel end of the sole, z up from the sole bottom (m).
    Defaults for the 25 cm sole (``geometry.sole_length``).
    """

    rolling: bool = param(
        True,
        desc="the foot rolls over its rockers: the IMU's lever-arm motion about the contact, "
        "the heel-strike impact and the load following the centre of pressure reach the "
        "sensors; false: the IMU only pitches, on the contact point (the model before issue 9)",
    )
    heel_pivot_x: Range = param(
        (0.015, 0.030),
        unit="m",
        lo=0.0,
        hi=0.5,
        desc="the heel's contact point in the heel rocker (rounded heel: ~6-12 % of "
        "the foot length; Perry 1992)",
    )
    forefoot_pivot_x: Range = param(
        (0.170, 0.190),
        unit="m",
        lo=0.0,
        hi=0.5,
        lo_open=True,
        desc="the metatarsal heads, pivot of the forefoot rocker (~70-75 % of the foot "
        "length; Perry 1992)",
    )
    toe_off_cop_x: Range = param(
        (0.200, 0.225),
        unit="m",
        lo=0.0,
        hi=0.5,
        lo_open=True,
        desc="centre of pressure at toe off (hallux region, ~80-90 % of the foot length; "
        "Chiu et al. 2013)",
    )
    imu_x: float = param(
        0.10,
        unit="m",
        lo=0.0,
        hi=0.5,
        desc="the IMU's position along the sole (midfoot, 40 % of 25 cm)",
    )
    imu_z: float = param(
        0.045,
        unit="m",
        lo=0.0,
        hi=0.3,
        desc="the IMU's height above the sole bottom (on the 40 mm bladders)",
    )
    impact_duration: Range = param(
        (0.010, 0.020),
        unit="s",
        lo=0.0,
        hi=0.1,
        lo_open=True,
        desc="the heel-strike arrest of the foot's velocity relative to the contact "
        "(half-sine; Whittle 1999: transient within ~10-30 ms)",
    )

    def cross_check(self, path: str):
        if self.heel_pivot_x[1] >= self.forefoot_pivot_x[0]:
            raise ParameterError(
                f"{path}.forefoot_pivot_x", "must lie ahead of every heel_pivot_x draw"
            )
        if self.forefoot_pivot_x[1] > self.toe_off_cop_x[0]:
            raise ParameterError(
                f"{path}.toe_off_cop_x", "must not lie behind any forefoot_pivot_x draw"
            )


def pitch_derivatives(s: np.ndarray, draw: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta(s), dtheta/ds, d2theta/ds2 of the gait's foot pitch (rad, + toes up; FootPitch).

    Heel rocker (s < s_ff): theta0 (1 + cos(pi s / s_ff)) / 2; foot flat: 0; forefoot rocker
    (s > s_ho): theta_to ((s - s_ho) / (1 - s_ho))^2.
    """
    s = np.asarray(s, dtype=float)
    th0, sff = draw["pitch_heel_strike"], draw["foot_flat_time"]
    sho, thto = draw["heel_off_time"], draw["pitch_toe_off"]
    th = np.zeros_like(s)
    d1 = np.zeros_like(s)
    d2 = np.zeros_like(s)
    a = s < sff
    w = math.pi / sff
    th[a] = th0 * 0.5 * (1.0 + np.cos(w * s[a]))
    d1[a] = -th0 * 0.5 * w * np.sin(w * s[a])
    d2[a] = -th0 * 0.5 * w * w * np.cos(w * s[a])
    b = s > sho
    u = (s[b] - sho) / (1.0 - sho)
    th[b] = thto * u * u
    d1[b] = 2.0 * thto * u / (1.0 - sho)
    d2[b] = 2.0 * thto / (1.0 - sho) ** 2
    return th, d1, d2


def rocker_pivot(s: np.ndarray, draw: dict) -> np.ndarray:
    """x of the rocker's pivot in the foot frame (m): the heel up to foot flat, then the
    metatarsal heads (during foot flat theta = 0 and both give the same IMU position)."""
    s = np.asarray(s, dtype=float)
    return np.where(s < draw["foot_flat_time"], draw["heel_pivot_x"], draw["forefoot_pivot_x"])


def imu_kinematics(t: np.ndarray, draw: dict, imu_x: float, imu_z: float, v0=(0.0, 0.0)) -> dict:
    """The IMU's motion relative to the contact point (floor frame, x forward, y up).

    ``t``: times from heel strike (s); ``draw``: a drawn step (gait.draw_step, with the foot
    keys); ``v0``: the IMU's velocity relative to the contact at heel strike (m/s), arrested by
    the half-sine impact of ``draw['impact_duration']``. Returns theta, omega, alpha (rad,
    rad/s, rad/s^2, + toes up), r, v, a ((n, 2): m, m/s, m/s^2) and pivot_x (m).
    """
    t = np.asarray(t, dtype=float)
    T = draw["stance_time"]
    th, d1, d2 = pitch_derivatives(t / T, draw)
    om, al = d1 / T, d2 / (T * T)
    px = rocker_pivot(t / T, draw)
    lx, lz = imu_x - px, imu_z
    c, s = np.cos(th), np.sin(th)
    rx, ry = c * lx - s * lz, s * lx + c * lz
    vx, vy = -om * ry, om * rx
    ax = -al * ry - om * om * rx
    ay = al * rx - om * om * ry
    # heel-strike impact: the relative velocity v0 decays to 0 over Ti as a half-sine pulse
    Ti = draw["impact_duration"]
    w = math.pi / Ti
    inside = t < Ti
    ramp = np.where(inside, 0.5 * (1.0 - np.cos(w * np.minimum(t, Ti))), 1.0)  # 0 -> 1
    pulse = np.where(inside, 0.5 * w * np.sin(w * np.minimum(t, Ti)), 0.0)  # d ramp / dt
    # position: integral of v0 (1 - ramp) from t to Ti (ends at the rigid geometry)
    tc = np.minimum(t, Ti)
    rest = np.where(inside, (Ti - tc) * 0.5 - np.sin(w * tc) / (2.0 * w), 0.0)
    out_r = np.column_stack([rx, ry])
    out_v = np.column_stack([vx, vy])
    out_a = np.column_stack([ax, ay])
    for k in (0, 1):
        out_r[:, k] -= v0[k] * rest
        out_v[:, k] += v0[k] * (1.0 - ramp)
        out_a[:, k] -= v0[k] * pulse
    return {
        "theta": th,
        "omega": om,
        "alpha": al,
        "r": out_r,
        "v": out_v,
        "a": out_a,
        "pivot_x": px,
    }


def cop_position(s: np.ndarray, draw: dict) -> np.ndarray:
    """Centre of pressure along the sole (m, foot frame) at stance fractions ``s``.

    At the heel pivot until foot flat, linear to the metatarsal heads at heel off, linear on
    to ``toe_off_cop_x`` at toe off (approximate shape after Perry 1992, Chiu et al. 2013).
    """
    s = np.asarray(s, dtype=float)
    sff, sho = draw["foot_flat_time"], draw["heel_off_time"]
    return np.interp(
        s,
        [0.0, sff, sho, 1.0],
        [
            draw["heel_pivot_x"],
            draw["heel_pivot_x"],
            draw["forefoot_pivot_x"],
            draw["toe_off_cop_x"],
        ],
    )


def wall_positions(sole_length: float, n_walls: int) -> np.ndarray:
    """x of the inner walls (m): n walls separating n + 1 equal bladders in a row."""
    return sole_length * np.arange(1, n_walls + 1) / (n_walls + 1)


def wall_load_shares(x_cop: np.ndarray, x_walls: np.ndarray) -> np.ndarray:
    """Load share of each wall (n_times, n_walls), each row summing to 1.

    A rigid plate on equal springs at x_i carrying a load at x_c: F_i / F = (1 + (x_c - m)
    (x_i - m) / var) / n (m, var: the walls' mean and variance), which has sum F and moment
    F x_c. Where that goes negative (the CoP beyond the end walls) the plate lifts off those
    walls: the share is clipped at 0 and the rest renormalised.
    """
    x_cop = np.atleast_1d(np.asarray(x_cop, dtype=float))
    xw = np.asarray(x_walls, dtype=float)
    n = xw.shape[0]
    if n == 0:
        return np.zeros((x_cop.shape[0], 0))
    if n == 1:
        return np.ones((x_cop.shape[0], 1))
    m = xw.mean()
    var = float(np.mean((xw - m) ** 2))
    w = 1.0 + np.outer(x_cop - m, xw - m) / var
    w = np.maximum(w, 0.0)
    return w / w.sum(axis=1, keepdims=True)
