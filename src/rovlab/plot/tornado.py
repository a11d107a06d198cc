"""The tornado figure of the sensitivity study: a headline number at each reading of each value.

One row per reconstructed value (`rovlab.studies.reconstruction`), the widest swing on top; each
reading of the value is a bar from the nominal number to the number at that reading, labelled
with the reading and the number.  A reading whose computation failed (or that cannot be
evaluated) has no bar but its note at the nominal line, so a missing bar is never mistaken for
"no change".
"""

from __future__ import annotations

import math
import textwrap

import numpy as np

from rovlab.plot._figure import axes_or_new

__all__ = ["plot_tornado"]

#: bar colours: the low end, the high end, and the discrete readings in turn
_LOW, _HIGH = "#3b75af", "#c8443a"
_OTHER = ("#5a9e4b", "#8d62b0", "#d08b2c", "#4aa3a2")


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _swing(row, nominal) -> float:
    nums = [abs(e["number"] - nominal) for e in row["ends"] if _finite(e.get("number"))]
    # a failed reading is at least as notable as the largest swing: keep it near the top
    fail = any(e.get("note") == "fails" for e in row["ends"])
    return (max(nums) if nums else 0.0) + (math.inf if fail else 0.0)


def _name(end) -> str:
    """A reading in words: "low (0.293)", or a discrete reading's name when it says it all."""
    return end["reading"] if end["reading"] == end["shown"] else f"{end['reading']} ({end['shown']})"


def _negligible(row, nominal, rel) -> bool:
    ends = row["ends"]
    return bool(ends) and all(_finite(e.get("number")) and abs(e["number"] - nominal) <= rel * max(abs(nominal), 1e-300)
                              for e in ends)


def plot_tornado(rows, nominal: float, *, title: str = "", xlabel: str = "", reference: float | None = None,
                 reference_label: str = "", log: bool | None = None, negligible: float = 1e-3, ax=None):
    """Draw a tornado of one headline number.

    Parameters
    ----------
    rows : list of dict
        One per value: ``label`` (the value and its range) and ``ends``, a list of dicts with
        ``reading`` ("low", "high" or a discrete reading's name), ``shown`` (its setting in
        words), ``number`` (the headline number there, or None) and ``note`` (why there is no
        number: "fails", "not evaluable", ...).
    nominal : float
        The headline number at the nominal reading; the bars start there.
    title, xlabel : str
    reference : float, optional
        Where the conclusion flips (drawn as a dashed line).
    reference_label : str
    log : bool, optional
        Logarithmic x axis; default when every number is positive and they span more than two
        decades.
    negligible : float
        Values whose every reading stays within this fraction of the nominal number get no row;
        they are named in a note under the axes (so the figure shows what moves).
    ax : matplotlib Axes, optional
        Drawn into; default a new pyplot-free figure (`rovlab.plot._figure`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    quiet = [r for r in rows if _negligible(r, nominal, negligible)]
    rows = sorted((r for r in rows if not _negligible(r, nominal, negligible)),
                  key=lambda r: _swing(r, nominal), reverse=True)
    n = max(1, len(rows))
    fig, ax = axes_or_new(ax, figsize=(12.0, 1.6 + 0.5 * n + 0.12 * sum(len(r["ends"]) for r in rows)))
    nums = [nominal] + [e["number"] for r in rows for e in r["ends"] if _finite(e.get("number"))]
    nums += [reference] if _finite(reference) else []
    if log is None:
        pos = [x for x in nums if _finite(x)]
        log = bool(pos) and min(pos) > 0 and max(pos) / min(pos) > 100.0
    if log:
        ax.set_xscale("log")
    yticks, ylabels = [], []
    for i, row in enumerate(rows):
        y0 = n - 1 - i
        ends = row["ends"]
        k = len(ends)
        h = 0.8 / max(k, 1)
        other = 0
        for j, e in enumerate(ends):
            y = y0 + 0.4 - h * (j + 0.5)
            if e["reading"] == "low":
                color = _LOW
            elif e["reading"] == "high":
                color = _HIGH
            else:
                color = _OTHER[other % len(_OTHER)]
                other += 1
            x = e.get("number")
            if _finite(x):
                ax.barh(y, x - nominal, left=nominal, height=0.9 * h, color=color, alpha=0.85)
                txt = f"{_name(e)}: {x:.3g}"
                ax.annotate(txt, (x, y), xytext=(3 if x >= nominal else -3, 0), textcoords="offset points",
                            ha="left" if x >= nominal else "right", va="center", fontsize=7)
            else:
                txt = f"{_name(e)}: {e.get('note') or 'no number'}"
                ax.annotate(txt, (nominal, y), xytext=(3, 0), textcoords="offset points", ha="left",
                            va="center", fontsize=7, color="0.35", style="italic")
        yticks.append(y0)
        ylabels.append(textwrap.fill(row["label"], 44))
    ax.axvline(nominal, color="k", lw=1.0)
    ax.annotate(f"nominal {nominal:.4g}", (nominal, n - 0.45), xytext=(3, 0), textcoords="offset points",
                fontsize=7, va="bottom")
    if _finite(reference):
        ax.axvline(reference, color="0.3", ls="--", lw=0.9, label=reference_label or None)
        if reference_label:
            ax.legend(fontsize=7, loc="lower right")
    ax.set_yticks(yticks)
    ax.set_yticklabels(ylabels, fontsize=7)
    ax.set_ylim(-0.6, n - 0.2)
    # room for the labels on both sides of the data
    finite = np.array([x for x in nums if _finite(x)], float)
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        if log:
            lo, hi = math.log10(lo), math.log10(hi)
            pad = max(0.8, 0.45 * (hi - lo))
            ax.set_xlim(10 ** (lo - pad), 10 ** (hi + pad))
        else:
            span = hi - lo or max(abs(hi), 1e-12)
            left = lo - 0.6 * span
            if lo >= 0.0:
                # a speed, a ratio: no negative axis beyond what the labels need
                left = max(left, -0.25 * span)
            ax.set_xlim(left, hi + 0.6 * span)
    ax.set_xlabel(xlabel)
    ax.set_title(textwrap.fill(title, 110), fontsize=9)
    ax.grid(alpha=0.3, axis="x", which="both")
    if quiet:
        note = (f"within {100 * negligible:g} % of the nominal at every reading: "
                + ", ".join(r["label"].split(" [")[0] for r in quiet))
        note = textwrap.fill(note, 150)
        h_in = 0.16 * (note.count("\n") + 1) + 0.08
        fig.text(0.005, 0.005, note, fontsize=7, color="0.3", va="bottom", ha="left")
        fig.tight_layout(rect=(0, h_in / fig.get_figheight(), 1, 1))
    else:
        fig.set_layout_engine("tight")  # applied when the figure is drawn
    return fig
