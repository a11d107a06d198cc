"""The folder of a sweep: checked and prepared before the sweep, its manifest kept while it runs.

A sweep writes its folder in place (each case file as it finishes), so that an interrupted sweep
resumes from its case files; it never deletes a file on a resume.  `SweepFolder` keeps the
folder's manifest (`rovlab._io`: kind ``sweep``, every file it wrote with size and SHA-256) up to
date while the sweep runs (every few seconds and when it stops), so the next run, or another
command, can tell the sweep's files from anybody else's.  It is the one implementation of these
rules: `rovlab.studies.sweep.engine.run_sweep` uses it, from Python and for ``rovlab sweep``.

- a new or empty folder, or an earlier run of the same spec: the sweep runs (resumes); entries
  rovlab did not write stay where they are, untouched, and are named in a note;
- a sweep file that changed since rovlab wrote it (an edited summary.csv), and that the sweep
  would write again: refused, naming it;
- a sweep of another spec, another command's result, or a folder of files rovlab did not write:
  refused, naming them, unless ``overwrite``, which starts the sweep again there: the files
  rovlab wrote are removed (only those its manifest proves), every other entry is kept, renamed
  ``NAME.kept.EXT`` where the sweep would write that name;
- another run writing the folder (the folder's lock, `rovlab._io.output_lock`): refused at once,
  naming that run's pid.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import time
from pathlib import Path

from rovlab.errors import InputError, RovlabError

__all__ = ["SweepFolder"]

_log = logging.getLogger("rovlab")

#: the files a sweep writes beside its case files
_SUMMARY = ("summary.csv", "summary.json", "summary.png",
            # a Monte Carlo campaign's report (`rovlab.studies.montecarlo`)
            "campaign.json", "campaign.nc", "campaign_metrics.png", "campaign_sensitivity.png",
            "campaign_failures.png")
#: seconds between manifest updates while a sweep runs (at least; more on a folder of many cases)
MANIFEST_INTERVAL = 2.0
#: the temporary name `rovlab._io.atomic_write` gives a file (``.stem-<12 hex>.tmp.suffix``)
_ATOMIC_TMP = re.compile(r"^\.(?P<stem>.+)-[0-9a-f]{12}\.tmp(?P<suffix>\.[^.]*)?$")


def _differences(a, b, prefix="") -> list[str]:
    """The dotted keys where two spec documents differ (``entries.grid.controller.Kp``)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else str(k))
        return out
    return [] if a == b else [prefix or "(whole spec)"]


def _spec_document(spec) -> dict:
    """What a sweep's spec.json holds: the spec file (a function sweep: its name) and the spec as
    loaded, through JSON so that a comparison with a spec.json read back sees the same types."""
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
    """The output folder of one sweep: checked and prepared before the sweep, its manifest kept
    while it runs (see the module notes).

    Parameters
    ----------
    out : path
        The sweep folder (``--out``).
    spec : SweepSpec or FunctionSweep
        The loaded spec.
    overwrite : bool
        Start again instead of resuming or refusing (``--overwrite``).
    note : callable, optional
        ``note(text)`` for what was kept or removed (default: a warning on the ``rovlab``
        logger).
    flag : str
        How a refusal names the override: ``"--overwrite"`` on the command line, the keyword
        argument from Python.

    Notes
    -----
    `prepare` takes the folder's lock (`rovlab._io.output_lock`) and holds it until `finish`,
    `stop` or `release`.
    """

    def __init__(self, out, spec, overwrite: bool = False, note=None, flag: str = "overwrite=True"):
        from rovlab._io import check_output_directory

        self.spec = spec
        self.overwrite = bool(overwrite)
        self.note = note or (lambda text: _log.warning("%s", text))
        self.flag = flag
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
        self._lock: contextlib.ExitStack | None = None
        self._last = 0.0
        self._cost = 0.0

    # ------------------------------------------------------------------------------ prepare
    def prepare(self) -> "SweepFolder":
        """Refuse, or make the folder ready for `run_sweep` (spec.json and the manifest written,
        so the engine resumes); holds the folder's lock until `release`."""
        from rovlab._io import (CHANGED, NOT_WRITTEN, _make_parents, atomic_write_json, describe,
                                hash_files, move_entries, remove_verified, survey_output)

        # the lock first (it creates the missing parents for its file, and removes them at the
        # end if they are empty), so nothing is judged or written while another run writes here
        self._take_lock()
        try:
            _make_parents(self.path, self.created)
        except OSError as exc:
            self.release()
            raise RovlabError(f"cannot create the sweep folder {self.path}: {exc.strerror or exc}") from None
        # cases/ entry by entry, also in a folder whose manifest does not list it yet (a sweep run
        # through the Python API, or by an older rovlab)
        s = survey_output(self.path, dirs=["cases"])
        self._remove_stale_temporaries(s)
        s = survey_output(self.path, dirs=["cases"])
        self.started_empty = s.empty
        spec_json = self.path / "spec.json"
        is_sweep = s.marker != "absent" and s.kind in (None, "sweep") and spec_json.is_file() \
            and not os.path.islink(spec_json)
        hint = (f"choose another folder, or pass {self.flag} to start the sweep there again (the files "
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
                        f"back), or pass {self.flag} to start the sweep again (they are then kept, renamed "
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
        from rovlab._io import output_lock

        stack = contextlib.ExitStack()
        stack.enter_context(output_lock(self.path, in_place=True))
        self._lock = stack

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
        """Give up the folder's lock (and the parents created for its file, if empty)."""
        if self._lock is not None:
            lock, self._lock = self._lock, None
            lock.close()

    # ------------------------------------------------------------------------------ running
    def add(self, records: dict) -> None:
        """Files the sweep just wrote, with their `rovlab._io.FileRecord` (from
        `rovlab._io.atomic_write_many`): listed in the next manifest without reading them back."""
        self.records.update({r: rec for r, rec in records.items() if r in self.writes})
        self.update()

    def update(self, force: bool = False, state: str = "running") -> None:
        """Write the manifest of the files the sweep wrote (at most every `MANIFEST_INTERVAL`
        seconds unless ``force``).

        Between forced updates the manifest lists what `add` was given (the engine's case
        files: the folder is not scanned again, a scan of 10,000 files every few seconds cost
        more than writing them); a forced one (prepare, finish, stop) scans the folder for every
        file of the sweep's that was written or rewritten since it was listed."""
        from rovlab._io import hash_files, write_manifest

        if not self.prepared:
            return
        now = time.monotonic()
        if not force and now - self._last < max(MANIFEST_INTERVAL, 20 * self._cost):
            return
        if not force:
            write_manifest(self.path, "sweep", self.records, ["cases"], state=state)
            self._cost = time.monotonic() - now
            self._last = time.monotonic()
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
