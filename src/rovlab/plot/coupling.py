"""Coupling-analysis figures (paper 000 Figs 2-9, paper 001 Figs 12-14).

Every function takes arrays (frequency grid, frequency-response stacks, labels), returns the
figure and never shows it.  Labels are the canonical signal names.
"""

from __future__ import annotations

from rovlab.plot._figure import new_figure, subplots  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from rovlab.coupling.dominance import gershgorin_bands  # noqa: E402


def plot_nyquist_array(G, output_labels, input_labels, *, kind="row", title=None, max_discs=60, fig=None):
    """Direct Nyquist array with Gershgorin discs on the diagonal (paper 001 Fig. 12).

    Off-diagonal panels show the Nyquist locus of g_ij; diagonal panels show g_ii with discs of
    radius sum_{j != i} |g_ij| (row) or |g_ji| (column) at up to ``max_discs`` grid frequencies.
    """
    G = np.asarray(G)
    n, m = G.shape[1], G.shape[2]
    fig = fig or new_figure(figsize=(1.9 * m + 1, 1.7 * n + 1))
    axes = fig.subplots(n, m, squeeze=False)
    centres, radii = gershgorin_bands(G, kind=kind) if n == m else (None, None)
    idx = np.unique(np.linspace(0, G.shape[0] - 1, max_discs).astype(int))
    for i in range(n):
        for j in range(m):
            ax = axes[i, j]
            g = G[:, i, j]
            ax.plot(g.real, g.imag, lw=0.9, color="C0" if i != j else "C3")
            if i == j and centres is not None:
                discs = [Circle((centres[k, i].real, centres[k, i].imag), radii[k, i]) for k in idx]
                ax.add_collection(PatchCollection(discs, facecolor="none", edgecolor="0.55", lw=0.4))
                r = np.abs(centres[idx, i]) + radii[idx, i]
                lim = float(np.nanmax(r)) if np.isfinite(r).any() else 1.0
                ax.set_xlim(-1.05 * lim, 1.05 * lim)
                ax.set_ylim(-1.05 * lim, 1.05 * lim)
            # discs must look round: equal scales, the box (not the limits) adjusts
            ax.set_aspect("equal", adjustable="box")
            ax.tick_params(labelsize=5)
            # three ticks per axis: 36 small panels; tick layout dominates the drawing time
            ax.locator_params(nbins=3)
            ax.ticklabel_format(style="sci", scilimits=(-2, 2))
            ax.xaxis.get_offset_text().set_fontsize(5)
            ax.yaxis.get_offset_text().set_fontsize(5)
            if i == 0:
                ax.set_title(input_labels[j], fontsize=8)
            if j == 0:
                ax.set_ylabel(output_labels[i], fontsize=8)
    fig.suptitle(title or f"Nyquist array with Gershgorin discs ({kind})")
    # fixed margins: tight_layout over a 6 x 6 array costs more than drawing it
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.04, top=0.91, wspace=0.55, hspace=0.45)
    return fig


def plot_vs_frequency(omega, series: dict, *, ylabel, title, logy=True, hline=None, hline_label=None, ax=None):
    """Several curves against frequency on a log axis (condition number, Perron root, RGA number)."""
    if ax is None:
        fig, ax = subplots(figsize=(7, 4))
    else:
        fig = ax.figure
    styles = ("-", "--", ":", "-.")
    for k, (name, y) in enumerate(series.items()):
        y = np.asarray(y, float)
        # alternate line styles and widths so that coinciding curves stay visible
        (ax.loglog if logy else ax.semilogx)(omega, y, styles[k % 4], lw=2.2 - 0.4 * (k % 4), label=name)
    if hline is not None:
        ax.axhline(hline, color="k", ls="--", lw=0.8, label=hline_label)
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def plot_step_array(t, Y, output_labels, input_labels, *, title=None, fig=None):
    """Step responses of every input-output pair (paper 001 Fig. 13); Y is (n_t, n_out, n_in)."""
    n, m = Y.shape[1], Y.shape[2]
    fig = fig or new_figure(figsize=(1.8 * m + 1, 1.4 * n + 1))
    axes = fig.subplots(n, m, squeeze=False, sharex=True)
    for i in range(n):
        for j in range(m):
            ax = axes[i, j]
            ax.plot(t, Y[:, i, j], lw=1.0, color="C3" if i == j else "C0")
            ax.tick_params(labelsize=5)
            ax.locator_params(nbins=3)
            if i == 0:
                ax.set_title(input_labels[j], fontsize=8)
            if j == 0:
                ax.set_ylabel(output_labels[i], fontsize=8)
            if i == n - 1:
                ax.set_xlabel("time (s)", fontsize=7)
    fig.suptitle(title or "Step responses")
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.07, top=0.9, wspace=0.5, hspace=0.4)
    return fig


def plot_gain_maps(an, fig=None):
    """|G0| before and after each scaling, in each scaling's order (one-frequency view)."""
    panels = [("before scaling", np.abs(an.G0), an.output_labels, an.input_labels)]
    for name, sc in an.scalings.items():
        so, si = sc.scaled_labels()
        panels.append((f"after {name.replace('_', '-')}", np.abs(sc.apply_matrix(an.G0)), so, si))
    fig = fig or new_figure(figsize=(3.6 * len(panels), 3.6))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (title, A, outs, ins) in zip(axes, panels):
        with np.errstate(divide="ignore"):
            im = ax.imshow(np.log10(np.where(A > 0, A, np.nan)), cmap="viridis")
        ax.set_xticks(range(len(ins)), ins, rotation=90, fontsize=7)
        ax.set_yticks(range(len(outs)), outs, fontsize=7)
        ax.set_title(title, fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.7, label="log10 |g_ij|")
    w = f" at {an.omega0:g} rad/s" if an.omega0 is not None else ""
    fig.suptitle(f"Gain magnitudes{w} (rows: outputs, columns: inputs)")
    fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig


def write_coupling_figures(an, directory, *, step_time: float = 3.0, only=None, formats=("png", "pdf")) -> list:
    """All coupling figures of a `CouplingAnalysis` into ``directory``; returns the stems written.

    ``only``: a collection of stems to write (default all); the others are not even drawn.
    ``formats``: the file formats of each figure (`rovlab.plot.save_figure`); none: nothing is
    drawn and ``directory`` is not created.

    nyquist_before / nyquist_after_<scaling> (paper 000 Figs 2, 5; paper 001 Fig. 12),
    condition_number (paper 000 Figs 3-4), perron_root_db (Fig. 6), rga_number (Fig. 9),
    block_dominance (paper 001 Fig. 14, paper 000 Fig. 8), step_scaled (paper 001 Fig. 13).
    """
    from rovlab.plot._figure import save_figure, save_plot

    stems = []
    if not formats:  # nothing to write: nothing drawn
        return stems
    from pathlib import Path

    Path(directory).mkdir(parents=True, exist_ok=True)

    def save(fig, stem):
        save_figure(fig, directory, stem, formats)
        stems.append(stem)

    def save_array(build, args, kwargs, stem):
        # the 6 x 6 arrays are built where they are saved (a figure process, if there is one):
        # their 36 subplots cost more to create than the arrays they show cost to send
        save_plot(build, args, kwargs, directory=directory, stem=stem, formats=formats)
        stems.append(stem)

    def want(stem):
        return only is None or stem in only

    single = an.G.shape[0] == 1
    outs, ins = an.output_labels, an.input_labels
    if want("gain_maps"):
        save(plot_gain_maps(an), "gain_maps")
    if not single:
        if want("nyquist_before"):
            save_array(plot_nyquist_array, (an.G, outs, ins), {"title": f"Nyquist array with Gershgorin discs, "
                                                                  f"before scaling ({an.plant} plant)"}, "nyquist_before")
        for name, sc in an.scalings.items():
            if not want(f"nyquist_after_{name}"):
                continue
            so, si = sc.scaled_labels()
            save_array(plot_nyquist_array, (an.scaled(name), so, si),
                       {"title": f"Nyquist array with Gershgorin discs after {name.replace('_', '-')} scaling at "
                                 f"{an.omega0:g} rad/s"}, f"nyquist_after_{name}")
        d = an._frequency_dict()
        if "condition_number" in d and want("condition_number"):
            label = {"unscaled": "unscaled (2-norm)", "edmunds": "Edmunds (2-norm)", "one_norm": "one-norm (2-norm)",
                     "perron_frobenius": "Perron-Frobenius (2-norm)",
                     "bauer_optimal_inf_norm": "Bauer optimum rho(|G||G^-1|) (inf-norm)"}
            fig = plot_vs_frequency(an.omega, {label.get(k, k): v for k, v in d["condition_number"].items()},
                                    ylabel="condition number",
                                    title="Condition number against frequency")
            if "minimized_condition_number" in d:
                mc = d["minimized_condition_number"]
                fig.axes[0].loglog(mc["omega"], mc["value"], "k.", ms=4, label="minimised gamma* (2-norm, S&P A.3.5)")
                fig.axes[0].legend(fontsize=7)
            save(fig, "condition_number")
        if "perron_root_db" in d and want("perron_root_db"):
            save(plot_vs_frequency(an.omega, {"20 log10 rho(|G_d^-1| |G|)": d["perron_root_db"]},
                                   ylabel="Perron-Frobenius eigenvalue (dB)", logy=False,
                                   title="Perron-Frobenius eigenvalue\n(below 6.02 dB the plant can be scaled "
                                   "to diagonal dominance)", hline=20 * np.log10(2.0), hline_label="6.02 dB"),
                 "perron_root_db")
        if "rga_number" in d and want("rga_number"):
            save(plot_vs_frequency(an.omega, {"before reordering (identity pairing)": d["rga_number"]["identity_pairing"],
                                              "after Edmunds reordering": d["rga_number"]["edmunds_pairing"]},
                                   ylabel="RGA number", title="RGA number against frequency"
                                   + ("" if an.invertible else "\n(pseudo-inverse RGA: the plant is rank-deficient)")),
                 "rga_number")
        if "block_offdiagonal_gain" in d and want("block_dominance"):
            b = d["block_offdiagonal_gain"]
            eb = [[an.scalings["edmunds"].scaled_labels()[0][i] for i in blk] for blk in an.scalings["edmunds"].blocks]
            save(plot_vs_frequency(an.omega, {f"before, blocks {b['before_blocks']}": np.maximum(b["before"], 1e-300),
                                              f"after Edmunds, blocks {eb}": np.maximum(b["after"], 1e-300)},
                                   ylabel="max off-diagonal block gain sigma_max(G_IJ)",
                                   title="Block diagonal dominance before and after Edmunds scaling"),
                 "block_dominance")
        if an.sys is not None and "edmunds" in an.scalings and want("step_scaled"):
            import control

            sc = an.scalings["edmunds"]
            ss = sc.apply(an.sys)
            t = np.linspace(0, step_time, 301)
            resp = control.step_response(ss, T=t)
            Y = np.moveaxis(np.asarray(resp.outputs), -1, 0)  # (n_t, n_out, n_in)
            so, si = sc.scaled_labels()
            save_array(plot_step_array, (t, Y, so, si), {"title": "Step responses of Post G Pre after Edmunds scaling"},
                       "step_scaled")
    return stems
