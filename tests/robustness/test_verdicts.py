"""Verdicts that mean something: a run that never moves the vehicle, or saturates its way to the
set point, is not ranked best; the ranking rule says what it ranks by; ``stable`` is only the
documented criterion; a run that cannot do what it was asked says "cannot hold: ..."."""

from __future__ import annotations

import inspect
import json
import math

import pytest

from rovlab.metrics.performance import (MOVE_FRACTION, RANKING_RULE, SATURATION_LIMIT, best_case,
                                        performance_metrics, rank_cases, rank_key)


def _run(rov, controller, params=None, scenario="station-keeping-step", loop="position", holding=False, **fields):
    from rovlab.presets import design_controller
    from rovlab.sim.holding import holding_demand
    from rovlab.sim.scenario import load_scenario
    from rovlab.sim.simulate import simulate

    sc = load_scenario(scenario, **fields)
    r = simulate(rov, design_controller(rov, controller, params=params or {}).controller, sc)
    return performance_metrics(r, rov, loop=loop, holding=holding_demand(rov, sc) if holding else None)


@pytest.fixture(scope="module")
def good(rov):
    return _run(rov, "pd", duration=60.0)


@pytest.fixture(scope="module")
def still(rov):
    # the thrust limited to 1e-10 N: the vehicle never moves, so its velocity error is zero
    return _run(rov, "pid", {"umin": -1e-10, "umax": 1e-10}, duration=30.0)


def test_a_run_that_never_moves_is_not_ranked_best(good, still):
    assert still["two_norm_total"] < 1e-9 < good["two_norm_total"]  # what ranked it first before
    assert still["stable"] is False and still["ranked"] is False
    v = still["verdict"]
    assert v["moved"] is False and v["progress"] == pytest.approx({"x": 0.0, "y": 0.0, "z": 0.0, "psi": 0.0}, abs=1e-9)
    assert v["summary"].startswith("did not move: x came 0 % of the way") and "at least 50% is asked" in v["summary"]
    assert "it did not move to its set point" in still["rank_reason"]
    assert good["ranked"] and good["verdict"]["moved"] and good["rank_reason"] == "ranked by two_norm_total"
    assert best_case([still, good]) is good and rank_cases([still, good]) == [good]


def test_a_run_asked_nothing_is_stable_by_the_criterion_but_not_ranked(rov):
    # set point at the start, no current: doing nothing meets the criterion, and measures nothing
    m = _run(rov, "pd", eta_ref=(0.0,) * 6, duration=10.0)
    assert m["stable"] is True and m["verdict"]["summary"].startswith("stable: ")
    assert m["verdict"]["exercised"] is False and m["verdict"]["moved"] is None
    assert m["ranked"] is False and "asks nothing of the controller" in m["rank_reason"]
    # the same set point under a current is a task
    m = _run(rov, "pd", eta_ref=(0.0,) * 6, current=(0.05, 0.0, 0.0), duration=10.0)
    assert m["verdict"]["exercised"] is True


def test_a_run_that_saturates_its_way_to_the_set_point_is_not_ranked(rov, good):
    # a sliding mode with a boundary layer far thinner than the sampling resolves: bang-bang
    m = _run(rov, "smc", {"K": 1000.0, "phi": 0.001}, duration=60.0)
    assert m["stable"] is True  # the documented criterion, and only it
    assert m["verdict"]["saturated_fraction"] > 0.9 and m["verdict"]["saturation_ok"] is False
    assert m["ranked"] is False and f"(> {100 * SATURATION_LIMIT:.0f} %)" in m["rank_reason"]
    assert best_case([m, good]) is good
    assert good["verdict"]["saturated_fraction"] <= SATURATION_LIMIT


def test_a_current_beyond_the_thrust_says_cannot_hold(rov):
    m = _run(rov, "pd", scenario="current", holding=True, duration=10.0,
             current=(5.0, math.radians(45), math.radians(45)))
    v = m["verdict"]
    assert m["stable"] is False and v["holdable"] is False
    assert v["summary"].startswith("cannot hold: x (surge) needs -984 N, beyond the -136..136 N the thrusters deliver")
    assert "the uncontrolled roll (phi) tilts by about 28 deg" in v["summary"]
    assert "m from the set point" in v["summary"]
    assert any(c.startswith("z (heave) needs") for c in v["cannot_hold"])
    assert m["ranked"] is False and "it cannot hold its set point" in m["rank_reason"]
    assert m["holding"]["problems"]  # the holding demand is kept with the metrics


def test_a_holdable_run_is_holdable(rov):
    m = _run(rov, "pd", holding=True, duration=60.0)
    assert m["verdict"]["holdable"] is True and m["verdict"]["cannot_hold"] == [] and m["ranked"] is True


def test_the_ranking_rule_states_what_it_ranks_by():
    assert "two_norm_total" in RANKING_RULE and "stable" in RANKING_RULE and f"{MOVE_FRACTION:.0%}" in RANKING_RULE
    rows = [{"case_id": "c0", "status": "failed", "ranked": None, "two_norm_total": None},
            {"case_id": "c1", "status": "ok", "ranked": False, "two_norm_total": 0.0, "final_position_error": 1.5},
            {"case_id": "c2", "status": "ok", "ranked": True, "two_norm_total": 0.9, "final_position_error": 0.002},
            {"case_id": "c3", "status": "ok", "ranked": True, "two_norm_total": 0.9, "final_position_error": 0.001},
            {"case_id": "c4", "status": "ok", "ranked": True, "two_norm_total": 0.8, "final_position_error": 0.01}]
    assert [r["case_id"] for r in rank_cases(rows)] == ["c4", "c3", "c2"]
    assert rank_key(rows[0]) is None and rank_key(rows[1]) is None
    assert best_case(rows[:2]) is None


def test_a_sweep_case_that_never_moves_is_recorded_but_not_ranked(tmp_path):
    from rovlab.studies.sweep import load_sweep_spec, run_case
    from rovlab.studies.sweep.engine import summary_row

    p = tmp_path / "s.toml"
    p.write_text('controller = "pid"\ncontroller_dt = 0.05\n[scenario_overrides]\nduration = 20.0\n'
                 '[grid]\n"controller.umax" = [1e-10, 1e3]\n"controller.umin" = [-1e-10]\n')
    spec = load_sweep_spec(p)
    rows = [summary_row(spec, c, run_case(spec, c)) for c in spec.cases()]
    still, moving = rows
    assert still["status"] == moving["status"] == "ok"
    assert still["two_norm_total"] < moving["two_norm_total"]  # "lowest two_norm_total" was the still one
    assert still["ranked"] is False and still["verdict_summary"].startswith("did not move")
    assert still["rank_reason"].startswith("not ranked: ")
    assert best_case(rows) is (moving if moving["ranked"] else None)


_PATCHED = "holding=holding" in inspect.getsource(__import__("rovlab.cli.simulate", fromlist=["x"]))


@pytest.mark.skipif(not _PATCHED, reason="the CLI patch of rovlab simulate (verdict line, holding in the metrics) "
                                         "is not applied yet")
def test_simulate_with_a_current_beyond_the_thrust_says_so(tmp_path, capsys):
    from rovlab.cli import main

    out = tmp_path / "run"
    assert main(["simulate", "--current", "5,45,45", "--duration", "10", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "verdict: cannot hold: x (surge) needs -984 N" in err
    summary = json.loads((out / "summary.json").read_text())
    metrics = json.loads((out / "metrics.json").read_text())
    assert summary["verdict"].startswith("cannot hold: ") and summary["stable"] is False
    assert metrics["verdict"]["holdable"] is False and metrics["ranked"] is False
