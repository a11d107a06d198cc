"""The sampled-data simulator: both paths agree, PD station keeping settles, errors are clear."""

import numpy as np
import pytest

from rovlab.control.pd import PDController
from _rrc import rrc_design


def _pd(rov):
    """Paper 001's PD on the RRC ROV II with the study's gains (no reference model: compiled)."""
    return rrc_design(rov, "pd").controller
from rovlab.errors import InputError, SimulationDiverged
from rovlab.sim.scenario import Scenario, station_keeping_step
from rovlab.sim.simulate import simulate


class _PythonOnly:
    """Wraps a controller so that the simulator must call it from Python."""

    def __init__(self, inner):
        self.inner, self.output_kind, self.name = inner, inner.output_kind, inner.name

    def reset(self):
        self.inner.reset()

    def step(self, t, y, ref):
        return self.inner.step(t, y, ref)


def test_compiled_and_python_paths_agree(rov):
    c = _pd(rov)
    sc = station_keeping_step(duration=10.0, controller_dt=0.05, noise_std=(0.01,) * 12, seed=3)
    a = simulate(rov, c, sc)
    b = simulate(rov, _PythonOnly(c), sc)
    assert a.provenance["compiled_loop"] == 1 and b.provenance["compiled_loop"] == 0
    assert np.allclose(a.groups["state"].values, b.groups["state"].values, atol=1e-9)


def test_pd_station_keeping_settles_on_the_nonlinear_model(rov):
    r = simulate(rov, _pd(rov), station_keeping_step(duration=60.0))
    X = r.groups["state"].values
    ref = np.array([1.0, 1.0, 0.5, 0.0, 0.0, 0.5])
    assert np.abs(X[-1, 6:12] - ref).max() < 0.02
    assert np.abs(X[-1, 0:6]).max() < 1e-3
    assert np.abs(r.groups["thrust"].values).max() <= 70.0 + 1e-9


def test_same_seed_same_noise_other_seed_differs(rov):
    c = _pd(rov)
    base = dict(duration=2.0, noise_std=(0.02,) * 12)
    a = simulate(rov, c, station_keeping_step(seed=1, **base)).groups["state"].values
    b = simulate(rov, c, station_keeping_step(seed=1, **base)).groups["state"].values
    d = simulate(rov, c, station_keeping_step(seed=2, **base)).groups["state"].values
    assert np.array_equal(a, b) and not np.array_equal(a, d)


def test_divergence_names_time_and_signal():
    from rovlab.model.vehicle import Vehicle
    from rovlab.vehicles.spec import parse_vehicle, shipped_vehicle_path

    # strong thrusters (a thrust-to-weight ratio of 18, the most a vehicle file allows is 100) and
    # a destabilising (negative-damping) PD: the run must blow up
    text = shipped_vehicle_path().read_text().replace("max_thrust = 70.0", "max_thrust = 5e3")
    spec, sha = parse_vehicle(text)
    v = Vehicle.from_spec(spec, sha, "test", thruster_model="static")
    wild = PDController(Kp=np.zeros(6), Kd=np.full(6, -5e3))
    sc = Scenario(duration=20.0, x0=(0.01, 0, 0, 0, 0, 0))
    with pytest.raises(SimulationDiverged, match=r"diverged at t = [0-9.]+ s: \w+ = ") as info:
        simulate(v, wild, sc)
    err = info.value
    assert 0 < err.t < 20.0
    # the value reported is the offending one: beyond its bound (or not finite)
    from rovlab.sim.simulate import BOUNDS

    i = v.state_names.index(err.signal)
    assert not np.isfinite(err.value) or abs(err.value) > BOUNDS[i]


def test_scenario_validation_names_the_field():
    with pytest.raises(InputError, match="controller_dt"):
        Scenario(dt=0.01, controller_dt=0.015)
    with pytest.raises(InputError, match="duration"):
        Scenario(duration=-1)
    with pytest.raises(InputError, match="noise_std"):
        Scenario(noise_std=(0.1,) * 5)


def test_tether_needs_a_fit(rov):
    with pytest.raises(InputError, match="tether"):
        simulate(rov, _pd(rov), Scenario(duration=1.0, tether=True))


def test_result_has_named_signals_and_provenance(rov):
    r = simulate(rov, _pd(rov), station_keeping_step(duration=1.0))
    assert r.groups["state"].labels[:12] == ("u", "v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi")
    assert r.groups["tau_c"].labels[0] == "tau_c1"
    assert r.provenance["vehicle_sha256"] == rov.sha256 and len(rov.sha256) == 64
    assert r.time[-1] == pytest.approx(1.0)


def test_tether_fit_and_solver_give_the_same_wrench(rov):
    from rovlab.model.tether import solve_tether
    from rovlab.sim.tether import cable_of, with_tether

    v = with_tether(rov)
    c = _pd(rov)
    base = dict(duration=3.0, controller_dt=0.1, tether=True, boat_drift=(12.0, 0.0), drift_time=0.0)
    a = simulate(v, c, Scenario(tether_model="fit", **base))
    b = simulate(rov, c, Scenario(tether_model="solver", **base))
    assert a.provenance["tether"] == "fit" and b.provenance["tether"] == "solver"
    Wa, Wb = a.groups["tether"].values, b.groups["tether"].values
    # at t = 0 the vehicle is level at the origin: the wrench is the NED force on the ROV
    f0 = solve_tether([12.0, 0, 0], [0, 0, v.spec.tether.rov_depth], cable_of(v)).force_on_rov
    assert np.allclose(Wb[0, :3], f0, rtol=1e-9)
    assert np.allclose(Wa[0, :3], f0, atol=2 * v.tether_fit.max_error + 1e-9)
    # along the run they differ by what the fit leaves out: the ROV's own depth change (the fit
    # is a function of horizontal drift only), here a few tenths of a newton on 100 N
    assert np.abs(Wa[::10] - Wb[::10]).max() < 0.3
    assert abs(Wa[0, 2] - 100.0) < 0.1  # a 300 m, 1 N/m cable at 100 m: about 100 N down on the ROV


def test_duration_must_be_a_whole_number_of_samples():
    with pytest.raises(InputError, match="whole"):
        Scenario(duration=1.0049, controller_dt=0.01)
    with pytest.raises(InputError, match="seed"):
        Scenario(seed=-1)


def test_wrong_controller_output_is_named(rov):
    class Bad:
        name, output_kind = "bad", "tau_c"

        def reset(self):
            pass

        def step(self, t, y, ref):
            return np.zeros(4)

    with pytest.raises(InputError, match="returned 4 values"):
        simulate(rov, Bad(), Scenario(duration=0.1))


def test_provenance_records_the_scenario(rov):
    import json

    sc = station_keeping_step(duration=1.0, current=(0.3, 0.1, 0.2), noise_std=(0.01,) * 12, seed=7)
    r = simulate(rov, _pd(rov), sc)
    back = json.loads(r.provenance["scenario_json"])
    assert back["current"] == [0.3, 0.1, 0.2] and back["seed"] == 7 and back["noise_std"] == [0.01] * 12
