"""Concurrent writers: two rovlab runs on one ``--out`` never interleave or lose files.  One run at
a time writes a folder (`rovlab._io.output_lock`, a flock on the hidden sibling ``.NAME.lock``):
the second is refused at once, exit 2, naming the folder and the first run's pid; the first ends
with its complete result, consistent with its manifest, and nothing (no lock, no temporary
sibling) is left beside it.  A lock left by a killed run is taken over (the kernel released it).

Every command with ``--out`` in `_registry.COMMANDS` joins these tests by being listed there."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from _registry import OUT_COMMANDS, by_name, expand
from _processes import ENV, finish, placeholders, siblings, spawn, spawn_script, wait_for

from rovlab._io import atomic_directory, lock_path, read_manifest, survey_output

pytestmark = pytest.mark.skipif(os.name != "posix", reason="the lock is a POSIX flock")

IDS = [c.name for c in OUT_COMMANDS]

#: a process that holds the lock of the folder argv[1] until its standard input closes
HOLDER = textwrap.dedent("""
    import sys
    from rovlab._io import output_lock
    with output_lock(sys.argv[1]):
        print("locked", flush=True)
        sys.stdin.read()
""")

#: ``rovlab ARGS`` whose work waits, once started (with the folder's lock held), for a file to appear
HELD = textwrap.dedent("""
    import importlib, os, sys, time
    from pathlib import Path
    {fast}
    go, started = Path(sys.argv[1]), Path(sys.argv[2])
    for target in {targets!r}:
        mod = importlib.import_module(target.partition(":")[0])
        attr = target.partition(":")[2]

        def held(*a, _real=getattr(mod, attr), **k):
            started.write_text(str(os.getpid()))
            while not go.exists():
                time.sleep(0.02)
            return _real(*a, **k)

        setattr(mod, attr, held)
    from rovlab.cli import main
    sys.exit(main(sys.argv[3:]))
""")

#: the quick reproduce of the ``tiny_reproduce`` fixture, in a subprocess
TINY_REPRODUCE = """
from rovlab.studies import paper000, paper001
from rovlab.studies.stage import Stage, StageOutput
def _tiny(ctx):
    return StageOutput({"value": 1.0}, text="tiny stage")
paper001.STAGES = (Stage("tiny", "a tiny stage", _tiny),)
paper000.STAGES = ()
"""


def hold_lock(out):
    p = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], env=ENV, stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "locked", p.stderr.read()
    return p


def release(p):
    p.stdin.close()
    assert p.wait(timeout=30) == 0


@contextlib.contextmanager
def held_run(args, tmp_path, targets, fast=""):
    """``rovlab ARGS`` in a subprocess, held in its work (the folder's lock taken, its checks
    passed); yields ``(process, go)``: ``go()`` lets it finish and returns its `Ran`.  A test that
    fails while it is held kills it (it would wait forever)."""
    go_file, started = tmp_path / "go", tmp_path / "started"
    p = spawn_script(HELD.format(fast=fast, targets=list(targets)), [go_file, started, *args], cwd=tmp_path)

    def go():
        go_file.write_text("")
        return finish(p)

    try:
        wait_for(started.exists, p, what="the first run's work")
        yield p, go
    finally:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.communicate()


def assert_refused(r, out, pid):
    assert r.code == 2, r.err
    assert f"the output folder {out} is being written by another rovlab run (pid {pid})" in r.err, r.err
    assert "before any work" in r.err and "Traceback" not in r.err


def assert_complete(out, cmd):
    """The folder holds one whole result of ``cmd``, every file as its manifest lists it, and
    nothing of a run is left beside it."""
    s = survey_output(out)
    m = read_manifest(out)
    assert m is not None and m.kind == cmd.kind and m.state == "complete"
    assert not s.foreign and set(s.verified) == set(m.files), s.foreign
    for f in cmd.writes:
        assert (out / f).exists(), f
    assert not siblings(out) and not lock_path(out).exists()
    assert sorted(p.name for p in out.parent.iterdir() if p.name.startswith(".")) == []


# --------------------------------------------------------------------------------- the lock
@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_a_folder_another_run_is_writing_is_refused_before_the_work(run, no_work, request, tmp_path, spec, cmd):
    out = tmp_path / "out"
    with atomic_directory(out, kind=cmd.kind) as tmp:  # an earlier result the run would replace
        (tmp / "earlier.txt").write_text("the earlier result")
    before = read_manifest(out).files
    holder = hold_lock(out)
    try:
        no_work(cmd)
        r = run([*cmd.argv, "--out", str(out)], **placeholders(cmd, request, tmp_path, spec))
        assert_refused(r, out, holder.pid)
        s = survey_output(out)
        assert not s.foreign and set(s.verified) == set(before) and (out / "earlier.txt").exists()
    finally:
        release(holder)
    assert not lock_path(out).exists()  # the holder's, removed as it released it


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_two_runs_on_one_folder_one_writes_it_the_other_is_refused(request, tmp_path, spec, cmd):
    # the first run is held in its work (the folder's lock taken, its checks passed) until the
    # second has been refused; then it finishes
    out = tmp_path / "out"
    v = placeholders(cmd, request, tmp_path, spec)
    args = expand([*cmd.argv, "--out", out], **v)
    fast = TINY_REPRODUCE if cmd.fast == "tiny_reproduce" else ""
    with held_run(args, tmp_path, cmd.work, fast) as (first, go):
        second = finish(spawn(args, cwd=tmp_path))
        assert_refused(second, out, first.pid)
        r = go()
    assert r.code == 0, r.err
    assert_complete(out, cmd)


def test_two_runs_started_together_never_interleave(tmp_path):
    # no coordination: whichever takes the lock first writes the folder; the other is refused,
    # or (if it came after the first had finished) replaces the first's result whole
    cmd = by_name("simulate")
    out = tmp_path / "out"
    args = [*cmd.argv, "--out", out]
    ps = [spawn(args, cwd=tmp_path) for _ in range(2)]
    rs = [finish(p) for p in ps]
    assert sorted(r.code for r in rs)[0] == 0 and all(r.code in (0, 2) for r in rs), [r.err for r in rs]
    for r, p in zip(rs, ps):
        if r.code == 2:
            assert f"the output folder {out} is being written by another rovlab run (pid" in r.err, r.err
            assert str(ps[1 - ps.index(p)].pid) in r.err
    assert_complete(out, cmd)


def test_a_lock_left_by_a_killed_run_is_taken_over(run, tmp_path):
    out = tmp_path / "out"
    holder = hold_lock(out)
    holder.kill()  # SIGKILL: no clean-up; the kernel releases the flock with the process
    holder.wait()
    assert lock_path(out).exists()
    r = run(["simulate", *by_name("simulate").argv[1:], "--out", str(out)])
    assert r.code == 0, r.err
    assert_complete(out, by_name("simulate"))


def test_a_file_at_the_locks_name_that_is_not_rovlabs_is_left_alone(run, no_work, tmp_path):
    out = tmp_path / "out"
    mine = lock_path(out)
    mine.write_text("my own lock file\n")
    no_work(by_name("simulate"))
    r = run(["simulate", "--duration", "1", "--out", str(out)])
    assert r.code == 2 and str(mine) in r.err and "is not rovlab's lock file" in r.err, r.err
    assert mine.read_text() == "my own lock file\n" and not out.exists()


def test_a_sweep_and_a_simulation_on_one_folder_exclude_each_other(request, scheduler, tmp_path, spec):
    # the sweep writes in place and the simulation replaces the folder: the one lock serves both
    sweep = by_name("sweep")
    out = tmp_path / "out"
    args = expand([*sweep.argv, "--out", out], spec=spec, scheduler=scheduler)
    with held_run(args, tmp_path, sweep.work) as (first, go):
        second = finish(spawn(["simulate", "--duration", "1", "--out", out], cwd=tmp_path))
        assert_refused(second, out, first.pid)
        assert go().code == 0
    assert_complete(out, sweep)


def test_a_run_refused_while_the_holder_is_still_writing_its_pid_names_it(tmp_path):
    # the holder has its flock but not yet its pid in the file: the refused run looks again
    import fcntl
    import threading

    from rovlab._io import LOCK_HEADER, output_lock
    from rovlab.errors import InputError

    out = tmp_path / "out"
    fd = os.open(lock_path(out), os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another open file description: it conflicts
        late = threading.Timer(0.03, lambda: os.pwrite(fd, f"{LOCK_HEADER}: pid 4242 on {os.uname().nodename}\n"
                                                             .encode(), 0))
        late.start()
        with pytest.raises(InputError, match=r"\(pid 4242\)"):
            with output_lock(out):
                pass
        late.join()
    finally:
        os.close(fd)


def test_an_interrupt_while_the_lock_is_taken_leaves_no_lock_file_nor_the_folders_made_for_it(tmp_path, monkeypatch):
    import rovlab._io as io

    real = io._acquire

    def interrupted(final, in_place):
        lk = real(final, in_place)
        os.kill(os.getpid(), signal.SIGINT)  # lands just after the flock, before the caller holds it
        return lk

    monkeypatch.setattr(io, "_acquire", interrupted)
    with pytest.raises(KeyboardInterrupt):
        with io.output_lock(tmp_path / "a" / "b" / "out"):
            pytest.fail("the interrupt must come before the block")
    assert list(tmp_path.iterdir()) == [] and not io._LOCKS


@pytest.mark.parametrize("at", [2, 4], ids=["between-the-swaps-in", "between-the-swaps-back"])
def test_a_signal_between_the_shields_two_handler_swaps_leaves_both_handlers_as_they_were(monkeypatch, at):
    # signal.signal runs a pending signal's handler before it changes anything: a signal that
    # arrives between the shield's two swaps raises from the second call, by the handler then in place
    import rovlab._io as io

    real = signal.signal
    calls = []

    def swap(s, h):
        calls.append(s)
        if len(calls) == at:
            raise KeyboardInterrupt  # what the handler in place raises
        return real(s, h)

    before = {s: signal.getsignal(s) for s in io._SIGNALS}
    monkeypatch.setattr(signal, "signal", swap)
    ran = []
    with pytest.raises(KeyboardInterrupt):
        with io._shielded():
            ran.append(True)
    monkeypatch.undo()
    assert {s: signal.getsignal(s) for s in io._SIGNALS} == before  # neither left on the shield's hold
    assert ran == ([] if at == 2 else [True])
