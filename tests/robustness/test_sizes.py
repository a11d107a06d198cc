"""Sizes checked before work: a simulation, an analysis and a sweep estimate the memory their
result needs from their options and refuse early, naming the estimate and the option to change;
a long simulation recorded at a coarser interval runs in bounded memory."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
import time
import tracemalloc

import numpy as np
import pytest

from rovlab.errors import InputError

GIB = 2**30


def _pd(rov):
    """The PD without its reference model: the compiled loop (about 3 us a step)."""
    from rovlab.presets import design_controller

    return design_controller(rov, "pd", params={"reference_model": False}).controller


def test_an_impossible_run_is_refused_before_anything_is_allocated(rov):
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.simulate import check_size, simulate

    sc = Scenario(duration=1e9, dt=0.01, controller_dt=0.01)  # 1e11 steps: about 36 TiB recorded
    ctrl = _pd(rov)
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(InputError) as info:
        simulate(rov, ctrl, sc)
    took = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    msg = str(info.value)
    assert re.search(r"simulating 1e\+09 s at dt = 0.01 s \(100,000,000,000 steps; 100,000,000,001 recorded "
                     r"\(record_every = 1\) x 49 signals x 8 bytes", msg), msg
    assert re.search(r"needs about [0-9.]+ TiB of memory, more than the [0-9.]+ [GMT]iB", msg)
    assert "--record-every" in msg and "--duration" in msg and "--dt" in msg
    assert peak < 5 * 2**20 and took < 1.0  # refused from the sizes, nothing of the run allocated
    with pytest.raises(InputError, match="record_every"):
        check_size(rov, sc)


def test_the_suggested_record_interval_fits(rov):
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.simulate import check_size, simulation_size

    sc = Scenario(duration=1e4, dt=0.01, controller_dt=0.01)  # 1e6 steps
    size = simulation_size(rov, sc)
    avail = size.peak_bytes  # the run would need twice what one computation may plan for
    with pytest.raises(InputError) as info:
        check_size(rov, sc, available=avail)
    k = int(re.search(r"record_every = (\d+) steps", str(info.value)).group(1))
    # the command line's spelling: the same interval in seconds
    assert f"--record-every {k * sc.dt:g} s" in str(info.value)
    assert k >= 2
    assert check_size(rov, sc, k, available=avail).rows == 1e6 // k + 1 + (1e6 % k != 0)


@pytest.mark.parametrize("bad", [0, -3, True, 2.5, "10"])
def test_record_every_is_a_whole_number_of_steps(rov, bad):
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.simulate import simulate

    with pytest.raises(InputError, match=r"record_every = .*whole number >= 1"):
        simulate(rov, _pd(rov), Scenario(duration=1.0), record_every=bad)


@pytest.mark.parametrize("python_path", [False, True])
def test_a_coarse_record_is_the_full_record_at_the_recorded_steps(rov, python_path):
    from rovlab.sim.scenario import station_keeping_step
    from rovlab.sim.simulate import recorded_steps, simulate

    ctrl = _pd(rov)
    sc = station_keeping_step(duration=6.0, dt=0.005, controller_dt=0.01, noise_std=(0.01,) * 12, seed=2)
    full = simulate(rov, ctrl, sc, compiled=not python_path)
    for k in (1, 7, 400, 10**9):
        r = simulate(rov, ctrl, sc, compiled=not python_path, record_every=k)
        steps = recorded_steps(sc.n_steps, k)
        assert steps[0] == 0 and steps[-1] == sc.n_steps
        assert np.array_equal(r.time, full.time[steps])
        assert all(np.array_equal(r.groups[g].values, full.groups[g].values[steps]) for g in full.groups)
        assert r.events == full.events  # counted on every sample, whatever is recorded
        assert r.record_every == k and r.provenance["record_every"] == k
        assert r.record_interval == pytest.approx(k * sc.dt)


def test_metrics_on_a_coarse_record(rov):
    from rovlab.metrics.performance import performance_metrics
    from rovlab.sim.scenario import station_keeping_step
    from rovlab.sim.simulate import simulate

    ctrl = _pd(rov)
    sc = station_keeping_step(duration=60.0)
    full = performance_metrics(simulate(rov, ctrl, sc), rov)
    coarse = performance_metrics(simulate(rov, ctrl, sc, record_every=10), rov)
    assert (full["record_every"], coarse["record_every"]) == (1, 10)
    assert coarse["record_interval"] == pytest.approx(0.1)
    # counted by the simulator on every sample: identical
    assert coarse["saturated_samples"] == full["saturated_samples"]
    assert coarse["final_position_error"] == full["final_position_error"]
    assert coarse["stable"] == full["stable"]
    # integrated over the recorded samples: close; maxima over them: lower bounds
    assert coarse["two_norm_total"] == pytest.approx(full["two_norm_total"], rel=0.02)
    assert coarse["max_abs_thrust"] <= full["max_abs_thrust"] + 1e-12
    assert coarse["max_abs_thrust_rate"] <= full["max_abs_thrust_rate"] + 1e-9


PEAK_SCRIPT = textwrap.dedent("""
    import json, resource, sys, time
    from rovlab.model.vehicle import Vehicle
    from rovlab.presets import design_controller
    from rovlab.sim.scenario import load_scenario
    from rovlab.sim.simulate import simulate, simulation_size
    from rovlab.metrics.performance import performance_metrics

    v = Vehicle.from_file()
    ctrl = design_controller(v, "pd", params={"reference_model": False}).controller
    sc = load_scenario("current", duration=1e5, dt=0.05, controller_dt=0.05)
    t0 = time.perf_counter()
    r = simulate(v, ctrl, sc, record_every=1000)
    m = performance_metrics(r, v)
    print(json.dumps({"seconds": time.perf_counter() - t0, "rows": r.n_time, "steps": sc.n_steps,
                      "full_record_bytes": simulation_size(v, sc, 1).result_bytes, "stable": m["stable"],
                      # VmHWM, the peak of this process's own memory: ru_maxrss keeps across exec the
                      # peak of the process that forked it (the test runner), which may be larger
                      "maxrss_kib": next(int(l.split()[1]) for l in open("/proc/self/status")
                                         if l.startswith("VmHWM:"))}))
""")


def test_a_1e5_s_run_with_a_coarse_record_stays_under_1_gib(tmp_path):
    import os

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-c", PEAK_SCRIPT], capture_output=True, text=True, timeout=300, env=env,
                       cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    peak = out["maxrss_kib"] * 1024  # ru_maxrss is in KiB on Linux
    print(f"\n1e5 s, {out['steps']:,} steps, {out['rows']:,} recorded in {out['seconds']:.1f} s: peak RSS "
          f"{peak / 2**20:.0f} MiB (the full record alone would be {out['full_record_bytes'] / 2**20:.0f} MiB)")
    assert out["steps"] == 2_000_000 and out["rows"] == 2001
    assert peak < 1 * GIB
    assert out["full_record_bytes"] > 0.5 * GIB  # what recording every step would have held


def test_a_huge_frequency_grid_is_refused_naming_n_omega():
    from rovlab.coupling.sizes import analysis_size, check_analysis_size

    with pytest.raises(InputError) as info:
        check_analysis_size(10**8, 6, 6)
    msg = str(info.value)
    assert re.search(r"the coupling analysis on 100,000,000 frequencies of a 6 x 6 plant \(100,000,000 x 6 x 6 x 16 "
                     r"bytes, x 12 .*\) needs about [0-9.]+ GiB of memory", msg), msg
    assert re.search(r"use fewer grid points \(--n-omega: [0-9,]+ or fewer fit here\)", msg)
    assert check_analysis_size(1000, 6, 6).response_bytes == 1000 * 36 * 16
    with pytest.raises(InputError, match="n_omega = True"):
        analysis_size(True, 6, 6)


def test_a_sweep_too_large_for_the_client_or_its_cases_is_refused(tmp_path):
    from rovlab.studies.sweep import load_sweep_spec
    from rovlab.studies.sweep.spec import check_cases

    p = tmp_path / "s.toml"
    p.write_text('controller = "pid"\n[monte_carlo]\nn = 1000\n"controller.Kp" = {uniform = [100, 200]}\n')
    spec = load_sweep_spec(p)
    with pytest.raises(InputError, match=r"s.toml: the summary of 1,000 cases \(about 32 KiB each in the client\) "
                                         r"needs about 31.2 MiB of memory.*run fewer cases"):
        check_cases(spec, available=10 * 2**20)
    p.write_text('controller = "pid"\n[grid]\n"scenario.duration" = [10.0, 1e7]\n')
    with pytest.raises(InputError) as info:
        load_sweep_spec(p)
    msg = str(info.value)
    assert msg.startswith(f'{p}: grid."scenario.duration": case c0001: simulating 1e+07 s at dt = 0.01 s'), msg
    assert "each case keeps every step of its run" in msg and "--record-every" not in msg


@pytest.mark.parametrize("seconds, steps", [(None, 1), (0.01, 1), (1.0, 100), (0.5, 50)])
def test_record_every_is_given_in_seconds_on_the_command_line(seconds, steps):
    from rovlab.cli.simulate import _record_steps

    assert _record_steps(seconds, 0.01) == steps


@pytest.mark.parametrize("seconds", [0.015, 0.004])
def test_a_record_interval_that_is_not_a_multiple_of_the_step_is_named(seconds):
    from rovlab.cli.simulate import _record_steps

    with pytest.raises(InputError, match=r"--record-every .*whole multiple of the step --dt 0\.01"):
        _record_steps(seconds, 0.01)


def test_the_library_analysis_refuses_a_huge_grid_before_allocating(rov):
    from rovlab.coupling.analysis import analyze_vehicle

    analyze_vehicle(rov, omega0=2.0, omega=np.logspace(-1, 1, 20))  # imports and caches, outside the count
    grid = np.broadcast_to(1.0, (10**9,))  # a billion frequencies that take 8 bytes
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(InputError) as info:
        analyze_vehicle(rov, omega0=2.0, omega=grid)
    took = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    msg = str(info.value)
    assert re.search(r"the coupling analysis on 1,000,000,000 frequencies of a 6 x 6 plant \(1,000,000,000 x 6 x 6 x "
                     r"16 bytes, x 12 .*\) needs about [0-9.]+ TiB of memory", msg), msg
    assert re.search(r"use fewer grid points \(a shorter omega grid: [0-9,]+ or fewer fit here\)", msg), msg
    assert peak < 20 * 2**20 and took < 5.0  # the plant's linearisation only: no response, no measures
    # the actuated plant is the controlled DOFs' (4 x 4 for the RRC ROV II)
    with pytest.raises(InputError, match=r"of a 4 x 4 plant"):
        analyze_vehicle(rov, plant="actuated", omega0=2.0, omega=grid, blocks=(2, 2))


@pytest.mark.parametrize("omega, culprit", [
    (np.array([[1.0, 2.0]]), r"omega must be a 1-D grid .* shape \(1, 2\)"),
    (np.array([1.0, -2.0]), r"omega must hold finite frequencies > 0"),
    (np.array([1.0, np.nan]), r"omega must hold finite frequencies > 0"),
])
def test_a_bad_library_grid_is_named(rov, omega, culprit):
    from rovlab.coupling.analysis import analyze_vehicle

    with pytest.raises(InputError, match=culprit):
        analyze_vehicle(rov, omega0=2.0, omega=omega)


def test_a_sweep_case_records_at_the_interval_its_spec_sets(tmp_path):
    # seconds, as `rovlab simulate --record-every`: the spec's for every case, or swept per case
    from rovlab.studies.sweep import load_sweep_spec
    from rovlab.studies.sweep.engine import run_case

    p = tmp_path / "s.toml"
    p.write_text('controller = "pid"\ncontroller_dt = 0.05\n[scenario_overrides]\nduration = 3.0\nrecord_every = 0.5\n'
                 '[grid]\n"scenario.record_every" = [0.1, 3.0]\n"controller.Kp" = [150]\n')
    spec = load_sweep_spec(p)
    assert spec.record_every == 0.5
    cases = spec.cases()
    for case, k in zip(cases, (10, 300)):
        rec = run_case(spec, case)
        assert rec["status"] == "ok", rec.get("error")
        assert rec["metrics"]["record_every"] == k and rec["metrics"]["record_interval"] == pytest.approx(k * 0.01)
    p.write_text(p.read_text().replace('"scenario.record_every" = [0.1, 3.0]\n', ""))
    spec = load_sweep_spec(p)
    assert spec.case_record_steps(spec.cases()[0].params, spec.base_scenario()) == 50
    assert run_case(spec, spec.cases()[0])["metrics"]["record_interval"] == pytest.approx(0.5)


def test_a_long_sweep_case_fits_with_a_coarse_record(tmp_path):
    from rovlab.studies.sweep import load_sweep_spec
    from rovlab.studies.sweep.spec import check_cases

    p = tmp_path / "long.toml"
    p.write_text('controller = "pid"\n[scenario_overrides]\nduration = 1e5\n[grid]\n"controller.Kp" = [150]\n')
    with pytest.raises(InputError) as info:
        load_sweep_spec(p)  # 1e7 steps, every one recorded: more than the machine has
    msg = str(info.value)
    assert "each case keeps every step of its run (record fewer with record_every = S in [scenario_overrides]" in msg
    p.write_text(p.read_text().replace("duration = 1e5\n", "duration = 1e5\nrecord_every = 10.0\n"))
    spec = load_sweep_spec(p)  # 1e4 samples: fits
    assert spec.case_record_steps({}, spec.base_scenario()) == 1000
    check_cases(spec)
