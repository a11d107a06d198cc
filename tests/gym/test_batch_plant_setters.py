"""BatchPlant.set_vehicles and set_disturbances, the two hooks rovlab.gym needs (no gymnasium)."""

import numpy as np
import pytest

from rovlab.errors import InputError
from rovlab.model.current import current_velocity_ned
from rovlab.sim.batch import BatchPlant
from rovlab.sim.scenario import Scenario

SC = Scenario(duration=0.05, dt=0.025, controller_dt=0.05)


def _run(plant, steps=40, seed=0):
    rng = np.random.default_rng(seed)
    U = rng.uniform(-50, 50, (steps, plant.B, plant.n_commands))
    for u in U:
        X = plant.step(u)
    return X


@pytest.mark.parametrize("command", ["thrust", "tau"])
def test_set_vehicles_equals_a_plant_built_with_them(rov, command):
    heavy = rov.with_fields({"rigid_body.mass": 130.0, "rigid_body.weight": 130 * 9.81,
                             "rigid_body.buoyancy": 130 * 9.81, "thrusters.T3.max_thrust": 50.0})
    built = BatchPlant([rov, heavy, rov], SC, command=command)
    swapped = BatchPlant([rov, rov, rov], SC, command=command)
    swapped.set_vehicles([1], [heavy])
    assert swapped.vehicles[1] is heavy and swapped.f_max[1, 2] == 50.0
    np.testing.assert_array_equal(_run(built), _run(swapped))


def test_set_disturbances_equals_the_scenario_that_has_them(rov, tmp_path):
    from rovlab.sim.tether import with_tether

    vt = with_tether(rov)
    cur = (0.1, 0.0, 0.7)
    want = BatchPlant([vt, vt], Scenario(duration=0.05, dt=0.025, controller_dt=0.05, tether=True, current=cur,
                                         boat_drift=(5.0, -2.0), drift_time=0.0,
                                         external_wrench=(1, 2, 3, 0, 0, 0)))
    got = BatchPlant([vt, vt], Scenario(duration=0.05, dt=0.025, controller_dt=0.05, tether=True))
    got.set_disturbances(None, current=np.tile(current_velocity_ned(*cur), (2, 1)),
                         boat_drift=[[5.0, -2.0]] * 2, external_wrench=[[1, 2, 3, 0, 0, 0]] * 2)
    np.testing.assert_array_equal(_run(want), _run(got))


def test_setters_refuse_bad_input(rov):
    p = BatchPlant([rov, rov], SC)
    with pytest.raises(InputError, match="index"):
        p.set_disturbances([2], current=[[0, 0, 0]])
    with pytest.raises(InputError, match=r"current of shape \(3,\)"):
        p.set_disturbances([1], current=[0, 0, 0])
    with pytest.raises(InputError, match="1 vehicles for 2 indices"):
        p.set_vehicles([0, 1], [rov])
    with pytest.raises(InputError, match="thrusters"):
        p.set_vehicles([0], [rov.with_thruster_model("static")])
