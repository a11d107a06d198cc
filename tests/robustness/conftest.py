"""Fixtures of the robustness tests: running a command in this process or in a subprocess, making
the work fail if it starts, a quick reproduce, a shared dask cluster, small tmpfs mounts."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import uuid
from pathlib import Path

import pytest

from _registry import Ran, expand, write_spec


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


