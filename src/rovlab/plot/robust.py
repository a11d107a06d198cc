"""Figures of the robust analysis (paper 000 Fig. 11-14; `rovlab.studies.robust`).

Every function takes ``ax=None`` (or builds its own figure), returns the figure and never shows
it; `write_robust_figures` saves the set.
"""

from __future__ import annotations

from rovlab.plot._figure import subplots  # noqa: E402
import numpy as np  # noqa: E402

from rovlab.errors import InputError  # noqa: E402

__all__ = ["plot_weights", "plot_sensitivities", "plot_mu", "plot_pole_zero",
           "plot_current_sweep", "write_robust_figures"]

_NU_UNITS = {"u": "(m/s)/N", "v": "(m/s)/N", "w": "(m/s)/N", "p": "(rad/s)/N",
             "q": "(rad/s)/N", "r": "(rad/s)/N"}


def _axes(ax, size=(7.5, 4.5)):
    if ax is None:
        fig, ax = subplots(figsize=size)
    else:
        fig = ax.figure
    return fig, ax


def _mag(W, omega):
    """|w_ii(j omega)| of a diagonal weight, (len(omega), n)."""
    H = np.moveaxis(np.asarray(W(1j * np.asarray(omega, float), squeeze=False)), -1, 0)
    return np.abs(np.diagonal(H, axis1=1, axis2=2))


def _need(obj, attrs, what):
    missing = [a for a in attrs if not hasattr(obj, a)]
    if missing:
        raise InputError(f"{what}: expected a {attrs[0].split('.')[0]}-carrying result; "
                         f"{type(obj).__name__} lacks {missing}")


def plot_weights(W_I, W_P, omega=None, ax=None):
    """Magnitudes of the weights: |W_I| (S&P eq 7.38), |W_P| and the bound 1/|W_P| (eq 2.72).

    Parameters
    ----------
    W_I, W_P : control.StateSpace
        Diagonal weights (`input_uncertainty_weight`, `performance_weight`); the first diagonal
        entry is drawn (rovlab's defaults repeat one weight over the channels), each distinct
        entry otherwise.
    omega : None or array_like
        Frequencies (rad/s); default 1e-4 .. 1e3.
    ax : matplotlib Axes or None

    Returns
    -------
    matplotlib.figure.Figure
    """
    w = np.logspace(-4, 3, 400) if omega is None else np.asarray(omega, float)
    fig, ax = _axes(ax)
    for W, name, style in ((W_I, "W_I", "-"), (W_P, "W_P", "--")):
        M = _mag(W, w)
        cols = [0] + [j for j in range(1, M.shape[1]) if not np.allclose(M[:, j], M[:, 0])]
        for j in cols:
            suffix = f"[{j}]" if len(cols) > 1 else ""
            line, = ax.loglog(w, M[:, j], style, label=f"|{name}{suffix}|")
            if name == "W_P":
                ax.loglog(w, 1.0 / M[:, j], ":", color=line.get_color(),
                          label=f"1/|{name}{suffix}| (bound on |S|)")
    ax.axhline(1.0, color="k", lw=0.8, alpha=0.5)
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("magnitude (-)")
    ax.set_title("Uncertainty and performance weights (S&P eq 7.38, 2.72)")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_sensitivities(analysis, ax=None):
    """Largest singular values of S, T and T_I with the weight bounds (paper 000 Fig. 12).

    NP asks ``sigma_max(S) < 1/|W_P|``; RS (small gain) ``sigma_max(T_I) < 1/|W_I|``
    (S&P sec 8.5, 8.10).

    Parameters
    ----------
    analysis : rovlab.studies.robust.RobustAnalysis
    ax : matplotlib Axes or None

    Returns
    -------
    matplotlib.figure.Figure
    """
    _need(analysis, ["sigma_S", "sigma_T", "sigma_TI", "omega"], "plot_sensitivities")
    w = analysis.omega
    fig, ax = _axes(ax)
    for sv, name in ((analysis.sigma_S, "S"), (analysis.sigma_T, "T"), (analysis.sigma_TI, "T_I")):
        line, = ax.loglog(w, sv[:, 0], label=f"sigma_max({name})")
        ax.loglog(w, sv[:, -1], "-", lw=0.7, alpha=0.5, color=line.get_color(),
                  label=f"sigma_min({name})")
    if analysis.W_P_mag is not None:
        ax.loglog(w, 1.0 / analysis.W_P_mag[:, 0], "k--", label="1/|W_P| (NP bound on S)")
    if analysis.W_I_mag is not None:
        ax.loglog(w, 1.0 / analysis.W_I_mag[:, 0], "k:", label="1/|W_I| (RS bound on T_I)")
    ax.set_ylim(bottom=max(1e-4, 0.3 * float(np.nanmin(analysis.sigma_S[:, -1]))))
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("singular value (-)")
    ax.set_title(f"Sensitivities of the MPC loop\n||S||inf = {analysis.S_peak:.3g}, "
                 f"||T||inf = {analysis.T_peak:.3g}, ||T_I||inf = {analysis.TI_peak:.3g}", fontsize=10)
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_mu(analysis, ax=None):
    """Structured singular values for RS and RP, and sigma_max(W_P S) for NP (S&P sec 8.10).

    Each test holds where its curve stays below 1 at every frequency.

    Parameters
    ----------
    analysis : rovlab.studies.robust.RobustAnalysis
    ax : matplotlib Axes or None

    Returns
    -------
    matplotlib.figure.Figure
    """
    _need(analysis, ["mu_RS", "mu_RP", "sigma_WPS", "omega"], "plot_mu")
    w = analysis.omega
    fig, ax = _axes(ax)
    ax.semilogx(w, analysis.mu_RP, label=f"mu_RP, N (peak {analysis.rp_peak:.3g})")
    ax.semilogx(w, analysis.mu_RS, label=f"mu_RS, W_I T_I, diagonal Delta_I "
                f"(peak {analysis.mu_rs_peak:.3g})")
    ax.semilogx(w, analysis.sigma_WITI[:, 0], ":", label=f"sigma_max(W_I T_I) "
                f"(||.||inf {analysis.rs_peak:.3g})")
    ax.semilogx(w, analysis.sigma_WPS[:, 0], "--", label=f"NP: sigma_max(W_P S) "
                f"(||.||inf {analysis.np_peak:.3g})")
    ax.axhline(1.0, color="k", lw=1.0, label="1 (the bound)")
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("mu, sigma_max (-)")
    flags = ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in (
        ("NS", analysis.nominal_stable), ("NP", analysis.nominal_performance),
        ("RS", analysis.robust_stability), ("RP", analysis.robust_performance)))
    ax.set_title(f"Robust stability and performance ({analysis.uncertainty} Delta_I)\n{flags}",
                 fontsize=10)
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_pole_zero(analysis, ax=None):
    """Closed-loop poles and transmission zeros (paper 000 Fig. 13).

    Parameters
    ----------
    analysis : rovlab.studies.robust.RobustAnalysis
    ax : matplotlib Axes or None

    Returns
    -------
    matplotlib.figure.Figure
    """
    _need(analysis, ["closed_loop_poles", "transmission_zeros"], "plot_pole_zero")
    fig, ax = _axes(ax, (7.0, 5.0))
    p, z = analysis.closed_loop_poles, analysis.transmission_zeros
    ax.plot(p.real, p.imag, "x", ms=8, mew=1.5, label=f"closed-loop poles ({p.size})")
    if z.size:
        ax.plot(z.real, z.imag, "o", ms=7, mfc="none", mew=1.2,
                label=f"transmission zeros r -> y ({z.size})")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5, alpha=0.5)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("real part (1/s, symlog)")
    ax.set_ylabel("imaginary part (rad/s)")
    mx = float(np.max(p.real)) if p.size else float("nan")
    ax.set_title(f"Closed-loop pole-zero map (largest real part {mx:.3g} 1/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_current_sweep(sweep, ax=None, outputs=("u", "v", "w", "p", "q", "r")):
    """H-infinity norm of each body velocity's response to a thrust disturbance vs current speed
    (paper 000 Fig. 14), log y, the robust limit speed marked.

    Where the loop is unstable the H-infinity norm does not exist; the peak gain over frequency
    (L-infinity norm) is drawn there with open markers and a dotted line, so the plot shows what
    a norm computed without a stability check would give.

    Parameters
    ----------
    sweep : rovlab.studies.robust.CurrentSweep
    ax : matplotlib Axes or None
    outputs : sequence of str
        Which of u, v, w, p, q, r to draw.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _need(sweep, ["points", "robust_limit_speed"], "plot_current_sweep")
    fig, ax = _axes(ax, (8.0, 5.0))
    sp = sweep.speeds
    stable = np.array([p["stable"] for p in sweep.points])
    for name in outputs:
        h = np.array([p["hinf_norm"][name] for p in sweep.points], float)
        l = np.array([p.get("linf_norm", {}).get(name, np.nan) for p in sweep.points], float)
        h[~np.isfinite(h)] = np.nan
        l[~np.isfinite(l)] = np.nan
        line, = ax.semilogy(sp, np.where(stable, h, np.nan), "o-", label=f"{name} {_NU_UNITS[name]}")
        if np.any(~stable):
            ax.semilogy(sp, np.where(stable, np.nan, l), "o:", mfc="none", color=line.get_color())
    L = sweep.robust_limit_speed
    if sweep.limit_reached:
        ax.axvline(L, color="r", lw=1.2, label=f"robust limit {L:.3g} m/s ({sweep.limit_cause})")
        ax.axvspan(L, max(float(sp.max()), L), color="r", alpha=0.06)
    else:
        ax.axvline(L, color="g", lw=1.0, label=f"robust up to {L:.3g} m/s (grid end)")
    if np.any(~stable):
        ax.plot([], [], "ko:", mfc="none", label="unstable: L-inf peak gain")
    ax.set_xlabel("current speed (m/s)")
    ax.set_ylabel("H-infinity norm, thrust disturbance -> velocity")
    ax.set_title("Hover-designed MPC in a current (attack "
                 f"{np.degrees(sweep.attack):.0f} deg, sideslip {np.degrees(sweep.sideslip):.0f} deg)")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def write_robust_figures(study, directory, formats=("png", "pdf")) -> list:
    """Save the robust-analysis figures of a `RobustStudy` and close them.

    Parameters
    ----------
    study : rovlab.studies.robust.RobustStudy
    directory : path-like
    formats : tuple of str
        Empty: nothing is drawn and ``directory`` is not created.

    Returns
    -------
    list of (stem, caption)
    """
    from pathlib import Path

    from rovlab.plot._figure import save_figure

    _need(study, ["hover", "sweep", "W_I", "W_P"], "write_robust_figures")
    if not formats:
        return []
    Path(directory).mkdir(parents=True, exist_ok=True)
    # built one at a time so that a failing figure leaves no others open
    figs = [
        ("robust_weights", lambda: plot_weights(study.W_I, study.W_P),
         "Uncertainty weight |W_I| and performance bound 1/|W_P| (rovlab's choices; paper 000's are lost)"),
        ("robust_sensitivities", lambda: plot_sensitivities(study.hover),
         "Singular values of S, T, T_I of the hover MPC loop with the weight bounds (paper 000 Fig. 12)"),
        ("robust_mu", lambda: plot_mu(study.hover),
         "mu for robust stability and robust performance, NP curve (S&P sec 8.10)"),
        ("robust_pole_zero", lambda: plot_pole_zero(study.hover),
         "Closed-loop poles and transmission zeros at hover (paper 000 Fig. 13)"),
        ("robust_current_sweep", lambda: plot_current_sweep(study.sweep),
         "H-infinity norm of the velocities vs current speed, robust limit marked (paper 000 Fig. 14)"),
    ]
    out = []
    for stem, make, caption in figs:
        save_figure(make(), directory, stem, formats)
        out.append((stem, caption))
    return out
