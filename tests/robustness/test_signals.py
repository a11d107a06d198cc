"""SIGINT / SIGTERM at any moment: exit 130 and one line of rovlab's (no traceback, none of dask's
shutdown noise), nothing half-written left, a sweep's finished cases kept; a second signal
50 ms later still ends in rovlab's exit; an interrupt once the result is in place exits 0 and
says the result is complete; SIGKILL leaves a temporary folder that the next run removes.

Every command runs in a subprocess with a timeout (`conftest.finish`), so a hang fails its test
instead of the suite."""

from __future__ import annotations

import json
import os
import signal
import textwrap
import time

import pytest

from _registry import write_spec
from _processes import ENV, finish, siblings, spawn, spawn_script, wait_for

from rovlab._io import read_manifest, survey_output

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")

#: a linearisation whose validation run (inside the output folder's build) lasts some seconds
LONG_LINEARIZE = ["linearize", "--at", "velocity", "--duration", "5000"]


def rovlab_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.strip()]


def assert_one_line(r, start: str):
    lines = rovlab_lines(r.err)
    assert "Traceback" not in r.err and "distributed" not in r.err and "Error" not in r.err, r.err
    assert lines and lines[-1].startswith(start), r.err
    assert sum(ln.startswith("rovlab:") for ln in lines) == 1, r.err


def building(parent, name):
    return lambda: any(p.name.startswith(f".{name}-") and p.name.endswith(".tmp") for p in parent.iterdir())


@pytest.mark.parametrize("signals", [("SIGINT",), ("SIGTERM",), ("SIGTERM", "SIGINT"), ("SIGINT", "SIGINT")],
                         ids=lambda s: "+".join(s))
def test_an_interrupt_during_the_work_exits_130_and_leaves_nothing(tmp_path, signals):
    parent = tmp_path / "new" / "sub"
    out = parent / "out"
    p = spawn([*LONG_LINEARIZE, "--out", out], cwd=tmp_path)
    wait_for(lambda: parent.exists() and building(parent, "out")(), p, what="the output folder's build")
    for i, name in enumerate(signals):
        if i:
            time.sleep(0.05)
        os.killpg(p.pid, getattr(signal, name))  # the whole group, as a terminal does
    r = finish(p)
    assert r.code == 130, r.err
    assert_one_line(r, f"rovlab: interrupted; nothing half-written was left at {out}")
    assert not (tmp_path / "new").exists()  # the folders created for --out too


def _interpreter_start() -> float:
    """Seconds the interpreter takes here to start and stop with nothing to run (the longest of
    three): before ``import rovlab`` begins, the interpreter's own start (its site-packages
    hooks) is beyond any program's reach."""
    import subprocess
    import sys

    times = []
    for _ in range(3):
        t0 = time.monotonic()
        subprocess.run([sys.executable, "-c", "pass"], env=ENV, check=True)
        times.append(time.monotonic() - t0)
    return max(times)


def _entry_points():
    """How a user starts the command: the console script (if installed beside this Python) and
    ``python -m rovlab.cli``."""
    import sys
    from pathlib import Path

    script = Path(sys.executable).with_name("rovlab")
    return ["module"] + (["script"] if script.is_file() else [])


#: seconds after the interpreter's own start: while rovlab's modules load (typer, rich, numpy,
#: numba: about 0.5 s), then while the command checks its options and loads the vehicle
START_DELAYS = (0.01, 0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6)


@pytest.mark.parametrize("entry", _entry_points())
def test_an_interrupt_at_any_moment_of_the_start_is_one_line_and_130(tmp_path, entry):
    import subprocess
    import sys
    from pathlib import Path

    import rovlab

    base = _interpreter_start()
    package = str(Path(rovlab.__file__).parent) + os.sep  # a frame of rovlab's own code
    cmd = [sys.executable, "-m", "rovlab.cli"] if entry == "module" else \
        [sys.executable, str(Path(sys.executable).with_name("rovlab"))]
    bad, early = [], 0
    for i, delay in enumerate(START_DELAYS):
        out = tmp_path / f"out{i}"
        sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        p = subprocess.Popen([*cmd, "simulate", "--duration", "1", "--out", str(out)], cwd=tmp_path, env=ENV,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        time.sleep(base + delay)
        p.send_signal(sig)
        r = finish(p)
        if (r.code == -sig and not r.err) or ("Traceback" in r.err and package not in r.err):
            # the signal came before ``import rovlab`` began (a machine busier than when the
            # interpreter's start was timed): the interpreter's own default, not rovlab's.  (A
            # traceback naming only the console script, ``bin/rovlab``, is that too: its first
            # lines, written by pip, run before rovlab's.)
            early += 1
            continue
        lines = rovlab_lines(r.err)
        ok = r.code == 130 and "Traceback" not in r.err and "Error" not in r.err and lines and \
            lines[-1].startswith("rovlab: interrupted") and sum(ln.startswith("rovlab:") for ln in lines) == 1
        if not ok:
            bad.append(f"{sig.name} at {base:.3f} + {delay} s: exit {r.code}, stderr:\n{r.err[-1500:]}")
        assert not out.exists() and not siblings(out)
    assert not bad, "\n\n".join(bad)
    assert early <= 2, f"{early} of {len(START_DELAYS)} signals came before rovlab started; the timing says nothing"


DRIVER_WORK = """
import os, signal, sys, time, weakref
import rovlab.sim.simulate as sim
from rovlab.cli import main
real = sim.simulate
def work(*a, **k):
{body}
    return real(*a, **k)
sim.simulate = work
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("body, code, line", [
    # the handler runs inside a weakref callback (as the import system's module locks have):
    # Python only reports the KeyboardInterrupt there, and the command went on to the end
    ("""    class O: pass
    o = O()
    def cb(ref):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10000): pass
    r = weakref.ref(o, cb)
    del o
    time.sleep(2)""", 130, "rovlab: interrupted; nothing half-written was left at"),
    # raised inside a class body's __set_name__ or a C extension's import, the KeyboardInterrupt
    # comes out as another error
    ("""    try:
        os.kill(os.getpid(), signal.SIGINT); time.sleep(2)
    except KeyboardInterrupt as e:
        raise RuntimeError("Error calling __set_name__ on 'cached_property' instance") from e""", 130,
     "rovlab: interrupted; nothing half-written was left at"),
    # swallowed by a library's bare except: raised again (the command would have gone on to the end)
    ("""    try:
        os.kill(os.getpid(), signal.SIGINT); time.sleep(2)
    except BaseException:
        pass
    time.sleep(2)""", 130, "rovlab: interrupted; nothing half-written was left at"),
    # swallowed again and again: raised again each time, until it ends the command
    ("""    for _ in range(3):
        try:
            os.kill(os.getpid(), signal.SIGINT) if _ == 0 else None; time.sleep(1)
        except BaseException:
            pass
    time.sleep(2)""", 130, "rovlab: interrupted; nothing half-written was left at"),
    # landed in numpy's import inside a C extension's module init (numba's _dispatcher):
    # numpy's import_array() reports it by PyErr_Print (sys.excepthook: a traceback) and raises an
    # ImportError (seen in CI, 1 start in 60)
    ("""    try:
        os.kill(os.getpid(), signal.SIGINT); time.sleep(2)
    except KeyboardInterrupt as e:
        sys.excepthook(type(e), e, e.__traceback__)
        raise ImportError("numpy.core.multiarray failed to import")""", 130,
     "rovlab: interrupted; nothing half-written was left at"),
], ids=["in-a-weakref-callback", "as-another-error", "swallowed", "swallowed-thrice", "printed-by-import-array"])
def test_an_interrupt_the_code_it_lands_in_mishandles_still_ends_the_command(tmp_path, body, code, line):
    out = tmp_path / "out"
    r = finish(spawn_script(DRIVER_WORK.format(body=body), ["simulate", "--duration", "1", "--formats", "csv",
                                                          "--figures", "none", "--out", out], cwd=tmp_path))
    assert r.code == code, r.err
    assert_one_line(r, line)
    assert "Traceback" not in r.err and not siblings(out)


def test_an_interrupt_while_starting_is_one_line(tmp_path):
    # while the command's modules load (after the interpreter's own first ~0.1 s, which no
    # program can guard: there Python's default KeyboardInterrupt still applies)
    p = spawn(["simulate", "--duration", "1", "--out", tmp_path / "out"], cwd=tmp_path)
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    r = finish(p)
    assert r.code in (130, 0), r.err  # 0: it had finished (a very fast machine)
    assert "Traceback" not in r.err and sum(ln.startswith("rovlab:") for ln in rovlab_lines(r.err)) <= 1


def test_sigkill_leaves_a_temporary_folder_that_the_next_run_removes(run, tmp_path):
    out = tmp_path / "out"
    p = spawn([*LONG_LINEARIZE, "--out", out], cwd=tmp_path)
    wait_for(building(tmp_path, "out"), p, what="the output folder's build")
    os.killpg(p.pid, signal.SIGKILL)
    finish(p)
    left = siblings(out)
    assert len(left) == 1 and left[0].endswith(".tmp") and not out.exists()
    r = run(["linearize", "--no-validate", "--out", str(out)])
    assert r.code == 0 and "removed" in r.err and "killed" in r.err, r.err
    assert not siblings(out) and read_manifest(out).kind == "linearize"


DRIVER = """
import os, signal, sys, time
import rovlab._io as io
from rovlab.cli import main
from rovlab.cli._common import err_console
{patch}
sys.exit(main(sys.argv[1:]))
"""


def test_an_interrupt_after_the_result_is_in_place_exits_0(tmp_path):
    patch = textwrap.dedent("""
        real = err_console.print
        def print_then_interrupt(*a, **k):
            real(*a, **k)
            if a and str(a[0]).startswith("wrote "):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.5)
        err_console.print = print_then_interrupt
        """)
    out = tmp_path / "out"
    r = finish(spawn_script(DRIVER.format(patch=patch), ["linearize", "--no-validate", "--out", out], cwd=tmp_path))
    assert r.code == 0, r.err
    assert_one_line(r, f"rovlab: interrupted after the result was complete: {out} is written in full")
    s = survey_output(out)
    assert s.kind == "linearize" and not s.foreign and "linear_model.json" in s.verified


def test_an_interrupt_while_the_result_is_moved_into_place_is_held_back(run, tmp_path):
    # SIGINT arrives between the renames (the old folder moved aside, the new one just in place):
    # it is delivered after them, the result is complete (exit 0) and nothing is left over
    patch = textwrap.dedent("""
        real = io._retire
        def retire(*a, **k):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)
            return real(*a, **k)
        io._retire = retire
        """)
    out = tmp_path / "out"
    args = ["linearize", "--no-validate", "--out", out]
    assert run(list(map(str, args))).code == 0  # the earlier result, which the next run replaces
    r = finish(spawn_script(DRIVER.format(patch=patch), args, cwd=tmp_path))
    assert r.code == 0 and "interrupted after the result was complete" in r.err, r.err
    assert not siblings(out) and not survey_output(out).foreign


def test_a_sweep_interrupted_from_the_terminal_keeps_its_finished_cases(run, scheduler, tmp_path):
    spec = write_spec(tmp_path, duration=60.0, gains=(100, 120, 140, 160, 180, 200, 220, 240))
    out = tmp_path / "sw"
    p = spawn(["sweep", spec, "--workers", "1", "--out", out], cwd=tmp_path)
    wait_for(lambda: (out / "cases").is_dir() and any((out / "cases").glob("c*.json")), p,
             timeout=90, what="the first finished case")
    os.killpg(p.pid, signal.SIGINT)
    time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)  # a second Ctrl-C 50 ms later: still rovlab's exit
    r = finish(p)
    assert r.code == 130, r.err
    assert_one_line(r, "rovlab: interrupted: ")
    assert "cases are saved in" in r.err and "run the same command again to resume" in r.err
    saved = sorted((out / "cases").glob("c*.json"))
    assert saved and all(json.loads(f.read_text())["status"] == "ok" for f in saved)
    assert {f"cases/{f.name}" for f in saved} <= set(read_manifest(out).files)
    assert not [f for f in (out / "cases").iterdir() if f.name.startswith(".")]  # no half-written case
    if len(saved) < 8:
        r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
        assert r.code == 0 and f"resuming: {len(saved)} of 8 cases" in r.err, r.err
