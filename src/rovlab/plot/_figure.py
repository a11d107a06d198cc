"""Figures without pyplot: every plot function of rovlab draws into a `matplotlib.figure.Figure`.

pyplot keeps global state (the current figure, a backend chosen at first use, figures that stay
alive until closed).  rovlab never touches it: a function given ``ax=None`` makes its own
`Figure`, which renders with any backend and saves with ``fig.savefig`` (matplotlib picks the
canvas by the file format), so importing rovlab never switches the user's backend and a script
that never calls ``plt.show()`` leaks nothing.
"""

from __future__ import annotations

from contextvars import ContextVar
from pathlib import Path

from matplotlib.figure import Figure


def new_figure(figsize=(8, 4.5)) -> Figure:
    """A figure that no pyplot state knows about."""
    return Figure(figsize=figsize)


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=(8, 4.5), squeeze: bool = True, **kw):
    """``(fig, axes)`` like ``pyplot.subplots`` but on a `new_figure`."""
    fig = new_figure(figsize)
    return fig, fig.subplots(nrows, ncols, squeeze=squeeze, **kw)


def axes_or_new(ax, figsize=(7.5, 4.5)):
    """``(fig, ax)``: the given axes and their figure, or a new figure with one axes."""
    if ax is None:
        fig = new_figure(figsize)
        return fig, fig.add_subplot()
    return ax.figure, ax


#: the `rovlab.plot.background.BackgroundFigures` block this code runs in, if any
_BACKGROUND: ContextVar = ContextVar("rovlab_background_figures", default=None)


def save_figure(fig, directory, stem: str, formats=("png", "pdf")) -> list:
    """Save a figure as DIRECTORY/STEM.png (and .pdf); returns the paths.

    Inside a `rovlab.plot.background.BackgroundFigures` block the figure is handed to its worker
    process and this returns at once (the files exist once the block has waited for them).
    """
    writer = _BACKGROUND.get()
    if writer is not None:
        paths = writer.submit(fig, directory, stem, formats)
        if paths is not None:
            return paths
    return save_figure_here(fig, directory, stem, formats)


def save_plot(build, args=(), kwargs=None, *, directory, stem: str, formats=("png", "pdf")) -> list:
    """`save_figure` of the figure ``build(*args, **kwargs)`` returns, built where it is saved.

    Inside a `rovlab.plot.background.BackgroundFigures` block the worker process builds the
    figure as well as saving it: ``build`` (a module-level plot function, which travels by name)
    and its arguments (arrays and labels) are handed over instead of the figure's artists, so the
    computing process is spared the figure's construction (a 6 x 6 Nyquist array: 36 subplots,
    about 0.5 s) and its pickling.  Elsewhere the figure is built and saved here, now.
    """
    kwargs = dict(kwargs or {})
    writer = _BACKGROUND.get()
    if writer is not None:
        paths = writer.submit_plot(build, tuple(args), kwargs, directory, stem, formats)
        if paths is not None:
            return paths
    return save_figure_here(build(*args, **kwargs), directory, stem, formats)


def save_figure_here(fig, directory, stem: str, formats=("png", "pdf")) -> list:
    """`save_figure` in this process, now."""
    from matplotlib.layout_engine import TightLayoutEngine

    if isinstance(fig.get_layout_engine(), TightLayoutEngine):
        # laid out once, as ``fig.tight_layout()`` does, not once per format (each save would
        # run the tight layout again)
        fig.get_layout_engine().execute(fig)
        fig.set_layout_engine("none")
    paths = []
    for ext in formats:
        p = Path(directory) / f"{stem}.{ext}"
        fig.savefig(p, dpi=130 if ext == "png" else None)
        paths.append(p)
    return paths
