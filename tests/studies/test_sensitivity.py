"""The sensitivity study of the reconstructed values (`rovlab.studies.sensitivity`,
`rovlab.studies.reconstruction`): readings change what they name and nothing else, the registry
starts from the shipped file, the dependency map, the case files resume, and the stage end to end
on a small subset (the whole study runs in `rovlab reproduce --only sensitivity`)."""

from __future__ import annotations

import json
import sys
import tomllib

import numpy as np
import pytest

from rovlab.studies import parameters, reconstruction as rc, sensitivity as sens
from rovlab.studies.stage import StudyContext
from rovlab.studies.sweep.engine import FunctionSweep, run_sweep
from rovlab.studies.sweep.spec import Case
from rovlab.vehicles.spec import shipped_vehicle_path


@pytest.fixture(scope="module")
def entries(rov):
    return {e.name: e for e in rc.registry(rov)}


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c


def _toml_at(data, dotted):
    """The raw TOML value at a dotted path (list entries by index or by ``name``); None if absent."""
    cur = data
    for part in dotted.split("."):
        if isinstance(cur, list):
            cur = cur[int(part)] if part.isdigit() else next(e for e in cur if e.get("name") == part)
        elif part in cur:
            cur = cur[part]
        else:
            return None
    return cur


def _leaves(obj, prefix=""):
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out.update(_leaves(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(obj, list):
        out = {}
        for i, v in enumerate(obj):
            out.update(_leaves(v, f"{prefix}.{i}"))
        return out
    return {prefix: obj}


# ------------------------------------------------------------------------------ the registry
def test_registry_nominal_values_are_the_shipped_files(entries):
    raw = tomllib.loads(shipped_vehicle_path().read_text())
    vehicle = [e for e in entries.values() if e.kind == "vehicle"]
    assert len(vehicle) >= 12
    for e in vehicle:
        for path, value in e.changes(e.nominal).items():
            # EA is absent from the file (the schema computes E pi d^2 / 4): nominal None
            assert _toml_at(raw, path) == value, (e.name, path)
        assert e.provenance and not e.provenance.startswith("none"), e.name
    # the provenance is the file's own text
    assert entries["tether_EA"].provenance == raw["provenance"]["tether.EA"]
    assert entries["T34_height"].provenance == raw["provenance"]["thrusters"]
    # every value says why its range, and names only known headlines
    for e in entries.values():
        assert len(e.reason) > 40 and set(e.affects) <= set(rc.HEADLINES), e.name
        assert e.extremes(), e.name


def test_a_vehicle_reading_changes_the_fields_it_names_and_nothing_else(rov, entries):
    base = _leaves(rov.spec.model_dump(mode="json"))
    for e in (x for x in entries.values() if x.kind == "vehicle"):
        targets = [rc._index_path(rov.spec, p) for p in e.target]
        for label, _ in e.extremes():
            if label in e.not_evaluable:
                continue
            v, design, scenario = sens.reading_inputs(rov, e, label)
            assert not design and not scenario
            new = _leaves(v.spec.model_dump(mode="json"))
            changed = {k for k in set(base) | set(new) if base.get(k) != new.get(k)}
            assert changed, (e.name, label)
            assert all(any(k == t or k.startswith(t + ".") for t in targets) for k in changed), (e.name, label, changed)
            assert all(any(k == t or k.startswith(t + ".") for k in changed) for t in targets), (e.name, label)
            # still the papers' vehicle: the RRC ROV II study's values apply
            assert v.reading_of == rov.sha256 and parameters.is_paper_vehicle(v)


def test_the_buoyant_cable_is_recorded_not_evaluable(rov, entries):
    from rovlab.errors import VehicleFileError

    e = entries["tether_weight"]
    assert e.low == pytest.approx(-0.546, abs=2e-3) and "low" in e.not_evaluable
    with pytest.raises(VehicleFileError):
        rov.with_fields(e.changes(e.low))
    cases = sens.build_cases([e], ["table2"])
    assert [c.params["value"] for c in cases] == ["nominal"]


def test_design_and_scenario_readings(rov, entries):
    _, design, scenario = sens.reading_inputs(rov, entries["pd_gains"], "high")
    assert not scenario
    assert design == {"pd": {"Kp": [2 * k for k in parameters.RRC_VALUES["pd"]["Kp"]],
                             "Kd": [2 * k for k in parameters.RRC_VALUES["pd"]["Kd"]]}}
    v, design, scenario = sens.reading_inputs(rov, entries["table2_drift"], "20 m in x only")
    assert v is rov and not design and scenario == {"table2.drift": (20.0, 0.0)}
    _, design, _ = sens.reading_inputs(rov, entries["outer_pd"], "printed")
    assert design["mpc"] == {"Kp": 50.0, "Kd": 50.0} and set(design) == {"pd-hinf", "pd-lqg-ltr", "mpc"}


def test_a_design_reading_reaches_the_study_without_touching_the_study_values(rov):
    # a reading is passed as params; the RRC ROV II study's values are never modified
    before = json.dumps(parameters.RRC_VALUES, sort_keys=True, default=str)
    hi = sens.evaluate("hinf", rov, {"pd-hinf": {"bandwidth": 2.0}}, quick=True)
    nominal = sens.evaluate("hinf", rov, quick=True)
    assert hi["gamma"] != pytest.approx(nominal["gamma"], rel=1e-3)
    assert json.dumps(parameters.RRC_VALUES, sort_keys=True, default=str) == before


# ------------------------------------------------------------------------------ the dependency map
def test_the_dependency_map_is_respected(rov, entries):
    # the MPC's rate bound reaches no strip-theory case, and strip theory ignores it anyway
    cases = sens.build_cases([entries["rate_limit"]], list(rc.EVALUATIONS))
    evs = {c.params["evaluation"] for c in cases if c.params["value"] == "rate_limit"}
    assert evs == {"table1", "gain_sweep"}
    _, design, _ = sens.reading_inputs(rov, entries["rate_limit"], "high")
    assert sens.evaluate("strip_theory", rov, design) == sens.evaluate("strip_theory", rov)
    # the DC motor's constants reach nothing: no case at all
    assert [c.params["value"] for c in sens.build_cases([entries["motor_J_m"]], list(rc.EVALUATIONS))] \
        == ["nominal"] * len(rc.EVALUATIONS)
    # the inclined pair's height moves what depends on the geometry
    e = entries["T34_height"]
    nominal = sens.evaluate("current_limits", rov, quick=True)
    for label in ("low", "high"):
        v, _, _ = sens.reading_inputs(rov, e, label)
        moved = sens.evaluate("current_limits", v, quick=True)
        for part in ("stability", "station_keeping"):
            assert moved[part]["speed"] != pytest.approx(nominal[part]["speed"], rel=1e-3), (label, part)
        hv = sens.headline_value("dominance_000", sens.evaluate("coupling", v, quick=True))
        assert hv["numbers"]["unscaled_row"] != pytest.approx(
            sens.headline_value("dominance_000", sens.evaluate("coupling", rov, quick=True))["numbers"]["unscaled_row"],
            rel=1e-6)
        # ... but not the strip-theory sum, which reads only the components
        assert sens.evaluate("strip_theory", v) == sens.evaluate("strip_theory", rov)


def test_a_table2_reading_reaches_the_run_and_is_undone(rov):
    from rovlab.studies import paper001

    before = (paper001.TABLE2_DRIFT, paper001.TABLE2_SETPOINT, paper001.TABLE2_UNCERTAINTY)
    nominal = sens.evaluate("table2", rov, quick=True)
    still = sens.evaluate("table2", rov, scenario={"table2.drift": (0.0, 0.0)}, quick=True)
    assert still["std_pose"]["PD"]["y"] < 0.5 * nominal["std_pose"]["PD"]["y"]
    assert (paper001.TABLE2_DRIFT, paper001.TABLE2_SETPOINT, paper001.TABLE2_UNCERTAINTY) == before


def test_headline_conclusions_compare_categories():
    raw = {"ranking": {"two_norm": ["Fuzzy", "MPC", "PID"], "inf_norm": ["MPC", "PID", "Fuzzy"]},
           "controllers": {"Fuzzy": {"two_norm_total": 1.0, "inf_norm_total": 3.0},
                           "MPC": {"two_norm_total": 1.5, "inf_norm_total": 1.0},
                           "PID": {"two_norm_total": 2.0, "inf_norm_total": 2.0}}}
    two = sens.headline_value("table1_two_norm", raw)
    inf = sens.headline_value("table1_inf_norm", raw)
    assert two["conclusion"] == "Fuzzy first" and two["numbers"]["mpc_over_best_rival"] == pytest.approx(1.5)
    assert inf["conclusion"] == "MPC first" and inf["numbers"]["mpc_over_best_rival"] == pytest.approx(0.5)
    assert sens.PAPER_CLAIMS["table1_inf_norm"][1](inf) and not sens.PAPER_CLAIMS["table1_two_norm"][1](two)


# ------------------------------------------------------------------------------ cases on dask
def _counted(*, calls_dir, x):
    """A case function that leaves one file per call, so a test can count the calls."""
    import os
    import pathlib

    pathlib.Path(calls_dir, f"{x}-{os.getpid()}-{os.urandom(4).hex()}").touch()
    return {"square": x * x}


def test_an_interrupted_study_resumes_without_recomputing(tmp_path, cluster):
    import cloudpickle

    # the workers do not import the test module: send the function by value
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    calls = tmp_path / "calls"
    calls.mkdir()
    cases = tuple(Case(f"x{i}", {"x": i}) for i in range(8))
    sweep = FunctionSweep("test", _counted, cases, fixed={"calls_dir": str(calls)}, identity={"v": 1})
    out = tmp_path / "out"

    class Stop(Exception):
        pass

    def stop_after_three(done, total):
        if done >= 3:
            raise Stop

    with pytest.raises(Stop):
        run_sweep(sweep, out, scheduler=cluster.scheduler_address, batch_seconds=0, progress=stop_after_three)
    written = {p.stem: p.read_bytes() for p in (out / "cases").glob("*.json")}
    assert len(written) >= 3
    s = run_sweep(sweep, out, scheduler=cluster.scheduler_address, batch_seconds=0)
    assert (s.n_cases, s.n_ok, s.n_skipped) == (8, 8, len(written))
    for cid, text in written.items():
        # the case files already there are not rewritten, and their function ran once
        assert (out / "cases" / f"{cid}.json").read_bytes() == text
        assert len(list(calls.glob(f"{cid[1:]}-*"))) == 1
    rec = json.loads((out / "cases" / "x7.json").read_text())
    assert rec["status"] == "ok" and rec["result"] == {"square": 49}
    # another identity is another study: the folder refuses it
    from rovlab.errors import InputError

    with pytest.raises(InputError, match="different spec"):
        run_sweep(FunctionSweep("test", _counted, cases, fixed={"calls_dir": str(calls)}, identity={"v": 2}),
                  out, scheduler=cluster.scheduler_address)
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


# ------------------------------------------------------------------------------ the stage
def test_the_stage_on_a_subset_and_its_resume(rov, tmp_path, cluster):
    figures = tmp_path / "report" / "figures"
    figures.mkdir(parents=True)
    ctx = StudyContext(vehicle=rov, figures=figures, quick=True, paper_vehicle=True)
    kw = dict(values=["strip_theory_about", "T34_height", "rate_limit"],
              headlines=["added_mass", "edmunds_001", "station_keeping_limit"],
              scheduler=cluster.scheduler_address)
    out = sens.run_sensitivity(ctx, **kw)
    r = out.results["reconstruction_sensitivity"]
    assert set(r["values"]) == set(kw["values"])
    assert r["values"]["T34_height"]["low"] == -0.1 and "floats" in r["values"]["T34_height"]["reason"]
    hl = r["headlines"]
    # the strip-theory sum depends on the point it is taken about, not on the thruster height
    assert set(hl["added_mass"]["variants"]) == {"strip_theory_about"}
    assert hl["added_mass"]["verdict"] == "hinges on strip_theory_about"
    assert hl["added_mass"]["variants"]["strip_theory_about"]["body_origin"]["numbers"]["N_rdot"] > 7.0
    # the station-keeping limit moves with the inclined pair's height; the rate bound is not read
    sk = hl["station_keeping_limit"]
    assert set(sk["variants"]) == {"T34_height"}
    nom = sk["nominal"]["numbers"]["speed"]
    assert all(row["numbers"]["speed"] != pytest.approx(nom, rel=1e-3) for row in sk["variants"]["T34_height"].values())
    assert sk["verdict"] == "robust" and sk["largest_move"]["value"] == "T34_height"
    assert len(r["conclusions"]) == 3 and all(("robust" in x) or ("hinges on" in x) for x in r["conclusions"])
    # cost measured, one case file per evaluation and reading
    assert r["cost"]["cases"] == len(list((tmp_path / "report" / "sensitivity-quick" / "cases").glob("*.json")))
    assert r["cost"]["cases_resumed"] == 0
    # a tornado per numeric headline, saved
    stems = [s for s, _ in out.figures]
    assert "sensitivity_added_mass" in stems and "sensitivity_station_keeping_limit" in stems
    assert all((figures / f"{s}.png").is_file() for s in stems)
    assert {"sensitivity_values", "sensitivity_headlines", "sensitivity_conclusions"} <= set(out.tables)
    assert out.comparisons and out.text
    json.dumps(out.results, allow_nan=False)  # results.json takes it as it is
    # rerun: every case is read back, nothing recomputed, the same conclusions
    again = sens.run_sensitivity(ctx, **kw).results["reconstruction_sensitivity"]
    assert again["cost"]["cases_resumed"] == again["cost"]["cases"]
    assert again["conclusions"] == r["conclusions"]


def test_the_stage_on_another_vehicle_moves_nothing(tmp_path):
    from rovlab.model.vehicle import Vehicle

    v = Vehicle.from_file("bluerov2_heavy")
    out = sens.STAGES[0].run(StudyContext(vehicle=v, figures=tmp_path, quick=True, paper_vehicle=False))
    assert out.results == {"reconstruction_sensitivity": None} and "not the papers' vehicle" in out.text
    assert sens.STAGES[0].key == "sensitivity"


def test_the_tornado_draws_every_reading():
    from matplotlib.figure import Figure

    from rovlab.plot.tornado import plot_tornado

    rows = [{"label": "a [1; 0.5 .. 2]", "ends": [{"reading": "low", "shown": "0.5", "number": 0.8, "note": None},
                                                  {"reading": "high", "shown": "2", "number": 1.5, "note": None}]},
            {"label": "b [x; y]", "ends": [{"reading": "y", "shown": "y", "number": None, "note": "fails"}]}]
    fig = plot_tornado(rows, 1.0, title="t", xlabel="x", reference=1.2, reference_label="flips")
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert len(ax.patches) == 2
    texts = [t.get_text() for t in ax.texts]
    assert any("fails" in t for t in texts) and any("high (2): 1.5" in t for t in texts)
    # the failed row sorts to the top
    ys = {t.get_text(): y for t, y in zip(ax.get_yticklabels(), ax.get_yticks())}
    assert ys["b [x; y]"] > ys["a [1; 0.5 .. 2]"]
    assert np.isfinite(ax.get_xlim()).all()
