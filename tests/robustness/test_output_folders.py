"""Output folders never lose a file: rovlab replaces a folder only when every entry in it is its
own unchanged output of the same command (its manifest says so); anything else is named and
refused before the work, or with --overwrite kept (moved into the new result).  Killed runs are
cleared up after, and a run that leaves nothing removes the folders it created."""

from __future__ import annotations

import json
import os

import pytest

from _registry import OUT_COMMANDS, by_name, write_spec
from _processes import dead_pid, placeholders, siblings

from rovlab._io import OUTPUT_MARKER, atomic_directory, read_manifest, survey_output

IDS = [c.name for c in OUT_COMMANDS]


def user_files(out):
    out.mkdir(parents=True, exist_ok=True)
    (out / "notes.txt").write_text("my notes")
    (out / "mine").mkdir(exist_ok=True)
    (out / "mine" / "data.bin").write_bytes(b"\x00\x01precious")


def assert_user_files(out):
    assert (out / "notes.txt").read_text() == "my notes"
    assert (out / "mine" / "data.bin").read_bytes() == b"\x00\x01precious"


def go(run, cmd, out, request, tmp_path, spec, *extra):
    return run([*cmd.argv, "--out", str(out), *extra], **placeholders(cmd, request, tmp_path, spec))


def other_kind_folder(out, kind):
    with atomic_directory(out, kind=kind) as tmp:
        (tmp / "result.txt").write_text(f"the result of {kind}")


# ------------------------------------------------------------------------- a user's files
@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_a_folder_with_a_users_file_is_refused_before_the_work(run, no_work, request, tmp_path, spec, cmd):
    out = tmp_path / "out"
    user_files(out)
    no_work(cmd)
    r = go(run, cmd, out, request, tmp_path, spec)
    assert r.code == 2, r.err
    assert "notes.txt" in r.err and "mine/" in r.err and "--overwrite" in r.err and "Traceback" not in r.err
    assert_user_files(out)
    assert sorted(p.name for p in out.iterdir()) == ["mine", "notes.txt"] and not siblings(out)


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_with_overwrite_a_users_file_is_kept_in_the_new_result(run, request, tmp_path, spec, cmd):
    out = tmp_path / "out"
    user_files(out)
    r = go(run, cmd, out, request, tmp_path, spec, "--overwrite")
    assert r.code == 0, r.err
    assert_user_files(out)
    for f in cmd.writes:
        assert (out / f).exists(), f
    m = read_manifest(out)
    assert m.kind == cmd.kind and "notes.txt" not in m.files and not any(f.startswith("mine") for f in m.files)
    assert not siblings(out)
    # the next run without --overwrite still sees a file rovlab did not write
    again = go(run, cmd, out, request, tmp_path, spec)
    if cmd.kind == "sweep":  # a sweep resumes in place and touches no other file
        assert again.code == 0 and "leaves them as they are" in again.err and "notes.txt" in again.err
    else:
        assert again.code == 2 and "notes.txt" in again.err
    assert_user_files(out)


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_a_rerun_replaces_its_own_result(run, request, tmp_path, spec, cmd):
    out = tmp_path / "out"
    assert go(run, cmd, out, request, tmp_path, spec).code == 0
    first = read_manifest(out)
    r = go(run, cmd, out, request, tmp_path, spec)
    assert r.code == 0, r.err
    s = survey_output(out)
    assert not s.foreign and s.kind == cmd.kind and set(s.verified) == set(read_manifest(out).files)
    assert set(first.files) <= set(s.verified) | {"summary.png"}
    assert not siblings(out)


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_another_commands_result_is_not_replaced_without_overwrite(run, no_work, request, tmp_path, spec, cmd):
    other = "analyze" if cmd.kind == "simulate" else "simulate"
    out = tmp_path / "out"
    other_kind_folder(out, other)
    before = (out / OUTPUT_MARKER).read_bytes()
    no_work(cmd)
    r = go(run, cmd, out, request, tmp_path, spec)
    assert r.code == 2 and f"`rovlab {other}`" in r.err and "result.txt" in r.err, r.err
    assert (out / "result.txt").exists() and (out / OUTPUT_MARKER).read_bytes() == before


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_with_overwrite_another_commands_result_is_replaced(run, request, tmp_path, spec, cmd):
    other = "analyze" if cmd.kind == "simulate" else "simulate"
    out = tmp_path / "out"
    other_kind_folder(out, other)
    (out / "notes.txt").write_text("my notes")
    r = go(run, cmd, out, request, tmp_path, spec, "--overwrite")
    assert r.code == 0, r.err
    assert not (out / "result.txt").exists()  # rovlab's own, proven by the manifest: replaced
    assert (out / "notes.txt").read_text() == "my notes"
    assert read_manifest(out).kind == cmd.kind


def test_simulate_over_a_finished_sweep_keeps_its_cases(run, scheduler, tmp_path, spec):
    out = tmp_path / "sweep"
    assert run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)]).code == 0
    cases = sorted(p.name for p in (out / "cases").iterdir())
    r = run(["simulate", "--duration", "1", "--out", str(out)])
    assert r.code == 2 and "`rovlab sweep`" in r.err and "cases/c0000.json" in r.err, r.err
    assert sorted(p.name for p in (out / "cases").iterdir()) == cases == ["c0000.json", "c0001.json"]
    assert not survey_output(out).foreign


def test_a_result_file_changed_by_the_user_is_named_and_kept(run, tmp_path):
    out = tmp_path / "out"
    args = ["simulate", "--duration", "1", "--formats", "csv", "--figures", "none", "--out", str(out)]
    assert run(args).code == 0
    with open(out / "result.csv", "a") as fh:
        fh.write("# my remark\n")
    edited = (out / "result.csv").read_text()
    r = run(args)
    assert r.code == 2 and "result.csv (changed since rovlab wrote it)" in r.err
    assert (out / "result.csv").read_text() == edited
    r = run([*args, "--overwrite"])
    assert r.code == 0 and "result.kept.csv (was result.csv)" in r.err
    assert (out / "result.kept.csv").read_text() == edited and (out / "result.csv").read_text() != edited


def test_a_file_saved_into_the_folder_during_the_run_is_never_lost(run, tmp_path, monkeypatch):
    import rovlab.sim.simulate as sim

    out = tmp_path / "out"
    args = ["simulate", "--duration", "1", "--formats", "csv", "--figures", "none", "--out", str(out)]
    assert run(args).code == 0
    real = sim.simulate

    def saving_a_file(*a, **k):
        (out / "saved-meanwhile.txt").write_text("typed while it ran")
        return real(*a, **k)

    monkeypatch.setattr(sim, "simulate", saving_a_file)
    old = read_manifest(out)
    r = run(args)
    assert r.code == 2 and "changed while rovlab ran" in r.err and "saved-meanwhile.txt" in r.err, r.err
    assert (out / "saved-meanwhile.txt").read_text() == "typed while it ran"
    assert read_manifest(out).files == old.files and not siblings(out)  # the old result, untouched
    r = run([*args, "--overwrite"])
    assert r.code == 0 and "saved-meanwhile.txt" in r.err
    assert (out / "saved-meanwhile.txt").read_text() == "typed while it ran"


def test_a_file_saved_in_the_last_instant_is_moved_into_the_new_result(tmp_path, monkeypatch):
    # after the last check, before the old folder is renamed away: the retirement of the old
    # folder finds it and moves it (nothing but proven rovlab files is ever deleted)
    import rovlab._io as io

    out = tmp_path / "out"
    with atomic_directory(out, kind="simulate") as tmp:
        (tmp / "a.txt").write_text("old")
    real = io._sibling

    def late(final, kind):
        if kind == "old":
            (final / "late.txt").write_text("just in time")
        return real(final, kind)

    monkeypatch.setattr(io, "_sibling", late)
    with atomic_directory(out, kind="simulate") as tmp:
        (tmp / "a.txt").write_text("new")
    assert (out / "late.txt").read_text() == "just in time" and (out / "a.txt").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# ----------------------------------------------------------------------------- killed runs
def _fake_sibling(out, kind, pid, marker=True, content="partial", token="0123abcd"):
    from rovlab._io import _host_id, write_manifest

    d = out.parent / f".{out.name}-{_host_id()}-{pid}-{token}.{kind}"
    d.mkdir()
    (d / "result.csv").write_text(content)
    if marker:
        if kind == "tmp":
            write_manifest(d, "simulate", {}, state="building")
            m = json.loads((d / OUTPUT_MARKER).read_text())
            m["pid"] = pid
            (d / OUTPUT_MARKER).write_text(json.dumps(m))
        else:
            from rovlab._io import hash_files

            write_manifest(d, "simulate", hash_files(d, ["result.csv"]))
    return d


def test_a_killed_runs_temporary_folder_is_removed_by_the_next_run(run, tmp_path):
    out = tmp_path / "out"
    gone = dead_pid()
    stale = _fake_sibling(out, "tmp", gone)
    unproven = _fake_sibling(out, "tmp", gone, marker=False, token="4567abcd")  # no marker of its process
    alive = _fake_sibling(out, "tmp", os.getpid(), token="89abcdef")
    r = run(["simulate", "--duration", "1", "--formats", "csv", "--figures", "none", "--out", str(out)])
    assert r.code == 0, r.err
    assert not stale.exists() and f"removed {stale}" in r.err and "killed" in r.err
    assert unproven.exists() and (unproven / "result.csv").read_text() == "partial"  # not provably rovlab's
    assert alive.exists()  # its process still runs


def test_a_run_killed_while_writing_its_first_marker_leaves_a_folder_the_next_run_removes(tmp_path):
    # SIGKILL between the temporary folder's mkdir and its marker's rename: the folder holds only
    # the marker's half-written temporary file, which proves it rovlab's as an empty folder would
    from pathlib import Path

    from rovlab._io import _host_id, _temp_sibling, recover_siblings

    out = tmp_path / "out"
    gone = dead_pid()
    half = out.parent / f".out-{_host_id()}-{gone}-0123abcd.tmp"
    half.mkdir()
    _temp_sibling(half / OUTPUT_MARKER).write_text('{"rovlab_output": 1, "ki')
    mixed = out.parent / f".out-{_host_id()}-{gone}-4567abcd.tmp"  # the same, plus a file of unknown origin
    mixed.mkdir()
    _temp_sibling(mixed / OUTPUT_MARKER).write_text("{")
    (mixed / "result.csv").write_text("partial")
    notes = recover_siblings(out)
    assert not half.exists() and any(f"removed {half}" in n for n in notes)
    assert (mixed / "result.csv").read_text() == "partial" and len(list(mixed.iterdir())) == 2


def test_a_folder_a_killed_run_had_moved_aside_is_put_back(run, tmp_path):
    out = tmp_path / "out"
    aside = _fake_sibling(out, "old", dead_pid(), content="the earlier result")
    r = run(["analyze", "--out", str(out)])  # any later run on --out (this one then refuses: not its kind)
    assert r.code == 2 and "restored" in r.err and "`rovlab simulate`" in r.err
    assert (out / "result.csv").read_text() == "the earlier result" and not aside.exists()


def test_a_previous_folder_left_half_retired_gives_back_the_users_files(run, tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, kind="simulate") as tmp:
        (tmp / "result.csv").write_text("the new result")
    aside = _fake_sibling(out, "old", dead_pid(), content="the old result")
    (aside / "notes.txt").write_text("my notes")
    r = run(["analyze", "--out", str(out)])
    assert r.code == 2 and "notes.txt" in r.err
    assert not aside.exists() and (out / "notes.txt").read_text() == "my notes"
    assert (out / "result.csv").read_text() == "the new result"


# ------------------------------------------------------------------- a run that leaves nothing
@pytest.mark.parametrize("stop, code", [(KeyboardInterrupt, 130), (RuntimeError, None)])
def test_folders_created_for_out_are_removed_when_the_run_leaves_nothing(run, tmp_path, monkeypatch, stop, code):
    import rovlab.plot as plot

    def fail(*a, **k):
        raise stop("stopped while writing")

    monkeypatch.setattr(plot, "save_figure", fail)  # inside the output folder's build
    out = tmp_path / "a" / "b" / "out"
    if code is None:
        with pytest.raises(RuntimeError):
            run(["simulate", "--duration", "1", "--formats", "csv", "--figures", "png", "--out", str(out)])
    else:
        r = run(["simulate", "--duration", "1", "--formats", "csv", "--figures", "png", "--out", str(out)])
        assert r.code == code and f"nothing half-written was left at {out}" in r.err
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------------- sweeps
def test_an_interrupted_sweep_resumes_from_its_case_files(run, scheduler, tmp_path, monkeypatch):
    from rovlab.cli import sweep as sweep_cli_module

    spec = write_spec(tmp_path, gains=(100, 150, 200))
    out = tmp_path / "sw"
    real = sweep_cli_module.SweepFolder.update
    calls = {"n": 0}

    def stop_after_the_first_case(self, force=False, state="running"):
        real(self, True, state)  # record every case at once (no throttling here)
        if not force and self.n_cases_on_disk() >= 1 and not calls["n"]:
            calls["n"] += 1
            raise KeyboardInterrupt

    monkeypatch.setattr(sweep_cli_module.SweepFolder, "update", stop_after_the_first_case)
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 130 and "cases are saved in" in r.err and "run the same command again to resume" in r.err
    saved = sorted(p.name for p in (out / "cases").iterdir())
    assert 1 <= len(saved) < 3 and set(f"cases/{n}" for n in saved) <= set(read_manifest(out).files)
    monkeypatch.setattr(sweep_cli_module.SweepFolder, "update", real)
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 0 and f"resuming: {len(saved)} of 3 cases" in r.err
    m = read_manifest(out)
    assert m.state == "complete" and {f"cases/c000{i}.json" for i in range(3)} <= set(m.files)


def test_a_sweep_of_another_spec_is_refused_and_overwrite_starts_again(run, scheduler, tmp_path):
    a = write_spec(tmp_path, "a.toml", gains=(100, 150))
    b = write_spec(tmp_path, "b.toml", gains=(120,))
    out = tmp_path / "sw"
    assert run(["sweep", str(a), "--scheduler", scheduler, "--out", str(out)]).code == 0
    (out / "notes.txt").write_text("my notes")
    r = run(["sweep", str(b), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 2 and "different spec" in r.err and "controller.Kp" in r.err and "--overwrite" in r.err
    assert sorted(p.name for p in (out / "cases").iterdir()) == ["c0000.json", "c0001.json"]
    r = run(["sweep", str(b), "--scheduler", scheduler, "--out", str(out), "--overwrite"])
    assert r.code == 0, r.err
    assert sorted(p.name for p in (out / "cases").iterdir()) == ["c0000.json"]
    assert (out / "notes.txt").read_text() == "my notes"
    assert json.loads((out / "spec.json").read_text())["spec_file"].endswith("b.toml")


def test_an_edited_sweep_summary_is_not_written_over(run, scheduler, tmp_path, spec):
    out = tmp_path / "sw"
    args = ["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)]
    assert run(args).code == 0
    (out / "summary.csv").write_text("my own table\n")
    r = run(args)
    assert r.code == 2 and "summary.csv (changed since rovlab wrote it)" in r.err
    assert (out / "summary.csv").read_text() == "my own table\n"
    r = run([*args, "--overwrite"])
    assert r.code == 0 and (out / "summary.kept.csv").read_text() == "my own table\n"
    assert (out / "summary.csv").read_text().startswith("case_id")


def test_a_sweep_into_a_folder_of_other_files_needs_overwrite_and_keeps_them(run, scheduler, tmp_path, spec):
    out = tmp_path / "sw"
    out.mkdir()
    (out / "summary.csv").write_text("a table of mine\n")  # at a name the sweep writes
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 2 and "summary.csv" in r.err
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out), "--overwrite"])
    assert r.code == 0 and (out / "summary.kept.csv").read_text() == "a table of mine\n"
    assert by_name("sweep").kind == read_manifest(out).kind


def test_a_sweep_run_from_python_keeps_its_folder_as_the_command_does(run, scheduler, tmp_path, spec):
    # run_sweep (the library) and `rovlab sweep` share one folder implementation: the same
    # refusal of what rovlab did not write, a manifest of every file with its hash, which the
    # command then accepts to resume, and a user's file left where it is
    from rovlab.errors import InputError
    from rovlab.studies.sweep import run_sweep

    out = tmp_path / "sw"
    user_files(out)
    with pytest.raises(InputError) as info:
        run_sweep(spec, out, scheduler=scheduler)
    msg = str(info.value)
    assert str(out) in msg and "notes.txt" in msg and "mine/" in msg and "overwrite=True" in msg, msg
    assert sorted(p.name for p in out.iterdir()) == ["mine", "notes.txt"]
    s = run_sweep(spec, out, scheduler=scheduler, overwrite=True)
    assert (s.n_cases, s.n_ok) == (2, 2)
    assert_user_files(out)
    m = read_manifest(out)
    assert m.kind == "sweep" and m.state == "complete"
    assert {"spec.json", "summary.csv", "summary.json", "summary.png", "cases/c0000.json", "cases/c0001.json"} \
        == set(m.files)
    survey = survey_output(out)
    assert set(survey.verified) == set(m.files) and set(survey.foreign) == {"notes.txt", "mine/"}
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 0 and "resuming: 2 of 2 cases" in r.err and "notes.txt" in r.err, r.err
    assert_user_files(out)
    assert not siblings(out) and not (out.parent / ".sw.lock").exists()


def test_a_sweep_stopped_in_python_is_resumed_by_the_command(run, scheduler, tmp_path):
    from rovlab.studies.sweep import run_sweep

    spec = write_spec(tmp_path, gains=(100, 150, 200))
    out = tmp_path / "sw"

    class Stop(Exception):
        pass

    def stop_after_one(done, total):
        if done >= 1:
            raise Stop

    with pytest.raises(Stop):
        run_sweep(spec, out, scheduler=scheduler, batch_seconds=0, progress=stop_after_one)
    m = read_manifest(out)
    saved = sorted(p.name for p in (out / "cases").iterdir())
    assert m.kind == "sweep" and m.state == "stopped" and {f"cases/{n}" for n in saved} <= set(m.files)
    assert not survey_output(out).foreign
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 0 and f"resuming: {len(saved)} of 3 cases" in r.err, r.err
    assert read_manifest(out).state == "complete" and not survey_output(out).foreign
