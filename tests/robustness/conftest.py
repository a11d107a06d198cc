"""Fixtures of the robustness tests: running a command in this process or in a subprocess, making
the work fail if it starts, a quick reproduce, a shared dask cluster, small tmpfs mounts."""

from __future__ import annotations

import contextlib
import importlib
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from _registry import Ran, expand, write_spec

#: the environment of every subprocess (one BLAS thread, no display)
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}
#: a subprocess that takes longer than this fails its test instead of hanging the suite
TIMEOUT = 120


@pytest.fixture
def run(capsys, tmp_path):
    """``run(args, **placeholders) -> Ran``: the command in this process (`rovlab.cli.main`)."""
    from rovlab.cli import main

    def _run(args, **values):
        capsys.readouterr()
        code = main(expand(args, **{"tmp": tmp_path, **values}))
        cap = capsys.readouterr()
        # one message per line however long: rich wraps nothing when soft_wrap is on, but a
        # test should not depend on it
        return Ran(code, cap.err.replace("\n  ", " "), cap.out)

    return _run


@pytest.fixture
def no_work(monkeypatch):
    """``no_work(command)``: from now on the command's work raises, so a check that happens
    only after the work started fails the test."""

    def _patch(cmd):
        # every module imported before any is patched: a module imported while another's function
        # is patched would bind the stand-in for good (``from ... import name``), and leak it into
        # every later test
        mods = [(importlib.import_module(t.partition(":")[0]), t.partition(":")[2], t) for t in cmd.work]
        for mod, attr, target in mods:

            def boom(*a, _t=target, **k):
                raise AssertionError(f"the work started ({_t}) before the options were checked")

            monkeypatch.setattr(mod, attr, boom)

    return _patch


@pytest.fixture
def tiny_reproduce(monkeypatch):
    """``rovlab reproduce`` with one trivial stage per paper: the report folder in a second."""
    from rovlab.studies import paper000, paper001
    from rovlab.studies.stage import Stage, StageOutput

    def tiny(ctx):
        return StageOutput({"value": 1.0}, text="tiny stage")

    monkeypatch.setattr(paper001, "STAGES", (Stage("tiny", "a tiny stage", tiny),))
    monkeypatch.setattr(paper000, "STAGES", ())


@pytest.fixture(scope="session")
def scheduler():
    """The address of one dask LocalCluster shared by the sweep runs in this process."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c.scheduler_address


@pytest.fixture
def spec(tmp_path):
    return write_spec(tmp_path)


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


# ---------------------------------------------------------------------------------- tmpfs
@pytest.fixture
def tmpfs(tmp_path):
    """``tmpfs(size) -> Path``: a fresh tmpfs of ``size`` (e.g. "600k") mounted in the test's
    folder; skipped unless running as root where mounting is permitted.  Unmounted afterwards."""
    mounted = []

    def _mount(size: str, name: str | None = None) -> Path:
        if os.name != "posix" or os.geteuid() != 0 or shutil.which("mount") is None:
            pytest.skip("a tmpfs needs root (mount -t tmpfs)")
        d = tmp_path / (name or f"fs-{uuid.uuid4().hex[:6]}")
        d.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(d)], capture_output=True,
                           text=True)
        if r.returncode != 0:
            pytest.skip(f"mount is not permitted here: {r.stderr.strip()}")
        mounted.append(d)
        return d

    yield _mount
    for d in reversed(mounted):
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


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
