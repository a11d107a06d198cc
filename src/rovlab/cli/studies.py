"""``rovlab reproduce`` and ``rovlab sweep``: the paper studies and parameter sweeps."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from rovlab.errors import InputError
from rovlab.cli._common import (FIGURES_HELP, OVERWRITE_HELP, VEHICLE_HELP, _choice, _existing_file, _figure_formats,
                                _progress, _seed, _whole, app,
                                err_console, output_folder)

PAPERS = ("paper000", "paper001", "sensitivity", "all")


def _max_workers() -> int:
    """The most local worker processes a sweep may start: 4 per core (at least 8)."""
    import os

    return max(8, 4 * (os.cpu_count() or 1))


def _scheduler_address(address: Optional[str]) -> Optional[str]:
    """``--scheduler``: ``[tcp|tls|ucx|ws|wss|inproc]://HOST:PORT`` or ``HOST:PORT``."""
    import re

    if address is None:
        return None
    m = re.fullmatch(r"(?:(tcp|tls|ucx|ws|wss|inproc)://)?(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.\-]+)(?::(\d+))?/?",
                     address.strip())
    ok = m is not None and (m.group(1) == "inproc" or (m.group(3) is not None and 0 < int(m.group(3)) < 65536))
    if not ok:
        raise InputError(f"--scheduler: {address!r}; give the address of a running dask scheduler, "
                         "tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)")
    return address.strip()


@app.command()
def reproduce(
    vehicle: Optional[Path] = typer.Option(None, help=VEHICLE_HELP),
    quick: bool = typer.Option(False, "--quick", help="Short horizons and coarse grids (CI; <= 60 s)."),
    only: Optional[str] = typer.Option(None, help="paper000 | paper001 | sensitivity (which conclusions survive "
                                       "the reconstruction; minutes) | all (default: both papers)."),
    seed: int = typer.Option(0, help="Seed of the measurement noise in the simulation studies."),
    figures: str = typer.Option("png,pdf", help=FIGURES_HELP),
    out: Path = typer.Option(..., help="Report folder (written only when complete)."),
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
):
    """Rebuild the papers' figures and tables and put them beside the papers' own numbers."""
    _choice(only, "--only", PAPERS)
    _seed(seed)
    fig_fmts = _figure_formats(figures)
    if vehicle is not None and (vehicle.suffix or "/" in str(vehicle)):
        _existing_file(vehicle, "--vehicle")
    with output_folder(out, "reproduce", overwrite):
        _reproduce_cli(vehicle, quick, only, seed, out, fig_fmts)


def _reproduce_cli(vehicle, quick, only, seed, out, fig_fmts=("png", "pdf")):
    import time as _time

    from rovlab.studies.reproduce import reproduce as _reproduce

    t0 = _time.perf_counter()
    with _progress() as prog:
        task = prog.add_task("reproduce", total=1.0)

        def step(done, total, title):
            prog.update(task, completed=done / max(total, 1), description=title)
            if not err_console.is_terminal:  # logs (CI): one line per stage
                err_console.print(f"[{done}/{total}] {title} ({_time.perf_counter() - t0:.1f} s)")

        res = _reproduce(out, vehicle_path=vehicle, quick=quick, only=only, seed=seed, progress=step,
                         figures=fig_fmts)
    figs = f"figures/ ({','.join(fig_fmts)}), " if fig_fmts else ""
    err_console.print(f"wrote {out}: index.html, REPRODUCTION.md, results.json, timings.json, {figs}"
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
    overwrite: bool = typer.Option(False, "--overwrite", help="Start the sweep again instead of resuming it, "
                                   "also in a folder of another spec, another command's result or files rovlab "
                                   "did not write: rovlab's files there are removed, every other file is kept."),
    figures: str = typer.Option("png", help="Summary figures: png, or none (the tables and reports only)."),
):
    """Run a parameter sweep or Monte Carlo study on dask.distributed; resumes where it stopped."""
    from rovlab.cli.sweep import sweep_cli

    if scheduler is not None and workers is not None:
        raise InputError("--workers is for the local cluster; a --scheduler cluster has its own workers")
    _whole(workers, "--workers", 1, _max_workers())
    _scheduler_address(scheduler)
    _existing_file(spec, "SPEC")
    draw = bool(_figure_formats(figures, allowed=("png",)))
    summary = sweep_cli(spec, out, scheduler=scheduler, workers=workers, console=err_console, overwrite=overwrite,
                        figures=draw)
    if summary.n_failed:
        err_console.print(f"{summary.n_failed} of {summary.n_cases} cases failed; their errors are in "
                          f"{out}/cases/*.json and summary.csv")
