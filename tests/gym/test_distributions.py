"""The randomisation spec of rovlab.sim.distributions (no gymnasium needed)."""

import math

import numpy as np
import pytest

from rovlab.errors import InputError
from rovlab.sim.distributions import Distribution, distribution, parse_randomization, scenario_fields


def test_the_three_spellings_read_alike():
    a = distribution(("uniform", 0.8, 1.2), name="k", scale="factor")
    b = distribution({"uniform": [0.8, 1.2]}, name="k", scale="factor")
    assert a == b == Distribution("uniform", 0.8, 1.2, "factor")
    assert distribution(3.0, name="k") == Distribution("fixed", 3.0)
    c = distribution(("normal", 1.0, 0.1, {"bounds": (0.7, 1.3), "scale": "value"}), name="k", scale="factor")
    assert c.bounds == (0.7, 1.3) and c.scale == "value"
    assert distribution({"loguniform": [0.5, 2.0]}, name="k").kind == "log-uniform"


@pytest.mark.parametrize("d", [
    Distribution("uniform", 0.8, 1.2), Distribution("log-uniform", 0.5, 2.0),
    Distribution("normal", 1.0, 0.5, bounds=(0.7, 1.3)), Distribution("normal", 1.0, 0.0),
])
def test_draws_stay_within_their_range(d):
    x = d.sample(np.random.default_rng(0), 20000)
    assert x.min() >= d.low and x.max() <= d.high
    if d.kind == "normal" and d.b > 0:
        # truncated, not clipped: no pile of draws at a bound
        assert np.mean(x == 0.7) < 1e-3 and np.mean(x == 1.3) < 1e-3
        assert 0.9 < x.mean() < 1.1
    if d.kind == "log-uniform":
        # uniform in the logarithm: as many draws below 1 as above
        assert abs(np.mean(x < 1.0) - 0.5) < 0.02


@pytest.mark.parametrize("spec, match", [
    (("gauss", 1, 2), "unknown distribution 'gauss'"),
    (("uniform", 2, 1), "low > high"),
    (("log-uniform", 0, 1), "low > 0"),
    (("normal", 1, -1), "standard deviation"),
    (("uniform", 0.5, 1.5, {"bounds": (0.8, 1.2)}), "outside bounds"),
    (("uniform", 0.5, 1.5, {"bound": (0, 2)}), "unknown option"),
    (("uniform", 0.5, 1.5, {"scale": "percent"}), "scale = 'percent'"),
    ({"uniform": [1]}, "two numbers"),
    ("wide", "needs a number"),
    (math.inf, "finite"),
])
def test_bad_distributions_are_named(spec, match):
    with pytest.raises(InputError, match=match) as e:
        parse_randomization({"rigid_body.mass": spec})
    assert "rigid_body.mass" in str(e.value)


def test_mass_moves_weight_and_buoyancy(rov):
    rz = parse_randomization({"rigid_body.mass": ("uniform", 0.8, 1.2)})
    v, ch = rz.draw_vehicle(rov, np.random.default_rng(3))
    k = v.spec.rigid_body.mass / rov.spec.rigid_body.mass
    assert 0.8 <= k <= 1.2 and k != 1.0
    assert set(ch) == {"rigid_body.mass", "rigid_body.weight", "rigid_body.buoyancy"}
    assert v.spec.rigid_body.weight == pytest.approx(k * rov.spec.rigid_body.weight)
    assert v.spec.rigid_body.buoyancy == pytest.approx(k * rov.spec.rigid_body.buoyancy)
    assert v.reading_of == rov.sha256


def test_list_fields_take_one_factor_or_one_per_entry(rov):
    rng = np.random.default_rng(1)
    one = parse_randomization({"damping.linear": ("uniform", 0.5, 2.0)}).vehicle_changes(rov, rng)["damping.linear"]
    ratio = np.asarray(one) / np.asarray(rov.spec.damping.linear)
    assert np.allclose(ratio, ratio[0])
    each = parse_randomization({"damping.linear": ("uniform", 0.5, 2.0, {"per_entry": True})}).vehicle_changes(
        rov, rng)["damping.linear"]
    ratio = np.asarray(each) / np.asarray(rov.spec.damping.linear)
    assert np.ptp(ratio) > 0.01 and ratio.min() >= 0.5 and ratio.max() <= 2.0
    named = parse_randomization({"vehicle.thrusters.T2.max_thrust": ("uniform", 50, 60, {"scale": "value"})})
    v, _ = named.draw_vehicle(rov, rng)
    assert 50 <= v.allocation.f_max[1] <= 60 and v.allocation.f_max[0] == rov.allocation.f_max[0]


def test_a_seed_gives_the_same_draws_whatever_the_key_order(rov):
    a = parse_randomization({"damping.linear": ("uniform", 0.5, 2), "added_mass.diagonal": ("uniform", 0.8, 1.2)})
    b = parse_randomization({"added_mass.diagonal": ("uniform", 0.8, 1.2), "damping.linear": ("uniform", 0.5, 2)})
    assert a.vehicle_changes(rov, np.random.default_rng(5)) == b.vehicle_changes(rov, np.random.default_rng(5))


def test_fields_the_vehicle_file_lacks_are_refused_by_name(rov):
    with pytest.raises(InputError, match=r"randomize\['rigid_body.mas'\].*names no field"):
        parse_randomization({"rigid_body.mas": ("uniform", 0.8, 1.2)}).check(rov)
    with pytest.raises(InputError, match="not a number"):
        parse_randomization({"name": 1.0}).check(rov)
    with pytest.raises(InputError, match="unknown scenario field"):
        parse_randomization({"scenario.current": 0.1})
    with pytest.raises(InputError, match="not both"):
        parse_randomization({"scenario.current_speed": 0.1, "scenario.current_fraction": 0.5})


def test_an_invalid_drawn_vehicle_names_the_draw(rov):
    rz = parse_randomization({"rigid_body.mass": ("uniform", -2.0, -1.0)})
    with pytest.raises(InputError, match="rigid_body.mass = -"):
        rz.draw_vehicle(rov, np.random.default_rng(0))


def test_scenario_fields():
    f = scenario_fields({"current_fraction": 0.5, "current_direction": math.pi / 2, "boat_drift": 10.0,
                         "boat_drift_direction": 0.0, "drift_time": 20.0}, current_limit=lambda d, a: 0.4)
    assert f["current"] == (0.2, 0.0, math.pi / 2)
    assert f["boat_drift"] == pytest.approx((10.0, 0.0)) and f["drift_time"] == 20.0
    assert scenario_fields({}) == {}
    with pytest.raises(InputError, match="negative speed"):
        scenario_fields({"current_speed": -0.1})


def test_none_removes_a_key_and_to_dict_round_trips():
    rz = parse_randomization({"rigid_body.mass": ("normal", 1.0, 0.1, {"bounds": [0.8, 1.2]}),
                              "scenario.current_speed": None, "scenario.drift_time": 5.0})
    assert "current_speed" not in rz.scenario
    again = parse_randomization(rz.to_dict())
    assert again.vehicle == rz.vehicle and again.scenario["drift_time"].a == 5.0
