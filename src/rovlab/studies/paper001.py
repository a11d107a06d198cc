"""Paper 001's study end to end: modelling figures, coupling, H-infinity design, Table 2.

Chin, Lau, Low, Seet, *Dynamic modelling and cascaded controller design of a low-speed
maneuvering ROV* (the NTU RRC ROV II).  Each stage is a function ``stage(ctx) -> StageOutput``
over a `StudyContext` (vehicle, figure folder, quick mode, seed); `STAGES` lists them in the
order of the paper.  A stage returns JSON-ready results (they go to ``results.json`` under
``paper001``), tables (written as CSV), the figures it saved and the rows of the paper-vs-rovlab
comparison that REPRODUCTION.md prints, each with its explanation.

The paper's numbers used here are only those printed in it (``../shared/papers/README.md``); the
explanation of every difference is built from what rovlab computed, not written in advance.
"""

from __future__ import annotations

import numpy as np

from rovlab.signals import ETA_NAMES, NU_NAMES
from rovlab.studies.parameters import PAPER001_OMEGA0, coupling_analysis, study_parameters
from rovlab.studies.stage import Stage, StageOutput, StudyContext, comparison_row, stage_figure, verdict_row

#: paper 001 Table 2 (standard deviation of position; signs of the print are extraction artefacts)
PAPER_TABLE2 = {
    "PD-Hinf": dict(zip(ETA_NAMES, (0.0068, 0.6441, 0.0652, 0.0001, 0.0007, 0.0019))),
    "PD-LQG/LTR": dict(zip(ETA_NAMES, (0.0332, 0.4394, 0.0880, 0.0690, 0.0108, 0.050))),
    "PD": dict(zip(ETA_NAMES, (0.0456, 1.2076, 1.0409, 0.0113, 0.0015, 0.009))),
}
#: where paper 001 prints the added mass it compares strip theory with
AM_SOURCE = "paper 001 sec 3.2 a, eq 18 and Table 1"
#: rovlab controller behind each Table 2 row
TABLE2_CONTROLLERS = {"PD-Hinf": "pd-hinf", "PD-LQG/LTR": "pd-lqg-ltr", "PD": "pd"}
#: paper 001 Fig. 13 axis labels: Edmunds order at 2 rad/s
PAPER_EDMUNDS = {"omega0": 2.0, "output_order": ["p", "v", "q", "u", "r", "w"],
                 "input_order": ["tau_c4", "tau_c2", "tau_c6", "tau_c1", "tau_c5", "tau_c3"],
                 "blocks": [["p", "v", "q"], ["u", "r", "w"]]}
#: the Table 2 run (paper 001 sec 8); every choice the print leaves open is stated here
TABLE2_SETPOINT = (0.0, 0.0, 1.5, 0.0, 0.0, 0.0)
TABLE2_DRIFT = (20.0, 20.0)
TABLE2_UNCERTAINTY = {"added_mass": 1.2, "damping": 0.8}
TABLE2_NOISE = (0.002,) * 6 + (0.005,) * 3 + (0.002,) * 3


# ------------------------------------------------------------------------------ modelling
def added_mass(ctx: StudyContext) -> StageOutput:
    """Strip-theory added mass (paper 001 sec 3.2 a, eq 18; Table 1 components)."""
    from rovlab.model.strip_theory import (CylinderComponent, PAPER_ADDED_MASS, paper_comparison,
                                           strip_theory_added_mass)

    spec = ctx.vehicle.spec
    comps = [CylinderComponent.from_spec(c) for c in (spec.added_mass.components or ())]
    diag = np.diag(ctx.vehicle.M_A)
    names = tuple(PAPER_ADDED_MASS)
    if not comps:
        am = {n: {"paper": ctx.paper(PAPER_ADDED_MASS[n]), "rovlab": float(diag[i])} for i, n in enumerate(names)}
        return StageOutput({"added_mass": am, "source": f"vehicle file ({spec.added_mass.model}; no strip-theory "
                                                       "components)"},
                           tables={"added_mass": [{"coefficient": n, **am[n]} for n in names]},
                           comparisons=[comparison_row(n, am[n]["paper"], am[n]["rovlab"],
                                                       f"the vehicle file gives M_A ({spec.added_mass.model}); "
                                                       "no components to apply strip theory to",
                                                       source=AM_SOURCE if am[n]["paper"] is not None else "")
                                        for n in names],
                           text=f"{ctx.vehicle.name}: the vehicle file gives the added mass directly "
                                f"({spec.added_mass.model}), so there is no strip-theory estimate to compare.")
    res = strip_theory_added_mass(comps, rho=spec.environment.water_density,
                                  about=spec.added_mass.strip_theory_about)
    used = {n: float(diag[i]) for i, n in enumerate(names)}
    if ctx.paper_vehicle:
        rows = paper_comparison(res)
        am = {r["coefficient"]: {"paper": r["paper"], "rovlab": r["rovlab"]} for r in rows}
        table = [{k: r[k] for k in ("coefficient", "paper", "rovlab", "difference_percent", "reason")} for r in rows]
        comps_rows = [comparison_row(r["coefficient"], r["paper"], r["rovlab"], r["reason"], source=AM_SOURCE)
                      for r in rows]
    else:
        am = {n: {"paper": None, "rovlab": float(res.M_A[i, i])} for i, n in enumerate(names)}
        table = [{"coefficient": n, "strip_theory": float(res.M_A[i, i]), "used_in_model": used[n]}
                 for i, n in enumerate(names)]
        comps_rows = [comparison_row(n, None, float(res.M_A[i, i]),
                                     f"strip theory over the file's {len(comps)} components; the model uses "
                                     f"{used[n]:.4g} ({spec.added_mass.model})") for i, n in enumerate(names)]
    out = StageOutput({"added_mass": am, "about": res.about, "used_in_model": used}, tables={"added_mass": table})
    out.comparisons = comps_rows
    if ctx.paper_vehicle:
        diffs = {r["coefficient"]: r["difference_percent"] for r in rows}
        close = [k for k, d in diffs.items() if d is not None and abs(d) <= 15.0]
        out.verdicts.append(verdict_row(
            "strip theory over the components of Table 1 gives the printed added mass", "diagonal of eq 18",
            f"{len(close)} of {len(diffs)} within 15 %",
            "reproduced" if len(close) == len(diffs) else ("partly" if len(close) >= len(diffs) // 2 else "not reproduced"),
            "; ".join(f"{k} {d:+.0f} %" for k, d in diffs.items() if d is not None)
            + " (the components' positions and axes are reconstructed; X_udot's print is garbled, K_pdot tiny)",
            AM_SOURCE))
    out.text = ("Strip theory (eq 18) over the vehicle file's cylinders, 2-D coefficient 1, "
                f"about each {res.about.replace('_', ' ')}.  The simulation uses the vehicle file's "
                f"added-mass model ({spec.added_mass.model}).")
    return out


def drag(ctx: StudyContext) -> StageOutput:
    """Drag-test damping (paper 001 sec 3.2 c, eq 22-27)."""
    from rovlab.model.drag_test import PAPER_DRAG_COEFFICIENTS, paper_drag_coefficients

    lin = paper_drag_coefficients("linear")
    used = np.asarray(ctx.vehicle.params.Dl, float)
    quad = np.asarray(ctx.vehicle.params.Dq, float)
    rows = [{"coefficient": n, "paper": ctx.paper(float(p)), "linear_used": float(u), "quadratic_used": float(q),
             "unit": un}
            for n, p, u, q, un in zip(lin.names, PAPER_DRAG_COEFFICIENTS, used, quad, lin.units)]
    out = StageOutput({"drag": {r["coefficient"]: {"paper": r["paper"], "rovlab": r["linear_used"],
                                                   "quadratic": r["quadratic_used"]} for r in rows}},
                      tables={"drag": rows})
    same = ctx.paper_vehicle and np.allclose(used, PAPER_DRAG_COEFFICIENTS)
    out.comparisons = [comparison_row(r["coefficient"], r["paper"], r["linear_used"],
                                      "printed value used as the linear term, as the paper's eq 50 does"
                                      if same else f"the vehicle file's linear damping (quadratic "
                                      f"{r['quadratic_used']:.4g})",
                                      source="paper 001 sec 3.2 c, eq 27" if r["paper"] is not None else "")
                       for r in rows]
    nq = int(np.sum(quad > 0))
    if ctx.paper_vehicle:
        out.text = ("The print gives N s^2/m^2 (quadratic units) but the model of eq 50 uses them as "
                    "linear damping; rovlab does the same (the closed-loop settling of the paper needs "
                    "it).  " + ("Quadratic damping is zero." if nq == 0 else
                                f"The file adds quadratic damping in {nq} DOF."))
    else:
        out.text = (f"{ctx.vehicle.name}: linear damping in {int(np.sum(used > 0))} DOF and quadratic damping in "
                    f"{nq} DOF, from the vehicle file (the drag test of eq 22-27 is not repeated; "
                    "`rovlab.model.drag_test` derives either form from test data).")
    return out


def thrusters(ctx: StudyContext) -> StageOutput:
    """Thruster step responses at the operating voltage and 3/4, 1/2 of it (paper 001 Fig. 9)."""
    from rovlab.plot.results import plot_thruster_responses
    from rovlab.studies.thruster_response import thruster_step_responses

    resp = thruster_step_responses(ctx.vehicle, n=201 if ctx.quick else 401)
    out = StageOutput({"thrusters": resp.to_dict()})
    volts_txt = ", ".join(f"{V:g}" for V in resp.volts)
    stage_figure(ctx, lambda: plot_thruster_responses(resp), "fig09_thruster_responses",
                 f"Fig. 9: thrust after a voltage step to {volts_txt} V, first-order design model (eq 39)"
                 + (" and propeller + DC-motor model (eq 29-38)" if resp.dc_motor is not None else ""), out)
    tm = ctx.vehicle.spec.thruster_model
    fmax = float(ctx.vehicle.allocation.f_max[0])
    name0 = ctx.vehicle.thruster_names[0]
    from rovlab.model.thrusters import voltage_gain

    for k, V in enumerate(resp.volts):
        g = float(voltage_gain(tm.voltage_gain.voltage, tm.voltage_gain.gain, V)) if tm.voltage_gain else 1.0
        fo = resp.steady["first_order"][k]
        if ctx.paper_vehicle:
            # eq 39 as printed: G_T = 0.97 g_T(V) / (0.2 s + 1) on a demand scaled 70 N <-> 40 V
            paper = 0.97 * g * fmax * V / tm.operating_voltage
            why = (f"paper column: eq 39 evaluated (0.97 x g_T = {g:g} x {fmax:g} N x {V:g}/{tm.operating_voltage:g}; "
                   "Fig. 9's curves themselves are lost); the first-order model is eq 39")
        else:
            paper = None
            why = (f"{name0}: gain {tm.gain:g} x g_T({V:g} V) = {g:.4g} x {fmax:g} N x {V:g}/{tm.operating_voltage:g} V "
                   f"(the file's table), time constant {tm.time_constant:g} s")
        src = "paper 001 sec 3.3, eq 39" if paper is not None else ""
        out.comparisons.append(comparison_row(f"steady thrust at {V:g} V, first order", paper, fo, why, "N",
                                              source=src))
        if resp.dc_motor is not None:
            dc = resp.steady["dc_motor"][k]
            out.comparisons.append(comparison_row(
                f"steady thrust at {V:g} V, DC motor", paper, dc,
                "motor constants from the vehicle file"
                + (" (not printed: J_m, K_m, R_m, K_v chosen to match eq 39 at 40 V and tau = 0.2 s; away from "
                   "40 V the motor model follows its own curve)" if ctx.paper_vehicle else ""), "N", source=src))
    out.text = (("The paper compares its first-order approximation with tank data that are not in the text; "
                 "rovlab compares its two thruster models." if ctx.paper_vehicle else
                 f"{ctx.vehicle.name}: one thruster ({name0}) driven at {volts_txt} V from rest")
                + ("" if resp.dc_motor is not None else "; the vehicle file has no DC-motor constants, so only "
                   "the first-order model is shown") + ".")
    return out


def tether(ctx: StudyContext) -> StageOutput:
    """Tether force against boat drift with the cubic fit (paper 001 eq 40-42)."""
    from rovlab.plot.results import plot_tether_drift
    from rovlab.studies.tether_drift import tether_force_vs_drift

    if ctx.vehicle.spec.tether is None:
        return StageOutput({"tether": None}, text="The vehicle file has no tether.")
    drifts = np.linspace(0.0, 20.0, 11 if ctx.quick else 21)
    td = tether_force_vs_drift(ctx.vehicle, drifts)
    d = td.to_dict()
    out = StageOutput({"tether": d}, tables={"tether_force": [
        {"drift_m": float(x), "fx_drift_x": float(fx[0]), "fy_drift_x": float(fx[1]), "fz_drift_x": float(fx[2]),
         "fx_drift_y": float(fy[0]), "fy_drift_y": float(fy[1]), "fz_drift_y": float(fy[2])}
        for x, fx, fy in zip(td.drifts, td.forces_x, td.forces_y)]})
    stage_figure(ctx, lambda: plot_tether_drift(td), "tether_force_vs_drift",
          "Tether force on the ROV against boat drift: catenary solver and the cubic fit (eq 41-42)", out)
    t = ctx.vehicle.spec.tether
    wl = float(t.weight_per_length * t.length)
    share = d["fz_at_20m_drift"] / wl if wl > 0 else float("nan")
    out.comparisons.append(comparison_row(
        "f_z at 20 m drift", ctx.paper(">300"), d["fz_at_20m_drift"],
        f"the two end forces of a hanging cable carry its whole weight ({wl:.0f} N); with the ROV at "
        f"{td.rov_depth:g} m of a {t.length:g} m cable the ROV's end takes {100 * share:.0f} % of it, nearly "
        "independent of the drift"
        + (f".  A slack cable's ROV end takes about W_c (L - h) / 2, below W_c L = {wl:.0f} N at any depth and "
           "less the deeper the ROV (depth not printed; 100 m assumed); only the boat end, holding the rest "
           "and the horizontal pull, can exceed it.  The paper's bias C_z = 300 N (eq 41-42) is the whole "
           "cable's weight, the force of a cable hanging entirely from one end" if ctx.paper_vehicle else ""),
        "N", source="paper 001 sec 3.4, text after eq 42"))
    if ctx.paper_vehicle:
        out.verdicts.append(verdict_row(
            "the tether's vertical force on the ROV rises to over 300 N at 20 m boat drift", "> 300 N",
            f"{d['fz_at_20m_drift']:.0f} N", "not reproduced",
            f"the printed cable (300 m, 1 N/m) weighs {wl:.0f} N in all; a slack cable's ROV end takes about "
            "W_c (L - h) / 2 (100 N at the assumed 100 m) at any drift up to 20 m; the paper's bias of 300 N is the "
            "whole cable's weight", "paper 001 sec 3.4, text after eq 42"))
    out.comparisons.append(comparison_row("cubic fit, largest error", None, d["max_fit_error"],
                                "eq 41-42 fitted to the solver over 0-20 m drift", "N"))
    return out


def linear_validation(ctx: StudyContext) -> StageOutput:
    """Linear against nonlinear model about nu0 = 0.1 (paper 001 Fig. 11)."""
    from rovlab.plot.results import plot_linear_vs_nonlinear
    from rovlab.studies.linear_validation import linear_vs_nonlinear

    val = linear_vs_nonlinear(ctx.vehicle, duration=10.0 if ctx.quick else 40.0)
    out = StageOutput({"linear_validation": val.to_dict()})
    stage_figure(ctx, lambda: plot_linear_vs_nonlinear(val), "fig11_linear_vs_nonlinear",
                 "Fig. 11: body velocities of the nonlinear model and of the linear model about "
                 f"nu0 = 0.1, driven by {val.drive}", out)
    for n in NU_NAMES:
        out.comparisons.append(comparison_row(f"max |nonlinear - linear| {n}", None, val.max_error[n],
                                              "the paper shows the gap only graphically; the linear model "
                                              "drifts in the angular rates as the attitude leaves eta0"))
    out.text = f"Drive: {val.drive}." + ("" if val.status == "ok" else f"  {val.status}.")
    return out


# ------------------------------------------------------------------------------ coupling
def coupling(ctx: StudyContext) -> StageOutput:
    """Coupling before and after Edmunds scaling at 2 rad/s (paper 001 Figs 12-14)."""
    from rovlab.coupling.frequency import frequency_grid
    from rovlab.plot.coupling import write_coupling_figures

    omega = frequency_grid(n=200) if ctx.quick else None
    an, plant_why = coupling_analysis(ctx.vehicle, PAPER001_OMEGA0, omega)
    plant = an.plant
    d = an.to_dict()
    if "edmunds" not in d:
        return StageOutput({"coupling": {"plant": plant, "rank": d["rank"], "notes": list(an.notes)}},
                           text=f"Edmunds scaling could not be designed for {plant_why}: " + "; ".join(an.notes))
    e = d["edmunds"]
    sc = an.scalings["edmunds"]
    outs, ins = sc.scaled_labels()
    blocks = e["block_labels"]
    out = StageOutput({"edmunds": {"omega0": PAPER001_OMEGA0, "output_order": list(outs), "input_order": list(ins),
                                   "blocks": blocks, "pairs": e["pairs"]},
                       "coupling": {"plant": plant, **{k: d[k] for k in ("rank", "rga_number", "perron_root_db",
                                                                         "unscaled") if k in d}}})
    fig_dir = ctx.figures / "coupling_paper001"
    captions = {"nyquist_before": "Fig. 12: Nyquist array with Gershgorin discs before scaling",
                "nyquist_after_edmunds": "Nyquist array after Edmunds scaling at 2 rad/s",
                "step_scaled": "Fig. 13: step responses of the Edmunds-scaled, reordered plant",
                "block_dominance": "Fig. 14: block dominance measure before and after Edmunds scaling"}
    for stem in write_coupling_figures(an, fig_dir, only=set(captions), formats=ctx.figure_formats):
        out.figures.append((f"coupling_paper001/{stem}", captions.get(stem, stem.replace("_", " "))))
    fr = d.get("frequency", {}).get("block_offdiagonal_gain", {})
    before = float(np.max(fr["before"])) if fr else None
    after = float(np.max(fr["after"])) if fr else None
    inertia = ctx.vehicle.spec.rigid_body.inertia
    products = [n for n in ("Ixy", "Ixz", "Iyz") if getattr(inertia, n) != 0.0]
    ties = [f"{a}/{b}" for (a, b) in _tied_columns(an.G0, an.input_labels)]
    if ctx.paper_vehicle:
        same_blocks = sorted(map(sorted, blocks)) == sorted(map(sorted, PAPER_EDMUNDS["blocks"]))
        swapped = sorted(sorted({"q": "r", "r": "q"}.get(x, x) for x in b) for b in blocks) == \
            sorted(map(sorted, PAPER_EDMUNDS["blocks"]))
        order_why = ("same blocks as the paper" if same_blocks else
                     ("the paper's blocks with q and r exchanged: its q-N / r-M pairings are physically odd "
                      "(likely a labelling slip; paper 001 sec 5 itself calls the fourth output \"(q)\"); "
                      "rovlab pairs q with M and r with N" if swapped else "different blocks: see the coupling figures"))
    else:
        order_why = (f"the pairing Edmunds' search finds for this vehicle, in two blocks of "
                     f"{' and '.join((str(len(b)) for b in blocks))} as paper 001 uses two")
    out.comparisons += [
        comparison_row("Edmunds output order", ctx.paper(" ".join(PAPER_EDMUNDS["output_order"])), " ".join(outs),
                       order_why, source="paper 001 sec 5, text after eq 54 and Fig. 13"),
        comparison_row("Edmunds input order", ctx.paper(" ".join(PAPER_EDMUNDS["input_order"])), " ".join(ins),
                       "inputs follow the pairing of the outputs"
                       + (f"; tied (proportional) columns {', '.join(ties)} make those pairings a tie, broken "
                          "toward the original order" if ties else ""),
                       source="paper 001 sec 5, text after eq 54"),
        comparison_row("block off-diagonal gain before", ctx.paper("~1e-3"), before,
                       "largest over the grid" + ("; the paper's axis reads about 1e-3" if ctx.paper_vehicle else ""),
                       source="paper 001 sec 5, Fig. 14"),
        comparison_row("block off-diagonal gain after", ctx.paper("~1e-16"), after,
                       (f"the residual comes from the products of inertia {', '.join(products)}"
                        + ("; with the paper's diagonal-inertia approximation it is round-off" if ctx.paper_vehicle
                           else "")) if products else
                       "no products of inertia: what is left couples the blocks through the restoring terms "
                       "or the thrusters", source="paper 001 sec 5, Fig. 14"),
    ]
    if ctx.paper_vehicle:
        out.verdicts.append(verdict_row(
            "Edmunds scaling at 2 rad/s pairs the outputs into two blocks {p, v, q} | {u, r, w}",
            " ".join(PAPER_EDMUNDS["output_order"]), " ".join(outs),
            "reproduced" if same_blocks else ("partly" if swapped else "not reproduced"),
            order_why, "paper 001 sec 5, text after eq 54 and Fig. 13"))
        if after is not None:
            out.verdicts.append(verdict_row(
                "after scaling the blocks are decoupled (off-diagonal block gain ~1e-16, Fig. 14)", "~1e-16",
                f"{after:.2g}", "reproduced" if after < 1e-10 else "partly",
                "round-off" if after < 1e-10 else f"the residual comes from the products of inertia {', '.join(products)}",
                "paper 001 sec 5, Fig. 14"))
    out.text = (f"{plant_why[0].upper() + plant_why[1:]}, rank {d['rank']} of {an.n}, "
                f"{len(an.omega)} frequencies, Edmunds at {PAPER001_OMEGA0:g} rad/s.")
    return out


def _tied_columns(G0, labels, tol: float = 1e-9) -> list:
    """Pairs of exactly proportional columns of G0 (their pairings are ties)."""
    G = np.asarray(G0)
    out = []
    for i in range(G.shape[1]):
        for j in range(i + 1, G.shape[1]):
            a, b = G[:, i], G[:, j]
            na, nb = np.linalg.norm(a), np.linalg.norm(b)
            if na > 0 and nb > 0 and abs(abs(np.vdot(a, b)) - na * nb) <= tol * na * nb:
                out.append((labels[i], labels[j]))
    return out


# ------------------------------------------------------------------------------ H-infinity
def hinf_design(ctx: StudyContext) -> StageOutput:
    """The H-infinity inner velocity loop: weights, S and KS, Hankel SVs, reduction (sec 7)."""
    from rovlab.plot._figure import subplots

    from rovlab.control.reduction import compare_reductions, hankel_singular_values
    from rovlab.presets import design_controller

    vd = design_controller(ctx.vehicle, "pd-hinf", params=study_parameters(ctx.vehicle, "pd-hinf", PAPER001_OMEGA0))
    d = vd.design.inner
    order_kept = int(d.reduced_K_.nstates)
    w = np.logspace(-3, 3, 150 if ctx.quick else 400)
    def draw():
        sp = d.sigma_plots(w)
        fig, axes = subplots(1, 3, figsize=(13, 3.8))
        for ax, key, bound, title in ((axes[0], "S", "inv_W1", "sensitivity S"),
                                      (axes[1], "KS", "inv_W2", "input sensitivity KS"),
                                      (axes[2], "W_delta_KS", None, "robust stability W_delta K S")):
            ax.loglog(w, sp[key][:, 0], label=f"max sigma({key})")
            ax.loglog(w, sp[key][:, -1], ":", label=f"min sigma({key})")
            if bound:
                ax.loglog(w, sp[bound][:, -1], "k--", lw=0.8, label=f"gamma / sigma({bound[4:]})")
            else:
                ax.axhline(1.0, color="k", ls="--", lw=0.8, label="0 dB")
            ax.set_xlabel("frequency (rad/s)")
            ax.set_title(title, fontsize=9)
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
        kind = "thrust" if vd.plant.inputs == "thrust" else "commanded-force"
        fig.suptitle(f"H-infinity inner loop on the Edmunds-scaled {kind} plant: gamma = {d.gamma_:.3g}", fontsize=10)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        return fig

    out = StageOutput({})
    stage_figure(ctx, draw, "hinf_sensitivities", "Paper 001 Fig. 16 style: S, KS and the robust-stability "
          "function W_delta K S with the weight bounds", out)
    hsv = hankel_singular_values(d.K_)
    def draw_hsv():
        fig, ax = subplots(figsize=(6, 3.5))
        ax.semilogy(np.arange(1, len(hsv) + 1), np.where(np.isfinite(hsv), hsv, np.nan), "o")
        ax.axvline(order_kept + 0.5, color="k", ls="--", lw=0.8, label=f"order {order_kept} kept")
        ax.set_xlabel("state")
        ax.set_ylabel("Hankel singular value")
        ax.set_title(f"Hankel singular values of the order-{d.order_} controller", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        return fig

    stage_figure(ctx, draw_hsv, "hinf_hankel_singular_values", "Hankel singular values of the full-order "
          "H-infinity controller and the reduced order", out)
    orders = sorted({o for o in (order_kept, max(1, order_kept - 4), max(1, order_kept - 8)) if o < d.order_},
                    reverse=True)
    cmp_ = compare_reductions(d.K_, d.G_, orders, P=d.P_)
    rows = [{k: (None if v is None else (float(v) if isinstance(v, (float, np.floating)) else v))
             for k, v in r.items() if k != "hsv"} for r in cmp_.rows]
    red = next((r for r in rows if r["method"] == "balanced" and r["order"] == order_kept), None)
    out.results = {"hinf": {"gamma": float(d.gamma_), "gamma_opt": float(d.gamma_opt_),
                            "order_full": int(d.order_), "order_reduced": int(d.reduced_K_.nstates),
                            "closed_loop_hinf_norm": float(d.closed_loop_hinf_norm_),
                            "robust_stability_margin": float(d.robust_stability_margin_),
                            "reduced_closed_loop_hinf_norm": None if red is None else red["cl_hinf"],
                            "hankel_singular_values": [float(x) for x in hsv]}}
    out.tables = {"hinf_reduction": rows}
    modal = {r["order"]: r for r in rows if r["method"] == "modal"}
    bal = {r["order"]: r for r in rows if r["method"] == "balanced"}
    pl = vd.plant
    chan = ", ".join(pl.output_labels)
    ins = f"{pl.ninputs} thrust demands" if pl.inputs == "thrust" else f"{pl.ninputs} commanded forces"
    lag = ", thruster lags as states" if pl.thruster_states else ""
    out.comparisons = [
        comparison_row("controller order (full)", ctx.paper(54), int(d.order_),
                       f"rovlab designs on the square channel of the controlled DOFs ({ins} -> {chan}{lag}; "
                       "positions removed as unobservable)"
                       + ("; the paper does not say on which plant its order-54 controller was designed"
                          if ctx.paper_vehicle else ""), source="paper 001 sec 7, text before Fig. 16"),
        comparison_row("controller order (reduced)", ctx.paper(20), order_kept,
                       "balanced truncation (the paper: modal truncation); the reduced loop is checked stable",
                       source="paper 001 sec 7, text before Fig. 16"),
        comparison_row("closed-loop H-infinity norm", ctx.paper("< 1 (gamma not printed)"), float(d.closed_loop_hinf_norm_),
                       "||F_l(P, K)||_inf recomputed with AB13DD, <= gamma", source="paper 001 sec 7, eq 57-63"),
        comparison_row("robust stability ||W_delta K S||_inf", ctx.paper("< 1 (below 0 dB)"),
                       float(d.robust_stability_margin_),
                       f"additive uncertainty weight: gain 0.1, low pass at "
                       f"{vd.parameters().get('weight_options', {}).get('wdelta_corner', 10.0):g} rad/s"
                       + (" (not printed)" if ctx.paper_vehicle else ""), source="paper 001 sec 7, S and KS plots"),
    ]
    for o in orders:
        if o in modal and o in bal:
            out.comparisons.append(comparison_row(
                f"order {o}: ||K - K_r||_inf balanced vs modal", None,
                f"{bal[o]['k_error_inf']:.3g} vs {modal[o]['k_error_inf']:.3g}",
                "the paper chose modal truncation; rovlab measures both (balanced truncation has the "
                "2 sum(HSV) error bound)"))
    if ctx.paper_vehicle:
        src7 = "paper 001 sec 7, text before Fig. 16"
        out.verdicts += [
            verdict_row("the H-infinity inner loop meets its mixed-sensitivity bound (gamma < 1)", "< 1",
                        f"gamma {d.gamma_:.3g}, closed loop {d.closed_loop_hinf_norm_:.3g}",
                        "reproduced" if d.closed_loop_hinf_norm_ < 1 else "not reproduced",
                        "closed-loop norm recomputed with AB13DD; rovlab's weights (paper 001's W1 read literally is "
                        "degenerate)", "paper 001 sec 7, eq 57-63"),
            verdict_row("the controller's order is reduced from 54 to 20", "54 -> 20",
                        f"{int(d.order_)} -> {order_kept}", "partly",
                        "rovlab's plant is the four controlled channels with the thruster lags (the paper's plant and "
                        "weights are not fully given), so the full order differs; 20 is kept by balanced truncation",
                        src7)]
    wo = vd.parameters().get("weight_options", {})
    out.text = ("Mixed sensitivity with textbook weights (paper 001's W1 read literally as a high "
                "pass on S gives a degenerate problem: see `HinfMixedSensitivityDesign`), bandwidth "
                f"{wo.get('bandwidth', 1.0):.3g} rad/s on the plant Edmunds-scaled at {vd.omega0:g} rad/s; "
                "design: `rovlab.presets.design_controller(vehicle, 'pd-hinf')` with "
                + ("the RRC ROV II study's values." if ctx.paper_vehicle else "the design rule's values."))
    return out


# ------------------------------------------------------------------------------ Table 2
#: the readings of Table 2's unstated values examined (`table2_readings`); "feasible" is the one
#: the report's Table 2 uses, "literal" is kept beside it
TABLE2_READINGS = ("literal", "feasible", "deeper")
#: a reading is feasible when the static tether pull takes at most this share of the thrust
TABLE2_FEASIBLE_SHARE = 0.5


def vertical_thrust_capacity(vehicle, down: bool = False) -> float:
    """Largest upward (``down``: downward) force (N) the thrusters can deliver in steady state
    (z down: upward is -Z)."""
    al = vehicle.allocation
    gain = 1.0 if vehicle.thruster_model == "static" else float(vehicle.params.tp[0, 1])
    Tz = np.asarray(al.T)[2] * (1.0 if down else -1.0)
    return gain * float(np.sum(np.maximum(Tz * al.f_max, Tz * al.f_min)))


def table2_readings(vehicle) -> dict:
    """The readings of paper 001 sec 8's unstated values under which Table 2 is run or judged.

    The print gives the cable (sec 3.4: 300 m, W_c = 1 N/m, d = 0.014 m, 662.2 kg/m^3) but not
    the ROV's depth, nor how the vehicle carries the tether's static load.  A slack cable
    hanging between the boat and the ROV puts the weight of the arm below the ROV on it: about
    W_c (L - h) / 2 at depth h (100 N at the assumed 100 m, more than the 96 N the RRC ROV II's
    inclined pair lifts), so the literal reading asks the impossible.  Each reading is
    returned with its vehicle file changes, the static pull and the thrust that opposes it, and
    why it is plausible:

    - ``literal``: the file as shipped (W_c wet, ROV at its ``tether.rov_depth``, neutral).
    - ``feasible``: the vehicle trimmed for its tether's static load (buoyancy raised by the
      pull at zero drift), so that the drift's change of force is the disturbance: how a
      tethered ROV is operated, and what the paper's "disturbance" (sec 3.4, "due to the change
      in boat's position") and its controllers' station keeping (Fig. 17, Table 2) imply.
    - ``deeper``: the ROV at the depth where the slack cable's pull takes `TABLE2_FEASIBLE_SHARE`
      of the lift (the depth is not printed; paper 000 quotes 100 m as the vehicle's
      "current operating depth" (sec "ROV model descriptions"), so this one goes beyond it).
    - ``cable_in_air`` (statics only, not simulated): W_c = 1.00 N/m is exactly the cable's
      weight in *air* (662.2 kg/m^3 x g x pi 0.014^2 / 4); in sea water it floats, so the cable
      rises from the ROV to the surface and pulls it up by |w_wet| h.  rovlab's catenary
      (eq 40, Sagatun's method) needs a sinking cable, so this reading gets its static figure
      only.
    """
    t = vehicle.spec.tether
    if t is None:
        return _judged({"literal": {"changes": {}, "why": "the vehicle file has no tether", "pull_z": 0.0,
                                    "capacity": vertical_thrust_capacity(vehicle)}})
    from rovlab.sim.tether import with_tether

    up, down = vertical_thrust_capacity(vehicle), vertical_thrust_capacity(vehicle, down=True)
    fz = float(with_tether(vehicle).tether_fit.force(0.0, 0.0)[2])   # + down on the ROV
    W = float(vehicle.spec.weight)
    from rovlab.studies.parameters import is_paper_vehicle

    paper = is_paper_vehicle(vehicle)
    out = {"literal": {"changes": {}, "pull_z": fz, "capacity": up if fz > 0 else down,
                       "why": f"the file as it is: W_c = {t.weight_per_length:g} N/m in water, ROV at "
                              f"{t.rov_depth:g} m" + (" (assumed), neutrally buoyant (paper 001 sec 3.2 d)" if paper else
                                                      f", buoyancy {vehicle.spec.rigid_body.buoyancy:g} N")}}
    B = float(vehicle.spec.rigid_body.buoyancy) + fz
    trim = {"rigid_body.buoyancy": B}
    if abs(B - W) > 0.1 * W:
        trim["rigid_body.allow_buoyancy_mismatch"] = True
    out["feasible"] = {"changes": trim, "pull_z": 0.0, "capacity": up,
                       "why": f"the vehicle trimmed for its tether: buoyancy raised by the {fz:.1f} N static pull "
                              "at zero drift, so the drift's change of force is the disturbance (how a tethered "
                              "ROV is operated; paper 001 sec 3.4 calls the tether force a disturbance 'due to the "
                              "change in boat's position', and its controllers hold station in Fig. 17)"}
    # the slack cable's ROV-end pull is w (L - h) / 2: the depth where it is the feasible share
    w = float(t.weight_per_length)
    h = t.length - 2.0 * TABLE2_FEASIBLE_SHARE * up / w
    if t.rov_depth < h < t.length:
        h = float(np.ceil(h / 10.0) * 10.0)
        out["deeper"] = {"changes": {"tether.rov_depth": h}, "pull_z": w * (t.length - h) / 2.0, "capacity": up,
                         "why": f"the ROV at {h:g} m, where the slack cable's pull w (L - h) / 2 is at most "
                                f"{100 * TABLE2_FEASIBLE_SHARE:g} % of the lift (the depth is not printed; beyond the "
                                "100 m 'current operating depth' of paper 000 sec \"ROV model descriptions\")"}
    rho_c, g = float(t.density), float(vehicle.spec.environment.gravity)
    area = np.pi * t.diameter ** 2 / 4.0
    in_air = rho_c * g * area
    wet = in_air - float(vehicle.spec.environment.water_density) * g * area
    if abs(in_air - w) <= 0.02 * w and wet < 0:
        out["cable_in_air"] = {"changes": {}, "pull_z": wet * t.rov_depth, "capacity": down, "simulated": False,
                               "why": f"W_c = {w:g} N/m read as the weight in air ({rho_c:g} kg/m^3 x g x pi d^2 / 4 = "
                                      f"{in_air:.3g} N/m): in water the cable floats ({wet:.3g} N/m) and lifts the ROV "
                                      f"by about {abs(wet) * t.rov_depth:.0f} N at {t.rov_depth:g} m; not simulated "
                                      "(rovlab's catenary needs a sinking cable)"}
    return _judged(out)


def _judged(readings: dict) -> dict:
    """Each reading with the share of the opposing thrust its static pull takes, and feasible."""
    for r in readings.values():
        r.setdefault("simulated", True)
        r["share"] = abs(r["pull_z"]) / r["capacity"] if r["capacity"] > 0 else (0.0 if r["pull_z"] == 0 else float("inf"))
        r["feasible"] = r["share"] <= 1.0
    return readings


def table2_reading(vehicle, reading: str = "feasible", *, duration: float = 100.0, seed: int = 0,
                   params: dict | None = None, setpoint=None, drift=None, uncertainty: dict | None = None,
                   keep_results: bool = False) -> dict:
    """Table 2's run (paper 001 sec 8) on one reading of its unstated values (`table2_readings`).

    ``params`` ({controller name: overrides of the study's parameters}), ``setpoint`` (6 pose
    values), ``drift`` (the boat's (dx, dy), m) and ``uncertainty`` ({added_mass, damping}
    factors) give other readings of the run's lost values (defaults `TABLE2_SETPOINT`,
    `TABLE2_DRIFT`, `TABLE2_UNCERTAINTY`).

    Returns
    -------
    dict : ``std_pose`` {label: {x..psi}} (the table), ``ranking`` (labels by the norm of the x,
        y, z spreads, smallest first), ``saturated_fraction`` {label: share of the samples with a
        thrust demand at its limit}, ``final_pose_error`` {label: {x..psi}}, ``stable``,
        ``assumed`` (the reading: its changes, static pull, thrust, why) and, with
        ``keep_results``, the SimResults under ``results`` (not JSON).
    """
    from rovlab.errors import InputError
    from rovlab.metrics.performance import performance_metrics
    from rovlab.presets import design_controller
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.simulate import simulate
    from rovlab.sim.tether import with_tether

    readings = table2_readings(vehicle)
    if reading not in readings:
        raise InputError(f"Table 2 reading {reading!r}: this vehicle has {', '.join(readings)}")
    rd = readings[reading]
    if not rd["simulated"]:
        raise InputError(f"Table 2 reading {reading!r} is statics only: {rd['why']}")
    v = vehicle.with_fields(rd["changes"]) if rd["changes"] else vehicle
    has_tether = v.spec.tether is not None
    setpoint = tuple(float(x) for x in (TABLE2_SETPOINT if setpoint is None else setpoint))
    drift = tuple(float(x) for x in (TABLE2_DRIFT if drift is None else drift))
    plant = (with_tether(v) if has_tether else v).perturbed(**(TABLE2_UNCERTAINTY if uncertainty is None
                                                               else uncertainty))
    sc = Scenario(duration=duration, eta_ref=setpoint, x0=tuple(np.r_[np.zeros(6), setpoint]),
                  tether=has_tether, boat_drift=drift, drift_time=20.0, noise_std=TABLE2_NOISE,
                  seed=seed, name=f"paper001-table2-{reading}")
    n = int(round(duration / sc.dt))
    out = {"std_pose": {}, "saturated_fraction": {}, "final_pose_error": {}, "stable": {}, "metrics": {},
           "assumed": {k: rd[k] for k in ("changes", "pull_z", "capacity", "share", "why")}}
    results = {}
    for label, name in TABLE2_CONTROLLERS.items():
        # designed on the nominal vehicle of the reading; simulated on the perturbed one
        c = design_controller(v, name, params=study_parameters(v, name, PAPER001_OMEGA0,
                                                               **(params or {}).get(name, {})), dt=0.01).controller
        r = simulate(plant, c, sc)
        m = performance_metrics(r, plant)
        out["std_pose"][label] = m["std_pose"]
        out["saturated_fraction"][label] = m["saturated_samples"] / n
        err = r.groups["state"].values[-1, 6:12] - np.asarray(setpoint)
        out["final_pose_error"][label] = dict(zip(ETA_NAMES, map(float, err)))
        out["stable"][label] = bool(m["stable"])
        out["metrics"][label] = {k: m[k] for k in ("stable", "saturated_samples", "final_position_error",
                                                   "max_abs_thrust", "constraint_violations")}
        results[label] = r
    out["ranking"] = sorted(out["std_pose"], key=lambda k: np.linalg.norm([out["std_pose"][k][a] for a in "xyz"]))
    if keep_results:
        out["results"], out["plant"] = results, plant
    return out


#: the parametric-uncertainty campaign around Table 2's reading: added-mass and damping factors
#: drawn uniformly in these ranges (Table 2's own reading, 1.2 and 0.8, at their centres)
TABLE2_CAMPAIGN = {"added_mass": (1.0, 1.4), "damping": (0.6, 1.0)}


def table2_uncertainty(vehicle, reading: str = "feasible", *, n: int = 64, duration: float = 100.0,
                       seed: int = 0, ranges: dict | None = None) -> dict:
    """Table 2's run under parametric uncertainty: ``n`` draws of the added-mass and damping
    factors (`TABLE2_CAMPAIGN`), the three controllers designed on the nominal vehicle of the
    reading and simulated on every drawn one, all 3 n runs in one batch
    (`rovlab.sim.batch.simulate_batch`), each with its own noise seed.

    Returns
    -------
    dict : ``draws`` (the factors), ``spread`` {label: norm of the x, y, z spreads per draw},
        ``quantiles`` {label: {q05, q50, q95}}, ``first`` {label: share of the draws in which it has
        the smallest spread}, ``worst`` {label: the largest spread with its draw}, ``diverged``
        {label: draws whose run diverged}, ``not_settled`` {label: draws that did not meet the
        metrics' stability criterion (`rovlab.metrics.performance`)} with ``not_settled_why`` (the
        criterion's summary of the first), ``allocation`` (what the batch allocated with).
    """
    from rovlab.errors import InputError
    from rovlab.metrics.performance import performance_metrics
    from rovlab.presets import design_controller
    from rovlab.sim.batch import simulate_batch
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.tether import with_tether

    readings = table2_readings(vehicle)
    if reading not in readings or not readings[reading]["simulated"]:
        raise InputError(f"Table 2 reading {reading!r}: not a simulated reading of this vehicle")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise InputError(f"table2_uncertainty: n = {n!r}; needs a whole number of draws >= 2")
    rd = readings[reading]
    v = vehicle.with_fields(rd["changes"]) if rd["changes"] else vehicle
    has_tether = v.spec.tether is not None
    base = with_tether(v) if has_tether else v
    ranges = dict(TABLE2_CAMPAIGN if ranges is None else ranges)
    rng = np.random.default_rng(seed)
    draws = {k: rng.uniform(lo, hi, n) for k, (lo, hi) in ranges.items()}
    plants = [base.perturbed(**{k: float(draws[k][i]) for k in draws}) for i in range(n)]
    labels = list(TABLE2_CONTROLLERS)
    ctrl = {lab: design_controller(v, name, params=study_parameters(v, name, PAPER001_OMEGA0), dt=0.01).controller
            for lab, name in TABLE2_CONTROLLERS.items()}
    vehicles, controllers, scenarios = [], [], []
    for lab in labels:
        for i in range(n):
            vehicles.append(plants[i])
            controllers.append(ctrl[lab])
            scenarios.append(Scenario(duration=duration, eta_ref=TABLE2_SETPOINT,
                                      x0=tuple(np.r_[np.zeros(6), TABLE2_SETPOINT]), tether=has_tether,
                                      boat_drift=TABLE2_DRIFT, drift_time=20.0, noise_std=TABLE2_NOISE,
                                      seed=seed + 1 + i, name=f"paper001-table2-{reading}-draw{i}"))
    # a controller object is shared by the lanes: the batch copies its memory per lane.  The
    # batch runs the pseudo-inverse allocation with saturation; a vehicle whose file asks for the
    # bounded least-squares QP (solved in Python) is run with the clip here, and the result says so
    qp = base.allocator.method == "qp"
    br = simulate_batch(vehicles, controllers, scenarios, record_every=10, allocation="clip" if qp else None)
    spread = {lab: [] for lab in labels}
    diverged, unsettled, why = ({lab: [] for lab in labels} for _ in range(3))
    for j, lab in enumerate(labels):
        for i in range(n):
            b = j * n + i
            if br.diverged[b]:
                spread[lab].append(float("nan"))
                diverged[lab].append(i)
                continue
            m = performance_metrics(br.result(b), vehicles[b])
            spread[lab].append(float(np.linalg.norm([m["std_pose"][a] for a in "xyz"])))
            if not m["stable"]:
                unsettled[lab].append(i)
                why[lab].append(m["verdict"]["summary"])
    S = np.array([spread[lab] for lab in labels])                       # (3, n)
    best = np.nanargmin(np.where(np.isnan(S), np.inf, S), axis=0)
    out = {"draws": {k: d.tolist() for k, d in draws.items()}, "ranges": ranges, "n": n, "duration": duration,
           "record_interval": 0.1, "spread": spread,
           "allocation": ("pseudo-inverse and saturation (the vehicle file's QP allocation runs in Python, "
                          "the batch cannot)" if qp else base.allocator.method),
           "quantiles": {lab: {f"q{int(100 * q):02d}": float(np.nanquantile(S[j], q)) for q in (0.05, 0.5, 0.95)}
                         for j, lab in enumerate(labels)},
           "first": {lab: float(np.mean(best == j)) for j, lab in enumerate(labels)},
           "worst": {lab: {"spread": float(np.nanmax(S[j])), **{k: float(draws[k][int(np.nanargmax(S[j]))])
                                                             for k in draws}} for j, lab in enumerate(labels)},
           "diverged": diverged, "divergence_rate": {lab: len(diverged[lab]) / n for lab in labels},
           "not_settled": unsettled, "not_settled_why": {lab: (why[lab][0] if why[lab] else "") for lab in labels}}
    return out


def table2(ctx: StudyContext) -> StageOutput:
    """PD-H-infinity vs PD-LQG/LTR vs PD under tether drift and model error (Fig. 17, Table 2),
    on the feasible reading of the unstated values and, beside it, the literal one
    (`table2_readings`)."""
    from rovlab.plot._figure import subplots
    from rovlab.plot.results import plot_states

    v = ctx.vehicle
    duration = 20.0 if ctx.quick else 100.0
    readings = table2_readings(v)
    runs = {k: table2_reading(v, k, duration=duration, seed=ctx.seed, keep_results=True)
            for k, rd in readings.items() if rd["simulated"]}
    shown = "feasible" if "feasible" in runs else "literal"
    res = runs[shown]
    has_tether = v.spec.tether is not None
    out = StageOutput({})
    r = res["results"]["PD-Hinf"]
    what = ("tether drift and " if has_tether else "") + "model error"
    stage_figure(ctx, lambda: plot_states(r, "eta", title=f"Fig. 17 (top): PD-H-infinity, position and attitude ({shown} reading)"),
                 "fig17_pd_hinf_pose", f"Fig. 17 (top): positions under {what}, PD-H-infinity, {shown} reading", out)
    stage_figure(ctx, lambda: plot_states(r, "nu", title=f"Fig. 17 (bottom): PD-H-infinity, body velocities ({shown} reading)"),
                 "fig17_pd_hinf_velocity", f"Fig. 17 (bottom): body velocities, PD-H-infinity, {shown} reading", out)
    rows = [k for k in ("feasible", "literal") if k in runs]
    def draw():
        fig, axes = subplots(len(rows), 6, figsize=(16, 2.8 * len(rows)), sharex=True, squeeze=False)
        for a, k in enumerate(rows):
            for i in range(6):
                ax = axes[a, i]
                for label, rr in runs[k]["results"].items():
                    ax.plot(rr.time, rr.groups["state"].values[:, 6 + i], label=label, lw=1)
                ax.axhline(TABLE2_SETPOINT[i], color="k", ls=":", lw=0.8)
                ax.set_title(f"{ETA_NAMES[i]} ({'m' if i < 3 else 'rad'}), {k}", fontsize=8)
                ax.grid(alpha=0.3)
                if a == len(rows) - 1:
                    ax.set_xlabel("time (s)")
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("Table 2 run: pose of the three controllers on each reading", fontsize=10)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        return fig

    stage_figure(ctx, draw, "table2_pose_comparison", "The Table 2 run: pose under each controller, "
                 + " and ".join(f"{k} reading" for k in rows), out)
    table = {k: {f: x[f] for f in ("std_pose", "saturated_fraction", "final_pose_error", "stable", "ranking",
                                   "assumed", "metrics")} for k, x in runs.items()}
    for k, rd in readings.items():
        if not rd["simulated"]:
            table[k] = {"simulated": False, "assumed": {f: rd[f] for f in ("changes", "pull_z", "capacity", "share",
                                                                            "why")}}
    table["reported"] = shown
    camp = table2_uncertainty(v, shown, n=16 if ctx.quick else 64, duration=duration, seed=ctx.seed)
    _uncertainty_figure(ctx, camp, res, shown, out)
    if ctx.paper_vehicle:
        table["paper"] = PAPER_TABLE2
        table["paper_ranking"] = sorted(PAPER_TABLE2, key=lambda k: np.linalg.norm([PAPER_TABLE2[k][n] for n in "xyz"]))
    out.results = {"table2": table, "table2_uncertainty": camp, "table2_run": {
        "setpoint": list(TABLE2_SETPOINT), "start": "at the set point", "duration": duration,
        "boat_drift": list(TABLE2_DRIFT), "drift_time": 20.0, "tether": has_tether,
        "uncertainty": dict(TABLE2_UNCERTAINTY), "noise_std": list(TABLE2_NOISE)}}
    out.tables = {"table2": [{"reading": k, "controller": c, **{n: x["std_pose"][c][n] for n in ETA_NAMES},
                              "saturated_fraction": x["saturated_fraction"][c],
                              **({f"paper_{n}": PAPER_TABLE2[c][n] for n in ETA_NAMES} if ctx.paper_vehicle else {})}
                             for k, x in runs.items() for c in x["std_pose"]]}
    lit = runs.get("literal")
    first = max(camp["first"], key=camp["first"].get)
    order = " < ".join(sorted(camp["quantiles"], key=lambda k: camp["quantiles"][k]["q50"]))
    out.comparisons.append(comparison_row(
        f"ranking under parametric uncertainty ({camp['n']} draws)", None,
        f"{first} smallest in {100 * camp['first'][first]:.0f} % of the draws; medians {order}",
        f"added mass x U{tuple(camp['ranges']['added_mass'])}, damping x U{tuple(camp['ranges']['damping'])} (Table 2's "
        f"reading at the centre), the {shown} reading, one batch of {3 * camp['n']} runs on the batched simulator "
        f"(allocation: {camp['allocation']}); diverged: "
        + ", ".join(f"{k} {100 * r:.0f} %" for k, r in camp["divergence_rate"].items())))
    zr, zp = roll_pitch_damping_ratios(v)
    sat = {k: ", ".join(f"{c} {100 * f:.0f} %" for c, f in x["saturated_fraction"].items()) for k, x in runs.items()}
    if has_tether:
        pull = with_fit = None
        from rovlab.sim.tether import with_tether

        with_fit = with_tether(v)
        pull = with_fit.tether_fit.force(*TABLE2_DRIFT) - with_fit.tether_fit.force(0.0, 0.0)
        hor = (f"the drift changes the tether's pull by {np.hypot(pull[0], pull[1]):.1f} N sideways and "
               f"{abs(pull[2]):.2g} N vertically in rovlab's catenary, so the {{axis}} spread is set by noise, the "
               "model error and that change; the paper's tether evidently pulled harder sideways")
        vert = ("trimmed for the tether's static pull, the depth loop sees only its change with the drift"
                if shown == "feasible" else "the depth spread comes from the tether's pull")
    else:
        hor = "no tether in the vehicle file: the {axis} spread comes from the model error and the noise"
        vert = "no tether: the depth spread comes from the model error and the noise"
    why = {"x": hor.format(axis="surge"), "y": hor.format(axis="sway"), "z": vert,
           "phi": ("roll is controlled by the thrusters; spread from noise and the loop" if 3 in v.channels.dofs else
                   f"roll is self-righting, damping ratio {zr:.2g} (linear damping over 2 sqrt(M44 W BG)); "
                   "its spread comes from noise and the thrusters' moments"),
           "theta": ("pitch is controlled by the thrusters; spread from noise and the loop" if 4 in v.channels.dofs else
                     f"pitch is self-righting, damping ratio {zp:.2g}; spread from noise"),
           "psi": "the yaw loop rejects the moments; spread from noise and coupling"}
    src = "paper 001 sec 8, Table 2"
    for c in res["std_pose"]:
        for n in ETA_NAMES:
            extra = f"; literal reading {lit['std_pose'][c][n]:.3g}" if lit is not None and shown != "literal" else ""
            out.comparisons.append(comparison_row(f"std {n}, {c}", ctx.paper(PAPER_TABLE2[c][n]), res["std_pose"][c][n],
                                                  why[n] + extra, "m" if n in "xyz" else "rad", source=src if ctx.paper_vehicle else ""))
    for k, x in runs.items():
        worst = max(x["saturated_fraction"].values())
        out.comparisons.append(comparison_row(
            f"{k} reading: largest share of saturated samples", None, worst,
            f"{x['assumed']['why']}; static pull {x['assumed']['pull_z']:.3g} N of the {x['assumed']['capacity']:.3g} N "
            f"the thrusters oppose it with ({100 * x['assumed']['share']:.0f} %); saturated: {sat[k]}"))
    for k, rd in readings.items():
        if not rd["simulated"]:
            out.comparisons.append(comparison_row(f"{k} reading (statics)", None, f"{100 * rd['share']:.0f} % of the thrust",
                                                  rd["why"]))
    order_ours = {k: " < ".join(x["ranking"]) for k, x in runs.items()}
    if ctx.paper_vehicle:
        order_paper = " < ".join(table["paper_ranking"])
        out.comparisons.append(comparison_row(
            "ranking by position spread (norm of the x, y, z spreads)", ctx.paper(order_paper), order_ours[shown],
            "the paper's text says PD-H-infinity has the smallest spread (its own table contradicts it in y); "
            + "; ".join(f"{k} reading {o}" for k, o in order_ours.items() if k != shown), source="paper 001 sec 8, Table 2"))
        good = order_ours[shown].split(" < ")[0] == "PD-Hinf"
        out.verdicts.append(verdict_row(
            "PD-H-infinity holds the pose best under tether drift and parametric uncertainty",
            "PD-Hinf smallest spread (sec 8 text; Table 2 contradicts it in y)", order_ours[shown],
            "partly" if good else "not reproduced",
            f"on the feasible reading (vehicle trimmed for the tether) the ranking is {order_ours[shown]}, at most "
            f"{100 * max(res['saturated_fraction'].values()):.0f} % of the samples saturated; the x, y, z spreads are a "
            f"median {_spread_ratio(res['std_pose']):.0f} times smaller than the paper's; the literal reading is infeasible "
            f"(the tether pulls {readings['literal']['pull_z']:.0f} N down, the thrusters lift "
            f"{readings['literal']['capacity']:.0f} N)" if has_tether else "no tether",
            "paper 001 sec 8, Table 2"))
    structure = ("the RRC ROV II study's gains" if ctx.paper_vehicle else
                 "the design rules' gains with the paper's structures (PD without integral action, "
                 "LQG/LTR without)")
    # a controller that sinks or drifts away ends far from the set point; one that holds station
    # ends within its spread, or (without integral action) at a standing offset that holds the
    # change of the tether's pull
    drift_txt = ""
    pos = ("x", "y", "z")
    own = {c: [n for n in pos if abs(res["final_pose_error"][c][n]) > max(3 * res["std_pose"][c][n], 1e-3)]
           for c in res["std_pose"]}
    table["final_beyond_own_spread"] = own
    if ctx.paper_vehicle:
        beyond = {c: [n for n in pos if abs(res["final_pose_error"][c][n]) > abs(PAPER_TABLE2[c][n])]
                  for c in res["std_pose"]}
        table["final_beyond_paper_spread"] = beyond
        drift_txt = ("  Final position error on the " + shown + " reading: "
                     + "; ".join(f"{c} " + ", ".join(f"{n} {res['final_pose_error'][c][n]:.2g}" for n in pos)
                                 for c in res["std_pose"]) + " m; "
                     + ("below the paper's spread in every controller and axis" if not any(beyond.values()) else
                        "beyond the paper's spread in " + ", ".join(f"{c} {n}" for c, ns in beyond.items() for n in ns))
                     + ("" if not any(own.values()) else
                        "; beyond three of its own spreads in " + ", ".join(f"{c} {n}" for c, ns in own.items() for n in ns)
                        + " (a standing offset of a loop without integral action holding the change of the pull, "
                        "not a drift)") + ".")
    signs = ("  Paper 001's Table 2 prints negative standard deviations in the PD-LQG/LTR row (x, z, psi) and "
             "the PD row (x): signs lost in the print, or means; rovlab compares magnitudes." if ctx.paper_vehicle else "")
    lit_txt = ""
    if lit is not None and shown != "literal":
        lit_txt = (f"  Beside it, the literal reading ({readings['literal']['why']}): the tether's static pull is "
                   f"{readings['literal']['pull_z']:.0f} N against {readings['literal']['capacity']:.0f} N of thrust "
                   f"({100 * readings['literal']['share']:.0f} %), saturated samples {sat['literal']}, ranking "
                   f"{order_ours['literal']}: it ranks how fast each controller loses depth, not how it rejects the "
                   "disturbance.")
    out.text = (
        f"Run (paper 001 sec 8 leaves these open; all assumed): set point {list(TABLE2_SETPOINT)} (the garbled "
        "'[ ]T0015.000' read as z = 1.5 m), the vehicle starting there, so the standard deviation "
        "measures regulation; "
        + (f"the boat drifting {TABLE2_DRIFT[0]:g} m in x and {TABLE2_DRIFT[1]:g} m in y over 20 s; "
           if has_tether else "no tether in this vehicle file; ")
        + f"the simulated vehicle with added mass x{TABLE2_UNCERTAINTY['added_mass']} and damping "
        f"x{TABLE2_UNCERTAINTY['damping']} (controllers designed on the nominal one, {structure}); seeded "
        f"measurement noise (0.002 m/s and rad/s on nu; 0.005 m and 0.002 rad on eta); {duration:g} s.  "
        f"The table is the {shown} reading ({res['assumed']['why']}): saturated samples {sat[shown]}, ranking "
        f"{order_ours[shown]}." + drift_txt + lit_txt + signs)
    return out


def _uncertainty_figure(ctx, camp, res, shown, out) -> None:
    """The spread of each controller over the campaign's draws, Table 2's own reading marked."""
    from rovlab.plot._figure import subplots

    def draw():
        fig, ax = subplots(1, 1, figsize=(6.4, 3.6))
        labels = list(camp["spread"])
        data = [np.asarray(camp["spread"][k], float) for k in labels]
        ax.boxplot([d[np.isfinite(d)] for d in data], showfliers=True)
        ax.set_xticks(range(1, len(labels) + 1), labels)
        for j, k in enumerate(labels):
            own = float(np.linalg.norm([res["std_pose"][k][a] for a in "xyz"]))
            ax.plot(j + 1, own, "r*", ms=9, label="Table 2 reading" if j == 0 else None)
        ax.set_yscale("log")
        ax.set_ylabel("norm of the x, y, z spreads (m)")
        ax.set_title(f"Table 2 under parametric uncertainty: {camp['n']} draws of the added mass and damping "
                     f"({shown} reading)", fontsize=8)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        return fig

    stage_figure(ctx, draw, "table2_parametric_uncertainty", "Table 2's spreads over draws of the added mass and "
                 "damping (batched simulator), the table's own reading marked", out)


def _spread_ratio(std_pose) -> float:
    """Median of the paper's Table 2 x, y, z spreads over rovlab's (paper 001 sec 8)."""
    r = [abs(PAPER_TABLE2[c][n]) / std_pose[c][n] for c in std_pose if c in PAPER_TABLE2 for n in "xyz"
         if std_pose[c][n] > 0]
    return float(np.median(r)) if r else float("nan")


def roll_pitch_damping_ratios(vehicle) -> tuple:
    """Damping ratios of the self-righting roll and pitch modes, D / (2 sqrt(M W BG))."""
    p = vehicle.params
    k = p.B * float(np.asarray(p.r_G)[2] - np.asarray(p.r_B)[2])  # B BG (= W BG at neutral buoyancy)
    if k <= 0:
        return float("nan"), float("nan")
    M = vehicle.M
    return (float(p.Dl[3] / (2 * np.sqrt(M[3, 3] * k))), float(p.Dl[4] / (2 * np.sqrt(M[4, 4] * k))))


STAGES = (
    Stage("added_mass", "Added mass by strip theory (sec 3.2 a, Table 1)", added_mass),
    Stage("drag", "Drag-test damping (sec 3.2 c)", drag),
    Stage("thrusters", "Thruster model (Fig. 9)", thrusters),
    Stage("tether", "Tether force against boat drift (eq 40-42)", tether),
    Stage("linear_validation", "Linear against nonlinear model (Fig. 11)", linear_validation),
    Stage("coupling", "Coupling and Edmunds scaling (Figs 12-14)", coupling),
    Stage("hinf", "H-infinity inner loop and order reduction (sec 7, Fig. 16)", hinf_design),
    Stage("table2", "PD-H-infinity vs PD-LQG/LTR vs PD (Fig. 17, Table 2)", table2),
)
