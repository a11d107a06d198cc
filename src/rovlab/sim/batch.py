"""Batched closed-loop simulation: B vehicles and their controllers stepped together, compiled.

`simulate_batch` runs what `rovlab.sim.simulate` runs for one vehicle (fixed-step RK4, the
command saturated at the thruster limits, the controller sampled every ``controller_dt`` with its
command held) for B vehicles at once, each with its own parameters (mass, added mass, damping,
thrusters, tether fit), its own controller parameters (gains derived from each vehicle) and its
own scenario (set point, current, boat drift, external wrench, noise seed, initial state).  What
the batch shares is the time grid (``dt``, ``controller_dt``, ``duration``), the thruster model and
number of thrusters (they set the state), and the controller law.

How.  The vehicles are packed structure-of-arrays into chunks of ``lanes`` vehicles
(`rovlab.model.batch_kernel`); every formula of the model is a loop over a chunk's lanes, which
the compiler turns into SIMD instructions, and the chunks run in parallel on the machine's cores
(numba ``prange``).  Each lane computes exactly what the single simulation computes for its
vehicle: a vehicle's trajectory in a batch equals its own `simulate` run (tested to 1e-12; the
arithmetic is the same, in the same order).

The controllers are either compiled (``kernel()``: `rovlab.control.kernels`: every preset but
the MPCs), stepped inside the compiled loop, or, all of them, the constrained velocity MPC
(``mpc-velocity``), whose QP DAQP solves in Python: that batch steps in Python one controller
sample at a time, the law's matrix products stacked over the vehicles and each vehicle's QP its
own (`rovlab.control.batched`, `rovlab.sim.batch_lockstep`), the model compiled as here; there a
vehicle whose file asks for the bounded least-squares allocation gets it, solved per vehicle as
`simulate` solves it.  Any other controller (the MPC behind a PD outer loop) is refused with
what can be batched; run it with `simulate`.

A vehicle that diverges (NaN, or a physical bound of `rovlab.sim.simulate.BOUNDS`) does not stop
the batch: its ``status`` names the time and the signal, and its record is NaN from there on.
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Callable

# Threads that wait passively between parallel regions.  With GNU OpenMP's default (spin first)
# and as many workers as cores, the spinning workers take the core the calling thread needs:
# measured here, a parallel call doing nothing cost 1.8-7 ms instead of 4 us, which is the whole
# budget of a vector environment's step (`BatchPlant.step`).  libgomp reads the variable when it
# is loaded (numba's first parallel call); a value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

import rovlab
from rovlab.control.kernels import controller_batch_step, kernel_of
from rovlab.errors import InputError
from rovlab.model.batch_kernel import RHS_ROWS, batch_params, batch_rk4, chunk
from rovlab.model.kernel import D_SIZE, tether_wrench_log
from rovlab.sim.scenario import Scenario
from rovlab.sim.simulate import (BOUNDS, _check_kernel, _record_every, _thrust_log, check_step, recorded_steps)
from rovlab.signals import ETA_NAMES, ETA_UNITS, NU_NAMES, NU_UNITS, TAU_NAMES, TAU_UNITS

__all__ = ["simulate_batch", "BatchResult", "batch_size", "clip_allocator", "LANES"]

#: vehicles per chunk: enough for the SIMD units (64 lanes of float64 are 8 AVX-512 registers
#: per row), few enough that a chunk's scratch stays in the L2 cache
LANES = 64
#: rows of the per-lane scenario table: nu_ref (6), eta_ref (6), the pose before t_step (6), t_step,
#: current in NED (3), boat drift (2), drift time, external wrench (6)
_SC_ROWS = 31
#: integration steps of one block of the loop (all vehicles), as `rovlab.sim.simulate.CHUNK_STEPS`
BLOCK_STEPS = 2**12


@njit(cache=True, inline="always")
def _scenario_rows(SC, ts, REF, D):
    """References and disturbances of every lane at time ``ts`` (`Scenario.references`,
    `Scenario.disturbances`, the same arithmetic)."""
    L = SC.shape[1]
    for b in range(L):
        on = ts >= SC[18, b]
        for i in range(6):
            REF[i, b] = SC[i, b]
            REF[6 + i, b] = SC[6 + i, b] if on else SC[12 + i, b]
        for i in range(3):
            D[i, b] = SC[19 + i, b]
        tau = SC[24, b]
        ramp = 1.0 if tau <= 0.0 else min(max(ts / tau, 0.0), 1.0)
        D[3, b] = ramp * SC[22, b]
        D[4, b] = ramp * SC[23, b]
        for i in range(6):
            D[5 + i, b] = SC[25 + i, b]


@njit(cache=True, inline="always")
def _commands(U, TPINV, TAU, c, CMD):
    """Thrust demands of chunk ``c``'s lanes: generalised forces through the pseudo-inverse where
    ``TAU[c, b]``, else the commands as they are."""
    n, L = CMD.shape
    for i in range(n):
        for b in range(L):
            if TAU[c, b]:
                acc = 0.0
                for k in range(6):
                    acc += TPINV[c, i, k, b] * U[k, b]
                CMD[i, b] = acc
            else:
                CMD[i, b] = U[i, b]


@njit(cache=True, inline="always")
def _step_lanes(x, CMD, D, p, h, K, xt, w, xn, k, bounds, status):
    """One RK4 step of every lane into ``x``; a lane's first non-finite or out-of-bounds state is
    recorded in ``status`` as step * 1000 + 1 + signal (`rovlab.sim.simulate` BOUNDS)."""
    nx, L = x.shape
    batch_rk4(x, CMD, D, p, h, K, xt, w, xn)
    for b in range(L):
        if status[b] == 0:
            for i in range(nx):
                v = xn[i, b]
                if not np.isfinite(v) or (i < 12 and abs(v) > bounds[i]):
                    status[b] = k * 1000 + i + 1
                    break
    for i in range(nx):
        for b in range(L):
            x[i, b] = xn[i, b]


@njit(cache=True, parallel=True)
def _run_block(X, P, SC, CODES, MEM, CPAR, TPINV, TAU, NOISE, s0, m, nsub, h, cdt, bounds,
               rec_steps, j0, rec_samples, q0, XR, CMDR, UCR, REFR, DISR, NSAT, FIRST_SAT, STATUS):
    """Samples s0 .. s0 + m - 1 of every chunk (in parallel over chunks).

    X (C, nx, L) is the state at the block's start, updated in place; the record arrays take the
    recorded steps ``rec_steps[j0:]`` and samples ``rec_samples[q0:]`` that fall in the block."""
    C, nx, L = X.shape
    n = P.T.shape[2]
    nuc = UCR.shape[2]
    has_noise = NOISE.shape[1] > 1
    nrec, nrs = rec_steps.shape[0], rec_samples.shape[0]
    for c in prange(C):
        p = chunk(P, c)
        x = X[c]
        K = np.empty((4, nx, L))
        xt = np.empty((nx, L))
        xn = np.empty((nx, L))
        w = np.empty((RHS_ROWS + 3 * n, L))
        Y = np.empty((12, L))
        REF = np.empty((12, L))
        D = np.empty((D_SIZE, L))
        UC = np.empty((nuc, L))
        CMD = np.empty((n, L))
        col = np.empty(24 + nuc)
        mem, cpar, sc = MEM[c], CPAR[c], SC[c]
        j, q = j0, q0
        for s in range(m):
            sg = s0 + s
            _scenario_rows(sc, sg * cdt, REF, D)
            for i in range(12):
                for b in range(L):
                    Y[i, b] = x[i, b] + (NOISE[c, s, i, b] if has_noise else 0.0)
            controller_batch_step(CODES[c], (s0 + s) * nsub * h, Y, REF, mem, cpar, UC, col)
            _commands(UC, TPINV, TAU, c, CMD)
            for b in range(L):
                sat = False
                for i in range(n):
                    if CMD[i, b] > p.f_max[i, b] or CMD[i, b] < p.f_min[i, b]:
                        sat = True
                if sat:
                    NSAT[c, b] += 1
                    if FIRST_SAT[c, b] < 0:
                        FIRST_SAT[c, b] = sg
            if q < nrs and rec_samples[q] == sg:
                for b in range(L):
                    for i in range(n):
                        CMDR[c, q, i, b] = CMD[i, b]
                    for i in range(nuc):
                        UCR[c, q, i, b] = UC[i, b]
                    for i in range(12):
                        REFR[c, q, i, b] = REF[i, b]
                    for i in range(D_SIZE):
                        DISR[c, q, i, b] = D[i, b]
                q += 1
            for sub in range(nsub):
                k = sg * nsub + sub + 1
                _step_lanes(x, CMD, D, p, h, K, xt, w, xn, k, bounds, STATUS[c])
                if j < nrec and rec_steps[j] == k:
                    for i in range(nx):
                        for b in range(L):
                            XR[c, j, i, b] = x[i, b]
                    j += 1


@dataclass(frozen=True)
class BatchSize:
    """What a batch holds in memory (`batch_size`)."""

    vehicles: int
    rows: int
    signals: int
    result_bytes: int


def batch_size(n_vehicles: int, n_states: int, n_thrusters: int, scenario: Scenario,
               record_every: int = 1) -> BatchSize:
    """The memory of a batch's record: vehicles x recorded steps x signals x 8 bytes, twice (the
    chunked record and the labelled Dataset built from it)."""
    k = _record_every(record_every)
    steps = scenario.n_steps
    rows = steps // k + 1 + (steps % k != 0)
    signals = 1 + n_states + 2 * n_thrusters + 6 + 12 + 6 + 6 + D_SIZE
    return BatchSize(n_vehicles, rows, signals, 2 * 8 * n_vehicles * rows * signals)


def _listed(x):
    """``x`` as a list when it gives one entry per vehicle (a list, tuple, numpy array,
    generator or any other iterable that is not a string or a mapping), else None (one object
    for every vehicle).  A generator is consumed once, here."""
    if isinstance(x, (list, tuple)):
        return list(x)
    if isinstance(x, np.ndarray):
        return list(x.ravel()) if x.ndim <= 1 else None
    if isinstance(x, (str, bytes, Mapping)) or not isinstance(x, Iterable):
        return None
    return list(x)


def _as_list(x, B, what):
    if isinstance(x, list):
        if len(x) != B:
            raise InputError(f"simulate_batch: {len(x)} {what} for {B} vehicles (give one, or one per vehicle)")
        return x
    return [x] * B


def _lanes_for(B: int, lanes: int | None) -> int:
    from numba import get_num_threads

    if lanes is not None:
        if isinstance(lanes, bool) or not isinstance(lanes, (int, np.integer)) or lanes < 1:
            raise InputError(f"simulate_batch: lanes = {lanes!r}: needs a whole number >= 1")
        # no wider than the batch (rounded up to a SIMD register): a chunk of 10^6 lanes for three
        # vehicles would allocate 12 GiB of padding
        return int(min(lanes, max(8, -(-B // 8) * 8)))
    # chunks of at most LANES lanes, as many as a multiple of the threads (192 vehicles on 2
    # threads: 4 chunks of 48, not 3 of 64 of which one thread would run two: measured 3.1 s
    # against 4.4 s), lanes a multiple of 8 (one AVX-512 register of float64)
    threads = max(1, get_num_threads())
    chunks = _ceil(_ceil(B, LANES), threads) * threads
    return int(min(LANES, max(8, _ceil(_ceil(B, chunks), 8) * 8)))


def _ceil(a: int, b: int) -> int:
    return -(-a // b)


def _check_batch(vehicles, controllers, scenarios):
    sc0 = scenarios[0]
    for k, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise InputError(f"simulate_batch: scenario {k} is a {type(sc).__name__}, not a Scenario")
        # one grid: the same steps and samples, and the same step lengths up to rounding (a
        # duration of 0.1 + 0.2 s is the grid of 0.3 s; the batch integrates scenario 0's steps)
        for f in ("dt", "controller_dt", "duration"):
            same = math.isclose(getattr(sc, f), getattr(sc0, f), rel_tol=1e-12, abs_tol=0.0) \
                and (sc.n_samples, sc.substeps) == (sc0.n_samples, sc0.substeps)
            if not same:
                raise InputError(f"simulate_batch: scenario {k} has {f} = {getattr(sc, f)!r}, scenario 0 "
                                 f"{getattr(sc0, f)!r}: a batch shares its time grid (dt, controller_dt, duration)")
        if sc.tether and sc.tether_model == "solver":
            raise InputError(f"simulate_batch: scenario {k} uses tether_model='solver' (the catenary solver runs "
                             "in Python); a batch takes the compiled fit: tether_model='fit'")
        if sc.tether and vehicles[k].params.tether_on == 0:
            raise InputError(f"simulate_batch: scenario {k} has the tether on but vehicle {k} "
                             f"({vehicles[k].name}) has no tether fit: use rovlab.sim.tether.with_tether(vehicle)")
    from rovlab.control.batched import batched

    missing = [k for k, c in enumerate(controllers) if kernel_of(c) is None]
    if not missing:
        return None, controllers
    # one controller object given for several lanes: each lane its own copy (the compiled laws
    # copy their memory per lane; an MPC's QP workspace keeps a warm start, which lanes must not share)
    seen, own = set(), []
    for c in controllers:
        own.append(copy.deepcopy(c) if id(c) in seen else c)
        seen.add(id(c))
    controllers = own
    law = batched(controllers)
    if law is None or len(missing) < len(controllers):
        k = missing[0]
        raise InputError(
            f"simulate_batch: controller {k} ({getattr(controllers[k], 'name', type(controllers[k]).__name__)!r}) "
            "has no compiled law" + (", and the others do" if len(missing) < len(controllers) else "") + "; a batch runs "
            "either the "
            "compiled laws of rovlab.control.kernels (the presets pd, pid, p-pi, smc, fuzzy, pd-lqg-ltr, pd-hinf, "
            "with or without their reference model, and open-loop thrust) or, all of its vehicles alike, the "
            "numpy-batched MPC of rovlab.control.batched (the mpc-velocity preset): run this one with "
            "rovlab.sim.simulate")
    from rovlab.sim.simulate import check_sample_time

    for k, (c, sc) in enumerate(zip(controllers, scenarios)):
        check_sample_time(c, sc.controller_dt, f"simulate_batch: vehicle {k}")
    if len({c.output_kind for c in controllers}) > 1:
        raise InputError("simulate_batch: the MPCs of a batch command one kind of signal (all thrust or all "
                         "generalised forces)")
    return law, controllers


def clip_allocator(vehicle):
    """The vehicle's allocation as pseudo-inverse and saturation (method ``"clip"``, the file's
    weights): what a batch runs for a vehicle whose file asks for the bounded least-squares QP,
    when ``simulate_batch(..., allocation="clip")`` says so; pass it to `simulate` as
    ``allocator=`` for the same run alone."""
    from rovlab.model.allocation import ThrustAllocator

    a = vehicle.allocator
    return ThrustAllocator(vehicle.allocation.T, vehicle.allocation.f_min, vehicle.allocation.f_max,
                           weights=a.weights, method="clip")


def simulate_batch(vehicles, controllers, scenarios, *, record_every: int = 1, lanes: int | None = None,
                   allocation: str | None = None,
                   progress: Callable[[float], None] | None = None) -> "BatchResult":
    """Simulate B vehicles with their controllers in their scenarios, together (module docstring).

    Parameters
    ----------
    vehicles : Vehicle or sequence of B vehicles
    controllers : controller or sequence of B (each with ``kernel()``, or all ``mpc-velocity``
        MPCs: `rovlab.control.batched`)
    scenarios : Scenario or sequence of B (the same dt, controller_dt and duration)
    record_every : int, default 1
        Record every k-th integration step and the last (`rovlab.sim.simulate.simulate`).
    allocation : None or "clip"
        How a controller's generalised forces become thrust demands.  None: each vehicle's own
        allocator, which for the compiled laws must be the pseudo-inverse and saturation
        (``[allocation] method = "clip"``): a vehicle whose file asks for the bounded
        least-squares QP is refused, since the QP runs in Python (the numpy-batched MPC solves
        it per vehicle).  "clip": every vehicle's pseudo-inverse and saturation
        (`clip_allocator`), whatever its file says.
    lanes : int, optional
        Vehicles per chunk (default: `LANES`, fewer for a small batch so that every core has work).
    progress : called with the completed fraction (0..1) after each block of steps

    Returns
    -------
    BatchResult

    Raises
    ------
    InputError
        Mismatched sizes, a time grid, thruster model or law that differs across the batch, a
        controller without a compiled law, a record that does not fit in memory, or a step RK4
        cannot take on one of the vehicles (`rovlab.sim.simulate.check_step`, naming it).
    """
    from rovlab._validate import check_memory
    from rovlab.model.vehicle import Vehicle

    given = {what: (x, _listed(x)) for what, x in (("vehicles", vehicles), ("controllers", controllers),
                                                   ("scenarios", scenarios))}
    B = next((len(xs) for _, xs in given.values() if xs is not None), 1)
    if B < 1:
        raise InputError("simulate_batch: no vehicles")
    vehicles, controllers, scenarios = (_as_list(x if xs is None else xs, B, what) for what, (x, xs) in given.items())
    wrong = next((k for k, v in enumerate(vehicles) if not isinstance(v, Vehicle)), None)
    if wrong is not None:
        raise InputError(f"simulate_batch: vehicle {wrong} is of type {type(vehicles[wrong]).__name__}, not a rovlab "
                         "Vehicle (give one, or one per vehicle: a list, tuple, array or generator)")
    k_rec = _record_every(record_every)
    if allocation not in (None, "clip"):
        raise InputError(f"simulate_batch: allocation = {allocation!r}; give None (each vehicle's own) or 'clip'")
    # None: every controller is compiled; else the numpy-batched law of them all
    law, controllers = _check_batch(vehicles, controllers, scenarios)
    sc0 = scenarios[0]
    v0 = vehicles[0]
    nx, n = v0.n_states, v0.n_thrusters
    size = batch_size(B, nx, n, sc0, k_rec)
    check_memory(size.result_bytes, f"a batch of {B:,} vehicles x {size.rows:,} recorded steps x {size.signals} "
                 f"signals x 8 bytes", "record fewer steps (record_every) or split the batch", )
    checked = {}
    for k, v in enumerate(vehicles):
        if id(v) not in checked:
            try:
                checked[id(v)] = check_step(v, sc0.dt)
            except InputError as exc:
                raise InputError(f"simulate_batch: vehicle {k}: {exc}") from None

    for k, c in enumerate(controllers):
        if c.output_kind not in ("tau_c", "thrust"):
            raise InputError(f"simulate_batch: controller {k}: output_kind {c.output_kind!r}; must be 'tau_c' or "
                             "'thrust'")
    tau_lane = [c.output_kind == "tau_c" for c in controllers]
    nuc = max(6 if t else n for t in tau_lane)
    params, tpinv, mems, cpars, codes, allocators = [], [], [], [], [], []
    # what a lane needs of its vehicle, controller and scenario, built once per object: a large
    # batch often repeats them (a few readings, one scenario; a vector environment one vehicle)
    lane_params, lane_alloc, lane_law, reset = {}, {}, {}, set()
    no_thrust = np.zeros((n, 6))
    for k, (v, c, sc) in enumerate(zip(vehicles, controllers, scenarios)):
        params.append(_plant_params(v, sc, lane_params))
        allocators.append(None)
        if tau_lane[k]:
            if id(v) not in lane_alloc:
                alloc = clip_allocator(v) if allocation == "clip" else v.allocator
                # the numpy-batched loop runs in Python: there each lane's QP is solved as `simulate` does
                if alloc.method == "qp" and law is None:
                    raise InputError(f"simulate_batch: vehicle {k} ({v.name}) allocates by bounded least squares "
                                     "(its file's [allocation] method 'qp', solved by daqp in Python); a batch runs "
                                     "the pseudo-inverse and saturation: pass allocation='clip' (rovlab.sim.batch."
                                     "clip_allocator is the same allocation for a single run)")
                lane_alloc[id(v)] = (alloc, np.asarray(alloc.pseudo_inverse, float))
            allocators[k], T_pinv = lane_alloc[id(v)]
            tpinv.append(T_pinv)
        else:
            tpinv.append(no_thrust)
        if id(c) not in reset:
            c.reset()
            reset.add(id(c))
        if law is not None:
            continue
        key = (id(c), id(v), tau_lane[k])
        if key not in lane_law:
            cd, mem, cpar = kernel_of(c)
            mem, cpar = np.array(mem, float), np.ascontiguousarray(cpar, dtype=float)
            _check_kernel(c, int(cd), mem, cpar, v, 6 if tau_lane[k] else n)
            lane_law[key] = (int(cd), mem, cpar)
        # shared read-only here: `lanes_of` copies each lane's memory into the batch's arrays
        cd, mem, cpar = lane_law[key]
        codes.append(cd)
        mems.append(mem)
        cpars.append(cpar)
    if len({m.size for m in mems}) > 1 or len({p.size for p in cpars}) > 1:
        # every compiled law reads only its own part of the parameters and memory: laws of
        # different sizes (an H-infinity controller reduced to another order, a PD beside a
        # cascade) share a batch padded
        mems = [np.pad(m, (0, max(x.size for x in mems) - m.size)) for m in mems]
        cpars = [np.pad(p, (0, max(x.size for x in cpars) - p.size)) for p in cpars]

    L = _lanes_for(B, lanes)
    P = batch_params(params, L)
    C = P.M.shape[0]
    idx = np.minimum(np.arange(C * L), B - 1)

    def lanes_of(rows):
        a = np.stack([rows[i] for i in idx])                            # (C L, ...)
        return np.ascontiguousarray(np.moveaxis(a.reshape((C, L) + a.shape[1:]), 1, -1))

    tables: dict = {}
    for sc in scenarios:
        if id(sc) not in tables:
            x0 = sc.initial_state(nx)
            tables[id(sc)] = (x0, _scenario_table(sc, x0))
    X = lanes_of([tables[id(sc)][0] for sc in scenarios])
    SC = lanes_of([tables[id(sc)][1] for sc in scenarios])
    if law is not None:
        from rovlab.sim.batch_lockstep import run_lockstep

        return run_lockstep(law, vehicles, controllers, scenarios, P, SC, X, tpinv, allocators, nuc, k_rec, L,
                            progress)
    # a lane's memory and parameters contiguous (C, L, k): its law reads them in place
    MEM, CPAR = (np.ascontiguousarray(np.stack([rows[i] for i in idx]).reshape(C, L, -1)) for rows in (mems, cpars))
    CODES = np.ascontiguousarray(np.array([codes[i] for i in idx], np.int64).reshape(C, L))
    TPINV = lanes_of(tpinv)
    TAU = np.ascontiguousarray(np.array([tau_lane[i] for i in idx]).reshape(C, L))

    ns, nsub, h, cdt = sc0.n_samples, sc0.substeps, sc0.dt, sc0.controller_dt
    rec = recorded_steps(sc0.n_steps, k_rec)
    rec_samples = np.unique(np.minimum(rec // nsub, ns - 1))
    nrec, nrs = rec.size, rec_samples.size
    XR = np.full((C, nrec, nx, L), np.nan)
    XR[:, 0] = X
    CMDR = np.empty((C, nrs, n, L))
    UCR = np.empty((C, nrs, nuc, L))
    REFR = np.empty((C, nrs, 12, L))
    DISR = np.empty((C, nrs, D_SIZE, L))
    NSAT = np.zeros((C, L), np.int64)
    FIRST = np.full((C, L), -1, np.int64)
    STATUS = np.zeros((C, L), np.int64)

    noisy = [k for k, sc in enumerate(scenarios) if np.any(np.asarray(sc.noise_std) > 0)]
    mb = max(1, min(ns, BLOCK_STEPS // nsub))
    gens = {k: scenarios[k].noise_blocks(mb) for k in noisy}
    j0, q0 = 1, 0
    for a in range(0, ns, mb):
        m = min(mb, ns - a)
        if noisy:
            NOISE = np.zeros((C, m, 12, L))
            for k in noisy:
                c_, b_ = divmod(k, L)
                NOISE[c_, :, :, b_] = next(gens[k])
            # the padded lanes repeat the last vehicle, noise included
            for lane in range(B, C * L):
                c_, b_ = divmod(lane, L)
                NOISE[c_, :, :, b_] = NOISE[(B - 1) // L, :, :, (B - 1) % L]
        else:
            NOISE = np.zeros((C, 1, 12, L))
        _run_block(X, P, SC, CODES, MEM, CPAR, TPINV, TAU, NOISE, a, m, nsub, h, cdt, BOUNDS, rec, j0,
                   rec_samples, q0, XR, CMDR, UCR, REFR, DISR, NSAT, FIRST, STATUS)
        k_hi = (a + m) * nsub
        j0 = int(np.searchsorted(rec, k_hi, side="right"))
        q0 = int(np.searchsorted(rec_samples, a + m - 1, side="right"))
        if progress:
            progress((a + m) / ns)
    return _assemble(vehicles, controllers, scenarios, rec, rec_samples, _unlane(XR, B), _unlane(CMDR, B),
                     _unlane(UCR, B), _unlane(REFR, B), _unlane(DISR, B), NSAT.reshape(-1)[:B], FIRST.reshape(-1)[:B],
                     STATUS.reshape(-1)[:B], L, tau_lane, k_rec, allocators=allocators)


def _plant_params(vehicle, scenario: Scenario, cache: dict):
    """The compiled model's parameters of a lane: the vehicle's, its tether fit off unless the
    scenario has the tether (as `simulate` runs it); once per (vehicle, tether) in ``cache``."""
    key = (id(vehicle), bool(scenario.tether))
    p = cache.get(key)
    if p is None:
        p = cache[key] = vehicle.params if scenario.tether else vehicle.params._replace(tether_on=0)
    return p


def _scenario_table(sc: Scenario, x0: np.ndarray) -> np.ndarray:
    """A scenario as the per-lane rows `_scenario_rows` reads."""
    from rovlab.model.current import current_velocity_ned

    row = np.zeros(_SC_ROWS)
    row[0:6] = np.asarray(sc.nu_ref, float)
    row[6:12] = np.asarray(sc.eta_ref, float)
    row[12:18] = np.asarray(sc.eta_ref0 if sc.eta_ref0 is not None else x0[6:12], float)
    row[18] = sc.t_step
    row[19:22] = current_velocity_ned(*sc.current)
    row[22:24] = np.asarray(sc.boat_drift, float)
    row[24] = sc.drift_time
    row[25:31] = np.asarray(sc.external_wrench, float)
    return row


def _unlane(A, B):
    """(C, rows, k, L) -> (B, rows, k): the vehicles back in order, the padding dropped."""
    C, r, k, L = A.shape
    return np.moveaxis(A, 3, 1).reshape(C * L, r, k)[:B]


#: the signal code of a divergence in the controller's output (`rovlab.sim.batch_lockstep`)
CONTROLLER_OUTPUT = 999


def _signal_name(vehicle, code: int) -> str:
    """The signal of a status code ``step * 1000 + code`` (code: 1 + state index, or `CONTROLLER_OUTPUT`)."""
    return "controller output" if code == CONTROLLER_OUTPUT else vehicle.state_names[code - 1]


def _assemble(vehicles, controllers, scenarios, rec, rec_samples, X, CMDs, UCs, REFs, DISs, nsat, first, status,
              L, tau_lane, k_rec, infeasible=None, limited=None, allocators=None) -> "BatchResult":
    """The BatchResult of the records (vehicle-major: X (B, recorded steps, nx), the others
    (B, recorded samples, k); per vehicle the saturated samples, the first, the status, and
    the allocation of each lane that commands generalised forces (``allocators``, None for a
    thrust-commanding lane)."""
    import xarray as xr

    B = len(vehicles)
    sc0 = scenarios[0]
    v0 = vehicles[0]
    n = v0.n_thrusters
    nsub = sc0.substeps
    ns = sc0.n_samples
    # the sample held over each recorded step (the last step with the last sample)
    si = np.searchsorted(rec_samples, np.minimum(rec // nsub, ns - 1))
    CMD = CMDs[:, si]
    UC = UCs[:, si]
    REF = REFs[:, si]
    DIS = DISs[:, si]
    F = np.empty_like(CMD)
    tau = np.empty((B, rec.size, 6))
    tether_any = any(sc.tether for sc in scenarios)
    W = np.zeros((B, rec.size, 6)) if tether_any else None
    diverged_t = np.full(B, np.nan)
    # the commands as the thrusters saw them: each vehicle's own limits
    lim = {id(v): (v.allocation.f_min, v.allocation.f_max) for v in vehicles}
    np.clip(CMD, np.array([lim[id(v)][0] for v in vehicles])[:, None], np.array([lim[id(v)][1] for v in vehicles])[:, None],
            out=CMD)
    lane_params: dict = {}
    for b in range(B):
        v, sc = vehicles[b], scenarios[b]
        if status[b]:
            step, sig = divmod(int(status[b]), 1000)
            diverged_t[b] = step * sc0.dt
            # a state out of bounds at a step is not kept; a controller that failed at a step
            # leaves the state there (its last sample: the record keeps at least the start)
            bad = rec > step if sig == CONTROLLER_OUTPUT else rec >= step
            X[b, bad] = np.nan
        p = _plant_params(v, sc, lane_params)
        ok = np.isfinite(X[b]).all(axis=1)
        Fb = np.full((rec.size, n), np.nan)
        if ok.any():
            Fo = np.empty((int(ok.sum()), n))
            _thrust_log(np.ascontiguousarray(X[b, ok]), np.ascontiguousarray(CMD[b, ok]), p, Fo)
            Fb[ok] = Fo
        F[b] = Fb
        tau[b] = Fb @ v.allocation.T.T
        if sc.tether:
            Wb = np.full((rec.size, 6), np.nan)
            if ok.any():
                Wo = np.empty((int(ok.sum()), 6))
                tether_wrench_log(np.ascontiguousarray(X[b, ok]), np.ascontiguousarray(DIS[b, ok]), p, Wo)
                Wb[ok] = Wo
            W[b] = Wb
    time = rec * sc0.dt
    tn = v0.thruster_names
    groups = {
        "state": (X, v0.state_names, v0.state_units),
        "thrust_command": (CMD, tuple(f"{t}_cmd" for t in tn), ("N",) * n),
        "thrust": (F, tn, ("N",) * n),
        "tau": (tau, TAU_NAMES, TAU_UNITS),
        "reference": (REF, tuple(f"{s}_ref" for s in NU_NAMES + ETA_NAMES), NU_UNITS + ETA_UNITS),
    }
    if tether_any:
        groups["tether"] = (W, tuple(f"{s}_tether" for s in TAU_NAMES), TAU_UNITS)
    if any(tau_lane):
        # the thrust-commanding lanes of a mixed batch have no tau_c (NaN)
        UCt = np.where(np.asarray(tau_lane)[:, None, None], UC[:, :, :6], np.nan)
        groups["tau_c"] = (UCt, tuple(f"tau_c{i + 1}" for i in range(6)), TAU_UNITS)
    coords = {"vehicle": ("vehicle", np.arange(B)),
              "time": ("time", time, {"units": "s", "long_name": "time"}),
              "vehicle_name": ("vehicle", np.array([v.name for v in vehicles], dtype=str)),
              "tether_on": ("vehicle", np.array([bool(sc.tether) for sc in scenarios]))}
    data = {}
    for name, (vals, labels, units) in groups.items():
        dim = f"{name}_signal"
        coords[dim] = (dim, np.array(labels, dtype=str))
        coords[f"{name}_units"] = (dim, np.array(units, dtype=str))
        data[name] = (("vehicle", "time", dim), vals, {"units": json.dumps(list(units))})
    data["saturated_samples"] = ("vehicle", nsat, {"long_name": "controller samples with a saturated thruster"})
    data["first_saturation_time"] = ("vehicle", np.where(first >= 0, first * sc0.controller_dt, np.nan),
                                     {"units": "s"})
    data["diverged_time"] = ("vehicle", diverged_t, {"units": "s", "long_name": "time of divergence (NaN: none)"})
    # what `simulate` records as provenance "allocation"
    data["allocation"] = ("vehicle", np.array(["none (thrust commands)" if a is None else a.method
                                               for a in (allocators or [None] * B)], dtype=str))
    if limited is not None:
        data["allocation_limited_samples"] = ("vehicle", np.asarray(limited, np.int64), {
            "long_name": "samples whose generalised force the bounded least-squares allocation could not meet"})
    data["diverged_signal"] = ("vehicle", np.array(["" if not s else _signal_name(v0, int(s) % 1000) for s in status],
                                                   dtype=str))
    if infeasible is not None:
        data["controller_infeasible_steps"] = ("vehicle", np.asarray(infeasible, np.int64), {
            "long_name": "block-samples whose hard constraints could not be met (softened or clipped)"})
    attrs = {
        "rovlab_version": rovlab.__version__,
        "controller": getattr(controllers[0], "name", type(controllers[0]).__name__),
        "dt": sc0.dt, "controller_dt": sc0.controller_dt, "duration": sc0.duration,
        "controller_samples": ns, "record_every": k_rec, "record_interval": k_rec * sc0.dt,
        "thruster_model": v0.thruster_model, "lanes": L,
        "vehicle_sha256": json.dumps([v.sha256 for v in vehicles]) if B <= 64 else "per vehicle: see vehicles",
        # the numpy-batched laws (the MPC: its QPs in Python) step in Python around the compiled model
        "compiled_loop": int(infeasible is None), "batched": 1,
    }
    ds = xr.Dataset(data_vars=data, coords=coords, attrs=attrs)
    return BatchResult(ds, tuple(vehicles), tuple(scenarios), tuple(controllers), groups)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The record of a batch: one labelled `xarray.Dataset` with a ``vehicle`` dimension.

    ``dataset`` holds a variable per signal group with dims ``(vehicle, time, <group>_signal)``
    (the groups and labels of `rovlab.sim.result.SimResult`), and per vehicle the number of
    saturated controller samples, the first saturation, and the time and signal of a divergence.
    `result` gives one vehicle as a `SimResult` (for the metrics and plots that take one).
    """

    dataset: object
    vehicles: tuple
    scenarios: tuple
    controllers: tuple
    #: {group: (values (B, T, k), labels, units)}: the arrays the dataset was built from, which
    #: `result` slices directly (an xarray selection per vehicle costs milliseconds)
    groups: dict = None

    @property
    def n_vehicles(self) -> int:
        return int(self.dataset.sizes["vehicle"])

    @property
    def diverged(self) -> np.ndarray:
        """(B,) True where the vehicle's run diverged."""
        return np.isfinite(self.dataset["diverged_time"].values)

    def result(self, b: int):
        """Vehicle ``b`` as a `SimResult` (the provenance of its own `simulate` run, less the
        entries a batch does not keep)."""
        from rovlab.sim.result import SignalGroup, SimResult

        if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or not 0 <= b < self.n_vehicles:
            raise InputError(f"BatchResult.result: vehicle index {b!r} outside 0 .. {self.n_vehicles - 1}")
        b = int(b)
        ds = self.dataset
        skip = set()
        if not self.scenarios[b].tether:
            skip.add("tether")
        if self.controllers[b].output_kind != "tau_c":
            skip.add("tau_c")
        X = self.groups["state"][0][b]
        # a diverged vehicle: its record up to the divergence (a SimResult holds finite numbers)
        keep = np.isfinite(X).all(axis=1)
        rows = slice(None) if keep.all() else slice(0, int(np.argmin(keep)))
        groups = {g: SignalGroup(g, vals[b][rows], tuple(labels), tuple(units))
                  for g, (vals, labels, units) in self.groups.items() if g not in skip}
        meta = self.__dict__.get("_meta")
        if meta is None:
            # the per-vehicle columns once (an xarray lookup per vehicle costs more than its record)
            meta = {k: ds[k].values for k in ("time", "saturated_samples", "first_saturation_time", "diverged_time",
                                                "diverged_signal", "allocation")}
            object.__setattr__(self, "_meta", meta)
        time = meta["time"]
        nsat = int(meta["saturated_samples"][b])
        first = float(meta["first_saturation_time"][b])
        div_t = float(meta["diverged_time"][b])
        div_s = str(meta["diverged_signal"][b])
        v, sc = self.vehicles[b], self.scenarios[b]
        events = []
        if nsat:
            events.append(f"thrust saturated in {nsat} of {self.dataset.attrs['controller_samples']} samples "
                          f"(first at t = {first:.3f} s)")
        prov = {"rovlab_version": rovlab.__version__, "vehicle_name": v.name, "vehicle_sha256": v.sha256,
                "vehicle_source": v.source, "thruster_model": v.thruster_model,
                "controller": getattr(self.controllers[b], "name", "controller"), "scenario": sc.name,
                "dt": sc.dt, "controller_dt": sc.controller_dt, "seed": sc.seed,
                "tether": sc.tether_model if sc.tether else "none",
                "compiled_loop": int(self.dataset.attrs["compiled_loop"]), "batched": 1,
                "controller_samples": int(self.dataset.attrs["controller_samples"]), "saturated_samples": nsat,
                "record_every": int(self.dataset.attrs["record_every"]),
                "record_interval": float(self.dataset.attrs["record_interval"]),
                "scenario_json": json.dumps(sc.to_dict(), sort_keys=True)}
        # the keys `simulate` gives (zero where no lane of the batch could count any)
        prov["allocation"] = str(meta["allocation"][b])
        prov["allocation_limited_samples"] = prov["controller_infeasible_steps"] = 0
        if "allocation_limited_samples" in ds:
            n_lim = int(ds["allocation_limited_samples"].values[b])
            prov["allocation_limited_samples"] = n_lim
            if n_lim:
                events.append(f"allocation limited in {n_lim} of {prov['controller_samples']} samples: the commanded "
                              "generalised force could not be met within the thrust limits (bounded least squares, "
                              "rovlab.model.allocation)")
        if "controller_infeasible_steps" in ds:
            n_inf = int(ds["controller_infeasible_steps"].values[b])
            prov["controller_infeasible_steps"] = n_inf
            if n_inf:
                events.append(f"controller constraints infeasible in {n_inf} block-samples (softened or clipped, "
                              "never violated at the actuator)")
        if np.isfinite(div_t):
            events.append(f"diverged at t = {div_t:.4g} s ({div_s}); the record stops there")
        return SimResult(time=time[rows], groups=groups, provenance=prov, events=tuple(events))


# ------------------------------------------------------------------ stepping from outside
@njit(cache=True, parallel=True)
def _advance(X, P, SC, U, TPINV, TAU, s, k0, nsub, h, cdt, bounds, STATUS, NSAT):
    """``nsub`` RK4 steps of every chunk in sample ``s`` with the commands ``U`` (C, m, L) held:
    thrust demands, or generalised forces mapped by the pseudo-inverse where ``TAU`` (C, L).
    ``k0`` is the global step before the first (a divergence is reported at its step);
    ``NSAT`` counts the lanes' samples with a saturated thruster."""
    C, nx, L = X.shape
    n = P.T.shape[2]
    for c in prange(C):
        p = chunk(P, c)
        x = X[c]
        K = np.empty((4, nx, L))
        xt = np.empty((nx, L))
        xn = np.empty((nx, L))
        w = np.empty((RHS_ROWS + 3 * n, L))
        REF = np.empty((12, L))
        D = np.empty((D_SIZE, L))
        CMD = np.empty((n, L))
        _scenario_rows(SC[c], s * cdt, REF, D)
        _commands(U[c], TPINV, TAU, c, CMD)
        for b in range(L):
            for i in range(n):
                if CMD[i, b] > p.f_max[i, b] or CMD[i, b] < p.f_min[i, b]:
                    NSAT[c, b] += 1
                    break
        for sub in range(nsub):
            _step_lanes(x, CMD, D, p, h, K, xt, w, xn, k0 + sub + 1, bounds, STATUS[c])


class BatchPlant:
    """B vehicles advanced one controller sample at a time by commands from outside.

    The open plant of `simulate_batch` for a caller that computes the commands itself (a policy
    being trained, `rovlab.gym`): each `step` holds the commands over one ``controller_dt`` and
    integrates ``substeps`` RK4 steps of every vehicle, in parallel chunks, with the same model,
    saturation and disturbances (current, tether drift, external wrench of each vehicle's
    scenario) as `simulate_batch`.  Measurement noise and references are the caller's.

    Parameters
    ----------
    vehicles : sequence of B vehicles (one thruster model and count)
    scenarios : Scenario or sequence of B (one time grid); their disturbances act
    command : "thrust" (n demands per vehicle, N) or "tau" (6 generalised forces, N and N m,
        allocated by each vehicle's pseudo-inverse and saturated at the thrusters)
    lanes : vehicles per chunk (default as `simulate_batch`)
    """

    def __init__(self, vehicles, scenarios, *, command: str = "thrust", lanes: int | None = None):
        vehicles = list(vehicles)
        B = len(vehicles)
        if B < 1:
            raise InputError("BatchPlant: no vehicles")
        scenarios = _as_list(scenarios, B, "scenarios")
        if command not in ("thrust", "tau"):
            raise InputError(f"BatchPlant: command = {command!r}; choose 'thrust' or 'tau'")
        _check_batch(vehicles, [_NoLaw()] * B, scenarios)
        for k, v in enumerate(vehicles):
            try:
                check_step(v, scenarios[0].dt)
            except InputError as exc:
                raise InputError(f"BatchPlant: vehicle {k}: {exc}") from None
        self.vehicles, self.scenarios = tuple(vehicles), tuple(scenarios)
        self.B, self.command = B, command
        self.n_states, self.n_thrusters = vehicles[0].n_states, vehicles[0].n_thrusters
        self.n_commands = 6 if command == "tau" else self.n_thrusters
        self.L = _lanes_for(B, lanes)
        cache: dict = {}
        params = [_plant_params(v, sc, cache) for v, sc in zip(vehicles, scenarios)]
        self._P = batch_params(params, self.L)
        self._C = self._P.M.shape[0]
        self._idx = np.minimum(np.arange(self._C * self.L), B - 1)
        self._TPINV = (self._lanes([clip_allocator(v).pseudo_inverse for v in vehicles]) if command == "tau"
                       else np.zeros((self._C, 1, 1, self.L)))
        # every lane commands the same kind (`_commands` takes a flag per lane, as simulate_batch)
        self._TAU = np.full((self._C, self.L), command == "tau")
        x0 = [sc.initial_state(self.n_states) for sc in scenarios]
        self._SC = self._lanes([_scenario_table(sc, x) for sc, x in zip(scenarios, x0)])
        sc0 = scenarios[0]
        self.dt, self.controller_dt, self.substeps = sc0.dt, sc0.controller_dt, sc0.substeps
        self.f_min = np.stack([v.allocation.f_min for v in vehicles])
        self.f_max = np.stack([v.allocation.f_max for v in vehicles])
        self.reset(np.stack(x0))

    def _lanes(self, rows):
        a = np.stack([np.asarray(rows[i], float) for i in self._idx])
        return np.ascontiguousarray(np.moveaxis(a.reshape((self._C, self.L) + a.shape[1:]), 1, -1))

    def _to_lanes(self, A):
        """(B, k) -> (C, k, L), the padded lanes repeating the last vehicle."""
        A = np.asarray(A, float)
        full = A[self._idx] if A.shape[0] != self._C * self.L else A
        return np.ascontiguousarray(full.reshape(self._C, self.L, -1).transpose(0, 2, 1))

    def reset(self, x0, mask=None) -> None:
        """Set the state of every vehicle (x0 (B, nx)), or of those where ``mask`` (B,) is True;
        their sample clock and divergence flags start again."""
        x0 = np.asarray(x0, float)
        if x0.shape != (self.B, self.n_states):
            raise InputError(f"BatchPlant.reset: x0 of shape {x0.shape}; needs ({self.B}, {self.n_states})")
        if mask is None or not hasattr(self, "_X"):
            self._X = self._to_lanes(x0)
            self._status = np.zeros((self._C, self.L), np.int64)
            self._nsat = np.zeros((self._C, self.L), np.int64)
            self.samples = np.zeros(self.B, np.int64)
            return
        mask = np.asarray(mask, bool)
        lanes = np.flatnonzero(mask)
        c, b = np.divmod(lanes, self.L)
        self._X[c, :, b] = x0[lanes]
        self._status[c, b] = 0
        self.samples[lanes] = 0

    @property
    def states(self) -> np.ndarray:
        """(B, nx) the vehicles' states now (a copy)."""
        return self._X.transpose(0, 2, 1).reshape(self._C * self.L, self.n_states)[:self.B].copy()

    @property
    def diverged(self) -> np.ndarray:
        """(B,) True where a vehicle left the physical bounds or became non-finite."""
        return self._status.reshape(-1)[:self.B] != 0

    def step(self, commands) -> np.ndarray:
        """Hold ``commands`` (B, n_commands) over one controller sample; returns the states.

        The disturbances follow one clock for the batch (the samples since the last full
        `reset`): a vehicle reset alone meets the current and drift of the batch's time."""
        U = np.asarray(commands, float)
        if U.shape != (self.B, self.n_commands):
            raise InputError(f"BatchPlant.step: commands of shape {U.shape}; needs ({self.B}, {self.n_commands})")
        s = int(self.samples.max()) if self.B else 0
        _advance(self._X, self._P, self._SC, self._to_lanes(U), self._TPINV, self._TAU, s, s * self.substeps,
                 self.substeps, self.dt, self.controller_dt, BOUNDS, self._status, self._nsat)
        self.samples += 1
        return self.states

    def _indices(self, index, what: str) -> np.ndarray:
        idx = np.arange(self.B) if index is None else np.asarray(index).reshape(-1)
        if idx.size and (idx.dtype.kind not in "iu" or idx.min() < 0 or idx.max() >= self.B):
            raise InputError(f"BatchPlant.{what}: index {index!r}; needs vehicle indices 0 .. {self.B - 1}")
        return idx.astype(np.int64)

    def set_vehicles(self, index, vehicles) -> None:
        """Replace the vehicles at ``index`` (k indices) by ``vehicles`` (k vehicles of the batch's
        thruster model and count, each a step RK4 can take): their parameters act from the next
        `step` on; their states are kept (`reset` them to start again).  For domain
        randomisation per episode (`rovlab.gym`)."""
        from rovlab.model.batch_kernel import _LANE_FIELDS

        idx = self._indices(index, "set_vehicles")
        vehicles = list(vehicles)
        if len(vehicles) != idx.size:
            raise InputError(f"BatchPlant.set_vehicles: {len(vehicles)} vehicles for {idx.size} indices")
        vs = list(self.vehicles)
        v0 = self.vehicles[0]
        for i, v in zip(idx, vehicles):
            if v.n_thrusters != self.n_thrusters or v.params.model != v0.params.model:
                raise InputError(f"BatchPlant.set_vehicles: vehicle {i} ({v.name}) has {v.n_thrusters} "
                                 f"{v.thruster_model} thrusters; the batch has {self.n_thrusters} {v0.thruster_model}")
            try:
                check_step(v, self.dt)
            except InputError as exc:
                raise InputError(f"BatchPlant.set_vehicles: vehicle {i}: {exc}") from None
            sc = self.scenarios[i]
            if sc.tether and v.params.tether_on == 0:
                raise InputError(f"BatchPlant.set_vehicles: vehicle {i} ({v.name}) has no tether fit but its "
                                 "scenario has the tether on: use rovlab.sim.tether.with_tether(vehicle)")
            p = _plant_params(v, sc, {})
            c, b = divmod(int(i), self.L)
            for f in _LANE_FIELDS:
                getattr(self._P, f)[c, ..., b] = np.asarray(getattr(p, f), float)
            self._P.tether_on[c, b] = float(p.tether_on)
            if self.command == "tau":
                self._TPINV[c, :, :, b] = clip_allocator(v).pseudo_inverse
            self.f_min[i], self.f_max[i] = v.allocation.f_min, v.allocation.f_max
            vs[i] = v
        self.vehicles = tuple(vs)

    def set_disturbances(self, index=None, *, current=None, boat_drift=None, external_wrench=None) -> None:
        """Set the disturbances of the vehicles at ``index`` (default all) directly: ``current``
        (k, 3) the current's velocity in NED (m/s), ``boat_drift`` (k, 2) the boat's position
        (dx, dy) now (m; held: the scenario's drift ramp no longer applies to these vehicles),
        ``external_wrench`` (k, 6) body wrench (N, N m); None leaves that one as it is.  For a
        caller that keeps a clock per vehicle (`step` follows one clock for the batch)."""
        idx = self._indices(index, "set_disturbances")
        c, b = np.divmod(idx, self.L)
        for name, val, rows in (("current", current, slice(19, 22)), ("boat_drift", boat_drift, slice(22, 24)),
                                ("external_wrench", external_wrench, slice(25, 31))):
            if val is None:
                continue
            k = rows.stop - rows.start
            a = np.asarray(val, float)
            if a.shape != (idx.size, k) or not np.isfinite(a).all():
                raise InputError(f"BatchPlant.set_disturbances: {name} of shape {a.shape}; needs ({idx.size}, {k}) "
                                 "finite numbers")
            self._SC[c, rows, b] = a
            if name == "boat_drift":
                self._SC[c, 24, b] = 0.0


class _NoLaw:
    """Stands for the controller in `_check_batch` (the commands come from outside)."""

    output_kind = "thrust"

    def kernel(self):
        return 0, np.zeros(1), np.zeros(1)
