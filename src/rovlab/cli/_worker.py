"""Preloaded into the worker processes of the local dask clusters a ``rovlab`` command starts
(dask config ``distributed.worker.preload``, set by `rovlab.cli.main`; loaded by file, so the
worker does not import the command line).

Ctrl-C at a terminal reaches every process of the foreground group, the workers too; they are
stopped by the client that started them, so they ignore SIGINT rather than print tracebacks of
their own shutdown.  What a worker logs about the cluster going away under it (a cancelled task,
a heartbeat to a scheduler that has closed) is dropped for the same reason: an interrupted
command says one line, rovlab's.  Anything else a worker logs still shows.
"""

from __future__ import annotations

import logging
import signal

#: what a worker logs while the cluster is shut down under it
_SHUTDOWN = ("CancelledError", "Failed to communicate with scheduler", "Scheduler was unaware of this worker",
             "Stream is closed", "Connection to scheduler broken", "Timed out trying to connect",
             "CommClosedError", "Worker process still alive", "Close worker", "Stopping worker")


class _ShutdownChatter(logging.Filter):
    def __init__(self, worker=None):
        super().__init__()
        self.worker = worker

    def filter(self, record: logging.LogRecord) -> bool:
        status = str(getattr(self.worker, "status", "running"))
        if "clos" in status or "fail" in status:
            return False
        text = record.getMessage()
        if record.exc_info:
            text += " " + repr(record.exc_info[1])
        return not any(p in text for p in _SHUTDOWN)


def dask_setup(worker=None) -> None:
    """The preload hook distributed calls in each worker process."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread of the worker process
        pass
    f = _ShutdownChatter(worker)
    for name in ("distributed", ""):
        for h in logging.getLogger(name).handlers:
            h.addFilter(f)
