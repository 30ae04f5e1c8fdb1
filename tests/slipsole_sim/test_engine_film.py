"""The contaminant film inside the engine (issue 13, docs/friction.md): the dry floor is today's
plant bit for bit, a wet floor's steady sliding COF is physics/film.py's, and the film squeezes
out under a load step on Reynolds' time scale."""

import copy

import numpy as np
import pytest

from slipsole_sim import engine as E
from slipsole_sim.floors import film_parameters
from slipsole_sim.physics import film as F
from slipsole_sim.plant import Plant, simulate
from slipsole_sim.scenarios import default_sole, load_scenario, package_share, setup_for

FILM_COLUMNS = ("film_thickness", "film_share", "film_separation")


def _demo_setup(armed):
    sc = load_scenario(package_share("scenarios", "demo_heel_slip.yaml"))
    s = copy.deepcopy(sc.setup)
    gf = s.params.ground_friction
    gf.impact_cof_rise = 0.0  # plain Coulomb: the law the film must reduce to
    s.params.floor.contaminant = "dry"
    if armed:
        s.valve_events = list(s.valve_events) + [(0.07, 0b1111, True)]
    return s


def test_dry_floor_packs_no_film_and_records_zeros():
    s = _demo_setup(armed=False)
    pl = Plant(s)
    assert pl.P[E.P_FM_ON] == 0.0
    assert np.all(pl.P[E.P_FM0 : E.P_FM1] == 0.0)
    r = pl.run()
    for c in FILM_COLUMNS:
        assert np.all(r[c] == 0.0), c
    # on a dry floor the surface and footwear choices change nothing, bit for bit
    s2 = copy.deepcopy(s)
    s2.params.floor.surface = "quarry_tile"
    s2.params.floor.footwear = "worn"
    np.testing.assert_array_equal(simulate(s2).data, r.data)


@pytest.mark.parametrize("armed", [False, True])
def test_film_path_with_a_film_free_vector_is_coulomb_bit_for_bit(armed):
    # the film code path (fm_on = 1) with viscosity 0 and the floor's own COFs reduces exactly
    # to the Coulomb law and the Fig. 3.8 stick test: the same trajectory to the last bit
    s = _demo_setup(armed)
    assert s.params.ground_friction.law == "coulomb"
    ref = simulate(s)
    pl = Plant(s)
    fp = film_parameters("dry", "vinyl", "treaded")
    assert fp[F.F_MU] == 0.0
    fp[F.F_MUS] = s.params.ground_friction.mu_s
    fp[F.F_MUK] = s.params.ground_friction.mu_k
    pl.P[E.P_FM_ON] = 1.0
    pl.P[E.P_FM0 : E.P_FM1] = fp
    r = pl.run()
    n = E.OC["film_thickness"]
    np.testing.assert_array_equal(r.data[:, :n], ref.data[:, :n])
    assert np.ptp(ref["x2"]) > 0.1  # it is the demo's slip, not a standing sole


# docs/friction.md, "Steady COF against published ranges": 400 N, 0.5 m/s
STEADY_TABLE = [
    ("water", "vinyl", "treaded", 0.300),
    ("soapy_water", "vinyl", "treaded", 0.120),
    ("glycerol_90", "glazed_ceramic", "treaded", 0.133),
    ("glycerol_90", "vinyl", "worn", 0.008),
    ("vegetable_oil", "vinyl", "worn", 0.032),
    ("motor_oil", "vinyl", "worn", 0.006),
]


@pytest.mark.parametrize("contaminant,surface,footwear,table_cof", STEADY_TABLE)
def test_wet_floor_steady_sliding_cof_is_the_film_models(contaminant, surface, footwear, table_cof):
    sole = default_sole()
    sole.floor.contaminant = contaminant
    sole.floor.surface = surface
    sole.floor.footwear = footwear
    # the rig of Fig. 4.14 without its spike: 90 lb held on the sole, dragged at 0.5 m/s
    s = setup_for("horizontal_force", sole, 0.3, slide_speed=0.5, spike_start=5.0)
    pl = Plant(s)
    fp = pl.P[E.P_FM0 : E.P_FM1]
    np.testing.assert_array_equal(fp, film_parameters(contaminant, surface, footwear))
    E.film_set(pl.P, pl.D, F.supply_separation(fp))  # start from the full layer
    r = pl.run()
    assert r["film_share"][0] == pytest.approx(1.0)
    N, v = r["normal_ground"][-1], r["vx2"][-1]
    assert N == pytest.approx(400.0, rel=0.01)
    assert v == pytest.approx(0.5, rel=1e-6)
    cof = abs(r["friction_ground"][-1]) / N
    assert cof == pytest.approx(F.mixed_friction_coefficient(N, v, fp), rel=1e-6)
    assert cof == pytest.approx(table_cof, abs=1e-3)
    # friction opposes the sliding
    assert r["friction_ground"][-1] * v < 0.0


def _squeeze_run(mass, duration=0.02):
    """A block of ``mass`` set on a full layer of 90 % glycerol: the load steps from 0 to m g
    at t = 0. Treaded heel (flat pads: no lift), smooth-film flow (no flow factor), drainage
    cells of the 5 mm tread blocks themselves, so the squeeze is slow enough to resolve."""
    sole = default_sole()
    sole.floor.contaminant = "glycerol_90"
    sole.floor.footwear = "treaded"
    sole.floor.flow_factor = False
    sole.integrator.record_interval = sole.integrator.dt
    pl = Plant(setup_for("block", sole, duration, mass=mass))
    pl.P[E.P_FM0 + F.F_DRAIN] = 5e-3
    fp = pl.P[E.P_FM0 : E.P_FM1]
    E.film_set(pl.P, pl.D, F.supply_separation(fp))
    return pl.run(), fp.copy()


def _crossing(t, y, level):
    i = int(np.flatnonzero(y <= level)[0])
    return t[i - 1] + (y[i - 1] - level) / (y[i - 1] - y[i]) * (t[i] - t[i - 1])


def test_film_squeezes_out_on_the_rectangle_squeeze_time():
    # Hand computation (F4, a square cell a = b = l: f = 0.4217; 80 cells-worth of land
    # A = 80 x 25 mm^2 = 2000 mm^2 drain as A / l^2 cells of side l = 5 mm, each carrying
    # N l^2 / A): C0 = f mu A l^2 = 0.4217 x 0.219 x 2e-3 x 2.5e-5 = 4.617e-9 N s m;
    # full film (asperities carry nothing at h >= 10 sigma): dh/dt = -N h^3 / C0, so
    # t(h0 -> h1) = C0 / (2 N) (1/h1^2 - 1/h0^2); N = 40 kg x 9.80665 = 392.3 N,
    # h0 = 0.5 mm, h1 = 25 um: t = 4.617e-9 / 784.5 x (1.6e9 - 4e6) = 9.39 ms.
    r, fp = _squeeze_run(40.0)
    t, h, N = r["t"], r["film_thickness"], r["normal_ground"]
    assert np.ptp(N) < 1e-6 * N[0]  # the block stands still: a clean load step at t = 0
    assert h[0] == pytest.approx(5e-4)
    assert np.all(np.diff(h) <= 0.0)  # the film only thins
    assert F.squeeze_coefficient(fp) == pytest.approx(4.617e-9, rel=1e-3)
    t25 = _crossing(t, h, 25e-6)
    assert t25 == pytest.approx(9.39e-3, rel=0.05)
    for h1 in (50e-6, 25e-6):
        hand = F.squeeze_coefficient(fp) / (2.0 * N[0]) * (1.0 / h1**2 - 1.0 / 5e-4**2)
        assert _crossing(t, h, h1) == pytest.approx(hand, rel=0.05), h1
    # twice the load squeezes it out in half the time (t ~ 1/N)
    r2, _ = _squeeze_run(80.0)
    t25_2 = _crossing(r2["t"], r2["film_thickness"], 25e-6)
    assert t25 / t25_2 == pytest.approx(2.0, rel=0.05)


def test_film_squeeze_out_matches_film_py_under_a_standing_load():
    # the calibrated outsole (l = 0.155 mm): the engine's squeeze-out time of 90 % glycerol
    # under the treaded heel equals physics/film.py's squeeze_out_time (docs/friction.md
    # table: 61.5 ms at 400 N)
    sole = default_sole()
    sole.floor.contaminant = "glycerol_90"
    sole.floor.surface = "glazed_ceramic"
    sole.integrator.record_interval = sole.integrator.dt
    pl = Plant(setup_for("block", sole, 0.1, mass=40.0))
    fp = pl.P[E.P_FM0 : E.P_FM1]
    E.film_set(pl.P, pl.D, F.supply_separation(fp))
    r = pl.run()
    N = r["normal_ground"][0]
    t10 = r["t"][int(np.flatnonzero(r["film_share"] < 0.1)[0])]
    ref = F.squeeze_out_time(N, 0.0, fp, 0.1, 0.2, 2e-5)
    assert t10 == pytest.approx(ref, abs=1e-3)
    assert 0.05 < t10 < 0.08
