"""Disk faults: a read-only folder, no permission, a full disk (before or during the run), a mount
point as --out, a rename the system refuses.  Each gives one message naming the path and the
cause, exit 2, nothing partial left and the earlier result intact; what can be known before the
work (read-only, no permission, full) is found before it.

The full-disk and read-only tests run on small tmpfs mounts: as root where mount is permitted,
skipped otherwise."""

from __future__ import annotations

import errno
import json
import os

import pytest

from _registry import OUT_COMMANDS, write_spec
from _processes import fill, placeholders, remount_read_only, siblings

from rovlab._io import atomic_directory, read_manifest, survey_output

IDS = [c.name for c in OUT_COMMANDS]


def earlier_result(out, kind):
    with atomic_directory(out, kind=kind) as tmp:
        (tmp / "earlier.txt").write_text("the earlier result")
    return read_manifest(out).files


def assert_intact(out, files):
    s = survey_output(out)
    assert not s.foreign and set(s.verified) == set(files) and (out / "earlier.txt").read_text() == "the earlier result"


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_a_read_only_out_is_found_before_the_work(run, no_work, tmpfs, request, tmp_path, spec, cmd):
    fs = tmpfs("1m")
    files = earlier_result(fs / "res", cmd.kind)
    remount_read_only(fs)
    no_work(cmd)
    v = placeholders(cmd, request, tmp_path, spec)
    for out in (fs / "res", fs / "new" / "deeper"):
        r = run([*cmd.argv, "--out", str(out)], **v)
        assert r.code == 2 and str(out) in r.err and "read-only" in r.err and "Traceback" not in r.err, r.err
    assert_intact(fs / "res", files)
    assert not (fs / "new").exists()


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_no_permission_is_found_before_the_work(run, no_work, request, tmp_path, spec, monkeypatch, cmd):
    base = tmp_path / "locked"
    base.mkdir()
    if os.geteuid() == 0:  # root writes anywhere: make the folder refuse as it would refuse a user
        real = os.mkdir

        def mkdir(path, *a, **k):
            if str(path).startswith(str(base)):
                raise PermissionError(errno.EACCES, "Permission denied", str(path))
            return real(path, *a, **k)

        monkeypatch.setattr(os, "mkdir", mkdir)
    else:
        base.chmod(0o500)
    no_work(cmd)
    try:
        r = run([*cmd.argv, "--out", str(base / "res")], **placeholders(cmd, request, tmp_path, spec))
    finally:
        base.chmod(0o700)
    assert r.code == 2 and str(base / "res") in r.err and "permission denied" in r.err, r.err
    assert list(base.iterdir()) == []


@pytest.mark.parametrize("cmd", OUT_COMMANDS, ids=IDS)
def test_a_full_disk_is_found_before_the_work(run, no_work, tmpfs, request, tmp_path, spec, cmd):
    fs = tmpfs("256k")
    files = earlier_result(fs / "res", cmd.kind)
    fill(fs, 0)
    no_work(cmd)
    r = run([*cmd.argv, "--out", str(fs / "res")], **placeholders(cmd, request, tmp_path, spec))
    assert r.code == 2 and str(fs / "res") in r.err and "no space left" in r.err, r.err
    assert_intact(fs / "res", files)


def test_a_disk_that_fills_during_the_run_keeps_the_earlier_result(run, tmpfs):
    fs = tmpfs("2m")
    out = fs / "res"
    args = ["simulate", "--duration", "1", "--formats", "nc,csv"]
    assert run([*args, "--out", str(out)]).code == 0
    before = survey_output(out)
    fill(fs, 150)  # room to start, not to finish a 30 s result
    r = run([*args, "--duration", "30", "--out", str(out)])
    assert r.code == 2 and str(out) in r.err and "no space left on the device" in r.err, r.err
    assert "Traceback" not in r.err and "as it was before the run" in r.err
    after = survey_output(out)
    assert not after.foreign and {k: v.sha256 for k, v in after.verified.items()} == \
        {k: v.sha256 for k, v in before.verified.items()}
    assert not siblings(out)
    # a new folder in new parents: none of them is left
    r = run([*args, "--duration", "30", "--out", str(fs / "new" / "deep")])
    assert r.code == 2 and "nothing was left at" in r.err
    assert sorted(p.name for p in fs.iterdir()) == ["filler", "res"]


def test_a_sweep_on_a_disk_that_fills_keeps_its_finished_cases(run, tmpfs, scheduler, tmp_path):
    fs = tmpfs("256k")
    spec = write_spec(tmp_path, duration=1.0, gains=tuple(range(100, 300, 10)))  # 20 cases
    out = fs / "sw"
    fill(fs, 48)
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 2 and str(out) in r.err and "no space left on the device" in r.err, r.err
    assert "cases finished so far are kept" in r.err and "Traceback" not in r.err
    kept = sorted((out / "cases").glob("*.json"))
    assert kept and all(json.loads(p.read_text())["status"] == "ok" for p in kept)
    (fs / "filler").unlink()
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(out)])
    assert r.code == 0 and f"resuming: {len(kept)} of 20 cases" in r.err, r.err
    assert read_manifest(out).state == "complete" and not survey_output(out).foreign


@pytest.mark.parametrize("cmd", [c for c in OUT_COMMANDS if c.kind != "sweep"], ids=lambda c: c.name)
def test_a_mount_point_as_out_is_refused_before_the_work(run, no_work, tmpfs, request, tmp_path, spec, cmd):
    fs = tmpfs("256k")
    (fs / "mine.txt").write_text("x")
    no_work(cmd)
    r = run([*cmd.argv, "--out", str(fs)], **placeholders(cmd, request, tmp_path, spec))
    assert r.code == 2 and str(fs) in r.err and "mount point" in r.err and str(fs / "run") in r.err, r.err
    assert [p.name for p in fs.iterdir()] == ["mine.txt"]


def test_a_sweep_writes_into_a_mount_point_in_place(run, tmpfs, scheduler, spec):
    fs = tmpfs("2m")
    r = run(["sweep", str(spec), "--scheduler", scheduler, "--out", str(fs)])
    assert r.code == 0, r.err
    assert read_manifest(fs).kind == "sweep" and len(list((fs / "cases").iterdir())) == 2


def test_a_rename_the_system_refuses_keeps_the_earlier_result(run, tmp_path, monkeypatch):
    import rovlab._io as io

    out = tmp_path / "res"
    files = earlier_result(out, "simulate")
    real = os.replace

    def busy(src, dst):
        if str(dst) == str(out) and str(src).endswith(".tmp"):
            raise OSError(errno.EBUSY, "Device or resource busy", str(dst))
        return real(src, dst)

    monkeypatch.setattr(io.os, "replace", busy)
    r = run(["simulate", "--duration", "1", "--formats", "csv", "--figures", "none", "--out", str(out)])
    assert r.code == 2 and str(out) in r.err and "busy" in r.err, r.err
    assert_intact(out, files)
    assert not siblings(out)
