"""The body of ``rovlab sweep SPEC.toml --out DIR [--scheduler ADDRESS] [--workers N] [--overwrite]``.

`sweep_cli` does everything but the option parsing, so the typer command in ``rovlab.cli`` is one
call and the behaviour can be tested without a terminal.

A sweep writes its folder in place (each case file as it finishes), so that an interrupted sweep
resumes from its case files; it never deletes a file.  `SweepFolder` keeps the folder's manifest
(`rovlab._io`) up to date while it runs (every few seconds and when it stops), so the next run,
or another command, can tell the sweep's files from anybody else's:

- a new or empty folder, or an earlier run of the same spec: the sweep runs (resumes); entries
  rovlab did not write stay where they are, untouched, and are named in a note;
- a sweep file that changed since rovlab wrote it (an edited summary.csv), and that the sweep
  would write again: refused, naming it;
- a sweep of another spec, another command's result, or a folder of files rovlab did not write:
  refused, naming them, unless ``--overwrite``, which starts the sweep again there: the files
  rovlab wrote are removed (only those its manifest proves), every other entry is kept, renamed
  ``NAME.kept.EXT`` where the sweep would write that name.
"""

from __future__ import annotations

import json
import math
import os
import re
import time
from pathlib import Path

from rovlab.errors import InputError, RovlabError
from rovlab.studies.sweep.engine import SweepSummary, _differences, run_sweep
from rovlab.studies.sweep.spec import load_sweep_spec

__all__ = ["sweep_cli", "SweepFolder"]

#: the files a sweep writes beside its case files
_SUMMARY = ("summary.csv", "summary.json", "summary.png")
#: seconds between manifest updates while a sweep runs (at least; more on a folder of many cases)
MANIFEST_INTERVAL = 2.0
#: the temporary name `rovlab._io.atomic_write` gives a file (``.stem-<12 hex>.tmp.suffix``)
_ATOMIC_TMP = re.compile(r"^\.(?P<stem>.+)-[0-9a-f]{12}\.tmp(?P<suffix>\.[^.]*)?$")


def _spec_document(spec) -> dict:
    """What the engine writes to spec.json (`rovlab.studies.sweep.engine._prepare_folder`)."""
    where = spec.source if getattr(spec, "mode", None) == "function" else str(Path(spec.source).resolve())
    return {"spec_file": where, "spec": json.loads(json.dumps(spec.to_dict()))}


def _identities(folder: Path, rels=None) -> dict:
    """rel -> stat identity (`rovlab._io`) of the regular files ``rels`` (default: every file
    at the top and in cases/)."""
    from rovlab._io import _ident

    if rels is None:
        rels = []
        for sub in ("", "cases/"):
            try:
                rels += [sub + e.name for e in os.scandir(folder / sub)]
            except OSError:
                pass
    out = {}
    for rel in rels:
        try:
            st = os.lstat(folder / rel)
        except OSError:
            continue
        if os.path.isfile(folder / rel) and not os.path.islink(folder / rel):
            out[rel] = _ident(st)
    return out


class SweepFolder:
    """The output folder of one ``rovlab sweep`` run: checked and prepared before the sweep, its
    manifest kept while it runs (see the module notes).

    Parameters
    ----------
    out : path
        ``--out``.
    spec : SweepSpec
        The loaded spec.
    overwrite : bool
        ``--overwrite``: start again instead of resuming or refusing.
    note : callable, optional
        ``note(text)`` for what was kept or removed.
    """

    def __init__(self, out, spec, overwrite: bool = False, note=None):
        from rovlab._io import check_output_directory

        self.spec = spec
        self.overwrite = bool(overwrite)
        self.note = note or (lambda text: None)
        self.path = check_output_directory(out, kind="sweep", in_place=True)
        self.doc = _spec_document(spec)
        self.case_files = {f"cases/{c.case_id}.json" for c in spec.cases()}
        self.writes = {"spec.json", *_SUMMARY} | self.case_files
        self.records: dict = {}
        #: stat identity of every file in the folder when it was prepared: a file the sweep writes
        #: differs from it (so a user's file is never taken for the sweep's)
        self.initial: dict = {}
        self.prepared = False
        self.created: list[Path] = []
        self.existed = self.path.exists()
        self.started_empty = True
        self._lock = None
        self._last = 0.0
        self._cost = 0.0

    # ------------------------------------------------------------------------------ prepare
    def prepare(self) -> "SweepFolder":
        """Refuse, or make the folder ready for `run_sweep` (spec.json and the manifest written,
        so the engine resumes); holds a lock on the folder until `release`."""
        from rovlab._io import (CHANGED, NOT_WRITTEN, _make_parents, atomic_write_json, describe,
                                hash_files, move_entries, remove_verified, survey_output)

        try:
            _make_parents(self.path, self.created)
        except OSError as exc:
            raise RovlabError(f"cannot create the sweep folder {self.path}: {exc.strerror or exc}") from None
        self._take_lock()
        # cases/ entry by entry, also in a folder whose manifest does not list it yet (a sweep run
        # through the Python API, or by an older rovlab)
        s = survey_output(self.path, dirs=["cases"])
        self._remove_stale_temporaries(s)
        s = survey_output(self.path, dirs=["cases"])
        self.started_empty = s.empty
        spec_json = self.path / "spec.json"
        is_sweep = s.marker != "absent" and s.kind in (None, "sweep") and spec_json.is_file() \
            and not os.path.islink(spec_json)
        hint = ("choose another folder, or pass --overwrite to start the sweep there again (the files "
                "rovlab wrote there are removed, every other file is kept)")
        start_again = False
        if s.empty:
            pass
        elif is_sweep:
            try:
                old = json.loads(spec_json.read_text(encoding="utf-8")).get("spec")
            except (OSError, ValueError, AttributeError) as exc:
                old = exc
            same = old == self.doc["spec"]
            if isinstance(old, Exception) and not self.overwrite:
                raise InputError(f"the sweep folder {self.path}: cannot read its spec.json ({old}); {hint}")
            if not same and not self.overwrite:
                diff = _differences(old, self.doc["spec"]) if isinstance(old, dict) else ["(whole spec)"]
                shown = ", ".join(diff[:5]) + (f" and {len(diff) - 5} more" if len(diff) > 5 else "")
                raise InputError(
                    f"the output folder {self.path} holds a sweep of a different spec: {spec_json} differs from "
                    f"{self.spec.source} in {shown}; a sweep resumes only with the same spec, so {hint}")
            if same and not self.overwrite:
                changed = {r: w for r, w in s.foreign.items() if w == CHANGED and r in self.writes}
                if changed:
                    raise InputError(
                        f"the sweep folder {self.path} holds files of the sweep that changed since rovlab wrote "
                        f"them, which resuming would write over: {describe(changed)}; move them away (or "
                        f"back), or pass --overwrite to start the sweep again (they are then kept, renamed "
                        f"NAME.kept.EXT)")
                # the sweep's own names (case files of a run that was killed before its manifest
                # caught up) are the sweep's: the engine resumes from them
                adopt = [r for r, w in s.foreign.items() if w == NOT_WRITTEN and r in self.writes]
                self.records = {**s.verified, **hash_files(self.path, adopt)}
                left = {r: w for r, w in s.foreign.items() if r not in self.records}
                if left:
                    self.note(f"the sweep folder {self.path} holds entries rovlab did not write; the sweep leaves "
                              f"them as they are: {describe(left)}")
            else:
                start_again = True
        elif s.foreign or s.other_kind("sweep"):
            if not self.overwrite:
                what = []
                if s.other_kind("sweep"):
                    what.append(f"the result of `rovlab {s.kind}` ({len(s.verified)} files: "
                                f"{describe(sorted(s.verified))})")
                if s.foreign:
                    what.append("what rovlab did not write: " + describe(s.foreign))
                raise InputError(f"cannot start a sweep in the output folder {self.path}: it holds "
                                 + " and ".join(what) + f"; {hint}")
            start_again = True
        if start_again:
            remove_verified(self.path, s)
            # entries that are not provably rovlab's but sit where the sweep writes are kept
            # under another name, so the engine does not take them for finished cases
            clash = [r for r in s.foreign if r.rstrip("/") in self.writes or r.rstrip("/") == "cases"]
            moved, failed = move_entries(self.path, self.path, clash)
            if failed:
                raise RovlabError(f"cannot start the sweep in {self.path}: could not move {describe(failed)} out "
                                  "of the sweep's way")
            kept = {r: w for r, w in s.foreign.items() if r not in moved}
            kept.update({moved[r]: f"was {r}" for r in moved})
            if kept:
                self.note(f"starting the sweep again in {self.path}; kept what rovlab did not write: {describe(kept)}")
            self.records = {}
        try:
            if not (spec_json.is_file() and "spec.json" in self.records):
                atomic_write_json(spec_json, self.doc)
            (self.path / "cases").mkdir(exist_ok=True)
        except OSError as exc:
            self.release()
            raise RovlabError(f"cannot write the sweep folder {self.path}: {exc.strerror or exc}") from None
        self.records.update(hash_files(self.path, ["spec.json"]))
        self.initial = _identities(self.path)
        self.prepared = True
        self.update(force=True, state="running")
        return self

    def _take_lock(self) -> None:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no lock
            return
        fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            from rovlab._io import read_manifest

            m = read_manifest(self.path)
            who = f" (pid {m.pid})" if m is not None and m.pid else ""
            raise InputError(f"another rovlab run{who} is writing the sweep folder {self.path}; wait for it to "
                             "finish, or choose another folder") from None
        self._lock = fd

    def _remove_stale_temporaries(self, s) -> None:
        """Temporary files of atomic writes a killed run left at the sweep's own names (with the
        lock held, no other rovlab run writes here)."""
        from rovlab._io import OUTPUT_MARKER

        for rel in list(s.foreign):
            d, _, name = rel.rpartition("/")
            m = _ATOMIC_TMP.match(name)
            if not m:
                continue
            target = (d + "/" if d else "") + m["stem"] + (m["suffix"] or "")
            if target in self.writes or target == OUTPUT_MARKER:
                try:
                    (self.path / rel).unlink()
                except OSError:
                    pass

    def release(self) -> None:
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    # ------------------------------------------------------------------------------ running
    def update(self, force: bool = False, state: str = "running") -> None:
        """Add the files the sweep wrote since the last update to the manifest (at most every
        `MANIFEST_INTERVAL` seconds unless ``force``)."""
        from rovlab._io import hash_files, write_manifest

        if not self.prepared:
            return
        now = time.monotonic()
        if not force and now - self._last < max(MANIFEST_INTERVAL, 20 * self._cost):
            return
        try:
            names = [f"cases/{e.name}" for e in os.scandir(self.path / "cases")]
        except OSError:
            names = []
        # what the sweep wrote since it was prepared: its own names, new or rewritten
        current = _identities(self.path, [*names, *_SUMMARY])
        written = [r for r, ident in current.items()
                   if r in self.writes and self.initial.get(r) != ident and r not in self.records]
        rewritten = [r for r in self.records if r in current and current[r] != self.records[r].ident]
        self.records.update(hash_files(self.path, [*written, *rewritten], self.records))
        write_manifest(self.path, "sweep", self.records, ["cases"], state=state)
        self._cost = time.monotonic() - now
        self._last = time.monotonic()

    def n_cases_on_disk(self) -> int:
        return sum(1 for r in self.records if r in self.case_files)

    def finish(self) -> None:
        self.update(force=True, state="complete")
        self.release()

    def stop(self) -> None:
        """After an interrupt or a failure: the manifest catches up; a run that leaves no case
        removes what it wrote (and the folders it created)."""
        from rovlab._io import _remove_created, survey_output

        if not self.prepared:  # refused, or stopped while preparing: nothing of ours to record
            if self.path in self.created and self.path.is_dir() and not any(self.path.iterdir()):
                try:
                    self.path.rmdir()
                except OSError:
                    pass
            if not self.path.exists():
                _remove_created([c for c in self.created if c != self.path])
            self.release()
            return
        try:
            self.update(force=True, state="stopped")
        except OSError:
            pass
        if self.n_cases_on_disk() == 0 and self.started_empty:
            s = survey_output(self.path)
            from rovlab._io import OUTPUT_MARKER, remove_verified

            remove_verified(self.path, s)
            if not s.foreign:
                try:
                    (self.path / OUTPUT_MARKER).unlink()
                    (self.path / "cases").rmdir()
                except OSError:
                    pass
                if self.path in self.created:
                    try:
                        self.path.rmdir()
                    except OSError:
                        pass
                    _remove_created([c for c in self.created if c != self.path])
        self.release()

#: failed cases listed in the closing table (the rest are in summary.csv)
_SHOW_FAILED = 10


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "" if v is None else str(v)


def sweep_cli(spec_path, out, scheduler: str | None = None, workers: int | None = None,
              console=None, overwrite: bool = False) -> SweepSummary:
    """Load a sweep spec, run it with a progress display and print a summary table.

    Parameters
    ----------
    spec_path : path
        The sweep spec (TOML; ``docs/sweep.md``).
    out : path
        The sweep folder (new, empty, or an earlier run of the same spec to resume).
    scheduler : str, optional
        Address of a running dask scheduler; default a local cluster.
    workers : int, optional
        Worker processes of the local cluster (default 2).
    console : rich.console.Console, optional
        Where to report (default: standard error).  On a terminal a progress bar is shown;
        otherwise one line per ~10 % of the cases, so logs stay short.
    overwrite : bool
        Start the sweep again (see the module notes) instead of resuming or refusing.

    Returns
    -------
    SweepSummary

    Raises
    ------
    RovlabError
        As `load_sweep_spec` and `run_sweep`, or the folder is refused (`SweepFolder`); a disk
        fault (full, read-only) while cases are written names the folder and the cause, the
        cases finished so far kept.  ``rovlab.cli.main`` prints it without a traceback.
        KeyboardInterrupt propagates; ``rovlab.cli._common.RUN.interrupt_note`` then says how
        many cases are saved and how to resume (``rovlab.cli.main`` prints it).
    """
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn
    from rich.table import Table

    from rovlab.cli._common import RUN

    console = console or Console(stderr=True, soft_wrap=True)
    RUN.out = Path(out)
    spec = load_sweep_spec(spec_path)
    folder = SweepFolder(out, spec, overwrite,
                         note=lambda text: console.print(f"note: {text}", markup=False, highlight=False))
    try:
        folder.prepare()
    except BaseException:
        folder.stop()
        raise
    total = spec.n_cases()
    where = f"the scheduler at {scheduler}" if scheduler else f"a local cluster of {workers or 2} workers"
    console.print(f"sweep {spec.source}: {total} cases ({spec.mode.replace('_', '-')}, controller "
                  f"{spec.controller}) on {where} -> {out}", markup=False, highlight=False)
    state = {"done": 0, "next": 0, "started": False}

    try:
        if console.is_terminal:
            with Progress(TextColumn("[bold]sweep"), BarColumn(), MofNCompleteColumn(),
                          TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(), TimeRemainingColumn(),
                          console=console, transient=False) as bar:
                task = bar.add_task("sweep", total=total)

                def on_progress(done, n):
                    state["done"] = done
                    bar.update(task, completed=done)
                    folder.update()

                summary = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=on_progress)
        else:
            step = max(1, math.ceil(total / 10))

            def on_progress(done, n):
                state["done"] = done
                folder.update()
                if not state["started"]:  # the first call reports what is on disk already
                    state["started"] = True
                    if done:
                        console.print(f"resuming: {done} of {n} cases already in {out}", markup=False,
                                      highlight=False)
                elif done >= state["next"] or done == n:
                    console.print(f"sweep: {done}/{n} cases ({100 * done // max(n, 1)} %)", markup=False,
                                  highlight=False)
                else:
                    return
                state["next"] = (done // step + 1) * step

            summary = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=on_progress)
    except KeyboardInterrupt:
        folder.stop()
        n = folder.n_cases_on_disk()
        RUN.interrupt_note = (f"{n} of {total} cases are saved in {folder.path}; run the same command again to "
                              "resume" if n else f"no case had finished; nothing was left at {folder.path}"
                              if not folder.path.exists() else f"no case had finished in {folder.path}")
        raise
    except BaseException as exc:
        from rovlab._io import fault_error

        folder.stop()
        n = folder.n_cases_on_disk()
        err = fault_error(exc, folder.path, existed=True, what="the sweep folder",
                          kept=f"the {n} cases finished so far are kept there; fix that and run the same command "
                               "again to resume") if isinstance(exc, Exception) else None
        if err is not None:
            raise err from None
        raise
    folder.finish()
    RUN.complete = True

    t = Table(title="sweep summary", show_header=False)
    t.add_column("", style="bold")
    t.add_column("")
    t.add_row("cases", str(summary.n_cases))
    t.add_row("ok", str(summary.n_ok))
    t.add_row("failed", str(summary.n_failed))
    t.add_row("skipped (already on disk)", str(summary.n_skipped))
    ok = [r for r in summary.rows if r["status"] == "ok"]
    if ok:
        from rovlab.metrics.performance import rank_cases

        # rovlab.metrics.performance.RANKING_RULE: stable, asked something, moved, not saturated, holdable
        ranked = rank_cases(ok)
        if ranked:
            best = ranked[0]
            params = ", ".join(f"{p}={_fmt(best.get(p))}" for p in summary.parameters if best.get(p) is not None)
            t.add_row("lowest two_norm_total (ranked)", f"{best['two_norm_total']:.4g} ({best['case_id']}: {params})")
        else:
            t.add_row("lowest two_norm_total (ranked)", "none: no case meets the ranking rule (its rank_reason "
                                                        "is in summary.csv)")
        t.add_row("ranked", f"{len(ranked)} of {len(ok)} (stable, asked something, moved, at most 10 % saturated, "
                            "holdable: rovlab.metrics.performance.RANKING_RULE)")
        t.add_row("stable", f"{sum(bool(r.get('stable')) for r in ok)} of {len(ok)}")
    t.add_row("written", f"{Path(out)}/summary.csv, summary.json, summary.png, cases/")
    console.print(t)
    failed = [r for r in summary.rows if r["status"] != "ok"]
    if failed:
        f = Table(title=f"failed cases ({len(failed)}; all in summary.csv)")
        f.add_column("case")
        f.add_column("parameters")
        f.add_column("error", overflow="fold")
        for r in failed[:_SHOW_FAILED]:
            f.add_row(r["case_id"], ", ".join(f"{p}={_fmt(r.get(p))}" for p in summary.parameters
                                              if r.get(p) is not None), r.get("error") or "")
        console.print(f)
    return summary
