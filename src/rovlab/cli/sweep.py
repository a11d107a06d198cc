"""The body of ``rovlab sweep SPEC.toml --out DIR [--scheduler ADDRESS] [--workers N] [--overwrite]``.

`sweep_cli` does everything but the option parsing, so the typer command in ``rovlab.cli`` is one
call and the behaviour can be tested without a terminal.

The folder's rules (resume, refusals, ``--overwrite``, the manifest kept while the sweep runs,
the lock) are those of `rovlab.studies.sweep.folder.SweepFolder`, which `run_sweep` uses from
Python too: one implementation for the library and the command line.
"""

from __future__ import annotations

import math
from pathlib import Path

from rovlab.studies.sweep.engine import SweepSummary, run_sweep
from rovlab.studies.sweep.folder import SweepFolder
from rovlab.studies.sweep.spec import load_sweep_spec

__all__ = ["sweep_cli", "SweepFolder"]

#: failed cases listed in the closing table (the rest are in summary.csv)
_SHOW_FAILED = 10


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "" if v is None else str(v)


def sweep_cli(spec_path, out, scheduler: str | None = None, workers: int | None = None,
              console=None, overwrite: bool = False, figures: bool = True) -> SweepSummary:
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
    folder = SweepFolder(out, spec, overwrite, flag="--overwrite",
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

                summary = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=on_progress,
                                    folder=folder, figures=figures)
        else:
            step = max(1, math.ceil(total / 10))

            def on_progress(done, n):
                state["done"] = done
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

            summary = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=on_progress,
                                folder=folder, figures=figures)
    except BaseException as exc:
        from rovlab._io import fault_error

        folder.stop()
        n = folder.n_cases_on_disk()
        if isinstance(exc, KeyboardInterrupt) or RUN.interrupted:  # (an interrupt may surface as another error)
            RUN.interrupt_note = (f"{n} of {total} cases are saved in {folder.path}; run the same command again "
                                  "to resume" if n else f"no case had finished; nothing was left at {folder.path}"
                                  if not folder.path.exists() else f"no case had finished in {folder.path}")
            raise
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
    written = "summary.csv, summary.json" + (", summary.png" if figures else "") + ", cases/"
    camp = Path(out) / "campaign.json"
    if summary.mode == "monte_carlo" and camp.is_file():
        import json

        rep = json.loads(camp.read_text(encoding="utf-8"))
        reasons = ", ".join(f"{k} {v}" for k, v in rep.get("failure_reasons", {}).items()) or "none"
        t.add_row("failure rate", f"{100 * rep['failure_rate']:.1f} % ({reasons}; not stable by the metrics' "
                                  "criterion, or the run failed)")
        wf = rep.get("worst_failure")
        if wf:
            t.add_row("worst failure", f"{wf['case_id']} ({wf['reason']}): " + ", ".join(
                f"{p}={_fmt(v)}" for p, v in wf["params"].items() if v is not None))
        written += ", campaign.json (quantiles, worst cases, sensitivities), campaign.nc" + \
            (", campaign_*.png" if figures else "")
    t.add_row("written", f"{Path(out)}/{written}")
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
