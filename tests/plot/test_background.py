"""Figures saved by a worker process (`rovlab.plot.background`): the same bytes as a save in this
process, a figure that cannot travel saved here, a failure named with its figure, and a block left
by an exception stops its worker before anything more is written."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.ticker import FuncFormatter

from rovlab.plot import save_figure, subplots
from rovlab.plot.background import BackgroundFigures


def _figure(seed=0):
    fig, axes = subplots(2, 2, figsize=(6, 5))
    rng = np.random.default_rng(seed)
    for ax in axes.flat:
        ax.plot(rng.standard_normal(200).cumsum())
        ax.set_xlabel("t (s)")
    fig.set_layout_engine("tight")
    return fig


def test_a_background_save_writes_the_same_png(tmp_path):
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir(), there.mkdir()
    save_figure(_figure(), here, "f", formats=("png",))
    with BackgroundFigures() as bg:
        paths = save_figure(_figure(), there, "f", formats=("png", "pdf"))
        assert bg.wait() == []
    assert [p.name for p in paths] == ["f.png", "f.pdf"] and all(p.is_file() for p in paths)
    assert (here / "f.png").read_bytes() == (there / "f.png").read_bytes()


def test_a_figure_that_does_not_pickle_is_saved_here(tmp_path):
    fig = _figure()
    fig.axes[0].xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g} s"))
    with BackgroundFigures():
        save_figure(fig, tmp_path, "lam", formats=("png",))
        # saved before save_figure returned: nothing was queued
        assert (tmp_path / "lam.png").is_file()


def test_a_failed_save_is_named_with_its_figure(tmp_path):
    with BackgroundFigures() as bg:
        bg.label = "paper000.coupling"
        save_figure(_figure(), tmp_path / "missing", "nyq", formats=("png",))
        failed = bg.wait()
    assert len(failed) == 1
    label, stem, msg = failed[0]
    assert (label, stem) == ("paper000.coupling", "nyq") and "nyq" in msg


def test_leaving_with_an_exception_stops_the_worker(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with BackgroundFigures() as bg:
            assert bg._pool is None                  # no process before the first figure
            for k in range(6):
                save_figure(_figure(k), tmp_path, f"f{k}", formats=("png", "pdf"))
            pool = bg._pool
            raise KeyboardInterrupt
    assert all(not p.is_alive() for p in pool._pool)
    # outside a block save_figure saves here again
    save_figure(_figure(), tmp_path, "after", formats=("png",))
    assert (tmp_path / "after.png").is_file()


def test_a_plot_built_by_the_worker_writes_the_same_png(tmp_path):
    # save_plot sends the function and its arrays; the worker builds and saves the figure
    from rovlab.plot import plot_nyquist_array, save_plot

    G = np.random.default_rng(1).standard_normal((50, 3, 3)) * (1 + 0.3j)
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir(), there.mkdir()
    labels = (["a", "b", "c"], ["x", "y", "z"])
    save_plot(plot_nyquist_array, (G, *labels), {"title": "t"}, directory=here, stem="n", formats=("png",))
    with BackgroundFigures() as bg:
        paths = save_plot(plot_nyquist_array, (G, *labels), {"title": "t"}, directory=there, stem="n",
                          formats=("png",))
        assert not (there / "n.png").exists() or bg._pool is None  # queued, not drawn here
        assert bg.wait() == []
    assert [p.name for p in paths] == ["n.png"]
    assert (here / "n.png").read_bytes() == (there / "n.png").read_bytes()


def test_a_plot_that_fails_in_the_worker_is_named_with_its_figure(tmp_path):
    from rovlab.plot import plot_nyquist_array, save_plot

    with BackgroundFigures() as bg:
        bg.label = "paper001.coupling"
        # a 2-D array is no frequency-response stack: the build raises in the worker
        save_plot(plot_nyquist_array, (np.ones((3, 3)), ["a"], ["b"]), directory=tmp_path, stem="bad",
                  formats=("png",))
        failed = bg.wait()
    assert [(label, stem) for label, stem, _ in failed] == [("paper001.coupling", "bad")]


def test_the_same_plot_twice_is_drawn_once_and_copied(tmp_path):
    from rovlab.plot import plot_step_array, save_plot

    Y = np.random.default_rng(2).standard_normal((40, 2, 2)).cumsum(axis=0)
    t = np.linspace(0, 4, 40)

    def plot(directory, stem, data=Y):
        save_plot(plot_step_array, (t, data, ["a", "b"], ["x", "y"]), directory=directory, stem=stem,
                  formats=("png",))

    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    with BackgroundFigures() as bg:
        plot(a, "f")
        plot(b, "g")            # equal: copied
        plot(b, "h", 2 * Y)     # another plot: drawn
        assert len(bg._copies) == 1
        assert bg.wait() == []
    assert (a / "f.png").read_bytes() == (b / "g.png").read_bytes() != (b / "h.png").read_bytes()
    # the copy of a plot whose save failed is drawn on its own: the failure is the source's alone
    with BackgroundFigures() as bg:
        bg.label = "s"
        plot(tmp_path / "missing", "x", 3 * Y)
        plot(a, "y", 3 * Y)
        failed = bg.wait()
    assert [stem for _, stem, _ in failed] == ["x"] and (a / "y.png").is_file()
