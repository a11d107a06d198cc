"""``rovlab simulate``: one nonlinear run, open loop or with any controller designed for the vehicle."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from rovlab.errors import InputError, RovlabError, SimulationDiverged
from rovlab.cli._common import (FIGURES_HELP, OVERWRITE_HELP, VEHICLE_HELP, _choice, _current, _figure_formats,
                                _floats, _formats, _load, _number, _parse_assignment, _progress, _seed,
                                _wrote_figures, app, err_console, output_folder)
from rovlab.presets import CONTROLLERS as _CLOSED_LOOP
from rovlab.presets import PRESETS

CONTROLLERS = _CLOSED_LOOP + ("open-loop",)
THRUSTER_MODELS = ("static", "first_order", "dc_motor")
TETHER_MODELS = ("fit", "solver")


@app.command()
def simulate(
    vehicle: Optional[Path] = typer.Option(None, help=VEHICLE_HELP),
    controller: str = typer.Option("pd", help=f"Controller: {' | '.join(CONTROLLERS)} (designed for the vehicle by "
                                   "its family's rule, rovlab.presets)."),
    set_: Optional[list[str]] = typer.Option(None, "--set", help="A design parameter NAME=VALUE (repeatable), e.g. "
                                             "--set Kp=1.5 --set N=6 --set Kp=[1,1,2,0.5]; the names of each "
                                             "controller: rovlab.presets.parameter_names."),
    thrust: Optional[str] = typer.Option(None, help="Open loop: thrust demand per thruster (N), comma-separated."),
    voltage: Optional[str] = typer.Option(None, help="Open loop: drive voltage per thruster (V), comma-separated."),
    thruster_model: Optional[str] = typer.Option(None, help="static | first_order | dc_motor (default: the file's)."),
    scenario: str = typer.Option("station-keeping-step", help="Scenario: station-keeping-step | current | tether-drift, or a .toml/.json file of Scenario fields; the options below override it."),
    duration: Optional[float] = typer.Option(None, help="Simulated time (s); default the scenario's (60)."),
    dt: Optional[float] = typer.Option(None, help="RK4 step (s); default the scenario's (0.01)."),
    controller_dt: Optional[float] = typer.Option(None, help="Controller sample time (s), a multiple of --dt; default the scenario's (0.01)."),
    setpoint: Optional[str] = typer.Option(None, help="Station-keeping pose x,y,z,phi,theta,psi (m, rad); default the scenario's (presets: 1,1,0.5,0,0,0.5)."),
    current: Optional[str] = typer.Option(None, help="Current SPEED,ATTACK,SIDESLIP (m/s, deg, deg)."),
    tether: Optional[bool] = typer.Option(None, "--tether/--no-tether", help="Apply the tether force (default: the scenario's)."),
    tether_model: Optional[str] = typer.Option(None, help="fit (cubic fit, compiled) | solver (catenary each sample); default the scenario's (fit)."),
    boat_drift: Optional[str] = typer.Option(None, help="Boat drift dx,dy (m), reached linearly over --drift-time."),
    drift_time: Optional[float] = typer.Option(None, help="Time for the boat to reach its drift (s)."),
    noise: Optional[float] = typer.Option(None, help="Measurement noise standard deviation on every signal (default the scenario's: none)."),
    seed: Optional[int] = typer.Option(None, help="Noise seed (default the scenario's: 0)."),
    formats: str = typer.Option("nc,csv,mat", help="Result formats: any of nc, csv, mat."),
    figures: str = typer.Option("png,pdf", help=FIGURES_HELP),
    record_every: Optional[float] = typer.Option(None, "--record-every", help="Record one sample every S seconds (a whole "
                                                 "multiple of --dt) and the last one; default every step. The run "
                                                 "still integrates every step; a long run needs it (1e5 s: "
                                                 "--record-every 1 keeps 1e5 samples)."),
    out: Path = typer.Option(..., help="Output folder (written only when complete)."),
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
):
    """Simulate the nonlinear vehicle: open-loop thrust, or any controller designed for the vehicle."""
    # every option first, before anything is loaded or run
    _choice(controller, "--controller", CONTROLLERS)
    _choice(thruster_model, "--thruster-model", THRUSTER_MODELS)
    _choice(tether_model, "--tether-model", TETHER_MODELS)
    _number(duration, "--duration", unit="s", above=0)
    _number(dt, "--dt", unit="s", above=0)
    _number(controller_dt, "--controller-dt", unit="s", above=0)
    _number(drift_time, "--drift-time", unit="s", minimum=0)
    _number(noise, "--noise", minimum=0)
    _seed(seed)
    _number(record_every, "--record-every", unit="s", above=0)
    fmts = _formats(formats)
    fig_fmts = _figure_formats(figures)
    eta_ref = None if setpoint is None else tuple(_floats(setpoint, 6, "--setpoint"))
    cur = None if current is None else _current(current)
    drift = None if boat_drift is None else tuple(_floats(boat_drift, 2, "--boat-drift"))
    params = {}
    for item in set_ or ():
        k, val = _parse_assignment(item)
        params[k] = val
    if controller in _CLOSED_LOOP and (thrust is not None or voltage is not None):
        raise InputError("--thrust/--voltage are for --controller open-loop")
    if controller == "open-loop":
        if params:
            raise InputError("--set is for the closed-loop controllers, not --controller open-loop")
        if (thrust is None) == (voltage is None):
            raise InputError("--controller open-loop needs exactly one of --thrust or --voltage")
    from rovlab.sim.scenario import PRESETS as _SCENARIOS, load_scenario

    if scenario not in _SCENARIOS and Path(scenario).suffix and not Path(scenario).is_file():
        raise InputError(f"--scenario: {scenario} does not exist (a preset: {', '.join(_SCENARIOS)}, or a "
                         ".toml / .json file of Scenario fields)")
    sc = load_scenario(
        scenario, duration=duration, dt=dt, controller_dt=controller_dt, eta_ref=eta_ref, current=cur,
        tether=tether, tether_model=tether_model, boat_drift=drift, drift_time=drift_time,
        noise_std=None if noise is None else (noise,) * 12, seed=seed,
        name="open-loop" if controller == "open-loop" else None)
    _seed(sc.seed, "--seed (the scenario's seed)")
    record_every = _record_steps(record_every, sc.dt)
    with output_folder(out, "simulate", overwrite):  # --out checked before the run, not after it
        _simulate(vehicle, controller, params, thrust, voltage, thruster_model, sc, fmts, out, overwrite,
                  record_every, fig_fmts)


def _record_steps(seconds, dt) -> int:
    """``--record-every S`` as a whole number of integration steps of ``dt`` (1 without it): the
    rule a sweep spec's ``record_every`` follows too (`rovlab.studies.sweep.spec.record_steps`)."""
    if seconds is None:  # (without importing the sweep package)
        return 1
    from rovlab.studies.sweep.spec import record_steps

    return record_steps(seconds, dt, name="--record-every", dt_name="--dt")


def _simulate(vehicle, controller, params, thrust, voltage, thruster_model, sc, fmts, out, overwrite,
              record_every=1, fig_fmts=("png", "pdf")):
    from rovlab.control.open_loop import ConstantThrust
    from rovlab._io import atomic_directory
    from rovlab.plot import plot_states, plot_thrust, save_figure
    from rovlab.sim.simulate import check_size, check_step
    from rovlab.sim.simulate import simulate as _sim

    v = _load(vehicle, thruster_model)
    if sc.tether:
        from rovlab.sim.tether import with_tether

        if sc.tether_model == "fit":
            v = with_tether(v)
    # before the design: the record's memory on this machine, the step against the fastest mode
    check_size(v, sc, record_every)
    check_step(v, sc.dt)
    n = v.n_thrusters
    design = None
    if controller in _CLOSED_LOOP:
        from rovlab.presets import design_controller

        try:
            design = design_controller(v, controller, params=params, dt=sc.controller_dt)
        except InputError as exc:
            raise InputError(f"--controller {controller}: {exc}") from None
        ctrl = design.controller
    else:
        f = _floats(thrust, n, "--thrust") if thrust else v.thrust_for_voltage(_floats(voltage, n, "--voltage"))
        ctrl = ConstantThrust(f)
    holding = None
    loop = PRESETS[controller].loop if controller in PRESETS else None
    if design is not None and (loop == "position" or not np.any(sc.nu_ref)):
        from rovlab.sim.holding import holding_demand

        # a velocity loop holding nu = 0 stays where it starts
        start = np.zeros(6) if sc.x0 is None else np.asarray(sc.x0, float)[6:12]
        holding = holding_demand(v, sc, eta=None if loop == "position" else start)
        for problem in holding.problems:
            err_console.print(f"note: {problem}", markup=False)
    with _progress() as prog:
        task = prog.add_task(f"simulating {sc.duration:g} s", total=1.0)
        try:
            res = _sim(v, ctrl, sc, progress=lambda fr: prog.update(task, completed=fr),
                       record_every=record_every)
        except SimulationDiverged as exc:
            if holding is None or not holding.problems:
                raise
            # the cause is known before the run: say it instead of the generic advice
            raise RovlabError(f"simulation diverged at t = {exc.t:.4g} s ({exc.signal} = {exc.value:.4g}, "
                              f"{exc.reason}): {v.name} cannot hold this set point: "
                              + "; ".join(holding.problems)) from None
    with atomic_directory(out, kind="simulate", overwrite=overwrite) as tmp:
        res.save(tmp, formats=fmts)
        if fig_fmts:
            save_figure(plot_states(res, "nu"), tmp, "velocities", fig_fmts)
            save_figure(plot_states(res, "eta"), tmp, "pose", fig_fmts)
            save_figure(plot_thrust(res), tmp, "thrust", fig_fmts)
        from rovlab.metrics.performance import performance_metrics

        loop = PRESETS[controller].loop if controller in PRESETS else "position"
        metrics = performance_metrics(res, v, loop=loop, holding=holding)
        if controller == "open-loop":
            metrics["stable"] = None  # no set point is held in open loop: no verdict
            metrics["ranked"], metrics["rank_reason"] = False, "not ranked: open loop"
            metrics["verdict"]["summary"] = "open loop: no set point is held, no verdict"
        X = res.groups["state"].values
        summary = {
            "controller": ctrl.name, "duration": sc.duration,
            "final_state": dict(zip(res.groups["state"].labels, X[-1].tolist())),
            "final_position_error": float(np.linalg.norm(X[-1, 6:9] - np.asarray(sc.eta_ref[:3])))
            if controller != "open-loop" else None,
            "max_abs_thrust": float(np.abs(res.groups["thrust"].values).max()),
            "stable": metrics["stable"], "verdict": metrics["verdict"]["summary"],
            "record_every": record_every, "record_interval": res.record_interval,
            "events": list(res.events), "provenance": dict(res.provenance),
        }
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        if design is not None:
            (tmp / "design.json").write_text(json.dumps(design.to_dict(), indent=2, default=str) + "\n")
    figs = _wrote_figures(("velocities", "pose", "thrust"), fig_fmts)
    err_console.print(f"wrote {out}: result.{{{','.join(fmts)}}}, " + (f"{figs}, " if figs else "")
                      + "summary.json, metrics.json" + (", design.json" if design is not None else ""))
    for e in res.events:
        err_console.print(f"note: {e}")
    if controller != "open-loop":
        if metrics["unserved"]:
            err_console.print(f"note: the set point asks for {', '.join(metrics['unserved'])}, which {v.name} does not "
                              f"control (it controls {', '.join(v.channels.pose_names)}); the verdict judges the "
                              f"controlled DOFs only", markup=False)
        vd = metrics["verdict"]
        err_console.print(f"stable: {metrics['stable']} ({vd['criterion']})", markup=False)
        # what the run did, in one line: "cannot hold: ...", "did not move: ...", "not stable: ..."
        err_console.print(f"verdict: {vd['summary']}", markup=False)
    if record_every > 1:
        err_console.print(f"note: recorded every {record_every} steps ({res.record_interval:g} s); peaks and rates in "
                          "metrics.json are over the recorded samples (rovlab.metrics.performance)", markup=False)
