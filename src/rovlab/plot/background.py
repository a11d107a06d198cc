"""Figures saved by a second process while this one goes on computing.

Drawing a figure to PNG and PDF is most of the time a long report spends in matplotlib (about
19 s of ``rovlab reproduce``'s 52 s on 2 cores: the 6 x 6 Nyquist arrays' tick layout above all),
and it depends on nothing the next stage computes.  Inside ``with BackgroundFigures():`` every
`rovlab.plot.save_figure` pickles the figure (matplotlib figures pickle whole, about a quarter
of a save's cost) and hands it to one worker process, which unpickles and saves it; the caller
goes straight on.  The PNG a worker writes is byte-identical to the one this process would have
written (tested).

`rovlab.plot.save_plot` hands over the plot function and its arrays instead of a built figure:
the worker builds it too (the 6 x 6 arrays, whose subplots cost more to create than their data
costs to send), and a plot submitted twice with equal arguments is drawn once and its files copied.

A figure that does not pickle (an artist holding a lambda) is saved here as before.  `wait`
collects every save and returns the ones that failed with the figure's name and why, so that the
caller reports them on the stage that drew the figure; leaving the block with an exception
(Ctrl-C included) terminates the worker at once, before the caller removes its half-built
folder.

The worker is a spawned process (a fork of a process with dask's and numba's threads can
deadlock).  It is started with SIGINT and SIGTERM blocked, so a terminal's Ctrl-C to the whole
process group meets it before its start has ignored SIGINT (the parent alone decides how an
interrupted run ends and prints one line); the signals stay pending for the parent, never lost.
"""

from __future__ import annotations

import logging
import multiprocessing
import hashlib
import pickle
import shutil
import signal
import threading
from collections import deque
from pathlib import Path

from rovlab.plot._figure import _BACKGROUND, save_figure_here

__all__ = ["BackgroundFigures"]

_log = logging.getLogger("rovlab")
_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: figures handed to the worker at a time (one saving, one ready for when it ends)
IN_FLIGHT = 2


def _worker_start() -> None:
    # the parent handles Ctrl-C; it ends this process with SIGTERM (Pool.terminate), whose
    # default action is a silent exit
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)


def _failure(stem, exc) -> str:
    return f"figure {stem} could not be saved: {type(exc).__name__}: {exc}"


class _Plot:
    """A figure still to be built: ``build(*args, **kwargs)`` (`rovlab.plot.save_plot`)."""

    def __init__(self, build, args, kwargs):
        self.build, self.args, self.kwargs = build, args, kwargs


def _save(blob: bytes, directory: str, stem: str, formats: tuple) -> list:
    obj = pickle.loads(blob)
    fig = obj.build(*obj.args, **obj.kwargs) if isinstance(obj, _Plot) else obj
    return [str(p) for p in save_figure_here(fig, directory, stem, formats)]


class BackgroundFigures:
    """Context manager: `rovlab.plot.save_figure` inside it saves in a worker process.

    Attributes
    ----------
    label : str
        Attached to each figure submitted from now on and returned with its failure by `wait`
        (``rovlab reproduce`` sets it to the stage that is running).
    """

    def __init__(self):
        self.label = ""
        self._pool = None
        self._started = False
        self._token = None
        self._lock = threading.Lock()
        self._queue: deque = deque()      # submitted, not yet handed to the worker
        self._jobs: list = []             # handed to the worker (or saved here): (label, stem, result)
        #: (sha256 of the pickled plot, formats) -> (directory, stem, label) of its first submission
        self._seen: dict = {}
        #: figures identical to one submitted before: (label, stem, save arguments, source directory,
        #: source stem), copied from the source's files once it is saved (`wait`), drawn if that failed
        self._copies: list = []
        #: jobs handed to the worker whose callback has not run (a job's callback runs before the
        #: job reads as ready, so `ready()` would count the job that is ending)
        self._running = 0

    def __enter__(self) -> "BackgroundFigures":
        self._token = _BACKGROUND.set(self)
        self._started = False
        return self

    def _start(self) -> None:
        """The worker, at the first figure (a run that draws none starts no process)."""
        self._started = True
        ctx = multiprocessing.get_context("spawn")
        old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
        try:
            self._pool = ctx.Pool(1, initializer=_worker_start)
        except OSError as exc:  # no process to be had (a sandbox's limits): save here, as before
            _log.info("figures are saved in this process: no worker process (%s)", exc)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    def submit(self, fig, directory, stem: str, formats) -> list | None:
        """Queue ``fig`` to be saved as DIRECTORY/STEM.<format>; returns the paths it will have,
        or None when the figure cannot travel (the caller then saves it itself)."""
        return self._submit(fig, directory, stem, formats)

    def submit_plot(self, build, args: tuple, kwargs: dict, directory, stem: str, formats) -> list | None:
        """Queue the figure ``build(*args, **kwargs)`` to be built and saved by the worker (see
        `submit`; None when the function or its arguments cannot travel)."""
        return self._submit(_Plot(build, args, kwargs), directory, stem, formats)

    def _submit(self, obj, directory, stem: str, formats) -> list | None:
        if not self._started:
            self._start()
        if self._pool is None:
            return None
        try:
            blob = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # noqa: BLE001 - any artist (or argument) that does not pickle: save it here
            return None
        # the same plot twice (paper 000's Fig. 2 is paper 001's Fig. 12: the same plant before
        # scaling) is drawn once and its files copied: equal function and arguments draw equal
        # files.  (A built figure never pickles alike twice: its transforms are keyed by id.)
        key = (hashlib.sha256(blob).digest(), tuple(formats)) if isinstance(obj, _Plot) else None
        with self._lock:
            here = (str(directory), stem, self.label)
            first = self._seen.setdefault(key, here) if key else here
            args = (blob, str(directory), stem, tuple(formats))
            if first[:2] != here[:2]:
                self._copies.append((self.label, stem, args, *first))
                return [Path(directory) / f"{stem}.{ext}" for ext in formats]
            self._queue.append((self.label, stem, args))
        self._dispatch()
        return [Path(directory) / f"{stem}.{ext}" for ext in formats]

    def _dispatch(self, _result=None) -> None:
        # the worker holds at most IN_FLIGHT figures; the rest wait here, so that `wait` can save
        # some of them itself while the worker saves the others (the report's last figures are
        # saved on both cores).  Called again from the pool's result thread as each save ends.
        with self._lock:
            pool = self._pool
            while pool is not None and self._queue and self._running < IN_FLIGHT:
                label, stem, args = self._queue.popleft()
                self._running += 1
                self._jobs.append((label, stem, pool.apply_async(_save, args, callback=self._ended,
                                                                 error_callback=self._ended)))

    def _ended(self, _result) -> None:
        """A job's callback (the pool's result thread): one fewer in flight, hand over the next."""
        with self._lock:
            self._running -= 1
        self._dispatch()

    def wait(self) -> list:
        """Wait for every queued figure, saving waiting ones here meanwhile; returns
        ``[(label, stem, message)]`` of those that failed."""
        failed = []
        while True:
            with self._lock:
                item = self._queue.pop() if self._queue else None   # the newest: the worker takes the oldest
            if item is None:
                break
            label, stem, args = item
            try:
                _save(*args)
            except Exception as exc:  # noqa: BLE001 - reported on the figure's stage
                failed.append((label, stem, _failure(stem, exc)))
        with self._lock:
            jobs, self._jobs = self._jobs, []
        for label, stem, job in jobs:
            try:
                job.get()
            except Exception as exc:  # noqa: BLE001 - reported on the figure's stage
                failed.append((label, stem, _failure(stem, exc)))
        with self._lock:
            copies, self._copies = self._copies, []
        bad = {(lab, s) for lab, s, _ in failed}   # a failed save may leave part of a file
        for label, stem, args, src_dir, src_stem, src_label in copies:
            _blob, directory, _stem, formats = args
            try:
                if (src_label, src_stem) in bad:
                    raise FileNotFoundError(f"{src_dir}/{src_stem}")
                for ext in formats:
                    shutil.copyfile(Path(src_dir) / f"{src_stem}.{ext}", Path(directory) / f"{stem}.{ext}")
            except OSError:
                # the source failed (or its copy did): this one is drawn on its own, so that its
                # failure, if any, is its own and names its own folder
                try:
                    _save(*args)
                except Exception as exc:  # noqa: BLE001 - reported on the figure's stage
                    failed.append((label, stem, _failure(stem, exc)))
        return failed

    def __exit__(self, exc_type, exc, tb) -> None:
        _BACKGROUND.reset(self._token)
        if self._pool is None:
            return
        if exc_type is None:
            self.wait()
        with self._lock:
            pool, self._pool = self._pool, None
            self._queue.clear()
        if exc_type is None:
            pool.close()
        else:
            pool.terminate()
        pool.join()

