"""Every option of every command is checked before the work: a bad one exits 2 with one message
that names it (and what it allows), no traceback, nothing written, and the work never starts."""

from __future__ import annotations

import pytest

from _registry import COMMANDS, OUT_COMMANDS, expand

CASES = [(c, args, culprit) for c in COMMANDS for args, culprit in c.bad]
WHOLE = [(c, args, culprit) for c in COMMANDS for args, culprit in c.bad_argv]


def _files(tmp_path):
    """The files some bad options point at."""
    from rovlab.vehicles.spec import shipped_vehicle_path

    (tmp_path / "bad_vehicle.toml").write_text(shipped_vehicle_path().read_text().replace("mass = 113.2", "mass = 0"))
    bad = tmp_path / "bad_spec.toml"
    bad.write_text('controller = "pid"\nscenario = "current"\n[scenario_overrides]\nduration = -2.0\n'
                   '[grid]\n"controller.Kp" = [1, 2]\n')
    return {"bad_spec": bad}


def _check(run, no_work, tmp_path, cmd, argv, culprit, spec):
    extra = _files(tmp_path)
    no_work(cmd)
    out = tmp_path / "out"
    if cmd.takes_out:
        argv = [*argv, "--out", str(out)]
    r = run(argv, spec=spec, scheduler="tcp://127.0.0.1:1", **extra)
    want = expand([culprit], tmp=tmp_path)[0]
    assert r.code == 2, r.err
    assert want in r.err, r.err
    assert "Traceback" not in r.err
    # one message (click's usage errors add their two lines of usage)
    lines = [ln for ln in r.err.splitlines() if ln.strip() and not ln.startswith(("Usage: ", "Try '"))]
    assert len(lines) <= 2, r.err
    assert not out.exists() and not list(tmp_path.glob(".out-*"))


@pytest.mark.parametrize("cmd, args, culprit", CASES, ids=[f"{c.name}:{' '.join(a)}" for c, a, _ in CASES])
def test_a_bad_option_is_named_before_any_work(run, no_work, tmp_path, spec, cmd, args, culprit):
    _check(run, no_work, tmp_path, cmd, [*(cmd.base or cmd.argv), *args], culprit, spec)


@pytest.mark.parametrize("cmd, args, culprit", WHOLE, ids=[f"{c.name}:{' '.join(a)}" for c, a, _ in WHOLE])
def test_a_bad_argument_is_named_before_any_work(run, no_work, tmp_path, spec, cmd, args, culprit):
    _check(run, no_work, tmp_path, cmd, list(args), culprit, spec)


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=lambda c: c.name)
def test_every_command_with_out_takes_overwrite(run, cmd):
    r = run([cmd.argv[0], "--help"])
    assert r.code == 0 and "--overwrite" in r.out and "--out" in r.out


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=lambda c: c.name)
@pytest.mark.parametrize("out, words", [(".", "current folder"), ("{tmp}/afile/sub", "is a file"),
                                        ("{tmp}/afile", "of that name exists")])
def test_an_unusable_out_is_named_before_any_work(run, no_work, tmp_path, monkeypatch, spec, cmd, out, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    no_work(cmd)
    r = run([*(cmd.base or cmd.argv), "--out", out], spec=spec)
    assert r.code == 2 and words in r.err and "Traceback" not in r.err, r.err
    assert (tmp_path / "afile").read_text() == "x"


def test_the_limits_say_what_they_allow(run, no_work, tmp_path):
    from _registry import by_name

    no_work(by_name("simulate"))
    r = run(["simulate", "--seed", str(2**63), "--out", str(tmp_path / "o")])
    assert r.code == 2 and "2^63 - 1" in r.err
    r = run(["simulate", "--formats", "nc,xls", "--out", str(tmp_path / "o")])
    assert r.code == 2 and "choose from nc, csv, mat" in r.err
    r = run(["linearize", "--at", "moon", "--out", str(tmp_path / "o")])
    assert r.code == 2 and "hover, velocity, current" in r.err
