"""Which conclusions survive the reconstruction: each headline result against each value the papers lost.

The reproduction of paper 001 (the RRC ROV II's model, Edmunds scaling, cascaded H-infinity
control, Table 2) and paper 000 (coupling at 10 rad/s, decentralized MPC, Table 1, the current
sweep of Fig. 14, the gain sweeps of Figs 19-22) rests on some twenty values the print lost or left
open (`rovlab.studies.reconstruction.registry`).  This study moves each value over its plausible
range, one at a time, and measures every headline result whose computation reads it (the
registry's dependency map): for a number, its value at each extreme beside the nominal one (a
tornado per numeric headline); for a category (a pairing, a ranking), "same as nominal" or the new
one; and for each conclusion a verdict: *robust*, or *hinges on* the named value, with the reading
that breaks it.

Each evaluation is a case of a `rovlab.studies.sweep.engine.FunctionSweep` on dask.distributed
(a LocalCluster of two worker processes): one JSON file per case, written atomically, so an
interrupted study resumes where it stopped.  A case is one computation (`EVALUATIONS`: the strip-
theory sum, the coupling analysis at 2 and 10 rad/s, the H-infinity design, Table 1's runs, the
current limits, Table 2's runs, the MPC gain sweep) on one reading of one value; every headline
of that computation is read from its result.

The evaluators use library functions, not the report's stages: `rovlab.model.strip_theory`,
`rovlab.studies.parameters.coupling_analysis`, `rovlab.presets.design_controller`,
`rovlab.studies.paper000.table1_norms`, `rovlab.studies.paper001.table2_reading`,
`rovlab.studies.robust.current_limits`, and the gain sweeps' own values
(`rovlab.studies.paper000.sweep_values`); a design reading reaches them as ``params`` ({controller:
overrides of the study's values}), a scenario reading as their keywords.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import re
import time
from functools import lru_cache, partial

import numpy as np

# a one-at-a-time sweep moving the MPC's two-norm by this factor makes it "quite sensitive" (paper
# 000's conclusion on Figs 19-22): the report's own rule
from rovlab.studies.paper000 import SENSITIVE as GAIN_SWEEP_FACTOR
from rovlab.studies.reconstruction import EVALUATIONS, HEADLINES, registry
from rovlab.studies.stage import Stage, StageOutput, StudyContext, comparison_row, stage_figure

__all__ = ["STAGES", "run", "run_sensitivity", "evaluate", "headline_value", "reading_inputs",
           "evaluate_case", "build_cases", "analyse"]

log = logging.getLogger("rovlab")

#: the paper's ~3 m/s of current (paper 000 Fig. 14): which side of it a limit lies is the conclusion
PAPER_CURRENT_LIMIT = 3.0
#: a printed added-mass entry is reproduced when strip theory is within this share of it
ADDED_MASS_TOL = 0.01
#: durations (s) of the runs: (full, quick), as the report's stages use them
DURATIONS = {"table1": (60.0, 20.0), "table2": (100.0, 20.0), "gain_sweep": (60.0, 15.0)}
#: worker processes of the local cluster (the report's machines have two cores)
WORKERS = 2


# ------------------------------------------------------------------------------ readings
def _scaled(base, factor):
    if isinstance(base, (list, tuple, np.ndarray)):
        return [float(factor) * float(x) for x in base]
    return float(factor) * float(base)


def reading_inputs(vehicle, entry, label: str):
    """What reading ``label`` of registry entry ``entry`` changes: ``(vehicle, design, scenario)``.

    Parameters
    ----------
    vehicle : Vehicle
        The papers' vehicle.
    entry : rovlab.studies.reconstruction.Reconstructed
    label : "nominal", "low", "high" or a discrete reading's label

    Returns
    -------
    vehicle : the vehicle, or its reading (`Vehicle.with_fields`) for a vehicle entry
    design : {controller: {parameter: value}} overrides of the study's values
    scenario : {"run.field": value} overrides of a study run
    """
    from rovlab.studies.parameters import PAPER000_OMEGA0, study_parameters

    value = entry.setting(label)
    if label == "nominal":
        return vehicle, {}, {}
    if entry.kind == "vehicle":
        return vehicle.with_fields(entry.changes(value)), {}, {}
    if entry.kind == "scenario":
        return vehicle, {}, {t: value for t in entry.target}
    design: dict = {}
    for path, v in entry.changes(value).items():
        name, _, param = path.partition(".")
        if entry.scale:
            base = study_parameters(vehicle, name, PAPER000_OMEGA0).get(param)
            if base is None:
                raise KeyError(f"{entry.name}: the study has no value of {name}.{param} to scale")
            v = _scaled(base, value)
        design.setdefault(name, {})[param] = v
    return vehicle, design, {}


# ------------------------------------------------------------------------------ evaluations
def _strip_theory(vehicle, design, scenario, quick):
    """Paper 001 sec 3.2 a, eq 18: strip theory over the vehicle file's cylinders."""
    from rovlab.model.strip_theory import CylinderComponent, paper_comparison, strip_theory_added_mass

    spec = vehicle.spec
    comps = [CylinderComponent.from_spec(c) for c in (spec.added_mass.components or ())]
    res = strip_theory_added_mass(comps, rho=spec.environment.water_density, about=spec.added_mass.strip_theory_about)
    rows = paper_comparison(res)
    return {"strip_theory": {r["coefficient"]: float(r["rovlab"]) for r in rows},
            "paper": {r["coefficient"]: float(r["paper"]) for r in rows}, "about": res.about}


def _edmunds(an):
    sc = an.scalings["edmunds"]
    outs, ins = sc.scaled_labels()
    return {"output_order": list(outs), "input_order": list(ins),
            "blocks": [list(b) for b in sc.block_labels()],
            "pairs": [f"{o}<-{i}" for o, i in zip(outs, ins)]}


def _coupling(vehicle, design, scenario, quick):
    """The papers' coupling analysis of the tau_c plant: Edmunds at paper 001's 2 rad/s (sec 5,
    Figs 13-14) and paper 000's 10 rad/s with its dominance two-norms."""
    from rovlab.coupling.frequency import frequency_grid
    from rovlab.studies.parameters import PAPER000_OMEGA0, PAPER001_OMEGA0, coupling_analysis

    omega = frequency_grid(n=200) if quick else None
    out = {}
    an, _ = coupling_analysis(vehicle, PAPER001_OMEGA0, omega)
    d = an.to_dict()
    fr = d.get("frequency", {}).get("block_offdiagonal_gain", {})
    out["2"] = {**_edmunds(an), "block_offdiagonal_before": float(np.max(fr["before"])) if fr else None,
                "block_offdiagonal_after": float(np.max(fr["after"])) if fr else None}
    an, _ = coupling_analysis(vehicle, PAPER000_OMEGA0, omega)
    d = an.to_dict()
    dom = {k: {n: float(d[k][n]) for n in ("row_2norm", "col_2norm")}
           for k in ("unscaled", "edmunds", "one_norm", "perron_frobenius") if isinstance(d.get(k), dict)}
    out["10"] = {**_edmunds(an), "dominance": dom}
    return out


def _hinf(vehicle, design, scenario, quick):
    """Paper 001 sec 7: the H-infinity inner loop designed on the Edmunds-scaled plant."""
    from rovlab.presets import design_controller
    from rovlab.studies.parameters import PAPER001_OMEGA0, study_parameters

    vd = design_controller(vehicle, "pd-hinf", params=study_parameters(vehicle, "pd-hinf", PAPER001_OMEGA0,
                                                                       **design.get("pd-hinf", {})))
    d = vd.design.inner
    return {"gamma": float(d.gamma_), "gamma_opt": float(d.gamma_opt_), "order_full": int(d.order_),
            "order_reduced": int(d.reduced_K_.nstates), "closed_loop_hinf_norm": float(d.closed_loop_hinf_norm_),
            "robust_stability_margin": float(d.robust_stability_margin_)}


def _table1(vehicle, design, scenario, quick):
    """Paper 000 Table 1: each controller on the station-keeping step under current."""
    from rovlab.sim.scenario import PRESETS

    from rovlab.studies.paper000 import table1_norms

    kw = {"duration": DURATIONS["table1"][quick], "params": design}
    if "table1.current_speed" in scenario:
        _, a, b = PRESETS["current"]["current"]
        kw["current"] = (float(scenario["table1.current_speed"]), math.degrees(a), math.degrees(b))
    res = table1_norms(vehicle, **kw)
    keep = ("two_norm_total", "inf_norm_total", "saturated_fraction", "final_position_error",
            "relative_steady_state_error", "stable")
    return {"ranking": res["ranking"], "scenario": res.get("scenario"),
            "controllers": {k: {f: c.get(f) for f in keep} for k, c in res["controllers"].items()}}


#: Table 2 run fields a scenario reading may set (keywords of `table2_reading`)
_TABLE2_FIELDS = ("setpoint", "drift", "uncertainty")


def _table2(vehicle, design, scenario, quick):
    """Paper 001 sec 8, Table 2: PD-H-infinity, PD-LQG/LTR and PD under tether drift and model error."""
    from rovlab.studies.paper001 import table2_reading

    kw = {"duration": DURATIONS["table2"][quick], "seed": int(scenario.get("table2.seed", 0)), "params": design}
    for f in _TABLE2_FIELDS:
        if f"table2.{f}" in scenario:
            v = scenario[f"table2.{f}"]
            kw[f] = dict(v) if isinstance(v, dict) else tuple(v)
    res = table2_reading(vehicle, scenario.get("table2.reading", "feasible"), **kw)
    return {k: res[k] for k in ("std_pose", "ranking", "saturated_fraction", "stable", "assumed") if k in res}


def _current_limits(vehicle, design, scenario, quick):
    """Paper 000 Fig. 14: the current speeds of the robust-stability and the station-keeping limit."""
    from rovlab.studies.parameters import PAPER000_OMEGA0, study_parameters

    from rovlab.studies.robust import current_limits, input_uncertainty_weight

    params = study_parameters(vehicle, "mpc-velocity", PAPER000_OMEGA0, **design.get("mpc-velocity", {}))
    r0 = design.get("robust", {}).get("input_uncertainty_weight.r0")
    # the weight on the velocity MPC's plant inputs: the RRC ROV II's are its thrust demands
    W_I = None if r0 is None else input_uncertainty_weight(r0=float(r0), n=vehicle.n_thrusters)
    res = current_limits(vehicle, params=params, quick=quick, W_I=W_I)
    return json.loads(json.dumps(res, default=_json_default))


def _gain_sweep(vehicle, design, scenario, quick):
    """Paper 000 Figs 19-22: the MPC's two-norm against each of its parameters, one at a time.

    The values are those of the report's sweep (`rovlab.studies.paper000`: multiples of the base
    design's p, Tp, R, alpha and N by value), run here in one process: a case of the sensitivity
    study is one whole sweep on one reading.
    """
    from rovlab.errors import RovlabError
    from rovlab.metrics.performance import performance_metrics
    from rovlab.presets import design_controller
    from rovlab.sim.scenario import load_scenario
    from rovlab.sim.simulate import simulate
    from rovlab.studies import paper000

    over = {"duration": DURATIONS["gain_sweep"][quick], "nu_ref": tuple(paper000.velocity_setpoint(vehicle))}
    if "table1.current_speed" in scenario:
        from rovlab.sim.scenario import PRESETS

        _, a, b = PRESETS["current"]["current"]
        over["current"] = (float(scenario["table1.current_speed"]), a, b)
    sc = load_scenario("current", **over)
    per = {}
    values, fixed = paper000.sweep_values(vehicle, "mpc-velocity", None, quick, design.get("mpc-velocity"))
    for k, vs in values.items():
        pts = []
        for shown, g in vs:
            try:
                c = design_controller(vehicle, "mpc-velocity", params={**fixed, k: g}, dt=sc.controller_dt)
                r = simulate(vehicle, c.controller, sc)
                m = performance_metrics(r, vehicle, loop="velocity")
                pts.append({"value": shown, "two_norm": float(sum(m["two_norm"].values())),
                            "stable": bool(m["stable"])})
            except RovlabError as exc:
                pts.append({"value": shown, "two_norm": None, "stable": False, "error": str(exc)})
        per[k] = pts
    spread = {}
    for k, pts in per.items():
        ok = [p["two_norm"] for p in pts if p["two_norm"] is not None and p["stable"]]
        if len(ok) >= 2 and min(ok) > 0:
            spread[k] = max(ok) / min(ok)
    worst = max(spread, key=spread.get) if spread else None
    return {"sweeps": per, "spread": spread, "most_sensitive": worst,
            "largest_ratio": spread[worst] if worst else None}


_EVALUATORS = {"strip_theory": _strip_theory, "coupling": _coupling, "hinf": _hinf, "table1": _table1,
               "table2": _table2, "current_limits": _current_limits, "gain_sweep": _gain_sweep}


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def evaluate(evaluation: str, vehicle, design: dict | None = None, scenario: dict | None = None, *,
             quick: bool = False) -> dict:
    """One computation behind the headlines on one reading (JSON-ready).

    Parameters
    ----------
    evaluation : one of `rovlab.studies.reconstruction.EVALUATIONS`
    vehicle : Vehicle (the papers' vehicle or a reading of it)
    design : {controller: {parameter: value}} overrides of the RRC ROV II study's values
    scenario : {"run.field": value} overrides of the studies' runs
    quick : shorter runs, a coarser frequency grid (the report's --quick)

    Returns
    -------
    dict : the raw result; `headline_value` reads each headline from it.

    Raises
    ------
    KeyError : an unknown evaluation; RuntimeError : its study function does not exist yet;
    RovlabError : the computation fails on this reading (a design that does not exist, ...).
    """
    if evaluation not in _EVALUATORS:
        raise KeyError(f"evaluation {evaluation!r}: one of {', '.join(EVALUATIONS)}")
    return _EVALUATORS[evaluation](vehicle, design or {}, scenario or {}, bool(quick))


# ------------------------------------------------------------------------------ headlines
def _blocks_key(e):
    """Blocks as sets of pairs: the order inside a block does not change the decentralized design."""
    pairs = dict(p.split("<-") for p in e["pairs"])
    return " | ".join(sorted("{" + ", ".join(sorted(f"{o}<-{pairs[o]}" for o in b)) + "}" for b in e["blocks"]))


def _blocks_shown(e):
    return " | ".join(" ".join(b) for b in e["blocks"])


def _ratio_to_best_other(totals: dict, who: str):
    others = [v for k, v in totals.items() if k != who and v is not None]
    if totals.get(who) is None or not others or min(others) <= 0:
        return None
    return totals[who] / min(others)


def _side(speed):
    return (f"below the paper's {PAPER_CURRENT_LIMIT:g} m/s" if speed < PAPER_CURRENT_LIMIT else
            f"at or above the paper's {PAPER_CURRENT_LIMIT:g} m/s")


#: numeric metrics of each headline (the first is its tornado's), with their axis labels
METRICS = {
    "added_mass": (("N_rdot", "strip-theory |N_rdot| (kg m^2)"), ("Y_vdot", "strip-theory |Y_vdot| (kg)")),
    "edmunds_001": (("block_offdiagonal_after", "largest off-diagonal block gain after Edmunds at 2 rad/s"),),
    "edmunds_000": (),
    "dominance_000": (("edmunds_row", "Edmunds row dominance two-norm"),
                      ("perron_frobenius_row", "Perron-Frobenius row dominance two-norm")),
    "hinf": (("gamma", "H-infinity gamma"),),
    "table1_two_norm": (("mpc_over_best_rival", "MPC two-norm / best rival's"),),
    "table1_inf_norm": (("mpc_over_best_rival", "MPC infinity norm / best rival's"),),
    "table2": (("pd_hinf_over_best_other", "PD-Hinf position spread / best other's"),),
    "stability_limit": (("speed", "robust-stability limit (m/s)"),),
    "station_keeping_limit": (("speed", "station-keeping limit at heading 0 (m/s)"),
                              ("best_heading_speed", "station-keeping limit at the best heading (m/s)")),
    "gain_sweep": (("largest_ratio", "largest max/min two-norm ratio of an MPC sweep"),),
}
#: the line on a numeric headline's tornado where its conclusion (or the paper's claim) turns
THRESHOLDS = {"table1_two_norm": (1.0, "MPC = the best rival"), "table1_inf_norm": (1.0, "MPC = the best rival"),
              "table2": (1.0, "PD-Hinf = the best other"), "hinf": (1.0, "gamma = 1"),
              "stability_limit": (PAPER_CURRENT_LIMIT, "the paper's ~3 m/s"),
              "station_keeping_limit": (PAPER_CURRENT_LIMIT, "the paper's ~3 m/s"),
              "gain_sweep": (GAIN_SWEEP_FACTOR, f"a factor {GAIN_SWEEP_FACTOR:g} ('quite sensitive')")}


def _block_sets(e):
    return sorted(sorted(b) for b in e)


#: the papers' own claims, tested on a headline's value (None: the paper prints nothing testable)
PAPER_CLAIMS = {
    "edmunds_001": ("blocks {p, v, q} | {u, r, w}",
                    lambda hv: _block_sets(hv["blocks"]) == _block_sets([["p", "v", "q"], ["u", "r", "w"]])),
    "edmunds_000": ("blocks {u, q, w} | {r, v, p}",
                    lambda hv: _block_sets(hv["blocks"]) == _block_sets([["u", "q", "w"], ["r", "v", "p"]])),
    "dominance_000": ("Edmunds = one-norm; Perron-Frobenius row < Edmunds row < unscaled row",
                      lambda hv: hv["conclusion"] == "Edmunds = one-norm; Perron-Frobenius row < Edmunds row; "
                                                     "Edmunds row < unscaled row"),
    "table1_two_norm": ("MPC first", lambda hv: hv["ranking"][0] == "MPC"),
    "table1_inf_norm": ("MPC first", lambda hv: hv["ranking"][0] == "MPC"),
    "table2": ("PD-Hinf first", lambda hv: hv["ranking"][0] == "PD-Hinf"),
    "stability_limit": ("about 3 m/s (2..4)", lambda hv: hv["numbers"]["speed"] is not None
                        and abs(hv["numbers"]["speed"] - PAPER_CURRENT_LIMIT) <= 1.0),
    "station_keeping_limit": ("holds station at 2 m/s or more", lambda hv: (hv["numbers"]["speed"] or 0.0) >= 2.0),
    "gain_sweep": ("quite sensitive (a factor 2 or more over a sweep)",
                   lambda hv: (hv["numbers"]["largest_ratio"] or 0.0) >= GAIN_SWEEP_FACTOR),
}


def headline_value(key: str, raw: dict) -> dict:
    """A headline read from its evaluation's result.

    Returns
    -------
    dict : ``numbers`` {metric: value} (`METRICS`), ``category`` (the categorical value in words:
        a pairing, a ranking) and ``conclusion`` (what the comparison with the nominal reading
        tests: equal ``conclusion`` strings mean the conclusion holds), ``detail`` (more numbers).
    """
    if key == "added_mass":
        st, pp = raw["strip_theory"], raw["paper"]
        hit = [c for c in st if pp.get(c) and abs(st[c] - pp[c]) <= ADDED_MASS_TOL * abs(pp[c])]
        txt = (", ".join(hit) if hit else "none") + f" within {100 * ADDED_MASS_TOL:g} % of the print"
        return {"numbers": {"N_rdot": st["N_rdot"], "Y_vdot": st["Y_vdot"]}, "category": txt, "conclusion": txt,
                "detail": st}
    if key in ("edmunds_001", "edmunds_000"):
        e = raw["2" if key == "edmunds_001" else "10"]
        nums = {"block_offdiagonal_after": e["block_offdiagonal_after"]} if key == "edmunds_001" else {}
        return {"numbers": nums, "category": _blocks_shown(e), "conclusion": _blocks_key(e),
                "blocks": e["blocks"], "detail": {"pairs": e["pairs"]}}
    if key == "dominance_000":
        dom = raw["10"]["dominance"]
        nums = {f"{k}_{n[:3]}": v[n] for k, v in dom.items() for n in ("row_2norm", "col_2norm")}
        ed, on, pf = dom.get("edmunds"), dom.get("one_norm"), dom.get("perron_frobenius")
        parts = []
        if ed and on:
            same = all(math.isclose(ed[n], on[n], rel_tol=1e-6) for n in ed)
            parts.append("Edmunds = one-norm" if same else "Edmunds != one-norm")
        if ed and pf:
            parts.append("Perron-Frobenius row " + ("<" if pf["row_2norm"] < ed["row_2norm"] else ">=") + " Edmunds row")
        un = dom.get("unscaled")
        if un and ed:
            parts.append("Edmunds row " + ("<" if ed["row_2norm"] < un["row_2norm"] else ">=") + " unscaled row")
        txt = "; ".join(parts)
        return {"numbers": nums, "category": txt, "conclusion": txt, "detail": dom}
    if key == "hinf":
        txt = (f"order {raw['order_full']} -> {raw['order_reduced']}, gamma "
               + ("< 1" if raw["gamma"] < 1.0 else ">= 1"))
        return {"numbers": {"gamma": raw["gamma"]}, "category": txt, "conclusion": txt, "detail": raw}
    if key in ("table1_two_norm", "table1_inf_norm"):
        norm = key.removeprefix("table1_")
        rank = raw["ranking"][norm]
        tot = {k: c[f"{norm}_total"] for k, c in raw["controllers"].items()}
        return {"numbers": {"mpc_over_best_rival": _ratio_to_best_other(tot, "MPC")},
                "category": " < ".join(rank), "conclusion": f"{rank[0]} first", "ranking": rank,
                "detail": tot}
    if key == "table2":
        rank = raw["ranking"]
        spread = {k: float(np.linalg.norm([s[a] for a in "xyz"])) for k, s in raw["std_pose"].items()}
        return {"numbers": {"pd_hinf_over_best_other": _ratio_to_best_other(spread, "PD-Hinf")},
                "category": " < ".join(rank), "conclusion": f"{rank[0]} first", "ranking": rank,
                "detail": spread}
    if key == "stability_limit":
        part = raw["stability"]
        s, cause = part.get("speed"), part.get("cause") or "none"
        # the limit's side of the paper's 3 m/s and what fails there (the loop goes unstable, or
        # only its robust-stability margin is lost)
        return {"numbers": {"speed": s}, "category": cause,
                "conclusion": (_side(s) if s is not None else "no limit found") + f"; fails by: {cause}",
                "detail": part}
    if key == "station_keeping_limit":
        part = raw["station_keeping"]
        s = part.get("speed")
        binding = raw.get("binding", "")
        return {"numbers": {"speed": s, "best_heading_speed": part.get("best_heading_speed")},
                "category": part.get("cause") or "",
                "conclusion": (_side(s) if s is not None else "no limit found") + f"; {binding} binds first",
                "detail": part}
    if key == "gain_sweep":
        w, ratio = raw.get("most_sensitive"), raw.get("largest_ratio")
        txt = f"most sensitive to {w}" if w else "no parameter with two settled runs"
        # what the paper's "quite sensitive" is tested against: a factor of two in the two-norm
        # over a one-at-a-time sweep (the sweeps span 4x to 100x of each parameter)
        concl = ("no sweep with two settled runs" if ratio is None else
                 f"two-norm within a factor {GAIN_SWEEP_FACTOR:g} over every sweep" if ratio < GAIN_SWEEP_FACTOR
                 else f"two-norm moves by a factor {GAIN_SWEEP_FACTOR:g} or more over a sweep")
        return {"numbers": {"largest_ratio": ratio}, "category": txt, "conclusion": concl,
                "detail": raw.get("spread")}
    raise KeyError(key)


# ------------------------------------------------------------------------------ cases
@lru_cache(maxsize=4)
def _vehicle_from_text(vehicle_text: str, vehicle_source: str):
    from rovlab.model.vehicle import Vehicle
    from rovlab.vehicles.spec import parse_vehicle

    spec, sha = parse_vehicle(vehicle_text, vehicle_source)
    return Vehicle.from_spec(spec, sha, vehicle_source)


@lru_cache(maxsize=4)
def _registry_of(vehicle_text: str, vehicle_source: str):
    return {e.name: e for e in registry(_vehicle_from_text(vehicle_text, vehicle_source))}


def evaluate_case(*, vehicle_text: str, vehicle_source: str, quick: bool, value: str, reading: str,
                  evaluation: str, setting=None) -> dict:
    """A case of the study (the `FunctionSweep`'s function): ``evaluation`` on reading ``reading``
    of registry value ``value`` (``value = "nominal"``: the reproduction as it stands).

    ``setting`` is the reading's value as the case records it (it enters the case id, so a changed
    range is a new case); the value applied is the registry's.
    """
    v = _vehicle_from_text(vehicle_text, vehicle_source)
    if value == "nominal":
        vehicle, design, scenario = v, {}, {}
    else:
        vehicle, design, scenario = reading_inputs(v, _registry_of(vehicle_text, vehicle_source)[value], reading)
    return evaluate(evaluation, vehicle, design, scenario, quick=quick)


def _plain(v):
    return json.loads(json.dumps(v, default=_json_default))


def _case_id(evaluation, value, reading, setting) -> str:
    h = hashlib.sha256(json.dumps(_plain(setting), sort_keys=True).encode()).hexdigest()[:8]
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "-", reading).strip("-")
    return f"{evaluation}.{value}.{safe}.{h}"


def build_cases(entries, evaluations, headlines=None) -> list:
    """The cases of the study: each evaluation at the nominal reading, and each entry's readings
    for the evaluations of the headlines it affects (restricted to ``headlines`` when given);
    not-evaluable readings are left out (they are recorded, not run)."""
    from rovlab.studies.sweep.spec import Case

    want = set(headlines or HEADLINES)
    cases, seen = [], set()

    def add(ev, value, reading, setting):
        cid = _case_id(ev, value, reading, setting)
        if cid not in seen:
            seen.add(cid)
            cases.append(Case(cid, {"value": value, "reading": reading, "setting": _plain(setting),
                                    "evaluation": ev}))

    for ev in evaluations:
        if any(HEADLINES[h].evaluation == ev for h in want):
            add(ev, "nominal", "nominal", None)
    for e in entries:
        evs = [ev for ev in evaluations if any(HEADLINES[h].evaluation == ev for h in e.affects if h in want)]
        for label, setting in e.extremes():
            if label in e.not_evaluable:
                continue
            for ev in evs:
                add(ev, e.name, label, setting)
    return cases


# ------------------------------------------------------------------------------ analysis
def _fmt(x):
    if x is None:
        return "n/a"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def analyse(entries, records: dict, evaluations, skipped: dict, headlines=None) -> dict:
    """Headline values at the nominal reading and at each extreme, and the conclusions.

    Parameters
    ----------
    entries : the registry entries studied
    records : {(evaluation, value, reading): case record}
    evaluations : the evaluations run
    skipped : {evaluation: why} for those not run
    headlines : restrict to these headline keys

    Returns
    -------
    dict : ``headlines`` {key: {title, source, claim, evaluation, nominal, variants {value: {reading:
        {...}}}, conclusion, verdict, breaks}}, ``conclusions`` [lines].
    """
    keys = [h for h in (headlines or HEADLINES)]
    out, lines = {}, []
    for key in keys:
        h = HEADLINES[key]
        entry = {"title": h.title, "source": h.source, "claim": h.claim, "evaluation": h.evaluation}
        if h.evaluation in skipped or h.evaluation not in evaluations:
            entry.update(verdict="skipped", why=skipped.get(h.evaluation, "not evaluated"))
            out[key] = entry
            lines.append(f"{h.title}: skipped ({entry['why']})")
            continue
        nom_rec = records.get((h.evaluation, "nominal", "nominal"))
        if nom_rec is None or nom_rec["status"] != "ok":
            why = (nom_rec or {}).get("error", {}).get("message", "no nominal case")
            entry.update(verdict="failed", why=f"the nominal evaluation failed: {why}")
            out[key] = entry
            lines.append(f"{h.title}: the nominal evaluation failed ({why})")
            continue
        nom = headline_value(key, nom_rec["result"])
        entry["nominal"] = nom
        variants, breaks = {}, []
        for e in entries:
            if key not in e.affects:
                continue
            per = {}
            for label, setting in e.extremes():
                row = {"setting": _plain(setting), "shown": e.shown(setting)}
                if label in e.not_evaluable:
                    row.update(status="not evaluable", why=e.not_evaluable[label])
                    per[label] = row
                    continue
                rec = records.get((h.evaluation, e.name, label))
                if rec is None:
                    row.update(status="not run")
                elif rec["status"] != "ok":
                    err = rec.get("error") or {}
                    row.update(status="failed", why=f"{err.get('type')}: {err.get('message')}", holds=False)
                    breaks.append({"value": e.name, "reading": label, "shown": row["shown"], "result": "fails: "
                                   + (err.get("message") or "").splitlines()[0][:200]})
                else:
                    hv = headline_value(key, rec["result"])
                    holds = hv["conclusion"] == nom["conclusion"]
                    change = {m: (None if hv["numbers"].get(m) is None or not nom["numbers"].get(m)
                                  else 100.0 * (hv["numbers"][m] - nom["numbers"][m]) / abs(nom["numbers"][m]))
                              for m in nom["numbers"]}
                    row.update(status="ok", numbers=hv["numbers"], change_percent=change, category=hv["category"],
                               category_vs_nominal=("same as nominal" if hv["category"] == nom["category"]
                                                    else hv["category"]),
                               conclusion=hv["conclusion"], holds=holds, _hv=hv)
                    if "ranking" in hv:
                        row["ranking"] = "same as nominal" if hv["ranking"] == nom["ranking"] else " < ".join(hv["ranking"])
                    if not holds:
                        breaks.append({"value": e.name, "reading": label, "shown": row["shown"],
                                       "result": hv["conclusion"]})
                per[label] = row
            variants[e.name] = per
        entry["variants"] = variants
        entry["breaks"] = breaks
        # the largest move of the primary number, and where the paper's own claim holds
        metric = (METRICS.get(key) or ((None, None),))[0][0]
        moves = [(abs(r["change_percent"][metric]), name, label, r) for name, per in variants.items()
                 for label, r in per.items() if r.get("status") == "ok" and metric
                 and r["change_percent"].get(metric) is not None]
        if moves:
            _, name, label, r = max(moves, key=lambda m: m[0])
            entry["largest_move"] = {"metric": metric, "value": name, "reading": label, "shown": r["shown"],
                                     "number": r["numbers"][metric], "change_percent": r["change_percent"][metric]}
        claim = PAPER_CLAIMS.get(key)
        if claim is not None:
            text, test = claim
            at = [f"{name} = {r['shown']} ({label})" for name, per in variants.items() for label, r in per.items()
                  if r.get("status") == "ok" and test(r["_hv"])]
            entry["paper_claim"] = {"claim": text, "at_nominal": bool(test(nom)), "reached_at": at}
        for per in variants.values():
            for r in per.values():
                r.pop("_hv", None)
        if breaks:
            names = []
            for b in breaks:
                if b["value"] not in names:
                    names.append(b["value"])
            entry["verdict"] = "hinges on " + ", ".join(names)
            detail = "; ".join(f"{b['value']} = {b['shown']} ({b['reading']}): {b['result']}" for b in breaks)
        else:
            entry["verdict"] = "robust"
            detail = f"{sum(len(p) for p in variants.values())} readings of {len(variants)} values"
        entry["statement"] = nom["conclusion"]
        out[key] = entry
        line = f"{h.title}: {nom['conclusion']} -- {entry['verdict']} [{detail}]"
        lm = entry.get("largest_move")
        if lm:
            line += (f"; largest move of {lm['metric']}: {lm['value']} = {lm['shown']} ({lm['reading']}) "
                     f"{_fmt(lm['number'])}, {lm['change_percent']:+.0f} %")
        pc = entry.get("paper_claim")
        if pc:
            line += (f"; the paper's claim ({pc['claim']}): " + ("holds at the nominal reading" if pc["at_nominal"] else
                     ("reached only at " + ", ".join(pc["reached_at"]) if pc["reached_at"] else
                      "not reached at any reading")))
        lines.append(line)
    return {"headlines": out, "conclusions": lines}


# ------------------------------------------------------------------------------ the stage
def _tornado_rows(entries, hl: dict, metric: str):
    rows = []
    for e in entries:
        per = hl.get("variants", {}).get(e.name)
        if not per:
            continue
        ends = []
        for label, row in per.items():
            num = (row.get("numbers") or {}).get(metric) if row.get("status") == "ok" else None
            note = {"failed": "fails", "not evaluable": "not evaluable", "not run": "not run"}.get(row.get("status"))
            ends.append({"reading": label, "shown": row["shown"], "number": num, "note": note})
        rows.append({"label": f"{e.label} [{_range_text(e)}]", "ends": ends})
    return rows


def _range_text(e) -> str:
    """``nominal; low .. high`` and the discrete readings, with the unit."""
    parts = []
    if e.low is not None or e.high is not None:
        parts.append(" .. ".join(e.shown(v) for v in (e.low, e.high) if v is not None))
    if e.readings:
        parts.append("or " + ", ".join(e.shown(v) for _, v in e.readings))
    return f"{e.shown(e.nominal)}; {'; '.join(parts)}" + (f" {e.unit}" if e.unit else "")


def run_sensitivity(ctx: StudyContext, *, values=None, headlines=None, workers: int = WORKERS,
                    scheduler: str | None = None, out_dir=None) -> StageOutput:
    """The sensitivity study (module docstring) with knobs.

    Parameters
    ----------
    ctx : StudyContext
        ``ctx.quick``: the registry's quick subset of values and the report's shorter runs.
    values : names of registry entries to move (default all, or the quick subset)
    headlines : keys of `rovlab.studies.reconstruction.HEADLINES` to evaluate (default all)
    workers : worker processes of the local dask cluster
    scheduler : address of a running dask scheduler instead (``workers`` is then unused)
    out_dir : the case folder (default ``sensitivity/`` beside the figures folder,
        ``sensitivity-quick/`` in quick mode); a rerun resumes it

    Returns
    -------
    StageOutput : ``results["reconstruction_sensitivity"]`` (values, headlines, conclusions,
        cost), a tornado per numeric headline, tables and comparison rows.
    """
    from rovlab.plot.tornado import plot_tornado
    from rovlab.studies.sweep.engine import FunctionSweep, run_sweep

    if not ctx.paper_vehicle:
        return StageOutput({"reconstruction_sensitivity": None},
                           text=f"{ctx.vehicle.name} is not the papers' vehicle: the values the papers lost belong to "
                                "the RRC ROV II's reproduction, so there is nothing to move.")
    t_start = time.perf_counter()
    entries = registry(ctx.vehicle)
    if values is not None:
        entries = tuple(e for e in entries if e.name in set(values))
    elif ctx.quick:
        entries = tuple(e for e in entries if e.quick)
    keys = list(headlines or HEADLINES)
    evaluations = [ev for ev in EVALUATIONS if any(HEADLINES[h].evaluation == ev for h in keys)]
    skipped = {}
    evaluations = [ev for ev in evaluations if ev not in skipped]
    cases = build_cases(entries, evaluations, keys)
    from pathlib import Path

    src = str(ctx.vehicle.source)
    # the workers build the vehicle from the file's text (no shared file system needed), and its
    # hash keeps the reading the papers' vehicle
    text = Path(src).read_text(encoding="utf-8") if Path(src).is_file() else None
    if text is None or hashlib.sha256(text.encode()).hexdigest() != ctx.vehicle.sha256:
        from rovlab.errors import InputError

        raise InputError(f"the sensitivity study reads the vehicle's file, and {src} is not the file "
                         f"{ctx.vehicle.name} was loaded from")
    sweep = FunctionSweep("rovlab.studies.sensitivity (which conclusions survive the reconstruction)",
                          evaluate_case, tuple(cases),
                          fixed={"vehicle_text": text, "vehicle_source": src, "quick": bool(ctx.quick)},
                          identity={"vehicle_sha256": ctx.vehicle.sha256, "quick": bool(ctx.quick)})
    root = out_dir or (ctx.figures.parent / ("sensitivity-quick" if ctx.quick else "sensitivity"))
    summary = (run_sweep(sweep, root, scheduler=scheduler) if scheduler else
               run_sweep(sweep, root, workers=workers))
    records = {}
    for c in cases:
        rec = json.loads((root / "cases" / f"{c.case_id}.json").read_text(encoding="utf-8"))
        p = c.params
        records[(p["evaluation"], p["value"], p["reading"])] = rec
    res = analyse(entries, records, evaluations, skipped, keys)
    # cost: what each computation took, per case, and the wall time of this run
    cost = {}
    for (ev, _, _), rec in records.items():
        c = cost.setdefault(ev, {"cases": 0, "seconds": 0.0})
        c["cases"] += 1
        c["seconds"] += float(rec.get("seconds") or 0.0)
    for c in cost.values():
        c["seconds_per_case"] = c["seconds"] / c["cases"]
    wall = time.perf_counter() - t_start
    # results.json holds what is the same on every run (the seconds go to the text and to
    # timings.json, so that the same seed still gives a byte-identical results.json)
    result = {"values": {e.name: e.to_dict() for e in entries}, **res,
              "cost": {"by_evaluation": {ev: {"cases": c["cases"]} for ev, c in cost.items()},
                       "cases": len(cases), "cases_resumed": summary.n_skipped,
                       "cases_failed": summary.n_failed, "workers": workers, "quick": bool(ctx.quick),
                       "case_folder": root.name if root.parent == ctx.figures.parent else str(root)},
              "skipped": skipped}
    out = StageOutput({"reconstruction_sensitivity": result})
    # ---- figures: a tornado per numeric headline metric
    for key, hl in res["headlines"].items():
        if "nominal" not in hl or not hl.get("variants"):
            continue
        for metric, axis in METRICS.get(key, ()):
            nominal = hl["nominal"]["numbers"].get(metric)
            rows = _tornado_rows(entries, hl, metric)
            if nominal is None or not rows:
                continue
            ref, ref_label = THRESHOLDS.get(key, (None, "")) if metric == METRICS[key][0][0] else (None, "")
            draw = partial(plot_tornado, rows, nominal, title=f"{hl['title']}: {hl['verdict']}", xlabel=axis,
                           reference=ref, reference_label=ref_label)
            stem = f"sensitivity_{key}" + ("" if metric == METRICS[key][0][0] else f"_{metric}")
            stage_figure(ctx, draw, stem, f"{hl['title']} ({hl['source']}): {axis} at each reading of the "
                         f"values it depends on, from the nominal {nominal:.4g}; {hl['verdict']}", out)
    # ---- tables
    out.tables["sensitivity_values"] = [
        {"value": e.name, "label": e.label, "kind": e.kind, "target": "; ".join(e.target),
         "nominal": e.shown(e.nominal), "readings": "; ".join(f"{k}: {e.shown(v)}" for k, v in e.extremes()),
         "unit": e.unit, "reason": e.reason, "provenance": e.provenance, "affects": ", ".join(e.affects),
         "not_evaluable": "; ".join(f"{k}: {v}" for k, v in e.not_evaluable.items())} for e in entries]
    rows = []
    for key, hl in res["headlines"].items():
        nom = hl.get("nominal")
        for name, per in hl.get("variants", {}).items():
            for label, r in per.items():
                m0 = METRICS.get(key, ((None, None),))
                metric = m0[0][0] if m0 else None
                rows.append({"headline": key, "value": name, "reading": label, "setting": r["shown"],
                             "status": r["status"],
                             "nominal_number": None if not (nom and metric) else nom["numbers"].get(metric),
                             "number": (r.get("numbers") or {}).get(metric) if metric else None,
                             "category": r.get("category_vs_nominal", r.get("why", "")),
                             "conclusion_holds": r.get("holds")})
    out.tables["sensitivity_headlines"] = rows
    out.tables["sensitivity_conclusions"] = [
        {"headline": k, "title": hl["title"], "source": hl["source"],
         "nominal": (hl.get("nominal") or {}).get("conclusion"), "verdict": hl["verdict"],
         "breaks": "; ".join(f"{b['value']} = {b['shown']}: {b['result']}" for b in hl.get("breaks", []))}
        for k, hl in res["headlines"].items()]
    # ---- comparison rows: each headline's nominal beside the verdict on it
    paper = {"stability_limit": ("~3", "paper 000 Fig. 14"), "station_keeping_limit": ("~3", "paper 000 Fig. 14"),
             "table1_two_norm": ("MPC first", "paper 000 Table 1"), "table1_inf_norm": ("MPC first", "paper 000 Table 1"),
             "table2": ("PD-Hinf first", "paper 001 sec 8, Table 2"),
             "edmunds_001": ("p v q | u r w", "paper 001 sec 5, Fig. 13"),
             "edmunds_000": ("u q w | r v p", 'paper 000 sec "Block diagonal dominance model"')}
    for key, hl in res["headlines"].items():
        if "nominal" not in hl:
            continue
        pv, psrc = paper.get(key, (None, ""))
        nominal = hl["nominal"]
        metric = (METRICS.get(key) or ((None, None),))[0][0]
        shown = nominal["numbers"].get(metric) if metric else None
        rov = f"{nominal['category']}" + (f" ({_fmt(shown)})" if shown is not None else "")
        why = hl["verdict"] + ("" if not hl.get("breaks") else ": " + "; ".join(
            f"{b['value']} = {b['shown']} gives {b['result']}" for b in hl["breaks"][:4])
            + (" ..." if len(hl["breaks"]) > 4 else ""))
        out.comparisons.append(comparison_row(f"survives the reconstruction: {hl['title']}", ctx.paper(pv), rov,
                                              why, source=psrc if pv is not None else ""))
    robust = [k for k, hl in res["headlines"].items() if hl["verdict"] == "robust"]
    hinge = [k for k, hl in res["headlines"].items() if hl["verdict"].startswith("hinges")]
    out.text = (
        f"Each of {len(entries)} reconstructed values (the papers lost them or left them open) moved "
        "one at a time over its plausible range (table sensitivity_values: range, reason, provenance), "
        "each headline result re-evaluated wherever its computation reads the value "
        f"({len(cases)} cases on a dask LocalCluster of {workers} workers, {wall:.0f} s wall, "
        f"{sum(c['seconds'] for c in cost.values()):.0f} s of computation; case files in `{root.name}/`).  "
        f"Robust: {', '.join(HEADLINES[k].title for k in robust) or 'none'}.  "
        f"Hinging on a reconstruction: {', '.join(HEADLINES[k].title for k in hinge) or 'none'}."
        + (("  Skipped (" + "; ".join(f"{k}: {v}" for k, v in skipped.items()) + ").") if skipped else "")
        + ("  Quick mode: the registry's quick subset, shorter runs." if ctx.quick and values is None else ""))
    return out


def run(ctx: StudyContext) -> StageOutput:
    """Which conclusions survive the reconstruction (module docstring); ``ctx.quick``: the
    registry's quick subset of values and the report's shorter runs."""
    return run_sensitivity(ctx)


STAGES = (Stage("sensitivity", "Which conclusions survive the reconstruction", run),)
