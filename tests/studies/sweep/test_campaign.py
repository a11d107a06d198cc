"""Monte Carlo campaigns on the batched engine: records equal the case-by-case ones, the named
bound, entries of list fields, [vehicle_changes], and the campaign report."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from rovlab.errors import InputError
from rovlab.studies.sweep import load_sweep_spec, run_sweep
from rovlab.studies.sweep.engine import run_case, run_cases

SPEC = """\
controller = "pd"
scenario = "current"

[vehicle_changes]
"rigid_body.buoyancy" = 1210.5

[scenario_overrides]
duration = 30.0
record_every = 0.5
tether = true
drift_time = 10.0

[monte_carlo]
n = {n}
seed = 4
"vehicle.added_mass" = {{uniform = [0.8, 1.2]}}
"vehicle.damping" = {{loguniform = [0.8, 1.25]}}
"scenario.current_speed" = {{uniform = [0.0, "station_keeping_limit"]}}
"scenario.boat_drift.0" = {{normal = [10.0, 8.0], bounds = [0.0, 20.0]}}
"""


def _spec(tmp_path, n=24, text=SPEC):
    p = tmp_path / "mc.toml"
    p.write_text(textwrap.dedent(text.format(n=n)))
    return p


def test_batched_records_equal_the_case_by_case_records(tmp_path):
    spec = load_sweep_spec(_spec(tmp_path, n=12))
    cases = spec.cases()
    batched = run_cases(spec, cases)
    for c, b in zip(cases, batched):
        a = run_case(spec, c)
        a.pop("seconds"), b.pop("seconds")
        assert a == b, c.case_id


MPC_SPEC = """\
controller = "mpc-velocity"
scenario = "current"

[scenario_overrides]
duration = 3.0
nu_ref = [0.1, 0.1, 0.05, 0.0, 0.0, 0.0]

[monte_carlo]
n = {n}
seed = 2
"vehicle.damping" = {{uniform = [0.8, 1.2]}}
"controller.N" = {{integers = [2, 5]}}
"""


def test_batched_mpc_records_equal_the_case_by_case_records(tmp_path):
    """The constrained MPC batched in numpy (`rovlab.control.batched`), its cases grouped by
    structure (N drawn: several Laguerre orders in one task): records equal `run_case`'s."""
    from rovlab.studies.sweep.engine import _batchable

    spec = load_sweep_spec(_spec(tmp_path, n=8, text=MPC_SPEC))
    cases = spec.cases()
    assert _batchable(spec, cases)
    batched = run_cases(spec, cases)
    assert len({c.params["controller.N"] for c in cases}) > 1
    for c, b in zip(cases, batched):
        a = run_case(spec, c)
        a.pop("seconds"), b.pop("seconds")
        assert a == b, c.case_id
        assert a["status"] == "ok"


FIELDS_SPEC = """\
controller = "pd"
scenario = "current"

[scenario_overrides]
duration = 4.0
record_every = 0.5

[monte_carlo]
n = {n}
seed = 7
"vehicle.thrusters.0.max_thrust" = {{uniform = [60.0, 90.0], scale = "value"}}
"vehicle.damping.linear.1" = {{loguniform = [0.5, 1.5]}}
"vehicle.rigid_body.mass" = {{normal = [1.0, 0.05], bounds = [0.9, 1.1]}}
"vehicle.added_mass" = {{uniform = [0.8, 1.2]}}
"""


def test_vehicle_file_fields_are_drawn_and_simulated(tmp_path):
    """A draw over vehicle-file fields (by dotted path, as `rovlab.sim.distributions` reads a
    randomisation: a factor on the file's value unless scale = "value"; a drawn mass carries the
    weight and buoyancy): each case simulates the vehicle file with its draws (then the
    added-mass factor), the design stays nominal, and the batched records equal the
    case-by-case ones."""
    from rovlab.studies.sweep.engine import _case_run, _nominal_vehicle

    spec = load_sweep_spec(_spec(tmp_path, n=6, text=FIELDS_SPEC))
    cases = spec.cases()
    nominal = _nominal_vehicle(spec)
    rb0 = nominal.spec.rigid_body
    for c in cases:
        plant, ctrl, sc, _ = _case_run(spec, c)
        assert plant.spec.thrusters[0].max_thrust == c.params["vehicle.thrusters.0.max_thrust"]
        assert plant.spec.damping.linear[1] == pytest.approx(nominal.spec.damping.linear[1]
                                                             * c.params["vehicle.damping.linear.1"], rel=1e-12)
        k = c.params["vehicle.rigid_body.mass"]
        assert 0.9 <= k <= 1.1
        rb = plant.spec.rigid_body
        assert (rb.mass, rb.weight, rb.buoyancy) == pytest.approx((k * rb0.mass, k * rb0.weight, k * rb0.buoyancy),
                                                                   rel=1e-12)
        assert plant.params.f_max[0] == pytest.approx(c.params["vehicle.thrusters.0.max_thrust"])
        # the added-mass factor on top of the drawn file
        np.testing.assert_allclose(plant.M_A, plant.with_fields({}).M_A * c.params["vehicle.added_mass"], rtol=1e-12)
        assert nominal.spec.damping.linear[1] != plant.spec.damping.linear[1]
    batched = run_cases(spec, cases)
    for c, b in zip(cases, batched):
        a = run_case(spec, c)
        a.pop("seconds"), b.pop("seconds")
        assert a == b, c.case_id


_SPEED = '"scenario.current_speed" = '


@pytest.mark.parametrize("entry, says", [
    # vehicle-file fields
    ('"vehicle.rigid_body.mas" = {uniform = [1.0, 2.0]}', "names no field of the vehicle file (rigid_body has"),
    ('"vehicle.damping.linear" = {uniform = [1.0, 2.0]}', "holds list"),
    ('"vehicle.thrusters.9.max_thrust" = {uniform = [1.0, 2.0]}', "index 9 beyond the 4 entries"),
    ('"vehicle.name" = {uniform = [1.0, 2.0]}', "not a number"),
    ('"vehicle.thrusters.0.max_thrust" = {uniform = [-1.0, 2.0]}', "makes -70.0"),
    ('"vehicle.thrusters.0.max_thrust" = {uniform = [1.0, 2.0], scale = "values"}', "choose"),
    ('"controller.Kp" = {uniform = [1.0, 2.0], scale = "value"}', "vehicle-file fields"),
    ('"vehicle.rigid_body.mass" = {uniform = [100.0, 120.0]}', 'scale = "value"'),
    # the named bound
    (_SPEED + '{uniform = ["station_keeping_limit"]}', 'give [low, "station_keeping_limit"]'),
    (_SPEED + '{uniform = [0.0, "station_keeping_limit", 3]}', 'give [low, "station_keeping_limit"]'),
    (_SPEED + '{loguniform = [0.0, "station_keeping_limit"]}', "> 0"),
    (_SPEED + '{uniform = [[0.1], "station_keeping_limit"]}', "finite speed"),
    (_SPEED + '{uniform = ["a", 1.1]}', "two finite numbers"),
])
def test_a_bad_distribution_is_named_with_its_file_and_key(tmp_path, entry, says):
    p = tmp_path / "bad.toml"
    p.write_text(f'controller = "pd"\nscenario = "current"\n[monte_carlo]\nn = 2\n{entry}\n')
    key = entry.split(" = ", 1)[0]
    with pytest.raises(InputError, match=f"monte_carlo.{key}") as err:
        load_sweep_spec(p)
    assert says in str(err.value) and str(p) in str(err.value)


def test_the_named_limit_of_a_velocity_loop_is_where_it_holds(tmp_path):
    """A velocity loop holds nu = 0 where it starts: the named limit is the station-keeping limit
    at its start pose (where its cases' holding verdicts are judged), not at the set point."""
    from rovlab.model.vehicle import Vehicle
    from rovlab.sim.holding import station_keeping_limit
    from rovlab.sim.scenario import PRESETS

    p = tmp_path / "v.toml"
    p.write_text('controller = "mpc-velocity"\nscenario = "current"\n[monte_carlo]\nn = 2\n'
                 '"scenario.current_speed" = {uniform = [0.0, "station_keeping_limit"]}\n')
    spec = load_sweep_spec(p)
    _, attack, sideslip = PRESETS["current"]["current"]
    want = station_keeping_limit(Vehicle.from_file(), attack, sideslip, heading=0.0, depth=0.0).speed
    assert spec.distributions["scenario.current_speed"].args[1] == pytest.approx(want, rel=1e-12)


def test_a_grid_value_the_vehicle_file_refuses_is_named(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('controller = "pd"\n[grid]\n"vehicle.thrusters.0.max_thrust" = [0.5, -0.05]\n')
    with pytest.raises(InputError, match=r'grid."vehicle.thrusters.0.max_thrust": value -0.05') as err:
        load_sweep_spec(p)
    assert "greater than 0" in str(err.value)


def test_draws_respect_bounds_and_the_named_limit(tmp_path):
    from rovlab.model.vehicle import Vehicle
    from rovlab.sim.holding import station_keeping_limit
    from rovlab.sim.scenario import load_scenario
    from rovlab.sim.tether import with_tether

    spec = load_sweep_spec(_spec(tmp_path, n=300))
    rows = [c.params for c in spec.cases()]
    drift = np.array([r["scenario.boat_drift.0"] for r in rows])
    assert drift.min() >= 0.0 and drift.max() <= 20.0 and drift.std() > 3.0
    damping = np.array([r["vehicle.damping"] for r in rows])
    assert damping.min() >= 0.8 and damping.max() <= 1.25
    # log-uniform: the log is uniform, its median at the geometric mean
    assert np.median(np.log(damping)) == pytest.approx(0.5 * (np.log(0.8) + np.log(1.25)), abs=0.05)
    v = with_tether(Vehicle.from_file().with_fields({"rigid_body.buoyancy": 1210.5}))
    sc = load_scenario("current")
    lim = station_keeping_limit(v, sc.current[1], sc.current[2], heading=sc.eta_ref[5], depth=sc.eta_ref[2]).speed
    speed = np.array([r["scenario.current_speed"] for r in rows])
    assert 0 < lim < 0.5 and speed.max() <= lim and speed.max() > 0.9 * lim
    # the case's scenario takes the entry of the list field
    sc0 = spec.case_scenario(rows[0])
    assert sc0.boat_drift[0] == rows[0]["scenario.boat_drift.0"] and sc0.boat_drift[1] == 0.0


@pytest.mark.parametrize("bad, culprit", [
    ('"scenario.boat_drift.7" = {uniform = [0, 1]}', "index 7"),
    ('"scenario.duration.0" = {uniform = [1, 2]}', "not a list field"),
    ('"controller.Kp" = {loguniform = [0.0, 1.0]}', "low > 0"),
    ('"controller.Kp" = {normal = [1.0, 0.1], bounds = [2.0, 1.0]}', "bounds"),
    ('"controller.Kp" = {uniform = [0.8, "station_keeping_limit"]}', "named bound"),
])
def test_bad_draws_are_refused_naming_the_key(tmp_path, bad, culprit):
    text = SPEC.replace('"scenario.boat_drift.0" = {{normal = [10.0, 8.0], bounds = [0.0, 20.0]}}\n',
                        bad.replace("{", "{{").replace("}", "}}") + "\n")
    with pytest.raises(InputError, match=culprit):
        load_sweep_spec(_spec(tmp_path, text=text))


def test_vehicle_changes_are_checked(tmp_path):
    text = SPEC.replace('"rigid_body.buoyancy" = 1210.5', '"rigid_body.no_such_field" = 1.0')
    with pytest.raises(InputError, match="vehicle_changes"):
        load_sweep_spec(_spec(tmp_path, text=text))


def test_campaign_report_on_the_cluster(tmp_path):
    """A campaign reports its failure rate with reasons, quantiles of every metric, the worst
    cases with their draws and the sensitivities; its numbers agree with the case files."""
    out = tmp_path / "out"
    summary = run_sweep(load_sweep_spec(_spec(tmp_path, n=40)), out, workers=2)
    assert summary.n_cases == 40
    rep = json.loads((out / "campaign.json").read_text())
    recs = [json.loads(p.read_text()) for p in sorted((out / "cases").glob("*.json"))]
    failed = [r for r in recs if r["status"] != "ok" or not r["metrics"]["stable"]]
    assert rep["failed"] == len(failed) and rep["failure_rate"] == pytest.approx(len(failed) / 40)
    assert sum(rep["failure_reasons"].values()) == len(failed)
    fe = [r["metrics"]["final_position_error"] for r in recs if r["status"] == "ok"]
    assert rep["quantiles"]["final_position_error"]["q50"] == pytest.approx(np.quantile(fe, 0.5))
    worst = max(recs, key=lambda r: r["metrics"]["two_norm_total"] if r["status"] == "ok" else -1)
    assert rep["worst"]["two_norm_total"]["case_id"] == worst["case_id"]
    assert set(rep["sensitivity"]["two_norm_total"]) == set(rep["drawn"])
    # the current's speed drives the thrust the vehicle needs: a positive rank correlation
    assert rep["sensitivity"]["max_abs_thrust"]["scenario.current_speed"]["rho"] > 0.3
    import xarray as xr

    with xr.open_dataset(out / "campaign.nc", engine="h5netcdf") as ds:
        assert ds.sizes["case"] == 40 and "param_vehicle.damping" in ds and "two_norm_total" in ds
    for name in ("campaign_metrics", "campaign_sensitivity"):
        assert (out / f"{name}.png").stat().st_size > 0
