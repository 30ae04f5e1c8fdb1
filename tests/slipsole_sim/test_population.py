"""The population generator (slipsole_sim.population): walkers, floors and truth labels."""

import collections

import numpy as np
import pytest

from slipsole_sim import gait
from slipsole_sim.params import ParameterError
from slipsole_sim.plant import simulate
from slipsole_sim.population import (
    PopulationParams,
    draw_walker,
    generate_population,
    stance_from_speed,
    step_label,
)


def test_stance_from_speed_hand_values():
    assert stance_from_speed(1.3) == (0.65, 0.61)
    st, duty = stance_from_speed(0.9)  # halfway between 0.8 and 1.0 m/s
    assert st == pytest.approx(0.76) and duty == pytest.approx(0.635)
    with pytest.raises(ParameterError, match="speed"):
        stance_from_speed(3.0)


def test_walkers_cover_the_ranges_and_the_band_weights():
    pop = PopulationParams()
    rng = np.random.default_rng(0)
    ws = [draw_walker(pop, rng) for _ in range(2000)]
    bands = collections.Counter(w["floor_band"] for w in ws)
    for name, band in pop.floors.bands().items():
        assert bands[name] / len(ws) == pytest.approx(band.weight, abs=0.035)
        mus = [w["mu_s"] for w in ws if w["floor_band"] == name]
        assert band.mu_s[0] <= min(mus) and max(mus) <= band.mu_s[1]
    assert all(50.0 <= w["body_mass"] <= 110.0 and 0.8 <= w["speed"] <= 1.8 for w in ws)
    assert all(w["mu_k"] < w["mu_s"] for w in ws)
    # the in-between band is there: mu 0.25-0.35
    assert any(0.25 <= w["mu_s"] <= 0.35 for w in ws)


def test_steps_are_the_same_whatever_n_and_carry_their_walker():
    a = list(generate_population(4, seed=2))
    b = list(generate_population(4, seed=2, start=3))
    assert len(b) == 1
    np.testing.assert_array_equal(a[3].forces, b[0].forces)
    for s in a:
        m = s.meta
        assert m["floor"] in ("icy", "low", "between", "dry") and m["kind"] == "population"
        assert s.params.ground_friction.mu_s == pytest.approx(m["mu_s"])
        assert s.params.ground_friction.mu_k == pytest.approx(m["mu_k"])
        assert m["body_mass"] == pytest.approx(s.meta["body_weight"] / 9.80665)
        assert m["stance_time"] == pytest.approx(stance_from_speed(m["speed"])[0], rel=0.041)


def test_step_label():
    base = {"slip": False, "dangerous": False}
    assert step_label(base) == "normal"
    assert step_label(base | {"slip": True}) == "recoverable"
    assert step_label(base | {"slip": True, "dangerous": True}) == "dangerous"


@pytest.mark.parametrize(
    "index, band, label",
    [
        (6, "icy", "dangerous"),  # seed 0: mu_s 0.088, slides 35 cm
        (49, "low", "recoverable"),  # mu_s 0.167: 9 cm at up to 0.33 m/s, then sticks
        (21, "between", "normal"),  # mu_s 0.278: a 2.4 cm micro-slip that recovers
    ],
)
def test_labels_come_from_the_contact_sliding(index, band, label):
    setup = next(generate_population(index + 1, seed=0, start=index))
    assert setup.meta["floor"] == band
    r = simulate(setup)
    tr = gait.annotate_truth(r, setup)
    assert step_label(tr) == label
    slid = float(np.max(r["x2"]) - r["x2"][0])
    if label == "dangerous":
        assert tr["slip_distance"] >= 0.10 or tr["peak_speed"] >= 0.5
    elif label == "recoverable":
        assert 0.03 < tr["slip_distance"] < 0.10 and tr["peak_speed"] < 0.5
        assert tr["slip_end_time"] < setup.duration  # it re-sticks
    else:
        # the in-between floor: the contact point slides, a micro-slip, and sticks again
        assert 0.01 < slid < 0.03
        stuck = r["locked_ground"] > 0.5
        mid = (r["t"] > 0.3) & (r["t"] < 0.9 * setup.duration)  # before the toe-off unloading
        assert stuck[mid].all()
