"""The readings of Table 2's unstated values (paper 001 sec 8, `table2_readings`): the statics
each rests on, checked against the tether solver and the vehicle model."""

import numpy as np
import pytest

from rovlab.sim.holding import holding_demand
from rovlab.sim.scenario import Scenario
from rovlab.sim.tether import with_tether
from rovlab.studies.paper001 import table2_reading, table2_readings, vertical_thrust_capacity


def test_slack_cable_pull_is_the_arm_below_the_rov(rov):
    # the catenary solver's ROV-end pull at zero drift: the weight of the arm below the ROV,
    # w (L - h) / 2, falling with depth (paper 001 sec 3.4's cable, 300 m and 1 N/m)
    t = rov.spec.tether
    for h in (100.0, 200.0):
        fz = with_tether(rov.with_fields({"tether.rov_depth": h})).tether_fit.force(0.0, 0.0)[2]
        assert fz == pytest.approx(t.weight_per_length * (t.length - h) / 2, rel=1e-3)
        assert fz < t.weight_per_length * t.length


def test_readings_and_their_feasibility(rov):
    r = table2_readings(rov)
    lift = vertical_thrust_capacity(rov)
    assert lift == pytest.approx(2 * 0.97 * 70 * np.cos(np.radians(45)), rel=1e-9)
    assert not r["literal"]["feasible"] and r["literal"]["pull_z"] > lift
    assert r["feasible"]["feasible"] and r["deeper"]["feasible"] and r["deeper"]["share"] <= 0.5
    # the cable's printed weight is its weight in air; in sea water it floats
    air = r["cable_in_air"]
    assert not air["simulated"] and air["pull_z"] < 0
    # trimmed for the tether: at zero drift the vehicle holds its depth with no thrust at all
    trimmed = with_tether(rov.with_fields(r["feasible"]["changes"]))
    sc = Scenario(duration=1.0, eta_ref=(0, 0, 1.5, 0, 0, 0), tether=True, boat_drift=(0.0, 0.0))
    assert np.allclose(holding_demand(trimmed, sc).force, 0.0, atol=1e-3)


def test_feasible_reading_holds_station_and_literal_saturates(rov):
    lit = table2_reading(rov, "literal", duration=20.0)
    feas = table2_reading(rov, "feasible", duration=20.0)
    assert max(lit["saturated_fraction"].values()) > 0.5
    assert max(feas["saturated_fraction"].values()) <= 0.2
    for err in feas["final_pose_error"].values():
        assert abs(err["z"]) < 0.01
    with pytest.raises(Exception, match="statics only"):
        table2_reading(rov, "cable_in_air")


def test_a_vehicle_without_tether_has_one_reading():
    from rovlab.model.vehicle import Vehicle

    r = table2_readings(Vehicle.from_file("bluerov2_heavy"))
    assert list(r) == ["literal"] and r["literal"]["feasible"] and r["literal"]["share"] == 0.0
