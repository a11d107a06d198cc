"""The holding demand (`rovlab.sim.holding`): the steady force that holds a set point against
the current and the net buoyancy, and the problems a vehicle cannot serve, named in words."""

import numpy as np
import pytest

from rovlab.model.vehicle import Vehicle
from rovlab.presets import design_controller
from rovlab.sim.holding import holding_demand
from rovlab.sim.scenario import Scenario
from rovlab.sim.simulate import simulate
from vehicle_family import family_vehicle


@pytest.fixture(scope="module")
def heavy():
    return Vehicle.from_file("bluerov2_heavy")


def _at_rest(current=(0.0, 0.0, 0.0), psi=0.0):
    return Scenario(duration=120.0, eta_ref=(0.0, 0.0, 0.0, 0.0, 0.0, psi), current=current, name="hold")


def test_net_buoyancy_is_held_in_heave(heavy, rov):
    h = holding_demand(heavy, _at_rest())
    p = heavy.params
    # heavier than buoyant: the thrusters push up (-Z, z down) by W - B
    assert h.force[2] == pytest.approx(-(p.W - p.B), rel=1e-9)
    assert np.allclose(np.delete(h.force, 2), 0.0, atol=1e-9) and h.problems == ()
    assert np.allclose(holding_demand(rov, _at_rest()).force, 0.0, atol=1e-9)   # W = B


@pytest.mark.parametrize("speed", [0.2, 0.6])
def test_a_head_current_costs_its_drag(heavy, speed):
    p = heavy.params
    h = holding_demand(heavy, _at_rest(current=(speed, 0.0, 0.0)))
    # the current pushes the vehicle downstream (+x); the thrusters hold it with -D(u_r) u_r
    assert h.force[0] == pytest.approx(-(p.Dl[0] * speed + p.Dq[0] * speed ** 2), rel=1e-9)
    assert h.problems == ()


def test_a_current_beyond_the_thrust_is_named(heavy):
    h = holding_demand(heavy, _at_rest(current=(1.2, 0.0, 0.0)))
    assert len(h.problems) == 1 and "in x (surge)" in h.problems[0] and "deliver" in h.problems[0]
    assert h.force[0] < h.lo[heavy.channels.position("x")]


def test_an_uncontrolled_translation_drifts():
    v = family_vehicle("mini3")          # no sway thrust
    h = holding_demand(v, _at_rest(current=(0.1, 0.0, np.pi / 2)))
    assert any("does not control y (sway)" in s and "drifts" in s for s in h.problems)


def test_the_static_tilt_estimate_matches_the_closed_loop(rov):
    """The RRC ROV II in a sway current: its inclined thrusters roll it as they hold it, and its
    roll is left to the metacentric stiffness.  The estimate against the nonlinear closed loop."""
    sc = _at_rest(current=(0.05, 0.0, np.pi / 2))
    h = holding_demand(rov, sc)
    assert h.problems == () and abs(h.tilt["phi"]) > 0.1
    r = simulate(rov, design_controller(rov, "pid").controller, sc)
    phi = r.groups["state"].values[-1, 9]
    assert phi == pytest.approx(h.tilt["phi"], rel=0.1)
    # faster, the tilt passes 20 deg and is named
    h2 = holding_demand(rov, _at_rest(current=(0.07, 0.0, np.pi / 2)))
    assert any("tilts the uncontrolled roll" in s for s in h2.problems)


# ------------------------------------------------------------------------------ station keeping
def test_station_keeping_limit_is_where_the_joint_thrust_runs_out(rov):
    from rovlab.sim.holding import joint_utilisation, station_keeping_limit

    a = b = np.radians(45.0)
    lim = station_keeping_limit(rov, a, b, tol=1e-4)
    assert 0.0 < lim.speed < 10.0 and lim.cause
    below = holding_demand(rov, _at_rest((lim.speed * 0.99, a, b)), margin=1.0)
    above = holding_demand(rov, _at_rest((lim.speed * 1.01 + 2e-4, a, b)), margin=1.0)
    # the bisection's edge is the demand's: inside every capacity just below, beyond just above
    assert joint_utilisation(rov, below.force) <= 1.0 < joint_utilisation(rov, above.force) \
        or any(abs(t) > np.radians(20) for t in above.tilt.values())
    # the RRC ROV II's drag is linear and its Munk moment quadratic in the speed: the demand at
    # half the limit speed is about half the one at the limit in the translations
    half = holding_demand(rov, _at_rest((lim.speed / 2, a, b)), margin=1.0).force[:3]
    assert np.allclose(2 * half, below.force[:3] / 0.99, rtol=0.02)


def test_station_keeping_limit_grows_with_thrust_and_with_the_best_heading(rov):
    from rovlab.sim.holding import best_heading_limit, station_keeping_limit

    a = b = np.radians(45.0)
    base = station_keeping_limit(rov, a, b)
    double = {f"thrusters.{i}.max_thrust": 140.0 for i in range(rov.n_thrusters)}
    # twice the thrust alone: the inclined pair's rolling moment tilts the passive roll past 20 deg first
    tilted = station_keeping_limit(rov.with_fields(double), a, b)
    assert base.speed < tilted.speed < 2 * base.speed and "phi" in tilted.cause
    # with a stiffer roll (B far above G) the thrust binds again, and the drag being linear the
    # limit doubles with the thrust
    stiff = rov.with_fields(double | {"rigid_body.r_B": [0.0, 0.0, -0.5]})
    assert station_keeping_limit(stiff, a, b).speed == pytest.approx(2 * base.speed, rel=0.02)
    best = best_heading_limit(rov, a, b, n_headings=24)
    assert best.speed >= base.speed and 0.0 <= best.heading < 2 * np.pi


def test_a_vehicle_that_cannot_hold_station_without_current_has_limit_zero():
    from rovlab.sim.holding import station_keeping_limit

    v = Vehicle.from_file("bluerov2_heavy")
    heavy = v.with_fields({"rigid_body.buoyancy": v.spec.weight * 0.91})   # 9 % heavy: beyond the lift?
    lim = station_keeping_limit(heavy, 0.0, 0.0)
    cap = -float(np.asarray(heavy.allocation.T)[2] @ np.where(np.asarray(heavy.allocation.T)[2] < 0,
                                                                heavy.allocation.f_max, heavy.allocation.f_min))
    if heavy.spec.weight - heavy.spec.rigid_body.buoyancy > cap * heavy.thruster_dc_gain:
        assert lim.speed == 0.0 and "without current" in lim.cause
    else:
        assert lim.speed > 0.0
