"""Paper 000's study end to end: coupling at 10 rad/s, the scalings under MPC, Table 1, sweeps,
robust analysis.

Chin et al., *Decentralized model predictive control of the RRC ROV with design scaling*.  The
stages follow `rovlab.studies.paper001` (same `StudyContext` / `StageOutput`); `STAGES` lists them
in the paper's order.  The paper's numbers used are only those printed (``../shared/papers/
README.md``): the dominance two-norms, the Edmunds order at 10 rad/s, the Table 1 ranking (values
lost), the fuzzy controller's ~50 % steady-state error and ~1 m/s heave, the ~3 m/s current limit.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from rovlab.signals import NU_NAMES, NU_UNITS
from rovlab.studies.parameters import PAPER000_OMEGA0 as OMEGA0
from rovlab.studies.parameters import PAPER001_OMEGA0
from rovlab.studies.parameters import coupling_analysis, is_paper_vehicle, study_parameters
from rovlab.studies.stage import Stage, StageOutput, StudyContext, comparison_row, stage_figure, verdict_row

__all__ = ["STAGES", "OMEGA0", "scaled_velocity_plants", "velocity_setpoint"]
#: printed in paper 000 (section "Block diagonal dominance model for ROV")
PAPER_DOMINANCE = {"unscaled": {"row_2norm": 4.9e3, "col_2norm": 3.3e3},
                   "perron_frobenius": {"row_2norm": 159.0, "col_2norm": 334.0},
                   "edmunds": {"row_2norm": 323.0, "col_2norm": 497.0},
                   "one_norm": {"row_2norm": 323.0, "col_2norm": 497.0}}
PAPER_EDMUNDS_ORDER = ["u", "q", "w", "r", "v", "p"]  # surge, pitch, heave, yaw, sway, roll
#: where paper 000 prints the dominance numbers and the Edmunds order
DOM_SOURCE = 'paper 000 sec "Block diagonal dominance model for ROV"'
#: Figs 15-17 on the RRC ROV II (the set point is lost; "the vehicle moves diagonally"): u = v =
#: 0.08 m/s from rest.  Sway is the limit: 96 N of sideways thrust against 1029.5 N s/m of damping
#: is 0.093 m/s at most
VELOCITY_SETPOINT = (0.08, 0.08, 0.0, 0.0, 0.0, 0.0)
#: on any other vehicle: this fraction of the slower of its surge and sway top speeds
VELOCITY_FRACTION = 0.8


def velocity_setpoint(vehicle) -> tuple:
    """The diagonal velocity set point of Figs 15-17 for a vehicle.

    The papers' vehicle: `VELOCITY_SETPOINT`.  Any other: u = v = 0.8 x the slower of the two top
    speeds the thrust gives (the usable force of `rovlab.control.tuning.usable_force`), for the
    DOFs among surge and sway it controls; a vehicle controlling neither moves along its first
    controlled translation (or turns, if it controls none).
    """
    if is_paper_vehicle(vehicle):
        return VELOCITY_SETPOINT
    from rovlab.control.tuning import top_speed, usable_force
    from rovlab.presets import plant_for

    plant = plant_for(vehicle, "auto", False)
    d = plant.data
    v = top_speed(d.damping, d.quadratic_damping, usable_force(plant))
    idx = list(plant.channels.dofs)
    pick = [i for i in idx if i in (0, 1)] or [i for i in idx if i < 3] or [idx[-1]]
    speed = VELOCITY_FRACTION * min(float(v[idx.index(i)]) for i in pick)
    if not np.isfinite(speed):
        from rovlab.errors import InputError
        from rovlab.signals import ETA_NAMES

        raise InputError(f"{vehicle.name}: no damping in {', '.join(ETA_NAMES[i] for i in pick)} (damping.linear and "
                         "damping.quadratic are zero there), so the thrust gives no top speed to set paper 000's "
                         "velocity step from; give the vehicle file its damping")
    out = [0.0] * 6
    for i in pick:
        out[i] = speed
    return tuple(out)
TABLE1_CONTROLLERS = {"MPC": "mpc", "PID": "pid", "Fuzzy": "fuzzy", "SMC": "smc", "P-PI": "p-pi"}
SCALINGS = ("edmunds", "one_norm", "perron_frobenius", "none")


# ------------------------------------------------------------------------------ coupling
def coupling(ctx: StudyContext) -> StageOutput:
    """Coupling analysis of the tau_c plant at w0 = 10 rad/s (paper 000 Figs 2-9)."""
    from rovlab.coupling.frequency import frequency_grid
    from rovlab.plot.coupling import write_coupling_figures

    omega = frequency_grid(n=200) if ctx.quick else None
    an, plant_why = coupling_analysis(ctx.vehicle, OMEGA0, omega)
    plant = an.plant
    d = an.to_dict()
    if "edmunds" not in d:
        return StageOutput({"coupling": {"plant": plant, "rank": d["rank"], "notes": list(an.notes)}},
                           text=f"Edmunds scaling could not be designed for {plant_why}: " + "; ".join(an.notes))
    dom = {"omega0": OMEGA0, "unscaled": {k: d["unscaled"][k] for k in ("row_2norm", "col_2norm")}}
    for name in ("edmunds", "one_norm", "perron_frobenius"):
        if name in d:
            dom[name] = {k: d[name][k] for k in ("row_2norm", "col_2norm")}
    sc = an.scalings["edmunds"]
    outs, ins = sc.scaled_labels()
    out = StageOutput({"dominance": dom,
                       "edmunds": {"omega0": OMEGA0, "output_order": list(outs), "input_order": list(ins),
                                   "blocks": d["edmunds"]["block_labels"]},
                       "coupling": {"plant": plant, **{k: d.get(k) for k in ("rank", "rga_number", "perron_root_db")}},
                       "notes": list(an.notes)})
    fig_dir = ctx.figures / "coupling_paper000"
    captions = {"nyquist_before": "Fig. 2: Nyquist array with Gershgorin discs before scaling",
                "nyquist_after_edmunds": "Fig. 5: Nyquist array after Edmunds scaling at 10 rad/s",
                "nyquist_after_one_norm": "Nyquist array after one-norm scaling",
                "nyquist_after_perron_frobenius": "Nyquist array after Perron-Frobenius scaling",
                "perron_root_db": "Fig. 6: Perron-Frobenius eigenvalue against frequency (6.02 dB line)",
                "rga_number": "Fig. 9: RGA number against frequency, before and after reordering",
                "block_dominance": "Fig. 8: block dominance measure before and after Edmunds scaling",
                "gain_maps": "Fig. 7: gain maps of the plant before and after each scaling",
                "condition_number": "Figs 3-4: condition number against frequency",
                "step_scaled": "Step responses of the Edmunds-scaled plant"}
    # quick mode draws the figures the comparison rows refer to; the full run draws them all
    only = {"nyquist_before", "nyquist_after_edmunds", "perron_root_db", "rga_number",
            "block_dominance"} if ctx.quick else None
    for stem in write_coupling_figures(an, fig_dir, only=only, formats=ctx.figure_formats):
        out.figures.append((f"coupling_paper000/{stem}", captions.get(stem, stem.replace("_", " "))))
    grid = f"{len(an.omega)} frequencies, 0.01-100 rad/s"
    for name, pd in PAPER_DOMINANCE.items():
        if name not in dom:
            continue
        for k in ("row_2norm", "col_2norm"):
            why = {"unscaled": f"two-norm over the frequency grid ({grid}) of the row / column "
                               "dominance ratios: grid-dependent, the paper's grid is not printed",
                   "edmunds": "Edmunds balances |G0| at 10 rad/s only; the two-norm runs over the "
                              "whole grid, where the balance does not hold (grid not printed); the "
                              "paper's pattern, Edmunds equal to one-norm, is reproduced",
                   "one_norm": "one-norm = the Sinkhorn step of Edmunds without reordering: the paper's "
                               "equal Edmunds / one-norm numbers are reproduced as equal",
                   "perron_frobenius": "Mees' row scaling on the Edmunds-paired plant minimises the row "
                                       "measure; it leaves the columns unbalanced (hence the large column "
                                       "norm); the paper does not say which PF variant it used"}[name]
            out.comparisons.append(comparison_row(f"{name} {k.replace('_2norm', '')} dominance 2-norm",
                                                  ctx.paper(pd[k]), dom[name][k],
                                                  why if ctx.paper_vehicle else why.split(";")[0],
                                                  source=DOM_SOURCE))
    same = sorted(map(sorted, d["edmunds"]["block_labels"])) == [["p", "r", "v"], ["q", "u", "w"]]
    out.comparisons.append(comparison_row(
        "Edmunds output order", ctx.paper(" ".join(PAPER_EDMUNDS_ORDER)), " ".join(outs),
        ("same blocks {u, w, q} | {v, r, p} as the paper's (surge, pitch, heave | yaw, sway, roll); "
         "the order inside a block is by index; the paper's block sizes are lost in its text ('grouped into "
         "two blocks of' ..., Fig. 7), 3 + 3 is read from its order" if same else "different blocks: see the figures")
        if ctx.paper_vehicle else "blocks " + " | ".join("{" + ", ".join(b) + "}" for b in d["edmunds"]["block_labels"]),
        source=DOM_SOURCE + ", Fig. 7"))
    if ctx.paper_vehicle:
        pf_low = dom.get("perron_frobenius", {}).get("row_2norm", np.inf) < dom["edmunds"]["row_2norm"]
        eq = abs(dom["edmunds"]["row_2norm"] - dom.get("one_norm", {}).get("row_2norm", np.nan)) \
            <= 1e-6 * dom["edmunds"]["row_2norm"]
        out.verdicts += [
            verdict_row("the dominance two-norms: 4.9e3 / 3.3e3 unscaled, Edmunds = one-norm 323 / 497, PF 159 / 334",
                        "4.9e3 / 3.3e3; 323 / 497; 159 / 334",
                        f"{dom['unscaled']['row_2norm']:.3g} / {dom['unscaled']['col_2norm']:.3g}; "
                        f"{dom['edmunds']['row_2norm']:.3g} / {dom['edmunds']['col_2norm']:.3g}; "
                        + (f"{dom['perron_frobenius']['row_2norm']:.3g} / {dom['perron_frobenius']['col_2norm']:.3g}"
                           if "perron_frobenius" in dom else "-"),
                        "partly" if eq and pf_low else "not reproduced",
                        ("the pattern holds (Edmunds equal to one-norm, PF lowest by rows); the values depend on the "
                         "frequency grid, which the paper does not print" if eq and pf_low else
                         "the paper's pattern is not reproduced: see the rows"), DOM_SOURCE),
            verdict_row("Edmunds at 10 rad/s pairs {surge, pitch, heave} | {yaw, sway, roll}",
                        " ".join(PAPER_EDMUNDS_ORDER), " ".join(outs), "reproduced" if same else "not reproduced",
                        "same blocks; the order inside a block is by index" if same else "different blocks",
                        DOM_SOURCE + ", Fig. 7")]
    out.text = (f"{plant_why[0].upper() + plant_why[1:]}, rank {d['rank']} of {an.n}, {grid}.  "
                "Notes: " + "; ".join(an.notes))
    return out


# ------------------------------------------------------------------------------ scalings under MPC
def scaled_velocity_plants(vehicle, omega0: float = OMEGA0, params: dict | None = None):
    """The loop structures of Figs 15-17 on the vehicle's velocity plant (`rovlab.presets`' plant of
    ``mpc-velocity``: thrust demands T1..Tn -> the controlled velocities when they pair one to one,
    the commanded forces otherwise).

    Returns ``(G, {name: Scaling})`` for name in `SCALINGS`.  Every one keeps Edmunds' pairing and
    blocks (the sizes ``params["blocks"]`` gives, or those Edmunds' search finds) and differs in
    the magnitude scaling: Edmunds' balance, one-norm equilibration, Mees' Perron-Frobenius
    scaling, or none.  (Without the pairing a decentralized design can be impossible: on the RRC
    ROV II in the listed order the block {u, v} <- {T1, T2} has no authority over v.)
    """
    from rovlab.coupling.analysis import analyze_response, scale_plant
    from rovlab.coupling.frequency import frequency_response
    from rovlab.coupling.scaling import Scaling
    from rovlab.presets import PRESETS, plant_for

    pr = PRESETS["mpc-velocity"]
    plant = plant_for(vehicle, pr.inputs, pr.thruster_states)
    G = plant.sys
    blocks = (params or {}).get("blocks", "auto")
    ed = scale_plant(plant, omega0=float(omega0), blocks=tuple(blocks) if blocks != "auto" else "auto")
    G0 = frequency_response(G, float(omega0))
    outs, ins = tuple(G.output_labels), tuple(G.input_labels)
    sizes = tuple(len(b) for b in ed.blocks)
    an = analyze_response(G0[None], np.array([omega0]), omega0=omega0, output_labels=outs,
                          input_labels=ins, blocks=sizes, plant="velocity", G0=G0, sys=G)
    n = len(outs)
    Eo, Ei = np.eye(n)[list(ed.output_order)], np.eye(n)[list(ed.input_order)]
    common = dict(omega0=omega0, output_order=ed.output_order, input_order=ed.input_order,
                  blocks=ed.blocks, output_labels=outs, input_labels=ins)
    out = {"edmunds": ed}
    if "one_norm" in an.scalings:
        on = an.scalings["one_norm"]
        out["one_norm"] = Scaling(method="one_norm+edmunds_pairing", pre=np.asarray(on.pre) @ Ei.T,
                                  post=Eo @ np.asarray(on.post), **common)
    if "perron_frobenius" in an.scalings:
        pf = an.scalings["perron_frobenius"]  # on an Edmunds pairing (its own analysis')
        if tuple(pf.output_order) == tuple(ed.output_order) and tuple(pf.input_order) == tuple(ed.input_order):
            out["perron_frobenius"] = Scaling(method=pf.method, pre=pf.pre, post=pf.post, **common)
    out["none"] = Scaling(method="pairing_only", pre=Ei.T, post=Eo, **common)
    return plant, out


def scaling_comparison(ctx: StudyContext) -> StageOutput:
    """Decentralized MPC with each scaling, velocity set point (paper 000 Figs 15-17)."""
    import dataclasses

    from rovlab.control.mpc.decentralized import DecentralizedMPCDesign
    from rovlab.control.mpc.laguerre_mpc import LaguerreMPCDesign
    from rovlab.control.vehicle_channels import VelocityChannels
    from rovlab.errors import DesignError
    from rovlab.metrics.performance import performance_metrics
    from rovlab.plot.results import plot_signal_grid
    from rovlab.presets import design_controller
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.simulate import simulate

    v = ctx.vehicle
    params = study_parameters(v, "mpc-velocity", OMEGA0)
    plant, scalings = scaled_velocity_plants(v, OMEGA0, params)
    G = plant.sys
    # the MPC tuning and bounds of the study's Edmunds design, used unchanged on every structure
    base = design_controller(v, "mpc-velocity", params=params, dt=0.01).design.inner
    bp = base.params_
    tmpl = LaguerreMPCDesign(p=bp["p"][0][0], N=bp["N"][0][0], Tp=bp["Tp"][0], R=bp["R"][0][0], dt=0.01)
    bounds = {f: bp[f] for f in ("umin", "umax", "dumin", "dumax")}
    nu_ref = velocity_setpoint(v)
    sc = Scenario(duration=15.0 if ctx.quick else 40.0, nu_ref=nu_ref, name="paper000-velocity-step")
    kind = "thrust" if plant.inputs == "thrust" else "tau_c"
    runs, res = {}, {}
    for name in SCALINGS:
        if name not in scalings:
            continue
        design = DecentralizedMPCDesign(scaling=scalings[name], mpc=dataclasses.replace(tmpl), dt=0.01, **bounds)
        try:
            design.design(G)
        except DesignError as exc:
            runs[name] = {"error": str(exc)}
            continue
        ctrl = VelocityChannels(design.controller_, plant.channels, name=f"mpc-{name}", output_kind=kind,
                                direct=plant.direct)
        r = simulate(v, ctrl, sc)
        m = performance_metrics(r, v, loop="velocity")
        cmd = r.groups["thrust_command"].values
        rate = np.diff(np.vstack([np.zeros(cmd.shape[1]), cmd]), axis=0) / sc.controller_dt
        runs[name] = {"two_norm": m["two_norm"], "inf_norm": m["inf_norm"],
                      "max_abs_thrust_command": float(np.abs(cmd).max()),
                      "max_abs_thrust_rate_command": float(np.abs(rate).max()),
                      "infeasible_steps": m["infeasible_steps"], "stable": m["stable"],
                      "designed_loops_stable": [bool(d.stable_) for d in design.designs_],
                      "post_times_pre": [float(abs(np.asarray(scalings[name].post)[k, o]) *
                                               abs(np.asarray(scalings[name].pre)[i, k]))
                                         for k, (o, i) in enumerate(zip(scalings[name].output_order,
                                                                        scalings[name].input_order))],
                      "final_velocity": dict(zip(NU_NAMES, r.groups["state"].values[-1, :6].tolist()))}
        res[name] = (r, rate)
    # the natural order, for the record: why every structure keeps Edmunds' pairing
    sizes = [len(b) for b in scalings["edmunds"].blocks]
    nat_blocks, k0 = [], 0
    for sz in sizes:
        nat_blocks.append(tuple(range(k0, k0 + sz)))
        k0 += sz
    natural = "not applicable (one block)" if len(nat_blocks) == 1 else None
    if natural is None:
        nat = DecentralizedMPCDesign(scaling=None, blocks=tuple(nat_blocks), mpc=dataclasses.replace(tmpl), dt=0.01)
        try:
            import logging

            # the listed order's block loop is expected to be unstable: the stage reports it in
            # its text, so the design's own warning would only alarm the terminal
            mpc_log = logging.getLogger("rovlab")
            level = mpc_log.level
            mpc_log.setLevel(logging.ERROR)
            try:
                nat.design(G)
            finally:
                mpc_log.setLevel(level)
            bad = [k for k, dd in enumerate(nat.designs_) if not dd.stable_]
            natural = ("designable, but the unconstrained loop of block(s) "
                       f"{', '.join(str(nat.block_plants_[k].output_labels) for k in bad)} is not "
                       "asymptotically stable (those inputs have no authority over some of the block's outputs)"
                       if bad else "designable and stable")
        except DesignError as exc:
            natural = f"not designable: {exc}"
    out = StageOutput({"scaling_mpc": {"setpoint": list(nu_ref), "runs": runs,
                                       "natural_order_blocks": natural,
                                       "rate_limit": [float(x) for x in np.atleast_1d(bounds["dumax"])],
                                       "tuning": {"p": tmpl.p, "N": tmpl.N, "Tp": tmpl.Tp, "R": tmpl.R}}})
    idx = plant.channels.index
    outs = list(G.output_labels)
    units = [NU_UNITS[i] if not d else "rad" for i, d in zip(idx, plant.direct)]
    names_t = v.thruster_names
    vel = {n: (r.time, r.groups["state"].values[:, [int(6 + i) if d else int(i) for i, d in zip(idx, plant.direct)]])
           for n, (r, _) in res.items()}
    rate_s = {n: (r.time, rate) for n, (r, rate) in res.items()}
    inp = {n: (r.time, r.groups["thrust_command"].values) for n, (r, _) in res.items()}
    sp = ", ".join(f"{NU_NAMES[i]} = {nu_ref[i]:g}" for i in range(6) if nu_ref[i])
    for what, stem, cap, series, names, un in (
            ("velocity", "fig15_scaling_velocity", "Fig. 15: velocity response", vel, outs, units),
            ("rate", "fig16_scaling_input_rate", "Fig. 16: control input rate", rate_s,
             [f"d{t}/dt" for t in names_t], ["N/s"] * len(names_t)),
            ("input", "fig17_scaling_input", "Fig. 17: control input", inp,
             [f"{t} demand" for t in names_t], ["N"] * len(names_t))):
        draw = partial(plot_signal_grid, series, names, un, title=f"Decentralized MPC with each design scaling, "
                       f"set point {sp}: {what}")
        stage_figure(ctx, draw, stem, cap + " of the decentralized MPC with Edmunds, one-norm, Perron-Frobenius "
                     "and no magnitude scaling", out)
    ok = {k: x for k, x in runs.items() if "two_norm" in x}
    tot = {k: sum(x["two_norm"].values()) for k, x in ok.items()}
    low = min(tot.values()) if tot else float("nan")
    best = " = ".join(k for k in tot if abs(tot[k] - low) <= 1e-9 * max(1.0, low))
    out.tables = {"scaling_mpc": [{"scaling": k, **{f"two_norm_{n}": x["two_norm"][n] for n in NU_NAMES},
                                   "two_norm_total": tot[k], "max_rate": x["max_abs_thrust_rate_command"],
                                   "max_thrust": x["max_abs_thrust_command"]} for k, x in ok.items()]}
    for k in ok:
        out.comparisons.append(comparison_row(f"two-norm of the velocity error, {k}", None, tot[k],
                                              "sum over u..r; the paper's values are not printed (figures only)"))
    for k, x in runs.items():
        if "error" in x:
            out.comparisons.append(comparison_row(f"{k}: MPC design", None, "failed", x["error"]))
    out.comparisons.append(comparison_row("best scaling under MPC", ctx.paper("Edmunds"), best,
                                          f"same MPC tuning (p = {tmpl.p:.3g}, N = {tmpl.N}, Tp = {tmpl.Tp:.3g} s, "
                                          f"R = {tmpl.R:g}) on every scaled plant: the scaling sets the relative "
                                          "weight of the loops",
                                          source='paper 000 sec "Robust analysis on ROV using various scaling '
                                                 'methods", Figs 15-17'))
    if ctx.paper_vehicle:
        out.verdicts.append(verdict_row(
            "Edmunds scaling gives the decentralized MPC the best velocity response of the scalings", "Edmunds",
            best, "reproduced" if best.split(" = ")[0] == "edmunds" and " = " not in best else
            ("partly" if "edmunds" in best.split(" = ") else "not reproduced"),
            "two-norm of the velocity error, " + ", ".join(f"{k} {x:.3g}" for k, x in tot.items())
            + "; a scalar scaling per block leaves a block's MPC unchanged",
            'paper 000 sec "Robust analysis on ROV using various scaling methods", Figs 15-17'))
    for k in ok:
        if k == "none":
            continue
        sck = scalings[k]
        post_d = np.abs(np.asarray(sck.post)[np.arange(len(sck.output_order)), list(sck.output_order)])
        pre_d = np.abs(np.asarray(sck.pre)[list(sck.input_order), np.arange(len(sck.input_order))])
        scalar = all(np.allclose(post_d[list(b)], post_d[b[0]], rtol=1e-4)
                     and np.allclose(post_d[list(b)] * pre_d[list(b)], 1.0, rtol=1e-4) for b in sck.blocks)
        if scalar:
            out.comparisons.append(comparison_row(
                f"{k}: per-block scaling", None, "c I on the outputs, I / c on the inputs",
                "a scalar per block with post x pre = 1 leaves each block's MPC problem (Q on the "
                "outputs, R on the input rates) unchanged: this MPC equals the unscaled one"))
    lim = ", ".join(f"{a:.3g}..{b:.3g}" for a, b in zip(np.atleast_1d(bounds["umin"]), np.atleast_1d(bounds["umax"])))
    blocks_txt = " | ".join("{" + ", ".join(b) + "}" for b in scalings["edmunds"].block_labels())
    out.text = (f"Set point {sp} (m/s) from rest "
                + ("(the paper's is lost; it says the vehicle moves diagonally; the sway damping allows at "
                   "most 0.093 m/s)" if ctx.paper_vehicle else
                   f"({100 * VELOCITY_FRACTION:g} % of the slower top speed)")
                + f", {kind} inputs within [{lim}] and their rate within "
                f"{', '.join(f'{x:.3g}' for x in np.atleast_1d(bounds['dumax']))} per s; Edmunds at {OMEGA0:g} rad/s, "
                f"blocks {blocks_txt}.  Each structure keeps Edmunds' pairing; the decentralized design in the "
                f"listed order is {natural}.")
    return out


# ------------------------------------------------------------------------------ Table 1
#: paper 000 sec "Comparisons with different controllers under fixed control parameters": "the
#: proposed MPC controller ... performs slightly better (as seen in the two-norm and infinity norm
#: of the velocity response) than other controllers" (Table 1's values are lost in the print)
TABLE1_CLAIM = "MPC (Edmunds) best by the two-norm and by the infinity norm"
TABLE1_SOURCE = 'paper 000 sec "Comparisons with different controllers under fixed control parameters", Table 1'
NORMS = ("two_norm", "inf_norm")
NORM_WORDS = {"two_norm": "two-norm", "inf_norm": "infinity norm"}
#: a controller "reaches" the set point when its final position error is below this share of the step
REACHED = 0.05


def table1_norms(vehicle, *, current=None, duration: float = 60.0, params: dict | None = None,
                 keep_results: bool = False) -> dict:
    """Table 1's run (paper 000, Fig. 18): each controller on the station-keeping step under
    current, both norms of the velocity response per DOF, and a ranking by each.

    Parameters
    ----------
    vehicle : Vehicle
    current : (speed m/s, attack deg, sideslip deg) or None for the ``current`` preset's
    duration : s
    params : {controller name: overrides of the study's parameters} (another reading of a lost gain)
    keep_results : also return the SimResults (``results``) and designs' parameters (``used``)

    Returns
    -------
    dict : ``controllers`` {label: {two_norm: {u..r}, inf_norm: {u..r}, two_norm_total,
        inf_norm_total (sums over the six DOF), saturated_fraction, final_position_error,
        relative_steady_state_error, max_abs_heave_velocity, stable}}, ``ranking`` {two_norm:
        [labels, smallest total first], inf_norm: [...]}, ``ranking_reached`` (the same over the
        controllers whose final error is below `REACHED` of the step), ``lower_by_dof`` {norm: {label: the
        DOF in which it has the lowest norm of all}}, ``scenario`` (set point, current, duration).
    """
    from rovlab.metrics.performance import performance_metrics
    from rovlab.presets import design_controller
    from rovlab.sim.scenario import load_scenario
    from rovlab.sim.simulate import simulate

    over = {"duration": float(duration)}
    if current is not None:
        spd, a, b = (float(x) for x in current)
        over["current"] = (spd, np.radians(a), np.radians(b))
    sc = load_scenario("current", **over)
    step = float(np.linalg.norm(np.asarray(sc.eta_ref[:3])))
    n = int(round(sc.duration / sc.dt))
    ctrls, res, used = {}, {}, {}
    for label, name in TABLE1_CONTROLLERS.items():
        vd = design_controller(vehicle, name, params=study_parameters(vehicle, name, OMEGA0,
                                                                      **(params or {}).get(name, {})), dt=0.01)
        r = simulate(vehicle, vd.controller, sc)
        m = performance_metrics(r, vehicle)
        ctrls[label] = {"two_norm": m["two_norm"], "inf_norm": m["inf_norm"],
                        "two_norm_total": float(sum(m["two_norm"].values())),
                        "inf_norm_total": float(sum(m["inf_norm"].values())),
                        "saturated_fraction": m["saturated_samples"] / n,
                        "final_position_error": m["final_position_error"],
                        "relative_steady_state_error": m["final_position_error"] / step if step > 0 else 0.0,
                        "max_abs_heave_velocity": m["inf_norm"]["w"], "stable": m["stable"]}
        res[label], used[label] = r, vd.parameters()
    ranking = {k: sorted(ctrls, key=lambda c: ctrls[c][f"{k}_total"]) for k in NORMS}
    # a velocity norm also rewards a controller that stops short of the set point: the same
    # rankings over those that reach it (final error below REACHED of the step)
    reached = {k: [c for c in ranking[k] if ctrls[c]["relative_steady_state_error"] < REACHED] for k in NORMS}
    lower = {k: {c: [d for d in NU_NAMES if ctrls[c][k][d] <= min(ctrls[o][k][d] for o in ctrls)]
                 for c in ctrls} for k in NORMS}
    spd, a, b = sc.current
    out = {"controllers": ctrls, "ranking": ranking, "ranking_reached": reached, "reached_below": REACHED,
           "lower_by_dof": lower,
           "scenario": {"setpoint": list(sc.eta_ref), "current": [spd, float(np.degrees(a)), float(np.degrees(b))],
                        "duration": sc.duration}}
    if keep_results:
        out["results"], out["used"], out["scenario_obj"] = res, used, sc
    return out


def table1(ctx: StudyContext) -> StageOutput:
    """MPC (Edmunds) against PID, fuzzy, SMC and P-PI under current (paper 000 Fig. 18, Table 1),
    ranked by each norm the paper names."""
    from rovlab.plot._figure import subplots

    v = ctx.vehicle
    t1 = table1_norms(v, duration=20.0 if ctx.quick else 60.0, keep_results=True)
    res, used, sc = t1.pop("results"), t1.pop("used"), t1.pop("scenario_obj")
    ctrls = t1["controllers"]
    spd, a, b = sc.current

    def draw():
        fig, axes = subplots(2, 3, figsize=(12, 6), sharex=True)
        for i, ax in enumerate(axes.ravel()):
            for label, r in res.items():
                ax.plot(r.time, r.groups["state"].values[:, i], label=label, lw=1)
            ax.set_title(f"{NU_NAMES[i]} ({'m/s' if i < 3 else 'rad/s'})", fontsize=9)
            ax.set_xlabel("time (s)")
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"Fig. 18: velocity responses under a {spd:g} m/s current (attack {np.degrees(a):.0f} deg, "
                     f"sideslip {np.degrees(b):.0f} deg), station-keeping step", fontsize=10)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        return fig

    verdict = {}
    for k in NORMS:
        best = t1["ranking"][k][0]
        verdict[k] = {"paper": "MPC best", "best": best, "mpc_rank": t1["ranking"][k].index("MPC") + 1,
                      "reproduced": best == "MPC"}
    t1["paper_claim"] = ctx.paper(TABLE1_CLAIM)
    t1["verdict"] = verdict
    out = StageOutput({"table1": t1})
    stage_figure(ctx, draw, "fig18_controllers_under_current", "Fig. 18: MPC (Edmunds) against PID, fuzzy, SMC "
                 "and P-PI under current", out)
    out.tables = {"table1": [{"controller": k, **{f"two_norm_{n}": t["two_norm"][n] for n in NU_NAMES},
                              **{f"inf_norm_{n}": t["inf_norm"][n] for n in NU_NAMES},
                              "two_norm_total": t["two_norm_total"], "inf_norm_total": t["inf_norm_total"],
                              **{f: t[f] for f in ("final_position_error", "relative_steady_state_error",
                                                   "saturated_fraction", "stable")}} for k, t in ctrls.items()]}
    reach = {k: c["relative_steady_state_error"] for k, c in ctrls.items()}
    for k in NORMS:
        word = NORM_WORDS[k]
        rank = t1["ranking"][k]
        mpc_low = t1["lower_by_dof"][k]["MPC"]
        rival = rank[0] if rank[0] != "MPC" else rank[1]
        out.comparisons.append(comparison_row(
            f"best {word} of the velocity response (sum over u..r)", ctx.paper("MPC (Edmunds)"), rank[0],
            "ranking " + " < ".join(f"{c} {ctrls[c][k + '_total']:.3g}" for c in rank) + "; MPC lowest in "
            f"{len(mpc_low)} of 6 DOF ({', '.join(mpc_low) or 'none'}), {rival} in "
            f"{len(t1['lower_by_dof'][k][rival])}", source=TABLE1_SOURCE))
        if ctx.paper_vehicle:
            ok = rank[0] == "MPC"
            out.verdicts.append(verdict_row(
                f"the decentralized MPC (Edmunds) is best by the {word} of the velocity response (Table 1)",
                "MPC best (values lost)", f"MPC {rank.index('MPC') + 1} of {len(rank)}",
                "reproduced" if ok else ("partly" if t1["ranking_reached"][k][:1] == ["MPC"] else "not reproduced"),
                f"{word}: {' < '.join(rank)}; among those reaching the set point {' < '.join(t1['ranking_reached'][k])} "
                f"(a {spd:g} m/s current at 45 / 45 deg; the speed is not printed)", TABLE1_SOURCE))
    used_fuzzy_ki = np.asarray(used["Fuzzy"].get("Ki", 0.0), float)
    fuzzy_src = 'paper 000 sec "Comparisons with different controllers under fixed control parameters", Fig. 18 text'
    out.comparisons += [
        *[comparison_row(f"best {NORM_WORDS[k]} among controllers that reach the set point "
                         f"(< {100 * REACHED:g} % error)", ctx.paper("MPC (Edmunds)"),
                         (t1["ranking_reached"][k] or [None])[0],
                         "a small velocity norm can also mean a controller that stops short: final error "
                         + ", ".join(f"{c} {100 * x:.1f} %" for c, x in reach.items()), source=TABLE1_SOURCE)
          for k in NORMS],
        comparison_row("fuzzy steady-state error", ctx.paper("~50 %"), 100 * reach["Fuzzy"],
                       "final position error over the step size; "
                       + ("the fuzzy PD has no integral action, so the current's drag is held by an error"
                          if not np.any(used_fuzzy_ki) else
                          "the fuzzy controller has an integral term here (Ki "
                          + ", ".join(f"{k:.3g}" for k in np.atleast_1d(used["Fuzzy"]["Ki"]))
                          + "), which holds the current's drag without a standing error"), "%", source=fuzzy_src),
        comparison_row("fuzzy heave velocity excursion", ctx.paper("~1"), ctrls["Fuzzy"]["max_abs_heave_velocity"],
                       f"max |w| with the {spd:g} m/s current", "m/s", source=fuzzy_src),
    ]
    if ctx.paper_vehicle:
        fz = 100 * reach["Fuzzy"]
        out.verdicts.append(verdict_row(
            "fuzzy control leaves about 50 % steady-state error", "~50 %", f"{fz:.0f} %",
            "reproduced" if 35 <= fz <= 65 else ("partly" if 20 <= fz <= 80 else "not reproduced"),
            "the fuzzy PD has no integral action: the current's drag is held by a standing error", fuzzy_src))
    sat_txt = ", ".join(f"{k} {100 * c['saturated_fraction']:.0f} %" for k, c in ctrls.items())
    from rovlab.model.current import current_velocity_ned

    vc = current_velocity_ned(*sc.current)
    drag = np.abs(np.asarray(v.params.Dl)[:3] * vc + np.asarray(v.params.Dq)[:3] * vc * np.abs(vc))
    out.text = (f"Every controller gets the same command: the station-keeping step "
                f"{list(sc.eta_ref)} (m, rad) under a {spd:g} m/s current at {np.degrees(a):.0f} deg attack "
                f"and {np.degrees(b):.0f} deg sideslip (rovlab simulate --scenario current; {sc.duration:g} s)"
                + (".  The paper's current speed is not printed." if ctx.paper_vehicle else ".")
                + f"  At the start heading the current's drag is {drag[0]:.3g} / {drag[1]:.3g} / {drag[2]:.3g} N in "
                f"surge / sway / heave; saturated samples: {sat_txt}.  Ranked by each norm the paper names "
                "(sums over the six velocities): "
                + "; ".join(f"{NORM_WORDS[k]} {' < '.join(t1['ranking'][k])}" for k in NORMS)
                + (f".  Paper 000's claim: {TABLE1_CLAIM.lower()}; rovlab: MPC "
                   + " and ".join(f"{verdict[k]['mpc_rank']} of {len(ctrls)} by the {NORM_WORDS[k]}" for k in NORMS)
                   if ctx.paper_vehicle else "")
                + ".  Gains: "
                + ("the RRC ROV II study's." if ctx.paper_vehicle else
                   "the design rules' with paper 000's structures (fuzzy PD and boundary-layer SMC without "
                   "integral action)."))
    return out


# ------------------------------------------------------------------------------ robust analysis
def robust(ctx: StudyContext) -> StageOutput:
    """Robust analysis of the MPC loop and the current sweep (paper 000 Figs 10-14)."""
    from rovlab.plot.robust import write_robust_figures
    from rovlab.errors import DesignError
    from rovlab.studies.robust import hover_robustness, robust_study

    speeds = (0.0, 0.5, 1.0, 3.0, 10.0) if ctx.quick else tuple(float(x) for x in range(11))
    omega = np.logspace(-3, 3, 80 if ctx.quick else 300)
    study = robust_study(ctx.vehicle, speeds=speeds, omega=omega,
                         params=study_parameters(ctx.vehicle, "mpc-velocity", OMEGA0))
    d = study.to_dict()
    out = StageOutput({k: d[k] for k in ("current_sweep", "mu_peak", "robust_limit_speed")}
                      | {"robust": {k: v for k, v in d.items() if k not in ("current_sweep", "hover")}})
    for stem, cap in write_robust_figures(study, ctx.figures, ctx.figure_formats):
        out.figures.append((stem, cap))
    out.comparisons += [
        comparison_row("nominal stability at hover", ctx.paper("stable (all poles in the LHP, Fig. 13)"),
                       d["nominal_stable"],
                       "closed-loop poles of the vehicle's hover plant with the unconstrained MPC (LTI form)",
                       source='paper 000 sec "Robust performance analysis", Fig. 13'),
        comparison_row("robust stability peak ||W_I T_I||", ctx.paper("< 1"), d["rs_peak"],
                       "multiplicative input uncertainty 20 % -> 200 %"
                       + (" (weights not printed)" if ctx.paper_vehicle else ""),
                       source='paper 000 sec "Robust performance analysis", Figs 10-12'),
        comparison_row("robust performance mu peak", ctx.paper("< 1"), d["mu_peak"],
                       "structured singular value upper bound (SLICOT AB13MD) over the frequency grid"
                       + ("; with rovlab's weights (the paper's are lost) and the MPC scaled at the "
                          f"paper's {OMEGA0:g} rad/s; see the next row for the scaling frequency's part"
                          if ctx.paper_vehicle else ""),
                       source='paper 000 sec "Robust performance analysis", Fig. 12'),
    ]
    # the design scaling's frequency moves the MPC and with it mu (rovlab scaled paper 000's MPC at
    # paper 001's 2 rad/s before each study's frequency got one home)
    other = study_parameters(ctx.vehicle, "mpc-velocity", OMEGA0) | {"omega0": PAPER001_OMEGA0}
    try:
        alt = hover_robustness(ctx.vehicle, omega=omega, params=other)[0].to_dict(curves=False)
        out.results["robust"]["mu_peak_at_paper001_omega0"] = alt["rp_peak"]
        out.comparisons.append(comparison_row(
            f"robust performance mu peak, MPC scaled at {PAPER001_OMEGA0:g} rad/s instead", ctx.paper("< 1"),
            alt["rp_peak"], f"the same MPC tuning and weights on the plant Edmunds-scaled at {PAPER001_OMEGA0:g} "
            f"rad/s (paper 001's frequency): robust stability peak {alt['rs_peak']:.3g}",
            source='paper 000 sec "Robust performance analysis", Fig. 12'))
    except DesignError as exc:
        out.comparisons.append(comparison_row(
            f"robust performance mu peak, MPC scaled at {PAPER001_OMEGA0:g} rad/s instead", ctx.paper("< 1"),
            "failed", str(exc), source='paper 000 sec "Robust performance analysis", Fig. 12'))
    if ctx.paper_vehicle:
        out.verdicts.append(verdict_row(
            "the MPC loop is robustly stable and performs robustly at hover (mu < 1)", "< 1",
            f"mu {d['mu_peak']:.3g}, RS peak {d['rs_peak']:.3g}",
            "reproduced" if d["mu_peak"] < 1 else ("partly" if d["rs_peak"] < 1 else "not reproduced"),
            f"robust stability holds (peak {d['rs_peak']:.3g}); robust performance "
            + ("holds" if d["mu_peak"] < 1 else "misses 1 with rovlab's weights (the paper's are lost)")
            + f" at the paper's {OMEGA0:g} rad/s scaling", 'paper 000 sec "Robust performance analysis", Figs 10-13'))
    # the two current limits: the loop's (stability) and the vehicle's (station keeping), and how
    # the reconstructed thruster heights move them
    from rovlab.studies.robust import GEOMETRY_STEP, current_limits, geometry_sensitivity

    mp = study_parameters(ctx.vehicle, "mpc-velocity", OMEGA0)
    lims = current_limits(ctx.vehicle, params=mp, quick=ctx.quick)
    if ctx.paper_vehicle:
        lims["geometry"] = geometry_sensitivity(ctx.vehicle, params=mp, quick=ctx.quick)
    out.results["current_limits"] = lims
    st, sk = lims["stability"], lims["station_keeping"]
    cur_src = 'paper 000 sec "Robust analysis on ROV subjected to underwater current", Fig. 14'
    geo = {}
    for g in lims.get("geometry", []):
        geo.setdefault(g["group"], {})[g["dz"]] = g

    def moves(key):
        return "; ".join(f"{grp} thrusters ({', '.join(rows[-GEOMETRY_STEP]['thrusters'])}) {GEOMETRY_STEP:g} m up / down: "
                         f"{rows[-GEOMETRY_STEP][key]:.3g} / {rows[GEOMETRY_STEP][key]:.3g} m/s"
                         for grp, rows in geo.items())

    out.comparisons += [
        comparison_row("current limit of the loop (stability)", ctx.paper("~3"), st["speed"],
                       (st["explanation"] or "") + (f".  Reconstructed geometry: {moves('stability')}" if geo else ""),
                       "m/s", source=cur_src),
        comparison_row(f"current limit of the vehicle (station keeping) at heading {sk['heading_deg']:g} deg", None,
                       sk["speed"], (sk["cause"] or "holds at every speed searched")
                       + (f".  Reconstructed geometry: {moves('station_keeping')}" if geo else ""), "m/s"),
        comparison_row("current limit of the vehicle (station keeping) at its best heading", None,
                       sk["best_heading_speed"], f"heading {sk['best_heading_deg']:.0f} deg of 72 tried; "
                       + (sk["best_heading_cause"] or "") + (f".  Reconstructed geometry: {moves('best_heading')}"
                                                             if geo else ""), "m/s"),
    ]
    if ctx.paper_vehicle:
        lo_hi = [sorted((rows[GEOMETRY_STEP]["stability"], rows[-GEOMETRY_STEP]["stability"])) + [grp]
                 for grp, rows in geo.items()]
        span = ", ".join(f"{a:.2g}-{b:.2g} m/s with the {grp} thrusters' reconstructed height +/-{GEOMETRY_STEP:g} m"
                         for a, b, grp in lo_hi if b - a > 1e-3) or "unmoved by the reconstructed thruster heights"
        out.verdicts.append(verdict_row(
            "the decentralized MPC stays robustly stable in currents up to about 3 m/s", "~3 m/s",
            f"{st['speed']:.3g} m/s (stability), {sk['speed']:.3g} m/s (thrust)", "refuted",
            f"the hover-designed loop loses stability at {st['speed']:.3g} m/s, where a transmission zero of the "
            f"current-linearised plant crosses s = 0 ({span}); before that the thrusters cannot hold station "
            f"above {sk['speed']:.2g} m/s ({sk['best_heading_speed']:.2g} m/s at the best heading), so no controller "
            "reaches 3 m/s", cur_src))
    finite = [c["speed"] for c in d["current_sweep"] if c["stable"]]
    out.comparisons.append(comparison_row(
        "Fig. 14: speeds with a finite H-infinity norm", ctx.paper("1-10 m/s (norm rising after 3)"), str(finite),
        "above the robust limit the loop is unstable, so its H-infinity norm is infinite (null in "
        "results.json; the peak gain is kept as linf_norm)", source=cur_src))
    kind = "thrust" if study.plant.input_labels[0].endswith("_cmd") else "commanded-force"
    out.text = (f"Unconstrained decentralized MPC in LTI form (states: observer estimate and command) "
                f"on the hover {kind} plant ({', '.join(study.plant.output_labels)}), Edmunds at {OMEGA0:g} rad/s; "
                f"current at {d['current_attack_deg']:g} deg attack and "
                f"{d['current_sideslip_deg']:g} deg sideslip, speeds {list(speeds)} m/s, the limit "
                "located by bisection.  Weights: rovlab's" + (" (paper 000's are lost)." if ctx.paper_vehicle else "."))
    return out


# ------------------------------------------------------------------------------ gain sweeps
#: one-at-a-time sweeps (paper 000 Figs 19-22: "the change in only one controller gain by a fixed
#: increment at any one time").  The MPC's p, Tp, R and alpha are swept as multiples of the base
#: design's (on the RRC ROV II: p 1-4, Tp 1-8 s, R 0.1-10, alpha 0-2), N by value; the per-channel
#: gains of the others by a factor on all channels' base gains (the study's, `study_parameters`,
#: completed by the design rule).
MPC_FACTORS = {"p": (0.5, 0.75, 1.0, 1.5, 2.0), "Tp": (1 / 3, 2 / 3, 1.0, 5 / 3, 8 / 3),
               "R": (0.1, 0.3, 1.0, 3.0, 10.0)}
#: alpha as multiples of p / 2 (0, 0.5, 1, 2 on the RRC ROV II, whose p is 2)
MPC_ALPHA = (0.0, 0.5, 1.0, 2.0)
MPC_N = (2, 3, 4, 6, 8)
#: paper 000 sec "Conclusion": "quite sensitive to some control parameters" (Figs 19-22 give curves only)
SENS_SOURCE = 'paper 000 sec "Conclusion", Figs 19-22'
#: a one-at-a-time sweep "sensitive" when its two-norm's max / min is at least this
SENSITIVE = 1.5
GAIN_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0)
#: the MPC is swept as paper 000 runs it, as a velocity controller (`mpc-velocity`, set point
#: `velocity_setpoint`); the others on the station-keeping step.  Both under the `current` preset.
SWEPT = {"MPC": ("mpc-velocity", None), "PID": ("pid", ("Kp", "Ki", "Kd")),
         "SMC": ("smc", ("lam", "K", "phi")), "P-PI": ("p-pi", ("Kp_pos", "Kp_vel", "Ki_vel"))}


def _toml_value(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (float, np.floating)):
        return "inf" if v == np.inf else ("-inf" if v == -np.inf else repr(float(v)))
    return repr(v)


def _base(vehicle, name, extra=None):
    """(the study's parameters, the design's effective parameters) of controller ``name``, with
    ``extra`` overrides of the study's parameters."""
    from rovlab.presets import design_controller

    given = study_parameters(vehicle, name, OMEGA0, **(extra or {}))
    return given, design_controller(vehicle, name, params=given, dt=0.01).parameters()


def _vehicle_file(vehicle) -> str:
    """The vehicle's file as an absolute path: a spec file resolves a relative path against its
    own folder (the report's ``sweeps/``), not the folder rovlab was started in."""
    from pathlib import Path

    p = Path(vehicle.source)
    return str(p.resolve()) if p.is_file() else vehicle.source


def _round(x, digits=6):
    return float(f"{x:.{digits}g}")


def sweep_values(vehicle, name, params, quick, extra=None):
    """({parameter: [(shown value, value given to the design)]}, fixed parameters) for one
    controller of paper 000's one-at-a-time sweeps (Figs 19-22): the swept ones around the base
    design, the others fixed at the study's values (with ``extra`` overrides)."""
    given, eff = _base(vehicle, name, extra)
    if params is None:  # the MPC: multiples of the base values
        p0, tp0, r0 = eff["p"][0][0], eff["Tp"][0], eff["R"][0][0]
        vals = {"p": [(_round(f * p0), _round(f * p0)) for f in MPC_FACTORS["p"]],
                "N": [(n, n) for n in MPC_N],
                "Tp": [(_round(f * tp0), _round(f * tp0)) for f in MPC_FACTORS["Tp"]],
                "alpha": [(_round(a * p0 / 2), _round(a * p0 / 2)) for a in MPC_ALPHA],
                "R": [(_round(f * r0), _round(f * r0)) for f in MPC_FACTORS["R"]]}
        if quick:
            vals = {k: v[::2] for k, v in vals.items()}
        fixed = {**given, "p": _round(p0), "N": int(eff["N"][0][0]), "Tp": _round(tp0), "R": _round(r0),
                 "alpha": float(given.get("alpha", 0.0))}
        return vals, fixed
    factors = (0.5, 1.0, 2.0) if quick else GAIN_FACTORS
    vals = {k: [(f, [_round(f * g) for g in np.atleast_1d(eff[k])]) for f in factors] for k in params}
    # one at a time: the swept gains' base values too, so that each sweep varies one gain of the
    # base design (not of the rule's design, which a gain left out would take)
    fixed = {**given, **{k: [_round(g) for g in np.atleast_1d(eff[k])] for k in params}}
    return vals, fixed


def gain_sweeps(ctx: StudyContext) -> StageOutput:
    """Two-norm of the velocity response against each gain, one at a time (paper 000 Figs 19-22).

    Runs on the sweep engine (`rovlab.studies.sweep`: case files, resume) in this process: each
    sweep's cases of one controller structure as one batch (the compiled laws in the compiled
    batched loop, the MPC's in the numpy-batched one), about 6 s of work for the 78 cases, which
    worker processes would add their start to while the report's figures take the other core.
    The raw case files are kept in the report under ``sweeps/``.
    """
    import json

    from rovlab.plot._figure import subplots

    from rovlab.studies.sweep import load_sweep_spec, run_sweep
    from rovlab.studies.sweep.engine import IN_PROCESS

    root = ctx.figures.parent / "sweeps"
    root.mkdir(parents=True, exist_ok=True)
    duration = 15.0 if ctx.quick else 60.0
    results, out = {}, StageOutput({})
    for label, (name, params) in SWEPT.items():
        values, fixed = sweep_values(ctx.vehicle, name, params, ctx.quick)
        spec_path = root / f"{name}.toml"
        over = [f"duration = {duration}"]
        if params is None:
            over.append(f"nu_ref = {_toml_value(list(velocity_setpoint(ctx.vehicle)))}")
        lines = [f"# written by rovlab reproduce for {ctx.vehicle.name}", f"vehicle = {_toml_value(_vehicle_file(ctx.vehicle))}",
                 f'controller = "{name}"', 'scenario = "current"', "", "[controller_params]",
                 *[f"{k} = {_toml_value(v)}" for k, v in fixed.items()], "",
                 "[scenario_overrides]", *over, "", "[sweep]", "one_at_a_time = true", "", "[grid]"]
        lines += [f'"controller.{k}" = {_toml_value([g for _, g in vs])}' for k, vs in values.items()]
        spec_path.write_text("\n".join(lines) + "\n")
        spec = load_sweep_spec(spec_path)
        run_sweep(spec, root / name, scheduler=IN_PROCESS, figures=bool(ctx.figure_formats))
        per = {}
        for case in spec.cases():
            rec = json.loads((root / name / "cases" / f"{case.case_id}.json").read_text())
            k = case.varied.split(".", 1)[1]
            shown = next(sv for sv, g in values[k] if _toml_value(g) == _toml_value(case.params[case.varied]))
            two = (sum(rec["metrics"]["two_norm"].values()) if rec["status"] == "ok" else None)
            per.setdefault(k, []).append({"value": shown, "two_norm": two,
                                          "stable": rec["status"] == "ok" and rec["metrics"]["stable"],
                                          **({} if rec["status"] == "ok" else {"error": rec["error"]})})
        results[label] = per
    def draw():
        fig, axes = subplots(1, len(results), figsize=(4.2 * len(results), 3.8))
        for ax, (label, per) in zip(np.atleast_1d(axes), results.items()):
            for k, pts in per.items():
                x = [p["value"] for p in pts]
                y = [np.nan if p["two_norm"] is None else p["two_norm"] for p in pts]
                ax.plot(x, y, "o-", label=k, ms=4)
            ax.set_xlabel("parameter value" if label == "MPC" else "factor on the base gains")
            ax.set_ylabel("two-norm of the velocity response")
            ax.set_title(label, fontsize=9)
            ax.set_xscale("log")
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
        fig.suptitle("Figs 19-22: one-at-a-time sweeps under current (rovlab.studies.sweep, batched)", fontsize=10)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        return fig

    stage_figure(ctx, draw, "fig19_22_gain_sweeps", "Figs 19-22: two-norm of the velocity response against each "
          "parameter, one at a time, for the MPC, PID, SMC and P-PI", out)
    out.results = {"gain_sweeps": results}
    out.tables = {"gain_sweeps": [{"controller": lab, "parameter": k, **p} for lab, per in results.items()
                                  for k, pts in per.items() for p in pts]}
    for lab, per in results.items():
        for k, pts in per.items():
            ok = [p for p in pts if p["two_norm"] is not None]
            if len(ok) >= 2:
                settled = [p for p in ok if p["stable"]]
                use = settled if len(settled) >= 2 else ok
                lo, hi = min(p["two_norm"] for p in use), max(p["two_norm"] for p in use)
                unsettled = [p["value"] for p in pts if not p["stable"]]
                out.comparisons.append(comparison_row(
                    f"{lab} {k}: two-norm range over the sweep", None, f"{lo:.3g} .. {hi:.3g}",
                    f"the paper shows the curves only; {100 * (hi / lo - 1):.0f} % variation over "
                    f"{pts[0]['value']:g} .. {pts[-1]['value']:g}"
                    + (f" (not settled, left out: {unsettled})" if unsettled and use is settled else
                       (f" (not settled at {unsettled})" if unsettled else ""))))
    spread = {k: (max(p["two_norm"] for p in pts if p["two_norm"] is not None and p["stable"])
                  / min(p["two_norm"] for p in pts if p["two_norm"] is not None and p["stable"]))
              for k, pts in results.get("MPC", {}).items()
              if sum(1 for p in pts if p["two_norm"] is not None and p["stable"]) >= 2}
    if spread:
        worst = max(spread, key=spread.get)
        _, eff = _base(ctx.vehicle, "mpc-velocity")
        rate = ", ".join(f"{x:.3g}" for x in np.atleast_1d(eff.get("dumax", [])))
        amp = ", ".join(f"{x:.3g}" for x in np.atleast_1d(eff.get("umax", [])))
        out.comparisons.insert(0, comparison_row(
            "MPC sensitivity to its parameters", ctx.paper("quite sensitive to some control parameters"),
            f"largest max/min ratio {spread[worst]:.3g} ({worst})",
            f"the paper's conclusion does not say which parameters; rovlab measures each: with the rate bound "
            f"active the velocity step is shaped by the constraints (rate {rate}, amplitude {amp}) more than by "
            "the tuning", source=SENS_SOURCE))
        if ctx.paper_vehicle:
            ok = spread[worst] >= SENSITIVE
            out.verdicts.append(verdict_row(
                "the decentralized MPC is quite sensitive to some of its parameters", "quite sensitive (no values)",
                f"two-norm max/min {spread[worst]:.3g} over the {worst} sweep",
                "reproduced" if ok else "not reproduced",
                f"read as 'sensitive' when one parameter's sweep moves the two-norm by a factor >= {SENSITIVE:g}; "
                + ", ".join(f"{k} {x:.3g}" for k, x in sorted(spread.items(), key=lambda kv: -kv[1])), SENS_SOURCE))
    sp = velocity_setpoint(ctx.vehicle)
    out.text = (f"One parameter at a time under the `current` scenario ({duration:g} s), the others at their "
                "base values (" + ("the RRC ROV II study's" if ctx.paper_vehicle else "the design rules'")
                + "): the MPC as a velocity controller (set point "
                + ", ".join(f"{NU_NAMES[i]} = {sp[i]:g}" for i in range(6) if sp[i])
                + " m/s), PID, SMC and P-PI on the station-keeping step.  Case files (each naming the vehicle) "
                "and sweep summaries under `sweeps/` in the report.")
    return out


STAGES = (
    Stage("coupling", "Coupling analysis at 10 rad/s (Figs 2-9)", coupling),
    Stage("robust", "Robust analysis and the current sweep (Figs 10-14)", robust),
    Stage("scaling_mpc", "Decentralized MPC with each design scaling (Figs 15-17)", scaling_comparison),
    Stage("table1", "MPC against PID, fuzzy, SMC and P-PI under current (Fig. 18, Table 1)", table1),
    Stage("gain_sweeps", "One-at-a-time gain sweeps on the batched sweep engine (Figs 19-22)", gain_sweeps),
)
