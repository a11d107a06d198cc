"""``rovlab reproduce`` and ``rovlab sweep``: the paper studies and parameter sweeps."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from rovlab.errors import InputError
from rovlab.cli._common import VEHICLE_HELP, _progress, app, err_console


@app.command()
def reproduce(
    vehicle: Optional[Path] = typer.Option(None, help=VEHICLE_HELP),
    quick: bool = typer.Option(False, "--quick", help="Short horizons and coarse grids (CI; <= 60 s)."),
    only: Optional[str] = typer.Option(None, help="paper000 | paper001 (default: both)."),
    seed: int = typer.Option(0, help="Seed of the measurement noise in the simulation studies."),
    out: Path = typer.Option(..., help="Report folder (written only when complete)."),
):
    """Rebuild the papers' figures and tables and put them beside the papers' own numbers."""
    import time as _time

    from rovlab.studies.reproduce import reproduce as _reproduce

    t0 = _time.perf_counter()
    with _progress() as prog:
        task = prog.add_task("reproduce", total=1.0)

        def step(done, total, title):
            prog.update(task, completed=done / max(total, 1), description=title)
            if not err_console.is_terminal:  # logs (CI): one line per stage
                err_console.print(f"[{done}/{total}] {title} ({_time.perf_counter() - t0:.1f} s)")

        res = _reproduce(out, vehicle_path=vehicle, quick=quick, only=only, seed=seed, progress=step)
    err_console.print(f"wrote {out}: index.html, REPRODUCTION.md, results.json, timings.json, figures/, "
                      f"tables/ in {_time.perf_counter() - t0:.1f} s")
    t2 = res.get("paper001", {}).get("table2")
    if t2:
        shown = t2.get("reported", "literal")
        for k, v in t2.get(shown, {}).get("std_pose", {}).items():
            err_console.print(f"  Table 2 ({shown} reading) {k}: " + ", ".join(f"{n} {x:.3g}" for n, x in v.items()))
    for v in res.get("verdicts", []):
        err_console.print(f"  {v['verdict']:>14}: {v['claim']}")
    if res.get("errors"):
        from rovlab.errors import RovlabError

        raise RovlabError("the report is written, but these stages failed: " + "; ".join(
            f"{k}: {v}" for k, v in res["errors"].items()))


@app.command()
def sweep(
    spec: Path = typer.Argument(..., help="Sweep spec (TOML; see docs/sweep.md)."),
    out: Path = typer.Option(..., help="Sweep folder: new, or an earlier run of the same spec to resume."),
    scheduler: Optional[str] = typer.Option(None, help="Address of a running dask scheduler (default: a local cluster)."),
    workers: Optional[int] = typer.Option(None, help="Worker processes of the local cluster (default 2)."),
):
    """Run a parameter sweep or Monte Carlo study on dask.distributed; resumes where it stopped."""
    from rovlab.cli.sweep import sweep_cli

    if scheduler is not None and workers is not None:
        raise InputError("--workers is for the local cluster; a --scheduler cluster has its own workers")
    if workers is not None and workers < 1:
        raise InputError("--workers must be >= 1")
    summary = sweep_cli(spec, out, scheduler=scheduler, workers=workers, console=err_console)
    if summary.n_failed:
        err_console.print(f"{summary.n_failed} of {summary.n_cases} cases failed; their errors are in "
                          f"{out}/cases/*.json and summary.csv")
