"""``rovlab bench ...``: speed against the libraries a user would otherwise use, in one process."""

from __future__ import annotations

import typer
from rich.table import Table

from rovlab.errors import InputError
from rovlab.cli._common import _emit, _whole, bench_app, out_console


@bench_app.command("sim")
def bench_sim(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    repeat: int = typer.Option(20, help="Timed repetitions of rovlab's run (median reported)."),
    peer_seconds: float = typer.Option(60.0, help="Simulated seconds for the peers (60: the same run as rovlab's)."),
):
    """60 s at 100 Hz of the RRC ROV II with PD, thruster lag and tether, against peers."""
    from rovlab.bench.sim import run

    _whole(repeat, "--repeat", 1, 1000)
    if not peer_seconds > 0 or peer_seconds > 60:
        raise InputError(f"--peer-seconds: {peer_seconds:g}; must be a number in (0, 60] s")
    _emit(run(repeat=repeat, peer_seconds=peer_seconds), as_json, _print_bench_sim)


def _print_bench_sim(r: dict) -> None:
    t = Table(title=r["case"])
    t.add_column("implementation")
    t.add_column("us per step", justify="right")
    t.add_column("ratio", justify="right")
    t.add_row("rovlab (compiled loop)", f"{r['us_per_step']:.2f}", "1")
    for k, val in r["peers"].items():
        t.add_row(k, f"{val:.1f}", f"{r['ratios'][k]:.0f}x")
    out_console.print(t)
    diffs = ", ".join(f"{k} {d:.2g}" for k, d in r["max_abs_state_diff"].items())
    out_console.print(f"first call (compile or cache load): {r['compile_s']:.2f} s; largest state difference "
                      f"from rovlab's trajectory over {r['peer_steps'] * 0.01:g} s: {diffs}")


@bench_app.command("batch")
def bench_batch(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    vehicles: int = typer.Option(1024, help="Vehicles in the batch."),
    seconds: float = typer.Option(10.0, help="Simulated seconds (at 100 Hz)."),
    repeat: int = typer.Option(3, help="Timed repetitions of the batch (median reported)."),
):
    """B vehicles' closed loops at once (PD, thruster lag, tether) against the single loop and numpy."""
    from rovlab.bench.batch import run

    _whole(vehicles, "--vehicles", 1, 1_000_000)
    _whole(repeat, "--repeat", 1, 1000)
    # a whole number of steps up to rounding (0.07 * 100 is 7.000000000000001)
    if not (0.01 <= seconds <= 3600) or abs(round(seconds * 100) - seconds * 100) > 1e-6:
        raise InputError(f"--seconds: {seconds:g}; must be a whole number of 10 ms steps from 0.01 to 3600 s")
    from rovlab.sim.batch import batch_size
    from rovlab._validate import check_memory
    from rovlab.sim.scenario import Scenario

    size = batch_size(vehicles, 16, 4, Scenario(duration=seconds), max(1, int(round(seconds * 10))))
    check_memory(size.result_bytes, f"a batch of {vehicles:,} vehicles", "lower --vehicles")
    _emit(run(vehicles=vehicles, seconds=seconds, repeat=repeat), as_json, _print_bench_batch)


def _print_bench_batch(r: dict) -> None:
    t = Table(title=r["case"])
    t.add_column("implementation")
    t.add_column("vehicle-steps per s", justify="right")
    t.add_column("batched is", justify="right")
    t.add_row(f"rovlab batched ({r['threads']} threads)", f"{r['batched_vehicle_steps_per_s']:.3g}", "")
    t.add_row("rovlab batched, PD behind its reference model", f"{r['batched_reference_model_vehicle_steps_per_s']:.3g}",
              "")
    for k, val in r["peers"].items():
        t.add_row(k, f"{val:.3g}", f"{r['ratios'][k]:.1f}x faster")
    out_console.print(t)
    out_console.print(f"first call (compile or cache load): {r['compile_s']:.2f} s; largest state difference from "
                      f"the numpy batch after {r['numpy_steps']} steps: {r['max_abs_state_diff']['numpy-vectorised']:.2g}")
    ve = r["vector_env"]
    if ve["measured"]:
        out_console.print(f"vector environment rovlab/StationKeeping-v0, {ve['num_envs']} vehicles: "
                          f"{ve['env_steps_per_second']:.3g} env-steps/s (control every {ve['control_dt']:g} s)")
    else:
        out_console.print(f"vector environment: not measured ({ve['why']})")
    mp = r["mpc"]
    out_console.print(f"constrained MPC, {mp['vehicles']} vehicles batched in numpy: {mp['batched_vehicle_steps_per_s']:.3g} "
                      f"vehicle-steps/s, one by one {mp['single_vehicle_steps_per_s']:.3g} ({mp['ratio']:.1f}x); "
                      f"largest state difference {mp['max_abs_state_diff']:.2g}")


@bench_app.command("analysis")
def bench_analysis(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    repeat: int = typer.Option(10, help="Timed repetitions (median reported)."),
):
    """The whole coupling analysis of the RRC ROV II at 1000 frequencies; frequency response vs python-control."""
    from rovlab.bench.analysis import run

    _whole(repeat, "--repeat", 1, 1000)
    _emit(run(repeat=repeat), as_json, _print_bench_analysis)


def _print_bench_analysis(r: dict) -> None:
    fr = r["frequency_response"]
    out_console.print(r["case"])
    out_console.print(f"whole analysis: {r['seconds']:.3f} s (goal <= 0.2 s)")
    out_console.print(f"frequency response: rovlab {1e3 * fr['rovlab_seconds']:.2f} ms, python-control "
                      f"{1e3 * fr['python_control_seconds']:.2f} ms ({fr['ratio']:.1f}x), max difference "
                      f"{fr['max_abs_difference']:.2g}")


@bench_app.command("mpc")
def bench_mpc(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    repeat: int = typer.Option(2000, help="Timed steps (median reported)."),
):
    """One constrained Laguerre-MPC step (constraints active) against QP peers (and do-mpc if installed)."""
    from rovlab.bench.mpc import run

    _whole(repeat, "--repeat", 10, 1_000_000)
    _emit(run(repeat=repeat), as_json, _print_bench_mpc)


def _print_bench_mpc(r: dict) -> None:
    out_console.print(r["case"], markup=False)
    out_console.print(f"rovlab constrained step: {r['us_per_step']:.1f} us (goal <= {r['goal_us']:g} us), "
                      f"status {r['status']}, constraints active: {r['active']}", markup=False)
    out_console.print(f"rovlab decentralized vehicle MPC step (2 blocks, thrust bounds): "
                      f"{r['us_per_step_decentralized']:.1f} us", markup=False)
    for k, val in r["peers"].items():
        if isinstance(val, str):
            continue
        ratio = r.get("ratios", {}).get(k)
        out_console.print(f"  {k}: " + ("not installed (pip install rovlab[bench])" if val is None else
                                        f"{val:.1f} us" + (f" ({ratio:.0f}x)" if ratio else "")), markup=False)


@bench_app.command("hinf")
def bench_hinf(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    repeat: int = typer.Option(5, help="Timed syntheses (median reported)."),
):
    """H-infinity synthesis on paper 001's generalised plant against python-control's hinfsyn."""
    from rovlab.bench.hinf import run

    _whole(repeat, "--repeat", 1, 1000)
    _emit(run(repeat=repeat), as_json, _print_bench_hinf)


def _print_bench_hinf(r: dict) -> None:
    out_console.print(r["case"], markup=False)
    out_console.print(f"rovlab: {r['seconds']:.3f} s (goal <= 0.1 s), gamma {r['gamma']:.5g}, order {r['order']}",
                      markup=False)
    for k, val in r["peers"].items():
        out_console.print(f"  {k}: {val:.3f} s ({val / r['seconds']:.1f}x)", markup=False)
