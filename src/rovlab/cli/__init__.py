"""The ``rovlab`` command (one module per command group; shared parts in `_common`).

Every user error (a bad vehicle file, a bad option, a diverging simulation) is a `RovlabError`:
it is printed as one message without a traceback and the command exits with status 2; so is a
disk fault (a full disk, a read-only folder).  Every option is checked before the work starts.
Output folders are built in a temporary sibling and moved into place only when complete, and
never delete a file rovlab did not write (``rovlab._io``, ``docs/output.md``).

SIGINT (Ctrl-C) and SIGTERM end the command with status 130 and one line: the first one unwinds
the command (temporary output removed, a sweep's finished cases kept), and signals that follow
within `GRACE` seconds (a terminal's Ctrl-C reaches every process of the group, a supervisor may
send SIGTERM right after) do not cut that clean-up short; one that comes later stops at once.  An
interrupt that arrives once the result is in place exits 0 and says the result is complete.

"At any moment": from the first lines of ``import rovlab`` (which install a handler that exits at
once: nothing can have been written while the command's modules load) to the end; an interrupt
that the code it lands in drops (a weakref callback, a ``__del__``, a library's bare ``except``)
is raised again (`_Interrupt`), one that comes out as another error is still the interrupt
(`main`), and a clean-up that has not ended `CLEANUP_LIMIT` seconds after the first signal is
cut short.
"""

from __future__ import annotations

import os
import signal
import sys
import threading


def _run_as_command() -> bool:
    """This process is the ``rovlab`` console script or ``python -m rovlab.cli`` (not a worker
    process it started, which inherits its argv)."""
    import multiprocessing

    me = multiprocessing.current_process()
    # a spawned child imports the parent's main script (this module, through the console
    # script) while it starts, before parent_process() is known
    if multiprocessing.parent_process() is not None or me.name != "MainProcess" or \
            getattr(me, "_inheriting", False):
        return False
    argv0 = os.path.basename(sys.argv[0]) if sys.argv else ""
    orig = getattr(sys, "orig_argv", [])
    return argv0 in ("rovlab", "rovlab.exe") or "rovlab.cli" in orig[1:3]


from rovlab import _interrupted_while_starting  # noqa: E402 - installed by rovlab/__init__ already

if _run_as_command() and threading.current_thread() is threading.main_thread():
    # ``import rovlab`` installed it for the console script and ``python -m rovlab.cli`` before
    # its own imports; here again for any other way of starting the command, before the imports
    # below (typer, rich: ~0.3 s), so Ctrl-C there is no traceback either
    for _s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_s, _interrupted_while_starting)

import _thread  # noqa: E402
import contextlib  # noqa: E402
import logging  # noqa: E402
import time  # noqa: E402
from typing import Optional  # noqa: E402

import typer  # noqa: E402

from rovlab.cli import _common  # noqa: E402
from rovlab.cli._common import app, err_console  # noqa: E402
from rovlab.errors import RovlabError  # noqa: E402

# registering the commands (the order is the help's)
from rovlab.cli import model, studies, simulate, vehicle, bench  # noqa: E402,F401

__all__ = ["app", "main", "GRACE"]

#: seconds after a first SIGINT / SIGTERM during which further ones let the clean-up finish
GRACE = 3.0
#: commands that start local dask clusters (their workers get ``_worker.py`` preloaded)
_DASK_COMMANDS = ("sweep", "reproduce")
#: loggers whose shutdown chatter an interrupt silences
_NOISY = ("distributed", "tornado", "asyncio", "bokeh")
#: times a first interrupt that was dropped (raised inside a weakref callback or a __del__, where
#: Python only reports an exception, or swallowed by a bare except) is raised again
_REDELIVER = 20
#: seconds the clean-up after a first interrupt may take before the command stops anyway (closing
#: a local dask cluster takes a few; a KeyboardInterrupt raised inside the interpreter's import
#: machinery can leave a module lock held, and the clean-up waiting on it forever)
CLEANUP_LIMIT = 30.0


def _usage_error_types() -> tuple:
    types = [t for t in (getattr(typer, "TyperException", None),) if t is not None]
    try:  # typer < 0.29 raised click's own exceptions
        import click

        types.append(click.exceptions.ClickException)
    except ImportError:
        pass
    return tuple(types)


_USAGE_ERRORS = _usage_error_types()


class _Interrupt(KeyboardInterrupt):
    """The KeyboardInterrupt a first SIGINT / SIGTERM raises.

    Python drops an exception raised where it cannot propagate (a weakref callback, such as the
    import system's module locks have, or a ``__del__``), and a library's bare ``except`` drops it
    too: the command would then go on as if nothing had happened.  So when one of these is freed
    without having reached `main` (its ``__del__``), the handler is asked to raise another one
    (`_Interrupts.swallowed`).  typer's conversion of the interrupt into the exit status 130 is
    no loss: `main` reads the status.
    """

    #: the handler of the running command (None between commands)
    owner: "_Interrupts | None" = None

    def __del__(self):
        owner = _Interrupt.owner
        if owner is None or owner.settled:
            return
        # freed where typer turned it into the exit status (``except KeyboardInterrupt: raise
        # Exit(130)``, then ``return e.exit_code``): `main` reads that
        try:
            where = str(sys._getframe(1).f_globals.get("__name__", ""))
        except ValueError:  # pragma: no cover - freed outside any Python frame
            where = ""
        if where.startswith(("typer.", "click.")):
            return
        owner.swallowed()


class _Interrupts:
    """The SIGINT / SIGTERM handler of one command (see the module notes)."""

    def __init__(self):
        self.count = 0
        self.first: float | None = None
        self.saved: dict = {}
        self.gate: _StderrGate | None = None
        self.signum = signal.SIGINT
        #: the process is the command (not a test calling `main`): a clean-up that hangs is ended
        self.watchdog = False
        #: `main` has taken the interrupt in hand: nothing is raised again
        self.settled = False
        #: the command is over: the helper thread ends
        self.done = False
        #: a first interrupt was dropped: the helper asks the handler for another
        self.redeliver = False
        self.redelivered = 0
        self._pinged = False

    def __call__(self, signum, frame):
        if self._pinged:  # the helper, asking for the dropped interrupt again (not a signal)
            self._pinged = False
            if self.redeliver and not self.settled:
                self.redeliver = False
                raise _Interrupt
            return
        if self.settled:
            # `main` is ending (its result or its interrupt line decided): a signal now must not
            # raise inside its clean-up, which restores the hooks an interrupt silenced
            return
        self.count += 1
        if self.count == 1:
            self.first = time.monotonic()
            self.signum = signum
            _common.RUN.interrupted = True
            if self.gate is not None:
                self.gate.close()
            self.hush()
            # a bare thread (no lock of the threading module, which the code this handler
            # interrupts may hold)
            _thread.start_new_thread(self._helper, ())
            raise _Interrupt
        if time.monotonic() - (self.first or 0.0) <= GRACE:
            return  # the clean-up the first signal started goes on
        line, rc = _interrupt_line()
        os.write(2, (line + " (stopped at once by a second signal)\n").encode())
        os._exit(rc)

    def swallowed(self) -> None:
        """An `_Interrupt` was dropped before `main` took it in hand: raise another (flags only:
        this runs in a ``__del__``)."""
        if self.redelivered < _REDELIVER:
            self.redelivered += 1
            self.redeliver = True

    def settle(self) -> None:
        """`main` has the interrupt in hand: raise no more."""
        self.settled = True
        self.redeliver = False

    def _helper(self) -> None:
        """From the first signal to the end of the command: ask the main thread's handler again
        for a dropped interrupt (`_thread.interrupt_main`; it cannot raise from here), and, in
        the command's process, end a clean-up that has not ended within `CLEANUP_LIMIT` s."""
        while not self.done:
            time.sleep(0.02)
            if self.redeliver and not self.settled:
                self._pinged = True
                try:
                    _thread.interrupt_main(self.signum)
                except (TypeError, ValueError):  # pragma: no cover - no Python handler for it
                    pass
            if self.watchdog and not self.done and time.monotonic() - (self.first or 0.0) > CLEANUP_LIMIT:
                line, rc = _interrupt_line()
                os.write(2, (line + f" (stopped: the clean-up did not end within {CLEANUP_LIMIT:g} s)\n").encode())
                os._exit(rc)

    def hush(self) -> None:
        """From the first signal on, only rovlab speaks: the dask cluster's shutdown logs,
        thread and 'exception ignored' tracebacks are dropped."""
        # every logger of those families: one with its own level (tornado.application has
        # ERROR) does not follow its parent's
        names = [n for n in list(logging.root.manager.loggerDict)
                 if any(n == p or n.startswith(p + ".") for p in _NOISY)]
        names = sorted(set(names) | set(_NOISY))
        self.saved["levels"] = {n: logging.getLogger(n).level for n in names}
        for n in names:
            logging.getLogger(n).setLevel(logging.CRITICAL + 10)
        self.saved["excepthook"] = threading.excepthook
        self.saved["unraisablehook"] = sys.unraisablehook
        self.saved["sys.excepthook"] = sys.excepthook
        threading.excepthook = lambda args: None
        sys.unraisablehook = lambda args: None
        # C code that reports an error by PyErr_Print calls sys.excepthook: numpy's
        # ``import_array()``, which every C extension built on numpy runs in its module init
        # (numba's _dispatcher), prints the KeyboardInterrupt that lands in numpy's import so,
        # then raises an ImportError (which `main` treats as the interrupt)
        sys.excepthook = lambda *args: None

    def restore(self) -> None:
        for n, level in self.saved.get("levels", {}).items():
            logging.getLogger(n).setLevel(level)
        if "excepthook" in self.saved:
            threading.excepthook = self.saved["excepthook"]
            sys.unraisablehook = self.saved["unraisablehook"]
            sys.excepthook = self.saved["sys.excepthook"]


def _interrupt_line() -> tuple[str, int]:
    """The one line an interrupt prints, and the exit status."""
    run = _common.RUN
    if run.result_complete:
        where = f"{run.out} is" if run.out else "the result is"
        return f"rovlab: interrupted after the result was complete: {where} written in full", 0
    if run.interrupt_note:
        return f"rovlab: interrupted: {run.interrupt_note}", 130
    if run.out is not None:
        return f"rovlab: interrupted; nothing half-written was left at {run.out}", 130
    return "rovlab: interrupted", 130


def _install(handler, previous: dict) -> dict:
    """Install ``handler`` for SIGINT and SIGTERM, recording each handler it replaces in
    ``previous`` as it goes (a signal between the two raises with the first one recorded)."""
    if threading.current_thread() is not threading.main_thread():
        return previous  # called from a worker thread: leave signals alone
    for s in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[s] = signal.signal(s, handler)
        except (ValueError, OSError):  # pragma: no cover
            pass
    return previous


@contextlib.contextmanager
def _dask_workers_quiet(argv):
    """For a command that starts local dask clusters: Ctrl-C reaches rovlab only.

    A terminal sends SIGINT to every process of the foreground group, dask's worker processes
    too, which print tracebacks (or, caught while their interpreter starts, a fatal error).  So
    every thread started during the command starts with SIGINT blocked (the main thread alone
    receives it, and the worker processes those threads spawn inherit the block), and the
    workers get ``_worker.py`` preloaded, which ignores SIGINT and drops their shutdown chatter.
    SIGTERM stays as it is: it is how a worker is stopped.
    """
    if not argv or argv[0] not in _DASK_COMMANDS:
        yield
        return
    start = threading.Thread.start
    can_mask = hasattr(signal, "pthread_sigmask")

    def start_without_sigint(self, *args, **kwargs):
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            return start(self, *args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    try:
        import dask
        import distributed  # noqa: F401 - its config defaults first: dask.config.set restores
        # the keys it set on exit, and would take distributed's whole section with it otherwise
    except ImportError:  # pragma: no cover
        dask = None
    with contextlib.ExitStack() as stack:
        if dask is not None:
            # by file, so a worker does not import the whole command line for it
            here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_worker.py")
            preload = list(dask.config.get("distributed.worker.preload", []) or [])
            if here not in preload:
                preload.append(here)
            stack.enter_context(dask.config.set({"distributed.worker.preload": preload}))
        if can_mask and threading.current_thread() is threading.main_thread():
            threading.Thread.start = start_without_sigint
            stack.callback(setattr, threading.Thread, "start", start)
        yield


class _StderrGate:
    """Standard error of the processes a command starts, passed on until the first interrupt
    and dropped after it (their shutdown tracebacks and log lines when the cluster is torn down
    under them).

    File descriptor 2 becomes a pipe that the child processes inherit and a thread forwards to
    the real standard error; rovlab's own messages (``sys.stderr``) go to the real one directly.
    Only for the console script (a test calling `main` in-process keeps its streams).
    """

    def __init__(self):
        self.open = True
        self._saved_fd = os.dup(2)
        self._saved_stderr = sys.stderr
        r, w = os.pipe()
        os.dup2(w, 2)
        os.close(w)
        self._r = r
        sys.stderr = open(os.dup(self._saved_fd), "w", buffering=1, encoding=getattr(sys.stderr, "encoding", None)
                          or "utf-8", errors="backslashreplace", closefd=True)
        self._thread = threading.Thread(target=self._forward, name="rovlab stderr gate", daemon=True)
        self._thread.start()

    def _forward(self) -> None:
        while True:
            try:
                chunk = os.read(self._r, 65536)
            except OSError:
                return
            if not chunk:
                return
            if self.open:
                try:
                    os.write(self._saved_fd, chunk)
                except OSError:
                    return

    def close(self) -> None:
        """Stop passing the children's output on (the first interrupt)."""
        self.open = False


def main(argv: Optional[list[str]] = None) -> int:
    """Entry point; returns the exit status (the console script passes it to sys.exit).

    A RovlabError (or a disk fault) becomes one message on stderr and status 2; usage errors keep
    click's status 2; an interrupt is status 130 (0 if the result was already complete).  Once a
    first SIGINT / SIGTERM has arrived, whatever ends the command ends it as the interrupt (one
    line, 130): the KeyboardInterrupt may surface as another error (raised inside an import it
    comes out as an ImportError of a C extension or a RuntimeError of a class body's
    ``__set_name__``, inside distributed as an AssertionError, in a cluster's clean-up as a
    RovlabError), or be swallowed whole by a library (the command then returns as if it had
    finished).
    """
    as_command = argv is None
    if argv is None:
        argv = sys.argv[1:]
    _common.RUN = _common.RunState()
    interrupts = _Interrupts()
    interrupts.watchdog = as_command
    _Interrupt.owner = interrupts
    # while the handler and the stderr gate are set up, SIGINT / SIGTERM are held by the kernel
    # (in a process with no other thread to take them: the command at its start), so that the
    # gate is never left half-made; a signal that still comes (another thread took it) raises
    # inside the try below, and the handlers swapped so far are in ``previous``
    mask = getattr(signal, "pthread_sigmask", None) if threading.current_thread() is threading.main_thread() else None
    held = mask(signal.SIG_BLOCK, (signal.SIGINT, signal.SIGTERM)) if mask else None
    previous: dict = {}
    try:
        _install(interrupts, previous)
        if as_command and argv and argv[0] in _DASK_COMMANDS and os.name == "posix":
            try:
                interrupts.gate = _StderrGate()
            except OSError:  # pragma: no cover - no pipe: the children write to stderr as they are
                interrupts.gate = None
        if mask:
            mask(signal.SIG_SETMASK, held)  # a signal held meanwhile is handled here, inside the try
            mask = None
        try:
            with _dask_workers_quiet(argv):
                rv = app(args=list(argv), standalone_mode=False, prog_name="rovlab")
        except BaseException as exc:  # noqa: B902 - sorted out in _status
            return _status(exc, interrupts)
        # typer (standalone_mode=False) turns Ctrl-C into a *returned* exit code (130); a command
        # returns None otherwise
        if (isinstance(rv, int) and rv == 130) or interrupts.count:
            return _interrupted(interrupts)
        return rv if isinstance(rv, int) else 0
    except BaseException as exc:  # noqa: B902 - a signal while an error was being reported
        if not interrupts.count or isinstance(exc, SystemExit):
            raise
        return _interrupted(interrupts)
    finally:
        if mask:  # an interrupt (taken by another thread) ended the set-up: unblock, quietly
            try:
                mask(signal.SIG_SETMASK, held)
            except BaseException:  # noqa: B902 - a held signal: the interrupt already ending the command
                pass
        interrupts.settle()
        interrupts.done = True
        _Interrupt.owner = None
        if as_command:
            # the process ends now: a late signal must not turn into a traceback at exit, nor,
            # after an interrupt, the exit handlers of a half-started or half-closed dask
            # cluster (distributed's close_clusters asserts on workers still starting)
            for s in previous:
                signal.signal(s, signal.SIG_IGN)
            if not interrupts.count:
                interrupts.restore()
            # A KeyboardInterrupt that ended an exec() or eval() of a string (dataclasses and
            # namedtuple build their methods so, while a module is imported) leaves CPython's
            # "exit by SIGINT" flag set, and under ``python -m`` the interpreter would then end by
            # SIGINT whatever status we return; an exec of a string that completes clears it.
            exec("pass", {})
        else:
            from rovlab._io import _put_back  # (loaded by now: every command writes through it)

            _put_back(previous)  # each handler back, even if a signal comes between two of them
            interrupts.restore()


def _interrupted(interrupts: _Interrupts) -> int:
    """Print the interrupt's one line; its exit status.

    In the command's own process the process then ends at once (`os._exit`): the command has
    unwound and cleaned up, and the interpreter's finalisation after an interrupt can abort in a
    library's thread (measured: "Fatal Python error: PyThreadState_Get" from a native thread of a
    compilation the interrupt cut short, exit -6 instead of 130).
    """
    interrupts.settle()
    line, rc = _interrupt_line()
    err_console.print(line, markup=False, highlight=False)
    if interrupts.watchdog:
        interrupts.done = True
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(rc)
    return rc


def _status(exc: BaseException, interrupts: _Interrupts) -> int:
    """The exit status of a command that raised ``exc`` (its message printed); re-raises what
    is not the command's to report (a bug: its traceback is the report)."""
    if isinstance(exc, typer.Exit):  # --help and friends
        return int(getattr(exc, "exit_code", 0) or 0)
    if isinstance(exc, SystemExit):
        raise exc
    if interrupts.count or isinstance(exc, (typer.Abort, KeyboardInterrupt)):
        return _interrupted(interrupts)
    if isinstance(exc, RovlabError):
        err_console.print(f"rovlab: error: {exc}", style="bold red", markup=False, highlight=False)
        return 2
    if isinstance(exc, _USAGE_ERRORS):  # usage errors (typer >= 0.29 vendors click; older typer uses click)
        show = getattr(exc, "show", None)
        show() if show else err_console.print(f"rovlab: error: {exc}", markup=False)
        return int(getattr(exc, "exit_code", 2))
    if isinstance(exc, MemoryError):  # a size no check foresaw: say so, without a traceback
        err_console.print(f"rovlab: error: out of memory ({exc or 'the computation is too large'}); nothing "
                          "half-written was left; make the problem smaller (a shorter --duration, a coarser grid)",
                          style="bold red", markup=False, highlight=False)
        return 2
    if isinstance(exc, OSError):  # a disk fault outside an output folder's own handling
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        err_console.print(f"rovlab: error: {exc.strerror or exc}{where}", style="bold red", markup=False,
                          highlight=False)
        return 2
    raise exc


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
