"""Helpers of the robustness tests (imported by name: a module called ``conftest`` is shadowed by
another test folder's when pytest collects several folders in one run)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _registry import Ran

#: the environment of every subprocess (one BLAS thread, no display)
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}
#: a subprocess that takes longer than this fails its test instead of hanging the suite
TIMEOUT = 120


def placeholders(cmd, request, tmp_path, spec) -> dict:
    """The placeholders of `_registry.expand` for a run of ``cmd`` (the shared cluster's address,
    the quick-run fixture, when it needs them)."""
    matrix = tmp_path / "gains.csv"
    matrix.write_text("1.0,0.2\n0.1,2.0\n")
    v = {"spec": spec, "tmp": tmp_path, "matrix": matrix}
    if cmd.cluster:
        v["scheduler"] = request.getfixturevalue("scheduler")
    if cmd.fast:
        request.getfixturevalue(cmd.fast)
    return v


def siblings(folder: Path) -> list[str]:
    """Hidden temporary siblings rovlab may leave beside ``folder``."""
    parent = folder.parent
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{folder.name}-")) if parent.exists() else []


# ----------------------------------------------------------------------------- subprocesses
def spawn(args, cwd, **kw) -> subprocess.Popen:
    """``python -m rovlab.cli ARGS`` in its own session (so a test can signal its whole group,
    as a terminal's Ctrl-C does)."""
    return subprocess.Popen([sys.executable, "-m", "rovlab.cli", *map(str, args)], cwd=cwd, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


def spawn_script(code: str, args, cwd) -> subprocess.Popen:
    """A Python driver (``code``, which ends by calling ``rovlab.cli.main()``) with ``sys.argv``
    set to ``rovlab ARGS``."""
    return subprocess.Popen([sys.executable, "-c", code, *map(str, args)], cwd=cwd, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def finish(p: subprocess.Popen, timeout: float = TIMEOUT) -> Ran:
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"the command did not end within {timeout} s; stderr:\n{err[-3000:]}")
    return Ran(p.returncode, err, out)


def wait_for(predicate, p: subprocess.Popen | None = None, timeout: float = 60.0, what: str = "") -> None:
    t0 = time.monotonic()
    while not predicate():
        if p is not None and p.poll() is not None:
            out, err = p.communicate()
            pytest.fail(f"the command ended ({p.returncode}) before {what}; stderr:\n{err[-3000:]}")
        if time.monotonic() - t0 > timeout:
            if p is not None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.02)


def dead_pid() -> int:
    """The pid of a process that has ended."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def remount_read_only(d: Path) -> None:
    r = subprocess.run(["mount", "-o", "remount,ro", str(d)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"remount read-only is not permitted: {r.stderr.strip()}")


def fill(d: Path, leave_kb: int) -> Path:
    """Fill the file system of ``d`` up to ``leave_kb`` KiB free (a file ``d/filler``)."""
    st = os.statvfs(d)
    free = st.f_bavail * st.f_frsize
    n = max(0, free - leave_kb * 1024)
    p = d / "filler"
    with open(p, "wb") as fh:
        with contextlib.suppress(OSError):
            fh.write(b"\0" * n)
    return p
