"""Plant core against analytic values: stiction, slopes, free fall, impacts, energy."""

import math

import numpy as np
import pytest

from slipsole_sim import evaluation as ev
from slipsole_sim.params import ParameterError, SoleParams
from slipsole_sim.plant import Plant, simulate
from slipsole_sim.scenarios import scenario_from_dict, setup_for

G = 9.80665


def block(duration, **kw):
    p = SoleParams()
    p.ground_friction.mu_k = 0.25
    p.ground_friction.mu_s = 0.30
    slope = kw.pop("slope", 0.0)
    p.environment.slope_deg = slope
    for k, v in kw.pop("friction", {}).items():
        setattr(p.ground_friction, k, v)
    return simulate(setup_for("block", p, duration, **kw))


def test_block_stops_at_analytic_time_and_distance_then_never_drifts():
    r = block(2.5, velocity=1.0)
    t_stop = ev.stop_time(r, 0.0, "vx2", v_stop=1e-12)
    # v0 / (mu_k g) = 1 / (0.25 * 9.80665) = 0.40789 s; the issue quotes 0.4077 (g = 9.81)
    assert t_stop == pytest.approx(0.4077, rel=1e-3)
    assert t_stop == pytest.approx(1.0 / (0.25 * G), rel=1e-3)
    i = int(np.searchsorted(r["t"], t_stop))
    # v0^2 / (2 mu_k g) = 0.20394 m
    assert r["x2"][i] == pytest.approx(0.2039, rel=1e-3)
    after = r["x2"][r["t"] >= t_stop]
    assert r["t"][-1] - t_stop > 2.0
    assert np.max(np.abs(after - after[0])) == 0.0  # exactly zero drift once stuck
    assert np.all(r["vx2"][r["t"] >= t_stop] == 0.0)


def test_stick_test_not_skipped_when_one_step_changes_velocity_more_than_epsilon():
    # dt * mu_k g = 2e-4 * 2.45 = 4.9e-4 m/s per step >> epsilon = 1e-6: the sign-change test
    # must still lock the block instead of letting it chatter about zero velocity
    r = block(1.5, velocity=1.0, friction={"epsilon": 1e-6})
    t_stop = ev.stop_time(r, 0.0, "vx2", v_stop=1e-12)
    assert t_stop == pytest.approx(1.0 / (0.25 * G), rel=1e-3)
    assert np.all(r["vx2"][r["t"] >= t_stop] == 0.0)


def test_block_holds_on_15_degree_slope_below_static_limit():
    # tan 15 deg = 0.268 < mu_s = 0.3: it must stay put (< 1 micrometre in 2 s)
    r = block(2.0, slope=15.0)
    assert ev.drift(r, 0.0) < 1e-6
    assert np.all(r["locked_ground"] == 1.0)


def test_block_slides_on_20_degree_slope_with_analytic_acceleration():
    r = block(1.0, slope=20.0)
    th = math.radians(20.0)
    a = G * (math.sin(th) - 0.25 * math.cos(th))  # 9.80665 (0.34202 - 0.25*0.93969) = 1.0500
    assert a == pytest.approx(1.0500, rel=1e-3)
    t = r["t"]
    sel = t > 0.2
    slope, _ = ev.linear_fit_slope(t[sel], r["vx2"][sel])
    assert -slope == pytest.approx(a, rel=1e-3)  # +x points up the slope: it slides down


def test_free_fall_from_40mm_takes_90_ms():
    r = block(0.2, height=0.040)
    t_touch = ev.first_time(r["t"], r["y2"] <= 0.0)
    assert t_touch == pytest.approx(math.sqrt(2 * 0.040 / G), rel=0.01)  # 90.32 ms
    assert t_touch == pytest.approx(0.0903, rel=0.01)


def _impact(model, restitution=0.842):
    p = SoleParams()
    p.ground_contact.model = model
    p.ground_contact.restitution = restitution
    p.integrator.record_interval = p.integrator.dt
    r = simulate(setup_for("block", p, 0.2, height=0.040))
    vy = r["vy2"]
    touch = np.argmax(r["y2"] <= 0.0)
    v_in = -vy[touch - 1]
    # first instant after the impact where the block has left the floor again
    after = np.flatnonzero((r["y2"] > 0.0) & (np.arange(len(vy)) > touch))[0]
    return v_in, vy[after], p


def test_flores_impact_rebound_ratio_equals_restitution():
    v_in, v_out, _ = _impact("flores")
    assert v_in == pytest.approx(math.sqrt(2 * G * 0.040), rel=5e-3)  # 0.8857 m/s
    assert v_out / v_in == pytest.approx(0.842, rel=0.03)


def _reference_rebound(chi, K=2.0e7, n=1.5, m=1.0, v0=math.sqrt(2 * G * 0.040)):
    """Independent solution of m x'' = -K x^n (1 + chi x'/v0) - m g with scipy's LSODA."""
    from scipy.integrate import solve_ivp

    def f(t, s):
        d, v = s
        F = max(K * d**n * (1 + chi * v / v0), 0.0) if d > 0 else 0.0
        return [v, -F / m + G]

    hit = lambda t, s: s[0] + 1e-15
    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(
        f, [0, 0.05], [0.0, v0], events=hit, method="LSODA", rtol=1e-10, atol=1e-14, max_step=2e-6
    )
    return -sol.y_events[0][0][1] / v0


def test_gonthier_impact_matches_an_independent_ode_solution():
    # Eq. 2.5's hysteresis factor (1 - cr^2)/cr = 0.346 at cr = 0.842 dissipates more than the
    # nominal restitution (the relation is first order in 1 - cr): the rebound ratio is ~0.81.
    # The plant must reproduce the law itself exactly, whatever its restitution error.
    v_in, v_out, _ = _impact("gonthier")
    chi = (1 - 0.842**2) / 0.842
    assert v_out / v_in == pytest.approx(_reference_rebound(chi), rel=5e-3)
    assert v_out / v_in == pytest.approx(0.842, rel=0.05)


def test_energy_conserved_without_damping_and_friction():
    p = SoleParams()
    p.ground_contact.model = "hertz"
    p.ground_friction.mu_s = 0.0
    p.ground_friction.mu_k = 0.0
    r = simulate(setup_for("block", p, 1.0, height=0.040, velocity=0.3))
    E = ev.mechanical_energy(r, r.setup.params)
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-3
    assert np.sum(r["normal_ground"] > 0) > 10  # it bounced: the contact was exercised


def test_same_input_gives_identical_output():
    s = setup_for("combined_slip", None, 1.2)
    a = simulate(s).data
    b = simulate(setup_for("combined_slip", None, 1.2)).data
    assert a.shape == b.shape and np.array_equal(a, b)


def test_chunked_advance_equals_one_run():
    s = setup_for("standing_actuation", None, 0.6, t_fire=0.1)
    one = simulate(s).data
    pl = Plant(setup_for("standing_actuation", None, 0.6, t_fire=0.1))
    for k in range(1, 601):
        pl.advance(k * 1e-3)
    assert np.array_equal(pl.result().data, one)


def _doc(**over):
    sc = {"type": "combined_slip", "duration": 1.0}
    sc.update(over)
    return {"scenario": sc}


@pytest.mark.parametrize(
    "doc, field",
    [
        (_doc(sole={"masses": {"m1": -70.0}}), "scenario.sole.masses.m1"),
        (_doc(sole={"ground_contact": {"model": "rubbery"}}), "scenario.sole.ground_contact.model"),
        (_doc(valves=[{"t": -0.1, "bladders": [0], "open": True}]), "scenario.valves[0].t"),
        (_doc(type="moonwalk"), "scenario.type"),
        (_doc(duration=0), "scenario.duration"),
        (_doc(combined_slip={"push_force": -5}), "scenario.combined_slip.push_force"),
        (_doc(combined_slip={"bladders": [7]}), "scenario.combined_slip.bladders"),
        (_doc(sole={"masses": {"m3": 1.0}}), "scenario.sole.masses.m3"),
        (
            _doc(sole={"ground_friction": {"mu_k": 0.5, "mu_s": 0.3}}),
            "scenario.sole.ground_friction.mu_k",
        ),
        (_doc(sole={"masses": {"m1": "heavy"}}), "scenario.sole.masses.m1"),
        (_doc(sole={"masses": {"m1": ".inf"}}), "scenario.sole.masses.m1"),
        (_doc(colour="red"), "scenario.colour"),
    ],
)
def test_bad_scenario_refused_naming_the_field(doc, field):
    with pytest.raises(ParameterError) as exc:
        scenario_from_dict(doc)
    assert exc.value.path == field
    assert field in str(exc.value)


def test_impact_cof_rise_raises_friction_only_above_its_reference_load():
    s = setup_for("horizontal_force", None, 0.8)
    base = simulate(s)
    s2 = setup_for("horizontal_force", None, 0.8)
    s2.params.ground_friction.impact_cof_rise = 0.1
    s2.params.ground_friction.impact_cof_ref = 1000.0
    rise = simulate(s2)
    t = base["t"]
    cof_b = np.abs(base["friction_ground"]) / base["normal_ground"]
    cof_r = np.abs(rise["friction_ground"]) / rise["normal_ground"]
    held = (t > 0.2) & (t < 0.45)  # 400 N held load: below the reference
    assert np.allclose(cof_b[held], 0.25, rtol=1e-6) and np.allclose(cof_r[held], 0.25, rtol=1e-6)
    peak = np.argmax(rise["normal_ground"])
    N = rise["normal_ground"][peak]
    expected = 0.25 + 0.1 * (1 - math.exp(-(N - 1000.0) / 500.0))
    assert cof_r[peak] == pytest.approx(expected, rel=1e-3)
    assert np.allclose(cof_b[peak], 0.25, rtol=1e-6)


def test_parameter_vector_constants_match_their_names():
    # engine.P_<NAME> are written out (no globals() injection); same order as PARAM_NAMES
    from slipsole_sim import engine as E
    from slipsole_sim.physics.film import FI

    assert E.N_PARAMS == len(E.PARAM_NAMES) == len(set(E.PARAM_NAMES))
    for i, name in enumerate(E.PARAM_NAMES):
        if name.startswith("fm_") and name != "fm_on":
            # the film block is one slice P[P_FM0:P_FM1] in physics/film.py's order
            assert E.P_FM0 + FI[name[3:]] == i == E.PI[name], name
            continue
        assert getattr(E, f"P_{name.upper()}") == i == E.PI[name], name
    assert E.P_FM1 == E.N_PARAMS
