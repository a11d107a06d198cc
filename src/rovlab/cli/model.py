"""``rovlab linearize`` and ``rovlab analyze``: the linear model and its coupling analysis."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from rovlab.errors import InputError
from rovlab.cli._common import (FIGURES_HELP, OVERWRITE_HELP, VEHICLE_HELP, _choice, _current, _existing_file,
                                _figure_formats, _floats, _load, _number, _whole, _wrote_figures, app, err_console,
                                output_folder)

AT = ("hover", "velocity", "current")
INPUTS = ("tau", "tau_c", "thrust")
OUTPUTS = ("nu", "eta", "state")
METHODS = ("analytic", "central")
PLANTS = ("tau_c", "tau", "actuated")
#: frequency grid points one analysis may compute (each a full coupling analysis of the plant)
MAX_OMEGA = 100_000
#: the sample time of the linear-vs-nonlinear validation run (rovlab.studies.linear_validation)
VALIDATION_DT = 0.01


@app.command()
def linearize(
    vehicle: Optional[Path] = typer.Option(None, help=VEHICLE_HELP),
    at: str = typer.Option("hover", help="Operating point: hover | velocity | current."),
    nu0: Optional[str] = typer.Option(None, help="Body velocity u,v,w,p,q,r (m/s, rad/s) for --at velocity; "
                                      "default paper 001 Fig. 11's 0.1 each."),
    current: Optional[str] = typer.Option(None, help="SPEED,ATTACK,SIDESLIP (m/s, deg, deg) for --at current."),
    inputs: str = typer.Option("tau_c", help="tau | tau_c | thrust."),
    outputs: str = typer.Option("nu", help="nu | eta | state."),
    thruster_states: bool = typer.Option(False, help="Append the first-order thrust states (eq 39)."),
    method: str = typer.Option("analytic", help="analytic | central."),
    validate: bool = typer.Option(True, help="Also compare linear and nonlinear responses (paper 001 Fig. 11)."),
    duration: float = typer.Option(40.0, help="Length of the validation run (s)."),
    figures: str = typer.Option("png,pdf", help=FIGURES_HELP + " The validation's figure."),
    out: Path = typer.Option(..., help="Output folder (written only when complete)."),
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
):
    """Linearise about an operating point; write linear_model.json, .mat and the Fig. 11 check."""
    _choice(at, "--at", AT)
    _choice(inputs, "--inputs", INPUTS)
    _choice(outputs, "--outputs", OUTPUTS)
    _choice(method, "--method", METHODS)
    if nu0 is not None and at != "velocity":
        raise InputError("--nu0 applies to --at velocity only")
    if current is not None and at != "current":
        raise InputError("--current applies to --at current only")
    if at == "current" and current is None:
        raise InputError("--at current needs --current SPEED,ATTACK,SIDESLIP")
    nu = _floats(nu0, 6, "--nu0")
    cur = _current(current) if current is not None else None
    if thruster_states and inputs == "tau":
        raise InputError("--thruster-states needs --inputs tau_c or thrust (the thrust states sit between "
                         "the commanded and the delivered forces)")
    fig_fmts = _figure_formats(figures)
    if validate:
        _number(duration, "--duration", unit="s", above=0)
        k = duration / VALIDATION_DT
        if abs(k - round(k)) > 1e-6 * max(1.0, k):
            raise InputError(f"--duration: {duration:g} s; must be a whole multiple of the validation run's "
                             f"sample time {VALIDATION_DT:g} s")
    with output_folder(out, "linearize", overwrite):
        _linearize(vehicle, at, nu, cur, inputs, outputs, thruster_states, method, validate, duration, out,
                   overwrite, fig_fmts)


def _linearize(vehicle, at, nu, cur, inputs, outputs, thruster_states, method, validate, duration, out,
               overwrite, fig_fmts=("png", "pdf")):
    import scipy.io

    from rovlab._io import atomic_directory
    from rovlab.linear.linearize import OperatingPoint, linearize as _lin
    from rovlab.plot import plot_linear_vs_nonlinear, save_figure
    from rovlab.studies.linear_validation import FIG11_NU0, linear_vs_nonlinear

    v = _load(vehicle)
    if at == "hover":
        op = OperatingPoint.hover()
    elif at == "velocity":
        op = OperatingPoint.constant_velocity(nu if nu is not None else FIG11_NU0)
    else:
        op = OperatingPoint.in_current(*cur)
    lm = _lin(v, op, inputs=inputs, outputs=outputs, thruster_states=thruster_states, method=method)
    with atomic_directory(out, kind="linearize", overwrite=overwrite) as tmp:
        d = lm.to_dict()
        (tmp / "linear_model.json").write_text(json.dumps(d, indent=2) + "\n")
        scipy.io.savemat(tmp / "linear_model.mat", {"A": lm.A, "B": lm.B, "C": lm.C, "D": lm.D,
                                                    "states": np.array(lm.state_names, dtype=object),
                                                    "inputs": np.array(lm.input_names, dtype=object),
                                                    "outputs": np.array(lm.output_names, dtype=object)})
        if validate:
            # the check runs at the operating point just linearised (Fig. 11's when --at velocity)
            val = linear_vs_nonlinear(v, op=op, duration=duration)
            if fig_fmts:
                save_figure(plot_linear_vs_nonlinear(val), tmp, "linear_vs_nonlinear", fig_fmts)
            (tmp / "linear_vs_nonlinear.json").write_text(json.dumps(val.to_dict(), indent=2) + "\n")
    err_console.print(f"{lm.sys.nstates} states, {len(lm.input_names)} inputs ({inputs}, rank "
                      f"{lm.info['input_rank']}), {len(lm.output_names)} outputs; {pole_summary(lm.A)}")
    figs = _wrote_figures(("linear_vs_nonlinear",), fig_fmts) if validate else ""
    err_console.print(f"wrote {out}/linear_model.json, linear_model.mat"
                      + (", linear_vs_nonlinear.json" if validate else "") + (f", {figs}" if figs else ""))


def pole_summary(A, tol: float = 1e-9) -> str:
    """The poles of ``A`` in words: the slowest decay rate among the decaying ones, and how many
    sit at the origin (the pose's integrators), on the imaginary axis (no linear damping at the
    operating point: a restoring moment oscillates undamped) or to the right of it."""
    poles = np.linalg.eigvals(np.asarray(A, float))
    mag = np.abs(poles)
    origin = mag <= tol
    undamped = ~origin & (np.abs(poles.real) <= tol * np.maximum(1.0, mag))
    decaying = ~origin & ~undamped & (poles.real < 0)
    unstable = ~origin & ~undamped & (poles.real > 0)
    parts = []
    if decaying.any():
        parts.append(f"slowest decaying pole {np.abs(poles.real[decaying]).min():.3g} rad/s")
    if undamped.any():
        freqs = sorted({round(float(abs(p.imag)), 3) for p in poles[undamped]})
        parts.append(f"{int(undamped.sum())} undamped at +-{', +-'.join(f'{f:g}' for f in freqs)} rad/s (no "
                     "linear damping there)")
    if unstable.any():
        parts.append(f"{int(unstable.sum())} unstable (largest real part {poles.real[unstable].max():.3g} rad/s)")
    if origin.any():
        parts.append(f"{int(origin.sum())} at the origin")
    return "poles: " + "; ".join(parts)


def _check_blocks(sizes, n: int, what: str):
    """``--blocks`` must partition the plant's ``n`` channels (checked here to name the flag)."""
    if sizes is not None and sum(sizes) != n:
        raise InputError(f"--blocks {','.join(map(str, sizes))}: the sizes must add up to the {n} "
                         f"channels of the {what}")
    return sizes


@app.command()
def analyze(
    vehicle: Optional[Path] = typer.Option(None, help=VEHICLE_HELP),
    matrix: Optional[Path] = typer.Option(None, help="A measured gain matrix instead of a vehicle: CSV "
                                          "(complex cells as a+bj) or JSON {\"re\": [[...]], \"im\": [[...]]}."),
    plant: str = typer.Option("tau_c", help="Vehicle plant: tau_c (commanded forces, paper 001) | tau | actuated "
                              "(the controlled DOFs' commanded forces to their velocities)."),
    omega0: float = typer.Option(2.0, help="Scaling frequency (rad/s): 2 in paper 001, 10 in paper 000."),
    blocks: Optional[str] = typer.Option(None, help="Block sizes, e.g. 3,3 (default: two equal halves of the channels)."),
    omega_min: float = typer.Option(1e-2, help="Lowest grid frequency (rad/s)."),
    omega_max: float = typer.Option(1e2, help="Highest grid frequency (rad/s)."),
    n_omega: int = typer.Option(1000, help="Grid points (log-spaced)."),
    figures: str = typer.Option("png,pdf", help=FIGURES_HELP),
    out: Path = typer.Option(..., help="Output folder (written only when complete)."),
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
):
    """Coupling analysis and design scaling: figures and analysis.json."""
    if vehicle is not None and matrix is not None:
        raise InputError("give --vehicle or --matrix, not both")
    _existing_file(matrix, "--matrix")
    _choice(plant, "--plant", PLANTS)
    if not (omega0 > 0 and math.isfinite(omega0)):
        raise InputError(f"--omega0 must be a positive frequency in rad/s, got {omega0}")
    _number(omega_min, "--omega-min", unit="rad/s", above=0)
    _number(omega_max, "--omega-max", unit="rad/s", above=0)
    _whole(n_omega, "--n-omega", 2, MAX_OMEGA)
    fig_fmts = _figure_formats(figures)
    if not (0 < omega_min < omega_max) or n_omega < 2:
        raise InputError("--omega-min/--omega-max/--n-omega: need 0 < min < max and at least 2 points")
    if matrix is None:
        from rovlab.coupling.sizes import check_analysis_size

        # 6 x 6 bounds every vehicle plant (tau_c, tau; the actuated plant has the controlled DOFs)
        check_analysis_size(n_omega, 6, 6)
    sizes = None
    if blocks is not None:
        try:
            sizes = tuple(int(b) for b in blocks.split(","))
        except ValueError:
            raise InputError(f"--blocks: expected sizes like 3,3, got {blocks!r}") from None
        if any(b < 1 for b in sizes):
            raise InputError(f"--blocks: sizes must be >= 1, got {blocks!r}")
    with output_folder(out, "analyze", overwrite):
        _analyze(vehicle, matrix, plant, omega0, sizes, omega_min, omega_max, n_omega, out, overwrite, fig_fmts)


def _analyze(vehicle, matrix, plant, omega0, sizes, omega_min, omega_max, n_omega, out, overwrite,
             fig_fmts=("png", "pdf")):
    from rovlab.coupling.analysis import analyze_response, analyze_vehicle
    from rovlab.coupling.frequency import frequency_grid
    from rovlab.coupling.matrix_file import read_gain_matrix
    from rovlab._io import atomic_directory
    from rovlab.plot.coupling import write_coupling_figures

    if matrix is not None:
        gm = read_gain_matrix(matrix)
        n = gm.G.shape[0]
        sizes = _check_blocks(sizes, n, "gain matrix") or ((n // 2, n - n // 2) if n >= 2 else (1,))
        an = analyze_response(gm.G, [omega0], omega0=omega0, output_labels=gm.output_labels,
                              input_labels=gm.input_labels, blocks=sizes, plant="matrix", G0=gm.G)
    else:
        v = _load(vehicle)
        n = v.channels.n if plant == "actuated" else 6
        sizes = _check_blocks(sizes, n, f"{plant} plant") or (n // 2, n - n // 2)
        an = analyze_vehicle(v, plant=plant, omega0=omega0, blocks=sizes,
                             omega=frequency_grid(omega_min, omega_max, n_omega))
    d = an.to_dict()
    with atomic_directory(out, kind="analyze", overwrite=overwrite) as tmp:
        (tmp / "analysis.json").write_text(json.dumps(d, indent=1, allow_nan=False) + "\n")
        stems = write_coupling_figures(an, tmp / "figures", formats=fig_fmts)
    summary = [f"{an.plant} plant, rank {an.rank} of {an.n}; scaling at {omega0:g} rad/s"]
    if "edmunds" in d:
        summary.append("Edmunds order " + ", ".join(d["edmunds"]["output_labels"]) + " / "
                       + ", ".join(d["edmunds"]["input_labels"]) + "; blocks "
                       + " | ".join("{" + ", ".join(b) + "}" for b in d["edmunds"]["block_labels"]))
    def fmt(x):
        return "inf" if x is None else f"{x:.4g}"

    for k in ("unscaled", "edmunds", "one_norm", "perron_frobenius"):
        if k in d:
            summary.append(f"{k}: row / column dominance 2-norms {fmt(d[k]['row_2norm'])} / {fmt(d[k]['col_2norm'])}")
    for line in summary + [f"note: {n_}" for n_ in d["notes"]]:
        err_console.print(line, markup=False, highlight=False)
    err_console.print(f"wrote {out}/analysis.json" + (f" and {len(stems)} figures ({', '.join(fig_fmts)}) in "
                                                     f"{out}/figures" if stems else ""), markup=False)
