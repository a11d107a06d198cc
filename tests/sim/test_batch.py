"""The batched simulator against the single one: a vehicle in a batch is the vehicle alone."""

from __future__ import annotations

import numpy as np
import pytest

from rovlab.errors import InputError, SimulationDiverged
from rovlab.model.vehicle import Vehicle
from rovlab.presets import design_controller
from rovlab.sim.batch import clip_allocator, simulate_batch
from rovlab.sim.scenario import Scenario
from rovlab.sim.simulate import simulate
from rovlab.sim.tether import with_tether
from vehicle_family import FAMILY, family_vehicle


def _variant(base, rng, k):
    """A reading of ``base`` with its mass, added mass, damping, thrust limits and thruster time
    constant drawn within +-20 % (weight and buoyancy move with the mass, so the file stays valid)."""
    s = base.spec
    f = 1 + 0.4 * (rng.random() - 0.5)
    rb = s.rigid_body
    changes = {"rigid_body.mass": rb.mass * f,
               **{f"rigid_body.{k}": getattr(rb, k) * f for k in ("weight", "buoyancy") if getattr(rb, k) is not None},
               "damping.linear": [x * (1 + 0.4 * (rng.random() - 0.5)) for x in s.damping.linear],
               }
    if s.thruster_model.type == "first_order":
        changes["thruster_model.time_constant"] = s.thruster_model.time_constant * (1 + 0.4 * (rng.random() - 0.5))
    if s.added_mass.model == "diagonal":
        changes["added_mass.diagonal"] = [x * (1 + 0.4 * (rng.random() - 0.5)) for x in s.added_mass.diagonal]
    for i, t in enumerate(s.thrusters):
        changes[f"thrusters.{i}.max_thrust"] = t.max_thrust * (1 + 0.4 * (rng.random() - 0.5))
    return base.with_fields(changes)


def _scenario(rng, k, tether, duration=6.0, wrench=2.0):
    return Scenario(duration=duration, dt=0.01, controller_dt=0.02,
                    eta_ref=tuple(rng.normal(0.0, 1.0, 6) * [1.0, 1.0, 0.5, 0.0, 0.0, 0.5]),
                    current=(0.15 * rng.random(), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)),
                    tether=tether, boat_drift=(rng.uniform(0, 10), rng.uniform(-3, 3)), drift_time=3.0,
                    external_wrench=tuple(rng.normal(0.0, wrench, 6)),
                    noise_std=(0.002,) * 12 if k % 2 else (0.0,) * 12, seed=k)


def _assert_same(single, batched, tol):
    assert set(single.groups) == set(batched.groups)
    for g in single.groups:
        a, b = single.groups[g].values, batched.groups[g].values
        assert a.shape == b.shape, g
        scale = max(1.0, float(np.abs(a).max()))
        assert np.abs(a - b).max() <= tol * scale, (g, float(np.abs(a - b).max()))
    assert single.provenance["saturated_samples"] == batched.provenance["saturated_samples"]


def test_64_vehicles_each_equal_its_own_run():
    """64 RRC ROV II readings (mass, added mass, damping, thrust limits, time constants), each with
    its own PD design (the vehicle's rule), set point, current, drift, wrench and noise seed, a third
    with the tether fit: each vehicle's record in the batch equals its `simulate` run to 1e-12."""
    rng = np.random.default_rng(13)
    base = Vehicle.from_file()
    vs, cs, scs = [], [], []
    for k in range(64):
        v = _variant(base, rng, k)
        tether = k % 3 == 0
        v = with_tether(v) if tether else v
        vs.append(v)
        cs.append(design_controller(v, "pd").controller)
        scs.append(_scenario(rng, k, tether))
    br = simulate_batch(vs, cs, scs)
    assert br.n_vehicles == 64
    gains = {tuple(c.law_.Kp if hasattr(c, "law_") else c.inner.Kp) for c in cs}
    assert len(gains) > 1, "the designs should differ with the vehicles"
    for k in range(64):
        _assert_same(simulate(vs[k], cs[k], scs[k]), br.result(k), 1e-12)
    assert not br.diverged.any()


@pytest.mark.parametrize("name", sorted(FAMILY))
def test_family_vehicle_batched_equals_single(name):
    """Every vehicle of the test family (4 to 8 thrusters, static or first-order, tether or not):
    three readings in one batch, PD with and without its reference model, record every 7 steps."""
    base = family_vehicle(name)
    rng = np.random.default_rng(len(name))
    tether = FAMILY[name].tether
    vs = [base] + [_variant(base, rng, k) for k in (1, 2)]
    if tether:
        vs = [with_tether(v) for v in vs]
    for ref in (True, False):
        cs = [design_controller(v, "pd", params={"reference_model": ref}).controller for v in vs]
        # a wrench of 0.2 % of the vehicle's weight (2 N on the RRC ROV II)
        scs = [_scenario(rng, k, tether, duration=3.0, wrench=2e-3 * base.spec.weight) for k in range(3)]
        # the family's files ask for the allocation QP, which a batch cannot run: both take the clip
        br = simulate_batch(vs, cs, scs, record_every=7, allocation="clip")
        for k in range(3):
            _assert_same(simulate(vs[k], cs[k], scs[k], record_every=7, allocator=clip_allocator(vs[k])),
                         br.result(k), 1e-12)


def test_dataset_layout_and_padding():
    """A batch smaller than a chunk is padded and the padding dropped; the Dataset is labelled."""
    v = Vehicle.from_file()
    c = design_controller(v, "pd").controller
    sc = Scenario(duration=1.0, eta_ref=(1.0, 0, 0, 0, 0, 0))
    br = simulate_batch([v] * 3, [c] * 3, [sc] * 3, lanes=8)
    ds = br.dataset
    assert ds.sizes["vehicle"] == 3 and ds.sizes["time"] == 101
    assert list(ds["state"].dims) == ["vehicle", "time", "state_signal"]
    assert "x" in list(ds["state_signal"].values)
    # three identical vehicles: three identical records
    np.testing.assert_array_equal(ds["state"].values[0], ds["state"].values[2])


def test_divergence_is_reported_per_vehicle():
    """A vehicle started rolling fast at 80 deg passes the Euler-angle bound: the batch marks it
    (time and signal as the single run's error) and the other vehicle runs on unharmed."""
    v = Vehicle.from_file()
    c = design_controller(v, "pd").controller
    calm = Scenario(duration=2.0, eta_ref=(1.0, 0, 0, 0, 0, 0))
    tipped = Scenario(duration=2.0, eta_ref=(1.0, 0, 0, 0, 0, 0), x0=(0, 0, 0, 3.0, 0, 0, 0, 0, 0, 1.4, 0, 0))
    br = simulate_batch([v, v], [c, c], [calm, tipped])
    with pytest.raises(SimulationDiverged) as err:
        simulate(v, c, tipped)
    assert not br.diverged[0]
    assert br.diverged[1] and br.dataset["diverged_signal"].values[1] == "phi"
    assert br.dataset["diverged_time"].values[1] == pytest.approx(err.value.t, abs=0.011)
    assert np.isnan(br.dataset["state"].values[1, -1]).all()
    _assert_same(simulate(v, c, calm), br.result(0), 1e-12)


def _mpc_lanes(base, rng, n, Ns=(4,)):
    """``n`` readings of ``base`` each with its own ``mpc-velocity`` design (N cycling through
    ``Ns``), under a current with noise, stepping the paper 000 velocity set point."""
    from rovlab.studies.paper000 import velocity_setpoint

    vs = [base] + [_variant(base, rng, k) for k in range(1, n)]
    ds = [design_controller(v, "mpc-velocity", params={"N": Ns[k % len(Ns)]}, dt=0.02) for k, v in enumerate(vs)]
    cs = [d.controller for d in ds]
    scs = [Scenario(duration=4.0, dt=0.01, controller_dt=0.02, nu_ref=tuple(velocity_setpoint(v)),
                    current=(0.1 * rng.random(), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)),
                    noise_std=(0.002,) * 12 if k % 2 else (0.0,) * 12, seed=k) for k, v in enumerate(vs)]
    return vs, cs, scs, ds


def test_constrained_mpc_batched_equals_single(monkeypatch):
    """The constrained MPC (paper 000's velocity MPC, DAQP QPs) of 10 RRC ROV II readings, three
    Laguerre orders (so three stacks side by side), noise and currents: each vehicle's record
    equals its own `simulate` run to 1e-12, its QPs were solved (the rate bound binds on the step)
    and the thrust respects the MPC's rate and amplitude bounds sample by sample."""
    from rovlab.control.mpc.laguerre_mpc import LaguerreMPC

    rng = np.random.default_rng(5)
    vs, cs, scs, ds = _mpc_lanes(Vehicle.from_file(), rng, 10, Ns=(2, 4, 6))
    calls = []
    real = LaguerreMPC._solve_qp
    monkeypatch.setattr(LaguerreMPC, "_solve_qp", lambda self, *a: calls.append(1) or real(self, *a))
    br = simulate_batch(vs, cs, scs)
    assert len(calls) > 100, "the step should make the rate constraint bind"
    assert br.dataset.attrs["compiled_loop"] == 0
    monkeypatch.setattr(LaguerreMPC, "_solve_qp", real)
    for k in range(10):
        single = simulate(vs[k], cs[k], scs[k])
        _assert_same(single, br.result(k), 1e-12)
        assert br.result(k).provenance["controller_infeasible_steps"] == single.provenance["controller_infeasible_steps"]
        # the MPC commands thrust: its rate and amplitude bounds hold on the command it held
        cmd = br.result(k).groups["thrust_command"].values[::2]    # one row per controller sample
        par = ds[k].parameters()
        rate = np.diff(np.vstack([np.zeros(cmd.shape[1]), cmd]), axis=0) / 0.02
        assert np.all(rate <= np.asarray(par["dumax"]) * (1 + 1e-9)) and np.all(rate >= np.asarray(par["dumin"]) * (1 + 1e-9))
        assert np.all(cmd <= np.asarray(par["umax"]) + 1e-9) and np.all(cmd >= np.asarray(par["umin"]) - 1e-9)


@pytest.mark.parametrize("name", ["bluerov2_heavy", "heavy8", "workclass5"])
def test_constrained_mpc_batched_on_other_vehicles(name):
    """The batched MPC on the shipped BlueROV2 Heavy and two family vehicles (eight and five
    thrusters: their own channels, block layouts and scalings): batch equals single."""
    base = family_vehicle(name) if name in FAMILY else Vehicle.from_file(name)
    vs, cs, scs, _ = _mpc_lanes(base, np.random.default_rng(2), 3)
    br = simulate_batch(vs, cs, scs)
    for k in range(3):
        _assert_same(simulate(vs[k], cs[k], scs[k]), br.result(k), 1e-12)


def test_one_mpc_object_for_every_lane_and_a_failing_lane(monkeypatch):
    """One MPC object given for all lanes runs as its own copy per lane (a QP warm start is not
    shared: each record equals `simulate` exactly); a lane whose law returns NaN at the first
    sample is marked diverged ("controller output") and keeps its start, the others run on."""
    import copy

    from rovlab.control.batched import GroupedLaw

    v = Vehicle.from_file()
    c = design_controller(v, "mpc-velocity", dt=0.01).controller
    sc = Scenario(duration=3.0, nu_ref=(0.1, 0.1, 0.05, 0.0, 0.0, 0.0), current=(0.1, 0.5, 0.5))
    br = simulate_batch([v] * 3, c, sc)
    single = simulate(v, copy.deepcopy(c), sc)
    for b in range(3):
        _assert_same(single, br.result(b), 0.0)
    real = GroupedLaw.step

    def failing(self, t, Y, R):
        U = real(self, t, Y, R)
        U[1] = np.nan
        return U

    monkeypatch.setattr(GroupedLaw, "step", failing)
    br = simulate_batch([v] * 3, c, sc)
    assert list(br.diverged) == [False, True, False]
    assert br.dataset["diverged_signal"].values[1] == "controller output"
    assert br.result(1).time.size == 1 and "diverged at t = 0 s" in br.result(1).events[-1]
    _assert_same(single, br.result(2), 0.0)


def test_an_mpc_run_at_another_sample_time_is_refused():
    v = Vehicle.from_file()
    c = design_controller(v, "mpc-velocity", dt=0.02).controller
    sc = Scenario(duration=1.0, nu_ref=(0.1, 0, 0, 0, 0, 0))
    with pytest.raises(InputError, match="sample time of 0.02 s.*every 0.01 s"):
        simulate(v, c, sc)
    with pytest.raises(InputError, match="vehicle 0.*sample time"):
        simulate_batch([v], [c], sc)


def test_lanes_wider_than_the_batch_are_not_allocated():
    v = Vehicle.from_file()
    c = design_controller(v, "pd").controller
    br = simulate_batch([v] * 3, [c] * 3, Scenario(duration=0.5), lanes=10**6)
    assert br.dataset.attrs["lanes"] == 8


def test_vehicles_as_an_array_or_a_generator_and_a_grid_equal_up_to_rounding():
    rng = np.random.default_rng(3)
    base = Vehicle.from_file()
    vs = [base] + [_variant(base, rng, k) for k in range(2)]
    pd = design_controller(base, "pd").controller
    sc = Scenario(duration=0.3, controller_dt=0.05, current=(0.1, 0.0, 0.0))
    ref = simulate_batch(vs, pd, sc)
    for given in (np.array(vs, dtype=object), (v for v in vs), tuple(vs)):
        np.testing.assert_array_equal(simulate_batch(given, pd, sc).dataset["state"].values, ref.dataset["state"].values)
    # 0.1 + 0.2 s is the grid of 0.3 s (6 samples), not another one
    odd = Scenario(duration=0.1 + 0.2, controller_dt=0.05, current=(0.1, 0.0, 0.0))
    assert odd.duration != sc.duration
    br = simulate_batch(vs, pd, [sc, odd, sc])
    _assert_same(simulate(vs[1], pd, odd), br.result(1), 1e-12)
    for bad, name in (("rrc_rov2", "str"), ([base, 3], "int"), ({"a": base}, "dict")):
        with pytest.raises(InputError, match=f"vehicle [01] is of type {name}, not a rovlab Vehicle"):
            simulate_batch(bad, pd, sc)


@pytest.mark.parametrize("name", ["pd", "mpc-velocity"])
def test_a_lane_records_the_provenance_its_single_run_records(name):
    """Generalised forces (pd: the allocation 'clip') or thrust (the velocity MPC): the batch's
    record of a vehicle has every provenance key of `simulate`'s, with its values."""
    v = Vehicle.from_file()
    sc = Scenario(duration=0.5, current=(0.3, 0.0, 0.0))
    c = design_controller(v, name, dt=sc.controller_dt).controller
    single = simulate(v, c, sc).provenance
    lane = simulate_batch([v, v], c, sc).result(1).provenance
    assert set(lane) - set(single) == {"batched"}
    assert {k: lane[k] for k in single} == single


def test_refuses_what_it_cannot_batch():
    v = Vehicle.from_file()
    sc = Scenario(duration=1.0)
    pd = design_controller(v, "pd").controller
    # the MPC inside a PD-outer cascade has no batched form (only the velocity MPC has)
    with pytest.raises(InputError, match="no compiled law"):
        simulate_batch(v, design_controller(v, "mpc").controller, sc)
    mpc = design_controller(v, "mpc-velocity").controller
    with pytest.raises(InputError, match="and the others do"):
        simulate_batch([v, v], [pd, mpc], sc)
    with pytest.raises(InputError, match="time grid"):
        simulate_batch([v, v], [pd, pd], [sc, Scenario(duration=2.0)])
    with pytest.raises(InputError, match="2 vehicles"):
        simulate_batch([v, v], [pd, pd, pd], sc)
    with pytest.raises(InputError, match="allocation='clip'"):
        fam = family_vehicle("bluerov2")
        simulate_batch(fam, design_controller(fam, "pd").controller, sc)
    with pytest.raises(InputError, match="tether fit"):
        simulate_batch(v, pd, Scenario(duration=1.0, tether=True))


@pytest.mark.parametrize("name", ["pid", "p-pi", "smc", "fuzzy", "pd-lqg-ltr", "pd-hinf"])
def test_every_compiled_preset_batched_equals_single(name):
    """Each compiled preset on four RRC ROV II readings (its design derived from each reading):
    the batch equals the single compiled runs to 1e-12, and the compiled single run equals the
    controller sampled in Python to round-off (the Python path multiplies with BLAS and solves
    T_Theta with LAPACK)."""
    rng = np.random.default_rng(7)
    base = Vehicle.from_file()
    vs = [base] + [_variant(base, rng, k) for k in range(3)]
    cs = [design_controller(v, name).controller for v in vs]
    scs = [_scenario(rng, k, False, duration=4.0) for k in range(4)]
    br = simulate_batch(vs, cs, scs)
    for k in range(4):
        single = simulate(vs[k], cs[k], scs[k])
        assert single.provenance["compiled_loop"] == 1
        _assert_same(single, br.result(k), 1e-12)
    python = simulate(vs[1], cs[1], scs[1], compiled=False)
    assert python.provenance["compiled_loop"] == 0
    _assert_same(python, br.result(1), 1e-9)


def test_a_batch_may_mix_laws():
    """Paper 001's three Table 2 controllers (PD, PD-LQG/LTR, PD-H-infinity: a pose law and two
    cascades with LTI inner loops of different orders) in one batch, each lane its own law."""
    rng = np.random.default_rng(5)
    v = Vehicle.from_file()
    names = ["pd", "pd-lqg-ltr", "pd-hinf", "pid"]
    cs = [design_controller(v, n).controller for n in names]
    scs = [_scenario(rng, k, False, duration=3.0) for k in range(len(names))]
    br = simulate_batch([v] * len(names), cs, scs)
    for k in range(len(names)):
        _assert_same(simulate(v, cs[k], scs[k]), br.result(k), 1e-12)


def test_batch_metrics_equal_each_vehicles_metrics():
    """`batch_performance_metrics` over a batch equals `performance_metrics` of each vehicle's
    SimResult (the numbers and the stable verdict), the diverged vehicle NaN and not stable."""
    from rovlab.metrics.performance import batch_performance_metrics, performance_metrics

    rng = np.random.default_rng(11)
    base = Vehicle.from_file()
    vs = [base] + [_variant(base, rng, k) for k in range(4)] + [base]
    cs = [design_controller(v, "pd").controller for v in vs]
    scs = [Scenario(duration=30.0, controller_dt=0.02, eta_ref=(0.5, 0, 0, 0, 0, 0))]
    scs += [_scenario(rng, k, False, duration=30.0) for k in range(1, 5)]
    scs.append(Scenario(duration=30.0, controller_dt=0.02, x0=(0, 0, 0, 3.0, 0, 0, 0, 0, 0, 1.4, 0, 0)))
    br = simulate_batch(vs, cs, scs, record_every=3)
    bm = batch_performance_metrics(br)
    stable = []
    for k in range(5):
        m = performance_metrics(br.result(k), vs[k])
        stable.append(m["stable"])
        assert bm["stable"][k] == m["stable"]
        for key in ("two_norm_total", "final_position_error", "final_heading_error", "max_abs_thrust"):
            assert bm[key][k] == pytest.approx(m[key], rel=1e-12, abs=1e-15), key
        for key in ("two_norm", "inf_norm", "std_pose"):
            assert bm[key][k] == pytest.approx(list(m[key].values()), rel=1e-12, abs=1e-15), key
        assert bm["velocity_error_last"][k] == pytest.approx(m["verdict"]["velocity_error_last"], rel=1e-12)
        assert bm["position_error_controlled"][k] == pytest.approx(m["verdict"]["position_error_controlled"],
                                                                   rel=1e-9, abs=1e-15)
    assert bm["diverged"][5] and not bm["stable"][5] and np.isnan(bm["two_norm_total"][5])
    assert stable[0], "the calm step should settle"
