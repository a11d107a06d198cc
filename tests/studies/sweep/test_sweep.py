"""The sweep engine on a real dask LocalCluster (worker processes): grid, one-at-a-time and Monte
Carlo sweeps, a worker killed mid-sweep, interrupt and resume, failed cases, spec errors, an
existing cluster given by address, and the CLI body."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import textwrap

import pytest

from rovlab.errors import InputError, RovlabError, SimulationDiverged
from rovlab.studies.sweep import load_sweep_spec, run_case, run_sweep
from rovlab.studies.sweep import engine

# short runs keep the file fast: 3 s of a 0.05 s controller is 60 samples, ~5 ms a case
HEADER = """
controller = "pid"
controller_dt = 0.05
scenario = "current"
[scenario_overrides]
duration = {duration}
"""


def write_spec(tmp_path, body, name="sweep.toml", duration=3.0):
    p = tmp_path / name
    p.write_text(textwrap.dedent(HEADER.format(duration=duration)) + textwrap.dedent(body))
    return p


def case_files(out):
    return sorted((out / "cases").glob("*.json"))


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster shared by the tests that pass a scheduler address (they start faster
    on warm workers); the tests of the default path and of a killed worker start their own."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c


# --------------------------------------------------------------------------------------- runs
def test_grid_sweep_on_its_own_local_cluster(tmp_path):
    spec_path = write_spec(tmp_path, """
        [grid]
        "controller.Kp" = [50, 150, 300]
        scenario.current_speed = [0.0, 0.1]
        """)
    spec = load_sweep_spec(spec_path)
    out = tmp_path / "out"
    calls = []
    s = run_sweep(spec, out, workers=2, progress=lambda d, n: calls.append((d, n)))

    assert (s.n_cases, s.n_ok, s.n_failed, s.n_skipped) == (6, 6, 0, 0)
    assert calls[0] == (0, 6) and calls[-1] == (6, 6) and len(calls) == 7
    files = case_files(out)
    assert [f.stem for f in files] == [f"c{i:04d}" for i in range(6)]
    for f in files:
        rec = json.loads(f.read_text())
        assert set(rec) == {"case_id", "params", "status", "metrics", "seconds", "vehicle", "controller",
                            "controller_params"}
        assert rec["vehicle"]["name"] == "RRC ROV II" and len(rec["vehicle"]["sha256"]) == 64
        assert rec["status"] == "ok" and rec["case_id"] == f.stem
        assert set(rec["metrics"]["two_norm"]) == {"u", "v", "w", "p", "q", "r"}
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case_id"] for r in rows] == [f"c{i:04d}" for i in range(6)]
    for col in ("controller.Kp", "scenario.current_speed", "status", "stable", "final_position_error",
                "max_abs_thrust", "two_norm_total", "two_norm_u", "two_norm_r"):
        assert col in rows[0]
    # the last key varies fastest; the gain reaches the controller: each Kp gives other norms
    assert [r["controller.Kp"] for r in rows] == ["50", "50", "150", "150", "300", "300"]
    for speed in ("0.0", "0.1"):
        norms = {float(r["two_norm_total"]) for r in rows if r["scenario.current_speed"] == speed}
        assert len(norms) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_cases"] == 6 and len(summary["rows"]) == 6
    assert json.loads((out / "spec.json").read_text())["spec"] == json.loads(json.dumps(spec.to_dict()))
    assert (out / "summary.png").stat().st_size > 10_000
    assert (out / ".rovlab-output").exists()

    # a worker's numbers are the ones a direct run in this process gives
    import dataclasses

    from rovlab.presets import design_controller
    from rovlab.metrics.performance import performance_metrics
    from rovlab.model.vehicle import Vehicle
    from rovlab.sim.scenario import load_scenario
    from rovlab.sim.simulate import simulate

    v = Vehicle.from_file()
    sc = load_scenario("current", duration=3.0, controller_dt=0.05)
    sc = dataclasses.replace(sc, current=(0.0, sc.current[1], sc.current[2]))
    direct = performance_metrics(simulate(v, design_controller(v, "pid", params={"Kp": 300}, dt=0.05).controller, sc), v)
    rec = json.loads((out / "cases" / "c0004.json").read_text())
    assert rec["params"] == {"controller.Kp": 300, "scenario.current_speed": 0.0}
    assert rec["metrics"]["two_norm"] == pytest.approx(direct["two_norm"], rel=1e-12)


def test_a_worker_killed_mid_sweep_loses_no_case(tmp_path):
    from distributed import Client, LocalCluster

    spec_path = write_spec(tmp_path, """
        [grid]
        "controller.Kp" = [60, 80, 100, 120, 140, 160, 180, 200]
        "controller.Kd" = [200, 250, 300, 350, 400]
        """, duration=10.0)
    out = tmp_path / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cl, \
            Client(cl) as client:
        before = client.run(os.getpid)
        victim = sorted(before)[0]
        killed = []

        def kill_one(done, total):
            # the client writes cases as batches return, so here both workers have batches in flight
            if done == 5 and not killed:
                os.kill(before[victim], signal.SIGKILL)
                killed.append(done)

        s = run_sweep(load_sweep_spec(spec_path), out, scheduler=cl.scheduler_address, progress=kill_one)
        client.wait_for_workers(2, timeout=60)
        after = client.run(os.getpid)
    assert killed == [5]
    assert before[victim] not in after.values()  # the nanny started a new worker process
    assert (s.n_cases, s.n_ok, s.n_failed) == (40, 40, 0)
    assert len(case_files(out)) == 40
    assert all(json.loads(f.read_text())["status"] == "ok" for f in case_files(out))


class _Stop(Exception):
    pass


def test_interrupt_then_resume_skips_the_finished_cases(tmp_path, cluster):
    spec_path = write_spec(tmp_path, """
        [grid]
        "controller.Kp" = [100, 150, 200]
        "controller.Ki" = [5, 10, 15, 20]
        """)
    spec = load_sweep_spec(spec_path)
    out = tmp_path / "out"
    k = 4

    def stop_after_k(done, total):
        if done >= k:
            raise _Stop

    with pytest.raises(_Stop):
        run_sweep(spec, out, scheduler=cluster.scheduler_address, progress=stop_after_k)
    first = {f.name: (f.stat().st_mtime_ns, f.read_bytes()) for f in case_files(out)}
    # every case reported before the interrupt is on disk (with the rest of its task's cases,
    # which are written together), and no task was written after it
    k = len(first)
    assert 4 <= k < 12
    assert not (out / "summary.csv").exists()

    s = run_sweep(load_sweep_spec(spec_path), out, scheduler=cluster.scheduler_address)
    assert (s.n_cases, s.n_skipped, s.n_ok) == (12, k, 12)
    assert len(case_files(out)) == 12
    for name, (mtime, content) in first.items():
        f = out / "cases" / name
        assert (f.stat().st_mtime_ns, f.read_bytes()) == (mtime, content)
    # a complete folder resumes to nothing: no case reruns, the summary is rebuilt, byte for byte
    # (rows read back from the case files give the cells of the rows kept as they were written)
    csv_text = (out / "summary.csv").read_bytes()
    again = run_sweep(spec, out, scheduler=cluster.scheduler_address)
    assert again.n_skipped == 12 and again.rows == s.rows
    assert (out / "summary.csv").read_bytes() == csv_text and b'{"' in csv_text


def test_figures_the_cluster_does_not_draw_are_drawn_by_the_client(tmp_path):
    from rovlab.studies.sweep import engine

    spec = load_sweep_spec(write_spec(tmp_path, '[grid]\n"controller.Kp" = [100, 150]\n'))
    out = tmp_path / "out"
    run_sweep(spec, out, scheduler="in-process")
    drawn_here = (out / "summary.png").read_bytes()

    class Stuck:  # a cluster with no worker left: the figure never comes back
        def result(self, timeout=None):
            raise TimeoutError(f"not done within {timeout} s")

        def cancel(self):
            self.cancelled = True

    class Client:
        futures = []

        def submit(self, f, *a, **k):
            self.futures.append(Stuck())
            return self.futures[-1]

    (out / "summary.png").unlink()
    cases = spec.cases()
    rows = {c.case_id: engine.summary_row(spec, c, engine._read_record(out / "cases" / f"{c.case_id}.json", c.case_id))
            for c in cases}
    client = Client()
    engine._write_summary(spec, out, cases, 2, rows, {}, client)
    assert (out / "summary.png").read_bytes() == drawn_here
    assert client.futures and all(f.cancelled for f in client.futures)


def test_resume_into_a_folder_of_another_spec_is_refused(tmp_path, cluster):
    a = write_spec(tmp_path, '[grid]\n"controller.Kp" = [100, 150]\n', name="a.toml")
    b = write_spec(tmp_path, '[grid]\n"controller.Kp" = [100, 175]\n', name="b.toml")
    out = tmp_path / "out"
    run_sweep(load_sweep_spec(a), out, scheduler=cluster.scheduler_address)
    with pytest.raises(InputError, match=r"different spec.*spec\.json.*entries\.grid\.controller\.Kp"):
        run_sweep(load_sweep_spec(b), out, scheduler=cluster.scheduler_address)
    # another rovlab folder, or a folder of someone else's files, is not taken over either
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / ".rovlab-output").write_text("")
    (tmp_path / "other" / "metrics.json").write_text("{}")
    with pytest.raises(InputError, match=r"cannot start a sweep in the output folder .*other: it holds what rovlab "
                                         r"did not write: metrics\.json .*overwrite=True"):
        run_sweep(load_sweep_spec(a), tmp_path / "other")
    assert sorted(p.name for p in (tmp_path / "other").iterdir()) == [".rovlab-output", "metrics.json"]
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    with pytest.raises(RovlabError, match="notes.txt .not written by rovlab"):
        run_sweep(load_sweep_spec(a), tmp_path / "mine")
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"]


def test_failing_cases_are_recorded_and_the_rest_succeed(tmp_path, cluster):
    # values a spec check can refuse (a negative gain, an unknown tether model) are refused when
    # the spec is read (tests/robustness/test_inputs.py); what only the run finds fails its case:
    # Kp = 0 with the rule's Ki > 0 (back-calculation on a pure integral channel needs a Tt), a
    # start at 25 m/s
    spec_path = write_spec(tmp_path, """
        [grid]
        "controller.Kp" = [0, 150]
        scenario.x0 = [[0.0], [25.0]]
        """)
    out = tmp_path / "out"
    s = run_sweep(load_sweep_spec(spec_path), out, scheduler=cluster.scheduler_address)
    assert (s.n_cases, s.n_ok, s.n_failed) == (4, 1, 3)
    recs = {f.stem: json.loads(f.read_text()) for f in case_files(out)}
    zero = recs["c0000"]  # Kp = 0: the PID design refuses the anti-windup of a pure I channel
    assert zero["status"] == "failed" and "metrics" not in zero
    assert zero["error"]["type"] == "InputError" and "(Kp = 0)" in zero["error"]["message"]
    fast = recs["c0003"]  # Kp = 150, 25 m/s: beyond the simulator's bound at once
    assert fast["status"] == "failed" and fast["error"]["type"] == "SimulationDiverged"
    assert "u = " in fast["error"]["message"]
    assert recs["c0002"]["status"] == "ok"
    rows = {r["case_id"]: r for r in s.rows}
    assert rows["c0000"]["error"].startswith("InputError: PIDDesign")
    assert rows["c0002"]["error"] is None and rows["c0002"]["two_norm_total"] > 0


def test_run_case_records_a_diverged_simulation(monkeypatch, tmp_path):
    import rovlab.sim.simulate as sim

    def diverge(vehicle, controller, scenario, **kw):  # (record_every=)
        raise SimulationDiverged(1.25, "state.u", float("inf"), "not finite")

    monkeypatch.setattr(sim, "simulate", diverge)
    spec = load_sweep_spec(write_spec(tmp_path, '[grid]\n"controller.Kp" = [150]\n'))
    rec = run_case(spec, spec.cases()[0])
    assert rec["status"] == "failed" and rec["error"]["type"] == "SimulationDiverged"
    assert "t = 1.25 s" in rec["error"]["message"] and "traceback" not in rec["error"]


def test_existing_cluster_by_address_is_used_and_left_open(tmp_path, cluster):
    from distributed import Client

    spec_path = write_spec(tmp_path, """
        [grid]
        "controller.Kp" = [100, 200]
        "controller.Kd" = [200, 300, 400]
        vehicle.damping = [0.8, 1.2]
        [sweep]
        one_at_a_time = true
        """)
    out = tmp_path / "out"
    s = run_sweep(load_sweep_spec(spec_path), out, scheduler=cluster.scheduler_address, batch_seconds=0)
    assert (s.n_cases, s.n_ok, s.mode) == (7, 7, "one_at_a_time")
    assert [r["varied"] for r in s.rows] == ["controller.Kp"] * 2 + ["controller.Kd"] * 3 + ["vehicle.damping"] * 2
    assert s.rows[0]["controller.Kd"] is None  # one at a time: the others keep their spec values
    assert s.rows[0]["two_norm_total"] != s.rows[1]["two_norm_total"]
    assert s.rows[5]["two_norm_total"] != s.rows[6]["two_norm_total"]  # the damping reaches the plant
    with Client(cluster.scheduler_address, timeout=10) as c:
        assert c.submit(sum, [1, 2], pure=False).result() == 3
        assert len(c.nthreads()) == 2
    with pytest.raises(InputError, match="workers is for the local cluster"):
        run_sweep(load_sweep_spec(spec_path), tmp_path / "o2", scheduler=cluster.scheduler_address, workers=2)


def test_unreachable_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", 1.0)
    spec = load_sweep_spec(write_spec(tmp_path, '[grid]\n"controller.Kp" = [150]\n'))
    with pytest.raises(RovlabError, match="cannot connect to the dask scheduler at 'tcp://127.0.0.1:9'"):
        run_sweep(spec, tmp_path / "out", scheduler="tcp://127.0.0.1:9")


def test_monte_carlo_sweep_is_reproducible_from_its_seed(tmp_path, cluster):
    body = """
        [monte_carlo]
        n = {n}
        seed = {seed}
        "vehicle.added_mass" = {{uniform = [0.8, 1.2]}}
        "controller.Kp" = {{normal = [150, 10]}}
        scenario.seed = {{integers = [0, 3]}}
        "controller.Kd" = {{choice = [200, [250, 400, 400, 40]]}}
        """
    a = load_sweep_spec(write_spec(tmp_path, body.format(n=6, seed=1), name="a.toml")).cases()
    b = load_sweep_spec(write_spec(tmp_path, body.format(n=6, seed=1), name="b.toml")).cases()
    c = load_sweep_spec(write_spec(tmp_path, body.format(n=6, seed=2), name="c.toml")).cases()
    longer = load_sweep_spec(write_spec(tmp_path, body.format(n=9, seed=1), name="d.toml")).cases()
    assert a == b and a != c
    assert longer[:6] == a  # more samples extend a study without changing its first cases
    for case in a:
        assert 0.8 <= case.params["vehicle.added_mass"] <= 1.2
        assert case.params["scenario.seed"] in range(4)
        assert case.params["controller.Kd"] in (200, [250, 400, 400, 40])
    assert len({case.params["controller.Kp"] for case in a}) == 6

    out = tmp_path / "out"
    spec = load_sweep_spec(tmp_path / "a.toml")
    s = run_sweep(spec, out, scheduler=cluster.scheduler_address)
    assert (s.n_cases, s.n_ok) == (6, 6)
    for case in a:
        rec = json.loads((out / "cases" / f"{case.case_id}.json").read_text())
        assert rec["params"] == case.params


# --------------------------------------------------------------------------------------- specs
def test_spec_defaults_and_expansion(tmp_path):
    p = tmp_path / "min.toml"
    p.write_text('controller = "smc"\n[grid]\n"controller.K" = [30, 60]\n'
                 '"scenario.eta_ref" = [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0]]\n')
    spec = load_sweep_spec(p)
    assert spec.vehicle is None and spec.vehicle_source.endswith("rrc_rov2.toml")
    assert spec.scenario == "station-keeping-step" and spec.controller_dt == 0.01
    assert spec.parameters == ("controller.K", "scenario.eta_ref") and spec.mode == "grid"
    cases = spec.cases()
    assert [c.case_id for c in cases] == ["c0000", "c0001", "c0002", "c0003"]
    assert cases[1].params == {"controller.K": 30, "scenario.eta_ref": [0, 1, 0, 0, 0, 0]}
    assert spec.cases() == cases
    _, sc, _ = engine.case_inputs(spec, cases[1].params)
    assert sc.eta_ref == (0, 1, 0, 0, 0, 0)

    # dotted keys, a vehicle file and a scenario file relative to the spec, current_speed
    (tmp_path / "sub").mkdir()
    from rovlab.vehicles.spec import shipped_vehicle_path

    (tmp_path / "sub" / "rov.toml").write_text(shipped_vehicle_path().read_text())
    (tmp_path / "sub" / "sc.toml").write_text("duration = 2.0\ncurrent = [0.2, 0.5, 0.25]\n")
    q = tmp_path / "sub" / "s.toml"
    q.write_text('vehicle = "rov.toml"\ncontroller = "pid"\ncontroller_dt = 0.05\nscenario = "sc.toml"\n'
                 '[grid]\nscenario.current_speed = [0.0, 0.3]\n')
    spec = load_sweep_spec(q)
    assert spec.base_scenario().duration == 2.0 and spec.base_scenario().controller_dt == 0.05
    _, sc, _ = engine.case_inputs(spec, spec.cases()[1].params)
    assert sc.current == (0.3, 0.5, 0.25)


BAD_SPECS = [
    ('controller = "pid"\n[grid]\n"thruster.gain" = [1]\n', 'grid."thruster.gain"', "unknown parameter namespace"),
    ('controller = "pid"\n[grid]\n"controller.Kq" = [1]\n', 'grid."controller.Kq"', "no design parameter 'Kq'"),
    ('controller = "pd"\n[grid]\n"controller.lam" = [1]\n', 'grid."controller.lam"', "no design parameter 'lam'.*Kp"),
    ('controller = "pid"\n[grid]\n"scenario.speed" = [1]\n', 'grid."scenario.speed"', "unknown scenario field"),
    ('controller = "pid"\n[grid]\n"vehicle.mass" = [1]\n', 'grid."vehicle.mass"', "names no field of the vehicle file"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = []\n', 'grid."controller.Kp"', "empty list"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = 100\n', 'grid."controller.Kp"', "must be a list"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = ["big"]\n', 'grid."controller.Kp"', "needs a number or a list of numbers"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = [[1, 2]]\n', 'grid."controller.Kp"', "2 values for 4 controlled DOFs"),
    ('controller = "pid"\n[grid]\n"vehicle.damping" = ["x"]\n', 'grid."vehicle.damping"', "not a finite number"),
    ('controller = "pid"\n[grid]\n', "grid", "no parameters"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = [1]\n[monte_carlo]\nn = 2\n"controller.Ki" = {uniform = [1, 2]}\n',
     "grid", "exactly one of"),
    ('controller = "pid"\n', "", "exactly one of .*neither"),
    ('controller = "pid"\n[monte_carlo]\nn = 2\n"controller.Kp" = {gauss = [1, 2]}\n',
     'monte_carlo."controller.Kp"', "unknown distribution 'gauss'"),
    ('controller = "pid"\n[monte_carlo]\nn = 2\n"controller.Kp" = {uniform = [2, 1]}\n',
     'monte_carlo."controller.Kp"', "low > high"),
    ('controller = "pid"\n[monte_carlo]\nn = 2\n"controller.Kp" = {normal = [1]}\n',
     'monte_carlo."controller.Kp"', "two finite numbers"),
    ('controller = "pid"\n[monte_carlo]\nn = 2\n"controller.Kp" = {normal = [1, -1]}\n',
     'monte_carlo."controller.Kp"', "standard deviation"),
    ('controller = "pid"\n[monte_carlo]\nn = 2\n"controller.Kp" = [1, 2]\n',
     'monte_carlo."controller.Kp"', "must be a distribution"),
    ('controller = "mpc"\n[monte_carlo]\nn = 2\n"controller.N" = {uniform = [2, 6]}\n',
     'monte_carlo."controller.N"', "whole numbers"),
    ('controller = "pid"\n[monte_carlo]\nn = 0\n"controller.Kp" = {uniform = [1, 2]}\n', "monte_carlo.n", ">= 1"),
    ('controller = "pid"\n[monte_carlo]\nseed = 1\n"controller.Kp" = {uniform = [1, 2]}\n', "monte_carlo.n", "missing"),
    ('controller = "pid"\n[monte_carlo]\nn = 3\n', "monte_carlo", "no parameters to sample"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = [{uniform = [1, 2]}]\n', 'grid."controller.Kp"', "needs a number"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = {uniform = [1, 2]}\n', 'grid."controller.Kp"', "belongs in \\[monte_carlo\\]"),
    ('controller = "lqr"\n[grid]\n"controller.Kp" = [1]\n', "controller", "not a controller"),
    ('[grid]\n"controller.Kp" = [1]\n', "controller", "missing"),
    ('controller = "pid"\ncontroler_dt = 0.1\n[grid]\n"controller.Kp" = [1]\n', "controler_dt", "unknown key"),
    ('controller = "pid"\nvehicle = "nope.toml"\n[grid]\n"controller.Kp" = [1]\n', "vehicle", "does not exist"),
    ('controller = "pid"\nscenario = "windy"\n[grid]\n"controller.Kp" = [1]\n', "scenario", "neither a preset"),
    ('controller = "pid"\n[scenario_overrides]\nduraton = 2.0\n[grid]\n"controller.Kp" = [1]\n',
     "scenario_overrides.duraton", "unknown scenario field"),
    ('controller = "pid"\n[scenario_overrides]\nduration = -2.0\n[grid]\n"controller.Kp" = [1]\n',
     "scenario_overrides", "scenario.duration"),
    ('controller = "pid"\ncontroller_dt = 0.05\n[scenario_overrides]\ncontroller_dt = 0.1\n[grid]\n"controller.Kp" = [1]\n',
     "scenario_overrides.controller_dt", "contradicts"),
    ('controller = "pid"\n[grid]\n"controller.Kp" = [1]\n[sweep]\none_at_a_time = "yes"\n', "sweep.one_at_a_time", "true or false"),
    ('controller = "pid"\n[monte_carlo]\nn = 2\n"controller.Kp" = {uniform = [1, 2]}\n[sweep]\none_at_a_time = true\n',
     "sweep.one_at_a_time", "\\[grid\\] only"),
    ('controller = "pid"\n[grid]\n"scenario.current" = [[0.1, 0, 0]]\n"scenario.current_speed" = [0.1]\n',
     'grid."scenario.current_speed"', "together with scenario.current"),
    ('controller = "pid"\n[grid]\n"scenario.current.0" = [0.1]\n"scenario.current_speed" = [0.1]\n',
     'grid."scenario.current_speed"', "together with scenario.current.0 .both set the current's speed"),
    ('controller = "pid"\nscenario = "current"\n[scenario_overrides]\ntether = true\n[monte_carlo]\nn = 2\n'
     '"scenario.boat_drift" = {uniform = [0, 1]}\n"scenario.boat_drift.0" = {uniform = [0, 1]}\n',
     'monte_carlo."scenario.boat_drift.0"', "entry 0 of scenario.boat_drift, which is swept whole"),
    ('controller = "pid"\n[grid]\n"scenario.eta_ref.0" = [1.0]\n"scenario.eta_ref.00" = [2.0]\n',
     'grid."scenario.eta_ref.00"', "the entry scenario.eta_ref.0 names again"),
    ('controller = "pid"\n[grid]\n"vehicle.thrusters.0.max_thrust" = [0.9]\n"vehicle.thrusters.T1.max_thrust" = [1.1]\n',
     'grid."vehicle.thrusters.T1.max_thrust"', "the vehicle-file field vehicle.thrusters.0.max_thrust names again"),
    ('controller = "pid"\n[grid\n', "", "not valid TOML"),
]


@pytest.mark.parametrize("text, key, message", BAD_SPECS, ids=[f"{i}-{b[1] or 'file'}" for i, b in enumerate(BAD_SPECS)])
def test_spec_errors_name_the_file_and_the_key(tmp_path, text, key, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError) as info:
        load_sweep_spec(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: ")
    assert f": {key}: " in msg if key else True
    import re

    assert re.search(message, msg), msg


def test_missing_spec_file(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_sweep_spec(tmp_path / "none.toml")


# ----------------------------------------------------------------------------------------- CLI
def test_sweep_cli_reports_progress_and_a_summary_without_a_terminal(tmp_path, cluster):
    from rich.console import Console

    from rovlab.cli.sweep import sweep_cli

    spec_path = write_spec(tmp_path, '[grid]\n"controller.Kp" = [0, 50, 100, 150, 200, 250, 300, 350, 400, 450]\n')
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=False, width=200)
    s = sweep_cli(spec_path, tmp_path / "out", scheduler=cluster.scheduler_address, console=console)
    text = buf.getvalue()
    assert (s.n_ok, s.n_failed) == (9, 1)
    assert text.count("sweep: ") == 10 and "sweep: 10/10 cases (100 %)" in text
    assert "sweep summary" in text and "lowest two_norm_total" in text
    assert "failed cases (1" in text and "(Kp = 0)" in text
    buf.truncate(0)
    sweep_cli(spec_path, tmp_path / "out", scheduler=cluster.scheduler_address, console=console)
    assert "resuming: 10 of 10 cases" in buf.getvalue()
    # on a terminal: a progress bar instead of the lines
    term = io.StringIO()
    s = sweep_cli(spec_path, tmp_path / "out", console=Console(file=term, force_terminal=True, width=200))
    assert s.n_skipped == 10 and "sweep summary" in term.getvalue() and "10/10" in term.getvalue()


def test_a_case_that_kills_its_worker_fails_alone(tmp_path, caplog):
    import logging

    import dask
    from distributed import Client, LocalCluster
    from distributed.diagnostics.plugin import WorkerPlugin

    class CrashOnC0030(WorkerPlugin):
        """Every worker (restarted ones too: plugins are re-applied) dies on case c0030."""

        def setup(self, worker):
            import rovlab.studies.sweep.engine as eng

            real = eng._case_header

            # every case's record starts here, batched or not: the process dies at c0030
            def header(spec, case):
                if case.case_id == "c0030":
                    os._exit(1)
                return real(spec, case)

            eng._case_header = header

    spec_path = write_spec(tmp_path, '[grid]\n"controller.Kp" = [60, 80, 100, 120, 140, 160, 180, 200]\n'
                                     '"controller.Kd" = [200, 250, 300, 350, 400]\n')
    out = tmp_path / "out"
    # the first death of a task's worker already reports KilledWorker (the default allows 3), and
    # a worker holds one task at a time (the default, 1.1 per thread, lets it hold a second one,
    # which a death would also count against: 3 allowed deaths make that harmless, 0 would not)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cl, \
            Client(cl) as client:
        client.register_plugin(CrashOnC0030())
        with caplog.at_level(logging.INFO, logger="rovlab"):
            s = run_sweep(load_sweep_spec(spec_path), out, scheduler=cl.scheduler_address)
    assert (s.n_cases, s.n_ok, s.n_failed) == (40, 39, 1)
    rec = json.loads((out / "cases" / "c0030.json").read_text())
    assert rec["status"] == "failed" and rec["error"]["type"] == "KilledWorker"
    # c0030 was in a batch with others: the batch was split and only c0030 failed
    assert any("killed every worker that ran it; running its cases one per task" in m for m in caplog.messages)


def test_one_at_a_time_keeps_the_base_values_of_controller_params(tmp_path):
    """One at a time around a base design: a swept gain given in [controller_params] keeps that
    base value while another varies (not the design rule's value); a grid refuses the overlap."""
    spec = load_sweep_spec(write_spec(tmp_path, """
        [controller_params]
        Kp = 120.0
        Kd = 300.0
        [grid]
        "controller.Kp" = [60.0, 240.0]
        "controller.Kd" = [150.0, 600.0]
        [sweep]
        one_at_a_time = true
        """))
    cases = spec.cases()
    assert cases[0].params == {"controller.Kp": 60.0}
    rec = run_case(spec, cases[0])                     # Kp = 60 varied, Kd at its base 300
    from rovlab.metrics.performance import performance_metrics
    from rovlab.model.vehicle import Vehicle
    from rovlab.presets import design_controller
    from rovlab.sim.simulate import simulate

    v = Vehicle.from_file()
    sc = engine.case_inputs(spec, cases[0].params)[1]
    ctrl = design_controller(v, "pid", params={"Kp": 60.0, "Kd": 300.0}, dt=0.05).controller
    direct = performance_metrics(simulate(v, ctrl, sc), v)
    assert rec["metrics"]["two_norm"] == pytest.approx(direct["two_norm"], rel=1e-12)
    with pytest.raises(InputError, match="is also swept"):
        load_sweep_spec(write_spec(tmp_path, """
            [controller_params]
            Kp = 120.0
            [grid]
            "controller.Kp" = [60.0, 240.0]
            """, name="grid.toml"))


def test_a_sweep_without_figures_writes_the_tables_only(tmp_path):
    from rovlab.studies.sweep import load_sweep_spec, run_sweep
    from rovlab.studies.sweep.engine import IN_PROCESS

    spec = load_sweep_spec(write_spec(tmp_path, '[grid]\n"controller.Kp" = [100, 150]\n', duration=1.0))
    out = tmp_path / "out"
    summary = run_sweep(spec, out, scheduler=IN_PROCESS, figures=False)
    assert summary.n_cases == 2 and (out / "summary.csv").is_file() and (out / "summary.json").is_file()
    assert not list(out.rglob("*.png"))
