"""Figures.  Every function takes ``ax`` or ``fig`` = None, returns the figure and never shows it."""

from __future__ import annotations

from rovlab.plot._figure import new_figure, subplots  # noqa: E402
import numpy as np  # noqa: E402

from rovlab.signals import ETA_NAMES, ETA_UNITS, NU_NAMES, NU_UNITS

LONG = {"u": "surge vel", "v": "sway vel", "w": "heave vel", "p": "roll vel", "q": "pitch vel",
        "r": "yaw vel", "x": "surge pos", "y": "sway pos", "z": "heave pos", "phi": "roll angle",
        "theta": "pitch angle", "psi": "yaw angle"}


def _grid(n, fig=None, title=None):
    fig = fig or new_figure(figsize=(11, 6.5))
    axes = fig.subplots(2, 3, squeeze=False).ravel()[:n]
    if title:
        fig.suptitle(title)
    return fig, axes


def plot_linear_vs_nonlinear(val, fig=None):
    """Paper 001 Fig. 11 layout: six body velocities, nonlinear against linear."""
    fig, axes = _grid(6, fig, "Body velocities, nonlinear vs linear model "
                      f"(nu0 = {tuple(val.op.nu0)}, thrust demand {np.round(val.thrust_demand, 1).tolist()} N)")
    for i, ax in enumerate(axes):
        ax.plot(val.time, val.nonlinear[:, i], label="nonlinear")
        ax.plot(val.time, val.linear[:, i], "--", label="linear")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{LONG[NU_NAMES[i]]} ({NU_UNITS[i]})")
        ax.set_title(f"{NU_NAMES[i]}: max |error| = {val.max_error[NU_NAMES[i]]:.3g}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_states(result, which="nu", fig=None, title=None):
    """Body velocities (which="nu") or pose (which="eta") of a SimResult, with references."""
    names, units = (NU_NAMES, NU_UNITS) if which == "nu" else (ETA_NAMES, ETA_UNITS)
    fig, axes = _grid(6, fig, title or f"{result.provenance.get('controller', '')}: "
                      + ("body velocities" if which == "nu" else "position and attitude"))
    for i, ax in enumerate(axes):
        n = names[i]
        ax.plot(result.time, result.signal(f"state.{n}"), label=n)
        if "reference" in result.groups:
            ax.plot(result.time, result.signal(f"reference.{n}_ref"), ":", color="k", label="reference")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{LONG[n]} ({units[i]})")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_thrust(result, ax=None):
    """Thrust demands (dashed) and delivered thrusts per thruster."""
    if ax is None:
        fig, ax = subplots(figsize=(8, 4))
    else:
        fig = ax.figure
    g, c = result.groups["thrust"], result.groups["thrust_command"]
    for i, lab in enumerate(g.labels):
        line, = ax.plot(result.time, g.values[:, i], label=f"{lab}")
        ax.plot(result.time, c.values[:, i], "--", color=line.get_color(), alpha=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("thrust (N)")
    ax.set_title("thrust delivered (solid) and demanded (dashed)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=len(g.labels))
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_thruster_responses(resp, fig=None):
    """Paper 001 Fig. 9 layout: thrust after a voltage step, one panel per voltage."""
    n = len(resp.volts)
    fig = fig or new_figure(figsize=(6, 2.2 * n + 0.5))
    axes = fig.subplots(n, 1, squeeze=False, sharex=True)[:, 0]
    for i, V in enumerate(resp.volts):
        ax = axes[i]
        ax.plot(resp.time, resp.first_order[i], label="first order (eq 39)")
        if resp.dc_motor is not None:
            ax.plot(resp.time, resp.dc_motor[i], "--", label="propeller + DC motor (eq 29-38)")
        ax.set_ylabel("thrust (N)")
        ax.set_title(f"input: {V:g} V", fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_tether_drift(td, fig=None):
    """Force on the ROV against boat drift in x and y: solver points and the cubic fit (eq 41-42)."""
    fig = fig or new_figure(figsize=(10, 3.8))
    axes = fig.subplots(1, 2, squeeze=False)[0]
    d = np.linspace(td.drifts.min(), td.drifts.max(), 200)
    for ax, forces, axis in ((axes[0], td.forces_x, "x"), (axes[1], td.forces_y, "y")):
        fitted = np.array([td.fit.force(v, 0.0) if axis == "x" else td.fit.force(0.0, v) for v in d])
        for k, comp in enumerate(("f_x", "f_y", "f_z")):
            line, = ax.plot(td.drifts, forces[:, k], "o", ms=3, label=f"{comp} solver")
            ax.plot(d, fitted[:, k], "-", color=line.get_color(), lw=0.9, label=f"{comp} cubic fit")
        ax.set_xlabel(f"boat drift in {axis} (m)")
        ax.set_ylabel("force on the ROV, NED (N)")
        ax.set_title(f"drift in {axis}; ROV at {td.rov_depth:g} m", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_signal_grid(series: dict, names, units, *, title: str = "", ncols: int = 2, fig=None):
    """One panel per signal, one line per run: ``series = {label: (t, Y)}`` with Y (len(t), n).

    The layout follows the number of signals (any vehicle's channels or thrusters), ``ncols``
    panels wide; labels and units on every panel.
    """
    import math

    n = len(names)
    nrows = max(1, math.ceil(n / ncols))
    fig = fig or new_figure(figsize=(5.5 * ncols, 2.3 * nrows + 0.8))
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True).ravel()
    for k, ax in enumerate(axes):
        if k >= n:
            ax.set_visible(False)
            continue
        for label, (t, Y) in series.items():
            ax.plot(t, np.asarray(Y)[:, k], label=label, lw=1)
        ax.set_ylabel(f"{names[k]} ({units[k]})")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig
