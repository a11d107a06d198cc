"""Run a `SweepSpec` on dask.distributed, one closed-loop simulation per case (or a
`FunctionSweep`, one call of a function per case).

The client (this process) hands batches of cases to the workers and writes each finished case to
``DIR/cases/<case_id>.json`` at once, atomically, as its batch comes back.  What is on disk is
therefore always a set of complete cases: a killed worker loses only the batch it was running
(the scheduler runs it again elsewhere), an interrupted client loses only the batches in flight,
and a rerun with the same spec skips every case already written.  At the end the case files are
gathered into ``summary.csv``, ``summary.json`` and ``summary.png``.

Batching.  dask costs about 1.75 ms per task here and a short case about 5 ms, so one case per
task would spend a quarter of the time on scheduling.  The first batches hold one case each; from
then on a batch holds ``ceil(batch_seconds / t_case)`` cases, ``t_case`` being the median time
per case the workers have reported from processes that had already run a case (a process's first
case also imports rovlab and loads the numba cache, which says nothing about the rest).  The
client keeps `BATCHES_PER_WORKER` batches per worker thread in flight, so no worker waits for the
round trip, and sizes the last batches down so that every worker has a share of the tail.

A `FunctionSweep` runs on the same machinery (batches, atomic case files, resume, lost workers):
its cases are calls ``function(**fixed, **case.params)`` of an importable function that returns
a JSON-ready dict, for a study whose unit of work is not one closed-loop simulation (e.g.
`rovlab.studies.sensitivity`: a design, a coupling analysis or a table of runs on one reading
of a reconstructed value).
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import io
import json
import logging
import math
import statistics
import threading
import time
import traceback
from collections import OrderedDict, defaultdict, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from rovlab.errors import InputError, RovlabError
from rovlab._io import (COMPACT_ENTRIES, _final_path, atomic_write, atomic_write_json, atomic_write_many,
                        atomic_write_text, json_text)
from rovlab.studies.sweep.folder import SweepFolder
from rovlab.studies.sweep.spec import SPEC_FORMAT, Case, SweepSpec, _plain, load_sweep_spec

__all__ = ["SweepSummary", "FunctionSweep", "run_sweep", "run_case", "run_function_case", "run_batch",
           "case_inputs", "summary_row", "DEFAULT_BATCH_SECONDS", "IN_PROCESS"]

_log = logging.getLogger("rovlab")

#: seconds of work per dask task: 50 ms keeps dask's ~1.75 ms per task under 4 % of the run
DEFAULT_BATCH_SECONDS = 0.05
#: batches in flight per worker thread: one running and one waiting, so no worker idles while a
#: result travels back and the next batch is sent
BATCHES_PER_WORKER = 2
#: cases beyond which the case files and summary.json are written on one line (the C encoder)
LARGE_SUMMARY = COMPACT_ENTRIES
#: `run_sweep`'s scheduler that runs the tasks in the calling process
IN_PROCESS = "in-process"
#: seconds the client waits for the workers to draw the summary figures before drawing them itself
#: (plus a millisecond per case)
FIGURE_SECONDS = 60.0
#: the most cases one task carries, however cheap a case is (bounds the work lost with a worker)
MAX_BATCH = 500
#: retries of a task that raises (a case's own exception is recorded, not raised, so this covers
#: failures of the batch itself); a worker that dies is handled by the scheduler, which reruns its
#: tasks until ``distributed.scheduler.allowed-failures`` deaths (default 3) and then reports
#: KilledWorker
TASK_RETRIES = 2
#: times a batch whose result was lost with its worker is submitted again before the sweep stops
MAX_RESUBMITS = 5
#: seconds to wait for an existing scheduler to answer and to show at least one worker
CONNECT_TIMEOUT = 30.0


# ------------------------------------------------------------------------------------ worker side
# Caches live in each worker process: workers are separate processes that build the vehicle from
# the spec's vehicle text once and then reuse it (vehicles are immutable).  Controllers hold their
# own memory, so they are cached per thread and `simulate` resets them before every run.
_VEHICLES: dict = {}
_THREAD = threading.local()
_CONTROLLER_CACHE_SIZE = 4
_cases_run = 0


def _nominal_vehicle(spec: SweepSpec):
    key = (spec.vehicle_sha256, "nominal")
    v = _VEHICLES.get(key)
    if v is None:
        from rovlab.model.vehicle import Vehicle
        from rovlab.vehicles.spec import parse_vehicle

        vs, sha = parse_vehicle(spec.vehicle_text, spec.vehicle_source)
        v = Vehicle.from_spec(vs, sha, spec.vehicle_source)
        if spec.vehicle_changes:
            v = v.with_fields(spec.vehicle_changes)
        _VEHICLES[key] = v
    return v


def _tethered_vehicle(spec: SweepSpec):
    key = (spec.vehicle_sha256, "tether-fit")
    v = _VEHICLES.get(key)
    if v is None:
        from rovlab.sim.tether import with_tether

        v = _VEHICLES[key] = with_tether(_nominal_vehicle(spec))
    return v


_FIELD_VEHICLES: OrderedDict = OrderedDict()


def _field_vehicle(spec: SweepSpec, fields: dict, tether_fit: bool):
    """The nominal vehicle with a case's vehicle-file fields (`Vehicle.with_fields`: validated
    as the file would be, so a drawn value the file's rules refuse fails its case with the
    field named) and, for a tether scenario, its own tether fit (the drawn field may move the
    tether).  A few are cached: a grid repeats its values."""
    key = (spec.vehicle_sha256, json.dumps(fields, sort_keys=True, default=str), tether_fit)
    v = _FIELD_VEHICLES.get(key)
    if v is None:
        v = _nominal_vehicle(spec).with_fields(fields)
        if tether_fit:
            from rovlab.sim.tether import with_tether

            v = with_tether(v)
        _FIELD_VEHICLES[key] = v
        while len(_FIELD_VEHICLES) > 16:
            _FIELD_VEHICLES.popitem(last=False)
    else:
        _FIELD_VEHICLES.move_to_end(key)
    return v


def _controller(spec: SweepSpec, dt: float, params: dict):
    """The controller of a case, designed on the nominal vehicle (as paper 001's Table 2: the
    design does not know the perturbation or the tether it is tested against)."""
    from rovlab.presets import design_controller

    cache = getattr(_THREAD, "controllers", None)
    if cache is None:
        cache = _THREAD.controllers = OrderedDict()
    key = (spec.vehicle_sha256, spec.controller, float(dt),
           json.dumps({**spec.controller_params, **params}, sort_keys=True, default=str))
    ctrl = cache.get(key)
    if ctrl is None:
        ctrl = design_controller(_nominal_vehicle(spec), spec.controller,
                                 params={**spec.controller_params, **params}, dt=dt).controller
        cache[key] = ctrl
        while len(cache) > _CONTROLLER_CACHE_SIZE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return ctrl


def case_inputs(spec: SweepSpec, params: dict):
    """Split a case's parameters into what each stage takes.

    Returns
    -------
    controller_params : dict
        The swept design parameters (`rovlab.presets.design_controller`; the spec's
        ``controller_params`` are added when the controller is built).
    scenario : Scenario
        The spec's base scenario with the case's ``scenario.*`` values; ``scenario.current_speed``
        replaces the current's speed and keeps its attack and sideslip.
    factors : dict
        ``added_mass`` and ``damping`` factors for `Vehicle.perturbed` (1.0 unless swept), and
        the vehicle-file fields the case sets (``vehicle.<dotted path>``: path -> value, for
        `Vehicle.with_fields`).

    Raises
    ------
    InputError
        A scenario value the `Scenario` refuses (the message names the field).
    """
    ctrl, factors = {}, {"added_mass": 1.0, "damping": 1.0}
    for name, v in params.items():
        ns, _, p = name.partition(".")
        if ns == "controller":
            ctrl[p] = v
        elif ns == "vehicle":
            factors[p] = v
    return ctrl, spec.case_scenario(params), factors


_HOLDING: OrderedDict = OrderedDict()


def _holding(plant, sc, loop: str):
    """The case's holding demand (`rovlab.sim.holding.holding_demand`, as ``rovlab simulate``
    computes it), cached per plant and scenario: a sweep of design parameters computes it once."""
    import numpy as np

    from rovlab.sim.holding import holding_demand

    if loop != "position" and np.any(sc.nu_ref):
        return None
    key = (id(plant), json.dumps(sc.to_dict(), sort_keys=True, default=str))
    # the entry keeps its plant alive: the id of a plant freed after its case would otherwise be
    # reused by the next case's (another perturbation, other drawn fields) and hit its demand
    plant_hd = _HOLDING.get(key)
    if plant_hd is None or plant_hd[0] is not plant:
        # a velocity loop holding nu = 0 stays where it starts
        start = np.zeros(6) if sc.x0 is None else np.asarray(sc.x0, float)[6:12]
        plant_hd = _HOLDING[key] = (plant, holding_demand(plant, sc, eta=None if loop == "position" else start))
        while len(_HOLDING) > 64:
            _HOLDING.popitem(last=False)
    return plant_hd[1]


def _finite(obj):
    """JSON has no NaN or infinity: a metric that is not finite is recorded as null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _case_run(spec: SweepSpec, case: Case):
    """(plant, controller, scenario, record steps) of a case: the design on the nominal vehicle,
    the simulation on the vehicle with the tether fit (scenario ``tether`` with the fit) and the
    case's added-mass and damping factors."""
    ctrl_params, sc, factors = case_inputs(spec, case.params)
    fields = spec.case_vehicle_changes(case.params, _nominal_vehicle(spec))
    fit = sc.tether and sc.tether_model == "fit"
    if fields:
        plant = _field_vehicle(spec, fields, fit)
    else:
        plant = _tethered_vehicle(spec) if fit else _nominal_vehicle(spec)
    if factors["added_mass"] != 1.0 or factors["damping"] != 1.0:
        plant = plant.perturbed(added_mass=factors["added_mass"], damping=factors["damping"])
    ctrl = _controller(spec, sc.controller_dt, ctrl_params)
    # checked with the spec (`check_cases`): a whole multiple of the case's step
    return plant, ctrl, sc, spec.case_record_steps(case.params, sc)


def run_case(spec: SweepSpec, case: Case) -> dict:
    """Simulate one case and return its record (the content of ``cases/<case_id>.json``).

    The controller is designed on the nominal vehicle; the simulation runs on the vehicle with
    the tether fit (if the scenario has ``tether = true`` and ``tether_model = "fit"``) and the
    case's added-mass and damping factors (`Vehicle.perturbed`), recording one sample every
    ``record_every`` seconds of the spec or the case (`SweepSpec.case_record_steps`; default
    every step).

    Returns
    -------
    dict
        ``case_id``, ``params``, ``status`` ("ok" or "failed"), ``metrics``
        (`rovlab.metrics.performance.performance_metrics`, non-finite values as None) or
        ``error`` (``type``, ``message`` and, for errors that are not a RovlabError, the
        ``traceback``), and ``seconds`` (wall time of the case).  A case that raises any
        Exception, including SimulationDiverged or an InputError from a value the design or the
        scenario refuses, is a failed case, never an exception here.
    """
    from rovlab.metrics.performance import performance_metrics
    from rovlab.sim.simulate import simulate

    from rovlab.presets import PRESETS

    t0 = time.perf_counter()
    rec = _case_header(spec, case)
    try:
        plant, ctrl, sc, k = _case_run(spec, case)
        result = simulate(plant, ctrl, sc, record_every=k)
        loop = PRESETS[spec.controller].loop
        rec["metrics"] = _plain(_finite(performance_metrics(result, plant, loop=loop,
                                                            holding=_holding(plant, sc, loop))))
        rec["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - a failed case is a result; the sweep goes on
        rec.pop("metrics", None)
        rec["status"], rec["error"] = "failed", _failure(exc)
    rec["seconds"] = time.perf_counter() - t0
    return rec


def _failure(exc: Exception) -> dict:
    """A failed case's ``error``: the exception's type and message, and where it happened when
    it is not a failure rovlab explains itself (for the bug report)."""
    err = {"type": type(exc).__name__, "message": str(exc)}
    if not isinstance(exc, RovlabError):
        err["traceback"] = traceback.format_exc(limit=8)
    return err


@dataclass(frozen=True)
class FunctionSweep:
    """A sweep whose cases are calls of a function instead of closed-loop simulations.

    Parameters
    ----------
    source : str
        What the sweep is, in words or as a dotted name (messages and ``spec.json``).
    function : callable
        A module-level function (the workers import it by name), called as
        ``function(**fixed, **case.params)``; it returns a JSON-ready dict (non-finite floats are
        recorded as null) and may raise: a case that raises is a failed case.
    case_list : tuple of Case
        The cases, with stable ids: a case id must always name the same computation, since a
        rerun skips every case whose file exists.
    fixed : dict
        JSON-ready keyword arguments every call gets (part of the sweep's identity).
    identity : dict
        Whatever else decides the results (a vehicle's hash, quick mode): a folder resumes only
        with the same identity.  The case list is not part of it, so a run of more cases resumes
        a run of fewer.
    """

    source: str
    function: Callable = field(repr=False)
    case_list: tuple = ()
    fixed: dict = field(default_factory=dict, repr=False)
    identity: dict = field(default_factory=dict)

    mode = "function"

    @property
    def function_name(self) -> str:
        """The function's importable name (recorded in ``spec.json`` and every case file)."""
        return f"{self.function.__module__}.{self.function.__qualname__}"

    @property
    def parameters(self) -> tuple[str, ...]:
        """The case parameters, in first-seen order."""
        names: list[str] = []
        for c in self.case_list:
            names += [k for k in c.params if k not in names]
        return tuple(names)

    def cases(self) -> list[Case]:
        """The cases, in the order given."""
        return list(self.case_list)

    def to_dict(self) -> dict:
        """What identifies the sweep (``spec.json``): the function, its fixed arguments and the
        identity; a resume needs them unchanged."""
        return {"format": SPEC_FORMAT, "kind": "function", "function": self.function_name,
                "fixed": _plain(self.fixed), "identity": _plain(self.identity)}


def run_function_case(spec: FunctionSweep, case: Case) -> dict:
    """Call a `FunctionSweep`'s function for one case and return its record.

    Returns
    -------
    dict
        ``case_id``, ``params``, ``status`` ("ok" or "failed"), ``result`` (what the function
        returned, non-finite values as None) or ``error`` (as `run_case`), ``seconds``.
    """
    t0 = time.perf_counter()
    rec = {"case_id": case.case_id, "params": _plain(case.params), "function": spec.function_name}
    try:
        rec["result"] = _plain(_finite(spec.function(**spec.fixed, **case.params)))
        rec["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - a failed case is a result; the sweep goes on
        rec.pop("result", None)
        rec["status"], rec["error"] = "failed", _failure(exc)
    rec["seconds"] = time.perf_counter() - t0
    return rec


def run_batch(spec: SweepSpec | FunctionSweep, cases: list[Case]) -> dict:
    """The dask task: run ``cases`` in order.

    Returns
    -------
    dict
        ``records`` (one `run_case` record per case) and ``warm`` (True if this process had run
        a case before, so the times say what a case costs rather than what starting costs).
    """
    global _cases_run
    warm = _cases_run > 0
    if isinstance(spec, FunctionSweep):
        records = [run_function_case(spec, c) for c in cases]
    else:
        records = run_cases(spec, cases)
    _cases_run += len(cases)
    return {"records": records, "warm": warm}


def run_cases(spec: SweepSpec, cases: list[Case]) -> list[dict]:
    """The records of ``cases`` (each as `run_case` makes it), the simulations of the cases whose
    controller runs compiled (`rovlab.control.kernels`) batched (`rovlab.sim.batch.simulate_batch`)
    per time grid and record interval: the batched run of a vehicle equals its single run bit for
    bit, so the records are those `run_case` writes, only faster.  The constrained MPC (its QP in
    Python) is batched in numpy (`rovlab.control.batched`) among the cases of one structure.
    """
    from rovlab.control.batched import batch_key
    from rovlab.control.kernels import kernel_of

    if len(cases) < 2:
        return [run_case(spec, c) for c in cases]
    prepared, records = {}, {}
    for c in cases:
        t0 = time.perf_counter()
        rec = _case_header(spec, c)
        try:
            plant, ctrl, sc, k = _case_run(spec, c)
        except Exception as exc:  # noqa: BLE001 - a failed case is a result
            rec["status"], rec["error"] = "failed", _failure(exc)
            rec["seconds"] = time.perf_counter() - t0
            records[c.case_id] = rec
            continue
        # a numpy-batched law (the MPC) pays off only among controllers of one structure
        # (`batch_key`): those are batched together, each other structure on its own
        compiled = kernel_of(ctrl) is not None
        numpy_law = None if compiled else batch_key(ctrl)
        batchable = ((compiled or numpy_law is not None)
                     and not (sc.tether and sc.tether_model == "solver")
                     and (ctrl.output_kind != "tau_c" or plant.allocator.method == "clip"))
        if not batchable:
            records[c.case_id] = run_case(spec, c)
            continue
        key = (sc.dt, sc.controller_dt, sc.duration, k, plant.n_thrusters, plant.thruster_model, numpy_law)
        prepared.setdefault(key, []).append((c, rec, plant, ctrl, sc, time.perf_counter() - t0))
    for key, group in prepared.items():
        if len(group) == 1 and key[-1] is not None:
            # a numpy-batched law alone: the single loop is the cheaper (no batch bookkeeping)
            records[group[0][0].case_id] = run_case(spec, group[0][0])
            continue
        _run_group(spec, group, key[3], records)
    return [records[c.case_id] for c in cases]


def _batchable(spec, cases: list[Case]) -> bool:
    """Whether the cases' controller runs compiled or numpy-batched (then a task's cases run as
    one batch): its design for the first case, tried here once."""
    from rovlab.control.batched import batched
    from rovlab.control.kernels import kernel_of

    if isinstance(spec, FunctionSweep) or not cases:
        return False
    try:
        ctrl_params, sc, _ = case_inputs(spec, cases[0].params)
        ctrl = _controller(spec, sc.controller_dt, ctrl_params)
        return kernel_of(ctrl) is not None or batched([ctrl]) is not None
    except Exception:  # noqa: BLE001 - the case itself will report what is wrong with it
        return False


def _case_header(spec: SweepSpec, case: Case) -> dict:
    return {"case_id": case.case_id, "params": _plain(case.params),
            "vehicle": {"name": spec.vehicle_name, "sha256": spec.vehicle_sha256, "file": spec.vehicle or "rrc_rov2"},
            "controller": spec.controller, "controller_params": _plain(spec.controller_params)}


def _run_group(spec: SweepSpec, group: list, k_rec: int, records: dict) -> None:
    """One batch of prepared cases (same time grid and record): simulate, then each case's
    metrics as `run_case` computes them; the batch's time shared out over its cases."""
    from rovlab.errors import SimulationDiverged
    from rovlab.metrics.performance import performance_metrics
    from rovlab.presets import PRESETS
    from rovlab.sim.batch import simulate_batch

    loop = PRESETS[spec.controller].loop
    t0 = time.perf_counter()
    try:
        br = simulate_batch([g[2] for g in group], [g[3] for g in group], [g[4] for g in group], record_every=k_rec)
    except Exception as exc:  # noqa: BLE001 - the batch as a whole could not run: each case alone
        _log.info("sweep: a batch of %d cases could not run together (%s: %s); running them one by one",
                  len(group), type(exc).__name__, exc)
        for c, *_ in group:
            records[c.case_id] = run_case(spec, c)
        return
    share = (time.perf_counter() - t0) / len(group)
    for b, (c, rec, plant, ctrl, sc, prep) in enumerate(group):
        t1 = time.perf_counter()
        try:
            if br.diverged[b]:
                ds = br.dataset.isel(vehicle=b)
                sig = str(ds["diverged_signal"].item())
                raise SimulationDiverged(float(ds["diverged_time"]), sig, float("nan"),
                                         f"not finite or beyond the physical bound of {sig} (rovlab.sim.simulate.BOUNDS)")
            result = br.result(b)
            rec["metrics"] = _plain(_finite(performance_metrics(result, plant, loop=loop,
                                                                holding=_holding(plant, sc, loop))))
            rec["status"] = "ok"
        except Exception as exc:  # noqa: BLE001
            rec.pop("metrics", None)
            rec["status"], rec["error"] = "failed", _failure(exc)
        rec["seconds"] = prep + share + time.perf_counter() - t1
        records[c.case_id] = rec


# ------------------------------------------------------------------------------------ client side
@dataclass(frozen=True)
class SweepSummary:
    """What a sweep produced.

    Parameters
    ----------
    n_cases : int
        Cases in the spec.
    n_ok, n_failed : int
        Cases whose record says "ok" / "failed" (all of them, this run's and earlier runs').
    n_skipped : int
        Cases already on disk when this run started (resumed, not rerun).
    rows : list of dict
        One `summary_row` per case, in case order (the rows of ``summary.csv``).
    out_dir : pathlib.Path
        The sweep folder.
    parameters : tuple of str
        The swept parameters.
    mode : str
        "grid", "one_at_a_time" or "monte_carlo".
    """

    n_cases: int
    n_ok: int
    n_failed: int
    n_skipped: int
    rows: list = field(repr=False)
    out_dir: Path
    parameters: tuple = ()
    mode: str = "grid"

    def to_dict(self) -> dict:
        """JSON-ready form (the content of ``summary.json``)."""
        return {"n_cases": self.n_cases, "n_ok": self.n_ok, "n_failed": self.n_failed,
                "n_skipped": self.n_skipped, "out_dir": str(self.out_dir),
                "parameters": list(self.parameters), "mode": self.mode, "rows": self.rows}


def _read_record(path: Path, case_id: str) -> dict | None:
    """A finished case's record, or None if the file is absent or not a complete record (then
    the case runs again; files are written atomically, so that means someone edited it)."""
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("case_id") != case_id or rec.get("status") not in ("ok", "failed"):
        return None
    # Python's json reads NaN and Infinity, which a file rovlab wrote never holds (an edited one
    # may): the summary gets them as null, as the engine records them
    return _finite(rec)


@contextlib.contextmanager
def _dask_client(scheduler: str | None, workers: int | None):
    """A Client on a LocalCluster we start (and close), or on the user's scheduler (left open)."""
    import dask.config
    from distributed import Client, LocalCluster

    if scheduler is None:
        try:
            # one numba thread per worker process: the workers are the parallelism (a batched
            # case group would otherwise start a thread per core in every worker).  No statistical
            # profiler: a worker samples its task thread's stack every 10 ms by default, taking the
            # GIL from the cases' Python (measured on the 10,000-case campaign: 92 s of worker time
            # with it, 79 s without); the nannies hand this config to their worker processes
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0",  # no fixed port: 8787 may be taken
                                       env={"NUMBA_NUM_THREADS": "1", "OMP_WAIT_POLICY": "PASSIVE"})
        except Exception as exc:  # noqa: BLE001 - whatever stops it, the user needs the reason
            raise RovlabError(f"could not start a local dask cluster: {type(exc).__name__}: {exc}") from None
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise RovlabError(f"cannot connect to the dask scheduler at {scheduler!r} ({exc}); check the "
                          "address (tcp://HOST:PORT) and that the scheduler is running") from None
    try:
        try:
            client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
        except (TimeoutError, asyncio.TimeoutError):
            raise RovlabError(f"the dask scheduler at {scheduler} has no workers (waited "
                              f"{CONNECT_TIMEOUT:.0f} s); start some with `dask worker {scheduler}`") from None
        yield client
    finally:
        client.close()


def _run_on_cluster(client, spec: SweepSpec, pending: list[Case], write: Callable[[list], None],
                    batch_seconds: float, out: Path) -> None:
    """Submit ``pending`` in batches and ``write`` every record as its batch completes."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    queue: deque[Case] = deque(pending)
    # cases of a batch that killed its workers, rerun one per task to find the one that does
    singles: deque[Case] = deque()
    warm_times: list[float] = []
    in_flight: dict = {}
    ac = as_completed()
    resubmits: defaultdict = defaultdict(int)
    slots = max(1, sum(client.nthreads().values()))

    batched = _batchable(spec, pending)

    def batch_size() -> int:
        tail = math.ceil(len(queue) / (BATCHES_PER_WORKER * slots))
        if batched:
            # the cases of a task run as one batch of the closed loop (`run_cases`), whose cost per
            # case falls with the batch: as large as keeps every worker busy to the end
            return max(1, min(tail, MAX_BATCH))
        if not warm_times:
            return 1
        t_case = statistics.median(warm_times[-200:])
        size = math.ceil(batch_seconds / max(t_case, 1e-6))
        return max(1, min(size, tail, MAX_BATCH))

    def _ids(batch: list[Case]) -> tuple:
        return tuple(c.case_id for c in batch)

    def submit(batch: list[Case]) -> None:
        fut = client.submit(run_batch, spec, batch, retries=TASK_RETRIES, pure=False)
        in_flight[fut] = batch
        ac.add(fut)

    def fill() -> None:
        while len(in_flight) < BATCHES_PER_WORKER * slots and (singles or queue):
            if singles:
                submit([singles.popleft()])
            else:
                k = min(batch_size(), len(queue))
                submit([queue.popleft() for _ in range(k)])

    try:
        fill()
        for fut in ac:
            batch = in_flight.pop(fut)
            try:
                res = fut.result()
            except KilledWorker as exc:
                if len(batch) > 1:
                    _log.info("sweep: a batch of %d cases (%s ...) killed every worker that ran it; "
                              "running its cases one per task", len(batch), batch[0].case_id)
                    singles.extend(batch)
                else:
                    write([{"case_id": batch[0].case_id, "params": _plain(batch[0].params),
                            "status": "failed", "seconds": None,
                            "error": {"type": "KilledWorker",
                                      "message": f"every worker that ran this case died ({exc}); the "
                                                 "case crashes its process (memory? a fault in compiled code?)"}}])
            except (Exception, asyncio.CancelledError) as exc:  # noqa: BLE001
                # a worker that dies after finishing a batch but before the client fetched the
                # result takes the result with it: the future comes back "lost" (and distributed
                # may raise an unrelated error from it); run the batch again as a new task
                if fut.status != "error" and client.status == "running" and resubmits[_ids(batch)] < MAX_RESUBMITS:
                    resubmits[_ids(batch)] += 1
                    _log.info("sweep: the result of a batch (%s ...) was lost with its worker (%s: %s); "
                              "running it again", batch[0].case_id, type(exc).__name__, exc)
                    fut.cancel()
                    submit(batch)
                    continue
                # not a case's failure (those come back as records): the cluster itself failed,
                # e.g. a worker without rovlab, or the scheduler went away
                raise RovlabError(
                    f"the dask cluster could not run a batch of cases ({type(exc).__name__}: {exc}); "
                    f"the cases finished so far are in {out / 'cases'}; fix the cluster (every "
                    "worker needs the same rovlab installed) and rerun the same sweep to resume") from None
            else:
                if res["warm"]:
                    warm_times.extend(r["seconds"] for r in res["records"])
                write(res["records"])
            fill()
    finally:
        if in_flight:
            # on an interrupt, don't leave our tasks running on someone else's cluster
            client.cancel(list(in_flight), force=True)


#: the leading metric columns of summary.csv, in this order; any other metric follows by name
_LEAD_METRICS = ("stable", "final_position_error", "final_heading_error", "max_abs_thrust",
                 "max_abs_thrust_rate", "two_norm_total")


def _flat_metrics(m: dict) -> dict:
    from rovlab.signals import ETA_NAMES, NU_NAMES

    dof_order = {n: i for i, n in enumerate(NU_NAMES + ETA_NAMES)}
    flat = {}
    for k, v in m.items():
        if isinstance(v, dict):
            if k == "two_norm":
                vals = [x for x in v.values() if x is not None]
                flat["two_norm_total"] = _finite(float(sum(vals))) if len(vals) == len(v) else None
            # the files hold sorted keys; the table reads better in the model's DOF order
            for sub in sorted(v, key=lambda d: (dof_order.get(d, len(dof_order)), d)):
                flat[f"{k}_{sub}"] = v[sub]
        elif isinstance(v, list):
            flat[k] = json.dumps(v)
        else:
            flat[k] = v
    lead = [c for c in _LEAD_METRICS if c in flat]
    groups = ("two_norm_", "inf_norm_", "std_pose_")
    grouped = [c for g in groups for c in flat if c.startswith(g) and c not in lead]
    rest = sorted(c for c in flat if c not in lead and c not in grouped)
    return {c: flat[c] for c in lead + grouped + rest}


def summary_row(spec: SweepSpec, case: Case, record: dict) -> dict:
    """One row of ``summary.csv``: the case, its parameters, its status and its scalar metrics.

    The metrics are flattened: ``two_norm_u`` ... ``two_norm_r``, ``inf_norm_u`` ...,
    ``std_pose_x`` ..., and ``two_norm_total``, the sum of the six per-DOF two-norms (paper 000
    Table 1 compares the per-DOF norms; their sum ranks the cases with one number).  A parameter
    a one-at-a-time case does not vary is None.  Failed cases carry ``error`` ("Type: message")
    and no metrics.
    """
    row = {"case_id": case.case_id}
    if spec.mode == "one_at_a_time":
        row["varied"] = case.varied
    for p in spec.parameters:
        row[p] = case.params.get(p)
    row["status"] = record["status"]
    row.update(_flat_metrics(record.get("metrics") or {}))
    row["seconds"] = record.get("seconds")
    err = record.get("error")
    row["error"] = f"{err.get('type')}: {err.get('message')}" if err else None
    return row


def _csv_text(rows: list[dict]) -> str:
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    # the error text is long: keep it last, after the numbers
    cols = [c for c in cols if c not in ("seconds", "error")] + ["seconds", "error"]

    def cell(v):
        if v is None:
            return ""
        if isinstance(v, (list, dict)):
            # sorted as in the case files: a resumed row (read back) and a fresh one (kept in
            # memory, in insertion order) give the same cell
            return json.dumps(v, sort_keys=True)
        return v

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([cell(r.get(c)) for c in cols])
    return buf.getvalue()


def _write_summary(spec: SweepSpec | FunctionSweep, out: Path, cases: list[Case], n_skipped: int,
                   rows: dict, records: dict, client=None, figures: bool = True) -> SweepSummary:
    """summary.csv, summary.json, summary.png (and a campaign's report) from the rows and, for a
    Monte Carlo campaign, the records the run kept as it wrote them (``case_id -> row / record``:
    the case files are not read back).

    The figures are drawn by the local cluster's workers (``client``, the cluster `run_sweep`
    started: the same installation as here) while this process writes the tables (a
    10,000-case campaign's four figures take 2.3 s); they send back their PNG bytes.  A figure
    the cluster has not drawn within `FIGURE_SECONDS` (no worker left), or could not draw, is
    drawn here.  Without a client (a scheduler given by address, whose workers may have another
    matplotlib, or no sweep run), here.
    """
    missing = [c.case_id for c in cases if c.case_id not in rows]
    if missing:
        raise RovlabError(f"{out / 'cases' / (missing[0] + '.json')}: missing after the sweep ran "
                          f"({len(missing)} cases); rerun the same sweep to redo them")
    rows = [rows[c.case_id] for c in cases]
    n_ok = sum(r["status"] == "ok" for r in rows)
    summary = SweepSummary(n_cases=len(cases), n_ok=n_ok, n_failed=len(cases) - n_ok, n_skipped=n_skipped,
                           rows=rows, out_dir=out, parameters=spec.parameters, mode=spec.mode)
    jobs, report = [], None
    if not isinstance(spec, FunctionSweep):  # a function's results have no common metric to plot
        # what `plot_sweep` reads of a row: a tenth of the rows' size to send
        keys = ("status", "two_norm_total", "stable", "varied", *spec.parameters)
        if figures:
            jobs.append((_sweep_figure, ([{k: r.get(k) for k in keys} for r in rows], spec.parameters, spec.mode,
                                         f"{spec.controller}: {Path(spec.source).name}")))
        if spec.mode == "monte_carlo":
            report, columns = _campaign_report(spec, [records[c.case_id] for c in cases])
            if figures:
                jobs.append((_campaign_figures, (report, columns, list(spec.distributions))))
    futures = [client.submit(f, *a, pure=False) for f, a in jobs] if client is not None else None
    t_sent = time.monotonic()
    atomic_write_text(out / "summary.csv", _csv_text(rows))
    # the rows are plain and finite (`summary_row` of finite records); a large sweep's summary on
    # one line (the indenting encoder is pure Python: 6 s for 10,000 rows)
    atomic_write_json(out / "summary.json", summary.to_dict(), indent=2 if len(rows) <= LARGE_SUMMARY else None,
                      plain=True)
    if report is not None:
        from rovlab.studies.montecarlo import campaign_dataset

        atomic_write_json(out / "campaign.json", _finite(report))
        ds = campaign_dataset(None, list(spec.distributions), columns=columns,
                              case_ids=[c.case_id for c in cases])
        atomic_write(out / "campaign.nc", lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))
    pngs: dict = {}
    for i, (f, a) in enumerate(jobs):
        if futures is not None:
            try:
                wait = FIGURE_SECONDS + 1e-3 * len(rows)  # a million points take longer to draw
                pngs.update(futures[i].result(timeout=max(0.0, wait - (time.monotonic() - t_sent))))
                continue
            except Exception as exc:  # noqa: BLE001 - drawn here instead; a fault of the figure itself shows there
                futures[i].cancel()
                _log.info("sweep: the cluster did not draw %s (%s: %s); drawing it here", f.__name__,
                          type(exc).__name__, exc)
        pngs.update(f(*a))
    atomic_write_many(out, pngs)
    return summary


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _sweep_figure(rows: list, parameters, mode: str, title: str) -> dict:
    """summary.png's bytes (`rovlab.plot.sweep.plot_sweep`), where it is called (a worker)."""
    from rovlab.plot.sweep import plot_sweep

    return {"summary.png": _png(plot_sweep(rows, parameters, mode=mode, title=title))}


def _campaign_report(spec: SweepSpec, records: list) -> tuple[dict, tuple]:
    """A Monte Carlo sweep's report (`rovlab.studies.montecarlo.campaign_report`: failure rate,
    quantiles, worst cases, sensitivities, with the distributions drawn) and its columns."""
    from rovlab.studies.montecarlo import campaign_columns, campaign_report

    drawn = list(spec.distributions)
    columns = campaign_columns(records, drawn)
    report = campaign_report(records, drawn, columns=columns)
    report["distributions"] = {k: d.to_dict() for k, d in spec.distributions.items()}
    report["controller"], report["vehicle"] = spec.controller, spec.vehicle_name
    return report, columns


def _campaign_figures(report: dict, columns: tuple, drawn: list) -> dict:
    """The campaign figures' bytes (`rovlab.studies.montecarlo.campaign_figures`)."""
    from rovlab.studies.montecarlo import campaign_figures

    return {f"{name}.png": _png(fig) for name, fig in campaign_figures(report, None, drawn, columns=columns).items()}


def run_sweep(spec: SweepSpec | FunctionSweep | str | Path, out_dir, *, scheduler: str | None = None,
              workers: int | None = None, batch_seconds: float = DEFAULT_BATCH_SECONDS,
              progress: Callable[[int, int], None] | None = None, overwrite: bool = False,
              folder: SweepFolder | None = None, figures: bool = True) -> SweepSummary:
    """Run every case of a sweep on dask and write its folder.

    Parameters
    ----------
    spec : SweepSpec, FunctionSweep or path
        A loaded spec, a `FunctionSweep`, or a spec file for `load_sweep_spec`.
    out_dir : path
        The sweep folder: new, empty, or an earlier run of the *same* spec (resumed).  It is
        judged and kept by `rovlab.studies.sweep.folder.SweepFolder`, as ``rovlab sweep`` does:
        its manifest lists every file the sweep wrote, files rovlab did not write stay untouched,
        and another run writing it at the same time is refused.
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://HOST:8786``).  Default: start a
        ``LocalCluster`` of ``workers`` single-threaded worker processes and close it at the end;
        a cluster given by address is left running (only this sweep's tasks are cancelled if it
        is interrupted).  ``"in-process"`` (`IN_PROCESS`): no dask, the same tasks run here one
        after the other (a batched controller's cases together): for a sweep of a few seconds,
        which starting and warming worker processes would cost more than it saves (``rovlab
        reproduce`` runs its gain sweeps so while its figures are saved on the other core).
    workers : int, optional
        Worker processes of the local cluster (default 2); not allowed with ``scheduler``.
    batch_seconds : float, default 0.05
        Work per dask task (see the module notes on batching); 0 runs one case per task.
    progress : callable, optional
        ``progress(done, total)``, called once before any case runs (``done`` = cases already on
        disk) and after each case is written (a task's cases are written together, then counted
        one by one).  An exception it raises stops the sweep (the cases
        written so far stay; a rerun resumes).
    overwrite : bool, default False
        Start the sweep again in a folder that holds another sweep, another command's result or
        files rovlab did not write: the files its manifest proves rovlab's are removed, every
        other entry is kept (renamed ``NAME.kept.EXT`` where the sweep writes that name).
    folder : SweepFolder, optional
        A folder the caller prepared (`SweepFolder.prepare`) and finishes or stops itself (the
        command line does, to report on it); ``out_dir`` must be its path.  Default: prepared
        here, finished when the summary is written, stopped if the sweep stops.
    figures : bool, default True
        Draw ``summary.png`` (and a campaign's figures); False writes the tables and reports only.

    Returns
    -------
    SweepSummary

    Raises
    ------
    InputError
        Bad arguments; or ``out_dir`` holds a different sweep (its ``spec.json`` differs),
        another command's result, files rovlab did not write or sweep files changed since it
        wrote them (each named; see ``overwrite``), or another rovlab run is writing it.
    RovlabError
        The cluster cannot be started or reached, or fails (not a case: a failing case is
        recorded with status "failed"); the folder cannot be written.

    Notes
    -----
    Written: ``spec.json`` (the spec as loaded) and the manifest ``.rovlab-output`` first,
    ``cases/<case_id>.json`` as each task's cases come back (together: `rovlab._io.atomic_write_many`;
    the manifest catches up every few seconds and when the sweep stops), then ``summary.csv``, ``summary.json`` and ``summary.png`` (not for
    a `FunctionSweep`, whose results have no common metric).  Cases whose file exists are not
    rerun, failed ones included (their failure is deterministic; delete the file to rerun one).
    The local cluster starts worker processes, so a script calling this needs the
    ``if __name__ == "__main__":`` guard of multiprocessing.
    """
    if not isinstance(spec, (SweepSpec, FunctionSweep)):
        spec = load_sweep_spec(spec)
    if scheduler == IN_PROCESS and workers is not None:
        raise InputError(f"workers is for the local cluster; scheduler = {IN_PROCESS!r} runs in this process")
    if scheduler is not None and workers is not None:
        raise InputError(f"workers is for the local cluster; the cluster at {scheduler} has its own workers")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers: must be a whole number >= 1, got {workers!r}")
    if scheduler is not None and not isinstance(scheduler, str):
        raise InputError(f"scheduler: an address such as tcp://HOST:8786, got {scheduler!r}")
    if not (isinstance(batch_seconds, (int, float)) and batch_seconds >= 0):
        raise InputError(f"batch_seconds: must be >= 0, got {batch_seconds!r}")

    own = folder is None
    if own:
        folder = SweepFolder(out_dir, spec, overwrite)
        try:
            folder.prepare()
        except BaseException:
            folder.stop()
            raise
    elif not folder.prepared or _final_path(out_dir) != folder.path:
        raise InputError(f"run_sweep: folder must be the prepared SweepFolder of {out_dir} "
                         "(SweepFolder(out_dir, spec).prepare())")
    out = folder.path
    try:
        summary = _run_in(folder, spec, out, scheduler, workers, batch_seconds, progress, figures)
    except BaseException:
        if own:
            folder.stop()
        raise
    if own:
        folder.finish()
    return summary


def _run_in(folder: SweepFolder, spec, out: Path, scheduler, workers, batch_seconds, progress,
            figures: bool = True) -> SweepSummary:
    """`run_sweep` in a prepared folder: the pending cases on the cluster, then the summary."""
    cases = spec.cases()
    total = len(cases)
    by_id = {c.case_id: c for c in cases}
    # what the summary needs is kept as each case is written (or read, for a resumed case): its
    # summary row, and for a campaign's report its record
    rows: dict = {}
    records: dict = {}
    keep = spec.mode == "monte_carlo"

    def take(case: Case, rec: dict) -> None:
        rows[case.case_id] = summary_row(spec, case, rec)
        if keep:
            records[case.case_id] = rec

    pending = []
    for c in cases:
        rec = _read_record(out / "cases" / f"{c.case_id}.json", c.case_id)
        if rec is None:
            pending.append(c)
        else:
            take(c, rec)
    n_skipped = total - len(pending)
    done = n_skipped
    _log.info("sweep %s: %d cases, %d already in %s", spec.source, total, n_skipped, out)
    if progress is not None:
        progress(done, total)
    indent = 2 if total <= LARGE_SUMMARY else None

    def write(recs: list[dict]) -> None:
        """A task's records: their case files written at once (`rovlab._io.atomic_write_many`:
        each atomic, one flush to the disk for all), then counted."""
        nonlocal done
        new = {}
        for rec in recs:
            if rec["case_id"] not in rows:  # a batch dask ran twice: the first answer stands
                new.setdefault(rec["case_id"], rec)
        if not new:
            return
        # the records are plain JSON by construction (`run_case`): no checking walk
        files = {f"cases/{i}.json": json_text(r, indent, plain=True) for i, r in new.items()}
        try:
            written, fault = atomic_write_many(out, files), None
        except OSError as exc:
            # a disk that fills keeps the cases that fitted: they are listed, then the fault goes up
            written, fault = getattr(exc, "written", {}), exc
        folder.add(written)
        for i, rec in new.items():
            if f"cases/{i}.json" in written:
                take(by_id[i], rec)
                done += 1
                if progress is not None:
                    progress(done, total)
        if fault is not None:
            raise fault

    if pending and scheduler != IN_PROCESS:
        with _dask_client(scheduler, workers) as client:
            try:
                _run_on_cluster(client, spec, pending, write, float(batch_seconds), out)
            except BaseException:
                # the manifest lists every finished case before the cluster closes: closing can
                # take seconds, and an interrupted command's clean-up is cut short after a limit
                with contextlib.suppress(Exception):
                    folder.update(force=True, state="stopped")
                raise
            # the local cluster's workers draw the figures while this process writes the tables
            return _write_summary(spec, out, cases, n_skipped, rows, records, client if scheduler is None else None,
                                  figures=figures)
    if pending:
        _run_here(spec, pending, write)
    return _write_summary(spec, out, cases, n_skipped, rows, records, figures=figures)


def _run_here(spec, pending: list[Case], write: Callable[[list], None]) -> None:
    """The ``scheduler="in-process"`` run: the tasks a cluster would get, here, one after the
    other (a batched law's cases as batches of up to `MAX_BATCH`, the others one by one), each
    record written as its task ends, so an interrupted run resumes the same way."""
    size = MAX_BATCH if _batchable(spec, pending) else 1
    for i in range(0, len(pending), size):
        write(run_batch(spec, pending[i:i + size])["records"])
